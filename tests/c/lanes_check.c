/* serial_ik_all.c's lanes (LANES angles eliminated in lockstep) held against one angle at a time: det_n's
 * determinants and pivot ratios, null_lanes' null vectors and its verdicts, bit for bit, for every group size
 * 1..LANES and every position in the group, on random eliminated equations S (one row made to vanish at one lane's
 * angle, so that its pivots fail the null vectors' floors there alone): the verdict against reduce_n and
 * null_partial (both verdicts must occur), the vector against null_vectors itself where null_lanes applies (the same
 * numbers). Also a zero pivot in one lane: that lane's determinant 0, the others untouched. Prints "ok" and exits 0,
 * or says which case differs. */
#include "serial_ik_all.c"

#include <stdio.h>

#include "rng.h"

static mg_rng rng;                /* the runtime's generator (rng.h), seeded in main */

static double uniform(void)     /* reproducible, in [-1, 1) */
{
    return 2.0 * mg_rng_uniform(&rng) - 1.0;
}

/* random S; row `weak` (< 6) made to vanish near the angle WEAK_ANGLE only: S0 = -(cos Sc + sin Ss) there */
#define WEAK_ANGLE 1.1
static void random_s(work_t *W, int weak)
{
    int t, r, k;
    for (t = 0; t < 3; t++)
        for (r = 0; r < 6; r++) {
            for (k = 0; k < 9; k++) W->S[t][RW * r + k] = uniform();
            W->S[t][RW * r + 9] = 0.0;
        }
    if (weak < 6)
        for (k = 0; k < 9; k++)
            W->S[0][RW * weak + k] = -(cos(WEAK_ANGLE) * W->S[1][RW * weak + k] +
                                       sin(WEAK_ANGLE) * W->S[2][RW * weak + k]) + 1e-12 * uniform();
}

static int same(const double *a, const double *b, int n)
{
    return memcmp(a, b, sizeof(double) * (size_t)n) == 0;
}

static int verdicts[2];          /* null_lanes' verdicts seen by check: not applied, applied */

static int check(work_t *W, const char *name)
{
    double c[LANES], s[LANES], det[LANES], ratio[LANES], v[MAXDEG][12];
    int nl, l, ok[MAXDEG], at[LANES];
    for (nl = 1; nl <= LANES; nl++) {
        const int weak_lane = (int)(mg_rng_next(&rng) % (unsigned)nl);
        for (l = 0; l < nl; l++) {      /* one lane (its place varying) near the weak row's angle */
            const double a = l == weak_lane ? WEAK_ANGLE + 1e-9 * uniform() : 3.0 * uniform();
            c[l] = cos(a);
            s[l] = sin(a);
            at[l] = 2 * l + 1;          /* scattered result slots */
        }
        det_n(W, nl, c, s, det, ratio);
        null_lanes(W, nl, c, s, at, v, ok);
        for (l = 0; l < nl; l++) {
            double d1, r1, v1[12], v2[12];
            det_n(W, 1, c + l, s + l, &d1, &r1);
            if (!same(&d1, det + l, 1) || !same(&r1, ratio + l, 1)) {
                printf("%s: det_n lane %d of %d: %.17g (ratio %.3g) against %.17g (ratio %.3g) alone\n", name, l, nl,
                       det[l], ratio[l], d1, r1);
                return 1;
            }
            {   /* the verdict: reduce_n's ratio above 1e-6 and null_partial's pivots above its floor */
                double U[3 * RW], M[9 * RW], amax, w[9];
                const int expect = reduce_n(W, c[l], s[l], U, M, &amax) > 1e-6 && null_partial(M, amax, w);
                if (expect != ok[at[l]]) {
                    printf("%s: null_lanes lane %d of %d says %d, reduce_n and null_partial %d\n", name, l, nl,
                           ok[at[l]], expect);
                    return 1;
                }
            }
            verdicts[ok[at[l]] != 0]++;
            if (ok[at[l]]) {   /* null_vectors' partial path: the same numbers */
                if (null_vectors(W, c[l], s[l], v1, v2, 1e-7) != 1 || !same(v1, v[at[l]], 12)) {
                    printf("%s: null_lanes lane %d of %d differs from null_vectors\n", name, l, nl);
                    return 1;
                }
            }
        }
    }
    return 0;
}

int main(void)
{
    static work_t W;
    double c[LANES], s[LANES], det[LANES], ratio[LANES], alone[LANES], r1;
    int rep, l, bad = 0;
    mg_rng_seed(&rng, 88172645463325252ULL, 0);
    for (rep = 0; rep < 200; rep++) {
        random_s(&W, rep % 7);          /* rows 0-5 weak in turn; 6: none */
        bad |= check(&W, rep % 7 < 6 ? "a weak row" : "random");
    }
    /* a zero pivot in lane 1: X's first column zero at that angle only (S0's column 0 cancels c Sc's there) */
    random_s(&W, 6);
    for (l = 0; l < LANES; l++) {
        const double a = 0.4 + 0.7 * l;
        c[l] = cos(a);
        s[l] = sin(a);
    }
    {
        int r;
        for (r = 0; r < 6; r++) {
            W.S[2][RW * r] = 0.0;
            W.S[0][RW * r] = -c[1] * W.S[1][RW * r];
        }
    }
    det_n(&W, LANES, c, s, det, ratio);
    for (l = 0; l < LANES; l++) det_n(&W, 1, c + l, s + l, alone + l, &r1);
    if (det[1] != 0.0 || ratio[1] != 0.0 || !same(det, alone, LANES)) {
        printf("zero pivot: lane 1 det %.3g ratio %.3g; lanes %.17g %.17g %.17g against alone %.17g %.17g %.17g\n",
               det[1], ratio[1], det[0], det[2], det[3], alone[0], alone[2], alone[3]);
        bad = 1;
    }
    if (!verdicts[0] || !verdicts[1]) {   /* both compared, or the verdict check proved nothing */
        printf("null_lanes' verdicts: %d applied, %d not: both must occur\n", verdicts[1], verdicts[0]);
        bad = 1;
    }
    if (bad) return 1;
    printf("ok\n");
    return 0;
}
