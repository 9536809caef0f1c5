"""example-robot-data's UR5 with two flexible tube links, deflected under 3 kg, in meshcat."""

import os
import sys
import tempfile
from pathlib import Path

import example_robot_data
import numpy as np

import semiflex_pin as sf


def main(out_dir: str | None = None) -> None:
    out = Path(out_dir or os.environ.get("SEMIFLEX_OUT") or tempfile.mkdtemp())
    out.mkdir(parents=True, exist_ok=True)
    ur5 = sf.FlexibleArm.from_urdf(
        example_robot_data.load("ur5").urdf,
        flexible_links=["upper_arm_link", "forearm_link"],
        dofs="spatial",
        tip_frame="tool0",
    )
    section = sf.TubeSection(outer_diameter=0.08, wall_thickness=0.004)
    ur5.set_deflection_model(sf.BeamModel(ur5, section, sf.Material.aluminium()))
    theta = np.array([0.3, -1.0, 1.2, -1.5, -1.57, 0.0])  # [rad]
    viewer = ur5.show(theta, payload=3.0)
    tip = np.linalg.norm(ur5.tip_position(theta, 3.0) - ur5.forward_kinematics(theta)[:3, 3])
    print(f"tool0 moves {tip * 1e3:.3f} mm; shown x{viewer.exaggeration:g}")
    print(f"wrote {viewer.save_html(out / 'ur5.html')}")
    viewer.close()


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else None)
