"""The truss's warm step in one C call (mg_vgt_warm_step): the same result as the step in Python kernels, the
lazily built Solution lists, the fallback when a path fails, hostile arguments."""
import numpy as np
import pytest

import runtime
from runtime.vgt import solver as vgt
from runtime.vgt.offload import STATE, state_of


@pytest.fixture(scope="module")
def model():
    return runtime.load("xu2001_triple_octahedron")


def _pose(rng):
    from scipy.spatial.transform import Rotation
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec(rng.normal(size=3) * 0.3).as_matrix()
    T[:3, 3] = [rng.normal() * 5, rng.normal() * 5, 55.0 + rng.normal() * 4]
    return T


def _trajectory(T0, n, step=0.05):
    out = []
    for i in range(1, n + 1):
        T = T0.copy()
        c, s = np.cos(2e-4 * i), np.sin(2e-4 * i)
        T[:3, :3] = T0[:3, :3] @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
        T[:3, 3] += [step * i * 0.6, -step * i * 0.5, step * i * 0.62]
        out.append(T)
    return out


def _unit(z):
    return np.exp(2j * np.arctan(np.asarray(z)))


def _same_set(za, zb, tol=1e-7):
    fa, fb = _unit(za), _unit(zb)
    return len(fa) == len(fb) and all(np.min(np.max(np.abs(fb - x), axis=1)) < tol for x in fa)


@pytest.mark.parametrize("seed", [2001, 7])
def test_fused_step_equals_the_python_step(model, seed):
    """Along a trajectory the one-call warm step gives what the step through the separate C kernels gives:
    the same 128 solutions, the same real ones in the same order with the same lengths, residual level,
    feasibility and notes; the parabola predictor takes over once three poses are known."""
    fused, plain = vgt.Solver(model, method="c"), vgt.Solver(model, method="c")
    plain.fused = False
    T0 = _pose(np.random.default_rng(seed))
    a = b = fused.solve(T0)
    predictors = []
    for T in _trajectory(T0, 8):
        a, b = fused.solve(T, warm=a), plain.solve(T, warm=b)
        assert a.stats["start"] == b.stats["start"]
        if a.stats["start"] != "continued":
            continue
        predictors.append(a.stats["predictor"])
        assert isinstance(a.solutions, vgt.LazyList) and not isinstance(b.solutions, vgt.LazyList)
        assert a.complex_count == b.complex_count == 128 and len(a.solutions) == len(b.solutions) == 128
        assert _same_set(a.stats["z"], b.stats["z"])
        assert np.array_equal(a.stats["kr"].shape, (6, 9)) and np.allclose(a.stats["kr"], b.stats["kr"],
                                                                            rtol=1e-13, atol=0)
        assert len(a.real) == len(b.real) > 0
        for s, t in zip(a.real, b.real):
            assert np.max(np.abs(s.angles - t.angles)) < 1e-9
            assert np.max(np.abs(s.lengths - t.lengths)) < 1e-9
            assert s.residual < 1e-9 and s.feasible == t.feasible and s.note == t.note and s.multiplicity == 1
        # the arrays and the lists agree; the real solutions are among the solutions, by identity
        assert np.array_equal(a.real_angles, np.array([s.angles for s in a.real]))
        assert np.array_equal(a.real_lengths, np.array([s.lengths for s in a.real]))
        assert np.array_equal(a.real_residuals, np.array([s.residual for s in a.real]))
        assert sum(any(s is t for t in a.solutions) for s in a.real) == len(a.real)
        assert sum(s.is_real for s in a.solutions) == len(a.real)
        for k in ("finite_eigenvalues", "distinct", "multiplicity_sum", "method"):
            assert a.stats[k] == b.stats[k], k
        assert set(a.stats["stages_s"]) == {"elimination", "roots", "recovery", "real_polish"}
    assert len(predictors) >= 6 and predictors[0] == "none" and predictors[-1] == "parabola"


def test_lazy_list_behaves_as_a_list(model):
    s = vgt.Solver(model, method="c")
    T0 = _pose(np.random.default_rng(2001))
    r = s.solve(T0)
    r = s.solve(_trajectory(T0, 1)[0], warm=r)
    assert r.stats["start"] == "continued"
    as_list = list(r.real)
    assert r.real == as_list and as_list == list(r.real) and len(r.real) == len(as_list)
    assert r.real[1:3] == as_list[1:3] and r.real[-1] is as_list[-1]
    assert (r.real + []) == as_list and ([] + r.real) == as_list
    assert bool(r.real) == bool(as_list)
    assert r.solutions[0] is r.solutions[0]           # built once
    assert repr(r.real).startswith("[")


