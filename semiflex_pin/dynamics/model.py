"""The dynamic model of the segmented arm: mass, springs, equilibria and energy.

The segmented links of :class:`~semiflex_pin.deflection.nonlinear.SegmentedBeams` (each
flexible link as k co-rotating linear beam segments, springs on the virtual joints) become a
dynamic model: :class:`SegmentedDynamics` builds it with the sections' rotary inertia on the
statics' point masses (so that gravity and the static equilibria are exactly those of the
statics), so that the CRBA and RNEA on that model (its engine's,
:mod:`semiflex_pin.core.engine`) are the arm's dynamics; the springs (and dampers) of the
virtual joints enter as generalised forces. Its modes are in
:mod:`.modal`, its simulation in :mod:`.simulation` (integrator: :mod:`.integrator`).
"""

from __future__ import annotations

import threading
import warnings
from collections.abc import Sequence
from typing import cast

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ..core import ArmModel, Payload, Wrench
from ..core.engine import Engine
from ..deflection.base import BeamLinks
from ..deflection.lumping import check_segments
from ..deflection.nonlinear import Equilibrium, SegmentedBeams, SegmentLoad, joint_forces
from ..exceptions import DynamicsWarning, InvalidOptionError, ParameterError, SingularityError
from ..threads import new_lock
from ..validation import outside_stacklevel
from .consistent import ConsistentMass

