"""The vibration commands: ``modes`` (frequencies over a grid) and ``simulate`` (a motion)."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..exceptions import InvalidOptionError, OutputError
from ..files import atomic_output_dir, check_output_dir
from .options import (
    CommandArm,
    add_arm_options,
    add_exaggerate,
    add_payload,
    add_theta,
    count,
    csv_text,
    html_path,
)

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from ..core import ArmModel
    from ..dynamics import Modes

#: The files ``semiflex modes --out`` writes (the figure only for a grid with an axis).
MODES_FILES = ("modes.csv", "first_mode.png")

#: The files ``semiflex simulate`` writes into ``--out``.
SIMULATE_FILES = ("simulation.csv", "tip_trace.png")

#: Default grid of ``semiflex modes`` on an arm of two joints: (joint, start, stop, points)
#: [deg].
DEFAULT_GRID = ((1, 0.0, 90.0, 4), (2, -90.0, 90.0, 5))


# ---------------------------------------------------------------------- shared
def _segments_option(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--segments",
        dest="dynamic_segments",
        type=count,
        default=None,
        metavar="K",
        help="segments per flexible link of the dynamic model (default: the beam model's, 8)",
    )


def _save_page(viewer: Any, path: Path) -> Path:
    """Write a viewer's page to ``path`` and stop its meshcat server (also on failure)."""
    try:
        return Path(viewer.save_html(path))
    finally:
        viewer.close()


def _degrees(values: Sequence[float]) -> str:
    return "[" + ", ".join(f"{v:g}" for v in values) + "]"


def _write(out: str, files: dict[str, Callable[[Path], object]]) -> list[Path]:
    """Write a result set into ``out`` (replacing it whole, see ``atomic_output_dir``)."""
    with atomic_output_dir(out, names=list(files)) as staging:
        for name, write in files.items():
            try:
                write(staging.path(name))
            except (OSError, MemoryError):
                raise
            except Exception as err:  # matplotlib failures become one clear error
                raise OutputError(f"cannot draw {name}: {err!r}") from err
    return staging.written


# ---------------------------------------------------------------------- modes
def grid_of(
    arm: ArmModel, theta_deg: Sequence[float], specs: Sequence[Sequence[str]] | None
) -> tuple[list[int], list[np.ndarray], np.ndarray]:
    """The configurations of ``semiflex modes``: ``--theta`` with grid joints replaced.

    Args:
        arm: The arm.
        theta_deg: The base configuration [deg] (one per joint; checked by the API).
        specs: ``--grid`` values, each (JOINT, START, STOP, N): JOINT a joint's name or
            number (1 = first), START and STOP [deg], N >= 1 points; None: the default
            grid on an arm of two joints (:data:`DEFAULT_GRID`), else the base alone.

    Returns:
        The grid's joint indices, each one's values [deg], and the configurations
        (N, n) [deg] in C order (the last grid joint varies fastest).

    Raises:
        InvalidOptionError: An unknown joint, a joint twice, a bad number.
    """
    names = list(arm.joint_names)
    if specs is None:
        specs = [[str(j), str(a), str(b), str(c)] for j, a, b, c in DEFAULT_GRID]
        if len(names) != 2:
            specs = []
    joints: list[int] = []
    values: list[np.ndarray] = []
    for joint, start, stop, points in specs:
        if joint in names:
            j = names.index(joint)
        elif joint.isdigit() and 1 <= int(joint) <= len(names):
            j = int(joint) - 1
        else:
            raise InvalidOptionError(
                f"--grid joint must be a joint name or number 1 to {len(names)} of "
                f"{arm.joint_names}, got {joint!r}"
            )
        if j in joints:
            raise InvalidOptionError(f"--grid gives joint {names[j]!r} twice")
        try:
            a, b, n = float(start), float(stop), int(points)
        except ValueError:
            n = 0
        if n < 1 or not (math.isfinite(a) and math.isfinite(b)):
            raise InvalidOptionError(
                "--grid takes JOINT START STOP N: START and STOP finite [deg], N an integer "
                f">= 1, got {' '.join((joint, start, stop, points))!r}"
            )
        joints.append(j)
        values.append(np.linspace(a, b, n))
    base = np.array(theta_deg, dtype=float)
    mesh = np.meshgrid(*values, indexing="ij")
    configs = np.tile(base, (int(np.prod([len(v) for v in values])), 1))
    for j, m in zip(joints, mesh):
        if j < base.size:  # a wrong --theta: the API says so
            configs[:, j] = m.ravel()
    return joints, values, configs


