"""``mechgen fk MODEL --q q1,...,qn``: pose and geometric Jacobian of a serial arm."""
from __future__ import annotations

import numpy as np

from ..cli import emit_json, floats, load_kind, output_file


def add_parser(sub):
    p = sub.add_parser("fk", help="forward kinematics: tool pose and geometric Jacobian",
                       description=__doc__)
    p.add_argument("model", metavar="MODEL", help="a model name in models/ or a path to a model file")
    p.add_argument("--q", required=True, help="joint positions, comma-separated (rad; prismatic: model length)")
    p.add_argument("--plot", metavar="PNG", help="also draw the arm at q into this PNG file")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    return p


def run(args) -> int:
    m = load_kind(args.model, "serial", "fk")
    n = m.metadata["n_joints"]
    q = np.array(floats(args.q, n, f"--q ({n} joint positions of {m.name})"))
    T = m.fk_pose(q)
    J = m.jacobian_geometric(q)
    if args.plot is not None:
        output_file(args.plot, "--plot")
        from ..serial.plots import serial_chain
        serial_chain(m, q, args.plot)
    if args.json:
        emit_json({"model": m.name, "q": q.tolist(), "pose": T.tolist(), "jacobian": J.tolist(),
                   "units": m.manifest["units"]})
        return 0
    unit = m.manifest["units"].get("length", "")
    np.set_printoptions(precision=6, suppress=True, linewidth=120)
    print(f"{m.name}: tool pose at q = {q.tolist()} (position in {unit})")
    print(T)
    print(f"geometric Jacobian (rows vx, vy, vz [{unit}/rad], wx, wy, wz [1])")
    print(J)
    return 0
