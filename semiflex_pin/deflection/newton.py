"""Newton's method with load stepping for the static equilibrium of a segmented model.

The equilibrium ∇U(x) + τ(θ, x) = 0 of :class:`~semiflex_pin.deflection.nonlinear.SegmentedBeams`
(springs U on the unknowns x: the virtual joints z of the segments, and the deflections Δθ
of compliant joints; τ the generalised static torque of gravity and the external wrenches),
from x = 0: Newton with the tangent ∇²U + ∂τ/∂x (Pinocchio's analytic derivatives), the full
load first, the load increment halved where a step fails and doubled after a success. A
load beyond the buckling load of the undeformed arm is refused (:func:`critical_load`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
import scipy.linalg
from scipy.linalg.lapack import dgesv as _dgesv
from scipy.linalg.lapack import dposv as _dposv
from scipy.linalg.lapack import dpotrf as _dpotrf

from ..core.engine import Engine
from ..exceptions import ConvergenceError

__all__ = [
    "BUCKLED",
    "LOOSE_TOLERANCE",
    "LastSolve",
    "MAX_ITERATIONS",
    "MIN_LOAD_STEP",
    "STEP_TOLERANCE",
    "StaticProblem",
    "critical_load",
    "last_tangent",
    "newton",
    "solve_equilibrium",
]

#: Newton stops when its step is at most this fraction of the largest coordinate: with
#: quadratic convergence the coordinates are then exact to rounding.
STEP_TOLERANCE = 1e-10

#: The stopping rule of a warm start for an intermediate iterate (an IK's): a step of at
#: most this fraction; Newton's quadratic convergence leaves an error of the order of its
#: square (about 1e-10 relative at most, 1e-14 on the ur5), and the iterate the IK ends
#: at is solved again to :data:`STEP_TOLERANCE` (one more iteration from there).
LOOSE_TOLERANCE = 1e-5

#: Newton iterations per load step before the step is declared failed.
MAX_ITERATIONS = 30

#: Smallest load increment (fraction of the full load) before giving up.
MIN_LOAD_STEP = 1.0 / 1024.0

_ZERO3 = np.zeros(3)
_ZERO3.flags.writeable = False
_MAX = np.maximum.reduce

#: What :func:`newton` gives as its reason when the tangent at its start is not stable.
BUCKLED = "the tangent stiffness at the start is not positive definite"

#: The springs at flat unknowns x: (∂U/∂x, ∂²U/∂x²).
Springs = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]

#: The static torque and its derivative at q under a load factor (gravity as set on the
#: model): (τ (nv,), ∂τ/∂q (nv, nv)).
Forces = Callable[[np.ndarray, float], tuple[np.ndarray, np.ndarray]]


@dataclass(slots=True)
class LastSolve:
    """What the last :func:`newton` on a :class:`StaticProblem` leaves behind.

    Attributes:
        factor: The Cholesky factor of the tangent of its last iteration, or None (not
            converged, or not factored by Cholesky).
        dg: ∂τ/∂q (nv, nv) of the problem's last :meth:`StaticProblem.tangent`.
        exact: Whether its last step met :data:`STEP_TOLERANCE`.
    """

    factor: np.ndarray | None = None
    dg: np.ndarray | None = None
    exact: bool = True


@dataclass(frozen=True)
class StaticProblem:
    """One static equilibrium to solve.

    Attributes:
        engine: The rigid-body engine of the segmented model (its gravity is set here).
        q: Its configuration, with θ set; receives x (in place).
        x_v: Indices of the unknowns in the velocity vector.
        springs: The springs' gradient and Hessian at x.
        angles: (nx,) mask of the rotational unknowns (beyond π: diverged).
        x_q: Indices of the unknowns in ``q`` (``q[x_q] = x``), or None when ``place``
            writes them.
        place: Writes x into ``q`` (compliant joints: θ + Δθ), or None (``x_q``).
        forces: The static torque with external wrenches (:data:`Forces`); None: gravity
            alone (:meth:`~semiflex_pin.core.engine.Engine.gravity_derivatives`).
        symmetric: The tangent is symmetric (conservative loads): Cholesky tells its
            stability; else the LU step, and the real eigenvalues (:func:`stable`).
        groups: (name, indices in x) of each part of the unknowns (a link's segments, a
            joint), named by the buckling error.
        coupling: (nv, nx) velocity of the model per unit rate of each unknown, where an
            unknown moves more than its own joint (a compliant joint that a mimic joint
            follows): the residual is ∇U + Cᵀ·τ and the tangent ∇²U + Cᵀ·(∂τ/∂q)·C. None:
            each unknown moves its own joint (``x_v``).
    """

    engine: Engine
    q: np.ndarray
    x_v: np.ndarray
    springs: Springs
    angles: np.ndarray
    x_q: np.ndarray | None = None
    place: Callable[[np.ndarray, np.ndarray], None] | None = None
    forces: Forces | None = None
    symmetric: bool = True
    groups: Sequence[tuple[str, np.ndarray]] = ()
    coupling: np.ndarray | None = None
    #: (nx, nx) flat indices of the unknowns' block in a (nv, nv) C-ordered matrix.
    _block: np.ndarray = field(init=False, repr=False, compare=False)
    #: What the last solve leaves for a first-order predictor (:func:`last_tangent`).
    last: LastSolve = field(default_factory=LastSolve, init=False, repr=False, compare=False)

    #: x = 0 (read-only): the start of the load stepping, whose springs :meth:`tangent`
    #: evaluates once (:meth:`springs_at_zero`).
    zero: np.ndarray = field(init=False, repr=False, compare=False)
    _at_zero: list[tuple[np.ndarray, np.ndarray]] = field(
        default_factory=list, init=False, repr=False, compare=False
    )

    def __post_init__(self) -> None:
        """The flat indices of the unknowns' rows and columns, for :meth:`tangent`."""
        nv = self.engine.model.nv
        object.__setattr__(self, "_block", self.x_v[:, None] * nv + self.x_v[None, :])
        zero = np.zeros(self.x_v.size)
        zero.flags.writeable = False
        object.__setattr__(self, "zero", zero)

    def springs_at_zero(self) -> tuple[np.ndarray, np.ndarray]:
        """:attr:`springs` at x = 0 (read-only), evaluated at the first call only.

        The springs do not change (a function of x alone): the same bits as a new call.
        """
        if not self._at_zero:
            force, stiffness = self.springs(self.zero)
            force, stiffness = np.array(force), np.array(stiffness)
            force.flags.writeable = stiffness.flags.writeable = False
            self._at_zero.append((force, stiffness))
        return self._at_zero[0]

    def write(self, x: np.ndarray) -> None:
        """Put the unknowns x into :attr:`q`."""
        if self.place is None:
            self.q[self.x_q] = x
        else:
            self.place(self.q, x)

    def tangent(self, x: np.ndarray, factor: float) -> tuple[np.ndarray, np.ndarray]:
        """Residual ∇U + τ (nx,) and tangent ∇²U + ∂τ/∂x (nx, nx) at x (load as set)."""
        if self.place is None:  # :meth:`write`, without its call
            self.q[self.x_q] = x
        else:
            self.place(self.q, x)
        if self.forces is None:
            tau, dg = self.engine.gravity_derivatives(self.q)
        else:
            tau, dg = self.forces(self.q, factor)
        self.last.dg = dg  # kept for last_tangent (a fresh array each call)
        force, stiffness = self.springs_at_zero() if x is self.zero else self.springs(x)
        C = self.coupling
        if C is not None:
            return force + C.T @ tau, stiffness + C.T @ dg @ C
        # τ's and ∂τ/∂q's entries of the unknowns, one gather each, the springs added in
        # place (a + b is b + a to the bit)
        residual = tau.take(self.x_v)
        residual += force
        tangent = dg.take(self._block)
        tangent += stiffness
        return residual, tangent


