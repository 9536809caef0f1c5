"""Tests of semiflex_pin.workspace: error maps equal single-configuration evaluations."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from helpers import REFERENCE_URDF, assert_close, raises_exactly

import semiflex_pin as sf
from semiflex_pin import cli
from semiflex_pin.paper.rig import ReferenceRig
from semiflex_pin.workspace import CHANNELS, error_map, joint_ranges, write_error_map


@pytest.fixture(scope="module")
def emap(arm) -> sf.workspace.ErrorMap:
    return error_map(arm, resolution=9, payload=1.5, chunk_size=10)


def test_grid_covers_the_joint_limits(arm, emap):
    assert joint_ranges(arm) == ((-math.pi, math.pi), (-math.pi, math.pi))
    assert_close(emap.theta1, np.linspace(-math.pi, math.pi, 9), atol=0)
    assert_close(emap.theta2, np.linspace(-math.pi, math.pi, 9), atol=0)
    assert emap.rigid.shape == (9, 9, 3) and emap.tip_deflection.shape == (9, 9)
    assert emap.resolution == 9 and emap.payload == 1.5


def test_map_values_equal_single_evaluations(arm, emap):
    for i, j in [(0, 0), (2, 7), (4, 4), (8, 3), (6, 1)]:
        theta = np.array([emap.theta1[i], emap.theta2[j]])
        eps = arm.deflection(theta, 1.5)
        exact = arm.forward_kinematics(theta, eps)[:3, 3]
        lin = arm.forward_kinematics(theta, eps, linearized=True)[:3, 3]
        rigid = arm.forward_kinematics(theta)[:3, 3]
        assert_close(emap.rigid[i, j], rigid, atol=1e-15)
        assert_close(emap.linearization_error[i, j], np.linalg.norm(lin - exact), atol=1e-15)
        assert_close(emap.tip_deflection[i, j], np.linalg.norm(exact - rigid), atol=1e-15)
    assert emap.tip_deflection.max() > 1e-5  # the load does bend the arm


def test_worst_point_and_array_layout(emap):
    value, t1, t2 = emap.worst("linearization_error")
    assert value == emap.linearization_error.max()
    i, j = list(emap.theta1).index(t1), list(emap.theta2).index(t2)
    assert emap.linearization_error[i, j] == value
    full = emap.as_array()
    assert full.shape == (9, 9, len(CHANNELS))
    assert full[2, 5, 0] == emap.theta1[2] and full[2, 5, 1] == emap.theta2[5]
    assert np.array_equal(full[..., 2:5], emap.rigid)
    assert np.array_equal(full[..., CHANNELS.index("tip_deflection")], emap.tip_deflection)


def test_joint_limits_narrow_the_grid():
    xml = REFERENCE_URDF.read_text().replace(
        'lower="-3.141592653589793" upper="3.141592653589793"', 'lower="-1" upper="2"', 1
    )
    arm = sf.FlexibleArm.from_urdf(xml)
    arm.set_deflection_model(lambda theta, payload: np.zeros((2, 3)))
    assert joint_ranges(arm) == ((-1.0, 2.0), (-math.pi, math.pi))
    small = error_map(arm, resolution=3)
    assert_close(small.theta1, [-1.0, 0.5, 2.0], atol=0)
    assert np.array_equal(small.tip_deflection, np.zeros((3, 3)))


def test_files_written(emap, tmp_path):
    files = write_error_map(emap, tmp_path / "out")
    names = sorted(p.name for p in files)
    assert names == sorted(
        ["error_map.npy", "error_map.json", "linearization_error.png", "tip_deflection.png"]
    )
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == names  # no temporary left
    assert np.array_equal(np.load(tmp_path / "out" / "error_map.npy"), emap.as_array())
    meta = json.loads((tmp_path / "out" / "error_map.json").read_text())
    assert meta["channels"] == list(CHANNELS) and meta["shape"] == [9, 9, 7]
    assert meta["payload_kg"] == 1.5
    assert meta["max_tip_deflection_m"]["value"] == emap.tip_deflection.max()
    for png in ("linearization_error.png", "tip_deflection.png"):
        data = (tmp_path / "out" / png).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20_000


def test_bad_inputs(arm, tmp_path, emap):
    with raises_exactly(sf.ParameterError, "resolution must be an integer >= 2, got 1"):
        error_map(arm, resolution=1)
    with raises_exactly(sf.ParameterError, "resolution must be an integer >= 2, got 2.5"):
        error_map(arm, resolution=2.5)
    with raises_exactly(sf.ParameterError, "payload must be >= 0 kg, got -1.0"):
        error_map(arm, resolution=2, payload=-1.0)
    with raises_exactly(sf.NonFiniteError, "payload must be finite [kg], got nan"):
        error_map(arm, resolution=200, payload=float("nan"))
    with raises_exactly(sf.InvalidOptionError, "chunk_size must be an integer >= 1, got 0"):
        error_map(arm, resolution=2, chunk_size=0)
    with raises_exactly(
        sf.ParameterError,
        "workers must be None, an integer >= 1 or a concurrent.futures.Executor, got 0",
    ):
        error_map(arm, resolution=2, workers=0)
    dh = [(0.0, 0.0, 0.3, 0.0)] * 3
    three = sf.FlexibleArm.from_urdf(sf.urdf_from_dh(dh))
    with raises_exactly(
        sf.InvalidOptionError,
        "an error map sweeps two joints; this arm has 3: ('joint1', 'joint2', 'joint3')",
    ):
        error_map(three, resolution=3)
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(sf.OutputError, match="cannot write to output directory"):
        write_error_map(emap, blocker / "sub")


def test_cli_map(tmp_path, capsys):
    assert cli.main(["map", "--resolution", "12", "--payload", "2", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "reference arm, payload 2 kg: 12 x 12 grid" in out
    assert "max |p_lin - p_exact| = " in out and f"wrote {tmp_path / 'error_map.npy'}" in out
    assert (tmp_path / "tip_deflection.png").exists()


def test_cli_map_rejects_a_resolution_of_one(tmp_path, capsys):
    assert cli.main(["map", "--resolution", "1", "--out", str(tmp_path)]) == 2
    assert capsys.readouterr().err == (
        "semiflex: error: resolution must be an integer >= 2, got 1\n"
    )
    assert not any(tmp_path.iterdir())


def test_workers_reach_the_nonlinear_model():
    arm = sf.load_reference_arm()
    arm.set_deflection_model(ReferenceRig.from_json().beam_model(arm, nonlinear=True, segments=2))
    one = error_map(arm, resolution=4, payload=3.0, chunk_size=5)
    two = error_map(arm, resolution=4, payload=3.0, chunk_size=5, workers=2)
    assert np.array_equal(one.as_array(), two.as_array())
    thetas = np.stack(np.meshgrid(one.theta1, one.theta2, indexing="ij"), -1).reshape(-1, 2)
    tips = arm.tip_position_batch(thetas, np.full(16, 3.0))
    rigid = arm.forward_kinematics_batch(thetas)[:, :3, 3]
    assert_close(one.tip_deflection.ravel(), np.linalg.norm(tips - rigid, axis=1), atol=1e-15)
