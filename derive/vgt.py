"""Kind ``vgt``: the triple-octahedron variable-geometry truss of Xu, Tian, Duan & Yang (2001).

Geometry (see docs/vgt.md for how it was read from the paper).  Four triangles
A_iB_iC_i (i = 1 base, 2 and 3 actuated, 4 top) and three octahedra between them.
Every point of an actuated triangle is held by two fixed links to one edge of its
neighbouring fixed triangle, so it turns on a hinge about that edge:

    B2 about A1B1 (angle psi1)    A2 about A1C1 (psi2)    C2 about B1C1 (psi3)
    B3 about B4C4 (theta1)        A3 about A4B4 (theta2)  C3 about A4C4 (theta3)

The six actuators are the sides of A2B2C2 and A3B3C3; the six middle links
m1..m6 = B2B3, B2C3, C2C3, C2A3, A2A3, A2B3 close the loop, eqs (3).

Model file::

    [base]            AB, BC, CA        sides of A1B1C1
    [top]             AB, BC, CA        sides of A4B4C4
    [links.lower]     A1A2 B1B2 C1C2 A1B2 B1C2 C1A2
    [links.middle]    m1 .. m6
    [links.upper]     A3A4 B3B4 C3C4 A3B4 B3C4 C3A4
    [pose]            T = 4x4 rows (pose of the top frame o1x1y1z1 in the base frame oxyz)

Derived functions (inputs: ``pose`` 4x4 row-major, ``angles`` = psi1..3, theta1..3 in rad):
``biquadratic_coefficients`` (the 54 k_ij of eq. 4), ``constraint_residual`` (eqs 3 and Jacobian),
``joint_positions``, ``actuator_lengths``, ``fk_residual`` (forward kinematics Newton system),
``sylvester_x1`` / ``sylvester_x3`` / ``sylvester_x2`` (coefficient arrays of det (11) and its two
siblings, eqs 12-14) and ``bezout_y2`` (the entries of matrix (16)).  The 20x20 matrix (18) and its
degree-128 determinant are never expanded: the runtime assembles (18) numerically from the
coefficient arrays and solves a polynomial eigenvalue problem (runtime/vgt/solver.py).
"""
from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from .model import Model, Table, exact
from .resultant import bezout_matrix, coefficients, sylvester_matrix
from .kinds import header
from .spec import Function, Input, Output, Spec

TABLES = ("base", "top", "links", "pose", "study")
UNITS = {"length": "mm", "angle": "rad"}

LOWER = ("A1A2", "B1B2", "C1C2", "A1B2", "B1C2", "C1A2")
MIDDLE = ("m1", "m2", "m3", "m4", "m5", "m6")
UPPER = ("A3A4", "B3B4", "C3C4", "A3B4", "B3C4", "C3A4")
SIDES = ("AB", "BC", "CA")

# Eqs (3): constraint i joins middle point P (bottom, moved by psi[a]) and Q (top, moved by theta[b]);
# (P, Q, a, b) with A2, B2, C2 -> psi2, psi1, psi3 and A3, B3, C3 -> theta2, theta1, theta3 (0-based).
LOOP = (("B2", "B3", 0, 0), ("B2", "C3", 0, 2), ("C2", "C3", 2, 2),
        ("C2", "A3", 2, 1), ("A2", "A3", 1, 1), ("A2", "B3", 1, 0))
# Actuators l1..l6: the sides of A2B2C2 and A3B3C3.
ACTUATORS = (("A2", "B2"), ("B2", "C2"), ("C2", "A2"), ("A3", "B3"), ("B3", "C3"), ("C3", "A3"))
POINTS = ("A2", "B2", "C2", "A3", "B3", "C3")

# Half-angle substitution: 1, cos, sin of an angle times (1 + x**2) as coefficients of [x**2, x, 1].
HALF_ANGLE = sp.Matrix([[1, 0, 1], [-1, 0, 1], [0, 2, 0]])


@dataclass(frozen=True)
class Geometry:
    """Exact lengths read from the model file (model units)."""

    base: dict      # AB, BC, CA of A1B1C1
    top: dict       # AB, BC, CA of A4B4C4
    lower: dict     # LOWER -> length
    middle: tuple   # m1..m6
    upper: dict     # UPPER -> length


