"""Denavit–Hartenberg link transforms, standard and modified (Craig) conventions."""
from __future__ import annotations

import sympy as sp


def _rot_z(theta):
    c, s = sp.cos(theta), sp.sin(theta)
    return sp.Matrix([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])


def _rot_x(alpha):
    c, s = sp.cos(alpha), sp.sin(alpha)
    return sp.Matrix([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1]])


def _trans(x=0, y=0, z=0):
    return sp.Matrix([[1, 0, 0, x], [0, 1, 0, y], [0, 0, 1, z], [0, 0, 0, 1]])


def link_standard(alpha, a, d, theta) -> sp.Matrix:
    """^{i-1}T_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)  (Denavit–Hartenberg 1955)."""
    return _rot_z(theta) * _trans(z=d) * _trans(x=a) * _rot_x(alpha)


def link_modified(alpha, a, d, theta) -> sp.Matrix:
    """^{i-1}T_i = Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(theta_i) Tz(d_i)  (Craig's convention, Toz 2017 eq 1)."""
    return _rot_x(alpha) * _trans(x=a) * _rot_z(theta) * _trans(z=d)


LINKS = {"standard": link_standard, "modified": link_modified}
