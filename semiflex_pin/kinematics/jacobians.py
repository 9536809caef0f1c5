"""Jacobians of a frame pose w.r.t. joint angles and deflection parameters, exact and linearised."""

from __future__ import annotations

import threading
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ..core import aligned_frame_jacobian, joint_twists, linearized_block
from ..exceptions import InvalidOptionError
from ..threads import new_lock
from ..urdf import ROW_ORDER

if TYPE_CHECKING:
    from collections.abc import Sequence

    from ..core import ArmModel, Payload, Wrench

__all__ = [
    "JacobianData",
    "check_wrt",
    "exact_terms",
    "frame_jacobian",
    "frame_jacobians",
    "jacobian_data",
    "linearized_pose_derivatives",
    "linearized_terms",
    "pose_jacobian_rows",
    "total_jacobian",
]

#: Float arrays (θ, ε, poses, Jacobians).
_Floats = NDArray[np.float64]

#: Derivative of the eq (19) block w.r.t. each deflection parameter, by name.
_GENERATOR_ENTRIES: dict[str, tuple[tuple[int, int, float], ...]] = {
    "dx": ((0, 3, 1.0),),
    "dy": ((1, 3, 1.0),),
    "dz": ((2, 3, 1.0),),
    "dpsi": ((2, 1, 1.0), (1, 2, -1.0)),
    "dbeta": ((0, 2, 1.0), (2, 0, -1.0)),
    "dphi": ((1, 0, 1.0), (0, 1, -1.0)),
}


def _generators(dofs: str) -> NDArray[np.float64]:
    """dL/dε_r of the eq (19) block, shape (k, 4, 4), in the row order of a deflection array."""
    names = ROW_ORDER[dofs]
    G = np.zeros((len(names), 4, 4))
    for r, name in enumerate(names):
        for i, j, v in _GENERATOR_ENTRIES[name]:
            G[r, i, j] = v
    return G


@dataclass
class _LinearChain:
    """The linearised chain to one frame: base, ideal frames of the blocks above it, the frame."""

    blocks: list[int]  # flexible-link indices of the blocks above the frame, in chain order
    frames: list[int]  # frame ids of their ideal frames, then the frame itself
    #: Segment s (0-based, into frames) that each joint moves, (n,); -1: none.
    segment: NDArray[np.int_]


@dataclass
class JacobianData:
    """Per-arm data of the Jacobians (from :func:`jacobian_data`, one per arm).

    The Pinocchio data of the calls is the calling thread's Data of the arm
    (:meth:`~semiflex_pin.core.ArmModel.thread_data`, shared with its single FK; None for
    a model that runs without one): after :func:`exact_terms` its ``oMf`` holds the frame
    placements of that call, until the thread's next kinematics call.

    Attributes:
        theta_v: Velocity index (column of a Pinocchio Jacobian) of each actuated joint, (n,).
        defl_v: Velocity index of each virtual joint in deflection-array order, (m*k,).
        theta_joints: Pinocchio joint id of each actuated joint, (n,).
        defl_joints: Joint id of each virtual joint in deflection-array order, (m*k,).
        R0: Rotation from the world to the base frame O0, (3, 3).
        base_inv: The transform from the world to O0.
        generators: dL/dε_r of the eq (19) block, (k, 4, 4), in the row order of a
            deflection array.
        lock: Held by a loop that keeps per-arm state across calls (the IK holds it for a
            whole solve); the Jacobians themselves need no lock (each thread has its Data).
    """

    theta_v: NDArray[np.int_]
    defl_v: NDArray[np.int_]
    theta_joints: list[int]
    defl_joints: list[int]
    R0: NDArray[np.float64]
    base_inv: pin.SE3
    generators: NDArray[np.float64]
    chains: dict[int, _LinearChain] = field(default_factory=dict)  # frame id -> its chain
    lock: threading.RLock = field(default_factory=new_lock)


