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
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..exceptions import ParameterError, ShapeError, UnknownNameError
from ..validation import as_array, check_payload, check_payloads, is_numeric

__all__ = [
    "EXPRESSED",
    "INERTIA_TOL",
    "BoundWrench",
    "Payload",
    "Wrench",
    "as_payload",
    "batch_payloads",
    "bind_wrenches",
]

#: The frames a wrench may be expressed in.
EXPRESSED = ("world", "local")

#: Relative tolerance of the inertia checks (symmetry, positive semi-definiteness, triangle
#: inequality), relative to the largest entry.
INERTIA_TOL = 1e-9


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
    """What :func:`bind_wrenches` needs of an arm: its frame resolver and frame names."""

    def frame_id(self, name: str) -> int: ...  # noqa: D102

    @property
    def frame_names(self) -> tuple[str, ...]: ...  # noqa: D102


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
        out.append(
            BoundWrench(
                _frame(arm, item.frame), item.expressed == "local", item.force, item.torque, item
            )
        )
    return tuple(out)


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
