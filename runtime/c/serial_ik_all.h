/* Every inverse-kinematics solution of a 6R arm (kind `serial`, six revolute joints), over generated code.
 *
 * derive/serial_ik6r.py writes, per model, `<model>_ik6r_coefficients` (the 14 Raghavan-Roth equations
 * (P0 + Pc cos + Ps sin) X1 = Q X2 of the split it chose, as functions of the pose) and `<model>_ik6r_last_joint`.
 * This solver: Householder QR of Q (X2 eliminated: the 6 rows of its left null space, Manocha-Canny; block by block
 * where Q's rows fall apart by the columns they touch), half-angle tangents of the two other hidden-side joints and
 * the x4 multiple -> the 12 x 12 matrix N(theta) = S0 + Sc cos theta + Ss sin theta of the hidden joint's angle;
 * det N at n = D + 1 equispaced real angles, none 0 or pi (real LU), times
 * z^(12-k) with z = e^(i theta) and divided by the spurious factors the derivation identified exactly ((z - 1)^m for
 * x^m, (z + 1)^drop for roots at x = infinity; (1 + x^2)^k is the trigonometric degree 12 - k), an inverse DFT
 * (orthogonal, well conditioned) gives the degree-D polynomial R(z) whose roots on the unit circle are the real
 * solutions (theta = arg z: a joint at pi is no special case); its real roots alone, certified simple and isolated by
 * Bernstein subdivision of the real trigonometric polynomial e^(-i D theta / 2) R, its coefficients a real DFT of
 * the samples (mg_roots_trig_real, roots.h), or
 * where that cannot certify them (a near-multiple root, a complex pair near the circle) all roots by Ehrlich-Aberth
 * (roots.h), which are real then decided by inclusion discs (below); per real root the
 * null vector of N(theta) (two solutions sharing the angle: the 2-D null space split by the monomials' rank-one
 * structure) -> the two other hidden-side joints, Q's QR -> two more, the last from the pose; Newton polish on the
 * full FK (generated fk_pose_jacobian, or its (cos, sin) form: the back-substitution gives the joints' cosines and
 * sines, each step turns them); de-duplication, limits flag, sort by distance to a seed. Which roots may be
 * real: the components of their Weierstrass inclusion discs (radii from the samples' rounding over each LU's pivot
 * ratio). A pose hard on the split (a component across the unit circle with a root not tried or three or more
 * roots, or one whose m roots did not give m distinct solutions) is solved again on the fallback splits
 * (`<model>_ik6r_coefficients_alt<i>`: other hidden joints) in turn until one is not hard, the solutions merged.
 * Still hard: the pose turned by +-1e-3 rad about one tool-frame axis, both solved and polished back; flagged
 * MG_IK_ALL_REPEATED unless the two turned poses were not hard and polished onto the same set of distinct,
 * non-singular solutions, T's own included.
 *
 * Embeddable C99: the caller owns the workspace (MG_SERIAL_IK_ALL_WORK_DOUBLES doubles), no malloc, no mutable
 * statics, libm only. Outputs are always finite. Units: the model's length unit, radians.
 */
#ifndef MG_SERIAL_IK_ALL_H
#define MG_SERIAL_IK_ALL_H

#include "mg_status.h"

/* cdef-begin */
enum {
    MG_SERIAL_IK_ALL_MAX = 16,                 /* real solutions of a 6R arm: at most 16 */
    MG_SERIAL_IK_ALL_MAX_ALT = 3,              /* fallback splits at most (derive/serial_ik6r.py MAX_ALTERNATES) */
    MG_SERIAL_IK_ALL_WORK_DOUBLES = 3072       /* workspace size, doubles */
};

/* result->flags: hard poses reported plainly (several may be set) */
enum {
    MG_IK_ALL_REPEATED = 1,     /* a multiple root left unresolved: M is (nearly) singular of corank >= 2 at a
                                 * real root, or a root cluster across the unit circle, on every split, and the
                                 * pose turned both ways does not explain the set; some solutions sharing the
                                 * hidden angle may be lost (a resolved pair is not flagged) */
    MG_IK_ALL_SINGULAR = 2,     /* a solution is at a singular configuration within rounding (the Jacobian's
                                 * relative LU pivot below 1e-6 there), or two polished points of one solution
                                 * near one were merged: a double solution (a fold) may count once or be missed */
    MG_IK_ALL_DEGENERATE = 8,   /* a continuum of solutions: det M vanishes for every x at this pose on every
                                 * split and a solution found has a rank-deficient Jacobian (or no perturbed
                                 * pose could be solved either); the solutions returned are a sample (Newton
                                 * from the seed and from the solutions of slightly rotated poses), not the
                                 * set. (A split whose M is singular at every x although the pose has finitely
                                 * many solutions, e.g. a tool z axis parallel to the base's, is no continuum:
                                 * its solutions come from the rotated poses, polished, unflagged.) */
    MG_IK_ALL_DROPPED = 16      /* a root that may be real did not polish to a distinct solution (reported, not
                                 * returned) */
};

