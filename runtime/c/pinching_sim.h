/* Constrained dynamics of two fingers pinching an object under rolling (kind `pinching`).
 *
 * Embeddable C99: no malloc, no mutable statics, libm only.  The model's generated functions (see
 * generated/<model>/<model>.h and derive/pinching.py) are passed in as function pointers.
 *
 * State z = [q (nq), s (2), u (nq)]: generalised coordinates (finger joints, then object x, y, theta),
 * arclength parameters of the two contacts, generalised velocities.  Multipliers lam = [f1, f2, lambda1,
 * lambda2]: f_i > 0 is finger i's normal force on the object, lambda_i its tangential force (along b_i).
 *
 * Dynamics (one KKT solve per evaluation):
 *     [ M  Aᵀ ] [ u'  ]   [ F + tau                                   ]
 *     [ A  0  ] [ lam ] = [ -bias - 2 alpha A u - beta^2 phi          ]
 *     q' = u,  s' = s_rate(q, s, u)
 * phi = (Q1, Q2, Rbar1 - Rbar1(0), Rbar2 - Rbar2(0)): normal contact and integrated rolling; the Baumgarte
 * terms make the constraint error obey phi'' + 2 alpha phi' + beta^2 phi = 0 (alpha = beta: critically damped,
 * time constant 1/beta).  Tangency T_i is kept by s_rate itself (T' = -gain T, gain baked in at derivation).
 * Every function returns a status of mg_status.h (MG_OK, MG_E_ARGUMENT, MG_E_EVALUATION, MG_E_SINGULAR,
 * MG_E_CONTACT_LOST, MG_E_NOT_CONVERGED, MG_E_STEP_TOO_SMALL).  On contact loss z is the first accepted state with f_i <= 0;
 * on any other failure z stays at the last good step (never NaN).
 */
#ifndef MG_PINCHING_SIM_H
#define MG_PINCHING_SIM_H
#include "mg_status.h"

#define MG_PINCHING_MAX_Q 16

/* cdef-begin */
/* Bounds of the arguments (MG_E_ARGUMENT above): t_end / h (rk4) and t_end / sample_dt (dopri), Newton
 * iterations of mg_pinching_init. Every time, step and tolerance must be finite; samples may be NULL only when
 * capacity is 0; mg_pinching_sample_width returns 0 for nq outside 1..MG_PINCHING_MAX_Q. */
enum { MG_PINCHING_MAX_STEPS = 100000000, MG_PINCHING_MAX_NEWTON = 10000 };

typedef int (*mg_pinching_fn2)(const double *a, const double *b, double *out);
typedef int (*mg_pinching_fn3)(const double *a, const double *b, const double *c, double *out);
typedef int (*mg_pinching_fn5_7)(const double *q, const double *arc, const double *u, const double *p0,
                              const double *rbar0, double *M, double *rhs, double *A, double *bias, double *phi,
                              double *sdot, double *potential);

typedef struct {
    int nq;                              /* generalised coordinates, 5 <= nq <= MG_PINCHING_MAX_Q */
    int n1;                              /* joints of finger 1; finger 2 has nq - 3 - n1 */
    mg_pinching_fn5_7 dynamics_terms;       /* (q, arc, u, p0, rbar0) -> M[nq*nq], F+tau[nq], A[4*nq], bias[4],
                                            phi[6], sdot[2], potential[1] */
    mg_pinching_fn3 constraint_residual;    /* (q, arc, rbar0) -> phi[6] = Q1 Q2 R1 R2 T1 T2 */
    mg_pinching_fn2 contact_jacobian;       /* (q, arc) -> G[4*(nq+2)] = d(Q1 Q2 T1 T2)/d(q, arc) */
    double alpha, beta;                  /* Baumgarte gains, 1/s */
    double p0[2];                        /* tip angles at t = 0 (set by mg_pinching_init) */
    double rbar0[2];                     /* integrated rolling constraints at t = 0 (set by mg_pinching_init) */
} mg_pinching_model;

typedef struct {
    int status;              /* mg_status.h code */
    double t;                /* time reached */
    long steps;              /* accepted steps */
    long rejected;           /* rejected steps (adaptive only) */
    long evaluations;        /* right-hand-side evaluations */
    double max_violation;    /* max |phi_k| (6 residuals, m) over all accepted steps, start included */
    double max_energy_rise;  /* largest rise of kinetic + potential energy between accepted steps, J */
    double energy0;          /* kinetic + potential at the start, J */
    double lam[4];           /* f1, f2, lambda1, lambda2 at t */
    int nsamples;            /* rows written to the sample buffer */
} mg_pinching_report;

/* Samples: each row is [t, z (2 nq + 2), lam (4), kinetic, potential, max|phi|]; mg_pinching_sample_width(nq). */
int mg_pinching_sample_width(int nq);

/* Consistent initialisation: minimum-norm Newton on (Q1, Q2, T1, T2) moving only the entries of (q, s) whose
 * free[k] != 0; then sets m->p0 and m->rbar0.  residual[4] (may be NULL) receives the final residuals. */
int mg_pinching_init(mg_pinching_model *m, double *q, double *s, const int *free_mask, double tol, int max_iter,
                  double *residual);

/* zdot = dz/dt and lam (may be NULL) at state z. */
int mg_pinching_rhs(const mg_pinching_model *m, const double *z, double *zdot, double *lam);

/* Fixed-step classical RK4 from t = 0 to t_end with step h; z is updated in place.  A sample row is written
 * every sample_every steps (and at the start) while capacity rows remain. */
