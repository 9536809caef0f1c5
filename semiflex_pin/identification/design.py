"""Design of experiments: the measurements that identify the stiffnesses best.

From candidate configurations with their loads, :func:`design_experiment` picks ``count``
distinct rows to measure. Each row is one measured point (x, y, z: the tip frame's
origin, or a tool point in it) with independent noise σ per axis; the covariance of the
compliances c = 1/value identified from the chosen rows is, to first order,
Σ = (Σ_r A_rᵀ W_r A_r)⁻¹ with A_r = d point_r / d c at the nominal values (the
derivative :func:`~semiflex_pin.identification.sensitivity` gives, moved to the point)
and W_r = diag(1/σ_r²).

Criteria:

* ``"D"``: minimise det Σ (D-optimal: the smallest confidence ellipsoid);
* ``"test-pose"`` (Klimchik, Pashkevich et al.): minimise Σ_t trace(A_t Σ A_tᵀ), the
  summed predicted tip variance at the working poses t under their working loads.

Method: a greedy pass (each step adds the candidate that best improves the criterion,
Σ regularised by 1e-9 of the mean information while fewer rows than parameters are
chosen), then exchange refinement (Fedorov: swap a chosen row for a candidate while that
improves the criterion, the best swap first) to a local optimum.

The design covers the compliances: differential measurements (``differential=True``:
each row against an unloaded reference at its pose), or absolute ones whose registration
and tool offset are known; an absolute fit identifies those nuisance parameters too,
which the design does not include.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from ..core import ArmModel, Payload, Wrench
from ..deflection.beams import BeamsModel
from ..exceptions import InvalidOptionError, MeasurementError, ParameterError, ShapeError
from .fit import arm_thetas, check_identifiable
from .measurements import Measurements, load_rows, payload_rows
from .parameters import ParameterSet, check_beam_model
from .sensitivity import Evaluator

__all__ = ["CRITERIA", "ExperimentDesign", "design_experiment"]

#: The criteria :func:`design_experiment` knows.
CRITERIA = ("D", "test-pose")

#: Greedy regularisation while fewer rows than parameters are chosen, relative to the
#: mean information of one candidate (columns scaled to unit norm).
_RIDGE = 1e-9

#: Exchange passes at most (each pass tries every chosen row against every candidate).
_PASSES = 100


class ExperimentDesign:
    """The measurements :func:`design_experiment` chose, with their predicted precision.

    Attributes:
        rows: (count,) indices of the chosen candidates, in the order chosen.
        thetas: (count, n) their joint angles [rad], in the arm's joint order.
        payloads: Their payloads (masses [kg] or Payloads).
        loads: Their wrenches ((3,) or (count, 3) rows).
        sigma: (count, 3) the σ assumed [m].
        names: The parameter names.
        std: Name → predicted standard deviation of the identified stiffness (delta
            method at the nominal values) [N·m/rad, N/m, N, N·m²].
        nominal: Name → the nominal value the design linearised at.
        compliance_covariance: (p, p) predicted covariance of the compliances.
        test_std: (M, 3) predicted std of the tip at each test pose [m], or None.
        criterion: ``"D"`` or ``"test-pose"``.
        objective: The criterion's value: log det Σ (``"D"``, Σ in compliances), or the
            summed tip variance at the test poses [m²].
        method: ``"greedy + exchange"``.
        exchanges: Swaps the exchange refinement made.
        differential: Whether each row is measured against an unloaded reference.
    """

    def __init__(
        self,
        arm: ArmModel,
        rows: np.ndarray,
        thetas: np.ndarray,
        payloads: tuple[float | Payload, ...],
        loads: tuple[Wrench, ...],
        sigma: np.ndarray,
        params: ParameterSet,
        covariance: np.ndarray,
        test_std: np.ndarray | None,
        criterion: str,
        objective: float,
        exchanges: int,
        differential: bool,
    ) -> None:
        """Store the design (see :func:`design_experiment`)."""
        self.rows = rows
        self.thetas = thetas[rows]
        self.payloads = tuple(payloads[a] for a in rows)
        self.loads = tuple(
            w if w.count is None else Wrench(w.frame, w.force[rows], w.torque[rows], w.expressed)
            for w in loads
        )
        self.sigma = sigma[rows]
        self.names = params.names
        c = 1.0 / params.nominal
        self.compliance_covariance = covariance
        std = np.sqrt(np.diag(covariance)) / c**2
        self.std = {n: float(v) for n, v in zip(self.names, std)}
        self.nominal = {n: float(v) for n, v in zip(self.names, params.nominal)}
        self.test_std = test_std
        self.criterion = criterion
        self.objective = objective
        self.method = "greedy + exchange"
        self.exchanges = exchanges
        self.differential = differential
        self._joint_names = tuple(arm.joint_names)

    @property
    def template(self) -> Measurements:
        """The chosen rows as :class:`Measurements` whose tips are placeholders (0) to measure.

        Differential: the ``count`` loaded rows, then their unloaded references at the
        same poses (``reference[a] = count + a``).
        """
        count = self.rows.size
        if not self.differential:
            return Measurements(
                self.thetas,
                np.zeros((count, 3)),
                self.payloads,
                self.loads,
                self.sigma,
                joint_names=self._joint_names,
            )
        zeros = np.zeros((count, 3))
        loads = [
            Wrench(
                w.frame,
                np.vstack([np.broadcast_to(w.force, (count, 3)), zeros]),
                np.vstack([np.broadcast_to(w.torque, (count, 3)), zeros]),
                w.expressed,
            )
            for w in self.loads
        ]
        return Measurements(
            np.vstack([self.thetas, self.thetas]),
            np.zeros((2 * count, 3)),
            [*self.payloads, *([0.0] * count)],
            loads,
            np.vstack([self.sigma, self.sigma]),
            reference=[count + a for a in range(count)] + [-1] * count,
            joint_names=self._joint_names,
        )

    def to_csv(self, path: str | Path) -> Path:
        """Write the chosen rows as a CSV ready to measure: the Measurements columns, no tips.

        Add the measured ``x``, ``y``, ``z`` columns and read it with
        :meth:`Measurements.from_csv`.
        """
        return self.template.to_csv(path, tips=False)

    def to_markdown(self) -> str:
        """A Markdown table of the predicted std of every parameter."""
        lines = [
            f"Design: {self.rows.size} measurements, criterion {self.criterion} "
            f"({self.method}, {self.exchanges} exchanges)",
            "",
            "| parameter | nominal | predicted std | relative |",
            "|---|---:|---:|---:|",
        ]
        for n in self.names:
            lines.append(
                f"| `{n}` | {self.nominal[n]:.6g} | {self.std[n]:.3g} | "
                f"{self.std[n] / self.nominal[n]:.3g} |"
            )
        if self.test_std is not None:
            norm = np.linalg.norm(self.test_std, axis=1)
            lines += [
                "",
                f"- test-pose tip std: max {norm.max():.3g} m, RMS "
                f"{float(np.sqrt(np.mean(norm**2))):.3g} m over {norm.size} poses",
            ]
        return "\n".join(lines) + "\n"

    def __repr__(self) -> str:
        worst = max(self.names, key=lambda n: self.std[n] / self.nominal[n])
        return (
            f"ExperimentDesign({self.rows.size} rows, {self.criterion}, worst relative std "
            f"{worst}={self.std[worst] / self.nominal[worst]:.3g})"
        )


def _candidates(
    arm: ArmModel, candidates: object, payloads: object, loads: Sequence[Wrench], sigma: object
) -> tuple[np.ndarray, tuple[float | Payload, ...], tuple[Wrench, ...], np.ndarray]:
    """(thetas in the arm's order, payloads, loads, σ (N, 3)) of the candidates, checked."""
    if isinstance(candidates, Measurements):
        thetas = arm_thetas(arm, candidates)
        rows, wrenches = candidates.payloads, candidates.loads
        given = candidates.sigma if sigma is None else sigma
    else:
        try:
            thetas = np.array(candidates, dtype=float)
        except (TypeError, ValueError):
            raise ShapeError(
                "candidates must be a sf.Measurements or (N, n) joint angles [rad], got "
                f"{candidates!r}"
            ) from None
        if thetas.ndim != 2 or thetas.shape[0] == 0:
            raise ShapeError(
                f"candidates must have shape (N, {len(arm.joint_names)}) [rad], got {thetas.shape}"
            )
        rows, wrenches = payload_rows(payloads, thetas.shape[0]), load_rows(loads, thetas.shape[0])
        given = sigma
    if given is None:
        raise MeasurementError(
            "design_experiment needs the measurement noise: give sigma [m] (one value or "
            "(N, 3)), or candidates with a sigma"
        )
    # the Measurements constructor checks σ > 0, finiteness and that some row is loaded
    table = Measurements(thetas, np.zeros((thetas.shape[0], 3)), rows, wrenches, given)
    assert table.sigma is not None
    return table.thetas, table.payloads, table.loads, table.sigma


def _tool(tool: ArrayLike) -> np.ndarray:
    """The measured point in the tip frame (3,) [m], checked."""
    try:
        point = np.array(tool, dtype=float)
    except (TypeError, ValueError):
        point = np.zeros(0)
    if point.shape != (3,) or not np.isfinite(point).all():
        raise ShapeError(f"tool must be a finite point (3,) [m] in the tip frame, got {tool!r}")
    return point


def _point_rows(poses: np.ndarray, J: np.ndarray, point: np.ndarray) -> np.ndarray:
    """d(tip + R·point)/dc (N, 3, p) of tip poses (N, 4, 4) and their J (N, 6, p)."""
    u = poses[:, :3, :3] @ point  # (N, 3): the point's offset in O0
    skew = np.zeros((u.shape[0], 3, 3))
    skew[:, 0, 1], skew[:, 0, 2], skew[:, 1, 2] = -u[:, 2], u[:, 1], -u[:, 0]
    skew -= skew.transpose(0, 2, 1)
    return J[:, :3, :] - skew @ J[:, 3:, :]


def _batched(M: np.ndarray, criterion: str, G: np.ndarray | None) -> np.ndarray:
    """The criterion (lower is better) of a stack of information matrices (K, p, p)."""
    if criterion == "D":
        sign, logdet = np.linalg.slogdet(M)
        return np.where(sign > 0, -logdet, np.inf)
    assert G is not None
    return np.einsum("kab,ba->k", np.linalg.inv(M), G)


def _choose(
    B: np.ndarray, count: int, criterion: str, G: np.ndarray | None
) -> tuple[np.ndarray, int]:
    """Greedy then exchange: the chosen rows of B (N, 3, p) and the number of swaps."""
    N, _, p = B.shape
    info = np.einsum("rxa,rxb->rab", B, B)  # (N, p, p) each candidate's information
    ridge = _RIDGE * np.trace(info.sum(axis=0)) / (N * p) * np.eye(p)
    chosen: list[int] = []
    M = np.zeros((p, p))
    free = np.ones(N, dtype=bool)
    for step in range(count):
        trial = M + info + (ridge if step + 1 < p else 0.0)
        score = _batched(trial, criterion, G)
        score[~free] = np.inf
        if not np.isfinite(score).any():  # still singular at p rows: keep the ridge
            score = _batched(M + info + ridge, criterion, G)
            score[~free] = np.inf
        j = int(np.argmin(score))
        chosen.append(j)
        free[j] = False
        M = M + info[j]
    best = float(_batched(M[None], criterion, G)[0])
    exchanges = 0
    for _ in range(_PASSES):
        improved = False
        for i in range(count):
            trial = M - info[chosen[i]] + info
            score = _batched(trial, criterion, G)
            score[~free] = np.inf
            j = int(np.argmin(score))
            if score[j] < best - 1e-12 * max(abs(best), 1.0):
                free[chosen[i]], free[j] = True, False
                M = trial[j]
                chosen[i] = j
                best = float(score[j])
                exchanges += 1
                improved = True
        if not improved:
            break
    return np.array(chosen, dtype=int), exchanges


def _check_options(differential: object, criterion: str, test_poses: object) -> None:
    """Refuse a ``differential`` that is not a bool, an unknown criterion, missing test poses."""
    if not isinstance(differential, (bool, np.bool_)):
        raise InvalidOptionError(f"differential must be True or False, got {differential!r}")
    if criterion not in CRITERIA:
        raise InvalidOptionError(
            f"unknown criterion {criterion!r}; expected one of {', '.join(map(repr, CRITERIA))}"
        )
    if criterion == "test-pose" and test_poses is None:
        raise InvalidOptionError(
            "criterion 'test-pose' needs test_poses: the (M, n) joint angles [rad] where "
            "the arm will work (with test_payloads and test_loads)"
        )


def _parameter_set(model: BeamsModel, parameters: Sequence[str]) -> ParameterSet:
    """The parameters to design for, refused if one is rigid (infinite) in ``model``."""
    params = ParameterSet(model, parameters)
    rigid = [n for n, v in zip(params.names, params.nominal) if not np.isfinite(v)]
    if rigid:
        raise ParameterError(
            f"design_experiment linearises at the nominal values, and {', '.join(rigid)} "
            "is rigid (infinite) in the attached model: give it a nominal stiffness "
            "(BeamModel joint_stiffness)"
        )
    return params


def _check_count(count: object, p: int, N: int) -> None:
    """Refuse a ``count`` that is not an integer from p (parameters) to N (candidates)."""
    if (
        isinstance(count, (bool, np.bool_))
        or not isinstance(count, (int, np.integer))
        or not p <= count <= N
    ):
        raise ParameterError(
            f"count must be an integer from the number of parameters ({p}) to the number "
            f"of candidates ({N}), got {count!r}"
        )


def _whitened_rows(
    params: ParameterSet,
    thetas: np.ndarray,
    rows: Sequence[float | Payload],
    wrenches: Sequence[Wrench],
    sig: np.ndarray,
    point: np.ndarray,
    differential: bool,
) -> tuple[np.ndarray, np.ndarray]:
    """The candidates' tip derivatives whitened by their noise, columns at unit norm.

    Returns:
        B (N, 3, p), and the norms of its columns before scaling.

    Raises:
        MeasurementError: Candidates that cannot identify the parameters (to first order,
            as :func:`~semiflex_pin.identify` checks it).
    """
    model = params.model
    N = thetas.shape[0]
    linear = Evaluator(params, thetas, rows, wrenches, nonlinear=False)
    J0 = _point_rows(*linear.first_order(), point)
    evaluator = linear if not model.nonlinear else Evaluator(params, thetas, rows, wrenches, True)
    A = _point_rows(*evaluator(1.0 / params.nominal), point)
    if differential:  # minus the unloaded reference at the same pose, its σ² added
        bare = Evaluator(params, thetas, (0.0,) * N, (), nonlinear=False)
        J0 = J0 - _point_rows(*bare.first_order(), point)
        if model.nonlinear:
            bare = Evaluator(params, thetas, (0.0,) * N, (), nonlinear=True)
        A = A - _point_rows(*bare(1.0 / params.nominal), point)
        noise = sig * np.sqrt(2.0)
    else:
        noise = sig
    p = params.count
    check_identifiable((J0 / noise[:, :, None]).reshape(3 * N, p), params.names)
    B = A / noise[:, :, None]  # whitened
    norms = np.linalg.norm(B.reshape(3 * N, p), axis=0)
    return B / norms, norms  # columns scaled to unit norm: the criteria are scale-invariant


def _test_rows(
    arm: ArmModel,
    params: ParameterSet,
    test_poses: Measurements | ArrayLike,
    test_payloads: object,
    test_loads: Sequence[Wrench],
    point: np.ndarray,
) -> np.ndarray:
    """The test poses' tip derivatives (3·M, p) under their working loads.

    Raises:
        InvalidOptionError: Working loads that deflect nothing.
    """
    model = params.model
    if isinstance(test_poses, Measurements):
        t_thetas: ArrayLike = arm_thetas(arm, test_poses)
        t_payloads: object = test_poses.payloads
        t_loads: Sequence[Wrench] = test_poses.loads
    else:
        t_thetas, t_payloads, t_loads = test_poses, test_payloads, test_loads
    t_arr = model.check_thetas(t_thetas)
    M = t_arr.shape[0]
    t_eval = Evaluator(
        params, t_arr, payload_rows(t_payloads, M), load_rows(t_loads, M), model.nonlinear
    )
    test = _point_rows(*t_eval(1.0 / params.nominal), point).reshape(3 * M, params.count)
    if not np.any(test):
        raise InvalidOptionError(
            "the test poses see no deflection under their working loads (every tip "
            "derivative is 0): give test_payloads or test_loads"
        )
    return test


def design_experiment(
    arm: ArmModel,
    candidates: Measurements | ArrayLike,
    count: int,
    parameters: Sequence[str],
    criterion: str = "D",
    test_poses: Measurements | ArrayLike | None = None,
    sigma: object = None,
    payloads: object = 0.0,
    loads: Sequence[Wrench] = (),
    test_payloads: object = 0.0,
    test_loads: Sequence[Wrench] = (),
    tool: ArrayLike = (0.0, 0.0, 0.0),
    differential: bool = False,
) -> ExperimentDesign:
    """Pick the ``count`` candidate measurements that identify ``parameters`` best.

    See the module docstring for the model of the covariance, the criteria and the
    method (greedy, then exchange refinement; distinct rows).

    Args:
        arm: The arm, with the nominal BeamModel attached (linear or nonlinear).
        candidates: A :class:`Measurements` (its tips are ignored: a template read with
            ``Measurements.from_csv(path, tips=False)`` will do) or (N, n) joint angles
            [rad] with ``payloads`` and ``loads``.
        count: How many rows to pick (>= the number of parameters, <= N).
        parameters: The parameter names to identify.
        criterion: ``"D"`` or ``"test-pose"``.
        test_poses: The working poses: (M, n) joint angles [rad] with ``test_payloads``
            and ``test_loads``, or a Measurements (its payloads and loads). Required by
            ``"test-pose"``; with ``"D"`` only reported on.
        sigma: The measurement noise [m]: one value or (N, 3); None: the candidates'.
        payloads: The candidates' payloads when they are joint angles.
        loads: The candidates' wrenches when they are joint angles.
        test_payloads: The working payloads at the test poses (mass [kg] or Payload).
        test_loads: The working wrenches at the test poses.
        tool: The measured point in the tip frame [m] (a tracker's reflector); the
            design and the test-pose tips are of that point. A point on the last joint's
            axis cannot see that joint's spring.
        differential: Each chosen row is measured against an unloaded reference at
            its pose (:class:`Measurements` ``reference``): the row's derivative is the
            loaded minus the unloaded one (the links' own weight deflects both), its
            noise σ·√2; the template then lists the references too.

    Returns:
        The :class:`ExperimentDesign`.

    Raises:
        InvalidOptionError: An unknown criterion; ``"test-pose"`` without test poses, or
            test poses where the working loads deflect nothing.
        ParameterError: A ``count`` that is not an integer from the number of parameters
            to the number of candidates; a parameter rigid (infinite) in the model.
        MeasurementError: Candidates that cannot identify the parameters (named, as
            :func:`~semiflex_pin.identify` refuses them); no σ.
        UnknownNameError: An unknown parameter name (the valid ones listed).
        ShapeError, NonFiniteError: Bad candidates.
    """
    _check_options(differential, criterion, test_poses)
    model = check_beam_model(arm.attached_model(), "design_experiment")
    params = _parameter_set(model, parameters)
    p = params.count
    thetas, rows, wrenches, sig = _candidates(arm, candidates, payloads, loads, sigma)
    model.check_thetas(thetas)
    _check_count(count, p, thetas.shape[0])
    point = _tool(tool)
    B, norms = _whitened_rows(params, thetas, rows, wrenches, sig, point, bool(differential))
    test = None
    G = None
    if test_poses is not None:
        test = _test_rows(arm, params, test_poses, test_payloads, test_loads, point)
        scaled = test / norms
        G = scaled.T @ scaled
    chosen, exchanges = _choose(B, count, criterion, G)
    info = np.einsum("rxa,rxb->ab", B[chosen], B[chosen])
    check_identifiable(B[chosen].reshape(3 * count, p), params.names)
    covariance = np.linalg.inv(info) / np.outer(norms, norms)
    test_std = None
    if test is not None:
        var = np.einsum("ia,ab,ib->i", test, covariance, test)
        test_std = np.sqrt(np.maximum(var, 0.0)).reshape(-1, 3)
    objective = (
        float(np.linalg.slogdet(covariance)[1]) if criterion == "D" else float(np.sum(test_std**2))  # type: ignore[operator]
    )
    return ExperimentDesign(
        arm,
        chosen,
        thetas,
        rows,
        wrenches,
        sig,
        params,
        covariance,
        test_std,
        criterion,
        objective,
        exchanges,
        bool(differential),
    )
