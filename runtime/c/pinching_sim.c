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

/* y <- pinv(S) y for the symmetric positive semi-definite 4x4 S (overwritten): cyclic Jacobi eigenvalues, then
 * eigenvalues below 1e-12 of the largest are dropped.  So a condition that no adjusted coordinate moves (a zero
 * row of G) or two dependent ones do not make the Newton step singular: the step is the minimum-norm
 * least-squares one (zero if S is zero).  Returns 1 only if S is not finite. */
static int pseudo_solve4(double *S, double *y)
{
    double V[16] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1}, w[4], big = 0.0;
    for (int sweep = 0; sweep < 50; ++sweep) {
        double off = 0.0, diag = 0.0;
        for (int i = 0; i < 4; ++i) {
            diag += S[i * 4 + i] * S[i * 4 + i];
            for (int j = i + 1; j < 4; ++j) off += S[i * 4 + j] * S[i * 4 + j];
        }
        if (!(off <= 1e-32 * diag)) {
            for (int p = 0; p < 3; ++p)
                for (int q = p + 1; q < 4; ++q) {
                    const double apq = S[p * 4 + q];
                    if (apq == 0.0) continue;
                    const double theta = (S[q * 4 + q] - S[p * 4 + p]) / (2.0 * apq);
                    const double tt = (theta >= 0 ? 1.0 : -1.0) / (fabs(theta) + sqrt(theta * theta + 1.0));
                    const double cs = 1.0 / sqrt(tt * tt + 1.0), sn = tt * cs;
                    for (int k = 0; k < 4; ++k) {   /* S <- Jᵀ S J on columns, then rows; V <- V J */
                        const double skp = S[k * 4 + p], skq = S[k * 4 + q];
                        S[k * 4 + p] = cs * skp - sn * skq;
                        S[k * 4 + q] = sn * skp + cs * skq;
                    }
                    for (int k = 0; k < 4; ++k) {
                        const double spk = S[p * 4 + k], sqk = S[q * 4 + k];
                        S[p * 4 + k] = cs * spk - sn * sqk;
                        S[q * 4 + k] = sn * spk + cs * sqk;
                    }
                    for (int k = 0; k < 4; ++k) {
                        const double vkp = V[k * 4 + p], vkq = V[k * 4 + q];
                        V[k * 4 + p] = cs * vkp - sn * vkq;
                        V[k * 4 + q] = sn * vkp + cs * vkq;
                    }
                }
        } else {
            break;
        }
    }
    for (int i = 0; i < 4; ++i) big = fmax(big, fabs(S[i * 4 + i]));
    if (!isfinite(big)) return 1;
    if (!(big > 0.0)) {      /* no adjusted coordinate moves any condition: no step */
        for (int k = 0; k < 4; ++k) y[k] = 0.0;
        return 0;
    }
    for (int i = 0; i < 4; ++i) {                     /* w = Vᵀ y / lambda (dropped: 0) */
        double acc = 0.0;
        for (int k = 0; k < 4; ++k) acc += V[k * 4 + i] * y[k];
        const double lam = S[i * 4 + i];
        w[i] = lam > 1e-12 * big ? acc / lam : 0.0;
    }
    for (int k = 0; k < 4; ++k) {
        double acc = 0.0;
        for (int i = 0; i < 4; ++i) acc += V[k * 4 + i] * w[i];
        y[k] = acc;
    }
    return 0;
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
        if (pseudo_solve4(ggt, y)) return MG_E_SINGULAR;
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
    long attempts = 0;
    while (st == MG_OK && t < t_end) {
        if (h < 1e-14 * (t_end > 0 ? t_end : 1.0)) { st = MG_E_STEP_TOO_SMALL; break; }
        if (++attempts > MG_PINCHING_MAX_STEPS) { st = MG_E_NOT_CONVERGED; break; }   /* a hard bound on the work */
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

/* Rosenbrock methods in the formulation with transformed stages k_i (Hairer & Wanner 1996, IV.7):
 *   (I/(h g) - J) k_i = f(z + sum_j a_ij k_j) + sum_j (c_ij / h) k_j,   z_new = z + sum_i m_i k_i,
 * all stiffly accurate: the last stages are z + ... + k_(s-1) and z_new = stage s + k_s, so k_s is the error
 * estimate (the difference to the embedded solution).  Autonomous system: the stage times are not needed. */
#define MAXS 8
typedef struct {
    int s;          /* stages */
    double order;   /* order of the error estimate + 1 (step-size exponent) */
    double g;       /* gamma */
    double a[MAXS][MAXS - 1], c[MAXS][MAXS - 1], m[MAXS];
} rosenbrock_tableau;

/* RODAS4: Hairer & Wanner (1996), coefficients of rodas.f; order 4(3), L-stable. */
static const rosenbrock_tableau RODAS4 = {
    6, 4.0, 0.25,
    {{0},
     {1.544},
     {0.9466785280815826, 0.2557011698983284},
     {3.314825187068521, 2.896124015972201, 0.9986419139977817},
     {1.221224509226641, 6.019134481288629, 12.53708332932087, -0.6878860361058950},
     {1.221224509226641, 6.019134481288629, 12.53708332932087, -0.6878860361058950, 1.0}},
    {{0},
     {-5.6688},
     {-2.430093356833875, -0.2063599157091915},
     {-0.1073529058151375, -9.594562251023355, -20.47028614809616},
     {7.496443313967647, -10.24680431464352, -33.99990352819905, 11.70890893206160},
     {8.083246795921522, -7.981132988064893, -31.52159432874371, 16.31930543123136, -6.058818238834054}},
    {1.221224509226641, 6.019134481288629, 12.53708332932087, -0.6878860361058950, 1.0, 1.0, 0, 0}};

/* RODAS5P: Steinebach (2023), BIT Numer. Math. 63:27; order 5(4), L-stable, 8 stages. */
static const rosenbrock_tableau RODAS5P = {
    8, 5.0, 0.21193756319429014,
    {{0},
     {3.0},
     {2.849394379747939, 0.45842242204463923},
     {-6.954028509809101, 2.489845061869568, -10.358996098473584},
     {2.8029986275628964, 0.5072464736228206, -0.3988312541770524, -0.04721187230404641},
     {-7.502846399306121, 2.561846144803919, -11.627539656261098, -0.18268767659942256, 0.030198172008377946},
     {-7.502846399306121, 2.561846144803919, -11.627539656261098, -0.18268767659942256, 0.030198172008377946,
      1.0},
     {-7.502846399306121, 2.561846144803919, -11.627539656261098, -0.18268767659942256, 0.030198172008377946,
      1.0, 1.0}},
    {{0},
     {-14.155112264123755},
     {-17.97296035885952, -2.859693295451294},
     {147.12150275711716, -1.41221402718213, 71.68940251302358},
     {165.43517024871676, -0.4592823456491126, 42.90938336958603, -5.961986721573306},
     {24.854864614690072, -3.0009227002832186, 47.4931110020768, 5.5814197821558125, -0.6610691825249471},
     {30.91273214028599, -3.1208243349937974, 77.79954646070892, 34.28646028294783, -19.097331116725623,
      -28.087943162872662},
     {37.80277123390563, -3.2571969029072276, 112.26918849496327, 66.9347231244047, -40.06618937091002,
      -54.66780262877968, -9.48861652309627}},
    {-7.502846399306121, 2.561846144803919, -11.627539656261098, -0.18268767659942256, 0.030198172008377946,
     1.0, 1.0, 1.0}};

#define MAXW (MAXQ + 2)

static int closed_valid(const mg_pinching_closed_model *m)
{
    return m && m->nq >= 5 && m->nq <= MAXQ && m->closed_loop && m->closed_loop_jacobian && m->p;
}

/* max and min that propagate NaN (fmax/fmin drop a NaN argument, and are library calls at -O2) */
static double max_nan(double a, double b) { return (b > a || b != b) ? b : a; }
static double min_nan(double a, double b) { return (b < a || b != b) ? b : a; }

/* A generated call's status in mg_status terms: non-finite output with a vanishing pivot is a singular KKT. */
static int closed_status(int code, const double *pivots, int npiv, const double *lam)
{
    if (code == MG_E_INPUT) return MG_E_EVALUATION;   /* outputs (pivots) not written */
    /* the M pivots and the Schur pivots have different units: compare each group with its own largest (a
     * group of zeros, a negative or non-finite pivot is singular) */
    for (int g = 0; g < 2; ++g) {
        const int lo = g ? npiv - 4 : 0, hi = g ? npiv : npiv - 4;
        double big = 0.0, small = INFINITY;
        for (int i = lo; i < hi; ++i) {
            const double v = pivots[i];
            if (!(v == v)) return MG_E_SINGULAR;
            big = max_nan(big, fabs(v));
            small = min_nan(small, v);
        }
        if (!(big > 0.0) || !(small > 1e-13 * big) || !(big < HUGE_VAL)) return MG_E_SINGULAR;
    }
    if (code) return MG_E_EVALUATION;
    if (lam && (!(lam[0] > 0.0) || !(lam[1] > 0.0))) return MG_E_CONTACT_LOST;
    return MG_OK;
}

/* Step matrix for (I/hg - J) x = r, reduced to w = (s, u) by q' = u: E is nw x nw, scaled by hg (so that no
 * division is needed): E = I - hg J_ww - hg^2 J_wq (only the u rows of J_wq are non-zero). */
static void reduced_matrix(int nq, const double *J, double hg, double *E)
{
    const int nx = 2 * nq + 2, nw = nq + 2;
    for (int a = 0; a < nw; ++a) {
        const double *Ja = J + (nq + a) * nx;
        for (int b = 0; b < nw; ++b) {
            double v = (a == b ? 1.0 : 0.0) - hg * Ja[nq + b];
            if (b >= 2) v -= hg * hg * Ja[b - 2];
            E[a * nw + b] = v;
        }
    }
}

/* x solves (I/hg - J) x = r, E from reduced_matrix factored in (LU, perm). */
static void reduced_solve(int nq, const double *J, double hg, const double *LU, const int *perm, const double *r,
                          double *x)
{
    const int nx = 2 * nq + 2, nw = nq + 2;
    double w[MAXW];
    for (int a = 0; a < nw; ++a) {
        const double *Ja = J + (nq + a) * nx;
        double v = 0.0;
        for (int k = 0; k < nq; ++k) v += Ja[k] * r[k];
        w[a] = hg * (r[nq + a] + hg * v);
    }
    mg_lu_apply(nw, LU, perm, w);
    for (int a = 0; a < nw; ++a) x[nq + a] = w[a];
    for (int k = 0; k < nq; ++k) x[k] = hg * (r[k] + w[2 + k]);
}

/* Coordinate projection of z onto the constraint manifold: (q, s) by minimum-norm Newton on the six position
 * residuals (G Gᵀ by Cholesky), then u by the minimum-norm correction onto A u = 0.  Returns an mg_status code. */
static int project_state(const mg_pinching_closed_model *m, double *z)
{
    const int nq = m->nq, nw = nq + 2;
    double phi[6], G[6 * MAXW], A[4 * MAXQ], S[36], y[6];
    for (int it = 0; it < 3; ++it) {
        if (m->projection(z, m->p, phi, G, A)) return MG_E_EVALUATION;
        double worst = 0.0;
        for (int i = 0; i < 6; ++i) worst = fmax(worst, fabs(phi[i]));
        if (worst < 1e-15) break;
        for (int i = 0; i < 6; ++i) {
            y[i] = phi[i];
            for (int j = 0; j < 6; ++j) {
                double acc = 0.0;
                for (int k = 0; k < nw; ++k) acc += G[i * nw + k] * G[j * nw + k];
                S[i * 6 + j] = acc;
            }
        }
        if (mg_cholesky_solve(6, S, y)) return MG_E_SINGULAR;
        for (int k = 0; k < nw; ++k) {
            double d = 0.0;
            for (int i = 0; i < 6; ++i) d += G[i * nw + k] * y[i];
            z[k] -= d;
        }
    }
    if (m->projection(z, m->p, phi, G, A)) return MG_E_EVALUATION;
    const double *u = z + nw;
    double r[4], AAt[16];
    for (int i = 0; i < 4; ++i) {
        double acc = 0.0;
        for (int k = 0; k < nq; ++k) acc += A[i * nq + k] * u[k];
        r[i] = acc;
        for (int j = 0; j < 4; ++j) {
            double s = 0.0;
            for (int k = 0; k < nq; ++k) s += A[i * nq + k] * A[j * nq + k];
            AAt[i * 4 + j] = s;
        }
    }
    if (mg_cholesky_solve(4, AAt, r)) return MG_E_SINGULAR;
    for (int k = 0; k < nq; ++k) {
        double d = 0.0;
        for (int i = 0; i < 4; ++i) d += A[i * nq + k] * r[i];
        z[nw + k] -= d;
    }
    return MG_OK;
}

/* Project z onto the constraints (project_state) and evaluate f, lam, J and obs = (kinetic, potential, max|phi|)
 * there: a restart of the integration on the manifold.  Returns an mg_status code (contact lost included). */
static int restart_on_constraints(const mg_pinching_closed_model *m, double *z, double *f, double *lam, double *J,
                                  double *obs, mg_pinching_report *rep)
{
    double phi[6], en[2], piv[MAXQ + 4];
    int st = project_state(m, z);
    if (st != MG_OK) return st;
    st = closed_status(m->closed_loop_jacobian(z, m->p, f, lam, J, phi, en, piv), piv, m->nq + 4, lam);
    rep->evaluations++;
    if (st != MG_OK) return st;
    obs[0] = en[0];
    obs[1] = en[1];
    obs[2] = 0.0;
    for (int i = 0; i < 6; ++i) obs[2] = max_nan(obs[2], fabs(phi[i]));
    return MG_OK;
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
        !(opt->sample_dt > 0.0) || opt->max_steps < 1 || (samples && capacity < 0) ||
        (opt->method != 0 && opt->method != 1) || (opt->project != 0 && opt->project != 1) ||
        (opt->project && !m->projection))
        return MG_E_ARGUMENT;
    memset(rep, 0, sizeof *rep);
    tr.e_prev = 0.0;
    tr.samples = samples;
    tr.capacity = samples ? capacity : 0;
    tr.width = mg_pinching_sample_width(m->nq);
    const int nq = m->nq, nx = 2 * nq + 2, nw = nq + 2, npiv = nq + 4;
    const rosenbrock_tableau *tab = opt->method == 1 ? &RODAS5P : &RODAS4;
    const int ns = tab->s;
    double Jbuf[2][MAXZ * MAXZ], E[MAXW * MAXW], f0[MAXZ], fn[MAXZ], K[MAXS][MAXZ], y[MAXZ], r[MAXZ];
    double *J = Jbuf[0], *Jn = Jbuf[1];   /* the Jacobian at z, and at the step's end (swapped on acceptance) */
    double lam[4], lamn[4], phi[6], phin[6], en[2], piv[MAXQ + 4], obs[3], obs_new[3] = {0.0, 0.0, 0.0};
    int perm[MAXW];
    int st = closed_status(m->closed_loop_jacobian(z, m->p, f0, lam, J, phi, en, piv), piv, npiv, lam);
    rep->evaluations = 1;
    if (st != MG_OK && st != MG_E_CONTACT_LOST) { rep->status = st; return st; }
    obs[0] = en[0];
    obs[1] = en[1];
    obs[2] = 0.0;
    for (int i = 0; i < 6; ++i) obs[2] = max_nan(obs[2], fabs(phi[i]));
    mg_pinching_model view;  /* record() reads only nq from the model */
    memset(&view, 0, sizeof view);
    view.nq = nq;
    record(&view, &tr, rep, 0.0, z, lam, obs, 1);
    if (st == MG_E_CONTACT_LOST) { rep->status = st; return st; }
    double t = 0.0, h = fmin(opt->h0, opt->hmax), next_sample = opt->sample_dt;
    long attempts = 0;
    double h_acc = 0.0, acc_root = 1.0;  /* last accepted step and its error^(1/order) (predictive control) */
    int last_rejected = 0, constraint_rejections = 0;   /* consecutive rejections for the constraints alone */
    int constraint_shrinks = 0;   /* consecutive accepted steps cut for a violation that grew all the same */
    double cerr_acc = 0.0;        /* the last accepted step's constraint error */
    while (st == MG_OK && t < t_end) {
        if (attempts++ >= opt->max_steps) { st = MG_E_NOT_CONVERGED; break; }
        if (h < 1e-14 * (t_end > 0 ? t_end : 1.0)) { st = MG_E_STEP_TOO_SMALL; break; }
        const double dt = (t + h >= t_end || t + 1.01 * h >= t_end) ? t_end - t : h;
        const double hg = dt * tab->g;
        reduced_matrix(nq, J, hg, E);
        int fail = mg_lu_factor(nw, E, perm) ? MG_E_SINGULAR : MG_OK;
        for (int s = 0; s < ns && fail == MG_OK; ++s) {
            const double *F = f0;
            if (s > 0) {     /* y = z + sum_j a_sj k_j, one stage at a time (independent, vectorisable) */
                memcpy(y, z, sizeof(double) * (size_t)nx);
                for (int j = 0; j < s; ++j) {
                    const double a = tab->a[s][j];
                    if (a != 0.0)
                        for (int i = 0; i < nx; ++i) y[i] += a * K[j][i];
                }
                /* a stage needs x' alone, and the pivots for a singular KKT (contact loss is checked at the
                 * accepted states): closed_loop_rate skips the multipliers' outputs, phi and the energy */
                double pv[MAXQ + 4];
                int code;
                if (m->closed_loop_rate) {
                    code = m->closed_loop_rate(y, m->p, fn, pv);
                } else {
                    double lt[4], pt[6], et[2];
                    code = m->closed_loop(y, m->p, fn, lt, pt, et, pv);
                }
                rep->evaluations++;
                int cs = closed_status(code, pv, npiv, NULL);
                if (cs != MG_OK) { fail = cs; break; }
                F = fn;
            }
            memcpy(r, F, sizeof(double) * (size_t)nx);
            for (int j = 0; j < s; ++j) {
                const double cj = tab->c[s][j] / dt;
                for (int i = 0; i < nx; ++i) r[i] += cj * K[j][i];
            }
            reduced_solve(nq, J, hg, E, perm, r, K[s]);
        }
        double err = INFINITY, cerr = 0.0;   /* step error (accept if <= 1); constraint error max|phi| / ctol */
        double serr = INFINITY;              /* the state error alone */
        int snew = fail;
        if (fail == MG_OK) {
            err = 0.0;
            memcpy(y, z, sizeof(double) * (size_t)nx);
            for (int s = 0; s < ns; ++s) {
                const double ms = tab->m[s];
                if (ms != 0.0)
                    for (int i = 0; i < nx; ++i) y[i] += ms * K[s][i];
            }
            for (int i = 0; i < nx; ++i) {   /* NaN-propagating max: a non-finite component fails the step */
                const double sc = opt->atol + opt->rtol * max_nan(fabs(z[i]), fabs(y[i]));
                err = max_nan(err, fabs(K[ns - 1][i]) / sc);
            }
            if (!isfinite(err)) err = INFINITY;
            serr = err;
            if (err <= 1.0 && opt->project) {   /* onto the constraints before evaluating there */
                const int ps = project_state(m, y);
                if (ps != MG_OK) { err = INFINITY; snew = ps; }
            }
            if (err <= 1.0) {      /* the state error passes: evaluate (and check the constraints) at the end */
                snew = closed_status(m->closed_loop_jacobian(y, m->p, fn, lamn, Jn, phin, en, piv), piv, npiv, lamn);
                rep->evaluations++;
                if (snew == MG_OK || snew == MG_E_CONTACT_LOST) {
                    double viol = 0.0;
                    for (int i = 0; i < 6; ++i) viol = max_nan(viol, fabs(phin[i]));
                    /* constraint error: only a violation that grows past ctol rejects the step (one that
                     * the stabilisation is already shrinking cannot be cured by a shorter step).  The step-size
                     * control below sees it always (what the next step adds is local error, ~h^5), but a
                     * shrinking one capped at 0.95^5, where it asks for no shorter step: a violation near ctol
                     * that the (weak) stabilisation is slowly pulling back would otherwise shrink every
                     * step by 5 % until the step is too small */
                    cerr = viol / opt->ctol;
                    if (!(viol == viol)) err = cerr = INFINITY;      /* a non-finite residual fails the step */
                    else if (viol > obs[2]) err = max_nan(err, cerr);
                    else cerr = min_nan(cerr, 0.7737809375);
                    obs_new[0] = en[0];
                    obs_new[1] = en[1];
                    obs_new[2] = viol;
                } else {
                    err = INFINITY;
                }
            }
        }
        if (err <= 1.0) {
            t += dt;
            memcpy(z, y, sizeof(double) * (size_t)nx);
            memcpy(f0, fn, sizeof(double) * (size_t)nx);
            double *Jt = J;
            J = Jn;
            Jn = Jt;
            memcpy(lam, lamn, sizeof lam);
            memcpy(obs, obs_new, sizeof obs);
            rep->steps++;
            const int sample = t >= next_sample - 1e-12 * opt->sample_dt || t >= t_end;
            while (next_sample <= t + 1e-12 * opt->sample_dt) next_sample += opt->sample_dt;
            record(&view, &tr, rep, t, z, lam, obs, sample);
            if (snew == MG_E_CONTACT_LOST) st = MG_E_CONTACT_LOST;
            /* step-size control of Hairer & Wanner's rodas on the larger of the state and the constraint error
             * (one smooth signal: controlling on the constraint error only while it grows made the steps
             * zig-zag, one rejection in three attempts): the standard factor, or Gustafsson's predictive one
             * (from the last two accepted steps) if it is smaller; no growth right after a rejection; safety
             * factor 0.95 (0.9 cost 3-5 % more steps here, with no fewer rejections) */
            const double k = tab->order, e = max_nan(err, cerr);
            const double pe = e > 0.0 ? pow(e, -1.0 / k) : 0.0;   /* the one pow of the step */
            double fac = e > 0.0 ? 0.95 * pe : 6.0;
            if (h_acc > 0.0 && e > 0.0) {
                const double gus = 0.95 * (dt / h_acc) * acc_root * pe * pe;   /* (err_acc / e^2)^(1/k) */
                fac = fmin(fac, gus);
            }
            fac = fmin(6.0, fmax(0.2, fac));
            if (last_rejected) fac = fmin(fac, 1.0);
            /* the constraint error sets the step, and grew although this step was shorter than the last: not
             * local error (that falls as h^5) but the rate phi' the stabilisation pulls back slowly.  Shortening
             * on would go on until the step is too small; after three such steps project onto the
             * constraints instead, and keep the step */
            constraint_shrinks = cerr > serr && cerr > cerr_acc && dt < h_acc ? constraint_shrinks + 1 : 0;
            acc_root = e >= 1e-2 ? 1.0 / pe : pow(1e-2, 1.0 / k);   /* max(1e-2, e)^(1/k) */
            h_acc = dt;
            cerr_acc = cerr;
            last_rejected = 0;
            constraint_rejections = 0;
            h = fmin(opt->hmax, dt * fac);
            if (constraint_shrinks >= 3 && m->projection && st == MG_OK) {
                const int ps = restart_on_constraints(m, z, f0, lam, J, obs, rep);
                if (ps != MG_OK) { st = ps; break; }
                constraint_shrinks = 0;
                cerr_acc = 0.0;
                h = fmin(opt->hmax, dt);
            }
        } else {
            rep->rejected++;
            h = dt * (isfinite(err) ? fmax(0.2, 0.9 * pow(err, -1.0 / tab->order)) : 0.25);
            if (rep->steps == 0 && isfinite(err)) h = fmin(h, 0.1 * dt);   /* first step: start well below */
            last_rejected = 1;
            constraint_rejections = serr <= 1.0 && isfinite(err) ? constraint_rejections + 1 : 0;
            if (constraint_rejections >= 3 && m->projection) {
                /* the violation still grows past ctol after two shorter steps: it is not this step's local
                 * error (that falls as h^5) but the rate phi' the stabilisation has yet to pull back, which no
                 * step size cures.  Project the step's start onto the constraints (phi = 0, A u = 0), and retry
                 * from there with the step just tried */
                const int ps = restart_on_constraints(m, z, f0, lam, J, obs, rep);
                if (ps != MG_OK) { st = ps; break; }   /* z projected but not evaluable: stop there */
                h = dt;
                constraint_rejections = 0;
                continue;
            }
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
