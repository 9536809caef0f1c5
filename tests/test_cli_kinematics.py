"""Tests of semiflex_pin.cli.kinematics: ``fk``, ``extend``, ``compensate`` and ``map``."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from helpers import (
    DEFAULT_BEAMS,
    REFERENCE_URDF,
    UR5,
    assert_close,
    cli_ur5,
    expected_fk,
)

import semiflex_pin as sf
from semiflex_pin.cli import SAMPLE_DEFLECTION, main
from semiflex_pin.paper import closed_forms as cf
from semiflex_pin.paper.rig import ReferenceRig
from semiflex_pin.spec import robot_urdf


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


def test_fk_deflection_is_the_documented_sample(arm):
    T = arm.forward_kinematics(np.radians([20.0, 30.0]), SAMPLE_DEFLECTION)
    assert_close(T, cf.planar_two_link_pose(np.radians([20, 30]), SAMPLE_DEFLECTION, [0.5, 0.4]))


def test_fk_on_ur5_prints_what_the_api_computes(capsys):
    assert main(["fk", *UR5, "--dofs", "spatial", "--payload", "1"]) == 0
    out = capsys.readouterr().out
    arm = cli_ur5()
    theta_deg = [0.0] * 6
    eps = arm.deflection(np.radians(theta_deg), 1.0)
    beams = f"beams: upper_arm_link, forearm_link: tube:0.05,0.003 aluminium {DEFAULT_BEAMS}"
    assert out == expected_fk(arm, "ur5", theta_deg, eps, payload=1.0, beams=beams)


def test_fk_on_a_urdf_with_angles_and_a_deflection(tmp_path, capsys):
    urdf = tmp_path / "arm.urdf"
    urdf.write_text(sf.urdf_from_dh([(0.1, 0.0, 0.3, 0.4), (0.0, 0.05, 0.25, -0.3)]))
    rows = np.array(
        [[1e-4, -2e-4, 3e-5, -4e-4, 5e-4, -6e-4], [-1e-4, 2e-4, 0.0, 1e-3, -2e-3, 3e-4]]
    )
    argv = ["fk", "--urdf", str(urdf), "--dofs", "spatial", "--theta", "10", "-2.5e1"]
    assert main([*argv, "--deflection", *(f"{v:g}" for v in rows.ravel())]) == 0
    arm = sf.FlexibleArm.from_urdf(urdf, dofs="spatial")
    assert capsys.readouterr().out == expected_fk(arm, str(urdf), [10.0, -25.0], rows)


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
    arm = cli_ur5()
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
        sf.error_map(cli_ur5("planar"), resolution=3)
    assert capsys.readouterr().err == f"semiflex: error: {lib.value}\n"
    assert not (tmp_path / "ur5").exists()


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


# ---------------------------------------------------------------------- nonlinear beams
def test_fk_on_ur5_with_nonlinear_beams_prints_what_the_api_computes(capsys):
    theta = ["--theta", "10", "-60", "80", "0", "30", "0", "--payload", "2"]
    argv = ["fk", *UR5, "--dofs", "spatial", "--nonlinear", "--segments", "4", *theta]
    assert main(argv) == 0
    out = capsys.readouterr().out
    arm = cli_ur5()
    beam = sf.BeamModel(
        arm, sf.TubeSection(0.05, 0.003), sf.Material.aluminium(), nonlinear=True, segments=4
    )
    arm.set_deflection_model(beam)
    theta_deg = [10.0, -60.0, 80.0, 0.0, 30.0, 0.0]
    eps = arm.deflection(np.radians(theta_deg), 2.0)
    assert not np.allclose(eps, cli_ur5().deflection(np.radians(theta_deg), 2.0), atol=1e-9)
    beams = (
        "beams: upper_arm_link, forearm_link: tube:0.05,0.003 aluminium, nonlinear "
        f"(4 segments per link) {DEFAULT_BEAMS}"
    )
    assert out == expected_fk(arm, "ur5", theta_deg, eps, payload=2.0, beams=beams)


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


def test_map_refuses_an_unusable_out_folder_before_the_map(tmp_path, monkeypatch, capsys):
    def fail(*args, **kwargs):
        raise AssertionError("mapped before checking --out")

    monkeypatch.setattr("semiflex_pin.workspace.error_map", fail)
    out = tmp_path / "results"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    assert main(["map", "--resolution", "3", "--out", str(out)]) == 2
    assert capsys.readouterr().err == (
        f"semiflex: error: cannot write to output directory {str(out)!r}: it holds notes.txt, "
        "which the result set would not keep (it replaces the whole folder): move them away "
        "or choose another folder\n"
    )


def test_extend_for_simulators_states_the_tiny_mass(tmp_path, capsys):
    out = tmp_path / "ur5_sim.urdf"
    argv = ["extend", "--robot", "ur5", "--tip", "tool0", "--dofs", "spatial", "-o", str(out)]
    links = ["--links", "upper_arm_link", "forearm_link"]
    assert main([*argv, *links, "--tiny-mass", "1e-5", "--meshes", "absolute"]) == 0
    ext = sf.extend_urdf(
        robot_urdf("ur5"), ["upper_arm_link", "forearm_link"], "spatial", tip_frame="tool0"
    )
    assert out.read_text() == ext.to_xml_string(tiny_mass=1e-5, meshes="absolute")
    n = len(ext.massless_links())
    assert f"tiny mass: {n} massless links weigh 1e-05 kg each, the file's robot " in (
        capsys.readouterr().out
    )
    assert main([*argv, *links, "--meshes", "zip"]) == 2
    assert capsys.readouterr().err == (
        "semiflex: error: meshes must be 'keep', 'absolute' or 'copy', got 'zip'\n"
    )
    assert main([*argv, *links, "--tiny-mass", "-1"]) == 2
    assert "tiny_mass must be a finite number >= 0 [kg]" in capsys.readouterr().err
