"""The ``semiflex`` command line: one subcommand per job, errors as exit code 2."""

from __future__ import annotations

import argparse
import re
import signal
import sys
import time
import urllib.parse
from collections.abc import Callable, Sequence

import numpy as np

from .exceptions import SemiflexError

#: Sample deflection of the reference arm shown by ``semiflex fk`` [m, m, rad] per link.
SAMPLE_DEFLECTION = ((2.0e-6, -3.0e-4, -8.0e-4), (1.0e-6, -1.5e-4, -5.0e-4))


_DIGITS = r"\d(?:_?\d)*"
#: Every negative number that ``float`` reads: decimal, exponent, underscores, inf, nan.
NEGATIVE_NUMBER = re.compile(
    rf"^-(?:(?:(?:{_DIGITS})?\.{_DIGITS}|{_DIGITS}\.?)(?:[eE][-+]?{_DIGITS})?|inf(?:inity)?|nan)$",
    re.IGNORECASE,
)


class _Parser(argparse.ArgumentParser):
    """argparse with exit code 2, our ``semiflex: error:`` prefix, and negative numbers.

    argparse takes an argument that starts with ``-`` for an option unless it matches its
    negative-number pattern, which before Python 3.14 knows only plain and decimal numbers
    (``-3``, ``-0.5``), no exponent. So ``--deflection 2e-6 -3e-4 ...`` ended the list at
    ``-3e-4`` ("expected 6 arguments"). argparse has no public setting for this; each
    parser gets the wider pattern of :data:`NEGATIVE_NUMBER` (Python 3.14 widened its own
    the same way) right after argparse's set-up. No option of ``semiflex`` looks like a
    negative number, so such an argument is always a value.
    """

    def __init__(self, *args: object, **kwargs: object) -> None:
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = NEGATIVE_NUMBER

    def error(self, message: str) -> None:  # noqa: D102
        self.print_usage(sys.stderr)
        self.exit(2, f"{self.prog}: error: {message}\n")


def _format_pose(T: np.ndarray) -> str:
    return "\n".join("  [" + "  ".join(f"{v: .12f}" for v in row) + "]" for row in T)


def cmd_fk(args: argparse.Namespace) -> int:
    """Print the reference arm's tip pose, exact and linearised, for a deflection."""
    from .arm import load_reference_arm

    arm = load_reference_arm()
    theta = np.radians(args.theta)
    deflection = np.array(args.deflection, dtype=float).reshape(arm.deflection_shape)
    exact = arm.forward_kinematics(theta, deflection)
    lin = arm.forward_kinematics(theta, deflection, linearized=True)
    print(f"reference arm {arm.joint_names}, links {arm.flexible_links}, a = {arm.link_lengths} m")
    print(f"theta = {args.theta} deg")
    for name, row in zip(arm.flexible_links, deflection):
        print(
            f"deflection {name}: dx = {row[0]:.3e} m, dy = {row[1]:.3e} m, dphi = {row[2]:.3e} rad"
        )
    print("tip pose in O0, exact (eq 53, 54):")
    print(_format_pose(exact))
    print("tip pose in O0, linearised (eq 57, 58):")
    print(_format_pose(lin))
    d = lin[:3, 3] - exact[:3, 3]
    print(f"linearised - exact: dpx = {d[0]:.3e} m, dpy = {d[1]:.3e} m")
    return 0


def cmd_extend(args: argparse.Namespace) -> int:
    """Insert virtual deflection joints into a URDF and write the result."""
    from .urdf import extend_urdf

    ext = extend_urdf(args.input, flexible_links=args.links, dofs=args.dofs, tip_frame=args.tip)
    out = ext.save(args.output)
    for info in ext.flexible:
        print(f"{info.link}: {', '.join(info.joints)} at the origin of {info.distal_joint}")
    print(f"wrote {out}")
    return 0


def cmd_verify_paper(args: argparse.Namespace) -> int:
    """Check the paper's printed equations against their symbolic derivation."""
    from . import audit

    entries = audit.run_audit()
    print(audit.to_json(entries) if args.json else audit.format_table(entries))
    return 0


def cmd_reproduce(args: argparse.Namespace) -> int:
    """Reproduce the paper's experiment: sweep table, summary and figures 10-15."""
    from .experiment import PAPER_MAX_DPX, PAPER_MAX_DPY, reproduce

    rep = reproduce(
        args.out,
        deflection=args.deflection,
        theta1_offset_deg=args.theta1_offset,
        rig=args.rig,
        payloads=args.payloads,
        readings=args.readings,
        progress=not args.quiet,
    )
    if args.quiet:
        return 0
    s = rep.summary
    source = {"beam": "beam model", "measured": f"measured readings ({s.get('readings_source')})"}
    print(
        f"paper's sweep: {s['configurations']} configurations, deflection from the "
        f"{source[args.deflection]}, bar height {s['bar_height_m'] * 1e3:g} mm, "
        f"theta1 = printed angle {args.theta1_offset:+g} deg"
    )
    for key, paper in (("dpx", PAPER_MAX_DPX), ("dpy", PAPER_MAX_DPY)):
        print(
            f"max |{key}| = {s[f'max_abs_{key}_m']:.3e} m   paper {paper:.1e} m   "
            f"ratio {s[f'ratio_{key}']:.3f}"
        )
    print(f"wrote {len(rep.files)} files to {rep.out_dir}/: {', '.join(f.name for f in rep.files)}")
    return 0


