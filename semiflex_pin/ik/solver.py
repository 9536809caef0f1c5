"""Inverse kinematics, rigid and deflection-compensating: θ that puts the bent tip on target."""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from ..core import LINEARIZATION_WARN_ANGLE
from ..exceptions import (
    BeamRangeWarning,
    ConvergenceError,
    InvalidOptionError,
    LinearizationWarning,
    NonFiniteError,
    ParameterError,
    SemiflexError,
    ShapeError,
    SingularityError,
    UnreachableTargetError,
)
from ..kinematics.jacobians import (
    JacobianData,
    exact_terms,
    jacobian_data,
    linearized_terms,
    pose_jacobian_rows,
)
from ..validation import as_array, check_payload, positive

if TYPE_CHECKING:
    from ..core import ArmModel

__all__ = ["IKResult", "solve_ik", "tip_error"]

#: Random restarts of the numerical rigid IK when the first start does not converge.
RESTARTS = 12

#: Seed of the restart configurations (the solver is deterministic).
RESTART_SEED = 0

#: A Jacobian whose smallest/largest singular value is below this is reported as singular.
SINGULAR_RATIO = 1e-7

#: Largest joint step of one iteration [rad] (a trust region; prismatic joints: [m]).
MAX_STEP = 0.5

#: |Jᵀr| ≤ this · |J|·|r|: the residual is orthogonal to every feasible motion (stalled).
STATIONARY_COSINE = 1e-6

#: Consecutive iterations that shrink |r| by less than 10 % before a run counts as stalled.
STALL_ITERATIONS = 20

_FLOAT64 = np.dtype(np.float64)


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


# ---------------------------------------------------------------------- arm geometry
@dataclass
class _Geometry:
    """Rigid geometry of an arm at θ = 0, ε = 0, in O0, and its joint limits."""

    lower: np.ndarray
    upper: np.ndarray
    reach: float  # upper bound of the tip's distance from joint 1's origin [m]
    planar: bool
    revolute: bool = True  # every actuated joint revolute: ``reach`` is a true bound
    normal: np.ndarray = field(default_factory=lambda: np.zeros(3))
    basis: np.ndarray = field(default_factory=lambda: np.zeros((2, 3)))  # rows e1, e2
    origin: np.ndarray = field(default_factory=lambda: np.zeros(3))  # joint 1 origin
    height: float = 0.0  # n·(tip − origin), constant for a planar arm [m]
    two_r: tuple[np.ndarray, np.ndarray, float] | None = None  # A, B (2D), sign of axis 2
    lean: dict = field(default_factory=dict)  # constants of the lean residual, per basis
    floats: tuple = ()  # the 2R geometry as Python floats, for the analytic IK
    kin: JacobianData | None = None  # the arm's Jacobian data (jacobians.jacobian_data)
    continuous: bool = False  # some actuated joint is continuous (q holds cos, sin)
    plain_q: bool = False  # θ and ε are q as they are (no continuous joint, nq = nv)
    limited: bool = False  # some joint limit is finite
    lo_hi: tuple = ()  # lower and upper limits as lists of floats
    xy_z: float | None = None  # z of the plane of motion when it is an x-y plane of O0
    flat: bool = False  # planar, and no virtual joint moves the tip across the plane


def _limits(arm: ArmModel) -> tuple[np.ndarray, np.ndarray]:
    """Joint limits of the actuated joints; ±inf for continuous joints and for lower ≥ upper."""
    model = arm.model
    lo, hi = [], []
    for name in arm.joint_names:
        joint = model.joints[model.getJointId(name)]
        if joint.nq != 1:
            lo.append(-math.inf)
            hi.append(math.inf)
            continue
        a = float(model.lowerPositionLimit[joint.idx_q])
        b = float(model.upperPositionLimit[joint.idx_q])
        if not a < b:  # e.g. lower = upper = 0 written by URDF exporters: no usable limit
            a, b = -math.inf, math.inf
        lo.append(a)
        hi.append(b)
    return np.array(lo), np.array(hi)


def _geometry(arm: ArmModel) -> _Geometry:
    """The arm's IK geometry (cached in its layout)."""
    return arm.layout.memo(("ik", "geometry"), _build_geometry, arm)


def _build_geometry(arm: ArmModel) -> _Geometry:
    model = arm.model
    layout = arm.layout
    data = model.createData()
    n = len(arm.joint_names)
    q = layout.configuration(np.zeros(n), np.zeros(arm.deflection_shape))
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    base = layout.base_inverse
    ids = [model.getJointId(name) for name in arm.joint_names]
    points = [base.act(data.oMi[j].translation) for j in ids]
    tip = base.act(data.oMf[layout.tip_frame_id].translation)
    kin = jacobian_data(arm)
    axes = [kin.R0 @ data.J[3:, kin.theta_v[a]] for a in range(n)]
    chain = [*points, tip]
    # |tip − joint 1| ≤ the sum of the rigid segments between joint origins (revolute joints)
    reach = float(sum(np.linalg.norm(b - a) for a, b in zip(chain[:-1], chain[1:])))
    lower, upper = _limits(arm)
    revolute = all(abs(np.linalg.norm(w) - 1.0) < 1e-9 for w in axes)
    geo = _Geometry(
        lower=lower, upper=upper, reach=reach, planar=False, revolute=revolute, origin=points[0]
    )
    geo.kin = kin
    geo.continuous = not layout.plain_q
    geo.plain_q = not geo.continuous and model.nq == model.nv
    geo.limited = bool(np.isfinite(lower).any() or np.isfinite(upper).any())
    geo.lo_hi = (lower.tolist(), upper.tolist())
    if n >= 2 and revolute and all(np.linalg.norm(np.cross(axes[0], w)) < 1e-9 for w in axes):
        nrm = axes[0] / np.linalg.norm(axes[0])
        if abs(nrm[2]) > 1.0 - 1e-12:
            e1, e2 = (np.eye(3)[0], np.eye(3)[1]) if nrm[2] > 0 else (np.eye(3)[1], np.eye(3)[0])
        else:
            seed = np.eye(3)[int(np.argmin(np.abs(nrm)))]
            e1 = seed - (seed @ nrm) * nrm
            e1 /= np.linalg.norm(e1)
            e2 = np.cross(nrm, e1)
        basis = np.vstack([e1, e2])
        geo.planar = True
        geo.normal = nrm
        geo.basis = basis
        geo.height = float(nrm @ (tip - points[0]))
        # every virtual joint's twist (world, at θ = 0, ε = 0) a motion of the plane: a
        # rotation about the normal or a translation along the plane; the chain then stays
        # in the plane at every θ and ε (the tip's distance across it is constant)
        twists = data.J[:, kin.defl_v]
        nw = kin.R0.T @ nrm
        geo.flat = bool(
            np.abs(nw @ twists[:3]).max(initial=0.0) <= 1e-12 * max(geo.reach, 1.0)
            and np.abs(np.cross(twists[3:].T, nw)).max(initial=0.0) <= 1e-12
        )
        if abs(nrm[2]) >= 1.0 - 1e-12:
            geo.xy_z = geo.origin[2] + geo.height * geo.normal[2]
        if n == 2:
            A = basis @ (points[1] - points[0])
            B = basis @ (tip - points[1])
            geo.two_r = (A, B, float(np.sign(axes[1] @ nrm)))
    return geo


