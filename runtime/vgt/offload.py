"""Python side of runtime/c/vgt_offload.c: the all-solutions kernels (not needed by a controller)."""
from __future__ import annotations

import numpy as np


class Kernels:
    """The numeric kernels of runtime/c/vgt_offload.c for back-substitution and polishing (same algorithms as the
    NumPy functions above, which stay as the ``reference`` method): one C call over all candidates."""

    def __init__(self):
        from .. import native
        self.ffi, self.lib = native.ffi, native.lib()

    def _d(self, a):
        return self.ffi.from_buffer("double[]", a)

    def back_substitute(self, kr, y3):
        kr = np.ascontiguousarray(kr, dtype=float)
        y3 = np.ascontiguousarray(y3, dtype=complex).ravel()
        n = y3.size
        z = np.empty((n, 32, 6), complex)
        res = np.empty((n, 32))
        if n:
            self.lib.mg_vgt_back_substitute(n, self._d(kr), self._d(y3), self._d(z), self._d(res))
        return z, res

    def newton(self, kr, z, iterations=25):
        """(z polished, max relative residual of (4) per row)."""
        kr = np.ascontiguousarray(kr, dtype=float)
        z = np.array(z, dtype=complex, order="C").reshape(-1, 6)
        res = np.empty(z.shape[0])
        if z.shape[0]:
            self.lib.mg_vgt_newton_biquadratic(z.shape[0], self._d(kr), self._d(z), iterations, self._d(res))
        return z, res

    def angles(self, z, offsets):
        """(2 atan z + offsets, near-real mask): the angles of rows of rotated half-angles, in C."""
        z = np.ascontiguousarray(z, dtype=complex).reshape(-1, 6)
        out = np.empty_like(z)
        mask = np.empty(z.shape[0], np.intc)
        if z.shape[0]:
            self.lib.mg_vgt_angles(z.shape[0], self._d(z), self._d(np.ascontiguousarray(offsets, dtype=float)),
                                   self._d(out), self.ffi.from_buffer("int[]", mask))
        return out, mask.astype(bool)

    def residual(self, kr, z):
        kr = np.ascontiguousarray(kr, dtype=float)
        z = np.ascontiguousarray(z, dtype=complex).reshape(-1, 6)
        res = np.empty((z.shape[0], 6))
        if z.shape[0]:
            self.lib.mg_vgt_biquadratic_residual(z.shape[0], self._d(kr), self._d(z), self._d(res))
        return res

    def eliminant_roots(self, p, q, starts, max_sweeps=30, tol=1e-8):
        """Ehrlich-Aberth on the 128 roots of det (18) from starts (128 complex): (roots, converged mask,
        report dict)."""
        p = np.ascontiguousarray(p, dtype=float)
        q = np.ascontiguousarray(q, dtype=float)
        y3 = np.array(starts, dtype=complex).ravel()
        if y3.size != 128:
            raise ValueError(f"need 128 start points, got {y3.size}")
        mask = np.zeros(128, np.intc)
        rep = self.ffi.new("mg_roots_report *")
        self.lib.mg_vgt_eliminant_roots(self._d(p), self._d(q), self._d(y3), max_sweeps, tol,
                                        self.ffi.from_buffer("int[]", mask), rep)
        return y3, mask.astype(bool), {"status": rep.status, "sweeps": rep.iterations,
                                       "converged": rep.converged, "evaluations": rep.evaluations}

    def recover_all(self, kr, y3):
        """The distinct solutions (rows of 6 rotated half-angles) recovered in C from the 128 roots y3."""
        kr = np.ascontiguousarray(kr, dtype=float)
        y3 = np.ascontiguousarray(y3, dtype=complex).ravel()
        z = np.empty((128, 6), complex)
        rep = self.ffi.new("mg_vgt_solve_report *")
        self.lib.mg_vgt_recover_all(self._d(kr), self._d(y3), self._d(z), rep)
        return z[:rep.found].copy(), {"status": rep.status, "found": rep.found, "overflow": rep.overflow,
                                      "first_pass": rep.first_pass, "unclaimed": rep.unclaimed,
                                      "newton_runs": rep.newton_runs}

    def continue_all(self, kr, z, max_iter=6):
        """(z at this pose, ok): Newton on (4) from the solutions z of a nearby pose; ok when every row
        converged to a different solution."""
        kr = np.ascontiguousarray(kr, dtype=float)
        z = np.array(z, dtype=complex, order="C").reshape(-1, 6)
        d = self.ffi.new("int *")
        st = self.lib.mg_vgt_continue_all(self._d(kr), z.shape[0], self._d(z), max_iter, d)
        return z, st == 0

    def homotopy(self, kr0, z0, kr):
        """The distinct solutions at kr by the parameter homotopy from the 128 solutions z0 at kr0 (in C),
        and the report as a dict."""
        kr0 = np.ascontiguousarray(kr0, dtype=float)
        kr = np.ascontiguousarray(kr, dtype=float)
        z0 = np.ascontiguousarray(z0, dtype=complex).reshape(128, 6)
        z = np.empty((128, 6), complex)
        rep = self.ffi.new("mg_vgt_homotopy_report *")
        self.lib.mg_vgt_solve_homotopy(self._d(kr0), self._d(z0), self._d(kr), self._d(z), rep)
        return z[:rep.found].copy(), {"status": rep.status, "found": rep.found, "failed": rep.failed,
                                      "retracked": rep.retracked, "steps": rep.steps, "rejected": rep.rejected,
                                      "evaluations": rep.evaluations}

    def refine_roots(self, M, lam, steps=3):
        lam = np.array(lam[np.isfinite(lam)], dtype=complex)
        if lam.size:
            M = np.ascontiguousarray(M, dtype=float)
            work = np.empty(lam.size, complex)
            self.lib.mg_vgt_det_refine(lam.size, M.shape[0] - 1, M.shape[1], self._d(M), self._d(lam), steps,
                                       self._d(work))
        return lam

    def deflated_newton(self, M, lam, known, counts, steps=15):
        lam = np.array(lam, dtype=complex).ravel()
        known = np.ascontiguousarray(known, dtype=complex).ravel()
        counts = np.ascontiguousarray(counts, dtype=float).ravel()
        if lam.size:
            M = np.ascontiguousarray(M, dtype=float)
            self.lib.mg_vgt_det_deflated(lam.size, M.shape[0] - 1, M.shape[1], self._d(M), self._d(lam),
                                         known.size, self._d(known) if known.size else self.ffi.NULL,
                                         self._d(counts) if counts.size else self.ffi.NULL, steps)
        return lam


