"""Tests of semiflex_pin.measured: readings to deflection (eq 59, 60), fits, interpolation."""

from __future__ import annotations

import importlib.util
import math

import numpy as np
import pytest
from helpers import REPO, assert_close, raises_exactly

import semiflex_pin as sf
from semiflex_pin.deflection import beam_compliance
from semiflex_pin.paper import measured as ms
from semiflex_pin.paper.experiment import arm_for_rig
from semiflex_pin.paper.rig import ReferenceRig
from semiflex_pin.paper.sweep import paper_sweep

SHIPPED = REPO / "urdf" / "semiflex_2dof_synthetic_readings.csv"


def _generator():
    path = REPO / "examples" / "make_synthetic_readings.py"
    spec = importlib.util.spec_from_file_location("make_synthetic_readings", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


GEN = _generator()


@pytest.fixture(scope="module")
def rig_arm():
    return arm_for_rig(ReferenceRig.from_json())


@pytest.fixture(scope="module")
def sweep_theta():
    sweep = paper_sweep()
    return np.stack([sweep.theta1_deg, sweep.theta2_deg], axis=-1), sweep.load_kg


@pytest.fixture(scope="module")
def shipped():
    return ms.MeasuredDeflection.from_csv(SHIPPED)


@pytest.fixture(scope="module")
def noiseless(rig_arm, sweep_theta):
    """Noise-free readings of the shipped layout, and their per-row deflections."""
    theta, link, cols = ms.simulate_readings(
        rig_arm.deflection_model, *sweep_theta, layout=GEN.LAYOUT
    )
    readings = ms.Readings.from_columns(theta, link, cols)
    return readings, ms.deflection_from_readings(readings).reshape(-1, 2, 3)


def _write(tmp_path, text, name="r.csv"):
    path = tmp_path / name
    path.write_text(text)
    return path


def _small_csv(
    loads=(0.0, 1.0, 2.0), thetas=((10.0, 0.0), (10.0, 20.0), (30.0, 0.0), (30.0, 20.0))
):
    """A tiny readings file: linear in the load, deflections known in closed form."""
    header = ["theta1_deg", "theta2_deg", *ms.READING_COLUMNS]
    lines = ["# test readings", ",".join(header)]
    for t1, t2 in thetas:
        for load in loads:
            for link, length in (("link1", 0.5), ("link2", 0.4)):
                tip = -1e-4 * (1 + load) * (1 + t1 / 100 + t2 / 1000)
                g3 = 0.5 * tip
                strain = 1e-6 * (load + 1)
                row = [t1, t2, load, link, length, 0.25 * length, 0.75 * length, 0.8 * length]
                row += [strain + 5e-6, strain - 5e-6, strain + 2e-6, strain - 2e-6, g3, tip]
                lines.append(",".join(str(v) for v in row))
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------------- beam mechanics
def test_cantilever_readings_match_the_compliance_formulas():
    rng = np.random.default_rng(0)
    section = sf.RectangularSection(width=0.04, height=0.03)
    material = sf.Material.aluminium()
    L = 0.45
    EA = material.youngs_modulus * section.area
    EI = material.youngs_modulus * section.iz
    C, D = beam_compliance(L, section, material)
    for _ in range(5):
        tip = rng.normal(size=3) * (10.0, 10.0, 5.0)
        q = rng.normal(size=2) * 20.0
        up, low, v = ms.cantilever_readings(
            tip, q, L, EA, EI, 0.015, (0.25 * L, 0.75 * L), (L - 1e-4, L, L + 1e-4)
        )
        # tip deflection and slope: the compliance of the beam model
        assert v[1] == pytest.approx(C[1, 1] * tip[1] + C[1, 5] * tip[2] + D[1, 1] * q[1])
        slope = (v[2] - v[0]) / 2e-4  # v is a cubic/quartic: the central difference is exact
        expected = C[5, 1] * tip[1] + C[5, 5] * tip[2] + D[5, 1] * q[1]
        assert slope == pytest.approx(expected, rel=1e-6)
        # eq (60): mean strain of stations symmetric about mid-span times L is the elongation
        assert np.mean([up, low]) * L == pytest.approx(C[0, 0] * tip[0] + D[0, 0] * q[0])
        # bending: the surfaces differ by 2·M·c/EI, M = Mz + Fy (L − x) + qy (L − x)²/2
        x = np.array([0.25 * L, 0.75 * L])
        moment = tip[2] + tip[1] * (L - x) + q[1] * (L - x) ** 2 / 2
        assert_close(low - up, 2 * moment * 0.015 / EI, atol=1e-18, rtol=1e-12)


@pytest.mark.parametrize("xi", [0.5, 0.8])
def test_eq59_chord_slope_under_a_tip_force_and_a_tip_moment(xi):
    L, EI = 0.4, 1.0e3
    _, _, v_force = ms.cantilever_readings(
        (0, 5.0, 0), (0, 0), L, 1e8, EI, 0.01, (0.1,), (xi * L, L)
    )
    _, _, v_moment = ms.cantilever_readings(
        (0, 0, 2.0), (0, 0), L, 1e8, EI, 0.01, (0.1,), (xi * L, L)
    )
    chord_force = (v_force[1] - v_force[0]) / ((1 - xi) * L)
    chord_moment = (v_moment[1] - v_moment[0]) / ((1 - xi) * L)
    # tip slopes PL²/2EI and ML/EI; chord/tip = 1 − (1 − ξ)²/3 and (1 + ξ)/2
    assert chord_force / (5.0 * L**2 / (2 * EI)) == pytest.approx(1 - (1 - xi) ** 2 / 3)
    assert chord_moment / (2.0 * L / EI) == pytest.approx((1 + xi) / 2)


# ---------------------------------------------------------------------- readings
def test_generator_reproduces_the_shipped_file_exactly():
    assert GEN.make_readings_text() == SHIPPED.read_text()


def test_generator_writes_where_it_is_told(tmp_path):
    out = GEN.main(["--out", str(tmp_path / "x.csv"), "--seed", "3"])
    assert out == tmp_path / "x.csv"
    assert out.read_text() == GEN.make_readings_text(seed=3) != SHIPPED.read_text()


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
    text = _small_csv(loads=(0.0, 1.0, 2.0, 3.0))
    linear = ms.MeasuredDeflection.from_csv(_write(tmp_path, text))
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
    quad = ms.MeasuredDeflection.from_csv(_write(tmp_path, "\n".join(out) + "\n", "q.csv"))
    assert quad.degree_counts["dy"] == {2: 8}
    assert quad.degree_counts["dx"] == {1: 8}
    assert quad.degrees.shape == (2, 2, 2, 3)
    p = 1.7
    got = quad(np.radians([10.0, 0.0]), p)
    assert got[0, 1] == pytest.approx(-1e-4 * (1 + p) * 1.1 - 1e-4 * p**2, rel=1e-9)


def test_shipped_fits_are_linear_like_the_beam_model(shipped):
    assert shipped.degree_counts == {"dx": {1: 240}, "dy": {1: 240}, "dphi": {1: 240}}


def test_interpolation_is_bilinear_between_grid_points(tmp_path):
    model = ms.MeasuredDeflection.from_csv(_write(tmp_path, _small_csv()))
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
    model = ms.MeasuredDeflection.from_csv(SHIPPED, arm=arm)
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
    with raises_exactly(sf.ParameterError, "workers must be None or an integer >= 1, got 0"):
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


def test_missing_column(tmp_path):
    text = _small_csv().replace(",defl_gauge3_m,", ",defl_g3,")
    path = _write(tmp_path, text)
    with raises_exactly(sf.MeasurementError, f"{path}: missing column 'defl_gauge3_m'"):
        ms.MeasuredDeflection.from_csv(path)
    path = _write(tmp_path, _small_csv().replace("theta2_deg", "theta3_deg"), "t.csv")
    with raises_exactly(sf.MeasurementError, f"{path}: missing column 'theta2_deg'"):
        ms.read_readings(path)


def test_nan_names_the_row_and_the_column(tmp_path):
    lines = _small_csv().splitlines()
    fields = lines[4].split(",")
    fields[-1] = "nan"
    lines[4] = ",".join(fields)
    path = _write(tmp_path, "\n".join(lines) + "\n")
    with raises_exactly(
        sf.MeasurementError,
        f"{path}: data row 3 (line 5), column 'defl_tip_m': nan is not a finite number",
    ):
        ms.MeasuredDeflection.from_csv(path)
    fields[-1] = "abc"
    lines[4] = ",".join(fields)
    path = _write(tmp_path, "\n".join(lines) + "\n", "b.csv")
    with raises_exactly(
        sf.MeasurementError,
        f"{path}: data row 3 (line 5), column 'defl_tip_m': 'abc' is not a number",
    ):
        ms.read_readings(path)


def test_fewer_than_two_payloads(tmp_path):
    path = _write(tmp_path, _small_csv(loads=(2.0,)))
    with raises_exactly(
        sf.MeasurementError,
        f"{path}: configuration theta = (10, 0) deg, link 'link1' has readings at 1 payload "
        "(2 kg); at least two payloads are needed to fit the load-deflection relation",
    ):
        ms.MeasuredDeflection.from_csv(path)


def test_configurations_must_fill_the_grid(tmp_path):
    path = _write(tmp_path, _small_csv(thetas=((10.0, 0.0), (10.0, 20.0), (30.0, 0.0))))
    with raises_exactly(
        sf.MeasurementError,
        f"{path}: configuration theta = (30, 20) deg has no readings for link 'link1': the "
        "configurations must fill the grid theta1 in [10, 30] deg, theta2 in [0, 20] deg for "
        "every link",
    ):
        ms.MeasuredDeflection.from_csv(path)


def test_bad_rows_and_files(tmp_path):
    lines = _small_csv().splitlines()
    fields = lines[3].split(",")
    fields[ms.READING_COLUMNS.index("x_gauge3_m") + 2] = "0.5"
    lines[3] = ",".join(fields)
    path = _write(tmp_path, "\n".join(lines) + "\n")
    with raises_exactly(
        sf.MeasurementError,
        f"{path}: data row 2 (line 4), column 'x_gauge3_m': 0.5 must be strictly between 0 "
        "and length_m",
    ):
        ms.MeasuredDeflection.from_csv(path)
    missing = tmp_path / "none.csv"
    with pytest.raises(sf.MeasurementError, match="^cannot read the measurement file"):
        ms.read_readings(missing)
    empty = _write(tmp_path, "# only a comment\n", "e.csv")
    with raises_exactly(sf.MeasurementError, f"{empty}: no header line"):
        ms.read_readings(empty)
    with raises_exactly(sf.ParameterError, "max_degree must be 1, 2 or 3, got 4"):
        ms.MeasuredDeflection.from_csv(SHIPPED, max_degree=4)
    with raises_exactly(sf.ParameterError, "strain_noise must be > 0, got 0.0"):
        ms.MeasuredDeflection.from_csv(SHIPPED, strain_noise=0.0)


def test_arm_must_match_the_readings(tmp_path):
    arm = sf.FlexibleArm.from_urdf(REPO / "urdf" / "semiflex_2dof.urdf", flexible_links=["link2"])
    with raises_exactly(
        sf.MeasurementError,
        f"{SHIPPED}: readings for links ['link1', 'link2'] and 2 joints do not match the arm's "
        "flexible links ['link2'] and joints ['joint1', 'joint2']",
    ):
        ms.MeasuredDeflection.from_csv(SHIPPED, arm=arm)


def test_simulate_readings_rejects_noise_without_a_generator(rig_arm):
    with raises_exactly(
        sf.ParameterError,
        "noise needs a random generator: pass rng=np.random.default_rng(seed)",
    ):
        ms.simulate_readings(rig_arm.deflection_model, [[50.0, 0.0]], [1.0], strain_noise=1e-6)


def test_simulate_readings_rejects_a_nonlinear_beam_model(rig_arm):
    beam = ReferenceRig.from_json().beam_model(rig_arm, nonlinear=True, segments=2)
    with raises_exactly(
        sf.ParameterError, "simulate_readings needs a linear beam model, got nonlinear=True"
    ):
        ms.simulate_readings(beam, [[50.0, 0.0]], [1.0])
