"""Tests of semiflex_pin.deflection.link_ends: a segmented link's deformed end as its rows."""

from __future__ import annotations

import warnings

import numpy as np
import pinocchio as pin
import pytest
from helpers import EI, RIG, UR5_SECTIONS, UR5_THETA, G, L, assert_close, cantilever, ur5_arm

import semiflex_pin as sf


@pytest.mark.parametrize("case", ["reference", "spatial", "ur5"])
def test_exact_fk_with_the_rows_is_the_segmented_tip(case):
    if case == "ur5":
        arm = ur5_arm()
        beam = sf.BeamModel(arm, UR5_SECTIONS, sf.Material.aluminium(), nonlinear=True)
        theta, payload = UR5_THETA, 2.0
    else:
        arm = sf.load_reference_arm("planar" if case == "reference" else "spatial")
        beam = RIG.beam_model(arm, nonlinear=True, segments=5)
        theta, payload = np.radians([-35.0, 70.0]), 4.0
    seg = beam.segmented
    eq = seg.equilibrium(theta, payload)
    pin.framesForwardKinematics(seg.model, seg.data, eq.q)
    base = seg.data.oMf[seg.model.getFrameId(arm.base_frame)]
    expected = (base.inverse() * seg.data.oMf[seg.model.getFrameId(arm.tip_frame)]).homogeneous
    assert_close(arm.forward_kinematics(theta, beam(theta, payload)), expected, atol=1e-15)


def test_exact_fk_with_the_rows_is_the_segmented_tip_at_large_rotations():
    arm, beam = cantilever(6)
    payload = 5.0 * EI / L**2 / G
    seg = beam.segmented
    eq = seg.equilibrium(np.array([0.4]), payload)
    pin.framesForwardKinematics(seg.model, seg.data, eq.q)
    expected = seg.data.oMf[seg.model.getFrameId("tip")]
    base = seg.data.oMf[seg.model.getFrameId("base_link")]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", sf.LinearizationWarning)
        pose = arm.forward_kinematics([0.4], beam([0.4], payload))
    assert_close(pose, (base.inverse() * expected).homogeneous, atol=1e-15)
    assert beam([0.4], payload)[0, 2] < -1.0  # more than 1 rad of tip rotation
