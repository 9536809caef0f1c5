"""How far the linear beam model is off, measured by a cheap nonlinear solve, and its warning.

The linear beam model (:class:`~semiflex_pin.deflection.BeamModel`) is *linear beams whose
rows go through exact kinematics*: each link's deflection rows come from linear cantilevers
loaded on the undeformed arm, and the arm's exact forward kinematics turns them into the
tip pose. What that leaves out (the bent beam's shortening, axial loads acting through the
deflection, torsion turning the bending, every link's deflection moving the loads of the
others) is what the geometrically nonlinear model
(``BeamModel(..., nonlinear=True, segments=k)``) adds.

**The error measured.** The linear model's error is the tip error relative to the tip
deflection: e = |p(θ, ε_lin) − p(θ, ε_nl)| / |p(θ, ε_nl) − p(θ, 0)|, with p the tip frame's
position by exact forward kinematics, ε_lin the linear rows and ε_nl the nonlinear ones:
the share of the deflection that the user compensates for (IK, a tool offset) that is
wrong. Its estimate (:meth:`LinearValidity.estimate`) takes ε_nl = ε_lin + c, with c the
nonlinear correction of the nonlinear model at :data:`VALIDITY_SEGMENTS` = 3 segments per
link: its rows at the load minus its rows at :data:`LINEAR_SCALE` of the load, divided by
that scale (its linear rows), so that what the two models differ by at small loads (e.g. a
body on a link lumped at the segments) is not taken for nonlinearity. The same payload (a
body too), wrenches and joint stiffness load both (the joint deflections Δθ enter both
tips, corrected alike). Against the same
model at k = 32, on 120 random spatial configurations (the reference arm with spatial rows
under gravity tilted out of its plane, so that link 1 carries torsion, and near upright;
ur5 with soft tubes; payload bodies off the tip frame, random dead and follower tip
wrenches), the ratio estimate / e lies between 0.983 and 1.016 (median 0.997) on the 87
with e ≥ 1 %, and the warning is silent on the others (``examples/validity_study.py``,
asserted in ``tests/test_validity.py``).

**When it runs.** The two solves cost about 180 (planar) to 290 (spatial) linear calls on
the reference arm (2 to 4 ms here), so they run only where a cheap bound, free in the
compiled statics (:func:`~semiflex_pin.deflection.linear_range.range_map`), says e may exceed
:data:`~semiflex_pin.deflection.linear_range.BEAM_RANGE_LIMIT`; the bound was above e by
at least 1.9 times in every one of the configurations above with e ≥ 1 %. At most
:data:`MAX_CHECKS` configurations of one batch are solved (those of the largest bound).
"""

from __future__ import annotations

import math
import threading
import warnings
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from ..core.loads import Wrench
from ..exceptions import BeamRangeWarning, ConvergenceError, InvalidOptionError
from ..validation import outside_stacklevel
from .linear_range import BEAM_RANGE_ADVICE, BEAM_RANGE_LIMIT, BOUND_FACTOR

if TYPE_CHECKING:
    from ..core.loads import Payload
    from .base import BeamLinks
    from .nonlinear import SegmentedBeams

__all__ = [
    "LINEAR_SCALE",
    "MAX_CHECKS",
    "VALIDITY_SEGMENTS",
    "LinearValidity",
    "deferred_check",
    "fallback",
    "tip_error",
]

#: Segments per link of the nonlinear solve behind the estimate: its ratio to the k = 32
#: solve is 0.98-1.02 (module docstring).
VALIDITY_SEGMENTS = 3

#: s: the load factor of the second, near-linear solve whose rows / s are the segmented
#: model's linear rows (its quadratic terms are then s·e of them: 1e-3 of the estimate).
LINEAR_SCALE = 1e-3

#: Configurations of one call whose estimate is solved at most (those of the largest
#: bound); the warning says how many more the bound flagged.
MAX_CHECKS = 256


_DEFERRED = threading.local()  # .log: this thread's deferred_check records (None: none)


class deferred_check:  # noqa: N801 (a context manager, used as a function)
    """Within it, this thread's evaluations flag by the cheap bound alone, with no solve.

    For a caller that evaluates the model many times and checks once at its result
    (``solve_ik`` re-evaluates at its solution, outside the context, where an iterate
    was flagged): a configuration whose bound passes the limit is recorded in
    :attr:`flagged` (the message of a BeamRangeWarning that says it was not measured),
    not warned, and not solved. Nests; other threads are not affected (no warning filter
    changes, which are process-wide). A class, not a generator: it is entered on every
    IK solve.

    Attributes:
        flagged: The messages recorded within it, in order.
    """

    __slots__ = ("_previous", "flagged")

    def __enter__(self) -> deferred_check:
        self._previous = getattr(_DEFERRED, "log", None)
        self.flagged: list[str] = []
        _DEFERRED.log = self.flagged
        return self

    def __exit__(self, *exc: object) -> None:
        _DEFERRED.log = self._previous


