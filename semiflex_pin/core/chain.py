"""The kinematic chain of one frame, compiled from the Pinocchio model into small typed ops.

A :class:`ChainProgram` evaluates the pose of one frame of an arm, exact or with the
first-order deflection blocks of eq (19), on one configuration (Python floats, planar
chains: :meth:`ChainProgram.pose_scalar`) or on whole chunks of configurations (numpy):
the single linearised FK of :class:`~semiflex_pin.core.ArmModel` and the batch kinematics
(:mod:`semiflex_pin.kinematics.batch`) run the same program.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ..exceptions import UnsupportedJointError
from ..urdf import ROW_ORDER
from .layout import ArmLayout

if TYPE_CHECKING:
    from .model import ArmModel

__all__ = [
    "PLANAR_TOL",
    "ChainProgram",
    "Work",
    "frame_program",
    "linearized_block",
    "program",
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


#: Arrays of floats (inputs, outputs and buffers of a chunk).
_Floats = NDArray[np.float64]

#: The pose of :meth:`ChainProgram.pose_scalar` before its entries are set.
_IDENTITY = np.eye(4)


# ---------------------------------------------------------------------- chain steps
@dataclass(frozen=True)
class _Const:
    """A fixed placement (R, t): p += R_acc·t, then R_acc = R_acc·R."""

    R: NDArray[np.float64]
    t: NDArray[np.float64]


@dataclass(frozen=True)
class _Revolute:
    """Rotation about a unit axis by the input column ``src``."""

    axis: NDArray[np.float64]
    src: int


@dataclass(frozen=True)
class _Prismatic:
    """Translation along a unit axis by the input column ``src``."""

    axis: NDArray[np.float64]
    src: int


@dataclass(frozen=True)
class _Linear:
    """The first-order deflection block of eq (19); six input columns, (δx, δy, δz, dψ, dβ, dφ).

    Absent parameters (planar arms: δz, dψ, dβ) are -1.
    """

    srcs: tuple[int, ...]


_Step = _Const | _Revolute | _Prismatic | _Linear


def _is_identity(c: _Const) -> bool:
    return bool((c.R == np.eye(3)).all() and (c.t == 0.0).all())


def _merge(steps: list[_Step]) -> list[_Step]:
    """Multiply neighbouring fixed placements together and drop exact identities."""
    out: list[_Step] = []
    for step in steps:
        prev = out[-1] if out else None
        if isinstance(step, _Const) and isinstance(prev, _Const):
            out.pop()
            M = pin.SE3(prev.R, prev.t) * pin.SE3(step.R, step.t)
            step = _Const(M.rotation.copy(), M.translation.copy())
        out.append(step)
    return [s for s in out if not (isinstance(s, _Const) and _is_identity(s))]


def _const(M: pin.SE3) -> _Const:
    return _Const(np.array(M.rotation), np.array(M.translation))


def _chain_steps(model: pin.Model, layout: ArmLayout, fid: int, linearized: bool) -> list[_Step]:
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
    steps: list[_Step] = [_const(layout.base_inverse)]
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
            steps += [_const(ideal), _Linear(tuple(srcs)), _const(ideal.actInv(placement))]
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
            steps.append(_Revolute(S[3:] / np.linalg.norm(S[3:]), src))
        else:
            steps.append(_Prismatic(S[:3] / np.linalg.norm(S[:3]), src))
    steps.append(_const(model.frames[fid].placement))
    return _merge(steps)


# ---------------------------------------------------------------------- planar programs
# A planar chain runs on complex numbers held as (real, imaginary) pairs: p = x + iy the
# frame origin, r = cos + i·sin its rotation about z. The same code runs on Python floats
# (one configuration, :meth:`ChainProgram.pose_scalar`) and on (C,) arrays (a chunk): a
# value is a float or an array, and every operation below is an elementwise + − × of them.
# Real operations only: numpy's complex multiply may fuse multiply-adds in its vector loop and
# not in its remainder, so its result would depend on where a configuration falls in a chunk;
# real multiplications and additions are rounded the same everywhere, for floats and arrays.

#: One value per configuration: a Python float (one configuration) or a (C,) array (a chunk).
_Value = float | NDArray[np.float64]
#: A complex number as (real part, imaginary part).
_Pair = tuple[_Value, _Value]
#: The input column ``src`` (θ then the flattened deflection) of the configuration(s).
_Column = Callable[[int], _Value]
#: sin or cos over the values: ``math.sin`` for floats, ``np.sin`` for arrays.
_Trig = Callable[[Any], Any]
#: Terms (coefficient, input column) of a sum Σ coefficient·q.
_Terms = tuple[tuple[float, int], ...]


@dataclass(frozen=True, slots=True)
class _Turn:
    """A revolute joint about ±z by the input column ``src``: r ← r·e^{i·sign·q}."""

    src: int
    sign: float

    def remap(self, qmap: Sequence[int]) -> _Turn:
        """This op with its input column replaced by ``qmap[src]``."""
        return _Turn(qmap[self.src], self.sign)


@dataclass(frozen=True, slots=True)
class _FixedTurn:
    """A fixed rotation about z: r ← r·(cos + i·sin)."""

    cos: float
    sin: float

    def remap(self, qmap: Sequence[int]) -> _FixedTurn:
        """This op (it reads no input)."""
        return self


@dataclass(frozen=True, slots=True)
class _Shift:
    """A translation p ← p + r·(x + i·y), x = x0 + Σ u·q over ``x_terms``, y likewise."""

    x0: float
    y0: float
    x_terms: _Terms
    y_terms: _Terms

    def remap(self, qmap: Sequence[int]) -> _Shift:
        """This op with its input columns replaced by indices into ``qmap``."""
        return _Shift(
            self.x0,
            self.y0,
            tuple((u, qmap[s]) for u, s in self.x_terms),
            tuple((u, qmap[s]) for u, s in self.y_terms),
        )


@dataclass(frozen=True, slots=True)
class _LinearTurn:
    """The rotation part of the planar eq (19) block, dφ from ``src``: r ← r·(1 + i·dφ)."""

    src: int

    def remap(self, qmap: Sequence[int]) -> _LinearTurn:
        """This op with its input column replaced by ``qmap[src]``."""
        return _LinearTurn(qmap[self.src])


_PlanarOp = _Turn | _FixedTurn | _Shift | _LinearTurn


def _shift(t: complex, terms: tuple[tuple[complex, int], ...] = ()) -> _Shift:
    """The shift p ← p + r·(t + Σ u·q) of complex t and u, split into real and imaginary parts."""
    return _Shift(
        t.real,
        t.imag,
        tuple((u.real, src) for u, src in terms if u.real != 0.0),
        tuple((u.imag, src) for u, src in terms if u.imag != 0.0),
    )


def _planar_ops(steps: list[_Step], dofs: str) -> list[_PlanarOp] | None:
    """The steps as planar ops, or None when the chain leaves the x-y plane."""
    ops: list[_PlanarOp] = []

    def shift(op: _Shift) -> None:
        last = ops[-1] if ops else None
        if isinstance(last, _Shift):  # neighbouring shifts add up
            ops[-1] = _Shift(
                last.x0 + op.x0,
                last.y0 + op.y0,
                last.x_terms + op.x_terms,
                last.y_terms + op.y_terms,
            )
        else:
            ops.append(op)

    for s in steps:
        if isinstance(s, _Const):
            R, t = s.R, s.t
            off = (R[0, 2], R[1, 2], R[2, 0], R[2, 1], R[2, 2] - 1.0)
            if max(abs(v) for v in off) > PLANAR_TOL:
                return None
            if abs(t[2]) > PLANAR_TOL * max(1.0, float(np.abs(t).max())):
                return None
            if t[0] != 0.0 or t[1] != 0.0:
                shift(_shift(complex(t[0], t[1])))
            if not (R[0, 0] == 1.0 and R[1, 0] == 0.0):
                ops.append(_FixedTurn(float(R[0, 0]), float(R[1, 0])))
        elif isinstance(s, _Revolute):
            if abs(abs(s.axis[2]) - 1.0) > PLANAR_TOL:
                return None
            ops.append(_Turn(s.src, 1.0 if s.axis[2] > 0 else -1.0))
        elif isinstance(s, _Prismatic):
            if abs(s.axis[2]) > PLANAR_TOL:
                return None
            shift(_shift(0j, ((complex(s.axis[0], s.axis[1]), s.src),)))
        else:
            if dofs != "planar":
                return None
            dx, dy, _, _, _, dphi = s.srcs
            shift(_shift(0j, ((1 + 0j, dx), (1j, dy))))
            ops.append(_LinearTurn(dphi))
    return ops


def _fill(c0: float, terms: _Terms, col: _Column) -> _Value:
    """c0 + Σ coef·q over the terms (q = ``col(src)``), floats or arrays alike."""
    if not terms:
        return c0
    acc: _Value = c0
    for i, (coef, src) in enumerate(terms):
        q = col(src)
        if i == 0:
            acc = q + c0 if coef == 1.0 else q * coef + c0
        elif coef == 1.0:
            acc = acc + q
        else:
            acc = acc + coef * q
    return acc


def _cmul(a: _Pair | None, b: _Pair) -> _Pair:
    """a·b (None: 1), in the order of operations of Python's complex product."""
    if a is None:
        return b
    return (a[0] * b[0] - a[1] * b[1], a[0] * b[1] + a[1] * b[0])


