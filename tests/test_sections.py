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


# ---------------------------------------------------------------------- ranges (issue 19)
@pytest.mark.parametrize(
    "make, message",
    [
        (lambda: sf.CircularSection(True), "diameter must be a finite number > 0 [m], got True"),
        (
            lambda: sf.CircularSection("0.05"),
            "diameter must be a finite number > 0 [m], got '0.05'",
        ),
        (
            lambda: sf.RectangularSection(0.04, 1 + 0j),
            "height must be a finite number > 0 [m], got (1+0j)",
        ),
        (
            lambda: sf.CircularSection(1e-80),  # I = 5e-322 m^4: a NameError in the statics
            "diameter must be from 1e-09 to 1000 m (a nanometre to a kilometre), got 1e-80",
        ),
        (
            lambda: sf.TubeSection(0.05, 1e-300),  # A = 0 by cancellation: ZeroDivisionError
            "wall_thickness must be from 1e-09 to 1000 m (a nanometre to a kilometre), got 1e-300",
        ),
        (
            lambda: sf.CircularSection(1e200),  # d**2 overflows: a raw OverflowError
            "diameter must be from 1e-09 to 1000 m (a nanometre to a kilometre), got 1e+200",
        ),
        (
            lambda: sf.Material(1e-300, 2700.0),  # 1e307 m deflections, "inf %"
            "youngs_modulus must be from 1000 to 1e+13 Pa (soft gels to diamond), got 1e-300",
        ),
        (
            lambda: sf.Material(1e20, 2700.0),
            "youngs_modulus must be from 1000 to 1e+13 Pa (soft gels to diamond), got 1e+20",
        ),
        (
            lambda: sf.Material(69e9, 2700.0, shear_modulus=1.0),
            "shear_modulus must be from 1000 to 1e+13 Pa (soft gels to diamond), got 1.0",
        ),
        (
            lambda: sf.Material(1e13, 2700.0, poissons_ratio=-0.9999),
            f"shear_modulus E / (2 (1 + nu)) = {1e13 / (2.0 * (1.0 - 0.9999))!r} Pa (E = "
            "10000000000000.0 Pa, nu = -0.9999) must be from 1000 to 1e+13 Pa: give it",
        ),
        (
            lambda: sf.Material(True, 2700.0),
            "youngs_modulus must be a finite number > 0 [Pa], got True",
        ),
        (
            lambda: sf.Material(69e9, "2700"),
            "density must be a finite number > 0 [kg/m^3], got '2700'",
        ),
        (
            lambda: sf.Material(69e9, 1e-310),
            "density must be a normal float > 0 [kg/m^3], got 1e-310",
        ),
        (
            lambda: sf.Material(69e9, 2700.0, False),
            "poissons_ratio must be in (-1, 0.5), got False",
        ),
        (
            lambda: sf.Material(69e9, 2700.0, "0.3"),
            "poissons_ratio must be in (-1, 0.5), got '0.3'",
        ),
    ],
)
def test_sections_and_materials_outside_their_physical_range_are_refused(make, message):
    with raises_exactly(sf.ParameterError, message):
        make()


def test_the_ends_of_the_ranges_are_accepted_with_finite_properties():
    lo, hi = sf.deflection.sections.DIMENSION_RANGE
    for section in (
        sf.CircularSection(lo),
        sf.CircularSection(hi),
        sf.RectangularSection(lo, hi),
        sf.TubeSection(hi, lo),  # the thinnest wall on the widest tube
        sf.TubeSection(2.5 * lo, lo),
    ):
        values = [section.area, section.iy, section.iz, section.torsion_constant]
        assert all(sf.deflection.sections.NORMAL_RANGE[0] < v < math.inf for v in values)
    for E in sf.deflection.sections.MODULUS_RANGE:
        assert sf.Material(E, 2700.0, shear_modulus=1e6).youngs_modulus == E


def test_a_thin_tube_keeps_its_area_and_second_moment_without_cancellation():
    # t = 1e-9 m on D = 1 m: D^2 - d^2 in floats keeps ~7 digits; pi t (D - t) keeps all
    D, t = 1.0, 1e-9
    tube = sf.TubeSection(D, t)
    from fractions import Fraction

    exact_area = Fraction(D) ** 2 - (Fraction(D) - 2 * Fraction(t)) ** 2  # times pi/4
    assert tube.area == pytest.approx(math.pi / 4 * float(exact_area), rel=1e-15)
    d = Fraction(D) - 2 * Fraction(t)
    exact_i = Fraction(D) ** 4 - d**4  # times pi/64
    assert tube.iy == pytest.approx(math.pi / 64 * float(exact_i), rel=1e-15)


class _Tiny(sf.Section):
    """A section of the user's whose area underflows (as a too small shape would)."""

    area = 1e-320
    iy = iz = torsion_constant = 1e-12

    def shear_factor(self, poissons_ratio: float = 0.0) -> float:
        return 5.0 / 6.0

    def __repr__(self) -> str:
        return "_Tiny()"


def test_check_properties_names_a_property_that_is_not_a_normal_float():
    with raises_exactly(
        sf.ParameterError,
        "_Tiny() has area A = 1e-320 m^2, which underflows: a section's area, second moments "
        "and torsion constant must be normal floats from 2.225e-308 to 1.798e+308",
    ):
        _Tiny().check_properties()


def test_a_section_type_declared_with_its_short_form_is_read_and_written_everywhere():
    """One declaration registers a shape for the CLI's, the JSON's and format's short forms."""
    from dataclasses import dataclass

    from semiflex_pin import spec
    from semiflex_pin.deflection import Section, ShortForm
    from semiflex_pin.deflection.sections import SECTION_FORMS

    registered = dict(SECTION_FORMS)
    try:

        @dataclass(frozen=True)
        class Slab(Section, short_form=ShortForm("slab", ("width", "depth"), ("B", "D"))):
            width: float
            depth: float

            @property
            def area(self) -> float:
                return self.width * self.depth

            @property
            def iy(self) -> float:
                return self.depth * self.width**3 / 12

            @property
            def iz(self) -> float:
                return self.width * self.depth**3 / 12

            @property
            def torsion_constant(self) -> float:
                return 0.1

            def shear_factor(self, poissons_ratio: float = 0.0) -> float:
                return 5.0 / 6.0

        assert SECTION_FORMS[Slab].dimensions == ("width", "depth")
        assert spec.parse_section("slab:0.02,0.01") == Slab(0.02, 0.01)
        assert spec.format_section(Slab(0.02, 0.01)) == "slab:0.02,0.01"
        raw = {"reference_arm": True, "section": {"shape": "slab", "width": 0.02, "depth": 0.01}}
        assert spec.ArmSpec.from_dict(raw).section == Slab(0.02, 0.01)
        with raises_exactly(
            sf.InvalidOptionError,
            "section 'hex:1': unknown shape 'hex'; expected tube:D,T, rect:W,H, circle:D or "
            "slab:B,D [m]",
        ):
            spec.parse_section("hex:1")
    finally:
        SECTION_FORMS.clear()
        SECTION_FORMS.update(registered)
    with raises_exactly(
        sf.InvalidOptionError,
        "section 'slab:1,2': unknown shape 'slab'; expected tube:D,T, rect:W,H or circle:D [m]",
    ):
        spec.parse_section("slab:1,2")
