"""Tests of semiflex_pin.dynamics.residual: residual vibration after a move, input shaping.

The references are independent of the implementation: the residual of an impulse
sequence on a damped oscillator in closed form, a single-mode oscillator driven by the
moves integrated with scipy's solve_ivp, finite differences of the quintic, and the
arm's own forward kinematics for the tips.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from helpers import assert_close, raises_exactly
from scipy.integrate import solve_ivp

import semiflex_pin as sf
from semiflex_pin.dynamics import dynamics_of
from semiflex_pin.dynamics.residual import (
    GOAL,
    START,
    quintic,
    residual_vibration,
    shaped,
    zv_shaper,
    zvd_shaper,
)


def impulse_residual(shaper, frequency: float, zeta: float) -> float:
    """Amplitude of the vibration left by the impulses on a damped oscillator, per unit.

    Each impulse A_i at t_i leaves A_i·e^(−ζω(t − t_i))·sin(ω_d(t − t_i)); after the last
    one their sum has the amplitude e^(−ζω t_n)·|Σ A_i·e^(ζω t_i)·e^(iω_d t_i)|.
    """
    w = 2 * math.pi * frequency
    wd = w * math.sqrt(1 - zeta * zeta)
    t, a = shaper.times, shaper.amplitudes
    total = np.sum(a * np.exp(zeta * w * t) * np.exp(1j * wd * t))
    return float(abs(total) * math.exp(-zeta * w * t[-1]))


@pytest.mark.parametrize("zeta", [0.0, 0.02, 0.1])
def test_the_shapers_leave_a_damped_oscillator_at_rest(zeta):
    f = 25.0
    for build in (zv_shaper, zvd_shaper):
        shaper = build(f, zeta)
        assert shaper.amplitudes.sum() == pytest.approx(1.0, abs=1e-15)
        assert impulse_residual(shaper, f, zeta) < 1e-15
    half = 0.5 / (f * math.sqrt(1 - zeta * zeta))
    assert zv_shaper(f, zeta).duration == pytest.approx(half, rel=1e-15)
    assert zvd_shaper(f, zeta).duration == pytest.approx(2 * half, rel=1e-15)
    # ZVD is robust: its residual at a 5 % frequency error is second order, ZV's first
    zv_off = impulse_residual(zv_shaper(f, zeta), 1.05 * f, zeta)
    zvd_off = impulse_residual(zvd_shaper(f, zeta), 1.05 * f, zeta)
    assert 0.05 < zv_off < 0.1 and zvd_off < 0.1 * zv_off


def test_the_quintic_goes_rest_to_rest_with_its_derivatives():
    start, goal, T = np.array(START), np.array(GOAL), 0.5
    move = quintic(start, goal, T)
    assert_close(move(0.0)[0], start, atol=0)
    assert_close(move(T)[0], goal, atol=1e-15)
    for t in (-0.1, 0.0, T, T + 0.1):
        assert not move(t)[1].any() and not move(t)[2].any()
    h = 1e-6
    for t in (0.05, 0.2, 0.41):
        assert_close(move(t)[1], (move(t + h)[0] - move(t - h)[0]) / (2 * h), atol=1e-8)
        assert_close(move(t)[2], (move(t + h)[1] - move(t - h)[1]) / (2 * h), atol=1e-6)
    # the shaped move: the same start and goal, later, the sum of the shifted copies
    shaper = zv_shaper(25.0)
    both = shaped(move, shaper)
    assert_close(both(T + shaper.duration)[0], goal, atol=1e-15)
    t = 0.3
    expected = shaper.amplitudes[0] * move(t)[0] + shaper.amplitudes[1] * move(t - 0.02)[0]
    assert_close(both(t)[0], expected, atol=1e-15)


def oscillator_residual(motion, end: float, f: float, zeta: float) -> float:
    """Residual amplitude of x'' + 2ζωx' + ω²x = −θ̈(t) (a mode under base motion)."""
    w = 2 * math.pi * f

    def rhs(t, y):
        return [y[1], -(w * w) * y[0] - 2 * zeta * w * y[1] - motion(t)[2][0]]

    out = solve_ivp(rhs, (0.0, end), [0.0, 0.0], method="DOP853", rtol=1e-12, atol=1e-15)
    x, v = out.y[:, -1]
    wd = w * math.sqrt(1 - zeta * zeta)
    return math.hypot(x, (v + zeta * w * x) / wd)


@pytest.mark.parametrize("zeta", [0.0, 0.02])
def test_the_shaped_quintic_leaves_a_single_mode_at_rest(zeta):
    f, T = 24.5, 0.5
    move = quintic([0.0], [1.0], T)
    plain = oscillator_residual(move, T, f, zeta)
    for build in (zv_shaper, zvd_shaper):
        shaper = build(f, zeta)
        left = oscillator_residual(shaped(move, shaper), T + shaper.duration, f, zeta)
        assert left < 1e-7 * plain  # measured 4e-9: the tolerance of solve_ivp


