/* The dense kernels and one Levenberg-Marquardt attempt of serial_ik.c, included there twice (no include guard):
 * with K(name) a name suffix, KERNEL the functions' storage and inline attributes and UNROLL a loop pragma or
 * nothing. Not for other files. The small dense kernels are written for any size m x n (MAXN bounds them). */

/* Solve A x = b in place (b becomes x) for the symmetric positive definite m x m matrix A (lower triangle
 * used, overwritten) by an LDL^T factorisation: no square roots and one division per column. Returns 0 if A is
 * not positive definite. */
KERNEL int K(ldlt_solve_m)(mg_real *A, int m, mg_real *b)
{
    /* inv_d initialised: GCC cannot see that the unrolled loops only read what they wrote */
    mg_real inv_d[MAXN] = {MG_R(0.0)}, ld[MAXN];
    int i, j, k;
    UNROLL for (j = 0; j < m; ++j) {
        mg_real s = A[j * m + j];
        UNROLL for (k = 0; k < j; ++k) {
            ld[k] = A[j * m + k] * A[k * m + k];      /* L_jk D_k */
            s -= A[j * m + k] * ld[k];
        }
        if (!(s > MG_R(0.0))) return 0;
        A[j * m + j] = s;
        inv_d[j] = MG_R(1.0) / s;
        UNROLL for (i = j + 1; i < m; ++i) {
            mg_real t = A[i * m + j];
            UNROLL for (k = 0; k < j; ++k) t -= A[i * m + k] * ld[k];
            A[i * m + j] = t * inv_d[j];
        }
    }
    UNROLL for (i = 0; i < m; ++i)
        UNROLL for (k = 0; k < i; ++k) b[i] -= A[i * m + k] * b[k];
    UNROLL for (i = 0; i < m; ++i) b[i] *= inv_d[i];
    UNROLL for (i = m - 1; i >= 0; --i)
        UNROLL for (k = i + 1; k < m; ++k) b[i] -= A[k * m + i] * b[k];
    return 1;
}

/* The normal matrix of J (m x n, row-major) on its smaller side: J J^T (m x m) if m <= n, else J^T J.
 * Lower triangle. */
KERNEL int K(normal_matrix_mn)(const mg_real *J, int m, int n, mg_real *G)
{
    int i, j, k;
    if (m <= n) {
        UNROLL for (i = 0; i < m; ++i)
            UNROLL for (j = 0; j <= i; ++j) {
                mg_real s = MG_R(0.0);
                UNROLL for (k = 0; k < n; ++k) s += J[i * n + k] * J[j * n + k];
                G[i * m + j] = s;
            }
        return m;
    }
    UNROLL for (i = 0; i < n; ++i)
        UNROLL for (j = 0; j <= i; ++j) {
            mg_real s = MG_R(0.0);
            UNROLL for (k = 0; k < m; ++k) s += J[k * n + i] * J[k * n + j];
            G[i * n + j] = s;
        }
    return n;
}

/* dq = argmin |J dq - r|^2 + lambda |dq|^2 for J (m x n) with G = normal_matrix(J).
 * Returns 0 if the system is not positive definite. */
KERNEL int K(damped_step_mn)(const mg_real *J, int m, int n, const mg_real *G, const mg_real *r, mg_real lambda,
                                 mg_real *dq)
{
    mg_real A[MAXN * MAXN], b[MAXN];
    int i, k, size = m <= n ? m : n;
    UNROLL for (i = 0; i < size * size; ++i) A[i] = G[i];
    UNROLL for (i = 0; i < size; ++i) A[i * size + i] += lambda;
    if (m <= n) {
        UNROLL for (i = 0; i < m; ++i) b[i] = r[i];
        if (!K(ldlt_solve_m)(A, m, b)) return 0;
        UNROLL for (k = 0; k < n; ++k) {
            mg_real s = MG_R(0.0);
            UNROLL for (i = 0; i < m; ++i) s += J[i * n + k] * b[i];
            dq[k] = s;
        }
    } else {
        UNROLL for (i = 0; i < n; ++i) {
            b[i] = MG_R(0.0);
            UNROLL for (k = 0; k < m; ++k) b[i] += J[k * n + i] * r[k];
        }
        if (!K(ldlt_solve_m)(A, n, b)) return 0;
        UNROLL for (k = 0; k < n; ++k) dq[k] = b[k];
    }
    return 1;
}

