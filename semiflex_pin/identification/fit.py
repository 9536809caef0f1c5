"""The weighted least-squares fit of the compliances to measured tips, and its result."""

from __future__ import annotations

import math
import threading
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
import scipy.linalg
import scipy.special
from numpy.typing import ArrayLike

from ..core import ArmModel, Wrench
from ..deflection.beams import BeamsModel
from ..exceptions import (
    ConvergenceError,
    InvalidOptionError,
    MeasurementError,
    ParameterError,
    ShapeError,
)
from .measurements import Measurements, load_rows, payload_rows
from .parameters import ParameterSet, check_beam_model
from .sensitivity import Evaluator

__all__ = [
    "CONDITION_LIMIT",
    "IdentificationResult",
    "arm_thetas",
    "check_identifiable",
    "identify",
]

#: Largest condition number of the weighted sensitivity, columns scaled to unit norm, that
#: a fit accepts: beyond it a combination of the parameters is not identifiable (its std
#: would be that many times its effect).
CONDITION_LIMIT = 1e8

#: Gauss–Newton stops when its step, in scaled coordinates, is below this fraction of the
#: compliances' (linear model; the nonlinear one: 1e-9, its equilibria are solved to 1e-10).
_TOLERANCE = {False: 1e-11, True: 1e-9}

#: Gauss–Newton iterations on the registration and tool offset alone, before the full fit.
_NUISANCE_ITERATIONS = 10

#: A Gauss–Newton step this small (relative, scaled) is taken without testing the cost:
#: the quadratic model holds there, and the cost's rounding would stop it short.
_TRUSTED = 1e-3

_NUISANCE = (
    *("registration.rx", "registration.ry", "registration.rz"),
    *("registration.x", "registration.y", "registration.z", "tool.x", "tool.y", "tool.z"),
)


@dataclass
class _State:
    """Where the fit is: compliances and (absolute mode) the nuisance parameters."""

    c: np.ndarray
    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))
    translation: np.ndarray = field(default_factory=lambda: np.zeros(3))
    tool: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def moved(self, step: np.ndarray, p: int, tools: int) -> _State:
        if step.size == p:
            return _State(self.c + step, self.rotation, self.translation, self.tool)
        tool = self.tool.copy()
        tool[:tools] += step[p + 6 : p + 6 + tools]
        return _State(
            self.c + step[:p],
            self.rotation @ pin.exp3(step[p : p + 3]),
            self.translation + step[p + 3 : p + 6],
            tool,
        )