__all__ = ["KEPT_DYNAMICS", "SegmentedDynamics", "dynamics_of"]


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
    The modes replace the lumps' kinetic energy by the links' consistent mass
    (:attr:`consistent_mass`, :mod:`.consistent`), with which the rigid arm's inertia is
    the URDF's exactly; the simulation integrates these rigid bodies.
    Where I_s is not positive definite (a URDF inertia smaller than the spread of its mass
    along the axis, e.g. a placeholder), I_s is taken from the beam section instead,
    m/A·(I_y + I_z, I_y, I_z) in the beam frame, with a :class:`DynamicsWarning`. The
    payload is a mass at the tip frame or a :class:`~semiflex_pin.Payload` body (its mass
    at its centre of mass, with its rotational inertia: :meth:`SegmentedBeams.set_payload`),
    so that it enters the mass matrix and the statics alike.

    **Compliant joints.** With ``BeamModel(joint_stiffness=...)`` the joints with a finite
    stiffness k_j are dynamic coordinates too: θ is the motor side (held or prescribed),
    the link side is at θ + Δθ and the spring k_j·Δθ acts between them (the rotor's own
    inertia is not modelled). The coordinates x of the dynamics are then (Δθ of the
    compliant joints, z), in :attr:`x_v` (:attr:`coordinates` names them).

    **Wrenches.** External wrenches (:class:`~semiflex_pin.Wrench`, bound by
    :meth:`bind`) enter as Pinocchio's external forces (:meth:`external_forces`), dead
    (world) or follower (local) loads as in the statics.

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

    **One model.** The beam model gives the segmented model
    (:meth:`~semiflex_pin.deflection.base.BeamLinks.segmented_beams`, the protocol the
    dynamics ask of a model, not its class): a nonlinear one with the same number of
    segments its own :class:`SegmentedBeams` (``beam.segmented``), given the sections'
    rotary inertia (:meth:`SegmentedBeams.set_section_inertia`, which changes no
    equilibrium); any other a new one of its beams.

    Attributes:
        beam: The beam model (a :class:`~semiflex_pin.deflection.base.BeamLinks`).
        segmented: The :class:`SegmentedBeams` (the beam model's, or one of its own; with the
            rotary inertia) giving the model, the equilibria, the springs and the
            deflection rows.
        model: ``segmented.model``, the dynamic Pinocchio model.
        engine: ``segmented.engine``, its rigid-body engine.
        coordinates: Names of the dynamic coordinates x: the compliant joints (in
            :attr:`compliant` order), then the virtual joints in the order of
            ``segmented.z_v``.
        compliant: Indices in θ of the joints with a finite stiffness (empty: rigid).
        continuous_compliant: Names of the compliant joints that are continuous (two
            entries in ``q``; :meth:`simulate` refuses them).
        joint_stiffness: (n,) stiffness of the joints [N·m/rad, N/m], inf where rigid,
            or None (the beam model's ``joint_stiffness``).
        section_inertia: (m, 3, 3) rotary inertia I_s of each link's cross-sections in
            O_i^I axes [kg·m²].
        consistent_mass: The links' consistent mass on the segment nodes
            (:class:`~.consistent.ConsistentMass`), which the modes use.
        z_q, z_v: Indices of the virtual joints in ``q`` and in ``v`` of :attr:`model`.
        theta_v: Indices of the actuated joints in ``v``.
        theta_q: Indices of the actuated joints in ``q`` (the first of a continuous joint's
            two).
        x_v: Indices in ``v`` of the coordinates x: ``theta_v[compliant]``, then ``z_v``.
        tip_frame_id: The arm's tip frame in :attr:`model`.
        length: The longest flexible link [m] (without flexible links: the tip's distance
            from the base at θ = 0), the length scale of the modes and the integrator.
        base_inverse: The world → O0 placement (O0 is fixed).
        base_inverse_matrix: Its (4, 4) homogeneous matrix.
        linear_stiffness: The springs' constant stiffness on x (the compliant joints' k,
            then the segments') for planar arms (their springs are linear in x), None for
            spatial arms (use :meth:`spring_force`).
    """

    def __init__(self, beam: BeamLinks, segments: int = 8) -> None:
        """Build the dynamic model.

        Args:
            beam: The beam model of the arm (linear or nonlinear: a
                :class:`~semiflex_pin.deflection.base.BeamLinks`).
            segments: Segments per flexible link, an integer >= 1.

        Raises:
            InvalidOptionError: ``beam`` is not a beam model, or leaves the links' own
                weight out (``include_self_weight=False``: the links would have no mass),
                or the arm has mimic joints that follow a joint of θ.
            ParameterError: ``segments`` not an integer >= 1, a flexible link without
                an inertial (or of zero mass) in the URDF, or with its centre of mass
                beyond its ends.
            SingularityError: A joint-space inertia of the segments that is singular.
        """
        k = _check_beam(beam, segments)
        arm = beam.beams.arm
        self._arm = arm
        links = {link.name: link for link in arm.extended.urdf.robot.links}
        infos = arm.extended.flexible
        self.beam = beam
        inertias = [
            self._section_inertia(i, info.link, links[info.link].inertial)
            for i, info in enumerate(infos)
        ]
        self.section_inertia = np.array(inertias).reshape(len(infos), 3, 3)
        self.segmented = seg = self._segmented(k)
        with seg.lock:  # runs its engine
            self.consistent_mass = ConsistentMass.build(beam.beams, seg, self.section_inertia)
        self.model = model = seg.model
        self.engine: Engine = seg.engine
        self.z_q, self.z_v = seg.z_q, seg.z_v
        theta_joints = [model.getJointId(name) for name in arm.joint_names]
        self.theta_v = np.array([model.joints[j].idx_v for j in theta_joints], dtype=int)
        self.theta_q = np.array([model.joints[j].idx_q for j in theta_joints], dtype=int)
        self.compliant = np.asarray(seg.compliant, dtype=int)
        self.joint_stiffness = seg.joint_stiffness
        self.continuous_compliant = [
            arm.joint_names[c] for c in self.compliant if model.joints[theta_joints[c]].nq == 2
        ]
        self._index_cache: dict[tuple[int, ...], tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        # those of the compliant joints (the modes' and the simulation's), with no key to make
        self._compliant_indices = self._indices_of(tuple(int(c) for c in self.compliant))
        self.x_v = self._compliant_indices[0]
        self.coordinates = tuple(arm.joint_names[c] for c in self.compliant) + tuple(
            model.names[int(j)] for j in seg.segment_joints.ravel()
        )
        self.tip_frame_id = model.getFrameId(arm.tip_frame)
        with seg.lock:
            self.length = self._length()
        base_frame = model.frames[model.getFrameId(arm.base_frame)]
        self.base_inverse = base_frame.placement.inverse()  # world → O0 (O0 is fixed)
        self.base_inverse_matrix = self.base_inverse.homogeneous
        self._planar = arm.dofs == "planar"
        self.linear_stiffness = self._linear_stiffness() if self._planar else None
        self._check_inertia(len(theta_joints))

    # ------------------------------------------------------------------ set-up helpers
    def _segmented(self, k: int) -> SegmentedBeams:
        """The segmented model of k segments, with the rotary inertia, from the beam model.

        Raises:
            InvalidOptionError: The arm has mimic joints that follow a joint of θ.
        """
        seg = self.beam.segmented_beams(k, self.section_inertia)
        if seg.moving_mimic_joints:  # their motion with θ is not in the velocities here
            raise InvalidOptionError(
                f"vibration of an arm with mimic joints that follow a joint of theta "
                f"({', '.join(seg.moving_mimic_joints)}) is not modelled: their inertia "
                "would be missing from the joints they follow"
            )
        return seg

    def _linear_stiffness(self) -> np.ndarray:
        """The planar springs' constant matrix on x (they are linear in x)."""
        seg = self.segmented
        nc = self.compliant.size
        K = np.zeros((nc + self.z_v.size,) * 2)
        if nc:
            K[range(nc), range(nc)] = np.asarray(seg.joint_stiffness)[self.compliant]
        K[nc:, nc:] = seg.springs(np.zeros(self.z_v.size))[1]
        return K

    def _check_inertia(self, n: int) -> None:
        """Refuse a singular joint-space inertia of the segments at θ = 0 (n joints)."""
        seg = self.segmented
        with seg.lock:
            M = self.inertia(seg.configuration(np.zeros(n)), self.compliant)
        if np.linalg.eigvalsh(M).min() <= 1e-14 * np.abs(M).max():
            raise SingularityError(
                "the joint-space inertia of the segments is singular (a segment without "
                "mass or rotary inertia): vibration cannot be modelled"
            )

    def _length(self) -> float:
        """The longest flexible link [m]; without one, the tip's reach at θ = 0 (or 1 m)."""
        lengths = self._arm.link_lengths
        if len(lengths):
            return float(np.max(lengths))
        seg = self.segmented
        q = seg.configuration(np.zeros(len(self._arm.joint_names)))
        self.engine.kinematics(q)
        base = self.model.frames[self.model.getFrameId(self._arm.base_frame)]
        reach = float(
            np.linalg.norm(
                self.engine.frame_placement(self.tip_frame_id).translation
                - self.engine.frame_placement(self.model.getFrameId(base.name)).translation
            )
        )
        return reach if reach > 0 else 1.0

    def _section_inertia(self, i: int, link: str, inertial: object) -> np.ndarray:
        """Rotary inertia I_s of link i's cross-sections in O_i^I axes (class docstring)."""
        arm, beams = self._arm, self.beam.beams
        src = arm.model
        info = arm.extended.flexible[i]
        weight = beams.link_weights[i]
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
        section = beams.sections[link]
        Rb = beams.beam_rotations[i]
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
            stacklevel=outside_stacklevel(),
        )
        return np.asarray(Rb @ I_b @ Rb.T)

    # ------------------------------------------------------------------ state
    @property
    def arm(self) -> ArmModel:
        """The arm."""
        return self._arm

    @property
    def data(self) -> pin.Data | None:
        """The ``pinocchio.Data`` of :attr:`engine` where it has one (small models), else None."""
        return self.segmented.data

    @property
    def lock(self) -> threading.RLock:
        """The lock of :attr:`segmented`, held while :attr:`engine` and the load are in use.

        :func:`~semiflex_pin.dynamics.modal.natural_modes` and
        :func:`~semiflex_pin.dynamics.simulation.run_simulation` hold it for their whole
        run; code of its own that calls :meth:`set_load` and Pinocchio on :attr:`model`
        from several threads holds it likewise (:mod:`semiflex_pin.threads`).
        """
        return self.segmented.lock

    def set_load(self, payload: float | Payload) -> None:
        """Gravity of ``arm.model`` and the payload on the model (both read at each call).

        Args:
            payload: Mass at the tip frame [kg] or a :class:`~semiflex_pin.Payload` body
                (checked by the caller: :meth:`SegmentedBeams.check_payload`).
        """
        self.model.gravity = self._arm.model.gravity
        self.segmented.set_payload(payload)

    def bind(self, loads: object) -> tuple[SegmentLoad, ...]:
        """External wrenches bound to frames of :attr:`model` (:meth:`SegmentedBeams.bind`)."""
        return self.segmented.bind(loads)

    def configuration(self, theta: np.ndarray, z: np.ndarray) -> np.ndarray:
        """``q`` of :attr:`model` from joint angles θ (n,) [rad] and coordinates z (d,)."""
        return self.segmented.configuration(theta, z)

    def place(self, theta: np.ndarray, x: np.ndarray) -> np.ndarray:
        """``q`` of :attr:`model` at the motor angles θ (n,) [rad] and the coordinates x.

        The compliant joints' link side at θ + Δθ (the first entries of x), then z.
        """
        nc = self.compliant.size
        link = np.array(theta, dtype=float)
        link[self.compliant] += x[:nc]
        return self.segmented.configuration(link, x[nc:])

    def equilibrium(
        self, theta: ArrayLike, payload: object = 0.0, loads: object = ()
    ) -> Equilibrium:
        """The static equilibrium (:meth:`SegmentedBeams.equilibrium`), the load set here too.

        Args:
            theta: Joint angles, shape (n,) [rad] (the motor side of compliant joints).
            payload: Mass at the tip frame [kg], >= 0, or a :class:`~semiflex_pin.Payload`.
            loads: External wrenches (:class:`~semiflex_pin.Wrench`).
        """
        eq = self.segmented.equilibrium(
            cast("np.ndarray", theta), payload, cast("Sequence[Wrench]", loads or ())
        )
        self.set_load(eq.payload_body)
        return eq

    def state(self, eq: Equilibrium) -> np.ndarray:
        """The coordinates x (Δθ of the compliant joints, z) of an equilibrium, flat."""
        return np.concatenate([eq.joint_deflection[self.compliant], eq.z.ravel()])

    # ------------------------------------------------------------------ matrices
    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """Joint-space inertia M(q) of :attr:`model`, (nv, nv) [kg, kg·m, kg·m²] (CRBA)."""
        M = self.engine.mass_matrix(q)
        return np.triu(M) + np.triu(M, 1).T

    def inertia(self, q: np.ndarray, joints: ArrayLike = ()) -> np.ndarray:
        """The rows and columns of :meth:`mass_matrix` of :meth:`coordinate_rows`.

        Args:
            q: Configuration of :attr:`model`.
            joints: Indices in θ of the joints whose rows come first (e.g.
                :attr:`compliant`), or True for every joint; empty or False: the virtual
                joints alone.

        Returns:
            (d, d) on the virtual joints, or (j + d, j + d) with ``joints``.
        """
        return self.engine.mass_matrix(q).take(self._indices(joints)[1])

    def springs(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Spring force ∂U/∂z (d,) and stiffness ∂²U/∂z² (d, d): :meth:`SegmentedBeams.springs`."""
        return self.segmented.springs(np.asarray(z, dtype=float).ravel())

    def tangent(
        self, q: np.ndarray, joints: ArrayLike = (), loads: tuple[SegmentLoad, ...] = ()
    ) -> np.ndarray:
        """Tangent stiffness at q [N/m, N, N·m/rad]: springs' Hessian + ∂τ/∂q.

        τ is the static torque: gravity (the engine's
        :meth:`~semiflex_pin.core.engine.Engine.gravity_derivatives` at q, load as set) and
        the wrenches
        (:meth:`SegmentedBeams.static_torque`, their stiffness included). The joints'
        own springs are not in it (the caller adds them).

        Args:
            q: Configuration of :attr:`model`.
            joints: Indices in θ of the joints whose rows and columns come first (True:
                every joint).
            loads: Bound wrenches.

        Returns:
            (d, d) on the virtual joints, or (j + d, j + d) with ``joints``; symmetric
            (its symmetric part) without wrenches, as it is with them (a follower load or
            a spatial dead torque makes it unsymmetric).
        """
        rows, _, square = self._indices(joints)
        if loads:
            dg = self.segmented.static_torque(q, loads)[1]
        else:
            dg = self.engine.gravity_derivatives(q)[1]
        K = dg.take(square)
        n = rows.size - self.z_v.size
        K[n:, n:] += self.segmented.springs(q[self.z_q])[1]
        return K if loads else 0.5 * (K + K.T)

    def _indices(self, joints: ArrayLike | bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`coordinate_rows` r of ``joints`` and flat indices into (nv, nv) matrices.

        Returns:
            ``(r, upper, square)``: ``upper`` (d, d) the flat index of (min(r_a, r_b),
            max(r_a, r_b)) (CRBA fills the upper triangle of the whole matrix),
            ``square`` (d, d) that of (r_a, r_b). Kept per set of joints.
        """
        if joints is self.compliant:
            return self._compliant_indices
        return self._indices_of(tuple(int(j) for j in self.joint_indices(joints)))

    def _indices_of(self, key: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`_indices` of the joints ``key`` (indices in θ), made once."""
        found = self._index_cache.get(key)
        if found is None:
            r = np.concatenate([self.theta_v[list(key)], self.z_v]).astype(int)
            nv = self.model.nv
            upper = np.minimum.outer(r, r) * nv + np.maximum.outer(r, r)
            found = (r, upper, r[:, None] * nv + r[None, :])
            for array in found:
                array.flags.writeable = False
            self._index_cache[key] = found
        return found

    def coordinate_rows(self, joints: ArrayLike = ()) -> np.ndarray:
        """Indices in ``v`` of the virtual joints, after those of ``joints`` (indices in θ).

        Kept per set of joints, read-only.
        """
        return self._indices(joints)[0]

    def joint_indices(self, joints: ArrayLike | bool) -> np.ndarray:
        """Indices in θ of ``joints``: indices as given, True every joint, False none."""
        if isinstance(joints, (bool, np.bool_)):
            return np.arange(self.theta_v.size if joints else 0)
        return np.asarray(joints, dtype=int).ravel()

    def dynamic_inertia(self, q: np.ndarray) -> np.ndarray:
        """The inertia on the coordinates x (:attr:`x_v`) at q: :meth:`inertia`."""
        return self.inertia(q, self.compliant)

    def dynamic_tangent(self, q: np.ndarray, loads: tuple[SegmentLoad, ...] = ()) -> np.ndarray:
        """The tangent stiffness on x at q: :meth:`tangent` plus the compliant joints' k."""
        K = self.tangent(q, self.compliant, loads)
        nc = self.compliant.size
        if nc:
            K[range(nc), range(nc)] += np.asarray(self.joint_stiffness)[self.compliant]
        return K

    def external_forces(self, q: np.ndarray, loads: tuple[SegmentLoad, ...]) -> list[pin.Force]:
        """The wrenches at q as Pinocchio's ``fext`` (:func:`~.nonlinear.joint_forces`).

        Runs the forward kinematics of q first when a wrench is in world axes.
        """
        if not all(load.local for load in loads):
            self.engine.kinematics(q)
        return joint_forces(self.engine, loads)[0]

    def energy(
        self, theta: np.ndarray, x: np.ndarray, theta_dot: np.ndarray, x_dot: np.ndarray
    ) -> float:
        """Kinetic + gravity + spring energy at a state [J] (load as set).

        The springs are the segments' and the compliant joints' ½·k·Δθ²; the work of
        external wrenches is not in it.

        Args:
            theta: Motor angles (n,) [rad].
            x: The coordinates (Δθ of the compliant joints, z) [rad, m].
            theta_dot: Motor rates (n,) [rad/s].
            x_dot: The rates of x [rad/s, m/s].
        """
        x = np.asarray(x, dtype=float).ravel()
        q = self.place(theta, x)
        v = np.zeros(self.model.nv)
        v[self.theta_v] = theta_dot
        v[self.x_v] += x_dot
        T = self.engine.kinetic_energy(q, v)
        V = self.engine.potential_energy(q)
        return float(T + V + self.spring_energy(x))

    def spring_energy(self, x: np.ndarray) -> float:
        """The springs' energy U(x) [J] (:meth:`SegmentedBeams.joint_spring_energy`)."""
        return self.segmented.joint_spring_energy(x)

    def spring_force(self, x: np.ndarray) -> np.ndarray:
        """The springs' force ∂U/∂x [N, N·m] (:meth:`SegmentedBeams.joint_spring_force`)."""
        return self.segmented.joint_spring_force(x)


# ---------------------------------------------------------------------- the cache
#: Dynamic models kept per arm (in its layout's cache): the last few beam models' ones.
KEPT_DYNAMICS = 4


class _Kept:
    """The dynamic models of an arm's beam models, the last :data:`KEPT_DYNAMICS` built.

    Keyed on the beam model object itself (held here, so it cannot be freed and its id
    reused while its entry lives) and the number of segments.
    """

    def __init__(self) -> None:
        self.entries: list[tuple[BeamLinks, int, SegmentedDynamics]] = []
        self.lock = new_lock()

    def get(self, beam: BeamLinks, k: int) -> SegmentedDynamics:
        with self.lock:  # one build per beam model and k, whichever thread asks first
            for entry in self.entries:
                if entry[0] is beam and entry[1] == k:
                    return entry[2]
            dyn = SegmentedDynamics(beam, k)
            self.entries = [*self.entries, (beam, k, dyn)][-KEPT_DYNAMICS:]
            return dyn


def beam_of(arm_or_beam: object) -> BeamLinks:
    """The beam model of an arm (attached) or the beam model itself.

    A beam model is any :class:`~semiflex_pin.deflection.base.BeamLinks` (the linear
    :class:`~semiflex_pin.deflection.BeamModel`, the
    :class:`~semiflex_pin.deflection.NonlinearBeamModel`).

    Raises:
        InvalidOptionError: No beam model attached, or another deflection model.
    """
    if isinstance(arm_or_beam, BeamLinks):
        return arm_or_beam
    if isinstance(arm_or_beam, ArmModel):
        model = arm_or_beam.deflection_model
        if model is None:
            raise InvalidOptionError(
                "no deflection model attached: call "
                "arm.set_deflection_model(sf.BeamModel(...)) first"
            )
        if not isinstance(model, BeamLinks):
            raise InvalidOptionError(
                f"vibration needs a BeamModel attached to the arm (sections and materials "
                f"of the links), got {model!r}"
            )
        return model
    raise InvalidOptionError(f"expected a FlexibleArm or a BeamModel, got {arm_or_beam!r}")


def _check_beam(beam: object, segments: int) -> int:
    """Refuse a beam model whose vibration cannot be modelled; return the segments k.

    Raises:
        InvalidOptionError: ``beam`` not a beam model (:class:`BeamLinks`), without its arm
            or its links' weight.
        ParameterError: ``segments`` not an integer >= 1, a flexible link without mass
            or with its centre of mass beyond its ends.
    """
    if not isinstance(beam, BeamLinks):
        raise InvalidOptionError(
            f"vibration needs a BeamModel (sections and materials of the links), got {beam!r}"
        )
    if not beam.beams.include_self_weight:
        raise InvalidOptionError(
            "vibration needs the links' mass on their segments: build the BeamModel "
            "with include_self_weight=True"
        )
    k = check_segments(segments)
    arm = beam.beams.arm
    if arm is None:  # a BeamModel unpickled without its arm
        raise InvalidOptionError(f"vibration needs a BeamModel with its arm, got {beam!r}")
    links = {link.name: link for link in arm.extended.urdf.robot.links}
    for i, info in enumerate(arm.extended.flexible):
        inertial = links[info.link].inertial
        if inertial is None or not inertial.mass or float(inertial.mass) <= 0:
            raise ParameterError(
                f"flexible link {info.link!r} has no <inertial> with a mass > 0 in the "
                "URDF: its vibration needs its mass [kg] and inertia [kg·m²]"
            )
        if beam.beams.link_weights[i].uniform == 0.0:
            raise ParameterError(
                f"flexible link {info.link!r} has its centre of mass beyond its ends "
                "(its whole mass sits rigidly at one end): its segments carry no mass, "
                "so its vibration cannot be modelled"
            )
    return k


def dynamics_of(arm_or_beam: object, segments: int | None = None) -> SegmentedDynamics:
    """The :class:`SegmentedDynamics` of an arm's beam model (the last few are kept).

    Kept in the arm's cache (``arm.layout.memo``), keyed on the beam model object and
    ``segments``: the last :data:`KEPT_DYNAMICS` built for the arm's beam models.

    Args:
        arm_or_beam: A :class:`~semiflex_pin.arm.FlexibleArm` with a BeamModel attached,
            or the BeamModel.
        segments: Segments per link; None: the beam model's ``segments`` (8 by default).

    Raises:
        InvalidOptionError: No beam model.
        ParameterError: A bad ``segments``, a flexible link without mass.
    """
    beam = beam_of(arm_or_beam)
    k = beam.segments if segments is None else check_segments(segments)
    return beam.beams.arm.layout.memo(("dynamics",), _Kept).get(beam, k)
