"""Tests of semiflex_pin.deflection: beam model, callable models, sections, arm integration."""

from __future__ import annotations

import math
import warnings

import example_robot_data
import numpy as np
import pinocchio as pin
import pytest
from helpers import assert_close, numerical_jacobian, raises_exactly, ur5_arm
from scipy.integrate import solve_bvp
from scipy.optimize import brentq
from scipy.special import ellipe, ellipeinc, ellipk, ellipkinc

import semiflex_pin as sf
import semiflex_pin.deflection.beam as dm
from semiflex_pin.paper.rig import ReferenceRig

G = 9.81
RIG = ReferenceRig.from_json()
SECTION = sf.RectangularSection(width=0.04, height=0.012)
ALU = sf.Material.aluminium()
RNG = np.random.default_rng(7)


def rel_err(a, b) -> float:
    """Largest deviation relative to the largest entry of b."""
    a, b = np.asarray(a), np.asarray(b)
    return float(np.abs(a - b).max() / np.abs(b).max())


# ---------------------------------------------------------------------- fixtures
@pytest.fixture(scope="module")
def ref_planar() -> sf.FlexibleArm:
    """A private planar reference arm (tests here attach their own models)."""
    return sf.load_reference_arm("planar")


@pytest.fixture(scope="module")
def ref_spatial() -> sf.FlexibleArm:
    return sf.load_reference_arm("spatial")


@pytest.fixture(scope="module")
def ur5() -> sf.FlexibleArm:
    return ur5_arm()


@pytest.fixture(scope="module")
def ur5_beam(ur5) -> sf.BeamModel:
    return sf.BeamModel(ur5, sf.TubeSection(0.08, 0.004), ALU)


def one_link(dh_row, gravity, dofs="planar") -> sf.FlexibleArm:
    """A massless one-link arm from a DH row, with its own gravity vector (world frame)."""
    arm = sf.FlexibleArm.from_urdf(sf.urdf_from_dh([dh_row]), dofs=dofs)
    arm.model.gravity = pin.Motion(np.array(gravity, dtype=float), np.zeros(3))
    return arm


# ---------------------------------------------------------------------- hand formulas
@pytest.mark.filterwarnings("ignore::semiflex_pin.BeamRangeWarning")  # -1.1: 1.1 % estimated
@pytest.mark.parametrize("angle", [0.0, 0.4, -1.1])
def test_single_massless_link_tip_load(angle):
    L, P = 0.7, 2.5
    arm = one_link([0.0, 0.0, L, 0.0], gravity=[0.0, -G, 0.0])
    beam = sf.BeamModel(arm, SECTION, ALU)
    E, A, Iz = ALU.youngs_modulus, SECTION.area, SECTION.iz
    fx, fy = -P * G * math.sin(angle), -P * G * math.cos(angle)
    expected = [[fx * L / (E * A), fy * L**3 / (3 * E * Iz), fy * L**2 / (2 * E * Iz)]]
    assert_close(beam([angle], P), expected, atol=0, rtol=1e-13)
    assert_close(beam.wrenches([angle], P), [[fx, fy, 0, 0, 0, 0]], atol=1e-13)
    assert_close(beam([angle], 0.0), np.zeros((1, 3)), atol=0)  # massless: no self-weight


def test_beam_along_z_uses_the_section_height_along_the_beam_y():
    # link along the z axis of its frame (DH d = L); gravity along -x of the world:
    # beam frame x = z, y = x, z = y of O^I (cyclic), so the load is along beam -y and
    # bends about beam z with Iz = w h^3 / 12 (h along O^I x).
    L, P = 0.5, 1.5
    arm = one_link([0.0, L, 0.0, 0.0], gravity=[-G, 0.0, 0.0], dofs="spatial")
    beam = sf.BeamModel(arm, SECTION, ALU)
    assert_close(beam.beam_rotations[0], [[0, 1, 0], [0, 0, 1], [1, 0, 0]], atol=1e-15)
    E, Iz = ALU.youngs_modulus, SECTION.iz
    F = P * G
    # (dx, dy, dz, dpsi, dbeta, dphi): tip moves -x, turns about -y
    expected = [[-F * L**3 / (3 * E * Iz), 0, 0, 0, -F * L**2 / (2 * E * Iz), 0]]
    assert_close(beam([0.0], P), expected, atol=1e-20, rtol=1e-13)


def test_spatial_out_of_plane_signs():
    # link along x, gravity along -z of O^I: dz = -F L^3/3EIy, dbeta = +F L^2/2EIy
    L, P = 0.6, 1.0
    arm = one_link([0.0, 0.0, L, 0.0], gravity=[0.0, 0.0, -G], dofs="spatial")
    beam = sf.BeamModel(arm, SECTION, ALU, timoshenko=False)
    E, Iy, F = ALU.youngs_modulus, SECTION.iy, P * G
    expected = [[0, 0, -F * L**3 / (3 * E * Iy), 0, F * L**2 / (2 * E * Iy), 0]]
    assert_close(beam([0.3], P), expected, atol=1e-22, rtol=1e-13)


def test_reference_link2_self_weight_and_payload():
    arm = sf.FlexibleArm.from_urdf(arm_urdf(), flexible_links=["link2"], dofs="planar")
    beam = RIG.beam_model(arm)
    L, m2 = RIG.lengths[1], RIG.link_mass(1)
    assert_close(beam.link_masses, [m2], atol=1e-15)
    E, A, Iz = RIG.youngs_modulus, RIG.area, RIG.section().iz
    theta = np.radians([25.0, -40.0])
    phi = theta.sum()
    gx, gy = -G * math.sin(phi), -G * math.cos(phi)  # gravity in link2's frame
    wx, wy = m2 * gx / L, m2 * gy / L
    self_weight = [wx * L**2 / (2 * E * A), wy * L**4 / (8 * E * Iz), wy * L**3 / (6 * E * Iz)]
    assert_close(beam(theta, 0.0)[0], self_weight, atol=0, rtol=1e-12)
    P = 2.0
    payload = [P * gx * L / (E * A), P * gy * L**3 / (3 * E * Iz), P * gy * L**2 / (2 * E * Iz)]
    assert_close(beam(theta, P)[0] - beam(theta, 0.0)[0], payload, atol=1e-20, rtol=1e-10)
    no_self = RIG.beam_model(arm, include_self_weight=False)
    assert_close(no_self(theta, P)[0], payload, atol=0, rtol=1e-12)
    assert_close(no_self(theta, 0.0), np.zeros((1, 3)), atol=0)


# ---------------------------------------------------------------------- weight where the mass is
def one_link_urdf(length: float, mass: float, com) -> str:
    """A one-link arm along x of its base (joint about z), its centre of mass at ``com``."""
    x, y, z = (float(c) for c in com)
    return f"""<?xml version="1.0"?>
<robot name="heavy">
  <link name="base_link"/>
  <joint name="joint1" type="revolute"><parent link="base_link"/><child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.2" upper="3.2" effort="1" velocity="1"/></joint>
  <link name="link1"><inertial><origin xyz="{x!r} {y!r} {z!r}" rpy="0 0 0"/>
    <mass value="{mass!r}"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/>
  </inertial></link>
  <joint name="tip_joint" type="fixed"><parent link="link1"/><child link="tip"/>
    <origin xyz="{length!r} 0 0" rpy="0 0 0"/></joint>
  <link name="tip"/>
</robot>
"""


def heavy_link(com, gravity, dofs="planar", length=0.6, mass=3.0, **options):
    """(arm, beam) of a one-link arm with its mass at ``com`` and its own gravity."""
    arm = sf.FlexibleArm.from_urdf(one_link_urdf(length, mass, com), dofs=dofs)
    arm.model.gravity = pin.Motion(np.array(gravity, dtype=float), np.zeros(3))
    return arm, sf.BeamModel(arm, SECTION, ALU, **options)


