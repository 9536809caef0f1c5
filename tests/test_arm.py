"""Tests of semiflex_pin.arm: exact and linearised forward kinematics of the FlexibleArm."""

from __future__ import annotations

import pickle
import warnings

import numpy as np
import pinocchio as pin
import pytest
from helpers import (
    MIMIC_CHAIN,
    REFERENCE_URDF,
    assert_close,
    assert_rigid,
    numerical_jacobian,
    public_methods,
    raises_exactly,
    robot_urdf,
)
from hypothesis import given, settings
from hypothesis import strategies as st
from lxml import etree

import semiflex_pin as sf
from semiflex_pin.paper import closed_forms as cf
from semiflex_pin.urdf import ROW_ORDER

RNG = np.random.default_rng(20120202)
A = np.array([0.5, 0.4])


def random_planar(n: int = 200, scale: float = 1e-2):
    thetas = RNG.uniform(-np.pi, np.pi, size=(n, 2))
    defl = RNG.uniform(-scale, scale, size=(n, 2, 3))
    return thetas, defl


# ---------------------------------------------------------------- closed forms (eq 44-58)
def test_exact_tip_pose_equals_eq_53_54_and_derived_orientation(arm):
    thetas, defl = random_planar()
    worst = 0.0
    for theta, eps in zip(thetas, defl):
        T = arm.forward_kinematics(theta, eps)
        expected = cf.planar_two_link_pose(theta, eps, A)
        assert_close(T, expected, atol=1e-12, what="exact tip pose")
        worst = max(worst, np.abs(T - expected).max())
    assert worst < 1e-12


def test_linearised_tip_position_equals_eq_57_58(arm):
    thetas, defl = random_planar()
    for theta, eps in zip(thetas, defl):
        p = arm.forward_kinematics(theta, eps, linearized=True)[:2, 3]
        assert_close(p, cf.planar_two_link_position_linearized(theta, eps, A), atol=1e-12)


def test_general_eq_32_43_on_a_dh_urdf_with_alpha_and_d():
    dh = [(0.0, 0.12, 0.45, 0.7), (0.0, -0.08, 0.35, -1.1)]
    arm = sf.FlexibleArm.from_urdf(sf.urdf_from_dh(dh), tip_frame="tip")
    assert arm.flexible_links == ("link1", "link2")
    d = np.array([row[1] for row in dh])
    a = np.array([row[2] for row in dh])
    alpha = np.array([row[3] for row in dh])
    thetas, defl = random_planar(100)
    for theta, eps in zip(thetas, defl):
        T = arm.forward_kinematics(theta, eps)
        assert_close(T, cf.two_link_pose(theta, eps, a, d=d, alpha=alpha), atol=1e-12)


def test_dh_urdf_zero_deflection_equals_dh_product():
    dh = np.array([(0.3, 0.1, 0.4, 0.5), (-0.2, 0.0, 0.3, 0.0), (0.1, 0.2, 0.25, -0.4)])
    arm = sf.FlexibleArm.from_urdf(sf.urdf_from_dh(dh), tip_frame="tip")
    theta = np.array([0.4, -1.0, 2.0])
    expected = np.eye(4)
    for (offset, d, a, alpha), th in zip(dh, theta):
        expected = expected @ cf.dh_transform(th + offset, d, a, alpha)
    assert_close(arm.forward_kinematics(theta), expected, atol=1e-12)


# ---------------------------------------------------------------- deflection blocks (eq 17, 19)
def test_spatial_blocks_equal_eq_17_and_eq_19(spatial_arm):
    for _ in range(50):
        theta = RNG.uniform(-np.pi, np.pi, 2)
        eps = RNG.uniform(-0.05, 0.05, (2, 6))
        for i, link in enumerate(spatial_arm.flexible_links):
            ideal = spatial_arm.forward_kinematics(theta, eps, frame=f"{link}_ideal")
            actual = spatial_arm.forward_kinematics(theta, eps, frame=f"{link}_actual")
            assert_close(np.linalg.inv(ideal) @ actual, cf.deflection_transform(eps[i]))
            lin_ideal = spatial_arm.forward_kinematics(
                theta, eps, linearized=True, frame=f"{link}_ideal"
            )
            lin_actual = spatial_arm.forward_kinematics(
                theta, eps, linearized=True, frame=f"{link}_actual"
            )
            assert_close(
                lin_actual, lin_ideal @ cf.linearized_deflection_transform(eps[i]), atol=1e-12
            )


def test_planar_block_equals_eq_27(arm):
    theta, eps = np.array([0.3, -0.2]), np.array([[1e-3, -2e-3, 0.04], [3e-4, 5e-3, -0.02]])
    for i, link in enumerate(arm.flexible_links):
        ideal = arm.forward_kinematics(theta, eps, frame=f"{link}_ideal")
        actual = arm.forward_kinematics(theta, eps, frame=f"{link}_actual")
        assert_close(np.linalg.inv(ideal) @ actual, cf.planar_deflection_transform(eps[i]))


def test_spatial_with_in_plane_deflection_equals_planar(arm, spatial_arm):
    theta, eps = random_planar(20)
    for th, e in zip(theta, eps):
        e6 = np.zeros((2, 6))
        e6[:, [0, 1, 5]] = e
        for lin in (False, True):
            assert_close(
                spatial_arm.forward_kinematics(th, e6, linearized=lin),
                arm.forward_kinematics(th, e, linearized=lin),
                atol=1e-15,
            )


def test_linearised_equals_exact_for_pure_translation(spatial_arm):
    eps = np.zeros((2, 6))
    eps[:, :3] = [[1e-3, -2e-3, 3e-3], [-4e-3, 5e-3, 6e-3]]
    theta = np.array([0.7, -0.3])
    assert_close(
        spatial_arm.forward_kinematics(theta, eps, linearized=True),
        spatial_arm.forward_kinematics(theta, eps),
        atol=1e-15,
    )


# ---------------------------------------------------------------- rigid equivalence
def _rigid_pose(model, data, frame, q, base="base_link"):
    pin.framesForwardKinematics(model, data, q)
    base_id, fid = model.getFrameId(base), model.getFrameId(frame)
    return (data.oMf[base_id].inverse() * data.oMf[fid]).homogeneous


def test_zero_deflection_equals_rigid_reference_urdf(arm):
    model = pin.buildModelFromUrdf(str(REFERENCE_URDF))
    data = model.createData()
    for _ in range(50):
        theta = RNG.uniform(-np.pi, np.pi, 2)
        for frame in ("tip", "link2", "link1"):
            expected = _rigid_pose(model, data, frame, theta)
            assert_close(arm.forward_kinematics(theta, frame=frame), expected, atol=1e-15)
            assert_close(
                arm.forward_kinematics(theta, np.zeros((2, 3)), linearized=True, frame=frame),
                expected,
                atol=1e-15,
            )


