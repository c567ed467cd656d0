/* Every IK solution of a 6R arm: see serial_ik_all.h for the method. */
#include "serial_ik_all.h"

#include <math.h>
#include <string.h>

#include "linalg.h"
#include "mg_complex.h"
#include "serial_ik.h"

#define MG_PI_ 3.14159265358979323846
#define NP 27            /* columns of P: [P0 | Pc | Ps], 9 each */
#define MAXDEG 24
#define MAXSAMP 28
#define LAYOUT 15

typedef struct {
    double P[14 * NP];
    double Q[14 * 8];
    double layout[LAYOUT + 1];
    double R[8 * 8];           /* Q = H [R; 0] */
    double Hq[14 * 8];         /* Householder vectors (column j in rows j..13) */
    double beta[8];
    double S[3][6 * 9];        /* the 6 eliminated equations, half-angle basis, for 1, cos, sin of J3 */
    double E[3][6 * 9];        /* shifted: coefficients of x^0, x^1, x^2 */
    double coef[MAXDEG + 1];
    double cand[MAXDEG][6];
    double candx[MAXDEG];
    cx lu[144];
    cx roots[MAXDEG];
    double M[144];
} work_t;

typedef char work_fits[(sizeof(work_t) <= sizeof(double) * MG_SERIAL_IK_ALL_WORK_DOUBLES) ? 1 : -1];

/* X1 monomial k times (1 + x4^2)(1 + x5^2) as coefficients of x4^i x5^j (index 3 i + j), from derive */
static const signed char HALF[9][9] = {
    {0, 0, 0, 0, 4, 0, 0, 0, 0},     /* s4 s5 */
    {0, 0, 0, 2, 0, -2, 0, 0, 0},    /* s4 c5 */
    {0, 2, 0, 0, 0, 0, 0, -2, 0},    /* c4 s5 */
    {1, 0, -1, 0, 0, 0, -1, 0, 1},   /* c4 c5 */
    {0, 0, 0, 2, 0, 2, 0, 0, 0},     /* s4 */
    {1, 0, 1, 0, 0, 0, -1, 0, -1},   /* c4 */
    {0, 2, 0, 0, 0, 0, 0, 2, 0},     /* s5 */
    {1, 0, -1, 0, 0, 0, 1, 0, -1},   /* c5 */
    {1, 0, 1, 0, 0, 0, 1, 0, 1},     /* 1 */
};

static double wrap(double a)
{
    if (!isfinite(a)) return 0.0;
    a = fmod(a, 2.0 * MG_PI_);
    if (a > MG_PI_) a -= 2.0 * MG_PI_;
    if (a <= -MG_PI_) a += 2.0 * MG_PI_;
    return a;
}

/* ZYZ Euler (cos, sin) pairs and the position: the inputs of ik6r_coefficients */
static void pose_parameters(const double *T, double *w)
{
    double R[9] = {T[0], T[1], T[2], T[4], T[5], T[6], T[8], T[9], T[10]};
    double h = hypot(R[2], R[5]), ca = 1.0, sa = 0.0, v[9], x[9], sb, cb, cg, sg, n;
    int i, j;
    if (h > 0.0) { ca = R[2] / h; sa = R[5] / h; }
    for (j = 0; j < 3; j++) {           /* v = Rz(a)^T R */
        v[j] = ca * R[j] + sa * R[3 + j];
        v[3 + j] = -sa * R[j] + ca * R[3 + j];
        v[6 + j] = R[6 + j];
    }
    sb = v[2]; cb = v[8]; n = hypot(sb, cb);
    if (n > 0.0) { sb /= n; cb /= n; } else { sb = 0.0; cb = 1.0; }
    for (j = 0; j < 3; j++) {           /* x = Ry(b)^T v */
        x[j] = cb * v[j] - sb * v[6 + j];
        x[3 + j] = v[3 + j];
        x[6 + j] = sb * v[j] + cb * v[6 + j];
    }
    cg = x[0]; sg = x[3]; n = hypot(cg, sg);
    if (n > 0.0) { cg /= n; sg /= n; } else { cg = 1.0; sg = 0.0; }
    for (i = 0; i < 3; i++) w[i] = T[4 * i + 3];
    w[3] = ca; w[4] = sa; w[5] = cb; w[6] = sb; w[7] = cg; w[8] = sg;
}

