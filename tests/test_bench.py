"""Tests of semiflex_pin.bench: the benchmark runs and reports every figure (no timing asserted)."""

from __future__ import annotations

import json
import re
from dataclasses import asdict

import numpy as np
import pytest
from helpers import assert_close, raises_exactly

import semiflex_pin as sf
from semiflex_pin import bench, cli

NAMES = (
    "single exact FK call",
    "single linearised FK call",
    "batch exact + linearised FK, (N, 4, 4) poses",
    "batch vs hand-written closed forms",
    "single deflection model + exact FK (tip_position)",
    "batch deflection model + exact FK (tip_position_batch)",
    "compensated IK, planar arm, 1e-10 m",
    "ur5: single linearised FK call",
    "ur5: compensated IK, 1e-10 m",
    "ur5: compensated IK, nonlinear k = 4",
    "20-link chain: single linearised FK call",
    "tip_position_batch per configuration against the links, fitted exponent",
    "build time against nv, fitted exponent",
    "build memory against nv, fitted exponent",
    "40-link chain: from_urdf + linear BeamModel",
    "40-link chain: build memory",
    "rig, nonlinear k = 64: build",
    "rig, nonlinear k = 64: build memory",
    "ur5, nonlinear k = 32: statics + modes memory",
    "special engine: world recursion, rig k = 64, build memory",
    "nonlinear beam, reference arm, k = 8, per configuration",
    "nonlinear cantilever, alpha = 5, k = 32",
    "nonlinear beam batch, workers=2 vs 1, 16 configurations",
    "nonlinear call beam(theta, payload), reference arm, k = 8",
    "nonlinear call beam(theta, payload), ur5, k = 4",
    "special engine: compiled statics, one call, reference arm",
    "special engine: compiled statics, one call, ur5",
    "special engine: compiled statics, batch, reference arm",
    "special engine: generated chain code, batch exact FK, reference arm",
    "modes, reference arm, k = 8",
    "modes glue, reference arm, k = 8",
    "simulation, reference arm, k = 4, speed-up over real time",
    "modes, reference arm, Euler-Bernoulli, k = 8, largest error of f1..f3",
    "modes, reference arm, Timoshenko, k = 8, largest error of f1..f3",
    "modes, reference arm, k = 4 vs OpenSees at 4 elements per link (equal accuracy)",
    "modes, reference arm, k = 8 vs OpenSees at 8 elements per link (equal accuracy)",
    "modes, reference arm, Timoshenko, k = 8 vs EXUDYN at 64 elements per link",
    "modes, ur5, k = 8, largest error of f1..f3",
    "identify 12 parameters from 100 measurements, linear",
    "identify 12 parameters from 100 measurements, nonlinear k=4",
    "peak memory, tip_position_batch of 2,000 configurations",
    "peak memory, forward_kinematics_batch of 2,000 configurations",
)
TARGETS = (
    *("<= 2", "<= 3", ">= 2", ">= 0.5", "<= 20", ">= 1", "<= 200", "<= 2", "<= 100", "<= 1"),
    *("<= 2", "<= 1.1", "<= 2.2", "<= 2.2", "<= 0.5", "<= 200", "<= 0.5", "<= 200", "<= 300"),
    ">= 2",
    *("<= 0.3", "<= 5", ">= 1.7", "<= 1.2", "<= 1.2", ">= 2", ">= 2", ">= 2", ">= 2"),
    *("<= 1", "<= 0.25", ">= 50"),
    *("<= 0.05", "<= 0.05", "<= 1", "<= 1", "<= 1", "<= 0.05"),
    *("<= 1", "<= 10", "<= 2000"),
    "(information)",
)


def test_every_figure_is_reported_with_its_target(bench_result):
    figures = bench_result["figures"]
    assert tuple(f["name"] for f in figures) == NAMES
    assert tuple(f["target"] for f in figures) == TARGETS
    for f in figures:
        if f["note"].endswith("not installed"):  # the optional finite-element codes
            assert f["value"] is None and f["ok"] is None, f["name"]
            continue
        assert f["value"] is not None and np.isfinite(f["value"]) and f["value"] > 0, f["name"]
        if f["judged"] != "value":
            assert f["ratio"] > 0
        assert f["ok"] in (True, False) or f["target"] == "(information)"
    json.loads(bench.to_json(bench_result))


def test_table_prints_figures_ratios_and_targets(bench_result):
    text = bench.format_table(bench_result)
    for name, target in zip(NAMES, TARGETS):
        line = next(row for row in text.splitlines() if row.startswith(name))
        assert target in line
    assert "exact / bare Pinocchio = " in text and "linearised / exact = " in text
    assert "batch / closed forms = " in text and "median of 1 repeats" in text


