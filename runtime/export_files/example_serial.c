/* Example controller for `@MODEL@`: a fixed-rate loop (1 kHz nominal) that tracks a joint-space trajectory given
 * as tool poses, solves the pose IK each cycle seeded with the previous cycle's answer, and checks the answer by
 * forward kinematics. Exit status 0 when every cycle converged and every FK check passed.
 *
 * Build: cc -std=c99 -O2 *.c -lm (this file is the only one with main). */
#include <stdio.h>
#include <time.h>

#include "@MODEL@.h"
#include "@MODEL@_robot.h"

#define CYCLES 2000
#define RATE_HZ 1000

int main(void)
{
    static const mg_real lower[@PMODEL@_NQ] = @PMODEL@_LOWER_INIT, upper[@PMODEL@_NQ] = @PMODEL@_UPPER_INIT;
    mg_serial_ik_robot robot;
    mg_serial_ik_options options;
    mg_serial_ik_result result;
    mg_real q[@PMODEL@_NQ], q_ref[@PMODEL@_NQ], T_target[16], T_check[16];
    mg_real worst_error = MG_R(0.0);
    long failures = 0, iterations = 0, worst_iterations = 0;
    int k, j;
    clock_t start;

    if (@MODEL@_robot_init(&robot) != MG_OK) return 2;
    mg_serial_ik_default_options(&options);
    options.max_restarts = 2;   /* real time: a bounded worst case (README: worst-case iteration bounds) */

    for (k = 0; k <= CYCLES; ++k) {   /* the trajectory: each joint swings around mid-range */
        if (k == 1) start = clock();
        for (j = 0; j < @PMODEL@_NQ; ++j) {
            mg_real mid = MG_R(0.5) * (lower[j] + upper[j]), half = MG_R(0.5) * (upper[j] - lower[j]);
            mg_real t = (mg_real)k / (mg_real)RATE_HZ;
            q_ref[j] = mid + MG_R(0.4) * half * MG_SIN(MG_R(3.0) * t + (mg_real)j);
        }
        if (@MODEL@_fk_pose(q_ref, T_target) != 0) return 2;
        if (k == 0) {   /* the controller starts from the measured configuration */
            for (j = 0; j < @PMODEL@_NQ; ++j) q[j] = q_ref[j];
            continue;
        }
        /* q holds the previous cycle's answer: the seed */
        if (mg_serial_ik_solve(&robot, &options, 6, T_target, q, q, &result) != MG_OK) {
            ++failures;
            continue;
        }
        iterations += result.iterations;
        if (result.iterations > worst_iterations) worst_iterations = result.iterations;
        if (@MODEL@_fk_pose(q, T_check) != 0) return 2;
        {   /* FK check: the position of the answer against the target */
            mg_real dx = T_check[3] - T_target[3], dy = T_check[7] - T_target[7], dz = T_check[11] - T_target[11];
            mg_real e = MG_SQRT(dx * dx + dy * dy + dz * dz);
            if (e > worst_error) worst_error = e;
            if (!(e <= MG_R(10.0) * options.tol_position)) ++failures;
        }
    }
    printf("@MODEL@ (%s): %d cycles, %ld failures, worst FK check %.3g, iterations mean %.2f max %ld, "
           "%.2f us per cycle\n", sizeof(mg_real) == sizeof(float) ? "float" : "double", CYCLES, failures,
           (double)worst_error, (double)iterations / (double)CYCLES, worst_iterations,
           1e6 * (double)(clock() - start) / (double)CLOCKS_PER_SEC / (double)CYCLES);
    return failures ? 1 : 0;
}
