"""An NLP for IPOPT whose expensive constraints are one small function applied at many instances (knots).

A collocation OCP evaluates the same generated function (the arm's inverse dynamics, the pinching KKT residual)
at every knot and midpoint, each instance on its own few decision variables.  Letting CasADi differentiate the
whole NLP (``expand`` and a global SX Hessian) builds a graph of millions of nodes for it: seconds of set-up
per solve and tens of milliseconds per Hessian (docs/ocp.md has the measurements).  Here the derivatives are
taken **once per kind** on the small function (its SX Jacobian and the Hessian of mu' F(z)), evaluated with
``map`` over the instances, and scattered into the NLP's sparse Jacobian and Hessian by constant 0/1 matrices;
everything else in the NLP (linear and bilinear collocation constraints, the objective) is a small SX graph
differentiated by CasADi as usual.  IPOPT gets both through nlpsol's ``jac_g`` and ``hess_lag`` options: exact
derivatives, assembled.

    nlp = SparseNLP()
    Q = nlp.variable("Q", n, K + 1, lb=..., ub=..., init=...)      # SX symbols; nlp.index["Q"] their x indices
    nlp.constrain(Q[:, 1:] - Q[:, :-1] - ..., 0, 0)                 # differentiated globally (cheap terms only)
    nlp.constrain_each(F, zidx, 0, 0, plus=-U)                      # F(x[zidx[:, e]]) + plus[:, e], e = 0..ne-1
    nlp.minimize(f)
    r = nlp.solve({"tol": 1e-8, ...})
"""
from __future__ import annotations

import time

import casadi as ca
import numpy as np


def _bounds(v, shape):
    v = np.asarray(v, float)
    if v.ndim == 1 and v.size == shape[0] and shape[1] == 1:
        v = v[:, None]                          # a vector for a column
    return np.broadcast_to(v, shape).ravel(order="F")


