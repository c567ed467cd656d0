/* Ehrlich-Aberth simultaneous root iteration over a log-derivative callback, and the real zeros of a trigonometric
 * polynomial by Bernstein subdivision; see roots.h. */
#include "roots.h"

#include <float.h>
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

/* p and p' of the polynomial c (degree n; complex pairs when cplx) at x by Horner, with the running bound
 * sum |c_k| |x|^k; the reversed polynomial (for y = 1/x) when rev. Called with constant cplx, rev: specialised. */
typedef struct {
    double pr, pi, dr, di, b;
} horner_t;

static inline horner_t horner(int n, const double *c, int cplx, int rev, double xr, double xi, double ax)
{
    horner_t h;
    const int st = cplx ? 2 : 1, k0 = rev ? 0 : n, dk = rev ? 1 : -1;
    double pr = c[st * k0], pi = cplx ? c[st * k0 + 1] : 0.0, dr = 0.0, di = 0.0;
    double b = fabs(pr) + fabs(pi);
    for (int t = 1, k = k0 + dk; t <= n; t++, k += dk) {
        double cr = c[st * k], ci = cplx ? c[st * k + 1] : 0.0;
        double u = dr * xr - di * xi + pr;
        di = dr * xi + di * xr + pi;
        dr = u;
        u = pr * xr - pi * xi + cr;
        pi = pr * xi + pi * xr + ci;
        pr = u;
        if (ax >= 0.0)
            b = b * ax + fabs(cr) + fabs(ci);
    }
    h.pr = pr; h.pi = pi; h.dr = dr; h.di = di; h.b = b;
    return h;
}

/* sum |c_k| |x|^k (|re| + |im| for the moduli) by Horner, in the reversed polynomial when rev */
static double horner_bound(int n, const double *c, int cplx, int rev, double ax)
{
    const int st = cplx ? 2 : 1, k0 = rev ? 0 : n, dk = rev ? 1 : -1;
    double b = fabs(c[st * k0]) + (cplx ? fabs(c[st * k0 + 1]) : 0.0);
    for (int t = 1, k = k0 + dk; t <= n; t++, k += dk)
        b = b * ax + fabs(c[st * k]) + (cplx ? fabs(c[st * k + 1]) : 0.0);
    return b;
}

/* |p| within Horner's rounding bound noise * sum |c_k| |x|^k; bsum (sum |c_k|, the bound's value at |x| = 1,
 * which it never exceeds for |x| <= 1 or in the reversed polynomial) decides most calls without that sum */
static int within_rounding(int n, const double *c, int cplx, int rev, double ax, double noise, double bsum,
                           double p2)
{
    double b;
    if (!(noise > 0.0) || p2 > (noise * bsum) * (noise * bsum) * (1.0 + 1e-9))
        return 0;
    b = horner_bound(n, c, cplx, rev, ax);
    return p2 <= (noise * b) * (noise * b);
}

/* p and p' of c (degree n) at x, as P and Dq with p'/p = Dq / P: for |x| <= 1 P = p(x), Dq = p'(x); for |x| > 1 the
 * reversed polynomial r at y = 1/x (no overflow): P = r(y), Dq = y (n r(y) - y r'(y)), since p'/p = y (n - y r'/r).
 * The Aberth step 1 / (p'/p - sum) is then P / (Dq - P sum): one complex division. Returns 0 (written), 1 (x is a
 * zero: exactly, or |p| within Horner's rounding error bound 2 n eps sum |c_k| |x|^k when rounding_stop: Higham,
 * ch. 5; |re| + |im| for the moduli), 2 (not finite). */
