"""Kind ``pinching``: two planar fingers with hemispherical tips pinching a rigid 2-D object under rolling.

After Yoshida, Arimoto and Tahara (2010), derived here from first principles (see docs/pinching.md for the
corrections to the paper).

Frame (the paper's, Fig. 1): x to the right, y downwards, angles positive counter-clockwise *as drawn*, so a
direction at angle a has coordinates d(a) = (cos a, -sin a) and a body turned by a maps a body vector w to
R(a) w with R(a) = [[cos a, sin a], [-sin a, cos a]]; J = R'(0) = [[0, 1], [-1, 0]] turns a vector by +90°.
Finger i has joints q_i (relative angles, base to tip), base point B_i and base angle beta_i: link k points
along d(beta_i + q_i1 + ... + q_ik); the hemispherical tip of radius r_i is centred at the end O_0i of the last
link and turns with the last link, angle p_i = sum(q_i) (+ beta_i).  The object's frame O_m-XY sits at the
object's mass centre (x, y) and is turned by theta.  Finger i touches the object contour c_i(s_i) = (X, Y)(s_i),
an arclength-parametrised curve in the object frame; its unit tangent b_i = R(theta) c_i'(s_i) =
(sin(theta + theta_i), cos(theta + theta_i)), theta_i = atan2(X', Y'), and its inward normal (into the object)
n_i = iota_i J b_i with iota_i = +1 or -1 given in the model (the paper's finger 1 has +1, finger 2 -1).
Curvature kappa_i = X'' Y' - X' Y'' (= d theta_i / ds).

Generalised coordinates q = (q_1, q_2, x, y, theta), velocities u = q'; the arclength parameters
s = (s_1, s_2) are extra states with the rate ``s_rate``.

Constraints, in this order (rows of A and the multipliers lam = (f_1, f_2, lambda_1, lambda_2)):

* normal contact  Q_i = (O_0i - O_m) . n_i + l_ni + r_i = 0,  l_ni = -iota_i c_i . J c_i'   (eqs (5), (6));
* rolling         rho_i = (v_tip,i - v_obj,i) . b_i = 0, the tangential velocities of the finger-tip material
  point and the object material point at the contact (eqs (10), (15) -> Pfaffian (22), (23)); it integrates to
  Rbar_i = iota_i r_i (theta + theta_i - p_i) + s_i + T_i = const (eqs (12), (20));
* and, maintained through ``s_rate``, tangency T_i = (O_0i - P_i) . b_i = 0 (the tip centre lies on the
  normal through the contact point P_i = O_m + R(theta) c_i(s_i); eqs (8), (9), (16), (17)).

Sign conventions of the multipliers (the one place they are written down): the dynamics are

    M(q) u' = F(q, u) + tau - A(q, s)ᵀ (f_1, f_2, lambda_1, lambda_2)

(see derive/lagrange.py).  Then f_i is the normal force finger i presses onto the object with, along n_i:
f_i > 0 while finger i pushes, f_i <= 0 means the contact would open.  lambda_i is the tangential (friction)
force finger i exerts on the object along b_i (the direction of increasing s_i).  The object feels
f_i n_i + lambda_i b_i at P_i; finger i feels the opposite at its tip.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import mpmath
import sympy as sp

from . import lagrange
from .model import Model, Table, exact
from .kinds import header
from .spec import Function, Input, Output, Spec

TABLES = ("fingers", "object", "control", "simulation")
UNITS = {"length": "m", "mass": "kg", "time": "s", "angle": "rad", "force": "N"}
MAX_Q = 16                 # MG_PINCHING_MAX_Q of runtime/c/pinching_sim.h: finger joints + 3 object coordinates
# upper bounds of [simulation] entries (s, 1/s, or relative), so a typo cannot ask for years of simulated time
SIM_MAXIMA = {"duration": 3600.0, "step": 1.0, "rtol": 1.0, "atol": 1.0}

J = sp.Matrix([[0, 1], [-1, 0]])


def rot(a) -> sp.Matrix:
    """The paper's rotation by a (counter-clockwise as drawn with y down)."""
    return sp.Matrix([[sp.cos(a), sp.sin(a)], [-sp.sin(a), sp.cos(a)]])


def direction(a) -> sp.Matrix:
    return rot(a) * sp.Matrix([1, 0])


@dataclass
class Contour:
    X: sp.Expr           # in the symbol S
    Y: sp.Expr
    inward: int          # iota: inward normal = iota J c'
    s0: sp.Expr
    span: tuple[float, float]
    adjust: bool = True  # may the initialisation move s_i(0)


@dataclass
class Finger:
    base: sp.Matrix
    base_angle: sp.Expr
    lengths: list[sp.Expr]
    masses: list[sp.Expr]
    link_radius: sp.Expr
    tip_radius: sp.Expr
    q0: list[sp.Expr]
    adjust: list[bool]
    contour: Contour


S = sp.Symbol("s")
FINGER_KEYS = ["base", "base_angle", "links", "link_radius", "tip_radius", "q0", "adjust", "contour"]
CONTOUR_KEYS = ["X", "Y", "inward", "s0", "span", "adjust"]


