/* Numeric kernels of the truss's all-solutions path (kind "vgt"): back-substitution through eqs (4),
 * Newton polishing, and root refinement of det P(lambda) of eq (18); called from runtime/vgt.
 * Not needed by a controller (its per-cycle code is vgt_track.h).
 *
 * C99: no malloc, no mutable statics, libm only.
 */
#ifndef MG_VGT_OFFLOAD_H
#define MG_VGT_OFFLOAD_H
/* cdef-begin */
/* Bounds of the arguments (the functions below do nothing, or return -1, outside them; NULL arrays likewise):
 * points per call, degree of P(lam), iteration steps. */
enum { MG_VGT_MAX_POINTS = 100000000, MG_VGT_MAX_DEGREE = 64, MG_VGT_MAX_STEPS = 100000 };
/* --- All solutions (runtime/vgt.py): the numeric kernels of back-substitution and root polishing -------
 * Complex numbers are stored as (re, im) pairs of doubles.  k[54] are the k_ij of eqs (4) in the rotated
 * half-angles, row i a 3x3 form in [x^2, x, 1] x [y^2, y, 1]; equation i couples z[a_i] with z[b_i],
 * (a, b) = (0,3), (0,5), (2,5), (2,4), (1,4), (1,3); z = (x1, x2, x3, y1, y2, y3). */

/* For each of n values y3[n] (complex): the 32 chains x1, x3 <- y3 (eqs 2, 3); y1 <- x1 (eq 1);
 * x2 <- y1 (eq 6); y2 <- x2 (eq 5), as z[n*32*6] (complex), chain index 16 i_x1 + 8 i_y1 + 4 i_x2 + 2 i_y2
 * + i_x3; res[n*32]: relative residual of the unused eq 4 (x3, y2), +inf when not finite. */
void mg_vgt_back_substitute(long n, const double *k, const double *y3, double *z, double *res);

/* Newton on the six biquadratics (4) from each of n points z[n*6] (complex, in: starts, out: answers),
 * at most max_iter steps; a row stops when its step is below 1e-13 relative, at a singular or
 * non-finite Jacobian, or when it wanders (after 6 steps, 3 steps in a row not 10% shorter). res[n] out: max over the six equations of |E_i| / sum |terms|, +inf if not finite. */
void mg_vgt_newton_biquadratic(long n, const double *k, double *z, int max_iter, double *res);

/* Relative residuals (as above) of the six biquadratics at n points z[n*6] (complex): res[n*6]. */
void mg_vgt_biquadratic_residual(long n, const double *k, const double *z, double *res);

/* det P(lam), P(lam) = sum_j lam^j M[j] (deg+1 real size x size matrices, row-major, size <= 20): Aberth-Ehrlich
 * iterations on all n roots lam[n] (complex, in/out) at once, at most steps; det'/det = tr(P^-1 P') by
 * forward-differentiated Gaussian elimination.  A root whose step is not finite or larger than half its
 * size keeps its value.  work[2n] scratch.  Returns the number of iterations done, -1 on bad arguments. */
int mg_vgt_det_refine(long n, int deg, int size, const double *M, double *lam, int steps, double *work);

/* Newton on det P(lam) / prod_k (lam - known_k)^counts_k from each of n starts lam[n] (complex, in/out),
 * at most steps each; a start whose step is not finite or larger than half its size becomes NaN.
 * known[nknown] complex, counts[nknown] real. Returns 0, -1 on bad arguments. */
int mg_vgt_det_deflated(long n, int deg, int size, const double *M, double *lam, long nknown,
                        const double *known, const double *counts, int steps);
/* cdef-end */
#endif
