"""``semiflex identify`` and ``semiflex design-experiment`` (issue 18, item 4)."""

from __future__ import annotations

import json

import numpy as np
import pytest

import semiflex_pin as sf
from semiflex_pin.cli import main
from semiflex_pin.spec import ArmSpec

MAT = sf.Material.aluminium()
SIGMA = 2e-5
NAMES = ["joint1.k", "joint2.k", "link1.EIz"]
TRUE_K = {"joint1": 2.5e3, "joint2": 0.8e3}


def measured(tmp_path, noise=True, seed=1, count=12):
    """A differential CSV of the reference arm (rig's bars, nominal joints 2e3 and 1e3) made
    by a truth with other joint springs and a stiffer link1."""
    nominal = ArmSpec(joint_stiffness=2e3, joint_stiffnesses={"joint2": 1e3})
    arm = nominal.build()
    rig = nominal.default_section()
    true_link1 = sf.RectangularSection(
        rig.width * rig.height / (rig.height * 1.05), rig.height * 1.05
    )
    truth = sf.BeamModel(
        arm,
        {"link1": true_link1, "link2": rig},
        nominal.default_material(),
        joint_stiffness=TRUE_K,
    )
    rng = np.random.default_rng(seed)
    thetas = rng.uniform(-2.0, 2.0, (count, 2))
    payloads = rng.uniform(0.5, 3.0, count)
    arm.set_deflection_model(truth)
    loaded = np.array([arm.tip_position(t, m) for t, m in zip(thetas, payloads)])
    unloaded = np.array([arm.tip_position(t, 0.0) for t in thetas])
    tips = np.vstack([loaded, unloaded])
    if noise:
        tips = tips + SIGMA * rng.standard_normal(tips.shape)
    meas = sf.Measurements(
        np.vstack([thetas, thetas]),
        tips,
        np.concatenate([payloads, np.zeros(count)]),
        sigma=SIGMA,
        reference=list(range(count, 2 * count)) + [-1] * count,
    )
    path = meas.to_csv(tmp_path / "meas.csv", arm.joint_names)
    true = {"joint1.k": 2.5e3, "joint2.k": 0.8e3, "link1.EIz": MAT.youngs_modulus * true_link1.iz}
    return path, true


ARM = ["--joint-stiffness", "2000", "--joint-stiffness", "joint2=1000"]


def test_identify_prints_the_table_and_writes_a_spec(tmp_path, capsys):
    path, true = measured(tmp_path)
    out = tmp_path / "identified.json"
    assert main(["identify", str(path), "--params", *NAMES, "-o", str(out), *ARM]) == 0
    text = capsys.readouterr().out
    lines = text.splitlines()
    assert lines[1] == "24 measurements, differential, linear beams"
    spec = ArmSpec(joint_stiffness=2e3, joint_stiffnesses={"joint2": 1e3})
    result = sf.identify(spec.build(), sf.Measurements.from_csv(path), NAMES)
    for line, name in zip(lines[2:5], NAMES):
        value, std = result.parameters[name], result.std[name]
        assert line.startswith(f"  {name:<9}  {value:.6g} ± {std:.3g}  (")
        assert abs(value - true[name]) < 5 * std
    corr = np.abs(result.correlation - np.eye(3))
    i, j = np.unravel_index(int(np.argmax(corr)), corr.shape)
    assert lines[5] == (
        f"worst correlation: {NAMES[i]} – {NAMES[j]} {result.correlation[i, j]:+.3f}"
    )
    sigma = SIGMA * np.sqrt(2.0)
    assert lines[6] == (
        f"residual RMS {result.rms:.3g} m against sigma {sigma:.3g} m (ratio "
        f"{result.rms / sigma:.3f}); chi2 {result.chi2:.4g} for 21 degrees of freedom, "
        f"p-value {result.p_value:.3g}"
    )
    assert lines[-1] == f"wrote {out}"
    # the spec file: every other command takes it, with the identified values
    raw = json.loads(out.read_text())
    assert raw["joint_stiffness"] == {
        "joint1": result.parameters["joint1.k"],
        "joint2": result.parameters["joint2.k"],
    }
    assert raw["links"][0]["section"].startswith("props:")
    arm = sf.load_arm_spec(out)
    model = arm.deflection_model
    assert model.sections["link1"].iz * model.materials["link1"].youngs_modulus == pytest.approx(
        result.parameters["link1.EIz"], rel=1e-12
    )
    theta = np.array([0.3, 0.8])
    np.testing.assert_allclose(
        arm.tip_position(theta, 2.0), result.predict(theta, 2.0)[0], rtol=0, atol=1e-15
    )
    assert main(["fk", "--spec", str(out), "--payload", "2"]) == 0
    assert "tip pose in O0, exact" in capsys.readouterr().out