/* Householder QR of Q (14 x 8) applied to P's 27 columns. */
static void householder(work_t *W)
{
    int j, i, c;
    for (j = 0; j < 8; j++) {
        double norm = 0.0, alpha, vtv = 0.0;
        for (i = j; i < 14; i++) norm += W->Q[8 * i + j] * W->Q[8 * i + j];
        norm = sqrt(norm);
        alpha = W->Q[8 * j + j] > 0 ? -norm : norm;
        for (i = 0; i < 14; i++) W->Hq[8 * i + j] = i < j ? 0.0 : W->Q[8 * i + j];
        W->Hq[8 * j + j] -= alpha;
        for (i = j; i < 14; i++) vtv += W->Hq[8 * i + j] * W->Hq[8 * i + j];
        W->beta[j] = vtv > 0.0 ? 2.0 / vtv : 0.0;
        for (c = j; c < 8; c++) {
            double s = 0.0;
            for (i = j; i < 14; i++) s += W->Hq[8 * i + j] * W->Q[8 * i + c];
            s *= W->beta[j];
            for (i = j; i < 14; i++) W->Q[8 * i + c] -= s * W->Hq[8 * i + j];
        }
        for (c = 0; c < NP; c++) {
            double s = 0.0;
            for (i = j; i < 14; i++) s += W->Hq[8 * i + j] * W->P[NP * i + c];
            s *= W->beta[j];
            for (i = j; i < 14; i++) W->P[NP * i + c] -= s * W->Hq[8 * i + j];
        }
    }
    for (i = 0; i < 8; i++)
        for (c = 0; c < 8; c++) W->R[8 * i + c] = c < i ? 0.0 : W->Q[8 * i + c];
}

/* M(x) entry (r, col) of the 12 x 12 polynomial matrix at complex x */
static cx m_entry(const work_t *W, int r, int col, cx x, cx x2)
{
    int rr = r < 6 ? r : r - 6, c = r < 6 ? col : col - 3;
    if (c < 0 || c > 8) return cx_make(0.0, 0.0);
    {
        int k = 6 * 0 + 9 * rr + c;
        cx v = cx_make(W->E[0][k], 0.0);
        v = cx_add(v, cx_scale(x, W->E[1][k]));
        return cx_add(v, cx_scale(x2, W->E[2][k]));
    }
}

static cx cx_div(cx a, cx b)
{
    double d = b.re * b.re + b.im * b.im;
    if (!(d > 0.0)) return cx_make(0.0, 0.0);
    return cx_make((a.re * b.re + a.im * b.im) / d, (a.im * b.re - a.re * b.im) / d);
}

/* det M(x), complex LU with partial pivoting */
static cx det_at(work_t *W, cx x)
{
    cx x2 = cx_mul(x, x), det = cx_make(1.0, 0.0), inv;
    int r, c, k;
    for (r = 0; r < 144; r++) W->lu[r] = cx_make(0.0, 0.0);
    for (r = 0; r < 6; r++)
        for (c = 0; c < 9; c++) {
            int i = 9 * r + c;
            cx v = cx_make(W->E[0][i] + x.re * W->E[1][i] + x2.re * W->E[2][i], x.im * W->E[1][i] + x2.im * W->E[2][i]);
            W->lu[12 * r + c] = v;
            W->lu[12 * (r + 6) + c + 3] = v;
        }
    for (k = 0; k < 12; k++) {
        int p = k;
        double best = cx_abs1(W->lu[12 * k + k]);
        for (r = k + 1; r < 12; r++)
            if (cx_abs1(W->lu[12 * r + k]) > best) { best = cx_abs1(W->lu[12 * r + k]); p = r; }
        if (!(best > 0.0)) return cx_make(0.0, 0.0);
        if (p != k) {
            for (c = k; c < 12; c++) { cx t = W->lu[12 * k + c]; W->lu[12 * k + c] = W->lu[12 * p + c]; W->lu[12 * p + c] = t; }
            det = cx_scale(det, -1.0);
        }
        det = cx_mul(det, W->lu[12 * k + k]);
        inv = cx_div(cx_make(1.0, 0.0), W->lu[12 * k + k]);
        for (r = k + 1; r < 12; r++) {
            cx f = cx_mul(W->lu[12 * r + k], inv);
            if (f.re == 0.0 && f.im == 0.0) continue;
            for (c = k + 1; c < 12; c++) W->lu[12 * r + c] = cx_sub(W->lu[12 * r + c], cx_mul(f, W->lu[12 * k + c]));
        }
    }
    return det;
}

