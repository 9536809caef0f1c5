"""Tests of semiflex_pin.deflection.linear_range: the cheap bound that gates the estimate.

The bound's terms are checked by hand on one link; that it lies above the measured error
wherever it decides is checked on random spatial arms in tests/test_validity.py (the
estimate and the warning are tested there).
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from helpers import ALU, SECTION, G, assert_close, one_link, raises_exactly

import semiflex_pin as sf
from semiflex_pin.deflection.linear_range import (
    AXIAL_AMPLIFICATION,
    BOUND_FACTOR,
    SHORTENING,
    TWIST_WEIGHT,
)

RIG_THETA = np.radians([20.0, 30.0])


@pytest.mark.filterwarnings("ignore::semiflex_pin.BeamRangeWarning")  # loads beyond 1 %
def test_the_bound_by_hand_in_a_rotated_beam_frame():
    # spatial link along z of O^I: the axial term takes the smaller second moment
    L, P = 0.5, 40.0
    arm = one_link([0.0, L, 0.0, 0.0], gravity=[-G * 0.6, 0.0, -G * 0.8], dofs="spatial")
    beam = sf.BeamModel(arm, SECTION, ALU)
    d = beam([0.0], P)
    across = math.hypot(d[0, 0], d[0, 1])  # the beam axis is O^I's z
    axial = abs(d[0, 2])
    twist = d[0, 3:] @ [0.0, 0.0, 1.0]  # the small rotation's component along the axis
    inertia = min(SECTION.iy, SECTION.iz)
    expected = BOUND_FACTOR * math.sqrt(
        (SHORTENING * across / L) ** 2
        + (AXIAL_AMPLIFICATION * SECTION.area * L / inertia * axial) ** 2
        + (TWIST_WEIGHT * twist) ** 2
    )
    assert beam.error_bound(d) == pytest.approx(expected, rel=1e-12)
    assert axial > 0 and across > 0


def test_a_twisted_link_raises_the_bound_by_its_twist():
    arm = one_link([0.0, 0.0, 0.7, 0.0], gravity=[0.0, 0.0, -G], dofs="spatial")
    beam = sf.BeamModel(arm, SECTION, ALU)
    rows = np.zeros((1, 6))
    rows[0, 3] = 0.01  # 10 mrad about the link's axis (O^I's x), nothing else
    assert beam.error_bound(rows) == pytest.approx(BOUND_FACTOR * TWIST_WEIGHT * 0.01, rel=1e-12)


def test_the_bound_of_a_planar_link_along_the_planes_normal_is_finite():
    # the link runs along O^I's z (DH d): no second moment about the plane's normal, the
    # estimate takes the weaker axis instead of dividing by zero (gravity in the plane: a
    # planar arm refuses it along its normal)
    L, P = 0.5, 1.0
    arm = one_link([0.0, L, 0.0, 0.0], gravity=[-G * 0.6, -G * 0.8, 0.0], dofs="planar")
    beam = sf.BeamModel(arm, SECTION, ALU)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # neither a RuntimeWarning nor a BeamRangeWarning
        d = beam([0.0], P)
        bound = beam.error_bound(d)
    # the planar rows (dx, dy) are all across the axis: the shortening term alone
    expected = BOUND_FACTOR * SHORTENING * math.hypot(d[0, 0], d[0, 1]) / L
    assert expected > 0
    assert bound == pytest.approx(expected, rel=1e-12)


@pytest.mark.filterwarnings("ignore::semiflex_pin.BeamRangeWarning")  # 2 % on a soft bar
def test_the_bound_sums_over_the_links_and_comes_with_the_rows(ref_spatial):
    # the compiled statics give the squared terms with the rows: the same bound
    beam = sf.BeamModel(ref_spatial, sf.RectangularSection(0.02, 0.01), ALU)
    rows = beam(RIG_THETA, 0.05)
    one = np.zeros_like(rows)
    parts = []
    for i in range(rows.shape[0]):
        one[:] = 0.0
        one[i] = rows[i]
        parts.append(beam.error_bound(one))
    assert beam.error_bound(rows) == pytest.approx(sum(parts), rel=1e-12)
    values = beam.statics.deflection(RIG_THETA.tolist(), 0.05, 0.0, 0.0, -G, math.sin, math.cos)
    squares = np.array(values[rows.size : rows.size + rows.shape[0]])
    assert_close(np.sqrt(squares), parts, atol=0, rtol=1e-12)


def test_error_bound_shapes_and_bad_input(ref_planar):
    beam = ref_planar.deflection_model
    d = beam(RIG_THETA, 3.0)
    assert isinstance(beam.error_bound(d), float)
    assert beam.error_bound(np.stack([d, 2 * d])).shape == (2,)
    assert_close(beam.error_bound(np.stack([d, 2 * d]))[1], 2 * beam.error_bound(d))
    assert beam.error_bound(np.zeros((0, 2, 3))).shape == (0,)
    with raises_exactly(
        sf.ShapeError,
        "deflection must have shape (2, 3) or (N, 2, 3) [m, rad], got shape (2, 6)",
    ):
        beam.error_bound(np.zeros((2, 6)))
    with raises_exactly(
        sf.ShapeError, "deflection must have shape (2, 3) or (N, 2, 3) [m, rad], got 'x'"
    ):
        beam.error_bound("x")
    with raises_exactly(
        sf.ShapeError,
        "deflection must have shape (2, 3) or (N, 2, 3) [m, rad], got shape (4, 1, 2, 3)",
    ):
        beam.error_bound(np.zeros((4, 1, 2, 3)))
    bad = np.zeros((2, 3))
    bad[1, 2] = np.nan
    with raises_exactly(
        sf.NonFiniteError,
        "deflection must be finite, got nan at index (1, 2): [[0.0, 0.0, 0.0], [0.0, 0.0, nan]]",
    ):
        beam.error_bound(bad)
