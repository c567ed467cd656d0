"""Euler–Lagrange equations with multipliers for holonomic and rolling (Pfaffian) constraints.

One equation form is used everywhere in mechgen (PyDy's vocabulary):

    mass_matrix(q) · u' = forcing(q, u) + tau - A(q)ᵀ · lam          (dynamics)
    A(q) · u = 0                                                     (Pfaffian constraints)
    A(q) · u' = -bias(q, u)          with  bias = d/dt(A) · u         (the same, differentiated once)

``q`` are the generalised coordinates, ``u = q'`` the generalised velocities, ``tau`` the generalised
forces of the inputs and ``lam`` one multiplier per constraint row.  A holonomic constraint phi(q) = 0
enters as the row dphi/dq; a rolling constraint is a row linear in ``u``.  With this sign, ``-Aᵀ lam`` is
the generalised constraint force: it is what the Lagrangian ``T - V - lam · phi`` produces.  A kind may
let ``A`` also depend on extra slow variables ``s`` (arclength parameters) whose rates are known
functions ``s' = sdot(q, s, u)``; ``bias`` then contains the part through ``s'``.

The runtime never inverts the mass matrix symbolically: it solves the KKT system

    [ M   Aᵀ ] [ u'  ]   [ forcing + tau       ]
    [ A   0  ] [ lam ] = [ -bias - stabilising ]

numerically at every step.
"""
from __future__ import annotations

from typing import Sequence

import sympy as sp


def _vec(v) -> sp.Matrix:
    return sp.Matrix(v).reshape(len(v), 1) if not isinstance(v, sp.MatrixBase) else sp.Matrix(v)


def mass_matrix(kinetic: sp.Expr, u: Sequence[sp.Symbol]) -> sp.Matrix:
    """M = d²T/du², for a kinetic energy T quadratic in the velocities ``u``."""
    return sp.hessian(kinetic, list(u))


def forcing(kinetic: sp.Expr, q: Sequence[sp.Symbol], u: Sequence[sp.Symbol],
            potential: sp.Expr = sp.S.Zero) -> sp.Matrix:
    """Velocity-product and potential terms: F = dT/dq - dV/dq - (d/dq dT/du) · u.

    From d/dt(dT/du) - dT/dq + dV/dq = tau - Aᵀ lam with d/dt(dT/du) = M u' + (d/dq dT/du) u.
    """
    q, u = list(q), list(u)
    p = sp.Matrix([sp.diff(kinetic, ui) for ui in u])
    return sp.Matrix([sp.diff(kinetic - potential, qi) for qi in q]) - p.jacobian(q) * _vec(u)


def holonomic_rows(phi: Sequence[sp.Expr], q: Sequence[sp.Symbol]) -> sp.Matrix:
    """Pfaffian rows of holonomic constraints phi(q) = 0: A = dphi/dq."""
    return _vec(phi).jacobian(list(q))


def velocity_rows(rates: Sequence[sp.Expr], u: Sequence[sp.Symbol]) -> sp.Matrix:
    """Pfaffian rows of constraints given as rates linear in ``u`` (rolling): A = d(rate)/du."""
    rows = _vec(rates).jacobian(list(u))
    rest = (_vec(rates) - rows * _vec(u)).applyfunc(sp.expand)
    if any(e != 0 for e in rest):
        raise ValueError("velocity constraint is not linear and homogeneous in u")
    return rows


def bias(rows: sp.Matrix, q: Sequence[sp.Symbol], u: Sequence[sp.Symbol],
         slow: Sequence[tuple[sp.Symbol, sp.Expr]] = ()) -> sp.Matrix:
    """d/dt(A) · u = d(A u)/dq · u + sum over slow variables s of d(A u)/ds · s'."""
    au = rows * _vec(u)
    out = au.jacobian(list(q)) * _vec(u)
    for s, sdot in slow:
        out += au.diff(s) * sdot
    return out


def equations(kinetic: sp.Expr, q, u, udot, rows: sp.Matrix, lam, tau, potential=sp.S.Zero) -> sp.Matrix:
    """Residual of the Euler–Lagrange equations, M u' - F - tau + Aᵀ lam (zero on solutions)."""
    return (mass_matrix(kinetic, u) * _vec(udot) - forcing(kinetic, q, u, potential) - _vec(tau)
            + rows.T * _vec(lam))