@dataclass(frozen=True)
class Hinge:
    """A point turning about a triangle edge: P(angle) = foot + radius (cos(angle) n + sin(angle) z)."""

    foot: sp.Matrix     # 3x1, in the triangle's frame
    normal: sp.Matrix   # in-plane unit normal to the edge: direction of angle 0
    radius: sp.Expr

    def at(self, c, s) -> sp.Matrix:
        return self.foot + self.radius * (c * self.normal + s * sp.Matrix([0, 0, 1]))

    def trig_parts(self):
        """(constant, cos part, sin part) of the position."""
        return self.foot, self.radius * self.normal, self.radius * sp.Matrix([0, 0, 1])


def _positive(t: Table, key: str) -> sp.Expr:
    return exact(t.float(key, positive=True))


def read_geometry(model: Model) -> Geometry:
    root = model.root
    base, top = root.table("base"), root.table("top")
    for t in (base, top):
        t.check_keys(SIDES)
    links = root.table("links")
    links.check_keys(["lower", "middle", "upper"])
    lo, mi, up = links.table("lower"), links.table("middle"), links.table("upper")
    lo.check_keys(LOWER)
    mi.check_keys(MIDDLE)
    up.check_keys(UPPER)
    g = Geometry({k: _positive(base, k) for k in SIDES}, {k: _positive(top, k) for k in SIDES},
                 {k: _positive(lo, k) for k in LOWER}, tuple(_positive(mi, k) for k in MIDDLE),
                 {k: _positive(up, k) for k in UPPER})
    for name, t, s in (("base", base, g.base), ("top", top, g.top)):
        a, b, c = s["AB"], s["BC"], s["CA"]
        if not (a < b + c and b < c + a and c < a + b):
            raise t.error("AB", "triangle sides AB, BC, CA that satisfy the strict triangle inequality",
                          [float(a), float(b), float(c)])
    for table, d, (u, v, edge) in ((lo, g.lower, ("A1B2", "B1B2", g.base["AB"])),
                                   (lo, g.lower, ("C1A2", "A1A2", g.base["CA"])),
                                   (lo, g.lower, ("B1C2", "C1C2", g.base["BC"])),
                                   (up, g.upper, ("B3B4", "B3C4", g.top["BC"])),
                                   (up, g.upper, ("A3A4", "A3B4", g.top["AB"])),
                                   (up, g.upper, ("C3C4", "C3A4", g.top["CA"]))):
        if not (d[u] + d[v] > edge and abs(d[u] - d[v]) < edge):
            raise table.error(u, f"links {u}, {v} long enough to form a triangle with their edge {float(edge)}",
                              [float(d[u]), float(d[v])])
    return g


def _hinge(U: sp.Matrix, V: sp.Matrix, W: sp.Matrix, lu, lv, inward: bool) -> Hinge:
    """Hinge of a point held by links lu (to U) and lv (to V) about edge UV of triangle UVW (plane z = 0).

    The foot of the perpendicular divides UV at s = (lu^2 - lv^2 + d^2) / 2d from U; angle 0 points
    into the triangle (towards W) when ``inward``, away from it otherwise.
    """
    d = sp.sqrt(((V - U).T * (V - U))[0])
    e = (V - U) / d
    s = (lu**2 - lv**2 + d**2) / (2 * d)
    n = sp.Matrix([-e[1], e[0], 0])
    if ((W - U).T * n)[0].evalf() < 0:
        n = -n
    if not inward:
        n = -n
    return Hinge((U + s * e).applyfunc(sp.radsimp), n.applyfunc(sp.radsimp), sp.sqrt(lu**2 - s**2))


def _triangle(first_edge, second_side, third_side, offset) -> tuple[sp.Matrix, sp.Matrix, sp.Matrix]:
    """Vertices U, V, W: U at (-offset, 0), V along +x, W on the +y side; |UV| = first_edge, |UW|, |VW|."""
    U = sp.Matrix([-offset, 0, 0])
    V = sp.Matrix([first_edge - offset, 0, 0])
    cos_u = (first_edge**2 + second_side**2 - third_side**2) / (2 * first_edge * second_side)
    W = U + second_side * sp.Matrix([cos_u, sp.sqrt(1 - cos_u**2), 0])
    return U, V, W.applyfunc(sp.radsimp)


