/* Ehrlich-Aberth simultaneous root iteration over a log-derivative callback; see roots.h. */
#include "roots.h"

#include <math.h>

static const double TWO_PI = 6.28318530717958647692;

/* Smith's complex division (a / b); b == 0 gives a non-finite result. */
static void cdiv(double ar, double ai, double br, double bi, double *qr, double *qi)
{
    if (fabs(br) >= fabs(bi)) {
        if (br == 0.0) {
            *qr = ar / 0.0;
            *qi = ai / 0.0;
            return;
        }
        double r = bi / br, d = br + bi * r;
        *qr = (ar + ai * r) / d;
        *qi = (ai - ar * r) / d;
    } else {
        double r = br / bi, d = br * r + bi;
        *qr = (ar * r + ai) / d;
        *qi = (ai * r - ar) / d;
    }
}

int mg_roots_aberth(int n, mg_logderiv_fn g, void *ctx, double *roots, int max_iter, double tol,
                    int *converged_mask, mg_roots_report *rep)
{
    mg_roots_report r = {MG_E_ARGUMENT, 0, 0, 0, 0, 0.0};
    if (n < 1 || n > MG_ROOTS_MAX_N || !g || !roots || max_iter < 1 || max_iter > MG_ROOTS_MAX_ITER ||
        !(tol > 0.0) || !isfinite(tol)) {
        if (rep)
            *rep = r;
        return MG_E_ARGUMENT;
    }
    for (int i = 0; i < 2 * n; i++)
        if (!isfinite(roots[i])) {
            r.status = MG_E_INPUT;
            if (rep)
                *rep = r;
            return MG_E_INPUT;
        }
    /* the mask doubles as the convergence flags; without one, converged roots are marked by nothing and
     * every root is evaluated each sweep (still correct, just slower) */
    if (converged_mask)
        for (int i = 0; i < n; i++)
            converged_mask[i] = 0;
    int done = 0;
    for (int it = 0; it < max_iter && done < n; it++) {
        double worst = 0.0;
        int newly = 0;
        r.iterations++;
        for (int i = 0; i < n; i++) {
            if (converged_mask && converged_mask[i])
                continue;
            double xr = roots[2 * i], xi = roots[2 * i + 1], gr, gi;
            int s = g(ctx, xr, xi, &gr, &gi);
            r.evaluations++;
            if (s == 1) {                               /* exactly a zero */
                if (converged_mask)
                    converged_mask[i] = 1;
                newly++;
                continue;
            }
            if (s != 0 || !isfinite(gr) || !isfinite(gi)) {
                r.failures++;
                worst = INFINITY;
                continue;
            }
            double sr = 0.0, si = 0.0;                  /* sum_j 1 / (x_i - x_j) */
            for (int j = 0; j < n; j++) {
                if (j == i)
                    continue;
                double dr = xr - roots[2 * j], di = xi - roots[2 * j + 1], d2 = dr * dr + di * di;
                if (d2 > 0.0 && isfinite(d2)) {
                    sr += dr / d2;
                    si -= di / d2;
                } else if (d2 == 0.0 || d2 != d2) {
                    continue;                           /* coincident iterates: no repulsion term */
                } else {                                /* overflow of d2: the term is ~ 0 */
                    continue;
                }
            }
            double stepr, stepi;
            cdiv(1.0, 0.0, gr - sr, gi - si, &stepr, &stepi);
            double size = 1.0 + sqrt(xr * xr + xi * xi), st = sqrt(stepr * stepr + stepi * stepi);
            if (!isfinite(st)) {                        /* g - sum == 0: no information this sweep */
                worst = INFINITY;
                continue;
            }
            roots[2 * i] = xr - stepr;
            roots[2 * i + 1] = xi - stepi;
            double rel = st / size;
            if (rel <= tol) {
                if (converged_mask)
                    converged_mask[i] = 1;
                newly++;
            } else if (rel > worst) {
                worst = rel;
            }
        }
        r.max_step = worst;
        if (converged_mask)
            done += newly;          /* converged roots are skipped from now on */
        else
            done = newly;           /* no flags: done once one sweep converges every root */
    }
    if (converged_mask) {
        r.converged = 0;
        for (int i = 0; i < n; i++)
            r.converged += converged_mask[i] != 0;
    } else {
        r.converged = done;
    }
    if (r.converged == n)
        r.max_step = 0.0;
    r.status = r.converged == n ? MG_OK : MG_E_NOT_CONVERGED;
    if (rep)
        *rep = r;
    return r.status;
}