def continuum_tip(L, loads, points, EA, EIy, EIz, GJ, n=4001):
    """Tip (δ, r) of a linear cantilever along x by integrating its section loads.

    Independent of the beam formulas: the section at x carries the force F(x) and moment
    M(x) of everything beyond it (distributed force q and moment μ per length, constant
    over [0, L], and point forces F_j at p_j); the strains are F_x/EA and the curvatures
    (M_x/GJ, M_y/EIy, M_z/EIz); r(x) = ∫κ, δ(L) = ∫(ε x̂ + r × x̂) dx (Simpson's rule,
    exact for these polynomials).
    """
    from scipy.integrate import cumulative_simpson, simpson

    q, mu = loads
    x = np.linspace(0.0, L, n)
    ex = np.array([1.0, 0.0, 0.0])
    F = np.outer(L - x, q)
    M = np.outer(L - x, mu) + np.cross(np.outer((L - x) ** 2 / 2, ex), q)
    for force, where in points:
        beyond = (where[0] >= x)[:, None]  # a tip load acts on every section
        F += beyond * force
        M += beyond * np.cross(where[None, :] - np.outer(x, ex), force)
    kappa = M / np.array([GJ, EIy, EIz])
    r = cumulative_simpson(kappa, x=x, axis=0, initial=0.0)
    slope = np.outer(F[:, 0] / EA, ex) + np.cross(r, ex)
    return np.concatenate([simpson(slope, x=x, axis=0), r[-1]])


def _stiffness():
    E, G_ = ALU.youngs_modulus, ALU.shear_modulus
    return E * SECTION.area, E * SECTION.iy, E * SECTION.iz, G_ * SECTION.torsion_constant


def test_a_link_with_its_mass_nearer_the_tip_by_superposition():
    # mass at 0.7 L on the axis: f = 2 (L - a)/L = 0.6 of it uniform, 0.4 at the tip
    L, m, angle = 0.6, 3.0, 0.35
    arm, beam = heavy_link((0.7 * L, 0.0, 0.0), [0.0, -G, 0.0], length=L, mass=m)
    E, A, Iz = ALU.youngs_modulus, SECTION.area, SECTION.iz
    gx, gy = -G * math.sin(angle), -G * math.cos(angle)
    wx, wy, Px, Py = 0.6 * m * gx / L, 0.6 * m * gy / L, 0.4 * m * gx, 0.4 * m * gy
    expected = [
        wx * L**2 / (2 * E * A) + Px * L / (E * A),
        wy * L**4 / (8 * E * Iz) + Py * L**3 / (3 * E * Iz),
        wy * L**3 / (6 * E * Iz) + Py * L**2 / (2 * E * Iz),
    ]
    assert_close(beam([angle], 0.0)[0], expected, atol=0, rtol=1e-12)
    weight = beam.link_weights[0]
    assert (weight.uniform, weight.point) == (pytest.approx(0.6, rel=1e-14), L)
    # the same mass nearer the base: the rest (0.4 m) sits on the clamp
    _, near_base = heavy_link((0.3 * L, 0.0, 0.0), [0.0, -G, 0.0], length=L, mass=m)
    uniform_only = [wx * L**2 / (2 * E * A), wy * L**4 / (8 * E * Iz), wy * L**3 / (6 * E * Iz)]
    assert_close(near_base([angle], 0.0)[0], uniform_only, atol=0, rtol=1e-12)
    # the uniform bar, whatever the centre of mass: w = m g / L
    _, bar = heavy_link(
        (0.7 * L, 0.0, 0.0), [0.0, -G, 0.0], length=L, mass=m, weight_placement="uniform"
    )
    w = [m * gx / L, m * gy / L]
    bar_expected = [
        w[0] * L**2 / (2 * E * A),
        w[1] * L**4 / (8 * E * Iz),
        w[1] * L**3 / (6 * E * Iz),
    ]
    assert_close(bar([angle], 0.0)[0], bar_expected, atol=0, rtol=1e-12)


def test_a_centre_of_mass_beyond_the_end_is_a_rigid_tip_load():
    L, m = 0.6, 3.0
    c = np.array([1.25 * L, 0.04, 0.0])
    arm, beam = heavy_link(c, [0.0, -G, 0.0], length=L, mass=m)
    E, A, Iz = ALU.youngs_modulus, SECTION.area, SECTION.iz
    angle = -0.5
    gx, gy = -G * math.sin(angle), -G * math.cos(angle)
    F = m * np.array([gx, gy])
    Mz = (c[0] - L) * F[1] - c[1] * F[0]  # about the link's end
    expected = [
        F[0] * L / (E * A),
        F[1] * L**3 / (3 * E * Iz) + Mz * L**2 / (2 * E * Iz),
        F[1] * L**2 / (2 * E * Iz) + Mz * L / (E * Iz),
    ]
    assert_close(beam([angle], 0.0)[0], expected, atol=0, rtol=1e-12)
    # before the start: the clamp carries it all
    _, before = heavy_link((-0.1, 0.03, 0.0), [0.0, -G, 0.0], length=L, mass=m)
    assert_close(before([angle], 0.0), np.zeros((1, 3)), atol=0)


@pytest.mark.parametrize(
    "com",
    [(0.61, -0.076, 0.02), (0.18, 0.05, -0.03), (0.3, 0.0, 0.04), (0.9, 0.0, 0.0)],
    ids=["ur5_like", "near_base", "offset_mid_span", "near_tip_on_axis"],
)
def test_the_link_weight_matches_its_integrated_section_loads(com):
    # spatial, an oblique gravity: axial, both bending planes and torsion at once
    L, m = 1.0, 0.3
    theta = np.array([0.4])
    gravity = np.array([2.0, -7.0, 5.0])
    arm, beam = heavy_link(com, gravity, dofs="spatial", length=L, mass=m)
    c, s = math.cos(theta[0]), math.sin(theta[0])
    g = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]]) @ gravity  # in O_1^I
    a, e = com[0], np.array([0.0, com[1], com[2]])
    f = 2 * min(a, L - a) / L
    q = f * m * g / L
    points = [(m * (1 - f) * g, np.array([L, 0.0, 0.0]) + e)] if a > L / 2 else []
    tip = continuum_tip(L, (q, np.cross(e, q)), points, *_stiffness())
    assert_close(beam(theta, 0.0)[0], tip, atol=1e-18, rtol=1e-9)
    # with the shear terms: Timoshenko adds only the shear of the forces
    _, shear = heavy_link(com, gravity, dofs="spatial", length=L, mass=m, timoshenko=True)
    kGA = SECTION.shear_factor(ALU.poissons_ratio) * ALU.shear_modulus * SECTION.area
    sheared = q * L**2 / (2 * kGA) + sum((force * L / kGA for force, _ in points), np.zeros(3))
    added = shear(theta, 0.0)[0] - beam(theta, 0.0)[0]
    assert_close(added, [0.0, *sheared[1:], 0.0, 0.0, 0.0], atol=1e-18, rtol=1e-9)
    # batch is the single call, the analytic jacobian the finite differences
    thetas = RNG.uniform(-3, 3, (6, 1))
    payloads = RNG.uniform(0, 0.3, 6)
    single = np.stack([beam(t, p) for t, p in zip(thetas, payloads)])
    assert rel_err(beam.batch(thetas, payloads), single) < 1e-14
    J = numerical_jacobian(lambda t: beam(t, 0.2), theta)
    assert rel_err(beam.jacobian(theta, 0.2), J) < 1e-8


def test_ur5_weight_at_the_centre_of_mass_differs_from_the_uniform_bar(ur5):
    com = sf.BeamModel(ur5, sf.TubeSection(0.06, 0.003), ALU)
    bar = sf.BeamModel(ur5, sf.TubeSection(0.06, 0.003), ALU, weight_placement="uniform")
    upper = com.link_weights[0]
    assert upper.axial / upper.length == pytest.approx(0.61, abs=0.01)
    assert np.linalg.norm(upper.offset) == pytest.approx(0.076, abs=0.001)
    assert bar.link_weights[0].uniform == 1.0 and not bar.link_weights[0].offset.any()
    theta = np.array([0.3, -0.8, 1.2, -0.4, 0.7, 0.2])
    assert 0.03 < rel_err(bar(theta, 2.0), com(theta, 2.0)) < 0.2
    assert_close(bar.wrenches(theta, 2.0), com.wrenches(theta, 2.0), atol=0)  # same loads
    assert repr(bar).endswith("weight_placement='uniform')")


