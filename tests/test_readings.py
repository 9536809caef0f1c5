"""Tests of semiflex_pin.paper.readings: raw-readings files, read and written."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import raises_exactly, small_readings_csv, write_file

import semiflex_pin as sf
from semiflex_pin.paper.gauges import simulate_readings
from semiflex_pin.paper.measured import MeasuredDeflection
from semiflex_pin.paper.readings import (
    NUMERIC_COLUMNS,
    Readings,
    read_readings,
    readings_csv_text,
    write_readings,
)


def test_missing_column(tmp_path):
    text = small_readings_csv().replace(",defl_gauge3_m,", ",defl_g3,")
    path = write_file(tmp_path, text)
    with raises_exactly(sf.MeasurementError, f"{path}: missing column 'defl_gauge3_m'"):
        MeasuredDeflection.from_csv(path)
    path = write_file(tmp_path, small_readings_csv().replace("theta2_deg", "theta3_deg"), "t.csv")
    with raises_exactly(sf.MeasurementError, f"{path}: missing column 'theta2_deg'"):
        read_readings(path)


def test_nan_names_the_row_and_the_column(tmp_path):
    lines = small_readings_csv().splitlines()
    fields = lines[4].split(",")
    fields[-1] = "nan"
    lines[4] = ",".join(fields)
    path = write_file(tmp_path, "\n".join(lines) + "\n")
    with raises_exactly(
        sf.MeasurementError,
        f"{path}: data row 3 (line 5), column 'defl_tip_m': nan is not a finite number",
    ):
        MeasuredDeflection.from_csv(path)
    fields[-1] = "abc"
    lines[4] = ",".join(fields)
    path = write_file(tmp_path, "\n".join(lines) + "\n", "b.csv")
    with raises_exactly(
        sf.MeasurementError,
        f"{path}: data row 3 (line 5), column 'defl_tip_m': 'abc' is not a number",
    ):
        read_readings(path)


def test_unreadable_and_empty_files(tmp_path):
    missing = tmp_path / "none.csv"
    with pytest.raises(sf.MeasurementError, match="^cannot read the measurement file"):
        read_readings(missing)
    empty = write_file(tmp_path, "# only a comment\n", "e.csv")
    with raises_exactly(sf.MeasurementError, f"{empty}: no header line"):
        read_readings(empty)


def test_csv_text_reads_back_exactly(tmp_path, rig_arm, sweep_theta):
    theta, link, cols = simulate_readings(
        rig_arm.deflection_model, sweep_theta[0][:5], sweep_theta[1][:5]
    )
    text = readings_csv_text(theta, link, cols, comment="made\nby a test", digits=17)
    path = write_readings(tmp_path / "x.csv", text)
    assert path == tmp_path / "x.csv"
    assert text.startswith("# made\n# by a test\ntheta1_deg,theta2_deg,load_kg,link,length_m,")
    back, direct = read_readings(path), Readings.from_columns(theta, link, cols)
    assert (back.source, back.name, len(back)) == ("made by a test", str(path), 10)
    assert back.lines.tolist() == list(range(4, 14))  # two comment lines and the header
    assert np.array_equal(back.theta_deg, theta) and back.link.tolist() == link.tolist()
    for col in NUMERIC_COLUMNS:  # 17 significant digits: every double reads back exactly
        assert np.array_equal(back.columns[col], direct.columns[col]), col
    labelled = readings_csv_text(theta, link, cols, comment="ignored", source="SYNTHETIC")
    assert read_readings(write_file(tmp_path, labelled, "s.csv")).source == "SYNTHETIC"
