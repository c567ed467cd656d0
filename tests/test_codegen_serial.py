"""Generated C vs SymPy in high precision vs the generated CasADi functions, serial models."""
from __future__ import annotations

import mpmath
import numpy as np
import pytest
import sympy as sp

import runtime

from conftest import ROOT, kinematics_of

N_POINTS = 200


def casadi_module(name):
    return runtime.load(name).casadi_module()


def assert_close_rel(got, ref, rtol=1e-12):
    """Norm-wise relative: every element within rtol of the array's largest magnitude (at least 1)."""
    got, ref = np.asarray(got, float), np.asarray(ref, float)
    scale = max(1.0, float(np.abs(ref).max()))
    assert np.abs(got - ref).max() <= rtol * scale, np.abs(got - ref).max() / scale


@pytest.mark.parametrize("name", ["toz2017_offset_wrist", "puma560"])
def test_c_sympy_casadi_agree(name):
    spec = kinematics_of(ROOT / f"models/{name}.toml")
    m = runtime.load(name)
    ca_mod = casadi_module(name)
    rng = np.random.default_rng(12)
    Q = rng.uniform(-np.pi, np.pi, (N_POINTS, 6))
    for fname in ("fk_pose", "fk_position", "jacobian_geometric"):
        f = spec.function(fname)
        syms = list(f.inputs[0].symbols)
        hp = sp.lambdify(syms, f.outputs[0].expr, modules="mpmath", cse=True)   # sin(q1) once a point
        c_out = getattr(m, fname)(Q)
        ca_f = getattr(ca_mod, fname)()
        for q, c in zip(Q, c_out):
            with mpmath.workdps(30):   # not mp.dps = 30: other test files share this process's mpmath
                ref = np.array(hp(*[mpmath.mpf(float(x)) for x in q]).tolist(), dtype=float).reshape(c.shape)
            assert_close_rel(c, ref)
            assert_close_rel(np.array(ca_f(q)).reshape(c.shape), ref)


def test_casadi_functions_differentiate():
    """CasADi's own Jacobian of fk_position equals the linear rows of the geometric Jacobian."""
    import casadi as ca
    mod = casadi_module("toz2017_offset_wrist")
    fk = mod.fk_position()
    q = ca.SX.sym("q", 6)
    jac = ca.Function("j", [q], [ca.jacobian(fk(q), q)])
    m = runtime.load("toz2017_offset_wrist")
    for qv in np.random.default_rng(3).uniform(-3, 3, (20, 6)):
        assert_close_rel(np.array(jac(qv)), m.jacobian_geometric(qv)[:3])


def test_serialized_casadi_files_load():
    import casadi as ca
    d = ROOT / "generated/toz2017_offset_wrist"
    f = ca.Function.load(str(d / "fk_pose.casadi"))
    q = np.linspace(-1, 1, 6)
    assert_close_rel(np.array(f(q)), runtime.load("toz2017_offset_wrist").fk_pose(q))


def test_batch_matches_single_calls():
    m = runtime.load("toz2017_offset_wrist")
    Q = np.random.default_rng(4).uniform(-3, 3, (7, 5, 6))
    T = m.fk_pose(Q)
    assert T.shape == (7, 5, 4, 4)
    assert np.array_equal(T[3, 2], m.fk_pose(Q[3, 2]))


def test_loader_rejects_bad_input():
    m = runtime.load("toz2017_offset_wrist")
    with pytest.raises(ValueError, match=r"expected shape \(6,\)"):
        m.fk_pose(np.zeros(5))
    with pytest.raises(TypeError, match="real numbers"):
        m.fk_pose(np.array(["a"] * 6))
    with pytest.raises(TypeError, match="takes 1 input"):
        m.fk_pose(np.zeros(6), np.zeros(6))
    with pytest.raises(runtime.EvaluationError, match="NaN or infinite"):
        m.fk_pose([0, 0, np.inf, 0, 0, 0])
    with pytest.raises(runtime.EvaluationError):
        m.fk_pose(np.array([[0.0] * 6, [np.nan] * 6]))
