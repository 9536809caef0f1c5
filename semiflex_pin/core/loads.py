"""Loads beyond gravity: a payload body held at the tip frame, external wrenches at frames.

Every call that takes ``payload`` takes a mass [kg] or a :class:`Payload` (mass, centre of
mass in the tip frame, inertia about it), and every call that takes ``loads`` takes a
sequence of :class:`Wrench` (a force and a torque at the origin of a named frame, expressed
in the world frame of ``arm.model`` or in that frame). :func:`as_payload` and
:func:`bind_wrenches` are the one place where both are checked: a mass becomes a point
:class:`Payload`, and each wrench's frame name is resolved on the arm (the error names the
closest frames).

Conventions:
    * ``expressed="world"``: force and torque in the world frame of ``arm.model``, the frame
      its gravity is given in (O0 when the base link is the URDF's root, as in most URDFs).
      A world wrench keeps its direction when the arm moves or bends (a dead load).
    * ``expressed="local"``: in the axes of the frame itself; it turns with the frame (on a
      nonlinear beam, a follower load).
    * The force acts at the frame's origin; the torque is a free moment.

A planar arm takes loads in its plane only (:class:`LoadPlane`, :data:`PLANE_TOL`):
:func:`bind_wrenches`, :func:`planar_payload` and :func:`arm_gravity` (the one place a
call reads gravity) refuse the others with :class:`~semiflex_pin.OutOfPlaneError`.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ..exceptions import OutOfPlaneError, ParameterError, ShapeError, UnknownNameError
from ..urdf import ROW_ORDER, ExtendedURDF
from ..validation import as_array, check_payload, check_payloads, is_numeric
from .layout import ArmLayout
from .pinocchio_data import placements

__all__ = [
    "EXPRESSED",
    "INERTIA_TOL",
    "PLANE_TOL",
    "BoundWrench",
    "LoadPlane",
    "Payload",
    "Wrench",
    "arm_gravity",
    "as_payload",
    "batch_payloads",
    "bind_wrenches",
    "load_plane",
    "planar_payload",
]

#: The frames a wrench may be expressed in.
EXPRESSED = ("world", "local")

#: Relative tolerance of the inertia checks (symmetry, positive semi-definiteness, triangle
#: inequality), relative to the largest entry.
INERTIA_TOL = 1e-9

#: Relative tolerance of the in-plane check of a planar arm's loads
#: (:class:`LoadPlane`): a force along the plane's normal is refused beyond this fraction of
#: the force's magnitude, a moment about an axis in the plane beyond this fraction of
#: |torque| + L·|force| (L the arm's size), gravity along the normal beyond this fraction of
#: |g|, a centre of mass off the plane beyond this fraction of L. 1e-6 passes the round-off
#: of loads computed in float32 (6e-8 per operation) and of the URDF's geometry, and what
#: it lets through changes a deflection by 1e-6 of the load's own, far below the model's
#: accuracy.
PLANE_TOL = 1e-6


def _read_only(arr: NDArray[np.float64]) -> NDArray[np.float64]:
    out = np.array(arr, dtype=float)
    out.setflags(write=False)
    return out


def _vector(value: object, name: str, unit: str) -> NDArray[np.float64]:
    if isinstance(value, (bool, np.bool_, str, bytes)) or not is_numeric(value):
        raise ShapeError(f"{name} must be 3 numbers [{unit}], got {value!r}")
    if np.iscomplexobj(np.asarray(value)):
        raise ShapeError(f"{name} must be 3 real numbers [{unit}], got {value!r}")
    return as_array(value, (3,), name, f" [{unit}]")


def _inertia(value: object) -> NDArray[np.float64]:
    """A (3, 3) rotational inertia: symmetric, positive semi-definite, triangle inequality."""
    if isinstance(value, (bool, np.bool_, str, bytes)) or not is_numeric(value):
        raise ShapeError(f"payload inertia must be a (3, 3) matrix [kg·m²], got {value!r}")
    arr = as_array(value, (3, 3), "payload inertia", " [kg·m²] about the centre of mass")
    scale = float(np.abs(arr).max())
    tol = INERTIA_TOL * scale
    asym = float(np.abs(arr - arr.T).max())
    if asym > tol:
        raise ParameterError(
            f"payload inertia must be symmetric, got {arr.tolist()} (|I - Iᵀ| = {asym:.3g} kg·m²)"
        )
    moments = np.linalg.eigvalsh(0.5 * (arr + arr.T))
    if moments[0] < -tol:
        raise ParameterError(
            f"payload inertia must be positive semi-definite, got {arr.tolist()} "
            f"(principal moments {moments.tolist()} kg·m²)"
        )
    if moments[0] + moments[1] < moments[2] - tol:
        raise ParameterError(
            f"payload inertia breaks the triangle inequality of a rigid body: principal "
            f"moments {moments.tolist()} kg·m², and {moments[0]:.6g} + {moments[1]:.6g} < "
            f"{moments[2]:.6g}"
        )
    return arr


@dataclass(frozen=True, init=False, eq=False)
class Payload:
    """A rigid body held at the tip frame: the tool, the part in the gripper.

    Attributes:
        mass: Its mass [kg], >= 0.
        com: Its centre of mass in the tip frame [m].
        inertia: Its rotational inertia about the centre of mass, in tip-frame axes
            [kg·m²] (zero for a point mass).

    Example:
        ``sf.Payload(2.0, com=(0.05, 0.0, 0.1), inertia=np.diag([0.01, 0.01, 0.004]))``
    """

    mass: float
    com: NDArray[np.float64]
    inertia: NDArray[np.float64]

    def __init__(
        self, mass: float, com: ArrayLike = (0.0, 0.0, 0.0), inertia: ArrayLike | None = None
    ) -> None:
        """Check and store a payload body.

        Args:
            mass: Mass [kg], a finite number >= 0.
            com: Centre of mass in the tip frame [m], 3 numbers.
            inertia: Rotational inertia about the centre of mass in tip-frame axes
                [kg·m²], (3, 3) symmetric positive semi-definite, its principal moments
                obeying the triangle inequality; None: a point mass.

        Raises:
            ShapeError: A value of the wrong shape or not numeric (bools and strings are not
                numbers here).
            NonFiniteError: A NaN or inf.
            ParameterError: A negative mass, or an inertia that no rigid body has.
        """
        if isinstance(mass, (bool, np.bool_, str, bytes)):
            raise ShapeError(f"payload mass must be a single number [kg], got {mass!r}")
        object.__setattr__(self, "mass", check_payload(mass))
        object.__setattr__(self, "com", _read_only(_vector(com, "payload com", "m")))
        rot = np.zeros((3, 3)) if inertia is None else _inertia(inertia)
        object.__setattr__(self, "inertia", _read_only(rot))

    @property
    def first_moment(self) -> NDArray[np.float64]:
        """The first moment mass · com, in the tip frame [kg·m]."""
        return self.mass * self.com

    @property
    def is_point(self) -> bool:
        """A point mass at the tip frame's origin (what a plain mass means)."""
        return not self.com.any() and not self.inertia.any()

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Payload):
            return NotImplemented
        return (
            self.mass == other.mass
            and bool(np.array_equal(self.com, other.com))
            and bool(np.array_equal(self.inertia, other.inertia))
        )

    def __hash__(self) -> int:
        return hash((self.mass, self.com.tobytes(), self.inertia.tobytes()))

    def __repr__(self) -> str:
        parts = [f"{self.mass!r}"]
        if self.com.any():
            parts.append(f"com={tuple(self.com.tolist())}")
        if self.inertia.any():
            parts.append(f"inertia={self.inertia.tolist()}")
        return f"Payload({', '.join(parts)})"


