"""IK targets and the arm's geometry: parsing a target, the analytic IK of a planar 2R arm.

:func:`geometry` is the rigid geometry of an arm (joint limits, reach, plane of motion,
the 2R constants), built once per arm in its layout's cache; :func:`parse_target` checks
a target against it; :func:`two_r_ik` solves a planar 2R arm in closed form.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ..core import joint_twists, placements
from ..exceptions import (
    InvalidOptionError,
    ParameterError,
    ShapeError,
    TargetWarning,
    UnreachableTargetError,
)
from ..kinematics.jacobians import JacobianData, jacobian_data
from ..validation import as_array, is_plain, outside_stacklevel

if TYPE_CHECKING:
    from ..core import ArmModel

__all__ = [
    "ORTHONORMALITY_TOLERANCE",
    "RESTARTS",
    "ROUNDING_TOLERANCE",
    "RESTART_SEED",
    "Geometry",
    "Target",
    "closest_planar",
    "fmt",
    "geometry",
    "off_plane",
    "parse_target",
    "restarts",
    "two_r_ik",
]

#: Largest |RᵀR − I| of a pose target's rotation accepted (float32 poses and poses printed
#: with 6 or more decimals are within it); the rotation is then replaced by the nearest
#: rotation (SVD), with a :class:`~semiflex_pin.exceptions.TargetWarning`.
ORTHONORMALITY_TOLERANCE = 1e-6

#: |RᵀR − I| of a rotation computed in float64 (rounding only): taken as it is, no warning.
ROUNDING_TOLERANCE = 1e-12

#: Random restarts of the numerical rigid IK when the first start does not converge.
RESTARTS = 12

#: Seed of the restart configurations (the solver is deterministic).
RESTART_SEED = 0

_FLOAT64 = np.dtype(np.float64)


# ---------------------------------------------------------------------- arm geometry
@dataclass
class Geometry:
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


def geometry(arm: ArmModel) -> Geometry:
    """The arm's IK geometry (cached in its layout)."""
    return arm.layout.memo(("ik", "geometry"), _build_geometry, arm)