@pytest.fixture(scope="module")
def ur5():
    example_robot_data = pytest.importorskip("example_robot_data")
    robot = example_robot_data.load("ur5")
    arm = sf.FlexibleArm.from_urdf(
        robot.urdf,
        flexible_links=["upper_arm_link", "forearm_link"],
        dofs="spatial",
        tip_frame="tool0",
    )
    return robot, arm


def test_zero_deflection_equals_rigid_ur5(ur5):
    robot, arm = ur5
    model, data = robot.model, robot.model.createData()
    assert arm.joint_names == tuple(model.names[1:])
    assert_close(arm.link_lengths, [np.hypot(0.1197, 0.425), 0.39225], atol=1e-12)
    for _ in range(30):
        theta = RNG.uniform(-np.pi, np.pi, 6)
        expected = _rigid_pose(model, data, "tool0", theta)
        assert_close(arm.forward_kinematics(theta), expected, atol=1e-12)
        assert_close(arm.forward_kinematics(theta, linearized=True), expected, atol=1e-12)
        assert_close(
            arm.forward_kinematics(theta, frame="ee_link"),
            _rigid_pose(model, data, "ee_link", theta),
            atol=1e-12,
        )


def test_ur5_deflection_moves_the_tool(ur5):
    _, arm = ur5
    theta = np.array([0.1, -1.2, 1.0, -0.5, 0.3, 0.2])
    eps = np.zeros((2, 6))
    eps[0, 1] = 1e-3  # upper arm: 1 mm along y of its distal frame
    T0, T1 = arm.forward_kinematics(theta), arm.forward_kinematics(theta, eps)
    ideal = arm.forward_kinematics(theta, frame="upper_arm_link_ideal")
    assert_close(T1[:3, 3] - T0[:3, 3], ideal[:3, 1] * 1e-3, atol=1e-15)


def test_visual_and_collision_models_of_ur5_load_meshes(ur5):
    _, arm = ur5
    assert arm.visual_model.ngeoms >= 7
    assert arm.collision_model.ngeoms >= 7
    names = [g.meshPath for g in arm.visual_model.geometryObjects]
    assert any(path.endswith((".dae", ".stl", ".obj")) for path in names)


# ---------------------------------------------------------------- properties (hypothesis)
small = st.floats(-0.1, 0.1, allow_nan=False)
angle = st.floats(-np.pi, np.pi, allow_nan=False)


@settings(max_examples=150, deadline=None)
@given(st.lists(angle, min_size=2, max_size=2), st.lists(small, min_size=12, max_size=12))
def test_exact_rotation_is_orthonormal(theta, values):
    arm = _spatial()
    eps = np.reshape(values, (2, 6))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", sf.LinearizationWarning)
        assert_rigid(arm.forward_kinematics(theta, eps), atol=1e-12)


def _m(phi: float) -> float:
    """‖R(φ) − I − φJ‖₂ = sqrt((1 − cos φ)² + (φ − sin φ)²) ≤ φ²/2·sqrt(1 + φ²/9)."""
    return float(np.hypot(1 - np.cos(phi), phi - np.sin(phi)))


@settings(max_examples=200, deadline=None)
@given(st.lists(angle, min_size=2, max_size=2), st.lists(small, min_size=6, max_size=6))
def test_exact_minus_linearised_is_second_order(theta, values):
    """Derived bound for the planar 2-link arm (see docs/concepts.md).

    The tip position difference is R1·(E1 − L1)·A2·(δ2, 1): only the rotation part of
    E1 − L1 is non-zero and has norm m(dφ1) ≤ dφ1²/2·sqrt(1 + dφ1²/9), so
    |Δp| ≤ m(dφ1)·(a2 + |δ2|) ≤ C‖ε‖² with C = ½·sqrt(1 + 0.01/9)·(a2 + 0.1·√2) on
    |ε_i| ≤ 0.1. For the whole 4×4 (Frobenius norm, submultiplicative):
    ‖T − T'‖ ≤ ‖A1‖·(‖E1 − L1‖·‖A2E2‖ + ‖L1‖·‖A2‖·‖E2 − L2‖), ‖E_i − L_i‖ = √2·m(dφ_i).
    """
    arm = _planar()
    eps = np.reshape(values, (2, 3))
    T = arm.forward_kinematics(theta, eps)
    L = arm.forward_kinematics(theta, eps, linearized=True)
    norm_eps2 = float(np.sum(eps**2))
    phi1, phi2 = eps[0, 2], eps[1, 2]
    dp = np.linalg.norm(T[:3, 3] - L[:3, 3])
    assert dp <= _m(phi1) * (0.4 + np.linalg.norm(eps[1, :2])) + 1e-15
    C = 0.5 * np.sqrt(1 + 0.01 / 9) * (0.4 + 0.1 * np.sqrt(2))
    assert dp <= C * norm_eps2 + 1e-15
    A1 = cf.dh_transform(theta[0], 0, 0.5, 0)
    A2 = cf.dh_transform(theta[1], 0, 0.4, 0)
    E2 = cf.planar_deflection_transform(eps[1])
    L1 = cf.linearized_deflection_transform(eps[0])
    fro = np.linalg.norm
    bound = fro(A1) * (
        np.sqrt(2) * _m(phi1) * fro(A2 @ E2) + fro(L1) * fro(A2) * np.sqrt(2) * _m(phi2)
    )
    assert fro(T - L) <= bound + 1e-14


_ARMS: dict[str, sf.FlexibleArm] = {}


def _planar() -> sf.FlexibleArm:
    return _ARMS.setdefault("planar", sf.load_reference_arm())


def _spatial() -> sf.FlexibleArm:
    return _ARMS.setdefault("spatial", sf.load_reference_arm(dofs="spatial"))


@settings(max_examples=25, deadline=None)
@given(st.lists(angle, min_size=2, max_size=2), st.lists(small, min_size=12, max_size=12))
def test_saved_extended_urdf_gives_identical_fk(tmp_path_factory, theta, values):
    arm = _spatial()
    path = tmp_path_factory.getbasetemp() / "extended.urdf"
    if not path.exists():
        arm.save_urdf(path)
    plain = pin.buildModelFromUrdf(str(path))
    data = plain.createData()
    eps = np.reshape(values, (2, 6))
    q = arm.configuration(theta, eps)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", sf.LinearizationWarning)
        expected = arm.forward_kinematics(theta, eps)
    # the single FK folds the base transform into the model once (not per call): the
    # products are grouped otherwise, so the last bit may differ
    assert_close(_rigid_pose(plain, data, "tip", q), expected, atol=1e-15)


