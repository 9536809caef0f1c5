"""Tests of semiflex_pin.viz.scene: the exaggeration, reach, checks and scene geometry."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from helpers import assert_close, raises_exactly

import semiflex_pin as sf
from semiflex_pin.viz import scene as sc


def test_auto_exaggeration_is_a_round_factor_near_five_percent():
    reach = 0.9
    for d in np.logspace(-9, -1.5, 40):
        f = sc.auto_exaggeration(d, reach)
        mantissa = f / 10 ** math.floor(math.log10(f) + 1e-9)
        assert round(mantissa, 9) in (1.0, 2.0, 5.0)
        assert f * d <= 0.05 * reach * (1 + 1e-9)
        assert f * d > 0.05 * reach / 2.5
    assert sc.auto_exaggeration(0.0, reach) == 1.0
    assert sc.auto_exaggeration(0.2, reach) == 1.0  # never shrinks a large deflection
    assert sc.auto_exaggeration(1e-4, reach) == 200.0


def test_reach(arm, spatial_arm):
    for a in (arm, spatial_arm):  # a1 + a2, whatever the configuration
        assert sc.arm_reach(a) == pytest.approx(0.9, abs=1e-12)


@pytest.mark.parametrize("value", [None, 0, 0.0, 3, 12.5])
def test_good_exaggerations(value):
    assert sc.check_exaggeration(value) == (None if value is None else float(value))


def test_html_path_checks(tmp_path):
    assert sc.check_html_path(tmp_path / "a.html") == tmp_path / "a.html"
    with raises_exactly(
        sf.OutputError, f"cannot write the HTML page {str(tmp_path)!r}: it is a folder"
    ):
        sc.check_html_path(tmp_path)


def test_an_unexaggerated_centreline_is_the_shape_itself():
    rng = np.random.default_rng(3)
    ideal = pin.SE3.Random().homogeneous
    frames = np.array(
        [ideal @ pin.exp6(0.01 * rng.standard_normal(6)).homogeneous for _ in range(5)]
    )
    assert_close(ideal @ sc.exaggerate_centreline(frames, ideal, 1.0), frames, atol=1e-12)
    straight = sc.exaggerate_centreline(frames, ideal, 0.0)  # factor 0: the straight link
    start = (np.linalg.inv(ideal) @ frames[0])[:3, 3]
    for j, G in enumerate(straight):
        assert_close(G[:3, :3], np.eye(3), atol=1e-12)
        assert_close(G[:3, 3], (1 - j / 4) * start, atol=1e-12)


def test_segment_boxes_run_along_the_chords():
    frames = np.tile(np.eye(4), (3, 1, 1))
    frames[1, :3, 3] = [0.1, 0.0, 0.0]
    frames[2, :3, 3] = [0.2, 0.05, 0.0]
    boxes = sc.segment_boxes(frames, np.eye(3))
    assert boxes.shape == (2, 4, 4)
    assert_close(boxes[0, :3, 0], [0.1, 0.0, 0.0]) and assert_close(boxes[0, :3, 3], [0.05, 0, 0])
    assert_close(boxes[1, :3, 0], [0.1, 0.05, 0.0])
    y = boxes[1, :3, 1]
    assert abs(y @ [0.1, 0.05, 0.0]) < 1e-15 and np.linalg.norm(y) == pytest.approx(1.0)


def test_the_camera_sees_every_point_below_the_legend():
    rng = np.random.default_rng(0)
    points = rng.uniform(-0.5, 0.5, (40, 3))
    v = np.array([1.0, -1.0, 0.5]) / np.linalg.norm([1.0, -1.0, 0.5])
    position, target, live = sc.frame_camera(points, v, top=0.2, pad=0.05)
    to_world = np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]], dtype=float)  # three.js → z up
    eye, aim = to_world @ position, to_world @ target
    forward = (aim - eye) / np.linalg.norm(aim - eye)
    assert_close(forward, -v, atol=1e-12)
    right = np.cross(forward, [0, 0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    tan_h = math.tan(math.radians(sc.CAMERA_FOV / 2))
    rel = points - eye
    depth = rel @ forward
    assert (depth > 0).all()
    assert (np.abs(rel @ right) / depth <= tan_h * sc.ASPECT).all()
    assert (rel @ up / depth <= tan_h * (1 - 2 * 0.2)).all()  # the top fifth is the legend's
    assert (rel @ up / depth >= -tan_h).all()
    assert np.linalg.norm(to_world @ live) > np.linalg.norm(points, axis=1).max()


def test_a_planar_arm_is_seen_along_its_joint_axes(arm):
    v = sc.view_direction(arm, np.radians([20.0, 30.0]))
    assert np.linalg.norm(v) == pytest.approx(1.0)
    model = arm.model
    data = model.createData()
    pin.computeJointJacobians(model, data, arm.configuration(np.zeros(2), None))
    axis = data.oMi[model.getJointId("joint1")].rotation[:, 2]
    assert abs(v @ axis) > 0.9
