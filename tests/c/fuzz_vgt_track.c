/* libFuzzer target: the VGT controller step mg_vgt_track_step on the triple-octahedron model with fuzzed pose,
 * previous angles, iteration bound and tolerance: a documented status, angles finite, lengths finite on
 * success. */
#include "fuzz_common.h"
#include "vgt_track.h"
#include "xu2001_triple_octahedron.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fuzz_reader r = {data, size, 0};
    double pose[16], angles[6], lengths[6];
    int j, s, max_iter, flags = size ? data[0] : 0;
    double tol;
    mg_vgt_model m;
    mg_vgt_report rep;
    r.at = 1;
    m.constraint_residual = xu2001_triple_octahedron_constraint_residual;
    m.fk_residual = xu2001_triple_octahedron_fk_residual;
    m.actuator_lengths = xu2001_triple_octahedron_actuator_lengths;
    for (j = 0; j < 16; ++j) pose[j] = fuzz_double(&r);
    if (flags & 1) {   /* a rigid pose (identity rotation) with a fuzzed translation */
        double p[3] = {pose[0], pose[1], pose[2]};
        static const double I[16] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
        memcpy(pose, I, sizeof I);
        pose[3] = p[0];
        pose[7] = p[1];
        pose[11] = p[2];
    }
    for (j = 0; j < 6; ++j) angles[j] = fuzz_double(&r);
    max_iter = (flags & 2) ? fuzz_int(&r) : 20;
    tol = (flags & 4) ? fuzz_double(&r) : 1e-9;
    if (max_iter > 200) max_iter = 200;   /* keeps one input fast; larger bounds are refused or merely slower */
    for (j = 0; j < 6; ++j) lengths[j] = 0.0;
    {
        double before[6];
        memcpy(before, angles, sizeof before);
        s = mg_vgt_track_step(&m, pose, angles, lengths, max_iter, tol, &rep);
        FUZZ_REQUIRE(s == MG_OK || s == MG_E_ARGUMENT || s == MG_E_NOT_CONVERGED || s == MG_E_EVALUATION ||
                     s == MG_E_SINGULAR);
        FUZZ_REQUIRE(s == rep.status);
        if (s == MG_OK) FUZZ_REQUIRE(fuzz_all_finite(angles, 6) && fuzz_all_finite(lengths, 6));
        else FUZZ_REQUIRE(memcmp(before, angles, sizeof before) == 0);   /* on failure angles are left alone */
    }
    return 0;
}
