"""Figures of the truss (house style of runtime/plots.py)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..plots import plt, save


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
        for names, style in ((("A1", "B1", "C1"), "k-"), (("A4", "B4", "C4"), "k-"),
                             (("A2", "B2", "C2"), "r-"), (("A3", "B3", "C3"), "r-")):
            loop = np.array([pts[p] for p in names + names[:1]])
            ax.plot(*loop.T, style, lw=2)
        for a, b in links:
            seg = np.array([pts[a], pts[b]])
            ax.plot(*seg.T, color="tab:blue", lw=0.8)
        ax.set_title(f"#{i + 1}" + ("" if s.feasible else " (collapsed)"), fontsize=8)
        ax.set_xticks([]), ax.set_yticks([]), ax.set_zticks([])
    more = f" (first {n} of {len(res.real)})" if len(res.real) > n else ""
    fig.suptitle(f"{m.name}: {n} real configurations{more} (actuators red)", fontsize=10)
    return save(fig, path)