class _Problem:
    """The observations, their whitening and the model's prediction of them."""

    def __init__(
        self, params: ParameterSet, measurements: Measurements, thetas: np.ndarray
    ) -> None:
        self.params = params
        self.measurements = measurements
        self.thetas = thetas
        arm = params.model.arm
        planar = arm.dofs == "planar"
        self.differential = measurements.differential
        tips = measurements.tips
        count = measurements.count
        if self.differential:
            assert measurements.reference is not None
            self.rows = np.flatnonzero(measurements.reference >= 0)
            self.refs = measurements.reference[self.rows]
            self.axes = [0, 1] if planar else [0, 1, 2]
            observed = tips[self.rows] - tips[self.refs]
            self.tools = 0
        else:
            self.rows = np.arange(count)
            self.refs = np.zeros(0, dtype=int)
            self.axes = [0, 1, 2]
            observed = tips
            self.tools = 2 if planar else 3
        self.y = observed[:, self.axes].ravel()
        self.nuisance = 0 if self.differential else 6 + self.tools
        self.names = list(params.names) + list(_NUISANCE[: self.nuisance])
        self.sigma_given = measurements.sigma is not None
        sigma = measurements.sigma if measurements.sigma is not None else np.ones((count, 3))
        self._noise(sigma)

    def _noise(self, sigma: np.ndarray) -> None:
        """The whitening of the observations (σ = 1 when unknown).

        Independent observations (absolute, or each differential row with its own
        reference) have a diagonal covariance; the rows that share a reference are
        correlated through its noise, per axis: diag(σ_rows²) + σ_ref²·11ᵀ, whitened by
        the Cholesky factor of that small block.
        """
        na = len(self.axes)
        rows = sigma[self.rows][:, self.axes] ** 2  # (L, na) variances
        self._scale = np.sqrt(rows.ravel())  # diagonal part (updated below when shared)
        self._blocks: list[tuple[np.ndarray, np.ndarray]] = []  # (indices, Cholesky)
        if not self.differential:
            return
        refs = sigma[self.refs][:, self.axes] ** 2
        self._scale = np.sqrt((rows + refs).ravel())
        for ref in np.unique(self.refs):
            members = np.flatnonzero(self.refs == ref)
            if members.size < 2:
                continue
            for x in range(na):
                index = members * na + x
                cov = np.diag(rows[members, x]) + refs[members[0], x]
                self._blocks.append((index, np.linalg.cholesky(cov)))

    def whiten(self, v: np.ndarray) -> np.ndarray:
        """L⁻¹·v, L the Cholesky factor of the observations' covariance."""
        out = v / (self._scale if v.ndim == 1 else self._scale[:, None])
        for index, L in self._blocks:
            out[index] = scipy.linalg.solve_triangular(L, v[index], lower=True)
        return out

    def colour(self, w: np.ndarray) -> np.ndarray:
        """L·w: a whitened vector back in metres."""
        out = w * self._scale
        for index, L in self._blocks:
            out[index] = L @ w[index]
        return out

    def predict(self, evaluator: Evaluator, state: _State) -> tuple[np.ndarray, np.ndarray]:
        """Predicted observations (nobs,) and their derivative (nobs, p + nuisance)."""
        return self.observe(*evaluator(state.c), state)

    def observe(
        self, poses: np.ndarray, J: np.ndarray, state: _State
    ) -> tuple[np.ndarray, np.ndarray]:
        """The observations and their derivative from tip poses (N, 4, 4) and J (N, 6, p)."""
        pos, Rtip = poses[:, :3, 3], poses[:, :3, :3]
        Jv, Jw = J[:, :3], J[:, 3:]
        ax = self.axes
        p = self.params.count
        if self.differential:
            pred = (pos[self.rows] - pos[self.refs])[:, ax]
            A = (Jv[self.rows] - Jv[self.refs])[:, ax, :]
            return pred.ravel(), A.reshape(-1, p)
        R, t = state.rotation, state.translation
        u = Rtip @ state.tool  # (N, 3): the tool offset in O0
        v = pos + u
        pred = v @ R.T + t
        count = pos.shape[0]
        A = np.zeros((count, 3, p + self.nuisance))
        for r in range(count):
            A[r, :, :p] = R @ (Jv[r] - pin.skew(u[r]) @ Jw[r])
            A[r, :, p : p + 3] = -R @ pin.skew(v[r])
            A[r, :, p + 3 : p + 6] = np.eye(3)
            A[r, :, p + 6 :] = (R @ Rtip[r])[:, : self.tools]
        return pred[:, ax].ravel(), A[:, ax, :].reshape(-1, p + self.nuisance)

    def start(self, evaluator: Evaluator, c: np.ndarray) -> _State:
        """The first state: compliances c and, absolute, the registration by Kabsch."""
        state = _State(c.copy())
        if self.differential:
            return state
        poses, _ = evaluator(c)
        pos = poses[:, :3, 3]
        tips = self.measurements.tips
        mp, mt = pos.mean(axis=0), tips.mean(axis=0)
        H = (pos - mp).T @ (tips - mt)
        U, _, Vt = np.linalg.svd(H)
        d = np.sign(np.linalg.det(Vt.T @ U.T)) or 1.0
        R = Vt.T @ np.diag([1.0, 1.0, d]) @ U.T
        state.rotation = R
        state.translation = mt - R @ mp
        p = self.params.count
        for _ in range(_NUISANCE_ITERATIONS):  # the tool offset too, at nominal compliances
            pred, A = self.predict(evaluator, state)
            rw, Aw = self.whiten(self.y - pred), self.whiten(A[:, p:])
            norms = _norms(Aw)
            step = np.linalg.lstsq(Aw / norms, rw, rcond=None)[0]
            state = state.moved(np.concatenate([np.zeros(p), step / norms]), p, self.tools)
            if float(np.linalg.norm(step)) <= 1e-9 * max(float(np.linalg.norm(rw)), 1e-300):
                break
        return state


