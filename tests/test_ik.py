"""Numeric IK (runtime/c/serial_ik.c through runtime/serial/ik.py and `mechgen ik`): FK -> IK round trips on the paper's arm and
on other arms from model files (prismatic joints, n != 6, joint limits), singular configurations, unreachable
targets, nearest-solution behaviour, and the rotation-vector helper against SciPy."""
from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import runtime
from runtime import native
from runtime.serial.ik import Solver

from conftest import ROOT, ZOO, run_cli, zoo

TOZ = "toz2017_offset_wrist"
N_RANDOM = 1000
TOL = 1e-9


@pytest.fixture(scope="module")
def toz():
    return Solver(runtime.load(TOZ))


def random_q(solver, count, seed):
    rng = np.random.default_rng(seed)
    return rng.uniform(solver.lower, solver.upper, (count, solver.n))


def check_solutions(solver, batch, targets, pose):
    """Every reported success really reaches its target; q finite and within limits."""
    assert np.all(np.isfinite(batch.q))
    assert np.all(batch.q >= solver.lower - 1e-12) and np.all(batch.q <= solver.upper + 1e-12)
    ok = batch.success
    T = solver.model.fk_pose(batch.q[ok])
    p_err = np.linalg.norm(T[:, :3, 3] - (targets[ok, :3, 3] if pose else targets[ok]), axis=1)
    assert np.all(p_err < TOL), p_err.max()
    np.testing.assert_allclose(p_err, batch.position_error[ok], rtol=0, atol=1e-12)
    if pose:
        R_err = np.einsum("nij,nkj->nik", targets[ok, :3, :3], T[:, :3, :3])
        angle = np.linalg.norm(Rotation.from_matrix(R_err).as_rotvec(), axis=1)
        assert np.all(angle < TOL), angle.max()


def test_position_round_trip_1000_random(toz):
    q = random_q(toz, N_RANDOM, 1)
    p = toz.model.fk_position(q)
    b = toz.solve_batch(p)
    assert b.success.mean() >= 0.999
    check_solutions(toz, b, p, pose=False)


def test_pose_round_trip_1000_random(toz):
    q = random_q(toz, N_RANDOM, 2)
    T = toz.model.fk_pose(q)
    b = toz.solve_batch(T)
    assert b.success.mean() >= 0.999
    assert np.all(b.orientation_error[b.success] < TOL)
    check_solutions(toz, b, T, pose=True)


def test_batch_equals_single_solves_and_is_deterministic(toz):
    T = toz.model.fk_pose(random_q(toz, 20, 3))
    b1, b2 = toz.solve_batch(T), toz.solve_batch(T)
    np.testing.assert_array_equal(b1.q, b2.q)
    for i in range(len(T)):
        r = toz.solve(pose=T[i])
        np.testing.assert_array_equal(r.q, b1.q[i])
        assert r.success == b1.success[i] and r.iterations == b1.iterations[i]


def test_per_target_seeds(toz):
    """(N, n) seeds: starting at the answer converges at once to it."""
    q = random_q(toz, 50, 4)
    b = toz.solve_batch(toz.model.fk_pose(q), seed_q=q)
    assert b.success.all()
    np.testing.assert_allclose(b.q, q, atol=1e-12)
    assert np.all(b.iterations == 0)


def test_nearest_solution_to_seed_for_redundant_position(toz):
    """Position only on 6 joints: a 3-D family of solutions. The answer is no farther from the seed than the
    known solution q_true (and in practice much nearer), for seeds near q_true."""
    rng = np.random.default_rng(5)
    q_true = random_q(toz, 200, 6) * 0.8
    seeds = q_true + rng.normal(0, 0.1, q_true.shape)
    b = toz.solve_batch(toz.model.fk_position(q_true), seed_q=seeds)
    assert b.success.all()
    d_found = np.linalg.norm(b.q - seeds, axis=1)
    d_true = np.linalg.norm(q_true - seeds, axis=1)
    assert np.all(d_found <= d_true + 1e-9)
    assert np.median(d_found / d_true) < 0.8
    # without the nearest-solution step the plain LM answer is farther
    plain = toz.solve_batch(toz.model.fk_position(q_true), seed_q=seeds, nearest=0)
    assert np.all(d_found <= np.linalg.norm(plain.q - seeds, axis=1) + 1e-9)


