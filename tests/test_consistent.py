"""The consistent mass's products and the modes' eigenproblem, against references written here.

:meth:`ConsistentMass.correction` forms Σ_i J_iᵀ·G_i·J_i from the nodes' ``LOCAL`` Jacobians
and the element matrices assembled once per link, on the node velocities the joints move.
The reference here is the element-by-element sum of the module docstring: each node's
world-aligned Jacobian (Pinocchio's ``LOCAL_WORLD_ALIGNED``, on a Data of the test's own)
turned into its own axes by its placement, then J_eᵀ·M_e·J_e per segment. The frequencies
are checked against the same eigenproblem refined in 80-bit extended precision (inverse
iteration and the Rayleigh quotient, a Gaussian elimination written here), which no LAPACK
call takes part in.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from helpers import UR5_SECTIONS, assert_close, ur5_arm

import semiflex_pin as sf
from semiflex_pin.dynamics import SegmentedDynamics
from semiflex_pin.dynamics.consistent import consistent_inertia
from semiflex_pin.dynamics.modal import natural_modes
from semiflex_pin.paper.rig import ReferenceRig

RIG = ReferenceRig.from_json()
THETA = np.radians([20.0, 30.0])
UR5_THETA = np.array([0.3, -1.0, 1.2, -0.5, 0.4, 0.2])

EXTENDED = pytest.mark.skipif(np.finfo(np.longdouble).eps > 1e-18, reason="no 80-bit long double")

# the ur5's URDF inertia leaves its tubes no rotary inertia: taken from the section, said
pytestmark = pytest.mark.filterwarnings("ignore::semiflex_pin.DynamicsWarning")


def rig(timoshenko: bool = False, joints: bool = False) -> sf.BeamModel:
    arm = sf.load_reference_arm()
    beam = RIG.beam_model(arm, timoshenko=timoshenko)
    if joints:
        stiffness = dict(zip(arm.joint_names, (2e3, 1e3)))
        beam = sf.BeamModel(arm, beam.sections, beam.materials, joint_stiffness=stiffness)
    return beam


def ur5(timoshenko: bool = False, joints: bool = False) -> sf.BeamModel:
    arm = ur5_arm()
    return sf.BeamModel(
        arm,
        UR5_SECTIONS,
        sf.Material.aluminium(),
        timoshenko=timoshenko,
        joint_stiffness=5e4 if joints else None,
    )


CASES = {
    "rig": (lambda: rig(), THETA, 3.0, 8),
    "rig-timoshenko": (lambda: rig(timoshenko=True), THETA, 3.0, 8),
    "rig-compliant-joints": (lambda: rig(joints=True), np.radians([-40.0, 75.0]), 1.0, 6),
    "ur5": (lambda: ur5(), UR5_THETA, 1.0, 4),
    "ur5-timoshenko-compliant-joints": (lambda: ur5(True, True), UR5_THETA, 1.0, 4),
}


@pytest.fixture(scope="module", params=list(CASES))
def case(request):
    make, theta, payload, k = CASES[request.param]
    dyn = SegmentedDynamics(make(), k)
    eq = dyn.equilibrium(theta, payload)
    return request.param, dyn, eq


def element_sum(dyn: SegmentedDynamics, q: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """Σ_s J_eᵀ·M_e·J_e: each node's world-aligned Jacobian in its own axes, per segment."""
    model = dyn.model
    data = model.createData()
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    frames = dyn.consistent_mass.frames
    nodes = np.zeros((*frames.shape, 6, rows.size))
    for (i, n), f in np.ndenumerate(frames):
        J = pin.getFrameJacobian(model, data, int(f), pin.LOCAL_WORLD_ALIGNED)[:, rows]
        R = data.oMf[int(f)].rotation
        nodes[i, n] = np.vstack([R.T @ J[:3], R.T @ J[3:]])
    out = np.zeros((rows.size, rows.size))
    elements = dyn.consistent_mass.elements
    for i in range(elements.shape[0]):
        for s in range(elements.shape[1]):
            ends = np.vstack([nodes[i, s], nodes[i, s + 1]])
            out += ends.T @ elements[i, s] @ ends
    return out


