"""Drilling with the reference arm: compensating IK with a 50 N process force and compliant joints.

The spindle (1 kg, its centre of mass 5 cm along the tool axis) drills a hole at a point of
the plane; the drill pushes back on the tip with 50 N along the tool axis (a wrench in the
tip frame, ``expressed="local"``: it turns with the tool). The joints are harmonic drives of
2e4 N·m/rad. The compensating IK finds the joint angles that put the bent tip, joints
given, on the hole; the residual is checked here with the arm's own forward kinematics at
θ + Δθ with the links' deflection ε, both at that θ. Then what each part of the
compensation is worth: the tip miss when the IK ignores the drill force, the joints' give,
or everything (rigid IK). Last, the same with the geometrically nonlinear beams.
"""

from __future__ import annotations

import numpy as np

import semiflex_pin as sf

HOLE = np.array([0.6, 0.3])  # [m], in the base frame
DRILL = sf.Wrench("tip", force=(-50.0, 0.0, 0.0), expressed="local")  # [N], along the tool
SPINDLE = sf.Payload(1.0, com=(0.05, 0.0, 0.0))  # [kg], [m] in the tip frame
JOINT_STIFFNESS = 2e4  # [N·m/rad], every joint


def drilling_arm(nonlinear: bool = False, joints: float | None = JOINT_STIFFNESS) -> sf.FlexibleArm:
    """The reference arm, its bars' beam model with compliant joints attached.

    Args:
        nonlinear: Geometrically nonlinear beams (8 segments per link).
        joints: The joints' stiffness [N·m/rad]; None: rigid joints.
    """
    arm = sf.load_reference_arm()
    bars = arm.deflection_model
    model = sf.BeamModel(
        arm, bars.sections, bars.materials, nonlinear=nonlinear, joint_stiffness=joints
    )
    arm.set_deflection_model(model)
    return arm


def miss(arm: sf.FlexibleArm, theta: np.ndarray) -> float:
    """How far the drilling tip is from the hole at θ [m]: exact FK at θ + Δθ with ε."""
    eps = arm.deflection(theta, SPINDLE, loads=[DRILL])
    dtheta = arm.joint_deflection(theta, SPINDLE, loads=[DRILL])
    tip = arm.forward_kinematics(theta, eps, joint_deflection=dtheta)[:2, 3]
    return float(np.linalg.norm(tip - HOLE))


def main() -> None:
    for nonlinear in (False, True):
        arm = drilling_arm(nonlinear)
        print(
            f"{'nonlinear' if nonlinear else 'linear'} beams, joints at {JOINT_STIFFNESS:g} N·m/rad"
        )
        res = arm.solve_ik(HOLE, payload=SPINDLE, loads=[DRILL])
        dtheta = arm.joint_deflection(res.theta, SPINDLE, loads=[DRILL])
        print(f"  theta = {np.round(res.theta, 6)} rad, joints give {dtheta} rad")
        residual = miss(arm, res.theta)
        print(f"  residual on the hole: {residual:.1e} m ({res.iterations} iterations)")
        if not residual <= 1e-10:
            raise SystemExit(f"the compensating IK missed the hole by {residual:.3g} m")
        rigid_joints = drilling_arm(nonlinear, joints=None)
        for label, theta in (
            ("the drill force ignored", arm.solve_ik(HOLE, payload=SPINDLE).theta),
            (
                "the joints' give ignored",
                rigid_joints.solve_ik(HOLE, payload=SPINDLE, loads=[DRILL]).theta,
            ),
            ("rigid IK", arm.solve_ik(HOLE, compensate=False).theta),
        ):
            print(f"  miss with {label}: {miss(arm, theta):.2e} m")


if __name__ == "__main__":
    main()
