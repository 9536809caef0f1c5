"""Tests of semiflex_pin.dynamics.simulation: the time simulation of the vibrating arm.

The references are independent of the implementation: energy conservation, the first
mode's frequency from modes and the integrator's frequency error in closed form, the
logarithmic decrement of the damping, the static deflection of a slow move.
"""

from __future__ import annotations

import math
import re
import warnings

import numpy as np
import pytest
import scipy.linalg
import scipy.optimize
from helpers import assert_close, raises_exactly
from scipy.optimize import brentq
from vibration_cases import (
    THETA_REF,
)

import semiflex_pin as sf
from semiflex_pin.dynamics import (
    Simulation,
    dynamics_of,
    simulate,
)
from semiflex_pin.dynamics.modal import natural_modes
from semiflex_pin.dynamics.simulation import damping_matrix, run_simulation, start_modes
from semiflex_pin.exceptions import DynamicsWarning


@pytest.fixture(scope="module")
def reference() -> sf.FlexibleArm:
    """A private reference arm with the rig's beam model."""
    return sf.load_reference_arm()


# ---------------------------------------------------------------------- simulation
END = np.radians([50.0, -20.0])


def quintic(duration: float):
    """θ(t) from THETA_REF to END along a quintic of the given duration, then held."""

    def theta(t: float) -> np.ndarray:
        s = min(max(t / duration, 0.0), 1.0)
        return THETA_REF + (END - THETA_REF) * (10 * s**3 - 15 * s**4 + 6 * s**5)

    return theta


