/* The Toz 2017 study: the paper's position objective (eq 19) and its protocol of repeated ALO runs on one target,
 * over a serial arm described by mg_serial_ik_robot (serial_ik.h) and the generic optimiser of alo.h.
 *
 * Embeddable C99: no malloc, no mutable statics, libm only.
 */
#ifndef MG_SERIAL_ALO_STUDY_H
#define MG_SERIAL_ALO_STUDY_H
#include <stdint.h>
#include "alo.h"
#include "serial_ik.h"
#ifdef __cplusplus
extern "C" {
#endif
/* cdef-begin */
/* The paper's objective, eq (19): |fk_position(q) - target| for ctx a mg_serial_alo_objective; +inf on failure. */
typedef struct {
    const mg_serial_ik_robot *robot;
    double target[3];
} mg_serial_alo_objective;
double mg_serial_alo_position_error(const double *q, void *ctx);

enum { MG_SERIAL_ALO_MAX_RUNS = 100000 };

/* The paper's protocol on one target: `runs` ALO runs with seeds (seed, stream r). params gives n_agents,
 * max_iter, w_last and reference_code; its dim is the robot's n and, when params->lower is NULL, the bounds
 * are the joint limits. work: mg_alo_workspace_bytes(n, n_agents) bytes. Outputs errors[runs], q_best[runs*n],
 * curves[runs*max_iter] (best error after each iteration; may be NULL). robot (with fk_position), target,
 * params, work, errors and q_best must not be NULL. Returns MG_OK; MG_E_ARGUMENT (a NULL pointer, runs outside
 * 1..MG_SERIAL_ALO_MAX_RUNS, a non-finite target, runs * MG_ALO_WORK(...) above MG_ALO_MAX_WORK, or a
 * parameter mg_alo_run refuses); MG_E_EVALUATION if in some run fk_position never gave a finite error (that
 * run's error is +inf). */
int mg_serial_alo_study(const mg_serial_ik_robot *robot, const double *target, const mg_alo_params *params,
                        uint64_t seed, int runs, void *work, double *errors, double *q_best, double *curves);
/* cdef-end */
#ifdef __cplusplus
}
#endif
#endif
