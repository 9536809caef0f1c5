"""The outcome of the IK: :class:`IKResult`, its message and the error of a failed solve."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..core import LINEARIZATION_WARN_ANGLE, warn_linearization
from ..exceptions import (
    ConvergenceError,
    SingularityError,
    UnreachableTargetError,
)
from ..validation import outside_stacklevel
from .solver import SINGULAR_RATIO, Problem, Run, singular_ratio, surely_regular
from .targets import Geometry, Target, fmt, off_plane

if TYPE_CHECKING:
    from ..core import ArmModel

__all__ = ["Ending", "IKResult", "finish"]


@dataclass(frozen=True)
class IKResult:
    """The outcome of :func:`solve_ik`.

    Attributes:
        theta: Joint angles (n,) [rad], in ``arm.joint_names`` order.
        residual: Distance from the tip to the target position [m], in the model solved
            (rigid, linearised or exact, with ε from the deflection model at ``theta``);
            for a planar arm, the distance within the arm's plane of motion. When
            ``reached`` is False at a least-squares optimum, the position error that remains.
        rotation_residual: Angle between the tip and target orientations [rad] for pose
            targets (what remains at a least-squares optimum); None for position targets.
        out_of_plane: Planar arm: signed distance of the tip from the plane of motion
            through the target [m], which the joints of a planar arm cannot change (spatial
            deflection of a planar arm, e.g. from masses off the plane); None for poses.
        iterations: Newton/Levenberg–Marquardt steps taken (0: the analytic rigid IK);
            for compensated IK, one deflection-model evaluation per iteration, not counting
            the rigid start.
        converged: Whether the solver converged: both residuals within tolerance, or, for
            a target with more coordinates than the arm has joints (a pose for an arm of
            fewer than 6 joints), a least-squares optimum (see ``reached``).
        reached: Whether the tip is on the target: position error ≤ ``tol`` (for a planar
            arm also ``out_of_plane``) and rotation error ≤ ``rot_tol``. ``converged`` and
            not ``reached``: θ minimises |Δp|² + (w·Δφ)², w the orientation weight
            [m/rad], and ``residual``, ``rotation_residual`` say by how much it misses.
        message: What happened, in words (start, branch, singularity, failure reason).
        deflection: ε (m, k) [m, rad] at ``theta`` (zeros for rigid IK).
        joint_deflection: Δθ (n,) [rad, m for a prismatic joint] of the deflection
            model's compliant joints at ``theta``: the joints' link sides sit at
            ``theta + joint_deflection`` (zeros for rigid IK and rigid joints).
        model: ``"rigid"``, ``"linearized"`` or ``"exact"``: the kinematics solved.
        start_iterations: Steps of the rigid IK that gave the start (0 when analytic).
    """

    theta: np.ndarray
    residual: float
    rotation_residual: float | None
    iterations: int
    converged: bool
    reached: bool
    message: str
    deflection: np.ndarray
    model: str
    start_iterations: int = 0
    out_of_plane: float | None = None
    joint_deflection: np.ndarray | None = None


@dataclass(slots=True)
class Ending:
    """What :func:`finish` takes beside the run: the model, the words and the options."""

    #: ``"rigid"``, ``"linearized"`` or ``"exact"``.
    model_name: str
    #: How the run started (the rigid start's words), for the message.
    note: str
    raise_on_failure: bool
    #: Iterations of the rigid start(s) before the compensated run.
    start_iterations: int
    #: The position tolerance [m].
    tol: float


@dataclass(slots=True)
class _Facts:
    """What the message of a finished run says: the run and the figures drawn from it."""

    problem: Problem
    run: Run
    geo: Geometry
    tgt: Target
    note: str
    #: The tip's position in O0 [m].
    tip: np.ndarray
    #: The tip's distance from the target across a planar arm's plane [m]; None otherwise.
    off: float | None
    #: σmin/σmax of the run's Jacobian (1.0 where surely regular).
    ratio: float
    #: "position error … m[, rotation error … rad]".
    err: str
    #: "deflected " or "" (the rigid IK).
    deflected: str


def finish(
    arm: ArmModel, problem: Problem, run: Run, geo: Geometry, tgt: Target, ending: Ending
) -> IKResult:
    """The IKResult of a run, its message, and the exception for a failed one."""
    facts = _facts(problem, run, geo, tgt, ending)
    converged = run.converged
    optimum = converged and run.reason == "least-squares"
    reached = converged and not optimum and (facts.off is None or abs(facts.off) <= ending.tol)
    exc: type[Exception] | None = None
    if converged:
        tip_off, message = _across_plane(facts, ending.tol)
        if message:  # converged in the plane, out of reach across it
            converged, exc = False, UnreachableTargetError
        else:
            message = _converged_message(facts, optimum, tip_off, ending.tol)
    else:
        message, exc = _failure_message(arm, facts)
    eps, dtheta = problem.split(np.asarray(run.eps, dtype=float))
    result = IKResult(
        theta=run.theta.copy(),
        residual=run.pos,
        rotation_residual=run.rot,
        iterations=run.iterations,
        converged=converged,
        reached=reached,
        message=message,
        deflection=np.array(eps, dtype=float),
        model=ending.model_name,
        start_iterations=ending.start_iterations,
        out_of_plane=facts.off,
        joint_deflection=np.zeros(problem.n) if dtheta is None else dtheta.copy(),
    )
    if ending.model_name == "linearized":
        _warn_large(arm, result.deflection)
    if exc is not None and ending.raise_on_failure:
        if exc is UnreachableTargetError:
            raise UnreachableTargetError(message, closest=facts.tip)
        if exc is ConvergenceError:
            raise ConvergenceError(message, result=result)
        raise exc(message)
    return result


def _facts(problem: Problem, run: Run, geo: Geometry, tgt: Target, ending: Ending) -> _Facts:
    tip = problem.kin.base_inv.act(run.tip) if problem.lean else run.tip
    # σmin/σmax: needed for a converged run only where it may be below SINGULAR_RATIO
    ratio = 1.0 if run.converged and surely_regular(run.J) else singular_ratio(run.J)
    rot = run.rot
    err = f"position error {run.pos:.3g} m" + (
        "" if rot is None else f", rotation error {rot:.3g} rad"
    )
    deflected = "deflected " if ending.model_name != "rigid" else ""
    off = off_plane(geo, tgt, tip)
    return _Facts(problem, run, geo, tgt, ending.note, tip, off, ratio, err, deflected)


def _across_plane(facts: _Facts, tol: float) -> tuple[float, str]:
    """A converged planar arm's tip distance from the plane [m], and "" or why it is out of reach.

    The joints of a planar arm cannot move the tip across its plane: only the deflection
    can; a target farther off the plane than the tip gets is out of reach.
    """
    off = facts.off
    if off is None:
        return 0.0, ""
    geo, tgt = facts.geo, facts.tgt
    t_off = float(geo.normal.dot(tgt.position - geo.origin)) - geo.height
    tip_off = t_off + off
    if abs(t_off) <= abs(tip_off) + tol:
        return tip_off, ""
    return tip_off, (
        f"target {fmt(tgt.position)} m is out of reach: {t_off:.6g} m off the arm's "
        f"plane (normal {fmt(geo.normal)} in O0), which its joints cannot change; the "
        f"{facts.deflected}tip is {tip_off:.3g} m off the plane at the in-plane solution "
        f"theta = {fmt(facts.run.theta)} rad; the closest reachable point is {fmt(facts.tip)} m"
    )


def _converged_message(facts: _Facts, optimum: bool, tip_off: float, tol: float) -> str:
    run, problem, note, err, off = facts.run, facts.problem, facts.note, facts.err, facts.off
    if optimum:
        planar = facts.tgt.rotation is None
        cost = "|Δp|²" if planar else f"|Δp|² + (w·Δφ)², w = {problem.weight:.3g} m/rad"
        message = (
            f"least-squares optimum in {run.iterations} iterations {note}: the "
            f"{problem.n} joints cannot match the {problem.rows} coordinates of the target, "
            f"which is missed by {err} (θ minimises {cost})"
        )
    elif run.iterations == 0:
        message = f"{note}: {err}"
    else:
        message = f"converged in {run.iterations} iterations {note}: {err}"
    if facts.ratio < SINGULAR_RATIO:
        message += f"; singular configuration (σmin/σmax = {facts.ratio:.2g})"
    if off is not None and abs(off) > tol:
        message += (
            f"; the deflection moves the tip {tip_off:.3g} m off the plane of motion, "
            f"{off:.3g} m from the target across it, which the joints of a planar arm "
            "cannot compensate"
        )
    return message


def _failure_message(arm: ArmModel, facts: _Facts) -> tuple[str, type[Exception]]:
    """The message of a run that did not converge, and the exception it raises."""
    run, geo, err, deflected = facts.run, facts.geo, facts.err, facts.deflected
    target = fmt(facts.tgt.position)
    at_limit = [
        arm.joint_names[i]
        for i in range(len(run.theta))
        if run.theta[i] <= geo.lower[i] or run.theta[i] >= geo.upper[i]
    ]
    where = f"the closest point found is {fmt(facts.tip)} m"
    singular = facts.ratio < SINGULAR_RATIO
    if run.reason == "stalled" and at_limit:
        return (
            f"target {target} m is out of reach of the {deflected}arm within the "
            f"joint limits: stopped at the limit of {', '.join(at_limit)} with {err}; {where}"
        ), UnreachableTargetError
    if singular and facts.tgt.rotation is None:
        return (
            f"target {target} m is out of reach of the {deflected}arm: stopped "
            f"at a singular configuration theta = {fmt(run.theta)} rad with {err}; {where}"
        ), UnreachableTargetError
    if singular:
        return (
            f"stopped at a singular configuration theta = {fmt(run.theta)} rad "
            f"(σmin/σmax = {facts.ratio:.2g}) with {err}; {where}"
        ), SingularityError
    if run.reason == "stalled":
        return (
            f"no solution found for target {target} m ({facts.note}): the solver "
            f"stalled at a local minimum with {err}, the target is probably out of reach "
            f"of the {deflected}arm; {where}"
        ), UnreachableTargetError
    within = f"{run.limit} iterations"
    if run.iterations > run.limit:  # several runs (restarts), each up to the limit
        within += f" per run ({run.iterations} in all)"
    message = f"no convergence within {within} ({facts.note}): {err} above the tolerance; {where}"
    return message, ConvergenceError


def _warn_large(arm: ArmModel, deflection: np.ndarray) -> None:
    """Warn where a linearised solution's deflection angle exceeds the eq (19) limit."""
    cols = list(arm.layout.rotation_columns)
    if cols and deflection.size:
        worst = float(np.abs(deflection[:, cols]).max())
        if worst > LINEARIZATION_WARN_ANGLE:
            warn_linearization(worst, outside_stacklevel(), at_solution=True)
