"""``mechgen alo-table MODEL``: the paper's ALO protocol (Toz 2017, Table 3) on the model's targets.

For every target of the model file: ``--runs`` Ant Lion Optimizer runs (``--ants`` ants, ``--iterations``
iterations, run r seeded by (``--seed``, r)) minimising the position error of eq (19) through the generated
``fk_position``, in C. Prints min / max / mean / std of the final error beside the paper's Table 3 and the time
per run; writes the analogues of Fig. 2 (final error per trial) and Fig. 3a (best error against iteration).
"""
from __future__ import annotations


import numpy as np

from ..cli import UsageError, load_kind, counted, emit_json, numbered, output_dir
from ..serial.ik import Solver


STATS = ("min", "max", "mean", "std")
PAPER = {"runs": 30, "ants": 40, "iterations": 80}     # Toz 2017, section 4.2


def add_parser(sub):
    p = sub.add_parser("alo-table", help="the paper's ALO statistics (Toz 2017 Table 3, Figs. 2 and 3a)",
                       description=__doc__)
    p.add_argument("model", metavar="MODEL", help="a serial model with [[targets]] in its model file")
    p.add_argument("--runs", type=counted("--runs", 1, 10_000), help="runs per target (default: the model's [alo] runs, else 30 as the paper)")
    p.add_argument("--ants", type=counted("--ants", 2, 10_000), help="ants = antlions (default: the model's [alo] ants, else 40)")
    p.add_argument("--iterations", type=counted("--iterations", 2, 100_000), help="iterations T (default: the model's [alo] iterations, else 80)")
    p.add_argument("--seed", type=counted("--seed", 0, 2 ** 63), default=0, help="random seed (default 0)")
    p.add_argument("--w-last", type=numbered("--w-last", 0.0, 12.0), default=6.0,
                   help="exponent w of I = 1 + 10^w t/T for t > 0.95 T: 6 as in Mirjalili's paper and code "
                        "(default), 9 as printed in Toz's eq (13)")
    p.add_argument("--reference-code", action="store_true",
                   help="reproduce Mirjalili's MATLAB code, whose roulette wheel and antlion/ant merge keep using "
                        "the fitness of the initial antlions (default: current fitness, as the papers describe)")
    p.add_argument("--out", default="out", help="folder for the figures (default out/)")
    p.add_argument("--no-plots", action="store_true", help="skip the figures")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    return p


def statistics(errors: np.ndarray) -> dict:
    """min, max, mean and sample standard deviation (as MATLAB's std) of the final errors."""
    return {"min": float(errors.min()), "max": float(errors.max()), "mean": float(errors.mean()),
            "std": float(errors.std(ddof=1)) if errors.size > 1 else 0.0}


def run(args) -> int:
    m = load_kind(args.model, "serial", "alo-table")
    targets = m.metadata.get("targets") or []
    if not targets:
        raise UsageError(f"{m.name}: the model file has no [[targets]]")
    study = {**PAPER, **(m.metadata.get("alo") or {})}
    for key in PAPER:
        if getattr(args, key) is None:
            setattr(args, key, int(study[key]))
    if args.runs < 1 or args.ants < 2 or args.iterations < 2:
        raise UsageError("--runs must be >= 1, --ants and --iterations >= 2")
    if not 0 <= args.seed < 2**64:
        raise UsageError("--seed must be in [0, 2^64)")
    if not 0 <= args.w_last < 300:
        raise UsageError("--w-last must be in [0, 300)")
    solver = Solver(m)
    unit = m.manifest["units"].get("length", "")

    rows, curves_by_target = [], {}
    for t in targets:
        errors, _, curves, seconds = solver.alo_study(t["position"], runs=args.runs, ants=args.ants,
                                                      iterations=args.iterations, seed=args.seed,
                                                      w_last=args.w_last,
                                                      reference_code=args.reference_code)
        rows.append({"name": t["name"], "target": list(t["position"]), **statistics(errors),
                     "seconds_per_run": seconds / args.runs, "paper": t.get("paper"),
                     "errors": errors.tolist()})
        curves_by_target[t["name"]] = curves

    from ..serial.plots import alo_plots
    figures = [] if args.no_plots else alo_plots(output_dir(args.out), m.name, rows, curves_by_target, unit)
    if args.json:
        emit_json({"model": m.name, "runs": args.runs, "ants": args.ants, "iterations": args.iterations,
                   "seed": args.seed, "w_last": args.w_last, "reference_code": args.reference_code,
                   "units": m.manifest["units"], "targets": rows,
                   "figures": [str(f) for f in figures]})
        return 0
    print(f"{m.name}: ALO, {args.ants} ants, {args.iterations} iterations, {args.runs} runs per target, "
          f"seed {args.seed}; final position error [{unit}], ours | paper (Table 3)")
    print(f"{'target':8s}" + "".join(f"{s:>22s}" for s in STATS) + f"{'ms/run':>10s}")
    for r in rows:
        paper = r["paper"] or {}
        cells = "".join(f"{r[s]:>11.3e}|{paper[s]:<10.3e}" if s in paper else f"{r[s]:>11.3e}|{'-':<10s}"
                        for s in STATS)
        print(f"{r['name']:8s}{cells}{r['seconds_per_run'] * 1e3:>10.3f}")
    for f in figures:
        print(f"wrote {f}")
    return 0
