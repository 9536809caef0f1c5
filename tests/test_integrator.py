"""Tests of semiflex_pin.dynamics.integrator: the Gauss–Legendre collocation of the simulation.

The references are independent of the implementation: the order conditions of the Butcher
tableaux, the phase of the methods' stability functions in closed form (the midpoint
rule's 2·atan(x/2), the (2, 2) Padé approximant's), and the convergence order of the
simulated tip measured against a run at a much smaller step.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import raises_exactly
from vibration_cases import THETA_REF

import semiflex_pin as sf
from semiflex_pin.dynamics import dynamics_of
from semiflex_pin.dynamics.integrator import collocation_step, frequency_error, gauss_legendre
from semiflex_pin.dynamics.simulation import run_simulation


@pytest.mark.parametrize("stages", [1, 2])
def test_the_tableaux_are_the_gauss_legendre_collocation_methods(stages):
    A, b, c = gauss_legendre(stages)
    # the nodes are the roots of the shifted Legendre polynomial of degree s
    legendre = {1: lambda x: 2 * x - 1, 2: lambda x: 6 * x * x - 6 * x + 1}[stages]
    assert np.abs(legendre(c)).max() < 1e-15
    # collocation: sum_j a_ij c_j^(k-1) = c_i^k / k, and the quadrature is exact to 2s - 1
    for k in range(1, stages + 1):
        assert np.abs(A @ c ** (k - 1) - c**k / k).max() < 1e-15
    for k in range(1, 2 * stages + 1):
        assert b @ c ** (k - 1) == pytest.approx(1 / k, abs=1e-15)


def test_the_frequency_errors_are_those_of_the_stability_functions():
    for x in (0.05, 0.3, 1.0, 2.0):
        # midpoint: R(ix) = (1 + ix/2)/(1 − ix/2), phase 2·atan(x/2)
        assert frequency_error(x, 1) == pytest.approx(1 - 2 * math.atan(x / 2) / x, abs=1e-14)
        # two stages: the (2, 2) Padé approximant (1 + w/2 + w²/12)/(1 − w/2 + w²/12)
        phase = 2 * math.atan2(x / 2, 1 - x * x / 12)
        assert frequency_error(x, 2) == pytest.approx(1 - phase / x, abs=1e-14)
    # leading terms x²/12 and x⁴/720
    assert frequency_error(1e-2, 1) == pytest.approx(1e-4 / 12, rel=1e-4)
    assert frequency_error(1e-1, 2) == pytest.approx(1e-4 / 720, rel=1e-3)


def test_the_step_of_a_frequency_error():
    for stages, x in ((1, 0.1096), (2, 0.9335)):  # 0.1 %: the steps of the docstrings
        assert collocation_step(1e-3, stages) == pytest.approx(x, abs=1e-4)
        assert frequency_error(collocation_step(1e-3, stages), stages) == pytest.approx(1e-3)
    with raises_exactly(sf.ParameterError, "stages must be 1 or 2, got 3"):
        gauss_legendre(3)


@pytest.fixture(scope="module")
def reference() -> sf.FlexibleArm:
    """A private reference arm with the rig's beam model."""
    return sf.load_reference_arm()


def test_the_methods_converge_at_their_orders(reference):
    # a smooth move θ = θ_ref + 0.1·sin⁴(ωt) (its first three derivatives vanish at the
    # start: the stiff modes, which the steps do not resolve, are hardly excited) from
    # the equilibrium; the tip after 0.08 s against a run at dt/64 of the finest here.
    # Measured orders: 1.97, 2.04, 2.01 (midpoint), 3.95, 3.99, 3.99 (two stages).
    dyn = dynamics_of(reference, 4)
    w = 2 * math.pi * 4.0

    def move(t):
        s, c = math.sin(w * t), math.cos(w * t)
        ones = np.ones(2)
        return (
            THETA_REF + 0.1 * s**4,
            0.4 * w * s**3 * c * ones,
            0.4 * w * w * (3 * s * s * c * c - s**4) * ones,
        )

    T = 0.08
    options = {"start": "equilibrium", "tolerance": 1e-12}
    ref = run_simulation(dyn, move, T, 1.0, dt=T / 1280, stages=2, **options)
    for stages, order in ((1, 2), (2, 4)):
        errors = [
            np.abs(
                run_simulation(dyn, move, T, 1.0, dt=T / n, stages=stages, **options).tip[-1]
                - ref.tip[-1]
            ).max()
            for n in (20, 40, 80)
        ]
        measured = np.log2(np.array(errors[:-1]) / errors[1:])
        assert (np.abs(measured - order) < 0.15).all(), (stages, measured)
