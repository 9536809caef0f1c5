"""The frames of the vibration animations: a mode oscillating, a simulated motion.

Both are sequences of (θ, z) of the segmented dynamic model
(:class:`~semiflex_pin.dynamics.SegmentedDynamics`): joint angles θ and the virtual
coordinates z of the links' segments as displayed. :class:`~.viewer.ArmViewer` draws
each frame as it draws a bent link: k boxes along the centreline of the segment frames at
(θ, z) (:func:`centreline`), the rest of the arm placed by the deflection rows of z
(``SegmentedBeams.rows``).

* :func:`mode_frames`: each chosen mode, one after another, as
  z(j) = z* + A·sin(2π·j/F)·φ (F frames per cycle): the equilibrium z* to scale, the mode
  vector φ (``Modes.vectors``, scaled so that its largest centreline displacement is 1)
  times the amplitude A [m]. At a quarter period (j = F/4) the frame is z* + A·φ, whose
  centreline is, to first order in A, ``Modes.centreline + A·Modes.shapes``.
* :func:`simulation_frames`: a :class:`~semiflex_pin.dynamics.Simulation` resampled at the
  display rate in slow motion, z scaled by the exaggeration factor f (the deflection rows
  and the centreline's departure from the straight link grow about f times).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..dynamics import Modes, SegmentedDynamics, Simulation
from ..exceptions import ParameterError
from ..validation import positive

__all__ = [
    "FRAMES_PER_CYCLE",
    "MODE_FRACTION",
    "SLOW_MOTION",
    "Frames",
    "centreline",
    "check_which",
    "mode_frames",
    "simulation_frames",
]

#: Default amplitude of a mode animation: its largest centreline displacement shown as this
#: fraction of the reach.
MODE_FRACTION = 0.1
#: Default frames per displayed cycle of a mode.
FRAMES_PER_CYCLE = 24
#: Default slow motion of a simulation: displayed seconds per simulated second.
SLOW_MOTION = 10.0


@dataclass(frozen=True)
class Frames:
    """What an animation shows, frame by frame.

    Attributes:
        theta: (N, n) joint angles shown [rad].
        z: (N, d) virtual coordinates of the segments shown [m, rad] (order of
            ``SegmentedBeams.z_v``), exaggerated.
        fps: Frames per second of the display.
        time: (N,) the time each frame shows [s]: the simulated time of a simulation, the
            phase over 2π of a mode (frame j of a cycle: j / F).
        mode: (N,) the mode number shown (1 = lowest) of a mode animation; zeros for a
            simulation.
        joint_deflection: (N, n) Δθ of the joints shown [rad, m] (the link side of a
            compliant joint at θ + Δθ; exaggerated as z), or None (rigid joints).
    """

    theta: NDArray[np.float64]
    z: NDArray[np.float64]
    fps: float
    time: NDArray[np.float64]
    mode: NDArray[np.int64]
    joint_deflection: NDArray[np.float64] | None = None


def _count(value: object, name: str, smallest: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < smallest:
        raise ParameterError(f"{name} must be an integer >= {smallest}, got {value!r}")
    return int(value)


def check_which(which: Sequence[int] | int | None, count: int) -> tuple[int, ...]:
    """Mode numbers (1 = lowest) to animate, each from 1 to ``count``; None: all.

    Raises:
        ParameterError: Not integers in range, or none.
    """
    if which is None:
        return tuple(range(1, count + 1))
    items = [which] if isinstance(which, (int, np.integer)) else list(which)
    if not items or not all(
        isinstance(w, (int, np.integer)) and not isinstance(w, bool) and 1 <= w <= count
        for w in items
    ):
        raise ParameterError(
            f"which must list mode numbers from 1 to {count} (1 = lowest), got {which!r}"
        )
    return tuple(int(w) for w in items)


def mode_frames(
    modes: Modes,
    which: Sequence[int] | int | None,
    amplitude: float,
    frames_per_cycle: int = FRAMES_PER_CYCLE,
    cycles: int = 2,
    period: float = 1.0,
) -> Frames:
    """Frames of modes oscillating about their equilibrium, one mode after another.

    Frame j of a cycle shows z* + A·sin(2π·j/F)·φ (and the joints' Δθ* + A·sin(2π·j/F)·φ_θ
    when they are on springs, θ the motor side held), F = ``frames_per_cycle``.

    Args:
        modes: The :class:`~semiflex_pin.dynamics.Modes`.
        which: Mode numbers (1 = lowest) in the order shown; None: all.
        amplitude: A, the largest centreline displacement shown [m] (for a mode scaled by
            its rotation, such as torsion: the largest rotation [rad]).
        frames_per_cycle: F, >= 4 and a multiple of 4 (so that a frame falls on the
            quarter period, the largest displacement).
        cycles: Cycles of each mode, >= 1.
        period: Displayed period of every mode [s] (the real frequencies are too fast
            to watch).

    Returns:
        The :class:`Frames`, ``len(which) · cycles · F`` of them.

    Raises:
        ParameterError: A bad mode number, amplitude, frame count, cycle count or period.
    """
    count = len(modes.frequencies)
    chosen = check_which(which, count)
    a = positive(amplitude, "amplitude", "m")
    F = _count(frames_per_cycle, "frames_per_cycle", 4)
    if F % 4:
        raise ParameterError(f"frames_per_cycle must be a multiple of 4, got {F}")
    C = _count(cycles, "cycles", 1)
    T = positive(period, "period", "s")
    eq = modes.equilibrium
    n = len(eq.theta)
    z0 = np.ravel(eq.z)
    joints = np.asarray(modes.joints, dtype=int)  # the joints on springs, in θ
    nj = joints.size
    rest = np.zeros(n) if eq.joint_deflection.size != n else eq.joint_deflection
    phase = np.tile(np.arange(F) / F, C)
    s = np.sin(2 * math.pi * phase)
    dthetas, zs, numbers = [], [], []
    for w in chosen:
        v = modes.vectors[:, w - 1]
        shape = np.zeros(n)
        shape[joints] = v[:nj]
        dthetas.append(rest + a * s[:, None] * shape)
        zs.append(z0 + a * s[:, None] * v[nj:])
        numbers.append(np.full(len(s), w))
    dtheta = np.concatenate(dthetas)
    return Frames(
        theta=np.tile(eq.theta, (len(dtheta), 1)),
        z=np.concatenate(zs),
        fps=F / T,
        time=np.tile(phase, len(chosen)),
        mode=np.concatenate(numbers).astype(np.int64),
        joint_deflection=dtheta if (nj or rest.any()) else None,
    )


def simulation_frames(
    simulation: Simulation, factor: float, slow_motion: float = SLOW_MOTION, fps: float = 25.0
) -> Frames:
    """Frames of a simulated motion in slow motion, the deflection exaggerated.

    The display shows simulated time t_j = j / (fps · slow_motion), j = 0, 1, … up to the
    duration (and its last sample), θ and z linearly interpolated between the simulation's
    samples, z multiplied by ``factor``.

    Args:
        simulation: The :class:`~semiflex_pin.dynamics.Simulation`.
        factor: Exaggeration f of the virtual coordinates (1: to scale), >= 0.
        slow_motion: Displayed seconds per simulated second, > 0.
        fps: Frames per displayed second, > 0.

    Raises:
        ParameterError: A bad factor, slow motion or rate.
    """
    f = float(factor)
    if not (math.isfinite(f) and f >= 0):
        raise ParameterError(f"factor must be a finite number >= 0, got {factor!r}")
    slow = positive(slow_motion, "slow_motion", "-")
    rate = positive(fps, "fps", "1/s")
    t = simulation.time
    step = 1.0 / (rate * slow)
    shown = np.arange(0.0, t[-1] - 0.5 * step, step) if t[-1] > step else np.zeros(1)
    shown = np.append(shown, t[-1])

    def resample(values: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.column_stack([np.interp(shown, t, col) for col in values.T])

    joints = simulation.joint_deflection
    return Frames(
        theta=resample(simulation.theta),
        z=f * resample(simulation.z),
        fps=rate,
        time=shown,
        mode=np.zeros(len(shown), dtype=np.int64),
        joint_deflection=f * resample(joints) if joints.size and joints.any() else None,
    )


def centreline(
    dynamics: SegmentedDynamics, theta: NDArray[np.float64], z: NDArray[np.float64]
) -> dict[str, NDArray[np.float64]]:
    """Each flexible link's segment frames at (θ, z), in the model's world frame.

    Args:
        dynamics: The segmented model.
        theta: Joint angles (n,) [rad].
        z: Virtual coordinates (d,) [m, rad].

    Returns:
        Link name → (k + 1, 4, 4): the link's start and the end of each segment (as
        ``SegmentedBeams.shape``, at any z instead of the equilibrium, and in the world).
    """
    seg = dynamics.segmented
    with seg.lock:  # the engine's placements are scratch state
        seg.engine.kinematics(seg.configuration(theta, z))
        return {
            link: np.array([oMf.homogeneous for oMf in seg.engine.frame_placements(frames)])
            for link, frames in zip(dynamics.arm.flexible_links, seg.segment_frames)
        }
