"""Tests of semiflex_pin.core.chain: the compiled chain of a frame, planar and spatial."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import random_inputs, ur5_arm

import semiflex_pin as sf
from semiflex_pin.core import linearized_block, program

RNG = np.random.default_rng(16)


@pytest.fixture(scope="module")
def ur5() -> sf.FlexibleArm:
    return ur5_arm()


def test_planar_chains_are_detected(arm, spatial_arm, ur5, skew, flat):
    assert program(arm, None, False).planar and program(arm, None, True).planar
    assert program(flat, None, False).planar and program(flat, None, True).planar
    for other in (spatial_arm, ur5, skew):
        assert not program(other, None, False).planar
        assert not program(other, None, True).planar


@pytest.mark.parametrize("name", ["arm", "flat", "spatial_arm", "ur5", "skew"])
@pytest.mark.parametrize("linearized", [False, True])
def test_one_program_for_one_configuration_and_for_a_chunk(request, name, linearized):
    """pose_scalar (Python floats) runs the program of the chunks: the same bits, -0.0 too."""
    a = request.getfixturevalue(name)
    thetas, deflections = random_inputs(RNG, a, 40)
    deflections[:3] = 0.0  # zero deflection: the signs of zero entries must agree too
    prog = program(a, None, linearized)
    assert prog.planar == (name in ("arm", "flat"))
    chunk = np.empty((len(thetas), 4, 4))
    prog.poses(thetas, deflections, chunk, prog.work(len(thetas)))
    for t, e, T in zip(thetas, deflections, chunk):
        one = prog.pose_scalar(t.tolist() + e.ravel().tolist())
        assert np.array_equal(one, T) and np.array_equal(np.signbit(one), np.signbit(T))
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


@pytest.mark.parametrize("name", ["arm", "spatial_arm", "ur5", "skew"])
def test_the_single_linearised_fk_runs_the_compiled_chain(request, name):
    """One program for the single call and the batches: the same bits, planar or spatial."""
    arm = request.getfixturevalue(name)
    thetas, deflections = random_inputs(RNG, arm, 5, 1e-3)
    prog = program(arm, None, True)
    chunk = np.empty((5, 4, 4))
    prog.poses(thetas, deflections, chunk, prog.work(5))
    for t, e, T in zip(thetas, deflections, chunk):
        assert np.array_equal(arm.forward_kinematics(t, e, linearized=True), T)
