"""``mechgen pinch MODEL``: blind grasping of an object by two fingers under rolling (Yoshida 2010).

Consistent initialisation from the model's initial state, then the constrained dynamics (KKT solve with
Baumgarte stabilisation) integrated by the runtime C (RK4 at the model's step, or adaptive Dormand-Prince
5(4), or RODAS4 with the generated exact Jacobian: ``--method rodas``), or by CasADi's CVODES over the generated CasADi functions (``--method casadi``).  Prints the final
state, the multipliers, the largest constraint violation, whether the closed-loop energy ever rose, the
equilibrium identities and the wall time; writes the analogue of the paper's Fig. 6 and time histories.
"""
from __future__ import annotations

import math

import numpy as np

from ..cli import UsageError, load_kind, emit_json, numbered, output_dir


def add_parser(sub):
    p = sub.add_parser("pinching", aliases=["pinch"], help="two fingers pinching an object: blind-grasping simulation (Yoshida 2010)",
                       description=__doc__)
    p.add_argument("model", metavar="MODEL", help="a pinching model (name in models/ or a .toml path)")
    p.add_argument("--duration", type=numbered("--duration", 0.0, 3600.0), default=None, help="simulated time in s (default: the model's, 5)")
    p.add_argument("--method", choices=["rk4", "dopri", "rodas", "rodas5", "casadi"], default="rk4",
                   help="rk4: fixed step (model's step, 1 ms); dopri: adaptive Dormand-Prince 5(4); "
                        "rodas / rodas5: RODAS4 / RODAS5P, linearly implicit with the generated exact Jacobian "
                        "(rodas5 is the fastest at 1e-8 accuracy); casadi: CVODES over the generated CasADi "
                        "functions (default rk4)")
    p.add_argument("--work-precision", action="store_true",
                   help="instead of one run: error at the end against a 1e-12 reference vs wall time for every "
                        "route (rk4, dopri, rodas, CVODES at several tolerances); plot <out>/<model>_work_precision.png")
    p.add_argument("--out", default="out", help="folder for the figures (default out/)")
    p.add_argument("--no-plots", action="store_true", help="skip the figures")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    return p


def _report(m, res, method, duration) -> dict:
    from ..pinching.sim import equilibrium_identities
    meta = m.metadata
    n1, nq = meta["finger_dofs"][0], len(meta["coordinates"])
    z, lam = res.z[-1], res.multipliers[-1]
    q, s, u = z[:nq], z[nq:nq + 2], z[nq + 2:]
    p0 = [float(np.sum(res.initial_q[:n1])), float(np.sum(res.initial_q[n1:nq - 3]))]
    return {
        "model": m.name, "method": method, "duration": duration, "status": res.status_text,
        "time_reached": float(res.t[-1]),
        "initial": {"q": res.initial_q.tolist(), "s": res.initial_s.tolist(),
                    "residual_table": getattr(res, "init_residual_before", None),
                    "residual_after_newton": getattr(res, "init_residual_after", None)},
        "final": {"q1": q[:n1].tolist(), "q2": q[n1:nq - 3].tolist(), "x": float(q[-3]), "y": float(q[-2]),
                  "theta": float(q[-1]), "s1": float(s[0]), "s2": float(s[1]), "velocities": u.tolist()},
        "multipliers": dict(zip(["f1", "f2", "lambda1", "lambda2"], map(float, lam))),
        "max_constraint_violation": float(res.max_violation),
        "energy_monotone": bool(res.energy_monotone),
        "equilibrium_identities": equilibrium_identities(m, q, s, lam, p0),
        "steps": int(getattr(res, "steps", 0)),
        "seconds": float(res.seconds),
    }


class _CasadiAdapter:
    """Gives a CasadiResult the fields of a C Result that the report and plots use."""

    def __init__(self, m, r):
        self.__dict__.update(r.__dict__)
        nq = len(m.metadata["coordinates"])
        self.status_text = "ok"
        self.max_violation = float(r.violation.max())
        p0 = np.array([r.initial_q[:m.metadata["finger_dofs"][0]].sum(),
                       r.initial_q[m.metadata["finger_dofs"][0]:nq - 3].sum()])
        kin, pot = m.energy(r.z[:, :nq], r.z[:, nq + 2:], np.tile(p0, (len(r.t), 1)))
        self.kinetic, self.potential = kin.ravel(), pot.ravel()
        e = self.kinetic + self.potential
        self.energy_monotone = bool(np.max(np.diff(e)) <= 1e-12 * e[0])
        self.steps = 0


def run(args) -> int:
    from ..pinching.sim import PinchError, simulate
    m = load_kind(args.model, "pinching", "pinching")
    duration = m.metadata["simulation"]["duration"] if args.duration is None else args.duration
    if not (math.isfinite(duration) and 0 < duration <= 3600):
        raise UsageError(f"--duration must be a number of seconds in (0, 3600], got {args.duration}")
    code = 0
    if args.work_precision:
        from ..pinching import work_precision as wp
        res = wp.study(m, duration, quick=True, repeat=3)
        if not args.no_plots:
            res["plot"] = str(wp.plot(res, Path(args.out) / f"{m.name}_work_precision.png"))
        if args.json:
            emit_json(res)
        else:
            print("\n".join(wp.summary_lines(res)))
            if "plot" in res:
                print(f"  wrote {res['plot']}")
        return 0 if res["goals"].get("met") else 1
    if args.method == "casadi":
        from ..pinching.cvodes import simulate as simulate_casadi
        res = _CasadiAdapter(m, simulate_casadi(m, duration))
    else:
        try:
            res = simulate(m, duration, method=args.method)
        except PinchError as e:
            if e.result is None:
                raise UsageError(str(e)) from None
            res, code = e.result, 1
    report = _report(m, res, args.method, duration)
    if not args.no_plots:
        from ..pinching.plots import write_plots
        report["plots"] = [str(p) for p in write_plots(m, res, output_dir(args.out))]
    if args.json:
        emit_json(report)
    else:
        f, mult = report["final"], report["multipliers"]
        print(f"{m.name}: {duration:g} s by {args.method}: {report['status']} (t = {report['time_reached']:.4g} s, "
              f"{report['seconds'] * 1e3:.1f} ms wall)")
        print(f"  final q1 = {np.round(f['q1'], 6).tolist()} rad, q2 = {np.round(f['q2'], 6).tolist()} rad")
        print(f"  object x = {f['x']:.6f} m, y = {f['y']:.6f} m, theta = {f['theta']:.6f} rad; "
              f"s1 = {f['s1']:.6f} m, s2 = {f['s2']:.6f} m")
        print(f"  max |velocity| = {np.max(np.abs(f['velocities'])):.3g}")
        print("  multipliers: " + ", ".join(f"{k} = {v:.6f} N" for k, v in mult.items()))
        print(f"  max constraint violation {report['max_constraint_violation']:.3g} m; energy non-increasing: "
              f"{report['energy_monotone']}")
        for p in report.get("plots", []):
            print(f"  wrote {p}")
    return code
