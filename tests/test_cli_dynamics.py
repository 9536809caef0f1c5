"""Tests of semiflex_pin.cli.dynamics: ``semiflex modes`` and ``semiflex simulate``."""

from __future__ import annotations

import base64
import csv
import re

import numpy as np
import pytest
from helpers import assert_close

import semiflex_pin as sf
from semiflex_pin.cli import main
from semiflex_pin.cli.dynamics import DEFAULT_GRID
from semiflex_pin.dynamics import modes, quintic, simulate
from semiflex_pin.spec import ArmSpec

UR5 = ["--robot", "ur5", "--links", "upper_arm_link", "forearm_link", "--tip", "tool0"]
UR5_THETA = [0.0, -90.0, 90.0, 0.0, 0.0, 0.0]
REFERENCE_HEADER = "reference arm ('joint1', 'joint2'), links ('link1', 'link2'), a = [0.5 0.4] m"
FETCH = re.compile(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]*)")


@pytest.fixture(scope="module")
def ur5():
    """The UR5 the options UR5 + --dofs spatial describe (default tube beams)."""
    return ArmSpec(
        robot="ur5", links=("upper_arm_link", "forearm_link"), tip="tool0", dofs="spatial"
    ).build()


def expected_table(arm, configs, payload, count, k, header):
    """What ``semiflex modes`` prints, computed with the API."""
    freqs = np.array([modes(arm, np.radians(c), payload, count, k).frequencies for c in configs])
    n = len(arm.joint_names)
    lines = [
        *header,
        f"modes about the static equilibrium, payload {payload:g} kg, {k} segments per link, "
        f"joints locked: {len(configs)} configurations",
        "".join(f"{f'theta{j + 1} [deg]':>14s}" for j in range(n))
        + "".join(f"{f'f{i + 1} [Hz]':>12s}" for i in range(count)),
    ]
    for c, f in zip(configs, freqs):
        lines.append("".join(f"{v:14.2f}" for v in c) + "".join(f"{v:12.4f}" for v in f))
    lo, hi = np.argmin(freqs[:, 0]), np.argmax(freqs[:, 0])

    def deg(c):
        return "[" + ", ".join(f"{v:g}" for v in c) + "]"

    lines.append(
        f"first mode: {freqs[lo, 0]:.4f} Hz at theta = {deg(configs[lo])} deg to "
        f"{freqs[hi, 0]:.4f} Hz at {deg(configs[hi])} deg"
    )
    return lines, freqs


# ---------------------------------------------------------------------- modes
def test_modes_prints_the_apis_frequencies_over_the_grid(arm, capsys):
    argv = ["modes", "--grid", "2", "0", "30", "2", "--grid", "joint1", "10", "50", "2"]
    assert main([*argv, "--segments", "2", "--count", "2", "--payload", "1.5"]) == 0
    configs = [(10, 0), (50, 0), (10, 30), (50, 30)]  # the first --grid varies slowest
    lines, _ = expected_table(arm, configs, 1.5, 2, 2, [REFERENCE_HEADER])
    assert capsys.readouterr().out.splitlines() == lines


def test_modes_default_grid_of_a_two_joint_arm(arm, capsys):
    assert main(["modes", "--segments", "1", "--count", "1"]) == 0
    rows = capsys.readouterr().out.splitlines()[3:-1]
    (j1, a1, b1, n1), (j2, a2, b2, n2) = DEFAULT_GRID
    assert (j1, j2) == (1, 2)
    expected = [(t1, t2) for t1 in np.linspace(a1, b1, n1) for t2 in np.linspace(a2, b2, n2)]
    assert [tuple(float(v) for v in r.split()[:2]) for r in rows] == expected


