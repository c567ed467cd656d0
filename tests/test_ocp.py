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