def _build_geometry(arm: ArmModel) -> Geometry:
    model = arm.model
    layout = arm.layout
    n = len(arm.joint_names)
    q = layout.configuration(np.zeros(n), np.zeros(arm.deflection_shape))
    kin = jacobian_data(arm)
    data = arm.thread_data()  # the thread's Data of the arm (None: a large model)
    placed = placements(model, q, data)
    # the world twists of the actuated joints, then of the virtual joints
    twists, _ = joint_twists(model, q, kin.theta_joints + kin.defl_joints, [], data)
    base = layout.base_inverse
    points = [base.act(placed.oMi[j].translation) for j in kin.theta_joints]
    tip = base.act(placed.oMf[layout.tip_frame_id].translation)
    axes = [kin.R0 @ twists[3:, a] for a in range(n)]
    chain = [*points, tip]
    # |tip − joint 1| ≤ the sum of the rigid segments between joint origins (revolute joints)
    reach = float(sum(np.linalg.norm(b - a) for a, b in zip(chain[:-1], chain[1:])))
    lower, upper = _limits(arm)
    revolute = all(abs(np.linalg.norm(w) - 1.0) < 1e-9 for w in axes)
    geo = Geometry(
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
        twists = twists[:, n:]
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
class Target:
    """A checked IK target: a position (3,) in O0 [m], and a rotation (3, 3) for a pose."""

    position: np.ndarray  # (3,) in O0
    rotation: np.ndarray | None  # (3, 3) in O0, pose targets only


def fmt(v: np.ndarray) -> str:
    """A vector for a message: ``(x, y, z)`` with six significant digits."""
    return "(" + ", ".join(f"{x:.6g}" for x in np.asarray(v, dtype=float).ravel()) + ")"


def parse_target(arm: ArmModel, geo: Geometry, target: ArrayLike | pin.SE3) -> Target:
    """The target of :func:`~semiflex_pin.ik.solve_ik` checked against the arm's geometry.

    Raises:
        InvalidOptionError: A pose target for a planar arm.
        ShapeError: A target of the wrong shape (or a 2-vector off the x-y plane).
        NonFiniteError: A NaN or inf.
        ParameterError: A pose that is not a rigid transform (its rotation orthonormal
            within :data:`ORTHONORMALITY_TOLERANCE`, det +1).

    Warns:
        TargetWarning: A pose whose rotation is orthonormal to more than rounding
            (:data:`ROUNDING_TOLERANCE`) only: it is replaced by the nearest rotation.
    """
    if geo.planar and type(target) is np.ndarray and target.dtype is _FLOAT64:
        # plain finite positions: what the checks below return, without them
        if target.shape == (2,) and geo.xy_z is not None:
            x, y = target.tolist()
            if math.isfinite(x) and math.isfinite(y):
                return Target(np.array([x, y, geo.xy_z]), None)
        elif is_plain(target, (3,)):
            return Target(target, None)
    elif is_plain(target, (3,)):
        return Target(target, None)  # a plain finite position (as the checks return it)
    is_pose = isinstance(target, pin.SE3) or np.shape(target) == (4, 4)
    if geo.planar:
        return _planar_target(geo, target, is_pose)
    if not is_pose:
        shape = np.shape(target)
        if shape == (3,):
            return Target(as_array(target, (3,), "target", " [m], position in O0"), None)
        raise ShapeError(
            f"target must be a position (x, y, z) in O0 [m] or a pose (pin.SE3 or a (4, 4) "
            f"homogeneous matrix in O0) for the non-planar arm {arm.joint_names}, got shape "
            f"{shape}"
        )
    return _pose_target(target)


def _planar_target(geo: Geometry, target: ArrayLike | pin.SE3, is_pose: bool) -> Target:
    """The position target of a planar arm, checked (see :func:`parse_target`)."""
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
                f"this planar arm moves in the plane with normal {fmt(geo.normal)} in O0, "
                "not in the x-y plane: give the target as (x, y, z) in O0 [m]"
            )
        xy = as_array(target, (2,), "target", " [m], position (x, y) in O0")
        z = geo.origin[2] + geo.height * geo.normal[2]
        return Target(np.array([xy[0], xy[1], z]), None)
    if shape == (3,):
        return Target(as_array(target, (3,), "target", " [m], position in O0"), None)
    raise ShapeError(
        f"target must be a position (x, y) or (x, y, z) in O0 [m] for a planar arm, "
        f"got shape {shape}"
    )


def _pose_target(target: ArrayLike | pin.SE3) -> Target:
    """A pose target, checked: a rigid transform (its rotation made exact where rounded)."""
    T = as_array(
        target.homogeneous if isinstance(target, pin.SE3) else target,
        (4, 4),
        "target",
        ", a homogeneous pose in O0",
    )
    R = T[:3, :3]
    err = float(np.abs(R.T @ R - np.eye(3)).max())
    if (
        err > ORTHONORMALITY_TOLERANCE
        or np.linalg.det(R) < 0
        or np.abs(T[3] - [0, 0, 0, 1]).max() > 0
    ):
        raise ParameterError(
            f"target must be a rigid transform: rotation orthonormal (|RᵀR − I| <= "
            f"{ORTHONORMALITY_TOLERANCE:g}) with det +1 and last row (0, 0, 0, 1); got "
            f"|RᵀR − I| = {err:.3g}, det R = {np.linalg.det(R):.6g}, last row {fmt(T[3])}"
        )
    if err > ROUNDING_TOLERANCE:
        U, _, Vt = np.linalg.svd(R)
        nearest = U @ Vt  # det +1: R is within 1e-6 of a rotation (det R > 0 above)
        warnings.warn(
            f"the target's rotation is orthonormal to |RᵀR − I| = {err:.3g} only (float32 or "
            f"printed digits?): solving for the nearest rotation (SVD), which differs from it "
            f"by {float(np.abs(nearest - R).max()):.3g}",
            TargetWarning,
            stacklevel=outside_stacklevel(),
        )
        R = nearest
    return Target(T[:3, 3].copy(), R.copy())


# ---------------------------------------------------------------------- 2R IK, restarts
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


