"""The ``semiflex`` command line: one subcommand per job, errors as exit code 2."""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import re
import signal
import sys
import time
import urllib.parse
import warnings
from collections.abc import Callable, Iterator, Sequence
from typing import TYPE_CHECKING, Any, NoReturn

import numpy as np

from .exceptions import InvalidOptionError, SemiflexError

if TYPE_CHECKING:
    from .spec import ArmSpec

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

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = NEGATIVE_NUMBER

    def error(self, message: str) -> NoReturn:  # noqa: D102
        self.print_usage(sys.stderr)
        self.exit(2, f"{self.prog}: error: {message}\n")


def _format_pose(T: np.ndarray) -> str:
    return "\n".join("  [" + "  ".join(f"{v: .12f}" for v in row) + "]" for row in T)


# ---------------------------------------------------------------------- the arm of a command
def _add_arm_options(p: argparse.ArgumentParser) -> None:
    """``--robot`` / ``--urdf`` / ``--spec`` and the options that shape the arm and its beams."""
    group = p.add_argument_group(
        "arm", "which arm and beams (default: the bundled reference arm with the rig's bars)"
    )
    source = group.add_mutually_exclusive_group()
    source.add_argument("--robot", metavar="NAME", help="a robot of example-robot-data, e.g. ur5")
    source.add_argument("--urdf", metavar="PATH", help="a URDF file")
    source.add_argument(
        "--spec",
        metavar="JSON",
        help="an arm spec file: urdf or robot, links, tip, dofs, sections, materials "
        "(the options below override it)",
    )
    group.add_argument(
        "--links",
        nargs="+",
        metavar="LINK",
        help="flexible links (default: every moving link of non-zero length on the chain)",
    )
    group.add_argument("--tip", metavar="FRAME", help="tip frame (default: the chain's end)")
    group.add_argument(
        "--dofs", metavar="planar|spatial", help="deflection rows per link (default: planar)"
    )
    group.add_argument(
        "--section",
        action="append",
        metavar="[LINK=]SHAPE:DIMS",
        help="beam section [m]: tube:D,T, rect:W,H or circle:D; with LINK= for that link "
        "only (repeatable); default tube:0.05,0.003 (the reference arm: the rig's bar)",
    )
    group.add_argument(
        "--material",
        action="append",
        metavar="[LINK=]MATERIAL",
        help="aluminium, steel or E,RHO[,NU[,G]] [Pa, kg/m^3, -, Pa]; with LINK= for that "
        "link only (repeatable); default aluminium (the reference arm: the rig's)",
    )
    group.add_argument(
        "--timoshenko", action="store_true", help="add the shear deflection to the beams"
    )
    group.add_argument(
        "--nonlinear",
        action="store_true",
        help="geometrically nonlinear beams: the equilibrium of the deformed arm",
    )
    group.add_argument(
        "--segments",
        type=_count,
        default=None,
        metavar="K",
        help="segments per link of --nonlinear (default: 8)",
    )


def arm_spec(args: argparse.Namespace) -> ArmSpec:
    """The :class:`~semiflex_pin.spec.ArmSpec` that a command's arm options describe.

    ``--spec FILE`` (or ``--robot`` / ``--urdf``, or the reference arm) gives the base;
    ``--links``, ``--tip``, ``--dofs``, ``--timoshenko``, ``--nonlinear``, ``--segments``
    replace its fields; ``--section``
    and ``--material`` set the default of every link (``LINK=...``: that link's own).
    """
    from .spec import ArmSpec, parse_material, parse_section

    spec = ArmSpec.from_json(args.spec) if args.spec else ArmSpec(urdf=args.urdf, robot=args.robot)
    changes: dict[str, object] = {}
    if args.links is not None:
        changes["links"] = tuple(args.links)
    if args.tip is not None:
        changes["tip"] = args.tip
    if args.dofs is not None:
        changes["dofs"] = args.dofs
    if args.timoshenko:
        changes["timoshenko"] = True
    if args.nonlinear:
        changes["nonlinear"] = True
    if args.segments is not None:
        changes["segments"] = args.segments
    for key, per_link, texts, parse in (
        ("section", "sections", args.section, parse_section),
        ("material", "materials", args.material, parse_material),
    ):
        own = dict(getattr(spec, per_link))
        for text in texts or ():
            link, sep, value = text.partition("=")
            if sep:
                own[link.strip()] = parse(value)
            else:
                changes[key] = parse(text)
        changes[per_link] = own
    return spec.replace(**changes)


