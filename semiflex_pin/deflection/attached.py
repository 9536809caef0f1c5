"""What rides on a flexible link between its start and its distal frame O_i^I.

A flexible link's beam carries, besides its own weight and the wrench across O_i^I, the
bodies fixed to it before O_i^I (motors, cameras on fixed joints; side branches whose joints
are held at their neutral value), the side branches that move with θ (a hand on an actuated
or mimic joint off the chain: :class:`AttachedBranch`) and the wrenches at frames there,
each where it acts.
Pinocchio merges every body fixed to a joint into one inertia, which keeps the mass and the
centre of mass but loses where each piece sits along the link: :func:`link_attachments`
takes each piece from the extended URDF instead (its own ``<inertial>``, placed by
Pinocchio's body frame at the neutral configuration), and :func:`check_merged_inertias`
checks that the pieces sum to Pinocchio's merged inertias.
"""

from __future__ import annotations

from collections.abc import Collection
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..exceptions import ParameterError

if TYPE_CHECKING:
    from ..core import ArmModel, Placements

__all__ = [
    "INERTIA_MATCH",
    "AttachedBody",
    "AttachedBranch",
    "LinkAttachments",
    "check_merged_inertias",
    "frame_links",
    "link_attachments",
]

#: Relative tolerance of :func:`check_merged_inertias` (mass and first moment).
INERTIA_MATCH = 1e-9


@dataclass(frozen=True)
class AttachedBody:
    """A body fixed on a flexible link before its O_i^I (not the link's own inertial).

    Attributes:
        link: Its URDF link.
        mass: Its mass [kg].
        com: Its centre of mass in O_i^I at zero deflection [m].
    """

    link: str
    mass: float
    com: NDArray[np.float64]


@dataclass(frozen=True)
class AttachedBranch:
    """A joint that moves with θ and hangs off a flexible link before its O_i^I.

    The subtree beyond it (its bodies, the payload or wrenches there) is a rigid body at a
    given θ, whose placement on the link depends on θ: it loads the link at the joint's
    origin by the force and the moment (about that origin) that the statics computes at θ,
    derivatives included.

    Attributes:
        joint: Its name (a joint of ``arm.model``).
        joint_id: Its Pinocchio joint index.
        origin: Its origin in O_i^I at θ = 0 and zero deflection [m] (a mimic joint at
            its offset): where it loads the link.
    """

    joint: str
    joint_id: int
    origin: NDArray[np.float64]


@dataclass(frozen=True)
class LinkAttachments:
    """The URDF links rigidly on one flexible link before O_i^I, their bodies and branches.

    Attributes:
        links: The link itself, the links fixed to it (also through joints off the chain
            held at their neutral value) and ``<link>_ideal`` (at O_i^I).
        bodies: The bodies of those links with a mass, but the link's own.
        branches: The joints that move with θ hanging off those links
            (:class:`AttachedBranch`).
    """

    links: frozenset[str]
    bodies: tuple[AttachedBody, ...]
    branches: tuple[AttachedBranch, ...] = ()


def frame_links(model: pin.Model) -> list[str | None]:
    """The URDF link of each frame of ``model``: where a load at the frame acts.

    A body frame is its link's; a joint's frame (moving or fixed) is at its child link's
    origin and moves with it, so it is that link's; any other frame is the link of the frame
    it hangs from. None where no link is found (the universe).
    """
    child = {int(f.parentFrame): f.name for f in model.frames if f.type == pin.FrameType.BODY}
    out: list[str | None] = []
    for fid in range(model.nframes):
        seen: set[int] = set()
        name: str | None = None
        while fid not in seen:
            seen.add(fid)
            f = model.frames[fid]
            if f.type == pin.FrameType.BODY:
                name = f.name
                break
            if f.type in (pin.FrameType.JOINT, pin.FrameType.FIXED_JOINT):
                name = child.get(fid)
                break
            fid = int(f.parentFrame)
        out.append(name)
    return out


