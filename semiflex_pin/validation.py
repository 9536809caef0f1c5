"""Input validation shared by every layer: arrays, numbers, payloads, chunk sizes.

The one home of the checks that the layers above share: :func:`as_array` (shape and
finiteness of an array argument), :func:`positive`, :func:`non_negative`, the payload checks
:func:`check_payload` and :func:`check_payloads`, and the chunking of long batches
(:data:`DEFAULT_CHUNK`, :func:`check_chunk_size`, :func:`chunk_bounds`): the batch
kinematics and the vectorised deflection models work through long batches in chunks, so
that the work arrays of one chunk stay in the cache and the memory a batch needs beyond its
inputs and output is bounded. It imports only the exceptions.
"""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Callable, Iterator
from concurrent.futures import Executor
from typing import TypeAlias, TypeGuard

import numpy as np
from numpy.typing import NDArray

from .exceptions import InvalidOptionError, NonFiniteError, ParameterError, ShapeError

__all__ = [
    "DEFAULT_CHUNK",
    "Workers",
    "as_array",
    "check_chunk_size",
    "check_payload",
    "check_payloads",
    "check_workers",
    "chunk_bounds",
    "is_numeric",
    "non_negative",
    "not_real",
    "outside_stacklevel",
    "positive",
    "real_array",
    "real_number",
]

#: This package's folder, with a trailing separator (warnings point past it).
PACKAGE_DIR = os.path.dirname(os.path.abspath(__file__)) + os.sep


# ---------------------------------------------------------------------- arrays and numbers
#: Kinds of numpy dtype that hold real numbers (signed and unsigned integers, floats).
_REAL_KINDS = "iuf"

#: Types that numpy reads as numbers but that are not real numbers of a quantity.
_NOT_REAL = (str, bytes, bool, np.bool_, complex, np.complexfloating)

_NDARRAY, _FLOAT64 = np.ndarray, np.dtype(np.float64)

#: Largest float64 array :func:`as_array` checks on Python floats (its finite sum); larger
#: ones by numpy's ``isfinite``.
_SMALL = 64


def real_array(value: object) -> NDArray[np.float64] | None:
    """``value`` as a float64 array when it holds real numbers only, else None.

    Refused (None): what numpy cannot turn into numbers, and what it would turn into numbers
    by a guess: complex values (numpy drops the imaginary part with only a warning), bools
    (``True`` is not 1.0 m), strings (``'0.05'`` is text, not a number).

    Args:
        value: Anything array-like: a number, nested sequences, an array.

    Returns:
        The float64 array (``value`` itself when it is one), or None.
    """
    if isinstance(value, _NOT_REAL):
        return None
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError):
        return None
    kind = raw.dtype.kind
    if kind not in _REAL_KINDS:
        if kind != "O":  # bool, complex, str, bytes, datetime, void: no real numbers
            return None
        if not all(  # an object array: its entries one by one (Fraction, Decimal convert)
            hasattr(x, "__float__") and not isinstance(x, _NOT_REAL) for x in raw.flat
        ):
            return None
    try:
        return raw.astype(np.float64, copy=False)
    except (TypeError, ValueError, OverflowError):
        return None


def is_plain(value: object, shape: tuple[int, ...]) -> TypeGuard[NDArray[np.float64]]:
    """Whether ``value`` is what :func:`as_array` returns unchanged, by a quick test.

    True for a float64 ``numpy.ndarray`` (not a subclass) of ``shape``, of at most
    :data:`_SMALL` entries, whose sum on Python floats is finite (a NaN or an infinity
    spreads to the sum). False may also mean a large or an overflowing array that is
    still valid: the full checks decide then. The one fast path of the input checks.

    Args:
        value: Anything.
        shape: Expected shape.
    """
    if type(value) is not _NDARRAY or value.dtype is not _FLOAT64 or value.shape != shape:
        return False
    if len(shape) == 1:
        return shape[0] <= _SMALL and math.isfinite(sum(value.tolist()))
    return value.size <= _SMALL and math.isfinite(sum(value.ravel().tolist()))


