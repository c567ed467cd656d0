"""Every inverse-kinematics solution of the triple-octahedron VGT (Xu et al. 2001), numerically stable.

The paper eliminates to one polynomial of degree 128 in y3 = tan(theta3/2).  Expanding that polynomial
in double precision would be hopeless, so the elimination stops one step earlier:

1. the generated C gives the k_ij of eqs (4) for the pose, then the coefficient arrays of the 4x4
   Sylvester determinants (11)-(14) and the entries of the Bezout-Cayley matrix (16);
2. det (16) = p(y1, y3), degree 16 x 16, is interpolated exactly from its values on roots of unity
   (an orthogonal transform, so no conditioning is lost);
3. the Sylvester matrix (18) of p and q (eq. 12) in y1 is a 20x20 matrix polynomial in y3 whose rows
   have degrees 16 (4 rows) and 4 (16 rows).  Its determinant has degree sum = 128, and a
   column-degree companion linearisation of the transpose gives a 128x128 eigenvalue problem whose
   eigenvalues are the 128 roots y3 (counted with multiplicity) without ever forming the polynomial;
4. each y3 is back-substituted through the chain of quadratics of (4) (x1 and x3 from y3, then y1,
   x2, y2), which recovers *every* solution sharing a y3 (a repeated root of the eliminant), and all
   candidates are polished by Newton on (4) and then, for real ones, on the original distances (3).

The numeric kernels of step 4 (back-substitution, Newton on (4), Newton on det (18)) run in C
(runtime/c/vgt_offload.c, class Kernels) over all candidates in one call; the NumPy versions stay as the
``reference`` method.

Half-angles at infinity (an angle of pi) are avoided by solving in rotated half-angles
tan((angle - alpha)/2) with fixed generic offsets alpha (a real Moebius change of variable that keeps
the biquadratic form); the paper's own x, y are reported as None when they are infinite.
"""
from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla

NAME = "xu2001_triple_octahedron"
# Generic offsets of the six half-angle variables (psi1..3, theta1..3) [rad]: any values work except
# ones that put a solution exactly at infinity; these are fixed so that runs are reproducible.
# theta3's offset also decides the conditioning of the eigenproblem: its half-angle is the eigenvalue,
# and the leading coefficient matrix H of (18) is near-singular when a root is near infinity
# (theta3 near offset + pi).  In the paper's geometry theta3 = +-109.47 deg (the collapsed-top
# family) are 8-fold roots for every pose, so infinity is put at theta3 = 1 rad, away from them and
# from the (negative) real theta3: cond(H) ~ 1e3-1e4 on the test poses instead of 1e7-1e8, and the
# standard eigenproblem is accurate.
OFFSETS = np.array([0.4142, -0.7321, 1.2361, -0.2679, 0.8284, 1.0 - np.pi])
# The offsets used before (theta3's put infinity 0.07 rad from 109.47 deg): the benchmark's baseline.
PREVIOUS_OFFSETS = np.array([0.4142, -0.7321, 1.2361, -0.2679, 0.8284, -1.1623])
# Equation i of (4) couples half-angle a (its x) with b (its y); indices into psi1..3, theta1..3.
PAIRS = ((0, 3), (0, 5), (2, 5), (2, 4), (1, 4), (1, 3))


class PoseWarning(UserWarning):
    pass


def single_thread_blas() -> None:
    """Run OpenBLAS on one thread: for the 128x128 eigenproblem threads cost 5-10x more than they
    give (measured on 2 cores).  Best effort: finds the OpenBLAS that numpy/scipy loaded (Linux)."""
    import ctypes
    try:
        libs = {line.split()[-1] for line in open("/proc/self/maps") if "openblas" in line.lower()}
    except OSError:
        return
    for path in libs:
        lib = ctypes.CDLL(path)
        for name in ("scipy_openblas_set_num_threads64_", "scipy_openblas_set_num_threads",
                     "openblas_set_num_threads"):
            fn = getattr(lib, name, None)
            if fn is not None:
                fn(1)
                break


def nearest_pose(T) -> tuple[np.ndarray, float]:
    """The pose with the rotation nearest (Frobenius, via SVD) to T's 3x3 block; and that distance."""
    T = np.asarray(T, dtype=float).reshape(4, 4)
    U, _, Vt = np.linalg.svd(T[:3, :3])
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt))])
    R = U @ D @ Vt
    out = T.copy()
    out[:3, :3] = R
    out[3] = [0, 0, 0, 1]
    return out, float(np.linalg.norm(R - T[:3, :3]))


def _moebius(tau: float) -> np.ndarray:
    """M with c' = c @ M: coefficients [t^2, t, 1] of a quadratic in t = tan(a/2) rewritten in
    t' = tan((a - alpha)/2), tau = tan(alpha/2), homogeneously (t : 1) = (t' + tau : 1 - tau t')."""
    return np.array([[1.0, 2 * tau, tau * tau], [-tau, 1 - tau * tau, tau], [tau * tau, -2 * tau, 1.0]])


def rotate_k(k: np.ndarray, offsets=OFFSETS) -> np.ndarray:
    """The k_ij of eqs (4) in the rotated half-angles (each row is a 3x3 form in [x^2, x, 1] x [y^2, y, 1])."""
    M = [_moebius(math.tan(a / 2)) for a in offsets]
    out = np.empty_like(k)
    for i, (a, b) in enumerate(PAIRS):
        out[i] = (M[a].T @ k[i].reshape(3, 3) @ M[b]).ravel()
    return out


def det_bivariate(entries: np.ndarray, degree: int) -> np.ndarray:
    """Coefficients c[i, j] (u^i v^j) of det of a matrix of bivariate polynomials, by exact interpolation
    on (degree+1)^2 roots of unity.  entries: (n, n, du+1, dv+1) ascending coefficient arrays."""
    n = degree + 1
    pad = np.zeros(entries.shape[:2] + (n, n))
    pad[:, :, :entries.shape[2], :entries.shape[3]] = entries
    values = np.fft.fft2(pad)                         # values at (w^a, w^b), w = exp(-2 pi i / n)
    d = np.linalg.det(np.moveaxis(values, (0, 1), (2, 3)))
    return np.fft.ifft2(d).real


