"""Every robot of example-robot-data with a serial chain to a tip, end to end (issue 9).

Each robot of ``example_robot_data.robots_loader.ROBOTS`` is either in :data:`TABLE` (it
loads: the default tip and links where they resolve, named ones otherwise) or in
:data:`REFUSED` (no chain of it can bend, or no URDF: the exact error it gives). For each
robot of the table:

1. forward kinematics at zero deflection equals Pinocchio's rigid forward kinematics of the
   original URDF (every joint built as its own, mimic joints set from their ``<mimic>``
   tags here, the tip a link's body frame) to 1e-12, in every path: exact and linearised
   single calls, exact and linearised batches, planar and spatial deflection rows;
2. under 1 kg at the tip, with the default beam (``sf.spec.DEFAULT_SECTION`` of
   ``sf.spec.DEFAULT_MATERIAL``), what the payload adds to each link's deflection is the
   tube's closed-form cantilever compliance times the payload's wrench across the link's
   distal frame, both computed here from Pinocchio's rigid placements of the original
   URDF (to 1e-13 of the largest entry), and the tip moves by less than 10 % of the reach;
3. compensated IK to a target the bent arm reaches (its exact tip at a random
   configuration within the joint limits) converges, and the exact tip at the solution,
   evaluated here (deflection at the solution, exact FK), is within 1e-10 m of it.

The configurations come from a generator seeded per robot, so a robot's numbers do not
depend on which others run.
"""

from __future__ import annotations

import math
import warnings
import zlib
from dataclasses import dataclass
from functools import cache

import numpy as np
import pinocchio as pin
import pytest
from example_robot_data.robots_loader import ROBOTS
from helpers import assert_close, chain_reach, raises_exactly
from lxml import etree

import semiflex_pin as sf

#: Seed of every configuration drawn here (with the robot's name).
SEED = 9

#: Random configurations per robot in the forward-kinematics check.
FK_CONFIGURATIONS = 3

#: Payload of the deflection and IK checks [kg].
PAYLOAD = 1.0


@dataclass(frozen=True)
class Robot:
    """How a robot of example-robot-data is loaded here, and what is known of it.

    Attributes:
        tip: The tip frame: the one given to the arm, or (``default_tip``) the one the
            library must find.
        default_tip: Build with no tip named: the chain's unique leaf must be ``tip``.
        links: The flexible links named; None: the default (links of non-zero length).
        mimic: A mimic joint on the chain: the exact single path models it, the linearised
            and batch paths refuse it with a clear error.
    """

    tip: str
    default_tip: bool = False
    links: tuple[str, ...] | None = None
    mimic: str | None = None


