"""Vibration of the bent arm: natural frequencies, mode shapes and time simulation.

The segmented links of :class:`~semiflex_pin.deflection.nonlinear.SegmentedBeams` (each
flexible link as k co-rotating linear beam segments, springs on the virtual joints) become a
dynamic model: :class:`SegmentedDynamics` builds it with the sections' rotary inertia on the
statics' point masses (so that gravity and the static equilibria are exactly those of the
statics), so that Pinocchio's CRBA, RNEA and ABA on that model are the arm's dynamics; the
springs (and dampers) of the virtual joints enter as generalised forces.

* :func:`modes`: natural frequencies and mode shapes about the static equilibrium, the
  actuated joints locked (or on springs), from the generalised eigenproblem of the
  tangent stiffness (springs plus the geometric stiffness of gravity, ∂g/∂z) and the
  joint-space inertia (CRBA);
* :func:`simulate`: the motion of the virtual joints with the actuated joints held or
  following a prescribed θ(t), by the implicit midpoint rule.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
import pinocchio as pin
import scipy.linalg
from numpy.typing import ArrayLike
from scipy.optimize import brentq

from ..core import ArmModel
from ..deflection.beam import BeamModel
from ..deflection.nonlinear import Equilibrium, SegmentedBeams, check_segments
from ..exceptions import (
    ConvergenceError,
    DynamicsWarning,
    InvalidOptionError,
    NonFiniteError,
    ParameterError,
    ShapeError,
    SingularityError,
)
from ..validation import positive

__all__ = [
    "Modes",
    "SegmentedDynamics",
    "Simulation",
    "dynamics_of",
    "modes",
    "simulate",
]

#: Default relative error of the first mode's frequency that sets the default time step
#: (the implicit midpoint rule shortens a mode's frequency by 1 − (2/x)·atan(x/2), x = ω·dt).
FREQUENCY_ERROR = 1e-3

#: Largest ω₁·dt accepted for a step given by the caller: beyond it the first mode has
#: fewer than 4 steps per period and its frequency is off by more than 6 %.
MAX_OMEGA_DT = 0.5 * math.pi

#: Relative tolerance of the implicit solve on the velocity (:meth:`SegmentedDynamics.simulate`).
TOLERANCE = 1e-8

#: Iterations per step before the iteration matrix is refreshed, then the step halved.
MAX_ITERATIONS = 8

#: Contraction rate of the simplified Newton iteration above which the iteration matrix is
#: rebuilt at the current configuration (it was built at another one).
RHO_REFRESH = 1e-3

#: A step may stop after one iteration on the contraction measured on a recent step, at
#: most this many steps in a row (then one step measures it again).
CHECK_EVERY = 16

#: Smallest contraction estimate kept (a step that converged to rounding measures ~0).
RHO_FLOOR = 1e-6

#: Step halvings allowed inside one step before giving up.
MAX_HALVINGS = 8

#: Time step [s] of the central differences that give θ̇ and θ̈ of a prescribed motion.
DIFF_STEP = 2.0**-13


# ---------------------------------------------------------------------- results
@dataclass(frozen=True)
class Modes:
    """Natural vibration modes about a static equilibrium.

    Attributes:
        frequencies: (count,) natural frequencies, ascending [Hz].
        shapes: Link name → (count, k + 1, 3): displacement in O0 of the link's centreline
            points (its start and the end of each segment) per mode, each mode scaled so
            that its largest centreline displacement is 1 (modes that do not move the
            centreline, such as pure torsion, are scaled by their largest rotation instead).
        rotations: Link name → (count, k + 1, 3): small rotation vectors in O0 of the same
            points, same scaling [rad per unit of ``shapes``].
        vectors: (d, count) the mode vectors on :attr:`coordinates`, same scaling [m, rad].
        coordinates: Names of the d coordinates of the eigenproblem: the actuated joints
            first when they have a finite stiffness, then the virtual joints of the
            segments (``<link>_seg<s>_<dof>``).
        centreline: Link name → (k + 1, 3) the centreline points at the equilibrium, in
            O0 [m].
        equilibrium: The static equilibrium (of :class:`SegmentedBeams`) the modes are
            about.
    """

    frequencies: np.ndarray
    shapes: dict[str, np.ndarray]
    rotations: dict[str, np.ndarray]
    vectors: np.ndarray
    coordinates: tuple[str, ...]
    centreline: dict[str, np.ndarray]
    equilibrium: Equilibrium


@dataclass(frozen=True)
class Simulation:
    """A simulated motion.

    Attributes:
        time: (N,) sample times [s], 0 to the duration, one per step.
        theta: (N, n) joint angles [rad].
        z: (N, d) virtual-joint coordinates of the segments [m, rad] (order of
            :attr:`SegmentedBeams.z_v`).
        z_dot: (N, d) their velocities [m/s, rad/s].
        theta_dot: (N, n) joint velocities [rad/s].
        tip: (N, 3) tip position in O0 [m].
        dt: Time step [s].
        iterations: Residual evaluations (RNEA calls) of the whole run.
        dynamics: The model that produced it.
        payload: Mass at the tip frame [kg].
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

    @cached_property
    def deflection(self) -> np.ndarray:
        """(N, m, rows) deflection rows of the original arm per sample [m, rad].

        The rows of :meth:`SegmentedBeams.rows` (the exact transform from O_i^I to the
        deformed link end), computed on first access.
        """
        seg = self.dynamics.segmented
        return np.array([seg.rows(z) for z in self.z])

    def energy(self) -> np.ndarray:
        """(N,) mechanical energy per sample [J]: kinetic, gravity and springs.

        Conserved when the joints are held and there is no damping.
        """
        dyn = self.dynamics
        dyn.set_load(self.payload)
        return np.array(
            [
                dyn.energy(theta, z, theta_dot, z_dot)
                for theta, z, theta_dot, z_dot in zip(
                    self.theta, self.z, self.theta_dot, self.z_dot
                )
            ]
        )


