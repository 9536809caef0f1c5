"""What the commands share: the parser class, the arm options and their arm, number parsing."""

from __future__ import annotations

import argparse
import contextlib
import math
import re
import signal
import sys
import threading
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, NoReturn

import numpy as np

if TYPE_CHECKING:
    from ..core import Payload, Wrench
    from ..spec import ArmSpec

_DIGITS = r"\d(?:_?\d)*"
_UNSIGNED = (
    rf"(?:(?:(?:{_DIGITS})?\.{_DIGITS}|{_DIGITS}\.?)(?:[eE][-+]?{_DIGITS})?|inf(?:inity)?|nan)"
)
#: Every negative number that ``float`` reads: decimal, exponent, underscores, inf, nan.
NEGATIVE_NUMBER = re.compile(rf"^-{_UNSIGNED}$", re.IGNORECASE)
#: A comma-separated list of such numbers whose first is negative (``-0.1,0,0.05``: the
#: short forms of ``--payload-com`` and ``--payload-inertia``), or a single one.
NEGATIVE_NUMBERS = re.compile(rf"^-{_UNSIGNED}(?:,\s*[-+]?{_UNSIGNED})*$", re.IGNORECASE)


class Parser(argparse.ArgumentParser):
    """argparse with exit code 2, our ``semiflex: error:`` prefix, and negative numbers.

    argparse takes an argument that starts with ``-`` for an option unless it matches its
    negative-number pattern, which before Python 3.14 knows only plain and decimal numbers
    (``-3``, ``-0.5``), no exponent. So ``--deflection 2e-6 -3e-4 ...`` ended the list at
    ``-3e-4`` ("expected 6 arguments"). argparse has no public setting for this; each
    parser gets the wider pattern of :data:`NEGATIVE_NUMBER` (Python 3.14 widened its own
    the same way) right after argparse's set-up; it also takes a comma-separated list of
    numbers that starts with a negative one (:data:`NEGATIVE_NUMBERS`, e.g.
    ``--payload-com -0.1,0,0.05``). No option of ``semiflex`` looks like a negative number,
    so such an argument is always a value.
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = NEGATIVE_NUMBERS

    def error(self, message: str) -> NoReturn:  # noqa: D102
        self.print_usage(sys.stderr)
        self.exit(2, f"{self.prog}: error: {message}\n")


def format_pose(T: np.ndarray) -> str:
    """A 4 x 4 pose, one bracketed row a line, 12 decimals."""
    return "\n".join("  [" + "  ".join(f"{v: .12f}" for v in row) + "]" for row in T)


# ---------------------------------------------------------------------- the arm of a command
def add_arm_options(p: argparse.ArgumentParser, nonlinear: bool = True) -> None:
    """``--robot`` / ``--urdf`` / ``--spec`` and the options that shape the arm and its beams.

    Args:
        p: The command's parser.
        nonlinear: Offer ``--nonlinear`` and its ``--segments`` (the vibration commands
            always segment the links and have their own ``--segments``).
    """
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
    add_base(group)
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
    add_load_options(p)
    if not nonlinear:
        p.set_defaults(nonlinear=False, segments=None)
        return
    group.add_argument(
        "--nonlinear",
        action="store_true",
        help="geometrically nonlinear beams: the equilibrium of the deformed arm",
    )
    group.add_argument(
        "--segments",
        type=count,
        default=None,
        metavar="K",
        help="segments per link of --nonlinear (default: 8)",
    )


def add_base(p: Any) -> None:
    """``--base FRAME``: the base frame O0 of the arm (``p``: a parser or an argument group)."""
    p.add_argument(
        "--base",
        metavar="FRAME",
        default=None,
        help="base frame O0 in which poses are given: the root link or a link fixed to it "
        "(default: the link the chain's first moving joint is mounted on)",
    )


def add_load_options(p: argparse.ArgumentParser) -> None:
    """The load options of every arm command: the payload's body, wrenches, joint stiffness."""
    group = p.add_argument_group(
        "loads",
        "beyond gravity and the payload mass (--payload): the payload's body, external "
        "wrenches, compliant joints (an arm spec file holds the same keys)",
    )
    group.add_argument(
        "--payload-com",
        metavar="X,Y,Z",
        help="the payload's centre of mass in the tip frame [m] (default: the tip frame's origin)",
    )
    group.add_argument(
        "--payload-inertia",
        metavar="IXX,IYY,IZZ[,IXY,IXZ,IYZ]",
        help="the payload's inertia about its centre of mass, in tip-frame axes [kg*m^2] "
        "(default: a point mass)",
    )
    group.add_argument(
        "--wrench",
        action="append",
        metavar="FRAME[@local]:FX,FY,FZ[,TX,TY,TZ]",
        help="a force [N] at the frame's origin and a free torque [N*m], in the world frame "
        "(a dead load) or with @local in the frame's own axes (it turns with the frame); "
        "repeatable, added to a spec file's",
    )
    group.add_argument(
        "--joint-stiffness",
        action="append",
        metavar="[JOINT=]K",
        help="stiffness of every actuated joint, or with JOINT= of that joint only "
        "(repeatable) [N*m/rad, N/m for a prismatic joint]; the joint's link side then sits "
        "at theta + dtheta under the load (default: rigid joints)",
    )


