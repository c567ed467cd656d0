/* Numeric inverse kinematics of serial arms; see serial_ik.h. */
#include "serial_ik.h"

#include <math.h>
#include <stddef.h>

#define MAXN MG_SERIAL_IK_MAX_JOINTS
#define TWO_PI MG_R(6.283185307179586476925)
/* An attempt whose last STALL_STEPS accepted steps each kept more than STALL_RATIO of the cost is at (or crawling
 * into) a local minimum with a nonzero residual: it ends, and the next restart begins sooner. */
#define STALL_RATIO MG_R(0.99)
#define STALL_STEPS 3
/* Default tolerances: 1e-11 in double; in single precision the same multiple of the machine epsilon
 * (45000 eps = 5.4e-3), which a float evaluation of a metre- or millimetre-sized arm can meet. */
#ifdef MG_REAL_FLOAT
#define MG_SERIAL_IK_DEFAULT_TOL 5.4e-3f
#else
#define MG_SERIAL_IK_DEFAULT_TOL 1e-11
#endif

/* MG_SERIAL_IK_UNROLL (serial_ik.h): GCC force-inlines the fixed-size copies of the kernels and unrolls them */
#ifndef MG_SERIAL_IK_UNROLL
#ifdef __OPTIMIZE_SIZE__
#define MG_SERIAL_IK_UNROLL 0
#else
#define MG_SERIAL_IK_UNROLL 1
#endif
#endif

typedef struct {
    const mg_serial_ik_robot *robot;
    int dim;               /* 3 or 6 residuals */
    mg_real p_target[3];
    mg_real R_target[9];
    mg_real scale;          /* weight of the orientation rows (a length), so both parts share units */
    int wraps[MAXN];       /* revolute joint whose range spans a full turn: its angle wraps */
} problem;

typedef struct {
    mg_real q[MAXN];
    mg_real e[6];           /* weighted residual */
    mg_real cost;           /* |e|^2 / 2 */
    mg_real position_error, orientation_error;
    int has_jacobian;      /* J holds the weighted Jacobian at q */
    mg_real J[6 * MAXN];
} state;

void mg_serial_ik_default_options(mg_serial_ik_options *o)
{
    if (!o) return;
    o->max_iter = 30;
    o->max_restarts = 30;
    o->tol_position = MG_SERIAL_IK_DEFAULT_TOL;
    o->tol_orientation = MG_SERIAL_IK_DEFAULT_TOL;
    o->damping = MG_R(1e-1);
    o->nearest = 1;
    o->restart_seed = 0;
}

static mg_real norm(const mg_real *v, int n)
{
    mg_real s = MG_R(0.0);
    int i;
    for (i = 0; i < n; ++i) s += v[i] * v[i];
    return MG_SQRT(s);
}

/* ---- rotations ----------------------------------------------------------------------------------------------- */

