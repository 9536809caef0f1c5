"""Tests of semiflex_pin.urdf: inserting virtual deflection joints, and URDFs from DH tables."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from helpers import REFERENCE_URDF, assert_close, raises_exactly

import semiflex_pin as sf
from semiflex_pin.urdf import extend_urdf, load_urdf

LINKS = "world, base_link, link1, link2, tip"


def test_planar_insertion_layout():
    ext = extend_urdf(REFERENCE_URDF)
    assert ext.base_link == "base_link" and ext.tip_link == "tip"
    assert ext.actuated_joints == ("joint1", "joint2")
    info = ext.flexible[0]
    assert (info.link, info.distal_joint, info.ideal_frame, info.actual_frame) == (
        "link1",
        "joint2",
        "link1_ideal",
        "link1_actual",
    )
    assert info.joints == ("link1_dx", "link1_dy", "link1_dphi")
    assert ext.flexible[1].distal_joint == "tip_joint"
    joints = ext.urdf.joint_map
    assert joints["joint2"].parent == "link1_actual"
    assert_close(joints["joint2"].origin, np.eye(4), atol=0)
    assert_close(joints["link1_ideal_joint"].origin[:3, 3], [0.5, 0, 0], atol=0)
    assert [joints[j].type for j in info.joints] == ["prismatic", "prismatic", "revolute"]
    assert [tuple(joints[j].axis) for j in info.joints] == [(1, 0, 0), (0, 1, 0), (0, 0, 1)]
    assert ext.urdf.link_map["link1_dx_link"].inertial is None


def test_spatial_insertion_order():
    ext = extend_urdf(REFERENCE_URDF, dofs="spatial")
    info = ext.flexible[1]
    assert info.joints == tuple(f"link2_{s}" for s in ("dx", "dy", "dz", "dphi", "dbeta", "dpsi"))
    assert info.rows == tuple(f"link2_{s}" for s in ("dx", "dy", "dz", "dpsi", "dbeta", "dphi"))
    axes = [tuple(ext.urdf.joint_map[j].axis) for j in info.joints]
    assert axes == [(1, 0, 0), (0, 1, 0), (0, 0, 1), (0, 0, 1), (0, 1, 0), (1, 0, 0)]


def test_source_is_not_modified():
    urdf, _ = load_urdf(REFERENCE_URDF)
    n = len(urdf.robot.joints)
    extend_urdf(urdf)
    assert len(urdf.robot.joints) == n


def test_choose_one_link():
    ext = extend_urdf(REFERENCE_URDF, flexible_links=["link2"])
    assert [i.link for i in ext.flexible] == ["link2"]
    assert ext.urdf.joint_map["joint2"].parent == "link1"


def test_links_are_sorted_in_chain_order():
    ext = extend_urdf(REFERENCE_URDF, flexible_links=["link2", "link1"])
    assert [i.link for i in ext.flexible] == ["link1", "link2"]


def test_saved_urdf_loads_in_pinocchio_and_yourdfpy(tmp_path):
    import yourdfpy

    path = extend_urdf(REFERENCE_URDF, dofs="spatial").save(tmp_path / "out.urdf")
    model = pin.buildModelFromUrdf(str(path))
    assert model.nq == 14
    robot = yourdfpy.URDF.load(str(path), build_scene_graph=True, load_meshes=False)
    assert robot.num_actuated_joints == 14


def test_urdf_from_dh_layout():
    xml = sf.urdf_from_dh([(0.0, 0.0, 0.5, 0.0), (0.1, 0.0, 0.4, 0.0)])
    urdf, _ = load_urdf(xml)
    assert [link.name for link in urdf.robot.links] == [
        "base_link",
        "link1",
        "frame1",
        "link2",
        "tip",
    ]
    arm = sf.FlexibleArm.from_urdf(xml)
    assert arm.flexible_links == ("link1", "link2")
    assert_close(arm.link_lengths, [0.5, 0.4], atol=1e-15)
    # offset of joint 2 rotates link 2 after link 1's deflection block
    T = arm.forward_kinematics([0.0, -0.1])
    assert_close(T[:3, 3], [0.9, 0, 0], atol=1e-15)


def test_package_mesh_paths_are_kept(tmp_path):
    example_robot_data = pytest.importorskip("example_robot_data")
    src = example_robot_data.load("ur5").urdf
    path = extend_urdf(src, flexible_links=["forearm_link"], tip_frame="tool0").save(
        tmp_path / "ur5_flex.urdf"
    )
    text = path.read_text()
    assert "package://example-robot-data/robots/ur_description/meshes/ur5/visual/" in text


# ---------------------------------------------------------------- bad input
def test_missing_file(tmp_path):
    missing = tmp_path / "nope.urdf"
    with raises_exactly(sf.ModelLoadError, f"URDF file not found: '{missing}'"):
        sf.FlexibleArm.from_urdf(missing)


def test_malformed_xml(tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'></robot>")
    with pytest.raises(sf.ModelLoadError, match=f"^malformed URDF '{bad}': Opening and ending tag"):
        sf.FlexibleArm.from_urdf(bad)


def test_not_a_robot(tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text("<sdf/>")
    with raises_exactly(
        sf.ModelLoadError, f"malformed URDF '{bad}': root element is <sdf>, expected <robot>"
    ):
        extend_urdf(bad)


def test_joint_naming_a_missing_link():
    xml = REFERENCE_URDF.read_text().replace('<child link="link2"/>', '<child link="link9"/>')
    with raises_exactly(
        sf.ModelLoadError,
        "malformed URDF <string>: joint 'joint2' names child link 'link9', which does not exist",
    ):
        extend_urdf(xml)


def test_unknown_link():
    with raises_exactly(sf.UnknownNameError, f"unknown link 'link3'; links are: {LINKS}"):
        extend_urdf(REFERENCE_URDF, flexible_links=["link1", "link3"])


def test_unknown_tip_frame():
    with raises_exactly(
        sf.UnknownNameError, f"tip frame 'tool0' is not a link of this URDF; links are: {LINKS}"
    ):
        sf.FlexibleArm.from_urdf(REFERENCE_URDF, tip_frame="tool0")


def test_link_without_distal_frame():
    with raises_exactly(
        sf.TopologyError,
        "link 'tip' has no distal frame on the chain from 'world' to 'tip': it must be a link "
        "of that chain other than the tip",
    ):
        extend_urdf(REFERENCE_URDF, flexible_links=["tip"])


def test_branch_without_tip_frame():
    example_robot_data = pytest.importorskip("example_robot_data")
    with raises_exactly(
        sf.TopologyError,
        "the chain branches at link 'wrist_3_link' into joints ee_fixed_joint, "
        "wrist_3_link-tool0_fixed_joint: name the tip frame (tip_frame= in Python, --tip on the "
        "command line); candidate tip frames: ee_link, tool0 (or a link of the chain up to "
        "'wrist_3_link')",
    ):
        sf.FlexibleArm.from_urdf(example_robot_data.load("ur5").urdf, tip_frame=None)


def test_bad_dofs():
    with raises_exactly(sf.InvalidOptionError, "dofs must be 'planar' or 'spatial', got 'full'"):
        sf.FlexibleArm.from_urdf(REFERENCE_URDF, dofs="full")


def test_link_named_twice():
    with raises_exactly(
        sf.InvalidOptionError, "flexible_links names a link twice: ['link1', 'link1']"
    ):
        extend_urdf(REFERENCE_URDF, flexible_links=["link1", "link1"])


def test_extending_twice_is_refused(tmp_path):
    path = extend_urdf(REFERENCE_URDF).save(tmp_path / "ext.urdf")
    with pytest.raises(
        sf.TopologyError, match=r"^link 'link1' cannot be extended: the URDF already has \["
    ):
        extend_urdf(path, flexible_links=["link1"])


@pytest.mark.parametrize("jtype", ["floating", "planar"])
def test_unsupported_joint_types(jtype):
    xml = REFERENCE_URDF.read_text().replace(
        'name="world_to_base" type="fixed"', f'name="world_to_base" type="{jtype}"'
    )
    with raises_exactly(
        sf.UnsupportedJointError,
        f"joint 'world_to_base' is of type '{jtype}'; semiflex_pin supports revolute, "
        "continuous, prismatic and fixed joints (a floating base is not supported: remove the "
        "world joint or fix it)",
    ):
        sf.FlexibleArm.from_urdf(xml)


def test_bad_dh_tables():
    with raises_exactly(
        sf.ShapeError,
        "DH table must have shape (n, 4) with rows (theta_offset, d, a, alpha), got shape (2, 3)",
    ):
        sf.urdf_from_dh([[0, 0, 1], [0, 0, 1]])
    with raises_exactly(sf.NonFiniteError, "DH table row 1 is not finite: [0.0, nan, 1.0, 0.0]"):
        sf.urdf_from_dh([[0, 0, 1, 0], [0, np.nan, 1, 0]])