def test_every_timing_figure_is_given_in_bare_fk_units(bench_result):
    """The yardstick column: time over bare Pinocchio FK, for each unit a time comes in."""
    per_second = {"us": 1e-6, "ms": 1e-3, "s": 1.0}
    per_config = {"Mconf/s": 1e6, "kconf/s": 1e3, "conf/s": 1.0, "x": 1.0}
    timed = [f for f in bench_result["figures"] if f["unit"] in per_second | per_config]
    assert len(timed) >= 20
    bare = []  # the yardstick each figure implies: its time over its bare-FK units
    for f in timed:
        if f["value"] is None:  # an optional code not installed
            assert f["bare_fk"] is None, f["name"]
            continue
        if f["unit"] in per_second:
            bare.append(f["value"] * per_second[f["unit"]] / f["bare_fk"])
        else:
            bare.append(1.0 / (f["value"] * per_config[f["unit"]]) / f["bare_fk"])
    # one yardstick for the whole run, and the time of a bare FK call (about 1 to 20 us)
    assert_close(np.array(bare), np.full(len(bare), bare[0]), atol=0.0, rtol=1e-12)
    assert 1e-7 < bare[0] < 1e-4
    for f in bench_result["figures"]:
        if f["unit"] in ("MB", "%", ""):
            assert f["bare_fk"] is None, f["name"]
    rows = bench.format_table(bench_result).splitlines()
    assert rows[3].split()[0] == "figure" and rows[3].endswith("verdict  x bare FK")
    first = next(row for row in rows if row.startswith("single exact FK call"))
    single = bench_result["figures"][0]
    assert first.rstrip().endswith(f"{single['bare_fk']:.3g}")
    # the unit conversion itself, on a throughput and a speed-up
    fig = bench.Figure("a", 2.0, "Mconf/s", "value", None, ">= 1", True)
    assert bench.in_bare_fk(fig, 1e-6).bare_fk == 0.5  # 0.5 us per configuration
    fig = bench.Figure("b", 50.0, "x", "value", None, ">= 50", True)
    assert bench.in_bare_fk(fig, 1e-6).bare_fk == 2e4  # 20 ms per simulated second
    memory = bench.Figure("c", 3.0, "MB", "value", None, "<= 200", True)
    assert bench.in_bare_fk(memory, 1.0).bare_fk is None


def test_closed_form_baseline_computes_the_same_positions(arm):
    rng = np.random.default_rng(3)
    thetas = rng.uniform(-np.pi, np.pi, (50, 2))
    eps = rng.uniform(-1e-2, 1e-2, (50, 2, 3))
    exact = arm.forward_kinematics_batch(thetas, eps)[:, :2, 3]
    lin = arm.forward_kinematics_batch(thetas, eps, linearized=True)[:, :2, 3]
    assert_close(np.stack(bench.closed_form_exact(thetas, eps, (0.5, 0.4)), -1), exact, atol=1e-15)
    lin_cf = np.stack(bench.closed_form_linearized(thetas, eps, (0.5, 0.4)), -1)
    assert_close(lin_cf, lin, atol=1e-15)


def test_ik_not_available_is_reported(arm):
    class NoIK:
        pass

    fig = bench._ik_figure(NoIK(), np.random.default_rng(0), 1)
    assert fig.value is None and fig.note == "not available" and fig.ok is None


def test_cli_bench_json_with_a_tiny_size(bench_result):
    machine = bench_result["machine"]
    assert machine["single_threaded"] and machine["size"] == 200
    assert machine["memory_size"] == 2000 and machine["repeats"] == 1
    assert len(bench_result["figures"]) == len(NAMES)


def test_cli_bench_bad_size(capsys):
    assert cli.main(["bench", "--size", "0"]) == 2
    assert capsys.readouterr().err.endswith(
        "semiflex: error: size must be an integer >= 1, got 0\n"
    )


def test_the_nonlinear_figures_scale_with_the_size():
    assert bench._scaled(bench.NONLINEAR_WORKERS, bench.DEFAULT_SIZE, 16) == 10_000
    assert bench._scaled(bench.NONLINEAR_SWEEP, bench.DEFAULT_SIZE, 8) == 480
    assert bench._scaled(bench.NONLINEAR_WORKERS, 200, 16) == 16
    assert bench._scaled(bench.NONLINEAR_WORKERS, 10**8, 16) == 10_000


def test_the_cantilever_of_the_bench_is_tip_loaded_at_alpha():
    # at a small alpha the tip follows the linear cantilever: v = P·L³/(3·E·I) = alpha·L/3
    arm, payload = bench.alpha_cantilever(alpha=1e-3, segments=4)
    eps = arm.deflection(np.zeros(1), payload)
    assert arm.link_lengths[0] == 1.0
    assert eps[0, 1] == pytest.approx(-1e-3 / 3, rel=1e-3)  # gravity along -y bends it down
    assert eps[0, 2] == pytest.approx(-1e-3 / 2, rel=1e-3)  # slope P·L²/(2·E·I)
    section = sf.RectangularSection(width=0.02, height=0.002)
    ei = sf.Material.steel().youngs_modulus * section.iz
    assert payload * 9.81 * 1.0**2 / ei == pytest.approx(1e-3, rel=1e-12)


