"""Tests of semiflex_pin.dynamics.export: the dynamic model as a plain Pinocchio model.

The references are computed here with Pinocchio's own algorithms on the exported model
(ABA on the model with the joints locked by ``buildReducedModel``, one implicit midpoint
step solved by scipy), finite differences of the springs' energy, the URDF's masses, and
the arm's own exact kinematics.
"""

from __future__ import annotations

import pickle

import numpy as np
import pinocchio as pin
import pytest
from helpers import REFERENCE_URDF, assert_close, numerical_jacobian, raises_exactly
from vibration_cases import THETA_REF

import semiflex_pin as sf
from semiflex_pin.dynamics import DynamicsModel, dynamics_model, simulate


@pytest.fixture(scope="module")
def reference() -> sf.FlexibleArm:
    """A private reference arm with the rig's beam model."""
    return sf.load_reference_arm()


def held_acceleration(dm: DynamicsModel, theta: np.ndarray):
    """x ↦ ẍ of the motors held at θ: ABA on the model with the rigid joints locked.

    ``pin.buildReducedModel`` locks the rigid joints at θ; what is left are the
    coordinates x (the compliant joints' link side and the virtual joints), in the model's
    joint order, mapped to x's by name here. The motors are at rest (θ̇_m = 0).
    """
    model = dm.model
    q_ref = dm.configuration(theta)
    rigid = [i for i in range(len(dm.joint_names)) if i not in dm.compliant]
    locked = [model.getJointId(dm.joint_names[i]) for i in rigid]
    reduced = pin.buildReducedModel(model, locked, q_ref)
    names = tuple(reduced.names)[1:]
    assert sorted(names) == sorted(dm.coordinates)
    assert reduced.nq == reduced.nv == len(names)  # one q and one v per coordinate
    order = np.array([dm.coordinates.index(name) for name in names])
    data = reduced.createData()
    still = np.zeros(len(dm.joint_names))

    def acceleration(x: np.ndarray, xd: np.ndarray) -> np.ndarray:
        q = dm.configuration(theta, x)
        v = np.zeros(model.nv)
        v[dm.x_v] = xd
        tau = dm.generalized_force(q, v, motor=theta, motor_velocity=still)[dm.x_v]
        out = np.empty_like(x)
        out[order] = pin.aba(reduced, data, q[dm.x_q][order], xd[order], tau[order])
        return out

    return acceleration


def midpoint_step(acceleration, z0: np.ndarray, zd0: np.ndarray, dt: float):
    """One implicit midpoint step: U = dt·z̈((z0 + z1)/2, (ż0 + ż1)/2), by Newton's method.

    The Newton matrix is a finite-difference Jacobian of the residual; the iteration stops
    when the residual is at rounding level.
    """

    def residual(U: np.ndarray) -> np.ndarray:
        zm = z0 + 0.5 * dt * zd0 + 0.25 * dt * U
        vm = zd0 + 0.5 * U
        return U - dt * acceleration(zm, vm)

    U = dt * acceleration(z0, zd0)
    for _ in range(20):
        r = residual(U)
        if np.abs(r).max() <= 1e-14 * np.abs(U).max():
            break
        U = U - np.linalg.solve(numerical_jacobian(residual, U, eps=1e-8), r)
    else:
        raise AssertionError(f"Newton did not converge: residual {np.abs(r).max():.3e}")
    return z0 + dt * zd0 + 0.5 * dt * U, zd0 + U


@pytest.mark.parametrize("damping_ratio", [0.0, 0.05])
def test_aba_with_the_springs_makes_the_same_step_as_simulate(reference, damping_ratio):
    # the joints held at θ, released from the undeformed arm (z = ż = 0) under 3 kg: one
    # step of simulate against one implicit midpoint step of Pinocchio's ABA on the
    # exported model (joints locked), the springs and dampers as τ
    dt = 2e-4
    dm = reference.dynamics_model(
        segments=4, payload=3.0, damping_ratio=damping_ratio, theta=THETA_REF
    )
    sim = simulate(
        reference,
        THETA_REF,
        dt,
        payload=3.0,
        damping_ratio=damping_ratio,
        segments=4,
        dt=dt,
        tolerance=1e-12,
    )
    assert sim.time.size == 2
    d = len(dm.coordinates)
    z1, zd1 = midpoint_step(held_acceleration(dm, THETA_REF), np.zeros(d), np.zeros(d), dt)
    assert np.abs(zd1).max() > 1e-4  # it moves: released under its weight
    assert_close(sim.z_dot[1], zd1, atol=1e-12 * np.abs(zd1).max(), what="velocity")
    assert_close(sim.z[1], z1, atol=1e-12 * np.abs(z1).max(), what="position")


