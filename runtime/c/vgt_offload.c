/* Numeric kernels of the truss's all-solutions path, called from Python (runtime/vgt); see vgt_offload.h. */
#include "vgt_offload.h"
#include "mg_complex.h"
#include "roots.h"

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
    cx x2 = cx_mul(x, x), y2 = cx_mul(y, y), Kb[3];
    double ax = cx_abs(x), ay = cx_abs(y), sx[3] = {ax * ax, ax, 1.0}, sy[3] = {ay * ay, ay, 1.0}, scale = 0.0;
    for (int r = 0; r < 3; r++) {
        const double a = K[3 * r], b = K[3 * r + 1], c = K[3 * r + 2];
        Kb[r] = cx_make(a * y2.re + b * y.re + c, a * y2.im + b * y.im);
        scale += sx[r] * (fabs(a) * sy[0] + fabs(b) * sy[1] + fabs(c));
    }
    cx val = cx_add(cx_add(cx_mul(x2, Kb[0]), cx_mul(x, Kb[1])), Kb[2]);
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

/* 1 / b by the conjugate (the operands here are far from over- or underflow; callers check finiteness) */
static cx cx_inv(cx b)
{
    double d = 1.0 / (b.re * b.re + b.im * b.im);
    return cx_make(b.re * d, -b.im * d);
}

/* The six biquadratics of the real k[54] at v[6]: F[i], and their derivatives da[i] by v[A_i], db[i] by v[B_i]
 * (the only two nonzeros of row i of the Jacobian). */
static void biquad_eval(const double *k, const cx *v, cx *F, cx *da, cx *db)
{
    for (int i = 0; i < 6; i++) {
        const double *K = k + 9 * i;
        cx x = v[PAIR_A[i]], y = v[PAIR_B[i]], x2 = cx_mul(x, x), y2 = cx_mul(y, y), Kb[3], Kd[3];
        for (int r = 0; r < 3; r++) {
            const double a = K[3 * r], b = K[3 * r + 1], c = K[3 * r + 2];
            Kb[r] = cx_make(a * y2.re + b * y.re + c, a * y2.im + b * y.im);
            Kd[r] = cx_make(2.0 * a * y.re + b, 2.0 * a * y.im);
        }
        F[i] = cx_add(cx_add(cx_mul(x2, Kb[0]), cx_mul(x, Kb[1])), Kb[2]);
        da[i] = cx_add(cx_mul(cx_scale(x, 2.0), Kb[0]), Kb[1]);
        db[i] = cx_add(cx_add(cx_mul(x2, Kd[0]), cx_mul(x, Kd[1])), Kd[2]);
    }
}

/* The variables and equations of (4) form one 6-cycle: equation CYC_E[j] couples CYC_V[j] and CYC_V[j+1]
 * (mod 6), and CYC_V[j] is its x (A) for even j, its y (B) for odd j. */
static const int CYC_V[6] = {0, 3, 1, 4, 2, 5};
static const int CYC_E[6] = {0, 5, 4, 3, 2, 1};

/* Solve J u = r for the Jacobian of (4) given by da, db (as biquad_eval), r indexed by equation, u by
 * variable.  In cycle order J is bidiagonal (row j: u_j, u_j+1) but for its last row (u_5, u_0): Gaussian
 * elimination with partial pivoting keeps that structure (the rows not yet used, plus one "spike" row,
 * the last, that fills in), so it is as stable as the dense one in O(6^2) work at most, O(6) without
 * row swaps.  1 if singular or not finite. */
