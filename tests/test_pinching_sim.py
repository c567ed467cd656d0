"""Closed-loop pinching simulations: the paper's claims, the C runtime against the CasADi/CVODES route,
equilibrium identities, failure reports."""
from __future__ import annotations

import numpy as np
import pytest

from runtime import load, native
from runtime.pinching.sim import equilibrium_identities, model_struct, simulate

MODEL = "yoshida2010_pinching"


@pytest.fixture(scope="module")
def runs():
    return {meth: simulate(MODEL, 5.0, method=meth) for meth in ("rk4", "dopri")}


def test_initialisation_from_table_iii(runs):
    """Table III misses the contact/tangency conditions by its printed digits only; Newton fixes that."""
    r = runs["rk4"]
    assert 1e-7 < max(map(abs, r.init_residual_before)) < 1e-4
    assert max(map(abs, r.init_residual_after)) < 1e-14
    m = load(MODEL)
    moved = r.initial_q - np.array(m.metadata["q0"])
    assert np.max(np.abs(moved)) < 5e-4          # at most 0.03 deg: the printed precision of Table III
    assert np.all(moved[~np.array(m.metadata["adjust"][:8])] == 0)


@pytest.mark.parametrize("method", ["rk4", "dopri"])
def test_paper_claims_within_5_s(runs, method):
    """Velocities -> 0 and multipliers -> constants within 5 s (Figs. 8-20 of the paper).

    Thresholds: the peak joint speed is ~0.4 rad/s at t ~ 0.1 s and the slowest closed-loop mode decays like
    exp(-1.9 t), so |u| < 1e-3 at 5 s asks for a 400-fold decay (measured: 7e-5); the multipliers must move by
    less than 1e-3 N (0.04 % of f_i ~ 2.4 N) over the last second.
    """
    r = runs[method]
    assert r.status == 0 and r.t[-1] == pytest.approx(5.0)
    peak = np.max(np.abs(r.u()))
    assert peak > 0.1
    assert np.max(np.abs(r.u()[-1])) < 1e-3
    last = r.t >= 4.0 - 1e-9
    assert np.max(np.ptp(r.multipliers[last], axis=0)) < 1e-3
    assert np.all(r.multipliers[:, :2] > 0.5)      # both fingers keep pressing
    assert r.max_violation < 1e-9
    assert r.energy_monotone
    e = r.kinetic + r.potential
    assert np.all(np.diff(e) <= 1e-12 * e[0])


def test_rk4_and_adaptive_agree(runs):
    a, b = runs["rk4"], runs["dopri"]
    assert np.max(np.abs(a.z[-1] - b.z[-1])) < 1e-8
    assert np.max(np.abs(a.multipliers[-1] - b.multipliers[-1])) < 1e-8


def test_c_runtime_agrees_with_casadi_cvodes(runs):
    from runtime.pinching.cvodes import simulate as simulate_casadi
    c = simulate_casadi(MODEL, 5.0)
    r = runs["dopri"]
    assert np.allclose(c.initial_q, r.initial_q, atol=1e-14)
    assert np.max(np.abs(c.z[-1] - r.z[-1])) < 1e-8
    assert np.max(np.abs(c.multipliers[-1] - r.multipliers[-1])) < 1e-8
    assert c.violation.max() < 1e-9


