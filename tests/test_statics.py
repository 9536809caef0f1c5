"""Tests of semiflex_pin.deflection.statics: the compiled statics of the beam model.

The oracle is Pinocchio's own static RNEA pass, run here on a copy of each arm's model with
the payload as a body at the tip frame: ``data.f[j]`` at a link's first virtual joint j is
what the link exerts on the bodies beyond O_i^I, so minus it is the load across O_i^I, and
the linear deflection is the compliance times that load plus the self-weight term.
"""

from __future__ import annotations

import math
import pickle
import re

import numpy as np
import pinocchio as pin
import pytest
from helpers import (
    MIMIC_CHAIN,
    PLANAR_URDF,
    SKEW_URDF,
    assert_close,
    external_forces,
    in_plane_payload,
    numerical_jacobian,
    panda_arm,
    payload_model,
    random_wrenches,
    ur5_arm,
)

import semiflex_pin as sf
from semiflex_pin.deflection.statics import PLAIN, Statics, moving_joints

ALU = sf.Material.aluminium()
RNG = np.random.default_rng(11)
#: Gravity with a component along every axis of the world [m/s²].
OBLIQUE = np.array([1.3, -4.1, -8.7])
#: Gravity oblique in the x-y plane, the plane of the planar chains (flat, mimic) [m/s²]:
#: a planar arm refuses gravity along its normal.
IN_PLANE = np.array([1.3, -4.1, 0.0])


def with_masses(urdf: str, planar: bool = False) -> str:
    """``urdf`` with an inertial, off the link's axis, on every empty link ``l<i>``.

    ``planar``: the centres of mass in the x-y plane (a planar arm refuses bodies off it).
    """

    def inertial(match: re.Match) -> str:
        i = int(match.group(2))
        z = 0.0 if planar else -0.01 * i
        return (
            f'<link name="{match.group(1)}"><inertial><origin xyz="{0.1 * i} {0.02 * i} '
            f'{z}"/><mass value="{0.4 + 0.3 * i}"/><inertia ixx="1e-3" ixy="0" '
            'ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial></link>'
        )

    return re.sub(r'<link name="(l(\d))"/>', inertial, urdf)


def _arm(which: str) -> tuple[sf.FlexibleArm, sf.BeamModel]:
    if which in ("planar", "spatial"):
        arm = sf.load_reference_arm(which)
        return arm, arm.deflection_model
    if which == "ur5":
        arm = ur5_arm()
        return arm, sf.BeamModel(arm, sf.TubeSection(0.08, 0.004), ALU)
    if which == "panda":  # fingers off the chain, lumped at their neutral value
        arm = panda_arm()
        return arm, sf.BeamModel(arm, sf.CircularSection(0.1), ALU)
    urdf = {"skew": SKEW_URDF, "flat": PLANAR_URDF, "mimic": MIMIC_CHAIN}[which]
    planar = which != "skew"
    arm = sf.FlexibleArm.from_urdf(
        with_masses(urdf, planar), dofs="planar" if planar else "spatial"
    )
    arm.model.gravity = pin.Motion(IN_PLANE if planar else OBLIQUE, np.zeros(3))
    return arm, sf.BeamModel(arm, sf.RectangularSection(0.05, 0.02), ALU)


ROBOTS = ["planar", "spatial", "ur5", "panda", "skew", "flat", "mimic"]


@pytest.fixture(scope="module", params=ROBOTS)
def robot(request) -> tuple[sf.FlexibleArm, sf.BeamModel]:
    return _arm(request.param)


