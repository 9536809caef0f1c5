"""Tests of semiflex_pin.deflection.segments: the segmented model's joints, frames, stiffness."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from helpers import MATERIAL, RIG, STRIP, assert_close, raises_exactly

import semiflex_pin as sf
from semiflex_pin.deflection.nonlinear import (
    SegmentedBeams,
)


def test_segment_frames_and_the_payload_reset():
    ref = sf.load_reference_arm()
    seg = SegmentedBeams(RIG.beam_model(ref).beams, 4)
    data = seg.model.createData()
    pin.framesForwardKinematics(seg.model, data, seg.configuration(np.zeros(2)))
    for i, link in enumerate(ref.flexible_links):
        frames = seg.segment_frames[i]
        assert [seg.model.frames[int(f)].name for f in frames] == [f"{link}_start"] + [
            f"{link}_seg{s}_end" for s in range(1, 5)
        ]
        start = data.oMf[int(frames[0])]
        along = [start.actInv(data.oMf[int(f)]).translation for f in frames]
        L = ref.link_lengths[i]
        assert_close(np.array(along), np.outer(np.linspace(0, L, 5), [1, 0, 0]), atol=1e-15)
    empty = pin.computeTotalMass(seg.model)
    seg.set_payload(2.5)
    assert pin.computeTotalMass(seg.model) == pytest.approx(empty + 2.5, rel=1e-15)
    seg.set_payload(0.0)
    assert pin.computeTotalMass(seg.model) == pytest.approx(empty, rel=1e-15)


def test_a_planar_link_that_bends_out_of_its_plane_is_refused():
    # the link runs along its joint axis (DH d): its bending couples the planar rows with
    # out-of-plane loads, which planar virtual joints cannot carry
    arm = sf.FlexibleArm.from_urdf(sf.urdf_from_dh([[0.0, 0.5, 0.0, 0.0]]))
    with raises_exactly(
        sf.InvalidOptionError,
        "nonlinear=True needs link 'link1' of this planar arm to bend in the plane of its "
        "rows ('dx', 'dy', 'dphi'), but its beam frame (columns x, y, z in O_i^I: "
        "[[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]]) couples them with out-of-plane "
        "loads; use dofs='spatial'",
    ):
        sf.BeamModel(arm, STRIP, MATERIAL, nonlinear=True)
