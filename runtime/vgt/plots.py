"""Figures of the truss (house style of runtime/plots.py)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..plots import plt, save


# fixed base and end-effector triangles, then the two actuated ones
TRIANGLES = (("A1", "B1", "C1"), ("A4", "B4", "C4"), ("A2", "B2", "C2"), ("A3", "B3", "C3"))


def _polyline(pieces) -> np.ndarray:
    """Point lists joined into one (n, 3) array with a NaN row between pieces (matplotlib breaks the line there)."""
    gap = np.full((1, 3), np.nan)
    return np.vstack([row for piece in pieces for row in (np.asarray(piece, float), gap)][:-1])


def draw(m, res, path: Path) -> Path:
    """One 3-D panel per real configuration: fixed triangles, actuated triangles (thick), links."""
    meta = m.metadata
    tri = {k: np.array(v) for k, v in meta["triangles"].items()}
    R, t = res.pose[:3, :3], res.pose[:3, 3]
    fixed = {"A1": tri["A1"], "B1": tri["B1"], "C1": tri["C1"],
             "A4": R @ tri["A4"] + t, "B4": R @ tri["B4"] + t, "C4": R @ tri["C4"] + t}
    links = [("A1", "A2"), ("C1", "A2"), ("A1", "B2"), ("B1", "B2"), ("B1", "C2"), ("C1", "C2"),
             *[tuple(p) for p in meta["loop"]],
             ("A3", "A4"), ("A3", "B4"), ("B3", "B4"), ("B3", "C4"), ("C3", "C4"), ("C3", "A4")]
    shown = res.real[:36]                # a degenerate pose can list up to 128
    n = len(shown)
    cols = min(n, 6)
    rows = -(-n // cols)
    fig = plt.figure(figsize=(2.6 * cols, 2.8 * rows))
    for i, s in enumerate(shown):
        pts = dict(fixed)
        pts.update(zip(("A2", "B2", "C2", "A3", "B3", "C3"), m.joint_positions(res.pose, s.angles)))
        ax = fig.add_subplot(rows, cols, i + 1, projection="3d")
        # one polyline per colour, pieces separated by NaN: 3 artists a panel instead of 22 (drawing is most of a
        # 28-configuration figure's cost)
        closed = [[pts[p] for p in names + names[:1]] for names in TRIANGLES]
        ax.plot(*_polyline(closed[:2]).T, "k-", lw=2)
        ax.plot(*_polyline(closed[2:]).T, "r-", lw=2)
        ax.plot(*_polyline([[pts[a], pts[b]] for a, b in links]).T, color="tab:blue", lw=0.8)
        ax.set_title(f"#{i + 1}" + ("" if s.feasible else " (collapsed)"), fontsize=8)
        ax.set_xticks([]), ax.set_yticks([]), ax.set_zticks([])
    more = f" (first {n} of {len(res.real)})" if len(res.real) > n else ""
    fig.suptitle(f"{m.name}: {n} real configurations{more} (actuators red)", fontsize=10)
    return save(fig, path)
