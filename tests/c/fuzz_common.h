/* Shared helpers of the libFuzzer targets (tests/c/fuzz_*.c): the input bytes read as raw doubles and ints, so
 * NaN, inf, subnormals and huge values all occur; a broken contract aborts (libFuzzer reports it). */
#ifndef MG_FUZZ_COMMON_H
#define MG_FUZZ_COMMON_H

#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
    const uint8_t *data;
    size_t size, at;
} fuzz_reader;

/* The next 8 bytes as a double (zeros past the end). */
static double fuzz_double(fuzz_reader *r)
{
    double v = 0.0;
    if (r->at + sizeof v <= r->size) memcpy(&v, r->data + r->at, sizeof v);
    r->at += sizeof v;
    return v;
}

static int fuzz_int(fuzz_reader *r)
{
    int v = 0;
    if (r->at + sizeof v <= r->size) memcpy(&v, r->data + r->at, sizeof v);
    r->at += sizeof v;
    return v;
}

static int fuzz_all_finite(const double *x, int n)
{
    int i;
    for (i = 0; i < n; ++i)
        if (!isfinite(x[i])) return 0;
    return 1;
}

#define FUZZ_REQUIRE(cond)                                                                                    \
    do {                                                                                                      \
        if (!(cond)) {                                                                                        \
            fprintf(stderr, "contract broken at %s:%d: %s\n", __FILE__, __LINE__, #cond);                     \
            abort();                                                                                          \
        }                                                                                                     \
    } while (0)

#endif
