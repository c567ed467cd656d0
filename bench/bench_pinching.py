"""Wall time of 5 s of simulated blind grasping (yoshida2010_pinching), from the same consistent initial state:

  - the runtime C (runtime/c/pinching_sim.c) over the generated C: fixed-step RK4 at 1 kHz, and adaptive
    Dormand-Prince 5(4) (model tolerances rtol 1e-8, atol 1e-11);
  - the generated CasADi functions in a CasADi CVODES integrator (runtime/pinching/cvodes.py), integrator call
    alone and with building the integrator (expression graph, Jacobians) included; and in CasADi's fixed-step
    ``rk`` integrator (RK4 at 1 kHz, the C RK4's scheme: like for like);
  - SciPy solve_ivp (RK45, same tolerances) on SymPy-lambdified NumPy functions (runtime/pinching/reference_sympy.py).

Each C and CasADi timing is the best of several runs; ratios are to the C RK4 run.  Also prints how far each
route's final state is from the C adaptive one.  Usage: bench_pinching.py [--json FILE] [--no-scipy]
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
from runtime.pinching.sim import simulate  # noqa: E402
from runtime.pinching import cvodes as pinch_casadi  # noqa: E402

MODEL, DURATION = "yoshida2010_pinching", 5.0


def best(fn, repeat):
    results = [fn() for _ in range(repeat)]
    return min(results, key=lambda r: r[0])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--json", type=Path)
    ap.add_argument("--no-scipy", action="store_true", help="skip the (slow, ~15 s) SciPy baseline")
    args = ap.parse_args(argv)
    m = runtime.load(MODEL)
    rows = {}

    def c_run(method):
        r = simulate(m, DURATION, method=method)
        return r.seconds, r.z[-1], f"{r.steps} steps, {r.evaluations} evaluations"

    rows["C RK4 1 kHz"] = best(lambda: c_run("rk4"), 7)
    rows["C Dormand-Prince 5(4)"] = best(lambda: c_run("dopri"), 7)

    def cas_run(method):
        t0 = time.perf_counter()
        r = pinch_casadi.simulate(m, DURATION, method=method)
        total = time.perf_counter() - t0
        return r.seconds, r.z[-1], f"{total:.3f} s with integrator construction"

    cas = best(lambda: cas_run("cvodes"), 3)
    rows["CasADi CVODES (integrator call)"] = cas
    rows["CasADi CVODES (incl. construction)"] = (float(cas[2].split()[0]), cas[1], "")
    rows["CasADi rk, RK4 1 kHz (integrator call)"] = best(lambda: cas_run("rk4"), 2)
    if not args.no_scipy:
        from scipy.integrate import solve_ivp
        from runtime.pinching import reference_sympy as pinch_sympy
        t0 = time.perf_counter()
        f = pinch_sympy.Lambdified(ROOT / "models" / f"{MODEL}.toml")
        setup = time.perf_counter() - t0
        q, s, p0, rb = pinch_sympy.initialise(f)
        sim = f.meta["simulation"]
        ode = pinch_sympy.rhs(f, p0, rb, sim["adaptive_alpha"], sim["adaptive_beta"])
        t0 = time.perf_counter()
        sol = solve_ivp(ode, (0, DURATION), np.concatenate([q, s, np.zeros(len(q))]), method="RK45",
                        rtol=sim["rtol"], atol=sim["atol"])
        rows["SciPy solve_ivp RK45 on lambdified SymPy"] = (time.perf_counter() - t0, sol.y[:, -1],
                                                            f"{sol.nfev} evaluations; lambdify {setup:.1f} s")
    base = rows["C RK4 1 kHz"][0]
    ref = rows["C Dormand-Prince 5(4)"][1]
    print(f"5 s of simulated pinching ({MODEL}); ratios to C RK4")
    print(f"{'route':44s} {'wall [ms]':>10s} {'ratio':>8s} {'|z - z_C,dopri|':>16s}  notes")
    out = {}
    for name, (secs, z, note) in rows.items():
        dev = float(np.max(np.abs(z - ref)))
        print(f"{name:44s} {secs * 1e3:10.2f} {secs / base:8.1f} {dev:16.2e}  {note}")
        out[name] = {"seconds": secs, "ratio_to_c_rk4": secs / base, "max_state_difference": dev, "note": note}
    if args.json:
        args.json.write_text(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
