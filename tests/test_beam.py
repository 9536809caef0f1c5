"""Tests of semiflex_pin.deflection.beam: the linear beam model and its arm integration."""

from __future__ import annotations

import math
import re

import numpy as np
import pinocchio as pin
import pytest
from helpers import (
    ALU,
    BRANCH_AT,
    BRANCH_COM,
    BRANCH_LENS,
    BRANCH_MASS,
    RIG,
    SECTION,
    G,
    arm_urdf,
    assert_close,
    moving_branch_urdf,
    numerical_jacobian,
    panda_arm,
    payload_model,
    raises_exactly,
    rel_err,
)

import semiflex_pin as sf
import semiflex_pin.deflection.beam as dm
from semiflex_pin.paper.rig import ReferenceRig

RNG = np.random.default_rng(7)


# ---------------------------------------------------------------------- hand formulas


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


# ---------------------------------------------------------------------- vs Pinocchio
def gravity_with_payload(arm: sf.FlexibleArm, theta, payload) -> np.ndarray:
    """Generalised gravity of the extended model at zero deflection, payload as a body."""
    model = payload_model(arm, payload)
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
    # the same loads on link 1 (its mass is the URDF's): δx scales with 1/A, δy and dφ with
    # 1/I, I = w·h³/12 at the same width, to round-off
    ratio = mixed(theta, 1.0)[0] / one(theta, 1.0)[0]
    h, stiff_h = SECTION.height, stiff.height
    assert_close(ratio, [h / stiff_h, (h / stiff_h) ** 3, (h / stiff_h) ** 3], atol=0, rtol=1e-14)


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


def test_panda_with_off_chain_fingers():
    # fingers off the chain (tip panda_hand) are lumped at their neutral value in batch
    arm = panda_arm()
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


def test_mimic_joint_on_the_chain():
    # j2 turns by 2·θ1 + 0.1 (test_arm.MIMIC_CHAIN), link l2 carries 1 kg at 0.2 m
    from helpers import MIMIC_CHAIN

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


# ---------------------------------------------------------------------- loads where they act
def cantilever_tip(a, offset, F, M, L, section, material):
    """Tip (δx, δy, δz, rx, ry, rz) of a cantilever along x under F at (a, e_y, e_z).

    The closed forms of Euler–Bernoulli bending, axial stretch and Saint-Venant torsion for
    a force F and a free torque M at axial position a [m] (0 < a: on the beam; a >= L: rigid
    at the tip) and lateral offset (e_y, e_z), in the beam frame; nothing at a <= 0.
    """
    E, G_ = material.youngs_modulus, material.shear_modulus
    A, Iy, Iz, J = section.area, section.iy, section.iz, section.torsion_constant
    F, M = np.asarray(F, float), np.asarray(M, float)
    if a <= 0:
        return np.zeros(6)
    at = min(a, L)
    lever = np.array([a - at, offset[0], offset[1]])
    Mx, My, Mz = M + np.cross(lever, F)
    dx = F[0] * at / (E * A)
    v = F[1] * at**3 / (3 * E * Iz) + Mz * at**2 / (2 * E * Iz)
    rz = F[1] * at**2 / (2 * E * Iz) + Mz * at / (E * Iz)
    w = F[2] * at**3 / (3 * E * Iy) - My * at**2 / (2 * E * Iy)
    ry = -F[2] * at**2 / (2 * E * Iy) + My * at / (E * Iy)
    rx = Mx * at / (G_ * J)
    rest = L - at
    return np.array([dx, v + rz * rest, w - ry * rest, rx, ry, rz])


def branchy_urdf(length=0.5) -> str:
    """A one-link arm whose massless link1 carries a motor, a camera beyond its end, a hub
    behind its start and a side branch on a joint off the chain, and a marker frame."""

    def body(name, mass, xyz="0 0 0"):
        return (
            f'<link name="{name}"><inertial><origin xyz="{xyz}"/><mass value="{mass}"/>'
            '<inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>'
            "</link>"
        )

    def fixed(name, child, xyz, parent="link1"):
        return (
            f'<joint name="{name}" type="fixed"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin xyz="{xyz}" rpy="0.3 -0.2 0.5"/></joint>'
        )

    return f"""<?xml version="1.0"?>
<robot name="branchy">
  <link name="world"/>
  <joint name="world_to_base" type="fixed"><parent link="world"/><child link="base_link"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/></joint>
  <link name="base_link"/>
  <joint name="joint1" type="revolute"><parent link="base_link"/><child link="link1"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <link name="link1"/>
  {fixed("motor_joint", "motor", "0.3 0 0.04")}{body("motor", 1.0, "0.01 0.02 0")}
  {fixed("camera_joint", "camera", f"{length + 0.05} 0.02 0")}{body("camera", 0.4)}
  {fixed("hub_joint", "hub", "-0.05 0 0")}{body("hub", 2.0)}
  {fixed("marker_joint", "marker", "0.2 0 -0.03")}<link name="marker"/>
  <joint name="side_joint" type="revolute"><parent link="link1"/><child link="side"/>
    <origin xyz="0.1 0.03 0"/><axis xyz="1 0 0"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  {body("side", 0.6, "0.05 0 0.02")}
  <joint name="tip_joint" type="fixed"><parent link="link1"/><child link="tip"/>
    <origin xyz="{length} 0 0"/></joint>
  <link name="tip"/>
</robot>
"""


def in_link1(arm, frame, point=(0.0, 0.0, 0.0)):
    """A point of a frame in link1's frame at the neutral configuration [m]."""
    data = arm.model.createData()
    pin.framesForwardKinematics(arm.model, data, arm.layout.neutral)
    link = data.oMf[arm.frame_id("link1")]
    return link.actInv(data.oMf[arm.frame_id(frame)].act(np.asarray(point, float)))


