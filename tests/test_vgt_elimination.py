"""The paper's elimination, symbolically: eqs (4), (11), (16), (18) and the degrees 4, 16, 128.

Degrees are checked in exact rational arithmetic on biquadratics with random integer k_ij (generic
for the structure of (4)) and on the model's own k_ij at a rational pose.  For (18) the determinant
is never expanded: a matrix polynomial whose rows have degrees d_i has det of degree sum(d_i) exactly
when the matrix of the rows' leading coefficients is nonsingular -- checked exactly.
"""
from __future__ import annotations

import itertools
import random

import numpy as np
import pytest
import sympy as sp
import sympy.combinatorics
from sympy.polys.matrices import DomainMatrix

from derive import resultant, vgt
from derive.model import load_model

X, Y = sp.symbols("X Y")
MODEL = "models/xu2001_triple_octahedron.toml"


def test_sylvester_and_bezout_vanish_at_a_common_root():
    f = sp.expand((X - 2) * (3 * X**2 + X - 5))
    g = sp.expand((X - 2) * (X**3 - 7 * X + 1))
    assert resultant.sylvester_matrix(f, g, X).det() == 0
    assert resultant.bezout_matrix(f, g, X).det() == 0
    h = sp.expand((X + 1) * (X**3 - 7 * X + 1))
    S, B = resultant.sylvester_matrix(f, h, X), resultant.bezout_matrix(f, h, X)
    assert S.shape == (7, 7) and B.shape == (4, 4)
    assert S.det() == sp.resultant(f, h, X)
    # |det B| = |Res| * lc(h)^(deg h - deg f), and h is monic
    assert abs(B.det()) == abs(sp.resultant(f, h, X))


def test_bezout_is_the_papers_bracket_matrix_16():
    a1, b1, c1, d1, e1, a2, b2, c2, d2, e2 = sp.symbols("a1 b1 c1 d1 e1 a2 b2 c2 d2 e2")
    f = a1 * Y**4 + b1 * Y**3 + c1 * Y**2 + d1 * Y + e1
    g = a2 * Y**4 + b2 * Y**3 + c2 * Y**2 + d2 * Y + e2
    br = lambda u1, u2, v1, v2: u1 * v2 - u2 * v1          # (uv) = u1 v2 - u2 v1
    ab, ac, ad, ae = br(a1, a2, b1, b2), br(a1, a2, c1, c2), br(a1, a2, d1, d2), br(a1, a2, e1, e2)
    bc, bd, be = br(b1, b2, c1, c2), br(b1, b2, d1, d2), br(b1, b2, e1, e2)
    cd, ce, de = br(c1, c2, d1, d2), br(c1, c2, e1, e2), br(d1, d2, e1, e2)
    paper = sp.Matrix([[ab, ac, ad, ae], [ac, ad + bc, ae + bd, be],
                       [ad, ae + bd, be + cd, ce], [ae, be, ce, de]])
    assert (resultant.bezout_matrix(f, g, Y, 4) - paper).applyfunc(sp.expand) == sp.zeros(4, 4)


def _random_k(seed):
    rnd = random.Random(seed)
    return sp.Matrix(6, 9, lambda i, j: sp.Integer(rnd.randint(-9, 9)) or sp.Integer(1))


