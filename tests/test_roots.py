"""runtime/c/roots.c: Ehrlich-Aberth over a log-derivative callback, and its real/complex polynomial forms,
checked against numpy.roots (LAPACK eigenvalues of the companion matrix) and known roots."""
import numpy as np
import pytest

from runtime import native

ffi = native.ffi
lib = native.lib()


def _d(a):
    return ffi.from_buffer("double[]", a)


def poly_roots(c, complex_coefficients=False, max_iter=100, tol=1e-14, rounding_stop=False):
    c = np.ascontiguousarray(c, dtype=complex if complex_coefficients or rounding_stop else float)
    deg = c.size - 1
    r = np.empty(deg, complex)
    mask = np.empty(deg, np.intc)
    rep = ffi.new("mg_roots_report *")
    fn = lib.mg_roots_poly_complex_rounding if rounding_stop else \
        lib.mg_roots_poly_complex if complex_coefficients else lib.mg_roots_poly
    st = fn(deg, _d(c), _d(r), max_iter, tol, ffi.from_buffer("int[]", mask), rep)
    return st, r, mask, rep


def _match(ref, got):
    """Largest relative distance from a reference root to the nearest computed one."""
    return float(np.max(np.min(np.abs(ref[:, None] - got[None, :]), axis=1) / (1 + np.abs(ref))))


@pytest.mark.parametrize("cplx", [False, True])
def test_random_polynomials_match_numpy(cplx):
    rng = np.random.default_rng(3)
    for _ in range(60):
        d = int(rng.integers(1, 50))
        c = rng.standard_normal(d + 1) + (1j * rng.standard_normal(d + 1) if cplx else 0)
        st, r, mask, rep = poly_roots(c, cplx)
        assert st == lib.MG_OK and rep.status == lib.MG_OK and mask.all() and rep.converged == d
        assert _match(np.roots(c[::-1]), r) < 1e-11
        assert _match(r, np.roots(c[::-1])) < 1e-11        # and no root twice


def test_wide_magnitudes_and_degree_128():
    roots = np.array([1e-6, 1e-3, 1, 1e3, 1e6, -2, 3 + 4j, 3 - 4j])
    st, r, _, rep = poly_roots(np.real(np.poly(roots))[::-1])
    assert st == lib.MG_OK and _match(roots, r) < 1e-12
    assert rep.iterations < 20                             # Bini's starts: each size starts near its circle
    st, r, _, rep = poly_roots(np.r_[-1.0, np.zeros(127), 1.0])   # x^128 = 1
    assert st == lib.MG_OK and np.max(np.abs(np.abs(r) - 1)) < 1e-13
    assert _match(np.exp(2j * np.pi * np.arange(128) / 128), r) < 1e-13


def test_zeros_infinity_and_multiple_roots():
    st, r, mask, rep = poly_roots([0.0, 0.0, 1.0, 2.0, 0.0, 0.0])    # x^2 (1 + 2x), degree 5 given
    assert st == lib.MG_OK
    assert np.allclose(r[:3], [0, 0, -0.5]) and np.all(np.isinf(r[3:].real))
    assert mask.tolist() == [1, 1, 1, 0, 0]
    # a triple root converges only linearly: reported, with the cluster's mean near the root
    st, r, mask, rep = poly_roots(np.real(np.poly([1, 1, 1, 2, 3]))[::-1], max_iter=60)
    assert st == lib.MG_E_NOT_CONVERGED and rep.status == st and rep.converged < 5 and rep.iterations == 60
    near = r[np.abs(r - 1) < 0.1]
    assert near.size == 3 and abs(near.mean() - 1) < 1e-4          # eps^(1/3) ~ 6e-6 each
    assert sorted(np.round(r[np.abs(r - 1) >= 0.1].real, 12)) == [2, 3]


