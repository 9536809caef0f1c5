"""The one seam between the arm's kinematics and Pinocchio's ``Data``.

Every ``pinocchio.Data`` costs about 33 B·nv³ (:func:`~semiflex_pin.memory.data_bytes`):
Pinocchio 4.1's constructor allocates four nv×nv×nv tensors of second-order derivatives
unconditionally (upstream issue stack-of-tasks/pinocchio#2949), a 40-link spatial chain
(nv = 280) 720 MB and 1 s a Data. So the arm makes at most one Data per model and thread
(:meth:`~semiflex_pin.core.ArmModel.thread_data`), on first use and only when the model is
small (:func:`uses_data`: its Data within :data:`DATA_LIMIT`); a larger model runs its
forward kinematics, frame placements and Jacobians without one:

* :func:`new_data` is the one place a Data of an arm's model is made, after the memory
  budget's check (:func:`~semiflex_pin.memory.check_memory`);
* :func:`placements`, :func:`aligned_frame_jacobian` and :func:`joint_twists` run Pinocchio on a
  Data when they are given one (the computations of Pinocchio's own calls, bit for bit),
  and otherwise a small recursion of their own on joint-level data
  (``jmodel.createData()``, a few hundred bytes): the placements oMi = oMi[parent]·
  jointPlacement·M(q) as Pinocchio composes them, the Jacobian columns from each joint's
  motion subspace (equal to Pinocchio's to round-off: 1e-15 relative for placements,
  1e-14 for Jacobians);
* the arm's single exact FK of a large model runs its compiled chain
  (the internal ``core.chain``, exact) instead (``ArmModel.forward_kinematics``).

When Pinocchio's allocation without the tensors is released (upstream PR
stack-of-tasks/pinocchio#2953, ``NO_TENSORS``, not in pin 4.1), this module is what
changes: :func:`new_data` allocates ``pin.Data(model, NO_TENSORS)``, :func:`uses_data`
returns True, and :func:`~semiflex_pin.memory.data_bytes` becomes its O(nv²) cost; the
recursion here is then unused.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..memory import check_memory, data_bytes, format_bytes

__all__ = [
    "DATA_LIMIT",
    "Placements",
    "aligned_frame_jacobian",
    "frame_placement",
    "new_data",
    "placements",
    "joint_twists",
    "uses_data",
]

#: The largest ``pinocchio.Data`` the arm's kinematics allocates [bytes]: 128 MiB, a model
#: of nv <= 159 (a 20-link spatial chain, nv = 140, has one; a 40-link one, nv = 280, runs
#: without). Below it Pinocchio with a Data is the fastest path (a Data of nv = 159 takes
#: about 0.15 s to allocate); above it the Data's nv³ cost dominates the arm's memory.
DATA_LIMIT = 128 * 2**20

_IDENTITY = pin.SE3.Identity()


def uses_data(model: pin.Model) -> bool:
    """Whether the arm's kinematics of ``model`` runs Pinocchio on a Data (within the limit).

    Args:
        model: A Pinocchio model.

    Returns:
        True when its Data needs at most :data:`DATA_LIMIT`.
    """
    return data_bytes(model.nv) <= DATA_LIMIT


def new_data(model: pin.Model, what: str = "a pinocchio Data") -> pin.Data:
    """A new ``pinocchio.Data`` of ``model``, after the memory budget's check.

    Args:
        model: The Pinocchio model.
        what: What the Data is for, for the message (e.g. ``"arm.data"``).

    Returns:
        The Data (``pin.Data(model)``: ``createData()`` copies it, twice the peak).

    Raises:
        MemoryBudgetError: Its estimate (:func:`~semiflex_pin.memory.data_bytes`) above
            the budget.
    """
    nv = model.nv
    check_memory(
        data_bytes(nv),
        f"{what}: the pinocchio Data of a model of nv = {nv} (it grows as nv³)",
        f"fewer flexible links or planar deflection blocks (3 coordinates per link instead "
        f"of 6); the arm's own calls need no Data above {format_bytes(DATA_LIMIT)}",
    )
    return pin.Data(model)


@dataclass(frozen=True)
class Placements:
    """Placements of every joint and frame of a model in its world, at one configuration.

    What set-up code reads of a Data after ``pin.framesForwardKinematics``, as copies.

    Attributes:
        oMi: Per joint id, its placement (the universe's is the identity).
        oMf: Per frame id, its placement.
    """

    oMi: tuple[pin.SE3, ...]
    oMf: tuple[pin.SE3, ...]


def _joint_placements(
    model: pin.Model,
    q: NDArray[np.float64],
    joints: list[int] | range,
    motions: dict[int, NDArray[np.float64]] | None = None,
) -> dict[int, pin.SE3]:
    """OMi of ``joints`` (each after its parent: a chain from the root, or every joint).

    Pinocchio's composition (``forwardKinematics``): liMi = jointPlacement·M(q) of the
    joint's own data, oMi = oMi[parent]·liMi (liMi itself on the universe). ``motions``,
    when given, receives each joint's motion subspace S (6, c) in its own frame (a mimic
    joint's times its multiplier).
    """
    out: dict[int, pin.SE3] = {0: _IDENTITY}
    parents = list(model.parents)
    placements_ = list(model.jointPlacements)
    joint_models = list(model.joints)
    for j in joints:
        if j == 0:
            continue
        jmodel = joint_models[j]
        jdata = jmodel.createData()
        jmodel.calc(jdata, q)
        local = placements_[j] * jdata.M
        parent = parents[j]
        out[j] = out[parent] * local if parent > 0 else local
        if motions is not None:
            motions[j] = np.asarray(jdata.S, dtype=float).reshape(6, -1)
    return out


def _twists(
    oMi: dict[int, pin.SE3],
    motions: dict[int, NDArray[np.float64]],
    joints: list[int],
    origin: NDArray[np.float64],
) -> tuple[list[int], NDArray[np.float64]]:
    """Each motion column of ``joints`` in the world's axes, at the point ``origin``.

    [R·v + (p − origin) × R·ω; R·ω] of the joint's placement (R, p) and motion (v, ω),
    every joint at once.

    Returns:
        The joint of each column, and the columns (6, c).
    """
    owners = [j for j in joints for _ in range(motions[j].shape[1])]
    if not owners:
        return owners, np.zeros((6, 0))
    S = np.concatenate([motions[j] for j in joints], axis=1).T  # (c, 6)
    R = np.array([oMi[j].rotation for j in owners])  # (c, 3, 3)
    p = np.array([oMi[j].translation for j in owners]) - origin
    w = np.einsum("cij,cj->ci", R, S[:, 3:])
    v = np.einsum("cij,cj->ci", R, S[:, :3]) + np.cross(p, w)
    return owners, np.concatenate([v, w], axis=1).T


def placements(model: pin.Model, q: NDArray[np.float64], data: pin.Data | None) -> Placements:
    """Every joint's and frame's placement at ``q``: Pinocchio's on ``data``, or without one.

    Args:
        model: The Pinocchio model.
        q: A configuration (nq,).
        data: A Data of ``model`` (its placements are overwritten), or None: the recursion
            of this module.

    Returns:
        The placements (copies).
    """
    if data is not None:
        pin.framesForwardKinematics(model, data, q)
        return Placements(tuple(M.copy() for M in data.oMi), tuple(M.copy() for M in data.oMf))
    oMi = _joint_placements(model, q, range(model.njoints))
    frames = tuple(oMi[f.parentJoint] * f.placement for f in model.frames)
    return Placements(tuple(oMi[j] for j in range(model.njoints)), frames)


def _chain_placements(
    model: pin.Model,
    q: NDArray[np.float64],
    frame_id: int,
    motions: dict[int, NDArray[np.float64]] | None = None,
) -> tuple[list[int], dict[int, pin.SE3], pin.SE3]:
    """The joints that move frame ``frame_id`` (root first), their oMi and the frame's oMf."""
    frame = model.frames[frame_id]
    chain = [int(j) for j in model.supports[frame.parentJoint]]
    oMi = _joint_placements(model, q, chain, motions)
    return chain, oMi, oMi[frame.parentJoint] * frame.placement


def frame_placement(model: pin.Model, q: NDArray[np.float64], frame_id: int) -> pin.SE3:
    """A frame's placement in the world at ``q``, without a Data (the recursion here).

    Args:
        model: The Pinocchio model.
        q: A configuration (nq,).
        frame_id: The frame.

    Returns:
        Its placement, Pinocchio's oMf: the joints from the root composed as in
        ``forwardKinematics``, times the frame's placement on its joint.
    """
    return _chain_placements(model, q, frame_id)[2]


def aligned_frame_jacobian(
    model: pin.Model, q: NDArray[np.float64], frame_id: int, data: pin.Data | None
) -> tuple[NDArray[np.float64], pin.SE3]:
    """Pinocchio's frame Jacobian (``LOCAL_WORLD_ALIGNED``) and the frame's placement at q.

    Args:
        model: The Pinocchio model.
        q: A configuration (nq,).
        frame_id: The frame.
        data: A Data of ``model`` (``pin.computeFrameJacobian`` on it), or None: the
            recursion of this module (columns [R·v + (p − p_f) × R·ω; R·ω] of each joint
            that moves the frame, a mimic joint's added to the column of the joint it
            follows).

    Returns:
        J (6, nv), rows (linear velocity of the frame origin, angular velocity) in the
        world's axes, and the frame's placement in the world (a copy).
    """
    if data is not None:
        J = pin.computeFrameJacobian(model, data, q, frame_id, pin.LOCAL_WORLD_ALIGNED)
        return J, data.oMf[frame_id].copy()
    motions: dict[int, NDArray[np.float64]] = {}
    chain, oMi, oMf = _chain_placements(model, q, frame_id, motions)
    owners, columns = _twists(oMi, motions, chain[1:], oMf.translation)
    joint_models = list(model.joints)
    first: dict[int, int] = {}  # the joint's first column among the owners
    index = []
    for c, j in enumerate(owners):
        start = first.setdefault(j, c)
        index.append(joint_models[j].idx_v + c - start)
    J = np.zeros((6, model.nv))
    np.add.at(J.T, np.array(index, dtype=np.intp), columns.T)  # a mimic's into its leader's
    return J, oMf


def joint_twists(
    model: pin.Model,
    q: NDArray[np.float64],
    joints: list[int],
    frames: list[int],
    data: pin.Data | None,
) -> tuple[NDArray[np.float64], list[pin.SE3]]:
    """World twists of 1-DOF joints (``pin.computeJointJacobians``'s columns) and frames at q.

    Args:
        model: The Pinocchio model.
        q: A configuration (nq,).
        joints: Joint ids, each with one velocity coordinate of its own.
        frames: Frame ids whose placements are wanted.
        data: A Data of ``model`` (Pinocchio's ``data.J`` and ``updateFramePlacement`` on
            it), or None: the recursion of this module (oMi·S, the motion at the world's
            origin).

    Returns:
        The twists (6, len(joints)), rows (linear, angular) in the world at its origin, and
        the frames' placements in the world (copies).
    """
    if data is not None:
        pin.computeJointJacobians(model, data, q)
        columns = [model.joints[j].idx_vExtended for j in joints]
        found = [pin.updateFramePlacement(model, data, f).copy() for f in frames]
        return data.J[:, columns], found
    motions: dict[int, NDArray[np.float64]] = {}
    supports = model.supports
    parents = [model.frames[f].parentJoint for f in frames]
    needed = sorted({int(i) for j in (*joints, *parents) for i in supports[j]})  # parents first
    oMi = _joint_placements(model, q, needed, motions)
    _, out = _twists(oMi, {j: motions[j][:, :1] for j in joints}, joints, np.zeros(3))
    return out, [oMi[model.frames[f].parentJoint] * model.frames[f].placement for f in frames]