class _Arm:
    """A command's arm, its spec, and what the output says about it."""

    def __init__(self, args: argparse.Namespace) -> None:
        from .spec import ArmSpec

        self.spec = arm_spec(args)
        self.arm = self.spec.build()
        #: No arm option at all: the reference arm exactly as ``load_reference_arm()``.
        self.plain = self.spec == ArmSpec()
        #: The reference arm's kinematics (beams aside): the paper's equations apply.
        self.paper = (
            self.spec.replace(
                section=None,
                material=None,
                sections={},
                materials={},
                timoshenko=False,
                nonlinear=False,
                segments=None,
            )
            == ArmSpec()
        )

    def header(self) -> str:
        arm = self.arm
        line = f"{self.spec.label} {arm.joint_names}, links {arm.flexible_links}, "
        line += f"a = {arm.link_lengths} m"
        return line if self.paper else line + f", tip {arm.tip_frame!r}, {arm.dofs}"

    def theta_deg(self, given: Sequence[float] | None) -> list[float]:
        """Joint angles [deg]: as given, else 20 30 on the reference arm, else zeros."""
        if given is not None:
            return list(given)
        return [20.0, 30.0] if self.spec.is_reference else [0.0] * len(self.arm.joint_names)

    def beams(self) -> str | None:
        """One line on the beams of the deflection model; None for the plain reference arm."""
        from .spec import format_material, format_section

        if self.plain:
            return None
        spec, links = self.spec, self.arm.flexible_links
        groups: dict[str, list[str]] = {}
        for link in links:
            text = (
                f"{format_section(spec.section_of(link))} {format_material(spec.material_of(link))}"
            )
            groups.setdefault(text, []).append(link)
        line = "beams: " + "; ".join(f"{', '.join(g)}: {text}" for text, g in groups.items())
        if spec.timoshenko:
            line += ", with shear (Timoshenko)"
        model = self.arm.deflection_model
        if spec.nonlinear and model is not None:
            line += f", nonlinear ({getattr(model, 'segments', '?')} segments per link)"
        defaults = [
            what
            for what, one, own in (
                ("section", spec.section, spec.sections),
                ("material", spec.material, spec.materials),
            )
            if one is None and not all(link in own for link in links)
        ]
        if defaults:
            whose = "the rig's" if spec.is_reference else "the default"
            line += f" ({whose} {' and '.join(defaults)}: no --{' or --'.join(defaults)} given)"
        return line


def _count(text: str) -> int | float | str:
    """An integer option's text as an int; else as given (a float, or the text).

    The library then refuses a value that is not an integer with its own message (e.g.
    ``workers must be None or an integer >= 1, got 1.5``).
    """
    try:
        return int(text)
    except ValueError:
        try:
            return float(text)
        except ValueError:
            return text


def _array(values: Sequence[float], shape: tuple[int, ...]) -> np.ndarray:
    """Values as an array of ``shape`` when they fill it; else flat, for the API to refuse."""
    arr = np.array(values, dtype=float)
    return arr.reshape(shape) if arr.size == math.prod(shape) else arr


def _vector(v: np.ndarray) -> str:
    return "(" + ", ".join(f"{x:.3e}" for x in v) + ")"


