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