int mg_roots_start_circle(int n, double center_re, double center_im, double radius, double *roots)
{
    if (n < 1 || !roots || !(radius > 0.0))
        return MG_E_ARGUMENT;
    if (!isfinite(radius) || !isfinite(center_re) || !isfinite(center_im))
        return MG_E_INPUT;
    for (int i = 0; i < n; i++) {
        double a = TWO_PI * i / n + 0.4;                /* 0.4 rad: off the real axis and its mirror */
        roots[2 * i] = center_re + radius * cos(a);
        roots[2 * i + 1] = center_im + radius * sin(a);
    }
    return MG_OK;
}

typedef struct {
    int deg;
    int cplx;                 /* 0: c[k] real; 1: c[2k], c[2k+1] = re, im */
    int rounding_stop;        /* 1: a root stops once |p| is within Horner's rounding error bound */
    const double *c;          /* c_0 .. c_deg, c_deg != 0, c_0 != 0 */
} poly_ctx;

static void coef(const poly_ctx *P, int k, double *re, double *im)
{
    if (P->cplx) {
        *re = P->c[2 * k];
        *im = P->c[2 * k + 1];
    } else {
        *re = P->c[k];
        *im = 0.0;
    }
}

static int poly_logderiv(void *vctx, double xr, double xi, double *g_re, double *g_im)
{
    const poly_ctx *P = (const poly_ctx *)vctx;
    const int n = P->deg;
    double m2 = xr * xr + xi * xi, cr, ci;
    /* rounding_stop: |p(x)| within Horner's rounding error bound, 2 n eps sum |c_k| |x|^k (Higham, ch. 5;
     * |re| + |im| for the moduli): x is a zero to working precision and no step can improve it (a multiple zero
     * would otherwise wander for max_iter) */
    const double noise = P->rounding_stop ? 2.0 * n * 2.220446049250313e-16 : 0.0;
    if (m2 <= 1.0) {                                    /* Horner for p and p' at x */
        double pr, pi, dr = 0.0, di = 0.0, ax = sqrt(m2), b;
        coef(P, n, &pr, &pi);
        b = fabs(pr) + fabs(pi);
        for (int k = n - 1; k >= 0; k--) {
            double t = dr * xr - di * xi + pr;
            di = dr * xi + di * xr + pi;
            dr = t;
            coef(P, k, &cr, &ci);
            t = pr * xr - pi * xi + cr;
            pi = pr * xi + pi * xr + ci;
            pr = t;
            b = b * ax + fabs(cr) + fabs(ci);
        }
        if ((pr == 0.0 && pi == 0.0) || pr * pr + pi * pi <= (noise * b) * (noise * b))
            return 1;
        cdiv(dr, di, pr, pi, g_re, g_im);
        return isfinite(*g_re) && isfinite(*g_im) ? 0 : 2;
    }
    /* |x| > 1: y = 1/x, r(y) = sum c_k y^(n-k), g = y (n - y r'(y) / r(y)) */
    double yr = xr / m2, yi = -xi / m2;
    double pr, pi, dr = 0.0, di = 0.0, ay = 1.0 / sqrt(m2), b;
    coef(P, 0, &pr, &pi);
    b = fabs(pr) + fabs(pi);
    for (int k = 1; k <= n; k++) {
        double t = dr * yr - di * yi + pr;
        di = dr * yi + di * yr + pi;
        dr = t;
        coef(P, k, &cr, &ci);
        t = pr * yr - pi * yi + cr;
        pi = pr * yi + pi * yr + ci;
        pr = t;
        b = b * ay + fabs(cr) + fabs(ci);
    }
    if ((pr == 0.0 && pi == 0.0) || pr * pr + pi * pi <= (noise * b) * (noise * b))
        return 1;
    double qr, qi;
    cdiv(dr, di, pr, pi, &qr, &qi);                     /* r'/r */
    double tr = yr * qr - yi * qi, ti = yr * qi + yi * qr;   /* y r'/r */
    tr = n - tr;
    ti = -ti;
    *g_re = yr * tr - yi * ti;
    *g_im = yr * ti + yi * tr;
    return isfinite(*g_re) && isfinite(*g_im) ? 0 : 2;
}

static double coef_abs(const double *c, int cplx, int k)
{
    return cplx ? hypot(c[2 * k], c[2 * k + 1]) : fabs(c[k]);
}