def test_the_vibration_figures_say_what_was_timed(bench_result):
    figures = {f["name"]: f for f in bench_result["figures"]}
    modes = figures["modes, reference arm, k = 8"]
    assert modes["unit"] == "ms" and modes["note"].startswith(
        "arm.modes(theta=(20, 30) deg, payload=3 kg, count=3, segments=8)"
    )
    sim = figures["simulation, reference arm, k = 4, speed-up over real time"]
    assert sim["unit"] == "x" and sim["note"].startswith(
        "arm.simulate(theta=(20, 30) deg, 1 s, payload=3 kg, segments=4, stages=2)"
    )
    # the accuracy the step was chosen for is reported with it: the simulated tip's
    # frequency against the modes', within the 0.5 % of issue 12
    shift = float(re.search(r"\(([+-][0-9.]+) %\)", sim["note"]).group(1))
    assert abs(shift) < 0.5


def test_the_ring_frequency_of_a_sampled_sine():
    t = np.linspace(0.0, 1.0, 171)  # 6.8 samples per period, as the simulation figure
    assert bench.ring_frequency(t, np.sin(2 * np.pi * 25.0 * t + 0.3)) == pytest.approx(
        25.0, rel=1e-3
    )


def test_the_modes_meet_finite_element_accuracy(bench_result):
    # issue 20, item 2: within 0.05 % of the converged reference at the default k = 8,
    # both beam theories and ur5 (accuracy, not time: asserted)
    figures = {f["name"]: f for f in bench_result["figures"]}
    for name in (
        "modes, reference arm, Euler-Bernoulli, k = 8, largest error of f1..f3",
        "modes, reference arm, Timoshenko, k = 8, largest error of f1..f3",
        "modes, ur5, k = 8, largest error of f1..f3",
    ):
        assert figures[name]["unit"] == "%" and figures[name]["ok"] is True, name
    opensees = figures[
        "modes, reference arm, k = 4 vs OpenSees at 4 elements per link (equal accuracy)"
    ]
    assert (
        opensees["note"] == "openseespy not installed"
        or "OpenSees (elasticBeamColumn" in (opensees["note"])
    )


def test_the_finite_element_codes_are_optional(monkeypatch):
    # without openseespy or exudyn their figures say so and are not judged
    monkeypatch.setattr(bench, "_installed", lambda module: False)
    theta = np.radians([20.0, 30.0])
    figures = [*bench._opensees_figures(np.ones(3), theta, 3.0, 1)]
    figures.append(bench._exudyn_figure(np.ones(3), 1e-3, 1e-4, 3.0, 1))
    assert [f.note for f in figures] == [
        "openseespy not installed",
        "openseespy not installed",
        "exudyn not installed",
    ]
    assert all(f.value is None and f.ok is None and f.target == "<= 1" for f in figures)
    # and the table prints them (semiflex bench on a machine without them)
    machine = {"python": "3", "numpy": "2", "pinocchio": "4", "single_threaded": True}
    machine |= {"repeats": 1, "size": 1, "OPENBLAS_CORETYPE": None}
    result = {"machine": machine, "figures": [asdict(f) for f in figures]}
    text = bench.format_table(result).splitlines()
    rows = [line for line in text if "OpenSees" in line and not line.startswith("- ")]
    assert rows and all("not available" in line for line in rows)


def test_the_floor_of_the_nonlinear_call_gives_its_z_bits():
    """bench.newton_floor: the minimal Newton loop finds the public call's z, bit for bit."""
    from semiflex_pin.paper.rig import ReferenceRig

    rig = ReferenceRig.from_json().beam_model(sf.load_reference_arm(), nonlinear=True, segments=8)
    ur5 = bench.bench_ur5(nonlinear=True).deflection_model
    rng = np.random.default_rng(5)
    cases = [(rig, np.radians([20.0, 30.0])), (rig, np.radians([-70.0, 100.0]))]
    cases += [(ur5, rng.uniform(-1.0, 1.0, 6)) for _ in range(3)]
    for beam, theta in cases:
        for payload in (0.0, 1.0, 2.5):
            floor = bench.newton_floor(beam, theta, payload)
            z = floor()
            assert z.tobytes() == beam.segmented.equilibrium(theta, payload).z.tobytes()
            rows = beam(theta, payload)
            assert rows.tobytes() == beam.segmented.rows(z).tobytes()
            assert floor().tobytes() == z.tobytes()  # after the public call, the same


