/* libFuzzer target: mg_serial_ik_solve on the Toz arm with fuzzed target, seed and options. Whatever the input,
 * it returns a documented status, q_out is finite, and a success meets the tolerance. */
#include "fuzz_common.h"
#include "serial_ik.h"
#include "toz2017_offset_wrist.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fuzz_reader r = {data, size, 0};
    double lower[6], upper[6], target[16], seed[6], q[6];
    int revolute[6], j, s, dim = size && (data[0] & 1) ? 6 : 3, flags = size > 1 ? data[1] : 0;
    mg_serial_ik_robot robot;
    mg_serial_ik_options o;
    mg_serial_ik_result res;
    r.at = 2;
    memset(&robot, 0, sizeof robot);
    for (j = 0; j < 6; ++j) {
        lower[j] = -3.141592653589793;
        upper[j] = 3.141592653589793;
        revolute[j] = 1;
    }
    if (flags & 2) {   /* fuzzed limits */
        lower[1] = fuzz_double(&r);
        upper[1] = fuzz_double(&r);
    }
    robot.n = 6;
    robot.fk_pose = toz2017_offset_wrist_fk_pose;
    robot.fk_position = toz2017_offset_wrist_fk_position;
    robot.jacobian = toz2017_offset_wrist_jacobian_geometric;
    robot.fk_pose_jacobian = (flags & 4) ? toz2017_offset_wrist_fk_pose_jacobian : NULL;
    robot.lower = lower;
    robot.upper = upper;
    robot.revolute = revolute;
    for (j = 0; j < 16; ++j) target[j] = fuzz_double(&r);
    if (flags & 8) {   /* a valid pose with a fuzzed position: exercises the solver rather than the checks */
        static const double I[16] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
        double p[3] = {target[0], target[1], target[2]};
        memcpy(target, I, sizeof I);
        target[3] = p[0];
        target[7] = p[1];
        target[11] = p[2];
        if (dim == 3) memcpy(target, p, sizeof p);
    }
    for (j = 0; j < 6; ++j) seed[j] = fuzz_double(&r);
    mg_serial_ik_default_options(&o);
    o.max_restarts = 3;   /* keeps one input fast; the bound itself is fuzzed when flags & 16 */
    if (flags & 16) {
        o.max_iter = fuzz_int(&r);
        o.max_restarts = fuzz_int(&r) % 8;
        o.tol_position = fuzz_double(&r);
        o.tol_orientation = fuzz_double(&r);
        o.damping = fuzz_double(&r);
        o.nearest = fuzz_int(&r);
        if (o.max_iter > 200) o.max_iter = 200;
    }
    s = mg_serial_ik_solve(&robot, &o, dim, target, seed, q, (flags & 32) ? NULL : &res);
    FUZZ_REQUIRE(s == MG_OK || s == MG_E_ARGUMENT || s == MG_E_NOT_CONVERGED || s == MG_E_EVALUATION);
    if (s != MG_E_ARGUMENT || fuzz_all_finite(lower, 6)) {
        /* q_out is written (finite) whenever the robot and the pointers were valid */
        if (s != MG_E_ARGUMENT) FUZZ_REQUIRE(fuzz_all_finite(q, 6));
    }
    if (s == MG_OK && !(flags & 32)) FUZZ_REQUIRE(res.position_error < o.tol_position && res.status == MG_OK);
    return 0;
}
