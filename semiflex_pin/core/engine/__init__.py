"""The rigid-body engine of the segmented models: one seam, two implementations.

The segmented statics (:class:`~semiflex_pin.deflection.nonlinear.SegmentedBeams`) and the
dynamics (:mod:`semiflex_pin.dynamics`) run their Pinocchio algorithms through an
:class:`Engine`: placements, joint and frame Jacobians (``LOCAL``, ``WORLD``,
``LOCAL_WORLD_ALIGNED``), the generalised gravity and the static torque with external forces
with their derivatives, the joint-space inertia (CRBA), the inverse dynamics (RNEA with
external forces) and the energies. :func:`make_engine` picks one of two at construction:

1. :class:`PinocchioEngine`, Pinocchio's own algorithms on one ``pinocchio.Data``: the
   fastest for small models, and the same bits as the plain Pinocchio calls. pin 4.1's
   Data allocates four nv×nv×nv tensors (about 33 B·nv³, for second-order derivatives
   nothing here uses: the rig at k = 64, nv = 386, 1.9 GB), so it is used when the Data
   is at most :data:`~semiflex_pin.memory.PINOCCHIO_DATA_LIMIT` (64 MiB, nv <= 126);
2. :class:`WorldEngine`, the project's own world-frame recursions for trees of 1-DOF
   joints in O(nv²) memory and time (:mod:`.world`), for the larger models; it agrees with
   Pinocchio to rounding (``tests/test_engine.py``).

**When Pinocchio's NO_TENSORS allocation is released** (stack-of-tasks/pinocchio#2949,
PR #2953: a Data without the second-order tensors), switch here only: build the
:class:`PinocchioEngine`'s Data with it, use it for every size, and drop
:class:`WorldEngine` and the limit (the callers see only :class:`Engine`).
"""

from __future__ import annotations

import pinocchio as pin

from ... import memory
from ...exceptions import InvalidOptionError
from .base import Engine
from .pinocchio_engine import PinocchioEngine
from .world import WorldEngine

__all__ = [
    "ENGINES",
    "Engine",
    "PinocchioEngine",
    "WorldEngine",
    "check_kind",
    "engine_kind",
    "make_engine",
]

#: The engines by :attr:`Engine.kind`.
ENGINES: dict[str, type[Engine]] = {"pinocchio": PinocchioEngine, "world": WorldEngine}


def engine_kind(nv: int) -> str:
    """The engine a model of nv velocity coordinates gets: ``"pinocchio"`` or ``"world"``.

    ``"pinocchio"`` while its Data is at most :data:`~semiflex_pin.memory.PINOCCHIO_DATA_LIMIT`
    (:func:`~semiflex_pin.memory.uses_data`, read at each call).
    """
    return "pinocchio" if memory.uses_data(nv) else "world"


def check_kind(kind: object) -> None:
    """Refuse an engine name that is not one of :data:`ENGINES` nor None.

    Raises:
        InvalidOptionError: Another value, named in the message.
    """
    if kind is not None and kind not in ENGINES:
        raise InvalidOptionError(
            f"engine must be one of {sorted(ENGINES)} or None (chosen by size), got {kind!r}"
        )


def make_engine(model: pin.Model, kind: str | None = None) -> Engine:
    """The engine of a model (which it shares).

    Args:
        model: The Pinocchio model.
        kind: ``"pinocchio"``, ``"world"``, or None: :func:`engine_kind` of its nv.

    Raises:
        InvalidOptionError: Another ``kind``.
        UnsupportedJointError: A :class:`WorldEngine` for a model with a joint it does not
            model (not a 1-DOF revolute or prismatic joint; the arms' URDF loader refuses
            the others already).
    """
    check_kind(kind)
    return ENGINES[engine_kind(model.nv) if kind is None else kind](model)
