/* Constrained dynamics of two fingers pinching an object; see pinching_sim.h for the equations and conventions. */
#include "pinching_sim.h"
#include "linalg.h"

#include <math.h>
#include <string.h>

#define MAXQ MG_PINCHING_MAX_Q
#define MAXK (MAXQ + 4)
#define MAXZ (2 * MAXQ + 2)

int mg_pinching_sample_width(int nq) { return 1 + (2 * nq + 2) + 4 + 3; }

static int valid(const mg_pinching_model *m)
{
    return m && m->nq >= 5 && m->nq <= MAXQ && m->n1 >= 1 && m->n1 <= m->nq - 4 && m->dynamics_terms &&
           m->constraint_residual && m->contact_jacobian;
}

int mg_pinching_init(mg_pinching_model *m, double *q, double *s, const int *free_mask, double tol, int max_iter,
                  double *residual)
{
    if (!valid(m) || !q || !s || !free_mask) return MG_E_ARGUMENT;
    const int nq = m->nq, nz = nq + 2;
    double phi[6], G[4 * (MAXQ + 2)], zero[2] = {0.0, 0.0};
    int status = MG_E_NOT_CONVERGED;
    for (int it = 0; it <= max_iter; ++it) {
        if (m->constraint_residual(q, s, zero, phi)) return MG_E_EVALUATION;
        double g[4] = {phi[0], phi[1], phi[4], phi[5]}, worst = 0.0;
        for (int i = 0; i < 4; ++i) worst = fmax(worst, fabs(g[i]));
        if (residual) memcpy(residual, g, sizeof g);
        if (worst <= tol) { status = MG_OK; break; }
        if (it == max_iter) break;
        if (m->contact_jacobian(q, s, G)) return MG_E_EVALUATION;
        double ggt[16], y[4] = {g[0], g[1], g[2], g[3]};
        for (int i = 0; i < 4; ++i)
            for (int j = 0; j < 4; ++j) {
                double acc = 0.0;
                for (int k = 0; k < nz; ++k)
                    if (free_mask[k]) acc += G[i * nz + k] * G[j * nz + k];
                ggt[i * 4 + j] = acc;
            }
        if (mg_lu_solve(4, ggt, y)) return MG_E_SINGULAR;
        for (int k = 0; k < nz; ++k) {
            if (!free_mask[k]) continue;
            double d = 0.0;
            for (int i = 0; i < 4; ++i) d += G[i * nz + k] * y[i];
            if (k < nq) q[k] -= d; else s[k - nq] -= d;
        }
    }
    if (status) return status;
    m->p0[0] = m->p0[1] = 0.0;
    for (int k = 0; k < nq - 3; ++k) m->p0[k < m->n1 ? 0 : 1] += q[k];
    if (m->constraint_residual(q, s, zero, phi)) return MG_E_EVALUATION;
    m->rbar0[0] = phi[2];
    m->rbar0[1] = phi[3];
    return MG_OK;
}

/* The right-hand side; obs (may be NULL) receives kinetic energy, potential and max |phi| at z. */
static int eval_rhs(const mg_pinching_model *m, const double *z, double *zdot, double *lam, double *obs)
{
    const int nq = m->nq, nk = nq + 4;
    const double *q = z, *s = z + nq, *u = z + nq + 2;
    double K[MAXK * MAXK], rhs[MAXK], M[MAXQ * MAXQ], A[4 * MAXQ], F[MAXQ], bias[4], phi[6], pot;
    if (m->dynamics_terms(q, s, u, m->p0, m->rbar0, M, F, A, bias, phi, zdot + nq, &pot))
        return MG_E_EVALUATION;
    if (obs) {
        double kin = 0.0, viol = 0.0;
        for (int i = 0; i < nq; ++i)
            for (int j = 0; j < nq; ++j) kin += 0.5 * u[i] * M[i * nq + j] * u[j];
        for (int i = 0; i < 6; ++i) viol = fmax(viol, fabs(phi[i]));
        obs[0] = kin;
        obs[1] = pot;
        obs[2] = viol;
    }
    memset(K, 0, sizeof(double) * (size_t)(nk * nk));
    for (int i = 0; i < nq; ++i) {
        for (int j = 0; j < nq; ++j) K[i * nk + j] = M[i * nq + j];
        for (int r = 0; r < 4; ++r) K[i * nk + nq + r] = K[(nq + r) * nk + i] = A[r * nq + i];
        rhs[i] = F[i];
    }
    for (int r = 0; r < 4; ++r) {
        double au = 0.0;
        for (int j = 0; j < nq; ++j) au += A[r * nq + j] * u[j];
        rhs[nq + r] = -bias[r] - 2.0 * m->alpha * au - m->beta * m->beta * phi[r];
    }
    int st = mg_lu_solve(nk, K, rhs) ? MG_E_SINGULAR : MG_OK;
    if (st) return st;
    memcpy(zdot, u, sizeof(double) * (size_t)nq);
    memcpy(zdot + nq + 2, rhs, sizeof(double) * (size_t)nq);
    if (lam) memcpy(lam, rhs + nq, 4 * sizeof(double));
    if (!(rhs[nq] > 0.0) || !(rhs[nq + 1] > 0.0)) return MG_E_CONTACT_LOST;
    return MG_OK;
}

