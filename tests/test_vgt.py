"""Triple-octahedron VGT: all inverse-kinematics solutions, the paper's Table 1, an independent model,
forward kinematics and tracking in C, the CLI and model-file errors."""
from __future__ import annotations

import re
import warnings
from pathlib import Path

import numpy as np
import pytest

import runtime
from derive.model import ModelError, load_model
from derive import vgt as dv
from derive.kinds import derive as derive_model
from runtime.vgt import solver as vgt
from tests.conftest import ROOT, run_cli, run_json, zoo

MODEL = ROOT / "models" / "xu2001_triple_octahedron.toml"

# Table 1 of the paper: x1, x2, x3, y1, y2, y3 (half-angle tangents), 18 rows as printed.
TABLE = [
    (0.752, 1.991, 1.467, -2.936, -3.991, -0.650), (0.258, 1.994, 1.497, -0.389, -3.988, -0.650),
    (0.707, 1.414, 1.414, -0.271, -4.253, -0.627), (0.189, 2.615, 1.681, -0.493, -3.202, -0.738),
    (0.144, 4.620, 3.544, -0.707, -1.414, 1.179), (0.707, 1.414, 1.414, -2.708, -4.253, -7.335),
    (0.144, 0.477, 0.347, -0.673, -1.402, -1.419), (0.144, 0.483, 0.346, -0.707, -1.414, -1.414),
    (1.627, 0.483, 3.544, -0.707, -1.414, -1.414), (0.707, 1.414, 1.449, -0.271, -0.446, -0.738),
    (0.707, 1.414, 1.414, -2.708, -0.446, -7.335), (0.707, 1.414, 1.414, -0.271, -0.446, -0.627),
    (1.806, 0.500, 3.429, -0.783, -1.456, -2.535), (1.627, 4.620, 3.544, -0.707, -1.414, -1.414),
    (0.144, 4.620, 0.346, -0.707, -1.414, -1.414), (1.627, 0.483, 0.346, -0.707, -1.414, -1.414),
    (1.578, 4.367, 0.323, -0.686, -1.853, -1.347), (0.144, 0.483, 3.544, -0.707, -1.414, -1.414)]
# Rows reproduced to the printed 3 decimals (one unit of the last digit for rounding).
REPRODUCED = [1, 3, 4, 6, 7, 8, 9, 11, 12, 13, 14, 15, 16, 17, 18]
# Misprints: row 2 has x3 = 1.497 for 1.467 (every other entry matches a solution); row 5 has
# y3 = 1.179 for -1.414 (the rest is the collapsed-top solution 0.144, 4.620, 3.544); row 10 is
# row 12 with x3 and y3 corrupted (1.449, -0.738 for 1.414, -0.627): no solution is near it.
MISPRINTS = {2: (2, 1.467), 5: (5, -1.414)}


@pytest.fixture(scope="module")
def model():
    return runtime.load("xu2001_triple_octahedron")


@pytest.fixture(scope="module")
def solver(model):
    # the LAPACK-eigenvalue path, whose stages these tests inspect; the all-C default ("c") is checked
    # against it in tests/test_vgt_round2.py
    return vgt.Solver(model, method="fast")


@pytest.fixture(scope="module")
def paper(solver, model):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", vgt.PoseWarning)
        return solver.solve(model.metadata["pose"])


# --- an independent model of the truss (numpy, rotations about the hinge axes) ------------------------

