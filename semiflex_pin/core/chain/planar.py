"""The program of a chain in the x-y plane, on complex numbers held as pairs of reals."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .codegen import Block, Expr, In, fill_expr
from .steps import PLANAR_TOL, Const, Prismatic, Revolute, Step, Terms

__all__ = ["PlanarOp", "Shift", "lower_planar", "planar_ops"]

# A planar chain runs on complex numbers held as (real, imaginary) pairs: p = px + i·py the
# frame origin, r = rc + i·rs its rotation about z, lowered to the blocks of :mod:`.codegen`
# (one configuration on Python floats, a chunk on (C,) arrays). Real operations only: numpy's
# complex multiply may fuse multiply-adds in its vector loop and not in its remainder, so its
# result would depend on where a configuration falls in a chunk; real multiplications and
# additions are rounded the same everywhere, for floats and arrays.


@dataclass(frozen=True, slots=True)
class _Turn:
    """A revolute joint about ±z by the input column ``src``: r ← r·e^{i·sign·q}."""

    src: int
    sign: float


@dataclass(frozen=True, slots=True)
class _FixedTurn:
    """A fixed rotation about z: r ← r·(cos + i·sin)."""

    cos: float
    sin: float


@dataclass(frozen=True, slots=True)
class Shift:
    """A translation p ← p + r·(x + i·y), x = x0 + Σ u·q over ``x_terms``, y likewise."""

    x0: float
    y0: float
    x_terms: Terms
    y_terms: Terms


@dataclass(frozen=True, slots=True)
class _LinearTurn:
    """The rotation part of the planar eq (19) block, dφ from ``src``: r ← r·(1 + i·dφ)."""

    src: int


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
    for s in steps:
        step_ops = _step_ops(s, dofs)
        if step_ops is None:
            return None
        for op in step_ops:
            last = ops[-1] if ops else None
            if isinstance(op, Shift) and isinstance(last, Shift):  # neighbouring shifts add up
                ops[-1] = Shift(
                    last.x0 + op.x0,
                    last.y0 + op.y0,
                    last.x_terms + op.x_terms,
                    last.y_terms + op.y_terms,
                )
            else:
                ops.append(op)
    return ops


def _step_ops(s: Step, dofs: str) -> list[PlanarOp] | None:
    """The planar ops of one step, or None when it leaves the x-y plane."""
    if isinstance(s, Const):
        return _const_ops(s)
    if isinstance(s, Revolute):
        if abs(abs(s.axis[2]) - 1.0) > PLANAR_TOL:
            return None
        return [_Turn(s.src, 1.0 if s.axis[2] > 0 else -1.0)]
    if isinstance(s, Prismatic):
        if abs(s.axis[2]) > PLANAR_TOL:
            return None
        return [_shift(0j, ((complex(s.axis[0], s.axis[1]), s.src),))]
    if dofs != "planar":
        return None
    dx, dy, _, _, _, dphi = s.srcs
    return [_shift(0j, ((1 + 0j, dx), (1j, dy))), _LinearTurn(dphi)]


def _const_ops(s: Const) -> list[PlanarOp] | None:
    """The shift and the turn of a fixed transform, or None when it leaves the x-y plane."""
    R, t = s.R, s.t
    off = (R[0, 2], R[1, 2], R[2, 0], R[2, 1], R[2, 2] - 1.0)
    if max(abs(v) for v in off) > PLANAR_TOL:
        return None
    if abs(t[2]) > PLANAR_TOL * max(1.0, float(np.abs(t).max())):
        return None
    ops: list[PlanarOp] = []
    if t[0] != 0.0 or t[1] != 0.0:
        ops.append(_shift(complex(t[0], t[1])))
    if not (R[0, 0] == 1.0 and R[1, 0] == 0.0):
        ops.append(_FixedTurn(float(R[0, 0]), float(R[1, 0])))
    return ops


def lower_planar(ops: Sequence[PlanarOp]) -> tuple[dict[str, Any], list[Block]]:
    """The planar program as blocks of :mod:`.codegen`: the one table of its arithmetic.

    r and p start as 1 and 0, and are known to be so until an op first sets them: the
    first turn sets r = e^{iq} and the first shift p = x + iy, with no product by 1 or sum
    with 0 (which could turn a −0.0 into 0.0).

    Returns:
        The start values (``rc`` = 1, ``rs`` = ``px`` = ``py`` = 0) and the blocks, which
        leave the rotation in ``rc, rs`` and the position in ``px, py``.
    """
    start: dict[str, Any] = {"rc": 1.0, "rs": 0.0, "px": 0.0, "py": 0.0}
    lowering = _Lowering()
    for op in ops:
        if isinstance(op, _Turn):
            lowering.turn(op)
        elif isinstance(op, Shift):
            lowering.shift(op)
        elif isinstance(op, _LinearTurn):
            lowering.linear_turn(op)
        else:
            lowering.times(op.cos, op.sin)
    return start, lowering.blocks


@dataclass(slots=True)
class _Lowering:
    """The blocks of a planar program so far, and whether r and p still hold 1 and 0."""

    blocks: list[Block] = field(default_factory=list)
    turned: bool = False
    moved: bool = False

    def times(self, c: Expr, s: Expr) -> None:
        """The product r ← r·(c + i·s), in the order of Python's complex."""
        if self.turned:
            self.blocks.append(
                Block(
                    ("rc", "rs"),
                    (("-", ("*", "rc", c), ("*", "rs", s)), ("+", ("*", "rc", s), ("*", "rs", c))),
                )
            )
        else:
            self.blocks.append(Block(("rc", "rs"), (c, s)))
        self.turned = True

    def turn(self, op: _Turn) -> None:
        """The turn r ← r·e^{i·sign·q}."""
        q = In(op.src)
        sine: Expr = ("sin", q)
        self.blocks.append(Block(("c", "s"), (("cos", q), ("neg", sine) if op.sign < 0 else sine)))
        self.times("c", "s")

    def shift(self, op: Shift) -> None:
        """The shift p ← p + r·(x + i·y)."""
        x, y = fill_expr(op.x0, op.x_terms), fill_expr(op.y0, op.y_terms)
        if self.turned:  # x and y are read twice: named unless constants
            named = [(t, e) for t, e in (("x", x), ("y", y)) if not isinstance(e, float)]
            if named:
                self.blocks.append(Block(tuple(t for t, _ in named), tuple(e for _, e in named)))
            a: Expr = x if isinstance(x, float) else "x"
            b: Expr = y if isinstance(y, float) else "y"
            x = ("-", ("*", "rc", a), ("*", "rs", b))
            y = ("+", ("*", "rc", b), ("*", "rs", a))
        if self.moved:
            x, y = ("+", "px", x), ("+", "py", y)
        self.blocks.append(Block(("px", "py"), (x, y)))
        self.moved = True

    def linear_turn(self, op: _LinearTurn) -> None:
        """The linearised turn r ← r·(1 + i·dφ)."""
        d = In(op.src)
        if self.turned:
            self.blocks.append(
                Block(("rc", "rs"), (("-", "rc", ("*", "rs", d)), ("+", ("*", "rc", d), "rs")))
            )
        else:
            self.blocks.append(Block(("rc", "rs"), (1.0, d)))
        self.turned = True
