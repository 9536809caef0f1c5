"""The reference arm in meshcat: rigid ghost, exaggerated deflection, the paper's sweep."""

import os
import sys
import tempfile
from pathlib import Path

import numpy as np

import semiflex_pin as sf


def main(out_dir: str | None = None) -> None:
    out = Path(out_dir or os.environ.get("SEMIFLEX_OUT") or tempfile.mkdtemp())
    out.mkdir(parents=True, exist_ok=True)
    arm = sf.load_reference_arm()  # the rig's beam model is attached
    theta = np.radians([20.0, 30.0])  # [rad]
    viewer = arm.show(theta, payload=2.0)  # exaggeration chosen automatically
    print(f"live viewer at {viewer.url()}: deflection shown x{viewer.exaggeration:g}")
    viewer.save_html(out / "reference_arm.html")
    viewer.update(theta, payload=2.0, exaggerate=500.0, linearized=True)  # eq (19) blocks
    viewer.animate_sweep(payload=2.0)  # the paper's 120 configurations, with tip traces
    page = viewer.save_html(out / "reference_sweep.html")
    print(f"sweep shown x{viewer.exaggeration:g}; true max |linearised - exact| at the tip")
    print(f"  over the sweep: {viewer.sweep_gap:.2e} m; open {page} in a browser (offline)")
    viewer.close()


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else None)