def _arclength_check(t: Table, X: sp.Expr, Y: sp.Expr, span: tuple[float, float]) -> None:
    """Refuse a contour that is not parametrised by arclength: |c'(s)| = 1 symbolically or at 41 samples."""
    speed2 = sp.diff(X, S) ** 2 + sp.diff(Y, S) ** 2
    if sp.simplify(speed2 - 1) == 0:
        return
    f = sp.lambdify(S, speed2, "mpmath")
    with mpmath.workdps(30):
        for k in range(41):
            s = mpmath.mpf(span[0]) + (mpmath.mpf(span[1]) - span[0]) * k / 40
            v = f(s)
            if not (abs(v - 1) < 1e-12):
                dev = float(mpmath.sqrt(abs(v)) - 1)
                raise t.error("X", "a curve parametrised by arclength, |c'(s)| = 1 to 1e-12 "
                              f"(|c'({float(s):.6g})| - 1 = {dev:.3e})",
                              f"X = {t.raw('X')!r}, Y = {t.raw('Y')!r}")


SMOOTH_ORDER = 3   # the dynamics use c' and c'' (curvature); the exact Jacobian also the third derivative


def _smooth_on_span(t: Table, key: str, e: sp.Expr, span: tuple[float, float]) -> sp.Expr:
    """``e`` with every abs(a) replaced by a or -a where a keeps one sign on ``span`` (checked at 401 points), so
    that its first SMOOTH_ORDER derivatives exist there; otherwise a located error (a contour must be smooth on
    the range the contact can use)."""
    samples = [mpmath.mpf(span[0]) + (mpmath.mpf(span[1]) - span[0]) * k / 400 for k in range(401)]

    def signed(arg):
        f = sp.lambdify(S, arg, "mpmath")
        with mpmath.workdps(30):
            vals = [mpmath.mpmathify(f(s)) for s in samples]
        real = [mpmath.re(v) if mpmath.im(v) == 0 else mpmath.mpf(0) for v in vals]
        if all(v > 0 for v in real):
            return arg
        if all(v < 0 for v in real):
            return -arg
        k = next(i for i, v in enumerate(real) if not v * real[0] > 0)
        raise t.error(key, f"a contour smooth on span {list(span)}: abs({arg}) has a kink near s = "
                      f"{float(samples[k]):.4g} (its argument changes sign or vanishes there)", t.raw(key))

    e = e.replace(sp.Abs, signed)
    d = e
    for order in range(1, SMOOTH_ORDER + 1):
        d = sp.diff(d, S)
        bad = d.atoms(sp.Derivative, sp.Subs, sp.sign, sp.Heaviside, sp.DiracDelta, sp.Abs, sp.Piecewise)
        if bad:
            raise t.error(key, f"a contour with {SMOOTH_ORDER} derivatives in s (derivative {order} contains "
                          f"{sorted(map(str, bad))[0]})", t.raw(key))
    return e


def read_contour(t: Table) -> Contour:
    t.check_keys(CONTOUR_KEYS)
    X, Y = t.expr("X", {"s": S}), t.expr("Y", {"s": S})
    span = tuple(t.vector("span", 2))
    if not span[0] < span[1]:
        raise t.error("span", "[s_min, s_max] with s_min < s_max", list(span))
    inward = t.int("inward")
    if inward not in (-1, 1):
        raise t.error("inward", "+1 (inward normal J c') or -1 (inward normal -J c')", inward)
    s0 = t.expr("s0", {})
    if not span[0] <= float(s0) <= span[1]:
        raise t.error("s0", f"a value inside span {list(span)}", float(s0))
    X, Y = _smooth_on_span(t, "X", X, span), _smooth_on_span(t, "Y", Y, span)
    _arclength_check(t, X, Y, span)
    return Contour(X, Y, inward, s0, span, t.bool("adjust", True))


def read_finger(t: Table) -> Finger:
    t.check_keys(FINGER_KEYS)
    base = sp.Matrix([exact(v) for v in t.vector("base", 2)])
    links = t.tables("links")
    lengths, masses = [], []
    for lt in links:
        lt.check_keys(["length", "mass"])
        lengths.append(exact(lt.float("length", positive=True)))
        masses.append(exact(lt.float("mass", positive=True)))
    n = len(links)
    q0t = t.raw("q0")
    if not isinstance(q0t, list) or len(q0t) != n:
        raise t.error("q0", f"an array of {n} initial joint angles (one per link)", q0t)
    qt = Table(t.model, t.key("q0"), q0t)
    q0 = [qt.expr(k, {}) for k in range(n)]
    adjust = t.raw("adjust", [True] * n)
    if not isinstance(adjust, list) or len(adjust) != n or not all(isinstance(a, bool) for a in adjust):
        raise t.error("adjust", f"an array of {n} booleans (joints the initialisation may move)", adjust)
    return Finger(base, t.expr("base_angle", {}), lengths, masses,
                  exact(t.float("link_radius", nonnegative=True)), exact(t.float("tip_radius", positive=True)),
                  q0, adjust, read_contour(t.table("contour")))


