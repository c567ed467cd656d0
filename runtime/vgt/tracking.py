"""Tracking a trajectory on one branch, and a report of which branches meet where it cannot continue.

The C tracker (runtime/c/vgt_track.c, mg_vgt_track) follows one assembly branch with a secant predictor,
which steps over near-singular stretches.  At a branch point proper (a fold: the branch meets another one
and both turn complex, the Jacobian of (3) singular) no real continuation exists on that side; there
``track_with_report`` stops and says which real solutions of the last good pose meet there: the branch
being tracked and the ones within ``meet`` rad of it, from the all-solutions solver, with the smallest
singular value of the Jacobian of (3) along the way.
"""
from __future__ import annotations

import numpy as np

from .solver import Native, Solver


def _dist(a, b):
    return float(np.max(np.abs((np.asarray(a) - np.asarray(b) + np.pi) % (2 * np.pi) - np.pi)))


def track_with_report(model, poses, angles_start, meet=0.2, solver: Solver | None = None):
    """Track the branch through angles_start along poses (n, 4, 4).  Returns a dict: angles (k, 6) and
    lengths (k, 6) of the steps done, ``completed`` (all n steps converged), and when it stopped:
    ``stopped_at`` (step index), ``status`` (mg_status code of that step), ``sigma_ratio`` (sigma_min /
    sigma_max of the Jacobian of (3) at the last good step), and ``meeting``: the real solutions of the last
    good pose within ``meet`` rad of the tracked one (angles, distance), the tracked branch first — the
    branches that meet at the branch point."""
    nat = Native(model)
    poses = np.asarray(poses, float).reshape(-1, 4, 4)
    q, L, status = nat.track(poses, angles_start)
    bad = np.flatnonzero(status != 0)
    if bad.size == 0:
        return {"completed": True, "angles": q, "lengths": L, "steps": len(poses)}
    k = int(bad[0])
    last_pose = poses[k - 1] if k > 0 else poses[0]
    last = q[k - 1] if k > 0 else np.asarray(angles_start, float)
    _, J = model.constraint_residual(last_pose, last)
    sv = np.linalg.svd(J, compute_uv=False)
    solver = solver or Solver(model)
    res = solver.solve(last_pose)
    near = sorted(((s.angles, _dist(s.angles, last)) for s in res.real if _dist(s.angles, last) < meet),
                  key=lambda t: t[1])
    return {"completed": False, "angles": q[:k], "lengths": L[:k], "steps": len(poses), "stopped_at": k,
            "status": int(status[k]), "sigma_ratio": float(sv[-1] / sv[0]), "last_angles": last,
            "meeting": [{"angles": a.tolist(), "distance": d} for a, d in near]}
