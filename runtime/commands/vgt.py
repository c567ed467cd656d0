"""``mechgen truss MODEL [--pose 16 numbers] [--json]``: every inverse-kinematics solution of a VGT truss.

Solves eqs (3) of Xu et al. (2001) for all 128 complex solutions (counted with multiplicity) at the pose
(the model's own pose when --pose is omitted), lists the real ones with their actuator lengths, and draws
each real configuration into out/<model>_truss.png.
"""
from __future__ import annotations

import warnings

import numpy as np

from ..cli import UsageError, load_kind, emit_json, floats, output_dir


def add_parser(sub):
    p = sub.add_parser("vgt", aliases=["truss"], help="VGT truss: every inverse-kinematics solution and actuator lengths",
                       description=__doc__)
    p.add_argument("model", metavar="MODEL", help="a vgt model name in models/ or a path to a model file")
    p.add_argument("--pose", help="16 comma-separated numbers: the 4x4 pose of the top frame, row-major "
                                  "(default: the model's [pose] T)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--out", default="out", help="folder for the picture (default out/)")
    p.add_argument("--no-plots", "--no-plot", dest="no_plot", action="store_true", help="skip the picture")
    return p


def _solution_json(s, vgt):
    a = s.angles
    return {"psi": a[:3].tolist(), "theta": a[3:].tolist(), "lengths": s.lengths.tolist(),
            "residual": s.residual, "feasible": s.feasible, "note": s.note, "multiplicity": s.multiplicity,
            "x": vgt.half_angles(a[:3]), "y": vgt.half_angles(a[3:])}


def run(args) -> int:
    from ..vgt import solver as vgt
    m = load_kind(args.model, "vgt", "vgt")
    given = np.array(floats(args.pose, 16, "--pose (4x4 row-major)") if args.pose is not None
                     else m.metadata["pose"])
    given = given.reshape(4, 4)
    if not np.allclose(given[3], [0, 0, 0, 1]):
        raise UsageError(f"--pose: the last row must be 0, 0, 0, 1, got {given[3].tolist()}")
    if abs(np.linalg.det(given[:3, :3])) < 1e-6:
        raise UsageError("--pose: the rotation part is singular (not close to any rotation)")
    solver = vgt.Solver(m)             # loading and compiling: not part of the reported seconds
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", vgt.PoseWarning)
        res = solver.solve(given)
    notes = [str(w.message) for w in caught if issubclass(w.category, vgt.PoseWarning)]
    real = res.real
    feasible = [s for s in real if s.feasible]
    if res.degenerate:
        message = res.message
    elif feasible:
        message = f"{len(real)} real solution(s), {len(feasible)} feasible"
    elif real:
        message = (f"no feasible real solution: all {len(real)} real solutions have an actuator of zero "
                   f"length (a middle triangle collapsed to a point)")
    else:
        message = "the pose is outside the workspace: no real solution (all solutions are complex)"
    if res.message and not res.degenerate:
        message += "; " + res.message
    picture = None
    if real and not args.no_plot:
        from ..vgt.plots import draw
        picture = draw(m, res, output_dir(args.out) / f"{m.name}_truss.png")
    out = {"model": m.name, "pose": res.pose.tolist(), "pose_given": given.tolist(),
           "rotation_correction": res.rotation_correction, "warnings": notes,
           "degenerate": res.degenerate,
           "complex_count": res.complex_count,
           "distinct_solutions": None if res.degenerate else min(len(res.solutions), 128),
           "real_count": len(real), "real_solutions": [_solution_json(s, vgt) for s in real],
           "infeasible_count": sum(not s.feasible for s in real), "message": message,
           "seconds": res.seconds, "seconds_by_stage": res.stats["stages_s"],
           "picture": str(picture) if picture else None, "units": m.manifest["units"]}
    code = 0 if feasible else 1          # a study that ran but found no real feasible configuration
    if args.json:
        emit_json(out)
        return code
    for n in notes:
        print(f"warning: {n}")
    if res.degenerate:
        print(f"{m.name}: {message}; solved in {res.seconds * 1e3:.1f} ms")
    else:
        print(f"{m.name}: {res.complex_count} complex solutions (with multiplicity; "
              f"{min(len(res.solutions), 128)} distinct), {message}; solved in {res.seconds * 1e3:.1f} ms")
    if real:
        print(f"{'#':>3} {'psi1..3 [deg]':>26} {'theta1..3 [deg]':>26}  {'l1..l6 [' + m.manifest['units'].get('length', '') + ']':>44}  residual")
        for i, s in enumerate(real, 1):
            d = np.degrees(s.angles)
            flag = ("" if s.feasible else "  infeasible: ") + s.note
            print(f"{i:>3} {d[0]:8.3f} {d[1]:8.3f} {d[2]:8.3f} {d[3]:8.3f} {d[4]:8.3f} {d[5]:8.3f}  "
                  + " ".join(f"{v:7.3f}" for v in s.lengths) + f"  {s.residual:.1e}{flag}")
    if picture:
        print(f"picture: {picture}")
    return code