def sylvester_18(p: np.ndarray, q: np.ndarray) -> list[np.ndarray]:
    """Eq (18) as matrix coefficients M_j (y3^j), 20x20 each, columns y1^19 .. 1.

    p[i, j], q[i, j]: coefficient of y1^i y3^j.  Rows 0-3: p times y1^3..1; rows 4-19: q times y1^15..1.
    """
    dp, dq = p.shape[0] - 1, q.shape[0] - 1
    size = dp + dq
    deg = max(p.shape[1], q.shape[1]) - 1
    M = np.zeros((deg + 1, size, size))
    for shift in range(dq):
        for i in range(dp + 1):                       # y1^(dp - i + dq - 1 - shift) ... column index
            M[:p.shape[1], shift, shift + i] = p[dp - i]
    for shift in range(dp):
        for i in range(dq + 1):
            M[:q.shape[1], dq + shift, shift + i] = q[dq - i]
    return M


def companion_roots(M: np.ndarray, row_degrees, rcond: float = 1e-10, info: dict | None = None) -> np.ndarray:
    """Roots of det(sum_j lam^j M[j]) where row r has degree row_degrees[r], as eigenvalues of a
    (sum of degrees)-square matrix (Wolovich's column companion of the transpose).

    With P = M^T and w a null vector of P(lam), the states w_r lam^k (k < d_r) obey
    lam * state_k = state_{k+1}, and the top coefficients H give lam * state_last = -H^-1 (rest).
    A generalised eigenproblem (QZ, on the pencil with H unexpanded) is used when H's reciprocal
    condition number is below ``rcond``: inverting an ill-conditioned H (roots near infinity) costs the
    standard eigenproblem its accuracy.
    """
    n = M.shape[1]
    d = np.asarray(row_degrees)
    off = np.concatenate([[0], np.cumsum(d)])
    N = int(off[-1])
    P = np.transpose(M, (0, 2, 1))
    H = np.stack([P[d[r], :, r] for r in range(n)], axis=1)
    C = np.zeros((n, N))                               # sum over the lower coefficients, all states
    for r in range(n):
        for k in range(d[r]):
            C[:, off[r] + k] = P[k, :, r]
    A = np.zeros((N, N))
    for r in range(n):
        for k in range(d[r] - 1):
            A[off[r] + k, off[r] + k + 1] = 1.0
    last = off[1:] - 1
    s = np.linalg.svd(H, compute_uv=False)
    if info is not None:
        info["cond_H"] = float(s[0] / s[-1]) if s[-1] > 0 else float("inf")
        info["eigenproblem"] = "standard" if s[-1] > rcond * s[0] else "generalised"
    if s[-1] > rcond * s[0]:
        A[last] = -np.linalg.solve(H, C)
        return sla.eigvals(A, check_finite=False, overwrite_a=True)
    B = np.eye(N)
    B[last] = 0.0
    B[last[:, None], last[None, :]] = H
    A[last] = -C
    return sla.eigvals(A, B, check_finite=False, overwrite_a=True)


def refine_roots(M: np.ndarray, lam: np.ndarray, steps: int = 3) -> np.ndarray:
    """Aberth-Ehrlich iterations on det(sum_j lam^j M[j]) = 0 from the eigenvalues, all at once.

    det'/det = tr(M^-1 M') is evaluated on the 20x20 matrix itself, which is better conditioned than
    the 128x128 linearisation, and each root is pushed away from the others (the Aberth term), so a
    simple root next to a cluster of a multiple one is not drawn into it.  Non-finite steps keep the
    current value."""
    lam = lam[np.isfinite(lam)].astype(complex)
    if lam.size == 0:
        return lam
    j = np.arange(M.shape[0])
    flat = M.reshape(M.shape[0], -1)
    for _ in range(steps):
        with np.errstate(all="ignore"):
            pw = lam[:, None] ** j[None, :]
            dpw = np.where(j > 0, j * lam[:, None] ** np.maximum(j - 1, 0), 0)
            Mv = (pw @ flat).reshape(-1, *M.shape[1:])
            Md = (dpw @ flat).reshape(-1, *M.shape[1:])
            try:
                g = np.trace(np.linalg.solve(Mv, Md), axis1=1, axis2=2)
            except np.linalg.LinAlgError:
                break
            D = lam[:, None] - lam[None, :]
            np.fill_diagonal(D, np.inf)
            step = 1.0 / (g - np.sum(1.0 / D, axis=1))
        ok = np.isfinite(step) & (np.abs(step) < 0.5 * (1 + np.abs(lam)))
        lam = lam - np.where(ok, step, 0)
        if np.all(np.abs(step[ok]) < 1e-14 * (1 + np.abs(lam[ok]))):
            break
    return lam


def deflated_newton(M: np.ndarray, lam: np.ndarray, known: np.ndarray, counts: np.ndarray,
                    steps: int = 15) -> np.ndarray:
    """Newton on det(M(lam)) / prod (lam - known_k)^counts_k: det'/det minus the known roots' poles.
    Points that stop converging (a step larger than half their size) become NaN."""
    lam = lam.astype(complex)
    j = np.arange(M.shape[0])
    flat = M.reshape(M.shape[0], -1)
    active = np.ones(lam.size, bool)
    for _ in range(steps):
        x = lam[active]
        if x.size == 0:
            break
        with np.errstate(all="ignore"):
            pw = x[:, None] ** j[None, :]
            dpw = np.where(j > 0, j * x[:, None] ** np.maximum(j - 1, 0), 0)
            Mv = (pw @ flat).reshape(-1, *M.shape[1:])
            Md = (dpw @ flat).reshape(-1, *M.shape[1:])
            try:
                g = np.trace(np.linalg.solve(Mv, Md), axis1=1, axis2=2)
            except np.linalg.LinAlgError:
                break
            g = g - np.sum(counts[None, :] / (x[:, None] - known[None, :]), axis=1)
            step = 1.0 / g
        ok = np.isfinite(step) & (np.abs(step) < 0.5 * (1 + np.abs(x)))
        x = np.where(ok, x - step, np.nan)
        lam[active] = x
        idx = np.flatnonzero(active)
        active[idx[~ok | (np.abs(step) < 1e-14 * (1 + np.abs(x)))]] = False
    return lam


def _quadratic_roots(a, b, c):
    """Both roots of a t^2 + b t + c (complex, vectorised), cancellation-free."""
    disc = np.sqrt(b * b - 4 * a * c + 0j)
    sgn = np.where((np.conj(b) * disc).real >= 0, 1.0, -1.0)
    q = -0.5 * (b + sgn * disc)
    with np.errstate(divide="ignore", invalid="ignore"):
        r1 = q / a
        r2 = c / q
    return r1, r2


