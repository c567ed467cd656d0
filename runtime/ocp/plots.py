"""Figures of the OCP studies (house style of runtime/plots.py): the OCP's knots and the re-simulation overlaid."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..plots import plt, save


def write(m, study: dict, r: dict, out: Path) -> list[Path]:
    stem = out / f"ocp_{m.name}_{study['name']}"
    if r["type"] == "via_points":
        return [_joints(m, r, Path(f"{stem}_joints.png")), _path(m, study, r, Path(f"{stem}_path.png"))]
    return [_pinching(m, r, Path(f"{stem}.png"))]


def _joints(m, r, path):
    tr, rs = r["trajectory"], r["resimulation"]
    t, q, tau = np.array(tr["t"]), np.array(tr["q"]), np.array(tr["tau"])
    ts, qs = np.array(rs["t"]), np.array(rs["q"])
    n = q.shape[1]
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 7), sharex=True)
    for i in range(n):
        c = f"C{i}"
        a1.plot(t, q[:, i], "o", color=c, ms=3)
        a1.plot(ts, qs[:, i], "-", color=c, lw=1, label=f"q{i + 1}")
        a2.plot(t, tau[:, i], "-o", color=c, ms=3, lw=1, label=f"tau{i + 1}")
    for b in np.cumsum([0.0] + r["durations"]):
        a1.axvline(b, color="0.6", lw=0.6)
        a2.axvline(b, color="0.6", lw=0.6)
    a1.set_ylabel("joint angle [rad]")
    a1.set_title(f"{m.name} / {r['study']}: OCP knots (dots) and C re-simulation (lines)")
    a1.legend(ncol=n, loc="upper left")
    a2.set_ylabel("torque [N m]")
    a2.set_xlabel("t [s] (grey: targets)")
    a2.legend(ncol=n, loc="upper left")
    return save(fig, path)


def _path(m, study, r, path):
    ocp = np.array(r["trajectory"]["tool_position"])
    sim = np.array(r["resimulation"]["tool_position"])
    P = np.array(study["targets_xyz"])
    fig = plt.figure(figsize=(6.5, 6))
    ax = fig.add_subplot(projection="3d")
    ax.plot(*sim.T, "-", color="tab:blue", lw=1.5, label="re-simulation (C, RK4)")
    ax.plot(*ocp.T, "o", color="tab:orange", ms=3, label="OCP knots")
    ax.scatter(*P.T, color="tab:red", s=40, label="targets")
    for name, p in zip(study["targets"], P):
        ax.text(*p, f" {name}")
    unit = m.manifest["units"].get("length", "")
    ax.set_xlabel(f"x [{unit}]"), ax.set_ylabel(f"y [{unit}]"), ax.set_zlabel(f"z [{unit}]")
    ax.set_title(f"tool path through the targets, {r['total_time']:.2f} s")
    ax.legend(loc="upper left")
    return save(fig, path)


def _pinching(m, r, path):
    tr, rs = r["trajectory"], r["resimulation"]
    t, th = np.array(tr["t"]), np.array(tr["theta"])
    f = np.array(tr["forces"])
    ts, ths, fs = np.array(rs["t"]), np.array(rs["theta"]), np.array(rs["forces"])
    mu, fmin = r["friction_coefficient"], r["f_min"]
    fig, (a1, a2, a3) = plt.subplots(3, 1, figsize=(8, 9), sharex=True)
    a1.plot(t, th, "o", ms=3, color="tab:orange", label="OCP")
    a1.plot(ts, ths, "-", color="tab:blue", label="re-simulation")
    a1.axhline(r["target"], color="tab:red", lw=0.8, ls="--", label="target")
    a1.set_ylabel("object angle theta [rad]")
    a1.legend()
    for i, c in enumerate(("C0", "C1")):
        a2.plot(t, f[:, i], "o", ms=3, color=c)
        a2.plot(ts, fs[:, i], "-", color=c, label=f"f{i + 1}")
        a3.plot(t, f[:, 2 + i], "o", ms=3, color=c)
        a3.plot(ts, fs[:, 2 + i], "-", color=c, label=f"lambda{i + 1}")
        a3.plot(ts, mu * fs[:, i], ":", color=c, lw=0.8)
        a3.plot(ts, -mu * fs[:, i], ":", color=c, lw=0.8)
    a2.axhline(fmin, color="tab:red", lw=0.8, ls="--", label="f_min")
    a2.set_ylabel("normal force [N]")
    a2.legend()
    a3.set_ylabel("tangential force [N] (dotted: cone)")
    a3.set_xlabel("t [s]")
    a3.legend()
    a1.set_title(f"{m.name} / {r['study']}: OCP (dots) and C re-simulation (lines)")
    return save(fig, path)
