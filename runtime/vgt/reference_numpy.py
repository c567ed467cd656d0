"""The NumPy implementation of the recovery kernels (back-substitution through the quadratics of (4), Newton
on (4), residuals): the ``reference`` method, and the tests' oracle for the C kernels."""
from __future__ import annotations

import numpy as np

from .half_angle import PAIRS
from .matrix_polynomial import deflated_newton, refine_roots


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
    def angles(z, offsets):
        """(2 atan z + offsets, near-real mask)."""
        a = 2 * np.arctan(z) + offsets
        return a, np.max(np.abs(a.imag), axis=1) < 1e-7 if len(a) else np.zeros(0, bool)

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


def reciprocal_condition(kr, z):
    """1/cond of the Jacobian of (4) at rows of z: small for a multiple (singular) solution."""
    _, J = _system(kr.reshape(6, 3, 3), z)
    sv = np.linalg.svd(J, compute_uv=False)
    return sv[:, -1] / np.maximum(sv[:, 0], 1e-300)
