"""Tests of semiflex_pin.core.chain: the compiled chain of a frame, planar and spatial."""

from __future__ import annotations

import ast

import numpy as np
import pytest
from helpers import (
    REFERENCE_URDF,
    assert_close,
    erd_urdf,
    independent_linearised,
    raises_exactly,
    random_inputs,
    ur5_arm,
)
from test_beam import moving_branch_urdf

import semiflex_pin as sf
from semiflex_pin.core import linearized_block, program
from semiflex_pin.core.chain import VARIANTS, Work, single_function
from semiflex_pin.exceptions import InvalidOptionError
from semiflex_pin.kinematics import batch

RNG = np.random.default_rng(16)

#: Every arm fixture of this module: planar (arm, flat: a −z axis, a prismatic and a
#: continuous joint, a side branch on a revolute mimic joint), spatial (spatial_arm, ur5,
#: skew: unaligned axes and a prismatic joint, continuous, a side branch on a prismatic
#: mimic joint, a 20-link chain).
ARMS = [
    "arm",
    "flat",
    "planar_branch",
    "spatial_arm",
    "ur5",
    "skew",
    "continuous",
    "mimic_branch",
    "chain20",
]


@pytest.fixture(scope="module")
def ur5() -> sf.FlexibleArm:
    return ur5_arm()


@pytest.fixture(scope="module")
def continuous() -> sf.FlexibleArm:
    """The spatial reference arm with joint2 continuous (θ is not in q as it is)."""
    text = REFERENCE_URDF.read_text()
    text = text.replace('name="joint2" type="revolute"', 'name="joint2" type="continuous"')
    return sf.FlexibleArm.from_urdf(text, dofs="spatial")


@pytest.fixture(scope="module")
def mimic_branch() -> sf.FlexibleArm:
    """The reference arm with a side branch sliding on a prismatic mimic of joint2."""
    return sf.FlexibleArm.from_urdf(
        moving_branch_urdf(False, True), tip_frame="tip", dofs="spatial"
    )


@pytest.fixture(scope="module")
def planar_branch() -> sf.FlexibleArm:
    """The planar reference arm with a side branch turning on a revolute mimic of joint2."""
    return sf.FlexibleArm.from_urdf(moving_branch_urdf(False), tip_frame="tip")


@pytest.fixture(scope="module")
def chain20() -> sf.FlexibleArm:
    return sf.FlexibleArm.from_urdf(sf.serial_chain_urdf(20), dofs="spatial", tip_frame="tip")


def test_planar_chains_are_detected(arm, spatial_arm, ur5, skew, flat):
    assert program(arm, None, False).planar and program(arm, None, True).planar
    assert program(flat, None, False).planar and program(flat, None, True).planar
    for other in (spatial_arm, ur5, skew):
        assert not program(other, None, False).planar
        assert not program(other, None, True).planar


@pytest.mark.parametrize("name", ARMS)
@pytest.mark.parametrize("linearized", [False, True])
def test_one_program_for_one_configuration_and_for_a_chunk(request, name, linearized):
    """pose_scalar (Python floats) runs the program of the chunks: the same bits, -0.0 too."""
    a = request.getfixturevalue(name)
    thetas, deflections = random_inputs(RNG, a, 40)
    deflections[:3] = 0.0  # zero deflection: the signs of zero entries must agree too
    prog = program(a, None, linearized)
    assert prog.planar == (name in ("arm", "flat", "planar_branch"))
    origins = np.empty((len(thetas), 3))
    prog.positions(thetas, deflections, origins, prog.work(len(thetas)))
    chunk = np.empty((len(thetas), 4, 4))
    prog.poses(thetas, deflections, chunk, prog.work(len(thetas)))
    for t, e, T in zip(thetas, deflections, chunk):
        one = prog.pose_scalar(t.tolist() + e.ravel().tolist())
        assert np.array_equal(one, T) and np.array_equal(np.signbit(one), np.signbit(T))
    assert np.array_equal(origins, chunk[:, :3, 3])  # the positions-only program: the same
    if a.model.nq == a.model.nv:  # no continuous joint: the same program on Pinocchio's q
        for t, e, T in zip(thetas, deflections, chunk):
            one = prog.pose_scalar(a.configuration(t, e).tolist(), by_q=True)
            assert np.array_equal(one, T)


