"""RODAS4 with the generated exact Jacobian (mg_pinching_rodas): accuracy against a tight reference, constraint
violation, convergence with the tolerance, the same status reports as the explicit integrators; the initial
Newton with any adjust set."""
from __future__ import annotations

import numpy as np
import pytest

from runtime import load, native
from runtime.pinching.sim import PinchError, initial_state, simulate, model_struct, _initialise


@pytest.fixture(scope="module", params=["yoshida2010_pinching", "disc_pinching"])
def case(request):
    m = load(request.param)
    ref = simulate(m, 5.0, method="dopri", rtol=1e-12, atol=1e-14)
    return m, ref


@pytest.mark.parametrize("method", ["rodas", "rodas5"])
def test_rodas_meets_the_accuracy_and_constraint_goals(case, method):
    """5 s of blind grasping at the default tolerances: final state within 1e-8 of the reference, every accepted
    step on the constraints to 1e-9 m, energy never rises, far fewer steps than the explicit route."""
    m, ref = case
    r = simulate(m, 5.0, method=method)
    assert r.status == 0 and r.t[-1] == pytest.approx(5.0)
    assert np.max(np.abs(r.z[-1] - ref.z[-1])) < 1e-8
    assert r.max_violation <= 1e-9
    assert r.energy_monotone
    assert r.steps < ref.steps / 10
    assert np.allclose(r.multipliers[-1], ref.multipliers[-1], rtol=1e-7, atol=1e-9)


@pytest.mark.parametrize("method,loose,tight,gain,floor", [("rodas", 1e-4, 1e-7, 100, 2e-10),
                                                          ("rodas5", 3e-3, 3e-7, 10, 5e-11)])
def test_rodas_converges_with_the_tolerance(case, method, loose, tight, gain, floor):
    """The error falls with the tolerance (a wrong tableau entry would stall it at a low order).  The constraint
    tolerance is loose (1e-6 m), so that the state tolerance alone sets the steps: at ctol 1e-10 the constraint
    control bounds the loose run's steps too (its error 9e-11 on the disc, within 10x of the tight run's), and
    the test would no longer see the order."""
    m, ref = case
    errs = [np.max(np.abs(simulate(m, 5.0, method=method, rtol=tol, atol=tol * 1e-2, ctol=1e-6).z[-1] - ref.z[-1]))
            for tol in (loose, tight)]
    assert errs[1] < errs[0] / gain and errs[1] < floor, errs


def test_rodas_agrees_with_cvodes_at_other_gains(case):
    """Stabilisation gains are parameters: stronger ones give the same trajectory (they act only off the
    constraints)."""
    m, ref = case
    r = simulate(m, 5.0, method="rodas5", params=dict(alpha=50.0, beta=50.0, k_T=1000.0))
    assert np.max(np.abs(r.z[-1] - ref.z[-1])) < 1e-8 and r.max_violation <= 1e-9


def test_rodas_reports_contact_loss():
    """Pull the fingers apart (f_d < 0): the run stops with MG_E_CONTACT_LOST at a finite state."""
    r = simulate("yoshida2010_pinching", 1.0, method="rodas", params=dict(f_d=-1.0), raise_on_failure=False)
    lib = native.lib()
    assert r.status == lib.MG_E_CONTACT_LOST and r.t[-1] < 1.0
    assert np.all(np.isfinite(r.z)) and min(r.multipliers[-1][:2]) <= 0
    with pytest.raises(PinchError, match="contact lost"):
        simulate("yoshida2010_pinching", 1.0, method="rodas", params=dict(f_d=-1.0))


def test_rodas_reports_a_singular_kkt_matrix():
    """A massless object makes M singular: MG_E_SINGULAR from the pivots, no NaN in the state."""
    r = simulate("yoshida2010_pinching", 0.1, method="rodas", params=dict(mass=0.0), raise_on_failure=False)
    assert r.status == native.lib().MG_E_SINGULAR and r.steps == 0
    assert np.all(np.isfinite(r.z))


def test_rodas_refuses_bad_options_and_states():
    lib, ffi = native.lib(), native.ffi
    m = load("yoshida2010_pinching")
    x0, p = initial_state(m)
    pv = ffi.new("double[]", list(p))
    cm = ffi.new("mg_pinching_closed_model *")
    cm.nq = 8
    cm.closed_loop = ffi.cast("mg_pinching_closed_fn", m.fnptr("closed_loop"))
    cm.closed_loop_jacobian = ffi.cast("mg_pinching_closed_jac_fn", m.fnptr("closed_loop_jacobian"))
    cm.p = pv
    opt = ffi.new("mg_pinching_rodas_options *")
    opt.rtol, opt.atol, opt.ctol, opt.h0, opt.hmax, opt.sample_dt, opt.max_steps = 1e-5, 1e-7, 1e-9, 1e-4, 0.5, 0.1, 1000
    opt.method = 1
    z = ffi.new("double[]", list(x0))
    assert lib.mg_pinching_rodas(cm, z, 0.01, opt, ffi.NULL, 0, ffi.NULL) == lib.MG_OK
    for field, bad in [("rtol", 0.0), ("ctol", -1.0), ("h0", float("nan")), ("max_steps", 0), ("method", 2)]:
        old = getattr(opt, field)
        setattr(opt, field, bad)
        assert lib.mg_pinching_rodas(cm, z, 0.01, opt, ffi.NULL, 0, ffi.NULL) == lib.MG_E_ARGUMENT, field
        setattr(opt, field, old)
    assert lib.mg_pinching_rodas(cm, ffi.NULL, 0.01, opt, ffi.NULL, 0, ffi.NULL) == lib.MG_E_ARGUMENT
    cm.p = ffi.NULL
    assert lib.mg_pinching_rodas(cm, z, 0.01, opt, ffi.NULL, 0, ffi.NULL) == lib.MG_E_ARGUMENT
    cm.p = pv
    bad = ffi.new("double[]", list(x0[:10]) + [float("nan")] + [0.0] * 7)
    assert lib.mg_pinching_rodas(cm, bad, 0.01, opt, ffi.NULL, 0, ffi.NULL) == lib.MG_E_EVALUATION
    opt.max_steps = 3
    assert lib.mg_pinching_rodas(cm, z, 1.0, opt, ffi.NULL, 0, ffi.NULL) == lib.MG_E_NOT_CONVERGED


