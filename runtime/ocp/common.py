"""What every OCP study shares: failures, first-order optimality (KKT) residuals at IPOPT's answer, status text."""
from __future__ import annotations

import math

import numpy as np

from .. import native


class StudyFailed(RuntimeError):
    """A study could not be set up or run (e.g. no IK solution for a target to start from): exit 1."""


def kkt_residuals(grad_f, J, g, lam_g, lam_x, x, lbx, ubx, lbg, ubg) -> dict:
    """Stationarity, complementarity and primal feasibility of the NLP at IPOPT's answer, from the gradient
    ``grad_f``, the constraint Jacobian ``J`` (scipy sparse or array) and values ``g`` there.

    With CasADi's signs (a multiplier > 0 where the upper bound is active, < 0 at the lower one, for constraints
    and simple bounds alike): stationarity |grad f + J_gᵀ lam_g + lam_x|_inf, relative to max(1, |grad f|_inf);
    complementarity max |lam_i| times the distance to the bound its sign points to; the primal violation
    max(lb - g, g - ub, lbx - x, x - ubx, 0), in the constraints' own units.
    """
    stat = np.abs(grad_f + J.T @ lam_g + lam_x).max()

    def comp(lam, v, lb, ub):
        dist = np.where(lam > 0, ub - v, v - lb)
        return float(np.max(np.abs(lam) * np.abs(np.where(np.isfinite(dist), dist, 0.0)), initial=0.0))

    viol = np.r_[lbg - g, g - ubg, lbx - x, x - ubx, 0.0]
    return {"stationarity": float(stat / max(1.0, np.abs(grad_f).max())), "stationarity_abs": float(stat),
            "complementarity": max(comp(lam_g, g, lbg, ubg), comp(lam_x, x, lbx, ubx)),
            "primal": float(np.max(viol[np.isfinite(viol)])), "variables": int(x.size), "constraints": int(g.size),
            "multipliers_sign_ok": bool(np.all((lam_g <= 1e-8) | (ubg - lbg > 0) | np.isclose(ubg, lbg)))}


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
