"""Tests of semiflex_pin.ik: rigid and deflection-compensating inverse kinematics."""

from __future__ import annotations

import functools
import math
import os
import warnings

import numpy as np
import pinocchio as pin
import pytest
from helpers import (
    REFERENCE_URDF,
    UR5_SECTIONS,
    assert_close,
    chain_reach,
    erd_urdf,
    message_numbers,
    numerical_jacobian,
    panda_arm,
    raises_exactly,
    ur5_arm,
)

import semiflex_pin as sf
from semiflex_pin.cli import main
from semiflex_pin.ik import tip_error
from semiflex_pin.paper.closed_forms import planar_two_link_pose

example_robot_data = pytest.importorskip("example_robot_data")

PAYLOAD = 3.0  # [kg]


def _ur5() -> sf.FlexibleArm:
    return ur5_arm(beam=True)


@pytest.fixture(scope="module")
def ur5() -> sf.FlexibleArm:
    """ur5 with flexible upper arm and forearm (aluminium tubes)."""
    return _ur5()


def _tight_arm(lower: float, upper: float) -> sf.FlexibleArm:
    """The reference arm with joint 2 limited to [lower, upper] [rad]."""
    text = REFERENCE_URDF.read_text()
    i = text.index("<limit", text.index('<joint name="joint2"'))
    j = text.index("/>", i) + 2
    limit = f'<limit lower="{lower}" upper="{upper}" effort="50" velocity="3"/>'
    arm = sf.FlexibleArm.from_urdf(text[:i] + limit + text[j:])
    ref = sf.load_reference_arm()
    model = ref.deflection_model
    arm.set_deflection_model(sf.BeamModel(arm, model.sections, model.materials))
    return arm


def _random_thetas(count: int, seed: int) -> np.ndarray:
    """Configurations of the reference arm away from the stretched/folded singularities."""
    rng = np.random.default_rng(seed)
    theta1 = rng.uniform(-np.pi, np.pi, count)
    theta2 = rng.uniform(0.3, 2.6, count) * rng.choice([-1.0, 1.0], count)
    return np.column_stack([theta1, theta2])


# ---------------------------------------------------------------------- reference arm
def test_rigid_ik_is_exact_and_analytic(arm):
    for theta in _random_thetas(20, seed=1):
        target = arm.forward_kinematics(theta)[:2, 3]
        res = arm.solve_ik(target, compensate=False, theta0=theta)
        assert res.converged and res.iterations == 0 and res.model == "rigid"
        assert_close(res.theta, theta, atol=1e-12, what="the branch of theta0")
        assert res.residual <= 1e-15
        assert_close(res.deflection, np.zeros((2, 3)), atol=0)


def test_theta0_picks_the_elbow_branch(arm):
    target = np.array([0.5, 0.3])
    up = arm.solve_ik(target, compensate=False, theta0=[0.0, 1.5])
    down = arm.solve_ik(target, compensate=False, theta0=[1.0, -1.5])
    assert up.theta[1] > 0 > down.theta[1]
    for res in (up, down):
        assert_close(arm.forward_kinematics(res.theta)[:2, 3], target, atol=1e-15)
    default = arm.solve_ik(target, compensate=False)
    nearest = min((up, down), key=lambda r: np.abs(r.theta).sum())
    assert_close(default.theta, nearest.theta, atol=0)
    assert "elbow branch closest to theta = 0" in default.message


def test_compensated_ik_reaches_random_targets(arm):
    thetas = _random_thetas(12, seed=2)
    for k, theta in enumerate(thetas):
        payload = [0.0, 1.0, 2.0, 3.0][k % 4]
        target = arm.tip_position(theta, payload)  # reachable by the loaded arm
        res = arm.solve_ik(target[:2], payload=payload, theta0=theta)
        assert res.converged and res.reached and res.model == "exact"
        assert res.residual <= 1e-10
        assert np.linalg.norm(tip_error(arm, res.theta, target, payload)) <= 1e-10
        assert res.iterations <= 4
        assert res.out_of_plane == 0.0
        assert_close(res.deflection, arm.deflection(res.theta, payload), atol=0)
        assert_close(res.theta, theta, atol=1e-8, what="back to the generating configuration")


def test_linearized_compensation_solves_the_first_order_model(arm):
    for theta in _random_thetas(6, seed=3):
        target = arm.tip_position(theta, PAYLOAD, linearized=True)
        res = arm.solve_ik(target, payload=PAYLOAD, linearized=True, theta0=theta)
        assert res.converged and res.model == "linearized" and res.iterations <= 4
        lin = arm.forward_kinematics(res.theta, arm.deflection(res.theta, PAYLOAD), linearized=True)
        assert np.linalg.norm(lin[:3, 3] - target) <= 1e-10
        # on the exact model it misses by the linearisation error: small, not zero
        miss = np.linalg.norm(tip_error(arm, res.theta, target, PAYLOAD))
        assert 1e-12 < miss < 1e-5


def test_rigid_error_under_load_is_the_ignored_deflection(arm):
    a = arm.link_lengths
    for target in ([0.6, 0.3], [0.2, -0.5], [-0.4, 0.7]):
        res = arm.solve_ik(target, compensate=False)
        eps = arm.deflection(res.theta, PAYLOAD)
        error = tip_error(arm, res.theta, target, PAYLOAD)[:2]
        # the tip displacement caused by ε at the rigid solution, from the paper's eq (53, 54)
        moved = planar_two_link_pose(res.theta, eps, a)[:2, 3]
        rigid = planar_two_link_pose(res.theta, np.zeros((2, 3)), a)[:2, 3]
        assert_close(error, moved - rigid, atol=1e-15)
        assert np.linalg.norm(error) > 1e-5  # the load matters at 3 kg
        comp = arm.solve_ik(target, payload=PAYLOAD)
        assert np.linalg.norm(tip_error(arm, comp.theta, target, PAYLOAD)) <= 1e-10


def test_payload_zero_compensation_is_the_rigid_solution_plus_self_weight(arm):
    target = [0.55, 0.25]
    rigid = arm.solve_ik(target, compensate=False)
    comp = arm.solve_ik(target, payload=0.0)
    # the links' own weight deflects them even without payload
    assert np.abs(comp.theta - rigid.theta).max() > 1e-7
    assert np.linalg.norm(tip_error(arm, comp.theta, target, 0.0)) <= 1e-10


def test_spatial_reference_arm(spatial_arm):
    theta = np.array([0.4, 0.9])
    target = spatial_arm.tip_position(theta, PAYLOAD)
    res = spatial_arm.solve_ik(target, payload=PAYLOAD)
    assert res.converged and res.residual <= 1e-10 and abs(res.out_of_plane) <= 1e-10
    assert res.deflection.shape == (2, 6)


def test_boundary_target(arm):
    res = arm.solve_ik([0.9, 0.0], compensate=False)
    assert res.converged and "singular" in res.message
    assert_close(res.theta, [0.0, 0.0], atol=0)


# ---------------------------------------------------------------------- failures
def test_unreachable_targets(arm):
    with raises_exactly(
        sf.UnreachableTargetError,
        "target (1, 0, 0) m is out of reach: 1 m from joint 1's axis, reach [0.1, 0.9] m; "
        "the closest reachable point is (0.9, 0, 0) m",
    ):
        arm.solve_ik([1.0, 0.0], compensate=False)
    with raises_exactly(
        sf.UnreachableTargetError,
        "target (0.5, 0.2, 0.1) m is out of reach: 0.1 m off the arm's plane (normal (0, 0, 1) "
        "in O0); the closest reachable point is (0.5, 0.2, 0) m",
    ):
        arm.solve_ik([0.5, 0.2, 0.1], compensate=False)
    # compensating, the solver starts from the closest point and reports where it stalled
    res = arm.solve_ik([1.0, 0.0], payload=PAYLOAD, raise_on_failure=False)
    assert not res.converged
    assert res.message.startswith("no solution found for target (1, 0, 0) m")
    assert "the closest point found is (0.9, " in res.message
    with raises_exactly(sf.UnreachableTargetError, res.message):
        arm.solve_ik([1.0, 0.0], payload=PAYLOAD)


def test_joint_limits_are_respected():
    tight = _tight_arm(0.0, 0.5)
    res = tight.solve_ik([0.88, 0.1], payload=PAYLOAD)
    assert res.converged and 0.0 <= res.theta[1] <= 0.5
    with pytest.raises(sf.UnreachableTargetError) as info:
        tight.solve_ik([0.6, 0.3], compensate=False)
    error, *closest = message_numbers(
        str(info.value),
        "target (0.6, 0.3, 0) m is out of reach of the arm within the joint limits: stopped at "
        "the limit of joint2 with position error {} m; the closest point found is ({}, {}, {}) m",
    )
    assert_close(closest, info.value.closest, atol=5e-7, what="six digits of closest")
    # with θ2 on its limit the tip is r from joint 1, r² = a1² + a2² + 2·a1·a2·cos θ2: the
    # closest point is on the ray to the target, |r − |target|| from it
    a1, a2 = tight.link_lengths
    r = math.sqrt(a1**2 + a2**2 + 2.0 * a1 * a2 * math.cos(0.5))
    target = np.array([0.6, 0.3, 0.0])
    assert_close(info.value.closest, r * target / np.linalg.norm(target), atol=1e-6)
    assert_close(error, r - np.linalg.norm(target), atol=5e-4, what="three digits of the error")
    res = tight.solve_ik([0.6, 0.3], payload=PAYLOAD, raise_on_failure=False)
    assert not res.converged and res.theta[1] == 0.5
    assert res.message.startswith("target (0.6, 0.3, 0) m is out of reach of the deflected arm")