@pytest.mark.parametrize("damping_ratio", [0.0, 0.05])
def test_aba_with_the_joint_springs_makes_the_same_step_as_simulate(compliant, damping_ratio):
    # the compliant joint 2 is a coordinate of simulate (its link side at θ + Δθ, the
    # spring to the motor held at θ): one step of simulate against one implicit midpoint
    # step of ABA on the exported model with the rigid joint 1 locked, the segments' and
    # the joint's springs and the dampers (on ẋ = (Δθ̇, ż)) as τ
    dt = 2e-4
    dm = compliant.dynamics_model(payload=3.0, damping_ratio=damping_ratio, theta=THETA_REF)
    assert dm.coordinates[0] == "joint2" and dm.x_v[0] == dm.theta_v[1]
    assert_close(dm.x_v[1:], dm.z_v, atol=0)
    sim = simulate(
        compliant, THETA_REF, dt, payload=3.0, damping_ratio=damping_ratio, dt=dt, tolerance=1e-12
    )
    d = len(dm.coordinates)
    x1, xd1 = midpoint_step(held_acceleration(dm, THETA_REF), np.zeros(d), np.zeros(d), dt)
    assert abs(xd1[0]) > 1e-4  # joint 2 gives under the weight
    scale = np.abs(xd1).max()
    assert_close(sim.joint_deflection_dot[1], [0.0, xd1[0]], atol=1e-12 * scale, what="dΔθ/dt")
    assert_close(sim.z_dot[1], xd1[1:], atol=1e-12 * scale, what="velocity")
    assert_close(sim.joint_deflection[1], [0.0, x1[0]], atol=1e-12 * np.abs(x1).max())
    assert_close(sim.z[1], x1[1:], atol=1e-12 * np.abs(x1).max(), what="position")


def test_the_model_holds_the_urdf_masses_and_the_payload(reference):
    dm = reference.dynamics_model(segments=4, payload=3.0)
    urdf_mass = sum(
        float(link.inertial.mass)
        for link in reference.extended.urdf.robot.links
        if link.inertial is not None and link.inertial.mass
    )
    total = sum(dm.model.inertias[j].mass for j in range(dm.model.njoints))  # the base plate on 0
    assert total == pytest.approx(urdf_mass + 3.0, rel=1e-12)
    assert dm.payload == 3.0
    assert_close(dm.model.gravity.linear, reference.model.gravity.linear, atol=0)


def test_the_model_is_well_posed_where_arm_model_is_not(reference):
    dm = reference.dynamics_model(segments=4, payload=3.0)
    q = dm.configuration(THETA_REF)
    v = np.zeros(dm.model.nv)
    data = dm.model.createData()
    M = pin.crba(dm.model, data, q)
    M = np.triu(M) + np.triu(M, 1).T
    assert np.linalg.eigvalsh(M).min() > 0
    a = pin.aba(dm.model, data, q, v, dm.generalized_force(q, v))
    assert np.isfinite(a).all()
    # the joints free (no torque) too: ABA = M⁻¹·(τ − h)
    h = pin.nonLinearEffects(dm.model, data, q, v)
    assert_close(a, np.linalg.solve(M, dm.generalized_force(q, v) - h), atol=1e-9 * np.abs(a).max())
    rigid = reference.model
    q_arm = reference.configuration(THETA_REF)
    a_arm = pin.aba(rigid, rigid.createData(), q_arm, np.zeros(rigid.nv), np.zeros(rigid.nv))
    assert not np.isfinite(a_arm).all()  # what the export is for