def check_identifiable(B: np.ndarray, names: Sequence[str]) -> tuple[float, np.ndarray]:
    """Column norms of the weighted sensitivity and its scaled condition number, or refuse.

    Raises:
        MeasurementError: A parameter without effect, or a combination the measurements
            cannot separate (condition number above :data:`CONDITION_LIMIT`), named.
    """
    norms = np.linalg.norm(B, axis=0)
    top = norms.max() if norms.size else 0.0
    dead = [names[a] for a in range(len(names)) if not norms[a] > 1e-14 * top]
    if dead:
        raise MeasurementError(
            f"the measurements do not see {', '.join(map(repr, dead))}: no measured tip "
            "moves with it (measure postures and loads that load it, or leave it out of "
            "parameters)"
        )
    s, Vt = np.linalg.svd(B / norms, full_matrices=False)[1:]
    cond = float(s[0] / s[-1]) if s[-1] > 0 else math.inf
    if cond > CONDITION_LIMIT:
        v = Vt[-1] / np.abs(Vt[-1]).max()
        involved = [a for a in np.argsort(-np.abs(v)) if abs(v[a]) > 0.05]
        terms = " ".join(f"{v[a]:+.3g}·{names[a]}" for a in involved)
        raise MeasurementError(
            f"the measurements cannot separate {', '.join(names[a] for a in involved)}: "
            f"the combination {terms} (of compliances scaled by their effect) leaves the "
            f"tips unchanged (condition number {cond:.3g} > {CONDITION_LIMIT:g}); measure "
            "more postures or load directions, or leave one of them out of parameters"
        )
    return cond, norms


def _structural(problem: _Problem, linear: Evaluator, state: _State) -> None:
    """Refuse what the measurements cannot separate to first order in the deflections.

    The weighted sensitivity of the undeformed arm (every compliance at 0, the nuisance
    parameters as they are: :meth:`Evaluator.first_order`): two parameters that move the tips
    alike to first order (a planar arm in one posture: a joint's spring and the bending
    of the link beyond it both move the tip across that link) are told apart only by
    the deflections' second-order geometry, which is no identification.
    """
    _, A = problem.observe(*linear.first_order(), state)
    check_identifiable(problem.whiten(A), problem.names)


def _norms(B: np.ndarray) -> np.ndarray:
    """Column norms of B, 1 where a column is zero (the step leaves that unknown alone)."""
    norms = np.linalg.norm(B, axis=0)
    return np.where(norms > 0, norms, 1.0)


def _bounds(problem: _Problem, c: np.ndarray) -> None:
    """Refuse compliances that are not > 0 (a stiffness <= 0 or infinite), named."""
    for a, name in enumerate(problem.params.names):
        if not c[a] > 0:
            value = math.inf if c[a] == 0 else 1.0 / c[a]
            raise ParameterError(
                f"the fit leaves the physical bounds: {name} comes out as {value:.6g} "
                f"(compliance {c[a]:.6g} <= 0), but a stiffness must be > 0; the "
                "measurements do not support it (too noisy, or a model that does not "
                "describe them)"
            )