# ---------------------------------------------------------------------- targets
@dataclass
class _Target:
    position: np.ndarray  # (3,) in O0
    rotation: np.ndarray | None  # (3, 3) in O0, pose targets only


def _fmt(v: np.ndarray) -> str:
    return "(" + ", ".join(f"{x:.6g}" for x in np.asarray(v, dtype=float).ravel()) + ")"


def _parse_target(arm: ArmModel, geo: _Geometry, target: object) -> _Target:
    if geo.planar and type(target) is np.ndarray and target.dtype is _FLOAT64:
        # plain finite positions: what the checks below return, without them
        if target.shape == (2,) and geo.xy_z is not None:
            x, y = target.tolist()
            if math.isfinite(x) and math.isfinite(y):
                return _Target(np.array([x, y, geo.xy_z]), None)
        elif target.shape == (3,) and math.isfinite(sum(target.tolist())):
            return _Target(target, None)
    is_pose = isinstance(target, pin.SE3) or np.shape(target) == (4, 4)
    if geo.planar:
        if is_pose:
            what = "a pin.SE3" if isinstance(target, pin.SE3) else "a (4, 4) pose"
            raise InvalidOptionError(
                f"a planar arm takes a position target (x, y) or (x, y, z) in O0 [m]: its "
                f"tip orientation follows from the position; got {what}"
            )
        shape = np.shape(target)
        if shape == (2,):
            if abs(geo.normal[2]) < 1.0 - 1e-12:
                raise ShapeError(
                    f"this planar arm moves in the plane with normal {_fmt(geo.normal)} in O0, "
                    "not in the x-y plane: give the target as (x, y, z) in O0 [m]"
                )
            xy = as_array(target, (2,), "target", " [m], position (x, y) in O0")
            z = geo.origin[2] + geo.height * geo.normal[2]
            return _Target(np.array([xy[0], xy[1], z]), None)
        if shape == (3,):
            return _Target(as_array(target, (3,), "target", " [m], position in O0"), None)
        raise ShapeError(
            f"target must be a position (x, y) or (x, y, z) in O0 [m] for a planar arm, "
            f"got shape {shape}"
        )
    if not is_pose:
        shape = np.shape(target)
        if shape == (3,):
            return _Target(as_array(target, (3,), "target", " [m], position in O0"), None)
        raise ShapeError(
            f"target must be a position (x, y, z) in O0 [m] or a pose (pin.SE3 or a (4, 4) "
            f"homogeneous matrix in O0) for the non-planar arm {arm.joint_names}, got shape "
            f"{shape}"
        )
    T = as_array(
        target.homogeneous if isinstance(target, pin.SE3) else target,
        (4, 4),
        "target",
        ", a homogeneous pose in O0",
    )
    R = T[:3, :3]
    err = float(np.abs(R.T @ R - np.eye(3)).max())
    if err > 1e-9 or np.linalg.det(R) < 0 or np.abs(T[3] - [0, 0, 0, 1]).max() > 0:
        raise ParameterError(
            f"target must be a rigid transform: rotation orthonormal with det +1 and last row "
            f"(0, 0, 0, 1); got |RᵀR − I| = {err:.3g}, det R = {np.linalg.det(R):.6g}, "
            f"last row {_fmt(T[3])}"
        )
    return _Target(T[:3, 3].copy(), R.copy())


# ---------------------------------------------------------------------- residuals
def _polar(R: np.ndarray) -> np.ndarray:
    U, _, Vt = np.linalg.svd(R)
    Q = U @ Vt
    if np.linalg.det(Q) < 0:
        U[:, -1] = -U[:, -1]
        Q = U @ Vt
    return Q


