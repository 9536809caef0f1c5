"""The joints and frames of the segmented model: k blocks of virtual joints per link."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from ..exceptions import InvalidOptionError
from ..urdf import ROW_ORDER
from .lumping import BLOCK_AT

if TYPE_CHECKING:
    from ..urdf import FlexibleLinkInfo

__all__ = [
    "JOINT_MODELS",
    "MimicCopy",
    "Riders",
    "SegmentedTopology",
    "beam_riders",
    "block_compliance",
    "block_stiffness",
    "body_placement",
    "mimic_copy",
    "ride_body",
    "segmented_model",
]

#: Index of each deflection parameter in the 6-vector (δx, δy, δz, rx, ry, rz).
_SIX = {name: r for r, name in enumerate(ROW_ORDER["spatial"])}

#: Pinocchio joint model of each (type, axis) of a block's virtual joints.
JOINT_MODELS = {
    ("prismatic", (1.0, 0.0, 0.0)): pin.JointModelPX,
    ("prismatic", (0.0, 1.0, 0.0)): pin.JointModelPY,
    ("prismatic", (0.0, 0.0, 1.0)): pin.JointModelPZ,
    ("revolute", (1.0, 0.0, 0.0)): pin.JointModelRX,
    ("revolute", (0.0, 1.0, 0.0)): pin.JointModelRY,
    ("revolute", (0.0, 0.0, 1.0)): pin.JointModelRZ,
}


@dataclass(frozen=True)
class Riders:
    """What is fixed to a flexible link along its length, and the segment body it rides on.

    The bodies, frames and side-branch joints of a link's carrier that belong to the link
    (the link itself and the URDF links fixed to it, not its ``<link>_ideal`` frame), keyed
    by where they sit along its axis: ``(i, s)`` is flexible link i and body s of its
    segments, 0 the carrier (before the first block), s = 1..k the body after segment s's
    block (:func:`ride_body`).

    Attributes:
        frames: Frame of ``src`` → (i, s), s >= 1 only (the others stay on the carrier).
        joints: Joint of ``src`` (a side branch off the link) → (i, s), s >= 1 only.
        bodies: (i, s, URDF link name, its BODY frame in ``src``) per URDF link fixed to a
            flexible link with a mass, s >= 1 only (by its centre of mass); the flexible
            link's own mass is lumped on its segments instead.
    """

    frames: dict[int, tuple[int, int]]
    joints: dict[int, tuple[int, int]]
    bodies: list[tuple[int, int, str, int]]


def ride_body(x: float, h: float, segments: int) -> int:
    """The body a point at axial position x [m] from the link's start rides on.

    Body 0 (the carrier) reaches to the first block at ρ·h, body s (s = 1..k) from segment
    s's block at (s − 1 + ρ)·h to the next one (ρ = :data:`BLOCK_AT`); the last one to
    the link's end and beyond.
    """
    s = math.floor(x / h - BLOCK_AT + 1e-9) + 1
    return min(max(s, 0), segments)


def body_placement(start: pin.SE3, h: float, u: np.ndarray, body: int) -> pin.SE3:
    """Placement of segment body s >= 1 (undeformed) in the frame of the link's carrier.

    Args:
        start: The link's start frame (O_i^I's orientation) in its carrier's frame.
        h: Segment length [m].
        u: Unit axis in O_i^I.
        body: s, 1 to k.
    """
    return pin.SE3(
        start.rotation, start.translation + (body - 1 + BLOCK_AT) * h * start.rotation @ u
    )


def beam_riders(
    src: pin.Model,
    infos: Sequence[FlexibleLinkInfo],
    links: Mapping[str, object],
    joint_parents: Mapping[str, str],
    segments: int,
    start_frames: Sequence[pin.SE3],
    h: np.ndarray,
    u: np.ndarray,
    parents: np.ndarray,
) -> Riders:
    """The :class:`Riders` of every flexible link.

    A frame on link i's carrier belongs to the link when its chain of parent frames reaches
    the link's BODY frame (not through ``<link>_ideal``); it rides by its origin, a URDF
    link's body by its centre of mass, a side-branch joint (a joint of ``src`` off the
    chain whose URDF parent link belongs to the link) by its origin.

    Args:
        src: The arm's model.
        infos: The flexible links.
        links: URDF link name → its yourdfpy link (``inertial``).
        joint_parents: URDF joint name → its parent link's name.
        segments: k.
        start_frames: Each link's start frame in its carrier's frame.
        h: (m,) segment lengths [m].
        u: (m, 3) unit axes in O_i^I.
        parents: (m,) joint of ``src`` carrying each link.
    """
    frames: dict[int, tuple[int, int]] = {}
    joints: dict[int, tuple[int, int]] = {}
    bodies: list[tuple[int, int, str, int]] = []
    in_block = {src.getJointId(j) for info in infos for j in info.joints}
    for i, info in enumerate(infos):
        carrier = int(parents[i])
        start = start_frames[i]

        def along(point: np.ndarray, start: pin.SE3 = start, axis: np.ndarray = u[i]) -> float:
            """Axial position [m] from the link's start of a point in the carrier's frame."""
            return float(axis @ (start.rotation.T @ (np.asarray(point) - start.translation)))

        own = src.getFrameId(info.link, pin.BODY)
        ideal = src.getFrameId(info.ideal_frame)
        excluded = {ideal, int(src.frames[ideal].parentFrame)}
        on_link: set[int] = set()
        for f, frame in enumerate(src.frames):
            if frame.parentJoint != carrier or f in excluded:
                continue
            walk, seen = f, 0
            while walk != own and walk not in excluded and seen < len(src.frames):
                parent = int(src.frames[walk].parentFrame)
                if parent == walk or src.frames[parent].parentJoint != carrier:
                    break
                walk, seen = parent, seen + 1
            if walk == own:
                on_link.add(f)
        for f in sorted(on_link):
            frame = src.frames[f]
            s = ride_body(along(frame.placement.translation), h[i], segments)
            if s >= 1:
                frames[f] = (i, s)
            if frame.type != pin.FrameType.BODY or f == own:
                continue
            inertial = getattr(links.get(frame.name), "inertial", None)
            if inertial is None or not getattr(inertial, "mass", None):
                continue
            origin = getattr(inertial, "origin", None)
            com = np.zeros(3) if origin is None else np.asarray(origin)[:3, 3]
            s = ride_body(along(frame.placement.act(com)), h[i], segments)
            if s >= 1:
                bodies.append((i, s, frame.name, f))
        body_frames = {
            src.frames[f].name for f in on_link if src.frames[f].type == pin.FrameType.BODY
        }
        for j in range(1, src.njoints):
            if src.parents[j] != carrier or j in in_block:
                continue
            if joint_parents.get(src.names[j]) not in body_frames:
                continue
            s = ride_body(along(src.jointPlacements[j].translation), h[i], segments)
            if s >= 1:
                joints[j] = (i, s)
    return Riders(frames, joints, bodies)


@dataclass(frozen=True)
class SegmentedTopology:
    """What :func:`segmented_model` builds.

    Attributes:
        model: The segmented model, without bodies.
        joint_map: Joint of ``src`` → its copy (a block's last joint: the last segment's).
        link_end: Link end in the frame of the joint that replaces a block, by the block's
            last joint in ``src``.
        frame_map: Frame of ``src`` → its copy (frames inside a block have none).
        segment_joints: (m, k, b) joint ids of the segment blocks.
        segment_frames: (m, k + 1) frame ids of each link's centreline points.
        carriers: (m,) joint carrying each link.
    """

    model: pin.Model
    joint_map: dict[int, int]
    link_end: dict[int, pin.SE3]
    frame_map: dict[int, int]
    segment_joints: np.ndarray
    segment_frames: np.ndarray
    carriers: np.ndarray


@dataclass(frozen=True)
class MimicCopy:
    """A mimic joint of ``src`` as the independent joint that replaces it in the copy.

    Pinocchio's gravity derivatives do not take mimic joints: the segmented model holds each
    as a joint of its own, set to ``scaling · q_leader + offset`` with the joint it follows
    (:meth:`~semiflex_pin.deflection.nonlinear.SegmentedBeams.set_theta`).

    Attributes:
        joint: The mimic joint in ``src``.
        leader_q: Index in ``src``'s q of the joint it follows.
        scaling: Its motion per unit of the leader's.
        offset: Its value when the leader's is 0 [rad, m].
        model: The independent joint model (revolute or prismatic about the same axis).
    """

    joint: int
    leader_q: int
    scaling: float
    offset: float
    model: object


def mimic_copy(src: pin.Model, j: int) -> MimicCopy:
    """The :class:`MimicCopy` of mimic joint ``j`` of ``src``.

    Its axis and kind are read from its motion subspace at the neutral configuration
    (scaling times the axis of the joint it moves by).

    Raises:
        InvalidOptionError: A mimic joint that neither turns nor slides about one axis.
    """
    jmodel = src.joints[j]
    mimic = jmodel.extract()
    scaling, offset = float(mimic.scaling), float(mimic.offset)
    jdata = jmodel.createData()
    jmodel.calc(jdata, pin.neutral(src))
    S = np.asarray(jdata.S).reshape(6, -1)
    if S.shape[1] != 1 or scaling == 0.0:
        raise InvalidOptionError(
            f"mimic joint {src.names[j]!r} is not a revolute or prismatic joint with a "
            "non-zero multiplier: the nonlinear beam model cannot hold it"
        )
    motion = S[:, 0] / scaling
    turns = bool(np.linalg.norm(motion[3:]) > 0.5)
    axis = motion[3:] if turns else motion[:3]
    axis = axis / np.linalg.norm(axis)
    kind = pin.JointModelRevoluteUnaligned if turns else pin.JointModelPrismaticUnaligned
    return MimicCopy(j, int(jmodel.idx_q), scaling, offset, kind(axis))


#: A joint to add, depth-first: (src joint, -1, 0, new parent, placement), or (link i,
#: segment s, joint b of the block, new parent, unused).
_Node = tuple[int, int, int, int, pin.SE3]


@dataclass
class _Assembly:
    """The segmented model being built (the arguments of :func:`segmented_model`).

    Attributes:
        new: The model being built.
        new_of: Joint of ``src`` → its copy so far.
        end_of: Link end in the frame of the joint replacing a block, by its last joint.
        segment_joints: (m, k, b) joint ids of the segment blocks so far.
        first: The link whose block starts at each joint of ``src``, by joint id.
        children: The children of each joint of ``src``.
        on_body: The riders' joints on each segment body (i, s).
    """

    src: pin.Model
    infos: Sequence[FlexibleLinkInfo]
    segments: int
    block: Sequence[tuple[str, str, tuple[float, float, float]]]
    start_frames: Sequence[pin.SE3]
    h: np.ndarray
    u: np.ndarray
    tails: Sequence[pin.SE3]
    riders: Riders
    new: pin.Model = field(default_factory=pin.Model)
    new_of: dict[int, int] = field(default_factory=lambda: {0: 0})
    end_of: dict[int, pin.SE3] = field(default_factory=dict)
    segment_joints: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    first: dict[int, int] = field(default_factory=dict)
    children: dict[int, list[int]] = field(default_factory=dict)
    on_body: dict[tuple[int, int], list[int]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        src = self.src
        self.first = {src.getJointId(info.joints[0]): i for i, info in enumerate(self.infos)}
        self.children = {j: [] for j in range(src.njoints)}
        for j in range(1, src.njoints):
            self.children[int(src.parents[j])].append(j)
        for j, key in self.riders.joints.items():
            self.on_body.setdefault(key, []).append(j)
        self.new.gravity = src.gravity
        self.new.inertias[0] = src.inertias[0]  # bodies fixed to the base: they move nothing
        shape = (len(self.infos), self.segments, len(self.block))
        self.segment_joints = np.zeros(shape, dtype=int)

    def copies(self, j: int, parent: int, at: pin.SE3) -> list[_Node]:
        """The children of ``src`` joint j, hung from ``parent`` (``at``: j's end there)."""
        out: list[_Node] = []
        for c in self.children[j]:
            if c in self.riders.joints:
                continue  # added by the segment body it rides on
            if c in self.first:
                out.append((self.first[c], 0, 0, parent, pin.SE3.Identity()))
            else:
                out.append((c, -1, 0, parent, at * self.src.jointPlacements[c]))
        return out

    def add_joints(self) -> None:
        """Add every joint, depth-first (Pinocchio's algorithms need each subtree contiguous)."""
        stack = list(reversed(self.copies(0, 0, pin.SE3.Identity())))
        while stack:
            node = stack.pop()
            later = self.add_copy(node) if node[1] < 0 else self.add_virtual(node)
            stack.extend(reversed(later))

    def add_copy(self, node: _Node) -> list[_Node]:
        """Add a joint of ``src`` (a mimic joint as an independent one); → its children."""
        j, _, _, parent, placement = node
        jmodel = self.src.joints[j]
        if jmodel.shortname() == "JointModelMimic":
            jmodel = mimic_copy(self.src, j).model
        jn = self.new.addJoint(parent, jmodel, placement, self.src.names[j])
        self.new_of[j] = jn
        return self.copies(j, jn, pin.SE3.Identity())

    def add_virtual(self, node: _Node) -> list[_Node]:
        """Add joint b of segment s's block on link i; → what hangs from it."""
        i, s, b, parent, _ = node
        h, u = self.h[i], self.u[i]
        suffix, jtype, axis = self.block[b]
        if b > 0:
            placement = pin.SE3.Identity()
        elif s == 0:
            start = self.start_frames[i]
            placement = pin.SE3(
                start.rotation, start.translation + BLOCK_AT * h * start.rotation @ u
            )
        else:
            placement = pin.SE3(np.eye(3), h * u)
        name = f"{self.infos[i].link}_seg{s + 1}_{suffix}"
        jn = self.new.addJoint(parent, JOINT_MODELS[(jtype, axis)](), placement, name)
        self.segment_joints[i, s, b] = jn
        if b < len(self.block) - 1:
            return [(i, s, b + 1, jn, pin.SE3.Identity())]
        later: list[_Node] = []
        if s < self.segments - 1:
            later.append((i, s + 1, 0, jn, pin.SE3.Identity()))
        else:
            j_last = self.src.getJointId(self.infos[i].joints[-1])
            self.new_of[j_last] = jn
            self.end_of[j_last] = self.tails[i]
            later.extend(self.copies(j_last, jn, self.tails[i]))
        inverse = body_placement(self.start_frames[i], h, u, s + 1).inverse()
        for c in self.on_body.get((i, s + 1), []):
            later.append((c, -1, 0, jn, inverse * self.src.jointPlacements[c]))
        return later

    def add_frames(self) -> dict[int, int]:
        """Add every frame on a copied joint; → the frame map.

        A block's frames go to the link's end, the riders' to their segment body.
        """
        frame_of = {0: 0}
        for f, frame in enumerate(self.src.frames):
            if f == 0 or frame.parentJoint not in self.new_of:
                continue
            if f in self.riders.frames:
                i, s = self.riders.frames[f]
                joint = int(self.segment_joints[i, s - 1, -1])
                at = body_placement(self.start_frames[i], self.h[i], self.u[i], s)
                placement = at.actInv(frame.placement)
            else:
                joint = self.new_of[frame.parentJoint]
                placement = self.end_of.get(frame.parentJoint, pin.SE3.Identity()) * frame.placement
            parent = frame_of.get(frame.parentFrame, 0)
            frame_of[f] = self.new.addFrame(
                pin.Frame(frame.name, joint, parent, placement, frame.type)
            )
        return frame_of

    def add_centreline(self, carriers: np.ndarray) -> np.ndarray:
        """Add each link's start frame and its segments' end frames; → their ids (m, k + 1)."""
        segment_frames = np.zeros((len(self.infos), self.segments + 1), dtype=int)
        op = pin.FrameType.OP_FRAME
        for i, info in enumerate(self.infos):
            start = pin.Frame(f"{info.link}_start", int(carriers[i]), self.start_frames[i], op)
            segment_frames[i, 0] = self.new.addFrame(start)
            for s in range(self.segments):
                joint = int(self.segment_joints[i, s, -1])
                end = pin.Frame(f"{info.link}_seg{s + 1}_end", joint, self.tails[i], op)
                segment_frames[i, s + 1] = self.new.addFrame(end)
        return segment_frames


def segmented_model(
    src: pin.Model,
    infos: Sequence[FlexibleLinkInfo],
    segments: int,
    block: Sequence[tuple[str, str, tuple[float, float, float]]],
    start_frames: Sequence[pin.SE3],
    h: np.ndarray,
    u: np.ndarray,
    tails: Sequence[pin.SE3],
    parents: np.ndarray,
    riders: Riders | None = None,
) -> SegmentedTopology:
    """The joints and frames of the segmented model (no bodies yet).

    Every joint and frame of ``src`` is copied, and the deflection block of each flexible
    link is replaced by k blocks of the same virtual joints, at :data:`BLOCK_AT` of each
    segment (see :class:`~semiflex_pin.deflection.nonlinear.SegmentedBeams`); the frames and
    side-branch joints of :class:`Riders` hang from the segment body they sit on; a mimic
    joint becomes an independent joint (:func:`mimic_copy`). Joints are added depth-first
    (Pinocchio's algorithms need each subtree contiguous).

    Args:
        src: The arm's model.
        infos: The flexible links (``arm.extended.flexible``).
        segments: k.
        block: The virtual joints of a block, ``urdf.BLOCKS[dofs]``.
        start_frames: Each link's start frame in its carrier's frame.
        h: (m,) segment lengths [m].
        u: (m, 3) unit axes in O_i^I.
        tails: Segment end in its block's frame, per link.
        parents: (m,) joint of ``src`` carrying each link.
        riders: What rides on the segments (None: nothing).
    """
    riders = riders if riders is not None else Riders({}, {}, [])
    build = _Assembly(src, infos, segments, block, start_frames, h, u, tails, riders)
    build.add_joints()
    frame_of = build.add_frames()
    carriers = np.array([build.new_of[int(p)] for p in parents], dtype=int)
    segment_frames = build.add_centreline(carriers)
    return SegmentedTopology(
        build.new,
        build.new_of,
        build.end_of,
        frame_of,
        build.segment_joints,
        segment_frames,
        carriers,
    )


def block_compliance(
    compliance: np.ndarray,
    beam_rotation: np.ndarray,
    tail: np.ndarray,
    dofs: str,
    rows_in_chain: np.ndarray,
) -> np.ndarray:
    """Compliance C_b of one segment's block on its joints in chain order (linear in C).

    C_b = S⁻¹·C·S⁻ᵀ is the segment's tip compliance C (its beam frame rotated into O_i^I)
    moved from the segment's end to the block, ``tail`` before it (S: the rigid lever),
    restricted to the rows of ``ROW_ORDER`` (planar arms: the in-plane rows). Linear in
    C, so that it also maps a derivative dC to dC_b (the identification's sensitivities).

    Args:
        compliance: (6, 6) tip compliance of the segment in its beam frame.
        beam_rotation: The beam frame in O_i^I (columns x, y, z).
        tail: The block's offset from the segment end, in O_i^I [m].
        dofs: ``"planar"`` or ``"spatial"``.
        rows_in_chain: Position in the block's chain order of each row of ``ROW_ORDER``.

    Returns:
        (b, b) in chain order.
    """
    rows = ROW_ORDER[dofs]
    six = np.array([_SIX[r] for r in rows])
    Crot = _block_frame(compliance, beam_rotation, tail)
    C_chain = np.zeros((len(rows), len(rows)))  # rows → chain order
    C_chain[np.ix_(rows_in_chain, rows_in_chain)] = Crot[np.ix_(six, six)]
    return C_chain


def _block_frame(compliance: np.ndarray, beam_rotation: np.ndarray, tail: np.ndarray) -> np.ndarray:
    """S⁻¹·B·C·Bᵀ·S⁻ᵀ: the (6, 6) compliance moved to the block, in O_i^I axes."""
    B = np.zeros((6, 6))
    B[:3, :3] = B[3:, 3:] = beam_rotation
    Crot = B @ compliance @ B.T
    S_inv = np.eye(6)
    S_inv[:3, 3:] = pin.skew(tail)
    return S_inv @ Crot @ S_inv.T


def block_stiffness(
    compliance: np.ndarray,
    beam_rotation: np.ndarray,
    tail: np.ndarray,
    dofs: str,
    rows_in_chain: np.ndarray,
    link: str,
) -> np.ndarray:
    """Stiffness K = C_b⁻¹ of one segment's block, on its joints in chain order.

    C_b is :func:`block_compliance`; planar arms keep the in-plane rows.

    Args:
        compliance: (6, 6) tip compliance of the segment in its beam frame.
        beam_rotation: The beam frame in O_i^I (columns x, y, z).
        tail: The block's offset from the segment end, in O_i^I [m].
        dofs: ``"planar"`` or ``"spatial"``.
        rows_in_chain: Position in the block's chain order of each row of ``ROW_ORDER``.
        link: The link's name, for the error message.

    Raises:
        InvalidOptionError: A planar arm whose link's beam frame couples the in-plane rows
            with out-of-plane loads.
    """
    rows = ROW_ORDER[dofs]
    six = np.array([_SIX[r] for r in rows])
    others = np.array([r for r in range(6) if r not in six], dtype=int)
    Crot = _block_frame(compliance, beam_rotation, tail)
    if others.size and np.abs(Crot[np.ix_(six, others)]).max() > 1e-12 * np.abs(Crot).max():
        raise InvalidOptionError(
            f"nonlinear=True needs link {link!r} of this planar arm to bend in "
            f"the plane of its rows {rows}, but its beam frame (columns x, y, z in "
            f"O_i^I: {np.round(beam_rotation, 6).tolist()}) couples them with out-of-plane "
            "loads; use dofs='spatial'"
        )
    C_chain = block_compliance(compliance, beam_rotation, tail, dofs, rows_in_chain)
    K_chain = np.linalg.inv(C_chain)
    return 0.5 * (K_chain + K_chain.T)