def test_saved_urdf_keeps_the_rest_of_the_robot(tmp_path, arm):
    path = arm.save_urdf(tmp_path / "ext.urdf")
    text = path.read_text()
    original = pin.buildModelFromUrdf(str(REFERENCE_URDF))
    extended = pin.buildModelFromUrdf(str(path))
    assert extended.nq == original.nq + 6
    mass = sum(i.mass for i in original.inertias)
    assert abs(sum(i.mass for i in extended.inertias) - mass) < 1e-15
    for name in ("link1_ideal", "link1_actual", "link2_ideal", "link2_actual", "<box"):
        assert name in text


# ---------------------------------------------------------------- API and names
def test_description(arm, spatial_arm):
    assert arm.joint_names == ("joint1", "joint2")
    assert arm.flexible_links == ("link1", "link2")
    assert arm.deflection_names == (
        ("link1_dx", "link1_dy", "link1_dphi"),
        ("link2_dx", "link2_dy", "link2_dphi"),
    )
    assert spatial_arm.deflection_names[0] == (
        "link1_dx",
        "link1_dy",
        "link1_dz",
        "link1_dpsi",
        "link1_dbeta",
        "link1_dphi",
    )
    assert_close(arm.link_lengths, [0.5, 0.4], atol=0)
    assert arm.base_frame == "base_link" and arm.tip_frame == "tip"
    assert arm.deflection_shape == (2, 3) and spatial_arm.deflection_shape == (2, 6)
    assert isinstance(arm.model, pin.Model) and isinstance(arm.data, pin.Data)
    assert isinstance(arm.visual_model, pin.GeometryModel)
    assert arm.visual_model.ngeoms == 3 and arm.collision_model.ngeoms == 2
    assert "link1_actual" in arm.frame_names
    assert repr(arm).startswith("FlexibleArm(joints=['joint1', 'joint2']")


def test_reference_arm_geometry_in_the_world(arm):
    """O0 has x horizontal and y up: the arm at theta=(90°, 0) points straight up."""
    pin.framesForwardKinematics(arm.model, arm.data, arm.configuration([np.pi / 2, 0.0]))
    tip_world = arm.data.oMf[arm.frame_id("tip")].translation
    assert_close(tip_world, [0, 0, 0.9], atol=1e-12)
    g_in_O0 = arm.data.oMf[arm.frame_id("base_link")].rotation.T @ arm.model.gravity.linear
    assert_close(g_in_O0, [0, -9.81, 0], atol=1e-12)


def test_configuration_places_theta_and_deflection(arm):
    q = arm.configuration([0.1, 0.2], [[1, 2, 3], [4, 5, 6]])
    for name, value in zip(
        ("joint1", "link1_dx", "link1_dy", "link1_dphi", "joint2"), (0.1, 1, 2, 3, 0.2)
    ):
        assert q[arm.model.joints[arm.model.getJointId(name)].idx_q] == value


def test_exact_fk_updates_native_data(arm):
    theta = np.array([0.2, 0.4])
    T = arm.forward_kinematics(theta, [[0, 1e-3, 0], [0, 0, 0]])
    assert_close(arm.data.oMf[arm.frame_id("tip")].translation[0], T[0, 3], atol=1e-15)
    # the data holds the poses in O0 (the base of the reference arm is not the world)
    assert not arm.layout.base_is_world
    assert np.array_equal(arm.data.oMf[arm.frame_id("tip")].homogeneous, T)


@pytest.mark.parametrize("dofs", ["planar", "spatial"])
def test_exact_fk_of_every_frame_is_its_world_pose_seen_from_the_base(dofs):
    """base⁻¹·oMf of Pinocchio on the arm's own model, every frame, base frame included."""
    arm = _spatial() if dofs == "spatial" else _planar()
    model, data = arm.model, arm.model.createData()
    for _ in range(5):
        theta = RNG.uniform(-np.pi, np.pi, 2)
        eps = RNG.uniform(-0.05, 0.05, arm.deflection_shape)
        pin.framesForwardKinematics(model, data, arm.configuration(theta, eps))
        base = data.oMf[arm.frame_id(arm.base_frame)].inverse()
        for name in dict.fromkeys(arm.frame_names):
            expected = (base * data.oMf[arm.frame_id(name)]).homogeneous
            got = arm.forward_kinematics(theta, eps, frame=name)
            assert_close(got, expected, atol=1e-15, what=name)
    base_pose = arm.forward_kinematics(theta, eps, frame=arm.base_frame)
    assert_close(base_pose, np.eye(4), atol=1e-16)


def test_continuous_joints_take_angles():
    xml = REFERENCE_URDF.read_text().replace(
        'name="joint2" type="revolute"', 'name="joint2" type="continuous"'
    )
    arm = sf.FlexibleArm.from_urdf(xml)
    ref = _planar()
    theta, eps = np.array([0.3, 2.5]), np.array([[1e-4, -2e-4, 1e-3], [0, 1e-4, -2e-3]])
    assert arm.model.nq == ref.model.nq + 1
    assert_close(arm.forward_kinematics(theta, eps), ref.forward_kinematics(theta, eps), atol=1e-15)


def test_large_deflection_warns_for_the_linearised_model_only(arm):
    with pytest.warns(sf.LinearizationWarning, match="deflection angle 0.2 rad exceeds 0.1 rad"):
        arm.forward_kinematics([0, 0], [[0, 0, 0.2], [0, 0, 0]], linearized=True)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        arm.forward_kinematics([0, 0], [[0.5, 0.5, 0.1], [0, 0, -0.1]], linearized=True)
        # the exact model holds at any angle: no word about eq (19) (issue 10 item 6)
        arm.forward_kinematics([0, 0], [[0, 0, 0.2], [0, 0, 0]])
        arm.forward_kinematics(np.zeros(2), np.array([[0, 0, 0.0], [0, 0, -0.2]]))
        arm.forward_kinematics([0, 0], [[0, 0, 0.2], [0, 0, 0]], frame="link2_actual")


# ---------------------------------------------------------------- bad input
def test_theta_of_wrong_shape(arm):
    with raises_exactly(
        sf.ShapeError,
        "theta must have shape (2,) [rad], one per joint of ('joint1', 'joint2'), got shape (3,)",
    ):
        arm.forward_kinematics([0.1, 0.2, 0.3])