def _gauss_newton(
    problem: _Problem, evaluator: Evaluator, state: _State, nonlinear: bool, iterations: int
) -> tuple[_State, np.ndarray, np.ndarray, float, int]:
    """Gauss–Newton with Levenberg–Marquardt damping where a full step fails, to convergence.

    A Gauss–Newton step below :data:`_TRUSTED` of the compliances (scaled) is taken as
    it is; a larger one (no damping while steps succeed) is accepted if the weighted cost
    does not grow, else damped, (BᵀB + λI)·δ =
    Bᵀr in columns scaled to unit norm, λ ×10 per failure. The nonlinear model also
    refuses trial compliances <= 0 (no such beam). Converged when the Gauss–Newton step
    is below :data:`_TOLERANCE` of the compliances (scaled), or no step lowers the cost.

    Returns:
        (state, whitened residual, whitened sensitivity, condition number, iterations).

    Raises:
        ParameterError: At the minimum, a compliance <= 0 (:func:`_bounds`).
        MeasurementError: Not identifiable at the solution (:func:`check_identifiable`).
        ConvergenceError: Not converged in ``iterations``.
    """
    p = problem.params.count
    tolerance = _TOLERANCE[nonlinear]
    pred, A = problem.predict(evaluator, state)
    rw, Aw = problem.whiten(problem.y - pred), problem.whiten(A)
    damping = 0.0
    size = scale = math.nan
    for it in range(1, iterations + 1):
        norms = _norms(Aw)
        B = Aw / norms
        step_s = np.linalg.lstsq(B, rw, rcond=None)[0]
        size = float(np.linalg.norm(step_s))
        scale = float(np.linalg.norm(state.c * norms[:p]))
        if size <= tolerance * scale:  # identifiable at the solution (the start may not be:
            cond, _ = check_identifiable(Aw, problem.names)  # a tool offset not yet found)
            return state, rw, Aw, cond, it
        if size <= _TRUSTED * scale and (
            not nonlinear or (state.c + step_s[:p] / norms[:p] > 0).all()
        ):
            state = state.moved(step_s / norms, p, problem.tools)  # the quadratic model holds
            pred, A = problem.predict(evaluator, state)
            rw, Aw = problem.whiten(problem.y - pred), problem.whiten(A)
            continue
        cost = float(rw @ rw)
        normal, gradient = B.T @ B, B.T @ rw
        for _ in range(16):
            trial_s = (
                step_s
                if damping == 0.0
                else np.linalg.solve(normal + damping * np.eye(normal.shape[0]), gradient)
            )
            trial = state.moved(trial_s / norms, p, problem.tools)
            if not nonlinear or (trial.c > 0).all():
                t_pred, t_A = problem.predict(evaluator, trial)
                t_rw = problem.whiten(problem.y - t_pred)
                if float(t_rw @ t_rw) <= cost:
                    state, pred, A, rw = trial, t_pred, t_A, t_rw
                    damping = 0.0 if damping <= 1e-6 else damping / 10.0
                    break
            damping = max(10.0 * damping, 1e-4)
        else:  # no step lowers the cost: at the minimum to the model's precision
            _bounds(problem, state.c + step_s[:p] / norms[:p])
            cond, _ = check_identifiable(Aw, problem.names)
            return state, rw, Aw, cond, it
        Aw = problem.whiten(A)
    raise ConvergenceError(
        f"identify: no convergence in {iterations} Gauss–Newton iterations (last step "
        f"{size:.3g} of {scale:.3g} in scaled compliances)"
    )


def arm_thetas(arm: ArmModel, measurements: Measurements) -> np.ndarray:
    """The measured θ in the arm's joint order, or a clear error naming a joint column."""
    import difflib

    names = arm.joint_names
    thetas = measurements.thetas
    if measurements.joint_names is None:
        if thetas.shape[1] != len(names):
            raise ShapeError(
                f"measurements have {thetas.shape[1]} joint angles per row, the arm has "
                f"{len(names)} joints ({', '.join(names)})"
            )
        return thetas
    given = list(measurements.joint_names)
    for joint in given:
        if joint not in names:
            close = difflib.get_close_matches(joint, names, n=1, cutoff=0.4)
            hint = f" (did you mean 'theta_{close[0]}'?)" if close else ""
            raise MeasurementError(
                f"column 'theta_{joint}' names no joint of the arm{hint}; its joints are: "
                f"{', '.join(names)}"
            )
    missing = [f"theta_{j}" for j in names if j not in given]
    if missing:
        raise MeasurementError(f"missing column(s) {', '.join(map(repr, missing))}")
    return thetas[:, [given.index(j) for j in names]]


