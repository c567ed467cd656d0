"""Model files: loading, validation with located errors, and typed access.

Every problem in a model file is reported as a ``ModelError`` naming the file,
the line (where it can be found), the key and what was expected.  Kind modules
read their parameters through ``Table`` so that every check says the same.
"""
from __future__ import annotations

import hashlib
import math
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable

import sympy as sp

from .expr import ExprError, parse_expr

NAME_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


class ModelError(Exception):
    """A model file is malformed: ``str(err)`` is the message for the user."""

    def __init__(self, path: str, key: str | None, expected: str, got: Any = None, line: int | None = None):
        self.path, self.key, self.expected, self.got, self.line = path, key, expected, got, line
        where = f"{path}:{line}" if line else str(path)
        what = f"key '{key}': " if key else ""
        tail = "" if got is None else f", got {got!r}"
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

    def digest(self, extra: Iterable[bytes] = ()) -> str:
        h = hashlib.sha256(self.text.encode())
        for e in extra:
            h.update(e)
        return h.hexdigest()


def load_model(path: str | Path, root: Path | None = None) -> Model:
    path = Path(path)
    try:
        display = str(path.resolve().relative_to((root or Path.cwd()).resolve()))
    except ValueError:
        display = str(path)
    if not path.is_file():
        raise ModelError(display, None, "an existing model file (.toml)")
    text = path.read_text(encoding="utf-8")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        m = re.search(r"line (\d+)", str(e))
        raise ModelError(display, None, f"valid TOML ({e})", line=int(m.group(1)) if m else None) from None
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
        if not NAME_RE.match(v):
            raise self.error(k, "a C identifier (letters, digits, _; not starting with a digit)", v)
        return v

    def float(self, k, default=..., positive: bool = False, nonnegative: bool = False) -> float:
        v = self.raw(k, default)
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise self.error(k, "a number", v)
        if not math.isfinite(v):
            raise self.error(k, "a finite number", v)
        if positive and not v > 0:
            raise self.error(k, "a positive number", v)
        if nonnegative and v < 0:
            raise self.error(k, "a non-negative number", v)
        return float(v)

    def int(self, k, default=..., minimum: int | None = None) -> int:
        v = self.raw(k, default)
        if isinstance(v, bool) or not isinstance(v, int):
            raise self.error(k, "an integer", v)
        if minimum is not None and v < minimum:
            raise self.error(k, f"an integer >= {minimum}", v)
        return v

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
        if not all(math.isfinite(x) for x in v):
            raise self.error(k, "finite numbers only", v)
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
            if not math.isfinite(v):
                raise self.error(k, "a finite number", v)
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
