"""Generated serial-arm dynamics (derive/serial_dynamics.py) against three independent computations:
Pinocchio's RNEA and CRBA on the same chain built numerically, the Euler–Lagrange equations of a separately
written Lagrangian differentiated by finite differences at 40 digits, and identities between the generated
functions; and the log3 rotation error (derive/so3.py)."""
from __future__ import annotations

import casadi as ca
import mpmath as mp
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import runtime
from derive.model import ModelError, load_model
from derive.serial import read_chain
from conftest import ROOT, run_cli

ARMS = ["toz2017_offset_wrist", "puma560"]


def chain(name):
    model = load_model(ROOT / "models" / f"{name}.toml", root=ROOT)
    conv, joints, base, tool, _ = read_chain(model)
    return conv, joints, np.array(base.tolist(), float)


def states(n, count, seed):
    rng = np.random.default_rng(seed)
    return [rng.uniform(-2.5, 2.5, (3, n)) for _ in range(count)]


# ---------------------------------------------------------------------------------------------- Pinocchio
def pinocchio_model(name):
    pin = pytest.importorskip("pinocchio", reason="pin (Pinocchio) is not installed: `make setup` installs it "
                                                  "from requirements-test.lock")
    m = runtime.load(name)
    conv, joints, B = chain(name)
    dyn = m.metadata["dynamics"]
    s, p, n = dyn["length_in_m"], np.array(dyn["p_default"]), len(joints)

    def rx(a):
        return pin.SE3(pin.utils.rotate("x", a), np.zeros(3))

    def rz(a):
        return pin.SE3(pin.utils.rotate("z", a), np.zeros(3))

    def tr(x=0.0, z=0.0):
        return pin.SE3(np.eye(3), np.array([x, 0.0, z]) * s)

    pm, parent = pin.Model(), 0
    prev = pin.SE3(B[:3, :3], B[:3, 3] * s)
    for i, j in enumerate(joints):
        al, a, d, th = (float(j[k]) for k in ("alpha", "a", "d", "theta"))
        if conv == "modified":        # joint i turns about z of DH frame i, which carries the link
            P, Y = rx(al) * tr(x=a) * rz(th) * tr(z=d), pin.SE3.Identity()
            if i == 0:
                P = prev * P
        else:                         # joint i turns about z of frame i-1; link i's frame is further on
            P, Y = prev, rz(th) * tr(z=d) * tr(x=a) * rx(al)
        jm = pin.JointModelRZ() if j["type"] == "revolute" else pin.JointModelPZ()
        jid = pm.addJoint(parent, jm, P, f"joint{i + 1}")
        k = 10 * i
        I = np.array([[p[k + 4], p[k + 7], p[k + 8]], [p[k + 7], p[k + 5], p[k + 9]],
                      [p[k + 8], p[k + 9], p[k + 6]]]) * s * s
        pm.appendBodyToJoint(jid, Y.act(pin.Inertia(p[k], p[k + 1:k + 4] * s, I)), pin.SE3.Identity())
        parent, prev = jid, Y
    pm.gravity = pin.Motion(np.r_[p[10 * n:], 0.0, 0.0, 0.0])
    return pin, pm, m, p


@pytest.mark.parametrize("name", ARMS)
def test_inverse_dynamics_and_mass_matrix_equal_pinocchio(name):
    pin, pm, m, p = pinocchio_model(name)
    data = pm.createData()
    n = pm.nq
    for q, qd, qdd in states(n, 25, 1):
        tau_ref = pin.rnea(pm, data, q, qd, qdd)
        M_ref = pin.crba(pm, data, q)
        M_ref = np.triu(M_ref) + np.triu(M_ref, 1).T
        g_ref = pin.computeGeneralizedGravity(pm, data, q)
        scale = max(1.0, np.abs(tau_ref).max())
        assert np.abs(m.inverse_dynamics(q, qd, qdd, p) - tau_ref).max() <= 1e-10 * scale
        assert np.abs(m.mass_matrix(q, p) - M_ref).max() <= 1e-10 * max(1.0, np.abs(M_ref).max())
        assert np.abs(m.gravity_torque(q, p) - g_ref).max() <= 1e-10 * max(1.0, np.abs(g_ref).max())
        c_ref = pin.rnea(pm, data, q, qd, np.zeros(n)) - g_ref
        assert np.abs(m.coriolis_centrifugal(q, qd, p) - c_ref).max() <= 1e-10 * scale


