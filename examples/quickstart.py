"""Load the reference arm, deflect its links, and compare exact and linearised kinematics."""

import numpy as np

import semiflex_pin as sf


def main() -> None:
    arm = sf.load_reference_arm()
    theta = np.radians([20.0, 30.0])  # [rad]
    deflection = np.array(
        [
            [2.0e-6, -3.0e-4, -8.0e-4],  # link1: dx [m], dy [m], dphi [rad]
            [1.0e-6, -1.5e-4, -5.0e-4],  # link2
        ]
    )
    rigid = arm.forward_kinematics(theta)
    exact = arm.forward_kinematics(theta, deflection)
    lin = arm.forward_kinematics(theta, deflection, linearized=True)
    print(f"rigid tip      [m]: {rigid[:2, 3]}")
    moved = np.linalg.norm(exact[:2, 3] - rigid[:2, 3])
    print(f"exact tip      [m]: {exact[:2, 3]}  (moved {moved:.3e} m)")
    print(f"linearised tip [m]: {lin[:2, 3]}")
    print(f"linearised - exact [m]: {lin[:2, 3] - exact[:2, 3]}")
    actual = arm.forward_kinematics(theta, deflection, frame="link1_actual")
    print(f"link1's actual frame O_1^a in O0:\n{actual}")


if __name__ == "__main__":
    main()
