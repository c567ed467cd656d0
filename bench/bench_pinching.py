"""Work-precision of 5 s of simulated blind grasping, every route in one process (ratios are what count here):

  - the runtime C over the generated C: fixed-step RK4, adaptive Dormand-Prince 5(4), and RODAS4, linearly
    implicit with the generated exact Jacobian (closed_loop_jacobian);
  - the generated CasADi functions in CasADi's CVODES (integrator call) at several tolerances, and CasADi's
    fixed-step ``rk`` (RK4 at 1 kHz);
  - SciPy solve_ivp (RK45) on SymPy-lambdified NumPy functions (the route without code generation).

What is timed, on each side (details in runtime/pinching/work_precision.py):
  - C: the one call into the runtime C from the consistent initial state to 5 s (initialisation outside);
  - CVODES: the call of the CasADi integrator, built beforehand (construction outside), over the generated
    CasADi functions, the same Baumgarte gains as the C adaptive routes, outputs on the same 0.01 s grid;
every route best of 7 runs, taken in rounds over all points, wall time and CPU time of this thread (CPU time is the honest figure on a loaded
machine: wall time counts other processes' slices).  The goal: RODAS5P at its default tolerances within 1e-8
of the reference, max|phi| <= 1e-9 m at every step, and >= 20x faster, in both wall and CPU time, than the
loosest CVODES tolerance of the sweep that is also within 1e-8 (matched accuracy).

Error: max |z(5 s) - z_ref| over the state, z_ref from Dormand-Prince at rtol 1e-12.  Models: the paper's
(full sweep), the disc and a contour the runtime was not tuned on (tests/models/spiral_pinching.toml; quick
sweep).  Writes out/pinching_work_precision.png.  Usage: bench_pinching.py [--json FILE] [--no-scipy] [--quick]
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import runtime  # noqa: E402
from runtime.pinching import work_precision as wp  # noqa: E402

MODELS = [("yoshida2010_pinching", False), ("disc_pinching", True),
          (str(ROOT / "tests" / "models" / "spiral_pinching.toml"), True)]


def scipy_point(name, zref, duration=5.0):
    from scipy.integrate import solve_ivp
    from runtime.pinching import reference_sympy
    f = reference_sympy.Lambdified(ROOT / "models" / f"{name}.toml")
    q, s, p0, rb = reference_sympy.initialise(f)
    sim = f.meta["simulation"]
    ode = reference_sympy.rhs(f, p0, rb, sim["adaptive_alpha"], sim["adaptive_beta"])
    t0, c0 = time.perf_counter(), time.thread_time()
    sol = solve_ivp(ode, (0, duration), np.concatenate([q, s, np.zeros(len(q))]), method="RK45",
                    rtol=sim["rtol"], atol=sim["atol"])
    return {"settings": {"rtol": sim["rtol"]}, "seconds": time.perf_counter() - t0, "cpu_seconds": time.thread_time() - c0,
            "error": float(np.max(np.abs(sol.y[:, -1] - zref))), "violation": float("nan"), "steps": len(sol.t) - 1,
            "evaluations": int(sol.nfev), "status": sol.message}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--json", type=Path)
    ap.add_argument("--no-scipy", action="store_true", help="skip the (slow, ~5-15 s) SciPy point")
    ap.add_argument("--quick", action="store_true", help="one tolerance per route, the paper's model only")
    ap.add_argument("--out", type=Path, default=ROOT / "out")
    args = ap.parse_args(argv)
    results = []
    for name, quick in (MODELS[:1] if args.quick else MODELS):
        res = wp.study(name, quick=quick or args.quick)
        if name == "yoshida2010_pinching" and not args.no_scipy:
            from runtime.pinching.sim import simulate
            zref = simulate(name, 5.0, method="dopri", rtol=1e-12, atol=1e-14).z[-1]
            res["points"]["SciPy RK45 (lambdified SymPy)"] = [scipy_point(name, zref)]
        results.append(res)
        print("\n".join(wp.summary_lines(res)), flush=True)
    path = wp.plot(results, args.out / "pinching_work_precision.png")
    print(f"wrote {path}")
    if args.json:
        args.json.write_text(json.dumps(results, indent=2, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