def solve_extended(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """A·x = b by Gaussian elimination with partial pivoting, in A's and b's precision."""
    A, b = A.copy(), b.copy()
    n = b.size
    for k in range(n):
        p = k + int(np.argmax(np.abs(A[k:, k])))
        A[[k, p]], b[[k, p]] = A[[p, k]], b[[p, k]]
        f = A[k + 1 :, k] / A[k, k]
        A[k + 1 :, k:] -= np.outer(f, A[k, k:])
        b[k + 1 :] -= f * b[k]
    x = np.zeros_like(b)
    for k in range(n - 1, -1, -1):
        x[k] = (b[k] - A[k, k + 1 :] @ x[k + 1 :]) / A[k, k]
    return x


def refined(K: np.ndarray, M: np.ndarray, w2: np.ndarray, vectors: np.ndarray) -> np.ndarray:
    """The eigenvalues of K·φ = ω²·M·φ near ``w2``, in 80-bit extended precision."""
    Kl, Ml = K.astype(np.longdouble), M.astype(np.longdouble)
    out = []
    for sigma, x in zip(w2, vectors.T):
        x = x.astype(np.longdouble)
        for _ in range(3):  # inverse iteration at the shift: the vector to extended precision
            x = solve_extended(Kl - np.longdouble(sigma) * Ml, Ml @ x)
            x /= np.sqrt(x @ Ml @ x)
        out.append((x @ Kl @ x) / (x @ Ml @ x))
    return np.array(out)


def test_the_correction_is_the_sum_over_the_elements(case):
    name, dyn, eq = case
    mass = dyn.consistent_mass
    rows = dyn.coordinate_rows(dyn.compliant)
    expected = element_sum(dyn, eq.q, rows)
    found = consistent_inertia(dyn, eq.q, dyn.compliant) - dyn.inertia(eq.q, dyn.compliant)
    scale = float(np.abs(expected).max())
    assert_close(found, expected, atol=1e-13 * scale, what=name)
    # a planar arm's nodes move in their plane: three of six velocities, the others
    # exactly zero (not small) at the equilibrium, where the products leave them out
    if name.startswith("rig"):
        assert mass.rows.tolist() == [0, 1, 5]
        model = dyn.model
        data = model.createData()
        pin.computeJointJacobians(model, data, eq.q)
        for f in mass.ids:
            J = pin.getFrameJacobian(model, data, f, pin.LOCAL)
            assert not J[2:5].any()
    else:
        assert mass.rows.tolist() == [0, 1, 2, 3, 4, 5]
    c = mass.rows.size
    k = dyn.segmented.segments
    assert mass.matrix.shape == (mass.frames.shape[0], c * (k + 1), c * (k + 1))


@EXTENDED
def test_the_frequencies_are_the_eigenproblems_to_round_off(case):
    # the lowest modes to full precision: dsygvx on M·φ = μ·K·φ, μ = 1/ω² largest, finds
    # each μ to about ε·μ_max, ω²_c to ε·ω²_c/ω²_1 (measured: at most 0.4 of that).
    # Solved as K·φ = ω²·M·φ (before) they were off by about ε·ω²_max/ω²_c, the thin
    # sections' rotary inertia putting the highest mode far up: measured on ω²_1
    # -2.1e-9 (rig), -2.8e-10 (Timoshenko), -1.5e-8 (compliant joints), 8e-13 and
    # -7.3e-11 (ur5)
    name, dyn, eq = case
    joints = dyn.compliant
    modes = natural_modes(dyn, eq.theta, eq.payload, count=3)
    M = dyn.inertia(eq.q, joints) + element_sum(dyn, eq.q, dyn.coordinate_rows(joints))
    K = dyn.tangent(eq.q, joints)
    if joints.size:
        K[range(joints.size), range(joints.size)] += np.asarray(dyn.joint_stiffness)[joints]
    w2 = (2 * math.pi * modes.frequencies) ** 2
    expected = refined(K, M, w2, modes.vectors).astype(float)
    bound = 4 * np.finfo(float).eps * expected / expected[0]  # and ω² from f: 2 ulps
    assert (np.abs(w2 / expected - 1) <= bound).all(), (name, w2 / expected - 1, bound)


@EXTENDED
def test_the_extended_solve_is_extended():
    # the reference's own precision: a Hilbert matrix (cond 1e13 at n = 10) solved to 1e-6
    # in 80 bits, where float64 gets 1e-3
    n = 10
    i = np.arange(n, dtype=np.longdouble)
    H = 1 / (i[:, None] + i[None, :] + 1)
    x = np.ones(n, dtype=np.longdouble)
    found = solve_extended(H, H @ x)
    assert np.abs(found - 1).max() < 1e-5
