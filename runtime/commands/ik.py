"""``mechgen ik MODEL --position x,y,z | --pose t11,...,t44``: inverse kinematics of a serial arm.

Levenberg-Marquardt in C over the generated kinematics (default), or one run of the paper's Ant Lion Optimizer
(``--method alo``, position targets). Exit code 0 when the target was reached, 1 when it was not (the best
configuration and its residual are printed), 2 on malformed input.

``--all`` (6R arms, pose targets): every solution, from the Raghavan-Roth/Manocha-Canny elimination in C
(runtime/c/serial_ik_all.c), sorted by distance to ``--seed-q``; exit 0 when the pose has a solution, 1 when it
has none (``count`` 0: out of reach, or no real solution; a one-line message says so, and with ``--json`` the
JSON, which then carries a ``message``, is still printed). ``--poses FILE`` (a JSON list of 4x4 poses) solves many
poses in one process, with or without ``--all``, and adds ``results`` and ``median_seconds``; with ``--all`` it
exits 0 once the batch ran (a pose without solution shows as its ``count`` 0 in ``results``, and in
``no_solution``, the indices of those poses), with LM 0 only when every pose was reached.
"""
from __future__ import annotations

import json
import sys

import numpy as np

from ..cli import UsageError, load_kind, counted, emit_json, floats, numbered
from ..serial.ik import Solver


