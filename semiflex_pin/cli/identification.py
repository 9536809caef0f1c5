"""The calibration commands: ``identify`` and ``design-experiment``."""

from __future__ import annotations

import argparse
import itertools
import math
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..core import ArmModel
from ..exceptions import InvalidOptionError
from .options import CommandArm, add_arm_options

if TYPE_CHECKING:
    from ..core import Wrench
    from ..identification import IdentificationResult, Measurements
    from ..identification.design import ExperimentDesign

#: Default measurement noise of ``design-experiment`` [m]: a laser tracker.
DEFAULT_SIGMA = 2e-5


def _no_payload(p: argparse.ArgumentParser) -> None:
    """The loads of each row are the CSV's: no ``--payload`` (CommandArm's default 0)."""
    p.set_defaults(payload=None, payload_default=0.0)


def _params(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--params",
        nargs="+",
        required=True,
        metavar="NAME",
        help="parameters to identify: JOINT.k, LINK.EA, LINK.EIy, LINK.EIz, LINK.GJ "
        "(the others stay at the arm's values)",
    )


def _writable(path: str | None, what: str) -> Path | None:
    """An output path checked before any work: its folder exists."""
    if path is None:
        return None
    out = Path(path)
    if not out.parent.is_dir():
        from ..exceptions import OutputError

        raise OutputError(f"cannot write {what} {str(out)!r}: no folder {str(out.parent)!r}")
    return out


def cmd_identify(args: argparse.Namespace) -> int:
    """Identify joint and link stiffnesses from measured tips; write the identified arm."""
    from ..identification import Measurements, identify

    out = _writable(args.output, "the arm spec")
    a = CommandArm(args)
    arm = a.arm
    meas = Measurements.from_csv(args.measurements)
    result = identify(arm, meas, args.params)
    print(a.header())
    _print_identified(meas, result)
    if out is not None:
        _write_identified(a, result, out)
    return 0


def _print_identified(meas: Measurements, result: IdentificationResult) -> None:
    """The identified parameters with their spread, the worst correlation and the fit."""
    mode = "differential" if meas.differential else "absolute (registration and tool fitted)"
    model_kind = "nonlinear" if result.nonlinear else "linear"
    print(f"{meas.count} measurements, {mode}, {model_kind} beams")
    width = max(len(n) for n in result.names)
    for n in result.names:
        value, std, nominal = result.parameters[n], result.std[n], result.nominal[n]
        print(
            f"  {n:<{width}}  {value:.6g} ± {std:.3g}  ({std / value * 100:.2g} %, "
            f"nominal {nominal:.6g})"
        )
    p = len(result.names)
    if p > 1:
        corr = np.abs(result.correlation - np.eye(p))
        i, j = np.unravel_index(int(np.argmax(corr)), corr.shape)
        print(
            f"worst correlation: {result.names[i]} – {result.names[j]} "
            f"{result.correlation[i, j]:+.3f}"
        )
    if result.chi2 is not None:
        assert meas.sigma is not None
        sigma = float(np.sqrt(np.mean(meas.sigma**2)))
        if meas.differential:
            sigma *= math.sqrt(2.0)  # a difference of two measurements
        print(
            f"residual RMS {result.rms:.3g} m against sigma {sigma:.3g} m "
            f"(ratio {result.rms / sigma:.3f}); chi2 {result.chi2:.4g} for {result.dof} "
            f"degrees of freedom, p-value {result.p_value:.3g}"
        )
    else:
        print(
            f"residual RMS {result.rms:.3g} m; no sigma in the measurements: sigma estimated "
            f"{result.sigma:.3g} m"
        )
    print(f"condition number {result.condition_number:.3g}")


def _write_identified(a: CommandArm, result: IdentificationResult, out: Path) -> None:
    """The arm spec with the identified joint stiffnesses and link sections, to ``out``."""
    from ..identification.parameters import StiffnessSection

    arm = a.arm
    model = result.model
    spec = a.spec
    joints = {n[:-2]: result.parameters[n] for n in result.names if n.endswith(".k")}
    links = {n.rsplit(".", 1)[0] for n in result.names if not n.endswith(".k")}
    sections = dict(spec.sections)
    for link in sorted(links):
        s = model.sections[link]
        sections[link] = StiffnessSection(s.area, s.iy, s.iz, s.torsion_constant)
    written = spec.replace(
        links=tuple(arm.flexible_links),
        sections=sections,
        joint_stiffnesses={**spec.joint_stiffnesses, **joints},
    )
    spec_text = written.to_dict(arm.joint_names)  # any failure before the file exists
    assert spec_text
    written.to_json(out, arm.joint_names)
    print(f"wrote {out}")


def identify_options(p: argparse.ArgumentParser) -> None:
    """The options of ``semiflex identify``."""
    p.add_argument(
        "measurements",
        metavar="MEASUREMENTS.csv",
        help="measured tips under known loads (columns: theta_<joint>, x, y, z, sigma or "
        "sigma_x.., payload, wrench_<frame>_fx.., reference; see sf.Measurements)",
    )
    _params(p)
    p.add_argument(
        "-o",
        "--output",
        metavar="SPEC.json",
        default=None,
        help="write the identified arm as an arm spec file (--spec of every command)",
    )
    add_arm_options(p)
    _no_payload(p)


def _grid(arm: ArmModel, steps: int) -> np.ndarray:
    """``steps`` angles per joint inside its range (:func:`joint_range`), every combination."""
    from ..workspace import joint_range

    axes = []
    for k in range(len(arm.joint_names)):
        lo, hi = joint_range(arm, k)
        axes.append(np.linspace(lo, hi, steps + 2)[1:-1])  # inside the limits
    return np.array(list(itertools.product(*axes)))


