"""Workspace error map: where the first-order model (eq 19) is off, and how far the load bends.

Evaluates the reference arm on a 300 x 300 grid of joint angles (90,000 configurations,
vectorised: deflection model, exact, linearised and rigid kinematics), prints the worst
points and the throughput, checks a batch against single calls, and writes the heat maps
and the raw array into OUT_DIR/error_map/.

    python examples/error_map.py [OUT_DIR]     # default: $SEMIFLEX_OUT or a temp dir
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

import numpy as np

import semiflex_pin as sf
from semiflex_pin.workspace import error_map, write_error_map


def main(out_dir: str | None = None) -> None:
    out = out_dir or os.environ.get("SEMIFLEX_OUT") or tempfile.mkdtemp()
    arm = sf.load_reference_arm()

    # batches: any number of configurations at once, equal to the single calls
    rng = np.random.default_rng(0)
    thetas = rng.uniform(-np.pi, np.pi, (100_000, 2))  # [rad]
    payloads = rng.uniform(0.0, 3.0, 100_000)  # [kg]
    start = time.perf_counter()
    tips = arm.tip_position_batch(thetas, payloads)  # (N, 3) [m], deflection model + FK
    elapsed = time.perf_counter() - start
    print(f"tip_position_batch: {len(tips):,} configurations in {elapsed * 1e3:.0f} ms")
    single = arm.tip_position(thetas[7], payloads[7])
    print(f"row 7, batch vs single call: {np.abs(tips[7] - single).max():.1e} m apart")

    emap = error_map(arm, resolution=300, payload=2.0)
    n = emap.resolution
    print(f"{n} x {n} error map, payload {emap.payload:g} kg, in {emap.seconds:.2f} s")
    for channel in ("linearization_error", "tip_deflection"):
        value, t1, t2 = emap.worst(channel)
        print(
            f"  max {channel} = {value:.3e} m at theta = "
            f"({np.degrees(t1):.1f}, {np.degrees(t2):.1f}) deg"
        )
    # the map's files are one result set: they replace the folder error_map/ whole
    for path in write_error_map(emap, os.path.join(out, "error_map")):
        print(f"wrote {path}")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out_dir", nargs="?", default=None)
    main(parser.parse_args().out_dir)