def add_parser(sub):
    p = sub.add_parser("ik", help="inverse kinematics: joint positions reaching a tool position or pose",
                       description=__doc__)
    p.add_argument("model", metavar="MODEL", help="a model name in models/ or a path to a model file")
    target = p.add_mutually_exclusive_group(required=True)
    target.add_argument("--position", help="tool position x,y,z (model length unit)")
    target.add_argument("--pose", help="tool pose: 16 comma-separated numbers, the 4x4 transform row-major")
    target.add_argument("--random", type=int, metavar="N", help="with --all: N seeded random reachable poses (from "
                        "configurations uniform within the limits); reports the distribution of solution counts")
    target.add_argument("--poses", metavar="FILE", help="a JSON file holding a list of 4x4 poses (row-major nested "
                                                        "lists, or lists of 16 numbers): one result per pose")
    p.add_argument("--all", action="store_true", help="every solution (6R arms, pose targets): count, each "
                                                      "solution's residuals and limits flag, nearest --seed-q first")
    p.add_argument("--method", choices=["lm", "alo"], default="lm",
                   help="lm: Levenberg-Marquardt (default); alo: one Ant Lion Optimizer run (position only)")
    p.add_argument("--seed-q", help="start configuration, and for "
                                    "position targets on redundant arms the configuration the solution stays "
                                    "nearest to (default: the model's home)")
    p.add_argument("--tol", type=numbered("--tol", 1e-15, 1e3), default=None,
                   help="success tolerance on the position error, model units "
                        "(default 1e-11 for lm, 1e-3 for alo); lm also uses it in rad for the orientation")
    p.add_argument("--ants", type=counted("--ants", 2, 10_000), default=40, help="alo: ants = antlions (default 40)")
    p.add_argument("--iterations", type=counted("--iterations", 2, 100_000), default=80, help="alo: iterations (default 80)")
    p.add_argument("--seed", type=counted("--seed", 0, 2 ** 63), default=0, help="alo: random seed (default 0)")
    p.add_argument("--plot", metavar="PATH", help="with --all: a figure (--pose: every solution drawn as an arm "
                                                  "configuration; --random/--poses: the solution-count histogram)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    return p


def run(args) -> int:
    m = load_kind(args.model, "serial", "ik")
    solver = Solver(m)
    n = solver.n
    seed_q = None
    if args.seed_q is not None:
        seed_q = np.array(floats(args.seed_q, n, f"--seed-q ({n} joint positions of {m.name})"))
    if (args.random is not None or args.plot is not None) and not args.all:
        raise UsageError("--random and --plot go with --all")
    if args.random is not None:
        if not 1 <= args.random <= 1_000_000:
            raise UsageError("--random: a count in 1..1000000")
        lo, hi = np.asarray(m.manifest["metadata"]["limits"], dtype=float).T
        qs = np.random.default_rng(args.seed).uniform(np.maximum(lo, -np.pi), np.minimum(hi, np.pi), (args.random, n))
        poses = list(np.asarray(m.fk_pose(qs)).reshape(-1, 4, 4))
        return _emit_all(args, m, poses, seed_q, single=False)
    if args.poses is not None:
        return _run_poses(args, m, solver, seed_q)
    if args.all:
        if args.position is not None:
            raise UsageError("--all solves pose targets (--pose or --poses): a position alone has a continuum of "
                             "solutions on a 6R arm")
        pose = _pose(floats(args.pose, 16, "--pose (4x4 row-major)"), "--pose")
        return _emit_all(args, m, [pose], seed_q, single=True)
    if args.position is not None:
        position, pose = np.array(floats(args.position, 3, "--position (x,y,z)")), None
    else:
        position, pose = None, np.array(floats(args.pose, 16, "--pose (4x4 row-major)")).reshape(4, 4)
        if not _rigid(pose):
            raise UsageError("--pose: not a rigid transform (rotation must be orthonormal with det +1, "
                             "last row 0,0,0,1)")

    if args.method == "alo":
        if pose is not None:
            raise UsageError("--method alo solves position targets only (the paper's problem); use --position")
        if seed_q is not None:
            raise UsageError("--seed-q applies to --method lm (ALO starts from random antlions; see --seed)")
        if args.ants < 2 or args.iterations < 2:
            raise UsageError("--ants and --iterations must be at least 2")
        if not 0 <= args.seed < 2**64:
            raise UsageError("--seed must be in [0, 2^64)")
        result = solver.alo_solve(position, ants=args.ants, iterations=args.iterations, seed=args.seed,
                                  tol=1e-3 if args.tol is None else args.tol)
    else:
        options = {} if args.tol is None else {"tol_position": args.tol, "tol_orientation": args.tol}
        # solved twice (deterministic, same answer): the second timing leaves out one-time costs of the
        # process (page faults, lazy binding), which are not the solver's
        solver.solve(position=position, pose=pose, seed_q=seed_q, **options)
        result = solver.solve(position=position, pose=pose, seed_q=seed_q, **options)

    out = {"model": m.name, "method": args.method, **result.as_dict(),
           "units": m.manifest["units"]}
    if args.json:
        emit_json(out)
    else:
        unit = m.manifest["units"].get("length", "")
        state = "reached" if result.success else "NOT reached"
        print(f"{m.name}: target {state} by {args.method} in {result.iterations} iterations, "
              f"{result.seconds * 1e6:.1f} us")
        print(f"q = {np.array2string(result.q, precision=9, separator=', ')}")
        print(f"position error = {result.position_error:.3e} {unit}")
        if result.orientation_error is not None:
            print(f"orientation error = {result.orientation_error:.3e} rad")
    return 0 if result.success else 1


def _rigid(T: np.ndarray) -> bool:
    R = T[:3, :3]
    return (np.allclose(T[3], [0, 0, 0, 1], atol=1e-9) and np.allclose(R.T @ R, np.eye(3), atol=1e-6)
            and np.linalg.det(R) > 0)


def _pose(values, what: str) -> np.ndarray:
    pose = np.array(values, dtype=float).reshape(4, 4)
    if not np.all(np.isfinite(pose)) or not _rigid(pose):
        raise UsageError(f"{what}: not a rigid transform (finite, rotation orthonormal with det +1, "
                         "last row 0,0,0,1)")
    return pose


def _read_poses(path: str) -> list[np.ndarray]:
    try:
        with open(path, encoding="utf-8") as f:
            data = json.load(f)
    except OSError as e:
        raise UsageError(f"--poses: cannot read {path}: {e.strerror}") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise UsageError(f"--poses: {path} is not JSON: {e}") from None
    if not isinstance(data, list) or not data:
        raise UsageError("--poses: expected a non-empty JSON list of 4x4 poses")
    if len(data) > 1_000_000:
        raise UsageError("--poses: at most 1000000 poses")
    poses = []
    for k, item in enumerate(data):
        flat = item
        if isinstance(item, list) and len(item) == 4 and all(isinstance(r, list) for r in item):
            flat = [v for r in item for v in r]
        if not (isinstance(flat, list) and len(flat) == 16 and
                all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in flat)):
            raise UsageError(f"--poses: entry {k} is not a 4x4 pose (4 rows of 4 numbers, or 16 numbers)")
        poses.append(_pose(flat, f"--poses entry {k}"))
    return poses