def test_bodies_fixed_on_a_link_load_it_where_they_are():
    # each body a point load at its centre of mass: the motor on the beam, the side branch
    # (its joint held at neutral) on the beam, the camera beyond the end rigidly at the tip,
    # the hub behind the clamp nothing; by superposition of the closed forms
    L = 0.5
    arm = sf.FlexibleArm.from_urdf(
        branchy_urdf(L), flexible_links=["link1"], dofs="spatial", tip_frame="tip"
    )
    beam = sf.BeamModel(arm, SECTION, ALU)
    theta = np.array([0.4])
    g = np.array([math.sin(0.4), math.cos(0.4), 0.0]) * -G  # gravity in link1's frame
    pieces = {"motor": (1.0, (0.01, 0.02, 0)), "side": (0.6, (0.05, 0, 0.02))}
    pieces |= {"camera": (0.4, (0, 0, 0)), "hub": (2.0, (0, 0, 0))}
    expected = np.zeros(6)
    for name, (mass, com) in pieces.items():
        p = in_link1(arm, name, com)
        expected += cantilever_tip(p[0], p[1:], mass * g, np.zeros(3), L, SECTION, ALU)
    assert rel_err(beam(theta, 0.0)[0], expected) < 1e-12
    # Pinocchio merged them into joint1's body; the pieces sum to it
    merged = arm.model.inertias[arm.model.getJointId("joint1")]
    assert math.isclose(merged.mass, 3.4, rel_tol=1e-12)  # the side branch is a joint of its own
    # every body fixed on link1 is attached (the hub too: behind the clamp, it loads nothing)
    attached = sorted(b.link for b in beam.attachments[0].bodies)
    assert attached == ["camera", "hub", "motor", "side"]
    # a wrench at the marker frame (on the beam) and a torque at the tip frame (beyond)
    force, torque = np.array([5.0, -40.0, 12.0]), np.array([0.0, 0.0, 3.0])
    loads = [sf.Wrench("marker", force, expressed="local"), sf.Wrench("tip", torque=torque)]
    marker = marker_rotation(arm)
    p = in_link1(arm, "marker")
    tip_torque = np.linalg.inv(link1_rotation(arm, theta)) @ torque  # world → link1
    expected += cantilever_tip(p[0], p[1:], marker @ force, np.zeros(3), L, SECTION, ALU)
    expected += cantilever_tip(L, (0, 0), np.zeros(3), tip_torque, L, SECTION, ALU)
    assert rel_err(beam(theta, 0.0, loads)[0], expected) < 1e-12


def marker_rotation(arm):
    """The marker frame's axes in link1's frame."""
    data = arm.model.createData()
    pin.framesForwardKinematics(arm.model, data, arm.layout.neutral)
    return data.oMf[arm.frame_id("link1")].actInv(data.oMf[arm.frame_id("marker")]).rotation


def link1_rotation(arm, theta):
    """link1's axes in the world at θ."""
    data = arm.model.createData()
    pin.framesForwardKinematics(arm.model, data, arm.configuration(theta))
    return data.oMf[arm.frame_id("link1")].rotation


def motor_urdf(mass=1.0, at=0.3) -> str:
    """The reference arm with a motor of ``mass`` [kg] fixed on link1 at ``at`` [m]."""
    text = arm_urdf().read_text()
    motor = (
        f'<joint name="motor_joint" type="fixed"><parent link="link1"/><child link="motor"/>'
        f'<origin xyz="{at} 0 0"/></joint><link name="motor"><inertial><origin xyz="0 0 0"/>'
        f'<mass value="{mass}"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" '
        'izz="1e-4"/></inertial></link>\n</robot>'
    )
    return text.replace("</robot>", motor)


def test_a_motor_on_link1_of_the_reference_arm():
    # 1 kg at 0.3 m of link1: Pinocchio merges it into joint1's body (3.5 kg at 0.264 m);
    # the beam feels it as a point load at 0.3 m, and link2 not at all
    plain = sf.FlexibleArm.from_urdf(arm_urdf(), tip_frame="tip")
    motor = sf.FlexibleArm.from_urdf(motor_urdf(), tip_frame="tip")
    merged = motor.model.inertias[1]
    assert math.isclose(merged.mass, 3.50074) and abs(merged.lever[0] - 0.26428) < 1e-5
    theta = np.radians([20.0, 30.0])
    before, after = RIG.beam_model(plain)(theta, 1.0), RIG.beam_model(motor)(theta, 1.0)
    g = -G * np.array([math.sin(theta[0]), math.cos(theta[0]), 0.0])
    section = RIG.section()
    material = RIG.material()
    load = cantilever_tip(0.3, (0, 0), g, np.zeros(3), RIG.lengths[0], section, material)
    assert rel_err(after[0] - before[0], load[[0, 1, 5]]) < 1e-10
    assert_close(after[1], before[1], atol=0)


BRANCHES = pytest.mark.parametrize(
    ("leader", "prismatic"),
    [(False, False), (True, False), (False, True)],
    ids=["mimic", "joint-of-theta", "prismatic-mimic"],
)


