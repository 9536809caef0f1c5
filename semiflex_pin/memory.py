"""The memory budget: what a call will allocate, estimated and checked before it allocates.

Some calls allocate memory that grows fast with their arguments: every ``pinocchio.Data``
costs about 33 B·nv³ (:data:`DATA_BYTES_PER_NV3`; pin 4.1 allocates four nv×nv×nv tensors
in each, so ``segments=100`` on the reference arm, nv = 602, would need 7 GB). An arm
makes one per thread, on first use, only while it is within
:data:`~semiflex_pin.core.pinocchio_data.DATA_LIMIT` (128 MiB; a larger arm runs without
one, its memory O(nv²): a 40-link spatial chain, nv = 280, 15 MB instead of 720 MB a
Data), and ``arm.data`` of a larger one is checked here before it is made; a segmented
model gets one only up to :data:`PINOCCHIO_DATA_LIMIT` and the project's own engine beyond
(:mod:`semiflex_pin.core.engine`, about :data:`WORLD_BYTES_PER_NV2` · nv²:
:func:`engine_bytes`); a simulation keeps every step (a 1e5 s run of the reference arm:
25 GiB), a batch's output grows with its N, and each worker process builds its own model.
Without a check such a call fails after minutes with a bare ``MemoryError``, or makes the
machine swap. So each of them estimates what it will allocate first and calls
:func:`check_memory`, which raises a :class:`~semiflex_pin.exceptions.MemoryBudgetError`
(with the estimate, the budget and the option that reduces it) when the estimate exceeds
the budget. The budget bounds what one call allocates, not what the process holds.

The budget, the first that is set of:

1. ``with memory_budget(value):`` — for the calls in the block (in this thread, or
   asyncio task, only); ``semiflex --memory-budget SIZE`` runs its command in one;
2. :func:`set_memory_budget` ``(value)`` — for the process;
3. the environment variable ``SEMIFLEX_MEMORY_BUDGET`` (:data:`ENVIRONMENT_VARIABLE`),
   read at each check;
4. the default: :data:`DEFAULT_FRACTION` (half) of the machine's memory, its physical
   memory or, in a container, its cgroup limit when that is lower
   (:func:`machine_memory`); :data:`FALLBACK_BUDGET` (4 GiB) where neither is known.

A value is a number of bytes (an int or a float), a string with a unit (``"8GiB"``,
``"512 MB"``, ``"2.5e9"``; see :func:`parse_budget`), or ``"unlimited"`` / ``math.inf``
(no check). It imports only the exceptions.
"""

from __future__ import annotations

import contextlib
import contextvars
import functools
import math
import os
import re
from collections.abc import Iterator
from pathlib import Path

from .exceptions import InvalidOptionError, MemoryBudgetError

__all__ = [
    "DATA_BYTES_PER_NV3",
    "DEFAULT_FRACTION",
    "PINOCCHIO_DATA_LIMIT",
    "WORLD_BYTES_PER_NV2",
    "array_bytes",
    "ENVIRONMENT_VARIABLE",
    "FALLBACK_BUDGET",
    "UNITS",
    "WORKER_PROCESS_BYTES",
    "check_memory",
    "data_bytes",
    "default_memory_budget",
    "engine_bytes",
    "format_bytes",
    "get_memory_budget",
    "machine_memory",
    "memory_budget",
    "parse_budget",
    "set_memory_budget",
    "uses_data",
]

#: The environment variable that sets the budget (see :func:`parse_budget` for its values).
ENVIRONMENT_VARIABLE = "SEMIFLEX_MEMORY_BUDGET"

#: Share of :func:`machine_memory` that the default budget allows one call.
DEFAULT_FRACTION = 0.5

#: The default budget where the machine's memory is unknown [bytes]: 4 GiB.
FALLBACK_BUDGET = 4 * 2**30

#: Bytes per nv³ of one ``pinocchio.Data`` (pin 4.1: four nv×nv×nv float64 tensors,
#: d2tau_dqdq, d2tau_dvdv, d2tau_dqdv, d2tau_dadq, are 32 B·nv³; measured 33 with the rest).
DATA_BYTES_PER_NV3 = 33.0

#: Largest ``pinocchio.Data`` a segmented model's engine gets [bytes]: 64 MiB, nv <= 126
#: (:func:`uses_data`). Up to it Pinocchio's own algorithms run (the fastest for small
#: models); beyond it the project's engine without a Data (:mod:`semiflex_pin.core.engine`).
PINOCCHIO_DATA_LIMIT = 64 * 2**20

#: Bytes per nv² of a segmented model on the engine without a Data, with its statics and
#: modes: the Pinocchio model's O(nv²) index lists and the engine's masks (about 30 B·nv²
#: once built), the (nv, nv) results, Newton tangents and eigenproblem matrices of the
#: calls. Measured on the reference arm, peak resident size of build + equilibrium +
#: ``modes``: 140 B·nv² at nv = 602, 127 at 1202, 112 at 2402 (tests/test_memory.py).
WORLD_BYTES_PER_NV2 = 128.0

