"""The pinching derivation against the paper's equations (Yoshida et al. 2010), symbolically.

The system is built over an *abstract* contour (X_i(s), Y_i(s) undefined functions), so these are statements
about the paper's general model, not one curve.  sin(theta_i) = X', cos(theta_i) = Y' (unit tangent).
"""
from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from conftest import lambdified_of
from derive import lagrange
from derive.pinching import S, Contour, Finger, System, rot

R = sp.Rational


@pytest.fixture(scope="module")
def abstract():
    fingers = []
    for i, (n, iota, base, beta) in enumerate([(3, 1, (0, 0), sp.pi), (2, -1, (R(63, 1000), 0), 0)]):
        X, Y = sp.Function(f"X{i + 1}")(S), sp.Function(f"Y{i + 1}")(S)
        ls = sp.symbols(f"l{i + 1}1:{i + 1}{n + 1}", positive=True)
        ms = sp.symbols(f"m{i + 1}1:{i + 1}{n + 1}", positive=True)
        fingers.append(Finger(sp.Matrix(base), beta, list(ls), list(ms), sp.Symbol("r0"), sp.Symbol(f"r{i + 1}"),
                              [0] * n, [True] * n, Contour(X, Y, iota, 0, (-1, 1))))
    Mo, Io = sp.symbols("M I", positive=True)
    return System(fingers, Mo, Io), Mo, Io


def _paper_rows(sysm, Mo, Io, udot, lam, tau):
    """Eqs (25)-(29) with (30), written from the paper (the finger rows' velocity terms are taken apart)."""
    th = sysm.theta
    f1, f2, l1, l2 = lam
    sin_i = [sp.sin(th) * cp[1] + sp.cos(th) * cp[0] for cp in sysm.cp]    # sin(theta + theta_i)
    cos_i = [sp.cos(th) * cp[1] - sp.sin(th) * cp[0] for cp in sysm.cp]    # cos(theta + theta_i)
    b = [sp.Matrix([sin_i[i], cos_i[i]]) for i in range(2)]
    n1 = sp.Matrix([cos_i[0], -sin_i[0]])
    n2 = sp.Matrix([-cos_i[1], sin_i[1]])
    lb, ln = sysm.lb, sysm.ln
    r1, r2 = sysm.fingers[0].tip_radius, sysm.fingers[1].tip_radius
    e25 = Io * udot[-1] - f1 * lb[0] + f2 * lb[1] - l1 * ln[0] + l2 * ln[1]
    e26 = Mo * udot[-3] - f1 * cos_i[0] + f2 * cos_i[1] - l1 * sin_i[0] - l2 * sin_i[1]
    e27 = Mo * udot[-2] + f1 * sin_i[0] - f2 * sin_i[1] - l1 * cos_i[0] - l2 * cos_i[1]
    J1, J2 = sysm.jac
    e28 = f1 * J1.T * n1 + l1 * (J1.T * b[0] - r1 * sp.ones(3, 1)) - sp.Matrix(tau[:3])
    e29 = f2 * J2.T * n2 + l2 * (J2.T * b[1] + r2 * sp.ones(2, 1)) - sp.Matrix(tau[3:5])
    return e25, e26, e27, e28, e29


TH = sp.symbols("theta_1 theta_2")


def _zero(e):
    """e == 0 for unit-speed contours: c_i'(s_i) = (sin theta_i, cos theta_i), as the paper's eqs (1), (2)."""
    for i in range(2):
        si = sp.Symbol(f"s{i + 1}")
        X, Y = sp.Function(f"X{i + 1}")(si), sp.Function(f"Y{i + 1}")(si)
        e = e.subs({X.diff(si): sp.sin(TH[i]), Y.diff(si): sp.cos(TH[i])})
    return sp.simplify(sp.expand(e)) == 0


def test_object_rows_match_25_to_27(abstract):
    sysm, Mo, Io = abstract
    q, u = list(sysm.q), list(sysm.u)
    udot = sp.symbols("a0:8")
    lam = sp.symbols("f1 f2 lambda1 lambda2")
    tau = sp.symbols("tau0:8")
    derived = lagrange.equations(sysm.kinetic, q, u, udot, sysm.rows(), lam, list(tau[:5]) + [0, 0, 0])
    e25, e26, e27, _, _ = _paper_rows(sysm, Mo, Io, udot, lam, tau)
    assert _zero(derived[5] - e26)
    assert _zero(derived[6] - e27)
    # theta row: the derived gradient of Q_i (at fixed s_i) carries R_i where the paper has l_bi; they differ by
    # the tangency residual T_i = R_i - l_bi, i.e. they agree on the contact manifold
    T1, T2 = sysm.T
    assert _zero(derived[7] - e25 - (-lam[0] * T1 + lam[1] * T2))


