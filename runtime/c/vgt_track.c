/* Forward kinematics and branch tracking of the triple-octahedron VGT (per-cycle code); see vgt_track.h. */
#include "vgt_track.h"
#include "linalg.h"

#include <math.h>
#include <string.h>

static const double PI = 3.14159265358979323846;


static double max_abs(int n, const double *v)
{
    double m = 0.0;
    for (int i = 0; i < n; i++)
        if (fabs(v[i]) > m)
            m = fabs(v[i]);
    return m;
}

static int all_finite(int n, const double *v)
{
    for (int i = 0; i < n; i++)
        if (!isfinite(v[i]))
            return 0;
    return 1;
}

/* T <- T exp(xi), xi = (v, w): the exact SE(3) exponential (Rodrigues), so T stays a rigid motion. */
static void pose_update(double *T, const double *xi)
{
    const double *v = xi, *w = xi + 3;
    double th = sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
    double a, b, c;                         /* sin(th)/th, (1-cos)/th^2, (th - sin)/th^3 */
    if (th < 1e-6) {
        a = 1.0 - th * th / 6.0; b = 0.5 - th * th / 24.0; c = 1.0 / 6.0 - th * th / 120.0;
    } else {
        a = sin(th) / th; b = (1.0 - cos(th)) / (th * th); c = (th - sin(th)) / (th * th * th);
    }
    double W[9] = {0, -w[2], w[1], w[2], 0, -w[0], -w[1], w[0], 0}, W2[9], R[9], V[9];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            double s = 0.0;
            for (int k = 0; k < 3; k++)
                s += W[i * 3 + k] * W[k * 3 + j];
            W2[i * 3 + j] = s;
        }
    for (int i = 0; i < 9; i++) {
        double I = (i % 4 == 0) ? 1.0 : 0.0;
        R[i] = I + a * W[i] + b * W2[i];
        V[i] = I + b * W[i] + c * W2[i];
    }
    double E[16] = {0};
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++)
            E[i * 4 + j] = R[i * 3 + j];
        E[i * 4 + 3] = V[i * 3] * v[0] + V[i * 3 + 1] * v[1] + V[i * 3 + 2] * v[2];
    }
    E[15] = 1.0;
    double out[16];
    for (int i = 0; i < 4; i++)
        for (int j = 0; j < 4; j++) {
            double s = 0.0;
            for (int k = 0; k < 4; k++)
                s += T[i * 4 + k] * E[k * 4 + j];
            out[i * 4 + j] = s;
        }
    memcpy(T, out, sizeof out);
}

int mg_vgt_track_step(const mg_vgt_model *model, const double *pose, double *angles, double *lengths,
                      int max_iter, double tol, mg_vgt_report *report)
{
    mg_vgt_report rep = {MG_E_NOT_CONVERGED, 0, INFINITY};
    double r[6], J[36], q[6];
    if (!model || !model->constraint_residual || !pose || !angles || !all_finite(16, pose) ||
        !all_finite(6, angles) || !(tol > 0.0 && tol < HUGE_VAL) || max_iter < 1 || max_iter > MG_VGT_MAX_ITER) {
        rep.status = MG_E_ARGUMENT;
        goto done;
    }
    memcpy(q, angles, sizeof q);
    for (;;) {
        if (model->constraint_residual(pose, q, r, J)) {
            rep.status = MG_E_EVALUATION;
            goto done;
        }
        rep.residual = max_abs(6, r);
        if (rep.residual < tol) {
            rep.status = MG_OK;
            break;
        }
        if (rep.iterations >= max_iter)
            break;
        if (mg_lu_solve(6, J, r)) {
            rep.status = MG_E_SINGULAR;
            break;
        }
        for (int i = 0; i < 6; i++)
            q[i] -= r[i];
        rep.iterations++;
    }
    if (rep.status == MG_OK) {
        for (int i = 0; i < 6; i++)             /* wrap to (-pi, pi] */
            q[i] = q[i] - 2.0 * PI * ceil((q[i] - PI) / (2.0 * PI));
        memcpy(angles, q, sizeof q);
        if (lengths && model->actuator_lengths && model->actuator_lengths(q, lengths))
            rep.status = MG_E_EVALUATION;
    }
done:
    if (report)
        *report = rep;
    return rep.status;
}

static double wrap_pi(double a)
{
    return a - 2.0 * PI * ceil((a - PI) / (2.0 * PI));
}