def test_the_indices_name_the_joints_and_coordinates(reference):
    dm = reference.dynamics_model(segments=3)
    model = dm.model
    for name, iq, iv in zip(dm.joint_names, dm.theta_q, dm.theta_v, strict=True):
        joint = model.joints[model.getJointId(name)]
        assert (joint.idx_q, joint.idx_v) == (iq, iv)
    for name, iq, iv in zip(dm.coordinates, dm.z_q, dm.z_v, strict=True):
        joint = model.joints[model.getJointId(name)]
        assert (joint.idx_q, joint.idx_v) == (iq, iv)
    assert len(dm.coordinates) == 2 * 3 * 3
    assert dm.coordinates[:3] == ("link1_seg1_dx", "link1_seg1_dy", "link1_seg1_dphi")
    assert sorted([*dm.theta_v, *dm.z_v]) == list(range(model.nv))
    theta = np.array([0.3, -0.2])
    z = np.linspace(-1e-3, 1e-3, len(dm.coordinates))
    q = dm.configuration(theta, z)
    assert_close(q[dm.theta_q], theta, atol=0)
    assert_close(q[dm.z_q], z, atol=0)


@pytest.mark.parametrize("dofs", ["planar", "spatial"])
def test_the_spring_force_is_minus_the_gradient_of_the_spring_energy(dofs):
    arm = sf.load_reference_arm(dofs=dofs)
    dm = arm.dynamics_model(segments=2)
    d = len(dm.coordinates)
    z = np.random.default_rng(7).uniform(-0.02, 0.02, d)
    q = dm.configuration(THETA_REF, z)

    def energy(zz):
        return dm.spring_energy(dm.configuration(THETA_REF, zz))

    tau = dm.generalized_force(q, np.zeros(dm.model.nv))
    grad = numerical_jacobian(energy, z, eps=1e-7)
    assert_close(tau[dm.z_v], -grad, atol=1e-7 * np.abs(grad).max())
    assert_close(tau[dm.theta_v], np.zeros(2), atol=0)

    # its derivative, the springs' stiffness an optimal-control solver needs
    def force(zz):
        return dm.generalized_force(dm.configuration(THETA_REF, zz), np.zeros(dm.model.nv))

    K = dm.spring_stiffness(q)
    dforce = numerical_jacobian(force, z, eps=1e-7)[dm.z_v]
    assert_close(-K, dforce, atol=1e-6 * np.abs(K).max())
    assert_close(K, K.T, atol=1e-9 * np.abs(K).max())
    if dofs == "planar":
        assert_close(dm.stiffness @ z, grad, atol=1e-7 * np.abs(grad).max())
        assert_close(K, dm.stiffness, atol=0)
    else:
        assert dm.stiffness is None


def test_the_damping_force_is_minus_d_times_the_velocity(reference):
    dm = reference.dynamics_model(segments=2, damping_ratio=0.02, theta=THETA_REF)
    undamped = reference.dynamics_model(segments=2)
    q = dm.configuration(THETA_REF, np.full(len(dm.coordinates), 1e-4))
    v = np.random.default_rng(3).normal(size=dm.model.nv)
    diff = dm.generalized_force(q, v) - undamped.generalized_force(q, v)
    assert_close(diff[dm.z_v], -dm.damping @ v[dm.z_v], atol=1e-12 * np.abs(diff).max())
    assert dm.damping_ratio == 0.02 and undamped.damping is None
    assert_close(dm.damping, dm.damping.T, atol=1e-12 * np.abs(dm.damping).max())


def test_the_deflection_rows_give_the_tip_of_the_segmented_model(reference):
    dm = reference.dynamics_model(segments=4)
    z = np.random.default_rng(5).uniform(-2e-3, 2e-3, len(dm.coordinates))
    q = dm.configuration(THETA_REF, z)
    data = dm.model.createData()
    pin.framesForwardKinematics(dm.model, data, q)
    tip_world = data.oMf[dm.model.getFrameId(reference.tip_frame)]
    tip = reference.layout.base_inverse * tip_world  # the arm's poses are in O0
    eps = dm.deflection(q)
    assert eps.shape == reference.deflection_shape
    assert_close(reference.forward_kinematics(THETA_REF, eps), tip.homogeneous, atol=1e-14)