def test_non_convergence_is_reported(arm):
    res = arm.solve_ik([0.5, 0.3], payload=PAYLOAD, max_iterations=1, raise_on_failure=False)
    assert not res.converged and res.iterations == 1
    assert res.message.startswith("no convergence within 1 iterations")
    with raises_exactly(sf.ConvergenceError, res.message):
        arm.solve_ik([0.5, 0.3], payload=PAYLOAD, max_iterations=1)


def test_non_convergence_states_the_iterations_per_run(ur5):
    # a spatial arm makes more runs (across the fold, from other rigid solutions): the message
    # states the limit of each run and the total, not the total as the limit
    theta = np.array([1.0, -2.0, 2.0, 0.5, -0.8, 0.3])
    target = ur5.tip_position(theta, PAYLOAD)
    res = ur5.solve_ik(target, payload=PAYLOAD, max_iterations=1, raise_on_failure=False)
    assert not res.converged and res.iterations > 1
    within = f"no convergence within 1 iterations per run ({res.iterations} in all) ("
    assert res.message.startswith(within), res.message
    with raises_exactly(sf.ConvergenceError, res.message):
        ur5.solve_ik(target, payload=PAYLOAD, max_iterations=1)


def test_bad_inputs(arm, ur5):
    with raises_exactly(
        sf.InvalidOptionError,
        "a planar arm takes a position target (x, y) or (x, y, z) in O0 [m]: its tip "
        "orientation follows from the position; got a pin.SE3",
    ):
        arm.solve_ik(pin.SE3.Identity())
    with raises_exactly(
        sf.InvalidOptionError,
        "a planar arm takes a position target (x, y) or (x, y, z) in O0 [m]: its tip "
        "orientation follows from the position; got a (4, 4) pose",
    ):
        arm.solve_ik(np.eye(4))
    with raises_exactly(
        sf.ShapeError,
        "target must be a position (x, y) or (x, y, z) in O0 [m] for a planar arm, got shape (4,)",
    ):
        arm.solve_ik([0.1, 0.2, 0.3, 0.4])
    with raises_exactly(sf.NonFiniteError, "target must be finite, got nan at index 0: [nan, 0.3]"):
        arm.solve_ik([np.nan, 0.3])
    with raises_exactly(sf.ParameterError, "tol must be a finite number > 0 [m], got 0"):
        arm.solve_ik([0.5, 0.3], tol=0)
    with raises_exactly(sf.ParameterError, "rot_tol must be a finite number > 0 [rad], got -1"):
        arm.solve_ik([0.5, 0.3], rot_tol=-1)
    with raises_exactly(sf.ParameterError, "max_iterations must be an integer >= 1, got 0"):
        arm.solve_ik([0.5, 0.3], max_iterations=0)
    with raises_exactly(sf.ParameterError, "payload must be >= 0 kg, got -1.0"):
        arm.solve_ik([0.5, 0.3], payload=-1.0)
    with raises_exactly(
        sf.ShapeError,
        "theta must have shape (2,) [rad], one per joint of ('joint1', 'joint2'), got shape (3,)",
    ):
        arm.solve_ik([0.5, 0.3], theta0=[0.0, 1.0, 2.0])
    bare = sf.FlexibleArm.from_urdf(REFERENCE_URDF)
    with raises_exactly(
        sf.InvalidOptionError, "no deflection model attached: call arm.set_deflection_model(...)"
    ):
        bare.solve_ik([0.5, 0.3], payload=1.0)
    assert bare.solve_ik([0.5, 0.3], compensate=False).converged  # rigid IK needs no model
    joints = (
        "('shoulder_pan_joint', 'shoulder_lift_joint', 'elbow_joint', 'wrist_1_joint', "
        "'wrist_2_joint', 'wrist_3_joint')"
    )
    # issue 9: a spatial arm takes position targets (3,); a 2-vector is ambiguous there
    with raises_exactly(
        sf.ShapeError,
        "target must be a position (x, y, z) in O0 [m] or a pose (pin.SE3 or a (4, 4) "
        f"homogeneous matrix in O0) for the non-planar arm {joints}, got shape (2,)",
    ):
        ur5.solve_ik([0.3, 0.2])
    with raises_exactly(
        sf.ParameterError,
        "target must be a rigid transform: rotation orthonormal (|RᵀR − I| <= 1e-06) with "
        "det +1 and last row (0, 0, 0, 1); got |RᵀR − I| = 3, det R = 8, last row (0, 0, 0, 2)",
    ):
        ur5.solve_ik(2.0 * np.eye(4))


# ---------------------------------------------------------------------- any robot
def test_ur5_zero_deflection_is_example_robot_data_fk(ur5):
    robot = example_robot_data.load("ur5")
    model, data = robot.model, robot.model.createData()
    base, tool = model.getFrameId("base_link"), model.getFrameId("tool0")
    rng = np.random.default_rng(4)
    for theta in rng.uniform(-np.pi, np.pi, (5, 6)):
        pin.framesForwardKinematics(model, data, theta)
        expected = (data.oMf[base].inverse() * data.oMf[tool]).homogeneous
        assert_close(ur5.forward_kinematics(theta), expected, atol=1e-15)


def test_ur5_compensated_pose_ik(ur5):
    rng = np.random.default_rng(6)
    for theta in rng.uniform(-np.pi, np.pi, (2, 6)):
        eps = ur5.deflection(theta, PAYLOAD)
        target = pin.SE3(ur5.forward_kinematics(theta, eps))  # the loaded arm's pose
        rigid = ur5.solve_ik(target, compensate=False)
        assert rigid.converged and rigid.residual <= 1e-9
        assert np.linalg.norm(tip_error(ur5, rigid.theta, target, PAYLOAD)) > 1e-5
        res = ur5.solve_ik(target, payload=PAYLOAD, theta0=rigid.theta)
        assert res.converged and res.iterations <= 5
        assert res.residual <= 1e-9 and res.rotation_residual <= 1e-9
        assert np.linalg.norm(tip_error(ur5, res.theta, target, PAYLOAD)) <= 1e-9
        T = ur5.forward_kinematics(res.theta, ur5.deflection(res.theta, PAYLOAD))
        assert np.linalg.norm(pin.log3(T[:3, :3].T @ target.rotation)) <= 1e-9
        lin = ur5.solve_ik(target.homogeneous, payload=PAYLOAD, linearized=True)
        assert lin.converged and lin.residual <= 1e-9


@pytest.mark.parametrize("rounding", ["float32", "printed"])
def test_a_pose_target_orthonormal_to_a_few_digits_is_solved_for_the_nearest_rotation(
    ur5, rounding
):
    # issue 19: a float32 pose (|RᵀR − I| ~ 1e-7) or one printed with 7 decimals was refused
    theta = np.array([0.3, -1.0, 1.2, -0.4, 0.8, 0.2])
    eps = ur5.deflection(theta, PAYLOAD)
    exact = ur5.forward_kinematics(theta, eps)
    given = exact.astype(np.float32) if rounding == "float32" else np.round(exact, 7)
    R = np.asarray(given, dtype=float)[:3, :3]
    assert 1e-9 < np.abs(R.T @ R - np.eye(3)).max() <= 1e-6
    U, _, Vt = np.linalg.svd(R)  # the nearest rotation (orthogonal Procrustes), in the test
    nearest = U @ Vt
    with pytest.warns(sf.TargetWarning, match=r"^the target's rotation is orthonormal to") as w:
        res = ur5.solve_ik(given, payload=PAYLOAD, theta0=theta + 0.01)
    assert w[0].filename == __file__  # the warning points at the caller
    assert res.converged and res.rotation_residual <= 1e-9
    T = ur5.forward_kinematics(res.theta, ur5.deflection(res.theta, PAYLOAD))
    assert np.linalg.norm(pin.log3(T[:3, :3].T @ nearest)) <= 1e-9
    assert np.linalg.norm(T[:3, 3] - np.asarray(given, dtype=float)[:3, 3]) <= 1e-9
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a float64 rotation: taken as it is, no warning
        assert ur5.solve_ik(exact, payload=PAYLOAD, theta0=theta + 0.01).converged


def test_a_pose_target_beyond_the_tolerance_is_still_refused(ur5):
    T = np.eye(4)
    T[:3, :3] = pin.exp3(np.array([0.2, -0.1, 0.4])) * (1.0 + 1e-6)  # |RᵀR − I| = 2e-6
    with pytest.raises(sf.ParameterError, match=r"got \|RᵀR − I\| = 2e-06, det R = 1"):
        ur5.solve_ik(T)