def arm_spec(args: argparse.Namespace) -> ArmSpec:
    """The :class:`~semiflex_pin.spec.ArmSpec` that a command's arm options describe.

    ``--spec FILE`` (or ``--robot`` / ``--urdf``, or the reference arm) gives the base;
    ``--links``, ``--tip``, ``--base``, ``--dofs``, ``--timoshenko``, ``--nonlinear``,
    ``--segments``, ``--payload-com``, ``--payload-inertia`` replace its fields;
    ``--section``, ``--material`` and ``--joint-stiffness`` set the default of every link or
    joint (``NAME=...``: that one's own); each ``--wrench`` is added to the file's wrenches.
    ``--section`` and ``--material`` are given once per link: a second one for the same link
    (or a second default) is refused, not taken silently over the first.

    Raises:
        InvalidOptionError: ``--section`` or ``--material`` given twice for one link, or
            twice without ``LINK=``.
    """
    from ..spec import (
        ArmSpec,
        parse_inertia,
        parse_joint_stiffness,
        parse_material,
        parse_section,
        parse_vector,
        parse_wrench,
    )

    spec = ArmSpec.from_json(args.spec) if args.spec else ArmSpec(urdf=args.urdf, robot=args.robot)
    changes: dict[str, object] = {}
    if args.links is not None:
        changes["links"] = tuple(args.links)
    if args.tip is not None:
        changes["tip"] = args.tip
    if args.base is not None:
        changes["base"] = args.base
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
        own, default = _per_link_option(key, texts, parse, dict(getattr(spec, per_link)))
        if default is not None:
            changes[key] = default
        changes[per_link] = own
    if args.payload_com is not None:
        changes["payload_com"] = parse_vector(args.payload_com)
    if args.payload_inertia is not None:
        inertia = parse_inertia(args.payload_inertia)
        changes["payload_inertia"] = tuple(tuple(row) for row in inertia.tolist())
    if args.wrench:
        changes["wrenches"] = (*spec.wrenches, *(parse_wrench(text) for text in args.wrench))
    if args.joint_stiffness:
        every, own_joints = parse_joint_stiffness(args.joint_stiffness)
        if every is not None:
            changes["joint_stiffness"] = every
        changes["joint_stiffnesses"] = {**spec.joint_stiffnesses, **own_joints}
    return spec.replace(**changes)