def _run_planar(
    ops: Sequence[_PlanarOp], col: _Column, sin: _Trig, cos: _Trig
) -> tuple[_Pair | None, _Pair | None]:
    """Evaluate planar ops on one configuration (floats) or a chunk (arrays).

    Args:
        ops: The program.
        col: Input column ``src`` of the configuration(s): a float or a (C,) array.
        sin: ``math.sin`` for floats, ``np.sin`` for arrays.
        cos: ``math.cos`` for floats, ``np.cos`` for arrays.

    Returns:
        The rotation r (None: 1) and the position p (None: 0) as (real, imaginary) pairs.
    """
    r: _Pair | None = None
    p: _Pair | None = None
    for op in ops:
        if isinstance(op, _Turn):
            q = col(op.src)
            s = sin(q)
            r = _cmul(r, (cos(q), -s if op.sign < 0 else s))
        elif isinstance(op, _Shift):
            t = (_fill(op.x0, op.x_terms, col), _fill(op.y0, op.y_terms, col))
            step = _cmul(r, t)
            p = step if p is None else (p[0] + step[0], p[1] + step[1])
        elif isinstance(op, _LinearTurn):
            d = col(op.src)
            r = (1.0, d) if r is None else (r[0] - r[1] * d, r[0] * d + r[1])
        else:
            r = _cmul(r, (op.cos, op.sin))
    return r, p