static int poly_solve(int deg, const double *c, int cplx, int rounding_stop, double *roots, int max_iter,
                      double tol, int *converged_mask, mg_roots_report *rep)
{
    mg_roots_report r = {MG_E_ARGUMENT, 0, 0, 0, 0, 0.0};
    if (deg < 1 || deg > MG_ROOTS_MAX_N || !c || !roots || max_iter < 1 || max_iter > MG_ROOTS_MAX_ITER ||
        !(tol > 0.0) || !isfinite(tol)) {
        if (rep)
            *rep = r;
        return MG_E_ARGUMENT;
    }
    for (int k = 0; k <= (cplx ? 2 * deg + 1 : deg); k++)
        if (!isfinite(c[k])) {
            r.status = MG_E_INPUT;
            if (rep)
                *rep = r;
            return MG_E_INPUT;
        }
    int hi = deg, lo = 0;
    while (hi >= 0 && coef_abs(c, cplx, hi) == 0.0)
        hi--;
    if (hi < 0) {
        if (rep)
            *rep = r;
        return MG_E_ARGUMENT;
    }
    while (coef_abs(c, cplx, lo) == 0.0)
        lo++;
    /* layout of roots: [0, lo) exact zeros, [lo, hi) the Aberth roots, [hi, deg) at infinity */
    for (int k = 0; k < lo; k++) {
        roots[2 * k] = 0.0;
        roots[2 * k + 1] = 0.0;
        if (converged_mask)
            converged_mask[k] = 1;
    }
    for (int k = hi; k < deg; k++) {
        roots[2 * k] = INFINITY;
        roots[2 * k + 1] = 0.0;
        if (converged_mask)
            converged_mask[k] = 0;
    }
    const int n = hi - lo;
    if (n == 0) {
        r.status = MG_OK;
        r.converged = lo;
        if (rep)
            *rep = r;
        return r.status;
    }
    /* Bini's starts: the upper convex hull of (k, log|c_k|), k = lo..hi, by gift wrapping (O(n^2), no
     * storage); an edge from k to k' of slope s puts k' - k starts on the circle of radius exp(-s) */
    double *z = roots + 2 * lo;
    int k = lo, placed = 0;
    while (k < hi) {
        int best = hi;
        double bs = -INFINITY, lk = log(coef_abs(c, cplx, k));
        for (int j = k + 1; j <= hi; j++) {
            double a = coef_abs(c, cplx, j);
            if (a == 0.0)
                continue;
            double s = (log(a) - lk) / (j - k);
            if (s >= bs) {                              /* ties: the farthest vertex */
                bs = s;
                best = j;
            }
        }
        int m = best - k;
        double rad = exp(-bs);
        if (!(rad > 0.0) || !isfinite(rad))
            rad = 1.0;
        for (int t = 0; t < m; t++) {
            double a = TWO_PI * t / m + TWO_PI * placed / n + 0.4;
            z[2 * (placed + t)] = rad * cos(a);
            z[2 * (placed + t) + 1] = rad * sin(a);
        }
        placed += m;
        k = best;
    }
    poly_ctx P;
    P.deg = n;
    P.cplx = cplx;
    P.rounding_stop = rounding_stop;
    P.c = cplx ? c + 2 * lo : c + lo;
    int st = mg_roots_aberth(n, poly_logderiv, &P, z, max_iter, tol, converged_mask ? converged_mask + lo : 0,
                             &r);
    if (st == MG_E_ARGUMENT || st == MG_E_INPUT) {
        if (rep)
            *rep = r;
        return st;
    }
    r.converged += lo;
    /* roots at infinity are not a failure: they are reported as such */
    r.status = r.converged == hi ? MG_OK : MG_E_NOT_CONVERGED;
    if (rep)
        *rep = r;
    return r.status;
}

int mg_roots_poly(int deg, const double *c, double *roots, int max_iter, double tol, int *converged_mask,
                  mg_roots_report *rep)
{
    return poly_solve(deg, c, 0, 0, roots, max_iter, tol, converged_mask, rep);
}

int mg_roots_poly_complex(int deg, const double *c, double *roots, int max_iter, double tol,
                          int *converged_mask, mg_roots_report *rep)
{
    return poly_solve(deg, c, 1, 0, roots, max_iter, tol, converged_mask, rep);
}

int mg_roots_poly_complex_rounding(int deg, const double *c, double *roots, int max_iter, double tol,
                                   int *converged_mask, mg_roots_report *rep)
{
    return poly_solve(deg, c, 1, 1, roots, max_iter, tol, converged_mask, rep);
}
