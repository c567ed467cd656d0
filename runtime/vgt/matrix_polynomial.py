"""Matrix-polynomial algebra of eqs (16)-(18): det of a bivariate polynomial matrix by exact interpolation,
the Sylvester matrix (18) as coefficient matrices, its column-degree companion linearisation (LAPACK, the
"fast" method and the tests' cross-check), and Aberth / deflated Newton on its determinant (NumPy)."""
from __future__ import annotations

import numpy as np
import scipy.linalg as sla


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
            g = _log_det_derivative(M, flat, j, lam)
            if g is None:
                break
            D = lam[:, None] - lam[None, :]
            np.fill_diagonal(D, np.inf)
            step = 1.0 / (g - np.sum(1.0 / D, axis=1))
        ok = np.isfinite(step) & (np.abs(step) < 0.5 * (1 + np.abs(lam)))
        lam = lam - np.where(ok, step, 0)
        if np.all(np.abs(step[ok]) < 1e-14 * (1 + np.abs(lam[ok]))):
            break
    return lam


def _log_det_derivative(M: np.ndarray, flat: np.ndarray, j: np.ndarray, x: np.ndarray):
    """d/dx log det M(x) = tr(M(x)^-1 M'(x)) at every point of x (None when a M(x) is singular)."""
    pw = x[:, None] ** j[None, :]
    dpw = np.where(j > 0, j * x[:, None] ** np.maximum(j - 1, 0), 0)
    Mv = (pw @ flat).reshape(-1, *M.shape[1:])
    Md = (dpw @ flat).reshape(-1, *M.shape[1:])
    try:
        return np.trace(np.linalg.solve(Mv, Md), axis1=1, axis2=2)
    except np.linalg.LinAlgError:
        return None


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
            g = _log_det_derivative(M, flat, j, x)
            if g is None:
                break
            g = g - np.sum(counts[None, :] / (x[:, None] - known[None, :]), axis=1)
            step = 1.0 / g
        ok = np.isfinite(step) & (np.abs(step) < 0.5 * (1 + np.abs(x)))
        x = np.where(ok, x - step, np.nan)
        lam[active] = x
        idx = np.flatnonzero(active)
        active[idx[~ok | (np.abs(step) < 1e-14 * (1 + np.abs(x)))]] = False
    return lam