/* Evaluate the residual at s->q (m = pb->dim rows, n = joints, passed as constants by the fixed-size callers), and
 * the Jacobian too when the robot has the fused kernel and want_jacobian is set. Returns 0, or 1 if the model
 * failed. */
KERNEL int K(evaluate_mn)(const problem *pb, state *s, int want_jacobian, const mg_real *T_known, int m, int n)
{
    mg_real Tq[16], E[9];
    const mg_real *T = Tq;
    int i, a;
    s->has_jacobian = 0;
    if (T_known || (want_jacobian && pb->robot->fk_pose_jacobian)) {
        if (T_known) T = T_known;   /* the fused kernel already ran at s->q: T_known and the raw s->J */
        else if (pb->robot->fk_pose_jacobian(s->q, Tq, s->J) != 0) return 1;
        if (m == 6 && pb->scale != MG_R(1.0))
            UNROLL for (i = 3 * n; i < 6 * n; ++i) s->J[i] *= pb->scale;
        s->has_jacobian = 1;
    } else if (pb->robot->fk_pose(s->q, Tq) != 0) {
        return 1;
    }
    s->e[0] = pb->p_target[0] - T[3];
    s->e[1] = pb->p_target[1] - T[7];
    s->e[2] = pb->p_target[2] - T[11];
    s->cost = MG_R(0.5) * (s->e[0] * s->e[0] + s->e[1] * s->e[1] + s->e[2] * s->e[2]);
    s->position_error = MG_SQRT(MG_R(2.0) * s->cost);
    s->orientation_error = MG_R(0.0);
    if (m == 6) {
        mg_real c;
        UNROLL for (a = 0; a < 3; ++a) {   /* E = R_target R^T */
            const mg_real *Rt = pb->R_target + 3 * a;
            E[a * 3 + 0] = Rt[0] * T[0] + Rt[1] * T[1] + Rt[2] * T[2];
            E[a * 3 + 1] = Rt[0] * T[4] + Rt[1] * T[5] + Rt[2] * T[6];
            E[a * 3 + 2] = Rt[0] * T[8] + Rt[1] * T[9] + Rt[2] * T[10];
        }
        mg_rotation_error(E, s->e + 3);
        c = s->e[3] * s->e[3] + s->e[4] * s->e[4] + s->e[5] * s->e[5];
        s->orientation_error = MG_SQRT(c);
        s->e[3] *= pb->scale;
        s->e[4] *= pb->scale;
        s->e[5] *= pb->scale;
        s->cost += MG_R(0.5) * pb->scale * pb->scale * c;
    }
    return !(s->cost < MG_REAL_HUGE);
}

/* One attempt from s->q (already within limits, s evaluated). Returns 0 converged, 2 not converged, 3 model
 * failure; s holds the last accepted iterate. Trial points are evaluated with the fused kernel when the robot has
 * it, so an accepted trial brings its Jacobian along; two state buffers swap instead of being copied. */
