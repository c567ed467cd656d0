"""Rotation logarithm (log3) as a SymPy expression with explicit branches, for pose errors in optimisation.

``log3(R)`` is the rotation vector w (|w| <= pi) with exp([w]x) = R.  With c = (tr R - 1)/2 = cos(theta) and
v = vee(R - Rᵀ)/2 = sin(theta) a (a the unit axis):

* c >= ``NEAR_PI_COS`` (theta below about 2.5 rad): w = theta / sin(theta) v, theta = atan2(|v|, c); for
  |v|² < ``SMALL`` the factor is its series 1 + x/6 + 3x²/40 in x = |v|² (smooth at the identity, where the
  closed form is 0/0 and its derivative is not finite);
* c < ``NEAR_PI_COS`` (near pi, where v loses the axis): the axis from the symmetric part
  (R + Rᵀ)/2 - c I = (1 - c) a aᵀ, read from the column of its largest diagonal entry and turned to agree
  with v (at theta = pi exactly both signs are logarithms); w = theta a.

Writing a pose target as vee(R_goalᵀ R) = 0 instead has a second root at theta = pi; |log3(R_goalᵀ R)| is
the geodesic angle and has none.
"""
from __future__ import annotations

import sympy as sp

NEAR_PI_COS = sp.Rational(-4, 5)   # cos(theta) below which the near-pi branch is used (theta > 2.498 rad)
SMALL = sp.Rational(1, 10**8)      # |v|² below which theta/sin(theta) is its series (error < 1e-25)


def vee(S: sp.Matrix) -> sp.Matrix:
    """(S[2,1], S[0,2], S[1,0]) of a 3x3 matrix (the axial vector of its skew part when S is skew)."""
    return sp.Matrix([S[2, 1], S[0, 2], S[1, 0]])


def _floor(value, least):
    """``value`` wherever the branch reading it is used, and never below ``least`` elsewhere.

    CasADi's if_else evaluates and differentiates both branches, and reverse mode multiplies the unused
    branch's infinite partial (sqrt at 0, 1/(1 - c) at the identity) by its zero adjoint: NaN.  A Piecewise
    guard (x where ok, else 1) does not prevent it: SymPy folds sqrt(Piecewise) into Piecewise(sqrt(x), 1) and
    common-subexpression elimination then computes sqrt(x) outside the branch.  A Max keeps every square root
    and quotient finite with a finite derivative everywhere (fmax in C, ca.fmax in CasADi)."""
    return sp.Max(value, least)


def log3(R: sp.Matrix) -> sp.Matrix:
    """The rotation vector of the 3x3 rotation R (a 3x1 SymPy matrix with Piecewise branches)."""
    c = (R[0, 0] + R[1, 1] + R[2, 2] - 1) / 2
    v = vee(R - R.T) / 2
    x = (v.T * v)[0]
    s = sp.sqrt(_floor(x, SMALL))            # the branch using s has x >= SMALL
    factor = sp.Piecewise((1 + x / 6 + 3 * x**2 / 40, x < SMALL), (sp.atan2(s, c) / s, True))
    # at theta = pi exactly x = 0: sqrt(1e-32) moves atan2 by 1e-16, below half an ulp of pi
    theta = sp.atan2(sp.sqrt(_floor(x, SMALL**4)), c)
    B = (R + R.T) / 2 - c * sp.eye(3)
    one_minus_c = _floor(1 - c, sp.Rational(1, 10))   # > 1.8 where the near-pi branch is used

    def axis_from(k: int) -> sp.Matrix:
        # a_k^2 = B_kk / (1 - c) >= 1/3 for the largest diagonal entry (the one used); the others are floored
        # only.  The conditions are written without the floors (equal where the branch is used: near pi,
        # 1 - c > 0 and a = B[k, :] / ((1 - c) a_k)).
        sq = B[k, k] / one_minus_c
        ak = sp.sqrt(_floor(sq, sp.Rational(1, 10)))
        a = sp.Matrix([B[k, j] / (one_minus_c * ak) if j != k else ak for j in range(3)])
        sign = sp.Piecewise((-1, (B[k, :] * v)[0] < 0), (1, True))
        return sign * a

    a0, a1, a2 = axis_from(0), axis_from(1), axis_from(2)
    d0, d1, d2 = B[0, 0], B[1, 1], B[2, 2]
    near_pi = sp.Matrix([sp.Piecewise((a0[i], (d0 >= d1) & (d0 >= d2)), (a1[i], d1 >= d2), (a2[i], True))
                         for i in range(3)]) * theta
    return sp.Matrix([sp.Piecewise((factor * v[i], c >= NEAR_PI_COS), (near_pi[i], True)) for i in range(3)])
