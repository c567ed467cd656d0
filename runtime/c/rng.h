/* Random numbers of the runtime solvers: xoshiro256** seeded by splitmix64 (the same seed gives the same
 * sequence, bit for bit, on any platform). Used by the ALO optimiser (alo.h) and the IK restarts (serial_ik.h).
 * Embeddable C99: the state is the caller's, no statics, integer arithmetic only (mg_rng_uniform excepted, which is
 * left out of single-precision builds).
 */
#ifndef MG_RNG_H
#define MG_RNG_H

#include <stdint.h>

#include "mg_real.h"

#ifdef __cplusplus
extern "C" {
#endif

/* cdef-begin */
/* xoshiro256** state; seed it with mg_rng_seed. rng is never NULL in these three (NULL: nothing is done, 0 is
 * returned). */
typedef struct { uint64_t s[4]; } mg_rng;

/* Seed the generator from (seed, stream) through splitmix64; distinct streams give independent sequences. */
void mg_rng_seed(mg_rng *rng, uint64_t seed, uint64_t stream);
/* Next 64 random bits. */
uint64_t mg_rng_next(mg_rng *rng);
/* Uniform double in [0, 1) with 53 random bits. */
double mg_rng_uniform(mg_rng *rng);
/* Uniform mg_real in [0, 1): 53 random bits in double precision, 24 in single. */
mg_real mg_rng_uniform_real(mg_rng *rng);
/* cdef-end */

#ifdef __cplusplus
}
#endif

#endif
