"""Tests of semiflex_pin.deflection.relative: the URDF's geometry as the loaded shape."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from helpers import assert_close, numerical_jacobian, raises_exactly, ur5_arm

import semiflex_pin as sf
from semiflex_pin.paper.rig import ReferenceRig

UR5_REF = np.radians([0.0, -90.0, 0.0, -90.0, 0.0, 0.0])  # upper arm and forearm up
UR5_THETA = np.radians([10.0, -60.0, 80.0, -20.0, 30.0, 0.0])
REF_THETA = np.radians([0.0, 0.0])  # the reference arm stretched out: the most sag


def _arms():
    ref = sf.load_reference_arm()
    spatial = sf.load_reference_arm("spatial")
    spatial.set_deflection_model(ReferenceRig.from_json().beam_model(spatial))
    return {
        "reference": (ref, REF_THETA, np.radians([35.0, -50.0])),
        "spatial": (spatial, REF_THETA, np.radians([35.0, -50.0])),
        "ur5": (ur5_arm(beam=True), UR5_REF, UR5_THETA),
    }


ARMS = _arms()


def block(row: np.ndarray) -> pin.SE3:
    """The transform of one deflection block, Trans(d)·Rz(dphi)·Ry(dbeta)·Rx(dpsi)."""
    if row.size == 3:
        return pin.SE3(pin.rpy.rpyToMatrix(0.0, 0.0, row[2]), np.array([row[0], row[1], 0.0]))
    return pin.SE3(pin.rpy.rpyToMatrix(row[3], row[4], row[5]), row[:3].copy())


def stress_free_tip(arm, reference, theta, eps):
    """The tip pose in O0 of the arm whose links are the URDF's with the sag ε_ref taken out.

    Each flexible link's block sits at the placement of its first virtual joint; the
    stress-free link is that placement times T(ε_ref)⁻¹, and it bends by the absolute ε.
    """
    model = pin.Model(arm.model)
    for info, row in zip(arm.extended.flexible, reference):
        jid = model.getJointId(info.joints[0])
        model.jointPlacements[jid] = model.jointPlacements[jid] * block(row).inverse()
    data = model.createData()
    pin.framesForwardKinematics(model, data, arm.configuration(theta, eps))
    base = data.oMf[model.getFrameId(arm.base_frame)]
    return (base.inverse() * data.oMf[model.getFrameId(arm.tip_frame)]).homogeneous


@pytest.mark.parametrize("case", list(ARMS))
def test_at_the_reference_the_tip_is_where_the_urdf_puts_it(case):
    arm, theta_ref, _ = ARMS[case]
    beam = arm.deflection_model
    rel = sf.RelativeDeflection(beam, theta_ref, payload_ref=1.5)
    assert np.abs(beam(theta_ref, 1.5)).max() > 1e-5  # the URDF holds a real sag
    eps = rel(theta_ref, 1.5)
    assert_close(eps, np.zeros(arm.deflection_shape), atol=1e-15)
    assert_close(arm.forward_kinematics(theta_ref, eps), arm.forward_kinematics(theta_ref), 1e-15)


@pytest.mark.parametrize("case", list(ARMS))
def test_the_rows_are_those_of_the_stress_free_links_bent(case):
    arm, theta_ref, theta = ARMS[case]
    beam = arm.deflection_model
    rel = sf.RelativeDeflection(beam, theta_ref, payload_ref=1.5)
    eps = beam(theta, 3.0)
    expected = stress_free_tip(arm, rel.reference, theta, eps)
    assert_close(arm.forward_kinematics(theta, rel(theta, 3.0)), expected, atol=2e-15)
    # and the sag counted twice without it: the URDF's geometry bent again by ε
    twice = np.linalg.norm(arm.forward_kinematics(theta, eps)[:3, 3] - expected[:3, 3])
    assert twice > 1e-5


def test_the_reference_and_its_inputs():
    arm, theta_ref, _ = ARMS["reference"]
    beam = arm.deflection_model
    rel = sf.RelativeDeflection(beam, theta_ref.tolist(), payload_ref=2.0)
    assert_close(rel.reference, beam(theta_ref, 2.0), atol=0)
    assert rel.theta_ref.tolist() == theta_ref.tolist() and rel.payload_ref == 2.0
    assert rel.arm is arm and rel.model is beam
    assert not rel.reference.flags.writeable and not rel.theta_ref.flags.writeable
    assert repr(rel) == f"RelativeDeflection({beam!r}, theta_ref=[0, 0], payload_ref=2.0)"
    assert_close(rel.joint_reference, np.zeros(2), atol=0)  # rigid joints
    assert_close(rel.joint_deflection(np.radians([30.0, 20.0]), 1.0), np.zeros(2), atol=0)
    assert rel.joint_stiffness is None


@pytest.mark.parametrize("case", list(ARMS))
def test_batch_and_jacobian(case):
    arm, theta_ref, theta = ARMS[case]
    rel = sf.RelativeDeflection(arm.deflection_model, theta_ref, payload_ref=1.0)
    rng = np.random.default_rng(3)
    thetas = theta + rng.uniform(-0.5, 0.5, (5, theta.size))
    payloads = rng.uniform(0.0, 3.0, 5)
    single = np.stack([rel(t, p) for t, p in zip(thetas, payloads)])
    assert_close(rel.batch(thetas, payloads), single, atol=1e-16)
    J = rel.jacobian(theta, 2.0)
    assert_close(J, numerical_jacobian(lambda t: rel(t, 2.0), theta), atol=1e-10, rtol=1e-6)
    assert np.abs(J).max() > 1e-6


def test_ik_with_the_reference_shape_reaches_the_target():
    _, theta_ref, theta = ARMS["ur5"]
    ur5 = ur5_arm(beam=True)  # a model built for another arm object would be refused
    ur5.set_deflection_model(
        sf.RelativeDeflection(ur5.deflection_model, theta_ref, payload_ref=0.0)
    )
    target = ur5.tip_position(theta, 2.0)
    res = ur5.solve_ik(target, payload=2.0, theta0=theta + 0.1)
    eps = ur5.deflection_model.model(res.theta, 2.0)
    tip = stress_free_tip(ur5, ur5.deflection_model.reference, res.theta, eps)[:3, 3]
    assert np.linalg.norm(tip - target) <= 1e-10


def test_bad_models():
    arm, theta_ref, _ = ARMS["reference"]
    with raises_exactly(
        sf.ParameterError,
        "model must be a deflection model built for an arm (e.g. sf.BeamModel), got 3",
    ):
        sf.RelativeDeflection(3, theta_ref)
    free = sf.CallableDeflection(lambda t, p: np.zeros((2, 3)))
    with raises_exactly(
        sf.ParameterError,
        f"model must be a deflection model built for an arm (e.g. sf.BeamModel), got {free!r}",
    ):
        sf.RelativeDeflection(free, theta_ref)
    rel = sf.RelativeDeflection(arm.deflection_model, theta_ref)
    with raises_exactly(
        sf.ParameterError,
        f"model is already relative to a reference: {rel!r}; wrap its .model",
    ):
        sf.RelativeDeflection(rel, theta_ref)
    with pytest.raises(sf.ShapeError) as exc:
        arm.check_theta([0.0])
    with raises_exactly(sf.ShapeError, str(exc.value)):
        sf.RelativeDeflection(arm.deflection_model, [0.0])


def stress_free_joints_tip(arm, reference, joint_reference, theta, eps, dtheta):
    """:func:`stress_free_tip` with the joints too: the URDF's joint j at q is the real joint
    at q + Δθ_ref[j] (the calibration read the joints' give as an offset), so the real arm's
    placement of joint j is the URDF's times the joint's own motion by −Δθ_ref[j]; the real
    link sides sit at θ + Δθ(θ) and the links bend by the absolute ε."""
    model = pin.Model(arm.model)
    for info, row in zip(arm.extended.flexible, reference):
        jid = model.getJointId(info.joints[0])
        model.jointPlacements[jid] = model.jointPlacements[jid] * block(row).inverse()
    for name, offset in zip(arm.joint_names, joint_reference):
        jid = model.getJointId(name)
        joint = model.joints[jid]
        motion, q = joint.createData(), np.zeros(model.nq)
        q[joint.idx_q] = -offset  # calc reads the joint's own entry of a full configuration
        joint.calc(motion, q)
        model.jointPlacements[jid] = model.jointPlacements[jid] * motion.M
    data = model.createData()
    pin.framesForwardKinematics(model, data, arm.configuration(np.asarray(theta) + dtheta, eps))
    base = data.oMf[model.getFrameId(arm.base_frame)]
    return (base.inverse() * data.oMf[model.getFrameId(arm.tip_frame)]).homogeneous


@pytest.mark.parametrize("case", ["reference", "ur5"])
@pytest.mark.parametrize("nonlinear", [False, True])
def test_compliant_joints_and_wrenches_relative_to_the_reference(case, nonlinear):
    """Joint springs and a tool force at the reference (a calibration pose with the tool
    pressing), the arm used through ``arm.set_deflection_model`` as any model."""
    arm, theta_ref, theta = ARMS[case]
    if case == "ur5":  # a calibration pose with the arm out: the joints carry torque
        theta_ref = np.radians([0.0, -45.0, 30.0, -60.0, 20.0, 0.0])
    bars = arm.deflection_model
    beam = sf.BeamModel(
        arm, bars.sections, bars.materials, nonlinear=nonlinear, joint_stiffness=2e4
    )
    frame = arm.tip_frame
    press = [sf.Wrench(frame, force=(0.0, 0.0, -20.0))]
    drill = [sf.Wrench(frame, force=(-30.0, 10.0, 0.0), expressed="local")]
    user = arm  # the module's arm: its model is swapped, and restored at the end
    rel = sf.RelativeDeflection(beam, theta_ref, payload_ref=1.0, loads_ref=press)
    assert np.abs(rel.joint_reference).max() > 1e-5 and rel.loads_ref == tuple(press)
    try:
        user.set_deflection_model(rel)
        # at the reference: the URDF's tip, exactly
        assert_close(
            user.deflection(theta_ref, 1.0, loads=press), np.zeros(arm.deflection_shape), atol=1e-15
        )
        assert_close(
            user.joint_deflection(theta_ref, 1.0, loads=press),
            np.zeros(len(arm.joint_names)),
            atol=0,
        )
        rigid = arm.forward_kinematics(theta_ref)[:3, 3]
        assert_close(user.tip_position(theta_ref, 1.0, loads=press), rigid, atol=2e-15)
        # elsewhere: the stress-free arm built here, bent and given by the absolute loads
        eps, dtheta = beam(theta, 2.5, drill), beam.joint_deflection(theta, 2.5, drill)
        expected = stress_free_joints_tip(
            arm, rel.reference, rel.joint_reference, theta, eps, dtheta
        )
        assert_close(user.tip_position(theta, 2.5, loads=drill), expected[:3, 3], atol=2e-15)
        assert_close(rel.joint_deflection(theta, 2.5, drill), dtheta - rel.joint_reference, atol=0)
        twice = arm.forward_kinematics(theta, eps, joint_deflection=dtheta)[:3, 3]
        assert np.linalg.norm(twice - expected[:3, 3]) > 1e-4  # the sag and give counted twice
        # the total Jacobian and the compensating IK take it as any model
        J = user.total_jacobian(theta, 2.5, loads=drill)
        Jn = numerical_jacobian(lambda t: user.tip_position(t, 2.5, loads=drill), theta)
        assert_close(J[:3], Jn, atol=1e-9, rtol=1e-6)
        target = user.tip_position(theta, 2.5, loads=drill)
        res = user.solve_ik(
            target[:2] if case == "reference" else target,
            payload=2.5,
            loads=drill,
            theta0=theta + 0.05,
        )
        eps = beam(res.theta, 2.5, drill)
        dtheta = beam.joint_deflection(res.theta, 2.5, drill)
        tip = stress_free_joints_tip(
            arm, rel.reference, rel.joint_reference, res.theta, eps, dtheta
        )
        assert np.linalg.norm(tip[:3, 3] - target) <= 1e-10
    finally:
        user.set_deflection_model(bars)


def test_a_planar_reference_shape_refuses_loads_out_of_the_plane():
    from helpers import OUT_OF_PLANE, THETA

    arm = sf.load_reference_arm()
    beam = arm.deflection_model
    for payload, loads, message in OUT_OF_PLANE.values():
        with pytest.raises(sf.OutOfPlaneError) as info:
            sf.RelativeDeflection(beam, THETA, payload, loads)
        assert str(info.value) == message
        relative = sf.RelativeDeflection(beam, np.zeros(2))
        with pytest.raises(sf.OutOfPlaneError) as info:
            relative(THETA, payload, loads)
        assert str(info.value) == message
