"""Modes and simulation under the loads of issue 17: payload bodies, wrenches, compliant joints.

The references are computed here, independently of the implementation: the frequency
equation of a cantilever carrying a rigid body at its tip (mass, rotary inertia and an
offset centre of mass, from the 4 x 4 determinant of its boundary conditions), the
closed-form mass matrix, gravity and its Hessian of a planar 2R arm of rigid links on
joint springs, Pinocchio's ABA on a model built here, and scipy's solve_ivp.
"""

from __future__ import annotations

import math
import re
import warnings

import numpy as np
import pinocchio as pin
import pytest
from helpers import assert_close, one_link_urdf, raises_exactly
from scipy.integrate import solve_ivp
from scipy.optimize import brentq, fsolve
from vibration_cases import BEAM_MASS, EI, STRIP, L, bending, cantilever, frequency_parameters

import semiflex_pin as sf
from semiflex_pin.dynamics import modes, simulate

G = 9.81


# ---------------------------------------------------------------------- the tip body
def tip_body_parameters(mu: float, j: float, c: float, count: int = 1) -> list[float]:
    """Roots λ = βL of the cantilever carrying a rigid body at its tip.

    W = a1·cos βx + a2·sin βx + a3·cosh βx + a4·sinh βx, clamped at x = 0; at x = L the
    body (mass M = μ·m, rotary inertia J_c = j·m·L² about its centre of mass, which sits
    c·L beyond the tip on the axis) gives EI·W''' = −M·ω²·(W + cL·W') and
    EI·W'' = ω²·((J_c + M·c²L²)·W' + M·cL·W), ω² = β⁴·EI/(m/L). In units m = L = EI = 1.
    """

    def det(lam: float) -> float:
        b, w2 = lam, lam**4
        cs, sn, ch, sh = math.cos(b), math.sin(b), math.cosh(b), math.sinh(b)
        W = np.array([cs, sn, ch, sh])
        W1 = b * np.array([-sn, cs, sh, ch])
        W2 = b**2 * np.array([-cs, -sn, ch, sh])
        W3 = b**3 * np.array([sn, -cs, sh, ch])
        rows = np.array(
            [
                [1.0, 0.0, 1.0, 0.0],
                [0.0, 1.0, 0.0, 1.0],
                W2 - w2 * ((j + mu * c * c) * W1 + mu * c * W),
                W3 + mu * w2 * (W + c * W1),
            ]
        )
        return float(np.linalg.det(rows)) / ch**2  # scaled: cosh grows fast

    grid = np.linspace(0.05, 4 * count + 4, 8000)
    values = [det(x) for x in grid]
    roots = [
        brentq(det, a, b, xtol=1e-14)
        for a, b, fa, fb in zip(grid[:-1], grid[1:], values[:-1], values[1:])
        if fa * fb < 0
    ]
    return roots[:count]


def test_the_tip_body_equation_reduces_to_the_tip_mass_one():
    # no rotary inertia, no offset: the classical equation of vibration_cases
    for mu in (0.0, 0.5, 2.0):
        assert tip_body_parameters(mu, 0.0, 0.0, 2) == pytest.approx(
            frequency_parameters(mu, 2), abs=1e-9
        )
    # a rotary inertia lowers the first frequency
    assert tip_body_parameters(1.0, 0.1, 0.0)[0] < tip_body_parameters(1.0, 0.0, 0.0)[0]