def test_deflection_of_wrong_shape(arm, spatial_arm):
    with raises_exactly(
        sf.ShapeError,
        "deflection must have shape (2, 3) (rows (dx, dy, dphi) [m, rad] for links "
        "('link1', 'link2')), got shape (2, 6)",
    ):
        arm.forward_kinematics([0, 0], np.zeros((2, 6)))
    with raises_exactly(
        sf.ShapeError,
        "deflection must have shape (2, 6) (rows (dx, dy, dz, dpsi, dbeta, dphi) [m, rad] for "
        "links ('link1', 'link2')), got shape (6,)",
    ):
        spatial_arm.forward_kinematics([0, 0], np.zeros(6))


def test_non_numeric_theta(arm):
    with raises_exactly(
        sf.ShapeError,
        "theta must be a numeric array of shape (2,) [rad], one per joint of ('joint1', "
        "'joint2'), got ['a', 'b']",
    ):
        arm.forward_kinematics(["a", "b"])


def test_nan_and_inf(arm):
    with raises_exactly(sf.NonFiniteError, "theta must be finite, got nan at index 1: [0.1, nan]"):
        arm.forward_kinematics([0.1, np.nan])
    with raises_exactly(
        sf.NonFiniteError,
        "deflection must be finite, got inf at index (1, 0): [[0.0, 0.0, 0.0], [inf, 0.0, 0.0]]",
    ):
        arm.forward_kinematics([0.1, 0.2], [[0, 0, 0], [np.inf, 0, 0]], linearized=True)


def test_unknown_frame(arm):
    with pytest.raises(
        sf.UnknownNameError, match="^unknown frame 'hand'; frames are: universe, world, "
    ):
        arm.forward_kinematics([0, 0], frame="hand")


# ---------------------------------------------------------------- names (issue 9, defect 2)
def test_a_name_shared_by_a_joint_and_a_link_means_the_link():
    # so100 has a joint and a link both named "gripper"
    path = robot_urdf("so100")
    arm = sf.FlexibleArm.from_urdf(path, dofs="spatial", tip_frame="gripper")
    model = pin.buildModelFromUrdf(str(path))
    data = model.createData()
    body = model.getFrameId("gripper", pin.BODY)
    base = model.getFrameId(arm.base_frame, pin.BODY)
    assert arm.model.frames[arm.frame_id("gripper")].type == pin.FrameType.BODY
    assert arm.frame_id("gripper") == arm.model.getFrameId("gripper", pin.BODY)
    assert arm.model.frames[arm.frame_id("wrist_roll")].type == pin.FrameType.JOINT

    def rigid(theta):
        q = pin.neutral(model)
        for name, value in zip(arm.joint_names, theta):
            q[model.joints[model.getJointId(name)].idx_q] = value
        pin.framesForwardKinematics(model, data, q)
        return (data.oMf[base].inverse() * data.oMf[body]).homogeneous

    thetas = RNG.uniform(-1.5, 1.5, (6, len(arm.joint_names)))
    expected = np.array([rigid(theta) for theta in thetas])
    for theta, T in zip(thetas, expected):
        for lin in (False, True):
            assert_close(arm.forward_kinematics(theta, linearized=lin), T)
            assert_close(arm.forward_kinematics(theta, linearized=lin, frame="gripper"), T)
        J = arm.jacobian(theta, frame="gripper")
        assert_close(J[:3], numerical_jacobian(lambda t: rigid(t)[:3, 3], theta), atol=1e-8)
        assert_close(arm.jacobian(theta, linearized=True), J, atol=1e-12)
    for lin in (False, True):
        assert_close(arm.forward_kinematics_batch(thetas, linearized=lin), expected)
        assert_close(arm.forward_kinematics_batch(thetas, frame="gripper"), expected)


def test_find_frame():
    from semiflex_pin.core import find_frame

    model = pin.Model()
    placement = pin.SE3.Identity()
    for kind in (pin.FrameType.JOINT, pin.FrameType.OP_FRAME):
        model.addFrame(pin.Frame("a", 0, 0, placement, kind))
    for kind in (pin.FrameType.JOINT, pin.FrameType.BODY, pin.FrameType.OP_FRAME):
        model.addFrame(pin.Frame("b", 0, 0, placement, kind))
    assert find_frame(model, "b") == 4 and find_frame(model, "universe") == 0
    with raises_exactly(
        sf.UnknownNameError,
        "frame name 'a' is ambiguous: frames 1 (JOINT), 2 (OP_FRAME) have it, and not "
        "exactly one of them is a link's body frame",
    ):
        find_frame(model, "a")
    with raises_exactly(sf.UnknownNameError, "unknown frame 'c'; frames are: universe, a, b"):
        find_frame(model, "c")


# ---------------------------------------------------------------- mimic joints (defect 3)


def _mimic_chain_pose(theta, eps):
    """Closed form: j2 turns by 2·θ1 + 0.1 (eq 20 with the eq 27 blocks)."""
    angles = (theta[0], 2.0 * theta[0] + 0.1, theta[1])
    T = np.eye(4)
    for angle, a, e in zip(angles, (0.5, 0.4, 0.3), eps):
        T = T @ cf.dh_transform(angle, 0.0, a, 0.0) @ cf.planar_deflection_transform(e)
    return T


def test_mimic_joint_on_the_chain_follows_its_leader(tmp_path):
    arm = sf.FlexibleArm.from_urdf(MIMIC_CHAIN)
    assert arm.joint_names == ("j1", "j3")
    assert arm.flexible_links == ("l1", "l2", "l3")
    assert arm.extended.mimic == {"j2": "j1"}
    assert arm.model.joints[arm.model.getJointId("j2")].shortname() == "JointModelMimic"
    assert arm.model.nq == 2 + 9
    for _ in range(20):
        theta = RNG.uniform(-np.pi, np.pi, 2)
        eps = RNG.uniform(-0.01, 0.01, (3, 3))
        assert_close(arm.forward_kinematics(theta, eps), _mimic_chain_pose(theta, eps))
        expected = numerical_jacobian(lambda t, e=eps: _mimic_chain_pose(t, e)[:3, 3], theta)
        assert_close(arm.jacobian(theta, eps)[:3], expected, atol=1e-8)
    saved = etree.parse(str(arm.save_urdf(tmp_path / "out.urdf")))
    (mimic,) = saved.xpath("joint[@name='j2']/mimic")
    assert dict(mimic.attrib) == {"joint": "j1", "multiplier": "2.0", "offset": "0.1"}
    assert saved.xpath("joint[@name='j2']/parent/@link") == ["l1_actual"]