int mg_pinching_rhs(const mg_pinching_model *m, const double *z, double *zdot, double *lam)
{
    if (!valid(m) || !z || !zdot) return MG_E_ARGUMENT;
    return eval_rhs(m, z, zdot, lam, NULL);
}

typedef struct {
    double e_prev;
    double *samples;
    int capacity, width;
} tracker;

/* Book-keeping after an accepted step: obs = (kinetic, potential, max|phi|) at z, from eval_rhs. */
static void record(const mg_pinching_model *m, tracker *tr, mg_pinching_report *rep, double t, const double *z,
                   const double *lam, const double *obs, int sample)
{
    const int nz = 2 * m->nq + 2;
    const double e = obs[0] + obs[1];
    rep->max_violation = fmax(rep->max_violation, obs[2]);
    if (rep->steps == 0) rep->energy0 = e;
    else rep->max_energy_rise = fmax(rep->max_energy_rise, e - tr->e_prev);
    tr->e_prev = e;
    rep->t = t;
    memcpy(rep->lam, lam, 4 * sizeof(double));
    if (sample && tr->samples && rep->nsamples < tr->capacity) {
        double *row = tr->samples + (long)rep->nsamples * tr->width;
        row[0] = t;
        memcpy(row + 1, z, sizeof(double) * (size_t)nz);
        memcpy(row + 1 + nz, lam, 4 * sizeof(double));
        memcpy(row + 5 + nz, obs, 3 * sizeof(double));
        rep->nsamples++;
    }
}

static void start(mg_pinching_report *rep, tracker *tr, const mg_pinching_model *m, double *samples, int capacity)
{
    memset(rep, 0, sizeof *rep);
    tr->e_prev = 0.0;
    tr->samples = samples;
    tr->capacity = capacity;
    tr->width = mg_pinching_sample_width(m->nq);
}

static void axpy(int n, double *out, const double *z, double h, const double *k)
{
    for (int i = 0; i < n; ++i) out[i] = z[i] + h * k[i];
}

/* The first failure among the stages; inside a step, a stage's lost contact is not yet a failure. */
static int stage(int sofar, int st)
{
    if (sofar != MG_OK) return sofar;
    return st == MG_E_CONTACT_LOST ? MG_OK : st;
}

int mg_pinching_rk4(const mg_pinching_model *m, double *z, double t_end, double h, int sample_every,
                 double *samples, int capacity, mg_pinching_report *report)
{
    mg_pinching_report local;
    mg_pinching_report *rep = report ? report : &local;
    tracker tr;
    if (!valid(m) || !z || !(h > 0.0) || !(t_end >= 0.0) || sample_every < 1) return MG_E_ARGUMENT;
    start(rep, &tr, m, samples, capacity);
    const int nz = 2 * m->nq + 2;
    const long nsteps = (long)ceil(t_end / h - 1e-9);
    double k1[MAXZ], k2[MAXZ], k3[MAXZ], k4[MAXZ], tmp[MAXZ], lam[4], obs[3];
    int st = eval_rhs(m, z, k1, lam, obs);
    rep->evaluations = 1;
    if (st == MG_OK) record(m, &tr, rep, 0.0, z, lam, obs, 1);
    for (long n = 0; st == MG_OK && n < nsteps; ++n) {
        const double t = n * h, dt = fmin(h, t_end - t);
        axpy(nz, tmp, z, dt / 2, k1);
        st = stage(MG_OK, eval_rhs(m, tmp, k2, NULL, NULL));
        if (st == MG_OK) { axpy(nz, tmp, z, dt / 2, k2); st = stage(st, eval_rhs(m, tmp, k3, NULL, NULL)); }
        if (st == MG_OK) { axpy(nz, tmp, z, dt, k3); st = stage(st, eval_rhs(m, tmp, k4, NULL, NULL)); }
        if (st != MG_OK) break;
        for (int i = 0; i < nz; ++i) tmp[i] = z[i] + dt / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
        st = eval_rhs(m, tmp, k1, lam, obs);
        rep->evaluations += 4;
        if (st != MG_OK && st != MG_E_CONTACT_LOST) break;
        memcpy(z, tmp, sizeof(double) * (size_t)nz);
        rep->steps++;
        record(m, &tr, rep, t + dt, z, lam, obs, (n + 1) % sample_every == 0 || n + 1 == nsteps);
    }
    rep->status = st;
    return st;
}