def test_modes_csv_and_out_folder(arm, tmp_path, capsys):
    out = tmp_path / "m"
    argv = ["modes", "--theta", "20", "30", "--grid", "2", "-30", "30", "3", "--segments", "2"]
    assert main([*argv, "--csv", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    configs = [(20.0, -30.0), (20.0, 0.0), (20.0, 30.0)]
    _, freqs = expected_table(arm, configs, 0.0, 3, 2, [])
    rows = list(csv.reader(printed.splitlines()))
    assert rows[0] == ["theta1_deg", "theta2_deg", "f1_hz", "f2_hz", "f3_hz"]
    for row, c, f in zip(rows[1:], configs, freqs):
        assert row == [f"{v:.10g}" for v in (*c, *f)]
    assert (out / "modes.csv").read_text() == printed
    import matplotlib.image

    assert matplotlib.image.imread(out / "first_mode.png").shape[:2] == (550, 770)
    assert sorted(p.name for p in out.iterdir()) == ["first_mode.png", "modes.csv"]


def test_modes_html_plays_the_modes_at_theta(tmp_path, capsys):
    page = tmp_path / "modes.html"
    argv = ["modes", "--grid", "2", "0", "0", "1", "--segments", "2", "--count", "2"]
    assert main([*argv, "--html", str(page), "--mode", "2", "--amplitude", "0.05"]) == 0
    assert capsys.readouterr().out.splitlines()[-1] == f"wrote {page}"
    html = page.read_text()
    assert "<title>semiflex_pin: semiflex_2dof modes, amplitude 0.05 m</title>" in html
    assert any(b"set_animation" in base64.b64decode(b) for b in FETCH.findall(html))


@pytest.mark.filterwarnings("ignore:link 'upper_arm_link'")
def test_modes_on_ur5_is_the_apis(ur5, tmp_path, capsys):
    theta = [str(v) for v in UR5_THETA]
    argv = ["modes", *UR5, "--dofs", "spatial", "--theta", *theta, "--segments", "1"]
    assert main([*argv, "--count", "2", "--grid", "elbow_joint", "60", "90", "2"]) == 0
    header = [
        f"ur5 {ur5.joint_names}, links {ur5.flexible_links}, a = {ur5.link_lengths} m, tip "
        "'tool0', spatial",
        "beams: upper_arm_link, forearm_link: tube:0.05,0.003 aluminium (the default section "
        "and material: no --section or --material given)",
    ]
    configs = [(0.0, -90.0, 60.0, 0.0, 0.0, 0.0), (0.0, -90.0, 90.0, 0.0, 0.0, 0.0)]
    lines, _ = expected_table(ur5, configs, 0.0, 2, 1, header)
    assert capsys.readouterr().out.splitlines() == lines


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--grid", "3", "0", "1", "2"], "--grid joint must be a joint name or number 1 to 2 of "
         "('joint1', 'joint2'), got '3'"),
        (["--grid", "1", "0", "1", "2", "--grid", "joint1", "0", "1", "2"],
         "--grid gives joint 'joint1' twice"),
        (["--grid", "1", "0", "1", "0"], "--grid takes JOINT START STOP N: START and STOP finite "
         "[deg], N an integer >= 1, got '1 0 1 0'"),
        (["--grid", "1", "0", "x", "2"], "--grid takes JOINT START STOP N: START and STOP finite "
         "[deg], N an integer >= 1, got '1 0 x 2'"),
    ],
)  # fmt: skip
def test_modes_grid_errors_exit_2(argv, message, capsys):
    assert main(["modes", *argv, "--segments", "1"]) == 2
    assert capsys.readouterr().err == f"semiflex: error: {message}\n"


def api_message(call) -> str:
    with pytest.raises(sf.SemiflexError) as info:
        call()
    return str(info.value)


@pytest.mark.parametrize(
    "argv, call",
    [
        (["--count", "0"], lambda arm: modes(arm, np.radians([20, 30]), 0.0, 0, 1)),
        (["--count", "1.5"], lambda arm: modes(arm, np.radians([20, 30]), 0.0, 1.5, 1)),
        (["--payload", "-1"], lambda arm: modes(arm, np.radians([20, 30]), -1.0, 3, 1)),
        (["--theta", "10"], lambda arm: modes(arm, np.radians([10]), 0.0, 3, 1)),
        (["--segments", "0"], lambda arm: modes(arm, np.radians([20, 30]), 0.0, 3, 0)),
    ],
)
def test_modes_errors_exit_2_with_the_api_message(arm, argv, call, capsys):
    assert main(["modes", "--grid", "1", "20", "20", "1", "--segments", "1", *argv]) == 2
    assert capsys.readouterr().err == f"semiflex: error: {api_message(lambda: call(arm))}\n"


