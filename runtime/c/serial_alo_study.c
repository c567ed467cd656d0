/* The paper's ALO study on a serial arm; see serial_alo_study.h. */
#include "serial_alo_study.h"

#include <math.h>
#include <stddef.h>

double mg_serial_alo_position_error(const double *q, void *ctx)
{
    const mg_serial_alo_objective *c = (const mg_serial_alo_objective *)ctx;
    double p[3], dx, dy, dz, e;
    if (!q || !c || !c->robot || !c->robot->fk_position || c->robot->fk_position(q, p) != 0) return HUGE_VAL;
    dx = p[0] - c->target[0];
    dy = p[1] - c->target[1];
    dz = p[2] - c->target[2];
    e = sqrt(dx * dx + dy * dy + dz * dz);
    return e < HUGE_VAL ? e : HUGE_VAL;
}

int mg_serial_alo_study(const mg_serial_ik_robot *robot, const double *target, const mg_alo_params *params,
                        uint64_t seed, int runs, void *work, double *errors, double *q_best, double *curves)
{
    mg_serial_alo_objective ctx;
    mg_alo_params p;
    mg_rng rng;
    int run, i, status = MG_OK;
    if (!robot || !robot->fk_position || !params || !target || !work || !errors || !q_best || runs < 1 ||
        runs > MG_SERIAL_ALO_MAX_RUNS || robot->n < 1 || robot->n > MG_SERIAL_IK_MAX_JOINTS)
        return MG_E_ARGUMENT;
    for (i = 0; i < 3; ++i) {
        if (!isfinite(target[i])) return MG_E_ARGUMENT;
        ctx.target[i] = target[i];
    }
    ctx.robot = robot;
    p = *params;
    p.dim = robot->n;
    if (!p.lower || !p.upper) {
        if (!robot->lower || !robot->upper) return MG_E_ARGUMENT;
        p.lower = robot->lower;
        p.upper = robot->upper;
    }
    /* the whole study within the work bound of one run (runs of a few seconds in all) */
    if (!((double)runs * MG_ALO_WORK(p.n_agents, p.max_iter, p.dim) <= MG_ALO_MAX_WORK)) return MG_E_ARGUMENT;
    for (run = 0; run < runs; ++run) {
        int st;
        mg_rng_seed(&rng, seed, (uint64_t)run);
        st = mg_alo_run(&p, mg_serial_alo_position_error, &ctx, &rng, work,
                        q_best + (size_t)run * (size_t)robot->n, errors + run,
                        curves ? curves + (size_t)run * (size_t)p.max_iter : NULL);
        if (st == MG_E_ARGUMENT) return st;
        if (st != MG_OK) status = st;
    }
    return status;
}