def test_the_rig_bars_are_uniform_bars_bit_for_bit(ref_planar, ref_spatial):
    for arm in (ref_planar, ref_spatial):
        com = RIG.beam_model(arm)
        bar = RIG.beam_model(arm, weight_placement="uniform")
        assert [w.uniform for w in com.link_weights] == [1.0, 1.0]
        assert not np.array([w.offset for w in com.link_weights]).any()
        assert np.array_equal(com.self_weight_compliance, bar.self_weight_compliance)


def test_bad_weight_placement(ref_planar):
    with raises_exactly(
        sf.InvalidOptionError, "weight_placement must be one of 'com', 'uniform', got 'middle'"
    ):
        RIG.beam_model(ref_planar, weight_placement="middle")
    with raises_exactly(
        sf.InvalidOptionError,
        "weight_placement='uniform' is a linear-model approximation; nonlinear=True places "
        "each link's weight at its centre of mass (weight_placement='com')",
    ):
        RIG.beam_model(ref_planar, weight_placement="uniform", nonlinear=True)


def arm_urdf():
    from semiflex_pin.paper.rig import REFERENCE_URDF, data_path

    return data_path(REFERENCE_URDF)


def test_reference_link1_wrench_by_hand(ref_planar):
    beam = ref_planar.deflection_model
    theta, P = np.radians([20.0, 30.0]), 3.0
    m2, a2 = RIG.link_mass(1), RIG.lengths[1]
    g1 = G * np.array([-math.sin(theta[0]), -math.cos(theta[0])])  # gravity in O_1^I
    d = np.array([math.cos(theta[1]), math.sin(theta[1])])  # link2 direction in O_1^I
    arm_moment = (m2 * a2 / 2 + P * a2) * d
    force = (m2 + P) * g1
    mz = arm_moment[0] * g1[1] - arm_moment[1] * g1[0]
    w = beam.wrenches(theta, P)
    assert_close(w[0], [force[0], force[1], 0, 0, 0, mz], atol=1e-12)
    phi = theta.sum()
    assert_close(w[1], [-P * G * math.sin(phi), -P * G * math.cos(phi), 0, 0, 0, 0], atol=1e-12)
    # and the deflection is the compliance times that wrench plus the self-weight term
    E, A, Iz, L = RIG.youngs_modulus, RIG.area, RIG.section().iz, RIG.lengths[0]
    m1 = RIG.link_mass(0)
    wx, wy = m1 * g1 / L
    expected = [
        force[0] * L / (E * A) + wx * L**2 / (2 * E * A),
        force[1] * L**3 / (3 * E * Iz) + mz * L**2 / (2 * E * Iz) + wy * L**4 / (8 * E * Iz),
        force[1] * L**2 / (2 * E * Iz) + mz * L / (E * Iz) + wy * L**3 / (6 * E * Iz),
    ]
    assert_close(beam(theta, P)[0], expected, atol=0, rtol=1e-12)


@pytest.mark.parametrize("which", ["planar", "spatial"])
def test_payload_term_is_compliance_times_payload_weight(which, ref_planar, ref_spatial):
    arm = ref_planar if which == "planar" else ref_spatial
    beam = arm.deflection_model
    theta = np.radians([9.0, -35.0])
    diff = beam(theta, 2.0) - beam(theta, 0.0)
    assert_close(diff, 2.0 * (beam(theta, 1.0) - beam(theta, 0.0)), atol=1e-18, rtol=1e-9)
    # payload wrench across O_i^I: weight P g at the tip, moment about O_i^I
    pay = beam.wrenches(theta, 2.0) - beam.wrenches(theta, 0.0)
    full = np.einsum("mij,mj->mi", beam.compliance, pay)
    rows = [0, 1, 5] if which == "planar" else slice(None)
    assert_close(diff, full[:, rows], atol=1e-18, rtol=1e-9)


def test_timoshenko_adds_exactly_the_shear_terms(ref_planar):
    theta, P = np.radians([14.0, 20.0]), 1.0
    eb = RIG.beam_model(ref_planar)
    ti = RIG.beam_model(ref_planar, timoshenko=True)
    kappa = RIG.section().shear_factor(RIG.poissons_ratio)
    GA = RIG.material().shear_modulus * RIG.area
    w = eb.wrenches(theta, P)
    grav = np.array([[-G * math.sin(a), -G * math.cos(a)] for a in np.cumsum(theta)])
    diff = ti(theta, P) - eb(theta, P)
    for i, L in enumerate(RIG.lengths):
        qy = RIG.link_mass(i) * grav[i, 1] / L
        expected_dy = L / (kappa * GA) * w[i, 1] + qy * L**2 / (2 * kappa * GA)
        assert_close(diff[i], [0.0, expected_dy, 0.0], atol=1e-22, rtol=1e-9)
    no_self = RIG.beam_model(ref_planar, timoshenko=True, include_self_weight=False)
    base = RIG.beam_model(ref_planar, include_self_weight=False)
    d = no_self(theta, P) - base(theta, P)
    assert_close(
        d[:, 1],
        [L / (kappa * GA) * w[i, 1] for i, L in enumerate(RIG.lengths)],
        atol=1e-22,
        rtol=1e-9,
    )


# ---------------------------------------------------------------------- vs Pinocchio
def gravity_with_payload(arm: sf.FlexibleArm, theta, payload) -> np.ndarray:
    """Generalised gravity of the extended model at zero deflection, payload as a body."""
    model = pin.Model(arm.model)
    tip = model.frames[arm.frame_id(arm.tip_frame)]
    model.appendBodyToJoint(
        tip.parentJoint,
        pin.Inertia(payload, tip.placement.translation, np.zeros((3, 3))),
        pin.SE3.Identity(),
    )
    return pin.computeGeneralizedGravity(model, model.createData(), arm.configuration(theta))


@pytest.mark.parametrize("which", ["planar", "spatial", "ur5"])
def test_wrench_matches_generalised_gravity(which, ref_planar, ref_spatial, ur5, ur5_beam):
    arm, beam = {
        "planar": (ref_planar, ref_planar.deflection_model),
        "spatial": (ref_spatial, ref_spatial.deflection_model),
        "ur5": (ur5, ur5_beam),
    }[which]
    n = len(arm.joint_names)
    for theta, P in [(RNG.uniform(-2, 2, n), 0.0), (RNG.uniform(-2, 2, n), 2.7)]:
        tau = gravity_with_payload(arm, theta, P)
        w = beam.wrenches(theta, P)
        checked = 0
        for i, info in enumerate(arm.extended.flexible):
            joint = info.distal_joint
            if joint not in arm.joint_names:
                continue
            jid = arm.model.getJointId(joint)
            # the joint's frame is O_i^I at zero deflection, and its motion subspace S is a
            # pure rotation: tau = S^T (wrench on the subtree) = -axis . moment
            tau_j = tau[arm.model.joints[jid].idx_v]
            assert tau_j == pytest.approx(-_joint_axis(arm, jid) @ w[i, 3:], rel=1e-12, abs=1e-12)
            checked += 1
        assert checked == {"planar": 1, "spatial": 1, "ur5": 2}[which]


def _joint_axis(arm, jid) -> np.ndarray:
    data = arm.model.createData()
    pin.computeJointJacobians(arm.model, data, pin.neutral(arm.model))
    return pin.getJointJacobian(arm.model, data, jid, pin.LOCAL)[3:, arm.model.joints[jid].idx_v]


def test_root_torque_is_the_link1_wrench_plus_its_own_weight(ref_planar):
    # joint1 holds everything: tau1 = -(Mz of the load across O_1^I, moved to joint1) + link1
    beam = ref_planar.deflection_model
    theta, P = np.radians([17.0, 44.0]), 1.3
    tau = gravity_with_payload(ref_planar, theta, P)
    w = beam.wrenches(theta, P)[0]
    a1, m1 = RIG.lengths[0], RIG.link_mass(0)
    moment_at_joint1 = w[5] + a1 * w[1]  # r = (a1, 0) in link1's frame
    own = m1 * G * a1 / 2 * math.cos(theta[0])
    assert tau[0] == pytest.approx(-moment_at_joint1 + own, rel=1e-12)