static int poly_pd(int n, const double *c, int cplx, int rounding_stop, double bsum, double xr, double xi,
                   double *P, double *Dq)
{
    const double noise = rounding_stop ? 2.0 * n * 2.220446049250313e-16 : 0.0;
    double m2 = xr * xr + xi * xi;
    if (m2 <= 1.0) {
        horner_t h = cplx ? horner(n, c, 1, 0, xr, xi, -1.0) : horner(n, c, 0, 0, xr, xi, -1.0);
        if ((h.pr == 0.0 && h.pi == 0.0) ||
            within_rounding(n, c, cplx, 0, sqrt(m2), noise, bsum, h.pr * h.pr + h.pi * h.pi))
            return 1;
        P[0] = h.pr;
        P[1] = h.pi;
        Dq[0] = h.dr;
        Dq[1] = h.di;
    } else {
        double yr = xr / m2, yi = -xi / m2;
        horner_t h = cplx ? horner(n, c, 1, 1, yr, yi, -1.0) : horner(n, c, 0, 1, yr, yi, -1.0);
        if ((h.pr == 0.0 && h.pi == 0.0) ||
            within_rounding(n, c, cplx, 1, 1.0 / sqrt(m2), noise, bsum, h.pr * h.pr + h.pi * h.pi))
            return 1;
        double tr = n * h.pr - (yr * h.dr - yi * h.di), ti = n * h.pi - (yr * h.di + yi * h.dr);   /* n r - y r' */
        P[0] = h.pr;
        P[1] = h.pi;
        Dq[0] = yr * tr - yi * ti;
        Dq[1] = yr * ti + yi * tr;
    }
    return isfinite(P[0]) && isfinite(P[1]) && isfinite(Dq[0]) && isfinite(Dq[1]) ? 0 : 2;
}

/* root j := 1 / conj(root i) (its mirror image in the unit circle), when finite */
static void mirror_root(double *roots, int i, int j)
{
    double xr = roots[2 * i], xi = roots[2 * i + 1], m2 = xr * xr + xi * xi;
    if (m2 > 0.0 && isfinite(xr / m2) && isfinite(xi / m2)) {
        roots[2 * j] = xr / m2;
        roots[2 * j + 1] = xi / m2;
    }
}

/* mg_roots_aberth over a polynomial, its log-derivative inline (no callback; one reciprocal per pair term);
 * mask NULL as there: every root evaluated each sweep, done once one sweep converges them all. pair (NULL, or
 * with a mask): pair[i] = j > i makes root j the mirror 1 / conj of root i, kept so and not evaluated itself */