# ---------------------------------------------------------------------- spatial programs
# Spatial ops run on R (3, 3, C) and p (3, C), structure of arrays.
_AXIS_COLUMNS = {0: (1, 2), 1: (2, 0), 2: (0, 1)}


@dataclass(frozen=True, slots=True, eq=False)
class _AxisTurn:
    """Rotation about a coordinate axis by the input column ``src``: columns a, b of R turn."""

    a: int
    b: int
    src: int
    sign: float


@dataclass(frozen=True, slots=True, eq=False)
class _UnitTurn:
    """Rotation about a general unit axis by the input column ``src`` (Rodrigues)."""

    axis: NDArray[np.float64]
    src: int


@dataclass(frozen=True, slots=True, eq=False)
class _FixedRotation:
    """A fixed rotation: R ← R·R0, R0 a constant (3, 3) matrix."""

    R: NDArray[np.float64]


@dataclass(frozen=True, slots=True, eq=False)
class _Shift3:
    """A translation p ← p + R·(t + Σ u·q), terms (u (3,), input column)."""

    t: NDArray[np.float64]
    terms: tuple[tuple[NDArray[np.float64], int], ...]


@dataclass(frozen=True, slots=True, eq=False)
class _LinearRotation:
    """The eq (19) rotation R ← R·(I + [[0, −dφ, dβ], [dφ, 0, −dψ], [−dβ, dψ, 0]]).

    ``srcs``: input columns of (dψ, dβ, dφ), -1 when absent.
    """

    srcs: tuple[int, int, int]


_SpatialOp = _AxisTurn | _UnitTurn | _FixedRotation | _Shift3 | _LinearRotation