def as_array(
    value: object,
    shape: tuple[int, ...],
    name: str,
    what: str | Callable[[], str] = "",
) -> NDArray[np.float64]:
    """A float array of the given shape with finite entries, or a clear error.

    Args:
        value: Real numbers that numpy can turn into an array (see :func:`real_array`:
            no complex values, bools or strings).
        shape: Expected shape.
        name: Name of the argument, for the message.
        what: Extra words after the shape in the message (units, order), or a function
            of no argument that gives them (called only for a message).

    Returns:
        The value as a float64 array: ``value`` itself when it is one.

    Raises:
        ShapeError: Not real numbers, or not of the expected shape.
        NonFiniteError: A NaN or inf.
    """
    if is_plain(value, shape):
        return value
    if callable(what):
        what = what()
    arr = real_array(value)
    if arr is None:
        raise not_real(value, name, f"{shape}{what}")
    if arr.shape != shape:
        raise ShapeError(f"{name} must have shape {shape}{what}, got shape {arr.shape}")
    if not np.isfinite(arr).all():
        bad = tuple(int(i) for i in np.argwhere(~np.isfinite(arr))[0])
        index = bad[0] if len(bad) == 1 else bad
        raise NonFiniteError(
            f"{name} must be finite, got {arr[bad]} at index {index}: {arr.tolist()}"
        )
    return arr


def not_real(value: object, name: str, expected: str, shown: str | None = None) -> ShapeError:
    """The error for a ``value`` that :func:`real_array` refuses.

    Args:
        value: The value.
        name: Name of the argument.
        expected: Its expected shape and what follows it in the message, e.g. ``"(2,) [rad]"``.
        shown: How the message shows the value (default: its repr).
    """
    shown = repr(value) if shown is None else shown
    if _has_complex(value):
        return ShapeError(
            f"{name} must be real numbers of shape {expected}, got complex values (the "
            f"imaginary part would be lost): {shown}"
        )
    return ShapeError(f"{name} must be a numeric array of shape {expected}, got {shown}")


def _has_complex(value: object) -> bool:
    """Whether ``value`` is or holds a complex number (False when numpy cannot read it)."""
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError):
        return False
    if raw.dtype.kind == "O":
        return any(isinstance(x, (complex, np.complexfloating)) for x in raw.flat)
    return raw.dtype.kind == "c"


def is_numeric(value: object) -> bool:
    """Whether ``value`` holds real numbers only (see :func:`real_array`)."""
    return real_array(value) is not None


def real_number(value: object) -> float | None:
    """``value`` as a float when it is one real number, else None.

    A Python or numpy integer or float, or a 0-d array of one; not a bool, a string, a
    complex number or a sequence (see :func:`real_array`). An integer too large for a
    float is None.
    """
    if type(value) is float:  # the common case, without an array
        return value
    arr = real_array(value)
    if arr is None or arr.ndim != 0:
        return None
    return float(arr)


def positive(value: object, name: str, unit: str) -> float:
    """``value`` as a finite float > 0, or a ParameterError naming it.

    A bool, a string or a complex number is not a number here (see :func:`real_number`).
    """
    number = real_number(value)
    if number is None or not (math.isfinite(number) and number > 0):
        raise ParameterError(f"{name} must be a finite number > 0 [{unit}], got {value!r}")
    return number


def non_negative(value: object, name: str, unit: str) -> float:
    """``value`` as a finite float >= 0, or a ParameterError naming it (as :func:`positive`)."""
    number = real_number(value)
    if number is None or not (math.isfinite(number) and number >= 0):
        raise ParameterError(f"{name} must be a finite number >= 0 [{unit}], got {value!r}")
    return number


def check_payload(payload: object) -> float:
    """A payload mass as a float, or a clear error.

    Args:
        payload: Mass hanging at the tip frame [kg].

    Returns:
        The payload [kg].

    Raises:
        ShapeError: Not a single number.
        NonFiniteError: NaN or inf.
        ParameterError: Negative.
    """
    arr = np.asarray(payload)
    if arr.shape != () or not np.issubdtype(arr.dtype, np.number) or np.iscomplexobj(arr):
        raise ShapeError(f"payload must be a single number [kg], got {payload!r}")
    value = float(arr)
    if not math.isfinite(value):
        raise NonFiniteError(f"payload must be finite [kg], got {value}")
    if value < 0:
        raise ParameterError(f"payload must be >= 0 kg, got {value}")
    return value