def _jacobian_data(arm: ArmModel) -> JacobianData:
    model = arm.model
    layout = arm.layout
    return JacobianData(
        theta_v=np.array(layout.theta_v_indices),
        defl_v=np.array(layout.deflection_v_indices).ravel(),
        theta_joints=[int(model.getJointId(name)) for name in arm.joint_names],
        defl_joints=[int(model.getJointId(j)) for row in arm.deflection_names for j in row],
        R0=layout.base_inverse.rotation.copy(),
        base_inv=layout.base_inverse.copy(),
        generators=_generators(arm.dofs),
    )


def jacobian_data(arm: ArmModel) -> JacobianData:
    """The Jacobian data of ``arm``: built on the first call, then the same object.

    Args:
        arm: The flexible arm.

    Returns:
        Its :class:`JacobianData` (index maps, the base transform), cached in the arm's
        layout.
    """
    return arm.layout.memo(("jacobians", "data"), _jacobian_data, arm)


def _chain(arm: ArmModel, kin: JacobianData, fid: int) -> _LinearChain:
    chain = kin.chains.get(fid)
    if chain is None:
        model = arm.model
        layout = arm.layout
        blocks = list(layout.blocks_above(fid))
        frames = [layout.ideal_frame_ids[i] for i in blocks] + [fid]
        supports = [set(layout.chain(f)) for f in frames]
        segment = np.full(len(arm.joint_names), -1, dtype=int)
        for a, name in enumerate(arm.joint_names):
            jid = model.getJointId(name)
            for s, sup in enumerate(supports):
                if jid in sup:
                    segment[a] = s
                    break
        chain = _LinearChain(blocks=blocks, frames=frames, segment=segment)
        kin.chains[fid] = chain
    return chain


def _checked(
    arm: ArmModel, theta: ArrayLike, deflection: ArrayLike | None, frame: str | None
) -> tuple[NDArray[np.float64], NDArray[np.float64], JacobianData, int]:
    """Checked θ and ε (None: zeros), the arm's Jacobian data and the frame id (None: tip)."""
    theta = arm.check_theta(theta)
    deflection = arm.check_deflection(deflection)
    fid = arm.layout.tip_frame_id if frame is None else arm.frame_id(frame)
    return theta, deflection, jacobian_data(arm), fid


# ---------------------------------------------------------------------- exact model
def exact_terms(
    arm: ArmModel, kin: JacobianData, theta: _Floats, deflection: _Floats, fid: int
) -> tuple[_Floats, _Floats, _Floats, _Floats]:
    """Exact pose and Jacobians of frame ``fid`` from Pinocchio, no input checks.

    The unchecked core of :func:`frame_jacobians` (exact model), for loops that have
    checked their inputs once (the IK). Pinocchio's ``computeFrameJacobian`` on the
    thread's Data, or for a model without one the recursion of
    :func:`semiflex_pin.core.aligned_frame_jacobian` (equal to round-off).

    Args:
        arm: The flexible arm.
        kin: Its :func:`jacobian_data`.
        theta: Joint angles, shape (n,), finite [rad].
        deflection: Deflection array (m, k), finite [m, rad].
        fid: Pinocchio frame index (:meth:`~semiflex_pin.core.ArmModel.frame_id`).

    Returns:
        Position (3,) and rotation (3, 3) of the frame in O0, J_theta (6, n) and
        J_deflection (6, m*k), rows (linear velocity of the frame origin, angular velocity),
        both in O0.
    """
    q = arm.layout.configuration(theta, deflection)
    J, oMf = aligned_frame_jacobian(arm.model, q, fid, arm.thread_data())
    M = kin.base_inv * oMf
    R0 = kin.R0
    J0 = np.empty_like(J)
    J0[:3] = R0 @ J[:3]
    J0[3:] = R0 @ J[3:]
    return M.translation, M.rotation, J0[:, kin.theta_v], J0[:, kin.defl_v]


