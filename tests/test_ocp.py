"""OCP studies (runtime/ocp): first-order optimality at IPOPT's answer recomputed from the NLP, the re-simulation
of the optimal controls against the OCP's own states, the JSON contract and the exit codes of `mechgen ocp`."""
from __future__ import annotations

import numpy as np
import pytest

import runtime
from runtime import ocp
from runtime.ocp import serial, studies
from conftest import ROOT, run_cli

ARM = "toz2017_offset_wrist"


@pytest.fixture(scope="module")
def arm_result():
    result, m, study = ocp.run(ARM)
    return result, m, study


@pytest.mark.slow
def test_arm_study_converges_and_satisfies_the_kkt_conditions(arm_result):
    r, m, study = arm_result
    assert r["status"] == "Solve_Succeeded" and r["ipopt_success"]
    k = r["kkt"]
    assert k["stationarity"] < 1e-6 and k["complementarity"] < 1e-6 and k["primal"] < 1e-7
    tr = r["trajectory"]
    q, tau = np.array(tr["q"]), np.array(tr["tau"])
    n = m.metadata["n_joints"]
    assert q.shape == (len(tr["t"]), n) and tau.shape == q.shape
    # the limits hold at the knots, the tool is on every target at the segment boundaries
    lim = np.array(m.metadata["limits"])
    assert np.all(q >= lim[:, 0] - 1e-8) and np.all(q <= lim[:, 1] + 1e-8)
    assert np.all(np.abs(tau) <= np.array(study["torque_limit"]) * (1 + 1e-7))
    assert np.all(np.abs(np.array(tr["qd"])) <= np.array(study["velocity_limit"]) * (1 + 1e-7))
    N = study["knots"]
    tool = m.fk_position(q[::N])
    assert np.abs(tool - np.array(study["targets_xyz"])).max() < 1e-6
    # torques are the generated inverse dynamics of the collocated motion (C, not CasADi)
    p = np.array(m.metadata["dynamics"]["p_default"])
    np.testing.assert_allclose(tau, m.inverse_dynamics(q, np.array(tr["qd"]), np.array(tr["qdd"]),
                                                       np.tile(p, (len(q), 1))), rtol=1e-12, atol=1e-9)


@pytest.mark.slow
def test_arm_resimulation_passes_the_targets_with_small_feedback(arm_result):
    r, m, study = arm_result
    rs = r["resimulation"]
    assert rs["status"] == "ok"
    assert max(rs["target_errors"]) <= study["tolerance"]
    assert rs["feedback"]["max_share"] < 0.25       # feedforward carries the motion; the verdict wants <= 5 %
    # the verdict is the conjunction of the checks it reports (the final speed is one of them)
    assert rs["success"] == (max(rs["target_errors"]) <= study["tolerance"]
                             and rs["final_speed"] <= study["rest_tolerance"]
                             and rs["feedback"]["max_share"] <= study["feedback_share"]
                             and rs["max_velocity_excess"] <= 0.01)
    assert r["success"] == (r["ipopt_success"] and rs["success"])


@pytest.mark.slow
def test_arm_study_succeeds_and_its_torques_reproduce_the_motion(arm_result):
    """The goal of the study: IPOPT converges and the re-simulated arm (RK4 of M(q) q'' = tau - h, computed-torque
    feedback) passes the targets, ends at rest and needs little feedback."""
    r, m, study = arm_result
    assert r["success"] and r["ipopt_success"] and r["resimulation"]["success"]
    rs = r["resimulation"]
    assert rs["final_speed"] <= study["rest_tolerance"]
    assert rs["feedback"]["max_share"] <= study["feedback_share"]
    assert rs["max_velocity_excess"] <= 0.01 and max(rs["target_errors"]) <= study["tolerance"]
    # the re-simulation's final state is the OCP's (at rest on the last target) within its tolerance
    final_q = np.array(rs["final_state"]["q"])
    np.testing.assert_allclose(m.fk_position(final_q), study["targets_xyz"][-1], atol=study["tolerance"])
    assert np.abs(final_q - np.array(r["trajectory"]["q"][-1])).max() < 0.01
    # the regularisation is a small part of the objective, the motion's time the rest
    assert 0 < r["acceleration_term"] < 0.25 * r["objective"]
    assert r["total_time"] == pytest.approx(sum(r["durations"]), rel=1e-12) and r["total_time"] > 0.5


