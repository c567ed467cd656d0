"""All inverse-kinematics solutions of a 6R arm: Raghavan–Roth equations, Manocha–Canny elimination.

The chain (either DH convention, offsets, base and tool) is first written as
``T = C0 Z(q1) C1 Z(q2) ... Z(q6) C6`` with ``Z`` the pure rotation about z and ``C_i`` constant
transforms.  Closing the loop, ``Z(q1) C1 ... Z(q6) (C6 T^-1 C0) = I``; a *split* reads the loop from
one of its 6 joints, forwards or backwards (12 splits), naming the joints J1..J6 and the links after them
L1..L6 (one of them holds the pose).  Then

    Z(J3) L3 Z(J4) L4 Z(J5) L5 = L2^-1 Z(J2)^-1 L1^-1 Z(J1)^-1 L6^-1 Z(J6)^-1

applied to the origin and to e_z (both fixed by Z(J6)^-1) gives a point p and an axis l on each side.
Raghavan and Roth (1993): the 14 quantities p, l, p.p, p.l, p x l, (p.p) l - 2 (p.l) p stay of degree <= 1
in (cos, sin) of every joint, so the 14 equations read

    (P0 + Pc cos J3 + Ps sin J3) X1 = Q X2,
    X1 = [s4 s5, s4 c5, c4 s5, c4 c5, s4, c4, s5, c5, 1],  X2 = [s1 s2, s1 c2, c1 s2, c1 c2, s1, c1, s2, c2]

(indices of J).  P0, Pc, Ps (14x9) and Q (14x8) are polynomials in the pose: these are what the generated C
computes.  The runtime (runtime/c/serial_ik_all.c) eliminates X2 numerically (the 6 rows of the left null space of
Q), goes to half-angle tangents and multiplies by x4 (Manocha & Canny 1994): a 12x12 quadratic matrix
polynomial M(x3) whose determinant is (1 + x3^2)^4 times the degree-16 characteristic polynomial.  The split is
chosen per model, at derivation, by the conditioning it shows on seeded random poses.
"""
from __future__ import annotations

import sympy as sp

import numpy as np

from .dh import LINKS
from .progress import report
from .spec import Function, Input, Output

X1_NAMES = ("s4s5", "s4c5", "c4s5", "c4c5", "s4", "c4", "s5", "c5", "1")
X2_NAMES = ("s1s2", "s1c2", "c1s2", "c1c2", "s1", "c1", "s2", "c2")


def _rz(c, s):
    return sp.Matrix([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])


def _inv(T: sp.Matrix) -> sp.Matrix:
    R, p = T[:3, :3], T[:3, 3]
    out = sp.eye(4)
    out[:3, :3] = R.T
    out[:3, 3] = -R.T * p
    return out


def length_scale(joints, base, tool) -> sp.Expr:
    """The largest length of the chain (exact): lengths are divided by it so the 14 equations are balanced."""
    vals = [abs(j[k]) for j in joints for k in ("a", "d")] + [abs(x) for M in (base, tool) for x in M[:3, 3]]
    ell = max(vals, key=lambda v: float(v))
    return ell if float(ell) > 0 else sp.Integer(1)


def canonical(convention: str, joints: list[dict], base: sp.Matrix, tool: sp.Matrix, scale=1) -> list[sp.Matrix]:
    """[C0, ..., C6] with T = C0 Z(q1) C1 ... Z(q6) C6 (exact), lengths divided by ``scale``."""
    pre, post = [], []
    zero = sp.Integer(0)
    for j in joints:
        off = _rz(sp.cos(j["theta"]), sp.sin(j["theta"]))
        if convention == "standard":     # Rz(q + off) Tz(d) Tx(a) Rx(alpha)
            pre.append(sp.eye(4))
            post.append(off * LINKS["standard"](j["alpha"], j["a"], j["d"], zero))
        else:                            # Rx(alpha) Tx(a) Rz(q + off) Tz(d)
            pre.append(LINKS["modified"](j["alpha"], j["a"], zero, zero) * off)
            post.append(LINKS["modified"](zero, zero, j["d"], zero))
    C = [base * pre[0]]
    for i in range(5):
        C.append(post[i] * pre[i + 1])
    C.append(post[5] * tool)
    for M in C:
        M[:3, 3] = M[:3, 3] / scale
    return C


# Digits to which an irrational constant transform is evaluated before it is rounded to doubles.
RATIONAL_DIGITS = 30