/* Dormand-Prince 5(4) tableau. */
static const double C2 = 1.0 / 5, C3 = 3.0 / 10, C4 = 4.0 / 5, C5 = 8.0 / 9;
static const double A21 = 1.0 / 5;
static const double A31 = 3.0 / 40, A32 = 9.0 / 40;
static const double A41 = 44.0 / 45, A42 = -56.0 / 15, A43 = 32.0 / 9;
static const double A51 = 19372.0 / 6561, A52 = -25360.0 / 2187, A53 = 64448.0 / 6561, A54 = -212.0 / 729;
static const double A61 = 9017.0 / 3168, A62 = -355.0 / 33, A63 = 46732.0 / 5247, A64 = 49.0 / 176,
                    A65 = -5103.0 / 18656;
static const double B1 = 35.0 / 384, B3 = 500.0 / 1113, B4 = 125.0 / 192, B5 = -2187.0 / 6784, B6 = 11.0 / 84;
static const double E1 = 71.0 / 57600, E3 = -71.0 / 16695, E4 = 71.0 / 1920, E5 = -17253.0 / 339200,
                    E6 = 22.0 / 525, E7 = -1.0 / 40;

int mg_pinching_dopri(const mg_pinching_model *m, double *z, double t_end, double rtol, double atol, double h0,
                   double sample_dt, double *samples, int capacity, mg_pinching_report *report)
{
    mg_pinching_report local;
    mg_pinching_report *rep = report ? report : &local;
    tracker tr;
    if (!valid(m) || !z || !(t_end >= 0.0) || !(rtol > 0.0) || !(atol > 0.0) || !(h0 > 0.0) ||
        !(sample_dt > 0.0))
        return MG_E_ARGUMENT;
    (void)C2; (void)C3; (void)C4; (void)C5;  /* autonomous system: stage times are not needed */
    start(rep, &tr, m, samples, capacity);
    const int nz = 2 * m->nq + 2;
    double k[7][MAXZ], y[MAXZ], lam[4], lam7[4], obs[3], obs7[3];
    double t = 0.0, h = h0, next_sample = sample_dt;
    int st = eval_rhs(m, z, k[0], lam, obs);
    rep->evaluations = 1;
    if (st == MG_OK) record(m, &tr, rep, 0.0, z, lam, obs, 1);
    while (st == MG_OK && t < t_end) {
        if (h < 1e-14 * (t_end > 0 ? t_end : 1.0)) { st = MG_E_STEP_TOO_SMALL; break; }
        const double dt = fmin(h, t_end - t);
        int s2 = MG_OK;
        for (int i = 0; i < nz; ++i) y[i] = z[i] + dt * A21 * k[0][i];
        s2 = stage(s2, eval_rhs(m, y, k[1], NULL, NULL));
        for (int i = 0; i < nz; ++i) y[i] = z[i] + dt * (A31 * k[0][i] + A32 * k[1][i]);
        s2 = stage(s2, eval_rhs(m, y, k[2], NULL, NULL));
        for (int i = 0; i < nz; ++i) y[i] = z[i] + dt * (A41 * k[0][i] + A42 * k[1][i] + A43 * k[2][i]);
        s2 = stage(s2, eval_rhs(m, y, k[3], NULL, NULL));
        for (int i = 0; i < nz; ++i)
            y[i] = z[i] + dt * (A51 * k[0][i] + A52 * k[1][i] + A53 * k[2][i] + A54 * k[3][i]);
        s2 = stage(s2, eval_rhs(m, y, k[4], NULL, NULL));
        for (int i = 0; i < nz; ++i)
            y[i] = z[i] + dt * (A61 * k[0][i] + A62 * k[1][i] + A63 * k[2][i] + A64 * k[3][i] + A65 * k[4][i]);
        s2 = stage(s2, eval_rhs(m, y, k[5], NULL, NULL));
        for (int i = 0; i < nz; ++i)
            y[i] = z[i] + dt * (B1 * k[0][i] + B3 * k[2][i] + B4 * k[3][i] + B5 * k[4][i] + B6 * k[5][i]);
        int s7 = eval_rhs(m, y, k[6], lam7, obs7);
        rep->evaluations += 6;
        double err = 0.0;
        if (s2 == MG_OK && (s7 == MG_OK || s7 == MG_E_CONTACT_LOST)) {
            for (int i = 0; i < nz; ++i) {
                double e = dt * (E1 * k[0][i] + E3 * k[2][i] + E4 * k[3][i] + E5 * k[4][i] + E6 * k[5][i] +
                                 E7 * k[6][i]);
                double sc = atol + rtol * fmax(fabs(z[i]), fabs(y[i]));
                err = fmax(err, fabs(e) / sc);
            }
        } else {
            err = INFINITY;  /* a stage failed (singular / non-finite): retry with a smaller step */
        }
        if (err <= 1.0) {
            t += dt;
            memcpy(z, y, sizeof(double) * (size_t)nz);
            memcpy(k[0], k[6], sizeof(double) * (size_t)nz);
            memcpy(lam, lam7, sizeof lam);
            memcpy(obs, obs7, sizeof obs);
            rep->steps++;
            int sample = t >= next_sample - 1e-12 * sample_dt || t >= t_end;
            while (next_sample <= t + 1e-12 * sample_dt) next_sample += sample_dt;
            record(m, &tr, rep, t, z, lam, obs, sample);
            if (s7 == MG_E_CONTACT_LOST) st = MG_E_CONTACT_LOST;
            double fac = err > 0.0 ? 0.9 * pow(err, -0.2) : 5.0;
            h = dt * fmin(5.0, fmax(0.2, fac));
        } else {
            rep->rejected++;
            h = dt * (isfinite(err) ? fmax(0.2, 0.9 * pow(err, -0.2)) : 0.25);
            int failed = s2 != MG_OK ? s2 : stage(MG_OK, s7);
            if (failed != MG_OK && h < 1e-14 * t_end) { st = failed; break; }
        }
    }
    rep->status = st;
    return st;
}