class _Problem:
    """Residual r(θ, ε) and its partials ∂r/∂θ, ∂r/∂ε for one target and one kinematics.

    Position targets: r = the in-plane coordinates of p − target (2,) for a planar arm,
    p − target (3,) otherwise (``basis`` the identity). Pose targets:
    r = (p − p_target, w·log3(R_targetᵀ·R)) (6,), w the orientation weight [m/rad], R
    replaced by its orthogonal polar factor for the linearised model.
    """

    def __init__(
        self,
        arm: ArmModel,
        geo: _Geometry,
        target: _Target,
        linearized: bool,
        basis: np.ndarray | None = None,
        weight: float = 1.0,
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
        self.lean = self.planar and not linearized and not geo.continuous
        layout = arm.layout
        self.q0 = layout.neutral
        self.theta_q, self.defl_q = layout.theta_q_indices, layout.deflection_q_indices
        if self.planar:
            B = geo.basis if basis is None else basis  # (2, 3) in-plane; (3, 3): all of p
            key = 0 if basis is None else B.tobytes()
            const = geo.lean.get(key)
            if const is None:
                cols = np.concatenate([kin.theta_v, kin.defl_v])
                BR0 = B @ kin.R0
                # the fast 2R path: the total Jacobian is BR0·J[:3]·P with P (nv, n) the
                # identity on θ's columns and dε/dθ on ε's (needs q and v indices equal)
                P0 = np.zeros((arm.model.nv, self.n))
                P0[kin.theta_v, np.arange(self.n)] = 1.0
                const = geo.lean[key] = (
                    B,
                    BR0,
                    B @ kin.base_inv.translation,
                    cols,
                    P0,
                    BR0.tolist(),
                    kin.data.oMf[self.fid].translation,  # live view of Pinocchio's data
                )
            self.basis, self.BR0, base_offset, self.cols = const[:4]
            self.P0, self.BR0_rows, self.translation = const[4:]
            self.offset = base_offset - B @ target.position
            self.offset_rows = self.offset.tolist()
        self._last = np.zeros(3)

    def __call__(
        self, theta: np.ndarray, eps: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The residual r (d,) and its partials ∂r/∂θ (d, n), ∂r/∂ε (d, m·k)."""
        arm, kin = self.arm, self.kin
        if self.lean:  # few numpy calls: the reference arm's hot loop
            q = self.q0.copy()
            q[self.theta_q] = theta
            q[self.defl_q] = eps
            J = pin.computeFrameJacobian(arm.model, kin.data, q, self.fid, pin.LOCAL_WORLD_ALIGNED)
            pw = kin.data.oMf[self.fid].translation
            self._last = pw.copy()
            Jp = self.BR0 @ J[:3, self.cols]
            n = self.n
            return self.BR0 @ pw + self.offset, Jp[:, :n], Jp[:, n:]
        if self.linearized:
            T, dth, dde = linearized_terms(arm, kin, theta, eps, self.fid)
            p, R = T[:3, 3], T[:3, :3]
            Jt, Je = pose_jacobian_rows(T, dth), pose_jacobian_rows(T, dde)
        else:
            p, R, Jt, Je = exact_terms(arm, kin, theta, eps, self.fid)
        self._last = np.array(p, dtype=float)
        if self.planar:
            return (
                self.basis @ p - self.basis @ self.target.position,
                self.basis @ Jt[:3],
                (self.basis @ Je[:3]),
            )
        Q = _polar(R) if self.linearized else R
        E = self.target.rotation.T @ Q
        L = pin.Jlog3(E) @ Q.T
        w = self.weight
        L *= w
        r = np.concatenate([p - self.target.position, w * pin.log3(E)])
        return r, np.vstack([Jt[:3], L @ Jt[3:]]), np.vstack([Je[:3], L @ Je[3:]])

    def lean_terms(self, theta: np.ndarray, eps: np.ndarray) -> tuple:
        """The fast 2R path's evaluation: q, r as floats, tip (world) as floats, J[:3].

        ``J`` is Pinocchio's frame Jacobian in the world (LOCAL_WORLD_ALIGNED), all of q's
        columns; ``r = BR0·p + offset`` as in :meth:`__call__`.
        """
        q = self.q0.copy()
        q[self.theta_q] = theta
        q[self.defl_q] = eps
        J = pin.computeFrameJacobian(
            self.arm.model, self.kin.data, q, self.fid, pin.LOCAL_WORLD_ALIGNED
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
        return math.sqrt(float(r[:3] @ r[:3])), math.sqrt(float(r[3:] @ r[3:])) / self.weight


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
        return -np.linalg.lstsq(J, r, rcond=None)[0]
    A = J.T @ J
    A[np.diag_indices(n)] += lam
    return -np.linalg.solve(A, J.T @ r)


def _damped_step(J: np.ndarray, r: np.ndarray, lam: float) -> np.ndarray:
    """:func:`_step`, with a tiny damping when the undamped system is singular."""
    step = _step(J, r, lam)
    if step is None:
        step = _step(J, r, 1e-9 * float(np.sum(J * J)) or 1e-12)
    assert step is not None
    return step


def _singular_ratio(J: np.ndarray) -> float:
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


@dataclass
class _Run:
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


class _Lean2R:
    """The 2R specialisation of :meth:`_Solver.run`: its undamped steps in Python floats.

    For a lean 2×2 problem (planar 2R arm, exact kinematics, θ and ε stored in q as they
    are) an iteration of the loop is an undamped Newton–Broyden step; this state takes it
    with as few numpy calls as possible while the step stays within the joint limits and
    the trust region, needs no inner refinement and shrinks |r|. Anything else (a rejected
    or clipped step, a singular Jacobian, the iteration limit) hands the point over to the
    general iteration of the same loop.

    The total Jacobian ∂r/∂θ + ∂r/∂ε·D is BR0·J[:3]·P, P (nv, 2) the identity on θ's
    columns and D on ε's; the secant update of D is that of P with Δq − P·Δθ, which is
    zero on θ's rows (Δq there is Δθ).
    """

    def __init__(self, solver: _Solver, theta: np.ndarray) -> None:
        self.solver = solver
        prob = solver.problem
        self.comp = solver.model is not None
        self.eps = solver._eps(theta)
        self.theta = theta
        self.q, self.r0, self.r1, self.tip, self.J3 = prob.lean_terms(theta, self.eps)
        self.rr = self.r0 * self.r0 + self.r1 * self.r1
        self.P = prob.P0.copy()
        self.J = prob.BR0.dot(self.J3.dot(self.P))
        self.dq: np.ndarray | None = None
        self.step = (0.0, 0.0)
        self.iterations = 0

    @property
    def finite(self) -> bool:
        """The residual at the start is finite (else the general iteration says why)."""
        return math.isfinite(self.rr)

    def converged(self) -> bool:
        """|r| within the tolerance."""
        return self.rr <= self.solver.tol * self.solver.tol

    def iterate(self) -> bool:
        """Take one undamped step; False (nothing changed) where the general one must."""
        solver, prob = self.solver, self.solver.problem
        if self.iterations >= solver.max_iterations:
            return False
        if self.iterations:
            if self.dq is not None:  # Broyden's rule on P (see the class docstring)
                step = self.step
                dth = np.array(step)
                self.P += np.multiply.outer(
                    self.dq - self.P.dot(dth), dth / (step[0] ** 2 + step[1] ** 2)
                )
            self.J = prob.BR0.dot(self.J3.dot(self.P))  # the total Jacobian at θ
        (a, b), (c, e) = self.J.tolist()
        det = a * e - b * c
        if not abs(det) > 1e-9 * (abs(a * e) + abs(b * c)):
            return False
        r0, r1, rr = self.r0, self.r1, self.rr
        s0 = (b * r1 - e * r0) / det
        s1 = (c * r0 - a * r1) / det
        t0, t1 = self.theta.tolist()
        n0, n1 = t0 + s0, t1 + s1
        (lo1, lo2), (hi1, hi2) = solver.bounds
        if (
            max(abs(s0), abs(s1)) > MAX_STEP
            or not (lo1 <= n0 <= hi1 and lo2 <= n1 <= hi2)
            or (self.comp and (s0 * s0 + s1 * s1) * solver.reach > 1e-3 * math.sqrt(rr))
        ):
            return False  # a big or clipped step: the damped iteration
        new = np.array([n0, n1])
        self.iterations += 1
        eps_new = solver._eps(new) if self.comp else self.eps
        q_new, n_r0, n_r1, n_tip, n_J3 = prob.lean_terms(new, eps_new)
        rr_new = n_r0 * n_r0 + n_r1 * n_r1
        if not rr_new < rr:  # also NaN: the general iteration evaluates it again
            return False
        if self.comp:
            self.dq, self.step = q_new - self.q, (n0 - t0, n1 - t1)
        self.theta, self.eps, self.q, self.rr, self.tip, self.J3 = (
            new, eps_new, q_new, rr_new, n_tip, n_J3
        )  # fmt: skip
        self.r0, self.r1 = n_r0, n_r1
        return True

    def result(self) -> _Run:
        """The converged run."""
        prob = self.solver.problem
        prob._last = np.array(self.tip)
        return _Run(
            self.theta, self.eps, self.J, math.sqrt(self.rr), None, prob._last,
            self.iterations, converged=True,
        )  # fmt: skip


class _Solver:
    """Levenberg–Marquardt on the total Jacobian ∂r/∂θ + ∂r/∂ε·D, joint limits by clipping.

    D approximates dε/dθ: zero for rigid IK; for compensated IK it starts at zero and is
    updated by Broyden's secant rule from the deflection-model evaluations (one per
    iteration; the first step is the fixed-ε Newton step). While the second-order term of a
    step, |δ|²·reach, may exceed 1e-3 of the residual, extra Newton steps on the kinematics
    with ε ≈ ε_k + D·(θ − θ_k) refine it; they cost Pinocchio calls only.

    ``least_squares`` (the target has more coordinates than the arm has joints): a point
    where the projected gradient Jᵀr of |r|² vanishes is an answer (a least-squares optimum,
    ``reason="least-squares"``) rather than a stall, slow progress alone does not stop the
    run, and D is the deflection model's own dε/dθ (``model.jacobian``) at every accepted
    θ, so that the optimum found is that of the deflected arm, not of a secant estimate.

    A planar 2R arm's exact problem takes its undamped steps through :class:`_Lean2R`
    (the same iteration in Python floats) while they apply.
    """

    #: Use the 2R specialisation where it applies (off: the general iteration only).
    SPECIALISE_2R = True

    def __init__(
        self,
        arm: ArmModel,
        geo: _Geometry,
        problem: _Problem,
        tol: float,
        rot_tol: float,
        max_iterations: int,
        deflection: object | None = None,
        payload: float = 0.0,
        least_squares: bool = False,
    ) -> None:
        self.arm, self.geo, self.problem = arm, geo, problem
        self.least_squares = least_squares
        self.tol, self.rot_tol = tol, rot_tol
        self.max_iterations = max_iterations
        self.model = deflection
        self.payload = payload
        self.shape = arm.deflection_shape
        self.zero = np.zeros(self.shape)
        self.lower, self.upper = geo.lower, geo.upper
        self.limited = geo.limited
        self._lo, self._hi = geo.lo_hi
        #: Joint limits of a 2-joint arm as ((lower1, lower2), (upper1, upper2)) floats.
        self.bounds = geo.lo_hi
        self.reach = max(geo.reach, 1e-9)
        prob = problem
        #: The 2R specialisation applies (see :class:`_Lean2R`).
        self.lean_2r = (
            self.SPECIALISE_2R
            and prob.lean
            and prob.n == 2
            and prob.basis.shape[0] == 2
            and geo.plain_q
        )

    def _eps(self, theta: np.ndarray) -> np.ndarray:
        if self.model is None:
            return self.zero
        eps = self.model(theta, self.payload)
        if type(eps) is not np.ndarray or eps.shape != self.shape:
            eps = self.arm.deflection(theta, self.payload)  # checked: raises the model's error
        return eps  # a NaN shows in the residual: see _not_finite

    def _not_finite(self, theta: np.ndarray) -> NonFiniteError:
        """The error for a non-finite residual: the deflection model's own if it is the cause."""
        if self.model is not None:
            self.arm.deflection(theta, self.payload)  # raises NonFiniteError for a NaN output
        return NonFiniteError(f"the tip residual is not finite at theta={theta.tolist()}")

    def _clip(self, theta: np.ndarray) -> np.ndarray:
        return np.minimum(np.maximum(theta, self.lower), self.upper)

    def _at_bound(self, theta: np.ndarray) -> bool:
        if not self.limited:
            return False
        return any(x <= lo or x >= hi for x, lo, hi in zip(theta.tolist(), self._lo, self._hi))

    @staticmethod
    def _capped(step: np.ndarray) -> np.ndarray:
        big = max(map(abs, step.tolist()))
        return step * (MAX_STEP / big) if big > MAX_STEP else step

    def run(self, theta: np.ndarray) -> _Run:
        """Solve from ``theta``; the run says whether it converged and why not.

        One loop: each iteration is a Levenberg–Marquardt step (undamped while it lowers
        |r|); for a planar 2R arm the 2R specialisation takes it while it applies, and
        hands its point over to the general iteration where it does not.
        """
        prob, tol, rot_tol = self.problem, self.tol, self.rot_tol
        comp = self.model is not None
        exact_D = comp and self.least_squares
        theta = self._clip(np.array(theta, dtype=float))
        lean = _Lean2R(self, theta) if self.lean_2r else None
        if lean is None or not lean.finite:  # the general iteration from the start
            lean = None
            theta, eps, r, rr, Jt, Je, pos, rot, run, D = self._start(theta, 0)
        lam = 0.0
        slow = 0
        prev_theta = prev_eps = None
        at_bound = False if lean is not None else self._at_bound(theta)
        while True:
            if lean is not None:  # the 2R specialisation holds the point
                if lean.converged():
                    return lean.result()
                if lean.iterate():
                    continue
                theta, eps, r, rr, Jt, Je, pos, rot, run, D = self._start(
                    lean.theta, lean.iterations
                )
                at_bound = self._at_bound(theta)
                lean = None
            if pos <= tol and (rot is None or rot <= rot_tol):
                run.converged = True
                return run
            if run.iterations >= self.max_iterations:
                run.reason = "iterations"
                run.limit = self.max_iterations
                return run
            if comp:
                if prev_theta is not None and not exact_D:
                    self._broyden(D, theta - prev_theta, (eps - prev_eps).ravel())
                J = Jt + Je @ D
            else:
                J = Jt
            run.J = J
            if slow or lam > 0.0:
                if self._gradient_vanishes(J, r, rr, theta, at_bound):
                    return self._stopped(run)
                if slow >= STALL_ITERATIONS and not self.least_squares:
                    run.reason = "stalled"
                    return run
            step = self._bounded_step(J, r, lam, theta, at_bound)
            new = self._clip(theta + self._capped(step))
            at_bound_new = self._at_bound(new)
            inner_ok = True
            if comp:
                new, inner_ok = self._inner(theta, new, eps, Je, D, rr, lam)
            run.iterations += 1
            eps_new = self._eps(new)
            r_new, Jt_new, Je_new = prob(new, eps_new)
            rr_new = float(r_new @ r_new)
            if not math.isfinite(rr_new):
                raise self._not_finite(new)
            if inner_ok and rr_new < rr:
                slow = slow + 1 if rr_new > 0.81 * rr else 0  # |r| down by less than 10 %
                prev_theta, prev_eps = theta, eps
                theta, eps, r, rr, Jt, Je = new, eps_new, r_new, rr_new, Jt_new, Je_new
                pos, rot = prob.errors(r, rr)
                run.theta, run.eps, run.pos, run.rot, run.tip = theta, eps, pos, rot, prob._last
                at_bound = at_bound_new
                if exact_D:
                    D = self._model_jacobian(theta)
                lam = 0.0 if lam < 1e-12 else lam * 0.1
                continue
            # rejected: more damping from the same point; the evaluation still teaches D
            if comp and not exact_D:
                self._broyden(D, new - theta, (eps_new - eps).ravel())
            scale = float(np.sum(J * J)) or 1.0
            lam = max(10.0 * lam, 1e-6 * scale)
            if lam > 1e8 * scale:  # no step lowers |r|: a (numerical) local minimum
                return self._stopped(run)

    def _start(self, theta: np.ndarray, iterations: int) -> tuple:
        """The general iteration's state at ``theta``: ε, r, rr, ∂r/∂θ, ∂r/∂ε, errors, run, D.

        Raises:
            NonFiniteError: A non-finite residual (the deflection model's error if it is
                the cause).
        """
        prob = self.problem
        eps = self._eps(theta)
        r, Jt, Je = prob(theta, eps)
        rr = float(r @ r)
        if not math.isfinite(rr):
            raise self._not_finite(theta)
        pos, rot = prob.errors(r, rr)
        run = _Run(theta, eps, Jt, pos, rot, prob._last, iterations=iterations)
        run.weight = prob.weight
        D = None
        if self.model is not None and self.least_squares:
            D = self._model_jacobian(theta)
        elif self.model is not None:
            D = np.zeros((self.zero.size, theta.shape[0]))
        return theta, eps, r, rr, Jt, Je, pos, rot, run, D

    def escape(self, run: _Run) -> _Run:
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

    def _stopped(self, run: _Run) -> _Run:
        """A run at a stationary point off target: a least-squares optimum or a stall."""
        if self.least_squares:
            run.converged = True
            run.reason = "least-squares"
        else:
            run.reason = "stalled"
        return run

    def _model_jacobian(self, theta: np.ndarray) -> np.ndarray:
        """dε/dθ of the deflection model at θ, flattened to (m·k, n)."""
        D = np.asarray(self.model.jacobian(theta, self.payload), dtype=float)
        if not np.isfinite(D).all():
            raise NonFiniteError(
                f"the deflection model's dε/dθ is not finite at theta={theta.tolist()}"
            )
        return D.reshape(-1, theta.shape[0])

    def _gradient_vanishes(
        self, J: np.ndarray, r: np.ndarray, rr: float, theta: np.ndarray, at_bound: bool
    ) -> bool:
        """A stationary point of |r|²: the projected gradient Jᵀr is ≈ 0 relative to |J|·|r|."""
        g = J.T @ r
        if at_bound:
            g[((theta <= self.lower) & (g > 0)) | ((theta >= self.upper) & (g < 0))] = 0.0
        return float(g @ g) <= (STATIONARY_COSINE**2) * float(np.sum(J * J)) * rr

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
        nn = float(dth @ dth)
        if nn > 0.0:
            D += np.outer(deps - D @ dth, dth / nn)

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
        step_sq = float(d @ d)
        for _ in range(8):
            if step_sq * self.reach <= 1e-3 * norm0:
                break
            e_lin = eps + (D @ (new - theta)).reshape(self.shape)
            ri, Jti, Jei = self.problem(new, e_lin)
            ni = math.sqrt(float(ri @ ri))
            if not ni < norm0:
                return new, False
            if ni <= max(0.1 * self.tol, 1e-3 * norm0):
                break
            if self._at_bound(new):  # hold the joints that the outer step held
                s = self._bounded_step(Jti + Jei @ D, ri, lam, new, True)
            else:
                s = _step(Jti + Jei @ D, ri, lam)
                if s is None:
                    break
            s = self._capped(s)
            new = self._clip(new + s)
            step_sq = float(s @ s)
        return new, True


# ---------------------------------------------------------------------- rigid starts
def _wrap_into(angle: float, lo: float, hi: float, ref: float) -> float | None:
    """The angle + 2πk within [lo, hi] closest to ref; None when no k fits."""
    two_pi = 2.0 * math.pi
    a = ref + math.remainder(angle - ref, two_pi)
    if lo <= a <= hi:
        return a
    for b in (a - two_pi, a + two_pi) if a > ref else (a + two_pi, a - two_pi):
        if lo <= b <= hi:
            return b
    for b in (a - 2 * two_pi, a + 2 * two_pi):  # far from ref, still within the limits
        if lo <= b <= hi:
            return b
    return None


def _two_r_ik(
    arm: ArmModel,
    geo: _Geometry,
    target: _Target,
    theta0: np.ndarray | None,
    other: bool = False,
) -> tuple[np.ndarray, str]:
    """Analytic IK of a planar 2R arm: the elbow branch closest to theta0 (or to θ = 0).

    ``other``: the other elbow branch (the same one where only one fits the limits).
    """
    assert geo.two_r is not None
    if not geo.floats:
        A, B, s2 = geo.two_r
        (ax, ay), (bx, by) = A.tolist(), B.tolist()
        geo.floats = (
            ax, ay, math.hypot(ax, ay), math.hypot(bx, by), math.atan2(ay, ax),
            math.atan2(by, bx), s2, geo.origin.tolist(), geo.normal.tolist(),
            geo.basis.tolist(), geo.height, geo.lower.tolist(), geo.upper.tolist(),
        )  # fmt: skip
    ax, ay, a, b, alpha, beta, s2, origin, nrm, (e1, e2), height, lo, hi = geo.floats
    px, py, pz = target.position.tolist()
    r0, r1, r2 = px - origin[0], py - origin[1], pz - origin[2]
    off = nrm[0] * r0 + nrm[1] * r1 + nrm[2] * r2 - height
    tx = e1[0] * r0 + e1[1] * r1 + e1[2] * r2
    ty = e2[0] * r0 + e2[1] * r1 + e2[2] * r2
    d = math.hypot(tx, ty)
    rmin, rmax = abs(a - b), a + b
    tol = 1e-12 * max(rmax, 1.0)
    if abs(off) > 1e-9 or d > rmax + tol or d < rmin - tol:
        closest = _closest_planar(geo, target.position)
        where = []
        if abs(off) > 1e-9:
            where.append(f"{off:.6g} m off the arm's plane (normal {_fmt(geo.normal)} in O0)")
        if d > rmax + tol or d < rmin - tol:
            where.append(f"{d:.6g} m from joint 1's axis, reach [{rmin:.6g}, {rmax:.6g}] m")
        raise UnreachableTargetError(
            f"target {_fmt(target.position)} m is out of reach: {' and '.join(where)}; the "
            f"closest reachable point is {_fmt(closest)} m",
            closest=closest,
        )
    c = (d * d - a * a - b * b) / (2.0 * a * b) if a * b > 0 else 1.0
    c = min(max(c, -1.0), 1.0)
    if theta0 is None:
        ref = [min(max(0.0, lo[0]), hi[0]), min(max(0.0, lo[1]), hi[1])]
    else:
        ref = [min(max(x, low), high) for x, low, high in zip(theta0.tolist(), lo, hi)]
    candidates = []
    clipped = []
    acos_c = math.acos(c)
    heading = math.atan2(ty, tx)
    for sign in (1.0, -1.0) if acos_c > 0.0 else (1.0,):
        phi = alpha - beta + sign * acos_c  # s2·θ2
        vx = ax + b * math.cos(beta + phi)
        vy = ay + b * math.sin(beta + phi)
        t1 = heading - math.atan2(vy, vx) if d > 0 else ref[0]
        w1 = _wrap_into(t1, lo[0], hi[0], ref[0])
        w2 = _wrap_into(s2 * phi, lo[1], hi[1], ref[1])
        if w1 is not None and w2 is not None:
            candidates.append((abs(w1 - ref[0]) + abs(w2 - ref[1]), w1, w2))
        else:
            c1 = min(max(ref[0] + math.remainder(t1 - ref[0], 2 * math.pi), lo[0]), hi[0])
            c2 = min(max(ref[1] + math.remainder(s2 * phi - ref[1], 2 * math.pi), lo[1]), hi[1])
            clipped.append((abs(c1 - ref[0]) + abs(c2 - ref[1]), c1, c2))
    if not candidates:  # the solver starts from the limits and reports the closest point
        _, c1, c2 = min(clipped)
        return np.array([c1, c2]), "analytic rigid IK clipped to the joint limits"
    _, w1, w2 = max(candidates) if other else min(candidates)  # at most two
    note = "analytic rigid IK"
    if acos_c == 0.0 or abs(c) >= 1.0 - 1e-12:
        note += " (singular: arm stretched or folded)"
    elif other and len(candidates) == 2:
        note += f", elbow branch farthest from {'theta0' if theta0 is not None else 'theta = 0'}"
    elif len(candidates) == 2:
        note += f", elbow branch closest to {'theta0' if theta0 is not None else 'theta = 0'}"
    return np.array([w1, w2]), note


def _restarts(geo: _Geometry, n: int) -> np.ndarray:
    rng = np.random.default_rng(RESTART_SEED)
    lo = np.where(np.isfinite(geo.lower), geo.lower, -math.pi)
    hi = np.where(np.isfinite(geo.upper), geo.upper, math.pi)
    lo, hi = np.maximum(lo, -math.pi), np.minimum(hi, math.pi)
    hi = np.where(hi > lo, hi, lo)
    return rng.uniform(lo, hi, size=(RESTARTS, n))


# ---------------------------------------------------------------------- public API
def solve_ik(
    arm: ArmModel,
    target: object,
    payload: float = 0.0,
    compensate: bool = True,
    linearized: bool = False,
    theta0: object | None = None,
    tol: float = 1e-10,
    rot_tol: float | None = None,
    max_iterations: int = 50,
    raise_on_failure: bool = True,
    orientation_weight: float | None = None,
) -> IKResult:
    """Joint angles that put the (deflected) tip on a target.

    With ``compensate=False`` this is rigid IK (deflection ignored). With ``compensate=True``
    it solves f(θ, E(F, θ)) = target (paper eq 26): the tip deflected by ε from
    ``arm.deflection_model`` at that θ and payload reaches the target, in the exact
    (``linearized=False``) or first-order (eq 19) kinematics.

    Method: Levenberg–Marquardt on the total Jacobian ∂r/∂θ + ∂r/∂ε·dε/dθ (Pinocchio frame
    Jacobians, dε/dθ secant-updated from one deflection-model evaluation per iteration),
    joint limits respected by clipping, steps limited to 0.5 rad. Start: the rigid IK,
    analytic for a planar 2R arm (branch closest to ``theta0``, else to θ = 0; the other
    branch when the compensation from it does not reach the target), otherwise numerical
    from ``theta0`` (default θ = 0) with up to 12 seeded random restarts.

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
        payload: Mass hanging at the tip frame [kg] (compensated IK only).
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

    Returns:
        The solution (see :class:`IKResult`).

    Raises:
        InvalidOptionError: A pose target for a planar arm; no deflection model attached
            while compensating.
        ShapeError: A target, ``theta0`` or payload of the wrong shape.
        NonFiniteError: A NaN or inf in the inputs or in the deflection model's output.
        ParameterError: A non-rigid pose target, a negative payload, a bad tolerance.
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
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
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
            )
        except SemiflexError as err:
            failure = err
            result = getattr(err, "result", None)
    _warn_once(caught, arm, result, payload)
    if failure is not None:
        raise failure
    assert result is not None
    return result


def _warn_once(
    caught: list[warnings.WarningMessage], arm: ArmModel, result: IKResult | None, payload: float
) -> None:
    """Re-emit the warnings of a solve, the deflection model's range warning once.

    A :class:`BeamRangeWarning` is the model's own at the solution (one more evaluation
    there, only when an iterate warned), or the last one when there is no solution.
    """
    beam = [w for w in caught if issubclass(w.category, BeamRangeWarning)]
    for w in caught:
        if not issubclass(w.category, BeamRangeWarning):
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno, source=w.source)
    if not beam:
        return
    model = arm.deflection_model
    if result is not None and model is not None:
        model(result.theta, check_payload(payload))  # warns where the solution is beyond range
        return
    last = beam[-1]
    warnings.warn_explicit(last.message, last.category, last.filename, last.lineno)


def _solve_ik(
    arm: ArmModel,
    target: object,
    payload: float,
    compensate: bool,
    linearized: bool,
    theta0: object | None,
    tol: float,
    rot_tol: float | None,
    max_iterations: int,
    raise_on_failure: bool,
    orientation_weight: float | None,
) -> IKResult:
    """:func:`solve_ik` without the collection of warnings."""
    geo = _geometry(arm)
    tgt = _parse_target(arm, geo, target)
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
    if compensate:
        if arm.deflection_model is None:
            arm.deflection(np.zeros(len(arm.joint_names)), payload)  # raises: no model
        if type(payload) is not float or not 0.0 <= payload < math.inf:
            payload = check_payload(payload)
        dm = arm.deflection_model
    n = len(arm.joint_names)
    # a position target of a non-planar arm: all of p − target (the identity basis)
    basis = np.eye(3) if tgt.rotation is None and not geo.planar else None
    rows = 6 if tgt.rotation is not None else (3 if basis is not None else 2)
    least_squares = rows > n  # more target coordinates than joints: minimise |r|²

    # ---- rigid start
    start_iterations = 0
    if geo.two_r is None or not compensate:
        rigid_problem = _Problem(arm, geo, tgt, linearized=False, basis=basis, weight=weight)
        rigid = _Solver(
            arm,
            geo,
            rigid_problem,
            tol,
            rot_tol,
            max(max_iterations, 100),
            least_squares=least_squares,
        )
    if geo.two_r is not None:
        if compensate:
            start, suffix = tgt, ""  # the rigid IK's target, and what it is
            try:
                theta, note = _two_r_ik(arm, geo, tgt, th0)
            except UnreachableTargetError as error:
                start = _Target(error.closest, None)
                theta, note = _two_r_ik(arm, geo, start, th0)
                shift = tgt.position - start.position
                across = abs(float(geo.normal.dot(shift)))
                if float(shift @ shift) - across * across <= (1e-12 * geo.reach) ** 2:
                    suffix = " of the target's projection on the plane of motion"
                else:
                    suffix = " of the closest reachable point"
                note += suffix
        else:
            theta, note = _two_r_ik(arm, geo, tgt, th0)
            run = rigid.run(theta)
            return _finish(
                arm, rigid_problem, run, model_name, note, raise_on_failure, geo, tgt, 0, tol
            )
    else:
        _check_reach(arm, geo, tgt, th0, compensate)
        if not compensate:
            run, note = _numeric_rigid(rigid, geo, th0, n)
            if run.converged:
                note = f"({note})"
            return _finish(
                arm, rigid_problem, run, model_name, note, raise_on_failure, geo, tgt, 0, tol
            )
        explained = None
        if least_squares:

            def explained(run: _Run) -> bool:
                # the rigid optimum misses by no more than the deflection moves the tip there
                eps = arm.deflection(run.theta, payload)
                bent = rigid_problem(run.theta, eps)[0]
                straight = rigid_problem(run.theta, np.zeros(arm.deflection_shape))[0]
                return math.sqrt(run.cost) <= 2.0 * float(np.linalg.norm(bent - straight)) + tol

    # ---- compensation
    problem = _Problem(arm, geo, tgt, linearized=linearized, basis=basis, weight=weight)
    solver = _Solver(
        arm,
        geo,
        problem,
        tol,
        rot_tol,
        max_iterations,
        deflection=dm,
        payload=payload,
        least_squares=least_squares,
    )
    if geo.two_r is not None:
        comp = solver.run(theta)
        note = f"from the {note}"
        if (
            comp.reason != "iterations"
            and not (geo.flat and comp.on_target)  # flat: the same distance across the plane
            and not _reached(problem, geo, tgt, comp, tol)
        ):
            # the deflection differs between the elbow branches: across the plane (off-plane
            # rows), or the joint limits stop one of them; the other may reach the target
            other_theta, other_note = _two_r_ik(arm, geo, start, th0, other=True)
            if not np.array_equal(other_theta, theta):
                other = solver.run(other_theta)
                other.iterations += comp.iterations
                if _branch_rank(problem, geo, tgt, other, tol) < _branch_rank(
                    problem, geo, tgt, comp, tol
                ):
                    comp, note = other, f"from the {other_note}{suffix}"
                else:
                    comp.iterations = other.iterations
    else:
        comp, note, start_iterations = _compensate(
            solver, _rigid_starts(rigid, geo, th0, n, explained)
        )
    return _finish(
        arm,
        problem,
        comp,
        model_name,
        note,
        raise_on_failure,
        geo,
        tgt,
        start_iterations,
        tol,
    )


def _off_plane(geo: _Geometry, tgt: _Target, tip: np.ndarray) -> float | None:
    """Signed distance of the tip (in O0) from the target across the plane of motion [m].

    None unless the arm is planar and the target a position.
    """
    if tgt.rotation is not None or not geo.planar:
        return None
    return float(geo.normal.dot(tip - tgt.position))


def _reached(problem: _Problem, geo: _Geometry, tgt: _Target, run: _Run, tol: float) -> bool:
    """The run is on target, for a planar arm also across the plane (see IKResult.reached)."""
    if not run.on_target:
        return False
    off = _off_plane(geo, tgt, problem.kin.base_inv.act(run.tip) if problem.lean else run.tip)
    return off is None or abs(off) <= tol


def _branch_rank(
    problem: _Problem, geo: _Geometry, tgt: _Target, run: _Run, tol: float
) -> tuple[bool, bool, bool]:
    """Sort key of a planar arm's elbow branches, best first (ties keep the first branch).

    Reached first, then on target in the plane, then converged.
    """
    return (not _reached(problem, geo, tgt, run, tol), *run.rank()[:2])


def _closest_planar(geo: _Geometry, p: np.ndarray) -> np.ndarray:
    """The point of a planar 2R arm's rigid workspace (an annulus) closest to ``p`` [m]."""
    assert geo.two_r is not None
    A, B, _ = geo.two_r
    a, b = float(np.hypot(*A)), float(np.hypot(*B))
    tau = geo.basis @ (p - geo.origin)
    d = float(np.hypot(*tau))
    dc = min(max(d, abs(a - b)), a + b)
    u = tau / d if d > 0 else np.array([1.0, 0.0])
    return geo.origin + geo.height * geo.normal + geo.basis.T @ (dc * u)