def cmd_view(args: argparse.Namespace) -> int:
    """Show the reference arm in meshcat: rigid ghost, exaggerated deflection, sweep animation."""
    from .arm import load_reference_arm
    from .viz import DEFAULT_PORT, check_html_path

    if args.html is not None:
        check_html_path(args.html)
    arm = load_reference_arm()
    viewer = arm.show(np.radians(args.theta), payload=args.payload, exaggerate=args.exaggerate)
    if args.animate:
        viewer.animate_sweep(payload=args.payload, exaggerate=args.exaggerate)
    what = "the paper's sweep" if args.animate else f"theta = {args.theta} deg"
    print(
        f"reference arm, {what}, payload {args.payload:g} kg: "
        f"deflection shown x{viewer.exaggeration:g} (not to scale)"
    )
    try:
        if args.html is not None:
            print(f"wrote {viewer.save_html(args.html)}")
            return 0
        url = viewer.url()
        port = urllib.parse.urlparse(url).port
        if port != DEFAULT_PORT:
            print(f"port {DEFAULT_PORT} is busy: meshcat took the next free port, {port}")
        print(f"meshcat viewer at {url} (Ctrl-C to stop)", flush=True)
        try:
            _wait_until_interrupted()
        except KeyboardInterrupt:
            print("stopped")
        return 0
    finally:
        viewer.close()


def cmd_compensate(args: argparse.Namespace) -> int:
    """Tip error of rigid, linearised-compensated and exact-compensated IK on the reference arm."""
    from .arm import load_reference_arm
    from .ik import tip_error

    arm = load_reference_arm()
    target = np.array(args.target, dtype=float)
    theta0 = None if args.theta0 is None else np.radians(args.theta0)
    rows = []
    for label, compensate, linearized in (
        ("rigid IK", False, False),
        ("linearised-compensated", True, True),
        ("exact-compensated", True, False),
    ):
        res = arm.solve_ik(
            target,
            payload=args.payload,
            compensate=compensate,
            linearized=linearized,
            theta0=theta0,
        )
        err = tip_error(arm, res.theta, target, args.payload)
        rows.append((label, res, float(np.linalg.norm(err))))
    print(
        f"reference arm, target ({target[0]:g}, {target[1]:g}) m in O0, payload "
        f"{args.payload:g} kg; tip errors with deflection, on the exact model"
    )
    print(
        f"{'':24s} {'theta1 [deg]':>14s} {'theta2 [deg]':>14s} {'tip error [m]':>14s}  iterations"
    )
    for label, res, err in rows:
        t1, t2 = np.degrees(res.theta)
        its = f"{res.iterations}" + (" (analytic)" if res.model == "rigid" else "")
        print(f"{label:24s} {t1:14.9f} {t2:14.9f} {err:14.3e}  {its}")
    return 0


def _wait_until_interrupted() -> None:
    """Sleep until Ctrl-C or SIGTERM (as KeyboardInterrupt) while meshcat serves the viewer."""

    def stop(signum: int, frame: object) -> None:
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, stop)  # so `finally` stops meshcat's server
    try:
        while True:
            time.sleep(3600)
    finally:
        signal.signal(signal.SIGTERM, previous)


def cmd_map(args: argparse.Namespace) -> int:
    """Map the linearisation error and the tip deflection over the reference arm's workspace."""
    from .arm import load_reference_arm
    from .workspace import error_map, write_error_map

    arm = load_reference_arm()
    emap = error_map(arm, resolution=args.resolution, payload=args.payload)
    files = write_error_map(emap, args.out)
    n = emap.resolution
    print(
        f"reference arm, payload {emap.payload:g} kg: {n} x {n} grid of (theta1, theta2) over "
        f"[{np.degrees(emap.theta1[0]):g}, {np.degrees(emap.theta1[-1]):g}] x "
        f"[{np.degrees(emap.theta2[0]):g}, {np.degrees(emap.theta2[-1]):g}] deg, "
        f"evaluated in {emap.seconds:.2f} s"
    )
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