def test_failed_path_falls_back_to_the_homotopy(model):
    """Two previous rows made equal (two paths that would meet): the C step reports it, the solver takes the
    homotopy from the previous pose, and the answer is still the cold solve's."""
    s, fast = vgt.Solver(model, method="c"), vgt.Solver(model, method="fast")
    T0 = _pose(np.random.default_rng(11))
    r0 = s.solve(T0)
    z = r0.stats["z"].copy()
    z[1] = z[0]
    bad = vgt.Result(r0.pose, 128, r0.solutions, r0.real, 0.0, 0.0, stats={"z": z, "kr": r0.stats["kr"],
                                                                         "roots": r0.stats["roots"]})
    T1 = _trajectory(T0, 1)[0]
    ws = vgt.WarmStep(model, s.offsets, s.scale)
    st, state, _, _, rep = ws(vgt.nearest_pose(T1)[0], state_of(r0.stats["kr"], z))
    assert st == 5 and rep.real == 0 and np.all(np.isfinite(state[:54]))
    r1 = s.solve(T1, warm=bad)
    ref = fast.solve(T1)
    assert r1.stats["start"] in ("homotopy", "warm") and len(r1.solutions) == 128
    ka = np.array([x.angles for x in r1.real]).reshape(-1, 6)
    kb = np.array([x.angles for x in ref.real]).reshape(-1, 6)
    assert ka.shape == kb.shape and np.max(np.abs(ka - kb)) < 1e-8


def test_warm_step_hostile_arguments(model):
    """NULL pointers, a non-finite pose or state: a status, nothing NaN written where the status says valid."""
    s = vgt.Solver(model, method="c")
    T0 = _pose(np.random.default_rng(3))
    r0 = s.solve(T0)
    ws = vgt.WarmStep(model, s.offsets, s.scale)
    ffi, lib = ws.ffi, ws.lib
    prev = r0.stats.get("state", state_of(r0.stats["kr"], r0.stats["z"]))
    pose = vgt.nearest_pose(_trajectory(T0, 1)[0])[0].ravel().copy()
    st, state, real, info, rep = ws(pose, prev)
    assert st == 0 and rep.status == 0 and np.all(np.isfinite(state)) and rep.finite_y3 == 128
    assert np.all(np.isfinite(real[:rep.real])) and rep.predicted == 0
    d = lambda a: ffi.from_buffer("double[]", a)
    out, buf, inf = np.empty(STATE), np.empty((128, 13)), np.empty((128, 2), np.intc)
    i = ffi.from_buffer("int[]", inf)
    assert lib.mg_vgt_warm_step(ws.wm, d(pose), d(prev), ffi.NULL, ffi.NULL, d(out), d(buf), i, ffi.NULL) == 3
    assert lib.mg_vgt_warm_step(ffi.NULL, d(pose), d(prev), ffi.NULL, ffi.NULL, d(out), d(buf), i, rep) == 3
    assert rep.status == 3 and rep.real == 0
    assert lib.mg_vgt_warm_step(ws.wm, ffi.NULL, d(prev), ffi.NULL, ffi.NULL, d(out), d(buf), i, rep) == 3
    for bad in (pose.copy(), prev.copy()):
        bad[5] = np.nan
        args = (bad, prev) if bad.size == 16 else (pose, bad)
        assert ws(*args)[0] == 1 and ws.rep.real == 0
    nanb = prev.copy()
    nanb[100] = np.inf
    assert ws(pose, prev, nanb)[0] == 1
    # before2 without before is ignored; a before equal to prev (no last step) means no predictor
    st, state2, *_ = ws(pose, prev, None, prev)
    assert st == 0 and ws.rep.predicted == 0 and np.array_equal(state2, state)
    assert ws(pose, prev, prev)[0] == 0 and ws.rep.predicted == 0
    wm = ffi.new("mg_vgt_warm_model *", {"model": ws.nat.model, "biquadratic_coefficients": ws._k_fn,
                                          "offsets": list(s.offsets), "scale": 0.0})
    assert lib.mg_vgt_warm_step(wm, d(pose), d(prev), ffi.NULL, ffi.NULL, d(out), d(buf), i, rep) == 3
