"""Tests of semiflex_pin.deflection.newton: Newton's method with load stepping."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from helpers import EI, G, L, assert_close, cantilever, tip, tip_elastica

import semiflex_pin as sf
from semiflex_pin.deflection.newton import StaticProblem


def test_load_stepping_reaches_what_one_full_step_cannot():
    # alpha = 10 on 8 segments: Newton from the unloaded beam fails at the full load
    arm, beam = cantilever(8)
    payload = 10.0 * EI / L**2 / G
    eq = beam.segmented.equilibrium(np.zeros(1), payload)
    assert eq.load_steps > 1
    x, v, _ = tip_elastica(10.0)
    assert_close(tip(arm, payload), [x * L, -v * L, 0.0], atol=1e-3)


@pytest.mark.parametrize("alpha", [1.0, 2.0])
def test_newton_converges_quadratically(alpha, monkeypatch):
    # the full load in one step on 8 segments (alpha = P·L²/EI), from the straight beam:
    # with the exact tangent ∇²U + ∂g/∂z each residual is at most |r_k|²/|r_0| (measured
    # |r_k+1|·|r_0|/|r_k|² = 0.06 to 0.08 at alpha = 1, 0.09 to 0.3 at alpha = 2) until
    # round-off, in 5 iterations; without ∂g/∂z the convergence is linear (14 iterations
    # at alpha = 1, 416 in 6 load steps at alpha = 2)
    residuals = []
    tangent = StaticProblem.tangent

    def recorded(self, x, factor):
        r, K = tangent(self, x, factor)
        residuals.append(float(np.linalg.norm(r)))
        return r, K

    monkeypatch.setattr(StaticProblem, "tangent", recorded)
    _, beam = cantilever(8)
    eq = beam.segmented.equilibrium(np.zeros(1), alpha * EI / L**2 / G)
    r = np.array(residuals[: eq.iterations])  # the first load step
    above = r[1:] > 1e-10 * r[0]  # the residuals not yet at round-off
    assert above.sum() >= 3
    ratios = (r[1:] * r[0] / r[:-1] ** 2)[above]
    assert ratios.max() <= 0.5, ratios
    assert eq.load_steps == 1 and eq.iterations == len(residuals) == 5


BUCKLING = re.compile(
    r"no stable static equilibrium found for payload=(\S+) kg at theta=\[(\S+)\] rad "
    r"\(segments=8\): the load buckles the undeformed arm \(its tangent stiffness loses "
    r"positive definiteness at (\S+) of the full load \(gravity and payload\), in a mode "
    r"mostly of link 'link1'\); an equilibrium past buckling, folded over, is not taken"
)


@pytest.mark.parametrize("lean_deg", [0.0, 0.5, 1.0, 10.0])
def test_a_column_beyond_its_buckling_load_raises_convergence_error(lean_deg):
    # the link points (nearly) up; a tip load of 1.5 x Euler's pi^2 EI / 4 L^2 buckles it.
    # Leaning by 0.5 deg, Newton from the straight link used to jump to a folded-over
    # equilibrium (dphi = -1.7 rad at 90.5 deg, +1.7 rad at 91 deg) and return it; now the
    # error names the fraction of the load at which the undeformed column buckles: Euler's
    # load over the axial component of the tip load, 1 / (1.5 cos(lean)), to the
    # discretisation error of 8 segments
    arm, beam = cantilever(8)
    payload = 1.5 * math.pi**2 * EI / (4 * L**2) / G
    theta = [math.pi / 2 + math.radians(lean_deg)]
    with pytest.raises(sf.ConvergenceError) as info:
        beam(theta, payload)
    numbers = BUCKLING.fullmatch(str(info.value))
    assert numbers is not None, str(info.value)
    assert float(numbers[1]) == payload and float(numbers[2]) == theta[0]
    expected = 1 / (1.5 * math.cos(math.radians(lean_deg)))
    assert float(numbers[3]) == pytest.approx(expected, rel=2e-3)


def test_the_same_load_hanging_down_is_solved():
    # in tension the column is stiffened, not buckled: leaning by gamma, the tip load is a
    # tension N = P cos(gamma) and a transverse F = P sin(gamma), whose linear tip slope on
    # the tensioned cantilever is (F / N) (1 - sech(kL)), k^2 = N / EI
    arm, beam = cantilever(8)
    payload = 1.5 * math.pi**2 * EI / (4 * L**2) / G
    gamma = math.radians(0.5)
    eps = beam([-math.pi / 2 + gamma], payload)
    kL = math.sqrt(payload * G * math.cos(gamma) / EI) * L
    assert -eps[0, 2] == pytest.approx(math.tan(gamma) * (1 - 1 / math.cosh(kL)), rel=2e-3)


def test_the_springs_at_zero_are_evaluated_once_with_the_same_bits():
    # the load stepping starts at the problem's read-only zero, whose springs tangent()
    # takes from springs_at_zero (made at the first call): the same bits as an evaluation
    for dofs in ("planar", "spatial"):
        _, beam = cantilever(8, dofs=dofs)
        problem = beam.segmented._plain_problem
        zeros = np.zeros(problem.x_v.size)
        force, stiffness = problem.springs(zeros)
        cached = problem.springs_at_zero()
        assert problem.springs_at_zero() is cached
        assert cached[0].tobytes() == force.tobytes()
        assert cached[1].tobytes() == stiffness.tobytes()
        assert not cached[0].flags.writeable and not cached[1].flags.writeable
        assert not problem.zero.flags.writeable and not problem.zero.any()
        at_zero = [a.copy() for a in problem.tangent(problem.zero, 1.0)]
        evaluated = problem.tangent(zeros, 1.0)
        assert all(a.tobytes() == b.tobytes() for a, b in zip(at_zero, evaluated))