def _captured_nlp(monkeypatch, run):
    """The SparseNLP a study builds, captured instead of solved."""
    from runtime.ocp import sparse_nlp

    class Captured(Exception):
        pass

    box = {}

    def capture(self, ipopt, plugin_options=None):
        box["nlp"] = self
        raise Captured

    monkeypatch.setattr(sparse_nlp.SparseNLP, "solve", capture)
    with pytest.raises(Captured):
        run()
    return box["nlp"]


@pytest.mark.parametrize("model", [ARM, "yoshida2010_pinching"])
def test_assembled_derivatives_equal_casadis_global_ad(monkeypatch, model):
    """The per-kind Jacobian and Hessian scattered into the NLP (runtime/ocp/sparse_nlp.py) against CasADi's AD
    of the whole NLP expanded into one SX graph, at a random point with random multipliers."""
    m = runtime.load(model)
    declared = studies.declared(ROOT / "models" / f"{model}.toml", m.metadata)
    study = {**declared[0], "settle": 0.0} if model != ARM else declared[0]
    if model == ARM:
        nlp = _captured_nlp(monkeypatch, lambda: serial.solve(m, study, knots=2))
    else:
        from runtime.ocp import pinching
        nlp = _captured_nlp(monkeypatch, lambda: pinching.solve(m, study, knots=3))
    rng = np.random.default_rng(3)
    x = np.concatenate(nlp._x0) * (1 + 1e-2 * rng.standard_normal(nlp.nx))
    d = nlp.reference_derivatives(x, 0.7, rng.standard_normal(nlp.ng))
    for name, (assembled, reference) in d.items():
        assert np.abs(reference).max() > 0
        np.testing.assert_allclose(assembled, reference, rtol=0, atol=1e-9 * np.abs(reference).max(), err_msg=name)


@pytest.mark.slow
def test_resimulation_refutes_controls_that_do_not_reproduce_the_answer(arm_result):
    """The same check on deliberately wrong torques (10 % low) must fail: the verdict can say no."""
    r, m, study = arm_result
    tr = r["trajectory"]
    t, q, qd = np.array(tr["t"]), np.array(tr["q"]).T, np.array(tr["qd"]).T
    p = np.array(m.metadata["dynamics"]["p_default"])
    bad = serial.resimulate(m, {**study, "knots_used": study["knots"]}, t, q, qd, 0.9 * np.array(tr["tau"]),
                            0.9 * np.array(tr["tau_mid"]), p)
    assert not bad["success"]
    assert bad["feedback"]["max_share"] > study["feedback_share"]


@pytest.mark.slow
def test_cli_json_keys_and_exit_codes(tmp_path):
    res = run_cli("ocp", ARM, "--study", "min_torque_targets", "--out", tmp_path, "--json")
    import json
    out = json.loads(res.stdout)
    assert res.returncode == (0 if out["success"] else 1)
    for key in ("study", "status", "success", "seconds", "iterations", "trajectory", "resimulation", "objective",
                "max_constraint_violation"):
        assert key in out
    assert out["study"] == "min_torque_targets" and isinstance(out["success"], bool)
    # the minimum-torque study converges and its torques reproduce the motion (exit 0)
    assert out["success"] and res.returncode == 0 and out["status"] == "Solve_Succeeded"
    assert out["resimulation"]["final_speed"] <= 0.05 and max(out["resimulation"]["target_errors"]) <= 0.5
    assert {"t", "q", "tau"} <= set(out["trajectory"])
    assert {"final_state", "max_constraint_violation", "max_state_deviation"} <= set(out["resimulation"])
    assert all((tmp_path / p.split("/")[-1]).exists() for p in out["plots"])
    res = run_cli("ocp", ARM, "--study", "nope", "--no-plots")
    assert res.returncode == 2 and "min_time_targets" in res.stderr and "Traceback" not in res.stderr
    res = run_cli("ocp", "puma560", "--no-plots")
    assert res.returncode == 2 and "[[ocp]]" in res.stderr