long mg_vgt_track(const mg_vgt_model *model, long n, const double *poses, const double *angles_start,
                  double *angles, double *lengths, int max_iter, double tol, mg_vgt_report *reports)
{
    double q[6], qprev[6];
    int have_prev = 0;
    long ok = 0;
    if (!angles_start || !angles || !poses || n < 0 || n > MG_VGT_MAX_TRACK)
        return 0;
    memcpy(q, angles_start, sizeof q);
    for (long k = 0; k < n; k++) {
        mg_vgt_report rep;
        double *Lk = lengths ? lengths + 6 * k : (double *)0;
        int s = MG_E_NOT_CONVERGED;
        if (have_prev) {
            /* secant predictor q + (q - q_prev): it steps over a near-singular stretch where Newton from
             * q alone would stall, and is kept only if it stays on this branch (moved no more than
             * twice the last step, plus 1 mrad) */
            double qp[6], last = 0.0, moved = 0.0;
            for (int i = 0; i < 6; i++) {
                double d = wrap_pi(q[i] - qprev[i]);
                qp[i] = q[i] + d;
                last = fmax(last, fabs(d));
            }
            s = mg_vgt_track_step(model, poses + 16 * k, qp, Lk, max_iter, tol, &rep);
            for (int i = 0; i < 6 && s == MG_OK; i++)
                moved = fmax(moved, fabs(wrap_pi(qp[i] - q[i])));
            if (s == MG_OK && moved <= 2.0 * last + 1e-3) {
                memcpy(qprev, q, sizeof q);
                memcpy(q, qp, sizeof q);
            } else {
                s = MG_E_NOT_CONVERGED;
            }
        }
        if (s != MG_OK) {
            double qn[6];
            memcpy(qn, q, sizeof qn);
            s = mg_vgt_track_step(model, poses + 16 * k, qn, Lk, max_iter, tol, &rep);
            if (s == MG_OK) {
                memcpy(qprev, q, sizeof q);
                memcpy(q, qn, sizeof q);
            }
        }
        have_prev = (s == MG_OK);
        memcpy(angles + 6 * k, q, sizeof q);    /* on failure: the last good solution, flagged */
        if (reports)
            reports[k] = rep;
        ok += (s == MG_OK);
    }
    return ok;
}

/* sign of det of the 12x12 FK Jacobian at (T, q) with lengths L (Gaussian elimination, partial pivoting):
 * +1, -1, or 0 (singular or not evaluated) */
static int fk_det_sign(const mg_vgt_model *model, const double *T, const double *q, const double *L)
{
    double r[12], J[144];
    if (model->fk_residual(T, q, L, r, J))
        return 0;
    int sign = 1;
    for (int c = 0; c < 12; c++) {
        int p = c;
        for (int i = c + 1; i < 12; i++)
            if (fabs(J[i * 12 + c]) > fabs(J[p * 12 + c]))
                p = i;
        if (!(fabs(J[p * 12 + c]) > 0.0))
            return 0;
        if (p != c) {
            sign = -sign;
            for (int j = 0; j < 12; j++) {
                double t = J[c * 12 + j];
                J[c * 12 + j] = J[p * 12 + j];
                J[p * 12 + j] = t;
            }
        }
        if (J[c * 12 + c] < 0.0)
            sign = -sign;
        for (int i = c + 1; i < 12; i++) {
            double f = J[i * 12 + c] / J[c * 12 + c];
            for (int j = c + 1; j < 12; j++)
                J[i * 12 + j] -= f * J[c * 12 + j];
        }
    }
    return sign;
}

int mg_vgt_forward_path(const mg_vgt_model *model, const double *lengths, double *pose, double *angles,
                        int substeps, int max_iter, double tol, mg_vgt_report *report)
{
    mg_vgt_report rep = {MG_E_ARGUMENT, 0, INFINITY};
    double L0[6], L[6], T[16], q[6];
    if (!model || !model->actuator_lengths || !model->fk_residual || !lengths || !pose || !angles ||
        substeps < 1 || substeps > 1000 || max_iter < 1 || !(tol > 0.0)) {
        if (report)
            *report = rep;
        return rep.status;
    }
    if (!all_finite(6, lengths) || !all_finite(16, pose) || !all_finite(6, angles)) {
        rep.status = MG_E_INPUT;
        if (report)
            *report = rep;
        return rep.status;
    }
    if (model->actuator_lengths(angles, L0)) {
        rep.status = MG_E_EVALUATION;
        if (report)
            *report = rep;
        return rep.status;
    }
    memcpy(T, pose, sizeof T);
    memcpy(q, angles, sizeof q);
    double t = 0.0, h = 1.0 / substeps, hmin = h / 64.0;
    int total = 0, sign0 = fk_det_sign(model, T, q, L0), crossed = 0;
    /* bounded: each pass either advances t by h >= hmin or halves h (at most 6 times per advance) */
    for (int pass = 0; pass < 7 * 64 * substeps && t < 1.0; pass++) {
        double tn = t + h > 1.0 ? 1.0 : t + h, Tn[16], qn[6];
        for (int i = 0; i < 6; i++)
            L[i] = L0[i] + tn * (lengths[i] - L0[i]);
        memcpy(Tn, T, sizeof Tn);
        memcpy(qn, q, sizeof qn);
        mg_vgt_report r;
        int s = mg_vgt_forward(model, L, Tn, qn, max_iter, tol, &r);
        total += r.iterations;
        double moved = 0.0;
        for (int i = 0; i < 6 && s == MG_OK; i++)
            moved = fmax(moved, fabs(wrap_pi(qn[i] - q[i])));
        if (s == MG_OK && moved < 0.5) {        /* a sub-step that jumps 0.5 rad is not continuation */
            memcpy(T, Tn, sizeof T);
            memcpy(q, qn, sizeof q);
            t = tn;
            rep = r;
            int sg = fk_det_sign(model, T, q, L);
            if (sg != 0 && sign0 != 0 && sg != sign0)
                crossed = 1;                    /* det of the FK Jacobian changed sign on the way */
            if (sg != 0)
                sign0 = sg;
        } else if (h > hmin) {
            h *= 0.5;
        } else {
            rep = r;
            if (rep.status == MG_OK)
                rep.status = MG_E_NOT_CONVERGED;
            break;
        }
    }
    rep.iterations = total;
    if (t >= 1.0 && rep.status == MG_OK) {
        memcpy(pose, T, sizeof T);
        memcpy(angles, q, sizeof q);
        if (crossed)
            rep.status = MG_E_SINGULAR;
    } else if (rep.status == MG_OK) {
        rep.status = MG_E_NOT_CONVERGED;
    }
    if (report)
        *report = rep;
    return rep.status;
}