# ---------------------------------------------------------------------- linearised model
def _hat(V: NDArray[np.float64]) -> NDArray[np.float64]:
    """4×4 matrix of a spatial twist (v, ω)."""
    v, w = V[:3], V[3:]
    return np.array(
        [
            [0.0, -w[2], w[1], v[0]],
            [w[2], 0.0, -w[0], v[1]],
            [-w[1], w[0], 0.0, v[2]],
            [0.0, 0.0, 0.0, 0.0],
        ]
    )


def linearized_terms(
    arm: ArmModel, kin: JacobianData, theta: _Floats, deflection: _Floats, fid: int
) -> tuple[_Floats, _Floats, _Floats]:
    """Linearised pose of frame ``fid`` and its derivatives by the chain rule, no input checks.

    The unchecked core of :func:`linearized_pose_derivatives`; arguments as
    :func:`exact_terms`.

    T = B·C_1·L_1·C_2·L_2 ⋯ C_L·L_L·C_{L+1}, with B: world → O0, C_s = F_{s-1}⁻¹·F_s the
    rigid transforms between consecutive ideal frames (F_0 = world, F_{L+1} the frame), all at
    ε = 0, and L_s the eq (19) blocks. dF_s/dθ_j = Ξ_j·F_s (Ξ_j: world twist of joint j), so
    dT/dθ_j = X_s·F_{s-1}⁻¹·Ξ_j·F_s·Y_s for the segment s that joint j moves, and
    dT/dε_{s,r} = Z_s·G_r·W_s with G_r = dL/dε_r.

    Returns:
        T (4, 4), dT/dθ (n, 4, 4) and dT/dε (m*k, 4, 4) (rows of blocks not above the frame
        are zero).
    """
    chain = _chain(arm, kin, fid)
    q = arm.layout.configuration(theta, np.zeros_like(deflection))
    # the actuated joints' world twists and the frames, at ε = 0
    Jw, placed = joint_twists(arm.model, q, kin.theta_joints, chain.frames, arm.thread_data())
    F = [pin.SE3.Identity(), *placed]
    nseg = len(chain.frames)  # L + 1
    C = [(F[s].actInv(F[s + 1])).homogeneous for s in range(nseg)]
    Lb = [linearized_block(deflection[i], arm.dofs) for i in chain.blocks]
    # prefixes X_s (before C_s) and suffixes Y_s (after C_s)
    X = [kin.base_inv.homogeneous]
    for s in range(nseg - 1):
        X.append(X[s] @ C[s] @ Lb[s])
    Y = [np.eye(4)] * nseg
    for s in range(nseg - 2, -1, -1):
        Y[s] = Lb[s] @ C[s + 1] @ Y[s + 1]
    T = X[-1] @ C[-1]
    n = len(arm.joint_names)
    k = kin.generators.shape[0]
    dtheta = np.zeros((n, 4, 4))
    for a in range(n):
        s = chain.segment[a]
        if s < 0:
            continue
        Xi = _hat(Jw[:, a])
        dtheta[a] = X[s] @ F[s].inverse().homogeneous @ Xi @ F[s + 1].homogeneous @ Y[s]
    ddefl = np.zeros((deflection.shape[0], k, 4, 4))
    for s, i in enumerate(chain.blocks):
        Z = X[s] @ C[s]
        W = C[s + 1] @ Y[s + 1]
        ddefl[i] = Z @ kin.generators @ W
    return T, dtheta, ddefl.reshape(-1, 4, 4)


def pose_jacobian_rows(T: NDArray[np.float64], dT: NDArray[np.float64]) -> NDArray[np.float64]:
    """Six Jacobian rows from derivatives of a 4×4 pose.

    Rows 0–2 are dp/dx, the derivative of the position column; rows 3–5 are
    vee(skew(dR/dx · Rᵀ)) with R the 3×3 block of T, the angular velocity when R is a rotation.
    For a linearised pose (R not orthogonal) this is the derivative at y = x of the
    rotation-vector-like quantity w(y) = vee(skew(R(y)·R(x)ᵀ)).

    Args:
        T: The pose (4, 4).
        dT: Its derivatives, shape (..., 4, 4), one per variable.

    Returns:
        The rows, shape (6, ...).
    """
    R = T[:3, :3]
    A = dT[..., :3, :3] @ R.T
    w = 0.5 * np.stack(
        [A[..., 2, 1] - A[..., 1, 2], A[..., 0, 2] - A[..., 2, 0], A[..., 1, 0] - A[..., 0, 1]],
        axis=0,
    )
    p = np.moveaxis(dT[..., :3, 3], -1, 0)
    return np.concatenate([p, w], axis=0)