def fallback(terms: np.ndarray) -> float:
    """The estimate where the nonlinear model does not apply: the bound's largest term / F.

    It is the per-link estimate of the earlier releases (good to a factor of about 2), for
    mimic joints, a planar link that bends out of its plane, or a wrench at a frame that
    the segmented model does not have.

    Args:
        terms: (m,) each link's term of the bound at one configuration.
    """
    return float(np.max(terms, initial=0.0)) / BOUND_FACTOR


def tip_error(
    arm: object,
    theta: np.ndarray,
    linear: np.ndarray,
    nonlinear: np.ndarray,
    linear_joints: np.ndarray | None = None,
    nonlinear_joints: np.ndarray | None = None,
) -> tuple[float, int]:
    """The linear rows' tip error relative to the tip deflection, and the link most to blame.

    Args:
        arm: The arm (an :class:`~semiflex_pin.core.ArmModel`).
        theta: Joint angles, shape (n,) [rad].
        linear: The linear model's rows ε_lin, shape (m, k) [m, rad].
        nonlinear: The nonlinear rows ε_nl, shape (m, k) [m, rad].
        linear_joints: The linear model's joint deflections Δθ_lin, shape (n,) [rad, m]
            (None: rigid joints).
        nonlinear_joints: The nonlinear model's Δθ_nl, shape (n,) [rad, m].

    Returns:
        e = |p(θ, ε_lin, Δθ_lin) − p(θ, ε_nl, Δθ_nl)| / |p(θ, ε_nl, Δθ_nl) − p(θ, 0, 0)|
        (0 where neither moves the tip), and the index of the link whose own nonlinear
        rows move the tip the most from p(θ, ε_lin, Δθ_lin).
    """
    fk = arm.forward_kinematics  # type: ignore[attr-defined]
    p_lin = fk(theta, linear, joint_deflection=linear_joints)[:3, 3]
    p_nl = fk(theta, nonlinear, joint_deflection=nonlinear_joints)[:3, 3]
    deflection = float(np.linalg.norm(p_nl - fk(theta)[:3, 3]))
    error = float(np.linalg.norm(p_lin - p_nl))
    moved = []
    for i in range(linear.shape[0]):
        rows = linear.copy()
        rows[i] = nonlinear[i]
        moved.append(
            float(np.linalg.norm(fk(theta, rows, joint_deflection=linear_joints)[:3, 3] - p_lin))
        )
    value = error / deflection if deflection > 0 else (0.0 if error == 0 else math.inf)
    return value, int(np.argmax(moved))


