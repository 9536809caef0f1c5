"""Tests of semiflex_pin.deflection.beam: the linear beam model and its arm integration."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from helpers import assert_close, numerical_jacobian, panda_arm, payload_model, raises_exactly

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
    assert abs(mixed(theta, 1.0)[0, 1]) < abs(one(theta, 1.0)[0, 1]) / 10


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
    arm = sf.FlexibleArm.from_urdf(branchy_urdf(L), flexible_links=["link1"], dofs="spatial")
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
    assert sorted(b.link for b in beam.attachments[0].bodies) == ["camera", "motor", "side"]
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
