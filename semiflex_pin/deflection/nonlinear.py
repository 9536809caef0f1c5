"""Geometrically nonlinear beam statics: each flexible link as a chain of co-rotating segments.

:class:`SegmentedBeams` is the solver of :class:`~semiflex_pin.deflection.NonlinearBeamModel`
(``BeamModel(..., nonlinear=True, segments=k)``) and of the dynamics.
Every flexible link becomes k straight beam segments of length h = L/k along its axis, each
a *linear* beam (the compliance of :func:`~semiflex_pin.deflection.beam_compliance` for a
segment of length h) in its own frame, which moves with everything before it: the link's
virtual deflection joints repeated k times on a private copy of the Pinocchio model. The
static equilibrium K·z = −g(θ, z) of that model (springs K on the virtual joints z, g the
generalised gravity of all bodies and the payload in the deformed configuration, gravity
keeping its direction) is found by Newton's method with the analytic tangent K + ∂g/∂z from
``pinocchio.computeGeneralizedGravityDerivatives``, with load stepping where a full step
fails. Its result is given back as the deflection rows of the original arm: for each link
the exact transform from O_i^I to the deformed link end, so exact forward kinematics of
the original arm with those rows puts the tip where the segmented model has it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from concurrent.futures import Executor
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin
from scipy.linalg.lapack import dpotrs as _dpotrs

from ..core.engine import Engine, check_kind, make_engine
from ..core.loads import (
    Payload,
    Wrench,
    arm_gravity,
    as_payload,
    batch_payloads,
    bind_wrenches,
    planar_payload,
)
from ..exceptions import InvalidOptionError, ParameterError, ShapeError
from ..memory import check_memory, engine_bytes, uses_data
from ..threads import new_lock, restore_state, state_without
from ..urdf import BLOCKS, ROW_ORDER
from ..validation import Workers, as_array, check_workers, is_plain, real_number
from .base import check_thetas
from .compliance import beam_compliance
from .link_ends import LinkEnds
from .lumping import BLOCK_AT, check_segments, lumps_inertia, segment_lumps
from .newton import (
    LOOSE_TOLERANCE,
    STEP_TOLERANCE,
    StaticProblem,
    last_tangent,
    solve_equilibrium,
)
from .segments import (
    Riders,
    SegmentedTopology,
    beam_riders,
    block_compliance,
    block_stiffness,
    body_placement,
    mimic_copy,
    segmented_model,
)
from .springs import BlockSprings
from .workers import (
    run_on_executor,
    run_parallel,
)

if TYPE_CHECKING:
    from .beams import ArmBeams


__all__ = [
    "PREDICTED_STEP",
    "Equilibrium",
    "SegmentLoad",
    "SegmentedBeams",
    "joint_forces",
]

#: Largest joint step from a warm start [rad] (any joint) that :meth:`SegmentedBeams.predicted`
#: extrapolates over; beyond it the start's own unknowns are Newton's start.
PREDICTED_STEP = 0.1


@dataclass(frozen=True)
class Equilibrium:
    """A static equilibrium of the segmented model.

    Attributes:
        theta: Joint angles, shape (n,) [rad] (the motor side of compliant joints).
        payload: Mass of the payload at the tip frame [kg].
        z: Virtual-joint coordinates, shape (m, k, b) [m, rad]: link, segment (base to tip),
            joint of the block in chain order (``urdf.BLOCKS``).
        q: Configuration of :attr:`SegmentedBeams.model` at the equilibrium (compliant
            joints at θ + Δθ).
        iterations: Newton iterations in all load steps.
        load_steps: Load increments taken (1: the full load at once).
        joint_deflection: Δθ of each joint, shape (n,) [rad, m] (zeros where rigid).
        body: The payload as a :class:`~semiflex_pin.Payload` with a centre of mass or an
            inertia, or None (a point mass of ``payload``).
        loads: The external wrenches it is under (bound to :attr:`SegmentedBeams.model`).
        tangent: What a warm start from it predicts with (:meth:`SegmentedBeams.predicted`):
            the upper Cholesky factor of the Newton tangent ∂F/∂z (nz, nz) of the last
            iteration and ∂F/∂θ (nz, n) there; None where the solve has none (loads,
            compliant or mimic joints, or a tangent not factored by Cholesky).
        exact: Newton's last step met :data:`~.newton.STEP_TOLERANCE` (False: a warm start
            solved to a looser ``tolerance``, :meth:`SegmentedBeams.equilibrium`).
    """

    theta: np.ndarray
    payload: float
    z: np.ndarray
    q: np.ndarray
    iterations: int
    load_steps: int
    joint_deflection: np.ndarray = field(default_factory=lambda: np.zeros(0))
    body: Payload | None = None
    loads: tuple[SegmentLoad, ...] = ()
    tangent: tuple[np.ndarray, np.ndarray] | None = field(default=None, repr=False, compare=False)
    exact: bool = field(default=True, compare=False)

    @property
    def payload_body(self) -> float | Payload:
        """The payload as :meth:`SegmentedBeams.set_payload` takes it (a mass or a body)."""
        return self.payload if self.body is None else self.body


@dataclass(frozen=True)
class SegmentLoad:
    """An external wrench bound to a frame of :attr:`SegmentedBeams.model`.

    Attributes:
        frame: Frame id in the segmented model.
        local: Expressed in the frame's axes (a follower load), else in the world frame
            (a dead load).
        force: (3,) or (N, 3) one row per configuration [N].
        torque: (3,) or (N, 3) [N·m].
        label: The wrench's repr, for messages.
    """

    frame: int
    local: bool
    force: np.ndarray
    torque: np.ndarray
    label: str

    def row(self, index: int) -> SegmentLoad:
        """The load of configuration ``index`` (itself when it is one for all)."""
        if self.force.ndim == 1:
            return self
        return SegmentLoad(
            self.frame, self.local, self.force[index], self.torque[index], self.label
        )

    def take(self, rows: np.ndarray) -> SegmentLoad:
        """The loads of some configurations of a batch (itself when it is one for all)."""
        if self.force.ndim == 1:
            return self
        return SegmentLoad(self.frame, self.local, self.force[rows], self.torque[rows], self.label)


class SegmentedBeams:
    """The flexible links of an arm's beams (:class:`~.beams.ArmBeams`) as k segments each.

    **Model.** :attr:`model` is built with Pinocchio's API from ``arm.model``: every joint
    and frame is copied, and the deflection block of each flexible link (length L, axis u
    from the link's frame to O_i^I) is replaced by k blocks of the same virtual joints, one
    per segment of length h = L/k, at :data:`BLOCK_AT` = 2/3 of the segment: segment s runs
    from its start, rigidly 2h/3 along u to its block, then rigidly h/3 to its end, where
    segment s + 1 starts. Segment frames have the orientation of O_i^I (undeformed) and the
    block joints are the link's (δx, δy, dφ) or (δx, δy, δz, dφ, dβ, dψ) of ``urdf.BLOCKS``;
    whatever the original block carried (the next joint, fixed bodies, frames such as the
    tip and ``<link>_actual``) hangs from the last segment's end. A block has the
    stiffness K = C_b⁻¹, C_b = S⁻¹·C(h)·S⁻ᵀ the segment's tip compliance C(h) in O_i^I
    (rotated from the beam frame as in the linear model; planar arms keep the in-plane
    rows) moved from the segment's end to the block (S: the rigid lever of length h/3),
    so that the linear response of every segment is exactly the beam's. nv of the model is
    n + m·k·b (b = 3 planar, 6 spatial). Its rigid-body algorithms run on :attr:`engine`
    (:mod:`semiflex_pin.core.engine`): Pinocchio's with one ``pinocchio.Data`` while that
    Data is small (it grows as nv³: up to nv = 126), the project's own O(nv²) recursions
    beyond (the rig at k = 64, nv = 386).

    **Mass.** With ``include_self_weight`` the link's URDF mass m leaves the rigid body of
    its joint and is spread as the linear model spreads it (the beams'
    :attr:`~semiflex_pin.deflection.beams.ArmBeams.link_weights`, a
    :class:`~semiflex_pin.deflection.LinkWeight`), so that the total mass and the centre of
    mass stay the URDF's: with a the axial position of the centre of mass and e its offset
    from the axis, a fraction f = 2·min(a, L − a)/L is uniform along the axis and the rest,
    (1 − f)·m, is a point mass at the end nearer to the centre of mass (x = L if a > L/2,
    else x = 0); all of it sits at the lateral offset e. (A centre of mass beyond an end
    puts all of m there, rigidly.) The uniform part of each segment is lumped as two equal
    point masses at h/6 from either end: the one near the segment's start rides on the body
    before the segment's block, the other (beyond the block) on the body after it. A
    segment's end then carries half its weight and the fixed-end moment w·h²/12, which makes
    the segment's linear response to its own weight exactly the uniform-load formula. The
    lateral offset e (a distributed moment e × w) acts through the lumps' offsets: the
    lumps on the body between blocks s and s + 1 sit at e·w_s/n_s (:func:`moment_weights`,
    n_s their share of a segment's lumps), which makes its linear response exact for
    k >= 2; k = 1 leaves −1/4 of the deflection the offset causes. So for any k (k >= 2 with
    a lateral offset) the small-load limit of the model is the linear beam model's.
    :meth:`mass_points` lists the lumps. The lumps are point masses: by default the model
    has no rotary inertia (statics need none); ``section_inertia`` gives each link's
    sections a rotary inertia I_s, of which every lump of share w of the link's mass
    carries w·I_s (it changes no gravity term, so the equilibria stay the same). Mass and
    centre of mass are the URDF's; the inertia about the centre of mass is I_s plus the
    lumps' own, :meth:`lumped_inertia` (dynamics: :mod:`semiflex_pin.dynamics`). Without
    ``include_self_weight`` the link's body stays rigid on its joint: its weight loads the
    links before it, not the link itself. The payload is a point mass at the tip frame,
    added to that frame's body at each call (:meth:`set_payload`).

    **Statics.** Gravity is ``arm.model.gravity``, read at each call (dead loads). The
    equilibrium is the stationary point of the total potential U(z) + V(θ, z), with
    U = ½·Σ eᵀ·K·e the springs' energy on the segments' strains e (:meth:`strain`: z
    itself for planar blocks; spatial blocks use the rotation vector of their Euler angles
    to second order) and V the potential of gravity: ∇U(z) + g(θ, z) = 0, g the
    generalised gravity on the virtual joints (K·z = −g for planar arms). It is solved by
    Newton with the tangent ∇²U + ∂g/∂z (Pinocchio's analytic derivatives) from z = 0,
    the full load first, halving the load increment
    when a step fails (no convergence in :data:`MAX_ITERATIONS`, divergence, or an
    equilibrium whose tangent is not positive definite, i.e. unstable) and doubling it
    after a success; below :data:`MIN_LOAD_STEP` it gives up.

    Attributes:
        beams: The beams (:class:`~semiflex_pin.deflection.beams.ArmBeams`: sections,
            materials, weights, joint stiffness); None in a copy pickled alone.
        segments: k, segments per flexible link.
        model: The segmented Pinocchio model (private to this object), with the frames of
            ``arm.model`` (deformed with the links; ``<link>_ideal`` stays undeformed).
        engine: Its rigid-body engine (:func:`~semiflex_pin.core.engine.make_engine`),
            created once; change the model's bodies through it
            (:meth:`~semiflex_pin.core.engine.Engine.set_inertia`).
        lock: Held while :attr:`engine` and the payload body of :attr:`model` are in use:
            every public call takes it, so that threads may share the solver
            (:mod:`semiflex_pin.threads`); hold it around :meth:`set_payload` and the
            Pinocchio calls that follow it.
        stiffness: (m, b, b) stiffness of one segment's block per link, on its
            :meth:`strain`, chain order [N/m, N, N·m/rad].
        segment_joints: (m, k, b) joint ids of the segment blocks in :attr:`model`.
        segment_frames: (m, k + 1) frame ids in :attr:`model` of each link's centreline
            points: ``<link>_start`` (the link's start, oriented as its undeformed O_i^I)
            and ``<link>_seg<s>_end`` (the end of segment s, s = 1..k, same orientation
            when undeformed); the last one is the deformed link end O_i^a.
        carriers: (m,) joint of :attr:`model` that carries each link (the parent of its
            first block): body 0 of :meth:`mass_points`.
        z_q: (m·k·b,) indices of the virtual coordinates in ``q``, in the order of
            ``Equilibrium.z.ravel()``.
        z_v: The same in the velocity vector.
        payload_joint: Joint of :attr:`model` whose body carries the payload (the tip
            frame's); its inertia holds the payload of the last call.
        section_inertia: (m, 3, 3) rotary inertia I_s of each link's sections in O_i^I
            axes [kg·m²] (zeros by default).
        moving_mimic_joints: The mimic joints that follow a joint of θ: :attr:`model`
            holds every mimic joint as a joint of its own (Pinocchio's gravity derivatives
            take no mimic joint), set by :meth:`set_theta`; the statics couple them to the
            joint they follow (∂τ/∂θ, the compliant joints' equilibrium), a velocity of
            :attr:`model` does not.
    """

    def __init__(
        self,
        beams: ArmBeams,
        segments: int = 8,
        section_inertia: np.ndarray | None = None,
        engine: str | None = None,
    ) -> None:
        """Build the segmented model of an arm's beams.

        Args:
            beams: The beams (:class:`~semiflex_pin.deflection.beams.ArmBeams`: the arm,
                sections, materials, ``timoshenko``, the links' weights, the joints'
                stiffness), e.g. a beam model's ``beams``.
            segments: Segments per flexible link, an integer >= 1.
            section_inertia: None (point masses only), or (m, 3, 3) the rotary inertia
                of each flexible link's sections about the centre of mass, in O_i^I axes
                [kg·m²], spread over the link's lumps by their share of its mass.
            engine: The rigid-body engine, ``"pinocchio"`` or ``"world"``
                (:func:`~semiflex_pin.core.engine.make_engine`); None: chosen by size
                (:func:`~semiflex_pin.core.engine.engine_kind`).

        Raises:
            ParameterError: ``segments`` not an integer >= 1.
            InvalidOptionError: A planar arm whose link bends out of its plane (the beam
                frame couples the in-plane rows with out-of-plane loads), or an unknown
                ``engine``.
            ShapeError: ``section_inertia`` not of shape (m, 3, 3).
        """
        self.beams = beams
        self.segments = k = check_segments(segments)
        arm = beams.arm
        self._dofs = dofs = arm.dofs
        block = BLOCKS[dofs]
        chain = tuple(suffix for suffix, _, _ in block)
        self._rows_in_chain = np.array([chain.index(r) for r in ROW_ORDER[dofs]])
        infos = arm.extended.flexible
        self._check_size(len(infos) * len(block), engine)
        self._set_section_inertia(section_inertia, len(infos))
        self._link_geometry(len(block))
        robot = arm.extended.urdf.robot
        urdf_links = {link.name: link for link in robot.links}
        riders = beam_riders(
            arm.model,
            infos,
            urdf_links,
            {joint.name: joint.parent for joint in robot.joints},
            k,
            self._start,
            self._h,
            self._u,
            self._parent,
        )
        topology = self._topology(block, riders)
        self._body_plan = self._plan_bodies(topology, riders, urdf_links)
        new = topology.model
        for jn, Y in enumerate(self._body_inertias(new.njoints)):
            if jn > 0:
                new.inertias[jn] = Y
        self.model = new
        self.engine: Engine = make_engine(new, engine)
        #: Held while :attr:`engine` and the payload body of :attr:`model` are in use.
        self.lock = new_lock()
        #: The last gravity of a plain call: (the arm's, as an array, as a Motion).
        self._last_gravity: tuple[list[float], np.ndarray, pin.Motion] | None = None
        self._index_maps(block)
        self._compliant_setup(topology.joint_map)

    def _check_size(self, per_segment: int, engine: str | None) -> None:
        """Refuse an unknown engine and a model too large for the memory.

        Args:
            per_segment: Virtual joints that each further segment of every link adds to nv.
            engine: The engine asked for (None: chosen by size).
        """
        k, nv = self.segments, self.beams.arm.model.nv + per_segment * (self.segments - 1)
        check_kind(engine)
        with_data = uses_data(nv) if engine is None else engine == "pinocchio"
        grows = "its pinocchio Data grows as nv³" if with_data else "its engine grows as nv²"
        check_memory(
            engine_bytes(nv, with_data),
            f"the segmented model of {k} segments per flexible link (nv = {nv}; {grows})",
            f"fewer segments (each adds {per_segment} to nv)",
        )

    def _set_section_inertia(self, section_inertia: np.ndarray | None, m: int) -> None:
        """Set :attr:`section_inertia` from the argument of the constructor (checked)."""
        if section_inertia is None:
            self.section_inertia = np.zeros((m, 3, 3))
        else:
            self.section_inertia = np.array(section_inertia, dtype=float)
            if self.section_inertia.shape != (m, 3, 3):
                raise ShapeError(
                    f"section_inertia must have shape ({m}, 3, 3) [kg·m²] (one per flexible "
                    f"link), got {self.section_inertia.shape}"
                )

    def _link_geometry(self, nb: int) -> None:
        """Per flexible link: the geometry of its axis and its segments' block stiffness.

        Sets :attr:`stiffness` and the segment length ``_h``, the axis ``_u`` in O_i^I,
        segment 1's start frame ``_start`` in its parent joint frame, the source joint
        ``_parent`` carrying the link and the segment end ``_tail`` in its block's frame.

        Args:
            nb: Joints of one segment's block.
        """
        beams, k = self.beams, self.segments
        arm = beams.arm
        src, infos, lengths = arm.model, arm.extended.flexible, arm.link_lengths
        m = len(infos)
        self.stiffness = np.zeros((m, nb, nb))
        self._h = lengths / k
        self._u = np.zeros((m, 3))  # axis in O_i^I
        self._start: list[pin.SE3] = []  # segment 1's start frame in its parent joint frame
        self._parent = np.zeros(m, dtype=int)  # source joint carrying the link
        self._tail: list[pin.SE3] = []  # segment end in its block's frame
        for i, info in enumerate(infos):
            j0 = src.getJointId(info.joints[0])
            parent = src.parents[j0]
            link_frame = src.frames[arm.frame_id(info.link)]
            ideal = src.jointPlacements[j0]  # O_i^I in the parent joint frame
            start = pin.SE3(ideal.rotation, link_frame.placement.translation)
            self._u[i] = ideal.rotation.T @ (ideal.translation - start.translation) / lengths[i]
            self._start.append(start)
            self._parent[i] = parent
            tail = (1.0 - BLOCK_AT) * self._h[i] * self._u[i]
            self._tail.append(pin.SE3(np.eye(3), tail))
            C, _ = beam_compliance(
                self._h[i],
                beams.sections[info.link],
                beams.materials[info.link],
                beams.timoshenko,
                name=f"link {info.link!r} (a segment of {k})",
            )
            self.stiffness[i] = block_stiffness(
                C, beams.beam_rotations[i], tail, self._dofs, self._rows_in_chain, info.link
            )

    def _topology(
        self, block: tuple[tuple[str, str, tuple[float, float, float]], ...], riders: Riders
    ) -> SegmentedTopology:
        """Build the segmented model's joints and frames; set the maps that name them.

        Args:
            block: One segment's block (:data:`~semiflex_pin.urdf.BLOCKS`).
            riders: The bodies fixed along the links (:func:`beam_riders`).

        Returns:
            The topology (:func:`segmented_model`); its model has the source bodies still.
        """
        arm = self.beams.arm
        src, infos = arm.model, arm.extended.flexible
        topology = segmented_model(
            src,
            infos,
            self.segments,
            block,
            self._start,
            self._h,
            self._u,
            self._tail,
            self._parent,
            riders,
        )
        self.segment_joints = topology.segment_joints
        self.segment_frames = topology.segment_frames
        self.carriers = topology.carriers
        self.riders = {src.frames[f].name: (infos[i].link, s) for i, s, _, f in riders.bodies}
        self._frame_map = topology.frame_map
        self._ideal_frames = {arm.frame_id(info.ideal_frame): info.link for info in infos} | {
            int(src.frames[arm.frame_id(info.ideal_frame)].parentFrame): info.link for info in infos
        }
        return topology

    def _plan_bodies(
        self, topology: SegmentedTopology, riders: Riders, urdf_links: dict[str, Any]
    ) -> list[tuple[int, np.ndarray | None, int, np.ndarray, float]]:
        """The plan of the segmented model's bodies (:meth:`_body_inertias` reads it).

        The source bodies, the flexible links' mass spread over the segments, the bodies
        fixed along a link on the segment they sit on.

        Args:
            topology: The segmented model's topology (:meth:`_topology`).
            riders: The bodies fixed along the links.
            urdf_links: URDF link name → link.

        Returns:
            (joint, dynamic parameters or None for a lump, link or -1, point, lump share).
        """
        beams = self.beams
        arm = beams.arm
        src, infos = arm.model, arm.extended.flexible
        identity = pin.SE3.Identity()
        plan: list[tuple[int, np.ndarray | None, int, np.ndarray, float]] = []
        nothing = np.zeros(3)
        for j, jn in topology.joint_map.items():
            if j > 0:
                Y = topology.link_end.get(j, identity).act(src.inertias[j])
                plan.append((jn, Y.toDynamicParameters(), -1, nothing, 0.0))
        for i, s, name, f in riders.bodies:
            Y = src.frames[f].placement.act(_urdf_inertia(urdf_links[name].inertial))
            base = int(self.carriers[i])
            body = int(self.segment_joints[i, s - 1, -1])
            moved = body_placement(self._start[i], self._h[i], self._u[i], s).actInv(Y)
            plan.append((base, -Y.toDynamicParameters(), -1, nothing, 0.0))
            plan.append((body, moved.toDynamicParameters(), -1, nothing, 0.0))
        for i, info in enumerate(infos):
            mass = beams.link_weights[i].mass
            if not mass > 0:  # no mass, or include_self_weight=False
                continue
            link_frame = src.frames[arm.frame_id(info.link)]
            Y = _urdf_inertia(urdf_links[info.link].inertial, mass)
            base = int(self.carriers[i])
            plan.append(
                (base, -link_frame.placement.act(Y).toDynamicParameters(), -1, nothing, 0.0)
            )
            plan.extend((jn, None, i, point, lump) for jn, point, lump in self.mass_points(i))
        return plan

    def _index_maps(self, block: tuple[tuple[str, str, tuple[float, float, float]], ...]) -> None:
        """The payload body, the indices of θ and z in :attr:`model`, the springs, the rows.

        Args:
            block: One segment's block (:data:`~semiflex_pin.urdf.BLOCKS`).
        """
        arm, new, k = self.beams.arm, self.model, self.segments
        src = arm.model
        m, nb = len(arm.extended.flexible), len(block)
        #: The tip frame's id in :attr:`model` (:meth:`tip_and_jacobian`).
        self.tip_frame_id = new.getFrameId(arm.tip_frame)
        tip = new.frames[self.tip_frame_id]
        self.payload_joint = tip.parentJoint
        self._tip_placement = tip.placement.copy()
        self._payload_point = tip.placement.translation.copy()
        self._payload_body = new.inertias[self.payload_joint].copy()
        #: The point mass that the payload joint's body holds ([kg]; None: a body).
        self._payload_set: float | None = 0.0
        base_frame = src.frames[arm.frame_id(arm.base_frame)]
        self._base_inv = base_frame.placement.inverse()  # world → O0 (O0 is fixed to it)
        self._theta_joints = [new.getJointId(name) for name in arm.joint_names]
        self._theta_shape = (len(self._theta_joints),)
        self._theta_q = np.array([new.joints[j].idx_q for j in self._theta_joints])
        self._theta_v = np.array([new.joints[j].idx_v for j in self._theta_joints])
        self._continuous = np.array([new.joints[j].nq == 2 for j in self._theta_joints])
        self._any_continuous = bool(self._continuous.any())
        ids = self.segment_joints.ravel()
        self.z_q = np.array([new.joints[int(j)].idx_q for j in ids], dtype=int)
        self.z_v = np.array([new.joints[int(j)].idx_v for j in ids], dtype=int)
        self._q0 = pin.neutral(new)
        self._zz = np.ix_(self.z_v, self.z_v)
        self._ztheta = np.ix_(self.z_v, self._theta_v)
        #: (nz, n) flat indices of ∂τ/∂θ's rows of z in a (nv, nv) C-ordered matrix.
        self._z_theta_flat = self.z_v[:, None] * new.nv + self._theta_v[None, :]
        self._springs = BlockSprings(self.stiffness, k, self._dofs)
        rot = [b for b, (_, jtype, _) in enumerate(block) if jtype == "revolute"]
        self._rot_z = np.zeros(ids.size, dtype=bool)
        self._rot_z.reshape(m, k, nb)[:, :, rot] = True
        self._zshape = (m, k, nb)
        # block-to-link-end offsets d_s = (k − s + 1 − ρ)·h·u of segment s = 1..k, (m, k, 3)
        steps = (k - BLOCK_AT - np.arange(k))[None, :, None]
        self._d = steps * (self._h[:, None] * self._u)[:, None, :]  # (m, k, 3)
        self._link_ends = LinkEnds(self._d, nb)  # the rows of z, code generated once

    def _compliant_setup(self, new_of: dict[int, int]) -> None:
        """The compliant joints: the unknowns x = (Δθ of the compliant joints, z).

        Args:
            new_of: Source joint → joint of :attr:`model`.
        """
        arm, new, k = self.beams.arm, self.model, self.segments
        infos = arm.extended.flexible
        nb = self._zshape[2]
        stiffness = self.beams.joint_stiffness
        n = len(self._theta_joints)
        self.joint_stiffness = None if stiffness is None else np.array(stiffness, dtype=float)
        compliant = (
            np.zeros(n, dtype=bool)
            if self.joint_stiffness is None
            else np.isfinite(self.joint_stiffness)
        )
        self.compliant = np.flatnonzero(compliant)
        nc, nz = self.compliant.size, self.z_v.size
        self._kc = np.zeros(nc) if self.joint_stiffness is None else self.joint_stiffness[compliant]
        self._x_v = np.concatenate([self._theta_v[self.compliant], self.z_v]).astype(int)
        revolute = np.array(
            [
                "JointModelP" not in new.joints[self._theta_joints[c]].shortname()
                for c in self.compliant
            ],
            dtype=bool,
        )
        self._x_angles = np.concatenate([revolute, self._rot_z])
        self._x_matrix = None  # planar: the constant Hessian of the springs on x
        if nc and self._dofs == "planar":
            self._x_matrix = np.zeros((nc + nz, nc + nz))
            self._x_matrix[range(nc), range(nc)] = self._kc
            self._x_matrix[nc:, nc:] = self._springs.matrix
        self._mimic_setup(new_of, nc + nz)
        self._groups = [
            (f"joint {arm.joint_names[c]!r}", np.array([a])) for a, c in enumerate(self.compliant)
        ] + [
            (f"link {info.link!r}", nc + np.arange(i * k * nb, (i + 1) * k * nb))
            for i, info in enumerate(infos)
        ]

    def _mimic_setup(self, new_of: dict[int, int], nx: int) -> None:
        """The mimic joints of the arm, independent in :attr:`model`, and how θ moves them.

        Each is set to scaling·θ_leader + offset (:meth:`set_theta`; a leader that is not a
        joint of θ stays at its neutral value). The map from θ rates to the model's
        velocity (:attr:`_theta_map`, the leader's column gets the mimic's scaling) enters
        ∂τ/∂θ; where a mimic follows a compliant joint, the unknowns' coupling of
        :class:`~semiflex_pin.deflection.newton.StaticProblem` (``_x_coupling``).
        """
        arm = self.beams.arm
        src, new = arm.model, self.model
        column = {int(q): c for c, q in enumerate(arm.layout.theta_q_indices)}
        neutral = arm.layout.neutral
        q_idx, v_idx, cols, gains, consts, moving = [], [], [], [], [], []
        for j in range(1, src.njoints):
            if src.joints[j].shortname() != "JointModelMimic" or j not in new_of:
                continue
            copy = mimic_copy(src, j)
            jn = new.joints[new_of[j]]
            col = column.get(copy.leader_q, -1)
            q_idx.append(jn.idx_q)
            v_idx.append(jn.idx_v)
            cols.append(max(col, 0))
            gains.append(copy.scaling if col >= 0 else 0.0)
            if col >= 0:
                moving.append(src.names[j])
            leader = 0.0 if col >= 0 else float(neutral[copy.leader_q])
            consts.append(copy.offset + copy.scaling * leader)
        self.moving_mimic_joints: tuple[str, ...] = tuple(moving)
        self._mimic_q = np.array(q_idx, dtype=int)
        self._mimic_v = np.array(v_idx, dtype=int)
        self._mimic_col = np.array(cols, dtype=int)
        self._mimic_gain = np.array(gains, dtype=float)
        self._mimic_const = np.array(consts, dtype=float)
        n = self._theta_v.size
        self._theta_map: np.ndarray | None = None
        self._x_coupling: np.ndarray | None = None
        if not self._mimic_gain.any():
            return
        self._theta_map = np.zeros((new.nv, n))
        self._theta_map[self._theta_v, np.arange(n)] = 1.0
        np.add.at(self._theta_map, (self._mimic_v, self._mimic_col), self._mimic_gain)
        position = {int(c): a for a, c in enumerate(self.compliant)}
        follows = [
            (v, position[int(c)], g)
            for v, c, g in zip(self._mimic_v, self._mimic_col, self._mimic_gain)
            if g != 0.0 and int(c) in position
        ]
        if follows:
            self._x_coupling = np.zeros((new.nv, nx))
            self._x_coupling[self._x_v, np.arange(nx)] = 1.0
            for v, a, g in follows:
                self._x_coupling[v, a] += g

    def _body_inertias(self, njoints: int) -> list[pin.Inertia]:
        """The bodies of the model's joints (index 0: unused) with :attr:`section_inertia`.

        Summed as dynamic parameters in the order of the plan made at set-up: the source
        bodies, the riders moved to their segments, each link's mass off its carrier and
        its lumps on (each lump of mass w·m with w·I_s, I_s in the carrier's axes on the
        carrier, O_i^I on the segments); a body below 1e-12 of the largest mass is none.
        """
        params = {jn: np.zeros(10) for jn in range(njoints)}
        for jn, term, i, point, lump_mass in self._body_plan:
            if term is None:
                base = int(self.carriers[i])
                I_s = self.section_inertia[i]
                R0 = self._start[i].rotation  # O_i^I in the carrier's frame
                I_b = R0 @ I_s @ R0.T if jn == base else I_s  # segment bodies: O_i^I axes
                mass = self.beams.link_weights[i].mass
                term = pin.Inertia(lump_mass, point, lump_mass / mass * I_b).toDynamicParameters()
            params[jn] = params[jn] + term
        scale = max(float(np.abs(p[0])) for p in params.values()) or 1.0
        out = [pin.Inertia.Zero()]
        for jn in range(1, njoints):
            p = params[jn]
            if abs(p[0]) <= 1e-12 * scale:
                out.append(pin.Inertia.Zero())
            else:
                out.append(pin.Inertia.FromDynamicParameters(p))
        return out

    def set_section_inertia(self, section_inertia: np.ndarray) -> None:
        """Give the links' sections a rotary inertia, on this model (see the class docstring).

        The dynamics (:class:`~semiflex_pin.dynamics.SegmentedDynamics`) share the nonlinear
        model's solver this way instead of building a second model. It changes no gravity
        term: the equilibria stay the same bits. Hold :attr:`lock` around it.

        Args:
            section_inertia: (m, 3, 3) rotary inertia of each flexible link's sections about
                the centre of mass, in O_i^I axes [kg·m²].

        Raises:
            ShapeError: Not of shape (m, 3, 3).
        """
        value = np.array(section_inertia, dtype=float)
        if value.shape != self.section_inertia.shape:
            raise ShapeError(
                f"section_inertia must have shape {self.section_inertia.shape} [kg·m²] (one "
                f"per flexible link), got {value.shape}"
            )
        self.section_inertia = value
        bodies = self._body_inertias(self.model.njoints)
        for jn in range(1, self.model.njoints):
            self.engine.set_inertia(jn, bodies[jn])
        self._payload_body = bodies[self.payload_joint].copy()
        self._payload_set = 0.0  # the payload joint holds its own body alone

    def mass_points(self, i: int) -> list[tuple[int, np.ndarray, float]]:
        """Where flexible link i's mass goes: (joint, point, mass) per point mass.

        ``joint`` is the joint of :attr:`model` whose body carries the lump: the link's
        carrier (:attr:`carriers`, point in its frame) or the last joint of segment s's
        block (``segment_joints[i, s - 1, -1]``, frame at the block, 2h/3 into the
        segment, axes of O_i^I). The distribution is the beams'
        :class:`~semiflex_pin.deflection.LinkWeight`; see the class docstring for the
        lumping and :func:`moment_weights` for the offsets of the lumps. Empty when the
        link has no mass on its beam (``include_self_weight=False`` or no inertial).

        Args:
            i: Index of the flexible link, 0 to m − 1.

        Returns:
            (joint id, point [m] (3,), mass [kg]) per lump; the masses sum to the link's.
        """
        mass = self.beams.link_weights[i].mass
        if not mass > 0:
            return []
        joints = [int(self.carriers[i])] + [int(j) for j in self.segment_joints[i, :, -1]]
        return [(joints[body], point, mass * share) for body, point, share in self._lumps(i)]

    def lumped_inertia(self, i: int) -> np.ndarray:
        """Inertia of link i's point masses about the link's centre of mass [kg·m²].

        In O_i^I axes, undeformed; the lumps of :meth:`mass_points` without the rotary
        inertia of the sections. For a link of mass m with the centre of mass at axial
        position a and lateral offset e (:class:`~semiflex_pin.deflection.LinkWeight`, a
        fraction f of m uniform) it is the continuous distribution's
        :meth:`~semiflex_pin.deflection.LinkWeight.inertia` plus the lumping's own
        excess f·m·(h²/36·(1 − u·uᵀ) + (g_k/k)·(|e|²·1 − e·eᵀ)): two lumps of m/(2k) at
        h/6 from a segment's ends spread it by (h/3)² instead of h²/12, and the moment
        weights w_s (:func:`moment_weights`) move the lumps of node s by (w_s/n_s − 1)·e
        off the centre of mass's line, g_k = Σ_s n_s·(w_s/n_s − 1)² (n_s = 1/2 at the
        ends, 1 inside: g_1 = 0, g_2 = 2/9, g_3 = 3/32, g_4 = 1/8, g_k = 35/288 for k >= 5).

        Args:
            i: Index of the flexible link, 0 to m − 1.
        """
        weight = self.beams.link_weights[i]
        if not weight.mass > 0:
            return np.zeros((3, 3))
        lumps = self._lumps(i)
        return lumps_inertia(weight, lumps, self._h[i], self._u[i], self._start[i])

    def _lumps(self, i: int) -> list[tuple[int, np.ndarray, float]]:
        """Where link i's mass goes: (body, point, share of m); see :func:`segment_lumps`."""
        return segment_lumps(
            self.beams.link_weights[i], self.segments, self._h[i], self._u[i], self._start[i]
        )

    # ------------------------------------------------------------------ inputs
    def check_payload(self, payload: object) -> float | Payload:
        """A payload as the solver takes it: a mass [kg], or a Payload with a body.

        Raises:
            ShapeError, NonFiniteError, ParameterError: Not a mass >= 0 nor a Payload.
        """
        if type(payload) is float and 0.0 <= payload < math.inf:
            planar_payload(self.beams.arm, payload)
            return payload
        body = as_payload(payload)
        planar_payload(self.beams.arm, body)
        return body.mass if body.is_point else body

    def bind(self, loads: object, count: int | None = None) -> tuple[SegmentLoad, ...]:
        """External wrenches bound to frames of :attr:`model` (by ``core.bind_wrenches``).

        Args:
            loads: A sequence of :class:`~semiflex_pin.Wrench` (None or empty: none).
            count: The batch size, None for a single configuration.

        Raises:
            ParameterError, UnknownNameError, ShapeError: As ``bind_wrenches``.
            InvalidOptionError: A wrench at a frame the segmented model does not have: a
                link's ``<link>_ideal`` frame (the undeformed link end) or a frame between
                a link's virtual joints.
        """
        if not loads:
            return ()
        arm = self.beams.arm
        out = []
        for bound in bind_wrenches(arm, loads, count):
            name = arm.model.frames[bound.frame_id].name
            link = self._ideal_frames.get(bound.frame_id)
            if link is not None:
                raise InvalidOptionError(
                    f"wrench frame {name!r} is the undeformed end O_i^I of link {link!r}, "
                    "which the nonlinear model does not load: put the wrench at "
                    f"'{link}_actual' (the deformed end) or a frame beyond it"
                )
            frame = self._frame_map.get(bound.frame_id)
            if frame is None:
                raise InvalidOptionError(
                    f"wrench frame {name!r} sits between the virtual deflection joints of a "
                    "link, which the nonlinear model replaces by its segments: put the wrench "
                    "at the link's '<link>_actual' frame or a frame beyond it"
                )
            out.append(
                SegmentLoad(
                    frame,
                    bound.local,
                    np.asarray(bound.force, dtype=float),
                    np.asarray(bound.torque, dtype=float),
                    repr(bound.wrench),
                )
            )
        return tuple(out)

    # ------------------------------------------------------------------ equilibrium
    def configuration(self, theta: np.ndarray, z: np.ndarray | None = None) -> np.ndarray:
        """``q`` of :attr:`model` from checked joint angles θ (n,) [rad] and coordinates z.

        Args:
            theta: Joint angles, shape (n,) [rad] (of the link side, for compliant joints).
            z: Virtual coordinates in the order of :attr:`z_q` (any shape of that size)
                [m, rad]; None: zero (undeformed).
        """
        q = self._q0.copy()
        self.set_theta(q, theta)
        if z is not None:
            q[self.z_q] = np.ravel(z)
        return q

    def set_theta(self, q: np.ndarray, theta: np.ndarray) -> None:
        """Write joint angles θ (n,) [rad] into ``q`` in place (continuous joints: cos, sin)."""
        if self._any_continuous:
            c = self._continuous
            q[self._theta_q[~c]] = theta[~c]
            q[self._theta_q[c]] = np.cos(theta[c])
            q[self._theta_q[c] + 1] = np.sin(theta[c])
        else:
            q[self._theta_q] = theta
        if self._mimic_q.size:  # mimic joints follow (independent joints in the model)
            q[self._mimic_q] = self._mimic_const + self._mimic_gain * theta[self._mimic_col]

    def set_payload(self, payload: float | Payload) -> None:
        """Put the payload on the tip frame's body, replacing the last one (0: none).

        Args:
            payload: A checked mass [kg] >= 0 (a point mass at the tip frame), or a
                :class:`~semiflex_pin.Payload` (its mass at its centre of mass in the tip
                frame, with its inertia).
        """
        if isinstance(payload, Payload):
            Y = pin.Inertia(payload.mass, payload.com, payload.inertia)
            body = self._payload_body + self._tip_placement.act(Y)
            self._payload_set = None
        elif payload == self._payload_set:  # the body of the last call (the same bits)
            return
        else:
            if payload > 0:
                point = pin.Inertia(payload, self._payload_point, np.zeros((3, 3)))
                body = self._payload_body + point
            else:
                body = self._payload_body
            self._payload_set = float(payload)
        self.engine.set_inertia(self.payload_joint, body)

    # ------------------------------------------------------------------ springs
    def strain(self, z: np.ndarray) -> np.ndarray:
        """The strain measure of each segment's block, (m, k, b) (:meth:`BlockSprings.strain`)."""
        return self._springs.strain(z)

    def spring_energy(self, z: np.ndarray) -> float:
        """Elastic energy ½·Σ eᵀ·K·e of the segments [J] (:meth:`BlockSprings.energy`)."""
        return self._springs.energy(z)

    def spring_force(self, z: np.ndarray) -> np.ndarray:
        """Gradient ∂U/∂z (nz,) of :meth:`spring_energy` at flat ``z`` alone [N, N·m]."""
        return self._springs.force(z)

    def springs(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Gradient and Hessian of :meth:`spring_energy` at flat ``z`` (:class:`BlockSprings`)."""
        return self._springs.gradient_and_hessian(z)

    def joint_spring_energy(self, x: np.ndarray) -> float:
        """Elastic energy U(x) [J] on x = (Δθ of the compliant joints, z).

        The segments' :meth:`spring_energy` and ½·K_j·Δθ_j² of each compliant joint j.
        """
        nc = self.compliant.size
        return self.spring_energy(x[nc:]) + 0.5 * float(self._kc @ (x[:nc] * x[:nc]))

    def joint_spring_force(self, x: np.ndarray) -> np.ndarray:
        """Gradient ∂U/∂x of :meth:`joint_spring_energy` alone [N, N·m] (no Hessian)."""
        nc = self.compliant.size
        if not nc:
            return self.spring_force(x)
        return np.concatenate([self._kc * x[:nc], self.spring_force(x[nc:])])

    def joint_springs(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Gradient and Hessian of the springs on x = (Δθ of the compliant joints, z).

        The segments' :meth:`springs` and K_j·Δθ_j of each compliant joint j.
        """
        nc = self.compliant.size
        fz, Hz = self.springs(x[nc:])
        force = np.concatenate([self._kc * x[:nc], fz])
        if self._x_matrix is not None:
            return force, self._x_matrix
        H = np.zeros((x.size, x.size))
        H[range(nc), range(nc)] = self._kc
        H[nc:, nc:] = Hz
        return force, H

    def static_torque(
        self, q: np.ndarray, loads: Sequence[SegmentLoad], factor: float = 1.0
    ) -> tuple[np.ndarray, np.ndarray]:
        """Generalised static torque τ = g − Σ Jᵀ·w and ∂τ/∂q at q, loads times ``factor``.

        Gravity as set on :attr:`model`. A local wrench (a follower load) is constant in
        its joint's frame: Pinocchio's ``computeStaticTorqueDerivatives`` differentiates
        it as it is. A world wrench (a dead load) turns in that frame as the frame turns:
        with (f, t) its force and torque in the frame's axes and J = (J_v; J_ω) the
        frame's local Jacobian, it adds −(J_vᵀ·[f]×·J_ω + J_ωᵀ·[t]×·J_ω) to ∂τ/∂q.

        Args:
            q: Configuration of :attr:`model`.
            loads: One wrench per entry, (3,) rows.
            factor: Load factor of the wrenches.

        Returns:
            (τ (nv,) [N, N·m], ∂τ/∂q (nv, nv)); τ may be the engine's buffer.
        """
        engine = self.engine
        if not all(load.local for load in loads):
            engine.jacobians(q)
        fext, local = joint_forces(engine, loads, factor)
        tau, dtau = engine.static_torque_derivatives(q, fext)
        for load, (f, t) in zip(loads, local):
            if not load.local:
                J = engine.frame_jacobian(load.frame, pin.LOCAL)
                dtau -= factor * (J[:3].T @ pin.skew(f) @ J[3:] + J[3:].T @ pin.skew(t) @ J[3:])
        return tau, dtau

    # ------------------------------------------------------------------ equilibrium
    def equilibrium(
        self,
        theta: np.ndarray,
        payload: object = 0.0,
        loads: Sequence[Wrench] = (),
        gravity: np.ndarray | None = None,
        start: Equilibrium | None = None,
        tolerance: float = STEP_TOLERANCE,
    ) -> Equilibrium:
        """The static equilibrium at θ under the payload and the loads (class docstring).

        Args:
            theta: Joint angles, shape (n,) [rad].
            payload: Mass at the tip frame [kg], >= 0, or a :class:`~semiflex_pin.Payload`.
            loads: External wrenches (:class:`~semiflex_pin.Wrench`), one row each.
            gravity: Gravity in the world frame, shape (3,) [m/s²]; None: that of
                ``arm.model``.
            start: A warm start: an equilibrium of this model at a nearby configuration
                (an iterate of the IK). Newton runs from its unknowns under the full load,
                and falls back to the load stepping from z = 0 where that fails; the
                result is the cold solve's to the rounding of the last Newton step
                (the same stopping tolerance). Near a snap-through, where the load has
                more than one stable equilibrium, it may find the one next to ``start``.
                Plain calls (a float payload, no loads, the arm's gravity) start from its
                first-order prediction at θ (:meth:`predicted`).
            tolerance: Newton's stopping rule from ``start`` (the step over the largest
                coordinate): :data:`~.newton.STEP_TOLERANCE`, or a looser one for an
                intermediate iterate (:data:`~.newton.LOOSE_TOLERANCE`; the result's
                :attr:`Equilibrium.exact` says whether it met the full one); without a
                start, that of the full load's Newton from z = 0 (the load steps below
                it, where that fails, stop at the full one).

        Returns:
            The :class:`Equilibrium` (``z``, Δθ, the configuration ``q``, iteration counts).

        Raises:
            ShapeError, NonFiniteError, ParameterError: Bad ``theta`` or ``payload``;
                ``start`` not an Equilibrium of this model; a ``tolerance`` outside
                [:data:`~.newton.STEP_TOLERANCE`, :data:`~.newton.LOOSE_TOLERANCE`].
            UnknownNameError, InvalidOptionError: A wrench at a frame the arm or the
                segmented model does not have (:meth:`bind`).
            ConvergenceError: No stable equilibrium found (buckling, snap-through, or a
                load too large for the solver), naming the load and the configuration.
        """
        if tolerance is not STEP_TOLERANCE and tolerance is not LOOSE_TOLERANCE:
            tolerance = _checked_tolerance(tolerance)
        x0 = None if start is None else self._start_of(start)
        if not loads and gravity is None and self._plain(theta, payload):
            planar_payload(self.beams.arm, payload)
            g, full = self._gravity(arm_gravity(self.beams.arm, payload))
            if start is not None:
                x0 = self.predicted(start, theta, payload, x0)  # type: ignore[arg-type]
            with self.lock:
                return self._solve(
                    theta.copy(),
                    payload,  # type: ignore[arg-type]
                    g,
                    (),
                    x0,
                    full,
                    tolerance,
                )
        theta = self.beams.arm.check_theta(theta)
        body = self.check_payload(payload)
        bound = self.bind(loads)
        g = (
            np.array(arm_gravity(self.beams.arm, body))
            if gravity is None
            else as_array(gravity, (3,), "gravity", " [m/s²]")
        )
        with self.lock:
            return self._solve(theta, body, g, bound, x0, None, tolerance)

    def _plain(self, theta: object, payload: object) -> bool:
        """Plain inputs: θ a finite float array of shape (n,), a float mass >= 0.

        They skip the full checks of :meth:`equilibrium` (any other input takes them, with
        the same errors).
        """
        return (
            type(payload) is float
            and 0.0 <= payload < math.inf
            and is_plain(theta, self._theta_shape)
        )

    def _gravity(self, gravity: list[float]) -> tuple[np.ndarray, pin.Motion]:
        """Gravity (3,) [m/s²] as a read-only array and as the Motion the model takes.

        Made once per value: the last one is kept for the calls that follow (``arm_gravity``
        reads the arm's gravity at each call).
        """
        last = self._last_gravity
        if last is None or last[0] != gravity:
            array = np.array(gravity)
            array.flags.writeable = False
            last = self._last_gravity = (gravity, array, pin.Motion(array, np.zeros(3)))
        return last[1], last[2]

    def tip_and_jacobian(self, eq: Equilibrium) -> tuple[np.ndarray, np.ndarray] | None:
        """The deflected tip at an equilibrium and its total derivative along the equilibria.

        The tip frame's position p (3,) [m] on :attr:`model` at ``eq.q`` (the deflected
        arm's tip: the arm's FK with the deflection rows puts it there, to rounding), and
        dp/dθ = ∂p/∂θ + ∂p/∂z·dz/dθ (3, n) [m/rad], both in the world frame; dz/dθ =
        −(∂F/∂z)⁻¹·∂F/∂θ by the implicit-function theorem with the Newton tangent of
        ``eq``'s solve (:attr:`Equilibrium.tangent`: two triangular solves with n
        right-hand sides), ∂p/∂· the tip frame's Jacobian. What a Newton step of an IK on
        the deflected tip needs, without the deflection rows
        (:meth:`~semiflex_pin.deflection.NonlinearBeamModel.jacobian` through the rows
        gives the same product, at more cost). None where ``eq`` has no tangent.

        Args:
            eq: An equilibrium of this model.
        """
        tangent = eq.tangent
        if tangent is None:
            return None
        factor, by_theta = tangent
        dz, info = _dpotrs(factor, by_theta)
        if info != 0:
            return None
        with self.lock:
            self.engine.jacobians(eq.q)
            J = self.engine.frame_jacobian(self.tip_frame_id, pin.LOCAL_WORLD_ALIGNED)[:3]
            p = np.array(self.engine.frame_placement(self.tip_frame_id).translation)
        total: np.ndarray = J.take(self._theta_v, axis=1)
        total -= J.take(self.z_v, axis=1).dot(dz)
        return p, total

    def predicted(
        self, start: Equilibrium, theta: np.ndarray, payload: float, x: np.ndarray
    ) -> np.ndarray:
        """A warm start's unknowns x moved to first order in θ: x − (∂F/∂x)⁻¹·∂F/∂θ·Δθ.

        The implicit-function theorem at ``start`` (F(θ, x) = ∇U(x) + τ(θ, x) = 0), with its
        Newton tangent (:attr:`Equilibrium.tangent`, factored by the solve that made it):
        two triangular solves, no new evaluation. Its error is O(|Δθ|²) (and the last
        Newton step's), against O(|Δθ|) for x itself: a start within the Newton tolerance
        of the equilibrium at θ after IK steps of 1e-6 rad, where Newton then stops after
        its first iteration. x as it is where ``start`` has no tangent, is under another
        payload (or a body, or loads), or is further than :data:`PREDICTED_STEP`.

        Args:
            start: The warm start, an :class:`Equilibrium` of this model.
            theta: The joint angles of the new equilibrium, (n,) [rad].
            payload: Its payload, a mass [kg].
            x: The unknowns of ``start``, flat (:meth:`_start_of`).

        Returns:
            The start for Newton, flat (nx,) [m, rad].
        """
        tangent = start.tangent
        if tangent is None or start.payload != payload or start.body is not None or start.loads:
            return x
        factor, by_theta = tangent
        step = theta - start.theta
        if (
            factor.shape != (x.size, x.size)
            or by_theta.shape != (x.size, step.size)
            or not max(map(abs, step.tolist()), default=0.0) <= PREDICTED_STEP
        ):
            return x
        dx, info = _dpotrs(factor, by_theta.dot(step))
        return x - dx if info == 0 else x

    def _start_of(self, start: object) -> np.ndarray:
        """The unknowns x of a warm start (:meth:`equilibrium`), checked."""
        if (
            not isinstance(start, Equilibrium)
            or start.z.shape != self._zshape
            or start.joint_deflection.shape != self._theta_shape
        ):
            raise ShapeError(
                f"start must be an Equilibrium of this model (z of shape {self._zshape}, "
                f"joint_deflection of shape {self._theta_shape}), got {start!r}"
            )
        return self._unknowns(start)

    def _solve(
        self,
        theta: np.ndarray,
        payload: float | Payload,
        gravity: np.ndarray,
        loads: tuple[SegmentLoad, ...] = (),
        start: np.ndarray | None = None,
        full: pin.Motion | None = None,
        tolerance: float = STEP_TOLERANCE,
    ) -> Equilibrium:
        """:meth:`equilibrium` at checked inputs under ``gravity`` (3,) [m/s²] in the world.

        ``start``: the unknowns x of a warm start, or None (from z = 0); ``full``: the
        gravity as a Motion, or None (made from ``gravity``); ``tolerance``: Newton's
        stopping rule from ``start``. Hold :attr:`lock`.
        """
        problem, x, iterations, steps = self._unknowns_at(
            theta, payload, gravity, loads, start, full, tolerance
        )
        exact = problem.last.exact
        q = problem.q if problem is not self._plain_problem else problem.q.copy()
        nc = self.compliant.size
        joints = np.zeros(theta.size)
        joints[self.compliant] = x[:nc]
        tangent = None
        if problem is self._plain_problem and not nc and self._theta_map is None:
            last = last_tangent(problem)
            if last is not None:  # ∂F/∂θ = ∂τ/∂θ on the unknowns' rows, one gather
                tangent = (last[0], last[1].take(self._z_theta_flat))
        return Equilibrium(
            theta=theta,
            payload=payload.mass if isinstance(payload, Payload) else payload,
            z=x[nc:].reshape(self._zshape),
            q=q,
            iterations=iterations,
            load_steps=steps,
            joint_deflection=joints,
            body=payload if isinstance(payload, Payload) else None,
            loads=loads,
            tangent=tangent,
            exact=exact,
        )

    def _unknowns_at(
        self,
        theta: np.ndarray,
        payload: float | Payload,
        gravity: np.ndarray,
        loads: tuple[SegmentLoad, ...],
        start: np.ndarray | None,
        full: pin.Motion | None,
        tolerance: float = STEP_TOLERANCE,
    ) -> tuple[StaticProblem, np.ndarray, int, int]:
        """The unknowns x of the equilibrium at checked inputs (as :meth:`_solve`).

        Returns:
            (the problem, its ``q`` at x; x flat; Newton iterations; load steps). Without
            loads and compliant joints the problem is :attr:`_plain_problem`, whose ``q``
            is this solver's buffer (overwritten by the next call).
        """
        self.set_payload(payload)
        if loads or self.compliant.size:
            problem = self._problem(self.configuration(theta), theta, loads)
        else:
            problem = self._plain_problem
            self.set_theta(problem.q, theta)

        def where() -> str:
            text = f"{payload!r}" if isinstance(payload, Payload) else f"{payload!r} kg"
            out = f"payload={text} at theta={theta.tolist()} rad (segments={self.segments})"
            if loads:
                out += f" under loads [{', '.join(load.label for load in loads)}]"
            return out

        what = "gravity, payload and loads" if loads else "gravity and payload"
        return (
            problem,
            *solve_equilibrium(problem, gravity, where, what, start, full, tolerance),
        )

    @cached_property
    def _plain_problem(self) -> StaticProblem:
        """The :class:`StaticProblem` without loads and compliant joints, made once.

        Only θ changes it, in its ``q`` (:meth:`set_theta`), a buffer of this solver (used
        under :attr:`lock`); Newton writes z there before each evaluation.
        """
        return self._problem(self._q0.copy(), self._q0[:0], ())

    def _problem(
        self, q: np.ndarray, theta: np.ndarray, loads: tuple[SegmentLoad, ...]
    ) -> StaticProblem:
        """The :class:`StaticProblem` at θ (``q``: its configuration, θ set) under the loads."""
        forces = None
        symmetric = True
        if loads:

            def forces(q: np.ndarray, factor: float) -> tuple[np.ndarray, np.ndarray]:
                return self.static_torque(q, loads, factor)

            # dead forces are conservative; follower loads and (spatial) dead torques not
            symmetric = not any(load.local for load in loads) and (
                self._dofs == "planar" or not any(load.torque.any() for load in loads)
            )
        if not self.compliant.size:
            return StaticProblem(
                self.engine,
                q,
                self.z_v,
                self._springs.gradient_and_hessian,  # :meth:`springs` without its frame
                self._rot_z,
                x_q=self.z_q,
                forces=forces,
                symmetric=symmetric,
                groups=self._groups,
            )
        nc = self.compliant.size

        def place(q: np.ndarray, x: np.ndarray) -> None:
            link_side = theta.copy()
            link_side[self.compliant] += x[:nc]
            self.set_theta(q, link_side)
            q[self.z_q] = x[nc:]

        return StaticProblem(
            self.engine,
            q,
            self._x_v,
            self.joint_springs,
            self._x_angles,
            place=place,
            forces=forces,
            symmetric=symmetric,
            groups=self._groups,
            coupling=self._x_coupling,
        )

    # ------------------------------------------------------------------ deflection rows
    def rows(self, z: np.ndarray) -> np.ndarray:
        """Deflection rows of the original arm from the segment coordinates.

        Per link, the transform from O_i^I to the end of the last segment,
        T = Trans(−L·u)·Π_s (Trans(ρh·u)·B_s·Trans((1 − ρ)h·u)) with B_s segment s's block
        and ρ = :data:`BLOCK_AT`, written as the link's block parameters: (δx, δy, dφ)
        planar, (δx, δy, δz, dψ, dβ, dφ) spatial (Trans(δ)·Rz(dφ)·Ry(dβ)·Rx(dψ)). It is
        composed as Π_s C_s with C_s = Trans(−d_s)·B_s·Trans(d_s), d_s = (k − s + 1 − ρ)·h·u
        (the block's distance to the link's end), and rotations kept as R − I, so that small
        deflections keep their relative precision (no difference of lengths).

        Args:
            z: Segment coordinates, shape (m, k, b) [m, rad] (``Equilibrium.z``).

        Returns:
            Shape (m, 3) planar or (m, 6) spatial [m, rad].
        """
        return self._link_ends.rows(np.asarray(z, dtype=float).reshape(self._zshape))

    def deflection(
        self, theta: np.ndarray, payload: object = 0.0, loads: Sequence[Wrench] = ()
    ) -> np.ndarray:
        """Deflection rows of the original arm at the equilibrium (see :meth:`rows`).

        Plain inputs (:meth:`equilibrium`) take the equilibrium's unknowns alone, without
        its :class:`Equilibrium` (the same z bits).
        """
        if not loads and self._plain(theta, payload):
            planar_payload(self.beams.arm, payload)
            gravity, full = self._gravity(arm_gravity(self.beams.arm, payload))
            with self.lock:
                x = self._unknowns_at(theta, payload, gravity, (), None, full)[1]  # type: ignore[arg-type]
            # :meth:`rows` without its frame: x is a float array already
            return self._link_ends.rows(x[self.compliant.size :].reshape(self._zshape))
        return self.rows(self.equilibrium(theta, payload, loads).z)

    def joint_deflection(
        self, theta: np.ndarray, payload: object = 0.0, loads: Sequence[Wrench] = ()
    ) -> np.ndarray:
        """Δθ (n,) [rad, m] of the joints at the equilibrium (zeros where rigid).

        Without compliant joints: zeros, after the input checks (no equilibrium solved).
        """
        if not self.compliant.size:
            theta = self.beams.arm.check_theta(theta)
            self.check_payload(payload)
            self.bind(loads)
            return np.zeros(theta.size)
        return self.equilibrium(theta, payload, loads).joint_deflection.copy()

    def batch(
        self,
        thetas: np.ndarray,
        payloads: object,
        workers: Workers = None,
        loads: Sequence[Wrench] = (),
    ) -> np.ndarray:
        """:meth:`deflection` of N configurations, shape (N, m, rows).

        Args:
            thetas: Joint angles, shape (N, n) [rad].
            payloads: (N,) masses [kg], one mass for every row, or one Payload.
            workers: Processes to spread the configurations over (:func:`run_parallel`);
                None or 1: this process.
            loads: External wrenches; (N, 3) rows give one per configuration.

        Raises:
            ParameterError: A bad ``workers``.
            ConvergenceError: No equilibrium for a configuration (the first one in order).
        """
        return self._batch("rows", thetas, payloads, workers, loads)

    def joint_deflection_batch(
        self,
        thetas: np.ndarray,
        payloads: object,
        workers: Workers = None,
        loads: Sequence[Wrench] = (),
    ) -> np.ndarray:
        """:meth:`joint_deflection` of N configurations, shape (N, n); as :meth:`batch`."""
        return self._batch("joints", thetas, payloads, workers, loads)

    def _batch(
        self,
        kind: str,
        thetas: np.ndarray,
        payloads: object,
        workers: Workers,
        loads: Sequence[Wrench],
    ) -> np.ndarray:
        workers = check_workers(workers)
        thetas = check_thetas(thetas, self._theta_shape[0])
        masses, body = batch_payloads(payloads, len(thetas))
        bodies = masses if body is None else body
        planar_payload(self.beams.arm, bodies)
        bound = self.bind(loads, len(thetas))
        gravity = np.array(arm_gravity(self.beams.arm, bodies))
        if kind in ("joints", "joint_jacobian") and not self.compliant.size:
            n = thetas.shape[1]
            return np.zeros((len(thetas), n) + ((n,) if kind == "joint_jacobian" else ()))
        if workers is None or workers == 1 or len(thetas) < 2:
            return self.solve_many(kind, thetas, bodies, gravity, bound)
        if isinstance(workers, Executor):
            return run_on_executor(self, kind, thetas, bodies, gravity, workers, bound)
        return run_parallel(self, kind, thetas, bodies, gravity, workers, bound)

    def solve_many(
        self,
        kind: str,
        thetas: np.ndarray,
        payloads: np.ndarray | Payload,
        gravity: np.ndarray,
        loads: tuple[SegmentLoad, ...] = (),
    ) -> np.ndarray:
        """Rows, Δθ or Jacobians of N configurations in this process, under a given gravity.

        What a worker process of :func:`run_parallel` runs on its share; it needs neither
        :attr:`beams` nor the arm (a copy unpickled in a worker has neither).

        Args:
            kind: ``"rows"`` (:meth:`deflection`), ``"joints"`` (:meth:`joint_deflection`),
                ``"jacobian"`` (:meth:`jacobian`) or ``"joint_jacobian"``
                (:meth:`joint_jacobian`).
            thetas: Checked joint angles, shape (N, n) [rad].
            payloads: Checked payloads, shape (N,) [kg], or one Payload for all.
            gravity: Gravity in the world frame, (3,) [m/s²].
            loads: Bound wrenches, (3,) or (N, 3) rows.

        Returns:
            Shape (N, m, rows), (N, n), (N, m, rows, n) or (N, n, n).
        """
        m, rows, n = self._zshape[0], self._rows_in_chain.size, self._theta_v.size
        shape = {
            "rows": (m, rows),
            "joints": (n,),
            "jacobian": (m, rows, n),
            "joint_jacobian": (n, n),
        }[kind]
        out = np.zeros((len(thetas), *shape))
        per_row = any(load.force.ndim == 2 for load in loads)
        full = pin.Motion(np.asarray(gravity, dtype=float), np.zeros(3))  # once for all rows
        with self.lock:
            for a, theta in enumerate(thetas):
                body = payloads if isinstance(payloads, Payload) else float(payloads[a])
                row = tuple(load.row(a) for load in loads) if per_row else loads
                eq = self._solve(theta, body, gravity, row, None, full)
                if kind == "rows":
                    out[a] = self.rows(eq.z)
                elif kind == "joints":
                    out[a] = eq.joint_deflection
                else:
                    eps, joints = self._jacobians_at(eq)
                    out[a] = eps if kind == "jacobian" else joints
        return out

    @property
    def data(self) -> pin.Data | None:
        """The ``pinocchio.Data`` of :attr:`engine` where it has one (small models), else None."""
        return getattr(self.engine, "data", None)

    def __getstate__(self) -> dict[str, object]:
        """State to pickle: the solver without :attr:`beams` and its lock.

        The model that holds the solver links it again when it is restored
        (:class:`~semiflex_pin.deflection.NonlinearBeamModel`); a solver pickled alone (for
        a worker process) has no :attr:`beams`. The engine leaves its Data out (made anew).
        """
        state = state_without(self, "lock", "_plain_problem", "_last_gravity")
        state["beams"] = None
        return state

    def __setstate__(self, state: dict[str, object]) -> None:
        """Restore a pickled solver; its lock is created anew (its engine's Data too)."""
        restore_state(self, state)
        self.lock = new_lock()
        self._last_gravity = None

    # ------------------------------------------------------------------ shape
    def shape(
        self, theta: np.ndarray, payload: object = 0.0, loads: Sequence[Wrench] = ()
    ) -> dict[str, np.ndarray]:
        """Each flexible link's deformed centreline at the equilibrium, as segment frames.

        Args:
            theta: Joint angles, shape (n,) [rad].
            payload: Mass at the tip frame [kg], or a Payload.
            loads: External wrenches.

        Returns:
            Link name → (k + 1, 4, 4) poses in O0: the link's start (its frame's origin,
            oriented as its undeformed O_i^I) and the end of each segment; the last one is
            the deformed link end O_i^a. Positions are ``[..., :3, 3]`` [m]. Compliant
            joints are at θ + Δθ.
        """
        theta = self.beams.arm.check_theta(theta)
        body = self.check_payload(payload)
        bound = self.bind(loads)
        with self.lock:
            eq = self._solve(theta, body, np.array(arm_gravity(self.beams.arm, body)), bound)
            self.engine.kinematics(eq.q)
            return {
                link: np.array(
                    [
                        (self._base_inv * oMf).homogeneous
                        for oMf in self.engine.frame_placements(frames)
                    ]
                )
                for link, frames in zip(self.beams.arm.flexible_links, self.segment_frames)
            }

    # ------------------------------------------------------------------ derivative
    def jacobian(
        self, theta: np.ndarray, payload: object = 0.0, loads: Sequence[Wrench] = ()
    ) -> np.ndarray:
        """dε/dθ at the equilibrium, by the implicit-function theorem.

        With x = (Δθ of the compliant joints, z) and F(θ, x) = ∇U(x) + τ(θ, x) = 0:
        dx/dθ = −(∂F/∂x)⁻¹·∂τ/∂θ, ∂F/∂x the Newton tangent (springs' Hessian plus ∂τ/∂x),
        both derivatives of the static torque (gravity and the wrenches, dead loads with
        their extra term, :meth:`static_torque`) from Pinocchio at the equilibrium;
        dε/dz from the last segment's local Jacobian: dp = R·v, and dφ = ω_z (planar) or
        the roll-pitch-yaw rates of ω (spatial).

        Args:
            theta: Joint angles, shape (n,) [rad].
            payload: Mass at the tip frame [kg], or a Payload.
            loads: External wrenches.

        Returns:
            Shape (m, rows, n) [m/rad, rad/rad].
        """
        with self.lock:
            return self._jacobians_at(self.equilibrium(theta, payload, loads))[0]

    def joint_jacobian(
        self, theta: np.ndarray, payload: object = 0.0, loads: Sequence[Wrench] = ()
    ) -> np.ndarray:
        """dΔθ/dθ (n, n) at the equilibrium (:meth:`jacobian`); zeros without compliant joints."""
        if not self.compliant.size:
            n = self.joint_deflection(theta, payload, loads).size
            return np.zeros((n, n))
        with self.lock:
            return self._jacobians_at(self.equilibrium(theta, payload, loads))[1]

    def _jacobians_at(self, eq: Equilibrium) -> tuple[np.ndarray, np.ndarray]:
        """dε/dθ and dΔθ/dθ at an equilibrium just solved (the model's load is its own)."""
        m, k, nb = self._zshape
        n = len(self._theta_v)
        nc = self.compliant.size
        joints = np.zeros((n, n))
        if not m and not nc:
            return np.zeros((0, len(self._rows_in_chain), n)), joints
        tangent, by_theta = self._tangent(eq)
        if self._theta_map is not None:  # mimic joints move with θ
            by_theta = by_theta @ self._theta_map
        else:
            by_theta = by_theta[:, self._theta_v]
        dx = -np.linalg.solve(tangent, by_theta)
        joints[self.compliant] = dx[:nc]
        dz = dx[nc:]
        if not m:
            return np.zeros((0, len(self._rows_in_chain), n)), joints
        self.engine.jacobians(eq.q)
        eps = self.rows(eq.z)
        out = np.zeros((m, eps.shape[1], n))
        for i in range(m):
            end = int(self.segment_joints[i, -1, -1])
            cols = self.z_v[i * k * nb : (i + 1) * k * nb]
            J = self.engine.joint_jacobian(end, pin.LOCAL)[:, cols]
            J = self._tail[i].toActionMatrixInverse() @ J  # the link end's local Jacobian
            R = self._relative_rotation(eps[i])
            dv = R @ J[:3]
            if self._dofs == "planar":
                de = np.vstack([dv[:2], J[5:6]])
            else:
                rpy = eps[i, [3, 4, 5]]
                de = np.vstack([dv, pin.rpy.computeRpyJacobianInverse(rpy, pin.LOCAL) @ J[3:]])
            out[i] = de @ dz[i * k * nb : (i + 1) * k * nb]
        return out, joints

    def _tangent(self, eq: Equilibrium) -> tuple[np.ndarray, np.ndarray]:
        """The Newton tangent ∂F/∂x (nx, nx) and ∂τ/∂q on the unknowns' rows (nx, nv).

        At an equilibrium just solved (the model's load is its own): the springs' Hessian
        plus ∂τ/∂x (through the coupling where a mimic joint follows a compliant joint).
        """
        x_v = self._x_v
        if eq.loads:
            _, dg = self.static_torque(eq.q, eq.loads)
        else:
            dg = self.engine.gravity_derivatives(eq.q)[1]
        hessian = self.joint_springs(self._unknowns(eq))[1]
        if self._x_coupling is not None:  # a mimic joint follows a compliant joint
            C = self._x_coupling
            return hessian + C.T @ dg @ C, C.T @ dg
        return hessian + dg[np.ix_(x_v, x_v)], dg[x_v]

    def _unknowns(self, eq: Equilibrium) -> np.ndarray:
        """The unknowns x = (Δθ of the compliant joints, z) of an equilibrium, flat."""
        return np.concatenate([eq.joint_deflection[self.compliant], eq.z.ravel()])

    def compliance_sensitivity(
        self,
        theta: np.ndarray,
        payload: object,
        loads: Sequence[Wrench],
        link_compliance: np.ndarray,
        joint_compliance: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, Equilibrium]:
        """The tip pose at the equilibrium and its derivative w.r.t. compliance parameters.

        Each parameter p changes the segments' compliance C(h) (beam frame) of some links by
        dC/dp and the joints' compliances 1/K_j by d(1/K_j)/dp. The equilibrium
        F(x, p) = ∇U(x; p) + τ(x) = 0 moves by the implicit-function theorem,
        dx/dp = −(∂F/∂x)⁻¹·∂F/∂p, with ∂F/∂x the Newton tangent and ∂F/∂p the springs'
        change: per segment (∂e/∂z)ᵀ·(dK/dp)·e, dK/dp = −K·(dC_b/dp)·K
        (:func:`~semiflex_pin.deflection.segments.block_compliance`, linear in C), and
        (dK_j/dp)·Δθ_j = −K_j²·(d(1/K_j)/dp)·Δθ_j for a compliant joint. The tip frame
        moves by its Jacobian on the unknowns. No finite differences: every term is
        Pinocchio's or closed form.

        Args:
            theta: Joint angles, shape (n,) [rad].
            payload: Mass at the tip frame [kg], or a Payload.
            loads: External wrenches, one row each.
            link_compliance: (p, m, 6, 6) dC(h)/dp of each link's segment, beam frame.
            joint_compliance: (p, n) d(1/K_j)/dp of each joint (rigid joints: 0).

        Returns:
            (pose (4, 4) of the tip frame in O0, J (6, p) its derivative: rows (v, ω) in
            O0 as :func:`~semiflex_pin.kinematics.jacobians.frame_jacobians`, the
            :class:`Equilibrium`).

        Raises:
            ConvergenceError: No stable equilibrium (as :meth:`equilibrium`).
            InvalidOptionError: A joint compliance changed for a joint that is rigid here.
        """
        link_compliance = np.asarray(link_compliance, dtype=float)
        joint_compliance = np.asarray(joint_compliance, dtype=float)
        p = joint_compliance.shape[0]
        m, k, nb = self._zshape
        nc = self.compliant.size
        rigid = np.ones(joint_compliance.shape[1], dtype=bool)
        rigid[self.compliant] = False
        if np.any(joint_compliance[:, rigid]):
            raise InvalidOptionError(
                "compliance_sensitivity: a joint compliance changes for a joint that is "
                "rigid in this model; give it a finite joint_stiffness"
            )
        with self.lock:
            eq = self.equilibrium(theta, payload, loads)
            tangent, _ = self._tangent(eq)
            x = self._unknowns(eq)
            dF = np.zeros((x.size, p))
            for a in range(p):
                dK = np.zeros((m, nb, nb))
                for i in range(m):
                    dC = link_compliance[a, i]
                    if dC.any():
                        tail = (1.0 - BLOCK_AT) * self._h[i] * self._u[i]
                        rotation = self.beams.beam_rotations[i]
                        dCb = block_compliance(dC, rotation, tail, self._dofs, self._rows_in_chain)
                        K = self.stiffness[i]
                        dK[i] = -K @ dCb @ K
                if m:
                    dF[nc:, a] = self._springs.force_derivative(x[nc:], dK)
                dF[:nc, a] = -(self._kc**2) * joint_compliance[a, self.compliant] * x[:nc]
            dx = -np.linalg.solve(tangent, dF)
            engine = self.engine
            engine.jacobians(eq.q)
            fid = self.model.getFrameId(self.beams.arm.tip_frame)
            J = engine.frame_jacobian(fid, pin.LOCAL_WORLD_ALIGNED)
            J = J @ self._x_coupling if self._x_coupling is not None else J[:, self._x_v]
            R0 = self._base_inv.rotation
            J = np.vstack([R0 @ J[:3], R0 @ J[3:]]) @ dx
            pose = (self._base_inv * engine.frame_placement(fid)).homogeneous
        return pose, J, eq

    def batch_jacobian(
        self,
        thetas: np.ndarray,
        payloads: object,
        workers: Workers = None,
        loads: Sequence[Wrench] = (),
    ) -> np.ndarray:
        """:meth:`jacobian` of N configurations, shape (N, m, rows, n); as :meth:`batch`."""
        return self._batch("jacobian", thetas, payloads, workers, loads)

    def joint_jacobian_batch(
        self,
        thetas: np.ndarray,
        payloads: object,
        workers: Workers = None,
        loads: Sequence[Wrench] = (),
    ) -> np.ndarray:
        """:meth:`joint_jacobian` of N configurations, shape (N, n, n); as :meth:`batch`."""
        return self._batch("joint_jacobian", thetas, payloads, workers, loads)

    def _relative_rotation(self, row: np.ndarray) -> np.ndarray:
        if self._dofs == "planar":
            return pin.rpy.rpyToMatrix(0.0, 0.0, float(row[2]))
        return pin.rpy.rpyToMatrix(float(row[3]), float(row[4]), float(row[5]))

    def __repr__(self) -> str:
        return f"SegmentedBeams(segments={self.segments}, nv={self.model.nv})"


def joint_forces(
    engine: Engine, loads: Sequence[SegmentLoad], factor: float = 1.0
) -> tuple[list[pin.Force], list[tuple[np.ndarray, np.ndarray]]]:
    """External wrenches as the joint forces of Pinocchio's ``rnea`` (``fext``).

    A local wrench (:attr:`SegmentLoad.local`) is constant in its frame's axes; a world
    wrench is turned into them with the frame's rotation, read from the engine (the
    caller has run the forward kinematics of the configuration: ``engine.kinematics`` or
    ``engine.jacobians``).

    Args:
        engine: The engine of the model the loads are bound to, with the joint placements
            of the configuration.
        loads: One wrench per entry, (3,) rows.
        factor: Load factor.

    Returns:
        ``fext`` (one Force per joint, in the joint's frame, times ``factor``), and each
        wrench's (force [N], torque [N·m]) in its frame's axes (unscaled).
    """
    model = engine.model
    fext = [pin.Force.Zero() for _ in range(model.njoints)]
    local = []
    for load in loads:
        frame = model.frames[load.frame]
        j = frame.parentJoint
        if load.local:
            f, t = load.force, load.torque
        else:
            R = engine.joint_rotation(j) @ frame.placement.rotation
            f, t = R.T @ load.force, R.T @ load.torque
        local.append((f, t))
        fext[j] = fext[j] + frame.placement.act(pin.Force(factor * f, factor * t))
    return fext, local


def _urdf_inertia(inertial: object, mass: float | None = None) -> pin.Inertia:
    """A URDF ``<inertial>`` (yourdfpy) as a Pinocchio inertia in its link's frame.

    Args:
        inertial: The link's inertial (``mass``, ``origin`` 4×4, ``inertia`` 3×3).
        mass: Its mass [kg] (None: the inertial's own).
    """
    origin = getattr(inertial, "origin", None)
    inertia = getattr(inertial, "inertia", None)
    origin = np.asarray(origin if origin is not None else np.eye(4))
    inertia = np.asarray(inertia if inertia is not None else np.zeros((3, 3)))
    R = origin[:3, :3]
    if mass is None:
        mass = float(getattr(inertial, "mass", 0.0) or 0.0)
    return pin.Inertia(mass, origin[:3, 3], R @ inertia @ R.T)


def _checked_tolerance(tolerance: object) -> float:
    """A Newton stopping rule of :meth:`SegmentedBeams.equilibrium`, checked.

    Between :data:`~.newton.STEP_TOLERANCE` (the full one: tighter is below the rounding
    of the coordinates, and Newton would not stop) and :data:`~.newton.LOOSE_TOLERANCE`
    (looser leaves more than the rounding of the IK's iterates).
    """
    number = real_number(tolerance)
    if number is None or not STEP_TOLERANCE <= number <= LOOSE_TOLERANCE:
        raise ParameterError(
            f"tolerance must be a number between {STEP_TOLERANCE:g} and {LOOSE_TOLERANCE:g} "
            f"(Newton's last step over the largest coordinate), got {tolerance!r}"
        )
    return number