@BRANCHES
def test_a_branch_that_moves_with_theta_loads_the_link_where_it_is(leader, prismatic):
    # a rigid branch turning about link1's y by φ(θ) (or sliding along it by s(θ)) on a
    # joint at p on the beam: at θ it loads link1 at p by its weight and the moment of its
    # weight about p (and a wrench at a frame on it likewise); superposition on the plain
    # reference arm, closed forms
    urdf = moving_branch_urdf(leader, prismatic)
    arm = sf.FlexibleArm.from_urdf(urdf, tip_frame="tip", dofs="spatial")
    plain = sf.FlexibleArm.from_urdf(arm_urdf(), tip_frame="tip", dofs="spatial")
    assert arm.joint_names == (("joint1", "hand") if leader else ("joint1", "joint2"))
    branch = "hand" if leader else "side_cam"
    assert arm.model.joints[arm.model.getJointId(branch)].shortname() == (
        "JointModelRY" if leader else "JointModelMimic"
    )
    beam, beam0 = RIG.beam_model(arm), RIG.beam_model(plain)
    (hung,) = beam.attachments[0].branches
    assert hung.joint == branch and beam.attachments[1].branches == ()
    at_zero = [0.0, 0.01 if prismatic else 0.0, 0.0]  # the joint's origin at θ = 0, in O_1^I
    assert_close(hung.origin, BRANCH_AT + at_zero - [RIG.lengths[0], 0, 0], atol=1e-15)
    theta = np.radians([20.0, 30.0])
    phi = theta[1] if leader else 0.5 * theta[1] + 0.1
    Ry = np.array(
        [[math.cos(phi), 0, math.sin(phi)], [0, 1, 0], [-math.sin(phi), 0, math.cos(phi)]]
    )

    def placed(point):
        """A point of the branch, from its joint's origin in link1's axes, at θ [m]."""
        if prismatic:
            return point + (0.05 * theta[1] + 0.01) * np.array([0.0, 1.0, 0.0])
        return Ry @ point

    R1 = np.array(  # link1's axes in the world (base turned by π/2 about x, joint1 about z)
        [[1, 0, 0], [0, 0, -1], [0, 1, 0]]
    ) @ np.array(
        [
            [math.cos(theta[0]), -math.sin(theta[0]), 0],
            [math.sin(theta[0]), math.cos(theta[0]), 0],
            [0, 0, 1],
        ]
    )
    F = BRANCH_MASS * R1.T @ np.array([0.0, 0.0, -G])  # the branch's weight in link1's frame
    push = np.array([4.0, -25.0, 9.0])  # at the lens, in the world
    F_lens = R1.T @ push
    section, material, L = RIG.section(), RIG.material(), RIG.lengths[0]
    weight = cantilever_tip(
        BRANCH_AT[0], BRANCH_AT[1:], F, np.cross(placed(BRANCH_COM), F), L, section, material
    )
    lens = cantilever_tip(
        BRANCH_AT[0],
        BRANCH_AT[1:],
        F_lens,
        np.cross(placed(BRANCH_LENS), F_lens),
        L,
        section,
        material,
    )
    loads = [sf.Wrench("lens", push)]
    for P, extra, wrench in ((1.0, (), np.zeros(6)), (0.5, loads, lens)):
        got, base = beam(theta, P, extra), beam0(theta, P)
        assert rel_err(got[0] - base[0], weight + wrench) < 1e-10
        if not extra:
            assert_close(got[1], base[1], atol=0)  # the branch is not beyond link1's end
    # its placement moves with θ: the Jacobian has it (finite differences), batches agree
    J = beam.jacobian(theta, 0.5, loads)
    assert_close(
        J, numerical_jacobian(lambda t: beam(t, 0.5, loads), theta), atol=1e-9 * abs(J).max()
    )
    thetas = theta + RNG.uniform(-1, 1, (4, 2))
    assert_close(
        beam.batch(thetas, 0.5, loads=loads),
        np.array([beam(t, 0.5, loads) for t in thetas]),
        atol=1e-18,
        rtol=1e-12,
    )


# ---------------------------------------------------------------------- compliant joints
def two_r_torques(theta, payload, com=(0.0, 0.0)):
    """Static torques (what holds the arm) of the rigid reference 2R in its vertical plane.

    The rig's bars (mass m_i at mid-span of a_i), a payload at the tip with its centre of
    mass at ``com`` (x along link2, y across, in the plane) [kg, m]; gravity along −y of O0.
    """
    (a1, a2), (m1, m2) = RIG.lengths, (RIG.link_mass(0), RIG.link_mass(1))
    t1, t12 = theta[0], theta[0] + theta[1]
    # x of each centre of mass in O0 (the lever arm of its weight)
    x_payload = a1 * math.cos(t1) + (a2 + com[0]) * math.cos(t12) - com[1] * math.sin(t12)
    x2 = a1 * math.cos(t1) + a2 / 2 * math.cos(t12)
    tau1 = G * (m1 * a1 / 2 * math.cos(t1) + m2 * x2 + payload * x_payload)
    x_payload2 = x_payload - a1 * math.cos(t1)
    tau2 = G * (m2 * a2 / 2 * math.cos(t12) + payload * x_payload2)
    return np.array([tau1, tau2])