def _spatial_ops(
    steps: list[_Step],
) -> tuple[NDArray[np.float64], NDArray[np.float64], list[_SpatialOp]]:
    """Initial (R0, t0) and the remaining steps as spatial ops."""
    R0, t0 = np.eye(3), np.zeros(3)
    if steps and isinstance(steps[0], _Const):
        R0, t0 = steps[0].R, steps[0].t
        steps = steps[1:]
    ops: list[_SpatialOp] = []

    def shift(t: NDArray[np.float64], terms: tuple = ()) -> None:
        last = ops[-1] if ops else None
        if isinstance(last, _Shift3):  # neighbouring shifts add up
            ops[-1] = _Shift3(last.t + t, last.terms + terms)
        else:
            ops.append(_Shift3(t, terms))

    for s in steps:
        if isinstance(s, _Const):
            if (s.t != 0.0).any():
                shift(s.t.copy())
            if not (s.R == np.eye(3)).all():
                ops.append(_FixedRotation(s.R.copy()))
        elif isinstance(s, _Revolute):
            hit = [a for a in range(3) if abs(abs(s.axis[a]) - 1.0) == 0.0]
            if hit:
                a, b = _AXIS_COLUMNS[hit[0]]
                ops.append(_AxisTurn(a, b, s.src, 1.0 if s.axis[hit[0]] > 0 else -1.0))
            else:
                ops.append(_UnitTurn(s.axis.copy(), s.src))
        elif isinstance(s, _Prismatic):
            shift(np.zeros(3), ((s.axis.copy(), s.src),))
        else:
            dx, dy, dz, dpsi, dbeta, dphi = s.srcs
            terms = tuple((np.eye(3)[c], src) for c, src in enumerate((dx, dy, dz)) if src >= 0)
            shift(np.zeros(3), terms)
            ops.append(_LinearRotation((dpsi, dbeta, dphi)))
    return R0, t0, ops


_Op = TypeVar("_Op", _PlanarOp, _SpatialOp)


def _positions_only(ops: list[_Op]) -> list[_Op]:
    """Drop the rotations after the last shift: they do not move the frame origin."""
    last = max((i for i, op in enumerate(ops) if isinstance(op, _Shift | _Shift3)), default=-1)
    return ops[: last + 1]


def _times(R: NDArray[np.float64], Q: Any, tmp: NDArray[np.float64]) -> None:
    """R ← R·Q in place, Q a constant (3, 3) matrix or 3×3 nested lists of (C,) arrays.

    Sums run over k = 0, 1, 2 with real multiplications and additions only (no fused
    multiply-add), so a configuration's result does not depend on its place in the chunk.
    """
    tmp[:] = R
    for j in range(3):
        acc = None
        for k in range(3):
            coef = Q[k][j]
            if isinstance(coef, float | np.floating) and coef == 0.0:
                continue
            term = (
                tmp[:, k]
                if isinstance(coef, float | np.floating) and coef == 1.0
                else tmp[:, k] * coef
            )
            acc = term if acc is None else acc + term
        R[:, j] = 0.0 if acc is None else acc


class _PlanarWork:
    """Output buffers of one chunk for a planar program."""

    def __init__(self, size: int) -> None:
        self.pose = np.zeros((16, size))
        self.pose[10] = self.pose[15] = 1.0
        self.pos = np.zeros((3, size))


class _SpatialWork:
    """Work buffers of one chunk for a spatial program."""

    def __init__(self, size: int) -> None:
        self.R = np.empty((3, 3, size))
        self.p = np.empty((3, size))
        self.a = np.empty((3, size))
        self.b = np.empty((3, size))
        self.c = np.empty(size)
        self.s = np.empty(size)
        self.R2 = np.empty((3, 3, size))
        self.pose = np.zeros((16, size))
        self.pose[15] = 1.0


#: Work buffers of one chunk, from :meth:`ChainProgram.work`.
Work = _PlanarWork | _SpatialWork