# ---------------------------------------------------------------------- the model
class SegmentedDynamics:
    """The dynamic model of a beam model's arm with k segments per flexible link.

    **Mass.** The model is that of :class:`SegmentedBeams` (built here with the sections'
    rotary inertia): its point masses are the statics' own
    (:meth:`SegmentedBeams.mass_points`, the link's URDF mass spread as the beam model's
    :class:`~semiflex_pin.deflection.LinkWeight` and lumped two per segment), so gravity,
    its derivatives and the equilibria are the statics'. Every lump carrying a share w of
    the link's mass also carries w·I_s, the rotary inertia of the link's cross-sections,
    I_s = I_c − I_w: I_c the URDF inertia about the centre of mass, I_w the inertia of the
    continuous distribution about it (:meth:`~semiflex_pin.deflection.LinkWeight.inertia`,
    its spread along the axis). Preserved exactly: the total mass and the centre of mass
    (the URDF's, with the default ``weight_placement="com"``). The inertia about the
    centre of mass is I_c plus the lumping's own excess,
    Δ = :meth:`SegmentedBeams.lumped_inertia` − I_w
    = f·m·(h²/36·(1 − u·uᵀ) + (g_k/k)·(|e|²·1 − e·eᵀ)) (f the uniform fraction, e the
    centre of mass's lateral offset, g_k of the moment weights, see
    :meth:`SegmentedBeams.lumped_inertia`): relative 1/(3k²) of a slender link's
    transverse inertia (0.5 % at k = 8), and O(e²/k) from an offset, both → 0 as k → ∞.
    Where I_s is not positive definite (a URDF inertia smaller than the spread of its mass
    along the axis, e.g. a placeholder), I_s is taken from the beam section instead,
    m/A·(I_y + I_z, I_y, I_z) in the beam frame, with a :class:`DynamicsWarning`. The
    payload is a point mass at the tip frame (:meth:`SegmentedBeams.set_payload`).

    **Conditioning.** The virtual joints of one block (δx, δy, dφ or the six spatial ones)
    sit at one point with massless bodies between them, and the body after each block
    carries point masses and rotary inertia: its spatial inertia is positive definite, so
    the joint-space inertia of the block is too (its conditioning is that of the
    physical masses and inertias: the rotary inertia of thin sections is small, which
    makes some modes very high, but nothing singular). No armature is added: an armature
    is an inertia with no body, it would change the kinetic energy of relative motions
    that the beam does not have.

    **Springs.** The virtual joints of each segment carry the segment's stiffness
    (``SegmentedBeams.stiffness``, on :meth:`SegmentedBeams.strain`) as the generalised
    force −∂U/∂z (:meth:`SegmentedBeams.springs`); optional viscous damping −D·ż (modal
    or Rayleigh, see :meth:`simulate`).

    Attributes:
        beam: The beam model.
        segmented: The :class:`SegmentedBeams` (its own instance, with the rotary inertia)
            giving the model, the equilibria, the springs and the deflection rows.
        model: ``segmented.model``, the dynamic Pinocchio model.
        data: ``segmented.data``.
        coordinates: Names of the virtual joints, in the order of ``segmented.z_v``.
        section_inertia: (m, 3, 3) rotary inertia I_s of each link's cross-sections in
            O_i^I axes [kg·m²].
    """

    def __init__(self, beam: BeamModel, segments: int = 8) -> None:
        """Build the dynamic model.

        Args:
            beam: The beam model of the arm (its sections, materials and options).
            segments: Segments per flexible link, an integer >= 1.

        Raises:
            InvalidOptionError: ``beam`` is not a BeamModel, or leaves the links' own
                weight out (``include_self_weight=False``: the links would have no mass).
            ParameterError: ``segments`` not an integer >= 1, a flexible link without
                an inertial (or of zero mass) in the URDF, or with its centre of mass
                beyond its ends.
            SingularityError: A joint-space inertia of the segments that is singular.
        """
        if not isinstance(beam, BeamModel):
            raise InvalidOptionError(
                f"vibration needs a BeamModel (sections and materials of the links), got {beam!r}"
            )
        if not beam.include_self_weight:
            raise InvalidOptionError(
                "vibration needs the links' mass on their segments: build the BeamModel "
                "with include_self_weight=True"
            )
        k = check_segments(segments)
        arm = beam.arm
        if arm is None:  # a BeamModel unpickled without its arm
            raise InvalidOptionError(f"vibration needs a BeamModel with its arm, got {beam!r}")
        self._arm = arm
        links = {link.name: link for link in arm.extended.urdf.robot.links}
        infos = arm.extended.flexible
        for i, info in enumerate(infos):
            inertial = links[info.link].inertial
            if inertial is None or not inertial.mass or float(inertial.mass) <= 0:
                raise ParameterError(
                    f"flexible link {info.link!r} has no <inertial> with a mass > 0 in the "
                    "URDF: its vibration needs its mass [kg] and inertia [kg·m²]"
                )
            if beam.link_weights[i].uniform == 0.0:
                raise ParameterError(
                    f"flexible link {info.link!r} has its centre of mass beyond its ends "
                    "(its whole mass sits rigidly at one end): its segments carry no mass, "
                    "so its vibration cannot be modelled"
                )
        self.beam = beam
        inertias = [
            self._section_inertia(i, info.link, links[info.link].inertial)
            for i, info in enumerate(infos)
        ]
        self.section_inertia = np.array(inertias).reshape(len(infos), 3, 3)
        self.segmented = seg = SegmentedBeams(beam, k, section_inertia=self.section_inertia)
        self.model = model = seg.model
        self.data = seg.data
        self.coordinates = tuple(model.names[int(j)] for j in seg.segment_joints.ravel())
        self._zq, self._zv = seg.z_q, seg.z_v
        theta_joints = [model.getJointId(name) for name in arm.joint_names]
        self._theta_v = np.array([model.joints[j].idx_v for j in theta_joints], dtype=int)
        self._tip = model.getFrameId(arm.tip_frame)
        base_frame = model.frames[model.getFrameId(arm.base_frame)]
        self._base_inv = base_frame.placement.inverse()  # world → O0 (O0 is fixed)
        self._planar = arm.dofs == "planar"
        self._K = seg.springs(np.zeros(self._zv.size))[1] if self._planar else None
        M = self.mass_matrix(seg.configuration(np.zeros(len(theta_joints))))
        M = M[np.ix_(self._zv, self._zv)]
        if np.linalg.eigvalsh(M).min() <= 1e-14 * np.abs(M).max():
            raise SingularityError(
                "the joint-space inertia of the segments is singular (a segment without "
                "mass or rotary inertia): vibration cannot be modelled"
            )

    # ------------------------------------------------------------------ set-up helpers
    def _section_inertia(self, i: int, link: str, inertial: object) -> np.ndarray:
        """Rotary inertia I_s of link i's cross-sections in O_i^I axes (class docstring)."""
        arm, beam = self._arm, self.beam
        src = arm.model
        info = arm.extended.flexible[i]
        weight = beam.link_weights[i]
        ideal = src.jointPlacements[src.getJointId(info.joints[0])]  # O_i^I, parent frame
        placement = src.frames[arm.frame_id(link)].placement  # the link frame, same joint
        origin = getattr(inertial, "origin", None)
        inertia = getattr(inertial, "inertia", None)
        origin = np.asarray(origin if origin is not None else np.eye(4))
        inertia = np.asarray(inertia if inertia is not None else np.zeros((3, 3)))
        R = ideal.rotation.T @ placement.rotation @ origin[:3, :3]
        I_c = R @ inertia @ R.T
        I_w = weight.inertia()
        I_s = I_c - I_w
        I_s = 0.5 * (I_s + I_s.T)
        L, mass = weight.length, weight.mass
        if np.linalg.eigvalsh(I_s).min() > 1e-9 * mass * L * L:
            return I_s
        section = beam.sections[link]
        Rb = beam.beam_rotations[i]
        iy, iz = section.iy, section.iz
        I_b = mass / section.area * np.diag([iy + iz, iy, iz])
        spread = float(np.linalg.eigvalsh(I_w).max())
        warnings.warn(
            f"link {link!r}: its URDF inertia about the centre of mass (principal moments "
            f"{np.round(np.linalg.eigvalsh(I_c), 12).tolist()} kg·m²) is not larger than the "
            f"spread of its mass along its axis ({spread:.6g} kg·m² about the transverse "
            "axes), which leaves its cross-sections no rotary inertia; taking it from the "
            f"beam section instead (m/A·(Iy + Iz, Iy, Iz) = "
            f"{np.round(np.diag(I_b), 12).tolist()} kg·m²)",
            DynamicsWarning,
            stacklevel=4,
        )
        return np.asarray(Rb @ I_b @ Rb.T)

    # ------------------------------------------------------------------ state
    @property
    def arm(self) -> ArmModel:
        """The arm."""
        return self._arm

    def set_load(self, payload: float) -> None:
        """Gravity of ``arm.model`` and the payload on the model (both read at each call).

        Args:
            payload: Mass at the tip frame [kg] (checked by the caller).
        """
        self.model.gravity = self._arm.model.gravity
        self.segmented.set_payload(payload)

    def configuration(self, theta: np.ndarray, z: np.ndarray) -> np.ndarray:
        """``q`` of :attr:`model` from joint angles θ (n,) [rad] and coordinates z (d,)."""
        return self.segmented.configuration(theta, z)

    def equilibrium(self, theta: ArrayLike, payload: object = 0.0) -> Equilibrium:
        """The static equilibrium (:meth:`SegmentedBeams.equilibrium`), the load set here too.

        Args:
            theta: Joint angles, shape (n,) [rad].
            payload: Mass at the tip frame [kg], >= 0.
        """
        theta, payload = self.beam.check_inputs(theta, payload)
        eq = self.segmented.equilibrium(theta, payload)
        self.set_load(payload)
        return eq

    # ------------------------------------------------------------------ matrices
    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """Joint-space inertia M(q) of :attr:`model`, (nv, nv) [kg, kg·m, kg·m²] (CRBA)."""
        M = pin.crba(self.model, self.data, q)
        return np.triu(M) + np.triu(M, 1).T

    def springs(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Spring force ∂U/∂z (d,) and stiffness ∂²U/∂z² (d, d): :meth:`SegmentedBeams.springs`."""
        return self.segmented.springs(np.asarray(z, dtype=float).ravel())

    def tangent(self, q: np.ndarray, joints: bool = False) -> np.ndarray:
        """Tangent stiffness at q [N/m, N, N·m/rad]: springs' Hessian + ∂g/∂q.

        The geometric stiffness of gravity ∂g/∂q is Pinocchio's
        ``computeGeneralizedGravityDerivatives`` at q (load as set).

        Args:
            q: Configuration of :attr:`model`.
            joints: Include the actuated joints' rows and columns (first).

        Returns:
            (d, d) on the virtual joints, or (n + d, n + d) with ``joints``.
        """
        rows = self._rows(joints)
        dg = pin.computeGeneralizedGravityDerivatives(self.model, self.data, q)
        K = dg[np.ix_(rows, rows)]
        n = rows.size - self._zv.size
        K[n:, n:] += self.springs(q[self._zq])[1]
        return 0.5 * (K + K.T)

    def _rows(self, joints: bool) -> np.ndarray:
        return np.concatenate([self._theta_v, self._zv]) if joints else self._zv

    def energy(
        self, theta: np.ndarray, z: np.ndarray, theta_dot: np.ndarray, z_dot: np.ndarray
    ) -> float:
        """Kinetic + gravity + spring energy at a state [J] (load as set)."""
        q = self.configuration(theta, z)
        v = np.zeros(self.model.nv)
        v[self._theta_v] = theta_dot
        v[self._zv] = z_dot
        T = pin.computeKineticEnergy(self.model, self.data, q, v)
        V = pin.computePotentialEnergy(self.model, self.data, q)
        return float(T + V + self.segmented.spring_energy(z))

    # ------------------------------------------------------------------ modes
    def modes(
        self,
        theta: ArrayLike,
        payload: object = 0.0,
        count: int = 3,
        joint_stiffness: object = None,
    ) -> Modes:
        """Natural frequencies and mode shapes about the static equilibrium at θ.

        Small vibrations about the equilibrium z* (:meth:`equilibrium`) solve
        K_t·φ = ω²·M·φ (``scipy.linalg.eigh``), M the joint-space inertia (CRBA) and
        K_t the tangent stiffness: the springs' Hessian plus the geometric stiffness of
        gravity ∂g/∂z, both at z*. The actuated joints are locked, or with
        ``joint_stiffness`` free on torsional springs about θ (their servo holds the
        static torque; K_t then has the joints' rows too, ∂g/∂θ included).

        Args:
            theta: Joint angles, shape (n,) [rad].
            payload: Mass at the tip frame [kg], >= 0.
            count: Number of modes, 1 to the number of coordinates.
            joint_stiffness: None (locked joints), or one stiffness or one per joint,
                each > 0 [N·m/rad, N/m for prismatic joints].

        Returns:
            The :class:`Modes`.

        Raises:
            ShapeError, NonFiniteError, ParameterError: Bad inputs.
            ConvergenceError: No stable equilibrium at θ (see :meth:`equilibrium`).
            SingularityError: The equilibrium with joint springs is unstable.
        """
        n = len(self._theta_v)
        stiff = None if joint_stiffness is None else _joint_stiffness(joint_stiffness, n)
        rows = self._rows(stiff is not None)
        d = rows.size
        if isinstance(count, (bool, np.bool_)) or not isinstance(count, (int, np.integer)):
            raise ParameterError(f"count must be an integer from 1 to {d}, got {count!r}")
        if not 1 <= count <= d:
            raise ParameterError(f"count must be an integer from 1 to {d}, got {count!r}")
        eq = self.equilibrium(theta, payload)
        M = self.mass_matrix(eq.q)[np.ix_(rows, rows)]
        K = self.tangent(eq.q, joints=stiff is not None)
        if stiff is not None:
            K[:n, :n] += np.diag(stiff)
        w2, vectors = scipy.linalg.eigh(K, M, subset_by_index=[0, count - 1], check_finite=False)
        if w2[0] <= 0:
            raise SingularityError(
                f"the equilibrium at theta={eq.theta.tolist()} rad is unstable with joint "
                f"stiffness {None if stiff is None else stiff.tolist()}: its lowest "
                f"eigenvalue is {w2[0]:.6g} 1/s²"
            )
        frequencies = np.sqrt(w2) / (2 * math.pi)
        names = tuple(self.arm.joint_names) if stiff is not None else ()
        # centreline: positions and frame Jacobians at the equilibrium, all links at once
        model, data = self.model, self.data
        pin.computeJointJacobians(model, data, eq.q)
        pin.updateFramePlacements(model, data)
        R0 = self._base_inv.rotation
        frames = self.segmented.segment_frames
        J = np.array(
            [
                pin.getFrameJacobian(model, data, int(f), pin.LOCAL_WORLD_ALIGNED)
                for f in frames.flat
            ]
        )[:, :, rows]  # (m·(k + 1), 6, d)
        moved = (J.reshape(-1, d) @ vectors).reshape(
            len(J), 2, 3, count
        )  # (point, lin/ang, xyz, c)
        moved = np.einsum("ij,pajc->capi", R0, moved)  # (c, lin/ang, point, xyz) in O0
        size = np.linalg.norm(moved, axis=3).max(axis=2)  # (c, lin/ang)
        length = float(np.max(self.arm.link_lengths))
        by_d = size[:, 0] > 1e-9 * length * size[:, 1]
        scale = 1.0 / np.where(by_d, size[:, 0], size[:, 1])
        flat = moved.reshape(count, 2, -1)
        ref = np.where(by_d[:, None], flat[:, 0], flat[:, 1])
        scale *= np.sign(ref[np.arange(count), np.argmax(np.abs(ref), axis=1)])
        vectors *= scale
        moved *= scale[:, None, None, None]
        points = frames.shape[1]
        disp, rot, line = {}, {}, {}
        for i, link in enumerate(self.arm.flexible_links):
            part = slice(i * points, (i + 1) * points)
            disp[link] = moved[:, 0, part]
            rot[link] = moved[:, 1, part]
            line[link] = np.array(
                [self._base_inv.act(data.oMf[int(f)].translation) for f in frames[i]]
            )
        return Modes(
            frequencies=frequencies,
            shapes=disp,
            rotations=rot,
            vectors=vectors,
            coordinates=names + self.coordinates,
            centreline=line,
            equilibrium=eq,
        )

    # ------------------------------------------------------------------ simulation
    def simulate(
        self,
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
    ) -> Simulation:
        """Motion of the segments with the joints held at θ or following θ(t).

        **Equations.** With the actuated coordinates prescribed (held: θ̇ = θ̈ = 0), the
        virtual coordinates z obey
        M_zz·z̈ + h_z(q, q̇) + M_zθ·θ̈ + ∂U/∂z + D·ż = 0, the first three terms being the
        z rows of Pinocchio's RNEA at (q, q̇, q̈) (inertia, Coriolis, centrifugal and
        gravity), U the springs' energy (:meth:`springs`), D the damping.

        **Integrator.** The implicit midpoint rule: z_{n+1} = z_n + dt·(ż_n + ż_{n+1})/2,
        the equation above at t + dt/2 with z̈ = (ż_{n+1} − ż_n)/dt. It is A-stable (the
        stiff axial and high bending modes, kHz here, need no small step: the step is set
        by the modes that must be accurate) and for a linear undamped system conserves
        the energy exactly; on the nonlinear arm the energy error stays small and bounded
        (reference arm, 100 periods of the first mode from the undeformed arm: 3e-7 of
        the vibration energy at the default step, 5e-7 at ω₁·dt = 0.25). Explicit or
        semi-implicit schemes would need a step below 2/ω_max, 1e-5 s for the axial modes
        of the reference arm at k = 4. Each step is solved by a simplified Newton iteration
        with a fixed iteration matrix M_zz + dt/2·D + dt²/4·K_t (built at the start,
        rebuilt when the iteration's contraction ρ exceeds :data:`RHO_REFRESH`), from a
        predictor that solves the linear part exactly with the previous step's nonlinear
        remainder; it stops when the estimated error ρ·|Δ|/(1 − ρ) (ρ of this step, or of
        one of the last :data:`CHECK_EVERY` steps) is below ``tolerance`` times the
        largest velocity so far: about one RNEA call per step when the joints are held.
        Where it does not converge even with a fresh matrix, the step is halved there
        (a :class:`DynamicsWarning`).

        **Step.** By default the largest step that keeps the midpoint rule's frequency
        error, 1 − (2/x)·atan(x/2) with x = ω·dt, below ``frequency_error`` for the
        ``accurate_modes`` lowest modes at the start (the highest retained frequency sets
        it); the duration is then split into equal steps.

        **Damping.** ``damping="modal"``: every mode of the start configuration gets the
        ratio ζ, D = M·Φ·diag(2ζω)·Φᵀ·M (Φ mass-normalised); ``"rayleigh"``:
        D = α·M + β·K_t with ratio ζ at the two lowest modes. D is built once, at the start.

        Args:
            theta: Joint angles (n,) [rad] held fixed, or a function t ↦ θ(t) [s → rad]
                (it may return (θ, θ̇, θ̈) with the derivatives [rad/s, rad/s²]; otherwise
                they are central differences with step :data:`DIFF_STEP`, so θ is also
                called slightly outside [0, duration]).
            duration: Simulated time [s], > 0.
            payload: Mass at the tip frame [kg], >= 0.
            damping_ratio: ζ >= 0 (0: undamped).
            start: ``"undeformed"`` (z = 0, at rest: released under its weight) or
                ``"equilibrium"`` (the static equilibrium at θ(0), at rest).
            dt: Time step [s], None for the default; at most π/(2·ω₁).
            damping: ``"modal"`` or ``"rayleigh"``.
            frequency_error: Relative frequency error of the default step, in (0, 0.1].
            accurate_modes: Number of lowest modes the default step resolves, >= 1.
            tolerance: Relative tolerance of the implicit solve, in (0, 1e-3].

        Returns:
            The :class:`Simulation`, one sample per step, from t = 0 to ``duration``.

        Raises:
            ParameterError: A non-positive duration or step, a step too large
                (ω₁·dt > π/2), a negative damping ratio, bad options.
            InvalidOptionError: ``start`` or ``damping`` not one of their values.
            ShapeError, NonFiniteError: A bad θ (or θ(t) at some t).
            ConvergenceError: No static equilibrium at θ(0), or a step that does not
                converge even after :data:`MAX_HALVINGS` halvings.
        """
        duration = positive(duration, "duration", "s")
        zeta = _non_negative(damping_ratio, "damping_ratio", "-")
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
        motion, held = self._motion(theta)
        theta0, theta_dot0, _ = motion(0.0)
        eq = self.equilibrium(theta0, payload)
        d = self._zv.size
        if (
            isinstance(accurate_modes, (bool, np.bool_))
            or not isinstance(accurate_modes, (int, np.integer))
            or not 1 <= accurate_modes <= d
        ):
            raise ParameterError(
                f"accurate_modes must be an integer from 1 to {d}, got {accurate_modes!r}"
            )
        zz = np.ix_(self._zv, self._zv)
        M0 = self.mass_matrix(eq.q)[zz]
        K0 = self.tangent(eq.q)
        w2, Phi = scipy.linalg.eigh(K0, M0)
        omega = np.sqrt(np.maximum(w2, 0.0))
        largest = _midpoint_step(e) / omega[accurate_modes - 1]
        if dt is None:
            step = largest
        else:
            step = positive(dt, "dt", "s")
            if omega[0] * step > MAX_OMEGA_DT:
                raise ParameterError(
                    f"dt={dt!r} s is too large: the first mode ({omega[0] / (2 * math.pi):.6g} "
                    f"Hz) needs dt <= {MAX_OMEGA_DT / omega[0]:.6g} s (4 steps per period; "
                    f"the default step is {largest:.6g} s)"
                )
        steps = max(1, math.ceil(duration / step - 1e-9))
        step = duration / steps
        if zeta == 0:
            D = None
        elif damping == "modal":
            MPhi = M0 @ Phi
            D = (MPhi * (2 * zeta * omega)) @ MPhi.T
        else:
            w1, w2_ = omega[0], omega[min(1, d - 1)]
            D = 2 * zeta * (w1 * w2_ / (w1 + w2_)) * M0 + 2 * zeta / (w1 + w2_) * K0
        z0 = np.zeros(d) if start == "undeformed" else eq.z.ravel().copy()
        run = _Run(self, motion, held, step, D, tol, omega[0], M0, K0)
        Z, V, evaluations = run.integrate(z0, np.zeros(d), steps)
        time = np.linspace(0.0, duration, steps + 1)
        thetas = np.empty((steps + 1, len(theta0)))
        theta_dots = np.empty_like(thetas)
        thetas[0], theta_dots[0] = theta0, theta_dot0
        for a in range(1, steps + 1):
            if run.held:
                thetas[a], theta_dots[a] = theta0, theta_dot0
            else:
                thetas[a], theta_dots[a], _ = motion(float(time[a]))
        tip = np.empty((steps + 1, 3))
        model, data = self.model, self.data
        q = self.configuration(theta0, z0)
        for a in range(steps + 1):
            if not run.held:
                self.segmented.set_theta(q, thetas[a])
            q[self._zq] = Z[a]
            pin.forwardKinematics(model, data, q)
            tip[a] = self._base_inv.act(
                pin.updateFramePlacement(model, data, self._tip).translation
            )
        return Simulation(
            time=time,
            theta=thetas,
            z=Z,
            z_dot=V,
            theta_dot=theta_dots,
            tip=tip,
            dt=step,
            iterations=evaluations,
            dynamics=self,
            payload=eq.payload,
        )

    def _motion(
        self, theta: ArrayLike | Callable[[float], object]
    ) -> tuple[Callable[[float], tuple[np.ndarray, np.ndarray, np.ndarray]], bool]:
        """The motion t ↦ (θ, θ̇, θ̈) of held joints or a prescribed motion (see :meth:`simulate`).

        Returns:
            The motion, and whether the joints are held (θ constant).
        """
        arm = self.arm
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


class _Run:
    """One simulation: the implicit midpoint rule on the virtual coordinates."""

    def __init__(
        self,
        dyn: SegmentedDynamics,
        motion: Callable[[float], tuple[np.ndarray, np.ndarray, np.ndarray]],
        held: bool,
        dt: float,
        damping: np.ndarray | None,
        tol: float,
        omega1: float,
        M0: np.ndarray,
        K0: np.ndarray,
    ) -> None:
        self.dyn, self.motion, self.dt, self.D, self.tol = dyn, motion, dt, damping, tol
        self.q = pin.neutral(dyn.model)
        self.v = np.zeros(dyn.model.nv)
        self.a = np.zeros(dyn.model.nv)
        self.vscale = omega1 * float(np.max(dyn.arm.link_lengths)) * 1e-6
        self.M, self.K = M0, K0
        self.ops: dict[float, tuple[np.ndarray, np.ndarray, np.ndarray | None]] = {}
        self.WN: np.ndarray | None = None
        self.held = held  # the joints held: θ constant, θ̇ = θ̈ = 0
        self.rho = 1.0  # contraction of the last step that took two iterations or more
        self.fresh = CHECK_EVERY  # steps accepted on that estimate since
        self.evaluations = 0
        self.warned = False

    def operators(self, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """W = (M/dt + D/2 + dt·K/4)⁻¹, W·K and W·D for a step dt (cached)."""
        if dt not in self.ops:
            S = self.M / dt + 0.25 * dt * self.K
            if self.D is not None:
                S = S + 0.5 * self.D
            W = np.linalg.inv(S)
            self.ops[dt] = (W, W @ self.K, None if self.D is None else W @ self.D)
        return self.ops[dt]

    def refresh(self, t: float, z: np.ndarray) -> None:
        """Rebuild the iteration matrices at the configuration (θ(t), z)."""
        dyn = self.dyn
        q = dyn.configuration(self.motion(t)[0], z)
        self.M = dyn.mass_matrix(q)[np.ix_(dyn._zv, dyn._zv)]
        self.K = dyn.tangent(q)
        self.ops.clear()
        self.WN = None

    def integrate(
        self, z: np.ndarray, zd: np.ndarray, steps: int
    ) -> tuple[np.ndarray, np.ndarray, int]:
        Z = np.empty((steps + 1, z.size))
        V = np.empty_like(Z)
        Z[0], V[0] = z, zd
        self.set_prescribed(0.5 * self.dt)
        for n in range(steps):
            t = n * self.dt
            z, zd = self.advance(t, self.dt, z, zd, 0)
            Z[n + 1], V[n + 1] = z, zd
        return Z, V, self.evaluations

    def set_prescribed(self, t: float) -> None:
        dyn = self.dyn
        theta, theta_dot, theta_ddot = self.motion(t)
        dyn.segmented.set_theta(self.q, theta)
        self.v[dyn._theta_v] = theta_dot
        self.a[dyn._theta_v] = theta_ddot

    def advance(
        self, t: float, dt: float, z: np.ndarray, zd: np.ndarray, depth: int
    ) -> tuple[np.ndarray, np.ndarray]:
        """One step of length dt from (z, ż) at t; halved where the solve fails."""
        for attempt in range(2):
            out = self.solve(t, dt, z, zd)
            if out is not None:
                return out
            if attempt == 0:
                self.refresh(t, z)
        if depth >= MAX_HALVINGS:
            raise ConvergenceError(
                f"the implicit step did not converge at t={t!r} s even with dt={dt!r} s "
                f"({MAX_HALVINGS} halvings)"
            )
        if not self.warned:
            warnings.warn(
                f"the implicit step did not converge at t={t:.6g} s with dt={dt:.6g} s: "
                "halving it where needed",
                DynamicsWarning,
                stacklevel=5,
            )
            self.warned = True
        half = 0.5 * dt
        self.WN = None  # the predictor's remainder belongs to the other step length
        z, zd = self.advance(t, half, z, zd, depth + 1)
        return self.advance(t + half, half, z, zd, depth + 1)

    def solve(
        self, t: float, dt: float, z: np.ndarray, zd: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray] | None:
        """The midpoint step, or None when the iteration does not converge."""
        dyn = self.dyn
        model, data = dyn.model, dyn.data
        zq, zv = dyn._zq, dyn._zv
        q, v, a = self.q, self.v, self.a
        W, WK, WD = self.operators(dt)
        h = 0.5 * dt
        inv_dt = 1.0 / dt
        if not self.held:
            self.set_prescribed(t + h)
        D = self.D
        K = dyn._K
        spring_force = dyn.segmented.spring_force
        rnea = pin.rnea
        zh = z + h * zd
        P = WK @ zh
        if WD is not None:
            P += WD @ zd
        dv = -P if self.WN is None else -(P + self.WN)
        # sizes in the 2-norm, compared squared (dot products are the cheapest reductions)
        tol2 = self.tol * self.tol
        limit2 = tol2 * self.vscale * self.vscale
        prev2 = math.inf
        rho = 0.0
        hh = 0.5 * h
        for it in range(1, MAX_ITERATIONS + 1):
            vm = zd + 0.5 * dv
            zm = zh + hh * dv
            q[zq] = zm
            v[zv] = vm
            a[zv] = dv * inv_dt
            r = rnea(model, data, q, v, a)[zv]
            r += K @ zm if K is not None else spring_force(zm)
            if D is not None:
                r += D @ vm
            c = W @ r
            evaluated = dv
            dv = dv - c
            size2 = float(c @ c)
            if not math.isfinite(size2):
                self.evaluations += it
                return None
            if it > 1:
                rho = math.sqrt(size2 / prev2)
                self.rho, self.fresh = max(rho, RHO_FLOOR), 0
                if rho >= 0.5 and size2 > limit2:
                    self.evaluations += it
                    return None
            if size2 <= limit2:  # the error left is below ρ/(1 − ρ)·|c| < |c|
                break
            limit2 = max(limit2, tol2 * float(dv @ dv))  # this step's own velocity
            known = rho if it > 1 else self.rho
            if (it > 1 or self.fresh < CHECK_EVERY) and known < 1.0:
                # the contraction (of this step, or measured on a recent one) bounds the
                # error left by ρ/(1 − ρ)·|c|
                if known * known * size2 <= (1.0 - known) ** 2 * limit2:
                    self.fresh += it == 1
                    break
            prev2 = size2
        else:
            self.evaluations += it
            return None
        self.evaluations += it
        self.WN = c - evaluated - P  # W·(nonlinear remainder) for the next predictor
        zd_new = zd + dv
        z_new = zh + h * zd_new
        self.vscale = max(self.vscale, math.sqrt(float(zd_new @ zd_new)))
        if rho > RHO_REFRESH:
            self.refresh(t + dt, z_new)
        return z_new, zd_new


# ---------------------------------------------------------------------- helpers
def _midpoint_step(error: float) -> float:
    """The ω·dt at which the midpoint rule's frequency (2/dt)·atan(ω·dt/2) is 1 − error low."""
    return float(brentq(lambda x: 1.0 - 2.0 / x * math.atan(0.5 * x) - error, 1e-6, 20.0))


def _non_negative(value: float, name: str, unit: str) -> float:
    """``value`` as a finite float >= 0, or a ParameterError naming it."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        number = math.nan
    if not (math.isfinite(number) and number >= 0):
        raise ParameterError(f"{name} must be a finite number >= 0 [{unit}], got {value!r}")
    return number


def _joint_stiffness(value: object, n: int) -> np.ndarray:
    """One stiffness or one per joint, each finite and > 0, as an (n,) array."""
    try:
        arr = np.broadcast_to(np.asarray(value, dtype=float), (n,)).copy()
    except (TypeError, ValueError):
        arr = None
    if arr is None or not (np.isfinite(arr).all() and (arr > 0).all()):
        raise ParameterError(
            f"joint_stiffness must be one number or {n} numbers, each finite and > 0 "
            f"[N·m/rad], got {value!r}"
        )
    return arr


_CACHE: dict[tuple[int, int], SegmentedDynamics] = {}
_CACHE_SIZE = 4


def _beam_of(arm_or_beam: object) -> BeamModel:
    if isinstance(arm_or_beam, BeamModel):
        return arm_or_beam
    if isinstance(arm_or_beam, ArmModel):
        model = arm_or_beam.deflection_model
        if model is None:
            raise InvalidOptionError(
                "no deflection model attached: call "
                "arm.set_deflection_model(sf.BeamModel(...)) first"
            )
        if not isinstance(model, BeamModel):
            raise InvalidOptionError(
                f"vibration needs a BeamModel attached to the arm (sections and materials "
                f"of the links), got {model!r}"
            )
        return model
    raise InvalidOptionError(f"expected a FlexibleArm or a BeamModel, got {arm_or_beam!r}")


def dynamics_of(arm_or_beam: object, segments: int | None = None) -> SegmentedDynamics:
    """The :class:`SegmentedDynamics` of an arm's beam model (the last few are kept).

    Args:
        arm_or_beam: A :class:`~semiflex_pin.arm.FlexibleArm` with a BeamModel attached,
            or the BeamModel.
        segments: Segments per link; None: the beam model's ``segments`` (8 by default).

    Raises:
        InvalidOptionError: No beam model.
        ParameterError: A bad ``segments``, a flexible link without mass.
    """
    beam = _beam_of(arm_or_beam)
    k = beam.segments if segments is None else check_segments(segments)
    key = (id(beam), k)
    found = _CACHE.get(key)
    if found is not None and found.beam is beam:
        return found
    dyn = SegmentedDynamics(beam, k)
    _CACHE[key] = dyn
    while len(_CACHE) > _CACHE_SIZE:
        del _CACHE[next(iter(_CACHE))]
    return dyn


def modes(
    arm_or_beam: object,
    theta: ArrayLike,
    payload: object = 0.0,
    count: int = 3,
    segments: int | None = None,
    joint_stiffness: object = None,
) -> Modes:
    """Natural frequencies [Hz] and mode shapes of the arm about its static equilibrium.

    See :meth:`SegmentedDynamics.modes`.

    Args:
        arm_or_beam: A FlexibleArm with a BeamModel attached, or the BeamModel.
        theta: Joint angles, shape (n,) [rad].
        payload: Mass at the tip frame [kg], >= 0.
        count: Number of modes.
        segments: Segments per flexible link (None: the beam model's).
        joint_stiffness: None (joints locked) or joint stiffnesses [N·m/rad].

    Example:
        >>> import semiflex_pin as sf
        >>> from semiflex_pin.dynamics import modes
        >>> arm = sf.load_reference_arm()
        >>> m = modes(arm, [0.35, 0.52], payload=3.0, count=2, segments=8)
        >>> m.frequencies.round(1).tolist()  # doctest: +SKIP
        [25.0, 172.1]
    """
    return dynamics_of(arm_or_beam, segments).modes(theta, payload, count, joint_stiffness)


def simulate(
    arm_or_beam: object,
    theta: ArrayLike | Callable[[float], object],
    duration: float,
    payload: object = 0.0,
    damping_ratio: float = 0.0,
    segments: int | None = None,
    start: str = "undeformed",
    dt: float | None = None,
    **options: Any,
) -> Simulation:
    """Simulate the vibrating arm, joints held at θ or following θ(t).

    See :meth:`SegmentedDynamics.simulate` (``options``: ``damping``,
    ``frequency_error``, ``accurate_modes``, ``tolerance``).

    Args:
        arm_or_beam: A FlexibleArm with a BeamModel attached, or the BeamModel.
        theta: Joint angles (n,) [rad], or a function t ↦ θ(t).
        duration: Simulated time [s].
        payload: Mass at the tip frame [kg].
        damping_ratio: ζ >= 0.
        segments: Segments per flexible link (None: the beam model's).
        start: ``"undeformed"`` or ``"equilibrium"``.
        dt: Time step [s] (None: from the accuracy of the lowest mode).
        **options: More keywords of :meth:`SegmentedDynamics.simulate`.
    """
    return dynamics_of(arm_or_beam, segments).simulate(
        theta,
        duration,
        payload,
        damping_ratio,
        start,
        dt,
        **options,
    )