def test_any_solvable_adjust_set_is_accepted():
    """Only q21, q22 adjustable, from a state where finger 1's conditions hold: the minimum-norm Newton solves
    the two conditions those joints move and leaves the others (their rows are zero) alone."""
    m = load("yoshida2010_pinching")
    x0, _ = initial_state(m)
    q0 = x0[:8].copy()
    q0[3] += 1e-3
    q0[4] -= 2e-3
    saved = list(m.metadata["adjust"])
    try:
        m.metadata["adjust"] = [False] * 3 + [True, True] + [False] * 5
        st = model_struct(m, 20.0, 20.0)
        q, s, before, after = _initialise(m, st, q0, x0[8:10])
        assert max(map(abs, before)) > 1e-6 and max(map(abs, after)) < 1e-14
        assert np.allclose(list(q)[:3], q0[:3], rtol=0, atol=0) and np.allclose(list(q), x0[:8], atol=1e-12)
        # the independent routes' initialisers accept it too
        from runtime.pinching import cvodes
        qc, sc, _, _ = cvodes.initial_state(m, q0=q0, s0=x0[8:10])
        assert np.allclose(qc, x0[:8], atol=1e-12) and np.all(qc[:3] == q0[:3])
        # with no coordinate that moves a violated condition: a clear error naming it
        m.metadata["adjust"] = [False] * 10
        st = model_struct(m, 20.0, 20.0)
        with pytest.raises(PinchError, match="no coordinate flagged in `adjust` moves Q2, T2"):
            _initialise(m, st, q0, x0[8:10])
    finally:
        m.metadata["adjust"] = saved


@pytest.mark.slow
def test_rodas_on_an_unseen_contour(root):
    """A logarithmic-spiral side (tests/models/spiral_pinching.toml, derived on demand): same goals."""
    m = load(root / "tests" / "models" / "spiral_pinching.toml")
    ref = simulate(m, 5.0, method="dopri", rtol=1e-12, atol=1e-14)
    for method in ("rodas", "rodas5"):
        r = simulate(m, 5.0, method=method)
        assert r.status == 0 and np.max(np.abs(r.z[-1] - ref.z[-1])) < 1e-8 and r.max_violation <= 1e-9


def test_cli_method_rodas5(tmp_path):
    import json
    from conftest import run_cli
    res = run_cli("pinching", "yoshida2010_pinching", "--method", "rodas5", "--duration", "2", "--json",
                  "--no-plots", check=0)
    out = json.loads(res.stdout)
    assert out["method"] == "rodas5" and out["status"] == "ok" and out["max_constraint_violation"] <= 1e-9
    assert 0 < out["steps"] < 200


def test_rodas_projection_holds_the_constraints_to_rounding():
    r = simulate("yoshida2010_pinching", 2.0, method="rodas5", project=True)
    assert r.status == 0 and r.max_violation < 1e-13
    assert simulate("yoshida2010_pinching", 2.0, method="rodas5").max_violation > 1e-12   # without: ctol-bound


def test_rodas_a_violation_no_step_cures_is_projected_away(case):
    """A tight constraint tolerance with weak stabilisation (the model's adaptive gains) and a loose state
    tolerance: after the first steps the violation keeps growing past ctol however short the step (it is the
    rate phi' the stabilisation has yet to pull back).  The run projects the step's start onto the constraints
    and goes on (it used to end with 'step size too small'): every accepted step within ctol, the final state
    still within 1e-8 of the reference."""
    m, ref = case
    r = simulate(m, 5.0, method="rodas5", rtol=3e-3, atol=3e-5, ctol=1e-10)
    assert r.status == 0 and r.t[-1] == pytest.approx(5.0)
    assert r.max_violation <= 1e-10
    assert np.max(np.abs(r.z[-1] - ref.z[-1])) < 1e-8


def test_rodas_a_violation_that_grows_however_short_the_steps_does_not_stall_the_run():
    """Twice the grip force, half the damping, the model's weak (adaptive) gains: accepted steps whose violation
    grows towards ctol although each is shorter than the last (it used to go on shrinking until 'step size too
    small' at 0.043 s).  The run projects onto the constraints and goes on: to 5 s, within ctol everywhere, and
    at 5 s within 5e-8 of a tight run with the strong gains (the same trajectory on the constraints)."""
    p = {"f_d": 2.0, "c_1": 0.003, "c_2": 0.003, "gamma_1": 0.001, "gamma_2": 0.001}
    r = simulate("yoshida2010_pinching", 5.0, method="rodas5", params=p)
    ref = simulate("yoshida2010_pinching", 5.0, method="rodas5", rtol=1e-8, atol=1e-10, ctol=1e-12,
                   params={**p, "alpha": 200.0, "beta": 200.0})
    assert r.status == 0 and r.t[-1] == pytest.approx(5.0) and r.max_violation <= 8e-10
    assert np.max(np.abs(r.z[-1] - ref.z[-1])) < 5e-8
