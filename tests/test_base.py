"""Tests of semiflex_pin.deflection.base: the deflection-model interface and callables as models."""

from __future__ import annotations

import math

import numpy as np
from helpers import assert_close, raises_exactly

import semiflex_pin as sf


def test_default_jacobian_of_a_callable():
    model = sf.CallableDeflection(lambda t, p: np.array([[np.sin(t[0]) * p, t[1] ** 2, 0.0]]))
    J = model.jacobian(np.array([0.3, 0.5]), 2.0)
    assert_close(J, [[[2 * math.cos(0.3), 0.0], [0.0, 1.0], [0.0, 0.0]]], atol=1e-8)


def test_callable_deflection_checks_its_output():
    def flat(theta, payload):
        return np.full((2, 3), payload)

    model = sf.CallableDeflection(flat, shape=(2, 3))
    assert_close(model([0.0, 0.0], 2.0), np.full((2, 3), 2.0), atol=0)
    with raises_exactly(
        sf.ShapeError,
        "deflection function test_callable_deflection_checks_its_output.<locals>.flat must "
        "return shape (3, 3), got shape (2, 3)",
    ):
        sf.CallableDeflection(flat, shape=(3, 3))([0.0], 1.0)
    bad = sf.CallableDeflection(lambda t, p: [[float("nan")]])
    with raises_exactly(
        sf.NonFiniteError,
        "deflection function test_callable_deflection_checks_its_output.<locals>.<lambda> "
        "returned a non-finite value at theta=[0.5], "
        "payload=1.0: [[nan]]",
    ):
        bad([0.5], 1.0)
    with raises_exactly(
        sf.ShapeError,
        "deflection function test_callable_deflection_checks_its_output.<locals>.<lambda> "
        "returned 'x', not an array",
    ):
        sf.CallableDeflection(lambda t, p: "x")([0.5], 1.0)
    with raises_exactly(sf.ParameterError, "f must be callable as f(theta, payload), got 3"):
        sf.CallableDeflection(3)
    with raises_exactly(sf.ParameterError, "payload must be >= 0 kg, got -1.0"):
        model([0.0, 0.0], -1.0)
    assert_close(model.batch([[0.0, 0.0], [1.0, 1.0]], [1.0, 2.0])[1], np.full((2, 3), 2.0))


def test_set_deflection_model():
    arm = sf.load_reference_arm()
    arm.set_deflection_model(lambda t, p: np.full((2, 3), 1e-6 * p))
    assert isinstance(arm.deflection_model, sf.CallableDeflection)
    assert_close(arm.deflection([0.1, 0.2], 2.0), np.full((2, 3), 2e-6), atol=0)
    arm.set_deflection_model(lambda t, p: np.zeros((3, 3)))
    with raises_exactly(
        sf.ShapeError,
        "deflection function test_set_deflection_model.<locals>.<lambda> must return shape "
        "(2, 3), got shape (3, 3)",
    ):
        arm.deflection([0.1, 0.2], 2.0)
    with raises_exactly(
        sf.InvalidOptionError,
        "deflection model must be a DeflectionModel, a function f(theta, payload) or None, got 3",
    ):
        arm.set_deflection_model(3)
    arm.set_deflection_model(None)
    with raises_exactly(
        sf.InvalidOptionError, "no deflection model attached: call arm.set_deflection_model(...)"
    ):
        arm.deflection([0.1, 0.2])
    with raises_exactly(
        sf.InvalidOptionError, "no deflection model attached: call arm.set_deflection_model(...)"
    ):
        arm.tip_position([0.1, 0.2], 1.0)

    class Wrong(sf.DeflectionModel):
        def __call__(self, theta, payload=0.0):
            return np.zeros((2, 6))

    arm.set_deflection_model(Wrong())
    with raises_exactly(
        sf.ShapeError,
        "output of deflection model Wrong() must have shape (2, 3) (rows (dx, dy, dphi) "
        "[m, rad] for links ('link1', 'link2')), got shape (2, 6)",
    ):
        arm.deflection([0.1, 0.2])