def as_payload(payload: object) -> Payload:
    """A payload argument (a mass [kg] or a :class:`Payload`) as a :class:`Payload`.

    Raises:
        ShapeError: Neither a single number nor a Payload.
        NonFiniteError: A NaN or inf.
        ParameterError: A negative mass.
    """
    if isinstance(payload, Payload):
        return payload
    if isinstance(payload, (bool, np.bool_, str, bytes)):
        raise ShapeError(f"payload must be a mass [kg] or a Payload, got {payload!r}")
    return Payload(check_payload(payload))


def batch_payloads(payloads: object, count: int) -> tuple[NDArray[np.float64], Payload | None]:
    """The payloads of a batch of ``count`` configurations: their masses and the one body.

    Args:
        payloads: (N,) masses [kg], one mass for every row, or one :class:`Payload` (the
            same body for every row).
        count: The batch size N.

    Returns:
        The masses, shape (N,) [kg], and the :class:`Payload` when one with a centre of mass
        or an inertia was given (None: point masses at the tip frame).

    Raises:
        ShapeError: Neither one number, a Payload nor N numbers.
        NonFiniteError: A NaN or inf.
        ParameterError: A negative mass (the message names the first).
    """
    if isinstance(payloads, Payload):
        return np.full(count, payloads.mass), None if payloads.is_point else payloads
    if isinstance(payloads, (bool, np.bool_, str, bytes)):
        raise ShapeError(
            f"payloads must be ({count},) masses [kg], one mass or a Payload, got {payloads!r}"
        )
    if is_numeric(payloads) and np.asarray(payloads).ndim == 0:
        return np.full(count, check_payload(payloads)), None
    return check_payloads(payloads, count), None


