"""Natural frequencies and mode shapes of the segmented arm about its static equilibrium.

The generalised eigenproblem of the tangent stiffness (springs plus the geometric stiffness
of gravity, ∂g/∂z) and the joint-space inertia of :class:`~.model.SegmentedDynamics` with
the links' consistent mass (:mod:`.consistent`), the actuated joints locked, or on the
beam model's joint springs.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike
from scipy.linalg.lapack import dsygvx

from ..deflection.nonlinear import Equilibrium
from ..exceptions import InvalidOptionError, ParameterError, SingularityError
from ..threads import locked, new_lock
from ..validation import outside_stacklevel
from .consistent import consistent_inertia, node_jacobians
from .model import SegmentedDynamics, dynamics_of

if TYPE_CHECKING:
    import pinocchio as pin

__all__ = ["Modes", "modes", "natural_modes"]

#: What :class:`Modes` makes on first use: the scaled vectors, then link → shapes, rotations
#: and centreline.
_Made = tuple[np.ndarray, dict[str, np.ndarray], dict[str, np.ndarray], dict[str, np.ndarray]]
#: What it makes them from (:func:`_mode_shapes`).
_ShapeInputs = tuple[np.ndarray, np.ndarray, list, np.ndarray, float, int, tuple[str, ...]]


@dataclass(frozen=True)
class Modes:
    """Natural vibration modes about a static equilibrium.

    The mode vectors and shapes (:attr:`vectors`, :attr:`shapes`, :attr:`rotations`,
    :attr:`centreline`) are made on first access of any of them, from what the call kept
    of the centreline points' Jacobians and placements (thread-safe, the same values
    whenever made): a caller that reads the frequencies only does not pay for them.

    Attributes:
        frequencies: (count,) natural frequencies, ascending [Hz].
        shapes: Link name → (count, k + 1, 3): displacement in O0 of the link's centreline
            points (its start and the end of each segment) per mode, each mode scaled so
            that its largest centreline displacement is 1 (modes that do not move the
            centreline, such as pure torsion, are scaled by their largest rotation instead;
            an arm without flexible links: its tip's displacement). Empty without
            flexible links.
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
        joints: Indices in θ of the joints on springs, whose rows lead :attr:`vectors`
            (empty: joints locked).
    """

    frequencies: np.ndarray
    coordinates: tuple[str, ...]
    equilibrium: Equilibrium
    joints: np.ndarray
    _lazy: _ModeShapes = field(repr=False)

    @property
    def vectors(self) -> np.ndarray:
        """(d, count) the mode vectors on :attr:`coordinates` [m, rad] (class docstring)."""
        return self._lazy.get()[0]

    @property
    def shapes(self) -> dict[str, np.ndarray]:
        """Link name → (count, k + 1, 3) displacements in O0 (class docstring)."""
        return self._lazy.get()[1]

    @property
    def rotations(self) -> dict[str, np.ndarray]:
        """Link name → (count, k + 1, 3) rotation vectors in O0 [rad] (class docstring)."""
        return self._lazy.get()[2]

    @property
    def centreline(self) -> dict[str, np.ndarray]:
        """Link name → (k + 1, 3) the centreline points in O0 [m] (class docstring)."""
        return self._lazy.get()[3]


class _ModeShapes:
    """The normalised vectors and the shapes of a :class:`Modes`, made once, on first use.

    Keeps the vectors as LAPACK gave them, the points' motions in their own axes, their
    placements and the few numbers of the model the shapes need (not the model), until
    :meth:`get` makes the shapes (:func:`_mode_shapes`); pickled as the made shapes.
    """

    def __init__(
        self,
        dyn: SegmentedDynamics,
        vectors: np.ndarray,
        local: np.ndarray,
        placements: list[pin.SE3],
    ) -> None:
        points = dyn.segmented.segment_frames.shape[1] if dyn.consistent_mass.ids else 1
        self._inputs: _ShapeInputs | None = (
            vectors,
            local,
            placements,
            dyn.base_inverse_matrix,
            1e-9 * dyn.length,  # by the displacement, or the rotation where it has none
            points,
            dyn.arm.flexible_links,
        )
        self._made: _Made | None = None
        self._lock = new_lock()

    def get(self) -> _Made:
        """(vectors, shapes, rotations, centreline), made on the first call."""
        with self._lock:
            if self._made is None:
                assert self._inputs is not None
                self._made = _mode_shapes(*self._inputs)
                self._inputs = None  # the points' motions are no longer held
            return self._made

    def __getstate__(self) -> dict[str, object]:
        """The made shapes (made now if they were not)."""
        return {"made": self.get()}

    def __setstate__(self, state: dict[str, object]) -> None:
        """Restore the made shapes, with a new lock."""
        self._inputs = None
        self._made = state["made"]  # type: ignore[assignment]
        self._lock = new_lock()


@locked
def natural_modes(
    dyn: SegmentedDynamics,
    theta: ArrayLike,
    payload: object = 0.0,
    count: int = 3,
    joint_stiffness: object = None,
    loads: object = (),
) -> Modes:
    """Natural frequencies and mode shapes of ``dyn`` about the static equilibrium at θ.

    Small vibrations about the equilibrium x* (:meth:`SegmentedDynamics.equilibrium`) solve
    K_t·φ = ω²·M·φ (LAPACK's ``dsygvx``, the ``count`` lowest), M the joint-space inertia
    of the rigid bodies (CRBA, the payload body's mass, centre of mass and inertia
    included) with the links' consistent mass in place of their lumps
    (:func:`~.consistent.consistent_inertia`: the finite-element model's mass with k
    elements per link, whose frequencies converge as 1/k⁴), and K_t the
    tangent stiffness: the springs' Hessian plus the geometric stiffness of the static
    load ∂τ/∂x (gravity and the wrenches), both at x*. The joints of the beam model's
    ``joint_stiffness`` (``BeamModel(..., joint_stiffness=...)``) are coordinates on their
    springs (their link side at θ + Δθ in the equilibrium, θ the motor side, held); the
    other joints are locked. Under a follower wrench (``expressed="local"``) or a
    spatial dead torque K_t is not symmetric: the eigenproblem is then solved as a
    general one (scipy's ``eig``), and refused when a mode's ω² is not real and positive
    (flutter or divergence).

    Args:
        dyn: The model.
        theta: Joint angles, shape (n,) [rad].
        payload: Mass at the tip frame [kg], >= 0, or a :class:`~semiflex_pin.Payload`.
        count: Number of modes, 1 to the number of coordinates.
        joint_stiffness: Deprecated (a :class:`DeprecationWarning`): one stiffness or one
            per joint, each > 0 [N·m/rad], for a beam model without ``joint_stiffness``:
            every joint on a spring about the equilibrium at θ, the servo holding the
            static torque (no joint deflection). Give the stiffness to the beam model
            instead; both at once are refused.
        loads: External wrenches (:class:`~semiflex_pin.Wrench`).

    Returns:
        The :class:`Modes`.

    Raises:
        ShapeError, NonFiniteError, ParameterError: Bad inputs.
        InvalidOptionError: ``joint_stiffness`` given with a beam model that has its own.
        UnknownNameError: A wrench at a frame the arm does not have.
        ConvergenceError: No stable equilibrium at θ (see :meth:`equilibrium`).
        SingularityError: The equilibrium is unstable (with joint springs, or under the
            wrenches).
    """
    stiff, joints = _mode_joints(dyn, joint_stiffness)
    rows = dyn.coordinate_rows(joints)
    d = rows.size
    if not (type(count) is int and 1 <= count <= d) and (  # the plain case first
        isinstance(count, (bool, np.bool_))
        or not isinstance(count, (int, np.integer))
        or not 1 <= count <= d
    ):
        raise ParameterError(f"count must be an integer from 1 to {d}, got {count!r}")
    eq = dyn.equilibrium(theta, payload, loads)
    # the centreline points' Jacobians and placements: the consistent mass, then the shapes
    J, placements = node_jacobians(dyn, eq.q, rows)  # (m·(k + 1), 6, d) local, their SE3s
    M = consistent_inertia(dyn, eq.q, joints, (J, placements))
    K = dyn.tangent(eq.q, joints, eq.loads)
    nc = joints.size
    if nc:
        K[:nc, :nc] += np.diag(np.asarray(stiff)[joints])
    w2, vectors = _eigen(K, M, count, eq)
    if w2[0] <= 0:
        raise SingularityError(
            f"the equilibrium at theta={eq.theta.tolist()} rad is unstable with joint "
            f"stiffness {None if stiff is None else stiff.tolist()}: its lowest "
            f"eigenvalue is {w2[0]:.6g} 1/s²"
        )
    frequencies = np.sqrt(w2) / (2 * math.pi)
    coordinates = dyn.coordinates  # the compliant joints', then the virtual joints'
    if joints is not dyn.compliant:
        names = tuple(dyn.arm.joint_names[int(j)] for j in joints)
        coordinates = names + coordinates[dyn.compliant.size :]
    d = J.shape[2]
    local = vectors.T @ J.reshape(-1, d).T  # (count, p·6): the points' motions, own axes
    return Modes(
        frequencies=frequencies,
        coordinates=coordinates,
        equilibrium=eq,
        joints=joints.copy(),  # not the model's own array
        _lazy=_ModeShapes(dyn, vectors, local, placements),
    )


def _mode_joints(
    dyn: SegmentedDynamics, joint_stiffness: object
) -> tuple[np.ndarray | None, np.ndarray]:
    """The joints on springs in the modes and their stiffness [N·m/rad] (None: none).

    The beam model's compliant joints, or (deprecated) every joint on ``joint_stiffness``.

    Raises:
        InvalidOptionError: ``joint_stiffness`` given with a beam model that has its own.
    """
    if joint_stiffness is None:  # the beam model's: its compliant joints are coordinates
        return dyn.joint_stiffness, dyn.compliant
    if dyn.joint_stiffness is not None:
        raise InvalidOptionError(
            f"joint_stiffness={joint_stiffness!r} given to modes, and the beam model has "
            f"its own joint_stiffness ({dyn.joint_stiffness.tolist()} N·m/rad): give it "
            "once, to the beam model (BeamModel(..., joint_stiffness=...))"
        )
    warnings.warn(
        "modes(joint_stiffness=...) is deprecated: give the stiffness to the beam model "
        "(BeamModel(..., joint_stiffness=...)), whose joints also deflect under the "
        "static load; this argument keeps them at theta (the servo holding the static "
        "torque)",
        DeprecationWarning,
        stacklevel=outside_stacklevel(),
    )
    stiff = _joint_stiffness(joint_stiffness, len(dyn.theta_v))
    return stiff, np.arange(stiff.size)


def _mode_shapes(
    vectors: np.ndarray,
    local: np.ndarray,
    placements: list[pin.SE3],
    base_inverse: np.ndarray,
    tol: float,
    points: int,
    links: tuple[str, ...],
) -> _Made:
    """The normalised modes; each link's displacements, rotations and centreline.

    Each mode is scaled to a largest displacement of 1 (its largest rotation where it has
    no displacement), positive where largest.

    Args:
        vectors: (d, count) the modes on the coordinates (not changed).
        local: (count, p·6) their motions of the centreline points, ``vectors.T @ J.T``
            with J (p·6, d) the points' Jacobians in their own axes.
        placements: The p points' placements in the world.
        base_inverse: (4, 4) the world → O0 placement.
        tol: The displacement [m] below which a mode is scaled by its rotation, per
            radian of it.
        points: Points per flexible link.
        links: The flexible links.

    Returns:
        The scaled vectors (d, count); link → (count, points, 3) displacements [m] and
        rotations [rad] in O0, and link → (points, 3) the centreline in O0 [m].
    """
    count, p = vectors.shape[1], len(placements)
    # the centreline points' displacements and rotations in O0, all links at once
    homogeneous = np.array([placement.homogeneous for placement in placements])
    frames = base_inverse @ homogeneous  # (p, 4, 4): the points' frames in O0
    moved = local.reshape(count, p, 2, 3) @ frames[:, :3, :3].swapaxes(1, 2)  # (c, p, lin/ang, xyz)
    # per mode and part (lin/ang): the largest squared norm over the points, and where its
    # entry largest in magnitude sits (the first where tied); then a few Python scalars
    squares = np.einsum("cpai,cpai->cap", moved, moved).max(axis=2).tolist()
    flat = moved.transpose(0, 2, 1, 3).reshape(count, 2, -1)  # (c, lin/ang, point·xyz)
    largest = np.abs(flat).argmax(axis=2).tolist()
    signs, sizes = [], []
    for c, ((a, b), where) in enumerate(zip(squares, largest)):
        a, b = math.sqrt(a), math.sqrt(b)
        part = 0 if a > tol * b else 1
        value = flat[c, part, where[part]]
        signs.append(1.0 if value > 0 else -1.0 if value < 0 else 0.0)
        sizes.append(b if part else a)
    scale = np.divide(signs, sizes)
    vectors = vectors * scale
    moved *= scale[:, None, None, None]
    centre = frames[:, :3, 3].reshape(-1, points, 3)
    disp, rot, line = {}, {}, {}
    for i, link in enumerate(links):
        at = slice(i * points, (i + 1) * points)
        disp[link] = moved[:, at, 0]
        rot[link] = moved[:, at, 1]
        line[link] = centre[i]
    return vectors, disp, rot, line


def modes(
    arm_or_beam: object,
    theta: ArrayLike,
    payload: object = 0.0,
    count: int = 3,
    segments: int | None = None,
    joint_stiffness: object = None,
    loads: object = (),
) -> Modes:
    """Natural frequencies [Hz] and mode shapes of the arm about its static equilibrium.

    See :func:`natural_modes`.

    Args:
        arm_or_beam: A FlexibleArm with a BeamModel attached, or the BeamModel.
        theta: Joint angles, shape (n,) [rad].
        payload: Mass at the tip frame [kg], >= 0, or a :class:`~semiflex_pin.Payload`.
        count: Number of modes.
        segments: Segments per flexible link (None: the beam model's).
        joint_stiffness: Deprecated: see :func:`natural_modes` (the beam model's
            ``joint_stiffness`` is the one place for it).
        loads: External wrenches (:class:`~semiflex_pin.Wrench`).

    Example:
        >>> import semiflex_pin as sf
        >>> from semiflex_pin.dynamics import modes
        >>> arm = sf.load_reference_arm()
        >>> m = modes(arm, [0.35, 0.52], payload=3.0, count=2, segments=8)
        >>> m.frequencies.round(1).tolist()  # doctest: +SKIP
        [25.0, 172.2]
    """
    return natural_modes(
        dynamics_of(arm_or_beam, segments), theta, payload, count, joint_stiffness, loads
    )


def _eigen(
    K: np.ndarray, M: np.ndarray, count: int, eq: Equilibrium
) -> tuple[np.ndarray, np.ndarray]:
    """The ``count`` lowest ω² [1/s²] and vectors of K·φ = ω²·M·φ (see :func:`natural_modes`).

    A symmetric K (every K without wrenches: :meth:`~.model.SegmentedDynamics.tangent`
    makes it exactly so) goes to LAPACK's ``dsygvx`` as M·φ = μ·K·φ, the ``count``
    largest μ = 1/ω². ``dsygvx`` finds each eigenvalue to an absolute error of about
    ε·(its largest one) of the reduced problem: on M·φ = μ·K·φ that is ε·μ_max =
    ε/ω²_min, the lowest modes to full precision, where K·φ = ω²·M·φ would give them
    ε·ω²_max/ω²_min (1e-10 on the reference arm, whose thin sections' small rotary
    inertia puts the highest mode 1e6 above the lowest). A K that is not positive
    definite (an unstable equilibrium) is solved as K·φ = ω²·M·φ, for its lowest ω².
    """
    symmetric = not eq.loads
    if not symmetric:
        scale = float(np.abs(K).max()) or 1.0
        symmetric = float(np.abs(K - K.T).max()) <= 1e-12 * scale
        K = 0.5 * (K + K.T) if symmetric else K
    if symmetric:
        d = K.shape[0]
        # LAPACK's dsygvx directly (scipy.linalg.eigh's own checks cost as much as the solve)
        mu, vectors, _, _, info = dsygvx(M, K, range="I", il=d - count + 1, iu=d)
        if info == 0:
            return 1.0 / mu[count - 1 :: -1], vectors[:, count - 1 :: -1]
        if info > d:  # K is not positive definite: its lowest ω² for the caller's message
            w2, vectors, _, _, info = dsygvx(K, M, range="I", il=1, iu=count)
        if info != 0:
            raise SingularityError(
                f"the generalised eigenproblem of the modes at theta={eq.theta.tolist()} rad "
                f"failed (LAPACK dsygvx info={info})"
            )
        return w2[:count], vectors[:, :count]
    values, vectors = scipy.linalg.eig(K, M)
    order = np.argsort(values.real)
    values, vectors = values[order], vectors[:, order]
    w2 = values.real[:count]
    bad = np.abs(values.imag[:count]) > 1e-9 * np.abs(values[:count])
    if bad.any() or not w2[0] > 0:
        loads = ", ".join(load.label for load in eq.loads)
        raise SingularityError(
            f"the equilibrium at theta={eq.theta.tolist()} rad under loads [{loads}] has no "
            f"real vibration modes (lowest eigenvalues {values[:count].tolist()} 1/s²: "
            "flutter or divergence under the follower load)"
        )
    vectors = vectors[:, :count].real
    return w2, vectors / np.linalg.norm(vectors, axis=0)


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
