"""``semiflex bench``: the speed figures, measured in a fresh single-threaded process."""

from __future__ import annotations

import argparse
import os
import subprocess
import sys


def cmd_bench(args: argparse.Namespace) -> int:
    """Measure the speed figures (single and batch FK, deflection, IK, memory) with targets."""
    from ..bench import THREAD_VARIABLES

    env = dict(os.environ, **dict.fromkeys(THREAD_VARIABLES, "1"))
    cmd = [sys.executable, "-m", "semiflex_pin.bench", "--size", str(args.size)]
    cmd += ["--repeats", str(args.repeats)] + (["--json"] if args.json else [])
    done = subprocess.run(cmd, env=env, capture_output=True, text=True)  # one thread from start
    sys.stdout.write(done.stdout)
    sys.stderr.write(done.stderr)
    return done.returncode


def bench_options(p: argparse.ArgumentParser) -> None:
    """The options of ``semiflex bench``."""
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
