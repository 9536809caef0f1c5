"""A UR5 whose upper arm and forearm bend under a payload: the tool error, and its compensation.

The links are aluminium tubes (beam model, gravity -z of the base, payload at tool0). A pose
target is solved by rigid IK (deflection ignored), then by IK that compensates the
deflection with the linearised and with the exact kinematics; each solution is evaluated on
the exact model with the deflection at that configuration. Then the same with the
geometrically nonlinear beams (``NonlinearBeamModel(..., segments=8)``): how far the
linear model's compensation is off on the nonlinear arm, and the nonlinear compensation.
"""

from __future__ import annotations

import time

import example_robot_data
import numpy as np
import pinocchio as pin

import semiflex_pin as sf

PAYLOAD = 5.0  # [kg] at tool0


def load_ur5(nonlinear: bool = False) -> sf.FlexibleArm:
    """ur5 with flexible upper_arm_link and forearm_link (aluminium tubes).

    Args:
        nonlinear: Geometrically nonlinear beams, 8 segments per link.
    """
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
    material = sf.Material.aluminium()
    arm.set_deflection_model(
        sf.NonlinearBeamModel(arm, sections, material, segments=8)
        if nonlinear
        else sf.BeamModel(arm, sections, material)
    )
    return arm


def pose_error(arm: sf.FlexibleArm, theta: np.ndarray, target: pin.SE3) -> tuple[float, float]:
    """Position [m] and orientation [rad] error of tool0 with the deflection at theta."""
    T = pin.SE3(arm.forward_kinematics(theta, arm.deflection(theta, PAYLOAD)))
    err = target.actInv(T)
    return float(np.linalg.norm(T.translation - target.translation)), float(
        np.linalg.norm(pin.log3(err.rotation))
    )


def main() -> None:
    arm = load_ur5()
    print(arm)
    print(f"flexible link lengths [m]: {arm.link_lengths}, payload {PAYLOAD:g} kg at tool0")
    target = pin.SE3(pin.rpy.rpyToMatrix(np.pi, 0.0, np.pi / 2), np.array([0.45, 0.25, 0.35]))
    print(f"target tool0 pose in base_link: p = {target.translation} m, rpy = (pi, 0, pi/2)")
    for label, compensate, linearized in (
        ("rigid IK", False, False),
        ("linearised-compensated", True, True),
        ("exact-compensated", True, False),
    ):
        start = time.perf_counter()
        res = arm.solve_ik(target, payload=PAYLOAD, compensate=compensate, linearized=linearized)
        ms = (time.perf_counter() - start) * 1e3
        pos, rot = pose_error(arm, res.theta, target)
        print(
            f"{label:24s} tool error {pos:.3e} m, {rot:.3e} rad  "
            f"({res.iterations} iterations after {res.start_iterations} rigid ones, {ms:.1f} ms)"
        )
        if not compensate:
            eps = arm.deflection(res.theta, PAYLOAD)
            for link, row in zip(arm.flexible_links, eps):
                print(
                    f"  {link}: dx dy dz = {np.array2string(row[:3] * 1e3, precision=4)} mm, "
                    f"dpsi dbeta dphi = {np.array2string(row[3:] * 1e3, precision=4)} mrad"
                )
    print(f"joint angles of the exact compensation [deg]: {np.degrees(res.theta).round(4)}")

    bent = load_ur5(nonlinear=True)
    print(f"\nnonlinear beams: {bent.deflection_model!r}")
    pos, rot = pose_error(bent, res.theta, target)
    label = "linear model compensation"
    print(f"{label:24s} tool error {pos:.3e} m, {rot:.3e} rad on the nonlinear arm")
    start = time.perf_counter()
    res = bent.solve_ik(target, payload=PAYLOAD)
    ms = (time.perf_counter() - start) * 1e3
    pos, rot = pose_error(bent, res.theta, target)
    print(
        f"{'nonlinear-compensated':24s} tool error {pos:.3e} m, {rot:.3e} rad  "
        f"({res.iterations} iterations, {ms:.1f} ms)"
    )


if __name__ == "__main__":
    main()
