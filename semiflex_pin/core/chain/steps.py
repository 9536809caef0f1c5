"""The chain of one frame as steps read from the Pinocchio model, and what its programs share.

Per joint on the chain: its fixed placement and its motion (revolute about a unit axis,
prismatic along one, or the eq (19) block of a linearised deflection); the planar and the
spatial programs (:mod:`.planar`, :mod:`.spatial`) are compiled from these steps.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ...exceptions import LinearizationWarning, UnsupportedJointError
from ...urdf import ROW_ORDER
from ..layout import ArmLayout

__all__ = [
    "LINEARIZATION_WARN_ANGLE",
    "PLANAR_TOL",
    "Const",
    "Linear",
    "Prismatic",
    "Revolute",
    "Step",
    "Terms",
    "chain_steps",
    "linearized_block",
    "warn_linearization",
]


def linearized_block(row: ArrayLike, dofs: str) -> NDArray[np.float64]:
    """The first-order deflection transform of eq (19) for one row of a deflection array.

    Args:
        row: (δx, δy, dφ) for planar, (δx, δy, δz, dψ, dβ, dφ) for spatial [m, rad].
        dofs: ``"planar"`` or ``"spatial"``.

    Returns:
        The (4, 4) matrix [[1, −dφ, dβ, δx], [dφ, 1, −dψ, δy], [−dβ, dψ, 1, δz], [0, 0, 0, 1]]
        (not a rigid transform).
    """
    values = np.asarray(row, dtype=float).tolist()
    if dofs == "planar":
        dx, dy, dphi = values
        dz = dpsi = dbeta = 0.0
    else:
        dx, dy, dz, dpsi, dbeta, dphi = values
    return np.array(
        [
            [1.0, -dphi, dbeta, dx],
            [dphi, 1.0, -dpsi, dy],
            [-dbeta, dpsi, 1.0, dz],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


#: An off-plane entry of a fixed placement at most this large is taken as zero when the
#: chain is tested for planarity (below the 1e-15 agreement the batch functions promise).
PLANAR_TOL = 1e-16

#: Rotation deflection larger than this [rad] triggers a :class:`LinearizationWarning`
#: (the eq (19) block is poor there); the single linearised FK's generated code checks it.
LINEARIZATION_WARN_ANGLE = 0.1


def warn_linearization(
    worst: float,
    stacklevel: int,
    *,
    first_row: int | None = None,
    at_solution: bool = False,
) -> None:
    """Warn that a deflection angle exceeds :data:`LINEARIZATION_WARN_ANGLE`: the one message.

    The caller has checked that ``worst`` is above the limit.

    Args:
        worst: The largest deflection angle's magnitude [rad].
        stacklevel: As for :func:`warnings.warn`, counted from the caller of this function
            (1: the caller's line; it should name the user's line).
        first_row: For a batch: the first row above the limit (the message then speaks of
            "angles up to"). None: one configuration.
        at_solution: The angle is the one at an inverse-kinematics solution.

    Warns:
        LinearizationWarning: Always.
    """
    limit = LINEARIZATION_WARN_ANGLE
    if first_row is not None:
        head = (
            f"deflection angles up to {worst:.3g} rad exceed {limit} rad (first in row {first_row})"
        )
    else:
        where = " at the solution" if at_solution else ""
        head = f"deflection angle {worst:.3g} rad{where} exceeds {limit} rad"
    warnings.warn(
        f"{head}: the first-order model (eq 19) is poor there",
        LinearizationWarning,
        stacklevel=stacklevel + 1,
    )


_REVOLUTE = frozenset(
    {
        "JointModelRX",
        "JointModelRY",
        "JointModelRZ",
        "JointModelRevoluteUnaligned",
        "JointModelRUBX",
        "JointModelRUBY",
        "JointModelRUBZ",
        "JointModelRevoluteUnboundedUnaligned",
    }
)
_PRISMATIC = frozenset(
    {"JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned"}
)


# ---------------------------------------------------------------------- chain steps
@dataclass(frozen=True)
class Const:
    """A fixed placement (R, t): p += R_acc·t, then R_acc = R_acc·R."""

    R: NDArray[np.float64]
    t: NDArray[np.float64]


@dataclass(frozen=True)
class Revolute:
    """Rotation about a unit axis by the input column ``src``."""

    axis: NDArray[np.float64]
    src: int


@dataclass(frozen=True)
class Prismatic:
    """Translation along a unit axis by the input column ``src``."""

    axis: NDArray[np.float64]
    src: int


@dataclass(frozen=True)
class Linear:
    """The first-order deflection block of eq (19); six input columns, (δx, δy, δz, dψ, dβ, dφ).

    Absent parameters (planar arms: δz, dψ, dβ) are -1.
    """

    srcs: tuple[int, ...]


Step = Const | Revolute | Prismatic | Linear


def _is_identity(c: Const) -> bool:
    return bool((c.R == np.eye(3)).all() and (c.t == 0.0).all())


def _merge(steps: list[Step]) -> list[Step]:
    """Multiply neighbouring fixed placements together and drop exact identities."""
    out: list[Step] = []
    for step in steps:
        prev = out[-1] if out else None
        if isinstance(step, Const) and isinstance(prev, Const):
            out.pop()
            M = pin.SE3(prev.R, prev.t) * pin.SE3(step.R, step.t)
            step = Const(M.rotation.copy(), M.translation.copy())
        out.append(step)
    return [s for s in out if not (isinstance(s, Const) and _is_identity(s))]


def _const(M: pin.SE3) -> Const:
    return Const(np.array(M.rotation), np.array(M.translation))


def chain_steps(model: pin.Model, layout: ArmLayout, fid: int, linearized: bool) -> list[Step]:
    """The pose of frame ``fid`` in O0 as a list of steps, from the Pinocchio model.

    Exact: base⁻¹ · Π (jointPlacement · motion(q)) · frame placement, every joint (actuated
    or virtual) on the frame's chain. Linearised, as :meth:`ArmModel.forward_kinematics`:
    the virtual joints are held at zero and each complete deflection block above the frame
    becomes the eq (19) matrix at the link's distal frame O_i^I.
    """
    n = len(layout.joint_names)
    m, k = layout.deflection_shape
    source: dict[int, int] = {int(q): j for j, q in enumerate(layout.theta_q_indices)}
    for i in range(m):
        for r in range(k):
            source[int(layout.deflection_q_indices[i, r])] = n + i * k + r
    first_virtual = {j: i for i, j in enumerate(layout.first_virtual_joint_ids)}
    virtual = layout.virtual_joint_ids
    complete = set(layout.blocks_above(fid))
    row_order = ROW_ORDER[layout.dofs]
    chain = layout.chain(fid)  # root → frame
    q0 = layout.neutral
    steps: list[Step] = [_const(layout.base_inverse)]
    for j in chain:
        jmodel = model.joints[j]
        name = jmodel.shortname()
        placement = model.jointPlacements[j]
        if linearized and j in first_virtual and first_virtual[j] in complete:
            i = first_virtual[j]
            ideal = model.frames[layout.ideal_frame_ids[i]].placement
            srcs = [-1] * 6
            for r, row in enumerate(row_order):
                srcs[("dx", "dy", "dz", "dpsi", "dbeta", "dphi").index(row)] = n + i * k + r
            steps += [_const(ideal), Linear(tuple(srcs)), _const(ideal.actInv(placement))]
            continue
        steps.append(_const(placement))
        if linearized and j in virtual:
            continue
        if name not in _REVOLUTE and name not in _PRISMATIC:
            raise UnsupportedJointError(
                f"joint {model.names[j]!r} is a {name}: batch kinematics supports revolute "
                "and prismatic joints only"
            )
        if jmodel.idx_q not in source:
            raise UnsupportedJointError(
                f"joint {model.names[j]!r} on the chain of frame {model.frames[fid].name!r} "
                "is neither actuated nor a deflection joint"
            )
        jdata = jmodel.createData()
        jmodel.calc(jdata, q0)
        S = np.asarray(jdata.S).reshape(6)
        src = source[jmodel.idx_q]
        if name in _REVOLUTE:
            steps.append(Revolute(S[3:] / np.linalg.norm(S[3:]), src))
        else:
            steps.append(Prismatic(S[:3] / np.linalg.norm(S[:3]), src))
    steps.append(_const(model.frames[fid].placement))
    return _merge(steps)


# ---------------------------------------------------------------------- sums of inputs
#: Terms (coefficient, input column) of a sum Σ coefficient·q.
Terms = tuple[tuple[float, int], ...]