def test_joint_springs_on_a_rigid_planar_2r_give_tau_over_k():
    # no link bends (flexible_links=[], no section or material): Δθ = −τ/k, the joint's
    # static torque over its stiffness, in closed form; the tip is the 2R's at θ + Δθ
    arm = sf.FlexibleArm.from_urdf(arm_urdf(), flexible_links=[], tip_frame="tip")
    k = np.array([2e4, 8e3])
    model = sf.BeamModel(arm, joint_stiffness={"joint1": k[0], "joint2": k[1]})
    arm.set_deflection_model(model)
    (a1, a2) = RIG.lengths
    payloads = (0.0, 3.0, sf.Payload(3.0, com=(0.05, 0.02, 0.0)))
    for theta in RNG.uniform(-3, 3, (4, 2)):
        for payload in payloads:
            mass = payload.mass if isinstance(payload, sf.Payload) else payload
            com = tuple(payload.com[:2]) if isinstance(payload, sf.Payload) else (0.0, 0.0)
            expected = -two_r_torques(theta, mass, com) / k
            dtheta = arm.joint_deflection(theta, payload)
            assert_close(dtheta, expected, atol=1e-12 * abs(expected).max(), rtol=0)
            t = theta + expected
            tip = [
                a1 * math.cos(t[0]) + a2 * math.cos(t.sum()),
                a1 * math.sin(t[0]) + a2 * math.sin(t.sum()),
            ]
            assert_close(arm.tip_position(theta, payload)[:2], tip, atol=1e-12, rtol=0)
            assert arm.deflection(theta, payload).shape == (0, 3)
        # its derivative, and the batch
        J = arm.attached_model().joint_jacobian(theta, 3.0)
        assert_close(
            J, numerical_jacobian(lambda t: arm.joint_deflection(t, 3.0), theta), atol=1e-11
        )
    thetas = RNG.uniform(-3, 3, (5, 2))
    assert_close(
        arm.joint_deflection_batch(thetas, 3.0),
        [-two_r_torques(t, 3.0) / k for t in thetas],
        atol=1e-12 * 3.0 * G / k.min(),
        rtol=0,
    )
    # the nonlinear model solves the joints in the equilibrium of the deflected arm: its Δθ
    # balances the closed-form torque at θ + Δθ
    nonlinear = sf.BeamModel(arm, nonlinear=True, joint_stiffness={"joint1": k[0], "joint2": k[1]})
    for theta in RNG.uniform(-3, 3, (3, 2)):
        dtheta = nonlinear.joint_deflection(theta, 3.0)
        residual = k * dtheta + two_r_torques(theta + dtheta, 3.0)
        assert abs(residual).max() < 1e-9 * abs(k * dtheta).max()
        assert abs(dtheta + two_r_torques(theta, 3.0) / k).max() > 1e-8  # not the linear Δθ


@pytest.mark.parametrize("nonlinear", [False, True], ids=["linear", "nonlinear"])
def test_deformation_is_the_deflection_and_the_joint_deflection_from_one_solve(nonlinear):
    # arm.deformation = (arm.deflection, arm.joint_deflection) bit for bit, with one
    # evaluation of the statics (linear) or one equilibrium (nonlinear) instead of two
    arm = sf.load_reference_arm()
    beam = arm.deflection_model
    model = sf.BeamModel(
        arm, beam.sections, beam.materials, nonlinear=nonlinear, joint_stiffness=2e4
    )
    arm.set_deflection_model(model)
    theta = np.radians([20.0, 30.0])
    loads = [sf.Wrench("tip", (5.0, 0.0, -20.0))]
    for payload, extra in ((2.0, ()), (sf.Payload(1.0, com=(0.02, 0.01, 0.0)), loads)):
        eps, dtheta = arm.deformation(theta, payload, *extra)
        assert np.array_equal(eps, arm.deflection(theta, payload, *extra))
        assert np.array_equal(dtheta, arm.joint_deflection(theta, payload, *extra))
        assert abs(dtheta).max() > 1e-6  # the joints give
        tip = arm.forward_kinematics(theta, eps, joint_deflection=dtheta)[:3, 3]
        assert np.array_equal(arm.tip_position(theta, payload, False, *extra), tip)
    solves = []
    if nonlinear:
        segmented = model.segmented
        inner = segmented._solve
        segmented._solve = lambda *a: solves.append(1) or inner(*a)
    else:
        inner = model._evaluate
        model._evaluate = lambda *a, **k: solves.append(1) or inner(*a, **k)
    arm.deformation(theta, 2.0)
    arm.tip_position(theta, 2.0)
    assert len(solves) == 2
    # a model without compliant joints: zeros, and the deflection of one call
    plain = sf.load_reference_arm()
    eps, dtheta = plain.deformation(theta, 2.0)
    assert np.array_equal(eps, plain.deflection(theta, 2.0))
    assert np.array_equal(dtheta, np.zeros(2))


