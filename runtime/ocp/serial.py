"""Serial arms: a motion through via-points (study type ``via_points``) as a direct-collocation OCP.

Transcription (Hermite–Simpson, separated form, implicit dynamics).  The horizon is cut into one segment per
pair of consecutive targets, each of ``knots`` intervals of equal length h_s = T_s / knots.  Decision variables
at every knot: q, qd, qdd and tau/tau_max; at every interval midpoint: q_m, qd_m, qdd_m and tau_m/tau_max; per
segment its duration T_s (objective ``time``) or nothing (objective ``torque``, T_s fixed).  The midpoint states
are tied by equalities to the Hermite interpolants

    q_m  = (q_k + q_k+1)/2 + h (qd_k - qd_k+1)/8,     qd_m = (qd_k + qd_k+1)/2 + h (qdd_k - qdd_k+1)/8,

the defects are Simpson's rule, q_k+1 - q_k = h (qd_k + 4 qd_m + qd_k+1)/6 (and the same for qd), and the torques
equal the generated inverse dynamics tau = ID(q, qd, qdd, p) at knots and midpoints (no mass-matrix solve in
the NLP: the implicit form keeps every constraint a cheap SX function with exact first and second derivatives,
taken once for ID and assembled over the instances by sparse_nlp.SparseNLP).
Bounds: |q| within the joint limits, |qd| <= velocity_limit and |tau| <= torque_limit at knots and midpoints; the
arm is at rest (qd = 0) at the first and the last target and its tool origin is on every target at the segment
boundaries (generated fk_position).  Objective: sum T_s + w ∫ |tau / tau_max|² dt (time) or ∫ |tau/tau_max|² dt
(torque), plus the regularisation w_a ∫ |qdd / v_max|² dt (``acceleration_weight``), all by Simpson's rule.

The torques (quadratic in time on each interval, through tau_k, tau_m, tau_k+1) are then re-simulated by the C
runtime (runtime/c/serial_dynamics_sim.c: RK4 on M(q) q'' = tau - h, ``substeps`` steps per interval) from the
OCP's initial state, open loop; the result is trusted only if the re-simulated arm passes every target within
``tolerance`` and keeps its limits.
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from .. import native
from . import common
from .sparse_nlp import SparseNLP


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
    # one function of z = (q, qd, qdd) per instance, the torques over their limits; SX when the generated one is
    # (the parameters are numbers in this study: folded into the graph, zeros and ones vanish), MX otherwise
    sym = ca.SX if ID.is_a("SXFunction") else ca.MX
    z = sym.sym("z", 3 * n)
    torque = ca.Function("torque_over_limit", [z], [ID(z[:n], z[n:2 * n], z[2 * n:], ca.DM(p)) / ca.DM(tmax)])

    # initial guess: the cosine profile through the IK configurations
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
    hg = np.repeat(T_guess / N, N)
    qmg = (qg[:, :-1] + qg[:, 1:]) / 2 + hg * (vg[:, :-1] - vg[:, 1:]) / 8
    vmg = (vg[:, :-1] + vg[:, 1:]) / 2 + hg * (ag[:, :-1] - ag[:, 1:]) / 8
    tkg = m.inverse_dynamics(qg.T, vg.T, ag.T, np.tile(p, (K + 1, 1))).T / tmax[:, None]
    tmg = m.inverse_dynamics(qmg.T, vmg.T, amg.T, np.tile(p, (K, 1))).T / tmax[:, None]

    nlp = SparseNLP()
    vlim = np.tile(vmax[:, None], (1, K + 1))
    vlim[:, [0, -1]] = 0.0                                     # at rest on the first and the last target
    Q = nlp.variable("Q", n, K + 1, lb=lim[:, :1], ub=lim[:, 1:], init=qg)
    V = nlp.variable("V", n, K + 1, lb=-vlim, ub=vlim, init=vg)
    A = nlp.variable("A", n, K + 1, init=ag)
    Qm = nlp.variable("Qm", n, K, init=qmg)
    Vm = nlp.variable("Vm", n, K, lb=-vmax[:, None], ub=vmax[:, None], init=vmg)
    Am = nlp.variable("Am", n, K, init=amg)
    Uk = nlp.variable("Uk", n, K + 1, lb=-1, ub=1, init=np.clip(tkg, -1, 1))
    Um = nlp.variable("Um", n, K, lb=-1, ub=1, init=np.clip(tmg, -1, 1))
    if study["objective"] == "time":
        T = nlp.variable("T", S, lb=0.05, ub=60.0, init=T_guess)
    else:
        T = ca.SX(ca.DM(T_guess))
    h = ca.repmat(ca.reshape(ca.repmat((T / N).T, N, 1), 1, K), n, 1)      # n x K interval lengths
    Q0, Q1, V0, V1, A0, A1 = Q[:, :-1], Q[:, 1:], V[:, :-1], V[:, 1:], A[:, :-1], A[:, 1:]
    # the Hermite midpoint states are variables tied by (bi)linear equalities: then every instance of the
    # dynamics sees only its own 18 variables (a block-diagonal Hessian instead of blocks coupling two knots)
    nlp.constrain(Qm - (Q0 + Q1) / 2 - h * (V0 - V1) / 8, 0, 0)
    nlp.constrain(Vm - (V0 + V1) / 2 - h * (A0 - A1) / 8, 0, 0)
    nlp.constrain(Q1 - Q0 - h * (V0 + 4 * Vm + V1) / 6, 0, 0)
    nlp.constrain(V1 - V0 - h * (A0 + 4 * Am + A1) / 6, 0, 0)
    # torques (over their limits, bounded by +-1) are variables equal to the inverse dynamics
    ix = nlp.index
    knots_and_mids = np.hstack([np.vstack([ix["Q"], ix["V"], ix["A"]]), np.vstack([ix["Qm"], ix["Vm"], ix["Am"]])])
    nlp.constrain_each(torque, knots_and_mids, 0, 0, plus=-ca.horzcat(Uk, Um))
    xyz = np.array(study["targets_xyz"], float).T
    nlp.constrain_each(FK, ix["Q"][:, ::N], xyz, xyz)         # the tool on every target at the segment ends
    # Simpson's rule of |tau/tau_max|^2 per interval
    effort = ca.sum2((ca.sum1(Uk[:, :-1] ** 2) + 4 * ca.sum1(Um ** 2) + ca.sum1(Uk[:, 1:] ** 2)) * h[0, :] / 6)
    # regularisation: Simpson's rule of |qdd / v_max|^2 (docs/ocp.md: without it a joint the targets leave free,
    # the light flange, chatters between its velocity limits and bang-bang torques go unresolved by the knots)
    ws = ca.repmat(ca.DM(1 / vmax), 1, K)
    acc = ca.sum2((ca.sum1((A0 * ws) ** 2) + 4 * ca.sum1((Am * ws) ** 2) + ca.sum1((A1 * ws) ** 2)) * h[0, :] / 6)
    main = ca.sum1(T) + study["torque_weight"] * effort if study["objective"] == "time" else effort
    nlp.minimize(main + study["acceleration_weight"] * acc)

    r = nlp.solve({"tol": 1e-8, "constr_viol_tol": 1e-8, "max_iter": study["max_iter"], "mu_strategy": "adaptive",
                   **(ipopt or {})})
    Tv = np.atleast_1d(nlp.value(r, "T") if study["objective"] == "time" else T_guess).astype(float).ravel()
    qv, vv, av, qmv, vmv, amv = (nlp.value(r, x) for x in ("Q", "V", "A", "Qm", "Vm", "Am"))
    hs = np.repeat(Tv / N, N)
    t = np.concatenate([[0.0], np.cumsum(hs)])
    tau = m.inverse_dynamics(qv.T, vv.T, av.T, np.tile(p, (K + 1, 1)))          # (K+1, n), C
    tau_mid = m.inverse_dynamics(qmv.T, vmv.T, amv.T, np.tile(p, (K, 1)))
    result = {
        **SparseNLP.summary(r),
        "acceleration_weight": study["acceleration_weight"],
        "acceleration_term": float(np.sum((((av[:, :-1] ** 2 + 4 * amv ** 2 + av[:, 1:] ** 2) / vmax[:, None] ** 2)
                                           .sum(0)) * hs / 6) * study["acceleration_weight"]),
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
                  "tolerance", "rest_tolerance", "max_iter", "acceleration_weight", "feedback_bandwidth", "feedback_share"])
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
        "acceleration_weight": t.float("acceleration_weight", default=0.0, nonnegative=True),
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
