"""``mechgen ocp MODEL [--study NAME] [--knots N] [--json]``: an optimal-control study declared in the model.

Exit 0 when IPOPT converged and the re-simulation of the optimal controls holds; 1 when the study ran but did
not succeed (IPOPT failed, or the answer does not hold when re-simulated); 2 for bad input.
"""
from __future__ import annotations

from pathlib import Path


def add_parser(sub):
    p = sub.add_parser("ocp", help="optimal-control study declared in the model's [[ocp]] tables",
                       description=__doc__)
    p.add_argument("model", help="model name (models/<name>.toml) or path")
    p.add_argument("--study", help="which [[ocp]] study (default: the model's first)")
    p.add_argument("--knots", type=int, help="collocation intervals (per segment for via_points)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--out", default="out", help="folder for the plots (default: out)")
    p.add_argument("--no-plots", action="store_true", help="do not write plots")
    return p


def run(args) -> int:
    from ..cli import UsageError, emit_json
    from ..ocp import StudyFailed, run as run_study

    if args.knots is not None and not 2 <= args.knots <= 400:
        raise UsageError(f"--knots: expected an integer in 2..400, got {args.knots}")
    try:
        result, m, study = run_study(args.model, args.study, args.knots)
    except Exception as e:   # a study declaration the model file gets wrong: one located line, exit 2
        if type(e).__name__ != "ModelError":
            raise
        raise UsageError(str(e)) from None
    except StudyFailed as e:
        result = {"study": args.study, "model": args.model, "status": "failed", "success": False, "error": str(e)}
        if args.json:
            emit_json(result)
        else:
            print(f"ocp: study failed: {e}")
        return 1
    if not args.no_plots:
        from ..ocp import plots
        result["plots"] = [str(p) for p in plots.write(m, study, result, Path(args.out))]
    if args.json:
        emit_json(result)
    else:
        print(summary(result))
    return 0 if result["success"] else 1


def summary(r: dict) -> str:
    res = r["resimulation"]
    lines = [f"{r['model']} / {r['study']} ({r['type']}): {r['verdict']}",
             f"  IPOPT: {r['status']}, {r['iterations']} iterations, {r['seconds']:.2f} s, objective "
             f"{r['objective']:.6g}, max constraint violation {r['max_constraint_violation']:.2e}",
             f"  KKT: stationarity {r['kkt']['stationarity']:.1e}, complementarity {r['kkt']['complementarity']:.1e}"]
    if r["type"] == "via_points":
        lines.append(f"  motion: {r['total_time']:.3f} s in segments "
                     + ", ".join(f"{d:.3f}" for d in r["durations"]) + " s")
        lines.append(f"  re-simulation ({res['steps_per_interval']} RK4 steps per interval): {res['status']}, "
                     "target errors " + ", ".join(f"{e:.2e}" for e in res["target_errors"])
                     + f", final speed {res['final_speed']:.2e}, max state deviation {res['max_state_deviation']:.2e}")
    else:
        lines.append(f"  target theta {r['target']:.6f} rad; re-simulated final theta {res['final_theta']:.6f} rad "
                     f"(error {abs(res['final_theta'] - r['target']):.2e}); min force margin "
                     f"{res['min_force_margin']:.3g} N, min cone margin {res['min_cone_margin']:.3g} N")
    for p in r.get("plots", []):
        lines.append(f"  plot: {p}")
    return "\n".join(lines)