def frame_tip_displacement(theta, payload, stiffness, elements=8):
    """Tip displacement (dx, dy) in O0 of the reference 2R as a linear planar frame [m].

    An independent solution by the direct stiffness method: each link ``elements``
    Euler–Bernoulli frame elements (axial E·A, bending E·I about z, cubic Hermite shapes:
    nodal values exact under the consistent loads of a uniform load), the rig's bars
    loaded by their weight (uniform, along −y of O0) and the payload at the tip; joint 1
    a rotational spring from the base node to the ground (its translations fixed), joint 2
    a rotational spring between link1's end node and link2's start node (translations
    shared). Small displacements: all loads on the undeformed arm.
    """
    section, material = RIG.section(), RIG.material()
    EA, EI = material.youngs_modulus * section.area, material.youngs_modulus * section.iz
    e = elements
    nodes = 2 * (e + 1)  # link1: 0..e, link2: e+1..2e+1 (node e+1 is at node e)
    K, f = np.zeros((3 * nodes, 3 * nodes)), np.zeros(3 * nodes)
    for link, angle in enumerate((theta[0], theta[0] + theta[1])):
        h, w = RIG.lengths[link] / e, RIG.link_mass(link) * G / RIG.lengths[link]
        c, s = math.cos(angle), math.sin(angle)
        T = np.zeros((6, 6))  # O0 → element axes, per node (dx, dy, rotation)
        for b in (0, 3):
            T[b : b + 2, b : b + 2] = [[c, s], [-s, c]]
            T[b + 2, b + 2] = 1.0
        local = np.zeros((6, 6))
        local[np.ix_([0, 3], [0, 3])] = EA / h * np.array([[1.0, -1.0], [-1.0, 1.0]])
        local[np.ix_([1, 2, 4, 5], [1, 2, 4, 5])] = (EI / h**3) * np.array(
            [
                [12, 6 * h, -12, 6 * h],
                [6 * h, 4 * h * h, -6 * h, 2 * h * h],
                [-12, -6 * h, 12, -6 * h],
                [6 * h, 2 * h * h, -6 * h, 4 * h * h],
            ]
        )
        qa, qt = T[:2, :2] @ np.array([0.0, -w])  # the weight per length, axial and across
        consistent = np.array([qa * h / 2, qt * h / 2, qt * h * h / 12] * 2) * [1, 1, 1, 1, 1, -1]
        for element in range(e):
            at = 3 * (link * (e + 1) + element)
            dofs = np.arange(at, at + 6)
            K[np.ix_(dofs, dofs)] += T.T @ local @ T
            f[dofs] += T.T @ consistent
    f[3 * (nodes - 1) + 1] -= payload * G
    K[2, 2] += stiffness[0]
    spring = [3 * e + 2, 3 * (e + 1) + 2]
    K[np.ix_(spring, spring)] += stiffness[1] * np.array([[1.0, -1.0], [-1.0, 1.0]])
    # the unknowns: every dof but the base's translations, link2's first node's shared
    unknown: dict[int, int] = {}
    for dof in range(3 * nodes):
        node, component = divmod(dof, 3)
        if node == 0 and component < 2:
            continue
        if node == e + 1 and component < 2:
            unknown[dof] = unknown[3 * e + component]
        else:
            unknown[dof] = len(set(unknown.values()))
    P = np.zeros((3 * nodes, len(set(unknown.values()))))
    for dof, column in unknown.items():
        P[dof, column] = 1.0
    u = P @ np.linalg.solve(P.T @ K @ P, P.T @ f)
    return u[3 * (nodes - 1) : 3 * (nodes - 1) + 2]


@pytest.mark.parametrize(("nonlinear", "tolerance"), [(False, 1e-3), (True, 2e-3)])
def test_links_and_joints_together_match_a_frame_with_joint_springs(nonlinear, tolerance):
    # the bending links on compliant joints (harmonic drives: 4e4 and 2e4 N·m/rad) against
    # the linear frame of frame_tip_displacement. What is left is of second order in the
    # deflection (the model's rows and Δθ go through exact kinematics, e.g. the tip's
    # shortening a·Δθ²/2 when the arm is stretched out): about |Δθ| ≈ 5e-4 of it here
    arm = sf.load_reference_arm("planar")
    stiffness = (4e4, 2e4)
    model = RIG.beam_model(
        arm, nonlinear=nonlinear, segments=16, joint_stiffness=dict(zip(arm.joint_names, stiffness))
    )
    arm.set_deflection_model(model)
    payload = 1.0
    thetas = np.vstack([np.zeros(2), np.radians([20.0, 30.0]), RNG.uniform(-3, 3, (5, 2))])
    for theta in thetas:
        moved = arm.tip_position(theta, payload) - arm.forward_kinematics(theta)[:3, 3]
        expected = frame_tip_displacement(theta, payload, stiffness)
        assert np.linalg.norm(moved[:2] - expected) < tolerance * np.linalg.norm(expected)
        # both the links and the joints give a good part of it
        bent = arm.forward_kinematics(theta, arm.deflection(theta, payload))[:3, 3]
        links = np.linalg.norm(bent - arm.forward_kinematics(theta)[:3, 3])
        assert 0.1 < links / np.linalg.norm(expected) < 0.9


def test_an_offset_payload_twists_a_tube_as_saint_venant_torsion():
    # a horizontal massless tube, a payload whose centre of mass is e across the link
    # (horizontal, along z of the tip frame): its weight twists the tube by the torque
    # m·g·e about the axis, dψ = T·L/(G·J), J = π(D⁴ − d⁴)/32 (Saint-Venant, round tube),
    # and bends it as the same weight at the tip; no twist without the offset
    from helpers import one_link_urdf

    L, D, t = 0.6, 0.05, 0.003
    tube, material = sf.TubeSection(D, t), sf.Material.aluminium()
    J = math.pi * (D**4 - (D - 2 * t) ** 4) / 32
    E, G_shear = material.youngs_modulus, material.shear_modulus
    EI = E * math.pi * (D**4 - (D - 2 * t) ** 4) / 64
    arm = sf.FlexibleArm.from_urdf(one_link_urdf(L, 0.0), dofs="spatial")
    beam = sf.BeamModel(arm, tube, material)
    mass, e = 4.0, 0.12
    payload = sf.Payload(mass, com=(0.0, 0.0, e), inertia=np.diag([0.02, 0.01, 0.01]))
    rows = beam(np.zeros(1), payload)[0]
    twist = mass * G * e * L / (G_shear * J)
    assert rows[3] == pytest.approx(twist, rel=1e-12, abs=0)
    assert -rows[1] == pytest.approx(mass * G * L**3 / (3 * EI), rel=1e-12, abs=0)
    assert beam(np.zeros(1), mass)[0, 3] == 0.0
    # turned by θ in its vertical plane, the lever stays horizontal: the torque is e times
    # the weight's component across the axis
    assert beam([0.7], payload)[0, 3] == pytest.approx(twist * math.cos(0.7), rel=1e-12, abs=0)
    # the nonlinear model: small loads, the same twist (the lever turns with the twist,
    # a relative change of about dψ²/2 ≈ 1e-6 here)
    nonlinear = sf.BeamModel(arm, tube, material, nonlinear=True, segments=8)
    assert nonlinear(np.zeros(1), payload)[0, 3] == pytest.approx(twist, rel=1e-4)
    # a torque about the axis alone (a wrench, in the tip's axes) twists it linearly, at
    # any angle: 0.4 rad
    torque = 0.4 * G_shear * J / L
    loads = [sf.Wrench("tip", torque=(torque, 0.0, 0.0), expressed="local")]
    for model in (beam, nonlinear):
        rows = model(np.zeros(1), 0.0, loads)[0]
        assert rows[3] == pytest.approx(0.4, rel=1e-9)


