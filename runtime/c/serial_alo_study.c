/* The paper's ALO study on a serial arm; see serial_alo_study.h. */
#include "serial_alo_study.h"

#include <math.h>
#include <stddef.h>

double mg_serial_alo_position_error(const double *q, void *ctx)
{
    const mg_serial_alo_objective *c = (const mg_serial_alo_objective *)ctx;
    double p[3], dx, dy, dz;
    if (c->robot->fk_position(q, p) != 0) return HUGE_VAL;
    dx = p[0] - c->target[0];
    dy = p[1] - c->target[1];
    dz = p[2] - c->target[2];
    return sqrt(dx * dx + dy * dy + dz * dz);
}

int mg_serial_alo_study(const mg_serial_ik_robot *robot, const double *target, const mg_alo_params *params, uint64_t seed,
                    int runs, void *work, double *errors, double *q_best, double *curves)
{
    mg_serial_alo_objective ctx;
    mg_alo_params p;
    mg_rng rng;
    int run, i;
    if (!robot || !robot->fk_position || !params || !target || !work || !errors || !q_best || runs < 0) return 1;
    ctx.robot = robot;
    for (i = 0; i < 3; ++i) ctx.target[i] = target[i];
    p = *params;
    p.dim = robot->n;
    if (!p.lower || !p.upper) {
        p.lower = robot->lower;
        p.upper = robot->upper;
    }
    for (run = 0; run < runs; ++run) {
        mg_rng_seed(&rng, seed, (uint64_t)run);
        if (mg_alo_run(&p, mg_serial_alo_position_error, &ctx, &rng, work, q_best + (size_t)run * (size_t)robot->n, errors + run,
                       curves ? curves + (size_t)run * (size_t)p.max_iter : NULL))
            return 1;
    }
    return 0;
}