def check_payloads(payloads: object, count: int) -> np.ndarray:
    """Payload masses of a batch as a (N,) float array, or a clear error.

    Args:
        payloads: One mass per configuration [kg].
        count: Number of configurations N.

    Returns:
        The payloads, shape (N,) [kg].

    Raises:
        ShapeError: Not of shape (N,).
        NonFiniteError: NaN or inf.
        ParameterError: A negative entry.
    """
    arr = as_array(payloads, (count,), "payloads", " [kg], one per configuration")
    if (arr < 0).any():
        index = int(np.argmax(arr < 0))
        raise ParameterError(f"payloads must be >= 0 kg, got {arr[index]} at index {index}")
    return arr


# ---------------------------------------------------------------------- chunks
#: Configurations evaluated at once by default: the work arrays of one chunk stay in the L2
#: cache (8192 was the fastest of 1k–100k here), and the memory a batch needs beyond its
#: inputs and output is bounded by it.
DEFAULT_CHUNK = 8192


def check_chunk_size(chunk_size: object) -> int:
    """A chunk size as a Python int >= 1, or a clear error.

    Args:
        chunk_size: Configurations evaluated at once.

    Returns:
        The chunk size.

    Raises:
        InvalidOptionError: Not an integer (bools are not), or below 1.
    """
    if (
        isinstance(chunk_size, bool)
        or not isinstance(chunk_size, int | np.integer)
        or chunk_size < 1
    ):
        raise InvalidOptionError(f"chunk_size must be an integer >= 1, got {chunk_size!r}")
    return int(chunk_size)


#: What a ``workers=`` argument takes: None or 1 (this process), a number of worker
#: processes, or any :class:`concurrent.futures.Executor` (e.g. a dask.distributed client's
#: ``get_executor()``) that runs the shares of a batch.
Workers: TypeAlias = int | Executor | None


def check_workers(workers: object) -> int | Executor | None:
    """``workers`` as None, an int >= 1 or an Executor, or a ParameterError naming it.

    Args:
        workers: None (the calling process), the number of processes, or a
            :class:`concurrent.futures.Executor` to run the shares of a batch on.

    Returns:
        None, the number as a Python int, or the executor itself.

    Raises:
        ParameterError: Not None, not an integer >= 1 (bools are not integers here) and
            not an Executor.
    """
    if workers is None or isinstance(workers, Executor):
        return workers
    if (
        isinstance(workers, (bool, np.bool_))
        or not isinstance(workers, (int, np.integer))
        or workers < 1
    ):
        raise ParameterError(
            "workers must be None, an integer >= 1 or a concurrent.futures.Executor, "
            f"got {workers!r}"
        )
    return int(workers)


def chunk_bounds(count: int, chunk_size: int) -> Iterator[tuple[int, int]]:
    """The (start, stop) rows of consecutive chunks of at most ``chunk_size`` of ``count`` rows.

    Args:
        count: Number of rows N, >= 0.
        chunk_size: Rows per chunk, >= 1 (see :func:`check_chunk_size`).

    Yields:
        (start, stop) with ``stop - start <= chunk_size``; nothing when ``count`` is 0.
    """
    for start in range(0, count, chunk_size):
        yield start, min(start + chunk_size, count)


# ---------------------------------------------------------------------- warnings
def outside_stacklevel() -> int:
    """The ``stacklevel`` of the first frame outside this package, for a warning.

    Counted for ``warnings.warn`` called in the function that calls this one.
    """
    frame = sys._getframe(2)  # the caller of the caller: level 2 of warnings.warn there
    level = 2
    while frame.f_back is not None and frame.f_code.co_filename.startswith(PACKAGE_DIR):
        frame = frame.f_back
        level += 1
    return level