static int poly_aberth(int n, const double *c, int cplx, int rounding_stop, double *roots, int max_iter, double tol,
                       int *mask, int *pair, mg_roots_report *rep)
{
    mg_roots_report r = {MG_E_ARGUMENT, 0, 0, 0, 0, 0.0};
    int done = 0;
    double bsum = 0.0;
    for (int k = 0; k <= n; k++)
        bsum += cplx ? fabs(c[2 * k]) + fabs(c[2 * k + 1]) : fabs(c[k]);
    if (mask)
        for (int i = 0; i < n; i++)
            mask[i] = 0;
    if (pair)
        for (int i = 0; i < n; i++)
            if (pair[i] > i)
                mirror_root(roots, i, pair[i]);
    for (int it = 0; it < max_iter && done < n; it++) {
        double worst = 0.0;
        int newly = 0;
        r.iterations++;
        for (int i = 0; i < n; i++) {
            if ((mask && mask[i]) || (pair && pair[i] >= 0 && pair[i] < i))
                continue;
            int slave = pair && pair[i] > i ? pair[i] : -1;
            double xr = roots[2 * i], xi = roots[2 * i + 1], P[2], Dq[2];
            if (slave >= 0 && fabs(xr * xr + xi * xi - 1.0) < 0.3) {
                pair[i] = pair[slave] = -1;     /* near the circle: maybe two roots on it, not a pair */
                slave = -1;
            }
            int s = poly_pd(n, c, cplx, rounding_stop, bsum, xr, xi, P, Dq);
            r.evaluations++;
            if (s == 1) {
                if (mask)
                    mask[i] = 1;
                newly++;
                if (slave >= 0) {
                    mirror_root(roots, i, slave);
                    mask[slave] = 1;
                    newly++;
                }
                continue;
            }
            if (s != 0) {
                r.failures++;
                worst = INFINITY;
                continue;
            }
            double sr = 0.0, si = 0.0;                  /* sum_j 1 / (x_i - x_j) */
            for (int j = 0; j < n; j++) {
                double dr = xr - roots[2 * j], di = xi - roots[2 * j + 1], d2 = dr * dr + di * di;
                /* j == i (d2 == 0), coincident or overflowing: no term; a select, no branch */
                double inv = d2 > 0.0 && d2 <= DBL_MAX ? 1.0 / d2 : 0.0;
                sr += dr * inv;
                si -= di * inv;
            }
            double stepr, stepi;     /* P / (Dq - P sum) */
            cdiv(P[0], P[1], Dq[0] - (P[0] * sr - P[1] * si), Dq[1] - (P[0] * si + P[1] * sr), &stepr, &stepi);
            double st = sqrt(stepr * stepr + stepi * stepi);
            if (!isfinite(st)) {
                worst = INFINITY;
                continue;
            }
            roots[2 * i] = xr - stepr;
            roots[2 * i + 1] = xi - stepi;
            if (slave >= 0)
                mirror_root(roots, i, slave);
            double rel = st / (1.0 + sqrt(xr * xr + xi * xi));
            /* a pair (off the circle) stops one step earlier: its next step would be below tol (Aberth converges at
             * least quadratically there), and its place only matters to the others' steps */
            if (rel <= (slave >= 0 ? sqrt(tol) : tol)) {
                if (mask)
                    mask[i] = 1;
                newly++;
                if (slave >= 0) {
                    mask[slave] = 1;
                    newly++;
                }
            } else if (rel > worst) {
                worst = rel;
            }
        }
        r.max_step = worst;
        done = mask ? done + newly : newly;
    }
    r.converged = done;
    if (done == n)
        r.max_step = 0.0;
    r.status = done == n ? MG_OK : MG_E_NOT_CONVERGED;
    *rep = r;
    return r.status;
}

static double coef_abs(const double *c, int cplx, int k)
{
    return cplx ? hypot(c[2 * k], c[2 * k + 1]) : fabs(c[k]);
}

