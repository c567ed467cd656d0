"""Rigid-body dynamics of serial arms: symbolic recursive Newton–Euler (RNEA) over the DH chain.

Optional model-file section (without it a serial model has kinematics only)::

    [dynamics]
    gravity = [0, 0, -9.81]          # m/s², in the base frame (default)
    [[dynamics.links]]               # one per joint, base to tip: the body joint i moves
    mass = 12.0                      # kg
    com = [0, 0, -60]                # centre of mass in DH frame i [model length unit]
    inertia = [[Ixx, Ixy, Ixz], [Ixy, Iyy, Iyz], [Ixz, Iyz, Izz]]   # about the com, axes of frame i
                                     # [kg length²]
    velocity_limit = 3.0             # |q_i'| bound for studies [rad/s or length/s] (optional)
    torque_limit = 400.0             # |tau_i| bound for studies [N m or N] (optional)

Equation form (the one of derive/lagrange.py with no constraints)::

    tau = M(q) q'' + c(q, q') + g(q)         (inverse_dynamics)

``M`` is the joint-space mass matrix, ``c`` the Coriolis and centrifugal torques (zero for q' = 0, quadratic
in q'), ``g`` the gravity torques (the torque that holds the arm still: g = tau(q, 0, 0)).  Torques are in
N m (revolute) and N (prismatic) whatever the model's length unit: the chain is evaluated in the model's
unit and the result scaled by the unit's length in metres (squared for torques).

The inertial parameters are a symbolic input ``p`` (defaults from the model file, in the manifest's
``metadata.dynamics.p_default``), so a study can sweep or identify them: p[10 i .. 10 i + 9] =
(m, cx, cy, cz, Ixx, Iyy, Izz, Ixy, Ixz, Iyz) of link i+1, then p[10 n .. 10 n + 2] = gravity in the base
frame [m/s²].  The DH geometry stays baked in, like in the kinematic functions.

RNEA is run on SymPy symbols once (forward recursion of velocities and accelerations in each body's joint
frame, backward recursion of forces); M's column j is the same recursion at q' = 0, q'' = e_j, g = 0 (its
lower triangle, mirrored, so M is exactly symmetric).  Nothing is expanded or simplified: the emitter's CSE
shares the recursion's subexpressions.
"""
from __future__ import annotations

import sympy as sp

from . import so3
from .dh import LINKS
from .model import Model, Table
from .spec import Function, Input, Output

LENGTH_IN_M = {"m": 1, "cm": sp.Rational(1, 100), "mm": sp.Rational(1, 1000)}
P_PER_LINK = 10
P_NAMES = ("m", "cx", "cy", "cz", "Ixx", "Iyy", "Izz", "Ixy", "Ixz", "Iyz")