def test_modes_html_errors_exit_2_before_computing(tmp_path, capsys):
    missing = tmp_path / "no" / "m.html"
    assert main(["modes", "--segments", "1", "--html", str(missing)]) == 2
    assert capsys.readouterr().err == (
        f"semiflex: error: cannot write the HTML page {str(missing)!r}: no folder "
        f"{str(missing.parent)!r}\n"
    )
    argv = ["modes", "--grid", "1", "0", "0", "1", "--segments", "1", "--count", "2"]
    assert main([*argv, "--html", str(tmp_path / "m.html"), "--mode", "3"]) == 2
    assert capsys.readouterr().err == (
        "semiflex: error: which must list mode numbers from 1 to 2 (1 = lowest), got [3]\n"
    )
    assert not (tmp_path / "m.html").exists()


# ---------------------------------------------------------------------- simulate
def expected_simulation(arm, sim, what, damping, start, header):
    lines = [*header]
    lines.append(
        f"{what}, payload {sim.payload:g} kg, damping ratio {damping:g}, start {start}: "
        f"{sim.time[-1]:g} s in {len(sim.time) - 1} steps of dt = {sim.dt:.4e} s, "
        f"{sim.dynamics.segmented.segments} segments per link"
    )

    def point(p):
        return "(" + ", ".join(f"{v:.6f}" for v in p) + ")"

    lines.append(
        f"tip in O0 at t = 0: {point(sim.tip[0])} m; at t = {sim.time[-1]:g} s: "
        f"{point(sim.tip[-1])} m"
    )
    lo, hi = sim.tip.min(axis=0), sim.tip.max(axis=0)
    lines.append(
        "tip range [m]: "
        + ", ".join(f"{c} [{lo[i]:.6f}, {hi[i]:.6f}]" for i, c in enumerate("xyz"))
    )
    return lines


def test_simulate_held_prints_and_writes_the_apis_motion(arm, tmp_path, capsys):
    out = tmp_path / "sim"
    argv = ["simulate", "--duration", "0.03", "--payload", "2", "--segments", "2", "--dt", "1e-3"]
    assert main([*argv, "--damping-ratio", "0.02", "--out", str(out)]) == 0
    sim = simulate(arm, np.radians([20, 30]), 0.03, 2.0, 0.02, 2, dt=1e-3)
    lines = expected_simulation(
        arm, sim, "held at theta = [20, 30] deg", 0.02, "undeformed", [REFERENCE_HEADER]
    )
    lines += [f"wrote {out / 'simulation.csv'}", f"wrote {out / 'tip_trace.png'}"]
    assert capsys.readouterr().out.splitlines() == lines
    rows = list(csv.reader((out / "simulation.csv").read_text().splitlines()))
    assert rows[0] == ["time_s", "theta1_rad", "theta2_rad", "tip_x_m", "tip_y_m", "tip_z_m"]
    assert len(rows) == 1 + len(sim.time) == 32
    for row, t, theta, tip in zip(rows[1:], sim.time, sim.theta, sim.tip):
        assert row == [f"{v:.10g}" for v in (t, *theta, *tip)]
    import matplotlib.image

    assert matplotlib.image.imread(out / "tip_trace.png").shape[:2] == (495, 1210)


