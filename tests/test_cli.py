"""Tests of semiflex_pin.cli (parser and options): arm options, numbers, errors, warnings.

The commands' own tests are in test_cli_<group>.py, one per module of the subpackage."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from helpers import REFERENCE_URDF, UR5, cli_ur5, expected_fk

import semiflex_pin as sf
from semiflex_pin.cli import NEGATIVE_NUMBER, SAMPLE_DEFLECTION, build_parser, main
from semiflex_pin.spec import ArmSpec, parse_material, parse_section, robot_urdf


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


# ---------------------------------------------------------------------- negative numbers
NUMERIC_OPTIONS = [  # (argv, option's dest, expected values): every numeric option
    (["fk", "--theta", "-2e1", "-3.5E+1"], "theta", [-20.0, -35.0]),
    (
        ["fk", "--deflection", "2e-6", "-3e-4", "-8e-4", "1e-6", "-1.5e-4", "-5e-4"],
        "deflection",
        [2e-6, -3e-4, -8e-4, 1e-6, -1.5e-4, -5e-4],
    ),
    (["fk", "--theta", *["-1e1"] * 6, "--robot", "ur5"], "theta", [-10.0] * 6),
    (["fk", "--payload", "-1e-3"], "payload", -1e-3),
    (["view", "--theta", "-1e1", "-.5"], "theta", [-10.0, -0.5]),
    (["view", "--payload", "-1e-3"], "payload", -1e-3),
    (["view", "--exaggerate", "-1e2"], "exaggerate", -100.0),
    (["compensate", "--target", "6e-1", "-2e-1"], "target", [0.6, -0.2]),
    (["compensate", "--target", "4e-1", "-2e-1", "-3e-1"], "target", [0.4, -0.2, -0.3]),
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


def test_a_spec_file_is_the_same_arm_as_the_options(tmp_path, capsys):
    import json

    spec = {"robot": "ur5", "links": ["upper_arm_link", "forearm_link"], "tip": "tool0"}
    path = tmp_path / "ur5.json"
    path.write_text(json.dumps({**spec, "dofs": "spatial", "section": "tube:0.06,0.004"}))
    theta = ["--theta", "10", "-60", "80", "0", "30", "0", "--payload", "2"]
    assert main(["fk", *UR5, "--dofs", "spatial", "--section", "tube:0.06,0.004", *theta]) == 0
    by_options = capsys.readouterr().out
    assert main(["fk", "--spec", str(path), *theta]) == 0
    assert capsys.readouterr().out == by_options
    assert "beams: upper_arm_link, forearm_link: tube:0.06,0.004 aluminium (the default " in (
        by_options
    )
    # the options override the file: planar rows, steel forearm
    assert main(["fk", "--spec", str(path), "--dofs", "planar", "--material",
                 "forearm_link=steel", *theta]) == 0  # fmt: skip
    out = capsys.readouterr().out
    arm = cli_ur5("planar", sf.TubeSection(0.06, 0.004))
    arm.set_deflection_model(
        sf.BeamModel(
            arm,
            sf.TubeSection(0.06, 0.004),
            {"upper_arm_link": sf.Material.aluminium(), "forearm_link": sf.Material.steel()},
        )
    )
    theta_deg = [10.0, -60.0, 80.0, 0.0, 30.0, 0.0]
    eps = arm.deflection(np.radians(theta_deg), 2.0)
    beams = (  # the upper arm has no material of its own: the default
        "beams: upper_arm_link: tube:0.06,0.004 aluminium; forearm_link: tube:0.06,0.004 steel "
        "(the default material: no --material given)"
    )
    assert out == expected_fk(arm, "ur5", theta_deg, eps, payload=2.0, beams=beams)


@pytest.mark.parametrize(
    ("argv", "api"),
    [
        (["fk", "--robot", "ur6"], lambda: robot_urdf("ur6")),
        (["fk", "--section", "tub:0.05"], lambda: parse_section("tub:0.05")),
        (["fk", "--section", "circle:1e-80"], lambda: parse_section("circle:1e-80")),
        (["fk", "--section", "tube:0.05,1e-300"], lambda: parse_section("tube:0.05,1e-300")),
        (["fk", "--material", "1e-300,2700"], lambda: parse_material("1e-300,2700")),
        (["view", "--material", "forearm_link=1e9"], lambda: parse_material("1e9")),
        (["compensate", "--section", "tube:0.05,0.03"], lambda: parse_section("tube:0.05,0.03")),
        (["map", "--spec", "no-such.json"], lambda: ArmSpec.from_json("no-such.json")),
        (["fk", *UR5, "--dofs", "3d"], lambda: cli_ur5("3d")),
        (["fk", "--robot", "ur5", "--tip", "tool0", "--links", "forearm"],
         lambda: sf.FlexibleArm.from_urdf(robot_urdf("ur5"), ["forearm"], tip_frame="tool0")),
        (["fk", *UR5, "--section", "wrist_1_link=circle:0.02"],
         lambda: ArmSpec(robot="ur5", links=("upper_arm_link", "forearm_link"), tip="tool0",
                         sections={"wrist_1_link": sf.CircularSection(0.02)}).build()),
        (["fk", *UR5, "--theta", "0", "0"], lambda: cli_ur5().check_theta(np.zeros(2))),
        (["fk", *UR5, "--deflection", "0", "0"],
         lambda: cli_ur5("planar").check_deflection([0, 0])),
    ],
)  # fmt: skip
def test_arm_errors_exit_2_with_the_api_message(argv, api, capsys):
    with pytest.raises(sf.SemiflexError) as lib:
        api()
    assert main(argv) == 2
    assert capsys.readouterr().err == f"semiflex: error: {lib.value}\n"


def test_one_arm_source_at_a_time(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["fk", "--robot", "ur5", "--urdf", "x.urdf"])
    assert exc.value.code == 2
    assert "argument --urdf: not allowed with argument --robot" in capsys.readouterr().err


def test_the_docs_show_the_real_output_on_ur5(capsys):
    from helpers import REPO

    text = (REPO / "docs" / "robot.md").read_text()
    command = "semiflex fk --robot ur5 --links upper_arm_link forearm_link --tip tool0 --dofs "
    start = text.index(f"```console\n$ {command}")
    block = text[start:].split("```")[1].removeprefix("console\n$ ")
    line, shown = block.split("\n", 1)
    assert main(line.split()[1:]) == 0
    assert capsys.readouterr().out == shown


def test_warnings_print_as_one_line_each(capsys):
    arm = sf.load_reference_arm()
    eps = [[0.0, 0.0, 0.2], [0.0, 0.0, 0.0]]
    with pytest.warns(sf.LinearizationWarning) as caught:
        arm.forward_kinematics(np.radians([20.0, 30.0]), eps, linearized=True)
    for _ in range(2):  # the linearised FK warns (not the exact one): one line, every run
        assert main(["fk", "--deflection", "0", "0", "0.2", "0", "0", "0"]) == 0
        assert capsys.readouterr().err == f"semiflex: warning: {caught[0].message}\n"


def test_a_closed_pipe_ends_quietly():
    import os

    read, write = os.pipe()
    os.close(read)  # nobody reads: the first write fails with EPIPE
    try:
        result = subprocess.run(
            [sys.executable, "-m", "semiflex_pin.cli", "fk"], stdout=write, stderr=subprocess.PIPE
        )
    finally:
        os.close(write)
    assert (result.returncode, result.stderr) == (141, b"")


def test_nonlinear_in_a_spec_file_is_the_option(tmp_path, capsys):
    import json

    path = tmp_path / "ref.json"
    urdf = str(REFERENCE_URDF)
    path.write_text(json.dumps({"urdf": urdf, "tip": "tip", "nonlinear": True, "segments": 3}))
    assert main(["fk", "--spec", str(path), "--payload", "1"]) == 0
    by_file = capsys.readouterr().out
    argv = ["fk", "--urdf", urdf, "--tip", "tip", "--nonlinear", "--segments", "3"]
    assert main([*argv, "--payload", "1"]) == 0
    assert capsys.readouterr().out == by_file
    assert ", nonlinear (3 segments per link)" in by_file


@pytest.mark.parametrize(
    ("argv", "api"),
    [
        (["fk", "--nonlinear", "--segments", "0"],
         lambda: ArmSpec(nonlinear=True, segments=0)),
        (["fk", "--nonlinear", "--segments", "2.5"],
         lambda: ArmSpec(nonlinear=True, segments=2.5)),
        (["view", "--segments", "4"], lambda: ArmSpec(segments=4)),
        (["fk", *UR5, "--nonlinear"],
         lambda: ArmSpec(robot="ur5", links=("upper_arm_link", "forearm_link"), tip="tool0",
                         nonlinear=True).build()),
        (["map", "--workers", "0", "--resolution", "2"],
         lambda: sf.error_map(sf.load_reference_arm(), resolution=2, workers=0)),
        (["map", "--workers", "two", "--resolution", "2"],
         lambda: sf.error_map(sf.load_reference_arm(), resolution=2, workers="two")),
    ],
)  # fmt: skip
def test_nonlinear_and_workers_errors_exit_2_with_the_api_message(argv, api, tmp_path, capsys):
    with pytest.raises(sf.SemiflexError) as lib:
        api()
    assert main([*argv, *(["--out", str(tmp_path / "m")] if argv[0] == "map" else [])]) == 2
    assert capsys.readouterr().err == f"semiflex: error: {lib.value}\n"


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--section", "link1=circle:0.05", "--section", "link2=circle:0.04",
          "--section", "link1=circle:0.03"],
         "--section is given twice for link 'link1': 'link1=circle:0.05' and "
         "'link1=circle:0.03'; give it once"),
        (["--material", "steel", "--material", "link1=steel", "--material", "aluminium"],
         "--material is given twice for every link (no LINK=): 'steel' and 'aluminium'; give "
         "it once"),
    ],
)  # fmt: skip
def test_a_repeated_section_or_material_is_refused_not_last_wins(argv, message, capsys):
    assert main(["fk", *argv]) == 2
    assert capsys.readouterr().err == f"semiflex: error: {message}\n"


def test_a_spec_files_link_section_may_be_overridden_once_by_the_options(tmp_path, capsys):
    spec = tmp_path / "arm.json"
    links = [{"name": "link2", "section": "circle:0.05"}]
    spec.write_text(json.dumps({"urdf": str(REFERENCE_URDF), "links": links}))
    assert main(["fk", "--spec", str(spec), "--section", "link2=circle:0.04"]) == 0
    assert "link2: circle:0.04 " in capsys.readouterr().out


# ---------------------------------------------------------------------- SIGTERM (issue 19)
#: Run the CLI with ``Path.write_text`` pausing once a staging folder holds a file, so that
#: the test can send a signal while the result set is half written.
#: The CLI, paused once its staging folder exists. Ctrl-C's default is set explicitly: a
#: shell without job control starts its background jobs with SIGINT ignored (SigIgn bit 2),
#: which their children inherit, and Python then leaves it ignored; the suite run that way
#: (a CI job launched with &) would otherwise see the CLI ignore the test's SIGINT.
PAUSED_CLI = """
import pathlib, signal, sys, time
signal.signal(signal.SIGINT, signal.default_int_handler)
write = pathlib.Path.write_text
def paused(self, *args, **kwargs):
    count = write(self, *args, **kwargs)
    if ".semiflex-" in str(self):
        print("staged", flush=True)
        time.sleep(120)
    return count