int mg_pinching_rk4(const mg_pinching_model *m, double *z, double t_end, double h, int sample_every,
                 double *samples, int capacity, mg_pinching_report *report);

/* Adaptive Dormand-Prince 5(4) with error per component atol + rtol |z|; first step h0.  A sample row is
 * written after the first accepted step at or after each multiple of sample_dt.  At most MG_PINCHING_MAX_STEPS steps
 * (accepted or rejected), then MG_E_NOT_CONVERGED. */
int mg_pinching_dopri(const mg_pinching_model *m, double *z, double t_end, double rtol, double atol, double h0,
                   double sample_dt, double *samples, int capacity, mg_pinching_report *report);

/* ---- Linearly implicit integration with the generated exact Jacobian (closed_loop, closed_loop_jacobian) ----
 *
 * The model's generated functions (derive/pinching.py, parametrised_functions) with the parameter vector p:
 *   closed_loop(x, p) -> xdot, multipliers[4], phi[6], energy[2] (kinetic, potential), pivots[nq + 4]
 *   closed_loop_rate(x, p) -> xdot, pivots: closed_loop's x' and pivots alone (a Rosenbrock stage's call)
 *   closed_loop_jacobian(x, p) -> xdot, multipliers, jacobian[nx*nx] (d x'/d x), phi, energy, pivots
 * with x = z = (q, s, u), nx = 2 nq + 2.  The Baumgarte and tangency gains (alpha, beta, k_T) and p_i(0), Rbar_i(0)
 * are entries of p (see the model header's notes); mg_pinching_init gives p_i(0), Rbar_i(0). */
typedef int (*mg_pinching_closed_fn)(const double *x, const double *p, double *xdot, double *multipliers,
                                     double *phi, double *energy, double *pivots);
typedef int (*mg_pinching_rate_fn)(const double *x, const double *p, double *xdot, double *pivots);
typedef int (*mg_pinching_closed_jac_fn)(const double *x, const double *p, double *xdot, double *multipliers,
                                         double *jacobian, double *phi, double *energy, double *pivots);

/* constraint_projection(x, p) -> phi[6], G[6*(nq+2)] = d phi / d(q, s), A[4*nq] (A u = 0) */
typedef int (*mg_pinching_projection_fn)(const double *x, const double *p, double *phi, double *G, double *A);

typedef struct {
    int nq;                                    /* 5 <= nq <= MG_PINCHING_MAX_Q */
    mg_pinching_closed_fn closed_loop;         /* not NULL */
    mg_pinching_closed_jac_fn closed_loop_jacobian;  /* not NULL */
    mg_pinching_rate_fn closed_loop_rate;      /* may be NULL: the stages call closed_loop (same x', more outputs) */
    mg_pinching_projection_fn projection;      /* may be NULL: no projection (then opt->project must be 0) */
    const double *p;                           /* parameter vector of the functions, not NULL */
} mg_pinching_closed_model;

typedef struct {
    double rtol, atol;   /* state error per component: atol + rtol max(|z|, |z_new|); rtol > 0, atol > 0 */
    double ctol;         /* constraint error: a step whose max|phi| grows past ctol (> 0) is rejected */
    double h0;           /* first step, s (> 0) */
    double hmax;         /* largest step, s (> 0) */
    double sample_dt;    /* a sample row after the first accepted step at or after each multiple (> 0) */
    long max_steps;      /* bound on accepted + rejected steps (>= 1); beyond it MG_E_NOT_CONVERGED */
    int method;          /* 0: RODAS4 (6 stages, order 4(3)); 1: RODAS5P (Steinebach 2023; 8 stages, order 5(4)) */
    int project;         /* 1: after each accepted step, project (q, s) onto phi = 0 (minimum-norm Newton, <= 3
                            iterations) and u onto A u = 0; needs m->projection.  0: no projection */
} mg_pinching_rodas_options;

/* RODAS4 (Hairer & Wanner, Solving ODEs II, IV.7: 6 stages, order 4 with an embedded order-3 estimate,
 * L-stable and stiffly accurate) or RODAS5P (opt->method = 1) with the exact generated Jacobian, one LU per step.  The linear systems
 * (I/(h gamma) - J) k = r are reduced from nx to nq + 2 unknowns using q' = u (the first nq rows of J are
 * [0 0 I]).  A step is accepted when the state error is <= 1 and max|phi| at its end is <= ctol or smaller than
 * at its start (the stabilisation, alpha, beta, k_T in p, pulls phi back).  The step size follows the larger of the
 * state error and max|phi| / ctol (predictive control).  After three rejections in a row for the constraints
 * alone, or three accepted steps each shorter than the last whose violation grew all the same (a violation that
 * grows however short the step: the rate phi' that weak gains pull back slowly), the state is projected onto
 * phi = 0, A u = 0 if m->projection is set, and the run goes on from there.  Statuses as
 * the other integrators: MG_E_CONTACT_LOST (z = first accepted state with f_i <= 0), MG_E_SINGULAR (a KKT pivot
 * <= 1e-13 of the largest, or the step matrix singular at every step size), MG_E_EVALUATION, MG_E_STEP_TOO_SMALL,
 * MG_E_NOT_CONVERGED (max_steps), MG_E_ARGUMENT.  m, z, opt must not be NULL; samples may be NULL (capacity
 * then ignored); report may be NULL.  Samples as mg_pinching_rk4's. */
int mg_pinching_rodas(const mg_pinching_closed_model *m, double *z, double t_end,
                      const mg_pinching_rodas_options *opt, double *samples, int capacity,
                      mg_pinching_report *report);
/* cdef-end */

#endif
