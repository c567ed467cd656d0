/* Small root solvers shared by the runtime: Ehrlich-Aberth simultaneous iteration, and the certified real zeros of a
 * real trigonometric polynomial (mg_roots_trig_real, at the end).
 *
 * mg_roots_aberth finds n simultaneous approximations to the zeros of any function f given only through its
 * logarithmic derivative g(x) = f'(x) / f(x), supplied by the caller as a callback (e.g. det'/det of a matrix
 * polynomial, or p'/p of a polynomial).  f must have exactly n zeros counted with multiplicity (a polynomial
 * of degree n, the determinant of a matrix polynomial of determinant degree n, ...), otherwise the iterates
 * that have no zero to go to wander and are reported not converged.
 *
 * One sweep updates every root in place (Gauss-Seidel):
 *     x_i <- x_i - 1 / (g(x_i) - sum_{j != i} 1 / (x_i - x_j))
 * A root is converged once its step is at most tol * (1 + |x_i|); converged roots keep their value and stop
 * being evaluated, but still repel the others.  Simple zeros converge cubically, m-fold zeros only linearly
 * and to about eps^(1/m): a cluster of iterates that does not converge is how a multiple zero shows up (its
 * mean is the better estimate).
 *
 * Complex numbers are (re, im) pairs of doubles at the interface.  Caller-owned memory, no malloc, no
 * mutable statics, every loop bounded by max_iter sweeps of n roots.  Status codes: runtime/c/mg_status.h.
 */
#ifndef MG_ROOTS_H
#define MG_ROOTS_H

#include "mg_status.h"

/* cdef-begin */
/* Bounds of every entry point (beyond them: MG_E_ARGUMENT), so no call can run unboundedly long. */
enum { MG_ROOTS_MAX_N = 4096, MG_ROOTS_MAX_ITER = 100000 };
/* g(x) = f'(x)/f(x) at x = re + i im, written to *g_re, *g_im (neither NULL).  Return 0 when g was written,
 * 1 when f(x) == 0 exactly (x is a zero: the root stops there), anything else when f cannot be evaluated at
 * x (the root keeps its value for this sweep; counted in mg_roots_report.failures).  ctx: the caller's data,
 * passed through (may be NULL). */
typedef int (*mg_logderiv_fn)(void *ctx, double re, double im, double *g_re, double *g_im);

typedef struct {
    int status;          /* MG_OK: every root converged; MG_E_NOT_CONVERGED: max_iter sweeps done and some
                            root did not converge (e.g. an m-fold zero, m > 1); MG_E_ARGUMENT: a NULL
                            pointer or a size or option out of range, MG_E_INPUT: a non-finite start or
                            coefficient (in both cases nothing is written but this report) */
    int iterations;      /* sweeps done */
    int converged;       /* roots converged */
    long evaluations;    /* calls of g */
    long failures;       /* calls of g that returned neither 0 nor 1 */
    double max_step;     /* largest |step| / (1 + |x|) of the last sweep among roots not converged (0 if all) */
} mg_roots_report;

/* Ehrlich-Aberth on n roots.  roots[2n] in: distinct start points (e.g. mg_roots_start_circle, or the
 * roots of a nearby problem: a warm start), out: the approximations.  g: not NULL; ctx passed to g.
 * max_iter >= 1 sweeps at most; tol > 0 (relative step, see above; 1e-14 is near the floor).
 * converged_mask[n] (may be NULL) out: 1 for a converged root, else 0.  rep (may be NULL) out.
 * Returns rep->status. */
int mg_roots_aberth(int n, mg_logderiv_fn g, void *ctx, double *roots, int max_iter, double tol,
                    int *converged_mask, mg_roots_report *rep);

/* n start points on a circle of the given centre and radius (> 0), turned 0.4 rad off the real axis so
 * that no start is real and no two are mirror images.  roots[2n] out, not NULL.  Returns MG_OK, or
 * MG_E_ARGUMENT (n < 1, roots NULL, radius not positive) or MG_E_INPUT (a non-finite centre or radius). */
int mg_roots_start_circle(int n, double center_re, double center_im, double radius, double *roots);

/* All roots of the real polynomial c[0] + c[1] x + ... + c[deg] x^deg (coefficients low to high, finite).
 * Leading zero coefficients lower the degree: those roots are at infinity and are returned as +inf
 * (real part) and counted neither converged nor not.  Zero trailing coefficients give exact zero roots.
 * Start points: Bini's, from the upper convex hull of (i, log|c_i|) (one circle per hull edge), so roots
 * of very different sizes start near their size.  p'/p is evaluated by Horner, in the reversed
 * polynomial for |x| > 1 (no overflow).  roots[2 deg] out; deg >= 1, c not NULL; max_iter, tol,
 * converged_mask, rep as for mg_roots_aberth (rep->converged counts the finite roots converged).
 * Returns MG_OK, MG_E_NOT_CONVERGED, MG_E_ARGUMENT (also when every coefficient is zero) or MG_E_INPUT
 * (a non-finite coefficient). */
int mg_roots_poly(int deg, const double *c, double *roots, int max_iter, double tol, int *converged_mask,
                  mg_roots_report *rep);