def test_the_model_is_a_copy_and_pickles(reference):
    dm = reference.dynamics_model(segments=2, payload=1.0)
    again = reference.dynamics_model(segments=2, payload=0.0)
    assert dm.model is not again.model
    masses = [dm.model.inertias[j].mass for j in range(dm.model.njoints)]
    assert sum(masses) == pytest.approx(
        sum(again.model.inertias[j].mass for j in range(again.model.njoints)) + 1.0
    )
    back = pickle.loads(pickle.dumps(dm))
    q = dm.configuration(THETA_REF, np.full(len(dm.coordinates), 1e-3))
    v = np.ones(dm.model.nv)
    assert_close(back.generalized_force(q, v), dm.generalized_force(q, v), atol=0)
    assert back.model.nv == dm.model.nv


def test_bad_options_are_refused(reference):
    with raises_exactly(
        sf.InvalidOptionError,
        "damping_ratio=0.02 needs theta, the joint angles [rad] whose modes set the damping",
    ):
        reference.dynamics_model(damping_ratio=0.02)
    with raises_exactly(
        sf.InvalidOptionError, "damping must be 'modal' or 'rayleigh', got 'viscous'"
    ):
        reference.dynamics_model(damping="viscous")
    with raises_exactly(
        sf.ParameterError, "damping_ratio must be a finite number >= 0 [-], got -0.1"
    ):
        dynamics_model(reference, damping_ratio=-0.1)
    bare = sf.FlexibleArm.from_urdf(REFERENCE_URDF, tip_frame="tip")
    with pytest.raises(sf.InvalidOptionError, match="no deflection model attached"):
        bare.dynamics_model()
    dm = reference.dynamics_model(segments=2)
    with raises_exactly(
        sf.ShapeError,
        "q must have shape (14,) (a configuration of the dynamics model), got shape (3,)",
    ):
        dm.generalized_force(np.zeros(3), np.zeros(14))
    with raises_exactly(
        sf.ShapeError, "v must have shape (14,) (a velocity of the dynamics model), got shape (2,)"
    ):
        dm.generalized_force(np.zeros(14), np.zeros(2))
    with raises_exactly(sf.ParameterError, "payload must be >= 0 kg, got -1.0"):
        reference.dynamics_model(segments=2, payload=-1.0)
    with raises_exactly(sf.ShapeError, "payload must be a mass [kg] or a Payload, got True"):
        reference.dynamics_model(segments=2, payload=True)


@pytest.fixture(scope="module")
def compliant() -> sf.FlexibleArm:
    """The reference arm with joint 2 compliant (800 N·m/rad), joint 1 rigid, 4 segments."""
    from semiflex_pin.paper.rig import ReferenceRig

    arm = sf.load_reference_arm()
    beam = ReferenceRig.from_json().beam_model(
        arm, nonlinear=True, segments=4, joint_stiffness={"joint2": 800.0}
    )
    arm.set_deflection_model(beam)
    return arm


def test_the_compliant_joints_springs_hold_the_beam_models_equilibrium(compliant):
    # the static equilibrium of the beam model (segmented statics, Newton in
    # deflection/nonlinear.py) against Pinocchio's RNEA on the exported model: with the
    # motors at θ and the link side of joint 2 at θ + Δθ, the springs (joint 2's and the
    # segments') hold gravity and the payload on every row but the rigid joint 1's,
    # whose motor torque is that row of RNEA; ABA then gives zero acceleration
    arm, payload = compliant, 3.0
    dm = arm.dynamics_model(payload=payload)
    assert dm.joint_stiffness is not None
    assert dm.joint_stiffness[1] == 800.0 and dm.joint_stiffness[0] == np.inf
    eq = arm.deflection_model.segmented.equilibrium(THETA_REF, payload)
    dtheta = arm.joint_deflection(THETA_REF, payload)
    assert dtheta[0] == 0.0 and abs(dtheta[1]) > 1e-3  # joint 2 gives by milliradians
    assert_close(dtheta, eq.joint_deflection, atol=0)
    x = np.r_[dtheta[1], eq.z.ravel()]  # the coordinates: Δθ of joint 2, then z
    assert dm.coordinates[0] == "joint2"
    q = dm.configuration(THETA_REF, x)  # the motors at θ, joint 2's link side at θ + Δθ
    assert_close(q[dm.theta_q], THETA_REF + dtheta, atol=0)
    assert_close(dm.state(q, motor=THETA_REF), x, atol=1e-15)
    zero = np.zeros(dm.model.nv)
    data = dm.model.createData()
    gravity = pin.rnea(dm.model, data, q, zero, zero)
    spring = dm.generalized_force(q, zero, motor=THETA_REF)
    j1, j2 = dm.theta_v
    assert_close(spring[j2], -800.0 * dtheta[1], atol=1e-12 * abs(spring[j2]))
    assert spring[j1] == 0.0
    rows = np.r_[j2, dm.z_v]
    assert_close(spring[rows], gravity[rows], atol=1e-13 * np.abs(gravity[rows]).max())
    tau = np.zeros(dm.model.nv)
    tau[j1] = gravity[j1]
    acc = pin.aba(dm.model, data, q, zero, tau + spring)
    assert np.abs(acc).max() < 1e-13 * np.abs(pin.aba(dm.model, data, q, zero, tau)).max()
    # the tip of the exported model there is the arm's loaded tip
    pin.framesForwardKinematics(dm.model, data, q)
    tip = (arm.layout.base_inverse * data.oMf[dm.model.getFrameId(arm.tip_frame)]).translation
    assert_close(tip, arm.tip_position(THETA_REF, payload), atol=1e-14)