static int cycle_solve(const cx *da, const cx *db, const cx *r, cx *u)
{
    cx U[6][6], rhs[6], S[6], sb, w[6], inv[6];
    int dense[6];                           /* row j of U is a former spike (else: u_j, u_j+1 only) */
    const cx zero = cx_make(0.0, 0.0);
    for (int j = 0; j < 6; j++)
        S[j] = zero;
    S[0] = da[CYC_E[5]];                    /* row 5: u_0 (its x, A) and u_5 (its y, B) */
    S[5] = db[CYC_E[5]];
    sb = r[CYC_E[5]];
    for (int j = 0; j < 5; j++) {
        int e = CYC_E[j];
        cx *row = U[j];
        for (int c = j + 2; c < 6; c++)
            row[c] = zero;
        row[j] = (j & 1) ? db[e] : da[e];
        row[j + 1] = (j & 1) ? da[e] : db[e];
        rhs[j] = r[e];
        dense[j] = cx_abs1(S[j]) > cx_abs1(row[j]);
        if (dense[j]) {                     /* the spike is the pivot row */
            for (int c = j; c < 6; c++) {
                cx t = row[c]; row[c] = S[c]; S[c] = t;
            }
            cx t = rhs[j]; rhs[j] = sb; sb = t;
        }
        if (!(cx_abs1(row[j]) > 0.0))
            return 1;
        inv[j] = cx_inv(row[j]);
        cx m = cx_mul(S[j], inv[j]);
        int end = dense[j] ? 6 : j + 2;
        for (int c = j + 1; c < end; c++)
            S[c] = cx_sub(S[c], cx_mul(m, row[c]));
        sb = cx_sub(sb, cx_mul(m, rhs[j]));
    }
    if (!(cx_abs1(S[5]) > 0.0))
        return 1;
    w[5] = cx_mul(sb, cx_inv(S[5]));
    for (int j = 4; j >= 0; j--) {
        cx acc = rhs[j];
        for (int c = j + 1, end = dense[j] ? 6 : j + 2; c < end; c++)
            acc = cx_sub(acc, cx_mul(U[j][c], w[c]));
        w[j] = cx_mul(acc, inv[j]);
    }
    for (int j = 0; j < 6; j++) {
        if (!cx_finite(w[j]))
            return 1;
        u[CYC_V[j]] = w[j];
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
            cx F[6], da[6], db[6], dv[6];
            biquad_eval(k, v, F, da, db);
            if (cycle_solve(da, db, F, dv))
                break;
            for (int i = 0; i < 6; i++)
                F[i] = dv[i];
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

/* det'/det of a matrix A (size x size, complex, row-major) whose derivative is D, by Gaussian elimination
 * with partial pivoting carried along with its derivative (forward mode): sum of u_ii' / u_ii.  A and D are
 * overwritten.  Returns 0; 1 at an exactly singular A; 2 if the result is not finite. */
static int lu_logderiv(int size, cx *A, cx *D, cx *g)
{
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
    return lu_logderiv(size, A, D, g);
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

static void mark_duplicates(int n, const cx *f, int *dup);
static double rel_size(const cx *dv, const cx *v);

/* --- det (18) through its structure, and the whole all-solutions pass (see vgt_offload.h) ------------- */

#define DP 16                                   /* p: degree 16 in y1 and in y3 */
#define DQ 4                                    /* q: degree 4 in y1 and in y3 */

/* value and derivative of the real polynomial c[0..e] at the complex y */
static void horner_real(const double *c, int e, cx y, cx *v, cx *d)
{
    cx a = cx_make(c[e], 0.0), b = cx_make(0.0, 0.0);
    for (int j = e - 1; j >= 0; j--) {
        b = cx_add(cx_mul(b, y), a);
        a = cx_add(cx_mul(a, y), cx_make(c[j], 0.0));
    }
    *v = a;
    *d = b;
}

static void horner_cx(const cx *c, int e, cx x, cx *v, cx *d)
{
    cx a = c[e], b = cx_make(0.0, 0.0);
    for (int j = e - 1; j >= 0; j--) {
        b = cx_add(cx_mul(b, x), a);
        a = cx_add(cx_mul(a, x), c[j]);
    }
    *v = a;
    *d = b;
}

/* The four roots of the monic quartic x^4 + a[3] x^3 + ... + a[0] by Ehrlich-Aberth from a circle of radius
 * |a0|^(1/4) (at most 40 sweeps; a root is converged once its step is below 4e-15 relative).  0 when converged. */
static int quartic_roots(const cx *a, cx *x)
{
    static const double DIR[8] = {0.92106099400288508, 0.38941834230865049, -0.38941834230865049,
                                  0.92106099400288508, -0.92106099400288508, -0.38941834230865049,
                                  0.38941834230865049, -0.92106099400288508};   /* exp(i (0.4 + k pi/2)) */
    double R = sqrt(sqrt(cx_abs(a[0])));
    if (!(R > 1e-150) || !isfinite(R))
        R = 1.0;
    for (int k = 0; k < 4; k++)
        x[k] = cx_make(R * DIR[2 * k], R * DIR[2 * k + 1]);
    int done[4] = {0, 0, 0, 0}, ndone = 0;
    for (int it = 0; it < 40 && ndone < 4; it++) {
        for (int k = 0; k < 4; k++) {
            if (done[k])
                continue;
            cx v = cx_add(x[k], a[3]), d = cx_make(1.0, 0.0);
            for (int j = 2; j >= 0; j--) {              /* Horner, value and derivative */
                d = cx_add(cx_mul(d, x[k]), v);
                v = cx_add(cx_mul(v, x[k]), a[j]);
            }
            if (v.re == 0.0 && v.im == 0.0) {
                done[k] = 1;
                ndone++;
                continue;
            }
            cx rep = cx_make(0.0, 0.0);
            for (int j = 0; j < 4; j++)
                if (j != k)
                    rep = cx_add(rep, cx_div(cx_make(1.0, 0.0), cx_sub(x[k], x[j])));
            cx step = cx_div(cx_make(1.0, 0.0), cx_sub(cx_div(d, v), rep));
            if (!cx_finite(step))
                return 1;
            x[k] = cx_sub(x[k], step);
            if (cx_abs1(step) <= 4e-15 * (1.0 + cx_abs1(x[k]))) {
                done[k] = 1;
                ndone++;
            }
        }
    }
    return ndone < 4;
}

/* det'/det of the 20x20 Sylvester matrix (18) from the values pv, qv and y3-derivatives pd, qd of the
 * coefficients of y1^i (columns y1^19 .. 1; rows: p times y1^3 .. 1, then q times y1^15 .. 1) */
static int sylvester_logderiv(const cx *pv, const cx *pd, const cx *qv, const cx *qd, cx *g)
{
    enum { N = DP + DQ };
    cx A[N * N], D[N * N];
    for (int i = 0; i < N * N; i++)
        A[i] = D[i] = cx_make(0.0, 0.0);
    for (int s = 0; s < DQ; s++)
        for (int i = 0; i <= DP; i++) {
            A[s * N + s + i] = pv[DP - i];
            D[s * N + s + i] = pd[DP - i];
        }
    for (int t = 0; t < DP; t++)
        for (int i = 0; i <= DQ; i++) {
            A[(DQ + t) * N + t + i] = qv[DQ - i];
            D[(DQ + t) * N + t + i] = qd[DQ - i];
        }
    return lu_logderiv(N, A, D, g);
}

int mg_vgt_eliminant_logderiv(void *ctx, double re, double im, double *g_re, double *g_im)
{
    const mg_vgt_eliminant *E = (const mg_vgt_eliminant *)ctx;
    if (!E || !E->p || !E->q || !g_re || !g_im)
        return 2;
    cx y = cx_make(re, im), pv[DP + 1], pd[DP + 1], qv[DQ + 1], qd[DQ + 1], g;
    for (int i = 0; i <= DP; i++)
        horner_real(E->p + i * (DP + 1), DP, y, &pv[i], &pd[i]);
    for (int i = 0; i <= DQ; i++)
        horner_real(E->q + i * (DQ + 1), DQ, y, &qv[i], &qd[i]);
    /* Res(q, p) = lc(q)^16 prod_{q(beta) = 0} p(beta): g = 16 lc'/lc + sum (p_y3 + p_y1 beta') / p,
     * beta' = -q_y3 / q_y1, over the four roots beta of q in y1 */
    double qmax = 0.0;
    for (int i = 0; i <= DQ; i++)
        qmax = fmax(qmax, cx_abs1(qv[i]));
    int ok = cx_abs1(qv[DQ]) > 1e-6 * qmax;
    cx beta[DQ], mono[DQ];
    if (ok) {
        for (int i = 0; i < DQ; i++)
            mono[i] = cx_div(qv[i], qv[DQ]);
        ok = quartic_roots(mono, beta) == 0;
    }
    if (ok) {                                   /* close roots beta: the terms are ill-conditioned */
        for (int a = 0; a < DQ && ok; a++)
            for (int b = a + 1; b < DQ && ok; b++)
                ok = cx_abs1(cx_sub(beta[a], beta[b])) > 1e-3 * (1.0 + cx_abs1(beta[a]));
    }
    if (ok) {
        g = cx_div(cx_scale(qd[DQ], (double)DP), qv[DQ]);
        for (int k = 0; k < DQ; k++) {
            cx b = beta[k], P, Py1, Py3, Qy1, Qy3, unused;
            horner_cx(pv, DP, b, &P, &Py1);
            horner_cx(pd, DP, b, &Py3, &unused);
            horner_cx(qv, DQ, b, &unused, &Qy1);
            horner_cx(qd, DQ, b, &Qy3, &unused);
            if (P.re == 0.0 && P.im == 0.0)
                return 1;
            g = cx_add(g, cx_div(cx_sub(Py3, cx_mul(Py1, cx_div(Qy3, Qy1))), P));
        }
        if (cx_finite(g)) {
            *g_re = g.re;
            *g_im = g.im;
            return 0;
        }
    }
    int s = sylvester_logderiv(pv, pd, qv, qd, &g);
    if (s)
        return s;
    *g_re = g.re;
    *g_im = g.im;
    return 0;
}

/* the angle-like coordinates (1 + i z) / (1 - i z) = exp(2 i atan z) of a rotated half-angle row: two
 * rows are the same solution when these agree (also for |z| large) */
static void unit_coords(const cx *z, cx *f)
{
    for (int i = 0; i < 6; i++) {
        /* (1 - im + i re) / (1 + im - i re) = (1 - im + i re)(1 + im + i re) / |1 + im - i re|^2 */
        double a = 1.0 - z[i].im, b = 1.0 + z[i].im, re = z[i].re, d = 1.0 / (b * b + re * re);
        f[i] = cx_make((a * b - re * re) * d, re * (a + b) * d);
    }
}

typedef struct {
    int n, overflow;
    cx z[MG_VGT_SOLUTIONS * 6], f[MG_VGT_SOLUTIONS * 6];
} sol_set;

/* add z (6 complex) unless it is already in S (max |f - f'| < 1e-7); 1 if added */
static int add_distinct(sol_set *S, const cx *z)
{
    cx f[6];
    unit_coords(z, f);
    for (int i = 0; i < 6; i++)
        if (!cx_finite(f[i]))
            return 0;
    for (int j = 0; j < S->n; j++) {
        double d = 0.0;
        for (int i = 0; i < 6 && d < 1e-7; i++)
            d = fmax(d, cx_abs(cx_sub(f[i], S->f[6 * j + i])));
        if (d < 1e-7)
            return 0;
    }
    if (S->n >= MG_VGT_SOLUTIONS) {
        S->overflow++;
        return 0;
    }
    memcpy(S->z + 6 * S->n, z, 6 * sizeof(cx));
    memcpy(S->f + 6 * S->n, f, 6 * sizeof(cx));
    S->n++;
    return 1;
}

/* Newton on (4) from chain rows zc (6 complex each) of one back-substitution, the ones in idx[0..m);
 * the converged ones (relative residual < 1e-9) added to S.  Returns the number added. */
static int polish_add(sol_set *S, const double *k, const double *zc, const int *idx, int m, long *newtons)
{
    int added = 0;
    for (int t = 0; t < m; t++) {
        double zz[12], res;
        memcpy(zz, zc + 12 * idx[t], sizeof zz);
        mg_vgt_newton_biquadratic(1, k, zz, 25, &res);
        (*newtons)++;
        if (res < 1e-9) {
            cx v[6];
            for (int i = 0; i < 6; i++)
                v[i] = cx_load(zz + 2 * i);
            added += add_distinct(S, v);
        }
    }
    return added;
}

/* chains of one y3 ordered by residual (insertion sort of 32) */
static void order_chains(const double *res, int *idx)
{
    for (int i = 0; i < 32; i++) {
        int j = i;
        idx[i] = i;
        while (j > 0 && res[idx[j - 1]] > res[i]) {
            idx[j] = idx[j - 1];
            j--;
        }
        idx[j] = i;
    }
}

/* 2. every chain of the (exact) y3 of solutions from..S->n-1 that fits eq 4 to 1e-6, polished: all the
 * solutions sharing a multiple root y3 (each y3 once: done[] holds the ones treated) */
static void shared_y3(sol_set *S, const double *k, int from, cx *done, int *ndone, long *newtons)
{
    for (int j = from; j < S->n; j++) {
        cx y = S->z[6 * j + 5];
        int seen = 0;
        for (int t = 0; t < *ndone && !seen; t++)
            seen = cx_abs(cx_sub(done[t], y)) <= 1e-9 * (1.0 + cx_abs(y));
        if (seen || *ndone >= MG_VGT_SOLUTIONS)
            continue;
        done[(*ndone)++] = y;
        double zc[32 * 12], res[32], yy[2] = {y.re, y.im};
        int idx[32], m = 0;
        mg_vgt_back_substitute(1, k, yy, zc, res);
        for (int c = 0; c < 32; c++)
            if (res[c] < 1e-6)
                idx[m++] = c;
        polish_add(S, k, zc, idx, m, newtons);
    }
}

int mg_vgt_eliminant_roots(const double *p, const double *q, double *y3, int max_sweeps, double tol,
                           int *converged_mask, mg_roots_report *report)
{
    mg_vgt_eliminant E;
    E.p = p;
    E.q = q;
    if (!p || !q) {
        mg_roots_report r = {MG_E_ARGUMENT, 0, 0, 0, 0, 0.0};
        if (report)
            *report = r;
        return MG_E_ARGUMENT;
    }
    return mg_roots_aberth(MG_VGT_SOLUTIONS, mg_vgt_eliminant_logderiv, &E, y3, max_sweeps, tol, converged_mask,
                           report);
}

int mg_vgt_solve_all(const double *k, const double *p, const double *q, double *y3, int max_sweeps,
                     double tol, double *z, mg_vgt_solve_report *report)
{
    mg_roots_report rr;
    int st = mg_vgt_eliminant_roots(p, q, y3, max_sweeps, tol, 0, &rr);
    if (st == MG_E_ARGUMENT || st == MG_E_INPUT) {
        mg_vgt_solve_report rep;
        memset(&rep, 0, sizeof rep);
        rep.status = st;
        if (report)
            *report = rep;
        return st;
    }
    st = mg_vgt_recover_all(k, y3, z, report);
    if (report) {
        report->sweeps = rr.iterations;
        report->roots_converged = rr.converged;
        report->evaluations = rr.evaluations;
    }
    return st;
}

int mg_vgt_recover_all(const double *k, const double *y3, double *z, mg_vgt_solve_report *report)
{
    mg_vgt_solve_report rep;
    memset(&rep, 0, sizeof rep);
    rep.status = MG_E_ARGUMENT;
    if (!k || !y3 || !z) {
        if (report)
            *report = rep;
        return rep.status;
    }
    for (int i = 0; i < 54; i++)
        if (!isfinite(k[i])) {
            rep.status = MG_E_INPUT;
            if (report)
                *report = rep;
            return rep.status;
        }
    /* 2. each root's best chain (best four when even the best fits eq 4 worse than 1e-8), polished by
     * Newton on (4); then every chain at each exact y3 found (the solutions of a multiple root) */
    sol_set S;
    S.n = S.overflow = 0;
    cx done[MG_VGT_SOLUTIONS];
    int ndone = 0;
    for (int r = 0; r < MG_VGT_SOLUTIONS; r++) {
        double zc[32 * 12], res[32];
        int idx[32];
        mg_vgt_back_substitute(1, k, y3 + 2 * r, zc, res);
        order_chains(res, idx);
        int m = res[idx[0]] > 1e-8 ? 4 : 1;
        polish_add(&S, k, zc, idx, m, &rep.newton_runs);
    }
    rep.first_pass = S.n;
    shared_y3(&S, k, 0, done, &ndone, &rep.newton_runs);
    /* 3. roots not claimed by a found y3 (each distinct found y3 claims as many of its nearest roots,
     * within 0.5 relative, as solutions share it): all 32 chains polished */
    for (int round = 0; round < 2 && S.n < MG_VGT_SOLUTIONS; round++) {
        int claimed[MG_VGT_SOLUTIONS] = {0};
        for (int t = 0; t < ndone; t++) {
            int share = 0;
            for (int j = 0; j < S.n; j++)
                share += cx_abs(cx_sub(S.z[6 * j + 5], done[t])) <= 1e-9 * (1.0 + cx_abs(done[t]));
            for (int c = 0; c < share; c++) {
                int best = -1;
                double bd = 0.5;
                for (int r = 0; r < MG_VGT_SOLUTIONS; r++) {
                    if (claimed[r])
                        continue;
                    double d = cx_abs(cx_sub(cx_load(y3 + 2 * r), done[t])) / (1.0 + cx_abs(done[t]));
                    if (d < bd) {
                        bd = d;
                        best = r;
                    }
                }
                if (best >= 0)
                    claimed[best] = 1;
            }
        }
        int before = S.n;
        for (int r = 0; r < MG_VGT_SOLUTIONS && S.n < MG_VGT_SOLUTIONS; r++) {
            if (claimed[r])
                continue;
            double zc[32 * 12], res[32];
            int idx[32], m = 0;
            mg_vgt_back_substitute(1, k, y3 + 2 * r, zc, res);
            order_chains(res, idx);
            while (m < 32 && isfinite(res[idx[m]]))
                m++;
            rep.unclaimed++;
            polish_add(&S, k, zc, idx, m, &rep.newton_runs);
        }
        if (S.n == before)
            break;
        shared_y3(&S, k, before, done, &ndone, &rep.newton_runs);
    }
    for (int j = 0; j < S.n; j++)
        for (int i = 0; i < 6; i++)
            cx_store(z + 12 * j + 2 * i, S.z[6 * j + i]);
    rep.found = S.n;
    rep.overflow = S.overflow;
    rep.status = (S.n == MG_VGT_SOLUTIONS && !S.overflow) ? MG_OK : MG_E_NOT_CONVERGED;
    if (report)
        *report = rep;
    return rep.status;
}

/* the six biquadratics of k at v, values only */
static void biquad_values(const double *k, const cx *v, cx *F)
{
    for (int i = 0; i < 6; i++) {
        const double *K = k + 9 * i;
        cx x = v[PAIR_A[i]], y = v[PAIR_B[i]], x2 = cx_mul(x, x), y2 = cx_mul(y, y), Kb[3];
        for (int r = 0; r < 3; r++)
            Kb[r] = cx_make(K[3 * r] * y2.re + K[3 * r + 1] * y.re + K[3 * r + 2], K[3 * r] * y2.im + K[3 * r + 1] * y.im);
        F[i] = cx_add(cx_add(cx_mul(x2, Kb[0]), cx_mul(x, Kb[1])), Kb[2]);
    }
}

/* max over the six equations of |F_i| / sum |terms| (|.|_1 for the sizes: within sqrt 2 of
 * relative_residual_eq, without its square roots) for F = biquad_eval's at v */
static double residual_fast(const double *k, const cx *v, const cx *F)
{
    double worst = 0.0;
    for (int i = 0; i < 6; i++) {
        const double *K = k + 9 * i;
        double ax = cx_abs1(v[PAIR_A[i]]), ay = cx_abs1(v[PAIR_B[i]]), sx[3] = {ax * ax, ax, 1.0}, scale = 0.0;
        for (int r = 0; r < 3; r++)
            scale += sx[r] * ((fabs(K[3 * r]) * ay + fabs(K[3 * r + 1])) * ay + fabs(K[3 * r + 2]));
        double q = cx_abs1(F[i]) / (scale > 1e-300 ? scale : 1e-300);
        worst = q > worst ? q : worst;
    }
    return isfinite(worst) ? worst : INFINITY;
}

/* Newton on (4) with k from v (in/out), at most max_iter steps, until a step is below 1e-9 relative (|.|_1
 * per coordinate over 1 + |v_i|), or what it leaves, estimated from the last two steps, below 1e-14; or,
 * after a first step below 1e-6 (well inside the quadratic basin: a good predictor), the relative residual
 * there is below 1e-14 (the same level, as a backward error; saves the second Jacobian of most rows).
 * Gives up when a step is not finite or not shorter than 0.9 of the one before after the third.  Returns
 * the relative residual at the answer (residual_fast), +inf when it did not converge. */
static double newton_row(const double *k, cx *v, int max_iter)
{
    double prev = INFINITY;
    for (int it = 0; it < max_iter; it++) {
        cx F[6], da[6], db[6], dv[6];
        biquad_eval(k, v, F, da, db);
        if (cycle_solve(da, db, F, dv))
            return INFINITY;
        double s = rel_size(dv, v);
        if (!(s < INFINITY) || (it >= 3 && s > 0.9 * prev))
            return INFINITY;
        for (int i = 0; i < 6; i++)
            v[i] = cx_sub(v[i], dv[i]);
        /* converged: this step tiny, or (quadratic convergence, e_k+1 ~ s_k^3 / s_k-1^2) what it leaves is */
        if (s <= 1e-9 || (it > 0 && s * s * s <= 1e-14 * prev * prev)) {
            biquad_values(k, v, F);
            return residual_fast(k, v, F);
        }
        if (it == 0 && s <= 1e-6) {
            biquad_values(k, v, F);
            double r = residual_fast(k, v, F);
            if (r <= 1e-14)
                return r;
        }
        prev = s;
    }
    return INFINITY;
}

int mg_vgt_continue_all(const double *k, long n, double *z, int max_iter, int *distinct)
{
    if (!k || !z || n < 1 || n > MG_VGT_SOLUTIONS || max_iter < 1 || max_iter > MG_VGT_MAX_STEPS)
        return MG_E_ARGUMENT;
    for (int i = 0; i < 54; i++)
        if (!isfinite(k[i]))
            return MG_E_INPUT;
    cx f[6 * MG_VGT_SOLUTIONS] = {{0.0, 0.0}};   /* only the first m rows are read; zeroed for -Wmaybe-uninitialized */
    int dup[MG_VGT_SOLUTIONS], ok = 1, m = 0;
    for (long t = 0; t < n; t++) {
        cx v[6];
        for (int i = 0; i < 6; i++)
            v[i] = cx_load(z + 12 * t + 2 * i);
        double res = newton_row(k, v, max_iter);
        for (int i = 0; i < 6; i++)
            cx_store(z + 12 * t + 2 * i, v[i]);
        int good = res < 1e-9;
        if (good) {
            unit_coords(v, f + 6 * m);
            for (int i = 0; i < 6; i++)
                good = good && cx_finite(f[6 * m + i]);
        }
        if (good)
            m++;
        else
            ok = 0;
    }
    mark_duplicates(m, f, dup);
    int nd = 0;
    for (int i = 0; i < m; i++)
        nd += !dup[i];
    if (nd < m)
        ok = 0;                                  /* two paths met: one of them jumped */
    if (distinct)
        *distinct = nd;
    return ok ? MG_OK : MG_E_NOT_CONVERGED;
}

/* --- Cold start by a parameter homotopy from the solutions of another pose (see vgt_offload.h) -------- */

/* H(z, t) = (1 - t) g F0(z) + t F1(z), F0, F1 the biquadratics of k0, k1: H at (v, t), its Jacobian
 * (da, db as biquad_eval) and dH/dt = F1 - g F0. */
typedef struct {
    const double *k0, *k1;
    cx g;
} homotopy;

static void hom_eval(const homotopy *h, const cx *v, double t, cx *H, cx *da, cx *db, cx *Ht)
{
    cx F0[6], a0[6], b0[6], F1[6], a1[6], b1[6];
    biquad_eval(h->k0, v, F0, a0, b0);
    biquad_eval(h->k1, v, F1, a1, b1);
    cx g0 = cx_scale(h->g, 1.0 - t);
    for (int i = 0; i < 6; i++) {
        cx gF0 = cx_mul(h->g, F0[i]);
        H[i] = cx_add(cx_scale(gF0, 1.0 - t), cx_scale(F1[i], t));
        da[i] = cx_add(cx_mul(g0, a0[i]), cx_scale(a1[i], t));
        db[i] = cx_add(cx_mul(g0, b0[i]), cx_scale(b1[i], t));
        if (Ht)
            Ht[i] = cx_sub(F1[i], gF0);
    }
}

/* dz/dt at (v, t) into dv; 1 if the Jacobian is singular */
static int hom_tangent(const homotopy *h, const cx *v, double t, cx *dv)
{
    cx H[6], da[6], db[6], Ht[6];
    hom_eval(h, v, t, H, da, db, Ht);
    if (cycle_solve(da, db, Ht, dv))
        return 1;
    for (int i = 0; i < 6; i++)
        dv[i] = cx_scale(dv[i], -1.0);
    return 0;
}

/* largest |dv_i| / (1 + |v_i|) */
static double rel_size(const cx *dv, const cx *v)
{
    double m = 0.0;
    for (int i = 0; i < 6; i++) {
        double s = cx_abs1(dv[i]) / (1.0 + cx_abs1(v[i]));
        m = s > m ? s : m;
    }
    return isfinite(m) ? m : INFINITY;
}

/* Newton on H(., t) from v (in/out): at most 3 steps, the first at most first_max (relative), each next at
 * most a quarter of the one before (a point in the basin of this path's solution, not another's).
 * 0 once a step is below tol (or the first below 3e-3); *first: the first step's size; tan[6] (if not NULL): dz/dt at the last
 * point evaluated (within tol of v: the next step's tangent at the cost of one more solve). */
static int hom_correct(const homotopy *h, cx *v, double t, double first_max, double tol, double *first, cx *tan,
                       long *evals)
{
    double prev = INFINITY;
    *first = INFINITY;
    for (int it = 0; it < 3; it++) {
        cx H[6], da[6], db[6], dv[6], Ht[6];
        hom_eval(h, v, t, H, da, db, Ht);
        (*evals)++;
        if (cycle_solve(da, db, H, dv))
            return 1;
        double s = rel_size(dv, v);
        if (it == 0)
            *first = s;
        if (!(s <= (it == 0 ? first_max : 0.25 * prev)))
            return 1;
        for (int i = 0; i < 6; i++)
            v[i] = cx_sub(v[i], dv[i]);
        /* one step is enough below 3e-3: what it leaves, O(s^2), the next step corrects (a path that
         * jumped shows at the end, as two paths on one solution) */
        if (s <= tol || (it == 0 && s <= 3e-3)) {
            if (!tan)
                return 0;
            if (cycle_solve(da, db, Ht, tan))
                return 1;
            for (int i = 0; i < 6; i++)
                tan[i] = cx_scale(tan[i], -1.0);
            return 0;
        }
        prev = s;
    }
    return 1;
}

/* Track one path of H from v (a solution at t = 0) to t = 1: RK4 predictor on dz/dt (its first stage is
 * the tangent the corrector left), Newton corrector, the step aimed at a first corrector step of 3e-3
 * (O(dt^5)), halved on failure; at t = 1 the caller polishes (Newton on (4)).  (A cubic Hermite predictor through the last two points costs no
 * evaluation but needs twice the steps: no gain.)  0 when t = 1 was reached. */
static int hom_track(const homotopy *h, cx *v, double hmax, int max_steps, long *steps, long *rejected, long *evals)
{
    double t = 0.0, dt = 0.1 * hmax;
    cx d[6];
    if (hom_tangent(h, v, t, d))
        return 1;
    (*evals)++;
    for (int n = 0; n < max_steps; n++) {
        int last = dt >= 1.0 - t;
        if (last)
            dt = 1.0 - t;
        cx p[6], dn[6], k2[6], k3[6], k4[6], w[6];
        (*steps)++;
        for (int i = 0; i < 6; i++)
            w[i] = cx_add(v[i], cx_scale(d[i], 0.5 * dt));
        int bad = hom_tangent(h, w, t + 0.5 * dt, k2);
        for (int i = 0; i < 6 && !bad; i++)
            w[i] = cx_add(v[i], cx_scale(k2[i], 0.5 * dt));
        bad = bad || hom_tangent(h, w, t + 0.5 * dt, k3);
        for (int i = 0; i < 6 && !bad; i++)
            w[i] = cx_add(v[i], cx_scale(k3[i], dt));
        bad = bad || hom_tangent(h, w, t + dt, k4);
        *evals += 3;
        for (int i = 0; i < 6 && !bad; i++)
            p[i] = cx_add(v[i], cx_scale(cx_add(cx_add(d[i], k4[i]), cx_scale(cx_add(k2[i], k3[i]), 2.0)), dt / 6.0));
        double first = INFINITY;
        bad = bad || hom_correct(h, p, last ? 1.0 : t + dt, 0.02, 1e-5, &first, dn, evals);
        if (bad) {
            dt *= 0.5;
            (*rejected)++;
            if (dt < 1e-9)
                return 1;
            continue;
        }
        memcpy(v, p, sizeof p);
        if (last)
            return 0;
        memcpy(d, dn, sizeof d);
        t += dt;
        double grow = first > 0.0 ? pow(3e-3 / first, 0.2) : 3.0;
        dt = fmin(dt * fmin(fmax(grow, 0.5), 3.0), hmax);
    }
    return 1;
}

/* Rows i of f[6 n] (unit coordinates) that repeat an earlier one (max |f - f'| < 1e-7) get dup[i] = 1:
 * sorted by Re f_0, each row is compared only with the rows within 1e-7 of it in that key. */
static void mark_duplicates(int n, const cx *f, int *dup)
{
    int idx[MG_VGT_SOLUTIONS], tmp[MG_VGT_SOLUTIONS];
    for (int i = 0; i < n; i++) {
        idx[i] = i;
        dup[i] = 0;
    }
    for (int w = 1; w < n; w *= 2)              /* bottom-up merge sort by Re f_0 */
        for (int lo = 0; lo < n - w; lo += 2 * w) {
            int mid = lo + w, hi = lo + 2 * w < n ? lo + 2 * w : n, a = lo, b = mid, o = lo;
            while (a < mid && b < hi)
                tmp[o++] = f[6 * idx[b]].re < f[6 * idx[a]].re ? idx[b++] : idx[a++];
            while (a < mid)
                tmp[o++] = idx[a++];
            while (b < hi)
                tmp[o++] = idx[b++];
            memcpy(idx + lo, tmp + lo, (size_t)(hi - lo) * sizeof(int));
        }
    for (int a = 0; a < n; a++) {
        int i = idx[a];
        if (dup[i])
            continue;
        for (int b = a + 1; b < n && f[6 * idx[b]].re - f[6 * i].re < 1e-7; b++) {
            int j = idx[b];
            double d = 0.0;
            for (int c = 0; c < 6 && d < 1e-7; c++)
                d = fmax(d, cx_abs(cx_sub(f[6 * i + c], f[6 * j + c])));
            if (d < 1e-7)
                dup[j > i ? j : i] = 1;     /* the later row is the repeat */
        }
    }
}

/* Newton on (4) with k to full accuracy from row v; converged: relative residual < 1e-9 and finite unit
 * coordinates f[6] */
static int finish_row(const double *k, double *zrow, cx *f)
{
    double res;
    mg_vgt_newton_biquadratic(1, k, zrow, 25, &res);
    if (!(res < 1e-9))
        return 0;
    cx v[6];
    for (int i = 0; i < 6; i++)
        v[i] = cx_load(zrow + 2 * i);
    unit_coords(v, f);
    for (int i = 0; i < 6; i++)
        if (!cx_finite(f[i]))
            return 0;
    return 1;
}

static int normalised_k(const double *k, double *kn)
{
    for (int i = 0; i < 6; i++) {
        double m = 0.0;
        for (int j = 0; j < 9; j++)
            m = fmax(m, fabs(k[9 * i + j]));
        if (!(m > 0.0) || !isfinite(m))
            return 1;
        for (int j = 0; j < 9; j++)
            kn[9 * i + j] = k[9 * i + j] / m;
    }
    return 0;
}

int mg_vgt_solve_homotopy(const double *k0, const double *z0, const double *k1, double *z,
                          mg_vgt_homotopy_report *report)
{
    mg_vgt_homotopy_report rep;
    memset(&rep, 0, sizeof rep);
    rep.status = MG_E_ARGUMENT;
    double kn0[54], kn1[54];
    if (k0 && z0 && k1 && z) {
        rep.status = MG_E_INPUT;
        int finite = 1;
        for (int i = 0; i < 54; i++)
            finite = finite && isfinite(k0[i]) && isfinite(k1[i]);
        for (int i = 0; i < 12 * MG_VGT_SOLUTIONS; i++)
            finite = finite && isfinite(z0[i]);
        if (finite && !normalised_k(k0, kn0) && !normalised_k(k1, kn1))
            rep.status = MG_OK;
    }
    if (rep.status != MG_OK) {
        if (report)
            *report = rep;
        return rep.status;
    }
    /* the gamma trick: with a generic complex g the 128 paths stay apart for t in [0, 1) */
    homotopy h;
    h.k0 = kn0;
    h.k1 = kn1;
    h.g = cx_make(0.6513797483013, 0.7587506129821);     /* |g| = 1, arg g = 0.862 */
    cx f[6 * MG_VGT_SOLUTIONS];
    int ok[MG_VGT_SOLUTIONS], dup[MG_VGT_SOLUTIONS];
    for (int pass = 0; pass < 3; pass++) {
        double hmax = pass == 0 ? 1.0 : (pass == 1 ? 0.05 : 0.01);
        int todo = 0;
        if (pass > 0) {                     /* many lost paths: not a generic pose (the caller falls back) */
            int lost = 0;
            for (int r = 0; r < MG_VGT_SOLUTIONS; r++)
                lost += !ok[r] || dup[r];
            if (lost > 32)
                break;
        }
        for (int r = 0; r < MG_VGT_SOLUTIONS; r++) {
            if (pass > 0 && ok[r] && !dup[r])
                continue;
            if (pass > 0)
                rep.retracked++;
            todo++;
            cx v[6];
            for (int i = 0; i < 6; i++)
                v[i] = cx_load(z0 + 12 * r + 2 * i);
            int bad = hom_track(&h, v, hmax, pass == 0 ? 100 : 400, &rep.steps, &rep.rejected, &rep.evaluations);
            for (int i = 0; i < 6; i++)
                cx_store(z + 12 * r + 2 * i, v[i]);
            ok[r] = !bad && finish_row(k1, z + 12 * r, f + 6 * r);
            if (!ok[r])
                for (int i = 0; i < 6; i++)
                    f[6 * r + i] = cx_make(NAN, NAN);
        }
        if (!todo)
            break;
        /* rows that met another: both tracked again (which one jumped is not known) */
        int any = 0;
        mark_duplicates(MG_VGT_SOLUTIONS, f, dup);
        for (int r = 0; r < MG_VGT_SOLUTIONS; r++)
            if (dup[r]) {
                any = 1;
                for (int s = 0; s < MG_VGT_SOLUTIONS; s++) {
                    double d = 0.0;
                    for (int c = 0; c < 6 && d < 1e-7; c++)
                        d = fmax(d, cx_abs(cx_sub(f[6 * r + c], f[6 * s + c])));
                    if (s != r && d < 1e-7)
                        dup[s] = 1;
                }
            }
        int missing = any;
        for (int r = 0; r < MG_VGT_SOLUTIONS; r++)
            missing = missing || !ok[r];
        if (!missing)
            break;
    }
    int n = 0;
    mark_duplicates(MG_VGT_SOLUTIONS, f, dup);
    for (int r = 0; r < MG_VGT_SOLUTIONS; r++) {
        if (!ok[r])
            rep.failed++;
        else if (!dup[r]) {
            if (n != r)
                memmove(z + 12 * n, z + 12 * r, 12 * sizeof(double));
            n++;
        }
    }
    rep.found = n;
    rep.status = n == MG_VGT_SOLUTIONS ? MG_OK : MG_E_NOT_CONVERGED;
    if (report)
        *report = rep;
    return rep.status;
}

void mg_vgt_angles(long n, const double *z, const double *offsets, double *angles, int *near_real)
{
    if (n <= 0 || n > MG_VGT_MAX_POINTS || !z || !offsets || !angles)
        return;
    for (long t = 0; t < n; t++) {
        double imax = 0.0;
        for (int i = 0; i < 6; i++) {
            /* 2 atan(a + ib) = atan2(2a, 1 - a^2 - b^2) + i/2 ln((a^2 + (1+b)^2) / (a^2 + (1-b)^2)) */
            double a = z[12 * t + 2 * i], b = z[12 * t + 2 * i + 1], d = a * a + (1.0 - b) * (1.0 - b);
            double re = atan2(2.0 * a, (1.0 - b) * (1.0 + b) - a * a) + offsets[i];
            double im = 0.5 * log1p(4.0 * b / d);
            angles[12 * t + 2 * i] = re;
            angles[12 * t + 2 * i + 1] = im;
            imax = fmax(imax, fabs(im));
        }
        if (near_real)
            near_real[t] = imax < 1e-7;          /* false for NaN too */
    }
}

/* --- One warm step in one call (see vgt_offload.h) ------------------------------------------------------ */

/* kr = Ma^T K Mb per equation, M the Moebius matrix of tau = tan(offset / 2) (half_angle.py's rotate_k) */
static void rotate_k(const double *k, const double *offsets, double *kr)
{
    double M[6][9];
    for (int v = 0; v < 6; v++) {
        double t = tan(0.5 * offsets[v]), m[9] = {1.0, 2 * t, t * t, -t, 1 - t * t, t, t * t, -2 * t, 1.0};
        memcpy(M[v], m, sizeof m);
    }
    for (int e = 0; e < 6; e++) {
        const double *K = k + 9 * e, *A = M[PAIR_A[e]], *B = M[PAIR_B[e]];
        double T[9];
        for (int r = 0; r < 3; r++)              /* T = Ma^T K */
            for (int j = 0; j < 3; j++)
                T[3 * r + j] = A[r] * K[j] + A[3 + r] * K[3 + j] + A[6 + r] * K[6 + j];
        for (int r = 0; r < 3; r++)
            for (int c = 0; c < 3; c++)
                kr[9 * e + 3 * r + c] = T[3 * r] * B[c] + T[3 * r + 1] * B[3 + c] + T[3 * r + 2] * B[6 + c];
    }
}

/* the real parts of 2 atan z + offsets of row z[12] when every imaginary part is below 1e-7 (as
 * mg_vgt_angles, which gives the same mask): 1, else 0 (stops at the first coordinate that is not) */
static int near_real_row(const double *z, const double *offsets, double *angles)
{
    for (int i = 0; i < 6; i++) {
        double a = z[2 * i], b = z[2 * i + 1], d = a * a + (1.0 - b) * (1.0 - b);
        if (!(fabs(0.5 * log1p(4.0 * b / d)) < 1e-7))
            return 0;
        angles[i] = atan2(2.0 * a, (1.0 - b) * (1.0 + b) - a * a) + offsets[i];
    }
    return 1;
}

/* row a before row b in the order of numpy's lexsort on the angles rounded to 1e-9 (first column first) */
static int rounded_less(const double *a, const double *b)
{
    for (int i = 0; i < 6; i++) {
        double x = rint(a[i] * 1e9), y = rint(b[i] * 1e9);
        if (x != y)
            return x < y;
    }
    return 0;
}

/* z = the Lagrange extrapolation at t = a of the solutions of states s[0..n-1] at t[0..n-1] (n = 2, 3) */
static void extrapolate(int n, const double *const *s, const double *t, double a, double *z)
{
    double w[3];
    for (int j = 0; j < n; j++) {
        w[j] = 1.0;
        for (int l = 0; l < n; l++)
            if (l != j)
                w[j] *= (a - t[l]) / (t[j] - t[l]);
    }
    for (int i = 0; i < 12 * MG_VGT_SOLUTIONS; i++) {
        double acc = 0.0;
        for (int j = 0; j < n; j++)
            acc += w[j] * s[j][54 + i];
        z[i] = acc;
    }
}

int mg_vgt_warm_step(const mg_vgt_warm_model *wm, const double *pose, const double *prev, const double *before,
                     const double *before2, double *state, double *real, int *info, mg_vgt_warm_report *report)
{
    if (!report)
        return MG_E_ARGUMENT;
    memset(report, 0, sizeof *report);
    report->status = MG_E_ARGUMENT;
    if (!wm || !wm->model || !wm->biquadratic_coefficients || !pose || !prev || !state || !real || !info ||
        !(wm->scale > 0.0 && wm->scale < HUGE_VAL))
        return MG_E_ARGUMENT;
    report->status = MG_E_INPUT;
    for (int i = 0; i < 16; i++)
        if (!isfinite(pose[i]))
            return MG_E_INPUT;
    for (int i = 0; i < 6; i++)
        if (!isfinite(wm->offsets[i]))
            return MG_E_INPUT;
    if (!before)
        before2 = NULL;
    for (int i = 0; i < MG_VGT_STATE; i++)
        if (!isfinite(prev[i]) || (before && !isfinite(before[i])) || (before2 && !isfinite(before2[i])))
            return MG_E_INPUT;
    double k[54], *kr = state, *z = state + 54;
    if (wm->biquadratic_coefficients(pose, k)) {
        report->status = MG_E_EVALUATION;
        return MG_E_EVALUATION;
    }
    rotate_k(k, wm->offsets, kr);
    const double *z0 = prev + 54;
    int st = MG_E_NOT_CONVERGED;
    if (before) {
        /* predictors: the parabola through the three previous poses' solutions, else the secant through
         * two, in a parameter t along the last step of k (t = 0: prev, -1: before), this pose at
         * t = a = <dk, k - k_prev> / <dk, dk> (a trajectory's next step is mostly its last one again) */
        double dd = 0.0, da = 0.0, dc = 0.0;
        for (int i = 0; i < 54; i++) {
            double d = prev[i] - before[i];
            dd += d * d;
            da += d * (kr[i] - prev[i]);
            dc += before2 ? d * (before[i] - before2[i]) : 0.0;
        }
        double a = dd > 0.0 ? da / dd : 0.0, c = dd > 0.0 ? dc / dd : 0.0;
        const double *s[3] = {prev, before, before2};
        const double t[3] = {0.0, -1.0, -1.0 - c};
        for (int n = before2 && c > 0.0 && c < 4.0 ? 3 : 2; n >= 2 && st != MG_OK && a > 0.0 && a < 4.0; n--) {
            extrapolate(n, s, t, a, z);
            st = mg_vgt_continue_all(kr, MG_VGT_SOLUTIONS, z, 6, NULL);
            report->predicted = st == MG_OK ? n : 0;
        }
    }
    if (st != MG_OK) {
        memcpy(z, z0, 12 * MG_VGT_SOLUTIONS * sizeof(double));
        st = mg_vgt_continue_all(kr, MG_VGT_SOLUTIONS, z, 6, NULL);
    }
    report->status = st;
    if (st != MG_OK)
        return st;
    /* the near-real rows, polished on (3) in real[] (rows of 6 at first, spread to rows of 13 below) */
    double q[6 * MG_VGT_SOLUTIONS], L[6 * MG_VGT_SOLUTIONS], res[MG_VGT_SOLUTIONS];
    int row[MG_VGT_SOLUTIONS], n = 0;
    for (int t = 0; t < MG_VGT_SOLUTIONS; t++) {
        report->finite_y3 += isfinite(z[12 * t + 10]) && isfinite(z[12 * t + 11]);
        if (near_real_row(z + 12 * t, wm->offsets, q + 6 * n))
            row[n++] = t;
    }
    report->near_real = n;
    if (n && mg_vgt_polish(wm->model, pose, n, q, L, res, 6, 1e-13 * wm->scale) != MG_OK)
        n = 0;
    int order[MG_VGT_SOLUTIONS], m = 0;
    for (int j = 0; j < n; j++) {
        if (!(res[j] < 1e-9))
            continue;
        int at = m++;                            /* stable insertion sort */
        while (at > 0 && rounded_less(q + 6 * j, q + 6 * order[at - 1])) {
            order[at] = order[at - 1];
            at--;
        }
        order[at] = j;
    }
    for (int s = 0; s < m; s++) {
        int j = order[s], code = 0;
        double *out = real + MG_VGT_REAL_ROW * s;
        for (int i = 0; i < 6; i++) {
            out[i] = q[6 * j + i];
            out[6 + i] = L[6 * j + i];
            code |= (L[6 * j + i] < 1e-6 * wm->scale) << i;
        }
        out[12] = res[j];
        info[2 * s] = row[j];
        info[2 * s + 1] = code;
    }
    report->real = m;
    return MG_OK;
}

/* the state layout of vgt_offload.h, checked at compile time */
typedef char mg_vgt_state_size_check[MG_VGT_STATE == 54 + 12 * MG_VGT_SOLUTIONS ? 1 : -1];