def cmd_fk(args: argparse.Namespace) -> int:
    """Print an arm's tip pose, exact and linearised, for a deflection (given or from load)."""
    from .urdf import ROW_ORDER

    a = _Arm(args)
    arm = a.arm
    theta_deg = a.theta_deg(args.theta)
    theta = np.radians(theta_deg)
    beam = args.deflection is None and (args.payload is not None or not a.plain)
    payload = 0.0 if args.payload is None else args.payload
    if args.deflection is not None:
        deflection = _array(args.deflection, arm.deflection_shape)
    elif beam:
        deflection = arm.deflection(theta, payload)
    else:
        deflection = np.array(SAMPLE_DEFLECTION)
    exact = arm.forward_kinematics(theta, deflection)
    lin = arm.forward_kinematics(theta, deflection, linearized=True)
    print(a.header())
    print(f"theta = {theta_deg} deg")
    if beam:
        print(f"deflection from the beam model, payload {payload:g} kg at {arm.tip_frame!r}")
        if (line := a.beams()) is not None:
            print(line)
    rows = ROW_ORDER[arm.dofs]
    for name, row in zip(arm.flexible_links, deflection):
        values = ", ".join(
            f"{n} = {v:.3e} {'m' if n in ('dx', 'dy', 'dz') else 'rad'}" for n, v in zip(rows, row)
        )
        print(f"deflection {name}: {values}")
    print("tip pose in O0, exact (eq 53, 54):" if a.paper else "tip pose in O0, exact:")
    print(_format_pose(exact))
    print(
        "tip pose in O0, linearised (eq 57, 58):"
        if a.paper
        else "tip pose in O0, linearised (eq 19 blocks):"
    )
    print(_format_pose(lin))
    d = lin[:3, 3] - exact[:3, 3]
    if a.paper:
        print(f"linearised - exact: dpx = {d[0]:.3e} m, dpy = {d[1]:.3e} m")
    else:
        print(f"linearised - exact: dp = {_vector(d)} m, |dp| = {np.linalg.norm(d):.3e} m")
    if beam:
        moved = exact[:3, 3] - arm.forward_kinematics(theta)[:3, 3]
        print(f"exact - rigid: dp = {_vector(moved)} m, |dp| = {np.linalg.norm(moved):.3e} m")
    return 0


def cmd_extend(args: argparse.Namespace) -> int:
    """Insert virtual deflection joints into a URDF and write the result."""
    from .spec import robot_urdf
    from .urdf import extend_urdf

    source = robot_urdf(args.robot) if args.robot is not None else args.input
    ext = extend_urdf(source, flexible_links=args.links, dofs=args.dofs, tip_frame=args.tip)
    out = ext.save(args.output)
    for info in ext.flexible:
        print(f"{info.link}: {', '.join(info.joints)} at the origin of {info.distal_joint}")
    print(f"wrote {out}")
    return 0


def cmd_verify_paper(args: argparse.Namespace) -> int:
    """Check the paper's printed equations against their symbolic derivation."""
    from .paper import audit

    entries = audit.run_audit()
    print(audit.to_json(entries) if args.json else audit.format_table(entries))
    return 0


def cmd_reproduce(args: argparse.Namespace) -> int:
    """Reproduce the paper's experiment: sweep table, summary and figures 10-15."""
    from .paper.experiment import reproduce
    from .paper.sweep import PAPER_MAX_DPX, PAPER_MAX_DPY

    rep = reproduce(
        args.out,
        deflection=args.deflection,
        theta1_offset_deg=args.theta1_offset,
        rig=args.rig,
        payloads=args.payloads,
        readings=args.readings,
        progress=not args.quiet,
        segments=args.segments,
        workers=args.workers,
    )
    if args.quiet:
        return 0
    s = rep.summary
    source = {
        "beam": "beam model",
        "nonlinear": f"nonlinear beam model ({s.get('segments')} segments per link)",
        "measured": f"measured readings ({s.get('readings_source')})",
    }
    height = s["bar_height_m"]
    assert isinstance(height, float)  # reproduce writes the rig's height [m]
    print(
        f"paper's sweep: {s['configurations']} configurations, deflection from the "
        f"{source.get(args.deflection, args.deflection)}, bar height {height * 1e3:g} mm, "
        f"theta1 = printed angle {args.theta1_offset:+g} deg"
    )
    for key, paper in (("dpx", PAPER_MAX_DPX), ("dpy", PAPER_MAX_DPY)):
        line = (
            f"max |{key}| = {s[f'max_abs_{key}_m']:.3e} m   paper {paper:.1e} m   "
            f"ratio {s[f'ratio_{key}']:.3f}"
        )
        if f"linear_max_abs_{key}_m" in s:
            line += f"   linear beam model {s[f'linear_max_abs_{key}_m']:.3e} m"
        print(line)
    print(f"wrote {len(rep.files)} files to {rep.out_dir}/: {', '.join(f.name for f in rep.files)}")
    return 0


