"""Residual vibration after a point-to-point move, and its reduction by input shaping.

A quintic move θ(t) of the actuated joints (rest to rest) leaves the flexible links ringing
at their first mode. :func:`residual_vibration` simulates the move (joints following θ(t),
:func:`~.simulation.run_simulation`) and the same move convolved with a zero-vibration
input shaper built from :func:`~.modal.modes` (:func:`zv_shaper`, :func:`zvd_shaper`), and
measures the tip's residual vibration about its static position at the goal, with the tip
from the exact kinematics and from the linearised ones (eq 19, the paper's theme).

**Shapers.** A ZV shaper is two impulses, 1/(1 + K) at 0 and K/(1 + K) at half a damped
period T_d/2 = 1/(2·f_d), K = exp(−ζπ/√(1 − ζ²)), f_d = f·√(1 − ζ²): an oscillator of
frequency f and damping ζ driven by it has no vibration after the second impulse. ZVD
(1, 2K, K²)/(1 + K)² at 0, T_d/2, T_d also has a zero derivative of the residual with
respect to the frequency (robust to a frequency error), for one more half period. The
shaped move is the sum of the impulses' copies of the quintic: it still goes rest to rest
from the start to the goal, T_d/2 (ZV) or T_d (ZVD) later.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ..exceptions import InvalidOptionError, LinearizationWarning, ParameterError
from ..kinematics.batch import forward_kinematics_batch
from ..validation import positive
from .modal import natural_modes
from .model import SegmentedDynamics, dynamics_of
from .simulation import Simulation, run_simulation

__all__ = [
    "Residual",
    "ResidualStudy",
    "Shaper",
    "quintic",
    "residual_vibration",
    "shaped",
    "zv_shaper",
    "zvd_shaper",
]

#: The reference move of issue 12: from (20°, 30°) to (50°, −20°) [rad].
START = (math.radians(20.0), math.radians(30.0))
GOAL = (math.radians(50.0), math.radians(-20.0))

#: Samples per period of the first mode at the goal for the study's time step.
SAMPLES_PER_PERIOD = 40

#: Configurations along the move for the mean first-mode frequency.
PATH_POINTS = 9

Motion = Callable[[float], tuple[np.ndarray, np.ndarray, np.ndarray]]


@dataclass(frozen=True)
class Shaper:
    """An input shaper: impulses at ``times`` [s] of ``amplitudes`` (summing to 1).

    Attributes:
        name: ``"ZV"`` or ``"ZVD"``.
        times: (p,) impulse times, from 0 [s].
        amplitudes: (p,) impulse amplitudes [-].
        frequency: The undamped frequency it is built for [Hz].
        damping_ratio: The damping ratio it is built for [-].
    """

    name: str
    times: np.ndarray
    amplitudes: np.ndarray
    frequency: float
    damping_ratio: float

    @property
    def duration(self) -> float:
        """Time from the first to the last impulse [s]: how much longer the move lasts."""
        return float(self.times[-1])


def _shaper(name: str, order: int, frequency: float, damping_ratio: float) -> Shaper:
    """The ZV (order 1) or ZVD (order 2) shaper: binomial(n, i)·Kⁱ/(1 + K)ⁿ at i·T_d/2."""
    f = positive(frequency, "frequency", "Hz")
    try:
        zeta = float(damping_ratio)
    except (TypeError, ValueError):
        zeta = math.nan
    if not (0.0 <= zeta < 1.0):
        raise ParameterError(f"damping_ratio must be in [0, 1) [-], got {damping_ratio!r}")
    root = math.sqrt(1.0 - zeta * zeta)
    K = math.exp(-zeta * math.pi / root)
    i = np.arange(order + 1)
    amplitudes = np.array([math.comb(order, j) for j in i]) * K**i / (1.0 + K) ** order
    return Shaper(name, i * (0.5 / (f * root)), amplitudes, f, zeta)


def zv_shaper(frequency: float, damping_ratio: float = 0.0) -> Shaper:
    """The two-impulse zero-vibration shaper of a mode (see the module docstring).

    Args:
        frequency: Undamped natural frequency f [Hz], > 0.
        damping_ratio: ζ in [0, 1).

    Raises:
        ParameterError: A frequency <= 0 or a ratio outside [0, 1).
    """
    return _shaper("ZV", 1, frequency, damping_ratio)


def zvd_shaper(frequency: float, damping_ratio: float = 0.0) -> Shaper:
    """The three-impulse zero-vibration-derivative shaper of a mode (module docstring).

    Args:
        frequency: Undamped natural frequency f [Hz], > 0.
        damping_ratio: ζ in [0, 1).

    Raises:
        ParameterError: A frequency <= 0 or a ratio outside [0, 1).
    """
    return _shaper("ZVD", 2, frequency, damping_ratio)


#: The shaper builders of :func:`residual_vibration` by name.
SHAPER_BUILDERS: dict[str, Callable[[float, float], Shaper]] = {
    "ZV": zv_shaper,
    "ZVD": zvd_shaper,
}

#: The shapers of :func:`residual_vibration` by name.
SHAPERS = tuple(SHAPER_BUILDERS)


def quintic(start: ArrayLike, goal: ArrayLike, duration: float) -> Motion:
    """The rest-to-rest quintic move t ↦ (θ, θ̇, θ̈) from ``start`` to ``goal``.

    θ(t) = θ₀ + (θ₁ − θ₀)·(10s³ − 15s⁴ + 6s⁵), s = t/T clamped to [0, 1] (held before
    and after), with its exact derivatives.

    Args:
        start: θ₀ [rad].
        goal: θ₁ [rad].
        duration: T [s], > 0.
    """
    T = positive(duration, "duration", "s")
    a = np.asarray(start, dtype=float).copy()
    delta = np.asarray(goal, dtype=float) - a

    def move(t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        s = min(max(t / T, 0.0), 1.0)
        if s in (0.0, 1.0):
            zero = np.zeros_like(a)
            return a + s * delta, zero, zero.copy()
        s2 = s * s
        return (
            a + delta * (s2 * s * (10.0 - 15.0 * s + 6.0 * s2)),
            delta * (30.0 * s2 * (1.0 - s) ** 2 / T),
            delta * (60.0 * s * (1.0 - s) * (1.0 - 2.0 * s) / (T * T)),
        )

    return move


def shaped(move: Motion, shaper: Shaper) -> Motion:
    """The move convolved with the shaper: Σ_i A_i·move(t − t_i) (and its derivatives)."""
    pairs = list(zip(shaper.times.tolist(), shaper.amplitudes.tolist()))
    n = len(move(0.0)[0])

    def motion(t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        total = np.zeros((3, n))
        for ti, w in pairs:
            total += w * np.array(move(t - ti))
        return total[0], total[1], total[2]

    return motion


@dataclass(frozen=True)
class Residual:
    """One simulated move and the tip's residual vibration after it.

    Attributes:
        name: ``"unshaped"``, ``"ZV"`` or ``"ZVD"``.
        move_time: When the move ends [s] (the quintic's duration plus the shaper's).
        simulation: The run, from rest at the start's static equilibrium.
        tip_linearized: (N, 3) the tip in O0 from the linearised kinematics (eq 19) of the
            run's deflection rows [m] (``simulation.tip`` is the exact one).
        static_exact: (3,) the tip at the goal's static equilibrium, exact kinematics [m].
        static_linearized: (3,) the same, linearised kinematics [m].
        amplitude_exact: Largest |tip − static| over the first period after the move
            (first mode at the goal), exact kinematics [m].
        amplitude_linearized: The same with the linearised kinematics [m].
        final_amplitude: Largest |tip − static| over the last period of the run, exact [m].
        decay_ratio: Damping ratio measured from the decay of the amplitude between the
            first and the last period after the move, ln(a₀/a₁)/(ω·Δt) with ω the first
            mode's at the goal [-] (NaN for a zero amplitude); meaningful while the first
            mode dominates the residual.
    """

    name: str
    move_time: float
    simulation: Simulation
    tip_linearized: np.ndarray
    static_exact: np.ndarray
    static_linearized: np.ndarray
    amplitude_exact: float
    amplitude_linearized: float
    final_amplitude: float
    decay_ratio: float

    def residual(self, linearized: bool = False) -> np.ndarray:
        """(N,) |tip − static| per sample [m], exact or linearised kinematics."""
        if linearized:
            return np.linalg.norm(self.tip_linearized - self.static_linearized, axis=1)
        return np.linalg.norm(self.simulation.tip - self.static_exact, axis=1)


@dataclass(frozen=True)
class ResidualStudy:
    """The residual vibration of a move, unshaped and input-shaped.

    Attributes:
        start: (n,) start joint angles [rad].
        goal: (n,) goal joint angles [rad].
        duration: The quintic's duration [s].
        payload: Mass at the tip frame [kg].
        damping_ratio: Modal damping ratio of the simulation and the shapers [-].
        segments: Segments per flexible link.
        frequencies: First-mode frequency [Hz] at ``"start"``, ``"goal"`` and its
            ``"mean"`` over :data:`PATH_POINTS` configurations along the move.
        shaper_frequency: The frequency the shapers are built for [Hz].
        moves: Name → :class:`Residual` (``"unshaped"`` first, then the shapers).
    """

    start: np.ndarray
    goal: np.ndarray
    duration: float
    payload: float
    damping_ratio: float
    segments: int
    frequencies: dict[str, float]
    shaper_frequency: float
    moves: dict[str, Residual]

    def table(self) -> str:
        """The results as a text table (amplitudes in µm, times in s)."""
        f = self.frequencies
        lines = [
            f"first mode: {f['start']:.2f} Hz at the start, {f['goal']:.2f} Hz at the goal, "
            f"{f['mean']:.2f} Hz mean over the move; shapers at {self.shaper_frequency:.2f} Hz, "
            f"damping ratio {self.damping_ratio:g}",
            f"{'move':<9} {'ends [s]':>8} {'exact [um]':>11} {'linearised [um]':>16} "
            f"{'difference [um]':>16} {'reduction':>9} {'final [um]':>10}",
        ]
        ref = self.moves["unshaped"].amplitude_exact
        for name, r in self.moves.items():
            diff = (r.amplitude_linearized - r.amplitude_exact) * 1e6
            lines.append(
                f"{name:<9} {r.move_time:>8.3f} {r.amplitude_exact * 1e6:>11.2f} "
                f"{r.amplitude_linearized * 1e6:>16.2f} {diff:>16.2e} "
                f"{ref / r.amplitude_exact:>8.1f}x {r.final_amplitude * 1e6:>10.2f}"
            )
        return "\n".join(lines)


def residual_vibration(
    arm_or_beam: object,
    start: ArrayLike = START,
    goal: ArrayLike = GOAL,
    duration: float = 0.5,
    payload: float = 3.0,
    damping_ratio: float = 0.0,
    shapers: tuple[str, ...] = SHAPERS,
    segments: int = 4,
    settle: float = 1.0,
    frequency: str = "goal",
    dt: float | None = None,
) -> ResidualStudy:
    """Residual vibration of the tip after a quintic move, unshaped and input-shaped.

    Each move starts at rest in the static equilibrium at ``start`` and is simulated
    (joints following θ(t), modal damping ``damping_ratio``, two-stage Gauss–Legendre at
    ``dt``) until ``settle`` seconds after it ends. The shapers are built for the first
    mode at the goal (``frequency="goal"``: where the arm rings after the move) or its
    mean along the move (``"mean"``), with the same damping ratio.

    Args:
        arm_or_beam: A FlexibleArm with a BeamModel attached, or the BeamModel.
        start: Start joint angles [rad]; default (20°, 30°).
        goal: Goal joint angles [rad]; default (50°, −20°).
        duration: The quintic's duration [s], > 0.
        payload: Mass at the tip frame [kg], >= 0.
        damping_ratio: Modal damping ratio ζ in [0, 1).
        shapers: Names of the shaped moves, from ``("ZV", "ZVD")``.
        segments: Segments per flexible link.
        settle: Time simulated after each move's end [s], at least two periods of the
            first mode at the goal.
        frequency: ``"goal"`` or ``"mean"``.
        dt: Time step [s]; None: :data:`SAMPLES_PER_PERIOD` per period of the first mode
            at the goal (a fine trace; the step accuracy alone needs is much longer).

    Returns:
        The :class:`ResidualStudy`.

    Raises:
        InvalidOptionError: An unknown shaper or ``frequency``.
        ParameterError: A bad duration, payload, damping ratio, settle time or step.
    """
    duration = positive(duration, "duration", "s")
    for name in shapers:
        if name not in SHAPERS:
            raise InvalidOptionError(f"shapers must be from {list(SHAPERS)}, got {name!r}")
    if frequency not in ("goal", "mean"):
        raise InvalidOptionError(f"frequency must be 'goal' or 'mean', got {frequency!r}")
    settle = positive(settle, "settle", "s")
    user_step = None if dt is None else positive(dt, "dt", "s")
    dyn = dynamics_of(arm_or_beam, segments)
    arm = dyn.arm
    a, b = arm.check_theta(start), arm.check_theta(goal)
    path = quintic(a, b, duration)
    freqs = _path_frequencies(dyn, path, duration, payload)
    f_shaper = freqs[frequency]
    made = [SHAPER_BUILDERS[name](f_shaper, damping_ratio) for name in shapers]
    period = 1.0 / freqs["goal"]
    if settle < 2 * period:
        raise ParameterError(
            f"settle must be at least two periods of the first mode ({2 * period:.6g} s), "
            f"got {settle!r}"
        )
    study = _MoveStudy(
        dyn=dyn,
        payload=payload,
        damping_ratio=damping_ratio,
        settle=settle,
        step=period / SAMPLES_PER_PERIOD if user_step is None else user_step,
        statics=_static_tips(dyn, b, payload),
        period=period,
        omega=2 * math.pi * freqs["goal"],
    )
    moves = {}
    for name, motion, extra in [("unshaped", path, 0.0)] + [
        (sh.name, shaped(path, sh), sh.duration) for sh in made
    ]:
        moves[name] = study.run(name, motion, duration + extra)
    return ResidualStudy(
        start=a,
        goal=b,
        duration=duration,
        payload=float(payload),
        damping_ratio=float(damping_ratio),
        segments=dyn.segmented.segments,
        frequencies=freqs,
        shaper_frequency=f_shaper,
        moves=moves,
    )


def _path_frequencies(
    dyn: SegmentedDynamics, path: Motion, duration: float, payload: float
) -> dict[str, float]:
    """The first mode's frequency [Hz] at the start, the goal and its mean along the path."""
    fractions = np.linspace(0.0, 1.0, PATH_POINTS)
    f_path = [
        natural_modes(dyn, path(s * duration)[0], payload, count=1).frequencies[0]
        for s in fractions
    ]
    return {"start": float(f_path[0]), "goal": float(f_path[-1]), "mean": float(np.mean(f_path))}


