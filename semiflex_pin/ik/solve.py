"""Inverse kinematics, rigid and deflection-compensating: θ that puts the bent tip on target."""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ..core import Payload, Wrench, as_payload, bind_wrenches
from ..deflection.validity import deferred_check
from ..exceptions import (
    BeamRangeWarning,
    ParameterError,
    SemiflexError,
    UnreachableTargetError,
)
from ..kinematics.jacobians import jacobian_data
from ..validation import as_array, outside_stacklevel, positive
from .result import Ending, IKResult, finish
from .solver import Problem, Run, Solver
from .targets import (
    RESTARTS,
    Geometry,
    Target,
    fmt,
    geometry,
    off_plane,
    parse_target,
    restarts,
    two_r_ik,
)

if TYPE_CHECKING:
    from ..core import ArmModel, DeflectionProvider

__all__ = ["solve_ik", "tip_error"]

#: The basis of the residual of a position target of a non-planar arm: all of p − target.
_EYE3 = np.eye(3)
_EYE3.flags.writeable = False


def _checked_payload(payload: object) -> float | Payload:
    """A payload argument checked: a mass as a float, a body as its Payload (a point one: its mass).

    Raises:
        ShapeError: Neither a single number nor a Payload.
        NonFiniteError: A NaN or inf.
        ParameterError: A negative mass.
    """
    body = as_payload(payload)
    return body.mass if body.is_point else body