@pytest.mark.parametrize("offset", [0.0, 0.1], ids=["at_the_tip", "offset_com"])
def test_cantilever_with_a_tip_body_matches_the_frequency_equation(offset):
    # the one-link bar, horizontal, gravity off, with a payload body of its own mass and a
    # rotary inertia about z (the bending axis) of 0.2·m·L²: it lowers the first
    # frequency by 15 % (23 % with the offset) from the point mass's; measured at k = 16:
    # −0.0038 % / −0.0032 %
    arm, _ = cantilever()
    M, Jc = BEAM_MASS, 0.2 * BEAM_MASS * L * L
    body = sf.Payload(M, com=(offset * L, 0.0, 0.0), inertia=np.diag([0.6 * Jc, 0.6 * Jc, Jc]))
    found = bending(arm.modes(np.zeros(1), body, count=6, segments=16), 1)[0]
    lam = tip_body_parameters(M / BEAM_MASS, Jc / (BEAM_MASS * L * L), offset)[0]
    expected = lam**2 / (2 * math.pi) * math.sqrt(EI / (BEAM_MASS * L**3))
    point = frequency_parameters(1.0, 1)[0] ** 2 / (2 * math.pi)
    assert expected < 0.93 * point * math.sqrt(EI / (BEAM_MASS * L**3))
    assert found == pytest.approx(expected, rel=5e-4)
    # a point Payload is the plain mass
    mass = arm.modes(np.zeros(1), M, count=2, segments=4).frequencies
    same = arm.modes(np.zeros(1), sf.Payload(M), count=2, segments=4).frequencies
    assert_close(same, mass, atol=0.0)
    assert STRIP.height < 0.01 * L  # the strip's own rotary inertia is negligible here


# ---------------------------------------------------------------------- rigid 2R on springs
A1, A2 = 0.5, 0.4
#: (mass [kg], centre of mass (x, y) in the link frame [m], izz about it [kg m^2]) per link
LINKS = ((2.0, (0.22, 0.01), 0.05), (1.2, (0.18, -0.02), 0.02))
K_JOINTS = (3.0e3, 1.5e3)
THETA = np.array([0.3, 0.5])
BODY = sf.Payload(1.0, com=(0.05, 0.01, 0.0), inertia=np.diag([3e-3, 2e-3, 4e-3]))
FORCE = np.array([15.0, -40.0, 0.0])  # a dead force at the tip, in the world frame [N]


def two_r_urdf() -> str:
    def link(name: str, m: float, c: tuple[float, float], izz: float) -> str:
        return (
            f'<link name="{name}"><inertial><origin xyz="{c[0]} {c[1]} 0" rpy="0 0 0"/>'
            f'<mass value="{m}"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" '
            f'izz="{izz}"/></inertial></link>'
        )

    joint = '<axis xyz="0 0 1"/><limit lower="-3.2" upper="3.2" effort="1" velocity="1"/>'
    return f"""<?xml version="1.0"?>
<robot name="two_r">
  <link name="base_link"/>
  <joint name="joint1" type="revolute"><parent link="base_link"/><child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>{joint}</joint>
  {link("link1", *LINKS[0])}
  <joint name="joint2" type="revolute"><parent link="link1"/><child link="link2"/>
    <origin xyz="{A1} 0 0" rpy="0 0 0"/>{joint}</joint>
  {link("link2", *LINKS[1])}
  <joint name="tip_joint" type="fixed"><parent link="link2"/><child link="tip"/>
    <origin xyz="{A2} 0 0" rpy="0 0 0"/></joint>
  <link name="tip"/>
</robot>"""


@pytest.fixture(scope="module")
def rigid_arm() -> sf.FlexibleArm:
    """The 2R arm of rigid links (no flexible link) on joint springs, gravity along −y."""
    arm = sf.FlexibleArm.from_urdf(two_r_urdf(), flexible_links=[], tip_frame="tip")
    arm.model.gravity = pin.Motion(np.array([0.0, -G, 0.0]), np.zeros(3))
    arm.set_deflection_model(
        sf.BeamModel(arm, joint_stiffness=dict(zip(arm.joint_names, K_JOINTS)))
    )
    return arm


def bodies() -> list[tuple[int, float, np.ndarray, float]]:
    """(link 1 or 2, mass, centre of mass in the link frame (x, y), izz) of every body."""
    out = [(i + 1, m, np.array(c), izz) for i, (m, c, izz) in enumerate(LINKS)]
    out.append((2, BODY.mass, np.array([A2 + BODY.com[0], BODY.com[1]]), BODY.inertia[2, 2]))
    return out