def linearized_pose_derivatives(
    arm: ArmModel,
    theta: ArrayLike,
    deflection: ArrayLike | None = None,
    frame: str | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """The linearised pose (eq 19 blocks in eq 20) and its derivatives, by the chain rule.

    Args:
        arm: The flexible arm.
        theta: Joint angles, shape (n,) [rad].
        deflection: Deflection array (m, k) [m, rad]; None: zeros.
        frame: Frame name; None for the tip frame.

    Returns:
        T (4, 4) in O0 (equal to ``arm.forward_kinematics(..., linearized=True)``),
        dT/dθ of shape (n, 4, 4) and dT/dε of shape (m, k, 4, 4).

    Raises:
        ShapeError: ``theta`` or ``deflection`` of the wrong shape.
        NonFiniteError: A NaN or inf in the inputs.
        UnknownNameError: An unknown frame name.
    """
    theta, deflection, kin, fid = _checked(arm, theta, deflection, frame)
    T, dth, dde = linearized_terms(arm, kin, theta, deflection, fid)
    return T, dth, dde.reshape(*deflection.shape, 4, 4)


def frame_jacobians(
    arm: ArmModel,
    theta: ArrayLike,
    deflection: ArrayLike | None = None,
    linearized: bool = False,
    frame: str | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Jacobians of a frame's pose in O0 w.r.t. the joint angles and the deflection parameters.

    Rows are (v_x, v_y, v_z, ω_x, ω_y, ω_z) in the base frame O0: the derivative of the frame
    origin's position [m/rad, m/m or m/rad] and the angular velocity of its orientation.

    * exact model (``linearized=False``): Pinocchio's frame Jacobian of the extended model
      (``LOCAL_WORLD_ALIGNED``), rotated from the world into O0; the columns of the virtual
      joints are the deflection columns.
    * linearised model: derivatives of the chain of eq (19) blocks by the chain rule (see
      :func:`linearized_pose_derivatives`). Rows 0–2 are the exact derivative of the
      linearised position; rows 3–5 are vee(skew(dR/dx·Rᵀ)) of its 3×3 block R (not a rotation
      once ε ≠ 0), see :func:`pose_jacobian_rows`.

    Args:
        arm: The flexible arm.
        theta: Joint angles, shape (n,) [rad] (prismatic joints: [m]).
        deflection: Deflection array (m, k) [m, rad]; None: zeros.
        linearized: Differentiate the first-order model instead of the exact one.
        frame: Frame name; None for the tip frame.

    Returns:
        J_theta of shape (6, n) and J_deflection of shape (6, m, k).

    Raises:
        ShapeError: ``theta`` or ``deflection`` of the wrong shape.
        NonFiniteError: A NaN or inf in the inputs.
        UnknownNameError: An unknown frame name.
    """
    theta, deflection, kin, fid = _checked(arm, theta, deflection, frame)
    if linearized:
        T, dth, dde = linearized_terms(arm, kin, theta, deflection, fid)
        Jt = pose_jacobian_rows(T, dth)
        Je = pose_jacobian_rows(T, dde)
    else:
        _, _, Jt, Je = exact_terms(arm, kin, theta, deflection, fid)
    return Jt, Je.reshape(6, *deflection.shape)


def frame_jacobian(
    arm: ArmModel,
    theta: ArrayLike,
    deflection: ArrayLike | None = None,
    linearized: bool = False,
    frame: str | None = None,
    wrt: str = "theta",
) -> NDArray[np.float64]:
    """One of the two Jacobians of :func:`frame_jacobians`: w.r.t. θ or w.r.t. ε.

    Rows (v_x, v_y, v_z, ω_x, ω_y, ω_z) in O0: the frame origin's velocity and the
    angular velocity (linearised model: vee(skew(dR·Rᵀ)) of its 3×3 block).

    Args:
        arm: The flexible arm.
        theta: Joint angles, shape (n,) [rad].
        deflection: Deflection array (m, k) [m, rad]; None: zeros.
        linearized: Differentiate the first-order model (eq 19 blocks).
        frame: Frame name; None for the tip frame.
        wrt: ``"theta"`` → shape (6, n); ``"deflection"`` → shape (6, m, k).

    Returns:
        The Jacobian.

    Raises:
        InvalidOptionError: ``wrt`` neither theta nor deflection.
        ShapeError: ``theta`` or ``deflection`` of the wrong shape.
        NonFiniteError: A NaN or inf in the inputs.
        UnknownNameError: An unknown frame name.
    """
    check_wrt(wrt)
    jt, je = frame_jacobians(arm, theta, deflection, linearized=linearized, frame=frame)
    return jt if wrt == "theta" else je


def total_jacobian(
    arm: ArmModel,
    theta: ArrayLike,
    payload: float | Payload = 0.0,
    linearized: bool = False,
    frame: str | None = None,
    loads: Sequence[Wrench] = (),
) -> NDArray[np.float64]:
    """The total derivative of a frame's pose w.r.t. θ through the arm's deflection model.

    d/dθ f(θ + Δθ(θ), E(F, θ)) = ∂f/∂θ · (I + dΔθ/dθ) + ∂f/∂ε · dε/dθ (paper eq 26, with
    the compliant joints), with ε, dε/dθ, Δθ and dΔθ/dθ from ``arm.deflection_model`` under
    the payload and the loads; ∂f/∂θ and ∂f/∂ε at (θ + Δθ, ε). Without compliant joints
    Δθ = 0.

    Args:
        arm: The flexible arm, with a deflection model attached.
        theta: Joint angles, shape (n,) [rad].
        payload: Mass hanging at the tip frame [kg], or a :class:`~semiflex_pin.Payload`.
        linearized: Use the first-order kinematics for ∂f/∂θ and ∂f/∂ε.
        frame: Frame name; None for the tip frame.
        loads: External wrenches (:class:`~semiflex_pin.Wrench`).

    Returns:
        The (6, n) Jacobian in O0, rows as in :func:`frame_jacobians`.

    Raises:
        InvalidOptionError: No deflection model attached, or loads it cannot take.
        ShapeError: ``theta`` of the wrong shape, or a payload that is not a number.
        NonFiniteError: A NaN or inf in ``theta`` or the payload.
        UnknownNameError: An unknown frame name.
        ParameterError: A negative payload.
    """
    theta = arm.check_theta(theta)
    model = arm.attached_model()  # raises when no model is attached
    joints = getattr(model, "joint_stiffness", None) is not None
    at = theta
    if joints:
        deflection, dtheta = arm.deformation(theta, payload, loads)
        at = theta + dtheta
    else:
        deflection = arm.deflection(theta, payload, loads)
    extra = (loads,) if loads else ()
    D = np.asarray(model.jacobian(theta, payload, *extra), dtype=float)
    n = theta.shape[0]
    Jt, Je = frame_jacobians(arm, at, deflection, linearized=linearized, frame=frame)
    J: NDArray[np.float64] = Jt + Je.reshape(6, -1) @ D.reshape(-1, n)
    if joints:
        joint_jacobian = model.joint_jacobian  # type: ignore[attr-defined]
        Dj = np.asarray(joint_jacobian(theta, payload, *extra), dtype=float)
        J = J + Jt @ Dj
    return J


def check_wrt(wrt: str) -> str:
    """``wrt`` if it is ``"theta"`` or ``"deflection"``, else an InvalidOptionError."""
    if wrt not in ("theta", "deflection"):
        raise InvalidOptionError(f"wrt must be 'theta' or 'deflection', got {wrt!r}")
    return wrt