def _run_spatial(
    R0: NDArray[np.float64],
    t0: NDArray[np.float64],
    ops: Sequence[_SpatialOp],
    col: Callable[[int], NDArray[np.float64]],
    size: int,
    w: _SpatialWork,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Evaluate spatial ops on ``size`` configurations: R (3, 3, size), p (3, size)."""
    R = w.R[:, :, :size]
    p = w.p[:, :size]
    R[:] = R0[:, :, None]
    p[:] = t0[:, None]
    a_buf, b_buf = w.a[:, :size], w.b[:, :size]
    for op in ops:
        if isinstance(op, _AxisTurn):
            q = col(op.src)
            c = np.cos(q, out=w.c[:size])
            s = np.sin(q, out=w.s[:size])
            if op.sign < 0:
                np.negative(s, out=s)
            x, y = R[:, op.a], R[:, op.b]
            np.multiply(x, s, out=a_buf)  # x·s
            np.multiply(y, s, out=b_buf)  # y·s
            x *= c
            x += b_buf  # x c + y s
            y *= c
            y -= a_buf  # y c − x s
        elif isinstance(op, _UnitTurn):
            u = op.axis
            q = col(op.src)
            c = np.cos(q)
            s = np.sin(q)
            K = np.array([[0.0, -u[2], u[1]], [u[2], 0.0, -u[0]], [-u[1], u[0], 0.0]])
            K2 = K @ K
            omc = 1.0 - c
            Q = [[(i == j) + K[i, j] * s + K2[i, j] * omc for j in range(3)] for i in range(3)]
            _times(R, Q, w.R2[:, :, :size])
        elif isinstance(op, _FixedRotation):
            _times(R, op.R, w.R2[:, :, :size])
        elif isinstance(op, _Shift3):
            for comp in range(3):
                t = float(op.t[comp])
                parts = tuple((float(u[comp]), src) for u, src in op.terms if u[comp] != 0.0)
                if parts or t != 0.0:  # p += R[:, comp]·(t + Σ u·q), the sum as in the plane
                    p += np.multiply(R[:, comp], _fill(t, parts, col), out=a_buf)
        else:
            dpsi, dbeta, dphi = (col(src) if src >= 0 else None for src in op.srcs)
            old = w.R2[:, :, :size]
            old[:] = R
            c0, c1, c2 = old[:, 0], old[:, 1], old[:, 2]
            if dphi is not None:
                R[:, 0] += np.multiply(c1, dphi, out=a_buf)
                R[:, 1] -= np.multiply(c0, dphi, out=a_buf)
            if dbeta is not None:
                R[:, 0] -= np.multiply(c2, dbeta, out=a_buf)
                R[:, 2] += np.multiply(c0, dbeta, out=a_buf)
            if dpsi is not None:
                R[:, 1] += np.multiply(c2, dpsi, out=a_buf)
                R[:, 2] -= np.multiply(c1, dpsi, out=a_buf)
    return R, p


# One configuration of a spatial chain runs the same ops on Python floats: R a flat list of
# nine floats by columns (R[3j + i] = R_ij), p a list of three. Every product and sum is the
# one of :func:`_run_spatial`, in its order, so a single call and a chunk agree to the bit.
#: A spatial op lowered to Python floats: a kind (one of the ``_K_*`` below) and its data.
_ScalarOp = tuple[Any, ...]
_K_AXIS, _K_UNIT, _K_FIXED, _K_SHIFT, _K_LINEAR = range(5)


def _scalar_ops(ops: Sequence[_SpatialOp], qmap: Sequence[int] | None) -> list[_ScalarOp]:
    """The spatial ops with Python floats for their constants (input columns via ``qmap``)."""
    src: Callable[[int], int] = (lambda s: s) if qmap is None else qmap.__getitem__
    out: list[_ScalarOp] = []
    for op in ops:
        if isinstance(op, _AxisTurn):
            out.append((_K_AXIS, 3 * op.a, 3 * op.b, src(op.src), op.sign < 0))
        elif isinstance(op, _UnitTurn):
            u = op.axis
            K = np.array([[0.0, -u[2], u[1]], [u[2], 0.0, -u[0]], [-u[1], u[0], 0.0]])
            out.append((_K_UNIT, K.tolist(), (K @ K).tolist(), src(op.src)))
        elif isinstance(op, _FixedRotation):
            # per column j of R·R0: the terms (3k, R0_kj) of its sum, zeros left out
            columns = tuple(
                tuple((3 * k, float(op.R[k, j])) for k in range(3) if op.R[k, j] != 0.0)
                for j in range(3)
            )
            out.append((_K_FIXED, columns))
        elif isinstance(op, _Shift3):
            comps = []
            for comp in range(3):
                t = float(op.t[comp])
                parts = tuple((float(u[comp]), src(s)) for u, s in op.terms if u[comp] != 0.0)
                if parts or t != 0.0:  # one term u = 1 (a joint's or δ's own axis): its column
                    one = parts[0][1] if len(parts) == 1 and parts[0][0] == 1.0 else -1
                    comps.append((3 * comp, t, one, parts))
            out.append((_K_SHIFT, tuple(comps)))
        else:
            out.append((_K_LINEAR, *(src(s) if s >= 0 else -1 for s in op.srcs)))
    return out


def _run_spatial_scalar(
    R: list[_Value], p: list[_Value], ops: Sequence[_ScalarOp], col: Callable[[int], float]
) -> None:
    """:func:`_run_spatial` on one configuration: R (9 floats by columns) and p, in place.

    The values are Python floats throughout (typed as :data:`_Value`, what :func:`_fill`
    returns).
    """
    sin, cos = math.sin, math.cos
    for op in ops:
        kind = op[0]
        if kind == _K_AXIS:  # columns a, b of R turn: x c + y s, y c − x s
            _, a, b, src, negative = op
            q = col(src)
            c = cos(q)
            s = -sin(q) if negative else sin(q)
            x0, x1, x2, y0, y1, y2 = R[a], R[a + 1], R[a + 2], R[b], R[b + 1], R[b + 2]
            R[a], R[a + 1], R[a + 2] = x0 * c + y0 * s, x1 * c + y1 * s, x2 * c + y2 * s
            R[b], R[b + 1], R[b + 2] = y0 * c - x0 * s, y1 * c - x1 * s, y2 * c - x2 * s
        elif kind == _K_SHIFT:  # p += R[:, comp]·(t + Σ u·q)
            for a, t, one, parts in op[1]:
                f = col(one) + t if one >= 0 else _fill(t, parts, col)  # _fill's first term
                p[0] += R[a] * f
                p[1] += R[a + 1] * f
                p[2] += R[a + 2] * f
        elif kind == _K_FIXED or kind == _K_UNIT:
            if kind == _K_FIXED:
                columns = op[1]
            else:  # Rodrigues: every term kept, as the chunk's arrays are
                _, K, K2, src = op
                q = col(src)
                c, s = cos(q), sin(q)
                omc = 1.0 - c
                columns = tuple(
                    tuple((3 * k, (k == j) + K[k][j] * s + K2[k][j] * omc) for k in range(3))
                    for j in range(3)
                )
            old = R[:]
            for j, terms in enumerate(columns):
                i = 3 * j
                if not terms:
                    R[i] = R[i + 1] = R[i + 2] = 0.0
                    continue
                k, coef = terms[0]  # x·1.0 is x: the bits of the chunk's skipped product
                a0, a1, a2 = old[k] * coef, old[k + 1] * coef, old[k + 2] * coef
                for k, coef in terms[1:]:
                    a0, a1, a2 = a0 + old[k] * coef, a1 + old[k + 1] * coef, a2 + old[k + 2] * coef
                R[i], R[i + 1], R[i + 2] = a0, a1, a2
        else:  # eq (19): R ← R·(I + [[0, −dφ, dβ], [dφ, 0, −dψ], [−dβ, dψ, 0]])
            _, spsi, sbeta, sphi = op
            c0, c1, c2 = R[0:3], R[3:6], R[6:9]
            if sphi >= 0:
                d = col(sphi)
                R[0], R[1], R[2] = R[0] + c1[0] * d, R[1] + c1[1] * d, R[2] + c1[2] * d
                R[3], R[4], R[5] = R[3] - c0[0] * d, R[4] - c0[1] * d, R[5] - c0[2] * d
            if sbeta >= 0:
                d = col(sbeta)
                R[0], R[1], R[2] = R[0] - c2[0] * d, R[1] - c2[1] * d, R[2] - c2[2] * d
                R[6], R[7], R[8] = R[6] + c0[0] * d, R[7] + c0[1] * d, R[8] + c0[2] * d
            if spsi >= 0:
                d = col(spsi)
                R[3], R[4], R[5] = R[3] + c2[0] * d, R[4] + c2[1] * d, R[5] + c2[2] * d
                R[6], R[7], R[8] = R[6] - c1[0] * d, R[7] - c1[1] * d, R[8] - c1[2] * d


# ---------------------------------------------------------------------- the compiled chain
class ChainProgram:
    """The kinematic chain of one frame of an arm, compiled for batch evaluation.

    Built from the Pinocchio model: per joint on the frame's chain, its fixed placement
    (``model.jointPlacements``) and its motion (revolute about an axis, prismatic along an
    axis, from the joint's motion subspace). Neighbouring fixed placements are multiplied
    together. When every rotation is about z and every translation lies in the x-y plane
    (the reference arm), the chain runs on complex numbers (position x + iy, rotation
    e^{iφ}); otherwise on 3×3 rotations and 3-vectors in structure-of-arrays form.

    Attributes:
        planar: The chain runs in the plane (complex form).
        linearized: Deflection blocks are the first-order eq (19) matrices.
        frame_id: Pinocchio frame index of the frame.
    """

    def __init__(
        self, model: pin.Model, layout: ArmLayout, frame_id: int, linearized: bool
    ) -> None:
        """Compile the chain of ``frame_id`` (see the class docstring).

        Args:
            model: The arm's Pinocchio model.
            layout: Its layout.
            frame_id: The frame.
            linearized: First-order deflection blocks (eq 19).

        Raises:
            UnsupportedJointError: A joint on the chain that is neither revolute nor prismatic.
        """
        self.frame_id = frame_id
        self.linearized = linearized
        #: Joint ids from the root to the frame (Pinocchio's supports, without the universe).
        self.chain: tuple[int, ...] = layout.chain(frame_id)
        #: First virtual joint of each complete deflection block on the chain → block index.
        self.block_at = {
            layout.first_virtual_joint_ids[i]: i for i in layout.blocks_above(frame_id)
        }
        self.n = len(layout.joint_names)
        self.m, self.k = layout.deflection_shape
        steps = _chain_steps(model, layout, frame_id, linearized)
        planar = _planar_ops(steps, layout.dofs)
        self.planar = planar is not None
        self._planar: list[_PlanarOp] = []  # the planar program, its positions-only part
        self._planar_p: list[_PlanarOp] = []
        self._planar_q: list[_PlanarOp] = []  # the planar program on Pinocchio's q
        self._R0, self._t0 = np.eye(3), np.zeros(3)  # the spatial program
        self._spatial: list[_SpatialOp] = []
        self._spatial_p: list[_SpatialOp] = []
        self._scalar: list[_ScalarOp] = []  # the spatial program on floats, on θ and on q
        self._scalar_q: list[_ScalarOp] = []
        qmap = [int(i) for i in layout.theta_q_indices]
        qmap += [int(i) for i in layout.deflection_q_indices.ravel()]
        if planar is not None:
            self._planar = planar
            self._planar_p = _positions_only(planar)
            self._planar_q = [op.remap(qmap) for op in planar]
        else:
            self._R0, self._t0, self._spatial = _spatial_ops(steps)
            self._spatial_p = _positions_only(self._spatial)
            self._scalar = _scalar_ops(self._spatial, None)
            self._scalar_q = _scalar_ops(self._spatial, qmap)
        #: R0 by columns and t0 as floats, where the spatial program on floats starts.
        self._start = (self._R0.T.ravel().tolist(), self._t0.tolist())

    def _columns(
        self, thetas: NDArray[np.float64], deflections: NDArray[np.float64]
    ) -> Callable[[int], NDArray[np.float64]]:
        n = self.n
        flat = deflections.reshape(deflections.shape[0], -1)

        def col(src: int) -> NDArray[np.float64]:
            return thetas[:, src] if src < n else flat[:, src - n]

        return col

    def poses(self, thetas: _Floats, deflections: _Floats, out: _Floats, work: Work) -> None:
        """Write the (C, 4, 4) poses of one chunk of validated inputs into ``out``.

        Args:
            thetas: Joint angles of the chunk, shape (C, n), finite [rad].
            deflections: Deflections of the chunk, shape (C, m, k), finite [m, rad].
            out: Where the (C, 4, 4) poses go.
            work: Buffers from :meth:`work` with a size of at least C.
        """
        self._chunk(thetas, deflections, out, work, False)

    def positions(self, thetas: _Floats, deflections: _Floats, out: _Floats, work: Work) -> None:
        """Write the (C, 3) frame origins [m] of one chunk into ``out``, as :meth:`poses`.

        The program without the rotations after its last translation.
        """
        self._chunk(thetas, deflections, out, work, True)

    def _chunk(
        self, thetas: _Floats, deflections: _Floats, out: _Floats, work: Work, origin: bool
    ) -> None:
        """:meth:`poses` (``origin`` False) or :meth:`positions` (True) of one chunk."""
        size = thetas.shape[0]
        col = self._columns(thetas, deflections)
        if self.planar:
            assert isinstance(work, _PlanarWork)
            r, p = _run_planar(self._planar_p if origin else self._planar, col, np.sin, np.cos)
            x, y = (0.0, 0.0) if p is None else p
            if origin:
                buf = work.pos[:, :size]
                buf[0], buf[1] = x, y
            else:
                c, s = (1.0, 0.0) if r is None else r
                buf = work.pose[:, :size]
                buf[0] = buf[5] = c
                buf[4] = s
                np.negative(buf[4], out=buf[1])
                buf[3] = x
                buf[7] = y
        else:
            assert isinstance(work, _SpatialWork)
            ops = self._spatial_p if origin else self._spatial
            R, pos = _run_spatial(self._R0, self._t0, ops, col, size, work)
            if origin:
                buf = pos
            else:
                buf = work.pose[:, :size]
                b = buf.reshape(4, 4, size)
                b[:3, :3] = R
                b[:3, 3] = pos
        out.reshape(size, 3 if origin else 16)[:] = buf.T

    def work(self, size: int) -> Work:
        """Work buffers for chunks of up to ``size`` configurations."""
        return _PlanarWork(size) if self.planar else _SpatialWork(size)

    def pose_scalar(self, values: list[float], by_q: bool = False) -> NDArray[np.float64]:
        """The (4, 4) pose of one configuration, with Python floats.

        The same program as :meth:`poses`, run on floats (``math.sin``) instead of arrays,
        in the same order of operations: the same bits as a chunk.

        Args:
            values: θ followed by the flattened deflection array; with ``by_q``, the
                Pinocchio configuration q of an arm without continuous joints.
            by_q: ``values`` is q.

        Returns:
            The (4, 4) homogeneous matrix.
        """
        col = values.__getitem__
        if not self.planar:
            R: list[_Value] = [*self._start[0]]
            p: list[_Value] = [*self._start[1]]
            _run_spatial_scalar(R, p, self._scalar_q if by_q else self._scalar, col)
            return np.array(
                [
                    [R[0], R[3], R[6], p[0]],
                    [R[1], R[4], R[7], p[1]],
                    [R[2], R[5], R[8], p[2]],
                    [0.0, 0.0, 0.0, 1.0],
                ]
            )
        r, pl = _run_planar(self._planar_q if by_q else self._planar, col, math.sin, math.cos)
        c, s = (1.0, 0.0) if r is None else r
        x, y = (0.0, 0.0) if pl is None else pl
        T = _IDENTITY.copy()
        T[0, 0] = T[1, 1] = c
        T[1, 0] = s
        T[0, 1] = -s
        T[0, 3] = x
        T[1, 3] = y
        return T


def program(arm: ArmModel, frame: str | None, linearized: bool) -> ChainProgram:
    """The compiled chain of a frame of ``arm`` (cached in its layout).

    Args:
        arm: The arm.
        frame: Frame name; None for the tip frame.
        linearized: First-order deflection blocks (eq 19).

    Returns:
        The chain, evaluated by :meth:`ChainProgram.poses` and :meth:`ChainProgram.positions`.

    Raises:
        UnknownNameError: An unknown frame name.
        UnsupportedJointError: A joint on the chain that is neither revolute nor prismatic.
    """
    layout = arm.layout
    fid = layout.tip_frame_id if frame is None else arm.frame_id(frame)
    return frame_program(arm.model, layout, fid, linearized)


def frame_program(
    model: pin.Model, layout: ArmLayout, frame_id: int, linearized: bool
) -> ChainProgram:
    """:func:`program` of a frame id (cached in ``layout``)."""
    flag = bool(linearized)
    return layout.memo(("chain", frame_id, flag), ChainProgram, model, layout, frame_id, flag)
