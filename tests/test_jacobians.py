"""Tests of semiflex_pin.jacobians: every Jacobian against central finite differences."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import REFERENCE_URDF, assert_close, numerical_jacobian, raises_exactly, ur5_arm

import semiflex_pin as sf
from semiflex_pin.kinematics.jacobians import (
    frame_jacobians,
    linearized_pose_derivatives,
    total_jacobian,
)

example_robot_data = pytest.importorskip("example_robot_data")


@pytest.fixture(scope="module")
def ur5() -> sf.FlexibleArm:
    """ur5 with flexible upper arm and forearm (aluminium tubes)."""
    return ur5_arm(beam=True)


@pytest.fixture(scope="module")
def arms(arm, spatial_arm, ur5) -> dict[str, sf.FlexibleArm]:
    return {"planar": arm, "spatial": spatial_arm, "ur5": ur5}


def _vee_skew(A: np.ndarray) -> np.ndarray:
    return 0.5 * np.array([A[2, 1] - A[1, 2], A[0, 2] - A[2, 0], A[1, 0] - A[0, 1]])


def fd_rows(pose, x: np.ndarray) -> np.ndarray:
    """Finite-difference Jacobian rows (dp/dx, vee(skew(dR/dx Rᵀ))) of a pose function."""
    T0 = pose(x)
    dT = numerical_jacobian(pose, x).reshape(4, 4, -1)
    rows = np.zeros((6, dT.shape[-1]))
    for j in range(dT.shape[-1]):
        rows[:3, j] = dT[:3, 3, j]
        rows[3:, j] = _vee_skew(dT[:3, :3, j] @ T0[:3, :3].T)
    return rows


def _sample(arm: sf.FlexibleArm, seed: int, scale: float = 1e-2) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    theta = rng.uniform(-2.0, 2.0, len(arm.joint_names))
    eps = rng.normal(0.0, scale, arm.deflection_shape)
    return theta, eps


@pytest.mark.parametrize("name", ["planar", "spatial", "ur5"])
@pytest.mark.parametrize("linearized", [False, True])
@pytest.mark.parametrize("frame", [None, "link1_actual"])
def test_jacobians_match_finite_differences(arms, name, linearized, frame):
    arm = arms[name]
    if frame is not None and name == "ur5":
        frame = "upper_arm_link_actual"
    theta, eps = _sample(arm, seed=len(name))
    Jt = arm.jacobian(theta, eps, linearized=linearized, frame=frame)
    Je = arm.jacobian(theta, eps, linearized=linearized, frame=frame, wrt="deflection")
    assert Jt.shape == (6, len(arm.joint_names))
    assert Je.shape == (6, *arm.deflection_shape)

    def by_theta(t):
        return arm.forward_kinematics(t, eps, linearized=linearized, frame=frame)

    def by_eps(e):
        return arm.forward_kinematics(
            theta, e.reshape(arm.deflection_shape), linearized=linearized, frame=frame
        )

    assert_close(Jt, fd_rows(by_theta, theta), atol=1e-8, what="d pose/d theta")
    assert_close(Je.reshape(6, -1), fd_rows(by_eps, eps.ravel()), atol=1e-8, what="d pose/d eps")


def test_planar_jacobian_stays_in_the_plane_of_o0(arm):
    theta, eps = _sample(arm, seed=3)
    for linearized in (False, True):
        Jt, Je = frame_jacobians(arm, theta, eps, linearized=linearized)
        assert_close(Jt[[2, 3, 4]], np.zeros((3, 2)), atol=1e-15, what="out-of-plane rows")
        assert_close(Je[[2, 3, 4]], np.zeros((3, 2, 3)), atol=1e-15, what="out-of-plane rows")
        # joints turn the tip about O0's z: ω_z = 1 (linearised: to O(ε²), R is not a rotation)
        assert_close(Jt[5], [1.0, 1.0], atol=1e-15 if not linearized else 1e-3, what="omega_z")


def test_linearized_equals_exact_at_zero_deflection(arms):
    for arm in arms.values():
        theta, _ = _sample(arm, seed=7)
        for wrt in ("theta", "deflection"):
            exact = arm.jacobian(theta, None, wrt=wrt)
            lin = arm.jacobian(theta, None, linearized=True, wrt=wrt)
            assert_close(lin, exact, atol=1e-14, what=wrt)


def test_linearized_pose_derivatives(arms):
    for arm in arms.values():
        theta, eps = _sample(arm, seed=11)
        T, dth, dde = linearized_pose_derivatives(arm, theta, eps)
        assert_close(T, arm.forward_kinematics(theta, eps, linearized=True), atol=1e-15)
        assert dth.shape == (len(theta), 4, 4) and dde.shape == (*arm.deflection_shape, 4, 4)

        def pose(t, arm=arm, eps=eps):
            return arm.forward_kinematics(t, eps, linearized=True)

        fd = np.moveaxis(numerical_jacobian(pose, theta), -1, 0)
        assert_close(dth, fd, atol=1e-8, what="dT/dtheta")
        # the linearised pose is affine in each link's deflection row
        i = arm.deflection_shape[0] - 1
        step = np.zeros_like(eps)
        step[i] = 0.05
        moved = arm.forward_kinematics(theta, eps + step, linearized=True)
        assert_close(moved - T, np.einsum("k,kab->ab", step[i], dde[i]), atol=1e-14)


@pytest.mark.parametrize("name", ["planar", "spatial", "ur5"])
@pytest.mark.parametrize("linearized", [False, True])
def test_total_jacobian_matches_finite_differences(arms, name, linearized):
    arm = arms[name]
    payload = 2.5
    theta, _ = _sample(arm, seed=5)

    def pose(t):
        return arm.forward_kinematics(t, arm.deflection(t, payload), linearized=linearized)

    J = arm.total_jacobian(theta, payload, linearized=linearized)
    assert_close(J, fd_rows(pose, theta), atol=1e-8, what="total Jacobian")
    # the deflection term is what the partial Jacobian misses
    partial = arm.jacobian(theta, arm.deflection(theta, payload), linearized=linearized)
    assert np.abs(J - partial).max() > 1e-7


def test_total_jacobian_of_a_frame(arm):
    theta = np.array([0.4, -0.7])

    def pose(t):
        return arm.forward_kinematics(t, arm.deflection(t, 1.0), frame="link1_actual")

    J = total_jacobian(arm, theta, 1.0, frame="link1_actual")
    assert_close(J, fd_rows(pose, theta), atol=1e-8)
    # joint 2 does not move link 1's tip rigidly, only through the load it puts on link 1
    partial = arm.jacobian(theta, arm.deflection(theta, 1.0), frame="link1_actual")
    assert_close(partial[:, 1], np.zeros(6), atol=1e-15, what="rigid part")
    assert np.abs(J[:, 1]).max() > 1e-6


def test_bad_inputs(arm):
    with raises_exactly(sf.InvalidOptionError, "wrt must be 'theta' or 'deflection', got 'q'"):
        arm.jacobian([0.1, 0.2], wrt="q")
    with raises_exactly(
        sf.ShapeError,
        "theta must have shape (2,) [rad], one per joint of ('joint1', 'joint2'), got shape (3,)",
    ):
        arm.jacobian([0.1, 0.2, 0.3])
    frames = ", ".join(arm.frame_names)
    with raises_exactly(sf.UnknownNameError, f"unknown frame 'nope'; frames are: {frames}"):
        arm.jacobian([0.1, 0.2], frame="nope")
    with raises_exactly(sf.ParameterError, "payload must be >= 0 kg, got -1.0"):
        arm.total_jacobian([0.1, 0.2], payload=-1.0)
    bare = sf.FlexibleArm.from_urdf(REFERENCE_URDF)
    with raises_exactly(
        sf.InvalidOptionError, "no deflection model attached: call arm.set_deflection_model(...)"
    ):
        bare.total_jacobian([0.1, 0.2], payload=1.0)


def test_public_unchecked_terms_equal_the_checked_calls(arms):
    """jacobian_data, exact_terms and linearized_terms: the names ik.py builds on."""
    from semiflex_pin.kinematics import jacobians

    for name, arm in arms.items():
        kin = jacobians.jacobian_data(arm)
        assert jacobians.jacobian_data(arm) is kin  # one per arm
        assert kin.theta_v.shape == (len(arm.joint_names),)
        assert kin.defl_v.shape == (int(np.prod(arm.deflection_shape)),)
        theta, eps = _sample(arm, seed=7)
        fid = arm.frame_id(arm.tip_frame)
        p, R, Jt, Je = jacobians.exact_terms(arm, kin, theta, eps, fid)
        T = arm.forward_kinematics(theta, eps)
        assert_close(p, T[:3, 3], atol=1e-15, what=name)
        assert_close(R, T[:3, :3], atol=1e-15, what=name)
        Jt_ref, Je_ref = frame_jacobians(arm, theta, eps)
        assert np.array_equal(Jt, Jt_ref) and np.array_equal(Je.reshape(Je_ref.shape), Je_ref)
        T_lin, dth, dde = jacobians.linearized_terms(arm, kin, theta, eps, fid)
        ref = linearized_pose_derivatives(arm, theta, eps)
        assert np.array_equal(T_lin, ref[0]) and np.array_equal(dth, ref[1])
        assert np.array_equal(dde.reshape(ref[2].shape), ref[2])


def _bare():
    return sf.FlexibleArm.from_urdf(REFERENCE_URDF)


@pytest.mark.parametrize(
    ("call", "exc"),
    [
        (lambda a: total_jacobian(_bare(), [0.1, 0.2], 1.0), sf.InvalidOptionError),
        (lambda a: total_jacobian(a, [0.1, 0.2], -1.0), sf.ParameterError),
        (lambda a: total_jacobian(a, [0.1, 0.2], "heavy"), sf.ShapeError),
        (lambda a: total_jacobian(a, [0.1, 0.2], float("nan")), sf.NonFiniteError),
        (lambda a: total_jacobian(a, [0.1], 1.0), sf.ShapeError),
        (lambda a: total_jacobian(a, [0.1, 0.2], 1.0, frame="nope"), sf.UnknownNameError),
        (lambda a: frame_jacobians(a, [0.1, float("inf")]), sf.NonFiniteError),
        (lambda a: frame_jacobians(a, [0.1, 0.2], np.zeros((2, 6))), sf.ShapeError),
        (lambda a: frame_jacobians(a, [0.1, 0.2], frame="nope"), sf.UnknownNameError),
        (lambda a: linearized_pose_derivatives(a, [0.1, 0.2, 0.3]), sf.ShapeError),
        (lambda a: linearized_pose_derivatives(a, [0.1, 0.2], frame="x"), sf.UnknownNameError),
    ],
)
def test_every_raised_error_is_documented(arm, call, exc):
    """The Raises section of each function names the class it raises (total_jacobian said
    ParameterError for a missing deflection model, which raises InvalidOptionError)."""
    import inspect

    with pytest.raises(exc) as info:
        call(arm)
    assert type(info.value) is exc
    func = call.__code__.co_names[0]
    doc = inspect.getdoc(getattr(sf.kinematics.jacobians, func))
    assert f"\n{exc.__name__}:" in "\n" + doc.split("Raises:")[1].replace("\n    ", "\n")


@pytest.mark.parametrize("name", ["planar", "spatial", "ur5"])
@pytest.mark.parametrize("nonlinear", [False, True], ids=["linear", "nonlinear"])
@pytest.mark.parametrize("linearized", [False, True])
def test_total_jacobian_with_compliant_joints_a_wrench_and_a_payload_body(
    name, nonlinear, linearized
):
    # dΔθ/dθ and dε/dθ under a wrench and a payload with a centre of mass off the tip,
    # against central differences of the pose the arm gives (FK at θ + Δθ with ε)
    if name == "ur5":
        arm = ur5_arm()
        sections, material, tool = sf.TubeSection(0.08, 0.004), sf.Material.aluminium(), "tool0"
    else:
        arm = sf.load_reference_arm(dofs=name)
        beam = arm.deflection_model
        sections, material, tool = beam.sections, beam.materials, "tip"
    n = len(arm.joint_names)
    stiffness = dict(zip(arm.joint_names, 2e4 * (1.0 + np.arange(n))))
    arm.set_deflection_model(
        sf.BeamModel(
            arm, sections, material, nonlinear=nonlinear, segments=4, joint_stiffness=stiffness
        )
    )
    payload = sf.Payload(1.5, com=(0.03, 0.02, 0.05), inertia=np.diag([0.01, 0.02, 0.02]))
    force = (20.0, -50.0, 0.0) if name == "planar" else (20.0, -50.0, 15.0)
    torque = (0.0, 0.0, 2.0) if name == "planar" else (1.0, -2.0, 2.0)
    loads = [sf.Wrench(tool, force, torque, expressed="local")]
    theta, _ = _sample(arm, seed=11)

    def pose(t):
        return arm.forward_kinematics(
            t,
            arm.deflection(t, payload, loads),
            linearized=linearized,
            joint_deflection=arm.joint_deflection(t, payload, loads),
        )

    J = arm.total_jacobian(theta, payload, linearized=linearized, loads=loads)
    assert_close(J, fd_rows(pose, theta), atol=1e-8, what="total Jacobian")
    # the joints' give is in it: it is not the Jacobian of the bent links on rigid joints
    bent = arm.deflection(theta, payload, loads)
    rigid_joints = arm.jacobian(theta, bent, linearized=linearized)
    assert np.abs(J - rigid_joints).max() > 1e-5
