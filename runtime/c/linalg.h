/* Small dense linear algebra shared by the runtime solvers (row-major, in place, no allocation).
 * Embeddable C99, libm only. */
#ifndef MG_LINALG_H
#define MG_LINALG_H

/* cdef-begin */
/* Solve A x = b for the n x n row-major A by LU with partial pivoting; A is overwritten, b becomes x.
 * Returns 0, or 1 if a pivot is below 1e-14 times the largest entry of A (singular) or x is not finite. */
int mg_lu_solve(int n, double *A, double *b);

/* Solve A x = b for the symmetric positive definite n x n row-major A (lower triangle read) by Cholesky;
 * A's lower triangle is overwritten, b becomes x. Returns 0, or 1 if A is not positive definite. */
int mg_cholesky_solve(int n, double *A, double *b);
/* LU factorisation with partial pivoting of the n x n row-major A in place (L unit lower, U upper), row
 * permutation in perm[n] (neither may be NULL; n >= 1). Returns 0, or 1 if a pivot is below 1e-14 times the
 * largest entry of A or not finite (A is then not usable). */
int mg_lu_factor(int n, double *A, int *perm);

/* b (n entries, not NULL) becomes the solution x of A x = b, A factored by mg_lu_factor (LU, perm not NULL). */
void mg_lu_apply(int n, const double *LU, const int *perm, double *b);
/* cdef-end */

#endif
