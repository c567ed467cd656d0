"""Kind ``serial``: chains of revolute and prismatic joints described by a DH table.

Model file section ``[serial]``::

    convention = "modified"          # or "standard"
    [[serial.joints]]                # one table per joint, base to tip
    type = "revolute"                # or "prismatic"
    alpha = "pi/2"                   # rad   (alpha_{i-1} in the modified convention)
    a = 0                            # length (a_{i-1} in the modified convention)
    d = "l2"                         # length; prismatic joints add q_i here
    theta = 0                        # rad offset; revolute joints add q_i here
    limits = ["-pi", "pi"]           # q_i range (rad or length; numbers or expressions)

Entries may be numbers or expressions over ``[parameters]``.  Optional
``[serial.base]`` / ``[serial.tool]`` with ``matrix`` (4x4 rows) fix the base
and tool frames.  Derived functions: ``link_transform_<i>``, ``fk_pose``,
``fk_position``, ``jacobian_geometric`` and ``fk_pose_jacobian`` (both at once).
"""
from __future__ import annotations

import math

import sympy as sp

from . import serial_dynamics
from .dh import LINKS
from .model import Model, exact
from .kinds import header
from .spec import Function, Input, Output, Spec

JOINT_TYPES = ("revolute", "prismatic")
MAX_JOINTS = 16            # MG_SERIAL_IK_MAX_JOINTS of runtime/c/serial_ik.h
TABLES = ("parameters", "serial", "targets", "alo", "dynamics")
UNITS = {"length": "m", "angle": "rad"}
CONVERTS_DEGREES = True    # alpha, revolute theta offsets, limits and home
TWO_PI = 2 * math.pi
# A revolute range within this of a full turn is one (a limit written +-3.14159 means +-pi): its angle wraps.
FULL_TURN_SLACK = 1e-4


def parameters(model: Model) -> dict[str, sp.Expr]:
    return model.root.table("parameters", default={}).parameters()


def _limits(j, jtype: str, params: dict, deg: sp.Expr) -> list[float]:
    """[lower, upper] of a joint: numbers or expressions; revolute ones in the model's angle unit."""
    if not j.has("limits"):
        return [-math.pi, math.pi] if jtype == "revolute" else j.raw("limits")
    raw = j.raw("limits")
    if not isinstance(raw, list) or len(raw) != 2:
        raise j.error("limits", "[lower, upper]: two numbers or expressions", raw)
    sub = type(j)(j.model, j.key("limits"), raw)
    lim = []
    for i in range(2):
        v = sub.expr(i, params) * (deg if jtype == "revolute" else 1)
        if v.free_symbols:
            raise sub.error(i, "a number or an expression of numbers and [parameters]", str(v))
        lim.append(float(v))
    if not lim[0] < lim[1]:
        raise j.error("limits", "[lower, upper] with lower < upper", lim)
    if jtype == "revolute":
        if max(abs(lim[0]), abs(lim[1])) > TWO_PI + 1e-9:
            raise j.error("limits", "revolute limits within +-2 pi rad (these look like degrees: write radians, "
                                    "or set [units] angle = \"deg\")", lim)
        if abs(lim[1] - lim[0] - TWO_PI) < FULL_TURN_SLACK:   # a full turn written with a rounded pi
            mid = 0.5 * (lim[0] + lim[1])
            lim = [mid - math.pi, mid + math.pi]
    return lim


def _frame(model: Model, key: str) -> sp.Matrix:
    serial = model.root.table("serial")
    if not serial.has(key):
        return sp.eye(4)
    t = serial.table(key)
    t.check_keys(["matrix"])
    rows = t.matrix("matrix", 4, 4)
    m = sp.Matrix([[exact(v) for v in r] for r in rows])
    if list(m[3, :]) != [0, 0, 0, 1]:
        raise t.error("matrix", "a homogeneous transform (last row 0, 0, 0, 1)", rows[3])
    r = [[float(x) for x in row] for row in rows]
    for i in range(3):
        for j in range(3):
            dot = sum(r[k][i] * r[k][j] for k in range(3))
            if abs(dot - (1.0 if i == j else 0.0)) > 1e-9:
                raise t.error("matrix", "an orthonormal rotation in the upper-left 3x3 block", rows)
    return m


