"""Tests of semiflex_pin.deflection.workers: nonlinear batches over worker processes."""

from __future__ import annotations

import math
import os

import numpy as np
import pytest
from helpers import raises_exactly, ur5_arm
from test_nonlinear import EI, RIG, UR5_SECTIONS, G, L, cantilever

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
        beam = sf.BeamModel(arm, UR5_SECTIONS, sf.Material.aluminium(), nonlinear=True, segments=2)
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


def test_a_worker_error_is_raised_as_in_one_process():
    arm, beam = cantilever(8)
    payload = 1.5 * math.pi**2 * EI / (4 * L**2) / G
    thetas = np.array([[0.0], [math.pi / 2], [0.1], [math.pi / 2 + 0.01]])
    payloads = np.array([0.0, payload, 0.0, payload])
    with pytest.raises(sf.ConvergenceError) as serial:
        beam.batch(thetas, payloads)
    with raises_exactly(sf.ConvergenceError, str(serial.value)):
        beam.batch(thetas, payloads, workers=2)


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
    message = f"workers must be None or an integer >= 1, got {workers!r}"
    nonlinear = RIG.beam_model(arm, nonlinear=True, segments=2)
    for call in (nonlinear.batch, nonlinear.batch_jacobian, arm.deflection_model.batch):
        with raises_exactly(sf.ParameterError, message):
            call(np.zeros((2, 2)), np.zeros(2), workers=workers)
    with raises_exactly(sf.ParameterError, message):
        nonlinear.segmented.batch(np.zeros((2, 2)), np.zeros(2), workers=workers)
