/* Every IK solution of a 6R arm: see serial_ik_all.h for the method. */
#include "serial_ik_all.h"

#include <float.h>
#include <math.h>
#include <string.h>

#include "linalg.h"
#include "mg_complex.h"
#include "roots.h"
#include "serial_ik.h"

#define MG_PI_ 3.14159265358979323846
#define NP 27            /* columns of P: [P0 | Pc | Ps], 9 each */
#define MAXDEG 24
#define MAXSAMP 28
#define LAYOUT 15
#define QW 36           /* row stride of [Q P 0] */
#define TINY (DBL_MIN * DBL_EPSILON)   /* the smallest positive double, 2^-1074: a pivot at least this is not 0 */
#define RW 10           /* row stride of S and of the 6 x 9, 9 x 9 eliminations (9 columns and a zero pad) */

typedef struct {
    double P[14 * NP];
    double Q[14 * 8];
    double layout[LAYOUT + 1];
    double QP[14 * QW];        /* [Q P 0] -> [R H^T P] (Q = H [R; 0]) */
    double S[3][6 * RW];       /* the 6 eliminated equations, half-angle basis, for 1, cos, sin of J3 (pad 0) */
    cx coef[MAXDEG + 1];
    double cand[MAXDEG][6];
    cx roots[MAXDEG];          /* (re, im) pairs for roots.h */
    double M[144];
    double trig[MG_ROOTS_TRIG_WORK_DOUBLES];   /* mg_roots_trig_real's */
} work_t;

typedef char work_fits[(sizeof(work_t) <= sizeof(double) * MG_SERIAL_IK_ALL_WORK_DOUBLES) ? 1 : -1];

/* HALF: X1 monomial k times (1 + x4^2)(1 + x5^2) as coefficients of x4^i x5^j (index 3 i + j), from derive
 * (applied by half_map):
 *   {0, 0, 0, 0, 4, 0, 0, 0, 0}  s4 s5
 *   {0, 0, 0, 2, 0, -2, 0, 0, 0} s4 c5
 *   {0, 2, 0, 0, 0, 0, 0, -2, 0} c4 s5
 *   {1, 0, -1, 0, 0, 0, -1, 0, 1} c4 c5
 *   {0, 0, 0, 2, 0, 2, 0, 0, 0}  s4
 *   {1, 0, 1, 0, 0, 0, -1, 0, -1} c4
 *   {0, 2, 0, 0, 0, 0, 0, 2, 0}  s5
 *   {1, 0, -1, 0, 0, 0, 1, 0, -1} c5
 *   {1, 0, 1, 0, 0, 0, 1, 0, 1}  1
 */

/* o = p HALF (p: a row over the 9 monomials of X1; o: over x4^i x5^j), summed in the order of HALF's rows */
static void half_map(const double *p, double *o)
{
    o[0] = p[3] + p[5] + p[7] + p[8];
    o[1] = 2.0 * (p[2] + p[6]);
    o[2] = -p[3] + p[5] - p[7] + p[8];
    o[3] = 2.0 * (p[1] + p[4]);
    o[4] = 4.0 * p[0];
    o[5] = 2.0 * (p[4] - p[1]);
    o[6] = -p[3] - p[5] + p[7] + p[8];
    o[7] = 2.0 * (p[6] - p[2]);
    o[8] = p[3] - p[5] - p[7] + p[8];
}

static double wrap(double a)
{
    if (!isfinite(a)) return 0.0;
    if (a <= MG_PI_ && a > -MG_PI_) return a;
    if (fabs(a) < 3.0 * MG_PI_) {   /* exact as fmod's: a -+ 2 pi is exact there (Sterbenz) */
        a += a > 0.0 ? -2.0 * MG_PI_ : 2.0 * MG_PI_;
        if (a <= MG_PI_ && a > -MG_PI_) return a;
    }
    a = fmod(a, 2.0 * MG_PI_);
    if (a > MG_PI_) a -= 2.0 * MG_PI_;
    if (a <= -MG_PI_) a += 2.0 * MG_PI_;
    return a;
}

/* ZYZ Euler (cos, sin) pairs and the position: the inputs of ik6r_coefficients */
static void pose_parameters(const double *T, double *w)
{
    double R[9] = {T[0], T[1], T[2], T[4], T[5], T[6], T[8], T[9], T[10]};
    double h = sqrt(R[2] * R[2] + R[5] * R[5]), ca = 1.0, sa = 0.0, v[9], x[9], sb, cb, cg, sg, n;
    int i, j;
    if (h > 0.0) { ca = R[2] / h; sa = R[5] / h; }
    for (j = 0; j < 3; j++) {           /* v = Rz(a)^T R */
        v[j] = ca * R[j] + sa * R[3 + j];
        v[3 + j] = -sa * R[j] + ca * R[3 + j];
        v[6 + j] = R[6 + j];
    }
    sb = v[2]; cb = v[8]; n = sqrt(sb * sb + cb * cb);
    if (n > 0.0) { sb /= n; cb /= n; } else { sb = 0.0; cb = 1.0; }
    for (j = 0; j < 3; j++) {           /* x = Ry(b)^T v */
        x[j] = cb * v[j] - sb * v[6 + j];
        x[3 + j] = v[3 + j];
        x[6 + j] = sb * v[j] + cb * v[6 + j];
    }
    cg = x[0]; sg = x[3]; n = sqrt(cg * cg + sg * sg);
    if (n > 0.0) { cg /= n; sg /= n; } else { cg = 1.0; sg = 0.0; }
    for (i = 0; i < 3; i++) w[i] = T[4 * i + 3];
    w[3] = ca; w[4] = sa; w[5] = cb; w[6] = sb; w[7] = cg; w[8] = sg;
}

/* Householder reflections of the m x k block B (rows of stride QW: k columns of Q, then P's 27, zero pad), in place:
 * R on its first k rows, H^T P below. Each reflection sweeps the columns from the even one at or left of j (the
 * sweeps stay aligned and vectorise): those left of j are zero in rows >= j but for rounding-level entries below
 * R's diagonal, never read. */
static void householder_block(double *B, int m, int k)
{
    const int width = (k + NP + 1) & ~1;   /* the block's columns and P's, to an even count; the rest is pad */
    int j, i, c;
    for (j = 0; j < k; j++) {
        double norm = 0.0, alpha, vtv = 0.0, beta, v[14], sc[QW];
        const int c0 = j & ~1;          /* columns left of j are done (even: the sweeps stay aligned) */
        for (i = j; i < m; i++) norm += B[QW * i + j] * B[QW * i + j];
        norm = sqrt(norm);
        alpha = B[QW * j + j] > 0 ? -norm : norm;
        for (i = j; i < m; i++) v[i] = B[QW * i + j];
        v[j] -= alpha;
        for (i = j; i < m; i++) vtv += v[i] * v[i];
        beta = vtv > 0.0 ? 2.0 / vtv : 0.0;
        for (c = c0; c < width; c++) sc[c] = 0.0;
        for (i = j; i < m; i++)
            for (c = c0; c < width; c++) sc[c] += v[i] * B[QW * i + c];
        for (i = j; i < m; i++) {
            double f = beta * v[i];
            for (c = c0; c < width; c++) B[QW * i + c] -= f * sc[c];
        }
    }
}

/* QR of Q (14 x 8), applied to P's 27 columns: W->QP = [R H^T P] with R (8 x 8) upper triangular on rows 0-7 and
 * the 6 eliminated equations (the left null space of Q times P) on rows 8-13. Q's rows fall apart into blocks by
 * the columns they touch (the equations of p, l, p.p, ... each hold monomials of a few kinds; on the Toz arm
 * 6 x 4, 4 x 2, 2 x 2 and two zero rows), found from its zeros here: each block is reduced on its own rows (a third
 * of the dense sweeps). Orthogonal as the dense QR: only the null space's basis differs (det N by a constant).
 * Row i of a block's R, pivot on its column cols[i], is row cols[i] of R: upper triangular in the natural order
 * whatever the columns. A block with fewer rows than columns (Q rank deficient): the dense QR of the whole. */
static void householder(work_t *W)
{
    int comp[8], first[14], rows[14], cols[8], r, c, b, i, j, nulls = 8, dense = 0;
    double B[14 * QW];
    for (c = 0; c < 8; c++) comp[c] = c;
    for (r = 0; r < 14; r++) {          /* the columns each row touches, joined into components */
        first[r] = -1;
        for (c = 0; c < 8; c++)
            if (W->Q[8 * r + c] != 0.0) {
                if (first[r] < 0) first[r] = c;
                else {
                    int from = comp[c], to = comp[first[r]];
                    if (from != to)
                        for (j = 0; j < 8; j++)
                            if (comp[j] == from) comp[j] = to;
                }
            }
    }
    for (r = 0; r < 14; r++)            /* [R; 0]: zero off the blocks' columns (the blocks write H^T P whole) */
        for (c = 0; c < 8; c++) W->QP[QW * r + c] = 0.0;
    for (b = 0; b < 8 && !dense; b++) {
        int m = 0, k = 0;
        for (c = 0; c < 8; c++)
            if (comp[c] == b) cols[k++] = c;
        if (k == 0) continue;
        for (r = 0; r < 14; r++)
            if (first[r] >= 0 && comp[first[r]] == b) rows[m++] = r;
        if (m < k) { dense = 1; break; }
        for (i = 0; i < m; i++) {
            double *o = B + QW * i;
            for (j = 0; j < k; j++) o[j] = W->Q[8 * rows[i] + cols[j]];
            for (j = 0; j < NP; j++) o[k + j] = W->P[NP * rows[i] + j];
            for (j = k + NP; j < QW; j++) o[j] = 0.0;
        }
        householder_block(B, m, k);
        for (i = 0; i < m; i++) {
            double *o = W->QP + QW * (i < k ? cols[i] : nulls++);
            for (j = i; j < k && i < k; j++) o[cols[j]] = B[QW * i + j];
            for (j = 0; j < NP; j++) o[8 + j] = B[QW * i + k + j];
        }
    }
    if (!dense) {
        for (r = 0; r < 14; r++)        /* rows touching no column: equations already free of X2 */
            if (first[r] < 0) {
                for (j = 0; j < NP; j++) W->QP[QW * nulls + 8 + j] = W->P[NP * r + j];
                nulls++;
            }
        return;
    }
    for (i = 0; i < 14; i++) {
        for (c = 0; c < 8; c++) W->QP[QW * i + c] = W->Q[8 * i + c];
        for (c = 0; c < NP; c++) W->QP[QW * i + 8 + c] = W->P[NP * i + c];
        for (c = 8 + NP; c < QW; c++) W->QP[QW * i + c] = 0.0;
    }
    householder_block(W->QP, 14, 8);
}

/* z^n, n >= 0, by squaring */
static cx cx_pow(cx z, int n)
{
    cx r = cx_make(1.0, 0.0);
    for (; n > 0; n >>= 1) {
        if (n & 1) r = cx_mul(r, z);
        z = cx_mul(z, z);
    }
    return r;
}

