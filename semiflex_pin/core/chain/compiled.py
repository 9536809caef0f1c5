"""The compiled chain of one frame: :class:`ChainProgram`, and :func:`program` to get it."""

from __future__ import annotations

import struct
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ...exceptions import InvalidOptionError
from ..layout import ArmLayout
from .codegen import Block, Generated, chunk_constants, chunk_source, compile_source, scalar_source
from .planar import PlanarOp, Shift, lower_planar, planar_ops
from .spatial import Shift3, SpatialOp, lower_spatial, spatial_ops
from .steps import LINEARIZATION_WARN_ANGLE, chain_steps

if TYPE_CHECKING:
    from ..model import ArmModel

__all__ = ["VARIANTS", "ChainProgram", "Work", "frame_program", "program", "single_function"]

#: Arrays of floats (inputs, outputs and buffers of a chunk).
_Floats = NDArray[np.float64]

#: The generated functions of a program (:meth:`ChainProgram.generated`): the pose of one
#: configuration from θ and the deflection, the same from Pinocchio's q, the poses of a
#: chunk, the frame origins of a chunk.
VARIANTS = ("single", "single_q", "chunk", "chunk_positions")

_Op = TypeVar("_Op", PlanarOp, SpatialOp)


def _positions_only(ops: list[_Op]) -> list[_Op]:
    """Drop the rotations after the last shift: they do not move the frame origin."""
    last = max((i for i, op in enumerate(ops) if isinstance(op, Shift | Shift3)), default=-1)
    return ops[: last + 1]


#: The entries of a (4, 4) pose, row by row, as (name, component) of the generated code
#: (component -1: a number) or constants: spatial R = [r0 r1 r2] and p, planar rc + i·rs
#: and px + i·py (``ns`` = −rs).
_SPATIAL_POSE: tuple[tuple[str, int] | float, ...] = (
    *(x for i in range(3) for x in (("r0", i), ("r1", i), ("r2", i), ("p", i))),
    *(0.0, 0.0, 0.0, 1.0),
)
_PLANAR_POSE: tuple[tuple[str, int] | float, ...] = (
    *(("rc", -1), ("ns", -1), 0.0, ("px", -1)),
    *(("rs", -1), ("rc", -1), 0.0, ("py", -1)),
    *(0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0),
)
#: What a chunk's generated function returns, for poses and for positions.
_CHUNK_OUT = {
    True: (("rc", "rs", "ns", "px", "py"), ("px", "py")),
    False: (("r0", "r1", "r2", "p"), ("p",)),
}
_NEGATED_SINE = Block(("ns",), (("neg", "rs"),))
#: The single pose returned by the generated code: the 16 floats packed into a new buffer,
#: viewed as a (4, 4) array (0.3 us less than ``np.fromiter(...).reshape(4, 4)``; writable,
#: its own memory, a bytearray the array's base).
_POSE_TEMPLATE = "_ndarray((4, 4), _float, _bytearray(_pack({})))"
_POSE_NAMESPACE = {
    "_ndarray": np.ndarray,
    "_float": np.float64,
    "_bytearray": bytearray,
    "_pack": struct.Struct("=16d").pack,
}


#: Row stride of the work buffers, modulo 4 KiB [bytes]: successive rows start 5 cache
#: lines apart. Rows a power of two apart (8192 configurations are 64 KiB) fall into the
#: same L1 sets, and a ufunc that reads two rows and writes a third at the same offsets
#: modulo 4 KiB stalls on false store-to-load dependencies: the planar chunk then ran
#: 7-13 % slower than with these strides (measured, CPU time per configuration).
_ROW_OFFSET = 320


