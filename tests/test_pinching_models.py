"""Pinching model files: bad ones are rejected with the file, the key and what was expected; the CLI."""
from __future__ import annotations

import json
import re

import pytest

from derive import pinching
from derive.model import ModelError, load_model

from conftest import run_cli

BASE = "models/yoshida2010_pinching.toml"


def _variant(root, tmp_path, old, new, name="bad.toml"):
    text = (root / BASE).read_text()
    assert old in text, old
    p = tmp_path / name
    p.write_text(text.replace(old, new, 1))
    return p


@pytest.mark.parametrize("old,new,key,expected", [
    ('Y = "asinh(2*50*s)/(2*50)"', 'Y = "2*s"', "fingers[0].contour.X", "arclength"),
    ('X = "0.015"', 'X = "__import__(1)"', "fingers[1].contour.X", "unknown function"),
    ('X = "0.015"', 'X = "0.015 + t"', "fingers[1].contour.X", "unknown name 't'"),
    ("inward = 1 ", "inward = 0 ", "fingers[0].contour.inward", "+1"),
    ('q0 = ["-4.008*pi/18", "-10.82*pi/18"]', 'q0 = ["-4.008*pi/18"]', "fingers[1].q0", "2 initial joint angles"),
    ("mass = 0.040             # kg", "mass = -1                # kg", "object.mass", "positive"),
    ('inertia = "0.040*(0.035^2 + 0.040^2)/12"', 'inertia = "-1"', "object.inertia", "positive"),
    ("f_d = 1.0 ", "f_d = 'one' ", "control.f_d", "a number"),
    ("s0 = 0.005 ", "s0 = 0.5 ", "fingers[0].contour.s0", "inside span"),
    ("step = 0.001 ", "stepsize = 0.001 ", "simulation.stepsize", "known keys"),
])
def test_bad_model_rejected(root, tmp_path, old, new, key, expected):
    p = _variant(root, tmp_path, old, new)
    with pytest.raises(ModelError) as err:
        pinching.derive(load_model(p))
    msg = str(err.value)
    assert str(p.name) in msg and key in msg and expected in msg, msg
    assert re.search(r"bad\.toml:\d+", msg), msg     # the line is named too


def test_three_fingers_rejected(root, tmp_path):
    text = (root / BASE).read_text()
    i, j = text.index("[[fingers]]"), text.index("[[fingers]]", text.index("[[fingers]]") + 1)
    p = tmp_path / "three.toml"
    p.write_text(text[:j] + text[i:j] + text[j:])
    with pytest.raises(ModelError, match="exactly two"):
        pinching.derive(load_model(p))


def test_cli_json(tmp_path):
    res = run_cli("pinch", "yoshida2010_pinching", "--duration", "2", "--json", "--out", tmp_path, check=0)
    out = json.loads(res.stdout)
    assert out["duration"] == 2.0
    assert set(out["final"]) >= {"q1", "q2", "x", "y", "theta", "s1", "s2", "velocities"}
    assert len(out["final"]["q1"]) == 3 and len(out["final"]["q2"]) == 2 and len(out["final"]["velocities"]) == 8
    assert set(out["multipliers"]) == {"f1", "f2", "lambda1", "lambda2"}
    assert out["max_constraint_violation"] < 1e-9 and out["energy_monotone"] is True
    assert 0 < out["seconds"] < 5
    assert len(out["plots"]) == 4 and all((tmp_path / p.split("/")[-1]).exists() for p in out["plots"])


@pytest.mark.parametrize("args,expected", [
    (["pinch", "no_such_model"], "no model named"),
    (["pinch", "yoshida2010_pinching", "--duration", "-1"], "--duration"),
    (["pinch", "yoshida2010_pinching", "--duration", "nan"], "--duration"),
    (["pinch", "toz2017_offset_wrist"], "pinching model"),
])
def test_cli_bad_input(args, expected):
    res = run_cli(*args, check=2)
    assert expected in res.stderr and "Traceback" not in res.stderr


def test_cli_bad_model_file(root, tmp_path):
    p = _variant(root, tmp_path, 'Y = "s"', 'Y = "3*s"')
    res = run_cli("pinch", p, check=2)
    assert "arclength" in res.stderr and "Traceback" not in res.stderr


def _contour_error(root, tmp_path, old, new):
    p = _variant(root, tmp_path, old, new)
    with pytest.raises(ModelError) as err:
        [pinching.read_finger(f) for f in load_model(p).root.tables("fingers")]
    return p, str(err.value)


def _line_of(path, start):
    return next(i + 1 for i, line in enumerate(path.read_text().splitlines()) if line.startswith(start))


def test_contour_errors_name_the_keys_own_line(root, tmp_path):
    """Not the [fingers.contour] header, whose comment mentions 'X = ...' too."""
    p, msg = _contour_error(root, tmp_path, 'Y = "asinh(2*50*s)/(2*50)"', 'Y = "2*s"')
    assert f"bad.toml:{_line_of(p, 'X = ')}:" in msg, msg
    p, msg = _contour_error(root, tmp_path, 'X = "0.015"', 'X = "0.015 + t"')
    lines = [i + 1 for i, line in enumerate(p.read_text().splitlines()) if line.startswith("X = ")]
    assert f"bad.toml:{lines[1]}:" in msg, msg


def test_unit_speed_message_shows_the_deviation(root, tmp_path):
    _, msg = _contour_error(root, tmp_path, 'X = "0.015"\nY = "s"', 'X = "0.015"\nY = "s*(1 + 1e-9)"')
    assert "|c'(-0.02)| - 1 = 1.000e-09" in msg, msg


def test_abs_with_a_kink_on_the_span_is_a_located_error(root, tmp_path):
    p, msg = _contour_error(root, tmp_path, 'X = "0.015"\nY = "s"', 'X = "0.015 + abs(s)^3/1e6"\nY = "s"')
    assert "kink near s = 0" in msg and "fingers[1].contour.X" in msg, msg
    lines = [i + 1 for i, line in enumerate(p.read_text().splitlines()) if line.startswith("X = ")]
    assert f"bad.toml:{lines[1]}:" in msg, msg


def test_abs_smooth_on_the_span_works(root, tmp_path):
    """abs(s + 0.05) never vanishes on span [-0.02, 0.02]: it is s + 0.05 there, and the contour is accepted."""
    import sympy as sp
    p = _variant(root, tmp_path, 'X = "0.015"\nY = "s"', 'X = "abs(-0.015)"\nY = "abs(s + 0.05) - 0.05"')
    fingers = [pinching.read_finger(f) for f in load_model(p).root.tables("fingers")]
    c = fingers[1].contour
    assert not c.X.has(sp.Abs) and not c.Y.has(sp.Abs)
    assert sp.simplify(c.Y - pinching.S) == 0 and c.X == sp.Rational(3, 200)