def _per_link_option(
    key: str, texts: list[str] | None, parse: Callable[[str], Any], own: dict[str, Any]
) -> tuple[dict[str, Any], Any]:
    """The values of ``--section`` or ``--material`` (``key``): each link's, and the default.

    Returns:
        ``own`` with each ``LINK=VALUE`` parsed into it, and the default (None if not given).

    Raises:
        InvalidOptionError: The option given twice for one link, or twice without ``LINK=``.
    """
    from ..exceptions import InvalidOptionError

    default = None
    given: dict[str, str] = {}  # link ('' for the default) -> its option's text
    for text in texts or ():
        link, sep, value = text.partition("=")
        name = link.strip() if sep else ""
        if name in given:
            whose = f"link {name!r}" if name else "every link (no LINK=)"
            raise InvalidOptionError(
                f"--{key} is given twice for {whose}: {given[name]!r} and {text!r}; give it once"
            )
        given[name] = text
        if sep:
            own[name] = parse(value)
        else:
            default = parse(text)
    return own, default


class CommandArm:
    """A command's arm, its spec, and what the output says about it."""

    def __init__(self, args: argparse.Namespace) -> None:
        from ..spec import ArmSpec

        self.spec = arm_spec(args)
        self.arm = self.spec.build()
        #: No arm option at all: the reference arm exactly as ``load_reference_arm()``.
        self.plain = self.spec == ArmSpec()
        #: The reference arm's kinematics (beams and loads aside): the paper's equations apply.
        self.paper = (
            self.spec.replace(
                section=None,
                material=None,
                sections={},
                materials={},
                timoshenko=False,
                nonlinear=False,
                segments=None,
                payload=None,
                payload_com=None,
                payload_inertia=None,
                wrenches=(),
                joint_stiffness=None,
                joint_stiffnesses={},
            )
            == ArmSpec()
        )
        #: The payload of the command's calls: ``--payload``, else the spec's, else the
        #: command's default; a Payload body when the spec gives a centre of mass or inertia.
        self.payload: float | Payload = self.spec.payload_of(args.payload, args.payload_default)
        #: The wrenches of the command's calls.
        self.loads: tuple[Wrench, ...] = self.spec.wrenches

    @property
    def mass(self) -> float:
        """The payload's mass [kg]."""
        payload = self.payload
        return payload if isinstance(payload, float) else payload.mass

    def header(self) -> str:
        """The first line of a command's output: the arm, its joints, links and lengths."""
        arm = self.arm
        line = f"{self.spec.label} {arm.joint_names}, links {arm.flexible_links}, "
        line += f"a = {arm.link_lengths} m"
        return line if self.paper else line + f", tip {arm.tip_frame!r}, {arm.dofs}"

    def loads_line(self) -> str | None:
        """One line on the loads beyond the payload mass; None when there are none.

        The payload's centre of mass and inertia, each wrench in its short form, and the
        joints' stiffness (and the joints it is on).
        """
        from ..spec import format_inertia, format_vector, format_wrench

        spec, parts = self.spec, []
        if spec.payload_com is not None:
            parts.append(f"payload centre of mass {format_vector(spec.payload_com)} m")
        if spec.payload_inertia is not None:
            parts.append(f"payload inertia {format_inertia(np.array(spec.payload_inertia))} kg*m^2")
        if spec.wrenches:
            wrenches = ", ".join(format_wrench(w) for w in spec.wrenches)
            parts.append(f"wrench{'es' if len(spec.wrenches) > 1 else ''} {wrenches} [N, N*m]")
        stiffness = spec.joint_stiffness_of(self.arm.joint_names)
        if isinstance(stiffness, dict):
            joints = ", ".join(f"{j} {k:g}" for j, k in stiffness.items())
            parts.append(f"joint stiffness {joints} [N*m/rad]")
        elif stiffness is not None:
            parts.append(f"joint stiffness {stiffness:g} N*m/rad on every joint")
        return "loads: " + "; ".join(parts) if parts else None

    def theta_deg(self, given: Sequence[float] | None) -> list[float]:
        """Joint angles [deg]: as given, else 20 30 on the reference arm, else zeros."""
        if given is not None:
            return list(given)
        return [20.0, 30.0] if self.spec.is_reference else [0.0] * len(self.arm.joint_names)

    def beams(self) -> str | None:
        """One line on the beams of the deflection model; None for the plain reference arm."""
        from ..spec import format_material, format_section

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


