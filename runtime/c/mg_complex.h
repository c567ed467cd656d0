/* Small complex arithmetic on (re, im) structs for the runtime's C (no <complex.h>: its support varies on
 * embedded compilers, and cffi cannot pass it).  Header-only, static inline. */
#ifndef MG_COMPLEX_H
#define MG_COMPLEX_H
#include <math.h>

typedef struct {
    double re, im;
} cx;

static inline cx cx_make(double re, double im) { cx z; z.re = re; z.im = im; return z; }
static inline cx cx_load(const double *p) { return cx_make(p[0], p[1]); }
static inline void cx_store(double *p, cx z) { p[0] = z.re; p[1] = z.im; }
static inline cx cx_add(cx a, cx b) { return cx_make(a.re + b.re, a.im + b.im); }
static inline cx cx_sub(cx a, cx b) { return cx_make(a.re - b.re, a.im - b.im); }
static inline cx cx_mul(cx a, cx b) { return cx_make(a.re * b.re - a.im * b.im, a.re * b.im + a.im * b.re); }
static inline cx cx_scale(cx a, double s) { return cx_make(a.re * s, a.im * s); }
static inline double cx_abs(cx a)                  /* hypot only where squaring would over- or underflow */
{
    double s = a.re * a.re + a.im * a.im;
    return (s > 1e-290 && s < 1e290) ? sqrt(s) : hypot(a.re, a.im);
}
static inline int cx_finite(cx a) { return isfinite(a.re) && isfinite(a.im); }
static inline double cx_abs1(cx a) { return fabs(a.re) + fabs(a.im); }   /* pivoting size, as LAPACK */

#endif