def _static_tips(dyn: SegmentedDynamics, goal: np.ndarray, payload: float) -> list[np.ndarray]:
    """The tip's static position at the goal [m]: exact, then linearised kinematics."""
    static_rows = dyn.segmented.deflection(goal, payload)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LinearizationWarning)
        return [
            forward_kinematics_batch(dyn.arm, goal[None], static_rows[None], linearized=lin)[
                0, :3, 3
            ]
            for lin in (False, True)
        ]


@dataclass(frozen=True)
class _MoveStudy:
    """What every move of :func:`residual_vibration` is simulated and measured with.

    Attributes:
        dyn: The model.
        payload: Mass at the tip frame [kg].
        damping_ratio: Modal damping ratio [-].
        settle: Time simulated after the move's end [s].
        step: The time step asked for [s] (rounded to split the run into equal steps).
        statics: The tip's static position at the goal, exact and linearised [m].
        period: The first mode's period at the goal [s].
        omega: Its angular frequency [rad/s].
    """

    dyn: SegmentedDynamics
    payload: float
    damping_ratio: float
    settle: float
    step: float
    statics: list[np.ndarray]
    period: float
    omega: float

    def run(self, name: str, motion: Motion, end: float) -> Residual:
        """Simulate one move ending at ``end`` [s] and measure its residual vibration."""
        total = end + self.settle
        sim = run_simulation(
            self.dyn,
            motion,
            total,
            self.payload,
            self.damping_ratio,
            start="equilibrium",
            dt=total / math.ceil(total / self.step - 1e-9),
            stages=2,
        )
        statics, period = self.statics, self.period
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", LinearizationWarning)
            lin = forward_kinematics_batch(self.dyn.arm, sim.theta, sim.deflection, linearized=True)
        tip_lin = lin[:, :3, 3]
        exact = np.linalg.norm(sim.tip - statics[0], axis=1)
        linear = np.linalg.norm(tip_lin - statics[1], axis=1)
        after = sim.time >= end - 1e-12
        first = after & (sim.time <= end + period)
        last = sim.time >= sim.time[-1] - period
        a0, a1 = float(exact[first].max()), float(exact[last].max())
        span = float(sim.time[last].mean() - sim.time[first].mean())
        return Residual(
            name=name,
            move_time=end,
            simulation=sim,
            tip_linearized=tip_lin,
            static_exact=statics[0],
            static_linearized=statics[1],
            amplitude_exact=a0,
            amplitude_linearized=float(linear[first].max()),
            final_amplitude=a1,
            decay_ratio=math.log(a0 / a1) / (self.omega * span) if a0 > 0 < a1 else math.nan,
        )
