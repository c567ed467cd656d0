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
#ifndef MG_VGT_TRACK_H
#define MG_VGT_TRACK_H
#include "mg_status.h"

/* cdef-begin */
/* Generated kernels (derive/vgt.py) of model m: m_constraint_residual, m_fk_residual, m_actuator_lengths. */
typedef int (*mg_vgt_constraint_fn)(const double *pose, const double *angles, double *residual,
                                    double *jacobian);                 /* residual[6] mm, jacobian[36] */
typedef int (*mg_vgt_fk_fn)(const double *pose, const double *angles, const double *target,
                            double *residual, double *jacobian);       /* residual[12], jacobian[144] */
typedef int (*mg_vgt_lengths_fn)(const double *angles, double *lengths);  /* lengths[6] */

/* Bounds of the arguments (MG_E_ARGUMENT above): Newton iterations per call, poses per mg_vgt_track. */
enum { MG_VGT_MAX_ITER = 10000, MG_VGT_MAX_TRACK = 100000000 };

typedef struct {
    mg_vgt_constraint_fn constraint_residual;
    mg_vgt_fk_fn fk_residual;
    mg_vgt_lengths_fn actuator_lengths;
} mg_vgt_model;

typedef struct {
    int status;        /* MG_OK, MG_E_ARGUMENT, MG_E_NOT_CONVERGED, MG_E_EVALUATION, or MG_E_SINGULAR
                          (singular Jacobian: a branch point, tracking cannot continue); mg_status.h */
    int iterations;    /* Newton iterations used */
    double residual;   /* max |residual| at the answer, model length units */
} mg_vgt_report;

/* One tracking step: pose[16] of this cycle; angles[6] in: previous solution, out: this one;
 * lengths[6] out (may be NULL). Converged when max |residual| < tol (model units). Returns report->status. */
int mg_vgt_track_step(const mg_vgt_model *model, const double *pose, double *angles, double *lengths,
                      int max_iter, double tol, mg_vgt_report *report);

/* Track a trajectory of n poses (poses[16*n]): angles[6*n] out, angles_start[6] the solution at the start;
 * from the second step on, Newton starts from the secant predictor q + (q - q_prev) (kept if it moved at
 * most twice the last step) and falls back to q itself, so a near-singular stretch is stepped over on the
 * same branch;
 * lengths[6*n] out (may be NULL); reports[n] out (may be NULL). Returns the number of steps that converged. */
long mg_vgt_track(const mg_vgt_model *model, long n, const double *poses, const double *angles_start,
                  double *angles, double *lengths, int max_iter, double tol, mg_vgt_report *reports);

/* Forward kinematics: lengths[6] wanted; pose[16] and angles[6] in: start (e.g. the previous cycle),
 * out: the answer. Returns report->status. */
int mg_vgt_forward(const mg_vgt_model *model, const double *lengths, double *pose, double *angles,
                   int max_iter, double tol, mg_vgt_report *report);
/* Forward kinematics that stays on the assembly it starts on: continuation in the lengths from those of
 * angles[6] (the start's own, by model->actuator_lengths, not NULL) to lengths[6], in substeps (1..1000)
 * equal steps, each solved by mg_vgt_forward from the previous one; a step that fails or moves an angle by
 * 0.5 rad or more is halved (down to 1/64 of a step).  pose[16], angles[6] in: a solution of the start,
 * out (on MG_OK and MG_E_SINGULAR): the answer.  report->iterations: Newton iterations in all.  Returns
 * report->status: MG_OK; MG_E_SINGULAR: the lengths were reached, but the determinant of the FK Jacobian
 * changed sign on the way (an FK singularity, where two assemblies meet, was passed: the answer may be on
 * another assembly than the start's); MG_E_NOT_CONVERGED: the lengths cannot be reached continuously
 * from the start; MG_E_ARGUMENT, MG_E_INPUT, MG_E_EVALUATION. */
int mg_vgt_forward_path(const mg_vgt_model *model, const double *lengths, double *pose, double *angles,
                        int substeps, int max_iter, double tol, mg_vgt_report *report);
/* Newton on (3) at one pose[16] from each of n rows of angles[6n] (in/out, wrapped to (-pi, pi] at the
 * end), at most max_iter steps or until max |residual| < tol; residual[n] out: max |residual| at the end
 * (+inf if it could not be evaluated); lengths[6n] out (may be NULL): l1..l6 at the end (NaN if not
 * evaluated).  A row that does not converge is left where it stopped (check residual).  Returns MG_OK,
 * MG_E_ARGUMENT or MG_E_INPUT (non-finite pose). */
int mg_vgt_polish(const mg_vgt_model *model, const double *pose, long n, double *angles, double *lengths,
                  double *residual, int max_iter, double tol);
/* cdef-end */

#endif