/* p(z) / p'(z) for the real polynomial a[0..D] (ascending), through the reversed polynomial when |z| > 1 */
static cx newton_ratio(int D, const double *a, cx z)
{
    int k;
    if (cx_abs(z) <= 1.0) {
        cx p = cx_make(a[D], 0.0), dp = cx_make(0.0, 0.0);
        for (k = D - 1; k >= 0; k--) { dp = cx_add(cx_mul(dp, z), p); p = cx_add(cx_mul(p, z), cx_make(a[k], 0.0)); }
        return cx_div(p, dp);
    } else {
        cx y = cx_div(cx_make(1.0, 0.0), z), r = cx_make(a[0], 0.0), dr = cx_make(0.0, 0.0), t;
        for (k = 1; k <= D; k++) { dr = cx_add(cx_mul(dr, y), r); r = cx_add(cx_mul(r, y), cx_make(a[k], 0.0)); }
        /* p/p' = z / (D - y r'(y)/r(y)) */
        t = cx_sub(cx_make((double)D, 0.0), cx_mul(y, cx_div(dr, r)));
        if (r.re == 0.0 && r.im == 0.0) return cx_make(0.0, 0.0);
        return cx_div(z, t);
    }
}

/* Ehrlich-Aberth simultaneous iteration on a[0..D], a[D] != 0; a root stops moving once its correction is
 * below 1e-13 of its size (the Newton polish on the FK equations does the rest) */
static void aberth(int D, const double *a, cx *z)
{
    int k, j, it, done[MAXDEG], hull[MAXDEG + 1], nh = 0, placed = 0;
    double la[MAXDEG + 1];
    /* starting points from the Newton polygon of log|a_k| (Bini 1996): one circle per edge of the upper hull */
    for (k = 0; k <= D; k++) la[k] = a[k] != 0.0 ? log(fabs(a[k])) : -1e30;
    for (k = 0; k <= D; k++) {
        if (la[k] < -1e29) continue;
        while (nh >= 2) {
            int i0 = hull[nh - 2], i1 = hull[nh - 1];
            if ((la[i1] - la[i0]) * (k - i0) <= (la[k] - la[i0]) * (i1 - i0)) nh--; else break;
        }
        hull[nh++] = k;
    }
    for (j = 0; j + 1 < nh; j++) {
        int m = hull[j + 1] - hull[j], t;
        double u = exp((la[hull[j]] - la[hull[j + 1]]) / m);
        if (!(u > 1e-12 && u < 1e12)) u = 1.0;
        for (t = 0; t < m && placed < D; t++, placed++) {
            double ang = 2.0 * MG_PI_ * t / m + 2.0 * MG_PI_ * j / D + 0.7;
            z[placed] = cx_make(u * cos(ang), u * sin(ang));
        }
    }
    for (; placed < D; placed++) {
        double ang = 2.0 * MG_PI_ * placed / D + 0.4;
        z[placed] = cx_make(cos(ang), sin(ang));
    }
    for (k = 0; k < D; k++) done[k] = 0;
    for (it = 0; it < 100; it++) {
        int moving = 0;
        for (k = 0; k < D; k++) {
            cx N, S = cx_make(0.0, 0.0), w;
            if (done[k]) continue;
            N = newton_ratio(D, a, z[k]);
            for (j = 0; j < D; j++)
                if (j != k) S = cx_add(S, cx_div(cx_make(1.0, 0.0), cx_sub(z[k], z[j])));
            w = cx_div(N, cx_sub(cx_make(1.0, 0.0), cx_mul(N, S)));
            if (!cx_finite(w)) { done[k] = 1; continue; }
            z[k] = cx_sub(z[k], w);
            if (cx_abs(w) > 1e-11 * (1e-3 + cx_abs(z[k]))) moving = 1; else done[k] = 1;
        }
        if (!moving) break;
    }
}

