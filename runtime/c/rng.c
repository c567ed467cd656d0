/* Random numbers: splitmix64 seeding, xoshiro256** generation; see rng.h. */
#include "rng.h"

static uint64_t splitmix64(uint64_t *x)
{
    uint64_t z = (*x += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

void mg_rng_seed(mg_rng *rng, uint64_t seed, uint64_t stream)
{
    uint64_t x = seed ^ (stream * 0xD1B54A32D192ED03ull);
    int i;
    if (!rng) return;
    for (i = 0; i < 4; ++i) rng->s[i] = splitmix64(&x);
}

static uint64_t rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

uint64_t mg_rng_next(mg_rng *rng)
{
    uint64_t *s, result, t;
    if (!rng) return 0;
    s = rng->s;
    result = rotl(s[1] * 5u, 7) * 9u;
    t = s[1] << 17;
    s[2] ^= s[0];
    s[3] ^= s[1];
    s[1] ^= s[2];
    s[0] ^= s[3];
    s[2] ^= t;
    s[3] = rotl(s[3], 45);
    return result;
}

#ifndef MG_REAL_FLOAT
double mg_rng_uniform(mg_rng *rng) { return (double)(mg_rng_next(rng) >> 11) * (1.0 / 9007199254740992.0); }
#endif

mg_real mg_rng_uniform_real(mg_rng *rng)
{
#ifdef MG_REAL_FLOAT
    return (mg_real)(mg_rng_next(rng) >> 40) * (1.0f / 16777216.0f);   /* 2^-24 */
#else
    return (mg_real)(mg_rng_next(rng) >> 11) * (1.0 / 9007199254740992.0);   /* 2^-53 */
#endif
}