@pytest.fixture(scope="module")
def study():
    """The reference move of issue 12, undamped (k = 4)."""
    return residual_vibration(sf.load_reference_arm())


def test_the_reference_move_rings_and_the_shapers_remove_it(study):
    # measured (k = 4, 3 kg): 31.4 um unshaped, 0.57 um ZV, 0.03 um ZVD
    moves = study.moves
    assert list(moves) == ["unshaped", "ZV", "ZVD"]
    unshaped, zv, zvd = moves["unshaped"], moves["ZV"], moves["ZVD"]
    assert 1e-5 < unshaped.amplitude_exact < 1e-4
    assert zv.amplitude_exact < unshaped.amplitude_exact / 20
    assert zvd.amplitude_exact < zv.amplitude_exact / 5
    # no damping: the residual does not decay
    assert unshaped.final_amplitude == pytest.approx(unshaped.amplitude_exact, rel=0.02)
    assert abs(unshaped.decay_ratio) < 1e-3
    # the moves end half a damped period (ZV) and a whole one (ZVD) later
    f = study.frequencies["goal"]
    assert zv.move_time == pytest.approx(0.5 + 0.5 / f, rel=1e-12)
    assert zvd.move_time == pytest.approx(0.5 + 1.0 / f, rel=1e-12)
    assert study.shaper_frequency == f


def test_the_frequencies_are_the_first_modes_along_the_move(study):
    arm = sf.load_reference_arm()
    for key, theta in (("start", START), ("goal", GOAL)):
        expected = arm.modes(theta, payload=3.0, count=1, segments=4).frequencies[0]
        assert study.frequencies[key] == pytest.approx(expected, rel=1e-9)
    low, high = sorted((study.frequencies["start"], study.frequencies["goal"]))
    assert 0.98 * low < study.frequencies["mean"] < 1.02 * high


def test_the_tips_are_the_arms_exact_and_linearised_kinematics(study):
    arm = sf.load_reference_arm()
    run = study.moves["unshaped"]
    sim = run.simulation
    static = dynamics_of(arm, 4).segmented.deflection(np.array(GOAL), 3.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", sf.LinearizationWarning)
        for lin, tip, rest in (
            (False, sim.tip, run.static_exact),
            (True, run.tip_linearized, run.static_linearized),
        ):
            for a in (0, len(sim.time) // 3, len(sim.time) - 1):
                T = arm.forward_kinematics(sim.theta[a], sim.deflection[a], linearized=lin)
                assert_close(tip[a], T[:3, 3], atol=1e-12)
            T = arm.forward_kinematics(np.array(GOAL), static, linearized=lin)
            assert_close(rest, T[:3, 3], atol=1e-12)
    # the two kinematics differ by about 1e-7 m (second order in the deflection), far
    # below the residual vibration: the amplitudes agree to 1e-4
    gap = np.abs(sim.tip - run.tip_linearized).max()
    assert 1e-9 < gap < 1e-6
    assert run.amplitude_linearized == pytest.approx(run.amplitude_exact, rel=1e-4)
    after = (sim.time >= run.move_time) & (
        sim.time <= run.move_time + 1 / study.frequencies["goal"]
    )
    assert run.amplitude_exact == run.residual()[after].max()


def test_damping_decays_the_residual_at_its_ratio():
    study = residual_vibration(sf.load_reference_arm(), damping_ratio=0.02, shapers=("ZV",))
    run = study.moves["unshaped"]
    assert run.decay_ratio == pytest.approx(0.02, rel=0.05)  # measured 0.0196
    assert study.moves["ZV"].amplitude_exact < run.amplitude_exact / 20


def test_a_slow_move_leaves_almost_no_residual(study):
    slow = residual_vibration(sf.load_reference_arm(), duration=3.0, shapers=(), settle=0.2)
    fast = study.moves["unshaped"].amplitude_exact
    # measured: a 3 s move leaves 1/165 of the 0.5 s move's residual (0.19 um)
    assert slow.moves["unshaped"].amplitude_exact < 1e-2 * fast


def test_bad_study_inputs_are_refused():
    arm = sf.load_reference_arm()
    with raises_exactly(sf.InvalidOptionError, "shapers must be from ['ZV', 'ZVD'], got 'EI'"):
        residual_vibration(arm, shapers=("EI",))
    with raises_exactly(sf.InvalidOptionError, "frequency must be 'goal' or 'mean', got 'start'"):
        residual_vibration(arm, frequency="start")
    with raises_exactly(sf.ParameterError, "duration must be a finite number > 0 [s], got 0.0"):
        residual_vibration(arm, duration=0.0)
    with pytest.raises(sf.ParameterError, match=r"settle must be at least two periods"):
        residual_vibration(arm, settle=0.01)
    with raises_exactly(sf.ParameterError, "damping_ratio must be in [0, 1) [-], got 1.0"):
        zv_shaper(25.0, 1.0)
    with raises_exactly(sf.ParameterError, "frequency must be a finite number > 0 [Hz], got -1.0"):
        zvd_shaper(-1.0)
