"""Tests of semiflex_pin.paper.experiment and ``semiflex reproduce``: calibration, outputs."""

from __future__ import annotations

import json
import os
import shutil

import numpy as np
import pytest
from helpers import REPO, assert_close, raises_exactly

import semiflex_pin as sf
from semiflex_pin.cli import main
from semiflex_pin.paper import experiment as ex
from semiflex_pin.paper import figures
from semiflex_pin.paper import sweep as sw
from semiflex_pin.paper.rig import ReferenceRig

RIG_JSON = REPO / "urdf" / "semiflex_2dof_rig.json"


@pytest.fixture(scope="module")
def cli_run(tmp_path_factory):
    """One full ``semiflex reproduce --quiet`` run, shared by the tests that read its files."""
    out = tmp_path_factory.mktemp("reproduce") / "results"
    assert main(["reproduce", "--out", str(out), "--quiet"]) == 0
    return out


@pytest.fixture(scope="module")
def table(cli_run):
    text = (cli_run / "sweep.csv").read_text()
    header = text.splitlines()[0].split(",")
    data = np.loadtxt(cli_run / "sweep.csv", delimiter=",", skiprows=1)
    return header, data


@pytest.fixture
def no_figures(monkeypatch):
    """Skip the (slow) figures for tests about the table and the errors."""
    monkeypatch.setattr(ex, "write_figures", lambda result, out_dir: [])


def _rig_file(tmp_path, **changes):
    raw = json.loads(RIG_JSON.read_text())
    for key, value in changes.items():
        if key in ("youngs_modulus", "density"):
            raw["material"][key] = value
        elif key in ("width", "height"):
            raw["section"][key] = value
        elif key == "length":
            raw["links"][1]["length"] = value
    path = tmp_path / "rig.json"
    path.write_text(json.dumps(raw))
    return path


# ---------------------------------------------------------------------- sweep
def test_sweep_csv_has_exactly_the_columns(table):
    header, data = table
    assert tuple(header) == sw.SWEEP_COLUMNS == (
        "theta1_deg", "theta2_deg", "load_kg", "dx1", "dy1", "dphi1", "dx2", "dy2", "dphi2",
        "px_exact", "py_exact", "px_lin", "py_lin", "dpx", "dpy",
    )  # fmt: skip
    assert data.shape == (480, 15)


def test_every_row_agrees_with_the_arm(table):
    """Each row recomputed from its own columns by forward_kinematics and deflection."""
    header, data = table
    arm = sf.load_reference_arm()
    col = {name: data[:, i] for i, name in enumerate(header)}
    for r in range(len(data)):
        theta = np.radians([col["theta1_deg"][r], col["theta2_deg"][r]])
        eps = np.array([[col[f"{q}{i}"][r] for q in ("dx", "dy", "dphi")] for i in (1, 2)])
        assert_close(eps, arm.deflection(theta, col["load_kg"][r]), atol=1e-18, rtol=1e-12)
        exact = arm.forward_kinematics(theta, eps)[:2, 3]
        lin = arm.forward_kinematics(theta, eps, linearized=True)[:2, 3]
        assert_close([col["px_exact"][r], col["py_exact"][r]], exact, atol=0)
        assert_close([col["px_lin"][r], col["py_lin"][r]], lin, atol=0)
        assert col["dpx"][r] == lin[0] - exact[0]
        assert col["dpy"][r] == lin[1] - exact[1]