def closed_form(q: np.ndarray, force: np.ndarray, local: bool = False):
    """M(q), the static torque τ(q) = g − Jᵀ·F and its derivative ∂τ/∂q of the planar 2R.

    ``local``: F is in the tip frame's axes (a follower force, F_world = R(q1 + q2)·F).
    """

    def rot(a: float) -> np.ndarray:
        return np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])

    perp = np.array([[0.0, -1.0], [1.0, 0.0]])  # d rot(a)/da = perp @ rot(a)
    q1, q12 = q[0], q[0] + q[1]
    M = np.zeros((2, 2))
    tau = np.zeros(2)
    H = np.zeros((2, 2))
    elbow = rot(q1) @ np.array([A1, 0.0])
    g = np.array([0.0, -G])
    for link, m, c, izz in bodies():
        if link == 1:
            r = rot(q1) @ c
            J = np.column_stack([perp @ r, np.zeros(2)])
            dJ = [np.column_stack([-r, np.zeros(2)]), np.zeros((2, 2))]
            w = np.array([1.0, 0.0])
        else:
            r2 = rot(q12) @ c
            J = np.column_stack([perp @ (elbow + r2), perp @ r2])
            dJ = [np.column_stack([-(elbow + r2), -r2]), np.column_stack([-r2, -r2])]
            w = np.array([1.0, 1.0])
        M += m * J.T @ J + izz * np.outer(w, w)
        tau -= m * J.T @ g  # V = −m·gᵀ·p: τ = ∂V/∂q
        for a in range(2):
            H[:, a] -= m * dJ[a].T @ g
    tip = elbow + rot(q12) @ np.array([A2, 0.0])
    Jt = np.column_stack([perp @ tip, perp @ (tip - elbow)])
    dJt = [np.column_stack([-tip, -(tip - elbow)]), np.column_stack([-(tip - elbow)] * 2)]
    F = rot(q12) @ force[:2] if local else force[:2]
    tau -= Jt.T @ F
    for a in range(2):
        H[:, a] -= dJt[a].T @ F + (Jt.T @ perp @ F if local else 0.0)
    return M, tau, H


def test_rigid_arm_on_joint_springs_modes_match_the_closed_form(rigid_arm):
    k = np.array(K_JOINTS)
    for force in (np.zeros(3), FORCE):
        loads = [sf.Wrench("tip", force)] if force.any() else []
        # the equilibrium k·Δθ + τ(θ + Δθ) = 0 and the eigenproblem of M and diag(k) + ∂τ/∂q
        dtheta = fsolve(
            lambda x, f=force: k * x + closed_form(THETA + x, f)[1], np.zeros(2), xtol=1e-14
        )
        M, _, H = closed_form(THETA + dtheta, force)
        w2 = np.linalg.eigvals(np.linalg.solve(M, np.diag(k) + H)).real
        expected = np.sqrt(np.sort(w2)) / (2 * math.pi)
        found = rigid_arm.modes(THETA, BODY, count=2, loads=loads)
        assert found.coordinates == ("joint1", "joint2")
        assert_close(found.equilibrium.joint_deflection, dtheta, atol=1e-12)
        assert_close(found.frequencies, expected, rtol=1e-10, what=f"force {force}")
        # the linear statics solve it on the undeformed arm: Δθ = −τ(θ)/k
        statics = rigid_arm.joint_deflection(THETA, BODY, loads)
        assert_close(statics, -closed_form(THETA, force)[1] / k, atol=1e-14)
    assert abs(dtheta).max() > 5e-3  # the springs give visibly


def test_a_follower_force_gives_the_modes_of_the_unsymmetric_eigenproblem(rigid_arm):
    # a force turning with the tip frame: ∂τ/∂q is not symmetric (not conservative)
    k = np.array(K_JOINTS)
    force = np.array([-30.0, 50.0, 0.0])
    dtheta = fsolve(
        lambda x: k * x + closed_form(THETA + x, force, True)[1], np.zeros(2), xtol=1e-14
    )
    M, _, H = closed_form(THETA + dtheta, force, True)
    assert abs(H[0, 1] - H[1, 0]) > 1.0
    w2 = np.linalg.eigvals(np.linalg.solve(M, np.diag(k) + H))
    assert np.abs(w2.imag).max() == 0.0
    expected = np.sqrt(np.sort(w2.real)) / (2 * math.pi)
    found = rigid_arm.modes(
        THETA, BODY, count=2, loads=[sf.Wrench("tip", force, expressed="local")]
    )
    assert_close(found.equilibrium.joint_deflection, dtheta, atol=1e-12)
    assert_close(found.frequencies, expected, rtol=1e-10)
    dead = rigid_arm.modes(THETA, BODY, count=2, loads=[sf.Wrench("tip", force)])
    assert np.abs(dead.frequencies / found.frequencies - 1).max() > 1e-3


