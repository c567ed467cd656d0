/* Numeric kernels of the truss's all-solutions path, called from Python (runtime/vgt); see vgt_offload.h. */
#include "vgt_offload.h"
#include "mg_complex.h"

#include <math.h>
#include <string.h>

static cx cx_div(cx a, cx b)                /* Smith's algorithm */
{
    if (fabs(b.re) >= fabs(b.im)) {
        if (b.re == 0.0 && b.im == 0.0)
            return cx_make(a.re / 0.0, a.im / 0.0);
        double r = b.im / b.re, d = b.re + b.im * r;
        return cx_make((a.re + a.im * r) / d, (a.im - a.re * r) / d);
    }
    double r = b.re / b.im, d = b.re * r + b.im;
    return cx_make((a.re * r + a.im) / d, (a.im * r - a.re) / d);
}

static cx cx_sqrt(cx z)                     /* principal branch */
{
    double r = hypot(z.re, z.im);
    if (r == 0.0)
        return cx_make(0.0, z.im);
    double t = sqrt(0.5 * (r + fabs(z.re)));
    if (z.re >= 0.0)
        return cx_make(t, z.im / (2.0 * t));
    return cx_make(fabs(z.im) / (2.0 * t), z.im >= 0.0 ? t : -t);
}

static const int PAIR_A[6] = {0, 0, 2, 2, 1, 1};
static const int PAIR_B[6] = {3, 5, 5, 4, 4, 3};

/* Both roots of a t^2 + b t + c, cancellation-free. */
static void quadratic_roots(cx a, cx b, cx c, cx *r1, cx *r2)
{
    cx disc = cx_sqrt(cx_sub(cx_mul(b, b), cx_scale(cx_mul(a, c), 4.0)));
    double sgn = (b.re * disc.re + b.im * disc.im) >= 0.0 ? 1.0 : -1.0;
    cx q = cx_scale(cx_add(b, cx_scale(disc, sgn)), -0.5);
    *r1 = cx_div(q, a);
    *r2 = cx_div(c, q);
}

/* The roots x of the form K (rows x^2, x, 1; columns y^2, y, 1) at y, or (transposed) the roots y at x. */
static void roots_x(const double *K, cx y, cx *r1, cx *r2)
{
    cx y2 = cx_mul(y, y), c[3];
    for (int i = 0; i < 3; i++)
        c[i] = cx_add(cx_add(cx_scale(y2, K[3 * i]), cx_scale(y, K[3 * i + 1])), cx_make(K[3 * i + 2], 0.0));
    quadratic_roots(c[0], c[1], c[2], r1, r2);
}

static void roots_y(const double *K, cx x, cx *r1, cx *r2)
{
    cx x2 = cx_mul(x, x), c[3];
    for (int j = 0; j < 3; j++)
        c[j] = cx_add(cx_add(cx_scale(x2, K[j]), cx_scale(x, K[3 + j])), cx_make(K[6 + j], 0.0));
    quadratic_roots(c[0], c[1], c[2], r1, r2);
}

/* |x-form K y-form| / sum of |terms|, +inf when not finite. */
static double relative_residual_eq(const double *K, cx x, cx y)
{
    cx mx[3], my[3], val = cx_make(0.0, 0.0);
    double ax[3], ay[3], scale = 0.0;
    mx[0] = cx_mul(x, x); mx[1] = x; mx[2] = cx_make(1.0, 0.0);
    my[0] = cx_mul(y, y); my[1] = y; my[2] = cx_make(1.0, 0.0);
    for (int i = 0; i < 3; i++) {
        ax[i] = cx_abs(mx[i]);
        ay[i] = cx_abs(my[i]);
    }
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            val = cx_add(val, cx_scale(cx_mul(mx[i], my[j]), K[3 * i + j]));
            scale += ax[i] * fabs(K[3 * i + j]) * ay[j];
        }
    double r = cx_abs(val) / (scale > 1e-300 ? scale : 1e-300);
    return isfinite(r) ? r : INFINITY;
}