def _rational(x) -> sp.Rational:
    """The double nearest to x, as an exact (binary) rational: 16 digits, the precision of the generated code,
    and no longer (every digit more is carried through thousands of polynomial products)."""
    return sp.Rational(float(sp.N(x, RATIONAL_DIGITS)))


def rational_transform(M: sp.Matrix) -> sp.Matrix:
    """M itself when every entry is rational; else an exactly rigid rational transform within ~1e-16 of it.

    A generic twist or offset (1.76 rad, pi/7) leaves cos and sin irrational (SymPy keeps cos(44/25)
    unevaluated, sin(pi/3) = sqrt(3)/2). The Raghavan–Roth degree cancellations need the rotation identities
    exactly, and the ring arithmetic needs rational numbers: the rotation is replaced by the one of a rational
    quaternion (R = rotation(q) / |q|^2, orthogonal exactly), the translation by rationals. Symbols for the
    constants (with their s^2 + c^2 = 1 reductions) are exact too but make every equation a polynomial in up to
    twelve more variables: tens of minutes for a general chain, where this takes one or two."""
    if all(e.is_Rational for e in M):
        return M
    r = [[sp.N(M[i, j], RATIONAL_DIGITS) for j in range(3)] for i in range(3)]
    # Shepperd: the quaternion from the largest of 1 + trace and the three diagonal forms (well conditioned)
    forms = [1 + r[0][0] + r[1][1] + r[2][2], 1 + r[0][0] - r[1][1] - r[2][2], 1 - r[0][0] + r[1][1] - r[2][2],
             1 - r[0][0] - r[1][1] + r[2][2]]
    k = max(range(4), key=lambda m: float(forms[m]))
    v = sp.sqrt(forms[k]) / 2
    if k == 0:
        quat = [v, (r[2][1] - r[1][2]) / (4 * v), (r[0][2] - r[2][0]) / (4 * v), (r[1][0] - r[0][1]) / (4 * v)]
    else:
        i, j, l = k - 1, k % 3, (k + 1) % 3
        quat = [0, 0, 0, 0]
        quat[0] = (r[l][j] - r[j][l]) / (4 * v)
        quat[1 + i], quat[1 + j], quat[1 + l] = v, (r[j][i] + r[i][j]) / (4 * v), (r[l][i] + r[i][l]) / (4 * v)
    a, b, c, d = (_rational(x) for x in quat)
    n = a * a + b * b + c * c + d * d
    Rq = sp.Matrix([[a * a + b * b - c * c - d * d, 2 * (b * c - a * d), 2 * (b * d + a * c)],
                    [2 * (b * c + a * d), a * a - b * b + c * c - d * d, 2 * (c * d - a * b)],
                    [2 * (b * d - a * c), 2 * (c * d + a * b), a * a - b * b - c * c + d * d]]) / n
    out = sp.eye(4)
    out[:3, :3] = Rq
    out[:3, 3] = sp.Matrix([_rational(M[i, 3]) for i in range(3)])
    return out


def pose_symbols(scale=1):
    """The pose as position (px, py, pz) and ZYZ Euler (cos, sin) pairs: T = Tr(p) Rz(a) Ry(b) Rz(g).

    Exact rotation identities (s^2 + c^2 = 1 per pair) keep the Raghavan–Roth degree cancellations exact in
    SymPy whichever link of the loop holds the pose.  Returns (symbols, pairs, 4x4 matrix)."""
    p = sp.symbols("px py pz", real=True)
    pairs = [sp.symbols(f"c{n} s{n}", real=True) for n in ("a", "b", "g")]
    (ca, sa), (cb, sb), (cg, sg) = pairs
    Ry = sp.Matrix([[cb, 0, sb, 0], [0, 1, 0, 0], [-sb, 0, cb, 0], [0, 0, 0, 1]])
    T = _rz(ca, sa) * Ry * _rz(cg, sg)
    T[:3, 3] = sp.Matrix(p) / scale
    return list(p) + [x for pr in pairs for x in pr], pairs, T


def _inv_pose(T: sp.Matrix) -> sp.Matrix:
    return _inv(T)


SPLITS = tuple((d, k) for d in (1, -1) for k in range(6))


def loop(C: list[sp.Matrix], T: sp.Matrix, direction: int, shift: int):
    """Joints [(index 0..5, sign)] and links [L1..L6] of the closed loop read from ``shift``."""
    if direction == 1:
        J = [(i, 1) for i in range(6)]
        L = [C[i + 1] for i in range(5)] + [C[6] * _inv_pose(T) * C[0]]
    else:
        J = [(5 - i, -1) for i in range(6)]
        L = [_inv(C[5 - i]) for i in range(5)] + [_inv(C[0]) * T * _inv(C[6])]
    J = J[shift:] + J[:shift]
    L = L[shift:] + L[:shift]
    return J, L


