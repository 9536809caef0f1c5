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
    arm, theta_ref, theta = ARMS["ur5"]
    beam = arm.deflection_model
    ur5 = ur5_arm()
    ur5.set_deflection_model(sf.RelativeDeflection(beam, theta_ref, payload_ref=0.0))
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
