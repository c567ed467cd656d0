"""Safe parsing of expression strings from model files.

SymPy's ``sympify`` evaluates arbitrary Python; model files are data, so they
are parsed with ``ast`` and only a whitelist of operators, functions and
symbols is turned into SymPy.  Everything is bounded before SymPy sees it:
the text's length, the number and nesting of its nodes, integer literals and
constant exponents; every constant sub-expression is checked to be a finite
real number no larger than MAX_MAGNITUDE (so ``1/0``, ``log(0)``, ``sqrt(-1)``,
``exp(1000)`` and ``9**9**9`` are refused, not computed).
"""
from __future__ import annotations

import ast
import math

import sympy as sp

# name -> (SymPy function, number of arguments)
FUNCTIONS = {
    "sin": (sp.sin, 1), "cos": (sp.cos, 1), "tan": (sp.tan, 1),
    "asin": (sp.asin, 1), "acos": (sp.acos, 1), "atan": (sp.atan, 1), "atan2": (sp.atan2, 2),
    "sinh": (sp.sinh, 1), "cosh": (sp.cosh, 1), "tanh": (sp.tanh, 1),
    "asinh": (sp.asinh, 1), "acosh": (sp.acosh, 1), "atanh": (sp.atanh, 1),
    "exp": (sp.exp, 1), "log": (sp.log, 1), "sqrt": (sp.sqrt, 1), "abs": (sp.Abs, 1),
}
CONSTANTS = {"pi": sp.pi, "e": sp.E}
RESERVED_NAMES = frozenset(FUNCTIONS) | frozenset(CONSTANTS)

MAX_LENGTH = 1000          # characters of one expression
MAX_NODES = 400            # syntax-tree nodes
MAX_DEPTH = 100            # nesting of the syntax tree (a sum of n terms nests n deep)
MAX_INTEGER = 10 ** 15     # integer literals (and numerators/denominators of decimals)
MAX_EXPONENT = 64          # |constant exponent| of a power
MAX_MAGNITUDE = 1e150      # |value| of any constant sub-expression: far from double overflow once multiplied

_BINOPS = {
    ast.Add: lambda a, b: a + b, ast.Sub: lambda a, b: a - b,
    ast.Mult: lambda a, b: a * b, ast.Div: lambda a, b: a / b,
    ast.Pow: lambda a, b: a ** b,
}


class ExprError(ValueError):
    pass


def parse_expr(text: str, symbols: dict[str, sp.Basic]) -> sp.Expr:
    """Parse ``text`` into a SymPy expression over the names in ``symbols``.

    Numbers become exact rationals; ``^`` is accepted as power.
    """
    if not isinstance(text, str):
        raise ExprError("an expression must be a string")
    if len(text) > MAX_LENGTH:
        raise ExprError(f"longer than {MAX_LENGTH} characters ({len(text)})")
    if not text.isascii() or not text.isprintable():
        raise ExprError("only printable ASCII characters are allowed")
    if not text.strip():
        raise ExprError("empty expression")
    try:
        tree = ast.parse(text.replace("^", "**"), mode="eval")
    except SyntaxError as e:
        raise ExprError(f"syntax error at column {e.offset}: {e.msg}") from None
    except (RecursionError, MemoryError, ValueError):
        raise ExprError("nested too deeply") from None
    nodes = 0
    stack = [(tree.body, 1)]
    while stack:
        node, depth = stack.pop()
        nodes += 1
        if nodes > MAX_NODES:
            raise ExprError(f"more than {MAX_NODES} terms and operators")
        if depth > MAX_DEPTH:
            raise ExprError(f"nested deeper than {MAX_DEPTH} levels")
        stack.extend((child, depth + 1) for child in ast.iter_child_nodes(node))
    return _build(tree.body, symbols)


def _checked(value: sp.Expr, where: ast.AST) -> sp.Expr:
    """A constant sub-expression must be a finite real number of bounded size."""
    if value.has(sp.zoo, sp.oo, -sp.oo, sp.nan):
        raise ExprError(f"'{ast.unparse(where)}' is not a finite number")
    if value.free_symbols or not value.is_number:
        return value
    try:
        v = complex(sp.N(value, 20))
    except (TypeError, ValueError, OverflowError, ArithmeticError):
        raise ExprError(f"'{ast.unparse(where)}' cannot be evaluated to a number") from None
    if not (math.isfinite(v.real) and math.isfinite(v.imag)) or abs(v.real) > MAX_MAGNITUDE:
        raise ExprError(f"'{ast.unparse(where)}' is not a finite number of magnitude <= {MAX_MAGNITUDE:g}")
    if abs(v.imag) > 1e-12 * max(1.0, abs(v.real)):
        raise ExprError(f"'{ast.unparse(where)}' is not a real number")
    return value


def _build(node, symbols):
    if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)) and not isinstance(node.value, bool):
        v = node.value
        if isinstance(v, int):
            if abs(v) > MAX_INTEGER:
                raise ExprError(f"integer {str(v)[:20]}... larger than {MAX_INTEGER:.0e}")
            return sp.Integer(v)
        if not math.isfinite(v) or abs(v) > MAX_MAGNITUDE:
            raise ExprError(f"number '{ast.unparse(node)}' is not finite or larger than {MAX_MAGNITUDE:g}")
        return sp.Rational(repr(v))
    if isinstance(node, ast.Name):
        if node.id in symbols:
            return symbols[node.id]
        if node.id in CONSTANTS:
            return CONSTANTS[node.id]
        raise ExprError(f"unknown name '{node.id}'")
    if isinstance(node, ast.BinOp) and type(node.op) in _BINOPS:
        a, b = _build(node.left, symbols), _build(node.right, symbols)
        if isinstance(node.op, ast.Pow) and b.is_number and not b.free_symbols:
            bv = complex(sp.N(b, 20))
            if abs(bv) > MAX_EXPONENT:
                raise ExprError(f"exponent in '{ast.unparse(node)}' larger than {MAX_EXPONENT}")
        if isinstance(node.op, ast.Div) and b.is_zero:
            raise ExprError(f"division by zero in '{ast.unparse(node)}'")
        return _checked(_BINOPS[type(node.op)](a, b), node)
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
        v = _build(node.operand, symbols)
        return -v if isinstance(node.op, ast.USub) else v
    if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and not node.keywords:
        entry = FUNCTIONS.get(node.func.id)
        if entry is None:
            raise ExprError(f"unknown function '{node.func.id}' (allowed: {', '.join(sorted(FUNCTIONS))})")
        fn, arity = entry
        if len(node.args) != arity:
            raise ExprError(f"{node.func.id}() takes {arity} argument{'s' if arity > 1 else ''}, "
                            f"got {len(node.args)}")
        return _checked(fn(*(_build(a, symbols) for a in node.args)), node)
    raise ExprError(f"'{ast.unparse(node)[:60]}' is not allowed (numbers, names, + - * / ** and functions only)")