def stable(tangent: np.ndarray, symmetric: bool) -> bool:
    """Whether an equilibrium with this tangent stiffness is statically stable.

    Symmetric: positive definite. Otherwise (follower loads, dead torques): positive
    definite symmetric part (sufficient), or else no real eigenvalue <= 0 (no divergence).
    """
    _, info = _dpotrf(tangent if symmetric else 0.5 * (tangent + tangent.T), lower=0)
    if info == 0:
        return True
    if symmetric:
        return False
    values = np.linalg.eigvals(tangent)
    real = values[np.abs(values.imag) <= 1e-9 * np.abs(values).max()].real
    return bool(real.size == 0 or real.min() > 0)


def newton(
    problem: StaticProblem,
    z: np.ndarray,
    factor: float = 1.0,
    check_start: bool = False,
    tolerance: float = STEP_TOLERANCE,
) -> tuple[np.ndarray | None, int, str]:
    """Newton from ``z`` at the model's gravity: (z, iterations, "") or (None, its, why).

    Each step solves the tangent system by Cholesky (LAPACK ``dposv``), by LU where the
    tangent is not positive definite or not symmetric; a converged z whose tangent is not
    stable (:func:`stable`) is an unstable equilibrium and counts as a failure.

    Args:
        problem: The equilibrium to solve.
        z: Start, flat (nx,) [m, rad].
        factor: Load factor of the external wrenches (gravity is scaled on the model).
        check_start: Give up at once, with the reason :data:`BUCKLED`, when the tangent
            at the start is not stable.
        tolerance: The stopping rule's fraction (:data:`STEP_TOLERANCE`; a looser one for
            the intermediate iterates of an IK, :data:`LOOSE_TOLERANCE`). Whether the last
            step met :data:`STEP_TOLERANCE` itself is kept in ``problem.last.exact``.
    """
    last = problem.last
    last.factor, last.exact = None, True
    if not z.size:  # no flexible link
        return z, 0, ""
    symmetric = problem.symmetric
    angles = problem.angles
    tangent_at = problem.tangent
    for it in range(1, MAX_ITERATIONS + 1):
        residual, tangent = tangent_at(z, factor)
        if symmetric:
            factored, step, info = _dposv(tangent, residual)
            positive = info == 0
            if not positive:
                _, _, step, info = _dgesv(tangent, residual)
                if info != 0:
                    return None, it, "the tangent stiffness is singular"
        else:
            _, _, step, info = _dgesv(tangent, residual)
            if info != 0:
                return None, it, "the tangent stiffness is singular"
        if check_start and it == 1 and not (positive if symmetric else stable(tangent, False)):
            return None, it, BUCKLED
        z = z - step
        size = float(_MAX(np.abs(step)))  # ndarray.max without its Python frames
        largest = float(_MAX(np.abs(z)))  # the angles' test only when some |z| > π
        if not math.isfinite(size) or (
            largest > math.pi and np.abs(z[angles]).max(initial=0.0) > math.pi
        ):
            return None, it, "Newton's method diverged"
        if size <= tolerance * largest:
            if not (positive if symmetric else stable(tangent, False)):
                return None, it, "the equilibrium found is unstable (buckling)"
            problem.write(z)
            if symmetric:  # positive: its Cholesky factor, for last_tangent
                last.factor = factored
            last.exact = size <= STEP_TOLERANCE * largest
            return z, it, ""
    return None, MAX_ITERATIONS, f"no convergence in {MAX_ITERATIONS} Newton iterations"


