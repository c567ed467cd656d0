"""Truss, round two: degenerate poses, exit codes, the all-C path against the LAPACK one, warm starts."""
import warnings

import numpy as np
import pytest
from scipy.optimize import least_squares

import runtime
from runtime.vgt import solver as vgt
from conftest import run_cli, run_json

Z0 = 30 * np.sqrt(6)          # the regular home pose's height: three regular octahedra


def home(dz=0.0, y=2.5 * np.sqrt(3)):
    a = np.radians(-60)
    T = np.eye(4)
    T[:3, :3] = [[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]]
    T[:3, 3] = [-7.5, y, Z0 + dz]
    return T


@pytest.fixture(scope="module")
def model():
    return runtime.load("xu2001_triple_octahedron")


@pytest.fixture(scope="module")
def solver(model):
    return vgt.Solver(model)


def _least_squares_real(model, T, n=60, seed=0):
    """Real solutions of (3) by SciPy's least squares from random starts (independent of the solver's own
    multistart): the converged ones, residual < 1e-9 mm."""
    rng = np.random.default_rng(seed)
    out = []
    for q0 in rng.uniform(-np.pi, np.pi, size=(n, 6)):
        f = lambda q: model.constraint_residual(T, q)[0]
        r = least_squares(f, q0, jac=lambda q: model.constraint_residual(T, q)[1], xtol=1e-15, ftol=1e-15,
                          gtol=1e-15, max_nfev=200)
        if np.max(np.abs(f(r.x))) < 1e-9:
            out.append(r.x)
    return np.array(out)


@pytest.mark.parametrize("T", [home(), home(-1.0, 4.33), home(-0.5, 4.33), home(0.1, 4.33)],
                         ids=["regular-home", "dz=-1", "dz=-0.5", "dz=+0.1"])
def test_singular_family_reported_degenerate(model, solver, T):
    """The regular home pose and the family Rz(-60 deg), p = (-7.5, 4.33, z0 + dz): eq (3) has real
    solutions with a singular Jacobian (least squares finds them); the solver says degenerate, never
    'no real solution', and lists real configurations of residual < 1e-9 mm, at most 128."""
    ref = _least_squares_real(model, T)
    assert len(ref) > 0
    sv = [np.linalg.svd(model.constraint_residual(T, q)[1], compute_uv=False) for q in ref]
    assert min(s[-1] / s[0] for s in sv) < 1e-6           # singular: a self-motion or a multiple root
    res = solver.solve(T)
    assert res.degenerate and res.complex_count is None and "self-motion" in res.message
    assert 0 < len(res.real) <= 128 and len(res.solutions) <= 128
    for s in res.real:
        r = model.constraint_residual(T, s.angles)[0]
        assert np.max(np.abs(r)) < 1e-9 and abs(np.max(np.abs(r)) - s.residual) < 1e-9
    # along a sampled self-motion the configurations really move (not one point repeated)
    moving = [s.angles for s in res.real if "self-motion" in s.note]
    assert len(moving) >= 10
    spread = np.max(np.abs(np.array(moving) - moving[0]))
    assert spread > 0.2


def test_generic_pose_not_degenerate(model, solver):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", vgt.PoseWarning)
        res = solver.solve(model.metadata["pose"])
    assert not res.degenerate and res.complex_count == 128 and len(res.solutions) == 128
    assert "multistart" not in res.stats and res.message == ""


def test_cli_degenerate_json(tmp_path):
    T = home()
    out = run_json("vgt", "xu2001_triple_octahedron", "--pose", ",".join(repr(float(v)) for v in T.ravel()),
                   "--no-plots")
    assert out["degenerate"] is True and "self-motion" in out["message"]
    assert 0 < out["real_count"] == len(out["real_solutions"]) <= 128
    assert out["complex_count"] is None and out["distinct_solutions"] is None
    assert max(s["residual"] for s in out["real_solutions"]) < 1e-9


