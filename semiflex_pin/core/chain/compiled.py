"""The compiled chain of one frame: :class:`ChainProgram`, and :func:`program` to get it."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, TypeVar

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..layout import ArmLayout
from .planar import PlanarOp, PlanarWork, Shift, planar_ops, run_planar
from .spatial import (
    ScalarOp,
    Shift3,
    SpatialOp,
    SpatialWork,
    run_spatial,
    run_spatial_scalar,
    scalar_ops,
    spatial_ops,
)
from .steps import Value, chain_steps

if TYPE_CHECKING:
    from ..model import ArmModel

__all__ = ["ChainProgram", "Work", "frame_program", "program"]

#: Arrays of floats (inputs, outputs and buffers of a chunk).
_Floats = NDArray[np.float64]

#: The pose of :meth:`ChainProgram.pose_scalar` before its entries are set.
_IDENTITY = np.eye(4)


_Op = TypeVar("_Op", PlanarOp, SpatialOp)


def _positions_only(ops: list[_Op]) -> list[_Op]:
    """Drop the rotations after the last shift: they do not move the frame origin."""
    last = max((i for i, op in enumerate(ops) if isinstance(op, Shift | Shift3)), default=-1)
    return ops[: last + 1]


#: Work buffers of one chunk, from :meth:`ChainProgram.work`.
Work = PlanarWork | SpatialWork


# ---------------------------------------------------------------------- the compiled chain
class ChainProgram:
    """The kinematic chain of one frame of an arm, compiled once for every evaluation.

    Chunks of configurations run it on numpy arrays (:meth:`poses`, :meth:`positions`), a
    single configuration on Python floats (:meth:`pose_scalar`), in the same order of
    operations: a single call and a chunk agree to the bit.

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
        self.n = len(layout.joint_names)
        self.m, self.k = layout.deflection_shape
        steps = chain_steps(model, layout, frame_id, linearized)
        planar = planar_ops(steps, layout.dofs)
        self.planar = planar is not None
        self._planar: list[PlanarOp] = []  # the planar program, its positions-only part
        self._planar_p: list[PlanarOp] = []
        self._planar_q: list[PlanarOp] = []  # the planar program on Pinocchio's q
        self._R0, self._t0 = np.eye(3), np.zeros(3)  # the spatial program
        self._spatial: list[SpatialOp] = []
        self._spatial_p: list[SpatialOp] = []
        self._scalar: list[ScalarOp] = []  # the spatial program on floats, on θ and on q
        self._scalar_q: list[ScalarOp] = []
        #: R0 by columns and t0 as floats, where the spatial program on floats starts.
        self._start: tuple[list[float], list[float]] = ([], [])
        qmap = [int(i) for i in layout.theta_q_indices]
        qmap += [int(i) for i in layout.deflection_q_indices.ravel()]
        if planar is not None:
            self._planar = planar
            self._planar_p = _positions_only(planar)
            self._planar_q = [op.remap(qmap) for op in planar]
        else:
            self._R0, self._t0, self._spatial = spatial_ops(steps)
            self._spatial_p = _positions_only(self._spatial)
            self._scalar = scalar_ops(self._spatial, None)
            self._scalar_q = scalar_ops(self._spatial, qmap)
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
            assert isinstance(work, PlanarWork)
            r, p = run_planar(self._planar_p if origin else self._planar, col, np.sin, np.cos)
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
            assert isinstance(work, SpatialWork)
            ops = self._spatial_p if origin else self._spatial
            R, pos = run_spatial(self._R0, self._t0, ops, col, size, work)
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
        return PlanarWork(size) if self.planar else SpatialWork(size)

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
            R: list[Value] = [*self._start[0]]
            p: list[Value] = [*self._start[1]]
            run_spatial_scalar(R, p, self._scalar_q if by_q else self._scalar, col)
            return np.array(
                [
                    [R[0], R[3], R[6], p[0]],
                    [R[1], R[4], R[7], p[1]],
                    [R[2], R[5], R[8], p[2]],
                    [0.0, 0.0, 0.0, 1.0],
                ]
            )
        r, pl = run_planar(self._planar_q if by_q else self._planar, col, math.sin, math.cos)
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