@pytest.mark.parametrize("model", [MODEL, "disc_pinching"])
def test_equilibrium_identities_after_long_run(model):
    """At rest: zero net force and moment on the object; each contact force balances the controller's
    opposing force f_d (O01 - O02)/(r1 + r2); lambda_i = iota_i r_i (p_i - p_i(0))/gamma_i."""
    r = simulate(model, 30.0, method="dopri")
    m = load(model)
    nq = r.nq
    z, lam = r.z[-1], r.multipliers[-1]
    assert np.max(np.abs(z[nq + 2:])) < 1e-9
    p0 = [r.initial_q[:3].sum(), r.initial_q[3:5].sum()]
    ids = equilibrium_identities(m, z[:nq], z[nq:nq + 2], lam, p0)
    assert ids["net_force"] < 1e-6 and ids["net_moment"] < 1e-6
    assert max(map(abs, ids["lambda_minus_N"])) < 1e-6
    assert max(ids["contact_force_minus_opposing"]) < 1e-6
    # two equal and opposite forces along O01 - O02 with zero moment: the line through the contact points
    # is parallel to the line through the tip centres
    joints, contacts, _, _ = m.geometry(z[:nq], z[nq:nq + 2])
    d, w = joints[-1] - joints[3], contacts[1] - contacts[0]
    assert abs(d[0] * w[1] - d[1] * w[0]) / (np.linalg.norm(d) * np.linalg.norm(w)) < 1e-6


def test_second_object_settles():
    r = simulate("disc_pinching", 5.0, method="rk4")
    assert r.status == 0
    assert np.max(np.abs(r.u()[-1])) < 1e-3
    assert r.max_violation < 1e-9 and r.energy_monotone
    assert np.max(np.ptp(r.multipliers[r.t >= 4.0 - 1e-9], axis=0)) < 1e-3


def _struct_and_state():
    m = load(MODEL)
    lib, ffi = native.lib(), native.ffi
    st = model_struct(m, 200.0, 200.0)
    q = ffi.new("double[]", m.metadata["q0"])
    s = ffi.new("double[]", m.metadata["s0"])
    free = ffi.new("int[]", [int(a) for a in m.metadata["adjust"]])
    assert lib.mg_pinching_init(st, q, s, free, 1e-14, 50, ffi.NULL) == 0
    return m, lib, ffi, st, np.array(list(q) + list(s))


def test_loss_of_contact_stops_with_a_report():
    """Throw the object sideways fast (a velocity consistent with the constraints): a normal force goes
    negative, the run stops with MG_E_CONTACT_LOST at a finite state, no NaN."""
    m, lib, ffi, st, qs = _struct_and_state()
    A = m.constraint_jacobian(qs[:8], qs[8:])
    null = np.linalg.svd(A)[2][4:].T
    rng = np.random.default_rng(0)
    for _ in range(50):
        u = null @ rng.normal(size=4) * 20
        z = ffi.new("double[]", list(qs) + list(u))
        zd, lam = ffi.new("double[18]"), ffi.new("double[4]")
        if lib.mg_pinching_rhs(st, z, zd, lam) == lib.MG_E_CONTACT_LOST:
            break
    else:
        pytest.fail("no contact-losing velocity found")
    rep = ffi.new("mg_pinching_report *")
    code = lib.mg_pinching_rk4(st, z, 1.0, 1e-3, 1, ffi.NULL, 0, rep)
    assert code == lib.MG_E_CONTACT_LOST == rep.status
    assert np.all(np.isfinite(list(z))) and np.isfinite(rep.t)
    assert min(rep.lam[0], rep.lam[1]) <= 0
    assert "contact lost" in ffi.string(lib.mg_status_text(code)).decode()


def test_non_finite_state_is_refused():
    m, lib, ffi, st, qs = _struct_and_state()
    z = ffi.new("double[]", list(qs) + [float("nan")] + [0.0] * 7)
    zd = ffi.new("double[18]")
    assert lib.mg_pinching_rhs(st, z, zd, ffi.NULL) == lib.MG_E_EVALUATION
    rep = ffi.new("mg_pinching_report *")
    assert lib.mg_pinching_dopri(st, z, 1.0, 1e-8, 1e-11, 1e-4, 0.1, ffi.NULL, 0, rep) == lib.MG_E_EVALUATION


