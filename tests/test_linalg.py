"""runtime/c/linalg: LU and Cholesky solves against numpy, singular systems refused."""
from __future__ import annotations

import numpy as np

from runtime import native


def _solve(fn, A, b):
    ffi, lib = native.ffi, native.lib()
    A = np.ascontiguousarray(A, float).copy()
    x = np.ascontiguousarray(b, float).copy()
    status = getattr(lib, fn)(len(x), ffi.from_buffer("double[]", A), ffi.from_buffer("double[]", x))
    return status, x


def test_lu_and_cholesky_match_numpy():
    rng = np.random.default_rng(5)
    for n in (1, 2, 5, 12, 20):
        A = rng.normal(size=(n, n))
        b = rng.normal(size=n)
        status, x = _solve("mg_lu_solve", A, b)
        assert status == 0 and np.allclose(x, np.linalg.solve(A, b), rtol=1e-10, atol=1e-12)
        S = A @ A.T + n * np.eye(n)
        status, x = _solve("mg_cholesky_solve", S, b)
        assert status == 0 and np.allclose(x, np.linalg.solve(S, b), rtol=1e-10, atol=1e-12)


def test_singular_and_indefinite_are_refused():
    A = np.array([[1.0, 2.0], [2.0, 4.0]])
    singular = native.lib().MG_E_SINGULAR
    assert _solve("mg_lu_solve", A, [1.0, 1.0])[0] == singular
    assert _solve("mg_lu_solve", np.zeros((3, 3)), np.ones(3))[0] == singular
    assert _solve("mg_cholesky_solve", np.diag([1.0, -1.0]), [1.0, 1.0])[0] == singular