def test_spatial_matches_planar_on_the_reference_arm(ref_planar, ref_spatial):
    for _ in range(5):
        theta, P = RNG.uniform(-3, 3, 2), RNG.uniform(0, 3)
        planar = ref_planar.deflection_model(theta, P)
        spatial = ref_spatial.deflection_model(theta, P)
        assert_close(spatial[:, [0, 1, 5]], planar, atol=0, rtol=0 + 1e-12)
        assert np.abs(spatial[:, 2:5]).max() < 1e-14 * np.abs(planar).max()


def test_ur5_is_finite_plausible_and_consistent(ur5, ur5_beam):
    theta = np.array([0.3, -1.0, 1.2, -0.5, 1.1, 0.2])
    eps = ur5_beam(theta, 2.0)
    assert eps.shape == (2, 6) and np.isfinite(eps).all()
    assert 1e-7 < np.abs(eps[:, :3]).max() < 5e-3  # 80x4 mm aluminium tube, metres
    # the beam axis of the upper arm is the elbow offset, not O^I's x
    axis = np.array([0.0, -0.1197, 0.425]) / np.linalg.norm([0.0, -0.1197, 0.425])
    assert_close(ur5_beam.beam_rotations[0][:, 0], axis, atol=1e-12)
    # the loads do positive work, and the tips sag along gravity
    w = ur5_beam.wrenches(theta, 2.0)
    no_self = sf.BeamModel(ur5, sf.TubeSection(0.08, 0.004), ALU, include_self_weight=False)
    eps_ns = no_self(theta, 2.0)
    assert (np.einsum("mi,mi->m", w, eps_ns) > 0).all()
    pin.forwardKinematics(ur5.model, ur5.data, ur5.configuration(theta))
    for i, info in enumerate(ur5.extended.flexible):
        R = ur5.data.oMi[ur5.model.getJointId(info.joints[0])].rotation
        assert (R @ eps_ns[i, :3]) @ ur5.model.gravity.linear > 0
    thetas = RNG.uniform(-3, 3, (12, 6))
    payloads = RNG.uniform(0, 3, 12)
    single = np.stack([ur5_beam(t, p) for t, p in zip(thetas, payloads)])
    assert rel_err(ur5_beam.batch(thetas, payloads), single) < 1e-14


# ---------------------------------------------------------------------- batch, jacobian
@pytest.mark.parametrize("which", ["planar", "spatial"])
def test_batch_equals_single_and_chunking(which, ref_planar, ref_spatial, monkeypatch):
    beam = (ref_planar if which == "planar" else ref_spatial).deflection_model
    thetas = RNG.uniform(-3, 3, (50, 2))
    payloads = RNG.uniform(0, 3, 50)
    payloads[:5] = 0.0
    single = np.stack([beam(t, p) for t, p in zip(thetas, payloads)])
    whole = beam.batch(thetas, payloads)
    for k in range(50):
        assert rel_err(whole[k], single[k]) < 5e-15
    monkeypatch.setattr(dm, "BATCH_CHUNK", 7)
    assert_close(beam.batch(thetas, payloads), whole, atol=0, rtol=1e-15)
    assert beam.batch(np.zeros((0, 2)), np.zeros(0)).shape == (0,) + beam.arm.deflection_shape


def test_single_call_reads_gravity_each_time_and_follows_a_new_model():
    arm = sf.load_reference_arm()
    beam = arm.deflection_model
    theta = np.array([0.3, -0.8])
    before = beam(theta, 1.5)
    arm.model.gravity = pin.Motion(np.array([0.0, 0.0, -2.0 * G]), np.zeros(3))
    assert_close(beam(theta, 1.5), 2.0 * before, atol=0, rtol=1e-15)
    arm.model = pin.Model(arm.model)
    arm.model.gravity = pin.Motion(np.array([0.0, 0.0, -3.0 * G]), np.zeros(3))
    assert_close(beam(theta, 1.5), 3.0 * before, atol=0, rtol=1e-14)


def test_continuous_joint_gives_the_revolute_deflection(ref_planar):
    text = ref_planar.extended.source.read_text()
    xml = text.replace('name="joint2" type="revolute"', 'name="joint2" type="continuous"')
    arm = sf.FlexibleArm.from_urdf(xml)
    revolute, continuous = RIG.beam_model(ref_planar), RIG.beam_model(arm)
    for theta, P in ((np.array([0.3, 2.5]), 1.0), (np.array([-1.0, -0.4]), 0.0)):
        assert rel_err(continuous(theta, P), revolute(theta, P)) < 1e-14
        assert rel_err(continuous.batch(theta[None], [P])[0], continuous(theta, P)) < 5e-15


@pytest.mark.parametrize("which", ["planar", "spatial", "ur5"])
def test_analytic_jacobian_matches_finite_differences(which, ref_planar, ref_spatial, ur5_beam):
    beam = {
        "planar": ref_planar.deflection_model,
        "spatial": ref_spatial.deflection_model,
        "ur5": ur5_beam,
    }[which]
    n = len(beam.arm.joint_names)
    for P in (0.0, 2.0):
        theta = RNG.uniform(-2, 2, n)
        J = beam.jacobian(theta, P)
        assert J.shape == beam.arm.deflection_shape + (n,)
        Jn = numerical_jacobian(lambda t, P=P: beam(t, P), theta, eps=1e-6)
        assert rel_err(J, Jn) < 1e-8
        thetas = np.stack([theta, theta + 0.1])
        assert_close(beam.batch_jacobian(thetas, [P, P])[0], J, atol=0, rtol=1e-15)


def test_default_jacobian_of_a_callable():
    model = sf.CallableDeflection(lambda t, p: np.array([[np.sin(t[0]) * p, t[1] ** 2, 0.0]]))
    J = model.jacobian(np.array([0.3, 0.5]), 2.0)
    assert_close(J, [[[2 * math.cos(0.3), 0.0], [0.0, 1.0], [0.0, 0.0]]], atol=1e-8)


def test_prismatic_joint_chain():
    # a prismatic joint beyond the flexible link moves the payload: wrench and jacobian
    urdf = """<robot name="p">
      <link name="base_link"/>
      <joint name="j1" type="revolute"><parent link="base_link"/><child link="l1"/>
        <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
      <link name="l1"><inertial><origin xyz="0.2 0 0"/><mass value="1.0"/>
        <inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial></link>
      <joint name="j2" type="prismatic"><parent link="l1"/><child link="l2"/>
        <origin xyz="0.4 0 0"/><axis xyz="1 0 0"/>
        <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
      <link name="l2"><inertial><origin xyz="0.1 0 0"/><mass value="0.5"/>
        <inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial></link>
      <joint name="tj" type="fixed"><parent link="l2"/><child link="tip"/>
        <origin xyz="0.2 0 0"/></joint>
      <link name="tip"/></robot>"""
    arm = sf.FlexibleArm.from_urdf(urdf, flexible_links=["l1"], dofs="spatial")
    arm.model.gravity = pin.Motion(np.array([0.0, -G, 0.0]), np.zeros(3))
    beam = sf.BeamModel(arm, SECTION, ALU)
    theta, P = np.array([0.4, 0.15]), 1.0
    w = beam.wrenches(theta, P)[0]
    g1 = G * np.array([-math.sin(0.4), -math.cos(0.4), 0.0])
    mz = (0.5 * (0.15 + 0.1) + P * (0.15 + 0.2)) * g1[1]
    assert_close(w, [*(1.5 * g1), 0, 0, mz], atol=1e-12)
    Jn = numerical_jacobian(lambda t: beam(t, P), theta, eps=1e-6)
    assert rel_err(beam.jacobian(theta, P), Jn) < 1e-8
    thetas = RNG.uniform(-1, 1, (6, 2))
    single = np.stack([beam(t, P) for t in thetas])
    assert rel_err(beam.batch(thetas, np.full(6, P)), single) < 1e-14


