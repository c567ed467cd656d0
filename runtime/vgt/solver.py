"""Every inverse-kinematics solution of the triple-octahedron VGT (Xu et al. 2001), numerically stable.

The paper eliminates to one polynomial of degree 128 in y3 = tan(theta3/2).  Expanding that polynomial
in double precision would be hopeless, so the elimination stops one step earlier:

1. the generated C gives the k_ij of eqs (4) for the pose, then the coefficient arrays of the 4x4
   Sylvester determinants (11)-(14) and the entries of the Bezout-Cayley matrix (16);
2. det (16) = p(y1, y3), degree 16 x 16, is interpolated exactly from its values on roots of unity
   (an orthogonal transform, so no conditioning is lost);
3. the Sylvester matrix (18) of p and q (eq. 12) in y1 is a 20x20 matrix polynomial in y3 whose rows
   have degrees 16 (4 rows) and 4 (16 rows).  Its determinant has degree sum = 128, and a
   column-degree companion linearisation of the transpose gives a 128x128 eigenvalue problem whose
   eigenvalues are the 128 roots y3 (counted with multiplicity) without ever forming the polynomial;
4. each y3 is back-substituted through the chain of quadratics of (4) (x1 and x3 from y3, then y1,
   x2, y2), which recovers *every* solution sharing a y3 (a repeated root of the eliminant), and all
   candidates are polished by Newton on (4) and then, for real ones, on the original distances (3).

Method "c" (the default) does steps 3-4 in runtime C without LAPACK: Ehrlich-Aberth on det (18) through
Res(q, p) = lc(q)^16 prod p(beta) and the whole recovery in one call (runtime/c/vgt_offload.c); "fast"
takes the eigenvalues from LAPACK and the C kernels for step 4; "reference" is NumPy throughout.

The package: half_angle.py (offsets, the Moebius change of variable), matrix_polynomial.py (det by
interpolation, (18), its companion, Aberth/deflation in NumPy), dedup.py (telling solutions apart),
reference_numpy.py (the NumPy kernels), offload.py (the C kernels), controller.py (the C per-cycle
code: tracking step, FK), tracking.py (branch-point reports), degenerate.py (self-motions), this module
(the solver).

Half-angles at infinity (an angle of pi) are avoided by solving in rotated half-angles
tan((angle - alpha)/2) with fixed generic offsets alpha (a real Moebius change of variable that keeps
the biquadratic form); the paper's own x, y are reported as None when they are infinite.
"""
from __future__ import annotations

import math
import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from .dedup import (_distinct, _distinct_unit, _distinct_z, _near, _new_rows, _unclaimed,  # noqa: F401
                    _values_and_counts)
from .half_angle import OFFSETS, PAIRS, PREVIOUS_OFFSETS, _moebius, half_angles, rotate_k  # noqa: F401
from .matrix_polynomial import (companion_roots, deflated_newton, det_bivariate, refine_roots,  # noqa: F401
                                sylvester_18)
from .offload import Kernels, WarmStep, state_of  # noqa: F401
from .reference_numpy import (NumpyKernels, back_substitute, newton_biquadratic,  # noqa: F401
                              reciprocal_condition, relative_residual)
from .controller import Native  # noqa: F401

NAME = "xu2001_triple_octahedron"


class PoseWarning(UserWarning):
    pass


def single_thread_blas() -> None:
    """Run OpenBLAS on one thread: for the 128x128 eigenproblem threads cost 5-10x more than they
    give (measured on 2 cores).  Best effort: finds the OpenBLAS that numpy/scipy loaded (Linux)."""
    import ctypes
    try:
        libs = {line.split()[-1] for line in open("/proc/self/maps") if "openblas" in line.lower()}
    except OSError:
        return
    for path in libs:
        lib = ctypes.CDLL(path)
        for name in ("scipy_openblas_set_num_threads64_", "scipy_openblas_set_num_threads",
                     "openblas_set_num_threads"):
            fn = getattr(lib, name, None)
            if fn is not None:
                fn(1)
                break


_PREDICTORS = {0: "none", 2: "secant", 3: "parabola"}   # mg_vgt_warm_report.predicted
# the note of a real solution with zero-length actuators, by the bit mask of those actuators (0: none)
_ZERO_LENGTH_NOTES = [""] + [
    "actuator(s) " + ", ".join(f"l{t + 1}" for t in range(6) if code >> t & 1) +
    " of zero length (a middle triangle collapsed to a point)" for code in range(1, 64)]


def nearest_pose(T) -> tuple[np.ndarray, float]:
    """The pose with the rotation nearest (Frobenius, via SVD) to T's 3x3 block; and that distance."""
    T = np.asarray(T, dtype=float).reshape(4, 4)
    R0 = T[:3, :3]
    (a, b, c, _), (d, e, f, _), (g, h, i, _) = T[:3].tolist()
    # R0^T R0 - I entry by entry in floats (a warm step's budget is a few hundred microseconds)
    if (max(abs(a * a + d * d + g * g - 1), abs(b * b + e * e + h * h - 1), abs(c * c + f * f + i * i - 1),
            abs(a * b + d * e + g * h), abs(a * c + d * f + g * i), abs(b * c + e * f + h * i)) < 1e-15
            and a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g) > 0):
        out = T.copy()                      # a rotation already (to rounding): no SVD
        out[3] = (0.0, 0.0, 0.0, 1.0)
        return out, 0.0
    U, _, Vt = np.linalg.svd(R0)
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt))])
    R = U @ D @ Vt
    out = T.copy()
    out[:3, :3] = R
    out[3] = [0, 0, 0, 1]
    return out, float(np.linalg.norm(R - T[:3, :3]))