def test_linearized_block_is_eq_19():
    dx, dy, dz, dpsi, dbeta, dphi = 1e-3, -2e-3, 3e-3, 0.01, -0.02, 0.03
    expected = np.array(
        [
            [1.0, -dphi, dbeta, dx],
            [dphi, 1.0, -dpsi, dy],
            [-dbeta, dpsi, 1.0, dz],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )
    assert np.array_equal(linearized_block([dx, dy, dz, dpsi, dbeta, dphi], "spatial"), expected)
    planar = expected.copy()
    planar[0, 2] = planar[2, 0] = planar[1, 2] = planar[2, 1] = planar[2, 3] = 0.0
    assert np.array_equal(linearized_block((dx, dy, dphi), "planar"), planar)


@pytest.mark.parametrize("name", ARMS)
def test_the_single_linearised_fk_runs_the_compiled_chain(request, name):
    """One program for the single call and the batches: the same bits, planar or spatial."""
    arm = request.getfixturevalue(name)
    thetas, deflections = random_inputs(RNG, arm, 12, 1e-3)
    deflections[:2] = 0.0
    prog = program(arm, None, True)
    chunk = np.empty((12, 4, 4))
    prog.poses(thetas, deflections, chunk, prog.work(12))
    batch = arm.forward_kinematics_batch(thetas, deflections, linearized=True, chunk_size=5)
    assert np.array_equal(batch, chunk) and np.array_equal(np.signbit(batch), np.signbit(chunk))
    for t, e, T in zip(thetas, deflections, chunk):
        one = arm.forward_kinematics(t, e, linearized=True)
        assert np.array_equal(one, T) and np.array_equal(np.signbit(one), np.signbit(T))


@pytest.mark.parametrize("name", ARMS)
def test_the_single_linearised_fk_is_the_independent_product(request, name):
    """The generated code against Pinocchio's frames times the eq (19) blocks."""
    arm = request.getfixturevalue(name)
    thetas, deflections = random_inputs(RNG, arm, 10)
    for t, e in zip(thetas, deflections):
        expected = independent_linearised(arm, t, e)
        assert_close(arm.forward_kinematics(t, e, linearized=True), expected, atol=1e-14)


@pytest.mark.parametrize("name", ARMS)
def test_the_generated_code_is_straight_line_python(request, name):
    """Every variant's source compiles, is one function without a branch or a loop, and is
    generated once per program (the program once per frame and model, in the layout)."""
    arm = request.getfixturevalue(name)
    for linearized in (False, True):
        prog = program(arm, None, linearized)
        assert program(arm, None, linearized) is prog
        for variant in VARIANTS:
            generated = prog.generated(variant)
            assert prog.generated(variant) is generated
            compile(generated.source, f"<{generated.name}>", "exec")
            (function,) = ast.parse(generated.source).body
            assert isinstance(function, ast.FunctionDef) and function.name == generated.name
            body = function.body
            if linearized and variant == "single" and arm.deflection_shape[0]:  # the guard
                guard = body.pop(1)
                assert isinstance(guard, ast.If) and ast.unparse(guard.body) == "return None"
            kinds = {type(node) for node in ast.walk(ast.Module(body, []))}
            assert not kinds & {ast.If, ast.For, ast.While, ast.IfExp, ast.Lambda}
            assert body[-1].__class__ is ast.Return
        work = prog.work(1)  # every node writes into the work: no temporaries per chunk
        per_row = work.V.nbytes + work.S.nbytes + work.pose.nbytes + work.pos.nbytes
        assert per_row <= batch.CHUNK_ROW_BYTES / 2


@pytest.mark.parametrize("name", ["arm", "ur5", "chain20"])
def test_the_linearised_single_code_checks_every_deflection_angle(request, name):
    """None for an angle of any link beyond ±LINEARIZATION_WARN_ANGLE (or NaN); with
    checked=False, or through forward_kinematics (which warns), the pose of pose_scalar; a
    translation of any size passes."""
    arm = request.getfixturevalue(name)
    limit = sf.core.LINEARIZATION_WARN_ANGLE
    run = single_function(arm.model, arm.layout, arm.layout.tip_frame_id, True)
    prog = program(arm, None, True)
    n, (m, k) = len(arm.joint_names), arm.deflection_shape
    theta = RNG.uniform(-1.0, 1.0, n)
    for link in range(m):
        for column in range(k):
            eps = np.zeros((m, k))
            rotation = column in arm.layout.rotation_columns
            for value in (limit, -limit, 1.5 * limit, -1.5 * limit, np.nan):
                eps[link, column] = value
                values = theta.tolist() + eps.ravel().tolist()
                one = run(values)
                if not rotation or abs(value) <= limit:
                    assert np.array_equal(one, prog.pose_scalar(values), equal_nan=True)
                else:
                    assert one is None
                    assert np.array_equal(
                        run(values, False), prog.pose_scalar(values), equal_nan=True
                    )
    eps = np.zeros((m, k))
    eps[-1, arm.layout.rotation_columns[-1]] = 2 * limit
    with pytest.warns(sf.LinearizationWarning):
        pose = arm.forward_kinematics(theta, eps, linearized=True)
    assert np.array_equal(pose, prog.pose_scalar(theta.tolist() + eps.ravel().tolist()))


def test_the_linearised_fk_of_an_arm_without_flexible_links():
    """No angle to check: the generated code still takes ``checked``, the checked path
    (a list, no deflection) gives the plain path's pose, and both the exact one's."""
    arm = sf.FlexibleArm.from_urdf(erd_urdf("ur5"), flexible_links=[], tip_frame="tool0")
    theta = RNG.uniform(-1.0, 1.0, 6)
    plain = arm.forward_kinematics(theta, np.zeros(arm.deflection_shape), linearized=True)
    assert np.array_equal(arm.forward_kinematics(theta.tolist(), None, linearized=True), plain)
    assert_close(plain, arm.forward_kinematics(theta), atol=1e-15)


@pytest.mark.parametrize("size", [1, 472, 512, 3392, 8192])
def test_the_work_rows_are_not_4_kib_apart(size):
    """Rows of every work buffer start 320 B apart modulo 4 KiB (rows 64 KiB apart, as
    8192 configurations are, made the planar chunk 7-13 % slower: 4K aliasing); views of
    ``size`` configurations, the poses' constant entries set."""
    work = Work(3, 12, size)
    rows = [*work.V.reshape(-1, size), *work.S, *work.pose, *work.pos]
    assert all(row.shape == (size,) and row.flags.c_contiguous for row in rows)
    for buf in (work.V.reshape(-1, size), work.S, work.pose, work.pos):
        start = buf.__array_interface__["data"][0]
        offsets = {(row.__array_interface__["data"][0] - start) % 4096 for row in buf}
        assert offsets == {320 * i % 4096 for i in range(len(buf))}
    assert (work.pose[10] == 1.0).all() and (work.pose[15] == 1.0).all()
    assert not work.pose[[0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 11, 12, 13, 14]].any()


def test_a_frame_on_a_side_branch():
    """The lens on a flexible side branch of link1, whose joint ``hand`` drives joint2 (a
    mimic of it, off the lens's chain): single = batch, = the independent product."""
    arm = sf.FlexibleArm.from_urdf(moving_branch_urdf(True), tip_frame="lens")
    thetas, deflections = random_inputs(RNG, arm, 8)
    batch = arm.forward_kinematics_batch(thetas, deflections, linearized=True, frame="lens")
    for t, e, T in zip(thetas, deflections, batch):
        one = arm.forward_kinematics(t, e, linearized=True, frame="lens")
        assert np.array_equal(one, T)
        assert_close(one, independent_linearised(arm, t, e), atol=1e-14)


def test_an_unknown_variant_is_refused(ur5):
    with raises_exactly(
        InvalidOptionError,
        "variant must be one of single, single_q, chunk, chunk_positions, got 'fast'",
    ):
        program(ur5, None, True).generated("fast")
