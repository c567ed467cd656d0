/* Ant Lion Optimizer; see alo.h for the algorithm and its references. */
#include "alo.h"

#include <math.h>

/* ---- workspace ---------------------------------------------------------------------------------------------- */

typedef struct {
    double *antlions;      /* [n*dim] sorted by fitness, best first */
    double *antlion_fit;   /* [n] */
    double *frozen_fit;    /* [n] fitness of the initial sorted antlions (reference_code) */
    double *ants;          /* [n*dim] */
    double *ant_fit;       /* [n] */
    double *merged;        /* [n*dim] next antlion population */
    double *merged_fit;    /* [n] */
    double *cumulative;    /* [n] roulette wheel */
    double *elite;         /* [dim] */
    int *order;            /* [n] ants sorted by fitness */
    signed char *step_sum; /* [256] sum of the 8 +-1 steps coded by a byte (bit set = +1) */
    signed char *step_min; /* [256] minimum partial sum within the byte */
    signed char *step_max; /* [256] maximum partial sum within the byte */
} alo_work;

size_t mg_alo_workspace_bytes(int dim, int n_agents)
{
    size_t d, n, doubles;
    if (dim < 1 || dim > MG_ALO_MAX_DIM || n_agents < 2 || n_agents > MG_ALO_MAX_AGENTS) return 0;
    d = (size_t)dim;
    n = (size_t)n_agents;
    /* at most 3 * 1e5 * 1024 + 5e5 + 1024 < 2^29 doubles: every product below fits in 32 bits, but check
     * anyway against the size_t of the target */
    if (n > ((size_t)-1 / sizeof(double) - 6 - d) / (3 * d + 5)) return 0;
    doubles = 3 * n * d + 5 * n + d;
    if (doubles > ((size_t)-1 - sizeof(int) * n - 3 * 256) / sizeof(double)) return 0;
    return sizeof(double) * doubles + sizeof(int) * n + 3 * 256;
}

static alo_work carve(void *work, size_t dim, size_t n)
{
    alo_work w;
    double *p = (double *)work;
    w.antlions = p;      p += n * dim;
    w.antlion_fit = p;   p += n;
    w.frozen_fit = p;    p += n;
    w.ants = p;          p += n * dim;
    w.ant_fit = p;       p += n;
    w.merged = p;        p += n * dim;
    w.merged_fit = p;    p += n;
    w.cumulative = p;    p += n;
    w.elite = p;         p += dim;
    w.order = (int *)p;
    w.step_sum = (signed char *)(w.order + n);
    w.step_min = w.step_sum + 256;
    w.step_max = w.step_min + 256;
    return w;
}

static void build_step_tables(alo_work *w)
{
    int b, k;
    for (b = 0; b < 256; ++b) {
        int s = 0, lo = 8, hi = -8;
        for (k = 0; k < 8; ++k) {
            s += ((b >> k) & 1) ? 1 : -1;
            if (s < lo) lo = s;
            if (s > hi) hi = s;
        }
        w->step_sum[b] = (signed char)s;
        w->step_min[b] = (signed char)lo;
        w->step_max[b] = (signed char)hi;
    }
}

/* ---- random walk (eqs 6-8) ------------------------------------------------------------------------------------ */

enum { LANES = 8 };   /* walks advanced together, one random byte each from one 64-bit draw */

/* `count` (<= LANES) independent walks of `steps` +-1 steps from 0 (the cumulative sums of eq 6, r(t) of eq 7 a
 * fair random bit): value[l] after `at` (< steps) steps, lo[l] and hi[l] the minimum and maximum over all
 * steps+1 points. Eight steps at a time through the byte tables; the sum of the first r steps of byte b is
 * step_sum[b & (2^r - 1)] + 8 - r. */
