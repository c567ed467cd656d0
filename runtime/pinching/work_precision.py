"""Work-precision study: error of the state at the end of a run against a tight reference, against wall time,
for every integration route of the pinching runtime (C RK4, C Dormand-Prince 5(4), C RODAS4 and RODAS5P with
the generated Jacobian, CasADi CVODES over the generated CasADi functions, CasADi's RK4).

    res = study("yoshida2010_pinching")      # dict: reference, points per route, goals
    plot(res, "out/yoshida2010_pinching_work_precision.png")

Timings are the integrator call alone, best of ``repeat`` (7) runs for every route but CasADi's RK4 (one): wall
time and, separately, the best CPU time of this thread over the same runs, all in this process, so ratios
between routes are meaningful on a loaded machine; the absolute numbers are not.  The runs go in rounds over
all points (one run of each, then the next round), so every point meets the same load.  What is timed:

  - C routes: the one call into the runtime C (``mg_pinching_rk4`` / ``_dopri`` / ``_rodas``) from the consistent
    initial state to 5 s, over the generated C functions (compiled with runtime/cflags.txt), sample rows written
    at every 0.01 s (the adaptive routes: at the first accepted step at or after each multiple); the initial
    Newton, the parameter vector and the cffi set-up are outside the timer.
  - CasADi CVODES: ``integ(x0=z0)``, the call of a ``casadi.integrator("cvodes")`` built beforehand (outside the
    timer) over the generated CasADi functions (``dynamics_terms`` loaded from its serialized .casadi file, the
    KKT solve as ``casadi.solve`` in an MX graph, the Jacobian by CasADi's AD), the same Baumgarte gains as the
    C Dormand-Prince and RODAS (the model's adaptive ones), outputs on the same 0.01 s grid; CVODES' defaults
    otherwise (BDF, Newton with CasADi's default direct linear solver on the AD Jacobian), max_num_steps 100000.
  - The matched-accuracy ratio compares RODAS5P at its default tolerances with the loosest CVODES tolerance of the
    sweep whose error at 5 s is within 1e-8 (GOAL_ERROR) of the reference.
The error is max |z(T) - z_ref(T)| over the state (q, s, u); the reference is Dormand-Prince at rtol 1e-12,
atol 1e-14, checked against a run at 1e-13 (its own error estimate is reported).
"""
from __future__ import annotations

import numpy as np

from ..loader import load
from . import cvodes
from .sim import simulate

GOAL_ERROR, GOAL_VIOLATION, GOAL_RATIO = 1e-8, 1e-9, 20.0

ROUTES = {   # route -> list of settings (full sweep); the quick sweep keeps the marked ones
    "C RK4": [dict(step=h) for h in (2e-3, 1e-3, 5e-4, 2.5e-4)],
    "C Dormand-Prince 5(4)": [dict(rtol=r, atol=r * 1e-3) for r in (1e-6, 1e-8, 1e-10)],
    "C RODAS4 (generated Jacobian)": [dict(rtol=r, atol=r * 1e-2) for r in (1e-4, 1e-5, 5e-6, 1e-6, 1e-7)],
    "C RODAS5P (generated Jacobian)": [dict(rtol=r, atol=r * 1e-2) for r in (3e-3, 3e-4, 3e-5, 3e-6, 3e-7)],
    # (atol = rtol / 100 everywhere: the defaults of runtime.pinching.sim)
    "CasADi CVODES": [dict(rtol=r, atol=r * 1e-2) for r in (1e-6, 3e-7, 1e-7, 1e-8, 1e-10)],
    "CasADi RK4": [dict()],
}
QUICK = {"C RK4": [dict(step=1e-3)], "C Dormand-Prince 5(4)": [dict(rtol=1e-8, atol=1e-11)],
         "C RODAS4 (generated Jacobian)": [dict(rtol=5e-6, atol=5e-8)],
         "C RODAS5P (generated Jacobian)": [dict(rtol=3e-4, atol=3e-6)],
         "CasADi CVODES": [dict(rtol=r, atol=r * 1e-2) for r in (1e-6, 3e-7, 1e-7, 1e-10)]}
HEADLINE = "C RODAS5P (generated Jacobian)"
DEFAULT_RODAS = dict(rtol=3e-4, atol=3e-6)   # = runtime.pinching.sim RODAS5_RTOL, RODAS5_ATOL


def _best(runs):
    """The run with the best wall time; the CPU time reported is the best CPU time of the same runs."""
    best = dict(min(runs, key=lambda r: r["seconds"]))
    best["cpu_seconds"] = min(r["cpu_seconds"] for r in runs)
    return best