pathlib.Path.write_text = paused
from semiflex_pin.cli import main
sys.exit(main(sys.argv[1:]))
"""


@pytest.mark.parametrize(
    "argv", [["map", "--resolution", "3"], ["reproduce", "--quiet"]], ids=["map", "reproduce"]
)
@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM", "SIGINT"])
def test_a_killed_run_removes_its_staging_folder(argv, signum, tmp_path):
    out = tmp_path / "results"
    stale = tmp_path / ".results.semiflex-0123abcd"  # left by a version without the pid
    stale.mkdir()
    (stale / "error_map.npy").write_bytes(b"x" * 1000)
    run = subprocess.Popen(
        [sys.executable, "-c", PAUSED_CLI, *argv, "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=Path(__file__).resolve().parents[1],
    )
    try:
        assert run.stdout.readline() == "staged\n"
        assert not stale.exists()  # the stale folder of the same output went first
        (staging,) = [p for p in tmp_path.iterdir() if p.name.startswith(".results.semiflex-")]
        assert staging.name.startswith(f".results.semiflex-{run.pid}-")
        run.send_signal(signum)
        _, err = run.communicate(timeout=60)
    finally:
        run.kill()
    if signum == signal.SIGTERM:
        assert (run.returncode, err) == (143, "semiflex: terminated\n")
    else:
        assert (run.returncode, err) == (130, "semiflex: interrupted\n")
    assert sorted(p.name for p in tmp_path.iterdir()) == []  # no staging folder, no output


def test_a_running_runs_staging_folder_and_a_previous_set_are_kept(tmp_path):
    from semiflex_pin.files import atomic_output_dir, remove_stale_staging

    out = tmp_path / "results"
    mine = tmp_path / f".results.semiflex-{os.getpid()}-0123abcd"  # a live process's
    dead = tmp_path / ".results.semiflex-999999999-0123abcd"  # no such process
    old = tmp_path / ".results.semiflex-999999999-0123abcd.old"  # a set renamed aside
    other = tmp_path / ".other.semiflex-999999999-0123abcd"  # another output's
    for folder in (mine, dead, old, other):
        folder.mkdir()
    assert remove_stale_staging(out) == [dead]
    with atomic_output_dir(out, ["a.txt"]) as staging:
        staging.path("a.txt").write_text("a")
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        [mine.name, old.name, other.name, "results"]
    )
