"""Tests of semiflex_pin.core.layout: the index maps, frames, chains and cache of an arm."""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest
from helpers import assert_close, raises_exactly, ur5_arm

import semiflex_pin as sf
from semiflex_pin.core import ArmLayout


@pytest.fixture(scope="module")
def arms(arm, spatial_arm):
    return {"planar": arm, "spatial": spatial_arm, "ur5": ur5_arm()}


def _idx(model: pin.Model, joint: str, kind: str) -> int:
    return getattr(model.joints[model.getJointId(joint)], kind)


def test_index_maps_are_pinocchios(arms):
    for name, a in arms.items():
        layout, model = a.layout, a.model
        assert layout.theta_q_indices.tolist() == [_idx(model, j, "idx_q") for j in a.joint_names]
        assert layout.theta_v_indices.tolist() == [_idx(model, j, "idx_v") for j in a.joint_names]
        rows = a.deflection_names
        assert layout.deflection_q_indices.tolist() == [
            [_idx(model, j, "idx_q") for j in r] for r in rows
        ], name
        assert layout.deflection_v_indices.tolist() == [
            [_idx(model, j, "idx_v") for j in r] for r in rows
        ], name
        assert layout.deflection_shape == a.deflection_shape
        suffixes = [row.split("_")[-1] for row in rows[0]]
        assert layout.rotation_columns == tuple(
            c for c, s in enumerate(suffixes) if s in ("dpsi", "dbeta", "dphi")
        )
        assert not layout.continuous_joints.any() and layout.plain_q


def test_frames_and_base(arms):
    for a in arms.values():
        layout, model = a.layout, a.model
        assert layout.tip_frame_id == sf.core.find_frame(model, a.tip_frame)
        assert layout.base_frame_id == sf.core.find_frame(model, a.base_frame)
        assert layout.ideal_frame_ids == tuple(
            sf.core.find_frame(model, f"{link}_ideal") for link in a.flexible_links
        )
        assert layout.block_joint_ids == tuple(
            model.frames[sf.core.find_frame(model, f"{link}_actual")].parentJoint
            for link in a.flexible_links
        )
        data = model.createData()
        pin.framesForwardKinematics(model, data, pin.neutral(model))
        assert_close(
            layout.base_inverse_h, data.oMf[layout.base_frame_id].inverse().homogeneous, atol=0
        )
        assert layout.base_is_world == bool(
            np.array_equal(data.oMf[layout.base_frame_id].homogeneous, np.eye(4))
        )


def test_chains_and_blocks_above_walk_the_parents(arms):
    for a in arms.values():
        layout, model = a.layout, a.model
        for fid, frame in enumerate(model.frames):
            walk = []
            j = frame.parentJoint
            while j > 0:
                walk.append(j)
                j = model.parents[j]
            assert layout.chain(fid) == tuple(reversed(walk))
            above = [
                i
                for i, link in enumerate(a.flexible_links)
                if model.frames[sf.core.find_frame(model, f"{link}_actual")].parentJoint in walk
            ]
            assert layout.blocks_above(fid) == tuple(above)
    planar = arms["planar"]
    assert planar.layout.blocks_above(planar.frame_id("link2_ideal")) == (0,)
    assert planar.layout.blocks_above(planar.layout.tip_frame_id) == (0, 1)


def test_unchecked_configuration_equals_the_checked_one(arms):
    rng = np.random.default_rng(3)
    for a in arms.values():
        theta = rng.uniform(-1, 1, len(a.joint_names))
        eps = rng.uniform(-1e-3, 1e-3, a.deflection_shape)
        q = a.layout.configuration(theta, eps)
        assert np.array_equal(q, a.configuration(theta, eps))
        assert q is not a.layout.configuration(theta, eps)  # a new array each call


def test_continuous_joints_take_cos_and_sin(tmp_path):
    from helpers import REFERENCE_URDF

    xml = REFERENCE_URDF.read_text().replace('type="revolute"', 'type="continuous"', 1)
    a = sf.FlexibleArm.from_urdf(xml, tip_frame="tip")
    layout = a.layout
    assert layout.continuous_joints.tolist() == [True, False] and not layout.plain_q
    q = layout.configuration(np.array([0.3, -0.2]), np.zeros(a.deflection_shape))
    i = layout.theta_q_indices[0]
    assert_close(q[i : i + 2], [np.cos(0.3), np.sin(0.3)], atol=0)
    assert q[layout.theta_q_indices[1]] == -0.2


def test_the_layout_is_immutable_and_its_cache_is_one_per_arm(arm):
    layout = arm.layout
    with pytest.raises(ValueError):
        layout.theta_q_indices[0] = 5
    with pytest.raises(ValueError):
        layout.neutral[0] = 1.0
    with pytest.raises(AttributeError):
        layout.tip_frame_id = 0  # type: ignore[misc]
    calls = []

    def make(x):
        calls.append(x)
        return [x]

    first = layout.memo(("test", "memo"), make, 7)
    assert layout.memo(("test", "memo"), make, 8) is first and calls == [7]
    # the per-arm objects of the layers live there: one compiled chain per frame and model
    assert sf.core.program(arm, None, True) is sf.core.program(arm, "tip", True)
    assert sf.kinematics.jacobians.jacobian_data(arm) is layout.memo(("jacobians", "data"), list)
    other = sf.load_reference_arm()
    assert sf.core.program(other, None, True) is not sf.core.program(arm, None, True)


def test_build_refuses_a_moving_base(arm):
    moved = dataclasses.replace(arm.extended, base_link="link1")
    with raises_exactly(
        sf.TopologyError, "base frame 'link1' is moved by a joint; it must be fixed"
    ):
        ArmLayout.build(arm.model, moved, arm.frame_id)