def _check_reach(
    arm: ArmModel, geo: _Geometry, tgt: _Target, th0: np.ndarray | None, compensate: bool
) -> None:
    """UnreachableTargetError when the target lies beyond the sum of the segment lengths."""
    if not geo.revolute:
        return
    d = float(np.linalg.norm(tgt.position - geo.origin))
    margin = 0.01 * geo.reach if compensate else 1e-9 * max(geo.reach, 1.0)
    if d <= geo.reach + margin:
        return
    # the closest reachable position: position-only rigid IK, which stops stretched out
    position = _Target(tgt.position, None)
    problem = _Problem(arm, geo, position, linearized=False, basis=np.eye(3))
    run = _Solver(arm, geo, problem, 1e-12, 1e-12, 200).run(
        np.zeros(len(arm.joint_names)) if th0 is None else th0
    )
    closest = arm.layout.base_inverse.act(run.tip)
    raise UnreachableTargetError(
        f"target position {_fmt(tgt.position)} m is out of reach: {d:.6g} m from the origin "
        f"of {arm.joint_names[0]}, which the arm reaches at most {geo.reach:.6g} m; the "
        f"closest reachable position is {_fmt(closest)} m",
        closest=closest,
    )


def _rigid_runs(
    solver: _Solver, geo: _Geometry, theta0: np.ndarray | None, n: int
) -> Iterator[tuple[_Run, str]]:
    """Rigid IK runs from theta0 (or θ = 0), then from the seeded restarts, with their start."""
    where = "theta0" if theta0 is not None else "theta = 0"
    yield solver.run(np.zeros(n) if theta0 is None else theta0), f"from {where}"
    for k, start in enumerate(_restarts(geo, n)):
        yield solver.run(start), f"random restart {k + 1}"