def test_panda_fingers_are_coupled():
    path = robot_urdf("panda")
    hand = sf.FlexibleArm.from_urdf(path, tip_frame="panda_hand")
    arm_joints = tuple(f"panda_joint{i}" for i in range(1, 8))
    assert hand.joint_names == arm_joints
    finger2 = hand.model.joints[hand.model.getJointId("panda_finger_joint2")]
    assert finger2.shortname() == "JointModelMimic" and finger2.nq == 0
    assert hand.model.nq == 8 + 3 * len(hand.flexible_links)  # 7 + one finger coordinate
    # a tip on the mimic finger: its leader, off the chain, is the eighth coordinate
    finger = sf.FlexibleArm.from_urdf(path, tip_frame="panda_rightfinger")
    assert finger.joint_names == (*arm_joints, "panda_finger_joint1")
    plain = pin.buildModelFromUrdf(str(path))  # fingers independent: couple them here
    data = plain.createData()
    for _ in range(5):
        theta = np.append(RNG.uniform(-1.5, 1.5, 7), RNG.uniform(0.0, 0.04))
        q = np.append(theta, theta[-1])  # finger 2 = finger 1 (multiplier 1, offset 0)
        assert_close(
            finger.forward_kinematics(theta),
            _rigid_pose(plain, data, "panda_rightfinger", q, "panda_link0"),
        )


def test_mimic_joints_off_the_chain_that_pinocchio_cannot_couple():
    # romeo's right-hand fingers come before their leader RHand in Pinocchio's joint order
    path = robot_urdf("romeo")
    with pytest.raises(ValueError, match="mimic"):
        pin.buildModelFromUrdf(str(path), mimic=True)
    arm = sf.FlexibleArm.from_urdf(path, tip_frame="l_sole")
    assert "RFinger22" in arm.independent_mimic_joints
    assert set(arm.independent_mimic_joints) == set(arm.extended.mimic)
    plain = pin.buildModelFromUrdf(str(path))
    theta = RNG.uniform(-0.5, 0.5, len(arm.joint_names))
    q = pin.neutral(plain)
    for name, value in zip(arm.joint_names, theta):
        q[plain.joints[plain.getJointId(name)].idx_q] = value
    pose = _rigid_pose(plain, plain.createData(), "l_sole", q, arm.base_frame)
    assert_close(arm.forward_kinematics(theta), pose)


LATE_LEADER = """<?xml version="1.0"?>
<robot name="late_leader">
  <link name="base_link"/>
  <joint name="a_finger" type="revolute">
    <parent link="base_link"/><child link="finger"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/>
    <mimic joint="b_motor" multiplier="-1.0"/>
  </joint>
  <link name="finger"/>
  <joint name="tip_joint" type="fixed">
    <parent link="finger"/><child link="tip"/><origin xyz="0.3 0 0"/>
  </joint>
  <link name="tip"/>
  <joint name="b_motor" type="revolute">
    <parent link="base_link"/><child link="motor"/><origin xyz="0 0.1 0"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/>
  </joint>
  <link name="motor"/>
  <joint name="motor_tip_joint" type="fixed">
    <parent link="motor"/><child link="motor_tip"/><origin xyz="0.2 0 0"/>
  </joint>
  <link name="motor_tip"/>
</robot>
"""


def test_a_mimic_joint_of_the_chain_built_before_its_leader_is_refused():
    # Pinocchio builds the sibling joints a_finger, b_motor in that order
    with pytest.raises(ValueError, match="mimic"):
        pin.buildModelFromXML(LATE_LEADER, mimic=True)
    with raises_exactly(
        sf.ModelLoadError,
        "Pinocchio cannot build the model: mimic joint 'a_finger' of the chain follows "
        "'b_motor', which Pinocchio builds after it (it couples a mimic joint only to a joint "
        "built before it); choose a tip frame above 'a_finger' (tip_frame= in Python, --tip "
        "on the command line)",
    ):
        sf.FlexibleArm.from_urdf(LATE_LEADER, flexible_links=["finger"], tip_frame="tip")
    # with the tip on the leader's side, the mimic joint is off the chain: built uncoupled
    motor = sf.FlexibleArm.from_urdf(LATE_LEADER, tip_frame="motor_tip")
    assert motor.joint_names == ("b_motor",)
    assert motor.independent_mimic_joints == ("a_finger",)


# ---------------------------------------------------------------- defaults
def test_skipped_links_are_reported():
    arm = sf.FlexibleArm.from_urdf(robot_urdf("panda"), tip_frame="panda_hand")
    assert list(arm.skipped_links) == ["panda_link1", "panda_link5"]
    assert repr(arm) == (
        "FlexibleArm(joints=['panda_joint1', 'panda_joint2', 'panda_joint3', 'panda_joint4', "
        "'panda_joint5', 'panda_joint6', 'panda_joint7'], flexible_links=['panda_link2', "
        "'panda_link3', 'panda_link4', 'panda_link6', 'panda_link7'], skipped=['panda_link1', "
        "'panda_link5'], dofs='planar', tip='panda_hand')"
    )
    assert sf.FlexibleArm.from_urdf(REFERENCE_URDF).skipped_links == {}


def test_modes_and_simulate_delegate_to_the_dynamics_of_the_attached_beam_model():
    ref = sf.load_reference_arm()
    theta = np.radians([20.0, 30.0])
    found = ref.modes(theta, payload=3.0, count=2, segments=4)
    direct = sf.modes(ref.deflection_model, theta, payload=3.0, count=2, segments=4)
    assert np.array_equal(found.frequencies, direct.frequencies)
    assert found.frequencies.shape == (2,) and (np.diff(found.frequencies) > 0).all()
    sim = ref.simulate(theta, 0.02, payload=3.0, segments=2, start="equilibrium")
    assert isinstance(sim, sf.Simulation) and sim.tip.shape == (len(sim.time), 3)
    assert sim.time[-1] == pytest.approx(0.02)


def test_modes_and_simulate_need_an_attached_beam_model():
    ref = sf.load_reference_arm()
    ref.set_deflection_model(None)
    with raises_exactly(
        sf.InvalidOptionError,
        "no deflection model attached: call arm.set_deflection_model(sf.BeamModel(...)) first",
    ):
        ref.modes([0.3, 0.5])
    ref.set_deflection_model(lambda theta, payload: np.zeros((2, 3)))
    with raises_exactly(
        sf.InvalidOptionError,
        "vibration needs a BeamModel attached to the arm (sections and materials of the "
        f"links), got {ref.deflection_model!r}",
    ):
        ref.simulate([0.3, 0.5], 1.0)


