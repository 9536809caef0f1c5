"""Tests of semiflex_pin.deflection.sections: beam cross-sections and materials."""

from __future__ import annotations

import math

import pytest
from helpers import raises_exactly
from test_beam import ALU

import semiflex_pin as sf


def test_section_properties():
    r = sf.RectangularSection(width=0.04, height=0.01)
    assert (r.area, r.iz, r.iy) == pytest.approx((4e-4, 0.04 * 1e-6 / 12, 0.01 * 0.04**3 / 12))
    # Roark's J vs the exact series for a 4:1 rectangle (beta = 0.281 a b^3)
    assert r.torsion_constant == pytest.approx(0.281 * 0.04 * 0.01**3, rel=3e-3)
    assert sf.RectangularSection(0.02, 0.02).torsion_constant == pytest.approx(
        0.1406 * 0.02**4, rel=3e-3
    )
    assert r.shear_factor() == pytest.approx(5 / 6)
    c = sf.CircularSection(0.02)
    assert c.torsion_constant == pytest.approx(c.iy + c.iz)
    assert c.shear_factor() == pytest.approx(6 / 7)
    t = sf.TubeSection(0.05, 0.002)
    assert t.area == pytest.approx(math.pi * (0.05**2 - 0.046**2) / 4)
    assert t.torsion_constant == pytest.approx(math.pi * (0.05**4 - 0.046**4) / 32)
    assert t.shear_factor() == pytest.approx(0.5, abs=0.03)
    assert sf.TubeSection(0.05, 0.0249999).shear_factor() == pytest.approx(6 / 7, rel=1e-3)


def test_material():
    assert ALU.shear_modulus == pytest.approx(69e9 / (2 * 1.33))
    assert sf.Material(1e9, 1000.0, 0.3, shear_modulus=5e8).shear_modulus == 5e8
    assert sf.Material.steel().youngs_modulus == 200e9


@pytest.mark.parametrize(
    "make, exc, message",
    [
        (
            lambda: sf.RectangularSection(-0.04, 0.01),
            sf.ParameterError,
            "width must be a finite number > 0 [m], got -0.04",
        ),
        (
            lambda: sf.RectangularSection(0.04, 0.0),
            sf.ParameterError,
            "height must be a finite number > 0 [m], got 0.0",
        ),
        (
            lambda: sf.CircularSection(float("nan")),
            sf.ParameterError,
            "diameter must be a finite number > 0 [m], got nan",
        ),
        (
            lambda: sf.TubeSection(0.05, 0.03),
            sf.ParameterError,
            "wall_thickness must be < outer_diameter/2 = 0.025 m, got 0.03",
        ),
        (
            lambda: sf.TubeSection(float("inf"), 0.001),
            sf.ParameterError,
            "outer_diameter must be a finite number > 0 [m], got inf",
        ),
        (
            lambda: sf.Material(0.0, 2700.0),
            sf.ParameterError,
            "youngs_modulus must be a finite number > 0 [Pa], got 0.0",
        ),
        (
            lambda: sf.Material(69e9, -1.0),
            sf.ParameterError,
            "density must be a finite number > 0 [kg/m^3], got -1.0",
        ),
        (
            lambda: sf.Material(69e9, 2700.0, 0.5),
            sf.ParameterError,
            "poissons_ratio must be in (-1, 0.5), got 0.5",
        ),
        (
            lambda: sf.Material(69e9, 2700.0, shear_modulus="x"),
            sf.ParameterError,
            "shear_modulus must be a finite number > 0 [Pa], got 'x'",
        ),
    ],
)
def test_bad_section_and_material(make, exc, message):
    with raises_exactly(exc, message):
        make()