#: The robots that load. Where the chain branches, the tip is the end of the longest arm
#: (else a foot); ``ur3`` of example-robot-data 5.0 is ur5's file.
TABLE: dict[str, Robot] = {
    "a1": Robot("RL_foot"),
    "alex_nub_hands": Robot("leftNub"),
    "alex_sake_hands": Robot("LeftSakeFingerTip1"),
    "alexander": Robot("LEFT_FOOT_IMU_LINK"),
    "allegro_left_hand": Robot("link_15.0_tip"),
    "allegro_right_hand": Robot("link_3.0_tip"),
    "anymal": Robot("LF_FOOT"),
    # each leg segment is a link at its joint plus one behind a fixed joint at the same
    # origin: the default (non-zero length) finds none (see REFUSED), the named ones bend
    "anymal_c": Robot("LF_FOOT", links=("LF_hip_fixed", "LF_thigh_fixed", "LF_shank_fixed")),
    "anymal_kinova": Robot("j2s6s200_end_effector"),
    "asr_twodof": Robot("Tip", default_tip=True),
    "b1": Robot("FR_foot"),
    "b1_z1": Robot("gripperMover"),
    "baxter": Robot("r_gripper_l_finger_tip"),
    "bluevolta_bravo7_gripper": Robot("bravo_finger1_link"),
    "bluevolta_bravo7_no_ee": Robot("end_effector_ball"),
    "bolt": Robot("FL_FOOT"),
    "borinot": Robot("flying_arm_2__ee", default_tip=True),
    "bravo7_gripper": Robot("bravo_finger1_link"),
    "bravo7_no_ee": Robot("end_effector_ball"),
    "centauro": Robot("arm1_8"),
    "double_pendulum": Robot("link2", default_tip=True),
    "double_pendulum_continuous": Robot("link2", default_tip=True),
    "double_pendulum_simple": Robot("link3", default_tip=True),
    "falcon_bravo7_gripper": Robot("bravo_finger2_link"),
    "falcon_bravo7_no_ee": Robot("contact_point"),
    "finger_edu": Robot("finger_tip_link", default_tip=True),
    "g1": Robot("left_rubber_hand"),
    "g1_with_hands": Robot("right_hand_index_1_link"),
    "go1": Robot("FR_foot"),
    "go2": Robot("FL_foot"),
    "hextilt": Robot("flying_arm_5__gripper", default_tip=True),
    "human": Robot("right_hand"),
    "hyq": Robot("lf_foot"),
    "icub": Robot("l_gripper"),
    "icub_reduced": Robot("r_gripper"),
    "kinova": Robot("j2s6s200_end_effector"),
    "laikago": Robot("FR_foot"),
    "panda": Robot("panda_rightfinger", mimic="panda_finger_joint2"),
    "panda_collision": Robot("panda_leftfinger"),
    "pr2": Robot("r_gripper_l_finger_tip_frame", mimic="r_gripper_r_finger_joint"),
    "quadruped": Robot("FL_contact"),
    # Pinocchio cannot build romeo with mimic=True (a mimic joint before its leader): the
    # arm builds the mimic joints off the chain as independent ones
    "romeo": Robot("RThumb3Link", mimic="RThumb1"),
    "simple_humanoid": Robot("r_wrist"),
    "simple_humanoid_classical": Robot("l_wrist"),
    "so100": Robot("jaw", default_tip=True),
    "so101": Robot("moving_jaw_so101_v1_link", default_tip=True),
    "solo12": Robot("HR_FOOT"),
    "solo8": Robot("FL_FOOT"),
    "talos": Robot("gripper_left_motor_double_link"),
    "talos_arm": Robot("gripper_left_motor_double_link", default_tip=True),
    "talos_box": Robot("right_sole_link"),
    "talos_full": Robot("gripper_left_motor_single_link", mimic="gripper_left_motor_single_joint"),
    "talos_full_box": Robot("gripper_right_motor_double_link"),
    "talos_legs": Robot("left_sole_link"),
    "tiago": Robot("hand_index_flex_3_link"),
    "tiago_dual": Robot("hand_right_thumb_flex_2_link"),
    "tiago_no_hand": Robot("wrist_ft_tool_link"),
    "tiago_pro": Robot(
        "gripper_left_fingertip_left_link", mimic="gripper_left_inner_finger_left_joint"
    ),
    "ur10": Robot("tool0"),
    "ur10_limited": Robot("tool0"),
    "ur3": Robot("tool0"),
    "ur3_gripper": Robot("ee_link"),
    "ur3_limited": Robot("tool0"),
    "ur5": Robot("tool0"),
    "ur5_gripper": Robot("tool0"),
    "ur5_limited": Robot("ee_link"),
    "xarm7": Robot("link_eef", default_tip=True),
    "z1": Robot("gripperMover", default_tip=True),
}


def _no_bend(base: str, tip: str, why: str) -> str:
    return (
        f"no link of the chain from {base!r} to {tip!r} can bend ({why}); name the links that "
        "bend (flexible_links= in Python, --links on the command line)"
    )


_NO_MOVING_LINK = "no link of it is moved by a joint and followed by another joint"
_IRIS_TIPS = "iris__/imu_link, iris__rotor_0, iris__rotor_1, iris__rotor_2, iris__rotor_3"

