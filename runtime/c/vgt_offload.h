/* Numeric kernels of the truss's all-solutions path (kind "vgt"): back-substitution through eqs (4),
 * Newton polishing, and root refinement of det P(lambda) of eq (18); called from runtime/vgt.
 * Not needed by a controller (its per-cycle code is vgt_track.h).
 *
 * C99: no malloc, no mutable statics, libm only.
 */
#ifndef MG_VGT_OFFLOAD_H
#define MG_VGT_OFFLOAD_H
#include "mg_status.h"
#include "roots.h"
#include "vgt_track.h"

#define MG_VGT_SOLUTIONS 128  /* the degree of (18): at most this many isolated solutions */
/* cdef-begin */
/* Bounds of the arguments (the functions below do nothing, or return -1, outside them; NULL arrays likewise):
 * points per call, degree of P(lam), iteration steps. */
enum { MG_VGT_MAX_POINTS = 100000000, MG_VGT_MAX_DEGREE = 64, MG_VGT_MAX_STEPS = 100000 };
/* --- All solutions (runtime/vgt.py): the numeric kernels of back-substitution and root polishing -------
 * Complex numbers are stored as (re, im) pairs of doubles.  k[54] are the k_ij of eqs (4) in the rotated
 * half-angles, row i a 3x3 form in [x^2, x, 1] x [y^2, y, 1]; equation i couples z[a_i] with z[b_i],
 * (a, b) = (0,3), (0,5), (2,5), (2,4), (1,4), (1,3); z = (x1, x2, x3, y1, y2, y3). */

/* For each of n values y3[n] (complex): the 32 chains x1, x3 <- y3 (eqs 2, 3); y1 <- x1 (eq 1);
 * x2 <- y1 (eq 6); y2 <- x2 (eq 5), as z[n*32*6] (complex), chain index 16 i_x1 + 8 i_y1 + 4 i_x2 + 2 i_y2
 * + i_x3; res[n*32]: relative residual of the unused eq 4 (x3, y2), +inf when not finite. */
void mg_vgt_back_substitute(long n, const double *k, const double *y3, double *z, double *res);

/* Newton on the six biquadratics (4) from each of n points z[n*6] (complex, in: starts, out: answers),
 * at most max_iter steps; a row stops when its step is below 1e-13 relative, at a singular or
 * non-finite Jacobian, or when it wanders (after 6 steps, 3 steps in a row not 10% shorter). res[n] out: max over the six equations of |E_i| / sum |terms|, +inf if not finite. */
void mg_vgt_newton_biquadratic(long n, const double *k, double *z, int max_iter, double *res);

/* The angles of n rows z[n*6] of rotated half-angles (complex): angles[n*6] (complex) = 2 atan z + offsets[6]
 * (principal value, as numpy's arctan); near_real[n] (may be NULL): 1 where every imaginary part is below
 * 1e-7. */
void mg_vgt_angles(long n, const double *z, const double *offsets, double *angles, int *near_real);

/* Relative residuals (as above) of the six biquadratics at n points z[n*6] (complex): res[n*6]. */
void mg_vgt_biquadratic_residual(long n, const double *k, const double *z, double *res);

/* det P(lam), P(lam) = sum_j lam^j M[j] (deg+1 real size x size matrices, row-major, size <= 20): Aberth-Ehrlich
 * iterations on all n roots lam[n] (complex, in/out) at once, at most steps; det'/det = tr(P^-1 P') by
 * forward-differentiated Gaussian elimination.  A root whose step is not finite or larger than half its
 * size keeps its value.  work[2n] scratch.  Returns the number of iterations done, -1 on bad arguments. */
int mg_vgt_det_refine(long n, int deg, int size, const double *M, double *lam, int steps, double *work);

/* Newton on det P(lam) / prod_k (lam - known_k)^counts_k from each of n starts lam[n] (complex, in/out),
 * at most steps each; a start whose step is not finite or larger than half its size becomes NaN.
 * known[nknown] complex, counts[nknown] real. Returns 0, -1 on bad arguments. */
int mg_vgt_det_deflated(long n, int deg, int size, const double *M, double *lam, long nknown,
                        const double *known, const double *counts, int steps);

/* --- The all-solutions pass in C: det (18) by Ehrlich-Aberth through its structure, then recovery -------
 * p[17*17]: p(y1, y3) = det (16), p[17 i + j] the coefficient of y1^i y3^j; q[5*5]: eq (12), q[5 i + j] of
 * y1^i y3^j (both real, in the rotated half-angles, any scaling).  det (18) = Res_y1(p, q) is evaluated
 * without forming the 20x20 matrix: Res(q, p) = lc(q)^16 prod p(beta) over the four roots beta of q in y1
 * (mg_roots_poly_complex), so det'/det = 16 lc'/lc + sum (p_y3 + p_y1 beta') / p with beta' = -q_y3/q_y1;
 * where that is ill-conditioned (two beta within 1e-3, or lc(q) below 1e-6 of q's largest coefficient) the
 * 20x20 Sylvester matrix is eliminated with its derivative (partial pivoting) instead. */
