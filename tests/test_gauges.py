"""Tests of semiflex_pin.paper.gauges: the cantilever's gauge readings, synthetic readings."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import REPO, assert_close, load_script, raises_exactly
from helpers import SYNTHETIC_READINGS_CSV as SHIPPED

import semiflex_pin as sf
from semiflex_pin.deflection import beam_compliance
from semiflex_pin.paper.gauges import cantilever_readings, simulate_readings
from semiflex_pin.paper.rig import ReferenceRig

GEN = load_script(REPO / "examples" / "make_synthetic_readings.py")


# ---------------------------------------------------------------------- beam mechanics
def test_cantilever_readings_match_the_compliance_formulas():
    rng = np.random.default_rng(0)
    section = sf.RectangularSection(width=0.04, height=0.03)
    material = sf.Material.aluminium()
    L = 0.45
    EA = material.youngs_modulus * section.area
    EI = material.youngs_modulus * section.iz
    C, D = beam_compliance(L, section, material)
    for _ in range(5):
        tip = rng.normal(size=3) * (10.0, 10.0, 5.0)
        q = rng.normal(size=2) * 20.0
        up, low, v = cantilever_readings(
            tip, q, L, EA, EI, 0.015, (0.25 * L, 0.75 * L), (L - 1e-4, L, L + 1e-4)
        )
        # tip deflection and slope: the compliance of the beam model
        assert v[1] == pytest.approx(C[1, 1] * tip[1] + C[1, 5] * tip[2] + D[1, 1] * q[1])
        slope = (v[2] - v[0]) / 2e-4  # v is a cubic/quartic: the central difference is exact
        expected = C[5, 1] * tip[1] + C[5, 5] * tip[2] + D[5, 1] * q[1]
        assert slope == pytest.approx(expected, rel=1e-6)
        # eq (60): mean strain of stations symmetric about mid-span times L is the elongation
        assert np.mean([up, low]) * L == pytest.approx(C[0, 0] * tip[0] + D[0, 0] * q[0])
        # bending: the surfaces differ by 2·M·c/EI, M = Mz + Fy (L − x) + qy (L − x)²/2
        x = np.array([0.25 * L, 0.75 * L])
        moment = tip[2] + tip[1] * (L - x) + q[1] * (L - x) ** 2 / 2
        assert_close(low - up, 2 * moment * 0.015 / EI, atol=1e-18, rtol=1e-12)


@pytest.mark.parametrize("xi", [0.5, 0.8])
def test_eq59_chord_slope_under_a_tip_force_and_a_tip_moment(xi):
    L, EI = 0.4, 1.0e3
    _, _, v_force = cantilever_readings((0, 5.0, 0), (0, 0), L, 1e8, EI, 0.01, (0.1,), (xi * L, L))
    _, _, v_moment = cantilever_readings((0, 0, 2.0), (0, 0), L, 1e8, EI, 0.01, (0.1,), (xi * L, L))
    chord_force = (v_force[1] - v_force[0]) / ((1 - xi) * L)
    chord_moment = (v_moment[1] - v_moment[0]) / ((1 - xi) * L)
    # tip slopes PL²/2EI and ML/EI; chord/tip = 1 − (1 − ξ)²/3 and (1 + ξ)/2
    assert chord_force / (5.0 * L**2 / (2 * EI)) == pytest.approx(1 - (1 - xi) ** 2 / 3)
    assert chord_moment / (2.0 * L / EI) == pytest.approx((1 + xi) / 2)


# ---------------------------------------------------------------------- synthetic readings
def test_generator_reproduces_the_shipped_file_exactly():
    assert GEN.make_readings_text() == SHIPPED.read_text()


def test_generator_writes_where_it_is_told(tmp_path):
    out = GEN.main(["--out", str(tmp_path / "x.csv"), "--seed", "3"])
    assert out == tmp_path / "x.csv"
    assert out.read_text() == GEN.make_readings_text(seed=3) != SHIPPED.read_text()


def test_simulate_readings_rejects_noise_without_a_generator(rig_arm):
    with raises_exactly(
        sf.ParameterError,
        "noise needs a random generator: pass rng=np.random.default_rng(seed)",
    ):
        simulate_readings(rig_arm.deflection_model, [[50.0, 0.0]], [1.0], strain_noise=1e-6)


def test_simulate_readings_rejects_a_nonlinear_beam_model(rig_arm):
    beam = ReferenceRig.from_json().beam_model(rig_arm, nonlinear=True, segments=2)
    with raises_exactly(
        sf.ParameterError, "simulate_readings needs a linear beam model, got nonlinear=True"
    ):
        simulate_readings(beam, [[50.0, 0.0]], [1.0])