def test_simulate_a_quintic_move_from_equilibrium_with_a_page(arm, tmp_path, capsys):
    out, page = tmp_path / "sim", tmp_path / "sim.html"
    argv = ["simulate", "--to", "25", "20", "--move-time", "0.01", "--duration", "0.02"]
    argv += ["--segments", "2", "--start", "equilibrium", "--out", str(out), "--html", str(page)]
    assert main([*argv, "--exaggerate", "20"]) == 0
    move = quintic(np.radians([20, 30]), np.radians([25, 20]), 0.01)
    sim = simulate(arm, move, 0.02, segments=2, start="equilibrium")
    what = "quintic move from [20, 30] to [25, 20] deg in 0.01 s"
    lines = expected_simulation(arm, sim, what, 0.0, "equilibrium", [REFERENCE_HEADER])
    lines += [f"wrote {out / n}" for n in ("simulation.csv", "tip_trace.png")]
    assert capsys.readouterr().out.splitlines() == [*lines, f"wrote {page}"]
    assert "<title>semiflex_pin: semiflex_2dof simulation, deflection x20</title>" in (
        page.read_text()
    )
    assert_close(sim.theta[-1], np.radians([25, 20]), atol=1e-15)


@pytest.mark.filterwarnings("ignore:link 'upper_arm_link'")
def test_simulate_on_ur5_is_the_apis(ur5, tmp_path, capsys):
    theta = [str(v) for v in UR5_THETA]
    argv = ["simulate", *UR5, "--dofs", "spatial", "--theta", *theta, "--segments", "1"]
    assert main([*argv, "--duration", "0.01", "--dt", "1e-3", "--out", str(tmp_path / "o")]) == 0
    sim = simulate(ur5, np.radians(UR5_THETA), 0.01, segments=1, dt=1e-3)
    header = [
        f"ur5 {ur5.joint_names}, links {ur5.flexible_links}, a = {ur5.link_lengths} m, tip "
        "'tool0', spatial",
        "beams: upper_arm_link, forearm_link: tube:0.05,0.003 aluminium (the default section "
        "and material: no --section or --material given)",
    ]
    what = "held at theta = [0, -90, 90, 0, 0, 0] deg"
    lines = expected_simulation(ur5, sim, what, 0.0, "undeformed", header)
    assert capsys.readouterr().out.splitlines()[: len(lines)] == lines


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--to", "30", "40"], "--to needs --move-time T [s] (the duration of the move)"),
        (["--move-time", "1"], "--move-time needs --to THETA (the end of the move)"),
        (["--to", "30", "40", "--move-time", "0"], "move_time must be a finite number > 0 [s], "
         "got 0.0"),
        (["--to", "30"], "theta must have shape (2,) [rad], one per joint of ('joint1', "
         "'joint2'), got shape (1,)"),
    ],
)  # fmt: skip
def test_simulate_motion_errors_exit_2(argv, message, tmp_path, capsys):
    assert main(["simulate", "--segments", "1", "--out", str(tmp_path / "o"), *argv]) == 2
    assert capsys.readouterr().err == f"semiflex: error: {message}\n"
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(
    "argv, kwargs",
    [
        (["--duration", "0"], {"duration": 0.0}),
        (["--damping-ratio", "-0.1"], {"damping_ratio": -0.1}),
        (["--start", "rest"], {"start": "rest"}),
        (["--dt", "1"], {"dt": 1.0}),
        (["--dt", "-1e-3"], {"dt": -1e-3}),
        (["--payload", "-2"], {"payload": -2.0}),
    ],
)
def test_simulate_errors_exit_2_with_the_api_message(arm, argv, kwargs, tmp_path, capsys):
    assert main(["simulate", "--segments", "1", "--out", str(tmp_path / "o"), *argv]) == 2
    options = {"duration": 0.01, "segments": 1} | kwargs
    expected = api_message(lambda: simulate(arm, np.radians([20, 30]), **options))
    assert capsys.readouterr().err == f"semiflex: error: {expected}\n"
    assert not (tmp_path / "o").exists()


# ---------------------------------------------------------------------- loads
LOAD_OPTIONS = [
    "--payload", "1.5",
    "--payload-com", "0.05,0,0.02",
    "--payload-inertia", "0.003,0.002,0.004",
    "--wrench", "tip:10,0,-20",
    "--wrench", "tip@local:0,5,0,0,0,0.5",
    "--joint-stiffness", "2e4",
    "--joint-stiffness", "joint2=8e3",
]  # fmt: skip