@dataclass(frozen=True, init=False, eq=False)
class Wrench:
    """A force and a torque on the arm at the origin of a named frame.

    One wrench for every configuration of a call, or one per configuration of a batch
    (``force`` and ``torque`` of shape (N, 3)).

    Attributes:
        frame: Name of the frame it acts at (a link, joint or added frame of the arm).
        force: (3,) or (N, 3) [N].
        torque: (3,) or (N, 3) [N·m], a free moment.
        expressed: ``"world"`` (the world frame of ``arm.model``: a dead load) or
            ``"local"`` (the frame's own axes: it turns with the frame; on a nonlinear
            beam a follower load).

    Example:
        A drill pushing the tool back with 50 N along its axis:
        ``sf.Wrench("tool0", force=(0, 0, -50), expressed="local")``.
    """

    frame: str
    force: NDArray[np.float64]
    torque: NDArray[np.float64]
    expressed: str

    def __init__(
        self,
        frame: str,
        force: ArrayLike = (0.0, 0.0, 0.0),
        torque: ArrayLike = (0.0, 0.0, 0.0),
        expressed: str = "world",
    ) -> None:
        """Check and store a wrench.

        Args:
            frame: Frame name.
            force: Force at the frame's origin [N], 3 numbers or (N, 3).
            torque: Free torque [N·m], 3 numbers or (N, 3).
            expressed: ``"world"`` or ``"local"``.

        Raises:
            ParameterError: ``frame`` not a non-empty string, or ``expressed`` not one of
                :data:`EXPRESSED`.
            ShapeError: Force or torque not (3,) or (N, 3), or of different N.
            NonFiniteError: A NaN or inf.
        """
        if not isinstance(frame, str) or not frame:
            raise ParameterError(f"wrench frame must be a frame name, got {frame!r}")
        if expressed not in EXPRESSED:
            raise ParameterError(
                f"wrench expressed must be one of {', '.join(map(repr, EXPRESSED))}, "
                f"got {expressed!r}"
            )
        f = _rows(force, f"wrench force at {frame!r}", "N")
        t = _rows(torque, f"wrench torque at {frame!r}", "N·m")
        if f.ndim == 2 and t.ndim == 2 and f.shape != t.shape:
            raise ShapeError(
                f"wrench at {frame!r}: force has {f.shape[0]} rows and torque {t.shape[0]}; "
                "give one row per configuration to both, or (3,) to one of them"
            )
        if f.ndim != t.ndim:  # one per configuration: broadcast the constant one
            count = max(f.shape[0] if f.ndim == 2 else 0, t.shape[0] if t.ndim == 2 else 0)
            f = np.broadcast_to(f, (count, 3)) if f.ndim == 1 else f
            t = np.broadcast_to(t, (count, 3)) if t.ndim == 1 else t
        object.__setattr__(self, "frame", frame)
        object.__setattr__(self, "force", _read_only(f))
        object.__setattr__(self, "torque", _read_only(t))
        object.__setattr__(self, "expressed", expressed)

    @property
    def count(self) -> int | None:
        """Configurations it has a row for (None: one wrench for every configuration)."""
        return None if self.force.ndim == 1 else int(self.force.shape[0])

    def row(self, index: int) -> Wrench:
        """The wrench of configuration ``index`` (itself when it is one for all)."""
        if self.count is None:
            return self
        return Wrench(self.frame, self.force[index], self.torque[index], self.expressed)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Wrench):
            return NotImplemented
        return (
            self.frame == other.frame
            and self.expressed == other.expressed
            and bool(np.array_equal(self.force, other.force))
            and bool(np.array_equal(self.torque, other.torque))
        )

    def __hash__(self) -> int:
        return hash((self.frame, self.expressed, self.force.tobytes(), self.torque.tobytes()))

    def __repr__(self) -> str:
        def text(a: NDArray[np.float64]) -> str:
            return str(tuple(a.tolist())) if a.ndim == 1 else f"<{a.shape[0]} rows>"

        torque = f", torque={text(self.torque)}" if self.torque.any() else ""
        return (
            f"Wrench({self.frame!r}, force={text(self.force)}{torque}, "
            f"expressed={self.expressed!r})"
        )


