"""The program of a chain in the x-y plane, on complex numbers held as pairs of reals."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from .steps import (
    PLANAR_TOL,
    Column,
    Const,
    Prismatic,
    Revolute,
    Step,
    Terms,
    Trig,
    Value,
    fill,
    unit_column,
)

__all__ = ["PlanarOp", "PlanarWork", "Shift", "planar_ops", "run_planar"]

# A planar chain runs on complex numbers held as (real, imaginary) pairs: p = x + iy the
# frame origin, r = cos + i·sin its rotation about z. The same code runs on Python floats
# (one configuration, :meth:`ChainProgram.pose_scalar`) and on (C,) arrays (a chunk): a
# value is a float or an array, and every operation below is an elementwise + − × of them.
# Real operations only: numpy's complex multiply may fuse multiply-adds in its vector loop and
# not in its remainder, so its result would depend on where a configuration falls in a chunk;
# real multiplications and additions are rounded the same everywhere, for floats and arrays.

#: A complex number as (real part, imaginary part).
_Pair = tuple[Value, Value]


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
class Shift:
    """A translation p ← p + r·(x + i·y), x = x0 + Σ u·q over ``x_terms``, y likewise."""

    x0: float
    y0: float
    x_terms: Terms
    y_terms: Terms
    #: The input column of x's (y's) only term when its coefficient is 1, else -1.
    x_one: int = field(init=False, repr=False, compare=False)
    y_one: int = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        for name, terms in (("x_one", self.x_terms), ("y_one", self.y_terms)):
            object.__setattr__(self, name, unit_column(terms))

    def remap(self, qmap: Sequence[int]) -> Shift:
        """This op with its input columns replaced by indices into ``qmap``."""
        return Shift(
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


PlanarOp = _Turn | _FixedTurn | Shift | _LinearTurn


def _shift(t: complex, terms: tuple[tuple[complex, int], ...] = ()) -> Shift:
    """The shift p ← p + r·(t + Σ u·q) of complex t and u, split into real and imaginary parts."""
    return Shift(
        t.real,
        t.imag,
        tuple((u.real, src) for u, src in terms if u.real != 0.0),
        tuple((u.imag, src) for u, src in terms if u.imag != 0.0),
    )


def planar_ops(steps: list[Step], dofs: str) -> list[PlanarOp] | None:
    """The steps as planar ops, or None when the chain leaves the x-y plane."""
    ops: list[PlanarOp] = []

    def shift(op: Shift) -> None:
        last = ops[-1] if ops else None
        if isinstance(last, Shift):  # neighbouring shifts add up
            ops[-1] = Shift(
                last.x0 + op.x0,
                last.y0 + op.y0,
                last.x_terms + op.x_terms,
                last.y_terms + op.y_terms,
            )
        else:
            ops.append(op)

    for s in steps:
        if isinstance(s, Const):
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
        elif isinstance(s, Revolute):
            if abs(abs(s.axis[2]) - 1.0) > PLANAR_TOL:
                return None
            ops.append(_Turn(s.src, 1.0 if s.axis[2] > 0 else -1.0))
        elif isinstance(s, Prismatic):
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


def _cmul(a: _Pair | None, b: _Pair) -> _Pair:
    """a·b (None: 1), in the order of operations of Python's complex product."""
    if a is None:
        return b
    return (a[0] * b[0] - a[1] * b[1], a[0] * b[1] + a[1] * b[0])


def run_planar(
    ops: Sequence[PlanarOp], col: Column, sin: Trig, cos: Trig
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
        # the products of _cmul written out where a program spends its time (Turn, Shift)
        if isinstance(op, _Turn):
            q = col(op.src)
            s = sin(q)
            c = cos(q)
            if op.sign < 0:
                s = -s
            r = (c, s) if r is None else (r[0] * c - r[1] * s, r[0] * s + r[1] * c)
        elif isinstance(op, Shift):  # a single unit term: fill's first step, col + c0
            x = col(op.x_one) + op.x0 if op.x_one >= 0 else fill(op.x0, op.x_terms, col)
            y = col(op.y_one) + op.y0 if op.y_one >= 0 else fill(op.y0, op.y_terms, col)
            if r is not None:
                x, y = r[0] * x - r[1] * y, r[0] * y + r[1] * x
            p = (x, y) if p is None else (p[0] + x, p[1] + y)
        elif isinstance(op, _LinearTurn):
            d = col(op.src)
            r = (1.0, d) if r is None else (r[0] - r[1] * d, r[0] * d + r[1])
        else:
            r = _cmul(r, (op.cos, op.sin))
    return r, p


class PlanarWork:
    """Output buffers of one chunk for a planar program."""

    def __init__(self, size: int) -> None:
        self.pose = np.zeros((16, size))
        self.pose[10] = self.pose[15] = 1.0
        self.pos = np.zeros((3, size))
