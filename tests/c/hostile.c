/* Hostile calls of every runtime C entry point: NULL pointers, NaN, inf, negative sizes and huge values.
 * Built by tests/test_c_hostile.py with -fsanitize=address,undefined -fno-sanitize-recover=all together with the
 * runtime C and the generated C of the Toz arm, the triple-octahedron VGT and the disc pinching model.
 *
 *   hostile --list        the case names, one a line
 *   hostile CASE [x...]   run one case (the pinching cases read nq n1 alpha beta q0[nq] s0[2] adjust[nq+2])
 *
 * A case prints "ok CASE" and exits 0 when every call returned the documented status with finite outputs; any
 * other answer prints what was wrong and exits 1. A crash or a sanitizer report exits non-zero on its own; a
 * hang is caught by the caller's timeout. */
#include <float.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "alo.h"
#include "linalg.h"
#include "mg_status.h"
#include "pinching_sim.h"
#include "roots.h"
#include "serial_alo_study.h"
#include "serial_ik.h"
#include "serial_ik_all.h"
#include "vgt_offload.h"
#include "vgt_track.h"

#include "disc_pinching.h"
#include "toz2017_offset_wrist.h"
#include "xu2001_triple_octahedron.h"

static int failures;
static const char *current;

#define EXPECT(cond)                                                                                          \
    do {                                                                                                      \
        if (!(cond)) {                                                                                        \
            printf("FAIL %s:%d %s: %s\n", __FILE__, __LINE__, current, #cond);                                \
            ++failures;                                                                                       \
        }                                                                                                     \
    } while (0)

static const double hostile_values[] = {0.0, -0.0, 1.0, -1.0, 1e-300, 1e80, -1e80, 1e154, 1e200, 1e300, 1e308,
                                        -1e308, DBL_MAX, -DBL_MAX, DBL_MIN, 5e-324};
#define N_HOSTILE (sizeof hostile_values / sizeof hostile_values[0])

static int all_finite(const double *x, long n)
{
    long i;
    for (i = 0; i < n; ++i)
        if (!isfinite(x[i])) return 0;
    return 1;
}

static void fill(double *x, long n, double v)
{
    long i;
    for (i = 0; i < n; ++i) x[i] = v;
}

/* ---- linalg ------------------------------------------------------------------------------------------------ */

static void lu_negative_n(void)
{
    double A[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1}, b[3] = {1, 2, 3};
    EXPECT(mg_lu_solve(-3, A, b) == MG_E_ARGUMENT);
    EXPECT(mg_lu_solve(0, A, b) == MG_E_ARGUMENT);
    EXPECT(mg_lu_solve(INT_MIN, A, b) == MG_E_ARGUMENT);
    EXPECT(mg_lu_solve(INT_MAX, A, b) == MG_E_ARGUMENT);
    EXPECT(mg_lu_solve(65536, A, b) == MG_E_ARGUMENT);   /* n*n overflows an int */
    EXPECT(mg_cholesky_solve(-3, A, b) == MG_E_ARGUMENT);
    EXPECT(mg_cholesky_solve(INT_MAX, A, b) == MG_E_ARGUMENT);
}

static void linalg_null(void)
{
    double A[4] = {1, 0, 0, 1}, b[2] = {1, 1};
    EXPECT(mg_lu_solve(2, NULL, b) == MG_E_ARGUMENT);
    EXPECT(mg_lu_solve(2, A, NULL) == MG_E_ARGUMENT);
    EXPECT(mg_cholesky_solve(2, NULL, b) == MG_E_ARGUMENT);
    EXPECT(mg_cholesky_solve(2, A, NULL) == MG_E_ARGUMENT);
}

static void cholesky_nan(void)
{
    double A[4] = {2, 0, 0, 2}, b[2] = {NAN, 1};
    double A2[4] = {2, 0, NAN, 2}, b2[2] = {1, 1};
    double A3[4] = {2, 0, 0, 2}, b3[2] = {INFINITY, 1};
    double A4[4] = {1e-300, 0, 0, 1e-300}, b4[2] = {1e300, 1};   /* finite in, x overflows */
    int s;
    EXPECT(mg_cholesky_solve(2, A, b) == MG_E_INPUT);
    EXPECT(mg_cholesky_solve(2, A2, b2) == MG_E_INPUT);
    EXPECT(mg_cholesky_solve(2, A3, b3) == MG_E_INPUT);
    s = mg_cholesky_solve(2, A4, b4);
    EXPECT(s == MG_E_OUTPUT || (s == MG_OK && all_finite(b4, 2)));
}

static void lu_nonfinite(void)
{
    double A[4] = {NAN, 0, 0, 1}, b[2] = {1, 1};
    double A2[4] = {1, 0, 0, 1}, b2[2] = {INFINITY, 1};
    double A3[4] = {1, 0, 0, 1}, b3[2] = {DBL_MAX, -DBL_MAX};
    double A4[4] = {1e-300, 0, 0, 1}, b4[2] = {1e300, 1};
    int s;
    EXPECT(mg_lu_solve(2, A, b) == MG_E_INPUT);
    EXPECT(mg_lu_solve(2, A2, b2) == MG_E_INPUT);
    s = mg_lu_solve(2, A3, b3);
    EXPECT(s == MG_OK && all_finite(b3, 2));
    s = mg_lu_solve(2, A4, b4);
    EXPECT(s == MG_E_OUTPUT || s == MG_E_SINGULAR || (s == MG_OK && all_finite(b4, 2)));
}

/* ---- alo ------------------------------------------------------------------------------------------------------ */

static double sphere(const double *x, void *ctx)
{
    (void)ctx;
    return x[0] * x[0] + x[1] * x[1];
}

static double nan_objective(const double *x, void *ctx)
{
    (void)x;
    (void)ctx;
    return NAN;
}

static double alo_work[1 << 16];

static void alo_workspace_overflow(void)
{
    EXPECT(mg_alo_workspace_bytes(INT_MAX, INT_MAX) == 0);
    EXPECT(mg_alo_workspace_bytes(-1, 40) == 0);
    EXPECT(mg_alo_workspace_bytes(6, -1) == 0);
    EXPECT(mg_alo_workspace_bytes(INT_MIN, INT_MIN) == 0);
    EXPECT(mg_alo_workspace_bytes(6, 40) > 0 && mg_alo_workspace_bytes(6, 40) <= sizeof alo_work);
}

static int alo_call(double lo, double hi, int dim, int n, int T, double w_last, double *best_x, double *best_f)
{
    double lower[2], upper[2];
    mg_alo_params p;
    mg_rng rng;
    lower[0] = lower[1] = lo;
    upper[0] = upper[1] = hi;
    p.dim = dim;
    p.n_agents = n;
    p.max_iter = T;
    p.lower = lower;
    p.upper = upper;
    p.w_last = w_last;
    p.reference_code = 0;
    mg_rng_seed(&rng, 1, 0);
    return mg_alo_run(&p, sphere, NULL, &rng, alo_work, best_x, best_f, NULL);
}

static void alo_run_huge_bounds(void)
{
    double x[2] = {0, 0}, f = 0;
    int s, i;
    const double his[] = {1e308, DBL_MAX, 1e200, 1e100};
    for (i = 0; i < 4; ++i) {
        s = alo_call(-his[i], his[i], 2, 10, 10, 6.0, x, &f);
        EXPECT(s == MG_E_ARGUMENT || (s == MG_OK && all_finite(x, 2) && isfinite(f)));
    }
    s = alo_call(-1.0, 1.0, 2, 10, 10, 6.0, x, &f);
    EXPECT(s == MG_OK && all_finite(x, 2) && isfinite(f));
}

static void alo_run_bad_arguments(void)
{
    double x[2], f, lower[2] = {-1, -1}, upper[2] = {1, 1};
    mg_alo_params p = {2, 10, 10, NULL, NULL, 6.0, 0};
    mg_rng rng;
    p.lower = lower;
    p.upper = upper;
    mg_rng_seed(&rng, 1, 0);
    EXPECT(mg_alo_run(NULL, sphere, NULL, &rng, alo_work, x, &f, NULL) == MG_E_ARGUMENT);
    EXPECT(mg_alo_run(&p, NULL, NULL, &rng, alo_work, x, &f, NULL) == MG_E_ARGUMENT);
    EXPECT(mg_alo_run(&p, sphere, NULL, NULL, alo_work, x, &f, NULL) == MG_E_ARGUMENT);
    EXPECT(mg_alo_run(&p, sphere, NULL, &rng, NULL, x, &f, NULL) == MG_E_ARGUMENT);
    EXPECT(mg_alo_run(&p, sphere, NULL, &rng, alo_work, NULL, &f, NULL) == MG_E_ARGUMENT);
    EXPECT(mg_alo_run(&p, sphere, NULL, &rng, alo_work, x, NULL, NULL) == MG_E_ARGUMENT);
    EXPECT(mg_alo_run(&p, sphere, NULL, &rng, (char *)alo_work + 1, x, &f, NULL) == MG_E_ARGUMENT);
    EXPECT(alo_call(-1, 1, 0, 10, 10, 6.0, x, &f) == MG_E_ARGUMENT);
    EXPECT(alo_call(-1, 1, -5, 10, 10, 6.0, x, &f) == MG_E_ARGUMENT);
    EXPECT(alo_call(-1, 1, 2, 1, 10, 6.0, x, &f) == MG_E_ARGUMENT);
    EXPECT(alo_call(-1, 1, 2, INT_MAX, 10, 6.0, x, &f) == MG_E_ARGUMENT);
    EXPECT(alo_call(-1, 1, 2, 10, 1, 6.0, x, &f) == MG_E_ARGUMENT);
    EXPECT(alo_call(-1, 1, 2, 10, INT_MAX, 6.0, x, &f) == MG_E_ARGUMENT);   /* would run for days */
    EXPECT(alo_call(-1, 1, 2, 10, 10, NAN, x, &f) == MG_E_ARGUMENT);
    EXPECT(alo_call(-1, 1, 2, 10, 10, INFINITY, x, &f) == MG_E_ARGUMENT);
    EXPECT(alo_call(-1, 1, 2, 10, 10, -1.0, x, &f) == MG_E_ARGUMENT);
    EXPECT(alo_call(NAN, 1, 2, 10, 10, 6.0, x, &f) == MG_E_ARGUMENT);
    EXPECT(alo_call(-1, INFINITY, 2, 10, 10, 6.0, x, &f) == MG_E_ARGUMENT);
    EXPECT(alo_call(1, 1, 2, 10, 10, 6.0, x, &f) == MG_E_ARGUMENT);
    EXPECT(alo_call(1, -1, 2, 10, 10, 6.0, x, &f) == MG_E_ARGUMENT);
    {   /* an objective that is never finite: a status, a finite point */
        int s = mg_alo_run(&p, nan_objective, NULL, &rng, alo_work, x, &f, NULL);
        EXPECT(s == MG_E_EVALUATION && all_finite(x, 2));
    }
}

static void rng_null(void)
{
    mg_rng_seed(NULL, 1, 2);
    EXPECT(mg_rng_next(NULL) == 0);
    EXPECT(mg_rng_uniform(NULL) == 0.0);
}

/* ---- serial IK ------------------------------------------------------------------------------------------------- */

static double lower6[6], upper6[6];
static int revolute6[6];

static mg_serial_ik_robot toz_robot(void)
{
    mg_serial_ik_robot r;
    int j;
    memset(&r, 0, sizeof r);
    for (j = 0; j < 6; ++j) {
        lower6[j] = -3.141592653589793;
        upper6[j] = 3.141592653589793;
        revolute6[j] = 1;
    }
    r.n = 6;
    r.fk_pose = toz2017_offset_wrist_fk_pose;
    r.fk_position = toz2017_offset_wrist_fk_position;
    r.jacobian = toz2017_offset_wrist_jacobian_geometric;
    r.fk_pose_jacobian = toz2017_offset_wrist_fk_pose_jacobian;
    r.lower = lower6;
    r.upper = upper6;
    r.revolute = revolute6;
    return r;
}

static void reachable(double *p, double *T)
{
    const double q[6] = {0.3, -0.4, 0.5, 0.2, -0.6, 0.1};
    toz2017_offset_wrist_fk_position(q, p);
    if (T) toz2017_offset_wrist_fk_pose(q, T);
}

static void ik_result_null(void)
{
    mg_serial_ik_robot r = toz_robot();
    double p[3], T[16], seed[6] = {0}, q[6];
    reachable(p, T);
    EXPECT(mg_serial_ik_solve(&r, NULL, 3, p, seed, q, NULL) == MG_OK && all_finite(q, 6));
    EXPECT(mg_serial_ik_solve(&r, NULL, 6, T, seed, q, NULL) == MG_OK && all_finite(q, 6));
}

static void ik_batch_results_null(void)
{
    mg_serial_ik_robot r = toz_robot();
    double p[6], seed[6] = {0}, q[12];
    reachable(p, NULL);
    reachable(p + 3, NULL);
    EXPECT(mg_serial_ik_solve_batch(&r, NULL, 3, 2, p, seed, 0, q, NULL) == 2 && all_finite(q, 12));
}

static void ik_damping_invalid(void)
{
    mg_serial_ik_robot r = toz_robot();
    mg_serial_ik_options o;
    mg_serial_ik_result res;
    double p[3], seed[6] = {0}, q[6];
    const double bad[] = {NAN, -1.0, INFINITY, -INFINITY, 0.0, 1e300};
    size_t i;
    reachable(p, NULL);
    for (i = 0; i < sizeof bad / sizeof bad[0]; ++i) {
        mg_serial_ik_default_options(&o);
        o.damping = bad[i];
        EXPECT(mg_serial_ik_solve(&r, &o, 3, p, seed, q, &res) == MG_E_ARGUMENT && res.status == MG_E_ARGUMENT);
        EXPECT(mg_serial_ik_solve_batch(&r, &o, 3, 1, p, seed, 0, q, &res) == -MG_E_ARGUMENT);
    }
}

static void ik_options_invalid(void)
{
    mg_serial_ik_robot r = toz_robot();
    mg_serial_ik_options o;
    double p[3], seed[6] = {0}, q[6];
    int k;
    reachable(p, NULL);
    for (k = 0; k < 12; ++k) {
        mg_serial_ik_default_options(&o);
        switch (k) {
        case 0: o.max_iter = -1; break;
        case 1: o.max_iter = 0; break;
        case 2: o.max_iter = INT_MAX; break;
        case 3: o.max_restarts = -1; break;
        case 4: o.max_restarts = INT_MAX; break;
        case 5: o.tol_position = NAN; break;
        case 6: o.tol_position = -1.0; break;
        case 7: o.tol_position = INFINITY; break;
        case 8: o.tol_orientation = 0.0; break;
        case 9: o.tol_orientation = NAN; break;
        case 10: o.nearest = 7; break;
        default: o.nearest = -1; break;
        }
        EXPECT(mg_serial_ik_solve(&r, &o, 3, p, seed, q, NULL) == MG_E_ARGUMENT);
    }
    mg_serial_ik_default_options(NULL);
}

static void ik_null_and_robot(void)
{
    mg_serial_ik_robot r = toz_robot(), bad;
    double p[3], seed[6] = {0}, q[6];
    int k;
    reachable(p, NULL);
    EXPECT(mg_serial_ik_solve(NULL, NULL, 3, p, seed, q, NULL) == MG_E_ARGUMENT);
    EXPECT(mg_serial_ik_solve(&r, NULL, 3, NULL, seed, q, NULL) == MG_E_ARGUMENT);
    EXPECT(mg_serial_ik_solve(&r, NULL, 3, p, NULL, q, NULL) == MG_E_ARGUMENT);
    EXPECT(mg_serial_ik_solve(&r, NULL, 3, p, seed, NULL, NULL) == MG_E_ARGUMENT);
    EXPECT(mg_serial_ik_solve(&r, NULL, 4, p, seed, q, NULL) == MG_E_ARGUMENT);
    EXPECT(mg_serial_ik_solve(&r, NULL, -1, p, seed, q, NULL) == MG_E_ARGUMENT);
    for (k = 0; k < 11; ++k) {
        double lo[6], hi[6];
        int j;
        bad = toz_robot();
        for (j = 0; j < 6; ++j) {
            lo[j] = lower6[j];
            hi[j] = upper6[j];
        }
        bad.lower = lo;
        bad.upper = hi;
        switch (k) {
        case 0: bad.n = 0; break;
        case 1: bad.n = -1; break;
        case 2: bad.n = MG_SERIAL_IK_MAX_JOINTS + 1; break;
        case 3: bad.fk_pose = NULL; break;
        case 4: bad.jacobian = NULL; break;
        case 5: bad.lower = NULL; break;
        case 6: bad.revolute = NULL; break;
        case 7: lo[2] = NAN; break;
        case 8: hi[2] = INFINITY; break;
        case 9: lo[2] = -1e308; hi[2] = 1e308; break;   /* the range overflows */
        default: lo[2] = 1.0; hi[2] = -1.0; break;
        }
        EXPECT(mg_serial_ik_solve(&bad, NULL, 3, p, seed, q, NULL) == MG_E_ARGUMENT);
    }
}

static void ik_hostile_targets(void)
{
    mg_serial_ik_robot r = toz_robot();
    mg_serial_ik_result res;
    double seed[6] = {0}, q[6], t[16];
    size_t i;
    int s;
    for (i = 0; i < N_HOSTILE; ++i) {
        t[0] = hostile_values[i];
        t[1] = 0.5;
        t[2] = -hostile_values[i];
        s = mg_serial_ik_solve(&r, NULL, 3, t, seed, q, &res);
        EXPECT(all_finite(q, 6) && s == res.status);
        EXPECT(s == MG_OK || s == MG_E_NOT_CONVERGED || s == MG_E_EVALUATION);
        EXPECT(s != MG_OK || res.position_error < 1e-9);
    }
    t[0] = NAN;
    EXPECT(mg_serial_ik_solve(&r, NULL, 3, t, seed, q, &res) == MG_E_ARGUMENT && all_finite(q, 6));
    t[0] = INFINITY;
    EXPECT(mg_serial_ik_solve(&r, NULL, 3, t, seed, q, &res) == MG_E_ARGUMENT && all_finite(q, 6));
    for (i = 0; i < N_HOSTILE; ++i) {   /* a "pose" of hostile numbers is not a rigid transform */
        fill(t, 16, hostile_values[i]);
        s = mg_serial_ik_solve(&r, NULL, 6, t, seed, q, &res);
        EXPECT(s == MG_E_ARGUMENT && all_finite(q, 6));
    }
}

static void ik_hostile_seeds(void)
{
    mg_serial_ik_robot r = toz_robot();
    double p[3], seed[6], q[6];
    size_t i;
    int s;
    reachable(p, NULL);
    for (i = 0; i < N_HOSTILE + 3; ++i) {
        fill(seed, 6, i < N_HOSTILE ? hostile_values[i] : i == N_HOSTILE ? NAN : i == N_HOSTILE + 1 ? INFINITY
                                                                                               : -INFINITY);
        s = mg_serial_ik_solve(&r, NULL, 3, p, seed, q, NULL);
        EXPECT((s == MG_OK || s == MG_E_NOT_CONVERGED) && all_finite(q, 6));
    }
}

static void ik_batch_bad(void)
{
    mg_serial_ik_robot r = toz_robot();
    double p[3], seed[6] = {0}, q[6];
    reachable(p, NULL);
    EXPECT(mg_serial_ik_solve_batch(&r, NULL, 3, -1, p, seed, 0, q, NULL) == -MG_E_ARGUMENT);
    EXPECT(mg_serial_ik_solve_batch(&r, NULL, 3, LONG_MAX, p, seed, 0, q, NULL) == -MG_E_ARGUMENT);
    EXPECT(mg_serial_ik_solve_batch(&r, NULL, 3, 1, p, seed, 5, q, NULL) == -MG_E_ARGUMENT);
    EXPECT(mg_serial_ik_solve_batch(&r, NULL, 3, 1, p, seed, -6, q, NULL) == -MG_E_ARGUMENT);
    EXPECT(mg_serial_ik_solve_batch(&r, NULL, 3, 1, NULL, seed, 0, q, NULL) == -MG_E_ARGUMENT);
    EXPECT(mg_serial_ik_solve_batch(&r, NULL, 3, 1, p, NULL, 0, q, NULL) == -MG_E_ARGUMENT);
    EXPECT(mg_serial_ik_solve_batch(&r, NULL, 3, 1, p, seed, 0, NULL, NULL) == -MG_E_ARGUMENT);
    EXPECT(mg_serial_ik_solve_batch(NULL, NULL, 3, 1, p, seed, 0, q, NULL) == -MG_E_ARGUMENT);
    EXPECT(mg_serial_ik_solve_batch(&r, NULL, 3, 0, p, seed, 0, q, NULL) == 0);
}

static void rotation_vector_hostile(void)
{
    double R[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1}, w[3];
    size_t i;
    int s;
    EXPECT(mg_rotation_vector(NULL, w) == MG_E_ARGUMENT);
    EXPECT(mg_rotation_vector(R, NULL) == MG_E_ARGUMENT);
    EXPECT(mg_rotation_vector(R, w) == MG_OK && w[0] == 0.0);
    R[4] = NAN;
    EXPECT(mg_rotation_vector(R, w) == MG_E_INPUT);
    for (i = 0; i < N_HOSTILE; ++i) {
        fill(R, 9, hostile_values[i]);
        s = mg_rotation_vector(R, w);
        EXPECT(s == MG_E_OUTPUT || (s == MG_OK && all_finite(w, 3)));
    }
}

static void alo_study_hostile(void)
{
    mg_serial_ik_robot r = toz_robot();
    mg_alo_params p = {6, 40, 80, NULL, NULL, 6.0, 0};
    double t[3], errors[4], qb[24];
    reachable(t, NULL);
    EXPECT(mg_serial_alo_study(&r, t, &p, 1, 2, alo_work, errors, qb, NULL) == MG_OK && all_finite(errors, 2));
    EXPECT(mg_serial_alo_study(&r, t, &p, 1, -1, alo_work, errors, qb, NULL) == MG_E_ARGUMENT);
    EXPECT(mg_serial_alo_study(&r, t, &p, 1, 0, alo_work, errors, qb, NULL) == MG_E_ARGUMENT);
    EXPECT(mg_serial_alo_study(&r, t, &p, 1, INT_MAX, alo_work, errors, qb, NULL) == MG_E_ARGUMENT);
    EXPECT(mg_serial_alo_study(NULL, t, &p, 1, 2, alo_work, errors, qb, NULL) == MG_E_ARGUMENT);
    EXPECT(mg_serial_alo_study(&r, NULL, &p, 1, 2, alo_work, errors, qb, NULL) == MG_E_ARGUMENT);
    EXPECT(mg_serial_alo_study(&r, t, NULL, 1, 2, alo_work, errors, qb, NULL) == MG_E_ARGUMENT);
    EXPECT(mg_serial_alo_study(&r, t, &p, 1, 2, NULL, errors, qb, NULL) == MG_E_ARGUMENT);
    EXPECT(mg_serial_alo_study(&r, t, &p, 1, 2, alo_work, NULL, qb, NULL) == MG_E_ARGUMENT);
    EXPECT(mg_serial_alo_study(&r, t, &p, 1, 2, alo_work, errors, NULL, NULL) == MG_E_ARGUMENT);
    p.n_agents = INT_MAX;
    EXPECT(mg_serial_alo_study(&r, t, &p, 1, 2, alo_work, errors, qb, NULL) == MG_E_ARGUMENT);
    p.n_agents = 40;
    p.max_iter = INT_MAX;
    EXPECT(mg_serial_alo_study(&r, t, &p, 1, 2, alo_work, errors, qb, NULL) == MG_E_ARGUMENT);
    p.max_iter = 80;
    t[0] = NAN;
    EXPECT(mg_serial_alo_study(&r, t, &p, 1, 2, alo_work, errors, qb, NULL) == MG_E_ARGUMENT);
    t[0] = 1e308;   /* finite, unreachable: errors overflow to +inf inside; the study still ends */
    {
        int s = mg_serial_alo_study(&r, t, &p, 1, 1, alo_work, errors, qb, NULL);
        EXPECT((s == MG_OK || s == MG_E_EVALUATION) && all_finite(qb, 6));
    }
    {
        mg_serial_alo_objective ctx;
        double q[6] = {0};
        EXPECT(mg_serial_alo_position_error(q, NULL) == HUGE_VAL);
        EXPECT(mg_serial_alo_position_error(NULL, &ctx) == HUGE_VAL);
    }
}

/* ---- VGT -------------------------------------------------------------------------------------------------- */

static mg_vgt_model vgt_model(void)
{
    mg_vgt_model m;
    m.constraint_residual = xu2001_triple_octahedron_constraint_residual;
    m.fk_residual = xu2001_triple_octahedron_fk_residual;
    m.actuator_lengths = xu2001_triple_octahedron_actuator_lengths;
    return m;
}

static void vgt_track_hostile(void)
{
    mg_vgt_model m = vgt_model();
    mg_vgt_report rep;
    double pose[16] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 200, 0, 0, 0, 1}, angles[6] = {0}, lengths[6];
    size_t i;
    int s;
    EXPECT(mg_vgt_track_step(NULL, pose, angles, lengths, 20, 1e-9, &rep) == MG_E_ARGUMENT);
    EXPECT(mg_vgt_track_step(&m, NULL, angles, lengths, 20, 1e-9, &rep) == MG_E_ARGUMENT);
    EXPECT(mg_vgt_track_step(&m, pose, NULL, lengths, 20, 1e-9, &rep) == MG_E_ARGUMENT);
    s = mg_vgt_track_step(&m, pose, angles, lengths, 20, 1e-9, NULL);
    EXPECT(s != MG_E_ARGUMENT && all_finite(angles, 6));
    EXPECT(mg_vgt_track_step(&m, pose, angles, lengths, -1, 1e-9, &rep) == MG_E_ARGUMENT);
    EXPECT(mg_vgt_track_step(&m, pose, angles, lengths, INT_MAX, 1e-9, &rep) == MG_E_ARGUMENT);
    EXPECT(mg_vgt_track_step(&m, pose, angles, lengths, 20, NAN, &rep) == MG_E_ARGUMENT);
    EXPECT(mg_vgt_track_step(&m, pose, angles, lengths, 20, -1.0, &rep) == MG_E_ARGUMENT);
    for (i = 0; i < N_HOSTILE; ++i) {
        double a[6] = {0.1, 0.2, 0.3, 0.1, 0.2, 0.3}, T[16];
        memcpy(T, pose, sizeof T);
        T[3] = hostile_values[i];
        T[11] = -hostile_values[i];
        s = mg_vgt_track_step(&m, T, a, lengths, 20, 1e-9, &rep);
        EXPECT(all_finite(a, 6) && s == rep.status);
        fill(a, 6, hostile_values[i]);
        s = mg_vgt_track_step(&m, pose, a, lengths, 20, 1e-9, &rep);
        EXPECT(all_finite(a, 6) && (s != MG_OK || all_finite(lengths, 6)));
    }
    pose[3] = NAN;
    s = mg_vgt_track_step(&m, pose, angles, lengths, 20, 1e-9, &rep);
    EXPECT(s != MG_OK && all_finite(angles, 6));
    pose[3] = 0.0;
    EXPECT(mg_vgt_track(&m, -1, pose, angles, angles, NULL, 20, 1e-9, NULL) <= 0);
    EXPECT(mg_vgt_track(&m, LONG_MAX, NULL, angles, angles, NULL, 20, 1e-9, NULL) <= 0);
    EXPECT(mg_vgt_track(&m, 1, pose, NULL, angles, NULL, 20, 1e-9, NULL) <= 0);
    EXPECT(mg_vgt_track(&m, 1, pose, angles, NULL, NULL, 20, 1e-9, NULL) <= 0);
    EXPECT(mg_vgt_track(NULL, 1, pose, angles, angles, NULL, 20, 1e-9, NULL) <= 0);
}