/* null vector of the real 12 x 12 M (complete pivoting); v[12] */
static void null_vector(double *M, double *v)
{
    int perm_r[12], perm_c[12], k, r, c;
    for (k = 0; k < 12; k++) { perm_r[k] = k; perm_c[k] = k; }
    for (k = 0; k < 11; k++) {
        int pr = k, pc = k;
        double best = -1.0;
        for (r = k; r < 12; r++)
            for (c = k; c < 12; c++)
                if (fabs(M[12 * perm_r[r] + perm_c[c]]) > best) { best = fabs(M[12 * perm_r[r] + perm_c[c]]); pr = r; pc = c; }
        { int t = perm_r[k]; perm_r[k] = perm_r[pr]; perm_r[pr] = t; }
        { int t = perm_c[k]; perm_c[k] = perm_c[pc]; perm_c[pc] = t; }
        if (!(best > 0.0)) break;
        for (r = k + 1; r < 12; r++) {
            double f = M[12 * perm_r[r] + perm_c[k]] / M[12 * perm_r[k] + perm_c[k]];
            for (c = k; c < 12; c++) M[12 * perm_r[r] + perm_c[c]] -= f * M[12 * perm_r[k] + perm_c[c]];
        }
    }
    memset(v, 0, 12 * sizeof(double));
    v[perm_c[11]] = 1.0;
    for (k = 10; k >= 0; k--) {
        double s = 0.0, piv = M[12 * perm_r[k] + perm_c[k]];
        for (c = k + 1; c < 12; c++) s += M[12 * perm_r[k] + perm_c[c]] * v[perm_c[c]];
        v[perm_c[k]] = piv != 0.0 ? -s / piv : 0.0;
    }
}

/* 2 atan(num/den) from the monomial pair with the largest magnitude among `pairs` */
static double half_angle(const double *v, int di)
{
    int i, j, best_i = 0;
    double best = -1.0;
    for (i = 0; i < 12; i++) {
        int a = i / 3, b = i % 3;
        if ((di == 3 && a >= 3) || (di == 1 && b >= 2)) continue;
        j = i + di;
        if (fabs(v[i]) + fabs(v[j]) > best) { best = fabs(v[i]) + fabs(v[j]); best_i = i; }
    }
    {
        double den = v[best_i], num = v[best_i + di];
        if (den < 0) { den = -den; num = -num; }
        return wrap(2.0 * atan2(num, den));
    }
}

/* position and orientation residuals; e[6] the Newton right-hand side */
static void residual(const double *Tt, const double *T, double *e, double *pe, double *oe)
{
    double Rd[9], w[3];
    int i, j, k;
    for (i = 0; i < 3; i++) e[i] = Tt[4 * i + 3] - T[4 * i + 3];
    for (i = 0; i < 3; i++)
        for (j = 0; j < 3; j++) {
            double s = 0.0;
            for (k = 0; k < 3; k++) s += Tt[4 * i + k] * T[4 * j + k];
            Rd[3 * i + j] = s;
        }
    mg_rotation_vector(Rd, w);
    for (i = 0; i < 3; i++) e[3 + i] = w[i];
    *pe = sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]);
    *oe = sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
}

