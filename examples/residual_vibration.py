"""Residual vibration after a point-to-point move, and input shaping that removes it.

The reference arm (k = 4 segments per link, 3 kg at the tip) moves from (20°, 30°) to
(50°, −20°) along a 0.5 s quintic; the links ring afterwards at their first mode. The same
move convolved with a ZV and a ZVD input shaper (built from the first mode at the goal)
leaves almost nothing. Prints a table per damping ratio (residual amplitude of the tip
about its static position at the goal, exact and linearised kinematics) and writes
residual_vibration.png.

    python examples/residual_vibration.py [OUT_DIR]     # default: $SEMIFLEX_OUT or a temp dir
"""

from __future__ import annotations

import argparse
import os
import tempfile
from pathlib import Path

import numpy as np

import semiflex_pin as sf
from semiflex_pin.dynamics import ResidualStudy, residual_vibration

#: Damping ratios of the two studies.
RATIOS = (0.0, 0.02)
COLOURS = {"unshaped": "tab:red", "ZV": "tab:blue", "ZVD": "tab:green"}


def write_figure(studies: list[ResidualStudy], path: Path) -> None:
    """Residual |tip − static| against time per study, and exact − linearised tip."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(14, 4.2))
    for ax, study in zip(axes[:2], studies):
        for name, run in study.moves.items():
            t = run.simulation.time
            ax.semilogy(
                t,
                np.maximum(run.residual() * 1e6, 1e-4),
                color=COLOURS[name],
                lw=0.9,
                label=f"{name} (ends {run.move_time:.3f} s)",
            )
            ax.axvline(run.move_time, color=COLOURS[name], ls=":", lw=0.8)
        ax.set_ylim(1e-3, 3e3)
        ax.set_xlabel("time [s]")
        ax.set_ylabel("|tip − static tip at the goal| [µm]")
        ax.set_title(
            f"damping ratio {study.damping_ratio:g}, shapers at {study.shaper_frequency:.2f} Hz"
        )
        ax.legend(loc="lower left", fontsize=8)
        ax.grid(True, which="both", alpha=0.3)
    run = studies[0].moves["unshaped"]
    gap = np.linalg.norm(run.simulation.tip - run.tip_linearized, axis=1)
    axes[2].plot(run.simulation.time, gap * 1e9, color="tab:purple", lw=0.9)
    axes[2].axvline(run.move_time, color="tab:red", ls=":", lw=0.8)
    axes[2].set_xlabel("time [s]")
    axes[2].set_ylabel("|exact − linearised tip| [nm]")
    axes[2].set_title("unshaped: exact vs linearised tip (eq 19)")
    axes[2].grid(True, alpha=0.3)
    fig.suptitle("Reference arm, k = 4, 3 kg: 0.5 s quintic from (20°, 30°) to (50°, −20°)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(out_dir: str | None = None) -> None:
    out = Path(out_dir or os.environ.get("SEMIFLEX_OUT") or tempfile.mkdtemp())
    out.mkdir(parents=True, exist_ok=True)
    arm = sf.load_reference_arm()
    studies = [residual_vibration(arm, damping_ratio=zeta) for zeta in RATIOS]
    for study in studies:
        print(study.table())
        print()
    path = out / "residual_vibration.png"
    write_figure(studies, path)
    print(f"wrote {path}")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out_dir", nargs="?", default=None)
    main(parser.parse_args().out_dir)