def last_tangent(problem: StaticProblem) -> tuple[np.ndarray, np.ndarray] | None:
    """The tangent that the last converged :func:`newton` on ``problem`` factored.

    For a first-order predictor of a nearby equilibrium (the implicit-function theorem:
    dx = −(∂F/∂x)⁻¹·(∂F/∂p)·dp): the upper Cholesky factor U (nx, nx) of the tangent
    ∂F/∂x of its last iteration (at the x before the last, converged step; UᵀU = ∂F/∂x),
    and ∂τ/∂q (nv, nv) there (every column, the parameters' included: ∂F/∂p is its rows
    of the unknowns). None where the last solve did not converge or its tangent was not
    factored by Cholesky (not symmetric, or not positive definite).

    Read it right after the solve: the next :meth:`StaticProblem.tangent` replaces it.
    """
    factored, dg = problem.last.factor, problem.last.dg
    if factored is None or dg is None:
        return None
    return factored, dg


def critical_load(problem: StaticProblem, gravity: np.ndarray) -> tuple[float, str]:
    """The load factor at which the undeformed arm buckles, and the part that buckles.

    At x = 0 the tangent is K + λ·G, K the springs' and G the geometric stiffness of the
    full load (gravity and wrenches, linear in their factor λ); the smallest λ > 0 with
    det(K + λ·G) = 0 is the linear buckling load of the undeformed arm. The part named is
    the group of :attr:`StaticProblem.groups` with the largest share of the buckling
    mode's strain energy.

    Args:
        problem: The equilibrium problem.
        gravity: The full gravity (3,) [m/s²]; the model's gravity is left at it.

    Returns:
        (λ, name of the part); (inf, "") when the undeformed arm does not buckle.
    """
    model = problem.engine.model
    model.gravity = pin.Motion(np.concatenate([gravity, np.zeros(3)]))
    x0 = np.zeros(problem.x_v.size)
    _, tangent = problem.tangent(x0, 1.0)
    K = problem.springs(x0)[1]
    G = tangent - K
    if problem.symmetric:
        mu, modes = scipy.linalg.eigh(-0.5 * (G + G.T), K)
    else:
        mu, modes = scipy.linalg.eig(-G, K)
        real = np.abs(mu.imag) <= 1e-9 * np.abs(mu).max()
        mu, modes = mu[real].real, modes[:, real].real
    if not mu.size or mu.max() <= 0:
        return math.inf, ""
    top = int(np.argmax(mu))
    mode = modes[:, top]
    shares = [float(mode[idx] @ K[np.ix_(idx, idx)] @ mode[idx]) for _, idx in problem.groups]
    name = problem.groups[int(np.argmax(shares))][0] if shares else ""
    return 1.0 / float(mu[top]), name