def _c_run(m, method, duration, **kw):
    r = simulate(m, duration, method=method, raise_on_failure=False, **kw)
    return {"seconds": r.seconds, "cpu_seconds": r.cpu_seconds, "z": r.z[-1], "violation": float(r.max_violation),
            "steps": int(r.steps),
            "evaluations": int(r.evaluations), "status": r.status_text}


def _casadi_run(m, duration, method, **kw):
    r = cvodes.simulate(m, duration, method=method, **kw)
    return {"seconds": r.seconds, "cpu_seconds": r.cpu_seconds, "z": r.z[-1], "violation": float(np.max(r.violation)),
            "steps": None,
            "evaluations": None, "status": "ok"}


def study(model, duration: float = 5.0, quick: bool = False, repeat: int = 7, routes=None) -> dict:
    m = load(model) if isinstance(model, str) or not hasattr(model, "fnptr") else model
    ref = simulate(m, duration, method="dopri", rtol=1e-12, atol=1e-14)
    check = simulate(m, duration, method="dopri", rtol=1e-13, atol=1e-15)
    zref = ref.z[-1]
    table = QUICK if quick else ROUTES
    tasks = []   # (route, settings, run, repeats)
    for route, settings in table.items():
        if routes is not None and route not in routes:
            continue
        for kw in settings:
            if route == "CasADi RK4":
                tasks.append((route, kw, lambda kw=kw: _casadi_run(m, duration, "rk4"), 1))   # ~0.5 s a run
                continue
            if route == "CasADi CVODES":
                run = (lambda kw=kw: _casadi_run(m, duration, "cvodes", **kw))
            else:
                method = {"C RK4": "rk4", "C Dormand-Prince 5(4)": "dopri"}.get(route) or \
                    ("rodas5" if route.startswith("C RODAS5P") else "rodas")
                run = (lambda kw=kw, method=method: _c_run(m, method, duration, **kw))
            tasks.append((route, kw, run, repeat))
    # rounds over every point, so that each point's runs are spread over the whole study and meet the same load
    # as the others' (best of a burst of millisecond runs, against the best of CVODES' longer ones, was a
    # matter of when the burst fell: the headline ratio moved by +-40 % between bench runs)
    runs = [[] for _ in tasks]
    for k in range(max((t[3] for t in tasks), default=0)):
        for i, (_, _, run, n) in enumerate(tasks):
            if k < n:
                runs[i].append(run())
    points = {}
    for (route, kw, _, _), rs in zip(tasks, runs):
        r = _best(rs)
        err = float(np.max(np.abs(r.pop("z") - zref)))
        points.setdefault(route, []).append({"settings": kw, "error": err, **r})
    out = {"model": m.name, "duration": duration,
           "reference": {"method": "C Dormand-Prince 5(4), rtol 1e-12, atol 1e-14", "steps": int(ref.steps),
                         "difference_to_rtol_1e-13": float(np.max(np.abs(check.z[-1] - zref)))},
           "points": points}
    out["goals"] = goals(out)
    return out


def goals(res: dict) -> dict:
    """The issue's goals: RODAS5P at its default tolerances within GOAL_ERROR of the reference, constraint
    violation <= GOAL_VIOLATION, and <= 1/GOAL_RATIO of CVODES' integrator-call time, both against CVODES at its
    route default (rtol 1e-10) and against the fastest CVODES point that meets GOAL_ERROR (matched accuracy)."""
    pts = res["points"]
    ro = [p for p in pts.get(HEADLINE, []) if np.isclose(p["settings"]["rtol"], DEFAULT_RODAS["rtol"], rtol=1e-9, atol=0)]
    cv = pts.get("CasADi CVODES", [])
    if not ro or not cv:
        return {}
    ro = ro[0]
    # (atol=0: numpy's default atol 1e-8 took the rtol 1e-8 point for the 1e-10 one)
    cv_default = [p for p in cv if np.isclose(p["settings"]["rtol"], 1e-10, rtol=1e-9, atol=0)]
    cv_matched = [p for p in cv if p["error"] <= GOAL_ERROR]
    out = {"rodas_error": ro["error"], "rodas_max_violation": ro["violation"], "rodas_seconds": ro["seconds"],
           "rodas_cpu_seconds": ro["cpu_seconds"], "rodas_steps": ro["steps"]}
    if cv_default:
        out["cvodes_rtol_1e-10_seconds"] = cv_default[0]["seconds"]
        out["ratio_vs_cvodes_rtol_1e-10"] = cv_default[0]["seconds"] / ro["seconds"]
        out["cpu_ratio_vs_cvodes_rtol_1e-10"] = cv_default[0]["cpu_seconds"] / ro["cpu_seconds"]
    if cv_matched:
        best = max(cv_matched, key=lambda p: p["settings"]["rtol"])   # the loosest tolerance that meets the goal
        out["cvodes_matched_seconds"] = best["seconds"]
        out["cvodes_matched_rtol"] = best["settings"]["rtol"]
        out["ratio_vs_cvodes_matched"] = best["seconds"] / ro["seconds"]
        out["cpu_ratio_vs_cvodes_matched"] = best["cpu_seconds"] / ro["cpu_seconds"]
    out["met"] = bool(ro["error"] <= GOAL_ERROR and ro["violation"] <= GOAL_VIOLATION and
                      min(out.get("ratio_vs_cvodes_matched", 0.0), out.get("cpu_ratio_vs_cvodes_matched", 0.0))
                      >= GOAL_RATIO)
    return out