typedef struct {
    const double *p;   /* [17*17], not NULL */
    const double *q;   /* [5*5], not NULL */
} mg_vgt_eliminant;

/* mg_logderiv_fn of det (18) (see roots.h); ctx: a const mg_vgt_eliminant *.  Returns 0, 1 (exact zero) or 2. */
int mg_vgt_eliminant_logderiv(void *ctx, double re, double im, double *g_re, double *g_im);

typedef struct {
    int status;          /* MG_OK: 128 distinct solutions (the list is complete); MG_E_NOT_CONVERGED: fewer
                            (found); MG_E_ARGUMENT, MG_E_INPUT (non-finite k): nothing done */
    int found;           /* distinct solutions written to z */
    int overflow;        /* distinct solutions beyond 128 seen (a positive-dimensional solution set) */
    int sweeps;          /* Ehrlich-Aberth sweeps */
    int roots_converged; /* roots whose last step was below tol (multiple roots converge only linearly) */
    long evaluations;    /* evaluations of det'/det */
    int first_pass;      /* solutions from each root's best chain */
    int unclaimed;       /* roots whose 32 chains were all polished (step 3) */
    long newton_runs;    /* Newton runs on (4) */
} mg_vgt_solve_report;

/* All solutions of (4) at one pose.  k[54]: the rotated k_ij (as above); p, q as for mg_vgt_eliminant;
 * y3[2*128] in: start points for the roots (distinct; e.g. the roots of a nearby pose: a warm start), out:
 * the Ehrlich-Aberth approximations; max_sweeps >= 1, tol > 0: of mg_roots_aberth.  Then each root's best
 * chain of back-substitution (best four if even the best fits eq 4 worse than 1e-8) is polished by Newton
 * on (4), every chain at each exact y3 found that fits to 1e-6 too (so all solutions sharing a multiple
 * root are found, each once), and, while fewer than 128, all chains of the roots no found y3 claims.
 * z[2*6*128] out: the distinct solutions (rotated half-angles x1, x2, x3, y1, y2, y3), report->found of
 * them.  report may be NULL.  Returns report->status. */
int mg_vgt_solve_all(const double *k, const double *p, const double *q, double *y3, int max_sweeps,
                     double tol, double *z, mg_vgt_solve_report *report);

/* The two halves of mg_vgt_solve_all.  Roots: Ehrlich-Aberth on the 128 roots of det (18), y3[2*128]
 * in: starts, out: roots (mg_roots_aberth's arguments and statuses; converged_mask, report may be NULL).
 * Recovery: from the 128 roots y3 (const here), the distinct solutions z as above (sweeps, roots_converged
 * and evaluations of the report are 0). */
int mg_vgt_eliminant_roots(const double *p, const double *q, double *y3, int max_sweeps, double tol,
                           int *converged_mask, mg_roots_report *report);
int mg_vgt_recover_all(const double *k, const double *y3, double *z, mg_vgt_solve_report *report);

/* Warm start along a trajectory: Newton on (4) with this pose's k[54] from each of n <= 128 solutions z[2*6*n]
 * of a nearby pose (in/out), at most max_iter steps each.  MG_OK when every row converged (relative
 * residual < 1e-9) to a different solution: with n = 128 the list is complete, no eliminant needed.
 * MG_E_NOT_CONVERGED otherwise (a row failed, or two rows met: a path jumped; solve anew).  distinct (may
 * be NULL) out: distinct converged rows.  MG_E_ARGUMENT, MG_E_INPUT (non-finite k): nothing done. */
int mg_vgt_continue_all(const double *k, long n, double *z, int max_iter, int *distinct);

/* --- One warm step along a trajectory in one call: pose -> k, continuation, the real solutions polished ---
 * The state of a pose is state[MG_VGT_STATE] = k[54] (rotated k_ij, as above) then z[2*6*128] (its 128
 * distinct solutions, rotated half-angles).  Steps: k_ij of the pose by the generated kernel, rotated by the
 * offsets (the Moebius change of variable of runtime/vgt/half_angle.py); the 128 solutions of prev continued
 * (mg_vgt_continue_all, 6 steps) from a predictor first: with t a parameter along the last step of k (prev
 * at t = 0, before at -1, before2 at -1 - <dk, k_before - k_before2> / <dk, dk>, dk = k_prev - k_before) and
 * this pose at t = a = <dk, k - k_prev> / <dk, dk> in (0, 4), the parabola through the three previous
 * solutions (before2 given, its t in (-5, -1)), then the secant through two (before given), then prev itself;
 * the rows whose angles 2 atan z + offsets all have |imaginary part| < 1e-7 polished by Newton on (3)
 * (mg_vgt_polish, 6 steps, tol 1e-13 scale); those ending with residual < 1e-9 are the real solutions,
 * sorted lexicographically by their angles rounded to 1e-9 (stable). */
