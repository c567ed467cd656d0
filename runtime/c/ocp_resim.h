/* Re-simulation of an optimal control: xdot = f(x, u(t), p) under a piecewise-polynomial control, fixed-step RK4.
 *
 * Embeddable C99: no malloc, no mutable statics, libm only.  f is a generated function of the form
 *     int f(const double *x, const double *u, const double *p, double *xdot, double *aux)
 * (e.g. a pinching model's forward_dynamics: aux = the contact multipliers), returning 0 on success.
 * The control on knots t_0 < ... < t_K is, on [t_k, t_k+1] with s = (t - t_k)/(t_k+1 - t_k),
 *     u(t) = u_k (1 - s)(1 - 2 s) + 4 u_mid_k s (1 - s) + u_k+1 s (2 s - 1)      (quadratic, Hermite-Simpson)
 * or u_k (1 - s) + u_k+1 s when u_mid is NULL (linear, trapezoidal).  Returns a status of mg_status.h.
 */
#ifndef MG_OCP_RESIM_H
#define MG_OCP_RESIM_H
#include "mg_status.h"

#define MG_OCP_RESIM_MAX_X 64
#define MG_OCP_RESIM_MAX_U 32
#define MG_OCP_RESIM_MAX_AUX 32

/* cdef-begin */
typedef int (*mg_ocp_dynamics_fn)(const double *x, const double *u, const double *p, double *xdot, double *aux);

/* Integrate from x0[nx] at t_knots[0] to t_knots[intervals] with `substeps` RK4 steps per interval.
 * 1 <= nx <= MG_OCP_RESIM_MAX_X, 1 <= nu <= MG_OCP_RESIM_MAX_U, 0 <= naux <= MG_OCP_RESIM_MAX_AUX,
 * intervals >= 1, 1 <= substeps <= 100000; t_knots[intervals + 1] strictly increasing; u_knots
 * [(intervals + 1) * nu]; u_mid [intervals * nu] or NULL; p: f's parameter vector (not NULL);
 * x_out[(intervals * substeps + 1) * nx]: the state at t_0 and after every step; aux_out (nullable)
 * [(intervals * substeps + 1) * naux]: f's aux output at each of those states (under the control at that time).
 * On a failure the rows reached so far are written; *rows_done (nullable) says how many. */
int mg_ocp_resim_run(int nx, int nu, int naux, mg_ocp_dynamics_fn f, const double *p, int intervals,
                     const double *t_knots, const double *u_knots, const double *u_mid, int substeps,
                     const double *x0, double *x_out, double *aux_out, int *rows_done);

/* A state feedback law of the form int g(const double *x, const double *p, double *u) (e.g. a pinching model's
 * blind_grasp_torque), returning 0 on success. */
typedef int (*mg_ocp_policy_fn)(const double *x, const double *p, double *u);

/* As mg_ocp_resim_run under the control u(t) + g(x(t), p): the piecewise polynomial is then the feedforward part
 * of a policy that also has the state feedback g (g NULL: mg_ocp_resim_run). */
int mg_ocp_resim_run_policy(int nx, int nu, int naux, mg_ocp_dynamics_fn f, mg_ocp_policy_fn g, const double *p,
                            int intervals, const double *t_knots, const double *u_knots, const double *u_mid,
                            int substeps, const double *x0, double *x_out, double *aux_out, int *rows_done);
/* cdef-end */

#endif
