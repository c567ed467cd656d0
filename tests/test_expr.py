"""The model-file expression parser: exact numbers, a whitelist of names, nothing evaluated."""
from __future__ import annotations

import pytest
import sympy as sp

from derive.expr import ExprError, parse_expr

s = sp.Symbol("s")


def test_exact_values_and_functions():
    assert parse_expr("0.35", {}) == sp.Rational(7, 20)
    assert parse_expr("pi/2", {}) == sp.pi / 2
    assert parse_expr("2^3 + s", {"s": s}) == 8 + s
    assert parse_expr("atan2(s, 1) + sqrt(s) - asinh(100*s)/100", {"s": s}) == \
        sp.atan2(s, 1) + sp.sqrt(s) - sp.asinh(100 * s) / 100


@pytest.mark.parametrize("text,message", [
    ("__import__('os')", "unknown function"),
    ("s.real", "not allowed"),
    ("(lambda: 1)()", "not allowed"),
    ("[1, 2][0]", "not allowed"),
    ("open('x')", "unknown function"),
    ("q", "unknown name 'q'"),
    ("sin(s, key=1)", "not allowed"),
    ("1 +", "syntax error"),
    ("True", "not allowed"),
])
def test_rejected(text, message):
    with pytest.raises(ExprError, match=message):
        parse_expr(text, {"s": s})