def _independent(g):
    """Hinge points built another way: the flat position found from two circles in the triangle's
    plane, then turned about the edge by Rodrigues' formula (+angle lifts towards +z)."""
    f = lambda v: float(v)

    def tri(uv, uw, vw, off):
        U, V = np.array([-off, 0, 0]), np.array([uv - off, 0, 0])
        cu = (uv**2 + uw**2 - vw**2) / (2 * uv * uw)
        return U, V, U + uw * np.array([cu, np.sqrt(1 - cu**2), 0])

    lo, up = {k: f(v) for k, v in g.lower.items()}, {k: f(v) for k, v in g.upper.items()}
    ab, bc = f(g.base["AB"]), f(g.top["BC"])
    sb = (lo["A1B2"]**2 - lo["B1B2"]**2 + ab**2) / (2 * ab)
    A1, B1, C1 = tri(ab, f(g.base["CA"]), f(g.base["BC"]), sb)
    st = (up["B3B4"]**2 - up["B3C4"]**2 + bc**2) / (2 * bc)
    B4, C4, A4 = tri(bc, f(g.top["AB"]), f(g.top["CA"]), st)

    def hinge(U, V, W, lu, lv, inward):
        e = (V - U) / np.linalg.norm(V - U)
        d = np.linalg.norm(V - U)
        a = (lu**2 - lv**2 + d**2) / (2 * d)
        n = np.array([-e[1], e[0], 0.0])
        n = n if (n @ (W - U) > 0) == inward else -n
        foot = U + a * e
        v = np.sqrt(lu**2 - a**2) * n                      # flat position minus foot
        axis = np.cross(n, [0, 0, 1.0])

        def at(angle):                                     # angle: (...,) -> (..., 3)
            c, s_ = np.cos(angle)[..., None], np.sin(angle)[..., None]
            return foot + v * c + np.cross(axis, v) * s_ + axis * (axis @ v) * (1 - c)
        return at

    h = {"B2": hinge(A1, B1, C1, lo["A1B2"], lo["B1B2"], True), "A2": hinge(A1, C1, B1, lo["A1A2"], lo["C1A2"], False),
         "C2": hinge(B1, C1, A1, lo["B1C2"], lo["C1C2"], False), "B3": hinge(B4, C4, A4, up["B3B4"], up["B3C4"], True),
         "A3": hinge(B4, A4, C4, up["A3B4"], up["A3A4"], False), "C3": hinge(C4, A4, B4, up["C3C4"], up["C3A4"], False)}
    which = {"B2": 0, "A2": 1, "C2": 2, "B3": 3, "A3": 4, "C3": 5}
    m = np.array([f(v) for v in g.middle])
    loop = [("B2", "B3"), ("B2", "C3"), ("C2", "C3"), ("C2", "A3"), ("A2", "A3"), ("A2", "B3")]
    sides = [("A2", "B2"), ("B2", "C2"), ("C2", "A2"), ("A3", "B3"), ("B3", "C3"), ("C3", "A3")]

    def points(T, q):
        q = np.asarray(q, dtype=float)
        P = {p: h[p](q[..., which[p]]) for p in h}
        return {p: (v if p.endswith("2") else v @ T[:3, :3].T + T[:3, 3]) for p, v in P.items()}

    def residual(T, q):
        P = points(T, q)
        return np.stack([np.linalg.norm(P[b] - P[a], axis=-1) for a, b in loop], axis=-1) - m

    def lengths(T, q):
        P = points(T, q)
        return np.stack([np.linalg.norm(P[b] - P[a], axis=-1) for a, b in sides], axis=-1)
    return residual, lengths


def _newton_many(residual, T, starts, iterations=60):
    """Real solutions of eqs (3) by damped Newton (forward-difference Jacobian) from many starts, all at once;
    a start whose step has vanished is left where it is (the iteration would not move it again)."""
    q = np.array(starts, dtype=float)
    E = np.eye(6) * 1e-7
    active = np.arange(len(q))
    for _ in range(iterations):
        qa = q[active]
        r = residual(T, qa)
        J = np.stack([(residual(T, qa + E[j]) - r) / 1e-7 for j in range(6)], axis=-1)
        ok = np.abs(np.linalg.det(J)) > 1e-12 * np.abs(J).max(axis=(1, 2)) ** 6
        step = np.zeros_like(qa)
        step[ok] = np.linalg.solve(J[ok], r[ok][..., None])[..., 0]
        size = np.abs(step).max(axis=1)
        q[active] = qa - step * np.minimum(1.0, 0.5 / np.maximum(size, 1e-300))[:, None]
        active = active[ok & (size > 1e-15)]     # a singular Jacobian gives no step: such a start stays
    q = q[np.abs(residual(T, q)).max(axis=1) < 1e-10]
    q = (q + np.pi) % (2 * np.pi) - np.pi
    found = []
    for p in q:
        if not any(np.abs(np.exp(1j * p) - np.exp(1j * f)).max() < 1e-6 for f in found):
            found.append(p)
    return found