static cx cx_div(cx a, cx b)
{
    double d = b.re * b.re + b.im * b.im;
    if (!(d > 0.0)) return cx_make(0.0, 0.0);
    return cx_make((a.re * b.re + a.im * b.im) / d, (a.im * b.re - a.re * b.im) / d);
}

/* N(theta) = S0 + Sc cos + Ss sin in the 12 x 12 layout: rows 0-5 over x4^i x5^j (i <= 2), rows 6-11 the same
 * equations times x4 (columns shifted by 3) */
static void build_n(const work_t *W, double c, double s, double *N)
{
    int r, k;
    memset(N, 0, 144 * sizeof(double));
    for (r = 0; r < 6; r++)
        for (k = 0; k < 9; k++) {
            int i = RW * r + k;
            double v = W->S[0][i] + c * W->S[1][i] + s * W->S[2][i];
            N[12 * r + k] = v;
            N[12 * (r + 6) + k + 3] = v;
        }
}

/* y -= f x over the whole padded row (RW = 10), written out: vectorised in pairs, no loop counter (a third fewer
 * instructions than the loop; faster than starting right of the pivot). The columns at and left of the pivot get
 * values no one reads (or, in eliminate_x, x is 0 there and the pivot column is zeroed after); the pad stays 0. Not
 * skipped when f is 0: a data-dependent branch costs more than the update. */
static void row_update(double *restrict y, const double *restrict x, double f)
{
    y[0] -= f * x[0]; y[1] -= f * x[1];
    y[2] -= f * x[2]; y[3] -= f * x[3];
    y[4] -= f * x[4]; y[5] -= f * x[5];
    y[6] -= f * x[6]; y[7] -= f * x[7];
    y[8] -= f * x[8]; y[9] -= f * x[9];
}
typedef char rw_is_ten[RW == 10 ? 1 : -1];   /* row_update's unrolling */

/* row_update on columns from..9 alone, from = 4, 6 (even: the pairs stay aligned): M9's steps past column from - 1
 * no longer read the columns left of it. Written out per start; a start varying at run time was slower. */
static void row_update_from4(double *restrict y, const double *restrict x, double f)
{
    y[4] -= f * x[4]; y[5] -= f * x[5];
    y[6] -= f * x[6]; y[7] -= f * x[7];
    y[8] -= f * x[8]; y[9] -= f * x[9];
}

static void row_update_from6(double *restrict y, const double *restrict x, double f)
{
    y[6] -= f * x[6]; y[7] -= f * x[7];
    y[8] -= f * x[8]; y[9] -= f * x[9];
}

/* The row r in k..last-1 with the largest |m[r][k]| (the first of equals), *best that value: branch-free selects
 * (the comparisons are data-dependent, their branches mispredicted more often than not) */
static inline int pivot_row(double *const *m, int k, int last, double *best)
{
    int p = k, r;
    double b = fabs(m[k][k]);
    for (r = k + 1; r < last; r++) {
        const double v = fabs(m[r][k]);
        const int gt = v > b;
        p = gt ? r : p;
        b = gt ? v : b;
    }
    *best = b;
    return p;
}

/* Lanes: up to LANES angles eliminated in lockstep, each step for every lane before the next. One lane's
 * elimination is a chain (pivot search, division, the pivot column's update, the next search); the lanes' chains
 * are independent and overlap (a fifth off the Toz arm's 17 samples, counted in cycles). Each lane's arithmetic is
 * the one-lane arithmetic, bit for bit. */
#define LANES 4

/* Lane l: A_l = S0 + c[l] Sc + s[l] Ss (6 x 9, stride RW, pad 0) and partial pivoting on its first 3 columns (X)
 * over the row pointers a[l]: a[l][0..2] = [U1 W] (U1 upper triangular, exact zeros below), a[l][3..5] the
 * eliminated rows (Z on columns 3-8). amax (nullable): the largest |A_l| entry; pmin, pmax: the smallest and largest
 * |pivot| so far; ok[l] cleared when a pivot is zero (X rank deficient; that lane's numbers are then garbage, not
 * read). Shared by det_n and reduce_n: the same arithmetic in both. */
static inline void eliminate_x(const work_t *W, int nl, const double *c, const double *s, double (*A)[6 * RW],
                               double *(*a)[6], double *amax, double *pmin, double *pmax, int *ok)
{
    const double *restrict S0 = W->S[0], *restrict S1 = W->S[1], *restrict S2 = W->S[2];
    int r, j, k, l;
    for (l = 0; l < nl; l++) {
        double *restrict Al = A[l];
        for (j = 0; j < 6 * RW; j++) Al[j] = S0[j] + c[l] * S1[j] + s[l] * S2[j];
        for (r = 0; r < 6; r++) a[l][r] = Al + RW * r;
        if (amax) {
            double big = 0.0;
            for (j = 0; j < 6 * RW; j++) big = fabs(Al[j]) > big ? fabs(Al[j]) : big;
            amax[l] = big;
        }
    }
    for (k = 0; k < 3; k++) {
        double inv[LANES];
        for (l = 0; l < nl; l++) {
            double best, *t;
            const int p = pivot_row(a[l], k, 6, &best);
            ok[l] &= best > 0.0;
            pmin[l] = best < pmin[l] ? best : pmin[l];
            pmax[l] = best > pmax[l] ? best : pmax[l];
            t = a[l][k]; a[l][k] = a[l][p]; a[l][p] = t;
            inv[l] = 1.0 / a[l][k][k];
        }
        for (r = k + 1; r < 6; r++)
            for (l = 0; l < nl; l++) {
                row_update(a[l][r], a[l][k], a[l][r][k] * inv[l]);
                a[l][r][k] = 0.0;
            }
    }
}

/* Steps 0..steps-1 of M9's partial pivoting over the row pointers m[l] (rows 6-8 are zero on the first 3 columns,
 * and stay so: the pivots of those columns come from rows 0-5), lanes in lockstep as eliminate_x's. Lane l: det[l]
 * times each pivot (the sign flipped per swap), pmin, pmax the extreme |pivots|, ok[l] cleared when one is below
 * floor[l]. */
static inline void m9_lu(double *(*m)[9], int nl, int steps, const double *floor, double *det, double *pmin,
                         double *pmax, int *ok)
{
    int k, r, l;
    for (k = 0; k < steps; k++) {
        const int last = k < 3 ? 6 : 9;
        double inv[LANES];
        for (l = 0; l < nl; l++) {
            double best, *t;
            const int p = pivot_row(m[l], k, last, &best);
            ok[l] &= best >= floor[l];
            pmin[l] = best < pmin[l] ? best : pmin[l];
            pmax[l] = best > pmax[l] ? best : pmax[l];
            t = m[l][k]; m[l][k] = m[l][p]; m[l][p] = t;
            det[l] = p != k ? -det[l] : det[l];
            det[l] *= m[l][k][k];
            inv[l] = 1.0 / m[l][k][k];
        }
        if (k < 3)      /* from step 3 on, the columns right of the pivot alone (from the even one at or left) */
            for (r = k + 1; r < last; r++)
                for (l = 0; l < nl; l++) row_update(m[l][r], m[l][k], m[l][r][k] * inv[l]);
        else if (k < 5)
            for (r = k + 1; r < last; r++)
                for (l = 0; l < nl; l++) row_update_from4(m[l][r], m[l][k], m[l][r][k] * inv[l]);
        else
            for (r = k + 1; r < last; r++)
                for (l = 0; l < nl; l++) row_update_from6(m[l][r], m[l][k], m[l][r][k] * inv[l]);
    }
}

/* M9 = [Z 0; U1 W; 0 Z] (9 x 9, stride RW) over row pointers m, from eliminate_x's rows a: [U1 W] and [0 Z] are
 * A's rows as they are (eliminate_x zeroes X's columns of the Z rows), [Z 0] is Z moved left, into Z0 (3 rows) */
static void m9_rows(double *const *a, double *Z0, double **m)
{
    int r, j;
    for (r = 0; r < 3; r++) {
        double *z0 = Z0 + RW * r;
        for (j = 0; j < 6; j++) z0[j] = a[3 + r][3 + j];
        for (j = 6; j < RW; j++) z0[j] = 0.0;
        m[r] = z0;
        m[3 + r] = a[r];
        m[6 + r] = a[3 + r];
    }
}

/* M9 as one array (stride RW), for the null vectors */
static void build_m9(double *const *a, double *M)
{
    double Z0[3 * RW], *m[9];
    int r;
    m9_rows(a, Z0, m);
    for (r = 0; r < 9; r++) memcpy(M + RW * r, m[r], RW * sizeof(double));
}

/* N = [A 0; 0 A] with A = [X Y] (6 x 9, the second copy shifted by 3 columns). Partial pivoting on X's 3 columns
 * (rows 6-11 are zero there), applied to both copies (det unchanged: the same unit-lower and permutation twice),
 * leaves U = [U1 W] (3 x 9, U1 upper triangular) and the 9 x 9 rest on columns 3-11
 *     M9 = [Z 0; U1 W; 0 Z]   (Z: 3 x 6, the eliminated rows of A),
 * so det N = det U1 det M9 and N v = 0 iff M9 v[3..] = 0, v[0..2] = -U1^-1 W v[3..]: 9 x 9 work, not 12 x 12.
 * U (3 x 9) and M9 (9 x 9) in stride RW. Returns the smallest |U1 pivot| over the largest |A| entry (0: X rank
 * deficient). */
static double reduce_n(const work_t *W, double c, double s, double *U, double *M9, double *amax)
{
    double A[1][6 * RW], *a[1][6], pmin = HUGE_VAL, pmax = 0.0;
    int r, ok = 1;
    eliminate_x(W, 1, &c, &s, A, a, amax, &pmin, &pmax, &ok);
    if (!ok) return 0.0;
    for (r = 0; r < 3; r++) memcpy(U + RW * r, a[0][r], RW * sizeof(double));
    build_m9(a[0], M9);
    return *amax > 0.0 ? pmin / *amax : 0.0;
}

/* det N at the nl (<= LANES) angles (c[l], s[l]): reduce_n's elimination and partial pivoting on M9, over row
 * pointers (no row copies), the zero blocks skipped. ratio[l]: smallest pivot / largest; det and ratio 0 where a
 * pivot is zero. */
static inline void det_n(const work_t *W, int nl, const double *c, const double *s, double *det, double *ratio)
{
    double A[LANES][6 * RW], Z0[LANES][3 * RW], *a[LANES][6], *m[LANES][9], pmin[LANES], pmax[LANES], tiny[LANES];
    int ok[LANES], l;
    for (l = 0; l < nl; l++) {
        pmin[l] = HUGE_VAL;
        pmax[l] = 0.0;
        tiny[l] = TINY;
        ok[l] = 1;
    }
    eliminate_x(W, nl, c, s, A, a, NULL, pmin, pmax, ok);
    for (l = 0; l < nl; l++) {
        det[l] = a[l][0][0] * a[l][1][1] * a[l][2][2];
        m9_rows(a[l], Z0[l], m[l]);
    }
    m9_lu(m, nl, 9, tiny, det, pmin, pmax, ok);
    for (l = 0; l < nl; l++) {
        ratio[l] = ok[l] ? pmin[l] / pmax[l] : 0.0;
        det[l] = ok[l] ? det[l] : 0.0;
    }
}

