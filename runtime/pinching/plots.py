"""Figures of a pinching run (matplotlib, Agg): the paper's Fig. 6 and time histories."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..plots import plt, save

MM = 1e3


def _pose(m, q, s, ax, title):
    meta = m.metadata
    n1 = meta["finger_dofs"][0]
    joints, contacts, normals, _ = m.geometry(q, s)
    x, y, th = q[-3:]
    c, sn = np.cos(th), np.sin(th)
    outline = np.array(meta["object"]["outline"])
    world = np.column_stack([x + c * outline[:, 0] + sn * outline[:, 1], y - sn * outline[:, 0] + c * outline[:, 1]])
    ax.fill(*(MM * np.vstack([world, world[:1]])).T, color="#f4d58d", ec="#8a6d1d", lw=1.5, label="object")
    ax.plot(MM * x, MM * y, "+", color="#8a6d1d", ms=10, mew=2)
    ax.annotate("", xy=MM * (np.array([x, y]) + 0.012 * np.array([c, -sn])), xytext=(MM * x, MM * y),
                arrowprops=dict(arrowstyle="->", color="#8a6d1d", lw=1.5))
    for i, (pts, colour) in enumerate([(joints[:n1 + 1], "#1f5fa8"), (joints[n1 + 1:], "#b8322a")]):
        ax.plot(*(MM * pts).T, "-o", color=colour, lw=5, ms=6, solid_capstyle="round",
                label=f"finger {i + 1} ({len(pts) - 1} links)")
        ax.plot(*(MM * pts[0]), "s", color="k", ms=9)
        r = meta["tip_radius"][i]
        ax.add_patch(__import__("matplotlib.patches", fromlist=["Circle"]).Circle(
            MM * pts[-1], MM * r, fc=colour, alpha=0.35, ec=colour, lw=1.5))
        ax.plot(*(MM * contacts[i]), "*", color="k", ms=11, zorder=5)
    tips = np.array([joints[n1], joints[-1]])
    ax.plot(*(MM * tips).T, ":", color="grey", lw=1, label="line O01-O02 (opposing force)")
    ax.plot([], [], "*", color="k", ms=9, label="contact points")
    ax.set_title(title)
    ax.set_aspect("equal")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm] (downwards, as in the paper)")
    ax.grid(alpha=0.3)


def write_plots(m, res, out: Path) -> list[Path]:
    """Four PNG files in ``out``; returns their paths."""
    out.mkdir(parents=True, exist_ok=True)
    meta = m.metadata
    name = m.name
    nq = len(meta["coordinates"])
    n1 = meta["finger_dofs"][0]
    t, z, lam = res.t, res.z, res.multipliers
    paths = []

    fig, axes = plt.subplots(1, 2, figsize=(12, 5.6), sharex=True, sharey=True)
    _pose(m, z[0, :nq], z[0, nq:nq + 2], axes[0], "(a) initial pose, t = 0 s")
    _pose(m, z[-1, :nq], z[-1, nq:nq + 2], axes[1], f"(b) after {t[-1]:.3g} s")
    axes[0].invert_yaxis()
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=5, fontsize=9)
    fig.suptitle(f"{name}: two fingers pinching the object (cf. the paper's Fig. 6)")
    fig.tight_layout(rect=(0, 0.06, 1, 1))
    paths.append(out / f"{name}_poses.png")
    save(fig, paths[-1])

    names = meta["coordinates"]
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(10, 7.5), sharex=True)
    for k in range(nq - 3):
        a1.plot(t, z[:, nq + 2 + k], label=f"d{names[k]}/dt")
    a1.set_ylabel("joint velocity [rad/s]")
    a1.set_title("Joint velocities (fingers)")
    a1.legend(ncol=5, fontsize=8)
    a1.grid(alpha=0.3)
    speed = np.abs(z[1:, nq + 2:])      # t = 0 (at rest) left out of the log plot
    ts = t[1:]
    a2.semilogy(ts, speed[:, :nq - 3].max(axis=1), label="max |joint velocity| [rad/s]")
    a2.semilogy(ts, speed[:, nq - 3:nq - 1].max(axis=1), label="max |object dx/dt, dy/dt| [m/s]")
    a2.semilogy(ts, speed[:, nq - 1], label="|dtheta/dt| [rad/s]")
    a2.set_ylim(bottom=max(speed.min(), 1e-16) / 3)
    a2.set_title("All velocities decay to zero (log scale)")
    a2.set_xlabel("time [s]")
    a2.legend(fontsize=8)
    a2.grid(alpha=0.3, which="both")
    fig.tight_layout()
    paths.append(out / f"{name}_velocities.png")
    save(fig, paths[-1])

    fig, (a1, a2) = plt.subplots(2, 1, figsize=(10, 7), sharex=True)
    a1.plot(t, lam[:, 0], label="f1 (finger 1 normal force)")
    a1.plot(t, lam[:, 1], "--", label="f2 (finger 2 normal force)")
    a1.set_ylabel("normal force [N]")
    a1.set_title("Lagrange multipliers converge to constants: normal forces f_i")
    a1.legend()
    a1.grid(alpha=0.3)
    a2.plot(t, lam[:, 2], label="lambda1 (finger 1 tangential force)")
    a2.plot(t, lam[:, 3], "--", label="lambda2 (finger 2 tangential force)")
    a2.set_ylabel("tangential force [N]")
    a2.set_xlabel("time [s]")
    a2.set_title("rolling-constraint forces lambda_i")
    a2.legend()
    a2.grid(alpha=0.3)
    fig.tight_layout()
    paths.append(out / f"{name}_multipliers.png")
    save(fig, paths[-1])

    fig, axes = plt.subplots(2, 2, figsize=(11, 7), sharex=True)
    axes[0, 0].plot(t, MM * z[:, nq], label="s1")
    axes[0, 0].plot(t, MM * z[:, nq + 1], "--", label="s2")
    axes[0, 0].set_ylabel("arclength [mm]")
    axes[0, 0].set_title("contact positions s_i along the contours")
    axes[0, 0].legend()
    axes[0, 1].plot(t, np.degrees(z[:, nq - 1]), color="C2")
    axes[0, 1].set_ylabel("theta [deg]")
    axes[0, 1].set_title("object angle theta")
    e = res.kinetic + res.potential
    axes[1, 0].semilogy(t, np.maximum(1e3 * (e - e.min()), 1e-15), color="C3",
                        label=f"kinetic + controller potential, above its final {1e3 * e.min():.3f} mJ")
    axes[1, 0].semilogy(t, np.maximum(1e3 * res.kinetic, 1e-15), color="C4", label="kinetic")
    axes[1, 0].set_ylabel("energy [mJ] (log)")
    axes[1, 0].set_xlabel("time [s]")
    axes[1, 0].set_title("closed-loop energy never rises")
    axes[1, 0].legend(fontsize=8)
    axes[1, 1].semilogy(t, np.maximum(res.violation, 1e-18), color="C5")
    axes[1, 1].set_ylabel("max |constraint residual| [m]")
    axes[1, 1].set_xlabel("time [s]")
    axes[1, 1].set_title("constraint violation (contact, rolling, tangency)")
    for a in axes.ravel():
        a.grid(alpha=0.3)
    fig.suptitle(f"{name}: arclength parameters, object angle, energy, constraints")
    fig.tight_layout()
    paths.append(out / f"{name}_states.png")
    save(fig, paths[-1])
    return paths
