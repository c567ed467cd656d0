/* Forward kinematics and branch tracking of the triple-octahedron VGT (kind "vgt"), over generated kernels.
 *
 * Unknowns: angles[6] = psi1, psi2, psi3, theta1, theta2, theta3 (rad) and the pose T (row-major 4x4, model
 * length units) of the top frame in the base frame.
 *  - mg_vgt_track_step: the per-cycle step of a controller. Given the pose of this cycle and the angles of
 *    the previous one, Newton on eqs (3) (6 x 6, generated Jacobian) gives this cycle's angles on the same
 *    branch, then the actuator lengths l1..l6 to command.
 *  - mg_vgt_forward: actuator lengths -> pose. Newton on the 12 equations (3) and l_i(angles) = lengths_i
 *    over (angles, pose); the pose is updated on SE(3) as T <- T exp(xi), xi = (v, w) in the top frame.
 * Both start from the values passed in (the previous solution) and so stay on its assembly branch.
 *
 * Embeddable C99: fixed-size stack arrays, no malloc, no mutable statics, libm only.
 */
#ifndef MG_VGT_H
#define MG_VGT_H

/* cdef-begin */
/* Generated kernels (derive/vgt.py) of model m: m_constraint_residual, m_fk_residual, m_actuator_lengths. */
typedef int (*mg_vgt_constraint_fn)(const double *pose, const double *angles, double *residual,
                                    double *jacobian);                 /* residual[6] mm, jacobian[36] */
typedef int (*mg_vgt_fk_fn)(const double *pose, const double *angles, const double *target,
                            double *residual, double *jacobian);       /* residual[12], jacobian[144] */
typedef int (*mg_vgt_lengths_fn)(const double *angles, double *lengths);  /* lengths[6] */

typedef struct {
    mg_vgt_constraint_fn constraint_residual;
    mg_vgt_fk_fn fk_residual;
    mg_vgt_lengths_fn actuator_lengths;
} mg_vgt_model;

typedef struct {
    int status;        /* 0 converged, 1 invalid input, 2 not converged, 3 model evaluation failed,
                          4 singular Jacobian (a branch point: tracking cannot continue) */
    int iterations;    /* Newton iterations used */
    double residual;   /* max |residual| at the answer, model length units */
} mg_vgt_report;

/* One tracking step: pose[16] of this cycle; angles[6] in: previous solution, out: this one;
 * lengths[6] out (may be NULL). Converged when max |residual| < tol (model units). Returns report->status. */
int mg_vgt_track_step(const mg_vgt_model *model, const double *pose, double *angles, double *lengths,
                      int max_iter, double tol, mg_vgt_report *report);

/* Track a trajectory of n poses (poses[16*n]): angles[6*n] out, angles_start[6] the solution at the start;
 * lengths[6*n] out (may be NULL); reports[n] out (may be NULL). Returns the number of steps that converged. */
long mg_vgt_track(const mg_vgt_model *model, long n, const double *poses, const double *angles_start,
                  double *angles, double *lengths, int max_iter, double tol, mg_vgt_report *reports);

/* Forward kinematics: lengths[6] wanted; pose[16] and angles[6] in: start (e.g. the previous cycle),
 * out: the answer. Returns report->status. */
int mg_vgt_forward(const mg_vgt_model *model, const double *lengths, double *pose, double *angles,
                   int max_iter, double tol, mg_vgt_report *report);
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
/* cdef-end */

#endif