static void vgt_forward_hostile(void)
{
    mg_vgt_model m = vgt_model();
    mg_vgt_report rep;
    double pose[16] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 200, 0, 0, 0, 1}, angles[6] = {0}, lengths[6];
    size_t i;
    int s;
    xu2001_triple_octahedron_actuator_lengths(angles, lengths);
    EXPECT(mg_vgt_forward(NULL, lengths, pose, angles, 20, 1e-9, &rep) == MG_E_ARGUMENT);
    EXPECT(mg_vgt_forward(&m, NULL, pose, angles, 20, 1e-9, &rep) == MG_E_ARGUMENT);
    EXPECT(mg_vgt_forward(&m, lengths, NULL, angles, 20, 1e-9, &rep) == MG_E_ARGUMENT);
    EXPECT(mg_vgt_forward(&m, lengths, pose, NULL, 20, 1e-9, &rep) == MG_E_ARGUMENT);
    EXPECT(mg_vgt_forward(&m, lengths, pose, angles, -1, 1e-9, &rep) == MG_E_ARGUMENT);
    EXPECT(mg_vgt_forward(&m, lengths, pose, angles, INT_MAX, 1e-9, &rep) == MG_E_ARGUMENT);
    EXPECT(mg_vgt_forward(&m, lengths, pose, angles, 20, NAN, &rep) == MG_E_ARGUMENT);
    for (i = 0; i < N_HOSTILE; ++i) {
        double l[6], T[16], a[6] = {0};
        memcpy(T, pose, sizeof T);
        fill(l, 6, hostile_values[i]);
        s = mg_vgt_forward(&m, l, T, a, 20, 1e-9, NULL);
        EXPECT(all_finite(T, 16) && all_finite(a, 6));
        (void)s;
    }
}

