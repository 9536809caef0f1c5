"""Tests of semiflex_pin.deflection.workers: nonlinear batches over worker processes."""

from __future__ import annotations

import contextlib
import math
import multiprocessing
import os
from concurrent.futures import Executor, ProcessPoolExecutor, ThreadPoolExecutor

import numpy as np
import pytest
from helpers import EI, RIG, UR5_SECTIONS, G, L, cantilever, raises_exactly, ur5_arm

import semiflex_pin as sf
from semiflex_pin.deflection import workers as pool_module
from semiflex_pin.deflection.workers import worker_environment


@pytest.mark.parametrize("case", ["reference", "ur5"])
def test_workers_give_the_same_bits_as_one_process(case, monkeypatch):
    if case == "reference":
        arm = sf.load_reference_arm()
        beam = RIG.beam_model(arm, nonlinear=True, segments=4)
        thetas = np.random.default_rng(5).uniform(-3, 3, (7, 2))
    else:
        arm = ur5_arm()
        beam = sf.NonlinearBeamModel(arm, UR5_SECTIONS, sf.Material.aluminium(), segments=2)
        thetas = np.random.default_rng(5).uniform(-3, 3, (5, 6))
    payloads = np.linspace(0.0, 3.0, len(thetas))
    monkeypatch.setenv("OPENBLAS_NUM_THREADS", "3")
    one = beam.batch(thetas, payloads)
    two = beam.batch(thetas, payloads, workers=2)
    assert np.array_equal(two, one)
    assert np.array_equal(beam.batch(thetas, payloads, workers=1), one)
    assert np.array_equal(
        beam.batch_jacobian(thetas, payloads, workers=2), beam.batch_jacobian(thetas, payloads)
    )
    assert np.array_equal(beam.segmented.batch(thetas, payloads, workers=3), one)
    assert os.environ["OPENBLAS_NUM_THREADS"] == "3"  # the caller's environment is kept
    # more workers than configurations, and a single configuration
    assert np.array_equal(beam.batch(thetas[:1], payloads[:1], workers=4), one[:1])


def test_the_worker_pool_serves_the_next_call_on_the_same_solver_only():
    arm = sf.load_reference_arm()
    beam = RIG.beam_model(arm, nonlinear=True, segments=2)
    other = RIG.beam_model(arm, nonlinear=True, segments=3)
    thetas, payloads = np.radians([[20.0, 30.0], [-60.0, 10.0], [5.0, 5.0]]), np.ones(3)
    first = beam.batch(thetas, payloads, workers=2)
    pool = pool_module.worker_pool()
    assert pool is not None
    assert np.array_equal(beam.batch(thetas, payloads, workers=2), first)
    assert pool_module.worker_pool() is pool  # kept: same solver, same size
    assert np.array_equal(other.batch(thetas, payloads, workers=2), other.batch(thetas, payloads))
    assert pool_module.worker_pool() not in (None, pool)  # another solver: a new pool
    pool_module.shutdown_workers()
    assert pool_module.worker_pool() is None
    assert np.array_equal(beam.batch(thetas, payloads, workers=2), first)  # starts again


@pytest.mark.parametrize("executor", [False, True])
def test_a_worker_error_is_raised_as_in_one_process(executor, monkeypatch):
    arm, beam = cantilever(8)
    payload = 1.5 * math.pi**2 * EI / (4 * L**2) / G
    thetas = np.array([[0.0], [math.pi / 2], [0.1], [math.pi / 2 + 0.01]])
    payloads = np.array([0.0, payload, 0.0, payload])
    with pytest.raises(sf.ConvergenceError) as serial:
        beam.batch(thetas, payloads)
    monkeypatch.setattr(pool_module, "EXECUTOR_SHARE", 1)  # the failures in two shares
    with contextlib.ExitStack() as stack:
        workers = stack.enter_context(ThreadPoolExecutor(2)) if executor else 2
        with raises_exactly(sf.ConvergenceError, str(serial.value)):
            beam.batch(thetas, payloads, workers=workers)


def test_the_worker_environment_is_set_and_restored(monkeypatch):
    monkeypatch.setenv("OMP_NUM_THREADS", "4")
    monkeypatch.delenv("OPENBLAS_NUM_THREADS", raising=False)
    with worker_environment():
        assert os.environ["OPENBLAS_NUM_THREADS"] == "1"
        assert os.environ["OMP_NUM_THREADS"] == "1"
    assert "OPENBLAS_NUM_THREADS" not in os.environ
    assert os.environ["OMP_NUM_THREADS"] == "4"


@pytest.mark.parametrize("workers", [0, -2, 1.5, True, "2"])
def test_workers_must_be_none_or_a_positive_integer(workers):
    arm = sf.load_reference_arm()
    message = (
        f"workers must be None, an integer >= 1 or a concurrent.futures.Executor, got {workers!r}"
    )
    nonlinear = RIG.beam_model(arm, nonlinear=True, segments=2)
    for call in (nonlinear.batch, nonlinear.batch_jacobian, arm.deflection_model.batch):
        with raises_exactly(sf.ParameterError, message):
            call(np.zeros((2, 2)), np.zeros(2), workers=workers)
    with raises_exactly(sf.ParameterError, message):
        nonlinear.segmented.batch(np.zeros((2, 2)), np.zeros(2), workers=workers)


