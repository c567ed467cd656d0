"""Pinching simulations through the runtime C (runtime/c/pinching_sim.c) over a model's generated functions.

    res = simulate("yoshida2010_pinching", duration=5.0, method="rk4")
    res.final_state(), res.multipliers[-1], res.max_violation, res.seconds
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from .. import native
from ..loader import load

FUNCTIONS = {  # struct field (= generated function) -> cffi type
    "dynamics_terms": "mg_pinching_fn5_7", "constraint_residual": "mg_pinching_fn3", "contact_jacobian": "mg_pinching_fn2",
}


# Defaults of the linearly implicit methods (bench/bench_pinching.py: within 1e-8 of the reference at 5 s):
# state tolerances of RODAS4 and RODAS5P, and the constraint tolerance (m) a growing violation must stay under
RODAS_RTOL, RODAS_ATOL = 5e-6, 5e-8
RODAS5_RTOL, RODAS5_ATOL = 3e-4, 3e-6
RODAS_CTOL = 8e-10


class PinchError(RuntimeError):
    """The C runtime stopped a run (contact lost, singular KKT matrix, ...); ``result`` holds what was done."""

    def __init__(self, message, result=None):
        super().__init__(message)
        self.result = result


@dataclass
class Result:
    model: str
    method: str
    status: int
    status_text: str
    t: np.ndarray                 # sample times, s
    z: np.ndarray                 # samples x (2 nq + 2): q, s, u
    multipliers: np.ndarray       # samples x 4: f1, f2, lambda1, lambda2
    kinetic: np.ndarray
    potential: np.ndarray
    violation: np.ndarray         # max |phi| at each sample
    max_violation: float          # over every accepted step
    max_energy_rise: float
    energy0: float
    steps: int
    rejected: int
    evaluations: int
    seconds: float                # wall time of the integration call alone
    cpu_seconds: float = 0.0      # CPU time of this thread during that call (insensitive to other load)
    init_residual_before: list = field(default_factory=list)
    init_residual_after: list = field(default_factory=list)
    initial_q: np.ndarray = None
    initial_s: np.ndarray = None
    p0: list = field(default_factory=list)
    rbar0: list = field(default_factory=list)

    @property
    def nq(self) -> int:
        return (self.z.shape[1] - 2) // 2

    def q(self):
        return self.z[:, :self.nq]

    def s(self):
        return self.z[:, self.nq:self.nq + 2]

    def u(self):
        return self.z[:, self.nq + 2:]

    @property
    def energy_monotone(self) -> bool:
        """Kinetic + controller potential never rose by more than rounding (1e-12 of the initial energy)."""
        return bool(self.max_energy_rise <= 1e-12 * max(self.energy0, 1e-300))


def model_struct(m, alpha: float, beta: float):
    """A filled ``mg_pinching_model`` (cffi struct, kept alive by the returned object)."""
    lib = native.lib()
    ffi = native.ffi
    s = ffi.new("mg_pinching_model *")
    meta = m.metadata
    s.nq = len(meta["coordinates"])
    s.n1 = meta["finger_dofs"][0]
    for name, ctype in FUNCTIONS.items():
        setattr(s, name, ffi.cast(ctype, m.fnptr(name)))
    s.alpha, s.beta = alpha, beta
    del lib
    return s


def _initialise(m, st, q0=None, s0=None):
    """mg_pinching_init from the model's (or the given) initial values; fills st.p0, st.rbar0."""
    lib, ffi = native.lib(), native.ffi
    meta = m.metadata
    q = ffi.new("double[]", list(meta["q0"] if q0 is None else q0))
    s = ffi.new("double[]", list(meta["s0"] if s0 is None else s0))
    free = ffi.new("int[]", [int(a) for a in meta["adjust"]])
    before = m.constraint_residual(np.frombuffer(ffi.buffer(q), float), np.frombuffer(ffi.buffer(s), float),
                                   np.zeros(2))[[0, 1, 4, 5]].tolist()
    res4 = ffi.new("double[4]")
    code = lib.mg_pinching_init(st, q, s, free, 1e-14, 50, res4)
    if code:
        qa, sa = np.array(list(q)), np.array(list(s))
        G = m.contact_jacobian(qa, sa)[:, np.array(meta["adjust"], bool)]
        names = ["Q1", "Q2", "T1", "T2"]
        stuck = [names[i] for i in range(4) if abs(res4[i]) > 1e-14 and not np.any(np.abs(G[i]) > 1e-12)]
        hint = (f"; no coordinate flagged in `adjust` moves {', '.join(stuck)}: adjust one it depends on or start "
                "from values that satisfy it") if stuck else ""
        raise PinchError(f"{m.name}: initialisation failed: {ffi.string(lib.mg_status_text(code)).decode()}"
                         f" (residuals Q1, Q2, T1, T2 = {[float(f'{v:.3g}') for v in res4]} m){hint}")
    return q, s, before, res4