def _match(a, b, tol=1e-8):
    return np.abs(np.exp(1j * np.asarray(a)) - np.exp(1j * np.asarray(b))).max() < tol


# --- the paper's example -------------------------------------------------------------------------------

def test_paper_pose_is_projected_with_a_warning(solver, model):
    with pytest.warns(vgt.PoseWarning, match=r"not a rotation \(distance 0\.0015"):
        res = solver.solve(model.metadata["pose"])
    R = res.pose[:3, :3]
    assert np.allclose(R.T @ R, np.eye(3), atol=1e-14) and np.isclose(np.linalg.det(R), 1)
    assert np.isclose(np.degrees(np.arctan2(R[1, 0], R[0, 0])), np.degrees(np.arctan2(0.259, 0.967)))


def test_paper_counts_and_residuals(paper):
    """128 roots and 128 distinct solutions: by the Bezout bound (128) the list is complete."""
    assert paper.complex_count == 128
    assert paper.stats["finite_eigenvalues"] == 128
    assert len(paper.solutions) == 128 and all(s.multiplicity == 1 for s in paper.solutions)
    assert len(paper.real) == 28
    assert all(s.residual < 1e-9 for s in paper.real)


@pytest.mark.parametrize("row", REPRODUCED)
def test_table1_row_reproduced(paper, row):
    H = np.array([vgt.half_angles(s.angles) for s in paper.real], dtype=float)
    assert np.abs(H - np.array(TABLE[row - 1])).max(axis=1).min() <= 0.0015


@pytest.mark.parametrize("row", sorted(MISPRINTS))
def test_table1_misprinted_rows(paper, row):
    """With the one misprinted entry corrected, the row is a solution; as printed it is not."""
    H = np.array([vgt.half_angles(s.angles) for s in paper.real], dtype=float)
    printed = np.array(TABLE[row - 1])
    col, value = MISPRINTS[row]
    fixed = printed.copy()
    fixed[col] = value
    assert np.abs(H - printed).max(axis=1).min() > 0.02
    assert np.abs(H - fixed).max(axis=1).min() <= 0.0015


def test_table1_row10_matches_nothing(paper):
    H = np.array([vgt.half_angles(s.angles) for s in paper.real], dtype=float)
    assert np.abs(H - np.array(TABLE[9])).max(axis=1).min() > 0.03


def test_collapsed_triangles_are_all_recovered_and_flagged(paper):
    """Top triangle collapsed to a point: one y3 shared by 8 solutions (2 choices of each x);
    base collapsed: 2 x 2 x 2 choices of the y's.  All 16 are found once each and flagged."""
    top = [s for s in paper.real if np.all(s.lengths[3:] < 1e-6)]
    base = [s for s in paper.real if np.all(s.lengths[:3] < 1e-6)]
    assert len(top) == 8 and len(base) == 8
    assert len({tuple(np.round(s.angles[:3], 6)) for s in top}) == 8
    assert len({tuple(np.round(s.angles[3:], 6)) for s in base}) == 8
    assert all(not s.feasible and "zero length" in s.note for s in top + base)
    assert sum(s.feasible for s in paper.real) == 12


def test_paper_solutions_satisfy_the_independent_model(paper):
    g = dv.read_geometry(load_model(MODEL))
    residual, lengths = _independent(g)
    for s in paper.real:
        assert np.max(np.abs(residual(paper.pose, s.angles))) < 1e-9
        assert np.allclose(lengths(paper.pose, s.angles), s.lengths, atol=1e-9)