/* Generated kernels (see generated/<model>/<model>.h) */
typedef int (*mg_ik6r_coefficients_fn)(const double *w, double *P, double *Q, double *layout);
typedef int (*mg_ik6r_last_joint_fn)(const double *q, const double *T, double *cs);
typedef int (*mg_ik6r_pose_jacobian_fn)(const double *q, double *T, double *J);
typedef int (*mg_ik6r_pose_jacobian_cs_fn)(const double *c, const double *s, double *T, double *J);
typedef int (*mg_ik6r_last_joint_cs_fn)(const double *c, const double *s, const double *T, double *cs);

typedef struct {
    mg_ik6r_coefficients_fn coefficients;     /* required */
    mg_ik6r_last_joint_fn last_joint;         /* required */
    mg_ik6r_pose_jacobian_fn fk_pose_jacobian;   /* required: q[6] -> T[16], J[36] (geometric, base frame) */
    const double *lower;                      /* [6] joint limits, rad; nullable (then no limits) */
    const double *upper;                      /* [6]; nullable together with lower */
    double tol;                               /* a solution's position (model units) and orientation (rad)
                                               * residuals are at most this (<= 0: 1e-10) */
    int n_alt;                                /* 0..MG_SERIAL_IK_ALL_MAX_ALT fallback splits (other hidden joints; */
    mg_ik6r_coefficients_fn coefficients_alt[3];   /* <model>_ik6r_coefficients_alt<i>): while the pose is hard */
    mg_ik6r_last_joint_fn last_joint_alt[3];       /* on every split solved so far, the next is solved too */
    double reach;                             /* > 0: an upper bound of |tool position| (model units) over every
                                               * configuration, e.g. the sum of the chain's translation lengths
                                               * (runtime/serial/ik_all.py); a pose farther has no solution:
                                               * count 0, degree 0, nothing solved. <= 0 or not finite: unused */
    int every_root;                           /* 1: every root by Ehrlich-Aberth on every split, the certified
                                               * real-root path off (a cross-check; slower) */
    /* nullable (all together): the same kernels from the joints' cosines and sines (<model>_ik6r_fk_pose_jacobian_cs,
     * <model>_ik6r_last_joint_cs[_alt<i>]): the back-substitution has them, a Newton step turns them; without
     * them the angles go through libm's sin and cos in every kernel call (slower, the same solutions) */
    mg_ik6r_pose_jacobian_cs_fn fk_pose_jacobian_cs;
    mg_ik6r_last_joint_cs_fn last_joint_cs;
    mg_ik6r_last_joint_cs_fn last_joint_cs_alt[3];
} mg_serial_ik_all_robot;

typedef struct {
    double q[6];                 /* joint angles, rad: within the limits when a representative q + 2 pi k is */
    double position_error;       /* |p(q) - p_target|, model units */
    double orientation_error;    /* rotation angle of R_target R(q)^T, rad */
    int within_limits;           /* 1 if lower <= q <= upper on every joint */
} mg_serial_ik_all_solution;

typedef struct {
    int status;                  /* MG_OK, MG_E_ARGUMENT (NULL, non-finite or non-rigid pose), MG_E_EVALUATION */
    int count;                   /* distinct real solutions found (solutions[0..count-1]) */
    int flags;                   /* MG_IK_ALL_* */
    int degree;                  /* degree of the univariate solved */
    int real_roots;              /* (near-)real roots tried */
    int fallback;                /* fallback splits solved: the pose was hard (a root cluster near the unit circle,
                                  * a repeated or dropped root) on the first split and on fallback - 1 others */
    int certified;               /* splits solved whose real roots were certified directly (mg_roots_trig_real),
                                  * the complex ones not computed; the others went through every root */
    mg_serial_ik_all_solution solutions[16];   /* sorted by distance to the seed (wrapped angles) */
} mg_serial_ik_all_result;

/* All solutions of one pose T[16] (row-major 4x4). q_seed[6] nullable (then zeros): the sort key.
 * work: MG_SERIAL_IK_ALL_WORK_DOUBLES doubles, not NULL. Returns result->status. */
int mg_serial_ik_all_solve(const mg_serial_ik_all_robot *robot, const double *T, const double *q_seed,
                           double *work, mg_serial_ik_all_result *result);

/* count poses back to back (16 numbers each); q_seeds: count*6 numbers (seed_stride 6), one configuration for
 * all (seed_stride 0), or NULL. Returns the number of poses solved with status MG_OK. */
long mg_serial_ik_all_solve_batch(const mg_serial_ik_all_robot *robot, long count, const double *T,
                                  const double *q_seeds, long seed_stride, double *work,
                                  mg_serial_ik_all_result *results);
/* cdef-end */

#endif