void mg_vgt_back_substitute(long n, const double *k, const double *y3, double *z, double *res)
{
    if (n <= 0 || n > MG_VGT_MAX_POINTS || !k || !y3 || !z || !res)
        return;
    for (long t = 0; t < n; t++) {
        cx y = cx_load(y3 + 2 * t), x1[2], x3[2];
        roots_x(k + 9 * 1, y, &x1[0], &x1[1]);
        roots_x(k + 9 * 2, y, &x3[0], &x3[1]);
        for (int a = 0; a < 2; a++) {
            cx y1[2];
            roots_y(k + 9 * 0, x1[a], &y1[0], &y1[1]);
            for (int b = 0; b < 2; b++) {
                cx x2[2];
                roots_x(k + 9 * 5, y1[b], &x2[0], &x2[1]);
                for (int c = 0; c < 2; c++) {
                    cx y2[2];
                    roots_y(k + 9 * 4, x2[c], &y2[0], &y2[1]);
                    for (int d = 0; d < 2; d++)
                        for (int e = 0; e < 2; e++) {
                            long idx = 32 * t + 16 * a + 8 * b + 4 * c + 2 * d + e;
                            double *o = z + 12 * idx;
                            cx_store(o, x1[a]); cx_store(o + 2, x2[c]); cx_store(o + 4, x3[e]);
                            cx_store(o + 6, y1[b]); cx_store(o + 8, y2[d]); cx_store(o + 10, y);
                            res[idx] = relative_residual_eq(k + 9 * 3, x3[e], y2[d]);
                        }
                }
            }
        }
    }
}

void mg_vgt_biquadratic_residual(long n, const double *k, const double *z, double *res)
{
    if (n <= 0 || n > MG_VGT_MAX_POINTS || !k || !z || !res)
        return;
    for (long t = 0; t < n; t++)
        for (int i = 0; i < 6; i++)
            res[6 * t + i] = relative_residual_eq(k + 9 * i, cx_load(z + 12 * t + 2 * PAIR_A[i]),
                                                  cx_load(z + 12 * t + 2 * PAIR_B[i]));
}

/* Solve A x = b (complex, n <= 20, row-major, in place) by partial pivoting; 1 if a pivot is zero. */
static int cx_solve(int n, cx *A, cx *b)
{
    for (int c = 0; c < n; c++) {
        int p = c;
        double best = cx_abs1(A[c * n + c]);
        for (int r = c + 1; r < n; r++) {
            double v = cx_abs1(A[r * n + c]);
            if (v > best) {
                best = v;
                p = r;
            }
        }
        if (!(best > 0.0))
            return 1;
        if (p != c) {
            for (int j = 0; j < n; j++) {
                cx t = A[c * n + j]; A[c * n + j] = A[p * n + j]; A[p * n + j] = t;
            }
            cx t = b[c]; b[c] = b[p]; b[p] = t;
        }
        for (int r = c + 1; r < n; r++) {
            if (A[r * n + c].re == 0.0 && A[r * n + c].im == 0.0)
                continue;                       /* the Jacobian of (4) has two entries a row */
            cx f = cx_div(A[r * n + c], A[c * n + c]);
            for (int j = c + 1; j < n; j++)
                A[r * n + j] = cx_sub(A[r * n + j], cx_mul(f, A[c * n + j]));
            b[r] = cx_sub(b[r], cx_mul(f, b[c]));
        }
    }
    for (int r = n - 1; r >= 0; r--) {
        cx s = b[r];
        for (int j = r + 1; j < n; j++)
            s = cx_sub(s, cx_mul(A[r * n + j], b[j]));
        b[r] = cx_div(s, A[r * n + r]);
    }
    return 0;
}