class System:
    """Every symbolic quantity of a two-finger pinching model."""

    def __init__(self, fingers: list[Finger], mass, inertia):
        self.fingers = fingers
        self.n = [len(f.lengths) for f in fingers]
        self.qf = [sp.Matrix([sp.Symbol(f"q{i + 1}{k + 1}") for k in range(n)]) for i, n in enumerate(self.n)]
        x, y, th = sp.symbols("x y theta")
        self.q = sp.Matrix([*self.qf[0], *self.qf[1], x, y, th])
        self.u = sp.Matrix([sp.Symbol(f"d{v}") for v in self.q])
        self.s = sp.Matrix(sp.symbols("s1 s2"))
        self.x, self.y, self.theta = x, y, th
        om = sp.Matrix([x, y])
        q, u = list(self.q), self.u
        kinetic = (mass * (u[-3] ** 2 + u[-2] ** 2) + inertia * u[-1] ** 2) / 2
        self.joints, self.tip, self.p, self.jac = [], [], [], []
        for i, f in enumerate(fingers):
            pts, ang = [f.base], f.base_angle
            for k, (l, m) in enumerate(zip(f.lengths, f.masses)):
                ang = ang + self.qf[i][k]
                com = pts[-1] + l / 2 * direction(ang)
                pts.append(pts[-1] + l * direction(ang))
                vcom = com.jacobian(q) * u
                omega = (sp.Matrix([ang]).jacobian(q) * u)[0]
                icom = m * (l ** 2 / 12 + f.link_radius ** 2 / 4)  # solid cylinder about a transverse axis
                kinetic += (m * (vcom.T * vcom)[0] + icom * omega ** 2) / 2
            self.joints.append(pts)
            self.tip.append(pts[-1])
            self.p.append(sum(self.qf[i]))
            self.jac.append(pts[-1].jacobian(list(self.qf[i])))
        self.kinetic = kinetic
        # contact geometry
        self.c, self.cp, self.kappa, self.thc = [], [], [], []
        self.b, self.nrm, self.P, self.ln, self.lb = [], [], [], [], []
        self.Q, self.T, self.rho, self.Rbar = [], [], [], []
        R = rot(th)
        for i, f in enumerate(fingers):
            si, ct = self.s[i], f.contour
            c = sp.Matrix([ct.X, ct.Y]).subs(S, si)
            cp = c.diff(si)
            cpp = cp.diff(si)
            b = R * cp
            n = ct.inward * J * b
            P = om + R * c
            ln = -ct.inward * (c.T * J * cp)[0]
            lb = (c.T * cp)[0]
            r = f.tip_radius
            self.c.append(c), self.cp.append(cp)
            self.kappa.append(cpp[0] * cp[1] - cp[0] * cpp[1])
            self.thc.append(sp.atan2(cp[0], cp[1]))
            self.b.append(b), self.nrm.append(n), self.P.append(P), self.ln.append(ln), self.lb.append(lb)
            self.Q.append(((self.tip[i] - om).T * n)[0] + ln + r)
            self.T.append(((self.tip[i] - P).T * b)[0])
            # material velocities at the contact: finger tip body (angle p_i) at O_0i + r n_i, object at P_i
            pdot = (sp.Matrix([self.p[i]]).jacobian(q) * u)[0]
            v_tip = self.tip[i].jacobian(q) * u + pdot * J * (r * n)
            v_obj = om.jacobian(q) * u + u[-1] * J * (R * c)
            self.rho.append(((v_tip - v_obj).T * b)[0])
            self.Rbar.append(ct.inward * r * (th + self.thc[i] - self.p[i]) + si + self.T[i])

    def rows(self) -> sp.Matrix:
        """A(q, s): rows dQ_1/dq, dQ_2/dq (at fixed s), then the rolling rows."""
        return lagrange.holonomic_rows(self.Q, self.q).col_join(lagrange.velocity_rows(self.rho, self.u))

    def s_rate_paper(self) -> sp.Matrix:
        """Eq. (31) corrected: s_i' = iota_i r_i (p_i' - theta') / (1 + iota_i r_i kappa_i)."""
        out = []
        for i, f in enumerate(self.fingers):
            io, r = f.contour.inward, f.tip_radius
            pdot = (sp.Matrix([self.p[i]]).jacobian(list(self.q)) * self.u)[0]
            out.append(io * r * (pdot - self.u[-1]) / (1 + io * r * self.kappa[i]))
        return sp.Matrix(out)

    def s_rate(self, gain) -> sp.Matrix:
        """(31) corrected plus ``gain`` * T_i / (1 + iota r kappa), which makes T_i' = -gain T_i."""
        base = self.s_rate_paper()
        return sp.Matrix([base[i] + gain * self.T[i] / (1 + f.contour.inward * f.tip_radius * self.kappa[i])
                          for i, f in enumerate(self.fingers)])


def _simplify_matrix(m: sp.Matrix) -> sp.Matrix:
    memo: dict[sp.Expr, sp.Expr] = {}   # the trigonometric sums recur across entries: 70 calls, 19 distinct
    return m.applyfunc(lambda e: _trigsimp_by_coefficient(e, memo))


def _trigsimp_by_coefficient(e: sp.Expr, memo: dict) -> sp.Expr:
    """trigsimp of the expanded entry, one monomial of the parameters (masses, lengths) at a time: the
    trigonometric sum multiplying each monomial is small, where trigsimp of the whole entry spends tens of
    seconds factoring polynomials in all the parameters. ``memo``: the sums already simplified."""
    if e == 0:
        return e
    groups: dict[sp.Expr, list[sp.Expr]] = {}
    for term in sp.Add.make_args(sp.expand(e)):
        factors = sp.Mul.make_args(term)
        inner = [f for f in factors if f.is_Number or f.has(sp.sin, sp.cos)]
        groups.setdefault(sp.Mul(*[f for f in factors if f not in inner]), []).append(sp.Mul(*inner))

    def simplified(v):
        key = sp.Add(*v)
        if key not in memo:
            memo[key] = sp.trigsimp(key)
        return memo[key]
    return sp.Add(*[k * simplified(v) for k, v in groups.items()])


