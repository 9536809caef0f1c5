"""The error budget of the tip position: each modelling simplification against its remedy.

:func:`error_budget` evaluates, over a set of configurations, how far the tip moves when one
simplification of the baseline model is undone and everything else is kept:

* **kinematic linearisation**: the first-order deflection blocks of eq (19) instead of the
  exact forward kinematics, both with the baseline's deflection (the paper's eq 57 minus
  eq 53, as ``semiflex reproduce`` computes it);
* **static linearisation**: the linear beam instead of the geometrically nonlinear one
  (``NonlinearBeamModel(..., segments=k)``, k chosen by a convergence check);
* **shear**: Euler–Bernoulli instead of Timoshenko (``timoshenko=True``);
* **weight placement**: each link's own weight as a uniform bar on its axis
  (``weight_placement="uniform"``) instead of at its URDF centre of mass;
* **joint compliance** (only when a ``joint_stiffness`` is given): the joints at θ + Δθ,
  Δθ = K⁻¹·τ of the baseline with that stiffness (``BeamModel(...,
  joint_stiffness=K)``), instead of rigid joints, with the same link deflection.

The baseline is the linear Euler–Bernoulli :class:`~semiflex_pin.deflection.BeamModel` with
the weight at the centre of mass and exact kinematics. Each error is the distance between
the two tip positions [m], per configuration; a source's maximum and median summarise it.
:func:`paper_budget` runs it over the paper's sweep on the reference arm.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ..deflection import BeamModel, NonlinearBeamModel
from ..deflection.beams import BeamsModel
from ..deflection.lumping import check_segments
from ..exceptions import ConvergenceError, ParameterError
from ..kinematics import forward_kinematics_batch
from .experiment import arm_for_rig
from .sweep import paper_sweep

if TYPE_CHECKING:
    from .rig import ReferenceRig

__all__ = [
    "JOINT_COMPLIANCE",
    "SEGMENT_TOLERANCE",
    "SOURCES",
    "ErrorBudget",
    "ErrorSource",
    "error_budget",
    "paper_budget",
]

#: The error sources of :func:`error_budget`, in table order.
SOURCES = (
    "kinematic linearisation",
    "static linearisation",
    "shear",
    "weight placement",
)

#: The source :func:`error_budget` adds after :data:`SOURCES` when given a joint stiffness.
JOINT_COMPLIANCE = "joint compliance"

#: What each source compares (the remedy minus the baseline).
COMPARED = {
    JOINT_COMPLIANCE: "joints at θ + K⁻¹·τ − rigid joints, same link deflection",
    "kinematic linearisation": "eq (19) linearised FK − exact FK, same deflection",
    "static linearisation": "nonlinear beam − linear beam",
    "shear": "Timoshenko − Euler–Bernoulli",
    "weight placement": "uniform bar − weight at the centre of mass",
}

#: The nonlinear model's k is accepted when doubling it moves no tip by more than this
#: fraction of the largest static-linearisation error (:func:`error_budget`).
SEGMENT_TOLERANCE = 0.01


@dataclass(frozen=True)
class ErrorSource:
    """One error source: the tip error per configuration.

    Attributes:
        name: One of :data:`SOURCES`, :data:`JOINT_COMPLIANCE`, or ``"deflection"`` for
            the scale (deflected minus rigid tip).
        compared: What minus what.
        errors: Tip position distance per configuration, shape (N,) [m].
    """

    name: str
    compared: str
    errors: np.ndarray

    @property
    def max(self) -> float:
        """Largest tip error over the configurations [m]."""
        return float(self.errors.max()) if self.errors.size else 0.0

    @property
    def median(self) -> float:
        """Median tip error over the configurations [m]."""
        return float(np.median(self.errors)) if self.errors.size else 0.0


@dataclass(frozen=True)
class ErrorBudget:
    """The result of :func:`error_budget`.

    Attributes:
        case: A label for the configurations (e.g. ``"paper sweep"``).
        configurations: N.
        sources: One :class:`ErrorSource` per entry of :data:`SOURCES`, in that order, and
            :data:`JOINT_COMPLIANCE` last when the budget was given a joint stiffness.
        deflection: The scale: deflected (baseline) minus rigid tip, per configuration.
        segments: k of the nonlinear model behind the static-linearisation errors.
        segment_change: Largest tip change between k/2 and k segments [m] (the convergence
            check); NaN when k was given.
        meta: Anything else worth recording (arm, payload range, ...).
    """

    case: str
    configurations: int
    sources: tuple[ErrorSource, ...]
    deflection: ErrorSource
    segments: int
    segment_change: float
    meta: dict[str, object] = field(default_factory=dict)

    def source(self, name: str) -> ErrorSource:
        """The source called ``name`` (one of :attr:`sources`).

        Raises:
            ParameterError: An unknown name.
        """
        for source in self.sources:
            if source.name == name:
                return source
        names = ", ".join(repr(s.name) for s in self.sources)
        raise ParameterError(f"no error source {name!r}; the sources are: {names}")

    @property
    def dominant(self) -> ErrorSource:
        """The source with the largest maximum."""
        return max(self.sources, key=lambda s: s.max)

    def rows(self) -> list[dict[str, object]]:
        """One dict per source and one for the scale: case, source, compared, max, median."""
        return [
            {
                "case": self.case,
                "source": s.name,
                "compared": s.compared,
                "max_m": s.max,
                "median_m": s.median,
            }
            for s in (*self.sources, self.deflection)
        ]

    def to_markdown(self) -> str:
        """The budget as a Markdown table (source, what is compared, max, median [m])."""
        lines = [
            "| source | compared | max [m] | median [m] |",
            "|---|---|---|---|",
        ]
        for s in (*self.sources, self.deflection):
            lines.append(f"| {s.name} | {s.compared} | {s.max:.2g} | {s.median:.2g} |")
        return "\n".join(lines) + "\n"


def _check_segment_options(
    beam: object, segments: int | None, first_segments: int, max_segments: int
) -> tuple[int, int, int | None]:
    """The checked first and largest k of the convergence check, and the given k.

    Raises:
        ParameterError: ``beam`` not a beam model (linear or nonlinear); a bad k;
            ``max_segments`` below twice ``first_segments``.
    """
    if not isinstance(beam, BeamsModel):  # the common base of the two beam models
        raise ParameterError(f"beam must be a BeamModel, got {beam!r}")
    first = check_segments(first_segments)
    last = check_segments(max_segments)
    if segments is not None:
        segments = check_segments(segments)
    if last < 2 * first:
        raise ParameterError(
            f"max_segments must be at least 2 * first_segments = {2 * first}, got {last}"
        )
    return first, last, segments


def _distance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The distance between the rows of a and b (N, 3) [m]."""
    return np.linalg.norm(a - b, axis=1)


