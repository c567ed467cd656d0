"""Serial kind: DH transforms vs the paper's eq (2), FK vs independent implementations, Jacobian vs differences."""
from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

import runtime
from derive.dh import link_modified

from conftest import ROOT, kinematics_of, zoo

TOZ = ROOT / "models/toz2017_offset_wrist.toml"


def _paper_eq2(i, th, l):
    """Toz 2017 eq (2), the six transforms as printed (with l_i the Table 2 lengths)."""
    c, s = sp.cos(th), sp.sin(th)
    M = {
        1: [[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, l[1]], [0, 0, 0, 1]],
        2: [[c, -s, 0, 0], [0, 0, -1, -l[2]], [s, c, 0, 0], [0, 0, 0, 1]],
        3: [[c, -s, 0, 0], [0, 0, 1, l[3]], [-s, -c, 0, 0], [0, 0, 0, 1]],
        4: [[c, -s, 0, l[4]], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]],
        5: [[c, -s, 0, l[5]], [0, 0, 1, 0], [-s, -c, 0, 0], [0, 0, 0, 1]],
        6: [[c, -s, 0, 0], [0, 0, -1, -l[6]], [s, c, 0, 0], [0, 0, 0, 1]],
    }
    return sp.Matrix(M[i])


def test_link_transforms_match_paper_eq2():
    spec = kinematics_of(TOZ)
    l = {i: v for i, v in enumerate([0, 200, 120, 50, 50, 50, 40])}
    for i in range(1, 7):
        f = spec.function(f"link_transform_{i}")
        q = f.inputs[0].symbols[0]
        assert sp.simplify(f.outputs[0].expr - _paper_eq2(i, q, l)) == sp.zeros(4, 4), i


def test_paper_eq1_is_craig_modified_dh():
    # eq (1) prints cos(a_{i-1}) where cos(alpha_{i-1}) is meant; with alpha it is Craig's transform.
    al, a, d, th = sp.symbols("alpha a d theta")
    c, s, ca, sa = sp.cos(th), sp.sin(th), sp.cos(al), sp.sin(al)
    eq1 = sp.Matrix([[c, -s, 0, a], [s * ca, c * ca, -sa, -sa * d], [s * sa, c * sa, ca, ca * d], [0, 0, 0, 1]])
    assert sp.simplify(link_modified(al, a, d, th) - eq1) == sp.zeros(4, 4)


def _dh_numpy(rows, q, convention):
    """An independent numeric DH chain (rows: alpha, a, d, theta offset)."""
    T = np.eye(4)
    for (alpha, a, d, off), qi in zip(rows, q):
        ct, st = np.cos(qi + off), np.sin(qi + off)
        ca, sa = np.cos(alpha), np.sin(alpha)
        if convention == "standard":
            A = np.array([[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st],
                          [0, sa, ca, d], [0, 0, 0, 1]])
        else:
            A = np.array([[ct, -st, 0, a], [st * ca, ct * ca, -sa, -sa * d],
                          [st * sa, ct * sa, ca, ca * d], [0, 0, 0, 1]])
        T = T @ A
    return T


TOZ_ROWS = [(0, 0, 200, 0), (np.pi / 2, 0, 120, 0), (-np.pi / 2, 0, 50, 0), (0, 50, 0, 0),
            (-np.pi / 2, 50, 0, 0), (np.pi / 2, 0, 40, 0)]
PUMA_ROWS = [(np.pi / 2, 0, 0, 0), (0, 0.4318, 0, 0), (-np.pi / 2, 0.0203, 0.15005, 0),
             (np.pi / 2, 0, 0.4318, 0), (-np.pi / 2, 0, 0, 0), (0, 0, 0, 0)]


@pytest.mark.parametrize("name,rows,conv", [("toz2017_offset_wrist", TOZ_ROWS, "modified"),
                                            ("puma560", PUMA_ROWS, "standard")])
def test_fk_against_independent_numpy_dh(name, rows, conv):
    m = runtime.load(name)
    rng = np.random.default_rng(1)
    Q = rng.uniform(-np.pi, np.pi, (300, 6))
    T = m.fk_pose(Q)
    ref = np.array([_dh_numpy(rows, q, conv) for q in Q])
    scale = max(1.0, np.abs(ref).max())
    assert np.abs(T - ref).max() < 1e-12 * scale
    assert np.allclose(m.fk_position(Q), ref[:, :3, 3], rtol=0, atol=1e-12 * scale)


def test_puma560_published_pose_at_zero():
    # Robotics Toolbox p560.fkine(qz): translation (a2 + a3, -d3, d4), identity rotation.
    T = runtime.load("puma560").fk_pose(np.zeros(6))
    assert np.allclose(T, [[1, 0, 0, 0.4521], [0, 1, 0, -0.15005], [0, 0, 1, 0.4318], [0, 0, 0, 1]], atol=1e-15)


def _rotvec(R):
    c = np.clip((np.trace(R) - 1) / 2, -1, 1)
    w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]]) / 2
    th = np.arccos(c)
    return w * (th / np.sin(th) if th > 1e-12 else 1.0)


@pytest.mark.parametrize("name", ["toz2017_offset_wrist", "puma560"])
def test_jacobian_against_central_differences(name):
    m = runtime.load(name)
    rng = np.random.default_rng(2)
    h = 1e-6
    for q in rng.uniform(-np.pi, np.pi, (50, 6)):
        J = m.jacobian_geometric(q)
        T0 = m.fk_pose(q)
        Jfd = np.zeros((6, 6))
        for k in range(6):
            dq = np.zeros(6)
            dq[k] = h
            Tp, Tm = m.fk_pose(q + dq), m.fk_pose(q - dq)
            Jfd[:3, k] = (Tp[:3, 3] - Tm[:3, 3]) / (2 * h)
            # angular velocity: rotation vector of R(q+h) R(q-h)^T over 2h, in the base frame
            Jfd[3:, k] = _rotvec(Tp[:3, :3] @ Tm[:3, :3].T) / (2 * h)
        scale = max(1.0, np.abs(J).max())
        assert np.abs(J - Jfd).max() < 1e-7 * scale, (q, J - Jfd)
        del T0


def test_prismatic_joint_and_tool_frame():
    """A cartesian-ish arm with a prismatic joint and a tool offset: FK and Jacobian by hand."""
    f = zoo("rp_arm")
    m = runtime.load(f)
    th, s = 0.3, 0.5
    T = m.fk_pose([th, s])
    # z1 = (-sin th, cos th, 0) after alpha=-pi/2 about x; the slide and tool act along it.
    reach = 0.2 + s + 0.1
    assert np.allclose(T[:3, 3], [-np.sin(th) * reach, np.cos(th) * reach, 0], atol=1e-15)
    J = m.jacobian_geometric([th, s])
    assert np.allclose(J[:, 1], [-np.sin(th), np.cos(th), 0, 0, 0, 0], atol=1e-15)
    assert np.allclose(J[:, 0], [-np.cos(th) * reach, -np.sin(th) * reach, 0, 0, 0, 1], atol=1e-15)
