"""The generated CasADi functions inside an IPOPT problem: reach P1 of Toz 2017 with minimal joint motion,
then a 10-knot joint trajectory that tracks a straight tool path."""
from __future__ import annotations

import casadi as ca
import numpy as np

import runtime
from test_codegen_serial import casadi_module

P1 = np.array([21.1736, -57.2067, 276.4353])


def test_ipopt_ik_with_generated_casadi_functions():
    fk = casadi_module("toz2017_offset_wrist").fk_position()
    q = ca.SX.sym("q", 6)
    q0 = np.full(6, 0.1)
    nlp = {"x": q, "f": ca.sumsqr(q - q0), "g": fk(q) - P1}
    solver = ca.nlpsol("ik", "ipopt", nlp, {"ipopt.print_level": 0, "print_time": False,
                                           "ipopt.tol": 1e-12})
    sol = solver(x0=q0, lbg=0, ubg=0, lbx=-np.pi, ubx=np.pi)
    assert solver.stats()["success"]
    qs = np.array(sol["x"]).ravel()
    assert np.linalg.norm(runtime.load("toz2017_offset_wrist").fk_position(qs) - P1) < 1e-8


def test_ipopt_trajectory_tracks_a_line():
    fk = casadi_module("toz2017_offset_wrist").fk_position()
    m = runtime.load("toz2017_offset_wrist")
    start = m.fk_position(np.full(6, 0.1))
    knots = 10
    Q = ca.SX.sym("Q", 6, knots)
    path = [start + (P1 - start) * k / (knots - 1) for k in range(knots)]
    g = [fk(Q[:, k]) - path[k] for k in range(knots)]
    f = sum(ca.sumsqr(Q[:, k + 1] - Q[:, k]) for k in range(knots - 1))
    solver = ca.nlpsol("traj", "ipopt", {"x": ca.vec(Q), "f": f, "g": ca.vertcat(*g)},
                       {"ipopt.print_level": 0, "print_time": False, "ipopt.tol": 1e-10})
    sol = solver(x0=np.tile(np.full(6, 0.1), knots), lbg=0, ubg=0)
    assert solver.stats()["success"]
    Qs = np.array(sol["x"]).reshape(knots, 6)
    assert np.abs(m.fk_position(Qs) - np.array(path)).max() < 1e-7