# --- random poses, second method -------------------------------------------------------------------

def _random_pose(rng, height=55.0):
    from scipy.spatial.transform import Rotation
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec(rng.normal(size=3) * 0.3).as_matrix()
    T[:3, 3] = [rng.normal() * 5, rng.normal() * 5, height + rng.normal() * 4]
    return T


@pytest.mark.parametrize("seed", [11, 12, 13])
def test_random_pose_against_multistart_newton(solver, seed):
    """Every real solution that Newton finds from 3000 random starts on the independent model is among
    the solver's, and every solver solution satisfies the independent model."""
    rng = np.random.default_rng(seed)
    T = _random_pose(rng)
    res = solver.solve(T)
    assert res.complex_count == 128 and len(res.solutions) == 128
    g = dv.read_geometry(load_model(MODEL))
    residual, lengths = _independent(g)
    for s in res.real:
        assert s.residual < 1e-9
        assert np.max(np.abs(residual(T, s.angles))) < 1e-9
        assert np.allclose(lengths(T, s.angles), s.lengths, atol=1e-6)
    newton = _newton_many(residual, T, rng.uniform(-np.pi, np.pi, size=(3000, 6)))
    assert newton, "multistart Newton found nothing"
    for q in newton:
        assert any(_match(q, s.angles, 1e-6) for s in res.real), q
    assert len(newton) <= len(res.real)


@pytest.mark.parametrize("method", ["c", "fast"])
def test_fast_and_reference_methods_agree(model, method):
    """The all-C path (method c: Ehrlich-Aberth on det (18), C recovery), the C kernels after LAPACK
    eigenvalues (fast) and the NumPy path with Aberth refinement (reference) give the same 128 solutions
    and the same real ones, on the paper's pose and a random one."""
    fast, ref = vgt.Solver(model, method=method), vgt.Solver(model, method="reference")
    rng = np.random.default_rng(21)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", vgt.PoseWarning)
        for T in (model.metadata["pose"], _random_pose(rng)):
            a, b = fast.solve(T), ref.solve(T)
            assert a.stats["method"] == method and b.stats["method"] == "reference"
            assert len(a.solutions) == len(b.solutions) == 128 and len(a.real) == len(b.real)
            for s in a.real:
                assert any(_match(s.angles, t.angles, 1e-8) for t in b.real)
            ea = np.exp(1j * np.array([s.angles for s in a.solutions]))
            eb = np.exp(1j * np.array([s.angles for s in b.solutions]))
            assert all(np.abs(eb - x).max(axis=1).min() < 1e-7 for x in ea)
            assert set(a.stats["stages_s"]) == {"elimination", "roots", "recovery", "real_polish"}


def test_generalised_eigenproblem_path(model, paper):
    """QZ on the unexpanded pencil (used when H of (18) is ill-conditioned) gives the same solutions."""
    qz = vgt.Solver(model, method="fast")
    qz._rcond = lambda: 1.0                      # force the generalised eigenproblem
    res = qz.solve(paper.pose)
    assert res.stats["eigenproblem"] == "generalised" and res.complex_count == 128
    assert len(res.solutions) == 128 and len(res.real) == len(paper.real)
    assert all(any(_match(s.angles, t.angles, 1e-8) for t in paper.real) for s in res.real)


