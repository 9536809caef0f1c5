"""The kinematics commands: ``fk``, ``extend``, ``compensate`` and ``map``."""

from __future__ import annotations

import argparse

import numpy as np

from ..exceptions import InvalidOptionError
from ..urdf import SIMULATOR_MASS
from .options import (
    CommandArm,
    add_arm_options,
    add_base,
    add_payload,
    add_theta,
    add_workers,
    array_of,
    format_pose,
    vector_text,
)

#: Sample deflection of the reference arm shown by ``semiflex fk`` [m, m, rad] per link.
SAMPLE_DEFLECTION = ((2.0e-6, -3.0e-4, -8.0e-4), (1.0e-6, -1.5e-4, -5.0e-4))


def cmd_fk(args: argparse.Namespace) -> int:
    """Print an arm's tip pose, exact and linearised, for a deflection (given or from load)."""
    from ..urdf import ROW_ORDER

    a = CommandArm(args)
    arm = a.arm
    theta_deg = a.theta_deg(args.theta)
    theta = np.radians(theta_deg)
    beam = args.deflection is None and (args.payload is not None or not a.plain)
    joints = None
    if args.deflection is not None:
        if a.spec.has_loads:
            raise InvalidOptionError(
                "--deflection gives the links' deflection itself: it takes no loads or "
                "joint stiffness (--payload-com, --payload-inertia, --wrench, "
                "--joint-stiffness, or their keys in the spec file)"
            )
        deflection = array_of(args.deflection, arm.deflection_shape)
    elif beam:
        deflection = arm.deflection(theta, a.payload, loads=a.loads)
        if getattr(arm.deflection_model, "joint_stiffness", None) is not None:
            joints = arm.joint_deflection(theta, a.payload, loads=a.loads)
    else:
        deflection = np.array(SAMPLE_DEFLECTION)
    exact = arm.forward_kinematics(theta, deflection, joint_deflection=joints)
    lin = arm.forward_kinematics(theta, deflection, linearized=True, joint_deflection=joints)
    print(a.header())
    print(f"theta = {theta_deg} deg")
    if beam:
        print(f"deflection from the beam model, payload {a.mass:g} kg at {arm.tip_frame!r}")
        if (line := a.beams()) is not None:
            print(line)
        if (line := a.loads_line()) is not None:
            print(line)
    rows = ROW_ORDER[arm.dofs]
    for name, row in zip(arm.flexible_links, deflection):
        values = ", ".join(
            f"{n} = {v:.3e} {'m' if n in ('dx', 'dy', 'dz') else 'rad'}" for n, v in zip(rows, row)
        )
        print(f"deflection {name}: {values}")
    if joints is not None:
        values = ", ".join(f"{n} = {v:.3e}" for n, v in zip(arm.joint_names, joints))
        print(f"joint deflection [rad, m for a prismatic joint]: {values}")
    print("tip pose in O0, exact (eq 53, 54):" if a.paper else "tip pose in O0, exact:")
    print(format_pose(exact))
    print(
        "tip pose in O0, linearised (eq 57, 58):"
        if a.paper
        else "tip pose in O0, linearised (eq 19 blocks):"
    )
    print(format_pose(lin))
    d = lin[:3, 3] - exact[:3, 3]
    if a.paper:
        print(f"linearised - exact: dpx = {d[0]:.3e} m, dpy = {d[1]:.3e} m")
    else:
        print(f"linearised - exact: dp = {vector_text(d)} m, |dp| = {np.linalg.norm(d):.3e} m")
    if beam:
        moved = exact[:3, 3] - arm.forward_kinematics(theta)[:3, 3]
        print(f"exact - rigid: dp = {vector_text(moved)} m, |dp| = {np.linalg.norm(moved):.3e} m")
    return 0


def fk_options(p: argparse.ArgumentParser) -> None:
    """The options of ``semiflex fk``."""
    add_theta(p)
    load = p.add_mutually_exclusive_group()
    load.add_argument(
        "--deflection",
        nargs="+",
        type=float,
        metavar="V",
        default=None,
        help="deflection, row by row per flexible link: dx dy dphi (planar) or dx dy dz dpsi "
        "dbeta dphi (spatial) [m, rad] (default on the reference arm: a sample, "
        "dx1 dy1 dphi1 dx2 dy2 dphi2)",
    )
    load.add_argument(
        "--payload",
        type=float,
        default=None,
        metavar="KG",
        help="deflection from the beam model under this payload at the tip [kg] (default "
        "for arms other than the reference arm: an arm spec's payload, else 0, the links' "
        "own weight)",
    )
    p.set_defaults(payload_default=0.0)
    add_arm_options(p)


def cmd_extend(args: argparse.Namespace) -> int:
    """Insert virtual deflection joints into a URDF and write the result."""
    from ..spec import robot_urdf
    from ..urdf import extend_urdf

    source = robot_urdf(args.robot) if args.robot is not None else args.input
    ext = extend_urdf(
        source,
        flexible_links=args.links,
        dofs=args.dofs,
        tip_frame=args.tip,
        base_frame=args.base,
    )
    out = ext.save(args.output, tiny_mass=args.tiny_mass, meshes=args.meshes)
    for info in ext.flexible:
        print(f"{info.link}: {', '.join(info.joints)} at the origin of {info.distal_joint}")
    if args.tiny_mass > 0:
        filled = ext.massless_links()
        print(
            f"tiny mass: {len(filled)} massless links weigh {args.tiny_mass:g} kg each, "
            f"the file's robot {len(filled) * args.tiny_mass:g} kg more than the model"
        )
    print(f"wrote {out}")
    return 0


