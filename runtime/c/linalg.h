/* Small dense linear algebra shared by the runtime solvers (row-major, in place, no allocation).
 * Embeddable C99, libm only. Statuses are those of mg_status.h.
 * Pointers: A and b must not be NULL (MG_E_ARGUMENT); n must be in 1..MG_LINALG_MAX_N (MG_E_ARGUMENT), A holds
 * n*n numbers and b n numbers. Every loop runs at most n^3 times. */
#ifndef MG_LINALG_H
#define MG_LINALG_H

#include "mg_status.h"

#ifdef __cplusplus
extern "C" {
#endif

/* cdef-begin */
enum { MG_LINALG_MAX_N = 1024 };   /* the largest n accepted: n*n fits in an int */

/* Solve A x = b for the n x n row-major A by LU with partial pivoting; A is overwritten, b becomes x.
 * Returns MG_OK; MG_E_ARGUMENT (NULL pointer, n out of range; nothing written); MG_E_INPUT if an entry of A or b
 * is not finite (nothing written); MG_E_SINGULAR if a pivot is below 1e-14 times the largest entry of A;
 * MG_E_OUTPUT if x came out non-finite (overflow). */
int mg_lu_solve(int n, double *A, double *b);

/* Solve A x = b for the symmetric positive definite n x n row-major A (lower triangle read) by Cholesky;
 * A's lower triangle is overwritten, b becomes x. Returns MG_OK; MG_E_ARGUMENT, MG_E_INPUT (lower triangle of A
 * or b not finite) as mg_lu_solve; MG_E_SINGULAR if A is not positive definite; MG_E_OUTPUT if x is not
 * finite. */
int mg_cholesky_solve(int n, double *A, double *b);
/* LU factorisation with partial pivoting of the n x n row-major A in place (L unit lower below the diagonal, U
 * upper above it, and the diagonal holding 1/U_ii: mg_lu_apply then needs no division), row permutation in
 * perm[n] (neither may be NULL; n >= 1). Returns 0, or 1 if a pivot is below 1e-14 times the largest entry of A
 * or not finite (A is then not usable). */
int mg_lu_factor(int n, double *A, int *perm);

/* b (n entries, not NULL) becomes the solution x of A x = b, A factored by mg_lu_factor (LU, perm not NULL). */
void mg_lu_apply(int n, const double *LU, const int *perm, double *b);
/* cdef-end */

#ifdef __cplusplus
}
#endif

#endif
