"""What a sweep evaluates: grids of named axes, and counter-based random numbers.

A grid is an ordered list of axes; evaluation ``i`` is the point at C-order multi-index
``unravel_index(i, shape)``.  Random studies draw from :func:`uniform`, a counter-based generator: the
numbers of evaluation ``i`` depend only on the seed and ``i``, never on how the work was cut into chunks or
which worker ran them, so a sweep gives the same results on any scheduler and any chunk size.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np

MAX_EVALUATIONS = 10 ** 9        # refuse grids and sample counts beyond this (a typo, not a study)
MAX_AXIS_POINTS = 10 ** 6
_DECIMAL = re.compile(r"^[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d{1,3})?$")
_COUNT = re.compile(r"^\d{1,7}$")


class GridError(ValueError):
    """A malformed axis specification: the message names the axis and what was expected."""


@dataclass(frozen=True)
class Axis:
    name: str
    values: tuple                # floats, or strings for categorical axes (e.g. model names)

    def as_json(self) -> dict:
        return {"name": self.name, "values": list(self.values)}


def linspace_axis(name: str, start: float, stop: float, count: int) -> Axis:
    if not (math.isfinite(start) and math.isfinite(stop)):
        raise GridError(f"axis {name}: start and stop must be finite, got {start}, {stop}")
    if not (isinstance(count, int) and 1 <= count <= MAX_AXIS_POINTS):
        raise GridError(f"axis {name}: count must be an integer in [1, {MAX_AXIS_POINTS}], got {count!r}")
    if count == 1 and start != stop:
        raise GridError(f"axis {name}: one point needs start == stop, got {start}:{stop}:1")
    return Axis(name, tuple(float(v) for v in np.linspace(start, stop, count)))


def parse_axis(text: str, categorical: bool = False) -> Axis:
    """``NAME=START:STOP:COUNT`` (evenly spaced, ends included), ``NAME=V1,V2,...`` or ``NAME=V``."""
    name, eq, spec = text.partition("=")
    name = name.strip()
    if not eq or not name or not spec.strip():
        raise GridError(f"--grid {text!r}: expected NAME=START:STOP:COUNT or NAME=V1,V2,...")
    spec = spec.strip()
    if categorical:
        values = tuple(v.strip() for v in spec.split(","))
        if not all(values):
            raise GridError(f"--grid {text!r}: empty value")
        return Axis(name, values)
    if ":" in spec:
        parts = spec.split(":")
        if len(parts) != 3:
            raise GridError(f"--grid {text!r}: expected START:STOP:COUNT")
        if not (_DECIMAL.match(parts[0].strip()) and _DECIMAL.match(parts[1].strip())
                and _COUNT.match(parts[2].strip())):
            raise GridError(f"--grid {text!r}: START and STOP must be decimal numbers, COUNT a whole number")
        return linspace_axis(name, float(parts[0]), float(parts[1]), int(parts[2]))
    parts = [v.strip() for v in spec.split(",")]
    if not all(_DECIMAL.match(v) for v in parts) or len(parts) > MAX_AXIS_POINTS:
        raise GridError(f"--grid {text!r}: expected comma-separated decimal numbers")
    values = tuple(float(v) for v in parts)
    if not all(math.isfinite(v) for v in values):
        raise GridError(f"--grid {text!r}: every value must be finite")
    return Axis(name, values)


@dataclass(frozen=True)
class Grid:
    axes: tuple[Axis, ...]

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(len(a.values) for a in self.axes)

    @property
    def size(self) -> int:
        return int(math.prod(self.shape))

    def points(self, start: int, stop: int) -> dict[str, np.ndarray]:
        """The axis values of evaluations start..stop-1 (one array per axis)."""
        idx = np.unravel_index(np.arange(start, stop), self.shape)
        out = {}
        for a, i in zip(self.axes, idx):
            vals = np.array(a.values, dtype=object if isinstance(a.values[0], str) else float)
            out[a.name] = vals[i]
        return out

    def as_json(self) -> list[dict]:
        return [a.as_json() for a in self.axes]

    @classmethod
    def from_json(cls, data) -> "Grid":
        return cls(tuple(Axis(d["name"], tuple(d["values"])) for d in data))


_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)


def _splitmix64(x: np.ndarray) -> np.ndarray:
    z = x * _GOLDEN
    z = (z ^ (z >> np.uint64(30))) * _M1
    z = (z ^ (z >> np.uint64(27))) * _M2
    return z ^ (z >> np.uint64(31))


def uniform(seed: int, start: int, stop: int, dim: int) -> np.ndarray:
    """(stop - start, dim) numbers in [0, 1) for evaluations start..stop-1 of stream ``seed``.

    Entry (i, d) is SplitMix64 of the counter ((seed * 2^40 + i) * dim + d + 1) (twice mixed), as 53 bits:
    a pure function of (seed, i, d)."""
    if not (0 <= seed < 2 ** 20 and 0 <= start <= stop <= 2 ** 40 // max(dim, 1) and dim >= 1):
        raise ValueError(f"uniform: need 0 <= seed < 2^20, 0 <= start <= stop, dim >= 1; got {seed}, "
                         f"{start}, {stop}, {dim}")
    with np.errstate(over="ignore"):
        i = np.arange(start, stop, dtype=np.uint64)[:, None]
        d = np.arange(dim, dtype=np.uint64)[None, :]
        counter = (np.uint64(seed) << np.uint64(40) | i) * np.uint64(dim) + d + np.uint64(1)
        z = _splitmix64(_splitmix64(counter) ^ np.uint64(seed))
    return (z >> np.uint64(11)).astype(np.float64) * (1.0 / 2 ** 53)
