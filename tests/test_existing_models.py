"""Tests of the base frame O0 (``base_frame=``, ``--base``) and of arms from existing models.

``FlexibleArm.from_model`` takes a ``pin.Model`` built in code, from a URDF or from an MJCF
(issue 19, items 6 and 9). Poses are checked against a plain Pinocchio model of the source
robot, not against the arm run twice.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from helpers import assert_close, raises_exactly

import semiflex_pin as sf
from semiflex_pin.cli import main


def _joint(name, jtype, parent, child, xyz, rpy="0 0 0", axis="0 0 1"):
    return (
        f'<joint name="{name}" type="{jtype}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{xyz}" rpy="{rpy}"/><axis xyz="{axis}"/>'
        '<limit lower="-3" upper="3" effort="10" velocity="2"/></joint>'
    )


def _link(name, mass=1.0):
    return (
        f'<link name="{name}"><inertial><origin xyz="0.1 0 0" rpy="0 0 0"/>'
        f'<mass value="{mass!r}"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="2e-3" iyz="0" '
        'izz="2e-3"/></inertial></link>'
    )


def _two_link(extra_links: str, extra_joints: str) -> str:
    """A two-joint arm on a ``world`` root with no ``base_link`` of its own."""
    return f"""<?xml version="1.0"?>
<robot name="marked">
  {_link("world", 3.0)}{_link("link1")}{_link("link2")}<link name="tip"/>{extra_links}
  {_joint("joint1", "revolute", "world", "link1", "0 0 0.1", axis="0 0 1")}
  {_joint("joint2", "revolute", "link1", "link2", "0.5 0 0", axis="0 1 0")}
  {_joint("tip_joint", "fixed", "link2", "tip", "0.4 0 0")}
  {extra_joints}
