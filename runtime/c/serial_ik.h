/* Numeric inverse kinematics for serial arms (kind `serial`), over generated forward kinematics and Jacobian.
 *
 * Levenberg-Marquardt (damped least squares) with Nielsen's adaptive damping on a gain ratio, joint limits
 * respected (revolute joints whose range spans 2 pi wrap, other joints are clamped, and joints pushed against
 * a limit leave the step), position only (3 residuals) or full pose (6: position, then the orientation error as
 * the rotation vector log(R_target R^T) in the base frame), deterministic restarts from uniform samples of the
 * joint box drawn from a fixed seed (an attempt stalled in a local minimum ends early).
 * For redundant position problems (n > 3) with `nearest` set, the converged solution is moved along the solution
 * manifold to the point nearest the seed configuration (Gauss-Newton on min |q - q_seed|^2 s.t. p(q) = p_target,
 * angle differences wrapped), keeping only iterates that still meet the position tolerance.
 *
 * Embeddable C99: fixed-size stack arrays (n <= MG_SERIAL_IK_MAX_JOINTS), no malloc, no mutable statics, libm only.
 * Outputs are always finite: on failure q_out holds the best configuration found.
 * Units: lengths in the model's units, angles in radians.
 */
#ifndef MG_SERIAL_IK_H
#define MG_SERIAL_IK_H

#include <stdint.h>

#include "mg_real.h"
#include "mg_status.h"
#include "rng.h"

/* Embedded knobs (define before including, or on the command line):
 *   MG_SERIAL_IK_MAX_JOINTS  largest n accepted (default 16); the stack use of a solve grows as its square.
 *   MG_SERIAL_IK_UNROLL      1: force-inline the fixed-size 6-joint kernels and unroll their loops (GCC >= 8;
 *                            faster, 1.6 times the code at -O2); 0: plain loops. Default 1, but 0 under -Os
 *                            (__OPTIMIZE_SIZE__).
 *   MG_REAL_FLOAT            single precision (mg_real.h): every mg_real below is a float. */
#ifndef MG_SERIAL_IK_MAX_JOINTS
#define MG_SERIAL_IK_MAX_JOINTS 16
#endif