def test_c_kernels_match_numpy(model, paper):
    """runtime/c/vgt_offload.c back-substitution, residuals and Newton on (4) against the NumPy functions."""
    C = vgt.Kernels()
    kr = vgt.rotate_k(model.biquadratic_coefficients(paper.pose))
    y3 = np.tan((np.array([s.angles[5] for s in paper.solutions]) - vgt.OFFSETS[5]) / 2)
    z1, r1 = vgt.back_substitute(kr, y3)
    z2, r2 = C.back_substitute(kr, y3)
    ok = np.isfinite(r1)
    assert np.array_equal(ok, np.isfinite(r2))
    # the same 32 chains per root (where a quadratic has a near-double root the two may be swapped
    # and differ by ~sqrt(eps))
    for a, b in zip(z1, z2):
        d = np.abs(a[:, None, :] - b[None, :, :]).max(axis=2) / (1 + np.abs(a).max(axis=1))[:, None]
        assert np.nanmax(np.nanmin(d, axis=1)) < 1e-6
    same = np.all(np.abs(z1 - z2) < 1e-12 * (1 + np.abs(z1)), axis=2) & ok
    assert same.sum() > 3500
    assert np.allclose(r1[same], r2[same], rtol=1e-6, atol=1e-13)
    zs = z1[ok][:200] * (1 + 1e-6)
    n1 = vgt.newton_biquadratic(kr, zs, 25)
    n2, res = C.newton(kr, zs)
    good = res < 1e-12
    assert good.sum() > 150 and np.allclose(n1[good], n2[good], rtol=1e-9, atol=1e-9)
    assert np.allclose(vgt.relative_residual(kr, n2[good]), C.residual(kr, n2[good]), atol=1e-14)
    with pytest.raises(ValueError, match="method"):
        vgt.Solver(model, method="quick")


def test_c_det_kernels_converge_to_simple_roots(model, solver, paper):
    """mg_vgt_det_refine (Aberth) and mg_vgt_det_deflated (Newton, known roots deflated) on det (18):
    the simple roots y3 of the paper's pose away from the multiple ones (within ~eps^(1/8) of an
    8-fold root det (18) is rounding noise), perturbed by 1e-6, come back."""
    C = vgt.Kernels()
    kr = vgt.rotate_k(model.biquadratic_coefficients(paper.pose), solver.offsets)
    M = solver.eliminant_matrix(kr)
    y3 = np.tan((np.array([s.angles[5] for s in paper.solutions]) - solver.offsets[5]) / 2)
    vals, counts = vgt._values_and_counts(y3, 1e-8)
    simple = vals[counts == 1]
    start = simple * (1 + 1e-6) + 1e-7j
    # Aberth on all 128 (the multiple roots with their multiplicity, slightly spread)
    spread = np.concatenate([v + 1e-3 * np.exp(2j * np.pi * np.arange(int(c)) / c)
                             for v, c in zip(vals[counts > 1], counts[counts > 1])])
    refined = C.refine_roots(M, np.concatenate([start, spread]), steps=20)[:simple.size]
    apart = np.abs(simple[:, None] - vals[counts > 1][None, :]).min(axis=1) > 0.1
    assert apart.sum() >= 60
    err = np.abs(refined - simple)[apart] / (1 + np.abs(simple[apart]))
    # det (18) itself limits the accuracy of the roots nearest the clusters (~1e-8 there)
    assert np.median(err) < 1e-10 and err.max() < 1e-6
    # deflate all but five separated simple roots: Newton from their perturbed values finds them
    pick = np.flatnonzero(apart)[:5]
    simple, start = simple[pick], start[pick]
    rest = np.ones(vals.size, bool)
    rest[np.flatnonzero(counts == 1)[pick]] = False
    found = C.deflated_newton(M, start[:5], vals[rest], counts[rest])
    assert np.abs(found - simple[:5]).max() < 1e-10 * (1 + np.abs(simple[:5]).max())




@pytest.fixture(scope="module")
def generic():
    path = zoo("vgt_generic_check")
    return path, vgt.Solver(runtime.load(path))