def _model_k():
    """The model's k_ij at a pose, rounded to rationals (QQ arithmetic; the geometry's sqrt(3) would
    make the exact determinants far slower without changing any degree)."""
    g = vgt.read_geometry(load_model(MODEL))
    w = sp.Matrix([sp.Rational(1, 7), sp.Rational(-1, 5), sp.Rational(1, 9)])
    W = sp.Matrix([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
    R = (sp.eye(3) - W).inv() * (sp.eye(3) + W)        # Cayley: an exact rational rotation
    T = sp.eye(4)
    T[:3, :3] = R
    T[:3, 3] = [3, -2, 58]
    return vgt.biquadratics_eq4(g, T).applyfunc(lambda v: sp.Rational(str(sp.N(v, 20))))


def _eliminants(k):
    q12 = sp.expand(vgt.sylvester_eq11(k, 0, vgt.X1).det(method="berkowitz"))
    r13 = sp.expand(vgt.sylvester_eq11(k, 2, vgt.X3).det(method="berkowitz"))
    r14 = sp.expand(vgt.sylvester_eq11(k, 4, vgt.X2).det(method="berkowitz"))
    return q12, r13, r14


@pytest.mark.parametrize("which", ["random", "model"])
def test_degrees_4_16_128(which):
    k = _random_k(3) if which == "random" else _model_k()
    Y1, Y2, Y3 = vgt.Y1, vgt.Y2, vgt.Y3
    q12, r13, r14 = _eliminants(k)
    # eq (12): det (11) is quartic in y1 with coefficients quartic in y3; (13), (14) likewise
    assert sp.Poly(q12, Y1).degree() == 4 and sp.Poly(q12, Y3).degree() == 4
    assert sp.Poly(r13, Y2).degree() == 4 and sp.Poly(r13, Y3).degree() == 4
    assert sp.Poly(r14, Y2).degree() == 4 and sp.Poly(r14, Y1).degree() == 4
    # eq (17): det of the Bezout matrix (16) has degree 16 in y1 and in y3
    B = vgt.bezout_eq16(r13, r14)
    assert B.shape == (4, 4) and not B.has(Y2)
    # Leibniz formula in exact Poly arithmetic, over the integers: each entry's denominators cleared (a nonzero
    # factor per entry scales det by a nonzero constant, so the degrees are those of det (16))
    P = [[sp.Poly(B[i, j], Y1, Y3, domain=sp.QQ).clear_denoms(convert=True)[1] for j in range(4)] for i in range(4)]
    p17 = sp.Poly(0, Y1, Y3, domain=sp.ZZ)
    for perm in itertools.permutations(range(4)):
        term = sp.Poly(sp.combinatorics.Permutation(list(perm)).signature(), Y1, Y3, domain=sp.ZZ)
        for i, j in enumerate(perm):
            term = term * P[i][j]
        p17 = p17 + term
    assert p17.degree(Y1) == 16 and p17.degree(Y3) == 16
    # eq (18): 20x20 Sylvester matrix in y1; rows of p have degree 16 in y3, rows of q degree 4
    S = vgt.sylvester_eq18(p17.as_expr(), q12)
    assert S.shape == (20, 20) and not S.has(Y1)
    degrees = [16] * 4 + [4] * 16
    lead = sp.Matrix(20, 20, lambda i, j: sp.Poly(S[i, j], Y3).coeff_monomial(Y3**degrees[i]))
    assert all(sp.Poly(S[i, j], Y3).degree() <= degrees[i] for i in range(20) for j in range(20))
    assert sum(degrees) == 128 and DomainMatrix.from_Matrix(lead).convert_to(sp.QQ).det() != 0   # exact


def test_numeric_elimination_matches_symbolic_coefficients():
    """The generated coefficient arrays equal the symbolic determinants; p = det (16) by interpolation."""
    import runtime
    from runtime.vgt import solver as rv
    m = runtime.load("xu2001_triple_octahedron")
    rng = np.random.default_rng(0)
    k = rng.normal(size=(6, 9))
    ks = sp.Matrix(6, 9, lambda i, j: sp.Float(k[i, j], 30))
    q12, r13, r14 = _eliminants(ks)
    Y1, Y2, Y3 = vgt.Y1, vgt.Y2, vgt.Y3
    for got, expr, u, v in ((m.sylvester_x1(k), q12, Y1, Y3), (m.sylvester_x3(k), r13, Y2, Y3),
                            (m.sylvester_x2(k), r14, Y2, Y1)):
        want = np.array(vgt.coefficient_array(expr, u, v, 4, 4), dtype=float)
        assert np.allclose(got, want, rtol=1e-12, atol=1e-12 * np.abs(want).max())
    a, b = m.sylvester_x3(k), m.sylvester_x2(k)
    entries = m.bezout_y2(a, b).reshape(4, 4, 5, 5)
    p = rv.det_bivariate(entries, 16)
    y1, y3 = 0.37 - 0.2j, -0.81 + 0.4j
    E = np.einsum("rcij,i,j->rc", entries, y1 ** np.arange(5), y3 ** np.arange(5))
    assert np.isclose(np.polynomial.polynomial.polyval2d(y1, y3, p), np.linalg.det(E), rtol=1e-10)


def test_companion_gives_the_eliminant_roots():
    """Eigenvalues of the 128x128 linearisation make the 20x20 matrix (18) singular."""
    from runtime.vgt import solver as rv
    rng = np.random.default_rng(5)
    p, q = rng.normal(size=(17, 17)), rng.normal(size=(5, 5))
    M = rv.sylvester_18(p, q)
    lam = rv.companion_roots(M, [16] * 4 + [4] * 16)
    assert lam.size == 128 and np.all(np.isfinite(lam))
    for l in lam[:: 16]:
        s = np.linalg.svd(np.einsum("j,jab->ab", l ** np.arange(17), M), compute_uv=False)
        assert s[-1] < 1e-8 * s[0]