/* Null space of the real 12 x 12 M by Gaussian elimination with complete pivoting (M overwritten): returns its
 * dimension, 1 (v1) or 2 (v1, v2) when the 11th pivot is below dim2 times the first. */
static int null_space12(double *M, double *v1, double *v2, double dim2)
{
    int pr[12], pc[12], k, r, c, dim = 1, rank;
    double piv0 = 0.0;
    for (k = 0; k < 12; k++) { pr[k] = k; pc[k] = k; }
    for (k = 0; k < 11; k++) {
        int br = k, bc = k;
        double best = -1.0;
        for (r = k; r < 12; r++)
            for (c = k; c < 12; c++)
                if (fabs(M[12 * pr[r] + pc[c]]) > best) { best = fabs(M[12 * pr[r] + pc[c]]); br = r; bc = c; }
        { int t = pr[k]; pr[k] = pr[br]; pr[br] = t; }
        { int t = pc[k]; pc[k] = pc[bc]; pc[bc] = t; }
        if (k == 0) piv0 = best;
        if (k == 10 && best < dim2 * piv0) { dim = 2; break; }
        if (!(best > 0.0)) break;
        for (r = k + 1; r < 12; r++) {
            double f = M[12 * pr[r] + pc[k]] / M[12 * pr[k] + pc[k]];
            for (c = k; c < 12; c++) M[12 * pr[r] + pc[c]] -= f * M[12 * pr[k] + pc[c]];
        }
    }
    rank = 12 - dim;
    for (c = 0; c < dim; c++) {
        double *v = c == 0 ? v1 : v2;
        memset(v, 0, 12 * sizeof(double));
        v[pc[rank + c]] = 1.0;
        for (k = rank - 1; k >= 0; k--) {
            double s = 0.0, piv = M[12 * pr[k] + pc[k]];
            for (r = k + 1; r < 12; r++) s += M[12 * pr[k] + pc[r]] * v[pc[r]];
            v[pc[k]] = piv != 0.0 ? -s / piv : 0.0;
        }
    }
    return dim;
}

/* A two-dimensional null space (two solutions share the hidden angle: a double root) split into the two
 * monomial vectors v1 + t v2 (rank-one structure x4^i x5^j: u_a u_c = u_b^2 along x4 or x5, a quadratic in t),
 * returned in v1 and v2. */
static void split_pair(double *v1, double *v2)
{
    int k;
    {
        double bestw = -1.0, A = 0.0, B = 0.0, C = 0.0, n1 = 0.0, n2 = 0.0, disc, t1, t2, u[12];
        int i, j, d;
        for (k = 0; k < 12; k++) { n1 += v1[k] * v1[k]; n2 += v2[k] * v2[k]; }
        n1 = sqrt(n1); n2 = sqrt(n2);
        for (k = 0; k < 12; k++) { v1[k] /= n1; v2[k] /= n2; }
        for (d = 0; d < 2; d++)              /* along x4 (step 3, i <= 1) or x5 (step 1, j == 0) */
            for (i = 0; i < 12; i++) {
                int st = d == 0 ? 3 : 1, a0 = i, b0 = i + st, c0 = i + 2 * st;
                double Aa, Bb, Cc, wgt;
                if (d == 0 && i / 3 > 1) continue;
                if (d == 1 && i % 3 != 0) continue;
                Aa = v2[a0] * v2[c0] - v2[b0] * v2[b0];
                Bb = v1[a0] * v2[c0] + v2[a0] * v1[c0] - 2.0 * v1[b0] * v2[b0];
                Cc = v1[a0] * v1[c0] - v1[b0] * v1[b0];
                wgt = fabs(Aa) + fabs(Bb) + fabs(Cc);
                if (wgt > bestw) { bestw = wgt; A = Aa; B = Bb; C = Cc; }
            }
        (void)j;
        disc = B * B - 4.0 * A * C;
        if (disc < 0.0) disc = 0.0;        /* (nearly) equal: the two solutions coincide */
        if (fabs(A) > 1e-12 * (fabs(B) + fabs(C))) {
            double qq = -0.5 * (B + (B >= 0 ? sqrt(disc) : -sqrt(disc)));
            t1 = qq / A;
            t2 = qq != 0.0 ? C / qq : t1;
            for (k = 0; k < 12; k++) { u[k] = v1[k] + t1 * v2[k]; v2[k] = v1[k] + t2 * v2[k]; v1[k] = u[k]; }
        } else {                           /* one root at t = infinity: v2 itself */
            t1 = fabs(B) > 0.0 ? -C / B : 0.0;
            for (k = 0; k < 12; k++) v1[k] = v1[k] + t1 * v2[k];
        }
    }
}

/* w[9] (w[8] = 1) with U w = 0, U (rows m[0..7], upper triangular on columns 0-7) from M9's first 8 pivots */
static void null_back(double *const *m, double *w)
{
    int j, k;
    w[8] = 1.0;
    for (k = 7; k >= 0; k--) {
        double t = 0.0;
        for (j = k + 1; j < 9; j++) t += m[k][j] * w[j];
        w[k] = -t / m[k][k];
    }
}

/* The null vector w[9] (w[8] = 1) of M9 (reduce_n) by partial pivoting over row pointers (M9 kept), when each of
 * its first 8 pivots is at least 1e-4 of the largest |N| entry amax: the first 8 columns are then clearly
 * independent, the null space one-dimensional (complete pivoting, the rank-revealing path, would not find an 8th
 * pivot below dim2 amax, dim2 <= 1e-5). Returns 0 (w unset) otherwise. */
static int null_partial(const double *M9, double amax, double *w)
{
    double M[9 * RW], *m[1][9], det = 1.0, pmin = HUGE_VAL, pmax = 0.0, floor = 1e-4 * amax;
    int r, ok = 1;
    memcpy(M, M9, sizeof M);
    for (r = 0; r < 9; r++) m[0][r] = M + RW * r;
    m9_lu(m, 1, 8, &floor, &det, &pmin, &pmax, &ok);
    if (ok) null_back(m[0], w);
    return ok;
}

/* Null vectors of N(theta): 1 (v1, the monomial vector) or 2 (two solutions share the hidden angle: a double
 * root; split by split_pair) when the 11th complete pivot is below dim2 times the largest |N| entry. On M9
 * (reduce_n) unless X is near rank deficient there (its partial pivots then amplify rounding): on N itself. */
static int null_vectors(work_t *W, double c, double s, double *v1, double *v2, double dim2)
{
    double U[3 * RW], M[9 * RW], amax;
    int pc[9], k, r, j, dim = 1, rank;
    if (!(reduce_n(W, c, s, U, M, &amax) > 1e-6)) {
        build_n(W, c, s, W->M);
        dim = null_space12(W->M, v1, v2, dim2);
    } else if (dim2 < 1e-5 && null_partial(M, amax, v1 + 3)) {
        for (k = 2; k >= 0; k--) {      /* U1 v[0..2] = -W v[3..8] */
            double t = 0.0;
            for (r = k + 1; r < 9; r++) t += U[RW * k + r] * v1[r];
            v1[k] = -t / U[(RW + 1) * k];
        }
    } else {
        for (k = 0; k < 9; k++) pc[k] = k;
        for (k = 0; k < 8; k++) {       /* complete pivoting, physical swaps; pc: the column order */
            int br = k, bc = k;
            double best = -1.0;
            for (r = k; r < 9; r++)
                for (j = k; j < 9; j++)
                    if (fabs(M[RW * r + j]) > best) { best = fabs(M[RW * r + j]); br = r; bc = j; }
            if (br != k)
                for (j = 0; j < 9; j++) {
                    double t = M[RW * k + j];
                    M[RW * k + j] = M[RW * br + j];
                    M[RW * br + j] = t;
                }
            if (bc != k) {
                int t = pc[k]; pc[k] = pc[bc]; pc[bc] = t;
                for (r = 0; r < 9; r++) {
                    double u = M[RW * r + k];
                    M[RW * r + k] = M[RW * r + bc];
                    M[RW * r + bc] = u;
                }
            }
            if (k == 7 && best < dim2 * amax) { dim = 2; break; }
            if (!(best > 0.0)) break;
            for (r = k + 1; r < 9; r++) {
                double f = M[RW * r + k] / M[RW * k + k];
                if (f != 0.0)
                    for (j = k; j < 9; j++) M[RW * r + j] -= f * M[RW * k + j];
            }
        }
        rank = 9 - dim;
        for (j = 0; j < dim; j++) {
            double *v = j == 0 ? v1 : v2, w[9];
            memset(w, 0, sizeof w);
            w[rank + j] = 1.0;
            for (k = rank - 1; k >= 0; k--) {
                double t = 0.0, piv = M[RW * k + k];
                for (r = k + 1; r < 9; r++) t += M[RW * k + r] * w[r];
                w[k] = piv != 0.0 ? -t / piv : 0.0;
            }
            for (k = 0; k < 9; k++) v[3 + pc[k]] = w[k];
            for (k = 2; k >= 0; k--) {  /* U1 v[0..2] = -W v[3..8] */
                double t = 0.0;
                for (r = k + 1; r < 9; r++) t += U[RW * k + r] * v[r];
                v[k] = -t / U[(RW + 1) * k];
            }
        }
    }
    if (dim == 2) split_pair(v1, v2);
    return dim;
}

/* null_vectors' common path at nl (<= LANES) angles in lockstep: reduce_n and null_partial, no copies of M9. Lane
 * l's results go to index at[l]: ok[at[l]] when the path applies (X's pivots above 1e-6 of amax, M9's first 8 above
 * 1e-4 amax), v[at[l]] then the monomial vector, the same numbers as null_vectors' (dim2 < 1e-5); else
 * null_vectors itself. */
static void null_lanes(const work_t *W, int nl, const double *c, const double *s, const int *at, double (*v)[12],
                       int *ok_at)
{
    double A[LANES][6 * RW], Z0[LANES][3 * RW], U[LANES][3 * RW], *a[LANES][6], *m[LANES][9], amax[LANES],
        pmin[LANES], pmax[LANES], det[LANES], floor[LANES] = {0.0};
    int l, k, r, ok[LANES];
    for (l = 0; l < nl; l++) {
        pmin[l] = HUGE_VAL;
        pmax[l] = 0.0;
        ok[l] = 1;
    }
    eliminate_x(W, nl, c, s, A, a, amax, pmin, pmax, ok);
    for (l = 0; l < nl; l++) {
        ok[l] &= (amax[l] > 0.0 ? pmin[l] / amax[l] : 0.0) > 1e-6;   /* reduce_n's ratio */
        for (r = 0; r < 3; r++) memcpy(U[l] + RW * r, a[l][r], RW * sizeof(double));
        m9_rows(a[l], Z0[l], m[l]);
        floor[l] = 1e-4 * amax[l];
        pmin[l] = HUGE_VAL;
        pmax[l] = 0.0;
        det[l] = 1.0;
    }
    m9_lu(m, nl, 8, floor, det, pmin, pmax, ok);
    for (l = 0; l < nl; l++) {
        double *u = v[at[l]];
        ok_at[at[l]] = ok[l];
        if (!ok[l]) continue;
        null_back(m[l], u + 3);
        for (k = 2; k >= 0; k--) {      /* U1 v[0..2] = -W v[3..8] */
            double t = 0.0;
            for (r = k + 1; r < 9; r++) t += U[l][RW * k + r] * u[r];
            u[k] = -t / U[l][(RW + 1) * k];
        }
    }
}