#: Robots, and chains of robots, that cannot bend: robot → (tip or None, links or None,
#: error class, message; ``{path}`` stands for the robot's URDF path).
REFUSED: dict[str, tuple[str | None, tuple[str, ...] | None, type[Exception], str]] = {
    "cassie": (
        None,
        None,
        sf.ModelLoadError,
        "robot 'cassie' of example-robot-data has no URDF (an SDF model)",
    ),
    "hector": (  # a quadrotor: one link, no joint
        None,
        None,
        sf.TopologyError,
        _no_bend("base_link", "base_link", _NO_MOVING_LINK),
    ),
    "iris": (  # a quadrotor: four rotors and an IMU on the base, each one joint deep
        None,
        None,
        sf.TopologyError,
        "the chain branches at link 'iris__base_link' into joints iris__/imu_joint, "
        "iris__rotor_0_joint, iris__rotor_1_joint, iris__rotor_2_joint, iris__rotor_3_joint: "
        "name the tip frame (tip_frame= in Python, --tip on the command line); candidate tip "
        f"frames: {_IRIS_TIPS} (or a link of the chain up to 'iris__base_link')",
    ),
    "iris/rotor": (
        "iris__rotor_0",
        None,
        sf.TopologyError,
        _no_bend("iris__base_link", "iris__rotor_0", _NO_MOVING_LINK),
    ),
    "alex_psyonic_hands": (
        None,
        None,
        sf.ModelLoadError,
        "malformed URDF '{path}': joint 'Left_index_q2' mimics joint 'index_q1', which does "
        "not exist",
    ),
    "anymal_c/default links": (
        "LF_FOOT",
        None,
        sf.TopologyError,
        _no_bend(
            "base",
            "LF_FOOT",
            "; ".join(
                f"{link}: length 0 m: its distal frame (the origin of joint {joint!r}) is at "
                "its own frame"
                for link, joint in (
                    ("LF_HIP", "LF_HIP_LF_hip_fixed"),
                    ("LF_THIGH", "LF_THIGH_LF_thigh_fixed"),
                    ("LF_SHANK", "LF_shank_LF_shank_fixed"),
                )
            ),
        ),
    ),
}


# ---------------------------------------------------------------------- building
@cache
def _arm(name: str, dofs: str = "spatial") -> sf.FlexibleArm:
    """The robot's arm as the table says, with the default beam model (1 kg checks)."""
    robot = TABLE[name]
    tip = None if robot.default_tip else robot.tip
    return sf.ArmSpec(robot=name, tip=tip, links=robot.links, dofs=dofs).build()


@dataclass
class _Rigid:
    """Pinocchio's rigid model of the original URDF, and the arm's joints in it."""

    model: pin.Model
    data: pin.Data
    base: int  # body frame of the arm's base link
    tip: int  # body frame of the arm's tip link
    joints: list[tuple[int, int, float, float]]  # per θ: (idx_q, nq, lower, upper)
    mimic: list[tuple[int, int, int, float, float]]  # (idx_q, nq, θ index, multiplier, offset)

    def q(self, theta: np.ndarray) -> np.ndarray:
        """The original model's configuration of θ (mimic joints of the chain coupled)."""
        q = pin.neutral(self.model)
        values = [(iq, nq, float(t)) for (iq, nq, _, _), t in zip(self.joints, theta)]
        values += [(iq, nq, m * float(theta[k]) + o) for iq, nq, k, m, o in self.mimic]
        for iq, nq, value in values:
            if nq == 2:  # continuous joint: (cos, sin)
                q[iq : iq + 2] = (math.cos(value), math.sin(value))
            else:
                q[iq] = value
        return q

    def pose(self, theta: np.ndarray) -> np.ndarray:
        """The tip's pose in the base frame, (4, 4)."""
        pin.framesForwardKinematics(self.model, self.data, self.q(theta))
        return (self.data.oMf[self.base].inverse() * self.data.oMf[self.tip]).homogeneous

    def sample(self, rng: np.random.Generator, count: int, margin: float = 0.0) -> np.ndarray:
        """Configurations uniform within the joint limits (clipped to ±π), (count, n).

        ``margin``: fraction of each range left out at both ends.
        """
        lo = np.array([max(a, -math.pi) for _, _, a, _ in self.joints])
        hi = np.array([min(b, math.pi) for _, _, _, b in self.joints])
        return lo + (hi - lo) * rng.uniform(margin, 1.0 - margin, (count, len(lo)))


