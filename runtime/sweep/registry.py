"""The study registry and the ``[[sweeps]]`` declarations of model files.

A *study type* is code: a kind (``serial``, ``vgt``, ``pinching``), how its evaluations are indexed (a grid of
named axes, or n random samples), its options with defaults, and four functions: ``evaluate`` (one chunk,
on a worker), ``summarise`` and ``plot`` (the whole result, on the client).  Each kind's study types live in
``runtime/<kind>/sweep.py`` as ``STUDIES``.

A *study* is data, declared in the model file::

    [[sweeps]]
    name = "workspace"          # what `mechgen sweep MODEL --study NAME` calls it
    type = "workspace"          # a study type of the model's kind
    chunk = 64                  # evaluations per task (optional: the type's default)
    [sweeps.grid]               # grid types: axes, each {from, to, count} or {values = [...]} or one number
    x = { from = -10.0, to = 10.0, count = 21 }
    [sweeps.options]            # the type's options (optional)

Random types take ``n`` and ``seed`` instead of ``grid``.  The first ``[[sweeps]]`` table is the default study.
"""
from __future__ import annotations

import importlib
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from .grid import MAX_EVALUATIONS, Axis, Grid, GridError, linspace_axis

KIND_MODULES = {"serial": "runtime.serial.sweep", "vgt": "runtime.vgt.sweep", "pinching": "runtime.pinching.sweep"}


@dataclass(frozen=True)
class Study:
    """A study type.  ``axes``: grid axis name -> default values (tuple; strings for categorical axes);
    ``options``: option name -> default (its type is the default's type)."""
    kind: str
    type: str
    doc: str
    sampling: str                    # "grid" or "random"
    evaluate: Callable               # (model_ref: str, params: dict, start, stop) -> dict of equal-length columns
    summarise: Callable              # (table: pyarrow.Table, params) -> JSON-able dict
    plot: Callable                   # (table, params, out_dir: Path, stem: str) -> list of paths
    chunk: int                       # default evaluations per task (>= ~1 s of work: overhead <= 1 %)
    unit: str = "evaluations"        # what one evaluation is, for the progress bar ("poses", "runs")
    axes: dict = field(default_factory=dict)
    options: dict = field(default_factory=dict)
    n: int = 0                       # default sample count (random types)
    check: Callable | None = None    # (plan: dict) -> None, raises ValueError on a bad option or axis value


def studies_of(kind: str) -> dict[str, Study]:
    if kind not in KIND_MODULES:
        return {}
    try:
        return importlib.import_module(KIND_MODULES[kind]).STUDIES
    except ModuleNotFoundError as e:
        if e.name != KIND_MODULES[kind]:
            raise
        return {}                       # a kind without sweep studies


def study_type(kind: str, type_name: str) -> Study:
    s = studies_of(kind).get(type_name)
    if s is None:
        raise KeyError(f"no study type {type_name!r} for kind {kind!r} (known: {sorted(studies_of(kind))})")
    return s


@dataclass
class Declaration:
    """A ``[[sweeps]]`` entry, validated: the study it runs and its parameters (before CLI overrides)."""
    name: str
    study: Study
    chunk: int
    grid: dict[str, Axis]            # grid types: axis name -> Axis (every axis of the type)
    options: dict
    n: int
    seed: int


class DeclarationError(ValueError):
    """A malformed ``[[sweeps]]`` entry: ``str(err)`` names the file, the line, the key and what was expected."""


def _locate(text: str, key: str) -> int | None:
    """The line of a key such as ``sweeps[1].grid.x`` in TOML text (best effort; None if not found): the
    k-th ``[[sweeps]]`` header, then the sub-table header or assignment of each further segment."""
    import re
    segs = re.findall(r"([A-Za-z_][\w-]*)(?:\[(\d+)\])?", key)
    lines = text.splitlines()
    start, found, table = 0, None, ""
    for depth, (name, index) in enumerate(segs):
        table = f"{table}.{name}" if table else name
        header = re.compile(rf"^\s*\[\[?\s*{re.escape(table)}\s*\]\]?\s*(#.*)?$")
        hits = [i for i in range(start, len(lines)) if header.match(lines[i])]
        if index:
            if len(hits) <= int(index):
                return None if found is None else found + 1
            start = found = hits[int(index)]
            continue
        assign = re.compile(rf"(^|[\s{{,]){re.escape(name)}\s*=")
        for i in range(start, len(lines)):
            if i > start and re.match(r"^\s*\[\[", lines[i]) and found is not None:
                break                          # the next entry of the array of tables
            if assign.search(lines[i]) or header.match(lines[i]):
                found = start = i
                break
        else:
            return None if found is None else found + 1
    return None if found is None else found + 1