@dataclass(slots=True)
class Solution:
    angles: np.ndarray          # psi1..3, theta1..3 [rad], complex for complex solutions
    residual: float             # max_i ||Q - P| - m_i| [model length units] (real solutions)
    multiplicity: int = 1
    lengths: np.ndarray | None = None
    feasible: bool = True
    note: str = ""

    @property
    def is_real(self) -> bool:
        return self.angles.dtype.kind != "c"


class LazyList(Sequence):
    """A list built on first use (len known before): the warm step's Result.solutions and Result.real, so a
    step along a trajectory makes no Solution objects nobody reads.  Behaves as the list (len, indexing,
    slicing, iteration, ==, +)."""

    __slots__ = ("_n", "_build", "_list")

    def __init__(self, n, build):
        self._n, self._build, self._list = n, build, None

    def _built(self) -> list:
        if self._list is None:
            self._list, self._build = self._build(), None
        return self._list

    def __len__(self):
        return self._n

    def __getitem__(self, i):
        return self._built()[i]

    def __iter__(self):
        return iter(self._built())

    def __eq__(self, other):
        return list(self) == list(other) if isinstance(other, (list, tuple, Sequence)) else NotImplemented

    def __add__(self, other):
        return list(self) + list(other)

    def __radd__(self, other):
        return list(other) + list(self)

    def __repr__(self):
        return repr(self._built())


class _WarmLists:
    """The Solution lists of one warm step from its arrays (mg_vgt_warm_step's state, real rows, info)."""

    __slots__ = ("z", "offsets", "kernels", "buf", "info", "real")

    def __init__(self, z, offsets, kernels, buf, info):
        self.z, self.offsets, self.kernels, self.buf, self.info, self.real = z, offsets, kernels, buf, info, None

    def build_real(self) -> list:
        if self.real is None:
            b = self.buf
            self.real = [Solution(a, r, 1, L, not code, _ZERO_LENGTH_NOTES[code]) for a, r, L, code in
                         zip(list(b[:, :6]), b[:, 12].tolist(), list(b[:, 6:12]), self.info[:, 1].tolist())]
        return self.real

    def build_all(self) -> list:
        angles, _ = self.kernels.angles(self.z, self.offsets)
        nan = float("nan")
        out = [Solution(a, nan) for a in angles]
        for i, s in zip(self.info[:, 0].tolist(), self.build_real()):
            out[i] = s
        return out


SINGULAR_NOTE = 1e-5    # sigma_min / sigma_max of the Jacobian of (3) below which a real solution is noted singular


_HASH = np.exp(1j * np.arange(1, 7)) / 6.0   # fixed weights: a scalar per solution for the close-pair search


def _close_pairs(A: np.ndarray, near: float) -> list[tuple[int, int]]:
    """Pairs (i, j), i < j, of rows of A (angles, rad) within ``near`` of each other in every angle (wrapped). A
    scalar per row first, sum_k w_k exp(i A_k) (|w_k| = 1/6: rows that close differ by at most ``near`` in it), so
    that a generic pose costs one n x n complex difference, not n x n x 6."""
    if len(A) < 2:
        return []
    h = np.exp(1j * A) @ _HASH
    if np.all(np.diff(np.sort(h.real)) > near):     # no two within near even in Re h: the usual case
        return []
    cand = np.argwhere(np.triu(np.abs(h[:, None] - h[None, :]) <= near, 1))
    return [(int(i), int(j)) for i, j in cand
            if np.max(np.abs((A[i] - A[j] + np.pi) % (2 * np.pi) - np.pi)) < near]


def _merge_coincident_real(sols: list, real: list, same, near: float = 1e-4) -> tuple[list, list]:
    """At a singular pose (a fold of the forward kinematics: two assemblies meet, the Jacobian of (3) singular)
    two solutions that are distinct as complex rows (a conjugate pair about to turn real, or two real ones about
    to meet) polish onto one real solution of (3), and Newton along the Jacobian's near-null direction leaves
    their polished points up to ~1e-6 apart: one double solution listed twice. Real solutions within ``near`` rad
    whose midpoint solves (3) too (``same``) are one, of the summed multiplicity, noted; two distinct solutions
    that close are near a fold, and their midpoint is not a solution."""
    if len(real) < 2:
        return sols, real
    A = np.array([s_.angles for s_ in real], dtype=float)
    drop: set[int] = set()
    for i, j in _close_pairs(A, near):
        if i not in drop and j not in drop and same(A[i], A[j]):
            drop.add(j)
            real[i].multiplicity += real[j].multiplicity
    if not drop:
        return sols, real
    for k, s_ in enumerate(real):
        if k not in drop and s_.multiplicity > 1:
            note = (f"a multiple solution (multiplicity {s_.multiplicity}): a singular pose, where assemblies "
                    f"meet (singular Jacobian of (3))")
            s_.note = f"{s_.note}; {note}" if s_.note else note
    gone = {id(real[j]) for j in drop}
    return [s_ for s_ in sols if id(s_) not in gone], [s_ for k, s_ in enumerate(real) if k not in drop]


