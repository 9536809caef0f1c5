"""How many configurations a batch evaluation processes at once: one constant, one check.

The batch kinematics (:mod:`semiflex_pin.kinematics.batch`, :mod:`semiflex_pin.workspace`) and the
vectorised deflection models work through long batches in chunks, so that the work arrays
of one chunk stay in the cache and the memory a batch needs beyond its inputs and output
is bounded. This module sits below both (it imports only the exceptions).
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from .exceptions import InvalidOptionError

__all__ = ["DEFAULT_CHUNK", "check_chunk_size", "chunk_bounds"]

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