def _lsq(run: _Run) -> str:
    return ", a least-squares optimum" if run.reason == "least-squares" else ""


def _numeric_rigid(
    solver: _Solver, geo: _Geometry, theta0: np.ndarray | None, n: int
) -> tuple[_Run, str]:
    """The first rigid run on target, else the best one (see :meth:`_Run.rank`).

    Returns:
        The run, its iterations those of every run made, and how it was found.
    """
    total = 0
    best: tuple[_Run, str] | None = None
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
    solver: _Solver,
    geo: _Geometry,
    theta0: np.ndarray | None,
    n: int,
    explained: Callable[[_Run], bool] | None,
) -> Iterator[tuple[np.ndarray, str, int]]:
    """Starts of the compensated IK from the rigid IK: (θ, how it was found, rigid iterations).

    Every distinct rigid solution on target, in the order found (the compensation from a
    solution next to the joint limits may run into them: the next one is tried); for a
    least-squares target (``explained`` given) also every rigid optimum whose miss the
    deflection there accounts for. When there is none: the best rigid run.
    """
    total = 0
    best: tuple[_Run, str] | None = None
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
    solver: _Solver, starts: Iterator[tuple[np.ndarray, str, int]]
) -> tuple[_Run, str, int]:
    """Compensated IK from each start until one is on target; else the best run.

    A run that ends off target gets a second one from across the fold (:meth:`_Solver.escape`).

    Returns:
        The run (its iterations those of every compensated run made), the note on its
        start, and the rigid iterations spent.
    """
    best: tuple[_Run, str] | None = None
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