def derive(model: Model) -> Spec:
    root = model.root
    ftabs = root.tables("fingers")
    if len(ftabs) != 2:
        raise root.error("fingers", "exactly two [[fingers]] tables (a pinching pair)", f"{len(ftabs)} tables")
    for t in ftabs:   # bound the size before anything is derived
        links = t.raw("links", [])
        if isinstance(links, list) and len(links) > MAX_Q - 4:
            raise t.error("links", f"at most {MAX_Q - 4} links per finger (the C runtime's MG_PINCHING_MAX_Q = "
                                   f"{MAX_Q} coordinates, 3 of them the object's)", f"{len(links)} links")
    fingers = [read_finger(t) for t in ftabs]
    if sum(len(f.lengths) for f in fingers) + 3 > MAX_Q:
        raise root.error("fingers", f"at most {MAX_Q - 3} finger joints in all (MG_PINCHING_MAX_Q = {MAX_Q})",
                         sum(len(f.lengths) for f in fingers))
    ob = root.table("object")
    ob.check_keys(["mass", "inertia", "x0", "y0", "theta0", "adjust"])
    mass, inertia = exact(ob.float("mass", positive=True)), ob.expr("inertia", {})
    if not float(inertia) > 0:
        raise ob.error("inertia", "a positive moment of inertia (kg m^2)", float(inertia))
    obj0 = [ob.expr(k, {}) for k in ("x0", "y0", "theta0")]
    obj_adjust = ob.raw("adjust", [False, False, False])
    if not isinstance(obj_adjust, list) or len(obj_adjust) != 3 or not all(isinstance(a, bool) for a in obj_adjust):
        raise ob.error("adjust", "an array of 3 booleans (x, y, theta)", obj_adjust)
    ctl = root.table("control")
    ctl.check_keys(["f_d", "damping", "gamma"])
    f_d = exact(ctl.float("f_d", positive=True))
    damping = [exact(v) for v in ctl.vector("damping", 2)]
    gamma = [exact(v) for v in ctl.vector("gamma", 2)]
    if min(damping) < 0 or min(gamma) <= 0:
        raise ctl.error("gamma", "damping >= 0 and gamma > 0", [float(v) for v in (*damping, *gamma)])
    sim = root.table("simulation")
    sim_keys = ["duration", "alpha", "beta", "adaptive_alpha", "adaptive_beta", "tangency_gain", "step", "rtol",
                "atol"]
    sim.check_keys(sim_keys)
    sim_meta = {k: sim.float(k, positive=True, maximum=SIM_MAXIMA.get(k, 1e6)) for k in sim_keys}

    sysm = System(fingers, mass, inertia)
    q, u, s = sysm.q, sysm.u, sysm.s
    nq = len(q)
    A = sysm.rows()
    sdot = sysm.s_rate(exact(sim_meta["tangency_gain"]))
    # M once, with the lengths, masses and radii as the symbols of the input p (the parametrised functions need
    # that form); this model's M is it at the model's values (one trigsimp pass instead of two)
    sym_sysm, M_sym, values = _symbolic_mass_matrix(fingers, mass, inertia)
    M = M_sym.xreplace(values)
    kin = (u.T * M * u)[0] / 2
    F = lagrange.forcing(kin, q, u)
    bias = lagrange.bias(A, q, u, slow=list(zip(s, sdot)))
    p0 = sp.Matrix(sp.symbols("p1_0 p2_0"))
    rbar0 = sp.Matrix(sp.symbols("Rbar1_0 Rbar2_0"))
    k = f_d / (fingers[0].tip_radius + fingers[1].tip_radius)
    d12 = sysm.tip[0] - sysm.tip[1]
    tau, pot = [], k * (d12.T * d12)[0] / 2
    for i, f in enumerate(fingers):
        r = f.tip_radius
        e = sp.ones(sysm.n[i], 1)
        ui = sp.Matrix(u[sum(sysm.n[:i]):sum(sysm.n[:i + 1])])
        tau += list(-damping[i] * ui + (-1) ** (i + 1) * k * sysm.jac[i].T * d12
                    - r * (r * (sysm.p[i] - p0[i]) / gamma[i]) * e)
        pot += r ** 2 * (sysm.p[i] - p0[i]) ** 2 / (2 * gamma[i])
    tau = sp.Matrix(tau + [0, 0, 0])
    Qs, Ts = sp.Matrix(sysm.Q), sp.Matrix(sysm.T)
    residual = Qs.col_join(sp.Matrix(sysm.Rbar) - rbar0).col_join(Ts)
    qs = q.col_join(s)
    contact_jac = Qs.col_join(Ts).jacobian(list(qs))
    points = sp.Matrix([[pt[0], pt[1]] for pts in sysm.joints for pt in pts])
    frame_vecs = lambda vs: sp.Matrix([[v[0], v[1]] for v in vs])

    qdoc = (f"generalised coordinates ({', '.join(map(str, q))}): joint angles in rad, then the object's "
            "mass centre x, y in m and its angle theta in rad")
    I_q = Input("q", q, qdoc, "rad | m")
    I_u = Input("u", u, "generalised velocities q' (same order as q)", "rad/s | m/s")
    I_s = Input("arc", s, "arclength parameters of the two contacts on the object contours", "m")
    I_p0 = Input("p0", p0, "initial tip angles p_i(0) = sum of finger i's joint angles", "rad")
    I_r0 = Input("rbar0", rbar0, "values of the integrated rolling constraints Rbar_i at t = 0", "m")
    fns = [
        Function("mass_matrix", "mass matrix M(q) of fingers and object", (I_q,),
                 (Output("M", M, f"{nq}x{nq} symmetric positive definite", "kg m^2 | kg m | kg"),)),
        Function("forcing", "velocity-product terms F(q, u) of M u' = F + tau - A^T lam", (I_q, I_u),
                 (Output("F", F, "generalised forces", "N m | N"),)),
        Function("constraint_jacobian", "Pfaffian constraint matrix A(q, s): rows Q1, Q2 (normal contact), "
                 "rolling 1, rolling 2", (I_q, I_s), (Output("A", A, f"4x{nq}"),)),
        Function("constraint_bias", "d/dt(A) u including the part through s' and the curvature; "
                 "A u' = -bias on the constraint manifold", (I_q, I_s, I_u),
                 (Output("bias", bias, "4 entries, rows as A", "m/s^2"),)),
        Function("s_rate", "arclength update: eq (31) corrected, plus tangency_gain * T_i / (1 + iota r kappa)",
                 (I_q, I_s, I_u), (Output("sdot", sdot, "s_1', s_2'", "m/s"),)),
        Function("control", "blind-grasping control (33)-(34) as generalised forces (zero on x, y, theta)",
                 (I_q, I_u, I_p0), (Output("tau", tau, f"{nq} generalised forces", "N m"),)),
        Function("constraint_residual", "Q1, Q2 (normal contact), Rbar1-Rbar1(0), Rbar2-Rbar2(0) (integrated "
                 "rolling), T1, T2 (tangency)", (I_q, I_s, I_r0), (Output("phi", residual, "6 residuals", "m"),)),
        Function("contact_jacobian", "d(Q1, Q2, T1, T2)/d(q, s) for consistent initialisation", (I_q, I_s),
                 (Output("G", contact_jac, f"4x{nq + 2}"),)),
        Function("energy", "kinetic energy and the controller's potential (their sum never rises)",
                 (I_q, I_u, I_p0), (Output("kinetic", sp.Matrix([kin]), "1/2 u^T M u", "J"),
                                    Output("potential", sp.Matrix([pot]), "f_d |O1-O2|^2/(2(r1+r2)) + "
                                           "sum r_i^2 (p_i-p_i(0))^2/(2 gamma_i)", "J"))),
        Function("dynamics_terms", "everything one KKT evaluation needs, with shared subexpressions: M, "
                 "F + tau, A, bias, the six constraint residuals, s' and the controller's potential",
                 (I_q, I_s, I_u, I_p0, I_r0),
                 (Output("M", M, f"{nq}x{nq} mass matrix"), Output("rhs", F + tau, "forcing + control"),
                  Output("A", A, f"4x{nq} constraint matrix"), Output("bias", bias, "d/dt(A) u"),
                  Output("phi", residual, "Q1, Q2, Rbar1 - Rbar1(0), Rbar2 - Rbar2(0), T1, T2", "m"),
                  Output("sdot", sdot, "arclength rates", "m/s"),
                  Output("potential", sp.Matrix([pot]), "controller potential", "J"))),
        Function("geometry", "points for plots and identities", (I_q, I_s),
                 (Output("joints", points, f"{len(points) // 2}x2 finger joint points, finger 1 base to tip "
                         "centre, then finger 2", "m"),
                  Output("contacts", frame_vecs(sysm.P), "2x2 contact points P_i", "m"),
                  Output("normals", frame_vecs(sysm.nrm), "2x2 inward normals n_i"),
                  Output("tangents", frame_vecs(sysm.b), "2x2 tangents b_i"))),
    ]
    meta = _metadata(sysm, fingers, obj0, obj_adjust, sim_meta, f_d, damping, gamma, mass, inertia)
    pfns, params = parametrised_functions(fingers, mass, inertia, f_d, damping, gamma, sim_meta, meta, sym_sysm,
                                          M_sym)
    meta["parameters"] = params
    notes = _parameter_notes(params, len(q))
    return Spec(**header(model), functions=tuple(fns + pfns), metadata=meta, notes=notes)