def test_ur5_unreachable_pose(ur5):
    target = np.array([2.0, 0.0, 0.0])
    with pytest.raises(sf.UnreachableTargetError) as info:
        ur5.solve_ik(pin.SE3(np.eye(3), target), compensate=False)
    distance, reach, *closest = message_numbers(
        str(info.value),
        "target position (2, 0, 0) m is out of reach: {} m from the origin of "
        "shoulder_pan_joint, which the arm reaches at most {} m; the closest reachable "
        "position is ({}, {}, {}) m",
    )
    assert_close(closest, info.value.closest, rtol=5e-6, what="six digits of closest")
    # the rigid UR5 in Pinocchio: its segments, joint 1's origin in the base frame
    model = pin.buildModelFromUrdf(erd_urdf("ur5"))
    data = model.createData()
    tool = model.getFrameId("tool0")
    assert_close(
        reach, chain_reach(model, data, pin.neutral(model), ur5.joint_names, tool), rtol=5e-6
    )
    base = data.oMf[model.getFrameId(ur5.base_frame)]
    origin = base.actInv(data.oMi[model.getJointId("shoulder_pan_joint")]).translation
    assert_close(distance, np.linalg.norm(target - origin), rtol=5e-6)
    # the closest point: the rigid tip nearest the target from θ = 0 (scipy, finite
    # differences), which the solver's stretched-out stop (Levenberg–Marquardt at a
    # singular Jacobian) misses by 2.2e-6 m of distance; the arm reaches it
    from scipy.optimize import least_squares

    def tip(theta: np.ndarray) -> np.ndarray:
        pin.framesForwardKinematics(model, data, theta)
        return base.actInv(data.oMf[tool]).translation

    nearest = least_squares(lambda t: tip(t) - target, np.zeros(6), xtol=1e-15, ftol=1e-15)
    gap = np.linalg.norm(info.value.closest - target)
    assert_close(gap, np.linalg.norm(tip(nearest.x) - target), atol=1e-5, what="least distance")
    on_arm = least_squares(
        lambda t: tip(t) - info.value.closest, np.zeros(6), xtol=1e-15, ftol=1e-15, gtol=1e-15
    )
    assert np.linalg.norm(on_arm.fun) <= 1e-9


def test_panda():
    panda = panda_arm()
    panda.set_deflection_model(
        sf.BeamModel(panda, sf.CircularSection(0.07), sf.Material.aluminium())
    )
    theta = np.array([0.3, -0.4, 0.2, -1.9, 0.1, 1.6, 0.5])
    eps = panda.deflection(theta, 2.0)
    target = panda.forward_kinematics(theta, eps)
    res = panda.solve_ik(target, payload=2.0, theta0=theta + 0.05)
    assert res.converged and res.residual <= 1e-9 and res.rotation_residual <= 1e-9
    assert np.all(res.theta >= panda.model.lowerPositionLimit[:7])
    assert np.all(res.theta <= panda.model.upperPositionLimit[:7])
    J = panda.total_jacobian(res.theta, 2.0)
    assert J.shape == (6, 7)


def _double_pendulum() -> sf.FlexibleArm:
    """example-robot-data's double_pendulum with a tip 0.2 m beyond link2, spatial blocks."""
    text = open(erd_urdf("double_pendulum")).read()
    tip = (
        '<link name="tip"/><joint name="tip_joint" type="fixed"><parent link="link2"/>'
        '<child link="tip"/><origin xyz="0 0 0.2" rpy="0 0 0"/></joint></robot>'
    )
    arm = sf.FlexibleArm.from_urdf(
        text.replace("</robot>", tip), dofs="spatial", flexible_links=["link1", "link2"]
    )
    arm.set_deflection_model(sf.BeamModel(arm, sf.CircularSection(0.01), sf.Material.aluminium()))
    return arm


def test_double_pendulum():
    arm = _double_pendulum()
    theta = np.array([0.3, 0.5])
    target = arm.forward_kinematics(theta)[:3, 3]
    # its joints turn about x: a 2-vector target is ambiguous
    with raises_exactly(
        sf.ShapeError,
        "this planar arm moves in the plane with normal (1, 0, 0) in O0, not in the x-y plane: "
        "give the target as (x, y, z) in O0 [m]",
    ):
        arm.solve_ik(target[:2])
    res = arm.solve_ik(target, payload=0.5)
    assert res.converged and res.residual <= 1e-10
    # masses off the plane twist and bend the links out of it: reported, not hidden
    error = tip_error(arm, res.theta, target, 0.5)
    assert_close(error[0], res.out_of_plane, atol=1e-15)
    assert abs(res.out_of_plane) > 1e-6
    assert "off the plane of motion" in res.message
    assert_close(error[1:], np.zeros(2), atol=1e-10)
    assert res.converged and not res.reached  # issue 9: the tip misses by out_of_plane


def test_floating_base_is_refused():
    urdf = (
        '<robot name="floater"><link name="world"/><link name="base"/><link name="arm"/>'
        '<joint name="float" type="floating"><parent link="world"/><child link="base"/></joint>'
        '<joint name="j1" type="revolute"><parent link="base"/><child link="arm"/>'
        '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>'
    )
    with raises_exactly(
        sf.UnsupportedJointError,
        "joint 'float' is of type 'floating'; semiflex_pin supports revolute, continuous, "
        "prismatic and fixed joints (a floating base is not supported: remove the world joint "
        "or fix it)",
    ):
        sf.FlexibleArm.from_urdf(urdf, tip_frame="arm")


def test_robot_without_the_named_links():
    with pytest.raises(sf.UnknownNameError, match="^unknown link 'elbow_link'; links are: "):
        sf.FlexibleArm.from_urdf(erd_urdf("ur5"), flexible_links=["elbow_link"], tip_frame="tool0")


# ---------------------------------------------------------------------- fewer than 6 joints
FINGER = (
    "finger_edu",
    ["finger_upper_link", "finger_middle_link", "finger_lower_link"],
    "finger_tip_link",
)
SO101 = (
    "so101",
    ["shoulder_link", "upper_arm_link", "lower_arm_link", "wrist_link", "gripper_link"],
    "gripper_frame_link",
)
SMALL_PAYLOAD = 0.5  # [kg]


def _robot_urdf(name: str) -> str:
    """Path of an example-robot-data robot's URDF, without loading its meshes (5 s for so101)."""
    from example_robot_data.robots_loader import ROBOTS

    loader = ROBOTS[name]
    sub = os.path.join(loader.path, loader.urdf_subpath, loader.urdf_filename)
    return os.path.join(example_robot_data.getModelPath(sub), sub)


@functools.cache
def _reach(name: str, tip: str) -> float:
    """The rigid reach of a robot's chain to ``tip`` in Pinocchio, the sum of its segments [m]."""
    model = pin.buildModelFromUrdf(_robot_urdf(name))
    joints = [
        model.names[j] for j in model.supports[model.frames[model.getFrameId(tip)].parentJoint]
    ]
    return chain_reach(
        model, model.createData(), pin.neutral(model), joints[1:], model.getFrameId(tip)
    )


def _robot(name: str, links: list[str], tip: str) -> sf.FlexibleArm:
    """An example-robot-data arm, spatial blocks, aluminium tubes 20×2 mm on the given links."""
    path = _robot_urdf(name)
    arm = sf.FlexibleArm.from_urdf(path, flexible_links=links, dofs="spatial", tip_frame=tip)
    arm.set_deflection_model(
        sf.BeamModel(arm, sf.TubeSection(0.02, 0.002), sf.Material.aluminium())
    )
    return arm


@pytest.fixture(scope="module")
def finger() -> sf.FlexibleArm:
    """finger_edu: 3 revolute joints, all three links flexible."""
    return _robot(*FINGER)


@pytest.fixture(scope="module")
def so101() -> sf.FlexibleArm:
    """so101: 5 revolute joints to the gripper frame, five links flexible."""
    return _robot(*SO101)


def _joint_limits(arm: sf.FlexibleArm) -> tuple[np.ndarray, np.ndarray]:
    """The URDF limits of the actuated joints (Pinocchio's), intersected with [−π, π]."""
    model = arm.model
    idx = [model.joints[model.getJointId(name)].idx_q for name in arm.joint_names]
    lower = np.maximum(model.lowerPositionLimit[idx], -np.pi)
    upper = np.minimum(model.upperPositionLimit[idx], np.pi)
    return lower, upper


