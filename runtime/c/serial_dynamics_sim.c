/* Forward simulation of a serial arm under given torques: see serial_dynamics_sim.h. */
#include "serial_dynamics_sim.h"

#include <math.h>
#include <string.h>

#include "linalg.h"

#define N_MAX MG_SERIAL_SIM_MAX_JOINTS

int mg_serial_sim_acceleration(int n, mg_serial_dynamics_fn dynamics_terms, const double *p, const double *q,
                               const double *qd, const double *tau, double *qdd)
{
    double M[N_MAX * N_MAX], h[N_MAX];
    int i;
    if (n < 1 || n > N_MAX || !dynamics_terms || !p || !q || !qd || !tau || !qdd) return MG_E_ARGUMENT;
    if (dynamics_terms(q, qd, p, M, h) != 0) return MG_E_EVALUATION;
    for (i = 0; i < n; ++i) qdd[i] = tau[i] - h[i];
    if (mg_cholesky_solve(n, M, qdd) != 0) return MG_E_SINGULAR;
    return MG_OK;
}

typedef struct {
    const double *x_knots, *x_mid, *kp, *kd;
    double max_feedback[N_MAX];
} tracking;

/* a piecewise polynomial of width n at local time s in [0, 1] of interval k */
static void torque(int n, int k, double s, const double *tau_knots, const double *tau_mid, double *tau)
{
    const double *a = tau_knots + (long)k * n, *b = tau_knots + (long)(k + 1) * n;
    int i;
    if (tau_mid) {
        const double *m = tau_mid + (long)k * n;
        double wa = (1.0 - s) * (1.0 - 2.0 * s), wm = 4.0 * s * (1.0 - s), wb = s * (2.0 * s - 1.0);
        for (i = 0; i < n; ++i) tau[i] = wa * a[i] + wm * m[i] + wb * b[i];
    } else {
        for (i = 0; i < n; ++i) tau[i] = (1.0 - s) * a[i] + s * b[i];
    }
}

/* xdot = [qd, qdd] at x under the torque of interval k at local time s */
static int rhs(int n, mg_serial_dynamics_fn f, const double *p, int k, double s, const double *tau_knots,
               const double *tau_mid, tracking *tr, const double *x, double *xdot)
{
    double tau[N_MAX], ref[2 * N_MAX], M[N_MAX * N_MAX], h[N_MAX], a[N_MAX];
    int i, j;
    torque(n, k, s, tau_knots, tau_mid, tau);
    memcpy(xdot, x + n, (size_t)n * sizeof(double));
    if (!tr) return mg_serial_sim_acceleration(n, f, p, x, x + n, tau, xdot + n);
    /* computed-torque feedback: tau_fb = M(q) (kp (q_ref - q) + kd (qd_ref - qd)) */
    torque(2 * n, k, s, tr->x_knots, tr->x_mid, ref);
    if (f(x, x + n, p, M, h) != 0) return MG_E_EVALUATION;
    for (i = 0; i < n; ++i) a[i] = tr->kp[i] * (ref[i] - x[i]) + tr->kd[i] * (ref[n + i] - x[n + i]);
    for (i = 0; i < n; ++i) {
        double fb = 0.0;
        for (j = 0; j < n; ++j) fb += M[i * n + j] * a[j];
        if (fabs(fb) > tr->max_feedback[i]) tr->max_feedback[i] = fabs(fb);
        xdot[n + i] = tau[i] + fb - h[i];
    }
    if (mg_cholesky_solve(n, M, xdot + n) != 0) return MG_E_SINGULAR;
    return MG_OK;
}

