"""Tests of semiflex_pin.deflection.lumping: a segmented link's mass lumped onto its segments."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from helpers import (
    EI,
    MATERIAL,
    RIG,
    STRIP,
    UR5_SECTIONS,
    G,
    L,
    assert_close,
    one_link_urdf,
    raises_exactly,
    ur5_arm,
)

import semiflex_pin as sf
from semiflex_pin.deflection.lumping import moment_weights
from semiflex_pin.deflection.nonlinear import SegmentedBeams


def test_a_lateral_offset_of_the_centre_of_mass_is_lumped_exactly_from_two_segments():
    # the link stands up (theta = pi/2) with its centre of mass e to its side: its weight is
    # then a distributed moment mu = w e, whose linear tip deflection is mu L^3 / 3EI and
    # tip rotation mu L^2 / 2EI (r' = mu (L - x) / EI integrated twice, by hand here); the
    # lumps' offsets integrate it exactly for k >= 2, k = 1 (the trapezoid) leaves -1/4
    e = 0.05
    urdf = one_link_urdf(L, 1e-6 * EI / L**2 / G, (L / 2, e, 0.0))
    mu = 1e-6 * EI / L**3 * e
    arm = sf.FlexibleArm.from_urdf(urdf)
    linear = sf.BeamModel(arm, STRIP, MATERIAL)([math.pi / 2], 0.0)
    assert linear[0, 1] == pytest.approx(mu * L**3 / (3 * EI), rel=1e-12)
    assert linear[0, 2] == pytest.approx(mu * L**2 / (2 * EI), rel=1e-12)
    for k in (1, 2, 3, 4, 8):
        eps = sf.NonlinearBeamModel(arm, STRIP, MATERIAL, segments=k)([math.pi / 2], 0.0)
        lumped = 1 - 1 / 4 if k == 1 else 1.0
        assert eps[0, 1] == pytest.approx(mu * L**3 / (3 * EI) * lumped, rel=1e-5)
        assert eps[0, 2] == pytest.approx(mu * L**2 / (2 * EI), rel=1e-5)


def test_moment_weights_integrate_quadratics_exactly():
    assert_close(moment_weights(1), [0.5, 0.5], atol=0)
    assert_close(moment_weights(2), [1 / 3, 4 / 3, 1 / 3], atol=1e-15)  # Simpson
    assert_close(moment_weights(3), [3 / 8, 9 / 8, 9 / 8, 3 / 8], atol=1e-15)  # 3/8 rule
    for k in range(2, 12):
        x = np.arange(k + 1.0)
        w = moment_weights(k)
        assert [w.sum(), w @ x, w @ x**2] == pytest.approx([k, k**2 / 2, k**3 / 3], rel=1e-14)


def test_the_link_mass_keeps_its_total_and_centre_of_mass(spatial_arm):
    for arm, beam in (
        (spatial_arm, RIG.beam_model(spatial_arm, nonlinear=True, segments=3)),
        (ur5_arm(), None),
    ):
        if beam is None:
            beam = sf.BeamModel(
                arm, UR5_SECTIONS, sf.Material.aluminium(), nonlinear=True, segments=5
            )
        seg = beam.segmented
        theta = np.linspace(0.3, -0.6, len(arm.joint_names))
        q = pin.neutral(seg.model)
        for name, value in zip(arm.joint_names, theta):
            q[seg.model.joints[seg.model.getJointId(name)].idx_q] = value
        expected = pin.centerOfMass(arm.model, arm.model.createData(), arm.configuration(theta))
        com = pin.centerOfMass(seg.model, seg.model.createData(), q)
        assert_close(com, expected, atol=1e-15, what="centre of mass")
        assert pin.computeTotalMass(seg.model) == pytest.approx(
            pin.computeTotalMass(arm.model), rel=1e-15
        )


def _total_inertia(seg: SegmentedBeams) -> pin.Inertia:
    """The whole segmented model's inertia in the world at θ = 0, z = 0."""
    data = seg.model.createData()
    pin.forwardKinematics(seg.model, data, seg.configuration(np.zeros(2)))
    total = pin.Inertia.Zero()
    for j in range(1, seg.model.njoints):
        total = total + data.oMi[j].act(seg.model.inertias[j])
    return total


def test_the_lumps_are_the_link_mass_and_the_section_inertia_is_spread_over_them():
    ref = sf.load_reference_arm()
    beam = RIG.beam_model(ref)
    plain = SegmentedBeams(beam.beams, 3)
    I_s = np.array([np.diag([1e-5, 2e-5, 3e-5]), np.diag([4e-6, 5e-6, 6e-6])])
    rotary = SegmentedBeams(beam.beams, 3, section_inertia=I_s)
    for i in range(2):
        points = rotary.mass_points(i)
        joints = {p[0] for p in points}
        assert joints <= {int(rotary.carriers[i]), *rotary.segment_joints[i, :, -1].tolist()}
        assert sum(p[2] for p in points) == pytest.approx(RIG.link_mass(i), rel=1e-14)
    a, b = _total_inertia(plain), _total_inertia(rotary)
    assert b.mass == pytest.approx(a.mass, rel=1e-15)
    assert_close(b.lever, a.lever, atol=1e-15, what="centre of mass")
    # O_i^I of both links is the world's orientation turned by the base (θ = 0)
    data = rotary.model.createData()
    pin.framesForwardKinematics(rotary.model, data, rotary.configuration(np.zeros(2)))
    R = [data.oMf[int(rotary.segment_frames[i, 0])].rotation for i in range(2)]
    expected = sum(R[i] @ I_s[i] @ R[i].T for i in range(2))
    assert_close(b.inertia - a.inertia, expected, atol=1e-15, what="rotary inertia")
    # the lumps' inertia about the link's centre of mass: the bar's plus m·h²/36 (mid-span)
    h = ref.link_lengths[0] / 3
    excess = RIG.link_mass(0) * h * h / 36 * np.diag([0.0, 1.0, 1.0])
    assert_close(plain.lumped_inertia(0) - beam.link_weights[0].inertia(), excess, atol=1e-15)
    with raises_exactly(
        sf.ShapeError,
        "section_inertia must have shape (2, 3, 3) [kg·m²] (one per flexible link), got (3, 3)",
    ):
        SegmentedBeams(beam.beams, 3, section_inertia=np.eye(3))


@pytest.mark.parametrize("segments", [0, -2, 2.5, True, "8", None])
def test_segments_must_be_an_integer_of_at_least_one(segments):
    ref = sf.load_reference_arm()
    with raises_exactly(sf.ParameterError, f"segments must be an integer >= 1, got {segments!r}"):
        RIG.beam_model(ref, nonlinear=True, segments=segments)