def crossings(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Times of the upward zero crossings of y(t), by linear interpolation."""
    i = np.nonzero((y[:-1] < 0) & (y[1:] >= 0))[0]
    return t[i] - y[i] * (t[i + 1] - t[i]) / (y[i + 1] - y[i])


def own_first_frequency(dyn, payload: float = 0.0) -> float:
    """f1 [Hz] of the simulated model itself: its rigid bodies' mass (no consistent mass).

    The modes (natural_modes) carry the links' consistent mass; the simulation integrates
    the rigid-body model, whose f1 is 0.03 % lower on the reference arm at k = 4.
    """
    omega = start_modes(dyn, dyn.equilibrium(THETA_REF, payload))[3]
    return float(omega[0] / (2 * math.pi))


def vibration(reference, payload: float, **options) -> tuple[Simulation, np.ndarray, float]:
    """Free vibration from the undeformed arm: the run, the tip signal along mode 1, f1."""
    dyn = dynamics_of(reference, 4)
    first = natural_modes(dyn, THETA_REF, payload, count=1)
    f1 = own_first_frequency(dyn, payload)
    sim = run_simulation(dyn, THETA_REF, options.pop("periods", 20) / f1, payload, **options)
    tip_eq = first.centreline["link2"][-1]
    direction = first.shapes["link2"][0, -1]
    return sim, (sim.tip - tip_eq) @ direction, f1


def test_undamped_vibration_conserves_energy(reference):
    # 100 periods of the first mode from the undeformed arm (all modes excited, the axial
    # ones at kHz included), default step (ω₁·dt = 0.11); relative to the vibration energy
    # E(0) − E(equilibrium). Measured: 3.3e-7 without payload, 7.2e-7 with 3 kg; at the
    # step of 0.4 % frequency error (ω₁·dt = 0.22): 4.7e-7 and 2.1e-6.
    dyn = dynamics_of(reference, 4)
    f1 = natural_modes(dyn, THETA_REF, count=1).frequencies[0]
    sim = run_simulation(dyn, THETA_REF, 100 / f1)
    energy = sim.energy()
    eq = dyn.equilibrium(THETA_REF)
    rest = dyn.energy(THETA_REF, eq.z.ravel(), np.zeros(2), np.zeros(eq.z.size))
    vibration_energy = energy[0] - rest
    assert vibration_energy > 0
    assert np.abs(energy - energy[0]).max() < 1e-6 * vibration_energy


def test_free_vibration_has_the_frequency_of_the_first_mode(reference):
    sim, y, f1 = vibration(reference, 3.0)
    up = crossings(sim.time, y)
    f = (len(up) - 1) / (up[-1] - up[0])
    assert f == pytest.approx(f1, rel=5e-3)
    # the midpoint rule's own shift at the default step is −0.1 %: measured −0.11 %
    assert f / f1 - 1 == pytest.approx(-1e-3, abs=3e-4)


def test_two_stages_ring_at_the_first_mode_with_8_times_longer_steps(reference):
    # the two-stage method at the default step (0.1 %): its shift is the Padé
    # approximant's, 1 − 2·atan2(x/2, 1 − x²/12)/x at x = ω₁·dt (computed here);
    # measured −0.10 %, 6.8 samples per period
    sim, y, f1 = vibration(reference, 3.0, stages=2)
    midpoint = run_simulation(dynamics_of(reference, 4), THETA_REF, 0.1, 3.0).dt
    assert sim.dt > 8 * midpoint
    x = 2 * math.pi * f1 * sim.dt
    shift = 2 * math.atan2(x / 2, 1 - x * x / 12) / x - 1
    up = crossings(sim.time, y)
    f = (len(up) - 1) / (up[-1] - up[0])
    assert f == pytest.approx(f1, rel=5e-3)
    assert f / f1 - 1 == pytest.approx(shift, abs=3e-4)


def test_two_stages_keep_the_energy_error_small(reference):
    # 100 periods from the undeformed arm at the default step: the higher modes, which
    # the steps do not resolve, get low numerical frequencies and exchange some energy
    # with the first mode (the midpoint rule: 7.2e-7). Measured 7.4e-6 with 3 kg.
    dyn = dynamics_of(reference, 4)
    f1 = natural_modes(dyn, THETA_REF, 3.0, count=1).frequencies[0]
    sim = run_simulation(dyn, THETA_REF, 100 / f1, 3.0, stages=2)
    energy = sim.energy()
    eq = dyn.equilibrium(THETA_REF, 3.0)
    rest = dyn.energy(THETA_REF, eq.z.ravel(), np.zeros(2), np.zeros(eq.z.size))
    assert np.abs(energy - energy[0]).max() < 1.5e-5 * (energy[0] - rest)


def test_two_stages_on_the_spatial_springs_conserve_the_energy_too():
    # the spatial arm's springs are nonlinear in z (spring_force at every stage): 30
    # periods from the undeformed arm; measured 6.7e-6 (the midpoint rule: 9.3e-7)
    spatial = dynamics_of(sf.load_reference_arm("spatial"), 4)
    f1 = natural_modes(spatial, THETA_REF, 3.0, count=1).frequencies[0]
    sim = run_simulation(spatial, THETA_REF, 30 / f1, 3.0, stages=2)
    energy = sim.energy()
    eq = spatial.equilibrium(THETA_REF, 3.0)
    rest = spatial.energy(THETA_REF, eq.z.ravel(), np.zeros(2), np.zeros(eq.z.size))
    assert np.abs(energy - energy[0]).max() < 1.5e-5 * (energy[0] - rest)


@pytest.mark.parametrize("damping", ["modal", "rayleigh"])
def test_damping_decays_the_first_mode_at_its_ratio(reference, damping):
    zeta = 0.02
    sim, y, f1 = vibration(reference, 3.0, damping_ratio=zeta, damping=damping, periods=10)
    peaks = [y[i] for i in range(1, len(y) - 1) if y[i - 1] < y[i] >= y[i + 1] and y[i] > 0]
    decrement = math.log(peaks[1] / peaks[-1]) / (len(peaks) - 2)
    assert decrement / math.sqrt(4 * math.pi**2 + decrement**2) == pytest.approx(zeta, rel=0.03)


def _mode_ratios(omega: np.ndarray, zeta: float, damping: str) -> np.ndarray:
    """ζ_i of each mode in closed form: ζ for modal damping; for Rayleigh damping
    D = α·M + β·K with ζ at the two lowest modes, ζ_i = α/(2ω_i) + β·ω_i/2, where
    α = 2ζ·ω1·ω2/(ω1 + ω2) and β = 2ζ/(ω1 + ω2)."""
    if damping == "modal":
        return np.full(omega.size, zeta)
    w1, w2 = omega[0], omega[1]
    alpha, beta = 2 * zeta * w1 * w2 / (w1 + w2), 2 * zeta / (w1 + w2)
    return alpha / (2 * omega) + beta * omega / 2


def _damped_start(reference, payload: float):
    """The reference arm at k = 4, its equilibrium at THETA_REF, M0, K0 there and the
    undamped ω (ascending, from scipy here) [rad/s]."""
    dyn = dynamics_of(reference, 4)
    eq = dyn.equilibrium(THETA_REF, payload)
    M0, K0, _, _ = start_modes(dyn, eq)
    omega = np.sqrt(scipy.linalg.eigvalsh(0.5 * (K0 + K0.T), M0))
    return dyn, eq, M0, K0, omega


@pytest.mark.parametrize("damping", ["modal", "rayleigh"])
def test_every_mode_has_the_damping_ratio_of_its_closed_form(reference, damping):
    # the eigenvalues of M·ẍ + D·ẋ + K·x = 0 (its first-order form, numpy) are the roots
    # of λ² + 2ζ_i·ω_i·λ + ω_i² for every one of the 24 modes, ζ_i of the closed form
    # (Rayleigh damps the kHz axial modes past ζ = 1: real pairs)
    zeta = 0.02
    dyn, eq, M0, K0, omega = _damped_start(reference, 3.0)
    _, _, Phi, w = start_modes(dyn, eq)
    D = damping_matrix(M0, K0, Phi, w, zeta, damping)
    d = omega.size
    A = np.block(
        [[np.zeros((d, d)), np.eye(d)], [-np.linalg.solve(M0, K0), -np.linalg.solve(M0, D)]]
    )
    lam = np.linalg.eigvals(A)
    ratios = _mode_ratios(omega, zeta, damping)
    root = omega * np.sqrt(ratios.astype(complex) ** 2 - 1)
    expected = np.concatenate([-ratios * omega + root, -ratios * omega - root])
    scale = np.concatenate([omega, omega])
    miss = [np.abs(lam - x).min() / s for x, s in zip(expected, scale)]
    assert max(miss) < 1e-9, f"mode {int(np.argmax(miss)) % d + 1}: {max(miss):.3g}"
    if damping == "rayleigh":
        assert ratios[1] == pytest.approx(zeta, rel=1e-12) and ratios[2] > 3 * zeta
    # the exported model carries the same D
    exported = reference.dynamics_model(
        segments=4, payload=3.0, damping_ratio=zeta, theta=THETA_REF, damping=damping
    )
    assert_close(exported.damping, D, atol=1e-12 * np.abs(D).max())


@pytest.mark.parametrize("damping", ["modal", "rayleigh"])
def test_each_simulated_mode_decays_at_its_closed_form_rate(reference, damping):
    # released undeformed under 3 kg, every mode rings; its modal coordinate
    # q_i = φ_iᵀ·M0·(z − z_eq) (mass-normalised φ_i, scipy here) is fitted by
    # e^(−σt)·(a·cos ωt + b·sin ωt) + c: σ_i = ζ_i·ω_i of the closed form. The step
    # resolves 3 modes (accurate_modes=3); the midpoint rule's own shift of the decay at
    # ω·dt grows with the mode: measured (Rayleigh) 2e-5, 3e-4, 3e-3 for modes 1 to 3.
    # Wrong damping of mode 2 (D = 2ζω1·M: ζ2 = ζ·ω1/ω2 = 0.003) misses by a factor 7.
    zeta, payload = 0.02, 3.0
    dyn, eq, M0, K0, omega = _damped_start(reference, payload)
    _, Phi = scipy.linalg.eigh(0.5 * (K0 + K0.T), M0)
    sim = run_simulation(
        dyn, THETA_REF, 0.06, payload, damping_ratio=zeta, damping=damping, accurate_modes=3
    )
    modal = (sim.z - dyn.state(eq)) @ M0 @ Phi
    sigma = _mode_ratios(omega, zeta, damping) * omega

    def ringing(t, s, a, b, w, c):
        return np.exp(-s * t) * (a * np.cos(w * t) + b * np.sin(w * t)) + c

    for i, rel in ((0, 1e-3), (1, 2e-3), (2, 1e-2)):
        q = modal[:, i]
        start = [zeta * omega[i], q[0], 0.0, omega[i], 0.0]
        fit, _ = scipy.optimize.curve_fit(ringing, sim.time, q, p0=start, maxfev=20000)
        assert np.abs(ringing(sim.time, *fit) - q).max() < 5e-3 * np.abs(q).max(), f"mode {i + 1}"
        assert fit[0] == pytest.approx(sigma[i], rel=rel), f"mode {i + 1}"


def test_the_equilibrium_start_stays_at_rest(reference):
    dyn = dynamics_of(reference, 4)
    sim = run_simulation(dyn, THETA_REF, 0.1, 3.0, start="equilibrium")
    eq = dyn.equilibrium(THETA_REF, 3.0)
    assert np.abs(sim.z - eq.z.ravel()).max() < 1e-9 * np.abs(eq.z).max()
    assert_close(sim.deflection[-1], dyn.segmented.deflection(THETA_REF, 3.0), atol=1e-15)


def test_outputs_follow_the_arm(reference):
    dyn = dynamics_of(reference, 4)
    sim = simulate(reference, THETA_REF, 0.05, payload=3.0, segments=4)
    N = len(sim.time)
    assert sim.time[0] == 0.0 and sim.time[-1] == pytest.approx(0.05)
    assert sim.theta.shape == (N, 2) and sim.z.shape == (N, 24) and sim.tip.shape == (N, 3)
    assert sim.deflection.shape == (N, 2, 3)
    assert_close(sim.theta, np.tile(THETA_REF, (N, 1)), atol=0)
    assert_close(sim.z[0], np.zeros(24), atol=0)
    # the tip is where exact FK of the original arm with the deflection rows puts it
    for a in (0, N // 2, N - 1):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", sf.LinearizationWarning)
            T = reference.forward_kinematics(sim.theta[a], sim.deflection[a])
        assert_close(sim.tip[a], T[:3, 3], atol=1e-12, what=f"tip at sample {a}")
    assert sim.dynamics is dyn


@pytest.mark.parametrize("stages", [1, 2])
def test_a_slow_move_reproduces_the_static_deflection(reference, stages):
    dyn = dynamics_of(reference, 4)
    move = quintic(3.0)
    sim = run_simulation(dyn, move, 4.0, 3.0, damping_ratio=0.1, start="equilibrium", stages=stages)
    assert_close(sim.theta[-1], END, atol=1e-15)
    static = dyn.segmented.deflection(END, 3.0)
    # measured: 6e-11 at the end (1 s after the move), 3e-4 in the middle of the move
    assert np.abs(sim.deflection[-1] - static).max() < 1e-8 * np.abs(static).max()
    mid = np.argmin(np.abs(sim.time - 1.5))
    moving = dyn.segmented.deflection(sim.theta[mid], 3.0)
    assert np.abs(sim.deflection[mid] - moving).max() < 2e-3 * np.abs(moving).max()
    assert_close(sim.theta[mid], move(sim.time[mid]), atol=1e-15)


def test_a_motion_with_its_derivatives_gives_the_same_run(reference):
    dyn = dynamics_of(reference, 4)
    w = 2 * math.pi * 2.0

    def plain(t):
        return THETA_REF + 0.1 * np.sin(w * t)

    def exact(t):
        return (
            plain(t),
            0.1 * w * np.cos(w * t) * np.ones(2),
            -0.1 * w * w * np.sin(w * t) * np.ones(2),
        )

    a = run_simulation(dyn, plain, 0.2, 1.0)
    b = run_simulation(dyn, exact, 0.2, 1.0)
    assert_close(a.theta_dot, b.theta_dot, atol=1e-6)
    assert_close(a.z, b.z, atol=1e-6 * np.abs(b.z).max())  # central differences: 2e-7


def test_a_step_that_does_not_converge_is_halved_with_a_warning(reference):
    dyn = dynamics_of(reference, 4)
    # 1 rad at 10 Hz (63 rad/s): the iteration matrix has no centrifugal or Coriolis terms
    violent = 2 * math.pi * 10.0

    with pytest.warns(DynamicsWarning) as record:
        sim = run_simulation(dyn, lambda t: THETA_REF + np.sin(violent * t), 0.3, 3.0, dt=0.005)
    assert len(record) == 1
    assert re.fullmatch(
        r"the implicit step did not converge at t=[0-9.e-]+ s with dt=0\.005 s: "
        r"halving it where needed",
        str(record[0].message),
    )
    assert record[0].filename == __file__  # the caller's line, however deep the halving
    assert sim.dt == pytest.approx(0.005)
    assert np.isfinite(sim.z).all()


@pytest.mark.parametrize(
    "options, message",
    [
        ({"duration": 0.0}, "duration must be a finite number > 0 [s], got 0.0"),
        ({"duration": -1}, "duration must be a finite number > 0 [s], got -1"),
        ({"duration": math.nan}, "duration must be a finite number > 0 [s], got nan"),
        ({"dt": 0.0}, "dt must be a finite number > 0 [s], got 0.0"),
        ({"dt": -1e-3}, "dt must be a finite number > 0 [s], got -0.001"),
        ({"damping_ratio": -0.1}, "damping_ratio must be a finite number >= 0 [-], got -0.1"),
        ({"damping_ratio": "x"}, "damping_ratio must be a finite number >= 0 [-], got 'x'"),
        ({"frequency_error": 0.5}, "frequency_error must be in (0, 0.1], got 0.5"),
        ({"tolerance": 0.1}, "tolerance must be in (0, 1e-3], got 0.1"),
        ({"accurate_modes": 0}, "accurate_modes must be an integer from 1 to 24, got 0"),
        ({"segments": 0}, "segments must be an integer >= 1, got 0"),
        ({"stages": 3}, "stages must be 1 or 2, got 3"),
        ({"stages": True}, "stages must be 1 or 2, got True"),
    ],
)
def test_bad_simulation_parameters_are_refused(reference, options, message):
    args = {"duration": 0.1, **options}
    duration = args.pop("duration")
    with raises_exactly(sf.ParameterError, message):
        simulate(reference, THETA_REF, duration, **{"segments": 4, **args})


def test_a_step_too_large_for_the_first_mode_is_refused(reference):
    dyn = dynamics_of(reference, 4)
    omega = 2 * math.pi * own_first_frequency(dyn, 3.0)
    default = run_simulation(dyn, THETA_REF, 0.01, 3.0).dt
    # the midpoint rule's frequency is (2/dt)·atan(ω·dt/2): 0.1 % low at ω·dt = x
    x = brentq(lambda x: 1 - 2 / x * math.atan(x / 2) - 1e-3, 0.01, 1.0, xtol=1e-15)
    with raises_exactly(
        sf.ParameterError,
        f"dt=0.02 s is too large: the first mode ({omega / (2 * math.pi):.6g} Hz) needs "
        f"dt <= {0.5 * math.pi / omega:.6g} s (4 steps per period; the default step is "
        f"{x / omega:.6g} s)",
    ):
        run_simulation(dyn, THETA_REF, 1.0, 3.0, dt=0.02)
    assert default == pytest.approx(0.01 / math.ceil(0.01 * omega / x), rel=1e-12)


@pytest.mark.parametrize(
    "options, error, message",
    [
        (
            {"start": "rest"},
            sf.InvalidOptionError,
            "start must be 'undeformed' or 'equilibrium', got 'rest'",
        ),
        (
            {"damping": "viscous"},
            sf.InvalidOptionError,
            "damping must be 'modal' or 'rayleigh', got 'viscous'",
        ),
    ],
)
def test_bad_simulation_options_are_refused(reference, options, error, message):
    with raises_exactly(error, message):
        simulate(reference, THETA_REF, 0.1, segments=4, **options)


def test_a_bad_prescribed_motion_is_refused(reference):
    with raises_exactly(
        sf.ShapeError,
        "theta(t) must return an array of shape (2,) [rad] (or a tuple (theta, theta_dot, "
        "theta_ddot) of them), got [0.1] at t=0.0 s",
    ):
        simulate(reference, lambda t: [0.1], 0.1, segments=4)
    with raises_exactly(sf.NonFiniteError, "theta(t) returned [0.1, nan] at t=0.05 s"):
        simulate(reference, lambda t: [0.1, 0.2 if t < 0.05 else math.nan], 0.1, segments=4)
    with raises_exactly(
        sf.ShapeError,
        "theta must have shape (2,) [rad], one per joint of ('joint1', 'joint2'), got shape (3,)",
    ):
        simulate(reference, [0.1, 0.2, 0.3], 0.1, segments=4)


def test_a_planar_simulation_refuses_loads_out_of_its_plane_when_they_come():
    from helpers import OUT, OUT_OF_PLANE, THETA, WORLD

    arm = sf.load_reference_arm()
    for payload, loads, message in OUT_OF_PLANE.values():
        with pytest.raises(sf.OutOfPlaneError) as info:
            arm.simulate(THETA, 0.01, payload, segments=2, loads=loads)
        assert str(info.value) == message

    def push(t: float) -> sf.Wrench:  # in the plane at first, then across it
        return sf.Wrench("tip", (0.0, 50.0 if t > 2e-3 else 0.0, -10.0))

    with pytest.raises(sf.OutOfPlaneError) as info:
        arm.simulate(THETA, 0.01, 1.0, segments=2, loads=push)
    assert str(info.value) == (
        f"{push(1.0)!r} {WORLD}: its force has -50 N along the normal, {OUT}"
    )
    sim = arm.simulate(THETA, 0.01, 1.0, segments=2, loads=lambda t: push(0.0))
    assert np.isfinite(sim.deflection).all()