static int run(int n, mg_serial_dynamics_fn dynamics_terms, const double *p, int intervals,
               const double *t_knots, const double *tau_knots, const double *tau_mid, tracking *tr, int substeps,
               const double *x0, double *x_out, int *rows_done)
{
    double x[2 * N_MAX], k1[2 * N_MAX], k2[2 * N_MAX], k3[2 * N_MAX], k4[2 * N_MAX], y[2 * N_MAX];
    int k, j, i, status, rows = 0, w;
    if (rows_done) *rows_done = 0;
    if (n < 1 || n > N_MAX || !dynamics_terms || !p || !t_knots || !tau_knots || !x0 || !x_out
        || intervals < 1 || substeps < 1 || substeps > 100000)
        return MG_E_ARGUMENT;
    w = 2 * n;
    for (k = 0; k < intervals; ++k)
        if (!(t_knots[k + 1] > t_knots[k]) || !isfinite(t_knots[k + 1] - t_knots[k])) return MG_E_ARGUMENT;
    for (i = 0; i < w; ++i) {
        if (!isfinite(x0[i])) return MG_E_INPUT;
        x[i] = x0[i];
    }
    for (i = 0; i < (intervals + 1) * n; ++i)
        if (!isfinite(tau_knots[i]) || (tau_mid && i < intervals * n && !isfinite(tau_mid[i]))) return MG_E_INPUT;
    memcpy(x_out, x, (size_t)w * sizeof(double));
    rows = 1;
    for (k = 0; k < intervals; ++k) {
        double dt = (t_knots[k + 1] - t_knots[k]) / substeps, ds = 1.0 / substeps;
        for (j = 0; j < substeps; ++j) {
            double s = j * ds;
            if ((status = rhs(n, dynamics_terms, p, k, s, tau_knots, tau_mid, tr, x, k1)) != MG_OK) goto done;
            for (i = 0; i < w; ++i) y[i] = x[i] + 0.5 * dt * k1[i];
            if ((status = rhs(n, dynamics_terms, p, k, s + 0.5 * ds, tau_knots, tau_mid, tr, y, k2)) != MG_OK) goto done;
            for (i = 0; i < w; ++i) y[i] = x[i] + 0.5 * dt * k2[i];
            if ((status = rhs(n, dynamics_terms, p, k, s + 0.5 * ds, tau_knots, tau_mid, tr, y, k3)) != MG_OK) goto done;
            for (i = 0; i < w; ++i) y[i] = x[i] + dt * k3[i];
            if ((status = rhs(n, dynamics_terms, p, k, s + ds, tau_knots, tau_mid, tr, y, k4)) != MG_OK) goto done;
            for (i = 0; i < w; ++i) {
                x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
                if (!isfinite(x[i])) { status = MG_E_OUTPUT; goto done; }
            }
            memcpy(x_out + (long)rows * w, x, (size_t)w * sizeof(double));
            ++rows;
        }
    }
    status = MG_OK;
done:
    if (rows_done) *rows_done = rows;
    return status;
}

int mg_serial_sim_run(int n, mg_serial_dynamics_fn dynamics_terms, const double *p, int intervals,
                      const double *t_knots, const double *tau_knots, const double *tau_mid, int substeps,
                      const double *x0, double *x_out, int *rows_done)
{
    return run(n, dynamics_terms, p, intervals, t_knots, tau_knots, tau_mid, 0, substeps, x0, x_out, rows_done);
}

int mg_serial_sim_track(int n, mg_serial_dynamics_fn dynamics_terms, const double *p, int intervals,
                        const double *t_knots, const double *tau_knots, const double *tau_mid,
                        const double *x_knots, const double *x_mid, const double *kp, const double *kd,
                        int substeps, const double *x0, double *x_out, int *rows_done, double *max_feedback)
{
    tracking tr;
    int status, i;
    if (rows_done) *rows_done = 0;
    if (!x_knots || !kp || !kd || n < 1 || n > N_MAX || intervals < 1) return MG_E_ARGUMENT;
    for (i = 0; i < n; ++i)
        if (!isfinite(kp[i]) || !isfinite(kd[i])) return MG_E_ARGUMENT;
    tr.x_knots = x_knots;
    tr.x_mid = x_mid;
    tr.kp = kp;
    tr.kd = kd;
    for (i = 0; i < n; ++i) tr.max_feedback[i] = 0.0;
    status = run(n, dynamics_terms, p, intervals, t_knots, tau_knots, tau_mid, &tr, substeps, x0, x_out, rows_done);
    if (max_feedback)
        for (i = 0; i < n; ++i) max_feedback[i] = tr.max_feedback[i];
    return status;
}
