"""The paper's commands: ``verify-paper`` and ``reproduce``."""

from __future__ import annotations

import argparse

from .options import add_workers, count


def cmd_verify_paper(args: argparse.Namespace) -> int:
    """Check the paper's printed equations against their symbolic derivation."""
    from ..paper import audit

    entries = audit.run_audit()
    print(audit.to_json(entries) if args.json else audit.format_table(entries))
    return 0


def verify_paper_options(p: argparse.ArgumentParser) -> None:
    """The options of ``semiflex verify-paper``."""
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")


def cmd_reproduce(args: argparse.Namespace) -> int:
    """Reproduce the paper's experiment: sweep table, summary and figures 10-15."""
    from ..paper.experiment import reproduce
    from ..paper.sweep import PAPER_MAX_DPX, PAPER_MAX_DPY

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


def reproduce_options(p: argparse.ArgumentParser) -> None:
    """The options of ``semiflex reproduce``."""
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
        type=count,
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