def hinges(g: Geometry) -> dict[str, Hinge]:
    """The six hinges: base-frame ones for A2, B2, C2 and top-frame ones for A3, B3, C3.

    Base frame oxyz: origin O = foot of B2 on A1B1, x along A1 -> B1, C1 on +y, z up (eq. 1).
    Top frame o1x1y1z1: origin O1 = foot of B3 on B4C4, x1 along B4 -> C4, A4 on +y1, z1 = x1 x y1 (eq. 2).
    Angle 0 of B2 and B3 points into their triangle; of A2, C2, A3, C3 out of it (as eqs 1-2 print it).
    """
    lo, up = g.lower, g.upper
    ab = g.base["AB"]
    sb = (lo["A1B2"]**2 - lo["B1B2"]**2 + ab**2) / (2 * ab)
    A1, B1, C1 = _triangle(ab, g.base["CA"], g.base["BC"], sb)
    bc = g.top["BC"]
    st = (up["B3B4"]**2 - up["B3C4"]**2 + bc**2) / (2 * bc)
    B4, C4, A4 = _triangle(bc, g.top["AB"], g.top["CA"], st)
    return {
        "B2": _hinge(A1, B1, C1, lo["A1B2"], lo["B1B2"], inward=True),
        "A2": _hinge(A1, C1, B1, lo["A1A2"], lo["C1A2"], inward=False),
        "C2": _hinge(B1, C1, A1, lo["B1C2"], lo["C1C2"], inward=False),
        "B3": _hinge(B4, C4, A4, up["B3B4"], up["B3C4"], inward=True),
        "A3": _hinge(B4, A4, C4, up["A3B4"], up["A3A4"], inward=False),
        "C3": _hinge(C4, A4, B4, up["C3C4"], up["C3A4"], inward=False),
    }


def triangles(g: Geometry) -> dict[str, sp.Matrix]:
    """A1, B1, C1 (base frame) and A4, B4, C4 (top frame), for pictures."""
    lo, up = g.lower, g.upper
    ab, bc = g.base["AB"], g.top["BC"]
    A1, B1, C1 = _triangle(ab, g.base["CA"], g.base["BC"], (lo["A1B2"]**2 - lo["B1B2"]**2 + ab**2) / (2 * ab))
    B4, C4, A4 = _triangle(bc, g.top["AB"], g.top["CA"], (up["B3B4"]**2 - up["B3C4"]**2 + bc**2) / (2 * bc))
    return {"A1": A1, "B1": B1, "C1": C1, "A4": A4, "B4": B4, "C4": C4}


# Which angle moves each point: A2, B2, C2 -> psi2, psi1, psi3; A3, B3, C3 -> theta2, theta1, theta3.
ANGLE_OF = {"B2": 0, "A2": 1, "C2": 2, "B3": 3, "A3": 4, "C3": 5}


def joint_positions_eq12(g: Geometry, pose: sp.Matrix, angles: sp.Matrix) -> dict[str, sp.Matrix]:
    """Eqs (1)-(2): A2, B2, C2 from psi1..3 (base frame) and A3, B3, C3 from theta1..3 and T."""
    h = hinges(g)
    R, t = pose[:3, :3], pose[:3, 3]
    out = {}
    for p in POINTS:
        a = angles[ANGLE_OF[p]]
        local = h[p].at(sp.cos(a), sp.sin(a))
        out[p] = local if p.endswith("2") else R * local + t
    return out


def constraints_eq3(g: Geometry, pose: sp.Matrix, angles: sp.Matrix) -> sp.Matrix:
    """Eqs (3) as distances minus link lengths, |Q - P| - m_i (model units)."""
    X = joint_positions_eq12(g, pose, angles)
    return sp.Matrix([sp.sqrt(((X[q] - X[p]).T * (X[q] - X[p]))[0]) - g.middle[i]
                      for i, (p, q, _, _) in enumerate(LOOP)])


