"""Byte-compile what mechgen and its tests import (run by `make setup`).

Installing with bytecode compiles all of site-packages (SciPy's, SymPy's and pyarrow's own test suites too): about
70 CPU-seconds on a 2-core machine, most of a fresh clone's set-up. Importing every module of derive/ and runtime/
and the libraries the tests use, with bytecode writing switched on, compiles only the ~2000 modules that are ever
loaded; a process started later with PYTHONDONTWRITEBYTECODE set still reads them (without them each process
compiles SymPy afresh: 5 s an import, not 1). A module imported lazily later and missed here only costs its own
compile.

    PYTHONDONTWRITEBYTECODE= python -m runtime.precompile
"""
from __future__ import annotations

import importlib
import pkgutil
import sys

# what the test suite and the benchmarks import beyond derive/ and runtime/ (optional ones may be missing)
LIBRARIES = ("sympy", "sympy.polys", "sympy.combinatorics", "mpmath", "numpy", "scipy.linalg", "scipy.optimize",
             "scipy.integrate", "scipy.spatial", "casadi", "matplotlib.pyplot", "jinja2", "cffi", "pytest", "xdist",
             "dask", "dask.array", "distributed", "pyarrow.parquet", "pinocchio")


def main() -> int:
    if sys.flags.dont_write_bytecode:
        print("precompile: PYTHONDONTWRITEBYTECODE is set; nothing written (run with PYTHONDONTWRITEBYTECODE=)",
              file=sys.stderr)
        return 1
    import derive
    import runtime
    names = list(LIBRARIES)
    for pkg in (derive, runtime):
        names += [m.name for m in pkgutil.walk_packages(pkg.__path__, pkg.__name__ + ".")
                  if not m.name.endswith("__main__")]
    missing = []
    for name in names:
        try:
            importlib.import_module(name)
        except Exception:   # an optional peer that is not installed (pinocchio) is only not precompiled
            missing.append(name)
    print(f"precompile: {len(sys.modules)} modules byte-compiled or current"
          + (f"; not importable: {', '.join(missing)}" if missing else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