def _all_solver(m):
    from ..serial.ik_all import AllSolver
    try:
        return AllSolver(m)
    except ValueError as e:
        raise UsageError(f"--all: {e}") from None


def _emit_all(args, m, poses, seed_q, single: bool) -> int:
    solver = _all_solver(m)
    results = []
    for pose in poses:
        solver.solve(pose, seed_q=seed_q) if single else None    # warm-up (page faults), as for lm
        r = solver.solve(pose, seed_q=seed_q)
        results.append(r)
    if single:
        r = results[0]
        if args.plot:
            from ..serial.ik_all import plot_solutions
            plot_solutions(m, r, poses[0], args.plot)
        out = {"model": m.name, "method": "all", **r.as_dict(), "units": m.manifest["units"]}
        message = None
        if r.count == 0:
            message = (f"{m.name}: no real solution: the pose is out of reach or has none"
                       + (f" (flags: {', '.join(r.flags)})" if r.flags else ""))
            out["message"] = message
        if args.json:
            emit_json(out)
            if message:
                print(message, file=sys.stderr)
        elif message:
            print(message)
        else:
            unit = m.manifest["units"].get("length", "")
            flags = f" (flags: {', '.join(r.flags)})" if r.flags else ""
            print(f"{m.name}: {r.count} solutions (degree {r.degree}) in {r.seconds * 1e6:.1f} us{flags}")
            for k in range(r.count):
                lim = "" if r.within_limits[k] else "  outside limits"
                print(f"  q = {np.array2string(r.q[k], precision=6, separator=', ')}  "
                      f"|dp| {r.position_error[k]:.1e} {unit}, |dR| {r.orientation_error[k]:.1e} rad{lim}")
        return 0 if r.count else 1
    if args.plot:
        from ..serial.ik_all import plot_counts
        plot_counts(m, [r.count for r in results], args.plot)
    return _emit_many(args, m, [r.as_dict() for r in results], "all", ok=True)


def _emit_many(args, m, dicts, method, ok) -> int:
    med = float(np.median([d["seconds"] for d in dicts]))
    out = {"model": m.name, "method": method, "results": dicts, "median_seconds": med,
           "units": m.manifest["units"]}
    if method == "all":
        out["count_distribution"] = np.bincount([d["count"] for d in dicts], minlength=17).tolist()
        out["no_solution"] = [k for k, d in enumerate(dicts) if d["count"] == 0]
    if args.json:
        emit_json(out)
    else:
        key = "count" if method == "all" else "success"
        vals = [d[key] for d in dicts]
        summary = (f"solutions per pose: min {min(vals)}, max {max(vals)}" if method == "all"
                   else f"reached {sum(vals)} of {len(vals)}")
        if method == "all" and out["no_solution"]:
            summary += f"; {len(out['no_solution'])} without a real solution (out of reach or none)"
        print(f"{m.name}: {len(dicts)} poses by {method}, median {med * 1e6:.1f} us a pose; {summary}")
    return 0 if ok else 1


def _run_poses(args, m, solver, seed_q) -> int:
    poses = _read_poses(args.poses)
    if args.all:
        return _emit_all(args, m, poses, seed_q, single=False)
    if args.method != "lm":
        raise UsageError("--poses solves with --method lm (or --all)")
    options = {} if args.tol is None else {"tol_position": args.tol, "tol_orientation": args.tol}
    dicts, ok = [], True
    for pose in poses:
        r = solver.solve(pose=pose, seed_q=seed_q, **options)
        dicts.append(r.as_dict())
        ok &= r.success
    return _emit_many(args, m, dicts, "lm", ok)
