"""Model files: loading, validation with located errors, and typed access.

Every problem in a model file is reported as a ``ModelError`` naming the file,
the line (where it can be found), the key and what was expected.  Kind modules
read their parameters through ``Table`` so that every check says the same.
"""
from __future__ import annotations

import math
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable

import sympy as sp

from .expr import RESERVED_NAMES, ExprError, parse_expr

NAME_RE = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")   # used with fullmatch: `$` would accept a trailing newline
MAX_NAME = 48                                     # C prefix of every generated symbol
MAX_TEXT = 400                                    # free text (title, names of targets, ...)
MAX_FILE_BYTES = 1 << 20

# Units a model may declare, per quantity, with the factor to the first (SI or radian) one. Lengths stay in the
# model's unit (the papers use cm and mm); angles in degrees are converted to radians where a kind reads them.
UNITS = {
    "length": {"m": 1.0, "cm": 1e-2, "mm": 1e-3, "um": 1e-6, "in": 0.0254, "ft": 0.3048},
    "angle": {"rad": 1.0, "deg": math.pi / 180},
    "mass": {"kg": 1.0, "g": 1e-3},
    "time": {"s": 1.0, "ms": 1e-3},
    "force": {"N": 1.0},
}


class ModelError(Exception):
    """A model file is malformed: ``str(err)`` is the message for the user."""

    def __init__(self, path: str, key: str | None, expected: str, got: Any = None, line: int | None = None):
        self.path, self.key, self.expected, self.got, self.line = path, key, expected, got, line
        where = f"{path}:{line}" if line else str(path)
        what = f"key '{key}': " if key else ""
        shown = repr(got)
        tail = "" if got is None else f", got {shown if len(shown) <= 80 else shown[:60] + '...' + shown[-12:]}"
        super().__init__(f"{where}: {what}expected {expected}{tail}")


def _strip_comment(line: str) -> str:
    """The line without its TOML comment (a # outside quoted strings)."""
    quote, i = None, 0
    while i < len(line):
        ch = line[i]
        if quote:
            if ch == "\\" and quote == '"':
                i += 1            # skip the escaped character
            elif ch == quote:
                quote = None
        elif ch in "\"'":
            quote = ch
        elif ch == "#":
            return line[:i]
        i += 1
    return line


def _locate(text: str, key: str) -> int | None:
    """Best-effort line number of a dotted key (``a.b[2].c``) in TOML text.

    Walks the tables of the key in order (the k-th ``[[a.b]]`` for ``a.b[k]``);
    for a missing key it returns the line of the table it belongs in.
    """
    segs = re.findall(r"([A-Za-z_][\w-]*)(?:\[(\d+)\])?", key)
    lines = [_strip_comment(line) for line in text.splitlines()]   # a key named in a comment is not the key
    start, found = 0, None
    for depth, (name, index) in enumerate(segs):
        last = depth == len(segs) - 1
        header = re.compile(rf"^\s*\[\[?\s*([\w.\"]+\.)?{re.escape(name)}\s*\]")
        assign = re.compile(rf"(^|[\s{{,]){re.escape(name)}\s*=")
        hits = [i for i in range(start, len(lines)) if header.match(lines[i])]
        if index and len(hits) > int(index):
            start = found = hits[int(index)]
            continue
        if last:
            for i in range(start, len(lines)):
                if assign.search(lines[i]):
                    return i + 1
                if i > start and lines[i].lstrip().startswith("[") and found is not None:
                    break
            return hits[0] + 1 if hits else (None if found is None else found + 1)
        if hits:
            start = found = hits[0]
        else:
            for i in range(start, len(lines)):
                if assign.search(lines[i]):
                    start = found = i
                    break
    return None if found is None else found + 1