KERNEL int K(lm_attempt)(const problem *pb, const mg_serial_ik_options *o, state *s, int *iterations, int m, int n)
{
    const mg_serial_ik_robot *r = pb->robot;
    int it, i, j, size, status = MG_E_NOT_CONVERGED, stalled = 0;
    mg_real G[MAXN * MAXN], Jc[6 * MAXN], g[MAXN], dq[MAXN], lambda = -MG_R(1.0), nu = MG_R(2.0), ratio = MG_R(1.0);
    state other, *cur = s, *trial = &other, *swap;

    if (converged(pb, o, s)) return 0;
    /* max_iter accepted steps, and up to 4 max_iter while each step still halves the cost (slow but steady
     * convergence, e.g. onto a singular configuration); STALL_STEPS steps in a row of less than 1 % end it */
    for (it = 0; it < o->max_iter || (it < 4 * o->max_iter && ratio < MG_R(0.5)); ++it) {
        const mg_real *J;
        mg_real pred, Jdq, gain, gnorm = MG_R(0.0), diag = MG_R(0.0);
        int accepted = 0, clipped = 0;
        if (jacobian(pb, cur)) {
            status = MG_E_EVALUATION;
            break;
        }
        J = cur->J;
        for (j = 0; j < n; ++j) {
            g[j] = MG_R(0.0);
            for (i = 0; i < m; ++i) g[j] += J[i * n + j] * cur->e[i];
        }
        for (j = 0; j < n; ++j) {   /* joints pressed against a limit leave the step */
            if (pb->wraps[j]) continue;
            if ((cur->q[j] >= r->upper[j] && g[j] > MG_R(0.0)) || (cur->q[j] <= r->lower[j] && g[j] < MG_R(0.0))) {
                if (!clipped) {   /* a copy: cur->J stays the model's */
                    for (i = 0; i < m * n; ++i) Jc[i] = J[i];
                    J = Jc;
                    clipped = 1;
                }
                for (i = 0; i < m; ++i) Jc[i * n + j] = MG_R(0.0);
                g[j] = MG_R(0.0);
            }
        }
        for (j = 0; j < n; ++j) gnorm += g[j] * g[j];
        if (!(gnorm > MG_R(1e-30) * (cur->cost + MG_REAL_TINY))) break;   /* stationary point that is not a solution */
        size = K(normal_matrix_mn)(J, m, n, G);
        if (lambda < MG_R(0.0)) {
            for (i = 0; i < size; ++i) diag += G[i * size + i];
            lambda = o->damping * diag / (mg_real)size;
        }
        while (!accepted) {
            ++*iterations;
            if (!K(damped_step_mn)(J, m, n, G, cur->e, lambda, dq)) {
                lambda = lambda * nu + MG_R(1e-12);
                nu *= MG_R(2.0);
                if (!(nu <= MG_R(1e15)) || *iterations > MG_SERIAL_IK_MAX_ITERATIONS) goto done;   /* bounded */
                continue;
            }
            for (j = 0; j < n; ++j) trial->q[j] = cur->q[j] + dq[j];
            pred = MG_R(0.0);   /* the model's decrease g.dq - |J dq|^2 / 2, which is (g + lambda dq).dq / 2 for the LM step */
            if (project(pb, trial->q)) {
                difference(pb, trial->q, cur->q, dq);
                for (j = 0; j < n; ++j) pred += g[j] * dq[j];
                for (i = 0; i < m; ++i) {
                    Jdq = MG_R(0.0);
                    for (j = 0; j < n; ++j) Jdq += J[i * n + j] * dq[j];
                    pred -= MG_R(0.5) * Jdq * Jdq;
                }
            } else {
                for (j = 0; j < n; ++j) pred += MG_R(0.5) * (g[j] + lambda * dq[j]) * dq[j];
            }
            if (K(evaluate_mn)(pb, trial, 1, NULL, m, n)) {
                status = MG_E_EVALUATION;
                goto done;
            }
            if (trial->cost < cur->cost) {
                gain = pred > MG_R(0.0) ? (cur->cost - trial->cost) / pred : MG_R(1.0);
                gain = MG_R(2.0) * gain - MG_R(1.0);
                gain = MG_R(1.0) - gain * gain * gain;
                lambda *= gain > MG_R(0.1) ? gain : MG_R(0.1);
                nu = MG_R(2.0);
                ratio = trial->cost / cur->cost;
                stalled = ratio > STALL_RATIO ? stalled + 1 : 0;
                swap = cur;
                cur = trial;
                trial = swap;
                accepted = 1;
                if (converged(pb, o, cur)) {
                    status = MG_OK;
                    goto done;
                }
                if (stalled >= STALL_STEPS) goto done;   /* a local minimum: restart sooner */
            } else {
                lambda *= nu;
                nu *= MG_R(2.0);
                if (norm(dq, n) < MG_R(1e-15) || nu > MG_R(1e15)) goto done;   /* no descent left */
            }
            if (*iterations > MG_SERIAL_IK_MAX_ITERATIONS) goto done;
        }
    }
done:
    if (cur != s) *s = *cur;
    return status;
}