def plot(results: list[dict] | dict, path) -> object:
    from ..plots import plt, save
    results = [results] if isinstance(results, dict) else results
    fig, axes = plt.subplots(1, len(results), figsize=(6.2 * len(results), 5.2), squeeze=False)
    styles = {"C RK4": "s-", "C Dormand-Prince 5(4)": "^-", "C RODAS4 (generated Jacobian)": "o-",
              "C RODAS5P (generated Jacobian)": "*-",
              "CasADi CVODES": "D-", "CasADi RK4": "v"}
    for ax, res in zip(axes[0], results):
        for route, rows in res["points"].items():
            xs = [max(r["seconds"], 1e-6) * 1e3 for r in rows]
            ys = [max(r["error"], 1e-16) for r in rows]
            ax.loglog(xs, ys, styles.get(route, "o-"), label=route, ms=5)
        ax.axhline(GOAL_ERROR, color="k", ls=":", lw=1, label="goal: 1e-8")
        g = res.get("goals", {})
        if "cvodes_matched_seconds" in g:
            ax.axvline(g["cvodes_matched_seconds"] * 1e3 / GOAL_RATIO, color="grey", ls="--", lw=1,
                       label="1/20 of CVODES at matched accuracy")
        ax.set_xlabel("wall time of the integrator call [ms]")
        ax.set_ylabel(f"max |z({res['duration']:g} s) - z_ref|")
        ax.set_title(f"{res['model']}: work-precision, {res['duration']:g} s of blind grasping")
        ax.legend(loc="lower left")
    fig.tight_layout()
    return save(fig, path)


def summary_lines(res: dict) -> list[str]:
    lines = [f"{res['model']}: {res['duration']:g} s, reference {res['reference']['method']} "
             f"({res['reference']['steps']} steps; vs rtol 1e-13: {res['reference']['difference_to_rtol_1e-13']:.1e})",
             f"  {'route':32s} {'settings':26s} {'wall [ms]':>10s} {'CPU [ms]':>9s} {'error':>9s} {'max|phi|':>9s} "
             f"{'steps':>6s}"]
    for route, rows in res["points"].items():
        for r in rows:
            sets = ", ".join(f"{k} {v:g}" for k, v in r["settings"].items()) or "model step"
            lines.append(f"  {route:32s} {sets:26s} {r['seconds'] * 1e3:10.2f} {r.get('cpu_seconds', float('nan')) * 1e3:9.2f} {r['error']:9.1e} "
                         f"{r['violation']:9.1e} {'' if r['steps'] is None else r['steps']:>6}")
    g = res.get("goals") or {}
    if g:
        lines.append(f"  RODAS5P (rtol 3e-4): error {g['rodas_error']:.1e} (goal 1e-8), max|phi| "
                     f"{g['rodas_max_violation']:.1e} m (goal 1e-9), {g['rodas_seconds'] * 1e3:.2f} ms")
        if "ratio_vs_cvodes_rtol_1e-10" in g:
            lines.append(f"  CVODES rtol 1e-10: {g['cvodes_rtol_1e-10_seconds'] * 1e3:.1f} ms = "
                         f"{g['ratio_vs_cvodes_rtol_1e-10']:.1f}x RODAS5P (CPU time: "
                         f"{g['cpu_ratio_vs_cvodes_rtol_1e-10']:.1f}x)")
        if "ratio_vs_cvodes_matched" in g:
            lines.append(f"  CVODES at matched accuracy (rtol {g['cvodes_matched_rtol']:g}, error <= 1e-8): "
                         f"{g['cvodes_matched_seconds'] * 1e3:.1f} ms = {g['ratio_vs_cvodes_matched']:.1f}x RODAS5P "
                         f"(CPU time: {g['cpu_ratio_vs_cvodes_matched']:.1f}x; goal 20x): "
                         f"{'met' if g['met'] else 'NOT met'}")
    return lines
