#include "linalg.h"

#include <math.h>

/* MG_OK if every x[i] (n of them) is finite, else `status`. */
static int all_finite(const double *x, int n, int status)
{
    int i;
    for (i = 0; i < n; ++i)
        if (!isfinite(x[i])) return status;
    return MG_OK;
}

int mg_lu_solve(int n, double *A, double *b)
{
    double scale = 0.0;
    int i, j, k;
    if (!A || !b || n < 1 || n > MG_LINALG_MAX_N) return MG_E_ARGUMENT;
    if (all_finite(A, n * n, 1) || all_finite(b, n, 1)) return MG_E_INPUT;
    for (i = 0; i < n * n; ++i)
        if (fabs(A[i]) > scale) scale = fabs(A[i]);
    if (!(scale > 0.0)) return MG_E_SINGULAR;
    for (k = 0; k < n; ++k) {
        int p = k;
        for (i = k + 1; i < n; ++i)
            if (fabs(A[i * n + k]) > fabs(A[p * n + k])) p = i;
        if (!(fabs(A[p * n + k]) > 1e-14 * scale)) return MG_E_SINGULAR;
        if (p != k) {
            double t;
            for (j = k; j < n; ++j) {
                t = A[k * n + j]; A[k * n + j] = A[p * n + j]; A[p * n + j] = t;
            }
            t = b[k]; b[k] = b[p]; b[p] = t;
        }
        for (i = k + 1; i < n; ++i) {
            const double f = A[i * n + k] / A[k * n + k];
            if (f == 0.0) continue;
            for (j = k + 1; j < n; ++j) A[i * n + j] -= f * A[k * n + j];
            b[i] -= f * b[k];
        }
    }
    for (i = n - 1; i >= 0; --i) {
        double s = b[i];
        for (j = i + 1; j < n; ++j) s -= A[i * n + j] * b[j];
        b[i] = s / A[i * n + i];
        if (!isfinite(b[i])) return MG_E_OUTPUT;
    }
    return MG_OK;
}

int mg_cholesky_solve(int n, double *A, double *b)
{
    int i, j, k;
    if (!A || !b || n < 1 || n > MG_LINALG_MAX_N) return MG_E_ARGUMENT;
    for (i = 0; i < n; ++i)
        if (all_finite(A + i * n, i + 1, 1)) return MG_E_INPUT;
    if (all_finite(b, n, 1)) return MG_E_INPUT;
    for (j = 0; j < n; ++j) {
        double s = A[j * n + j];
        for (k = 0; k < j; ++k) s -= A[j * n + k] * A[j * n + k];
        if (!(s > 0.0) || !isfinite(s)) return MG_E_SINGULAR;
        s = sqrt(s);
        A[j * n + j] = s;
        for (i = j + 1; i < n; ++i) {
            double t = A[i * n + j];
            for (k = 0; k < j; ++k) t -= A[i * n + k] * A[j * n + k];
            A[i * n + j] = t / s;
        }
    }
    for (i = 0; i < n; ++i) {
        double t = b[i];
        for (k = 0; k < i; ++k) t -= A[i * n + k] * b[k];
        b[i] = t / A[i * n + i];
    }
    for (i = n - 1; i >= 0; --i) {
        double t = b[i];
        for (k = i + 1; k < n; ++k) t -= A[k * n + i] * b[k];
        b[i] = t / A[i * n + i];
    }
    return all_finite(b, n, MG_E_OUTPUT);
}

int mg_lu_factor(int n, double *A, int *perm)
{
    double scale = 0.0;
    int i, j, k;
    if (!A || !perm || n < 1) return 1;
    for (i = 0; i < n * n; ++i)
        if (fabs(A[i]) > scale) scale = fabs(A[i]);
    if (!(scale > 0.0) || !isfinite(scale)) return 1;
    for (k = 0; k < n; ++k) {
        int p = k;
        for (i = k + 1; i < n; ++i)
            if (fabs(A[i * n + k]) > fabs(A[p * n + k])) p = i;
        if (!(fabs(A[p * n + k]) > 1e-14 * scale)) return 1;
        perm[k] = p;
        if (p != k)
            for (j = 0; j < n; ++j) {
                const double t = A[k * n + j];
                A[k * n + j] = A[p * n + j];
                A[p * n + j] = t;
            }
        {
            const double inv = 1.0 / A[k * n + k];   /* one division per column, kept on the diagonal */
            A[k * n + k] = inv;
            for (i = k + 1; i < n; ++i) {
                const double f = A[i * n + k] * inv;
                A[i * n + k] = f;
                if (f == 0.0) continue;
                for (j = k + 1; j < n; ++j) A[i * n + j] -= f * A[k * n + j];
            }
        }
    }
    return 0;
}

void mg_lu_apply(int n, const double *LU, const int *perm, double *b)
{
    int i, j;
    if (!LU || !perm || !b) return;
    for (i = 0; i < n; ++i) {
        const int p = perm[i];
        if (p != i) {
            const double t = b[i];
            b[i] = b[p];
            b[p] = t;
        }
    }
    /* column-oriented substitutions: the updates of one column are independent (no chain of dependent
     * multiply-adds along a row, which is what bounds the time for small n) */
    for (j = 0; j < n - 1; ++j) {
        const double bj = b[j];
        if (bj != 0.0)
            for (i = j + 1; i < n; ++i) b[i] -= LU[i * n + j] * bj;
    }
    for (j = n - 1; j >= 0; --j) {
        const double bj = b[j] * LU[j * n + j];   /* the diagonal holds 1/U_jj: no division in the chain */
        b[j] = bj;
        if (bj != 0.0)
            for (i = 0; i < j; ++i) b[i] -= LU[i * n + j] * bj;
    }
}