def test_finger_rows_match_28_29(abstract):
    sysm, Mo, Io = abstract
    q, u = list(sysm.q), list(sysm.u)
    udot = sp.symbols("a0:8")
    lam = sp.symbols("f1 f2 lambda1 lambda2")
    tau = sp.symbols("tau0:8")
    A = sysm.rows()
    derived = lagrange.equations(sysm.kinetic, q, u, udot, A, lam, list(tau[:5]) + [0, 0, 0])
    M = lagrange.mass_matrix(sysm.kinetic, u)
    F = lagrange.forcing(sysm.kinetic, q, u)
    _, _, _, e28, e29 = _paper_rows(sysm, Mo, Io, udot, lam, tau)
    # constraint and input terms: derived minus (G qdd - F) must equal the paper's f J^T n + lambda(J^T b -+ r e) - u
    rest = derived - (M * sp.Matrix(udot) - F)
    for k in range(3):
        assert _zero(rest[k] - e28[k])
    for k in range(2):
        assert _zero(rest[3 + k] - e29[k])
    # fingers and object decouple in M; the velocity terms have the form (1/2 G' + S) q' with S skew:
    # q'^T (-F - 1/2 G' q') = 0 for each finger
    for i, (lo, hi) in enumerate([(0, 3), (3, 5)]):
        G = M[lo:hi, lo:hi]
        assert all(M[a, b] == 0 for a in range(lo, hi) for b in range(8) if not lo <= b < hi)
        qd = sp.Matrix(u[lo:hi])
        Gdot = G.applyfunc(lambda e: sum(sp.diff(e, q[j]) * u[j] for j in range(8)))
        assert _zero((qd.T * (-F[lo:hi, :] - Gdot * qd / 2))[0])


def test_pfaffian_rows_are_22_23(abstract):
    """Rolling rows: (J1^T b1 - r1 e1, -b1, -l_n1) (eq (22), derived here) and (J2^T b2 + r2 e2, -b2, l_n2) (23)."""
    sysm, _, _ = abstract
    A = sysm.rows()
    th = sysm.theta
    r = [f.tip_radius for f in sysm.fingers]
    for i, (lo, hi, sign) in enumerate([(0, 3, -1), (3, 5, 1)]):
        cp = sysm.cp[i]
        b = sp.Matrix([sp.sin(th) * cp[1] + sp.cos(th) * cp[0], sp.cos(th) * cp[1] - sp.sin(th) * cp[0]])
        row = A[2 + i, :]
        expect = list(sysm.jac[i].T * b + sign * r[i] * sp.ones(hi - lo, 1))
        for k in range(8):
            if lo <= k < hi:
                want = expect[k - lo]
            elif k in (5, 6):
                want = -b[k - 5]
            elif k == 7:
                want = -sysm.ln[0] if i == 0 else sysm.ln[1]
            else:
                want = 0
            assert _zero(row[k] - want), (i, k)


def test_contact_constraint_5_sign(abstract):
    """Q1 as derived is -(x - x01) cos(th + th1) + (y - y01) sin(th + th1) + r1 + l_n1; the printed eq (5) has
    -(y - y01) sin: it would give the normal force on the object the wrong y component (contradicting (27))."""
    sysm, _, _ = abstract
    th, x, y = sysm.theta, sysm.x, sysm.y
    cp = sysm.cp[0]
    s_, c_ = sp.sin(th) * cp[1] + sp.cos(th) * cp[0], sp.cos(th) * cp[1] - sp.sin(th) * cp[0]
    x01, y01 = sysm.tip[0]
    r1 = sysm.fingers[0].tip_radius
    corrected = -(x - x01) * c_ + (y - y01) * s_ + r1 + sysm.ln[0]
    printed = -(x - x01) * c_ - (y - y01) * s_ + r1 + sysm.ln[0]
    assert _zero(sysm.Q[0] - corrected)
    assert not _zero(sysm.Q[0] - printed)
    # eq (6) as printed (with its bracket fixed) is right
    cp2 = sysm.cp[1]
    s2, c2 = sp.sin(th) * cp2[1] + sp.cos(th) * cp2[0], sp.cos(th) * cp2[1] - sp.sin(th) * cp2[0]
    x02, y02 = sysm.tip[1]
    r2 = sysm.fingers[1].tip_radius
    assert _zero(sysm.Q[1] - ((x - x02) * c2 - (y - y02) * s2 + r2 + sysm.ln[1]))