class _Ring:
    """Sparse polynomials over QQ (SymPy's ``ring``) with the reduction s^2 -> 1 - c^2 for each (c, s) pair."""

    def __init__(self, symbols, pairs):
        self.R, *self.gens = sp.ring(list(symbols), sp.QQ)
        index = {s: i for i, s in enumerate(symbols)}
        self.pairs = [(index[c], index[s]) for c, s in pairs]
        self.symbols = list(symbols)

    def of(self, e):
        return self.R.from_expr(sp.sympify(e)) if not isinstance(e, type(self.R.zero)) else e

    def reduce(self, p):
        terms = dict(p)
        for ic, js in self.pairs:
            out = {}
            for m, k in terms.items():
                e = m[js]
                if e < 2:
                    out[m] = out.get(m, 0) + k
                    continue
                # s^e = s^(e mod 2) (1 - c^2)^(e // 2)
                base = list(m)
                base[js] = e % 2
                n = e // 2
                for j in range(n + 1):
                    mm = list(base)
                    mm[ic] += 2 * j
                    cf = k * sp.binomial(n, j) * (-1) ** j
                    mm = tuple(mm)
                    out[mm] = out.get(mm, 0) + cf
            terms = {m: k for m, k in out.items() if k != 0}
        return self.R.from_dict(terms) if terms else self.R.zero

    def mat(self, M):
        return [[self.of(M[i, j]) for j in range(M.cols)] for i in range(M.rows)]

    def mul(self, A, B):
        return [[self.reduce(sum((A[i][k] * B[k][j] for k in range(len(B))), self.R.zero))
                 for j in range(len(B[0]))] for i in range(len(A))]


def _rz_ring(c, s, one, zero):
    return [[c, -s, zero, zero], [s, c, zero, zero], [zero, zero, one, zero], [zero, zero, zero, one]]


_SHAPES = (("P0", 9), ("Pc", 9), ("Ps", 9), ("Q", 8))


class Equations:
    """The 14 Raghavan–Roth equations of one split as the terms of P0, Pc, Ps, Q: {(row, col): [(rational,
    exponents of ``tail``)]}; ``matrices()`` as SymPy matrices over the pose, ``evaluator()`` as floats."""

    def __init__(self, J, terms, tail):
        self.J, self.terms, self.tail = J, terms, list(tail)

    def matrices(self):
        def entry(name, i, j):
            return sp.Add(*[sp.Mul(sp.Rational(c.numerator, c.denominator),
                                   *[x**k for x, k in zip(self.tail, e) if k])
                            for c, e in self.terms[name].get((i, j), ())])
        return tuple(sp.Matrix(14, cols, lambda i, j, n=name: entry(n, i, j)) for name, cols in _SHAPES)

    def evaluator(self):
        """w (values of ``tail``) -> (P0, Pc, Ps, Q) as float arrays: what scoring a split on sample poses needs,
        without printing and compiling the SymPy expressions (lambdify: seconds a split for a general chain)."""
        parts = []
        for name, cols in _SHAPES:
            items = [(i * cols + j, float(c), e) for (i, j), ts in self.terms[name].items() for c, e in ts]
            idx = np.array([t[0] for t in items], dtype=int)
            coef = np.array([t[1] for t in items])
            exps = np.array([t[2] for t in items], dtype=float).reshape(len(items), len(self.tail))
            parts.append((cols, idx, coef, exps))

        def evaluate(w):
            w = np.asarray(w, dtype=float)
            out = []
            for cols, idx, coef, exps in parts:
                v = np.zeros(14 * cols)
                np.add.at(v, idx, coef * np.prod(w ** exps, axis=1))
                out.append(v.reshape(14, cols))
            return out
        return evaluate


def equations(C, T, direction, shift, extra_pairs=(), pose=()):
    """The 14 Raghavan–Roth equations of one split, as (J, P0, Pc, Ps, Q) (SymPy matrices over the pose)."""
    eq = equation_terms(C, T, direction, shift, extra_pairs, pose)
    return (eq.J, *eq.matrices())


