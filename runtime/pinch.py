"""Pinching simulations through the runtime C (runtime/c/pinch.c) over a model's generated functions.

    res = simulate("yoshida2010_pinching", duration=5.0, method="rk4")
    res.final_state(), res.multipliers[-1], res.max_violation, res.seconds
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from . import native
from .loader import load

FUNCTIONS = {  # struct field -> (generated function, cffi type)
    "mass_matrix": "mg_pinch_fn1", "forcing": "mg_pinch_fn2", "constraint_jacobian": "mg_pinch_fn2",
    "constraint_bias": "mg_pinch_fn3", "s_rate": "mg_pinch_fn3", "control": "mg_pinch_fn3",
    "constraint_residual": "mg_pinch_fn3", "contact_jacobian": "mg_pinch_fn2", "energy": "mg_pinch_fn3_2",
}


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
    """A filled ``mg_pinch_model`` (cffi struct, kept alive by the returned object)."""
    lib = native.lib()
    ffi = native.ffi
    s = ffi.new("mg_pinch_model *")
    meta = m.metadata
    s.nq = len(meta["coordinates"])
    s.n1 = meta["finger_dofs"][0]
    for name, ctype in FUNCTIONS.items():
        setattr(s, name, ffi.cast(ctype, m.fnptr(name)))
    s.alpha, s.beta = alpha, beta
    del lib
    return s


def simulate(model, duration: float | None = None, method: str = "rk4", step: float | None = None,
             rtol: float | None = None, atol: float | None = None, sample_dt: float = 0.01,
             q0=None, s0=None, alpha: float | None = None, beta: float | None = None,
             raise_on_failure: bool = True) -> Result:
    """Consistent initialisation, then RK4 (``method="rk4"``) or Dormand-Prince 5(4) (``"dopri"``)."""
    m = load(model) if isinstance(model, str) or not hasattr(model, "fnptr") else model
    lib, ffi = native.lib(), native.ffi
    meta = m.metadata
    sim = meta["simulation"]
    duration = sim["duration"] if duration is None else duration
    if not (np.isfinite(duration) and duration >= 0):
        raise ValueError(f"duration must be a finite number >= 0, got {duration}")
    st = model_struct(m, sim["alpha"] if alpha is None else alpha, sim["beta"] if beta is None else beta)
    nq = st.nq
    q = ffi.new("double[]", list(meta["q0"] if q0 is None else q0))
    s = ffi.new("double[]", list(meta["s0"] if s0 is None else s0))
    free = ffi.new("int[]", [int(a) for a in meta["adjust"]])
    before = m.constraint_residual(np.frombuffer(ffi.buffer(q), float), np.frombuffer(ffi.buffer(s), float),
                                   np.zeros(2))[[0, 1, 4, 5]].tolist()
    res4 = ffi.new("double[4]")
    code = lib.mg_pinch_init(st, q, s, free, 1e-14, 50, res4)
    if code:
        raise PinchError(f"{m.name}: initialisation failed: {ffi.string(lib.mg_pinch_status_text(code)).decode()}"
                         f" (residuals Q1, Q2, T1, T2 = {list(res4)})")
    z = ffi.new("double[]", list(q) + list(s) + [0.0] * nq)
    width = lib.mg_pinch_sample_width(nq)
    rep = ffi.new("mg_pinch_report *")
    if method == "rk4":
        h = sim["step"] if step is None else step
        every = max(1, int(round(sample_dt / h)))
        cap = int(np.ceil(duration / h / every)) + 3
        buf = ffi.new("double[]", cap * width)
        t0 = time.perf_counter()
        code = lib.mg_pinch_rk4(st, z, duration, h, every, buf, cap, rep)
        secs = time.perf_counter() - t0
    elif method == "dopri":
        cap = int(np.ceil(duration / sample_dt)) + 3
        buf = ffi.new("double[]", cap * width)
        t0 = time.perf_counter()
        code = lib.mg_pinch_dopri(st, z, duration, sim["rtol"] if rtol is None else rtol,
                                  sim["atol"] if atol is None else atol, 1e-4, sample_dt, buf, cap, rep)
        secs = time.perf_counter() - t0
    else:
        raise ValueError(f"method must be 'rk4' or 'dopri', got {method!r}")
    rows = np.frombuffer(ffi.buffer(buf), float).reshape(cap, width)[:rep.nsamples].copy()
    nz = 2 * nq + 2
    result = Result(
        model=m.name, method=method, status=code, status_text=ffi.string(lib.mg_pinch_status_text(code)).decode(),
        t=rows[:, 0], z=rows[:, 1:1 + nz], multipliers=rows[:, 1 + nz:5 + nz], kinetic=rows[:, 5 + nz],
        potential=rows[:, 6 + nz], violation=rows[:, 7 + nz], max_violation=rep.max_violation,
        max_energy_rise=rep.max_energy_rise, energy0=rep.energy0, steps=rep.steps, rejected=rep.rejected,
        evaluations=rep.evaluations, seconds=secs, init_residual_before=before, init_residual_after=list(res4),
        initial_q=np.array(list(q)), initial_s=np.array(list(s)), p0=list(st.p0), rbar0=list(st.rbar0))
    if code and raise_on_failure:
        raise PinchError(f"{m.name}: run stopped at t = {rep.t:.6g} s: {result.status_text}", result)
    return result
