"""The outputs kept across the rewrite for scale (issue 20), and the file that stores them.

Issue 20 rewrote the hot paths, the Pinocchio Data handling and the segmented statics with
"nothing here may change a result beyond round-off ... tested against today's outputs on
five arms". :func:`outputs` computes those outputs: on the five arms of
``helpers.FIVE_ARMS`` (the reference arm, ur5, panda, a generated 20-link chain, a side
branch on a prismatic mimic joint) everything :func:`helpers.copy_results` gives (FK exact
and linearised, deflections, batches, Jacobians, total Jacobians, the compensating IK,
wrenches, payload bodies, joint deflections); the nonlinear beams (k = 4) on the reference
arm and ur5; and the modes of both (consistent mass, new in issue 20, so kept from then on).

``tests/data/golden.npz`` holds them as computed at the end of issue 20; tests/test_golden.py
compares the code of the day against it. Before it was written, the same outputs of the
code of the day the issue was filed (91cdade) were compared with these: see that module.

Write the file again (only when a change of result is intended and explained in the
CHANGELOG) with::

    python tests/golden.py
"""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

import numpy as np
from helpers import FIVE_ARMS, UR5_SECTIONS, copy_results, flat_results, reference_arm, ur5_arm

import semiflex_pin as sf
from semiflex_pin.paper.rig import ReferenceRig

#: Where the stored outputs are.
GOLDEN = Path(__file__).resolve().parent / "data" / "golden.npz"

#: The configurations of the nonlinear and modal outputs [rad] and the payload [kg].
THETA_DEG = (50.0, -20.0, 20.0, 30.0)
PAYLOAD = 1.3


def _as_array(value: object) -> np.ndarray:
    """A leaf of the results as a float array (an error's message as its UTF-8 bytes)."""
    if isinstance(value, str):
        return np.frombuffer(value.encode(), np.uint8).astype(float)
    return np.asarray(value, dtype=float)


def _nonlinear_outputs(name: str, arm: sf.FlexibleArm) -> dict[str, np.ndarray]:
    """Deflections, tip and batch of the arm's nonlinear beam at k = 4, and its modes."""
    n = len(arm.joint_names)
    theta = np.radians(np.resize(THETA_DEG, n))
    thetas = np.radians(np.resize([50.5, 12.25, 69.0, 60.0], (3, n)))
    modes = arm.modes(theta, PAYLOAD, count=3, segments=4)
    out = {
        f"{name}|modes|frequencies": modes.frequencies,
        f"{name}|modes|vectors": modes.vectors,
    }
    if name == "reference arm":
        beam = ReferenceRig.from_json().beam_model(arm, nonlinear=True, segments=4)
    else:
        beam = sf.BeamModel(arm, UR5_SECTIONS, sf.Material.aluminium(), nonlinear=True, segments=4)
    arm.set_deflection_model(beam)
    out[f"{name}|nonlinear|deflection"] = arm.deflection(theta, PAYLOAD)
    out[f"{name}|nonlinear|tip"] = arm.tip_position(theta, PAYLOAD)
    out[f"{name}|nonlinear|batch"] = arm.deflection_batch(thetas, [0.0, PAYLOAD, 3.0])
    return out


def outputs() -> dict[str, np.ndarray]:
    """Every kept output by name: ``arm|call|leaf`` as float arrays."""
    out: dict[str, np.ndarray] = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the linearisation and beam-range warnings
        for name, build in FIVE_ARMS.items():
            for k, result in enumerate(copy_results(build(), False)):
                for j, leaf in enumerate(flat_results(result)):
                    out[f"{name}|{k}|{j}"] = _as_array(leaf)
        for name, build in (("reference arm", reference_arm), ("ur5", lambda: ur5_arm(beam=True))):
            out.update(_nonlinear_outputs(name, build()))
    return out


def main() -> int:
    """Write :data:`GOLDEN` from this code's outputs."""
    found = outputs()
    GOLDEN.parent.mkdir(exist_ok=True)
    np.savez_compressed(GOLDEN, **found)
    print(f"{GOLDEN}: {len(found)} outputs")
    return 0


if __name__ == "__main__":
    sys.exit(main())