def cmd_modes(args: argparse.Namespace) -> int:
    """Natural frequencies of an arm over a grid of configurations, and its modes animated."""
    from ..dynamics import dynamics_of, modes

    html = html_path(args.html)
    if args.out is not None:  # before the modes, not after them
        check_output_dir(args.out, MODES_FILES)
    a = CommandArm(args)
    arm = a.arm
    theta_deg = a.theta_deg(args.theta)
    joints, values, configs = grid_of(arm, theta_deg, args.grid)
    found = [
        modes(arm, np.radians(c), a.payload, args.count, args.dynamic_segments, loads=a.loads)
        for c in configs
    ]
    freqs = np.array([m.frequencies for m in found])
    k = dynamics_of(arm, args.dynamic_segments).segmented.segments
    n = len(arm.joint_names)
    heads = [f"theta{j + 1}_deg" for j in range(n)] + [
        f"f{i + 1}_hz" for i in range(freqs.shape[1])
    ]
    rows = [list(c) + list(f) for c, f in zip(configs, freqs)]
    csv = csv_text(heads, rows)
    if args.csv:
        print(csv, end="")
    else:
        _print_modes(a, configs, freqs, k)
    written: list[Path] = []
    if args.out is not None:
        csv_name, figure_name = MODES_FILES
        files: dict[str, Callable[[Path], object]] = {csv_name: lambda p: p.write_text(csv)}
        if values:
            files[figure_name] = lambda p: _modes_figure(
                arm, joints, values, freqs[:, 0], a.mass, k
            ).savefig(p, dpi=110)
        written = _write(args.out, files)
    if html is not None:
        written.append(_modes_page(args, a, theta_deg, configs, found, html))
    if not args.csv:
        for path in written:
            print(f"wrote {path}")
    return 0


def _print_modes(a: CommandArm, configs: np.ndarray, freqs: np.ndarray, k: int) -> None:
    """Print the modes' table: the arm, a line per configuration, the first mode's range."""
    arm = a.arm
    n = len(arm.joint_names)
    print(a.header())
    if (line := a.beams()) is not None:
        print(line)
    if (line := a.loads_line()) is not None:
        print(line)
    stiff = getattr(arm.deflection_model, "joint_stiffness", None)
    springs = "joints locked" if stiff is None else "compliant joints on their springs"
    print(
        f"modes about the static equilibrium, payload {a.mass:g} kg, {k} segments "
        f"per link, {springs}: {len(configs)} configurations"
    )
    print(
        "".join(f"{f'theta{j + 1} [deg]':>14s}" for j in range(n))
        + "".join(f"{f'f{i + 1} [Hz]':>12s}" for i in range(freqs.shape[1]))
    )
    for c, f in zip(configs, freqs):
        print("".join(f"{v:14.2f}" for v in c) + "".join(f"{v:12.4f}" for v in f))
    lo, hi = int(np.argmin(freqs[:, 0])), int(np.argmax(freqs[:, 0]))
    print(
        f"first mode: {freqs[lo, 0]:.4f} Hz at theta = {_degrees(configs[lo])} deg to "
        f"{freqs[hi, 0]:.4f} Hz at {_degrees(configs[hi])} deg"
    )


def _modes_page(
    args: argparse.Namespace,
    a: CommandArm,
    theta_deg: Sequence[float],
    configs: np.ndarray,
    found: Sequence[Modes],
    html: Path,
) -> Path:
    """Save the page of the modes at ``theta_deg`` (those of the grid if it holds it)."""
    base = np.array(theta_deg, dtype=float)
    same = [m for c, m in zip(configs, found) if np.array_equal(c, base)]
    viewer = a.arm.show_modes(
        np.radians(theta_deg),
        a.payload,
        args.count,
        args.dynamic_segments,
        which=args.mode,
        amplitude=args.amplitude,
        found=same[0] if same else None,
        loads=a.loads,
    )
    return _save_page(viewer, html)