def test_generic_geometry_has_128_distinct_solutions(generic):
    path, solver = generic
    rng = np.random.default_rng(4)
    T = _random_pose(rng, 57)
    res = solver.solve(T)
    assert res.complex_count == 128 and len(res.solutions) == 128
    residual, lengths = _independent(dv.read_geometry(load_model(path)))
    newton = _newton_many(residual, T, rng.uniform(-np.pi, np.pi, size=(3000, 6)))
    for q in newton:
        assert any(_match(q, s.angles, 1e-6) for s in res.real)
    for s in res.real:
        assert np.max(np.abs(residual(T, s.angles))) < 1e-9
        assert np.allclose(lengths(T, s.angles), s.lengths, atol=1e-6)


def test_pose_outside_the_workspace(solver):
    T = np.eye(4)
    T[2, 3] = 200.0           # three octahedra of 30 mm links cannot reach 200 mm
    res = solver.solve(T)
    assert res.complex_count == 128 and res.real == []
    out = run_json("truss", "xu2001_triple_octahedron", "--pose", "1,0,0,0,0,1,0,0,0,0,1,200,0,0,0,1", check=1)
    assert out["real_solutions"] == [] and "outside the workspace" in out["message"]


def test_half_angle_at_infinity(solver, model, paper):
    """A configuration with theta1 = pi (y1 infinite in the paper's variables) is found and reported.

    Built by continuation from a solution of the paper's pose: theta1 is stepped to pi while the
    other five angles and the pose follow by minimum-norm Newton on eqs (3)."""
    s0 = max((s for s in paper.real if s.feasible), key=lambda s: s.lengths.min())
    q, T = s0.angles.copy(), paper.pose.copy()
    free = [0, 1, 2, 4, 5] + list(range(6, 12))
    L = model.actuator_lengths(q)
    target = np.pi if q[3] > 0 else -np.pi
    for t in np.linspace(q[3], target, 60)[1:]:
        q[3] = t
        for _ in range(20):
            r, J = model.fk_residual(T, q, L)
            if np.abs(r[:6]).max() < 1e-12:
                break
            step = -np.linalg.lstsq(J[:6][:, free], r[:6], rcond=None)[0]
            q[[0, 1, 2, 4, 5]] += step[:5]
            T = T @ _exp(step[5:])
    assert np.abs(model.constraint_residual(T, q)[0]).max() < 1e-9
    res = solver.solve(T)
    hit = [s for s in res.real if _match(s.angles, q, 1e-7)]
    assert len(hit) == 1 and hit[0].residual < 1e-9
    assert vgt.half_angles(hit[0].angles)[3] is None


def _exp(xi):
    from scipy.linalg import expm
    X = np.zeros((4, 4))
    v, w = xi[:3], xi[3:]
    X[:3, :3] = [[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]]
    X[:3, 3] = v
    return expm(X)


# --- forward kinematics and tracking (runtime C) ----------------------------------------------------

def test_forward_kinematics_round_trip(paper, model):
    """lengths(IK(T)) -> FK -> T, from a start 0.1 mm / 0.01 rad away, for every feasible real
    solution where forward kinematics is locally unique (its 12x12 Jacobian well conditioned) and
    no actuated triangle is nearly collapsed (a 0.01 rad start error is large against a 0.2 mm side)."""
    nat = vgt.Native(model)
    checked = 0
    for s in [s for s in paper.real if s.feasible and s.lengths.min() > 2.0]:
        _, J = model.fk_residual(paper.pose, s.angles, s.lengths)
        if np.linalg.cond(J) > 1e6:
            continue
        T0 = paper.pose @ _exp(np.array([0.1, -0.05, 0.08, 0.004, -0.003, 0.002]))
        T, q, rep = nat.forward(s.lengths, T0, s.angles + 0.01)
        assert rep["status"] == 0, rep
        assert np.allclose(T, paper.pose, atol=1e-9) and _match(q, s.angles, 1e-9)
        checked += 1
    assert checked >= 6