def solve_ik(
    arm: ArmModel,
    target: ArrayLike | pin.SE3,
    payload: float | Payload = 0.0,
    compensate: bool = True,
    linearized: bool = False,
    theta0: ArrayLike | None = None,
    tol: float = 1e-10,
    rot_tol: float | None = None,
    max_iterations: int = 50,
    raise_on_failure: bool = True,
    orientation_weight: float | None = None,
    loads: Sequence[Wrench] = (),
) -> IKResult:
    """Joint angles that put the (deflected) tip on a target.

    With ``compensate=False`` this is rigid IK (deflection ignored). With ``compensate=True``
    it solves f(θ + Δθ(θ), E(F, θ)) = target (paper eq 26): the tip deflected by ε from
    ``arm.deflection_model`` at that θ, payload and ``loads`` reaches the target, in the
    exact (``linearized=False``) or first-order (eq 19) kinematics; a model with compliant
    joints (``joint_stiffness``) also moves each joint's link side to θ + Δθ (the motors
    hold θ, the returned angles).

    Method: Levenberg–Marquardt on the total Jacobian ∂r/∂θ·(I + dΔθ/dθ) + ∂r/∂ε·dε/dθ
    (Pinocchio frame Jacobians; dε/dθ and dΔθ/dθ zero while each step shrinks |r| 100-fold
    or more, then secant-updated from the one deflection-model evaluation per iteration),
    joint limits respected by clipping, steps limited to 0.5 rad. Start: the rigid IK,
    analytic for a planar 2R arm (branch closest to ``theta0``, else to θ = 0; the other
    branch when the compensation from it does not reach the target), otherwise numerical
    from ``theta0`` (default θ = 0) with up to 12 seeded random restarts, to within
    1e-6 × the arm's reach (the compensation's first step does the rest).

    When no rigid run reaches the target, the compensation starts from the closest one
    (the deflection may take the tip where the rigid arm does not get); a compensated run
    that ends off target gets a second run from across a fold of the tip map (the residual
    along the Jacobian's weakest direction fitted by a parabola). When it still ends off
    target, the compensation starts again from the next distinct rigid solution (a start
    next to the joint limits may run into them).

    Least squares: when the target has more coordinates than the arm has joints (a pose,
    6, for an arm of fewer than 6 joints; a position, 3, for a non-planar arm of 2), θ
    minimises |p − p_target|² + (w·|log3(R_targetᵀR)|)² over the joint limits, w =
    ``orientation_weight`` [m/rad], with dε/dθ from ``arm.deflection_model.jacobian``
    (exact gradient). A target the (deflected) arm reaches is reached (``reached=True``);
    otherwise the optimum is returned with ``converged=True``, ``reached=False`` and the
    remaining errors in ``residual``, ``rotation_residual`` and ``message``. The compensation
    starts from each distinct rigid optimum (from ``theta0``, then the restarts) whose miss
    the deflection there accounts for (|r| ≤ 2·|r(ε) − r(0)| + ``tol``) until one reaches
    the target, else from the best rigid optimum; ``iterations`` counts every
    compensated run.

    Args:
        arm: The flexible arm.
        target: Planar arm: tip position (x, y) or (x, y, z) in O0 [m]. Other arms: a
            position (x, y, z) in O0 [m], or a pose, ``pin.SE3`` or (4, 4) homogeneous
            matrix in O0.
        payload: Mass hanging at the tip frame [kg], or a :class:`~semiflex_pin.Payload`
            body (compensated IK only).
        compensate: Compensate the deflection (needs ``arm.deflection_model``).
        linearized: Use the first-order deflection blocks (eq 19); the orientation of a
            pose target is then compared with the orthogonal polar factor of the 3×3 block.
        theta0: Initial guess / preferred branch, shape (n,) [rad].
        tol: Tolerance on the tip position error [m].
        rot_tol: Tolerance on the orientation error [rad] (pose targets); None: ``tol``.
        max_iterations: Most iterations per run (deflection-model evaluations when
            compensating).
        raise_on_failure: Raise when not converged (default); False returns the result
            with ``converged=False`` and the reason in ``message``.
        orientation_weight: w [m/rad] of a pose target's orientation error in |r|²: a
            rotation error of 1 rad weighs as much as w metres of position error. None:
            the arm's reach (the sum of its rigid segment lengths from joint 1 to the tip,
            or 1 m/rad if that is 0). Only a pose that the arm cannot match exactly depends
            on it.
        loads: External wrenches (:class:`~semiflex_pin.Wrench`, compensated IK only: the
            rigid IK ignores them, but their frames are checked).

    Returns:
        The solution (see :class:`IKResult`; ``deflection`` and ``joint_deflection`` at
        the solution).

    Raises:
        InvalidOptionError: A pose target for a planar arm; no deflection model attached
            while compensating.
        ShapeError: A target, ``theta0`` or payload of the wrong shape.
        NonFiniteError: A NaN or inf in the inputs or in the deflection model's output.
        ParameterError: A non-rigid pose target, a negative payload, a bad tolerance,
            ``loads`` not a sequence of Wrench.
        UnknownNameError: A wrench at a frame the arm does not have.
        UnreachableTargetError: The target is out of reach (the message and ``closest``
            give the closest reachable point found); for a planar arm also a target
            farther off its plane than the deflected tip at the in-plane solution.
        SingularityError: The solver stopped at a singular configuration off the target.
        ConvergenceError: No convergence within ``max_iterations`` (``result``: the
            IKResult reached).

    Warns:
        BeamRangeWarning: Once, where the deflection model warns at the solution (the
            iterates' warnings are collected, not repeated).
        LinearizationWarning: A deflection angle above 0.1 rad at the solution of the
            linearised compensation.
    """
    # the arm's Jacobian data held for the whole solve (its loops read Pinocchio's data
    # after each call); the iterates' range warnings recorded, not emitted (this thread's)
    with jacobian_data(arm).lock, deferred_check() as deferred:
        failure: SemiflexError | None = None
        result: IKResult | None = None
        try:
            result = _solve_ik(
                arm,
                target,
                payload,
                compensate,
                linearized,
                theta0,
                tol,
                rot_tol,
                max_iterations,
                raise_on_failure,
                orientation_weight,
                loads,
            )
        except SemiflexError as err:
            failure = err
            result = getattr(err, "result", None)
    if deferred.flagged:
        _warn_once(deferred.flagged, arm, result, payload, loads)
    if failure is not None:
        raise failure
    assert result is not None
    return result


def _warn_once(
    flagged: list[str],
    arm: ArmModel,
    result: IKResult | None,
    payload: object,
    loads: Sequence[Wrench],
) -> None:
    """The deflection model's range warning of a solve, once.

    The model's own at the solution (one more evaluation there, measured), or the last
    iterate's (not measured) when there is no solution.
    """
    model = arm.deflection_model
    if result is not None and model is not None:
        # warns where the solution is beyond range
        arm.deflection(result.theta, _checked_payload(payload), loads)
        return
    warnings.warn(flagged[-1], BeamRangeWarning, stacklevel=outside_stacklevel())


