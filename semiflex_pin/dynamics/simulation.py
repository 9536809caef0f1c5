"""Time simulation of the segmented arm, joints held or following a prescribed motion.

:func:`run_simulation` sets a run up (the step from the accuracy of the lowest modes, the
damping, the start) and integrates it with :class:`~.integrator.Collocation`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, cast

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike

from ..core import Payload, Wrench
from ..deflection.nonlinear import Equilibrium, SegmentLoad
from ..exceptions import InvalidOptionError, NonFiniteError, ParameterError, ShapeError
from ..memory import array_bytes, check_memory
from ..threads import locked
from ..validation import non_negative, positive
from .integrator import STAGES, Collocation, Motion, collocation_step
from .model import SegmentedDynamics, dynamics_of

__all__ = [
    "Simulation",
    "damping_matrix",
    "loads_of",
    "motion_of",
    "run_simulation",
    "simulate",
    "simulation_bytes",
    "start_modes",
]

#: Default relative error of the first mode's frequency that sets the default time step
#: (:func:`~.integrator.frequency_error`).
FREQUENCY_ERROR = 1e-3

#: Largest ω₁·dt accepted for a step given by the caller: beyond it the first mode has
#: fewer than 4 steps per period.
MAX_OMEGA_DT = 0.5 * math.pi

#: Relative tolerance of the implicit solve on the velocity (:class:`~.integrator.Collocation`).
TOLERANCE = 1e-8

#: Time step [s] of the central differences that give θ̇ and θ̈ of a prescribed motion.
DIFF_STEP = 2.0**-13


@dataclass(frozen=True)
class Simulation:
    """A simulated motion.

    Attributes:
        time: (N,) sample times [s], 0 to the duration, one per step.
        theta: (N, n) joint angles [rad].
        z: (N, d) virtual-joint coordinates of the segments [m, rad] (order of
            :attr:`SegmentedBeams.z_v`).
        z_dot: (N, d) their velocities [m/s, rad/s].
        theta_dot: (N, n) joint velocities [rad/s] (the motor side of compliant joints).
        tip: (N, 3) tip position in O0 [m].
        dt: Time step [s].
        iterations: Residual evaluations (RNEA calls) of the whole run.
        dynamics: The model that produced it.
        payload: Mass of the payload at the tip frame [kg].
        joint_deflection: (N, n) Δθ of the joints [rad, m]: the link side of a compliant
            joint is at θ + Δθ (zeros where rigid).
        joint_deflection_dot: (N, n) its rate [rad/s, m/s].
        payload_body: The payload as given: a mass [kg] or a :class:`~semiflex_pin.Payload`.
    """

    time: np.ndarray
    theta: np.ndarray
    z: np.ndarray
    z_dot: np.ndarray
    theta_dot: np.ndarray
    tip: np.ndarray
    dt: float
    iterations: int
    dynamics: SegmentedDynamics = field(repr=False)
    payload: float = 0.0
    joint_deflection: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    joint_deflection_dot: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    payload_body: float | Payload = 0.0

    @cached_property
    def deflection(self) -> np.ndarray:
        """(N, m, rows) deflection rows of the original arm per sample [m, rad].

        The rows of :meth:`SegmentedBeams.rows` (the exact transform from O_i^I to the
        deformed link end), computed on first access.

        Raises:
            MemoryBudgetError: Rows beyond the memory budget (:mod:`semiflex_pin.memory`).
        """
        seg = self.dynamics.segmented
        rows = seg.rows(self.z[0])
        check_memory(
            array_bytes((len(self.z), *rows.shape)),
            f"Simulation.deflection: the deflection rows of {len(self.z)} samples",
            "the rows of a slice of the samples (dynamics.segmented.rows(z) per sample)",
        )
        return np.array([rows, *(seg.rows(z) for z in self.z[1:])])

    def energy(self) -> np.ndarray:
        """(N,) mechanical energy per sample [J]: kinetic, gravity and springs.

        The springs include the compliant joints'; the work of external wrenches is not in
        it. Conserved when the joints are held and there is no damping and no wrench.
        """
        dyn = self.dynamics
        dyn.set_load(self.payload_body)
        c = dyn.compliant
        joints = self.joint_deflection[:, c] if c.size else np.zeros((len(self.z), 0))
        rates = self.joint_deflection_dot[:, c] if c.size else joints
        x = np.hstack([joints, self.z])
        xd = np.hstack([rates, self.z_dot])
        return np.array(
            [
                dyn.energy(theta, xa, theta_dot, xda)
                for theta, xa, theta_dot, xda in zip(self.theta, x, self.theta_dot, xd)
            ]
        )


@locked
def run_simulation(
    dyn: SegmentedDynamics,
    theta: ArrayLike | Callable[[float], object],
    duration: float,
    payload: object = 0.0,
    damping_ratio: float = 0.0,
    start: str = "undeformed",
    dt: float | None = None,
    damping: str = "modal",
    frequency_error: float = FREQUENCY_ERROR,
    accurate_modes: int = 1,
    tolerance: float = TOLERANCE,
    stages: int = 1,
    loads: object = (),
) -> Simulation:
    """Motion of the segments with the joints held at θ or following θ(t).

    **Equations.** With the actuated coordinates prescribed (held: θ̇ = θ̈ = 0), the
    virtual coordinates z obey
    M_zz·z̈ + h_z(q, q̇) + M_zθ·θ̈ + ∂U/∂z + D·ż = J_zᵀ·w, the first three terms being the
    z rows of Pinocchio's RNEA at (q, q̇, q̈) (inertia, Coriolis, centrifugal and
    gravity; the payload body's mass and inertia included), U the springs' energy
    (:meth:`SegmentedDynamics.springs`), D the damping, w the external wrenches (their
    frames' Jacobians J, Pinocchio's ``fext``). The compliant joints of the beam model
    (``BeamModel(joint_stiffness=...)``) are coordinates too: θ(t) is their motor side,
    their link side θ + Δθ, and the spring k·Δθ acts between them (the same equation on
    Δθ's rows).

    **Wrenches.** ``loads`` is a :class:`~semiflex_pin.Wrench` or a sequence of them
    (constant: a dead load when ``expressed="world"``, a follower load when ``"local"``),
    or a function t ↦ a Wrench or a sequence of Wrenches [s → N, N·m] (a time-varying
    load, such as a cutting force or an impact), or a sequence mixing both. A function is
    called at every stage time of every step (and at t = 0 for the start).

    **Integrator.** Gauss–Legendre collocation (:class:`~.integrator.Collocation`):
    ``stages=1``, the default, is the implicit midpoint rule; ``stages=2`` the
    fourth-order method. Both are A-stable (the stiff axial and high bending modes, kHz
    here, need no small step: the step is set by the modes that must be accurate;
    explicit or semi-implicit schemes would need a step below 2/ω_max, 1e-5 s for the
    axial modes of the reference arm at k = 4), without numerical damping, and conserve
    a linear undamped system's energy exactly. Two stages take steps 8× longer for 0.1 %
    on the first mode (frequency error (ω·dt)⁴/720 instead of (ω·dt)²/12) for twice the
    RNEA calls per iteration: 3–4× faster. The midpoint rule stays the default for its
    energy behaviour on the nonlinear arm: it puts the modes its step does not resolve
    near the Nyquist frequency (R(ix) → −1), while two stages fold them to low numerical
    frequencies (R(ix) → +1) where they exchange energy with the first mode through the
    nonlinear terms: on the reference arm at k = 4 with 3 kg and ω₁·dt = 0.93, the second
    and third modes (172 and 671 Hz, ω·dt = 6.4 and 25) run at 49 and 13 Hz, near twice
    and half the first mode's 25 Hz. Over 100
    periods of the first mode from the undeformed arm the energy error is 7e-7 of the
    vibration energy with the midpoint rule, 7e-6 with two stages; started in the first
    mode alone, 1.5e-6 and 1.5e-7. Each step is solved by a simplified Newton iteration
    with a fixed iteration matrix, about one iteration per step when the joints are
    held; where it does not converge even with a fresh matrix, the step is halved there
    (a :class:`~semiflex_pin.exceptions.DynamicsWarning`).

    **Step.** By default the largest step that keeps the method's frequency error
    (:func:`~.integrator.frequency_error`, 1 − arg R(iω·dt)/(ω·dt)) below
    ``frequency_error`` for the ``accurate_modes`` lowest modes at the start (the
    highest retained frequency sets it); the duration is then split into equal steps,
    one sample per step (give a smaller ``dt`` for a finer trace).

    **Damping.** ``damping="modal"``: every mode of the start configuration gets the
    ratio ζ, D = M·Φ·diag(2ζω)·Φᵀ·M (Φ mass-normalised); ``"rayleigh"``:
    D = α·M + β·K_t with ratio ζ at the two lowest modes. D is built once, at the start.

    Args:
        dyn: The model.
        theta: Joint angles (n,) [rad] held fixed, or a function t ↦ θ(t) [s → rad]
            (it may return (θ, θ̇, θ̈) with the derivatives [rad/s, rad/s²]; otherwise
            they are central differences with step :data:`DIFF_STEP`, so θ is also
            called slightly outside [0, duration]).
        duration: Simulated time [s], > 0.
        payload: Mass at the tip frame [kg], >= 0, or a :class:`~semiflex_pin.Payload`.
        damping_ratio: ζ >= 0 (0: undamped).
        start: ``"undeformed"`` (z = 0, at rest: released under its weight) or
            ``"equilibrium"`` (the static equilibrium at θ(0), at rest).
        dt: Time step [s], None for the default; at most π/(2·ω₁).
        damping: ``"modal"`` or ``"rayleigh"``.
        frequency_error: Relative frequency error of the default step, in (0, 0.1].
        accurate_modes: Number of lowest modes the default step resolves, >= 1.
        tolerance: Relative tolerance of the implicit solve, in (0, 1e-3].
        stages: Gauss–Legendre stages: 1 (the midpoint rule) or 2 (fourth order).
        loads: External wrenches: Wrenches, functions t ↦ Wrench(es), or a sequence of
            both (see **Wrenches**).

    Returns:
        The :class:`Simulation`, one sample per step, from t = 0 to ``duration``.

    Raises:
        ParameterError: A non-positive duration or step, a step too large
            (ω₁·dt > π/2), a negative damping ratio, bad options.
        InvalidOptionError: ``start`` or ``damping`` not one of their values, a compliant
            continuous joint (not simulated).
        ShapeError, NonFiniteError: A bad θ (or θ(t) at some t).
        UnknownNameError: A wrench at a frame the arm does not have.
        MemoryBudgetError: Samples that would exceed the memory budget
            (:mod:`semiflex_pin.memory`), refused before they are allocated.
        ConvergenceError: No static equilibrium at θ(0), or a step that does not
            converge even after :data:`~.integrator.MAX_HALVINGS` halvings.
    """
    duration = positive(duration, "duration", "s")
    zeta = non_negative(damping_ratio, "damping_ratio", "-")
    e, tol = _check_options(start, damping, frequency_error, tolerance, stages, dyn)
    motion, held = motion_of(dyn, theta)
    theta0, theta_dot0, _ = motion(0.0)
    wrenches_at, constant = loads_of(loads)
    eq = dyn.equilibrium(theta0, payload, () if wrenches_at is None else wrenches_at(0.0))
    loads_at = _loads_at(dyn, eq, wrenches_at, constant)
    d = dyn.x_v.size
    if (
        isinstance(accurate_modes, (bool, np.bool_))
        or not isinstance(accurate_modes, (int, np.integer))
        or not 1 <= accurate_modes <= d
    ):
        raise ParameterError(
            f"accurate_modes must be an integer from 1 to {d}, got {accurate_modes!r}"
        )
    M0, K0, Phi, omega = start_modes(dyn, eq)
    steps, step = _steps(
        duration, dt, collocation_step(e, stages) / omega[accurate_modes - 1], omega[0]
    )
    check_memory(
        simulation_bytes(steps, d, len(theta0)),
        f"simulate: keeping all {steps + 1} samples of {d} coordinates (a duration of "
        f"{duration:g} s in steps of {step:.3g} s)",
        "a shorter duration, or a larger dt (fewer, longer steps)",
    )
    D = damping_matrix(M0, K0, Phi, omega, zeta, damping)
    x0 = np.zeros(d) if start == "undeformed" else dyn.state(eq)
    run = Collocation(dyn, motion, held, step, D, tol, omega[0], M0, K0, stages, loads_at, constant)
    X, V, evaluations = run.integrate(x0, np.zeros(d), steps)
    time = np.linspace(0.0, duration, steps + 1)
    thetas, theta_dots = _joint_traces(motion, run.held, time, theta0, theta_dot0)
    nc = dyn.compliant.size
    joints = np.zeros_like(thetas)
    joint_rates = np.zeros_like(thetas)
    joints[:, dyn.compliant] = X[:, :nc]
    joint_rates[:, dyn.compliant] = V[:, :nc]
    return Simulation(
        time=time,
        theta=thetas,
        z=X[:, nc:],
        z_dot=V[:, nc:],
        theta_dot=theta_dots,
        tip=_tip_trace(dyn, thetas, X, run.held and not nc),
        dt=step,
        iterations=evaluations,
        dynamics=dyn,
        payload=eq.payload,
        joint_deflection=joints,
        joint_deflection_dot=joint_rates,
        payload_body=eq.payload_body,
    )


def _check_options(
    start: str,
    damping: str,
    frequency_error: float,
    tolerance: float,
    stages: int,
    dyn: SegmentedDynamics,
) -> tuple[float, float]:
    """Check :func:`run_simulation`'s options; return (frequency_error, tolerance) as floats."""
    if start not in ("undeformed", "equilibrium"):
        raise InvalidOptionError(f"start must be 'undeformed' or 'equilibrium', got {start!r}")
    if damping not in ("modal", "rayleigh"):
        raise InvalidOptionError(f"damping must be 'modal' or 'rayleigh', got {damping!r}")
    e = positive(frequency_error, "frequency_error", "-")
    if e > 0.1:
        raise ParameterError(f"frequency_error must be in (0, 0.1], got {frequency_error!r}")
    tol = positive(tolerance, "tolerance", "-")
    if tol > 1e-3:
        raise ParameterError(f"tolerance must be in (0, 1e-3], got {tolerance!r}")
    if isinstance(stages, (bool, np.bool_)) or stages not in STAGES:
        raise ParameterError(f"stages must be 1 or 2, got {stages!r}")
    if dyn.continuous_compliant:
        raise InvalidOptionError(
            f"simulate does not take compliant continuous joints "
            f"({', '.join(map(repr, dyn.continuous_compliant))}): give them no joint_stiffness"
        )
    return e, tol


def _loads_at(
    dyn: SegmentedDynamics,
    eq: Equilibrium,
    wrenches_at: Callable[[float], tuple[Wrench, ...]] | None,
    constant: bool,
) -> Callable[[float], tuple[SegmentLoad, ...]] | None:
    """The segment loads at time t (None: no wrench); constant ones bound once, at the start."""
    if wrenches_at is None:
        return None
    if constant:
        bound = eq.loads

        def loads_at(t: float) -> tuple[SegmentLoad, ...]:
            return bound

        return loads_at

    def varying(t: float) -> tuple[SegmentLoad, ...]:
        return dyn.bind(wrenches_at(t))

    return varying


def _steps(duration: float, dt: float | None, largest: float, omega1: float) -> tuple[int, float]:
    """The number of steps and the step [s] that splits ``duration`` into equal steps.

    Args:
        duration: Simulated time [s].
        dt: The step asked for [s], None: ``largest``.
        largest: The default step [s] (:func:`~.integrator.collocation_step`).
        omega1: The first mode's angular frequency [rad/s].

    Raises:
        ParameterError: A step <= 0 or too large (ω₁·dt > π/2).
    """
    if dt is None:
        step = largest
    else:
        step = positive(dt, "dt", "s")
        if omega1 * step > MAX_OMEGA_DT:
            raise ParameterError(
                f"dt={dt!r} s is too large: the first mode ({omega1 / (2 * math.pi):.6g} "
                f"Hz) needs dt <= {MAX_OMEGA_DT / omega1:.6g} s (4 steps per period; "
                f"the default step is {largest:.6g} s)"
            )
    steps = max(1, math.ceil(duration / step - 1e-9))
    return steps, duration / steps


def _joint_traces(
    motion: Motion, held: bool, time: np.ndarray, theta0: np.ndarray, theta_dot0: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """θ and θ̇ at each sample (steps + 1, n) [rad, rad/s]."""
    thetas = np.empty((time.size, len(theta0)))
    theta_dots = np.empty_like(thetas)
    thetas[0], theta_dots[0] = theta0, theta_dot0
    for a in range(1, time.size):
        if held:
            thetas[a], theta_dots[a] = theta0, theta_dot0
        else:
            thetas[a], theta_dots[a], _ = motion(float(time[a]))
    return thetas, theta_dots


def _tip_trace(
    dyn: SegmentedDynamics, thetas: np.ndarray, X: np.ndarray, fixed: bool
) -> np.ndarray:
    """The tip frame's position in O0 at each sample (steps + 1, 3) [m].

    Args:
        dyn: The model.
        thetas: θ at each sample [rad].
        X: The unknowns x at each sample.
        fixed: The joints stay where they are (held, no compliant joint): only z changes.
    """
    tip = np.empty((X.shape[0], 3))
    kinematics, placement = dyn.engine.kinematics, dyn.engine.frame_placement
    to_base, frame, z_q = dyn.base_inverse.act, dyn.tip_frame_id, dyn.z_q
    q = dyn.place(thetas[0], X[0])
    for a, x in enumerate(X):
        if fixed:
            q[z_q] = x
        elif a:
            q = dyn.place(thetas[a], x)
        kinematics(q)
        tip[a] = to_base(placement(frame).translation)
    return tip


def loads_of(loads: object) -> tuple[Callable[[float], tuple[Wrench, ...]] | None, bool]:
    """The wrenches of a simulation at time t, from ``loads`` (see :func:`run_simulation`).

    Args:
        loads: None or empty (none), a Wrench, a function t ↦ Wrench(es), or a sequence of
            Wrenches and such functions.

    Returns:
        t ↦ the wrenches at t [s] (None: no wrenches), and whether they are constant.

    Raises:
        ParameterError: An item that is neither a Wrench nor a function, or a function
            that returns neither a Wrench nor a sequence of them (named with its t).
    """
    if loads is None:
        return None, True
    if isinstance(loads, Wrench) or callable(loads):
        items: tuple[object, ...] = (loads,)
    elif isinstance(loads, (str, bytes)) or not isinstance(loads, Iterable):
        raise ParameterError(
            f"loads must be a sequence of sf.Wrench or functions t -> Wrench, got {loads!r}"
        )
    else:
        items = tuple(loads)
    if not items:
        return None, True
    for index, item in enumerate(items):
        if not (isinstance(item, Wrench) or callable(item)):
            raise ParameterError(
                f"loads[{index}] must be an sf.Wrench or a function t -> Wrench(es), got {item!r}"
            )
    if all(isinstance(item, Wrench) for item in items):
        fixed = cast(tuple[Wrench, ...], items)
        return (lambda t: fixed), True

    def at(t: float) -> tuple[Wrench, ...]:
        out: list[Wrench] = []
        for item in items:
            if isinstance(item, Wrench):
                out.append(item)
                continue
            value = cast(Callable[[float], object], item)(t)
            if isinstance(value, Wrench):
                out.append(value)
            elif (
                isinstance(value, (list, tuple))
                and value
                and all(isinstance(w, Wrench) for w in value)
            ):
                out.extend(value)
            else:
                raise ParameterError(
                    f"a loads function must return an sf.Wrench or a sequence of them, got "
                    f"{value!r} at t={t!r} s"
                )
        return tuple(out)

    at(0.0)  # a bad function fails before the run
    return at, False


def simulation_bytes(steps: int, coordinates: int, joints: int) -> float:
    """Memory of a simulation's samples [bytes]: what :func:`run_simulation` allocates.

    Its steps + 1 samples of z and ż (``coordinates`` each), θ and θ̇ (``joints`` each),
    the tip (3) and the time, in float64 (the model and its Data exist before it).
    """
    return array_bytes((steps + 1, 2 * coordinates + 2 * joints + 4))


def start_modes(
    dyn: SegmentedDynamics, eq: Equilibrium
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The inertia, tangent stiffness and modes on x at the equilibrium a motion starts from.

    The step and the damping come from the symmetric part of the tangent (a follower load
    makes it unsymmetric; the iteration matrix takes it as it is).

    Args:
        dyn: The model, its load set (:meth:`SegmentedDynamics.equilibrium`).
        eq: The static equilibrium.

    Returns:
        M0 (d, d) [kg, kg·m, kg·m²], K0 (d, d) [N/m, N, N·m/rad], the mass-normalised mode
        shapes Φ (d, d) and the angular frequencies ω (d,) [rad/s], lowest first.
    """
    M0 = dyn.dynamic_inertia(eq.q)
    K0 = dyn.dynamic_tangent(eq.q, eq.loads)
    w2, Phi = scipy.linalg.eigh(0.5 * (K0 + K0.T), M0)
    return M0, K0, Phi, np.sqrt(np.maximum(w2, 0.0))


def damping_matrix(
    M: np.ndarray,
    K: np.ndarray,
    Phi: np.ndarray,
    omega: np.ndarray,
    ratio: float,
    kind: str = "modal",
) -> np.ndarray | None:
    """The viscous damping D (d, d) of the virtual coordinates (see :func:`run_simulation`).

    ``"modal"``: every mode gets the ratio ζ, D = M·Φ·diag(2ζω)·Φᵀ·M; ``"rayleigh"``:
    D = α·M + β·K with ratio ζ at the two lowest modes.

    Args:
        M: (d, d) inertia of the virtual coordinates [kg, kg·m, kg·m²].
        K: (d, d) tangent stiffness [N/m, N, N·m/rad].
        Phi: (d, d) mass-normalised mode shapes (columns), ascending.
        omega: (d,) their angular frequencies [rad/s].
        ratio: ζ >= 0 (checked by the caller).
        kind: ``"modal"`` or ``"rayleigh"`` (checked by the caller).

    Returns:
        D [N·s/m, N·s, N·m·s/rad], or None for ζ = 0.
    """
    if ratio == 0:
        return None
    if kind == "modal":
        MPhi = M @ Phi
        return np.asarray((MPhi * (2 * ratio * omega)) @ MPhi.T)
    w1, w2 = omega[0], omega[min(1, omega.size - 1)]
    return np.asarray(2 * ratio * (w1 * w2 / (w1 + w2)) * M + 2 * ratio / (w1 + w2) * K)


def motion_of(
    dyn: SegmentedDynamics, theta: ArrayLike | Callable[[float], object]
) -> tuple[Motion, bool]:
    """The motion t ↦ (θ, θ̇, θ̈) of held joints or a prescribed motion (see :meth:`simulate`).

    Returns:
        The motion, and whether the joints are held (θ constant).
    """
    arm = dyn.arm
    n = len(arm.joint_names)
    if not callable(theta):
        fixed = arm.check_theta(theta)
        zero = np.zeros(n)

        def held(t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            return fixed, zero, zero

        return held, True

    def value(t: float, out: object) -> np.ndarray:
        try:
            arr = np.asarray(out, dtype=float)
        except (TypeError, ValueError):
            arr = None
        if arr is None or arr.shape != (n,):
            raise ShapeError(
                f"theta(t) must return an array of shape ({n},) [rad] (or a tuple "
                f"(theta, theta_dot, theta_ddot) of them), got {out!r} at t={t!r} s"
            )
        if not np.isfinite(arr).all():
            raise NonFiniteError(f"theta(t) returned {arr.tolist()} at t={t!r} s")
        return arr

    def motion(t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        out = theta(t)
        if isinstance(out, tuple) and len(out) == 3:
            return value(t, out[0]), value(t, out[1]), value(t, out[2])
        mid = value(t, out)
        h = DIFF_STEP
        after, before = value(t + h, theta(t + h)), value(t - h, theta(t - h))
        return mid, (after - before) / (2 * h), (after - 2 * mid + before) / (h * h)

    first = motion(0.0)
    arm.check_theta(first[0])
    return motion, False


def simulate(
    arm_or_beam: object,
    theta: ArrayLike | Callable[[float], object],
    duration: float,
    payload: object = 0.0,
    damping_ratio: float = 0.0,
    segments: int | None = None,
    start: str = "undeformed",
    dt: float | None = None,
    loads: object = (),
    **options: Any,
) -> Simulation:
    """Simulate the vibrating arm, joints held at θ or following θ(t).

    See :func:`run_simulation` (``options``: ``damping``,
    ``frequency_error``, ``accurate_modes``, ``tolerance``, ``stages``). The payload
    body, the wrenches and the beam model's compliant joints are those of
    :func:`run_simulation`.

    Args:
        arm_or_beam: A FlexibleArm with a BeamModel attached, or the BeamModel.
        theta: Joint angles (n,) [rad], or a function t ↦ θ(t).
        duration: Simulated time [s].
        payload: Mass at the tip frame [kg], or a :class:`~semiflex_pin.Payload` body.
        damping_ratio: ζ >= 0.
        segments: Segments per flexible link (None: the beam model's).
        start: ``"undeformed"`` or ``"equilibrium"``.
        dt: Time step [s] (None: from the accuracy of the lowest mode).
        loads: External wrenches: :class:`~semiflex_pin.Wrench`, functions t ↦ Wrench or
            a sequence of Wrenches, or a sequence of both.
        **options: More keywords of :meth:`SegmentedDynamics.simulate`.
    """
    return run_simulation(
        dynamics_of(arm_or_beam, segments),
        theta,
        duration,
        payload,
        damping_ratio,
        start,
        dt,
        loads=loads,
        **options,
    )
