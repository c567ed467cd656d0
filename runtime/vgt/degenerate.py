"""Degenerate (positive-dimensional) poses of the truss: real solutions of eqs (3) found without the
eliminant, and the self-motion through a singular one sampled.

At a pose where the solution set of (3) has a curve (a self-motion: the truss moves with all six actuators
locked), det (18) vanishes identically in y3 and the algebraic path has nothing to find: its "roots" are
rounding noise.  The tiebreak is a multistart Newton directly on the distances (3) (the generated residual
and Jacobian, minimum-norm steps so that it converges onto a curve as well as to an isolated point),
followed, at every real solution whose Jacobian is singular, by a test step along the Jacobian's null
vector: if the corrected point is a different solution, the solution set is a curve there, and it is
sampled by pseudo-arclength continuation (predictor along the null vector, minimum-norm Newton corrector).
"""
from __future__ import annotations

import numpy as np

SINGULAR = 1e-7          # sigma_min / sigma_max of the Jacobian of (3) below which a solution is singular


def _wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


def newton_min_norm(m, pose, q, iterations=40, tol=1e-11, scale=1.0):
    """Minimum-norm (damped least-squares) Newton on eqs (3) from rows of q (n, 6), batched.
    Returns (q, max |residual|, sigma_min / sigma_max of the Jacobian) at the end."""
    q = np.array(q, dtype=float).reshape(-1, 6)
    P = np.repeat(pose[None], q.shape[0], axis=0)
    active = np.ones(q.shape[0], bool)
    eye = np.eye(6)
    for _ in range(iterations):
        if not active.any():
            break
        idx = np.flatnonzero(active)
        res, J = m.constraint_residual(P[idx], q[idx])
        r = np.max(np.abs(res), axis=1)
        done = ~np.isfinite(r) | (r < tol * scale)
        active[idx[done]] = False
        go = ~done
        if not go.any():
            break
        idx, res, J = idx[go], res[go], J[go]
        Jt = np.transpose(J, (0, 2, 1))
        A = Jt @ J
        lam = 1e-14 * np.trace(A, axis1=1, axis2=2)[:, None, None] + 1e-300
        with np.errstate(all="ignore"):
            step = np.linalg.solve(A + lam * eye, (Jt @ res[..., None]))[..., 0]
        step = np.where(np.isfinite(step), step, 0.0)
        big = np.max(np.abs(step), axis=1, keepdims=True)
        step = step * np.minimum(1.0, 0.5 / np.maximum(big, 1e-300))      # at most 0.5 rad a step
        q[idx] -= step
    res, J = m.constraint_residual(P, q)
    resid = np.max(np.abs(res), axis=1)
    sv = np.linalg.svd(J, compute_uv=False)
    return q, np.where(np.isfinite(resid), resid, np.inf), sv[:, -1] / np.maximum(sv[:, 0], 1e-300)


def distinct_angles(q, tol=1e-6):
    """Indices of the distinct rows of angle vectors (mod 2 pi)."""
    keep: list[int] = []
    for i, a in enumerate(q):
        if all(np.max(np.abs(_wrap(a - q[j]))) > tol for j in keep):
            keep.append(i)
    return np.array(keep, int)


def multistart(m, pose, n=256, seed=0, extra=None, scale=1.0):
    """Real solutions of (3) from n seeded random starts (and the rows of extra): (angles (k, 6) wrapped to
    (-pi, pi], residual (k,), sigma ratio (k,)), distinct, residual < 1e-9 * scale."""
    rng = np.random.default_rng(seed)
    starts = rng.uniform(-np.pi, np.pi, size=(n, 6))
    if extra is not None and len(extra):
        starts = np.concatenate([np.asarray(extra, float).reshape(-1, 6), starts])
    q, r, s = newton_min_norm(m, pose, starts, scale=scale)
    ok = r < 1e-9 * scale
    q, r, s = _wrap(q[ok]), r[ok], s[ok]
    keep = distinct_angles(q)
    return q[keep], r[keep], s[keep]


def _null_vector(m, pose, q):
    _, J = m.constraint_residual(pose[None], q[None])
    _, sv, Vt = np.linalg.svd(J[0])
    return Vt[-1], sv[-1] / max(sv[0], 1e-300)


def self_motion(m, pose, q0, h=0.05, samples=24, scale=1.0):
    """Samples (k, 6) with residuals (k,) of the curve of solutions of (3) through the singular solution q0,
    or None if a step along the null vector does not stay on a solution curve (q0 is an isolated, if
    singular, solution).  Pseudo-arclength continuation in both directions from q0, at most ``samples``
    points in all, stopping when the curve closes."""
    q0 = np.asarray(q0, float)
    v, _ = _null_vector(m, pose, q0)
    trial, r, _ = newton_min_norm(m, pose, (q0 + h * v)[None], scale=scale)
    if not (r[0] < 1e-9 * scale) or np.max(np.abs(_wrap(trial[0] - q0))) < 0.3 * h:
        return None
    pts, res = [q0.copy()], [float(newton_min_norm(m, pose, q0[None], scale=scale)[1][0])]
    for direction in (1.0, -1.0):
        q, t = q0.copy(), direction * v
        for _ in range(samples // 2):
            qn, rn, _ = newton_min_norm(m, pose, (q + h * t)[None], scale=scale)
            qn = qn[0]
            if not (rn[0] < 1e-9 * scale) or np.max(np.abs(_wrap(qn - q))) < 0.3 * h:
                break
            tn, _ = _null_vector(m, pose, qn)
            t = tn if np.dot(tn, qn - q) >= 0 else -tn
            if np.max(np.abs(_wrap(qn - q0))) < 0.5 * h and len(pts) > 2:
                break                                   # the loop closed
            q = qn
            pts.append(_wrap(q.copy()))
            res.append(float(rn[0]))
    order = np.arange(len(pts))
    return np.array(pts)[order], np.array(res)[order]


def analyse(m, pose, algebraic_real=None, n=256, seed=0, scale=1.0):
    """Multistart Newton on (3) and the self-motion test.  Returns a dict: isolated (angles, residual) of the
    real solutions found with a nonsingular Jacobian, singular ones, and curves: list of (samples, residuals)
    of the self-motions found (empty: the pose is not degenerate)."""
    q, r, s = multistart(m, pose, n, seed, algebraic_real, scale)
    curves = []
    on_curve = np.zeros(len(q), bool)
    for i in np.argsort(s):
        if s[i] >= SINGULAR or on_curve[i]:
            continue
        got = self_motion(m, pose, q[i], scale=scale)
        if got is None:
            continue
        pts, res = got
        curves.append((pts, res))
        # other starts that landed on the same curve are not reported separately
        for j in range(len(q)):
            if s[j] < SINGULAR and np.min(np.max(np.abs(_wrap(pts - q[j])), axis=1)) < 0.06:
                on_curve[j] = True
        if len(curves) >= 4:
            break
    iso = (s >= SINGULAR)
    return {"isolated": (q[iso], r[iso]), "singular": (q[~iso & ~on_curve], r[~iso & ~on_curve]),
            "curves": curves, "starts": n + (0 if algebraic_real is None else len(algebraic_real))}
