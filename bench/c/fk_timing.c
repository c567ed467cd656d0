#define _POSIX_C_SOURCE 199309L
/* Timing loop for a serial model's fk_pose and fk_pose + jacobian_geometric: mechgen's generated C
 * against CasADi's generated C for the same expressions.  Built by bench/bench_codegen.py with
 *   -DNQ=<joints> -DOURS_FK=<fn> -DOURS_J=<fn> -DOURS_FJ=<fn> and CasADi's file providing ca_fk_pose / ca_jacobian.
 * Prints "name ns_per_call" lines. */
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

int OURS_FK(const double *q, double *T);
int OURS_J(const double *q, double *J);
int OURS_FJ(const double *q, double *T, double *J);
typedef long long casadi_int;
int ca_fk_pose(const double **arg, double **res, casadi_int *iw, double *w, int mem);
int ca_jacobian(const double **arg, double **res, casadi_int *iw, double *w, int mem);

#define N_INPUTS 1024

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

int main(int argc, char **argv)
{
    static double Q[N_INPUTS][NQ], T[16], J[6 * NQ], w[4096];
    static casadi_int iw[256];
    long reps = argc > 1 ? atol(argv[1]) : 200000, r;
    double sink = 0, t0;
    int i, k;
    unsigned s = 12345u;
    for (i = 0; i < N_INPUTS; ++i)
        for (k = 0; k < NQ; ++k) { s = s * 1103515245u + 12345u; Q[i][k] = (s >> 8) / 16777216.0 * 6.2 - 3.1; }
    for (int pass = 0; pass < 2; ++pass) {           /* first pass warms up */
        t0 = now();
        for (r = 0; r < reps; ++r) { OURS_FK(Q[r & (N_INPUTS - 1)], T); sink += T[3]; }
        if (pass) printf("mechgen_fk %.2f\n", 1e9 * (now() - t0) / reps);
        t0 = now();
        for (r = 0; r < reps; ++r) {
            const double *arg[1] = {Q[r & (N_INPUTS - 1)]};
            double *res[1] = {T};
            ca_fk_pose(arg, res, iw, w, 0); sink += T[3];
        }
        if (pass) printf("casadi_fk %.2f\n", 1e9 * (now() - t0) / reps);
        t0 = now();
        for (r = 0; r < reps; ++r) {
            OURS_FK(Q[r & (N_INPUTS - 1)], T); OURS_J(Q[r & (N_INPUTS - 1)], J); sink += T[3] + J[1];
        }
        if (pass) printf("mechgen_fk_jac %.2f\n", 1e9 * (now() - t0) / reps);
        t0 = now();
        for (r = 0; r < reps; ++r) { OURS_FJ(Q[r & (N_INPUTS - 1)], T, J); sink += T[3] + J[1]; }
        if (pass) printf("mechgen_fused_fk_jac %.2f\n", 1e9 * (now() - t0) / reps);
        t0 = now();
        for (r = 0; r < reps; ++r) {
            const double *arg[1] = {Q[r & (N_INPUTS - 1)]};
            double *res[1] = {T}, *resj[1] = {J};
            ca_fk_pose(arg, res, iw, w, 0); ca_jacobian(arg, resj, iw, w, 0); sink += T[3] + J[1];
        }
        if (pass) printf("casadi_fk_jac %.2f\n", 1e9 * (now() - t0) / reps);
    }
    fprintf(stderr, "checksum %g\n", sink);
    return 0;
}
