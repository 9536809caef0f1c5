"""The ``semiflex`` parser (one subcommand per job) and :func:`main` (errors as exit code 2)."""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
import warnings
from collections.abc import Callable, Sequence

from ..exceptions import SemiflexError
from ..memory import memory_budget
from . import bench, dynamics, identification, kinematics, paper, view
from .options import Parser, Terminated, sigterm_as_interrupt

#: The subcommands in the order of ``semiflex --help``: name, function, its options.
COMMANDS: tuple[
    tuple[
        str,
        Callable[[argparse.Namespace], int],
        Callable[[argparse.ArgumentParser], None],
    ],
    ...,
] = (
    ("fk", kinematics.cmd_fk, kinematics.fk_options),
    ("extend", kinematics.cmd_extend, kinematics.extend_options),
    ("verify-paper", paper.cmd_verify_paper, paper.verify_paper_options),
    ("reproduce", paper.cmd_reproduce, paper.reproduce_options),
    ("view", view.cmd_view, view.view_options),
    ("compensate", kinematics.cmd_compensate, kinematics.compensate_options),
    ("map", kinematics.cmd_map, kinematics.map_options),
    ("modes", dynamics.cmd_modes, dynamics.modes_options),
    ("simulate", dynamics.cmd_simulate, dynamics.simulate_options),
    ("identify", identification.cmd_identify, identification.identify_options),
    (
        "design-experiment",
        identification.cmd_design_experiment,
        identification.design_experiment_options,
    ),
    ("bench", bench.cmd_bench, bench.bench_options),
)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``semiflex``."""
    parser = Parser(
        prog="semiflex",
        description="Semi-flexible robot links for Pinocchio (Jweeg & Al-Khafaji, 2012).",
    )
    from .. import __version__

    parser.add_argument("--version", action="version", version=f"semiflex_pin {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    for name, func, options in COMMANDS:
        p = sub.add_parser(name, help=func.__doc__, description=func.__doc__)
        p.set_defaults(func=func)
        options(p)
        p.add_argument(
            "--memory-budget",
            metavar="SIZE",
            help="most memory one computation may allocate, e.g. 32GiB, 512MB, 2e9 or "
            "unlimited (default: $SEMIFLEX_MEMORY_BUDGET, else half of this machine's memory)",
        )
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``semiflex``; library errors print one line and exit with code 2.

    Warnings (e.g. a deflection beyond the first-order model's range) print as one line
    ``semiflex: warning: <message>`` each, a message once, instead of Python's
    file-and-line format; the warning filters (``-W``) apply as usual. SIGTERM (``kill``,
    ``timeout``) stops a command as Ctrl-C does, its staging folder removed, and exits with
    143.
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    shown: set[str] = set()

    def show(message: Warning | str, *args: object, **kwargs: object) -> None:
        if str(message) not in shown:
            shown.add(str(message))
            print(f"semiflex: warning: {message}", file=sys.stderr)

    with warnings.catch_warnings(), sigterm_as_interrupt():
        warnings.showwarning = show
        try:
            with contextlib.ExitStack() as stack:
                if getattr(args, "memory_budget", None) is not None:
                    stack.enter_context(memory_budget(args.memory_budget, "--memory-budget"))
                return int(args.func(args) or 0)
        except SemiflexError as err:
            print(f"semiflex: error: {err}", file=sys.stderr)
            return 2
        except Terminated:  # SIGTERM: unwound like Ctrl-C (staging folders removed)
            print("semiflex: terminated", file=sys.stderr)
            return 143  # 128 + SIGTERM, as a shell reports it
        except KeyboardInterrupt:
            print("semiflex: interrupted", file=sys.stderr)
            return 130
        except BrokenPipeError:  # the reader went away (`semiflex fk | head -1`): stop quietly
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # no flush error
            return 141  # 128 + SIGPIPE, as a shell reports it