def _finish(
    arm: ArmModel,
    problem: _Problem,
    run: _Run,
    model_name: str,
    note: str,
    raise_on_failure: bool,
    geo: _Geometry,
    tgt: _Target,
    start_iterations: int,
    tol: float,
) -> IKResult:
    """The IKResult of a run, its message, and the exception for a failed one."""
    planar = tgt.rotation is None
    pos, rot = run.pos, run.rot
    tip = problem.kin.base_inv.act(run.tip) if problem.lean else run.tip
    off = _off_plane(geo, tgt, tip)
    ratio = _singular_ratio(run.J)
    err = f"position error {pos:.3g} m" + ("" if rot is None else f", rotation error {rot:.3g} rad")
    deflected = "deflected " if model_name != "rigid" else ""
    exc: type[Exception] | None = None
    converged = run.converged
    optimum = converged and run.reason == "least-squares"
    reached = converged and not optimum and (off is None or abs(off) <= tol)
    message = ""
    tip_off = 0.0
    if converged and off is not None:
        # the joints of a planar arm cannot move the tip across its plane: only the
        # deflection can; a target farther off the plane than the tip gets is out of reach
        t_off = float(geo.normal.dot(tgt.position - geo.origin)) - geo.height
        tip_off = t_off + off
        if abs(t_off) > abs(tip_off) + tol:
            converged = False
            message = (
                f"target {_fmt(tgt.position)} m is out of reach: {t_off:.6g} m off the arm's "
                f"plane (normal {_fmt(geo.normal)} in O0), which its joints cannot change; the "
                f"{deflected}tip is {tip_off:.3g} m off the plane at the in-plane solution "
                f"theta = {_fmt(run.theta)} rad; the closest reachable point is {_fmt(tip)} m"
            )
            exc = UnreachableTargetError
    if exc is None and converged:
        if optimum:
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
        if ratio < SINGULAR_RATIO:
            message += f"; singular configuration (σmin/σmax = {ratio:.2g})"
        if off is not None and abs(off) > tol:
            message += (
                f"; the deflection moves the tip {tip_off:.3g} m off the plane of motion, "
                f"{off:.3g} m from the target across it, which the joints of a planar arm "
                "cannot compensate"
            )
    elif exc is None:
        at_limit = [
            arm.joint_names[i]
            for i in range(len(run.theta))
            if run.theta[i] <= geo.lower[i] or run.theta[i] >= geo.upper[i]
        ]
        where = f"the closest point found is {_fmt(tip)} m"
        if run.reason == "stalled" and at_limit:
            message = (
                f"target {_fmt(tgt.position)} m is out of reach of the {deflected}arm within the "
                f"joint limits: stopped at the limit of {', '.join(at_limit)} with {err}; {where}"
            )
            exc = UnreachableTargetError
        elif ratio < SINGULAR_RATIO and planar:
            message = (
                f"target {_fmt(tgt.position)} m is out of reach of the {deflected}arm: stopped "
                f"at a singular configuration theta = {_fmt(run.theta)} rad with {err}; {where}"
            )
            exc = UnreachableTargetError
        elif ratio < SINGULAR_RATIO:
            message = (
                f"stopped at a singular configuration theta = {_fmt(run.theta)} rad "
                f"(σmin/σmax = {ratio:.2g}) with {err}; {where}"
            )
            exc = SingularityError
        elif run.reason == "stalled":
            message = (
                f"no solution found for target {_fmt(tgt.position)} m ({note}): the solver "
                f"stalled at a local minimum with {err}, the target is probably out of reach "
                f"of the {deflected}arm; {where}"
            )
            exc = UnreachableTargetError
        else:
            within = f"{run.limit} iterations"
            if run.iterations > run.limit:  # several runs (restarts), each up to the limit
                within += f" per run ({run.iterations} in all)"
            message = f"no convergence within {within} ({note}): {err} above the tolerance; {where}"
            exc = ConvergenceError
    result = IKResult(
        theta=run.theta.copy(),
        residual=pos,
        rotation_residual=rot,
        iterations=run.iterations,
        converged=converged,
        reached=reached,
        message=message,
        deflection=np.array(run.eps, dtype=float),
        model=model_name,
        start_iterations=start_iterations,
        out_of_plane=off,
    )
    cols = list(arm.layout.rotation_columns)
    if model_name == "linearized" and cols and result.deflection.size:
        worst = float(np.abs(result.deflection[:, cols]).max())
        if worst > LINEARIZATION_WARN_ANGLE:
            warnings.warn(
                f"deflection angle {worst:.3g} rad at the solution exceeds "
                f"{LINEARIZATION_WARN_ANGLE} rad: the first-order model (eq 19) is poor there",
                LinearizationWarning,
                stacklevel=4,
            )
    if exc is not None and raise_on_failure:
        if exc is UnreachableTargetError:
            raise UnreachableTargetError(message, closest=tip)
        if exc is ConvergenceError:
            raise ConvergenceError(message, result=result)
        raise exc(message)
    return result


def tip_error(arm: ArmModel, theta: object, target: object, payload: float = 0.0) -> np.ndarray:
    """Tip position error on the exact model with ε from the deflection model [m].

    Args:
        arm: The flexible arm, with a deflection model attached.
        theta: Joint angles, shape (n,) [rad].
        target: Target position (2,) or (3,) in O0, or a pose (its position is used).
        payload: Mass hanging at the tip frame [kg].

    Returns:
        p(θ, E(F, θ)) − target, shape (3,) [m] in O0 (for a 2-vector target the z error
        is the tip's z).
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
    eps = arm.deflection(theta, payload)
    return arm.forward_kinematics(theta, eps)[:3, 3] - t
