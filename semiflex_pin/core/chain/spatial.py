"""The program of a spatial chain: 3×3 rotations and 3-vectors, on chunks or on floats."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .steps import Const, Prismatic, Revolute, Step, Value, fill, unit_column

__all__ = [
    "ScalarOp",
    "Shift3",
    "SpatialOp",
    "SpatialWork",
    "run_spatial",
    "run_spatial_scalar",
    "scalar_ops",
    "spatial_ops",
]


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
    """Rotation about a general unit axis by the input column ``src`` (Rodrigues).

    ``K`` is the axis's skew matrix (3, 3), ``K2`` = K·K: the rotation is I + K s + K2 (1 − c).
    """

    K: NDArray[np.float64]
    K2: NDArray[np.float64]
    src: int


@dataclass(frozen=True, slots=True, eq=False)
class _FixedRotation:
    """A fixed rotation: R ← R·R0, R0 a constant (3, 3) matrix."""

    R: NDArray[np.float64]


@dataclass(frozen=True, slots=True, eq=False)
class Shift3:
    """A translation p ← p + R·(t + Σ u·q), terms (u (3,), input column)."""

    t: NDArray[np.float64]
    terms: tuple[tuple[NDArray[np.float64], int], ...]


@dataclass(frozen=True, slots=True, eq=False)
class _LinearRotation:
    """The eq (19) rotation R ← R·(I + [[0, −dφ, dβ], [dφ, 0, −dψ], [−dβ, dψ, 0]]).

    ``srcs``: input columns of (dψ, dβ, dφ), -1 when absent.
    """

    srcs: tuple[int, int, int]


SpatialOp = _AxisTurn | _UnitTurn | _FixedRotation | Shift3 | _LinearRotation


def spatial_ops(
    steps: list[Step],
) -> tuple[NDArray[np.float64], NDArray[np.float64], list[SpatialOp]]:
    """Initial (R0, t0) and the remaining steps as spatial ops."""
    R0, t0 = np.eye(3), np.zeros(3)
    if steps and isinstance(steps[0], Const):
        R0, t0 = steps[0].R, steps[0].t
        steps = steps[1:]
    ops: list[SpatialOp] = []

    def shift(t: NDArray[np.float64], terms: tuple = ()) -> None:
        last = ops[-1] if ops else None
        if isinstance(last, Shift3):  # neighbouring shifts add up
            ops[-1] = Shift3(last.t + t, last.terms + terms)
        else:
            ops.append(Shift3(t, terms))

    for s in steps:
        if isinstance(s, Const):
            if (s.t != 0.0).any():
                shift(s.t.copy())
            if not (s.R == np.eye(3)).all():
                ops.append(_FixedRotation(s.R.copy()))
        elif isinstance(s, Revolute):
            hit = [a for a in range(3) if abs(abs(s.axis[a]) - 1.0) == 0.0]
            if hit:
                a, b = _AXIS_COLUMNS[hit[0]]
                ops.append(_AxisTurn(a, b, s.src, 1.0 if s.axis[hit[0]] > 0 else -1.0))
            else:
                u = s.axis
                K = np.array([[0.0, -u[2], u[1]], [u[2], 0.0, -u[0]], [-u[1], u[0], 0.0]])
                ops.append(_UnitTurn(K, K @ K, s.src))
        elif isinstance(s, Prismatic):
            shift(np.zeros(3), ((s.axis.copy(), s.src),))
        else:
            dx, dy, dz, dpsi, dbeta, dphi = s.srcs
            terms = tuple((np.eye(3)[c], src) for c, src in enumerate((dx, dy, dz)) if src >= 0)
            shift(np.zeros(3), terms)
            ops.append(_LinearRotation((dpsi, dbeta, dphi)))
    return R0, t0, ops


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


class SpatialWork:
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


def run_spatial(
    R0: NDArray[np.float64],
    t0: NDArray[np.float64],
    ops: Sequence[SpatialOp],
    col: Callable[[int], NDArray[np.float64]],
    size: int,
    w: SpatialWork,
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
            q = col(op.src)
            c = np.cos(q)
            s = np.sin(q)
            K, K2 = op.K, op.K2
            omc = 1.0 - c
            Q = [[(i == j) + K[i, j] * s + K2[i, j] * omc for j in range(3)] for i in range(3)]
            _times(R, Q, w.R2[:, :, :size])
        elif isinstance(op, _FixedRotation):
            _times(R, op.R, w.R2[:, :, :size])
        elif isinstance(op, Shift3):
            for comp in range(3):
                t = float(op.t[comp])
                parts = tuple((float(u[comp]), src) for u, src in op.terms if u[comp] != 0.0)
                if parts or t != 0.0:  # p += R[:, comp]·(t + Σ u·q), the sum as in the plane
                    p += np.multiply(R[:, comp], fill(t, parts, col), out=a_buf)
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
# one of :func:`run_spatial`, in its order, so a single call and a chunk agree to the bit.
#: A spatial op lowered to Python floats: a kind (one of the ``_K_*`` below) and its data.
ScalarOp = tuple[Any, ...]
_K_AXIS, _K_UNIT, _K_FIXED, _K_SHIFT, _K_LINEAR = range(5)


def scalar_ops(ops: Sequence[SpatialOp], qmap: Sequence[int] | None) -> list[ScalarOp]:
    """The spatial ops with Python floats for their constants (input columns via ``qmap``)."""
    src: Callable[[int], int] = (lambda s: s) if qmap is None else qmap.__getitem__
    out: list[ScalarOp] = []
    for op in ops:
        if isinstance(op, _AxisTurn):
            out.append((_K_AXIS, 3 * op.a, 3 * op.b, src(op.src), op.sign < 0))
        elif isinstance(op, _UnitTurn):
            out.append((_K_UNIT, op.K.tolist(), op.K2.tolist(), src(op.src)))
        elif isinstance(op, _FixedRotation):
            # per column j of R·R0: the terms (3k, R0_kj) of its sum, zeros left out
            columns = tuple(
                tuple((3 * k, float(op.R[k, j])) for k in range(3) if op.R[k, j] != 0.0)
                for j in range(3)
            )
            out.append((_K_FIXED, columns))
        elif isinstance(op, Shift3):
            comps = []
            for comp in range(3):
                t = float(op.t[comp])
                parts = tuple((float(u[comp]), src(s)) for u, s in op.terms if u[comp] != 0.0)
                if parts or t != 0.0:  # one term u = 1 (a joint's or δ's own axis): its column
                    comps.append((3 * comp, t, unit_column(parts), parts))
            out.append((_K_SHIFT, tuple(comps)))
        else:
            out.append((_K_LINEAR, *(src(s) if s >= 0 else -1 for s in op.srcs)))
    return out


def run_spatial_scalar(
    R: list[Value], p: list[Value], ops: Sequence[ScalarOp], col: Callable[[int], float]
) -> None:
    """:func:`run_spatial` on one configuration: R (9 floats by columns) and p, in place.

    The values are Python floats throughout (typed as :data:`Value`, what :func:`fill`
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
                f = col(one) + t if one >= 0 else fill(t, parts, col)  # fill's first term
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