def test_reproduce_with_the_nonlinear_model(tmp_path, capsys, no_figures):
    out = tmp_path / "nl"
    argv = ["reproduce", "--out", str(out), "--deflection", "nonlinear", "--segments", "4"]
    assert main([*argv, "--workers", "2", "--payloads", "0", "3"]) == 0
    printed = capsys.readouterr().out.splitlines()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["deflection_source"] == "nonlinear" and summary["segments"] == 4
    # independently: the sweep's configurations through the rig's two models
    rig = ReferenceRig.from_json()
    arm = ex.arm_for_rig(rig)
    base = sw.paper_sweep()
    first = base.load_kg == 0
    sweep = sw.Sweep(
        np.tile(base.theta1_deg[first], 2),
        np.tile(base.theta2_deg[first], 2),
        np.repeat([0.0, 3.0], first.sum()),
    )
    lin = sf.run_sweep(arm, sweep)
    nl = sf.run_sweep(arm, sweep, rig.beam_model(arm, nonlinear=True, segments=4))
    assert summary["max_abs_dpx_m"] == nl.max_abs_dpx
    assert summary["max_abs_dpy_m"] == nl.max_abs_dpy
    assert summary["linear_max_abs_dpx_m"] == lin.max_abs_dpx
    assert summary["linear_max_abs_dpy_m"] == lin.max_abs_dpy
    assert nl.max_abs_dpx != lin.max_abs_dpx  # the models differ, within 1 % at the rig's loads
    assert abs(nl.max_abs_dpx / lin.max_abs_dpx - 1) < 1e-2
    assert printed[0] == (
        f"paper's sweep: {len(sweep)} configurations, deflection from the nonlinear beam "
        "model (4 segments per link), bar height 46.31 mm, theta1 = printed angle +40 deg"
    )
    assert printed[1] == (
        f"max |dpx| = {nl.max_abs_dpx:.3e} m   paper 6.3e-08 m   ratio "
        f"{nl.max_abs_dpx / sw.PAPER_MAX_DPX:.3f}   linear beam model {lin.max_abs_dpx:.3e} m"
    )
    assert printed[2].endswith(f"   linear beam model {lin.max_abs_dpy:.3e} m")
    data = np.loadtxt(out / "sweep.csv", delimiter=",", skiprows=1)
    assert_close(data[:, -2], nl.columns["dpx"], atol=0)


# ---------------------------------------------------------------------- calibration
def test_calibrated_height_reproduces_the_papers_max_dpx(cli_run):
    summary = json.loads((cli_run / "summary.json").read_text())
    assert summary["bar_height_m"] == ReferenceRig.from_json().height
    assert abs(summary["max_abs_dpx_m"] / sw.PAPER_MAX_DPX - 1) < 0.05
    assert summary["ratio_dpx"] == summary["max_abs_dpx_m"] / 6.3e-8
    assert summary["ratio_dpy"] == summary["max_abs_dpy_m"] / 2.9e-8
    assert summary["paper_max_abs_dpx_m"] == 6.3e-8 and summary["paper_max_abs_dpy_m"] == 2.9e-8
    assert (summary["deflection_source"], summary["theta1_offset_deg"]) == ("beam", 40.0)


@pytest.mark.filterwarnings("error::semiflex_pin.BeamRangeWarning")  # not for the trial bars
def test_calibrate_height_finds_the_shipped_height():
    cal = sf.calibrate_height()
    assert cal.max_abs_dpx == pytest.approx(sw.PAPER_MAX_DPX, rel=1e-4)
    assert cal.height == pytest.approx(ReferenceRig.from_json().height, abs=1e-5)
    # max |dpx| falls with the height (stiffer bars): the root is unique in the bracket
    lower = ex.sweep_for_height(0.9 * cal.height).max_abs_dpx
    upper = ex.sweep_for_height(1.1 * cal.height).max_abs_dpx
    assert lower > sw.PAPER_MAX_DPX > upper


def test_calibration_rebuilds_masses_with_the_height():
    rig = ReferenceRig.from_json()
    from dataclasses import replace

    for h in (0.02, 0.05):
        arm = ex.arm_for_rig(replace(rig, height=h))
        beam = arm.deflection_model
        assert_close(beam.link_masses, [2700 * 0.04 * h * 0.5, 2700 * 0.04 * h * 0.4], rtol=1e-12)
        assert beam.sections["link1"].height == h


def test_calibrate_height_errors():
    with raises_exactly(sf.ParameterError, "target must be > 0 [m], got 0.0"):
        sf.calibrate_height(target=0.0)
    with pytest.raises(sf.ParameterError, match=r"^no bar height in \[0.01, 0.02\] m gives"):
        sf.calibrate_height(bracket=(0.01, 0.02))


def test_write_rig_height_changes_only_the_height(tmp_path):
    path = tmp_path / "rig.json"
    shutil.copy(RIG_JSON, path)
    ex.write_rig_height(0.0321, path)
    before, after = RIG_JSON.read_text().splitlines(), path.read_text().splitlines()
    changed = [(a, b) for a, b in zip(before, after) if a != b]
    assert len(before) == len(after) and len(changed) == 1
    assert '"height": 0.0321' in changed[0][1]
    assert ReferenceRig.from_json(path).height == 0.0321