def test_cli_exit_codes(tmp_path):
    far = "1,0,0,0,0,1,0,0,0,0,1,300,0,0,0,1"
    out = run_json("vgt", "xu2001_triple_octahedron", "--pose", far, "--no-plots", check=1)
    assert out["real_solutions"] == [] and out["real_count"] == 0 and "no real solution" in out["message"]
    res = run_cli("vgt", "xu2001_triple_octahedron", "--pose", far, "--no-plots")
    assert res.returncode == 1 and "no real solution" in res.stdout and "Traceback" not in res.stderr
    for bad in ("", " ", "1,,2"):
        res = run_cli("vgt", "xu2001_triple_octahedron", "--pose", bad)
        assert res.returncode == 2 and "--pose" in res.stderr and "Traceback" not in res.stderr


def _random_pose(rng):
    from scipy.spatial.transform import Rotation
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec(rng.normal(size=3) * 0.3).as_matrix()
    T[:3, 3] = [rng.normal() * 5, rng.normal() * 5, 55.0 + rng.normal() * 4]
    return T


@pytest.mark.parametrize("homotopy", [True, False], ids=["homotopy", "eliminant"])
def test_c_path_matches_lapack_path_on_random_poses(model, homotopy):
    """The all-C path (cold: the homotopy from the model pose's solutions, or Ehrlich-Aberth on det (18)
    and recovery in C) and the LAPACK-eigenvalue path give 128 distinct solutions and the same real ones
    on 17 random poses."""
    c, fast = vgt.Solver(model, method="c"), vgt.Solver(model, method="fast")
    c.homotopy = homotopy
    rng = np.random.default_rng(101)
    # the first pose needed the second Ehrlich-Aberth round (127 distinct after the first)
    for T in [_random_pose(np.random.default_rng(13))] + [_random_pose(rng) for _ in range(16)]:
        a, b = c.solve(T), fast.solve(T)
        assert len(a.solutions) == len(b.solutions) == 128 and not a.degenerate
        assert a.stats["start"] == ("homotopy" if homotopy else "seed")
        ka = np.array([s.angles for s in a.real]).reshape(-1, 6)
        kb = np.array([s.angles for s in b.real]).reshape(-1, 6)
        assert ka.shape == kb.shape and (ka.size == 0 or np.max(np.abs(ka - kb)) < 1e-8)
        assert all(s.residual < 1e-12 for s in a.real)


def test_c_eliminant_roots_are_the_eigenvalues(model):
    """The C roots of det (18) (through Res(q, p) = lc^16 prod p(beta)) agree with LAPACK's eigenvalues
    of the companion linearisation at the simple roots."""
    s = vgt.Solver(model, method="c")
    T = _random_pose(np.random.default_rng(7))
    kr = vgt.rotate_k(model.biquadratic_coefficients(T), s.offsets)
    p, q = s.eliminant_pq(kr)
    roots, conv, rep = s.k.eliminant_roots(p, q, s.seed_roots(), 200, 1e-13)
    ev = vgt.companion_roots(vgt.sylvester_18(p, q), [16] * 4 + [4] * 16)
    # well-separated roots only: next to a cluster LAPACK's eigenvalues are the less accurate ones
    simple = [e for e in ev if np.sum(np.abs(ev - e) < 0.1 * (1 + abs(e))) == 1]
    assert len(simple) > 20
    for e in simple:
        assert np.min(np.abs(roots - e)) < 1e-8 * (1 + abs(e))


def test_warm_start_along_a_trajectory(model):
    """Solutions continued from the previous pose (no eliminant) equal a cold solve's, pose by pose."""
    c, fast = vgt.Solver(model, method="c"), vgt.Solver(model, method="fast")
    T0 = _random_pose(np.random.default_rng(3))
    prev = c.solve(T0)
    starts = []
    for i in range(1, 9):
        T = T0.copy()
        T[:3, 3] += [0.05 * i, -0.03 * i, 0.1 * i]
        prev = c.solve(T, warm=prev)
        starts.append(prev.stats["start"])
        if i % 4 == 0:
            ref = fast.solve(T)
            ka = np.array([s.angles for s in prev.real]).reshape(-1, 6)
            kb = np.array([s.angles for s in ref.real]).reshape(-1, 6)
            assert len(prev.solutions) == 128 and ka.shape == kb.shape and np.max(np.abs(ka - kb)) < 1e-8
    # a path that fails or meets another sends that pose to the homotopy from the previous pose (or, should
    # that lose paths, to the eliminant from the previous roots): still right
    assert starts.count("continued") >= 3 and set(starts) <= {"continued", "homotopy", "warm"}