def _modes_figure(
    arm: ArmModel,
    joints: list[int],
    values: list[np.ndarray],
    first: np.ndarray,
    payload: float,
    segments: int,
) -> Figure:
    """The first natural frequency over the grid: a map (two grid joints) or a line."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.0, 5.0), layout="constrained")
    ax = fig.add_subplot()
    names = arm.joint_names
    if len(joints) >= 2:
        shape = [len(v) for v in values]
        grid = first.reshape(shape[0], shape[1], -1)[:, :, 0]  # further joints: their first
        mesh = ax.pcolormesh(values[1], values[0], grid, shading="nearest", cmap="viridis")
        fig.colorbar(mesh, ax=ax, label="first natural frequency [Hz]")
        ax.set_xlabel(f"{names[joints[1]]} [deg]")
        ax.set_ylabel(f"{names[joints[0]]} [deg]")
    else:
        ax.plot(values[0], first.reshape(len(values[0]), -1)[:, 0], marker="o")
        ax.set_xlabel(f"{names[joints[0]]} [deg]")
        ax.set_ylabel("first natural frequency [Hz]")
        ax.grid(True, alpha=0.3)
    ax.set_title(
        f"{arm.model.name}: first natural frequency, payload {payload:g} kg, "
        f"{segments} segments per link"
    )
    return fig


def modes_options(p: argparse.ArgumentParser) -> None:
    """The options of ``semiflex modes``."""
    add_theta(p)
    p.add_argument(
        "--grid",
        nargs=4,
        action="append",
        default=None,
        metavar=("JOINT", "START", "STOP", "N"),
        help="vary a joint (name or number, 1 = first) from START to STOP [deg] in N points; "
        "repeatable; the other joints at --theta (default on an arm of two joints: "
        "--grid 1 0 90 4 --grid 2 -90 90 5, else --theta alone)",
    )
    add_payload(p, 0.0)
    p.add_argument(
        "--count", type=count, default=3, metavar="C", help="modes per configuration (default: 3)"
    )
    _segments_option(p)
    p.add_argument("--csv", action="store_true", help="print CSV instead of the table")
    p.add_argument(
        "--out",
        default=None,
        metavar="DIR",
        help="write modes.csv and first_mode.png (the first frequency over the grid) there",
    )
    p.add_argument(
        "--html",
        default=None,
        metavar="FILE",
        help="write the modes at --theta, animated one after another, as a self-contained page",
    )
    p.add_argument(
        "--mode",
        nargs="+",
        type=count,
        default=None,
        metavar="N",
        help="modes the page plays (1 = lowest; default: all --count)",
    )
    p.add_argument(
        "--amplitude",
        type=float,
        default=None,
        metavar="M",
        help="largest displacement of a mode on the page [m] (default: 10%% of the reach)",
    )
    add_arm_options(p, nonlinear=False)


# ---------------------------------------------------------------------- simulate
def cmd_simulate(args: argparse.Namespace) -> int:
    """Simulate the vibrating arm: joints held or a quintic move; tip trace figure and CSV."""
    html = html_path(args.html)
    check_output_dir(args.out, SIMULATE_FILES)  # before the simulation, not after it
    a = CommandArm(args)
    arm = a.arm
    theta, what = _simulated_motion(args, a)
    sim = arm.simulate(
        theta,
        args.duration,
        payload=a.payload,
        loads=a.loads,
        damping_ratio=args.damping_ratio,
        segments=args.dynamic_segments,
        start=args.start,
        dt=args.dt,
    )
    n = len(arm.joint_names)
    heads = ["time_s", *(f"theta{j + 1}_rad" for j in range(n)), "tip_x_m", "tip_y_m", "tip_z_m"]
    table = np.column_stack([sim.time, sim.theta, sim.tip])
    csv = csv_text(heads, table)
    _print_simulation(args, a, sim, what)
    csv_name, figure_name = SIMULATE_FILES
    files: dict[str, Callable[[Path], object]] = {
        csv_name: lambda p: p.write_text(csv),
        figure_name: lambda p: _simulation_figure(arm, sim, what, a.mass).savefig(p, dpi=110),
    }
    written = _write(args.out, files)
    if html is not None:
        written.append(_save_page(arm.show_simulation(sim, exaggerate=args.exaggerate), html))
    for path in written:
        print(f"wrote {path}")
    return 0


def _simulated_motion(args: argparse.Namespace, a: CommandArm) -> tuple[Any, str]:
    """The joints of ``simulate``: held at --theta, or a quintic move --to in --move-time.

    Returns:
        The joint angles [rad] (an array, or a function of time [s]) and their description.
    """
    from ..dynamics import quintic
    from ..validation import positive

    arm = a.arm
    theta_deg = a.theta_deg(args.theta)
    theta0 = arm.check_theta(np.radians(theta_deg))
    if args.to is None:
        if args.move_time is not None:
            raise InvalidOptionError("--move-time needs --to THETA (the end of the move)")
        return theta0, f"held at theta = {_degrees(theta_deg)} deg"
    end = arm.check_theta(np.radians(args.to))
    if args.move_time is None:
        raise InvalidOptionError("--to needs --move-time T [s] (the duration of the move)")
    move_time = positive(args.move_time, "move_time", "s")
    what = f"quintic move from {_degrees(theta_deg)} to {_degrees(args.to)} deg in {move_time:g} s"
    return quintic(theta0, end, move_time), what


def _print_simulation(args: argparse.Namespace, a: CommandArm, sim: Any, what: str) -> None:
    """The summary of ``simulate``: the arm, the run, and where the tip went."""
    print(a.header())
    if (line := a.beams()) is not None:
        print(line)
    if (line := a.loads_line()) is not None:
        print(line)
    k = sim.dynamics.segmented.segments
    print(
        f"{what}, payload {a.mass:g} kg, damping ratio {args.damping_ratio:g}, start "
        f"{args.start}: {sim.time[-1]:g} s in {len(sim.time) - 1} steps of dt = {sim.dt:.4e} s, "
        f"{k} segments per link"
    )
    print(
        f"tip in O0 at t = 0: {_point(sim.tip[0])} m; "
        f"at t = {sim.time[-1]:g} s: {_point(sim.tip[-1])} m"
    )
    lo, hi = sim.tip.min(axis=0), sim.tip.max(axis=0)
    print(
        "tip range [m]: "
        + ", ".join(f"{c} [{lo[i]:.6f}, {hi[i]:.6f}]" for i, c in enumerate("xyz"))
    )


def _point(p: np.ndarray) -> str:
    return "(" + ", ".join(f"{v:.6f}" for v in p) + ")"


def _simulation_figure(arm: ArmModel, sim: Any, what: str, mass: float) -> Figure:
    """The tip's deflection over time (left) and its path in the plane of most motion."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11.0, 4.5), layout="constrained")
    left, right = fig.subplots(1, 2)
    tip = sim.tip
    rigid = np.array([arm.forward_kinematics(t)[:3, 3] for t in sim.theta])
    for i, c in enumerate("xyz"):
        left.plot(sim.time, (tip[:, i] - rigid[:, i]) * 1e3, label=c)
    left.set_xlabel("time [s]")
    left.set_ylabel("tip minus the rigid arm's tip, in O0 [mm]")
    left.legend(loc="best", fontsize=8)
    left.grid(True, alpha=0.3)
    spread = np.ptp(tip, axis=0)
    i, j = sorted(np.argsort(spread)[-2:])
    right.plot(tip[:, i], tip[:, j], linewidth=0.8)
    right.plot(tip[0, i], tip[0, j], "o", label="start")
    right.plot(tip[-1, i], tip[-1, j], "s", label="end")
    right.set_xlabel(f"tip {'xyz'[i]} in O0 [m]")
    right.set_ylabel(f"tip {'xyz'[j]} in O0 [m]")
    right.legend(loc="best", fontsize=8)
    right.grid(True, alpha=0.3)
    fig.suptitle(f"{arm.model.name}: {what}, payload {mass:g} kg", fontsize=10)
    return fig


