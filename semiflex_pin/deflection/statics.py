"""The gravity statics of an arm compiled into straight-line code: one configuration or many.

The beam model loads each flexible link by the weight of everything beyond its distal frame
O_i^I (and the payload at the tip frame), on the undeformed arm. :class:`Statics` builds
that computation once per model, at set-up, from the Pinocchio model: the tree of the
joints that move with θ (actuated joints, and mimic joints that follow them), every body
lumped onto the nearest moving joint at or above it, the payload point. Its recursion —
gravity into every moving frame (root to tip), mass and first moment of every subtree (tip
to root), the wrench across each O_i^I and the deflection rows ``C·wrench + D·g`` — runs
once, at set-up, on symbolic scalars (:class:`_Sym`) that record each multiplication and
addition as one line of Python, drop the terms with a zero coefficient and carry their
derivatives d/dθ_k along (forward mode). The recorded lines, less the ones no output needs,
are compiled into three functions: the deflection rows with the squared terms of the range
bound (:meth:`~semiflex_pin.deflection.BeamModel.error_bound`), the wrenches, and (recorded
with the derivatives at its first use) the same rows with the Jacobian. They take the
joint angles, the payload and gravity and run on Python floats (one configuration,
``math.sin``) and on numpy (C,) arrays (a chunk, ``np.sin``) alike: the single call, the
batch, the Jacobian and the batch Jacobian are one computation.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..core import ArmLayout, Placements, placements

__all__ = [
    "PLAIN",
    "BeamPoint",
    "MovingJoint",
    "Program",
    "Signature",
    "Statics",
    "StaticsFunction",
    "moving_joints",
]

#: A compiled function: (θ rows, payload, gx, gy, gz, sin, cos) → a tuple of values
#: (floats for one configuration, (C,) arrays or floats for a chunk).
StaticsFunction = Callable[..., tuple[Any, ...]]

#: A compile-time value: a constant, or the name of a local of the generated code.
_Term = float | str


class _Code:
    """Straight-line code being recorded: one line per operation, constants folded.

    A line is (local, form, operands): ``form`` a format string with ``{0}``, ``{1}`` where
    the operands go (locals of the code, the function's inputs, constants).
    """

    def __init__(self) -> None:
        self.lines: list[tuple[str, str, tuple[_Term, ...]]] = []
        self.known: dict[str, str] = {}  # expression → the local that holds it

    def emit(self, form: str, *operands: _Term) -> str:
        """A local holding ``form`` of ``operands`` (the same local for the same expression)."""
        key = form.format(*map(self.text, operands))
        name = self.known.get(key)
        if name is None:
            name = self.known[key] = f"t{len(self.lines)}"
            self.lines.append((name, form, operands))
        return name

    @staticmethod
    def text(x: _Term) -> str:
        """A term as source: a local's name, or a constant that reads back as the same float.

        ``repr`` does that for finite floats; an infinity or a NaN (which set-up checks
        refuse before they get here) is written ``float('inf')``, not as a bare name.
        """
        if isinstance(x, str):
            return x
        if not math.isfinite(x):
            return f"float({repr(x)!r})"
        return f"({x!r})" if x < 0 else repr(x)

    @staticmethod
    def names(*xs: _Term) -> tuple[str, ...]:
        return tuple(x for x in xs if isinstance(x, str))

    def add(self, a: _Term, b: _Term) -> _Term:
        if isinstance(a, float) and isinstance(b, float):
            return a + b
        if isinstance(a, float) and a == 0.0:
            return b
        if isinstance(b, float) and b == 0.0:
            return a
        return self.emit("{0} + {1}", a, b)

    def sub(self, a: _Term, b: _Term) -> _Term:
        if isinstance(a, float) and isinstance(b, float):
            return a - b
        if isinstance(b, float) and b == 0.0:
            return a
        if isinstance(a, float) and a == 0.0:
            return self.neg(b)
        return self.emit("{0} - {1}", a, b)

    def neg(self, a: _Term) -> _Term:
        if isinstance(a, float):
            return -a
        return self.emit("-{0}", a)

    def mul(self, a: _Term, b: _Term) -> _Term:
        if isinstance(a, float) and isinstance(b, float):
            return a * b
        if isinstance(b, float):
            a, b = b, a
        if isinstance(a, float):
            if a == 0.0:
                return 0.0
            if a == 1.0:
                return b
            if a == -1.0:
                return self.neg(b)
        return self.emit("{0} * {1}", a, b)

    def call(self, func: str, a: _Term) -> str:
        return self.emit(func + "({0})", a)

    def source(self, outputs: Sequence[_Term], name: str, extra: bool = False) -> str:
        """The source of function ``name`` returning ``outputs``, from the lines they need.

        The lines no output needs are left out, and a local whose value is used for the last
        time gives its name to the next result: on arrays, each intermediate is freed as
        soon as it is used up, and a chunk's temporaries stay few (and in cache).
        """
        needed = set(self.names(*outputs))
        kept: list[tuple[str, str, tuple[_Term, ...]]] = []
        for line in reversed(self.lines):
            if line[0] in needed:
                kept.append(line)
                needed.update(self.names(*line[2]))
        kept.reverse()
        last: dict[str, int] = {}
        for index, (_, _, operands) in enumerate(kept):
            for x in self.names(*operands):
                last[x] = index
        for x in self.names(*outputs):
            last[x] = len(kept)  # outputs live to the end
        slot: dict[str, str] = {}  # local → the name it is given
        free: list[str] = []
        body = []
        for index, (local, form, operands) in enumerate(kept):
            texts = [slot.get(x, x) if isinstance(x, str) else self.text(x) for x in operands]
            for x in dict.fromkeys(self.names(*operands)):
                if x in slot and last[x] == index:
                    free.append(slot[x])
            slot[local] = free.pop() if free else f"r{len(slot)}"
            body.append(f"    {slot[local]} = {form.format(*texts)}\n")
        values = ", ".join(slot.get(x, x) if isinstance(x, str) else self.text(x) for x in outputs)
        args = "th, P, gx, gy, gz, sin, cos" + (", X" if extra else "")
        result = f"({values},)" if values else "()"
        return f"def {name}({args}):\n{''.join(body)}    return {result}\n"


def _define(name: str, source: str) -> StaticsFunction:
    """The function ``name`` that ``source`` (from :meth:`_Code.source`) defines."""
    namespace: dict[str, Any] = {}
    exec(compile(source, f"<semiflex_pin statics: {name}>", "exec"), namespace)
    function: StaticsFunction = namespace[name]
    return function


@dataclass(frozen=True, slots=True)
class _Sym:
    """A scalar of the recorded code and its nonzero derivatives d/dθ_k (forward mode)."""

    code: _Code
    v: _Term
    d: tuple[tuple[int, _Term], ...] = ()

    def _lift(self, other: _Sym | float) -> _Sym:
        return other if isinstance(other, _Sym) else _Sym(self.code, float(other))

    def _combine(self, other: _Sym | float, op: Callable[[_Term, _Term], _Term]) -> _Sym:
        """The sum or difference (``op``: the recording add or sub), derivatives alike."""
        b = self._lift(other)
        da, db = dict(self.d), dict(b.d)
        d = ((k, op(da.get(k, 0.0), db.get(k, 0.0))) for k in sorted(da.keys() | db.keys()))
        return _Sym(self.code, op(self.v, b.v), _nonzero(d))

    def __add__(self, other: _Sym | float) -> _Sym:
        return self._combine(other, self.code.add)

    __radd__ = __add__

    def __sub__(self, other: _Sym | float) -> _Sym:
        return self._combine(other, self.code.sub)

    def __neg__(self) -> _Sym:
        c = self.code
        return _Sym(c, c.neg(self.v), tuple((k, c.neg(x)) for k, x in self.d))

    def __mul__(self, other: _Sym | float) -> _Sym:
        b = self._lift(other)
        c = self.code
        da, db = dict(self.d), dict(b.d)
        d = (
            (k, c.add(c.mul(self.v, db.get(k, 0.0)), c.mul(da.get(k, 0.0), b.v)))
            for k in sorted(da.keys() | db.keys())
        )
        return _Sym(c, c.mul(self.v, b.v), _nonzero(d))

    __rmul__ = __mul__

    def derivative(self, k: int) -> _Term:
        """d/dθ_k (0.0 where it is zero)."""
        return dict(self.d).get(k, 0.0)


def _nonzero(d: Any) -> tuple[tuple[int, _Term], ...]:
    return tuple((k, x) for k, x in d if not (isinstance(x, float) and x == 0.0))


_Vec = tuple[_Sym, _Sym, _Sym]


def _const(code: _Code, v: NDArray[np.float64]) -> _Vec:
    return (_Sym(code, float(v[0])), _Sym(code, float(v[1])), _Sym(code, float(v[2])))


def _matvec(R: NDArray[np.float64], v: _Vec) -> _Vec:
    """R·v, R a constant (3, 3) matrix (zero entries skipped)."""
    out = []
    for r in range(3):
        acc = _Sym(v[0].code, 0.0)
        for j in range(3):
            if R[r, j] != 0.0:
                acc = acc + (v[j] if R[r, j] == 1.0 else float(R[r, j]) * v[j])
        out.append(acc)
    return out[0], out[1], out[2]


def _add(a: _Vec, b: _Vec) -> _Vec:
    return a[0] + b[0], a[1] + b[1], a[2] + b[2]


def _sub(a: _Vec, b: _Vec) -> _Vec:
    return a[0] - b[0], a[1] - b[1], a[2] - b[2]


def _scale(a: _Vec, s: _Sym) -> _Vec:
    return a[0] * s, a[1] * s, a[2] * s


def _cross(a: _Vec, b: _Vec) -> _Vec:
    return (
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    )


@dataclass(frozen=True)
class MovingJoint:
    """A joint that moves with θ, as the statics sees it.

    Attributes:
        joint_id: Pinocchio joint index.
        parent: Index in the moving-joint list of the nearest moving joint above it (-1: none).
        rotation: Orientation of its frame (at the value of its motion for θ = 0) in the
            parent's frame.
        translation: Its origin in the parent's frame [m].
        revolute: It turns about ``axis`` (else it slides along it).
        axis: Unit axis of the motion in its own frame.
        source: The column of θ that drives it.
        multiplier: Its motion per unit of that θ (1; a mimic joint's multiplier).
    """

    joint_id: int
    parent: int
    rotation: NDArray[np.float64]
    translation: NDArray[np.float64]
    revolute: bool
    axis: NDArray[np.float64]
    source: int
    multiplier: float


def moving_joints(model: pin.Model, layout: ArmLayout, placed: Placements) -> list[MovingJoint]:
    """The joints of ``model`` that move with θ, parents first (see :class:`MovingJoint`).

    An actuated joint moves with its own θ, a mimic joint with the θ of the joint it follows
    (by its multiplier; its offset is part of :attr:`MovingJoint.rotation`). Every other joint
    (virtual joints at zero deflection, joints off the chain) stays at its neutral value.

    Args:
        model: The arm's Pinocchio model.
        layout: Its layout.
        placed: The placements of ``model`` at ``layout.neutral`` (θ = 0, zero deflection):
            :func:`~semiflex_pin.core.placements`, or a Data after ``pin.forwardKinematics``.
    """
    q0 = layout.neutral
    column = {int(q): k for k, q in enumerate(layout.theta_q_indices)}
    index: dict[int, int] = {}
    out: list[MovingJoint] = []
    for j in range(1, model.njoints):
        jmodel = model.joints[j]
        multiplier = 1.0
        if jmodel.shortname() == "JointModelMimic":
            multiplier = float(jmodel.extract().scaling)
        elif jmodel.nq == 0:
            continue
        source = column.get(int(jmodel.idx_q))
        if source is None or multiplier == 0.0:
            continue
        jdata = jmodel.createData()
        jmodel.calc(jdata, q0)
        S = np.asarray(jdata.S).reshape(6, -1)[:, 0] / multiplier
        revolute = bool(np.linalg.norm(S[3:]) > 0.5)
        axis = S[3:] if revolute else S[:3]
        parent = int(model.parents[j])
        while parent > 0 and parent not in index:
            parent = int(model.parents[parent])
        above = placed.oMi[parent] if parent > 0 else pin.SE3.Identity()
        rel = above.actInv(placed.oMi[j])
        index[j] = len(out)
        out.append(
            MovingJoint(
                j,
                index.get(parent, -1),
                rel.rotation.copy(),
                rel.translation.copy(),
                revolute,
                axis / np.linalg.norm(axis),
                source,
                multiplier,
            )
        )
    return out


#: The key of a compiled program: a payload body (its first moment as inputs) or a point
#: mass, and the external wrenches as (frame id, expressed in the frame's own axes).
Signature = tuple[bool, tuple[tuple[int, bool], ...]]

#: The signature of the plain call: a point payload, no wrench.
PLAIN: Signature = (False, ())


@dataclass(frozen=True)
class BeamPoint:
    """A frame rigidly on a flexible link between its start and O_i^I, as the statics sees it.

    Attributes:
        link: The flexible link (row index of a deflection array).
        compliance: (6, 6) map from a wrench at the frame's origin (force, free torque), in
            O_i^I axes [N, N·m], to the link's tip (δ, r) in O_i^I [m, rad].
    """

    link: int
    compliance: NDArray[np.float64]


class Program:
    """The compiled statics of one :data:`Signature` (see :class:`Statics`).

    Each function takes (θ rows, P, gx, gy, gz, sin, cos), plus ``X`` when the signature has
    a payload body or wrenches: the payload's first moment m·c in the tip frame [kg·m] (3
    values, when it has a body), then force [N] and torque [N·m] of each wrench (6 values
    each, in the frame the signature says), floats or (C,) arrays.

    Attributes:
        signature: Its signature.
        deflection: → the m·k deflection rows, the m squared terms b_i² of the range bound, then
            (with compliant joints) the n joint deflections Δθ.
        wrenches: → the m·6 wrench rows (F, M) across each O_i^I.
        sources: The generated code, by name (for reading and debugging).
    """

    def __init__(self, statics: Statics, signature: Signature) -> None:
        self.signature = signature
        self._statics: Statics | None = statics
        code, values, _, wrenches = statics.record(signature, False)
        extra = signature != PLAIN
        self.sources = {
            "deflection": code.source(values, "deflection", extra),
            "wrenches": code.source(wrenches, "wrenches", extra),
        }
        self.deflection = _define("deflection", self.sources["deflection"])
        self.wrenches = _define("wrenches", self.sources["wrenches"])
        self._jacobian: StaticsFunction | None = None

    @property
    def jacobian(self) -> StaticsFunction:
        """The values of :attr:`deflection`, then dε/dθ (link, row, joint), then dΔθ/dθ.

        Compiled at the first use (once: threads that ask at the same time wait for it).
        """
        found = self._jacobian
        if found is None:
            statics = self._statics
            assert statics is not None  # only a restored program has none, compiled
            with statics._lock:  # the lock of the programs' cache, of this module
                found = self._jacobian
                if found is None:
                    code, values, slopes, _ = statics.record(self.signature, True)
                    source = code.source(values + slopes, "jacobian", self.signature != PLAIN)
                    self.sources["jacobian"] = source
                    found = self._jacobian = _define("jacobian", source)
        return found

    def __getstate__(self) -> dict[str, object]:
        """State to pickle: the signature and the sources (the functions are defined anew)."""
        self.jacobian  # noqa: B018 (compiled now)
        return {"signature": self.signature, "sources": self.sources}

    def __setstate__(self, state: dict[str, Any]) -> None:
        """Restore a pickled program: define its functions from their sources."""
        self.signature = state["signature"]
        self.sources = state["sources"]
        self.deflection = _define("deflection", self.sources["deflection"])
        self.wrenches = _define("wrenches", self.sources["wrenches"])
        self._jacobian = _define("jacobian", self.sources["jacobian"])
        self._statics = None  # a restored program is complete: nothing left to record


@dataclass(frozen=True)
class _Setup:
    """What every program of a :class:`Statics` is recorded from (its arguments, as copies).

    Attributes:
        model: The arm's Pinocchio model (extended, with its virtual joints).
        layout: Its layout.
        first_virtual: First virtual joint of each flexible link.
        compliance: (m, 6, 6) tip compliance of each link in O_i^I.
        self_weight: (m, 6, 3) map from gravity in O_i^I to the (δ, r) by the link's weight.
        range_maps: (m, r, c) map from a link's first c deflection rows to its range term.
        rows: The rows of the 6-vector (δ, r) that a deflection array keeps.
        joint_compliance: (n,) compliance of each θ's joint; None: rigid joints.
        beam_points: The frames on a flexible link before its O_i^I, by frame id.
        branch_points: The moving joints off a flexible link before its O_i^I, by joint id.
        placed: The placements of ``model`` at ``layout.neutral``.
    """

    model: pin.Model
    layout: ArmLayout
    first_virtual: tuple[int, ...]
    compliance: NDArray[np.float64]
    self_weight: NDArray[np.float64]
    range_maps: NDArray[np.float64]
    rows: NDArray[np.intp]
    joint_compliance: NDArray[np.float64] | None
    beam_points: dict[int, BeamPoint]
    branch_points: dict[int, BeamPoint]
    placed: Placements


def _accumulate(
    acc: _Sym, coefficients: Sequence[float] | NDArray[np.float64], values: Sequence[_Sym]
) -> _Sym:
    """``acc`` plus the sum of coefficient·value over the nonzero coefficients, in order."""
    for c, x in zip(coefficients, values):
        if c != 0.0:
            acc = acc + float(c) * x
    return acc


def _motion(code: _Code, q: _Sym, revolute: bool) -> tuple[_Sym, _Sym]:
    """A joint's motion for its coordinate q: (sin q, cos q), or (q, q) when it slides."""
    if not revolute:
        return q, q
    sv, cv = code.call("sin", q.v), code.call("cos", q.v)
    s = _Sym(code, sv, _nonzero((k, code.mul(cv, x)) for k, x in q.d))
    c = _Sym(code, cv, _nonzero((k, code.neg(code.mul(sv, x))) for k, x in q.d))
    return s, c


@dataclass(frozen=True)
class _Frames:
    """The frames of a recording: the joints that move with θ and their motion.

    Attributes:
        code: The code being recorded.
        model: The arm's model.
        placed: Its placements at neutral.
        joints: The moving joints, parents first (:func:`moving_joints`).
        index: The position in ``joints`` of each moving joint, by Pinocchio joint id.
        motion: Each moving joint's motion (:func:`_motion`).
    """

    code: _Code
    model: pin.Model
    placed: Placements
    joints: list[MovingJoint]
    index: dict[int, int]
    motion: list[tuple[_Sym, _Sym]]

    @classmethod
    def record(cls, code: _Code, setup: _Setup, th: Sequence[_Sym]) -> _Frames:
        """The moving joints of ``setup``'s model, their motion recorded from θ (``th``)."""
        joints = moving_joints(setup.model, setup.layout, setup.placed)
        motion = [_motion(code, th[mj.source] * mj.multiplier, mj.revolute) for mj in joints]
        index = {mj.joint_id: a for a, mj in enumerate(joints)}
        return cls(code, setup.model, setup.placed, joints, index, motion)

    def attach(self, j: int) -> int:
        """The moving joint at or above Pinocchio joint j (-1: none, the world)."""
        while j > 0 and j not in self.index:
            j = int(self.model.parents[j])
        return self.index.get(j, -1)

    def frame(self, a: int) -> pin.SE3:
        """Moving joint a's placement at neutral (the world's for -1)."""
        return self.placed.oMi[self.joints[a].joint_id] if a >= 0 else pin.SE3.Identity()

    def children(self, a: int) -> list[int]:
        """The moving joints whose nearest moving joint above is a, in order."""
        return [c for c in range(a + 1, len(self.joints)) if self.joints[c].parent == a]

    def turn(self, a: int, v: _Vec, inverse: bool) -> _Vec:
        """Joint a's motion applied to v (its frame → before its motion), or undone."""
        mj = self.joints[a]
        if not mj.revolute:
            return v
        s, c = self.motion[a]
        if inverse:
            s = -s
        u = mj.axis
        hit = [i for i in range(3) if abs(u[i]) == 1.0]
        if hit:  # about a coordinate axis: the other two components turn
            i = hit[0]
            x, y = (i + 1) % 3, (i + 2) % 3
            if u[i] < 0:
                s = -s
            out = list(v)
            out[x] = c * v[x] - s * v[y]
            out[y] = s * v[x] + c * v[y]
            return out[0], out[1], out[2]
        # Rodrigues: c·v + s·(u × v) + (1 − c)·(u·v)·u
        uv = _matvec(np.outer(u, u), v)
        cross = _cross(_const(self.code, u), v)
        omc = _Sym(self.code, 1.0) - c
        return (
            c * v[0] + s * cross[0] + omc * uv[0],
            c * v[1] + s * cross[1] + omc * uv[1],
            c * v[2] + s * cross[2] + omc * uv[2],
        )

    def down(self, v_world: _Vec) -> list[_Vec]:
        """A world vector in the frame of each moving joint (after its motion)."""
        out: list[_Vec] = []
        for a, mj in enumerate(self.joints):
            above = v_world if mj.parent < 0 else out[mj.parent]
            out.append(self.turn(a, _matvec(mj.rotation.T, above), inverse=True))
        return out

    def to_parent(
        self, a: int, mass: _Sym, first: _Vec, force: _Vec, torque: _Vec
    ) -> tuple[_Vec, _Vec, _Vec]:
        """A first moment, force and torque about joint a's origin in its frame, in its parent's.

        The first moment of ``mass`` and the torque are taken about the parent's origin.
        """
        mj = self.joints[a]
        origin = _const(self.code, mj.translation)
        if not mj.revolute:
            along = mj.rotation @ mj.axis
            origin = _add(origin, _scale(_const(self.code, along), self.motion[a][0]))
        moved = _add(_matvec(mj.rotation, self.turn(a, first, inverse=False)), _scale(origin, mass))
        moved_force = _matvec(mj.rotation, self.turn(a, force, inverse=False))
        moved_torque = _add(
            _matvec(mj.rotation, self.turn(a, torque, inverse=False)),
            _cross(origin, moved_force),
        )
        return moved, moved_force, moved_torque


@dataclass(frozen=True)
class _Body:
    """A body of the model lumped on a moving joint: its mass [kg] and centre of mass there [m]."""

    joint: int
    attach: int
    mass: float
    com: NDArray[np.float64]


@dataclass(frozen=True)
class _External:
    """An external wrench on a moving joint, in its frame.

    Attributes:
        frame: The frame it acts at (Pinocchio frame id).
        joint: The frame's parent joint.
        attach: The moving joint it rides on (-1: the world).
        force: Its force [N].
        torque: Its torque about the moving joint's origin [N·m].
        free: Its free torque [N·m].
    """

    frame: int
    joint: int
    attach: int
    force: _Vec
    torque: _Vec
    free: _Vec


def _externals(
    frames: _Frames, inputs: Sequence[_Sym], wrench_keys: Sequence[tuple[int, bool]]
) -> list[_External]:
    """The wrenches of a signature, their force and torque (6 ``inputs`` each) on joints.

    Force and torque about the origin of the moving joint they ride on, in its frame; the
    free torque alone, for a frame on a beam.
    """
    external: list[_External] = []
    for w, (fid, local) in enumerate(wrench_keys):
        F_in = (inputs[6 * w], inputs[6 * w + 1], inputs[6 * w + 2])
        T_in = (inputs[6 * w + 3], inputs[6 * w + 4], inputs[6 * w + 5])
        j = int(frames.model.frames[fid].parentJoint)
        a = frames.attach(j)
        at = frames.frame(a).actInv(frames.placed.oMf[fid])
        if local:
            F_a, T0 = _matvec(at.rotation, F_in), _matvec(at.rotation, T_in)
        else:
            F_a = F_in if a < 0 else frames.down(F_in)[a]
            T0 = T_in if a < 0 else frames.down(T_in)[a]
        T_a = _add(T0, _cross(_const(frames.code, at.translation), F_a))
        external.append(_External(fid, j, a, F_a, T_a, T0))
    return external


@dataclass(frozen=True)
class _Lumps:
    """The loads of a recording lumped on the moving joints: bodies, payload, wrenches.

    Attributes:
        code: The code being recorded.
        zero: The zero vector.
        bodies: The model's bodies with a mass.
        external: The external wrenches.
        supports: The joints supporting each joint (its own id included), by joint id.
        payload: The payload mass P [kg].
        tip_attach: The moving joint the tip frame rides on.
        tip_p: The tip frame's origin in that joint's frame [m].
        tip_first: The payload body's first moment about the tip frame's origin, in that
            joint's frame [kg·m] (zero for a point payload).
    """

    code: _Code
    zero: _Vec
    bodies: list[_Body]
    external: list[_External]
    supports: dict[int, set[int]]
    payload: _Sym
    tip_attach: int
    tip_p: NDArray[np.float64]
    tip_first: _Vec

    @classmethod
    def record(
        cls, frames: _Frames, layout: ArmLayout, inputs: Sequence[_Sym], signature: Signature
    ) -> _Lumps:
        """The lumps of ``frames``' model for ``signature``, its inputs ``inputs``."""
        code, model, placed = frames.code, frames.model, frames.placed
        body, wrench_keys = signature
        zero = _const(code, np.zeros(3))
        bodies: list[_Body] = []
        for j in range(1, model.njoints):
            inertia = model.inertias[j]
            if inertia.mass != 0.0:
                a = frames.attach(j)
                com = frames.frame(a).actInv(placed.oMi[j].act(inertia.lever))
                bodies.append(_Body(j, a, float(inertia.mass), np.array(com)))
        tip_id = layout.tip_frame_id
        tip_attach = frames.attach(int(model.frames[tip_id].parentJoint))
        tip_at = frames.frame(tip_attach).actInv(placed.oMf[tip_id])
        supports = {j: {int(s) for s in model.supports[j]} for j in range(model.njoints)}
        tip_first = _matvec(tip_at.rotation, (inputs[0], inputs[1], inputs[2])) if body else zero
        external = _externals(frames, inputs[3 if body else 0 :], wrench_keys)
        payload = _Sym(code, "P")
        tip_p = np.array(tip_at.translation)
        return cls(code, zero, bodies, external, supports, payload, tip_attach, tip_p, tip_first)

    def lumped(self, a: int, beyond: int | None) -> tuple[float, NDArray[np.float64]]:
        """Mass and first moment of the bodies on joint a (beyond joint ``beyond``)."""
        mass, first = 0.0, np.zeros(3)
        for b in self.bodies:
            if b.attach == a and (beyond is None or beyond in self.supports[b.joint]):
                mass += b.mass
                first = first + b.mass * b.com
        return mass, first

    def lumped_external(self, a: int, beyond: int | None) -> tuple[_Vec, _Vec]:
        """Force and torque of the wrenches on joint a (beyond joint ``beyond``)."""
        F, T = self.zero, self.zero
        for e in self.external:
            if e.attach == a and (beyond is None or beyond in self.supports[e.joint]):
                F, T = _add(F, e.force), _add(T, e.torque)
        return F, T

    def mass_beyond(self, j: int) -> float:
        """The mass of the model's bodies beyond joint j [kg]."""
        return float(sum(b.mass for b in self.bodies if j in self.supports[b.joint]))

    def with_payload(self, a: int, first: _Vec) -> _Vec:
        """A first moment on joint a plus the payload's, if the tip frame rides on a."""
        if self.tip_attach != a:
            return first
        return _add(
            _add(first, _scale(_const(self.code, self.tip_p), self.payload)), self.tip_first
        )


@dataclass(frozen=True)
class _Subtree:
    """The loads of a moving joint's subtree: about its origin in its frame, then its parent's.

    Attributes:
        mass: Its mass, payload included [kg].
        first: Its first moment [kg·m].
        force: The force of the external wrenches on it [N].
        torque: Their torque [N·m].
        moved_first: ``first`` in the parent's frame, about its origin [kg·m].
        moved_force: ``force`` in the parent's frame [N].
        moved_torque: ``torque`` in the parent's frame, about its origin [N·m].
    """

    mass: _Sym
    first: _Vec
    force: _Vec
    torque: _Vec
    moved_first: _Vec
    moved_force: _Vec
    moved_torque: _Vec


def _subtrees(frames: _Frames, lumps: _Lumps) -> list[_Subtree]:
    """The subtree of each moving joint, recorded tip to root."""
    code = frames.code
    found: dict[int, _Subtree] = {}
    for a in range(len(frames.joints) - 1, -1, -1):
        mass0, first0 = lumps.lumped(a, None)
        mass = _Sym(code, mass0)
        first = _const(code, first0)
        force, torque = lumps.lumped_external(a, None)
        if lumps.tip_attach == a:
            mass = mass + lumps.payload
        first = lumps.with_payload(a, first)
        for child in frames.children(a):
            sub = found[child]
            first = _add(first, sub.moved_first)
            mass = mass + sub.mass
            force = _add(force, sub.moved_force)
            torque = _add(torque, sub.moved_torque)
        moved = frames.to_parent(a, mass, first, force, torque)
        found[a] = _Subtree(mass, first, force, torque, *moved)
    return [found[a] for a in range(len(frames.joints))]


@dataclass(frozen=True)
class _Recording:
    """One recording of the recursion: its frames, lumps and subtrees (module docstring).

    Attributes:
        setup: What it is recorded from.
        frames: The moving frames.
        lumps: The loads on them.
        subtrees: The subtree of each moving joint.
        g_world: Gravity in the world.
        grav: Gravity in the frame of each moving joint (after its motion).
    """

    setup: _Setup
    frames: _Frames
    lumps: _Lumps
    subtrees: list[_Subtree]
    g_world: _Vec
    grav: list[_Vec]

    def gravity_at(self, a: int) -> _Vec:
        """Gravity in moving joint a's frame (the world's for -1)."""
        return self.g_world if a < 0 else self.grav[a]

    def link(self, i: int, jdx: int) -> tuple[list[_Sym], list[_Sym], _Sym]:
        """Link i's deflection rows, the wrench across its O_i^I and its squared range term.

        Args:
            i: The flexible link.
            jdx: Its first virtual joint (its frame is O_i^I at zero deflection).
        """
        setup = self.setup
        a = self.frames.attach(jdx)
        ideal = self.frames.frame(a).actInv(self.frames.placed.oMi[jdx])
        RIT = ideal.rotation.T
        force, moment, g_i = self.across(a, jdx, ideal)
        load = (*force, *moment, *g_i)
        C = np.hstack([setup.compliance[i], setup.self_weight[i]])[setup.rows]
        link_rows = [_accumulate(_Sym(self.frames.code, 0.0), C[r], load) for r in range(len(C))]
        self.beam_loads(link_rows, i, a, RIT)
        self.branch_loads(link_rows, i, a, RIT)
        return link_rows, [*force, *moment], self.range_term(i, link_rows)

    def across(self, a: int, jdx: int, ideal: pin.SE3) -> tuple[_Vec, _Vec, _Vec]:
        """The force and moment across O_i^I (``ideal`` in joint a's frame), and gravity there."""
        code, lumps = self.frames.code, self.lumps
        mass = _Sym(code, lumps.mass_beyond(jdx)) + lumps.payload
        _, first0 = lumps.lumped(a, jdx)
        first = _const(code, first0)
        force_a, torque_a = lumps.lumped_external(a, jdx)
        first = lumps.with_payload(a, first)
        for child in self.frames.children(a):
            if jdx in lumps.supports[self.frames.joints[child].joint_id]:
                sub = self.subtrees[child]
                first = _add(first, sub.moved_first)
                force_a = _add(force_a, sub.moved_force)
                torque_a = _add(torque_a, sub.moved_torque)
        lever = _add(first, _scale(_const(code, -ideal.translation), mass))
        RIT = ideal.rotation.T
        g_i = _matvec(RIT, self.gravity_at(a))
        s_i = _matvec(RIT, lever)
        ext_force = _matvec(RIT, force_a)
        ext_torque = _matvec(RIT, _sub(torque_a, _cross(_const(code, ideal.translation), force_a)))
        force = _add(_scale(g_i, mass), ext_force)
        moment = _add(_cross(s_i, g_i), ext_torque)
        return force, moment, g_i

    def on_beam(self, link_rows: list[_Sym], point: BeamPoint, load: Sequence[_Sym]) -> None:
        """Add to a link's rows the response to a wrench (F, torque) at a beam point."""
        Cp = point.compliance[self.setup.rows]
        for r in range(len(link_rows)):
            link_rows[r] = _accumulate(link_rows[r], Cp[r], load)

    def beam_loads(self, link_rows: list[_Sym], i: int, a: int, RIT: NDArray[np.float64]) -> None:
        """Add to link i's rows the wrenches at frames on it before O_i^I: where they act."""
        for e in self.lumps.external:
            point = self.setup.beam_points.get(e.frame)
            if point is None or point.link != i:
                continue
            assert e.attach == a  # the frame rides on the link's own body
            self.on_beam(link_rows, point, (*_matvec(RIT, e.force), *_matvec(RIT, e.free)))

    def branch_loads(self, link_rows: list[_Sym], i: int, a: int, RIT: NDArray[np.float64]) -> None:
        """Add to link i's rows its side branches moving with θ before O_i^I.

        The weight and the wrenches of the subtree beyond each branch's joint, placed at θ,
        at the joint's origin.
        """
        g_a = self.gravity_at(a)
        for b, mj in enumerate(self.frames.joints):
            point = self.setup.branch_points.get(mj.joint_id)
            if point is None or point.link != i:
                continue
            assert mj.parent == a  # the branch hangs off the link's own body
            sub = self.subtrees[b]
            p = _const(self.frames.code, mj.translation)
            F_c = _add(_scale(g_a, sub.mass), sub.moved_force)
            T_c = _add(
                _cross(_sub(sub.moved_first, _scale(p, sub.mass)), g_a),
                _sub(sub.moved_torque, _cross(p, sub.moved_force)),
            )
            self.on_beam(link_rows, point, (*_matvec(RIT, F_c), *_matvec(RIT, T_c)))

    def range_term(self, i: int, link_rows: list[_Sym]) -> _Sym:
        """Link i's squared term b_i² of the range bound, from its rows."""
        code = self.frames.code
        sq = _Sym(code, 0.0)
        for coefficients in self.setup.range_maps[i]:
            y = _accumulate(_Sym(code, 0.0), coefficients, link_rows)
            sq = sq + y * y
        return sq

    def joint_deflections(self) -> list[_Sym]:
        """Δθ = K⁻¹·τ of compliant joints, τ the axis component of each subtree's load."""
        compliance = self.setup.joint_compliance
        if compliance is None:
            return []
        code = self.frames.code
        tau = [_Sym(code, 0.0)] * len(self.setup.layout.theta_q_indices)
        for a, mj in enumerate(self.frames.joints):
            sub, g = self.subtrees[a], self.grav[a]
            if mj.revolute:
                load_a = _add(_cross(sub.first, g), sub.torque)
            else:
                load_a = _add(_scale(g, sub.mass), sub.force)
            component = _accumulate(_Sym(code, 0.0), mj.axis, load_a)
            tau[mj.source] = tau[mj.source] + mj.multiplier * component
        return [float(c) * t for c, t in zip(compliance, tau)]


class Statics:
    """The loads and deflection rows of the linear beam model, compiled (module docstring).

    One :class:`Program` per :data:`Signature` (:meth:`program`, compiled at its first use
    and kept, behind a lock); the plain one (point payload, no wrench) at construction.

    Attributes:
        deflection: The plain program's :attr:`Program.deflection`.
        jacobian: The plain program's :attr:`Program.jacobian`.
        wrenches: The plain program's :attr:`Program.wrenches`.
        sources: The plain program's generated code, by name.
        shape: The deflection shape (m, k).
        joints: Joint deflections in the outputs: n with compliant joints, else 0.
    """

    def __init__(
        self,
        model: pin.Model,
        layout: ArmLayout,
        first_virtual: Sequence[int],
        compliance: NDArray[np.float64],
        self_weight: NDArray[np.float64],
        range_maps: NDArray[np.float64],
        rows: NDArray[np.intp],
        joint_compliance: NDArray[np.float64] | None = None,
        beam_points: Mapping[int, BeamPoint] | None = None,
        branch_points: Mapping[int, BeamPoint] | None = None,
        placed: Placements | None = None,
    ) -> None:
        """Compile the statics of ``model``.

        Args:
            model: The arm's Pinocchio model (extended, with its virtual joints).
            layout: Its layout.
            first_virtual: First virtual joint of each flexible link (its frame is O_i^I at
                zero deflection).
            compliance: (m, 6, 6) tip compliance of each link in O_i^I.
            self_weight: (m, 6, 3) map from gravity in O_i^I to the (δ, r) by the weight of
                the link and of the bodies fixed on it before O_i^I.
            range_maps: (m, r, c) map from a link's first c deflection rows to the vector
                whose norm is its term of the range bound.
            rows: The rows of the 6-vector (δ, r) that a deflection array keeps.
            joint_compliance: (n,) compliance 1/K of each θ's joint [rad/(N·m), m/N], 0 for
                a rigid one; None: rigid joints (no joint deflection in the outputs).
            beam_points: The frames on a flexible link before its O_i^I, by frame id (a
                wrench there loads the link where it acts).
            branch_points: The joints that move with θ and hang off a flexible link before
                its O_i^I, by Pinocchio joint id, each with the compliance at its origin:
                the weight and the wrenches of its subtree, at θ, load the link there.
            placed: The placements of ``model`` at ``layout.neutral``, where every program
                is recorded from (the arm's, :func:`~semiflex_pin.core.placements`); None:
                computed here, without a Pinocchio Data.
        """
        self._setup = _Setup(  # copies: every program is recorded from them at its first use
            pin.Model(model),
            layout,
            tuple(int(j) for j in first_virtual),
            np.array(compliance, dtype=float),
            np.array(self_weight, dtype=float),
            np.array(range_maps, dtype=float),
            np.array(rows),
            None if joint_compliance is None else np.array(joint_compliance, dtype=float),
            dict(beam_points or {}),
            dict(branch_points or {}),
            placements(model, layout.neutral, None) if placed is None else placed,
        )
        self.shape = (len(self._setup.first_virtual), len(self._setup.rows))
        self.joints = 0 if joint_compliance is None else len(layout.theta_q_indices)
        self._lock = threading.Lock()
        self._programs: dict[Signature, Program] = {}
        plain = self.program(PLAIN)
        self.deflection = plain.deflection
        self.wrenches = plain.wrenches
        self.sources = plain.sources

    @property
    def jacobian(self) -> StaticsFunction:
        """The plain program's Jacobian (compiled at the first use)."""
        return self.program(PLAIN).jacobian

    @property
    def programs(self) -> dict[Signature, Program]:
        """The programs compiled so far, by signature, in the order they were (a copy)."""
        return dict(self._programs)

    def program(self, signature: Signature) -> Program:
        """The compiled program of ``signature`` (recorded at its first use, then kept)."""
        found = self._programs.get(signature)
        if found is None:
            with self._lock:
                found = self._programs.get(signature)
                if found is None:
                    found = self._programs[signature] = Program(self, signature)
        return found

    def record(
        self, signature: Signature, derivatives: bool
    ) -> tuple[_Code, list[_Term], list[_Term], list[_Term]]:
        """Run the recursion on symbolic scalars (the module docstring).

        Args:
            signature: What the program takes beyond θ, P and gravity.
            derivatives: Record dε/dθ and dΔθ/dθ too.

        Returns:
            The recorded code; its deflection rows, squared range-bound terms and joint
            deflections; their derivatives (empty without ``derivatives``); the wrench rows.
        """
        setup = self._setup
        body, wrench_keys = signature
        n = len(setup.layout.theta_q_indices)
        code = _Code()
        th = [
            _Sym(code, code.emit(f"th[{k}]"), ((k, 1.0),) if derivatives else ()) for k in range(n)
        ]
        g_world: _Vec = (_Sym(code, "gx"), _Sym(code, "gy"), _Sym(code, "gz"))
        inputs = [
            _Sym(code, code.emit(f"X[{i}]"))
            for i in range((3 if body else 0) + 6 * len(wrench_keys))
        ]
        frames = _Frames.record(code, setup, th)
        # gravity in the frame of each moving joint (after its motion), root to tip
        grav = frames.down(g_world)
        lumps = _Lumps.record(frames, setup.layout, inputs, signature)
        recording = _Recording(setup, frames, lumps, _subtrees(frames, lumps), g_world, grav)
        defl: list[_Sym] = []
        ranges: list[_Sym] = []
        wrench: list[_Sym] = []
        for i, jdx in enumerate(setup.first_virtual):
            link_rows, across, sq = recording.link(i, jdx)
            defl += link_rows
            wrench += across
            ranges.append(sq)
        dtheta = recording.joint_deflections()
        values = [x.v for x in defl] + [x.v for x in ranges] + [x.v for x in dtheta]
        slopes = [x.derivative(j) for x in defl for j in range(n)]
        slopes += [x.derivative(j) for x in dtheta for j in range(n)]
        wrench_rows = [x.v for x in wrench]
        return code, values, slopes if derivatives else [], wrench_rows

    def __getstate__(self) -> dict[str, object]:
        """State to pickle: what the programs are recorded from, and the programs so far."""
        return {"setup": self._setup, "programs": dict(self._programs), "joints": self.joints}

    def __setstate__(self, state: dict[str, Any]) -> None:
        """Restore a pickled statics (a new lock; the programs defined from their sources)."""
        self._setup = state["setup"]
        self.shape = (len(self._setup.first_virtual), len(self._setup.rows))
        self.joints = state["joints"]
        self._lock = threading.Lock()
        self._programs = state["programs"]
        plain = self.program(PLAIN)
        self.deflection = plain.deflection
        self.wrenches = plain.wrenches
        self.sources = plain.sources
