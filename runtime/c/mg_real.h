/* The scalar type of the runtime solvers that can run in single precision (serial_ik, rng): mg_real is double,
 * or float when MG_REAL_FLOAT is defined (the `mechgen export --precision float` package defines it in its
 * headers). Math functions and constants come in the matching precision, so a float build has no double
 * arithmetic; tolerances scale with the precision (MG_REAL_EPS).
 *
 * Embeddable C99, no state.
 */
#ifndef MG_REAL_H
#define MG_REAL_H

#include <float.h>
#include <math.h>

#ifdef MG_REAL_FLOAT
typedef float mg_real;
#define MG_R(x) x##f               /* a literal in mg_real precision */
#define MG_REAL_EPS FLT_EPSILON
#define MG_REAL_TINY 1e-37f         /* a positive number far below any meaningful value, above FLT_MIN */
#define MG_REAL_HUGE HUGE_VALF
#define MG_SQRT sqrtf
#define MG_FABS fabsf
#define MG_FMOD fmodf
#define MG_FLOOR floorf
#define MG_ATAN2 atan2f
#define MG_COS cosf
#define MG_SIN sinf
#else
/* cdef-begin */
typedef double mg_real;
/* cdef-end */
#define MG_R(x) x
#define MG_REAL_EPS DBL_EPSILON
#define MG_REAL_TINY 1e-300
#define MG_REAL_HUGE HUGE_VAL
#define MG_SQRT sqrt
#define MG_FABS fabs
#define MG_FMOD fmod
#define MG_FLOOR floor
#define MG_ATAN2 atan2
#define MG_COS cos
#define MG_SIN sin
#endif

#endif