/* ---- RODAS4 with the generated Jacobian ---- */

/* RODAS4 in the formulation with transformed stages k_i (Hairer & Wanner 1996, IV.7, coefficients of rodas.f):
 *   (I/(h g) - J) k_i = f(z + sum_j a_ij k_j) + sum_j (c_ij / h) k_j,   z_new = z + sum_i m_i k_i,
 * error estimate k_6 (stiffly accurate: m = (a_6j, 1) and z_new = stage 6 + k_6). */
static const double RG = 0.25;
static const double RA[6][5] = {
    {0, 0, 0, 0, 0},
    {1.544, 0, 0, 0, 0},
    {0.9466785280815826, 0.2557011698983284, 0, 0, 0},
    {3.314825187068521, 2.896124015972201, 0.9986419139977817, 0, 0},
    {1.221224509226641, 6.019134481288629, 12.53708332932087, -0.6878860361058950, 0},
    {1.221224509226641, 6.019134481288629, 12.53708332932087, -0.6878860361058950, 1.0}};
static const double RC[6][5] = {
    {0, 0, 0, 0, 0},
    {-5.6688, 0, 0, 0, 0},
    {-2.430093356833875, -0.2063599157091915, 0, 0, 0},
    {-0.1073529058151375, -9.594562251023355, -20.47028614809616, 0, 0},
    {7.496443313967647, -10.24680431464352, -33.99990352819905, 11.70890893206160, 0},
    {8.083246795921522, -7.981132988064893, -31.52159432874371, 16.31930543123136, -6.058818238834054}};
static const double RM[6] = {1.221224509226641, 6.019134481288629, 12.53708332932087, -0.6878860361058950, 1.0, 1.0};

#define MAXW (MAXQ + 2)

static int closed_valid(const mg_pinching_closed_model *m)
{
    return m && m->nq >= 5 && m->nq <= MAXQ && m->closed_loop && m->closed_loop_jacobian && m->p;
}