class Program:
    """Straight-line code: named intermediate values w0, w1, ... (``Function.steps``), never substituted back.

    ``let(e)`` returns ``e`` itself when it is a number or a symbol, else a new step symbol standing for it.
    """

    def __init__(self):
        self.steps: list[tuple[sp.Symbol, sp.Expr]] = []

    def let(self, e) -> sp.Expr:
        e = sp.sympify(e)
        if e.is_Number or e.is_Symbol:
            return e
        sym = sp.Symbol(f"w{len(self.steps)}")
        self.steps.append((sym, e))
        return sym


class KKTFactor:
    """The KKT matrix [[M, Aᵀ], [A, 0]] factored as straight-line code (range-space method).

    M = L D Lᵀ (unit lower L on M's symbolic non-zero pattern: block-diagonal mass matrices stay
    block-diagonal), W = L⁻¹ Aᵀ, the Schur complement S = A M⁻¹ Aᵀ = Wᵀ D⁻¹ W = Ls Ds Lsᵀ.  No pivoting: M is
    positive definite and S is positive definite while A has full row rank; ``pivots`` (D then Ds) say how far
    from singular the factorisation is.  No symbolic inverse is ever formed.
    """

    def __init__(self, prog: Program, M: sp.Matrix, A: sp.Matrix):
        self.prog, self.n, self.m = prog, M.rows, A.rows
        self.L, self.d = self._ldl(M)
        self.W = [self._forward(self.L, self.n, [A[a, k] for k in range(self.n)]) for a in range(self.m)]
        S = sp.zeros(self.m, self.m)
        for a in range(self.m):
            for b in range(a + 1):
                S[a, b] = S[b, a] = prog.let(sum(self.W[a][k] * self.W[b][k] / self.d[k] for k in range(self.n)
                                                 if self.W[a][k] != 0 and self.W[b][k] != 0))
        self.Ls, self.ds = self._ldl(S)

    @property
    def pivots(self) -> list[sp.Expr]:
        return list(self.d) + list(self.ds)

    def _ldl(self, M):
        n, L, d, let = M.rows, {}, [], self.prog.let
        for j in range(n):
            d.append(let(M[j, j] - sum(L[j, k] ** 2 * d[k] for k in range(j) if (j, k) in L)))
            for i in range(j + 1, n):
                terms = [L[i, k] * L[j, k] * d[k] for k in range(j) if (i, k) in L and (j, k) in L]
                if M[i, j] != 0 or terms:
                    L[i, j] = let((M[i, j] - sum(terms)) / d[j])
        return L, d

    def _forward(self, L, n, b):
        y = []
        for i in range(n):
            y.append(self.prog.let(b[i] - sum(L[i, k] * y[k] for k in range(i) if (i, k) in L and y[k] != 0)))
        return y

    def _backward(self, L, n, z):
        x = [None] * n
        for i in reversed(range(n)):
            x[i] = self.prog.let(z[i] - sum(L[k, i] * x[k] for k in range(i + 1, n) if (k, i) in L and x[k] != 0))
        return x

    def _ldl_solve(self, L, d, b):
        n = len(d)
        y = self._forward(L, n, b)
        return self._backward(L, n, [self.prog.let(y[i] / d[i]) if y[i] != 0 else 0 for i in range(n)])

    def solve(self, f1, f2) -> tuple[list[sp.Expr], list[sp.Expr]]:
        """(x, lam) with M x + Aᵀ lam = f1, A x = f2: S lam = A M⁻¹ f1 - f2, x = M⁻¹ (f1 - Aᵀ lam)."""
        n, m, let = self.n, self.m, self.prog.let
        g = self._forward(self.L, n, list(f1))
        h = [let(sum(self.W[a][k] * g[k] / self.d[k] for k in range(n) if self.W[a][k] != 0 and g[k] != 0)
                 - f2[a]) for a in range(m)]
        lam = self._ldl_solve(self.Ls, self.ds, h)
        r = [let((g[k] - sum(self.W[a][k] * lam[a] for a in range(m) if self.W[a][k] != 0)) / self.d[k])
             for k in range(n)]
        return self._backward(self.L, n, r), lam