def identify(
    arm: ArmModel,
    measurements: Measurements,
    parameters: Sequence[str],
    nonlinear: bool | None = None,
    max_iterations: int = 50,
) -> IdentificationResult:
    """Identify stiffnesses from measured tips: weighted least squares on the compliances.

    The unknowns are the compliances c = 1/value of ``parameters`` (names as
    :func:`~semiflex_pin.identification.parameter_names`; the others stay at the arm's
    attached :class:`~semiflex_pin.BeamModel` values) and, for absolute measurements, the
    tracker-to-base registration (rotation, translation) and the tool offset in the tip
    frame. The residuals are whitened by the measurement covariance (σ per row and axis;
    a differential row's reference adds its own σ², shared by the rows of that reference).

    * linear model: the deflections are linear in c (:mod:`.sensitivity`), the tips go
      through exact kinematics: Gauss–Newton from the closed-form first step to
      convergence (a relative step of 1e-11);
    * nonlinear model (``nonlinear=True``, or the attached model's): Levenberg–Marquardt
      from the linear model's fit (from the nominal values where that one fails), with
      the implicit-function derivative of the equilibrium.

    The covariance is (AᵀWA)⁻¹ at the solution, times the residual variance
    χ²/(ν) when σ is not given (then σ is estimated); stiffness std by the delta method,
    std(k) = std(c)/c².

    Args:
        arm: The arm, with a BeamModel attached (the nominal values; not modified).
        measurements: The :class:`Measurements`.
        parameters: The parameter names to identify.
        nonlinear: Fit with the nonlinear model; None: as the attached model.
        max_iterations: Gauss–Newton iterations allowed.

    Returns:
        The :class:`IdentificationResult`.

    Raises:
        InvalidOptionError: No BeamModel attached, a Timoshenko one, or ``nonlinear``
            not None or a bool.
        UnknownNameError: An unknown parameter name (the valid ones listed).
        MeasurementError: Fewer measured values than unknowns, a parameter or combination
            the measurements cannot separate (named, with the condition number), a θ
            column that names no joint.
        ParameterError: A fit that leaves the physical bounds (a stiffness <= 0), named;
            ``measurements`` not a Measurements; a bad ``max_iterations``.
        ConvergenceError: No convergence.
    """
    model = check_beam_model(arm.attached_model(), "identify")
    if nonlinear is not None and not isinstance(nonlinear, (bool, np.bool_)):
        raise InvalidOptionError(f"nonlinear must be None, True or False, got {nonlinear!r}")
    if (
        isinstance(max_iterations, (bool, np.bool_))
        or not isinstance(max_iterations, (int, np.integer))
        or max_iterations < 1
    ):
        raise ParameterError(f"max_iterations must be an integer >= 1, got {max_iterations!r}")
    if not isinstance(measurements, Measurements):
        raise ParameterError(f"measurements must be a sf.Measurements, got {measurements!r}")
    params = ParameterSet(model, parameters)
    thetas = arm_thetas(arm, measurements)
    model.check_thetas(thetas)
    problem = _Problem(params, measurements, thetas)
    unknowns = len(problem.names)
    if problem.y.size < unknowns:
        raise MeasurementError(
            f"{problem.rows.size} measurement(s) give {problem.y.size} values, fewer than the "
            f"{unknowns} unknowns ({', '.join(problem.names)}): measure more rows"
        )
    nl = model.nonlinear if nonlinear is None else bool(nonlinear)
    rows = (thetas, measurements.payloads, measurements.loads)
    linear = Evaluator(params, *rows, nonlinear=False)
    start = problem.start(linear, 1.0 / params.nominal)
    _structural(problem, linear, start)
    try:
        state, rw, Aw, cond, its = _gauss_newton(problem, linear, start, False, max_iterations)
        _bounds(problem, state.c)
    except (ParameterError, ConvergenceError):
        if not nl or not (start.c > 0).all():
            raise
        state, its = start, 0  # the nonlinear fit starts from the nominal values instead
    if nl:
        evaluator = Evaluator(params, *rows, nonlinear=True)
        state, rw, Aw, cond, more = _gauss_newton(problem, evaluator, state, True, max_iterations)
        its += more
    _bounds(problem, state.c)
    return IdentificationResult(problem, state, rw, Aw, cond, nl, its)