def test_singular_kkt_stops_with_a_report():
    """A constraint matrix with two equal rows makes the KKT matrix singular: MG_E_SINGULAR, no NaN."""
    m, lib, ffi, st, qs = _struct_and_state()
    real = st.dynamics_terms

    def broken(q, arc, u, p0, rbar0, M, rhs, A, bias, phi, sdot, pot):
        status = real(q, arc, u, p0, rbar0, M, rhs, A, bias, phi, sdot, pot)
        for j in range(8):
            A[3 * 8 + j] = A[2 * 8 + j]
        return status

    cb = ffi.callback("mg_pinching_fn5_7", broken)
    st.dynamics_terms = cb
    z = ffi.new("double[]", list(qs) + [0.0] * 8)
    rep = ffi.new("mg_pinching_report *")
    code = lib.mg_pinching_rk4(st, z, 0.1, 1e-3, 1, ffi.NULL, 0, rep)
    assert code == lib.MG_E_SINGULAR and rep.steps == 0
    assert np.all(np.isfinite(list(z)))
    assert "singular" in ffi.string(lib.mg_status_text(code)).decode()


def test_casadi_fixed_step_rk4_reproduces_c_rk4(runs):
    """The same scheme (RK4, 1 kHz, same Baumgarte gains) through CasADi's rk integrator: same trajectory."""
    from runtime.pinching.cvodes import simulate as simulate_casadi
    c = simulate_casadi(MODEL, 5.0, method="rk4")
    assert np.max(np.abs(c.z[-1] - runs["rk4"].z[-1])) < 1e-10


def test_rest_state_minimises_the_controller_potential():
    """An oracle without dynamics: the rest state minimises V on the constraint manifold (Q = 0, T = 0, rolling
    integrated, Rbar = Rbar(0)).  SLSQP from the initial state finds the same minimum value, object angle and
    contact points; the minimisers form a curve (translating the object while both fingers keep p_i and
    |O01 - O02|), so joint angles and x, y are not compared."""
    from scipy.optimize import minimize
    m = load(MODEL)
    r = simulate(m, 30.0, method="dopri")
    p0, rb = np.array(r.p0), np.array(r.rbar0)
    nq = r.nq
    res = minimize(lambda w: 1e3 * m.energy(w[:nq], np.zeros(nq), p0)[1].item(),
                   np.concatenate([r.initial_q, r.initial_s]), method="SLSQP",
                   constraints=[{"type": "eq", "fun": lambda w: 1e3 * m.constraint_residual(w[:nq], w[nq:], rb)}],
                   options={"ftol": 1e-14, "maxiter": 1000})
    assert res.success
    v_end = r.potential[-1]
    assert abs(res.fun / 1e3 - v_end) < 1e-9 * v_end
    assert abs(res.x[nq - 1] - r.z[-1][nq - 1]) < 1e-5          # theta
    assert np.max(np.abs(res.x[nq:] - r.z[-1][nq:nq + 2])) < 1e-6   # s1, s2


def test_energy_balance_damping_only():
    """E(0) - E(t) equals the damping's dissipation  int sum_i c_i |q_i'|^2 dt  (the constraint forces do no
    work and nothing else injects or removes energy): checks M, F, bias and the control together.
    RK4 at 10 kHz sampled every step, Simpson's rule; agreement 1e-6 of the dissipated energy (measured 6e-8)."""
    from scipy.integrate import cumulative_simpson
    m = load(MODEL)
    r = simulate(m, 1.0, method="rk4", step=1e-4, sample_dt=1e-4)
    c = m.metadata["control"]["damping"]
    n1, nq = m.metadata["finger_dofs"][0], r.nq
    u = r.u()
    diss = c[0] * (u[:, :n1] ** 2).sum(axis=1) + c[1] * (u[:, n1:nq - 3] ** 2).sum(axis=1)
    dissipated = cumulative_simpson(diss, x=r.t, initial=0)
    e = r.kinetic + r.potential
    assert dissipated[-1] > 1e-3
    assert np.max(np.abs(e[0] - e - dissipated)) < 1e-6 * dissipated[-1]