@pytest.fixture(scope="module")
def loaded():
    """The reference arm, payload and wrenches that LOAD_OPTIONS describe, built by the API."""
    arm = sf.load_reference_arm()
    rig = arm.deflection_model
    arm.set_deflection_model(
        sf.BeamModel(
            arm, rig.sections, rig.materials, joint_stiffness={"joint1": 2e4, "joint2": 8e3}
        )
    )
    payload = sf.Payload(1.5, com=(0.05, 0.0, 0.02), inertia=np.diag([0.003, 0.002, 0.004]))
    loads = [
        sf.Wrench("tip", (10.0, 0.0, -20.0)),
        sf.Wrench("tip", (0.0, 5.0, 0.0), (0.0, 0.0, 0.5), expressed="local"),
    ]
    return arm, payload, loads


def test_modes_with_a_payload_body_wrenches_and_joint_stiffness_is_the_apis(loaded, capsys):
    arm, payload, loads = loaded
    argv = ["modes", "--grid", "2", "0", "30", "2", "--segments", "2", "--count", "3"]
    assert main([*argv, *LOAD_OPTIONS, "--csv"]) == 0
    rows = list(csv.reader(capsys.readouterr().out.splitlines()))
    for row, t2 in zip(rows[1:], (0.0, 30.0)):
        found = arm.modes(np.radians([20.0, t2]), payload, 3, 2, loads=loads)
        assert found.coordinates[:2] == ("joint1", "joint2")
        assert row == [f"{v:.10g}" for v in (20.0, t2, *found.frequencies)]
    # each load changes the frequencies: none of the options is dropped
    plain = modes(sf.load_reference_arm(), np.radians([20.0, 0.0]), 1.5, 3, 2).frequencies
    assert np.abs(np.array(rows[1][2:], dtype=float) / plain - 1).max() > 0.05
    assert main([*argv, *LOAD_OPTIONS]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[2].startswith("loads: payload centre of mass (0.05, 0, 0.02) m; payload inertia ")
    assert out[2].endswith("; joint stiffness joint1 20000, joint2 8000 [N*m/rad]")
    assert out[3] == (
        "modes about the static equilibrium, payload 1.5 kg, 2 segments per link, compliant "
        "joints on their springs: 2 configurations"
    )


@pytest.mark.parametrize("option", ["--payload-com", "--wrench", "--joint-stiffness"])
def test_modes_each_load_option_reaches_the_api(option, capsys):
    values = {
        "--payload-com": ("0.1,0.05,0", {"payload": sf.Payload(2.0, com=(0.1, 0.05, 0.0))}),
        "--wrench": ("tip:0,0,-30", {"loads": [sf.Wrench("tip", (0.0, 0.0, -30.0))]}),
        "--joint-stiffness": ("joint1=5e3", {}),
    }
    text, kwargs = values[option]
    arm = sf.load_reference_arm()
    if option == "--joint-stiffness":
        rig = arm.deflection_model
        arm.set_deflection_model(
            sf.BeamModel(arm, rig.sections, rig.materials, joint_stiffness={"joint1": 5e3})
        )
    argv = ["modes", "--grid", "1", "20", "20", "1", "--segments", "2", "--count", "2", "--csv"]
    assert main([*argv, "--payload", "2", option, text]) == 0
    row = list(csv.reader(capsys.readouterr().out.splitlines()))[1]
    options = {"payload": 2.0} | kwargs
    found = arm.modes(np.radians([20.0, 30.0]), count=2, segments=2, **options)
    assert row == [f"{v:.10g}" for v in (20.0, 30.0, *found.frequencies)]
    plain = modes(sf.load_reference_arm(), np.radians([20.0, 30.0]), 2.0, 2, 2).frequencies
    assert np.abs(found.frequencies / plain - 1).max() > 1e-5  # a wrench: 1.5e-4


def test_simulate_with_a_payload_body_wrenches_and_joint_stiffness_is_the_apis(
    loaded, tmp_path, capsys
):
    arm, payload, loads = loaded
    out = tmp_path / "sim"
    argv = ["simulate", "--duration", "0.02", "--segments", "2", "--dt", "1e-3"]
    assert main([*argv, *LOAD_OPTIONS, "--out", str(out)]) == 0
    printed = capsys.readouterr().out.splitlines()
    sim = arm.simulate(np.radians([20, 30]), 0.02, payload, segments=2, dt=1e-3, loads=loads)
    assert np.abs(sim.joint_deflection).max() > 1e-5  # the joints give and swing
    lines = expected_simulation(
        arm, sim, "held at theta = [20, 30] deg", 0.0, "undeformed", [REFERENCE_HEADER]
    )
    assert printed[0] == lines[0]
    assert printed[2].startswith("loads: payload centre of mass (0.05, 0, 0.02) m")
    assert printed[3:6] == lines[1:]
    rows = list(csv.reader((out / "simulation.csv").read_text().splitlines()))
    for row, t, theta, tip in zip(rows[1:], sim.time, sim.theta, sim.tip):
        assert row == [f"{v:.10g}" for v in (t, *theta, *tip)]


@pytest.mark.parametrize("option", ["--payload-com", "--wrench", "--joint-stiffness"])
def test_simulate_each_load_option_reaches_the_api(option, tmp_path, capsys):
    arm = sf.load_reference_arm()
    kwargs: dict = {"payload": 2.0}
    if option == "--payload-com":
        text, kwargs["payload"] = "0.1,0.05,0", sf.Payload(2.0, com=(0.1, 0.05, 0.0))
    elif option == "--wrench":
        text, kwargs["loads"] = "tip:0,0,-30", [sf.Wrench("tip", (0.0, 0.0, -30.0))]
    else:
        text = "joint1=5e3"
        rig = arm.deflection_model
        arm.set_deflection_model(
            sf.BeamModel(arm, rig.sections, rig.materials, joint_stiffness={"joint1": 5e3})
        )
    out = tmp_path / "o"
    argv = ["simulate", "--duration", "0.01", "--segments", "1", "--dt", "1e-3", "--payload", "2"]
    assert main([*argv, option, text, "--out", str(out)]) == 0
    capsys.readouterr()
    sim = arm.simulate(np.radians([20, 30]), 0.01, segments=1, dt=1e-3, **kwargs)
    plain = simulate(sf.load_reference_arm(), np.radians([20, 30]), 0.01, 2.0, segments=1, dt=1e-3)
    assert np.abs(sim.tip - plain.tip).max() > 1e-6
    rows = list(csv.reader((out / "simulation.csv").read_text().splitlines()))
    for row, t, theta, tip in zip(rows[1:], sim.time, sim.theta, sim.tip):
        assert row == [f"{v:.10g}" for v in (t, *theta, *tip)]
# ---------------------------------------------------------------------- --out first (issue 19)
@pytest.mark.parametrize(
    ("argv", "computes"),
    [
        (["simulate", "--segments", "1"], "semiflex_pin.arm.FlexibleArm.simulate"),
        (["modes", "--segments", "1"], "semiflex_pin.dynamics.modes"),
    ],
)
def test_an_unusable_out_folder_is_refused_before_any_work(
    argv, computes, tmp_path, monkeypatch, capsys
):
    def fail(*args, **kwargs):
        raise AssertionError("computed before checking --out")

    monkeypatch.setattr(computes, fail)
    out = tmp_path / "results"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    assert main([*argv, "--out", str(out)]) == 2
    assert capsys.readouterr().err == (
        f"semiflex: error: cannot write to output directory {str(out)!r}: it holds notes.txt, "
        "which the result set would not keep (it replaces the whole folder): move them away "
        "or choose another folder\n"
    )
    assert (out / "notes.txt").read_text() == "mine"