def biquadratics_eq4(g: Geometry, pose: sp.Matrix) -> sp.Matrix:
    """Eq (4): the 6x9 matrix of k_ij; row i gives sum k_ij x^a y^b over [x2y2, x2y, x2, xy2, xy, x, y2, y, 1].

    |Q - P|^2 - m^2 is written with (1, cos, sin) of both angles, using that R is a rotation
    (|R q| = |q|) and cos^2 + sin^2 = 1 in each hinge, so it is bilinear: G[a, b] (1, c, s)_a (1, c, s)_b.
    Multiplying by (1 + x^2)(1 + y^2) with x = tan(psi/2), y = tan(theta/2) gives K = S^T G S.
    """
    h = hinges(g)
    R, t = pose[:3, :3], pose[:3, 3]
    dot = lambda u, v: (u.T * v)[0]
    rows = []
    for i, (p, q, _, _) in enumerate(LOOP):
        P0, P1, P2 = h[p].trig_parts()
        Q0, Q1, Q2 = h[q].trig_parts()
        RQ0, RQ1, RQ2 = R * Q0, R * Q1, R * Q2
        d0 = t - P0              # Q - P = d0 + R Q0 + c_t RQ1 + s_t RQ2 - c_p P1 - s_p P2
        G = sp.zeros(3, 3)
        G[0, 0] = (dot(d0, d0) + 2 * dot(d0, RQ0) + dot(Q0, Q0) + dot(Q1, Q1) + dot(P1, P1)
                   - g.middle[i]**2)
        G[0, 1] = 2 * dot(d0, RQ1) + 2 * dot(Q0, Q1)
        G[0, 2] = 2 * dot(d0, RQ2) + 2 * dot(Q0, Q2)
        G[1, 0] = -2 * dot(d0 + RQ0, P1)
        G[2, 0] = -2 * dot(d0 + RQ0, P2)
        G[1, 1], G[1, 2] = -2 * dot(P1, RQ1), -2 * dot(P1, RQ2)
        G[2, 1], G[2, 2] = -2 * dot(P2, RQ1), -2 * dot(P2, RQ2)
        K = HALF_ANGLE.T * G * HALF_ANGLE
        rows.append([sp.expand(K[a, b]) for a in range(3) for b in range(3)])
    return sp.Matrix(rows)


def biquadratic(k_row, x, y) -> sp.Expr:
    """One equation of (4) from its nine coefficients."""
    return sum(k_row[3 * a + b] * x**(2 - a) * y**(2 - b) for a in range(3) for b in range(3))


# Unknowns of eq (4): x_i = tan(psi_i / 2), y_i = tan(theta_i / 2); equation i couples (x, y) below.
X1, X2, X3, Y1, Y2, Y3 = sp.symbols("x1 x2 x3 y1 y2 y3")
PAIRS = ((X1, Y1), (X1, Y3), (X3, Y3), (X3, Y2), (X2, Y2), (X2, Y1))


def sylvester_eq11(k: sp.Matrix, first: int, x: sp.Symbol) -> sp.Matrix:
    """Eq (11): the 4x4 Sylvester matrix of equations ``first`` and ``first+1`` of (4), both quadratic in x.

    (first=0, x1) is the paper's (11); (2, x3) and (4, x2) give (13) and (14) the same way.
    """
    f = biquadratic(k.row(first), *PAIRS[first])
    g = biquadratic(k.row(first + 1), *PAIRS[first + 1])
    return sylvester_matrix(f, g, x, 2, 2)


def bezout_eq16(r13: sp.Expr, r14: sp.Expr) -> sp.Matrix:
    """Eq (16): the 4x4 Bezout-Cayley matrix of the quartics (13) and (14) in y2."""
    return bezout_matrix(r13, r14, Y2, 4)


def sylvester_eq18(p17: sp.Expr, q12: sp.Expr) -> sp.Matrix:
    """Eq (18): the 20x20 Sylvester matrix in y1 of (17) (degree 16) and (12) (degree 4); det is in y3 only."""
    return sylvester_matrix(p17, q12, Y1, 16, 4)