def test_rounding_stop():
    """mg_roots_poly_complex_rounding: the triple root above stops at its attainable accuracy (|p| at rounding level)
    within a few sweeps, counted converged; simple roots are as accurate as without the stop."""
    c = np.real(np.poly([1, 1, 1, 2, 3]))[::-1]
    st, r, mask, rep = poly_roots(c, max_iter=60, rounding_stop=True)
    assert st == lib.MG_OK and rep.converged == 5 and rep.iterations < 30 and mask.tolist() == [1] * 5
    near = r[np.abs(r - 1) < 0.1]
    assert near.size == 3 and abs(near.mean() - 1) < 1e-4 and np.max(np.abs(near - 1)) < 1e-3
    assert np.max(np.abs(np.sort(r[np.abs(r - 1) >= 0.1].real) - [2, 3])) < 1e-9
    rng = np.random.default_rng(5)
    for deg in (8, 16, 24):
        c = rng.normal(size=deg + 1) + 1j * rng.normal(size=deg + 1)
        st, r, mask, rep = poly_roots(c, rounding_stop=True)
        assert st == lib.MG_OK and _match(np.roots(c[::-1]), r) < 1e-11


def test_bad_arguments():
    rep = ffi.new("mg_roots_report *")
    r = np.empty(4, complex)
    assert lib.mg_roots_poly(3, _d(np.zeros(4)), _d(r), 50, 1e-14, ffi.NULL, rep) == lib.MG_E_ARGUMENT
    assert lib.mg_roots_poly(3, _d(np.array([1, np.nan, 0, 1.0])), _d(r), 50, 1e-14, ffi.NULL, rep) == lib.MG_E_INPUT
    assert lib.mg_roots_poly(3, ffi.NULL, _d(r), 50, 1e-14, ffi.NULL, rep) == lib.MG_E_ARGUMENT
    assert lib.mg_roots_poly(3, _d(np.ones(4)), _d(r), 0, 1e-14, ffi.NULL, rep) == lib.MG_E_ARGUMENT
    # sizes and iteration counts are bounded (a call can never run unboundedly long)
    big = np.ones(lib.MG_ROOTS_MAX_N + 2)
    rbig = np.zeros(2 * (lib.MG_ROOTS_MAX_N + 1))
    assert lib.mg_roots_poly(lib.MG_ROOTS_MAX_N + 1, _d(big), _d(rbig), 50, 1e-14, ffi.NULL, rep) == lib.MG_E_ARGUMENT
    assert lib.mg_roots_poly(3, _d(np.ones(4)), _d(r), lib.MG_ROOTS_MAX_ITER + 1, 1e-14, ffi.NULL, rep) == \
        lib.MG_E_ARGUMENT
    assert lib.mg_roots_poly(3, _d(np.ones(4)), _d(r), 10, 0.0, ffi.NULL, rep) == lib.MG_E_ARGUMENT
    assert lib.mg_roots_start_circle(4, 0.0, 0.0, -1.0, _d(r)) == lib.MG_E_ARGUMENT
    assert lib.mg_roots_start_circle(4, 0.0, np.inf, 1.0, _d(r)) == lib.MG_E_INPUT


@ffi.callback("int(void *, double, double, double *, double *)")
def _logderiv_sin_like(ctx, re, im, g_re, g_im):
    # f(x) = (x^2 + 1)(x - 2)(x + 0.5): g = f'/f = sum 1/(x - r)
    x = complex(re, im)
    roots = (1j, -1j, 2.0, -0.5)
    if any(x == r for r in roots):
        return 1
    g = sum(1 / (x - r) for r in roots)
    g_re[0], g_im[0] = g.real, g.imag
    return 0


def test_callback_interface_and_no_mask():
    r = np.empty(4, complex)
    assert lib.mg_roots_start_circle(4, 0.0, 0.0, 1.5, _d(r)) == lib.MG_OK
    rep = ffi.new("mg_roots_report *")
    st = lib.mg_roots_aberth(4, _logderiv_sin_like, ffi.NULL, _d(r), 50, 1e-14, ffi.NULL, rep)
    assert st == lib.MG_OK and rep.converged == 4 and rep.failures == 0 and rep.evaluations >= 4
    assert _match(np.array([1j, -1j, 2, -0.5]), r) < 1e-14