# ---------------------------------------------------------------------- executors (item 11)
class CountingExecutor(Executor):
    """An Executor that runs on another one and counts the shares sent with the solver."""

    def __init__(self, inner: Executor) -> None:
        self.inner = inner
        self.submits = 0
        self.solver_sends = 0

    def submit(self, fn, /, *args, **kwargs):  # type: ignore[override]
        self.submits += 1
        if fn is pool_module.run_share and args[1] is not None:
            self.solver_sends += 1
        return self.inner.submit(fn, *args, **kwargs)


def _loaded_model():
    arm = sf.load_reference_arm()
    beam = RIG.beam_model(arm, nonlinear=True, segments=2, joint_stiffness=4e3)
    arm.set_deflection_model(beam)
    rng = np.random.default_rng(11)
    thetas = rng.uniform(-2.5, 2.5, (9, 2))
    payloads = np.linspace(0.0, 3.0, len(thetas))
    loads = [
        sf.Wrench(
            "tip", np.outer(np.linspace(-1, 1, len(thetas)), [1.0, 0.0, -2.0])
        ),  # in the plane (x, z)
        sf.Wrench("link2", (0.0, -1.5, 0.0), expressed="local"),
    ]
    return arm, beam, thetas, payloads, loads


def _every_batch(arm, beam, thetas, payloads, loads, workers) -> list:
    """Each batch that takes ``workers``: the model's, the arm's, an error map's."""
    body = sf.Payload(1.2, com=(0.01, 0.0, 0.0), inertia=np.diag([1e-3, 1e-3, 2e-3]))
    return [
        beam.batch(thetas, payloads, workers),
        beam.batch_jacobian(thetas, payloads, workers, loads),
        beam.joint_deflection_batch(thetas, payloads, workers, loads),
        beam.segmented.batch(thetas, body, workers, loads),
        arm.deflection_batch(thetas, payloads, workers=workers, loads=loads),
        arm.joint_deflection_batch(thetas, body, chunk_size=4, workers=workers),
        arm.tip_position_batch(thetas, payloads, workers=workers, loads=loads),
        arm.tip_position_batch(thetas, payloads, True, chunk_size=5, workers=workers),
        sf.error_map(arm, resolution=3, payload=0.7, workers=workers).linearization_error,
    ]


def _assert_same(found: list, expected: list) -> None:
    assert len(found) == len(expected)
    for k, (a, b) in enumerate(zip(found, expected, strict=True)):
        assert np.array_equal(a, b), k


@pytest.mark.parametrize("kind", ["processes", "threads"])
def test_an_executor_gives_the_bits_of_one_process(kind, monkeypatch):
    arm, beam, thetas, payloads, loads = _loaded_model()
    expected = _every_batch(arm, beam, thetas, payloads, loads, None)
    monkeypatch.setattr(pool_module, "EXECUTOR_SHARE", 2)  # several shares per batch
    if kind == "processes":
        inner = ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("forkserver"))
    else:
        inner = ThreadPoolExecutor(3)
    with inner:
        executor = CountingExecutor(inner)
        _assert_same(_every_batch(arm, beam, thetas, payloads, loads, executor), expected)
        assert executor.submits > 9  # the shares went through the executor
        # the shares go as data: the solver about once per process, not once per share
        sends = executor.solver_sends
        assert 1 <= sends < executor.submits / 4
        # a next call on the same solver: the processes hold it, nothing but data is sent
        assert np.array_equal(beam.batch(thetas, payloads, executor), expected[0])
        assert executor.solver_sends == sends
        assert inner.submit(int, "7").result() == 7  # the user's executor: not shut down


def test_a_model_that_runs_in_this_process_only_refuses_an_executor():
    arm = sf.load_reference_arm()
    arm.set_deflection_model(lambda theta, payload: np.zeros((2, 3)))
    with ThreadPoolExecutor(1) as executor:
        message = (
            f"workers={executor!r}: deflection model {arm.deflection_model!r} evaluates its "
            "batch in this process only; pass workers=None or 1 (BeamModel(..., "
            "nonlinear=True) runs over processes)"
        )
        with raises_exactly(sf.InvalidOptionError, message):
            arm.deflection_batch(np.zeros((2, 2)), np.zeros(2), workers=executor)
        # the linear beam model, vectorised in this process, accepts it and runs here
        linear = sf.load_reference_arm()
        thetas = np.radians([[20.0, 30.0], [-10.0, 45.0]])
        assert np.array_equal(
            linear.tip_position_batch(thetas, np.ones(2), workers=executor),
            linear.tip_position_batch(thetas, np.ones(2)),
        )


def test_a_dask_cluster_of_two_processes_gives_the_bits_of_one_process(monkeypatch):
    # CI installs dask (the test extra): only an install without it skips this
    distributed = pytest.importorskip("distributed")
    arm, beam, thetas, payloads, loads = _loaded_model()
    expected = _every_batch(arm, beam, thetas, payloads, loads, None)
    monkeypatch.setattr(pool_module, "EXECUTOR_SHARE", 2)  # several shares per batch
    with (
        distributed.LocalCluster(
            n_workers=2,
            processes=True,
            threads_per_worker=1,
            dashboard_address=None,
            silence_logs=40,
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        executor = CountingExecutor(client.get_executor())
        _assert_same(_every_batch(arm, beam, thetas, payloads, loads, executor), expected)
        assert executor.submits > 9 and 1 <= executor.solver_sends < executor.submits / 4
        assert os.getpid() not in client.run(os.getpid).values()  # two other processes