int mg_vgt_forward(const mg_vgt_model *model, const double *lengths, double *pose, double *angles,
                   int max_iter, double tol, mg_vgt_report *report)
{
    mg_vgt_report rep = {MG_E_NOT_CONVERGED, 0, INFINITY};
    double T[16], q[6], r[12], J[144];
    if (!model || !model->fk_residual || !lengths || !pose || !angles || !all_finite(6, lengths) ||
        !all_finite(16, pose) || !all_finite(6, angles) || !(tol > 0.0 && tol < HUGE_VAL) || max_iter < 1 ||
        max_iter > MG_VGT_MAX_ITER) {
        rep.status = MG_E_ARGUMENT;
        goto done;
    }
    memcpy(T, pose, sizeof T);
    memcpy(q, angles, sizeof q);
    for (;;) {
        if (model->fk_residual(T, q, lengths, r, J)) {
            rep.status = MG_E_EVALUATION;
            goto done;
        }
        rep.residual = max_abs(12, r);
        if (rep.residual < tol) {
            rep.status = MG_OK;
            break;
        }
        if (rep.iterations >= max_iter)
            break;
        if (mg_lu_solve(12, J, r)) {
            rep.status = MG_E_SINGULAR;
            break;
        }
        for (int i = 0; i < 6; i++) {
            q[i] -= r[i];
            r[6 + i] = -r[6 + i];
        }
        pose_update(T, r + 6);
        rep.iterations++;
    }
    if (rep.status == MG_OK) {
        for (int i = 0; i < 6; i++)
            q[i] = q[i] - 2.0 * PI * ceil((q[i] - PI) / (2.0 * PI));
        memcpy(pose, T, sizeof T);
        memcpy(angles, q, sizeof q);
    }
done:
    if (report)
        *report = rep;
    return rep.status;
}

int mg_vgt_polish(const mg_vgt_model *model, const double *pose, long n, double *angles, double *lengths,
                  double *residual, int max_iter, double tol)
{
    if (!model || !model->constraint_residual || !pose || !angles || !residual || n < 0 || max_iter < 0 ||
        !(tol > 0.0))
        return MG_E_ARGUMENT;
    if (!all_finite(16, pose))
        return MG_E_INPUT;
    for (long t = 0; t < n; t++) {
        double *q = angles + 6 * t, r[6], J[36];
        residual[t] = INFINITY;
        if (!all_finite(6, q))
            continue;
        for (int it = 0;; it++) {
            if (model->constraint_residual(pose, q, r, J))
                break;
            residual[t] = max_abs(6, r);
            if (residual[t] < tol || it >= max_iter || mg_lu_solve(6, J, r))
                break;
            if (!all_finite(6, r))
                break;
            for (int i = 0; i < 6; i++)
                q[i] -= r[i];
        }
        if (!isfinite(residual[t]))
            residual[t] = INFINITY;
        for (int i = 0; i < 6; i++)
            q[i] = wrap_pi(q[i]);
        if (lengths && (!model->actuator_lengths || model->actuator_lengths(q, lengths + 6 * t)))
            for (int i = 0; i < 6; i++)
                lengths[6 * t + i] = NAN;
    }
    return MG_OK;
}
