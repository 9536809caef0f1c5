"""Tests of semiflex_pin.deflection.nonlinear: the segmented (geometrically nonlinear) beam model.

The references are computed here, independently of the implementation: the elastica of a
tip-loaded cantilever from elliptic integrals, the self-weight cantilever by a boundary-value
solve, the linear beam model for the small-load limit, Pinocchio's potential energy for the
energy minimum, and central finite differences for the Jacobian.
"""

from __future__ import annotations

import dataclasses
import math
import pickle
import re
import warnings

import numpy as np
import pinocchio as pin
import pytest
from helpers import (
    EI,
    MATERIAL,
    RIG,
    STRIP,
    UR5_SECTIONS,
    UR5_THETA,
    G,
    L,
    assert_close,
    cantilever,
    motor_urdf,
    numerical_jacobian,
    one_link_urdf,
    raises_exactly,
    tip,
    tip_elastica,
    ur5_arm,
)
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_bvp

import semiflex_pin as sf
from semiflex_pin.deflection.base import BeamLinks
from semiflex_pin.deflection.beams import ArmBeams
from semiflex_pin.deflection.newton import LOOSE_TOLERANCE
from semiflex_pin.deflection.nonlinear import (
    Equilibrium,
    SegmentedBeams,
)

ALPHAS = [0.1, 1.0, 2.0, 5.0, 10.0]


# ---------------------------------------------------------------------- references


def uniform_elastica(beta: float):
    """Cantilever under its own uniform weight, β = w·L³/(E·I), by solve_bvp (L = 1).

    Unknowns along the arc length s: slope θ (down), bending moment M/EI, x, v (down);
    θ' = M, M' = −β (1 − s) cos θ, x' = cos θ, v' = sin θ; θ(0) = x(0) = v(0) = 0, M(1) = 0.

    Returns:
        The scipy solution; ``sol.sol(s)`` gives (θ, M, x, v) at s.
    """

    def rhs(s, y):
        return np.vstack([y[1], -beta * (1 - s) * np.cos(y[0]), np.cos(y[0]), np.sin(y[0])])

    def jac(s, y):
        J = np.zeros((4, 4, s.size))
        J[0, 1] = 1.0
        J[1, 0] = beta * (1 - s) * np.sin(y[0])
        J[2, 0] = -np.sin(y[0])
        J[3, 0] = np.cos(y[0])
        return J

    s = np.linspace(0.0, 1.0, 101)
    guess = np.array(  # the linear solution
        [
            beta * (s**3 / 6 - s**2 / 2 + s / 2),
            beta * (1 - s) ** 2 / 2,
            s,
            beta * (s**4 / 24 - s**3 / 6 + s**2 / 4),
        ]
    )
    sol = solve_bvp(
        rhs,
        lambda a, b: np.array([a[0], b[1], a[2], a[3]]),
        s,
        guess,
        fun_jac=jac,
        tol=1e-10,
        max_nodes=100_000,
    )
    assert sol.success, sol.message
    return sol


def test_references_reproduce_the_classical_values():
    # Bisshopp & Drucker (1945): alpha = 1 gives v/L = 0.3017, horizontal tip 0.9436,
    # tip slope 0.4613 rad; small loads give the linear PL^3/3EI and wL^4/8EI
    assert_close(tip_elastica(1.0), [0.9436, 0.3017, 0.4613], atol=1e-4)
    assert tip_elastica(0.1)[1] == pytest.approx(0.1 / 3, rel=2e-3)
    assert uniform_elastica(1e-4).sol(1.0)[3] == pytest.approx(1e-4 / 8, rel=1e-6)


# ---------------------------------------------------------------------- test arms


def tip_error(k: int, alpha: float) -> float:
    arm, _ = cantilever(k)
    payload = alpha * EI / L**2 / G
    x, v, _ = tip_elastica(alpha)
    p = tip(arm, payload)
    return math.hypot(p[0] - x * L, p[1] + v * L)


def uniform_error(k: int, beta: float) -> float:
    arm, _ = cantilever(k, mass=beta * EI / L**2 / G)
    _, _, x, v = uniform_elastica(beta).sol(1.0)
    p = tip(arm, 0.0)
    return math.hypot(p[0] - x * L, p[1] + v * L)


# ---------------------------------------------------------------------- accuracy
@pytest.mark.parametrize("alpha", ALPHAS)
def test_tip_loaded_cantilever_matches_the_elastica(alpha):
    # k = 32: the issue asks for 2e-4 L; measured 6e-9 (alpha 0.1) to 1.0e-5 L (alpha 10)
    assert tip_error(32, alpha) < 2e-5 * L


@pytest.mark.parametrize("beta", ALPHAS)
def test_self_weight_cantilever_matches_the_boundary_value_solution(beta):
    # k = 32: measured 1.6e-9 (beta 0.1) to 8.1e-6 L (beta 10)
    assert uniform_error(32, beta) < 2e-5 * L


@pytest.mark.parametrize("error", [tip_error, uniform_error], ids=["tip_load", "self_weight"])
def test_the_tip_converges_as_the_cube_of_the_segment_length(error):
    errors = [error(k, 2.0) for k in (8, 16, 32)]
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert ((orders > 2.9) & (orders < 3.2)).all(), orders


