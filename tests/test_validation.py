"""Tests of semiflex_pin.validation: input checks and the chunk size of batch evaluations."""

from __future__ import annotations

import inspect
import warnings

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


@pytest.mark.parametrize(
    "value", [0, 0.0, 2, 0.25, np.float64(3.5), np.float32(0.5), np.int64(4), np.array(1.5)]
)
def test_non_negative_accepts_finite_numbers_from_zero(value):
    out = validation.non_negative(value, "ratio", "-")
    assert out == float(value) and type(out) is float


#: Not a real number, though float() or numpy would read them as one (issue 19).
NOT_NUMBERS = [True, False, np.bool_(True), "1.5", b"2", 1 + 0j, np.complex128(2.0), 10**400]


@pytest.mark.parametrize(
    "value", [-0.1, -1, float("nan"), float("inf"), "x", None, [1.0], np.array([1.0])] + NOT_NUMBERS
)
def test_non_negative_rejects_the_rest(value):
    with raises_exactly(
        sf.ParameterError, f"ratio must be a finite number >= 0 [-], got {value!r}"
    ):
        validation.non_negative(value, "ratio", "-")


@pytest.mark.parametrize("value", [0.0, -2.0, *NOT_NUMBERS])
def test_positive_rejects_non_positive_values_bools_strings_and_complex(value):
    with raises_exactly(
        sf.ParameterError, f"length must be a finite number > 0 [m], got {value!r}"
    ):
        validation.positive(value, "length", "m")


def test_real_array_reads_real_numbers_only():
    from fractions import Fraction

    assert validation.real_array([1, 2.5]).tolist() == [1.0, 2.5]
    assert validation.real_array([Fraction(1, 2), 1]).tolist() == [0.5, 1.0]
    arr = np.arange(3.0)
    assert validation.real_array(arr) is arr  # no copy of a float array
    for value in (
        [1 + 1j, 2.0],
        np.array([1.0 + 0j]),
        [np.complex128(1.0), 2.0],
        ["1", "2"],
        np.array([True, False]),
        np.array([None, 1.0]),
        [[1.0, 2.0], [3.0]],
        None,
        "x",
    ):
        assert validation.real_array(value) is None, value
        assert not validation.is_numeric(value)


def test_as_array_refuses_complex_input_instead_of_dropping_its_imaginary_part():
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no ComplexWarning either: an error
        with raises_exactly(
            sf.ShapeError,
            "theta must be real numbers of shape (2,) [rad], got complex values (the "
            "imaginary part would be lost): [(0.1+1j), 0.2]",
        ):
            validation.as_array([0.1 + 1j, 0.2], (2,), "theta", " [rad]")
        with raises_exactly(
            sf.ShapeError, "theta must be a numeric array of shape (2,) [rad], got ['0.1', '0.2']"
        ):
            validation.as_array(["0.1", "0.2"], (2,), "theta", " [rad]")


@pytest.mark.parametrize("theta", [np.array([0.3 + 0.5j, 0.2]), [0.3 + 0j, 0.2]])
def test_complex_joint_angles_are_refused_by_the_arm_and_its_fast_paths(theta):
    arm = sf.load_reference_arm()
    message = (
        "theta must be real numbers of shape (2,) [rad], one per joint of ('joint1', "
        f"'joint2'), got complex values (the imaginary part would be lost): {theta!r}"
    )
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for call in (
            arm.deflection,
            arm.tip_position,
            arm.forward_kinematics,
            arm.deflection_model,
        ):
            with raises_exactly(sf.ShapeError, message):
                call(theta)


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


# ---------------------------------------------------------------------- batches (issue 19)
@pytest.mark.parametrize("payload", [2.0, 2, np.float64(2.0), np.array(2.0)])
def test_a_batch_broadcasts_one_scalar_payload_to_every_row(payload):
    arm = sf.load_reference_arm()
    thetas = np.radians([[10.0, 20.0], [30.0, -40.0], [50.0, 60.0]])
    every = np.full(3, 2.0)
    singles = np.array([arm.deflection(t, 2.0) for t in thetas])
    assert np.array_equal(
        arm.deflection_batch(thetas, payload), arm.deflection_batch(thetas, every)
    )
    assert (
        np.abs(arm.deflection_batch(thetas, payload) - singles).max()
        <= 1e-15 * np.abs(singles).max()
    )
    assert np.array_equal(
        arm.tip_position_batch(thetas, payload), arm.tip_position_batch(thetas, every)
    )
    assert np.array_equal(
        arm.joint_deflection_batch(thetas, payload), arm.joint_deflection_batch(thetas, every)
    )


@pytest.mark.parametrize(
    ("payload", "message"),
    [
        (2 + 0j, "payloads must be real numbers of shape (3,) [kg], one per configuration, got "
         "complex values (the imaginary part would be lost): (2+0j)"),
        (True, "payloads must be (3,) masses [kg], one mass or a Payload, got True"),
        ("2.0", "payloads must be (3,) masses [kg], one mass or a Payload, got '2.0'"),
    ],
)  # fmt: skip
def test_a_batch_refuses_complex_bool_and_string_payloads(payload, message):
    arm = sf.load_reference_arm()
    thetas = np.radians([[10.0, 20.0], [30.0, -40.0], [50.0, 60.0]])
    with raises_exactly(sf.ShapeError, message):
        arm.deflection_batch(thetas, payload)


def test_a_batch_refuses_complex_joint_angles():
    arm = sf.load_reference_arm()
    thetas = np.array([[0.1, 0.2], [0.3, 0.4 + 1e-3j]])
    with pytest.raises(sf.ShapeError, match=r"got complex values \(the imaginary part would"):
        arm.deflection_batch(thetas, 1.0)
    with pytest.raises(sf.ShapeError, match=r"got complex values \(the imaginary part would"):
        arm.forward_kinematics_batch(thetas)
