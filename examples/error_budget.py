"""Error budget: kinematic and static linearisation, shear, weight placement, as tip errors.

Over the paper's sweep on the reference arm (480 configurations, 0-3 kg) and over a UR5
whose upper arm and forearm are aluminium tubes (60 x 3 mm and 50 x 3 mm; 400 seeded
random configurations, 0-3 kg at tool0), each error source's maximum and median tip error
(semiflex_pin.paper.budget.error_budget). Prints the table, writes error_budget.md,
error_budget.csv and error_budget.png.

    python examples/error_budget.py [OUT_DIR]     # default: $SEMIFLEX_OUT or a temp dir
"""

from __future__ import annotations

import argparse
import csv
import os
import tempfile
import time
from pathlib import Path

import example_robot_data
import numpy as np

import semiflex_pin as sf
from semiflex_pin.paper.budget import SOURCES, ErrorBudget, error_budget, paper_budget
from semiflex_pin.paper.sweep import PAPER_MAX_DPX

UR5_CONFIGURATIONS = 400
UR5_SEED = 0


def ur5_budget() -> ErrorBudget:
    """The budget of the flexible UR5 over seeded random joint angles and payloads."""
    arm = sf.FlexibleArm.from_urdf(
        example_robot_data.load("ur5").urdf,
        flexible_links=["upper_arm_link", "forearm_link"],
        dofs="spatial",
        tip_frame="tool0",
    )
    sections = {
        "upper_arm_link": sf.TubeSection(outer_diameter=0.06, wall_thickness=0.003),
        "forearm_link": sf.TubeSection(outer_diameter=0.05, wall_thickness=0.003),
    }
    beam = sf.BeamModel(arm, sections, sf.Material.aluminium())
    rng = np.random.default_rng(UR5_SEED)
    thetas = rng.uniform(-np.pi, np.pi, (UR5_CONFIGURATIONS, 6))
    payloads = rng.uniform(0.0, 3.0, UR5_CONFIGURATIONS)
    return error_budget(beam, thetas, payloads, case="ur5")


def plot(budgets: list[ErrorBudget], path: Path) -> Path:
    """Per-configuration tip errors of each source (box: quartiles, whiskers: range)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(budgets), figsize=(6.2 * len(budgets), 4.6))
    floor = 1e-12  # errors below (zero for the rig's uniform bars) drawn at the floor
    for ax, budget in zip(np.atleast_1d(axes), budgets):
        shown = [*budget.sources, budget.deflection]
        data = [np.maximum(s.errors, floor) for s in shown]
        ax.boxplot(data, whis=(0, 100), widths=0.5)
        ax.plot(range(1, len(shown) + 1), [max(s.max, floor) for s in shown], "v", color="C3")
        ax.set_xticks(range(1, len(shown) + 1))
        ax.set_xticklabels([s.name.replace(" ", "\n") for s in shown], fontsize=8)
        ax.set_yscale("log")
        ax.set_ylabel("tip error [m]")
        ax.set_title(
            f"{budget.case}: {budget.configurations} configurations, k = {budget.segments}"
        )
        ax.grid(True, which="both", axis="y", alpha=0.3)
        if budget.case == "paper sweep":
            ax.axhline(PAPER_MAX_DPX, color="C1", ls="--", lw=1)
            ax.text(0.6, PAPER_MAX_DPX * 1.3, "paper: max |dpx| 6.3e-8 m", color="C1", fontsize=8)
    fig.suptitle("Error budget of the tip position (triangles: maxima)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main(out_dir: str | None = None) -> None:
    out = Path(out_dir or os.environ.get("SEMIFLEX_OUT") or tempfile.mkdtemp())
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    budgets = [paper_budget(), ur5_budget()]
    elapsed = time.perf_counter() - start
    print(f"error budgets in {elapsed:.1f} s")
    header = f"{'case':12s} {'source':24s} {'max [m]':>9s} {'median [m]':>10s}"
    print(header)
    for budget in budgets:
        for s in (*budget.sources, budget.deflection):
            print(f"{budget.case:12s} {s.name:24s} {s.max:9.2e} {s.median:10.2e}")
        print(
            f"{'':12s} dominant: {budget.dominant.name}; nonlinear k = {budget.segments} "
            f"(tips moved {budget.segment_change:.1e} m from k = {budget.segments // 2})"
        )
    markdown = ["| case | " + " | ".join(SOURCES) + " | deflection (scale) |"]
    markdown.append("|---" * (len(SOURCES) + 2) + "|")
    for budget in budgets:
        cells = [f"{s.max:.2g} / {s.median:.2g}" for s in (*budget.sources, budget.deflection)]
        markdown.append(f"| {budget.case} | " + " | ".join(cells) + " |")
    table = out / "error_budget.md"
    table.write_text(
        "Tip error, max / median [m]\n\n" + "\n".join(markdown) + "\n", encoding="utf-8"
    )
    with open(out / "error_budget.csv", "w", newline="", encoding="utf-8") as f:
        writer = csv.DictWriter(f, fieldnames=["case", "source", "compared", "max_m", "median_m"])
        writer.writeheader()
        for budget in budgets:
            writer.writerows(budget.rows())
    path = plot(budgets, out / "error_budget.png")
    print(f"wrote {table}, {out / 'error_budget.csv'}, {path}")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", nargs="?", default=None, help="output directory")
    main(parser.parse_args().out)