def extend_options(p: argparse.ArgumentParser) -> None:
    """The options of ``semiflex extend``."""
    source = p.add_mutually_exclusive_group(required=True)
    source.add_argument("input", nargs="?", help="URDF to extend")
    source.add_argument("--robot", metavar="NAME", help="or a robot of example-robot-data")
    p.add_argument("-o", "--output", required=True, help="extended URDF to write")
    p.add_argument(
        "--links",
        nargs="+",
        default=None,
        metavar="LINK",
        help="flexible links (default: every moving link of non-zero length on the chain)",
    )
    p.add_argument("--dofs", default="planar", help="planar (dx, dy, dphi) or spatial")
    p.add_argument("--tip", default=None, help="tip link (default: the chain's end)")
    add_base(p)
    p.add_argument(
        "--tiny-mass",
        type=float,
        default=0.0,
        metavar="KG",
        help="mass of every massless link in the file (virtual links included), for MuJoCo, "
        f"PyBullet and Gazebo, e.g. {SIMULATOR_MASS:g} (default: 0, the model's exact copy)",
    )
    p.add_argument(
        "--meshes",
        default="keep",
        metavar="keep|absolute|copy",
        help="mesh file names: as the source writes them (relative ones rewritten for the "
        "output folder), absolute paths (package:// resolved), or copies in OUT_meshes/ "
        "beside the file (default: keep)",
    )


def cmd_compensate(args: argparse.Namespace) -> int:
    """Tip error of rigid, linearised-compensated and exact-compensated IK of an arm."""
    from ..ik import tip_error

    a = CommandArm(args)
    arm = a.arm
    if args.target is None and not a.spec.is_reference:
        raise InvalidOptionError(
            f"give the tip target of {a.spec.label} with --target X Y Z [m] in O0"
        )
    target = np.array([0.6, 0.3] if args.target is None else args.target, dtype=float)
    theta0 = None if args.theta0 is None else np.radians(args.theta0)
    rows = []
    for label, compensate, linearized in (
        ("rigid IK", False, False),
        ("linearised-compensated", True, True),
        ("exact-compensated", True, False),
    ):
        res = arm.solve_ik(
            target,
            payload=a.payload,
            compensate=compensate,
            linearized=linearized,
            theta0=theta0,
            loads=a.loads,
        )
        err = tip_error(arm, res.theta, target, a.payload, loads=a.loads)
        rows.append((label, res, float(np.linalg.norm(err))))
    print(
        f"{a.spec.label}, target ({', '.join(f'{v:g}' for v in target)}) m in O0, payload "
        f"{a.mass:g} kg; tip errors with deflection, on the exact model"
    )
    if (line := a.beams()) is not None:
        print(line)
    if (line := a.loads_line()) is not None:
        print(line)
    columns = "".join(f" {f'theta{k + 1} [deg]':>14s}" for k in range(len(arm.joint_names)))
    print(f"{'':24s}{columns} {'tip error [m]':>14s}  iterations")
    for label, res, error in rows:
        angles = "".join(f" {t:14.9f}" for t in np.degrees(res.theta))
        analytic = res.model == "rigid" and res.iterations == 0
        its = f"{res.iterations}" + (" (analytic)" if analytic else "")
        print(f"{label:24s}{angles} {error:14.3e}  {its}")
    return 0


def compensate_options(p: argparse.ArgumentParser) -> None:
    """The options of ``semiflex compensate``."""
    p.add_argument(
        "--target",
        nargs="+",
        type=float,
        default=None,
        metavar="X",
        help="tip target X Y [Z] in O0 [m] (default on the reference arm: 0.6 0.3)",
    )
    add_payload(p, 3.0)
    p.add_argument(
        "--theta0",
        nargs="+",
        type=float,
        default=None,
        metavar="DEG",
        help="initial guess [deg], one per joint: picks the elbow branch (default: closest to 0)",
    )
    add_arm_options(p)


def cmd_map(args: argparse.Namespace) -> int:
    """Map the linearisation error and the tip deflection over a two-joint arm's workspace."""
    from ..files import check_output_dir
    from ..workspace import MAP_FILES, error_map, write_error_map

    check_output_dir(args.out, MAP_FILES)  # before the map, not after it
    a = CommandArm(args)
    emap = error_map(
        a.arm, resolution=args.resolution, payload=a.payload, workers=args.workers, loads=a.loads
    )
    files = write_error_map(emap, args.out)
    n = emap.resolution
    print(
        f"{a.spec.label}, payload {a.mass:g} kg: {n} x {n} grid of (theta1, theta2) over "
        f"[{np.degrees(emap.theta1[0]):g}, {np.degrees(emap.theta1[-1]):g}] x "
        f"[{np.degrees(emap.theta2[0]):g}, {np.degrees(emap.theta2[-1]):g}] deg, "
        f"evaluated in {emap.seconds:.2f} s"
    )
    if (line := a.beams()) is not None:
        print(line)
    if (line := a.loads_line()) is not None:
        print(line)
    for channel, what in (
        ("linearization_error", "|p_lin - p_exact|"),
        ("tip_deflection", "|p_exact - p_rigid|"),
    ):
        value, t1, t2 = emap.worst(channel)
        print(
            f"max {what} = {value:.3e} m at theta = ({np.degrees(t1):.1f}, "
            f"{np.degrees(t2):.1f}) deg"
        )
    for path in files:
        print(f"wrote {path}")
    return 0


def map_options(p: argparse.ArgumentParser) -> None:
    """The options of ``semiflex map``."""
    p.add_argument(
        "--resolution",
        type=int,
        default=500,
        metavar="N",
        help="grid points per joint, >= 2 (default: 500; 1000 takes a few seconds)",
    )
    add_payload(p, 1.0)
    p.add_argument(
        "--out", default="semiflex-map", metavar="DIR", help="output folder (default: semiflex-map)"
    )
    add_workers(p)
    add_arm_options(p)