def _c_solutions_equal(za, zb):
    """Two lists of solutions (rotated half-angles) are the same set (compared as exp(2i atan z))."""
    fa, fb = (np.exp(2j * np.arctan(z)) for z in (za, zb))
    return len(fa) == len(fb) and all(np.min(np.max(np.abs(fb - x), axis=1)) < 1e-7 for x in fa)


def test_homotopy_gives_the_eliminants_solutions(model):
    """mg_vgt_solve_homotopy from the model pose's 128 solutions: at random poses the same 128 solutions as
    the eliminant's recovery, each a solution of (4); the report counts the work."""
    s = vgt.Solver(model, method="c")
    s.seed_roots()
    kr0, z0 = s._seed_z
    rng = np.random.default_rng(23)
    for _ in range(4):
        kr = vgt.rotate_k(model.biquadratic_coefficients(_random_pose(rng)), s.offsets)
        z, rep = s.k.homotopy(kr0, z0, kr)
        assert rep["status"] == 0 and rep["found"] == 128 and rep["failed"] == 0
        assert rep["steps"] >= 128 and rep["evaluations"] > 4 * rep["steps"] - 4 * rep["rejected"]
        assert np.max(s.k.residual(kr, z)) < 1e-9
        p, q = s.eliminant_pq(kr)
        y3, _, _ = s.k.eliminant_roots(p, q, s.seed_roots(), 100)
        ze, _ = s.k.recover_all(kr, y3)
        assert len(ze) == 128 and _c_solutions_equal(z, ze)


def test_homotopy_reports_lost_paths_and_the_solver_falls_back(model):
    """Starts that are not 128 distinct solutions (half of them repeated) cannot give 128 distinct
    solutions: the homotopy says MG_E_NOT_CONVERGED with what it found, and a cold solve then takes the
    eliminant (and is right).  Bad arguments: MG_E_ARGUMENT, non-finite ones MG_E_INPUT, nothing done."""
    s = vgt.Solver(model, method="c")
    s.seed_roots()
    kr0, z0 = s._seed_z
    T = _random_pose(np.random.default_rng(29))
    kr = vgt.rotate_k(model.biquadratic_coefficients(T), s.offsets)
    bad = np.concatenate([z0[:64], z0[:64]])
    z, rep = s.k.homotopy(kr0, bad, kr)
    assert rep["status"] == 5 and 0 < rep["found"] <= 64 and len(z) == rep["found"]
    assert np.max(s.k.residual(kr, z)) < 1e-9
    good = s.solve(T)
    s._seed_z = (kr0, bad)
    r = s.solve(T)
    assert r.stats["start"] == "seed" and len(r.solutions) == 128 and _c_solutions_equal(
        np.tan((np.array([x.angles for x in r.solutions]) - s.offsets) / 2),
        np.tan((np.array([x.angles for x in good.solutions]) - s.offsets) / 2))
    ffi, lib = s.k.ffi, s.k.lib
    out = np.zeros((128, 6), complex)
    rp = ffi.new("mg_vgt_homotopy_report *")
    d = s.k._d
    assert lib.mg_vgt_solve_homotopy(ffi.NULL, d(np.ascontiguousarray(z0)), d(kr), d(out), rp) == 3
    nan_k = kr.copy()
    nan_k[2, 3] = np.nan
    assert lib.mg_vgt_solve_homotopy(d(kr0), d(np.ascontiguousarray(z0)), d(nan_k), d(out), rp) == 1
    assert rp.found == 0 and not out.any()
    zero_row = kr.copy()
    zero_row[4] = 0.0
    assert lib.mg_vgt_solve_homotopy(d(kr0), d(np.ascontiguousarray(z0)), d(zero_row), d(out), rp) == 1


