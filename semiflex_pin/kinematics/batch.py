"""Vectorised kinematics of many configurations, chunk by chunk, with the compiled chain.

The chain of a frame is compiled once per arm (:func:`semiflex_pin.core.program`, cached
in the arm's layout); these functions check a batch, run it chunk by chunk through the
program and the arm's deflection model, and name the first bad row of a failed check.
"""

from __future__ import annotations

import inspect
import reprlib
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..core import (
    LINEARIZATION_WARN_ANGLE,
    Payload,
    Wrench,
    batch_payloads,
    bind_wrenches,
    program,
    warn_linearization,
)
from ..exceptions import InvalidOptionError, NonFiniteError, ShapeError
from ..memory import array_bytes, check_memory
from ..urdf import ROW_ORDER
from ..validation import (
    DEFAULT_CHUNK,
    Workers,
    as_array,
    check_chunk_size,
    check_workers,
    chunk_bounds,
    not_real,
    real_array,
)

if TYPE_CHECKING:
    from collections.abc import Callable, Iterator, Sequence

    from ..core import ArmModel, DeflectionProvider

__all__ = [
    "CHUNK_ROW_BYTES",
    "batch_count",
    "check_batch",
    "check_batch_memory",
    "check_payload_batch",
    "deflection_batch",
    "forward_kinematics_batch",
    "joint_deflection_batch",
    "model_batch",
    "model_deflections",
    "model_joint_deflections",
    "takes_workers",
    "tip_position_batch",
]


# ---------------------------------------------------------------------- input checks
def _as_float(value: object, name: str, expected: str) -> NDArray[np.float64]:
    arr = real_array(value)  # real numbers only: no complex values, bools or strings
    if arr is None:
        raise not_real(value, name, expected, reprlib.repr(value))
    return arr


def _shape_text(shape: tuple[int, ...]) -> str:
    return "(" + ", ".join(["N", *map(str, shape)]) + ")"


#: Working memory of a batch per configuration of a chunk [bytes]: the chain program's
#: intermediates (measured here: 0.3 to 0.8 KiB per configuration), rounded up.
CHUNK_ROW_BYTES = 1024


def batch_count(thetas: ArrayLike) -> int:
    """N of a batch of joint angles (N, n) before it is converted; 0 for another shape."""
    shape = np.shape(thetas)
    return int(shape[0]) if len(shape) == 2 else 0


def check_batch_memory(
    count: int,
    chunk: int,
    row_floats: int,
    what: str,
    advice: str = "split the configurations over several calls",
) -> float:
    """Refuse a batch whose arrays would exceed the memory budget, before allocating them.

    The estimate: ``row_floats`` float64 per configuration for the whole batch (its output
    and the arrays kept beside it), and :data:`CHUNK_ROW_BYTES` per configuration of one
    chunk (the work of one chunk at a time).

    Args:
        count: N, the configurations.
        chunk: Configurations per chunk.
        row_floats: Floats per configuration allocated for the whole batch.
        what: The call, for the message.
        advice: The option that reduces the need.

    Returns:
        The estimate [bytes].

    Raises:
        MemoryBudgetError: Above the budget (:func:`semiflex_pin.memory.check_memory`).
    """
    estimate = array_bytes((count, row_floats)) + CHUNK_ROW_BYTES * min(chunk, count)
    check_memory(estimate, f"{what} of {count} configurations", advice)
    return estimate


def _check_finite(arr: NDArray[np.float64], name: str, offset: int = 0) -> None:
    """Raise NonFiniteError naming the first row (configuration) with a NaN or inf."""
    flat = arr.reshape(arr.shape[0], -1)
    if np.isfinite(flat).all():
        return
    row = int(np.argmax(~np.isfinite(flat).all(axis=1)))
    bad = flat[row][~np.isfinite(flat[row])][0]
    raise NonFiniteError(
        f"{name} must be finite, got {bad} in row {row + offset}: {arr[row].tolist()}"
    )