static void random_walks(const alo_work *w, mg_rng *rng, int count, int steps, int at, int *value, int *lo,
                         int *hi)
{
    int s[LANES] = {0}, v[LANES] = {0}, mn[LANES] = {0}, mx[LANES] = {0}, l, done;
    const signed char *sum = w->step_sum, *smin = w->step_min, *smax = w->step_max;
    for (done = 0; done + 8 <= steps; done += 8) {
        int r = at - done, here = r >= 0 && r < 8;
        uint64_t bits = mg_rng_next(rng);
        for (l = 0; l < count; ++l) {
            unsigned b = (unsigned)(bits >> (8 * l)) & 0xFFu;
            int low = s[l] + smin[b], high = s[l] + smax[b];
            if (here) v[l] = s[l] + sum[b & ((1u << r) - 1u)] + 8 - r;
            mn[l] = low < mn[l] ? low : mn[l];
            mx[l] = high > mx[l] ? high : mx[l];
            s[l] += sum[b];
        }
    }
    if (done < steps) {
        uint64_t bits = mg_rng_next(rng);
        for (l = 0; l < count; ++l) {
            unsigned b = (unsigned)(bits >> (8 * l)) & 0xFFu;
            int k, d;
            for (k = 0, d = done; d < steps; ++k, ++d) {
                if (at == d) v[l] = s[l];
                s[l] += ((b >> k) & 1u) ? 1 : -1;
                mn[l] = s[l] < mn[l] ? s[l] : mn[l];
                mx[l] = s[l] > mx[l] ? s[l] : mx[l];
            }
        }
    }
    for (l = 0; l < count; ++l) {
        value[l] = v[l];
        lo[l] = mn[l];
        hi[l] = mx[l];
    }
}

/* The ratio I of eqs (11)-(13) as in Mirjalili's code: 1 up to T/10, then 1 + 10^w t/T. */
static double shrink_ratio(int t, int T, double w_last)
{
    double w;
    if (20 * t > 19 * T) w = w_last;
    else if (10 * t > 9 * T) w = 5.0;
    else if (4 * t > 3 * T) w = 4.0;
    else if (2 * t > T) w = 3.0;
    else if (10 * t > T) w = 2.0;
    else return 1.0;
    return 1.0 + pow(10.0, w) * (double)t / (double)T;
}

/* The walk around `antlion` at iteration t, component by component, added into out[] times 1/2 (eq 15). */
static void add_walk(const alo_work *w, const mg_alo_params *p, mg_rng *rng, const double *antlion, double ratio,
                     int t, double *out)
{
    unsigned signs = (unsigned)(mg_rng_next(rng) >> 62);
    int value[LANES], lo[LANES], hi[LANES], j0, l;
    for (j0 = 0; j0 < p->dim; j0 += LANES) {
        int count = p->dim - j0 < LANES ? p->dim - j0 : LANES;
        random_walks(w, rng, count, p->max_iter, t - 1, value, lo, hi);
        for (l = 0; l < count; ++l) {
            int j = j0 + l;
            double c = p->lower[j] / ratio, d = p->upper[j] / ratio;
            c = (signs & 1u) ? c + antlion[j] : -c + antlion[j];   /* eq (10), signs as in the reference code */
            d = (signs & 2u) ? d + antlion[j] : -d + antlion[j];
            out[j] += 0.5 * ((double)(value[l] - lo[l]) * (d - c) / (double)(hi[l] - lo[l]) + c);   /* eq (8) */
        }
    }
}

/* ---- the optimiser ------------------------------------------------------------------------------------------ */

static double evaluate(mg_objective f, void *ctx, const double *x)
{
    double v = f(x, ctx);
    return (v == v && v < HUGE_VAL) ? v : HUGE_VAL;
}

/* Roulette wheel on 1/fitness of the sorted antlions: the cumulative weights, once per iteration. */
static void roulette_weights(const alo_work *w, const double *fitness, int n)
{
    double total = 0.0;
    int i;
    for (i = 0; i < n; ++i) {
        double f = fitness[i];
        total += f >= HUGE_VAL ? 0.0 : (f > 1e-300 ? 1.0 / f : 1e300);
        w->cumulative[i] = total;
    }
}

/* The first antlion whose cumulative weight exceeds a uniform pick of the total (0 if there is no weight). */
static int roulette(const alo_work *w, int n, mg_rng *rng)
{
    double total = w->cumulative[n - 1], pick = mg_rng_uniform(rng) * total;
    int i;
    if (!(total > 0.0) || total >= HUGE_VAL) return 0;
    for (i = 0; i < n; ++i)
        if (w->cumulative[i] > pick) return i;
    return 0;
}

static void copy(double *dst, const double *src, int n)
{
    int i;
    for (i = 0; i < n; ++i) dst[i] = src[i];
}

/* Stable insertion sort of indices 0..n-1 by key. */
static void sort_indices(int *order, const double *key, int n)
{
    int i, j;
    for (i = 0; i < n; ++i) {
        int k = i;
        for (j = i; j > 0 && key[order[j - 1]] > key[k]; --j) order[j] = order[j - 1];
        order[j] = k;
    }
}

