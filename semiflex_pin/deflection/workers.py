"""Worker processes for the nonlinear beam model's batches: a kept pool, or any Executor.

:func:`run_parallel` spreads the equilibria of
:meth:`~semiflex_pin.deflection.nonlinear.SegmentedBeams.solve_many` over processes; the
pool stays up for the next call on the same solver and size (:func:`shutdown_workers`).
:func:`run_on_executor` does the same on a user's :class:`concurrent.futures.Executor`
(a process or thread pool, a dask.distributed client's ``get_executor()``): the shares go
as data, the solver once per worker process.
"""

from __future__ import annotations

import contextlib
import hashlib
import math
import multiprocessing
import os
import pickle
import weakref
from collections import OrderedDict
from collections.abc import Iterator
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from typing import TYPE_CHECKING

import numpy as np

from ..core.loads import Payload
from ..memory import WORKER_PROCESS_BYTES, check_memory, engine_bytes
from ..threads import new_lock

if TYPE_CHECKING:
    from .nonlinear import SegmentedBeams, SegmentLoad

__all__ = [
    "CHUNKS_PER_WORKER",
    "EXECUTOR_SHARE",
    "WORKER_ENVIRONMENT",
    "run_on_executor",
    "run_share",
    "run_parallel",
    "shutdown_workers",
    "worker_environment",
    "worker_pool",
]


#: Shares of the configurations per worker process in :func:`run_parallel` (load balance:
#: configurations that need load steps take longer).
CHUNKS_PER_WORKER = 4

#: Configurations per task that :func:`run_on_executor` submits (a nonlinear equilibrium
#: takes about 1 to 10 ms: a task of 0.1 to 3 s, long beside a cluster's cost per task).
EXECUTOR_SHARE = 256

#: Solvers that :func:`run_on_executor` sent to this process, by the SHA-256 of their
#: pickle, the most recent last (at most :data:`_KEPT` of them).
_SOLVERS: OrderedDict[str, SegmentedBeams] = OrderedDict()
_KEPT = 4
#: Held while :data:`_SOLVERS` changes (a thread pool's tasks share this process's).
_SOLVERS_LOCK = new_lock()

#: Environment of the worker processes: one BLAS thread each (OpenBLAS runs large Newton
#: solves on several threads, which is slower than one when the workers fill the cores).
WORKER_ENVIRONMENT = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}


@contextlib.contextmanager
def worker_environment() -> Iterator[None]:
    """:data:`WORKER_ENVIRONMENT` in ``os.environ`` while worker processes start."""
    saved = {name: os.environ.get(name) for name in WORKER_ENVIRONMENT}
    os.environ.update(WORKER_ENVIRONMENT)
    try:
        yield
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


def _context(solver_module: str) -> multiprocessing.context.BaseContext:
    """The start method of the workers: ``forkserver`` where the platform has it, else spawn.

    The forkserver forks cheap children from a clean process (not this one and its
    threads); it preloads ``__main__`` (its default), this module and the solver's.
    """
    if "forkserver" in multiprocessing.get_all_start_methods():
        context = multiprocessing.get_context("forkserver")
        context.set_forkserver_preload(["__main__", __name__, solver_module])
        return context
    return multiprocessing.get_context("spawn")


_WORKER: SegmentedBeams | None = None


def _start_worker(solver: SegmentedBeams) -> None:
    global _WORKER
    _WORKER = solver


def _work(
    kind: str,
    thetas: np.ndarray,
    payloads: np.ndarray | Payload,
    gravity: np.ndarray,
    loads: tuple[SegmentLoad, ...],
) -> np.ndarray:
    if _WORKER is None:  # pragma: no cover - only a worker started by run_parallel calls this
        raise RuntimeError("no solver in this process: _work runs in run_parallel's workers")
    return _WORKER.solve_many(kind, thetas, payloads, gravity, loads)


def run_share(
    token: str,
    blob: bytes | None,
    kind: str,
    thetas: np.ndarray,
    payloads: np.ndarray | Payload,
    gravity: np.ndarray,
    loads: tuple[SegmentLoad, ...],
) -> np.ndarray | None:
    """One share of :func:`run_on_executor`, in whatever process the executor runs it.

    Returns:
        The share's :meth:`SegmentedBeams.solve_many`, or None when this process does not
        hold the solver ``token`` yet and ``blob`` (its pickle) was not sent.
    """
    with _SOLVERS_LOCK:
        solver = _SOLVERS.get(token)
        if solver is None:
            if blob is None:
                return None
            solver = _SOLVERS[token] = pickle.loads(blob)
            while len(_SOLVERS) > _KEPT:
                _SOLVERS.popitem(last=False)
        _SOLVERS.move_to_end(token)
    return solver.solve_many(kind, thetas, payloads, gravity, loads)


