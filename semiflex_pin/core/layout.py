"""The layout of an arm's extended Pinocchio model: index maps, frames, chains, one cache.

An :class:`ArmLayout` is built once per arm from its Pinocchio model and its extended URDF
(:class:`~semiflex_pin.urdf.ExtendedURDF`): where θ and ε sit in Pinocchio's ``q`` and
``v``, the frame ids the kinematics needs, the base transform, the chain of joints to
every frame. It is immutable; the one mutable part is its cache (:meth:`ArmLayout.memo`),
the one home of every object derived once per arm (compiled chains, Jacobian data, IK
constants), so that no layer keeps a per-arm cache of its own.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Hashable
from dataclasses import dataclass, field
from typing import Any, TypeVar

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..exceptions import TopologyError, UnknownNameError
from ..threads import cached_attribute, new_lock, restore_state, state_without
from ..urdf import ROW_ORDER, ExtendedURDF

__all__ = ["ArmLayout", "find_frame", "frame_index"]

_T = TypeVar("_T")


def frame_index(model: pin.Model) -> dict[str, tuple[int, ...]]:
    """The frame ids of each frame name of a Pinocchio model, for :func:`find_frame`."""
    index: dict[str, list[int]] = {}
    for i, frame in enumerate(model.frames):
        index.setdefault(frame.name, []).append(i)
    return {name: tuple(ids) for name, ids in index.items()}


def find_frame(model: pin.Model, name: str, index: dict[str, tuple[int, ...]] | None = None) -> int:
    """Index of the frame of a Pinocchio model that a name denotes.

    A name that one frame has gives that frame. Where several frames share it (a URDF may
    name a joint and a link alike: Pinocchio then has a joint frame and a body frame of
    that name), the link's body frame is meant.

    Args:
        model: The Pinocchio model.
        name: A frame name (link, joint or added frame).
        index: The model's :func:`frame_index`, where a caller resolves many names (one
            pass over the frames instead of one per name); None: the frames are searched.

    Returns:
        The frame index.

    Raises:
        UnknownNameError: No frame of that name (the message lists them), or several and
            none or more than one of them a body frame.
    """
    if index is None:
        ids = [i for i, frame in enumerate(model.frames) if frame.name == name]
    else:
        ids = list(index.get(name, ()))
    if len(ids) == 1:
        return ids[0]
    if not ids:
        names = tuple(dict.fromkeys(frame.name for frame in model.frames))
        raise UnknownNameError(
            f"unknown frame {name!r}; frames are: {', '.join(names)}", name=name, candidates=names
        )
    bodies = [i for i in ids if model.frames[i].type == pin.FrameType.BODY]
    if len(bodies) == 1:
        return bodies[0]
    kinds = ", ".join(f"{i} ({str(model.frames[i].type).split('.')[-1]})" for i in ids)
    raise UnknownNameError(
        f"frame name {name!r} is ambiguous: frames {kinds} have it, and not exactly one of "
        "them is a link's body frame",
        name=name,
    )


def _frozen(values: object, dtype: type) -> NDArray[Any]:
    arr: NDArray[Any] = np.array(values, dtype=dtype)
    arr.flags.writeable = False
    return arr


@dataclass(frozen=True, eq=False)
class ArmLayout:
    """Index maps, frame ids, base transform and chains of one arm's extended model.

    Build it with :meth:`build`; :attr:`semiflex_pin.core.ArmModel.layout` holds the arm's.
    Arrays are read-only. θ (n,) are the actuated joints' coordinates in
    ``joint_names`` order; ε (m, k) the deflection array, one row per flexible link.

    Attributes:
        dofs: ``"planar"`` (k = 3) or ``"spatial"`` (k = 6).
        joint_names: The actuated joints, θ's order.
        theta_q_indices: Index in ``q`` of each θ (n,): for a continuous joint, of its cos
            (its sin follows).
        theta_v_indices: Index in ``v`` (a Jacobian column) of each θ (n,).
        continuous_joints: Which actuated joints are continuous (q holds cos, sin) (n,).
        deflection_q_indices: Index in ``q`` of each deflection parameter, (m, k).
        deflection_v_indices: Index in ``v`` of each deflection parameter, (m, k).
        rotation_columns: Columns of a deflection row that are angles (dψ, dβ, dφ) [rad].
        neutral: Pinocchio's neutral configuration (nq,): joints off the chain stay there.
        plain_q: No continuous joint: θ and ε are entries of ``q`` as they are.
        base_frame_id: Frame id of the base frame O0.
        tip_frame_id: Frame id of the tip frame.
        base_inverse: The transform from the world to O0 (poses are given in O0).
        base_inverse_h: The same as a (4, 4) matrix.
        base_is_world: O0 is the world frame (no product needed).
        ideal_frame_ids: Per flexible link, the frame id of its distal frame O_i^I.
        first_virtual_joint_ids: Per flexible link, the joint id of its first virtual joint
            (its frame is O_i^I at zero deflection).
        block_joint_ids: Per flexible link, the joint id that carries O_i^a (its last
            virtual joint).
        virtual_joint_ids: Joint ids of every virtual (deflection) joint.
        frame_chains: Per frame id, the joint ids from the root to the frame's parent joint
            (Pinocchio's ``supports`` without the universe).
    """

    dofs: str
    joint_names: tuple[str, ...]
    theta_q_indices: NDArray[np.intp]
    theta_v_indices: NDArray[np.intp]
    continuous_joints: NDArray[np.bool_]
    deflection_q_indices: NDArray[np.intp]
    deflection_v_indices: NDArray[np.intp]
    rotation_columns: tuple[int, ...]
    neutral: NDArray[np.float64]
    plain_q: bool
    base_frame_id: int
    tip_frame_id: int
    base_inverse: pin.SE3
    base_inverse_h: NDArray[np.float64]
    base_is_world: bool
    ideal_frame_ids: tuple[int, ...]
    first_virtual_joint_ids: tuple[int, ...]
    block_joint_ids: tuple[int, ...]
    virtual_joint_ids: frozenset[int]
    frame_chains: tuple[tuple[int, ...], ...]
    _cache: dict[Hashable, Any] = field(default_factory=dict, init=False, repr=False)
    _lock: threading.RLock = field(default_factory=new_lock, init=False, repr=False)

    def __getstate__(self) -> dict[str, Any]:
        """The state to pickle: the layout without its cache (rebuilt on use) and lock."""
        return state_without(self, "_cache", "_lock")

    def __setstate__(self, state: dict[str, Any]) -> None:
        """Restore a pickled layout with an empty cache and a new lock."""
        restore_state(self, {**state, "_cache": {}, "_lock": new_lock()})

    @classmethod
    def build(
        cls,
        model: pin.Model,
        extended: ExtendedURDF,
        frame_id: Callable[[str], int],
    ) -> ArmLayout:
        """The layout of an extended model (no Pinocchio ``Data`` needed).

        Args:
            model: The Pinocchio model built from ``extended``.
            extended: The extended URDF.
            frame_id: The arm's name resolver (see :func:`find_frame`).

        Raises:
            TopologyError: The base frame is moved by a joint.
        """
        joints = [model.joints[model.getJointId(n)] for n in extended.actuated_joints]
        k = len(ROW_ORDER[extended.dofs])
        m = len(extended.flexible)
        rows = [
            [model.joints[model.getJointId(j)] for j in info.rows] for info in extended.flexible
        ]
        continuous = _frozen([j.nq == 2 for j in joints], bool)
        base_id = frame_id(extended.base_link)
        if model.frames[base_id].parentJoint != 0:
            raise TopologyError(
                f"base frame {extended.base_link!r} is moved by a joint; it must be fixed"
            )
        neutral = pin.neutral(model)
        # the base frame hangs on the universe: its placement is the one in the world
        # (Pinocchio's oMf = oMi[0]·placement, oMi[0] the identity)
        base_inverse = (pin.SE3.Identity() * model.frames[base_id].placement).inverse()
        base_h = base_inverse.homogeneous.copy()
        base_h.flags.writeable = False
        neutral.flags.writeable = False
        # the joints from the root to each joint (Pinocchio's supports, without the
        # universe), each from its parent's: one pass over the joints
        joint_chains: list[tuple[int, ...]] = [()]
        for j in range(1, model.njoints):
            joint_chains.append((*joint_chains[model.parents[j]], j))
        chains = tuple(joint_chains[frame.parentJoint] for frame in model.frames)
        return cls(
            dofs=extended.dofs,
            joint_names=tuple(extended.actuated_joints),
            theta_q_indices=_frozen([j.idx_q for j in joints], np.intp),
            theta_v_indices=_frozen([j.idx_v for j in joints], np.intp),
            continuous_joints=continuous,
            deflection_q_indices=_frozen([[j.idx_q for j in r] for r in rows], np.intp).reshape(
                m, k
            ),
            deflection_v_indices=_frozen([[j.idx_v for j in r] for r in rows], np.intp).reshape(
                m, k
            ),
            rotation_columns=tuple(
                i
                for i, n in enumerate(ROW_ORDER[extended.dofs])
                if n.startswith("dp") or n == "dbeta"
            ),
            neutral=neutral,
            plain_q=not bool(continuous.any()),
            base_frame_id=base_id,
            tip_frame_id=frame_id(extended.tip_link),
            base_inverse=base_inverse,
            base_inverse_h=base_h,
            base_is_world=bool((base_h == np.eye(4)).all()),
            ideal_frame_ids=tuple(frame_id(info.ideal_frame) for info in extended.flexible),
            first_virtual_joint_ids=tuple(
                model.getJointId(info.joints[0]) for info in extended.flexible
            ),
            block_joint_ids=tuple(model.getJointId(info.joints[-1]) for info in extended.flexible),
            virtual_joint_ids=frozenset(
                model.getJointId(j) for info in extended.flexible for j in info.joints
            ),
            frame_chains=chains,
        )

    @cached_attribute  # read on every call of the hot paths
    def deflection_shape(self) -> tuple[int, int]:
        """Shape (m, k) of a deflection array."""
        m, k = self.deflection_q_indices.shape
        return int(m), int(k)

    def chain(self, frame_id: int) -> tuple[int, ...]:
        """Joint ids from the root to frame ``frame_id`` (the joints that move it)."""
        return self.frame_chains[frame_id]

    def blocks_above(self, frame_id: int) -> tuple[int, ...]:
        """Flexible links (row indices) whose deflection block lies between the base and a frame.

        Args:
            frame_id: A frame id.

        Returns:
            The rows of the links whose actual frame O_i^a is on the frame's chain, in chain
            order.
        """
        chain = set(self.frame_chains[frame_id])
        return tuple(i for i, j in enumerate(self.block_joint_ids) if j in chain)

    def configuration(
        self, theta: NDArray[np.float64], deflection: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """The Pinocchio ``q`` of checked inputs, unchecked (a new array).

        The checked form is :meth:`semiflex_pin.core.ArmModel.configuration`.

        Args:
            theta: Joint angles (n,), finite [rad] (prismatic joints: [m]).
            deflection: Deflection array (m, k), finite [m, rad].

        Returns:
            ``q`` (nq,); continuous joints as (cos θ, sin θ), joints off the chain neutral.
        """
        q = self.neutral.copy()
        idx = self.theta_q_indices
        if self.plain_q:
            q[idx] = theta
        else:
            c = self.continuous_joints
            q[idx[~c]] = theta[~c]
            q[idx[c]] = np.cos(theta[c])
            q[idx[c] + 1] = np.sin(theta[c])
        q[self.deflection_q_indices] = deflection
        return q

    def memo(self, key: Hashable, factory: Callable[..., _T], *args: Any) -> _T:
        """The arm's cached object under ``key``, made by ``factory(*args)`` on first use.

        The one per-arm cache: compiled chains, Jacobian data, IK constants. A key names
        its owner first, e.g. ``("chain", frame_id, linearized)``. Safe from several
        threads: the first call of a key builds its object once (holding the layout's
        lock, which a factory may take again), the others wait for it. The cache is not
        pickled: a copy of the arm builds its objects anew on use.

        Args:
            key: A hashable key.
            factory: Builds the object.
            *args: Its arguments.

        Returns:
            The same object for every call with that key.
        """
        value = self._cache.get(key)
        if value is None:
            with self._lock:
                value = self._cache.get(key)
                if value is None:
                    value = self._cache[key] = factory(*args)
        return value