/* 2 atan(num/den) from the monomial pair with the largest magnitude among `pairs`; *c, *s its cos and sin
 * (rational in num, den: no trigonometric calls) */
static double half_angle(const double *v, int di, double *c, double *s)
{
    /* the pairs (i, i + di): x4's (di = 3) i = 0..8, x5's (di = 1) i = 3 a + b, b <= 1: n / 2 * 3 + n % 2 */
    const int pairs = di == 3 ? 9 : 8;
    int n, best_i = 0;
    double best = -1.0;
    for (n = 0; n < pairs; n++) {      /* branch-free select: the comparison is data */
        const int i = di == 3 ? n : n / 2 * 3 + n % 2;
        const double m = fabs(v[i]) + fabs(v[i + di]);
        const int gt = m > best;
        best_i = gt ? i : best_i;
        best = gt ? m : best;
    }
    {
        double den = v[best_i], num = v[best_i + di], h;
        if (den < 0) { den = -den; num = -num; }
        h = den * den + num * num;
        if (h > 0.0 && isfinite(h)) {
            *c = (den - num) * (den + num) / h;
            *s = 2.0 * num * den / h;
        } else {
            double a = 2.0 * atan2(num, den);
            *c = cos(a);
            *s = sin(a);
        }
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
    mg_rotation_error(Rd, w);
    for (i = 0; i < 3; i++) e[3 + i] = w[i];
    *pe = sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]);
    *oe = sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
}

/* Partially pivoted LU of the 6 x 6 A (overwritten), solving A x = b in place (b may be NULL: the factorisation
 * only), as mg_lu_solve; returns the smallest |pivot| over the largest |A| entry, 0 when it is at most 1e-14
 * (rank deficient: b then partly eliminated) or A is not finite */
static double lu6(double *A, double *b)
{
    double scale = 0.0, pmin = HUGE_VAL, inv[6], m[4] = {0.0, 0.0, 0.0, 0.0};
    int i, j, k, finite = 1;
    for (i = 0; i < 36; i += 4)        /* four running maxima: four short chains, not one of 36 */
        for (j = 0; j < 4; j++) {
            const double v = fabs(A[i + j]);
            m[j] = v > m[j] ? v : m[j];
            finite &= isfinite(v);
        }
    scale = m[0] > m[1] ? m[0] : m[1];
    scale = m[2] > scale ? m[2] : scale;
    scale = m[3] > scale ? m[3] : scale;
    if (!(scale > 0.0) || !finite) return 0.0;
    for (k = 0; k < 6; k++) {
        int p = k;
        double a;
        a = fabs(A[7 * k]);
        for (i = k + 1; i < 6; i++) {   /* branch-free select: the comparison is data */
            const double v = fabs(A[6 * i + k]);
            const int gt = v > a;
            p = gt ? i : p;
            a = gt ? v : a;
        }
        if (!(a > 1e-14 * scale)) return 0.0;
        pmin = a < pmin ? a : pmin;
        for (j = k; j < 6; j++) {      /* swapped when p = k too: cheaper than a data-dependent branch */
            double t = A[6 * k + j];
            A[6 * k + j] = A[6 * p + j];
            A[6 * p + j] = t;
        }
        if (b) { double t = b[k]; b[k] = b[p]; b[p] = t; }
        inv[k] = 1.0 / A[7 * k];
        for (i = k + 1; i < 6; i++) {
            const double f = A[6 * i + k] * inv[k];
            for (j = k + 1; j < 6; j++) A[6 * i + j] -= f * A[6 * k + j];
            if (b) b[i] -= f * b[k];
        }
    }
    if (b) {
        for (i = 5; i >= 0; i--) {      /* times the pivots' reciprocals: no division in the chain */
            double t = b[i];
            for (j = i + 1; j < 6; j++) t -= A[6 * i + j] * b[j];
            b[i] = t * inv[i];
        }
        for (i = 0; i < 6; i++)
            if (!isfinite(b[i])) return 0.0;
    }
    return pmin / scale;
}

/* Newton on the full pose; returns 1 if the residuals reach tol; *singular set if J is singular within rounding
 * at the solution (the partially pivoted LU's smallest pivot below SINGULAR_PIVOT of the largest entry; not
 * re-factorised when the last step was below 1e-7 from a J whose pivots were above 1e-5 of it: J moved by ~1e-7 of
 * its size). SINGULAR_PIVOT: at poses bisected onto a singularity (det J = 0 along q2 or q3) the solution there
 * has a relative pivot of 4e-9 to 1e-7 (median; four arms), below 1e-6 on most; on 2000 random poses of each arm
 * no solution has one below 1e-6, and the median of the smallest is 2e-3 (Toz) to 0.2. *jratio (nullable): that
 * pivot ratio at the solution (the last step's LU where it is not re-factorised). */
#define SINGULAR_PIVOT 1e-6
/* (c, s) turned by e, |e| <= 0.5 (Taylor to e^14: within rounding), back onto the unit circle */
static void turn_cs(double *c, double *s, double e)
{
    double u = e * e, x, y, f;
    double se = e * (1 - u / 6 * (1 - u / 20 * (1 - u / 42 * (1 - u / 72 * (1 - u / 110 * (1 - u / 156))))));
    double ce = 1 - u / 2 * (1 - u / 12 * (1 - u / 30 * (1 - u / 56 * (1 - u / 90 * (1 - u / 132 * (1 - u / 182))))));
    x = *c * ce - *s * se;
    y = *s * ce + *c * se;
    f = 1.5 - 0.5 * (x * x + y * y);
    *c = x * f;
    *s = y * f;
}

/* FK and J at q, from cs (cos q[0..5], then sin q[0..5]) when given (and the robot has the kernel) */
static int fk_at(const mg_serial_ik_all_robot *robot, const double *q, const double *cs, double *T, double *J)
{
    if (cs) return robot->fk_pose_jacobian_cs(cs, cs + 6, T, J);
    return robot->fk_pose_jacobian(q, T, J);
}

