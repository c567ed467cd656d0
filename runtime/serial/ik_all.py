"""Every inverse-kinematics solution of a 6R arm from Python: runtime/c/serial_ik_all.c over a loaded model's
generated ``ik6r_coefficients``, ``ik6r_last_joint`` and ``fk_pose_jacobian`` (derive/serial_ik6r.py).

    m = runtime.load("toz2017_offset_wrist")
    s = runtime.serial.ik_all.AllSolver(m)
    r = s.solve(T)                      # AllResult: solutions sorted by distance to seed_q, count, flags, seconds
    rs = s.solve_batch(T_array)         # (N, 4, 4) poses, looped in C; one AllResult per pose

Lengths are in the model's units, angles in radians.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from .. import native

FLAGS = {1: "repeated_root", 2: "singular", 8: "degenerate", 16: "dropped_root"}


def _ptr(array: np.ndarray, ctype: str = "double[]"):
    return native.ffi.from_buffer(ctype, array)


@dataclass
class AllResult:
    q: np.ndarray                  # (count, 6) solutions, nearest the seed first
    position_error: np.ndarray     # (count,) model units
    orientation_error: np.ndarray  # (count,) rad
    within_limits: np.ndarray      # (count,) bool
    flags: list[str]
    degree: int
    real_roots: int
    seconds: float                 # wall time of the C solve
    status: int = 0
    fallback: int = 0              # fallback splits solved (the pose was hard on the first split)
    certified: int = 0             # splits whose real roots were certified directly (not through every root)
    notes: list[str] = field(default_factory=list)

    @property
    def count(self) -> int:
        return int(self.q.shape[0])

    def as_dict(self) -> dict:
        return {"solutions": [{"q": self.q[k].tolist(), "position_error": float(self.position_error[k]),
                               "orientation_error": float(self.orientation_error[k]),
                               "within_limits": bool(self.within_limits[k])} for k in range(self.count)],
                "count": self.count, "seconds": self.seconds, "flags": self.flags, "degree": self.degree}


class AllSolver:
    """All IK solutions for one 6R model (its manifest must carry an ``ik_all`` entry with status ok)."""

    def __init__(self, model, tol: float = 1e-10, lower=None, upper=None, every_root: bool = False):
        """every_root: every root of each split's univariate by Ehrlich-Aberth, the certified real-root path off (a
        cross-check; slower)."""
        meta = model.metadata
        info = meta.get("ik_all")
        if model.manifest.get("kind") != "serial" or info is None:
            raise ValueError(f"{model.name}: all-solutions IK needs a serial arm of six revolute joints")
        if info.get("status") != "ok":
            raise ValueError(f"{model.name}: no all-solutions IK: {info.get('status')}")
        if not (tol > 0 and np.isfinite(tol)):
            raise ValueError("tol: a positive number")
        self.model = model
        self.info = info
        limits = np.asarray(meta["limits"], dtype=float).reshape(6, 2)
        self.lower = np.ascontiguousarray(limits[:, 0] if lower is None else lower, dtype=float)
        self.upper = np.ascontiguousarray(limits[:, 1] if upper is None else upper, dtype=float)
        self.lib = native.lib()
        ffi = native.ffi
        self._robot = ffi.new("mg_serial_ik_all_robot *")
        self._robot.coefficients = ffi.cast("mg_ik6r_coefficients_fn", model.fnptr("ik6r_coefficients"))
        self._robot.last_joint = ffi.cast("mg_ik6r_last_joint_fn", model.fnptr("ik6r_last_joint"))
        self._robot.fk_pose_jacobian = ffi.cast("mg_ik6r_pose_jacobian_fn", model.fnptr("fk_pose_jacobian"))
        self._robot.lower = _ptr(self.lower)
        self._robot.upper = _ptr(self.upper)
        self._robot.tol = float(tol)
        self.reach = reach_bound(model)
        self._robot.reach = self.reach
        self._robot.every_root = int(bool(every_root))
        # the kernels from the joints' (cos, sin) where the model has them (code generated before they existed has not)
        cs = ["ik6r_fk_pose_jacobian_cs", "ik6r_last_joint_cs"] + \
             [f"ik6r_last_joint_cs_alt{i + 1}" for i in range(len(info.get("alternates", [])))]
        if all(name in model.functions for name in cs):
            self._robot.fk_pose_jacobian_cs = ffi.cast("mg_ik6r_pose_jacobian_cs_fn", model.fnptr(cs[0]))
            self._robot.last_joint_cs = ffi.cast("mg_ik6r_last_joint_cs_fn", model.fnptr(cs[1]))
        # the fallback splits (other hidden joints) for poses hard on the first (derive/serial_ik6r.py)
        n_alt = min(len(info.get("alternates", [])), int(self.lib.MG_SERIAL_IK_ALL_MAX_ALT))
        self._robot.n_alt = n_alt
        for i in range(n_alt):
            self._robot.coefficients_alt[i] = ffi.cast("mg_ik6r_coefficients_fn",
                                                       model.fnptr(f"ik6r_coefficients_alt{i + 1}"))
            self._robot.last_joint_alt[i] = ffi.cast("mg_ik6r_last_joint_fn", model.fnptr(f"ik6r_last_joint_alt{i + 1}"))
            if self._robot.fk_pose_jacobian_cs != ffi.NULL:
                self._robot.last_joint_cs_alt[i] = ffi.cast("mg_ik6r_last_joint_cs_fn",
                                                            model.fnptr(f"ik6r_last_joint_cs_alt{i + 1}"))
        self._work = np.zeros(int(self.lib.MG_SERIAL_IK_ALL_WORK_DOUBLES))
        self._res = ffi.new("mg_serial_ik_all_result *")

    @staticmethod
    def _convert(res, seconds) -> AllResult:
        n = int(res.count)
        sol = res.solutions
        q = np.array([[sol[k].q[i] for i in range(6)] for k in range(n)]).reshape(n, 6)
        return AllResult(q, np.array([sol[k].position_error for k in range(n)]),
                         np.array([sol[k].orientation_error for k in range(n)]),
                         np.array([bool(sol[k].within_limits) for k in range(n)], dtype=bool),
                         [name for bit, name in FLAGS.items() if res.flags & bit], int(res.degree),
                         int(res.real_roots), seconds, int(res.status), int(res.fallback), int(res.certified))

    def _seed(self, seed_q):
        if seed_q is None:
            return native.ffi.NULL, None
        s = np.ascontiguousarray(np.asarray(seed_q, dtype=float).reshape(6))
        if not np.all(np.isfinite(s)):
            raise ValueError("seed_q: six finite joint angles")
        return _ptr(s), s

    def solve(self, pose, seed_q=None) -> AllResult:
        """All solutions of one (4, 4) pose, sorted by distance to ``seed_q`` (default zeros)."""
        T = np.ascontiguousarray(np.asarray(pose, dtype=float).reshape(16))
        sp, keep = self._seed(seed_q)
        t0 = time.perf_counter()
        status = self.lib.mg_serial_ik_all_solve(self._robot, _ptr(T), sp, _ptr(self._work), self._res)
        seconds = time.perf_counter() - t0
        if status == self.lib.MG_E_ARGUMENT:
            raise ValueError("invalid pose: must be finite and rigid (orthonormal rotation, last row 0 0 0 1)")
        if status != self.lib.MG_OK:
            raise RuntimeError(f"all-solutions IK failed: {native.ffi.string(self.lib.mg_status_text(status)).decode()}")
        return self._convert(self._res, seconds)

    def solve_batch(self, poses, seed_q=None) -> tuple[list[AllResult], float]:
        """(N, 4, 4) poses looped in C; returns (results, total seconds of the C loop)."""
        T = np.ascontiguousarray(np.asarray(poses, dtype=float))
        if T.ndim != 3 or T.shape[1:] != (4, 4):
            raise ValueError(f"poses: expected (N, 4, 4), got {T.shape}")
        count = T.shape[0]
        stride, seeds = 0, None
        if seed_q is not None:
            seeds = np.ascontiguousarray(np.asarray(seed_q, dtype=float))
            stride = 6 if seeds.ndim == 2 else 0
            if seeds.size != (count * 6 if stride else 6):
                raise ValueError("seed_q: (6,) or (N, 6)")
        res = native.ffi.new("mg_serial_ik_all_result[]", max(count, 1))
        t0 = time.perf_counter()
        self.lib.mg_serial_ik_all_solve_batch(self._robot, count, _ptr(T),
                                              _ptr(seeds) if seeds is not None else native.ffi.NULL, stride,
                                              _ptr(self._work), res)
        seconds = time.perf_counter() - t0
        return [self._convert(res[k], seconds / max(count, 1)) for k in range(count)], seconds


def reach_bound(model) -> float:
    """An upper bound of |tool position| over every configuration: the sum of the translation lengths of the link
    transforms and the tool (rotations keep lengths: |t1 + R1 t2 + ...| <= |t1| + |t2| + ...). Each length must be
    the same at two other configurations (a revolute joint's rotation on either side of a constant transform);
    0.0 (no bound) otherwise. Poses farther are out of reach without solving (where the elimination is badly
    conditioned: N's condition grows like the distance to the fourth power)."""
    try:
        lengths = []
        for q in (np.zeros(6), np.linspace(0.7, -1.9, 6), np.linspace(-2.3, 2.9, 6)):
            T, norms = np.eye(4), []
            for i in range(6):
                L = np.asarray(getattr(model, f"link_transform_{i + 1}")(q[i]), dtype=float).reshape(4, 4)
                norms.append(np.linalg.norm(L[:3, 3]))
                T = T @ L
            F = np.asarray(model.fk_pose(q), dtype=float).reshape(4, 4)
            norms.append(np.linalg.norm((np.linalg.inv(T) @ F)[:3, 3]))
            lengths.append(norms)
    except (AttributeError, ValueError, np.linalg.LinAlgError):
        return 0.0
    lengths = np.asarray(lengths)
    if not np.all(np.isfinite(lengths)) or np.ptp(lengths, axis=0).max() > 1e-9 * (1.0 + lengths.max()):
        return 0.0
    return float(lengths[0].sum() * (1.0 + 1e-9))


def singular_configurations(m, count, seed):
    """``count`` configurations with det J = 0: q2 or q3 (alternately) of a seeded random configuration bisected
    onto a sign change of det J, to double precision (shoulder and elbow singularities; isolated ones are folds of
    the IK map, where two solutions meet): the hard poses of tests/test_ik_all.py and bench/bench_ik_all.py. At
    most 100 count tries."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(100 * count):     # fewer when det J seldom changes sign along q2, q3 (never a hang)
        if len(out) == count:
            break
        q = rng.uniform(-np.pi, np.pi, 6)
        j = 1 + len(out) % 2

        def det(x):
            p = q.copy()
            p[j] = x
            return np.linalg.det(np.asarray(m.jacobian_geometric(p)).reshape(6, 6))
        xs = np.linspace(-np.pi, np.pi, 73)
        ds = [det(x) for x in xs]
        k = next((i for i in range(72) if ds[i] * ds[i + 1] < 0), None)
        if k is None:
            continue
        a, b = xs[k], xs[k + 1]
        for _ in range(60):
            c = 0.5 * (a + b)
            a, b = (a, c) if det(a) * det(c) <= 0 else (c, b)
        q[j] = 0.5 * (a + b)
        out.append(q)
    return out


# ---- figures (house style of runtime/plots.py) -------------------------------------------------------------------
def _frames(model, q):
    """Joint-frame origins of the arm at q (link transforms), then the tool origin."""
    T = np.eye(4)
    pts = [T[:3, 3].copy()]
    for i in range(6):
        T = T @ getattr(model, f"link_transform_{i + 1}")(q[i])
        pts.append(T[:3, 3].copy())
    pts.append(np.asarray(model.fk_pose(q))[:3, 3])
    return np.array(pts)


def plot_solutions(model, result: AllResult, pose, path, title=None):
    """Every solution of one pose drawn as an arm configuration (one colour each), the target frame in black."""
    from ..plots import plt, save
    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    cmap = plt.get_cmap("tab20")
    allp = []
    for k in range(result.count):
        P = _frames(model, result.q[k])
        allp.append(P)
        ax.plot(P[:, 0], P[:, 1], P[:, 2], "-o", color=cmap(k % 20), lw=2, ms=3,
                label=f"{k + 1}: q = {np.round(result.q[k], 2).tolist()}" + ("" if result.within_limits[k]
                                                                             else " (outside limits)"))
    T = np.asarray(pose)
    P = np.vstack(allp) if allp else T[None, :3, 3]
    span = np.ptp(P, axis=0).max() or 1.0
    for j, c in enumerate(("tab:red", "tab:green", "tab:blue")):
        ax.quiver(*T[:3, 3], *(0.15 * span * T[:3, j]), color=c, lw=2)
    unit = model.manifest["units"].get("length", "")
    ax.set_xlabel(f"x [{unit}]"), ax.set_ylabel(f"y [{unit}]"), ax.set_zlabel(f"z [{unit}]")
    c, r = (P.max(axis=0) + P.min(axis=0)) / 2, span * 0.55
    ax.set_xlim(c[0] - r, c[0] + r), ax.set_ylim(c[1] - r, c[1] + r), ax.set_zlim(c[2] - r, c[2] + r)
    ax.set_title(title or f"{model.name}: all {result.count} IK solutions of one pose (target frame at the tip)")
    ax.legend(loc="upper left", fontsize=6)
    return save(fig, path)


def plot_counts(model, counts, path, title=None):
    """Histogram of the number of real solutions over poses."""
    from ..plots import plt, save
    counts = np.asarray(counts, dtype=int)
    dist = np.bincount(counts, minlength=17)
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.bar(np.arange(len(dist)), dist / max(len(counts), 1), color="tab:blue")
    ax.set_xlabel("distinct real IK solutions of a pose")
    ax.set_ylabel("fraction of poses")
    ax.set_xticks(np.arange(0, len(dist), 2))
    ax.set_title(title or f"{model.name}: solutions per pose over {len(counts)} random reachable poses")
    return save(fig, path)
