"""Tests of semiflex_pin.validation: input checks and the chunk size of batch evaluations."""

from __future__ import annotations

import inspect

import numpy as np
import pytest
from helpers import raises_exactly

import semiflex_pin as sf
from semiflex_pin import validation, workspace
from semiflex_pin.kinematics import batch


def test_one_default_chunk():
    assert validation.DEFAULT_CHUNK == 8192
    assert batch.DEFAULT_CHUNK is validation.DEFAULT_CHUNK  # re-exported, not a second constant
    default = inspect.signature(workspace.error_map).parameters["chunk_size"].default
    assert default is validation.DEFAULT_CHUNK


@pytest.mark.parametrize("value", [None, 1, 2, np.int64(3)])
def test_check_workers_accepts_none_and_positive_integers(value):
    out = validation.check_workers(value)
    assert out == value and (out is None or type(out) is int)


@pytest.mark.parametrize("value", [0, -1, 2.0, True, np.bool_(True), "2"])
def test_check_workers_rejects_the_rest(value):
    with raises_exactly(
        sf.ParameterError,
        f"workers must be None, an integer >= 1 or a concurrent.futures.Executor, got {value!r}",
    ):
        validation.check_workers(value)


@pytest.mark.parametrize("value", [0, 0.0, 2, 0.25, np.float64(3.5), "1.5"])
def test_non_negative_accepts_finite_numbers_from_zero(value):
    out = validation.non_negative(value, "ratio", "-")
    assert out == float(value) and type(out) is float


@pytest.mark.parametrize("value", [-0.1, -1, float("nan"), float("inf"), "x", None, [1.0]])
def test_non_negative_rejects_the_rest(value):
    with raises_exactly(
        sf.ParameterError, f"ratio must be a finite number >= 0 [-], got {value!r}"
    ):
        validation.non_negative(value, "ratio", "-")


@pytest.mark.parametrize("value", [1, 7, np.int64(3), 8192])
def test_check_chunk_size_accepts_integers(value):
    out = validation.check_chunk_size(value)
    assert out == value and type(out) is int


@pytest.mark.parametrize("value", [0, -3, 2.0, True, "8", None, np.float64(4.0)])
def test_check_chunk_size_rejects_the_rest(value):
    with raises_exactly(
        sf.InvalidOptionError, f"chunk_size must be an integer >= 1, got {value!r}"
    ):
        validation.check_chunk_size(value)


@pytest.mark.parametrize(("count", "size"), [(0, 3), (1, 3), (9, 3), (10, 3), (5, 100), (7, 1)])
def test_chunk_bounds_cover_every_row_once(count, size):
    bounds = list(validation.chunk_bounds(count, size))
    rows = [i for start, stop in bounds for i in range(start, stop)]
    assert rows == list(range(count))
    assert all(0 < stop - start <= size for start, stop in bounds)
    assert all(stop - start == size for start, stop in bounds[:-1])
