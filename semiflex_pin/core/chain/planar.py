"""The program of a chain in the x-y plane, on complex numbers held as pairs of reals."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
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
    blocks: list[Block] = []
    turned = moved = False

    def times(c: Expr, s: Expr) -> None:  # r ← r·(c + i·s), in the order of Python's complex
        if turned:
            blocks.append(
                Block(
                    ("rc", "rs"),
                    (("-", ("*", "rc", c), ("*", "rs", s)), ("+", ("*", "rc", s), ("*", "rs", c))),
                )
            )
        else:
            blocks.append(Block(("rc", "rs"), (c, s)))

    for op in ops:
        if isinstance(op, _Turn):
            q = In(op.src)
            sine: Expr = ("sin", q)
            blocks.append(Block(("c", "s"), (("cos", q), ("neg", sine) if op.sign < 0 else sine)))
            times("c", "s")
            turned = True
        elif isinstance(op, Shift):
            x, y = fill_expr(op.x0, op.x_terms), fill_expr(op.y0, op.y_terms)
            if turned:  # x and y are read twice: named unless constants
                named = [(t, e) for t, e in (("x", x), ("y", y)) if not isinstance(e, float)]
                if named:
                    blocks.append(Block(tuple(t for t, _ in named), tuple(e for _, e in named)))
                a: Expr = x if isinstance(x, float) else "x"
                b: Expr = y if isinstance(y, float) else "y"
                x = ("-", ("*", "rc", a), ("*", "rs", b))
                y = ("+", ("*", "rc", b), ("*", "rs", a))
            if moved:
                x, y = ("+", "px", x), ("+", "py", y)
            blocks.append(Block(("px", "py"), (x, y)))
            moved = True
        elif isinstance(op, _LinearTurn):
            d = In(op.src)
            if turned:
                blocks.append(
                    Block(("rc", "rs"), (("-", "rc", ("*", "rs", d)), ("+", ("*", "rc", d), "rs")))
                )
            else:
                blocks.append(Block(("rc", "rs"), (1.0, d)))
            turned = True
        else:
            times(op.cos, op.sin)
            turned = True
    return start, blocks