def cmd_design_experiment(args: argparse.Namespace) -> int:
    """Choose the poses and loads to measure for identify; write them as a CSV to measure."""
    from ..identification import Measurements, design_experiment
    from ..spec import parse_vector

    out = _writable(args.output, "the poses")
    a = CommandArm(args)
    candidates, payloads, loads = _design_candidates(args, a)
    test = None
    if args.test_poses is not None:
        test = Measurements.from_csv(args.test_poses, tips=False)
    sigma = args.sigma
    if sigma is None and not (
        isinstance(candidates, Measurements) and candidates.sigma is not None
    ):
        sigma = DEFAULT_SIGMA
    tool = (0.0, 0.0, 0.0) if args.tool is None else parse_vector(args.tool, "tool")
    design = design_experiment(
        a.arm,
        candidates,
        args.count,
        args.params,
        criterion=args.criterion,
        test_poses=test,
        sigma=sigma,
        payloads=payloads,
        loads=loads,
        tool=tool,
        differential=args.differential,
    )
    print(a.header())
    count = candidates.count if isinstance(candidates, Measurements) else np.shape(candidates)[0]
    _print_design(design, count)
    assert out is not None
    design.to_csv(out)
    print(f"wrote {out}: {len(design.template.thetas)} rows to measure (add x, y, z)")
    return 0


def _design_candidates(
    args: argparse.Namespace, a: CommandArm
) -> tuple[Measurements | np.ndarray, object, tuple[Wrench, ...]]:
    """The candidate rows of ``design-experiment``: from ``--candidates`` or ``--grid``.

    Returns:
        The candidates (Measurements read from the CSV, or (N, n) grid angles [rad]), their
        payloads and their wrenches.

    Raises:
        InvalidOptionError: Both or neither of ``--candidates`` and ``--grid``, or a
            ``--grid`` that is not an integer >= 1.
    """
    from ..identification import Measurements

    if (args.candidates is None) == (args.grid is None):
        raise InvalidOptionError(
            "give the candidates with --candidates CSV or --grid STEPS (one of them)"
        )
    if args.candidates is not None:
        return Measurements.from_csv(args.candidates, tips=False), 0.0, ()
    if isinstance(args.grid, bool) or not isinstance(args.grid, int) or args.grid < 1:
        raise InvalidOptionError(f"--grid must be an integer >= 1, got {args.grid!r}")
    poses = _grid(a.arm, args.grid)
    masses = list(args.payloads)
    return np.repeat(poses, len(masses), axis=0), np.tile(masses, len(poses)), a.loads


def _print_design(design: ExperimentDesign, count: int) -> None:
    """The chosen rows' count and each parameter's predicted standard deviation."""
    print(
        f"{design.rows.size} of {count} candidates, criterion {design.criterion} "
        f"({design.method}, {design.exchanges} exchanges)"
    )
    width = max(len(n) for n in design.names)
    for n in design.names:
        std, nominal = design.std[n], design.nominal[n]
        print(
            f"  {n:<{width}}  predicted std {std:.3g} "
            f"({std / nominal * 100:.2g} % of {nominal:.6g})"
        )
    if design.test_std is not None:
        norm = np.linalg.norm(design.test_std, axis=1)
        print(f"test poses: predicted tip std up to {norm.max():.3g} m ({norm.size} poses)")


def design_experiment_options(p: argparse.ArgumentParser) -> None:
    """The options of ``semiflex design-experiment``."""
    from ..identification.design import CRITERIA
    from .options import count

    p.add_argument(
        "-o", "--output", required=True, metavar="POSES.csv", help="the chosen rows to measure"
    )
    p.add_argument("--count", type=count, required=True, metavar="N", help="rows to choose")
    _params(p)
    p.add_argument(
        "--criterion",
        default="D",
        metavar="|".join(CRITERIA),
        help="D: the smallest confidence region of the parameters; test-pose: the smallest "
        "predicted tip variance at --test-poses (default: D)",
    )
    _candidate_options(p)
    _measurement_options(p)
    add_arm_options(p)
    _no_payload(p)


def _candidate_options(p: argparse.ArgumentParser) -> None:
    """``design-experiment``'s candidate rows: a CSV, or a grid at some payloads."""
    from .options import count

    p.add_argument(
        "--candidates",
        metavar="CSV",
        default=None,
        help="candidate rows: the measurement columns without x, y, z",
    )
    p.add_argument(
        "--grid",
        type=count,
        default=None,
        metavar="STEPS",
        help="or candidates on a grid: STEPS angles per joint inside its limits, each at "
        "every --payloads mass (and the --wrench loads)",
    )
    p.add_argument(
        "--payloads",
        nargs="+",
        type=float,
        default=[1.0],
        metavar="KG",
        help="payload masses of the grid's candidates [kg] (default: 1)",
    )
    p.add_argument(
        "--test-poses",
        metavar="CSV",
        default=None,
        help="working poses and loads (measurement columns without x, y, z)",
    )


def _measurement_options(p: argparse.ArgumentParser) -> None:
    """``design-experiment``'s measurement: its noise, the measured point, differential."""
    p.add_argument(
        "--sigma",
        type=float,
        default=None,
        metavar="M",
        help=f"measurement noise [m] (default: the candidates' sigma columns, else "
        f"{DEFAULT_SIGMA:g})",
    )
    p.add_argument(
        "--tool", metavar="X,Y,Z", default=None, help="the measured point in the tip frame [m]"
    )
    p.add_argument(
        "--differential",
        action="store_true",
        help="measure each row against an unloaded reference at its pose (written after)",
    )