void mg_vgt_newton_biquadratic(long n, const double *k, double *z, int max_iter, double *res)
{
    if (n <= 0 || n > MG_VGT_MAX_POINTS || !k || !z || !res || max_iter < 0 || max_iter > MG_VGT_MAX_STEPS)
        return;
    for (long t = 0; t < n; t++) {
        double *zt = z + 12 * t;
        cx v[6];
        double prev = INFINITY;
        int stalled = 0;
        for (int i = 0; i < 6; i++)
            v[i] = cx_load(zt + 2 * i);
        for (int it = 0; it < max_iter; it++) {
            cx F[6], J[36];
            int ok = 1;
            for (int i = 0; i < 36; i++)
                J[i] = cx_make(0.0, 0.0);
            for (int i = 0; i < 6 && ok; i++) {
                const double *K = k + 9 * i;
                int a = PAIR_A[i], b = PAIR_B[i];
                cx xa = v[a], yb = v[b];
                cx ma[3] = {cx_mul(xa, xa), xa, cx_make(1.0, 0.0)};
                cx mb[3] = {cx_mul(yb, yb), yb, cx_make(1.0, 0.0)};
                cx Kb[3], Ka[3];
                for (int r = 0; r < 3; r++) {
                    Kb[r] = cx_add(cx_add(cx_scale(mb[0], K[3 * r]), cx_scale(mb[1], K[3 * r + 1])),
                                   cx_make(K[3 * r + 2], 0.0));
                    Ka[r] = cx_add(cx_add(cx_scale(ma[0], K[r]), cx_scale(ma[1], K[3 + r])),
                                   cx_make(K[6 + r], 0.0));
                }
                F[i] = cx_add(cx_add(cx_mul(ma[0], Kb[0]), cx_mul(ma[1], Kb[1])), Kb[2]);
                J[6 * i + a] = cx_add(cx_mul(cx_scale(xa, 2.0), Kb[0]), Kb[1]);
                J[6 * i + b] = cx_add(cx_mul(cx_scale(yb, 2.0), Ka[0]), Ka[1]);
                ok = cx_finite(F[i]) && cx_finite(J[6 * i + a]) && cx_finite(J[6 * i + b]);
            }
            if (!ok || cx_solve(6, J, F))
                break;
            double step = 0.0, size = 0.0;
            int finite = 1;
            for (int i = 0; i < 6; i++)
                finite = finite && cx_finite(F[i]);
            if (!finite)
                break;
            for (int i = 0; i < 6; i++) {
                v[i] = cx_sub(v[i], F[i]);
                double s = cx_abs(F[i]), m = cx_abs(v[i]);
                step = s > step ? s : step;
                size = m > size ? m : size;
            }
            if (step <= 1e-13 * (1.0 + size))
                break;
            /* a start that wanders (three steps in a row not 10% shorter than the one before, after
             * six) is given up: converging rows shrink by 2x per step or better (quadratically if
             * the solution is simple, linearly with ratio 1/2 at a double one) */
            stalled = (step > 0.9 * prev) ? stalled + 1 : 0;
            prev = step;
            if ((it >= 6 && stalled >= 3) || !(size < 1e150))
                break;
        }
        double worst = 0.0;
        for (int i = 0; i < 6; i++) {
            cx_store(zt + 2 * i, v[i]);
            double r = relative_residual_eq(k + 9 * i, v[PAIR_A[i]], v[PAIR_B[i]]);
            worst = r > worst ? r : worst;
        }
        res[t] = worst;
    }
}

#define MG_VGT_MAXSIZE 20

/* det'/det of P(lam) = sum_j lam^j M[j] at lam: Gaussian elimination with partial pivoting carried along
 * with its derivative (forward mode), sum of u_ii' / u_ii.  Returns 0; 1 at an exactly singular P(lam)
 * (lam is a root); 2 if the result is not finite. */
static int det_logderiv(int deg, int size, const double *M, cx lam, cx *g)
{
    cx A[MG_VGT_MAXSIZE * MG_VGT_MAXSIZE], D[MG_VGT_MAXSIZE * MG_VGT_MAXSIZE];
    const int nn = size * size;
    for (int r = 0; r < size; r++) {
        int top = 0;                                /* this row's degree */
        for (int j = deg; j > 0 && !top; j--)
            for (int c = 0; c < size; c++)
                if (M[j * nn + r * size + c] != 0.0) {
                    top = j;
                    break;
                }
        for (int c = 0; c < size; c++) {
            int e = r * size + c;
            cx a = cx_make(M[top * nn + e], 0.0), d = cx_make(0.0, 0.0);
            for (int j = top - 1; j >= 0; j--) {    /* Horner for the value and the derivative */
                d = cx_add(cx_mul(d, lam), a);
                a = cx_add(cx_mul(a, lam), cx_make(M[j * nn + e], 0.0));
            }
            A[e] = a;
            D[e] = d;
        }
    }
    cx sum = cx_make(0.0, 0.0);
    for (int c = 0; c < size; c++) {
        int p = c;
        double best = cx_abs1(A[c * size + c]);
        for (int r = c + 1; r < size; r++) {
            double v = cx_abs1(A[r * size + c]);
            if (v > best) {
                best = v;
                p = r;
            }
        }
        if (!isfinite(best))
            return 2;
        if (!(best > 0.0))
            return 1;
        if (p != c)
            for (int j = 0; j < size; j++) {
                cx t = A[c * size + j]; A[c * size + j] = A[p * size + j]; A[p * size + j] = t;
                t = D[c * size + j]; D[c * size + j] = D[p * size + j]; D[p * size + j] = t;
            }
        cx piv = A[c * size + c], dpiv = D[c * size + c];
        sum = cx_add(sum, cx_div(dpiv, piv));
        for (int r = c + 1; r < size; r++) {
            cx l = cx_div(A[r * size + c], piv);
            cx dl = cx_div(cx_sub(D[r * size + c], cx_mul(l, dpiv)), piv);
            if (l.re == 0.0 && l.im == 0.0 && dl.re == 0.0 && dl.im == 0.0)
                continue;
            for (int j = c + 1; j < size; j++) {
                cx u = A[c * size + j], du = D[c * size + j];
                A[r * size + j] = cx_sub(A[r * size + j], cx_mul(l, u));
                D[r * size + j] = cx_sub(D[r * size + j], cx_add(cx_mul(dl, u), cx_mul(l, du)));
            }
        }
    }
    *g = sum;
    return cx_finite(sum) ? 0 : 2;
}