/* Newton on the full pose; returns 1 if the residuals reach tol; *singular set if J is rank deficient */
static int polish(const mg_serial_ik_all_robot *robot, const double *Tt, double *q, double tol, double *pe,
                  double *oe, int *singular)
{
    double T[16], J[36], A[36], e[6], bestq[6], bestr = HUGE_VAL;
    int it, i, k;
    *pe = *oe = HUGE_VAL;
    for (it = 0; it < 12; it++) {
        if (robot->fk_pose_jacobian(q, T, J) != 0) return 0;
        residual(Tt, T, e, pe, oe);
        if (*pe + *oe < bestr) { bestr = *pe + *oe; memcpy(bestq, q, sizeof bestq); }
        if (*pe <= 0.1 * tol && *oe <= 0.1 * tol) break;
        memcpy(A, J, sizeof A);
        if (mg_lu_solve(6, A, e) != 0) {
            /* damped least squares: (J^T J + lambda I) dq = J^T e */
            double N[36], g[6], tr = 0.0, r[6];
            *singular = 1;
            residual(Tt, T, r, pe, oe);
            for (i = 0; i < 6; i++)
                for (k = 0; k < 6; k++) {
                    double s = 0.0;
                    int m;
                    for (m = 0; m < 6; m++) s += J[6 * m + i] * J[6 * m + k];
                    N[6 * i + k] = s;
                }
            for (i = 0; i < 6; i++) tr += N[7 * i];
            for (i = 0; i < 6; i++) {
                double s = 0.0;
                for (k = 0; k < 6; k++) s += J[6 * k + i] * r[k];
                g[i] = s;
                N[7 * i] += 1e-12 * tr + 1e-300;
            }
            if (mg_cholesky_solve(6, N, g) != 0) return 0;
            memcpy(e, g, sizeof g);
        }
        for (i = 0; i < 6; i++) {
            if (!isfinite(e[i])) return 0;
            if (e[i] > 0.5) e[i] = 0.5;       /* steps of at most ~30 degrees per joint */
            if (e[i] < -0.5) e[i] = -0.5;
            q[i] += e[i];
        }
    }
    if (robot->fk_pose_jacobian(q, T, J) != 0) return 0;
    residual(Tt, T, e, pe, oe);
    if (!(*pe + *oe <= bestr)) {
        memcpy(q, bestq, sizeof bestq);
        if (robot->fk_pose_jacobian(q, T, J) != 0) return 0;
        residual(Tt, T, e, pe, oe);
    }
    {   /* rank test of J at the solution: smallest pivot of a partially pivoted LU relative to the largest entry */
        double B[36], b[6] = {0, 0, 0, 0, 0, 0};
        memcpy(B, J, sizeof B);
        if (mg_lu_solve(6, B, b) != 0) *singular = 1;
    }
    return *pe <= tol && *oe <= tol;
}

static int rigid(const double *T)
{
    int i, j, k;
    for (i = 0; i < 16; i++)
        if (!isfinite(T[i])) return 0;
    if (T[12] != 0.0 || T[13] != 0.0 || T[14] != 0.0 || T[15] != 1.0) return 0;
    for (i = 0; i < 3; i++)
        for (j = 0; j < 3; j++) {
            double s = 0.0;
            for (k = 0; k < 3; k++) s += T[4 * k + i] * T[4 * k + j];
            if (fabs(s - (i == j)) > 1e-6) return 0;
        }
    return 1;
}