class IdentificationResult:
    """What :func:`identify` found, with its uncertainty.

    Attributes:
        names: The parameter names, in the order given.
        parameters: Name → identified stiffness [N·m/rad, N/m, N, N·m²].
        std: Name → its standard deviation (delta method), same units.
        nominal: Name → the attached model's value.
        covariance: (p, p) covariance of the stiffnesses, in ``names`` order.
        compliance_covariance: (p, p) covariance of the compliances 1/value.
        correlation: (p, p) correlation matrix (the same for stiffnesses and compliances).
        residuals: (L, 3) measured minus fitted [m] of the fitted rows (differential:
            of the loaded-minus-reference differences; planar differential: z is 0).
        rows: (L,) the measurement rows of ``residuals``.
        rms: RMS of the residuals over the fitted axes [m] (a differential residual
            carries the noise of both rows: σ·√2 for equal σ).
        sigma: The σ estimated from the residuals [m] when none was given, else None.
        chi2: χ² of the whitened residuals when σ was given, else None.
        dof: Degrees of freedom ν (values fitted minus unknowns).
        p_value: P(χ²_ν >= chi2) when σ was given, else None.
        condition_number: Of the weighted sensitivity with columns scaled to unit norm.
        nuisance: Absolute mode: ``"rotation"`` (3, 3) and ``"translation"`` (3,) [m]
            of the base in the tracker frame (tracker = R·base + t), ``"tool"`` (3,) [m]
            the tool point in the tip frame; {} in differential mode.
        nonlinear: Whether the nonlinear model was fitted.
        iterations: Gauss–Newton iterations taken.
    """

    def __init__(
        self,
        problem: _Problem,
        state: _State,
        rw: np.ndarray,
        Aw: np.ndarray,
        cond: float,
        nonlinear: bool,
        iterations: int,
    ) -> None:
        """Assemble the result at the solution (see :func:`identify`)."""
        params = problem.params
        p = params.count
        self.names = params.names
        self.nonlinear = nonlinear
        self.iterations = iterations
        self.condition_number = cond
        c = state.c
        values = 1.0 / c
        self.dof = int(problem.y.size - len(problem.names))
        chi2 = float(rw @ rw)
        norms = np.linalg.norm(Aw, axis=0)
        inverse = np.linalg.inv((Aw / norms).T @ (Aw / norms)) / np.outer(norms, norms)
        if problem.sigma_given:
            self.chi2: float | None = chi2
            self.p_value: float | None = (
                float(scipy.special.chdtrc(self.dof, chi2)) if self.dof > 0 else None
            )
            self.sigma: float | None = None
            scale = 1.0
        else:
            self.chi2 = self.p_value = None
            scale = chi2 / self.dof if self.dof > 0 else math.nan
            self.sigma = math.sqrt(scale)
        full = inverse * scale
        self.compliance_covariance = full[:p, :p]
        d = -1.0 / c**2
        self.covariance = self.compliance_covariance * np.outer(d, d)
        s = np.sqrt(np.diag(self.compliance_covariance))
        self.correlation = self.compliance_covariance / np.outer(s, s)
        std = s / c**2
        self.parameters = {n: float(v) for n, v in zip(self.names, values)}
        self.std = {n: float(v) for n, v in zip(self.names, std)}
        self.nominal = {n: float(v) for n, v in zip(self.names, params.nominal)}
        self.rows = problem.rows.copy()
        self.residuals = np.zeros((problem.rows.size, 3))
        self.residuals[:, problem.axes] = problem.colour(rw).reshape(
            problem.rows.size, len(problem.axes)
        )
        self.rms = float(np.sqrt(np.mean(self.residuals[:, problem.axes] ** 2)))
        self.nuisance: dict[str, np.ndarray] = (
            {}
            if problem.differential
            else {
                "rotation": state.rotation.copy(),
                "translation": state.translation.copy(),
                "tool": state.tool.copy(),
            }
        )
        self._params = params
        self._compliances = c.copy()
        self._model: BeamsModel | None = None
        self._lock = threading.Lock()

    @property
    def model(self) -> BeamsModel:
        """A new BeamModel with the identified values (built on first use, thread-safe)."""
        with self._lock:
            if self._model is None:
                values = 1.0 / self._compliances
                params = self._params
                self._model = (
                    params.nonlinear_model(values)
                    if self.nonlinear
                    else params.build(values, nonlinear=False)
                )
            return self._model

    def predict(
        self,
        theta: ArrayLike,
        payload: object = 0.0,
        loads: Sequence[Wrench] = (),
    ) -> tuple[np.ndarray, np.ndarray]:
        """The tip with the identified model and its standard deviation.

        The tip frame's origin in O0 (as ``arm.tip_position`` with :attr:`model`); its
        std propagated from the compliances' covariance, std_x = sqrt((A·Σ·Aᵀ)_xx), A the
        tip's derivative w.r.t. the compliances there.

        Args:
            theta: (n,) or (N, n) joint angles [rad].
            payload: A mass [kg] or Payload (every row), or one per row.
            loads: Wrenches, (3,) or (N, 3) rows.

        Returns:
            (tip, std), each (3,) or (N, 3) [m].
        """
        arr = np.asarray(theta, dtype=float)
        single = arr.ndim == 1
        thetas = self.model.check_thetas(arr[None] if single else arr)
        count = thetas.shape[0]
        evaluator = Evaluator(
            self._params,
            thetas,
            payload_rows(payload, count),
            load_rows(loads, count),
            self.nonlinear,
        )
        poses, J = evaluator(self._compliances)
        A = J[:, :3, :]
        var = np.einsum("rxa,ab,rxb->rx", A, self.compliance_covariance, A)
        tips, std = poses[:, :3, 3], np.sqrt(np.maximum(var, 0.0))
        return (tips[0], std[0]) if single else (tips, std)

    def to_markdown(self) -> str:
        """A Markdown report: the table of values ± std, the fit's statistics."""
        lines = [
            "| parameter | identified | std | nominal |",
            "|---|---:|---:|---:|",
        ]
        for n in self.names:
            lines.append(
                f"| `{n}` | {self.parameters[n]:.6g} | {self.std[n]:.3g} | {self.nominal[n]:.6g} |"
            )
        p = len(self.names)
        worst = ""
        if p > 1:
            corr = np.abs(self.correlation - np.eye(p))
            a, b = np.unravel_index(int(np.argmax(corr)), corr.shape)
            worst = (
                f"- worst correlation: `{self.names[a]}` – `{self.names[b]}` "
                f"{self.correlation[a, b]:+.3f}"
            )
        lines += ["", f"- residual RMS: {self.rms:.4g} m over {self.rows.size} rows"]
        if self.chi2 is not None:
            lines.append(f"- χ² = {self.chi2:.4g} for ν = {self.dof} (p-value {self.p_value:.3g})")
        else:
            lines.append(f"- σ estimated from the residuals: {self.sigma:.4g} m (ν = {self.dof})")
        lines.append(f"- condition number (scaled): {self.condition_number:.3g}")
        if worst:
            lines.append(worst)
        lines.append(f"- model: {'nonlinear' if self.nonlinear else 'linear'} beams")
        return "\n".join(lines) + "\n"

    def __repr__(self) -> str:
        values = ", ".join(f"{n}={self.parameters[n]:.4g}±{self.std[n]:.2g}" for n in self.names)
        return f"IdentificationResult({values})"
