"""Tests of semiflex_pin.deflection.newton: Newton's method with load stepping."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from helpers import assert_close
from test_nonlinear import EI, G, L, cantilever, tip, tip_elastica

import semiflex_pin as sf


def test_load_stepping_reaches_what_one_full_step_cannot():
    # alpha = 10 on 8 segments: Newton from the unloaded beam fails at the full load
    arm, beam = cantilever(8)
    payload = 10.0 * EI / L**2 / G
    eq = beam.segmented.equilibrium(np.zeros(1), payload)
    assert eq.load_steps > 1
    x, v, _ = tip_elastica(10.0)
    assert_close(tip(arm, payload), [x * L, -v * L, 0.0], atol=1e-3)


def test_a_column_beyond_its_buckling_load_raises_convergence_error():
    # the link points up; a tip load of 1.5 x Euler's pi^2 EI / 4 L^2 buckles it: the
    # straight equilibrium is unstable, the error names the last stable load fraction,
    # which is Euler's load to the discretisation error
    arm, beam = cantilever(8)
    payload = 1.5 * math.pi**2 * EI / (4 * L**2) / G
    theta = [math.pi / 2]
    with pytest.raises(sf.ConvergenceError) as info:
        beam(theta, payload)
    message = str(info.value)
    numbers = re.fullmatch(
        r"no stable static equilibrium found for payload=(\S+) kg at theta=\[(\S+)\] rad "
        r"\(segments=8\): the equilibrium found is unstable \(buckling\) at (\S+) of the full "
        r"load \(gravity and payload\); the last equilibrium found was at (\S+)",
        message,
    )
    assert numbers is not None, message
    assert float(numbers[1]) == payload and float(numbers[2]) == theta[0]
    failed, reached = float(numbers[3]), float(numbers[4])
    assert reached < 1 / 1.5 < failed + 2e-3
    assert failed - reached == pytest.approx(1 / 1024, abs=1e-5)
