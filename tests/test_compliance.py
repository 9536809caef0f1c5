"""Tests of semiflex_pin.deflection.compliance: cantilever compliances by the hand formulas."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import ALU, RIG, SECTION, G, assert_close, one_link, one_link_urdf, raises_exactly

import semiflex_pin as sf


@pytest.mark.filterwarnings("ignore::semiflex_pin.BeamRangeWarning")  # -1.1: 1.1 % estimated
@pytest.mark.parametrize("angle", [0.0, 0.4, -1.1])
def test_single_massless_link_tip_load(angle):
    L, P = 0.7, 2.5
    arm = one_link([0.0, 0.0, L, 0.0], gravity=[0.0, -G, 0.0])
    beam = sf.BeamModel(arm, SECTION, ALU)
    E, A, Iz = ALU.youngs_modulus, SECTION.area, SECTION.iz
    fx, fy = -P * G * math.sin(angle), -P * G * math.cos(angle)
    expected = [[fx * L / (E * A), fy * L**3 / (3 * E * Iz), fy * L**2 / (2 * E * Iz)]]
    assert_close(beam([angle], P), expected, atol=0, rtol=1e-13)
    assert_close(beam.wrenches([angle], P), [[fx, fy, 0, 0, 0, 0]], atol=1e-13)
    assert_close(beam([angle], 0.0), np.zeros((1, 3)), atol=0)  # massless: no self-weight


def test_beam_along_z_uses_the_section_height_along_the_beam_y():
    # link along the z axis of its frame (DH d = L); gravity along -x of the world:
    # beam frame x = z, y = x, z = y of O^I (cyclic), so the load is along beam -y and
    # bends about beam z with Iz = w h^3 / 12 (h along O^I x).
    L, P = 0.5, 1.5
    arm = one_link([0.0, L, 0.0, 0.0], gravity=[-G, 0.0, 0.0], dofs="spatial")
    beam = sf.BeamModel(arm, SECTION, ALU)
    assert_close(beam.beam_rotations[0], [[0, 1, 0], [0, 0, 1], [1, 0, 0]], atol=1e-15)
    E, Iz = ALU.youngs_modulus, SECTION.iz
    F = P * G
    # (dx, dy, dz, dpsi, dbeta, dphi): tip moves -x, turns about -y
    expected = [[-F * L**3 / (3 * E * Iz), 0, 0, 0, -F * L**2 / (2 * E * Iz), 0]]
    assert_close(beam([0.0], P), expected, atol=1e-20, rtol=1e-13)


def test_spatial_out_of_plane_signs():
    # link along x, gravity along -z of O^I: dz = -F L^3/3EIy, dbeta = +F L^2/2EIy
    L, P = 0.6, 1.0
    arm = one_link([0.0, 0.0, L, 0.0], gravity=[0.0, 0.0, -G], dofs="spatial")
    beam = sf.BeamModel(arm, SECTION, ALU, timoshenko=False)
    E, Iy, F = ALU.youngs_modulus, SECTION.iy, P * G
    expected = [[0, 0, -F * L**3 / (3 * E * Iy), 0, F * L**2 / (2 * E * Iy), 0]]
    assert_close(beam([0.3], P), expected, atol=1e-22, rtol=1e-13)


def test_timoshenko_adds_exactly_the_shear_terms(ref_planar):
    theta, P = np.radians([14.0, 20.0]), 1.0
    eb = RIG.beam_model(ref_planar)
    ti = RIG.beam_model(ref_planar, timoshenko=True)
    kappa = RIG.section().shear_factor(RIG.poissons_ratio)
    GA = RIG.material().shear_modulus * RIG.area
    w = eb.wrenches(theta, P)
    grav = np.array([[-G * math.sin(a), -G * math.cos(a)] for a in np.cumsum(theta)])
    diff = ti(theta, P) - eb(theta, P)
    for i, L in enumerate(RIG.lengths):
        qy = RIG.link_mass(i) * grav[i, 1] / L
        expected_dy = L / (kappa * GA) * w[i, 1] + qy * L**2 / (2 * kappa * GA)
        assert_close(diff[i], [0.0, expected_dy, 0.0], atol=1e-22, rtol=1e-9)
    no_self = RIG.beam_model(ref_planar, timoshenko=True, include_self_weight=False)
    base = RIG.beam_model(ref_planar, include_self_weight=False)
    d = no_self(theta, P) - base(theta, P)
    assert_close(
        d[:, 1],
        [L / (kappa * GA) * w[i, 1] for i, L in enumerate(RIG.lengths)],
        atol=1e-22,
        rtol=1e-9,
    )


# ---------------------------------------------------------------------- ranges (issue 19)
@pytest.mark.parametrize(
    ("length", "term", "value", "trouble"),
    [
        (1e100, "L⁴/(8·E·Iz)", "inf m²/N", "overflows"),
        (1e-100, "L⁴/(8·E·Iz)", "0 m²/N", "underflows"),
    ],
)
def test_a_compliance_out_of_the_normal_floats_is_refused_at_set_up_naming_the_link(
    length, term, value, trouble
):
    with raises_exactly(
        sf.ParameterError,
        f"link 'link1': its compliance {term} = {value} {trouble} (length {length!r} m, "
        f"{SECTION!r}, E = {ALU.youngs_modulus!r} Pa, G = {ALU.shear_modulus!r} Pa); a "
        "compliance must be a normal float, 2.225e-308 to 1.798e+308",
    ):
        sf.deflection.beam_compliance(length, SECTION, ALU, name="link 'link1'")


def test_a_section_of_the_users_that_underflows_is_refused_by_the_beam_model():
    from helpers import TinySection

    arm = one_link([0.0, 0.0, 0.5, 0.0], gravity=[0.0, -G, 0.0])
    with raises_exactly(
        sf.ParameterError,
        "link 'link1': TinySection() has area A = 1e-320 m^2, which underflows: a section's area, "
        "second moments and torsion constant must be normal floats from 2.225e-308 to "
        "1.798e+308",
    ):
        sf.BeamModel(arm, TinySection(), ALU)


@pytest.mark.parametrize(
    ("nonlinear", "beam"),
    [(False, "link 'link1'"), (True, r"link 'link1' \(a segment of 8\)")],  # its own beams
)
def test_a_link_too_long_for_a_finite_compliance_is_refused_by_the_beam_model(nonlinear, beam):
    arm = sf.FlexibleArm.from_urdf(one_link_urdf(1e100, 1.0))
    with pytest.raises(sf.ParameterError, match=rf"^{beam}: its compliance .* overflows"):
        sf.BeamModel(arm, SECTION, ALU, nonlinear=nonlinear)