def count(text: str) -> int | float | str:
    """An integer option's text as an int; else as given (a float, or the text).

    The library then refuses a value that is not an integer with its own message (e.g.
    ``workers must be None, an integer >= 1 or a concurrent.futures.Executor, got 1.5``).
    """
    try:
        return int(text)
    except ValueError:
        try:
            return float(text)
        except ValueError:
            return text


def array_of(values: Sequence[float], shape: tuple[int, ...]) -> np.ndarray:
    """Values as an array of ``shape`` when they fill it; else flat, for the API to refuse."""
    arr = np.array(values, dtype=float)
    return arr.reshape(shape) if arr.size == math.prod(shape) else arr


def csv_text(heads: Sequence[str], rows: Sequence[Sequence[float]] | np.ndarray) -> str:
    """A CSV table: the header line, then one line per row, each value to 10 digits.

    Args:
        heads: Column names.
        rows: The rows, each as long as ``heads``.

    Returns:
        The text, each line ending in a newline (``semiflex modes`` and ``simulate``).
    """
    lines = [",".join(heads)] + [",".join(f"{v:.10g}" for v in row) for row in rows]
    return "\n".join(lines) + "\n"


def vector_text(v: np.ndarray) -> str:
    """A vector as ``(x, y, z)``, 3 significant digits in exponent notation."""
    return "(" + ", ".join(f"{x:.3e}" for x in v) + ")"


def add_theta(p: argparse.ArgumentParser) -> None:
    """``--theta DEG...``: the joint angles of a command."""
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
    """``--workers N``: processes of the deflection model's batch."""
    p.add_argument(
        "--workers",
        type=count,
        default=None,
        metavar="N",
        help="processes for the deflection model's batch: the nonlinear beam model's "
        "equilibria (default: this process; the linear model is vectorised and ignores it)",
    )


def add_payload(p: argparse.ArgumentParser, default: float) -> None:
    """``--payload KG``: the mass at the tip [kg]; without it, the spec's, else ``default``.

    The option's value is None when not given; ``args.payload_default`` holds ``default``
    (:class:`CommandArm` resolves the payload).
    """
    p.add_argument(
        "--payload",
        type=float,
        default=None,
        metavar="KG",
        help=f"payload mass at the tip [kg] (default: an arm spec's payload, else {default:g})",
    )
    p.set_defaults(payload_default=default)


def add_exaggerate(p: argparse.ArgumentParser) -> None:
    """``--exaggerate F``: the display factor on the deflection."""
    p.add_argument(
        "--exaggerate",
        type=float,
        default=None,
        metavar="F",
        help="factor on the deflection (default: automatic, the tip moves 5%% of the reach)",
    )


def html_path(text: str | None) -> Path | None:
    """An ``--html`` value checked before any work (None: no page asked for).

    Raises:
        OutputError: The page cannot be written there (see
            :func:`semiflex_pin.viz.scene.check_html_path`).
    """
    from ..viz.scene import check_html_path

    return None if text is None else check_html_path(text)


class Terminated(KeyboardInterrupt):
    """A SIGTERM (``kill``, ``timeout``), raised as an interrupt (:func:`sigterm_as_interrupt`)."""


@contextlib.contextmanager
def sigterm_as_interrupt() -> Iterator[None]:
    """SIGTERM raises :class:`Terminated` (a KeyboardInterrupt) inside the block.

    So a SIGTERM unwinds like Ctrl-C: ``finally`` blocks run (the staging folder of a
    result set is removed, a meshcat server stops). Outside the main thread (where Python
    cannot set signal handlers) the block runs as it is.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def stop(signum: int, frame: object) -> None:
        raise Terminated

    previous = signal.signal(signal.SIGTERM, stop)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)