@dataclass(slots=True)
class _Settings:
    """The checked options of one solve, and what they decide."""

    tol: float  # [m]
    rot_tol: float  # [rad]
    max_iterations: int
    #: The orientation weight w [m/rad].
    weight: float
    #: The checked start, or None.
    th0: np.ndarray | None
    raise_on_failure: bool
    compensate: bool
    linearized: bool
    #: ``"rigid"``, ``"linearized"`` or ``"exact"``.
    model_name: str
    payload: float | Payload
    loads: Sequence[Wrench]
    #: The deflection model (None: the rigid IK).
    model: DeflectionProvider | None
    #: The model has compliant joints.
    joints: bool
    #: The residual's basis of a position target of a non-planar arm (None: the problem's).
    basis: np.ndarray | None
    #: More target coordinates than joints: minimise |r|².
    least_squares: bool

    def ending(self, note: str, start_iterations: int = 0) -> Ending:
        """What :func:`finish` takes beside the run."""
        return Ending(self.model_name, note, self.raise_on_failure, start_iterations, self.tol)


def _solve_ik(
    arm: ArmModel,
    target: ArrayLike | pin.SE3,
    payload: float | Payload,
    compensate: bool,
    linearized: bool,
    theta0: ArrayLike | None,
    tol: float,
    rot_tol: float | None,
    max_iterations: int,
    raise_on_failure: bool,
    orientation_weight: float | None,
    loads: Sequence[Wrench],
) -> IKResult:
    """:func:`solve_ik` without the collection of warnings."""
    geo = geometry(arm)
    tgt = parse_target(arm, geo, target)
    if not (type(loads) is tuple and not loads):  # checked once (none: nothing to check)
        loads = tuple(w.wrench for w in bind_wrenches(arm, loads))
    tol = positive(tol, "tol", "m")
    rot_tol = tol if rot_tol is None else positive(rot_tol, "rot_tol", "rad")
    if isinstance(max_iterations, bool) or not isinstance(max_iterations, (int, np.integer)):
        raise ParameterError(f"max_iterations must be an integer >= 1, got {max_iterations!r}")
    if max_iterations < 1:
        raise ParameterError(f"max_iterations must be an integer >= 1, got {max_iterations!r}")
    if orientation_weight is None:
        weight = geo.reach if geo.reach > 0.0 else 1.0
    else:
        weight = positive(orientation_weight, "orientation_weight", "m/rad")
    th0 = None if theta0 is None else arm.check_theta(theta0)
    model_name = "rigid" if not compensate else ("linearized" if linearized else "exact")
    dm = None
    joints = False
    if compensate:
        if arm.deflection_model is None:
            arm.deflection(np.zeros(len(arm.joint_names)), payload)  # raises: no model
        if type(payload) is not float or not 0.0 <= payload < math.inf:
            payload = _checked_payload(payload)
        dm = arm.deflection_model
        joints = getattr(dm, "joint_stiffness", None) is not None
    # a position target of a non-planar arm: all of p − target (the identity basis)
    basis = _EYE3 if tgt.rotation is None and not geo.planar else None
    rows = 6 if tgt.rotation is not None else (3 if basis is not None else 2)
    how = _Settings(
        tol,
        rot_tol,
        max_iterations,
        weight,
        th0,
        raise_on_failure,
        compensate,
        linearized,
        model_name,
        payload,
        loads,
        dm,
        joints,
        basis,
        rows > len(arm.joint_names),
    )
    if not compensate:
        return _rigid_ik(arm, geo, tgt, how)
    if geo.two_r is not None:
        return _compensated_2r(arm, geo, tgt, how)
    return _compensated(arm, geo, tgt, how)


#: The compensated IK's rigid start stops within this many times the arm's reach [m]
#: (and radians for a pose's orientation), or the solve's tolerance if looser: it only
#: seeds the compensation, whose first iterations take the rest of the rigid correction
#: with the deflection's (the quadratic tail of the rigid iterations is not paid for).
SEED_TOLERANCE = 1e-6


