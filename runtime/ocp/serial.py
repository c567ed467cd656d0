"""Serial arms: a motion through via-points (study type ``via_points``) as a direct-collocation OCP.

Transcription (Hermite–Simpson, separated form, implicit dynamics).  The horizon is cut into one segment per
pair of consecutive targets, each of ``knots`` intervals of equal length h_s = T_s / knots.  Decision variables
at every knot: q, qd, qdd; at every interval midpoint: qdd_m; per segment its duration T_s (objective
``time``) or nothing (objective ``torque``, T_s fixed).  Midpoint states are the Hermite interpolants

    q_m  = (q_k + q_k+1)/2 + h (qd_k - qd_k+1)/8,     qd_m = (qd_k + qd_k+1)/2 + h (qdd_k - qdd_k+1)/8,

the defects are Simpson's rule, q_k+1 - q_k = h (qd_k + 4 qd_m + qd_k+1)/6 (and the same for qd), and the torques
are the generated inverse dynamics tau = ID(q, qd, qdd, p) at knots and midpoints (no mass-matrix solve in the
NLP: the implicit form keeps every constraint a cheap SX function with exact first and second derivatives).
Bounds: |q| within the joint limits, |qd| <= velocity_limit and |tau| <= torque_limit at knots and midpoints; the
arm is at rest (qd = 0) at the first and the last target and its tool origin is on every target at the segment
boundaries (generated fk_position).  Objective: sum T_s + w ∫ |tau / tau_max|² dt (time) or ∫ |tau/tau_max|² dt
(torque), both by Simpson's rule.

The torques (quadratic in time on each interval, through tau_k, tau_m, tau_k+1) are then re-simulated by the C
runtime (runtime/c/serial_dynamics_sim.c: RK4 on M(q) q'' = tau - h, ``substeps`` steps per interval) from the
OCP's initial state, open loop; the result is trusted only if the re-simulated arm passes every target within
``tolerance`` and keeps its limits.
"""
from __future__ import annotations

import time

import casadi as ca
import numpy as np

from .. import native
from . import common


def _guess(m, study, ik):
    """IK of every target (chained seeds), cosine-profile joint motion between them, durations from v limits."""
    meta = m.metadata
    n = meta["n_joints"]
    targets = study["targets_xyz"]
    seed = np.asarray(meta.get("home", [0.0] * n), float)
    qs = []
    for name, xyz in zip(study["targets"], targets):
        r = ik.solve(position=xyz, seed_q=seed)
        if not r.success:
            raise common.StudyFailed(f"no IK solution for target {name} to start from")
        qs.append(r.q)
        seed = r.q
    vmax = np.asarray(study["velocity_limit"])
    durations = []
    for a, b in zip(qs[:-1], qs[1:]):
        # a cosine profile peaks at pi/2 * |dq| / T: keep it at 60 % of the velocity limit
        durations.append(max(0.3, float(np.max(np.pi / 2 * np.abs(b - a) / (0.6 * vmax)))))
    if study["objective"] == "torque":
        total = sum(durations)
        durations = [d * study["duration"] / total for d in durations]
    return np.array(qs), np.array(durations)