# ---------------------------------------------------------------------- sections, material
def test_section_properties():
    r = sf.RectangularSection(width=0.04, height=0.01)
    assert (r.area, r.iz, r.iy) == pytest.approx((4e-4, 0.04 * 1e-6 / 12, 0.01 * 0.04**3 / 12))
    # Roark's J vs the exact series for a 4:1 rectangle (beta = 0.281 a b^3)
    assert r.torsion_constant == pytest.approx(0.281 * 0.04 * 0.01**3, rel=3e-3)
    assert sf.RectangularSection(0.02, 0.02).torsion_constant == pytest.approx(
        0.1406 * 0.02**4, rel=3e-3
    )
    assert r.shear_factor() == pytest.approx(5 / 6)
    c = sf.CircularSection(0.02)
    assert c.torsion_constant == pytest.approx(c.iy + c.iz)
    assert c.shear_factor() == pytest.approx(6 / 7)
    t = sf.TubeSection(0.05, 0.002)
    assert t.area == pytest.approx(math.pi * (0.05**2 - 0.046**2) / 4)
    assert t.torsion_constant == pytest.approx(math.pi * (0.05**4 - 0.046**4) / 32)
    assert t.shear_factor() == pytest.approx(0.5, abs=0.03)
    assert sf.TubeSection(0.05, 0.0249999).shear_factor() == pytest.approx(6 / 7, rel=1e-3)


def test_material():
    assert ALU.shear_modulus == pytest.approx(69e9 / (2 * 1.33))
    assert sf.Material(1e9, 1000.0, 0.3, shear_modulus=5e8).shear_modulus == 5e8
    assert sf.Material.steel().youngs_modulus == 200e9


@pytest.mark.parametrize(
    "make, exc, message",
    [
        (
            lambda: sf.RectangularSection(-0.04, 0.01),
            sf.ParameterError,
            "width must be a finite number > 0 [m], got -0.04",
        ),
        (
            lambda: sf.RectangularSection(0.04, 0.0),
            sf.ParameterError,
            "height must be a finite number > 0 [m], got 0.0",
        ),
        (
            lambda: sf.CircularSection(float("nan")),
            sf.ParameterError,
            "diameter must be a finite number > 0 [m], got nan",
        ),
        (
            lambda: sf.TubeSection(0.05, 0.03),
            sf.ParameterError,
            "wall_thickness must be < outer_diameter/2 = 0.025 m, got 0.03",
        ),
        (
            lambda: sf.TubeSection(float("inf"), 0.001),
            sf.ParameterError,
            "outer_diameter must be a finite number > 0 [m], got inf",
        ),
        (
            lambda: sf.Material(0.0, 2700.0),
            sf.ParameterError,
            "youngs_modulus must be a finite number > 0 [Pa], got 0.0",
        ),
        (
            lambda: sf.Material(69e9, -1.0),
            sf.ParameterError,
            "density must be a finite number > 0 [kg/m^3], got -1.0",
        ),
        (
            lambda: sf.Material(69e9, 2700.0, 0.5),
            sf.ParameterError,
            "poissons_ratio must be in (-1, 0.5), got 0.5",
        ),
        (
            lambda: sf.Material(69e9, 2700.0, shear_modulus="x"),
            sf.ParameterError,
            "shear_modulus must be a finite number > 0 [Pa], got 'x'",
        ),
    ],
)
def test_bad_section_and_material(make, exc, message):
    with raises_exactly(exc, message):
        make()


# ---------------------------------------------------------------------- bad inputs
def test_bad_model_inputs(ref_planar):
    beam = ref_planar.deflection_model
    with raises_exactly(sf.ParameterError, "payload must be >= 0 kg, got -1.0"):
        beam([0.1, 0.2], -1.0)
    with raises_exactly(sf.NonFiniteError, "payload must be finite [kg], got nan"):
        beam([0.1, 0.2], float("nan"))
    with raises_exactly(sf.ShapeError, "payload must be a single number [kg], got [1.0, 2.0]"):
        beam([0.1, 0.2], [1.0, 2.0])
    with raises_exactly(sf.ShapeError, "payload must be a single number [kg], got 'a'"):
        beam.wrenches([0.1, 0.2], "a")
    with raises_exactly(
        sf.ShapeError,
        "theta must have shape (2,) [rad], one per joint of ('joint1', 'joint2'), got shape (3,)",
    ):
        beam([0.1, 0.2, 0.3], 1.0)
    with raises_exactly(sf.ParameterError, "payloads must be >= 0 kg, got -2.0 at index 1"):
        beam.batch(np.zeros((3, 2)), [0.0, -2.0, 1.0])
    with raises_exactly(
        sf.ShapeError, "payloads must have shape (3,) [kg], one per configuration, got shape (2,)"
    ):
        beam.batch(np.zeros((3, 2)), [0.0, 1.0])
    with raises_exactly(
        sf.ShapeError,
        "thetas must have shape (3, 2) [rad], one row per configuration, got shape (3, 3)",
    ):
        beam.batch(np.zeros((3, 3)), np.zeros(3))
    with raises_exactly(
        sf.ShapeError, "thetas must be a numeric array of shape (N, 2) [rad], got shape (2,)"
    ):
        beam.batch(np.zeros(2), np.zeros(1))
    with raises_exactly(sf.ParameterError, "payload must be >= 0 kg, got -0.5"):
        beam.jacobian([0.0, 0.0], -0.5)


def test_bad_beam_model_arguments(ref_planar):
    with raises_exactly(
        sf.UnknownNameError,
        "sections names 'link3', which is not a flexible link; flexible links are: link1, link2",
    ):
        sf.BeamModel(ref_planar, {"link1": SECTION, "link3": SECTION}, ALU)
    with raises_exactly(
        sf.ParameterError,
        "material has no entry for link 'link2'; give one for every flexible link "
        "('link1', 'link2') or a single Material",
    ):
        sf.BeamModel(ref_planar, SECTION, {"link1": ALU})
    with raises_exactly(
        sf.ParameterError,
        "sections must be a Section or a dict link name -> Section, got 0.01",
    ):
        sf.BeamModel(ref_planar, 0.01, ALU)
    with raises_exactly(sf.ParameterError, "sections['link2'] must be a Section, got 3"):
        sf.BeamModel(ref_planar, {"link1": SECTION, "link2": 3}, ALU)
    with raises_exactly(sf.ParameterError, "arm must be a FlexibleArm, got 'arm'"):
        sf.BeamModel("arm", SECTION, ALU)


def test_per_link_sections(ref_planar):
    stiff = sf.RectangularSection(0.04, 0.05)
    mixed = sf.BeamModel(ref_planar, {"link1": stiff, "link2": SECTION}, ALU)
    one = sf.BeamModel(ref_planar, SECTION, ALU)
    theta = np.radians([10.0, 10.0])
    assert_close(mixed(theta, 1.0)[1], one(theta, 1.0)[1], atol=0)
    assert abs(mixed(theta, 1.0)[0, 1]) < abs(one(theta, 1.0)[0, 1]) / 10


def test_callable_deflection_checks_its_output():
    def flat(theta, payload):
        return np.full((2, 3), payload)

    model = sf.CallableDeflection(flat, shape=(2, 3))
    assert_close(model([0.0, 0.0], 2.0), np.full((2, 3), 2.0), atol=0)
    with raises_exactly(
        sf.ShapeError,
        "deflection function test_callable_deflection_checks_its_output.<locals>.flat must "
        "return shape (3, 3), got shape (2, 3)",
    ):
        sf.CallableDeflection(flat, shape=(3, 3))([0.0], 1.0)
    bad = sf.CallableDeflection(lambda t, p: [[float("nan")]])
    with raises_exactly(
        sf.NonFiniteError,
        "deflection function test_callable_deflection_checks_its_output.<locals>.<lambda> "
        "returned a non-finite value at theta=[0.5], "
        "payload=1.0: [[nan]]",
    ):
        bad([0.5], 1.0)
    with raises_exactly(
        sf.ShapeError,
        "deflection function test_callable_deflection_checks_its_output.<locals>.<lambda> "
        "returned 'x', not an array",
    ):
        sf.CallableDeflection(lambda t, p: "x")([0.5], 1.0)
    with raises_exactly(sf.ParameterError, "f must be callable as f(theta, payload), got 3"):
        sf.CallableDeflection(3)
    with raises_exactly(sf.ParameterError, "payload must be >= 0 kg, got -1.0"):
        model([0.0, 0.0], -1.0)
    assert_close(model.batch([[0.0, 0.0], [1.0, 1.0]], [1.0, 2.0])[1], np.full((2, 3), 2.0))