def equation_terms(C, T, direction, shift, extra_pairs=(), pose=()) -> Equations:
    """The 14 Raghavan–Roth equations of one split (Equations: terms, symbolic and numeric views)."""
    J, L = loop(C, T, direction, shift)
    cs = [sp.symbols(f"c{m} s{m}", real=True) for m in range(1, 6)]
    consts = sorted({x for M in C for e in M for x in e.free_symbols}, key=sp.default_sort_key)
    symbols = [x for pr in cs for x in pr] + [x for x in pose] + consts
    pairs = list(cs) + [pr for pr in extra_pairs if pr[0] in symbols]
    K = _Ring(symbols, pairs)
    one, zero = K.R.one, K.R.zero
    g = K.gens
    Z = [_rz_ring(g[2 * m], g[2 * m + 1], one, zero) for m in range(5)]
    Zi = [_rz_ring(g[2 * m], -g[2 * m + 1], one, zero) for m in range(5)]
    Lr = [K.mat(M) for M in L]
    Li = [K.mat(_inv(M)) for M in L]
    ML = K.mul(K.mul(K.mul(K.mul(K.mul(Z[2], Lr[2]), Z[3]), Lr[3]), Z[4]), Lr[4])
    # right side applied to the columns origin and e_z only
    cols = [[Li[5][i][3], Li[5][i][2]] for i in range(4)]
    MR = K.mul(Li[1], K.mul(Zi[1], K.mul(Li[0], K.mul(Zi[0], cols))))
    pL, lL = [ML[i][3] for i in range(3)], [ML[i][2] for i in range(3)]
    pR, lR = [MR[i][0] for i in range(3)], [MR[i][1] for i in range(3)]

    def quantities(p, l):
        dot = lambda a, b: K.reduce(a[0] * b[0] + a[1] * b[1] + a[2] * b[2])
        pp, pl = dot(p, p), dot(p, l)
        cross = [K.reduce(p[1] * l[2] - p[2] * l[1]), K.reduce(p[2] * l[0] - p[0] * l[2]),
                 K.reduce(p[0] * l[1] - p[1] * l[0])]
        last = [K.reduce(pp * l[i] - 2 * pl * p[i]) for i in range(3)]
        return list(p) + list(l) + [pp, pl] + cross + last

    left, right = quantities(pL, lL), quantities(pR, lR)
    x1 = [(7, 9), (7, 8), (6, 9), (6, 8), (7,), (6,), (9,), (8,), ()]     # generator indices of X1's monomials
    x2 = [(1, 3), (1, 2), (0, 3), (0, 2), (1,), (0,), (3,), (2,)]
    nj = 10
    terms = {name: {} for name, _ in _SHAPES}
    tail = K.symbols[nj:]
    for r in range(14):
        eq = left[r] - right[r]
        for monom, coeff in eq.terms():
            jm = monom[:nj]
            if max(jm) > 1 or any(jm[2 * m] + jm[2 * m + 1] > 1 for m in range(5)):
                raise ValueError(f"equation {r}: monomial {jm} is not multilinear")
            idx = tuple(i for i in range(nj) if jm[i])
            rhs = tuple(i for i in idx if i < 4)
            lhs = tuple(i for i in idx if i >= 4)
            if rhs and lhs:
                raise ValueError(f"equation {r}: mixed monomial {jm}")
            if rhs:
                terms["Q"].setdefault((r, x2.index(rhs)), []).append((-coeff, monom[nj:]))
            else:
                hidden = [i for i in lhs if i in (4, 5)]
                col = x1.index(tuple(i for i in lhs if i >= 6))
                target = "Pc" if hidden == [4] else "Ps" if hidden == [5] else "P0"
                terms[target].setdefault((r, col), []).append((coeff, monom[nj:]))
    return Equations(J, terms, tail)


# ---- the half-angle step and the 12x12 matrix polynomial (mirrors runtime/c/serial_ik_all.c) -------------------
def half_angle_map() -> np.ndarray:
    """H[k, 3 i + j]: X1 monomial k times (1 + x4^2)(1 + x5^2) as coefficients of x4^i x5^j."""
    poly = {"s": (0, 2, 0), "c": (1, 0, -1), "1": (1, 0, 1)}
    pairs = [("s", "s"), ("s", "c"), ("c", "s"), ("c", "c"), ("s", "1"), ("c", "1"), ("1", "s"), ("1", "c"),
             ("1", "1")]     # (joint J4, joint J5) factors of X1_NAMES
    H = np.zeros((9, 9))
    for k, (a, b) in enumerate(pairs):
        for i in range(3):
            for j in range(3):
                H[k, 3 * i + j] = poly[a][i] * poly[b][j]
    return H


