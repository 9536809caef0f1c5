"""Newton's method with load stepping for the static equilibrium of a segmented model.

The equilibrium ∇U(z) + g(θ, z) = 0 of :class:`~semiflex_pin.deflection.nonlinear.SegmentedBeams`
(springs U on the virtual joints z, g the generalised gravity), from z = 0: Newton with the
tangent ∇²U + ∂g/∂z (Pinocchio's analytic derivatives), the full load first, the load
increment halved where a step fails and doubled after a success.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pinocchio as pin
from scipy.linalg.lapack import dgesv as _dgesv
from scipy.linalg.lapack import dposv as _dposv

from ..exceptions import ConvergenceError

__all__ = ["MAX_ITERATIONS", "MIN_LOAD_STEP", "STEP_TOLERANCE", "newton", "solve_equilibrium"]

#: Newton stops when its step is at most this fraction of the largest coordinate: with
#: quadratic convergence the coordinates are then exact to rounding.
STEP_TOLERANCE = 1e-10

#: Newton iterations per load step before the step is declared failed.
MAX_ITERATIONS = 30

#: Smallest load increment (fraction of the full load) before giving up.
MIN_LOAD_STEP = 1.0 / 1024.0

#: The springs at flat coordinates z: (∂U/∂z, ∂²U/∂z²).
Springs = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]


def newton(
    model: pin.Model,
    data: pin.Data,
    q: np.ndarray,
    z: np.ndarray,
    z_q: np.ndarray,
    z_v: np.ndarray,
    springs: Springs,
    angles: np.ndarray,
) -> tuple[np.ndarray | None, int, str]:
    """Newton from ``z`` at the model's gravity: (z, iterations, "") or (None, its, why).

    Each step solves the tangent system by Cholesky (LAPACK ``dposv``), by LU where the
    tangent is not positive definite; a converged z whose tangent is not positive
    definite is an unstable equilibrium and counts as a failure.

    Args:
        model: The segmented model.
        data: Its data.
        q: Its configuration, with θ set; receives z (in place).
        z: Start, flat (nz,) [m, rad].
        z_q: Indices of z in ``q``.
        z_v: Indices of z in the velocity vector.
        springs: The springs' gradient and Hessian at z.
        angles: (nz,) mask of the rotational coordinates (beyond π: diverged).
    """
    if not z.size:  # no flexible link
        return z, 0, ""
    for it in range(1, MAX_ITERATIONS + 1):
        q[z_q] = z
        dg = pin.computeGeneralizedGravityDerivatives(model, data, q)
        force, stiffness = springs(z)
        residual = force + data.g[z_v]
        tangent = stiffness + dg.take(z_v, 0).take(z_v, 1)
        _, step, info = _dposv(tangent, residual)
        stable = info == 0
        if not stable:
            _, _, step, info = _dgesv(tangent, residual)
            if info != 0:
                return None, it, "the tangent stiffness is singular"
        z = z - step
        size = float(np.abs(step).max(initial=0.0))
        if not math.isfinite(size) or np.abs(z[angles]).max(initial=0.0) > math.pi:
            return None, it, "Newton's method diverged"
        if size <= STEP_TOLERANCE * float(np.abs(z).max(initial=0.0)):
            if not stable:
                return None, it, "the equilibrium found is unstable (buckling)"
            q[z_q] = z
            return z, it, ""
    return None, MAX_ITERATIONS, f"no convergence in {MAX_ITERATIONS} Newton iterations"


def solve_equilibrium(
    model: pin.Model,
    data: pin.Data,
    q: np.ndarray,
    z_q: np.ndarray,
    z_v: np.ndarray,
    springs: Springs,
    angles: np.ndarray,
    gravity: np.ndarray,
    where: str,
) -> tuple[np.ndarray, int, int]:
    """The equilibrium from z = 0 by :func:`newton` with load stepping (module docstring).

    Args:
        model: The segmented model.
        data: Its data.
        q: Its configuration, with θ set; holds the equilibrium afterwards.
        z_q: Indices of z in ``q``.
        z_v: Indices of z in the velocity vector.
        springs: The springs' gradient and Hessian at z.
        angles: (nz,) mask of the rotational coordinates.
        gravity: Gravity in the world frame, (3,) [m/s²]; the model's gravity is set to
            fractions of it and left at the full load.
        where: The load and configuration, for the error message.

    Returns:
        (z flat [m, rad], Newton iterations in all load steps, load steps taken).

    Raises:
        ConvergenceError: No stable equilibrium found above :data:`MIN_LOAD_STEP`.
    """
    z = np.zeros(len(z_q))
    reached, increment, iterations, steps = 0.0, 1.0, 0, 0
    while reached < 1.0:
        target = min(1.0, reached + increment)
        model.gravity = pin.Motion(np.concatenate([target * gravity, np.zeros(3)]))
        new, its, why = newton(model, data, q, z, z_q, z_v, springs, angles)
        iterations += its
        if new is not None:
            z, reached, steps = new, target, steps + 1
            increment = min(2.0 * increment, 1.0)  # grow again after a success
            continue
        increment /= 2.0
        if increment < MIN_LOAD_STEP:
            model.gravity = pin.Motion(np.concatenate([gravity, np.zeros(3)]))
            raise ConvergenceError(
                f"no stable static equilibrium found for {where}: {why} at "
                f"{target:.6g} of the full load (gravity and payload); the last "
                f"equilibrium found was at {reached:.6g}"
            )
    q[z_q] = z
    return z, iterations, steps