# ---------------------------------------------------------------------- arm integration
def test_reference_arm_has_the_rig_beam_model(ref_planar, ref_spatial):
    for arm in (ref_planar, ref_spatial):
        model = arm.deflection_model
        assert isinstance(model, sf.BeamModel)
        assert model.sections == {"link1": RIG.section(), "link2": RIG.section()}
        assert model.materials["link1"] == RIG.material()
        assert_close(model.link_masses, [RIG.link_mass(0), RIG.link_mass(1)], atol=1e-15)


def test_rig_height_flows_into_the_compliance(tmp_path):
    import json

    from semiflex_pin.paper.rig import REFERENCE_RIG, data_path, reference_urdf

    raw = json.loads(data_path(REFERENCE_RIG).read_text())
    raw["section"]["height"] = 0.02
    path = tmp_path / "rig.json"
    path.write_text(json.dumps(raw))
    rig = ReferenceRig.from_json(path)
    arm = sf.FlexibleArm.from_urdf(reference_urdf(rig), dofs="planar")
    beam = rig.beam_model(arm)
    assert beam.sections["link1"].height == 0.02
    assert_close(beam.link_masses, [rig.link_mass(0), rig.link_mass(1)], atol=1e-15)
    L, Iz = rig.lengths[1], rig.section().iz
    assert beam.compliance[1, 1, 1] == pytest.approx(L**3 / (3 * rig.youngs_modulus * Iz))


def test_arm_deflection_and_tip_position(ref_planar):
    theta, P = np.radians([20.0, 30.0]), 3.0
    eps = ref_planar.deflection(theta, payload=P)
    assert_close(eps, ref_planar.deflection_model(theta, P), atol=0)
    for lin in (False, True):
        p = ref_planar.tip_position(theta, payload=P, linearized=lin)
        assert_close(p, ref_planar.forward_kinematics(theta, eps, linearized=lin)[:3, 3], atol=0)
    assert_close(ref_planar.deflection(theta), ref_planar.deflection_model(theta, 0.0), atol=0)


def test_set_deflection_model():
    arm = sf.load_reference_arm()
    arm.set_deflection_model(lambda t, p: np.full((2, 3), 1e-6 * p))
    assert isinstance(arm.deflection_model, sf.CallableDeflection)
    assert_close(arm.deflection([0.1, 0.2], 2.0), np.full((2, 3), 2e-6), atol=0)
    arm.set_deflection_model(lambda t, p: np.zeros((3, 3)))
    with raises_exactly(
        sf.ShapeError,
        "deflection function test_set_deflection_model.<locals>.<lambda> must return shape "
        "(2, 3), got shape (3, 3)",
    ):
        arm.deflection([0.1, 0.2], 2.0)
    with raises_exactly(
        sf.InvalidOptionError,
        "deflection model must be a DeflectionModel, a function f(theta, payload) or None, got 3",
    ):
        arm.set_deflection_model(3)
    arm.set_deflection_model(None)
    with raises_exactly(
        sf.InvalidOptionError, "no deflection model attached: call arm.set_deflection_model(...)"
    ):
        arm.deflection([0.1, 0.2])
    with raises_exactly(
        sf.InvalidOptionError, "no deflection model attached: call arm.set_deflection_model(...)"
    ):
        arm.tip_position([0.1, 0.2], 1.0)

    class Wrong(sf.DeflectionModel):
        def __call__(self, theta, payload=0.0):
            return np.zeros((2, 6))

    arm.set_deflection_model(Wrong())
    with raises_exactly(
        sf.ShapeError,
        "output of deflection model Wrong() must have shape (2, 3) (rows (dx, dy, dphi) "
        "[m, rad] for links ('link1', 'link2')), got shape (2, 6)",
    ):
        arm.deflection([0.1, 0.2])


def test_panda_with_off_chain_fingers():
    # fingers off the chain (tip panda_hand) are lumped at their neutral value in batch
    arm = sf.FlexibleArm.from_urdf(
        example_robot_data.load("panda").urdf,
        flexible_links=["panda_link2", "panda_link4"],
        dofs="spatial",
        tip_frame="panda_hand",
    )
    beam = sf.BeamModel(arm, sf.CircularSection(0.1), ALU)
    thetas = RNG.uniform(-2, 2, (8, 7))
    payloads = RNG.uniform(0, 3, 8)
    single = np.stack([beam(t, p) for t, p in zip(thetas, payloads)])
    assert rel_err(beam.batch(thetas, payloads), single) < 1e-14
    tau = gravity_with_payload(arm, thetas[0], payloads[0])
    w = beam.wrenches(thetas[0], payloads[0])
    jid = arm.model.getJointId("panda_joint5")  # just beyond panda_link4's distal frame
    expected = -_joint_axis(arm, jid) @ w[1, 3:]
    assert tau[arm.model.joints[jid].idx_v] == pytest.approx(expected, rel=1e-12)


def test_zero_length_link():
    # named: the default choice of links leaves zero-length links rigid
    arm = sf.FlexibleArm.from_urdf(
        sf.urdf_from_dh([[0, 0, 0.5, 0], [0, 0, 0, 0]]), ["link1", "link2"], dofs="planar"
    )
    with raises_exactly(
        sf.ParameterError,
        "link 'link2' has length 0.0 m: a beam needs its distal frame away from its own frame",
    ):
        sf.BeamModel(arm, SECTION, ALU)


# ---------------------------------------------------------------------- range of the linear model
def elastica_tip(transverse: float, compression: float, length: float, ei: float, ea: float):
    """Tip (x, y) of a clamped extensible elastica under dead tip loads, by solve_bvp.

    The beam starts along +x at the origin; the tip load is ``transverse`` along +y and
    ``compression`` along −x [N]. State (θ, θ', x, y) over the arc length s of the
    unstretched beam: E·I·θ' is the moment of the tip load about the point at s, so
    θ'' = (Fx sin θ − Fy cos θ)·λ/(E·I), x' = λ cos θ, y' = λ sin θ with the stretch
    λ = 1 + (axial force)/(E·A); θ(0) = 0, θ'(L) = 0, x(0) = y(0) = 0.
    """
    fx, fy = -compression, transverse

    def rhs(s, y):
        th = y[0]
        stretch = 1.0 + (fx * np.cos(th) + fy * np.sin(th)) / ea
        return np.vstack(
            [
                y[1],
                (fx * np.sin(th) - fy * np.cos(th)) * stretch / ei,
                stretch * np.cos(th),
                stretch * np.sin(th),
            ]
        )

    def bc(a, b):
        return np.array([a[0], b[1], a[2], a[3]])

    s = np.linspace(0.0, length, 101)
    guess = np.zeros((4, s.size))
    guess[2] = s
    sol = solve_bvp(rhs, bc, s, guess, tol=1e-10, max_nodes=100_000)
    assert sol.success, sol.message
    return float(sol.y[2, -1]), float(sol.y[3, -1])


def elliptic_tip(alpha: float):
    """Tip (x, y)/L of the inextensible elastica with a transverse tip load, α = P·L²/(E·I).

    Classical solution (e.g. Bisshopp & Drucker 1945): with the tip angle φ0,
    m = (1 + sin φ0)/2 and sin φ1 = 1/√(2m): √α = K(m) − F(φ1, m),
    x/L = √(2 sin φ0 / α), y/L = 1 − (2/√α)·(E(m) − E(φ1, m)).
    """

    def amplitude(phi0):
        m = (1.0 + math.sin(phi0)) / 2.0
        return math.asin(1.0 / math.sqrt(2.0 * m)), m

    def residual(phi0):
        phi1, m = amplitude(phi0)
        return ellipk(m) - ellipkinc(phi1, m) - math.sqrt(alpha)

    phi0 = brentq(residual, 1e-12, math.pi / 2 - 1e-12, xtol=1e-15)
    phi1, m = amplitude(phi0)
    x = math.sqrt(2.0 * math.sin(phi0) / alpha)
    y = 1.0 - 2.0 / math.sqrt(alpha) * (ellipe(m) - ellipeinc(phi1, m))
    return x, y