# ---------------------------------------------------------------------------------------------------------------
# Forward dynamics with the model parameters as a symbolic input p (for optimal control, sweeps, and the runtime's
# implicit integrator).  State x = (q, s, u); joint torques tau (finger joints only, base to tip, finger 1 first).


def _param_table(fingers, mass, inertia, f_d, damping, gamma, sim, meta):
    """[(symbol name, default, unit, doc)] in the order of the input p."""
    rows = []
    for i, f in enumerate(fingers, 1):
        for k, (l, m) in enumerate(zip(f.lengths, f.masses), 1):
            rows.append((f"l{i}{k}", float(l), "m", f"length of link {k} of finger {i}"))
            rows.append((f"m{i}{k}", float(m), "kg", f"mass of link {k} of finger {i}"))
    for i, f in enumerate(fingers, 1):
        rows.append((f"r0_{i}", float(f.link_radius), "m", f"link radius of finger {i} (link inertia m(l^2/12 + r0^2/4))"))
        rows.append((f"r_{i}", float(f.tip_radius), "m", f"tip radius of finger {i}"))
        rows.append((f"base{i}_x", float(f.base[0]), "m", f"x of finger {i}'s base"))
        rows.append((f"base{i}_y", float(f.base[1]), "m", f"y of finger {i}'s base"))
    rows.append(("mass", float(mass), "kg", "object mass"))
    rows.append(("inertia", float(inertia), "kg m^2", "object moment of inertia about its mass centre"))
    rows.append(("f_d", float(f_d), "N", "blind grasping: desired squeezing force (33)"))
    for i in (1, 2):
        rows.append((f"c_{i}", float(damping[i - 1]), "N m s", f"blind grasping: joint damping of finger {i}"))
    for i in (1, 2):
        rows.append((f"gamma_{i}", float(gamma[i - 1]), "s^2/kg", f"blind grasping: gain gamma_{i} of the tip-angle term (34)"))
    for i in (1, 2):
        rows.append((f"p{i}_ref", float(meta["p_table"][i - 1]), "rad",
                     f"blind grasping: reference tip angle p_{i}(0) (set from the consistent initial state)"))
    rows.append(("alpha", float(sim["adaptive_alpha"]), "1/s", "Baumgarte velocity gain (0: none)"))
    rows.append(("beta", float(sim["adaptive_beta"]), "1/s", "Baumgarte position gain (0: none)"))
    rows.append(("k_T", float(sim["tangency_gain"]), "1/s", "tangency gain in the s-update, T' = -k_T T (0: none)"))
    for i in (1, 2):
        rows.append((f"Rbar{i}_0", float(meta["rbar_table"][i - 1]), "m",
                     f"integrated rolling constraint Rbar_{i} at t = 0 (set from the consistent initial state)"))
    return rows