def test_without_the_fused_kernel(toz):
    """A robot without fk_pose_jacobian (NULL: fk_pose at trial points, jacobian_geometric at accepted ones)
    solves the same poses and positions as with it, to the same tolerance."""
    q = random_q(toz, 200, 12)
    T = toz.model.fk_pose(q)
    plain = Solver(toz.model)
    plain._robot.fk_pose_jacobian = native.ffi.NULL
    for targets, pose in ((T, True), (np.ascontiguousarray(T[:, :3, 3]), False)):
        fused, sep = toz.solve_batch(targets), plain.solve_batch(targets)
        assert sep.success.mean() >= 0.99 and fused.success.mean() >= 0.99
        check_solutions(plain, sep, targets, pose=pose)
        same = fused.success & sep.success
        assert abs(np.median(sep.iterations[same]) - np.median(fused.iterations[same])) <= 1


def test_default_seed_is_home(toz):
    p = toz.model.fk_position(np.array([0.3, -0.2, 0.4, 0.1, 0.2, 0.0]))
    a, b = toz.solve(position=p), toz.solve(position=p, seed_q=toz.home)
    np.testing.assert_array_equal(a.q, b.q)


@pytest.mark.parametrize("q_sing", [
    [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],                  # home: the arm's joint axes line up (rank 5)
    [0.4, 0.0, 0.0, 0.0, 0.0, -0.3],                 # the same family, other base and tool angles
    [0.0, np.pi / 2, 0.0, 0.0, 0.0, 0.0],            # rank 5
    [0.5, 0.0, 0.0, np.pi / 2, 0.0, 0.2],            # rank 5
    [0.0, 0.0, np.pi / 2, 0.0, 0.0, 0.0],            # rank 4: two singular values vanish
])
@pytest.mark.parametrize("offset", [0.0, 1e-7, 1e-4])
def test_at_and_next_to_singularities(toz, q_sing, offset):
    q = np.array(q_sing) + offset * np.array([1, -1, 1, -1, 1, -1])
    J = toz.model.jacobian_geometric(q)
    if offset == 0.0:
        assert np.linalg.svd(J, compute_uv=False)[-1] < 1e-9   # really singular
    T = toz.model.fk_pose(q)
    for seed in (None, q, q + 0.05):
        r = toz.solve(pose=T, seed_q=seed)
        assert r.success and r.position_error < TOL and r.orientation_error < TOL
        rp = toz.solve(position=T[:3, 3], seed_q=seed)
        assert rp.success and rp.position_error < TOL


def test_outside_workspace_fails_cleanly(toz):
    far = np.array([[1000.0, 0, 0], [0, 0, -800.0], [0, 600.0, 300.0]])
    b = toz.solve_batch(far)
    assert not b.success.any()
    assert np.all(np.isfinite(b.q)) and np.all(np.isfinite(b.position_error))
    # the best residual is the distance to the workspace: at least |p| minus the arm's reach
    reach = 200 + 120 + 50 + 50 + 50 + 40
    assert np.all(b.position_error >= np.linalg.norm(far, axis=1) - reach - 1e-9)
    T = np.eye(4)
    T[:3, 3] = far[0]
    r = toz.solve(pose=T)
    assert not r.success and np.isfinite(r.position_error) and np.all(np.isfinite(r.q))


def test_reachable_position_unreachable_orientation(toz):
    """A position the arm reaches at its stretched limit with an orientation it cannot have there."""
    q = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    T = toz.model.fk_pose(q)
    T[:3, :3] = Rotation.from_euler("x", np.pi / 2).as_matrix() @ T[:3, :3]
    T[:3, 3] *= 1.2
    r = toz.solve(pose=T)
    assert not r.success and np.isfinite(r.position_error) and np.isfinite(r.orientation_error)


def test_non_finite_and_non_rigid_inputs_never_give_nan(toz):
    with pytest.raises(ValueError):
        toz.solve(position=[np.nan, 0, 0])
    with pytest.raises(ValueError):
        toz.solve(pose=np.diag([2.0, 1, 1, 1]))
    # the C entry point directly: MG_E_ARGUMENT, q finite (the seed projected into the limits)
    lib, ffi = native.lib(), native.ffi
    q, res = np.empty(6), ffi.new("mg_serial_ik_result *")
    target = np.array([np.inf, 0, 0])
    seed = np.array([np.nan, 0, 0, 0, 0, 10.0])
    status = lib.mg_serial_ik_solve(toz._robot, ffi.NULL, 3, ffi.from_buffer("double[]", target),
                             ffi.from_buffer("double[]", seed), ffi.from_buffer("double[]", q), res)
    assert status == lib.MG_E_ARGUMENT and res.success == 0 and np.all(np.isfinite(q))
    assert np.all(q >= toz.lower) and np.all(q <= toz.upper)