def _bent_poses(arm: sf.FlexibleArm, count: int, seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """(θ, T): random θ inside the joint limits, T the bent arm's exact tip pose there."""
    lower, upper = _joint_limits(arm)
    rng = np.random.default_rng(seed)
    out = []
    for theta in rng.uniform(lower, upper, (count, lower.size)):
        eps = arm.deflection(theta, SMALL_PAYLOAD)
        out.append((theta, arm.forward_kinematics(theta, eps)))
    return out


def _bent_errors(arm: sf.FlexibleArm, theta: np.ndarray, T: np.ndarray) -> tuple[float, float]:
    """Position [m] and orientation [rad] errors of the bent arm's tip at θ from T."""
    M = arm.forward_kinematics(theta, arm.deflection(theta, SMALL_PAYLOAD))
    return (
        float(np.linalg.norm(M[:3, 3] - T[:3, 3])),
        float(np.linalg.norm(pin.log3(T[:3, :3].T @ M[:3, :3]))),
    )


@pytest.mark.parametrize("name", ["finger", "so101", "ur5"])
def test_position_targets_of_spatial_arms(name, request):
    """Issue 9, defect 6: (3,) targets were refused for every non-planar arm."""
    arm = request.getfixturevalue(name)
    for _theta, T in _bent_poses(arm, 4, seed=11):
        target = T[:3, 3]
        res = arm.solve_ik(target, payload=SMALL_PAYLOAD)
        assert res.converged and res.reached and res.model == "exact"
        assert res.residual <= 1e-10 and res.rotation_residual is None
        assert res.out_of_plane is None
        assert _bent_errors(arm, res.theta, T)[0] <= 1e-10
        lower, upper = _joint_limits(arm)
        assert np.all(res.theta >= lower - 1e-12) or name == "ur5"  # ur5: ±2π limits
        rigid = arm.solve_ik(target, compensate=False)
        assert rigid.reached and rigid.residual <= 1e-10
        assert np.linalg.norm(tip_error(arm, rigid.theta, target, SMALL_PAYLOAD)) > 1e-6


@pytest.mark.parametrize("name", ["finger", "so101"])
def test_pose_targets_of_arms_with_fewer_than_six_joints(name, request):
    """Issue 9, defect 6: the bent arm's own poses failed ("stalled at a local minimum")."""
    arm = request.getfixturevalue(name)
    for _theta, T in _bent_poses(arm, 3, seed=12):
        res = arm.solve_ik(T, payload=SMALL_PAYLOAD)
        assert res.converged and res.reached
        assert res.residual <= 1e-10 and res.rotation_residual <= 1e-10
        pos, rot = _bent_errors(arm, res.theta, T)
        assert pos <= 1e-10 and rot <= 1e-10
        assert res.message.startswith("converged in ")
    # rigid IK cannot match the bent pose: its least-squares optimum misses by the deflection
    rigid = arm.solve_ik(T, compensate=False)
    assert rigid.converged and not rigid.reached
    assert 1e-7 < rigid.residual < 1e-2
    assert rigid.message.startswith("least-squares optimum in ")


def _cost(arm: sf.FlexibleArm, target: np.ndarray, weight: float):
    """The weighted residual (Δp, w·Δφ) of the bent arm as a function of θ (exact FK)."""

    def residual(theta: np.ndarray) -> np.ndarray:
        M = arm.forward_kinematics(theta, arm.deflection(theta, SMALL_PAYLOAD))
        rot = pin.log3(target[:3, :3].T @ M[:3, :3])
        return np.concatenate([M[:3, 3] - target[:3, 3], weight * rot])

    return residual


def test_unreachable_pose_is_the_least_squares_optimum(finger):
    """Issue 9, defect 6: a pose the 3 joints cannot match gives its least-squares optimum."""
    from scipy.optimize import least_squares

    theta, T = _bent_poses(finger, 1, seed=13)[0]
    target = T.copy()
    target[:3, :3] = T[:3, :3] @ pin.exp3(np.array([0.0, 0.1, 0.3]))  # turned 0.32 rad
    res = finger.solve_ik(target, payload=SMALL_PAYLOAD)  # no exception: an answer
    assert res.converged and not res.reached
    weight = _reach(FINGER[0], FINGER[2])  # the default: the sum of finger_edu's segments
    residual = _cost(finger, target, weight)
    r = residual(res.theta)
    assert_close(res.residual, np.linalg.norm(r[:3]), atol=1e-15)
    assert_close(res.rotation_residual, np.linalg.norm(r[3:]) / weight, atol=1e-15)
    assert res.residual > 1e-3 and res.rotation_residual > 1e-2
    assert res.message.endswith(
        "the 3 joints cannot match the 6 coordinates of the target, which is missed by "
        f"position error {res.residual:.3g} m, rotation error {res.rotation_residual:.3g} rad "
        f"(θ minimises |Δp|² + (w·Δφ)², w = {weight:.3g} m/rad)"
    )
    # an optimum of the deflected arm's cost: its finite-difference gradient vanishes, and an
    # independent solver (scipy, finite-difference Jacobians) finds no lower cost nearby
    J = numerical_jacobian(residual, res.theta)
    assert np.linalg.norm(J.T @ r) <= 1e-5 * np.linalg.norm(J) * np.linalg.norm(r)
    lower, upper = _joint_limits(finger)
    assert np.all((res.theta > lower) & (res.theta < upper))
    rng = np.random.default_rng(14)
    for start in (theta, res.theta + rng.uniform(-0.1, 0.1, 3)):
        ref = least_squares(residual, start, bounds=(lower, upper), xtol=1e-15, ftol=1e-15)
        assert float(r @ r) <= 2.0 * ref.cost * (1.0 + 1e-9)
        if abs(float(r @ r) - 2.0 * ref.cost) <= 1e-9 * float(r @ r):
            assert_close(ref.x, res.theta, atol=1e-5, what="scipy's optimum")


def test_orientation_weight_trades_orientation_for_position(finger):
    theta, T = _bent_poses(finger, 1, seed=13)[0]
    target = T.copy()
    target[:3, :3] = T[:3, :3] @ pin.exp3(np.array([0.0, 0.1, 0.3]))
    results = [
        finger.solve_ik(target, payload=SMALL_PAYLOAD, orientation_weight=w)
        for w in (1e-3, 0.1, 10.0)
    ]
    pos = [res.residual for res in results]
    rot = [res.rotation_residual for res in results]
    assert pos[0] < pos[1] < pos[2] and rot[0] > rot[1] > rot[2]
    # a vanishing weight leaves the position problem, which the bent arm reaches
    assert pos[0] < 1e-5
    assert results[0].message.endswith("w = 0.001 m/rad)")
    for res, w in zip(results, (1e-3, 0.1, 10.0)):
        J = numerical_jacobian(_cost(finger, target, w), res.theta)
        r = _cost(finger, target, w)(res.theta)
        assert np.linalg.norm(J.T @ r) <= 1e-5 * np.linalg.norm(J) * np.linalg.norm(r)
    with raises_exactly(
        sf.ParameterError, "orientation_weight must be a finite number > 0 [m/rad], got 0"
    ):
        finger.solve_ik(target, orientation_weight=0)


def test_reachable_pose_does_not_depend_on_the_orientation_weight(so101):
    theta, T = _bent_poses(so101, 1, seed=15)[0]
    for w in (1e-2, 1.0, 100.0):
        res = so101.solve_ik(T, payload=SMALL_PAYLOAD, orientation_weight=w)
        assert res.reached
        pos, rot = _bent_errors(so101, res.theta, T)
        assert pos <= 1e-10 and rot <= 1e-10


def test_out_of_reach_position_of_a_spatial_arm(finger):
    with pytest.raises(sf.UnreachableTargetError) as info:
        finger.solve_ik([3.0, 0.0, 0.0], payload=SMALL_PAYLOAD)
    # O0 is finger_base_link, on which the first joint sits (issue 19, item 6)
    distance, reach, *printed = message_numbers(
        str(info.value),
        "target position (3, 0, 0) m is out of reach: {} m from the origin of "
        "finger_base_to_upper_joint, which the arm reaches at most {} m; the closest "
        "reachable position is ({}, {}, {}) m",
    )
    closest = info.value.closest
    assert_close(printed, closest, rtol=5e-6, atol=5e-7, what="six digits of closest")
    assert_close(reach, _reach(FINGER[0], FINGER[2]), rtol=5e-6)
    model = pin.buildModelFromUrdf(_robot_urdf(FINGER[0]))
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    base = data.oMf[model.getFrameId("finger_base_link")]
    origin = base.actInv(data.oMi[model.getJointId("finger_base_to_upper_joint")]).translation
    assert_close(distance, np.linalg.norm(np.array([3.0, 0.0, 0.0]) - origin), rtol=5e-6)
    # the closest point lies on the arm's reach towards the target
    assert np.linalg.norm(closest) < 0.34


# ---------------------------------------------------------------------- off the plane
def test_off_plane_target_of_a_planar_arm_is_unreachable(arm):
    """Issue 9, defect 7: it returned converged=True, blaming the deflection for 5 m."""
    with pytest.raises(sf.UnreachableTargetError) as info:
        arm.solve_ik([0.6, 0.3, 5.0])
    message = str(info.value)
    theta = message_numbers(
        message,
        "target (0.6, 0.3, 5) m is out of reach: 5 m off the arm's plane (normal (0, 0, 1) "
        "in O0), which its joints cannot change; the deflected tip is 0 m off the plane at the "
        "in-plane solution theta = ({}, {}) rad; the closest reachable point is "
        "(0.6, 0.3, 0) m",
    )
    # the in-plane solution: the paper's planar pose (eq 53, 54) with the arm's deflection
    # under its own weight at (0.6, 0.3), solved by scipy from the rigid elbow branch
    # closest to θ = 0 (law of cosines)
    from scipy.optimize import fsolve

    a = arm.link_lengths
    goal = np.array([0.6, 0.3])
    elbow = math.acos((goal @ goal - a[0] ** 2 - a[1] ** 2) / (2.0 * a[0] * a[1]))
    branches = [
        np.array(
            [
                math.atan2(goal[1], goal[0])
                - math.atan2(a[1] * math.sin(t2), a[0] + a[1] * math.cos(t2)),
                t2,
            ]
        )
        for t2 in (elbow, -elbow)
    ]
    start = min(branches, key=lambda t: np.abs(t).sum())
    solution = fsolve(
        lambda t: planar_two_link_pose(t, arm.deflection(t, 0.0), a)[:2, 3] - goal,
        start,
        xtol=1e-14,
    )
    assert_close(theta, solution, rtol=5e-6, what="six digits of theta")
    res = arm.solve_ik([0.6, 0.3, 5.0], raise_on_failure=False)
    assert not res.converged and not res.reached and res.message == message
    assert_close(res.theta, solution, atol=1e-10)
    assert_close(res.out_of_plane, -5.0, atol=1e-15)
    assert_close(info.value.closest, arm.tip_position(res.theta), atol=1e-15)
    assert_close(info.value.closest, [0.6, 0.3, 0.0], atol=1e-10)


def test_planar_ik_tries_the_other_elbow_branch():
    # the deflection across the plane differs between the two elbow branches: the bent
    # tip at one branch is reached only from that branch, whichever is closest to θ = 0
    pendulum = _double_pendulum()
    rng = np.random.default_rng(4)
    count = 40
    theta1 = rng.uniform(-np.pi, np.pi, count)
    theta2 = rng.uniform(0.3, 2.8, count) * rng.choice([-1.0, 1.0], count)
    farthest = 0
    for theta in np.column_stack([theta1, theta2]):
        target = pendulum.tip_position(theta, 0.5)
        res = pendulum.solve_ik(target, payload=0.5)
        assert res.converged and res.reached, res.message
        tip = pendulum.forward_kinematics(res.theta, pendulum.deflection(res.theta, 0.5))
        assert np.linalg.norm(tip[:3, 3] - target) <= 1e-10
        farthest += "elbow branch farthest from theta = 0" in res.message
    assert 0 < farthest < count  # both branches were needed


@pytest.mark.filterwarnings("ignore::semiflex_pin.BeamRangeWarning")
def test_off_plane_target_that_the_deflection_explains():
    pendulum = _double_pendulum()
    theta = np.array([0.3, 0.5])
    bent = pendulum.tip_position(theta, 0.5)
    rigid = pendulum.forward_kinematics(theta)[:3, 3]
    across = bent[0] - rigid[0]  # the deflection moves the tip off the y-z plane [m]
    assert abs(across) > 1e-5
    # the bent arm's own tip: reached, off the plane as the deflection puts it
    res = pendulum.solve_ik(bent, payload=0.5, theta0=theta)
    assert res.reached and abs(res.out_of_plane) <= 1e-10
    assert_close(res.theta, theta, atol=1e-8)
    assert "of the target's projection on the plane of motion" in res.message
    # between the plane and the deflected tip: converged, the miss reported (as before)
    res = pendulum.solve_ik(rigid + [0.5 * across, 0, 0], payload=0.5)
    assert res.converged and not res.reached
    assert_close(res.out_of_plane, 0.5 * across, atol=1e-7)  # ε at the new θ
    # farther off the plane than the deflection moves the tip: out of reach
    far = rigid + [3.0 * across, 0, 0]
    with pytest.raises(sf.UnreachableTargetError, match="m off the arm's plane") as info:
        pendulum.solve_ik(far, payload=0.5)
    res = pendulum.solve_ik(far, payload=0.5, raise_on_failure=False)
    assert not res.converged and str(info.value) == res.message
    closest = info.value.closest  # the deflected tip at the in-plane solution
    assert_close(closest, pendulum.tip_position(res.theta, 0.5), atol=1e-15)
    assert_close(closest[1:], rigid[1:], atol=1e-10)
    assert_close(closest[0], rigid[0] + across, atol=1e-7)


# ---------------------------------------------------------------------- exception data
def test_exceptions_carry_the_closest_point_and_the_result(arm):
    with pytest.raises(sf.UnreachableTargetError) as info:
        arm.solve_ik([1.0, 0.0], compensate=False)
    assert_close(info.value.closest, [0.9, 0.0, 0.0], atol=1e-15)
    with pytest.raises(sf.UnreachableTargetError) as info:
        arm.solve_ik([1.0, 0.0], payload=PAYLOAD)
    res = arm.solve_ik([1.0, 0.0], payload=PAYLOAD, raise_on_failure=False)
    assert_close(info.value.closest, arm.tip_position(res.theta, PAYLOAD), atol=1e-15)
    assert str(info.value) == res.message
    with pytest.raises(sf.ConvergenceError) as info:
        arm.solve_ik([0.5, 0.3], payload=PAYLOAD, max_iterations=1)
    failed = info.value.result
    assert isinstance(failed, sf.IKResult) and not failed.converged and failed.iterations == 1
    assert str(info.value) == failed.message
    res = arm.solve_ik([0.5, 0.3], payload=PAYLOAD, max_iterations=1, raise_on_failure=False)
    assert_close(failed.theta, res.theta, atol=0)


# ---------------------------------------------------------------------- command line
def test_cli_compensate(capsys):
    assert main(["compensate", "--target", "0.6", "0.3", "--payload", "3"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0] == (
        "reference arm, target (0.6, 0.3) m in O0, payload 3 kg; tip errors with deflection, "
        "on the exact model"
    )
    errors = {
        line[:24].strip(): float(line.split()[-2 if "analytic" not in line else -3])
        for line in out[2:]
    }
    assert errors["exact-compensated"] <= 1e-10
    assert errors["exact-compensated"] < errors["linearised-compensated"] < errors["rigid IK"]
    assert out[2].endswith("0 (analytic)")


def test_cli_compensate_errors(capsys):
    assert main(["compensate", "--target", "1", "0"]) == 2
    assert capsys.readouterr().err == (
        "semiflex: error: target (1, 0, 0) m is out of reach: 1 m from joint 1's axis, reach "
        "[0.1, 0.9] m; the closest reachable point is (0.9, 0, 0) m\n"
    )
    assert main(["compensate", "--payload", "-2"]) == 2
    assert capsys.readouterr().err == "semiflex: error: payload must be >= 0 kg, got -2.0\n"


# ---------------------------------------------------------------------- solver paths
def test_lean_path_equals_the_damped_solver(arm, monkeypatch):
    targets = [arm.tip_position(theta, PAYLOAD)[:2] for theta in _random_thetas(5, seed=8)]
    lean = [arm.solve_ik(t, payload=PAYLOAD) for t in targets]
    monkeypatch.setattr(sf.ik.solver.Solver, "SPECIALISE_2R", False)
    damped = [arm.solve_ik(t, payload=PAYLOAD) for t in targets]
    for a, b in zip(lean, damped):
        assert a.converged and b.converged
        assert_close(a.theta, b.theta, atol=1e-10)


def test_soft_links_converge_through_the_damped_solver(arm):
    soft = sf.FlexibleArm.from_urdf(REFERENCE_URDF)
    thin = sf.RectangularSection(width=0.04, height=0.01)  # deflections of centimetres
    soft.set_deflection_model(sf.BeamModel(soft, thin, sf.Material.aluminium()))
    for theta in ([0.3, 0.9], [-0.5, 2.0], [1.0, -1.5]):
        # beyond the linear beam's range on purpose (1.7-2.7 % error): it says so
        with pytest.warns(sf.BeamRangeWarning, match="bends beyond the range of the linear"):
            target = soft.tip_position(theta, PAYLOAD)
            rigid = soft.solve_ik(target, compensate=False)
            assert np.linalg.norm(tip_error(soft, rigid.theta, target, PAYLOAD)) > 1e-2
            res = soft.solve_ik(target, payload=PAYLOAD)
        assert res.converged and res.residual <= 1e-10 and res.iterations <= 6


def test_linearized_compensation_warns_for_large_angles(arm):
    soft = sf.FlexibleArm.from_urdf(REFERENCE_URDF)
    thin = sf.RectangularSection(width=0.02, height=0.006)
    soft.set_deflection_model(sf.BeamModel(soft, thin, sf.Material.aluminium()))
    with (
        pytest.warns(sf.BeamRangeWarning, match="estimated tip error 14 % of the tip deflection"),
        pytest.warns(sf.LinearizationWarning, match="at the solution exceeds 0.1 rad") as w,
    ):
        soft.solve_ik([0.7, 0.0], payload=PAYLOAD, linearized=True, raise_on_failure=False)
    linear = [r for r in w if r.category is sf.LinearizationWarning]
    assert [r.filename for r in linear] == [__file__]  # points at the caller


def test_one_range_warning_at_the_solution_not_one_per_iterate(arm):
    """1e6 kg: the iterates warned 50 times; the solve warns once, for the θ it returns."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = arm.solve_ik([0.5, 0.3], payload=1e6, raise_on_failure=False)
    assert [w.category for w in caught] == [sf.BeamRangeWarning]
    theta = ", ".join(f"{t:.3g}" for t in res.theta)
    assert f"at theta = [{theta}] rad, payload 1e+06 kg" in str(caught[0].message)
    assert caught[0].filename == __file__  # points at the caller
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with pytest.raises(sf.UnreachableTargetError):  # (0.5, 0.3): the other branch reaches it
            arm.solve_ik([0.6, 0.1], payload=1e6)
    assert [w.category for w in caught] == [sf.BeamRangeWarning]


def test_the_linearised_solution_warns_once(arm):
    soft = sf.FlexibleArm.from_urdf(REFERENCE_URDF)
    thin = sf.RectangularSection(width=0.02, height=0.006)
    soft.set_deflection_model(sf.BeamModel(soft, thin, sf.Material.aluminium()))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        soft.solve_ik([0.7, 0.0], payload=PAYLOAD, linearized=True, raise_on_failure=False)
    kinds = [w.category for w in caught]
    assert kinds.count(sf.LinearizationWarning) == 1 and kinds.count(sf.BeamRangeWarning) == 1


# ---------------------------------------------------------------------- nonlinear beams
def test_ik_converges_with_the_nonlinear_model_on_the_reference_arm():
    from semiflex_pin.paper.rig import ReferenceRig

    ref, lin = sf.load_reference_arm(), sf.load_reference_arm()
    beam = ReferenceRig.from_json().beam_model(ref, nonlinear=True, segments=8)
    ref.set_deflection_model(beam)
    for target, payload in (([0.6, 0.3], 3.0), ([0.2, -0.55], 1.0)):
        res = ref.solve_ik(target, payload=payload, tol=1e-10)
        assert res.converged
        # checked independently: exact FK with the nonlinear model's rows at the solution
        tip = ref.forward_kinematics(res.theta, beam(res.theta, payload))[:2, 3]
        assert np.linalg.norm(tip - target) < 1e-10
        # the linear model's compensation misses on the nonlinear arm by more
        theta = lin.solve_ik(target, payload=payload, tol=1e-10).theta
        tip = ref.forward_kinematics(theta, beam(theta, payload))[:2, 3]
        assert np.linalg.norm(tip - target) > 1e-9


def test_ik_converges_with_the_nonlinear_model_on_ur5():
    arm = ur5_arm()
    beam = sf.BeamModel(arm, UR5_SECTIONS, sf.Material.aluminium(), nonlinear=True, segments=8)
    arm.set_deflection_model(beam)
    payload = 5.0
    target = pin.SE3(pin.rpy.rpyToMatrix(np.pi, 0.0, np.pi / 2), np.array([0.45, 0.25, 0.35]))
    res = arm.solve_ik(target, payload=payload, tol=1e-10)
    assert res.converged
    T = pin.SE3(arm.forward_kinematics(res.theta, beam(res.theta, payload)))
    assert np.linalg.norm(T.translation - target.translation) < 1e-10
    assert np.linalg.norm(pin.log3(target.rotation.T @ T.rotation)) < 1e-9
    # the position-only target too
    res = arm.solve_ik(target.translation, payload=payload, tol=1e-10)
    tip = arm.forward_kinematics(res.theta, beam(res.theta, payload))[:3, 3]
    assert res.converged and np.linalg.norm(tip - target.translation) < 1e-10
    # the nonlinear deflection is not the linear one there
    linear = sf.BeamModel(arm, UR5_SECTIONS, sf.Material.aluminium())
    assert np.abs(linear(res.theta, payload) - beam(res.theta, payload)).max() > 1e-7


# ---------------------------------------------------------------------- loads and joints
class JointSprings(sf.DeflectionModel):
    """A beam model's ε with joint springs K on every joint: Δθ = −K⁻¹·g(θ), g Pinocchio's
    generalised gravity of the rigid URDF (the links' weight only), dΔθ/dθ = −K⁻¹·∂g/∂θ.

    Independent of the library's joint compliance: the solver's joint path against it."""

    def __init__(self, beam, urdf, stiffness):
        self.beam, self.arm, self.stiffness = beam, beam.arm, stiffness
        self.rigid = pin.buildModelFromUrdf(str(urdf))
        self.data = self.rigid.createData()

    def __call__(self, theta, payload=0.0, loads=()):
        return self.beam(theta, payload, loads)

    def jacobian(self, theta, payload=0.0, loads=()):
        return self.beam.jacobian(theta, payload, loads)

    @property
    def joint_stiffness(self):
        return np.full(len(self.arm.joint_names), self.stiffness)

    def joint_deflection(self, theta, payload=0.0, loads=()):
        g = pin.computeGeneralizedGravity(self.rigid, self.data, np.asarray(theta, dtype=float))
        return -np.array(g) / self.stiffness

    def joint_jacobian(self, theta, payload=0.0, loads=()):
        q = np.asarray(theta, dtype=float)
        return -pin.computeGeneralizedGravityDerivatives(self.rigid, self.data, q) / self.stiffness


def _springs(arm, urdf, stiffness):
    model = JointSprings(arm.deflection_model, urdf, stiffness)
    arm.set_deflection_model(model)
    return arm, model


def _bent_tip(arm, model, theta, payload):
    """The tip pose with the model's ε and Δθ, computed in the test (Pinocchio's FK)."""
    eps, dtheta = model(theta, payload), model.joint_deflection(theta, payload)
    return arm.forward_kinematics(np.asarray(theta) + dtheta, eps)


@pytest.mark.parametrize("specialise", [True, False])
def test_compensated_ik_with_compliant_joints_reference_arm(monkeypatch, specialise):
    monkeypatch.setattr(sf.ik.solver.Solver, "SPECIALISE_2R", specialise)
    arm, model = _springs(sf.load_reference_arm(), REFERENCE_URDF, 2e2)
    for theta in _random_thetas(6, seed=21):
        target = _bent_tip(arm, model, theta, PAYLOAD)[:2, 3]
        rigid_joints = np.linalg.norm(
            arm.forward_kinematics(theta, model(theta, PAYLOAD))[:2, 3] - target
        )
        assert rigid_joints > 1e-4  # the joints' give matters
        res = arm.solve_ik(target, payload=PAYLOAD, theta0=theta + 0.05)
        assert res.converged and res.reached
        miss = np.linalg.norm(_bent_tip(arm, model, res.theta, PAYLOAD)[:2, 3] - target)
        assert miss <= 1e-10
        assert np.linalg.norm(tip_error(arm, res.theta, target, PAYLOAD)) <= 1e-10
        assert_close(res.joint_deflection, model.joint_deflection(res.theta, PAYLOAD), atol=0)
        assert_close(res.deflection, model(res.theta, PAYLOAD), atol=0)


def test_compensated_ik_with_compliant_joints_ur5():
    arm, model = _springs(_ur5(), erd_urdf("ur5"), 2e4)
    rng = np.random.default_rng(22)
    for theta in rng.uniform(-np.pi, np.pi, (2, 6)):
        target = pin.SE3(_bent_tip(arm, model, theta, PAYLOAD))
        res = arm.solve_ik(target, payload=PAYLOAD, theta0=theta + 0.05)
        assert res.converged and res.reached
        T = _bent_tip(arm, model, res.theta, PAYLOAD)
        assert np.linalg.norm(T[:3, 3] - target.translation) <= 1e-10
        assert np.linalg.norm(pin.log3(T[:3, :3].T @ target.rotation)) <= 1e-10
        position = arm.solve_ik(target.translation, payload=PAYLOAD, theta0=theta + 0.05)
        assert position.converged and position.reached
        T = _bent_tip(arm, model, position.theta, PAYLOAD)
        assert np.linalg.norm(T[:3, 3] - target.translation) <= 1e-10


def test_least_squares_with_compliant_joints():
    """finger_edu (3 joints), a pose it cannot match: the optimum of the bent arm's cost with
    the joints' give (the solver's exact gradient includes dΔθ/dθ)."""
    arm, model = _springs(_robot(*FINGER), _robot_urdf(FINGER[0]), 5.0)
    theta = np.array([0.3, 0.6, -0.9])
    T = _bent_tip(arm, model, theta, SMALL_PAYLOAD)
    assert np.linalg.norm(model.joint_deflection(theta, SMALL_PAYLOAD)) > 1e-3
    reached = arm.solve_ik(T, payload=SMALL_PAYLOAD, theta0=theta + 0.05)
    assert reached.converged and reached.reached
    M = _bent_tip(arm, model, reached.theta, SMALL_PAYLOAD)
    assert np.linalg.norm(M[:3, 3] - T[:3, 3]) <= 1e-10
    target = T.copy()
    target[:3, :3] = T[:3, :3] @ pin.exp3(np.array([0.0, 0.1, 0.3]))
    res = arm.solve_ik(target, payload=SMALL_PAYLOAD, theta0=theta)
    assert res.converged and not res.reached
    weight = _reach(FINGER[0], FINGER[2])  # the default: the sum of finger_edu's segments

    def residual(th):
        M = _bent_tip(arm, model, th, SMALL_PAYLOAD)
        rot = pin.log3(target[:3, :3].T @ M[:3, :3])
        return np.concatenate([M[:3, 3] - target[:3, 3], weight * rot])

    r = residual(res.theta)
    J = numerical_jacobian(residual, res.theta)
    assert np.linalg.norm(J.T @ r) <= 1e-5 * np.linalg.norm(J) * np.linalg.norm(r)


DRILL = 50.0  # [N], the drill pushing back along the tool's axis
JOINT_STIFFNESS = 2e4  # [N·m/rad], a harmonic drive


def _drilling_arm(arm: sf.FlexibleArm, nonlinear: bool = False) -> sf.FlexibleArm:
    """``arm`` with its beams' sections and materials and compliant joints, K = 2e4 N·m/rad,
    linear or nonlinear (8 segments per link) beams."""
    beam = arm.deflection_model
    model = sf.BeamModel(
        arm, beam.sections, beam.materials, nonlinear=nonlinear, joint_stiffness=JOINT_STIFFNESS
    )
    arm.set_deflection_model(model)
    return arm


def _loaded_tip(arm, theta, payload, loads):
    """The tip pose with ε and Δθ of the attached model at θ: FK computed here."""
    model = arm.deflection_model
    eps = model(theta, payload, loads)
    dtheta = model.joint_deflection(theta, payload, loads)
    return arm.forward_kinematics(np.asarray(theta) + dtheta, eps)


@pytest.mark.parametrize(("specialise", "nonlinear"), [(True, False), (False, False), (True, True)])
def test_drilling_with_compliant_joints_reference_arm(monkeypatch, specialise, nonlinear):
    """Issue 17: compensating IK with joint compliance and a 50 N drilling force, ≤ 1e-10 m."""
    monkeypatch.setattr(sf.ik.solver.Solver, "SPECIALISE_2R", specialise)
    arm = _drilling_arm(sf.load_reference_arm(), nonlinear)
    drill = [sf.Wrench("tip", force=(-DRILL, 0.0, 0.0), expressed="local")]  # along link 2
    for target, payload in (([0.6, 0.3], 2.0), ([0.2, -0.5], 0.0), ([-0.4, 0.7], 3.0)):
        res = arm.solve_ik(target, payload=payload, loads=drill)
        assert res.converged and res.reached
        miss = np.linalg.norm(_loaded_tip(arm, res.theta, payload, drill)[:2, 3] - target)
        assert miss <= 1e-10
        assert np.linalg.norm(tip_error(arm, res.theta, target, payload, loads=drill)) <= 1e-10
        model = arm.deflection_model
        assert_close(res.joint_deflection, model.joint_deflection(res.theta, payload, drill), 0)
        assert_close(res.deflection, model(res.theta, payload, drill), atol=0)
        # what the compensation is worth: the joints' give and the force, ignored
        rigid_joints = arm.forward_kinematics(res.theta, res.deflection)[:2, 3]
        assert np.linalg.norm(rigid_joints - target) > 1e-4
        unloaded = _loaded_tip(arm, res.theta, payload, ())[:2, 3]
        assert np.linalg.norm(unloaded - target) > 1e-6
        if nonlinear:  # the other model's solution misses the hole
            other = _drilling_arm(sf.load_reference_arm(), nonlinear=False)
            theta = other.solve_ik(target, payload=payload, loads=drill).theta
            assert np.linalg.norm(_loaded_tip(arm, theta, payload, drill)[:2, 3] - target) > 1e-8


@pytest.mark.parametrize("nonlinear", [False, True])
def test_drilling_with_compliant_joints_ur5(nonlinear):
    """Issue 17: ur5, pose and position targets, 50 N at tool0 along its axis, K = 2e4."""
    arm = _drilling_arm(_ur5(), nonlinear)
    drill = [sf.Wrench("tool0", force=(0.0, 0.0, -DRILL), expressed="local")]
    rng = np.random.default_rng(23)
    for theta in rng.uniform(-np.pi, np.pi, (2, 6)):
        target = pin.SE3(arm.forward_kinematics(theta))  # where the drill is to go
        res = arm.solve_ik(target, payload=1.0, loads=drill, theta0=theta)
        assert res.converged and res.reached
        T = _loaded_tip(arm, res.theta, 1.0, drill)
        assert np.linalg.norm(T[:3, 3] - target.translation) <= 1e-10
        assert np.linalg.norm(pin.log3(T[:3, :3].T @ target.rotation)) <= 1e-10
        assert np.linalg.norm(np.abs(res.theta - theta)) > 1e-4  # it compensated
        position = arm.solve_ik(target.translation, payload=1.0, loads=drill, theta0=theta)
        assert position.converged and position.reached
        T = _loaded_tip(arm, position.theta, 1.0, drill)
        assert np.linalg.norm(T[:3, 3] - target.translation) <= 1e-10
        error = tip_error(arm, position.theta, target.translation, 1.0, loads=drill)
        assert np.linalg.norm(error) <= 1e-10
        if nonlinear:  # the nonlinear equilibrium is not the linear one there
            linear = sf.BeamModel(
                arm, arm.deflection_model.sections, arm.deflection_model.materials
            )
            assert np.abs(linear(res.theta, 1.0, drill) - res.deflection).max() > 1e-7


def test_payload_bodies_and_bad_loads():
    arm = _drilling_arm(sf.load_reference_arm())
    tool = sf.Payload(1.5, com=(0.1, 0.0, 0.0), inertia=np.diag([1e-3, 4e-3, 4e-3]))
    res = arm.solve_ik([0.6, 0.3], payload=tool)
    assert np.linalg.norm(_loaded_tip(arm, res.theta, tool, ())[:2, 3] - [0.6, 0.3]) <= 1e-10
    point = arm.solve_ik([0.6, 0.3], payload=sf.Payload(1.5))
    assert_close(point.theta, arm.solve_ik([0.6, 0.3], payload=1.5).theta, atol=0)
    assert np.abs(point.theta - res.theta).max() > 1e-6  # the centre of mass matters
    with pytest.raises(sf.UnknownNameError) as lib:
        sf.core.bind_wrenches(arm, [sf.Wrench("tipp", force=(1, 0, 0))])
    for compensate in (True, False):  # the rigid IK checks them too
        with raises_exactly(sf.UnknownNameError, str(lib.value)):
            arm.solve_ik([0.6, 0.3], loads=[sf.Wrench("tipp", (1, 0, 0))], compensate=compensate)
    with raises_exactly(sf.ParameterError, "loads must be a sequence of sf.Wrench, got 5"):
        arm.solve_ik([0.6, 0.3], loads=5)
    with raises_exactly(sf.ShapeError, "payload must be a mass [kg] or a Payload, got 'x'"):
        arm.solve_ik([0.6, 0.3], payload="x")


def test_the_compensating_ik_of_a_planar_arm_refuses_loads_out_of_its_plane():
    from helpers import OUT_OF_PLANE, THETA

    arm = sf.load_reference_arm()
    target = arm.tip_position(THETA)[:2]
    for payload, loads, message in OUT_OF_PLANE.values():
        for call in (
            lambda p=payload, w=loads: arm.solve_ik(target, p, loads=w),
            lambda p=payload, w=loads: sf.tip_error(arm, THETA, target, p, loads=w),
        ):
            with pytest.raises(sf.OutOfPlaneError) as info:
                call()
            assert str(info.value) == message
    assert arm.solve_ik(target, 1.0, loads=[sf.Wrench("tip", (0, 0, -50))]).reached


def test_the_minimum_norm_step_of_a_redundant_position_target_is_lstsq():
    # J·δ = −r for a (3, n) J, n > 3: the cofactor solve of J·Jᵀ gives numpy's lstsq
    # (the minimum-norm solution) to round-off, and hands a near-singular J to lstsq
    from semiflex_pin.ik.solver import MIN_NORM_DET, min_norm_step

    rng = np.random.default_rng(7)
    for n in (4, 6, 9):
        J, r = rng.normal(size=(3, n)), rng.normal(size=3)
        expected = -np.linalg.lstsq(J, r, rcond=None)[0]
        step = min_norm_step(J, r)
        assert step is not None
        assert np.allclose(step, expected, rtol=1e-12, atol=1e-14)
        assert np.allclose(J @ step, -r, rtol=0, atol=1e-13)
    J = rng.normal(size=(3, 6))
    J[2] = J[0] + 1e-7 * J[1]  # det(J·Jᵀ)/its diagonal ~ 1e-14: refused, lstsq's step
    assert min_norm_step(J, r) is None
    assert MIN_NORM_DET == 1e-10


def test_nonlinear_ik_warm_starts_each_equilibrium_and_gives_the_cold_solution(monkeypatch):
    """Issue 20: each iterate's equilibrium starts from the last one (SegmentedBeams start).

    The first equilibrium of a solve starts from z = 0, each later one from the last,
    predicted to first order in θ; the steps take the exact total Jacobian along the
    equilibria (tip_and_jacobian), one compensated iteration fewer than the cold solve (every
    equilibrium from z = 0 through the model's call, D = 0: linear convergence). Both on
    target by an independent FK; θ agrees to 1e-5 rad (the redundant ur5 moves along its
    self-motion by the difference of the first steps' Jacobians, ~1e-3 of the
    compensation).
    """
    from semiflex_pin.deflection.nonlinear import SegmentedBeams
    from semiflex_pin.ik import solver as ik_solver

    arm = ur5_arm()
    beam = sf.BeamModel(arm, UR5_SECTIONS, sf.Material.aluminium(), nonlinear=True, segments=4)
    arm.set_deflection_model(beam)
    rng = np.random.default_rng(21)
    targets = [arm.tip_position(t, PAYLOAD) for t in rng.uniform(-1.0, 1.0, (3, 6))]
    starts: list[bool] = []
    equilibrium = SegmentedBeams.equilibrium

    def spy(self, theta, payload=0.0, loads=(), gravity=None, start=None, **options):
        starts.append(start is not None)
        return equilibrium(self, theta, payload, loads, gravity, start, **options)

    monkeypatch.setattr(SegmentedBeams, "equilibrium", spy)
    warm = [arm.solve_ik(t, payload=PAYLOAD, tol=1e-10) for t in targets]
    assert starts.count(False) == len(targets) and starts.count(True) >= len(targets)
    monkeypatch.setattr(ik_solver, "SegmentedBeams", type(None))  # no warm start
    cold = [arm.solve_ik(t, payload=PAYLOAD, tol=1e-10) for t in targets]
    for w, c, target in zip(warm, cold, targets):
        assert w.iterations == c.iterations - 1
        assert_close(w.theta, c.theta, atol=1e-5)
        for result in (w, c):
            err = tip_error(arm, result.theta, target, PAYLOAD)
            assert np.linalg.norm(err) <= 1e-10


def test_nonlinear_ik_ends_at_an_equilibrium_of_the_full_tolerance():
    """Issue 20: an IK that ends at an iterate whose equilibrium was solved loosely.

    At tol = 1e-6 m the ur5 is on target after one compensated iteration, whose
    equilibrium stopped at LOOSE_TOLERANCE: it is solved again to the full tolerance, and
    the result's deflection is the public (cold) call's at the result's θ.
    """
    arm = ur5_arm()
    beam = sf.BeamModel(arm, UR5_SECTIONS, sf.Material.aluminium(), nonlinear=True, segments=4)
    arm.set_deflection_model(beam)
    rng = np.random.default_rng(22)
    for theta in rng.uniform(-1.0, 1.0, (3, 6)):
        target = arm.tip_position(theta, PAYLOAD)
        result = arm.solve_ik(target, payload=PAYLOAD, tol=1e-6)
        assert result.iterations == 1
        cold = beam(result.theta, PAYLOAD)
        assert_close(result.deflection, cold, atol=1e-12 * np.abs(cold).max())
        assert np.linalg.norm(tip_error(arm, result.theta, target, PAYLOAD)) <= 1e-6


def test_nonlinear_ik_hands_over_at_its_iteration_limit_with_the_iterates_state(monkeypatch):
    """Issue 20: the nonlinear Newton path hands its last iterate over to the general loop.

    With max_iterations=1 the first run stops after one compensated iteration, off target:
    the general loop gets that iterate's state (its rows, the arm's residual there) and
    stops at the limit; the second run (from across the fold) reaches the target, whose
    deflection is the cold call's.
    """
    from semiflex_pin.ik.solver import Solver

    arm = ur5_arm()
    beam = sf.BeamModel(arm, UR5_SECTIONS, sf.Material.aluminium(), nonlinear=True, segments=4)
    arm.set_deflection_model(beam)
    target = arm.tip_position(np.array([0.3, -0.8, 1.2, -0.4, 0.7, 0.2]), PAYLOAD)
    handed = []
    iterate = Solver._iterate

    def spy(self, theta, iterations, slow, check_bound, begun=None, lam=0.0):
        run = iterate(self, theta, iterations, slow, check_bound, begun, lam)
        if begun is not None:
            cold = beam(begun.theta, PAYLOAD)  # the loose equilibrium's rows
            assert_close(begun.eps, cold, atol=1e-9 * np.abs(cold).max())
            err = np.linalg.norm(tip_error(arm, begun.theta, target, PAYLOAD))
            handed.append((begun.run.iterations, run.reason, begun.run.pos / err))
        return run

    monkeypatch.setattr(Solver, "_iterate", spy)
    result = arm.solve_ik(target, payload=PAYLOAD, tol=1e-10, max_iterations=1)
    assert handed[0][:2] == (1, "iterations") and handed[0][2] == pytest.approx(1.0, rel=1e-6)
    cold = beam(result.theta, PAYLOAD)
    assert_close(result.deflection, cold, atol=1e-12 * np.abs(cold).max())
    assert np.linalg.norm(tip_error(arm, result.theta, target, PAYLOAD)) <= 1e-10


def test_nonlinear_ik_without_the_equilibria_tangents_takes_the_secant_path(monkeypatch):
    """Issue 20: equilibria without a tangent (mimic joints) take the D = 0 float path."""
    from semiflex_pin.deflection.nonlinear import SegmentedBeams

    arm = ur5_arm()
    beam = sf.BeamModel(arm, UR5_SECTIONS, sf.Material.aluminium(), nonlinear=True, segments=4)
    arm.set_deflection_model(beam)
    target = arm.tip_position(np.array([0.3, -0.8, 1.2, -0.4, 0.7, 0.2]), PAYLOAD)
    newton = arm.solve_ik(target, payload=PAYLOAD, tol=1e-10)
    monkeypatch.setattr(SegmentedBeams, "tip_and_jacobian", lambda self, eq: None)
    secant = arm.solve_ik(target, payload=PAYLOAD, tol=1e-10)
    assert secant.iterations == newton.iterations + 1
    for result in (newton, secant):
        assert np.linalg.norm(tip_error(arm, result.theta, target, PAYLOAD)) <= 1e-10
        cold = beam(result.theta, PAYLOAD)
        assert_close(result.deflection, cold, atol=1e-12 * np.abs(cold).max())


def test_float_path_of_redundant_position_targets_equals_the_general_iteration(ur5, monkeypatch):
    """Issue 20: the rigid iterations of a ur5 position target on Python floats.

    The float path (Solver._rigid_position) takes the general iteration's undamped steps
    and hands damped, clipped and slow steps over to it: the same iterates to round-off,
    rigid and compensated, from θ = 0 (some with damped steps), from theta0 and from a
    start at a joint limit; every solution on target by an independent FK of the arm.
    """
    rng = np.random.default_rng(5)
    rng.uniform(-1.0, 1.0, 6)
    thetas = [
        *rng.uniform(-1.0, 1.0, (10, 6)),
        *np.random.default_rng(9).uniform(-2.5, 2.5, (6, 6)),
    ]
    targets = [ur5.tip_position(theta, PAYLOAD) for theta in thetas]
    at_limit = np.array([0.0, 0.0, np.pi, 0.0, 0.0, 0.0])  # joint 3 at its upper limit
    calls = [dict(compensate=False), dict(payload=PAYLOAD), dict(payload=PAYLOAD, theta0=at_limit)]

    def solve_all():
        return [
            ur5.solve_ik(t, tol=1e-10, raise_on_failure=False, **kw)
            for t in targets
            for kw in calls
        ]

    fast = solve_all()
    monkeypatch.setattr(sf.ik.solver.Solver, "SPECIALISE_POSITION", False)
    general = solve_all()
    for a, b in zip(fast, general):
        assert (a.iterations, a.start_iterations, a.converged, a.reached) == (
            b.iterations, b.start_iterations, b.converged, b.reached,
        )  # fmt: skip
        assert a.converged and a.reached
        assert_close(a.theta, b.theta, atol=1e-12)
    for (target, kw), res in zip([(t, kw) for t in targets for kw in calls], fast):
        payload = kw.get("payload", 0.0)
        eps = ur5.deflection(res.theta, payload) if payload else np.zeros(ur5.deflection_shape)
        tip = ur5.forward_kinematics(res.theta, eps)[:3, 3]
        assert np.linalg.norm(tip - target) <= 1e-10


def test_surely_regular_bounds_the_singular_value_ratio():
    # det(J·Jᵀ)/trace³ bounds (σmin/σmax)² from below: True only where numpy's SVD gives a
    # ratio of at least SINGULAR_RATIO; well-conditioned Jacobians pass without the SVD
    from semiflex_pin.ik.solver import SINGULAR_RATIO, surely_regular

    rng = np.random.default_rng(3)
    passed = 0
    for scale in (1.0, 1e-2, 1e-4, 1e-6, 1e-7, 1e-8, 1e-10):
        for n in (3, 6, 9):
            U = np.linalg.qr(rng.normal(size=(3, 3)))[0]
            V = np.linalg.qr(rng.normal(size=(n, n)))[0][:3]
            J = U @ np.diag([2.0, 0.7, scale]) @ V  # singular values 2, 0.7, scale
            s = np.linalg.svd(J, compute_uv=False)
            if surely_regular(J):
                passed += 1
                assert s[-1] / s[0] >= SINGULAR_RATIO
    assert passed >= 9  # scales 1 to 1e-4 at least
    assert not surely_regular(np.zeros((3, 6)))
    assert not surely_regular(rng.normal(size=(2, 6)))  # another shape: the SVD says
    assert not surely_regular(rng.normal(size=(6, 6)))


def test_damped_wide_step_is_the_levenberg_marquardt_step():
    # issue 20: a damped (3, n > 3) step solves the 3×3 system J·Jᵀ + λI; it is the
    # Levenberg–Marquardt step (JᵀJ + λI)⁻¹·Jᵀr (push-through identity), here in the
    # SVD J = U·S·Vᵀ: −V·S/(S² + λ)·Uᵀr (the n×n system is near singular for a small λ);
    # the undamped one is lstsq's minimum-norm solution
    from semiflex_pin.ik.solver import min_norm_step

    rng = np.random.default_rng(20)
    for n in (4, 6, 9):
        J, r = rng.normal(size=(3, n)), rng.normal(size=3)
        U, S, Vt = np.linalg.svd(J, full_matrices=False)
        for lam in (1e-8, 1e-3, 0.5, 10.0):
            lm = -Vt.T @ (S / (S * S + lam) * (U.T @ r))
            step = min_norm_step(J, r, lam)
            assert step is not None
            assert_close(step, lm, atol=1e-12 * float(np.abs(lm).max()))
            if lam >= 1e-3:  # the n×n system, well conditioned enough here
                assert_close(step, -np.linalg.solve(J.T @ J + lam * np.eye(n), J.T @ r), atol=1e-9)
        assert_close(min_norm_step(J, r), -np.linalg.lstsq(J, r, rcond=None)[0], atol=1e-12)


def test_compensated_ur5_steps_converge_linearly_with_a_zero_secant(ur5, monkeypatch):
    """Issue 20: D = dε/dθ stays zero while each step shrinks |r| 100-fold (SECANT_CONTRACTION).

    On the ur5 the rigid Jacobian at the deflected configuration contracts the residual
    about 1e-3 per step: no secant update is made, every step is on the float path, and
    the solution is on target by an independent FK.
    """
    from semiflex_pin.ik import solver as ik_solver

    updates: list[int] = []
    broyden = ik_solver.Solver._broyden

    def spy(D, dth, deps):
        updates.append(1)
        broyden(D, dth, deps)

    monkeypatch.setattr(ik_solver.Solver, "_broyden", staticmethod(spy))
    general: list[int] = []
    iterate = ik_solver.Solver._iterate

    def general_spy(self, *args, **kwargs):
        general.append(1)
        return iterate(self, *args, **kwargs)

    monkeypatch.setattr(ik_solver.Solver, "_iterate", general_spy)
    rng = np.random.default_rng(5)
    rng.uniform(-1.0, 1.0, 6)
    for theta in rng.uniform(-1.0, 1.0, (5, 6)):
        target = ur5.tip_position(theta, PAYLOAD)
        res = ur5.solve_ik(target, payload=PAYLOAD, tol=1e-10)
        assert res.converged and res.iterations <= 3
        tip = ur5.forward_kinematics(res.theta, ur5.deflection(res.theta, PAYLOAD))[:3, 3]
        assert np.linalg.norm(tip - target) <= 1e-10
    assert not updates and not general
