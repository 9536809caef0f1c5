"""Tests of semiflex_pin.cli: the core subcommands, their output and exit codes."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pinocchio as pin
import pytest
from helpers import REFERENCE_URDF, assert_close

import semiflex_pin as sf
from semiflex_pin import closed_forms as cf
from semiflex_pin.cli import NEGATIVE_NUMBER, SAMPLE_DEFLECTION, build_parser, main


def test_fk_prints_exact_and_linearised_pose(capsys, arm):
    assert main(["fk"]) == 0
    out = capsys.readouterr().out
    theta = np.radians([20.0, 30.0])
    eps = np.array(SAMPLE_DEFLECTION)
    exact = cf.planar_two_link_pose(theta, eps, [0.5, 0.4])
    lin = cf.planar_two_link_position_linearized(theta, eps, [0.5, 0.4])
    assert f"{exact[0, 3]: .12f}" in out and f"{lin[1]: .12f}" in out
    assert f"dpx = {lin[0] - exact[0, 3]:.3e} m" in out


def test_fk_with_options(capsys):
    assert main(["fk", "--theta", "0", "0", "--deflection", "0", "0", "0", "0", "0", "0"]) == 0
    assert "  [ 1.000000000000   0.000000000000   0.000000000000   0.900000000000]" in (
        capsys.readouterr().out
    )


def test_extend_writes_a_loadable_urdf(tmp_path, capsys):
    out = tmp_path / "ext.urdf"
    assert main(["extend", str(REFERENCE_URDF), "-o", str(out), "--dofs", "spatial"]) == 0
    assert "link1: link1_dx, link1_dy, link1_dz, link1_dphi, link1_dbeta, link1_dpsi" in (
        capsys.readouterr().out
    )
    assert pin.buildModelFromUrdf(str(out)).nq == 14


def test_extend_links_option(tmp_path):
    out = tmp_path / "ext.urdf"
    assert main(["extend", str(REFERENCE_URDF), "-o", str(out), "--links", "link2"]) == 0
    arm = sf.FlexibleArm.from_urdf(REFERENCE_URDF, flexible_links=["link2"])
    assert pin.buildModelFromUrdf(str(out)).nq == arm.model.nq == 5


def test_errors_exit_2_with_one_line(tmp_path, capsys):
    assert main(["extend", str(tmp_path / "no.urdf"), "-o", str(tmp_path / "o.urdf")]) == 2
    err = capsys.readouterr().err
    assert err == f"semiflex: error: URDF file not found: '{tmp_path / 'no.urdf'}'\n"
    assert main(["extend", str(REFERENCE_URDF), "-o", str(tmp_path / "o.urdf"), "--dofs", "x"]) == 2
    assert capsys.readouterr().err == (
        "semiflex: error: dofs must be 'planar' or 'spatial', got 'x'\n"
    )


def test_unwritable_output(tmp_path, capsys):
    target = tmp_path / "missing_dir" / "o.urdf"
    assert main(["extend", str(REFERENCE_URDF), "-o", str(target)]) == 2
    assert capsys.readouterr().err.startswith(f"semiflex: error: cannot write URDF to '{target}'")


def test_console_script_and_usage_errors():
    result = subprocess.run(
        [sys.executable, "-m", "semiflex_pin.cli", "fk", "--theta", "1"],
        capture_output=True,
        text=True,
    )
    assert result.returncode == 2  # one angle per joint: the API's message
    assert result.stderr == (
        "semiflex: error: theta must have shape (2,) [rad], one per joint of "
        "('joint1', 'joint2'), got shape (1,)\n"
    )
    result = subprocess.run(
        [sys.executable, "-m", "semiflex_pin.cli", "fk", "--payload"],
        capture_output=True,
        text=True,
    )
    assert result.returncode == 2
    assert "semiflex fk: error: argument --payload: expected one argument" in result.stderr
    result = subprocess.run(
        [sys.executable, "-m", "semiflex_pin.cli", "--help"], capture_output=True, text=True
    )
    assert result.returncode == 0 and "extend" in result.stdout


def test_fk_deflection_is_the_documented_sample(arm):
    T = arm.forward_kinematics(np.radians([20.0, 30.0]), SAMPLE_DEFLECTION)
    assert_close(T, cf.planar_two_link_pose(np.radians([20, 30]), SAMPLE_DEFLECTION, [0.5, 0.4]))


def test_verify_paper_json(capsys):
    import json

    assert main(["verify-paper", "--json"]) == 0
    entries = json.loads(capsys.readouterr().out)
    verdict = {}
    for e in entries:
        verdict.setdefault(e["equation"], []).append(e["matches"])
    assert all(verdict["53"]) and all(verdict["57"]) and not all(verdict["45"])


def test_verify_paper_table(capsys):
    assert main(["verify-paper"]) == 0
    out = capsys.readouterr().out
    assert "45" in out and "NO" in out


# ---------------------------------------------------------------------- negative numbers
NUMERIC_OPTIONS = [  # (argv, option's dest, expected values): every numeric option
    (["fk", "--theta", "-2e1", "-3.5E+1"], "theta", [-20.0, -35.0]),
    (
        ["fk", "--deflection", "2e-6", "-3e-4", "-8e-4", "1e-6", "-1.5e-4", "-5e-4"],
        "deflection",
        [2e-6, -3e-4, -8e-4, 1e-6, -1.5e-4, -5e-4],
    ),
    (["view", "--theta", "-1e1", "-.5"], "theta", [-10.0, -0.5]),
    (["view", "--payload", "-1e-3"], "payload", -1e-3),
    (["view", "--exaggerate", "-1e2"], "exaggerate", -100.0),
    (["compensate", "--target", "6e-1", "-2e-1"], "target", [0.6, -0.2]),
    (["compensate", "--payload", "-3e0"], "payload", -3.0),
    (["compensate", "--theta0", "-4.5e1", "-1_0"], "theta0", [-45.0, -10.0]),
    (["map", "--payload", "-1e-3"], "payload", -1e-3),
    (["map", "--resolution", "-5"], "resolution", -5),
    (["reproduce", "--theta1-offset", "-4e1"], "theta1_offset", -40.0),
    (["reproduce", "--payloads", "1", "-2e0", "-inf"], "payloads", [1.0, -2.0, float("-inf")]),
    (["bench", "--size", "-1"], "size", -1),
    (["bench", "--repeats", "-7"], "repeats", -7),
]


@pytest.mark.parametrize("argv, dest, expected", NUMERIC_OPTIONS, ids=lambda v: str(v))
def test_negative_numbers_in_any_notation_are_values(argv, dest, expected):
    assert getattr(build_parser().parse_args(argv), dest) == expected


def test_fk_takes_its_own_sample_in_scientific_notation(capsys):
    assert main(["fk"]) == 0
    default = capsys.readouterr().out
    sample = [f"{v:g}" for row in SAMPLE_DEFLECTION for v in row]
    assert sample == ["2e-06", "-0.0003", "-0.0008", "1e-06", "-0.00015", "-0.0005"]
    assert main(["fk", "--deflection", "2e-6", "-3e-4", "-8e-4", "1e-6", "-1.5e-4", "-5e-4"]) == 0
    assert capsys.readouterr().out == default


def test_negative_payload_in_scientific_notation_gets_the_library_message(capsys):
    assert main(["compensate", "--payload", "-3e0"]) == 2
    with pytest.raises(sf.ParameterError) as lib:
        sf.load_reference_arm().solve_ik([0.6, 0.3], payload=-3.0)
    assert capsys.readouterr().err == f"semiflex: error: {lib.value}\n"


@pytest.mark.parametrize("text", ["-3e-4", "-1.5E+2", "-.5", "-5.", "-1_000", "-inf", "-NaN"])
def test_negative_number_pattern_takes_what_float_reads(text):
    assert NEGATIVE_NUMBER.match(text) and float(text) < 0 or text.lower() == "-nan"


@pytest.mark.parametrize("text", ["-h", "--theta", "-1e", "-e3", "-1x", "-", "-_1", "-1e3.5"])
def test_negative_number_pattern_leaves_options_alone(text):
    assert not NEGATIVE_NUMBER.match(text)