@pytest.mark.parametrize("alpha", [0.05, 1.0, 5.0])
def test_the_elastica_reference_equals_the_elliptic_integral_solution(alpha):
    x, y = elastica_tip(alpha, 0.0, 1.0, 1.0, math.inf)
    assert_close([x, y], elliptic_tip(alpha), atol=1e-11, what=f"alpha={alpha}")


def linear_and_true_error(beam, angle: float, alpha: float) -> tuple[float, float]:
    """geometric_error and the true relative error of the linear model (elastica).

    The one massless link of ``beam`` points ``angle`` above the horizontal; the payload
    makes α = P⊥·L²/(E·I) for the weight's component P⊥ across the link (the rest
    compresses it). Returns (estimate, |tip_elastica − tip_linear| / |δ⊥_linear|).
    """
    L, E = float(beam.arm.link_lengths[0]), ALU.youngs_modulus
    ei, ea = E * SECTION.iz, E * SECTION.area
    weight = alpha * ei / (L**2 * math.cos(angle))
    deflection = beam([angle], weight / G)
    x, y = elastica_tip(-weight * math.cos(angle), weight * math.sin(angle), L, ei, ea)
    dx, dy = deflection[0, :2]
    true = math.hypot(x - (L + dx), y - dy) / abs(dy)
    return float(beam.geometric_error(deflection)[0]), true


@pytest.mark.filterwarnings("ignore::semiflex_pin.BeamRangeWarning")  # loads beyond 1 %
@pytest.mark.parametrize("angle", [0.0, 0.6, 1.2])
def test_geometric_error_predicts_the_elastica(angle):
    # a tip-loaded cantilever (angle 0), and one also compressed by the load (0.6, 1.2 rad)
    arm = one_link([0.0, 0.0, 0.7, 0.0], gravity=[0.0, -G, 0.0])
    beam = sf.BeamModel(arm, SECTION, ALU)
    table = {a: linear_and_true_error(beam, angle, a) for a in (0.01, 0.05, 0.1, 0.5, 1.0)}
    for alpha, (estimate, true) in table.items():
        if true <= 0.2:  # up to 20 %: within 10 % of the true error
            assert 0.9 < estimate / true < 1.05, (alpha, estimate, true)
    if angle == 0.0:  # e = 0.2·α; the 1 % at α = 0.05, 10 % at α = 0.5
        assert [round(e / a, 12) for a, (e, _) in table.items()] == [0.2] * 5
        assert table[0.05][1] == pytest.approx(0.01, rel=1e-3)
        assert table[0.5][1] == pytest.approx(0.1, rel=0.01)
    # where the true error crosses 1 %, and where the estimate does (e ∝ load: no self-weight)
    for level in (0.01, 0.1) if angle == 0.0 else (0.01,):
        crossing = brentq(
            lambda a, level=level: linear_and_true_error(beam, angle, a)[1] - level, 1e-4, 2.0
        )
        predicted = 0.01 * level / table[0.01][0]
        assert predicted / crossing == pytest.approx(1.0, abs=0.01), (level, predicted, crossing)


@pytest.mark.filterwarnings("ignore::semiflex_pin.BeamRangeWarning")  # loads beyond 1 %
def test_geometric_error_by_hand_in_a_rotated_beam_frame():
    # spatial link along z of O^I: the axial term takes the smaller second moment
    L, P = 0.5, 40.0
    arm = one_link([0.0, L, 0.0, 0.0], gravity=[-G * 0.6, 0.0, -G * 0.8], dofs="spatial")
    beam = sf.BeamModel(arm, SECTION, ALU)
    d = beam([0.0], P)
    across = math.hypot(d[0, 0], d[0, 1])  # the beam axis is O^I's z
    axial = abs(d[0, 2])
    inertia = min(SECTION.iy, SECTION.iz)
    expected = math.hypot(0.6 * across / L, 0.4 * SECTION.area * L / inertia * axial)
    assert beam.geometric_error(d) == pytest.approx([expected], rel=1e-12)
    assert axial > 0 and across > 0


def test_geometric_error_of_a_planar_link_along_the_planes_normal_is_finite():
    # the link runs along O^I's z (DH d): no second moment about the plane's normal, the
    # estimate takes the weaker axis instead of dividing by zero
    L, P = 0.5, 1.0
    arm = one_link([0.0, L, 0.0, 0.0], gravity=[-G * 0.6, 0.0, -G * 0.8], dofs="planar")
    beam = sf.BeamModel(arm, SECTION, ALU)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # neither a RuntimeWarning nor a BeamRangeWarning
        d = beam([0.0], P)
        error = beam.geometric_error(d)
    # the planar rows (dx, dy) are all across the axis: the shortening term alone
    expected = 0.6 * math.hypot(d[0, 0], d[0, 1]) / L
    assert expected > 0
    assert error == pytest.approx([expected], rel=1e-12)


RIG_THETA = np.radians([20.0, 30.0])
ADVICE = (
    "use a stiffer section, a smaller load, or the geometrically nonlinear model "
    "(BeamModel(..., nonlinear=True))"
)
SINGLE_1E6 = (
    "link 'link1' bends beyond the range of the linear beam model: estimated error 4e+03 % of "
    "its bending deflection (limit 1 %) at theta = [0.349, 0.524] rad, payload 1e+06 kg; " + ADVICE
)
BATCH_1E6 = (
    "link 'link1' bends beyond the range of the linear beam model in 2 of 3 configurations: "
    "estimated error 4.3e+03 % of its bending deflection (limit 1 %), the worst at row 2: "
    "theta = [1.57, 0] rad, payload 1e+06 kg; " + ADVICE
)


def one_warning(record) -> str:
    """The text of the only BeamRangeWarning in ``record``, raised at this test file."""
    found = [w for w in record if issubclass(w.category, sf.BeamRangeWarning)]
    assert len(found) == 1, [str(w.message) for w in found]
    assert found[0].filename == __file__  # stacklevel: the caller's line
    return str(found[0].message)


def test_absurd_loads_warn_in_every_path(ref_planar):
    # issue 9: 1e6 kg gave dy = -30 m on the 0.5 m link without a word
    beam = RIG.beam_model(ref_planar)
    thetas = np.array([RIG_THETA, RIG_THETA, [math.pi / 2, 0.0]])
    payloads = np.array([3.0, 1e6, 1e6])  # the last: arm straight up, only compressed
    with pytest.warns(sf.BeamRangeWarning) as record:
        beam(RIG_THETA, 1e6)
    assert one_warning(record) == SINGLE_1E6
    with pytest.warns(sf.BeamRangeWarning) as record:
        beam.jacobian(RIG_THETA, 1e6)
    assert one_warning(record) == SINGLE_1E6
    with pytest.warns(sf.BeamRangeWarning) as record:
        beam.batch(thetas, payloads)
    assert one_warning(record) == BATCH_1E6
    with pytest.warns(sf.BeamRangeWarning) as record:
        beam.batch_jacobian(thetas, payloads)
    assert one_warning(record) == BATCH_1E6
    # straight up there is no bending, only compression far beyond buckling (N L²/EI ≈ 107)
    with pytest.warns(sf.BeamRangeWarning, match="estimated error 4.3e"):
        upright = beam(np.array([math.pi / 2, 0.0]), 1e6)
    assert abs(upright[:, 1]).max() < 1e-12