def pose_parameters(T: np.ndarray) -> list[float]:
    """The 9 inputs of ik6r_coefficients from a 4x4 pose (as runtime/c/serial_ik_all.c computes them)."""
    R = T[:3, :3]
    h = np.hypot(R[0, 2], R[1, 2])
    ca, sa = (R[0, 2] / h, R[1, 2] / h) if h > 0 else (1.0, 0.0)
    v = np.array([[ca, sa, 0], [-sa, ca, 0], [0, 0, 1]]) @ R
    sb, cb = v[0, 2], v[2, 2]
    n = np.hypot(sb, cb)
    sb, cb = sb / n, cb / n
    w = np.array([[cb, 0, -sb], [0, 1, 0], [sb, 0, cb]]) @ v
    cg, sg = w[0, 0], w[1, 0]
    n = np.hypot(cg, sg)
    return [T[0, 3], T[1, 3], T[2, 3], ca, sa, cb, sb, cg / n, sg / n]


def matrix_polynomial(P0, Pc, Ps, Q, phi=0.0):
    """(C, B, A) with M(x) = A x^2 + B x + C (12x12), the half-angle of J3 - phi; and Q's singular values."""
    H = half_angle_map()
    c, s = np.cos(phi), np.sin(phi)
    P0, Pc, Ps = P0, Pc * c + Ps * s, -Pc * s + Ps * c
    U, S, _ = np.linalg.svd(Q)
    N = U[:, 8:].T
    S0, Sc, Ss = N @ P0 @ H, N @ Pc @ H, N @ Ps @ H
    out = []
    for Cf in (S0 + Sc, 2 * Ss, S0 - Sc):
        M = np.zeros((12, 12))
        for r in range(6):
            for col in range(9):
                i, j = divmod(col, 3)
                M[r, col] = Cf[r, col]
                M[6 + r, 3 * (i + 1) + j] = Cf[r, col]
        out.append(M)
    return out, S


def det_coefficients(Ms, n=32) -> np.ndarray:
    """Coefficients (ascending) of det M(x) from n samples on the unit circle (inverse DFT)."""
    xs = np.exp(1j * np.pi * (2 * np.arange(n) + 1) / n)
    d = np.array([np.linalg.det(Ms[0] + Ms[1] * x + Ms[2] * x * x) for x in xs])
    k = np.arange(n)
    return (np.exp(-1j * np.pi * np.outer(k, 2 * k + 1) / n) @ d / n).real


def _structure(a: np.ndarray, tol=1e-9):
    """(k, m, top): a = (1 + x^2)^k x^m b, b of degree top - 2k - m (numerically: roots within 0.02 of +i, of 0).

    A k-fold root perturbed by rounding splits into k roots at distance ~ eps^(1/k), well inside 0.02 for k <= 4."""
    scale = np.abs(a).max()
    nz = np.nonzero(np.abs(a) > tol * scale)[0]
    lo, top = int(nz.min()), int(nz.max())
    r = np.roots(a[lo:top + 1][::-1])
    k = int(np.sum(np.abs(r - 1j) < 0.02))
    m = lo + int(np.sum(np.abs(r) < 1e-4))
    return k, m, top


ALT_MIN_SCORE = 1e-6   # a fallback split scoring below this is near-degenerate (PUMA's, UR5's: ~1e-17): none
# A score below this is rounding noise of a degenerate split (seen: 3e-18 to 1.3e-16; usable ones: >= 8e-4). It is
# 0: else whether such a split counts as usable, and the manifest, hang on how SymPy ordered the operations
# (PYTHONHASHSEED).
ZERO_SCORE = 1e-12
MAX_ALTERNATES = 3     # MG_SERIAL_IK_ALL_MAX_ALT in runtime/c/serial_ik_all.h