@dataclass
class Result:
    pose: np.ndarray
    complex_count: int
    solutions: list             # every distinct solution (complex ones included)
    real: list                  # the real ones, sorted
    seconds: float
    rotation_correction: float
    stats: dict = field(default_factory=dict)
    degenerate: bool = False    # a positive-dimensional solution set (self-motion): see message
    message: str = ""           # what is unusual about this pose ("" for a generic one)
    _real_rows: np.ndarray | None = field(default=None, repr=False, compare=False)   # warm step: (n, 13)

    # the real solutions as arrays, in the order of real (a warm step has them so; else stacked)
    @property
    def real_angles(self) -> np.ndarray:
        """(n, 6) psi1..3, theta1..3 [rad] of the real solutions."""
        if self._real_rows is not None:
            return self._real_rows[:, :6]
        return np.array([s.angles for s in self.real], dtype=float).reshape(-1, 6)

    @property
    def real_lengths(self) -> np.ndarray:
        """(n, 6) actuator lengths l1..l6 of the real solutions."""
        if self._real_rows is not None:
            return self._real_rows[:, 6:12]
        return np.array([s.lengths for s in self.real], dtype=float).reshape(-1, 6)

    @property
    def real_residuals(self) -> np.ndarray:
        """(n,) residual of (3) of each real solution [model length units]."""
        if self._real_rows is not None:
            return self._real_rows[:, 12]
        return np.array([s.residual for s in self.real], dtype=float)