# ---------------------------------------------------------------------- reproduce
def test_reproduce_writes_every_file(cli_run):
    names = sorted(p.name for p in cli_run.iterdir())
    assert names == sorted(["sweep.csv", "summary.json", *figures.FIGURES])
    for name in figures.FIGURES:
        assert (cli_run / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_cli_prints_the_maxima_beside_the_papers(tmp_path, capsys, no_figures):
    assert main(["reproduce", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert f"max |dpx| = {summary['max_abs_dpx_m']:.3e} m   paper 6.3e-08 m" in out
    assert f"max |dpy| = {summary['max_abs_dpy_m']:.3e} m   paper 2.9e-08 m" in out
    assert f"wrote 2 files to {tmp_path}/: sweep.csv, summary.json" in out


def test_measured_source_and_other_options(tmp_path, capsys, no_figures):
    args = ["reproduce", "--out", str(tmp_path), "--deflection", "measured", "--quiet"]
    assert main(args) == 0
    assert capsys.readouterr() == ("", "")
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["deflection_source"] == "measured"
    assert summary["readings_source"] == "SYNTHETIC"
    assert summary["fit_degrees"] == {"dx": {"1": 240}, "dy": {"1": 240}, "dphi": {"1": 240}}
    # the paper's method (chord slope of eq 59) gives a smaller max |dpx| than the beam model
    assert 0.8 < summary["ratio_dpx"] < 1.0
    args = ["reproduce", "--out", str(tmp_path), "--theta1-offset", "-40", "--quiet"]
    assert main([*args, "--payloads", "0", "2.5"]) == 0
    data = np.loadtxt(tmp_path / "sweep.csv", delimiter=",", skiprows=1)
    assert_close(np.unique(data[:, 0]), np.arange(-36, -10, 5))
    assert_close(np.unique(data[:, 2]), [0.0, 2.5])


def test_failed_figure_leaves_no_half_written_file(tmp_path, monkeypatch):
    (tmp_path / "sweep.csv").write_text("old table\n")
    calls = []

    def second_figure_fails(result, rows, title, path, paper_line=None):
        calls.append(path.name)
        path.write_bytes(b"\x89PNG half")  # a figure half written
        if len(calls) == 2:
            raise RuntimeError("renderer exploded")

    monkeypatch.setattr(figures, "_panel_grid", second_figure_fails)
    with raises_exactly(
        sf.OutputError, "cannot draw the figures: RuntimeError('renderer exploded')"
    ):
        sf.reproduce(tmp_path)
    assert calls == list(figures.FIGURES[:2])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sweep.csv"]
    assert (tmp_path / "sweep.csv").read_text() == "old table\n"


def test_a_failure_while_moving_the_results_into_place_keeps_the_previous_set(
    tmp_path, capsys, monkeypatch, no_figures
):
    out = tmp_path / "results"
    assert main(["reproduce", "--out", str(out), "--quiet", "--payloads", "0", "1"]) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    assert sorted(before) == ["summary.json", "sweep.csv"]
    calls = []

    def fail_the_second(real):
        def move(src, dst, *args, **kwargs):
            calls.append(dst)
            if len(calls) == 2:
                raise OSError(28, "No space left on device")
            return real(src, dst, *args, **kwargs)

        return move

    for name in ("rename", "replace"):  # however the files are moved into place
        monkeypatch.setattr(os, name, fail_the_second(getattr(os, name)))
    assert main(["reproduce", "--out", str(out), "--quiet"]) == 2
    assert capsys.readouterr().err == (
        f"semiflex: error: cannot write to output directory '{out}': No space left on device\n"
    )
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before  # not a mix
    assert [p.name for p in tmp_path.iterdir()] == ["results"]


def test_reproduce_refuses_a_folder_with_other_files_before_the_sweep(tmp_path, monkeypatch):
    (tmp_path / "notes.txt").write_text("mine")
    monkeypatch.setattr(ex, "run_sweep", lambda *a, **k: pytest.fail("the sweep ran"))
    with raises_exactly(
        sf.OutputError,
        f"cannot write to output directory '{tmp_path}': it holds notes.txt, which the result "
        "set would not keep (it replaces the whole folder): move them away or choose another "
        "folder",
    ):
        sf.reproduce(tmp_path)
    assert [p.name for p in tmp_path.iterdir()] == ["notes.txt"]


def test_output_directory_that_cannot_be_written(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("")
    message = f"cannot write to output directory '{blocker / 'out'}': Not a directory"
    with raises_exactly(sf.OutputError, message):
        sf.reproduce(blocker / "out")
    assert main(["reproduce", "--out", str(blocker / "out"), "--quiet"]) == 2
    assert capsys.readouterr().err == f"semiflex: error: {message}\n"


@pytest.mark.parametrize(
    ("args", "kwargs", "exc", "message"),
    [
        (
            ["--deflection", "fem"],
            {"deflection": "fem"},
            sf.InvalidOptionError,
            "unknown deflection source 'fem'; choose one of beam, nonlinear, measured",
        ),
        (
            ["--deflection", "beam", "--segments", "4"],
            {"deflection": "beam", "segments": 4},
            sf.InvalidOptionError,
            "segments=4 is for deflection='nonlinear', got deflection='beam'",
        ),
        (
            ["--deflection", "nonlinear", "--segments", "0"],
            {"deflection": "nonlinear", "segments": 0},
            sf.ParameterError,
            "segments must be an integer >= 1, got 0",
        ),
        (
            ["--workers", "1.5"],
            {"workers": 1.5},
            sf.ParameterError,
            "workers must be None, an integer >= 1 or a concurrent.futures.Executor, got 1.5",
        ),
        (
            ["--payloads", "0", "-1"],
            {"payloads": [0.0, -1.0]},
            sf.ParameterError,
            "payloads must be >= 0 kg, got -1.0 at index 1",
        ),
        (
            ["--deflection", "measured", "--theta1-offset", "-40"],
            {"deflection": "measured", "theta1_offset_deg": -40},
            sf.OutOfRangeError,
            "configuration theta = (-36, -35) deg is outside the measured grid theta1 in "
            "[44, 69] deg, theta2 in [-35, 60] deg (no extrapolation)",
        ),
        (
            ["--deflection", "measured", "--payloads", "0", "4"],
            {"deflection": "measured", "payloads": [0.0, 4.0]},
            sf.OutOfRangeError,
            "payload 4 kg is outside the measured loads [0, 3] kg (no extrapolation)",
        ),
    ],
)
def test_bad_input(tmp_path, capsys, args, kwargs, exc, message):
    with raises_exactly(exc, message):
        sf.reproduce(tmp_path / "lib", **kwargs)
    assert main(["reproduce", "--out", str(tmp_path / "cli"), "--quiet", *args]) == 2
    assert capsys.readouterr().err == f"semiflex: error: {message}\n"
    assert not (tmp_path / "lib").exists() and not (tmp_path / "cli").exists()


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"youngs_modulus": 0.0}, "rig youngs_modulus must be > 0, got 0.0"),
        ({"height": -0.01}, "rig height must be > 0, got -0.01"),
        ({"width": 0.0}, "rig width must be > 0, got 0.0"),
        ({"length": 0.0}, "rig length of link2 must be > 0, got 0.0"),
    ],
)
def test_bad_rig(tmp_path, capsys, change, message):
    rig = _rig_file(tmp_path, **change)
    with raises_exactly(sf.ParameterError, message):
        sf.reproduce(tmp_path / "lib", rig=rig)
    assert main(["reproduce", "--out", str(tmp_path / "cli"), "--rig", str(rig)]) == 2
    assert capsys.readouterr().err == f"semiflex: error: {message}\n"
    with raises_exactly(sf.ParameterError, "height must be > 0 [m], got 0.0"):
        ex.write_rig_height(0.0, tmp_path / "rig.json")


def test_bad_measurement_file(tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    shipped = (REPO / "urdf" / "semiflex_2dof_synthetic_readings.csv").read_text()
    bad.write_text(shipped.replace("defl_tip_m", "tip"))
    message = f"{bad}: missing column 'defl_tip_m'"
    with raises_exactly(sf.MeasurementError, message):
        sf.reproduce(tmp_path / "lib", deflection="measured", readings=bad)
    args = ["reproduce", "--out", str(tmp_path / "cli"), "--deflection", "measured"]
    assert main([*args, "--readings", str(bad)]) == 2
    assert capsys.readouterr().err == f"semiflex: error: {message}\n"