/* As mg_roots_poly for complex coefficients c[2 (deg + 1)] = (re, im) of c_0 .. c_deg. */
int mg_roots_poly_complex(int deg, const double *c, double *roots, int max_iter, double tol,
                          int *converged_mask, mg_roots_report *rep);
/* As mg_roots_poly_complex, and a root also stops (converged) once |p(x)| is within Horner's rounding error bound
 * 2 deg eps sum |c_k| |x|^k: a multiple root stops at its attainable accuracy (~eps^(1/m) for an m-fold root)
 * within a few sweeps instead of running to max_iter. */
int mg_roots_poly_complex_rounding(int deg, const double *c, double *roots, int max_iter, double tol,
                                   int *converged_mask, mg_roots_report *rep);
/* As mg_roots_poly_complex_rounding from the caller's start points: roots[2 deg] in, distinct and finite (e.g.
 * placed from the polynomial's values on a circle the roots cluster about: fewer sweeps than Bini's starts),
 * out the roots. c_0 and c_deg must be nonzero (else MG_E_ARGUMENT); a non-finite start: MG_E_INPUT. */
int mg_roots_poly_complex_rounding_from(int deg, const double *c, double *roots, int max_iter, double tol,
                                        int *converged_mask, mg_roots_report *rep);
/* As mg_roots_poly_complex_rounding_from for a polynomial whose roots are symmetric about the unit circle (z a root
 * iff 1 / conj(z) is: self-inversive, c_k = w conj(c_{deg-k}) with |w| = 1), some of them expected to pair off the
 * circle: pair[deg] (not NULL; in and out) holds -1 for a root iterated on its own, or the index of its partner
 * (pair[pair[i]] == i, pair[i] != i); of a pair only the lower index is evaluated, the other is kept at 1 / conj of
 * it (half the work for those), converged at a step of sqrt(tol) (its next step would be below tol: Aberth
 * converges at least quadratically there). A pair whose evaluated root comes within about 0.15 of the circle is split (both
 * set to -1, iterated on their own from there: maybe two roots on the circle). A pair that has no mirror pair of
 * roots to go to may still not converge: MG_E_NOT_CONVERGED (then solve again without pairs). converged_mask: not
 * NULL. A malformed pair array, or NULL: MG_E_ARGUMENT. */
int mg_roots_poly_complex_rounding_mirror(int deg, const double *c, int *pair, double *roots, int max_iter,
                                          double tol, int *converged_mask, mg_roots_report *rep);
/* Bounds of mg_roots_trig_real: degree, subdivision depth, and its workspace (doubles). */
enum { MG_ROOTS_TRIG_MAX_K = 12, MG_ROOTS_TRIG_DEPTH = 16, MG_ROOTS_TRIG_WORK_DOUBLES = 775 };
/* The real zeros of the real trigonometric polynomial h(t) = a[0] + sum_{k=1..K} (a[k] cos k t + b[k] sin k t)
 * (b[0] unused), certified simple and isolated against err >= 0, a bound on each coefficient's error: every h_exact
 * with |a_exact[k] - a[k]|, |b_exact[k] - b[k]| <= err has exactly these real zeros, one within rad[i] of each, and
 * no other.
 * Method: on each half circle t in [c - pi/2, c + pi/2] (c = 0.3 and 0.3 + pi: the pieces' ends and first midpoints
 * off 0, +-pi/2, pi, where symmetric problems put zeros), x = tan((t - c) / 2) in [-1, 1] and h (1 + x^2)^K is a
 * polynomial of degree 2K in x, exactly. In Bernstein form it is bisected (de Casteljau) until each piece has no zero
 * (every coefficient beyond the error bound: the range lies in their hull; or no sign change among coefficients all
 * beyond their own error bound) or exactly one (one such sign change: Descartes' rule in Bernstein form; or, where
 * a coefficient is within its error bound, the derivative's coefficients of one sign beyond theirs and the ends'
 * values of opposite signs), at most
 * MG_ROOTS_TRIG_DEPTH levels and 48 K splits; a piece's zero is refined by safeguarded Newton on h. No libm call.
 * work: MG_ROOTS_TRIG_WORK_DOUBLES doubles. cs[4K] out: (cos, sin) of each zero, ascending in t from 0.3 - pi/2.
 * rad[2K] out: a bound on each one's distance (rad) to h_exact's zero (to first order, its value error over |h'|,
 * plus Newton's last step, 5e-12). *count out: the number of zeros.
 * Returns MG_OK; MG_E_NOT_CONVERGED when they cannot be certified so (a near-multiple zero: within the error bound of
 * zero over a short interval; a zero within it of a piece's end; h = 0): *count 0, solve otherwise (e.g. for all
 * roots of the polynomial, complex ones too); MG_E_ARGUMENT (K outside 1..MG_ROOTS_TRIG_MAX_K, a NULL pointer, err
 * negative or NaN) or MG_E_INPUT (a non-finite coefficient or err). */
int mg_roots_trig_real(int K, const double *a, const double *b, double err, double *work, double *cs, double *rad,
                       int *count);
/* cdef-end */

#endif