#: Bad joint stiffnesses for the reference arm: (joint_stiffness, error, message).
UNIT = "[N·m/rad, N/m for a prismatic joint]"
BAD_STIFFNESS = [
    (0, sf.ParameterError, f"joint_stiffness must be > 0 {UNIT}, got 0"),
    (-2e4, sf.ParameterError, f"joint_stiffness must be > 0 {UNIT}, got -20000.0"),
    ({"joint1": 0.0}, sf.ParameterError, f"joint_stiffness['joint1'] must be > 0 {UNIT}, got 0.0"),
    ({"joint2": -1}, sf.ParameterError, f"joint_stiffness['joint2'] must be > 0 {UNIT}, got -1"),
    (
        math.nan,
        sf.NonFiniteError,
        f"joint_stiffness must be finite {UNIT} (leave a rigid joint out), got nan",
    ),
    (
        {"joint1": math.inf},
        sf.NonFiniteError,
        f"joint_stiffness['joint1'] must be finite {UNIT} (leave a rigid joint out), got inf",
    ),
    (
        "stiff",
        sf.ParameterError,
        f"joint_stiffness must be a number > 0 {UNIT}, or a dict joint name -> number, got 'stiff'",
    ),
    (
        {"jiont2": 1e4},
        sf.UnknownNameError,
        "joint_stiffness names 'jiont2', which is not an actuated joint of the arm (the "
        "closest: 'joint2', 'joint1'); actuated joints are: joint1, joint2",
    ),
    (
        {1: 1e4},
        sf.ParameterError,
        "joint_stiffness keys must be joint names (strings), got 1; actuated joints are: "
        "joint1, joint2",
    ),
]


def assert_unchanged(arm, before):
    """The arm still has its model, gravity and tip (``before`` from :func:`arm_state`)."""
    model, gravity, tip = before
    assert arm.deflection_model is model
    assert_close(arm.model.gravity.linear, gravity, atol=0)
    assert_close(arm.tip_position([0.3, -0.4], 1.0), tip, atol=0)


def arm_state(arm):
    return arm.deflection_model, arm.model.gravity.linear.copy(), arm.tip_position([0.3, -0.4], 1.0)


@pytest.mark.parametrize(("stiffness", "error", "message"), BAD_STIFFNESS)
def test_a_bad_joint_stiffness_is_named_and_the_arm_left_unchanged(stiffness, error, message):
    arm = sf.load_reference_arm("planar")
    before = arm_state(arm)
    with raises_exactly(error, message):
        RIG.beam_model(arm, joint_stiffness=stiffness)
    assert_unchanged(arm, before)


def test_a_stiffness_on_a_mimic_joint_names_the_joint_it_follows():
    # a mimic joint has no actuator: the joint it follows carries its torque (times its
    # multiplier) and gives by the same Δθ (the mimic by its multiplier times it)
    arm = sf.FlexibleArm.from_urdf(moving_branch_urdf(False), tip_frame="tip", dofs="spatial")
    arm.set_deflection_model(RIG.beam_model(arm))
    before = arm_state(arm)
    with raises_exactly(
        sf.ParameterError,
        "joint_stiffness names mimic joint 'side_cam', which follows 'joint2' and has no "
        "actuator of its own: give the stiffness of 'joint2' (the generalised torque of the "
        "joint it follows includes its own)",
    ):
        RIG.beam_model(arm, joint_stiffness={"joint1": 2e4, "side_cam": 1e4})
    assert_unchanged(arm, before)


@pytest.mark.parametrize(
    ("make", "error", "message"),
    [
        (
            lambda: {"loads": [sf.Wrench("tpi", (0.0, -50.0, 0.0))]},
            sf.UnknownNameError,
            "wrench frame 'tpi' is not a frame of the arm (the closest: 'tip')",
        ),
        (
            lambda: {"loads": [sf.Wrench("link_2", (0.0, -50.0, 0.0))]},
            sf.UnknownNameError,
            "wrench frame 'link_2' is not a frame of the arm (the closest: 'link2', 'link1', "
            "'link2_dy')",
        ),
        (
            lambda: {"loads": [sf.Wrench("tip", (0.0, math.nan, 0.0))]},
            sf.NonFiniteError,
            "wrench force at 'tip' must be finite, got nan at index 1: [0.0, nan, 0.0]",
        ),
        (
            lambda: {"loads": [sf.Wrench("tip", torque=(0.0, 0.0, -math.inf), expressed="local")]},
            sf.NonFiniteError,
            "wrench torque at 'tip' must be finite, got -inf at index 2: [0.0, 0.0, -inf]",
        ),
        (
            lambda: {"payload": sf.Payload(1.0, inertia=np.diag([1.0, 1.0, -0.5]))},
            sf.ParameterError,
            "payload inertia must be positive semi-definite, got [[1.0, 0.0, 0.0], "
            "[0.0, 1.0, 0.0], [0.0, 0.0, -0.5]] (principal moments [-0.5, 1.0, 1.0] kg·m²)",
        ),
        (
            lambda: {"payload": sf.Payload(1.0, inertia=np.diag([1.0, 1.0, 3.0]))},
            sf.ParameterError,
            "payload inertia breaks the triangle inequality of a rigid body: principal "
            "moments [1.0, 1.0, 3.0] kg·m², and 1 + 1 < 3",
        ),
    ],
    ids=["frame", "frame-closest", "nan-force", "inf-torque", "inertia-psd", "inertia-triangle"],
)
def test_bad_loads_are_named_and_the_arm_left_unchanged(make, error, message):
    # every call that takes loads: the deflection, the joints', the tip, the Jacobian (a
    # Payload is refused where it is made, before any call)
    arm = sf.load_reference_arm("planar")
    arm.set_deflection_model(RIG.beam_model(arm, joint_stiffness=2e4))
    before = arm_state(arm)
    for call in (arm.deflection, arm.joint_deflection, arm.tip_position, arm.total_jacobian):
        with raises_exactly(error, message):
            call([0.3, -0.4], **{"payload": 1.0, **make()})
        assert_unchanged(arm, before)