@cache
def _rigid(name: str) -> _Rigid:
    """The original URDF in Pinocchio, every joint its own (mimic=False)."""
    arm = _arm(name)
    path = sf.spec.robot_urdf(name)
    model = pin.buildModelFromUrdf(str(path))
    index = {joint: k for k, joint in enumerate(arm.joint_names)}
    joints = []
    for joint in arm.joint_names:
        jm = model.joints[model.getJointId(joint)]
        lo, hi = -math.inf, math.inf
        if jm.nq == 1:
            lo, hi = model.lowerPositionLimit[jm.idx_q], model.upperPositionLimit[jm.idx_q]
        if not lo < hi:  # no limit written (or lower = upper = 0)
            lo, hi = -math.inf, math.inf
        joints.append((jm.idx_q, jm.nq, float(lo), float(hi)))
    mimic = []
    for joint in etree.parse(str(path)).getroot().iter("joint"):
        tag, own = joint.find("mimic"), joint.get("name")
        if tag is None or tag.get("joint") not in index or not model.existJointName(own):
            continue  # no mimic joint, or one whose leader is not a joint of θ
        jm = model.joints[model.getJointId(own)]
        mult, offset = float(tag.get("multiplier", 1.0)), float(tag.get("offset", 0.0))
        mimic.append((jm.idx_q, jm.nq, index[tag.get("joint")], mult, offset))
    return _Rigid(
        model,
        model.createData(),
        model.getFrameId(arm.base_frame, pin.FrameType.BODY),
        model.getFrameId(arm.tip_frame, pin.FrameType.BODY),
        joints,
        mimic,
    )


def _rng(name: str, what: str) -> np.random.Generator:
    return np.random.default_rng([SEED, zlib.crc32(f"{name}/{what}".encode())])


def _reach(name: str) -> float:
    """Sum of the rigid segments between the joint origins of the chain and the tip [m]."""
    arm, rigid = _arm(name), _rigid(name)
    q = rigid.q(np.zeros(len(arm.joint_names)))
    return chain_reach(rigid.model, rigid.data, q, arm.joint_names, rigid.tip)


def _mimic_refusal(joint: str):
    return raises_exactly(
        sf.UnsupportedJointError,
        f"joint {joint!r} is a JointModelMimic: batch kinematics supports revolute and "
        "prismatic joints only",
    )


# ---------------------------------------------------------------------- the tables
def test_every_robot_of_example_robot_data_is_in_a_table():
    refused = {name.split("/")[0] for name in REFUSED}
    assert sorted(set(ROBOTS) - set(TABLE) - refused) == []
    assert sorted((set(TABLE) | refused) - set(ROBOTS)) == []
    assert len(TABLE) >= 25


@pytest.mark.parametrize("name", TABLE)
def test_the_arm_has_the_tip_of_the_table(name):
    arm = _arm(name)
    assert arm.tip_frame == TABLE[name].tip
    assert len(arm.flexible_links) >= 1
    if TABLE[name].links is not None:
        assert arm.flexible_links == TABLE[name].links


@pytest.mark.parametrize("name", REFUSED)
def test_a_robot_without_a_chain_that_bends_is_refused(name):
    tip, links, error, message = REFUSED[name]
    robot = name.split("/")[0]
    if "{path}" in message:
        message = message.format(path=sf.spec.robot_urdf(robot))
    with raises_exactly(error, message):
        sf.ArmSpec(robot=robot, tip=tip, links=links, dofs="spatial").build()


# ---------------------------------------------------------------------- 1. rigid FK
@pytest.mark.parametrize("dofs", ["planar", "spatial"])
@pytest.mark.parametrize("name", TABLE)
def test_fk_at_zero_deflection_is_pinocchios_rigid_fk(name, dofs):
    arm, rigid = _arm(name, dofs), _rigid(name)
    thetas = rigid.sample(_rng(name, "fk"), FK_CONFIGURATIONS)
    expected = np.array([rigid.pose(theta) for theta in thetas])
    zero = np.zeros(arm.deflection_shape)
    exact = np.array([arm.forward_kinematics(theta, zero) for theta in thetas])
    assert_close(exact, expected, atol=1e-12, what=f"{name}: exact")
    checked = np.array([arm.forward_kinematics(list(theta)) for theta in thetas])
    assert_close(checked, expected, atol=1e-12, what=f"{name}: exact, checked inputs")
    others = {
        "linearised": lambda: [arm.forward_kinematics(t, zero, linearized=True) for t in thetas],
        "batch": lambda: arm.forward_kinematics_batch(thetas),
        "batch, linearised": lambda: arm.forward_kinematics_batch(thetas, linearized=True),
    }
    for path, poses in others.items():
        if TABLE[name].mimic is not None:
            with _mimic_refusal(TABLE[name].mimic):
                poses()
        else:
            assert_close(np.array(poses()), expected, atol=1e-12, what=f"{name}: {path}")