static void vgt_offload_hostile(void)
{
    static double k[54], y3[2 * 4], z[4 * 32 * 6 * 2], res[4 * 32 * 6], M[3 * 400], lam[2 * 8], work[16];
    double known[2] = {1, 0}, counts[1] = {1};
    size_t i;
    fill(k, 54, 1.0);
    fill(y3, 8, 0.5);
    /* sizes: negative and zero counts do nothing; NULL arrays are refused (nothing written) */
    mg_vgt_back_substitute(-1, k, y3, z, res);
    mg_vgt_back_substitute(0, k, y3, z, res);
    mg_vgt_back_substitute(1, NULL, y3, z, res);
    mg_vgt_back_substitute(1, k, NULL, z, res);
    mg_vgt_back_substitute(1, k, y3, NULL, res);
    mg_vgt_back_substitute(1, k, y3, z, NULL);
    mg_vgt_biquadratic_residual(-1, k, z, res);
    mg_vgt_biquadratic_residual(1, NULL, z, res);
    mg_vgt_biquadratic_residual(1, k, NULL, res);
    mg_vgt_biquadratic_residual(1, k, z, NULL);
    mg_vgt_newton_biquadratic(-1, k, z, 10, res);
    mg_vgt_newton_biquadratic(1, NULL, z, 10, res);
    mg_vgt_newton_biquadratic(1, k, NULL, 10, res);
    mg_vgt_newton_biquadratic(1, k, z, 10, NULL);
    mg_vgt_newton_biquadratic(1, k, z, -5, res);
    EXPECT(mg_vgt_det_refine(1, 2, 3, NULL, lam, 10, work) < 0);
    EXPECT(mg_vgt_det_refine(1, 2, 3, M, NULL, 10, work) < 0);
    EXPECT(mg_vgt_det_refine(1, 2, 3, M, lam, 10, NULL) < 0);
    EXPECT(mg_vgt_det_refine(1, -2, 3, M, lam, 10, work) < 0);
    EXPECT(mg_vgt_det_refine(1, 2, 21, M, lam, 10, work) < 0);
    EXPECT(mg_vgt_det_refine(1, 2, -3, M, lam, 10, work) < 0);
    EXPECT(mg_vgt_det_refine(-1, 2, 3, M, lam, 10, work) <= 0);
    EXPECT(mg_vgt_det_refine(1, INT_MAX, 3, M, lam, 10, work) < 0);
    EXPECT(mg_vgt_det_deflated(1, 2, 3, NULL, lam, 1, known, counts, 10) < 0);
    EXPECT(mg_vgt_det_deflated(1, 2, 3, M, NULL, 1, known, counts, 10) < 0);
    EXPECT(mg_vgt_det_deflated(1, 2, 3, M, lam, 1, NULL, counts, 10) < 0);
    EXPECT(mg_vgt_det_deflated(1, 2, 3, M, lam, -1, known, counts, 10) < 0);
    EXPECT(mg_vgt_det_deflated(1, 2, 21, M, lam, 1, known, counts, 10) < 0);
    EXPECT(mg_vgt_det_deflated(1, INT_MAX, 3, M, lam, 1, known, counts, 10) < 0);
    for (i = 0; i < N_HOSTILE; ++i) {   /* hostile numbers: bounded, never a sanitizer report */
        fill(k, 54, hostile_values[i]);
        fill(y3, 8, hostile_values[i]);
        fill(M, 3 * 400, hostile_values[i]);
        fill(lam, 16, hostile_values[i]);
        mg_vgt_back_substitute(4, k, y3, z, res);
        mg_vgt_biquadratic_residual(4, k, z, res);
        mg_vgt_newton_biquadratic(4, k, z, 50, res);
        mg_vgt_det_refine(8, 2, 20, M, lam, 50, work);
        mg_vgt_det_deflated(8, 2, 20, M, lam, 1, known, counts, 50);
    }
}