def cmd_view(args: argparse.Namespace) -> int:
    """Show an arm in meshcat: rigid ghost, exaggerated deflection, the paper's sweep."""
    from .viz.viewer import DEFAULT_PORT, check_html_path

    if args.html is not None:
        check_html_path(args.html)
    a = _Arm(args)
    arm = a.arm
    theta_deg = a.theta_deg(args.theta)
    if args.animate and len(arm.joint_names) != 2:
        raise InvalidOptionError(
            f"--animate plays the paper's sweep of two joints; {a.spec.label} has "
            f"{len(arm.joint_names)}: {arm.joint_names}"
        )
    viewer = arm.show(np.radians(theta_deg), payload=args.payload, exaggerate=args.exaggerate)
    if args.animate:
        viewer.animate_sweep(payload=args.payload, exaggerate=args.exaggerate)
    what = "the paper's sweep" if args.animate else f"theta = {theta_deg} deg"
    print(
        f"{a.spec.label}, {what}, payload {args.payload:g} kg: "
        f"deflection shown x{viewer.exaggeration:g} (not to scale)"
    )
    if (line := a.beams()) is not None:
        print(line)
    try:
        if args.html is not None:
            print(f"wrote {viewer.save_html(args.html)}")
            return 0
        url = viewer.url()
        port = urllib.parse.urlparse(url).port
        if port != DEFAULT_PORT:
            print(f"port {DEFAULT_PORT} is busy: meshcat took the next free port, {port}")
        with _sigterm_as_interrupt():  # before the URL is out: a SIGTERM may follow at once
            try:
                print(f"meshcat viewer at {url} (Ctrl-C to stop)", flush=True)
                _wait_until_interrupted()
            except KeyboardInterrupt:
                print("stopped")
        return 0
    finally:
        viewer.close()


def cmd_compensate(args: argparse.Namespace) -> int:
    """Tip error of rigid, linearised-compensated and exact-compensated IK of an arm."""
    from .ik import tip_error

    a = _Arm(args)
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
            payload=args.payload,
            compensate=compensate,
            linearized=linearized,
            theta0=theta0,
        )
        err = tip_error(arm, res.theta, target, args.payload)
        rows.append((label, res, float(np.linalg.norm(err))))
    print(
        f"{a.spec.label}, target ({', '.join(f'{v:g}' for v in target)}) m in O0, payload "
        f"{args.payload:g} kg; tip errors with deflection, on the exact model"
    )
    if (line := a.beams()) is not None:
        print(line)
    columns = "".join(f" {f'theta{k + 1} [deg]':>14s}" for k in range(len(arm.joint_names)))
    print(f"{'':24s}{columns} {'tip error [m]':>14s}  iterations")
    for label, res, error in rows:
        angles = "".join(f" {t:14.9f}" for t in np.degrees(res.theta))
        analytic = res.model == "rigid" and res.iterations == 0
        its = f"{res.iterations}" + (" (analytic)" if analytic else "")
        print(f"{label:24s}{angles} {error:14.3e}  {its}")
    return 0


