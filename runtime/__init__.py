"""mechgen runtime: load compiled generated code, run solvers, studies, reports and plots."""
import os

# The runtime's dense problems are small (at most a few hundred rows): threaded BLAS only adds
# synchronisation on them (5-10x slower on 2 cores). Set before numpy loads; a user's setting wins.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from .loader import EvaluationError, ModelNotFound, load  # noqa: E402

__all__ = ["load", "EvaluationError", "ModelNotFound"]