class LinearValidity:
    """The estimate of a beam model's linear error and its :class:`BeamRangeWarning`.

    Holds the nonlinear model at :data:`VALIDITY_SEGMENTS` segments per link of the same
    beams (built at its first use; none where the nonlinear model does not apply: mimic
    joints, or a planar link that bends out of its plane, whose estimate is then
    :func:`fallback`). Safe to call from several threads (one solve at a time); pickles
    without the solver, which is rebuilt when needed.

    Attributes:
        beam: The beam model (a :class:`~semiflex_pin.deflection.base.BeamLinks`: its
            ``segmented_beams`` builds the solver).
        segments: Segments per link of the solve.
    """

    def __init__(self, beam: BeamLinks, segments: int = VALIDITY_SEGMENTS) -> None:
        """Set up the estimate of ``beam`` (nothing is built yet).

        Args:
            beam: The beam model whose linear rows are checked.
            segments: Segments per link of the nonlinear solve.
        """
        self.beam = beam
        self.segments = int(segments)
        self._solver: SegmentedBeams | None = None
        self._unavailable = False
        self._lock = threading.Lock()

    @property
    def arm(self) -> Any:
        """The arm of the beams (an :class:`~semiflex_pin.core.ArmModel`)."""
        return self.beam.beams.arm

    def __getstate__(self) -> dict[str, object]:
        """State to pickle: without the lock and the solver (rebuilt when needed)."""
        return {"beam": self.beam, "segments": self.segments}

    def __setstate__(self, state: dict[str, Any]) -> None:
        """Restore a pickled estimate (its solver is built again at its first use)."""
        self.beam = state["beam"]
        self.segments = int(state["segments"])
        self._solver = None
        self._unavailable = False
        self._lock = threading.Lock()

    def _segmented(self) -> SegmentedBeams | None:
        """The solver, built at the first call (under the lock); None where unavailable."""
        if self._solver is None and not self._unavailable:
            model = self.arm.model
            if any(j.shortname() == "JointModelMimic" for j in model.joints):
                self._unavailable = True  # Pinocchio's gravity derivatives refuse them
            else:
                try:
                    self._solver = self.beam.segmented_beams(self.segments)
                except InvalidOptionError:  # a planar link bending out of its plane
                    self._unavailable = True
        return self._solver

    def estimate(
        self,
        theta: np.ndarray,
        payload: float | Payload,
        loads: Sequence[Wrench],
        rows: np.ndarray,
        joints: np.ndarray | None,
        fallback: float,
    ) -> tuple[float, int | None]:
        """The estimated error e (module docstring) at one checked configuration.

        Args:
            theta: Joint angles, shape (n,) [rad].
            payload: Mass hanging at the tip frame [kg], or a Payload.
            loads: The wrenches there (one row each).
            rows: The linear model's rows there, shape (m, k) [m, rad].
            joints: Its joint deflections Δθ, shape (n,) [rad, m] (None: rigid joints).
            fallback: The estimate where no solve is possible (:func:`fallback`).

        Returns:
            (e, link): e [-] (inf where the nonlinear model finds no stable equilibrium:
            buckling or a load too large), and the index of the link most to blame (None
            where there was no solve).
        """
        with self._lock:
            solver = self._segmented()
        if solver is None:
            return fallback, None
        gravity = self.arm.model.gravity.linear.copy()
        small = [
            Wrench(w.frame, LINEAR_SCALE * w.force, LINEAR_SCALE * w.torque, w.expressed)
            for w in loads
        ]
        try:
            eq = solver.equilibrium(theta, payload, loads, gravity)
            eq0 = solver.equilibrium(theta, payload, small, LINEAR_SCALE * gravity)
        except ConvergenceError:
            return math.inf, None
        except InvalidOptionError:  # a wrench at a frame the segmented model does not have
            return fallback, None
        # the segmented model's nonlinear correction, added to the linear rows
        nonlinear = rows + solver.rows(eq.z) - solver.rows(eq0.z) / LINEAR_SCALE
        nonlinear_joints = (
            None
            if joints is None
            else joints + eq.joint_deflection - eq0.joint_deflection / LINEAR_SCALE
        )
        return tip_error(self.arm, theta, rows, nonlinear, joints, nonlinear_joints)

    def warn(
        self,
        count: int,
        index: np.ndarray,
        terms: np.ndarray,
        thetas: np.ndarray,
        masses: np.ndarray,
        rows: np.ndarray,
        joints: np.ndarray | None,
        body: Payload | None,
        loads: Sequence[Wrench],
    ) -> None:
        """One BeamRangeWarning where the estimate exceeds the limit, among flagged rows.

        The configurations flagged by the cheap bound are solved, the largest bounds
        first, at most :data:`MAX_CHECKS` of them. The warning names the first caller
        outside semiflex_pin (``arm.tip_position``, ``solve_ik``, ... pass it on), as
        Python 3.12's ``skip_file_prefixes`` would.

        Args:
            count: N, the configurations of the call.
            index: (F,) their row numbers in the call of the flagged configurations.
            terms: (F, m) each link's term of the bound (their sum is the bound; names the
                link where no solve does).
            thetas: (F, n) their joint angles [rad].
            masses: (F,) their payload masses [kg].
            rows: (F, m, k) their linear rows [m, rad].
            joints: (F, n) their linear joint deflections [rad, m] (None: rigid joints).
            body: The payload body of the call (None: point masses of ``masses``).
            loads: The wrenches of the call (rows per configuration of the whole call).
        """
        bounds = terms.sum(axis=1)
        log = getattr(_DEFERRED, "log", None)
        if log is not None:
            a = int(np.argmax(bounds))
            log.append(
                f"link {self.arm.flexible_links[int(np.argmax(terms[a]))]!r} may bend "
                f"beyond the range of the linear beam model: its bound {bounds[a]:.2g} passes "
                f"the limit {BEAM_RANGE_LIMIT:g} (not measured: deferred_check)"
            )
            return
        order = np.argsort(-bounds, kind="stable")[:MAX_CHECKS]
        found: list[tuple[float, int, int]] = []  # (estimate, flagged row, link)
        for a in sorted(order.tolist()):
            e, link = self.estimate(
                thetas[a],
                float(masses[a]) if body is None else body,
                [w.row(int(index[a])) for w in loads],
                rows[a],
                None if joints is None else joints[a],
                fallback(terms[a]),
            )
            if e > BEAM_RANGE_LIMIT:
                found.append((e, a, int(np.argmax(terms[a])) if link is None else link))
        if not found:
            return
        worst, a, link = max(found, key=lambda f: f[0])
        row = int(index[a])
        name = self.arm.flexible_links[link]
        load = f"payload {masses[a]:.6g} kg" if body is None else f"payload {body!r}"
        if loads:
            load += f", loads [{', '.join(repr(w.row(row)) for w in loads)}]"
        where = f"theta = [{', '.join(f'{t:.3g}' for t in thetas[a])}] rad, {load}"
        unchecked = len(bounds) - len(order)
        many = f" in {len(found)} of {count} configurations" if count > 1 else ""
        if unchecked:
            many += f" (and {unchecked} more that the bound flags, not checked)"
        worst_at = f", the worst at row {row}:" if count > 1 else " at"
        what = (
            f"estimated tip error {100 * worst:.2g} % of the tip deflection (limit "
            f"{100 * BEAM_RANGE_LIMIT:g} %)"
            if math.isfinite(worst)
            else "the bent arm has no stable equilibrium near it (buckling, or a load too large)"
        )
        warnings.warn(
            f"link {name!r} bends beyond the range of the linear beam model{many}: {what}"
            f"{worst_at} {where}; {BEAM_RANGE_ADVICE}",
            BeamRangeWarning,
            stacklevel=outside_stacklevel(),
        )