int mg_vgt_det_refine(long n, int deg, int size, const double *M, double *lam, int steps, double *work)
{
    if (n < 0 || n > MG_VGT_MAX_POINTS || deg < 0 || deg > MG_VGT_MAX_DEGREE || size < 1 || size > MG_VGT_MAXSIZE ||
        !M || (n > 0 && (!lam || !work)) || steps < 0 || steps > MG_VGT_MAX_STEPS)
        return -1;
    int it = 0;
    for (; it < steps; it++) {
        int converged = 1;
        for (long i = 0; i < n; i++) {
            cx li = cx_load(lam + 2 * i), g, step = cx_make(0.0, 0.0);
            int s = det_logderiv(deg, size, M, li, &g);
            if (s == 0) {
                cx rep = cx_make(0.0, 0.0);
                for (long j = 0; j < n; j++)
                    if (j != i)
                        rep = cx_add(rep, cx_div(cx_make(1.0, 0.0), cx_sub(li, cx_load(lam + 2 * j))));
                step = cx_div(cx_make(1.0, 0.0), cx_sub(g, rep));
                if (!cx_finite(step) || !(cx_abs(step) < 0.5 * (1.0 + cx_abs(li))))
                    step = cx_make(0.0, 0.0);
            }
            cx_store(work + 2 * i, step);
        }
        for (long i = 0; i < n; i++) {
            cx li = cx_sub(cx_load(lam + 2 * i), cx_load(work + 2 * i));
            cx_store(lam + 2 * i, li);
            if (!(cx_abs(cx_load(work + 2 * i)) < 1e-14 * (1.0 + cx_abs(li))))
                converged = 0;
        }
        if (converged) {
            it++;
            break;
        }
    }
    return it;
}

int mg_vgt_det_deflated(long n, int deg, int size, const double *M, double *lam, long nknown,
                        const double *known, const double *counts, int steps)
{
    if (n < 0 || n > MG_VGT_MAX_POINTS || deg < 0 || deg > MG_VGT_MAX_DEGREE || size < 1 || size > MG_VGT_MAXSIZE ||
        !M || (n > 0 && !lam) || nknown < 0 || nknown > MG_VGT_MAX_POINTS || (nknown > 0 && (!known || !counts)) ||
        steps < 0 || steps > MG_VGT_MAX_STEPS)
        return -1;
    for (long i = 0; i < n; i++) {
        cx x = cx_load(lam + 2 * i);
        for (int it = 0; it < steps; it++) {
            cx g;
            int s = det_logderiv(deg, size, M, x, &g);
            if (s == 1)
                break;                              /* exactly a root */
            cx step = cx_make(NAN, NAN);
            if (s == 0) {
                for (long j = 0; j < nknown; j++)
                    g = cx_sub(g, cx_div(cx_make(counts[j], 0.0), cx_sub(x, cx_load(known + 2 * j))));
                step = cx_div(cx_make(1.0, 0.0), g);
            }
            if (!cx_finite(step) || !(cx_abs(step) < 0.5 * (1.0 + cx_abs(x)))) {
                x = cx_make(NAN, NAN);
                break;
            }
            x = cx_sub(x, step);
            if (cx_abs(step) < 1e-14 * (1.0 + cx_abs(x)))
                break;
        }
        cx_store(lam + 2 * i, x);
    }
    return 0;
}
