"""The joints and frames of the segmented model: k blocks of virtual joints per link."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from ..exceptions import InvalidOptionError
from ..urdf import ROW_ORDER
from .lumping import BLOCK_AT

if TYPE_CHECKING:
    from ..urdf import FlexibleLinkInfo

__all__ = ["JOINT_MODELS", "SegmentedTopology", "block_stiffness", "segmented_model"]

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
class SegmentedTopology:
    """What :func:`segmented_model` builds.

    Attributes:
        model: The segmented model, without bodies.
        joint_map: Joint of ``src`` → its copy (a block's last joint: the last segment's).
        link_end: Link end in the frame of the joint that replaces a block, by the block's
            last joint in ``src``.
        segment_joints: (m, k, b) joint ids of the segment blocks.
        segment_frames: (m, k + 1) frame ids of each link's centreline points.
        carriers: (m,) joint carrying each link.
    """

    model: pin.Model
    joint_map: dict[int, int]
    link_end: dict[int, pin.SE3]
    segment_joints: np.ndarray
    segment_frames: np.ndarray
    carriers: np.ndarray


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
) -> SegmentedTopology:
    """The joints and frames of the segmented model (no bodies yet).

    Every joint and frame of ``src`` is copied, and the deflection block of each flexible
    link is replaced by k blocks of the same virtual joints, at :data:`BLOCK_AT` of each
    segment (see :class:`~semiflex_pin.deflection.nonlinear.SegmentedBeams`).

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
    """
    first = {src.getJointId(info.joints[0]): i for i, info in enumerate(infos)}
    in_block = {src.getJointId(j) for info in infos for j in info.joints}
    m, k, nb = len(infos), segments, len(block)
    new = pin.Model()
    new.gravity = src.gravity
    new_of = {0: 0}
    end_of: dict[int, pin.SE3] = {}  # link end in the frame of the joint replacing a block
    identity = pin.SE3.Identity()
    segment_joints = np.zeros((m, k, nb), dtype=int)
    for j in range(1, src.njoints):
        if j in first:
            i = first[j]
            info = infos[i]
            prev = new_of[src.parents[j]]
            for s in range(k):
                for b, (suffix, jtype, axis) in enumerate(block):
                    if b > 0:
                        placement = pin.SE3.Identity()
                    elif s == 0:
                        start = start_frames[i]
                        placement = pin.SE3(
                            start.rotation,
                            start.translation + BLOCK_AT * h[i] * start.rotation @ u[i],
                        )
                    else:
                        placement = pin.SE3(np.eye(3), h[i] * u[i])
                    prev = new.addJoint(
                        prev,
                        JOINT_MODELS[(jtype, axis)](),
                        placement,
                        f"{info.link}_seg{s + 1}_{suffix}",
                    )
                    segment_joints[i, s, b] = prev
            new_of[src.getJointId(info.joints[-1])] = prev
            end_of[src.getJointId(info.joints[-1])] = tails[i]
            continue
        if j in in_block:
            continue
        parent = src.parents[j]
        new_of[j] = new.addJoint(
            new_of[parent],
            src.joints[j],
            end_of.get(parent, identity) * src.jointPlacements[j],
            src.names[j],
        )

    # ---- frames: every frame on a copied joint, a block's frames at the link's end
    frame_of = {0: 0}
    for f, frame in enumerate(src.frames):
        if f == 0 or frame.parentJoint not in new_of:
            continue
        frame_of[f] = new.addFrame(
            pin.Frame(
                frame.name,
                new_of[frame.parentJoint],
                frame_of.get(frame.parentFrame, 0),
                end_of.get(frame.parentJoint, identity) * frame.placement,
                frame.type,
            )
        )
    carriers = np.array([new_of[int(p)] for p in parents], dtype=int)
    segment_frames = np.zeros((m, k + 1), dtype=int)
    for i, info in enumerate(infos):
        segment_frames[i, 0] = new.addFrame(
            pin.Frame(
                f"{info.link}_start",
                int(carriers[i]),
                start_frames[i],
                pin.FrameType.OP_FRAME,
            )
        )
        for s in range(k):
            segment_frames[i, s + 1] = new.addFrame(
                pin.Frame(
                    f"{info.link}_seg{s + 1}_end",
                    int(segment_joints[i, s, -1]),
                    tails[i],
                    pin.FrameType.OP_FRAME,
                )
            )
    return SegmentedTopology(new, new_of, end_of, segment_joints, segment_frames, carriers)


def block_stiffness(
    compliance: np.ndarray,
    beam_rotation: np.ndarray,
    tail: np.ndarray,
    dofs: str,
    rows_in_chain: np.ndarray,
    link: str,
) -> np.ndarray:
    """Stiffness K = C_b⁻¹ of one segment's block, on its joints in chain order.

    C_b = S⁻¹·C·S⁻ᵀ is the segment's tip compliance C (its beam frame rotated into O_i^I)
    moved from the segment's end to the block, ``tail`` before it (S: the rigid lever);
    planar arms keep the in-plane rows.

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
    B = np.zeros((6, 6))
    B[:3, :3] = B[3:, 3:] = beam_rotation
    Crot = B @ compliance @ B.T
    S_inv = np.eye(6)
    S_inv[:3, 3:] = pin.skew(tail)
    Crot = S_inv @ Crot @ S_inv.T
    if others.size and np.abs(Crot[np.ix_(six, others)]).max() > 1e-12 * np.abs(Crot).max():
        raise InvalidOptionError(
            f"nonlinear=True needs link {link!r} of this planar arm to bend in "
            f"the plane of its rows {rows}, but its beam frame (columns x, y, z in "
            f"O_i^I: {np.round(beam_rotation, 6).tolist()}) couples them with out-of-plane "
            "loads; use dofs='spatial'"
        )
    K_rows = np.linalg.inv(Crot[np.ix_(six, six)])
    K_rows = 0.5 * (K_rows + K_rows.T)
    K_chain = np.zeros((len(rows), len(rows)))  # rows → chain order
    K_chain[np.ix_(rows_in_chain, rows_in_chain)] = K_rows
    return K_chain