static void vgt_all_solutions_hostile(void)
{
    static double k[54], p[17 * 17], q[25], y3[2 * MG_VGT_SOLUTIONS], z[2 * 6 * MG_VGT_SOLUTIONS],
        z0[2 * 6 * MG_VGT_SOLUTIONS], ang[2 * 6 * MG_VGT_SOLUTIONS];
    static int mask[MG_VGT_SOLUTIONS];
    double off[6] = {0, 0, 0, 0, 0, 0};
    mg_vgt_solve_report rep;
    mg_vgt_homotopy_report hrep;
    mg_roots_report rr;
    int distinct, s;
    size_t i;
    fill(k, 54, 1.0);
    fill(p, 17 * 17, 1.0);
    fill(q, 25, 1.0);
    fill(z0, 2 * 6 * MG_VGT_SOLUTIONS, 0.5);
    for (i = 0; i < MG_VGT_SOLUTIONS; ++i) {   /* distinct starts on a circle */
        y3[2 * i] = 2.0 * cos(0.049 * (double)i);
        y3[2 * i + 1] = 2.0 * sin(0.049 * (double)i);
    }
    /* NULL arrays and options out of range are refused */
    EXPECT(mg_vgt_solve_all(NULL, p, q, y3, 5, 1e-12, z, &rep) == MG_E_ARGUMENT);
    EXPECT(mg_vgt_solve_all(k, NULL, q, y3, 5, 1e-12, z, &rep) == MG_E_ARGUMENT);
    EXPECT(mg_vgt_solve_all(k, p, NULL, y3, 5, 1e-12, z, &rep) == MG_E_ARGUMENT);
    EXPECT(mg_vgt_solve_all(k, p, q, NULL, 5, 1e-12, z, &rep) == MG_E_ARGUMENT);
    EXPECT(mg_vgt_solve_all(k, p, q, y3, 5, 1e-12, NULL, &rep) == MG_E_ARGUMENT);
    EXPECT(mg_vgt_solve_all(k, p, q, y3, 0, 1e-12, z, &rep) == MG_E_ARGUMENT);
    EXPECT(mg_vgt_solve_all(k, p, q, y3, 5, NAN, z, &rep) == MG_E_ARGUMENT);
    EXPECT(mg_vgt_solve_all(k, p, q, y3, 5, -1.0, z, &rep) == MG_E_ARGUMENT);
    EXPECT(mg_vgt_eliminant_roots(NULL, q, y3, 5, 1e-12, NULL, &rr) == MG_E_ARGUMENT);
    EXPECT(mg_vgt_eliminant_roots(p, NULL, y3, 5, 1e-12, NULL, &rr) == MG_E_ARGUMENT);
    EXPECT(mg_vgt_eliminant_roots(p, q, NULL, 5, 1e-12, NULL, NULL) == MG_E_ARGUMENT);
    EXPECT(mg_vgt_recover_all(NULL, y3, z, &rep) == MG_E_ARGUMENT);
    EXPECT(mg_vgt_recover_all(k, NULL, z, &rep) == MG_E_ARGUMENT);
    EXPECT(mg_vgt_recover_all(k, y3, NULL, &rep) == MG_E_ARGUMENT);
    EXPECT(mg_vgt_continue_all(NULL, 1, z0, 10, &distinct) == MG_E_ARGUMENT);
    EXPECT(mg_vgt_continue_all(k, 1, NULL, 10, &distinct) == MG_E_ARGUMENT);
    EXPECT(mg_vgt_continue_all(k, -1, z0, 10, &distinct) == MG_E_ARGUMENT);
    EXPECT(mg_vgt_continue_all(k, MG_VGT_SOLUTIONS + 1, z0, 10, &distinct) == MG_E_ARGUMENT);
    EXPECT(mg_vgt_solve_homotopy(NULL, z0, k, z, &hrep) == MG_E_ARGUMENT);
    EXPECT(mg_vgt_solve_homotopy(k, NULL, k, z, &hrep) == MG_E_ARGUMENT);
    EXPECT(mg_vgt_solve_homotopy(k, z0, NULL, z, &hrep) == MG_E_ARGUMENT);
    EXPECT(mg_vgt_solve_homotopy(k, z0, k, NULL, &hrep) == MG_E_ARGUMENT);
    mg_vgt_angles(-1, z0, off, ang, mask);
    mg_vgt_angles(1, NULL, off, ang, mask);
    mg_vgt_angles(1, z0, NULL, ang, mask);
    mg_vgt_angles(1, z0, off, NULL, mask);
    mg_vgt_angles(1, z0, off, ang, NULL);
    /* hostile numbers: a documented status, never more than 128 solutions, the ones written finite */
    for (i = 0; i < N_HOSTILE; ++i) {
        fill(k, 54, hostile_values[i]);
        fill(p, 17 * 17, hostile_values[i]);
        s = mg_vgt_solve_all(k, p, q, y3, 5, 1e-12, z, &rep);
        EXPECT(s == MG_OK || s == MG_E_NOT_CONVERGED || s == MG_E_INPUT);
        EXPECT(rep.found >= 0 && rep.found <= MG_VGT_SOLUTIONS && all_finite(z, 2 * 6 * rep.found));
        s = mg_vgt_solve_homotopy(k, z0, k, z, &hrep);
        EXPECT(s == MG_OK || s == MG_E_NOT_CONVERGED || s == MG_E_INPUT);
        EXPECT(hrep.found >= 0 && hrep.found <= MG_VGT_SOLUTIONS && all_finite(z, 2 * 6 * hrep.found));
        fill(z, 2 * 6 * MG_VGT_SOLUTIONS, hostile_values[i]);
        s = mg_vgt_continue_all(k, MG_VGT_SOLUTIONS, z, 10, &distinct);
        EXPECT(s == MG_OK || s == MG_E_NOT_CONVERGED || s == MG_E_INPUT);
        mg_vgt_angles(MG_VGT_SOLUTIONS, z, off, ang, mask);
    }
}