# ---------------------------------------------------------------- arm.model in other tools
def _panda_fingers_arm() -> sf.FlexibleArm:
    return sf.FlexibleArm.from_urdf(
        robot_urdf("panda"),
        flexible_links=["panda_link3", "panda_link5"],
        dofs="spatial",
        tip_frame="panda_hand",
    )


def test_the_index_maps_name_the_joints_of_arm_model(arm, spatial_arm):
    for a in (arm, spatial_arm):
        model = a.model
        for name, (iq, iv) in a.joint_indices.items():
            joint = model.joints[model.getJointId(name)]
            assert (joint.idx_q, joint.idx_v) == (iq, iv)
        assert list(a.deflection_indices) == list(a.flexible_links)
        for link, dofs in a.deflection_indices.items():
            assert tuple(dofs) == ROW_ORDER[a.dofs]
            for dof, (iq, iv) in dofs.items():
                joint = model.joints[model.getJointId(f"{link}_{dof}")]
                assert (joint.idx_q, joint.idx_v) == (iq, iv)
    assert arm.deflection_indices["link1"] == {"dx": (1, 1), "dy": (2, 2), "dphi": (3, 3)}
    assert arm.joint_indices == {"joint1": (0, 0), "joint2": (4, 4)}
    # a deflection written through the index map is the one forward_kinematics takes
    theta, eps = np.radians([20.0, 30.0]), np.array([[2e-6, -3e-4, -8e-4], [1e-6, -1.5e-4, -5e-4]])
    q = pin.neutral(arm.model)
    for j, (iq, _) in enumerate(arm.joint_indices.values()):
        q[iq] = theta[j]
    for i, dofs in enumerate(arm.deflection_indices.values()):
        for k, (iq, _) in enumerate(dofs.values()):
            q[iq] = eps[i, k]
    assert_close(q, arm.configuration(theta, eps), atol=0)


@pytest.mark.parametrize("robot", ["reference", "ur5", "panda"])
def test_the_rigid_configuration_is_that_of_the_source_urdf(robot):
    if robot == "reference":
        arm, path = _planar(), REFERENCE_URDF
    elif robot == "ur5":
        path = robot_urdf("ur5")
        arm = sf.FlexibleArm.from_urdf(
            path,
            flexible_links=["upper_arm_link", "forearm_link"],
            dofs="spatial",
            tip_frame="tool0",
        )
    else:
        arm, path = _panda_fingers_arm(), robot_urdf("panda")
    rigid = pin.buildModelFromUrdf(str(path), mimic=True)
    q_rigid = pin.randomConfiguration(rigid, -np.ones(rigid.nq), np.ones(rigid.nq))
    eps = RNG.uniform(-1e-3, 1e-3, arm.deflection_shape)
    q = arm.embed(q_rigid, eps)
    assert q.shape == (arm.model.nq,)
    assert_close(arm.rigid_configuration(q), q_rigid, atol=0)
    theta, back = arm.split(q)
    assert_close(back, eps, atol=0)
    # every joint of the source keeps its coordinate, by name
    for j in range(1, rigid.njoints):
        joint, name = rigid.joints[j], rigid.names[j]
        mine = arm.model.joints[arm.model.getJointId(name)]
        assert_close(
            q[mine.idx_q : mine.idx_q + mine.nq],
            q_rigid[joint.idx_q : joint.idx_q + joint.nq],
            atol=0,
        )
    # the tip of the deflected arm, from the rigid robot's q
    assert_close(
        arm.forward_kinematics(theta, eps), arm.forward_kinematics(theta, arm.split(q)[1]), atol=0
    )
    data = rigid.createData()
    pin.framesForwardKinematics(rigid, data, q_rigid)
    base = data.oMf[rigid.getFrameId(arm.base_frame)].inverse()
    rigid_tip = (base * data.oMf[rigid.getFrameId(arm.tip_frame)]).homogeneous
    assert_close(arm.forward_kinematics(theta), rigid_tip, atol=1e-12)
    # a q of arm.model: its deflection entries replaced, the rest kept
    assert_close(arm.embed(q, None), arm.embed(q_rigid), atol=0)


def test_embed_keeps_the_joints_off_the_chain_that_configuration_sets_neutral():
    arm = _panda_fingers_arm()
    fingers = arm.model.joints[arm.model.getJointId("panda_finger_joint1")]
    q_rigid = np.array([0.1, -0.3, 0.2, -1.5, 0.0, 1.2, 0.4, 0.03])
    q = arm.embed(q_rigid)
    assert q[fingers.idx_q] == 0.03
    theta, _ = arm.split(q)
    assert arm.configuration(theta)[fingers.idx_q] == pin.neutral(arm.model)[fingers.idx_q]
    assert_close(arm.rigid_configuration(arm.configuration(theta))[:7], q_rigid[:7], atol=0)


def test_split_reads_continuous_joints_as_angles():
    xml = REFERENCE_URDF.read_text().replace(
        'name="joint2" type="revolute"', 'name="joint2" type="continuous"'
    )
    arm = sf.FlexibleArm.from_urdf(xml)
    theta, eps = np.array([0.3, 2.5]), np.array([[1e-4, -2e-4, 1e-3], [0, 1e-4, -2e-3]])
    q = arm.configuration(theta, eps)
    iq = arm.joint_indices["joint2"][0]
    assert_close(q[iq : iq + 2], [np.cos(2.5), np.sin(2.5)], atol=0)
    back_theta, back_eps = arm.split(q)
    assert_close(back_theta, theta, atol=1e-15)
    assert_close(back_eps, eps, atol=0)
    assert arm.rigid_configuration(q).shape == (3,)  # joint1, cos and sin of joint2


def test_embed_and_split_refuse_bad_configurations(arm):
    with raises_exactly(
        sf.ShapeError,
        "q must have shape (2,) [rad, m] (the rigid robot's configuration, or (8,) for a q "
        "of arm.model with its 6 deflection entries), got shape (3,)",
    ):
        arm.embed([0.1, 0.2, 0.3])
    with raises_exactly(sf.NonFiniteError, "q must be finite, got nan at index 1: [0.1, nan]"):
        arm.embed([0.1, np.nan])
    with raises_exactly(
        sf.ShapeError,
        "deflection must have shape (2, 3) (rows (dx, dy, dphi) [m, rad] for links "
        "('link1', 'link2')), got shape (3,)",
    ):
        arm.embed([0.1, 0.2], [0.0, 0.0, 0.0])
    message = "q must have shape (8,) [rad, m] (a configuration of arm.model), got shape (2,)"
    with raises_exactly(sf.ShapeError, message):
        arm.split([0.1, 0.2])
    with raises_exactly(sf.ShapeError, message):
        arm.rigid_configuration([0.1, 0.2])