def test_tracking_along_a_trajectory(paper, model, solver):
    nat = vgt.Native(model)
    start = max((s for s in paper.real if s.feasible), key=lambda s: s.lengths.min())
    n = 200
    poses = np.repeat(paper.pose[None], n, axis=0)
    poses[:, 0, 3] += np.linspace(0, 2.0, n)
    poses[:, 2, 3] += np.linspace(0, -1.0, n)
    q, L, status = nat.track(poses, start.angles)
    assert np.all(status == 0)
    g = dv.read_geometry(load_model(MODEL))
    residual, lengths = _independent(g)
    for k in (0, n // 2, n - 1):
        assert np.abs(residual(poses[k], q[k])).max() < 1e-9
        assert np.allclose(lengths(poses[k], q[k]), L[k], atol=1e-9)
    assert np.abs(np.diff(q, axis=0)).max() < 0.05           # one branch, no jumps
    end = solver.solve(poses[-1])
    assert any(_match(q[-1], s.angles, 1e-7) for s in end.real)


def test_tracking_step_rejects_bad_input(model):
    nat = vgt.Native(model)
    T = np.eye(4)
    T[0, 0] = np.nan
    _, _, rep = nat.track_step(T, np.zeros(6))
    assert rep["status"] == 3   # MG_E_ARGUMENT


# --- CLI and model files -----------------------------------------------------------------------------

def test_cli_json(tmp_path):
    out = run_json("truss", "xu2001_triple_octahedron", "--out", tmp_path)
    assert out["complex_count"] == 128 and len(out["real_solutions"]) == 28
    s = out["real_solutions"][0]
    assert set(s) >= {"psi", "theta", "lengths", "residual"} and len(s["psi"]) == 3 and len(s["lengths"]) == 6
    assert out["seconds"] > 0 and Path(out["picture"]).is_file()
    # seconds: the solve alone (not loading, compiling or drawing); its stages add up to less
    assert 0 < sum(out["seconds_by_stage"].values()) <= out["seconds"]
    assert out["warnings"] and "not a rotation" in out["warnings"][0]


@pytest.mark.parametrize("pose, message", [
    ("1,2,3", "expected 16"), ("a,b", "comma-separated numbers"),
    ("1,0,0,0,0,1,0,0,0,0,1,60,1,0,0,1", "last row"), ("0,0,0,0,0,0,0,0,0,0,0,60,0,0,0,1", "singular")])
def test_cli_bad_pose(pose, message):
    res = run_cli("truss", "xu2001_triple_octahedron", "--pose", pose)
    assert res.returncode == 2 and message in res.stderr and "Traceback" not in res.stderr


def test_cli_wrong_kind():
    res = run_cli("truss", "toz2017_offset_wrist")
    assert res.returncode == 2 and "vgt" in res.stderr


def _broken(tmp_path, old, new):
    text = MODEL.read_text()
    assert old in text
    p = tmp_path / "broken.toml"
    p.write_text(text.replace(old, new, 1))
    return p


@pytest.mark.parametrize("old, new, key", [
    ("m3 = 30.0", "m3 = -30.0", "links.middle.m3"),
    ("m3 = 30.0", "m3 = \"long\"", "links.middle.m3"),
    ("m3 = 30.0\n", "", "links.middle.m3"),
    ("CA = 30.0", "CA = 70.0", "base.AB"),
    ("A1B2 = 30.0", "A1B2 = 80.0", "links.lower.A1B2"),
    ("[pose]", "[posture]", "posture"),
    ("m6 = 30.0", "m6 = 30.0\nm7 = 30.0", "links.middle.m7"),
])
def test_malformed_model_is_a_located_error(tmp_path, old, new, key):
    path = _broken(tmp_path, old, new)
    with pytest.raises(ModelError) as err:
        derive_model(load_model(path))
    assert err.value.key == key and str(path) in str(err.value) or "broken.toml" in str(err.value)
    assert re.search(r"broken\.toml:\d+", str(err.value)), str(err.value)
    res = run_cli("truss", path)
    assert res.returncode == 2 and "broken.toml" in res.stderr and "Traceback" not in res.stderr
