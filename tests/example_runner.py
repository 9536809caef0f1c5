"""Run example scripts as ``python SCRIPT ARGS...`` does, each in a process forked from this one.

``python tests/example_runner.py JOBS`` imports what the examples import (semiflex_pin and
its dependencies) once, then runs each job of the JSON file ``JOBS`` in a child forked from
that state: the child sets its working folder, its extra environment variables,
``sys.argv`` and ``sys.path[0]`` (the script's folder) as the interpreter would, sends its
stdout and stderr to the job's files and runs the script as ``__main__``
(``runpy.run_path``). It ends as a script ends (its ``SystemExit``, or a traceback and exit
code 1; the atexit handlers run). The parent writes each job's exit code into ``JOBS``
(``-9`` for a job killed after ``timeout`` seconds). tests/test_examples.py uses it to pay
the interpreter's start and these imports once instead of once per example.
"""

from __future__ import annotations

import json
import os
import runpy
import signal
import sys
import time

# what the examples import, loaded before the fork (their import is the cost saved)
import example_robot_data  # noqa: F401
import matplotlib.pyplot  # noqa: F401
import numpy  # noqa: F401
import pinocchio  # noqa: F401
import scipy.linalg  # noqa: F401

import semiflex_pin  # noqa: F401
import semiflex_pin.paper.experiment  # noqa: F401


def child(job: dict) -> None:
    """In the forked child: become ``python SCRIPT ARGS...`` and run the script."""
    for fd, name in ((1, "stdout"), (2, "stderr")):
        os.dup2(os.open(job[name], os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644), fd)
    os.chdir(job["cwd"])
    os.environ.update(job["env"])
    sys.argv = [job["script"], *job["args"]]
    sys.path[0] = os.path.dirname(job["script"])
    runpy.run_path(job["script"], run_name="__main__")
    raise SystemExit(0)


def wait(pid: int, timeout: float) -> int:
    """The exit code of child ``pid`` (negative: the signal that ended it)."""
    deadline = time.monotonic() + timeout
    while True:
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            return os.waitstatus_to_exitcode(status)
        if time.monotonic() > deadline:  # a hung script: ended, reported as killed
            os.kill(pid, signal.SIGKILL)
        time.sleep(0.02)


def main() -> None:
    """Run every job of the file named by ``sys.argv[1]``, one after the other."""
    path = sys.argv[1]
    with open(path) as f:
        jobs = json.load(f)
    for job in jobs:
        sys.stdout.flush()
        sys.stderr.flush()
        pid = os.fork()
        if pid == 0:
            child(job)  # ends the child: does not return
        job["returncode"] = wait(pid, job["timeout"])
    with open(path, "w") as f:
        json.dump(jobs, f)


if __name__ == "__main__":
    main()
