"""Tests of semiflex_pin.paper.audit.printed: the transcriptions of the print, numerically."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from helpers import AUDIT_WRONG

from semiflex_pin.paper import closed_forms as cf
from semiflex_pin.paper.audit.printed import EQ32_43, EQ44_55, EQ57_58

# Independent numeric cross-check of the two-link verdicts: evaluate the transcription of
# the print and compare it with the numpy closed forms (themselves tested against products).

_NAMES = {
    "theta1": 0.7,
    "theta2": -1.1,
    "dphi1": 0.3,
    "dphi2": -0.45,
    "alpha1": 0.9,
    "alpha2": -0.6,
    "a1": 0.8,
    "a2": 0.55,
    "d1": 0.12,
    "d2": -0.07,
    "dx1": 0.01,
    "dy1": -0.03,
    "dx2": 0.02,
    "dy2": 0.04,
}


def _numeric_locals(planar: bool) -> dict[str, float]:
    v = dict(_NAMES)
    if planar:
        v.update(alpha1=0.0, alpha2=0.0, d1=0.0, d2=0.0)
    out = dict(v)
    for key, name in [
        ("1", "theta1"),
        ("2", "theta2"),
        ("d1", "dphi1"),
        ("d2", "dphi2"),
        ("a1", "alpha1"),
        ("a2", "alpha2"),
    ]:
        out[f"c{key}"], out[f"s{key}"] = np.cos(v[name]), np.sin(v[name])
    out["c12"], out["s12"] = np.cos(v["theta1"] + v["theta2"]), np.sin(v["theta1"] + v["theta2"])
    out["cd12"], out["sd12"] = np.cos(v["dphi1"] + v["dphi2"]), np.sin(v["dphi1"] + v["dphi2"])
    out["cd1m2"], out["sd1m2"] = np.cos(v["dphi1"] - v["dphi2"]), np.sin(v["dphi1"] - v["dphi2"])
    return out


def _printed_at(form, planar: bool):
    """The test point (floats and sympy Floats), the print's value there, θ and (δx, δy, dφ)."""
    values = _numeric_locals(planar)
    v = {k: sp.Float(x) for k, x in values.items()}
    printed = float(sp.sympify(form.printed, locals=v))
    theta = (values["theta1"], values["theta2"])
    defl = (
        (values["dx1"], values["dy1"], values["dphi1"]),
        (values["dx2"], values["dy2"], values["dphi2"]),
    )
    return values, v, printed, theta, defl


@pytest.mark.parametrize("form", EQ32_43 + EQ44_55, ids=lambda f: f.equation)
def test_printed_two_link_forms_numerically(form):
    planar = int(form.equation) >= 44
    values, v, printed, theta, defl = _printed_at(form, planar)
    a = (values["a1"], values["a2"])
    if planar:
        pose = cf.planar_two_link_pose(theta, defl, a)
    else:
        pose = cf.two_link_pose(
            theta, defl, a, (values["d1"], values["d2"]), (values["alpha1"], values["alpha2"])
        )
    q = form.quantity
    value = pose["xyz".index(q[2]), "notp".index(q[0])]
    assert bool(abs(printed - value) < 1e-12) is (form.equation not in AUDIT_WRONG)
    if form.corrected is not None:
        assert float(sp.sympify(form.corrected, locals=v)) == pytest.approx(value, abs=1e-12)


@pytest.mark.parametrize("form", EQ57_58, ids=lambda f: f.equation)
def test_printed_linearized_forms_numerically(form):
    values, _, printed, theta, defl = _printed_at(form, planar=True)
    pos = cf.planar_two_link_position_linearized(theta, defl, (values["a1"], values["a2"]))
    assert printed == pytest.approx(pos["xy".index(form.quantity[2])], abs=1e-12)