def test_a_study_with_an_unknown_target_is_refused_with_its_key(tmp_path):
    text = (ROOT / "models" / f"{ARM}.toml").read_text().replace('targets = ["P1", "P2", "P3", "P4", "P5"]',
                                                                  'targets = ["P1", "P9"]', 1)
    f = tmp_path / "bad_study.toml"
    f.write_text(text)
    m = runtime.load(ARM)
    from derive.model import ModelError
    with pytest.raises(ModelError, match=r"ocp\[0\]\.targets.*P9"):
        studies.declared(f, m.metadata)


@pytest.mark.slow
def test_pinching_study_turns_the_object_inside_the_cone():
    """rotate_object (models/yoshida2010_pinching.toml): IPOPT converges, the re-simulated policy (blind-grasping
    feedback + the OCP's feedforward, RK4 at 1 ms on forward_dynamics) ends within 1e-3 rad of the target with the
    forces inside f >= f_min, |lambda| <= mu f at every step; the same torques open loop do not hold."""
    from runtime.ocp import pinching
    from runtime.pinching.sim import initial_state
    r, m, study = ocp.run("yoshida2010_pinching")
    assert r["study"] == "rotate_object" and r["status"] == "Solve_Succeeded" and r["success"]
    k = r["kkt"]
    assert k["stationarity"] < 1e-6 and k["complementarity"] < 1e-6 and k["primal"] < 1e-8
    tr, rs = r["trajectory"], r["resimulation"]
    assert r["target"] == pytest.approx(r["theta0"] + study["rotation"], abs=1e-15)
    assert tr["theta"][-1] == pytest.approx(r["target"], abs=1e-9)
    assert abs(rs["final_theta"] - r["target"]) <= 1e-3 and rs["final_theta_error"] <= 1e-3
    assert rs["min_force_margin"] >= 0 and rs["min_cone_margin"] >= 0
    # the margins recomputed from the reported (strided) re-simulated forces
    f = np.array(rs["forces"])
    assert f[:, :2].min() >= study["f_min"] and np.all(np.abs(f[:, 2:]) <= study["friction"] * f[:, :2])
    # the plan's forces at the knots inside the OCP's own (backed-off) bounds; the plan ends at rest
    fk = np.array(tr["forces"])
    assert fk[:, :2].min() >= study["f_min"] + study["force_backoff"] - 1e-8
    assert np.abs(np.array(tr["u"][-1])).max() < 1e-8
    assert rs["max_constraint_violation"] < 1e-6
    # open loop (no blind-grasping feedback) the same torques do not reproduce the answer: the verdict can say no
    t, X, Xm = np.array(tr["t"]), np.array(tr["x"]).T, np.array(tr["x_mid"]).T
    p = initial_state(m)[1]
    ith = m.metadata["coordinates"].index("theta")
    bad = pinching.resimulate(m, {**study, "policy": "open_loop"}, t, X, np.array(tr["tau"]).T,
                              np.array(tr["tau_mid"]).T, p, r["target"], ith, Xm)
    assert not bad["success"]


def test_an_unconverged_solve_is_reported_not_raised():
    """IPOPT stopped early: the study returns its status (run() then says success false, the CLI exits 1)."""
    m = runtime.load(ARM)
    study = studies.declared(ROOT / "models" / f"{ARM}.toml", m.metadata)[0]
    r = serial.solve(m, study, ipopt={"max_iter": 3})
    assert r["status"] == "Maximum_Iterations_Exceeded" and not r["ipopt_success"] and r["iterations"] == 3
    assert r["kkt"]["primal"] > 1e-3                      # far from feasible after 3 iterations