def select_split(C_sym, T, pairs, pose, Cnum, samples=24):
    """Evaluate every split on seeded random poses; the best-conditioned non-degenerate one, with its structure,
    and the fallbacks: per other hidden joint its best split (best first; none near-degenerate).

    Score: the least of (median over poses of) the smallest singular value of M at a random x relative to its
    largest (0 when M(x) is singular for every x), the gap to the second-smallest at the true root, and Q's
    smallest singular value relative to its largest (X2 back-substitution)."""
    rng = np.random.default_rng(20170517)
    qs = rng.uniform(-np.pi, np.pi, (samples, 6))
    xs = rng.normal(size=samples)

    def fk(q):
        out = Cnum[0].copy()
        for i in range(6):
            c, s = np.cos(q[i]), np.sin(q[i])
            out = out @ np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]]) @ Cnum[i + 1]
        return out

    report = []
    usable = []
    for d, k in SPLITS:
        eqs = equation_terms(C_sym, T, d, k, pairs, pose)
        J, f = eqs.J, eqs.evaluator()
        gen, gap, qc, structs = [], [], [], []
        for q, x in zip(qs, xs):
            w = pose_parameters(fk(q))
            P0n, Pcn, Psn, Qn = [np.array(m, dtype=float) for m in f(w)]
            Ms, S = matrix_polynomial(P0n, Pcn, Psn, Qn)
            sv = np.linalg.svd(Ms[0] + Ms[1] * x + Ms[2] * x * x, compute_uv=False)
            j3, sg = J[2]
            xr = np.tan(sg * q[j3] / 2)
            sr = np.linalg.svd(Ms[0] + Ms[1] * xr + Ms[2] * xr * xr, compute_uv=False)
            gen.append(sv[-1] / sv[0])
            gap.append(sr[-2] / sr[0])
            qc.append(S[-1] / S[0])
            if sv[-1] / sv[0] > 1e-10:
                structs.append(_structure(det_coefficients(Ms)))
        score = min(np.median(gen), np.median(gap), np.median(qc))
        if np.median(gen) < 1e-10 or score < ZERO_SCORE:
            score = 0.0
        entry = {"direction": d, "shift": k, "hidden_joint": J[2][0] + 1, "score": float(f"{score:.3g}")}
        if structs and score > 0:
            # the generic structure: fewest spurious factors seen (special poses only add factors)
            kk = min(s[0] for s in structs)
            mm = min(s[1] for s in structs)
            top = max(s[2] for s in structs)
            entry.update(spurious_1px2=kk, spurious_x=mm, degree=top - 2 * kk - mm)
        report.append(entry)
        if score > 0:
            usable.append((score, (d, k), J, eqs, entry))
    usable.sort(key=lambda u: -u[0])
    best = usable[0] if usable else None
    # the fallbacks for poses hard on the best split (a root cluster in its hidden angle): per other hidden joint
    # its best-conditioned split, when not near-degenerate, best first, at most MAX_ALTERNATES
    alts, hidden = [], {best[2][2][0]} if best else set()
    for u in usable[1:]:
        if u[2][2][0] not in hidden and u[0] > ALT_MIN_SCORE and len(alts) < MAX_ALTERNATES:
            alts.append(u)
            hidden.add(u[2][2][0])
    return best, alts, report


def exact_structure(P0, Pc, Ps, Q, pose, pairs, seed=7, poses=2):
    """(k, m, degree, total) of det M(x) = (1 + x^2)^k x^m q(x), exactly (modulo a large prime), on ``poses`` random rational
    poses (ZYZ (cos, sin) pairs from rational half-angle tangents), the fewest factors seen (special poses only add).

    The constant transforms are rational already (rational_transform)."""
    from sympy.polys.matrices import DomainMatrix

    rng = np.random.default_rng(seed)
    x = sp.Symbol("x")

    def rational_pair(t):
        return (1 - t**2) / (1 + t**2), 2 * t / (1 + t**2)

    H = sp.Matrix(half_angle_map().astype(int).tolist())
    best = None
    for _ in range(poses):
        sub = {}
        for sym in pose[:3]:
            sub[sym] = sp.Rational(int(rng.integers(-40, 40)), 17)
        for c, s in pairs:
            t = sp.Rational(int(rng.integers(-30, 30)), int(rng.integers(1, 30)))
            sub[c], sub[s] = rational_pair(t)
        mats = [M.xreplace(sub) for M in (P0, Pc, Ps, Q)]
        # modular arithmetic (prime 2^31 - 1): degrees and factor multiplicities of the rational determinant,
        # with probability ~ 1 - 24/p (a bad prime only lowers a degree; two poses are taken)
        from sympy.polys.matrices import DomainMatrix
        from sympy import GF
        p = 2147483647
        F = GF(p)

        def modp(M):
            return DomainMatrix([[F(int(sp.numer(e)) * pow(int(sp.denom(e)), -1, p) % p) for e in M.row(i)]
                                 for i in range(M.rows)], M.shape, F)
        P0n, Pcn, Psn, Qn = (modp(M) for M in mats)
        Nn = Qn.transpose().nullspace()
        if Nn.shape[0] != 6:
            return None
        Hn = modp(H)
        coef = [(Nn * (P0n + Pcn)) * Hn, (Nn * Psn) * Hn * F(2), (Nn * (P0n - Pcn)) * Hn]
        pts = list(range(25))
        vals = []
        for xv in pts:
            Cx = coef[0] + coef[1] * F(xv) + coef[2] * F(xv * xv)
            rows = [[F(0)] * 12 for _ in range(12)]
            for r in range(6):
                for col in range(9):
                    i, j = divmod(col, 3)
                    v = Cx[r, col].element
                    rows[r][col] = v
                    rows[6 + r][3 * (i + 1) + j] = v
            vals.append(int(DomainMatrix(rows, (12, 12), F).det()) % p)
        # Lagrange interpolation mod p (integer arithmetic), coefficients highest first
        coeffs = [0] * len(pts)
        for i, (xi, yi) in enumerate(zip(pts, vals)):
            basis, denom = [1], 1
            for j, xj in enumerate(pts):
                if j != i:
                    basis = [(bc - xj * bp) % p for bc, bp in zip(basis + [0], [0] + basis)]
                    denom = denom * (xi - xj) % p
            scale = yi * pow(denom, -1, p) % p
            coeffs = [(c + scale * b) % p for c, b in zip(coeffs, basis)]
        d = sp.Poly(coeffs, x, modulus=p)
        if d.is_zero:
            continue
        k = 0
        f = d
        one = sp.Poly(x**2 + 1, x, modulus=p)
        while f.degree() >= 2:
            q, r = sp.div(f, one)
            if not r.is_zero:
                break
            f, k = q, k + 1
        m = 0
        while f.degree() > 0 and f.eval(0) == 0:
            f, m = sp.quo(f, sp.Poly(x, x, modulus=p)), m + 1
        entry = (k, m, f.degree(), d.degree())
        if best is None or entry[2] < best[2]:
            best = entry
    return best