static void add_solution(const mg_serial_ik_all_robot *robot, mg_serial_ik_all_result *res, const double *q,
                         double pe, double oe)
{
    int i, s;
    double w[6];
    for (i = 0; i < 6; i++) w[i] = wrap(q[i]);
    for (s = 0; s < res->count; s++) {
        double d = 0.0;
        for (i = 0; i < 6; i++) { double t = fabs(wrap(w[i] - res->solutions[s].q[i])); if (t > d) d = t; }
        if (d < 1e-7) {        /* the same solution: keep the smaller residual */
            if (pe + oe < res->solutions[s].position_error + res->solutions[s].orientation_error) {
                memcpy(res->solutions[s].q, w, sizeof w);
                res->solutions[s].position_error = pe;
                res->solutions[s].orientation_error = oe;
            }
            return;
        }
    }
    if (res->count >= MG_SERIAL_IK_ALL_MAX) return;
    {
        mg_serial_ik_all_solution *o = &res->solutions[res->count++];
        int ok = 1;
        for (i = 0; i < 6; i++) {
            double v = w[i];
            if (robot->lower && robot->upper) {
                int k;
                double best = v;
                int in = 0;
                for (k = -2; k <= 2; k++) {
                    double c = v + 2.0 * MG_PI_ * k;
                    if (c >= robot->lower[i] && c <= robot->upper[i] && (!in || fabs(c) < fabs(best))) { best = c; in = 1; }
                }
                if (!in) ok = 0;
                v = best;
            }
            o->q[i] = v;
        }
        o->position_error = pe;
        o->orientation_error = oe;
        o->within_limits = ok;
    }
}

static void sort_by_seed(mg_serial_ik_all_result *res, const double *seed)
{
    int a, b, i;
    for (a = 1; a < res->count; a++)
        for (b = a; b > 0; b--) {
            double d0 = 0.0, d1 = 0.0;
            for (i = 0; i < 6; i++) {
                double s = seed ? seed[i] : 0.0, t0 = wrap(res->solutions[b - 1].q[i] - s),
                       t1 = wrap(res->solutions[b].q[i] - s);
                d0 += t0 * t0;
                d1 += t1 * t1;
            }
            if (d1 < d0) {
                mg_serial_ik_all_solution t = res->solutions[b];
                res->solutions[b] = res->solutions[b - 1];
                res->solutions[b - 1] = t;
            } else {
                break;
            }
        }
}

/* build E (coefficients of x^0, x^1, x^2, rows scaled) from S for the shift phi */
static void shifted(work_t *W, double phi)
{
    double c = cos(phi), s = sin(phi);
    int r, k;
    for (r = 0; r < 6; r++) {
        double big = 0.0;
        for (k = 0; k < 9; k++) {
            int i = 9 * r + k;
            double s0 = W->S[0][i], sc = c * W->S[1][i] + s * W->S[2][i], ss = -s * W->S[1][i] + c * W->S[2][i];
            W->E[0][i] = s0 + sc;
            W->E[1][i] = 2.0 * ss;
            W->E[2][i] = s0 - sc;
            if (fabs(W->E[0][i]) > big) big = fabs(W->E[0][i]);
            if (fabs(W->E[1][i]) > big) big = fabs(W->E[1][i]);
            if (fabs(W->E[2][i]) > big) big = fabs(W->E[2][i]);
        }
        if (big > 0.0)
            for (k = 0; k < 9; k++) { W->E[0][9 * r + k] /= big; W->E[1][9 * r + k] /= big; W->E[2][9 * r + k] /= big; }
    }
}

