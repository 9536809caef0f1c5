"""Generate SYNTHETIC raw gauge readings of the paper's sweep from the rig's beam model.

The paper publishes no raw data, so semiflex_pin ships readings made by this script:
urdf/semiflex_2dof_synthetic_readings.csv (`--deflection measured` reads it). For every
configuration of the paper's sweep (θ1 = 44 … 69°, θ2 = −35 … 60°, 0 … 3 kg) and each link,
the beam model's loads give the strains at gauge stations 1 and 2 (upper and lower surface,
axial force and bending moment) and the deflections at gauge 3 and at the tip (the
Euler–Bernoulli deflection curve); then seeded Gaussian gauge noise is added:
σ = 2 µε per strain gauge and σ = 1 µm per deflection reading.

    python examples/make_synthetic_readings.py                 # into $SEMIFLEX_OUT or a temp dir
    python examples/make_synthetic_readings.py --out urdf/semiflex_2dof_synthetic_readings.csv
"""

from __future__ import annotations

import argparse
import os
import tempfile
from pathlib import Path

import numpy as np

import semiflex_pin as sf
from semiflex_pin.paper.experiment import SYNTHETIC_READINGS, arm_for_rig
from semiflex_pin.paper.gauges import GaugeLayout, simulate_readings
from semiflex_pin.paper.measured import DEFAULT_DISPLACEMENT_NOISE, DEFAULT_STRAIN_NOISE
from semiflex_pin.paper.readings import readings_csv_text, write_readings
from semiflex_pin.paper.rig import ReferenceRig
from semiflex_pin.paper.sweep import paper_sweep

#: Seed of the noise: the same seed gives the same file, byte for byte.
SEED = 2012
#: Gauge noise, one standard deviation: strain [-] and deflection [m].
STRAIN_NOISE = DEFAULT_STRAIN_NOISE  # 2 µε
DISPLACEMENT_NOISE = DEFAULT_DISPLACEMENT_NOISE  # 1 µm
#: Gauge stations as fractions of each link's length.
LAYOUT = GaugeLayout(gauge1=0.25, gauge2=0.75, gauge3=0.8)


def make_readings_text(seed: int = SEED) -> str:
    """The CSV text of the synthetic readings (deterministic for a given seed)."""
    rig = ReferenceRig.from_json()
    arm = arm_for_rig(rig)
    sweep = paper_sweep()
    theta_deg = np.stack([sweep.theta1_deg, sweep.theta2_deg], axis=-1)
    theta, link, columns = simulate_readings(
        arm.deflection_model,
        theta_deg,
        sweep.load_kg,
        layout=LAYOUT,
        strain_noise=STRAIN_NOISE,
        displacement_noise=DISPLACEMENT_NOISE,
        rng=np.random.default_rng(seed),
    )
    comment = (
        "SYNTHETIC raw readings, not measured: the paper publishes no raw data.\n"
        "Made by examples/make_synthetic_readings.py (semiflex_pin "
        f"{sf.__version__}, seed {seed}) from the rig's Euler-Bernoulli beam model\n"
        f"(bar {rig.width * 1e3:g} mm wide x {rig.height * 1e3:g} mm high, E = "
        f"{rig.youngs_modulus / 1e9:g} GPa) plus Gaussian gauge noise: strain sigma = "
        f"{STRAIN_NOISE * 1e6:g} microstrain, deflection sigma = {DISPLACEMENT_NOISE * 1e6:g} um.\n"
        "Angles are the joint angles of the kinematics (theta1 = paper's printed angle + 40 deg).\n"
        "Columns: see docs/paper.md, section 'Measured deflection'."
    )
    return readings_csv_text(theta, link, columns, comment=comment, source="SYNTHETIC")


def main(argv: list[str] | None = None) -> Path:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=None, help="CSV file to write")
    parser.add_argument("--seed", type=int, default=SEED, help=f"noise seed (default {SEED})")
    args = parser.parse_args(argv)
    out = args.out
    if out is None:
        folder = Path(os.environ.get("SEMIFLEX_OUT") or tempfile.mkdtemp(prefix="semiflex-"))
        out = folder / SYNTHETIC_READINGS
    path = write_readings(out, make_readings_text(args.seed))
    print(f"wrote SYNTHETIC readings to {path}")
    return path


if __name__ == "__main__":
    main()