@dataclass
class Model:
    """A parsed model file.  ``data`` is the raw TOML; read it through ``root``."""

    path: Path
    display: str          # path as shown to users (relative where possible)
    text: str
    data: dict

    @property
    def root(self) -> "Table":
        return Table(self, "", self.data)

    @property
    def name(self) -> str:
        return self.root.name("name")

    @property
    def kind(self) -> str:
        return self.root.str("kind")

    def error(self, key: str | None, expected: str, got: Any = None) -> ModelError:
        return ModelError(self.display, key, expected, got, _locate(self.text, key) if key else None)

    def units(self, allowed: dict[str, str]) -> dict[str, str]:
        """The ``[units]`` table, checked: ``allowed`` maps each quantity the kind knows to its default unit.

        An angle unit other than ``rad`` is accepted only where the kind converts it (it lists ``"angle": "rad"``
        with ``angle_deg`` support by reading :meth:`angle_scale`)."""
        t = self.root.table("units", default={})
        t.check_keys(allowed)
        out = {}
        for q, default in allowed.items():
            v = t.str(q, default=default)
            if v not in UNITS[q]:
                raise t.error(q, f"a {q} unit, one of {sorted(UNITS[q])}", v)
            out[q] = v
        return out

    def angle_scale(self) -> sp.Expr:
        """Radians per model angle unit: 1, or pi/180 for ``[units] angle = "deg"``."""
        t = self.root.table("units", default={})
        return sp.pi / 180 if t.str("angle", default="rad") == "deg" else sp.Integer(1)


def load_model(path: str | Path, root: Path | None = None) -> Model:
    path = Path(path)
    try:
        display = str(path.resolve().relative_to((root or Path.cwd()).resolve()))
    except ValueError:
        display = str(path)
    if not path.is_file():
        raise ModelError(display, None, "an existing model file (.toml)")
    try:
        raw = path.read_bytes()
    except OSError as e:
        raise ModelError(display, None, f"a readable file ({e.strerror})") from None
    if len(raw) > MAX_FILE_BYTES:
        raise ModelError(display, None, f"a model file of at most {MAX_FILE_BYTES} bytes", len(raw))
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        line = raw[:e.start].count(b"\n") + 1
        raise ModelError(display, None, f"UTF-8 text (byte {e.start} is not)", line=line) from None
    try:
        data = tomllib.loads(text)
    except (tomllib.TOMLDecodeError, RecursionError, ValueError) as e:
        m = re.search(r"line (\d+)", str(e))
        msg = (str(e).split(" (at line")[0][:200] if isinstance(e, tomllib.TOMLDecodeError)
               else "a number with more than 4300 digits" if "digits" in str(e) else "nested too deeply")
        raise ModelError(display, None, f"valid TOML ({msg})", line=int(m.group(1)) if m else None) from None
    model = Model(path, display, text, data)
    model.name, model.kind  # validate the two keys every model has
    return model