def _split_functions(split, suffix, w, ppairs, C_unscaled):
    """``ik6r_coefficients<suffix>`` and ``ik6r_last_joint<suffix>`` of one split, and its manifest fields."""
    score, (d, k), J, eqs, chosen = split
    P0, Pc, Ps, Q = eqs.matrices()
    exact = exact_structure(P0, Pc, Ps, Q, w, ppairs)
    if exact is not None:   # exact arithmetic overrides the numerical estimate of the structure
        chosen.update(spurious_1px2=exact[0], spurious_x=exact[1], degree=exact[2], exact=True)
    P = sp.Matrix.hstack(P0, Pc, Ps)
    Qm = Q
    layout = [j for j, _ in J] + [s for _, s in J] + [chosen["degree"], chosen["spurious_1px2"],
                                                       chosen["spurious_x"]]
    fields = dict(direction=d, shift=k, joints=[j + 1 for j, _ in J], signs=[s for _, s in J],
                  degree=chosen["degree"], spurious=f"(1 + x^2)^{chosen['spurious_1px2']} x^{chosen['spurious_x']}",
                  layout=layout)
    w_in = Input("w", sp.Matrix(w), "target pose as position x, y, z [model length] and ZYZ Euler (cos, sin) "
                                    "pairs of a, b, g with R = Rz(a) Ry(b) Rz(g)")
    f1 = Function(
        "ik6r_coefficients" + suffix,
        f"Raghavan-Roth equations of split (direction {d}, shift {k}; hidden joint {J[2][0] + 1}): "
        "(P0 + Pc cos + Ps sin) X1 = Q X2, lengths divided by the model's largest; layout: joint order J1..J6 "
        "(0-based), their signs, the degree, the powers of the spurious factors (1 + x^2) and x.",
        (w_in,),
        (Output("P", P, "[P0 | Pc | Ps], 14 x 27 (X1 = s4s5 s4c5 c4s5 c4c5 s4 c4 s5 c5 1)"),
         Output("Q", Qm, "14 x 8 (X2 = s1s2 s1c2 c1s2 c1c2 s1 c1 s2 c2)"),
         Output("layout", sp.Matrix([sp.Integer(v) for v in layout]), "constants of the split")),
        single=False)   # the all-solutions runtime (runtime/c/serial_ik_all.c) is double only
    # the joint the 14 equations leave out, from the other five and the pose
    j6 = J[5][0]
    q = sp.Matrix(sp.symbols("q1:7", real=True))
    Tin = sp.Matrix(4, 4, sp.symbols("T0:16", real=True))
    G = C_unscaled[0]
    for i in range(j6):
        G = G * _rz(sp.cos(q[i]), sp.sin(q[i])) * C_unscaled[i + 1]
    Hm = C_unscaled[j6 + 1]
    for i in range(j6 + 1, 6):
        Hm = Hm * _rz(sp.cos(q[i]), sp.sin(q[i])) * C_unscaled[i + 1]
    Z = (_inv(G) * Tin * _inv(Hm))
    f2 = Function(
        "ik6r_last_joint" + suffix,
        f"(cos, sin) of joint {j6 + 1} (up to a positive factor) from the other five and the pose.",
        (Input("q", q, "joint angles (the one solved for is not read)", "rad"),
         Input("T", Tin, "target pose, 4x4 row-major")),
        (Output("cs", sp.Matrix([Z[0, 0] + Z[1, 1], Z[1, 0] - Z[0, 1]]), "cos and sin times a positive factor"),),
        single=False)
    return [f1, f2, cs_kernel(f2, q, "ik6r_last_joint_cs" + suffix)], fields