def rnea_loads(
    arm: sf.FlexibleArm, theta, payload, wrenches=()
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pinocchio's static RNEA on the undeformed arm, the wrenches as external forces.

    Returns:
        The loads across each O_i^I (m, 6), gravity in each O_i^I (m, 3), and the
        generalised static torque at the columns of θ (n,).
    """
    model = payload_model(arm, payload)
    data = model.createData()
    zero = np.zeros(model.nv)
    q = arm.configuration(theta)
    pin.framesForwardKinematics(model, data, q)
    fext = external_forces(arm, model, data, wrenches)
    tau = pin.rnea(model, data, q, zero, zero, fext)
    loads, gravity = [], []
    for info in arm.extended.flexible:
        j = model.getJointId(info.joints[0])
        loads.append(-data.f[j].vector)
        gravity.append(data.oMi[j].rotation.T @ model.gravity.linear)
    return np.array(loads), np.array(gravity), tau[arm.layout.theta_v_indices]


def scale_err(a, b) -> float:
    """Largest deviation relative to the largest entry of b."""
    return float(np.abs(np.asarray(a) - b).max() / np.abs(b).max())


def test_wrenches_and_deflections_equal_pinocchios_rnea(robot):
    arm, beam = robot
    n = len(arm.joint_names)
    rows = [0, 1, 5] if arm.dofs == "planar" else slice(None)
    for payload in (0.0, 2.3):
        for theta in RNG.uniform(-2.5, 2.5, (4, n)):
            loads, gravity, _ = rnea_loads(arm, theta, payload)
            assert scale_err(beam.wrenches(theta, payload), loads) < 1e-13
            expected = (
                np.einsum("mij,mj->mi", beam.compliance, loads)
                + np.einsum("mij,mj->mi", beam.self_weight_compliance, gravity)
            )[:, rows]
            assert scale_err(beam(theta, payload), expected) < 1e-13


def test_jacobians_match_finite_differences(robot):
    arm, beam = robot
    n = len(arm.joint_names)
    thetas, payloads = RNG.uniform(-2.5, 2.5, (3, n)), np.array([0.0, 1.0, 2.7])
    batch = beam.batch_jacobian(thetas, payloads)
    for theta, payload, J in zip(thetas, payloads, batch):
        expected = numerical_jacobian(lambda t, p=payload: beam(t, p), theta, eps=1e-6)
        assert scale_err(J, expected) < 1e-7
        assert_close(beam.jacobian(theta, payload), J, atol=0, rtol=1e-15)


# random payloads of up to 3 kg bend the skewed arm's links a little past the linear
# range: the test compares code paths, not the range
@pytest.mark.filterwarnings("ignore::semiflex_pin.BeamRangeWarning")
def test_floats_and_arrays_run_the_same_code(robot):
    # one configuration (floats, math.sin) and a chunk (arrays, np.sin): the same lines
    arm, beam = robot
    n = len(arm.joint_names)
    thetas, payloads = RNG.uniform(-3, 3, (40, n)), RNG.uniform(0, 3, 40)
    single = np.stack([beam(t, p) for t, p in zip(thetas, payloads)])
    batch = beam.batch(thetas, payloads)
    for a, b in zip(batch, single):
        assert scale_err(a, b) <= 2e-16


def test_the_program_reads_gravity_at_each_call():
    arm, beam = _arm("skew")
    theta, payload = np.array([0.3, -0.7, 0.1]), 1.2
    before = beam(theta, payload)
    arm.model.gravity = pin.Motion(2.0 * OBLIQUE, np.zeros(3))
    try:
        assert_close(beam(theta, payload), 2.0 * before, atol=0, rtol=1e-14)
        assert_close(beam.batch(theta[None], [payload])[0], 2.0 * before, atol=0, rtol=1e-14)
    finally:
        arm.model.gravity = pin.Motion(OBLIQUE, np.zeros(3))


def test_moving_joints_follow_mimic_multipliers():
    arm, _ = _arm("mimic")
    data = arm.model.createData()
    pin.forwardKinematics(arm.model, data, arm.layout.neutral)
    joints = moving_joints(arm.model, arm.layout, data)
    names = [arm.model.names[mj.joint_id] for mj in joints]
    assert names == ["j1", "j2", "j3"]
    assert [mj.source for mj in joints] == [0, 0, 1]
    assert [mj.multiplier for mj in joints] == [1.0, 2.0, 1.0]
    assert [mj.parent for mj in joints] == [-1, 0, 1]
    # j2's offset of 0.1 rad is in its placement at theta = 0
    assert_close(
        joints[1].rotation[:2, :2],
        [[math.cos(0.1), -math.sin(0.1)], [math.sin(0.1), math.cos(0.1)]],
    )


def test_a_pickled_program_gives_the_same_values():
    arm, beam = _arm("skew")
    program = Statics(
        arm.model,
        arm.layout,
        [arm.model.getJointId(info.joints[0]) for info in arm.extended.flexible],
        beam.compliance,
        beam.self_weight_compliance,
        np.zeros((len(arm.flexible_links), 3, 3)),
        np.arange(6),
    )
    copy = pickle.loads(pickle.dumps(program))
    args = ([0.2, -0.4, 0.05], 1.5, *OBLIQUE.tolist(), math.sin, math.cos)
    assert copy.jacobian(*args) == program.jacobian(*args)
    assert copy.sources == program.sources


@pytest.mark.parametrize("value", [math.inf, -math.inf, math.nan])
def test_non_finite_constants_compile_to_floats_not_to_unknown_names(value):
    # repr(inf) is 'inf', a NameError in the generated code (issue 19); set-up checks
    # refuse such compliances, and the code writer still writes every float validly
    arm, beam = _arm("planar")
    compliance = beam.compliance.copy()
    compliance[0, 1, 1] = value
    program = Statics(
        arm.model,
        arm.layout,
        [arm.model.getJointId(info.joints[0]) for info in arm.extended.flexible],
        compliance,
        beam.self_weight_compliance,
        np.zeros((len(arm.flexible_links), 3, 2)),
        np.array([0, 1, 5]),
    )
    rows = program.deflection([0.2, -0.4], 1.5, 0.0, -9.81, 0.0, math.sin, math.cos)
    dy = rows[1]  # link 1's dy: C[1, 1] times a nonzero shear force
    assert math.isnan(dy) if math.isnan(value) else math.isinf(dy)
    assert all(math.isfinite(v) for v in rows[3:6])  # link 2 keeps its finite compliance


# random wrenches of tens of newtons bend some links past the linear range: the test
# checks the statics' wrenches and torques, not the range
@pytest.mark.filterwarnings("ignore::semiflex_pin.BeamRangeWarning")
def test_wrenches_payload_bodies_and_joint_torques_equal_pinocchios_rnea(robot):
    # the external wrenches at random frames (world or local) and an offset payload body as
    # Pinocchio's external forces and a body at the tip; the joint deflections against
    # minus its generalised static torque over each joint's stiffness
    arm, beam = robot
    n = len(arm.joint_names)
    stiffness = 1e4 * (1.0 + np.arange(n))
    sections = beam.sections or sf.CircularSection(0.05)
    materials = beam.materials or ALU
    compliant = sf.BeamModel(
        arm, sections, materials, joint_stiffness=dict(zip(arm.joint_names, stiffness))
    )
    rows = [0, 1, 5] if arm.dofs == "planar" else slice(None)
    for payload in (0.0, in_plane_payload(arm, sf.Payload(2.3, com=(0.04, -0.03, 0.02)))):
        for theta in RNG.uniform(-2.5, 2.5, (3, n)):
            loads = random_wrenches(RNG, arm)
            across, gravity, tau = rnea_loads(arm, theta, payload, loads)
            assert scale_err(compliant.wrenches(theta, payload, loads), across) < 1e-13
            dtheta = compliant.joint_deflection(theta, payload, loads)
            assert scale_err(dtheta, -tau / stiffness) < 1e-13
            # the frames beyond every O_i^I: the deflection is the compliance times the load
            beyond = [
                w for w in loads if not any(arm.frame_id(w.frame) in p for p in on_beams(beam))
            ]
            across, gravity, _ = rnea_loads(arm, theta, payload, beyond)
            expected = (
                np.einsum("mij,mj->mi", beam.compliance, across)
                + np.einsum(
                    "mij,mj->mi", beam.self_weight_compliance + beam.body_compliance, gravity
                )
            )[:, rows]
            assert scale_err(compliant(theta, payload, beyond), expected) < 1e-13


def on_beams(beam: sf.BeamModel) -> list[set[int]]:
    """The frames on each flexible link before its O_i^I (the links' attachments)."""
    from semiflex_pin.deflection.attached import frame_links

    names = frame_links(beam.arm.model)
    return [
        {fid for fid, name in enumerate(names) if name in links}
        for links in (att.links for att in beam.attachments)
    ]


def test_jacobians_with_loads_and_joints_match_finite_differences(robot):
    arm, beam = robot
    n = len(arm.joint_names)
    compliant = sf.BeamModel(
        arm, beam.sections or sf.CircularSection(0.05), beam.materials or ALU, joint_stiffness=3e4
    )
    payload = in_plane_payload(arm, sf.Payload(1.7, com=(0.02, 0.05, -0.03)))
    for theta in RNG.uniform(-2.5, 2.5, (2, n)):
        loads = random_wrenches(RNG, arm)
        J = compliant.jacobian(theta, payload, loads)
        expected = numerical_jacobian(lambda t, w=loads: compliant(t, payload, w), theta)
        assert scale_err(J, expected) < 1e-7
        Jj = compliant.joint_jacobian(theta, payload, loads)
        expected = numerical_jacobian(
            lambda t, w=loads: compliant.joint_deflection(t, payload, w), theta
        )
        assert scale_err(Jj, expected) < 1e-7
        batch = [w.row(0) for w in loads]  # one configuration of a batch
        assert_close(
            compliant.batch_jacobian(theta[None], payload, loads=batch)[0], J, atol=0, rtol=1e-14
        )
        assert_close(
            compliant.joint_jacobian_batch(theta[None], payload, loads=batch)[0],
            Jj,
            atol=0,
            rtol=1e-14,
        )


def test_rows_of_wrenches_run_as_the_single_calls(robot):
    # one wrench per configuration of a batch: the chunk's columns of the same program
    arm, beam = robot
    n = len(arm.joint_names)
    compliant = sf.BeamModel(
        arm, beam.sections or sf.CircularSection(0.05), beam.materials or ALU, joint_stiffness=3e4
    )
    count = 7
    thetas = RNG.uniform(-3, 3, (count, n))
    frame = arm.tip_frame
    forces, torques = RNG.normal(size=(count, 3)) * 30, RNG.normal(size=(count, 3))
    push = np.array([1.0, 2.0, 3.0])
    plane = arm.load_plane
    if plane is not None:  # a planar arm takes loads in its plane only
        n = plane.normals[arm.frame_id(frame)]
        forces, torques = forces - np.outer(forces @ n, n), np.outer(torques @ n, n)
        push -= (push @ plane.normal) * plane.normal
    loads = [sf.Wrench(frame, forces, torques, "local"), sf.Wrench(arm.base_frame, push)]
    batch = compliant.batch(thetas, 1.5, loads=loads)
    joints = compliant.joint_deflection_batch(thetas, 1.5, loads=loads)
    for r in range(count):
        single = [sf.Wrench(frame, forces[r], torques[r], "local"), loads[1]]
        assert scale_err(batch[r], compliant(thetas[r], 1.5, single)) <= 2e-16
        assert scale_err(joints[r], compliant.joint_deflection(thetas[r], 1.5, single)) <= 2e-16


def test_a_point_payload_runs_the_plain_program():
    arm, beam = _arm("skew")
    theta = np.array([0.3, -0.7, 0.1])
    assert_close(beam(theta, sf.Payload(1.2)), beam(theta, 1.2), atol=0)
    assert list(beam_programs(beam)) == [PLAIN]
    beam(theta, sf.Payload(1.2, com=(0.0, 0.0, 0.1)))
    beam(theta, 1.2, [sf.Wrench("tip", (1.0, 0.0, 0.0))])
    beam(theta, 1.2, [sf.Wrench("tip", (2.0, 0.0, 0.0))])  # the same signature: no new program
    tip = arm.frame_id("tip")
    assert list(beam_programs(beam)) == [PLAIN, (True, ()), (False, ((tip, False),))]


def beam_programs(beam: sf.BeamModel) -> dict:
    """The compiled programs of a beam model's statics, by signature."""
    return beam.statics.programs


def test_programs_compile_once_from_many_threads():
    import threading

    arm, beam = _arm("flat")
    theta = np.array([0.3, 0.1, -0.7])
    loads = [sf.Wrench("l2", (0.0, 3.0, 0.0), (0.0, 0.0, 1.0), "local")]
    barrier = threading.Barrier(4)
    results = []

    def work() -> None:
        barrier.wait()
        results.append(beam(theta, 1.0, loads))

    threads = [threading.Thread(target=work) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(beam_programs(beam)) == 2
    for r in results[1:]:
        assert_close(r, results[0], atol=0)


def test_a_pickled_statics_compiles_new_signatures():
    arm, beam = _arm("skew")
    copy = pickle.loads(pickle.dumps(beam.statics))
    tip = arm.frame_id("tip")
    signature = (True, ((tip, True),))
    args = ([0.2, -0.4, 0.05], 1.5, *OBLIQUE.tolist(), math.sin, math.cos, [0.1] * 9)
    assert copy.program(signature).jacobian(*args) == beam.statics.program(signature).jacobian(
        *args
    )
