"""The tip and its derivative with respect to the compliances: what the fit and a design use.

For compliances c = 1/value of the parameters (:mod:`.parameters`):

* **linear model.** The beam model's deflection rows ε and joint deflections Δθ are
  linear in c (statics on the undeformed arm; every compliance entry of
  :func:`~semiflex_pin.deflection.beam_compliance` is proportional to one c): ε(c) =
  ε(c₀) + Σ_a (c_a − c₀_a)·E_a and Δθ(c) = Δθ(c₀) + Σ_a (c_a − c₀_a)·τ_a, with τ the
  static joint torque (a model with unit joint stiffness gives it as its Δθ) and E_a the
  rows per unit compliance (the change of the rows when that compliance is doubled,
  divided by it: exact, since the rows are linear in it — not a finite-difference
  approximation). The tip goes through exact kinematics, p(θ + Δθ(c), ε(c)), and its
  derivative is the frame Jacobians times those columns.
* **nonlinear model.** The equilibrium's implicit-function derivative
  (:meth:`~semiflex_pin.deflection.nonlinear.SegmentedBeams.compliance_sensitivity`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from ..core import ArmModel, Payload, Wrench
from ..deflection import BeamModel, NonlinearBeamModel, beam_compliance
from ..exceptions import InvalidOptionError
from ..kinematics.jacobians import frame_jacobians
from .parameters import KINDS, ParameterSet, check_beam_model

__all__ = ["Evaluator", "group_rows", "sensitivity"]


def group_rows(payloads: Sequence[float | Payload]) -> list[tuple[np.ndarray, object]]:
    """Rows grouped by payload kind: (row indices, (k,) masses or one Payload body)."""
    points = [a for a, p in enumerate(payloads) if not isinstance(p, Payload) or p.is_point]
    groups: list[tuple[np.ndarray, object]] = []
    if points:
        masses = np.array(
            [p.mass if isinstance(p, Payload) else float(p) for p in (payloads[a] for a in points)]
        )
        groups.append((np.array(points, dtype=int), masses))
    bodies: dict[Payload, list[int]] = {}
    for a, p in enumerate(payloads):
        if isinstance(p, Payload) and not p.is_point:
            bodies.setdefault(p, []).append(a)
    groups += [(np.array(rows, dtype=int), body) for body, rows in bodies.items()]
    return groups


def _rows_of(loads: Sequence[Wrench], index: np.ndarray) -> list[Wrench]:
    return [
        w if w.count is None else Wrench(w.frame, w.force[index], w.torque[index], w.expressed)
        for w in loads
    ]


def _batch(
    model: BeamModel,
    kind: str,
    thetas: np.ndarray,
    payloads: Sequence[float | Payload],
    loads: Sequence[Wrench],
) -> np.ndarray:
    """``model.batch`` (kind ``"rows"``) or ``joint_deflection_batch`` over mixed payloads."""
    out: np.ndarray | None = None
    for index, payload in group_rows(payloads):
        rows = _rows_of(loads, index)
        if kind == "rows":
            values = model.batch(thetas[index], payload, loads=rows, check_range=False)
        else:
            values = model.joint_deflection_batch(thetas[index], payload, loads=rows)
        if out is None:
            out = np.zeros((thetas.shape[0], *values.shape[1:]))
        out[index] = values
    assert out is not None
    return out


class Evaluator:
    """Tip poses and their derivatives w.r.t. the compliances at given rows.

    Attributes:
        params: The parameters.
        thetas: (N, n) joint angles [rad].
        payloads: N payloads.
        loads: The wrenches ((3,) or (N, 3) rows).
        nonlinear: Whether the nonlinear model is used.
    """

    def __init__(
        self,
        params: ParameterSet,
        thetas: np.ndarray,
        payloads: Sequence[float | Payload],
        loads: Sequence[Wrench],
        nonlinear: bool,
    ) -> None:
        """Set up; the linear model's columns E_a and τ_a are computed here, once."""
        self.params = params
        self.thetas = np.asarray(thetas, dtype=float)
        self.payloads = tuple(payloads)
        self.loads = tuple(loads)
        self.nonlinear = bool(nonlinear)
        self._compliance0 = 1.0 / params.nominal  # 0 for a rigid joint
        self._last: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        if not self.nonlinear:
            self._linear_basis()

    def _linear_basis(self) -> None:
        params = self.params
        base, unit, halved = params.linear_models()
        shape = params.model.arm.deflection_shape
        count, p = self.thetas.shape[0], params.count
        rows = (self.thetas, self.payloads, self.loads)
        self._eps0 = _batch(base, "rows", *rows)
        self._dth0 = _batch(base, "joints", *rows)
        self._E = np.zeros((p, count, *shape))
        self._tau = np.zeros((p, count))
        if unit is not None:
            torque = _batch(unit, "joints", *rows)
            for a in np.flatnonzero(params.joints >= 0).tolist():
                self._tau[a] = torque[:, params.joints[a]]
        for kind, model in halved.items():
            change = _batch(model, "rows", *rows) - self._eps0
            for a in [a for a, k in enumerate(params.kinds) if k == kind]:
                i = int(params.links[a])
                self._E[a, :, i] = change[:, i] / self._compliance0[a]

    def __call__(self, compliances: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Tip poses (N, 4, 4) in O0 and their derivative (N, 6, p) at compliances c.

        Rows of the derivative (v, ω) in O0 (:func:`frame_jacobians`); column a is
        d/dc_a [m·N, ...].
        """
        c = np.asarray(compliances, dtype=float)
        if self._last is not None and np.array_equal(self._last[0], c):
            return self._last[1], self._last[2]  # the registration's fit asks again
        poses, J = self._nonlinear(c) if self.nonlinear else self._linear(c)
        self._last = (c.copy(), poses, J)
        return poses, J

    def first_order(self) -> tuple[np.ndarray, np.ndarray]:
        """Poses and derivatives (as :meth:`__call__`) of the undeformed arm: to first order.

        The linear model's columns at zero deflection (every compliance, listed or not,
        at 0): what the parameters do to first order, free of the second-order geometry
        of the deflections (the identifiability check's matrix).
        """
        if self.nonlinear:
            raise InvalidOptionError("first_order() is the linear model's")
        count = self.thetas.shape[0]
        shape = self.params.model.arm.deflection_shape
        return self._linear_at(np.zeros((count, *shape)), np.zeros_like(self.thetas))

    def _linear(self, c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        params = self.params
        dc = c - self._compliance0
        eps = self._eps0 + np.tensordot(dc, self._E, axes=1)
        dth = self._dth0.copy()
        for a in np.flatnonzero(params.joints >= 0).tolist():
            dth[:, params.joints[a]] += dc[a] * self._tau[a]
        return self._linear_at(eps, dth)

    def _linear_at(self, eps: np.ndarray, dth: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Poses and their derivative at deflections ε (N, m, k) and Δθ (N, n)."""
        params = self.params
        arm = params.model.arm
        count, p = self.thetas.shape[0], params.count
        poses = np.zeros((count, 4, 4))
        J = np.zeros((count, 6, p))
        for r in range(count):
            at = self.thetas[r] + dth[r]
            poses[r] = arm.forward_kinematics(at, eps[r])
            Jt, Je = frame_jacobians(arm, at, eps[r])
            for a in range(p):
                j, i = int(params.joints[a]), int(params.links[a])
                if j >= 0:
                    J[r, :, a] = Jt[:, j] * self._tau[a, r]
                else:
                    J[r, :, a] = Je[:, i, :] @ self._E[a, r, i]
        return poses, J

    def _nonlinear(self, c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        params = self.params
        model = params.nonlinear_model(1.0 / c)
        assert isinstance(model, NonlinearBeamModel)  # built with nonlinear=True
        arm = model.arm
        p, m, n = params.count, len(arm.flexible_links), len(arm.joint_names)
        dC = np.zeros((p, m, 6, 6))
        dK = np.zeros((p, n))
        for a in range(p):
            if params.joints[a] >= 0:
                dK[a, params.joints[a]] = 1.0
                continue
            i = params.links[a]
            link = arm.flexible_links[i]
            h = float(arm.link_lengths[i]) / model.segments
            C, _ = beam_compliance(h, model.sections[link], model.materials[link])
            for r, col in KINDS[params.kinds[a]]:
                dC[a, i, r, col] = C[r, col] * (1.0 / c[a])  # entry ∝ c: d/dc = entry / c
        count = self.thetas.shape[0]
        poses = np.zeros((count, 4, 4))
        J = np.zeros((count, 6, p))
        for r in range(count):
            rows = [w.row(r) for w in self.loads]
            poses[r], J[r], _ = model.segmented.compliance_sensitivity(
                self.thetas[r], self.payloads[r], rows, dC, dK
            )
        return poses, J


def sensitivity(
    arm: ArmModel,
    thetas: ArrayLike,
    payloads: object = 0.0,
    loads: Sequence[Wrench] = (),
    parameters: Sequence[str] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """The tips and their derivative w.r.t. the compliances, at the attached model's values.

    The seam for the design of experiments: the covariance of a weighted least-squares
    fit from measurements at these rows is σ²·(AᵀWA)⁻¹ in compliances c = 1/value.
    Linear or nonlinear as the arm's attached :class:`~semiflex_pin.BeamModel`.

    Args:
        arm: The arm, with a BeamModel attached (its values are the nominal ones).
        thetas: (N, n) joint angles [rad].
        payloads: One mass [kg] or Payload for every row, (N,) masses, or N of either.
        loads: Wrenches, (3,) or (N, 3) rows.
        parameters: Parameter names (:mod:`semiflex_pin.identification`); None: every
            parameter of the model whose nominal value is finite.

    Returns:
        (tips (N, 3) [m] in O0, A (3N, p)): A[3r + x, a] = d tip_r,x / d c_a, c_a the
        compliance of parameter a (1/(N·m/rad), 1/N, 1/(N·m²)); rows in the order of
        ``tips.ravel()``.

    Raises:
        InvalidOptionError: No BeamModel attached, or a Timoshenko one.
        UnknownNameError: An unknown parameter name (the valid ones listed).
        ShapeError, NonFiniteError: Bad rows.
    """
    from .measurements import load_rows, payload_rows  # the checks of the measurements

    model = check_beam_model(arm.attached_model(), "sensitivity")
    thetas_arr = model.check_thetas(thetas)
    count = thetas_arr.shape[0]
    rows = payload_rows(payloads, count)
    wrenches = load_rows(loads, count)
    if parameters is None:
        from .parameters import parameter_names

        every = parameter_names(model)
        stiffness = model.joint_stiffness
        parameters = [
            name
            for name in every
            if not name.endswith(".k")
            or (stiffness is not None and np.isfinite(stiffness[arm.joint_names.index(name[:-2])]))
        ]
    params = ParameterSet(model, parameters)
    evaluator = Evaluator(params, thetas_arr, rows, wrenches, model.nonlinear)
    poses, J = evaluator(1.0 / params.nominal)
    return poses[:, :3, 3].copy(), J[:, :3, :].reshape(3 * count, params.count)