class _Table:
    """Typed access to a parsed TOML table with located errors (standard library only: the runtime reads
    sweep declarations without importing derive/ or SymPy)."""

    def __init__(self, display: str, text: str, path: str, data):
        self.display, self.text, self.path, self.data = display, text, path, data

    def key(self, k) -> str:
        return f"{self.path}[{k}]" if isinstance(k, int) else (f"{self.path}.{k}" if self.path else k)

    def error(self, k, expected: str, got=None) -> DeclarationError:
        key = self.key(k)
        line = _locate(self.text, key)
        where = f"{self.display}:{line}" if line else self.display
        tail = "" if got is None else f", got {got!r}"
        return DeclarationError(f"{where}: key '{key}': expected {expected}{tail}")

    def has(self, k) -> bool:
        return isinstance(self.data, dict) and k in self.data

    def raw(self, k, default=...):
        if self.has(k):
            return self.data[k]
        if default is ...:
            raise self.error(k, "this key to be present (it is required)")
        return default

    def check_keys(self, allowed) -> None:
        allowed = set(allowed)
        for k in self.data:
            if k not in allowed:
                raise self.error(k, f"one of the known keys {sorted(allowed)}", k)

    def table(self, k, default=...) -> "_Table":
        v = self.raw(k, {} if default is not ... else ...)
        if not isinstance(v, dict):
            raise self.error(k, "a table", v)
        return _Table(self.display, self.text, self.key(k), v)

    def tables(self, k) -> list:
        v = self.raw(k)
        if not isinstance(v, list) or not v or not all(isinstance(x, dict) for x in v):
            raise self.error(k, "a non-empty array of tables ([[sweeps]])", v)
        return [_Table(self.display, self.text, f"{self.key(k)}[{i}]", x) for i, x in enumerate(v)]

    def str(self, k, default=..., choices=None) -> str:
        v = self.raw(k, default)
        if not isinstance(v, str):
            raise self.error(k, "a string", v)
        if choices is not None and v not in choices:
            raise self.error(k, f"one of {sorted(choices)}", v)
        return v

    def name(self, k) -> str:
        v = self.str(k)
        if not (v.isascii() and v.replace("_", "a").isalnum() and not v[0].isdigit() and len(v) <= 64):
            raise self.error(k, "a name of letters, digits and _ (not starting with a digit)", v)
        return v

    def float(self, k, default=...) -> float:
        v = self.raw(k, default)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise self.error(k, "a finite number", v)
        return float(v)

    def int(self, k, default=..., minimum=None) -> int:
        v = self.raw(k, default)
        if isinstance(v, bool) or not isinstance(v, int):
            raise self.error(k, "an integer", v)
        if minimum is not None and v < minimum:
            raise self.error(k, f"an integer >= {minimum}", v)
        return v

    def vector(self, k) -> list[float]:
        v = self.raw(k)
        if not (isinstance(v, list) and all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                            and math.isfinite(x) for x in v)):
            raise self.error(k, "an array of finite numbers", v)
        return [float(x) for x in v]


def _axis(table, name: str, default: tuple) -> Axis:
    categorical = isinstance(default[0], str)
    v = table.raw(name)
    if categorical:
        vals = v if isinstance(v, list) else [v]
        if not vals or not all(isinstance(x, str) and x for x in vals):
            raise table.error(name, "a non-empty string or array of non-empty strings", v)
        return Axis(name, tuple(vals))
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        return Axis(name, (table.float(name),))
    if not isinstance(v, dict):
        raise table.error(name, "a number, {from = A, to = B, count = N} or {values = [...]}", v)
    t = table.table(name)
    if t.has("values"):
        t.check_keys(["values"])
        vals = t.vector("values")
        if not vals:
            raise t.error("values", "at least one value", vals)
        return Axis(name, tuple(vals))
    t.check_keys(["from", "to", "count"])
    try:
        return linspace_axis(name, t.float("from"), t.float("to"), t.int("count", minimum=1))
    except GridError as e:
        raise t.error("count", str(e).split(": ", 1)[-1]) from None


def declarations(model_file) -> list[Declaration]:
    """The validated ``[[sweeps]]`` of a model file (empty when it has none).  Raises DeclarationError (located)."""
    import tomllib
    from ..freshness import display_path
    path = Path(model_file)
    display = display_path(path)
    try:
        text = path.read_text(encoding="utf-8")
        data = tomllib.loads(text)
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError, RecursionError, ValueError) as e:
        raise DeclarationError(f"{display}: expected a readable TOML model file ({e})") from None
    root = _Table(display, text, "", data)
    if not root.has("sweeps"):
        return []
    kind = root.str("kind")
    types = studies_of(kind)
    if not types:
        raise root.error("sweeps", f"no [[sweeps]]: kind {kind!r} has no sweep study types")
    out, seen = [], set()
    for t in root.tables("sweeps"):
        t.check_keys(["name", "type", "chunk", "grid", "options", "n", "seed"])
        name = t.name("name")
        if name in seen:
            raise t.error("name", "a name not used by another [[sweeps]] entry", name)
        seen.add(name)
        study = types.get(t.str("type", choices=types))
        chunk = t.int("chunk", default=study.chunk, minimum=1)
        grid: dict[str, Axis] = {}
        if study.sampling == "grid":
            if t.has("n") or t.has("seed"):
                raise t.error("n" if t.has("n") else "seed", f"no n or seed: {study.type} is a grid study")
            g = t.table("grid", default={})
            g.check_keys(study.axes)
            grid = {a: _axis(g, a, d) if g.has(a) else Axis(a, tuple(d)) for a, d in study.axes.items()}
            size = Grid(tuple(grid.values())).size
            if size > MAX_EVALUATIONS:
                raise t.error("grid", f"at most {MAX_EVALUATIONS} grid points", size)
            n, seed = size, 0
        else:
            if t.has("grid"):
                raise t.error("grid", f"no grid: {study.type} draws n random samples")
            n = t.int("n", default=study.n, minimum=1)
            if n > MAX_EVALUATIONS:
                raise t.error("n", f"at most {MAX_EVALUATIONS}", n)
            seed = t.int("seed", default=0, minimum=0)
            if seed >= 2 ** 20:
                raise t.error("seed", "an integer < 2^20", seed)
        o = t.table("options", default={})
        o.check_keys(study.options)
        options = dict(study.options)
        for k, d in study.options.items():
            if o.has(k):
                options[k] = (o.float(k) if isinstance(d, float) else o.int(k) if isinstance(d, int)
                              else o.str(k) if isinstance(d, str) else o.raw(k))
        out.append(Declaration(name, study, chunk, grid, options, n, seed))
    return out
