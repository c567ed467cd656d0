"""Rotated half-angles: the offsets that keep every solution's half-angles finite, the Moebius change of
variable of the k_ij of eqs (4), and the paper's own half-angles for reporting."""
from __future__ import annotations

import functools
import math

import numpy as np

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


def _moebius(tau: float) -> np.ndarray:
    """M with c' = c @ M: coefficients [t^2, t, 1] of a quadratic in t = tan(a/2) rewritten in
    t' = tan((a - alpha)/2), tau = tan(alpha/2), homogeneously (t : 1) = (t' + tau : 1 - tau t')."""
    return np.array([[1.0, 2 * tau, tau * tau], [-tau, 1 - tau * tau, tau], [tau * tau, -2 * tau, 1.0]])


@functools.lru_cache(maxsize=8)
def _moebius_pairs(offsets: tuple):
    """The Moebius matrices of each equation's two variables, stacked (M_a^T, M_b): (6, 3, 3) each."""
    M = [_moebius(math.tan(a / 2)) for a in offsets]
    return np.array([M[a].T for a, _ in PAIRS]), np.array([M[b] for _, b in PAIRS])


def rotate_k(k: np.ndarray, offsets=OFFSETS) -> np.ndarray:
    """The k_ij of eqs (4) in the rotated half-angles (each row is a 3x3 form in [x^2, x, 1] x [y^2, y, 1])."""
    MaT, Mb = _moebius_pairs(tuple(float(a) for a in np.asarray(offsets, dtype=float).ravel()))
    k = np.asarray(k, dtype=float)
    return (MaT @ k.reshape(6, 3, 3) @ Mb).reshape(k.shape)


def half_angles(angles) -> list:
    """The paper's x_i = tan(psi_i/2), y_i = tan(theta_i/2) (None at an angle of pi)."""
    out = []
    for a in np.asarray(angles, dtype=float):
        c = math.cos(a / 2)
        out.append(None if abs(c) < 1e-12 else math.tan(a / 2))
    return out