def payload_model(arm: sf.FlexibleArm) -> pin.Model:
    """A copy of ``arm.model`` with :data:`BODY` on the tip frame's joint."""
    model = pin.Model(arm.model)
    tip = model.frames[model.getFrameId("tip")]
    R = tip.placement.rotation
    Y = pin.Inertia(BODY.mass, tip.placement.act(BODY.com), R @ BODY.inertia @ R.T)
    model.appendBodyToJoint(tip.parentJoint, Y, pin.SE3.Identity())
    return model


def test_rigid_arm_on_joint_springs_simulates_as_aba_with_the_spring_torque(rigid_arm):
    model = payload_model(rigid_arm)
    data = model.createData()
    k = np.array(K_JOINTS)

    def rate(t, y):
        q, v = y[:2], y[2:]
        return np.concatenate([v, pin.aba(model, data, q, v, -k * (q - THETA))])

    # one small step from the undeformed arm at rest: Δθ = a·dt²/2, its rate a·dt, with a
    # ABA's acceleration under gravity (the springs are slack); measured −5e-7 and −9e-7
    dt = 1e-5
    a0 = pin.aba(model, data, THETA, np.zeros(2), np.zeros(2))
    one = rigid_arm.simulate(THETA, dt, BODY, dt=dt)
    assert len(one.time) == 2
    assert_close(one.joint_deflection[1], 0.5 * a0 * dt * dt, rtol=1e-6)
    assert_close(one.joint_deflection_dot[1], a0 * dt, rtol=1e-6)
    # 60 ms (the first mode's period is 0.16 s): against solve_ivp, to the integrator's
    # fourth order at 0.2 ms
    sim = rigid_arm.simulate(THETA, 0.06, BODY, dt=2e-4, stages=2)
    ref = solve_ivp(
        rate,
        (0.0, 0.06),
        np.concatenate([THETA, np.zeros(2)]),
        t_eval=sim.time,
        rtol=1e-12,
        atol=1e-14,
        method="DOP853",
    )
    dtheta = ref.y[:2].T - THETA
    assert np.abs(dtheta).max() > 1e-3
    assert_close(sim.joint_deflection, dtheta, atol=1e-9)  # measured 1.5e-10 of 1.1e-2 rad
    assert_close(sim.theta, np.tile(THETA, (len(sim.time), 1)), atol=0.0)  # the motor side
    # the tip of the link side, from Pinocchio's forward kinematics here
    last = ref.y[:2, -1]
    pin.framesForwardKinematics(model, data, last)
    assert_close(sim.tip[-1], data.oMf[model.getFrameId("tip")].translation, atol=1e-8)
    # undamped, no wrench: the energy (springs included) is conserved
    energy = sim.energy()
    assert np.abs(energy - energy[0]).max() < 1e-9 * abs(energy[0])  # measured 2.4e-11


