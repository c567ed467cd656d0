/* ALO study on one target, printed to 17 digits (tests/test_ik.py runs it under sanitizers and compares with
 * the shared library). Compiled with the model's generated C and -DFK_POSE=... -DFK_POSITION=... -DJACOBIAN=...
 * Usage: alo_check x y z runs seed  (joint limits [-pi, pi], 6 revolute joints) */
#include <stdio.h>
#include <stdlib.h>

#include "serial_alo_study.h"

int FK_POSE(const double *q, double *T);
int FK_POSITION(const double *q, double *p);
int JACOBIAN(const double *q, double *J);

int main(int argc, char **argv)
{
    double lower[6], upper[6], target[3], errors[64], q[64 * 6], curves[64 * 80];
    int revolute[6], j, runs;
    mg_serial_ik_robot robot;
    mg_alo_params params = {6, 40, 80, NULL, NULL, 6.0, 0};
    static double work[8192];
    if (argc != 6) return 2;
    for (j = 0; j < 3; ++j) target[j] = atof(argv[1 + j]);
    runs = atoi(argv[4]);
    if (runs < 1 || runs > 64 || mg_alo_workspace_bytes(6, 40) > sizeof work) return 2;
    for (j = 0; j < 6; ++j) {
        lower[j] = -3.141592653589793;
        upper[j] = 3.141592653589793;
        revolute[j] = 1;
    }
    robot.n = 6;
    robot.fk_pose = FK_POSE;
    robot.fk_position = FK_POSITION;
    robot.jacobian = JACOBIAN;
    robot.lower = lower;
    robot.upper = upper;
    robot.revolute = revolute;
    robot.fk_pose_jacobian = NULL;
    if (mg_serial_alo_study(&robot, target, &params, strtoull(argv[5], NULL, 10), runs, work, errors, q, curves))
        return 1;
    for (j = 0; j < runs; ++j) printf("%.17g\n", errors[j]);
    return 0;
}