static void vgt_warm_step_hostile(void)
{
    static double prev[MG_VGT_STATE], state[MG_VGT_STATE], real[MG_VGT_REAL_ROW * MG_VGT_SOLUTIONS];
    static int info[2 * MG_VGT_SOLUTIONS];
    mg_vgt_model m = vgt_model();
    mg_vgt_warm_model wm;
    mg_vgt_warm_report rep;
    double pose[16] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 60, 0, 0, 0, 1};
    int s, r;
    size_t i;
    memset(&wm, 0, sizeof wm);
    wm.model = &m;
    wm.biquadratic_coefficients = xu2001_triple_octahedron_biquadratic_coefficients;
    wm.scale = 10.0;
    fill(prev, MG_VGT_STATE, 0.5);
    /* NULLs are refused */
    EXPECT(mg_vgt_warm_step(NULL, pose, prev, NULL, NULL, state, real, info, &rep) == MG_E_ARGUMENT);
    EXPECT(mg_vgt_warm_step(&wm, NULL, prev, NULL, NULL, state, real, info, &rep) == MG_E_ARGUMENT);
    EXPECT(mg_vgt_warm_step(&wm, pose, NULL, NULL, NULL, state, real, info, &rep) == MG_E_ARGUMENT);
    EXPECT(mg_vgt_warm_step(&wm, pose, prev, NULL, NULL, NULL, real, info, &rep) == MG_E_ARGUMENT);
    EXPECT(mg_vgt_warm_step(&wm, pose, prev, NULL, NULL, state, NULL, info, &rep) == MG_E_ARGUMENT);
    EXPECT(mg_vgt_warm_step(&wm, pose, prev, NULL, NULL, state, real, NULL, &rep) == MG_E_ARGUMENT);
    EXPECT(mg_vgt_warm_step(&wm, pose, prev, NULL, NULL, state, real, info, NULL) == MG_E_ARGUMENT);
    /* a previous state that is no solution set, hostile poses and states: a documented status, real rows bounded
       and finite */
    for (i = 0; i < N_HOSTILE; ++i) {
        for (r = 0; r < 2; ++r) {
            double T[16];
            memcpy(T, pose, sizeof T);
            if (r) fill(T, 12, hostile_values[i]);
            else fill(prev, MG_VGT_STATE, hostile_values[i]);
            s = mg_vgt_warm_step(&wm, T, prev, prev, prev, state, real, info, &rep);
            EXPECT(s == MG_OK || s == MG_E_NOT_CONVERGED || s == MG_E_INPUT || s == MG_E_EVALUATION ||
                   s == MG_E_ARGUMENT);
            if (s == MG_OK) EXPECT(rep.real >= 0 && rep.real <= MG_VGT_SOLUTIONS &&
                                   all_finite(real, (long)MG_VGT_REAL_ROW * rep.real));
        }
    }
}

/* ---- pinching --------------------------------------------------------------------------------------------- */

static mg_pinching_model pm;
static double pz[2 * MG_PINCHING_MAX_Q + 2];
static int have_pinching;

static int pinching_setup(int argc, char **argv)
{
    double q[MG_PINCHING_MAX_Q], s[2], res[4];
    int adjust[MG_PINCHING_MAX_Q + 2], i, nq, a = 2;
    if (argc < 2 + 4) return 0;
    nq = atoi(argv[a++]);
    if (nq < 5 || nq > MG_PINCHING_MAX_Q || argc < 2 + 4 + nq + 2 + nq + 2) return 0;
    memset(&pm, 0, sizeof pm);
    pm.nq = nq;
    pm.n1 = atoi(argv[a++]);
    pm.alpha = atof(argv[a++]);
    pm.beta = atof(argv[a++]);
    for (i = 0; i < nq; ++i) q[i] = atof(argv[a++]);
    for (i = 0; i < 2; ++i) s[i] = atof(argv[a++]);
    for (i = 0; i < nq + 2; ++i) adjust[i] = atoi(argv[a++]);
    pm.dynamics_terms = disc_pinching_dynamics_terms;
    pm.constraint_residual = disc_pinching_constraint_residual;
    pm.contact_jacobian = disc_pinching_contact_jacobian;
    if (mg_pinching_init(&pm, q, s, adjust, 1e-14, 50, res) != MG_OK) return 0;
    memset(pz, 0, sizeof pz);
    for (i = 0; i < nq; ++i) pz[i] = q[i];
    pz[nq] = s[0];
    pz[nq + 1] = s[1];
    have_pinching = 1;
    return 1;
}

