"""The independent route: the generated CasADi functions integrated by CasADi's CVODES.

Same equations as runtime/c/pinching_sim.c (KKT solve with Baumgarte terms, s' from ``s_rate``), but every number
comes from the CasADi rebuild of the spec (``generated/<model>/<model>_casadi.py``) and the integration from
SUNDIALS CVODES (BDF, Newton), so it shares neither code nor algorithm with the C runtime.  Consistent
initial values are computed here too (Newton over the CasADi functions) rather than taken from the C.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..loader import load


@dataclass
class CasadiResult:
    t: np.ndarray
    z: np.ndarray               # samples x (2 nq + 2)
    multipliers: np.ndarray     # samples x 4
    violation: np.ndarray       # max |phi| (6 residuals) per sample
    seconds: float              # wall time of the integrator call
    initial_q: np.ndarray
    initial_s: np.ndarray
    cpu_seconds: float = 0.0    # CPU time of this thread during the integrator call


def _ode(m, p0, rbar0, alpha, beta):
    """(z -> z', z -> lam) as CasADi expressions over an MX state."""
    nq = len(m.metadata["coordinates"])
    z = ca.MX.sym("z", 2 * nq + 2)
    q, s, u = z[:nq], z[nq:nq + 2], z[nq + 2:]
    M, rhs, A, bias, phi, sdot, _ = m.casadi("dynamics_terms")(q, s, u, p0, rbar0)
    phi = phi[:4]
    K = ca.vertcat(ca.horzcat(M, A.T), ca.horzcat(A, ca.MX.zeros(4, 4)))
    b = ca.vertcat(rhs, -bias - 2 * alpha * ca.mtimes(A, u) - beta ** 2 * phi)
    x = ca.solve(K, b)
    return z, ca.vertcat(u, sdot, x[:nq]), x[nq:]


def initial_state(m, tol=1e-14, iters=50, q0=None, s0=None):
    """Minimum-norm Newton on (Q1, Q2, T1, T2) over the free entries of (q, s), with CasADi's functions."""
    meta = m.metadata
    nq = len(meta["coordinates"])
    res_f, jac_f = m.casadi("constraint_residual"), m.casadi("contact_jacobian")
    z = np.array(list(meta["q0"] if q0 is None else q0) + list(meta["s0"] if s0 is None else s0), float)
    free = np.array(meta["adjust"], bool)
    for _ in range(iters):
        g = np.array(res_f(z[:nq], z[nq:], np.zeros(2))).ravel()[[0, 1, 4, 5]]
        if np.max(np.abs(g)) < tol:
            break
        G = np.array(jac_f(z[:nq], z[nq:]))[:, free]
        z[free] -= np.linalg.lstsq(G, g, rcond=1e-12)[0]   # minimum-norm least squares: any adjust set
    else:
        raise RuntimeError(f"{m.name}: CasADi initialisation did not converge (residual {np.max(np.abs(g)):.3g})")
    q, s = z[:nq], z[nq:]
    n1 = meta["finger_dofs"][0]
    p0 = np.array([q[:n1].sum(), q[n1:nq - 3].sum()])
    rbar0 = np.array(res_f(q, s, np.zeros(2))).ravel()[2:4]
    return q, s, p0, rbar0


def simulate(model, duration: float | None = None, sample_dt: float = 0.01, rtol: float = 1e-10,
             atol: float = 1e-12, method: str = "cvodes") -> CasadiResult:
    """``method="cvodes"`` (BDF, adaptive) or ``"rk4"`` (CasADi's fixed-step ``rk`` plugin at the model's step,
    the same scheme and Baumgarte gains as the C RK4, for like-for-like timing)."""
    m = load(model) if isinstance(model, str) or not hasattr(model, "casadi") else model
    sim = m.metadata["simulation"]
    duration = sim["duration"] if duration is None else duration
    q, s, p0, rbar0 = initial_state(m)
    nq = len(q)
    key = "adaptive_" if method == "cvodes" else ""
    z, zdot, lam = _ode(m, p0, rbar0, sim[key + "alpha"], sim[key + "beta"])
    grid = np.linspace(0.0, duration, int(round(duration / sample_dt)) + 1)
    if method == "cvodes":
        integ = ca.integrator("pinch", "cvodes", {"x": z, "ode": zdot}, 0.0, grid[1:],
                              {"abstol": atol, "reltol": rtol, "max_num_steps": 100000})
    elif method == "rk4":
        steps = max(1, int(round(duration / sim["step"])))    # over the whole horizon, not per output interval
        integ = ca.integrator("pinch", "rk", {"x": z, "ode": zdot}, 0.0, grid[1:],
                              {"number_of_finite_elements": steps})
    else:
        raise ValueError(f"method must be 'cvodes' or 'rk4', got {method!r}")
    z0 = np.concatenate([q, s, np.zeros(nq)])
    t0, c0 = time.perf_counter(), time.thread_time()
    out = integ(x0=z0)
    secs, cpu = time.perf_counter() - t0, time.thread_time() - c0
    zs = np.vstack([z0, np.array(out["xf"]).T])
    lam_f = ca.Function("lam", [z], [lam]).map(len(grid))
    lams = np.array(lam_f(zs.T)).T
    res_f = m.casadi("constraint_residual").map(len(grid))
    phi = np.array(res_f(zs[:, :nq].T, zs[:, nq:nq + 2].T, np.tile(rbar0, (len(grid), 1)).T)).T
    return CasadiResult(grid, zs, lams, np.max(np.abs(phi), axis=1), secs, q, s, cpu)