/* A generated call's status in mg_status terms: non-finite output with a vanishing pivot is a singular KKT. */
static int closed_status(int code, const double *pivots, int npiv, const double *lam)
{
    double big = 0.0, small = INFINITY;
    for (int i = 0; i < npiv; ++i) {
        if (!(pivots[i] == pivots[i])) return MG_E_SINGULAR;
        big = fmax(big, fabs(pivots[i]));
    }
    /* the M pivots and the Schur pivots have different units: compare each group with its own largest */
    for (int g = 0; g < 2; ++g) {
        const int lo = g ? npiv - 4 : 0, hi = g ? npiv : npiv - 4;
        double gb = 0.0;
        for (int i = lo; i < hi; ++i) gb = fmax(gb, fabs(pivots[i]));
        for (int i = lo; i < hi; ++i) small = fmin(small, pivots[i] / (gb > 0.0 ? gb : 1.0));
    }
    if (!(small > 1e-13) || !(big > 0.0)) return MG_E_SINGULAR;
    if (code) return MG_E_EVALUATION;
    if (lam && (!(lam[0] > 0.0) || !(lam[1] > 0.0))) return MG_E_CONTACT_LOST;
    return MG_OK;
}

/* Step matrix for (I c - J) x = r with c = 1/(h g), reduced to w = (s, u) by q' = u: E is nw x nw. */
static void reduced_matrix(int nq, const double *J, double c, double *E)
{
    const int nx = 2 * nq + 2, nw = nq + 2;
    for (int a = 0; a < nw; ++a)
        for (int b = 0; b < nw; ++b) {
            const int i = nq + a, j = nq + b;
            double v = (a == b ? c : 0.0) - J[i * nx + j];
            if (b >= 2) v -= J[i * nx + (b - 2)] / c;
            E[a * nw + b] = v;
        }
}

static void reduced_solve(int nq, const double *J, double c, const double *LU, const int *perm, const double *r,
                          double *x)
{
    const int nx = 2 * nq + 2, nw = nq + 2;
    double w[MAXW];
    for (int a = 0; a < nw; ++a) {
        const int i = nq + a;
        double v = r[i];
        for (int k = 0; k < nq; ++k) v += J[i * nx + k] * r[k] / c;
        w[a] = v;
    }
    mg_lu_apply(nw, LU, perm, w);
    for (int a = 0; a < nw; ++a) x[nq + a] = w[a];
    for (int k = 0; k < nq; ++k) x[k] = (r[k] + w[2 + k]) / c;
}