def test_curvature_32_corrected():
    """kappa = X''Y' - X'Y'' is d(theta_1)/ds for the paper's catenary (35)-(36); the printed X''Y' - X'Y' is not."""
    X = -R(3, 100) + sp.sqrt(1 + 4 * 50 ** 2 * S ** 2) / 100
    Y = sp.asinh(100 * S) / 100
    Xp, Yp, Xpp, Ypp = X.diff(S), Y.diff(S), X.diff(S, 2), Y.diff(S, 2)
    theta1 = sp.atan(Xp / Yp)
    assert sp.simplify(Xp ** 2 + Yp ** 2 - 1) == 0
    assert sp.simplify(Xpp * Yp - Xp * Ypp - theta1.diff(S)) == 0
    assert sp.simplify(Xpp * Yp - Xp * Ypp - 100 / (1 + 10000 * S ** 2)) == 0
    assert sp.simplify(Xpp * Yp - Xp * Yp - theta1.diff(S)) != 0


def _consistent_state(lam_model):
    from runtime.pinching.reference_sympy import initialise
    return initialise(lam_model)


@pytest.fixture(scope="module")
def lam_model(root):
    return lambdified_of(root / "models" / "yoshida2010_pinching.toml")


def test_s_update_31_corrected(lam_model, root):
    """On the contact manifold with A u = 0, the tangency condition T_i = 0 fixes s_i'; eq (31) as corrected
    (finger 2: s2' = -r2 (p2' - theta') / (1 - r2 kappa2)) gives it, the printed (31) does not for finger 2."""
    from derive import pinching
    from derive.model import load_model
    model = load_model(root / "models" / "yoshida2010_pinching.toml")
    fingers = [pinching.read_finger(t) for t in model.root.tables("fingers")]
    sysm = System(fingers, 1, 1)
    Ts = sp.Matrix(sysm.T)
    exact = [-(Ts[i:i + 1, :].jacobian(list(sysm.q)) * sysm.u)[0] / sp.diff(Ts[i], sysm.s[i]) for i in range(2)]
    paper_fixed = sysm.s_rate_paper()
    r2 = fingers[1].tip_radius
    pdot2 = sysm.u[3] + sysm.u[4]
    printed2 = r2 / (1 + r2 * sysm.kappa[1]) * (pdot2 - sysm.u[-1])
    args = list(sysm.q) + list(sysm.s) + list(sysm.u)
    fx = sp.lambdify(args, [*exact, *paper_fixed, printed2])
    q, s, _, _ = _consistent_state(lam_model)
    rng = np.random.default_rng(5)
    A = lam_model.constraint_jacobian(q, s)
    null = np.linalg.svd(A)[2][4:].T
    for _ in range(5):
        u = null @ rng.normal(size=4)
        e1, e2, p1, p2, pr2 = fx(*q, *s, *u)
        assert abs(e1 - p1) < 1e-12 * abs(e1) + 1e-15
        assert abs(e2 - p2) < 1e-12 * abs(e2) + 1e-15
        assert abs(pr2 - e2) > 1e-3 * abs(e2)   # the printed (31) has the wrong sign for finger 2


def test_rolling_integrates_to_12_20(lam_model):
    """d/dt Rbar_i = rho_i (the rolling constraint) whenever Q_i = 0, for any s_i' (eqs (13), (21))."""
    spec = lam_model.spec
    fn = spec.function("constraint_residual")
    q_sym, s_sym = fn.inputs[0].symbols, fn.inputs[1].symbols
    rbar = fn.outputs[0].expr[2:4, :]
    A = spec.function("constraint_jacobian").outputs[0].expr
    grad_q, grad_s = rbar.jacobian(list(q_sym)), rbar.jacobian(list(s_sym))
    f = sp.lambdify([list(q_sym), list(s_sym)], [grad_q, grad_s, A])
    q, s, _, _ = _consistent_state(lam_model)
    gq, gs, Av = (np.array(v, float) for v in f(q, s))
    rng = np.random.default_rng(2)
    u, sdot = rng.normal(size=8), rng.normal(size=2)
    assert np.allclose(gq @ u + gs @ sdot, Av[2:] @ u, rtol=0, atol=1e-12)
    assert np.allclose(gs, 0, atol=1e-12)