def _rigid_solver(
    arm: ArmModel, geo: Geometry, tgt: Target, how: _Settings, seed: bool = False
) -> Solver:
    """The rigid IK's solver; ``seed``: the compensated IK's start (:data:`SEED_TOLERANCE`)."""
    problem = Problem(arm, geo, tgt, linearized=False, basis=how.basis, weight=how.weight)
    iterations = max(how.max_iterations, 100)
    tol, rot_tol = how.tol, how.rot_tol
    if seed:
        tol, rot_tol = max(tol, SEED_TOLERANCE * max(geo.reach, 1.0)), max(rot_tol, SEED_TOLERANCE)
    return Solver(arm, geo, problem, tol, rot_tol, iterations, least_squares=how.least_squares)


def _compensating_solver(
    arm: ArmModel, geo: Geometry, tgt: Target, how: _Settings, rigid: Solver | None
) -> Solver:
    """The compensated IK's solver (the rigid start's problem when the kinematics are the same)."""
    if rigid is not None and not how.linearized and not how.joints:
        problem = rigid.problem
    else:
        problem = Problem(
            arm,
            geo,
            tgt,
            linearized=how.linearized,
            basis=how.basis,
            weight=how.weight,
            joints=how.joints,
        )
    return Solver(
        arm,
        geo,
        problem,
        how.tol,
        how.rot_tol,
        how.max_iterations,
        deflection=how.model,
        payload=how.payload,
        least_squares=how.least_squares,
        loads=how.loads,
    )


def _rigid_ik(arm: ArmModel, geo: Geometry, tgt: Target, how: _Settings) -> IKResult:
    """The rigid IK: analytic for a planar 2R arm, else numeric with restarts."""
    rigid = _rigid_solver(arm, geo, tgt, how)
    if geo.two_r is not None:
        theta, note = two_r_ik(arm, geo, tgt, how.th0)
        run = rigid.run(theta)
    else:
        _check_reach(arm, geo, tgt, how.th0, False)
        run, note = _numeric_rigid(rigid, geo, how.th0, len(arm.joint_names))
        if run.converged:
            note = f"({note})"
    return finish(arm, rigid.problem, run, geo, tgt, how.ending(note))


def _compensated_2r(arm: ArmModel, geo: Geometry, tgt: Target, how: _Settings) -> IKResult:
    """The compensated IK of a planar 2R arm: from the analytic rigid solution, either branch."""
    start, suffix = tgt, ""  # the rigid IK's target, and what it is
    try:
        theta, note = two_r_ik(arm, geo, tgt, how.th0)
    except UnreachableTargetError as error:
        assert error.closest is not None  # two_r_ik gives it
        start = Target(error.closest, None)
        theta, note = two_r_ik(arm, geo, start, how.th0)
        shift = tgt.position - start.position
        across = abs(float(geo.normal.dot(shift)))
        if float(shift @ shift) - across * across <= (1e-12 * geo.reach) ** 2:
            suffix = " of the target's projection on the plane of motion"
        else:
            suffix = " of the closest reachable point"
        note += suffix
    solver = _compensating_solver(arm, geo, tgt, how, None)
    problem, tol = solver.problem, how.tol
    comp = solver.run(theta)
    note = f"from the {note}"
    if (
        comp.reason != "iterations"
        and not (geo.flat and comp.on_target)  # flat: the same distance across the plane
        and not _reached(problem, geo, tgt, comp, tol)
    ):
        # the deflection differs between the elbow branches: across the plane (off-plane
        # rows), or the joint limits stop one of them; the other may reach the target
        other_theta, other_note = two_r_ik(arm, geo, start, how.th0, other=True)
        if not np.array_equal(other_theta, theta):
            other = solver.run(other_theta)
            other.iterations += comp.iterations
            if _branch_rank(problem, geo, tgt, other, tol) < _branch_rank(
                problem, geo, tgt, comp, tol
            ):
                comp, note = other, f"from the {other_note}{suffix}"
            else:
                comp.iterations = other.iterations
    return finish(arm, problem, comp, geo, tgt, how.ending(note))


