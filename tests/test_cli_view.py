"""Tests of semiflex_pin.cli.view: ``semiflex view``, its page, its server and its errors."""

from __future__ import annotations

import contextlib
import re
import socket
import subprocess
import sys
import urllib.request
from pathlib import Path

import numpy as np
import pytest
from helpers import DEFAULT_BEAMS, UR5, cli_ur5, page_commands

from semiflex_pin.cli import main
from semiflex_pin.cli import view as cli_view
from semiflex_pin.viz import viewer as viz


def test_view_on_ur5(tmp_path, capsys):
    page = tmp_path / "ur5.html"
    theta = ["--theta", "17", "-57", "69", "-86", "-90", "0"]
    assert (
        main(["view", *UR5, "--dofs", "spatial", *theta, "--payload", "3", "--html", str(page)])
        == 0
    )
    out = capsys.readouterr().out.splitlines()
    viewer = cli_ur5().show(np.radians([17, -57, 69, -86, -90, 0]), payload=3.0)
    factor = viewer.exaggeration
    viewer.close()
    assert out == [
        f"ur5, theta = [17.0, -57.0, 69.0, -86.0, -90.0, 0.0] deg, payload 3 kg: deflection "
        f"shown x{factor:g} (not to scale)",
        f"beams: upper_arm_link, forearm_link: tube:0.05,0.003 aluminium {DEFAULT_BEAMS}",
        f"wrote {page}",
    ]
    assert f"<title>semiflex_pin: ur5, deflection x{factor:g}</title>" in page.read_text()


def test_view_animate_needs_two_joints(tmp_path, capsys):
    assert main(["view", *UR5, "--animate", "--html", str(tmp_path / "a.html")]) == 2
    assert capsys.readouterr().err == (
        "semiflex: error: --animate plays the paper's sweep of two joints; ur5 has 6: "
        "('shoulder_pan_joint', 'shoulder_lift_joint', 'elbow_joint', 'wrist_1_joint', "
        "'wrist_2_joint', 'wrist_3_joint')\n"
    )
    assert not any(tmp_path.iterdir())


@pytest.mark.parametrize(
    "argv, message",
    [
        (
            ["--exaggerate", "-2"],
            "exaggerate must be a finite factor >= 0 (None: automatic), got -2.0",
        ),
        (
            ["--exaggerate", "nan"],
            "exaggerate must be a finite factor >= 0 (None: automatic), got nan",
        ),
        (["--payload", "-1"], "payload must be >= 0 kg, got -1.0"),
    ],
)
def test_cli_bad_values_exit_2(argv, message, capsys):
    assert main(["view", *argv]) == 2
    assert capsys.readouterr().err == f"semiflex: error: {message}\n"


def test_cli_wrong_theta_count_exits_2(capsys):
    assert main(["view", "--theta", "10"]) == 2  # one angle per joint, as the API says
    assert capsys.readouterr().err == (
        "semiflex: error: theta must have shape (2,) [rad], one per joint of "
        "('joint1', 'joint2'), got shape (1,)\n"
    )


def test_cli_writes_the_animated_page_atomically(tmp_path, capsys):
    out = tmp_path / "view.html"
    assert main(["view", "--animate", "--exaggerate", "50", "--html", str(out)]) == 0
    printed = capsys.readouterr().out
    assert printed == (
        "reference arm, the paper's sweep, payload 1 kg: deflection shown x50 (not to scale)\n"
        f"wrote {out}\n"
    )
    html = out.read_text()
    assert "<title>semiflex_pin: semiflex_2dof sweep, deflection x50</title>" in html
    assert ("set_animation", "") in page_commands(html)
    assert [p.name for p in tmp_path.iterdir()] == ["view.html"]


def test_cli_serves_and_says_when_the_port_is_busy(monkeypatch, capsys):
    holder = socket.socket()
    with contextlib.suppress(OSError):  # already taken by someone else: busy all the same
        holder.bind(("127.0.0.1", viz.DEFAULT_PORT))
        holder.listen()
    pages = []

    def serve():
        out = capsys.readouterr().out
        pages.append(out)
        url = re.search(r"meshcat viewer at (\S+) ", out)
        pages.append(url.group(1))
        with urllib.request.urlopen(url.group(1), timeout=10) as r:
            pages.append(r.status)
        raise KeyboardInterrupt

    monkeypatch.setattr(cli_view, "wait_until_interrupted", serve)
    try:
        assert main(["view", "--exaggerate", "100"]) == 0
    finally:
        holder.close()
    out, url, status = pages
    port = int(url.split(":")[2].split("/")[0])
    assert status == 200 and port != viz.DEFAULT_PORT
    assert out.splitlines()[1:] == [
        f"port {viz.DEFAULT_PORT} is busy: meshcat took the next free port, {port}",
        f"meshcat viewer at http://127.0.0.1:{port}/static/ (Ctrl-C to stop)",
    ]
    assert capsys.readouterr().out == "stopped\n"


def test_cli_server_stops_on_sigterm_without_leaving_meshcat_behind():
    proc = subprocess.Popen(
        [sys.executable, "-m", "semiflex_pin.cli", "view", "--exaggerate", "100"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        lines = [proc.stdout.readline()]
        while lines[-1] and not lines[-1].startswith("meshcat viewer at"):
            lines.append(proc.stdout.readline())  # the port may be busy: one more line
        assert lines[-1].startswith("meshcat viewer at http://127.0.0.1:"), lines
        children = Path(f"/proc/{proc.pid}/task/{proc.pid}/children").read_text().split()
        assert len(children) == 1  # meshcat's server
        proc.terminate()
        out, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:  # a failed check: stop it the same way, meshcat included
            proc.terminate()
            proc.wait(timeout=20)
    assert (proc.returncode, out, err) == (0, "stopped\n", "")
    assert not Path(f"/proc/{children[0]}").exists()