def _potential_gravity(arm, theta, eps) -> np.ndarray:
    """The generalised gravity ∂V/∂(θ, ε) by central differences of the potential energy.

    V = −Σ m_b·g·c_b over the URDF's links, c_b the centre of mass of link b placed by
    ``arm.forward_kinematics`` (poses in O0, gravity turned into O0): virtual work, no
    Pinocchio dynamics.
    """
    g = arm.layout.base_inverse.rotation @ arm.model.gravity.linear
    bodies = [
        (link.name, float(link.inertial.mass), np.append(link.inertial.origin[:3, 3], 1.0))
        for link in arm.extended.urdf.robot.links
        if link.inertial is not None and link.inertial.mass and link.name in arm.frame_names
    ]

    def potential(x):
        th, ep = x[: theta.size], x[theta.size :].reshape(eps.shape)
        return -sum(
            mass * g @ (arm.forward_kinematics(th, ep, frame=name) @ com)[:3]
            for name, mass, com in bodies
        )

    return numerical_jacobian(potential, np.concatenate([theta, eps.ravel()]), eps=1e-6)


def test_rnea_on_arm_model_is_the_gravity_of_the_deflected_arm(ur5):
    # every row, the virtual joints' included: the generalised force that holds the bent
    # arm still is the derivative of its potential energy
    _, arm = ur5
    theta = np.array([0.4, -1.1, 1.3, -0.6, 0.8, 0.2])
    eps = RNG.uniform(-2e-2, 2e-2, (2, 6))
    q = arm.embed(theta, eps)
    data = arm.model.createData()
    tau = pin.rnea(arm.model, data, q, np.zeros(arm.model.nv), np.zeros(arm.model.nv))
    expected = _potential_gravity(arm, theta, eps)
    rows = np.concatenate([arm.layout.theta_v_indices, arm.layout.deflection_v_indices.ravel()])
    assert np.abs(tau[arm.layout.deflection_v_indices]).max() > 1.0  # the links carry load
    assert_close(tau[rows], expected, atol=1e-7 * np.abs(expected).max())


def test_rnea_on_arm_model_moves_the_joints_as_the_bent_rigid_robot(ur5):
    # inertia, Coriolis and gravity of the joints with the links held bent: the rigid
    # robot with the deflection frozen into its geometry (Pinocchio's buildReducedModel
    # locks the virtual joints at ε)
    _, arm = ur5
    theta = np.array([0.4, -1.1, 1.3, -0.6, 0.8, 0.2])
    eps = RNG.uniform(-2e-2, 2e-2, (2, 6))
    q = arm.embed(theta, eps)
    bent = pin.buildReducedModel(arm.model, sorted(arm.layout.virtual_joint_ids), q)
    assert tuple(bent.names)[1:] == arm.joint_names
    v_theta, a_theta = RNG.normal(size=6), RNG.normal(size=6)
    v, a = np.zeros(arm.model.nv), np.zeros(arm.model.nv)
    v[arm.layout.theta_v_indices], a[arm.layout.theta_v_indices] = v_theta, a_theta
    tau = pin.rnea(arm.model, arm.model.createData(), q, v, a)[arm.layout.theta_v_indices]
    expected = pin.rnea(bent, bent.createData(), arm.rigid_configuration(q), v_theta, a_theta)
    assert_close(tau, expected, atol=1e-12 * np.abs(expected).max())


def _rotation_rate(f, x, h=1e-7) -> np.ndarray:
    """(3, len(x)) angular velocity per unit rate of x of the rotation f(x), central differences."""
    R = f(x)
    out = np.zeros((3, x.size))
    for i in range(x.size):
        dx = np.zeros_like(x)
        dx[i] = h
        W = (f(x + dx) - f(x - dx)) @ R.T / (2 * h)
        out[:, i] = [W[2, 1], W[0, 2], W[1, 0]]
    return out


@pytest.mark.parametrize("robot", ["reference", "ur5"])
def test_frame_jacobians_of_arm_model_are_the_derivatives_of_forward_kinematics(
    robot, spatial_arm, ur5
):
    arm = spatial_arm if robot == "reference" else ur5[1]  # the reference: O0 is not the world
    n = len(arm.joint_names)
    theta = RNG.uniform(-1.5, 1.5, n)
    eps = RNG.uniform(-1e-2, 1e-2, arm.deflection_shape)
    q = arm.embed(theta, eps)
    data = arm.model.createData()
    R0 = arm.layout.base_inverse.rotation  # world → O0
    cols = np.concatenate([arm.layout.theta_v_indices, arm.layout.deflection_v_indices.ravel()])
    x = np.concatenate([theta, eps.ravel()])

    def pose(xx, frame):
        return arm.forward_kinematics(xx[:n], xx[n:].reshape(eps.shape), frame=frame)

    for frame in (arm.tip_frame, f"{arm.flexible_links[-1]}_actual"):
        J = pin.computeFrameJacobian(
            arm.model, data, q, arm.frame_id(frame), pin.LOCAL_WORLD_ALIGNED
        )[:, cols]
        linear = numerical_jacobian(lambda xx, f=frame: pose(xx, f)[:3, 3], x, eps=1e-7)
        angular = _rotation_rate(lambda xx, f=frame: pose(xx, f)[:3, :3], x)
        assert_close(R0 @ J[:3], linear, atol=1e-8, what=f"{frame} linear")
        assert_close(R0 @ J[3:], angular, atol=1e-8, what=f"{frame} angular")


def _ur5_pair(arm, first: str, second: str):
    """A copy of the UR5's collision model with one collision pair, and its data."""
    geom = arm.collision_model.copy()
    names = [g.name for g in geom.geometryObjects]
    geom.addCollisionPair(pin.CollisionPair(names.index(first), names.index(second)))
    return geom, geom.createData()