def read_chain(model: Model):
    """Validate the ``[serial]`` section; return (convention, joints, base, tool, params)."""
    root = model.root
    params = parameters(model)
    deg = model.angle_scale()
    serial = root.table("serial")
    serial.check_keys(["convention", "joints", "base", "tool", "home"])
    convention = serial.str("convention", choices=LINKS)
    joints = []
    rows = serial.tables("joints")
    if len(rows) > MAX_JOINTS:
        raise serial.error("joints", f"at most {MAX_JOINTS} joints (the C runtime's MG_SERIAL_IK_MAX_JOINTS)",
                           len(rows))
    for j in rows:
        j.check_keys(["type", "alpha", "a", "d", "theta", "limits", "name"])
        jtype = j.str("type", choices=JOINT_TYPES)
        entry = {"type": jtype}
        for k in ("alpha", "a", "d", "theta"):
            entry[k] = j.expr(k, params, default=0)
            if entry[k].free_symbols:
                raise j.error(k, "an expression of numbers and [parameters] only", str(entry[k]))
            if k == "alpha" or (k == "theta" and jtype == "revolute"):
                entry[k] = entry[k] * deg
        entry["limits"] = _limits(j, jtype, params, deg)
        if j.has("name"):
            entry["name"] = j.text("name")
        joints.append(entry)
    home = serial.vector("home", len(joints), default=[0.0] * len(joints))
    home = [float(h * deg) if j["type"] == "revolute" else h for h, j in zip(home, joints)]
    return convention, joints, _frame(model, "base"), _frame(model, "tool"), home


def kinematics(model: Model) -> Spec:
    """The kinematic functions alone (link transforms, forward kinematics, geometric Jacobian), as derive() makes
    them first: for checks of the kinematics that need neither the dynamics nor the IK elimination."""
    convention, joints, base, tool, _ = read_chain(model)
    return Spec(**header(model), functions=tuple(_kinematics(model, convention, joints, base, tool)[2]))


def _kinematics(model: Model, convention: str, joints: list[dict], base: sp.Matrix, tool: sp.Matrix):
    n = len(joints)
    link = LINKS[convention]
    q = sp.Matrix(sp.symbols(f"q1:{n + 1}", real=True))
    length = model.units(UNITS)["length"]
    if {j["type"] for j in joints} == {"revolute"}:
        q_in = Input("q", q, f"joint angles q1..q{n}", "rad")
    else:
        which = ", ".join(f"q{i + 1} {'rad' if j['type'] == 'revolute' else length}" for i, j in enumerate(joints))
        q_in = Input("q", q, f"joint positions ({which})")

    functions = []
    frames = [base]
    for i, j in enumerate(joints):
        theta = j["theta"] + (q[i] if j["type"] == "revolute" else 0)
        d = j["d"] + (q[i] if j["type"] == "prismatic" else 0)
        A = link(j["alpha"], j["a"], d, theta)
        frames.append(frames[-1] * A)
        functions.append(Function(
            f"link_transform_{i + 1}",
            f"Transform of frame {i + 1} in frame {i} ({convention} DH row {i + 1}).",
            (Input("q", sp.Matrix([q[i]]), f"joint position q{i + 1}", "rad" if j["type"] == "revolute" else length),),
            (Output("T", A, f"4x4 homogeneous transform ^{i}T_{i + 1}, row-major", length),)))
    pose = sp.Matrix(frames[-1] * tool).applyfunc(sp.expand_trig)
    position = pose[:3, 3]

    # Geometric Jacobian from the frames' axes: revolute z_i x (p - o_i); prismatic z_i.
    J = sp.zeros(6, n)
    p_end = position
    for i, j in enumerate(joints):
        # In the modified convention joint i moves about z of frame i; in the standard one about z of frame i-1.
        F = frames[i + 1] if convention == "modified" else frames[i]
        z, o = F[:3, 2], F[:3, 3]
        if j["type"] == "revolute":
            J[:3, i] = z.cross(p_end - o)
            J[3:, i] = z
        else:
            J[:3, i] = z
    T_out = Output("T", pose, f"homogeneous transform: rotation in T[4*i+j], i,j<3 (unitless), position in "
                               f"T[3], T[7], T[11] [{length}], last row 0 0 0 1")
    J_out = Output("J", J, f"row-major J[{n}*i+k]: rows 0-2 d(position)/dq_k [{length}/rad or 1], "
                           f"rows 3-5 angular velocity per dq_k [1 or 1/{length}]")
    functions += [
        Function("fk_pose_jacobian", "fk_pose and jacobian_geometric in one call (shared subexpressions), "
                 "what an IK iteration needs.", (q_in,), (T_out, J_out)),
        Function("fk_pose", "Pose of the tool frame in the base frame.",
                 (q_in,), (T_out,)),
        Function("fk_position", "Position of the tool-frame origin in the base frame.",
                 (q_in,), (Output("p", position, "x, y, z", length),)),
        Function("jacobian_geometric",
                 "Geometric Jacobian in the base frame: rows 0-2 linear velocity of the tool origin, "
                 "rows 3-5 angular velocity, columns q1..qn.",
                 (q_in,), (J_out,)),
    ]
    return q, q_in, functions, pose, length


