/* Constrained dynamics of two fingers pinching an object; see pinching_sim.h for the equations and conventions. */
#include "pinching_sim.h"
#include "linalg.h"

#include <math.h>
#include <string.h>

#define MAXQ MG_PINCHING_MAX_Q
#define MAXK (MAXQ + 4)
#define MAXZ (2 * MAXQ + 2)

int mg_pinching_sample_width(int nq) { return nq >= 1 && nq <= MAXQ ? 1 + (2 * nq + 2) + 4 + 3 : 0; }

static int valid(const mg_pinching_model *m)
{
    return m && m->nq >= 5 && m->nq <= MAXQ && m->n1 >= 1 && m->n1 <= m->nq - 4 && m->dynamics_terms &&
           m->constraint_residual && m->contact_jacobian && m->alpha >= 0.0 && m->alpha < HUGE_VAL &&
           m->beta >= 0.0 && m->beta < HUGE_VAL;
}

int mg_pinching_init(mg_pinching_model *m, double *q, double *s, const int *free_mask, double tol, int max_iter,
                  double *residual)
{
    if (!valid(m) || !q || !s || !free_mask || !(tol > 0.0 && tol < HUGE_VAL) || max_iter < 1 ||
        max_iter > MG_PINCHING_MAX_NEWTON)
        return MG_E_ARGUMENT;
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
    if (!valid(m) || !z || !(h > 0.0 && h < HUGE_VAL) || !(t_end >= 0.0 && t_end < HUGE_VAL) ||
        !(t_end / h <= MG_PINCHING_MAX_STEPS) || sample_every < 1 || capacity < 0 || (capacity > 0 && !samples))
        return MG_E_ARGUMENT;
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
    if (!valid(m) || !z || !(t_end >= 0.0 && t_end < HUGE_VAL) || !(rtol > 0.0 && rtol < HUGE_VAL) ||
        !(atol > 0.0 && atol < HUGE_VAL) || !(h0 > 0.0 && h0 < HUGE_VAL) ||
        !(sample_dt > 0.0 && sample_dt < HUGE_VAL) || !(t_end / sample_dt <= MG_PINCHING_MAX_STEPS) || capacity < 0 || (capacity > 0 && !samples))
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
