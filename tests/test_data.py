"""Tests of the Pinocchio Data an arm makes (issue 20, item 1): at most one per model and
thread, on first use, none for a large model (semiflex_pin.core.pinocchio_data).

The results do not change: where the computation is Pinocchio's on a Data, as before,
bit for bit against the same Pinocchio calls made here on a Data of the same model; where
a model runs without a Data (a large one, or any arm built with ``DATA_LIMIT`` below its
Data: ``helpers.without_data``), to 1e-12 of Pinocchio's, on five arms: the reference arm,
ur5, panda, a generated 20-link chain and a side branch on a prismatic mimic joint.
"""

from __future__ import annotations

import contextlib
import threading
import warnings

import numpy as np
import pinocchio as pin
import pytest
from helpers import (
    COPY_IK,
    FIVE_ARMS,
    REFERENCE_URDF,
    assert_close,
    copy_results,
    flat_results,
    raises_exactly,
    relative_error,
    robot_urdf,
    without_data,
)

import semiflex_pin as sf
from semiflex_pin.core import (
    aligned_frame_jacobian,
    frame_placement,
    joint_twists,
    pinocchio_data,
    placements,
    uses_data,
)
from semiflex_pin.deflection.statics import Statics

RNG = np.random.default_rng(20)


def _configurations(arm: sf.FlexibleArm, count: int = 3) -> list[np.ndarray]:
    """Configurations q of arm.model: random θ, deflections of a few millimetres."""
    n = len(arm.joint_names)
    return [
        arm.configuration(RNG.uniform(-2.0, 2.0, n), RNG.uniform(-3e-3, 3e-3, arm.deflection_shape))
        for _ in range(count)
    ]


def _folded(arm: sf.FlexibleArm) -> pin.Model:
    """arm.model with the base transform premultiplied onto the placements on the universe.

    The model of the arm's single exact FK (poses in O0), built here on its own.
    """
    folded = pin.Model(arm.model)
    base = arm.layout.base_inverse
    for j in range(1, folded.njoints):
        if folded.parents[j] == 0:
            folded.jointPlacements[j] = base * folded.jointPlacements[j]
    for f in range(folded.nframes):
        frame = folded.frames[f]
        if frame.parentJoint == 0:
            frame.placement = base * frame.placement
            folded.frames[f] = frame
    return folded