def test_a_soft_joint_past_buckling_is_refused_not_folded_over():
    # a rigid arm standing up on a soft joint 1 (20 N·m/rad, below the ~28 N·m/rad of
    # gravity's overturning stiffness): the nonlinear model refuses it, naming the joint,
    # rather than returning a folded-over equilibrium; the arm is left as it was
    arm = sf.FlexibleArm.from_urdf(arm_urdf(), flexible_links=[], tip_frame="tip")
    arm.set_deflection_model(sf.BeamModel(arm, nonlinear=True, joint_stiffness=20.0))
    theta = [math.pi / 2 + 0.01, 0.0]
    fine = arm.joint_deflection([0.3, -0.4], 0.0)
    with pytest.raises(sf.ConvergenceError) as info:
        arm.joint_deflection(theta, 0.0)
    found = re.fullmatch(
        r"no stable static equilibrium found for payload=0\.0 kg at theta=\[1\.5807963267948966, "
        r"0\.0\] rad \(segments=8\): the load buckles the undeformed arm \(its tangent "
        r"stiffness loses positive definiteness at (\S+) of the full load \(gravity and "
        r"payload\), in a mode mostly of joint 'joint1'\); an equilibrium past buckling, "
        r"folded over, is not taken",
        str(info.value),
    )
    assert found is not None, str(info.value)
    # the critical fraction: det(K − λ·H) = 0, H gravity's overturning stiffness of the
    # upright 2R (first moments of the bodies beyond each joint), both joints at 20
    (a1, a2), (m1, m2) = RIG.lengths, (RIG.link_mass(0), RIG.link_mass(1))
    S1, S2 = m1 * a1 / 2 + m2 * (a1 + a2 / 2), m2 * a2 / 2
    H = G * math.cos(0.01) * np.array([[S1, S2], [S2, S2]])
    assert float(found[1]) == pytest.approx(1 / np.linalg.eigvals(H / 20.0).max(), rel=1e-5)
    assert_close(arm.joint_deflection([0.3, -0.4], 0.0), fine, atol=0)
    # stiffer than gravity's overturning, it stands
    arm.set_deflection_model(sf.BeamModel(arm, nonlinear=True, joint_stiffness=60.0))
    assert abs(arm.joint_deflection(theta, 0.0)[0]) < 0.1


@BRANCHES
def test_the_nonlinear_model_holds_a_branch_on_mimic_joints(leader, prismatic):
    # Pinocchio's gravity derivatives do not take mimic joints: the segmented model holds
    # them as joints of their own, set from the joint they follow. Under loads a million
    # times smaller (linear range), with the branch's joint at a segment end (k = 5, 10),
    # the branch loads link1 as in the linear model; derivatives by finite differences,
    # also where the mimic follows a compliant joint (its torque on the leader's spring)
    urdf = moving_branch_urdf(leader, prismatic)
    arm = sf.FlexibleArm.from_urdf(urdf, tip_frame="tip", dofs="spatial")
    plain = sf.FlexibleArm.from_urdf(arm_urdf(), tip_frame="tip", dofs="spatial")
    for a in (arm, plain):
        a.model.gravity = pin.Motion(np.array([0.0, 0.0, -G * 1e-6]), np.zeros(3))
    theta = np.radians([20.0, 30.0])
    loads = [sf.Wrench("lens", (4e-6, -25e-6, 9e-6))]
    linear = RIG.beam_model(arm)(theta, 0.5e-6, loads) - RIG.beam_model(plain)(theta, 0.5e-6)
    for k in (5, 10):
        nonlinear = RIG.beam_model(arm, nonlinear=True, segments=k)(theta, 0.5e-6, loads)
        nonlinear -= RIG.beam_model(plain, nonlinear=True, segments=k)(theta, 0.5e-6)
        assert rel_err(nonlinear, linear) < 1e-8
    arm.model.gravity = pin.Motion(np.array([0.0, 0.0, -G]), np.zeros(3))
    loads = [sf.Wrench("lens", (4.0, -25.0, 9.0))]
    model = RIG.beam_model(arm, nonlinear=True, segments=4, joint_stiffness=2e3)
    J = model.jacobian(theta, 0.5, loads)
    assert rel_err(J, numerical_jacobian(lambda t: model(t, 0.5, loads), theta)) < 1e-7
    Jj = model.joint_jacobian(theta, 0.5, loads)
    expected = numerical_jacobian(lambda t: model.joint_deflection(t, 0.5, loads), theta)
    assert rel_err(Jj, expected) < 1e-7
    # the leader's spring carries the mimic's torque: the linear Δθ (statics on the
    # undeformed arm) to the order of Δθ itself (1e-2 rad here; without the mimic's
    # torque on it, Δθ2 is off by a quarter)
    linear = RIG.beam_model(arm, joint_stiffness=2e3).joint_deflection(theta, 0.5, loads)
    assert rel_err(model.joint_deflection(theta, 0.5, loads), linear) < 1e-2