</robot>
"""


#: ``base_link`` is a marker fixed to the root off the chain, turned and shifted.
MARKER_URDF = _two_link(
    '<link name="base_link"/>',
    _joint("marker_joint", "fixed", "world", "base_link", "0.3 0.2 0", rpy="0 0 0.7"),
)
#: ``base_link`` is a body on a side branch moved by a joint of its own (a sensor mount).
SIDE_URDF = _two_link(
    _link("base_link", 0.5),
    _joint("mount", "revolute", "link1", "base_link", "0.1 0.2 0"),
)


def _pose_in(xml: str, frame: str, base: str, q) -> np.ndarray:
    """Pose of ``frame`` in ``base`` from a plain Pinocchio model of the source URDF."""
    model = pin.buildModelFromXML(xml)
    data = model.createData()
    pin.framesForwardKinematics(model, data, np.asarray(q, dtype=float))
    pose = data.oMf[model.getFrameId(base)].inverse() * data.oMf[model.getFrameId(frame)]
    return pose.homogeneous


def test_a_base_link_marker_off_the_chain_does_not_become_o0():
    # on main, O0 was the marker: every pose was expressed in its turned frame
    arm = sf.FlexibleArm.from_urdf(MARKER_URDF, flexible_links=["link1"], tip_frame="tip")
    assert arm.base_frame == "world"
    theta = np.array([0.4, -0.3])
    assert_close(arm.forward_kinematics(theta), _pose_in(MARKER_URDF, "tip", "world", theta))
    # named, the marker is a valid O0: it is fixed to the root
    marked = sf.FlexibleArm.from_urdf(
        MARKER_URDF, flexible_links=["link1"], tip_frame="tip", base_frame="base_link"
    )
    assert marked.base_frame == "base_link"
    expected = _pose_in(MARKER_URDF, "tip", "base_link", theta)
    assert_close(marked.forward_kinematics(theta), expected)
    assert np.abs(expected - arm.forward_kinematics(theta)).max() > 0.1


def test_a_side_branch_base_link_no_longer_refuses_a_valid_urdf():
    # on main: TopologyError "base frame 'base_link' is moved by a joint; it must be fixed"
    arm = sf.FlexibleArm.from_urdf(SIDE_URDF, flexible_links=["link1"], tip_frame="tip")
    assert arm.base_frame == "world" and arm.joint_names == ("joint1", "joint2")
    theta = np.array([0.2, 0.5])
    q = np.array([0.2, 0.5, 0.0])  # joint1, joint2, mount in the plain model's order
    model = pin.buildModelFromXML(SIDE_URDF)
    assert [model.names[j] for j in range(1, model.njoints)] == ["joint1", "joint2", "mount"]
    assert_close(arm.forward_kinematics(theta), _pose_in(SIDE_URDF, "tip", "world", q))


def test_default_base_is_the_end_of_the_chains_root_path():
    # the reference arm: world -> base_link (fixed, turned) -> joint1
    assert sf.load_reference_arm().base_frame == "base_link"
    # a chain that starts with a moving joint: the root itself
    assert sf.FlexibleArm.from_urdf(MARKER_URDF, tip_frame="tip").base_frame == "world"


@pytest.mark.parametrize(
    ("base", "exc", "message"),
    [
        (
            "link2",
            sf.TopologyError,
            "base frame 'link2' is moved by a joint or a deflection: O0 must be the root link "
            "or a link fixed to it (by fixed joints, not below a flexible link), one of world, "
            "base_link (base_frame= in Python, --base on the command line)",
        ),
        (
            "nowhere",
            sf.UnknownNameError,
            "base frame 'nowhere' is not a link of this URDF; links are: world, link1, link2, "
            "tip, base_link",
        ),
        (3, sf.InvalidOptionError, "base_frame must be a link name or None, got 3"),
    ],
)
def test_bad_base_frames(base, exc, message):
    with raises_exactly(exc, message):
        sf.FlexibleArm.from_urdf(MARKER_URDF, tip_frame="tip", base_frame=base)


def test_a_frame_below_a_deflection_block_is_not_a_base():
    xml = _two_link(
        '<link name="flange"/>', _joint("flange_joint", "fixed", "link2", "flange", "0 0 0.1")
    )
    with raises_exactly(
        sf.TopologyError,
        "base frame 'flange' is moved by a joint or a deflection: O0 must be the root link or a "
        "link fixed to it (by fixed joints, not below a flexible link), one of world "
        "(base_frame= in Python, --base on the command line)",
    ):
        sf.FlexibleArm.from_urdf(xml, tip_frame="tip", base_frame="flange")


def test_cli_base_option_and_spec_key(tmp_path, capsys):
    urdf = tmp_path / "marked.urdf"
    urdf.write_text(MARKER_URDF)
    argv = ["fk", "--urdf", str(urdf), "--tip", "tip", "--links", "link1", "--theta", "20", "10"]
    assert main([*argv, "--base", "base_link"]) == 0
    out = capsys.readouterr().out
    T = _pose_in(MARKER_URDF, "tip", "base_link", np.radians([20.0, 10.0]))
    assert f"{T[0, 3]: .12f}" in out and f"{T[1, 3]: .12f}" in out
    assert main([*argv, "--base", "link2"]) == 2
    assert capsys.readouterr().err.startswith("semiflex: error: base frame 'link2' is moved by")
    spec = sf.ArmSpec.from_dict({"urdf": str(urdf), "tip": "tip", "base": "base_link"})
    assert spec.build().base_frame == "base_link"


def test_extend_checks_its_base_option(tmp_path, capsys):
    src = tmp_path / "marked.urdf"
    src.write_text(MARKER_URDF)
    argv = ["extend", str(src), "--tip", "tip", "-o", str(tmp_path / "ext.urdf"), "--base"]
    assert main([*argv, "base_link"]) == 0
    assert main([*argv, "link2"]) == 2
    assert capsys.readouterr().err.startswith("semiflex: error: base frame 'link2' is moved by")


# ---------------------------------------------------------------------- from_model
ROBOTS = [
    ("ur5", ["upper_arm_link", "forearm_link"], "tool0"),
    ("panda", ["panda_link2", "panda_link4"], "panda_hand"),
]


@pytest.mark.parametrize(("robot", "links", "tip"), ROBOTS)
def test_from_model_equals_from_urdf(robot, links, tip):
    erd = pytest.importorskip("example_robot_data")
    source = erd.load(robot)
    kw = {"flexible_links": links, "dofs": "spatial", "tip_frame": tip}
    ref = sf.FlexibleArm.from_urdf(source.urdf, **kw)
    arm = sf.FlexibleArm.from_model(
        source.model,
        visual_model=source.visual_model,
        collision_model=source.collision_model,
        **kw,
    )
    bare = sf.FlexibleArm.from_model(source.model, **kw)  # geometry optional
    assert arm.joint_names == ref.joint_names and arm.base_frame == ref.base_frame
    assert arm.flexible_links == ref.flexible_links
    assert len(arm.visual_model.geometryObjects) == len(ref.visual_model.geometryObjects)
    assert len(arm.collision_model.geometryObjects) == len(ref.collision_model.geometryObjects)
    assert len(bare.visual_model.geometryObjects) == 0
    mass = sum(i.mass for i in source.model.inertias)
    for a in (arm, bare):
        assert sum(i.mass for i in a.model.inertias) == pytest.approx(mass, rel=1e-12)
    sections = dict.fromkeys(links, sf.TubeSection(0.06, 0.003))
    for a in (ref, arm, bare):
        a.set_deflection_model(sf.BeamModel(a, sections, sf.Material.aluminium()))
    rng = np.random.default_rng(7)
    for _ in range(5):
        theta = rng.uniform(-1.5, 1.5, len(ref.joint_names))
        eps = rng.normal(0.0, 1e-3, (2, 6))
        want = ref.forward_kinematics(theta, eps)
        defl = ref.deflection(theta, 1.5)
        for a in (arm, bare):
            assert_close(a.forward_kinematics(theta, eps), want, atol=1e-15)
            assert_close(a.deflection(theta, 1.5), defl, atol=1e-18, rtol=1e-12)
            assert_close(a.tip_position(theta, 1.5), ref.tip_position(theta, 1.5), atol=1e-15)


#: A two-link arm in MJCF; pinocchio's MJCF parser, not a URDF, builds its model.
MJCF = """<mujoco model="two">
  <compiler angle="radian"/>
  <worldbody>
    <body name="base_link">
      <inertial pos="0 0 0" mass="2" diaginertia="0.01 0.01 0.01"/>
      <body name="link1" pos="0 0 0.05">
        <joint name="joint1" type="hinge" axis="0 0 1" range="-3 3" limited="true"/>
        <inertial pos="0.25 0 0" mass="1.5" diaginertia="0.001 0.03 0.03"/>
        <body name="link2" pos="0.5 0 0" euler="0.3 0 0">
          <joint name="joint2" type="hinge" axis="0 1 0" range="-2 2" limited="true"/>
          <inertial pos="0.2 0 0.01" mass="1" diaginertia="0.001 0.02 0.02"/>
          <site name="tip" pos="0.4 0 0"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""