static double samples[64 * 64];

static void pinching_rk4_t_end_inf(void)
{
    double z[2 * MG_PINCHING_MAX_Q + 2];
    mg_pinching_report rep;
    EXPECT(have_pinching);
    memcpy(z, pz, sizeof z);
    EXPECT(mg_pinching_rk4(&pm, z, INFINITY, 1e-3, 1, samples, 64, &rep) == MG_E_ARGUMENT);
    EXPECT(mg_pinching_rk4(&pm, z, 1e300, 1e-3, 1, samples, 64, &rep) == MG_E_ARGUMENT);
    EXPECT(mg_pinching_rk4(&pm, z, 1.0, 1e-300, 1, samples, 64, &rep) == MG_E_ARGUMENT);
    EXPECT(mg_pinching_rk4(&pm, z, NAN, 1e-3, 1, samples, 64, &rep) == MG_E_ARGUMENT);
    EXPECT(mg_pinching_rk4(&pm, z, 1.0, INFINITY, 1, samples, 64, &rep) == MG_E_ARGUMENT);
    EXPECT(all_finite(z, 2 * pm.nq + 2));
}

static void pinching_dopri_sample_dt_tiny(void)
{
    double z[2 * MG_PINCHING_MAX_Q + 2];
    mg_pinching_report rep;
    int s;
    EXPECT(have_pinching);
    memcpy(z, pz, sizeof z);
    s = mg_pinching_dopri(&pm, z, 0.01, 1e-6, 1e-9, 1e-4, 1e-30, samples, 64, &rep);
    EXPECT(s == MG_E_ARGUMENT || s == MG_OK);
    EXPECT(mg_pinching_dopri(&pm, z, INFINITY, 1e-6, 1e-9, 1e-4, 1e-2, samples, 64, &rep) == MG_E_ARGUMENT);
    EXPECT(mg_pinching_dopri(&pm, z, 0.01, NAN, 1e-9, 1e-4, 1e-2, samples, 64, &rep) == MG_E_ARGUMENT);
    EXPECT(mg_pinching_dopri(&pm, z, 0.01, 1e-6, 1e-9, INFINITY, 1e-2, samples, 64, &rep) == MG_E_ARGUMENT);
    EXPECT(mg_pinching_dopri(&pm, z, 0.01, 1e-6, 1e-9, 1e-4, INFINITY, samples, 64, &rep) == MG_E_ARGUMENT);
    EXPECT(all_finite(z, 2 * pm.nq + 2));
}

static void pinching_bad_arguments(void)
{
    double z[2 * MG_PINCHING_MAX_Q + 2], zdot[2 * MG_PINCHING_MAX_Q + 2], q[MG_PINCHING_MAX_Q], s[2] = {0, 0};
    int adjust[MG_PINCHING_MAX_Q + 2] = {0};
    mg_pinching_model bad;
    mg_pinching_report rep;
    int k;
    EXPECT(have_pinching);
    memcpy(z, pz, sizeof z);
    memcpy(q, pz, sizeof q);
    EXPECT(mg_pinching_rk4(NULL, z, 0.01, 1e-3, 1, samples, 64, &rep) == MG_E_ARGUMENT);
    EXPECT(mg_pinching_rk4(&pm, NULL, 0.01, 1e-3, 1, samples, 64, &rep) == MG_E_ARGUMENT);
    EXPECT(mg_pinching_rk4(&pm, z, 0.01, 1e-3, 0, samples, 64, &rep) == MG_E_ARGUMENT);
    EXPECT(mg_pinching_rk4(&pm, z, 0.01, 1e-3, 1, samples, -1, &rep) == MG_E_ARGUMENT);
    EXPECT(mg_pinching_rk4(&pm, z, 0.01, 1e-3, 1, NULL, 64, &rep) == MG_E_ARGUMENT);
    EXPECT(mg_pinching_rk4(&pm, z, 0.01, 1e-3, 1, NULL, 0, NULL) == MG_OK);
    EXPECT(mg_pinching_dopri(&pm, z, 0.01, 1e-6, 1e-9, 1e-4, 1e-2, samples, -5, &rep) == MG_E_ARGUMENT);
    EXPECT(mg_pinching_dopri(NULL, z, 0.01, 1e-6, 1e-9, 1e-4, 1e-2, samples, 64, &rep) == MG_E_ARGUMENT);
    EXPECT(mg_pinching_rhs(NULL, z, zdot, NULL) == MG_E_ARGUMENT);
    EXPECT(mg_pinching_rhs(&pm, NULL, zdot, NULL) == MG_E_ARGUMENT);
    EXPECT(mg_pinching_rhs(&pm, z, NULL, NULL) == MG_E_ARGUMENT);
    z[0] = NAN;
    EXPECT(mg_pinching_rhs(&pm, z, zdot, NULL) != MG_OK);
    EXPECT(mg_pinching_init(NULL, q, s, adjust, 1e-14, 50, NULL) == MG_E_ARGUMENT);
    bad = pm;
    EXPECT(mg_pinching_init(&bad, NULL, s, adjust, 1e-14, 50, NULL) == MG_E_ARGUMENT);
    EXPECT(mg_pinching_init(&bad, q, s, adjust, NAN, 50, NULL) == MG_E_ARGUMENT);
    EXPECT(mg_pinching_init(&bad, q, s, adjust, 1e-14, -1, NULL) == MG_E_ARGUMENT);
    EXPECT(mg_pinching_init(&bad, q, s, adjust, 1e-14, INT_MAX, NULL) == MG_E_ARGUMENT);
    for (k = 0; k < 8; ++k) {
        bad = pm;
        switch (k) {
        case 0: bad.nq = 4; break;
        case 1: bad.nq = MG_PINCHING_MAX_Q + 1; break;
        case 2: bad.nq = INT_MAX; break;
        case 3: bad.n1 = -1; break;
        case 4: bad.n1 = bad.nq; break;
        case 5: bad.alpha = NAN; break;
        case 6: bad.beta = INFINITY; break;
        default: bad.dynamics_terms = NULL; break;
        }
        EXPECT(mg_pinching_rk4(&bad, z, 0.01, 1e-3, 1, samples, 64, &rep) == MG_E_ARGUMENT);
    }
    EXPECT(mg_pinching_sample_width(-1) <= 0);
    EXPECT(mg_pinching_sample_width(INT_MAX) <= 0);
}

/* ---- roots ----------------------------------------------------------------------------------------------- */

static int logderiv_nan(void *ctx, double re, double im, double *g_re, double *g_im)
{
    (void)ctx;
    (void)re;
    (void)im;
    *g_re = NAN;
    *g_im = NAN;
    return 0;
}