def test_tracking_stops_at_a_fold_and_reports_the_meeting_branch(model):
    """Lifting the top straight up leaves the workspace: the tracked branch ends at a fold, where the
    report names the partner branch that meets it (within 0.05 rad) and the Jacobian is near-singular."""
    from runtime.vgt import tracking
    s = vgt.Solver(model, method="fast")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", vgt.PoseWarning)
        r = s.solve(model.metadata["pose"])
    start = max((x for x in r.real if x.feasible), key=lambda x: x.lengths.min())
    traj = np.repeat(r.pose[None], 4000, axis=0)
    traj[:, 2, 3] += np.linspace(0, 40, 4000)
    rep = tracking.track_with_report(model, traj, start.angles, solver=s)
    assert not rep["completed"] and 0 < rep["stopped_at"] < 4000 and rep["status"] != 0
    assert rep["meeting"][0]["distance"] < 1e-9                  # the tracked branch itself, first
    assert len(rep["meeting"]) >= 2 and rep["meeting"][1]["distance"] < 0.05
    assert rep["sigma_ratio"] < 0.05
    # a trajectory inside the workspace completes
    ok = tracking.track_with_report(model, traj[:500], start.angles, solver=s)
    assert ok["completed"] and len(ok["angles"]) == 500


def test_forward_path_stays_on_the_tracked_assembly(model):
    """FK by continuation in the lengths ends on the assembly that tracking in pose space reaches, for the
    paper pose's 12 feasible branches moved 1.4 mm, unless the tracked motion itself crosses an FK
    singularity (det of the FK Jacobian changes sign along it: two assemblies meet there, and the lengths
    at the end belong to another assembly of the start's family).  The answer always has the wanted
    lengths."""
    nat = vgt.Native(model)
    s = vgt.Solver(model, method="fast")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", vgt.PoseWarning)
        r = s.solve(model.metadata["pose"])
    T0 = r.pose
    Tb = T0.copy()
    Tb[:3, 3] += (1.0, 0.0, -1.0)
    path = np.linspace(0, 1, 400)[:, None, None] * (Tb - T0)[None] + T0[None]
    regular = 0
    for start in [x for x in r.real if x.feasible]:
        q, L, st = nat.track(path, start.angles)
        assert (st == 0).all()
        dets = [np.linalg.det(model.fk_residual(path[k], q[k], L[k])[1]) for k in range(0, 400, 4)]
        crosses = not np.all(np.sign(dets) == np.sign(dets[0]))
        P, qa, rep = nat.forward_path(L[-1], T0, start.angles)
        assert rep["status"] == 0
        assert np.max(np.abs(model.actuator_lengths(qa) - L[-1])) < 1e-9
        if not crosses:
            regular += 1
            assert np.abs(P - Tb).max() < 1e-7
            assert np.max(np.abs((qa - q[-1] + np.pi) % (2 * np.pi) - np.pi)) < 1e-7
    assert regular >= 10


def test_fold_pose_reported_plainly(model):
    """Lifting the paper pose straight up, the real solutions drop from 28 to 26 where two assemblies meet (a
    fold of the forward kinematics). At the fold, bisected to 1e-12 mm, the meeting solution was listed twice
    (2e-16 rad apart, no word said). Now: never two real solutions within 1e-7 rad, the solutions there noted
    `singular configuration`, the message says `singular pose`; 1e-3 mm to either side, a generic pose."""
    s = vgt.Solver(model)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", vgt.PoseWarning)
        P = np.array(s.solve(model.metadata["pose"]).pose)

        def at(dz):
            T = P.copy()
            T[2, 3] += dz
            return s.solve(T)
        lo, hi = 0.0, 10.0
        n_lo, n_hi = len(at(lo).real), len(at(hi).real)
        assert n_lo > n_hi
        for _ in range(44):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if len(at(mid).real) == n_lo else (lo, mid)
        for dz in (lo, hi):
            r = at(dz)
            A = np.array([x.angles for x in r.real])
            gaps = [np.max(np.abs((A[i] - A[j] + np.pi) % (2 * np.pi) - np.pi))
                    for i in range(len(A)) for j in range(i)]
            assert min(gaps) > 1e-7, (dz, min(gaps))
            assert "singular pose" in r.message, (dz, r.message)
            assert any("singular configuration" in x.note for x in r.real)
            assert all(x.residual < 1e-9 for x in r.real)
        for dz in (lo - 1e-3, hi + 1e-3):
            r = at(dz)
            assert r.message == "" and not any("singular" in x.note for x in r.real), (dz, r.message)
        assert len(at(lo - 1e-3).real) - len(at(hi + 1e-3).real) == 2