def test_rotation_vector_matches_scipy():
    lib, ffi = native.lib(), native.ffi
    rng = np.random.default_rng(7)
    axes = rng.normal(size=(400, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    angles = np.concatenate([rng.uniform(0, np.pi, 300), [0, 1e-12, 1e-8, np.pi - 1e-9, np.pi - 1e-6] * 20])
    for w_true in axes * angles[:, None]:
        R = np.ascontiguousarray(Rotation.from_rotvec(w_true).as_matrix())
        w = np.empty(3)
        lib.mg_rotation_vector(ffi.from_buffer("double[]", R), ffi.from_buffer("double[]", w))
        ref = Rotation.from_matrix(R).as_rotvec()
        if np.linalg.norm(ref) > np.pi - 1e-5:        # near pi, w and -w are the same rotation
            assert min(np.linalg.norm(w - ref), np.linalg.norm(w + ref)) < 1e-6
        else:
            np.testing.assert_allclose(w, ref, atol=1e-12)


def test_joint_limits_respected_on_puma560():
    s = Solver(runtime.load("puma560"))
    q = random_q(s, 300, 8)
    T = s.model.fk_pose(q)
    b = s.solve_batch(T)
    assert b.success.mean() >= 0.99
    check_solutions(s, b, T, pose=True)


ARMS = sorted(p.stem for p in ZOO.glob("ik_test_*.toml"))   # tests/models: planar, RRP, 7R, 16 joints, ...


@pytest.fixture(scope="module", params=ARMS)
def arm(request):
    return Solver(runtime.load(zoo(request.param)))


def test_other_arms_round_trip(arm):
    q = random_q(arm, 300, 9)
    p = arm.model.fk_position(q)
    b = arm.solve_batch(p)
    assert b.success.mean() >= 0.99
    check_solutions(arm, b, p, pose=False)
    if arm.n >= 6:
        T = arm.model.fk_pose(q)
        b = arm.solve_batch(T)
        assert b.success.mean() >= 0.99
        check_solutions(arm, b, T, pose=True)


def test_cli_ik_position_and_pose():
    out = json.loads(run_cli("ik", TOZ, "--position", "21.1736,-57.2067,276.4353", "--json", check=0).stdout)
    neg = json.loads(run_cli("ik", TOZ, "--position=-48.0754,-119.2732,229.7840", "--json", check=0).stdout)
    assert neg["success"] and neg["position_error"] < TOL
    for key in ("q", "success", "position_error", "orientation_error", "iterations", "seconds"):
        assert key in out
    assert out["success"] is True and out["position_error"] < TOL and out["orientation_error"] is None
    assert out["seconds"] > 0
    s = Solver(runtime.load(TOZ))
    q = np.array(out["q"])
    np.testing.assert_allclose(s.model.fk_position(q), [21.1736, -57.2067, 276.4353], atol=TOL)

    T = s.model.fk_pose(np.array([0.4, -0.3, 0.8, 0.1, -0.6, 1.2]))
    pose = ",".join(repr(float(x)) for x in T.ravel())
    out = json.loads(run_cli("ik", TOZ, f"--pose={pose}", "--seed-q", "0.1,0,0,0,0,0", "--json", check=0).stdout)
    assert out["success"] and out["position_error"] < TOL and out["orientation_error"] < TOL
    np.testing.assert_allclose(s.model.fk_pose(np.array(out["q"])), T, atol=1e-9)


def test_cli_ik_alo_method():
    res = run_cli("ik", TOZ, "--position", "21.1736,-57.2067,276.4353", "--method", "alo", "--seed", "3", "--json")
    out = json.loads(res.stdout)
    assert res.returncode == (0 if out["success"] else 1)
    assert out["position_error"] < 20 and out["iterations"] == 80


def test_cli_ik_unreachable_exits_1():
    res = run_cli("ik", TOZ, "--position", "1000,0,0", "--json", check=1)
    out = json.loads(res.stdout)
    assert out["success"] is False and out["position_error"] > 400


@pytest.mark.parametrize("args", [
    ["--position", "1,2"],
    ["--position", "1,x,3"],
    ["--position", "1,nan,3"],
    ["--pose", "1,0,0,0"],
    ["--pose", ",".join(["2"] + ["0"] * 4 + ["1"] + ["0"] * 4 + ["1"] + ["0"] * 4 + ["1"])],
    ["--position", "1,2,3", "--seed-q", "0,0"],
    ["--pose", ",".join(["1"] + ["0"] * 4 + ["1"] + ["0"] * 4 + ["1"] + ["0"] * 4 + ["1"]), "--method", "alo"],
    ["--position", "1,2,3", "--method", "alo", "--seed-q", "0,0,0,0,0,0"],
    ["--position", "1,2,3", "--tol", "-1"],
])
def test_cli_ik_malformed_exits_2(args):
    res = run_cli("ik", TOZ, *args, check=2)
    assert "error" in res.stderr and "Traceback" not in res.stderr


def test_c_solvers_clean_under_sanitizers(tmp_path):
    """runtime/c/serial_ik.c and alo.c with AddressSanitizer and UBSan: the LM driver of the benchmark on random, singular
    and unreachable targets, and an ALO study that must give the shared library's answers digit for digit."""
    import shutil
    import subprocess
    from c_objects import SANITIZED, compiled
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler")
    s = Solver(runtime.load(TOZ))
    name, generated, root = s.model.name, s.model.directory / f"{s.model.name}.c", ROOT
    flags = [*SANITIZED, f"-I{root / 'runtime/c'}", f"-DFK_POSE={name}_fk_pose", f"-DFK_POSITION={name}_fk_position",
             f"-DJACOBIAN={name}_jacobian_geometric", f"-DFK_POSE_JACOBIAN={name}_fk_pose_jacobian"]
    probe = subprocess.run([cc, *flags, "-x", "c", "-", "-o", str(tmp_path / "probe")],
                           input="int main(void){return 0;}", capture_output=True, text=True)
    if probe.returncode != 0:
        pytest.skip("the C compiler has no sanitizers")
    # every source once, at -O0 (the sanitizers check as much there; -O1 takes five times as long; shared with
    # the other sanitizer tests, tests/c_objects.py), linked twice
    sources = [root / "runtime/c" / f for f in ("serial_ik.c", "serial_alo_study.c", "alo.c", "rng.c", "mg_status.c")]
    objects = [str(compiled(cc, src)) for src in [*sources, generated]]
    env = {**os.environ, "ASAN_OPTIONS": "detect_leaks=0"}
    for driver in ("bench/c/ik_timing.c", "tests/c/alo_check.c"):
        subprocess.run([cc, *flags, str(root / driver), *objects, "-o", str(tmp_path / Path(driver).stem), "-lm"],
                       check=True, capture_output=True)

    q = np.vstack([random_q(s, 30, 10), np.zeros(6), [0, 0, np.pi / 2, 0, 0, 0]])
    poses = s.model.fk_pose(q)
    poses[-3, :3, 3] = [1000.0, 0, 0]                         # unreachable
    for dim, targets in ((6, poses), (3, np.ascontiguousarray(poses[:, :3, 3]))):
        inp, out = tmp_path / "in.bin", tmp_path / "out.bin"
        np.concatenate([s.lower, s.upper, s.revolute.astype(float), s.home, targets.ravel()]).tofile(inp)
        res = subprocess.run([str(tmp_path / "ik_timing"), str(dim), "6", str(len(targets)), "1", str(inp),
                              str(out)], capture_output=True, text=True, env=env)
        assert res.returncode == 0, res.stderr[-3000:]
        r = np.fromfile(out).reshape(len(targets), 11)
        assert np.all(np.isfinite(r))
        assert r[-3, 1] == 0 and r[:, 1].sum() == len(targets) - 1
    # the seed-table path (pose problem; position problem without the nearest step)
    s.set_seed_table(64)
    np.concatenate([[64], s._seed_q.ravel(), s._seed_pose.ravel()]).tofile(tmp_path / "seeds.bin")
    for dim, nearest, targets in ((6, "1", poses), (3, "0", np.ascontiguousarray(poses[:, :3, 3]))):
        np.concatenate([s.lower, s.upper, s.revolute.astype(float), s.home, targets.ravel()]).tofile(inp)
        res = subprocess.run([str(tmp_path / "ik_timing"), str(dim), "6", str(len(targets)), nearest, str(inp),
                              str(out), "-", str(tmp_path / "seeds.bin")], capture_output=True, text=True, env=env)
        assert res.returncode == 0, res.stderr[-3000:]
        r = np.fromfile(out).reshape(len(targets), 11)
        assert np.all(np.isfinite(r))
        assert r[-3, 1] == 0 and r[:, 1].sum() == len(targets) - 1

    target = s.model.metadata["targets"][0]["position"]
    res = subprocess.run([str(tmp_path / "alo_check"), *map(repr, target), "3", "42"], capture_output=True,
                         text=True, env=env)
    assert res.returncode == 0, res.stderr[-3000:]
    errors = np.array([float(x) for x in res.stdout.split()])
    np.testing.assert_array_equal(errors, s.alo_study(target, runs=3, seed=42)[0])


# ---- the seed table (mg_serial_ik_robot.n_seeds / seed_q / seed_pose, Solver(seed_table=K)) ---------------------------

@pytest.fixture(scope="module")
def toz_table():
    return Solver(runtime.load(TOZ), seed_table=64)


def test_seed_table_solves_the_same_targets(toz, toz_table):
    """With the table the pose problem (and the position problem without `nearest`) starts elsewhere and may find
    another solution, but every reachable target is still solved to the tolerance."""
    q = random_q(toz, 500, 20)
    T = toz.model.fk_pose(q)
    plain, table = toz.solve_batch(T), toz_table.solve_batch(T)
    assert table.success.mean() >= 0.999 and plain.success.mean() >= 0.999
    check_solutions(toz_table, table, T, pose=True)
    p = np.ascontiguousarray(T[:, :3, 3])
    b = toz_table.solve_batch(p, nearest=0)
    assert b.success.mean() >= 0.999
    check_solutions(toz_table, b, p, pose=False)
    # the nearest-to-seed mode ignores the table: the same answers as without it
    b1, b2 = toz.solve_batch(p[:100]), toz_table.solve_batch(p[:100])
    np.testing.assert_array_equal(b1.q, b2.q)


def test_seed_table_is_deterministic(toz):
    T = toz.model.fk_pose(random_q(toz, 50, 21))
    s1, s2 = Solver(toz.model, seed_table=128), Solver(toz.model, seed_table=128)
    np.testing.assert_array_equal(s1._seed_q, s2._seed_q)
    b1, b2, b3 = s1.solve_batch(T), s1.solve_batch(T), s2.solve_batch(T)
    np.testing.assert_array_equal(b1.q, b2.q)
    np.testing.assert_array_equal(b1.q, b3.q)
    np.testing.assert_array_equal(b1.iterations, b3.iterations)
    for i in range(0, len(T), 10):
        r = s1.solve(pose=T[i])
        np.testing.assert_array_equal(r.q, b1.q[i])
    s1.set_seed_table(0)   # off again: today's answers
    np.testing.assert_array_equal(s1.solve_batch(T).q, toz.solve_batch(T).q)


def test_seed_table_keeps_a_seed_that_is_nearer(toz_table):
    """A seed at the answer is nearer the target than any table entry: no step is taken."""
    q = random_q(toz_table, 50, 22)
    b = toz_table.solve_batch(toz_table.model.fk_pose(q), seed_q=q)
    assert b.success.all() and np.all(b.iterations == 0)
    np.testing.assert_allclose(b.q, q, atol=1e-12)


def test_seed_table_on_puma560_and_unreachable():
    s = Solver(runtime.load("puma560"), seed_table=64)
    assert np.all(s._seed_q >= s.lower) and np.all(s._seed_q <= s.upper)
    T = s.model.fk_pose(random_q(s, 300, 8))
    b = s.solve_batch(T)
    assert b.success.mean() >= 0.99
    check_solutions(s, b, T, pose=True)
    far = np.eye(4)
    far[:3, 3] = [1e4, 0, 0]
    r = s.solve(pose=far)
    assert not r.success and np.all(np.isfinite(r.q)) and np.isfinite(r.position_error)
