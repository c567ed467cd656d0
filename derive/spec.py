"""The typed spec: the only thing passed from a kind's derivation to the emitter.

A spec is a list of named symbolic functions.  Each function has documented
inputs (matrices of SymPy symbols) and outputs (matrices of SymPy expressions
in those symbols).  Arrays are row-major everywhere: an input or output of
shape (r, c) is a flat ``double[r*c]`` with element (i, j) at ``i*c + j``.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Any

import sympy as sp

# C keywords and names the emitter uses for its own locals (mg_*) and CSE temporaries (t0, t1, ...).
RESERVED = frozenset("""auto break case char const continue default do double else enum extern float for goto if
inline int long register restrict return short signed sizeof static struct switch typedef union unsigned void
volatile while ca""".split())


def _as_matrix(value) -> sp.Matrix:
    m = sp.Matrix(value) if not isinstance(value, sp.MatrixBase) else value
    return sp.ImmutableMatrix(m)


@dataclass(frozen=True)
class Input:
    """One input array; ``symbols`` holds one distinct SymPy Symbol per element."""

    name: str
    symbols: sp.ImmutableMatrix
    doc: str
    unit: str = ""
    # |every element| <= bound, checked on entry instead of finiteness (the function returns MECHGEN_EINPUT
    # otherwise); the emitter's output bound then holds for products of them (e.g. cosines and sines)
    bound: float | None = None

    def __post_init__(self):
        object.__setattr__(self, "symbols", _as_matrix(self.symbols))
        if not all(isinstance(s, sp.Symbol) for s in self.symbols):
            raise TypeError(f"input {self.name}: every element must be a Symbol")
        if self.bound is not None and not (0 < self.bound < 1e100):
            raise ValueError(f"input {self.name}: bound must be positive and finite")

    @property
    def shape(self) -> tuple[int, int]:
        return tuple(self.symbols.shape)

    @property
    def size(self) -> int:
        return self.symbols.rows * self.symbols.cols


@dataclass(frozen=True)
class Output:
    """One output array of SymPy expressions over the function's input symbols."""

    name: str
    expr: sp.ImmutableMatrix
    doc: str
    unit: str = ""

    def __post_init__(self):
        object.__setattr__(self, "expr", _as_matrix(self.expr))

    @property
    def shape(self) -> tuple[int, int]:
        return tuple(self.expr.shape)

    @property
    def size(self) -> int:
        return self.expr.rows * self.expr.cols


@dataclass(frozen=True)
class Function:
    """A named function ``outputs = f(inputs)``; becomes ``int <model>_<name>(...)`` in C."""

    name: str
    doc: str
    inputs: tuple[Input, ...]
    outputs: tuple[Output, ...]
    # Straight-line intermediate values (symbol, expression), in order: each expression may use the inputs and
    # the earlier steps, the outputs may use every step.  The emitter computes them once, in an order that
    # respects these dependencies, and never substitutes them back (for algorithms such as a structured linear
    # solve whose expanded form would be huge).
    steps: tuple[tuple[sp.Symbol, sp.Expr], ...] = ()
    # also in the single-precision pair of the kinds that have one (derive/emit.FLOAT_KINDS); False for a function
    # only a double-precision runtime uses
    single: bool = True

    def __post_init__(self):
        object.__setattr__(self, "inputs", tuple(self.inputs))
        object.__setattr__(self, "outputs", tuple(self.outputs))
        object.__setattr__(self, "steps", tuple((s, sp.sympify(e)) for s, e in self.steps))
        known = set()
        for i in self.inputs:
            overlap = known & set(i.symbols)
            if overlap:
                raise ValueError(f"{self.name}: symbols {sorted(map(str, overlap))} in two inputs")
            known |= set(i.symbols)
        for s, e in self.steps:
            if not isinstance(s, sp.Symbol) or s in known:
                raise ValueError(f"{self.name}: step {s} is not a new symbol")
            missing = e.free_symbols - known
            if missing:
                raise ValueError(f"{self.name}: step {s} uses {sorted(map(str, missing))}, not inputs or earlier steps")
            if not re.fullmatch(r"w\d+", str(s)):
                raise ValueError(f"{self.name}: step names are w<N>, got {s}")
            known.add(s)
        for o in self.outputs:
            free = set().union(*(e.free_symbols for e in o.expr)) if o.size else set()
            missing = free - known
            if missing:
                raise ValueError(
                    f"{self.name}.{o.name}: free symbols {sorted(map(str, missing))} are not inputs")
        names = [a.name for a in (*self.inputs, *self.outputs)]
        if len(set(names)) != len(names):
            raise ValueError(f"{self.name}: argument names repeat: {names}")
        for n in [self.name, *names]:
            if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", n) or n in RESERVED or re.fullmatch(r"mg_\w*|t\d+", n):
                raise ValueError(f"{self.name}: {n!r} is not usable as a C name (reserved: C keywords, mg_*, t<N>)")


@dataclass(frozen=True)
class Spec:
    """Everything derived from one model file."""

    model: str                 # C prefix and folder name
    kind: str
    source: str                # model file path, relative to the project
    source_hash: str           # content hash (runtime/freshness.py): parsed model, derive code, templates, versions
    title: str
    units: dict[str, str]
    functions: tuple[Function, ...]
    metadata: dict[str, Any] = field(default_factory=dict)  # JSON-able; goes to the manifest
    notes: tuple[str, ...] = ()   # lines for the header comment (e.g. the parameter table baked in)

    def function(self, name: str) -> Function:
        for f in self.functions:
            if f.name == name:
                return f
        raise KeyError(f"{self.model} has no function {name!r}")