#: The same arm as a URDF, written by hand.
MJCF_AS_URDF = """<?xml version="1.0"?>
<robot name="two">
  <link name="base_link"><inertial><origin xyz="0 0 0"/><mass value="2"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <joint name="joint1" type="revolute"><parent link="base_link"/><child link="link1"/>
    <origin xyz="0 0 0.05"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <link name="link1"><inertial><origin xyz="0.25 0 0"/><mass value="1.5"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.03" iyz="0" izz="0.03"/></inertial></link>
  <joint name="joint2" type="revolute"><parent link="link1"/><child link="link2"/>
    <origin xyz="0.5 0 0" rpy="0.3 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
  <link name="link2"><inertial><origin xyz="0.2 0 0.01"/><mass value="1"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/></inertial></link>
  <joint name="tip_joint" type="fixed"><parent link="link2"/><child link="tip"/>
    <origin xyz="0.4 0 0"/></joint>
  <link name="tip"/>
</robot>
"""


def test_from_model_of_an_mjcf_equals_the_urdf(tmp_path):
    path = tmp_path / "two.xml"
    path.write_text(MJCF)
    model = pin.buildModelFromMJCF(str(path))
    arm = sf.FlexibleArm.from_model(model, tip_frame="tip")
    ref = sf.FlexibleArm.from_urdf(MJCF_AS_URDF, tip_frame="tip")
    assert arm.flexible_links == ref.flexible_links == ("link1", "link2")
    assert arm.base_frame == "base_link"
    sections = dict.fromkeys(ref.flexible_links, sf.CircularSection(0.02))
    for a in (arm, ref):
        a.set_deflection_model(sf.BeamModel(a, sections, sf.Material.steel()))
    for theta in ([0.0, 0.0], [0.7, -1.1], [-2.0, 1.9]):
        theta = np.array(theta)
        assert_close(arm.forward_kinematics(theta), ref.forward_kinematics(theta), atol=1e-15)
        assert_close(arm.deflection(theta, 2.0), ref.deflection(theta, 2.0), rtol=1e-12)
    # the plain MJCF model's own kinematics at a joint configuration
    data = model.createData()
    pin.framesForwardKinematics(model, data, np.array([0.7, -1.1]))
    expected = (data.oMf[model.getFrameId("base_link")].inverse() * data.oMf[-1]).homogeneous
    assert_close(arm.forward_kinematics(np.array([0.7, -1.1])), expected, atol=1e-15)


