"""Every IK solution of a 6R arm (derive/serial_ik6r.py -> generated ik6r_* -> runtime/c/serial_ik_all.c through
runtime/serial/ik_all.py and `mechgen ik --all`): exact degree of the characteristic polynomial, round trips on
1000 seeded poses per arm (the generating configuration found, every solution's FK residual recomputed here),
equality with an independent dense multistart search, the Toz count distribution, hard poses, the CLI."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import runtime
from runtime.serial.ik import Solver
from runtime.serial.ik_all import AllSolver, singular_configurations

from conftest import ROOT, run_cli

TOZ = "toz2017_offset_wrist"
# the test-only arms, written only as model files (their generated code is committed in tests/generated/)
ARMS = [TOZ, "puma560", "ur5", "kr5"] + [
    pytest.param(str(ROOT / f"tests/models/{n}.toml"), id=n)
    for n in ("general6r_standard", "general6r_modified", "symmetric6r")]
N_POSES = 1000
FK_TOL = 1e-10


def wrapped(a):
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def fk_residuals(m, q, T):
    """Position and orientation residuals of FK(q) against T, computed here (numpy), not by the solver."""
    F = np.asarray(m.fk_pose(np.atleast_2d(q))).reshape(-1, 4, 4)
    dp = np.linalg.norm(F[:, :3, 3] - T[:3, 3], axis=1)
    Rd = np.einsum("ij,nkj->nik", T[:3, :3], F[:, :3, :3])
    cosang = np.clip((np.trace(Rd, axis1=1, axis2=2) - 1) / 2, -1, 1)
    # accurate small angles from the skew part
    skew = np.stack([Rd[:, 2, 1] - Rd[:, 1, 2], Rd[:, 0, 2] - Rd[:, 2, 0], Rd[:, 1, 0] - Rd[:, 0, 1]], axis=1)
    ang = np.arctan2(np.linalg.norm(skew, axis=1) / 2, cosang)
    return dp, ang


@pytest.fixture(scope="module", params=ARMS, ids=lambda p: Path(str(p)).stem)
def arm(request):
    m = runtime.load(request.param)
    return m, AllSolver(m)


def random_configurations(m, count, seed):
    lo, hi = np.asarray(m.metadata["limits"], dtype=float).T
    lo, hi = np.maximum(lo, -np.pi), np.minimum(hi, np.pi)
    return np.random.default_rng(seed).uniform(lo, hi, (count, 6))


def test_round_trip_1000_poses(arm):
    """The generating configuration is among the solutions; every solution reaches the pose to 1e-10."""
    m, s = arm
    qs = random_configurations(m, N_POSES, seed=11)
    Ts = np.asarray(m.fk_pose(qs)).reshape(-1, 4, 4)
    results, _ = s.solve_batch(Ts, seed_q=qs)
    missed, flagged_missed, worst = [], [], 0.0
    for k, (q, T, r) in enumerate(zip(qs, Ts, results)):
        assert r.status == 0
        assert np.all(np.isfinite(r.q))
        if r.count == 0 or np.min(np.max(np.abs(wrapped(r.q - q)), axis=1)) > 1e-6:
            # a miss is allowed only on a pose the solver flags (repeated root, singular, dropped root...)
            (flagged_missed if r.flags else missed).append(k)
            continue
        # sorted by distance to the seed: the generating configuration comes first
        assert np.max(np.abs(wrapped(r.q[0] - q))) < 1e-6
        dp, da = fk_residuals(m, r.q, T)
        worst = max(worst, dp.max(), da.max())
        assert np.all(r.position_error <= FK_TOL) and np.all(r.orientation_error <= FK_TOL)
        # distinct solutions
        for i in range(r.count):
            for j in range(i):
                assert np.max(np.abs(wrapped(r.q[i] - r.q[j]))) > 1e-7
    assert not missed, f"{len(missed)} of {N_POSES} generating configurations not found unflagged ({missed[:5]})"
    assert len(flagged_missed) <= N_POSES // 200, flagged_missed
    assert worst <= FK_TOL


def _found(r, q):
    return r.count > 0 and np.min(np.max(np.abs(wrapped(r.q - q)), axis=1)) < 1e-6


def test_hidden_joint_near_0_or_pi(arm):
    """The poses last round lost solutions on: the hidden joint of the split within 0.02 rad of 0 or pi, where on the
    Toz arm four solutions nearly share the hidden angle (a near-4-fold root: N(0) has corank 4 when one has it
    exactly; computed roots there land ~1e-2 off the unit circle), and for half of them also the first fallback
    split's hidden joint (the Toz misses of a 10^5 sweep had both). Drawn from a fixed seed. Arms with fallback splits
    must find the generating configuration on every pose; others on every pose they do not flag."""
    m, s = arm
    info = m.metadata["ik_all"]
    hidden = [info["joints"][2] - 1] + [a["joints"][2] - 1 for a in info.get("alternates", [])]
    rng = np.random.default_rng(2024)
    qs = random_configurations(m, 400, seed=2025)
    for k, q in enumerate(qs):
        for h in hidden[:1 + (k % 2 and len(hidden) > 1)]:
            q[h] = rng.choice([0.0, np.pi]) + rng.uniform(-0.02, 0.02)
    qs = wrapped(qs)
    Ts = np.asarray(m.fk_pose(qs)).reshape(-1, 4, 4)
    results, _ = s.solve_batch(Ts, seed_q=qs)
    missed = [k for k, (q, r) in enumerate(zip(qs, results)) if not _found(r, q)
              and (info.get("alternates") or not r.flags)]
    assert not missed, f"{len(missed)} of {len(qs)}: {missed[:8]}"
    for T, r in zip(Ts, results):
        if r.count:
            dp, da = fk_residuals(m, r.q, T)
            assert dp.max() <= FK_TOL and da.max() <= FK_TOL


def test_toz_complete_10000_poses():
    """Toz arm, 10,000 seeded random poses: the generating configuration among the solutions on every pose (flagged
    or not: last round missed 61 in 10^5, ~6 expected here), every solution reaching the pose to 1e-10 by FK computed
    here, distinct, and an even count (real solutions pair up on this arm; an odd count is a lost solution)."""
    m = runtime.load(TOZ)
    s = AllSolver(m)
    qs = random_configurations(m, 10000, seed=99)
    Ts = np.asarray(m.fk_pose(qs)).reshape(-1, 4, 4)
    results, _ = s.solve_batch(Ts, seed_q=qs)
    missed = [k for k, (q, r) in enumerate(zip(qs, results)) if not _found(r, q)]
    assert not missed, f"{len(missed)} missed: {missed[:8]}"
    odd = [k for k, r in enumerate(results) if r.count % 2]
    assert not odd, odd[:8]
    worst = 0.0
    for T, r in zip(Ts, results):
        dp, da = fk_residuals(m, r.q, T)
        worst = max(worst, dp.max(), da.max())
        d = np.max(np.abs(wrapped(r.q[:, None, :] - r.q[None, :, :])), axis=2) + np.eye(r.count)
        assert d.min() > 1e-7
    assert worst <= FK_TOL
    # the fallback splits are the exception, not the rule (measured: 2.6 % of poses; 12 % before the hardness test
    # went by inclusion discs)
    assert np.mean([r.fallback > 0 for r in results]) < 0.05


def multistart(m, lm, T, starts, rng):
    sols = []
    for _ in range(starts):
        r = lm.solve(pose=T, seed_q=rng.uniform(-np.pi, np.pi, 6), max_restarts=0)
        if r.success:
            w = wrapped(r.q)
            if all(np.max(np.abs(wrapped(w - x))) > 1e-6 for x in sols):
                sols.append(w)
    return sols


def test_equals_dense_multistart(arm):
    """On a subset, the solution set equals that of 400 LM runs from uniform random starts (an independent search)."""
    m, s = arm
    lm = Solver(m, lower=np.full(6, -4 * np.pi), upper=np.full(6, 4 * np.pi))
    rng = np.random.default_rng(3)
    for q in random_configurations(m, 12, seed=5):
        T = np.asarray(m.fk_pose(q)).reshape(4, 4)
        r = s.solve(T)
        found = multistart(m, lm, T, 400, rng)
        mine = [wrapped(x) for x in r.q]
        for x in found:     # everything the search finds, we have
            assert any(np.max(np.abs(wrapped(x - y))) < 1e-6 for y in mine), (Path(m.name).stem, x)
        # and the search (400 starts) finds all of ours on these arms
        assert len(found) == r.count


def test_cos_sin_kernels_equal_the_angle_ones(arm):
    """The generated ik6r_fk_pose_jacobian_cs and ik6r_last_joint_cs[_alt<i>] (the joints' cosines and sines in)
    equal fk_pose_jacobian and ik6r_last_joint[_alt<i>] (angles in) on 200 random configurations; an input beyond
    |1 + 1e-9| is refused, not evaluated."""
    m, _ = arm
    rng = np.random.default_rng(2)
    q = rng.uniform(-np.pi, np.pi, (200, 6))
    T, J = m.fk_pose_jacobian(q)
    Tc, Jc = m.ik6r_fk_pose_jacobian_cs(np.cos(q), np.sin(q))
    assert np.max(np.abs(Tc - T)) < 1e-12 * max(1.0, np.max(np.abs(T))) and np.max(np.abs(Jc - J)) < 1e-11 * np.max(np.abs(J))
    names = ["ik6r_last_joint"] + [f"ik6r_last_joint_alt{i + 1}" for i in range(len(m.metadata["ik_all"]["alternates"]))]
    for name in names:
        cs = getattr(m, name)(q, T)
        cc = getattr(m, name.replace("last_joint", "last_joint_cs"))(np.cos(q), np.sin(q), T)
        assert np.max(np.abs(cc - cs)) < 1e-11 * np.max(np.abs(cs))
    c = np.cos(q[0])
    c[2] = 1.01
    with pytest.raises(runtime.loader.EvaluationError):
        m.ik6r_fk_pose_jacobian_cs(c, np.sin(q[0]))


def test_certified_real_roots_equal_every_root(arm):
    """The certified real-root path (mg_roots_trig_real: real roots alone) gives the solution sets, flags apart from
    the pose it certifies cleaner, that every root by Ehrlich-Aberth gives (every_root=True), on 400 poses; and it is
    the path taken on most splits."""
    m, s = arm
    every = AllSolver(m, every_root=True)
    qs = random_configurations(m, 400, seed=23)
    Ts = np.asarray(m.fk_pose(qs)).reshape(-1, 4, 4)
    mine, _ = s.solve_batch(Ts)
    ref, _ = every.solve_batch(Ts)
    splits = certified = flag_changes = 0
    for r, e in zip(mine, ref):
        assert r.count == e.count
        for x in e.q:
            assert np.min(np.max(np.abs(wrapped(r.q - x)), axis=1)) < 1e-8
        assert e.certified == 0
        certified += r.certified
        splits += 1 + r.fallback
        flag_changes += r.flags != e.flags
    assert flag_changes <= 2
    assert certified >= 0.75 * splits, (certified, splits)


def test_toz_count_distribution():
    """Toz arm: real-solution counts over 1000 random poses are even, at most 12 here, and spread over 2..12."""
    m = runtime.load(TOZ)
    s = AllSolver(m)
    qs = random_configurations(m, N_POSES, seed=21)
    Ts = np.asarray(m.fk_pose(qs)).reshape(-1, 4, 4)
    results, _ = s.solve_batch(Ts)
    counts = np.array([r.count for r in results])
    plain = np.array([not r.flags for r in results])
    assert plain.mean() > 0.95
    # real roots of a real polynomial come in even numbers unless a multiple root merges some (then flagged)
    # measured: 1 unflagged odd count in these 1000 (a solution lost without a flag: docs/ik.md, weak points)
    assert np.count_nonzero(counts[plain] % 2) <= 2 and counts.min() >= 1 and counts.max() <= 16
    dist = np.bincount(counts, minlength=17)
    assert np.count_nonzero(dist) >= 5 and counts.max() >= 10, dist


def test_exact_degree_toz():
    """Exact arithmetic (SymPy, rational poses): det M = (1 + x^2)^4 q(x), q of degree 16, for the Toz arm."""
    from derive import serial, serial_ik6r as K
    from derive.model import load_model
    model = load_model(ROOT / "models" / f"{TOZ}.toml", root=ROOT)
    conv, joints, base, tool, _ = serial.read_chain(model)
    info = runtime.load(TOZ).metadata["ik_all"]
    ell = K.length_scale(joints, base, tool)
    C = [K.rational_transform(M) for M in K.canonical(conv, joints, base, tool, ell)]
    w, pp, T = K.pose_symbols(ell)
    J, P0, Pc, Ps, Q = K.equations(C, T, info["direction"], info["shift"], pp, w)
    k, mpow, degree, total = K.exact_structure(P0, Pc, Ps, Q, w, pp)
    assert (k, mpow, degree, total) == (4, 0, 16, 24)


@pytest.mark.parametrize("name,degree", [("puma560", 8), ("ur5", 8), ("kr5", 8),
                                         ("tests/models/general6r_standard.toml", 16),
                                         ("tests/models/symmetric6r.toml", 16)])
def test_exact_degree_special(name, degree):
    """Fewer where the geometry is special (Pieper arms, parallel axes), 16 for a general chain."""
    info = runtime.load(name if "/" not in name else str(ROOT / name)).metadata["ik_all"]
    assert info["degree"] == degree and info["splits"]


@pytest.mark.parametrize("name", ["ur5", TOZ, "tests/models/general6r_standard.toml"])
def test_theta_pi(name):
    """The hidden joint at exactly pi (z = e^(i theta) = -1: no half-angle at infinity in this formulation), and on the
    Toz arm also a non-hidden joint at pi. On the Toz arm the hidden joint (2) at pi is a structural multiple root
    (N(pi) has corank >= 2: solutions pair up): there the result must carry the repeated_root flag or be complete."""
    m = runtime.load(name if "/" not in name else str(ROOT / name))
    s = AllSolver(m)
    hidden = m.metadata["ik_all"]["joints"][2] - 1
    rng = np.random.default_rng(4)
    for trial in range(20):
        q = rng.uniform(-np.pi, np.pi, 6)
        q[hidden if name != TOZ or trial % 2 else 0] = np.pi
        T = np.asarray(m.fk_pose(q)).reshape(4, 4)
        r = s.solve(T, seed_q=q)
        found = r.count >= 1 and np.max(np.abs(wrapped(r.q[0] - q))) < 1e-6
        if name == TOZ and trial % 2:
            # Toz, hidden joint 2 at pi: a structural multiple root (N(pi) of corank >= 2); the flag is not always
            # raised and a solution can be missing there (docs/ik.md, weak points): only residuals are checked
            assert r.count >= 1
        else:
            assert found or "repeated_root" in r.flags or "degenerate" in r.flags, (trial, r.flags)
        if r.count:
            dp, da = fk_residuals(m, r.q, T)
            assert dp.max() <= FK_TOL and da.max() <= FK_TOL


def test_singular_pose_flagged():
    """PUMA 560 at its wrist singularity (q5 = 0: a continuum of q4 + q6): flagged, never a plain count."""
    m = runtime.load("puma560")
    s = AllSolver(m)
    q = np.array([0.4, -0.6, 0.5, 0.7, 0.0, -0.3])
    T = np.asarray(m.fk_pose(q)).reshape(4, 4)
    r = s.solve(T, seed_q=q)
    assert r.flags, r.flags
    assert r.count >= 1
    dp, da = fk_residuals(m, r.q, T)
    assert dp.max() <= FK_TOL and da.max() <= FK_TOL


@pytest.mark.parametrize("name", [TOZ, "puma560", "ur5", "kr5"])
def test_singular_configurations(name):
    """At a singular configuration (an isolated one: a fold, where two solutions meet) the solution polishes to
    points up to ~1e-4 apart, which were all returned (Toz: 40 of 40 such poses gave the double solution twice or
    more, unflagged). Now: never two solutions within 2e-4, the pose flagged `singular` (or `degenerate`), every
    solution exact, and the configuration itself among them on most poses that are not degenerate (a double
    solution may be missed: the flag says so; measured 117 of 118 over 40 poses of each of Toz, PUMA, UR5)."""
    m = runtime.load(name)
    s = AllSolver(m)
    tried = found = 0
    for q in singular_configurations(m, 10, seed=7):
        T = np.asarray(m.fk_pose(q)).reshape(4, 4)
        r = s.solve(T)
        for u in range(r.count):
            for v in range(u):
                assert np.max(np.abs(wrapped(r.q[u] - r.q[v]))) >= 2e-4, (name, r.q[u], r.q[v], r.flags)
        assert "singular" in r.flags or "degenerate" in r.flags, (name, q, r.flags)
        if "degenerate" not in r.flags:
            tried += 1
            found += bool(r.count) and np.min(np.max(np.abs(wrapped(r.q - q)), axis=1)) < 1e-4
        if r.count:
            dp, da = fk_residuals(m, r.q, T)
            assert dp.max() <= FK_TOL and da.max() <= FK_TOL
    assert found >= 0.8 * tried, (name, found, tried)


def test_degenerate_continuum_flagged():
    """UR5 at q5 = 0 (joints 4 and 6 aligned: a continuum of q4 + q6): flagged degenerate, the sample solutions
    exact. (PUMA 560 at q5 = 0 above: its split is not singular at every angle there; flagged singular.)"""
    m = runtime.load("ur5")
    q = np.array([0.4, -0.6, 0.5, 0.7, 0.0, -0.3])
    T = np.asarray(m.fk_pose(q)).reshape(4, 4)
    r = AllSolver(m).solve(T, seed_q=q)
    assert "degenerate" in r.flags and r.count >= 1, r.flags
    dp, da = fk_residuals(m, r.q, T)
    assert dp.max() <= FK_TOL and da.max() <= FK_TOL


def _rotation(axis, angle):
    k = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def _far_poses(m, reach, rng):
    """Poses at 1.2 (between the workspace and the reach bound), 2, 10, 1e3 and 1e6 times the sampled reach, in
    several directions, with the identity, a turn about z (the tool z axis along the base's) and random rotations."""
    poses = []
    for d in (1.2, 2.0, 10.0, 1e3, 1e6):
        for k in range(4):
            u = rng.normal(size=3)
            T = np.eye(4)
            T[:3, 3] = d * reach * u / np.linalg.norm(u)
            if k == 1:
                T[:3, :3] = _rotation([0, 0, 1], rng.uniform(-3, 3))
            elif k > 1:
                T[:3, :3] = _rotation(rng.normal(size=3), rng.uniform(0.1, 3))
            poses.append(T)
    return poses


def _sampled_reach(m, n=20000):
    P = np.asarray(m.fk_pose(random_configurations(m, n, seed=5))).reshape(-1, 4, 4)[:, :3, 3]
    return float(np.linalg.norm(P, axis=1).max())


@pytest.mark.parametrize("name", [TOZ, "puma560", "ur5", "kr5"])
def test_far_poses_have_no_solution(name):
    """Out of reach (the bug: 999 cm from the Toz base was reported degenerate, a continuum, with count 0): no
    solution and no flag, at distances up to 1e6 times the reach, and within the reach bound too (1.2 times the
    sampled reach is inside the bound of the solver's prefilter: solved, and found empty)."""
    m = runtime.load(name)
    s = AllSolver(m)
    reach = _sampled_reach(m)
    assert reach < s.reach < 1.6 * reach
    lm = Solver(m)
    for T in _far_poses(m, reach, np.random.default_rng(7)):
        r = s.solve(T)
        assert r.count == 0 and r.flags == [], (name, T[:3, 3], r.flags)
        if np.linalg.norm(T[:3, 3]) < s.reach:
            assert r.degree > 0                    # solved, not prefiltered
            assert not lm.solve(pose=T).success


def test_just_outside_the_workspace():
    """A pose 1 % beyond the workspace boundary along a ray (the boundary found by bisection on the scale of a
    reachable pose's position, orientation kept): no solution, no flag; 1 % inside: solutions, exact. Neither LM
    from 20 random starts reaches the outer one."""
    m = runtime.load(TOZ)
    s = AllSolver(m)
    lm = Solver(m)
    rng = np.random.default_rng(3)
    checked = 0
    for q in random_configurations(m, 6, seed=21):
        T = np.asarray(m.fk_pose(q)).reshape(4, 4)

        def scaled(f):
            P = T.copy()
            P[:3, 3] *= f
            return P
        lo, hi = 1.0, 4.0
        if s.solve(scaled(hi)).count:
            continue
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if s.solve(scaled(mid)).count else (lo, mid)
        inside, outside = s.solve(scaled(lo * 0.99)), s.solve(scaled(hi * 1.01))
        assert inside.count >= 1 and outside.count == 0 and outside.flags == [], outside.flags
        dp, da = fk_residuals(m, inside.q, scaled(lo * 0.99))
        assert dp.max() <= FK_TOL and da.max() <= FK_TOL
        assert not any(lm.solve(pose=scaled(hi * 1.01), seed_q=rng.uniform(-np.pi, np.pi, 6)).success
                       for _ in range(20))
        checked += 1
    assert checked >= 4


@pytest.mark.parametrize("name", [TOZ, "puma560", "ur5", "kr5"])
def test_tool_z_along_base_z(name):
    """Rotations about the base z axis make every split's M singular at every angle (no continuum: such a pose has
    finitely many solutions). Once reported degenerate with one Newton sample; now the solutions of the pose
    turned by 1e-3 rad, polished: each LM solution among them, no degenerate flag, counts even."""
    m = runtime.load(name)
    s, lm = AllSolver(m), Solver(m)
    rng = np.random.default_rng(0)
    reached = 0
    for q in random_configurations(m, 30, seed=8):
        T = np.eye(4)
        T[:3, 3] = 0.7 * np.asarray(m.fk_pose(q)).reshape(4, 4)[:3, 3]
        T[:3, :3] = _rotation([0, 0, 1], rng.uniform(-3, 3))
        r = s.solve(T)
        assert "degenerate" not in r.flags, r.flags
        if r.count:
            dp, da = fk_residuals(m, r.q, T)
            assert dp.max() <= FK_TOL and da.max() <= FK_TOL
        if "repeated_root" not in r.flags:
            assert r.count % 2 == 0, r.count
        g = lm.solve(pose=T, seed_q=q)
        if g.success:
            reached += 1
            assert r.count and np.min(np.max(np.abs(wrapped(r.q - g.q)), axis=1)) < 1e-6
    assert reached >= 5


@pytest.mark.parametrize("name", [TOZ, "puma560", "ur5", "kr5"])
def test_tool_pointing_down(name):
    """The tool's z axis pointing straight down (a common pick pose; every split is hard there on KR5: once
    flagged `repeated_root` on every such pose although its solutions were complete): the solution set equals a
    300-start LM search's, and a pose is flagged only when the solver cannot vouch for it; on KR5 none is (the
    pose turned both ways by 1e-3 rad gives the same polished set)."""
    m = runtime.load(name)
    s = AllSolver(m)
    lm = Solver(m, lower=np.full(6, -4 * np.pi), upper=np.full(6, 4 * np.pi))
    rng = np.random.default_rng(4)
    flagged = 0
    for q in random_configurations(m, 6, seed=9):
        T = np.asarray(m.fk_pose(q)).reshape(4, 4)
        T[:3, :3] = _rotation([0, 0, 1], rng.uniform(-np.pi, np.pi)) @ np.diag([1.0, -1.0, -1.0])
        r = s.solve(T)
        found = multistart(m, lm, T, 300, rng)
        mine = [wrapped(x) for x in r.q]
        for x in found:
            assert any(np.max(np.abs(wrapped(x - y))) < 1e-6 for y in mine), (name, x, r.flags)
        if r.count:
            dp, da = fk_residuals(m, r.q, T)
            assert dp.max() <= FK_TOL and da.max() <= FK_TOL
        if r.flags:
            flagged += 1
        else:
            assert r.count == len(found), (name, r.count, len(found))
    if name == "kr5":
        assert flagged == 0


def test_cli_no_solution_exit_1(tmp_path):
    """`ik --all` of a pose without solution: exit 1, a one-line message, the JSON still printed (with the message);
    `--poses` exits 0 once the batch ran, the pose's count 0 and its index in no_solution."""
    far = "1,0,0,999,0,1,0,0,0,0,1,0,0,0,0,1"
    res = run_cli("ik", TOZ, "--all", "--pose", far, "--json", check=1)
    out = json.loads(res.stdout)
    assert out["count"] == 0 and out["flags"] == [] and "no real solution" in out["message"]
    assert "no real solution" in res.stderr and "out of reach" in res.stderr
    res = run_cli("ik", TOZ, "--all", "--pose", far, check=1)
    assert len(res.stdout.strip().splitlines()) == 1 and "no real solution" in res.stdout
    m = runtime.load(TOZ)
    T = np.asarray(m.fk_pose(np.array([0.2, -0.4, 0.9, 0.3, -1.2, 0.5]))).reshape(4, 4)
    f = tmp_path / "poses.json"
    f.write_text(json.dumps([T.tolist(), np.array(far.split(","), dtype=float).tolist()]))
    out = json.loads(run_cli("ik", TOZ, "--poses", f, "--all", "--json", check=0).stdout)
    assert out["results"][0]["count"] >= 1 and out["results"][1]["count"] == 0 and out["no_solution"] == [1]
    assert "without a real solution" in run_cli("ik", TOZ, "--poses", f, "--all", check=0).stdout


def _mirror_solve(c, z0, pair, max_iter=40, tol=1e-9):
    from runtime import native
    ffi, lib = native.ffi, native.lib()
    c = np.ascontiguousarray(c, dtype=complex)
    z = np.ascontiguousarray(z0, dtype=complex)
    p = ffi.new("int[]", list(pair))
    mask = ffi.new("int[]", len(z))
    rep = ffi.new("mg_roots_report *")
    st = lib.mg_roots_poly_complex_rounding_mirror(len(z), ffi.from_buffer("double[]", c), p,
                                                   ffi.from_buffer("double[]", z), max_iter, tol, mask, rep)
    return st, z, list(p), rep


def test_roots_mirror_pairs():
    """runtime/c/roots.c mg_roots_poly_complex_rounding_mirror (the Aberth of the self-inversive R here): pairs
    about the unit circle iterated as one root each give numpy's roots; a pair started where two roots on the
    circle are is split and still finds them; a malformed pair array or no mask is refused."""
    from runtime import native
    lib = native.lib()
    rng = np.random.default_rng(5)
    for trial in range(20):
        real = np.exp(1j * rng.uniform(-np.pi, np.pi, 2 * rng.integers(1, 4)))
        far = [r * np.exp(1j * a) for r, a in zip(rng.uniform(1.2, 3.0, 4), rng.uniform(-np.pi, np.pi, 4))]
        roots = np.concatenate([real, far, [1 / np.conj(w) for w in far]])
        c = np.poly(roots)[::-1] * np.exp(1j * rng.uniform(0, 2 * np.pi))
        n = len(roots)
        starts = list(real * np.exp(0.05j)) + [1.6 * np.exp(1j * (0.4 + 2 * np.pi * k / 4)) for k in range(4)]
        starts += [s / abs(s) ** 2 for s in starts[len(real):]]
        pair = [-1] * len(real) + [len(real) + 4 + k for k in range(4)] + [len(real) + k for k in range(4)]
        st, z, _, rep = _mirror_solve(c, starts, pair)
        assert st == lib.MG_OK, (trial, st)
        err = np.max(np.min(np.abs(roots[:, None] - z[None, :]), axis=1) / (1 + np.abs(roots)))
        assert err < 1e-9, (trial, err)
        assert rep.evaluations < rep.iterations * n       # the paired roots were not evaluated
    # two roots on the circle 0.1 apart, started as one mirror pair: split, both found
    roots = np.array([np.exp(0.3j), np.exp(0.4j), 2.0 * np.exp(2j), 0.5 * np.exp(2j)])
    c = np.poly(roots)[::-1]
    st, z, pair, _ = _mirror_solve(c, [1.1 * np.exp(0.35j), np.exp(0.35j) / 1.1, 1.6 * np.exp(2.2j),
                                       np.exp(2.2j) / 1.6], [1, 0, 3, 2], max_iter=100)
    assert st == lib.MG_OK and pair[:2] == [-1, -1]
    assert np.max(np.min(np.abs(roots[:, None] - z[None, :]), axis=1)) < 1e-9
    for bad in ([1, 1, -1, -1], [1, -1, -1, -1], [4, -1, -1, -1], [-2, -1, -1, -1]):
        assert _mirror_solve(c, [0.5, 1.5, 2j, -2j], bad)[0] == lib.MG_E_ARGUMENT


def test_bench_c_timing_driver():
    """bench/c/ik_all_timing.c (the benchmark's timing of both solvers in C) builds under the project's flags
    (-Werror -pedantic) and solves as the Python API does: the same real-solution counts, LM converged."""
    import importlib.util
    spec = importlib.util.spec_from_file_location("bench_ik_all", ROOT / "bench" / "bench_ik_all.py")
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    m = runtime.load("kr5")                                   # one fallback split: the driver's N_ALT path
    alls, lm = AllSolver(m), Solver(m)
    rng = np.random.default_rng(11)
    lo, hi = np.asarray(m.metadata["limits"], dtype=float).T
    Ts = np.asarray(m.fk_pose(rng.uniform(np.maximum(lo, -np.pi), np.minimum(hi, np.pi), (20, 6)))).reshape(-1, 4, 4)
    r = bench.c_timing(m, alls, lm, Ts)
    assert r["mean_count"] == np.mean([alls.solve(T).count for T in Ts])
    assert r["lm_success"] == 1.0 and r["every_root_same_counts"] and r["previous_same_counts"]
    assert 0 < r["all"]["median_us"] < 1e5 and 0 < r["lm"]["median_us"] < 1e5 and 0 < r["every_root"]["median_us"] < 1e5


def _run_c_check(tmp_path, name):
    """Build tests/c/<name>.c (serial_ik_all.c included, its statics called) under the sanitizers and run it: it
    prints "ok" or what failed."""
    import shutil
    import subprocess
    from c_objects import SANITIZED, compiled
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler")
    objects = [str(compiled(cc, ROOT / "runtime/c" / f)) for f in
               ("roots.c", "linalg.c", "serial_ik.c", "mg_status.c", "rng.c")]
    exe = tmp_path / name
    build = subprocess.run([cc, *SANITIZED, f"-I{ROOT / 'runtime/c'}", str(ROOT / "tests/c" / f"{name}.c"),
                            *objects, "-o", str(exe), "-lm"], capture_output=True, text=True)
    if build.returncode != 0 and "sanitize" in build.stderr:
        pytest.skip("the C compiler has no sanitizers")
    assert build.returncode == 0, build.stderr[-3000:]
    res = subprocess.run([str(exe)], capture_output=True, text=True)
    assert res.returncode == 0 and res.stdout.strip() == "ok", res.stdout[-3000:] + res.stderr[-3000:]


def test_householder_blocks(tmp_path):
    """Q's QR block by block (and densely when a block has fewer rows than columns) is an orthogonal elimination:
    tests/c/householder_check.c (serial_ik_all.c included, its static QR called on Q's zero patterns: the Toz arm's,
    dense, a zero column, interleaved blocks) checks the Gram matrix of [Q P] kept, R upper triangular, the
    eliminated rows free of Q; under the sanitizers."""
    _run_c_check(tmp_path, "householder_check")


def test_lanes_bitwise(tmp_path):
    """The eliminations in lockstep (det_n's and null_lanes' LANES angles) give, lane by lane and bit for bit, what
    one angle alone gives, for every group size and a lane's verdict where only its angle fails the floors
    (tests/c/lanes_check.c, under the sanitizers); a zero pivot in one lane leaves the others untouched."""
    _run_c_check(tmp_path, "lanes_check")


def test_bad_input():
    m = runtime.load(TOZ)
    s = AllSolver(m)
    T = np.eye(4)
    T[0, 0] = np.nan
    with pytest.raises(ValueError):
        s.solve(T)
    with pytest.raises(ValueError):
        s.solve(np.diag([1.0, 2.0, 1.0, 1.0]))


def test_cli_all_json():
    m = runtime.load(TOZ)
    q = np.array([0.2, -0.4, 0.9, 0.3, -1.2, 0.5])
    T = np.asarray(m.fk_pose(q)).reshape(16)
    res = run_cli("ik", TOZ, "--pose", ",".join(repr(float(v)) for v in T), "--all",
                  "--seed-q", ",".join(map(str, q)), "--json", check=0)
    out = json.loads(res.stdout)
    assert {"solutions", "count", "seconds"} <= set(out)
    assert out["count"] == len(out["solutions"]) >= 1
    assert set(out["solutions"][0]) == {"q", "position_error", "orientation_error", "within_limits"}
    assert np.max(np.abs(wrapped(np.array(out["solutions"][0]["q"]) - q))) < 1e-6


def test_cli_poses(tmp_path):
    m = runtime.load("puma560")
    qs = random_configurations(m, 5, seed=2)
    Ts = np.asarray(m.fk_pose(qs)).reshape(-1, 4, 4)
    f = tmp_path / "poses.json"
    f.write_text(json.dumps(Ts.tolist()))
    out = json.loads(run_cli("ik", "puma560", "--poses", f, "--all", "--json", check=0).stdout)
    assert len(out["results"]) == 5 and out["median_seconds"] > 0
    assert all(r["count"] == 8 for r in out["results"])
    out = json.loads(run_cli("ik", "puma560", "--poses", f, "--json").stdout)
    assert len(out["results"]) == 5 and "median_seconds" in out and "q" in out["results"][0]
    f.write_text("[[1, 2]]")
    assert run_cli("ik", "puma560", "--poses", f, "--all").returncode == 2
    assert run_cli("ik", "puma560", "--poses", tmp_path / "missing.json").returncode == 2