static void roots_hostile(void)
{
    double c[6] = {1, 0, 0, 0, 1, 0}, roots[2 * 8];
    int mask[8];
    mg_roots_report rep;
    size_t i;
    int s;
    EXPECT(mg_roots_poly(4, NULL, roots, 50, 1e-14, mask, &rep) == MG_E_ARGUMENT);
    EXPECT(mg_roots_poly(4, c, NULL, 50, 1e-14, mask, &rep) == MG_E_ARGUMENT);
    EXPECT(mg_roots_poly(-1, c, roots, 50, 1e-14, mask, &rep) == MG_E_ARGUMENT);
    EXPECT(mg_roots_poly(0, c, roots, 50, 1e-14, mask, &rep) == MG_E_ARGUMENT);
    EXPECT(mg_roots_poly(4, c, roots, -1, 1e-14, mask, &rep) == MG_E_ARGUMENT);
    EXPECT(mg_roots_poly(4, c, roots, 50, NAN, mask, &rep) == MG_E_ARGUMENT);
    EXPECT(mg_roots_poly(4, c, roots, 50, -1.0, mask, &rep) == MG_E_ARGUMENT);
    s = mg_roots_poly(4, c, roots, INT_MAX, 1e-14, NULL, NULL);   /* converges long before: bounded anyway */
    EXPECT(s == MG_OK || s == MG_E_NOT_CONVERGED || s == MG_E_ARGUMENT);
    c[2] = NAN;
    EXPECT(mg_roots_poly(4, c, roots, 50, 1e-14, mask, &rep) == MG_E_INPUT);
    for (i = 0; i < N_HOSTILE; ++i) {
        fill(c, 6, hostile_values[i]);
        s = mg_roots_poly(4, c, roots, 100, 1e-14, mask, &rep);
        EXPECT(s == MG_OK || s == MG_E_NOT_CONVERGED || s == MG_E_ARGUMENT || s == MG_E_INPUT);
        s = mg_roots_poly_complex(2, c, roots, 100, 1e-14, mask, &rep);
        EXPECT(s == MG_OK || s == MG_E_NOT_CONVERGED || s == MG_E_ARGUMENT || s == MG_E_INPUT);
    }
    EXPECT(mg_roots_start_circle(-1, 0, 0, 1, roots) == MG_E_ARGUMENT);
    EXPECT(mg_roots_start_circle(4, 0, 0, 1, NULL) == MG_E_ARGUMENT);
    EXPECT(mg_roots_start_circle(4, 0, 0, -1, roots) == MG_E_ARGUMENT);
    EXPECT(mg_roots_start_circle(4, NAN, 0, 1, roots) == MG_E_INPUT);
    EXPECT(mg_roots_start_circle(4, 0, 0, 1, roots) == MG_OK && all_finite(roots, 8));
    EXPECT(mg_roots_aberth(4, NULL, NULL, roots, 50, 1e-14, mask, &rep) == MG_E_ARGUMENT);
    EXPECT(mg_roots_aberth(4, logderiv_nan, NULL, NULL, 50, 1e-14, mask, &rep) == MG_E_ARGUMENT);
    s = mg_roots_aberth(4, logderiv_nan, NULL, roots, 50, 1e-14, mask, &rep);
    EXPECT(s != MG_OK && all_finite(roots, 8));
}

/* ---- generated code --------------------------------------------------------------------------------------- */

/* Every VGT kernel: when it returns 0 its outputs are finite (any input magnitude). */
static double gin[3][256], gout[4][1024];

static void vgt_generated_outputs_finite(void)
{
    size_t i;
    int s;
    for (i = 0; i < N_HOSTILE; ++i) {
        int a;
        for (a = 0; a < 3; ++a) fill(gin[a], 256, hostile_values[i]);
#define CHECK_OUT(call, o, n)                                                                                  \
        memset(gout, 0, sizeof gout);                                                                         \
        s = call;                                                                                             \
        EXPECT(s == 2 || (s == 0 && all_finite(gout[o], n)));
        CHECK_OUT(xu2001_triple_octahedron_sylvester_x1(gin[0], gout[0]), 0, 25)
        CHECK_OUT(xu2001_triple_octahedron_sylvester_x2(gin[0], gout[0]), 0, 25)
        CHECK_OUT(xu2001_triple_octahedron_sylvester_x3(gin[0], gout[0]), 0, 25)
        CHECK_OUT(xu2001_triple_octahedron_bezout_y2(gin[0], gin[1], gout[0]), 0, 400)
        CHECK_OUT(xu2001_triple_octahedron_biquadratic_coefficients(gin[0], gout[0]), 0, 54)
        CHECK_OUT(xu2001_triple_octahedron_joint_positions(gin[0], gin[1], gout[0]), 0, 18)
        CHECK_OUT(xu2001_triple_octahedron_actuator_lengths(gin[0], gout[0]), 0, 6)
        CHECK_OUT(xu2001_triple_octahedron_constraint_residual(gin[0], gin[1], gout[0], gout[1]), 0, 6)
        EXPECT(s == 2 || all_finite(gout[1], 36));
        CHECK_OUT(xu2001_triple_octahedron_fk_residual(gin[0], gin[1], gin[2], gout[0], gout[1]), 0, 12)
        EXPECT(s == 2 || all_finite(gout[1], 144));
        CHECK_OUT(toz2017_offset_wrist_fk_pose(gin[0], gout[0]), 0, 16)
        CHECK_OUT(toz2017_offset_wrist_jacobian_geometric(gin[0], gout[0]), 0, 36)
#undef CHECK_OUT
    }
}

/* sin/cos of a sum of inputs: cos(q1 + q2) is cos(inf) = NaN for q1 = q2 = DBL_MAX, so |cos| <= 1 is no proof. */
static void generated_trig_of_sum(void)
{
    size_t i;
    int s;
    for (i = 0; i < N_HOSTILE; ++i) {
        fill(gin[0], 256, hostile_values[i]);
        memset(gout, 0, sizeof gout);
        s = disc_pinching_mass_matrix(gin[0], gout[0]);
        EXPECT(s == 2 || (s == 0 && all_finite(gout[0], 64)));
        memset(gout, 0, sizeof gout);
        s = disc_pinching_contact_jacobian(gin[0], gin[0], gout[0]);
        EXPECT(s == 2 || (s == 0 && all_finite(gout[0], 40)));
    }
}

/* ---- cases ------------------------------------------------------------------------------------------------- */

typedef struct {
    const char *name;
    void (*run)(void);
    int pinching;
} test_case;

/* ---- all-solutions IK (serial_ik_all.c) and its mirror-pair Aberth (roots.c) ------------------------------------ */

static mg_serial_ik_all_robot toz_all_robot(void)
{
    mg_serial_ik_all_robot r;
    memset(&r, 0, sizeof r);
    r.coefficients = toz2017_offset_wrist_ik6r_coefficients;
    r.last_joint = toz2017_offset_wrist_ik6r_last_joint;
    r.fk_pose_jacobian = toz2017_offset_wrist_fk_pose_jacobian;
    r.n_alt = 3;
    r.coefficients_alt[0] = toz2017_offset_wrist_ik6r_coefficients_alt1;
    r.coefficients_alt[1] = toz2017_offset_wrist_ik6r_coefficients_alt2;
    r.coefficients_alt[2] = toz2017_offset_wrist_ik6r_coefficients_alt3;
    r.last_joint_alt[0] = toz2017_offset_wrist_ik6r_last_joint_alt1;
    r.last_joint_alt[1] = toz2017_offset_wrist_ik6r_last_joint_alt2;
    r.last_joint_alt[2] = toz2017_offset_wrist_ik6r_last_joint_alt3;
    r.fk_pose_jacobian_cs = toz2017_offset_wrist_ik6r_fk_pose_jacobian_cs;
    r.last_joint_cs = toz2017_offset_wrist_ik6r_last_joint_cs;
    r.last_joint_cs_alt[0] = toz2017_offset_wrist_ik6r_last_joint_cs_alt1;
    r.last_joint_cs_alt[1] = toz2017_offset_wrist_ik6r_last_joint_cs_alt2;
    r.last_joint_cs_alt[2] = toz2017_offset_wrist_ik6r_last_joint_cs_alt3;
    return r;
}

static int ik_all_result_finite(const mg_serial_ik_all_result *res)
{
    int s;
    if (res->count < 0 || res->count > MG_SERIAL_IK_ALL_MAX) return 0;
    for (s = 0; s < res->count; ++s)
        if (!all_finite(res->solutions[s].q, 6) || !isfinite(res->solutions[s].position_error) ||
            !isfinite(res->solutions[s].orientation_error))
            return 0;
    return 1;
}

static void ik_all_hostile(void)
{
    static double work[MG_SERIAL_IK_ALL_WORK_DOUBLES];
    mg_serial_ik_all_robot r = toz_all_robot();
    mg_serial_ik_all_result res;
    double T[16], p[3], U[16];
    const double reach[] = {0.0, -1.0, NAN, INFINITY, 1e-300, 510.0};
    const double far[] = {999.0, 1e6, 1e300, DBL_MAX};
    size_t i, k;
    int st;
    reachable(p, T);
    for (i = 0; i < sizeof reach / sizeof reach[0]; ++i) {
        r.reach = reach[i];
        EXPECT(mg_serial_ik_all_solve(&r, T, NULL, work, &res) == MG_OK && ik_all_result_finite(&res));
        for (k = 0; k < sizeof far / sizeof far[0]; ++k) {     /* out of reach: no solution, nothing flagged */
            memset(U, 0, sizeof U);
            U[0] = U[5] = U[10] = U[15] = 1.0;
            U[3] = far[k];
            st = mg_serial_ik_all_solve(&r, U, NULL, work, &res);
            /* without a reach bound the coefficients may overflow there: an evaluation error, said so */
            EXPECT((st == MG_OK || (st == MG_E_EVALUATION && k >= 2)) && res.status == st &&
                   ik_all_result_finite(&res));
            EXPECT(k > 0 || reach[i] == 1e-300 || res.count == 0);
            EXPECT(reach[i] != 510.0 || (res.count == 0 && res.flags == 0));
        }
    }
    memcpy(U, T, sizeof U);
    U[3] = NAN;
    EXPECT(mg_serial_ik_all_solve(&r, U, NULL, work, &res) == MG_E_ARGUMENT && res.count == 0);
    memcpy(U, T, sizeof U);
    U[0] = 2.0;                                 /* not a rotation */
    EXPECT(mg_serial_ik_all_solve(&r, U, NULL, work, &res) == MG_E_ARGUMENT);
    EXPECT(mg_serial_ik_all_solve(&r, T, NULL, NULL, &res) == MG_E_ARGUMENT);
    EXPECT(mg_serial_ik_all_solve(NULL, T, NULL, work, &res) == MG_E_ARGUMENT);
    EXPECT(mg_serial_ik_all_solve(&r, T, NULL, work, NULL) == MG_E_ARGUMENT);
    r.n_alt = 4;
    EXPECT(mg_serial_ik_all_solve(&r, T, NULL, work, &res) == MG_E_ARGUMENT);
    EXPECT(mg_serial_ik_all_solve_batch(&r, 1, T, NULL, 0, work, &res) == 0);
}

