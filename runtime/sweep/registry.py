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
from dataclasses import dataclass, field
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
        raise t.error("count", str(e)) from None


def declarations(model_file) -> list[Declaration]:
    """The validated ``[[sweeps]]`` of a model file (empty when it has none).  Raises ModelError (located)."""
    from derive.model import load_model
    model = load_model(model_file)
    root = model.root
    if not root.has("sweeps"):
        return []
    kind = model.kind
    types = studies_of(kind)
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
