"""What every OCP study shares: failures, first-order optimality (KKT) residuals at IPOPT's answer, status text."""
from __future__ import annotations

import math

import casadi as ca
import numpy as np

from .. import native


class StudyFailed(RuntimeError):
    """A study could not be set up or run (e.g. no IK solution for a target to start from): exit 1."""


def kkt_residuals(opti: ca.Opti, sol) -> dict:
    """Stationarity, complementarity and primal feasibility of the NLP at ``sol``, recomputed from the problem.

    With CasADi's signs (lam_g > 0 where the upper bound is active, < 0 at the lower one): stationarity
    |grad f + J_gᵀ lam_g|_inf, relative to max(1, |grad f|_inf); complementarity max |lam_i| times the distance
    of g_i to the bound its sign points to; the primal violation max(lbg - g, g - ubg, 0), in the constraints'
    own units.
    """
    f = ca.Function("kkt", [opti.x], [ca.gradient(opti.f, opti.x), ca.jacobian(opti.g, opti.x), opti.g])
    gf, Jg, gv = f(sol.value(opti.x))
    grad_f = np.array(gf).ravel()
    J = Jg.sparse() if hasattr(Jg, "sparse") else np.array(Jg)
    lam = np.atleast_1d(np.array(sol.value(opti.lam_g), float).ravel())
    g = np.array(gv).ravel()
    lb = np.atleast_1d(np.array(sol.value(opti.lbg), float).ravel())
    ub = np.atleast_1d(np.array(sol.value(opti.ubg), float).ravel())
    stat = np.abs(grad_f + J.T @ lam).max()
    dist = np.where(lam > 0, ub - g, g - lb)
    dist = np.where(np.isfinite(dist), dist, 0.0)
    comp = float(np.max(np.abs(lam) * np.abs(dist))) if lam.size else 0.0
    primal = float(np.max(np.r_[lb - g, g - ub, 0.0][np.isfinite(np.r_[lb - g, g - ub, 0.0])]))
    return {"stationarity": float(stat / max(1.0, np.abs(grad_f).max())), "stationarity_abs": float(stat),
            "complementarity": comp, "primal": primal, "variables": int(grad_f.size), "constraints": int(g.size),
            "multipliers_sign_ok": bool(np.all((lam <= 1e-8) | (ub - lb > 0) | np.isclose(ub, lb)))}


def status_text(code: int) -> str:
    if code == 0:
        return "ok"
    return native.ffi.string(native.lib().mg_status_text(code)).decode()


def finite(obj):
    """A JSON-safe copy: NaN and infinities become None (no NaN reaches JSON)."""
    if isinstance(obj, dict):
        return {k: finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [finite(v) for v in obj]
    if isinstance(obj, (float, np.floating)):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj
