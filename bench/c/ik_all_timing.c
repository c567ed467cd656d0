/* Per-pose wall time of mg_serial_ik_all_solve (every solution) against one mg_serial_ik_solve (LM, full pose, from
 * the home configuration), the two alternately on each pose; then, in a second pass, mg_serial_ik_all_solve against
 * its two baselines alternately on each pose: every_root = 1 (every root by Ehrlich-Aberth instead of the certified
 * real roots) and the previous route (every_root = 1 and the angle kernels, not the (cos, sin) ones). Each
 * comparison shares the caches and predictors with its own pair only (the baselines' code run between two of ours
 * had cost 2.5 % of ours on the Toz arm in one scratch comparison, within the noise in another). Timed here in C:
 * the solves themselves, without the interpreter's call overhead (driver for bench/bench_ik_all.py).
 *
 * Compiled with the model's generated C and runtime/c/{serial_ik_all,serial_ik,roots,linalg,rng,mg_status}.c, with
 * -DMODEL=<model> and -DN_ALT=<fallback splits, 0..3>.
 * Usage: ik_all_timing COUNT in.bin out.bin
 *   in.bin: lower[6] upper[6] home[6] reach tol poses[COUNT * 16]   (doubles)
 *   out.bin: per pose seconds_all, seconds_lm, count (all), success (LM), seconds_every_root, count (every root),
 *   seconds_previous, count (previous), seconds_all in the baselines' pass   (doubles)
 * Each pass solves every pose once untimed (warm-up), then times one solve at a time.
 */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "serial_ik.h"
#include "serial_ik_all.h"

#define CAT2(a, b) a##b
#define CAT(a, b) CAT2(a, b)
#define FN(suffix) CAT(MODEL, suffix)

int FN(_fk_pose)(const double *q, double *T);
int FN(_fk_position)(const double *q, double *p);
int FN(_jacobian_geometric)(const double *q, double *J);
int FN(_fk_pose_jacobian)(const double *q, double *T, double *J);
int FN(_ik6r_coefficients)(const double *w, double *P, double *Q, double *layout);
int FN(_ik6r_last_joint)(const double *q, const double *T, double *cs);
int FN(_ik6r_fk_pose_jacobian_cs)(const double *c, const double *s, double *T, double *J);
int FN(_ik6r_last_joint_cs)(const double *c, const double *s, const double *T, double *cs);
#if N_ALT >= 1
int FN(_ik6r_coefficients_alt1)(const double *w, double *P, double *Q, double *layout);
int FN(_ik6r_last_joint_alt1)(const double *q, const double *T, double *cs);
int FN(_ik6r_last_joint_cs_alt1)(const double *c, const double *s, const double *T, double *cs);
#endif
#if N_ALT >= 2
int FN(_ik6r_coefficients_alt2)(const double *w, double *P, double *Q, double *layout);
int FN(_ik6r_last_joint_alt2)(const double *q, const double *T, double *cs);
int FN(_ik6r_last_joint_cs_alt2)(const double *c, const double *s, const double *T, double *cs);
#endif
#if N_ALT >= 3
int FN(_ik6r_coefficients_alt3)(const double *w, double *P, double *Q, double *layout);
int FN(_ik6r_last_joint_alt3)(const double *q, const double *T, double *cs);
int FN(_ik6r_last_joint_cs_alt3)(const double *c, const double *s, const double *T, double *cs);
#endif

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