def _parameter_notes(params, nq) -> tuple[str, ...]:
    nx = 2 * nq + 2
    lines = [
        "Forward dynamics with parameters (forward_dynamics, kkt_residual, blind_grasp_torque, closed_loop,",
        f"closed_loop_rate, closed_loop_jacobian): state x[{nx}] = (q[{nq}], s[2], u[{nq}]), x' = (u, s', u');",
        "joint torques tau on the finger joints (base to tip, finger 1 first); multipliers (f1, f2, lambda1,",
        "lambda2) as in the other functions.  closed_loop_rate is closed_loop without the multipliers, phi and the",
        "energy among its outputs (x' and the pivots: what an implicit integrator's stage needs).",
        "    M(q) u' + A(q, s)^T lam = F(q, u) + (tau, 0, 0, 0)",
        "    A(q, s) u' = -bias - 2 alpha A u - beta^2 (Q1, Q2, Rbar1 - Rbar1_0, Rbar2 - Rbar2_0)",
        "    s' = s_rate with the tangency term k_T T_i / (1 + iota_i r_i kappa_i)",
        "alpha = beta = k_T = 0 gives the plain index-1 equations (no stabilisation).  The KKT system is solved in",
        "straight-line code (LDL^T of M on its block pattern, then the 4x4 Schur complement A M^-1 A^T), never by a",
        "symbolic inverse; 'pivots' are D of M then D of the Schur complement (a zero or negative pivot: singular).",
        f"Parameter vector p[{len(params)}] (default = the model file's value):",
    ]
    for k, row in enumerate(params):
        lines.append(f"  p[{k}] {row['name']} = {row['default']:.17g} [{row['unit']}]: {row['doc']}")
    return tuple(lines)


def _symbolic_mass_matrix(fingers, mass, inertia):
    """The system with the fingers' lengths, masses, radii and bases and the object's mass and inertia as the
    symbols P_<name> of the input p, its simplified mass matrix, and the map of those symbols to the model's values."""
    values = {}

    def sym(name, value):
        values[sp.Symbol(f"P_{name}")] = value
        return sp.Symbol(f"P_{name}")
    sym_fingers = []
    for i, f in enumerate(fingers, 1):
        n = len(f.lengths)
        sym_fingers.append(replace(
            f, base=sp.Matrix([sym(f"base{i}_x", f.base[0]), sym(f"base{i}_y", f.base[1])]),
            lengths=[sym(f"l{i}{k}", f.lengths[k - 1]) for k in range(1, n + 1)],
            masses=[sym(f"m{i}{k}", f.masses[k - 1]) for k in range(1, n + 1)],
            link_radius=sym(f"r0_{i}", f.link_radius), tip_radius=sym(f"r_{i}", f.tip_radius)))
    sysm = System(sym_fingers, sym("mass", mass), sym("inertia", inertia))
    return sysm, _simplify_matrix(lagrange.mass_matrix(sysm.kinetic, sysm.u)), values


def _angle_sums(e):
    """e with sin and cos of a sum of coordinates (q11 + q12, ...) written by the addition theorems in those of
    the single coordinates: the same values, one sincos call per coordinate instead of one per partial sum in the
    generated C (the integrator's functions are called ~470 times a run; libm's sincos was ~30 % of their time)."""
    def sin_cos(a):
        if not (a.is_Add and all(t.is_Symbol for t in a.args)):
            return sp.sin(a), sp.cos(a)
        s1, c1 = sp.sin(a.args[0]), sp.cos(a.args[0])
        s2, c2 = sin_cos(sp.Add(*a.args[1:]))
        return s1 * c2 + c1 * s2, c1 * c2 - s1 * s2

    def is_sum(f):
        return isinstance(f, (sp.sin, sp.cos)) and f.args[0].is_Add and all(t.is_Symbol for t in f.args[0].args)
    return e.replace(is_sum, lambda f: sin_cos(f.args[0])[0 if isinstance(f, sp.sin) else 1])


def _with_angle_sums(fn: Function) -> Function:
    """fn with _angle_sums applied to its steps and outputs."""
    return replace(fn, steps=tuple((w, _angle_sums(e)) for w, e in fn.steps),
                   outputs=tuple(replace(o, expr=o.expr.applyfunc(_angle_sums)) for o in fn.outputs))