def solve_equilibrium(
    problem: StaticProblem,
    gravity: np.ndarray,
    where: str | Callable[[], str],
    what: str = "gravity and payload",
    start: np.ndarray | None = None,
    full: pin.Motion | None = None,
    tolerance: float = STEP_TOLERANCE,
) -> tuple[np.ndarray, int, int]:
    """The equilibrium from x = 0 by :func:`newton` with load stepping (module docstring).

    With a ``start`` (a warm start: the equilibrium of a nearby configuration), Newton
    first runs from it under the full load; where it fails, the load stepping from x = 0
    follows as without one (its iterations count too). Both stop at the same tolerance,
    so a warm start gives the cold solve's x to the rounding of the last Newton step.

    Args:
        problem: The equilibrium problem.
        gravity: Gravity in the world frame, (3,) [m/s²]; the model's gravity is set to
            fractions of it and left at the full load.
        where: The load and configuration, for the error message (or a function that
            makes it, called only for an error).
        what: What the load is made of, for the error message.
        start: A start x (nx,) [m, rad] for Newton under the full load, or None.
        full: ``gravity`` as the Motion the model takes (a caller's, made once per
            gravity), or None: made here.
        tolerance: The stopping rule of the run from ``start`` and of the full load's
            from x = 0 (:func:`newton`); the load steps below it, and the full load after
            them, stop at :data:`STEP_TOLERANCE`.

    Returns:
        (x flat [m, rad], Newton iterations in all load steps, load steps taken).

    Raises:
        ConvergenceError: The undeformed arm buckles under the full load (an equilibrium
            past buckling, folded over, is not taken; the message names the part that
            buckles and the critical fraction of the load), or no stable equilibrium found
            above :data:`MIN_LOAD_STEP`.
    """
    model = problem.engine.model
    if full is None:
        full = pin.Motion(gravity, _ZERO3)
    iterations = 0
    if start is not None:
        model.gravity = full
        new, iterations, _ = newton(problem, start, 1.0, tolerance=tolerance)
        if new is not None:
            return new, iterations, 1
    z = problem.zero  # its springs evaluated once (StaticProblem.springs_at_zero)
    reached, increment, steps = 0.0, 1.0, 0
    while reached < 1.0:
        target = min(1.0, reached + increment)
        model.gravity = full if target == 1.0 else pin.Motion(target * gravity, _ZERO3)
        first = steps == 0 and target == 1.0  # the full load from x = 0
        new, its, why = newton(
            problem, z, target, check_start=first, tolerance=tolerance if first else STEP_TOLERANCE
        )
        iterations += its
        if new is not None:
            z, reached, steps = new, target, steps + 1
            increment = min(2.0 * increment, 1.0)  # grow again after a success
            continue
        if why == BUCKLED:
            factor, part = critical_load(problem, gravity)
            raise ConvergenceError(
                f"no stable static equilibrium found for {_text(where)}: the load buckles the "
                f"undeformed arm (its tangent stiffness loses positive definiteness at "
                f"{factor:.6g} of the full load ({what}), in a mode mostly of {part}); an "
                "equilibrium past buckling, folded over, is not taken"
            )
        increment /= 2.0
        if increment < MIN_LOAD_STEP:
            model.gravity = full
            raise ConvergenceError(
                f"no stable static equilibrium found for {_text(where)}: {why} at "
                f"{target:.6g} of the full load ({what}); the last "
                f"equilibrium found was at {reached:.6g}"
            )
    return z, iterations, steps  # the last newton() wrote z into the problem's q


def _text(where: str | Callable[[], str]) -> str:
    """The text of a ``where`` of :func:`solve_equilibrium`."""
    return where if isinstance(where, str) else where()