def parameters(m, p0=None, rbar0=None, **overrides) -> np.ndarray:
    """The parameter vector p of forward_dynamics & co.: the manifest's defaults, p_i(0) and Rbar_i(0) from
    ``p0``/``rbar0`` when given, and any parameter by name (``parameters(m, f_d=2.0)``)."""
    table = m.metadata["parameters"]
    names = [row["name"] for row in table]
    p = np.array([row["default"] for row in table], float)
    values = dict(overrides)
    for i in range(2):
        if p0 is not None:
            values.setdefault(f"p{i + 1}_ref", p0[i])
        if rbar0 is not None:
            values.setdefault(f"Rbar{i + 1}_0", rbar0[i])
    for k, v in values.items():
        if k not in names:
            raise KeyError(f"{m.name} has no parameter {k!r} (known: {', '.join(names)})")
        p[names.index(k)] = float(v)
    return p


def initial_state(model, q0=None, s0=None, **overrides) -> tuple[np.ndarray, np.ndarray]:
    """(x0, p): the consistent initial state (Newton on the contact conditions, at rest) and the parameter vector
    whose p_i(0), Rbar_i(0) belong to it: what forward_dynamics / closed_loop need to start a run or an OCP."""
    m = load(model) if isinstance(model, str) or not hasattr(model, "fnptr") else model
    sim = m.metadata["simulation"]
    st = model_struct(m, sim["adaptive_alpha"], sim["adaptive_beta"])
    q, s, _, _ = _initialise(m, st, q0, s0)
    x0 = np.array(list(q) + list(s) + [0.0] * st.nq)
    return x0, parameters(m, list(st.p0), list(st.rbar0), **overrides)


def simulate(model, duration: float | None = None, method: str = "rk4", step: float | None = None,
             rtol: float | None = None, atol: float | None = None, sample_dt: float = 0.01,
             q0=None, s0=None, alpha: float | None = None, beta: float | None = None,
             raise_on_failure: bool = True, ctol: float | None = None, params: dict | None = None,
             project: bool | None = None) -> Result:
    """Consistent initialisation, then RK4 (``method="rk4"``), Dormand-Prince 5(4) (``"dopri"``) or RODAS4 with
    the generated Jacobian (``"rodas"``, RODAS5P ``"rodas5"``; ``params`` overrides entries of p by name, e.g. the
    gains; ``project=True`` projects each accepted step onto the constraints: violation ~1e-16, but measured
    less accurate at 5 s with RODAS5P, so off by default)."""
    m = load(model) if isinstance(model, str) or not hasattr(model, "fnptr") else model
    lib, ffi = native.lib(), native.ffi
    meta = m.metadata
    sim = meta["simulation"]
    duration = sim["duration"] if duration is None else duration
    if not (np.isfinite(duration) and duration >= 0):
        raise ValueError(f"duration must be a finite number >= 0, got {duration}")
    key = "" if method == "rk4" else "adaptive_"
    st = model_struct(m, sim[key + "alpha"] if alpha is None else alpha, sim[key + "beta"] if beta is None else beta)
    nq = st.nq
    q, s, before, res4 = _initialise(m, st, q0, s0)
    z = ffi.new("double[]", list(q) + list(s) + [0.0] * nq)
    width = lib.mg_pinching_sample_width(nq)
    rep = ffi.new("mg_pinching_report *")
    if method == "rk4":
        h = sim["step"] if step is None else step
        every = max(1, int(round(sample_dt / h)))
        cap = int(np.ceil(duration / h / every)) + 3
        buf = ffi.new("double[]", cap * width)
        t0, c0 = time.perf_counter(), time.thread_time()
        code = lib.mg_pinching_rk4(st, z, duration, h, every, buf, cap, rep)
        secs, cpu = time.perf_counter() - t0, time.thread_time() - c0
    elif method == "dopri":
        cap = int(np.ceil(duration / sample_dt)) + 3
        buf = ffi.new("double[]", cap * width)
        t0, c0 = time.perf_counter(), time.thread_time()
        code = lib.mg_pinching_dopri(st, z, duration, sim["rtol"] if rtol is None else rtol,
                                  sim["atol"] if atol is None else atol, 1e-4, sample_dt, buf, cap, rep)
        secs, cpu = time.perf_counter() - t0, time.thread_time() - c0
    elif method in ("rodas", "rodas5"):
        cap = int(np.ceil(duration / sample_dt)) + 3
        buf = ffi.new("double[]", cap * width)
        # the model's adaptive Baumgarte gains, as CVODES and Dormand-Prince use (measured, 5 s, all three
        # bench models: the fixed-step gains 200/s need 10-20 % more steps at the same constraint tolerance, and
        # 1000/s 40 %; below 20/s the runs fail: 10/s ends with a step too small)
        gains = dict(alpha=sim["adaptive_alpha"], beta=sim["adaptive_beta"], k_T=sim["tangency_gain"])
        pv = ffi.new("double[]", list(parameters(m, list(st.p0), list(st.rbar0), **{**gains, **(params or {})})))
        cm = ffi.new("mg_pinching_closed_model *")
        cm.nq = nq
        cm.closed_loop = ffi.cast("mg_pinching_closed_fn", m.fnptr("closed_loop"))
        cm.closed_loop_jacobian = ffi.cast("mg_pinching_closed_jac_fn", m.fnptr("closed_loop_jacobian"))
        cm.p = pv
        names = {f["name"] for f in m.manifest["functions"]}
        if "closed_loop_rate" in names:   # the stages' call (x' and pivots alone); without it closed_loop
            cm.closed_loop_rate = ffi.cast("mg_pinching_rate_fn", m.fnptr("closed_loop_rate"))
        can_project = "constraint_projection" in names
        if can_project:
            cm.projection = ffi.cast("mg_pinching_projection_fn", m.fnptr("constraint_projection"))
        opt = ffi.new("mg_pinching_rodas_options *")
        if project and not can_project:
            raise ValueError(f"{m.name} has no constraint_projection function (regenerate it)")
        opt.project = int(bool(project))
        d_rtol, d_atol = (RODAS5_RTOL, RODAS5_ATOL) if method == "rodas5" else (RODAS_RTOL, RODAS_ATOL)
        opt.rtol = d_rtol if rtol is None else rtol
        opt.atol = d_atol if atol is None else atol
        opt.ctol = RODAS_CTOL if ctol is None else ctol
        # first step 1 ms (1e-4 took 1-2 more steps on the bench models); hmax 0.5 s (5 s: 2-5x the error at 5 s)
        opt.h0, opt.hmax, opt.sample_dt, opt.max_steps = 1e-3, 0.5, sample_dt, 1_000_000
        opt.method = 1 if method == "rodas5" else 0
        t0, c0 = time.perf_counter(), time.thread_time()
        code = lib.mg_pinching_rodas(cm, z, duration, opt, buf, cap, rep)
        secs, cpu = time.perf_counter() - t0, time.thread_time() - c0
    else:
        raise ValueError(f"method must be 'rk4', 'dopri', 'rodas' or 'rodas5', got {method!r}")
    rows = np.frombuffer(ffi.buffer(buf), float).reshape(cap, width)[:rep.nsamples].copy()
    nz = 2 * nq + 2
    result = Result(
        model=m.name, method=method, status=code, status_text=ffi.string(lib.mg_status_text(code)).decode(),
        t=rows[:, 0], z=rows[:, 1:1 + nz], multipliers=rows[:, 1 + nz:5 + nz], kinetic=rows[:, 5 + nz],
        potential=rows[:, 6 + nz], violation=rows[:, 7 + nz], max_violation=rep.max_violation,
        max_energy_rise=rep.max_energy_rise, energy0=rep.energy0, steps=rep.steps, rejected=rep.rejected,
        evaluations=rep.evaluations, seconds=secs, cpu_seconds=cpu, init_residual_before=before, init_residual_after=list(res4),
        initial_q=np.array(list(q)), initial_s=np.array(list(s)), p0=list(st.p0), rbar0=list(st.rbar0))
    if code and raise_on_failure:
        raise PinchError(f"{m.name}: run stopped at t = {rep.t:.6g} s: {result.status_text}", result)
    return result