/* starts: 1 when roots[] holds the caller's start points (c_0 and c_deg then nonzero) */
static int poly_solve(int deg, const double *c, int cplx, int rounding_stop, int starts, int *pair,
                      double *roots, int max_iter, double tol, int *converged_mask, mg_roots_report *rep)
{
    mg_roots_report r = {MG_E_ARGUMENT, 0, 0, 0, 0, 0.0};
    if (deg < 1 || deg > MG_ROOTS_MAX_N || !c || !roots || max_iter < 1 || max_iter > MG_ROOTS_MAX_ITER ||
        !(tol > 0.0) || !isfinite(tol) || (pair && (!starts || !converged_mask))) {
        if (rep)
            *rep = r;
        return MG_E_ARGUMENT;
    }
    for (int k = 0; pair && k < deg; k++)
        if (pair[k] < -1 || pair[k] >= deg || pair[k] == k || (pair[k] >= 0 && pair[pair[k]] != k)) {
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
    if (starts) {
        if (coef_abs(c, cplx, 0) == 0.0 || coef_abs(c, cplx, deg) == 0.0) {
            if (rep)
                *rep = r;
            return MG_E_ARGUMENT;
        }
        for (int k = 0; k < 2 * deg; k++)
            if (!isfinite(roots[k])) {
                r.status = MG_E_INPUT;
                if (rep)
                    *rep = r;
                return MG_E_INPUT;
            }
    }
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
    while (!starts && k < hi) {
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
    int st = poly_aberth(n, cplx ? c + 2 * lo : c + lo, cplx, rounding_stop, z, max_iter, tol,
                         converged_mask ? converged_mask + lo : 0, pair, &r);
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
    return poly_solve(deg, c, 0, 0, 0, 0, roots, max_iter, tol, converged_mask, rep);
}

int mg_roots_poly_complex(int deg, const double *c, double *roots, int max_iter, double tol,
                          int *converged_mask, mg_roots_report *rep)
{
    return poly_solve(deg, c, 1, 0, 0, 0, roots, max_iter, tol, converged_mask, rep);
}

int mg_roots_poly_complex_rounding(int deg, const double *c, double *roots, int max_iter, double tol,
                                   int *converged_mask, mg_roots_report *rep)
{
    return poly_solve(deg, c, 1, 1, 0, 0, roots, max_iter, tol, converged_mask, rep);
}

int mg_roots_poly_complex_rounding_from(int deg, const double *c, double *roots, int max_iter, double tol,
                                        int *converged_mask, mg_roots_report *rep)
{
    return poly_solve(deg, c, 1, 1, 1, 0, roots, max_iter, tol, converged_mask, rep);
}

int mg_roots_poly_complex_rounding_mirror(int deg, const double *c, int *pair, double *roots, int max_iter,
                                          double tol, int *converged_mask, mg_roots_report *rep)
{
    if (!pair || !converged_mask) {
        mg_roots_report r = {MG_E_ARGUMENT, 0, 0, 0, 0, 0.0};
        if (rep)
            *rep = r;
        return MG_E_ARGUMENT;
    }
    return poly_solve(deg, c, 1, 1, 1, pair, roots, max_iter, tol, converged_mask, rep);
}

/* h and h' of the trigonometric polynomial (a, b; ka = k a_k, kb = k b_k) at the angle whose cosine and sine are c, s:
 * cos k t, sin k t by the rotation recurrence (error ~ k eps), odd and even k in two chains stepped by 2t (half the
 * latency of one chain: a zero's Newton steps are a chain of these) */
static void trig_eval(int K, const double *a, const double *b, const double *ka, const double *kb, double c,
                      double s, double *h, double *hd)
{
    const double c2 = c * c - s * s, s2 = 2.0 * c * s;
    double co = c, so = s, ce = c2, se = s2;            /* k = 1 and k = 2 */
    double vo = a[1] * c + b[1] * s, d_o = kb[1] * c - ka[1] * s, ve = a[0], de = 0.0;
    int k;
    if (K >= 2) {
        ve += a[2] * ce + b[2] * se;
        de += kb[2] * ce - ka[2] * se;
    }
    for (k = 3; k + 1 <= K; k += 2) {
        double t = co * c2 - so * s2;                   /* k odd */
        so = so * c2 + co * s2;
        co = t;
        t = ce * c2 - se * s2;                          /* k + 1 even */
        se = se * c2 + ce * s2;
        ce = t;
        vo += a[k] * co + b[k] * so;
        d_o += kb[k] * co - ka[k] * so;
        ve += a[k + 1] * ce + b[k + 1] * se;
        de += kb[k + 1] * ce - ka[k + 1] * se;
    }
    if (k == K) {                                       /* K odd: the last odd k */
        double t = co * c2 - so * s2;
        so = so * c2 + co * s2;
        co = t;
        vo += a[k] * co + b[k] * so;
        d_o += kb[k] * co - ka[k] * so;
    }
    *h = vo + ve;
    *hd = d_o + de;
}

/* cos and sin of t = 2 atan x + pi half (rational in x: no libm) */
static void half_angle_point(double x, int half, double *c, double *s)
{
    double den = 1.0 + x * x;
    *c = (1.0 - x) * (1.0 + x) / den;
    *s = 2.0 * x / den;
    if (half) { *c = -*c; *s = -*s; }
}

/* The zero of h in t = 2 atan x + pi half, x in (xl, xr), where h has exactly one zero and h(xl) < 0 iff neg_left:
 * safeguarded Newton in x (a bisection when a step leaves the bracket) from the secant point x0, to a step below
 * 5e-12, or to one whose successor, by the last two Newton steps' quadratic convergence (next ~ step^3 / previous^2),
 * is below 1e-17, rounding level (the evaluation that would only confirm it saved). Writes the zero's cos, sin and
 * |h'| there. */
static void trig_refine(int K, const double *a, const double *b, const double *ka, const double *kb, int half,
                        double xl, double xr, double x0, int neg_left, double *c, double *s, double *hd)
{
    double x = x0, h, d, last = HUGE_VAL;
    int newton_last = 0;
    for (int it = 0; it < 100; it++) {
        double xn, step;
        int newton;
        if (!(x > xl && x < xr)) x = 0.5 * (xl + xr);
        half_angle_point(x, half, c, s);
        trig_eval(K, a, b, ka, kb, *c, *s, &h, &d);
        *hd = fabs(d);
        if (h == 0.0) return;
        {   /* the bracket's side: branch-free, the sign is data */
            const int left = (h < 0.0) == neg_left;
            xl = left ? x : xl;
            xr = left ? xr : x;
        }
        xn = x - h * (1.0 + x * x) / (2.0 * d);      /* dh/dx = h'(t) 2 / (1 + x^2) */
        newton = xn > xl && xn < xr;
        if (!newton) xn = 0.5 * (xl + xr);
        step = fabs(xn - x);
        if (step < 5e-12 || xr - xl < 4.0 * DBL_EPSILON ||
            (newton && newton_last && step < last && step * step * step < 1e-17 * last * last)) {
            if (xn != x) half_angle_point(xn, half, c, s);
            return;
        }
        last = step;
        newton_last = newton;
        x = xn;
    }
}

/* mg_roots_trig_real's workspace: kappa ((K + 1) rows) and the pieces' stack (DEPTH + 2 rows) of 2K + 1 */
typedef char trig_work_fits[(MG_ROOTS_TRIG_MAX_K + MG_ROOTS_TRIG_DEPTH + 3) * (2 * MG_ROOTS_TRIG_MAX_K + 1) <=
                            MG_ROOTS_TRIG_WORK_DOUBLES ? 1 : -1];

/* T0 = 0.3 rad: mg_roots_trig_real's turn */
#define COS_T0 0.95533648912560601964
#define SIN_T0 0.29552020666133957511

int mg_roots_trig_real(int K, const double *a, const double *b, double err, double *work, double *cs, double *rad,
                       int *count)
{
    enum { MAXK = MG_ROOTS_TRIG_MAX_K, MAXD = 2 * MAXK, DEPTH = MG_ROOTS_TRIG_DEPTH };
    typedef double row[MAXD + 1];
    double ka[MAXK + 1], kb[MAXK + 1], ga[MAXK + 1], gb[MAXK + 1], binom[MAXD + 1], S = 0.0, Eh, E, E1, Ec = 0.0;
    double scale;
    /* in work: kappa (below) and the pieces to do (a stack): p's Bernstein coefficients C on u in [U, U + Wd],
     * their rounding bound SL, depth DP */
    row *kappa = (row *)work, *C = kappa + MAXK + 1;
    double U[DEPTH + 2], Wd[DEPTH + 2], SL[DEPTH + 2], even[MAXD + 1], odd[MAXD + 1], sl0 = 0.0;
    int DP[DEPTH + 2], D = 2 * K, n = 0, pieces = 0;
    if (count) *count = 0;
    if (K < 1 || K > MAXK || !a || !b || !work || !cs || !rad || !count || !(err >= 0.0)) return MG_E_ARGUMENT;
    /* h(t) = g(t - T0), g's coefficients a, b turned by k T0: the pieces' ends and midpoints then avoid t = 0, +-pi/2,
     * pi, where symmetric problems put their zeros (a zero at a piece's end cannot be certified) */
    for (int k = 0; k <= K; k++) {
        double m = fabs(a[k]) + (k > 0 ? fabs(b[k]) : 0.0);
        if (!isfinite(m)) return MG_E_INPUT;
        S += m;
    }
    if (!isfinite(err)) return MG_E_INPUT;
    {
        double ck = 1.0, sk = 0.0;
        ga[0] = a[0];
        gb[0] = 0.0;
        for (int k = 1; k <= K; k++) {   /* cos, sin of k T0 by the rotation recurrence (error ~ k eps) */
            double t = ck * COS_T0 - sk * SIN_T0;
            sk = sk * COS_T0 + ck * SIN_T0;
            ck = t;
            ga[k] = a[k] * ck + b[k] * sk;      /* a cos k(g + T0) + b sin k(g + T0) in cos k g, sin k g */
            gb[k] = b[k] * ck - a[k] * sk;
        }
        for (int k = 0; k <= K; k++) {
            ka[k] = k * ga[k];
            kb[k] = k * gb[k];
        }
    }
    a = ga;
    b = gb;
    if (!(S > 0.0)) return MG_E_NOT_CONVERGED;       /* h = 0: every angle */
    /* Eh: the coefficients' errors summed, so |h_exact - h| <= Eh and |h_exact' - h'| <= K Eh at every t; E, E1:
     * the same with the evaluation's rounding (the refined zeros' error bounds) */
    Eh = (2 * K + 1) * err;
    E = Eh + 8.0 * (K + 1) * (K + 1) * DBL_EPSILON * S;
    E1 = K * E;
    /* kappa[k][i]: the coefficient of y^i in (1 - y)^(K + k) (1 + y)^(K - k), integers (exact): from (1 - y^2)^K,
     * times (1 - y) / (1 + y) per k (the division exact) */
    /* binom: Pascal's triangle to row D by additions (exact; no chain of divisions), row K giving (1 - y^2)^K */
    binom[0] = 1.0;
    for (int r = 1; r <= D; r++) {
        binom[r] = 1.0;
        for (int i = r - 1; i > 0; i--) binom[i] += binom[i - 1];
        if (r == K) {
            for (int i = 0; i <= D; i++) kappa[0][i] = 0.0;
            for (int j = 0; j <= K; j++) kappa[0][2 * j] = (j % 2 ? -1.0 : 1.0) * binom[j];
        }
    }
    for (int k = 1; k <= K; k++) {
        double t[MAXD + 1], r = 0.0;
        t[0] = kappa[k - 1][0];
        for (int i = 1; i <= D; i++) t[i] = kappa[k - 1][i] - kappa[k - 1][i - 1];   /* times (1 - y) */
        for (int i = 0; i <= D; i++) { r = t[i] - r; kappa[k][i] = r; }             /* over (1 + y) */
    }
    scale = 1.0;
    for (int k = 0; k < K; k++) scale *= 2.0;
    /* The half t in [pi half - pi/2, pi half + pi/2]: x = tan((t - pi half) / 2) in [-1, 1], u = (x + 1) / 2, and
     * p(u) = h(t) (1 + x^2)^K = sum_k Re(g_k z^k) (1 + x^2)^K (g_k = (a_k - i b_k) (-1)^(k half), z = (1 + i x) /
     * (1 - i x)) has the Bernstein coefficients (degree 2K) 2^K / C(2K, i) sum_k Re(g_k (-i)^(k + i)) kappa[k][i].
     * On a piece the exact p differs by at most M = Eh max (1 + x^2)^K, and its u-derivative by at most 8 K M
     * (|dh/dt| <= K Eh, dt/dx = 2 / (1 + x^2), |x| <= 1): no zero when every coefficient is beyond M (p's range is
     * in their hull), exactly one when the derivative's (w D differences, elevated to degree D) are beyond w 8 K M
     * and the ends' values beyond M have opposite signs, none when they have one sign. Descartes' rule in Bernstein
     * form (p's zeros in a piece: its coefficients' sign changes, or fewer by an even number) needs each
     * coefficient's own error: at most Ec, the first piece's (its coefficients are linear in the turned a_k, b_k,
     * each off by at most sqrt 2 err), on every piece (de Casteljau's coefficients are convex combinations). No sign
     * change, every coefficient beyond Ec: no zero; one: exactly one (a third fewer pieces on the Toz arm than the
     * derivative's test alone). The derivative's test only where Descartes' rule is unsure (a coefficient within its
     * error): with two sign changes or more, every coefficient certain, it settled 2 of 217 000 such pieces (20 000
     * Toz poses), against 4849 of 44 000 unsure ones; a split settles those. SL: the coefficients' rounding, growing
     * by 2 D eps max |c| per de Casteljau split. */
    {   /* the even and odd k parts of the coefficients (g_k (-1)^k flips the odd ones for half 1), and the rounding */
        double sl = 0.0, sv[MAXK + 1][4], wa[MAXK + 1], we[MAXK + 1];
        for (int k = 0; k <= K; k++) {  /* Re((a - i b) (-i)^m), m = 0..3: a, -b, -a, b */
            const double bk = k > 0 ? b[k] : 0.0;
            sv[k][0] = a[k];
            sv[k][1] = -bk;
            sv[k][2] = -a[k];
            sv[k][3] = bk;
            wa[k] = fabs(a[k]) + fabs(bk);
            we[k] = (k > 0 ? 2.0 : 1.0) * err;   /* turned a_k, b_k: off by sqrt 2 err each */
        }
        for (int i = 0; i <= D; i++) {
            double v[2] = {0.0, 0.0}, e = 0.0, ec = 0.0;
            for (int k = 0; k <= K; k++) {
                const double f = kappa[k][i], af = fabs(f);
                v[k & 1] += sv[k][(k + i) & 3] * f;
                e += wa[k] * af;
                ec += we[k] * af;
            }
            const double sb = scale / binom[i];
            even[i] = sb * v[0];
            odd[i] = sb * v[1];
            Ec = sb * ec > Ec ? sb * ec : Ec;
            e = 4.0 * (2 * K + 4) * DBL_EPSILON * sb * e;   /* the sums' and the turn's rounding */
            sl = e > sl ? e : sl;
        }
        SL[0] = sl;
    }
    for (int half = 0; half < 2; half++) {
        int top = 1;
        if (half == 0) sl0 = SL[0];
        SL[0] = sl0;
        U[0] = 0.0;
        Wd[0] = 1.0;
        DP[0] = 0;
        for (int i = 0; i <= D; i++) C[0][i] = half ? even[i] - odd[i] : even[i] + odd[i];
        while (top > 0) {
            const int at = --top;
            double *c = C[at], xl = 2.0 * U[at] - 1.0, xr = 2.0 * (U[at] + Wd[at]) - 1.0, w = Wd[at];
            double x2 = xl * xl > xr * xr ? xl * xl : xr * xr, M = Eh, big, lo, hi;
            double sl = SL[at], Md, dlo = HUGE_VAL, dhi = -HUGE_VAL;
            int var, chg = -1;
            for (int k = 0; k < K; k++) M *= 1.0 + x2;
            {   /* the range, and Descartes' rule: as many zeros in the piece as the coefficients' sign changes, or
                 * fewer by an even number, each coefficient within Ec + sl of the exact one's. Branch-free: the
                 * signs are data, their branches mispredicted */
                const double thr = Ec + sl;
                int sure = fabs(c[0]) > thr;
                var = 0;
                lo = hi = c[0];
                for (int i = 1; i <= D; i++) {
                    const int flip = (c[i] < 0.0) != (c[i - 1] < 0.0);
                    lo = c[i] < lo ? c[i] : lo;
                    hi = c[i] > hi ? c[i] : hi;
                    sure &= fabs(c[i]) > thr;
                    var += flip;
                    chg = flip ? i - 1 : chg;
                }
                if (lo > M + sl || hi < -(M + sl)) continue;           /* no zero */
                big = hi > -lo ? hi : -lo;
                if (!sure) var = -1;            /* a sign not certain */
                if (var != 1) chg = -1;
                if (var == 0) continue;
            }
            if (var < 0) {      /* unsure */
                Md = w * 8.0 * K * M + 2.0 * D * sl;
                for (int i = 0; i <= D; i++) {
                    double d0 = i > 0 ? c[i] - c[i - 1] : 0.0, d1 = i < D ? c[i + 1] - c[i] : 0.0;
                    double e = i * d0 + (D - i) * d1;      /* D (i / D d0 + (1 - i / D) d1) */
                    dlo = e < dlo ? e : dlo;
                    dhi = e > dhi ? e : dhi;
                }
                if ((dlo > Md || dhi < -Md) && fabs(c[0]) > M + sl && fabs(c[D]) > M + sl) {   /* monotone */
                    if ((c[0] < 0.0) == (c[D] < 0.0)) continue;    /* one sign at both ends: no zero */
                    var = 1;
                }
            }
            if (var == 1) {     /* exactly one zero */
                double hd, x0, zc, zs;
                if (n >= 2 * K) return MG_E_NOT_CONVERGED;
                if (chg >= 0)   /* where the control polygon crosses 0 (closer than the chord's: fewer Newton steps) */
                    x0 = xl + (xr - xl) * (chg + c[chg] / (c[chg] - c[chg + 1])) / D;
                else
                    x0 = xl + (xr - xl) * c[0] / (c[0] - c[D]);
                trig_refine(K, a, b, ka, kb, half, xl, xr, x0, c[0] < 0.0, &zc, &zs, &hd);
                cs[2 * n] = zc * COS_T0 - zs * SIN_T0;     /* t = g + T0 */
                cs[2 * n + 1] = zs * COS_T0 + zc * SIN_T0;
                rad[n] = E / (hd > 2.0 * E1 ? hd - E1 : E1) + 5e-12;
                n++;
                continue;
            }
            /* a near-multiple zero, or one at a piece's end; or h within its error bound of zero nearly everywhere
             * (pieces: a budget, 48 K, ~10 times a typical call's) */
            if (DP[at] >= DEPTH || ++pieces > 48 * K) return MG_E_NOT_CONVERGED;
            {   /* de Casteljau at the midpoint: the right half in this slot, the left on top (ascending zeros) */
                double t[MAXD + 3], *R = C[at], *L = C[at + 1], f = 1.0;
                for (int i = 0; i <= D; i++) t[i] = c[i];
                t[D + 1] = t[D + 2] = 0.0;          /* the pairs' overrun: sums never stored */
                L[0] = t[0];
                for (int r = 1; r <= D; r++) {      /* sums, scaled by 2^-r when stored (exact); in pairs, which
                                                     * vectorise (both read before either is written) */
                    for (int i = 0; i <= D - r; i += 2) {
                        t[i] += t[i + 1];
                        t[i + 1] += t[i + 2];
                    }
                    f *= 0.5;
                    L[r] = f * t[0];
                    R[D - r] = f * t[D - r];
                }
                U[at + 1] = U[at];
                U[at] += 0.5 * w;
                Wd[at] = Wd[at + 1] = 0.5 * w;
                DP[at] = DP[at + 1] = DP[at] + 1;
                SL[at] = SL[at + 1] = sl + 2.0 * D * DBL_EPSILON * big;
                top = at + 2;
            }
        }
    }
    *count = n;
    return MG_OK;
}