#: Memory of one worker process before its work [bytes]: Python with numpy, scipy and
#: pinocchio imported (measured 136 MiB peak RSS here), rounded up.
WORKER_PROCESS_BYTES = 160 * 2**20

#: Units of a budget string, lower case: SI (powers of 1000) and binary (powers of 1024);
#: a single letter (``k``, ``m``, ``g``, ``t``) is binary, as in ``ulimit`` or Docker.
UNITS = {
    "": 1,
    "b": 1,
    "kb": 10**3,
    "mb": 10**6,
    "gb": 10**9,
    "tb": 10**12,
    "k": 2**10,
    "m": 2**20,
    "g": 2**30,
    "t": 2**40,
    "kib": 2**10,
    "mib": 2**20,
    "gib": 2**30,
    "tib": 2**40,
}

_BUDGET_TEXT = re.compile(r"^\s*([0-9.]+(?:e[-+]?[0-9]+)?)\s*([a-z]*)\s*$", re.IGNORECASE)

#: The budget :func:`set_memory_budget` gave, and how it was given (None: not set).
_PROCESS: tuple[float, str] | None = None

#: The budget of the innermost ``with memory_budget(...)`` block, and how it was given.
_BLOCK: contextvars.ContextVar[tuple[float, str] | None] = contextvars.ContextVar(
    "semiflex_memory_budget", default=None
)


# ---------------------------------------------------------------------- the budget
def parse_budget(value: object, what: str = "memory budget") -> float:
    """A budget as bytes: a float > 0, ``math.inf`` for no limit.

    Args:
        value: An int or float of bytes (> 0; ``math.inf``: no limit), or a string: a
            number with an optional unit of :data:`UNITS` (``"8GiB"``, ``"8g"``,
            ``"512 MB"``, ``"2.5e9"``), or ``"unlimited"``.
        what: Where the value comes from, for the message.

    Raises:
        InvalidOptionError: Anything else (a bool, zero, a negative number, NaN, an unknown
            unit).
    """
    number: float | None = None
    if isinstance(value, str):
        text = value.strip().lower()
        if text in ("unlimited", "inf", "none"):
            return math.inf
        match = _BUDGET_TEXT.match(text)
        if match is not None and match.group(2) in UNITS:
            with contextlib.suppress(ValueError):
                number = float(match.group(1)) * UNITS[match.group(2)]
    elif isinstance(value, (int, float)) and not isinstance(value, bool):
        number = float(value)
    if number is None or math.isnan(number) or number <= 0:
        raise InvalidOptionError(
            f"{what} must be a number of bytes > 0, a size such as '8GiB', '512MB' or '2e9', "
            f"or 'unlimited', got {value!r}"
        )
    return number