# ---------------------------------------------------------------------- 2. deflection
def _tube_compliance(axis: np.ndarray, tube: sf.TubeSection, material: sf.Material) -> np.ndarray:
    """(6, 6) tip compliance of a tube cantilever from the origin to ``axis`` [m], (δ, r) / (F, M).

    Euler–Bernoulli in closed form, for any direction a of the axis (a tube bends alike
    about every transverse axis): δ = L/EA·(a·F)a + L³/3EI·F⊥ + L²/2EI·M × a,
    r = L²/2EI·a × F + L/EI·M⊥ + L/GJ·(a·M)a, with J = 2I.
    """
    length = float(np.linalg.norm(axis))
    a = axis / length
    outer, inner = tube.outer_diameter, tube.outer_diameter - 2.0 * tube.wall_thickness
    area = math.pi / 4.0 * (outer**2 - inner**2)
    inertia = math.pi / 64.0 * (outer**4 - inner**4)
    E, G = material.youngs_modulus, material.shear_modulus
    along = np.outer(a, a)
    across = np.eye(3) - along
    cross = pin.skew(a)  # cross @ v = a × v
    C = np.zeros((6, 6))
    C[:3, :3] = length / (E * area) * along + length**3 / (3 * E * inertia) * across
    C[:3, 3:] = -(length**2) / (2 * E * inertia) * cross
    C[3:, :3] = length**2 / (2 * E * inertia) * cross
    C[3:, 3:] = length / (E * inertia) * across + length / (G * 2.0 * inertia) * along
    return C


def _payload_deflection(name: str, theta: np.ndarray) -> np.ndarray:
    """What PAYLOAD at the tip adds to each link's deflection (m, 6), computed here.

    From Pinocchio's rigid placements of the original URDF: the payload's weight at the tip
    and its moment about the link's distal frame O_i^I (the origin of its distal joint, in
    that joint's axes before its own motion), through the tube's closed-form compliance
    along the segment from the link's own frame to O_i^I.
    """
    arm, rigid = _arm(name), _rigid(name)
    model, data = rigid.model, rigid.data
    pin.framesForwardKinematics(model, data, rigid.q(theta))
    tip = data.oMf[rigid.tip].translation
    weight = PAYLOAD * model.gravity.linear
    beam = arm.deflection_model
    rows = []
    for info in arm.extended.flexible:
        start = data.oMf[model.getFrameId(info.link, pin.FrameType.BODY)].translation
        if model.existJointName(info.distal_joint):
            j = model.getJointId(info.distal_joint)
            distal = data.oMi[model.parents[j]] * model.jointPlacements[j]
        else:  # a fixed joint: a frame of the rigid model
            distal = data.oMf[model.getFrameId(info.distal_joint, pin.FrameType.FIXED_JOINT)]
        R, p = distal.rotation, distal.translation
        wrench = np.concatenate([R.T @ weight, R.T @ np.cross(tip - p, weight)])
        C = _tube_compliance(R.T @ (p - start), beam.sections[info.link], beam.materials[info.link])
        rows.append(C @ wrench)
    return np.array(rows)


@pytest.mark.parametrize("name", TABLE)
def test_one_kilogram_bends_the_default_tubes_a_little(name):
    arm = _arm(name)
    theta = _rigid(name).sample(_rng(name, "deflection"), 1)[0]
    with warnings.catch_warnings():  # the beams stay in their linear range: no warning
        warnings.simplefilter("error", sf.BeamRangeWarning)
        eps = arm.deflection(theta, PAYLOAD)
        eps_unloaded = arm.deflection(theta, 0.0)
    expected = _payload_deflection(name, theta)
    assert np.abs(expected).max() > 1e-7  # the payload bends every robot measurably
    assert_close(
        eps - eps_unloaded, expected, atol=1e-13 * np.abs(expected).max(), what=f"{name}: payload"
    )
    rigid = arm.forward_kinematics(theta)[:3, 3]
    bent = arm.forward_kinematics(theta, eps)[:3, 3]
    assert np.linalg.norm(bent - rigid) < 0.1 * _reach(name)
    batch = arm.deflection_batch(theta[None], [PAYLOAD])
    assert_close(batch[0], eps, atol=1e-12 * np.abs(eps).max(), what=f"{name}: batch")