def two_r_ik(
    arm: ArmModel,
    geo: Geometry,
    target: Target,
    theta0: np.ndarray | None,
    other: bool = False,
) -> tuple[np.ndarray, str]:
    """Analytic IK of a planar 2R arm: the elbow branch closest to theta0 (or to θ = 0).

    ``other``: the other elbow branch (the same one where only one fits the limits).
    """
    assert geo.two_r is not None
    if not geo.floats:
        geo.floats = _two_r_floats(geo)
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
        raise _out_of_reach(geo, target, off, d, (rmin, rmax), tol)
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
    singular = acos_c == 0.0 or abs(c) >= 1.0 - 1e-12
    return np.array([w1, w2]), _branch_note(singular, len(candidates), other, theta0 is not None)


def _two_r_floats(geo: Geometry) -> tuple:
    """The 2R geometry as Python floats and lists, for :func:`two_r_ik` to cache."""
    assert geo.two_r is not None
    A, B, s2 = geo.two_r
    (ax, ay), (bx, by) = A.tolist(), B.tolist()
    return (
        ax, ay, math.hypot(ax, ay), math.hypot(bx, by), math.atan2(ay, ax),
        math.atan2(by, bx), s2, geo.origin.tolist(), geo.normal.tolist(),
        geo.basis.tolist(), geo.height, geo.lower.tolist(), geo.upper.tolist(),
    )  # fmt: skip


def _out_of_reach(
    geo: Geometry, target: Target, off: float, d: float, reach: tuple[float, float], tol: float
) -> UnreachableTargetError:
    """The error of a 2R target off the arm's plane [m] or at distance d outside reach [m]."""
    rmin, rmax = reach
    closest = closest_planar(geo, target.position)
    where = []
    if abs(off) > 1e-9:
        where.append(f"{off:.6g} m off the arm's plane (normal {fmt(geo.normal)} in O0)")
    if d > rmax + tol or d < rmin - tol:
        where.append(f"{d:.6g} m from joint 1's axis, reach [{rmin:.6g}, {rmax:.6g}] m")
    return UnreachableTargetError(
        f"target {fmt(target.position)} m is out of reach: {' and '.join(where)}; the "
        f"closest reachable point is {fmt(closest)} m",
        closest=closest,
    )


def _branch_note(singular: bool, branches: int, other: bool, from_theta0: bool) -> str:
    """The note of an analytic 2R solution: singular, or which elbow branch it took."""
    note = "analytic rigid IK"
    if singular:
        note += " (singular: arm stretched or folded)"
    elif other and branches == 2:
        note += f", elbow branch farthest from {'theta0' if from_theta0 else 'theta = 0'}"
    elif branches == 2:
        note += f", elbow branch closest to {'theta0' if from_theta0 else 'theta = 0'}"
    return note


def off_plane(geo: Geometry, target: Target, tip: np.ndarray) -> float | None:
    """Signed distance of the tip (in O0) from the target across the plane of motion [m].

    None unless the arm is planar and the target a position.
    """
    if target.rotation is not None or not geo.planar:
        return None
    return float(geo.normal.dot(tip - target.position))


def closest_planar(geo: Geometry, p: np.ndarray) -> np.ndarray:
    """The point of a planar 2R arm's rigid workspace (an annulus) closest to ``p`` [m]."""
    assert geo.two_r is not None
    A, B, _ = geo.two_r
    a, b = float(np.hypot(*A)), float(np.hypot(*B))
    tau = geo.basis @ (p - geo.origin)
    d = float(np.hypot(*tau))
    dc = min(max(d, abs(a - b)), a + b)
    u = tau / d if d > 0 else np.array([1.0, 0.0])
    return geo.origin + geo.height * geo.normal + geo.basis.T @ (dc * u)


def restarts(geo: Geometry, n: int) -> np.ndarray:
    """:data:`RESTARTS` seeded random starts (RESTARTS, n) within the limits, clipped to ±π."""
    rng = np.random.default_rng(RESTART_SEED)
    lo = np.where(np.isfinite(geo.lower), geo.lower, -math.pi)
    hi = np.where(np.isfinite(geo.upper), geo.upper, math.pi)
    lo, hi = np.maximum(lo, -math.pi), np.minimum(hi, math.pi)
    hi = np.where(hi > lo, hi, lo)
    return rng.uniform(lo, hi, size=(RESTARTS, n))