def _roots_x(K, y):
    """Both roots x of the biquadratic with 3x3 form K (rows x^2, x, 1; columns y^2, y, 1) at y."""
    a, b, c = (K[i, 0] * y * y + K[i, 1] * y + K[i, 2] for i in range(3))
    return np.stack(_quadratic_roots(a, b, c), axis=-1)


def _roots_y(K, x):
    a, b, c = (K[0, j] * x * x + K[1, j] * x + K[2, j] for j in range(3))
    return np.stack(_quadratic_roots(a, b, c), axis=-1)


def back_substitute(kr: np.ndarray, y3: np.ndarray):
    """For each y3, all 32 chains x1, x3 <- y3 (eqs 2, 3 of (4)); y1 <- x1 (eq 1); x2 <- y1 (eq 6);
    y2 <- x2 (eq 5).  Returns z (n, 32, 6) = rotated [x1, x2, x3, y1, y2, y3] and the relative
    residual (n, 32) of the one equation not used, eq 4 (x3, y2)."""
    K = kr.reshape(6, 3, 3)
    y3 = np.asarray(y3, dtype=complex)
    x1 = _roots_x(K[1], y3)                   # (n, 2)
    y1 = _roots_y(K[0], x1)                   # (n, 2, 2)
    x2 = _roots_x(K[5], y1)                   # (n, 2, 2, 2)
    y2 = _roots_y(K[4], x2)                   # (n, 2, 2, 2, 2)
    x3 = _roots_x(K[2], y3)                   # (n, 2)
    shape = (y3.size, 2, 2, 2, 2, 2)
    parts = [x1[:, :, None, None, None, None], x2[..., None, None], x3[:, None, None, None, None, :],
             y1[..., None, None, None], y2[..., None], y3[:, None, None, None, None, None]]
    z = np.stack([np.broadcast_to(v, shape) for v in parts], axis=-1).reshape(y3.size, 32, 6)
    with np.errstate(all="ignore"):
        res = relative_residual(kr, z.reshape(-1, 6))[:, 3].reshape(y3.size, 32)
    return z, res


def _monomials(t):
    return np.stack([t * t, t, np.ones_like(t)], axis=-1)


def relative_residual(kr, z):
    """|E_i| / sum |terms| of the six biquadratics (4) at points z (m, 6)."""
    out = np.empty((z.shape[0], 6))
    K = kr.reshape(6, 3, 3)
    for i, (a, b) in enumerate(PAIRS):
        ma, mb = _monomials(z[:, a]), _monomials(z[:, b])
        val = np.einsum("ma,ab,mb->m", ma, K[i], mb)
        scale = np.einsum("ma,ab,mb->m", np.abs(ma), np.abs(K[i]), np.abs(mb))
        out[:, i] = np.abs(val) / np.maximum(scale, 1e-300)
    return out


_A = np.array([a for a, _ in PAIRS])
_B = np.array([b for _, b in PAIRS])
_ROWS = np.arange(6)


def _system(K, z):
    """Values (m, 6) and Jacobians (m, 6, 6) of the six biquadratics (4) at rows of z."""
    za, zb = z[:, _A], z[:, _B]
    one, zero = np.ones_like(za), np.zeros_like(za)
    ma, mb = np.stack([za * za, za, one], -1), np.stack([zb * zb, zb, one], -1)
    Kb = np.einsum("iab,mib->mia", K, mb)
    Ka = np.einsum("mia,iab->mib", ma, K)
    F = np.sum(ma * Kb, -1)
    J = np.zeros((z.shape[0], 6, 6), complex)
    J[:, _ROWS, _A] = np.sum(np.stack([2 * za, one, zero], -1) * Kb, -1)
    J[:, _ROWS, _B] = np.sum(Ka * np.stack([2 * zb, one, zero], -1), -1)
    return F, J


def newton_biquadratic(kr, z, iterations=8):
    """Newton on the six biquadratics (4) in the rotated half-angles, vectorised over rows of z;
    rows stop once their step is below 1e-13 relative (multiple solutions converge only linearly)."""
    K = kr.reshape(6, 3, 3)
    z = z.astype(complex)
    active = np.ones(z.shape[0], bool)
    for _ in range(iterations):
        if not active.any():
            break
        F, J = _system(K, z[active])
        with np.errstate(all="ignore"):
            bad = ~(np.isfinite(J).all(axis=(1, 2)) & np.isfinite(F).all(axis=1))
            J[bad], F[bad] = np.eye(6), 0.0
            try:
                step = np.linalg.solve(J, F[..., None])[..., 0]
            except np.linalg.LinAlgError:     # an exactly singular Jacobian somewhere: least squares
                step = np.stack([np.linalg.lstsq(j, f, rcond=None)[0] for j, f in zip(J, F)])
            step = np.where(np.isfinite(step), step, 0)
            z[active] -= step
            done = np.abs(step).max(axis=1) <= 1e-13 * (1 + np.abs(z[active]).max(axis=1))
        idx = np.flatnonzero(active)
        active[idx[done | bad]] = False
    return z


class NumpyKernels:
    """The NumPy kernels (the ``reference`` method): the functions above."""

    @staticmethod
    def back_substitute(kr, y3):
        return back_substitute(kr, y3)

    @staticmethod
    def newton(kr, z, iterations=25):
        z = newton_biquadratic(kr, z, iterations)
        with np.errstate(all="ignore"):
            r = relative_residual(kr, z).max(axis=1) if len(z) else np.zeros(0)
        return z, np.where(np.all(np.isfinite(z), axis=1) & np.isfinite(r), r, np.inf)

    @staticmethod
    def residual(kr, z):
        return relative_residual(kr, z)

    @staticmethod
    def refine_roots(M, lam, steps=3):
        return refine_roots(M, lam, steps)

    @staticmethod
    def deflated_newton(M, lam, known, counts, steps=15):
        return deflated_newton(M, lam, known, counts, steps)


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

    def continue_all(self, kr, z, max_iter=12):
        """(z at this pose, ok): Newton on (4) from the solutions z of a nearby pose; ok when every row
        converged to a different solution."""
        kr = np.ascontiguousarray(kr, dtype=float)
        z = np.array(z, dtype=complex, order="C").reshape(-1, 6)
        d = self.ffi.new("int *")
        st = self.lib.mg_vgt_continue_all(self._d(kr), z.shape[0], self._d(z), max_iter, d)
        return z, st == 0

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


