"""Tests of semiflex_pin.viz.animation: the frames of the mode and simulation animations."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import assert_close, raises_exactly

import semiflex_pin as sf
from semiflex_pin.dynamics import dynamics_of, modes
from semiflex_pin.viz import animation as an

THETA = np.radians([20.0, 30.0])
K = 4


@pytest.fixture(scope="module")
def reference() -> sf.FlexibleArm:
    """A private reference arm with the rig's beam model."""
    return sf.load_reference_arm()


@pytest.fixture(scope="module")
def found(reference):
    return modes(reference, THETA, 3.0, count=3, segments=K)


def base_inverse(arm) -> np.ndarray:
    return np.linalg.inv(arm.model.frames[arm.frame_id(arm.base_frame)].placement.homogeneous)


def test_a_mode_cycle_is_the_equilibrium_plus_the_scaled_mode_vector(found):
    a, F = 0.05, 8
    frames = an.mode_frames(found, [2, 1], a, frames_per_cycle=F, cycles=3, period=2.0)
    assert frames.z.shape == (2 * 3 * F, found.vectors.shape[0])
    assert frames.fps == F / 2.0
    assert frames.mode.tolist() == [2] * 3 * F + [1] * 3 * F
    z0 = np.ravel(found.equilibrium.z)
    for start, w in ((0, 2), (3 * F, 1)):
        phi = found.vectors[:, w - 1]
        for c in range(3):
            j = start + c * F
            assert_close(frames.z[j], z0, atol=1e-15)  # phase 0: the equilibrium
            assert_close(frames.z[j + F // 4], z0 + a * phi, atol=1e-15)  # quarter period
            assert_close(frames.z[j + F // 2], z0, atol=1e-15)
            assert_close(frames.z[j + 3 * F // 4], z0 - a * phi, atol=1e-15)
            assert_close(frames.z[j + 1], z0 + a * math.sin(2 * math.pi / F) * phi, atol=1e-15)
    assert_close(frames.theta, np.tile(THETA, (len(frames.z), 1)), atol=0)  # joints locked
    assert_close(frames.time[: F + 1], np.append(np.arange(F) / F, 0.0), atol=1e-15)


def test_the_quarter_period_centreline_is_the_exaggerated_mode_shape(reference, found):
    # to first order in the amplitude: the FK of the segments at z* + A·phi moves the
    # centreline by A·shapes (the modes' own shapes come from the frame Jacobians)
    dyn = dynamics_of(reference, K)
    inv = base_inverse(reference)
    for a in (1e-4, 2e-4):
        frames = an.mode_frames(found, None, a, frames_per_cycle=4, cycles=1)
        for w in (1, 2, 3):
            j = (w - 1) * 4 + 1  # quarter period of mode w
            assert frames.mode[j] == w
            line = an.centreline(dyn, frames.theta[j], frames.z[j])
            for link in reference.flexible_links:
                shown = (inv @ line[link])[:, :3, 3]
                expected = found.centreline[link] + a * found.shapes[link][w - 1]
                assert_close(shown, expected, atol=50 * a**2)  # second order in A
    # the shapes are normalised: the largest centreline displacement is the amplitude
    biggest = max(np.linalg.norm(found.shapes[link][0], axis=1).max() for link in found.shapes)
    assert biggest == pytest.approx(1.0, rel=1e-12)


def test_the_centreline_at_the_equilibrium_is_the_beam_models_shape(reference, found):
    dyn = dynamics_of(reference, K)
    line = an.centreline(dyn, THETA, np.ravel(found.equilibrium.z))
    shape = dyn.segmented.shape(THETA, 3.0)
    inv = base_inverse(reference)
    for link in reference.flexible_links:
        assert line[link].shape == (K + 1, 4, 4)
        assert_close(inv @ line[link], shape[link], atol=1e-12)
        assert_close((inv @ line[link])[:, :3, 3], found.centreline[link], atol=1e-12)


def test_modes_on_joint_springs_move_the_joints_too():
    # the beam model's compliant joints: the motor side stays at theta, the link side
    # at theta + dtheta* + A·sin·phi_theta
    arm = sf.load_reference_arm()
    rig = arm.deflection_model
    arm.set_deflection_model(sf.BeamModel(arm, rig.sections, rig.materials, joint_stiffness=2e4))
    m = modes(arm, THETA, 1.0, count=2, segments=2)
    assert m.coordinates[:2] == ("joint1", "joint2")
    assert m.joints.tolist() == [0, 1]
    frames = an.mode_frames(m, 1, 0.01, frames_per_cycle=4, cycles=1)
    rest = m.equilibrium.joint_deflection
    assert np.abs(rest).max() > 1e-5  # the joints give under the arm's weight
    assert_close(frames.theta[1], THETA, atol=0.0)
    assert_close(frames.joint_deflection[1], rest + 0.01 * m.vectors[:2, 0], atol=1e-15)
    assert_close(frames.joint_deflection[0], rest, atol=0.0)
    assert_close(frames.z[1], np.ravel(m.equilibrium.z) + 0.01 * m.vectors[2:, 0], atol=1e-15)


def test_simulation_frames_resample_the_motion_in_slow_motion(reference):
    move = lambda t: THETA + np.array([0.2, -0.1]) * min(t / 0.04, 1.0)  # noqa: E731
    sim = reference.simulate(move, 0.05, payload=1.0, segments=2, dt=1e-3)
    f = 30.0
    frames = an.simulation_frames(sim, f, slow_motion=20.0, fps=25.0)
    step = 1.0 / (25.0 * 20.0)  # 2 ms of simulated time per frame
    assert frames.fps == 25.0 and (frames.mode == 0).all()
    assert_close(np.diff(frames.time)[:-1], np.full(len(frames.time) - 2, step), atol=1e-15)
    assert frames.time[0] == 0.0 and frames.time[-1] == sim.time[-1]
    for j in (0, 5, 12, len(frames.time) - 1):  # frame times that are sample times
        (a,) = np.nonzero(np.isclose(sim.time, frames.time[j], rtol=0, atol=1e-12))
        assert_close(frames.z[j], f * sim.z[a[0]], atol=1e-12)
        assert_close(frames.theta[j], sim.theta[a[0]], atol=1e-12)
    # between samples: linear interpolation (a 0.5 ms display step)
    half = an.simulation_frames(sim, 1.0, slow_motion=80.0, fps=25.0)
    assert_close(half.z[1], (sim.z[0] + sim.z[1]) / 2, atol=1e-15)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"which": [4]}, "which must list mode numbers from 1 to 3 (1 = lowest), got [4]"),
        ({"which": []}, "which must list mode numbers from 1 to 3 (1 = lowest), got []"),
        ({"which": 0}, "which must list mode numbers from 1 to 3 (1 = lowest), got 0"),
        ({"which": [True]}, "which must list mode numbers from 1 to 3 (1 = lowest), got [True]"),
        ({"amplitude": 0.0}, "amplitude must be a finite number > 0 [m], got 0.0"),
        ({"amplitude": math.nan}, "amplitude must be a finite number > 0 [m], got nan"),
        ({"frames_per_cycle": 6}, "frames_per_cycle must be a multiple of 4, got 6"),
        ({"frames_per_cycle": 2}, "frames_per_cycle must be an integer >= 4, got 2"),
        ({"cycles": 0}, "cycles must be an integer >= 1, got 0"),
        ({"cycles": 1.5}, "cycles must be an integer >= 1, got 1.5"),
        ({"period": -1}, "period must be a finite number > 0 [s], got -1"),
    ],
)
def test_bad_mode_frame_options(found, kwargs, message):
    options = {"which": None, "amplitude": 0.1} | kwargs
    with raises_exactly(sf.ParameterError, message):
        an.mode_frames(found, **options)


def test_bad_simulation_frame_options(reference):
    sim = reference.simulate(THETA, 0.01, segments=2, dt=1e-3)
    with raises_exactly(sf.ParameterError, "factor must be a finite number >= 0, got -1.0"):
        an.simulation_frames(sim, -1.0)
    with raises_exactly(sf.ParameterError, "slow_motion must be a finite number > 0 [-], got 0"):
        an.simulation_frames(sim, 1.0, slow_motion=0)
    with raises_exactly(sf.ParameterError, "fps must be a finite number > 0 [1/s], got inf"):
        an.simulation_frames(sim, 1.0, fps=math.inf)