def _rows(value: object, name: str, unit: str) -> NDArray[np.float64]:
    if isinstance(value, (bool, np.bool_, str, bytes)) or not is_numeric(value):
        raise ShapeError(f"{name} must be 3 numbers or (N, 3) [{unit}], got {value!r}")
    raw = np.asarray(value)
    if np.iscomplexobj(raw):
        raise ShapeError(f"{name} must be real [{unit}], got {value!r}")
    shape = raw.shape if raw.ndim == 2 and raw.shape[1:] == (3,) else (3,)
    return as_array(raw, shape, name, f" [{unit}] (or (N, 3), one row per configuration)")


class _Frames(Protocol):
    """What :func:`bind_wrenches` needs of an arm: its frames and its plane (if planar)."""

    def frame_id(self, name: str) -> int: ...  # noqa: D102

    @property
    def frame_names(self) -> tuple[str, ...]: ...  # noqa: D102

    @property
    def load_plane(self) -> LoadPlane | None: ...  # noqa: D102


@dataclass(frozen=True)
class BoundWrench:
    """A :class:`Wrench` resolved on an arm.

    Attributes:
        frame_id: Pinocchio frame index in ``arm.model``.
        local: Expressed in the frame's axes (else in the world frame).
        force: (3,) or (N, 3) [N].
        torque: (3,) or (N, 3) [N·m].
        wrench: The wrench it was bound from.
    """

    frame_id: int
    local: bool
    force: NDArray[np.float64]
    torque: NDArray[np.float64]
    wrench: Wrench


def bind_wrenches(arm: _Frames, loads: object, count: int | None = None) -> tuple[BoundWrench, ...]:
    """Check ``loads`` (a sequence of :class:`Wrench`) and resolve their frames on ``arm``.

    Args:
        arm: The arm (its :meth:`frame_id` resolves the names).
        loads: None or a sequence of wrenches.
        count: The batch size N of the call; None for a single configuration (a wrench with
            one row per configuration is then refused).

    Returns:
        The bound wrenches, in the order given.

    Raises:
        ParameterError: ``loads`` not a sequence of Wrench.
        UnknownNameError: A frame the arm does not have (the message names the closest).
        ShapeError: A wrench with rows per configuration in a single call, or with a number
            of rows other than the batch's.
        OutOfPlaneError: On a planar arm, a wrench (any of its rows) with a part out of
            the arm's plane (:meth:`LoadPlane.check_wrench`).
    """
    if loads is None:
        return ()
    if isinstance(loads, Wrench):
        items: Sequence[object] = (loads,)
    elif isinstance(loads, (str, bytes)) or not isinstance(loads, Iterable):
        raise ParameterError(f"loads must be a sequence of sf.Wrench, got {loads!r}")
    else:
        items = tuple(loads)
    out = []
    for index, item in enumerate(items):
        if not isinstance(item, Wrench):
            raise ParameterError(f"loads[{index}] must be an sf.Wrench, got {item!r}")
        rows = item.count
        if rows is not None and rows != count:
            if count is None:
                raise ShapeError(
                    f"{item!r} has one row per configuration ({rows} rows), but this call "
                    "takes one configuration: give force and torque as 3 numbers"
                )
            raise ShapeError(f"{item!r} has {rows} rows, but the batch has {count} configurations")
        bound = BoundWrench(
            _frame(arm, item.frame), item.expressed == "local", item.force, item.torque, item
        )
        plane = arm.load_plane
        if plane is not None:
            plane.check_wrench(bound, item.frame)
        out.append(bound)
    return tuple(out)