def reciprocal_condition(kr, z):
    """1/cond of the Jacobian of (4) at rows of z: small for a multiple (singular) solution."""
    _, J = _system(kr.reshape(6, 3, 3), z)
    sv = np.linalg.svd(J, compute_uv=False)
    return sv[:, -1] / np.maximum(sv[:, 0], 1e-300)


@dataclass
class Solution:
    angles: np.ndarray          # psi1..3, theta1..3 [rad], complex for complex solutions
    residual: float             # max_i ||Q - P| - m_i| [model length units] (real solutions)
    multiplicity: int = 1
    lengths: np.ndarray | None = None
    feasible: bool = True
    note: str = ""

    @property
    def is_real(self) -> bool:
        return not np.iscomplexobj(self.angles)


@dataclass
class Result:
    pose: np.ndarray
    complex_count: int
    solutions: list             # every distinct solution (complex ones included)
    real: list                  # the real ones, sorted
    seconds: float
    rotation_correction: float
    stats: dict = field(default_factory=dict)
    degenerate: bool = False    # a positive-dimensional solution set (self-motion): see message
    message: str = ""           # what is unusual about this pose ("" for a generic one)


class Solver:
    """All inverse-kinematics solutions for one compiled model (generated functions from runtime.load).

    method "fast" (default): the numeric kernels in C (runtime/c/vgt_offload.c: back-substitution, Newton on (4),
    Newton on det (18) with deflation), the eigenvalues from QZ on the unexpanded pencil (accurate
    enough that no root refinement is needed before back-substitution), the root refinement and
    deflation only when the first pass leaves roots unexplained.  method "reference": the NumPy
    implementation of the same steps, with Aberth refinement of every root first (the original path,
    kept as the benchmark's baseline and as a cross-check in the tests).  offsets: the half-angle
    offsets (default OFFSETS; PREVIOUS_OFFSETS with method "reference" is the path before the C
    kernels exactly)."""

    METHODS = ("c", "fast", "reference")

    def __init__(self, model=NAME, method: str = "c", offsets=None):
        from .. import load
        if method not in self.METHODS:
            raise ValueError(f"method must be one of {self.METHODS}, got {method!r}")
        self.m = load(model) if isinstance(model, (str, bytes)) or hasattr(model, "__fspath__") else model
        if self.m.manifest["kind"] != "vgt":
            raise ValueError(f"{self.m.name} is a {self.m.manifest['kind']} model, not a vgt")
        single_thread_blas()
        self.method = method
        self.offsets = np.array(OFFSETS if offsets is None else offsets, dtype=float).reshape(6)
        self.k = NumpyKernels() if method == "reference" else Kernels()
        self._seed = None                   # roots y3 of the model's own pose: the "c" method's starts
        self.max_sweeps = 30                # Ehrlich-Aberth sweeps of the "c" method
        self.check_degenerate = True        # multistart Newton on (3) when the count is not 128
        meta = self.m.metadata
        self.links = np.array(meta["middle_links"])
        self.scale = float(max(self.links.max(), max(h["radius"] for h in meta["hinges"].values())))

    # --- the elimination -------------------------------------------------------------------------
    def eliminant_matrix(self, kr: np.ndarray) -> np.ndarray:
        """Eq (18) as coefficient matrices of y3^j (17 x 20 x 20), from the rotated k_ij."""
        return sylvester_18(*self.eliminant_pq(kr))

    def eliminant_pq(self, kr: np.ndarray):
        """p(y1, y3) = det (16) (17 x 17) and q (12) (5 x 5), coefficients of y1^i y3^j, each scaled to
        max |coefficient| = 1: (18) is their Sylvester matrix in y1."""
        m = self.m
        # normalise each equation: the eliminant's roots do not change, the numbers stay O(1)
        kr = kr / np.abs(kr).max(axis=1, keepdims=True)
        q = m.sylvester_x1(kr)                          # eq (12): y1^i y3^j
        r13 = m.sylvester_x3(kr)                        # eq (13): y2^i y3^j
        r14 = m.sylvester_x2(kr)                        # eq (14): y2^i y1^j
        entries = m.bezout_y2(r13 / np.abs(r13).max(), r14 / np.abs(r14).max()).reshape(4, 4, 5, 5)
        p = det_bivariate(entries, 16)                  # eq (17): det (16), y1^i y3^j
        p /= np.abs(p).max()
        q = q / np.abs(q).max()
        return p, q

    def eliminant_roots(self, kr: np.ndarray):
        """The 128 roots y3 (rotated) of det (18), with multiplicity, as eigenvalues; and (18) itself."""
        M = self.eliminant_matrix(kr)
        return companion_roots(M, [16] * 4 + [4] * 16, self._rcond()), M

    def _rcond(self):
        # the standard eigenproblem on H^-1 (...) loses about cond(H) * eps (more near multiple roots);
        # fast: QZ on the pencil once cond(H) > 1e8; reference: as before, QZ only when H is singular
        return 1e-10 if self.method == "reference" else 1e-8

    # --- everything --------------------------------------------------------------------------------
    def seed_roots(self) -> np.ndarray:
        """The 128 roots y3 of det (18) at the model's own pose, from a circle (computed once per Solver):
        the start points of the "c" method's roots at any other pose (warm=None)."""
        if self._seed is None:
            pose, _ = nearest_pose(np.array(self.m.metadata["pose"], dtype=float).reshape(4, 4))
            p, q = self.eliminant_pq(rotate_k(self.m.biquadratic_coefficients(pose), self.offsets))
            circle = np.exp(1j * (2 * np.pi * np.arange(128) / 128 + 0.4))
            self._seed, _, _ = self.k.eliminant_roots(p, q, circle, 300)
        return self._seed

    def solve(self, T, warm=None) -> Result:
        """Every solution at pose T.  Result.seconds: wall time of this call (pose projection included,
        loading and compiling the model not, nor the one-time seed_roots()).  warm (method "c"): a Result of a
        nearby pose (its 128 solutions are continued by Newton on (4); if a path fails or two meet, its
        roots y3 start the eliminant's roots), or 128 roots y3 (default start: seed_roots())."""
        if self.method == "c" and warm is None:
            self.seed_roots()
        t0 = time.perf_counter()
        T = np.asarray(T, dtype=float).reshape(4, 4)
        if not np.all(np.isfinite(T)):
            raise ValueError("the pose has a non-finite entry")
        pose, corr = nearest_pose(T)
        if corr > 1e-12:
            warnings.warn(f"the pose's rotation part is not a rotation (distance {corr:.3g} in Frobenius "
                          f"norm to the nearest one, used instead)", PoseWarning, stacklevel=2)
        k = self.m.biquadratic_coefficients(pose)
        kr = rotate_k(k, self.offsets)
        stats: dict = {}
        found = None
        if self.method == "c" and isinstance(warm, Result) and len(warm.stats.get("z", ())) == 128:
            found, ok = self.k.continue_all(kr, warm.stats["z"])     # the 128 paths, one Newton each
            if ok:
                stats["start"] = "continued"
                t1 = t2 = time.perf_counter()
                y3 = warm.stats["roots"]                 # the roots are not recomputed: only a count here
                stats["roots"] = y3
                finite = np.isfinite(y3)
                t3 = time.perf_counter()
            else:
                found = None
        if found is not None:
            pass
        elif self.method == "c":
            p, q = self.eliminant_pq(kr)
            t1 = time.perf_counter()
            if warm is not None:
                starts = warm.stats["roots"] if isinstance(warm, Result) else np.asarray(warm, complex)
                stats["start"] = "warm"
            else:
                starts = self.seed_roots()
                stats["start"] = "seed"
            y3, conv, stats["aberth"] = self.k.eliminant_roots(p, q, starts, self.max_sweeps)
            t2 = time.perf_counter()
            found, stats["recovery_c"] = self.k.recover_all(kr, y3)
            if len(found) < y3.size and not stats["recovery_c"]["overflow"]:
                # roots missed: a second, tighter Ehrlich-Aberth round from these roots, and recovery again
                y3b, _, stats["aberth_2"] = self.k.eliminant_roots(p, q, y3, 100, 1e-13)
                more, _ = self.k.recover_all(kr, y3b)
                merged = np.concatenate([found, more])
                found = merged[_distinct_z(merged, 1e-7)]
                y3 = y3b
            if len(found) < y3.size:            # what the C pass missed: the full recovery from its roots
                stats["fallback"] = True
                more = self._recover(kr, y3, y3, sylvester_18(p, q), stats)
                merged = np.concatenate([found, more])
                found = merged[_distinct_z(merged, 1e-7)]
            stats["roots"] = y3
            finite = np.isfinite(y3)
            t3 = time.perf_counter()
        else:
            M = self.eliminant_matrix(kr)
            t1 = time.perf_counter()
            y3 = companion_roots(M, [16] * 4 + [4] * 16, self._rcond(), stats)
            t2 = time.perf_counter()
            finite = np.isfinite(y3)
            raw = y3[finite]
            start = self.k.refine_roots(M, raw) if self.method == "reference" else raw
            found = self._recover(kr, start, raw, M, stats)
            t3 = time.perf_counter()
        sols = self._solutions(kr, pose, found, y3)
        if len(found) == 128 and len(sols) == 128:
            stats["z"] = found                  # for a warm start of the next pose (solve(T, warm=result))
        real = [s for s in sols if s.is_real]
        degenerate, message = False, ""
        # 128 distinct solutions prove the list complete (the Bezout bound).  Anything else (fewer; more,
        # i.e. rounding noise of an eliminant that vanishes identically; roots that never converge) is
        # checked without the eliminant: multistart Newton on (3) and a self-motion test.
        suspect = (len(sols) != 128 or stats.get("recovery_c", {}).get("overflow", 0) > 0)
        if suspect and self.check_degenerate:
            from . import degenerate as dg
            a = dg.analyse(self.m, pose, np.array([s.angles for s in real]).reshape(-1, 6), scale=self.scale)
            stats["multistart"] = {"starts": a["starts"], "isolated": len(a["isolated"][0]),
                                   "singular": len(a["singular"][0]), "curves": len(a["curves"])}
            known = np.array([s.angles for s in real]).reshape(-1, 6)
            extra = []
            if a["curves"]:
                degenerate = True
                real = []
                for pts, res in a["curves"]:
                    extra += self._verified(pose, pts, res, "on a self-motion (the truss moves with the actuators locked)")
                pts, res = a["isolated"]
                extra += self._verified(pose, pts, res, "")
                pts, res = a["singular"]
                extra += self._verified(pose, pts, res, "singular Jacobian of (3)")
                extra = extra[:128]
                ncurve = len(a["curves"])
                message = (f"degenerate pose: the solutions of eqs (3) include {ncurve} one-parameter self-motion(s) "
                           f"(a positive-dimensional solution set: the truss can move with all six actuators "
                           f"locked, and the 128-solution count does not apply); real_solutions holds "
                           f"configurations sampled along it and the isolated ones found by multistart Newton")
                sols = extra
            else:
                for pts, res in (a["isolated"], a["singular"]):
                    new = [i for i in range(len(pts)) if known.size == 0 or
                           np.min(np.max(np.abs((pts[i] - known + np.pi) % (2 * np.pi) - np.pi), axis=1)) > 1e-6]
                    extra += self._verified(pose, pts[new], res[new], "found by multistart Newton on (3)")
                if len(sols) > 128:
                    sols = [s for s in sols if s.is_real]
                    message = ("the eliminant is numerically singular at this pose (more than 128 apparent "
                               "solutions); only verified real solutions are listed")
                elif len(sols) < 128:
                    message = (f"{len(sols)} distinct solutions (fewer than 128: some are multiple, or the "
                               f"list is incomplete); real solutions cross-checked by multistart Newton on (3)")
                sols = sols + extra
            real = real + extra
        t4 = time.perf_counter()
        real = sorted(real, key=lambda s: tuple(np.round(s.angles, 9)))
        # complex_count: roots of the eliminant det (18), i.e. solutions counted with multiplicity,
        # those at infinity included (infinite eigenvalues)
        stats.update({"finite_eigenvalues": int(finite.sum()), "distinct": len(sols),
                      "multiplicity_sum": sum(s.multiplicity for s in sols), "method": self.method,
                      "stages_s": {"elimination": t1 - t0, "roots": t2 - t1, "recovery": t3 - t2,
                                   "real_polish": t4 - t3}})
        seconds = time.perf_counter() - t0
        return Result(pose, None if degenerate else int(y3.size), sols, real, seconds, corr, stats=stats,
                      degenerate=degenerate, message=message)

    def _verified(self, pose, angles, resid, note):
        """Solutions from real angle rows already verified on (3) (residual given)."""
        out = []
        if len(angles) == 0:
            return out
        lengths = self.m.actuator_lengths(np.asarray(angles, float))
        for a, r, L in zip(angles, resid, lengths):
            s = Solution(np.asarray(a, float).copy(), float(r), lengths=L.copy(), note=note)
            tiny = L < 1e-6 * self.scale
            if tiny.any():
                s.feasible = False
                names = ", ".join(f"l{t + 1}" for t in np.flatnonzero(tiny))
                s.note = (note + "; " if note else "") + \
                    f"actuator(s) {names} of zero length (a middle triangle collapsed to a point)"
            out.append(s)
        return out

    def _recover(self, kr, y3, raw, M, stats):
        """Every distinct solution of (4) in rotated half-angles (rows of 6 complex), from the roots y3
        (refined or raw eigenvalues) and the raw eigenvalues."""
        zz, res = self.k.back_substitute(kr, y3)
        res = np.where(np.isfinite(res), res, np.inf)
        # 1. Each eigenvalue's best chain, polished by Newton on (4).  A simple root gives its
        #    solution at once.  A y3 shared by several solutions is a multiple eigenvalue, known only
        #    to about eps^(1/multiplicity); its chain converges to one of those solutions ...
        #    When even the best chain fits eq. 4 worse than 1e-8, the next three are tried as well.
        order = np.argsort(res, axis=1)[:, :4]
        rs = np.take_along_axis(res, order, axis=1)
        pick = np.isfinite(rs) & ((np.arange(4) == 0) | (rs[:, :1] > 1e-8))
        found = self._with_shared_y3(kr, self._polish(kr, np.take_along_axis(zz, order[..., None], axis=1)[pick]))
        stats["first_pass"] = len(found)
        # 2b. (fast) A simple root within eps^(1/k) of a k-fold one cannot be told apart from it on
        #    det (18) (its value there is rounding noise), but in the six variables of (4) it is
        #    well separated: the chains of each eigenvalue that no found root claims are polished,
        #    the best 8 of each first, then (if roots are still missing) all 32.
        if self.method != "reference" and len(found) < y3.size:
            known, counts = _values_and_counts(found[:, 5])
            free = raw[np.isfinite(raw) & _unclaimed(raw, known, counts)]
            if free.size:
                stats["unclaimed_eigenvalues"] = int(free.size)
                zz1, res1 = self.k.back_substitute(kr, free)
                res1 = np.where(np.isfinite(res1), res1, np.inf)
                order = np.argsort(res1, axis=1)
                for cols in (order[:, :8], order[:, 8:]):
                    if len(found) >= y3.size:
                        break
                    new = self._polish(kr, np.take_along_axis(zz1, cols[..., None], axis=1).reshape(-1, 6))
                    new = new[_new_rows(found, new)]
                    merged = np.concatenate([found, self._with_shared_y3(kr, new)])
                    found = merged[_distinct_z(merged, 1e-7)]
        # 3. A simple root close to a multiple one is disturbed into the cluster, so its solution can
        #    be missed.  Deflating every y3 found so far (with the number of solutions sharing it)
        #    from det (18), Newton from the raw eigenvalues not yet explained converges to the roots
        #    that are still missing.
        #    fast: the first round starts only from the eigenvalues that no found root claims (each
        #    y3 claims as many of its nearest eigenvalues as solutions share it), i.e. about as many
        #    starts as roots are missing; the second round from every eigenvalue not within 1e-6.
        stats["deflation_rounds"] = 0
        for rnd in range(2):
            if len(found) >= y3.size:
                break
            known, counts = _values_and_counts(found[:, 5])
            if rnd == 0 and self.method != "reference":
                starts = raw[np.isfinite(raw) & _unclaimed(raw, known, counts)]
            else:
                starts = raw[np.isfinite(raw) & ~_near(raw, known, 1e-6)]
            if starts.size == 0:
                break
            stats["deflation_rounds"] += 1
            roots = self.k.deflated_newton(M, starts, known, counts)
            roots = roots[np.isfinite(roots) & ~_near(roots, known, 1e-6)]
            if roots.size == 0:
                break
            roots = roots[_distinct_z(roots[:, None], 1e-8)]
            zz2, res2 = self.k.back_substitute(kr, roots)
            res2 = np.where(np.isfinite(res2), res2, np.inf)
            order = np.argsort(res2, axis=1)[:, :4]
            new = self._with_shared_y3(kr, self._polish(kr, np.take_along_axis(zz2, order[..., None], axis=1)
                                                        .reshape(-1, 6)))
            merged = np.concatenate([found, new])
            found = merged[_distinct_z(merged, 1e-7)]
        # 4. Still fewer distinct solutions than roots: every chain within 1e3 of the best of each raw
        #    eigenvalue that no solution explains (slow, but only then).
        if len(found) < y3.size:
            known, _ = _values_and_counts(found[:, 5])
            lost = np.isfinite(raw) & ~_near(raw, known, 1e-6)
            if lost.any():
                stats["all_chains"] = int(lost.sum())
                zz3, res3 = self.k.back_substitute(kr, raw[lost])
                res3 = np.where(np.isfinite(res3), res3, np.inf)
                starts = zz3[np.isfinite(res3) & (res3 <= 1e3 * res3.min(axis=1, keepdims=True))]
                merged = np.concatenate([found, self._with_shared_y3(kr, self._polish(kr, starts))])
                found = merged[_distinct_z(merged, 1e-7)]
        return found

    def _solutions(self, kr, pose, found, y3):
        angles = 2 * np.arctan(found) + self.offsets
        keep = _distinct(angles)
        sols = self._finish(pose, angles[keep])
        if sols and len(sols) < y3.size:
            rcond = reciprocal_condition(kr, found[keep])
            ys = np.tan((np.array([s.angles[5] for s in sols]) - self.offsets[5]) / 2)
            self._multiplicities(sols, rcond, ys, y3)
        return sols

    def _polish(self, kr, z, tol=1e-9):
        """Newton on (4) from the rows of z; the distinct converged rows (relative residual < tol)."""
        z, r = self.k.newton(kr, z, 25)
        z = z[r < tol]
        return z[_distinct_z(z, 1e-7)]

    def _with_shared_y3(self, kr, found):
        """2. ... so back-substitute again at each (now exact) y3 of ``found``: every chain that fits
        there is a solution with that y3, so all solutions of a multiple root are recovered, each once."""
        if len(found) == 0:
            return found
        y3s = found[_distinct_z(found[:, 5:6], 1e-9), 5]
        zz, res = self.k.back_substitute(kr, y3s)
        more = zz[np.isfinite(res) & (res < 1e-6)]
        if self.method != "reference":        # the rows of found are polished already
            merged = np.concatenate([found, self._polish(kr, more)])
            return merged[_distinct_z(merged, 1e-7)]
        return self._polish(kr, np.concatenate([found, more]))

    def _finish(self, pose, angles):
        """Solutions from distinct angle rows: the (near-)real ones polished by Newton on the original
        distances (3) with the generated Jacobian, all at once; residual, lengths, feasibility."""
        n = len(angles)
        sols: list = [None] * n
        near_real = np.flatnonzero(np.max(np.abs(angles.imag), axis=1) < 1e-7) if n else np.zeros(0, int)
        if near_real.size:
            r = angles[near_real].real.copy()
            P = np.repeat(pose[None], r.shape[0], axis=0)
            active = np.ones(r.shape[0], bool)
            for _ in range(6):
                res, J = self.m.constraint_residual(P[active], r[active])
                idx = np.flatnonzero(active)
                go = np.max(np.abs(res), axis=1) >= 1e-13 * self.scale
                active[idx[~go]] = False
                if not go.any():
                    break
                idx, res, J = idx[go], res[go], J[go]
                try:
                    step = np.linalg.solve(J, res[..., None])[..., 0]
                except np.linalg.LinAlgError:
                    step = np.stack([np.linalg.lstsq(j, f, rcond=None)[0] for j, f in zip(J, res)])
                r[idx] -= np.where(np.isfinite(step), step, 0)
            res, _ = self.m.constraint_residual(P, r)
            resid = np.max(np.abs(res), axis=1)
            good = np.isfinite(resid) & (resid < 1e-9)
            r = (r + np.pi) % (2 * np.pi) - np.pi
            lengths = self.m.actuator_lengths(r) if good.any() else None
            for j, i in enumerate(near_real):
                if good[j]:
                    s = Solution(r[j].copy(), float(resid[j]), lengths=lengths[j].copy())
                    tiny = s.lengths < 1e-6 * self.scale
                    if tiny.any():
                        s.feasible = False
                        names = ", ".join(f"l{t + 1}" for t in np.flatnonzero(tiny))
                        s.note = f"actuator(s) {names} of zero length (a middle triangle collapsed to a point)"
                    sols[i] = s
        for i in range(n):
            if sols[i] is None:
                sols[i] = Solution(angles[i], float("nan"))
        return sols

    @staticmethod
    def _multiplicities(sols, rcond, ys, y3):
        """Multiplicity of each solution, so that they add up to the 128 eigenvalues.

        Solutions whose y3 agree form a group; the eigenvalues nearest to a group's y3 are its total
        multiplicity (a root of the eliminant shared by k distinct solutions counts k).  Nonsingular
        solutions count 1; what is left over goes to the group's singular (multiple) solutions.
        """
        if not sols:
            return
        if len(sols) >= y3.size:          # as many distinct solutions as roots: all simple
            for s_ in sols:
                s_.multiplicity = 1
            return
        groups: list[list[int]] = []
        heads: list[complex] = []
        for i, yv in enumerate(complex(v) for v in ys):
            for g, h in zip(groups, heads):
                if abs(h - yv) < 1e-6 * (1 + abs(yv)):
                    g.append(i)
                    break
            else:
                groups.append([i])
                heads.append(yv)
        centre = np.array(heads)
        owner = np.argmin(np.abs(y3[:, None] - centre[None, :]), axis=1)
        counts = np.bincount(owner, minlength=len(groups))
        for g, total in zip(groups, counts):
            singular = [i for i in g if rcond[i] < 1e-5]
            for i in g:
                sols[i].multiplicity = 1
            extra = int(total) - len(g)
            if extra > 0 and singular:
                base, rest = divmod(extra, len(singular))
                for j, i in enumerate(singular):
                    sols[i].multiplicity += base + (1 if j < rest else 0)