def test_the_joint_spring_force_is_minus_the_gradient_of_its_energy(compliant):
    dm = compliant.dynamics_model()
    motor = np.array([0.1, -0.4])
    z = np.random.default_rng(11).uniform(-1e-3, 1e-3, len(dm.z_v))
    q0 = dm.configuration(motor, np.r_[0.0, z])

    def energy(theta):  # the joints' angles in q moved, the motors and z kept
        q = q0.copy()
        q[dm.theta_q] = theta
        return dm.spring_energy(q, motor=motor)

    theta = np.array([0.12, -0.37])
    q = q0.copy()
    q[dm.theta_q] = theta
    tau = dm.generalized_force(q, np.zeros(dm.model.nv), motor=motor)
    grad = numerical_jacobian(energy, theta, eps=1e-6)
    assert_close(tau[dm.theta_v], -grad, atol=1e-8 * np.abs(grad).max())
    assert tau[dm.theta_v[0]] == 0.0  # the rigid joint 1: its motor's torque is τ
    assert_close(tau[dm.theta_v[1]], -800.0 * 0.03, atol=1e-12)
    assert energy(theta) == pytest.approx(
        dm.spring_energy(q, motor=theta) + 0.5 * 800.0 * 0.03**2, rel=1e-12
    )
    # on all of x = (Δθ of joint 2, z): τ_spring = −∂U/∂x, ∂²U/∂x² its derivative
    x = dm.state(q, motor=motor)
    assert_close(x, np.r_[0.03, z], atol=1e-15)

    def energy_x(xx):
        return dm.spring_energy(dm.configuration(motor, xx), motor=motor)

    grad_x = numerical_jacobian(energy_x, x, eps=1e-7)
    assert_close(tau[dm.x_v], -grad_x, atol=1e-7 * np.abs(grad_x).max())
    K = dm.spring_stiffness(q)
    assert K[0, 0] == 800.0 and not K[0, 1:].any()
    assert_close(K, dm.stiffness, atol=0)  # planar: constant
    with raises_exactly(
        sf.InvalidOptionError,
        "joints ['joint2'] are compliant: give motor=, the motors' angles (n,) [rad, m], "
        "one per joint of ('joint1', 'joint2')",
    ):
        dm.generalized_force(q, np.zeros(dm.model.nv))
    with pytest.raises(sf.ShapeError, match="^motor"):
        dm.spring_energy(q, motor=[0.1])


def test_a_compliant_joints_damping_acts_on_its_rate_to_the_motor(compliant):
    dm = compliant.dynamics_model(damping_ratio=0.02, theta=THETA_REF)
    undamped = compliant.dynamics_model()
    assert dm.damping.shape == (len(dm.coordinates),) * 2
    q = dm.configuration(THETA_REF, np.full(len(dm.coordinates), 1e-4))
    v = np.random.default_rng(3).normal(size=dm.model.nv)
    rates = np.array([0.3, -0.7])
    diff = dm.generalized_force(
        q, v, motor=THETA_REF, motor_velocity=rates
    ) - undamped.generalized_force(q, v, motor=THETA_REF)
    xd = v[dm.x_v] - np.r_[rates[1], np.zeros(len(dm.z_v))]
    assert_close(diff[dm.x_v], -dm.damping @ xd, atol=1e-12 * np.abs(diff).max())
    assert diff[dm.theta_v[0]] == 0.0
    with raises_exactly(
        sf.InvalidOptionError,
        "joints ['joint2'] are compliant and damped: give motor_velocity=, the motors' rates "
        "(n,) [rad/s, m/s], one per joint of ('joint1', 'joint2') (zeros for held motors)",
    ):
        dm.generalized_force(q, v, motor=THETA_REF)


