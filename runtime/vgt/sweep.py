"""Sweep studies of the truss (``mechgen sweep MODEL --study NAME``; engine in runtime/sweep).

``workspace``: every inverse-kinematics solution (runtime/vgt/solver.py) at each pose of a grid of top-frame
poses  T = [Rz(rz) Ry(ry) Rx(rx), (x, y, z)]  (lengths in the model's units, angles in rad), recording how
many of the 128 solutions are real, how many of those are feasible (no actuator of zero length) and the
largest residual, and whether the pose is degenerate (a self-motion: a continuum of real solutions, of which
the solver returns a sample; such poses are counted apart from the histograms).
"""
from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from ..sweep.grid import Grid
from ..sweep.registry import Study

_SOLVERS: dict = {}
POSE_AXES = ("x", "y", "z", "rx", "ry", "rz")


def _solver(model_ref: str):
    s = _SOLVERS.get(model_ref)
    if s is None:
        from .solver import Solver
        s = _SOLVERS[model_ref] = Solver(model_ref)
    return s


def pose(x, y, z, rx, ry, rz) -> np.ndarray:
    """The 4x4 pose [Rz(rz) Ry(ry) Rx(rx), (x, y, z)]."""
    cx, sx, cy, sy, cz, sz = np.cos(rx), np.sin(rx), np.cos(ry), np.sin(ry), np.cos(rz), np.sin(rz)
    R = (np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]]) @ np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
         @ np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]]))
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, (x, y, z)
    return T


def workspace(model_ref: str, plan: dict, start: int, stop: int) -> dict:
    from .solver import PoseWarning
    pts = Grid.from_json(plan["grid"]).points(start, stop)
    solver = _solver(model_ref)
    n = stop - start
    counts = {k: np.zeros(n, np.int32) for k in ("complex_count", "distinct", "real", "feasible", "collapsed")}
    residual = np.zeros(n)
    degenerate = np.zeros(n, bool)
    has_degenerate = True
    errors = [""] * n
    for i in range(n):
        T = pose(*(pts[a][i] for a in POSE_AXES))
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", PoseWarning)
                res = solver.solve(T)
        except Exception as e:      # recorded per pose and counted in the summary, never dropped silently
            errors[i] = f"{type(e).__name__}: {e}"[:300]
            continue
        real = res.real
        # complex_count: solutions of the eliminant with multiplicity; undefined (-1) at a degenerate pose
        counts["complex_count"][i] = -1 if res.complex_count is None else res.complex_count
        counts["distinct"][i] = len(res.solutions)
        counts["real"][i] = len(real)
        counts["feasible"][i] = sum(bool(s.feasible) for s in real)
        counts["collapsed"][i] = len(real) - counts["feasible"][i]
        residual[i] = max((s.residual for s in real), default=0.0)
        flag = getattr(res, "degenerate", None)
        if flag is None:
            has_degenerate = False
        else:
            degenerate[i] = bool(flag)
    cols = {a: pts[a].astype(float) for a in POSE_AXES}
    cols.update(counts)
    cols["max_residual"] = residual
    if has_degenerate:
        cols["degenerate"] = degenerate
    cols["error"] = errors
    return cols


def _histogram(values) -> dict:
    v, c = np.unique(np.asarray(values), return_counts=True)
    return {str(int(a)): int(b) for a, b in zip(v, c)}


def summarise_workspace(table, plan: dict) -> dict:
    feasible = table.column("feasible").to_numpy()
    errors = [e for e in table.column("error").to_pylist() if e]
    ok = np.array([not e for e in table.column("error").to_pylist()])
    degenerate = (table.column("degenerate").to_numpy() if "degenerate" in table.column_names
                  else np.zeros(table.num_rows, bool))
    generic = ok & ~degenerate          # at a degenerate pose the real solutions are a sample of a continuum
    out = {"poses": table.num_rows, "solved": int(ok.sum()), "errors": len(errors),
           "first_errors": errors[:3],
           "histogram": _histogram(feasible[generic]),
           "real_histogram": _histogram(table.column("real").to_numpy()[generic]),
           "reachable_poses": int(((feasible > 0) & ok).sum()),
           "reachable_fraction": float(((feasible > 0) & ok).sum() / max(int(ok.sum()), 1)),
           "max_feasible": int(feasible[ok].max()) if ok.any() else 0,
           "poses_with_collapsed_solutions": int(((table.column("collapsed").to_numpy() > 0) & ok).sum()),
           "max_residual": float(table.column("max_residual").to_numpy()[ok].max()) if ok.any() else 0.0,
           "distinct_above_128": int((table.column("distinct").to_numpy()[ok] > 128).sum())}
    if "degenerate" in table.column_names:
        out["degenerate_poses"] = int((degenerate & ok).sum())
        out["degenerate_note"] = ("degenerate poses (a self-motion: a continuum of real solutions) are left out of "
                                  "the histograms; their real solutions are a sample along the self-motion")
    else:
        out["degenerate_poses"] = None
        out["degenerate_note"] = ("this solver does not tell degenerate (self-motion) poses apart: there the counts "
                                  "are not reliable; distinct_above_128 counts poses where it found more distinct "
                                  "solutions than the Bezout bound, a sign of one")
    return out


def plot_workspace(table, plan: dict, out: Path, stem: str) -> list:
    """Feasible-solution counts over the two grid axes with the most points (others: the first value)."""
    from ..plots import plt, save
    grid = Grid.from_json(plan["grid"])
    shape = grid.shape
    names = [a.name for a in grid.axes]
    feasible = table.column("feasible").to_numpy().reshape(shape)
    paths = []
    fig, ax = plt.subplots(figsize=(5.5, 3.6))
    h = _histogram(feasible.ravel())
    ax.bar([int(k) for k in h], list(h.values()), color="tab:blue")
    ax.set_xlabel("real feasible solutions"), ax.set_ylabel("poses")
    ax.set_title(f"{plan['model']}: {stem}, {feasible.size} poses")
    paths.append(save(fig, out / f"{stem}_histogram.png"))
    big = sorted(range(len(shape)), key=lambda i: -shape[i])[:2]
    if len(big) == 2 and shape[big[0]] > 1 and shape[big[1]] > 1:
        i, j = sorted(big)
        sl = tuple(slice(None) if k in (i, j) else 0 for k in range(len(shape)))
        img = feasible[sl]
        ai, aj = grid.axes[i].values, grid.axes[j].values
        fig, ax = plt.subplots(figsize=(5.5, 4.5))
        m = ax.pcolormesh(aj, ai, img, shading="nearest", cmap="viridis")
        fig.colorbar(m, ax=ax, label="real feasible solutions")
        unit = lambda a: "rad" if a.startswith("r") else "model length"  # noqa: E731
        ax.set_xlabel(f"{names[j]} [{unit(names[j])}]"), ax.set_ylabel(f"{names[i]} [{unit(names[i])}]")
        fixed = ", ".join(f"{names[k]} = {grid.axes[k].values[0]:g}" for k in range(len(shape)) if k not in (i, j))
        ax.set_title(f"{plan['model']}: feasible solutions" + (f" ({fixed})" if fixed else ""))
        ax.grid(False)
        paths.append(save(fig, out / f"{stem}_map.png"))
    return paths


STUDIES = {
    "workspace": Study(
        kind="vgt", type="workspace", doc="real feasible solution counts over a grid of top-frame poses",
        sampling="grid", evaluate=workspace, summarise=summarise_workspace, plot=plot_workspace, chunk=64,
        unit="poses", axes={a: (0.0,) for a in POSE_AXES}),
}
