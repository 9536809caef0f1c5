"""The IK solver: the residual of a target and Levenberg–Marquardt on the total Jacobian.

:class:`Problem` is the residual r(θ, ε) of one target and its partials; :class:`Solver`
runs the one iteration loop (the 2R specialisation inside it); a :class:`Run` is its
outcome.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..core import Payload, Wrench
from ..deflection.newton import LOOSE_TOLERANCE
from ..deflection.nonlinear import Equilibrium, SegmentedBeams
from ..exceptions import NonFiniteError
from ..kinematics.jacobians import (
    JacobianData,
    exact_terms,
    jacobian_data,
    linearized_terms,
    pose_jacobian_rows,
)
from .targets import Geometry, Target

if TYPE_CHECKING:
    from ..core import ArmModel, DeflectionProvider

__all__ = [
    "MAX_STEP",
    "SECANT_CONTRACTION",
    "SINGULAR_RATIO",
    "STALL_ITERATIONS",
    "STATIONARY_COSINE",
    "Problem",
    "Run",
    "Solver",
    "singular_ratio",
    "surely_regular",
]

#: A Jacobian whose smallest/largest singular value is below this is reported as singular.
SINGULAR_RATIO = 1e-7

#: Largest joint step of one iteration [rad] (a trust region; prismatic joints: [m]).
MAX_STEP = 0.5

#: |Jᵀr| ≤ this · |J|·|r|: the residual is orthogonal to every feasible motion (stalled).
STATIONARY_COSINE = 1e-6

#: Consecutive iterations that shrink |r| by less than 10 % before a run counts as stalled.
STALL_ITERATIONS = 20

#: A compensated step that shrinks |r| by less than this factor starts the secant updates
#: of D ≈ dε/dθ (Broyden's rule); before it D = 0 (see :class:`Solver`).
SECANT_CONTRACTION = 1e-2


# ---------------------------------------------------------------------- residuals
def _polar(R: np.ndarray) -> np.ndarray:
    U, _, Vt = np.linalg.svd(R)
    Q = U @ Vt
    if np.linalg.det(Q) < 0:
        U[:, -1] = -U[:, -1]
        Q = U @ Vt
    return Q


_EYE3 = np.eye(3)
_EYE3.flags.writeable = False


@dataclass(frozen=True)
class _PlanarConstants:
    """The constant parts of a planar residual r = B·(p − target), per arm and basis B.

    The total Jacobian of the 2R specialisation is BR0·J[:3]·P with P (nv, n) the identity
    on θ's columns and dε/dθ on ε's (q and v indices equal); ``P0`` is its start.
    """

    basis: NDArray[np.float64]
    BR0: NDArray[np.float64]
    base_offset: NDArray[np.float64]
    cols: NDArray[np.intp]
    P0: NDArray[np.float64]
    BR0_rows: list[list[float]]
    unrotated: bool

    @classmethod
    def of(cls, arm: ArmModel, kin: JacobianData, B: NDArray[np.float64]) -> _PlanarConstants:
        """The constants of basis ``B`` (d, 3) on ``arm``."""
        n = len(arm.joint_names)
        BR0 = B @ kin.R0
        P0 = np.zeros((arm.model.nv, n))
        P0[kin.theta_v, np.arange(n)] = 1.0
        return cls(
            basis=B,
            BR0=BR0,
            base_offset=B @ kin.base_inv.translation,
            cols=np.concatenate([kin.theta_v, kin.defl_v]),
            P0=P0,
            BR0_rows=BR0.tolist(),
            unrotated=BR0.shape == (3, 3) and bool((BR0 == _EYE3).all()),
        )


class Problem:
    """Residual r(θ, ε) and its partials ∂r/∂θ, ∂r/∂ε for one target and one kinematics.

    Position targets: r = the in-plane coordinates of p − target (2,) for a planar arm,
    p − target (3,) otherwise (``basis`` the identity). Pose targets:
    r = (p − p_target, w·log3(R_targetᵀ·R)) (6,), w the orientation weight [m/rad], R
    replaced by its orthogonal polar factor for the linearised model.

    With compliant joints (``joints``), the deflection state is s = (ε flattened, Δθ)
    (m·k + n,): the joints sit at θ + Δθ, r(θ, s) = r₀(θ + Δθ, ε), ∂r/∂θ = ∂r₀/∂θ and
    ∂r/∂s = (∂r₀/∂ε, ∂r₀/∂θ), both at θ + Δθ. The solver treats s as it treats ε.
    """

    def __init__(
        self,
        arm: ArmModel,
        geo: Geometry,
        target: Target,
        linearized: bool,
        basis: np.ndarray | None = None,
        weight: float = 1.0,
        joints: bool = False,
    ) -> None:
        self.arm = arm
        self.kin = kin = geo.kin if geo.kin is not None else jacobian_data(arm)
        self.fid = arm.layout.tip_frame_id
        self.linearized = linearized
        self.target = target
        self.planar = target.rotation is None
        self.n = len(arm.joint_names)
        self.weight = weight
        if not self.planar:
            self.rows = 6
        else:
            self.rows = 2 if basis is None else basis.shape[0]
        # θ is q when no joint is continuous (no cos/sin pairs): the lean path applies
        #: The thread's Pinocchio data of the arm (None: a large model, without one).
        self.data = data = arm.thread_data()
        self.lean = self.planar and not linearized and not geo.continuous and data is not None
        layout = arm.layout
        self.q0 = layout.neutral
        self.theta_q, self.defl_q = layout.theta_q_indices, layout.deflection_q_indices
        #: The configuration of :meth:`terms` (its lean path), made at its first call.
        self._q: np.ndarray | None = None
        #: The deflection state holds the joint deflection Δθ after ε (see the class docstring).
        self.joints = joints
        self.shape = arm.deflection_shape
        self.size = self.shape[0] * self.shape[1]
        #: Planar targets: the (d, 3) basis of the residual rows (in-plane, or all of p).
        self.basis: NDArray[np.float64] = _EYE3
        self.unrotated = False
        if self.planar:
            B = geo.basis if basis is None else basis  # (2, 3) in-plane; (3, 3): all of p
            const = geo.lean.get(0 if basis is None else B.tobytes())
            if const is None:
                const = _PlanarConstants.of(arm, kin, B)
                geo.lean[0 if basis is None else B.tobytes()] = const
            self.basis, self.BR0, self.cols = const.basis, const.BR0, const.cols
            self.P0, self.BR0_rows = const.P0, const.BR0_rows
            #: B·R0 is the identity (a position target of an arm based in the world frame):
            #: the rows and the residual need no product with it.
            self.unrotated = const.unrotated
            self.offset = const.base_offset - B.dot(target.position)
            self.offset_rows = self.offset.tolist()
            if data is not None:
                #: The tip's position, a numpy view of the thread's Data (the IK tests compare
                #: every solution with an independent FK: a binding that returned copies fails).
                #: The view of the arm's own Data (its builder thread's) is made once.
                owner = geo.lean.get("tip view")
                if owner is not None and owner[0] is data:
                    self.translation = owner[1]
                else:
                    self.translation = data.oMf[self.fid].translation
                    if owner is None and data is arm.data:
                        geo.lean["tip view"] = (data, self.translation)
        self._last = np.zeros(3)

    def split(self, state: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """ε (m, k) and Δθ (n,) of a deflection state (Δθ None without compliant joints)."""
        if not self.joints:
            return state, None
        return state[: self.size].reshape(self.shape), state[self.size :]

    def __call__(
        self, theta: np.ndarray, eps: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The residual r (d,) and its partials ∂r/∂θ (d, n), ∂r/∂ε (d, m·k).

        With compliant joints ``eps`` is the state s and the last partial ∂r/∂s (d, m·k + n).
        """
        if self.joints:
            deflection, dtheta = eps[: self.size].reshape(self.shape), eps[self.size :]
            r, Jt, Je = self.terms(theta + dtheta, deflection)
            return r, Jt, np.hstack([Je, Jt])
        return self.terms(theta, eps)

    def terms(
        self, theta: np.ndarray, eps: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The residual and its partials at the joint positions ``theta`` and ε (m, k)."""
        arm, kin = self.arm, self.kin
        if self.lean:  # few numpy calls: the reference arm's hot loop
            q = self._q  # overwritten at θ and ε, the only entries that change
            if q is None:
                q = self._q = self.q0.copy()
            q[self.theta_q] = theta
            q[self.defl_q] = eps
            J = pin.computeFrameJacobian(arm.model, self.data, q, self.fid, pin.LOCAL_WORLD_ALIGNED)
            pw = self.translation  # the view of the data's oMf[fid]: the call's tip
            self._last = pw.copy()
            Jp = J[:3].take(self.cols, axis=1)
            n = self.n
            if self.unrotated:  # B·R0 = I: the products with it are exact copies
                return self._last + self.offset, Jp[:, :n], Jp[:, n:]
            Jp = self.BR0.dot(Jp)
            return self.BR0.dot(pw) + self.offset, Jp[:, :n], Jp[:, n:]
        if self.linearized:
            T, dth, dde = linearized_terms(arm, kin, theta, eps, self.fid)
            p, R = T[:3, 3], T[:3, :3]
            Jt, Je = pose_jacobian_rows(T, dth), pose_jacobian_rows(T, dde)
        else:
            p, R, Jt, Je = exact_terms(arm, kin, theta, eps, self.fid)
        self._last = np.array(p, dtype=float)
        if self.planar:
            return (
                self.basis.dot(p) - self.basis.dot(self.target.position),
                self.basis.dot(Jt[:3]),
                self.basis.dot(Je[:3]),
            )
        Q = _polar(R) if self.linearized else R
        assert self.target.rotation is not None  # a pose target
        E = self.target.rotation.T.dot(Q)
        L = pin.Jlog3(E).dot(Q.T)
        w = self.weight
        L *= w
        r = np.concatenate([p - self.target.position, w * pin.log3(E)])
        return r, np.vstack([Jt[:3], L.dot(Jt[3:])]), np.vstack([Je[:3], L.dot(Je[3:])])

    def lean_terms(self, theta: np.ndarray, eps: np.ndarray) -> tuple:
        """The fast 2R path's evaluation: q, r as floats, tip (world) as floats, J[:3].

        ``J`` is Pinocchio's frame Jacobian in the world (LOCAL_WORLD_ALIGNED), all of q's
        columns; ``r = BR0·p + offset`` as in :meth:`__call__`. With compliant joints
        ``eps`` is the state s, and q holds θ + Δθ.
        """
        q = self.q0.copy()
        if self.joints:
            q[self.theta_q] = theta + eps[self.size :]
            q[self.defl_q] = eps[: self.size].reshape(self.shape)
        else:
            q[self.theta_q] = theta
            q[self.defl_q] = eps
        J = pin.computeFrameJacobian(
            self.arm.model, self.data, q, self.fid, pin.LOCAL_WORLD_ALIGNED
        )
        p = self.translation.tolist()
        (a0, a1, a2), (b0, b1, b2) = self.BR0_rows
        o0, o1 = self.offset_rows
        r0 = a0 * p[0] + a1 * p[1] + a2 * p[2] + o0
        r1 = b0 * p[0] + b1 * p[1] + b2 * p[2] + o1
        return q, r0, r1, p, J[:3]

    def errors(self, r: np.ndarray, rr: float) -> tuple[float, float | None]:
        """Position [m] and rotation [rad] residuals of a residual vector r (rr = r·r)."""
        if self.planar:
            return math.sqrt(rr), None
        return math.sqrt(float(r[:3].dot(r[:3]))), math.sqrt(float(r[3:].dot(r[3:]))) / self.weight


def _step(J: np.ndarray, r: np.ndarray, lam: float) -> np.ndarray | None:
    """Levenberg–Marquardt step δ for J·δ ≈ −r; None when singular and undamped."""
    d, n = J.shape
    if lam == 0.0:
        if d == n == 2:
            (a, b), (c, e) = J.tolist()
            r0, r1 = r.tolist()
            det = a * e - b * c
            scale = abs(a * e) + abs(b * c)
            if scale == 0.0 or abs(det) <= 1e-13 * scale:
                return None
            return np.array([-(e * r0 - b * r1) / det, -(a * r1 - c * r0) / det])
        if d == n:
            s = np.linalg.svd(J, compute_uv=False)
            if s[-1] <= 1e-13 * s[0]:
                return None
            return -np.linalg.solve(J, r)
        if d == 3 and n > 3:
            step = min_norm_step(J, r)
            if step is not None:
                return step
        return -np.linalg.lstsq(J, r, rcond=None)[0]
    if d == 3 and n > 3:  # the 3×3 form of the damped system (min_norm_step)
        step = min_norm_step(J, r, lam)
        if step is not None:
            return step
    A = J.T.dot(J)
    A[np.diag_indices(n)] += lam
    return -np.linalg.solve(A, J.T.dot(r))


#: Smallest det(J·Jᵀ)/(its diagonal's product) that :func:`min_norm_step` takes (about
#: cond(J) <= 1e5); below it the SVD of ``lstsq`` gives the step.
MIN_NORM_DET = 1e-10


def min_norm_step(J: np.ndarray, r: np.ndarray, lam: float = 0.0) -> np.ndarray | None:
    """The minimum-norm δ of J·δ = −r for a (3, n) J of full row rank: −Jᵀ·(J·Jᵀ)⁻¹·r.

    The 3×3 system is solved by its cofactors on Python floats (the step of a
    position target on a redundant arm: ``lstsq``'s SVD costs 6× more). None when J·Jᵀ is
    near singular (:data:`MIN_NORM_DET`). With a damping λ > 0 it is the
    Levenberg–Marquardt step −(JᵀJ + λI)⁻¹·Jᵀr, as −Jᵀ·(J·Jᵀ + λI)⁻¹·r (the same matrix
    identity; a 3×3 system instead of an n×n one).
    """
    r0, r1, r2 = r.tolist()
    y = _min_norm_multipliers(_damped_gram(J, lam), r0, r1, r2)
    if y is None:
        return None
    step: np.ndarray = J.T.dot(np.array(y))
    return step


def _damped_gram(J: np.ndarray, lam: float) -> list[list[float]]:
    """J·Jᵀ + λI of a (3, n) J, as lists."""
    M: list[list[float]] = J.dot(J.T).tolist()
    if lam:
        M[0][0] += lam
        M[1][1] += lam
        M[2][2] += lam
    return M


def _min_norm_multipliers(
    M: list[list[float]], r0: float, r1: float, r2: float
) -> tuple[float, float, float] | None:
    """The multipliers y = −(J·Jᵀ)⁻¹·r by cofactors, M = J·Jᵀ as lists (δ = Jᵀ·y).

    None when M is near singular (:data:`MIN_NORM_DET`).
    """
    (a, b, c), (_, e, f), (_, _, i) = M
    A, B, C = e * i - f * f, c * f - b * i, b * f - c * e  # cofactors (symmetric)
    E, F, K = a * i - c * c, b * c - a * f, a * e - b * b
    det = a * A + b * B + c * C
    if not det > MIN_NORM_DET * a * e * i:  # also NaN
        return None
    # negated here: δ = Jᵀ·y without a negation of the step
    return (
        -(A * r0 + B * r1 + C * r2) / det,
        -(B * r0 + E * r1 + F * r2) / det,
        -(C * r0 + F * r1 + K * r2) / det,
    )


def _capped_min_norm(
    J: np.ndarray, r0: float, r1: float, r2: float, lam: float = 0.0
) -> list[float] | None:
    """The minimum-norm δ of a (3, n) J·δ = −r on Python floats, capped to :data:`MAX_STEP`.

    The float paths' step (:func:`min_norm_step` with :meth:`Solver._capped`, damped by
    λ); None when J·Jᵀ + λI is near singular (:data:`MIN_NORM_DET`).
    """
    y = _min_norm_multipliers(_damped_gram(J, lam), r0, r1, r2)
    if y is None:
        return None
    y0, y1, y2 = y
    a, b, c = J.tolist()
    step = [u * y0 + v * y1 + w * y2 for u, v, w in zip(a, b, c)]
    big = max(map(abs, step))
    if big > MAX_STEP:
        scale = MAX_STEP / big
        step = [x * scale for x in step]
    return step


def _damped_step(J: np.ndarray, r: np.ndarray, lam: float) -> np.ndarray:
    """:func:`_step`, with a tiny damping when the undamped system is singular."""
    step = _step(J, r, lam)
    if step is None:
        step = _step(J, r, 1e-9 * float(np.sum(J * J)) or 1e-12)
    assert step is not None
    return step


def singular_ratio(J: np.ndarray) -> float:
    """σmin/σmax of a Jacobian (closed form for 2×2)."""
    if J.shape == (2, 2):
        (a, b), (c, e) = J.tolist()
        f2 = a * a + b * b + c * c + e * e
        if f2 == 0.0:
            return 0.0
        x = abs(a * e - b * c) / f2  # = ρ/(1 + ρ²) with ρ = σmin/σmax
        return (1.0 - math.sqrt(max(1.0 - 4.0 * x * x, 0.0))) / (2.0 * x) if x > 0 else 0.0
    s = np.linalg.svd(J, compute_uv=False)
    return float(s[-1] / s[0]) if s[0] > 0 else 0.0


def _within(theta: list[float], lower: list[float], upper: list[float]) -> bool:
    """Every joint strictly within its limits (False also for a NaN)."""
    for x, lo, hi in zip(theta, lower, upper):
        if not lo < x < hi:
            return False
    return True


def surely_regular(J: np.ndarray) -> bool:
    """σmin/σmax of a (3, n >= 3) Jacobian is surely at least :data:`SINGULAR_RATIO`.

    A bound without the SVD: with λ the eigenvalues of J·Jᵀ (σ²), (σmin/σmax)² =
    λmin/λmax >= det/λmax³ >= det/trace³. False where the bound does not tell (or J has
    another shape): :func:`singular_ratio` then says.
    """
    if J.shape[0] != 3 or J.shape[1] < 3:
        return False
    (a, b, c), (_, e, f), (_, _, i) = J.dot(J.T).tolist()
    det = a * (e * i - f * f) + b * (c * f - b * i) + c * (b * f - c * e)
    trace = a + e + i
    # a margin of 4 on the bound for the rounding of det
    return det >= 4.0 * SINGULAR_RATIO**2 * trace**3 > 0.0


@dataclass
class Run:
    """State and outcome of one solver run."""

    theta: np.ndarray
    eps: np.ndarray
    J: np.ndarray
    pos: float
    rot: float | None
    tip: np.ndarray
    iterations: int = 0
    converged: bool = False
    reason: str = ""  # why it stopped off target: "iterations", "stalled", "least-squares"
    weight: float = 1.0  # orientation weight of the residual [m/rad]
    limit: int = 0  # reason "iterations": the solver's max_iterations per run

    @property
    def on_target(self) -> bool:
        """Both residuals within tolerance."""
        return self.converged and self.reason != "least-squares"

    def rank(self) -> tuple[bool, bool, float]:
        """Sort key, best first: on target, converged, then the smallest cost."""
        return (not self.on_target, not self.converged, self.cost)

    @property
    def cost(self) -> float:
        """|r|² of the weighted residual [m²]: position² + (weight·rotation)²."""
        return self.pos**2 + ((self.rot or 0.0) * self.weight) ** 2


@dataclass
class _Begun:
    """The state where the compensated float path hands over to the general iteration."""

    theta: np.ndarray
    eps: np.ndarray
    r: np.ndarray
    rr: float
    Jt: np.ndarray
    Je: np.ndarray
    run: Run
    D: np.ndarray
    prev_theta: np.ndarray | None
    prev_eps: np.ndarray | None
    slow: int
    #: The secant updates of D have begun (:data:`SECANT_CONTRACTION`).
    secant: bool


class Solver:
    """Levenberg–Marquardt on the total Jacobian ∂r/∂θ + ∂r/∂ε·D, joint limits by clipping.

    D approximates dε/dθ: zero for rigid IK; for compensated IK it starts at zero, and
    stays zero while every step shrinks |r| by :data:`SECANT_CONTRACTION` or more: each
    iteration is then a Gauss–Newton step on ∂r/∂θ at the deflected configuration, with
    one deflection-model evaluation, converging linearly at the rate |J⁺·∂r/∂ε·dε/dθ|
    (about 1e-3 on the ur5 with aluminium tubes). From the first slower or rejected step
    on, D is updated by Broyden's secant rule from the evaluations. While the second-order term of a
    step, |δ|²·reach, may exceed 1e-3 of the residual, extra Newton steps on the kinematics
    with ε ≈ ε_k + D·(θ − θ_k) refine it; they cost Pinocchio calls only. The nonlinear
    beams' equilibria give the exact dε/dθ at no new evaluation: a position target of a
    redundant arm then takes Newton's steps on the deflected tip (:meth:`_compensated_nonlinear`),
    which converge quadratically.

    Loads and compliant joints: ε comes from the deflection model with the payload (a mass
    or a Payload body) and ``loads``; when the model has compliant joints
    (``model.joint_stiffness`` not None), the deflection state is (ε, Δθ) (see
    :class:`Problem`), D approximates d(ε, Δθ)/dθ, and the total Jacobian ∂r/∂θ + ∂r/∂s·D
    is ∂r₀/∂θ·(I + dΔθ/dθ) + ∂r₀/∂ε·dε/dθ, that of :func:`~semiflex_pin.kinematics.
    total_jacobian`.

    ``least_squares`` (the target has more coordinates than the arm has joints): a point
    where the projected gradient Jᵀr of |r|² vanishes is an answer (a least-squares optimum,
    ``reason="least-squares"``) rather than a stall, slow progress alone does not stop the
    run, and D is the deflection model's own dε/dθ (``model.jacobian``, with
    ``model.joint_jacobian`` for Δθ) at every accepted θ, so that the optimum found is that
    of the deflected arm, not of a secant estimate.

    The 2R specialisation (a planar 2R arm's exact problem, θ and ε stored in q as they
    are): an iteration is an undamped Newton–Broyden step taken in Python floats with as
    few numpy calls as possible, while the step stays within the joint limits and the trust
    region, needs no inner refinement and shrinks |r|. Anything else (a rejected or clipped
    step, a singular Jacobian, the iteration limit) hands the point over to the general
    iteration of the same loop. Its total Jacobian ∂r/∂θ + ∂r/∂ε·D is BR0·J[:3]·P, P
    (nv, 2) the identity on θ's columns and D on ε's; the secant update of D is that of P
    with Δq − P·Δθ, which is zero on θ's rows (Δq there is Δθ). With compliant joints q
    holds θ + Δθ(θ): P's θ rows start at the identity, and the same update learns
    I + dΔθ/dθ there.
    """

    #: Use the 2R specialisation where it applies (off: the general iteration only).
    SPECIALISE_2R = True

    #: Use the float path of the rigid iterations of a position target of a redundant arm
    #: where it applies (:meth:`_rigid_position`; off: the general iteration only).
    SPECIALISE_POSITION = True

    def __init__(
        self,
        arm: ArmModel,
        geo: Geometry,
        problem: Problem,
        tol: float,
        rot_tol: float,
        max_iterations: int,
        deflection: DeflectionProvider | None = None,
        payload: float | Payload = 0.0,
        least_squares: bool = False,
        loads: Sequence[Wrench] = (),
    ) -> None:
        self.arm, self.geo, self.problem = arm, geo, problem
        self.least_squares = least_squares
        self.tol, self.rot_tol = tol, rot_tol
        self.max_iterations = max_iterations
        self.model = deflection
        self.payload = payload
        self.loads = tuple(loads)
        #: The deflection state holds Δθ after ε (the problem's ``joints``).
        self.joints = problem.joints
        self.shape: tuple[int, ...] = arm.deflection_shape
        if self.joints:
            self.shape = (problem.size + problem.n,)
        self.zero = np.zeros(self.shape)
        #: The nonlinear beams of the deflection model (its plain calls: no loads, no
        #: compliant joints), whose equilibria start warm from the last one solved.
        self.segmented: SegmentedBeams | None = None
        segmented = getattr(deflection, "segmented", None)
        if isinstance(segmented, SegmentedBeams) and not self.loads and not self.joints:
            self.segmented = segmented
        self._warm: Equilibrium | None = None
        self.lower, self.upper = geo.lower, geo.upper
        self.limited = geo.limited
        self._lo, self._hi = geo.lo_hi
        #: Joint limits of a 2-joint arm as ((lower1, lower2), (upper1, upper2)) floats.
        self.bounds = geo.lo_hi
        self.reach = max(geo.reach, 1e-9)
        #: D = ∂ε/∂θ evaluated at every accepted point (least squares), not Broyden-updated.
        self._exact_D = deflection is not None and least_squares
        #: A (3, n > 3) Jacobian: its undamped step is the minimum-norm one.
        self._wide = problem.rows == 3 and problem.n > 3
        prob = problem
        #: The 2R specialisation applies (see the class docstring).
        self.lean_2r = (
            self.SPECIALISE_2R
            and prob.lean
            and prob.n == 2
            and prob.basis.shape[0] == 2
            and geo.plain_q
        )

        #: A lean position target of a redundant arm (plain q, B·R0 = I): the float paths'.
        lean_position = (
            self.SPECIALISE_POSITION
            and prob.lean
            and not prob.joints
            and prob.rows == 3
            and prob.n > 3
            and prob.unrotated
            and geo.plain_q
        )
        #: Its rigid iterations take the float path (:meth:`_rigid_position`).
        self.rigid_position = lean_position and deflection is None
        #: Its compensated iterations too (:meth:`_compensated_position`): a plain
        #: deflection model (no loads, no compliant joints) and the secant D (not least
        #: squares).
        self.compensated_position = (
            lean_position and deflection is not None and not least_squares and not self.loads
        )

    def _eps(self, theta: np.ndarray) -> np.ndarray:
        """The deflection state at θ: ε (m, k), or (ε flattened, Δθ) with compliant joints."""
        if self.model is None:
            return self.zero
        payload, loads = self.payload, self.loads
        if self.joints:  # one statics for both
            eps, dtheta = self.arm.deformation(theta, payload, loads)
            return np.concatenate([eps.ravel(), dtheta])
        if loads:  # the arm's checked call: it refuses a model that takes no loads
            return self.arm.deflection(theta, payload, loads)
        segmented = self.segmented
        if segmented is not None:  # the model's call, from the last iterate's equilibrium
            self._warm = segmented.equilibrium(theta, payload, start=self._warm)
            return segmented.rows(self._warm.z)
        eps = self.model(theta, payload)
        if type(eps) is not np.ndarray or eps.shape != self.shape:
            eps = self.arm.deflection(theta, payload)  # checked: raises the model's error
        return eps  # a NaN shows in the residual: see _not_finite

    def _not_finite(self, theta: np.ndarray) -> NonFiniteError:
        """The error for a non-finite residual: the deflection model's own if it is the cause."""
        if self.model is not None:  # raises NonFiniteError for a NaN output
            self.arm.deformation(theta, self.payload, self.loads)
        return NonFiniteError(f"the tip residual is not finite at theta={theta.tolist()}")

    def _clip(self, theta: np.ndarray) -> np.ndarray:
        return np.minimum(np.maximum(theta, self.lower), self.upper)

    def _outside(self, theta: np.ndarray) -> bool:
        """Some joint beyond its limits (within them: no clip needed)."""
        if not self.limited:
            return False
        return any(x < lo or x > hi for x, lo, hi in zip(theta.tolist(), self._lo, self._hi))

    def _limited(self, theta: np.ndarray) -> tuple[np.ndarray, bool]:
        """θ clipped to the joint limits, and whether some joint is at a limit.

        A θ strictly within the limits is returned as it is (clipping would not change it).
        """
        if self.limited and not _within(theta.tolist(), self._lo, self._hi):
            theta = self._clip(theta)
            return theta, self._at_bound(theta)
        return theta, False

    def _at_bound(self, theta: np.ndarray) -> bool:
        if not self.limited:
            return False
        return any(x <= lo or x >= hi for x, lo, hi in zip(theta.tolist(), self._lo, self._hi))

    @staticmethod
    def _capped(step: np.ndarray) -> np.ndarray:
        big = max(map(abs, step.tolist()))
        return step * (MAX_STEP / big) if big > MAX_STEP else step

    def run(self, theta: np.ndarray) -> Run:
        """Solve from ``theta``; the run says whether it converged and why not.

        One loop: each iteration is a Levenberg–Marquardt step (undamped while it lowers
        |r|); for a planar 2R arm the 2R specialisation (:meth:`_run_2r`) takes it while it
        applies, and hands its point over to the general iteration (:meth:`_iterate`) where
        it does not.
        """
        theta = np.array(theta, dtype=float)
        within = not self.limited or _within(theta.tolist(), self._lo, self._hi)
        if not within and self._outside(theta):
            theta = self._clip(theta)
        handed = self._run_2r(theta) if self.lean_2r else None
        if isinstance(handed, Run):
            return handed
        if handed is not None:
            theta, iterations = handed
            return self._iterate(theta, iterations, 0, True)
        iterations = slow = 0
        if self.compensated_position and within:
            if self.segmented is not None:
                begun = self._compensated_nonlinear(theta)
            else:
                begun = self._compensated_position(theta)
            if isinstance(begun, Run):
                return begun
            return self._iterate(begun.theta, begun.run.iterations, begun.slow, False, begun)
        lam = 0.0
        if self.rigid_position and within:
            fast = self._rigid_position(theta)
            if isinstance(fast, Run):
                return fast
            theta, iterations, slow, lam = fast
        return self._iterate(theta, iterations, slow, not within, lam=lam)

    def _run_2r(self, theta: np.ndarray) -> Run | tuple[np.ndarray, int] | None:
        """The 2R specialisation: undamped Newton–Broyden steps in floats from ``theta``.

        Returns:
            The converged run; or the point (θ, iterations) it hands over to the general
            iteration (a big, clipped or singular step, one that does not lower |r|, or the
            iteration limit); None for a non-finite start (the general iteration says why).
        """
        prob, tol2, reach, comp = (
            self.problem,
            self.tol * self.tol,
            self.reach,
            self.model is not None,
        )
        eps = self._eps(theta)
        q, r0, r1, tip, J3 = prob.lean_terms(theta, eps)
        rr = r0 * r0 + r1 * r1
        if not math.isfinite(rr):
            return None
        BR0 = prob.BR0
        (lo1, lo2), (hi1, hi2) = self.bounds
        P = prob.P0.copy()
        J = BR0.dot(J3.dot(P))
        dq: np.ndarray | None = None
        moved = (0.0, 0.0)  # the last step Δθ
        iterations = 0
        while True:
            if rr <= tol2:
                prob._last = np.array(tip)
                return Run(
                    theta, eps, J, math.sqrt(rr), None, prob._last, iterations, converged=True
                )
            if iterations >= self.max_iterations:
                return theta, iterations
            if iterations:
                if dq is not None:  # Broyden's rule on P (see the class docstring)
                    dth = np.array(moved)
                    P += np.multiply.outer(dq - P.dot(dth), dth / (moved[0] ** 2 + moved[1] ** 2))
                J = BR0.dot(J3.dot(P))  # the total Jacobian at θ
            (a, b), (c, e) = J.tolist()
            det = a * e - b * c
            if not abs(det) > 1e-9 * (abs(a * e) + abs(b * c)):
                return theta, iterations
            s0 = (b * r1 - e * r0) / det
            s1 = (c * r0 - a * r1) / det
            t0, t1 = theta.tolist()
            n0, n1 = t0 + s0, t1 + s1
            if (  # a big or clipped step: the damped iteration
                max(abs(s0), abs(s1)) > MAX_STEP
                or not (lo1 <= n0 <= hi1 and lo2 <= n1 <= hi2)
                or (comp and (s0 * s0 + s1 * s1) * reach > 1e-3 * math.sqrt(rr))
            ):
                return theta, iterations
            new = np.array([n0, n1])
            iterations += 1
            eps_new = self._eps(new) if comp else eps
            q_new, n_r0, n_r1, n_tip, n_J3 = prob.lean_terms(new, eps_new)
            rr_new = n_r0 * n_r0 + n_r1 * n_r1
            if not rr_new < rr:  # also NaN: the general iteration sees it
                return theta, iterations
            if comp:
                dq, moved = q_new - q, (n0 - t0, n1 - t1)
            theta, eps, q, rr, tip, J3 = new, eps_new, q_new, rr_new, n_tip, n_J3
            r0, r1 = n_r0, n_r1

    def _iterate(
        self,
        theta: np.ndarray,
        iterations: int,
        slow: int,
        check_bound: bool,
        begun: _Begun | None = None,
        lam: float = 0.0,
    ) -> Run:
        """The general iteration: damped Levenberg–Marquardt steps from ``theta``.

        Args:
            theta: The start [rad].
            iterations: Iterations already taken (by the 2R specialisation or the rigid
                position's fast path).
            slow: Consecutive steps so far that lowered |r| by less than 10 %.
            check_bound: Whether the start may be at a joint limit.
            begun: The state of the compensated float path where it hands over
                (:meth:`_compensated_position`), which this iteration continues; None:
                a start at ``theta``.
            lam: The damping λ of the first step (where the rigid float path hands over).
        """
        prob, comp, exact_D = self.problem, self.model is not None, self._exact_D
        prev_theta: np.ndarray | None = None
        prev_eps: np.ndarray | None = None
        secant = False  # the secant updates of D have begun (see the class docstring)
        if begun is None:
            theta, eps, r, rr, Jt, Je, pos, rot, run, D = self._start(theta, iterations)
        else:
            secant = begun.secant
            theta, eps, r, rr, Jt, Je = (
                begun.theta,
                begun.eps,
                begun.r,
                begun.rr,
                begun.Jt,
                begun.Je,
            )
            run, D, prev_theta, prev_eps = begun.run, begun.D, begun.prev_theta, begun.prev_eps
            pos, rot = run.pos, run.rot
        at_bound = check_bound and self._at_bound(theta)
        evaluate = prob if prob.joints else prob.terms
        planar, wide = prob.planar, self._wide
        while True:
            if self._finished(run, pos, rot):
                return run
            if comp and (secant or exact_D):
                if prev_theta is not None and not exact_D:
                    self._broyden(D, theta - prev_theta, (eps - prev_eps).ravel())
                J = Jt + Je.dot(D)
            else:  # rigid, or D = 0: Jt + Je·D is Jt
                J = Jt
            run.J = J
            if slow or lam > 0.0:
                if self._gradient_vanishes(J, r, rr, theta, at_bound):
                    return self._stopped(run)
                if slow >= STALL_ITERATIONS and not self.least_squares:
                    run.reason = "stalled"
                    return run
            # the undamped step of a (3, n > 3) Jacobian within the limits: its minimum-norm
            # solution (what _bounded_step gives, without its dispatch)
            step = min_norm_step(J, r) if wide and lam == 0.0 and not at_bound else None
            if step is None:
                step = self._bounded_step(J, r, lam, theta, at_bound)
            new, at_bound_new = self._limited(theta + self._capped(step))
            inner_ok = True
            if comp:
                new, inner_ok = self._inner(theta, new, eps, Je, D, rr, lam)
            run.iterations += 1
            eps_new = self._eps(new) if comp else eps
            r_new, Jt_new, Je_new = evaluate(new, eps_new)
            rr_new = float(r_new.dot(r_new))
            if not math.isfinite(rr_new):
                raise self._not_finite(new)
            if inner_ok and rr_new < rr:
                slow = slow + 1 if rr_new > 0.81 * rr else 0  # |r| down by less than 10 %
                secant = secant or (comp and rr_new > SECANT_CONTRACTION**2 * rr)
                prev_theta, prev_eps = theta, eps
                theta, eps, r, rr, Jt, Je = new, eps_new, r_new, rr_new, Jt_new, Je_new
                pos, rot = (math.sqrt(rr), None) if planar else prob.errors(r, rr)
                run.theta, run.eps, run.pos, run.rot, run.tip = theta, eps, pos, rot, prob._last
                at_bound = at_bound_new
                if exact_D:
                    D = self._model_jacobian(theta)
                lam = 0.0 if lam < 1e-12 else lam * 0.1
                continue
            # rejected: more damping from the same point; the evaluation still teaches D
            if comp and not exact_D:
                secant = True
                self._broyden(D, new - theta, (eps_new - eps).ravel())
            scale = float(np.sum(J * J)) or 1.0
            lam = max(10.0 * lam, 1e-6 * scale)
            if lam > 1e8 * scale:  # no step lowers |r|: a (numerical) local minimum
                return self._stopped(run)

    def _finished(self, run: Run, pos: float, rot: float | None) -> bool:
        """Whether the run ends here: converged, or at the iteration limit (said in ``run``)."""
        if pos <= self.tol and (rot is None or rot <= self.rot_tol):
            run.converged = True
            return True
        if run.iterations >= self.max_iterations:
            run.reason = "iterations"
            run.limit = self.max_iterations
            return True
        return False

    def _float_step(
        self, J: np.ndarray, r0: float, r1: float, r2: float, th: list[float], lam: float = 0.0
    ) -> tuple[list[float], list[float]] | None:
        """The float paths' move: θ + δ and δ, the capped minimum-norm step of a (3, n) J.

        :func:`_capped_min_norm` (damped by λ) from θ (``th``); None where J·Jᵀ + λI is
        near singular or θ + δ is not strictly within the joint limits (the general
        iteration then takes the step from θ).
        """
        step = _capped_min_norm(J, r0, r1, r2, lam)
        if step is None:
            return None
        new = [x + d for x, d in zip(th, step)]
        if self.limited and not _within(new, self._lo, self._hi):
            return None
        return new, step

    def _rigid_position(self, theta: np.ndarray) -> Run | tuple[np.ndarray, int, int, float]:
        """The rigid iterations of a position target of a redundant arm, on Python floats.

        The general iteration's Levenberg–Marquardt steps (the minimum-norm step of the
        (3, n > 3) Jacobian, damped by λ after a rejected step, capped to
        :data:`MAX_STEP`; its stationary-gradient and stall tests) with one Pinocchio call
        and few numpy calls each, while they stay strictly within the joint limits. A step
        that leaves them, a singular J·Jᵀ + λI or a non-finite residual hands the point
        over to the general iteration, which takes the same step from it (:meth:`run`).

        Returns:
            The finished run (converged, or stopped: stalled), or the hand-over: θ, the
            iterations made, the count of slow iterations (|r| down by less than 10 %)
            and the damping λ.
        """
        prob = self.problem
        model, data, fid = self.arm.model, prob.data, prob.fid
        q, theta_q, cols = prob._q, prob.theta_q, prob.kin.theta_v
        if q is None:
            q = prob._q = prob.q0.copy()
        q[prob.defl_q] = self.zero
        o0, o1, o2 = prob.offset_rows
        tip = prob.translation  # the view of the data's tip translation
        tol, top = self.tol, self.max_iterations
        th = theta.tolist()
        q[theta_q] = theta
        J = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
        J3 = J[:3].take(cols, axis=1)
        p = tip.tolist()
        r0, r1, r2 = p[0] + o0, p[1] + o1, p[2] + o2
        rr = r0 * r0 + r1 * r1 + r2 * r2
        J_run = J3  # the run's J: that of the iterate before the last step (general loop)
        iterations = slow = 0
        lam = 0.0
        while True:
            if not math.isfinite(rr):
                break
            if math.sqrt(rr) <= tol:
                return self._float_run(th, J_run, rr, p, iterations, True)
            if iterations >= top:
                break
            if slow or lam > 0.0:  # the general iteration's stationarity and stall tests
                a, b, c = J3.tolist()
                g = [u * r0 + v * r1 + w * r2 for u, v, w in zip(a, b, c)]
                jj = sum([x * x for x in a]) + sum([x * x for x in b]) + sum([x * x for x in c])
                if sum([x * x for x in g]) <= (STATIONARY_COSINE**2) * jj * rr or (
                    slow >= STALL_ITERATIONS
                ):
                    return self._float_run(th, J3, rr, p, iterations, False)
            moved = self._float_step(J3, r0, r1, r2, th, lam)
            if moved is None:
                break  # singular, clipped or at a limit: the general iteration
            new = moved[0]
            q[theta_q] = new
            J = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
            p_new = tip.tolist()
            n0, n1, n2 = p_new[0] + o0, p_new[1] + o1, p_new[2] + o2
            rr_new = n0 * n0 + n1 * n1 + n2 * n2
            if not math.isfinite(rr_new):
                break  # the general iteration says why
            iterations += 1
            if not rr_new < rr:  # rejected: more damping from the same point
                a, b, c = J3.tolist()
                scale = sum([x * x for x in a]) + sum([x * x for x in b]) + sum([x * x for x in c])
                scale = scale or 1.0
                lam = max(10.0 * lam, 1e-6 * scale)
                if lam > 1e8 * scale:  # no step lowers |r|: a (numerical) local minimum
                    return self._float_run(th, J3, rr, p, iterations, False)
                continue
            slow = slow + 1 if rr_new > 0.81 * rr else 0
            J_run, J3 = J3, J[:3].take(cols, axis=1)
            th, p, r0, r1, r2, rr = new, p_new, n0, n1, n2, rr_new
            lam = 0.0 if lam < 1e-12 else lam * 0.1
        return np.array(th), iterations, slow, lam

    def _float_run(
        self, th: list[float], J: np.ndarray, rr: float, p: list[float], iterations: int, done: bool
    ) -> Run:
        """The run where the rigid float path ends: converged (``done``), else stopped."""
        prob = self.problem
        prob._last = np.array(p)
        run = Run(np.array(th), self.zero, J, math.sqrt(rr), None, prob._last)
        run.iterations, run.weight = iterations, prob.weight
        if done:
            run.converged = True
            return run
        return self._stopped(run)

    def _compensated_position(self, theta: np.ndarray) -> Run | _Begun:
        """The compensated iterations of a position target of a redundant arm, lean.

        The general iteration's undamped steps while D = 0 (the minimum-norm step of
        ∂r/∂θ at the deflected configuration, capped to :data:`MAX_STEP`; see
        :class:`Solver`), with one deflection-model call and one Pinocchio call each and
        the step on Python floats, while they stay strictly within the joint limits, need
        no inner refinement (:meth:`_inner`), lower |r| by 10 % or more and by
        :data:`SECANT_CONTRACTION` or more. Anything else hands the state over to the
        general iteration, which takes it from there (:meth:`run`): before the step that
        does not apply, or after the step that starts the secant updates or is slow.

        Returns:
            The converged run, or the state the general iteration continues from.
        """
        prob, model, data, fid = self.problem, self.arm.model, self.problem.data, self.problem.fid
        q, theta_q, defl_q, cols, n = prob._q, prob.theta_q, prob.defl_q, prob.cols, prob.n
        if q is None:
            q = prob._q = prob.q0.copy()
        o0, o1, o2 = prob.offset_rows
        tip = prob.translation  # the view of the data's tip translation
        tol, top, reach = self.tol, self.max_iterations, self.reach
        contraction = SECANT_CONTRACTION**2
        eps = self._eps(theta)
        q[theta_q] = theta
        q[defl_q] = eps
        Jp = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)[:3].take(
            cols, axis=1
        )
        Jt = Jp[:, :n]
        p = tip.tolist()
        r0, r1, r2 = p[0] + o0, p[1] + o1, p[2] + o2
        rr = r0 * r0 + r1 * r1 + r2 * r2
        if not math.isfinite(rr):
            raise self._not_finite(theta)
        run = Run(theta, eps, Jt, math.sqrt(rr), None, prob._last, weight=prob.weight)
        prev_theta = prev_eps = None
        slow = secant = False
        while True:
            if run.pos <= tol:
                run.converged = True
                prob._last = run.tip = np.array(p)
                return run
            if slow or secant or run.iterations >= top:
                break
            moved = self._float_step(Jt, r0, r1, r2, theta.tolist())  # D = 0: J is Jt
            if moved is None:
                break  # singular, clipped or at a limit: the general iteration
            new_th, step = moved
            if sum([x * x for x in step]) * reach > 1e-3 * run.pos:
                # the second-order term may exceed 1e-3 of |r|: _inner's test, the residual
                # at ε_k + D·(θ − θ_k) = ε_k, and its refinement left to the general
                # iteration where that is not small enough
                q[theta_q] = new_th
                q[defl_q] = eps
                pin.forwardKinematics(model, data, q)
                pin.updateFramePlacement(model, data, fid)
                m0, m1, m2 = tip.tolist()
                m0, m1, m2 = m0 + o0, m1 + o1, m2 + o2
                if not math.sqrt(m0 * m0 + m1 * m1 + m2 * m2) <= max(0.1 * tol, 1e-3 * run.pos):
                    break
            run.J = Jt
            new = np.array(new_th)
            eps_new = self._eps(new)
            q[theta_q] = new_th
            q[defl_q] = eps_new
            J = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
            p_new = tip.tolist()
            n0, n1, n2 = p_new[0] + o0, p_new[1] + o1, p_new[2] + o2
            rr_new = n0 * n0 + n1 * n1 + n2 * n2
            if not math.isfinite(rr_new):
                raise self._not_finite(new)
            if not rr_new < rr:  # rejected: the general iteration damps the step
                break
            run.iterations += 1
            slow = rr_new > 0.81 * rr  # |r| down by less than 10 %
            secant = rr_new > contraction * rr
            prev_theta, prev_eps = theta, eps
            Jp = J[:3].take(cols, axis=1)
            theta, eps, Jt, p = new, eps_new, Jp[:, :n], p_new
            r0, r1, r2, rr = n0, n1, n2, rr_new
            run.theta, run.eps, run.pos = theta, eps, math.sqrt(rr)
        prob._last = run.tip = np.array(p)
        D = np.zeros((self.zero.size, n))
        r = np.array([r0, r1, r2])
        return _Begun(
            theta, eps, r, rr, Jt, Jp[:, n:], run, D, prev_theta, prev_eps, int(slow), secant
        )

    def _compensated_nonlinear(self, theta: np.ndarray) -> Run | _Begun:
        """The compensated iterations of a position target on the nonlinear beams, lean.

        Newton's method on the deflected tip: each iterate is an equilibrium of the
        segmented model (warm-started from the last and predicted to first order in θ,
        stopped at :data:`~semiflex_pin.deflection.newton.LOOSE_TOLERANCE`), whose tip and
        exact total Jacobian dp/dθ come from the segmented model
        (:meth:`~semiflex_pin.deflection.nonlinear.SegmentedBeams.tip_and_jacobian`: the
        implicit-function theorem with the tangent its solve factored), and the step is the
        minimum-norm one of that Jacobian, capped to :data:`MAX_STEP`, on Python floats:
        no deflection rows and no call on the arm's model per iterate. Once the residual is
        within ``tol``, the iterate's equilibrium is solved to Newton's full tolerance
        and the arm's FK with its rows gives the residual that decides (and the run's ε,
        Jacobian and tip). A step out of the joint limits, one that does not lower |r| or
        lowers it by less than 10 %, the iteration limit, an equilibrium without its
        tangent, or a residual on the arm's model above ``tol`` hands the state over to
        the general iteration (at the last accepted iterate, its rows and the arm's
        partials; D = 0). Equilibria without a tangent from the start (mimic joints) take
        :meth:`_compensated_position`.

        Returns:
            The converged run, or the state the general iteration continues from.
        """
        segmented = self.segmented
        assert segmented is not None
        o0, o1, o2 = self.problem.offset_rows
        tol, top, payload = self.tol, self.max_iterations, self.payload
        iterations, slow = 0, False
        warm = self._warm = segmented.equilibrium(theta, payload, tolerance=LOOSE_TOLERANCE)
        tip = segmented.tip_and_jacobian(warm)
        if tip is None:  # no tangent (mimic joints): the D = 0 path, warm from this one
            return self._compensated_position(theta)
        while tip is not None:
            (r0, r1, r2), J = (tip[0] + (o0, o1, o2)).tolist(), tip[1]
            rr = r0 * r0 + r1 * r1 + r2 * r2
            if not math.isfinite(rr):
                raise self._not_finite(theta)
            if math.sqrt(rr) <= tol:  # the arm's own residual decides
                if not warm.exact:
                    warm = self._warm = segmented.equilibrium(theta, payload, start=warm)
                return self._arm_state(theta, warm, iterations, False)
            if slow or iterations >= top:
                break
            stepped = self._float_step(J, r0, r1, r2, theta.tolist())
            if stepped is None:
                break  # singular, clipped or at a limit: the general iteration
            new = np.array(stepped[0])
            self._warm = segmented.equilibrium(new, payload, start=warm, tolerance=LOOSE_TOLERANCE)
            moved = segmented.tip_and_jacobian(self._warm)
            if moved is None:
                break
            n0, n1, n2 = (moved[0] + (o0, o1, o2)).tolist()
            rr_new = n0 * n0 + n1 * n1 + n2 * n2
            if not math.isfinite(rr_new):
                raise self._not_finite(new)
            if not rr_new < rr:  # rejected: the general iteration damps the step
                break
            iterations += 1
            slow = rr_new > 0.81 * rr  # |r| down by less than 10 %
            theta, warm, tip = new, self._warm, moved
        return self._arm_state(theta, warm, iterations, slow)

    def _arm_state(
        self, theta: np.ndarray, eq: Equilibrium, iterations: int, slow: bool
    ) -> Run | _Begun:
        """The run on the arm's model at θ and a nonlinear equilibrium.

        For :meth:`_compensated_nonlinear`: the deflection rows of ``eq``, the arm's tip
        and partials there; the converged run where the residual is within ``tol`` and
        ``eq`` met Newton's full tolerance, else the state the general iteration
        continues from (D = 0).
        """
        prob, segmented = self.problem, self.segmented
        assert segmented is not None
        eps = segmented.rows(eq.z)
        r, Jt, Je = prob.terms(theta, eps)
        rr = float(r.dot(r))
        if not math.isfinite(rr):
            raise self._not_finite(theta)
        run = Run(theta, eps, Jt, math.sqrt(rr), None, prob._last, iterations, weight=prob.weight)
        if run.pos <= self.tol and eq.exact:
            run.converged = True
            return run
        D = np.zeros((self.zero.size, theta.shape[0]))
        return _Begun(theta, eps, r, rr, Jt, Je, run, D, None, None, int(slow), False)

    def _start(self, theta: np.ndarray, iterations: int) -> tuple:
        """The general iteration's state at ``theta``: ε, r, rr, ∂r/∂θ, ∂r/∂ε, errors, run, D.

        Raises:
            NonFiniteError: A non-finite residual (the deflection model's error if it is
                the cause).
        """
        prob = self.problem
        eps = self._eps(theta)
        r, Jt, Je = prob(theta, eps)
        rr = float(r.dot(r))
        if not math.isfinite(rr):
            raise self._not_finite(theta)
        pos, rot = prob.errors(r, rr)
        run = Run(theta, eps, Jt, pos, rot, prob._last, iterations=iterations)
        run.weight = prob.weight
        D = None
        if self.model is not None and self.least_squares:
            D = self._model_jacobian(theta)
        elif self.model is not None:
            D = np.zeros((self.zero.size, theta.shape[0]))
        return theta, eps, r, rr, Jt, Je, pos, rot, run, D

    def escape(self, run: Run) -> Run:
        """A second run from across the fold along the weakest direction of the Jacobian.

        Near a fold of the tip map (a small singular value σ of J, right vector v) the
        residual along v is r(θ + s·v) ≈ r + b·s + c·s² with b = J·v small, and a solution
        can lie across the fold, where Gauss–Newton (linear in s) does not look. b and c
        come from the residual at θ ± h·v (h = 0.1 rad); the run restarts from the
        stationary point s ≠ 0 of |r + b·s + c·s²| with the least value, and the better of
        the two runs is returned.

        Args:
            run: A finished run off target.

        Returns:
            The better run (on target first, then converged, then the smaller |r|²), its
            iterations the sum of both.
        """
        prob, theta = self.problem, run.theta
        # the smallest singular value of the rows' space (a redundant arm's null space,
        # its self-motion, is no fold)
        v = np.linalg.svd(run.J)[2][min(run.J.shape) - 1]
        h = 0.1
        r0 = prob(theta, run.eps)[0]
        rp = prob(self._clip(theta + h * v), self._eps(self._clip(theta + h * v)))[0]
        rm = prob(self._clip(theta - h * v), self._eps(self._clip(theta - h * v)))[0]
        b = (rp - rm) / (2.0 * h)
        c = (rp + rm - 2.0 * r0) / (2.0 * h * h)
        # d/ds |r0 + b s + c s²|² = 0: a cubic in s
        cubic = [2 * c @ c, 3 * b @ c, b @ b + 2 * r0 @ c, r0 @ b]
        roots = [z.real for z in np.roots(cubic) if abs(z.imag) <= 1e-9 * abs(z) and abs(z) > 1e-6]
        if not roots:
            return run

        def model(z: float) -> float:
            m = r0 + b * z + c * z * z
            return float(m @ m)

        s = min(roots, key=model)  # the stationary point across the fold (not θ itself)
        other = self.run(self._clip(theta + s * v))
        other.iterations += run.iterations
        if other.rank() < run.rank():
            return other
        run.iterations = other.iterations
        return run

    def _stopped(self, run: Run) -> Run:
        """A run at a stationary point off target: a least-squares optimum or a stall."""
        if self.least_squares:
            run.converged = True
            run.reason = "least-squares"
        else:
            run.reason = "stalled"
        return run

    def _model_jacobian(self, theta: np.ndarray) -> np.ndarray:
        """dε/dθ of the deflection model at θ, flattened to (m·k, n).

        With compliant joints d(ε, Δθ)/dθ, (m·k + n, n).
        """
        model = self.model
        assert model is not None
        n = theta.shape[0]
        extra = (self.loads,) if self.loads else ()
        D = np.asarray(model.jacobian(theta, self.payload, *extra), dtype=float).reshape(-1, n)
        if self.joints:
            G = getattr(model, "joint_jacobian")(theta, self.payload, *extra)  # noqa: B009
            D = np.vstack([D, np.asarray(G, dtype=float).reshape(n, n)])
        if not np.isfinite(D).all():
            raise NonFiniteError(
                f"the deflection model's dε/dθ is not finite at theta={theta.tolist()}"
            )
        return D

    def _gradient_vanishes(
        self, J: np.ndarray, r: np.ndarray, rr: float, theta: np.ndarray, at_bound: bool
    ) -> bool:
        """A stationary point of |r|²: the projected gradient Jᵀr is ≈ 0 relative to |J|·|r|."""
        g = J.T.dot(r)
        if at_bound:
            g[((theta <= self.lower) & (g > 0)) | ((theta >= self.upper) & (g < 0))] = 0.0
        return float(g.dot(g)) <= (STATIONARY_COSINE**2) * float(np.sum(J * J)) * rr

    def _bounded_step(
        self, J: np.ndarray, r: np.ndarray, lam: float, theta: np.ndarray, at_bound: bool
    ) -> np.ndarray:
        """The LM step, with joints at a limit that it would push outwards held fixed."""
        step = _damped_step(J, r, lam)
        if not at_bound:
            return step
        n = theta.shape[0]
        free = np.ones(n, dtype=bool)
        low, high = theta <= self.lower, theta >= self.upper
        for _ in range(n):
            blocked = free & ((low & (step < 0)) | (high & (step > 0)))
            if not blocked.any():
                return step
            free &= ~blocked
            step = np.zeros(n)
            if not free.any():
                return step
            step[free] = _damped_step(J[:, free], r, lam)
        return step

    @staticmethod
    def _broyden(D: np.ndarray, dth: np.ndarray, deps: np.ndarray) -> None:
        """Broyden's secant update of D (m·k, n) in place: D·Δθ = Δε afterwards."""
        nn = float(dth.dot(dth))
        if nn > 0.0:  # the ufunc's outer product: np.outer's, without its Python wrapper
            D += np.multiply.outer(deps - D.dot(dth), dth / nn)

    def _inner(
        self,
        theta: np.ndarray,
        new: np.ndarray,
        eps: np.ndarray,
        Je: np.ndarray,
        D: np.ndarray,
        rr: float,
        lam: float,
    ) -> tuple[np.ndarray, bool]:
        """Newton steps on r(θ, ε_k + D·(θ − θ_k)) while the step is not yet linear."""
        norm0 = math.sqrt(rr)
        d = new - theta
        step_sq = float(d.dot(d))
        for _ in range(8):
            if step_sq * self.reach <= 1e-3 * norm0:
                break
            e_lin = eps + D.dot(new - theta).reshape(self.shape)
            ri, Jti, Jei = self.problem(new, e_lin)
            ni = math.sqrt(float(ri.dot(ri)))
            if not ni < norm0:
                return new, False
            if ni <= max(0.1 * self.tol, 1e-3 * norm0):
                break
            if self._at_bound(new):  # hold the joints that the outer step held
                s: np.ndarray | None = self._bounded_step(Jti + Jei.dot(D), ri, lam, new, True)
            else:
                s = _step(Jti + Jei.dot(D), ri, lam)
            if s is None:
                break
            s = self._capped(s)
            new = self._clip(new + s)
            step_sq = float(s.dot(s))
        return new, True