def _rot_z(q):
    c, s = sp.cos(q), sp.sin(q)
    return sp.Matrix([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def _split(T: sp.Matrix) -> tuple[sp.Matrix, sp.Matrix]:
    return T[:3, :3], T[:3, 3]


def read_links(model: Model, n: int) -> list[dict] | None:
    """The validated ``[dynamics]`` section, or None when the model has none."""
    root = model.root
    if not root.has("dynamics"):
        return None
    dyn = root.table("dynamics")
    dyn.check_keys(["gravity", "links"])
    gravity = dyn.vector("gravity", 3, default=[0.0, 0.0, -9.81])
    rows = dyn.tables("links")
    if len(rows) != n:
        raise dyn.error("links", f"one [[dynamics.links]] table per joint ({n})", f"{len(rows)} tables")
    links = []
    for t in rows:
        t.check_keys(["mass", "com", "inertia", "velocity_limit", "torque_limit"])
        I = t.matrix("inertia", 3, 3)
        _check_inertia(t, I)
        entry = {"mass": t.float("mass", nonnegative=True), "com": t.vector("com", 3), "inertia": I}
        for k in ("velocity_limit", "torque_limit"):
            if t.has(k):
                entry[k] = t.float(k, positive=True)
        links.append(entry)
    return [{"gravity": gravity}] + links


def _check_inertia(t: Table, I: list[list[float]]) -> None:
    import numpy as np
    A = np.array(I)
    if not np.allclose(A, A.T, rtol=0, atol=1e-12 * max(1.0, abs(A).max())):
        raise t.error("inertia", "a symmetric 3x3 matrix", I)
    ev = np.linalg.eigvalsh(A)
    tol = 1e-9 * max(1.0, abs(ev).max())
    # Only positive semi-definiteness: published effective inertias (PUMA 560 link 1) can break the
    # triangle inequality of a single rigid body.
    if ev.min() < -tol:
        raise t.error("inertia", "a positive semi-definite inertia tensor", [float(e) for e in ev])


def _joint_frames(convention: str, joints: list[dict]):
    """Per joint: (P_i, Y_i) with body frame B_i = B_{i-1} P_i Z(q_i) and DH frame i = B_i Y_i.

    Joint i moves about (revolute) or along (prismatic) z of B_i through its origin; B_0 is the base frame.
    Modified DH: P_i = Rx(alpha) Tx(a) Rz(theta) Tz(d), Y_i = I.  Standard DH: the joint moves about z of frame
    i-1, so P_i = Y_{i-1}, Y_i = Rz(theta) Tz(d) Tx(a) Rx(alpha) (the row without its q).
    """
    link = LINKS[convention]
    out, prev_Y = [], sp.eye(4)
    for j in joints:
        fixed = link(j["alpha"], j["a"], j["d"], j["theta"])
        if convention == "modified":
            out.append((fixed, sp.eye(4)))
        else:
            out.append((prev_Y, fixed))
            prev_Y = fixed
    return out


def rnea(convention: str, joints: list[dict], base: sp.Matrix, q, qd, qdd, P: sp.Matrix, gravity,
         scale) -> sp.Matrix:
    """Joint torques of the chain by recursive Newton–Euler, in N m / N (see the module docstring)."""
    n = len(joints)
    frames = _joint_frames(convention, joints)
    ez = sp.Matrix([0, 0, 1])
    Rb, _ = _split(base)
    w = sp.zeros(3, 1)
    dw = sp.zeros(3, 1)
    a = -(Rb.T * sp.Matrix(gravity)) / scale      # base acceleration that reproduces gravity [length/s²]
    rot, pos, forces, moments, coms = [], [], [], [], []
    for i, (j, (Pi, Yi)) in enumerate(zip(joints, frames)):
        R0, p = _split(Pi)
        if j["type"] == "revolute":
            R = R0 * _rot_z(q[i])
        else:
            R, p = R0, p + R0 * ez * q[i]
        Rt = R.T
        a_new = Rt * (a + dw.cross(p) + w.cross(w.cross(p)))
        w_par, dw_par = Rt * w, Rt * dw
        if j["type"] == "revolute":
            w_new = w_par + qd[i] * ez
            dw_new = dw_par + w_par.cross(qd[i] * ez) + qdd[i] * ez
        else:
            w_new, dw_new = w_par, dw_par
            a_new = a_new + 2 * w_new.cross(qd[i] * ez) + qdd[i] * ez
        w, dw, a = w_new, dw_new, a_new
        base_k = P_PER_LINK * i
        m = P[base_k]
        RY, pY = _split(Yi)
        c_F = sp.Matrix(P[base_k + 1:base_k + 4])
        Ixx, Iyy, Izz, Ixy, Ixz, Iyz = (P[base_k + k] for k in range(4, 10))
        I_F = sp.Matrix([[Ixx, Ixy, Ixz], [Ixy, Iyy, Iyz], [Ixz, Iyz, Izz]])
        c = RY * c_F + pY
        I = RY * I_F * RY.T
        a_c = a + dw.cross(c) + w.cross(w.cross(c))
        forces.append(m * a_c)
        moments.append(I * dw + w.cross(I * w))
        rot.append(R)
        pos.append(p)
        coms.append(c)
    tau = sp.zeros(n, 1)
    f_next, n_next = sp.zeros(3, 1), sp.zeros(3, 1)
    for i in reversed(range(n)):
        if i + 1 < n:
            f_child = rot[i + 1] * f_next
            n_child = rot[i + 1] * n_next + pos[i + 1].cross(f_child)
        else:
            f_child, n_child = sp.zeros(3, 1), sp.zeros(3, 1)
        f_i = forces[i] + f_child
        n_i = moments[i] + n_child + coms[i].cross(forces[i])
        if joints[i]["type"] == "revolute":
            tau[i] = n_i[2] * scale**2
        else:
            tau[i] = f_i[2] * scale
        f_next, n_next = f_i, n_i
    return tau


def p_default(links: list[dict]) -> list[float]:
    out = []
    for L in links[1:]:
        I = L["inertia"]
        out += [L["mass"], *L["com"], I[0][0], I[1][1], I[2][2], I[0][1], I[0][2], I[1][2]]
    return out + list(links[0]["gravity"])


def read(model: Model, n: int) -> tuple[list[dict], str] | None:
    """The [dynamics] links and the model's length unit, validated (None without a [dynamics] section)."""
    links = read_links(model, n)
    if links is None:
        return None
    length = model.root.table("units", default={}).str("length", default="m")
    if length not in LENGTH_IN_M:
        raise model.error("units.length", f"one of {sorted(LENGTH_IN_M)} for a model with [dynamics]", length)
    return links, length


def derive(dynamics: tuple[list[dict], str] | None, convention: str, joints: list[dict], base: sp.Matrix,
           q: sp.Matrix):
    """Dynamics functions and manifest metadata of a serial model ([], {} without a [dynamics] section);
    ``dynamics`` is what ``read`` returned."""
    n = len(joints)
    if dynamics is None:
        return [], {}
    links, length = dynamics
    scale = LENGTH_IN_M[length]
    qd = sp.Matrix(sp.symbols(f"qd1:{n + 1}", real=True))
    qdd = sp.Matrix(sp.symbols(f"qdd1:{n + 1}", real=True))
    P = sp.Matrix(sp.symbols(f"p0:{P_PER_LINK * n + 3}", real=True))
    gravity = P[P_PER_LINK * n:]
    zero = sp.zeros(n, 1)
    tau = rnea(convention, joints, base, q, qd, qdd, P, gravity, scale)
    grav = rnea(convention, joints, base, q, zero, zero, P, gravity, scale)
    cor = rnea(convention, joints, base, q, qd, zero, P, [0, 0, 0], scale)
    M = sp.zeros(n, n)
    for k in range(n):
        col = rnea(convention, joints, base, q, zero, sp.eye(n)[:, k], P, [0, 0, 0], scale)
        for i in range(k, n):
            M[i, k] = M[k, i] = col[i]
    units = [("rad" if j["type"] == "revolute" else length) for j in joints]
    tunits = ", ".join(f"tau{i + 1} {'N m' if j['type'] == 'revolute' else 'N'}" for i, j in enumerate(joints))
    q_in = Input("q", q, "joint positions q1..q{} ({})".format(n, ", ".join(units)))
    qd_in = Input("qd", qd, f"joint velocities q1'..q{n}' (per second)")
    qdd_in = Input("qdd", qdd, f"joint accelerations q1''..q{n}'' (per second²)")
    p_in = Input("p", P, f"inertial parameters: per link i (m [kg], cx, cy, cz [{length}], Ixx, Iyy, Izz, Ixy, "
                         f"Ixz, Iyz [kg {length}^2] about the com in DH frame i), then gravity in the base frame "
                         "[m/s^2]; defaults in metadata.dynamics.p_default")
    tau_doc = f"generalised forces ({tunits})"
    functions = [
        Function("inverse_dynamics", "Inverse dynamics tau = M(q) q'' + c(q, q') + g(q) by symbolic RNEA.",
                 (q_in, qd_in, qdd_in, p_in), (Output("tau", tau, tau_doc),)),
        Function("mass_matrix", "Joint-space mass matrix M(q) (symmetric positive definite).",
                 (q_in, p_in), (Output("M", M, f"row-major {n}x{n}, M[i][j] = d tau_i / d q_j'' (SI)"),)),
        Function("coriolis_centrifugal", "Coriolis and centrifugal torques c(q, q') (no gravity).",
                 (q_in, qd_in, p_in), (Output("c", cor, tau_doc),)),
        Function("gravity_torque", "Gravity torques g(q): the torques that hold the arm still at q.",
                 (q_in, p_in), (Output("g", grav, tau_doc),)),
        Function("dynamics_terms", "M(q) and h = c(q, q') + g(q) in one call, for forward dynamics "
                 "q'' = M⁻¹ (tau - h) solved numerically.",
                 (q_in, qd_in, p_in), (Output("M", M, f"row-major {n}x{n} mass matrix (SI)"),
                                       Output("h", cor + grav, tau_doc))),
    ]
    limits = {k: [L.get(k) for L in links[1:]] for k in ("velocity_limit", "torque_limit")}
    meta = {"dynamics": {
        "p_default": p_default(links),
        "p_layout": [f"{nm}{i + 1}" for i in range(n) for nm in P_NAMES] + ["gx", "gy", "gz"],
        "length_in_m": float(scale),
        "velocity_limit": limits["velocity_limit"],
        "torque_limit": limits["torque_limit"],
    }}
    return functions, meta




def pose_functions(q_in: Input, pose: sp.Matrix, length: str) -> list[Function]:
    """``rotation_log3(R)``: a pose error is log3(R_goalᵀ R(q)) composed from it and ``fk_pose`` in CasADi
    (a generated pose_error with the branches over the expanded R(q) costs minutes of CSE for nothing)."""
    R_sym = sp.Matrix(3, 3, sp.symbols("R0:9", real=True))
    return [
        Function("rotation_log3", "Rotation vector w of a rotation matrix (exp([w]x) = R, |w| <= pi); "
                 "branches near the identity and near pi (derive/so3.py).",
                 (Input("R", R_sym, "3x3 rotation matrix, row-major"),),
                 (Output("w", so3.log3(R_sym), "rotation vector, axis times angle", "rad"),)),
    ]
