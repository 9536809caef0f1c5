"""Tests of semiflex_pin.cli: the core subcommands, their output and exit codes."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pinocchio as pin
import pytest
from helpers import REFERENCE_URDF, assert_close

import semiflex_pin as sf
from semiflex_pin.cli import NEGATIVE_NUMBER, SAMPLE_DEFLECTION, build_parser, main
from semiflex_pin.paper import closed_forms as cf
from semiflex_pin.paper.rig import ReferenceRig
from semiflex_pin.spec import ArmSpec, parse_material, parse_section, robot_urdf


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


# ---------------------------------------------------------------------- any robot
UR5 = ["--robot", "ur5", "--links", "upper_arm_link", "forearm_link", "--tip", "tool0"]
DEFAULT_BEAMS = "(the default section and material: no --section or --material given)"


def _pose(T):
    return "\n".join("  [" + "  ".join(f"{v: .12f}" for v in row) + "]" for row in T)


def _vec(v):
    return "(" + ", ".join(f"{x:.3e}" for x in v) + ")"


def _api_ur5(dofs="spatial", section=None, material=None):
    import example_robot_data

    arm = sf.FlexibleArm.from_urdf(
        example_robot_data.load("ur5").urdf,
        flexible_links=["upper_arm_link", "forearm_link"],
        dofs=dofs,
        tip_frame="tool0",
    )
    beam = sf.BeamModel(
        arm, section or sf.TubeSection(0.05, 0.003), material or sf.Material.aluminium()
    )
    arm.set_deflection_model(beam)
    return arm


def _expected_fk(arm, label, theta_deg, deflection, payload=None, beams=None):
    """What ``semiflex fk`` prints for a non-reference arm, computed with the API."""
    theta = np.radians(theta_deg)
    units = {"dx": "m", "dy": "m", "dz": "m", "dpsi": "rad", "dbeta": "rad", "dphi": "rad"}
    lines = [
        f"{label} {arm.joint_names}, links {arm.flexible_links}, a = {arm.link_lengths} m, "
        f"tip {arm.tip_frame!r}, {arm.dofs}",
        f"theta = {theta_deg} deg",
    ]
    if payload is not None:
        lines.append(f"deflection from the beam model, payload {payload:g} kg at {arm.tip_frame!r}")
        lines.append(beams)
    for link, names, row in zip(arm.flexible_links, arm.deflection_names, deflection):
        short = [n[len(link) + 1 :] for n in names]
        text = ", ".join(f"{n} = {v:.3e} {units[n]}" for n, v in zip(short, row))
        lines.append(f"deflection {link}: {text}")
    exact = arm.forward_kinematics(theta, deflection)
    lin = arm.forward_kinematics(theta, deflection, linearized=True)
    d = lin[:3, 3] - exact[:3, 3]
    lines += ["tip pose in O0, exact:", _pose(exact)]
    lines += ["tip pose in O0, linearised (eq 19 blocks):", _pose(lin)]
    lines.append(f"linearised - exact: dp = {_vec(d)} m, |dp| = {np.linalg.norm(d):.3e} m")
    if payload is not None:
        moved = exact[:3, 3] - arm.forward_kinematics(theta)[:3, 3]
        lines.append(f"exact - rigid: dp = {_vec(moved)} m, |dp| = {np.linalg.norm(moved):.3e} m")
    return "\n".join(lines) + "\n"


def test_fk_on_ur5_prints_what_the_api_computes(capsys):
    assert main(["fk", *UR5, "--dofs", "spatial", "--payload", "1"]) == 0
    out = capsys.readouterr().out
    arm = _api_ur5()
    theta_deg = [0.0] * 6
    eps = arm.deflection(np.radians(theta_deg), 1.0)
    beams = f"beams: upper_arm_link, forearm_link: tube:0.05,0.003 aluminium {DEFAULT_BEAMS}"
    assert out == _expected_fk(arm, "ur5", theta_deg, eps, payload=1.0, beams=beams)


def test_fk_on_a_urdf_with_angles_and_a_deflection(tmp_path, capsys):
    urdf = tmp_path / "arm.urdf"
    urdf.write_text(sf.urdf_from_dh([(0.1, 0.0, 0.3, 0.4), (0.0, 0.05, 0.25, -0.3)]))
    rows = np.array(
        [[1e-4, -2e-4, 3e-5, -4e-4, 5e-4, -6e-4], [-1e-4, 2e-4, 0.0, 1e-3, -2e-3, 3e-4]]
    )
    argv = ["fk", "--urdf", str(urdf), "--dofs", "spatial", "--theta", "10", "-2.5e1"]
    assert main([*argv, "--deflection", *(f"{v:g}" for v in rows.ravel())]) == 0
    arm = sf.FlexibleArm.from_urdf(urdf, dofs="spatial")
    assert capsys.readouterr().out == _expected_fk(arm, str(urdf), [10.0, -25.0], rows)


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
    arm = _api_ur5("planar", sf.TubeSection(0.06, 0.004))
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
    assert out == _expected_fk(arm, "ur5", theta_deg, eps, payload=2.0, beams=beams)


def test_compensate_on_another_arm_prints_what_the_api_computes(capsys):
    argv = ["compensate", "--links", "link2", "--section", "circle:0.03", "--material", "steel"]
    assert main([*argv, "--target", "0.5", "4e-1", "--payload", "2", "--theta0", "0", "90"]) == 0
    out = capsys.readouterr().out
    arm = sf.FlexibleArm.from_urdf(REFERENCE_URDF, flexible_links=["link2"], tip_frame="tip")
    arm.set_deflection_model(sf.BeamModel(arm, sf.CircularSection(0.03), sf.Material.steel()))
    target, theta0 = np.array([0.5, 0.4]), np.radians([0.0, 90.0])
    lines = [
        "reference arm, target (0.5, 0.4) m in O0, payload 2 kg; tip errors with deflection, "
        "on the exact model",
        "beams: link2: circle:0.03 steel",
        f"{'':24s} {'theta1 [deg]':>14s} {'theta2 [deg]':>14s} {'tip error [m]':>14s}  iterations",
    ]
    for label, compensate, linearized in (
        ("rigid IK", False, False),
        ("linearised-compensated", True, True),
        ("exact-compensated", True, False),
    ):
        res = arm.solve_ik(target, 2.0, compensate, linearized, theta0=theta0)
        err = np.linalg.norm(sf.tip_error(arm, res.theta, target, 2.0))
        t1, t2 = np.degrees(res.theta)
        its = f"{res.iterations}" + (" (analytic)" if label == "rigid IK" else "")
        lines.append(f"{label:24s} {t1:14.9f} {t2:14.9f} {err:14.3e}  {its}")
    assert out == "\n".join(lines) + "\n"


def test_compensate_on_ur5_with_a_position_target(capsys):
    """Needs position targets (3,) for spatial arms in solve_ik (the IK work of issue 9)."""
    argv = ["compensate", *UR5, "--dofs", "spatial", "--payload", "2"]
    code = main(
        [*argv, "--target", "0.4", "-0.2", "0.3", "--theta0", "0", "-60", "80", "0", "30", "0"]
    )
    captured = capsys.readouterr()
    assert code == 0, captured.err
    arm = _api_ur5()
    target, theta0 = np.array([0.4, -0.2, 0.3]), np.radians([0, -60, 80, 0, 30, 0])
    rows = captured.out.splitlines()
    assert rows[0] == (
        "ur5, target (0.4, -0.2, 0.3) m in O0, payload 2 kg; tip errors with deflection, on "
        "the exact model"
    )
    assert (
        rows[1] == f"beams: upper_arm_link, forearm_link: tube:0.05,0.003 aluminium {DEFAULT_BEAMS}"
    )
    assert rows[2] == f"{'':24s}" + "".join(f" {f'theta{k} [deg]':>14s}" for k in range(1, 7)) + (
        f" {'tip error [m]':>14s}  iterations"
    )
    for row, (label, compensate, linearized) in zip(
        rows[3:],
        (("rigid IK", False, False), ("linearised-compensated", True, True),
         ("exact-compensated", True, False)),
    ):  # fmt: skip
        res = arm.solve_ik(target, 2.0, compensate, linearized, theta0=theta0)
        err = np.linalg.norm(sf.tip_error(arm, res.theta, target, 2.0))
        angles = "".join(f" {t:14.9f}" for t in np.degrees(res.theta))
        assert row == f"{label:24s}{angles} {err:14.3e}  {res.iterations}"
    assert float(rows[5].split()[-2]) < 1e-9  # the exact compensation reaches the target


def test_compensate_needs_a_target_on_other_arms(capsys):
    assert main(["compensate", *UR5]) == 2
    assert capsys.readouterr().err == (
        "semiflex: error: give the tip target of ur5 with --target X Y Z [m] in O0\n"
    )


def test_view_on_ur5(tmp_path, capsys):
    page = tmp_path / "ur5.html"
    theta = ["--theta", "17", "-57", "69", "-86", "-90", "0"]
    assert (
        main(["view", *UR5, "--dofs", "spatial", *theta, "--payload", "3", "--html", str(page)])
        == 0
    )
    out = capsys.readouterr().out.splitlines()
    viewer = _api_ur5().show(np.radians([17, -57, 69, -86, -90, 0]), payload=3.0)
    factor = viewer.exaggeration
    viewer.close()
    assert out == [
        f"ur5, theta = [17.0, -57.0, 69.0, -86.0, -90.0, 0.0] deg, payload 3 kg: deflection "
        f"shown x{factor:g} (not to scale)",
        f"beams: upper_arm_link, forearm_link: tube:0.05,0.003 aluminium {DEFAULT_BEAMS}",
        f"wrote {page}",
    ]
    assert f"<title>semiflex_pin: ur5, deflection x{factor:g}</title>" in page.read_text()


def test_view_animate_needs_two_joints(tmp_path, capsys):
    assert main(["view", *UR5, "--animate", "--html", str(tmp_path / "a.html")]) == 2
    assert capsys.readouterr().err == (
        "semiflex: error: --animate plays the paper's sweep of two joints; ur5 has 6: "
        "('shoulder_pan_joint', 'shoulder_lift_joint', 'elbow_joint', 'wrist_1_joint', "
        "'wrist_2_joint', 'wrist_3_joint')\n"
    )
    assert not any(tmp_path.iterdir())


def test_map_on_another_two_joint_arm_and_not_on_ur5(tmp_path, capsys):
    out = tmp_path / "map"
    argv = ["map", "--links", "link2", "--section", "rect:0.03,0.03", "--resolution", "7"]
    assert main([*argv, "--payload", "2", "--out", str(out)]) == 0
    printed = capsys.readouterr().out.splitlines()
    arm = sf.FlexibleArm.from_urdf(REFERENCE_URDF, flexible_links=["link2"], tip_frame="tip")
    rig_material = sf.Material(youngs_modulus=69e9, density=2700.0, poissons_ratio=0.33)
    arm.set_deflection_model(sf.BeamModel(arm, sf.RectangularSection(0.03, 0.03), rig_material))
    emap = sf.error_map(arm, resolution=7, payload=2.0)
    assert printed[0].startswith("reference arm, payload 2 kg: 7 x 7 grid of (theta1, theta2)")
    assert printed[1] == (
        "beams: link2: rect:0.03,0.03 aluminium (the rig's material: no --material given)"
    )
    value, t1, t2 = emap.worst("linearization_error")
    assert printed[2] == (
        f"max |p_lin - p_exact| = {value:.3e} m at theta = ({np.degrees(t1):.1f}, "
        f"{np.degrees(t2):.1f}) deg"
    )
    assert_close(np.load(out / "error_map.npy"), emap.as_array(), atol=0)
    assert main(["map", *UR5, "--out", str(tmp_path / "ur5")]) == 2
    with pytest.raises(sf.InvalidOptionError) as lib:
        sf.error_map(_api_ur5("planar"), resolution=3)
    assert capsys.readouterr().err == f"semiflex: error: {lib.value}\n"
    assert not (tmp_path / "ur5").exists()


@pytest.mark.parametrize(
    ("argv", "api"),
    [
        (["fk", "--robot", "ur6"], lambda: robot_urdf("ur6")),
        (["fk", "--section", "tub:0.05"], lambda: parse_section("tub:0.05")),
        (["view", "--material", "forearm_link=1e9"], lambda: parse_material("1e9")),
        (["compensate", "--section", "tube:0.05,0.03"], lambda: parse_section("tube:0.05,0.03")),
        (["map", "--spec", "no-such.json"], lambda: ArmSpec.from_json("no-such.json")),
        (["fk", *UR5, "--dofs", "3d"], lambda: _api_ur5("3d")),
        (["fk", "--robot", "ur5", "--tip", "tool0", "--links", "forearm"],
         lambda: sf.FlexibleArm.from_urdf(robot_urdf("ur5"), ["forearm"], tip_frame="tool0")),
        (["fk", *UR5, "--section", "wrist_1_link=circle:0.02"],
         lambda: ArmSpec(robot="ur5", links=("upper_arm_link", "forearm_link"), tip="tool0",
                         sections={"wrist_1_link": sf.CircularSection(0.02)}).build()),
        (["fk", *UR5, "--theta", "0", "0"], lambda: _api_ur5().check_theta(np.zeros(2))),
        (["fk", *UR5, "--deflection", "0", "0"],
         lambda: _api_ur5("planar").check_deflection([0, 0])),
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


def test_extend_a_robot_by_name(tmp_path, capsys):
    out = tmp_path / "ur5_flexible.urdf"
    argv = ["extend", "--robot", "ur5", "--tip", "tool0", "--dofs", "spatial"]
    assert main([*argv, "--links", "upper_arm_link", "forearm_link", "-o", str(out)]) == 0
    ext = sf.extend_urdf(
        robot_urdf("ur5"), ["upper_arm_link", "forearm_link"], "spatial", tip_frame="tool0"
    )
    assert out.read_text() == ext.to_xml_string()
    assert capsys.readouterr().out.endswith(f"wrote {out}\n")


def test_extend_without_tip_names_the_cli_option(tmp_path, capsys):
    """Needs the tip-frame message of the URDF work of issue 9 (it names --tip)."""
    with pytest.raises(sf.SemiflexError) as lib:
        sf.extend_urdf(robot_urdf("ur5"), tip_frame=None)
    assert main(["extend", "--robot", "ur5", "-o", str(tmp_path / "o.urdf")]) == 2
    err = capsys.readouterr().err
    assert err == f"semiflex: error: {lib.value}\n"
    assert "--tip" in err
    assert not (tmp_path / "o.urdf").exists()


def test_extend_of_a_urdf_where_nothing_bends_exits_2(tmp_path, capsys):
    """Needs the TopologyError of the URDF work of issue 9 for a chain with no bending link."""
    urdf = tmp_path / "fixed.urdf"
    urdf.write_text(
        '<?xml version="1.0"?>\n<robot name="fixed_only">\n  <link name="base_link"/>\n'
        '  <joint name="j" type="fixed"><parent link="base_link"/><child link="tip"/>'
        '<origin xyz="0.3 0 0"/></joint>\n  <link name="tip"/>\n</robot>\n'
    )
    with pytest.raises(sf.TopologyError) as lib:
        sf.extend_urdf(urdf, tip_frame="tip")
    assert main(["extend", str(urdf), "-o", str(tmp_path / "o.urdf")]) == 2
    assert capsys.readouterr().err == f"semiflex: error: {lib.value}\n"
    assert not (tmp_path / "o.urdf").exists()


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


# ---------------------------------------------------------------------- nonlinear beams
def test_fk_on_ur5_with_nonlinear_beams_prints_what_the_api_computes(capsys):
    theta = ["--theta", "10", "-60", "80", "0", "30", "0", "--payload", "2"]
    argv = ["fk", *UR5, "--dofs", "spatial", "--nonlinear", "--segments", "4", *theta]
    assert main(argv) == 0
    out = capsys.readouterr().out
    arm = _api_ur5()
    beam = sf.BeamModel(
        arm, sf.TubeSection(0.05, 0.003), sf.Material.aluminium(), nonlinear=True, segments=4
    )
    arm.set_deflection_model(beam)
    theta_deg = [10.0, -60.0, 80.0, 0.0, 30.0, 0.0]
    eps = arm.deflection(np.radians(theta_deg), 2.0)
    assert not np.allclose(eps, _api_ur5().deflection(np.radians(theta_deg), 2.0), atol=1e-9)
    beams = (
        "beams: upper_arm_link, forearm_link: tube:0.05,0.003 aluminium, nonlinear "
        f"(4 segments per link) {DEFAULT_BEAMS}"
    )
    assert out == _expected_fk(arm, "ur5", theta_deg, eps, payload=2.0, beams=beams)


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


def test_compensate_with_nonlinear_beams_reaches_the_target(capsys):
    assert main(["compensate", "--nonlinear", "--segments", "4"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[1].startswith("beams: link1, link2: rect:0.04,")
    assert ", nonlinear (4 segments per link) (the rig's section" in out[1]
    exact = out[-1].split()
    assert exact[0] == "exact-compensated" and float(exact[3]) < 1e-10


def test_map_workers_and_nonlinear_print_what_the_api_computes(tmp_path, capsys):
    argv = ["map", "--nonlinear", "--segments", "2", "--resolution", "4", "--payload", "2"]
    assert main([*argv, "--out", str(tmp_path / "two"), "--workers", "2"]) == 0
    printed = capsys.readouterr().out.splitlines()
    arm = sf.load_reference_arm()
    arm.set_deflection_model(ReferenceRig.from_json().beam_model(arm, nonlinear=True, segments=2))
    emap = sf.error_map(arm, resolution=4, payload=2.0)
    value, t1, t2 = emap.worst("linearization_error")
    assert printed[2] == (
        f"max |p_lin - p_exact| = {value:.3e} m at theta = ({np.degrees(t1):.1f}, "
        f"{np.degrees(t2):.1f}) deg"
    )
    assert np.array_equal(np.load(tmp_path / "two" / "error_map.npy"), emap.as_array())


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