def run_on_executor(
    solver: SegmentedBeams,
    kind: str,
    thetas: np.ndarray,
    payloads: np.ndarray | Payload,
    gravity: np.ndarray,
    executor: Executor,
    loads: tuple[SegmentLoad, ...] = (),
) -> np.ndarray:
    """:meth:`SegmentedBeams.solve_many` with the configurations split over an Executor.

    The configurations go in consecutive shares of :data:`EXECUTOR_SHARE`, each submitted
    as data (its joint angles, payloads and wrench rows) with the SHA-256 of the solver's
    pickle (its model and arrays, not the arm), made once per call. A share that lands on
    a process that does not hold that solver yet comes back empty; the shares that did are
    submitted again, 2, then 4, 8, ... of them with the pickle, which the process that
    runs them keeps (its last few solvers): the solver travels a few times per worker
    process, not once per share or configuration, and not at all to the processes that
    hold it from an earlier call. Every equilibrium
    is solved from z = 0 as in this process: the output equals ``workers=1`` bit for bit
    (with one BLAS thread per worker, as dask's workers and :func:`run_parallel` have).

    Args:
        solver: The segmented model.
        kind: As :meth:`SegmentedBeams.solve_many`.
        thetas: Checked joint angles, shape (N, n) [rad].
        payloads: Checked payloads, shape (N,) [kg], or one Payload for all.
        gravity: Gravity in the world frame, (3,) [m/s²].
        executor: Any :class:`concurrent.futures.Executor` whose workers can import this
            package (e.g. ``dask.distributed.Client(...).get_executor()``); it is not shut
            down.
        loads: Bound wrenches (their rows per configuration split with the shares).

    Returns:
        As :meth:`SegmentedBeams.solve_many`, in the order of ``thetas``.

    Raises:
        ConvergenceError: As :meth:`SegmentedBeams.solve_many`, for the first share in
            order that fails.
    """
    with solver.lock:  # its payload body changes while a call on it runs
        solver.set_payload(0.0)  # the same pickle, whatever the last call left there
        blob = pickle.dumps(solver, protocol=pickle.HIGHEST_PROTOCOL)
    token = hashlib.sha256(blob).hexdigest()
    count = len(thetas)
    shares = np.array_split(np.arange(count), max(1, math.ceil(count / EXECUTOR_SHARE)))

    def submit(share: np.ndarray, sent: bytes | None) -> Future[np.ndarray | None]:
        return executor.submit(
            run_share,
            token,
            sent,
            kind,
            thetas[share],
            payloads if isinstance(payloads, Payload) else payloads[share],
            gravity,
            tuple(load.take(share) for load in loads),
        )

    results: list[np.ndarray | BaseException | None] = [None] * len(shares)
    pending = list(range(len(shares)))
    carriers = 0  # shares of this round sent with the pickle: 0, then 2, 4, 8, ...
    while pending:
        futures = [submit(shares[i], blob if j < carriers else None) for j, i in enumerate(pending)]
        missed = []
        for i, future in zip(pending, futures):
            try:
                results[i] = future.result()
            except Exception as err:  # raised below, the first in order
                results[i] = err
            if results[i] is None:  # that process does not hold the solver yet
                missed.append(i)
        pending = missed
        carriers = min(len(pending), max(2, 2 * carriers))
    for result in results:
        if isinstance(result, BaseException):
            raise result
    return np.concatenate(results)  # type: ignore[arg-type]


