/* Re-simulation of an optimal control under a piecewise-polynomial control: see ocp_resim.h. */
#include "ocp_resim.h"

#include <math.h>
#include <string.h>

static void control(int nu, int k, double s, const double *u_knots, const double *u_mid, double *u)
{
    const double *a = u_knots + (long)k * nu, *b = u_knots + (long)(k + 1) * nu;
    int i;
    if (u_mid) {
        const double *m = u_mid + (long)k * nu;
        double wa = (1.0 - s) * (1.0 - 2.0 * s), wm = 4.0 * s * (1.0 - s), wb = s * (2.0 * s - 1.0);
        for (i = 0; i < nu; ++i) u[i] = wa * a[i] + wm * m[i] + wb * b[i];
    } else {
        for (i = 0; i < nu; ++i) u[i] = (1.0 - s) * a[i] + s * b[i];
    }
}

static int eval(int nx, int nu, mg_ocp_dynamics_fn f, mg_ocp_policy_fn g, const double *p, int k, double s,
                const double *u_knots, const double *u_mid, const double *x, double *xdot, double *aux)
{
    double u[MG_OCP_RESIM_MAX_U], fb[MG_OCP_RESIM_MAX_U];
    int i;
    control(nu, k, s, u_knots, u_mid, u);
    if (g) {
        if (g(x, p, fb) != 0) return MG_E_EVALUATION;
        for (i = 0; i < nu; ++i) u[i] += fb[i];
    }
    if (f(x, u, p, xdot, aux) != 0) return MG_E_EVALUATION;
    for (i = 0; i < nx; ++i)
        if (!isfinite(xdot[i])) return MG_E_OUTPUT;
    return MG_OK;
}

int mg_ocp_resim_run(int nx, int nu, int naux, mg_ocp_dynamics_fn f, const double *p, int intervals,
                     const double *t_knots, const double *u_knots, const double *u_mid, int substeps,
                     const double *x0, double *x_out, double *aux_out, int *rows_done)
{
    return mg_ocp_resim_run_policy(nx, nu, naux, f, 0, p, intervals, t_knots, u_knots, u_mid, substeps, x0, x_out,
                                   aux_out, rows_done);
}

int mg_ocp_resim_run_policy(int nx, int nu, int naux, mg_ocp_dynamics_fn f, mg_ocp_policy_fn g, const double *p,
                            int intervals, const double *t_knots, const double *u_knots, const double *u_mid,
                            int substeps, const double *x0, double *x_out, double *aux_out, int *rows_done)
{
    double x[MG_OCP_RESIM_MAX_X], y[MG_OCP_RESIM_MAX_X];
    double k1[MG_OCP_RESIM_MAX_X], k2[MG_OCP_RESIM_MAX_X], k3[MG_OCP_RESIM_MAX_X], k4[MG_OCP_RESIM_MAX_X];
    double aux[MG_OCP_RESIM_MAX_AUX + 1];
    int k, j, i, status = MG_OK, rows = 0;
    if (rows_done) *rows_done = 0;
    if (nx < 1 || nx > MG_OCP_RESIM_MAX_X || nu < 1 || nu > MG_OCP_RESIM_MAX_U || naux < 0
        || naux > MG_OCP_RESIM_MAX_AUX || !f || !p || !t_knots || !u_knots || !x0 || !x_out || intervals < 1
        || substeps < 1 || substeps > 100000)
        return MG_E_ARGUMENT;
    for (k = 0; k < intervals; ++k)
        if (!(t_knots[k + 1] > t_knots[k]) || !isfinite(t_knots[k + 1] - t_knots[k])) return MG_E_ARGUMENT;
    for (i = 0; i < (intervals + 1) * nu; ++i)
        if (!isfinite(u_knots[i]) || (u_mid && i < intervals * nu && !isfinite(u_mid[i]))) return MG_E_INPUT;
    for (i = 0; i < nx; ++i) {
        if (!isfinite(x0[i])) return MG_E_INPUT;
        x[i] = x0[i];
    }
    for (k = 0; k < intervals; ++k) {
        double dt = (t_knots[k + 1] - t_knots[k]) / substeps, ds = 1.0 / substeps;
        for (j = 0; j < substeps; ++j) {
            double s = j * ds;
            if ((status = eval(nx, nu, f, g, p, k, s, u_knots, u_mid, x, k1, aux)) != MG_OK) goto done;
            if (rows == 0) {        /* the first row: the state and aux at t_0 */
                memcpy(x_out, x, (size_t)nx * sizeof(double));
                if (aux_out && naux) memcpy(aux_out, aux, (size_t)naux * sizeof(double));
                rows = 1;
            }
            for (i = 0; i < nx; ++i) y[i] = x[i] + 0.5 * dt * k1[i];
            if ((status = eval(nx, nu, f, g, p, k, s + 0.5 * ds, u_knots, u_mid, y, k2, aux)) != MG_OK) goto done;
            for (i = 0; i < nx; ++i) y[i] = x[i] + 0.5 * dt * k2[i];
            if ((status = eval(nx, nu, f, g, p, k, s + 0.5 * ds, u_knots, u_mid, y, k3, aux)) != MG_OK) goto done;
            for (i = 0; i < nx; ++i) y[i] = x[i] + dt * k3[i];
            if ((status = eval(nx, nu, f, g, p, k, s + ds, u_knots, u_mid, y, k4, aux)) != MG_OK) goto done;
            for (i = 0; i < nx; ++i) x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            /* aux at the new state under the control at the step's end */
            if ((status = eval(nx, nu, f, g, p, k, s + ds, u_knots, u_mid, x, k4, aux)) != MG_OK) goto done;
            memcpy(x_out + (long)rows * nx, x, (size_t)nx * sizeof(double));
            if (aux_out && naux) memcpy(aux_out + (long)rows * naux, aux, (size_t)naux * sizeof(double));
            ++rows;
        }
    }
done:
    if (rows_done) *rows_done = rows;
    return status;
}
