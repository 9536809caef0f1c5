"""Meshcat views of a flexible arm: its rigid ghost and its exaggerated deflected shape.

:class:`ArmViewer` draws one configuration (:meth:`ArmViewer.update`), plays a sweep of
configurations (:meth:`ArmViewer.animate_sweep`), a vibration mode
(:meth:`ArmViewer.animate_modes`) or a simulated motion
(:meth:`ArmViewer.animate_simulation`); the frames of the last two come from
:mod:`.animation`, the scene from :class:`~.drawing.ArmScene` (its parts from :mod:`.scene`).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..core import Payload, Wrench, bind_wrenches
from ..dynamics import Modes, SegmentedDynamics, Simulation, dynamics_of, modes
from ..exceptions import InvalidOptionError, LinearizationWarning, ParameterError
from ..validation import as_array
from .animation import (
    FRAMES_PER_CYCLE,
    MODE_FRACTION,
    SLOW_MOTION,
    Frames,
    centreline,
    mode_frames,
    simulation_frames,
)
from .drawing import (
    BENT_COLOR,
    DEFAULT_PORT,
    EXACT_TRACE_COLOR,
    GHOST_RGBA,
    LINEARIZED_TRACE_COLOR,
    ArmScene,
    model_source,
)
from .scene import (
    PAYLOAD_DENSITY,
    TIP_FRACTION,
    Pose,
    arm_reach,
    auto_exaggeration,
    check_exaggeration,
    check_html_path,
    nice,
    payload_parts,
    sweep_grid,
)

if TYPE_CHECKING:  # pragma: no cover
    from ..core import ArmModel

__all__ = [
    "BENT_COLOR",
    "DEFAULT_PORT",
    "EXACT_TRACE_COLOR",
    "GHOST_RGBA",
    "LINEARIZED_TRACE_COLOR",
    "PAYLOAD_DENSITY",
    "TIP_FRACTION",
    "ArmViewer",
    "arm_reach",
    "auto_exaggeration",
    "check_exaggeration",
    "check_html_path",
    "check_simulation",
    "mode_animation",
    "show",
    "show_modes",
    "show_simulation",
]


class ArmViewer(ArmScene):
    """A meshcat scene with the rigid arm as a ghost and the deflected arm, exaggerated.

    Made by :meth:`semiflex_pin.FlexibleArm.show` (or :func:`show`). The meshcat
    visualiser is :attr:`viewer`; Pinocchio's two ``MeshcatVisualizer`` objects (one per
    root node, ``semiflex/rigid`` and ``semiflex/deflected``) are :attr:`rigid` and
    :attr:`deflected`. Scene coordinates are the model's world frame (z up).

    Attributes:
        arm: The arm shown.
        viewer: The ``meshcat.Visualizer`` drawn into.
        exaggeration: The display factor of the last :meth:`update` or :meth:`animate_sweep`.
        reach: Reach of the arm [m], see :func:`arm_reach`.
        sweep_gap: Largest real (unexaggerated) distance between the exact and the
            linearised tip over the last :meth:`animate_sweep` [m]; None before one.
        centrelines: With a nonlinear beam model attached
            (:class:`~semiflex_pin.deflection.NonlinearBeamModel`): each flexible link's
            centreline as drawn by the last :meth:`update` (or the first sample of
            :meth:`animate_sweep`), link name →
            (k + 1, 4, 4) frames in the scene (the model's ``shape`` with its departure
            from the straight link exaggerated, see :func:`exaggerate_centreline`); the
            link is drawn as k boxes of its section along it (``semiflex/bent/LINK/j``)
            instead of its own visuals. Empty when the links are drawn straight (linear
            model, a given deflection, or the linearised view).
        sweep: The configurations :meth:`animate_sweep` plays when it is given none,
            shape (N, n) or (rows, N, n) [rad], as the caller passed them, or None
            (``FlexibleArm.show`` passes the paper's sweep for an arm of two joints).
        modes: The :class:`~semiflex_pin.dynamics.Modes` of the last :meth:`animate_modes`,
            or None.
        frames: The :class:`~semiflex_pin.viz.animation.Frames` of the last
            :meth:`animate_modes` or :meth:`animate_simulation`, or None.
    """

    def update(
        self,
        theta: ArrayLike,
        payload: float | Payload = 0.0,
        exaggerate: float | None = None,
        linearized: bool = False,
        deflection: ArrayLike | None = None,
        frames: bool | None = None,
        loads: Sequence[Wrench] = (),
    ) -> ArmViewer:
        """Show the arm at one configuration (and stop any sweep animation).

        Args:
            theta: Joint angles, shape (n,) in ``arm.joint_names`` order [rad].
            payload: Mass hanging at the tip frame [kg], or a :class:`~semiflex_pin.Payload`
                (its mass, its centre of mass and inertia load the arm); drawn as a steel
                sphere of its mass at the tip frame.
            exaggerate: Factor applied to every deflection parameter before display; None
                chooses it so the tip moves by about 5 % of the reach (see
                :func:`auto_exaggeration`). It is written in the scene.
            linearized: Draw the deflected arm with the first-order blocks (eq 19).
            deflection: Deflection array (m, k) [m, rad]; None takes it from the arm's
                deflection model for this payload (zero if the arm has none).
            frames: Show the ideal and actual frame triads; None keeps the current choice.
            loads: External wrenches (:class:`~semiflex_pin.Wrench`) on the arm; with a
                model of compliant joints, the joints are drawn at θ + Δθ (Δθ exaggerated
                by the same factor).

        Returns:
            This viewer.

        Raises:
            ShapeError: ``theta`` or ``deflection`` of the wrong shape.
            ParameterError: A negative or non-finite exaggeration or payload.
        """
        theta = self.arm.check_theta(theta)
        factor = check_exaggeration(exaggerate)
        body, mass = payload_parts(payload)
        eps, dtheta, source = self.deflection_of(theta, body, deflection, loads)
        if factor is None:
            factor = auto_exaggeration(self.tip_displacement(theta, eps, dtheta), self.reach)
        if frames is not None:
            self.show_frames = bool(frames)
        bent_model = self.bent_model(deflection, bool(linearized))
        bent = None
        if bent_model is not None:
            shape = bent_model.shape(theta, body, loads)
            bent = (shape, eps, factor, bent_model.beam_rotations)
            source += f", links bent along its centreline ({bent_model.segments} segments)"
        joints = (dtheta, factor * dtheta) if dtheta.any() else None
        pose = self.pose(theta, factor * eps, bool(linearized), bent, joints)
        self.exaggeration = factor
        self.centrelines = pose.bent
        self.viewer.set_animation(self.mc.Animation(), play=False)
        self.draw_pose(*self.bent_of(bent_model), mass, pose)
        top = self.draw_legend(self.legend_lines(factor, bool(linearized), mass, source))
        self.frame_view(np.array(pose.points), theta, top, mass)
        self.title = f"semiflex_pin: {self.arm.model.name}, deflection x{nice(factor)}"
        return self

    def animate_sweep(
        self,
        thetas: ArrayLike | None = None,
        payload: float | Payload = 0.0,
        deflections: ArrayLike | None = None,
        exaggerate: float | None = None,
        fps: float = 8.0,
        play: bool = True,
        repetitions: int = 1000,
        loads: Sequence[Wrench] = (),
    ) -> ArmViewer:
        """Play a sweep of configurations as a meshcat animation, with the tip traces.

        The exact and the linearised tip positions of every sample are drawn as two lines
        (red: exact, green: linearised). Both come from the same exaggerated deflection as
        the arm, so the exact trace passes through the displayed tip; the gap between them
        grows with the square of the factor.

        Args:
            thetas: Joint angles, shape (N, n) or (rows, N, n) [rad] (rows are drawn as
                separate strokes); None: :attr:`sweep`, the viewer's default.
            payload: Mass at the tip [kg], or a :class:`~semiflex_pin.Payload`.
            deflections: Deflections, shape ``thetas.shape[:-1] + (m, k)`` [m, rad]; None
                takes them from the arm's deflection model (with compliant joints, the
                joints drawn at θ + Δθ, Δθ exaggerated as the links).
            exaggerate: One factor for the whole sweep; None: automatic, from the largest
                tip displacement of the sweep.
            fps: Samples per second of the animation.
            play: Start playing when the page opens.
            repetitions: How many times the animation loops.
            loads: External wrenches (:class:`~semiflex_pin.Wrench`), the same for every
                sample.

        Returns:
            This viewer.

        Raises:
            InvalidOptionError: No ``thetas`` and no :attr:`sweep`.
            ShapeError: ``thetas`` or ``deflections`` of the wrong shape.
            ParameterError: A negative or non-finite exaggeration or payload, or fps <= 0.
        """
        arm = self.arm
        n = len(arm.joint_names)
        grid = self._sweep_grid(thetas)
        rows = grid if grid.ndim == 3 else grid[None]
        flat = rows.reshape(-1, n)
        factor = check_exaggeration(exaggerate)
        body, payload = payload_parts(payload)
        if not (isinstance(fps, (int, float)) and math.isfinite(fps) and fps > 0):
            raise ParameterError(f"fps must be a finite number > 0, got {fps!r}")
        eps, dthetas, source = self._sweep_deflections(
            grid, flat, deflections, body, payload, loads
        )
        if factor is None:
            worst = max(self.tip_displacement(t, e, j) for t, e, j in zip(flat, eps, dthetas))
            factor = auto_exaggeration(worst, self.reach)
        bent_model = self.bent_model(deflections, False)
        poses = self._sweep_poses(flat, eps, dthetas, factor, bent_model, body, loads)
        self.exaggeration = factor
        self.centrelines = poses[0].bent
        if bent_model is not None:
            source += f", links bent along its centreline ({bent_model.segments} segments)"

        self.draw_pose(*self.bent_of(bent_model), payload, poses[0])
        self._draw_traces(poses, rows.shape)
        self.set_animation(poses, payload, fps, play, repetitions)
        gap = self._linearization_gap(flat, eps)
        self.sweep_gap = gap
        top = self.draw_legend(
            self.legend_lines(factor, False, payload, source),
            [
                (f"tip trace, exact model (deflection x{nice(factor)})", EXACT_TRACE_COLOR),
                (
                    f"tip trace, linearised model eq 19 (same deflection); real gap <= {gap:.2g} m",
                    LINEARIZED_TRACE_COLOR,
                ),
            ],
        )
        points = [q for p in poses for q in p.points]
        points += [p.tip_exact for p in poses] + [p.tip_linearized for p in poses]
        self.frame_view(np.array(points), flat[0], top, payload)
        self.title = f"semiflex_pin: {arm.model.name} sweep, deflection x{nice(factor)}"
        return self

    def _sweep_grid(self, thetas: ArrayLike | None) -> NDArray[np.float64]:
        """The sweep to play: ``thetas`` checked, else :attr:`sweep`.

        Raises:
            InvalidOptionError: Neither.
        """
        if thetas is not None:
            return sweep_grid(thetas, self.arm, "thetas")
        if self.sweep is not None:
            return self.sweep
        raise InvalidOptionError(
            "no sweep to play: pass thetas=(N, n) or (rows, N, n) [rad], or give the "
            "viewer a sweep (show(..., sweep=...), ArmViewer(arm, sweep=...))"
        )

    def _sweep_deflections(
        self,
        grid: NDArray[np.float64],
        flat: NDArray[np.float64],
        deflections: ArrayLike | None,
        body: float | Payload,
        payload: float,
        loads: Sequence[Wrench],
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], str]:
        """The deflections (N, m, k) and joint deflections (N, n) of a sweep, and their source.

        Args:
            grid: The sweep as given, (N, n) or (rows, N, n) [rad].
            flat: Its configurations (N, n) [rad].
            deflections: The given deflections; None: from the arm's deflection model.
            body: The payload as the model takes it (its mass, or a Payload).
            payload: Its mass [kg].
            loads: External wrenches.
        """
        arm = self.arm
        m, k = arm.deflection_shape
        dthetas = np.zeros((len(flat), len(arm.joint_names)))
        if deflections is not None:
            eps = as_array(deflections, grid.shape[:-1] + (m, k), "deflections", " [m, rad]")
            return eps.reshape(-1, m, k), dthetas, "given deflection"
        model = getattr(arm, "deflection_model", None)
        if model is None:
            return np.zeros((len(flat), m, k)), dthetas, "no deflection model: shown rigid"
        payloads = body if isinstance(body, Payload) else np.full(len(flat), payload)
        eps = np.asarray(model.batch(flat, payloads, loads=loads), dtype=float)
        dthetas = np.array([arm.joint_deflection(t, body, loads) for t in flat])
        return eps, dthetas, model_source(model, dthetas)

    def _sweep_poses(
        self,
        flat: NDArray[np.float64],
        eps: NDArray[np.float64],
        dthetas: NDArray[np.float64],
        factor: float,
        bent_model: Any,
        body: float | Payload,
        loads: Sequence[Wrench],
    ) -> list[Pose]:
        """The pose of each configuration, its deflection and joint deflections times ``factor``.

        With ``bent_model``, the links bent along the centreline of its shape.
        """
        return [
            self.pose(
                t,
                factor * e,
                False,
                None
                if bent_model is None
                else (bent_model.shape(t, body, loads), e, factor, bent_model.beam_rotations),
                (j, factor * j) if j.any() else None,
            )
            for t, e, j in zip(flat, eps, dthetas)
        ]

    def _draw_traces(self, poses: Sequence[Pose], shape: tuple[int, ...]) -> None:
        """Draw the linearised and the exact tip traces of ``poses`` (rows of a sweep ``shape``)."""
        for name, colour, attr, size in (
            ("linearized", LINEARIZED_TRACE_COLOR, "tip_linearized", 0.006),
            ("exact", EXACT_TRACE_COLOR, "tip_exact", 0.012),
        ):
            pts = np.array([getattr(p, attr) for p in poses]).reshape(shape[0], shape[1], 3)
            self.draw_trace(name, colour, pts, size)

    def _linearization_gap(self, flat: NDArray[np.float64], eps: NDArray[np.float64]) -> float:
        """The largest distance between the linearised and the exact tip of a sweep [m]."""
        arm = self.arm
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", LinearizationWarning)
            return max(
                float(
                    np.linalg.norm(
                        arm.forward_kinematics(t, e, linearized=True)[:3, 3]
                        - arm.forward_kinematics(t, e)[:3, 3]
                    )
                )
                for t, e in zip(flat, eps)
            )

    def animate_modes(
        self,
        theta: ArrayLike,
        payload: float | Payload = 0.0,
        count: int = 3,
        segments: int | None = None,
        which: Sequence[int] | int | None = None,
        amplitude: float | None = None,
        joint_stiffness: ArrayLike | None = None,
        cycles: int = 2,
        period: float = 1.0,
        frames_per_cycle: int = FRAMES_PER_CYCLE,
        play: bool = True,
        repetitions: int = 1000,
        loads: Sequence[Wrench] = (),
    ) -> ArmViewer:
        """Play the arm's vibration modes at θ, one after another, exaggerated.

        The modes are :func:`semiflex_pin.dynamics.modes` of the arm's beam model; each
        oscillates about the static equilibrium (drawn to scale) with the amplitude
        ``amplitude`` and a displayed period of ``period`` seconds, whatever its real
        frequency (the legend gives the frequencies). The flexible links are drawn as the
        segment boxes of bent links (``semiflex/bent/LINK/j``), the frames are
        :func:`semiflex_pin.viz.animation.mode_frames`; :attr:`modes` holds the modes and
        :attr:`frames` the frames.

        Args:
            theta: Joint angles (n,) [rad].
            payload: Mass at the tip frame [kg].
            count: Number of modes computed (the lowest).
            segments: Segments per flexible link (None: the beam model's).
            which: Mode numbers to play (1 = lowest), in order; None: all ``count``.
            amplitude: Largest centreline displacement shown [m]; None:
                :data:`~semiflex_pin.viz.animation.MODE_FRACTION` of the reach.
            joint_stiffness: Deprecated (see :func:`~semiflex_pin.dynamics.modes`): the
                beam model's ``joint_stiffness`` puts the joints on springs.
            cycles: Cycles of each mode.
            period: Displayed period of a cycle [s].
            frames_per_cycle: Frames per cycle, a multiple of 4.
            play: Start playing when the page opens.
            repetitions: How many times the animation loops.
            loads: External wrenches (:class:`~semiflex_pin.Wrench`).

        Returns:
            This viewer.

        Raises:
            InvalidOptionError: The arm has no BeamModel.
            ShapeError, ParameterError: Bad inputs (see :func:`~semiflex_pin.dynamics.modes`
                and :func:`~semiflex_pin.viz.animation.mode_frames`).
        """
        theta, payload, amplitude, found, frames = mode_animation(
            self.arm,
            theta,
            payload,
            count,
            segments,
            which,
            amplitude,
            joint_stiffness,
            cycles,
            period,
            frames_per_cycle,
            self.reach,
            loads=loads,
        )
        return self._play_modes(
            theta, payload, amplitude, found, frames, segments, cycles, period, play, repetitions
        )

    def animate_simulation(
        self,
        simulation: Simulation,
        exaggerate: float | None = None,
        slow_motion: float = SLOW_MOTION,
        fps: float = 25.0,
        play: bool = True,
        repetitions: int = 1000,
    ) -> ArmViewer:
        """Play a simulated motion (:func:`semiflex_pin.dynamics.simulate`), slowed down.

        Joint angles as simulated, the segments' coordinates times the exaggeration factor
        (the links drawn as the segment boxes of bent links), the tip's trace as drawn in
        red; frames from :func:`semiflex_pin.viz.animation.simulation_frames`, kept in
        :attr:`frames`.

        Args:
            simulation: The :class:`~semiflex_pin.dynamics.Simulation` of this arm.
            exaggerate: Factor on the deflection; None: automatic, from the largest tip
                displacement from the rigid arm over the motion (:func:`auto_exaggeration`).
            slow_motion: Displayed seconds per simulated second.
            fps: Frames per displayed second.
            play: Start playing when the page opens.
            repetitions: How many times the animation loops.

        Returns:
            This viewer.

        Raises:
            InvalidOptionError: Not a Simulation, or one of another arm.
            ParameterError: A bad factor, slow motion or rate.
        """
        arm = self.arm
        check_simulation(arm, simulation)
        factor = check_exaggeration(exaggerate)
        if factor is None:
            rigid = np.array([arm.forward_kinematics(t)[:3, 3] for t in simulation.theta])
            worst = float(np.linalg.norm(simulation.tip - rigid, axis=1).max())
            factor = auto_exaggeration(worst, self.reach)
        frames = simulation_frames(simulation, factor, slow_motion, fps)
        name = arm.model.name or "arm"
        held = bool(np.all(simulation.theta == simulation.theta[0]))
        duration = float(simulation.time[-1])
        lines = [
            f"{name}: simulated motion, deflection exaggerated x{nice(factor)}, not to scale",
            f"{duration:g} s shown in slow motion x{slow_motion:g}, "
            f"{'joints held' if held else 'prescribed joint motion'}, "
            f"payload {simulation.payload:g} kg{_loaded(simulation.payload_body)}; "
            f"{simulation.dynamics.segmented.segments} segments per link",
            "red: tip trace (as drawn); translucent: rigid arm",
        ]
        title = f"semiflex_pin: {name} simulation, deflection x{nice(factor)}"
        return self._play(
            simulation.dynamics,
            frames,
            simulation.payload,
            lines,
            title,
            play,
            repetitions,
            factor,
            trace=True,
        )

    def _play(
        self,
        dyn: SegmentedDynamics,
        frames: Frames,
        payload: float,
        lines: list[str],
        title: str,
        play: bool,
        repetitions: int,
        factor: float,
        trace: bool = False,
    ) -> ArmViewer:
        """Draw the frames of a vibration animation as the scene's animation."""
        joints = frames.joint_deflection
        if joints is None:
            joints = np.zeros_like(frames.theta)
        poses = [
            self._segmented_pose(dyn, t, z, j) for t, z, j in zip(frames.theta, frames.z, joints)
        ]
        self.frames = frames
        self.exaggeration = factor
        self.centrelines = poses[0].bent
        self.draw_pose(dyn.segmented.segments, dyn.beam.beams.sections, payload, poses[0])
        if trace:
            tips = np.array([p.tip_exact for p in poses])
            self.draw_trace("exact", EXACT_TRACE_COLOR, tips[None], 0.008)
        self.set_animation(poses, payload, frames.fps, play, repetitions)
        top = self.draw_legend(lines)
        points = [q for p in poses for q in p.points]
        points += [F[:, :3, 3] for p in poses for F in p.bent.values()]
        self.frame_view(np.vstack(points), frames.theta[0], top, payload)
        self.title = title
        return self

    def _play_modes(
        self,
        theta: NDArray[np.float64],
        payload: float,
        amplitude: float,
        found: Modes,
        frames: Frames,
        segments: int | None,
        cycles: int,
        period: float,
        play: bool,
        repetitions: int,
    ) -> ArmViewer:
        """Play the frames of modes made by :func:`mode_animation` (its legend, its title)."""
        arm = self.arm
        dyn = dynamics_of(arm, segments)
        self.modes = found
        shown = list(dict.fromkeys(frames.mode.tolist()))
        listed = ", ".join(f"mode {w}: {found.frequencies[w - 1]:.4g} Hz" for w in shown)
        name = arm.model.name or "arm"
        degrees = ", ".join(f"{v:g}" for v in np.round(np.degrees(theta), 3))
        order, each = ("one after another, ", " each") if len(shown) > 1 else ("", "")
        lines = [
            f"{name}: vibration modes, amplitude {amplitude:.3g} m, not to scale",
            f"{listed} ({order}{cycles} cycle{'s' if cycles != 1 else ''}{each}, "
            f"each cycle shown in {period:g} s)",
            f"about the static equilibrium at theta = ({degrees}) deg, payload {payload:g} kg "
            f"(to scale); {dyn.segmented.segments} segments per link; translucent: rigid arm",
        ]
        title = f"semiflex_pin: {name} modes, amplitude {amplitude:.3g} m"
        return self._play(dyn, frames, payload, lines, title, play, repetitions, 1.0)

    def _segmented_pose(
        self,
        dyn: SegmentedDynamics,
        theta: NDArray[np.float64],
        z: NDArray[np.float64],
        dtheta: NDArray[np.float64],
    ) -> Pose:
        """The pose of the arm whose segments are at z: its rows, its links bent along them.

        The joints' link side at θ + Δθ (``dtheta``, shown as it is); the ghost at θ.
        """
        rows = dyn.segmented.rows(z)
        base_inv = np.linalg.inv(self.base)
        shapes = {link: base_inv @ F for link, F in centreline(dyn, theta + dtheta, z).items()}
        joints = (dtheta, dtheta) if dtheta.any() else None
        bent = (shapes, rows, 1.0, dyn.beam.beams.beam_rotations)
        return self.pose(theta, rows, False, bent, joints)


def _loaded(payload: float | Payload) -> str:
    """`` (centre of mass ..., inertia)`` for a payload body; empty for a mass."""
    if not isinstance(payload, Payload) or payload.is_point:
        return ""
    return f" (a body: centre of mass {tuple(np.round(payload.com, 6).tolist())} m)"


def mode_animation(
    arm: ArmModel,
    theta: ArrayLike,
    payload: float | Payload = 0.0,
    count: int = 3,
    segments: int | None = None,
    which: Sequence[int] | int | None = None,
    amplitude: float | None = None,
    joint_stiffness: ArrayLike | None = None,
    cycles: int = 2,
    period: float = 1.0,
    frames_per_cycle: int = FRAMES_PER_CYCLE,
    reach: float | None = None,
    found: Modes | None = None,
    loads: Sequence[Wrench] = (),
) -> tuple[NDArray[np.float64], float, float, Modes, Frames]:
    """The checked inputs, the modes and the frames of :meth:`ArmViewer.animate_modes`.

    Everything the animation needs before it is drawn, so that bad inputs fail before a
    meshcat server is started. See :meth:`ArmViewer.animate_modes` for the arguments, and:
    ``reach``, the arm's reach [m] (None: :func:`arm_reach`), the scale of the default
    amplitude; ``found``, the :func:`~semiflex_pin.dynamics.modes` of these inputs if
    already computed (None computes them); ``loads``, the external wrenches.

    Returns:
        θ (n,) [rad], the payload's mass [kg], the amplitude [m], the modes and the
        frames.

    Raises:
        InvalidOptionError: The arm has no BeamModel.
        ShapeError, ParameterError: Bad inputs.
    """
    theta = arm.check_theta(theta)
    body, mass = payload_parts(payload)
    if amplitude is None:
        amplitude = MODE_FRACTION * (arm_reach(arm) if reach is None else reach)
    if found is None:
        found = modes(arm, theta, body, count, segments, joint_stiffness, loads)
    frames = mode_frames(found, which, amplitude, frames_per_cycle, cycles, period)
    return theta, mass, amplitude, found, frames


def check_simulation(arm: ArmModel, simulation: object) -> Simulation:
    """The simulation, checked to be a :class:`~semiflex_pin.dynamics.Simulation` of ``arm``.

    Raises:
        InvalidOptionError: Not a Simulation, or one of another arm.
    """
    if not isinstance(simulation, Simulation):
        raise InvalidOptionError(f"expected a Simulation, got {simulation!r}")
    sim_arm = simulation.dynamics.arm
    if (sim_arm.joint_names, sim_arm.flexible_links, sim_arm.deflection_shape) != (
        arm.joint_names,
        arm.flexible_links,
        arm.deflection_shape,
    ):
        raise InvalidOptionError(
            f"the simulation is of another arm ({sim_arm.model.name!r}, joints "
            f"{sim_arm.joint_names}, links {sim_arm.flexible_links}), not of "
            f"{arm.model.name!r}"
        )
    return simulation


def show(
    arm: ArmModel,
    theta: ArrayLike,
    payload: float | Payload = 0.0,
    exaggerate: float | None = None,
    linearized: bool = False,
    deflection: ArrayLike | None = None,
    frames: bool = True,
    viewer: Any | None = None,
    open: bool = False,
    sweep: ArrayLike | None = None,
    loads: Sequence[Wrench] = (),
) -> ArmViewer:
    """Show the rigid arm as a ghost and the deflected arm, exaggerated, in meshcat.

    See :meth:`ArmViewer.update` for the arguments (``payload`` a mass or a
    :class:`~semiflex_pin.Payload`, ``loads`` the external wrenches); ``viewer``, ``open``
    and ``sweep`` (the default configurations of :meth:`ArmViewer.animate_sweep`) as in
    :class:`ArmViewer`. The inputs are checked before a meshcat server is started.
    """
    arm.check_theta(theta)
    check_exaggeration(exaggerate)
    payload_parts(payload)
    if loads:
        bind_wrenches(arm, loads)
    if deflection is not None:
        arm.check_deflection(deflection)
    grid = None if sweep is None else sweep_grid(sweep, arm, "sweep")
    v = ArmViewer(arm, viewer=viewer, frames=frames, open=open, sweep=grid)
    try:
        return v.update(theta, payload, exaggerate, linearized, deflection, loads=loads)
    except Exception:
        v.close()
        raise


def show_modes(
    arm: ArmModel,
    theta: ArrayLike,
    payload: float | Payload = 0.0,
    count: int = 3,
    segments: int | None = None,
    which: Sequence[int] | int | None = None,
    amplitude: float | None = None,
    viewer: Any | None = None,
    open: bool = False,
    **options: Any,
) -> ArmViewer:
    """A viewer playing the arm's vibration modes at θ (:meth:`ArmViewer.animate_modes`).

    ``options``: ``joint_stiffness`` (deprecated), ``cycles``, ``period``,
    ``frames_per_cycle``, ``play``, ``repetitions``, ``loads`` (the external wrenches) and
    ``found``: the modes of these inputs if already computed (see :func:`mode_animation`);
    ``viewer`` and ``open`` as in :class:`ArmViewer`. The modes and the frames are
    computed once, before a meshcat server is started (bad inputs fail there).
    """
    play = options.pop("play", True)
    repetitions = options.pop("repetitions", 1000)
    theta, payload, amplitude, found, frames = mode_animation(
        arm, theta, payload, count, segments, which, amplitude, **options
    )
    v = ArmViewer(arm, viewer=viewer, frames=False, open=open)
    try:
        return v._play_modes(
            theta,
            payload,
            amplitude,
            found,
            frames,
            segments,
            options.get("cycles", 2),
            options.get("period", 1.0),
            play,
            repetitions,
        )
    except Exception:
        v.close()
        raise


def show_simulation(
    arm: ArmModel,
    simulation: Simulation,
    exaggerate: float | None = None,
    viewer: Any | None = None,
    open: bool = False,
    **options: Any,
) -> ArmViewer:
    """A viewer playing a simulated motion (:meth:`ArmViewer.animate_simulation`).

    ``options``: ``slow_motion``, ``fps``, ``play``, ``repetitions``; ``viewer`` and
    ``open`` as in :class:`ArmViewer`.
    """
    check_simulation(arm, simulation)
    check_exaggeration(exaggerate)
    v = ArmViewer(arm, viewer=viewer, frames=False, open=open)
    try:
        return v.animate_simulation(simulation, exaggerate, **options)
    except Exception:
        v.close()
        raise