class Table:
    """A TOML table with a dotted path; typed getters raise located ModelErrors."""

    def __init__(self, model: Model, path: str, data: Any):
        self.model, self.path, self.data = model, path, data

    def key(self, k: str | int) -> str:
        if isinstance(k, int):
            return f"{self.path}[{k}]"
        return f"{self.path}.{k}" if self.path else k

    def error(self, k, expected, got=None) -> ModelError:
        return self.model.error(self.key(k), expected, got)

    def has(self, k: str) -> bool:
        return isinstance(self.data, dict) and k in self.data

    def keys(self) -> list[str]:
        return list(self.data)

    def raw(self, k, default=...):
        if isinstance(self.data, dict) and k in self.data:
            return self.data[k]
        if isinstance(self.data, list) and isinstance(k, int) and k < len(self.data):
            return self.data[k]
        if default is ...:
            raise self.error(k, "this key to be present (it is required)")
        return default

    def check_keys(self, allowed: Iterable[str]) -> None:
        allowed = set(allowed)
        for k in self.data:
            if k not in allowed:
                raise self.error(k, f"one of the known keys {sorted(allowed)}", k)

    def table(self, k, default=...) -> "Table":
        v = self.raw(k, {} if default is not ... else ...)
        if not isinstance(v, dict):
            raise self.error(k, "a table", v)
        return Table(self.model, self.key(k), v)

    def tables(self, k) -> list["Table"]:
        v = self.raw(k)
        if not isinstance(v, list) or not all(isinstance(x, dict) for x in v) or not v:
            raise self.error(k, "a non-empty array of tables", v)
        return [Table(self.model, f"{self.key(k)}[{i}]", x) for i, x in enumerate(v)]

    def str(self, k, default=..., choices: Iterable[str] | None = None) -> str:
        v = self.raw(k, default)
        if not isinstance(v, str):
            raise self.error(k, "a string", v)
        if choices is not None and v not in choices:
            raise self.error(k, f"one of {sorted(choices)}", v)
        return v

    def name(self, k) -> str:
        v = self.str(k)
        if not NAME_RE.fullmatch(v) or len(v) > MAX_NAME:
            raise self.error(k, f"a C identifier of at most {MAX_NAME} characters (letters, digits, _; not "
                                "starting with a digit)", v[:60])
        return v

    def text(self, k, default=...) -> str:
        """Free text (a title, a target's name): one printable line of bounded length."""
        v = self.str(k, default)
        if len(v) > MAX_TEXT or not v.isprintable():
            raise self.error(k, f"one line of printable text, at most {MAX_TEXT} characters", v[:60])
        return v

    def float(self, k, default=..., positive: bool = False, nonnegative: bool = False,
              maximum: float = 1e100) -> float:
        v = self.raw(k, default)
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise self.error(k, "a number", v)
        if isinstance(v, int) and abs(v) > 10 ** 300:
            raise self.error(k, "a finite number", "a huge integer")
        if not math.isfinite(v):
            raise self.error(k, "a finite number", v)
        if positive and not v > 0:
            raise self.error(k, "a positive number", v)
        if nonnegative and v < 0:
            raise self.error(k, "a non-negative number", v)
        if abs(v) > maximum:
            raise self.error(k, f"a number of magnitude at most {maximum:g}", v)
        return float(v)

    def int(self, k, default=..., minimum: int | None = None, maximum: int = 10 ** 6) -> int:
        v = self.raw(k, default)
        if isinstance(v, bool) or not isinstance(v, int):
            raise self.error(k, "an integer", v)
        if minimum is not None and v < minimum:
            raise self.error(k, f"an integer >= {minimum}", v)
        if v > maximum:
            raise self.error(k, f"an integer <= {maximum}", v)
        return v

    def parameters(self) -> dict[str, sp.Expr]:
        """A table of named numbers (``[parameters]``) as exact values; names may not shadow the expression
        language's constants and functions (``pi = 3`` would silently change ``alpha = "pi/2"``)."""
        out = {}
        for k in self.keys():
            if not NAME_RE.fullmatch(k) or len(k) > MAX_NAME:
                raise self.error(k, f"a parameter name that is an identifier of at most {MAX_NAME} characters",
                                 k[:60])
            if k in RESERVED_NAMES:
                raise self.error(k, "a parameter name that is not a constant or function of expressions "
                                    f"({', '.join(sorted(RESERVED_NAMES))})", k)
            out[k] = exact(self.float(k))
        return out

    def bool(self, k, default=...) -> bool:
        v = self.raw(k, default)
        if not isinstance(v, bool):
            raise self.error(k, "true or false", v)
        return v

    def vector(self, k, length: int | None = None, default=...) -> list[float]:
        v = self.raw(k, default)
        ok = isinstance(v, list) and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v)
        if not ok:
            raise self.error(k, "an array of numbers", v)
        if length is not None and len(v) != length:
            raise self.error(k, f"an array of {length} numbers", f"{len(v)} numbers")
        if not all(abs(x) <= 1e100 if isinstance(x, int) else math.isfinite(x) and abs(x) <= 1e100 for x in v):
            raise self.error(k, "finite numbers of magnitude at most 1e100 only", v)
        return [float(x) for x in v]

    def matrix(self, k, rows: int, cols: int, default=...) -> list[list[float]]:
        v = self.raw(k, default)
        if not isinstance(v, list) or len(v) != rows:
            raise self.error(k, f"{rows} rows of {cols} numbers", v)
        sub = Table(self.model, self.key(k), v)
        return [sub.vector(i, cols) for i in range(rows)]

    def expr(self, k, symbols: dict[str, sp.Basic], default=...) -> sp.Expr:
        """A number, or a string expression over ``symbols`` (parsed without eval)."""
        v = self.raw(k, default)
        if isinstance(v, bool):
            raise self.error(k, "a number or an expression string", v)
        if isinstance(v, (int, float)):
            if isinstance(v, int) and abs(v) > 10 ** 15 or not math.isfinite(v) or abs(v) > 1e150:
                raise self.error(k, "a finite number of magnitude at most 1e150", v)
            return exact(v)
        if not isinstance(v, str):
            raise self.error(k, "a number or an expression string", v)
        try:
            return parse_expr(v, symbols)
        except ExprError as e:
            raise self.error(k, f"an expression over {sorted(symbols)} ({e})", v) from None


def exact(v: int | float) -> sp.Expr:
    """The exact decimal a TOML number spells (0.35 -> 7/20), so derivations stay exact."""
    if isinstance(v, int):
        return sp.Integer(v)
    return sp.Rational(repr(v))
