"""Figures of serial arms (house style of runtime/plots.py)."""
from __future__ import annotations

from pathlib import Path

from ..plots import plt, save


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


def alo_plots(out: Path, name: str, rows: list[dict], curves: dict, unit: str) -> list[Path]:
    """The paper's Fig. 2 (final error per trial) and Fig. 3a (convergence) analogues."""
    import numpy as np

    out.mkdir(parents=True, exist_ok=True)
    files = []
    fig, ax = plt.subplots(figsize=(7, 4))
    for r in rows:
        trials = np.arange(1, len(r["errors"]) + 1)
        ax.semilogy(trials, r["errors"], marker="o", ms=3, lw=1, label=r["name"])
    ax.set_xlabel("trial")
    ax.set_ylabel(f"final position error [{unit}]")
    ax.set_title(f"{name}: ALO final error per trial (cf. Toz 2017 Fig. 2)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    files.append(save(fig, out / f"{name}_alo_fig2_final_error.png"))

    first = rows[0]["name"]
    c = curves[first]
    best = int(np.argmin(c[:, -1]))
    iterations = np.arange(1, c.shape[1] + 1)
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.fill_between(iterations, np.percentile(c, 10, axis=0), np.percentile(c, 90, axis=0), alpha=0.25,
                    label="10-90 % of runs")
    ax.semilogy(iterations, np.median(c, axis=0), lw=1, label="median run")
    ax.semilogy(iterations, c[best], lw=2, label=f"best run ({c[best, -1]:.2e} {unit})")
    ax.set_xlabel("iteration")
    ax.set_ylabel(f"best position error [{unit}]")
    ax.set_title(f"{name}: ALO convergence on {first} (cf. Toz 2017 Fig. 3a)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    files.append(save(fig, out / f"{name}_alo_fig3a_convergence.png"))
    return files