def test_identify_writes_nothing_on_failure(tmp_path, capsys):
    path, _ = measured(tmp_path)
    out = tmp_path / "identified.json"
    code = main(["identify", str(path), "--params", "joint3.k", "-o", str(out), *ARM])
    assert code == 2
    err = capsys.readouterr().err
    assert err.startswith("semiflex: error: ") and "joint3.k" in err
    assert not out.exists()
    bad = tmp_path / "bad.csv"
    bad.write_text(path.read_text().replace("theta_joint2", "theta_joint_2"))
    assert main(["identify", str(bad), "--params", *NAMES, "-o", str(out), *ARM]) == 2
    assert capsys.readouterr().err == (
        "semiflex: error: column 'theta_joint_2' names no joint of the arm (did you mean "
        "'theta_joint2'?); its joints are: joint1, joint2\n"
    )
    assert not out.exists()
    nowhere = tmp_path / "no" / "spec.json"
    assert main(["identify", str(path), "--params", *NAMES, "-o", str(nowhere), *ARM]) == 2
    assert capsys.readouterr().err == (
        f"semiflex: error: cannot write the arm spec {str(nowhere)!r}: no folder "
        f"{str(nowhere.parent)!r}\n"
    )


def test_design_experiment_from_a_grid(tmp_path, capsys):
    out = tmp_path / "poses.csv"
    args = ["design-experiment", "--grid", "6", "--payloads", "1", "3", "--count", "5"]
    assert main([*args, "--params", *NAMES, "-o", str(out), *ARM, "--differential"]) == 0
    lines = capsys.readouterr().out.splitlines()
    spec = ArmSpec(joint_stiffness=2e3, joint_stiffnesses={"joint2": 1e3})
    arm = spec.build()
    grid = np.linspace(-np.pi, np.pi, 8)[1:-1]
    poses = np.array([[a, b] for a in grid for b in grid])
    design = sf.design_experiment(
        arm,
        np.repeat(poses, 2, axis=0),
        5,
        NAMES,
        sigma=2e-5,
        payloads=np.tile([1.0, 3.0], len(poses)),
        differential=True,
    )
    assert lines[1] == (
        f"5 of 72 candidates, criterion D (greedy + exchange, {design.exchanges} exchanges)"
    )
    std = design.std["joint1.k"]
    assert lines[2] == (f"  joint1.k   predicted std {std:.3g} ({std / 2e3 * 100:.2g} % of 2000)")
    assert lines[-1] == f"wrote {out}: 10 rows to measure (add x, y, z)"
    template = sf.Measurements.from_csv(out, tips=False)
    np.testing.assert_array_equal(template.thetas[:5], design.thetas)
    assert template.reference.tolist() == [5, 6, 7, 8, 9, -1, -1, -1, -1, -1]


def test_design_experiment_from_candidates_and_test_poses(tmp_path, capsys):
    rng = np.random.default_rng(4)
    cand = sf.Measurements(
        rng.uniform(-2, 2, (30, 2)), np.zeros((30, 3)), rng.uniform(0.5, 3, 30), sigma=3e-5
    )
    cpath = cand.to_csv(tmp_path / "cand.csv", ["joint1", "joint2"], tips=False)
    work = sf.Measurements(rng.uniform(-1, 1, (4, 2)), np.zeros((4, 3)), 2.0)
    wpath = work.to_csv(tmp_path / "work.csv", ["joint1", "joint2"], tips=False)
    out = tmp_path / "poses.csv"
    base = ["design-experiment", "--candidates", str(cpath), "--count", "4", "--params", *NAMES]
    options = ["--criterion", "test-pose", "--test-poses", str(wpath), "-o", str(out)]
    assert main([*base, *options]) == 2  # rigid joints: no nominal stiffness to start from
    assert capsys.readouterr().err == (
        "semiflex: error: design_experiment linearises at the nominal values, and joint1.k, "
        "joint2.k is rigid (infinite) in the attached model: give it a nominal stiffness "
        "(BeamModel joint_stiffness)\n"
    )
    assert main([*base, *options, *ARM]) == 0
    lines = capsys.readouterr().out.splitlines()
    arm = ArmSpec(joint_stiffness=2e3, joint_stiffnesses={"joint2": 1e3}).build()
    design = sf.design_experiment(arm, cand, 4, NAMES, criterion="test-pose", test_poses=work)
    norm = np.linalg.norm(design.test_std, axis=1)
    assert lines[-2] == f"test poses: predicted tip std up to {norm.max():.3g} m (4 poses)"
    template = sf.Measurements.from_csv(out, tips=False)
    np.testing.assert_array_equal(template.thetas, cand.thetas[design.rows])
    np.testing.assert_array_equal(template.sigma, np.full((4, 3), 3e-5))


def test_design_experiment_bad_input(tmp_path, capsys):
    out = tmp_path / "poses.csv"
    base = ["design-experiment", "--count", "4", "--params", *NAMES, "-o", str(out), *ARM]
    assert main(base) == 2
    assert capsys.readouterr().err == (
        "semiflex: error: give the candidates with --candidates CSV or --grid STEPS (one of them)\n"
    )
    assert main([*base, "--grid", "3", "--criterion", "E"]) == 2
    assert capsys.readouterr().err == (
        "semiflex: error: unknown criterion 'E'; expected one of 'D', 'test-pose'\n"
    )
    assert main([*base[:2], "2", *base[3:], "--grid", "3"]) == 2
    assert capsys.readouterr().err == (
        "semiflex: error: count must be an integer from the number of parameters (3) to the "
        "number of candidates (9), got 2\n"
    )
    assert not out.exists()
