"""Calibrating a real arm: identify joint and link stiffnesses from tracker measurements.

The reference arm with 30 x 20 mm aluminium strips and joint springs has a hidden truth
(joint1 2.5e4, joint2 0.8e4 N·m/rad against nominal 2e4 and 1e4; link1 a strip 21 mm
high of the same area): a simulated laser tracker (σ = 20 µm) measures the tip. A
D-optimal design picks 12 loaded poses out of 200 candidates (each against an unloaded
reference at its pose), the identification fits joint1.k, joint2.k and link1.EIz with
their error bars, the identified model predicts 20 poses never measured, and the
compensating IK with it puts the tip on target. Prints the tables; writes calibration.png
(identified values with 95 % error bars against the truth; on the held-out poses, the
predicted minus the measured tip with its 95 % band) and the poses to measure, poses.csv.

    python examples/calibration.py [OUT_DIR]     # default: $SEMIFLEX_OUT or a temp dir
"""

from __future__ import annotations

import argparse
import os
import tempfile
import warnings
from pathlib import Path

import numpy as np

import semiflex_pin as sf

SIGMA = 2e-5  # the tracker's noise [m]
NAMES = ["joint1.k", "joint2.k", "link1.EIz"]
MATERIAL = sf.Material.aluminium()
NOMINAL_SECTION = sf.RectangularSection(0.03, 0.02)
TRUE_SECTION = sf.RectangularSection(0.03 * 0.02 / 0.021, 0.021)  # same area, 21 mm high


def models(arm: sf.FlexibleArm) -> tuple[sf.BeamModel, sf.BeamModel]:
    """(the nominal model, the hidden truth)."""
    nominal = sf.BeamModel(
        arm, NOMINAL_SECTION, MATERIAL, joint_stiffness={"joint1": 2e4, "joint2": 1e4}
    )
    truth = sf.BeamModel(
        arm,
        {"link1": TRUE_SECTION, "link2": NOMINAL_SECTION},
        MATERIAL,
        joint_stiffness={"joint1": 2.5e4, "joint2": 0.8e4},
    )
    return nominal, truth


def truth_values() -> dict[str, float]:
    return {
        "joint1.k": 2.5e4,
        "joint2.k": 0.8e4,
        "link1.EIz": MATERIAL.youngs_modulus * TRUE_SECTION.iz,
    }


def tracker(arm, truth, thetas, payloads, rng=None) -> np.ndarray:
    """The tips the hidden truth puts there (its own rows and joint deflections), plus noise."""
    eps = truth.batch(thetas, payloads)
    dth = truth.joint_deflection_batch(thetas, payloads)
    tips = np.array(
        [
            arm.forward_kinematics(t, e, joint_deflection=d)[:3, 3]
            for t, e, d in zip(thetas, eps, dth)
        ]
    )
    return tips if rng is None else tips + SIGMA * rng.standard_normal(tips.shape)