def run_parallel(
    solver: SegmentedBeams,
    kind: str,
    thetas: np.ndarray,
    payloads: np.ndarray | Payload,
    gravity: np.ndarray,
    workers: int,
    loads: tuple[SegmentLoad, ...] = (),
) -> np.ndarray:
    """:meth:`SegmentedBeams.solve_many` with the configurations split over processes.

    A ``concurrent.futures.ProcessPoolExecutor`` of ``workers`` processes (fewer when there
    are fewer configurations), started from Python's ``forkserver`` (``spawn`` where there
    is none) with :data:`WORKER_ENVIRONMENT`, so each uses one BLAS thread. Each worker
    receives a pickled copy of the solver (its model and arrays, not the arm) once, then
    :data:`CHUNKS_PER_WORKER` consecutive shares of the configurations per worker, solved
    in order; the results are put back in order. The pool stays up for the next call on
    the same solver with the same ``workers`` (:func:`shutdown_workers` stops it; the
    solver's model is the one captured at its construction, as for every call). Every
    equilibrium is solved from z = 0 exactly as in this process, so the output equals
    ``workers=1`` bit for bit (as long as BLAS rounds alike with one thread and with
    several, i.e. for models below the size where OpenBLAS uses threads, about nv = 130).
    An error in a worker (e.g. a :class:`ConvergenceError`) is raised here, the one of the
    first failing configuration in order. Starting the pool costs about 0.1 s once the
    forkserver runs (the first call of a session starts it: about 1 s), once per solver
    and size; a forkserver started earlier by other code keeps its own environment.

    Args:
        solver: The segmented model.
        kind: ``"rows"``, ``"joints"``, ``"jacobian"`` or ``"joint_jacobian"`` (see
            :meth:`SegmentedBeams.solve_many`).
        thetas: Checked joint angles, shape (N, n) [rad].
        payloads: Checked payloads, shape (N,) [kg], or one Payload for all.
        gravity: Gravity in the world frame, (3,) [m/s²].
        workers: Number of processes, >= 1.
        loads: Bound wrenches (their rows per configuration split with the shares).

    Returns:
        As :meth:`SegmentedBeams.solve_many`.
    """
    workers = min(int(workers), len(thetas))
    nv = solver.model.nv
    with_data = solver.engine.kind == "pinocchio"  # each worker unpickles the same engine
    has = "its pinocchio Data" if with_data else "its engine"
    check_memory(
        workers * (WORKER_PROCESS_BYTES + engine_bytes(nv, with_data)),
        f"workers={workers}: {workers} worker processes, each with its own copy of the "
        f"segmented model (nv = {nv}) and {has}",
        "fewer workers, or fewer segments",
    )
    shares = np.array_split(np.arange(len(thetas)), min(len(thetas), CHUNKS_PER_WORKER * workers))
    with _POOL_LOCK:  # one batch at a time on the kept pool (threads may call at once)
        pool = _pool(solver, workers)
        try:
            with worker_environment():  # a new pool's processes start at the first submits
                futures = [
                    pool.submit(
                        _work,
                        kind,
                        thetas[share],
                        payloads if isinstance(payloads, Payload) else payloads[share],
                        gravity,
                        tuple(load.take(share) for load in loads),
                    )
                    for share in shares
                ]
            return np.concatenate([future.result() for future in futures])
        except BrokenProcessPool:
            shutdown_workers()  # the next call starts a new pool
            raise


#: The pool of the last :func:`run_parallel` call, the solver it serves (weakly) and its size.
_POOL: tuple[ProcessPoolExecutor, weakref.ref[SegmentedBeams], int] | None = None
#: Held while the kept pool is used, started or stopped.
_POOL_LOCK = new_lock()


def _pool(solver: SegmentedBeams, workers: int) -> ProcessPoolExecutor:
    """The worker pool for ``solver``: the last one when it serves the same solver and size.

    Keeping it saves starting processes and pickling the solver at every call (about 0.1 s
    of a 1 s batch here); a call for another solver or size shuts it down first.
    """
    global _POOL
    if _POOL is not None:
        pool, served, size = _POOL
        if served() is solver and size == workers:
            return pool
        shutdown_workers()
    pool = ProcessPoolExecutor(
        workers,
        mp_context=_context(type(solver).__module__),
        initializer=_start_worker,
        initargs=(solver,),
    )
    _POOL = (pool, weakref.ref(solver), workers)
    return pool


def worker_pool() -> ProcessPoolExecutor | None:
    """The pool :func:`run_parallel` keeps for its next call, or None when none runs."""
    return None if _POOL is None else _POOL[0]


def shutdown_workers() -> None:
    """Stop the worker processes that :func:`run_parallel` keeps between calls (if any).

    They also stop when the interpreter exits; call this to free them earlier.
    """
    global _POOL
    with _POOL_LOCK:
        if _POOL is not None:
            _POOL[0].shutdown(wait=True)
            _POOL = None