def _heaviest(masses: object) -> float:
    """The largest of checked masses [kg] (one or a batch's), 0 for none."""
    return float(np.max(np.asarray(masses, dtype=float), initial=0.0))


def planar_payload(arm: _Frames, payload: object) -> None:
    """Refuse, on a planar arm, a payload whose centre of mass is off its plane.

    Args:
        arm: The arm.
        payload: A :class:`Payload`, a mass [kg] or a batch's masses, checked already (a
            point mass sits at the tip frame's origin: refused when that is off the plane).

    Raises:
        OutOfPlaneError: Its centre of mass off the plane (its weight's moment is out of it).
    """
    plane = arm.load_plane
    if plane is None:
        return
    if isinstance(payload, Payload):
        plane.check_payload(payload)
    elif plane.tip_off_plane:
        heaviest = _heaviest(payload)
        if heaviest > 0:
            plane.check_payload(Payload(heaviest))


def arm_gravity(arm: _Gravity, payload: object = 0.0) -> list[float]:
    """Gravity of ``arm.model`` in its world frame [m/s²], read now: the one place it is read.

    Args:
        arm: The arm.
        payload: The call's payload (a mass [kg], a batch's masses or a :class:`Payload`):
            gravity along a planar arm's normal is harmless only when nothing it bends
            has a mass.

    Returns:
        Its three components (Python floats).

    Raises:
        OutOfPlaneError: On a planar arm, a gravity with a part along the plane's normal
            that acts on a mass (the links', the bodies' or the payload's).
    """
    gravity: list[float] = arm.model.gravity.linear.tolist()
    plane = arm.load_plane
    if plane is not None and gravity != plane.accepted_gravity[0]:
        plane.check_gravity(gravity, payload)
    return gravity


def _frame(arm: _Frames, name: str) -> int:
    try:
        return arm.frame_id(name)
    except UnknownNameError as err:
        if err.candidates:
            close = difflib.get_close_matches(name, err.candidates, n=3, cutoff=0.4)
            hint = f"the closest: {', '.join(map(repr, close))}" if close else "none is close"
            raise UnknownNameError(
                f"wrench frame {name!r} is not a frame of the arm ({hint})",
                name=name,
                candidates=close or err.candidates,
            ) from None
        raise


# ---------------------------------------------------------------------- planar arms
def _text(values: NDArray[np.float64]) -> str:
    """A vector as ``(a, b, c)`` with 6 significant digits (no negative zeros)."""
    return "(" + ", ".join(f"{v:.6g}" for v in np.asarray(values, dtype=float) + 0.0) + ")"