# ------------------------------------------------------------------------- Lagrangian, finite differences
DPS = 40   # set where it is used (mp.workdps): other test files share this process's mpmath


def _mp_link(conv, alpha, a, d, theta, derivative=False):
    """The DH row's transform, or its derivative in theta."""
    ca_, sa, ct, st = mp.cos(alpha), mp.sin(alpha), mp.cos(theta), mp.sin(theta)
    Rz = mp.matrix([[ct, -st, 0, 0], [st, ct, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])
    if derivative:
        Rz = mp.matrix([[-st, -ct, 0, 0], [ct, -st, 0, 0], [0, 0, 0, 0], [0, 0, 0, 0]])
    Rx = mp.matrix([[1, 0, 0, 0], [0, ca_, -sa, 0], [0, sa, ca_, 0], [0, 0, 0, 1]])
    Tx = mp.matrix([[1, 0, 0, a], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])
    Tz = mp.matrix([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, d], [0, 0, 0, 1]])
    return Rz * Tz * Tx * Rx if conv == "standard" else Rx * Tx * Rz * Tz


def lagrangian(name):
    """L(q, qd) = T - V from forward kinematics (frames and their time derivatives by the product rule;
    revolute joints only, as in both arms)."""
    m = runtime.load(name)
    conv, joints, B = chain(name)
    dyn = m.metadata["dynamics"]
    with mp.workdps(DPS):
        s, p, n = mp.mpf(dyn["length_in_m"]), [mp.mpf(x) for x in dyn["p_default"]], len(joints)
        rows = [tuple(mp.mpf(str(float(j[k]))) if j[k].is_Float else mp.mpf(j[k].evalf(50)) for k in
                      ("alpha", "a", "d", "theta")) for j in joints]
    g = mp.matrix(p[10 * n:])
    base = mp.matrix(B.tolist())

    def L(q, qd):
        T, dT = base, mp.zeros(4, 4)
        energy = mp.mpf(0)
        for i, (al, a, d, th) in enumerate(rows):
            A = _mp_link(conv, al, a, d, th + q[i])
            dA = _mp_link(conv, al, a, d, th + q[i], derivative=True)
            T, dT = T * A, dT * A + T * dA * qd[i]
            k = 10 * i
            mass, c = p[k], mp.matrix(p[k + 1:k + 4])
            I = mp.matrix([[p[k + 4], p[k + 7], p[k + 8]], [p[k + 7], p[k + 5], p[k + 9]],
                           [p[k + 8], p[k + 9], p[k + 6]]])
            R, dR = T[:3, :3], dT[:3, :3]
            pc = (R * c + T[:3, 3]) * s
            vc = (dR * c + dT[:3, 3]) * s
            W = dR * R.T
            w = mp.matrix([W[2, 1], W[0, 2], W[1, 0]])
            Iw = R * I * R.T * s * s
            energy += mass * (vc.T * vc)[0] / 2 + (w.T * Iw * w)[0] / 2 + mass * (g.T * pc)[0]
        return energy
    return L, n


def euler_lagrange_fd(L, n, q, qd, qdd):
    """tau = d/dt dL/dqd - dL/dq, every derivative a central difference at 40 digits."""
    with mp.workdps(DPS):
        return _euler_lagrange_fd(L, n, q, qd, qdd)


def _euler_lagrange_fd(L, n, q, qd, qdd):
    h = mp.mpf("1e-12")
    q, qd, qdd = ([mp.mpf(float(x)) for x in v] for v in (q, qd, qdd))

    def dL_dqd(qq, vv):
        out = []
        for i in range(n):
            e = [h if j == i else 0 for j in range(n)]
            out.append((L(qq, [a + b for a, b in zip(vv, e)]) - L(qq, [a - b for a, b in zip(vv, e)])) / (2 * h))
        return out
    plus = dL_dqd([a + h * b for a, b in zip(q, qd)], [a + h * b for a, b in zip(qd, qdd)])
    minus = dL_dqd([a - h * b for a, b in zip(q, qd)], [a - h * b for a, b in zip(qd, qdd)])
    tau = []
    for i in range(n):
        e = [h if j == i else 0 for j in range(n)]
        dLdq = (L([a + b for a, b in zip(q, e)], qd) - L([a - b for a, b in zip(q, e)], qd)) / (2 * h)
        tau.append((plus[i] - minus[i]) / (2 * h) - dLdq)
    return np.array([float(t) for t in tau])