# |cos|, |sin| <= 1 up to the rounding of a normalisation (checked on entry): the outputs of FK are then bounded
# and need no finiteness checks, as with sin and cos of angles
CS_BOUND = 1.000000001


def _cos_sin_inputs():
    c = Input("c", sp.Matrix(sp.symbols("c1:7", real=True)), "cos q1..q6", bound=CS_BOUND)
    s = Input("s", sp.Matrix(sp.symbols("s1:7", real=True)), "sin q1..q6", bound=CS_BOUND)
    return c, s


def cs_kernel(fn: Function, q: sp.Matrix, name: str) -> Function:
    """``fn`` with the joints' cosines and sines in place of its input ``q`` (its other inputs after them): every
    cos(q_i), sin(q_i) replaced, the same arithmetic otherwise (the all-solutions runtime's back-substitution has
    them, a Newton step turns them: no trigonometric calls there)."""
    c, s = _cos_sin_inputs()
    rep = {sp.cos(q[i]): c.symbols[i] for i in range(6)} | {sp.sin(q[i]): s.symbols[i] for i in range(6)}
    def in_cs(e):
        r = e.xreplace(rep)
        # a joint offset left inside a sine or cosine (cos(q1 + a), as in the Jacobian of a general chain): expanded
        return r if not (r.free_symbols & set(q)) else sp.expand_trig(e).xreplace(rep)

    outs = tuple(Output(o.name, o.expr.applyfunc(in_cs), o.doc, o.unit) for o in fn.outputs)
    left = set().union(*(o.expr.free_symbols for o in outs)) & set(q)
    if left:
        raise ValueError(f"{fn.name}: the angles {sorted(map(str, left))} are used other than through cos and sin")
    others = tuple(i for i in fn.inputs if i.name != "q")
    return Function(name, f"{fn.name} from the joints' cosines and sines ({fn.doc})", (c, s) + others, outs,
                    single=False)


def derive_functions(convention, joints, base, tool):
    """Spec functions ``ik6r_coefficients`` and ``ik6r_last_joint`` (and ``ik6r_coefficients_alt<i>``,
    ``ik6r_last_joint_alt<i>``, i = 1, 2, ... for the usable splits on other hidden joints: the runtime's fallbacks,
    in order, for poses hard on the first; manifest ``alternates``) and the manifest entry, or ([], entry) when
    every split is degenerate (then there is no
    all-solutions path: the CLI says so)."""
    ell = length_scale(joints, base, tool)
    C_sym = [rational_transform(M) for M in canonical(convention, joints, base, tool, ell)]
    C_unscaled = canonical(convention, joints, base, tool)
    Cnum = [np.array(sp.N(M), dtype=float) for M in C_unscaled]
    w, ppairs, T = pose_symbols(ell)
    report("all-solutions IK: the Raghavan-Roth equations of the 12 splits, scored on sample poses")
    best, alts, scores = select_split(C_sym, T, ppairs, w, Cnum)
    entry = {"splits": scores}
    if best is None:
        entry["status"] = "degenerate: every split gives a matrix polynomial singular for all x"
        return [], entry
    report(f"all-solutions IK: exact structure and coefficient functions of the chosen split and {len(alts)} "
           f"fallback(s)")
    functions, fields = _split_functions(best, "", w, ppairs, C_unscaled)
    entry.update(status="ok", length_scale=float(ell), **fields)
    entry["alternates"] = []
    for i, alt in enumerate(alts):
        extra, alt_fields = _split_functions(alt, f"_alt{i + 1}", w, ppairs, C_unscaled)
        functions += extra
        entry["alternates"].append(alt_fields)
    return functions, entry