@dataclass(frozen=True, eq=False)
class LoadPlane:
    """The plane of a planar arm, where every load must lie (see :func:`load_plane`).

    A planar arm's deflection rows (δx, δy, dφ) are in each O_i^I's x-y plane: a load
    with a part out of that plane (a force along the normal, a torque about an axis in
    the plane, a weight whose centre of mass is off the plane) would be dropped by them.
    Every moving joint of the arm turns about the normal (or slides across it), so the
    normal's components in any frame of the arm, and the distance of any frame from the
    plane, are the same at every θ and every planar deflection: they are taken once, at
    θ = 0.

    Attributes:
        normal: The plane's unit normal in the world frame of ``arm.model``.
        normals: (nframes, 3) the normal in each frame's own axes.
        offsets: (nframes,) signed distance of each frame's origin from the plane [m].
        origin: A point of the plane in the world frame [m] (O_1^I at θ = 0).
        mass: The mass the flexible links carry, their own included [kg]: the bodies of
            the joint that moves the first flexible link and of every joint beyond it.
        length: The arm's size [m] (the farthest frame from :attr:`origin`): the lever
            the tolerance of a moment is taken at.
        tip_frame_id: Pinocchio index of the tip frame (the payload's frame).
        rows: The planar rows' names, for the messages.
        unit: :attr:`normal` as Python floats (the check of gravity at each call).
        body: The first body of the URDF that the flexible links carry with its centre of
            mass off the plane, (link name, mass [kg], distance [m]); None: none. Gravity
            on it is refused (its weight's moment is out of the plane).
        tip_off_plane: The tip frame's origin is not exactly on the plane (a point
            payload there is then checked too).
    """

    normal: NDArray[np.float64]
    normals: NDArray[np.float64]
    offsets: NDArray[np.float64]
    origin: NDArray[np.float64]
    mass: float
    length: float
    tip_frame_id: int
    rows: tuple[str, ...]
    unit: tuple[float, float, float]
    tip_off_plane: bool
    body: tuple[str, float, float] | None
    #: [the last gravity :meth:`check_gravity` found in the plane and on no body off it]:
    #: it holds for any payload, so :func:`arm_gravity` checks a gravity once.
    accepted_gravity: list[list[float] | None] = field(default_factory=lambda: [None])

    def _refuse(self, what: str, part: str, normal: NDArray[np.float64], axes: str) -> None:
        raise OutOfPlaneError(
            f"{what} is not in the plane of this planar arm (normal {_text(np.round(normal, 12))} "
            f"in {axes}): {part}, which its in-plane rows ({', '.join(self.rows)}) would "
            "drop; load the arm with dofs='spatial' to take it"
        )

    def check_wrench(self, bound: BoundWrench, frame: str) -> None:
        """Refuse a wrench (every row of it) with a part out of the plane.

        Its force along the normal, and its moment about axes in the plane at the plane:
        its torque's in-plane part plus its force's moment from its frame's distance to
        the plane.
        """
        fid = bound.frame_id
        n = self.normals[fid] if bound.local else self.normal
        if bound.force.ndim == 1 and self._in_plane(bound, n):
            return
        force = np.atleast_2d(bound.force)
        torque = np.atleast_2d(bound.torque)
        along = force @ n
        inplane_force = force - along[:, None] * n
        moment = torque - (torque @ n)[:, None] * n + self.offsets[fid] * np.cross(n, inplane_force)
        size = np.linalg.norm(force, axis=1)
        scale = np.linalg.norm(torque, axis=1) + self.length * size
        bad_force = np.abs(along) > PLANE_TOL * size
        bad_moment = np.linalg.norm(moment, axis=1) > PLANE_TOL * scale
        bad = np.flatnonzero(bad_force | bad_moment)
        if not bad.size:
            return
        r = int(bad[0])
        what = repr(bound.wrench) + (f" (row {r})" if bound.force.ndim == 2 else "")
        parts = []
        if bad_force[r]:
            parts.append(f"its force has {along[r] + 0.0:.6g} N along the normal")
        if bad_moment[r]:
            lever = ""
            if abs(self.offsets[fid]) * size[r] > PLANE_TOL * scale[r]:
                lever = f" (its frame is {self.offsets[fid] + 0.0:.6g} m off the plane)"
            parts.append(f"it has a moment {_text(moment[r])} N·m about axes in the plane{lever}")
        axes = f"the axes of frame {frame!r}" if bound.local else "the world frame"
        self._refuse(what, " and ".join(parts), n, axes)

    def _in_plane(self, bound: BoundWrench, normal: NDArray[np.float64]) -> bool:
        """The test of :meth:`check_wrench` for one row, on Python floats (a single call)."""
        n0, n1, n2 = normal.tolist()
        f0, f1, f2 = bound.force.tolist()
        t0, t1, t2 = bound.torque.tolist()
        h = float(self.offsets[bound.frame_id])
        along = f0 * n0 + f1 * n1 + f2 * n2
        size = math.sqrt(f0 * f0 + f1 * f1 + f2 * f2)
        if abs(along) > PLANE_TOL * size:
            return False
        spin = t0 * n0 + t1 * n1 + t2 * n2  # moment: t - (t·n)·n + h·n × f
        m0 = t0 - spin * n0 + h * (n1 * f2 - n2 * f1)
        m1 = t1 - spin * n1 + h * (n2 * f0 - n0 * f2)
        m2 = t2 - spin * n2 + h * (n0 * f1 - n1 * f0)
        scale = math.sqrt(t0 * t0 + t1 * t1 + t2 * t2) + self.length * size
        return math.sqrt(m0 * m0 + m1 * m1 + m2 * m2) <= PLANE_TOL * scale

    def check_payload(self, body: Payload) -> None:
        """Refuse a payload body whose centre of mass is off the plane (its weight's moment)."""
        n = self.normals[self.tip_frame_id]
        off = float(self.offsets[self.tip_frame_id] + body.com @ n)
        if body.mass > 0 and abs(off) > PLANE_TOL * (self.length + float(np.linalg.norm(body.com))):
            self._refuse(
                repr(body),
                f"its centre of mass is {off + 0.0:.6g} m off the plane (its weight's moment "
                "is out of the plane)",
                n,
                "the tip frame's axes",
            )

    def check_gravity(self, gravity: list[float], payload: object = 0.0) -> None:
        """Refuse a gravity (world frame [m/s²]) with a part along the normal on a mass.

        Args:
            gravity: Its three components.
            payload: A mass [kg], masses or a :class:`Payload`: with no mass on the links
                (:attr:`mass` zero) and none in the payload, gravity loads nothing.

        Raises:
            OutOfPlaneError: Gravity along the normal on a mass, or any gravity on a body
                off the plane (:attr:`body`).
        """
        g0, g1, g2 = gravity
        n0, n1, n2 = self.unit
        along = g0 * n0 + g1 * n1 + g2 * n2
        size = g0 * g0 + g1 * g1 + g2 * g2
        if along * along <= PLANE_TOL**2 * size:
            if self.body is None or size == 0.0:
                self.accepted_gravity[0] = list(gravity)
                return
            name, mass, off = self.body
            self._refuse(
                f"the body of link {name!r} ({mass:.6g} kg)",
                f"its centre of mass is {off + 0.0:.6g} m off the plane (under gravity "
                f"{_text(np.array(gravity))} m/s², its weight's moment is out of the plane)",
                self.normal,
                "the world frame",
            )
        mass = payload.mass if isinstance(payload, Payload) else _heaviest(payload)
        if self.mass > 0 or mass > 0:
            self._refuse(
                f"gravity {_text(np.array(gravity))} m/s² (arm.model.gravity.linear)",
                f"it has {along + 0.0:.6g} m/s² along the normal",
                self.normal,
                "the world frame",
            )