def derive(model: Model) -> Spec:
    convention, joints, base, tool, home = read_chain(model)
    n = len(joints)
    # everything the model file says is read and validated before any derivation starts
    targets, alo, dynamics = _targets(model), _alo(model), serial_dynamics.read(model, n)
    q, q_in, functions, pose, length = _kinematics(model, convention, joints, base, tool)
    kinds = {j["type"] for j in joints}
    functions += serial_dynamics.pose_functions(q_in, pose, length)
    dyn_functions, dyn_meta = serial_dynamics.derive(dynamics, convention, joints, base, q)
    functions += dyn_functions
    meta = {
        **dyn_meta,
        "n_joints": n,
        "convention": convention,
        "joint_types": [j["type"] for j in joints],
        "limits": [j["limits"] for j in joints],
        "home": home,
        "targets": targets,
        "alo": alo,
    }
    if n == 6 and kinds == {"revolute"}:   # every IK solution: derive/serial_ik6r.py
        from .serial_ik6r import derive_functions
        extra, meta["ik_all"] = derive_functions(convention, joints, base, tool)
        if extra:   # the polish's FK and Jacobian from (cos, sin), the same expressions
            from .serial_ik6r import cs_kernel
            fkj = next(f for f in functions if f.name == "fk_pose_jacobian")
            extra.append(cs_kernel(fkj, q, "ik6r_fk_pose_jacobian_cs"))
        functions += extra
    notes = [f"{convention} DH table baked in ({'alpha_{i-1}, a_{i-1}' if convention == 'modified' else 'alpha_i, a_i'}, d_i, theta_i offset; q adds to theta (revolute) or d (prismatic)):"]
    for i, j in enumerate(joints):
        notes.append(f"  {i + 1}: {j['type']:<9} alpha={j['alpha']}, a={j['a']}, d={j['d']}, theta={j['theta']}, "
                     f"limits=[{j['limits'][0]:.6g}, {j['limits'][1]:.6g}]")
    return Spec(**header(model), functions=tuple(functions), metadata=meta, notes=tuple(notes))


def _alo(model: Model) -> dict:
    """Optional ``[alo]`` study defaults (Toz 2017 section 4.2: 40 ants, 80 iterations, 30 runs)."""
    if not model.root.has("alo"):
        return {}
    t = model.root.table("alo")
    t.check_keys(["ants", "iterations", "runs"])
    bounds = {"ants": 10_000, "iterations": 100_000, "runs": 10_000}
    return {k: t.int(k, minimum=2 if k != "runs" else 1, maximum=m) for k, m in bounds.items() if t.has(k)}


def _targets(model: Model) -> list[dict]:
    root = model.root
    if not root.has("targets"):
        return []
    out = []
    for t in root.tables("targets"):
        t.check_keys(["name", "position", "paper"])
        entry = {"name": t.text("name"), "position": t.vector("position", 3)}
        if t.has("paper"):
            p = t.table("paper")
            p.check_keys(["min", "max", "mean", "std"])
            entry["paper"] = {k: p.float(k, nonnegative=True) for k in ("min", "max", "mean", "std")}
        out.append(entry)
    return out