def test_vibration_refuses_mimic_joints_that_follow_a_joint_of_theta():
    # the segmented model holds them as joints of their own: right in the statics, but
    # the dynamics' velocities would leave their motion with θ out (it used to fail in
    # Pinocchio with a RuntimeError)
    from semiflex_pin.dynamics import modes

    arm = sf.FlexibleArm.from_urdf(moving_branch_urdf(False), tip_frame="tip", dofs="spatial")
    arm.set_deflection_model(RIG.beam_model(arm))
    with raises_exactly(
        sf.InvalidOptionError,
        "vibration of an arm with mimic joints that follow a joint of theta (side_cam) is not "
        "modelled: their inertia would be missing from the joints they follow",
    ):
        modes(arm, [0.3, 0.2], 1.0, count=2, segments=2)


# ---------------------------------------------------------------------- planar arms' plane
def planar_urdf(com_z: float = 0.0) -> str:
    """A planar 2R (axes along z, links along x) with masses, a tool frame 5 cm off the
    plane, and link 2's centre of mass ``com_z`` off it [m]."""
    inertia = '<inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/>'
    return f"""<robot name="plane">
  <link name="base"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <link name="l1"><inertial><origin xyz="0.25 0 0"/><mass value="1.0"/>{inertia}</inertial></link>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0.5 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <link name="l2"><inertial><origin xyz="0.2 0 {com_z}"/><mass value="0.8"/>{inertia}
    </inertial></link>
  <joint name="tj" type="fixed"><parent link="l2"/><child link="tip"/>
    <origin xyz="0.4 0 0"/></joint>
  <link name="tip"/>
  <joint name="toolj" type="fixed"><parent link="l2"/><child link="tool"/>
    <origin xyz="0.4 0 0.05"/></joint>
  <link name="tool"/>
</robot>"""


OUT_OF_PLANE_ADVICE = (
    "which its in-plane rows (dx, dy, dphi) would drop; load the arm with dofs='spatial' to take it"
)


@pytest.mark.parametrize("nonlinear", [False, True])
def test_a_planar_arm_refuses_gravity_on_urdf_bodies_off_its_plane(nonlinear):
    arm = sf.FlexibleArm.from_urdf(planar_urdf(com_z=0.03), tip_frame="tip")
    beam = sf.BeamModel(arm, SECTION, ALU, nonlinear=nonlinear)  # FK needs no gravity
    arm.model.gravity.linear = np.array([0.0, -9.81, 0.0])  # in the plane x-y
    message = (
        "the body of link 'l2' (0.8 kg) is not in the plane of this planar arm (normal "
        "(0, 0, 1) in the world frame): its centre of mass is 0.03 m off the plane (under "
        "gravity (0, -9.81, 0) m/s², its weight's moment is out of the plane), "
        f"{OUT_OF_PLANE_ADVICE}"
    )
    for call in (
        lambda: beam([0.3, 0.4], 0.0),
        lambda: beam.batch(np.array([[0.3, 0.4]]), [0.0]),
        lambda: beam.jacobian([0.3, 0.4], 1.0),
    ):
        with raises_exactly(sf.OutOfPlaneError, message):
            call()
    arm.model.gravity.linear = np.zeros(3)  # no weight: the wrenches alone are in the plane
    assert np.abs(beam([0.3, 0.4], 1.0, [sf.Wrench("tip", (0.0, -10.0, 0.0))])).max() > 0
    spatial = sf.FlexibleArm.from_urdf(planar_urdf(com_z=0.03), dofs="spatial", tip_frame="tip")
    spatial.model.gravity.linear = np.array([0.0, -9.81, 0.0])
    d = sf.BeamModel(spatial, SECTION, ALU, nonlinear=nonlinear)([0.3, 0.4], 0.0)
    # the weight 3 cm off the plane twists link 1 and bends link 2 out of the plane
    assert np.abs(d[:, 2:5]).max() > 1e-7
    flat = sf.FlexibleArm.from_urdf(planar_urdf(), tip_frame="tip")
    flat.model.gravity.linear = np.array([0.0, -9.81, 0.0])
    assert flat.load_plane.body is None
    assert np.abs(sf.BeamModel(flat, SECTION, ALU, nonlinear=nonlinear)([0.3, 0.4], 0.0)).max() > 0


@pytest.mark.filterwarnings("ignore::semiflex_pin.BeamRangeWarning")
def test_a_wrench_at_a_frame_off_the_plane_is_refused_for_its_moment():
    # an in-plane force at the tool frame, 5 cm off the plane: its moment about axes in the
    # plane twists the links; a torque about the normal there is in the plane
    arm = sf.FlexibleArm.from_urdf(planar_urdf(), tip_frame="tip")
    beam = sf.BeamModel(arm, SECTION, ALU)
    arm.model.gravity.linear = np.array([0.0, -9.81, 0.0])  # in the plane x-y
    push = sf.Wrench("tool", (0.0, -10.0, 0.0))
    with raises_exactly(
        sf.OutOfPlaneError,
        f"{push!r} is not in the plane of this planar arm (normal (0, 0, 1) in the world "
        "frame): it has a moment (0.5, 0, 0) N·m about axes in the plane (its frame is "
        f"0.05 m off the plane), {OUT_OF_PLANE_ADVICE}",
    ):
        beam([0.3, 0.4], 1.0, [push])
    twist = [sf.Wrench("tool", torque=(0.0, 0.0, 2.0)), sf.Wrench("tip", (0.0, -10.0, 0.0))]
    assert np.abs(beam([0.3, 0.4], 1.0, twist)).max() > 0