int mg_rotation_vector(const mg_real *R, mg_real *w)
{
    /* Shepperd's quaternion from the largest of (trace, diagonal), then w = 2 atan2(|v|, s) v / |v|. */
    mg_real tr, q[4], vn, angle, f;
    int i;
    if (!R || !w) return MG_E_ARGUMENT;
    for (i = 0; i < 9; ++i)
        if (!isfinite(R[i])) return MG_E_INPUT;
    tr = R[0] + R[4] + R[8];
    if (tr >= R[0] && tr >= R[4] && tr >= R[8]) {
        mg_real s = MG_R(2.0) * MG_SQRT(MG_R(1.0) + tr);
        q[0] = MG_R(0.25) * s;
        q[1] = (R[7] - R[5]) / s;
        q[2] = (R[2] - R[6]) / s;
        q[3] = (R[3] - R[1]) / s;
    } else if (R[0] >= R[4] && R[0] >= R[8]) {
        mg_real s = MG_R(2.0) * MG_SQRT(MG_R(1.0) + R[0] - R[4] - R[8]);
        q[0] = (R[7] - R[5]) / s;
        q[1] = MG_R(0.25) * s;
        q[2] = (R[1] + R[3]) / s;
        q[3] = (R[2] + R[6]) / s;
    } else if (R[4] >= R[8]) {
        mg_real s = MG_R(2.0) * MG_SQRT(MG_R(1.0) + R[4] - R[0] - R[8]);
        q[0] = (R[2] - R[6]) / s;
        q[1] = (R[1] + R[3]) / s;
        q[2] = MG_R(0.25) * s;
        q[3] = (R[5] + R[7]) / s;
    } else {
        mg_real s = MG_R(2.0) * MG_SQRT(MG_R(1.0) + R[8] - R[0] - R[4]);
        q[0] = (R[3] - R[1]) / s;
        q[1] = (R[2] + R[6]) / s;
        q[2] = (R[5] + R[7]) / s;
        q[3] = MG_R(0.25) * s;
    }
    if (q[0] < MG_R(0.0)) { q[0] = -q[0]; q[1] = -q[1]; q[2] = -q[2]; q[3] = -q[3]; }
    vn = MG_SQRT(q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    angle = MG_R(2.0) * MG_ATAN2(vn, q[0]);
    f = vn > MG_REAL_TINY ? angle / vn : MG_R(2.0) / q[0];
    w[0] = f * q[1];
    w[1] = f * q[2];
    w[2] = f * q[3];
    return isfinite(w[0]) && isfinite(w[1]) && isfinite(w[2]) ? MG_OK : MG_E_OUTPUT;
}

/* ---- joints ------------------------------------------------------------------------------------------------- */

static int spans_turn(const mg_serial_ik_robot *r, int j)
{
    return r->revolute[j] && r->upper[j] - r->lower[j] >= TWO_PI - MG_R(1e-9);
}

/* Bring q into the joint limits: wrapping joints modulo 2 pi, the others clamped. Returns 1 if a joint was
 * clamped (the step then differs from the one computed). */
static int project(const problem *pb, mg_real *q)
{
    const mg_serial_ik_robot *r = pb->robot;
    int j, clamped = 0;
    for (j = 0; j < r->n; ++j) {
        if (pb->wraps[j]) {
            mg_real top = r->lower[j] + TWO_PI;
            if (q[j] < r->lower[j] || q[j] >= top) {
                q[j] = r->lower[j] + MG_FMOD(q[j] - r->lower[j], TWO_PI);
                if (q[j] < r->lower[j]) q[j] += TWO_PI;
            }
            if (q[j] > r->upper[j]) q[j] = r->upper[j];
        } else if (q[j] > r->upper[j]) {
            q[j] = r->upper[j];
            clamped = 1;
        } else if (q[j] < r->lower[j]) {
            q[j] = r->lower[j];
            clamped = 1;
        }
    }
    return clamped;
}

/* a - b, angles of wrapping joints reduced to [-pi, pi]. */
static void difference(const problem *pb, const mg_real *a, const mg_real *b, mg_real *d)
{
    int j;
    for (j = 0; j < pb->robot->n; ++j) {
        d[j] = a[j] - b[j];
        if (pb->wraps[j] && MG_FABS(d[j]) > MG_R(0.5) * TWO_PI) d[j] -= TWO_PI * MG_FLOOR(d[j] / TWO_PI + MG_R(0.5));
    }
}

/* ---- residuals ---------------------------------------------------------------------------------------------- */

/* Rotation vector of E (row-major 3x3 rotation): near the identity (angle < 0.03 rad) w = v asin|v| / |v| with
 * v = vee(E - E^T) / 2 = sin(angle) axis, by its series (exact to rounding there: the first term left out is
 * below 1e-16 relative), elsewhere mg_rotation_vector. */
void mg_rotation_error(const mg_real *E, mg_real *w)
{
    mg_real v0 = MG_R(0.5) * (E[7] - E[5]), v1 = MG_R(0.5) * (E[2] - E[6]), v2 = MG_R(0.5) * (E[3] - E[1]);
    mg_real s2 = v0 * v0 + v1 * v1 + v2 * v2;
    if (s2 < MG_R(1e-3) && E[0] + E[4] + E[8] > MG_R(1.0)) {   /* cos(angle) > 0: angle = asin(|v|) */
        mg_real f = MG_R(1.0) + s2 * (MG_R(1.0) / MG_R(6.0) + s2 * (MG_R(3.0) / MG_R(40.0) + s2 * (MG_R(5.0) / MG_R(112.0) + s2 * (MG_R(35.0) / MG_R(1152.0)))));
        w[0] = f * v0;
        w[1] = f * v1;
        w[2] = f * v2;
    } else {
        mg_rotation_vector(E, w);
    }
}

/* Weight the orientation rows of s->J (fresh from the model) by pb->scale. */
static void weight_jacobian(const problem *pb, state *s)
{
    int i, n = pb->robot->n;
    if (pb->dim == 6 && pb->scale != MG_R(1.0))
        for (i = 3 * n; i < 6 * n; ++i) s->J[i] *= pb->scale;
    s->has_jacobian = 1;
}

/* Make s->J the weighted Jacobian of the residual's negative at s->q (rows 0..dim-1). For the orientation rows
 * this is J_omega, exact at a solution (d log(R_target R^T) = -Jr^-1(phi) J_omega dq and Jr^-1(0) = I); using
 * the exact Jr^-1 far from the solution did not reduce the iterations on the benchmark, so it is left out.
 * Returns 0, or 1 if the model failed. */
static int jacobian(const problem *pb, state *s)
{
    if (s->has_jacobian) return 0;
    if (pb->robot->jacobian(s->q, s->J) != 0) return 1;
    weight_jacobian(pb, s);
    return 0;
}

static int converged(const problem *pb, const mg_serial_ik_options *o, const state *s)
{
    return s->position_error < o->tol_position && (pb->dim == 3 || s->orientation_error < o->tol_orientation);
}

/* ---- Levenberg-Marquardt ------------------------------------------------------------------------------------ */

/* The dense kernels and the LM attempt (serial_ik_kernels.h), under MG_SERIAL_IK_UNROLL with GCC twice: K(x) =
 * x_fixed, called with the sizes of the 6-joint pose (6 x 6) and position (3 x 6) problems as constants,
 * force-inlined and fully unrolled; x_any, plain loops, for any other size. (The unroll pragma on the loops of
 * copies with run-time sizes made the -O2 object 169 kB and its compile 12 s, against 26 kB and 2.5 s.)
 * Otherwise once, as x_any, and FIXED(x) is that copy. */
#if MG_SERIAL_IK_UNROLL && defined(__GNUC__) && !defined(__clang__) && __GNUC__ >= 8
#define KERNEL static inline __attribute__((always_inline))
#define UNROLL _Pragma("GCC unroll 16")
#define K(name) name##_fixed
#include "serial_ik_kernels.h"
#undef KERNEL
#undef UNROLL
#undef K
#define FIXED(name) name##_fixed
#define KERNEL static
#else
#define FIXED(name) name##_any
#define KERNEL static inline
#endif
#define UNROLL
#define K(name) name##_any
#include "serial_ik_kernels.h"
#undef KERNEL
#undef UNROLL
#undef K

static int normal_matrix(const mg_real *J, int m, int n, mg_real *G)
{
    if (m == 6 && n == 6) return FIXED(normal_matrix_mn)(J, 6, 6, G);
    if (m == 3 && n == 6) return FIXED(normal_matrix_mn)(J, 3, 6, G);
    return normal_matrix_mn_any(J, m, n, G);
}

static int damped_step(const mg_real *J, int m, int n, const mg_real *G, const mg_real *r, mg_real lambda, mg_real *dq)
{
    if (m == 6 && n == 6) return FIXED(damped_step_mn)(J, 6, 6, G, r, lambda, dq);
    if (m == 3 && n == 6) return FIXED(damped_step_mn)(J, 3, 6, G, r, lambda, dq);
    return damped_step_mn_any(J, m, n, G, r, lambda, dq);
}

static int evaluate(const problem *pb, state *s, int want_jacobian)
{
    return evaluate_mn_any(pb, s, want_jacobian, NULL, pb->dim, pb->robot->n);
}

static int levenberg_marquardt(const problem *pb, const mg_serial_ik_options *o, state *s, int *iterations)
{
    int m = pb->dim, n = pb->robot->n;
    if (m == 6 && n == 6) return FIXED(lm_attempt)(pb, o, s, iterations, 6, 6);
    if (m == 3 && n == 6) return FIXED(lm_attempt)(pb, o, s, iterations, 3, 6);
    return lm_attempt_any(pb, o, s, iterations, m, n);
}

/* One step on a position problem from cur: towards q_seed along the linearised solution manifold,
 * dq = d + J+ (e - J d) with d = q_seed - q, or (q_seed NULL) the Newton step dq = J+ e. The step is limited to
 * 0.5 in norm. Returns the step length, or -1 if the model failed. */
static mg_real manifold_step(const problem *pb, const mg_real *q_seed, state *cur)
{
    int n = pb->robot->n, i, j;
    mg_real G[MAXN * MAXN], d[MAXN], dq[MAXN], res[3], step, scale = MG_R(1.0);
    const mg_real *J = cur->J;
    if (jacobian(pb, cur)) return -MG_R(1.0);
    normal_matrix(J, 3, n, G);
    for (i = 0; i < 3; ++i) res[i] = cur->e[i];
    if (q_seed) {
        difference(pb, q_seed, cur->q, d);
        for (i = 0; i < 3; ++i)
            for (j = 0; j < n; ++j) res[i] -= J[i * n + j] * d[j];
    }
    if (!damped_step(J, 3, n, G, res, MG_R(1e-14) * (G[0] + G[4] + G[8]) + MG_REAL_TINY, dq)) return -MG_R(1.0);
    if (q_seed)
        for (j = 0; j < n; ++j) dq[j] += d[j];
    step = norm(dq, n);
    if (step > MG_R(0.5)) scale = MG_R(0.5) / step;
    for (j = 0; j < n; ++j) cur->q[j] += scale * dq[j];
    project(pb, cur->q);
    return evaluate(pb, cur, 1) ? -MG_R(1.0) : scale * step;
}

/* Move a converged position solution along the solution manifold to the point nearest q_seed (Gauss-Newton on
 * min |q - q_seed|^2 s.t. p(q) = p_target), then back onto the manifold by Newton steps. The result replaces
 * the LM solution only if it meets the tolerance and is nearer the seed. */
static void nearest_solution(const problem *pb, const mg_serial_ik_options *o, const mg_real *q_seed, state *s,
                             int *iterations)
{
    int n = pb->robot->n, k;
    mg_real d[MAXN], d_new, d_old, step = MG_R(1.0);
    state cur = *s;

    for (k = 0; k < 30 && step > MG_R(1e-9); ++k, ++*iterations)
        if ((step = manifold_step(pb, q_seed, &cur)) < MG_R(0.0)) return;
    for (k = 0; k < 10 && !converged(pb, o, &cur); ++k, ++*iterations)
        if (manifold_step(pb, NULL, &cur) < MG_R(0.0)) return;
    if (!converged(pb, o, &cur)) return;
    difference(pb, q_seed, cur.q, d);
    d_new = norm(d, n);
    difference(pb, q_seed, s->q, d);
    d_old = norm(d, n);
    if (d_new < d_old) *s = cur;
}

/* ---- seed table ---------------------------------------------------------------------------------------------- */

/* Starts kept from the seed table: the nearest entries to the target (index -1 is the caller's seed). */
#define MAX_CANDIDATES 8

typedef struct {
    int count;
    int index[MAX_CANDIDATES];
    mg_real distance[MAX_CANDIDATES];
} candidates;

/* Insert (index, d) into the sorted list if it is among the MAX_CANDIDATES nearest (ties keep the earlier). */
static void candidate_insert(candidates *c, int index, mg_real d)
{
    int i;
    if (!(d < MG_REAL_HUGE)) return;
    if (c->count == MAX_CANDIDATES && !(d < c->distance[MAX_CANDIDATES - 1])) return;
    i = c->count < MAX_CANDIDATES ? c->count++ : MAX_CANDIDATES - 1;
    for (; i > 0 && d < c->distance[i - 1]; --i) {
        c->distance[i] = c->distance[i - 1];
        c->index[i] = c->index[i - 1];
    }
    c->distance[i] = d;
    c->index[i] = index;
}

/* The table entries nearest the target, beside the seed at distance d_seed: pose distance
 * |p - p_k|^2 + L^2 (3 - trace(R_target^T R_k)) (position only for dim 3), no model evaluation. The distances
 * are computed a block at a time into a local array (a loop without branches), then the block is merged into the sorted list. */
static void nearest_seeds(const problem *pb, mg_real d_seed, candidates *c)
{
    enum { BLOCK = 64 };
    const mg_serial_ik_robot *r = pb->robot;
    const mg_real *T0 = r->seed_pose;
    mg_real d[BLOCK], w[9], base, worst;
    int k0, k, count, i, ori = pb->dim == 6;
    /* trace(R_target^T R_k) = sum_ab R_target,ab R_k,ab: 9 products with the weights L^2 R_target,ab */
    mg_real L2 = pb->scale * pb->scale;
    mg_real px = pb->p_target[0], py = pb->p_target[1], pz = pb->p_target[2];
    for (i = 0; i < 9; ++i) w[i] = ori ? L2 * pb->R_target[i] : MG_R(0.0);
    base = ori ? MG_R(3.0) * L2 : MG_R(0.0);
    c->count = 0;
    candidate_insert(c, -1, d_seed);
    for (k0 = 0; k0 < r->n_seeds; k0 += BLOCK) {
        count = r->n_seeds - k0 < BLOCK ? r->n_seeds - k0 : BLOCK;
        for (k = 0; k < count; ++k) {
            const mg_real *T = T0 + 16 * (long)(k0 + k);
            mg_real dx = px - T[3], dy = py - T[7], dz = pz - T[11];
            d[k] = dx * dx + dy * dy + dz * dz + base -
                   (w[0] * T[0] + w[1] * T[1] + w[2] * T[2] + w[3] * T[4] + w[4] * T[5] + w[5] * T[6] +
                    w[6] * T[8] + w[7] * T[9] + w[8] * T[10]);
        }
        worst = c->count < MAX_CANDIDATES ? MG_REAL_HUGE : c->distance[MAX_CANDIDATES - 1];
        for (k = 0; k < count; ++k)
            if (d[k] < worst) {
                candidate_insert(c, k0 + k, d[k]);
                if (c->count == MAX_CANDIDATES) worst = c->distance[MAX_CANDIDATES - 1];
            }
    }
}

/* ---- solve ------------------------------------------------------------------------------------------------- */

static int valid_robot(const mg_serial_ik_robot *r)
{
    int j;
    if (!r || r->n < 1 || r->n > MAXN || !r->fk_pose || !r->jacobian || !r->lower || !r->upper || !r->revolute)
        return 0;
    for (j = 0; j < r->n; ++j)   /* the range itself finite too: restarts sample lower + u (upper - lower) */
        if (!isfinite(r->lower[j]) || !isfinite(r->upper[j]) || r->lower[j] > r->upper[j] ||
            !isfinite(r->upper[j] - r->lower[j]))
            return 0;
    return 1;
}

static int valid_options(const mg_serial_ik_options *o)
{
    return o->max_iter >= 1 && o->max_iter <= MG_SERIAL_IK_MAX_ITER && o->max_restarts >= 0 &&
           o->max_restarts <= MG_SERIAL_IK_MAX_RESTARTS && o->tol_position > MG_R(0.0) && o->tol_position < MG_REAL_HUGE &&
           o->tol_orientation > MG_R(0.0) && o->tol_orientation < MG_REAL_HUGE && o->damping > MG_R(0.0) && o->damping <= MG_R(1e10) &&
           (o->nearest == 0 || o->nearest == 1);
}

/* Fill the problem from a target; 0 if the target is not finite or not a rigid transform. */
static int set_target(problem *pb, int dim, const mg_real *target)
{
    int i, a, b;
    pb->dim = dim;
    pb->scale = MG_R(1.0);
    if (dim == 3) {
        for (i = 0; i < 3; ++i) {
            if (!isfinite(target[i])) return 0;
            pb->p_target[i] = target[i];
        }
        return 1;
    }
    for (i = 0; i < 16; ++i)
        if (!isfinite(target[i])) return 0;
    if (MG_FABS(target[12]) + MG_FABS(target[13]) + MG_FABS(target[14]) + MG_FABS(target[15] - MG_R(1.0)) > MG_R(1e-9)) return 0;
    for (a = 0; a < 3; ++a) {
        pb->p_target[a] = target[a * 4 + 3];
        for (b = 0; b < 3; ++b) pb->R_target[a * 3 + b] = target[a * 4 + b];
    }
    for (a = 0; a < 3; ++a)   /* R^T R = I */
        for (b = 0; b < 3; ++b) {
            mg_real s = MG_R(0.0);
            for (i = 0; i < 3; ++i) s += pb->R_target[i * 3 + a] * pb->R_target[i * 3 + b];
            if (MG_FABS(s - (a == b)) > MG_R(1e-6)) return 0;
        }
    {
        const mg_real *R = pb->R_target;
        mg_real det = R[0] * (R[4] * R[8] - R[5] * R[7]) - R[1] * (R[3] * R[8] - R[5] * R[6]) +
                     R[2] * (R[3] * R[7] - R[4] * R[6]);
        if (det < MG_R(0.0)) return 0;
    }
    return 1;
}

/* Orientation weight: the ratio of the linear to the angular Jacobian norms at q (a length). With the fused
 * kernel its pose lands in T and its raw Jacobian in J, for the first evaluation to reuse: returns 1 then. */
static int orientation_scale(problem *pb, const mg_real *q, mg_real *T, mg_real *J)
{
    mg_real lin = MG_R(0.0), ang = MG_R(0.0), s;
    int i, n = pb->robot->n, fused = pb->robot->fk_pose_jacobian != NULL;
    pb->scale = MG_R(1.0);
    if ((fused ? pb->robot->fk_pose_jacobian(q, T, J) : pb->robot->jacobian(q, J)) != 0) return 0;
    for (i = 0; i < 3 * n; ++i) lin += J[i] * J[i];
    for (i = 3 * n; i < 6 * n; ++i) ang += J[i] * J[i];
    if (ang > MG_R(0.0) && lin > MG_R(0.0)) {
        s = MG_SQRT(lin / ang);
        pb->scale = s < MG_R(1e-6) ? MG_R(1e-6) : (s > MG_R(1e6) ? MG_R(1e6) : s);
    }
    return fused;
}

int mg_serial_ik_solve(const mg_serial_ik_robot *robot, const mg_serial_ik_options *options, int dim, const mg_real *target,
                const mg_real *q_seed, mg_real *q_out, mg_serial_ik_result *result)
{
    mg_serial_ik_options defaults;
    mg_serial_ik_result local;
    const mg_serial_ik_options *o = options;
    problem pb;
    state s, best;
    mg_rng rng;
    mg_real start[MAXN], T_start[16];
    int attempt, status = MG_E_NOT_CONVERGED, j, have_best = 0, have_start = 0, use_table;
    candidates table;

    if (!result) result = &local;
    result->success = 0;
    result->status = MG_E_ARGUMENT;
    result->iterations = 0;
    result->attempts = 0;
    result->position_error = MG_REAL_HUGE;
    result->orientation_error = dim == 6 ? MG_REAL_HUGE : MG_R(0.0);
    if (!valid_robot(robot) || (dim != 3 && dim != 6) || !target || !q_seed || !q_out) return MG_E_ARGUMENT;
    if (!o) {
        mg_serial_ik_default_options(&defaults);
        o = &defaults;
    }
    if (!valid_options(o)) return MG_E_ARGUMENT;
    pb.robot = robot;
    for (j = 0; j < robot->n; ++j) {   /* a usable start even when the seed is not */
        pb.wraps[j] = spans_turn(robot, j);
        start[j] = isfinite(q_seed[j]) ? q_seed[j] : MG_R(0.5) * (robot->lower[j] + robot->upper[j]);
    }
    project(&pb, start);
    for (j = 0; j < robot->n; ++j) q_out[j] = start[j];
    if (!set_target(&pb, dim, target)) return MG_E_ARGUMENT;
    if (dim == 6) have_start = orientation_scale(&pb, start, T_start, s.J);

    use_table = robot->n_seeds > 0 && robot->seed_q && robot->seed_pose && (dim == 6 || !o->nearest);
    table.count = 0;
    mg_rng_seed(&rng, o->restart_seed, 0);
    for (attempt = 0; attempt <= o->max_restarts; ++attempt) {
        int from = -2;   /* -2 a random sample, -1 the seed, k >= 0 table entry k */
        if (attempt == 0) from = -1;
        else if (attempt < table.count) from = table.index[attempt];
        for (j = 0; j < robot->n; ++j)
            s.q[j] = from == -1 ? start[j] : from >= 0 ? robot->seed_q[(long)from * robot->n + j]
                   : robot->lower[j] + mg_rng_uniform_real(&rng) * (robot->upper[j] - robot->lower[j]);
        if (from >= 0) {
            for (j = 0; j < robot->n; ++j)
                if (!isfinite(s.q[j])) s.q[j] = start[j];
            project(&pb, s.q);
        }
        ++result->attempts;
        /* T_start (and the raw Jacobian orientation_scale left in s.J) only for the first attempt: a restart from
         * the seed (the table's candidate list holds it) finds s.J overwritten */
        if (evaluate_mn_any(&pb, &s, 1, attempt == 0 && have_start ? T_start : NULL, dim, robot->n)) {
            status = MG_E_EVALUATION;
            continue;
        }
        if (attempt == 0 && use_table) {
            /* the seed's distance in the table's metric: 3 - trace(R_target^T R) = 2 (1 - cos angle) */
            mg_real d = s.position_error * s.position_error;
            if (dim == 6) d += pb.scale * pb.scale * MG_R(2.0) * (MG_R(1.0) - MG_COS(s.orientation_error));
            nearest_seeds(&pb, d, &table);
            if (table.index[0] >= 0) {   /* a table entry is nearer than the seed: start there */
                for (j = 0; j < robot->n; ++j) {
                    s.q[j] = robot->seed_q[(long)table.index[0] * robot->n + j];
                    if (!isfinite(s.q[j])) s.q[j] = start[j];
                }
                project(&pb, s.q);
                if (evaluate_mn_any(&pb, &s, 1, NULL, dim, robot->n)) {
                    status = MG_E_EVALUATION;
                    continue;
                }
            }
        }
        status = levenberg_marquardt(&pb, o, &s, &result->iterations);
        if (status != MG_E_EVALUATION && (!have_best || s.cost < best.cost)) {
            best = s;
            have_best = 1;
        }
        if (status == MG_OK) break;
    }
    if (!have_best) {
        result->status = MG_E_EVALUATION;
        return MG_E_EVALUATION;
    }
    if (status == MG_OK && dim == 3 && o->nearest && robot->n > 3)
        nearest_solution(&pb, o, start, &best, &result->iterations);
    for (j = 0; j < robot->n; ++j) q_out[j] = best.q[j];
    result->success = converged(&pb, o, &best);
    result->status = result->success ? MG_OK : MG_E_NOT_CONVERGED;
    result->position_error = best.position_error;
    result->orientation_error = best.orientation_error;
    return result->status;
}

long mg_serial_ik_solve_batch(const mg_serial_ik_robot *robot, const mg_serial_ik_options *options, int dim, long count,
                       const mg_real *targets, const mg_real *q_seeds, long seed_stride, mg_real *q_out,
                       mg_serial_ik_result *results)
{
    long i, successes = 0;
    int n, width = dim == 6 ? 16 : 3;
    mg_serial_ik_result local;
    if (!valid_robot(robot) || (dim != 3 && dim != 6) || !targets || !q_seeds || !q_out || count < 0 ||
        count > MG_SERIAL_IK_MAX_BATCH || (seed_stride != 0 && seed_stride != robot->n) ||
        (options && !valid_options(options)))
        return -MG_E_ARGUMENT;
    n = robot->n;
    for (i = 0; i < count; ++i) {
        mg_serial_ik_result *r = results ? results + i : &local;
        mg_serial_ik_solve(robot, options, dim, targets + i * width, q_seeds + i * seed_stride, q_out + i * n, r);
        successes += r->success;
    }
    return successes;
}