@functools.cache
def machine_memory() -> int | None:
    """The memory of this machine [bytes]: physical, or the cgroup limit when lower.

    None when neither is known (``os.sysconf`` without ``SC_PHYS_PAGES``, e.g. on
    Windows, and no cgroup). Read once per process (two files and two ``sysconf`` calls,
    about 0.2 ms, were read again by every batch call that checks its memory).
    """
    sizes = []
    with contextlib.suppress(ValueError, OSError, AttributeError):
        sizes.append(os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    for limit in (  # cgroup v2, then v1; "max" or a huge number: no limit
        Path("/sys/fs/cgroup/memory.max"),
        Path("/sys/fs/cgroup/memory/memory.limit_in_bytes"),
    ):
        with contextlib.suppress(ValueError, OSError):
            sizes.append(int(limit.read_text().strip()))
    known = [size for size in sizes if 0 < size < 2**60]
    return min(known) if known else None


def default_memory_budget() -> float:
    """:data:`DEFAULT_FRACTION` of :func:`machine_memory`, or :data:`FALLBACK_BUDGET` [bytes]."""
    total = machine_memory()
    return FALLBACK_BUDGET if total is None else DEFAULT_FRACTION * total


def _budget() -> tuple[float, str]:
    """The budget in force [bytes], and where it comes from (for the messages)."""
    block = _BLOCK.get()
    if block is not None:
        return block
    if _PROCESS is not None:
        return _PROCESS
    text = os.environ.get(ENVIRONMENT_VARIABLE)
    if text is not None and text.strip():
        return parse_budget(text, ENVIRONMENT_VARIABLE), f"{ENVIRONMENT_VARIABLE}={text}"
    total = machine_memory()
    if total is None:
        return float(FALLBACK_BUDGET), "the default where the machine's memory is unknown"
    return DEFAULT_FRACTION * total, f"the default: half of this machine's {format_bytes(total)}"


def get_memory_budget() -> float:
    """The budget in force for a call made here [bytes]; ``math.inf`` when unlimited.

    Raises:
        InvalidOptionError: ``SEMIFLEX_MEMORY_BUDGET`` holds something
            :func:`parse_budget` does not read.
    """
    return _budget()[0]


def set_memory_budget(value: object) -> None:
    """Set the memory budget of one call for the whole process.

    Args:
        value: Bytes or a size (see :func:`parse_budget`), ``"unlimited"``; None goes back
            to ``SEMIFLEX_MEMORY_BUDGET`` or the default.

    Raises:
        InvalidOptionError: A value :func:`parse_budget` does not read.
    """
    global _PROCESS
    _PROCESS = None if value is None else (parse_budget(value), "set_memory_budget")


@contextlib.contextmanager
def memory_budget(value: object, source: str | None = None) -> Iterator[float]:
    """The memory budget of one call, for the calls in a ``with`` block.

    For example::

        with sf.memory_budget("32GiB"):
            sf.simulate(arm, theta, 600.0)

    It applies in this thread (or asyncio task) only, and takes precedence over
    :func:`set_memory_budget` and ``SEMIFLEX_MEMORY_BUDGET``; blocks nest.

    Args:
        value: Bytes or a size (see :func:`parse_budget`), or ``"unlimited"``.
        source: How the value was given, for the messages (default
            ``memory_budget(<value>)``; the CLI's ``--memory-budget``).

    Yields:
        The budget [bytes].

    Raises:
        InvalidOptionError: A value :func:`parse_budget` does not read.
    """
    budget = parse_budget(value, "memory budget" if source is None else source)
    given = f"memory_budget({value!r})" if source is None else f"{source} {value}"
    token = _BLOCK.set((budget, given))
    try:
        yield budget
    finally:
        _BLOCK.reset(token)


# ---------------------------------------------------------------------- estimates, check
def data_bytes(nv: int) -> float:
    """Memory of one ``pinocchio.Data`` of a model with nv velocity coordinates [bytes].

    Pin 4.1's Data, its four nv³ tensors: the seam :mod:`semiflex_pin.core.pinocchio_data`
    decides from it whether an arm's calls use a Data, and checks it before making one.
    """
    return DATA_BYTES_PER_NV3 * float(nv) ** 3


def uses_data(nv: int) -> bool:
    """Whether a model with nv velocity coordinates gets a ``pinocchio.Data``.

    True when its Data (:func:`data_bytes`) is at most :data:`PINOCCHIO_DATA_LIMIT` (read
    at each call).
    """
    return data_bytes(nv) <= PINOCCHIO_DATA_LIMIT


def engine_bytes(nv: int, with_data: bool | None = None) -> float:
    """Memory of a segmented model's engine with nv velocity coordinates [bytes].

    A ``pinocchio.Data`` (:func:`data_bytes`) where :func:`uses_data`, else the engine
    without one, :data:`WORLD_BYTES_PER_NV2` · nv².

    Args:
        nv: Velocity coordinates of the model.
        with_data: The engine has a Data (True) or not (False); None: :func:`uses_data`.
    """
    if uses_data(nv) if with_data is None else with_data:
        return data_bytes(nv)
    return WORLD_BYTES_PER_NV2 * float(nv) ** 2


def array_bytes(*shapes: tuple[int, ...]) -> float:
    """Memory of float64 arrays of these shapes [bytes]."""
    return float(sum(8.0 * math.prod(shape) for shape in shapes))


def format_bytes(size: float) -> str:
    """A size for a message: ``'25.6 GiB'``, ``'512 MiB'``, ``'80 B'``."""
    if not math.isfinite(size):
        return "unlimited"
    for unit, scale in (("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20), ("KiB", 2**10)):
        if size >= scale:
            return f"{size / scale:.3g} {unit}"
    return f"{size:.0f} B"


def check_memory(estimate: float, what: str, advice: str) -> None:
    """Refuse a call whose estimated allocation exceeds the budget, before it allocates.

    Args:
        estimate: What the call will allocate [bytes].
        what: The call and what it allocates, e.g. ``"simulate: 2.1e7 steps of 30
            coordinates"``.
        advice: The option that reduces it, e.g. ``"a shorter duration or a larger dt"``.

    Raises:
        MemoryBudgetError: ``estimate`` above the budget; its ``estimate`` and ``budget``
            attributes hold both [bytes].
        InvalidOptionError: ``SEMIFLEX_MEMORY_BUDGET`` holds something
            :func:`parse_budget` does not read.
    """
    budget, source = _budget()
    if estimate <= budget:
        return
    raise MemoryBudgetError(
        f"{what} needs about {format_bytes(estimate)}, more than the memory budget of "
        f"{format_bytes(budget)} ({source}): {advice}; or raise the budget "
        f"(sf.set_memory_budget, 'with sf.memory_budget(...)', {ENVIRONMENT_VARIABLE}, or "
        "semiflex --memory-budget)",
        estimate=estimate,
        budget=budget,
    )