static void roots_mirror_hostile(void)
{
    double c[10] = {1, 0, 0, 0, 0, 0, 0, 0, 1, 0}, z[8] = {1.5, 0.1, 0.6, 0.05, -0.1, 1.2, 0.1, -0.9};
    int mask[4], pair[4] = {1, 0, -1, -1};
    const int bad[][4] = {{1, 1, -1, -1}, {4, -1, -1, -1}, {-2, -1, -1, -1}, {1, -1, -1, -1}, {0, -1, -1, -1}};
    mg_roots_report rep;
    size_t i;
    int st = mg_roots_poly_complex_rounding_mirror(4, c, pair, z, 50, 1e-12, mask, &rep);
    EXPECT((st == MG_OK || st == MG_E_NOT_CONVERGED) && all_finite(z, 8));
    for (i = 0; i < sizeof bad / sizeof bad[0]; ++i) {
        memcpy(pair, bad[i], sizeof pair);
        EXPECT(mg_roots_poly_complex_rounding_mirror(4, c, pair, z, 50, 1e-12, mask, &rep) == MG_E_ARGUMENT);
    }
    pair[0] = 1; pair[1] = 0; pair[2] = pair[3] = -1;
    EXPECT(mg_roots_poly_complex_rounding_mirror(4, c, NULL, z, 50, 1e-12, mask, &rep) == MG_E_ARGUMENT);
    EXPECT(mg_roots_poly_complex_rounding_mirror(4, c, pair, z, 50, 1e-12, NULL, &rep) == MG_E_ARGUMENT);
    c[0] = NAN;
    EXPECT(mg_roots_poly_complex_rounding_mirror(4, c, pair, z, 50, 1e-12, mask, &rep) == MG_E_INPUT);
    c[0] = 0.0;                                 /* c_0 = 0 with starts: refused */
    EXPECT(mg_roots_poly_complex_rounding_mirror(4, c, pair, z, 50, 1e-12, mask, &rep) == MG_E_ARGUMENT);
}

static void roots_trig_hostile(void)
{
    static double work[MG_ROOTS_TRIG_WORK_DOUBLES];
    double a[MG_ROOTS_TRIG_MAX_K + 1], b[MG_ROOTS_TRIG_MAX_K + 1], cs[4 * MG_ROOTS_TRIG_MAX_K],
        rad[2 * MG_ROOTS_TRIG_MAX_K];
    const double errs[] = {0.0, 5e-324, 1e-300, 1.0, 1e300, DBL_MAX};
    size_t i, j;
    int n, st, K;
    fill(a, MG_ROOTS_TRIG_MAX_K + 1, 1.0);
    fill(b, MG_ROOTS_TRIG_MAX_K + 1, 0.5);
    EXPECT(mg_roots_trig_real(0, a, b, 0.0, work, cs, rad, &n) == MG_E_ARGUMENT);
    EXPECT(mg_roots_trig_real(MG_ROOTS_TRIG_MAX_K + 1, a, b, 0.0, work, cs, rad, &n) == MG_E_ARGUMENT);
    EXPECT(mg_roots_trig_real(4, NULL, b, 0.0, work, cs, rad, &n) == MG_E_ARGUMENT);
    EXPECT(mg_roots_trig_real(4, a, b, 0.0, NULL, cs, rad, &n) == MG_E_ARGUMENT);
    EXPECT(mg_roots_trig_real(4, a, b, 0.0, work, cs, rad, NULL) == MG_E_ARGUMENT);
    EXPECT(mg_roots_trig_real(4, a, b, NAN, work, cs, rad, &n) == MG_E_ARGUMENT && n == 0);
    EXPECT(mg_roots_trig_real(4, a, b, INFINITY, work, cs, rad, &n) == MG_E_INPUT && n == 0);
    for (K = 1; K <= MG_ROOTS_TRIG_MAX_K; K += 11)
        for (i = 0; i < N_HOSTILE; ++i)
            for (j = 0; j < sizeof errs / sizeof errs[0]; ++j) {
                fill(a, K + 1, hostile_values[i]);
                fill(b, K + 1, -hostile_values[N_HOSTILE - 1 - i]);
                st = mg_roots_trig_real(K, a, b, errs[j], work, cs, rad, &n);
                EXPECT((st == MG_OK || st == MG_E_NOT_CONVERGED || st == MG_E_INPUT) && n >= 0 && n <= 2 * K);
                EXPECT(all_finite(cs, 2 * n) && all_finite(rad, n));
                a[K] = NAN;
                EXPECT(mg_roots_trig_real(K, a, b, errs[j], work, cs, rad, &n) == MG_E_INPUT && n == 0);
            }
}

static const test_case cases[] = {
    {"lu_negative_n", lu_negative_n, 0},
    {"linalg_null", linalg_null, 0},
    {"cholesky_nan", cholesky_nan, 0},
    {"lu_nonfinite", lu_nonfinite, 0},
    {"alo_workspace_overflow", alo_workspace_overflow, 0},
    {"alo_run_huge_bounds", alo_run_huge_bounds, 0},
    {"alo_run_bad_arguments", alo_run_bad_arguments, 0},
    {"rng_null", rng_null, 0},
    {"ik_result_null", ik_result_null, 0},
    {"ik_batch_results_null", ik_batch_results_null, 0},
    {"ik_damping_invalid", ik_damping_invalid, 0},
    {"ik_options_invalid", ik_options_invalid, 0},
    {"ik_null_and_robot", ik_null_and_robot, 0},
    {"ik_hostile_targets", ik_hostile_targets, 0},
    {"ik_hostile_seeds", ik_hostile_seeds, 0},
    {"ik_batch_bad", ik_batch_bad, 0},
    {"rotation_vector_hostile", rotation_vector_hostile, 0},
    {"alo_study_hostile", alo_study_hostile, 0},
    {"vgt_track_hostile", vgt_track_hostile, 0},
    {"vgt_forward_hostile", vgt_forward_hostile, 0},
    {"vgt_offload_hostile", vgt_offload_hostile, 0},
    {"vgt_all_solutions_hostile", vgt_all_solutions_hostile, 0},
    {"vgt_warm_step_hostile", vgt_warm_step_hostile, 0},
    {"roots_hostile", roots_hostile, 0},
    {"roots_mirror_hostile", roots_mirror_hostile, 0},
    {"roots_trig_hostile", roots_trig_hostile, 0},
    {"ik_all_hostile", ik_all_hostile, 0},
    {"pinching_rk4_t_end_inf", pinching_rk4_t_end_inf, 1},
    {"pinching_dopri_sample_dt_tiny", pinching_dopri_sample_dt_tiny, 1},
    {"pinching_bad_arguments", pinching_bad_arguments, 1},
    {"vgt_generated_outputs_finite", vgt_generated_outputs_finite, 0},
    {"generated_trig_of_sum", generated_trig_of_sum, 0},
};

int main(int argc, char **argv)
{
    size_t i;
    if (argc >= 2 && strcmp(argv[1], "--list") == 0) {
        for (i = 0; i < sizeof cases / sizeof cases[0]; ++i) printf("%s\n", cases[i].name);
        return 0;
    }
    if (argc < 2) return 2;
    for (i = 0; i < sizeof cases / sizeof cases[0]; ++i)
        if (strcmp(argv[1], cases[i].name) == 0) {
            current = cases[i].name;
            if (cases[i].pinching && !pinching_setup(argc, argv)) {
                printf("FAIL %s: pinching model could not be initialised from the arguments\n", current);
                return 1;
            }
            cases[i].run();
            if (failures) return 1;
            printf("ok %s\n", current);
            return 0;
        }
    printf("unknown case %s\n", argv[1]);
    return 2;
}