def coefficient_array(f: sp.Expr, u: sp.Symbol, v: sp.Symbol, du: int, dv: int) -> sp.Matrix:
    """c[i, j] = coefficient of u**i v**j (ascending powers) of a polynomial in u, v."""
    p = sp.Poly(sp.expand(f), u, v)
    return sp.Matrix(du + 1, dv + 1, lambda i, j: p.coeff_monomial(u**i * v**j))


def _pose_symbols() -> sp.Matrix:
    return sp.Matrix(4, 4, sp.symbols("T0:16", real=True))


def _body_twist(pose: sp.Matrix, xi) -> sp.Matrix:
    """First-order pose perturbation T (I + [w]x, v) with xi = (v, w) in the top frame."""
    v, w = xi[:3], xi[3:]
    E = sp.Matrix([[1, -w[2], w[1], v[0]], [w[2], 1, -w[0], v[1]], [-w[1], w[0], 1, v[2]], [0, 0, 0, 1]])
    return pose * E


def derive(model: Model) -> Spec:
    g = read_geometry(model)
    length = model.units(UNITS)["length"]
    pose_rows = model.root.table("pose").matrix("T", 4, 4)
    T = _pose_symbols()
    ang = sp.Matrix(sp.symbols("psi1 psi2 psi3 theta1 theta2 theta3", real=True))
    k = sp.Matrix(6, 9, sp.symbols("k0:54", real=True))
    L = sp.Matrix(sp.symbols("l1:7", real=True))
    pose_in = Input("pose", T, "pose T of the top frame o1x1y1z1 in the base frame oxyz, 4x4 row-major "
                    "(rotation part must be a rotation)", length)
    ang_in = Input("angles", ang, "psi1, psi2, psi3, theta1, theta2, theta3", "rad")
    k_in = Input("k", k, "the 54 k_ij of eq. (4), 6x9 (possibly after a change of half-angle variables)",
                 f"{length}^2")

    X = joint_positions_eq12(g, T, ang)
    residual = constraints_eq3(g, T, ang)
    local = joint_positions_eq12(g, sp.eye(4), ang)     # A3B3C3 in its own frame: lengths do not need T
    lengths = sp.Matrix([sp.sqrt(((local[b] - local[a]).T * (local[b] - local[a]))[0]) for a, b in ACTUATORS])

    xi = sp.symbols("xi0:6", real=True)
    moved = constraints_eq3(g, _body_twist(T, xi), ang)
    J_pose = moved.jacobian(xi).subs({s: 0 for s in xi})
    fk_res = sp.Matrix.vstack(residual, lengths - L)
    fk_jac = sp.Matrix.vstack(sp.Matrix.hstack(residual.jacobian(ang), J_pose),
                              sp.Matrix.hstack(lengths.jacobian(ang), sp.zeros(6, 6)))

    # Eqs (11)-(14) and (16) over the k_ij as coefficient arrays (ascending powers).
    q12 = sylvester_eq11(k, 0, X1).det(method="berkowitz")     # in y1, y3
    r13 = sylvester_eq11(k, 2, X3).det(method="berkowitz")     # in y2, y3
    r14 = sylvester_eq11(k, 4, X2).det(method="berkowitz")     # in y2, y1
    c13 = sp.Matrix(5, 5, sp.symbols("a0:25", real=True))      # r13 as c13[i, j] y2^i y3^j
    c14 = sp.Matrix(5, 5, sp.symbols("b0:25", real=True))      # r14 as c14[i, j] y2^i y1^j
    poly13 = sum(c13[i, j] * Y2**i * Y3**j for i in range(5) for j in range(5))
    poly14 = sum(c14[i, j] * Y2**i * Y1**j for i in range(5) for j in range(5))
    B = bezout_eq16(poly13, poly14)
    bez = sp.Matrix(16, 25, lambda e, c: coefficient_array(B[e // 4, e % 4], Y1, Y3, 4, 4)[c // 5, c % 5])

    functions = (
        Function("biquadratic_coefficients", "The 54 coefficients k_ij of the six biquadratics, eq. (4); row i: "
                 "[x2y2, x2y, x2, xy2, xy, x, y2, y, 1] with (x, y) = (x1,y1), (x1,y3), (x3,y3), (x3,y2), (x2,y2), "
                 "(x2,y1), x = tan(psi/2), y = tan(theta/2).",
                 (pose_in,), (Output("k", biquadratics_eq4(g, T), "6x9, row-major", f"{length}^2"),)),
        Function("constraint_residual", "Eqs (3) as |Q - P| - m_i for the links m1..m6 = B2B3, B2C3, C2C3, "
                 "C2A3, A2A3, A2B3, and their Jacobian with respect to the angles.",
                 (pose_in, ang_in), (Output("residual", residual, "6", length),
                                     Output("jacobian", residual.jacobian(ang), "6x6, row-major",
                                            f"{length}/rad"))),
        Function("joint_positions", "A2, B2, C2, A3, B3, C3 in the base frame, eqs (1)-(2).",
                 (pose_in, ang_in), (Output("points", sp.Matrix([list(X[p]) for p in POINTS]),
                                            "6x3, row-major (one point per row)", length),)),
        Function("actuator_lengths", "l1..l6 = A2B2, B2C2, C2A2, A3B3, B3C3, C3A3 (the actuated triangles' sides).",
                 (ang_in,), (Output("lengths", lengths, "6", length),)),
        Function("fk_residual", "Forward kinematics as 12 equations in (angles, pose): eqs (3) and "
                 "l_i(angles) - lengths_i; Jacobian columns: 6 angles, then the top-frame twist (v, w) of a "
                 "pose update T <- T exp(xi).",
                 (pose_in, ang_in, Input("target", L, "wanted actuator lengths l1..l6", length)),
                 (Output("residual", fk_res, "12", length),
                  Output("jacobian", fk_jac, "12x12, row-major", f"{length}/rad, 1"))),
        Function("sylvester_x1", "Coefficients of det of the 4x4 Sylvester matrix (11) (x1 eliminated from "
                 "equations 1-2 of (4)), eq. (12): q[i, j] multiplies y1^i y3^j.",
                 (k_in,), (Output("q", coefficient_array(q12, Y1, Y3, 4, 4), "5x5", f"{length}^8"),)),
        Function("sylvester_x3", "Eq. (13): det of the Sylvester matrix of equations 3-4 of (4) in x3; "
                 "c[i, j] multiplies y2^i y3^j.",
                 (k_in,), (Output("r13", coefficient_array(r13, Y2, Y3, 4, 4), "5x5", f"{length}^8"),)),
        Function("sylvester_x2", "Eq. (14): det of the Sylvester matrix of equations 5-6 of (4) in x2; "
                 "c[i, j] multiplies y2^i y1^j.",
                 (k_in,), (Output("r14", coefficient_array(r14, Y2, Y1, 4, 4), "5x5", f"{length}^8"),)),
        Function("bezout_y2", "Entries of the 4x4 Bezout-Cayley matrix (16) of (13) and (14) in y2: row 4*r+c "
                 "is entry (r, c) as a 5x5 array, element 5*i+j multiplying y1^i y3^j.",
                 (Input("r13", c13, "eq. (13) coefficients from sylvester_x3", f"{length}^8"),
                  Input("r14", c14, "eq. (14) coefficients from sylvester_x2", f"{length}^8")),
                 (Output("entries", bez, "16x25", f"{length}^16"),)),
    )
    h = hinges(g)
    tri = triangles(g)
    meta = {
        "pose": [float(v) for row in pose_rows for v in row],
        "middle_links": [float(m) for m in g.middle],
        "hinges": {p: {"foot": [float(v) for v in h[p].foot], "normal": [float(v) for v in h[p].normal],
                       "radius": float(h[p].radius)} for p in POINTS},
        "triangles": {p: [float(v) for v in tri[p]] for p in tri},
        "loop": [[p, q] for p, q, _, _ in LOOP],
        "actuators": [list(a) for a in ACTUATORS],
    }
    return Spec(**header(model), functions=functions, metadata=meta)
