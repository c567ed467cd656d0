"""Pinching dynamics straight from the SymPy spec (lambdified to NumPy), integrated by SciPy.

The slow, independent reference route: it never touches the generated C or CasADi code.  Used by the tests
(as an oracle for the generated code) and by bench/bench_pinching.py (as the SciPy ``solve_ivp`` baseline).
The algorithm is the one of runtime/c/pinching_sim.c, written in NumPy.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import sympy as sp

from derive import pinching
from derive.model import load_model

ROOT = Path(__file__).resolve().parent.parent


class Lambdified:
    """``f.name(*inputs)`` for every spec function, as NumPy arrays shaped like the spec's outputs."""

    def __init__(self, model_path: str | Path, spec=None):
        """``spec``: the model's derived spec when the caller has it already (a derivation takes tens of s)."""
        self.spec = spec or pinching.derive(load_model(model_path, root=ROOT))
        self.meta = self.spec.metadata
        for fn in self.spec.functions:
            args = [list(i.symbols) for i in fn.inputs]
            outs = [o.expr for o in fn.outputs]
            raw = sp.lambdify(args, outs, "numpy", cse=True)
            shapes = [o.shape for o in fn.outputs]

            def call(*xs, _raw=raw, _shapes=shapes):
                res = [np.array(r, dtype=float).reshape(sh) for r, sh in zip(_raw(*xs), _shapes)]
                return res[0] if len(res) == 1 else tuple(res)

            setattr(self, fn.name, call)


def initialise(f: Lambdified, q0=None, s0=None, tol=1e-14, iters=30):
    """Minimum-norm Newton on (Q1, Q2, T1, T2) over the coordinates the model lets move."""
    meta = f.meta
    z = np.array(list(meta["q0"] if q0 is None else q0) + list(meta["s0"] if s0 is None else s0), float)
    free = np.array(meta["adjust"], bool)
    nq = len(meta["q0"])
    for _ in range(iters):
        res = f.constraint_residual(z[:nq], z[nq:], np.zeros(2)).ravel()
        g = res[[0, 1, 4, 5]]
        if np.max(np.abs(g)) < tol:
            break
        G = f.contact_jacobian(z[:nq], z[nq:])[:, free]
        z[free] -= np.linalg.lstsq(G, g, rcond=1e-12)[0]   # minimum-norm least squares: any adjust set
    q, s = z[:nq], z[nq:]
    n1 = meta["finger_dofs"][0]
    p0 = np.array([q[:n1].sum(), q[n1:nq - 3].sum()])
    rbar0 = f.constraint_residual(q, s, np.zeros(2)).ravel()[2:4]
    return q, s, p0, rbar0


def accelerations(f: Lambdified, q, s, u, p0, rbar0, alpha, beta):
    """One KKT solve: (u', [f1, f2, lambda1, lambda2]) with Baumgarte stabilisation."""
    M = f.mass_matrix(q)
    A = f.constraint_jacobian(q, s)
    rhs_dyn = f.forcing(q, u).ravel() + f.control(q, u, p0).ravel()
    phi = f.constraint_residual(q, s, rbar0).ravel()[:4]
    rhs_con = -f.constraint_bias(q, s, u).ravel() - 2 * alpha * (A @ u) - beta ** 2 * phi
    n = len(q)
    K = np.zeros((n + 4, n + 4))
    K[:n, :n], K[:n, n:], K[n:, :n] = M, A.T, A
    x = np.linalg.solve(K, np.concatenate([rhs_dyn, rhs_con]))
    return x[:n], x[n:]


def rhs(f: Lambdified, p0, rbar0, alpha, beta):
    n = len(f.meta["q0"])

    def ode(t, z):
        q, s, u = z[:n], z[n:n + 2], z[n + 2:]
        ud, _ = accelerations(f, q, s, u, p0, rbar0, alpha, beta)
        return np.concatenate([u, f.s_rate(q, s, u).ravel(), ud])

    return ode