def cmd_bench(args: argparse.Namespace) -> int:
    """Measure the speed figures (single and batch FK, deflection, IK, memory) with targets."""
    import os
    import subprocess

    from .bench import THREAD_VARIABLES

    env = dict(os.environ, **dict.fromkeys(THREAD_VARIABLES, "1"))
    cmd = [sys.executable, "-m", "semiflex_pin.bench", "--size", str(args.size)]
    cmd += ["--repeats", str(args.repeats)] + (["--json"] if args.json else [])
    done = subprocess.run(cmd, env=env, capture_output=True, text=True)  # one thread from start
    sys.stdout.write(done.stdout)
    sys.stderr.write(done.stderr)
    return done.returncode


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``semiflex``."""
    parser = _Parser(
        prog="semiflex",
        description="Semi-flexible robot links for Pinocchio (Jweeg & Al-Khafaji, 2012).",
    )
    from . import __version__

    parser.add_argument("--version", action="version", version=f"semiflex_pin {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    def add(name: str, func: Callable[[argparse.Namespace], int]) -> argparse.ArgumentParser:
        p = sub.add_parser(name, help=func.__doc__, description=func.__doc__)
        p.set_defaults(func=func)
        return p

    def add_theta(p: argparse.ArgumentParser) -> None:
        p.add_argument(
            "--theta",
            nargs=2,
            type=float,
            default=[20.0, 30.0],
            metavar="DEG",
            help="joint angles theta1 theta2 [deg] (default: 20 30)",
        )

    p = add("fk", cmd_fk)
    add_theta(p)
    p.add_argument(
        "--deflection",
        nargs=6,
        type=float,
        metavar="V",
        default=[v for row in SAMPLE_DEFLECTION for v in row],
        help="dx1 dy1 dphi1 dx2 dy2 dphi2 [m, m, rad] (default: a sample)",
    )

    p = add("extend", cmd_extend)
    p.add_argument("input", help="URDF to extend")
    p.add_argument("-o", "--output", required=True, help="extended URDF to write")
    p.add_argument(
        "--links",
        nargs="+",
        default=None,
        metavar="LINK",
        help="flexible links (default: every moving link with a distal frame)",
    )
    p.add_argument("--dofs", default="planar", help="planar (dx, dy, dphi) or spatial")
    p.add_argument("--tip", default=None, help="tip link (default: follow the single chain)")

    p = add("verify-paper", cmd_verify_paper)
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")

    p = add("reproduce", cmd_reproduce)
    p.add_argument(
        "--out",
        default="semiflex-results",
        metavar="DIR",
        help="output folder (default: %(default)s)",
    )
    p.add_argument(
        "--deflection",
        default="beam",
        metavar="SOURCE",
        help="beam (the rig's beam model, default) or measured (eq 59, 60 on raw readings)",
    )
    p.add_argument(
        "--theta1-offset",
        type=float,
        default=40.0,
        metavar="DEG",
        help="joint angle theta1 minus the paper's printed angle (default: 40; -40 is the other "
        "reading of 'with addition 40')",
    )
    p.add_argument("--rig", default=None, metavar="JSON", help="rig file (default: bundled)")
    p.add_argument(
        "--readings",
        default=None,
        metavar="CSV",
        help="raw readings for --deflection measured (default: the shipped SYNTHETIC ones)",
    )
    p.add_argument(
        "--payloads",
        nargs="+",
        type=float,
        default=[0.0, 1.0, 2.0, 3.0],
        metavar="KG",
        help="payloads of the sweep [kg] (default: 0 1 2 3)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar, no report")

    p = add("view", cmd_view)
    add_theta(p)
    p.add_argument(
        "--payload", type=float, default=1.0, metavar="KG", help="payload at the tip (default: 1)"
    )
    p.add_argument(
        "--exaggerate",
        type=float,
        default=None,
        metavar="F",
        help="factor on the deflection (default: automatic, the tip moves 5%% of the reach)",
    )
    p.add_argument("--animate", action="store_true", help="play the paper's sweep, with tip traces")
    p.add_argument(
        "--html",
        default=None,
        metavar="FILE",
        help="write a self-contained page (offline, animation included) and exit",
    )

    p = add("compensate", cmd_compensate)
    p.add_argument(
        "--target",
        nargs=2,
        type=float,
        default=[0.6, 0.3],
        metavar=("X", "Y"),
        help="tip target (x, y) in O0 [m] (default: 0.6 0.3)",
    )
    p.add_argument(
        "--payload",
        type=float,
        default=3.0,
        metavar="KG",
        help="payload at the tip [kg] (default: 3)",
    )
    p.add_argument(
        "--theta0",
        nargs=2,
        type=float,
        default=None,
        metavar="DEG",
        help="initial guess theta1 theta2 [deg]: picks the elbow branch (default: closest to 0)",
    )

    p = add("map", cmd_map)
    p.add_argument(
        "--resolution",
        type=int,
        default=500,
        metavar="N",
        help="grid points per joint, >= 2 (default: 500; 1000 takes a few seconds)",
    )
    p.add_argument(
        "--payload", type=float, default=1.0, metavar="KG", help="payload at the tip (default: 1)"
    )
    p.add_argument(
        "--out", default="semiflex-map", metavar="DIR", help="output folder (default: semiflex-map)"
    )

    p = add("bench", cmd_bench)
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.add_argument(
        "--size",
        type=int,
        default=1_000_000,
        metavar="N",
        help="configurations of the batch figures (default: 1000000; the memory figure "
        "uses 10 x N)",
    )
    p.add_argument(
        "--repeats", type=int, default=7, metavar="R", help="timed repeats, median (default: 7)"
    )

    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``semiflex``; library errors print one line and exit with code 2."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except SemiflexError as err:
        print(f"semiflex: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("semiflex: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