def _unclaimed(raw, known, counts, far=0.5):
    """Which eigenvalues no known root claims: each known y3 claims up to counts of the eigenvalues
    nearest to it (among those nearer to it than to any other known y3, relative distance < far)."""
    if known.size == 0:
        return np.ones(raw.size, bool)
    D = np.abs(raw[:, None] - known[None, :]) / (1 + np.abs(known[None, :]))
    owner = np.argmin(D, axis=1)
    d = D[np.arange(raw.size), owner]
    order = np.lexsort((d, owner))                     # by owner, nearest first
    o = owner[order]
    first = np.searchsorted(o, o)                       # where each owner's run starts
    rank = np.arange(raw.size) - first
    claimed = np.zeros(raw.size, bool)
    claimed[order] = (rank < np.asarray(counts)[o]) & (d[order] < far)
    return ~claimed


def _values_and_counts(ys, rel=1e-9):
    """Distinct values among ys (relative tolerance) and how many of ys share each (the first of
    each set of equal values stands for it)."""
    ys = np.asarray(ys, dtype=complex).ravel()
    if ys.size == 0:
        return np.zeros(0, complex), np.zeros(0, float)
    close = np.abs(ys[:, None] - ys[None, :]) <= rel * (1 + np.abs(ys[None, :]))
    owner = np.argmax(close, axis=1)                    # the first value equal to each
    for _ in range(4):                                  # chains of near-equal values: to the head
        nxt = owner[owner]
        if np.array_equal(nxt, owner):
            break
        owner = nxt
    idx = np.flatnonzero(owner == np.arange(ys.size))
    return ys[idx], np.bincount(owner, minlength=ys.size)[idx].astype(float)