enum { MG_VGT_STATE = 1590, MG_VGT_REAL_ROW = 13 };   /* 1590 = 54 + 12 * 128 */
typedef int (*mg_vgt_k_fn)(const double *pose, double *k);   /* generated: pose[16] -> k[54] (eq 4) */
typedef struct {
    const mg_vgt_model *model;          /* constraint_residual, actuator_lengths (vgt_track.h) */
    mg_vgt_k_fn biquadratic_coefficients;
    double offsets[6];                  /* half-angle offsets psi1..3, theta1..3 [rad] */
    double scale;                       /* the model's length scale: polish tol 1e-13 scale, zero length
                                           below 1e-6 scale */
} mg_vgt_warm_model;

typedef struct {
    int status;      /* MG_OK: 128 distinct solutions continued (state complete, real[] valid);
                        MG_E_NOT_CONVERGED: a path failed or two met (state's k valid, z not: solve anew);
                        MG_E_EVALUATION: the generated k failed; MG_E_ARGUMENT, MG_E_INPUT (non-finite pose,
                        k or prev): nothing valid */
    int predicted;   /* the predictor whose start converged: 3 parabola, 2 secant, 0 none (prev itself) */
    int real;        /* real solutions written to real[] and info[] */
    int near_real;   /* rows polished (near-real angles) */
    int finite_y3;   /* rows of z with finite y3 */
} mg_vgt_warm_report;

/* pose[16] (a rotation part that is a rotation; row-major 4x4); prev[MG_VGT_STATE] the previous pose's
 * state; before, before2 [MG_VGT_STATE] (may be NULL) the two before it; state[MG_VGT_STATE] out.  real[13*128] out:
 * per real solution, in sorted order, angles[6] (psi1..3, theta1..3, wrapped to (-pi, pi]), lengths l1..l6
 * [6], residual of (3) [1]; info[2*128] out: per real solution the row of z it came from, then the bit
 * mask of its actuators shorter than 1e-6 scale (bit t: l_{t+1}; nonzero: infeasible).  report not NULL.
 * Returns report->status. */
int mg_vgt_warm_step(const mg_vgt_warm_model *wm, const double *pose, const double *prev, const double *before,
                     const double *before2, double *state, double *real, int *info, mg_vgt_warm_report *report);

/* --- Cold start without the eliminant: a parameter homotopy from the 128 solutions of another pose ------
 * H(z, t) = (1 - t) g F0(z) + t F1(z), F0, F1 the biquadratics (4) of k0, k1 (each equation scaled to
 * max |k| = 1), g a fixed complex constant (the gamma trick: for all but finitely many g the paths do not
 * meet for t in [0, 1), so the 128 nonsingular solutions of F0 go to all solutions of F1).  Each path:
 * RK4 predictor on dz/dt = -H_z^-1 H_t, Newton corrector (O(6) solves: the Jacobian of (4) is a 6-cycle),
 * adaptive step (100 steps at most); then Newton on (4) with k1.  Paths that fail or end on the same
 * solution as another are tracked again with smaller steps (twice at most; not when more than 32 are). */
typedef struct {
    int status;          /* MG_OK: 128 distinct solutions; MG_E_NOT_CONVERGED: fewer (found);
                            MG_E_ARGUMENT, MG_E_INPUT (non-finite k or z0, an equation of k all zero) */
    int found;           /* distinct solutions written to z */
    int failed;          /* paths that did not end on a solution of (4) with k1 */
    int retracked;       /* path trackings after the first 128 */
    long steps;          /* predictor-corrector steps, all paths */
    long rejected;       /* of them, steps that were rejected (and halved) */
    long evaluations;    /* evaluations of H and its derivatives */
} mg_vgt_homotopy_report;

/* k0[54], k1[54]: rotated k_ij of the start and target poses; z0[2*6*128]: the 128 distinct solutions of
 * (4) at k0 (rotated half-angles, as mg_vgt_solve_all gives them).  z[2*6*128] out: the distinct solutions
 * at k1, report->found of them.  report may be NULL.  Returns report->status. */
int mg_vgt_solve_homotopy(const double *k0, const double *z0, const double *k1, double *z,
                          mg_vgt_homotopy_report *report);
/* cdef-end */
#endif