# ---------------------------------------------------------------------- 3. IK
@pytest.mark.parametrize("name", TABLE)
def test_compensated_ik_reaches_a_target_of_the_bent_arm(name):
    arm, rigid = _arm(name), _rigid(name)
    theta = rigid.sample(_rng(name, "ik"), 1, margin=0.1)[0]
    target = arm.forward_kinematics(theta, arm.deflection(theta, PAYLOAD))[:3, 3]
    result = arm.solve_ik(target, payload=PAYLOAD)
    assert result.converged and result.reached, result.message
    # the exact tip at the solution, evaluated here
    tip = arm.forward_kinematics(result.theta, arm.deflection(result.theta, PAYLOAD))[:3, 3]
    assert np.linalg.norm(tip - target) <= 1e-10
    lower = np.array([lo for _, _, lo, _ in rigid.joints])
    upper = np.array([hi for _, _, _, hi in rigid.joints])
    assert (lower <= result.theta).all() and (result.theta <= upper).all()
    # the compensation matters: the rigid arm at the solution misses the target
    assert np.linalg.norm(arm.forward_kinematics(result.theta)[:3, 3] - target) > 1e-9


# ---------------------------------------------------------------------- known IK defects
def _ik_to_bent_tip(name: str, theta: list[float]) -> tuple[sf.IKResult, float]:
    """Compensated IK to the exact bent tip at ``theta``, and its exact error there [m]."""
    arm = _arm(name)
    theta = np.array(theta)
    target = arm.forward_kinematics(theta, arm.deflection(theta, PAYLOAD))[:3, 3]
    result = arm.solve_ik(target, payload=PAYLOAD)
    tip = arm.forward_kinematics(result.theta, arm.deflection(result.theta, PAYLOAD))[:3, 3]
    return result, float(np.linalg.norm(tip - target))


def test_planar_ik_reaches_a_bent_tip_on_the_other_elbow_branch():
    # the branch closest to θ = 0 puts the bent tip 1.2e-6 m off the target across the
    # plane (called out of reach); the other branch, where the target was made, reaches it
    result, error = _ik_to_bent_tip("solo8", [-1.42336155, 1.79459779])
    assert result.reached and error <= 1e-10
    assert "elbow branch farthest from theta = 0" in result.message


def test_compensated_ik_reaches_a_bent_tip_of_a_leg_inside_the_limits():
    # the first rigid solution has leg_right_4/5/6_joint within 1e-4 rad of their limits;
    # the compensation from it stops on them, 4.7e-5 m short (a true local minimum of the
    # bounded problem): the next rigid solution, from a restart, is tried
    theta = [-0.6159308455487089, -0.02654649115879154, -1.52998443801242]
    theta += [0.8012389102825066, -1.0960142687982333, -0.09963668358981931]
    result, error = _ik_to_bent_tip("talos_box", theta)
    assert result.reached and error <= 1e-10
    assert "from the rigid IK (rigid Levenberg–Marquardt random restart" in result.message


def test_compensated_ik_converges_on_tiago_with_joints_on_their_limits():
    # the rigid solution has torso_lift, arm_4 and arm_6 on their limits; the refining
    # Newton steps of a compensated step moved joints that the step held at a limit, and
    # the run zig-zagged on and off the limit (110 iterations, more than the 50 allowed)
    theta = [0.14592324443687857, 0.32378730921466264, -0.3052441906174179]
    theta += [-0.3195939611893426, 1.9628023565253718, -0.2167243855260288]
    theta += [-0.03247838107191692, 0.06405546229141601]
    result, error = _ik_to_bent_tip("tiago_no_hand", theta)
    assert result.reached and error <= 1e-10
    assert result.iterations <= 10, result.message


# ---------------------------------------------------------------------- messages
def test_a_mimic_joint_of_the_chain_before_its_leader_is_named():
    # Pinocchio builds the gripper's sibling joints inner_double, inner_single, joint,
    # motor_single in that order and cannot couple a mimic joint to a later one; a mimic
    # joint on the chain moves the tip, so it cannot be built uncoupled either
    with raises_exactly(
        sf.ModelLoadError,
        "Pinocchio cannot build the model: mimic joint 'gripper_left_inner_double_joint' of "
        "the chain follows 'gripper_left_joint', which Pinocchio builds after it (it couples a "
        "mimic joint only to a joint built before it); 'gripper_left_fingertip_1_joint' "
        "follows 'gripper_left_joint' likewise; choose a tip frame above "
        "'gripper_left_inner_double_joint' (tip_frame= in Python, --tip on the command line)",
    ):
        sf.ArmSpec(robot="talos_full", tip="gripper_left_fingertip_1_link").build()
