"""Shared plotting set-up: a non-interactive backend and one house style for every study's figures."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

plt.rcParams.update({"figure.dpi": 110, "axes.grid": True, "grid.alpha": 0.3, "axes.titlesize": 11,
                     "legend.fontsize": 8, "savefig.bbox": "tight"})


def save(fig, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path


def serial_chain(model, q, path, title=None) -> Path:
    """The arm at q: joint frame origins joined by links, z axes as arrows, in the base frame."""
    import numpy as np
    n = model.metadata["n_joints"]
    T = np.eye(4)
    origins, zs = [T[:3, 3].copy()], []
    for i in range(n):
        T = T @ getattr(model, f"link_transform_{i + 1}")(q[i])
        origins.append(T[:3, 3].copy())
        zs.append(T[:3, 2].copy())
    tip = model.fk_pose(q)
    origins.append(tip[:3, 3])
    P = np.array(origins)
    fig = plt.figure(figsize=(6, 6))
    ax = fig.add_subplot(projection="3d")
    ax.plot(P[:, 0], P[:, 1], P[:, 2], "-o", color="tab:blue", lw=3, ms=5, label="links / joint frames")
    span = np.ptp(P, axis=0).max() or 1.0
    for o, z in zip(P[1:-1], zs):
        ax.quiver(*o, *(0.15 * span * z), color="tab:orange", lw=1)
    ax.scatter(*tip[:3, 3], color="tab:red", s=40, label="tool")
    unit = model.manifest["units"].get("length", "")
    ax.set_xlabel(f"x [{unit}]"), ax.set_ylabel(f"y [{unit}]"), ax.set_zlabel(f"z [{unit}]")
    c, r = (P.max(axis=0) + P.min(axis=0)) / 2, span * 0.55
    ax.set_xlim(c[0] - r, c[0] + r), ax.set_ylim(c[1] - r, c[1] + r), ax.set_zlim(c[2] - r, c[2] + r)
    ax.set_title(title or f"{model.name} at q = {np.round(q, 3).tolist()} (orange: joint axes)")
    ax.legend(loc="upper left")
    return save(fig, path)
