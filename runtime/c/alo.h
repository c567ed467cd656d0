/* Ant Lion Optimizer (Mirjalili 2015; as used by Toz 2017, eqs (5)-(15)).
 *
 * Embeddable C99: no malloc (the caller passes a workspace of mg_alo_workspace_bytes() bytes), no mutable
 * statics, libm only. Randomness comes from a caller-owned xoshiro256** state seeded by splitmix64, so the
 * same seed gives the same run, bit for bit, on any platform with IEEE doubles.
 *
 * One run, for t = 2..T (t = 1 is the evaluation of the initial antlions, as in Mirjalili's code):
 *   - each ant picks an antlion by roulette wheel on 1/fitness of the sorted antlions (eq 10 context);
 *   - the bounds shrink, c = lb/I, d = ub/I, with I = 1 + 10^w t/T (eqs 11-12; the "1 +" and I = 1 for
 *     t <= T/10 are what Mirjalili's reference code does) and w = 2,3,4,5 for t > 0.1T, 0.5T, 0.75T, 0.9T and
 *     w_last for t > 0.95T (eq 13 prints 9; Mirjalili's paper and code use 6);
 *   - each bound is moved onto the antlion with a random sign (c = +-c + antlion, d = +-d + antlion);
 *   - per dimension a random walk of T steps, cumulative sums of +-1 (eqs 6-7), is min-max normalised into
 *     [c, d] (eq 8) and read at step t-1;
 *   - the ant is the mean of the walk around the roulette antlion and the walk around the elite (eq 15),
 *     clipped to [lb, ub], and evaluated (eq 9);
 *   - antlions and ants are merged and the best n become the antlions (eq 14); the elite is kept.
 * reference_code = 1 reproduces a quirk of Mirjalili's MATLAB code: the antlion fitness it uses for the roulette
 * wheel and for the merge with the ants stays that of the initial sorted antlions (by rank) for the whole run
 * (the variable sorted_antlion_fitness is never updated), so ants replace antlions far more often.
 */
#ifndef MG_ALO_H
#define MG_ALO_H

#include <stddef.h>
#include <stdint.h>

#include "mg_status.h"
#include "rng.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Work of one run in random-walk steps (each ant walks around two antlions, T steps per dimension, eight
 * dimensions per 64-bit draw); mg_alo_run refuses runs above MG_ALO_MAX_WORK (about a few seconds). */
#define MG_ALO_WORK(n_agents, max_iter, dim) \
    ((double)(n_agents) * (double)(max_iter) * ((double)(max_iter) / 8.0 + 1.0) * (double)(((dim) + 7) / 8))
#define MG_ALO_MAX_WORK 2e9
/* Search bounds are accepted within +-MG_ALO_MAX_BOUND (so every intermediate of eq (8) stays finite). */
#define MG_ALO_MAX_BOUND 1e100

/* cdef-begin */
enum { MG_ALO_MAX_DIM = 1024, MG_ALO_MAX_AGENTS = 100000, MG_ALO_MAX_ITER = 100000 };

/* Objective: x[dim] -> value to minimise; ctx is passed through. Non-finite values count as +infinity. */
typedef double (*mg_objective)(const double *x, void *ctx);

typedef struct {
    int dim;               /* number of variables, 1..MG_ALO_MAX_DIM */
    int n_agents;          /* ants = antlions, 2..MG_ALO_MAX_AGENTS (paper: 40) */
    int max_iter;          /* T, 2..MG_ALO_MAX_ITER (paper: 80); fitness evaluations = n_agents * max_iter;
                            * MG_ALO_WORK(n_agents, max_iter, dim) <= MG_ALO_MAX_WORK */
    const double *lower;   /* [dim] search bounds lb, not NULL, finite, |lb| <= MG_ALO_MAX_BOUND */
    const double *upper;   /* [dim] search bounds ub, not NULL, > lower, |ub| <= MG_ALO_MAX_BOUND */
    double w_last;         /* exponent w for t > 0.95 T, in [0, 300): 6 (Mirjalili) or 9 (Toz eq 13 as printed) */
    int reference_code;    /* 0: as both papers describe; 1: frozen antlion fitness as in Mirjalili's code */
} mg_alo_params;

/* Bytes of workspace a run with these sizes needs; 0 if a size is outside 1..MG_ALO_MAX_DIM or
 * 2..MG_ALO_MAX_AGENTS (the size then always fits in a size_t). */
size_t mg_alo_workspace_bytes(int dim, int n_agents);

/* One ALO run. params, objective, rng, work, best_x and best_f must not be NULL; ctx is passed through (may be
 * NULL); curve may be NULL. work: mg_alo_workspace_bytes(dim, n_agents) bytes, aligned for double.
 * Outputs: best_x[dim], *best_f, curve[max_iter] (elite fitness after iteration t = 1..T).
 * Returns MG_OK; MG_E_ARGUMENT if a pointer or a parameter is invalid (nothing written); MG_E_EVALUATION if
 * every evaluation of the objective was non-finite (best_x is then a finite point of the box, *best_f +inf). */
int mg_alo_run(const mg_alo_params *params, mg_objective objective, void *ctx, mg_rng *rng, void *work,
               double *best_x, double *best_f, double *curve);
/* cdef-end */

#ifdef __cplusplus
}
#endif

#endif