def test_rounding_from_given_starts():
    """mg_roots_poly_complex_rounding_from: Aberth from the caller's starts (here random, distinct) finds the same
    roots as numpy; zero end coefficients and non-finite starts are refused."""
    rng = np.random.default_rng(8)
    for deg in (4, 16, 24):
        c = np.ascontiguousarray(rng.normal(size=deg + 1) + 1j * rng.normal(size=deg + 1))
        r = np.ascontiguousarray(rng.normal(size=deg) + 1j * rng.normal(size=deg))
        rep = ffi.new("mg_roots_report *")
        st = lib.mg_roots_poly_complex_rounding_from(deg, _d(c), _d(r), 100, 1e-14, ffi.NULL, rep)
        assert st == lib.MG_OK and _match(np.roots(c[::-1]), r) < 1e-11 and _match(r, np.roots(c[::-1])) < 1e-11
    rep = ffi.new("mg_roots_report *")
    r = np.ones(3, complex) * [1, 2, 3]
    assert lib.mg_roots_poly_complex_rounding_from(3, _d(np.array([0, 1, 1, 1], complex)), _d(r), 50, 1e-14,
                                                   ffi.NULL, rep) == lib.MG_E_ARGUMENT
    r[1] = np.nan
    assert lib.mg_roots_poly_complex_rounding_from(3, _d(np.array([1, 1, 1, 1], complex)), _d(r), 50, 1e-14,
                                                   ffi.NULL, rep) == lib.MG_E_INPUT


# ---- mg_roots_trig_real: certified real zeros of a real trigonometric polynomial ----------------------------------

def trig_zeros(a, b, err=0.0):
    """(status, zeros in (-pi, pi], error bounds) of h = a0 + sum a_k cos kt + b_k sin kt."""
    a, b = np.ascontiguousarray(a, float), np.ascontiguousarray(b, float)
    K = a.size - 1
    work = np.empty(int(lib.MG_ROOTS_TRIG_WORK_DOUBLES))
    cs, rad, count = np.empty(4 * K), np.empty(2 * K), ffi.new("int *")
    st = lib.mg_roots_trig_real(K, _d(a), _d(b), err, _d(work), _d(cs), _d(rad), count)
    n = count[0]
    assert np.all(np.isfinite(cs[:2 * n])) and np.allclose(np.hypot(cs[0:2 * n:2], cs[1:2 * n:2]), 1, atol=1e-14)
    return st, np.arctan2(cs[1:2 * n:2], cs[0:2 * n:2]), rad[:n]


def numpy_unit_zeros(a, b):
    """The roots of z^K h(z) = sum_m g_m z^(m + K) on the unit circle (numpy.roots, LAPACK), as angles, and the
    distance of every root to the circle."""
    K = len(a) - 1
    g = np.zeros(2 * K + 1, complex)
    g[K] = a[0]
    for k in range(1, K + 1):
        g[K + k], g[K - k] = (a[k] - 1j * b[k]) / 2, (a[k] + 1j * b[k]) / 2
    r = np.roots(g[::-1])
    return np.angle(r[np.abs(np.abs(r) - 1) < 1e-7]), np.abs(np.abs(r) - 1)


def _angle_match(x, y):
    """Largest distance from an angle of x to the nearest of y (both sets, so also no angle twice)."""
    d = lambda p, q: np.max(np.min(np.abs(np.angle(np.exp(1j * (p[:, None] - q[None, :])))), axis=1))
    return max(d(x, y), d(y, x)) if len(x) or len(y) else 0.0