# ---------------------------------------------------------------------- a wrench of time
def test_a_wrench_as_a_function_of_time_matches_an_independent_integration():
    # one rigid link on a joint spring, gravity off, pushed at its tip by a world force
    # and a torque that vary in time: I_o·q̈ = −k·(q − θ) + L·(cos q·F_y − sin q·F_x) + T_z
    length, mass, com, izz, k = 0.6, 1.5, (0.25, 0.02, 0.0), 0.03, 60.0
    arm = sf.FlexibleArm.from_urdf(
        one_link_urdf(length, mass, com, (0.01, 0.01, izz), upright=False),
        flexible_links=[],
        tip_frame="tip",
    )
    arm.model.gravity = pin.Motion.Zero()
    arm.set_deflection_model(sf.BeamModel(arm, joint_stiffness=k))
    inertia = izz + mass * (com[0] ** 2 + com[1] ** 2)
    theta = 0.4
    omega = 9.0  # [rad/s], below the spring's sqrt(k/I_o) = 19 rad/s

    def push(t: float) -> tuple[float, float, float]:
        return 20.0 * math.sin(omega * t), 30.0 * math.sin(omega * t) ** 2, 2.0 * t

    def loads(t: float) -> list[sf.Wrench]:
        fx, fy, tz = push(t)
        return [sf.Wrench("tip", (fx, fy, 0.0)), sf.Wrench("tip", torque=(0.0, 0.0, tz))]

    def rate(t, y):
        q, v = y
        fx, fy, tz = push(t)
        tau = -k * (q - theta) + length * (math.cos(q) * fy - math.sin(q) * fx) + tz
        return [v, tau / inertia]

    sim = arm.simulate([theta], 1.0, dt=1e-3, stages=2, loads=loads, tolerance=1e-10)
    ref = solve_ivp(rate, (0.0, 1.0), [theta, 0.0], t_eval=sim.time, rtol=1e-12, atol=1e-14)
    dtheta = ref.y[0] - theta
    assert np.abs(dtheta).max() > 0.1
    # measured 1.3e-9 rad of 0.72 (9.7e-8 at the default tolerance of the implicit solve)
    assert_close(sim.joint_deflection[:, 0], dtheta, atol=1e-8)
    # one function among constant wrenches: the same
    fixed = sf.Wrench("tip", (0.0, 0.0, 0.0))
    parts = [fixed, lambda t: loads(t)[0], lambda t: loads(t)[1]]
    mixed = arm.simulate([theta], 0.1, dt=1e-3, stages=2, loads=parts, tolerance=1e-10)
    assert_close(mixed.joint_deflection, sim.joint_deflection[:101], atol=1e-15)


# ---------------------------------------------------------------------- refused
def test_joint_stiffness_in_two_places_is_refused(rigid_arm):
    with raises_exactly(
        sf.InvalidOptionError,
        "joint_stiffness=100.0 given to modes, and the beam model has its own "
        "joint_stiffness ([3000.0, 1500.0] N·m/rad): give it once, to the beam model "
        "(BeamModel(..., joint_stiffness=...))",
    ):
        rigid_arm.modes(THETA, joint_stiffness=100.0)


def test_the_old_joint_stiffness_argument_is_deprecated():
    arm, _ = cantilever(sf.RectangularSection(width=0.05, height=0.05), gravity=True)
    with pytest.warns(DeprecationWarning, match=re.escape("modes(joint_stiffness=...) is")):
        old = modes(arm, [-math.pi / 2], payload=2.0, count=2, segments=4, joint_stiffness=50.0)
    # hanging straight down, the joint carries no static torque: the model's stiffness
    # gives the same modes
    beam = arm.deflection_model
    arm.set_deflection_model(sf.BeamModel(arm, beam.sections, beam.materials, joint_stiffness=50.0))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        new = modes(arm, [-math.pi / 2], payload=2.0, count=2, segments=4)
    assert_close(new.frequencies, old.frequencies, rtol=1e-9)
    assert new.coordinates == old.coordinates


@pytest.mark.parametrize(
    "loads, error, message",
    [
        (
            ["tip"],
            sf.ParameterError,
            "loads[0] must be an sf.Wrench or a function t -> Wrench(es), got 'tip'",
        ),
        (
            lambda t: 3.0,
            sf.ParameterError,
            "a loads function must return an sf.Wrench or a sequence of them, got 3.0 at t=0.0 s",
        ),
        (
            [sf.Wrench("tpi", (1.0, 0.0, 0.0))],
            sf.UnknownNameError,
            "wrench frame 'tpi' is not a frame of the arm (the closest: 'tip')",
        ),
    ],
)
def test_bad_loads_of_a_simulation_are_refused(rigid_arm, loads, error, message):
    with raises_exactly(error, message):
        simulate(rigid_arm, THETA, 0.01, loads=loads)


def test_a_wrench_at_an_unknown_frame_is_refused_by_modes(rigid_arm):
    with raises_exactly(
        sf.UnknownNameError, "wrench frame 'tpi' is not a frame of the arm (the closest: 'tip')"
    ):
        rigid_arm.modes(THETA, count=2, loads=[sf.Wrench("tpi", (1.0, 0.0, 0.0))])
