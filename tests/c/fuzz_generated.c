/* libFuzzer target: generated functions keep their contract on any input (0 means every output is finite,
 * 1 a non-finite input, 2 a non-finite output). The VGT kernels (products of unbounded inputs) and the Toz
 * arm's forward kinematics and Jacobian (bounded by proof, see the generated file). */
#include "fuzz_common.h"
#include "toz2017_offset_wrist.h"
#include "xu2001_triple_octahedron.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fuzz_reader r = {data, size, 0};
    double in[3][64], out[2][400];
    int a, i, s, which = size ? data[0] % 8 : 0;
    r.at = 1;
    for (a = 0; a < 3; ++a)
        for (i = 0; i < 64; ++i) in[a][i] = fuzz_double(&r);
    memset(out, 0, sizeof out);
    switch (which) {
    case 0: s = xu2001_triple_octahedron_sylvester_x1(in[0], out[0]); FUZZ_REQUIRE(s || fuzz_all_finite(out[0], 25)); break;
    case 1: s = xu2001_triple_octahedron_sylvester_x2(in[0], out[0]); FUZZ_REQUIRE(s || fuzz_all_finite(out[0], 25)); break;
    case 2: s = xu2001_triple_octahedron_bezout_y2(in[0], in[1], out[0]); FUZZ_REQUIRE(s || fuzz_all_finite(out[0], 400)); break;
    case 3: s = xu2001_triple_octahedron_biquadratic_coefficients(in[0], out[0]);
            FUZZ_REQUIRE(s || fuzz_all_finite(out[0], 54)); break;
    case 4: s = xu2001_triple_octahedron_constraint_residual(in[0], in[1], out[0], out[1]);
            FUZZ_REQUIRE(s || (fuzz_all_finite(out[0], 6) && fuzz_all_finite(out[1], 36))); break;
    case 5: s = xu2001_triple_octahedron_actuator_lengths(in[0], out[0]); FUZZ_REQUIRE(s || fuzz_all_finite(out[0], 6)); break;
    case 6: s = toz2017_offset_wrist_fk_pose_jacobian(in[0], out[0], out[1]);
            FUZZ_REQUIRE(s || (fuzz_all_finite(out[0], 16) && fuzz_all_finite(out[1], 36))); break;
    default: s = toz2017_offset_wrist_fk_position(in[0], out[0]); FUZZ_REQUIRE(s || fuzz_all_finite(out[0], 3)); break;
    }
    FUZZ_REQUIRE(s == 0 || s == 1 || s == 2);
    return 0;
}
