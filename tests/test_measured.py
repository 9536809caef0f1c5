"""Tests of semiflex_pin.paper.measured: readings to deflection (eq 59, 60), fits, interpolation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import (
    REPO,
    assert_close,
    load_script,
    raises_exactly,
    small_readings_csv,
    write_file,
)
from helpers import SYNTHETIC_READINGS_CSV as SHIPPED

import semiflex_pin as sf
from semiflex_pin.paper.gauges import simulate_readings
from semiflex_pin.paper.measured import MeasuredDeflection, deflection_from_readings
from semiflex_pin.paper.readings import READING_COLUMNS, Readings

GEN = load_script(REPO / "examples" / "make_synthetic_readings.py")


@pytest.fixture(scope="module")
def shipped():
    return MeasuredDeflection.from_csv(SHIPPED)


@pytest.fixture(scope="module")
def noiseless(rig_arm, sweep_theta):
    """Noise-free readings of the shipped layout, and their per-row deflections."""
    theta, link, cols = simulate_readings(rig_arm.deflection_model, *sweep_theta, layout=GEN.LAYOUT)
    readings = Readings.from_columns(theta, link, cols)
    return readings, deflection_from_readings(readings).reshape(-1, 2, 3)


# ---------------------------------------------------------------------- readings to deflection
def test_shipped_file_is_labelled_synthetic(shipped):
    text = SHIPPED.read_text()
    assert text.startswith("# SYNTHETIC raw readings, not measured")
    assert shipped.source == "SYNTHETIC"
    assert len(shipped.readings) == 480 * 2
    assert shipped.links == ("link1", "link2")
    assert_close(shipped.grid_deg[0], np.arange(44, 70, 5))
    assert_close(shipped.grid_deg[1], np.arange(-35, 61, 5))
    assert shipped.load_range == (0.0, 3.0)


def test_noiseless_readings_give_the_beam_models_dx_and_dy(rig_arm, sweep_theta, noiseless):
    _, per_row = noiseless
    truth = rig_arm.deflection_model.batch(np.radians(sweep_theta[0]), sweep_theta[1])
    for q in (0, 1):  # eq (60) is exact here and δy is read at the tip
        scale = np.abs(truth[..., q]).max()
        assert_close(per_row[..., q], truth[..., q], atol=1e-12 * scale)


def test_noiseless_chord_slope_is_within_the_load_case_bounds(rig_arm, sweep_theta, noiseless):
    """Eq (59) underestimates the tip slope: by 1.3 % for a tip force, 10 % for a moment."""
    _, per_row = noiseless
    truth = rig_arm.deflection_model.batch(np.radians(sweep_theta[0]), sweep_theta[1])
    # link 2 carries a tip force and its weight (same sign): the ratio is between the uniform
    # load's 0.998 and the tip force's 1 − 0.2²/3 at ξ = 0.8
    ratio = per_row[:, 1, 2] / truth[:, 1, 2]
    big = np.abs(truth[:, 1, 2]) > 0.1 * np.abs(truth[:, 1, 2]).max()
    assert ratio[big].min() >= 1 - 0.2**2 / 3 - 1e-9
    assert ratio[big].max() <= 1 + 1e-9


def test_pipeline_recovers_the_beam_model_within_the_noise(shipped, sweep_theta, noiseless):
    """Errors of the fitted deflection against the noise-free values are the gauge noise.

    Degree-1 fits over 4 loads: at a load p the fitted value has standard deviation
    σ·sqrt(1/4 + (p − 1.5)²/5) ≤ 0.837 σ, with σ = L·σ_ε/2 for δx, σ_d for δy and √2·σ_d/Δx
    for dφ; over the four loads the RMS is σ·sqrt(2/4).
    """
    readings, per_row = noiseless
    theta, loads = sweep_theta
    fitted = shipped.batch(np.radians(theta), loads)
    lengths = np.array([0.5, 0.4])
    chords = (1 - GEN.LAYOUT.gauge3) * lengths
    sigma = np.stack(
        [
            lengths * GEN.STRAIN_NOISE / 2,
            np.full(2, GEN.DISPLACEMENT_NOISE),
            math.sqrt(2) * GEN.DISPLACEMENT_NOISE / chords,
        ],
        axis=-1,
    )  # (link, quantity)
    z = (fitted - per_row) / sigma
    leverage = np.sqrt(1 / 4 + (loads - 1.5) ** 2 / 5)[:, None, None]
    assert np.abs(z / leverage).max() < 5.0
    rms = np.sqrt(np.mean(z**2, axis=0))
    assert_close(rms, np.full((2, 3), math.sqrt(0.5)), atol=0.15 * math.sqrt(0.5))


def test_degree_rule(tmp_path):
    text = small_readings_csv(loads=(0.0, 1.0, 2.0, 3.0))
    linear = MeasuredDeflection.from_csv(write_file(tmp_path, text))
    assert linear.degree_counts == {"dx": {1: 8}, "dy": {1: 8}, "dphi": {1: 8}}
    # a quadratic tip deflection far above the noise needs degree 2
    rows = text.splitlines()
    header = rows[1].split(",")
    tip, load = header.index("defl_tip_m"), header.index("load_kg")
    out = rows[:2]
    for row in rows[2:]:
        f = row.split(",")
        f[tip] = repr(float(f[tip]) - 1e-4 * float(f[load]) ** 2)
        out.append(",".join(f))
    quad = MeasuredDeflection.from_csv(write_file(tmp_path, "\n".join(out) + "\n", "q.csv"))
    assert quad.degree_counts["dy"] == {2: 8}
    assert quad.degree_counts["dx"] == {1: 8}
    assert quad.degrees.shape == (2, 2, 2, 3)
    p = 1.7
    got = quad(np.radians([10.0, 0.0]), p)
    assert got[0, 1] == pytest.approx(-1e-4 * (1 + p) * 1.1 - 1e-4 * p**2, rel=1e-9)


def test_shipped_fits_are_linear_like_the_beam_model(shipped):
    assert shipped.degree_counts == {"dx": {1: 240}, "dy": {1: 240}, "dphi": {1: 240}}


def test_interpolation_is_bilinear_between_grid_points(tmp_path):
    model = MeasuredDeflection.from_csv(write_file(tmp_path, small_readings_csv()))
    corners = [model(np.radians([t1, t2]), 0.5) for t1 in (10, 30) for t2 in (0, 20)]
    middle = model(np.radians([20.0, 10.0]), 0.5)
    assert_close(middle, np.mean(corners, axis=0), atol=1e-18)
    edge = model(np.radians([15.0, 0.0]), 0.5)
    assert_close(edge, 0.75 * corners[0] + 0.25 * corners[2], atol=1e-18)
    # at a grid point: the fit, here exact (readings linear in the load)
    assert corners[0][0, 1] == pytest.approx(-1e-4 * 1.5 * 1.1)
    assert corners[0][0, 0] == pytest.approx(1e-6 * 1.5 * 0.5)
    assert corners[0][0, 2] == pytest.approx(math.atan(0.5 * -1e-4 * 1.5 * 1.1 / 0.1))


def test_batch_equals_calls_and_the_model_plugs_into_an_arm(shipped):
    arm = sf.load_reference_arm()
    model = MeasuredDeflection.from_csv(SHIPPED, arm=arm)
    thetas = np.radians([[44.0, -35.0], [50.5, 12.25], [69.0, 60.0]])
    loads = np.array([0.0, 1.3, 3.0])
    batch = model.batch(thetas, loads)
    for t, p, b in zip(thetas, loads, batch):
        assert_close(model(t, p), b, atol=0)
    arm.set_deflection_model(model)
    assert isinstance(model, sf.DeflectionModel)
    assert_close(arm.deflection(thetas[1], 1.3), batch[1], atol=0)
    assert_close(shipped.batch(thetas, loads), batch, atol=0)
    # workers: accepted and ignored (vectorised, in this process), checked
    assert np.array_equal(model.batch(thetas, loads, workers=2), batch)
    with raises_exactly(
        sf.ParameterError,
        "workers must be None, an integer >= 1 or a concurrent.futures.Executor, got 0",
    ):
        model.batch(thetas, loads, workers=0)


# ---------------------------------------------------------------------- errors
def test_out_of_range_configuration_and_payload(shipped):
    with raises_exactly(
        sf.OutOfRangeError,
        "configuration theta = (40, 0) deg is outside the measured grid theta1 in [44, 69] deg, "
        "theta2 in [-35, 60] deg (no extrapolation)",
    ):
        shipped(np.radians([40.0, 0.0]), 1.0)
    with raises_exactly(
        sf.OutOfRangeError,
        "configuration theta = (50, 61) deg is outside the measured grid theta1 in [44, 69] deg, "
        "theta2 in [-35, 60] deg (no extrapolation)",
    ):
        shipped.batch(np.radians([[50.0, 0.0], [50.0, 61.0]]), np.ones(2))
    with raises_exactly(
        sf.OutOfRangeError,
        "payload 3.5 kg is outside the measured loads [0, 3] kg (no extrapolation)",
    ):
        shipped(np.radians([50.0, 0.0]), 3.5)
    with raises_exactly(sf.ParameterError, "payload must be >= 0 kg, got -1.0"):
        shipped(np.radians([50.0, 0.0]), -1.0)
    with raises_exactly(
        sf.ShapeError, "theta must have 2 joint angles [rad] for the measured grid, got 3"
    ):
        shipped(np.radians([50.0, 0.0, 1.0]), 1.0)


def test_fewer_than_two_payloads(tmp_path):
    path = write_file(tmp_path, small_readings_csv(loads=(2.0,)))
    with raises_exactly(
        sf.MeasurementError,
        f"{path}: configuration theta = (10, 0) deg, link 'link1' has readings at 1 payload "
        "(2 kg); at least two payloads are needed to fit the load-deflection relation",
    ):
        MeasuredDeflection.from_csv(path)


def test_configurations_must_fill_the_grid(tmp_path):
    path = write_file(tmp_path, small_readings_csv(thetas=((10.0, 0.0), (10.0, 20.0), (30.0, 0.0))))
    with raises_exactly(
        sf.MeasurementError,
        f"{path}: configuration theta = (30, 20) deg has no readings for link 'link1': the "
        "configurations must fill the grid theta1 in [10, 30] deg, theta2 in [0, 20] deg for "
        "every link",
    ):
        MeasuredDeflection.from_csv(path)


def test_bad_rows_and_options(tmp_path):
    lines = small_readings_csv().splitlines()
    fields = lines[3].split(",")
    fields[READING_COLUMNS.index("x_gauge3_m") + 2] = "0.5"
    lines[3] = ",".join(fields)
    path = write_file(tmp_path, "\n".join(lines) + "\n")
    with raises_exactly(
        sf.MeasurementError,
        f"{path}: data row 2 (line 4), column 'x_gauge3_m': 0.5 must be strictly between 0 "
        "and length_m",
    ):
        MeasuredDeflection.from_csv(path)
    with raises_exactly(sf.ParameterError, "max_degree must be 1, 2 or 3, got 4"):
        MeasuredDeflection.from_csv(SHIPPED, max_degree=4)
    with raises_exactly(sf.ParameterError, "strain_noise must be > 0, got 0.0"):
        MeasuredDeflection.from_csv(SHIPPED, strain_noise=0.0)


def test_arm_must_match_the_readings(tmp_path):
    arm = sf.FlexibleArm.from_urdf(REPO / "urdf" / "semiflex_2dof.urdf", flexible_links=["link2"])
    with raises_exactly(
        sf.MeasurementError,
        f"{SHIPPED}: readings for links ['link1', 'link2'] and 2 joints do not match the arm's "
        "flexible links ['link2'] and joints ['joint1', 'joint2']",
    ):
        MeasuredDeflection.from_csv(SHIPPED, arm=arm)