static int polish(const mg_serial_ik_all_robot *robot, const double *Tt, double *q, double *cs, double tol,
                  double *pe, double *oe, int *singular, double *jratio)
{
    double T[16], J[36], A[36], e[6], bestq[6], bestcs[12], bestr = HUGE_VAL, ratio = 0.0, step = HUGE_VAL;
    int it, i, k, done = 0;
    *pe = *oe = HUGE_VAL;
    if (!robot->fk_pose_jacobian_cs) cs = NULL;
    for (it = 0; it < 12; it++) {
        if (fk_at(robot, q, cs, T, J) != 0) return 0;
        residual(Tt, T, e, pe, oe);
        if (*pe + *oe < bestr) {
            bestr = *pe + *oe;
            memcpy(bestq, q, sizeof bestq);
            if (cs) memcpy(bestcs, cs, sizeof bestcs);
        }
        if (*pe <= 0.1 * tol && *oe <= 0.1 * tol) { done = 1; break; }
        memcpy(A, J, sizeof A);
        ratio = lu6(A, e);
        if (!(ratio > 0.0)) {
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
        step = 0.0;
        for (i = 0; i < 6; i++) {
            if (!isfinite(e[i])) return 0;
            if (e[i] > 0.5) e[i] = 0.5;       /* steps of at most ~30 degrees per joint */
            if (e[i] < -0.5) e[i] = -0.5;
            q[i] += e[i];
            if (cs) turn_cs(cs + i, cs + 6 + i, e[i]);
            if (fabs(e[i]) > step) step = fabs(e[i]);
        }
    }
    if (!done) {            /* T, J, the residuals are those of q when the loop ended converged */
        if (fk_at(robot, q, cs, T, J) != 0) return 0;
        residual(Tt, T, e, pe, oe);
    }
    if (!(*pe + *oe <= bestr)) {
        memcpy(q, bestq, sizeof bestq);
        if (cs) memcpy(cs, bestcs, sizeof bestcs);
        if (fk_at(robot, q, cs, T, J) != 0) return 0;
        residual(Tt, T, e, pe, oe);
        done = 0;
    }
    if (!(done && it > 0 && ratio > 1e-5 && step < 1e-7)) {   /* rank test of J at the solution */
        memcpy(A, J, sizeof A);
        ratio = lu6(A, NULL);
        if (!(ratio >= SINGULAR_PIVOT)) *singular = 1;
    }
    if (jratio) *jratio = ratio;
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

/* q wrapped to (-pi, pi] (w), stored as the representative q + 2 pi k within the limits nearest 0 where one is */
static void store_solution(const mg_serial_ik_all_robot *robot, mg_serial_ik_all_solution *o, const double *w,
                           double pe, double oe)
{
    int i, ok = 1;
    for (i = 0; i < 6; i++) {
        double v = w[i];
        if (robot->lower && robot->upper) {
            const double lo = robot->lower[i], hi = robot->upper[i];
            int k, in = (v >= lo) & (v <= hi);
            double best = v;
            /* v itself when within (|v| <= pi: no other representative is nearer 0, the common case); else
             * v + 2 pi k, |k| <= 2, nearest 0 within (branch-free selects: the comparisons are data) */
            if (!in)
                for (k = -2; k <= 2; k++) {
                    const double c = v + 2.0 * MG_PI_ * k;
                    const int take = (c >= lo) & (c <= hi) & (!in | (fabs(c) < fabs(best)));
                    best = take ? c : best;
                    in |= take;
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

/* adds q unless it is already there (then keeps the smaller residual); returns its index, -1 when full */
static int add_solution(const mg_serial_ik_all_robot *robot, mg_serial_ik_all_result *res, const double *q,
                        double pe, double oe)
{
    int i, s;
    double w[6];
    for (i = 0; i < 6; i++) w[i] = wrap(q[i]);
    for (s = 0; s < res->count; s++) {
        for (i = 0; i < 6; i++) {   /* within 1e-7 modulo 2 pi: the stored q is w + 2 pi k, |k| <= 2 */
            double d = fabs(w[i] - res->solutions[s].q[i]);
            if (d >= 1e-7 && fabs(wrap(d)) >= 1e-7) break;
        }
        if (i == 6) {          /* the same solution (every joint within 1e-7): keep the smaller residual */
            if (pe + oe < res->solutions[s].position_error + res->solutions[s].orientation_error)
                store_solution(robot, &res->solutions[s], w, pe, oe);
            return s;
        }
    }
    if (res->count >= MG_SERIAL_IK_ALL_MAX) return -1;
    store_solution(robot, &res->solutions[res->count], w, pe, oe);
    return res->count++;
}

static void sort_by_seed(mg_serial_ik_all_result *res, const double *seed)
{
    double key[MG_SERIAL_IK_ALL_MAX];
    int a, b, i;
    for (a = 0; a < res->count; a++) {
        key[a] = 0.0;
        for (i = 0; i < 6; i++) {
            double t = wrap(res->solutions[a].q[i] - (seed ? seed[i] : 0.0));
            key[a] += t * t;
        }
    }
    {   /* insertion sort of the indices (stable: ties keep their order), then the solutions moved once */
        mg_serial_ik_all_solution sorted[MG_SERIAL_IK_ALL_MAX];
        int order[MG_SERIAL_IK_ALL_MAX];
        for (a = 0; a < res->count; a++) {
            const int o = a;
            for (b = a; b > 0 && key[o] < key[order[b - 1]]; b--) order[b] = order[b - 1];
            order[b] = o;
        }
        for (a = 0; a < res->count; a++) sorted[a] = res->solutions[order[a]];
        for (a = 0; a < res->count; a++) res->solutions[a] = sorted[a];
    }
}

/* scale each of the 6 eliminated equations to unit largest coefficient (det N changes by a constant) */
static void scale_rows(work_t *W)
{
    int r, k, t;
    for (r = 0; r < 6; r++) {
        double m[3] = {0.0, 0.0, 0.0}, big;
        for (k = 0; k < 9; k++)         /* three running maxima: short chains */
            for (t = 0; t < 3; t++) m[t] = fabs(W->S[t][RW * r + k]) > m[t] ? fabs(W->S[t][RW * r + k]) : m[t];
        big = m[0] > m[1] ? m[0] : m[1];
        big = m[2] > big ? m[2] : big;
        if (big > 0.0) {
            const double inv = 1.0 / big;
            for (t = 0; t < 3; t++)
                for (k = 0; k < 9; k++) W->S[t][RW * r + k] *= inv;
        }
    }
}

/* Ehrlich-Aberth starts for the nd roots from R's samples d[j] = R(z_j), z_j = e^(i pi (4j + 1) / (2n)) (D: R's
 * degree): R is self-inversive, so u_j = z_j^(-D/2) R(z_j) are real multiples of one phase, h_j. A sign change of h
 * between neighbours puts a start on the unit circle there (a real root), a local minimum of |h| without one a
 * pair at radii 1.1 and 1 / 1.1 (a complex pair near the circle); the rest alternate between radii 1.6 and 1 / 1.6.
 * All distinct. About a fifth fewer Aberth steps than Bini's starts on the Toz arm. */
static void circle_starts(const cx *d, int n, int D, int nd, cx *z, int *pair)
{
    double h[MAXSAMP], big = -1.0, step = 2.0 * MG_PI_ / n;
    cx u[MAXSAMP], e = cx_make(cos(-MG_PI_ * D / (4.0 * n)), sin(-MG_PI_ * D / (4.0 * n))), b, ref;
    int j, m = 0, rest, t;
    for (t = 0; pair && t < nd; t++) pair[t] = -1;
    b = cx_make(cos(-MG_PI_ * D / n), sin(-MG_PI_ * D / n));      /* z_(j+1)^(-D/2) / z_j^(-D/2) */
    ref = cx_make(1.0, 0.0);
    for (j = 0; j < n; j++) {
        double a;
        u[j] = cx_mul(d[j], e);
        e = cx_mul(e, b);
        a = cx_abs(u[j]);
        if (a > big) { big = a; ref = u[j]; }
    }
    for (j = 0; j < n; j++) h[j] = u[j].re * ref.re + u[j].im * ref.im;
    for (j = 0; j < n && m < nd; j++) {
        double a = h[j], c = h[(j + 1) % n];
        if (a == 0.0 || (a < 0.0) != (c < 0.0)) {
            double ang = MG_PI_ * (4 * j + 1) / (2.0 * n) + (a == 0.0 ? 0.0 : a / (a - c) * step);
            if (a != 0.0 && c == 0.0) continue;      /* counted at the next sample */
            z[m++] = cx_make(cos(ang), sin(ang));
        }
    }
    for (j = 0; j < n && m + 2 <= nd; j++) {
        double a = h[(j + n - 1) % n], c = h[j], f = h[(j + 1) % n];
        if (fabs(c) < fabs(a) && fabs(c) < fabs(f) && (a < 0.0) == (c < 0.0) && (c < 0.0) == (f < 0.0) && c != 0.0) {
            double ang = MG_PI_ * (4 * j + 1) / (2.0 * n), co = cos(ang), si = sin(ang);
            z[m++] = cx_make(1.1 * co, 1.1 * si);
            z[m++] = cx_make(co / 1.1, si / 1.1);
        }
    }
    rest = nd - m;
    if (pair) {     /* the rest in mirror pairs (r, 1 / r at one angle), iterated as such (roots.h) */
        for (t = 0; t + 1 < rest; t += 2) {
            double ang = 2.0 * MG_PI_ * t / rest + 0.4, co = cos(ang), si = sin(ang);
            pair[m] = m + 1;
            pair[m + 1] = m;
            z[m++] = cx_make(1.6 * co, 1.6 * si);
            z[m++] = cx_make(co / 1.6, si / 1.6);
        }
        if (m < nd) z[m++] = cx_make(cos(0.4 - 1.0), sin(0.4 - 1.0));
        return;
    }
    for (t = 0; t < rest; t++) {
        double ang = 2.0 * MG_PI_ * t / rest + 0.4, r = t % 2 ? 1.6 : 1.0 / 1.6;
        z[m++] = cx_make(r * cos(ang), r * sin(ang));
    }
}

/* Inclusion discs of the computed roots z[0..deg) of p = c[0..deg] (moduli cabs): every root of the exact
 * polynomial is within rho_i = deg |W_i| of some z_i, W_i = p(z_i) / (c_deg prod_{j != i} (z_i - z_j)) the
 * Weierstrass correction, and a connected component of m discs holds exactly m roots (Carstensen). |p(z_i)| is
 * bounded by the computed value plus Horner's error plus err sum |z_i|^k, err bounding each coefficient's error.
 * comp[i]: the component's smallest index. A cluster (a near-multiple root) gets large discs that merge, unlike
 * a first-order radius. */
static void inclusion_discs(const cx *c, const double *cabs, int deg, const cx *z, double err, double *rho,
                            int *comp)
{
    int i, j, k;
    for (i = 0; i < deg; i++) {
        cx p = c[deg];
        double az = cx_abs(z[i]), b = cabs[deg], g = 1.0, den2 = 1.0;
        for (k = deg - 1; k >= 0; k--) {
            p = cx_add(cx_mul(p, z[i]), c[k]);
            b = b * az + cabs[k];
            g = g * az + 1.0;
        }
        for (j = 0; j < deg; j++)      /* squared moduli: one square root */
            if (j != i) {
                double dr = z[i].re - z[j].re, di = z[i].im - z[j].im;
                den2 *= dr * dr + di * di;
            }
        rho[i] = den2 > 0.0 && isfinite(den2) ?
                 deg * (cx_abs(p) + 4.0 * deg * 2.220446049250313e-16 * b + err * g) / (cabs[deg] * sqrt(den2)) :
                 HUGE_VAL;
        if (!(rho[i] < HUGE_VAL)) rho[i] = HUGE_VAL;
        comp[i] = i;
    }
    for (i = 0; i < deg; i++)
        for (j = i + 1; j < deg; j++) {
            double dr = z[i].re - z[j].re, di = z[i].im - z[j].im, r = rho[i] + rho[j];
            if (comp[i] != comp[j] && dr * dr + di * di <= r * r) {
                int from = comp[i] > comp[j] ? comp[i] : comp[j], to = comp[i] + comp[j] - from;
                for (k = 0; k < deg; k++)
                    if (comp[k] == from) comp[k] = to;
            }
        }
}

/* A bound on each coefficient's error from the samples d[n]: |det| times rounding over each LU's pivot ratio (the
 * determinant's relative condition), through the DFT */
static double sample_error(const cx *d, const double *ratios, int n)
{
    double err = 0.0;
    int j;
    for (j = 0; j < n; j++) err += cx_abs(d[j]) / (ratios[j] > 1e-300 ? ratios[j] : 1e-300);
    return err * 64.0 * 2.220446049250313e-16 / n;
}

/* The real roots of R (degree D even, self-inversive: c_l = e^(2 i psi) conj(c_(D-l))) alone, the complex ones not
 * computed: h(theta) = Re(e^(-i psi) e^(-i D theta / 2) R(e^(i theta))) is a real trigonometric polynomial of degree
 * K = D / 2 (an error in psi only scales it, by cos(dpsi)), and mg_roots_trig_real certifies its real zeros against
 * its coefficients' error. From R's n = D + 1 samples d[j] at theta_j = pi (4j + 1) / (2n) (twiddles tw: e^(i pi m /
 * (2n))): u_j = e^(-i K theta_j) d[j] = e^(i psi) h(theta_j), so e^(2 i psi) is the phase of sum u_j^2, and h's
 * coefficients are the real DFT of h_j = Re(e^(-i psi) u_j) (exact: 2K < n), no complex coefficients needed. Each
 * a_k, b_k is off by at most 2 err (err: sample_error per R coefficient; or the measured departure from
 * self-inversion, the imaginary parts Im(e^(-i psi) u_j) through the same DFT, where larger), times 10 for margin.
 * (Against R recomputed from samples in long double, the actual coefficient error was at most 0.053 err on 5203
 * Toz splits, median ~1e-2.) W->roots: e^(i theta) of each; rho[i]: its error bound (rad). Returns the number of
 * real roots, or -1 when they cannot be certified simple and isolated (a near-multiple root, a complex pair near the
 * circle): then every root, by Aberth, and the inclusion discs. */
static int circle_real_roots(work_t *W, const cx *d, const cx *tw, int n, int D, double err, double *rho)
{
    double a[MAXDEG / 2 + 1], b[MAXDEG / 2 + 1], h[MAXSAMP], g[MAXSAMP], cs[2 * MAXDEG], asym = 0.0, pr = 0.0,
        pi = 0.0, pa, cp, sp;
    cx u[MAXSAMP];
    int K = D / 2, k, j, count;
    if (D % 2 != 0 || D < 2 || K > MG_ROOTS_TRIG_MAX_K || n != D + 1) return -1;
    for (j = 0; j < n; j++) {          /* u_j, and sum u_j^2: of phase e^(2 i psi) */
        const cx e = tw[(K * (4 * j + 1)) % (4 * n)];
        u[j] = cx_mul(d[j], cx_make(e.re, -e.im));
        pr += u[j].re * u[j].re - u[j].im * u[j].im;
        pi += 2.0 * u[j].re * u[j].im;
    }
    pa = hypot(pr, pi);
    if (!(pa > 0.0) || !isfinite(pa)) return -1;
    pr /= pa;
    pi /= pa;
    if (pr > -0.5) { cp = sqrt(0.5 * (1.0 + pr)); sp = pi / (2.0 * cp); }   /* e^(i psi): half the angle */
    else { sp = sqrt(0.5 * (1.0 - pr)); cp = pi / (2.0 * sp); }
    for (j = 0; j < n; j++) {          /* e^(-i psi) u_j = h_j + i g_j */
        h[j] = cp * u[j].re + sp * u[j].im;
        g[j] = cp * u[j].im - sp * u[j].re;
    }
    for (k = 0; k <= K; k++) {         /* a_k, b_k = (2 / n) sum h_j (cos, sin) k theta_j; a_0 with 1 / n */
        double ac = 0.0, as = 0.0, gc = 0.0, gs = 0.0;
        int at = k % (4 * n);          /* k (4j + 1) mod 4n, stepped by 4k */
        const int step = (4 * k) % (4 * n);
        for (j = 0; j < n; j++) {
            ac += h[j] * tw[at].re;
            as += h[j] * tw[at].im;
            gc += g[j] * tw[at].re;
            gs += g[j] * tw[at].im;
            at += step;
            if (at >= 4 * n) at -= 4 * n;
        }
        a[k] = (k == 0 ? 1.0 : 2.0) * ac / n;
        b[k] = 2.0 * as / n;
        asym += (k == 0 ? 1.0 : 2.0) * (fabs(gc) + (k == 0 ? 0.0 : fabs(gs))) / n;
    }
    if (asym > err) err = asym;
    if (mg_roots_trig_real(K, a, b, 20.0 * err, W->trig, cs, rho, &count) != MG_OK) return -1;
    for (k = 0; k < count; k++) W->roots[k] = cx_make(cs[2 * k], cs[2 * k + 1]);
    return count;
}

/* atan2(y, x), and its cos and sin as x and y over their length (no trigonometric calls); 0 and (1, 0) when that
 * length is 0 or not finite (x, y here are monomials of unit vectors: no overflow to guard against, as hypot does) */
static double angle_cs(double x, double y, double *c, double *s)
{
    double h = sqrt(x * x + y * y);
    if (!(h > 0.0) || !isfinite(h)) {
        *c = 1.0;
        *s = 0.0;
        return 0.0;
    }
    *c = x / h;
    *s = y / h;
    return atan2(y, x);
}

/* R's coefficients W->coef[0..D] from its n samples d (c_l = (1/n) sum_k R(z_k) z_k^(-l), z_k^(-l) = tw[l (4k + 1)
 * mod 4n]^*, the index stepped by 4l), their moduli cabs; returns the largest modulus. For Aberth only: the real
 * roots alone need h's (circle_real_roots). */
static double r_coefficients(work_t *W, const cx *d, const cx *tw, int n, int D, double *cabs)
{
    double big = 0.0;
    int j, k;
    for (j = 0; j <= D; j++) {
        cx acc = cx_make(0.0, 0.0);
        int at = j % (4 * n);
        const int step = (4 * j) % (4 * n);
        for (k = 0; k < n; k++) {
            cx e = tw[at];
            acc = cx_add(acc, cx_mul(d[k], cx_make(e.re, -e.im)));
            at += step;
            if (at >= 4 * n) at -= 4 * n;
        }
        W->coef[j] = cx_scale(acc, 1.0 / n);
        cabs[j] = cx_abs(W->coef[j]);
        if (cabs[j] > big) big = cabs[j];
    }
    return big;
}

/* Every solution one split gives (coefficients / last_joint of that split), added to result (de-duplicated);
 * flags |= MG_IK_ALL_*; *hard = 1 when the pose is ill-conditioned for this split: a root cluster near the
 * unit circle (a real root may be computed off it, or a null vector be a mixture of several solutions'). */
static int solve_split(const mg_serial_ik_all_robot *robot, mg_ik6r_coefficients_fn coefficients,
                       mg_ik6r_last_joint_fn last_joint, mg_ik6r_last_joint_cs_fn last_joint_cs, const double *T,
                       double tol, work_t *W, mg_serial_ik_all_result *result, int *flags, int *hard, int *degree)
{
    double w[9];
    const int use_cs = robot->fk_pose_jacobian_cs && last_joint_cs;
    int jn[6], sg[6], D, kk, mm, drop, i, r, n, nroots = 0, mask[MAXDEG];
    int comp[MAXDEG], csize[MAXDEG], ctouch[MAXDEG], coff[MAXDEG], found[MAXDEG];
    double rho[MAXDEG], atol[MAXDEG], rc[MAXDEG], rs[MAXDEG], nvec[MAXDEG][12], rinv[4];
    int on[MAXDEG], clustered[MAXDEG], nok[MAXDEG];
    pose_parameters(T, w);
    if (coefficients(w, W->P, W->Q, W->layout) != 0) return MG_E_EVALUATION;
    for (i = 0; i < 6; i++) {
        jn[i] = (int)W->layout[i];
        sg[i] = W->layout[6 + i] < 0 ? -1 : 1;
        if (jn[i] < 0 || jn[i] > 5) return MG_E_EVALUATION;
    }
    D = (int)W->layout[12];
    kk = (int)W->layout[13];
    mm = (int)W->layout[14];
    if (D < 1 || D > MAXDEG || kk < 0 || kk > 12 || mm < 0 || D + 2 * kk + mm > MAXDEG) return MG_E_EVALUATION;
    drop = MAXDEG - D - 2 * kk - mm;   /* spurious roots at x = infinity (hidden angle pi) */
    *degree = D;
    householder(W);
    for (r = 4; r < 8; r++)             /* R's pivots for J1, J2 (0 where zero: X2 then 0 there) */
        rinv[r - 4] = W->QP[(QW + 1) * r] != 0.0 ? 1.0 / W->QP[(QW + 1) * r] : 0.0;
    /* S_t = rows 8..13 of H^T P_t times the half-angle map HALF (25 of its 81 entries are nonzero) */
    for (r = 0; r < 6; r++) {
        int t;
        for (t = 0; t < 3; t++) {
            half_map(W->QP + QW * (8 + r) + 8 + 9 * t, W->S[t] + RW * r);
            W->S[t][RW * r + 9] = 0.0;
        }
    }
    scale_rows(W);
    /* P(z) = z^(12-k) det N(theta), z = e^(i theta): a polynomial of degree 24 - 2k with the spurious roots
     * z = 1 (m: x^m, hidden angle 0) and z = -1 (drop: x at infinity, angle pi); R = P / ((z-1)^m (z+1)^drop)
     * has degree D, its roots on the unit circle are the real solutions. Samples at real angles: real LU.
     * n = D + 1 samples, sample j at angle pi (4j + 1) / (2n): never 0 or pi (4j + 1 is odd), where R's
     * divisors vanish; they and the DFT's twiddles are all multiples of pi / (2n): one table. */
    n = D + 1;
    {
        cx d[MAXSAMP], tw[4 * MAXSAMP];
        double big, hada = 0.0, cabs[MAXDEG + 1], ratios[MAXSAMP];
        int j, lo, hi;
        for (j = 0; 2 * j <= n; j++) {  /* e^(i pi j / (2n)): an eighth by sincos, the rest by symmetry */
            tw[j] = cx_make(cos(MG_PI_ * j / (2 * n)), sin(MG_PI_ * j / (2 * n)));
            tw[n - j] = cx_make(tw[j].im, tw[j].re);
        }
        for (j = 0; j < n; j++) {
            tw[n + j] = cx_make(-tw[j].im, tw[j].re);
            tw[2 * n + j] = cx_make(-tw[j].re, -tw[j].im);
            tw[3 * n + j] = cx_make(tw[j].im, -tw[j].re);
        }
        for (j = 0; j < n; j += LANES) {   /* LANES samples at a time */
            double c[LANES], s[LANES], det[LANES];
            const int nl = n - j < LANES ? n - j : LANES;
            int l;
            for (l = 0; l < nl; l++) {
                c[l] = tw[4 * (j + l) + 1].re;
                s[l] = tw[4 * (j + l) + 1].im;
            }
            det_n(W, nl, c, s, det, ratios + j);
            for (l = 0; l < nl; l++) {   /* R = z^(12 - k) det N / ((z - 1)^m (z + 1)^drop), z^(12 - k) from the table */
                const cx z = tw[4 * (j + l) + 1], zm1 = cx_make(z.re - 1.0, z.im), zp1 = cx_make(z.re + 1.0, z.im);
                const cx v = cx_mul(cx_pow(zm1, mm), cx_pow(zp1, drop));
                d[j + l] = cx_scale(cx_div(tw[((12 - kk) * (4 * (j + l) + 1)) % (4 * n)], v), det[l]);
                if (ratios[j + l] > hada) hada = ratios[j + l];
            }
        }
        /* a continuum of solutions makes N singular at every angle: the LU's smallest pivot relative to its
         * largest stays at rounding level on every sample */
        if (!(hada > 1e-11)) {
            *flags |= MG_IK_ALL_DEGENERATE;
        } else if (!robot->every_root &&
                   (nroots = circle_real_roots(W, d, tw, n, D, sample_error(d, ratios, n), rho)) >= 0) {
            result->certified++;
            for (i = 0; i < nroots; i++) {   /* each a simple root on the circle, certified isolated */
                comp[i] = i;
                csize[i] = 1;
                ctouch[i] = 1;
                coff[i] = 0;
                atol[i] = 1e-8 + 2.0 * rho[i];
            }
        } else {
            big = r_coefficients(W, d, tw, n, D, cabs);
            nroots = 0;
            lo = 0;
            hi = D;
            while (hi > 0 && cabs[hi] <= 1e-14 * big) hi--;
            while (lo < hi && cabs[lo] <= 1e-14 * big) lo++;
            if (hi > lo) {   /* Ehrlich-Aberth, the runtime's shared solver (roots.h) */
                mg_roots_report rep;
                double *zr = (double *)W->roots;
                int st;
                st = MG_E_NOT_CONVERGED;
                if (lo == 0 && hi == D) {   /* R self-inversive: the far starts' roots iterated as mirror pairs */
                    int pair[MAXDEG];
                    circle_starts(d, n, D, D, W->roots, pair);
                    st = mg_roots_poly_complex_rounding_mirror(D, (const double *)W->coef, pair, zr, 40, 1e-9,
                                                               mask, &rep);
                    /* a free root can stop (within rounding) at a root a pair holds: two iterates on one root,
                     * another root missed; or a near-multiple root. Either way: solved again without pairs */
                    for (i = 0; st == MG_OK && i < D; i++) {
                        double zr0 = W->roots[i].re, zi0 = W->roots[i].im, lim = 2e-12 * (1.0 + zr0 * zr0 + zi0 * zi0);
                        for (r = i + 1; r < D; r++) {
                            double dr = zr0 - W->roots[r].re, di = zi0 - W->roots[r].im;
                            if (dr * dr + di * di < lim) { st = MG_E_NOT_CONVERGED; break; }
                        }
                    }
                }
                if (st != MG_OK) {          /* not converged so (e.g. two real roots taken for a pair): without */
                    circle_starts(d, n, D, hi - lo, W->roots, NULL);
                    st = mg_roots_poly_complex_rounding_from(hi - lo, (const double *)(W->coef + lo), zr, 100,
                                                             1e-11, mask, &rep);
                }
                if (st != MG_OK)   /* not converged from these starts (a stall): Bini's */
                    st = mg_roots_poly_complex_rounding(hi - lo, (const double *)(W->coef + lo), zr, 100, 1e-11,
                                                        mask, &rep);
                if (st == MG_OK || st == MG_E_NOT_CONVERGED) nroots = hi - lo;
                else *flags |= MG_IK_ALL_DROPPED;
                if (nroots > 0) {   /* which roots may be real: the inclusion discs' components */
                    /* the coefficients' error: each sample's, |det| times rounding over the LU's pivot ratio (the
                     * determinant's relative condition), through the DFT, plus the coefficients dropped as zero */
                    double err = sample_error(d, ratios, n);
                    for (j = 0; j <= D; j++)
                        if ((j < lo || j > hi) && cabs[j] > err) err = cabs[j];
                    inclusion_discs(W->coef + lo, cabs + lo, nroots, W->roots, err, rho, comp);
                    for (i = 0; i < nroots; i++) { csize[i] = 0; ctouch[i] = 0; coff[i] = 0; }
                    for (i = 0; i < nroots; i++) {
                        double off = fabs(cx_abs(W->roots[i]) - 1.0);
                        if (!cx_finite(W->roots[i]) || !(rho[i] < HUGE_VAL)) { *hard = 1; continue; }
                        csize[comp[i]]++;
                        if (off <= rho[i]) ctouch[comp[i]] = 1;
                        if (off > 2e-3) coff[comp[i]] = 1;
                    }
                    for (i = 0; i < nroots; i++) {
                        /* a component across the circle holding a root not tried (off it by more than 2e-3), or
                         * three or more roots (a near-multiple root: the back-substitution cannot separate them) */
                        int c = comp[i], k;
                        if (ctouch[c] && (csize[c] >= 3 || coff[c])) *hard = 1;
                        for (atol[i] = 1e-8, k = 0; k < nroots; k++)
                            if (comp[k] == c) atol[i] += 2.0 * rho[k];
                    }
                }
            }
        }
    }
    {   /* each root on the circle: its (cos, sin), whether it lies in a cluster, and the null vectors of the
         * roots outside clusters, in groups of LANES or fewer, as even as can be (a lone lane waits on its chain) */
        int el[MAXDEG], ne = 0, g, groups, done;
        for (i = 0; i < nroots; i++) {
            const cx z = W->roots[i];
            int k;
            on[i] = cx_finite(z) && fabs(cx_abs(z) - 1.0) <= 2e-3;
            nok[i] = 0;
            if (!on[i]) continue;
            /* a cluster of roots about a near-real one is a multiple root (rounding splits a k-fold root by
             * ~eps^(1/k)): its solutions may merge in the back-substitution; say so */
            clustered[i] = 0;
            for (k = 0; k < nroots; k++) {
                double dr = W->roots[k].re - z.re, di = W->roots[k].im - z.im;
                if (k != i && dr * dr + di * di < 4e-6) clustered[i] = 1;
            }
            rc[i] = z.re / cx_abs(z);   /* cos and sin of arg z: no trigonometric calls */
            rs[i] = z.im / cx_abs(z);
            if (!clustered[i]) el[ne++] = i;
        }
        groups = (ne + LANES - 1) / LANES;
        for (g = 0, done = 0; g < groups; g++) {
            const int nl = ne / groups + (g < ne % groups);
            double c[LANES], s[LANES];
            int l;
            for (l = 0; l < nl; l++) {
                c[l] = rc[el[done + l]];
                s[l] = rs[el[done + l]];
            }
            null_lanes(W, nl, c, s, el + done, nvec, nok);
            done += nl;
        }
    }
    for (i = 0; i < nroots; i++) {
        cx z = W->roots[i];
        double v[12], v2[12], q[6], qcs[12], th[6], X1[9], X2[8], y[8], pe, oe, cs[2], c3, s3;
        int k, t, nv, vi, cluster;
        found[i] = 0;
        if (!on[i]) continue;
        result->real_roots++;
        cluster = clustered[i];
        th[2] = atan2(z.im, z.re);
        c3 = rc[i];
        s3 = rs[i];
        if (nok[i]) {
            memcpy(v, nvec[i], sizeof v);
            nv = 1;
        } else
            nv = null_vectors(W, c3, s3, v, v2, cluster ? 1e-3 : 1e-7);
        if (nv == 2) *flags |= MG_IK_ALL_REPEATED;   /* two or more solutions share this hidden angle */
        for (vi = 0; vi < nv; vi++) {
        const double *u = vi == 0 ? v : v2;
        int singular = 0;
        double s4, c4, s5, c5;
        th[3] = half_angle(u, 3, &c4, &s4);
        th[4] = half_angle(u, 1, &c5, &s5);
        X1[0] = s4 * s5; X1[1] = s4 * c5; X1[2] = c4 * s5; X1[3] = c4 * c5;
        X1[4] = s4; X1[5] = c4; X1[6] = s5; X1[7] = c5; X1[8] = 1.0;
        /* R X2 = y, rows 4-7 alone: J1, J2 need only X2[4..7] (s1, c1, s2, c2), which R's upper triangle
         * leaves free of rows 0-3 */
        for (r = 4; r < 8; r++) {
            double s = 0.0;
            for (k = 0; k < 9; k++)
                s += (W->QP[QW * r + 8 + k] + c3 * W->QP[QW * r + 17 + k] + s3 * W->QP[QW * r + 26 + k]) * X1[k];
            y[r] = s;
        }
        for (r = 7; r >= 4; r--) {
            double s = y[r];
            for (t = r + 1; t < 8; t++) s -= W->QP[QW * r + t] * X2[t];
            X2[r] = s * rinv[r - 4];
        }
        {   /* q and the joints' (cos, sin), consistent (a joint not finite: 0 and (1, 0)); the kernels take either */
            double pc[5], ps[5];
            th[0] = angle_cs(X2[5], X2[4], &pc[0], &ps[0]);
            th[1] = angle_cs(X2[7], X2[6], &pc[1], &ps[1]);
            pc[2] = c3; ps[2] = s3; pc[3] = c4; ps[3] = s4; pc[4] = c5; ps[4] = s5;
            for (k = 0; k < 6; k++) { q[k] = 0.0; qcs[k] = 1.0; qcs[6 + k] = 0.0; }
            for (k = 0; k < 5; k++)
                if (isfinite(th[k]) && isfinite(pc[k]) && isfinite(ps[k])) {
                    q[jn[k]] = sg[k] * th[k];
                    qcs[jn[k]] = pc[k];
                    qcs[6 + jn[k]] = sg[k] * ps[k];
                }
            if ((use_cs ? last_joint_cs(qcs, qcs + 6, T, cs) : last_joint(q, T, cs)) != 0) continue;
            q[jn[5]] = angle_cs(cs[0], cs[1], &qcs[jn[5]], &qcs[6 + jn[5]]);
        }
        if (polish(robot, T, q, use_cs ? qcs : NULL, tol, &pe, &oe, &singular, NULL)) {
            int at;
            if (singular) *flags |= MG_IK_ALL_SINGULAR;
            at = add_solution(robot, result, q, pe, oe);
            /* a solution of this component's roots: its hidden angle within their discs */
            if (at >= 0 && fabs(wrap(sg[2] * q[jn[2]] - th[2])) <= atol[i]) found[i] |= 1 << at;
        }
        }
    }
    /* a component across the circle with m roots, all tried, holds real roots (by the symmetry z -> 1/conj(z) a
     * lone root in it is real; a pair: two real solutions sharing nearly the angle, or a complex pair): fine when
     * m distinct solutions came from it, else some may be lost (a root that did not polish: dropped) */
    for (i = 0; i < nroots; i++) {
        int c = comp[i], k, all = 0, bits = 0;
        if (!cx_finite(W->roots[i]) || !ctouch[c] || coff[c] || csize[c] > 2 || c != i) continue;
        for (k = 0; k < nroots; k++)
            if (comp[k] == c) all |= found[k];
        for (; all; all &= all - 1) bits++;
        if (bits < csize[c]) *flags |= MG_IK_ALL_DROPPED;
    }
    if (*flags & MG_IK_ALL_DROPPED) *hard = 1;
    if (!*hard) *flags &= ~MG_IK_ALL_REPEATED;   /* every pair resolved: not a hard pose */
    return MG_OK;
}

/* The first split, then while the pose is hard or degenerate on every split solved so far the fallback splits
 * (other hidden joints) in turn, their solutions joining result; a fallback that solves the pose without trouble
 * clears the flags. Returns MG_OK or MG_E_EVALUATION; *flags: MG_IK_ALL_* of the set. */
static int solve_splits(const mg_serial_ik_all_robot *robot, const double *T, double tol, work_t *W,
                        mg_serial_ik_all_result *result, int *flags)
{
    int i, hard = 0, degree = 0;
    *flags = 0;
    if (solve_split(robot, robot->coefficients, robot->last_joint, robot->last_joint_cs, T, tol, W, result, flags,
                    &hard, &degree)
        != MG_OK)
        return MG_E_EVALUATION;
    result->degree = degree;
    for (i = 0; (hard || (*flags & MG_IK_ALL_DEGENERATE)) && i < robot->n_alt; i++) {
        /* a split singular at every angle (degenerate) may be a property of the split at this pose, not a
         * continuum (no other split is then): the next one is tried as for a hard pose */
        int flags2 = 0, degree2 = 0;
        hard = 0;
        if (solve_split(robot, robot->coefficients_alt[i], robot->last_joint_alt[i], robot->last_joint_cs_alt[i], T,
                        tol, W, result, &flags2, &hard, &degree2) != MG_OK) {
            hard = 1;
            continue;
        }
        if (!(flags2 & MG_IK_ALL_DEGENERATE)) {
            if (!hard) *flags &= ~(MG_IK_ALL_REPEATED | MG_IK_ALL_DROPPED);
            *flags &= ~MG_IK_ALL_DEGENERATE;
        } else if (!(*flags & MG_IK_ALL_DEGENERATE)) {
            flags2 &= ~MG_IK_ALL_DEGENERATE;    /* an earlier split did solve the pose: its solutions stand, */
            hard = 1;                           /* as hard as they were */
        }
        *flags |= flags2;
        result->fallback = i + 1;
    }
    /* still hard after every fallback (or with none): a near-multiple root whose solutions may be incomplete */
    if (hard && !(*flags & MG_IK_ALL_DEGENERATE)) *flags |= MG_IK_ALL_REPEATED;
    return MG_OK;
}

/* smallest |pivot| of J's partially pivoted LU at q over its largest entry (0: rank deficient or not evaluable) */
static double jacobian_ratio(const mg_serial_ik_all_robot *robot, const double *q)
{
    double T[16], J[36];
    if (robot->fk_pose_jacobian(q, T, J) != 0) return 0.0;
    return lu6(J, NULL);
}

/* The solutions of T turned by `angle` about the unit vector u of the tool frame (Tp = T Rot(u, angle)), polished
 * onto T and added to result (*flags amended by the turned pose's hard-pose flags). Returns -1 when the turned pose
 * is degenerate too or not solvable, else the number of its solutions. *reached: a bit per solution of result a
 * solution of the turned pose polished to; *clean: the turned pose was not hard and each of its solutions polished
 * to a distinct non-singular solution of T; *continuum: one polished to a point where the Jacobian's relative
 * pivot is below 1e-6 (a continuum, or a singular solution). */
static int turn_once(const mg_serial_ik_all_robot *robot, const double *T, double tol, work_t *W,
                     mg_serial_ik_all_result *result, int *flags, const double *u, double angle, unsigned *reached,
                     int *clean, int *continuum)
{
    mg_serial_ik_all_result pr;
    double c = cos(angle), s = sin(angle), v = 1.0 - c, Rp[9], Tp[16];
    int i, k, f2 = 0;
    Rp[0] = c + v * u[0] * u[0];        Rp[1] = v * u[0] * u[1] - s * u[2]; Rp[2] = v * u[0] * u[2] + s * u[1];
    Rp[3] = v * u[0] * u[1] + s * u[2]; Rp[4] = c + v * u[1] * u[1];        Rp[5] = v * u[1] * u[2] - s * u[0];
    Rp[6] = v * u[0] * u[2] - s * u[1]; Rp[7] = v * u[1] * u[2] + s * u[0]; Rp[8] = c + v * u[2] * u[2];
    for (i = 0; i < 3; i++) {           /* Tp = T Rot(u, angle): the tool frame turned */
        for (k = 0; k < 3; k++)
            Tp[4 * i + k] = T[4 * i] * Rp[k] + T[4 * i + 1] * Rp[3 + k] + T[4 * i + 2] * Rp[6 + k];
        Tp[4 * i + 3] = T[4 * i + 3];
    }
    Tp[12] = Tp[13] = Tp[14] = 0.0;
    Tp[15] = 1.0;
    *reached = 0;
    *clean = 0;
    memset(&pr, 0, sizeof pr);
    if (solve_splits(robot, Tp, tol, W, &pr, &f2) != MG_OK || (f2 & MG_IK_ALL_DEGENERATE)) return -1;
    *clean = !(f2 & (MG_IK_ALL_REPEATED | MG_IK_ALL_DROPPED));
    *flags = (*flags & ~MG_IK_ALL_DEGENERATE) | (f2 & (MG_IK_ALL_REPEATED | MG_IK_ALL_DROPPED));
    if (result->real_roots == 0) result->real_roots = pr.real_roots;
    if (pr.fallback > result->fallback) result->fallback = pr.fallback;
    result->certified += pr.certified;
    for (k = 0; k < pr.count; k++) {
        double q[6], pe, oe, jr;
        int singular = 0, at;
        memcpy(q, pr.solutions[k].q, sizeof q);
        if (!polish(robot, T, q, NULL, tol, &pe, &oe, &singular, &jr)) {
            *flags |= MG_IK_ALL_DROPPED;
            *clean = 0;
            continue;
        }
        if (singular) *flags |= MG_IK_ALL_SINGULAR;
        if (!(jr >= 1e-6)) {           /* J's relative pivot at the solution (polish) */
            *continuum = 1;
            *clean = 0;
        }
        at = add_solution(robot, result, q, pe, oe);
        if (at < 0 || (*reached >> at) & 1u || singular) *clean = 0;   /* full, two onto one, or singular */
        if (at >= 0) *reached |= 1u << at;
    }
    return pr.count;
}

/* The solutions of the pose turned slightly (by PERTURB rad about the first of two fixed generic axes in the tool
 * frame whose pose is not degenerate too), polished onto T and added to result (*flags amended: its hard-pose
 * flags, MG_IK_ALL_DEGENERATE cleared). For a pose degenerate on every split (det M = 0 at every angle): that is
 * a continuum of solutions, or a property of the formulation at this pose (e.g. every split's M is singular when
 * the tool's z axis is parallel to the base's, although such a pose has finitely many solutions). The turned pose
 * is regular in either case: its solutions, polished, are T's (isolated solutions move by O(PERTURB)), or points
 * of the continuum, where the Jacobian is rank deficient (relative pivot below 1e-6: Newton stops ~1e-10 off the
 * continuum). Also for a pose still hard on every split (its multiple root split by the turn): then (both) the
 * pose is turned both ways, by +PERTURB and -PERTURB about the same axis, and *explained is set when the two
 * turned poses were not hard, have as many solutions, and each polished onto the same solutions of T, all of
 * them, distinct and non-singular (T's own included): a pair of T's solutions about to merge (a fold within
 * PERTURB) would be real on one side and complex on the other, or polish onto one. Returns -1 when no turned pose
 * could be solved either (nothing tells a continuum from none), 1 when a solution is on a continuum, else 0. */
#define PERTURB 1e-3
static int turned_pose(const mg_serial_ik_all_robot *robot, const double *T, double tol, work_t *W,
                       mg_serial_ik_all_result *result, int *flags, int both, int *explained)
{
    static const double axes[2][3] = {{0.48, 0.6, 0.64}, {-0.64, 0.36, 0.68}};   /* unit vectors */
    int a, continuum = 0;
    *explained = 0;
    for (a = 0; a < 2; a++) {
        unsigned r1, r2;
        int c1, c2, n1, n2;
        if ((n1 = turn_once(robot, T, tol, W, result, flags, axes[a], PERTURB, &r1, &c1, &continuum)) < 0) continue;
        if (both && c1) {       /* the other way round, unless the first already cannot explain the set */
            n2 = turn_once(robot, T, tol, W, result, flags, axes[a], -PERTURB, &r2, &c2, &continuum);
            *explained = n2 == n1 && c2 && r1 == r2 && r1 == (1u << result->count) - 1u;
        }
        return continuum;
    }
    return -1;
}

/* At (or within rounding of) a singular configuration one solution can polish to two points up to ~1e-4 apart (Newton
 * is slow along J's near-null direction), which the de-duplication (1e-7) keeps apart: a count one too high. At
 * poses bisected onto det J = 0 (along q2 or q3; four arms, 315 poses) such pairs were 1e-7 to 1.2e-4 apart, the
 * smaller relative LU pivot of J at them up to 1.1e-5, and FK at their midpoint met the pose to 4e-10 (orientation;
 * 2e-11 in position): one solution. Within 1e-9 of a fold (PUMA 560) two polished points 1e-6 apart, midpoint
 * within 1.2e-11, beside genuine pairs 1.7e-4 apart whose midpoint is 8e-10 off. A pair of distinct solutions as
 * close is near a fold (a random Toz pose: 1.7e-4 apart, pivot 3e-6, midpoint 1.5e-7 off). So two solutions
 * closer than 2e-4 flag the pose MG_IK_ALL_SINGULAR, and are taken for one (the smaller residual kept) when FK at
 * their midpoint meets the pose to tol, or to 100 tol with J near singular at one of them (pivot below 3e-5). */
static void merge_singular_pairs(const mg_serial_ik_all_robot *robot, const double *T, double tol,
                                 mg_serial_ik_all_result *res, int *flags)
{
    int a, b, i;
    for (a = 0; a < res->count; a++)
        for (b = a + 1; b < res->count; b++) {
            const double *qa = res->solutions[a].q, *qb = res->solutions[b].q;
            double qm[6], Tm[16], Jm[36], e[6], pe, oe;
            for (i = 0; i < 6 && fabs(wrap(qa[i] - qb[i])) < 2e-4; i++) {}
            if (i < 6) continue;
            *flags |= MG_IK_ALL_SINGULAR;
            for (i = 0; i < 6; i++) qm[i] = qa[i] + 0.5 * wrap(qb[i] - qa[i]);
            if (robot->fk_pose_jacobian(qm, Tm, Jm) != 0) continue;
            residual(T, Tm, e, &pe, &oe);
            if (!(pe <= tol && oe <= tol) &&
                !(pe <= 100.0 * tol && oe <= 100.0 * tol &&
                  (jacobian_ratio(robot, qa) < 3e-5 || jacobian_ratio(robot, qb) < 3e-5)))
                continue;       /* two solutions near a fold */
            if (res->solutions[b].position_error + res->solutions[b].orientation_error <
                res->solutions[a].position_error + res->solutions[a].orientation_error)
                res->solutions[a] = res->solutions[b];
            for (i = b + 1; i < res->count; i++) res->solutions[i - 1] = res->solutions[i];
            res->count--;
            b = a;      /* the kept one against the rest again */
        }
}

int mg_serial_ik_all_solve(const mg_serial_ik_all_robot *robot, const double *T, const double *q_seed,
                           double *work, mg_serial_ik_all_result *result)
{
    work_t *W = (work_t *)work;
    double tol;
    int i, flags = 0;
    if (!result) return MG_E_ARGUMENT;
    memset(result, 0, sizeof *result);
    result->status = MG_E_ARGUMENT;
    if (!robot || !T || !work || !robot->coefficients || !robot->last_joint || !robot->fk_pose_jacobian ||
        (!robot->lower) != (!robot->upper) || robot->n_alt < 0 || robot->n_alt > MG_SERIAL_IK_ALL_MAX_ALT ||
        !rigid(T))
        return MG_E_ARGUMENT;
    for (i = 0; i < robot->n_alt; i++)
        if (!robot->coefficients_alt[i] || !robot->last_joint_alt[i]) return MG_E_ARGUMENT;
    if (q_seed)
        for (i = 0; i < 6; i++)
            if (!isfinite(q_seed[i])) return MG_E_ARGUMENT;
    tol = robot->tol > 0.0 && isfinite(robot->tol) ? robot->tol : 1e-10;
    if (robot->reach > 0.0 && isfinite(robot->reach) &&   /* T finite (rigid): overflow to inf is out of reach too */
        sqrt(T[3] * T[3] + T[7] * T[7] + T[11] * T[11]) > robot->reach) {
        result->status = MG_OK;             /* out of reach: no solution (the elimination is ill-conditioned
                                             * there: M's condition grows with the distance's fourth power) */
        return MG_OK;
    }
    result->status = MG_E_EVALUATION;
    if (solve_splits(robot, T, tol, W, result, &flags) != MG_OK) return MG_E_EVALUATION;
    if (flags & MG_IK_ALL_DEGENERATE) {
        int explained;
        if (turned_pose(robot, T, tol, W, result, &flags, 0, &explained) != 0) flags |= MG_IK_ALL_DEGENERATE;
    } else if (flags & MG_IK_ALL_REPEATED) {   /* more of the set; flagged unless both turns explain it */
        int explained;
        turned_pose(robot, T, tol, W, result, &flags, 1, &explained);
        if (explained) flags &= ~(MG_IK_ALL_REPEATED | MG_IK_ALL_DROPPED);
        else flags |= MG_IK_ALL_REPEATED;
    }
    if (flags & MG_IK_ALL_DEGENERATE) {
        /* a sample: Newton from the seed */
        double q[6], pe, oe;
        int singular = 0;
        for (i = 0; i < 6; i++) q[i] = q_seed ? q_seed[i] : 0.0;
        if (polish(robot, T, q, NULL, tol, &pe, &oe, &singular, NULL)) add_solution(robot, result, q, pe, oe);
        if (singular) flags |= MG_IK_ALL_SINGULAR;
    }
    merge_singular_pairs(robot, T, tol, result, &flags);
    result->flags |= flags;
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