def check_batch(
    arm: ArmModel, thetas: ArrayLike, deflections: ArrayLike | None
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Shapes of a batch of joint angles and deflections, or a clear error.

    Finiteness is not checked here: the batch functions check it chunk by chunk, as they
    evaluate, and name the first bad row.

    Args:
        arm: The arm.
        thetas: Joint angles, shape (N, n) [rad].
        deflections: Deflection arrays, shape (N, m, k) [m, rad]; None for zero deflection.

    Returns:
        ``thetas`` (N, n) and ``deflections`` (N, m, k) as float arrays (a zero deflection is
        a broadcast view, not a copy).

    Raises:
        ShapeError: A wrong shape, or a different number of configurations in the two.
    """
    n = len(arm.joint_names)
    m, k = arm.deflection_shape
    th_expected = (
        f"{_shape_text((n,))} [rad], one row per configuration ({', '.join(arm.joint_names)})"
    )
    th = _as_float(thetas, "thetas", th_expected)
    if th.ndim != 2 or th.shape[1] != n:
        raise ShapeError(f"thetas must have shape {th_expected}, got shape {th.shape}")
    rows = ", ".join(ROW_ORDER[arm.dofs])
    de_expected = f"{_shape_text((m, k))} (rows ({rows}) [m, rad] for links {arm.flexible_links})"
    if deflections is None:
        de = np.broadcast_to(np.zeros((1, m, k)), (th.shape[0], m, k))
    else:
        de = _as_float(deflections, "deflections", de_expected)
        if de.ndim != 3 or de.shape[1:] != (m, k):
            raise ShapeError(f"deflections must have shape {de_expected}, got shape {de.shape}")
        if de.shape[0] != th.shape[0]:
            raise ShapeError(
                "thetas and deflections must hold the same number of configurations N: "
                f"thetas has shape {th.shape}, deflections has shape {de.shape}"
            )
    return th, de


def check_payload_batch(
    arm: ArmModel, thetas: ArrayLike, payloads: object
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """A batch of joint angles and payloads for the arm's deflection model, or a clear error.

    The payloads go through :func:`semiflex_pin.core.batch_payloads` (the one payload
    check of a batch); the joint angles through :func:`check_batch` (finiteness: chunk by
    chunk, as the batch functions evaluate).

    Args:
        arm: The arm, with a deflection model attached.
        thetas: Joint angles, shape (N, n) [rad].
        payloads: Mass hanging at the tip frame per configuration, shape (N,) [kg], one
            mass for every row, or one :class:`~semiflex_pin.Payload`.

    Returns:
        ``thetas`` (N, n) and the payload masses (N,) as float arrays.

    Raises:
        InvalidOptionError: No deflection model attached.
        ShapeError: A wrong shape, or payloads of another length than thetas.
        NonFiniteError: A NaN or inf in the payloads.
        ParameterError: A negative payload.
    """
    if arm.deflection_model is None:
        raise InvalidOptionError("no deflection model attached: call arm.set_deflection_model(...)")
    th, _ = check_batch(arm, thetas, None)
    return th, batch_payloads(payloads, th.shape[0])[0]


def _check_chunk(pairs: tuple[tuple[NDArray[np.float64], str], ...], offset: int) -> None:
    """NonFiniteError for the earliest row of the chunk that holds a NaN or inf."""
    bad_rows = []
    for arr, _ in pairs:
        flat = arr.reshape(arr.shape[0], -1)
        ok = np.isfinite(flat).all(axis=1)
        bad_rows.append(int(np.argmin(ok)) if not ok.all() else None)
    found = [b for b in bad_rows if b is not None]
    if not found:
        return
    first = min(found)
    arr, name = pairs[bad_rows.index(first)]
    _check_finite(arr[first : first + 1], name, offset + first)


def _finite(*arrays: NDArray[np.float64]) -> bool:
    return all(np.isfinite(a).all() for a in arrays)


class _AngleWatch:
    """Largest deflection angle of a batch, and the first row above the warning limit."""

    def __init__(self, arm: ArmModel) -> None:
        self.cols = list(arm.layout.rotation_columns)
        self.worst = 0.0
        self.first = -1

    def see(self, deflections: NDArray[np.float64], offset: int) -> None:
        if not self.cols or deflections.size == 0:  # no configuration, or no flexible link
            return
        limit = LINEARIZATION_WARN_ANGLE
        largest = max(
            max(-deflections[:, :, c].min(), deflections[:, :, c].max()) for c in self.cols
        )
        if largest <= limit and self.first >= 0:
            return
        self.worst = max(self.worst, float(largest))
        if self.first < 0 and largest > limit:
            angles = np.abs(deflections[:, :, self.cols]).reshape(deflections.shape[0], -1)
            self.first = offset + int(np.argmax(angles.max(axis=1) > limit))

    def warn(self) -> None:
        if self.first >= 0:
            warn_linearization(self.worst, stacklevel=4, first_row=self.first)


def takes_workers(model: DeflectionProvider) -> bool:
    """Whether ``model.batch`` takes a ``workers=`` keyword (or any keyword)."""
    return _takes_keyword(model.batch, "workers")


def _takes_keyword(function: object, name: str) -> bool:
    try:
        params = inspect.signature(function).parameters  # type: ignore[arg-type]
    except (TypeError, ValueError, AttributeError):
        return False
    return name in params or any(p.kind is p.VAR_KEYWORD for p in params.values())


def model_batch(
    model: DeflectionProvider,
    thetas: NDArray[np.float64],
    payloads: object,
    workers: Workers,
    loads: Sequence[Wrench] = (),
) -> object:
    """``model.batch(thetas, payloads)``, with ``workers=`` and ``loads=`` where they go.

    Args:
        model: A deflection model.
        thetas: Joint angles, shape (N, n) [rad].
        payloads: Payloads, shape (N,) [kg], or one Payload for every row.
        workers: Checked (:func:`semiflex_pin.validation.check_workers`); None: not passed,
            nor 1 to a model whose batch takes only thetas and payloads.
        loads: External wrenches (rows of the chunk); passed only when not empty.

    Returns:
        What the model's batch returns (unchecked).

    Raises:
        InvalidOptionError: ``workers`` > 1 for a model whose batch takes no ``workers``,
            or loads for a model whose batch takes none.
    """
    batch: Callable[..., object] = model.batch
    options: dict[str, object] = {}
    if loads:
        if not _takes_keyword(batch, "loads"):
            raise InvalidOptionError(
                f"the batch of deflection model {model!r} takes no external loads (no loads "
                "argument); use one that does, e.g. sf.BeamModel"
            )
        options["loads"] = loads
    if workers is not None and takes_workers(model):
        options["workers"] = workers
    elif workers is not None and workers != 1:
        raise InvalidOptionError(
            f"workers={workers!r}: the batch of deflection model {model!r} takes no workers "
            "(batch(thetas, payloads)); pass workers=None or 1"
        )
    return batch(thetas, payloads, **options)


def model_deflections(
    arm: ArmModel,
    thetas: NDArray[np.float64],
    payloads: object,
    offset: int = 0,
    workers: Workers = None,
    loads: Sequence[Wrench] = (),
) -> NDArray[np.float64]:
    """The arm's deflection model on one chunk of checked inputs, its output checked.

    Args:
        arm: The arm, with a deflection model attached.
        thetas: Joint angles, shape (C, n), finite [rad] (see :func:`check_payload_batch`).
        payloads: Payloads, shape (C,), finite, >= 0 [kg], or one Payload.
        offset: Row of the chunk's first configuration in its batch (for the messages).
        workers: Checked ``workers`` for ``model.batch`` (see :func:`model_batch`).
        loads: External wrenches of the chunk (rows per configuration: the chunk's rows).

    Returns:
        The (C, m, k) deflection arrays [m, rad] from ``arm.deflection_model.batch``.

    Raises:
        InvalidOptionError: No deflection model attached, or ``workers`` > 1 for a model
            whose batch takes no ``workers``.
        ShapeError: A model output of the wrong shape.
        NonFiniteError: A NaN or inf in the model output (the message names its row).
    """
    model = arm.deflection_model
    if model is None:
        raise InvalidOptionError("no deflection model attached: call arm.set_deflection_model(...)")
    eps = np.asarray(model_batch(model, thetas, payloads, workers, loads), dtype=float)
    shape = (thetas.shape[0], *arm.deflection_shape)
    if eps.shape != shape:
        raise ShapeError(
            f"output of deflection model {model!r} must have shape {_shape_text(shape[1:])}, "
            f"got shape {eps.shape}"
        )
    if not np.isfinite(eps).all():
        _check_finite(eps, f"output of deflection model {model!r}", offset)
    return eps


def model_joint_deflections(
    arm: ArmModel,
    thetas: NDArray[np.float64],
    payloads: object,
    workers: Workers = None,
    loads: Sequence[Wrench] = (),
) -> NDArray[np.float64] | None:
    """The joint deflections Δθ (C, n) of the arm's model on one checked chunk, or None.

    None when the model has no compliant joint (``joint_stiffness`` None or missing).

    Args:
        arm: The arm, with a deflection model attached.
        thetas: Joint angles, shape (C, n), finite [rad].
        payloads: Payloads (C,) [kg], or one Payload.
        workers: Checked ``workers``, passed on.
        loads: External wrenches of the chunk.

    Raises:
        ShapeError: An output of the wrong shape.
        NonFiniteError: A NaN or inf in it.
    """
    model = arm.deflection_model
    if getattr(model, "joint_stiffness", None) is None:
        return None
    joint: Callable[..., object] = model.joint_deflection_batch  # type: ignore[union-attr]
    out = joint(thetas, payloads, workers=workers, loads=loads)
    n = len(arm.joint_names)
    return as_array(
        out,
        (thetas.shape[0], n),
        f"joint deflections of deflection model {model!r}",
        f" [rad, m], one row per configuration of joints {arm.joint_names}",
    )


def _chunk_loads(bound: Sequence[object], start: int, stop: int, count: int) -> tuple[Wrench, ...]:
    """The wrenches of rows start:stop of a batch of ``count`` (constant ones as they are)."""
    out = []
    for b in bound:
        w = b.wrench  # type: ignore[attr-defined]
        if w.count is None or (start == 0 and stop == count):
            out.append(w)
        else:
            out.append(Wrench(w.frame, w.force[start:stop], w.torque[start:stop], w.expressed))
    return tuple(out)


def _deflection_chunks(
    arm: ArmModel,
    thetas: ArrayLike,
    payloads: object,
    chunk_size: int,
    workers: Workers,
    loads: Sequence[Wrench] = (),
    joints: bool = False,
) -> tuple[
    int,
    int,
    Iterator[tuple[int, int, NDArray[np.float64], NDArray[np.float64], NDArray[np.float64] | None]],
]:
    """The checked batch, chunk by chunk through the arm's deflection model.

    The arguments are checked here (the chunk's joint angles as its turn comes).

    Args:
        arm: The arm, with a deflection model attached.
        thetas: Joint angles (N, n) [rad].
        payloads: Payloads, as :func:`deflection_batch` takes them.
        chunk_size: Configurations per chunk.
        workers: Passed to the model's batch.
        loads: External wrenches.
        joints: Also the joint deflections of each chunk (None where the model has no
            compliant joint).

    Returns:
        N, the checked chunk size, and an iterator of (start, stop, θ (C, n), ε (C, m, k),
        Δθ (C, n) or None) per chunk.
    """
    chunk = check_chunk_size(chunk_size)
    workers = check_workers(workers)
    th, masses = check_payload_batch(arm, thetas, payloads)
    count = th.shape[0]
    body = payloads if isinstance(payloads, Payload) and not payloads.is_point else None
    bound = bind_wrenches(arm, loads, count) if loads else ()

    def chunks() -> Iterator[
        tuple[int, int, NDArray[np.float64], NDArray[np.float64], NDArray[np.float64] | None]
    ]:
        for start, stop in chunk_bounds(count, chunk):
            tc = th[start:stop]
            if not _finite(tc):
                _check_chunk(((tc, "thetas"),), start)
            pc = body if body is not None else masses[start:stop]
            lc = _chunk_loads(bound, start, stop, count)
            eps = model_deflections(arm, tc, pc, start, workers, lc)
            dth = model_joint_deflections(arm, tc, pc, workers, lc) if joints else None
            yield start, stop, tc, eps, dth

    return count, chunk, chunks()


# ---------------------------------------------------------------------- public functions
def forward_kinematics_batch(
    arm: ArmModel,
    thetas: ArrayLike,
    deflections: ArrayLike | None = None,
    linearized: bool = False,
    frame: str | None = None,
    chunk_size: int = DEFAULT_CHUNK,
    joint_deflections: ArrayLike | None = None,
) -> NDArray[np.float64]:
    """Poses of a frame in O0 for N configurations at once, exact or first-order.

    Equal to :meth:`~semiflex_pin.core.ArmModel.forward_kinematics` of each row (to 1e-15 of
    the largest entry of each pose); no Python loop over N: the chain is evaluated on whole
    chunks of configurations with numpy.

    Args:
        arm: The arm.
        thetas: Joint angles, shape (N, n) [rad].
        deflections: Deflection arrays, shape (N, m, k) [m, rad]; None for no deflection.
        linearized: Use the first-order deflection block (eq 19).
        frame: Frame name; None for the tip frame.
        chunk_size: Configurations evaluated at once (bounds the working memory).
        joint_deflections: Deflections Δθ of the compliant joints, shape (N, n) [rad, m]
            (:func:`joint_deflection_batch`): the joints sit at θ + Δθ. None: rigid joints.

    Returns:
        The (N, 4, 4) homogeneous matrices.

    Raises:
        ShapeError: A wrong shape, or thetas and deflections of different N.
        NonFiniteError: A NaN or inf (the message names the first bad row).
        UnknownNameError: An unknown frame name.
        InvalidOptionError: A chunk size below 1.
    """
    chunk = check_chunk_size(chunk_size)
    check_batch_memory(batch_count(thetas), chunk, 16, "forward_kinematics_batch")
    th, de = check_batch(arm, thetas, deflections)
    if joint_deflections is not None:
        th = th + _check_joint_rows(arm, joint_deflections, th.shape[0])
    prog = program(arm, frame, linearized)
    count = th.shape[0]
    out = np.empty((count, 4, 4))
    work = prog.work(min(chunk, max(count, 1)))
    watch = _AngleWatch(arm)
    for start, stop in chunk_bounds(count, chunk):
        tc, dc = th[start:stop], de[start:stop]
        if not _finite(tc, dc):
            _check_chunk(((tc, "thetas"), (dc, "deflections")), start)
        if linearized and deflections is not None:
            watch.see(dc, start)
        prog.poses(tc, dc, out[start:stop], work)
    watch.warn()
    return out


def _check_joint_rows(
    arm: ArmModel, joint_deflections: ArrayLike, count: int
) -> NDArray[np.float64]:
    """Joint deflections (N, n) of a batch of N, shape-checked (finiteness: by the chunks)."""
    n = len(arm.joint_names)
    names = ", ".join(arm.joint_names)
    expected = f"{_shape_text((n,))} [rad, m], one row per configuration ({names})"
    arr = _as_float(joint_deflections, "joint_deflections", expected)
    if arr.shape != (count, n):
        raise ShapeError(f"joint_deflections must have shape {expected}, got shape {arr.shape}")
    return arr


def deflection_batch(
    arm: ArmModel,
    thetas: ArrayLike,
    payloads: object,
    chunk_size: int = DEFAULT_CHUNK,
    workers: Workers = None,
    loads: Sequence[Wrench] = (),
) -> NDArray[np.float64]:
    """Deflections of N configurations from the arm's deflection model, chunk by chunk.

    Args:
        arm: The arm, with a deflection model attached.
        thetas: Joint angles, shape (N, n) [rad].
        payloads: Mass hanging at the tip frame per configuration, shape (N,) [kg], one
            mass for every row, or one :class:`~semiflex_pin.Payload` for every row.
        chunk_size: Configurations passed to ``arm.deflection_model.batch`` at once.
        workers: Passed to ``arm.deflection_model.batch(..., workers=)`` of each chunk:
            a number of processes, or any :class:`concurrent.futures.Executor` (e.g. a
            dask.distributed client's ``get_executor()``), for the nonlinear
            :class:`~semiflex_pin.deflection.BeamModel` (equal to ``workers=1`` bit for
            bit; the shares go as data, the solver once per worker process); the
            linear one and :class:`~semiflex_pin.paper.measured.MeasuredDeflection`
            ignore it, the generic loop (e.g. :class:`~semiflex_pin.deflection.\
CallableDeflection`) refuses more than 1 or an executor. None: not passed.
        loads: External wrenches (:class:`~semiflex_pin.Wrench`); one with (N, 3) force
            or torque rows gives one wrench per configuration.

    Returns:
        The (N, m, k) deflection arrays [m, rad].

    Raises:
        InvalidOptionError: No deflection model attached, a chunk size below 1, or loads
            the model cannot take.
        ShapeError: A wrong shape, or payloads of another length than thetas.
        NonFiniteError: A NaN or inf in the inputs or the model output (first bad row).
        ParameterError: A negative payload (the message names the first one), or
            ``workers`` not None or an integer >= 1.
        UnknownNameError: A wrench at a frame the arm does not have.
    """
    m, k = arm.deflection_shape
    check_batch_memory(  # before the inputs are converted: + the payload masses
        batch_count(thetas), check_chunk_size(chunk_size), m * k + 1, "deflection_batch"
    )
    count, _, chunks = _deflection_chunks(arm, thetas, payloads, chunk_size, workers, loads)
    fresh = getattr(arm.deflection_model, "batch_returns_new", False)
    out = None
    for start, stop, _, eps, _ in chunks:
        if fresh and stop - start == count:
            return eps  # one chunk, a new array: no copy (and no second N·m·k allocation)
        if out is None:
            out = np.empty((count, m, k))
        out[start:stop] = eps
    return np.empty((0, m, k)) if out is None else out


def joint_deflection_batch(
    arm: ArmModel,
    thetas: ArrayLike,
    payloads: object,
    chunk_size: int = DEFAULT_CHUNK,
    workers: Workers = None,
    loads: Sequence[Wrench] = (),
) -> NDArray[np.float64]:
    """Joint deflections Δθ of N configurations from the arm's deflection model.

    Zeros for a model without compliant joints; arguments and errors as
    :func:`deflection_batch`.

    Returns:
        The (N, n) joint deflections [rad, m], in ``arm.joint_names`` order.
    """
    chunk = check_chunk_size(chunk_size)
    workers = check_workers(workers)
    n = len(arm.joint_names)
    check_batch_memory(batch_count(thetas), chunk, n + 1, "joint_deflection_batch")
    th, masses = check_payload_batch(arm, thetas, payloads)
    count = th.shape[0]
    out = np.zeros((count, n))
    model = arm.deflection_model
    body = payloads if isinstance(payloads, Payload) and not payloads.is_point else None
    bound = bind_wrenches(arm, loads, count) if loads else ()
    if getattr(model, "joint_stiffness", None) is None:
        return out
    for start, stop in chunk_bounds(count, chunk):
        tc = th[start:stop]
        if not _finite(tc):
            _check_chunk(((tc, "thetas"),), start)
        pc = body if body is not None else masses[start:stop]
        dth = model_joint_deflections(arm, tc, pc, workers, _chunk_loads(bound, start, stop, count))
        assert dth is not None
        out[start:stop] = dth
    return out


def tip_position_batch(
    arm: ArmModel,
    thetas: ArrayLike,
    payloads: object,
    linearized: bool = False,
    chunk_size: int = DEFAULT_CHUNK,
    workers: Workers = None,
    loads: Sequence[Wrench] = (),
) -> NDArray[np.float64]:
    """Tip positions in O0 of N configurations, deflected by the arm's deflection model.

    Each chunk goes through ``arm.deflection_model.batch`` (and its
    ``joint_deflection_batch`` when it has compliant joints: the joints then sit at
    θ + Δθ) and then the compiled chain (positions only); equal to
    :meth:`~semiflex_pin.core.ArmModel.tip_position` of each row.

    Args:
        arm: The arm, with a deflection model attached.
        thetas: Joint angles, shape (N, n) [rad].
        payloads: Mass hanging at the tip frame per configuration, shape (N,) [kg], one
            mass for every row, or one Payload.
        linearized: Use the first-order deflection block (eq 19), as eq (57, 58).
        chunk_size: Configurations evaluated at once.
        workers: Passed to the deflection model's batch, as in :func:`deflection_batch`.
        loads: External wrenches, as in :func:`deflection_batch`.

    Returns:
        The (N, 3) tip positions [m].

    Raises:
        InvalidOptionError: No deflection model attached, or a chunk size below 1.
        ShapeError, NonFiniteError, ParameterError: As :func:`deflection_batch` (the same
            checks of the same inputs).
        UnsupportedJointError: A joint on the chain that is neither revolute nor prismatic.
    """
    check_batch_memory(  # before the inputs are converted: + the payload masses
        batch_count(thetas), check_chunk_size(chunk_size), 3 + 1, "tip_position_batch"
    )
    count, chunk, chunks = _deflection_chunks(
        arm, thetas, payloads, chunk_size, workers, loads, joints=True
    )
    prog = program(arm, None, linearized)
    out = np.empty((count, 3))
    watch = _AngleWatch(arm)
    work = prog.work(min(chunk, max(count, 1)))
    for start, stop, tc, eps, dth in chunks:
        if linearized:
            watch.see(eps, start)
        prog.positions(tc if dth is None else tc + dth, eps, out[start:stop], work)
    watch.warn()
    return out