def parametrised_functions(fingers, mass, inertia, f_d, damping, gamma, sim, meta, sysm, M):
    """forward_dynamics, kkt_residual, blind_grasp_torque, closed_loop, closed_loop_rate, closed_loop_jacobian,
    constraint_projection (see the notes);
    ``sysm`` and ``M`` from _symbolic_mass_matrix."""
    table = _param_table(fingers, mass, inertia, f_d, damping, gamma, sim, meta)
    P = {name: sp.Symbol(f"P_{name}") for name, *_ in table}
    q, u, s = sysm.q, sysm.u, sysm.s
    nq, nj = len(q), len(q) - 3
    x = q.col_join(s).col_join(u)
    nx = len(x)
    alpha, beta, kT = P["alpha"], P["beta"], P["k_T"]
    A = sysm.rows()
    sdot = sysm.s_rate(kT)
    F = lagrange.forcing((u.T * M * u)[0] / 2, q, u)
    bias = lagrange.bias(A, q, u, slow=list(zip(s, sdot)))
    phi4 = sp.Matrix(sysm.Q + [sysm.Rbar[i] - P[f"Rbar{i + 1}_0"] for i in range(2)])
    rhs_con = -bias - 2 * alpha * (A * u) - beta ** 2 * phi4
    # blind grasping (33)-(34) with symbolic gains
    k = P["f_d"] / (P["r_1"] + P["r_2"])
    d12 = sysm.tip[0] - sysm.tip[1]
    ctl, pot = [], k * (d12.T * d12)[0] / 2
    for i in range(2):
        r, g, c, pref = P[f"r_{i + 1}"], P[f"gamma_{i + 1}"], P[f"c_{i + 1}"], P[f"p{i + 1}_ref"]
        ui = sp.Matrix(u[sum(sysm.n[:i]):sum(sysm.n[:i + 1])])
        ctl += list(-c * ui + (-1) ** (i + 1) * k * sysm.jac[i].T * d12 - r * (r * (sysm.p[i] - pref) / g)
                    * sp.ones(sysm.n[i], 1))
        pot += r ** 2 * (sysm.p[i] - pref) ** 2 / (2 * g)
    ctl = sp.Matrix(ctl)
    tau = sp.Matrix(sp.symbols(f"tau0:{nj}"))
    pvec = sp.Matrix([P[name] for name, *_ in table])
    xdot_s = sp.Matrix([sp.Symbol(f"xd_{v}") for v in x])
    lam_s = sp.Matrix(sp.symbols("lam_f1 lam_f2 lam_l1 lam_l2"))
    gen = lambda t: t.col_join(sp.zeros(3, 1))
    phi6 = sp.Matrix(sysm.Q + [sysm.Rbar[i] - P[f"Rbar{i + 1}_0"] for i in range(2)] + sysm.T)

    I_x = Input("x", x, f"state (q[{nq}], s[2], u[{nq}]): joint angles, object x, y, theta, arclengths, velocities",
                "rad | m | rad/s | m/s")
    I_tau = Input("tau", tau, f"joint torques of the {nj} finger joints (finger 1 base to tip, then finger 2)", "N m")
    I_p = Input("p", pvec, f"model parameters, {len(table)} (layout and defaults in the header notes and the "
                "manifest's metadata.parameters)")
    O_lam = lambda lam: Output("multipliers", sp.Matrix(lam), "f1, f2 (normal forces, > 0 while in contact), "
                               "lambda1, lambda2 (tangential forces)", "N")

    def solved(torque):
        prog = lagrange.Program()
        fac = lagrange.KKTFactor(prog, M, A)
        ud, lam = fac.solve(list(F + gen(torque)), list(rhs_con))
        return prog, fac, sp.Matrix(u.col_join(sdot).col_join(sp.Matrix(ud))), lam

    prog, _, xdot, lam = solved(tau)
    fns = [Function("forward_dynamics", "x' and the contact multipliers for joint torques tau (one KKT solve)",
                    (I_x, I_tau, I_p), (Output("xdot", xdot, f"x' = (u, s', u'), {nx} entries"), O_lam(lam)),
                    steps=tuple(prog.steps))]
    ud_s = sp.Matrix(xdot_s[nq + 2:])
    resid = (sp.Matrix(xdot_s[:nq]) - u).col_join(sp.Matrix(xdot_s[nq:nq + 2]) - sdot) \
        .col_join(M * ud_s + A.T * lam_s - F - gen(tau)).col_join(A * ud_s - rhs_con)
    fns.append(Function(
        "kkt_residual", "implicit form for collocation: q' - u, s' - s_rate, M u' + A^T lam - F - tau, "
        "A u' + bias + 2 alpha A u + beta^2 phi (zero on solutions)",
        (I_x, Input("xdot", xdot_s, "x' = (q', s', u')"), Input("multipliers", lam_s, "f1, f2, lambda1, lambda2", "N"),
         I_tau, I_p), (Output("residual", resid, f"{nx + 4} entries: {nq} + 2 kinematic, {nq} dynamic, 4 constraint"),)))
    fns.append(Function("blind_grasp_torque", "the blind-grasping controller (33)-(34) as joint torques",
                        (I_x, I_p), (Output("tau", ctl, f"{nj} joint torques", "N m"),)))
    prog, fac, xdot, lam = solved(ctl)
    energy = sp.Matrix([(u.T * M * u)[0] / 2, pot])
    fns.append(Function(
        "closed_loop", "forward dynamics under the blind-grasping controller, with the constraint residuals",
        (I_x, I_p), (Output("xdot", xdot, f"x', {nx} entries"), O_lam(lam),
                     Output("phi", phi6, "Q1, Q2, Rbar1 - Rbar1_0, Rbar2 - Rbar2_0, T1, T2", "m"),
                     Output("energy", energy, "kinetic energy, controller potential", "J"),
                     Output("pivots", sp.Matrix(fac.pivots), f"{nq + 4} LDL^T pivots (> 0 when regular)")),
        steps=tuple(prog.steps)))
    # what a Rosenbrock stage needs: x' and the pivots (a singular KKT is seen there), without the multipliers'
    # outputs, phi and the energy (the emitter drops every step and subexpression that x' and the pivots do not use)
    fns.append(Function(
        "closed_loop_rate", "closed_loop's x' and LDL^T pivots alone (what an implicit integrator's stage needs)",
        (I_x, I_p), (Output("xdot", xdot, f"x', {nx} entries"),
                     Output("pivots", sp.Matrix(fac.pivots), f"{nq + 4} LDL^T pivots (> 0 when regular)")),
        steps=tuple(prog.steps)))
    # exact Jacobian d x'/d x: K d(u', lam)/dx = -d r/dx with r the dynamic and constraint rows at the solution
    ud_sol, lam_sol = sp.Matrix(xdot[nq + 2:]), lam
    r = (M * ud_s + A.T * lam_s - F - gen(ctl)).col_join(A * ud_s - rhs_con)
    G = r.jacobian(list(x)).xreplace({**dict(zip(ud_s, ud_sol)), **dict(zip(lam_s, lam_sol))})
    rows = [[0] * (nq + 2) + [1 if j == i else 0 for j in range(nq)] for i in range(nq)]
    rows += sdot.jacobian(list(x)).tolist()
    cols = [fac.solve([-G[i, c] for i in range(nq)], [-G[nq + a, c] for a in range(4)])[0] for c in range(nx)]
    rows += [[cols[c][i] for c in range(nx)] for i in range(nq)]
    fns.append(Function(
        "closed_loop_jacobian", "closed_loop's x' with its exact Jacobian d x'/d x (for implicit integrators)",
        (I_x, I_p), (Output("xdot", xdot, f"x', {nx} entries"), O_lam(lam),
                     Output("jacobian", sp.Matrix(rows), f"{nx}x{nx}, row-major: d x'_i / d x_j"),
                     Output("phi", phi6, "Q1, Q2, Rbar1 - Rbar1_0, Rbar2 - Rbar2_0, T1, T2", "m"),
                     Output("energy", energy, "kinetic energy, controller potential", "J"),
                     Output("pivots", sp.Matrix(fac.pivots), f"{nq + 4} LDL^T pivots")),
        steps=tuple(prog.steps)))
    qs = q.col_join(s)
    fns.append(Function(
        "constraint_projection", "what a projection onto the constraint manifold needs: the six position "
        "residuals, their Jacobian in (q, s) and the velocity constraint matrix (A u = 0)",
        (I_x, I_p), (Output("phi", phi6, "Q1, Q2, Rbar1 - Rbar1_0, Rbar2 - Rbar2_0, T1, T2", "m"),
                     Output("G", phi6.jacobian(list(qs)), f"6x{nq + 2}: d phi / d(q, s)"),
                     Output("A", A, f"4x{nq}: rows Q1, Q2 (normal contact), rolling 1, rolling 2"))))
    # the functions an integrator calls at every stage and step: trigonometry of angle sums expanded
    fns = [_with_angle_sums(f) if f.name.startswith("closed_loop") else f for f in fns]
    params = [{"name": n, "default": d, "unit": un, "doc": doc} for n, d, un, doc in table]
    return fns, params