def _scatter(nrow, ncol, rows, cols, triu=False):
    """The sparsity of the (summed) triplets and the constant matrix taking the triplet values to its nonzeros."""
    rows, cols = np.asarray(rows, np.int64), np.asarray(cols, np.int64)
    if triu:
        rows, cols = np.minimum(rows, cols), np.maximum(rows, cols)
    key = cols * nrow + rows                    # column-major order = CasADi's nonzero order
    uniq, inverse = np.unique(key, return_inverse=True)
    sp = ca.Sparsity.triplet(nrow, ncol, (uniq % nrow).tolist(), (uniq // nrow).tolist())
    m = ca.DM(ca.Sparsity.triplet(len(uniq), len(key), inverse.tolist(), list(range(len(key)))), 1.0)
    return sp, m


def _nonzeros(x):
    return ca.sparsity_cast(x, ca.Sparsity.dense(x.nnz(), 1))


class SparseNLP:
    def __init__(self):
        self.index: dict[str, np.ndarray] = {}
        self._syms, self._lbx, self._ubx, self._x0 = [], [], [], []
        self._g, self._lbg, self._ubg = [], [], []
        self._kinds = []
        self.nx = self.ng = 0
        self.f = ca.SX(0)

    def variable(self, name, rows, cols=1, lb=-np.inf, ub=np.inf, init=0.0):
        s = ca.SX.sym(name, rows, cols)
        self.index[name] = np.arange(self.nx, self.nx + rows * cols).reshape(cols, rows).T
        self.nx += rows * cols
        self._syms.append(s)
        for store, v in ((self._lbx, lb), (self._ubx, ub), (self._x0, init)):
            store.append(_bounds(v, (rows, cols)))
        return s

    def set_initial(self, name, value):
        i = list(self.index).index(name)
        self._x0[i] = _bounds(value, self.index[name].shape)

    def _rows(self, expr, lb, ub):
        rows = np.arange(self.ng, self.ng + expr.numel()).reshape(expr.shape[1], expr.shape[0]).T
        self.ng += expr.numel()
        self._lbg.append(_bounds(lb, expr.shape))
        self._ubg.append(_bounds(ub, expr.shape))
        return rows

    def constrain(self, expr, lb, ub):
        """lb <= expr <= ub elementwise; expr an SX expression of the variables, differentiated globally."""
        expr = ca.SX(expr)
        rows = self._rows(expr, lb, ub)
        self._g.append(ca.vec(expr))
        return rows

    def constrain_each(self, F, zidx, lb, ub, plus=None):
        """lb <= F(x[zidx[:, e]]) + plus[:, e] <= ub for every column e: F a casadi.Function of one input (nz)
        with one output (m); plus an SX expression (m x ne) of the variables or None."""
        zidx = np.asarray(zidx, np.int64)
        nz, ne = zidx.shape
        m = F.size1_out(0)
        if F.size1_in(0) != nz or F.size2_out(0) != 1:
            raise ValueError(f"{F.name()}: input of {F.size1_in(0)}, a column output; got z of {nz}")
        if any(len(set(zidx[:, e])) != nz for e in range(ne)):
            raise ValueError(f"{F.name()}: an instance uses a variable twice")
        placeholder = ca.SX.zeros(m, ne) if plus is None else ca.SX(plus)
        rows = self._rows(placeholder, lb, ub)
        self._g.append(ca.vec(placeholder))
        self._kinds.append((F, zidx, rows))
        return rows

    def minimize(self, f):
        self.f = ca.SX(f)

    # -- assembly -------------------------------------------------------------------------------------------------
    def build(self, hessian=True):
        """The MX NLP and its assembled jac_g / hess_lag functions (returned as a dict)."""
        x = ca.vertcat(*[ca.vec(s) for s in self._syms])
        g_rest = ca.vertcat(*self._g) if self._g else ca.SX(0, 1)
        sigma, lam = ca.SX.sym("sigma"), ca.SX.sym("lam", self.ng)
        rest = ca.Function("rest", [x], [self.f, g_rest])
        jac_rest = ca.Function("jac_rest", [x], [ca.jacobian(g_rest, x)])
        X, P, S, LAM = ca.MX.sym("x", self.nx), ca.MX.sym("p", 0), ca.MX.sym("lam_f"), ca.MX.sym("lam_g", self.ng)
        f, g = rest(X)
        J = jac_rest(X)
        H = None
        if hessian:
            hess_rest = ca.Function("hess_rest", [x, sigma, lam],
                                    [ca.triu(ca.hessian(sigma * self.f + ca.dot(lam, g_rest), x)[0])])
            H = hess_rest(X, S, LAM)
        for F, zidx, rows in self._kinds:
            nz, ne = zidx.shape
            m = F.size1_out(0)
            sym = ca.SX if F.is_a("SXFunction") else ca.MX
            z, mu = sym.sym("z", nz), sym.sym("mu", m)
            Fz = F(z)
            Jz = ca.jacobian(Fz, z)
            Z = ca.reshape(X[zidx.ravel(order="F").tolist()], nz, ne)
            sp, sc = _scatter(self.ng, 1, rows.ravel(order="F"), np.zeros(m * ne))
            g = g + ca.sparsity_cast(ca.mtimes(sc, ca.vec(F.map(ne)(Z))), sp)
            r, c = (np.array(a) for a in Jz.sparsity().get_triplet())
            sp, sc = _scatter(self.ng, self.nx, rows[r, :].ravel(order="F"), zidx[c, :].ravel(order="F"))
            Jmap = ca.Function(f"jac_{F.name()}", [z], [Jz]).map(ne)
            J = J + ca.sparsity_cast(ca.mtimes(sc, _nonzeros(Jmap(Z))), sp)
            if hessian:
                Hz = ca.triu(ca.hessian(ca.dot(mu, Fz), z)[0])
                r, c = (np.array(a) for a in Hz.sparsity().get_triplet())
                sp, sc = _scatter(self.nx, self.nx, zidx[r, :].ravel(order="F"), zidx[c, :].ravel(order="F"),
                                  triu=True)
                Hmap = ca.Function(f"hess_{F.name()}", [z, mu], [Hz]).map(ne)
                MU = ca.reshape(LAM[rows.ravel(order="F").tolist()], m, ne)
                H = H + ca.sparsity_cast(ca.mtimes(sc, _nonzeros(Hmap(Z, MU))), sp)
        out = {"nlp": {"x": X, "f": f, "g": g},
               "jac_g": ca.Function("jac_g", [X, P], [g, J]),
               "grad_f": ca.Function("grad_f", [X, P], [f, ca.gradient(f, X)])}
        if hessian:
            out["hess_lag"] = ca.Function("hess_lag", [X, P, S, LAM], [ca.triu(H)])
        return out

    def solve(self, ipopt: dict, plugin_options: dict | None = None) -> dict:
        """Build (timed in ``seconds`` with the solve), run IPOPT from the initial values, return the answer with
        the KKT residuals recomputed from the assembled functions."""
        from . import common

        exact = ipopt.get("hessian_approximation", "exact") == "exact"
        t0, c0 = time.perf_counter(), time.process_time()
        b = self.build(hessian=exact)
        opts = {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes", "jac_g": b["jac_g"],
                "grad_f": b["grad_f"], **({"hess_lag": b["hess_lag"]} if exact else {}), **(plugin_options or {}),
                **{f"ipopt.{k}": v for k, v in ipopt.items()}}
        solver = ca.nlpsol("ocp", "ipopt", b["nlp"], opts)
        setup = time.perf_counter() - t0
        lbx, ubx = np.concatenate(self._lbx), np.concatenate(self._ubx)
        lbg = np.concatenate(self._lbg) if self._lbg else np.zeros(0)
        ubg = np.concatenate(self._ubg) if self._ubg else np.zeros(0)
        x0 = np.clip(np.concatenate(self._x0), lbx, ubx)
        res = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
        seconds, cpu = time.perf_counter() - t0, time.process_time() - c0
        stats = solver.stats()
        x = np.array(res["x"]).ravel()
        gf = np.array(b["grad_f"](x, [])[1]).ravel()
        gv, Jv = b["jac_g"](x, [])
        kkt = common.kkt_residuals(gf, Jv.sparse(), np.array(gv).ravel(), np.array(res["lam_g"]).ravel(),
                                   np.array(res["lam_x"]).ravel(), x, lbx, ubx, lbg, ubg)
        return {"x": x, "f": float(res["f"]), "stats": stats, "kkt": kkt, "seconds": seconds, "cpu_seconds": cpu,
                "setup_seconds": setup, "success": bool(stats.get("success", False)),
                "status": stats.get("return_status", "unknown"), "iterations": int(stats.get("iter_count", -1)),
                "timings": {k: v for k, v in stats.items() if k.startswith(("t_wall_", "n_call_"))}}

    @staticmethod
    def summary(result) -> dict:
        """The keys every study reports about its solve (docs/ocp.md, JSON)."""
        return {"status": result["status"], "ipopt_success": result["success"], "objective": result["f"],
                "iterations": result["iterations"], "seconds": result["seconds"],
                "cpu_seconds": result["cpu_seconds"],
                "setup_seconds": result["setup_seconds"], "ipopt_timings": result["timings"],
                "max_constraint_violation": max(result["kkt"]["primal"], 0.0), "kkt": result["kkt"]}

    def value(self, result, name):
        return result["x"][self.index[name]]

    def reference_derivatives(self, x, lam_f, lam_g):
        """CasADi's own AD of the whole NLP (every kind inlined, one global SX graph) at a point: the Jacobian and
        the lower-triangle-free Hessian the assembled functions must equal (tests; slow for large NLPs)."""
        b = self.build(hessian=True)
        X = ca.SX.sym("x", self.nx)
        full = ca.Function("full", [b["nlp"]["x"]], [b["nlp"]["f"], b["nlp"]["g"]]).expand()
        f, g = full(X)
        lam = ca.SX.sym("lam", self.ng)
        ref = ca.Function("ref", [X, lam], [ca.jacobian(g, X), ca.triu(ca.hessian(lam_f * f + ca.dot(lam, g), X)[0])])
        J, H = ref(x, lam_g)
        Ja = b["jac_g"](x, [])[1]
        Ha = b["hess_lag"](x, [], lam_f, lam_g)
        return {"jacobian": (np.array(ca.densify(Ja)), np.array(ca.densify(J))),
                "hessian": (np.array(ca.densify(Ha)), np.array(ca.densify(H)))}