/* New antlions: the best n of the antlions (sorted, with fitness `fit`) followed by the ants, stable (eq 14). */
static void select_antlions(alo_work *w, const double *fit, int n, int dim)
{
    int a = 0, b = 0, k;
    sort_indices(w->order, w->ant_fit, n);
    for (k = 0; k < n; ++k) {
        if (b >= n || (a < n && fit[a] <= w->ant_fit[w->order[b]])) {
            copy(w->merged + k * dim, w->antlions + a * dim, dim);
            w->merged_fit[k] = fit[a++];
        } else {
            copy(w->merged + k * dim, w->ants + w->order[b] * dim, dim);
            w->merged_fit[k] = w->ant_fit[w->order[b++]];
        }
    }
    copy(w->antlions, w->merged, n * dim);
    copy(w->antlion_fit, w->merged_fit, n);
}

int mg_alo_run(const mg_alo_params *p, mg_objective objective, void *ctx, mg_rng *rng, void *work,
               double *best_x, double *best_f, double *curve)
{
    alo_work w;
    double elite_f;
    int n, dim, i, j, t;

    if (!p || !objective || !rng || !work || !best_x || !best_f || !p->lower || !p->upper ||
        mg_alo_workspace_bytes(p->dim, p->n_agents) == 0 || p->max_iter < 2 || p->max_iter > MG_ALO_MAX_ITER ||
        !(MG_ALO_WORK(p->n_agents, p->max_iter, p->dim) <= MG_ALO_MAX_WORK) ||
        !(p->w_last >= 0.0 && p->w_last < 300.0) || (uintptr_t)work % sizeof(double) != 0)
        return MG_E_ARGUMENT;
    for (j = 0; j < p->dim; ++j)
        if (!(p->lower[j] < p->upper[j]) || !(fabs(p->lower[j]) <= MG_ALO_MAX_BOUND) ||
            !(fabs(p->upper[j]) <= MG_ALO_MAX_BOUND))
            return MG_E_ARGUMENT;

    n = p->n_agents;
    dim = p->dim;
    w = carve(work, (size_t)dim, (size_t)n);
    build_step_tables(&w);

    /* t = 1: random antlions, evaluated and sorted */
    for (i = 0; i < n; ++i) {
        double *x = w.ants + i * dim;
        for (j = 0; j < dim; ++j) x[j] = p->lower[j] + mg_rng_uniform(rng) * (p->upper[j] - p->lower[j]);
        w.ant_fit[i] = evaluate(objective, ctx, x);
    }
    sort_indices(w.order, w.ant_fit, n);
    for (i = 0; i < n; ++i) {
        copy(w.antlions + i * dim, w.ants + w.order[i] * dim, dim);
        w.antlion_fit[i] = w.ant_fit[w.order[i]];
    }
    copy(w.frozen_fit, w.antlion_fit, n);
    copy(w.elite, w.antlions, dim);
    elite_f = w.antlion_fit[0];
    if (curve) curve[0] = elite_f;

    for (t = 2; t <= p->max_iter; ++t) {
        double ratio = shrink_ratio(t, p->max_iter, p->w_last);
        const double *fit = p->reference_code ? w.frozen_fit : w.antlion_fit;
        roulette_weights(&w, fit, n);
        for (i = 0; i < n; ++i) {
            double *x = w.ants + i * dim;
            int chosen = roulette(&w, n, rng);
            for (j = 0; j < dim; ++j) x[j] = 0.0;
            add_walk(&w, p, rng, w.antlions + chosen * dim, ratio, t, x);
            add_walk(&w, p, rng, w.elite, ratio, t, x);
            for (j = 0; j < dim; ++j) {
                if (x[j] > p->upper[j]) x[j] = p->upper[j];
                if (x[j] < p->lower[j]) x[j] = p->lower[j];
            }
            w.ant_fit[i] = evaluate(objective, ctx, x);
        }
        select_antlions(&w, fit, n, dim);
        if (w.antlion_fit[0] < elite_f) {
            copy(w.elite, w.antlions, dim);
            elite_f = w.antlion_fit[0];
        }
        copy(w.antlions, w.elite, dim);
        w.antlion_fit[0] = elite_f;
        if (curve) curve[t - 1] = elite_f;
    }
    copy(best_x, w.elite, dim);
    *best_f = elite_f;
    return elite_f < HUGE_VAL ? MG_OK : MG_E_EVALUATION;
}