def test_shape_follows_the_elastica_along_the_link():
    beta, k = 5.0, 16
    arm, beam = cantilever(k, mass=beta * EI / L**2 / G)
    shape = beam.shape(np.zeros(1), 0.0)
    assert list(shape) == ["link1"]
    frames = shape["link1"]
    assert frames.shape == (k + 1, 4, 4)
    _, _, x, v = uniform_elastica(beta).sol(np.linspace(0.0, 1.0, k + 1))
    assert_close(frames[:, 0, 3], x * L, atol=5e-5, what="x along the link")
    assert_close(frames[:, 1, 3], -v * L, atol=5e-5, what="y along the link")
    assert_close(frames[0], np.eye(4), atol=1e-15, what="the clamp")
    eps = beam(np.zeros(1), 0.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", sf.LinearizationWarning)
        end = arm.forward_kinematics(np.zeros(1), eps, frame="link1_actual")
    assert_close(frames[-1], end, atol=1e-15, what="the last frame is O^a")


def oblique_cantilever(k: int, gamma: float = 0.6):
    """The spatial cantilever of a round bar, its tip load between O0's −y and −z."""
    bar = sf.CircularSection(diameter=2e-3)
    arm, beam = cantilever(k, dofs="spatial", section=bar)
    down = np.array([0.0, -math.cos(gamma), -math.sin(gamma)])  # in O0
    base = arm.model.frames[arm.frame_id("base_link")].placement.rotation
    arm.model.gravity = pin.Motion(G * base @ down, np.zeros(3))
    unit = MATERIAL.youngs_modulus * bar.iz / L**2 / G  # payload [kg] of alpha = 1
    return arm, beam, down, unit


def test_spatial_rows_bend_in_the_plane_of_an_oblique_load():
    # a round bar (equal bending stiffness in both planes) bends in the plane of the load
    # exactly as the planar elastica; dphi, dbeta and (second order) dpsi are all non-zero
    alpha = 2.0
    x, v, th0 = tip_elastica(alpha)
    errors = []
    for k in (8, 16, 32):
        arm, beam, down, unit = oblique_cantilever(k)
        errors.append(np.linalg.norm(tip(arm, alpha * unit) - [x * L, *(v * L * down[1:])]))
    assert errors[-1] < 2e-4 * L  # measured 9.0e-5 L
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert ((orders > 1.9) & (orders < 2.1)).all(), orders  # 1/k^2 out of a principal plane
    eps = beam(np.zeros(1), alpha * unit)
    tangent = pin.rpy.rpyToMatrix(*eps[0, 3:])[:, 0]  # the link's x at the tip, in O0
    assert_close(tangent, [math.cos(th0), *(math.sin(th0) * down[1:])], atol=2e-4)


def test_spatial_rows_in_a_principal_plane_converge_as_the_planar_ones():
    alpha = 2.0
    x, v, _ = tip_elastica(alpha)
    arm, beam, down, unit = oblique_cantilever(16, gamma=math.pi / 2)  # bending about y
    p = tip(arm, alpha * unit)
    assert np.linalg.norm(p - [x * L, *(v * L * down[1:])]) < 2e-5 * L  # measured 1.3e-5
    assert beam(np.zeros(1), alpha * unit)[0, [1, 3, 5]] == pytest.approx([0, 0, 0], abs=1e-15)


# ---------------------------------------------------------------------- small-load limit
def _scaled_gravity(arm, scale: float):
    old = arm.model.gravity.copy()
    arm.model.gravity = pin.Motion(scale * old.linear, np.zeros(3))
    return old


def _limit(arm, linear, nonlinear, theta, payload, scale) -> float:
    old = _scaled_gravity(arm, scale)
    try:
        a, b = nonlinear(theta, payload), linear(theta, payload)
    finally:
        arm.model.gravity = old
    return float(np.abs(a - b).max() / np.abs(b).max())


@pytest.mark.parametrize("k", [1, 3, 8])
@pytest.mark.parametrize("dofs", ["planar", "spatial"])
def test_small_loads_give_the_linear_beam_model_on_the_reference_arm(k, dofs):
    arm = sf.load_reference_arm(dofs)
    nonlinear = RIG.beam_model(arm, nonlinear=True, segments=k)
    theta = np.radians([20.0, 30.0])
    # the difference is second order: relative 3.7e-4 at the rig's loads, x 1e-2 per decade
    assert _limit(arm, arm.deflection_model, nonlinear, theta, 3.0, 1.0) > 1e-4
    assert _limit(arm, arm.deflection_model, nonlinear, theta, 3.0, 1e-2) < 1e-5
    assert _limit(arm, arm.deflection_model, nonlinear, theta, 3.0, 1e-6) < 1e-9


def test_small_loads_give_the_linear_timoshenko_beam_model():
    arm = sf.load_reference_arm()
    linear = RIG.beam_model(arm, timoshenko=True)
    nonlinear = RIG.beam_model(arm, timoshenko=True, nonlinear=True, segments=3)
    assert _limit(arm, linear, nonlinear, np.radians([-70.0, 45.0]), 5.0, 1e-6) < 1e-9


@pytest.mark.parametrize("k", [2, 5])
@pytest.mark.parametrize("where", ["beyond", "before", "near_base", "near_tip"])
def test_small_loads_give_the_linear_model_for_any_centre_of_mass(k, where):
    # an oblique gravity, the centre of mass off the axis in y and z and: beyond the link's
    # end (a rigid tip load), before its start (no load), nearer the base or the tip
    com = {
        "beyond": (1.3 * L, 0.04, -0.03),
        "before": (-0.2, 0.03, 0.02),
        "near_base": (0.3 * L, -0.05, 0.04),
        "near_tip": (0.8 * L, 0.02, 0.06),
    }[where]
    mass = 1e-6 * EI / L**2 / G
    urdf = one_link_urdf(L, mass, com)
    arm = sf.FlexibleArm.from_urdf(urdf, dofs="spatial")
    section = sf.RectangularSection(width=0.02, height=0.015)
    linear = sf.BeamModel(arm, section, MATERIAL)
    nonlinear = sf.NonlinearBeamModel(arm, section, MATERIAL, segments=k)
    arm.model.gravity = pin.Motion(np.array([1.0, -3.0, 2.0]), np.zeros(3))
    assert _limit(arm, linear, nonlinear, np.array([0.7]), mass, 1e-6) < 1e-9


@pytest.mark.parametrize("k", [2, 4, 8])
def test_small_loads_give_the_linear_beam_model_on_ur5(k):
    # with the links' own weight at their URDF centres of mass (the upper arm's is 0.076 m
    # off its axis, at 61 % of its length): both models spread it alike
    arm = ur5_arm()
    linear = sf.BeamModel(arm, UR5_SECTIONS, sf.Material.aluminium())
    nonlinear = sf.NonlinearBeamModel(arm, UR5_SECTIONS, sf.Material.aluminium(), segments=k)
    assert linear.link_weights[0].offset.any() and linear.link_weights[0].uniform < 1
    assert _limit(arm, linear, nonlinear, UR5_THETA, 2.0, 1e-6) < 1e-9
    assert _limit(arm, linear, nonlinear, UR5_THETA, 0.0, 1e-6) < 1e-9


# ---------------------------------------------------------------------- equilibrium


@settings(max_examples=20, deadline=None)
@given(
    theta=st.lists(st.floats(-3.0, 3.0), min_size=2, max_size=2),
    payload=st.floats(0.0, 20.0),
    seed=st.integers(0, 2**32 - 1),
)
def test_the_equilibrium_minimises_the_total_potential_energy(theta, payload, seed):
    seg = _reference_segmented()
    eq = seg.equilibrium(np.array(theta), payload)
    model, data = seg.model, seg.model.createData()
    m, k, b = eq.z.shape

    def energy(z: np.ndarray) -> float:
        q = eq.q.copy()
        q[seg.z_q] = z.ravel()
        springs = 0.5 * sum(  # planar: the strain is z itself
            float(z[i, s] @ seg.stiffness[i] @ z[i, s]) for i in range(m) for s in range(k)
        )
        assert seg.spring_energy(z) == pytest.approx(springs, rel=1e-13)
        return springs + float(pin.computePotentialEnergy(model, data, q))

    rng = np.random.default_rng(seed)
    z0 = eq.z
    scale = np.abs(z0).max(axis=(0, 1)) + 1e-12  # per kind of coordinate
    base = energy(z0)
    for _ in range(5):
        direction = rng.normal(size=z0.shape) * scale
        for size in (1e-2, 1e-3):
            assert energy(z0 + size * direction) > base
            assert energy(z0 - size * direction) > base


_SEGMENTED: dict[str, SegmentedBeams] = {}


def _reference_segmented() -> SegmentedBeams:
    if "ref" not in _SEGMENTED:
        arm = sf.load_reference_arm()
        _SEGMENTED["ref"] = RIG.beam_model(arm, nonlinear=True, segments=4).segmented
    return _SEGMENTED["ref"]


# ---------------------------------------------------------------------- derivative
@pytest.mark.parametrize("case", ["reference", "spatial", "ur5"])
def test_jacobian_matches_finite_differences(case):
    if case == "ur5":
        arm = ur5_arm()
        beam = sf.NonlinearBeamModel(arm, UR5_SECTIONS, sf.Material.aluminium(), segments=3)
        theta, payload = UR5_THETA, 2.0
    else:
        arm = sf.load_reference_arm("planar" if case == "reference" else "spatial")
        beam = RIG.beam_model(arm, nonlinear=True, segments=4)
        theta, payload = np.radians([20.0, 30.0]), 3.0
    J = beam.jacobian(theta, payload)
    expected = numerical_jacobian(lambda t: beam(t, payload), theta)
    assert J.shape == (*arm.deflection_shape, len(theta))
    assert_close(J, expected, atol=1e-9 * np.abs(expected).max(), what="dε/dθ")


def test_jacobian_at_large_deflection_matches_finite_differences():
    arm, beam = cantilever(6)
    payload = 3.0 * EI / L**2 / G
    J = beam.jacobian([0.3], payload)
    expected = numerical_jacobian(lambda t: beam(t, payload), np.array([0.3]))
    assert_close(J, expected, atol=1e-8 * np.abs(expected).max())


def test_jacobian_of_an_oblique_large_deflection_matches_finite_differences():
    arm, beam, _, unit = oblique_cantilever(4)
    J = beam.jacobian([0.3], 3.0 * unit)
    expected = numerical_jacobian(lambda t: beam(t, 3.0 * unit), np.array([0.3]))
    assert_close(J, expected, atol=1e-8 * np.abs(expected).max())


def test_spatial_equilibrium_minimises_the_total_potential_energy():
    arm, beam, _, unit = oblique_cantilever(4)
    seg = beam.segmented
    eq = seg.equilibrium(np.array([0.3]), 3.0 * unit)
    data = seg.model.createData()

    def energy(z: np.ndarray) -> float:
        q = eq.q.copy()
        q[seg.z_q] = z.ravel()
        return seg.spring_energy(z) + float(pin.computePotentialEnergy(seg.model, data, q))

    rng = np.random.default_rng(3)
    base = energy(eq.z)
    scale = np.abs(eq.z).max(axis=(0, 1))
    for _ in range(20):
        step = 1e-3 * rng.normal(size=eq.z.shape) * scale
        assert energy(eq.z + step) > base and energy(eq.z - step) > base


def test_ik_compensates_the_nonlinear_deflection():
    ref = sf.load_reference_arm()
    ref.set_deflection_model(RIG.beam_model(ref, nonlinear=True, segments=8))
    result = ref.solve_ik([0.6, 0.3], payload=3.0)
    assert result.converged
    assert np.linalg.norm(ref.tip_position(result.theta, 3.0)[:2] - [0.6, 0.3]) < 1e-10


def test_a_continuous_joint_gives_the_revolute_equilibrium():
    from semiflex_pin.paper.rig import REFERENCE_URDF, data_path

    text = data_path(REFERENCE_URDF).read_text()
    continuous = text.replace('name="joint2" type="revolute"', 'name="joint2" type="continuous"')
    assert continuous != text
    arm = sf.FlexibleArm.from_urdf(continuous)
    ref = sf.load_reference_arm()
    a = RIG.beam_model(arm, nonlinear=True, segments=3)
    b = RIG.beam_model(ref, nonlinear=True, segments=3)
    for theta in ([0.4, 2.9], [0.4, -2.9], [-1.0, 0.2]):
        assert_close(a(theta, 2.0), b(theta, 2.0), atol=1e-17)
        assert_close(a.jacobian(theta, 2.0), b.jacobian(theta, 2.0), atol=1e-15)


# ---------------------------------------------------------------------- bodies along a link


def motor_arm(a: float, mass: float, k: int, branch: bool = False, inertia: float = 1e-12):
    arm = sf.FlexibleArm.from_urdf(motor_urdf(a, mass, inertia, branch), tip_frame="tip")
    arm.model.gravity = pin.Motion(np.array([0.0, -G, 0.0]), np.zeros(3))
    beam = sf.NonlinearBeamModel(arm, STRIP, MATERIAL, segments=k)
    arm.set_deflection_model(beam)
    return arm, beam


@pytest.mark.parametrize("branch", [False, True], ids=["fixed", "side_branch"])
def test_a_body_fixed_along_the_link_loads_it_where_it_sits(branch):
    # a motor of weight P at a = 0.3 L (Pinocchio merges a fixed child into joint1's body):
    # the linear cantilever under a point load at a, P a^2 (3L - a) / 6EI and P a^2 / 2EI at
    # the tip, exactly when a is a segment end (k = 10), within (2h/3 / a)^2 otherwise
    # (the piece of its segment before the motor stays straight); it used to sit at the
    # clamp and bend nothing
    a, mass = 0.3 * L, 1e-8
    P = mass * G
    deflection = P * a**2 * (3 * L - a) / (6 * EI)
    slope = P * a**2 / (2 * EI)
    for k, tol in ((10, 1e-7), (32, 1e-2)):
        arm, beam = motor_arm(a, mass, k, branch)
        assert beam.segmented.riders == (
            {} if branch else {"motor": ("link1", 3 if k == 10 else 9)}
        )
        eps = beam(np.zeros(1), 0.0)
        assert -eps[0, 1] == pytest.approx(deflection, rel=tol)
        assert -eps[0, 2] == pytest.approx(slope, rel=tol)


def test_a_heavy_body_along_the_link_bends_it_as_the_elastica_up_to_it():
    # beyond the motor the link is straight: the elastica of length a under the tip load
    # P (alpha = P a^2 / EI), continued by a straight piece L - a at its tip slope; the
    # motor's frame rides on the bent link to the elastica's end
    a, alpha, k = 0.3 * L, 2.0, 40
    arm, beam = motor_arm(a, alpha * EI / a**2 / G, k)
    x, v, th0 = tip_elastica(alpha)
    expected = [x * a + (L - a) * math.cos(th0), -(v * a + (L - a) * math.sin(th0)), 0.0]
    error = np.linalg.norm(tip(arm, 0.0) - expected)
    assert error < 2e-5 * L  # measured 9.4e-6 L
    seg = beam.segmented
    eq = seg.equilibrium(np.zeros(1))
    data = seg.model.createData()
    pin.framesForwardKinematics(seg.model, data, eq.q)
    motor = data.oMf[seg.model.getFrameId("motor")]
    assert_close(motor.translation, [x * a, -v * a, 0.0], atol=2e-5 * L)
    assert_close(pin.log3(motor.rotation), [0.0, 0.0, -th0], atol=1e-4)


# ---------------------------------------------------------------------- payload body
def cantilever_bvp(force, moment=lambda tip: 0.0, length: float = L, ei: float = EI):
    """A planar cantilever along x under a tip force and moment that may turn with the tip.

    The inextensible elastica by solve_bvp with the tip slope θ_L as an unknown parameter:
    EI θ'' = −(cos θ F_y − sin θ F_x), x' = cos θ, y' = sin θ, θ(0) = x(0) = y(0) = 0,
    EI θ'(L) = M(θ_L), θ(L) = θ_L, with F = force(θ_L) (N, 2 components) and
    M = moment(θ_L) [N·m], by continuation in the load.

    Returns:
        (x_L, y_L, θ_L) [m, m, rad].
    """
    s = np.linspace(0.0, length, 201)
    y = np.zeros((4, s.size))
    y[2] = s
    p = np.array([0.0])
    for scale in np.linspace(0.1, 1.0, 10):

        def rhs(t, y, p, scale=scale):
            f = scale * np.asarray(force(p[0]))
            return np.vstack(
                [
                    y[1],
                    -(np.cos(y[0]) * f[1] - np.sin(y[0]) * f[0]) / ei,
                    np.cos(y[0]),
                    np.sin(y[0]),
                ]
            )

        def bc(ya, yb, p, scale=scale):
            return np.array([ya[0], ya[2], ya[3], yb[1] - scale * moment(p[0]) / ei, yb[0] - p[0]])

        sol = solve_bvp(rhs, bc, s, y, p=p, tol=1e-10, max_nodes=100_000)
        assert sol.success, sol.message
        s, y, p = sol.x, sol.y, sol.p
    return float(y[2, -1]), float(y[3, -1]), float(p[0])


def rotate(angle: float, v) -> np.ndarray:
    c, s_ = math.cos(angle), math.sin(angle)
    return np.array([c * v[0] - s_ * v[1], s_ * v[0] + c * v[1]])


def test_the_boundary_value_reference_is_the_elastica():
    x, v, th0 = tip_elastica(2.0)
    P = 2.0 * EI / L**2
    assert cantilever_bvp(lambda t: (0.0, -P)) == pytest.approx((x * L, -v * L, -th0), abs=1e-8)


def test_a_payload_with_an_offset_centre_of_mass_loads_the_tip_with_its_moment():
    # the payload's centre of mass c ahead of the tip (in the tip frame): its weight P at
    # the tip plus the moment of P at the lever c turned with the tip; small loads give
    # the linear P L^3 / 3EI + P c L^2 / 2EI and P L^2 / 2EI + P c L / EI
    c = np.array([0.2 * L, 0.05 * L])
    arm, beam = cantilever(32)
    small = 1e-6 * EI / L**2 / G
    payload = sf.Payload(small, com=(*c, 0.0), inertia=np.diag([1e-3, 2e-3, 3e-3]))
    eps = beam(np.zeros(1), payload)
    P = small * G
    assert -eps[0, 1] == pytest.approx(P * L**3 / (3 * EI) + P * c[0] * L**2 / (2 * EI), rel=1e-5)
    assert -eps[0, 2] == pytest.approx(P * L**2 / (2 * EI) + P * c[0] * L / EI, rel=1e-5)
    # large: the elastica with that moment, the weight dead
    P = 2.0 * EI / L**2
    payload = sf.Payload(P / G, com=(*c, 0.0))
    x, y, th = cantilever_bvp(lambda t: (0.0, -P), lambda t: float(rotate(t, c)[0] * -P))
    assert np.linalg.norm(tip(arm, payload) - [x, y, 0.0]) < 2e-5 * L  # measured 1.8e-6 L
    assert beam(np.zeros(1), payload)[0, 2] == pytest.approx(th, abs=1e-4)
    # a point Payload is its mass
    assert_close(beam(np.zeros(1), sf.Payload(1e-5)), beam(np.zeros(1), 1e-5), atol=0)


# ---------------------------------------------------------------------- external wrenches
ALPHAS_WRENCH = [0.5, 2.0, 5.0]


def flat_cantilever(k: int):
    """The massless horizontal cantilever, no gravity in its plane (world = O0)."""
    arm = sf.FlexibleArm.from_urdf(one_link_urdf(L, 0.0, upright=False))
    beam = sf.NonlinearBeamModel(arm, STRIP, MATERIAL, segments=k)
    arm.set_deflection_model(beam)
    return arm, beam


@pytest.mark.parametrize("alpha", ALPHAS_WRENCH)
def test_a_dead_tip_force_bends_the_cantilever_as_the_elastica(alpha):
    # a world force keeps its direction: the elastica by elliptic integrals
    arm, _ = flat_cantilever(32)
    P = alpha * EI / L**2
    x, v, _ = tip_elastica(alpha)
    error = np.linalg.norm(
        tip(arm, 0.0, loads=[sf.Wrench("tip", force=(0.0, -P, 0.0))]) - [x * L, -v * L, 0.0]
    )
    assert error < 2e-5 * L  # measured 1.5e-7 (alpha 0.5), 1.6e-6 (2), 4.8e-6 L (5)


@pytest.mark.parametrize("alpha", ALPHAS_WRENCH)
def test_a_follower_tip_force_bends_the_cantilever_as_its_boundary_value_solution(alpha):
    # a local force stays across the bent tip: the elastica with F = R(theta_L) (0, -P)
    arm, _ = flat_cantilever(32)
    P = alpha * EI / L**2
    x, y, _ = cantilever_bvp(lambda t: rotate(t, (0.0, -P)))
    load = sf.Wrench("tip", force=(0.0, -P, 0.0), expressed="local")
    error = np.linalg.norm(tip(arm, 0.0, loads=[load]) - [x, y, 0.0])
    assert error < 2e-5 * L  # measured 1.7e-7 (alpha 0.5), 4.1e-6 (2), 1.4e-5 L (5)


@pytest.mark.parametrize("expressed", ["world", "local"])
def test_a_tip_moment_bends_the_cantilever_into_a_circular_arc(expressed):
    # planar: a moment about the plane's normal is the same dead or following; the link
    # bends at the constant curvature M / EI (one and a half radians here)
    arm, _ = flat_cantilever(16)
    kappa = 1.5 / L
    load = sf.Wrench("tip", torque=(0.0, 0.0, kappa * EI), expressed=expressed)
    p = tip(arm, 0.0, loads=[load])
    assert_close(
        p, [math.sin(kappa * L) / kappa, (1 - math.cos(kappa * L)) / kappa, 0.0], atol=2e-5
    )


def _static_residual(seg, eq, loads) -> np.ndarray:
    """∂U/∂z + the z rows of Pinocchio's static torque with fext built here from loads."""
    model, data = seg.model, seg.model.createData()
    pin.framesForwardKinematics(model, data, eq.q)
    fext = [pin.Force.Zero() for _ in range(model.njoints)]
    for w in loads:
        fid = model.getFrameId(w.frame)
        frame = model.frames[fid]
        R = np.eye(3) if w.expressed == "local" else data.oMf[fid].rotation
        F = frame.placement.act(pin.Force(R.T @ w.force, R.T @ w.torque))
        fext[frame.parentJoint] = fext[frame.parentJoint] + F
    tau = pin.computeStaticTorque(model, data, eq.q, fext)
    return seg.springs(eq.z.ravel())[0] + tau[seg.z_v]


def spatial_loads(dofs: str = "spatial"):
    """A follower and a dead wrench; their in-plane parts for the planar arm (normal: the
    tip's z, the world's y), which refuses the others."""
    if dofs == "planar":
        return [
            sf.Wrench("tip", force=(0.0, -20.0, 0.0), torque=(0.0, 0.0, 2.0), expressed="local"),
            sf.Wrench("link2_actual", force=(5.0, 0.0, -3.0), torque=(0.0, 1.0, 0.0)),
        ]
    return [
        sf.Wrench("tip", force=(0.0, -20.0, 12.0), torque=(1.0, -0.5, 2.0), expressed="local"),
        sf.Wrench("link2_actual", force=(5.0, 8.0, -3.0), torque=(0.4, 1.0, -0.3)),
    ]


@pytest.mark.parametrize("dofs", ["planar", "spatial"])
def test_the_loaded_equilibrium_balances_pinocchios_static_torque(dofs):
    arm = sf.load_reference_arm(dofs)
    beam = RIG.beam_model(arm, nonlinear=True, segments=4)
    loads = spatial_loads(dofs)
    eq = beam.segmented.equilibrium(np.radians([20.0, 30.0]), 3.0, loads)
    residual = _static_residual(beam.segmented, eq, loads)
    assert np.abs(residual).max() < 1e-9 * np.abs(beam.segmented.springs(eq.z.ravel())[0]).max()


@pytest.mark.parametrize("dofs", ["planar", "spatial"])
def test_jacobian_under_dead_and_follower_loads_matches_finite_differences(dofs):
    arm = sf.load_reference_arm(dofs)
    beam = RIG.beam_model(arm, nonlinear=True, segments=4)
    loads = spatial_loads(dofs)
    theta = np.radians([20.0, 30.0])
    J = beam.jacobian(theta, 3.0, loads)
    expected = numerical_jacobian(lambda t: beam(t, 3.0, loads), theta)
    assert_close(J, expected, atol=1e-8 * np.abs(expected).max(), what="dε/dθ")


def test_a_follower_load_turns_with_the_arm():
    # without gravity, a local tip force turns with the joint: the deflection does not
    # depend on theta; a world force's does
    arm, beam = flat_cantilever(8)
    P = 1.0 * EI / L**2
    local = [sf.Wrench("tip", force=(0.0, -P, 0.0), expressed="local")]
    world = [sf.Wrench("tip", force=(0.0, -P, 0.0))]
    assert_close(beam([0.7], 0.0, local), beam([0.0], 0.0, local), atol=1e-13)
    assert np.abs(beam.jacobian([0.7], 0.0, local)).max() < 1e-9
    assert np.abs(beam([0.7], 0.0, world) - beam([0.0], 0.0, world)).max() > 1e-2


def test_a_batch_with_one_wrench_per_configuration_is_the_single_calls():
    arm = sf.load_reference_arm()
    beam = RIG.beam_model(arm, nonlinear=True, segments=4)
    thetas = np.radians([[20.0, 30.0], [-40.0, 100.0], [0.0, 0.0]])
    forces = np.array([[0.0, -30.0, 0.0], [10.0, 5.0, 0.0], [0.0, 0.0, 0.0]])
    loads = [
        sf.Wrench("tip", force=forces, expressed="local"),
        sf.Wrench("link1_actual", (3.0, 0, 0)),
    ]
    body = sf.Payload(2.0, com=(0.05, 0.0, 0.0))
    single = [beam(t, body, [loads[0].row(a), loads[1]]) for a, t in enumerate(thetas)]
    assert_close(beam.batch(thetas, body, loads=loads), single, atol=0)
    assert_close(
        beam.batch_jacobian(thetas, body, loads=loads),
        [beam.jacobian(t, body, [loads[0].row(a), loads[1]]) for a, t in enumerate(thetas)],
        atol=0,
    )
    assert_close(beam.batch(thetas, 2.0), beam.batch(thetas, np.full(3, 2.0)), atol=0)


def test_wrenches_at_frames_the_segments_replace_are_refused():
    arm = sf.load_reference_arm()
    beam = RIG.beam_model(arm, nonlinear=True, segments=2)
    with raises_exactly(
        sf.InvalidOptionError,
        "wrench frame 'link1_ideal' is the undeformed end O_i^I of link 'link1', which the "
        "nonlinear model does not load: put the wrench at 'link1_actual' (the deformed end) "
        "or a frame beyond it",
    ):
        beam(np.zeros(2), 0.0, [sf.Wrench("link1_ideal", (1.0, 0, 0))])
    with raises_exactly(
        sf.InvalidOptionError,
        "wrench frame 'link2_dx_link' sits between the virtual deflection joints of a link, "
        "which the nonlinear model replaces by its segments: put the wrench at the link's "
        "'<link>_actual' frame or a frame beyond it",
    ):
        beam(np.zeros(2), 0.0, [sf.Wrench("link2_dx_link", (1.0, 0, 0))])
    with pytest.raises(sf.UnknownNameError):
        beam(np.zeros(2), 0.0, [sf.Wrench("tipp", (1.0, 0, 0))])


# ---------------------------------------------------------------------- the BeamModel face
def test_beam_model_batch_and_batch_jacobian_are_the_single_calls():
    ref = sf.load_reference_arm()
    beam = RIG.beam_model(ref, nonlinear=True, segments=4)
    thetas = np.radians([[20.0, 30.0], [-40.0, 100.0], [0.0, 0.0]])
    payloads = np.array([3.0, 0.0, 10.0])
    assert_close(
        beam.batch(thetas, payloads), [beam(t, p) for t, p in zip(thetas, payloads)], atol=0
    )
    assert_close(
        beam.batch_jacobian(thetas, payloads),
        [beam.jacobian(t, p) for t, p in zip(thetas, payloads)],
        atol=0,
    )
    assert beam.batch(np.zeros((0, 2)), np.zeros(0)).shape == (0, 2, 3)


# ---------------------------------------------------------------------- worker processes


def test_a_pickled_solver_solves_alike_without_its_arm():
    arm = sf.load_reference_arm()
    seg = RIG.beam_model(arm, nonlinear=True, segments=3).segmented
    copy = pickle.loads(pickle.dumps(seg))
    assert copy.beams is None and copy.data is not seg.data
    thetas, payloads = np.radians([[20.0, 30.0], [-60.0, 10.0]]), np.array([3.0, 1.0])
    gravity = arm.model.gravity.linear
    for kind in ("rows", "jacobian"):
        assert np.array_equal(
            copy.solve_many(kind, thetas, payloads, gravity),
            seg.solve_many(kind, thetas, payloads, gravity),
        )


def test_the_linear_model_takes_workers_and_runs_here():
    arm = sf.load_reference_arm()
    thetas = np.random.default_rng(2).uniform(-3, 3, (9, 2))
    payloads = np.full(9, 2.0)
    beam = arm.deflection_model
    assert np.array_equal(beam.batch(thetas, payloads, workers=2), beam.batch(thetas, payloads))
    assert np.array_equal(
        beam.batch_jacobian(thetas, payloads, workers=2), beam.batch_jacobian(thetas, payloads)
    )


def test_the_nonlinear_model_is_its_own_model_on_the_same_beams():
    ref = sf.load_reference_arm()
    beam = RIG.beam_model(ref, nonlinear=True, segments=5)  # the constructor of BeamModel
    assert type(beam) is sf.NonlinearBeamModel and not isinstance(beam, sf.BeamModel)
    assert beam.nonlinear and beam.segments == 5
    assert isinstance(beam.segmented, SegmentedBeams) and beam.segmented.beams is beam.beams
    assert beam.segmented.model.nv == 2 + 2 * 5 * 3
    assert repr(beam) == (
        "NonlinearBeamModel(links=['link1', 'link2'], segments=5, timoshenko=False, "
        "include_self_weight=True)"
    )
    linear = RIG.beam_model(ref)
    assert type(linear) is sf.BeamModel and not linear.nonlinear
    assert not hasattr(linear, "segmented")
    # both are models of beams: the protocol the dynamics ask, the shared description
    for model in (beam, linear):
        assert isinstance(model, BeamLinks) and isinstance(model.beams, ArmBeams)
        assert model.sections == model.beams.sections and model.arm is model.beams.arm
    assert not isinstance(sf.CallableDeflection(lambda t, p: np.zeros((2, 3))), BeamLinks)
    # built directly, the same model bit for bit
    direct = sf.NonlinearBeamModel(ref, RIG.section(), RIG.material(), segments=5)
    theta = np.radians([20.0, 30.0])
    assert np.array_equal(direct(theta, 2.0), beam(theta, 2.0))
    assert np.array_equal(direct.jacobian(theta, 2.0), beam.jacobian(theta, 2.0))


def test_the_segmented_model_of_a_beam_model_is_its_own_at_its_k():
    ref = sf.load_reference_arm()
    beam = RIG.beam_model(ref, nonlinear=True, segments=3)
    theta = np.radians([20.0, 30.0])
    before = beam(theta, 2.0)
    inertia = np.tile(1e-6 * np.eye(3), (2, 1, 1))
    assert beam.segmented_beams(3, inertia) is beam.segmented  # one model for both
    assert np.array_equal(beam.segmented.section_inertia, inertia)
    assert np.array_equal(beam(theta, 2.0), before)  # the rotary inertia moves no equilibrium
    other = beam.segmented_beams(4)
    assert other is not beam.segmented and other.segments == 4 and other.beams is beam.beams
    linear = RIG.beam_model(ref)
    built = linear.segmented_beams(3)
    assert built.beams is linear.beams
    assert np.array_equal(built.rows(built.equilibrium(theta, 2.0).z), before)


# ---------------------------------------------------------------------- bad input


@pytest.mark.parametrize("flag", ["yes", 1, None])
def test_nonlinear_must_be_a_bool(flag):
    ref = sf.load_reference_arm()
    with raises_exactly(sf.InvalidOptionError, f"nonlinear must be True or False, got {flag!r}"):
        RIG.beam_model(ref, nonlinear=flag)


def test_a_zero_length_link_is_refused():
    # named explicitly: the default choice skips links of zero length
    arm = sf.FlexibleArm.from_urdf(
        sf.urdf_from_dh([[0.0, 0.0, 0.0, 0.0]]), flexible_links=["link1"]
    )
    with raises_exactly(
        sf.ParameterError,
        "link 'link1' has length 0.0 m: a beam needs its distal frame away from its own frame",
    ):
        sf.BeamModel(arm, STRIP, MATERIAL, nonlinear=True)


def test_shape_needs_the_nonlinear_model():
    ref = sf.load_reference_arm()
    with raises_exactly(sf.InvalidOptionError, "shape() needs BeamModel(..., nonlinear=True)"):
        ref.deflection_model.shape(np.zeros(2), 1.0)


def test_bad_theta_and_payload_get_the_beam_model_errors():
    ref = sf.load_reference_arm()
    beam = RIG.beam_model(ref, nonlinear=True, segments=2)
    with raises_exactly(sf.ParameterError, "payload must be >= 0 kg, got -1.0"):
        beam(np.zeros(2), -1.0)
    with pytest.raises(sf.ShapeError):
        beam(np.zeros(3), 1.0)
    with pytest.raises(sf.NonFiniteError):
        beam.jacobian([np.nan, 0.0], 1.0)


# ---------------------------------------------------------------------- warm start (issue 20)
def _warm_cases():
    rig = RIG.beam_model(sf.load_reference_arm(dofs="planar"), nonlinear=True, segments=8)
    spatial = RIG.beam_model(sf.load_reference_arm(dofs="spatial"), nonlinear=True, segments=4)
    return [(rig.segmented, 2), (spatial.segmented, 2)]


def _warm_draws(seed: int, count: int, payloads: tuple[float, float] | None):
    """(solver, θ, payload) of ``count`` random draws per :func:`_warm_cases` solver.

    θ uniform in ±1.5 rad, then the payload uniform in ``payloads`` [kg] (None: 1 kg, not
    drawn), in that order from one generator seeded ``seed``.
    """
    rng = np.random.default_rng(seed)
    for solver, n in _warm_cases():
        for _ in range(count):
            theta = rng.uniform(-1.5, 1.5, n)
            payload = 1.0 if payloads is None else float(rng.uniform(*payloads))
            yield solver, theta, payload


def test_a_warm_start_gives_the_cold_equilibrium_in_fewer_iterations():
    for solver, theta, payload in _warm_draws(7, 5, (0.0, 3.0)):
        near = solver.equilibrium(theta - 0.01, payload)
        cold = solver.equilibrium(theta, payload)
        warm = solver.equilibrium(theta, payload, start=near)
        scale = np.abs(cold.z).max()
        assert np.abs(warm.z - cold.z).max() <= 1e-12 * scale
        assert_close(warm.q, cold.q, rtol=0.0, atol=1e-12 * max(scale, 1.0))
        assert warm.load_steps == 1
        assert warm.iterations < cold.iterations
        # the rows, and the deflection call itself, are the cold solve's
        assert_close(solver.rows(warm.z), solver.deflection(theta, payload), atol=1e-15)


def test_the_predicted_warm_start_is_second_order_in_the_step():
    # the implicit-function theorem's dz/dθ against cold equilibria: the error of
    # z + dz/dθ·Δθ falls 4-fold when Δθ halves, against 2-fold for z itself
    rng = np.random.default_rng(11)
    for solver, n in _warm_cases():
        theta = rng.uniform(-1.2, 1.2, n)
        direction = rng.uniform(-1.0, 1.0, n)
        near = solver.equilibrium(theta, 1.5)
        assert near.tangent is not None
        x = near.z.ravel()
        errors, plain = [], []
        for h in (2e-2, 1e-2, 5e-3):
            cold = solver.equilibrium(theta + h * direction, 1.5).z.ravel()
            guess = solver.predicted(near, theta + h * direction, 1.5, x)
            errors.append(np.abs(guess - cold).max())
            plain.append(np.abs(x - cold).max())
        for a, b in zip(errors, errors[1:]):
            assert 3.0 < a / b < 5.0
        for a, b in zip(plain, plain[1:]):
            assert 1.7 < a / b < 2.3
        assert errors[-1] < 1e-2 * plain[-1]


def test_a_predicted_warm_start_after_a_small_step_needs_one_newton_iteration():
    for solver, theta, payload in _warm_draws(12, 3, None):
        near = solver.equilibrium(theta - 1e-6, payload)
        cold = solver.equilibrium(theta, payload)
        warm = solver.equilibrium(theta, payload, start=near)
        assert warm.iterations == 1
        assert np.abs(warm.z - cold.z).max() <= 1e-12 * np.abs(cold.z).max()


def test_a_warm_start_without_its_tangent_or_far_or_under_another_load_is_not_predicted():
    solver, _ = _warm_cases()[0]
    theta = np.radians([20.0, 30.0])
    near = solver.equilibrium(theta, 1.0)
    x = near.z.ravel()
    bare = dataclasses.replace(near, tangent=None)
    assert solver.predicted(bare, theta + 1e-3, 1.0, x) is x
    assert solver.predicted(near, theta + 1e-3, 2.0, x) is x  # another payload
    assert solver.predicted(near, theta + 0.2, 1.0, x) is x  # beyond PREDICTED_STEP
    assert solver.predicted(near, theta + 1e-3, 1.0, x) is not x
    # under loads the solve keeps no tangent; a start under a Payload body is not predicted
    loaded = solver.equilibrium(theta, 1.0, loads=[sf.Wrench("tip", force=(0.0, 0.0, -1.0))])
    assert loaded.tangent is None
    body = solver.equilibrium(theta, sf.Payload(1.0, com=(0.01, 0.0, 0.0)))
    assert solver.predicted(body, theta + 1e-3, 1.0, x) is x


def test_a_loose_cold_solve_is_the_cold_equilibrium_in_fewer_iterations():
    for solver, theta, payload in _warm_draws(13, 3, (0.1, 3.0)):
        cold = solver.equilibrium(theta, payload)
        loose = solver.equilibrium(theta, payload, tolerance=LOOSE_TOLERANCE)
        assert loose.iterations < cold.iterations and loose.load_steps == 1
        # Newton's quadratic convergence: the loose step of <= 1e-5 leaves ~its square
        assert np.abs(loose.z - cold.z).max() <= 1e-9 * np.abs(cold.z).max()


@pytest.mark.parametrize("lean_deg", [0.0, 0.5, 10.0])
def test_a_loose_cold_solve_refuses_a_buckling_load_as_the_full_one_does(lean_deg):
    # the column of test_newton: 1.5 x Euler's load on the (nearly) upright link
    _, beam = cantilever(8)
    payload = 1.5 * math.pi**2 * EI / (4 * L**2) / G
    theta = np.array([math.pi / 2 + math.radians(lean_deg)])
    with pytest.raises(sf.ConvergenceError) as cold:
        beam.segmented.equilibrium(theta, payload)
    with raises_exactly(sf.ConvergenceError, str(cold.value)):
        beam.segmented.equilibrium(theta, payload, tolerance=LOOSE_TOLERANCE)


def test_the_tip_and_its_jacobian_are_the_deflected_tips():
    # against central differences of the segmented model's tip frame (Pinocchio's FK on
    # its own Data) at the equilibria at θ ± h, on the spatial rig and on the ur5; on the
    # ur5 also of the arm's own tip position (the rows on the arm's model; it is in O0,
    # the world's orientation there)
    rig = RIG.beam_model(sf.load_reference_arm(dofs="spatial"), nonlinear=True, segments=4)
    ur5 = ur5_arm()
    ur5.set_deflection_model(sf.BeamModel(ur5, UR5_SECTIONS, MATERIAL, nonlinear=True, segments=4))
    cases = [
        (rig.arm, rig, np.radians([20.0, 30.0]), 3.0),
        (ur5, ur5.deflection_model, UR5_THETA, 2.0),
    ]
    for arm, model, theta, payload in cases:
        solver = model.segmented
        data = solver.model.createData()

        def segmented_tip(t, solver=solver, data=data, payload=payload):
            pin.framesForwardKinematics(solver.model, data, solver.equilibrium(t, payload).q)
            return data.oMf[solver.tip_frame_id].translation.copy()

        eq = solver.equilibrium(theta, payload)
        position, total = solver.tip_and_jacobian(eq)
        assert_close(position, segmented_tip(theta), atol=1e-15)
        numeric = numerical_jacobian(segmented_tip, theta, 1e-5)
        scale = np.abs(numeric).max()
        assert_close(total, numeric, atol=1e-9 * scale)
        # ∂p/∂θ at a fixed deflection misses dε/dθ's part
        eps = arm.deflection(theta, payload)
        partial = numerical_jacobian(
            lambda t, arm=arm, eps=eps: arm.forward_kinematics(t, eps)[:3, 3], theta
        )
        assert np.abs(total - partial).max() > 1e-5 * scale
    numeric = numerical_jacobian(lambda t: ur5.tip_position(t, 2.0), UR5_THETA, 1e-5)
    assert_close(total, numeric, atol=1e-9 * np.abs(numeric).max())
    assert_close(position, ur5.tip_position(UR5_THETA, 2.0), atol=1e-15)  # base = world
    assert solver.tip_and_jacobian(dataclasses.replace(eq, tangent=None)) is None


def test_a_loose_warm_start_says_so_and_the_full_tolerance_is_met_from_it():
    solver, n = _warm_cases()[1]
    theta = np.array([0.4, -0.7])
    near = solver.equilibrium(theta - 1e-3, 1.0)
    cold = solver.equilibrium(theta, 1.0)
    assert cold.exact
    loose = solver.equilibrium(theta, 1.0, start=near, tolerance=LOOSE_TOLERANCE)
    full = solver.equilibrium(theta, 1.0, start=near)
    assert not loose.exact and loose.iterations < full.iterations and full.exact
    scale = np.abs(cold.z).max()
    # Newton's quadratic convergence: the loose step of <= 1e-5 leaves ~its square
    assert np.abs(loose.z - cold.z).max() <= 1e-9 * scale
    again = solver.equilibrium(theta, 1.0, start=loose)
    assert again.exact and again.iterations == 1
    assert np.abs(again.z - cold.z).max() <= 1e-12 * scale


def test_a_warm_start_that_fails_falls_back_to_the_cold_solve_bit_for_bit():
    solver, _ = _warm_cases()[0]
    theta = np.radians([20.0, 30.0])
    cold = solver.equilibrium(theta, 1.0)
    far = Equilibrium(
        theta=theta,
        payload=1.0,
        z=np.full(cold.z.shape, np.nan),  # Newton fails at once
        q=cold.q,
        iterations=0,
        load_steps=1,
        joint_deflection=np.zeros(2),
    )
    warm = solver.equilibrium(theta, 1.0, start=far)
    assert warm.z.tobytes() == cold.z.tobytes()
    assert warm.iterations > cold.iterations  # the failed start counts


def test_a_bad_warm_start_is_refused():
    solver, _ = _warm_cases()[0]
    theta = np.radians([20.0, 30.0])
    with raises_exactly(
        sf.ShapeError,
        "start must be an Equilibrium of this model (z of shape (2, 8, 3), joint_deflection "
        "of shape (2,)), got 0.0",
    ):
        solver.equilibrium(theta, 1.0, start=0.0)  # type: ignore[arg-type]


def test_the_plain_call_is_the_equilibrium_rows_and_reads_gravity_at_each_call():
    """beam(θ, p) with plain inputs (no Equilibrium made, the no-load problem and the gravity
    Motion kept between calls) gives the bits of the full path; a new gravity is taken at
    the next call; an Equilibrium's q is its own (not the solver's buffer)."""
    arm = sf.load_reference_arm()
    beam = RIG.beam_model(arm, nonlinear=True, segments=4)
    seg = beam.segmented
    theta, other = np.radians([20.0, 30.0]), np.radians([-50.0, 80.0])
    rows = beam(theta, 1.0)
    eq = seg.equilibrium(theta, 1.0)
    assert rows.tobytes() == seg.rows(eq.z).tobytes()
    assert beam(list(theta), 1).tobytes() == rows.tobytes()  # the full checks
    q = eq.q.copy()
    seg.equilibrium(other, 2.0)
    beam(other, 0.5)
    assert eq.q.tobytes() == q.tobytes()
    gravity = arm.model.gravity.copy()
    try:
        arm.model.gravity = pin.Motion(0.5 * gravity.linear, np.zeros(3))
        half = beam(theta, 1.0)
        assert half.tobytes() == beam(list(theta), 1).tobytes()
        assert half.tobytes() == seg.rows(seg.equilibrium(theta, 1.0).z).tobytes()
        assert not np.array_equal(half, rows)
    finally:
        arm.model.gravity = gravity
    assert beam(theta, 1.0).tobytes() == rows.tobytes()


@pytest.mark.parametrize("tolerance", [1e-12, 1e-3, -1.0, float("nan"), "loose", True])
def test_an_equilibrium_refuses_a_stopping_rule_out_of_its_range(tolerance):
    solver = RIG.beam_model(sf.load_reference_arm(), nonlinear=True, segments=4).segmented
    message = (
        "tolerance must be a number between 1e-10 and 1e-05 (Newton's last step over the "
        f"largest coordinate), got {tolerance!r}"
    )
    with pytest.raises(sf.ParameterError, match=re.escape(message)):
        solver.equilibrium(np.radians([20.0, 30.0]), 1.0, tolerance=tolerance)