int mg_pinching_rodas(const mg_pinching_closed_model *m, double *z, double t_end,
                      const mg_pinching_rodas_options *opt, double *samples, int capacity,
                      mg_pinching_report *report)
{
    mg_pinching_report local;
    mg_pinching_report *rep = report ? report : &local;
    tracker tr;
    if (!closed_valid(m) || !z || !opt || !(t_end >= 0.0) || !isfinite(t_end) || !(opt->rtol > 0.0) ||
        !(opt->atol > 0.0) || !(opt->ctol > 0.0) || !(opt->h0 > 0.0) || !(opt->hmax > 0.0) ||
        !(opt->sample_dt > 0.0) || opt->max_steps < 1 || (samples && capacity < 0))
        return MG_E_ARGUMENT;
    memset(rep, 0, sizeof *rep);
    tr.e_prev = 0.0;
    tr.samples = samples;
    tr.capacity = samples ? capacity : 0;
    tr.width = mg_pinching_sample_width(m->nq);
    const int nq = m->nq, nx = 2 * nq + 2, nw = nq + 2, npiv = nq + 4;
    double J[MAXZ * MAXZ], Jn[MAXZ * MAXZ], E[MAXW * MAXW], f0[MAXZ], fn[MAXZ], K[6][MAXZ], y[MAXZ], r[MAXZ];
    double lam[4], lamn[4], phi[6], phin[6], en[2], piv[MAXQ + 4], obs[3];
    int perm[MAXW];
    int st = closed_status(m->closed_loop_jacobian(z, m->p, f0, lam, J, phi, en, piv), piv, npiv, lam);
    rep->evaluations = 1;
    if (st != MG_OK && st != MG_E_CONTACT_LOST) { rep->status = st; return st; }
    obs[0] = en[0];
    obs[1] = en[1];
    obs[2] = 0.0;
    for (int i = 0; i < 6; ++i) obs[2] = fmax(obs[2], fabs(phi[i]));
    mg_pinching_model view;  /* record() reads only nq from the model */
    memset(&view, 0, sizeof view);
    view.nq = nq;
    record(&view, &tr, rep, 0.0, z, lam, obs, 1);
    if (st == MG_E_CONTACT_LOST) { rep->status = st; return st; }
    double t = 0.0, h = fmin(opt->h0, opt->hmax), next_sample = opt->sample_dt;
    long attempts = 0;
    while (st == MG_OK && t < t_end) {
        if (attempts++ >= opt->max_steps) { st = MG_E_NOT_CONVERGED; break; }
        if (h < 1e-14 * (t_end > 0 ? t_end : 1.0)) { st = MG_E_STEP_TOO_SMALL; break; }
        const double dt = (t + h >= t_end || t + 1.01 * h >= t_end) ? t_end - t : h;
        const double c = 1.0 / (dt * RG);
        reduced_matrix(nq, J, c, E);
        int fail = mg_lu_factor(nw, E, perm) ? MG_E_SINGULAR : MG_OK;
        for (int s = 0; s < 6 && fail == MG_OK; ++s) {
            const double *F = f0;
            if (s > 0) {
                for (int i = 0; i < nx; ++i) {
                    double v = z[i];
                    for (int j = 0; j < s; ++j) v += RA[s][j] * K[j][i];
                    y[i] = v;
                }
                double lt[4], pt[6], et[2], pv[MAXQ + 4];
                int code = m->closed_loop(y, m->p, fn, lt, pt, et, pv);
                rep->evaluations++;
                int cs = closed_status(code, pv, npiv, NULL);
                if (cs != MG_OK) { fail = cs; break; }
                F = fn;
            }
            for (int i = 0; i < nx; ++i) {
                double v = F[i];
                for (int j = 0; j < s; ++j) v += RC[s][j] / dt * K[j][i];
                r[i] = v;
            }
            reduced_solve(nq, J, c, E, perm, r, K[s]);
        }
        double err = INFINITY;
        int snew = fail;
        if (fail == MG_OK) {
            err = 0.0;
            for (int i = 0; i < nx; ++i) {
                double v = z[i];
                for (int s = 0; s < 6; ++s) v += RM[s] * K[s][i];
                y[i] = v;
            }
            for (int i = 0; i < nx; ++i) {
                const double sc = opt->atol + opt->rtol * fmax(fabs(z[i]), fabs(y[i]));
                err = fmax(err, fabs(K[5][i]) / sc);
            }
            if (!isfinite(err)) err = INFINITY;
            if (isfinite(err)) {
                snew = closed_status(m->closed_loop_jacobian(y, m->p, fn, lamn, Jn, phin, en, piv), piv, npiv, lamn);
                rep->evaluations++;
                if (snew == MG_OK || snew == MG_E_CONTACT_LOST) {
                    double viol = 0.0;
                    for (int i = 0; i < 6; ++i) viol = fmax(viol, fabs(phin[i]));
                    err = fmax(err, viol / opt->ctol);
                    obs[0] = en[0];
                    obs[1] = en[1];
                    obs[2] = viol;
                } else {
                    err = INFINITY;
                }
            }
        }
        if (err <= 1.0) {
            t += dt;
            memcpy(z, y, sizeof(double) * (size_t)nx);
            memcpy(f0, fn, sizeof(double) * (size_t)nx);
            memcpy(J, Jn, sizeof(double) * (size_t)(nx * nx));
            memcpy(lam, lamn, sizeof lam);
            rep->steps++;
            const int sample = t >= next_sample - 1e-12 * opt->sample_dt || t >= t_end;
            while (next_sample <= t + 1e-12 * opt->sample_dt) next_sample += opt->sample_dt;
            record(&view, &tr, rep, t, z, lam, obs, sample);
            if (snew == MG_E_CONTACT_LOST) st = MG_E_CONTACT_LOST;
            const double fac = err > 0.0 ? 0.9 * pow(err, -0.25) : 5.0;
            h = fmin(opt->hmax, dt * fmin(5.0, fmax(0.2, fac)));
        } else {
            rep->rejected++;
            h = dt * (isfinite(err) ? fmax(0.2, 0.9 * pow(err, -0.25)) : 0.25);
            if (fail != MG_OK && h < 1e-14 * t_end) { st = fail; break; }
            if (!isfinite(err) && snew != MG_OK && snew != MG_E_CONTACT_LOST && h < 1e-14 * t_end) {
                st = snew;
                break;
            }
        }
    }
    rep->status = st;
    return st;
}