#ifdef __cplusplus
extern "C" {
#endif

/* cdef-begin */
/* (runtime/native.py declares the headers this one includes first) */
/* Ranges of the options (MG_E_ARGUMENT outside) and the hard bound on the LM iterations of one solve (the search
 * stops there and reports the best point found): every loop of a solve is bounded. */
enum { MG_SERIAL_IK_MAX_ITER = 1000, MG_SERIAL_IK_MAX_RESTARTS = 1000, MG_SERIAL_IK_MAX_ITERATIONS = 1000000,
       MG_SERIAL_IK_MAX_BATCH = 100000000 };

/* Generated kernels: q[n] -> T[16] (fk_pose, row-major 4x4), p[3] (fk_position) or J[6*n] (jacobian_geometric,
 * row-major, linear rows first, base frame). Return 0, 1 if an input is non-finite, 2 if an output is. */
typedef int (*mg_kernel_fn)(const mg_real *q, mg_real *out);
/* Generated fk_pose_jacobian: q[n] -> T[16] and J[6*n] in one call (shared trigonometry). */
typedef int (*mg_pose_jacobian_fn)(const mg_real *q, mg_real *T, mg_real *J);

typedef struct {
    int n;                      /* joints, 1..MG_SERIAL_IK_MAX_JOINTS */
    mg_kernel_fn fk_pose;       /* required for mg_serial_ik_solve */
    mg_kernel_fn fk_position;   /* required for the ALO objective */
    mg_kernel_fn jacobian;      /* required for mg_serial_ik_solve */
    const mg_real *lower;        /* [n] joint limits, finite */
    const mg_real *upper;        /* [n] */
    const int *revolute;        /* [n] 1 revolute (rad), 0 prismatic (length) */
    mg_pose_jacobian_fn fk_pose_jacobian;   /* optional (NULL: fk_pose and jacobian separately); when set, every
                                             * trial point is evaluated with it and its J reused when accepted */
    /* optional seed table (n_seeds 0 or NULL arrays: none): n_seeds configurations seed_q[n_seeds * n] within
     * the limits and their poses seed_pose[n_seeds * 16] (fk_pose, row-major 4x4). For pose problems, and for
     * position problems without `nearest`, the first attempt starts from whichever of q_seed and the table
     * entries is nearest the target in pose space (|p - p_k|^2 + L^2 (3 - trace(R_target^T R_k)), L the
     * orientation weight), the restarts from the next-nearest, then from random samples. */
    int n_seeds;
    const mg_real *seed_q;
    const mg_real *seed_pose;
} mg_serial_ik_robot;

typedef struct {
    int max_iter;               /* accepted LM steps per attempt, 1..MG_SERIAL_IK_MAX_ITER (default 30; up to 4x
                                 * while each halves the cost; an attempt also ends after 3 accepted steps in a
                                 * row of < 1 % each) */
    int max_restarts;           /* further attempts from sampled configurations, 0..MG_SERIAL_IK_MAX_RESTARTS
                                 * (default 30) */
    mg_real tol_position;        /* success when |p - p_target| < this, model units, finite > 0 (default 1e-11, float 5.4e-3) */
    mg_real tol_orientation;     /* and, for poses, |rotation vector| < this, rad, finite > 0 (default 1e-11, float 5.4e-3) */
    mg_real damping;             /* initial damping relative to the mean of diag(J^T J), in (0, 1e10] (default
                                 * 0.1) */
    int nearest;                /* position problems with n > 3: return the solution nearest the seed (default 1);
                                 * 0 or 1 */
    uint64_t restart_seed;      /* seed of the restart samples (default 0) */
} mg_serial_ik_options;

typedef struct {
    int success;                /* 1 if the tolerances were met */
    int status;                 /* MG_OK, MG_E_ARGUMENT, MG_E_NOT_CONVERGED or MG_E_EVALUATION (mg_status.h) */
    int iterations;             /* LM iterations over all attempts (plus nearest-solution iterations) */
    int attempts;               /* 1 + restarts used */
    mg_real position_error;      /* |p - p_target|, model units */
    mg_real orientation_error;   /* rotation angle of R_target R^T, rad (0 for position problems) */
} mg_serial_ik_result;

/* options must not be NULL (NULL: nothing is done). */
void mg_serial_ik_default_options(mg_serial_ik_options *options);

/* Solve one target. dim 3: target[3] is a position; dim 6: target[16] a row-major 4x4 pose.
 * q_seed[n] is the start (and the configuration to stay near; a non-finite entry starts mid-range), q_out[n] the
 * answer. robot, target, q_seed and q_out must not be NULL; options may be NULL (the defaults); result may be
 * NULL (not written). Returns result->status: MG_E_ARGUMENT for a NULL pointer, an invalid robot (n, limits not
 * finite or lower > upper, missing fk_pose or jacobian), dim not 3 or 6, a non-finite target, a pose that is not
 * a rigid transform, or an option out of its range (q_out then holds the projected seed if it could be read). */
int mg_serial_ik_solve(const mg_serial_ik_robot *robot, const mg_serial_ik_options *options, int dim, const mg_real *target,
                const mg_real *q_seed, mg_real *q_out, mg_serial_ik_result *result);

/* count targets back to back (3 or 16 numbers each); q_seeds holds count*n numbers when seed_stride is n, or
 * one configuration for all when it is 0. robot, targets, q_seeds and q_out must not be NULL; options and results
 * may be NULL. Returns the number of successes, or -MG_E_ARGUMENT (nothing solved) for a NULL pointer, an
 * invalid robot, dim or options, count outside 0..MG_SERIAL_IK_MAX_BATCH, or seed_stride not 0 or n. */
long mg_serial_ik_solve_batch(const mg_serial_ik_robot *robot, const mg_serial_ik_options *options, int dim, long count,
                       const mg_real *targets, const mg_real *q_seeds, long seed_stride, mg_real *q_out,
                       mg_serial_ik_result *results);

/* Rotation vector w[3] (axis times angle, angle in [0, pi]) of the row-major 3x3 rotation R[9]; neither may be
 * NULL (MG_E_ARGUMENT). Returns MG_OK, MG_E_INPUT (R not finite, w not written) or MG_E_OUTPUT (R far from a
 * rotation; w not finite). */
int mg_rotation_vector(const mg_real *R, mg_real *w);

/* The same of a rotation E[9] near enough to one (a residual: finite, as FK's): near the identity (angle below
 * 0.03 rad) by a series in vee(E - E^T) / 2, without a square root or atan2; elsewhere mg_rotation_vector. */
void mg_rotation_error(const mg_real *E, mg_real *w);

/* cdef-end */

#ifdef __cplusplus
}
#endif

#endif