def simulate_options(p: argparse.ArgumentParser) -> None:
    """The options of ``semiflex simulate``."""
    add_theta(p)
    p.add_argument(
        "--to",
        nargs="+",
        type=float,
        default=None,
        metavar="DEG",
        help="end of a quintic move from --theta [deg], one per joint (default: joints held)",
    )
    p.add_argument(
        "--move-time", type=float, default=None, metavar="T", help="duration of the move [s]"
    )
    p.add_argument(
        "--duration",
        type=float,
        default=1.0,
        metavar="S",
        help="simulated time [s] (default: 1)",
    )
    add_payload(p, 0.0)
    p.add_argument(
        "--damping-ratio",
        type=float,
        default=0.0,
        metavar="Z",
        help="modal damping ratio, >= 0 (default: 0, undamped)",
    )
    p.add_argument(
        "--start",
        default="undeformed",
        metavar="undeformed|equilibrium",
        help="initial state: undeformed (released under its weight, default) or the static "
        "equilibrium, at rest",
    )
    _segments_option(p)
    p.add_argument(
        "--dt",
        type=float,
        default=None,
        metavar="S",
        help="time step [s] (default: from the accuracy of the first mode)",
    )
    p.add_argument(
        "--out",
        default="semiflex-simulation",
        metavar="DIR",
        help="output folder for simulation.csv and tip_trace.png (default: %(default)s)",
    )
    p.add_argument(
        "--html",
        default=None,
        metavar="FILE",
        help="write the motion, animated in slow motion, as a self-contained page",
    )
    add_exaggerate(p)
    add_arm_options(p, nonlinear=False)