def test_the_floor_refuses_a_linear_model(arm):
    beam = arm.deflection_model
    with pytest.raises(sf.InvalidOptionError, match="^newton_floor needs a nonlinear BeamModel"):
        bench.newton_floor(beam, np.zeros(2), 1.0)


@pytest.mark.filterwarnings("ignore::semiflex_pin.DynamicsWarning")  # ur5's URDF inertia
def test_the_floor_of_the_modes_gives_their_frequency_bits():
    """bench.modes_floor: the bare Pinocchio and LAPACK calls give the public frequencies."""
    from semiflex_pin.paper.rig import ReferenceRig

    arm = sf.load_reference_arm()
    shear = sf.load_reference_arm()
    shear.set_deflection_model(ReferenceRig.from_json().beam_model(shear, timoshenko=True))
    ur5 = bench.bench_ur5()
    cases = [(arm, np.radians([20.0, 30.0]), 3.0, 8), (arm, np.radians([-70.0, 100.0]), 0.0, 4)]
    cases += [(shear, np.radians([20.0, 30.0]), 3.0, 8)]
    cases += [(ur5, np.array(bench.UR5_THETA), bench.UR5_PAYLOAD, 4)]
    for on, theta, payload, k in cases:
        floor = bench.modes_floor(on, theta, payload, 3, k)
        found = floor()
        public = on.modes(theta, payload=payload, count=3, segments=k).frequencies
        assert found.tobytes() == public.tobytes()
        assert floor().tobytes() == found.tobytes()  # after the public call, the same


def test_the_floor_of_the_modes_refuses_compliant_joints():
    arm = sf.load_reference_arm()
    beam = sf.BeamModel(
        arm,
        arm.deflection_model.sections,
        arm.deflection_model.materials,
        joint_stiffness=1e3,
    )
    with pytest.raises(sf.InvalidOptionError, match="^modes_floor needs flexible links, no comp"):
        bench.modes_floor(beam, np.zeros(2), 1.0)


def test_the_modes_glue_figure_says_what_was_timed(bench_result):
    figures = {f["name"]: f for f in bench_result["figures"]}
    glue = figures["modes glue, reference arm, k = 8"]
    assert glue["unit"] == "ms" and glue["judged"] == "glue share, 1 - floor / public"
    assert glue["note"].startswith("arm.modes ") and "the same frequency bits" in glue["note"]
    assert "the mode shapes, made on first use: " in glue["note"]


def _motor_arm() -> sf.FlexibleArm:
    """A cantilever with a 1 kg motor fixed on it at 0.12 m (a body the statics place)."""
    from helpers import motor_urdf

    arm = sf.FlexibleArm.from_urdf(motor_urdf(0.12, 1.0), tip_frame="tip")
    arm.model.gravity.linear = np.array([0.0, -9.81, 0.0])
    arm.set_deflection_model(sf.BeamModel(arm, sf.CircularSection(0.03), sf.Material.steel()))
    return arm


@pytest.mark.parametrize(
    "build",
    [sf.load_reference_arm, bench.bench_ur5, lambda: bench.bench_chain(6), _motor_arm],
    ids=["reference arm", "ur5", "6-link chain", "motor on a link"],
)
def test_the_pinocchio_statics_gives_the_compiled_rows(build):
    """bench.pinocchio_statics, the plain engine of the special-engine figures, is the model."""
    arm = build()
    plain = bench.pinocchio_statics(arm.deflection_model)
    rng = np.random.default_rng(21)
    for _ in range(4):
        theta = rng.uniform(-1.5, 1.5, len(arm.joint_names))
        payload = float(rng.uniform(0.0, 3.0))
        expected = arm.deflection(theta, payload)
        assert_close(plain(theta, payload), expected, atol=1e-12 * np.abs(expected).max())


def test_the_pinocchio_statics_refuses_what_it_does_not_cover():
    arm = sf.load_reference_arm()
    beam = arm.deflection_model
    stiff = sf.BeamModel(arm, beam.sections, beam.materials, joint_stiffness=1e4)
    nonlinear = sf.NonlinearBeamModel(arm, beam.sections, beam.materials, segments=2)
    for model in (stiff, nonlinear):
        with raises_exactly(
            sf.InvalidOptionError,
            "pinocchio_statics covers linear beam models with rigid joints and no moving "
            f"side branch on a flexible link, got {model!r}",
        ):
            bench.pinocchio_statics(model)


def test_each_special_engine_is_judged_against_the_plain_one(bench_result):
    """Issue 21: a second engine beside Pinocchio is kept with the figure that justifies it."""
    engines = [f for f in bench_result["figures"] if f["name"].startswith("special engine:")]
    assert len(engines) == 5
    for figure in engines:
        assert figure["target"] == ">= 2" and " / " in figure["judged"]
        assert figure["ratio"] is None or figure["ratio"] > 0