def _new_rows(old, new, tol=1e-7):
    """Which rows of new (rotated half-angles) are not among the rows of old."""
    if len(new) == 0 or len(old) == 0:
        return np.ones(len(new), bool)
    keep = _distinct_z(np.concatenate([old, new]), tol)
    return np.isin(np.arange(len(new)) + len(old), keep)


def _near(y3, ys, rel):
    """Which of y3 have some ys within rel (relative)."""
    if ys.size == 0:
        return np.zeros(y3.size, bool)
    return (np.abs(y3[:, None] - ys[None, :]) <= rel * (1 + np.abs(ys[None, :]))).any(axis=1)


_PROBE = np.array([0.31, -0.57, 0.73, 0.11, -0.89, 0.43]) * (1 + 0.6j)


def _distinct(angles: np.ndarray, tol=1e-6) -> np.ndarray:
    """Indices of the distinct rows among complex angle vectors (compared through exp(i angle)).

    Rows are first compared through one generic linear combination (equal rows give equal values);
    only pairs that agree there are compared in full.  The first row of each set of equal ones stays."""
    return _distinct_unit(np.exp(1j * np.asarray(angles)), tol)


def _distinct_z(z: np.ndarray, tol=1e-6) -> np.ndarray:
    """_distinct of the angles 2 atan(z) of half-angle rows z, through exp(2i atan z) = (1 + iz)/(1 - iz)."""
    z = np.asarray(z)
    with np.errstate(all="ignore"):
        return _distinct_unit((1 + 1j * z) / (1 - 1j * z), tol)


