/* serial_ik_all.c's QR of Q applied to P (householder: block by block, or dense when a block has fewer rows than
 * columns), held against what any such QR must give: an orthogonal transform (the Gram matrix of [Q P]'s 35
 * columns kept), R upper triangular on rows 0-7, the 6 eliminated rows free of Q's columns. Q's zero patterns: the
 * Toz arm's (blocks 6 x 4, 4 x 2, 2 x 2 and two zero rows), a dense Q (one block), a zero column (the dense path),
 * the blocks' columns interleaved. Prints "ok" and exits 0, or says which case and entry failed. */
#include "serial_ik_all.c"

#include <stdio.h>

#include "rng.h"

static mg_rng rng;                /* the runtime's generator (rng.h), seeded in main */

static double uniform(void)     /* reproducible, in [-1, 1) */
{
    return 2.0 * mg_rng_uniform(&rng) - 1.0;
}

/* Q's pattern: the rows' column sets (bit c: column c nonzero), P dense */
static int check(const char *name, const unsigned *rows)
{
    static work_t W;
    double in[14][8 + NP], out[14][8 + NP], worst = 0.0, scale = 0.0;
    int i, j, c, r;
    for (i = 0; i < 14; i++) {
        for (c = 0; c < 8; c++) W.Q[8 * i + c] = (rows[i] >> c) & 1u ? uniform() : 0.0;
        for (c = 0; c < NP; c++) W.P[NP * i + c] = uniform();
        for (c = 0; c < 8; c++) in[i][c] = W.Q[8 * i + c];
        for (c = 0; c < NP; c++) in[i][8 + c] = W.P[NP * i + c];
    }
    householder(&W);
    for (i = 0; i < 14; i++)
        for (c = 0; c < 8 + NP; c++) {
            double v = W.QP[QW * i + c];
            /* below R's diagonal and the eliminated rows' Q columns: never read (rounding-level in the dense path) */
            if (c < 8 && (i >= 8 || c < i)) {
                if (fabs(v) > 1e-12) {
                    printf("%s: QP[%d][%d] = %g, expected 0\n", name, i, c, v);
                    return 1;
                }
                v = 0.0;
            }
            out[i][c] = v;
        }
    for (j = 0; j < 8 + NP; j++)         /* orthogonal: out^T out = in^T in */
        for (c = 0; c < 8 + NP; c++) {
            double gi = 0.0, go = 0.0;
            for (r = 0; r < 14; r++) {
                gi += in[r][j] * in[r][c];
                go += out[r][j] * out[r][c];
            }
            if (fabs(gi) > scale) scale = fabs(gi);
            if (fabs(gi - go) > worst) worst = fabs(gi - go);
        }
    if (!(worst <= 1e-13 * scale)) {
        printf("%s: Gram matrix off by %g (scale %g)\n", name, worst, scale);
        return 1;
    }
    return 0;
}

int main(void)
{
    /* the Toz arm's pattern (generated ik6r_coefficients) */
    static const unsigned toz[14] = {0xC0, 0x00, 0xC0, 0x0F, 0x30, 0x0F, 0x00, 0x30, 0x0F, 0x30, 0x0F, 0x0F, 0x30,
                                     0x0F};
    static const unsigned dense[14] = {0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF,
                                       0xFF};
    /* column 3 in no row: that block has no rows, the dense QR of the whole */
    static const unsigned zero_column[14] = {0xF7, 0xF7, 0x37, 0x17, 0xF7, 0x01, 0x02, 0xF7, 0xF7, 0x40, 0x20, 0xF7,
                                             0xF7, 0x87};
    /* blocks {0, 3, 5}, {1, 6}, {2, 4, 7} on interleaved columns, a zero row */
    static const unsigned interleaved[14] = {0x29, 0x42, 0x94, 0x00, 0x29, 0x42, 0x94, 0x29, 0x42, 0x94, 0x29, 0x01,
                                             0x04, 0x80};
    int bad = 0, rep;
    mg_rng_seed(&rng, 88172645463325252ULL, 0);
    for (rep = 0; rep < 20; rep++) {
        bad |= check("toz", toz);
        bad |= check("dense", dense);
        bad |= check("zero column", zero_column);
        bad |= check("interleaved", interleaved);
    }
    if (bad) return 1;
    printf("ok\n");
    return 0;
}
