"""Resultant matrices of two univariate polynomials (generic, reusable).

Both matrices act on the column of powers ``[x**(n-1), ..., x, 1]`` (highest
power first, as printed in the papers), so ``M * powers(x) == 0`` at a common
root ``x`` of ``f`` and ``g``; ``det M`` is (up to sign and a power of the
leading coefficients) the resultant ``Res_x(f, g)``.  Coefficients may be any
SymPy expressions (typically polynomials in the other, "hidden", variables).
"""
from __future__ import annotations

import sympy as sp


def coefficients(f: sp.Expr, x: sp.Symbol, degree: int | None = None) -> list[sp.Expr]:
    """Coefficients of ``f`` in ``x``, highest power first, padded to ``degree`` (default: the degree of f)."""
    p = sp.Poly(sp.expand(f), x)
    n = p.degree() if degree is None else degree
    if p.degree() > n:
        raise ValueError(f"{f} has degree {p.degree()} > {n} in {x}")
    return [p.coeff_monomial(x**k) for k in range(n, -1, -1)]


def sylvester_matrix(f: sp.Expr, g: sp.Expr, x: sp.Symbol,
                     deg_f: int | None = None, deg_g: int | None = None) -> sp.Matrix:
    """The (m+n)x(m+n) Sylvester matrix of f (degree m) and g (degree n) in x.

    Rows: f times x**(n-1), ..., x, 1, then g times x**(m-1), ..., 1; columns: x**(m+n-1) ... 1.
    Pass ``deg_f``/``deg_g`` to treat a vanishing leading coefficient as a coefficient (not a lower degree).
    """
    a = coefficients(f, x, deg_f)
    b = coefficients(g, x, deg_g)
    m, n = len(a) - 1, len(b) - 1
    size = m + n
    rows = []
    for coeffs, shifts in ((a, n), (b, m)):
        for s in range(shifts):
            rows.append([0] * s + list(coeffs) + [0] * (size - s - len(coeffs)))
    return sp.Matrix(rows)


def bezout_matrix(f: sp.Expr, g: sp.Expr, x: sp.Symbol, degree: int | None = None) -> sp.Matrix:
    """The n x n Cayley-Bezout matrix of f and g (both of degree <= n) in x.

    Built from the Cayley quotient (f(s) g(t) - f(t) g(s)) / (s - t) = sum B[i, j] s**(n-1-i) t**(n-1-j),
    so B is symmetric and B * [x**(n-1), ..., 1] = 0 at a common root.  For two quartics with coefficients
    (a, b, c, d, e) this is exactly the matrix of "bracket" minors (ab) = a1 b2 - a2 b1 printed as eq. (16)
    of Xu et al. (2001); size n instead of Sylvester's 2n.
    """
    n = degree if degree is not None else max(sp.Poly(sp.expand(f), x).degree(), sp.Poly(sp.expand(g), x).degree())
    a = coefficients(f, x, n)[::-1]   # ascending: a[k] multiplies x**k
    b = coefficients(g, x, n)[::-1]
    # (f(s)g(t) - f(t)g(s))/(s-t) = sum_{k>l} (a_k b_l - a_l b_k) (s^k t^l - s^l t^k)/(s-t), and
    # (s^k t^l - s^l t^k)/(s-t) = sum_{r=0}^{k-l-1} s^(l+r) t^(k-1-r)   (k > l).
    B = sp.zeros(n, n)
    for k in range(n + 1):
        for l in range(k):
            bracket = a[k] * b[l] - a[l] * b[k]
            for r in range(k - l):
                i, j = l + r, k - 1 - r      # powers of s and t
                B[n - 1 - i, n - 1 - j] += bracket
    return B.applyfunc(sp.expand)