int mg_serial_ik_all_solve(const mg_serial_ik_all_robot *robot, const double *T, const double *q_seed,
                           double *work, mg_serial_ik_all_result *result)
{
    static const double SHIFTS[4] = {0.2913, -1.1742, 2.0368, 0.8391};
    work_t *W = (work_t *)work;
    double w[9], tol;
    int jn[6], sg[6], D, kk, mm, drop, i, r, c, attempt, n, nroots = 0;
    if (!result) return MG_E_ARGUMENT;
    memset(result, 0, sizeof *result);
    result->status = MG_E_ARGUMENT;
    if (!robot || !T || !work || !robot->coefficients || !robot->last_joint || !robot->fk_pose_jacobian ||
        (!robot->lower) != (!robot->upper) || !rigid(T))
        return MG_E_ARGUMENT;
    if (q_seed)
        for (i = 0; i < 6; i++)
            if (!isfinite(q_seed[i])) return MG_E_ARGUMENT;
    tol = robot->tol > 0.0 && isfinite(robot->tol) ? robot->tol : 1e-10;
    pose_parameters(T, w);
    result->status = MG_E_EVALUATION;
    if (robot->coefficients(w, W->P, W->Q, W->layout) != 0) return MG_E_EVALUATION;
    for (i = 0; i < 6; i++) {
        jn[i] = (int)W->layout[i];
        sg[i] = W->layout[6 + i] < 0 ? -1 : 1;
        if (jn[i] < 0 || jn[i] > 5) return MG_E_EVALUATION;
    }
    D = (int)W->layout[12];
    kk = (int)W->layout[13];
    mm = (int)W->layout[14];
    if (D < 1 || D > MAXDEG || D + 2 * kk + mm > MAXDEG) return MG_E_EVALUATION;
    drop = MAXDEG - D - 2 * kk - mm;   /* spurious roots at x = infinity (hidden angle pi) */
    result->degree = D;
    householder(W);
    /* S_t = rows 8..13 of H^T P_t times the half-angle map */
    for (r = 0; r < 6; r++)
        for (c = 0; c < 9; c++) {
            int t;
            for (t = 0; t < 3; t++) {
                double s = 0.0;
                int k;
                for (k = 0; k < 9; k++) s += W->P[NP * (8 + r) + 9 * t + k] * HALF[k][c];
                W->S[t][9 * r + c] = s;
            }
        }
    n = 4 * ((D + 4) / 4);     /* >= D + 1, a multiple of 4: no sample at +-i */
    for (attempt = 0; attempt < 4; attempt++) {
        cx d[MAXSAMP];
        double big = 0.0, lead, t0 = tan(-0.5 * SHIFTS[attempt]), tinf = 1.0 / tan(0.5 * SHIFTS[attempt]);
        int j;
        result->shift = SHIFTS[attempt];
        shifted(W, SHIFTS[attempt]);
        for (j = 0; j < n / 2; j++) {
            double ang = MG_PI_ * (2 * j + 1) / n;
            cx x = cx_make(cos(ang), sin(ang)), sp = cx_make(1.0, 0.0), one_x2 = cx_add(cx_make(1.0, 0.0), cx_mul(x, x));
            for (i = 0; i < kk; i++) sp = cx_mul(sp, one_x2);
            /* the spurious roots at hidden angle 0 and pi, moved by the shift to x = t0 and x = tinf */
            for (i = 0; i < mm; i++) sp = cx_mul(sp, cx_sub(x, cx_make(t0, 0.0)));
            for (i = 0; i < drop; i++) sp = cx_mul(sp, cx_sub(x, cx_make(tinf, 0.0)));
            d[j] = cx_div(det_at(W, x), sp);
            d[n - 1 - j] = cx_make(d[j].re, -d[j].im);
        }
        for (j = 0; j <= D; j++) W->coef[j] = 0.0;
        for (j = 0; j < n / 2; j++) {   /* a_m = (2/n) sum_{k < n/2} Re(d_k conj(x_k)^m) (conjugate symmetry) */
            double ang = MG_PI_ * (2 * j + 1) / n;
            cx om = cx_make(cos(ang), -sin(ang)), zp = cx_make(1.0, 0.0);
            int m;
            for (m = 0; m <= D; m++) {
                W->coef[m] += d[j].re * zp.re - d[j].im * zp.im;
                zp = cx_mul(zp, om);
            }
        }
        for (j = 0; j <= D; j++) {
            W->coef[j] *= 2.0 / n;
            if (fabs(W->coef[j]) > big) big = fabs(W->coef[j]);
        }
        lead = fabs(W->coef[D]);
        if (!(big > 1e-200)) { result->flags |= MG_IK_ALL_DEGENERATE; break; }
        if (lead > 1e-9 * big) break;
        result->flags |= MG_IK_ALL_SHIFTED;
    }
    if (!(result->flags & MG_IK_ALL_DEGENERATE) && fabs(W->coef[D]) > 0.0) {
        aberth(D, W->coef, W->roots);
        nroots = D;
    }
    result->count = 0;
    for (i = 0; i < nroots; i++) {
        cx z = W->roots[i];
        double x, v[12], q[6], th[6], X1[9], X2[8], y[8], pe, oe, cs[2], c3, s3;
        int singular = 0, k, t;
        if (!cx_finite(z) || fabs(z.im) > 1e-3 * (1.0 + z.re * z.re + z.im * z.im)) continue;
        x = z.re;
        result->real_roots++;
        /* a cluster of roots about a near-real one is a multiple root (rounding splits a k-fold root by
         * ~eps^(1/k)): its solutions may merge in the back-substitution; say so */
        for (k = 0; k < nroots; k++)
            if (k != i && cx_abs(cx_sub(W->roots[k], z)) < 3e-3 * (1.0 + cx_abs(z))) result->flags |= MG_IK_ALL_REPEATED;
        for (r = 0; r < 12; r++)
            for (c = 0; c < 12; c++) {
                cx e = m_entry(W, r, c, cx_make(x, 0.0), cx_make(x * x, 0.0));
                W->M[12 * r + c] = e.re;
            }
        null_vector(W->M, v);
        th[2] = wrap(2.0 * atan(x) + result->shift);
        th[3] = half_angle(v, 3);
        th[4] = half_angle(v, 1);
        {
            double s4 = sin(th[3]), c4 = cos(th[3]), s5 = sin(th[4]), c5 = cos(th[4]);
            X1[0] = s4 * s5; X1[1] = s4 * c5; X1[2] = c4 * s5; X1[3] = c4 * c5;
            X1[4] = s4; X1[5] = c4; X1[6] = s5; X1[7] = c5; X1[8] = 1.0;
        }
        c3 = cos(th[2]); s3 = sin(th[2]);
        for (r = 0; r < 8; r++) {
            double s = 0.0;
            for (k = 0; k < 9; k++)
                s += (W->P[NP * r + k] + c3 * W->P[NP * r + 9 + k] + s3 * W->P[NP * r + 18 + k]) * X1[k];
            y[r] = s;
        }
        for (r = 7; r >= 0; r--) {    /* R X2 = y */
            double s = y[r];
            for (t = r + 1; t < 8; t++) s -= W->R[8 * r + t] * X2[t];
            X2[r] = W->R[8 * r + r] != 0.0 ? s / W->R[8 * r + r] : 0.0;
        }
        th[0] = atan2(X2[4], X2[5]);
        th[1] = atan2(X2[6], X2[7]);
        for (k = 0; k < 6; k++) q[k] = 0.0;
        for (k = 0; k < 5; k++) q[jn[k]] = sg[k] * th[k];
        if (robot->last_joint(q, T, cs) != 0) continue;
        q[jn[5]] = atan2(cs[1], cs[0]);
        for (k = 0; k < 6; k++) if (!isfinite(q[k])) q[k] = 0.0;
        if (polish(robot, T, q, tol, &pe, &oe, &singular)) {
            if (singular) result->flags |= MG_IK_ALL_SINGULAR;
            add_solution(robot, result, q, pe, oe);
        } else {
            result->flags |= MG_IK_ALL_DROPPED;
        }
    }
    if (result->flags & MG_IK_ALL_DEGENERATE) {
        /* a sample: Newton from the seed */
        double q[6], pe, oe;
        int singular = 0;
        for (i = 0; i < 6; i++) q[i] = q_seed ? q_seed[i] : 0.0;
        if (polish(robot, T, q, tol, &pe, &oe, &singular)) add_solution(robot, result, q, pe, oe);
    }
    sort_by_seed(result, q_seed);
    result->status = MG_OK;
    return MG_OK;
}

long mg_serial_ik_all_solve_batch(const mg_serial_ik_all_robot *robot, long count, const double *T,
                                  const double *q_seeds, long seed_stride, double *work,
                                  mg_serial_ik_all_result *results)
{
    long k, ok = 0;
    if (!results || count < 0 || !T || (seed_stride != 0 && seed_stride != 6)) return 0;
    for (k = 0; k < count; k++) {
        const double *s = q_seeds ? q_seeds + k * seed_stride : 0;
        if (mg_serial_ik_all_solve(robot, T + 16 * k, s, work, results + k) == MG_OK) ok++;
    }
    return ok;
}