@pytest.fixture(scope="module", params=list(FIVE_ARMS))
def pair(request) -> tuple[str, sf.FlexibleArm, sf.FlexibleArm]:
    """An arm of each kind twice: as built (with a Data), and without a Data."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        build = FIVE_ARMS[request.param]
        return request.param, build(), without_data(build)


# ---------------------------------------------------------------------- the same results
def test_an_arm_without_a_data_gives_the_results_of_one_with_a_data(pair):
    # FK exact and linearised, deflections, batches, Jacobians, total Jacobians, IK, loads,
    # payload bodies, joint deflections (test_threads._results)
    name, arm, bare = pair
    assert arm.thread_data() is not None and bare.thread_data() is None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        expected, found = copy_results(arm, False), copy_results(bare, False)
    assert len(found) == len(expected)
    for k, (a, b) in enumerate(zip(found, expected)):
        if k == COPY_IK:  # an iterate stopped at the IK's tolerance (below)
            continue
        for x, y in zip(flat_results(a), flat_results(b), strict=True):
            if isinstance(x, str) or isinstance(y, str):
                assert x == y, (name, k)
            else:
                assert relative_error(x, y) <= 1e-12, (name, k)
    # the IK: both meet the target to its tolerance (1e-10 m), from round-off-different
    # computations, so their θ agree to about the tolerance over the reach, and an
    # iteration may be one more or less where the last step lands at the tolerance
    assert isinstance(found[COPY_IK], list) and isinstance(expected[COPY_IK], list), name
    theta_a, theta_b = found[COPY_IK][0], expected[COPY_IK][0]
    assert relative_error(theta_a, theta_b) <= 1e-9, name
    assert np.linalg.norm(arm.tip_position(theta_a) - arm.tip_position(theta_b)) <= 2e-10


def test_the_exact_fk_is_pinocchios_on_a_data_bit_for_bit_and_without_one_to_1e12(pair):
    # the old path, computed here: Pinocchio's forwardKinematics of the model folded into
    # O0, on a Data of its own; every frame (the mimic branch's lens: the seam's recursion)
    name, arm, bare = pair
    folded = _folded(arm)
    data = pin.Data(folded)
    frames = [
        arm.tip_frame,
        *arm.flexible_links,
        *(f"{link}_actual" for link in arm.flexible_links),
    ]
    if name == "prismatic mimic branch":
        frames += ["lens", "side_arm"]
    for q in _configurations(arm):
        theta, eps = arm.split(q)
        pin.forwardKinematics(folded, data, q)
        for frame in frames:
            expected = pin.updateFramePlacement(folded, data, arm.frame_id(frame)).homogeneous
            assert np.array_equal(arm.forward_kinematics(theta, eps, frame=frame), expected)
            T = bare.forward_kinematics(theta, eps, frame=frame)
            assert relative_error(T, expected) <= 1e-12, (name, frame)


def test_the_exact_jacobians_are_pinocchios_on_a_data_bit_for_bit_and_without_one_to_1e12(pair):
    name, arm, bare = pair
    model = arm.model
    data = pin.Data(model)
    R0 = arm.layout.base_inverse.rotation
    frames = [arm.tip_frame, arm.flexible_links[-1]]
    if name == "prismatic mimic branch":
        frames.append("lens")  # moved by the mimic joint: its column is joint2's
    for q in _configurations(arm, 2):
        theta, eps = arm.split(q)
        for frame in frames:
            J = pin.computeFrameJacobian(
                model, data, q, arm.frame_id(frame), pin.LOCAL_WORLD_ALIGNED
            )
            J0 = np.empty_like(J)
            J0[:3] = R0 @ J[:3]
            J0[3:] = R0 @ J[3:]
            Jt = J0[:, arm.layout.theta_v_indices]
            Je = J0[:, arm.layout.deflection_v_indices.ravel()].reshape(6, *eps.shape)
            found = sf.frame_jacobians(arm, theta, eps, frame=frame)
            assert np.array_equal(found[0], Jt) and np.array_equal(found[1], Je)
            bare_t, bare_e = sf.frame_jacobians(bare, theta, eps, frame=frame)
            assert relative_error(bare_t, Jt) <= 1e-12, (name, frame)
            assert relative_error(bare_e, Je) <= 1e-12, (name, frame)


def test_the_seams_recursion_is_pinocchios_to_round_off_on_every_frame(pair):
    # placements, frame placements, LOCAL_WORLD_ALIGNED frame Jacobians and joint twists
    # without a Data against Pinocchio's calls on one; with one, Pinocchio's bit for bit
    name, arm, _ = pair
    model = arm.model
    data = pin.Data(model)
    joints = [j for j in range(1, model.njoints) if model.joints[j].nv == 1]
    frames = list(range(model.nframes))
    for q in _configurations(arm, 2):
        pin.framesForwardKinematics(model, data, q)
        expected = [M.homogeneous for M in (*data.oMi, *data.oMf)]
        for placed in (placements(model, q, data), placements(model, q, None)):
            found = [M.homogeneous for M in (*placed.oMi, *placed.oMf)]
            assert max(relative_error(a, b) for a, b in zip(found, expected)) <= 1e-15
        for fid in frames:
            J = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED).copy()
            M = data.oMf[fid].homogeneous.copy()
            J1, M1 = aligned_frame_jacobian(model, q, fid, data)
            assert np.array_equal(J1, J) and np.array_equal(M1.homogeneous, M)
            J2, M2 = aligned_frame_jacobian(model, q, fid, None)
            assert relative_error(J2, J) <= 1e-14, (name, model.frames[fid].name)
            assert relative_error(M2.homogeneous, M) <= 1e-15
            assert relative_error(frame_placement(model, q, fid).homogeneous, M) <= 1e-15
        pin.computeJointJacobians(model, data, q)
        twists = data.J[:, [model.joints[j].idx_vExtended for j in joints]].copy()
        tip = pin.updateFramePlacement(model, data, arm.layout.tip_frame_id).homogeneous.copy()
        for given in (data, None):
            T, (F,) = joint_twists(model, q, joints, [arm.layout.tip_frame_id], given)
            assert relative_error(T, twists) <= (0.0 if given else 1e-14)
            assert relative_error(F.homogeneous, tip) <= (0.0 if given else 1e-15)


def test_the_statics_recorded_without_a_data_are_those_recorded_with_one(pair):
    # Statics without placements computes them by the seam's recursion: its programs give
    # the values of the programs recorded from Pinocchio's placements on a Data
    name, arm, _ = pair
    beam = arm.deflection_model
    model, m = arm.model, len(arm.flexible_links)
    rows = np.arange(6) if arm.dofs == "spatial" else np.array([0, 1, 5])
    args = (
        model,
        arm.layout,
        [model.getJointId(info.joints[0]) for info in arm.extended.flexible],
        beam.compliance,
        beam.self_weight_compliance + beam.body_compliance,
        np.zeros((m, 3, len(rows))),
        rows,
    )
    alone = Statics(*args)
    recorded = Statics(*args, placed=placements(model, arm.layout.neutral, pin.Data(model)))
    n = len(arm.joint_names)
    for _ in range(3):
        values = (RNG.uniform(-2, 2, n).tolist(), 1.5, 0.0, 0.0, -9.81, np.sin, np.cos)
        assert relative_error(alone.deflection(*values), recorded.deflection(*values)) <= 1e-14
        assert relative_error(alone.jacobian(*values), recorded.jacobian(*values)) <= 1e-14


# ---------------------------------------------------------------------- how many Data
@contextlib.contextmanager
def _counting(monkeypatch):
    """The Data made in the block: (thread id, id of the model) per ``pin.Data`` or
    ``createData`` call."""
    made: list[tuple[int, int]] = []
    new_data, create = pin.Data, pin.Model.createData

    def counted(*args):
        made.append((threading.get_ident(), id(args[0]) if args else 0))
        return new_data(*args)

    def created(model):
        made.append((threading.get_ident(), id(model)))
        return create(model)

    with monkeypatch.context() as patch:
        patch.setattr(pin, "Data", counted)
        patch.setattr(pin.Model, "createData", created)
        yield made


def _workload(arm: sf.FlexibleArm) -> None:
    """A deflection model, Jacobians, IK and FK: what a set-up and a control loop call."""
    n = len(arm.joint_names)
    theta = np.radians(np.resize([30.0, -40.0, 20.0], n))
    arm.jacobian(theta, arm.deflection(theta, 1.0))
    arm.jacobian(theta, arm.deflection(theta, 1.0), linearized=True)
    arm.total_jacobian(theta, 1.0)
    arm.solve_ik(arm.tip_position(theta, 1.0), 1.0)
    arm.forward_kinematics(theta)


@pytest.mark.parametrize("which", ["reference arm", "ur5"])
def test_an_arm_makes_at_most_one_data_per_model_and_thread(which, monkeypatch):
    main = threading.get_ident()
    ur5 = robot_urdf("ur5")  # example-robot-data's loader makes Data of its own
    with _counting(monkeypatch) as made:
        if which == "ur5":
            links = ["upper_arm_link", "forearm_link"]
            arm = sf.FlexibleArm.from_urdf(ur5, links, "spatial", "tool0")
            section: sf.Section = sf.TubeSection(0.06, 0.003)
        else:
            arm = sf.FlexibleArm.from_urdf(REFERENCE_URDF)
            section = sf.RectangularSection(0.05, 0.02)  # within the linear range
        assert made == []  # from_urdf: the Data is made on first use
        beam = sf.BeamModel(arm, section, sf.Material.steel())
        assert made == [(main, id(arm.model))]  # the set-up's placements: arm.data
        arm.set_deflection_model(beam)
        _workload(arm)  # the Jacobians, the IK and the FK share it
        assert made == [(main, id(arm.model))]
        assert arm.thread_data() is arm.data  # the builder's thread: arm.data
        thread = threading.Thread(target=_workload, args=(arm,))
        thread.start()
        thread.join()
        assert len(made) == 2 and made[1][1] == id(arm.model) and made[1][0] != main


def test_a_large_model_makes_no_data_at_all(monkeypatch):
    # a 40-link spatial chain, every link flexible (nv = 280: a Data is 720 MB)
    with _counting(monkeypatch) as made:
        arm = sf.FlexibleArm.from_urdf(sf.serial_chain_urdf(40), dofs="spatial")
        assert arm.model.nv == 280 and not uses_data(arm.model)
        section, material = sf.TubeSection(0.08, 0.006), sf.Material.steel()
        arm.set_deflection_model(sf.BeamModel(arm, section, material))
        theta = np.zeros(40)
        assert_close(arm.forward_kinematics(theta)[:3, 3], [4.0, 0.0, 0.0], atol=1e-14)
        eps = arm.deflection(theta)
        assert eps[0, 2] < 0.0  # gravity bends the horizontal chain down (δz of link 1)
        Jt, Je = sf.frame_jacobians(arm, theta, eps)
        assert Jt.shape == (6, 40) and Je.shape == (6, 40, 6)
        assert_close(Jt[:3, 0], [0.0, 4.0, 0.0], atol=1e-3)  # joint 1 turns the tip about z
        assert arm.thread_data() is None
    assert made == []


def test_arm_data_is_made_on_first_use_after_the_memory_budget(monkeypatch):
    # reading arm.data allocates it (here under a budget it exceeds), the arm's own calls
    # of a model without one need none
    arm = without_data(sf.load_reference_arm)
    theta = np.radians([20.0, 30.0])
    with sf.memory_budget(1000):
        T = arm.forward_kinematics(theta)
        arm.jacobian(theta)
        size = sf.memory.format_bytes(33.0 * 8**3)
        with raises_exactly(
            sf.MemoryBudgetError,
            f"arm.data: the pinocchio Data of a model of nv = 8 (it grows as nv³) needs about "
            f"{size}, more than the memory budget of 1000 B (memory_budget(1000)): fewer "
            "flexible links or planar deflection blocks (3 coordinates per link instead of "
            "6); the arm's own calls need no Data above 128 MiB; or raise the budget "
            "(sf.set_memory_budget, 'with sf.memory_budget(...)', SEMIFLEX_MEMORY_BUDGET, or "
            "semiflex --memory-budget)",
        ):
            arm.data  # noqa: B018
    data = arm.data
    assert isinstance(data, pin.Data) and arm.data is data  # made once, then kept
    assert np.array_equal(arm.forward_kinematics(theta), T)  # the arm still runs without it


def test_pinocchio_data_is_what_the_seam_says():
    assert pinocchio_data.DATA_LIMIT == 128 * 2**20
    model = pin.Model()
    for j in range(159):
        model.addJoint(j, pin.JointModelRX(), pin.SE3.Identity(), f"j{j}")
    assert uses_data(model)  # 33 B·159³ = 126.5 MiB, within 128 MiB
    model.addJoint(159, pin.JointModelRX(), pin.SE3.Identity(), "j159")
    assert not uses_data(model)  # nv = 160: 128.9 MiB