def solve(m, study: dict, knots: int | None = None, functions=None, ipopt=None) -> dict:
    """Transcribe, solve and re-simulate.  ``functions`` = (inverse_dynamics, fk_position) casadi.Functions
    replace the generated ones and ``ipopt`` adds IPOPT options (bench/bench_ocp.py uses both)."""
    from ..serial.ik import Solver

    meta = m.metadata
    n = meta["n_joints"]
    dyn = meta["dynamics"]
    p = np.array(dyn["p_default"])
    N = int(knots or study["knots"])
    study = {**study, "knots_used": N}
    S = len(study["targets"]) - 1
    K = S * N                                   # intervals
    lim = np.asarray(meta["limits"], float)
    vmax = np.asarray(study["velocity_limit"], float)
    tmax = np.asarray(study["torque_limit"], float)
    q_guess_targets, T_guess = _guess(m, study, Solver(m))

    ID, FK = functions or (m.casadi("inverse_dynamics"), m.casadi("fk_position"))
    if functions is None:
        # the parameters are numbers in this study: fold them into the SX graph (zeros and ones vanish)
        qs, vs, as_ = (ca.SX.sym(x, n) for x in "qva")
        ID = ca.Function("inverse_dynamics_p", [qs, vs, as_, ca.SX.sym("p", len(p))], [ID(qs, vs, as_, ca.DM(p))])
    ID_knots, ID_mid = ID.map(K + 1), ID.map(K)

    opti = ca.Opti()
    Q, V, A = opti.variable(n, K + 1), opti.variable(n, K + 1), opti.variable(n, K + 1)
    Am = opti.variable(n, K)
    if study["objective"] == "time":
        T = opti.variable(S)
        opti.subject_to(opti.bounded(0.05, T, 60.0))
    else:
        T = ca.DM(T_guess)
    h = ca.repmat(ca.reshape(ca.repmat((T / N).T, N, 1), 1, K), n, 1)      # n x K interval lengths
    Q0, Q1, V0, V1, A0, A1 = Q[:, :-1], Q[:, 1:], V[:, :-1], V[:, 1:], A[:, :-1], A[:, 1:]
    Qm = (Q0 + Q1) / 2 + h * (V0 - V1) / 8
    Vm = (V0 + V1) / 2 + h * (A0 - A1) / 8
    opti.subject_to(ca.vec(Q1 - Q0 - h * (V0 + 4 * Vm + V1) / 6) == 0)
    opti.subject_to(ca.vec(V1 - V0 - h * (A0 + 4 * Am + A1) / 6) == 0)
    P = ca.DM(p)
    tau_k = ID_knots(Q, V, A, ca.repmat(P, 1, K + 1))
    tau_m = ID_mid(Qm, Vm, Am, ca.repmat(P, 1, K))
    scale = ca.DM(1 / tmax)
    tk_s, tm_s = tau_k * ca.repmat(scale, 1, K + 1), tau_m * ca.repmat(scale, 1, K)
    opti.subject_to(ca.vec(tk_s) <= 1)
    opti.subject_to(ca.vec(tk_s) >= -1)
    opti.subject_to(ca.vec(tm_s) <= 1)
    opti.subject_to(ca.vec(tm_s) >= -1)
    lo, hi = ca.repmat(ca.DM(lim[:, 0]), 1, K + 1), ca.repmat(ca.DM(lim[:, 1]), 1, K + 1)
    opti.subject_to(opti.bounded(lo, Q, hi))
    vm = ca.repmat(ca.DM(vmax), 1, K + 1)
    opti.subject_to(opti.bounded(-vm, V, vm))
    opti.subject_to(opti.bounded(-vm[:, :-1], Vm, vm[:, :-1]))
    opti.subject_to(V[:, 0] == 0)
    opti.subject_to(V[:, -1] == 0)
    for j, xyz in enumerate(study["targets_xyz"]):
        opti.subject_to(FK(Q[:, j * N]) == ca.DM(xyz))
    # Simpson's rule of |tau/tau_max|^2 per interval
    effort = ca.sum1(ca.sum2((ca.sum1(tk_s[:, :-1] ** 2) + 4 * ca.sum1(tm_s ** 2) + ca.sum1(tk_s[:, 1:] ** 2))
                             * h[0, :] / 6))
    if study["objective"] == "time":
        opti.minimize(ca.sum1(T) + study["torque_weight"] * effort)
    else:
        opti.minimize(effort)

    # initial guess: the cosine profile through the IK configurations
    t_guess = np.concatenate([[0.0], np.cumsum(T_guess)])
    qg, vg, ag, amg = (np.zeros((n, K + 1)), np.zeros((n, K + 1)), np.zeros((n, K + 1)), np.zeros((n, K)))
    for s in range(S):
        a, b, Ts = q_guess_targets[s], q_guess_targets[s + 1], T_guess[s]
        for i in range(N + 1):
            u = i / N
            k = s * N + i
            qg[:, k] = a + (b - a) * (1 - np.cos(np.pi * u)) / 2
            vg[:, k] = (b - a) * np.pi / (2 * Ts) * np.sin(np.pi * u)
            ag[:, k] = (b - a) * np.pi ** 2 / (2 * Ts ** 2) * np.cos(np.pi * u)
            if i < N:
                um = (i + 0.5) / N
                amg[:, s * N + i] = (b - a) * np.pi ** 2 / (2 * Ts ** 2) * np.cos(np.pi * um)
    opti.set_initial(Q, qg)
    opti.set_initial(V, vg)
    opti.set_initial(A, ag)
    opti.set_initial(Am, amg)
    if study["objective"] == "time":
        opti.set_initial(T, T_guess)
    opti.solver("ipopt", {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes",
                          "expand": functions is None},
                {"tol": 1e-8, "constr_viol_tol": 1e-8, "max_iter": study["max_iter"], "mu_strategy": "adaptive",
                 **(ipopt or {})})
    t0 = time.perf_counter()
    try:
        sol = opti.solve()
        ok = True
    except RuntimeError:
        sol = opti.debug
        ok = False
    seconds = time.perf_counter() - t0
    stats = opti.stats()
    val = sol.value
    Tv = np.atleast_1d(np.array(val(T) if study["objective"] == "time" else T_guess, float))
    qv, vv, av, amv = (np.array(val(x)).reshape(n, -1) for x in (Q, V, A, Am))
    kkt = common.kkt_residuals(opti, sol)
    hs = np.repeat(Tv / N, N)
    t = np.concatenate([[0.0], np.cumsum(hs)])
    qmv = (qv[:, :-1] + qv[:, 1:]) / 2 + hs * (vv[:, :-1] - vv[:, 1:]) / 8
    vmv = (vv[:, :-1] + vv[:, 1:]) / 2 + hs * (av[:, :-1] - av[:, 1:]) / 8
    tau = m.inverse_dynamics(qv.T, vv.T, av.T, np.tile(p, (K + 1, 1)))          # (K+1, n), C
    tau_mid = m.inverse_dynamics(qmv.T, vmv.T, amv.T, np.tile(p, (K, 1)))
    viol = max(kkt["primal"], 0.0)
    result = {
        "status": stats.get("return_status", "unknown"),
        "ipopt_success": bool(ok and stats.get("success", False)),
        "objective": float(val(opti.f)),
        "iterations": int(stats.get("iter_count", -1)),
        "seconds": seconds,
        "max_constraint_violation": viol,
        "kkt": kkt,
        "durations": Tv.tolist(),
        "total_time": float(Tv.sum()),
        "trajectory": {"t": t.tolist(), "q": qv.T.tolist(), "qd": vv.T.tolist(), "qdd": av.T.tolist(),
                       "tau": tau.tolist(), "tau_mid": tau_mid.tolist(),
                       "tool_position": m.fk_position(qv.T).tolist()},
        "initial_guess": {"durations": T_guess.tolist(), "q_targets": q_guess_targets.tolist()},
    }
    result["resimulation"] = resimulate(m, study, t, qv, vv, tau, tau_mid, p, qmv, vmv)
    return result