def equilibrium_identities(m, q, s, lam, p0) -> dict:
    """Residuals of the identities a rest state must satisfy (all zero at equilibrium, units N or N m).

    With u = u' = 0 the equations give  sum_i (f_i n_i + lambda_i b_i) = 0  and zero moment about the mass
    centre (object rows (25)-(27)); finger i's rows give  f_i n_i + lambda_i b_i = -(-1)^i f_d/(r1+r2)
    (O_01 - O_02)  (the contact force balances the controller's opposing force; needs J_i of rank 2) and,
    because e_i is not in the range of J_iᵀ for the 3-link finger (and through the object balance for
    the 2-link one),  lambda_i = iota_i r_i (p_i - p_i(0)) / gamma_i.
    """
    meta = m.metadata
    joints, contacts, normals, tangents = m.geometry(np.asarray(q, float), np.asarray(s, float))
    f, lt = lam[:2], lam[2:]
    n1 = meta["finger_dofs"][0]
    tips = [joints[n1], joints[-1]]
    force = [f[i] * normals[i] + lt[i] * tangents[i] for i in range(2)]
    centre = np.asarray(q[-3:-1], float)
    moment = sum((contacts[i] - centre)[0] * force[i][1] - (contacts[i] - centre)[1] * force[i][0] for i in range(2))
    ctl = meta["control"]
    k = ctl["f_d"] / sum(meta["tip_radius"])
    p = [float(np.sum(q[:n1])), float(np.sum(q[n1:len(q) - 3]))]
    lam_rel = [lt[i] - meta["inward"][i] * meta["tip_radius"][i] * (p[i] - p0[i]) / ctl["gamma"][i]
               for i in range(2)]
    opposing = [force[0] + k * (tips[0] - tips[1]), force[1] - k * (tips[0] - tips[1])]
    return {
        "net_force": float(np.linalg.norm(force[0] + force[1])),
        "net_moment": float(abs(moment)),
        "lambda_minus_N": [float(v) for v in lam_rel],
        "contact_force_minus_opposing": [float(np.linalg.norm(v)) for v in opposing],
    }