def test_trig_zeros_match_numpy():
    """Random trigonometric polynomials of degree 1..12: every certified set equals the unit-circle roots LAPACK
    finds, each zero within its error bound; almost all certify (those that do not have a root near the circle)."""
    rng = np.random.default_rng(5)
    ok = 0
    for t in range(400):
        K = 1 + t % 12
        a, b = rng.standard_normal(K + 1), rng.standard_normal(K + 1)
        b[0] = 0.0
        st, z, rad = trig_zeros(a, b, err=1e-13)
        ref, off = numpy_unit_zeros(a, b)
        if st != lib.MG_OK:
            assert st == lib.MG_E_NOT_CONVERGED
            assert np.min(off) < 1e-2, (K, np.min(off))       # only near a root close to the circle
            continue
        ok += 1
        assert len(z) == len(ref) and len(z) <= 2 * K
        assert _angle_match(z, ref) < 1e-9
        assert np.all(np.diff((z - 0.3 + np.pi / 2) % (2 * np.pi)) > 0)   # ascending from 0.3 - pi/2
        assert np.all(rad < 1e-6) and np.all(rad >= 5e-12)
    assert ok >= 380


def test_trig_zeros_special_angles_and_clusters():
    K = 8
    a, b = np.zeros(K + 1), np.zeros(K + 1)
    a[1] = 1.0                                                # cos t: zeros at +-pi/2
    st, z, _ = trig_zeros(a, b)
    assert st == lib.MG_OK and _angle_match(z, np.array([np.pi / 2, -np.pi / 2])) < 1e-14
    a[1], b[4] = 0.0, 1.0                                     # sin 4t: 0, pi/4, ..., 7 pi/4
    st, z, _ = trig_zeros(a, b)
    assert st == lib.MG_OK and _angle_match(z, np.pi / 4 * np.arange(8)) < 1e-14
    # prod (cos t - cos t_i) of degree 12 with zeros 1e-3 apart: 24 zeros, wide magnitudes
    ti = np.array([0.1, 0.101, 0.5, 1.0, 1.2, 1.6, 2.0, 2.4, 2.7, 2.9, 3.0, 3.1])
    p = np.polynomial.chebyshev.chebfromroots(np.cos(ti))    # in cos t: Chebyshev T_k(cos t) = cos kt
    st, z, rad = trig_zeros(p, np.zeros_like(p))
    assert st == lib.MG_OK and len(z) == 24
    assert _angle_match(z, np.r_[ti, -ti]) < 1e-9


def test_trig_zeros_never_claimed_within_the_error_bound():
    """cos t - (1 - d): two zeros at +-acos(1 - d) for d > 0, none for d < 0. Certified when |d| is clear of the
    coefficients' error bound, refused (not guessed) when it is not: either answer is then possible."""
    for d in (1e-6, -1e-6, 1e-9, -1e-9):
        st, z, _ = trig_zeros([-(1 - d), 1.0], [0.0, 0.0], err=1e-14)
        assert st == lib.MG_OK and len(z) == (2 if d > 0 else 0)
        if d > 0:
            assert _angle_match(z, np.array([1, -1]) * np.arccos(1 - d)) < 1e-9
        st, z, _ = trig_zeros([-(1 - d), 1.0], [0.0, 0.0], err=10 * abs(d))
        assert st == lib.MG_E_NOT_CONVERGED and len(z) == 0


def test_trig_zeros_bad_arguments():
    a, b = np.ones(4), np.zeros(4)
    work, cs, rad, n = np.empty(int(lib.MG_ROOTS_TRIG_WORK_DOUBLES)), np.empty(64), np.empty(32), ffi.new("int *")
    call = lambda K=3, a=a, b=b, err=0.0, w=_d(work): lib.mg_roots_trig_real(K, _d(a), _d(b), err, w, _d(cs), _d(rad), n)
    assert call(K=0) == lib.MG_E_ARGUMENT and call(K=int(lib.MG_ROOTS_TRIG_MAX_K) + 1) == lib.MG_E_ARGUMENT
    assert call(err=-1.0) == lib.MG_E_ARGUMENT and call(err=float("nan")) == lib.MG_E_ARGUMENT
    assert call(w=ffi.NULL) == lib.MG_E_ARGUMENT
    assert call(err=float("inf")) == lib.MG_E_INPUT
    assert call(a=np.array([1.0, np.nan, 0, 0])) == lib.MG_E_INPUT
    assert call(a=np.zeros(4)) == lib.MG_E_NOT_CONVERGED and n[0] == 0   # h = 0: zero everywhere