@pytest.mark.parametrize("name", ARMS)
def test_inverse_dynamics_equals_euler_lagrange_of_the_lagrangian(name):
    L, n = lagrangian(name)
    m = runtime.load(name)
    p = np.array(m.metadata["dynamics"]["p_default"])
    for q, qd, qdd in states(n, 2, 7):
        ref = euler_lagrange_fd(L, n, q, qd, qdd)
        got = m.inverse_dynamics(q, qd, qdd, p)
        assert np.abs(got - ref).max() <= 1e-10 * max(1.0, np.abs(ref).max()), (got, ref)


# ---------------------------------------------------------------------------------------------- identities
@pytest.mark.parametrize("name", ARMS)
def test_terms_add_up_and_casadi_equals_c(name):
    m = runtime.load(name)
    p = np.array(m.metadata["dynamics"]["p_default"])
    fid, fterms = m.casadi("inverse_dynamics"), m.casadi("dynamics_terms")
    for q, qd, qdd in states(m.metadata["n_joints"], 5, 3):
        M, h = m.dynamics_terms(q, qd, p)
        tau = m.inverse_dynamics(q, qd, qdd, p)
        np.testing.assert_allclose(M @ qdd + h, tau, rtol=0, atol=1e-11 * max(1, abs(tau).max()))
        np.testing.assert_allclose(h, m.coriolis_centrifugal(q, qd, p) + m.gravity_torque(q, p), rtol=0,
                                   atol=1e-12 * max(1, abs(h).max()))
        assert np.array_equal(M, M.T) and np.linalg.eigvalsh(M).min() > 0
        np.testing.assert_allclose(np.array(fid(q, qd, qdd, p)).ravel(), tau, rtol=1e-13, atol=1e-12)
        Mc, hc = fterms(q, qd, p)
        np.testing.assert_allclose(np.array(Mc), M, rtol=1e-13, atol=1e-13)
        # c is quadratic in qd: c(q, 2 qd) = 4 c(q, qd)
        c1, c2 = m.coriolis_centrifugal(q, qd, p), m.coriolis_centrifugal(q, 2 * qd, p)
        np.testing.assert_allclose(c2, 4 * c1, rtol=1e-12, atol=1e-12)


def test_torques_are_linear_in_the_inertial_parameters():
    m = runtime.load("toz2017_offset_wrist")
    p = np.array(m.metadata["dynamics"]["p_default"])
    n = m.metadata["n_joints"]
    heavy = p.copy()
    for i in range(n):            # twice the mass and inertia, the same centres of mass
        heavy[10 * i] *= 2
        heavy[10 * i + 4:10 * i + 10] *= 2
    q, qd, qdd = states(n, 1, 5)[0]
    np.testing.assert_allclose(m.inverse_dynamics(q, qd, qdd, heavy), 2 * m.inverse_dynamics(q, qd, qdd, p),
                               rtol=1e-12, atol=1e-9)
    no_gravity = p.copy()
    no_gravity[-3:] = 0
    assert np.abs(m.gravity_torque(q, no_gravity)).max() == 0
    assert np.abs(m.gravity_torque(q, p)).max() > 1


def test_a_negative_inertia_is_refused_with_its_key(tmp_path):
    text = (ROOT / "models/puma560.toml").read_text().replace("inertia = [[0.13, 0, 0]", "inertia = [[-0.13, 0, 0]")
    f = tmp_path / "bad_inertia.toml"
    f.write_text(text)
    with pytest.raises(ModelError, match=r"dynamics\.links\[1\]\.inertia.*positive semi-definite"):
        from derive.__main__ import derive_file
        derive_file(f)
    res = run_cli("fk", f, "--q", "0,0,0,0,0,0")
    assert res.returncode == 2 and "Traceback" not in res.stderr and "inertia" in res.stderr