def test_from_model_of_a_model_built_in_code():
    model = pin.Model()
    j1 = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "joint1")
    model.appendBodyToJoint(j1, pin.Inertia.FromBox(2.0, 0.5, 0.05, 0.05), pin.SE3.Identity())
    model.addBodyFrame("link1", j1, pin.SE3.Identity(), 0)
    place = pin.SE3(np.eye(3), np.array([0.5, 0.0, 0.0]))
    j2 = model.addJoint(j1, pin.JointModelRY(), place, "joint2")
    model.appendBodyToJoint(j2, pin.Inertia.FromBox(1.0, 0.4, 0.04, 0.04), pin.SE3.Identity())
    model.addBodyFrame("link2", j2, pin.SE3.Identity(), int(model.nframes) - 1)
    tip = pin.SE3(np.eye(3), np.array([0.4, 0.0, 0.0]))
    model.addFrame(pin.Frame("tip", j2, tip, pin.FrameType.OP_FRAME))
    arm = sf.FlexibleArm.from_model(model, flexible_links=["link2"], tip_frame="tip")
    assert arm.joint_names == ("joint1", "joint2") and arm.flexible_links == ("link2",)
    data = model.createData()
    theta = np.array([0.3, -0.6])
    pin.framesForwardKinematics(model, data, theta)
    assert_close(arm.forward_kinematics(theta), data.oMf[model.getFrameId("tip")].homogeneous)
    assert sum(i.mass for i in arm.model.inertias) == pytest.approx(3.0, rel=1e-15)


def test_from_model_refuses_what_a_urdf_cannot_describe():
    model = pin.Model()
    model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "float")
    with raises_exactly(
        sf.UnsupportedJointError,
        "the model has joints that a URDF cannot describe: 'float' (floating); semiflex_pin "
        "supports revolute, continuous and prismatic joints (and fixed frames): fix a "
        "floating base, split a composite joint into 1-DOF joints",
    ):
        sf.FlexibleArm.from_model(model)
    with raises_exactly(sf.InvalidOptionError, "model must be a pinocchio.Model, got 'ur5'"):
        sf.FlexibleArm.from_model("ur5")


def test_from_model_keeps_the_models_gravity():
    erd = pytest.importorskip("example_robot_data")
    model = pin.Model(erd.load("ur5").model)
    model.gravity = pin.Motion(np.array([0.0, 0.0, -1.62]), np.zeros(3))  # on the Moon
    kw = {"flexible_links": ["upper_arm_link", "forearm_link"], "tip_frame": "tool0"}
    moon = sf.FlexibleArm.from_model(model, **kw)
    earth = sf.FlexibleArm.from_model(erd.load("ur5").model, **kw)
    assert_close(moon.model.gravity.linear, [0.0, 0.0, -1.62], atol=0)
    section = sf.TubeSection(0.1, 0.005)
    for a in (moon, earth):
        a.set_deflection_model(sf.BeamModel(a, section, sf.Material.aluminium()))
    theta = np.array([0.3, -0.8, 1.2, -0.4, 0.7, 0.2])
    # linear beams, no payload: the deflection scales with g
    assert_close(moon.deflection(theta), earth.deflection(theta) * 1.62 / 9.81, rtol=1e-9)


def test_from_model_of_a_published_mjcf_matches_mujoco():
    """pybullet_data's pusher.xml (a 7-joint arm): Pinocchio's MJCF parser, then from_model,
    against MuJoCo's own forward kinematics of the same file."""
    mujoco = pytest.importorskip("mujoco")
    pybullet_data = pytest.importorskip("pybullet_data")
    path = Path(pybullet_data.getDataPath()) / "mjcf" / "pusher.xml"
    arm = sf.FlexibleArm.from_model(pin.buildModelFromMJCF(str(path)), tip_frame="fingertip")
    assert arm.base_frame == "world" and len(arm.joint_names) == 7
    model = mujoco.MjModel.from_xml_path(str(path))
    data = mujoco.MjData(model)
    tip = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "fingertip")
    rng = np.random.default_rng(3)
    for _ in range(5):
        theta = rng.uniform(-1.0, 1.0, 7)
        for name, value in zip(arm.joint_names, theta, strict=True):
            j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
            data.qpos[model.jnt_qposadr[j]] = value
        mujoco.mj_kinematics(model, data)
        expected = np.eye(4)
        expected[:3, :3] = data.xmat[tip].reshape(3, 3)
        expected[:3, 3] = data.xpos[tip]
        assert_close(arm.forward_kinematics(theta), expected, atol=1e-14)