def test_a_continuous_joints_spring_stretch_is_wrapped():
    # a continuous joint is (cos, sin) in q: the stretch to the motor is the angle between
    # them in (-π, π], whatever turn the motor's angle is given in
    from semiflex_pin.paper.rig import ReferenceRig

    xml = REFERENCE_URDF.read_text().replace(
        'name="joint2" type="revolute"', 'name="joint2" type="continuous"'
    )
    arm = sf.FlexibleArm.from_urdf(xml, tip_frame="tip")
    beam = ReferenceRig.from_json().beam_model(arm, joint_stiffness={"joint2": 800.0})
    arm.set_deflection_model(beam)
    dm = arm.dynamics_model(segments=2)
    iq = dm.theta_q[1]
    q = dm.configuration([0.3, 3.1])
    assert_close(q[iq : iq + 2], [np.cos(3.1), np.sin(3.1)], atol=0)
    zero = np.zeros(dm.model.nv)
    for motor, stretch in ((3.1 - 2 * np.pi + 0.01, -0.01), (-3.1, 6.2 - 2 * np.pi)):
        tau = dm.generalized_force(q, zero, motor=[0.3, motor])[dm.theta_v]
        assert_close(tau, [0.0, -800.0 * stretch], atol=1e-9)
        energy = dm.spring_energy(q, motor=[0.3, motor]) - dm.spring_energy(q, motor=[0.3, 3.1])
        assert energy == pytest.approx(400.0 * stretch**2, rel=1e-9)


def test_a_payload_body_sits_at_its_centre_of_mass_with_its_inertia():
    # sf.Payload: its mass at its centre of mass in the tip frame, with its inertia; the
    # model's centre of mass and kinetic energy against the point mass and the body
    # placed by hand (the tip frame's pose from Pinocchio's frame placement); a spatial
    # arm, which takes a centre of mass off the arm's plane
    reference = sf.load_reference_arm(dofs="spatial")
    com, inertia = np.array([0.02, -0.01, 0.005]), np.diag([2e-3, 3e-3, 4e-3])
    body = sf.Payload(3.0, com=tuple(com), inertia=inertia)
    point = reference.dynamics_model(segments=2, payload=3.0)
    dm = reference.dynamics_model(segments=2, payload=body)
    assert dm.payload is body and point.payload == 3.0
    z = np.random.default_rng(2).uniform(-1e-3, 1e-3, len(dm.coordinates))
    q = dm.configuration(THETA_REF, z)
    d0, d1 = point.model.createData(), dm.model.createData()
    c0, c1 = pin.centerOfMass(point.model, d0, q), pin.centerOfMass(dm.model, d1, q)
    pin.framesForwardKinematics(dm.model, d1, q)
    tip = d1.oMf[dm.model.getFrameId(reference.tip_frame)]
    total = sum(dm.model.inertias[j].mass for j in range(1, dm.model.njoints))
    assert_close(c1 - c0, 3.0 * tip.rotation @ com / total, atol=1e-15)
    # the body's rotation about its centre of mass adds ½·ωᵀ·I·ω to the kinetic energy
    v = np.zeros(dm.model.nv)
    v[dm.theta_v] = [0.0, 1.5]
    J = pin.computeFrameJacobian(dm.model, d1, q, dm.model.getFrameId(reference.tip_frame))
    omega = J[3:] @ v  # in the tip frame
    vel = J[:3] @ v + np.cross(omega, com)  # the centre of mass's velocity, tip axes
    T0 = pin.computeKineticEnergy(point.model, d0, q, v)
    T1 = pin.computeKineticEnergy(dm.model, d1, q, v)
    extra = 0.5 * 3.0 * (vel @ vel - (J[:3] @ v) @ (J[:3] @ v)) + 0.5 * omega @ inertia @ omega
    assert T1 - T0 == pytest.approx(extra, rel=1e-12)