int main(int argc, char **argv)
{
    double work[MG_SERIAL_IK_ALL_WORK_DOUBLES], head[20], *poses, *out, q[6];
    int revolute[6] = {1, 1, 1, 1, 1, 1};
    long count, i;
    int pass;
    mg_serial_ik_all_robot all = {0}, every, previous;
    mg_serial_ik_all_result res;
    mg_serial_ik_robot lm = {0};
    mg_serial_ik_options options;
    mg_serial_ik_result lres;
    FILE *f;

    if (argc != 4 || (count = atol(argv[1])) < 1) {
        fprintf(stderr, "usage: %s COUNT in.bin out.bin\n", argv[0]);
        return 2;
    }
    poses = malloc(sizeof(double) * 16 * (size_t)count);
    out = malloc(sizeof(double) * 9 * (size_t)count);
    f = fopen(argv[2], "rb");
    if (!poses || !out || !f || fread(head, sizeof(double), 20, f) != 20 ||
        fread(poses, sizeof(double), 16 * (size_t)count, f) != 16 * (size_t)count) {
        fprintf(stderr, "cannot read %s\n", argv[2]);
        return 2;
    }
    fclose(f);
    all.coefficients = FN(_ik6r_coefficients);
    all.last_joint = FN(_ik6r_last_joint);
    all.fk_pose_jacobian = FN(_fk_pose_jacobian);
    all.fk_pose_jacobian_cs = FN(_ik6r_fk_pose_jacobian_cs);
    all.last_joint_cs = FN(_ik6r_last_joint_cs);
    all.lower = head;
    all.upper = head + 6;
    all.reach = head[18];
    all.tol = head[19];
    all.n_alt = N_ALT;
#if N_ALT >= 1
    all.coefficients_alt[0] = FN(_ik6r_coefficients_alt1);
    all.last_joint_alt[0] = FN(_ik6r_last_joint_alt1);
    all.last_joint_cs_alt[0] = FN(_ik6r_last_joint_cs_alt1);
#endif
#if N_ALT >= 2
    all.coefficients_alt[1] = FN(_ik6r_coefficients_alt2);
    all.last_joint_alt[1] = FN(_ik6r_last_joint_alt2);
    all.last_joint_cs_alt[1] = FN(_ik6r_last_joint_cs_alt2);
#endif
#if N_ALT >= 3
    all.coefficients_alt[2] = FN(_ik6r_coefficients_alt3);
    all.last_joint_alt[2] = FN(_ik6r_last_joint_alt3);
    all.last_joint_cs_alt[2] = FN(_ik6r_last_joint_cs_alt3);
#endif
    every = all;
    every.every_root = 1;
    previous = every;
    previous.fk_pose_jacobian_cs = NULL;
    previous.last_joint_cs = NULL;
    lm.n = 6;
    lm.fk_pose = FN(_fk_pose);
    lm.fk_position = FN(_fk_position);
    lm.jacobian = FN(_jacobian_geometric);
    lm.fk_pose_jacobian = FN(_fk_pose_jacobian);
    lm.lower = head;
    lm.upper = head + 6;
    lm.revolute = revolute;
    mg_serial_ik_default_options(&options);
    /* ALL against LM, alternately on each pose (the judged ratio): only the two of them share the caches */
    for (pass = 0; pass < 2; ++pass)
        for (i = 0; i < count; ++i) {
            const double *T = poses + 16 * i;
            double t0 = now(), t1, t2;
            mg_serial_ik_all_solve(&all, T, NULL, work, &res);
            t1 = now();
            mg_serial_ik_solve(&lm, &options, 6, T, head + 12, q, &lres);
            t2 = now();
            out[9 * i] = t1 - t0;
            out[9 * i + 1] = t2 - t1;
            out[9 * i + 2] = res.status == MG_OK ? res.count : -1;
            out[9 * i + 3] = lres.success;
        }
    /* ALL against the two baselines, alternately on each pose */
    for (pass = 0; pass < 2; ++pass)
        for (i = 0; i < count; ++i) {
            const double *T = poses + 16 * i;
            double t0 = now(), t1, t2, t3;
            mg_serial_ik_all_solve(&all, T, NULL, work, &res);
            t1 = now();
            mg_serial_ik_all_solve(&every, T, NULL, work, &res);
            t2 = now();
            out[9 * i + 4] = t2 - t1;
            out[9 * i + 5] = res.status == MG_OK ? res.count : -1;
            mg_serial_ik_all_solve(&previous, T, NULL, work, &res);
            t3 = now();
            out[9 * i + 6] = t3 - t2;
            out[9 * i + 7] = res.status == MG_OK ? res.count : -1;
            out[9 * i + 8] = t1 - t0;
        }
    f = fopen(argv[3], "wb");
    if (!f || fwrite(out, sizeof(double), 9 * (size_t)count, f) != 9 * (size_t)count) return 2;
    fclose(f);
    return 0;
}