def _rows(*shape: int) -> _Floats:
    """Zeros of ``shape``, rows of its last axis ≡ :data:`_ROW_OFFSET` bytes apart mod 4 KiB."""
    *lead, size = shape
    page = 4096 // 8
    stride = size + (_ROW_OFFSET // 8 - size) % page
    rows: _Floats = np.zeros((*lead, stride))[..., :size]
    return rows


class Work:
    """Work buffers of one chunk of up to ``size`` configurations for a program.

    Every buffer is a row of :func:`_rows`: views into arrays whose row stride is not a
    multiple of 4 KiB (see :data:`_ROW_OFFSET`).

    Attributes:
        pose: The poses by entries, (16, size).
        pos: The frame origins by components, (3, size).
    """

    def __init__(self, vectors: int, numbers: int, size: int) -> None:
        self.size = size
        self.V = _rows(vectors, 3, size)
        self.S = _rows(numbers, size)
        self.pose = _rows(16, size)
        self.pose[10] = self.pose[15] = 1.0
        self.pos = _rows(3, size)
        self._views: tuple[int, list[_Floats], list[_Floats]] = (-1, [], [])

    def views(self, size: int) -> tuple[list[_Floats], list[_Floats]]:
        """The vector and number buffers cut to ``size`` configurations."""
        if self._views[0] != size:
            self._views = (size, [v[:, :size] for v in self.V], [v[:size] for v in self.S])
        return self._views[1], self._views[2]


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
    e^{iφ}); otherwise on 3×3 rotations and 3-vectors. Either program is lowered once to
    the blocks of :mod:`.codegen`, from which straight-line Python is generated, on first
    use, for floats and for arrays (:meth:`generated`).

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
        self._start: dict[str, Any]
        if planar is not None:
            self._start, blocks = lower_planar(planar)
            self._blocks = [*blocks, _NEGATED_SINE]
            self._blocks_p = lower_planar(_positions_only(planar))[1]
        else:
            R0, t0, spatial = spatial_ops(steps)
            self._start, self._blocks = lower_spatial(R0, t0, spatial)
            self._blocks_p = lower_spatial(R0, t0, _positions_only(spatial))[1]
        #: The index in q of each input column (θ, then the flattened deflection).
        self._qmap = [int(i) for i in layout.theta_q_indices]
        self._qmap += [int(i) for i in layout.deflection_q_indices.ravel()]
        self._nq = model.nq
        #: The input columns of the deflection angles (dψ, dβ, dφ or dφ) of every link: the
        #: single linearised FK's guard (LINEARIZATION_WARN_ANGLE).
        n, (m, k) = self.n, layout.deflection_shape
        rotation = layout.rotation_columns
        self._angles = [n + i * k + r for i in range(m) for r in rotation]
        self._generated: dict[str, Generated] = {}
        #: The functions of :meth:`pose_scalar`, from θ (False) and from q (True).
        self._single: dict[bool, Callable[..., NDArray[np.float64]] | None] = {
            False: None,
            True: None,
        }

    # ------------------------------------------------------------------ generated code
    def generated(self, variant: str = "single") -> Generated:
        """A generated function of this program, compiled on first use.

        ``print(prog.generated("single").source)`` shows the straight-line Python that
        :meth:`pose_scalar` runs.

        Args:
            variant: One of :data:`VARIANTS`.

        Returns:
            The function with its source.

        Raises:
            InvalidOptionError: An unknown variant.
        """
        found = self._generated.get(variant)
        if found is None:  # two threads may both build it: the same function, either kept
            found = self._generated[variant] = self._generate(variant)
        return found

    def _generate(self, variant: str) -> Generated:
        name = f"chain_{self.frame_id}_{'linearized' if self.linearized else 'exact'}_{variant}"
        if variant in ("single", "single_q"):
            by_q = variant == "single_q"
            source = scalar_source(
                name,
                self._blocks,
                self._start,
                _PLANAR_POSE if self.planar else _SPATIAL_POSE,
                self._qmap if by_q else None,
                self._nq if by_q else self.n + self.m * self.k,
                _POSE_TEMPLATE,
                None if by_q or not self.linearized else self._angles,
                LINEARIZATION_WARN_ANGLE,
            )
            return Generated(name, source, compile_source(name, source, _POSE_NAMESPACE))
        if variant in ("chunk", "chunk_positions"):
            origin = variant == "chunk_positions"
            outputs = _CHUNK_OUT[self.planar][origin]
            blocks: Sequence[Block] = self._blocks_p if origin else self._blocks
            source, vectors, numbers = chunk_source(name, blocks, self._start, outputs)
            function = compile_source(name, source, chunk_constants(self._start))
            return Generated(name, source, function, vectors, numbers)
        raise InvalidOptionError(f"variant must be one of {', '.join(VARIANTS)}, got {variant!r}")

    # ------------------------------------------------------------------ chunks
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
        run = self.generated("chunk_positions" if origin else "chunk").function
        values = run(self._columns(thetas, deflections), *work.views(size))
        if origin:
            buf = work.pos[:, :size]
            for i, v in enumerate(values):  # (x, y) planar, p (3, C) spatial
                buf[i : i + 3 - 2 * self.planar] = v
        else:
            buf = work.pose[:, :size]
            if self.planar:
                rc, rs, ns, px, py = values
                buf[0] = buf[5] = rc
                buf[1], buf[3], buf[4], buf[7] = ns, px, rs, py
            else:
                b = buf.reshape(4, 4, size)
                for j, v in enumerate(values):
                    b[:3, j] = v
        out.reshape(size, 3 if origin else 16)[:] = buf.T

    def work(self, size: int) -> Work:
        """Work buffers for chunks of up to ``size`` configurations."""
        pose, origin = self.generated("chunk"), self.generated("chunk_positions")
        vectors = max(pose.vectors, origin.vectors)
        return Work(vectors, max(pose.numbers, origin.numbers), size)

    # ------------------------------------------------------------------ one configuration
    def pose_scalar(self, values: list[float], by_q: bool = False) -> NDArray[np.float64]:
        """The (4, 4) pose of one configuration, with Python floats.

        The same program as :meth:`poses`, generated for floats (``math.sin``) instead of
        arrays, in the same order of operations: the same bits as a chunk.

        Args:
            values: θ followed by the flattened deflection array; with ``by_q``, the
                Pinocchio configuration q of an arm without continuous joints.
            by_q: ``values`` is q.

        Returns:
            The (4, 4) homogeneous matrix, whatever the deflection angles (the linearised
            ``single`` function is called with ``checked=False``).
        """
        run = self._single[by_q]
        if run is None:  # compiled on first use (two threads may both: either is kept)
            run = self._single[by_q] = self.generated("single_q" if by_q else "single").function
        pose: NDArray[np.float64] = (
            run(values, False) if self.linearized and not by_q else run(values)
        )
        return pose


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


def single_function(
    model: pin.Model, layout: ArmLayout, frame_id: int, linearized: bool
) -> Callable[..., NDArray[np.float64] | None]:
    """The generated ``single`` function of a frame's program (:meth:`ChainProgram.generated`).

    ``f(values)``: the pose from θ followed by the flattened deflection, as
    :meth:`ChainProgram.pose_scalar`; for a linearised program None when a deflection
    angle is NaN or beyond ±:data:`~.steps.LINEARIZATION_WARN_ANGLE`, unless called as
    ``f(values, False)``. For a caller that keeps it in ``layout.memo`` (the single
    linearised FK): no call of :meth:`ChainProgram.pose_scalar` and no angle check of its
    own per pose.
    """
    function: Callable[..., NDArray[np.float64] | None] = (
        frame_program(model, layout, frame_id, linearized).generated("single").function
    )
    return function
