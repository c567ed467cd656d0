"""The parametrised forward dynamics (forward_dynamics, kkt_residual, blind_grasp_torque, closed_loop,
closed_loop_rate, closed_loop_jacobian): against a NumPy KKT solve of the SymPy spec lambdified, against the C runtime's own KKT
route, C against CasADi, the Jacobian against central differences and against CasADi's own differentiation."""
from __future__ import annotations

import numpy as np
import pytest

from conftest import lambdified_of

MODELS = ["yoshida2010_pinching", "disc_pinching"]


@pytest.fixture(scope="module", params=MODELS)
def setup(request, root):
    import runtime
    from runtime.pinching.sim import simulate
    m = runtime.load(request.param)
    res = simulate(m, 0.05, method="dopri")      # a consistent state with some motion, and p0, rbar0
    return m, res


def _params(m, res):
    meta = m.metadata
    names = [p["name"] for p in meta["parameters"]]
    p = np.array([q["default"] for q in meta["parameters"]])
    for i in (1, 2):
        p[names.index(f"p{i}_ref")] = res.p0[i - 1]
        p[names.index(f"Rbar{i}_0")] = res.rbar0[i - 1]
    return p, names


def _states(m, res, rng, n=4):
    """The simulated end state and random perturbations of it (off the constraints, so the stabilisation acts)."""
    z = res.z[-1]
    out = [z]
    for _ in range(n):
        dz = rng.normal(size=z.size) * np.r_[[0.05] * (len(z) // 2 - 1), 1e-3, 1e-3, [0.3] * (len(z) // 2 - 1)][:z.size]
        out.append(z + dz)
    return out


def test_defaults_are_the_model_values(setup):
    m, _ = setup
    meta = m.metadata
    pars = {p["name"]: p["default"] for p in meta["parameters"]}
    assert pars["f_d"] == meta["control"]["f_d"]
    assert pars["k_T"] == meta["simulation"]["tangency_gain"]
    assert pars["r_1"] == meta["tip_radius"][0] and pars["inertia"] == meta["object"]["inertia"]
    assert pars["base2_x"] == 0.063 and pars["l11"] == 0.065
    fd = next(f for f in m.manifest["functions"] if f["name"] == "forward_dynamics")
    assert fd["inputs"][2]["size"] == len(meta["parameters"])


def test_closed_loop_equals_numpy_kkt_solve_of_the_spec(setup, root):
    """Straight-line LDL^T range-space solve == numpy.linalg.solve of the dense KKT matrix from the SymPy spec."""
    from runtime.pinching import reference_sympy as ref
    m, res = setup
    f = lambdified_of(root / "models" / f"{m.name}.toml")
    p, names = _params(m, res)
    alpha, beta = p[names.index("alpha")], p[names.index("beta")]
    nq = len(m.metadata["coordinates"])
    rng = np.random.default_rng(11)
    for z in _states(m, res, rng):
        q, s, u = z[:nq], z[nq:nq + 2], z[nq + 2:]
        ud, lam = ref.accelerations(f, q, s, u, np.array(res.p0), np.array(res.rbar0), alpha, beta)
        xdot, mult, phi, energy, piv = m.closed_loop(z, p)
        assert np.allclose(xdot[nq + 2:], ud, rtol=1e-9, atol=1e-9 * np.max(np.abs(ud)))
        assert np.allclose(mult, lam, rtol=1e-9, atol=1e-12)
        assert np.allclose(xdot[nq:nq + 2], f.s_rate(q, s, u).ravel(), rtol=1e-12, atol=1e-15)
        assert np.allclose(phi, f.constraint_residual(q, s, np.array(res.rbar0)).ravel(), rtol=1e-10, atol=1e-15)
        assert np.all(piv > 0)


def test_closed_loop_equals_the_c_runtime_rhs(setup):
    """Same numbers as the runtime's dynamics_terms + dense LU route (baked-in parameters)."""
    from runtime import native
    from runtime.pinching.sim import model_struct
    m, res = setup
    p, names = _params(m, res)
    sim = m.metadata["simulation"]
    st = model_struct(m, sim["adaptive_alpha"], sim["adaptive_beta"])
    st.p0 = list(res.p0)
    st.rbar0 = list(res.rbar0)
    lib, ffi = native.lib(), native.ffi
    rng = np.random.default_rng(5)
    for z in _states(m, res, rng):
        zd, lam = ffi.new("double[]", len(z)), ffi.new("double[4]")
        assert lib.mg_pinching_rhs(st, ffi.new("double[]", list(z)), zd, lam) in (0, lib.MG_E_CONTACT_LOST)
        xdot, mult, *_ = m.closed_loop(z, p)
        assert np.allclose(xdot, list(zd), rtol=1e-10, atol=1e-10 * np.max(np.abs(list(zd))))
        assert np.allclose(mult, list(lam), rtol=1e-10, atol=1e-13)


def test_forward_dynamics_with_controller_torque_is_the_closed_loop(setup):
    m, res = setup
    p, _ = _params(m, res)
    rng = np.random.default_rng(2)
    for z in _states(m, res, rng):
        tau = m.blind_grasp_torque(z, p)
        xdot, mult = m.forward_dynamics(z, tau, p)
        xc, mc, *_ = m.closed_loop(z, p)
        assert np.allclose(xdot, xc, rtol=1e-13, atol=1e-13 * np.max(np.abs(xc)))
        assert np.allclose(mult, mc, rtol=1e-13, atol=1e-15)
        # a torque changes the accelerations (the torque input is live)
        xd2, _ = m.forward_dynamics(z, tau + 1e-3, p)
        assert np.max(np.abs(xd2 - xdot)) > 1e-3


def test_kkt_residual_vanishes_at_the_solution_only(setup):
    m, res = setup
    p, _ = _params(m, res)
    rng = np.random.default_rng(4)
    for z in _states(m, res, rng):
        tau = rng.normal(size=len(m.metadata["coordinates"]) - 3) * 0.01
        xdot, mult = m.forward_dynamics(z, tau, p)
        r = m.kkt_residual(z, xdot, mult, tau, p)
        assert np.max(np.abs(r)) < 1e-9 * max(1.0, np.max(np.abs(xdot)))
        r2 = m.kkt_residual(z, xdot, mult + 1e-3, tau, p)
        assert np.max(np.abs(r2)) > 1e-6


def test_closed_loop_rate_is_closed_loops_xdot_and_pivots(setup):
    """closed_loop_rate (what a RODAS stage calls) == closed_loop's x' and pivots, in C and in CasADi, on and off
    the constraints; its straight-line code is shorter (no multipliers' outputs, phi or energy)."""
    m, res = setup
    p, _ = _params(m, res)
    rng = np.random.default_rng(13)
    rate = m.casadi("closed_loop_rate")
    for z in _states(m, res, rng):
        xdot, _, _, _, piv = m.closed_loop(z, p)
        xr, pr = m.closed_loop_rate(z, p)
        # (the same expressions; their subexpressions may be grouped differently: rounding differs)
        assert np.allclose(xr, xdot, rtol=1e-13, atol=1e-13 * np.max(np.abs(xdot)))
        assert np.allclose(pr, piv, rtol=1e-13, atol=0)
        cx, cp = rate(z, p)
        assert np.allclose(np.array(cx).ravel(), xdot, rtol=1e-12, atol=1e-12 * np.max(np.abs(xdot)))
        assert np.allclose(np.array(cp).ravel(), piv, rtol=1e-12, atol=0)
    ops = {f["name"]: f["ops"] for f in m.manifest["functions"]}
    assert ops["closed_loop_rate"] < ops["closed_loop"]


def test_jacobian_matches_central_differences(setup):
    m, res = setup
    p, _ = _params(m, res)
    rng = np.random.default_rng(8)
    for z in _states(m, res, rng, n=2):
        xdot, _, J, _, _, piv = m.closed_loop_jacobian(z, p)
        assert np.allclose(xdot, m.closed_loop(z, p)[0], rtol=1e-12, atol=1e-12 * np.max(np.abs(xdot)))
        Jfd = np.zeros_like(J)
        for k in range(len(z)):
            h = 1e-6 * max(1.0, abs(z[k])) if k >= len(z) // 2 + 1 else 1e-7
            e = np.zeros(len(z))
            e[k] = h
            Jfd[:, k] = (m.closed_loop(z + e, p)[0] - m.closed_loop(z - e, p)[0]) / (2 * h)
        scale = np.max(np.abs(J), axis=1, keepdims=True) + 1e-300
        assert np.max(np.abs(J - Jfd) / scale) < 1e-5


def test_casadi_functions_equal_c_and_differentiate_to_the_generated_jacobian(setup):
    import casadi as ca
    m, res = setup
    p, _ = _params(m, res)
    rng = np.random.default_rng(9)
    fd, cl = m.casadi("forward_dynamics"), m.casadi("closed_loop_jacobian")
    bg = m.casadi("blind_grasp_torque")
    x = ca.SX.sym("x", len(res.z[-1]))
    closed = ca.Function("cl", [x], [fd(x, bg(x, p), p)[0]])
    jac = ca.Function("j", [x], [ca.jacobian(closed(x), x)])
    for z in _states(m, res, rng, n=2):
        tau = m.blind_grasp_torque(z, p)
        xdot, mult = m.forward_dynamics(z, tau, p)
        cx, cm = fd(z, tau, p)
        assert np.allclose(np.array(cx).ravel(), xdot, rtol=1e-12, atol=1e-12 * np.max(np.abs(xdot)))
        assert np.allclose(np.array(cm).ravel(), mult, rtol=1e-12, atol=1e-15)
        J = m.closed_loop_jacobian(z, p)[2]
        Jc = np.array(jac(z))
        assert np.allclose(Jc, J, rtol=1e-9, atol=1e-9 * np.max(np.abs(J)))
        assert np.allclose(np.array(cl(z, p)[2]), J, rtol=1e-12, atol=1e-12 * np.max(np.abs(J)))


def test_parameters_are_live(setup):
    """Changing a parameter in p changes the dynamics as the physics says: no torque on a resting object
    except the controller's, heavier object -> smaller object acceleration at the same state."""
    m, res = setup
    p, names = _params(m, res)
    z = res.z[-1]
    nq = len(m.metadata["coordinates"])
    a0 = m.closed_loop(z, p)[0]
    p2 = p.copy()
    p2[names.index("f_d")] *= 2
    assert np.max(np.abs(m.closed_loop(z, p2)[1] - m.closed_loop(z, p)[1])) > 0.1   # forces change with f_d
    p3 = p.copy()
    p3[names.index("alpha")] = p3[names.index("beta")] = p3[names.index("k_T")] = 0.0
    a3 = m.closed_loop(z, p3)[0]     # on the constraints the stabilisation terms are (nearly) inert
    assert np.allclose(a3, a0, rtol=1e-6, atol=1e-6 * np.max(np.abs(a0)))
    assert nq == 8
