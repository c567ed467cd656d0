/* The one status convention of mechgen's C: every runtime entry point that can fail returns (or reports) one of
 * these codes. Generated model code (generated/<model>/<model>.h) returns 0, 1 or 2 with the same meanings as
 * MG_OK, MG_E_INPUT and MG_E_OUTPUT, so a solver can pass a generated function's status on unchanged.
 *
 * Embeddable C99, no state.
 */
#ifndef MG_STATUS_H
#define MG_STATUS_H
#ifdef __cplusplus
extern "C" {
#endif
/* cdef-begin */
enum {
    MG_OK = 0,                /* success */
    MG_E_INPUT = 1,           /* an input is NaN or infinite (generated code: the same value) */
    MG_E_OUTPUT = 2,          /* a result is NaN or infinite (generated code: the same value) */
    MG_E_ARGUMENT = 3,        /* a required pointer is NULL, or a size or an option is out of its documented range */
    MG_E_EVALUATION = 4,      /* a generated function called by a solver returned non-zero */
    MG_E_NOT_CONVERGED = 5,   /* an iteration reached its bound without meeting its tolerance */
    MG_E_SINGULAR = 6,        /* a matrix is singular to working precision (e.g. a branch point) */
    MG_E_CONTACT_LOST = 7,    /* pinching: a normal force would become <= 0 */
    MG_E_STEP_TOO_SMALL = 8   /* an adaptive integrator's step fell below its floor */
};
/* A short English description of a status code (a string literal; never NULL). */
const char *mg_status_text(int status);
/* cdef-end */
#ifdef __cplusplus
}
#endif
#endif