@dataclass(frozen=True)
class _Sweep:
    """The configurations of a budget and the models compared on them.

    Attributes:
        beam: The beam model (linear or nonlinear) whose sections, materials and
            self-weight option they share.
        thetas: Joint angles (N, n) [rad], checked.
        payloads: Payloads (N,) [kg], checked.
    """

    beam: BeamsModel
    thetas: np.ndarray
    payloads: np.ndarray

    def model(self, **options: Any) -> BeamModel:
        """A new BeamModel of the arm with ``beam``'s sections and materials and ``options``."""
        beams = self.beam.beams
        return BeamModel(
            beams.arm, beams.sections, beams.materials,
            include_self_weight=beams.include_self_weight, **options,
        )  # fmt: skip

    def tips(
        self, deflections: np.ndarray, linearized: bool = False, dthetas: np.ndarray | None = None
    ) -> np.ndarray:
        """The tip positions (N, 3) [m] under ``deflections`` (and joint deflections)."""
        return forward_kinematics_batch(
            self.beam.arm,
            self.thetas,
            deflections,
            linearized=linearized,
            joint_deflections=dthetas,
        )[:, :3, 3]

    def nonlinear_tips(self, k: int) -> np.ndarray:
        """The tips of the nonlinear model with k segments (N, 3) [m]."""
        beams = self.beam.beams
        model = NonlinearBeamModel(
            beams.arm, beams.sections, beams.materials,
            include_self_weight=beams.include_self_weight, segments=k,
        )  # fmt: skip
        return self.tips(model.batch(self.thetas, self.payloads))

    def converged(self, tip: np.ndarray, first: int, last: int) -> tuple[int, float, np.ndarray]:
        """The nonlinear model's k by the convergence check, the last change [m], its tips.

        Args:
            tip: The linear model's tips (N, 3) [m] (the scale of the change).
            first: The smallest k.
            last: The largest k it may try.

        Raises:
            ConvergenceError: ``last`` reached unsatisfied.
        """
        k, coarse = first, self.nonlinear_tips(first)
        change = scale = float("nan")
        while 2 * k <= last:
            fine = self.nonlinear_tips(2 * k)
            change = float(_distance(fine, coarse).max(initial=0.0))
            scale = float(_distance(fine, tip).max(initial=0.0))
            k, coarse = 2 * k, fine
            if change <= SEGMENT_TOLERANCE * scale:
                break
        else:
            raise ConvergenceError(
                f"the nonlinear tips did not settle up to max_segments={last}: doubling k "
                f"from {k // 2} to {k} moved a tip by {change:.3g} m, more than "
                f"{SEGMENT_TOLERANCE:g} of the static-linearisation error {scale:.3g} m"
            )
        return k, change, coarse


