"""Natural frequencies and mode shapes of the segmented arm about its static equilibrium.

The generalised eigenproblem of the tangent stiffness (springs plus the geometric stiffness
of gravity, ∂g/∂z) and the joint-space inertia (CRBA) of :class:`~.model.SegmentedDynamics`,
the actuated joints locked (or on springs).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike
from scipy.linalg.lapack import dsygvx

from ..deflection.nonlinear import Equilibrium
from ..exceptions import ParameterError, SingularityError
from ..threads import locked
from .model import SegmentedDynamics, dynamics_of

__all__ = ["Modes", "modes", "natural_modes"]


@dataclass(frozen=True)
class Modes:
    """Natural vibration modes about a static equilibrium.

    Attributes:
        frequencies: (count,) natural frequencies, ascending [Hz].
        shapes: Link name → (count, k + 1, 3): displacement in O0 of the link's centreline
            points (its start and the end of each segment) per mode, each mode scaled so
            that its largest centreline displacement is 1 (modes that do not move the
            centreline, such as pure torsion, are scaled by their largest rotation instead).
        rotations: Link name → (count, k + 1, 3): small rotation vectors in O0 of the same
            points, same scaling [rad per unit of ``shapes``].
        vectors: (d, count) the mode vectors on :attr:`coordinates`, same scaling [m, rad].
        coordinates: Names of the d coordinates of the eigenproblem: the actuated joints
            first when they have a finite stiffness, then the virtual joints of the
            segments (``<link>_seg<s>_<dof>``).
        centreline: Link name → (k + 1, 3) the centreline points at the equilibrium, in
            O0 [m].
        equilibrium: The static equilibrium (of :class:`SegmentedBeams`) the modes are
            about.
    """

    frequencies: np.ndarray
    shapes: dict[str, np.ndarray]
    rotations: dict[str, np.ndarray]
    vectors: np.ndarray
    coordinates: tuple[str, ...]
    centreline: dict[str, np.ndarray]
    equilibrium: Equilibrium


@locked
def natural_modes(
    dyn: SegmentedDynamics,
    theta: ArrayLike,
    payload: object = 0.0,
    count: int = 3,
    joint_stiffness: object = None,
) -> Modes:
    """Natural frequencies and mode shapes of ``dyn`` about the static equilibrium at θ.

    Small vibrations about the equilibrium z* (:meth:`SegmentedDynamics.equilibrium`) solve
    K_t·φ = ω²·M·φ (LAPACK's ``dsygvx``, the ``count`` lowest), M the joint-space inertia
    (CRBA) and K_t the tangent stiffness: the springs' Hessian plus the geometric stiffness
    of gravity ∂g/∂z, both at z*. The actuated joints are locked, or with
    ``joint_stiffness`` free on torsional springs about θ (their servo holds the
    static torque; K_t then has the joints' rows too, ∂g/∂θ included).

    Args:
        dyn: The model.
        theta: Joint angles, shape (n,) [rad].
        payload: Mass at the tip frame [kg], >= 0.
        count: Number of modes, 1 to the number of coordinates.
        joint_stiffness: None (locked joints), or one stiffness or one per joint,
            each > 0 [N·m/rad, N/m for prismatic joints].

    Returns:
        The :class:`Modes`.

    Raises:
        ShapeError, NonFiniteError, ParameterError: Bad inputs.
        ConvergenceError: No stable equilibrium at θ (see :meth:`equilibrium`).
        SingularityError: The equilibrium with joint springs is unstable.
    """
    n = len(dyn.theta_v)
    stiff = None if joint_stiffness is None else _joint_stiffness(joint_stiffness, n)
    rows = dyn.coordinate_rows(stiff is not None)
    d = rows.size
    if (
        isinstance(count, (bool, np.bool_))
        or not isinstance(count, (int, np.integer))
        or not 1 <= count <= d
    ):
        raise ParameterError(f"count must be an integer from 1 to {d}, got {count!r}")
    eq = dyn.equilibrium(theta, payload)
    M = dyn.inertia(eq.q, joints=stiff is not None)
    K = dyn.tangent(eq.q, joints=stiff is not None)
    if stiff is not None:
        K[:n, :n] += np.diag(stiff)
    # LAPACK's dsygvx directly (scipy.linalg.eigh's own checks cost as much as the solve)
    w2, vectors, _, _, info = dsygvx(K, M, range="I", il=1, iu=count)
    if info != 0:
        raise SingularityError(
            f"the generalised eigenproblem of the modes at theta={eq.theta.tolist()} rad "
            f"failed (LAPACK dsygvx info={info})"
        )
    w2, vectors = w2[:count], vectors[:, :count]
    if w2[0] <= 0:
        raise SingularityError(
            f"the equilibrium at theta={eq.theta.tolist()} rad is unstable with joint "
            f"stiffness {None if stiff is None else stiff.tolist()}: its lowest "
            f"eigenvalue is {w2[0]:.6g} 1/s²"
        )
    frequencies = np.sqrt(w2) / (2 * math.pi)
    names = tuple(dyn.arm.joint_names) if stiff is not None else ()
    # centreline: positions and frame Jacobians at the equilibrium, all links at once
    model, data = dyn.model, dyn.data
    pin.computeJointJacobians(model, data, eq.q)
    pin.updateFramePlacements(model, data)
    R0 = dyn.base_inverse.rotation
    frames = dyn.segmented.segment_frames
    J = np.array(
        [pin.getFrameJacobian(model, data, int(f), pin.LOCAL_WORLD_ALIGNED) for f in frames.flat]
    )[:, :, rows]  # (m·(k + 1), 6, d)
    moved = (J.reshape(-1, d) @ vectors).reshape(len(J), 2, 3, count)  # (point, lin/ang, xyz, c)
    moved = np.einsum("ij,pajc->capi", R0, moved)  # (c, lin/ang, point, xyz) in O0
    size = np.linalg.norm(moved, axis=3).max(axis=2)  # (c, lin/ang)
    length = float(np.max(dyn.arm.link_lengths))
    by_d = size[:, 0] > 1e-9 * length * size[:, 1]
    scale = 1.0 / np.where(by_d, size[:, 0], size[:, 1])
    flat = moved.reshape(count, 2, -1)
    ref = np.where(by_d[:, None], flat[:, 0], flat[:, 1])
    scale *= np.sign(ref[np.arange(count), np.argmax(np.abs(ref), axis=1)])
    vectors *= scale
    moved *= scale[:, None, None, None]
    points = frames.shape[1]
    at = R0 @ np.array([data.oMf[int(f)].translation for f in frames.flat]).T
    centre = (at + dyn.base_inverse.translation[:, None]).T.reshape(-1, points, 3)
    disp, rot, line = {}, {}, {}
    for i, link in enumerate(dyn.arm.flexible_links):
        part = slice(i * points, (i + 1) * points)
        disp[link] = moved[:, 0, part]
        rot[link] = moved[:, 1, part]
        line[link] = centre[i]
    return Modes(
        frequencies=frequencies,
        shapes=disp,
        rotations=rot,
        vectors=vectors,
        coordinates=names + dyn.coordinates,
        centreline=line,
        equilibrium=eq,
    )


def modes(
    arm_or_beam: object,
    theta: ArrayLike,
    payload: object = 0.0,
    count: int = 3,
    segments: int | None = None,
    joint_stiffness: object = None,
) -> Modes:
    """Natural frequencies [Hz] and mode shapes of the arm about its static equilibrium.

    See :func:`natural_modes`.

    Args:
        arm_or_beam: A FlexibleArm with a BeamModel attached, or the BeamModel.
        theta: Joint angles, shape (n,) [rad].
        payload: Mass at the tip frame [kg], >= 0.
        count: Number of modes.
        segments: Segments per flexible link (None: the beam model's).
        joint_stiffness: None (joints locked) or joint stiffnesses [N·m/rad].

    Example:
        >>> import semiflex_pin as sf
        >>> from semiflex_pin.dynamics import modes
        >>> arm = sf.load_reference_arm()
        >>> m = modes(arm, [0.35, 0.52], payload=3.0, count=2, segments=8)
        >>> m.frequencies.round(1).tolist()  # doctest: +SKIP
        [25.0, 172.1]
    """
    return natural_modes(dynamics_of(arm_or_beam, segments), theta, payload, count, joint_stiffness)


def _joint_stiffness(value: object, n: int) -> np.ndarray:
    """One stiffness or one per joint, each finite and > 0, as an (n,) array."""
    try:
        arr = np.broadcast_to(np.asarray(value, dtype=float), (n,)).copy()
    except (TypeError, ValueError):
        arr = None
    if arr is None or not (np.isfinite(arr).all() and (arr > 0).all()):
        raise ParameterError(
            f"joint_stiffness must be one number or {n} numbers, each finite and > 0 "
            f"[N·m/rad], got {value!r}"
        )
    return arr
