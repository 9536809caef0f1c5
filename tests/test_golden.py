"""The outputs of five arms against those stored at the end of issue 20 (tests/golden.py).

Issue 20 ("nothing here may change a result beyond round-off: keep bit-identity where the
computation is the same, and 1e-12 relative otherwise, tested against today's outputs on
five arms"): before ``tests/data/golden.npz`` was written, the same 115 outputs of the code
of the day the issue was filed (91cdade) were compared with the final ones: 103
bit-identical; ur5's nonlinear deflections within 1.4e-16 of their scale; the
compensating IK's θ within its tolerance (the tip within 1e-10 m of the target: θ moved
along the self-motion of the redundant arms, by up to 1.5e-9 rad on the 20-link chain,
6e-11 on panda, 2e-12 on ur5); the modes changed on purpose (the links' consistent mass,
issue 20 item 2: f3 of the reference arm at k = 4 by 1.2 %, towards the finite-element
frequencies, see test_consistent.py).

Here the code of the day is held to the stored outputs to 1e-12 of each output's scale,
and the IK, an iterate stopped at its tolerance, to the tolerance.
"""

from __future__ import annotations

import numpy as np
import pytest
from golden import GOLDEN, outputs
from helpers import COPY_IK, FIVE_ARMS, relative_error


@pytest.fixture(scope="module")
def stored() -> dict[str, np.ndarray]:
    with np.load(GOLDEN) as data:
        return {name: data[name] for name in data.files}


@pytest.fixture(scope="module")
def found() -> dict[str, np.ndarray]:
    return outputs()


def _is_ik(name: str) -> bool:
    return name.split("|")[1] == str(COPY_IK)


def test_the_same_outputs_are_computed_as_were_stored(stored, found):
    assert sorted(found) == sorted(stored)
    assert len(stored) == 115
    for arm in FIVE_ARMS:
        assert any(name.startswith(f"{arm}|") for name in stored), arm


@pytest.mark.parametrize("arm", list(FIVE_ARMS))
def test_every_output_is_the_stored_one_to_1e12(stored, found, arm):
    names = [n for n in stored if n.startswith(f"{arm}|") and not _is_ik(n)]
    assert names
    worst = {name: relative_error(found[name], stored[name]) for name in names}
    assert max(worst.values()) <= 1e-12, {k: v for k, v in worst.items() if v > 1e-12}


@pytest.mark.parametrize("arm", list(FIVE_ARMS))
def test_the_ik_reaches_the_stored_solution_within_its_tolerance(stored, found, arm):
    theta, stored_theta = found[f"{arm}|{COPY_IK}|0"], stored[f"{arm}|{COPY_IK}|0"]
    # both iterates stop within 1e-10 m of the target; on a redundant arm they may lie
    # apart along the self-motion by about the tolerance over the reach
    assert relative_error(theta, stored_theta) <= 1e-8
    built = FIVE_ARMS[arm]()
    tips = [built.tip_position(t, 1.3) for t in (theta, stored_theta)]
    assert np.linalg.norm(tips[0] - tips[1]) <= 2e-10
    assert relative_error(found[f"{arm}|{COPY_IK}|1"], stored[f"{arm}|{COPY_IK}|1"]) <= 1e-8


def test_a_changed_result_is_caught(stored, found):
    # the comparison sees a change of one part in 1e11 of one leaf
    name = "ur5|0|0"  # the exact FK's pose
    changed = found[name] * (1.0 + 1e-11)
    assert relative_error(changed, stored[name]) > 1e-12