def _metadata(sysm, fingers, obj0, obj_adjust, sim, f_d, damping, gamma, mass, inertia) -> dict:
    q0 = [float(v) for f in fingers for v in f.q0] + [float(v) for v in obj0]
    adjust = [a for f in fingers for a in f.adjust] + list(obj_adjust) + [f.contour.adjust for f in fingers]
    at0 = {**dict(zip(sysm.q, q0)), **{sysm.s[i]: float(f.contour.s0) for i, f in enumerate(fingers)}}
    p_table = [float(sum(q0[sum(sysm.n[:i]):sum(sysm.n[:i + 1])])) for i in range(2)]
    rbar_table = [float(sysm.Rbar[i].xreplace(at0).evalf(30)) for i in range(2)]
    outline = []
    for i, f in enumerate(fingers):
        lo, hi = f.contour.span
        fx = sp.lambdify(S, [f.contour.X, f.contour.Y], "math")
        pts = [[round(float(v), 12) for v in fx(lo + (hi - lo) * k / 60)] for k in range(61)]
        outline.append(pts if i == 0 else pts[::-1])
    return {
        "coordinates": [str(v) for v in sysm.q],
        "finger_dofs": sysm.n,
        "q0": q0, "s0": [float(f.contour.s0) for f in fingers],
        "adjust": adjust,
        "tip_radius": [float(f.tip_radius) for f in fingers],
        "inward": [f.contour.inward for f in fingers],
        "object": {"mass": float(mass), "inertia": float(inertia), "outline": outline[0] + outline[1]},
        "control": {"f_d": float(f_d), "damping": [float(v) for v in damping], "gamma": [float(v) for v in gamma]},
        "simulation": sim,
        "constraints": ["Q1", "Q2", "Rbar1", "Rbar2", "T1", "T2"],
        "multipliers": ["f1", "f2", "lambda1", "lambda2"],
        "state": [str(v) for v in sysm.q] + ["s1", "s2"] + [f"d{v}" for v in sysm.q],
        "p_table": p_table, "rbar_table": rbar_table,
    }