class _Gravity(Protocol):
    """What :func:`arm_gravity` needs of an arm."""

    @property
    def model(self) -> pin.Model: ...  # noqa: D102

    @property
    def load_plane(self) -> LoadPlane | None: ...  # noqa: D102


class _Arm(Protocol):
    """What :func:`load_plane` needs of an arm."""

    @property
    def dofs(self) -> str: ...  # noqa: D102

    @property
    def model(self) -> pin.Model: ...  # noqa: D102

    @property
    def layout(self) -> ArmLayout: ...  # noqa: D102

    @property
    def extended(self) -> ExtendedURDF: ...  # noqa: D102

    def frame_id(self, name: str) -> int: ...  # noqa: D102

    def thread_data(self) -> pin.Data | None: ...  # noqa: D102


def load_plane(arm: _Arm) -> LoadPlane | None:
    """The plane of a planar arm whose loads must lie in it, or None (nothing to check).

    None for a spatial arm, an arm without flexible links (its joints' deflection takes
    every load), and a planar arm whose links do not all bend in one plane (O_i^I's z
    axes not parallel, O_i^I off one plane, or a moving joint that turns about another
    axis or slides along the normal): each link's rows are then in its own plane, which
    moves with θ.

    Args:
        arm: The arm (an :class:`~semiflex_pin.core.ArmModel`).
    """
    layout = arm.layout
    if arm.dofs != "planar" or not layout.ideal_frame_ids:
        return None
    model = arm.model
    data = placements(model, layout.neutral, arm.thread_data())  # the arm's Data, if any
    first = data.oMf[layout.ideal_frame_ids[0]]
    normal = np.array(first.rotation[:, 2])
    origin = np.array(first.translation)
    points = np.array([f.translation for f in data.oMf])
    length = max(float(np.linalg.norm(points - origin, axis=1).max()), 1e-3)
    if not _frames_in_plane(layout, data, origin, normal, length):
        return None
    if not _joints_in_plane(model, layout, data, normal):
        return None
    normals = np.array([f.rotation.T @ normal for f in data.oMf])
    offsets = (points - origin) @ normal
    first_link = model.frames[layout.ideal_frame_ids[0]].parentJoint  # O_1^I's link's joint
    while first_link in layout.virtual_joint_ids:
        first_link = model.parents[first_link]
    carried = set(model.subtrees[first_link])
    mass = sum(model.inertias[j].mass for j in carried)
    body = _body_off_plane(arm, data, carried, origin, normal, length)
    return LoadPlane(
        normal=_read_only(normal),
        normals=_read_only(normals),
        offsets=_read_only(offsets),
        origin=_read_only(origin),
        mass=float(mass),
        length=length,
        tip_frame_id=int(layout.tip_frame_id),
        rows=ROW_ORDER["planar"],
        unit=(float(normal[0]), float(normal[1]), float(normal[2])),
        tip_off_plane=bool(offsets[layout.tip_frame_id] != 0.0),
        body=body,
    )