def _compensated(arm: ArmModel, geo: Geometry, tgt: Target, how: _Settings) -> IKResult:
    """The compensated IK of any other arm: from the rigid IK's runs (see :func:`_compensate`)."""
    rigid = _rigid_solver(arm, geo, tgt, how, seed=True)
    _check_reach(arm, geo, tgt, how.th0, True)
    explained = _explained(arm, rigid.problem, how) if how.least_squares else None
    solver = _compensating_solver(arm, geo, tgt, how, rigid)
    n = len(arm.joint_names)
    comp, note, start_iterations = _compensate(
        solver, _rigid_starts(rigid, geo, how.th0, n, explained)
    )
    return finish(arm, solver.problem, comp, geo, tgt, how.ending(note, start_iterations))


def _explained(arm: ArmModel, rigid_problem: Problem, how: _Settings) -> Callable[[Run], bool]:
    """Whether a rigid least-squares optimum misses by no more than the deflection moves the tip."""
    payload, loads, tol = how.payload, how.loads, how.tol

    def explained(run: Run) -> bool:
        eps, dtheta = arm.deformation(run.theta, payload, loads)
        bent = rigid_problem(run.theta + dtheta, eps)[0]
        straight = rigid_problem(run.theta, np.zeros(arm.deflection_shape))[0]
        return math.sqrt(run.cost) <= 2.0 * float(np.linalg.norm(bent - straight)) + tol

    return explained


def _reached(problem: Problem, geo: Geometry, tgt: Target, run: Run, tol: float) -> bool:
    """The run is on target, for a planar arm also across the plane (see IKResult.reached)."""
    if not run.on_target:
        return False
    off = off_plane(geo, tgt, problem.kin.base_inv.act(run.tip) if problem.lean else run.tip)
    return off is None or abs(off) <= tol


def _branch_rank(
    problem: Problem, geo: Geometry, tgt: Target, run: Run, tol: float
) -> tuple[bool, bool, bool]:
    """Sort key of a planar arm's elbow branches, best first (ties keep the first branch).

    Reached first, then on target in the plane, then converged.
    """
    return (not _reached(problem, geo, tgt, run, tol), *run.rank()[:2])


def _check_reach(
    arm: ArmModel, geo: Geometry, tgt: Target, th0: np.ndarray | None, compensate: bool
) -> None:
    """UnreachableTargetError when the target lies beyond the sum of the segment lengths."""
    if not geo.revolute:
        return
    d = math.dist(tgt.position.tolist(), geo.origin.tolist())
    margin = 0.01 * geo.reach if compensate else 1e-9 * max(geo.reach, 1.0)
    if d <= geo.reach + margin:
        return
    # the closest reachable position: position-only rigid IK, which stops stretched out
    position = Target(tgt.position, None)
    problem = Problem(arm, geo, position, linearized=False, basis=np.eye(3))
    run = Solver(arm, geo, problem, 1e-12, 1e-12, 200).run(
        np.zeros(len(arm.joint_names)) if th0 is None else th0
    )
    closest = arm.layout.base_inverse.act(run.tip)
    raise UnreachableTargetError(
        f"target position {fmt(tgt.position)} m is out of reach: {d:.6g} m from the origin "
        f"of {arm.joint_names[0]}, which the arm reaches at most {geo.reach:.6g} m; the "
        f"closest reachable position is {fmt(closest)} m",
        closest=closest,
    )


def _rigid_runs(
    solver: Solver, geo: Geometry, theta0: np.ndarray | None, n: int
) -> Iterator[tuple[Run, str]]:
    """Rigid IK runs from theta0 (or θ = 0), then from the seeded restarts, with their start."""
    where = "theta0" if theta0 is not None else "theta = 0"
    yield solver.run(np.zeros(n) if theta0 is None else theta0), f"from {where}"
    for k, start in enumerate(restarts(geo, n)):
        yield solver.run(start), f"random restart {k + 1}"


def _lsq(run: Run) -> str:
    return ", a least-squares optimum" if run.reason == "least-squares" else ""


def _numeric_rigid(
    solver: Solver, geo: Geometry, theta0: np.ndarray | None, n: int
) -> tuple[Run, str]:
    """The first rigid run on target, else the best one (see :meth:`Run.rank`).

    Returns:
        The run, its iterations those of every run made, and how it was found.
    """
    total = 0
    best: tuple[Run, str] | None = None
    for run, where in _rigid_runs(solver, geo, theta0, n):
        total += run.iterations
        if run.on_target:
            run.iterations = total
            return run, f"rigid Levenberg–Marquardt {where}{_lsq(run)}"
        if best is None or run.rank() < best[0].rank():
            best = (run, where)
    assert best is not None
    best[0].iterations = total
    return best[0], f"rigid Levenberg–Marquardt, {RESTARTS + 1} starts{_lsq(best[0])}"