def main(out_dir: str | None = None) -> None:
    out = Path(out_dir or os.environ.get("SEMIFLEX_OUT") or tempfile.mkdtemp())
    out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(2026)
    arm = sf.load_reference_arm()
    nominal, truth = models(arm)
    arm.set_deflection_model(nominal)

    # the design: 12 of 200 candidate poses, each at 2 or 5 kg
    candidates = rng.uniform(-2.0, 2.0, (200, 2))
    masses = rng.choice([2.0, 5.0], 200)
    design = sf.design_experiment(
        arm, candidates, 12, NAMES, sigma=SIGMA, payloads=masses, differential=True
    )
    print(design.to_markdown())
    poses = design.to_csv(out / "poses.csv")

    # the measurements: the tracker at the design's rows and their references
    template = sf.Measurements.from_csv(poses, tips=False)
    tips = tracker(arm, truth, template.thetas, np.array(template.payloads), rng)
    meas = sf.Measurements(
        template.thetas,
        tips,
        template.payloads,
        sigma=SIGMA,
        reference=template.reference.tolist(),
    )
    result = sf.identify(arm, meas, NAMES)
    true = truth_values()
    print(f"{'parameter':10s} {'identified':>11s} {'± std':>9s} {'truth':>10s} {'error/std':>9s}")
    for n in NAMES:
        z = (result.parameters[n] - true[n]) / result.std[n]
        print(f"{n:10s} {result.parameters[n]:11.5g} {result.std[n]:9.2g} {true[n]:10.5g} {z:9.2f}")
    print(f"residual RMS / (σ·√2) = {result.rms / (SIGMA * np.sqrt(2)):.2f}")

    # held-out poses: the identified model's prediction against the truth (no noise)
    held = rng.uniform(-2.0, 2.0, (20, 2))
    measured = tracker(arm, truth, held, np.full(20, 2.0))
    predicted, std = result.predict(held, 2.0)
    rigid = np.array([arm.forward_kinematics(t)[:3, 3] for t in held])
    nominal_tips = arm.tip_position_batch(held, 2.0)
    error = np.linalg.norm(predicted - measured, axis=1)
    before = np.linalg.norm(nominal_tips - measured, axis=1)
    print(
        f"held-out poses, 2 kg: nominal model off by up to {before.max() * 1e6:.0f} µm, "
        f"identified by up to {error.max() * 1e6:.1f} µm (its predicted std up to "
        f"{np.linalg.norm(std, axis=1).max() * 1e6:.1f} µm)"
    )

    # compensating IK with the identified model; the truth checks where the tip goes
    target = np.array([0.6, 0.3])
    for label, model in (("nominal", nominal), ("identified", result.model)):
        arm.set_deflection_model(model)
        theta = arm.solve_ik(target, payload=2.0, tol=1e-10).theta
        reached = tracker(arm, truth, theta[None], np.array([2.0]))[0]
        print(
            f"compensating IK with the {label} model: the true tip is "
            f"{np.linalg.norm(reached[:2] - target) * 1e6:.1f} µm off target"
        )
    arm.set_deflection_model(nominal)
    path = plot(result, true, measured - rigid, predicted - rigid, std, out / "calibration.png")
    print(f"wrote {poses}, {path}")


def plot(result, true, measured, predicted, std, path: Path) -> Path:
    """Identified values with 95 % error bars against the truth; predicted vs measured."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (left, right) = plt.subplots(1, 2, figsize=(10.5, 4.2))
    x = np.arange(len(result.names))
    ratio = [result.parameters[n] / true[n] for n in result.names]
    bars = [1.96 * result.std[n] / true[n] for n in result.names]
    left.errorbar(x, ratio, yerr=bars, fmt="o", capsize=5, label="identified ± 95 %")
    left.plot(x, [result.nominal[n] / true[n] for n in result.names], "x", label="nominal")
    left.axhline(1.0, color="k", lw=1, label="truth")
    left.set_xticks(x)
    left.set_xticklabels(result.names)
    left.set_ylabel("value / truth")
    left.set_title("identified stiffnesses")
    left.legend(fontsize=8)
    um = 1e6
    poses = np.arange(measured.shape[0])
    for axis, marker in ((0, "o"), (1, "s")):
        right.errorbar(
            poses + 0.15 * axis,
            (predicted[:, axis] - measured[:, axis]) * um,
            yerr=1.96 * std[:, axis] * um,
            fmt=marker,
            ms=4,
            capsize=2,
            label=f"{'xy'[axis]}",
        )
    right.axhline(0.0, color="k", lw=1)
    right.set_xlabel("held-out pose")
    right.set_ylabel("predicted − measured tip [µm]")
    scale = np.abs(measured[:, :2]).max() * 1e3
    right.set_title(f"20 held-out poses, 2 kg (deflections up to {scale:.1f} mm; bars: 95 %)")
    right.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", nargs="?", default=None, help="output directory")
    with warnings.catch_warnings():
        # the hidden truth is the linear beam model itself: its range warning (how far
        # the linear model is from the real beam's) says nothing about this simulation
        warnings.simplefilter("ignore", sf.BeamRangeWarning)
        main(parser.parse_args().out)