STATE = 54 + 12 * 128          # MG_VGT_STATE: k[54] (rotated k_ij), then z[128 x 6] complex as (re, im) pairs


def state_of(kr, z):
    """A pose's state for mg_vgt_warm_step: its rotated k_ij and 128 solutions packed in one array."""
    return np.concatenate([np.asarray(kr, dtype=float).ravel(),
                           np.ascontiguousarray(z, dtype=complex).view(float).ravel()])


class WarmStep:
    """mg_vgt_warm_step for one model: a warm step along a trajectory in one C call (pose -> k_ij, the
    continuation of the previous pose's 128 solutions, the real ones polished on (3), sorted)."""

    def __init__(self, m, offsets, scale):
        from .. import native
        from .controller import Native
        self.ffi, self.lib = native.ffi, native.lib()
        self.nat = Native(m)                 # owns the mg_vgt_model the step points to
        wm = self.ffi.new("mg_vgt_warm_model *")
        wm.model = self.nat.model
        self._k_fn = self.ffi.cast("mg_vgt_k_fn", m.fnptr("biquadratic_coefficients"))
        wm.biquadratic_coefficients = self._k_fn
        wm.offsets = [float(a) for a in offsets]
        wm.scale = float(scale)
        self.wm = wm
        self.rep = self.ffi.new("mg_vgt_warm_report *")
        self._dt, self._it = self.ffi.typeof("double[]"), self.ffi.typeof("int[]")

    def __call__(self, pose, prev, before=None, before2=None):
        """(status, state, real rows (128 x 13: angles, lengths, residual), info (128 x 2: row of z, zero-length
        mask), report) for pose (4x4, a rotation part that is one) from the previous pose's state and,
        optionally, the two states before it (the predictors)."""
        fb, d = self.ffi.from_buffer, self._dt
        state = np.empty(STATE)
        real = np.empty((128, 13))
        info = np.empty((128, 2), np.intc)
        st = self.lib.mg_vgt_warm_step(self.wm, fb(d, pose), fb(d, prev),
                                       self.ffi.NULL if before is None else fb(d, before),
                                       self.ffi.NULL if before2 is None else fb(d, before2),
                                       fb(d, state), fb(d, real), fb(self._it, info), self.rep)
        return st, state, real, info, self.rep