def resimulate(m, study, t, qv, vv, tau, tau_mid, p, qmv=None, vmv=None) -> dict:
    """The OCP's torques through the C integrator from the OCP's first state, with computed-torque feedback around the
    OCP's motion (an arm under gravity is open-loop unstable: without it any plan drifts off exponentially).

    The verdict needs the re-simulated tool on every target within ``tolerance``, at rest at the end, inside
    the limits, and a feedback torque that stays a small share (``feedback_share``) of each torque limit: a plan
    whose feedforward torques do not produce its motion needs large corrections and fails here.
    """
    n = m.metadata["n_joints"]
    K = len(t) - 1
    sub = int(study["substeps"])
    lib, ffi = native.lib(), native.ffi
    x0 = np.ascontiguousarray(np.r_[qv[:, 0], vv[:, 0]])
    omega = study["feedback_bandwidth"]
    kp, kd = np.full(n, omega ** 2), np.full(n, 2 * omega)
    x_knots = np.vstack([qv, vv]).T
    x_mid = np.vstack([qmv, vmv]).T if qmv is not None else None
    rows = K * sub + 1
    out = np.zeros((rows, 2 * n))
    fb = np.zeros(n)
    done = ffi.new("int *")
    keep = [np.ascontiguousarray(a, float) for a in (p, t, tau, tau_mid, x_knots, kp, kd)]
    buf = lambda a: ffi.from_buffer("double[]", a)
    xm = np.ascontiguousarray(x_mid, float) if x_mid is not None else None
    status = lib.mg_serial_sim_track(n, ffi.cast("mg_serial_dynamics_fn", m.fnptr("dynamics_terms")), buf(keep[0]),
                                     K, buf(keep[1]), buf(keep[2]), buf(keep[3]), buf(keep[4]),
                                     buf(xm) if xm is not None else ffi.NULL, buf(keep[5]), buf(keep[6]), sub,
                                     buf(x0), buf(out), done, buf(fb))
    reached = out[:done[0]]
    ts = np.concatenate([np.linspace(t[k], t[k + 1], sub + 1)[:-1] for k in range(K)] + [[t[-1]]])[:done[0]]
    N = int(study["knots_used"])
    at_knots = reached[::sub]
    lim = np.asarray(m.metadata["limits"], float)
    vmax = np.asarray(study["velocity_limit"], float)
    tmax = np.asarray(study["torque_limit"], float)
    tool = m.fk_position(reached[:, :n]) if len(reached) else np.zeros((0, 3))
    target_err = []
    for j, xyz in enumerate(study["targets_xyz"]):
        row = j * N * sub
        target_err.append(float(np.linalg.norm(tool[row] - xyz)) if row < len(tool) else float("inf"))
    q_excess = float(np.max(np.maximum(reached[:, :n] - lim[:, 1], lim[:, 0] - reached[:, :n]).clip(0)))
    v_excess = float(np.max((np.abs(reached[:, n:]) - vmax).clip(0) / vmax))
    dev = float(np.abs(at_knots - x_knots[:len(at_knots)]).max()) if len(at_knots) else float("inf")
    final = reached[-1] if len(reached) else x0
    share = float(np.max(fb / tmax))
    final_speed = float(np.abs(final[n:]).max())
    ok = (status == 0 and len(reached) == rows and max(target_err) <= study["tolerance"] and q_excess <= 1e-3
          and v_excess <= 0.01 and final_speed <= study["rest_tolerance"] and share <= study["feedback_share"])
    stride = max(1, sub // 4)
    return {
        "status": common.status_text(status),
        "success": bool(ok),
        "steps_per_interval": sub,
        "feedback": {"kp": kp.tolist(), "kd": kd.tolist(), "max_torque": fb.tolist(), "max_share": share},
        "final_state": {"q": final[:n].tolist(), "qd": final[n:].tolist()},
        "final_speed": final_speed,
        "target_errors": target_err,
        "max_constraint_violation": max(max(target_err), q_excess),
        "max_velocity_excess": v_excess,
        "max_state_deviation": dev,
        "t": ts[::stride].tolist(),
        "q": reached[::stride, :n].tolist(),
        "tool_position": tool[::stride].tolist(),
    }


def read_study(t, root, metadata: dict) -> dict:
    """Validate a ``via_points`` [[ocp]] table (keys in docs/ocp.md)."""
    t.check_keys(["name", "type", "targets", "objective", "duration", "torque_weight", "knots", "substeps",
                  "tolerance", "rest_tolerance", "max_iter", "feedback_bandwidth", "feedback_share"])
    dyn = metadata.get("dynamics")
    if not dyn:
        raise t.error("type", "a model with a [dynamics] section for a via_points study", "no [dynamics]")
    for key in ("velocity_limit", "torque_limit"):
        if any(v is None for v in dyn[key]):
            raise t.error("type", f"every [[dynamics.links]] with a {key} for a via_points study", dyn[key])
    names = t.raw("targets")
    known = {tg["name"]: tg["position"] for tg in metadata.get("targets", [])}
    if not isinstance(names, list) or len(names) < 2 or not all(isinstance(x, str) for x in names):
        raise t.error("targets", "an array of at least 2 target names", names)
    for x in names:
        if x not in known:
            raise t.error("targets", f"names of [[targets]] ({', '.join(known) or 'none declared'})", x)
    objective = t.str("objective", default="time", choices=("time", "torque"))
    study = {
        "targets": names, "targets_xyz": [known[x] for x in names], "objective": objective,
        "torque_weight": t.float("torque_weight", default=0.01, nonnegative=True),
        "knots": t.int("knots", default=8, minimum=2),
        "substeps": t.int("substeps", default=40, minimum=1),
        "tolerance": t.float("tolerance", default=0.5, positive=True),
        "rest_tolerance": t.float("rest_tolerance", default=0.05, positive=True),
        "max_iter": t.int("max_iter", default=500, minimum=1),
        "feedback_bandwidth": t.float("feedback_bandwidth", default=20.0, positive=True),
        "feedback_share": t.float("feedback_share", default=0.05, positive=True),
        "velocity_limit": dyn["velocity_limit"], "torque_limit": dyn["torque_limit"],
    }
    if objective == "torque":
        study["duration"] = t.float("duration", positive=True)
    elif t.has("duration"):
        raise t.error("duration", "no duration for objective 'time' (the duration is optimised)", t.raw("duration"))
    if study["knots"] > 200:
        raise t.error("knots", "at most 200 intervals per segment", study["knots"])
    return study
