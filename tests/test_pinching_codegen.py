"""Generated C vs SymPy (30 digits) vs generated CasADi for the pinching models, at seeded random states."""
from __future__ import annotations

import mpmath
import numpy as np
import pytest
import sympy as sp

from conftest import spec_of

MODELS = ["yoshida2010_pinching", "disc_pinching"]


@pytest.fixture(scope="module", params=MODELS)
def setup(request, root):
    import runtime
    spec = spec_of(root / "models" / f"{request.param}.toml")
    return spec, runtime.load(request.param)


def _random_inputs(fn, rng, q_ref):
    """Random states near the model's initial state (angles +-0.3 rad, lengths +-5 mm, velocities O(1))."""
    vals = []
    for inp in fn.inputs:
        n = inp.size
        if inp.name == "q":
            v = q_ref + rng.normal(size=n) * np.r_[[0.3] * (n - 3), 0.005, 0.005, 0.3]
        elif inp.name == "arc":
            v = rng.uniform(-0.01, 0.01, size=n)
        elif inp.name == "u":
            v = rng.normal(size=n)
        else:
            v = rng.normal(size=n) * 0.1
        vals.append(v if inp.shape[1] == 1 else v.reshape(inp.shape))
    return vals


def _mp_reference(fn):
    """fn's outputs as a function of its flat inputs, evaluated by mpmath at 30 digits (common subexpressions
    once: a state's sin/cos appear hundreds of times in the expanded expressions)."""
    syms = [s for inp in fn.inputs for s in inp.symbols]
    fs = [sp.lambdify(syms, list(o.expr), "mpmath", cse=True) for o in fn.outputs]

    def evaluate(values):
        flat = [mpmath.mpf(float(x)) for v in values for x in np.ravel(v)]
        with mpmath.workdps(30):
            return [np.array([float(x) for x in f(*flat)]).reshape(o.shape) for f, o in zip(fs, fn.outputs)]
    return evaluate


def test_c_and_casadi_match_sympy(setup):
    spec, m = setup
    rng = np.random.default_rng(12345)
    q_ref = np.array(spec.metadata["q0"])
    for fn in spec.functions:
        if fn.steps:   # straight-line solves: checked against a NumPy KKT solve in test_pinching_forward.py
            continue
        cas = m.casadi(fn.name)
        reference = _mp_reference(fn)
        for _ in range(3):
            vals = _random_inputs(fn, rng, q_ref)
            ref = reference(vals)
            got_c = m.functions[fn.name](*vals)
            got_c = got_c if isinstance(got_c, tuple) else (got_c,)
            got_ca = cas(*vals)
            got_ca = got_ca if isinstance(got_ca, (tuple, list)) else (got_ca,)
            for o, r, c, a in zip(fn.outputs, ref, got_c, got_ca):
                scale = max(np.max(np.abs(r)), 1e-300)
                c = np.asarray(c).reshape(r.shape)
                assert np.max(np.abs(c - r)) <= 1e-12 * scale, (fn.name, o.name, np.max(np.abs(c - r)) / scale)
                a = np.array(a, dtype=float).reshape(r.shape)
                assert np.max(np.abs(a - r)) <= 1e-12 * scale, (fn.name, o.name, "casadi")


def test_fused_dynamics_terms_equal_separate_functions(setup):
    spec, m = setup
    rng = np.random.default_rng(7)
    q = np.array(spec.metadata["q0"]) + rng.normal(size=8) * 0.1
    s, u, p0, rb = rng.uniform(-0.01, 0.01, 2), rng.normal(size=8), rng.normal(size=2), rng.normal(size=2) * 0.01
    M, rhs, A, bias, phi, sdot, pot = m.dynamics_terms(q, s, u, p0, rb)
    assert np.array_equal(M, m.mass_matrix(q))
    assert np.allclose(rhs, m.forcing(q, u) + m.control(q, u, p0), rtol=1e-14, atol=1e-15)
    assert np.allclose(A, m.constraint_jacobian(q, s), rtol=1e-14, atol=0)
    assert np.allclose(bias, m.constraint_bias(q, s, u), rtol=1e-13, atol=1e-15)
    assert np.allclose(phi, m.constraint_residual(q, s, rb), rtol=1e-14, atol=1e-18)
    assert np.allclose(pot, m.energy(q, u, p0)[1], rtol=1e-14, atol=0)
    assert np.allclose(sdot, m.s_rate(q, s, u), rtol=1e-14, atol=1e-18)


def test_bias_is_time_derivative_of_A(setup):
    """bias = d/dt(A(q(t), s(t))) u along q' = u, s' = s_rate: central differences, O(h^2)."""
    spec, m = setup
    rng = np.random.default_rng(3)
    q = np.array(spec.metadata["q0"])
    s, u = np.array(spec.metadata["s0"]), rng.normal(size=8) * 0.3
    h = 1e-6
    sd = m.s_rate(q, s, u)
    dA = (m.constraint_jacobian(q + h * u, s + h * sd) - m.constraint_jacobian(q - h * u, s - h * sd)) / (2 * h)
    assert np.allclose(dA @ u, m.constraint_bias(q, s, u), rtol=1e-6, atol=1e-8)


def test_mass_matrix_symmetric_positive_definite(setup):
    spec, m = setup
    rng = np.random.default_rng(1)
    for _ in range(5):
        M = m.mass_matrix(rng.normal(size=8))
        assert np.array_equal(M, M.T)
        assert np.linalg.eigvalsh(M).min() > 0