def _distinct_unit(f: np.ndarray, tol) -> np.ndarray:
    n = len(f)
    if n == 0:
        return np.zeros(0, int)
    proj = f @ _PROBE[:f.shape[1]]
    order = np.argsort(proj.real)
    pr = proj.real[order]
    dup = np.zeros(n, bool)
    # candidate pairs: neighbours in the sorted projection closer than the tolerance; the gap grows
    # with the shift, so the first shift without candidates ends the search
    for shift in range(1, n):
        cand = (pr[shift:] - pr[:n - shift]) < 4 * tol
        if not cand.any():
            break
        i = order[:n - shift][cand]
        j = order[shift:][cand]
        near = (np.abs(proj[i] - proj[j]) < 4 * tol) & (np.abs(f[i] - f[j]).max(axis=1) < tol)
        dup[np.maximum(i, j)[near]] = True
    return np.flatnonzero(~dup)


def half_angles(angles) -> list:
    """The paper's x_i = tan(psi_i/2), y_i = tan(theta_i/2) (None at an angle of pi)."""
    out = []
    for a in np.asarray(angles, dtype=float):
        c = math.cos(a / 2)
        out.append(None if abs(c) < 1e-12 else math.tan(a / 2))
    return out


class Native:
    """The runtime C of runtime/c/vgt_track.c (tracking step, trajectory, forward kinematics) for one model."""

    STATUS = {0: "converged", 3: "invalid input", 5: "not converged", 4: "model evaluation failed",
              6: "singular Jacobian (branch point)"}   # mg_status.h

    def __init__(self, m):
        from .. import native
        self.ffi, self.lib, self.m = native.ffi, native.lib(), m
        f = self.ffi.new("mg_vgt_model *")
        f.constraint_residual = self.ffi.cast("mg_vgt_constraint_fn", m.fnptr("constraint_residual"))
        f.fk_residual = self.ffi.cast("mg_vgt_fk_fn", m.fnptr("fk_residual"))
        f.actuator_lengths = self.ffi.cast("mg_vgt_lengths_fn", m.fnptr("actuator_lengths"))
        self.model = f
        self._rep = self.ffi.new("mg_vgt_report *")

    def _buf(self, a):
        return self.ffi.from_buffer("double[]", a)

    def track_step(self, pose, angles, max_iter=20, tol=1e-11):
        """(angles, lengths, report dict) of this cycle's pose, starting from the previous angles."""
        pose = np.ascontiguousarray(pose, dtype=float).reshape(16)
        q = np.array(angles, dtype=float).reshape(6)
        lengths = np.empty(6)
        self.lib.mg_vgt_track_step(self.model, self._buf(pose), self._buf(q), self._buf(lengths),
                                   max_iter, tol, self._rep)
        return q, lengths, self._report(self._rep)

    def track(self, poses, angles_start, max_iter=20, tol=1e-11):
        """Angles (n, 6), lengths (n, 6) and per-step status (n,) along a pose trajectory (n, 4, 4)."""
        poses = np.ascontiguousarray(poses, dtype=float).reshape(-1, 16)
        n = poses.shape[0]
        start = np.ascontiguousarray(angles_start, dtype=float).reshape(6)
        q, L = np.empty((n, 6)), np.empty((n, 6))
        reps = self.ffi.new("mg_vgt_report[]", max(n, 1))
        self.lib.mg_vgt_track(self.model, n, self._buf(poses), self._buf(start), self._buf(q), self._buf(L),
                              max_iter, tol, reps)
        return q, L, np.array([reps[i].status for i in range(n)])

    def forward(self, lengths, pose_start, angles_start, max_iter=30, tol=1e-11):
        """(pose, angles, report dict): the pose whose actuators have ``lengths``, near the start."""
        L = np.ascontiguousarray(lengths, dtype=float).reshape(6)
        T = np.array(pose_start, dtype=float).reshape(16)
        q = np.array(angles_start, dtype=float).reshape(6)
        self.lib.mg_vgt_forward(self.model, self._buf(L), self._buf(T), self._buf(q), max_iter, tol, self._rep)
        return T.reshape(4, 4), q, self._report(self._rep)

    def forward_path(self, lengths, pose_start, angles_start, substeps=8, max_iter=30, tol=1e-11):
        """(pose, angles, report dict): FK by continuation in the lengths from the start's own, so the
        answer stays on the start's assembly (mg_vgt_forward_path)."""
        L = np.ascontiguousarray(lengths, dtype=float).reshape(6)
        T = np.array(pose_start, dtype=float).reshape(16)
        q = np.array(angles_start, dtype=float).reshape(6)
        self.lib.mg_vgt_forward_path(self.model, self._buf(L), self._buf(T), self._buf(q), substeps, max_iter,
                                     tol, self._rep)
        return T.reshape(4, 4), q, self._report(self._rep)

    def _report(self, rep):
        return {"status": rep.status, "message": self.STATUS.get(rep.status, str(rep.status)),
                "iterations": rep.iterations, "residual": rep.residual}
