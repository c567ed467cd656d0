"""``mechgen ik MODEL --position x,y,z | --pose t11,...,t44``: inverse kinematics of a serial arm.

Levenberg-Marquardt in C over the generated kinematics (default), or one run of the paper's Ant Lion Optimizer
(``--method alo``, position targets). Exit code 0 when the target was reached, 1 when it was not (the best
configuration and its residual are printed), 2 on malformed input.
"""
from __future__ import annotations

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
    p.add_argument("--json", action="store_true", help="print one JSON object")
    return p


def run(args) -> int:
    m = load_kind(args.model, "serial", "ik")
    solver = Solver(m)
    n = solver.n
    seed_q = None
    if args.seed_q is not None:
        seed_q = np.array(floats(args.seed_q, n, f"--seed-q ({n} joint positions of {m.name})"))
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