def test_collision_distances_on_arm_model_follow_the_deflection(ur5):
    # the elbow folded: the wrist is 25 mm from the upper arm. A deflection of the upper
    # arm that translates everything beyond it by s along the witness direction n (s < 0:
    # towards) shortens the distance by exactly |s| (the witness pair shortens by |s|, no
    # other pair by more), and beyond contact Pinocchio reports the collision
    _, arm = ur5
    geom, gdata = _ur5_pair(arm, "upper_arm_link_0", "wrist_2_link_0")
    data = arm.model.createData()
    theta = np.array([0.0, -1.0, 2.6, 0.0, 0.0, 0.0])
    pin.computeDistances(arm.model, data, geom, gdata, arm.embed(theta))
    result = gdata.distanceResults[0]
    d0 = result.min_distance
    assert 0.02 < d0 < 0.03
    p1, p2 = result.getNearestPoint1(), result.getNearestPoint2()
    n = (p2 - p1) / np.linalg.norm(p2 - p1)  # from the upper arm towards the wrist
    assert np.linalg.norm(p2 - p1) == pytest.approx(d0, rel=1e-9)
    R_ideal = arm.forward_kinematics(theta, frame="upper_arm_link_ideal")[:3, :3]

    def deflected(s: float) -> np.ndarray:
        eps = np.zeros((2, 6))
        eps[0, :3] = R_ideal.T @ (s * n)  # (dx, dy, dz) of the upper arm, in O_1^I
        return arm.embed(theta, eps)

    for s in (-0.25 * d0, -0.5 * d0, -0.9 * d0):
        pin.computeDistances(arm.model, data, geom, gdata, deflected(s))
        assert gdata.distanceResults[0].min_distance == pytest.approx(d0 + s, abs=1e-9)
    assert not pin.computeCollisions(arm.model, data, geom, gdata, deflected(-0.5 * d0), True)
    assert pin.computeCollisions(arm.model, data, geom, gdata, deflected(-1.5 * d0), True)
    assert gdata.collisionResults[0].isCollision()


def test_arm_model_needs_an_armature_for_aba(arm):
    # the virtual joints have no body of their own: link2's carry nothing, and link1's dphi
    # turns the same bodies about the same axis as joint2, so CRBA is singular and ABA NaN;
    # an armature on the virtual joints (Jiminy's fix) makes ABA = (M + diag(armature))⁻¹·(τ − h)
    theta, eps = np.radians([20.0, 30.0]), np.array([[2e-6, -3e-4, -8e-4], [1e-6, -1.5e-4, -5e-4]])
    q, zero = arm.embed(theta, eps), np.zeros(arm.model.nv)
    M = pin.crba(arm.model, arm.model.createData(), q)
    assert np.linalg.matrix_rank(np.triu(M) + np.triu(M, 1).T) < arm.model.nv
    assert not np.isfinite(pin.aba(arm.model, arm.model.createData(), q, zero, zero)).all()
    model = pin.Model(arm.model)
    virtual = [iv for dofs in arm.deflection_indices.values() for _, iv in dofs.values()]
    model.armature[virtual] = 1e-3
    data = model.createData()
    tau = RNG.normal(size=model.nv)
    v = RNG.normal(size=model.nv)
    a = pin.aba(model, data, q, v, tau)
    M = pin.crba(arm.model, arm.model.createData(), q)
    M = np.triu(M) + np.triu(M, 1).T + np.diag(model.armature)
    h = pin.nonLinearEffects(arm.model, arm.model.createData(), q, v)
    assert_close(a, np.linalg.solve(M, tau - h), atol=1e-9 * np.abs(a).max())


# ---------------------------------------------------------------- the API page (issue 19)
@pytest.mark.parametrize("name", [name for name, _ in public_methods(sf.FlexibleArm)])
def test_every_method_of_the_arm_documents_its_arguments_and_result(name):
    # the API page shows these docstrings (inherited methods included): each says what the
    # call does and names every argument, not "<function> of this arm"
    import inspect

    function = dict(public_methods(sf.FlexibleArm))[name]
    doc = inspect.getdoc(function)
    assert doc and not doc.startswith(":"), doc
    assert "of this arm." not in doc.splitlines()[0]
    signature = inspect.signature(function)
    args = doc.split("\nArgs:\n", 1)[1].split("\n\n", 1)[0] if "\nArgs:\n" in doc else ""
    documented = {
        line.split(":")[0].strip().split(" ")[0].lstrip("*")
        for line in args.splitlines()
        if line.startswith("    ") and not line.startswith("     ")
    }
    expected = {p for p in signature.parameters if p not in ("self", "cls")}
    assert documented == expected
    if signature.return_annotation not in ("None", None):
        assert "\nReturns:\n" in doc


def test_a_deflection_model_of_another_arm_is_refused():
    arm, other = sf.load_reference_arm(), sf.load_reference_arm()
    own = arm.deflection_model
    theta = np.radians([20.0, 30.0])
    # the other arm's gravity turned in its plane: its model, attached here, would give its
    # deflections
    other.model.gravity = pin.Motion(np.array([-5.0, 0.0, -8.0]), np.zeros(3))  # in its plane
    foreign = sf.BeamModel(other, own.sections, own.materials)
    assert not np.allclose(foreign(theta, 3.0), own(theta, 3.0), atol=1e-5)
    with raises_exactly(
        sf.InvalidOptionError,
        f"deflection model {foreign!r} was built for arm {other!r}, not for this arm {arm!r} "
        "(another object with the same description): build the model with this arm (e.g. "
        "BeamModel(arm, ...))",
    ):
        arm.set_deflection_model(foreign)
    assert arm.deflection_model is own
    ur5 = sf.FlexibleArm.from_urdf(
        robot_urdf("ur5"), flexible_links=["upper_arm_link"], tip_frame="tool0"
    )
    with raises_exactly(
        sf.InvalidOptionError,
        f"deflection model {own!r} was built for arm {arm!r}, not for this arm {ur5!r}: build "
        "the model with this arm (e.g. BeamModel(arm, ...))",
    ):
        ur5.set_deflection_model(own)
    # a model that knows no arm fits any arm of its shape
    free = sf.CallableDeflection(lambda t, p: np.full((2, 3), 1e-6 * p))
    assert free.arm is None
    arm.set_deflection_model(free)
    assert_close(arm.deflection(theta, 2.0), np.full((2, 3), 2e-6), atol=0)
    # a pickled arm keeps its model, and its model is another arm's for the original
    arm.set_deflection_model(own)
    twin = pickle.loads(pickle.dumps(arm))
    assert twin.deflection_model.arm is twin
    twin.set_deflection_model(twin.deflection_model)
    with pytest.raises(sf.InvalidOptionError, match="was built for arm"):
        arm.set_deflection_model(twin.deflection_model)
    assert np.array_equal(twin.deflection(theta, 3.0), arm.deflection(theta, 3.0))
