/* Per-solve wall time of mg_serial_ik_solve over a list of targets (driver for bench/bench_ik.py).
 *
 * Compiled with the model's generated C and runtime/c/{ik,alo}.c, with -DFK_POSE=<model>_fk_pose
 * -DFK_POSITION=<model>_fk_position -DJACOBIAN=<model>_jacobian_geometric and, to use the fused kernel,
 * -DFK_POSE_JACOBIAN=<model>_fk_pose_jacobian.
 * Usage: ik_timing DIM N COUNT NEAREST in.bin out.bin [kernels.bin|- [seeds.bin]]
 *   in.bin: lower[N] upper[N] revolute[N] seed_q[N] targets[COUNT * (DIM == 3 ? 3 : 16)]   (doubles)
 *   out.bin: per target seconds, success, position_error, orientation_error, iterations, q[N]  (doubles)
 *   kernels.bin: nanoseconds per call of FK_POSE, JACOBIAN and FK_POSE_JACOBIAN (0 without it) over the answers
 *   seeds.bin: a seed table for mg_serial_ik_robot: K, seed_q[K * N], seed_pose[K * 16]  (doubles)
 * Every target is solved once untimed (warm-up), then timed one solve at a time.
 */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "serial_ik.h"

int FK_POSE(const double *q, double *T);
int FK_POSITION(const double *q, double *p);
int JACOBIAN(const double *q, double *J);
#ifdef FK_POSE_JACOBIAN
int FK_POSE_JACOBIAN(const double *q, double *T, double *J);
#endif

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static int read_doubles(FILE *f, double *x, size_t count)
{
    return fread(x, sizeof(double), count, f) == count;
}

int main(int argc, char **argv)
{
    int dim, n, nearest, revolute[MG_SERIAL_IK_MAX_JOINTS], j;
    long count, i, width;
    double lower[MG_SERIAL_IK_MAX_JOINTS], upper[MG_SERIAL_IK_MAX_JOINTS], rev[MG_SERIAL_IK_MAX_JOINTS], seed[MG_SERIAL_IK_MAX_JOINTS];
    double *targets, *out, q[MG_SERIAL_IK_MAX_JOINTS], *table = NULL, k_seeds = 0.0;
    int kernels = argc >= 8 && strcmp(argv[7], "-") != 0;
    mg_serial_ik_robot robot;
    mg_serial_ik_options options;
    mg_serial_ik_result result;
    FILE *f;

    if (argc < 7 || argc > 9) {
        fprintf(stderr, "usage: %s DIM N COUNT NEAREST in.bin out.bin [kernels.bin|- [seeds.bin]]\n", argv[0]);
        return 2;
    }
    dim = atoi(argv[1]);
    n = atoi(argv[2]);
    count = atol(argv[3]);
    nearest = atoi(argv[4]);
    width = dim == 3 ? 3 : 16;
    if (n < 1 || n > MG_SERIAL_IK_MAX_JOINTS || count < 1 || (dim != 3 && dim != 6)) return 2;
    targets = malloc(sizeof(double) * (size_t)(count * width));
    out = malloc(sizeof(double) * (size_t)(count * (5 + n)));
    f = fopen(argv[5], "rb");
    if (!targets || !out || !f || !read_doubles(f, lower, (size_t)n) || !read_doubles(f, upper, (size_t)n) ||
        !read_doubles(f, rev, (size_t)n) || !read_doubles(f, seed, (size_t)n) ||
        !read_doubles(f, targets, (size_t)(count * width))) {
        fprintf(stderr, "cannot read %s\n", argv[5]);
        return 2;
    }
    fclose(f);
    for (j = 0; j < n; ++j) revolute[j] = rev[j] != 0.0;
    robot.n = n;
    robot.fk_pose = FK_POSE;
    robot.fk_position = FK_POSITION;
    robot.jacobian = JACOBIAN;
    robot.lower = lower;
    robot.upper = upper;
    robot.revolute = revolute;
#ifdef FK_POSE_JACOBIAN
    robot.fk_pose_jacobian = FK_POSE_JACOBIAN;
#else
    robot.fk_pose_jacobian = NULL;
#endif
    robot.n_seeds = 0;
    robot.seed_q = NULL;
    robot.seed_pose = NULL;
    if (argc == 9) {
        f = fopen(argv[8], "rb");
        if (!f || !read_doubles(f, &k_seeds, 1) || k_seeds < 1 || k_seeds > 1e7 ||
            !(table = malloc(sizeof(double) * (size_t)k_seeds * (size_t)(n + 16))) ||
            !read_doubles(f, table, (size_t)k_seeds * (size_t)(n + 16))) {
            fprintf(stderr, "cannot read %s\n", argv[8]);
            return 2;
        }
        fclose(f);
        robot.n_seeds = (int)k_seeds;
        robot.seed_q = table;
        robot.seed_pose = table + (size_t)k_seeds * (size_t)n;
    }
    mg_serial_ik_default_options(&options);
    options.nearest = nearest;

    for (i = 0; i < count; ++i) mg_serial_ik_solve(&robot, &options, dim, targets + i * width, seed, q, &result);
    for (i = 0; i < count; ++i) {
        double *o = out + i * (5 + n), t0 = now();
        mg_serial_ik_solve(&robot, &options, dim, targets + i * width, seed, q, &result);
        o[0] = now() - t0;
        o[1] = result.success;
        o[2] = result.position_error;
        o[3] = result.orientation_error;
        o[4] = result.iterations;
        for (j = 0; j < n; ++j) o[5 + j] = q[j];
    }
    if (table) {   /* the table search alone: solves started at their answers (no LM step), with and without it */
        double t[2] = {0.0, 0.0};
        int pass, with;
        for (pass = 0; pass < 2; ++pass)
            for (with = 0; with < 2; ++with) {
                double t0 = now();
                robot.n_seeds = with ? (int)k_seeds : 0;
                for (i = 0; i < count; ++i)
                    mg_serial_ik_solve(&robot, &options, dim, targets + i * width, out + i * (5 + n) + 5, q, &result);
                t[with] = now() - t0;
            }
        robot.n_seeds = (int)k_seeds;
        printf("table_search_ns %.1f\n", (t[1] - t[0]) / (double)count * 1e9);
    }
    f = fopen(argv[6], "wb");
    if (!f || fwrite(out, sizeof(double), (size_t)(count * (5 + n)), f) != (size_t)(count * (5 + n))) return 2;
    fclose(f);
    if (kernels) {   /* the generated kernels alone, at the answers (one untimed pass first) */
        double ns[3] = {0.0, 0.0, 0.0}, T[16], J[6 * MG_SERIAL_IK_MAX_JOINTS];
        volatile double sink = 0.0;   /* keeps the calls */
        int pass, k;
        for (k = 0; k < 3; ++k) {
#ifndef FK_POSE_JACOBIAN
            if (k == 2) break;
#endif
            for (pass = 0; pass < 2; ++pass) {
                double t0 = now();
                for (i = 0; i < count; ++i) {
                    const double *qi = out + i * (5 + n) + 5;
                    if (k == 0) FK_POSE(qi, T);
                    else if (k == 1) JACOBIAN(qi, J);
#ifdef FK_POSE_JACOBIAN
                    else FK_POSE_JACOBIAN(qi, T, J);
#endif
                    sink += T[3] + J[0];
                }
                ns[k] = (now() - t0) / (double)count * 1e9;
            }
        }
        f = fopen(argv[7], "wb");
        if (!f || fwrite(ns, sizeof(double), 3, f) != 3) return 2;
        fclose(f);
    }
    free(targets);
    free(table);
    free(out);
    return 0;
}
