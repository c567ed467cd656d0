"""mechgen runtime: load compiled generated code, run solvers, studies, reports and plots.

Importing it is cheap (no NumPy, no SymPy): ``runtime.load`` and the loader's errors are imported on first use.
"""
import os

# The runtime's dense problems are small (at most a few hundred rows): threaded BLAS only adds
# synchronisation on them (5-10x slower on 2 cores). Set before numpy loads; a user's setting wins.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

__all__ = ["load", "EvaluationError", "ModelNotFound", "ModelFileError"]


def __getattr__(name):
    if name in __all__:
        from . import loader
        return getattr(loader, name)
    raise AttributeError(f"module 'runtime' has no attribute {name!r}")