class Solver:
    """All inverse-kinematics solutions for one compiled model (generated functions from runtime.load).

    method "fast" (default): the numeric kernels in C (runtime/c/vgt_offload.c: back-substitution, Newton on (4),
    Newton on det (18) with deflation), the eigenvalues from QZ on the unexpanded pencil (accurate
    enough that no root refinement is needed before back-substitution), the root refinement and
    deflation only when the first pass leaves roots unexplained.  method "reference": the NumPy
    implementation of the same steps, with Aberth refinement of every root first (the original path,
    kept as the benchmark's baseline and as a cross-check in the tests).  offsets: the half-angle
    offsets (default OFFSETS; PREVIOUS_OFFSETS with method "reference" is the path before the C
    kernels exactly)."""

    METHODS = ("c", "fast", "reference")

    def __init__(self, model=NAME, method: str = "c", offsets=None):
        from .. import load
        if method not in self.METHODS:
            raise ValueError(f"method must be one of {self.METHODS}, got {method!r}")
        self.m = load(model) if isinstance(model, (str, bytes)) or hasattr(model, "__fspath__") else model
        if self.m.manifest["kind"] != "vgt":
            raise ValueError(f"{self.m.name} is a {self.m.manifest['kind']} model, not a vgt")
        single_thread_blas()
        self.method = method
        self.offsets = np.array(OFFSETS if offsets is None else offsets, dtype=float).reshape(6)
        self.k = NumpyKernels() if method == "reference" else Kernels()
        self._seed = None                   # roots y3 of the model's own pose: the "c" method's starts
        self._seed_z = None                 # (rotated k, the 128 solutions) there: the homotopy's start
        self.homotopy = True                # "c": cold solves by the homotopy from _seed_z (else the eliminant)
        self.max_sweeps = 30                # Ehrlich-Aberth sweeps of the "c" method
        self.check_degenerate = True        # multistart Newton on (3) when the count is not 128
        self.nat = None                     # runtime/c/vgt_track.c (Newton on (3) of the real solutions)
        self.fused = True                   # "c", warm from a Result: the whole step in one C call (_warm_step)
        self._ws = None                     # its WarmStep, made on first use
        meta = self.m.metadata
        self.links = np.array(meta["middle_links"])
        self.scale = float(max(self.links.max(), max(h["radius"] for h in meta["hinges"].values())))

    # --- the elimination -------------------------------------------------------------------------
    def eliminant_matrix(self, kr: np.ndarray) -> np.ndarray:
        """Eq (18) as coefficient matrices of y3^j (17 x 20 x 20), from the rotated k_ij."""
        return sylvester_18(*self.eliminant_pq(kr))

    def eliminant_pq(self, kr: np.ndarray):
        """p(y1, y3) = det (16) (17 x 17) and q (12) (5 x 5), coefficients of y1^i y3^j, each scaled to
        max |coefficient| = 1: (18) is their Sylvester matrix in y1."""
        m = self.m
        # normalise each equation: the eliminant's roots do not change, the numbers stay O(1)
        kr = kr / np.abs(kr).max(axis=1, keepdims=True)
        q = m.sylvester_x1(kr)                          # eq (12): y1^i y3^j
        r13 = m.sylvester_x3(kr)                        # eq (13): y2^i y3^j
        r14 = m.sylvester_x2(kr)                        # eq (14): y2^i y1^j
        entries = m.bezout_y2(r13 / np.abs(r13).max(), r14 / np.abs(r14).max()).reshape(4, 4, 5, 5)
        p = det_bivariate(entries, 16)                  # eq (17): det (16), y1^i y3^j
        p /= np.abs(p).max()
        q = q / np.abs(q).max()
        return p, q

    def eliminant_roots(self, kr: np.ndarray):
        """The 128 roots y3 (rotated) of det (18), with multiplicity, as eigenvalues; and (18) itself."""
        M = self.eliminant_matrix(kr)
        return companion_roots(M, [16] * 4 + [4] * 16, self._rcond()), M

    def _rcond(self):
        # the standard eigenproblem on H^-1 (...) loses about cond(H) * eps (more near multiple roots);
        # fast: QZ on the pencil once cond(H) > 1e8; reference: as before, QZ only when H is singular
        return 1e-10 if self.method == "reference" else 1e-8

    # --- everything --------------------------------------------------------------------------------
    def seed_roots(self) -> np.ndarray:
        """The 128 roots y3 of det (18) at the model's own pose, from a circle, and the 128 solutions there
        (computed once per Solver): the start points of the "c" method at any other pose (warm=None): the
        solutions start the homotopy, the roots the eliminant's Ehrlich-Aberth (its fallback)."""
        if self._seed is None:
            pose, _ = nearest_pose(np.array(self.m.metadata["pose"], dtype=float).reshape(4, 4))
            kr = rotate_k(self.m.biquadratic_coefficients(pose), self.offsets)
            p, q = self.eliminant_pq(kr)
            circle = np.exp(1j * (2 * np.pi * np.arange(128) / 128 + 0.4))
            self._seed, _, _ = self.k.eliminant_roots(p, q, circle, 300)
            z, _ = self.k.recover_all(kr, self._seed)
            if len(z) == 128:
                self._seed_z = (kr, z)
        return self._seed

    def solve(self, T, warm=None) -> Result:
        """Every solution at pose T.  Result.seconds: wall time of this call (pose projection included,
        loading and compiling the model not, nor the one-time seed_roots()).  warm (method "c"): a Result of a
        nearby pose (its 128 solutions are continued by Newton on (4), from the secant through the two poses
        before when the Result has one; if a path fails or two meet, the homotopy from that pose; should that
        lose paths, its roots y3 start the eliminant's roots), or 128 roots y3 (start of the eliminant's
        roots).  Cold (warm None): the homotopy from the model pose's solutions (seed_roots()), the
        eliminant from the seed roots when that loses paths.  A continued warm step is one C call
        (mg_vgt_warm_step; fused = False: the separate kernels), predicting from up to three previous poses;
        its Result holds arrays (stats z, kr; real_angles, real_lengths, real_residuals) and builds the
        Solution objects of solutions and real on first use (LazyList)."""
        if self.method == "c" and warm is None:
            self.seed_roots()
        if self.method == "c" and warm is not None and self._ws is None and self.fused:
            self._ws = WarmStep(self.m, self.offsets, self.scale)     # one-time, as seed_roots()
        t0 = time.perf_counter()
        T = np.asarray(T, dtype=float).reshape(4, 4)
        if not all(map(math.isfinite, T.ravel().tolist())):
            raise ValueError("the pose has a non-finite entry")
        pose, corr = nearest_pose(T)
        if corr > 1e-12:
            warnings.warn(f"the pose's rotation part is not a rotation (distance {corr:.3g} in Frobenius "
                          f"norm to the nearest one, used instead)", PoseWarning, stacklevel=2)
        stats: dict = {}
        found = None
        warm_c = self.method == "c" and isinstance(warm, Result) and len(warm.stats.get("z", ())) == 128
        if warm_c and self.fused and warm.stats.get("kr") is not None:
            res, kr = self._warm_step(pose, corr, warm, t0, stats)
            if res is not None:
                return res
            continued = False                   # the C step's continuation failed: on to the homotopy
        else:
            kr = rotate_k(self.m.biquadratic_coefficients(pose), self.offsets)
            continued = None
        if warm_c:
            z1, kr0 = warm.stats["z"], warm.stats.get("kr")
            found, ok = None, False
            tc = time.perf_counter()
            before = warm.stats.get("before")
            if continued is False:
                pass
            elif before is not None and kr0 is not None:
                # predictor: the secant through the two previous poses' solutions, scaled by how far the
                # k_ij moved along it (a trajectory's next pose is mostly its last step again)
                kb, zb = before
                d = kr0 - kb
                dd = float(np.vdot(d, d))
                a = float(np.vdot(d, kr - kr0)) / dd if dd > 0 else 0.0
                if 0.0 < a < 4.0:
                    found, ok = self.k.continue_all(kr, z1 + a * (z1 - zb))
            if not ok and continued is None:
                found, ok = self.k.continue_all(kr, z1)     # the 128 paths, one Newton each
            stats["continue_s"] = stats.get("continue_s", 0.0) + time.perf_counter() - tc
            if ok:
                stats["start"] = "continued"
                if kr0 is not None:
                    stats["before"] = (kr0, z1)
            elif kr0 is not None:
                # a path failed or two met: the homotopy from the previous pose (short paths)
                found, stats["homotopy"] = self.k.homotopy(kr0, z1, kr)
                ok = len(found) == 128
                stats["start"] = "homotopy"
                if ok:
                    stats["before"] = (kr0, z1)       # row for row: no path was dropped
            if ok:
                t1 = t2 = time.perf_counter()
                y3 = found[:, 5]                 # the roots of the eliminant, from the solutions
                stats["roots"] = y3
                finite = np.isfinite(y3)
                t3 = time.perf_counter()
            else:
                found = None
        elif self.method == "c" and warm is None and self.homotopy and self._seed_z is not None:
            # cold: the parameter homotopy from the model pose's 128 solutions (no eliminant)
            t1 = time.perf_counter()
            found, stats["homotopy"] = self.k.homotopy(*self._seed_z, kr)
            t2 = time.perf_counter()
            if len(found) == 128:
                stats["start"] = "homotopy"
                y3 = found[:, 5]
                stats["roots"] = y3
                finite = np.isfinite(y3)
                t3 = t2
            else:
                found = None                     # not generic (or paths lost): the eliminant
        if found is not None:
            pass
        elif self.method == "c":
            p, q = self.eliminant_pq(kr)
            t1 = time.perf_counter()
            if warm is not None:
                starts = warm.stats["roots"] if isinstance(warm, Result) else np.asarray(warm, complex)
                stats["start"] = "warm"
            else:
                starts = self.seed_roots()
                stats["start"] = "seed"
            y3, conv, stats["aberth"] = self.k.eliminant_roots(p, q, starts, self.max_sweeps)
            t2 = time.perf_counter()
            found, stats["recovery_c"] = self.k.recover_all(kr, y3)
            if len(found) < y3.size and not stats["recovery_c"]["overflow"]:
                # roots missed: a second, tighter Ehrlich-Aberth round from these roots, and recovery again
                y3b, _, stats["aberth_2"] = self.k.eliminant_roots(p, q, y3, 100, 1e-13)
                more, _ = self.k.recover_all(kr, y3b)
                merged = np.concatenate([found, more])
                found = merged[_distinct_z(merged, 1e-7)]
                y3 = y3b
            if len(found) < y3.size:            # what the C pass missed: the full recovery from its roots
                stats["fallback"] = True
                more = self._recover(kr, y3, y3, sylvester_18(p, q), stats)
                merged = np.concatenate([found, more])
                found = merged[_distinct_z(merged, 1e-7)]
            stats["roots"] = y3
            finite = np.isfinite(y3)
            t3 = time.perf_counter()
        else:
            M = self.eliminant_matrix(kr)
            t1 = time.perf_counter()
            y3 = companion_roots(M, [16] * 4 + [4] * 16, self._rcond(), stats)
            t2 = time.perf_counter()
            finite = np.isfinite(y3)
            raw = y3[finite]
            start = self.k.refine_roots(M, raw) if self.method == "reference" else raw
            found = self._recover(kr, start, raw, M, stats)
            t3 = time.perf_counter()
        sols, real = self._solutions(kr, pose, found, y3, distinct=stats.get("start") in ("continued", "homotopy"))
        sorted_real = real if self.method == "c" else None   # _finish (c) gives them sorted
        if len(found) == 128 and len(sols) == 128:
            stats["z"] = found                  # for a warm start of the next pose (solve(T, warm=result))
            stats["kr"] = kr
        degenerate, message = False, ""
        # 128 distinct solutions prove the list complete (the Bezout bound).  Anything else (fewer; more,
        # i.e. rounding noise of an eliminant that vanishes identically; roots that never converge) is
        # checked without the eliminant: multistart Newton on (3) and a self-motion test.
        suspect = (len(sols) != 128 or stats.get("recovery_c", {}).get("overflow", 0) > 0)
        if suspect and self.check_degenerate:
            from . import degenerate as dg
            a = dg.analyse(self.m, pose, np.array([s.angles for s in real]).reshape(-1, 6), scale=self.scale)
            stats["multistart"] = {"starts": a["starts"], "isolated": len(a["isolated"][0]),
                                   "singular": len(a["singular"][0]), "curves": len(a["curves"])}
            known = np.array([s.angles for s in real]).reshape(-1, 6)
            extra = []
            if a["curves"]:
                degenerate = True
                real = []
                for pts, res in a["curves"]:
                    extra += self._verified(pose, pts, res, "on a self-motion (the truss moves with the actuators locked)")
                pts, res = a["isolated"]
                extra += self._verified(pose, pts, res, "")
                pts, res = a["singular"]
                extra += self._verified(pose, pts, res, "singular Jacobian of (3)")
                extra = extra[:128]
                ncurve = len(a["curves"])
                message = (f"degenerate pose: the solutions of eqs (3) include {ncurve} one-parameter self-motion(s) "
                           f"(a positive-dimensional solution set: the truss can move with all six actuators "
                           f"locked, and the 128-solution count does not apply); real_solutions holds "
                           f"configurations sampled along it and the isolated ones found by multistart Newton")
                sols = extra
            else:
                same = self._same_solution(pose)
                for pts, res, singular in (a["isolated"] + (False,), a["singular"] + (True,)):
                    # not one found already: farther than 1e-6, and near one (1e-4) only if not the same solution
                    # (a singular one, or the midpoint solving (3): Newton's points scatter along a near-null
                    # direction at a multiple solution)
                    new = []
                    for i in range(len(pts)):
                        d = (np.max(np.abs((pts[i] - known + np.pi) % (2 * np.pi) - np.pi), axis=1) if known.size
                             else np.array([np.inf]))
                        close = np.flatnonzero(d < 1e-4)
                        if d.min() > 1e-6 and not (close.size and (singular or any(same(known[k], pts[i])
                                                                                    for k in close))):
                            new.append(i)
                    extra += self._verified(pose, pts[new], res[new], "found by multistart Newton on (3)")
                if len(sols) > 128:
                    sols = [s for s in sols if s.is_real]
                    message = ("the eliminant is numerically singular at this pose (more than 128 apparent "
                               "solutions); only verified real solutions are listed")
                elif len(sols) < 128:
                    message = (f"{len(sols)} distinct solutions (fewer than 128: some are multiple, or the "
                               f"list is incomplete); real solutions cross-checked by multistart Newton on (3)")
                sols = sols + extra
            real = real + extra
        if real and not degenerate:
            message = self._note_singular(pose, real, message)
        t4 = time.perf_counter()
        if real and sorted_real is not real:    # sorted by the angles rounded to 1e-9 (stable, lexicographic)
            order = np.lexsort(np.round(np.array([s.angles for s in real]), 9).T[::-1])
            real = [real[i] for i in order.tolist()]
        # complex_count: roots of the eliminant det (18), i.e. solutions counted with multiplicity,
        # those at infinity included (infinite eigenvalues)
        msum = len(sols) if len(sols) == 128 else sum(s.multiplicity for s in sols)   # 128: all simple
        stats.update({"finite_eigenvalues": int(finite.sum()), "distinct": len(sols),
                      "multiplicity_sum": msum, "method": self.method,
                      "stages_s": {"elimination": t1 - t0, "roots": t2 - t1, "recovery": t3 - t2,
                                   "real_polish": t4 - t3}})
        seconds = time.perf_counter() - t0
        return Result(pose, None if degenerate else int(y3.size), sols, real, seconds, corr, stats=stats,
                      degenerate=degenerate, message=message)

    def _warm_step(self, pose, corr, warm, t0, stats):
        """solve() warm from a Result in one C call (mg_vgt_warm_step: k_ij, continuation with a predictor
        from the previous poses, the real solutions polished on (3) and sorted): (Result, rotated k), or (None,
        rotated k) when a path failed or two met.  The result holds arrays (z, the real rows: real_angles, ...);
        its Solution objects are built on first use of solutions or real."""
        ws = warm.stats
        prev = ws.get("state")
        if prev is None:
            prev = state_of(ws["kr"], ws["z"])
        before = ws.get("before_state")
        if before is None and ws.get("before") is not None:
            before = state_of(*ws["before"])
        tc = time.perf_counter()
        before2 = ws.get("before2_state") if before is not None else None
        st, state, buf, info, rep = self._ws(pose, prev, before, before2)
        t2 = time.perf_counter()
        stats["continue_s"] = t2 - tc
        kr = state[:54].reshape(6, 9)
        if st != 0:
            if st != 5:                          # MG_E_NOT_CONVERGED is the only expected failure
                raise RuntimeError(f"mg_vgt_warm_step failed with status {st}")
            return None, kr.copy()
        z = state[54:].view(complex).reshape(128, 6)
        nr = rep.real
        lists = _WarmLists(z, self.offsets, self.k, buf[:nr], info[:nr])
        t4 = time.perf_counter()
        stats.update({"start": "continued", "predictor": _PREDICTORS[rep.predicted], "near_real": rep.near_real,
                      "before": (ws["kr"], ws["z"]), "before_state": prev, "before2_state": before, "state": state,
                      "z": z, "kr": kr,
                      "roots": z[:, 5], "finite_eigenvalues": rep.finite_y3, "distinct": 128,
                      "multiplicity_sum": 128, "method": self.method,
                      # the C step (k_ij, continuation, real polish) counted as recovery
                      "stages_s": {"elimination": tc - t0, "roots": 0.0, "recovery": t2 - tc,
                                   "real_polish": t4 - t2}})
        return Result(pose, 128, LazyList(128, lists.build_all), LazyList(nr, lists.build_real),
                      time.perf_counter() - t0, corr, stats=stats, _real_rows=buf[:nr]), kr

    def _note_singular(self, pose, real, message):
        """Notes the real solutions at or next to a singular configuration (sigma_min / sigma_max of the Jacobian
        of (3) below SINGULAR_NOTE: a fold of the forward kinematics, where two assemblies meet; at poses bisected
        onto one, 1e-7) and says so in the message; returns the message. On 60 random poses near the paper's the
        smallest ratio of a real solution was 5.6e-4 (median 6.5e-3): a generic pose gets no note. NaN ratios
        (a Jacobian that is not finite) are noted too."""
        A = np.array([s_.angles for s_ in real], dtype=float)
        # only where a fold can be: a multiple solution, or two real ones within 1e-3 rad (the Jacobians of all
        # 28 cost 0.2 ms, a tenth of a cold solve; 1e-3 mm from the fold above, the pair is 3.7e-3 apart and its
        # ratio ~1e-4)
        close = {k for pair in _close_pairs(A, 1e-3) for k in pair}
        check = np.array([k for k, s_ in enumerate(real) if k in close or s_.multiplicity > 1], dtype=int)
        if check.size == 0:
            return message
        _, J = self.m.constraint_residual(np.repeat(pose[None], check.size, axis=0), A[check])
        sv = np.linalg.svd(J, compute_uv=False)
        ratio = np.full(len(A), np.inf)
        ratio[check] = sv[:, -1] / np.maximum(sv[:, 0], 1e-300)
        near = np.flatnonzero(~(ratio >= SINGULAR_NOTE)).tolist()
        for i in near:
            note = (f"at or next to a singular configuration (sigma_min/sigma_max of the Jacobian of (3) "
                    f"{ratio[i]:.1e}: assemblies meet here)")
            real[i].note = f"{real[i].note}; {note}" if real[i].note else note
        if not near:
            return message
        said = (f"singular pose: {len(near)} real solution(s) at or next to a singular configuration (a fold of "
                f"the forward kinematics, where assemblies meet)")
        return f"{message}; {said}" if message else said

    def _same_solution(self, pose):
        """(a, b) -> whether two nearby real solutions of (3) at pose are one: b polished by Newton to 1e-15 of the
        scale (40 steps at most: at a double solution Newton halves the distance a step, where the real polish
        and the multistart stop at 1e-9 anywhere along its near-null valley, 1e-5 to 4e-5 rad from it at a fold)
        ends within 1e-6 rad of a."""
        if self.nat is None:
            self.nat = Native(self.m)

        def same(a, b):
            q, _, resid = self.nat.polish(pose, np.asarray(b, dtype=float)[None], 40, 1e-15 * self.scale)
            return bool(np.max(np.abs((q[0] - a + np.pi) % (2 * np.pi) - np.pi)) < 1e-6)
        return same

    def _verified(self, pose, angles, resid, note):
        """Solutions from real angle rows already verified on (3) (residual given)."""
        out = []
        if len(angles) == 0:
            return out
        lengths = self.m.actuator_lengths(np.asarray(angles, float))
        for a, r, L in zip(angles, resid, lengths):
            s = Solution(np.asarray(a, float).copy(), float(r), lengths=L.copy(), note=note)
            tiny = L < 1e-6 * self.scale
            if tiny.any():
                s.feasible = False
                names = ", ".join(f"l{t + 1}" for t in np.flatnonzero(tiny))
                s.note = (note + "; " if note else "") + \
                    f"actuator(s) {names} of zero length (a middle triangle collapsed to a point)"
            out.append(s)
        return out

    def _recover(self, kr, y3, raw, M, stats):
        """Every distinct solution of (4) in rotated half-angles (rows of 6 complex), from the roots y3
        (refined or raw eigenvalues) and the raw eigenvalues."""
        zz, res = self.k.back_substitute(kr, y3)
        res = np.where(np.isfinite(res), res, np.inf)
        # 1. Each eigenvalue's best chain, polished by Newton on (4).  A simple root gives its
        #    solution at once.  A y3 shared by several solutions is a multiple eigenvalue, known only
        #    to about eps^(1/multiplicity); its chain converges to one of those solutions ...
        #    When even the best chain fits eq. 4 worse than 1e-8, the next three are tried as well.
        order = np.argsort(res, axis=1)[:, :4]
        rs = np.take_along_axis(res, order, axis=1)
        pick = np.isfinite(rs) & ((np.arange(4) == 0) | (rs[:, :1] > 1e-8))
        found = self._with_shared_y3(kr, self._polish(kr, np.take_along_axis(zz, order[..., None], axis=1)[pick]))
        stats["first_pass"] = len(found)
        # 2b. (fast) A simple root within eps^(1/k) of a k-fold one cannot be told apart from it on
        #    det (18) (its value there is rounding noise), but in the six variables of (4) it is
        #    well separated: the chains of each eigenvalue that no found root claims are polished,
        #    the best 8 of each first, then (if roots are still missing) all 32.
        if self.method != "reference" and len(found) < y3.size:
            known, counts = _values_and_counts(found[:, 5])
            free = raw[np.isfinite(raw) & _unclaimed(raw, known, counts)]
            if free.size:
                stats["unclaimed_eigenvalues"] = int(free.size)
                zz1, res1 = self.k.back_substitute(kr, free)
                res1 = np.where(np.isfinite(res1), res1, np.inf)
                order = np.argsort(res1, axis=1)
                for cols in (order[:, :8], order[:, 8:]):
                    if len(found) >= y3.size:
                        break
                    new = self._polish(kr, np.take_along_axis(zz1, cols[..., None], axis=1).reshape(-1, 6))
                    new = new[_new_rows(found, new)]
                    merged = np.concatenate([found, self._with_shared_y3(kr, new)])
                    found = merged[_distinct_z(merged, 1e-7)]
        # 3. A simple root close to a multiple one is disturbed into the cluster, so its solution can
        #    be missed.  Deflating every y3 found so far (with the number of solutions sharing it)
        #    from det (18), Newton from the raw eigenvalues not yet explained converges to the roots
        #    that are still missing.
        #    fast: the first round starts only from the eigenvalues that no found root claims (each
        #    y3 claims as many of its nearest eigenvalues as solutions share it), i.e. about as many
        #    starts as roots are missing; the second round from every eigenvalue not within 1e-6.
        stats["deflation_rounds"] = 0
        for rnd in range(2):
            if len(found) >= y3.size:
                break
            known, counts = _values_and_counts(found[:, 5])
            if rnd == 0 and self.method != "reference":
                starts = raw[np.isfinite(raw) & _unclaimed(raw, known, counts)]
            else:
                starts = raw[np.isfinite(raw) & ~_near(raw, known, 1e-6)]
            if starts.size == 0:
                break
            stats["deflation_rounds"] += 1
            roots = self.k.deflated_newton(M, starts, known, counts)
            roots = roots[np.isfinite(roots) & ~_near(roots, known, 1e-6)]
            if roots.size == 0:
                break
            roots = roots[_distinct_z(roots[:, None], 1e-8)]
            zz2, res2 = self.k.back_substitute(kr, roots)
            res2 = np.where(np.isfinite(res2), res2, np.inf)
            order = np.argsort(res2, axis=1)[:, :4]
            new = self._with_shared_y3(kr, self._polish(kr, np.take_along_axis(zz2, order[..., None], axis=1)
                                                        .reshape(-1, 6)))
            merged = np.concatenate([found, new])
            found = merged[_distinct_z(merged, 1e-7)]
        # 4. Still fewer distinct solutions than roots: every chain within 1e3 of the best of each raw
        #    eigenvalue that no solution explains (slow, but only then).
        if len(found) < y3.size:
            known, _ = _values_and_counts(found[:, 5])
            lost = np.isfinite(raw) & ~_near(raw, known, 1e-6)
            if lost.any():
                stats["all_chains"] = int(lost.sum())
                zz3, res3 = self.k.back_substitute(kr, raw[lost])
                res3 = np.where(np.isfinite(res3), res3, np.inf)
                starts = zz3[np.isfinite(res3) & (res3 <= 1e3 * res3.min(axis=1, keepdims=True))]
                merged = np.concatenate([found, self._with_shared_y3(kr, self._polish(kr, starts))])
                found = merged[_distinct_z(merged, 1e-7)]
        return found

    def _solutions(self, kr, pose, found, y3, distinct=False):
        """(solutions, the real ones) from the rows found (rotated half-angles); distinct: the rows are known
        to be distinct (the C continuation checked), so the de-duplication is skipped."""
        angles, near_real = self.k.angles(found, self.offsets)
        keep = slice(None)
        if not distinct:
            keep = _distinct(angles)
            angles, near_real = angles[keep], near_real[keep]
        sols, real = self._finish(pose, angles, near_real)
        if sols and len(sols) < y3.size:
            rcond = reciprocal_condition(kr, found[keep])
            ys = np.tan((np.array([s.angles[5] for s in sols]) - self.offsets[5]) / 2)
            self._multiplicities(sols, rcond, ys, y3)
        return _merge_coincident_real(sols, real, self._same_solution(pose))

    def _polish(self, kr, z, tol=1e-9):
        """Newton on (4) from the rows of z; the distinct converged rows (relative residual < tol)."""
        z, r = self.k.newton(kr, z, 25)
        z = z[r < tol]
        return z[_distinct_z(z, 1e-7)]

    def _with_shared_y3(self, kr, found):
        """2. ... so back-substitute again at each (now exact) y3 of ``found``: every chain that fits
        there is a solution with that y3, so all solutions of a multiple root are recovered, each once."""
        if len(found) == 0:
            return found
        y3s = found[_distinct_z(found[:, 5:6], 1e-9), 5]
        zz, res = self.k.back_substitute(kr, y3s)
        more = zz[np.isfinite(res) & (res < 1e-6)]
        if self.method != "reference":        # the rows of found are polished already
            merged = np.concatenate([found, self._polish(kr, more)])
            return merged[_distinct_z(merged, 1e-7)]
        return self._polish(kr, np.concatenate([found, more]))

    def _finish(self, pose, angles, near_real):
        """(solutions, the real ones) from distinct angle rows (near_real: the rows within 1e-7 of real): the
        near-real ones polished by Newton on the original distances (3) with the generated Jacobian (method
        c: in C, mg_vgt_polish; else NumPy, batched); residual, lengths, feasibility."""
        if self.method != "c":
            return self._finish_numpy(pose, angles, near_real)
        nan = float("nan")
        sols = [Solution(a, nan) for a in angles]
        real = []
        near_real = np.flatnonzero(near_real)
        if near_real.size:
            if self.nat is None:
                self.nat = Native(self.m)
            r, lengths, resid = self.nat.polish(pose, angles[near_real].real, 6, 1e-13 * self.scale)
            good = np.flatnonzero(np.isfinite(resid) & (resid < 1e-9)).tolist()
            codes = ((lengths < 1e-6 * self.scale) @ (1 << np.arange(6))).tolist()   # zero-length actuators
            resl, rows, lrows, idx = resid.tolist(), list(r), list(lengths), near_real.tolist()
            if good:                            # sorted by the angles rounded to 1e-9 (stable, lexicographic)
                good = [good[i] for i in np.lexsort(np.round(r[good], 9).T[::-1]).tolist()]
            for j in good:
                code = codes[j]
                s = Solution(rows[j], resl[j], 1, lrows[j], not code, _ZERO_LENGTH_NOTES[code])
                sols[idx[j]] = s
                real.append(s)
        return sols, real

    def _finish_numpy(self, pose, angles, near_real):
        """_finish with the real polish in NumPy (methods fast and reference, as before the C polish)."""
        n = len(angles)
        sols: list = [None] * n
        near_real = np.flatnonzero(near_real)
        if near_real.size:
            r = angles[near_real].real.copy()
            P = np.repeat(pose[None], r.shape[0], axis=0)
            active = np.ones(r.shape[0], bool)
            for _ in range(6):
                res, J = self.m.constraint_residual(P[active], r[active])
                idx = np.flatnonzero(active)
                go = np.max(np.abs(res), axis=1) >= 1e-13 * self.scale
                active[idx[~go]] = False
                if not go.any():
                    break
                idx, res, J = idx[go], res[go], J[go]
                try:
                    step = np.linalg.solve(J, res[..., None])[..., 0]
                except np.linalg.LinAlgError:
                    step = np.stack([np.linalg.lstsq(j, f, rcond=None)[0] for j, f in zip(J, res)])
                r[idx] -= np.where(np.isfinite(step), step, 0)
            res, _ = self.m.constraint_residual(P, r)
            resid = np.max(np.abs(res), axis=1)
            good = np.isfinite(resid) & (resid < 1e-9)
            r = (r + np.pi) % (2 * np.pi) - np.pi
            lengths = self.m.actuator_lengths(r) if good.any() else None
            for j, i in enumerate(near_real):
                if good[j]:
                    s = Solution(r[j].copy(), float(resid[j]), lengths=lengths[j].copy())
                    tiny = s.lengths < 1e-6 * self.scale
                    if tiny.any():
                        s.feasible = False
                        names = ", ".join(f"l{t + 1}" for t in np.flatnonzero(tiny))
                        s.note = f"actuator(s) {names} of zero length (a middle triangle collapsed to a point)"
                    sols[i] = s
        for i in range(n):
            if sols[i] is None:
                sols[i] = Solution(angles[i], float("nan"))
        return sols, [s for s in sols if s.is_real]

    @staticmethod
    def _multiplicities(sols, rcond, ys, y3):
        """Multiplicity of each solution, so that they add up to the 128 eigenvalues.

        Solutions whose y3 agree form a group; the eigenvalues nearest to a group's y3 are its total
        multiplicity (a root of the eliminant shared by k distinct solutions counts k).  Nonsingular
        solutions count 1; what is left over goes to the group's singular (multiple) solutions.
        """
        if not sols:
            return
        if len(sols) >= y3.size:          # as many distinct solutions as roots: all simple
            for s_ in sols:
                s_.multiplicity = 1
            return
        groups: list[list[int]] = []
        heads: list[complex] = []
        for i, yv in enumerate(complex(v) for v in ys):
            for g, h in zip(groups, heads):
                if abs(h - yv) < 1e-6 * (1 + abs(yv)):
                    g.append(i)
                    break
            else:
                groups.append([i])
                heads.append(yv)
        centre = np.array(heads)
        owner = np.argmin(np.abs(y3[:, None] - centre[None, :]), axis=1)
        counts = np.bincount(owner, minlength=len(groups))
        for g, total in zip(groups, counts):
            singular = [i for i in g if rcond[i] < 1e-5]
            for i in g:
                sols[i].multiplicity = 1
            extra = int(total) - len(g)
            if extra > 0 and singular:
                base, rest = divmod(extra, len(singular))
                for j, i in enumerate(singular):
                    sols[i].multiplicity += base + (1 if j < rest else 0)