def error_budget(
    beam: BeamsModel,
    thetas: np.ndarray,
    payloads: np.ndarray,
    case: str = "",
    segments: int | None = None,
    first_segments: int = 4,
    max_segments: int = 64,
    joint_stiffness: float | Mapping[str, float] | None = None,
) -> ErrorBudget:
    """Each error source's tip error over N configurations (see the module docstring).

    The baseline and its variants are new beam models on ``beam.arm`` with
    ``beam``'s sections, materials and ``include_self_weight``; ``beam``'s own options
    (timoshenko, nonlinear, weight placement) are not used. The nonlinear model's k: the
    given ``segments``, or the first k = 2·``first_segments``, 4·``first_segments``, …
    whose tips differ from those at k/2 by at most :data:`SEGMENT_TOLERANCE` of the
    largest static-linearisation error (with 1/k³ convergence the error left at k is
    about a seventh of that change).

    Args:
        beam: A beam model of the arm (sections, materials), linear or nonlinear.
        thetas: Joint angles, shape (N, n) [rad].
        payloads: Payload per configuration, shape (N,) [kg].
        case: A label for the configurations.
        segments: k of the nonlinear model; None: by the convergence check.
        first_segments: The smallest k of the check.
        max_segments: The largest k the check may try.
        joint_stiffness: Stiffness of the actuated joints [N·m/rad, N/m], one number or a
            dict joint name → stiffness, as ``BeamModel(..., joint_stiffness=)``: adds the
            :data:`JOINT_COMPLIANCE` source. None: rigid joints, no such source.

    Returns:
        The :class:`ErrorBudget`.

    Raises:
        ParameterError: ``beam`` not a beam model, a bad ``segments``, ``first_segments``,
            ``max_segments`` or ``joint_stiffness`` (as BeamModel raises it).
        ShapeError, NonFiniteError: Bad ``thetas`` or ``payloads``.
        ConvergenceError: The convergence check reached ``max_segments`` unsatisfied, or
            the nonlinear model found no equilibrium.
    """
    first, last, segments = _check_segment_options(beam, segments, first_segments, max_segments)
    arm = beam.arm
    thetas, payloads = beam.check_batch_inputs(thetas, payloads)
    sweep = _Sweep(beam, thetas, payloads)
    joints = None if joint_stiffness is None else sweep.model(joint_stiffness=joint_stiffness)
    eps = sweep.model().batch(thetas, payloads)
    tip = sweep.tips(eps)
    rigid = sweep.tips(np.zeros_like(eps))
    if segments is not None:
        k, change = segments, float("nan")
        static = sweep.nonlinear_tips(k)
    else:
        k, change, static = sweep.converged(tip, first, last)
    errors = {
        "kinematic linearisation": _distance(sweep.tips(eps, linearized=True), tip),
        "static linearisation": _distance(static, tip),
        "shear": _distance(sweep.tips(sweep.model(timoshenko=True).batch(thetas, payloads)), tip),
        "weight placement": _distance(
            sweep.tips(sweep.model(weight_placement="uniform").batch(thetas, payloads)), tip
        ),
    }
    names: tuple[str, ...] = SOURCES
    if joints is not None:
        dthetas = joints.joint_deflection_batch(thetas, payloads)
        errors[JOINT_COMPLIANCE] = _distance(sweep.tips(eps, dthetas=dthetas), tip)
        names = (*SOURCES, JOINT_COMPLIANCE)
    return ErrorBudget(
        case=case,
        configurations=len(thetas),
        sources=tuple(ErrorSource(name, COMPARED[name], errors[name]) for name in names),
        deflection=ErrorSource(
            "deflection", "deflected − rigid tip (the scale)", _distance(tip, rigid)
        ),
        segments=k,
        segment_change=change,
        meta={
            "arm": repr(arm),
            "payload_min_kg": float(payloads.min(initial=np.inf)) if payloads.size else 0.0,
            "payload_max_kg": float(payloads.max(initial=-np.inf)) if payloads.size else 0.0,
        },
    )


def paper_budget(rig: ReferenceRig | None = None, **options: Any) -> ErrorBudget:
    """:func:`error_budget` over the paper's sweep on the reference arm (planar, 0–3 kg).

    Args:
        rig: The rig (default: the bundled one).
        **options: ``segments``, ``first_segments``, ``max_segments``, ``joint_stiffness``
            of :func:`error_budget`.

    Returns:
        The budget of the 480 configurations of
        :func:`~semiflex_pin.paper.sweep.paper_sweep`.
    """
    arm = arm_for_rig(rig)
    beam = arm.deflection_model
    assert isinstance(beam, BeamsModel)  # arm_for_rig attaches the rig's beam model
    sweep = paper_sweep()
    return error_budget(
        beam,
        sweep.theta,
        sweep.load_kg,
        case="paper sweep",
        **options,
    )
