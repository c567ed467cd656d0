"""Sweep studies of serial arms (``mechgen sweep MODEL --study NAME``; engine in runtime/sweep), on the
all-solutions inverse kinematics of runtime/serial/ik_all.py.

``solution_counts``: n random poses, each the FK of a joint vector drawn uniformly within the joint limits
(counter-based random numbers: ``runtime.sweep.grid.uniform``); per pose the number of real IK solutions, how
many are within the limits, whether the generating joint vector is among them (a completeness check) and the
largest FK residuals.  Summary: ``histogram`` (real-solution count -> poses).

``reachability``: a grid of tool positions (axes x, y, z, model length units) x orientations (axis
``orientation``: indices into a fixed set of ``options.orientations`` tool z-axis directions spread evenly
over the sphere, Fibonacci lattice); per pose the number of solutions within the limits and the best
manipulability |det J| (6x6 geometric Jacobian) among them.  Summary and plot: the dexterity of each position
(the fraction of the orientations reachable within the limits).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..sweep.grid import Grid, uniform
from ..sweep.registry import Study

_CACHE: dict = {}


def _model(model_ref: str):
    """The loaded model and its all-solutions solver (once per worker process)."""
    from ..loader import load
    from .ik_all import AllSolver
    if model_ref not in _CACHE:
        m = load(model_ref)
        _CACHE[model_ref] = (m, AllSolver(m))
    return _CACHE[model_ref]


def _solve(ik, T: np.ndarray) -> list:
    """Every solution of each pose of T (N, 4, 4), looped in C (runtime/c/serial_ik_all.c)."""
    results, _ = ik.solve_batch(T)
    return results


def _wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


def _limits(m):
    lim = np.array(m.metadata["limits"], float)
    return lim[:, 0], lim[:, 1]


def fibonacci_directions(k: int) -> np.ndarray:
    """k unit vectors spread evenly over the sphere (Fibonacci lattice), deterministic."""
    i = np.arange(k) + 0.5
    z = 1 - 2 * i / k
    phi = np.pi * (3 - np.sqrt(5)) * i
    r = np.sqrt(1 - z * z)
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


def orientation(k: int, count: int) -> np.ndarray:
    """Rotation whose z axis is the k-th of ``count`` Fibonacci directions (x axis: the first of world x, y
    not parallel to it, made orthogonal)."""
    z = fibonacci_directions(count)[k]
    ref = np.array([1.0, 0, 0]) if abs(z[0]) < 0.9 else np.array([0, 1.0, 0])
    x = ref - z * (ref @ z)
    x /= np.linalg.norm(x)
    return np.stack([x, np.cross(z, x), z], axis=1)


def _manipulability(m, Q: np.ndarray) -> np.ndarray:
    if len(Q) == 0:
        return np.zeros(0)
    J = m.jacobian_geometric(Q)
    return np.abs(np.linalg.det(J)) if J.shape[-2] == J.shape[-1] else np.sqrt(
        np.abs(np.linalg.det(J @ np.swapaxes(J, -1, -2))))


def solution_counts(model_ref: str, plan: dict, start: int, stop: int) -> dict:
    m, ik = _model(model_ref)
    lo, hi = _limits(m)
    n_j = len(lo)
    Q = lo + (hi - lo) * uniform(plan["seed"], start, stop, n_j)
    T = m.fk_pose(Q)
    sols = _solve(ik, T)
    n = stop - start
    cols = {f"q{j + 1}": Q[:, j].copy() for j in range(n_j)}
    count, within, found = np.zeros(n, np.int32), np.zeros(n, np.int32), np.zeros(n, bool)
    perr, oerr = np.zeros(n), np.zeros(n)
    for i, r in enumerate(sols):
        count[i], within[i] = r.count, int(np.sum(r.within_limits))
        if r.count:
            d = np.max(np.abs(_wrap(r.q - Q[i])), axis=1)
            found[i] = bool(d.min() < 1e-6)
            perr[i], oerr[i] = float(np.max(r.position_error)), float(np.max(r.orientation_error))
    cols.update(count=count, within_limits=within, generator_found=found, max_position_error=perr,
                max_orientation_error=oerr, status=np.array([r.status for r in sols], np.int32),
                flags=[",".join(r.flags) for r in sols])
    return cols


def _histogram(values) -> dict:
    v, c = np.unique(np.asarray(values), return_counts=True)
    return {str(int(a)): int(b) for a, b in zip(v, c)}


def summarise_counts(table, plan: dict) -> dict:
    count = table.column("count").to_numpy()
    found = table.column("generator_found").to_numpy()
    flags = [f for f in table.column("flags").to_pylist() if f]
    return {"poses": table.num_rows, "histogram": _histogram(count),
            "flagged_poses": len(flags), "flags": {f: flags.count(f) for f in sorted(set(flags))},
            "within_limits_histogram": _histogram(table.column("within_limits").to_numpy()),
            "mean_count": float(count.mean()), "max_count": int(count.max()),
            "generator_found": int(found.sum()), "generator_missed": int((~found).sum()),
            "max_position_error": float(table.column("max_position_error").to_numpy().max()),
            "max_orientation_error": float(table.column("max_orientation_error").to_numpy().max())}


def plot_counts(table, plan: dict, out: Path, stem: str) -> list:
    from ..plots import plt, save
    h = _histogram(table.column("count").to_numpy())
    fig, ax = plt.subplots(figsize=(6, 3.8))
    ks = [int(k) for k in h]
    ax.bar(ks, [100 * v / table.num_rows for v in h.values()], color="tab:blue")
    ax.set_xticks(ks)
    ax.set_xlabel("real inverse-kinematics solutions"), ax.set_ylabel("poses [%]")
    ax.set_title(f"{plan['model']}: {table.num_rows} random poses (joints uniform within limits)")
    return [save(fig, out / f"{stem}_histogram.png")]


def reachability(model_ref: str, plan: dict, start: int, stop: int) -> dict:
    m, ik = _model(model_ref)
    k_total = plan["options"]["orientations"]
    pts = Grid.from_json(plan["grid"]).points(start, stop)
    n = stop - start
    T = np.repeat(np.eye(4)[None], n, axis=0)
    for i in range(n):
        T[i, :3, :3] = orientation(int(pts["orientation"][i]), k_total)
        T[i, :3, 3] = (pts["x"][i], pts["y"][i], pts["z"][i])
    sols = _solve(ik, T)
    count, within, best = np.zeros(n, np.int32), np.zeros(n, np.int32), np.zeros(n)
    for i, r in enumerate(sols):
        count[i] = r.count
        ok = np.asarray(r.within_limits, bool)
        within[i] = int(ok.sum())
        if ok.any():
            best[i] = float(_manipulability(m, r.q[ok]).max())
    return {"x": pts["x"].astype(float), "y": pts["y"].astype(float), "z": pts["z"].astype(float),
            "orientation": pts["orientation"].astype(np.int32), "count": count, "within_limits": within,
            "best_manipulability": best, "flags": [",".join(r.flags) for r in sols]}


def _dexterity(table, plan):
    grid = Grid.from_json(plan["grid"])
    shape = grid.shape
    ok = (table.column("within_limits").to_numpy() > 0).reshape(shape)
    return grid, ok.mean(axis=3)             # axes x, y, z, orientation


def summarise_reach(table, plan: dict) -> dict:
    grid, dex = _dexterity(table, plan)
    w = table.column("best_manipulability").to_numpy()
    return {"poses": table.num_rows, "positions": int(dex.size), "orientations": grid.shape[3],
            "reachable_positions": int((dex > 0).sum()), "fully_dexterous_positions": int((dex == 1).sum()),
            "mean_dexterity": float(dex.mean()),
            "histogram": _histogram(table.column("count").to_numpy()),
            "within_limits_histogram": _histogram(table.column("within_limits").to_numpy()),
            "best_manipulability_max": float(w.max())}


def plot_reach(table, plan: dict, out: Path, stem: str) -> list:
    from ..plots import plt, save
    grid, dex = _dexterity(table, plan)
    shape = dex.shape
    big = sorted(sorted(range(3), key=lambda i: -shape[i])[:2])
    if shape[big[0]] < 2 or shape[big[1]] < 2:
        return []
    sl = tuple(slice(None) if k in big else 0 for k in range(3))
    ai, aj = grid.axes[big[0]], grid.axes[big[1]]
    fig, ax = plt.subplots(figsize=(5.5, 4.5))
    mesh = ax.pcolormesh(aj.values, ai.values, dex[sl], shading="nearest", cmap="viridis", vmin=0, vmax=1)
    fig.colorbar(mesh, ax=ax, label=f"dexterity (fraction of {grid.shape[3]} orientations within limits)")
    ax.set_xlabel(f"{aj.name} [model length]"), ax.set_ylabel(f"{ai.name} [model length]"), ax.grid(False)
    other = [k for k in range(3) if k not in big][0]
    ax.set_title(f"{plan['model']}: dexterity ({grid.axes[other].name} = {grid.axes[other].values[0]:g})")
    return [save(fig, out / f"{stem}_dexterity.png")]


def check_reach(plan: dict) -> None:
    k = plan["options"]["orientations"]
    if not 1 <= k <= 10000:
        raise ValueError(f"options.orientations must be in [1, 10000], got {k}")
    o = {a["name"]: a["values"] for a in plan["grid"]}["orientation"]
    if not all(float(v).is_integer() and 0 <= v < k for v in o):
        raise ValueError(f"orientation: indices 0 .. {k - 1} (options.orientations = {k}), got {o}")


STUDIES = {
    "solution_counts": Study(
        kind="serial", type="solution_counts", doc="distribution of real IK solution counts over random poses",
        sampling="random", evaluate=solution_counts, summarise=summarise_counts, plot=plot_counts, chunk=10000,
        unit="poses", n=100000),
    "reachability": Study(
        kind="serial", type="reachability", doc="reachability and dexterity over positions x orientations",
        sampling="grid", evaluate=reachability, summarise=summarise_reach, plot=plot_reach, chunk=10000,
        unit="poses", axes={"x": (0.0,), "y": (0.0,), "z": (0.0,), "orientation": (0.0,)},
        options={"orientations": 24}, check=check_reach),
}