@contextlib.contextmanager
def _sigterm_as_interrupt() -> Iterator[None]:
    """SIGTERM raises KeyboardInterrupt inside the block, so ``finally`` stops meshcat."""

    def stop(signum: int, frame: object) -> None:
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, stop)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _wait_until_interrupted() -> None:
    """Sleep until Ctrl-C (or SIGTERM, see :func:`_sigterm_as_interrupt`) while meshcat serves."""
    while True:
        time.sleep(3600)


def cmd_map(args: argparse.Namespace) -> int:
    """Map the linearisation error and the tip deflection over a two-joint arm's workspace."""
    from .workspace import error_map, write_error_map

    a = _Arm(args)
    emap = error_map(a.arm, resolution=args.resolution, payload=args.payload, workers=args.workers)
    files = write_error_map(emap, args.out)
    n = emap.resolution
    print(
        f"{a.spec.label}, payload {emap.payload:g} kg: {n} x {n} grid of (theta1, theta2) over "
        f"[{np.degrees(emap.theta1[0]):g}, {np.degrees(emap.theta1[-1]):g}] x "
        f"[{np.degrees(emap.theta2[0]):g}, {np.degrees(emap.theta2[-1]):g}] deg, "
        f"evaluated in {emap.seconds:.2f} s"
    )
    if (line := a.beams()) is not None:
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


def cmd_bench(args: argparse.Namespace) -> int:
    """Measure the speed figures (single and batch FK, deflection, IK, memory) with targets."""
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
            nargs="+",
            type=float,
            default=None,
            metavar="DEG",
            help="joint angles [deg], one per joint (default: 20 30 on the reference arm, "
            "else 0 for every joint)",
        )

    def add_workers(p: argparse.ArgumentParser) -> None:
        p.add_argument(
            "--workers",
            type=_count,
            default=None,
            metavar="N",
            help="processes for the deflection model's batch: the nonlinear beam model's "
            "equilibria (default: this process; the linear model is vectorised and ignores it)",
        )

    p = add("fk", cmd_fk)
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
        "for arms other than the reference arm: 0, the links' own weight)",
    )
    _add_arm_options(p)

    p = add("extend", cmd_extend)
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
        help="beam (the rig's beam model, default), nonlinear (the same beams, geometrically "
        "nonlinear) or measured (eq 59, 60 on raw readings)",
    )
    p.add_argument(
        "--segments",
        type=_count,
        default=None,
        metavar="K",
        help="segments per link of --deflection nonlinear (default: 8)",
    )
    add_workers(p)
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
    _add_arm_options(p)

    p = add("compensate", cmd_compensate)
    p.add_argument(
        "--target",
        nargs="+",
        type=float,
        default=None,
        metavar="X",
        help="tip target X Y [Z] in O0 [m] (default on the reference arm: 0.6 0.3)",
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
        nargs="+",
        type=float,
        default=None,
        metavar="DEG",
        help="initial guess [deg], one per joint: picks the elbow branch (default: closest to 0)",
    )
    _add_arm_options(p)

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
    add_workers(p)
    _add_arm_options(p)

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
    """Run ``semiflex``; library errors print one line and exit with code 2.

    Warnings (e.g. a deflection beyond the first-order model's range) print as one line
    ``semiflex: warning: <message>`` each, a message once, instead of Python's
    file-and-line format; the warning filters (``-W``) apply as usual.
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    shown: set[str] = set()

    def show(message: Warning | str, *args: object, **kwargs: object) -> None:
        if str(message) not in shown:
            shown.add(str(message))
            print(f"semiflex: warning: {message}", file=sys.stderr)

    with warnings.catch_warnings():
        warnings.showwarning = show
        try:
            return int(args.func(args) or 0)
        except SemiflexError as err:
            print(f"semiflex: error: {err}", file=sys.stderr)
            return 2
        except KeyboardInterrupt:
            print("semiflex: interrupted", file=sys.stderr)
            return 130
        except BrokenPipeError:  # the reader went away (`semiflex fk | head -1`): stop quietly
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # no flush error
            return 141  # 128 + SIGPIPE, as a shell reports it


if __name__ == "__main__":
    raise SystemExit(main())