def link_attachments(
    arm: ArmModel, data: Placements, moving: Collection[str]
) -> list[LinkAttachments]:
    """The links and bodies rigidly on each flexible link before its O_i^I, and its branches.

    Walks the extended URDF from each flexible link through the joints that do not move
    with θ, leaving out ``<link>_ideal``'s subtree (the virtual joints and everything beyond
    O_i^I); a joint that moves with θ ends the walk as an :class:`AttachedBranch`.

    Args:
        arm: The arm.
        data: The placements of ``arm.model`` at ``arm.layout.neutral``
            (:func:`~semiflex_pin.core.placements`).
        moving: Names of the joints that move with θ (actuated, and mimic joints that
            follow them).

    Returns:
        One :class:`LinkAttachments` per flexible link, in row order.
    """
    robot = arm.extended.urdf.robot
    children: dict[str, list[object]] = {}
    for joint in robot.joints:
        children.setdefault(joint.parent, []).append(joint)
    inertials = {link.name: link.inertial for link in robot.links}
    model = arm.model
    out = []
    for info, first in zip(arm.extended.flexible, arm.layout.first_virtual_joint_ids):
        oM_ideal = data.oMi[first]
        links = {info.link}
        bodies = []
        branches = []
        todo = [info.link]
        while todo:
            parent = todo.pop()
            for joint in children.get(parent, []):
                name, child = joint.name, joint.child  # type: ignore[attr-defined]
                if child == info.ideal_frame:
                    links.add(child)
                    continue
                if name in moving:
                    jid = model.getJointId(name)
                    origin = oM_ideal.actInv(data.oMi[jid]).translation.copy()
                    branches.append(AttachedBranch(name, int(jid), origin))
                    continue
                links.add(child)
                todo.append(child)
                inertial = inertials.get(child)
                if inertial is None or not inertial.mass:
                    continue
                origin = (
                    np.asarray(inertial.origin)[:3, 3]
                    if inertial.origin is not None
                    else np.zeros(3)
                )
                placed = oM_ideal.actInv(data.oMf[model.getFrameId(child, pin.FrameType.BODY)])
                bodies.append(AttachedBody(child, float(inertial.mass), placed.act(origin)))
        out.append(LinkAttachments(frozenset(links), tuple(bodies), tuple(branches)))
    return out


def check_merged_inertias(arm: ArmModel, data: Placements, joints: Collection[int]) -> None:
    """Check that the URDF inertials of each joint's links sum to Pinocchio's merged one.

    Args:
        arm: The arm.
        data: The placements of ``arm.model`` at neutral (not read: the inertias are
            compared in each joint's frame).
        joints: The Pinocchio joint ids to check.

    Raises:
        ParameterError: A joint whose merged inertia (mass or centre of mass) is not that
            of its links' URDF inertials (``arm.model`` edited after it was built).
    """
    model = arm.model
    inertials = {link.name: link.inertial for link in arm.extended.urdf.robot.links}
    wanted = set(joints)
    bodies: dict[int, list[pin.Frame]] = {j: [] for j in wanted}  # one pass over the frames
    for f in model.frames:
        if f.type == pin.FrameType.BODY and f.parentJoint in wanted:
            bodies[f.parentJoint].append(f)
    for j in sorted(wanted):
        mass, first, names = 0.0, np.zeros(3), []
        for f in bodies[j]:
            inertial = inertials.get(f.name)
            if inertial is None or not inertial.mass:
                continue
            origin = (
                np.asarray(inertial.origin)[:3, 3] if inertial.origin is not None else np.zeros(3)
            )
            mass += float(inertial.mass)
            first = first + float(inertial.mass) * f.placement.act(origin)
            names.append(f.name)
        merged = model.inertias[j]
        moment = merged.mass * np.asarray(merged.lever)
        if abs(merged.mass - mass) > INERTIA_MATCH * (1.0 + mass) or float(
            np.abs(moment - first).max()
        ) > INERTIA_MATCH * (1.0 + np.abs(first).max()):
            raise ParameterError(
                f"the body of joint {model.names[j]!r} in arm.model ({merged.mass:.6g} kg, "
                f"centre of mass {np.round(merged.lever, 6).tolist()} m) is not its links' "
                f"URDF inertials ({', '.join(names) or 'none'}: {mass:.6g} kg): the beam "
                "model takes each body's mass and place from the URDF; edit the URDF, not "
                "arm.model"
            )
