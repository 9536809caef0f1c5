"""Make two links of example-robot-data's UR5 flexible, save the extended URDF, deflect it."""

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
    arm = sf.FlexibleArm.from_urdf(
        example_robot_data.load("ur5").urdf,
        flexible_links=["upper_arm_link", "forearm_link"],
        dofs="spatial",
        tip_frame="tool0",
    )
    print(arm)
    print("link lengths [m]:", arm.link_lengths)
    theta = np.array([0.0, -1.2, 1.4, -0.4, 1.2, 0.0])  # [rad]
    deflection = np.zeros(arm.deflection_shape)
    deflection[:, 1] = -1e-3  # 1 mm along y of each distal frame [m]
    deflection[:, 5] = -2e-3  # 2 mrad about z [rad]
    rigid = arm.forward_kinematics(theta)[:3, 3]
    bent = arm.forward_kinematics(theta, deflection)[:3, 3]
    lin = arm.forward_kinematics(theta, deflection, linearized=True)[:3, 3]
    print(
        f"tool0 moves by {np.linalg.norm(bent - rigid) * 1e3:.3f} mm; "
        f"linearised - exact = {np.linalg.norm(lin - bent):.2e} m"
    )
    path = arm.save_urdf(out / "ur5_flexible.urdf")
    print(f"extended URDF written to {path}")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else None)
