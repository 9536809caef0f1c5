"""Compensation study: tip error of rigid, linearised- and exact-compensated IK over the workspace.

For a polar grid of targets in the reference arm's workspace and payloads 0-3 kg, solve the
IK three ways - rigid (deflection ignored), compensated with the linearised kinematics (eq 19
blocks) and compensated with the exact kinematics - and evaluate each solution on the exact
model with the deflection of the arm's beam model at that configuration. Prints max/median
errors per payload and writes compensation_study.png.

    python examples/compensation_study.py [OUT_DIR]     # default: $SEMIFLEX_OUT or a temp dir
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np

import semiflex_pin as sf

#: Target grid: radii from joint 1 [m] and polar angles in O0 [deg] (x horizontal, y up).
RADII = np.linspace(0.2, 0.85, 14)
ANGLES_DEG = np.linspace(-60.0, 120.0, 19)
PAYLOADS = np.array([0.0, 1.0, 2.0, 3.0])  # [kg]
METHODS = (
    ("rigid IK", False, False),
    ("linearised-compensated", True, True),
    ("exact-compensated", True, False),
)


def run_study(arm: sf.FlexibleArm) -> dict[str, np.ndarray]:
    """Tip errors [m] (method, payload, target) on the exact model, and iteration counts."""
    r, a = np.meshgrid(RADII, np.radians(ANGLES_DEG), indexing="ij")
    targets = np.column_stack([(r * np.cos(a)).ravel(), (r * np.sin(a)).ravel()])
    errors = np.zeros((len(METHODS), len(PAYLOADS), len(targets)))
    iterations = np.zeros_like(errors, dtype=int)
    for p, payload in enumerate(PAYLOADS):
        for t, target in enumerate(targets):
            for m, (_, compensate, linearized) in enumerate(METHODS):
                res = arm.solve_ik(
                    target, payload=payload, compensate=compensate, linearized=linearized
                )
                err = sf.tip_error(arm, res.theta, target, payload)
                errors[m, p, t] = np.linalg.norm(err)
                iterations[m, p, t] = res.iterations
    return {"targets": targets, "errors": errors, "iterations": iterations}


def plot(study: dict[str, np.ndarray], path: Path) -> Path:
    """Error vs payload (median and range) and error maps at the largest payload."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm

    errors, targets = study["errors"], study["targets"]
    fig, axes = plt.subplots(1, 3, figsize=(14, 4.3))
    ax = axes[0]
    floor = 1e-16  # the exact-compensated errors are rounding noise: plot them at >= 1e-16
    for (label, _, _), e, colour in zip(METHODS, errors, ("C3", "C1", "C2")):
        e = np.maximum(e, floor)
        ax.fill_between(PAYLOADS, e.min(axis=1), e.max(axis=1), color=colour, alpha=0.2)
        ax.plot(PAYLOADS, np.median(e, axis=1), "o-", color=colour, label=f"{label} (median)")
        ax.plot(PAYLOADS, e.max(axis=1), "--", color=colour, lw=0.8)
    ax.set_yscale("log")
    ax.set_xlabel("payload [kg]")
    ax.set_ylabel("tip error on the exact model [m]")
    ax.set_title("median (line), max (dashed), range (band)")
    ax.legend(fontsize=8, loc="center right")
    ax.grid(True, which="both", alpha=0.3)
    for ax, m in zip(axes[1:], (0, 1)):
        e = errors[m, -1]
        sc = ax.scatter(
            targets[:, 0], targets[:, 1], c=e, cmap="viridis", norm=LogNorm(e.min(), e.max()), s=18
        )
        ax.set_aspect("equal")
        ax.set_xlabel("target x in O0 [m]")
        ax.set_ylabel("target y in O0 [m]")
        ax.set_title(f"{METHODS[m][0]}, payload {PAYLOADS[-1]:g} kg")
        fig.colorbar(sc, ax=ax, label="tip error [m]")
    fig.suptitle("Reference arm: tip error left by IK once the links deflect (beam model)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main(out_dir: str | None = None) -> None:
    out = Path(out_dir or os.environ.get("SEMIFLEX_OUT") or tempfile.mkdtemp())
    out.mkdir(parents=True, exist_ok=True)
    arm = sf.load_reference_arm()
    start = time.perf_counter()
    study = run_study(arm)
    elapsed = time.perf_counter() - start
    errors, its = study["errors"], study["iterations"]
    count = errors.shape[1] * errors.shape[2] * errors.shape[0]
    print(
        f"{errors.shape[2]} targets x {len(PAYLOADS)} payloads x 3 methods = {count} IK solves "
        f"in {elapsed:.2f} s"
    )
    print(f"{'payload':>8s}  {'method':24s} {'max [m]':>10s} {'median [m]':>11s} {'iter':>6s}")
    for p, payload in enumerate(PAYLOADS):
        for m, (label, _, _) in enumerate(METHODS):
            e = errors[m, p]
            print(
                f"{payload:6.1f} kg  {label:24s} {e.max():10.3e} {np.median(e):11.3e} "
                f"{its[m, p].mean():4.1f}/{its[m, p].max()}"
            )
    path = plot(study, out / "compensation_study.png")
    print(f"wrote {path}")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", nargs="?", default=None, help="output directory")
    main(parser.parse_args().out)