# ---------------------------------------------------------------------------------------------------- log3
def _rotations(seed):
    rng = np.random.default_rng(seed)
    axes = rng.normal(size=(40, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    angles = np.r_[rng.uniform(0, np.pi, 30), 1e-9, 1e-5, 0.3, 2.4, 2.6, np.pi - 1e-4, np.pi - 1e-8,
                   np.pi - 1e-12, 3.0, 1.0]
    return axes * angles[:, None]


def test_log3_inverts_the_exponential_on_every_branch():
    m = runtime.load("toz2017_offset_wrist")
    f = m.casadi("rotation_log3")
    for w in _rotations(11):
        R = Rotation.from_rotvec(w).as_matrix()
        got = m.rotation_log3(R)
        np.testing.assert_allclose(got, w, rtol=0, atol=2e-9 if np.linalg.norm(w) > np.pi - 1e-6 else 1e-12)
        np.testing.assert_allclose(np.array(f(R)).ravel(), got, rtol=0, atol=1e-12)
    assert np.abs(m.rotation_log3(np.eye(3))).max() == 0
    half = m.rotation_log3(np.diag([1.0, -1.0, -1.0]))        # exactly pi about x: either sign
    np.testing.assert_allclose(np.abs(half), [np.pi, 0, 0], atol=1e-15)


def test_log3_derivatives_are_finite_on_every_branch():
    """CasADi's Jacobian, and the gradient and Hessian of |w|^2 (reverse mode, as IPOPT's), are finite at the
    identity and at pi exactly, where an unused branch's square root of 0 once made them NaN; and the Jacobian
    equals central differences of the C function away from the branch switches."""
    m = runtime.load("toz2017_offset_wrist")
    f = m.casadi("rotation_log3")
    R = ca.SX.sym("R", 3, 3)
    w = f(R)
    d = ca.Function("d", [R], [ca.jacobian(w, R), ca.gradient(ca.sumsqr(w), R), ca.hessian(ca.sumsqr(w), R)[0]])
    special = [np.eye(3), np.diag([1.0, -1.0, -1.0]), np.diag([-1.0, 1.0, -1.0]), np.diag([-1.0, -1.0, 1.0]),
               Rotation.from_rotvec(np.pi * np.array([1.0, 2.0, 2.0]) / 3).as_matrix()]
    for Rn in special + [Rotation.from_rotvec(v).as_matrix() for v in _rotations(5)]:
        for out in d(Rn):
            assert np.all(np.isfinite(np.array(out))), Rn
    h = 1e-6
    for v in ([0.3, -0.2, 0.5], [1e-5, 2e-5, -1e-5], [2.0, -1.5, 0.7], [0.0, 0.1, 3.1]):
        Rn = Rotation.from_rotvec(v).as_matrix()
        J = np.array(ca.Function("J", [R], [ca.jacobian(w, R)])(Rn))
        for k in range(9):               # CasADi's column-major entries of R
            E = np.zeros(9)
            E[k] = h
            dR = E.reshape(3, 3, order="F")
            fd = (m.rotation_log3(Rn + dR) - m.rotation_log3(Rn - dR)) / (2 * h)
            np.testing.assert_allclose(J[:, k], fd, rtol=0, atol=1e-6)


def test_a_pose_error_composed_from_log3_has_no_false_root():
    m = runtime.load("toz2017_offset_wrist")
    log3 = m.casadi("rotation_log3")
    R = ca.SX.sym("R", 3, 3)
    J = ca.Function("J", [R], [ca.jacobian(log3(R), R)])
    w = np.array([0.3, -0.2, 0.5])
    Rw = Rotation.from_rotvec(w).as_matrix()
    assert np.all(np.isfinite(np.array(J(Rw))))
    # pose error log3(G^T R(q)) composed in CasADi from the generated fk_pose and rotation_log3
    q_s, G_s = ca.SX.sym("q", 6), ca.SX.sym("G", 4, 4)
    T_s = m.casadi("fk_pose")(q_s)
    err = ca.Function("err", [q_s, G_s], [log3(G_s[:3, :3].T @ T_s[:3, :3])])
    q = np.array([0.2, -0.4, 0.7, 0.1, -1.2, 0.5])
    T = m.fk_pose(q)
    assert np.abs(np.array(err(q, T))).max() < 1e-12
    # a goal turned by pi about its z axis: the error is pi, where the vee form vee(G^T R) reads 0
    G = T.copy()
    G[:3, :3] = T[:3, :3] @ np.diag([-1.0, -1.0, 1.0])
    assert np.linalg.norm(np.array(err(q, G))) == pytest.approx(np.pi, abs=1e-12)
    S = G[:3, :3].T @ T[:3, :3]
    assert np.abs([S[2, 1] - S[1, 2], S[0, 2] - S[2, 0], S[1, 0] - S[0, 1]]).max() < 1e-12
