"""mechgen runtime: load compiled generated code, run solvers, studies, reports and plots."""
from .loader import EvaluationError, ModelNotFound, load

__all__ = ["load", "EvaluationError", "ModelNotFound"]
