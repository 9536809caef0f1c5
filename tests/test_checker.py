"""Tests of semiflex_pin.paper.audit.checker: elementary matrices, the identity test, notation."""

from __future__ import annotations

import sys

import numpy as np
import pytest
import sympy as sp
from helpers import assert_close, raises_exactly

from semiflex_pin.exceptions import MissingDependencyError
from semiflex_pin.paper.audit.checker import Checker, matrix_text, pretty, require_sympy


@pytest.fixture(scope="module")
def k() -> Checker:
    return Checker(sp)


def numeric(m, values) -> np.ndarray:
    return np.array(m.xreplace({s: sp.Float(v) for s, v in values.items()}), dtype=float)


def test_elementary_rotations_are_right_handed(k):
    q = 0.7
    c, s = np.cos(q), np.sin(q)
    rx = np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    ry = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    for m, expected in ((k.rot_x(k.psi), rx), (k.rot_y(k.psi), ry), (k.rot_z(k.psi), rz)):
        got = numeric(m, {k.psi: q})
        assert_close(got[:3, :3], expected, atol=1e-15)
        assert_close(got[3], [0, 0, 0, 1], atol=0)
        assert_close(got[:3, 3], np.zeros(3), atol=0)
    # right-handed: the rotation about z by 90 degrees takes x to y
    assert_close(numeric(k.rot_z(k.psi), {k.psi: np.pi / 2})[:3, 0], [0, 1, 0], atol=1e-15)


def test_dh_matrix_is_rz_tz_tx_rx(k):
    theta, d, a, alpha = 0.4, 0.12, 0.5, -0.8
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    expected = np.array(
        [
            [ct, -st * ca, st * sa, a * ct],
            [st, ct * ca, -ct * sa, a * st],
            [0, sa, ca, d],
            [0, 0, 0, 1],
        ]
    )
    got = numeric(
        k.dh(k.theta, k.d, k.a, k.alpha), {k.theta: theta, k.d: d, k.a: a, k.alpha: alpha}
    )
    assert_close(got, expected, atol=1e-15)
    trans = numeric(k.trans(k.dx, k.dy, k.dz), {k.dx: 1.0, k.dy: 2.0, k.dz: 3.0})
    assert_close(trans[:3, 3], [1.0, 2.0, 3.0], atol=0)


@pytest.mark.parametrize(
    ("expr", "zero"),
    [
        ("sin(x)**2 + cos(x)**2 - 1", True),
        ("cos(2*x) - cos(x)**2 + sin(x)**2", True),
        ("sin(x + y) - sin(x)*cos(y) - cos(x)*sin(y)", True),
        ("a*(sin(x)**2 + cos(x)**2) - a", True),
        ("sin(x + y) - sin(x)*cos(y)", False),
        ("cos(x)**2 - 1", False),
        ("a - b", False),
    ],
)
def test_is_zero_decides_trigonometric_identities(k, expr, zero):
    names = {n: sp.Symbol(n, real=True) for n in ("x", "y", "a", "b")}
    assert k.is_zero(sp.sympify(expr, locals=names)) is zero


def test_paper_notation(k):
    assert pretty("cos(dphi)*cos(dbeta) - ca1*dx2") == "cos dφ·cos dβ - cα1·δx2"
    assert pretty("theta1**2*sd1m2") == "θ1²·sd₁₋₂"
    assert matrix_text([["c1", "-s1"], ["s1", "c1"]]) == "[c1, -s1; s1, c1]"
    expr = sp.cos(k.th1 + k.th2) * k.a2 + sp.sin(k.th1) * k.dy1
    assert k.paper_form(expr) == "a2·c1·c2 - a2·s1·s2 + δy1·s1"


def test_require_sympy(monkeypatch):
    assert require_sympy() is sp
    monkeypatch.setitem(sys.modules, "sympy", None)
    with raises_exactly(
        MissingDependencyError, "verify-paper needs sympy: pip install 'semiflex_pin[audit]'"
    ):
        require_sympy()