@pytest.mark.filterwarnings("ignore::semiflex_pin.LinearizationWarning")  # 106 rad at 1e6 kg
def test_absurd_loads_warn_through_the_arm_ik_and_jacobians():
    arm = sf.load_reference_arm()
    target = arm.tip_position(RIG_THETA)[:2]
    calls = [
        lambda p: arm.deflection(RIG_THETA, p),
        lambda p: arm.tip_position(RIG_THETA, p),
        lambda p: arm.deflection_batch(np.array([RIG_THETA]), [p]),
        lambda p: arm.tip_position_batch(np.array([RIG_THETA]), [p]),
        lambda p: sf.total_jacobian(arm, RIG_THETA, p),
        lambda p: sf.solve_ik(arm, target, payload=p, raise_on_failure=False),
    ]
    for call in calls:
        with pytest.warns(sf.BeamRangeWarning, match="payload 1e\\+06 kg") as record:
            call(1e6)
        # each names the caller's line, here, not a line inside semiflex_pin
        assert {w.filename for w in record if w.category is sf.BeamRangeWarning} == {__file__}
    with warnings.catch_warnings():
        warnings.simplefilter("error", sf.BeamRangeWarning)
        for call in calls:
            call(3.0)


@pytest.mark.parametrize("dofs", ["planar", "spatial"])
def test_the_rig_loads_stay_in_range_over_the_paper_sweep(dofs):
    # the rig's own loads (0-3 kg) never warn; the largest estimate is 3.6e-4 (spatial)
    arm = sf.load_reference_arm(dofs)
    beam = arm.deflection_model
    worst = 0.0
    with warnings.catch_warnings():
        warnings.simplefilter("error", sf.BeamRangeWarning)
        for offset in (40.0, -40.0):
            sweep = sf.paper_sweep(offset)
            if dofs == "planar":
                sf.run_sweep(arm, sweep)
            deflections = beam.batch(sweep.theta, sweep.load_kg)
            for theta, payload in zip(sweep.theta[::37], sweep.load_kg[::37]):
                beam(theta, float(payload))
                beam.jacobian(theta, float(payload))
            worst = max(worst, float(beam.geometric_error(deflections).max()))
    assert 1e-4 < worst < 5e-4


@pytest.mark.parametrize("which", ["planar", "spatial", "ur5"])
def test_single_and_batch_warn_alike_at_the_limit(which, ref_planar, ref_spatial, ur5_beam):
    beam = {"planar": ref_planar, "spatial": ref_spatial}.get(which)
    beam = RIG.beam_model(beam) if beam is not None else ur5_beam
    n = len(beam.arm.joint_names)
    theta = np.random.default_rng(3).uniform(-1.5, 1.5, n)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", sf.BeamRangeWarning)
        limit = brentq(lambda p: beam.geometric_error(beam(theta, p)).max() - 0.01, 0.0, 1e5)
        assert_close(
            beam.geometric_error(beam.batch(np.array([theta, theta]), [limit, 2 * limit])),
            [beam.geometric_error(beam(theta, p)) for p in (limit, 2 * limit)],
            atol=0,
            rtol=1e-12,
        )
    with warnings.catch_warnings():
        warnings.simplefilter("error", sf.BeamRangeWarning)
        beam(theta, limit * (1 - 1e-6))
        beam.batch(np.array([theta]), [limit * (1 - 1e-6)])
    with pytest.warns(sf.BeamRangeWarning, match=r"estimated error 1 % .*\(limit 1 %\)") as one:
        beam(theta, limit * (1 + 1e-6))
    with pytest.warns(sf.BeamRangeWarning) as batch:  # a batch of one: the same text
        beam.batch(np.array([theta]), [limit * (1 + 1e-6)])
    assert one_warning(batch) == one_warning(one)


def test_geometric_error_shapes_and_bad_input(ref_planar):
    beam = ref_planar.deflection_model
    d = beam(RIG_THETA, 3.0)
    assert beam.geometric_error(d).shape == (2,)
    assert beam.geometric_error(np.stack([d, 2 * d])).shape == (2, 2)
    assert_close(beam.geometric_error(np.stack([d, 2 * d]))[1], 2 * beam.geometric_error(d))
    assert beam.geometric_error(np.zeros((0, 2, 3))).shape == (0, 2)
    with raises_exactly(
        sf.ShapeError,
        "deflection must have shape (2, 3) or (N, 2, 3) [m, rad], got shape (2, 6)",
    ):
        beam.geometric_error(np.zeros((2, 6)))
    with raises_exactly(
        sf.ShapeError, "deflection must have shape (2, 3) or (N, 2, 3) [m, rad], got 'x'"
    ):
        beam.geometric_error("x")
    with raises_exactly(
        sf.ShapeError,
        "deflection must have shape (2, 3) or (N, 2, 3) [m, rad], got shape (4, 1, 2, 3)",
    ):
        beam.geometric_error(np.zeros((4, 1, 2, 3)))
    bad = np.zeros((2, 3))
    bad[1, 2] = np.nan
    with raises_exactly(
        sf.NonFiniteError,
        "deflection must be finite, got nan at index (1, 2): [[0.0, 0.0, 0.0], [0.0, 0.0, nan]]",
    ):
        beam.geometric_error(bad)


def test_mimic_joint_on_the_chain():
    # j2 turns by 2·θ1 + 0.1 (test_arm.MIMIC_CHAIN), link l2 carries 1 kg at 0.2 m
    from test_arm import MIMIC_CHAIN

    xml = MIMIC_CHAIN.replace(
        '<link name="l2"/>',
        '<link name="l2"><inertial><origin xyz="0.2 0 0"/><mass value="1"/><inertia ixx="0" '
        'iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/></inertial></link>',
    )
    arm = sf.FlexibleArm.from_urdf(xml)
    arm.model.gravity = pin.Motion(np.array([0.0, -9.81, 0.0, 0.0, 0.0, 0.0]))  # in the plane
    beam = sf.BeamModel(arm, SECTION, ALU)
    thetas, payloads = RNG.uniform(-2, 2, (5, 2)), RNG.uniform(0, 3, 5)
    g = np.array([0.0, -9.81])

    def rot(a):
        return np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])

    for theta, payload in zip(thetas, payloads):
        a1, a2 = theta[0], 3.0 * theta[0] + 0.1  # absolute angles of l1 and l2
        o1 = rot(a1) @ [0.5, 0.0]
        com2 = o1 + rot(a2) @ [0.2, 0.0]
        tip = o1 + rot(a2) @ [0.4, 0.0] + rot(a2 + theta[1]) @ [0.3, 0.0]
        force = (1.0 + payload) * g

        def cross(r, f):
            return r[0] * f[1] - r[1] * f[0]

        moment = cross(com2 - o1, g) + payload * cross(tip - o1, g)
        w = beam.wrenches(theta, payload)[0]
        assert_close(w[:2], rot(a1).T @ force, atol=1e-12)
        assert w[5] == pytest.approx(moment, abs=1e-12)
    single = np.stack([beam(t, p) for t, p in zip(thetas, payloads)])
    assert rel_err(beam.batch(thetas, payloads), single) < 1e-14
    # the derivative follows the mimic joint (d angle of j2 / d theta1 = 2)
    for theta, payload in zip(thetas, payloads):
        J = beam.jacobian(theta, payload)
        Jn = numerical_jacobian(lambda t, p=payload: beam(t, p), theta, eps=1e-6)
        assert rel_err(J, Jn) < 1e-7
    assert_close(beam.batch_jacobian(thetas, payloads)[0], beam.jacobian(thetas[0], payloads[0]))


@pytest.mark.parametrize(
    "com", [(0.5, 0.0, 0.0), (0.3, 0.02, -0.01), (0.8, 0.0, 0.0), (1.2, 0.0, 0.0)]
)
def test_the_link_weight_inertia_is_its_distribution_about_the_centre_of_mass(com):
    # a uniform part f·m on [0, L] and a point mass (1 − f)·m at an end, all on the line
    # through the centre of mass along u: the transverse inertia by quadrature
    L, m = 1.0, 0.4
    weight = dm.link_weight(m, np.array(com), L, np.array([2.0, 0.0, 0.0]))
    a = com[0]
    f = weight.uniform
    rod = f * m / L * (((L - a) ** 3 - (0 - a) ** 3) / 3)  # ∫ (x − a)² dx · f·m/L
    point = 0.0 if weight.point is None else (1 - f) * m * (weight.point - a) ** 2
    expected = (rod + point) * np.diag([0.0, 1.0, 1.0]) if f > 0 else np.zeros((3, 3))
    assert_close(weight.inertia(), expected, atol=1e-15, what="inertia")
