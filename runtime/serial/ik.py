"""Inverse kinematics of serial arms from Python: the runtime C solvers (runtime/c/serial_ik.c, alo.c) over a loaded
model's generated ``fk_pose``, ``fk_position`` and ``jacobian_geometric``.

    m = runtime.load("toz2017_offset_wrist")
    ik = runtime.serial.ik.Solver(m)                                # seed_table=K: starts from a table (off: not faster)
    r = ik.solve(position=[21.17, -57.21, 276.44])          # Result(q, success, position_error, ...)
    b = ik.solve_batch(T_array)                              # (N, 4, 4) poses, looped in C
    errors, q, curves = ik.alo_study(target, runs=30)        # the paper's protocol, in C

Lengths are in the model's units, angles in radians.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from .. import native

MAX_JOINTS = 16   # MG_SERIAL_IK_MAX_JOINTS in runtime/c/serial_ik.h


@dataclass
class Result:
    q: np.ndarray               # (n,) joint positions
    success: bool
    position_error: float       # |p - p_target|, model units
    orientation_error: float | None   # rad; None for position-only problems
    iterations: int
    attempts: int
    seconds: float              # wall time of the C solve

    def as_dict(self) -> dict:
        return {"q": self.q.tolist(), "success": self.success, "position_error": self.position_error,
                "orientation_error": self.orientation_error, "iterations": self.iterations,
                "attempts": self.attempts, "seconds": self.seconds}


@dataclass
class BatchResult:
    q: np.ndarray                   # (N, n)
    success: np.ndarray             # (N,) bool
    position_error: np.ndarray      # (N,)
    orientation_error: np.ndarray   # (N,) (zeros for position problems)
    iterations: np.ndarray          # (N,)
    seconds: float                  # wall time of the whole C loop
    attempts: np.ndarray | None = None   # (N,) 1 + restarts used


def halton(count: int, dim: int) -> np.ndarray:
    """The first ``count`` points (from index 1) of the Halton sequence in [0, 1)^dim, bases the first primes."""
    primes = [p for p in range(2, 60) if all(p % d for d in range(2, p))][:dim]
    out = np.zeros((count, dim))
    for j, base in enumerate(primes):
        k = np.arange(1, count + 1)
        f = 1.0
        while np.any(k > 0):
            f /= base
            out[:, j] += f * (k % base)
            k //= base
    return out


def _ptr(array: np.ndarray, ctype: str = "double[]"):
    return native.ffi.from_buffer(ctype, array)


class Solver:
    """IK for one serial model. Keeps the C robot description (function pointers, limits) alive."""

    def __init__(self, model, lower=None, upper=None, seed_table: int = 0):
        meta = model.metadata
        if model.manifest.get("kind") != "serial":
            raise ValueError(f"{model.name} is a {model.manifest.get('kind')} model; IK needs a serial arm")
        self.model = model
        self.n = int(meta["n_joints"])
        if not 1 <= self.n <= MAX_JOINTS:
            raise ValueError(f"{model.name}: {self.n} joints; the IK solvers take 1..{MAX_JOINTS}")
        limits = np.asarray(meta["limits"], dtype=float).reshape(self.n, 2)
        self.lower = np.ascontiguousarray(limits[:, 0] if lower is None else lower, dtype=float)
        self.upper = np.ascontiguousarray(limits[:, 1] if upper is None else upper, dtype=float)
        if not (np.all(np.isfinite(self.lower)) and np.all(np.isfinite(self.upper))
                and np.all(self.lower <= self.upper)):
            raise ValueError(f"{model.name}: joint limits must be finite with lower <= upper")
        self.revolute = np.array([t == "revolute" for t in meta["joint_types"]], dtype=np.intc)
        self.home = np.asarray(meta.get("home", [0.0] * self.n), dtype=float)
        self.lib = native.lib()
        ffi = native.ffi
        self._robot = ffi.new("mg_serial_ik_robot *")
        self._robot.n = self.n
        self._robot.fk_pose = ffi.cast("mg_kernel_fn", model.fnptr("fk_pose"))
        self._robot.fk_position = ffi.cast("mg_kernel_fn", model.fnptr("fk_position"))
        self._robot.jacobian = ffi.cast("mg_kernel_fn", model.fnptr("jacobian_geometric"))
        fused = "fk_pose_jacobian" in {f["name"] for f in model.manifest.get("functions", [])}
        self._robot.fk_pose_jacobian = (ffi.cast("mg_pose_jacobian_fn", model.fnptr("fk_pose_jacobian")) if fused
                                        else ffi.NULL)
        self._robot.lower = _ptr(self.lower)
        self._robot.upper = _ptr(self.upper)
        self._robot.revolute = _ptr(self.revolute, "int[]")
        self.set_seed_table(seed_table)

    # -- seed table ------------------------------------------------------------------------------------------------
    def set_seed_table(self, count: int) -> None:
        """Give the C solver a table of ``count`` start configurations (0: none): the home configuration and
        ``count - 1`` points of a Halton sequence over the joint box, with their poses from the generated
        ``fk_pose`` (one batch call). Pose problems, and position problems with ``nearest=0``, then start from
        whichever of the seed and the table entries is nearest the target in pose space, and restart from the
        next-nearest entries before random samples (see mg_serial_ik_robot in runtime/c/serial_ik.h). Deterministic."""
        count = int(count)
        if count < 0:
            raise ValueError("seed_table: a count >= 0")
        self.seed_table = count
        if count == 0:
            self._seed_q = self._seed_pose = None
            self._robot.n_seeds, self._robot.seed_q, self._robot.seed_pose = 0, native.ffi.NULL, native.ffi.NULL
            return
        u = halton(count - 1, self.n)
        q = np.vstack([np.clip(self.home, self.lower, self.upper), self.lower + u * (self.upper - self.lower)])
        self._seed_q = np.ascontiguousarray(q)
        self._seed_pose = np.ascontiguousarray(self.model.fk_pose(self._seed_q), dtype=float).reshape(count, 16)
        if not np.all(np.isfinite(self._seed_pose)):
            raise ValueError(f"{self.model.name}: fk_pose is not finite on the seed table")
        self._robot.seed_q, self._robot.seed_pose = _ptr(self._seed_q), _ptr(self._seed_pose)
        self._robot.n_seeds = count

    # -- options ---------------------------------------------------------------------------------------------
    def options(self, **overrides):
        """A C ``mg_serial_ik_options`` with the defaults of mg_serial_ik_default_options, updated by keyword."""
        o = native.ffi.new("mg_serial_ik_options *")
        self.lib.mg_serial_ik_default_options(o)
        for key, value in overrides.items():
            if not hasattr(o, key):
                raise TypeError(f"unknown IK option {key!r}")
            setattr(o, key, value)
        return o

    def _seed(self, seed_q) -> np.ndarray:
        q = self.home if seed_q is None else np.asarray(seed_q, dtype=float)
        if q.shape != (self.n,):
            raise ValueError(f"seed configuration: expected {self.n} joint positions, got shape {q.shape}")
        return np.ascontiguousarray(q, dtype=float)

    # -- Levenberg-Marquardt -----------------------------------------------------------------------------------
    def solve(self, position=None, pose=None, seed_q=None, **options) -> Result:
        """One target: ``position`` (3,) or ``pose`` (4, 4). Starts from (and for redundant position problems,
        stays nearest to) ``seed_q``, default the model's home configuration."""
        if (position is None) == (pose is None):
            raise ValueError("give exactly one of position= or pose=")
        dim, target = (3, np.asarray(position, float).reshape(3)) if pose is None else \
                      (6, np.asarray(pose, float).reshape(16))
        target = np.ascontiguousarray(target)
        q0 = self._seed(seed_q)
        q = np.empty(self.n)
        res = native.ffi.new("mg_serial_ik_result *")
        o = self.options(**options)
        t0 = time.perf_counter()
        status = self.lib.mg_serial_ik_solve(self._robot, o, dim, _ptr(target), _ptr(q0), _ptr(q), res)
        seconds = time.perf_counter() - t0
        if status == self.lib.MG_E_ARGUMENT:
            raise ValueError("invalid IK input: the target must be finite and a pose a rigid transform "
                             "(orthonormal rotation, det +1, last row 0 0 0 1), and the options within their "
                             "ranges (runtime/c/serial_ik.h)")
        return Result(q, bool(res.success), float(res.position_error),
                      float(res.orientation_error) if dim == 6 else None, int(res.iterations),
                      int(res.attempts), seconds)

    def solve_batch(self, targets, seed_q=None, **options) -> BatchResult:
        """Many targets, looped in C: (N, 3) positions or (N, 4, 4) poses. ``seed_q`` is one configuration
        (n,) for all, or (N, n); default the home configuration."""
        t = np.asarray(targets, dtype=float)
        if t.ndim == 2 and t.shape[1] == 3:
            dim = 3
        elif t.ndim == 3 and t.shape[1:] == (4, 4):
            dim = 6
        else:
            raise ValueError(f"targets: expected (N, 3) positions or (N, 4, 4) poses, got shape {t.shape}")
        count = t.shape[0]
        t = np.ascontiguousarray(t)
        if seed_q is not None and np.ndim(seed_q) == 2:
            seeds = np.ascontiguousarray(seed_q, dtype=float)
            if seeds.shape != (count, self.n):
                raise ValueError(f"seed_q: expected ({count}, {self.n}), got {seeds.shape}")
            stride = self.n
        else:
            seeds, stride = self._seed(seed_q), 0
        q = np.empty((count, self.n))
        res = native.ffi.new("mg_serial_ik_result[]", max(count, 1))
        o = self.options(**options)
        t0 = time.perf_counter()
        done = self.lib.mg_serial_ik_solve_batch(self._robot, o, dim, count, _ptr(t), _ptr(seeds), stride, _ptr(q),
                                                 res)
        seconds = time.perf_counter() - t0
        if done < 0:
            raise ValueError("invalid IK batch: the options out of their ranges (runtime/c/serial_ik.h)")
        raw = np.frombuffer(native.ffi.buffer(res, native.ffi.sizeof("mg_serial_ik_result") * count),
                            dtype=np.dtype([("success", np.intc), ("status", np.intc), ("iterations", np.intc),
                                            ("attempts", np.intc), ("position_error", float),
                                            ("orientation_error", float)]))
        return BatchResult(q, raw["success"].astype(bool), raw["position_error"].copy(),
                           raw["orientation_error"].copy(), raw["iterations"].copy(), seconds,
                           raw["attempts"].copy())

    # -- the paper's Ant Lion Optimizer --------------------------------------------------------------------------
    def alo_study(self, target, runs=30, ants=40, iterations=80, seed=0, w_last=6.0, reference_code=False):
        """``runs`` ALO runs on the position target (run r seeded by (seed, r)), bounds the joint limits.
        ``reference_code`` reproduces Mirjalili's MATLAB code (antlion fitness frozen at its initial values for
        the roulette wheel and the merge with the ants; see runtime/c/alo.h).
        Returns (errors (runs,), q (runs, n), curves (runs, iterations): best error after each iteration,
        seconds: wall time of all runs, in C)."""
        if ants < 2 or iterations < 2 or runs < 1:
            raise ValueError("ALO needs ants >= 2, iterations >= 2 and runs >= 1")
        target = np.ascontiguousarray(np.asarray(target, float).reshape(3))
        errors, q = np.empty(runs), np.empty((runs, self.n))
        curves = np.empty((runs, iterations))
        params = native.ffi.new("mg_alo_params *")
        params.dim, params.n_agents, params.max_iter = self.n, ants, iterations
        params.w_last, params.reference_code = float(w_last), int(bool(reference_code))
        params.lower = params.upper = native.ffi.NULL
        work = native.ffi.new("char[]", int(self.lib.mg_alo_workspace_bytes(self.n, ants)))
        t0 = time.perf_counter()
        status = self.lib.mg_serial_alo_study(self._robot, _ptr(target), params, seed, runs, work, _ptr(errors),
                                          _ptr(q), _ptr(curves))
        seconds = time.perf_counter() - t0
        if status == self.lib.MG_E_ARGUMENT:
            raise ValueError("invalid ALO parameters (sizes, bounds and the work bound of runtime/c/alo.h: "
                             f"at most {self.lib.MG_ALO_MAX_AGENTS} ants, {self.lib.MG_ALO_MAX_ITER} iterations)")
        if status != self.lib.MG_OK:
            raise RuntimeError(f"ALO study: {native.ffi.string(self.lib.mg_status_text(status)).decode()}")
        return errors, q, curves, seconds

    def alo_solve(self, position, ants=40, iterations=80, seed=0, w_last=6.0, reference_code=False,
                  tol=1e-3) -> Result:
        """One ALO run on a position target, as a Result; success when the error is below ``tol`` (model units)."""
        errors, q, curves, seconds = self.alo_study(position, 1, ants, iterations, seed, w_last, reference_code)
        return Result(q[0], bool(errors[0] < tol), float(errors[0]), None, iterations, 1, seconds)
