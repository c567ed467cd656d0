/* Forward simulation of a serial arm under given joint torques (kind `serial`, models with [dynamics]).
 *
 * Embeddable C99: no malloc, no mutable statics, libm only.  The model's generated `dynamics_terms`
 * (generated/<model>/<model>.h, derive/serial_dynamics.py) is passed in as a function pointer:
 *     M(q) q'' = tau(t) - h(q, q'),   h = Coriolis/centrifugal + gravity,
 * solved for q'' by Cholesky at every evaluation (M is never inverted symbolically).
 *
 * Torques are a piecewise polynomial on knots t_0 < ... < t_K: on [t_k, t_k+1] with s = (t - t_k)/(t_k+1 - t_k),
 *     tau(t) = tau_k (1 - s)(1 - 2 s) + 4 tau_mid_k s (1 - s) + tau_k+1 s (2 s - 1)     (Hermite-Simpson: quadratic)
 * or, with tau_mid NULL, tau_k (1 - s) + tau_k+1 s (trapezoidal: linear).  Each interval is integrated by
 * `substeps` classical RK4 steps.  With a reference (x_knots, x_mid: states [q, qd] at the knots and midpoints,
 * interpolated like tau) and gains kp, kd, the torque is tau(t) + M(q) (kp (q_ref - q) + kd (qd_ref - qd)) (computed-torque feedback):
 * the feedback a real arm would run around the planned motion; max_feedback[n] (nullable) receives
 * per joint max |feedback torque| over every evaluation (kp, kd: per joint, 1/s^2 and 1/s).  Every function returns a status of mg_status.h.
 */
#ifndef MG_SERIAL_DYNAMICS_SIM_H
#define MG_SERIAL_DYNAMICS_SIM_H
#include "mg_status.h"

#define MG_SERIAL_SIM_MAX_JOINTS 16

/* cdef-begin */
typedef int (*mg_serial_dynamics_fn)(const double *q, const double *qd, const double *p, double *M, double *h);

/* Joint accelerations qdd[n] at (q, qd) under tau, all arrays of n doubles (p: the model's parameter vector).
 * No pointer may be NULL.  MG_E_ARGUMENT (n outside 1..MG_SERIAL_SIM_MAX_JOINTS or a NULL pointer),
 * MG_E_EVALUATION (dynamics_terms failed), MG_E_SINGULAR (M not positive definite). */
int mg_serial_sim_acceleration(int n, mg_serial_dynamics_fn dynamics_terms, const double *p, const double *q,
                               const double *qd, const double *tau, double *qdd);

/* Integrate from x0 = [q (n), qd (n)] at t_knots[0] to t_knots[intervals]; intervals >= 1, 1 <= substeps <= 100000.
 * t_knots[intervals + 1] strictly increasing; tau_knots[(intervals + 1) * n] (row k: tau at t_k); tau_mid
 * [intervals * n] or NULL (see above); x_out[(intervals * substeps + 1) * 2 n]: the state at t_0 and after every
 * RK4 step (row k * substeps + j: after step j of interval k).  x0, t_knots, tau_knots, x_out not NULL.
 * On a failure x_out holds the rows reached so far; *rows_done (nullable) says how many. */
int mg_serial_sim_run(int n, mg_serial_dynamics_fn dynamics_terms, const double *p, int intervals,
                      const double *t_knots, const double *tau_knots, const double *tau_mid, int substeps,
                      const double *x0, double *x_out, int *rows_done);

/* The same with feedback around a reference: x_knots[(intervals + 1) * 2n], x_mid[intervals * 2n] (NULL: the
 * reference is linear between knots), kp[n], kd[n] (x_knots, kp, kd not NULL). */
int mg_serial_sim_track(int n, mg_serial_dynamics_fn dynamics_terms, const double *p, int intervals,
                        const double *t_knots, const double *tau_knots, const double *tau_mid,
                        const double *x_knots, const double *x_mid, const double *kp, const double *kd,
                        int substeps, const double *x0, double *x_out, int *rows_done, double *max_feedback);
/* cdef-end */

#endif