def _frames_in_plane(
    layout: ArmLayout,
    data: pin.Data,
    origin: NDArray[np.float64],
    normal: NDArray[np.float64],
    length: float,
) -> bool:
    """Whether every O_i^I has its z axis along ``normal`` and lies in the plane [m]."""
    for fid in layout.ideal_frame_ids:
        placement = data.oMf[fid]
        if (
            np.linalg.norm(np.cross(placement.rotation[:, 2], normal)) > PLANE_TOL
            or abs(float((placement.translation - origin) @ normal)) > PLANE_TOL * length
        ):
            return False
    return True


def _joints_in_plane(
    model: pin.Model, layout: ArmLayout, data: pin.Data, normal: NDArray[np.float64]
) -> bool:
    """Whether every moving joint turns about ``normal`` or slides in the plane."""
    theta_q = {int(q) for q in layout.theta_q_indices}
    for j in range(1, model.njoints):
        jmodel = model.joints[j]
        mimic = jmodel.shortname() == "JointModelMimic"
        if j in layout.virtual_joint_ids or not (mimic or int(jmodel.idx_q) in theta_q):
            continue
        jdata = jmodel.createData()
        jmodel.calc(jdata, layout.neutral)
        rotation = data.oMi[j].rotation
        for column in np.asarray(jdata.S).reshape(6, -1).T:
            linear, angular = rotation @ column[:3], rotation @ column[3:]
            if np.linalg.norm(np.cross(angular, normal)) > PLANE_TOL * np.linalg.norm(
                angular
            ) or abs(float(linear @ normal)) > PLANE_TOL * np.linalg.norm(linear):
                return False
    return True


def _body_off_plane(
    arm: _Arm,
    data: pin.Data,
    carried: set[int],
    origin: NDArray[np.float64],
    normal: NDArray[np.float64],
    length: float,
) -> tuple[str, float, float] | None:
    """The first URDF body the links carry whose centre of mass is off the plane.

    Returns:
        Its name, its mass [kg] and its offset along the normal [m]; None when none is.
    """
    model = arm.model
    for link in arm.extended.urdf.robot.links:  # the URDF's bodies, before any merging
        inertial = link.inertial
        if inertial is None or not inertial.mass or not model.existFrame(link.name):
            continue
        fid = arm.frame_id(link.name)
        if model.frames[fid].parentJoint not in carried:
            continue
        com = np.zeros(3) if inertial.origin is None else np.asarray(inertial.origin)[:3, 3]
        off = float((data.oMf[fid].act(com) - origin) @ normal)
        if abs(off) > PLANE_TOL * length:
            return (str(link.name), float(inertial.mass), off)
    return None