def _rigid_starts(
    solver: Solver,
    geo: Geometry,
    theta0: np.ndarray | None,
    n: int,
    explained: Callable[[Run], bool] | None,
) -> Iterator[tuple[np.ndarray, str, int]]:
    """Starts of the compensated IK from the rigid IK: (θ, how it was found, rigid iterations).

    Every distinct rigid solution on target, in the order found (the compensation from a
    solution next to the joint limits may run into them: the next one is tried); for a
    least-squares target (``explained`` given) also every rigid optimum whose miss the
    deflection there accounts for. When there is none: the best rigid run.
    """
    total = 0
    best: tuple[Run, str] | None = None
    used: list[np.ndarray] = []
    for run, where in _rigid_runs(solver, geo, theta0, n):
        total += run.iterations
        if best is None or run.rank() < best[0].rank():
            best = (run, where)
        if not (run.on_target or (explained is not None and run.converged and explained(run))):
            continue
        if any(float(np.abs(run.theta - t).max()) <= 1e-6 for t in used):
            continue
        used.append(run.theta)
        how = f"rigid Levenberg–Marquardt {where}{_lsq(run)}, {total} iterations"
        yield run.theta, f"rigid IK ({how})", total
    if used:
        return
    assert best is not None
    run = best[0]
    how = f"rigid Levenberg–Marquardt, {RESTARTS + 1} starts{_lsq(run)}, {total} iterations"
    # the deflection may take the tip where the rigid arm does not get
    closest = "" if run.converged else "closest point of the "
    yield run.theta, f"{closest}rigid IK ({how})", total


def _compensate(
    solver: Solver, starts: Iterator[tuple[np.ndarray, str, int]]
) -> tuple[Run, str, int]:
    """Compensated IK from each start until one is on target; else the best run.

    A run that ends off target gets a second one from across the fold (:meth:`Solver.escape`).

    Returns:
        The run (its iterations those of every compensated run made), the note on its
        start, and the rigid iterations spent.
    """
    best: tuple[Run, str] | None = None
    iterations = 0
    spent = 0
    for theta, note, rigid_iterations in starts:
        spent = rigid_iterations
        run = solver.run(theta)
        if not run.on_target:
            run = solver.escape(run)
        iterations += run.iterations
        if best is None or run.rank() < best[0].rank():
            best = (run, note)
        if run.on_target:
            break
    assert best is not None
    best[0].iterations = iterations
    return best[0], f"from the {best[1]}", spent


def tip_error(
    arm: ArmModel,
    theta: ArrayLike,
    target: ArrayLike | pin.SE3,
    payload: float | Payload = 0.0,
    loads: Sequence[Wrench] = (),
) -> NDArray[np.float64]:
    """Tip position error on the exact model with ε and Δθ from the deflection model [m].

    Args:
        arm: The flexible arm, with a deflection model attached.
        theta: Joint angles (the motors'), shape (n,) [rad].
        target: Target position (2,) or (3,) in O0, or a pose (its position is used).
        payload: Mass hanging at the tip frame [kg], or a :class:`~semiflex_pin.Payload`.
        loads: External wrenches (:class:`~semiflex_pin.Wrench`).

    Returns:
        p(θ + Δθ, E(F, θ)) − target, shape (3,) [m] in O0 (for a 2-vector target the z
        error is the tip's z); Δθ the joint deflection of the model's compliant joints
        (zero without).
    """
    theta = arm.check_theta(theta)
    if isinstance(target, pin.SE3):
        t = target.translation
    elif np.shape(target) == (4, 4):
        t = as_array(target, (4, 4), "target", ", a homogeneous pose in O0")[:3, 3]
    elif np.shape(target) == (2,):
        t = np.append(as_array(target, (2,), "target", " [m], position (x, y) in O0"), 0.0)
    else:
        t = as_array(target, (3,), "target", " [m], position in O0")
    eps, dtheta = arm.deformation(theta, payload, loads)
    return arm.forward_kinematics(theta, eps, joint_deflection=dtheta)[:3, 3] - t
