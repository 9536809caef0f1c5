"""``semiflex view``: the meshcat viewer, served until interrupted or written as a page."""

from __future__ import annotations

import argparse
import time
import urllib.parse

import numpy as np

from ..exceptions import InvalidOptionError
from .options import (
    CommandArm,
    add_arm_options,
    add_exaggerate,
    add_payload,
    add_theta,
    html_path,
    sigterm_as_interrupt,
)


def cmd_view(args: argparse.Namespace) -> int:
    """Show an arm in meshcat: rigid ghost, exaggerated deflection, the paper's sweep."""
    from ..viz.viewer import DEFAULT_PORT

    html = html_path(args.html)
    a = CommandArm(args)
    arm = a.arm
    theta_deg = a.theta_deg(args.theta)
    if args.animate and len(arm.joint_names) != 2:
        raise InvalidOptionError(
            f"--animate plays the paper's sweep of two joints; {a.spec.label} has "
            f"{len(arm.joint_names)}: {arm.joint_names}"
        )
    viewer = arm.show(
        np.radians(theta_deg), payload=a.payload, exaggerate=args.exaggerate, loads=a.loads
    )
    if args.animate:
        viewer.animate_sweep(payload=a.payload, exaggerate=args.exaggerate, loads=a.loads)
    what = "the paper's sweep" if args.animate else f"theta = {theta_deg} deg"
    print(
        f"{a.spec.label}, {what}, payload {a.mass:g} kg: "
        f"deflection shown x{viewer.exaggeration:g} (not to scale)"
    )
    if (line := a.beams()) is not None:
        print(line)
    if (line := a.loads_line()) is not None:
        print(line)
    try:
        if html is not None:
            print(f"wrote {viewer.save_html(html)}")
            return 0
        url = viewer.url()
        port = urllib.parse.urlparse(url).port
        if port != DEFAULT_PORT:
            print(f"port {DEFAULT_PORT} is busy: meshcat took the next free port, {port}")
        with sigterm_as_interrupt():  # before the URL is out: a SIGTERM may follow at once
            try:
                print(f"meshcat viewer at {url} (Ctrl-C to stop)", flush=True)
                wait_until_interrupted()
            except KeyboardInterrupt:
                print("stopped")
        return 0
    finally:
        viewer.close()


def wait_until_interrupted() -> None:
    """Sleep until Ctrl-C (or SIGTERM, see :func:`sigterm_as_interrupt`) while meshcat serves."""
    while True:
        time.sleep(3600)


def view_options(p: argparse.ArgumentParser) -> None:
    """The options of ``semiflex view``."""
    add_theta(p)
    add_payload(p, 1.0)
    add_exaggerate(p)
    p.add_argument("--animate", action="store_true", help="play the paper's sweep, with tip traces")
    p.add_argument(
        "--html",
        default=None,
        metavar="FILE",
        help="write a self-contained page (offline, animation included) and exit",
    )
    add_arm_options(p)
