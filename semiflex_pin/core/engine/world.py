"""The project's own rigid-body engine: world-frame recursions in O(nv²) memory.

For trees of 1-DOF joints (revolute and prismatic about a fixed axis, continuous joints
included), everything in the world frame at its origin, spatial vectors as (linear,
angular) like Pinocchio's:

* **placements**: oMi = oMλ(i)·Xᵢ·Jᵢ(qᵢ), Xᵢ the joint placement and Jᵢ the joint's motion
  (Rodrigues' rotation about its unit axis a, R = a·aᵀ + c·(1 − a·aᵀ) + s·[a]×, exact on
  a coordinate axis; or a translation a·q), composed by pointer jumping: every joint's
  transform to its ancestor 2ᵏ levels up is one batched product of 4×4 matrices, so the
  placements of a chain of N joints take ⌈log₂ N⌉ products instead of N;
* **motion subspaces**: Sᵢ = (pᵢ × ωᵢ, ωᵢ) with ωᵢ = Rᵢ·a (revolute), or (Rᵢ·a, 0)
  (prismatic);
* **subtree sums** (masses, first moments m·c, inertias, wrenches): the joints are
  depth-first, so the subtree of j is the joints j to last(j) and its sum R_j − R_last(j)+1
  with R the sums from each joint to the last one (on a chain R_j itself); **path sums**
  (from the root to each joint) by pointer jumping, as the placements;
* **static torque** τᵢ = Sᵢ·Fᵢ with Fᵢ = Σ_{b ∈ subtree(i)} (I_b·a_g − f_b) the wrench the
  subtree needs (a_g = −g; f_b the external forces, which follow their bodies), and its
  derivative in closed form: for joint j an ancestor of i (or i itself) the whole subtree
  of i turns with S_j, which changes Sᵢ and the dead gravity wrench but not the follower
  forces: ∂τᵢ/∂q_j = S_j·(Sᵢ ×* Gᵢ + Xᵢ), Gᵢ = (−Mᵢ·g, −hᵢ × g) the gravity part of Fᵢ
  (Mᵢ its mass, hᵢ its first moment), Xᵢ = (Mᵢ·(ωᵢ × g), (hᵢ·g)·ωᵢ − (ωᵢ·hᵢ)·g); for j in
  the subtree of i only the subtree of j moves: ∂τᵢ/∂q_j = Sᵢ·B_j,
  B_j = (0, −(M_j·v_j + ω_j × h_j) × g) + S_j ×* E_j, E_j the follower part of F_j. Both
  are an (nv, 6)·(6, nv) product, masked by the ancestry of the two joints;
* **joint-space inertia** (CRBA in the world frame): M_ij = S_j·(I^c_i·Sᵢ) for j an
  ancestor of i, I^c the composite inertias (subtree sums of m, h and the rotational
  inertia about the origin);
* **inverse dynamics** (RNEA in the world frame): body twists V_b = Σ S_j·q̇_j and
  accelerations A_b = a_g + Σ (S_j·q̈_j + (V_λ(j) × S_j)·q̇_j) over the joints supporting b
  (path sums), forces f_b = I_b·A_b + V_b ×* I_b·V_b − f_b^ext, τ = Sᵀ·(subtree sums).

Memory: three (nv, nv) masks of booleans and two (nv, nv) result buffers, reused from
call to call (the results are valid until the next call); time O(nv²) per call (the
placements O(nv·log nv)).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from ...exceptions import InvalidOptionError, UnsupportedJointError
from ...threads import restore_state
from .base import Engine

__all__ = ["WorldEngine"]

#: A joint whose transform at a test configuration differs from the one rebuilt from its
#: axis by more than this (relative to 1 m and 1 rad) is not one this engine models.
JOINT_TOL = 1e-12

#: The joint coordinate [rad, m] at which each joint's transform is checked.
TEST_VALUE = 0.7


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of (..., 3) arrays (faster than ``np.cross`` on small rows)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def _skew(a: np.ndarray) -> np.ndarray:
    """[a]× of each row of an (N, 3) array, (N, 3, 3)."""
    out = np.zeros((len(a), 3, 3))
    out[:, 0, 1], out[:, 0, 2] = -a[:, 2], a[:, 1]
    out[:, 1, 0], out[:, 1, 2] = a[:, 2], -a[:, 0]
    out[:, 2, 0], out[:, 2, 1] = -a[:, 1], a[:, 0]
    return out


def _motion_cross(v: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Spatial motion cross product v × w of (..., 6) rows (linear, angular)."""
    lin = _cross(v[..., 3:], w[..., :3]) + _cross(v[..., :3], w[..., 3:])
    return np.concatenate([lin, _cross(v[..., 3:], w[..., 3:])], axis=-1)


def _force_cross(v: np.ndarray, f: np.ndarray) -> np.ndarray:
    """Spatial force cross product v ×* f of (..., 6) rows: (ω × f, ω × n + v × f)."""
    lin = _cross(v[..., 3:], f[..., :3])
    ang = _cross(v[..., 3:], f[..., 3:]) + _cross(v[..., :3], f[..., :3])
    return np.concatenate([lin, ang], axis=-1)


class WorldEngine(Engine):
    """Pinocchio's algorithms for trees of 1-DOF joints, without a ``pinocchio.Data``.

    See the module docstring for the recursions. The model's joints must be added
    depth-first (a parent before its children, as ``model.check`` requires).

    Attributes:
        model: The model.
    """

    kind = "world"

    def __init__(self, model: pin.Model) -> None:
        """An engine on ``model`` (shared, not copied).

        Raises:
            UnsupportedJointError: A joint that is not a revolute or prismatic joint about
                one fixed axis (a spherical, planar, free-flyer, helical or mimic joint).
        """
        self.model = model
        nj, nv = model.njoints, model.nv
        parents = np.array([int(p) for p in model.parents], dtype=int)
        self._parent = parents
        self._axis = np.zeros((nj, 3))
        self._revolute = np.zeros(nj, dtype=bool)
        self._q = np.zeros(nj, dtype=int)  # index of the joint's (first) q entry
        self._pair = np.zeros(nj, dtype=bool)  # continuous: q = (cos, sin)
        self._v = np.zeros(nj, dtype=int)
        for j in range(1, nj):
            if parents[j] >= j:
                raise UnsupportedJointError(
                    f"joint {model.names[j]!r} comes before its parent: the engine needs the "
                    "joints depth-first"
                )
        self._classify()
        #: joint of each velocity coordinate
        self._joint_of_v = np.zeros(nv, dtype=int)
        self._joint_of_v[self._v[1:]] = np.arange(1, nj)
        self._placement = np.array([p.homogeneous for p in model.jointPlacements])
        # subtrees: depth-first, the subtree of joint j is the joints j to last[j]
        last = np.arange(nj)
        size = np.ones(nj, dtype=int)
        depth = np.zeros(nj, dtype=int)
        for j in range(nj - 1, 0, -1):
            last[parents[j]] = max(last[parents[j]], last[j])
            size[parents[j]] += size[j]
        for j in range(1, nj):
            depth[j] = depth[parents[j]] + 1
        if np.any(last - np.arange(nj) + 1 != size):
            raise UnsupportedJointError(
                "the model's subtrees are not contiguous: the engine needs the joints depth-first"
            )
        self._last = last
        J = self._joint_of_v
        # below[i, j]: coordinate j's joint is coordinate i's or in its subtree
        below = (J[None, :] >= J[:, None]) & (J[None, :] <= last[J][:, None])
        self._low = np.ascontiguousarray(below.T)  # low[i, j]: joint(j) is joint(i)'s or above
        desc = below & ~np.eye(nv, dtype=bool)  # joint(j) strictly below joint(i)
        apart = ~(self._low | desc)  # on other branches: no coupling
        self._apart = apart if apart.any() else None
        self._upper = ~self._low  # where a result takes the other product
        # (nv, nv) result buffers: reused, since a fresh array of this size is mapped anew
        # by the allocator at every call, and its page faults cost more than the arithmetic
        self._buffers = (np.zeros((nv, nv)), np.zeros((nv, nv)))
        self._parent_of_v = parents[J]
        # rounds of pointer jumping: 2**rounds >= the longest path (root excluded)
        longest = int(depth.max())
        self._rounds = int(np.ceil(np.log2(longest))) if longest > 1 else 0
        frames = model.frames
        self._frame_joint = np.array([int(f.parentJoint) for f in frames], dtype=int)
        self._frame_placement = np.array([f.placement.homogeneous for f in frames])
        self._mass = np.zeros(nj)
        self._lever = np.zeros((nj, 3))
        self._rotary = np.zeros((nj, 3, 3))
        for j in range(nj):
            self._store_inertia(j, model.inertias[j])
        self._W = np.tile(np.eye(4), (nj, 1, 1))
        self._S = np.zeros((nv, 6))

    def __getstate__(self) -> dict[str, object]:
        """The state to pickle, without the result buffers (made anew when loaded)."""
        state = dict(self.__dict__)
        del state["_buffers"]
        return state

    def __setstate__(self, state: dict[str, object]) -> None:
        """Restore a pickled engine and its result buffers."""
        restore_state(self, state)
        nv = self.model.nv
        self._buffers = (np.zeros((nv, nv)), np.zeros((nv, nv)))

    # ---------------------------------------------------------------- set-up
    def _classify(self) -> None:
        """Axis and kind of every joint, checked against its transform at a test value.

        Raises:
            UnsupportedJointError: A joint that is not 1-DOF, or whose transform at 0.7
                [rad, m] is not the rotation about (translation along) its axis.
        """
        model = self.model
        q0 = pin.neutral(model)
        q = q0.copy()
        expected = np.tile(np.eye(4), (model.njoints, 1, 1))
        moves = np.zeros(model.njoints)  # the part of S that should be zero
        for j in range(1, model.njoints):
            jmodel = model.joints[j]
            kind = jmodel.shortname()
            if jmodel.nv != 1 or kind == "JointModelMimic" or jmodel.nq not in (1, 2):
                raise UnsupportedJointError(
                    f"joint {model.names[j]!r} ({kind}) is not a 1-DOF revolute or prismatic "
                    "joint: the engine without a pinocchio Data does not model it"
                )
            jdata = jmodel.createData()
            jmodel.calc(jdata, q0)
            S = np.asarray(jdata.S).reshape(6)
            turns = bool(np.linalg.norm(S[3:]) > 0.5)
            self._axis[j] = S[3:] if turns else S[:3]
            moves[j] = np.abs(S[:3] if turns else S[3:]).max()
            self._revolute[j] = turns
            self._q[j] = jmodel.idx_q
            self._pair[j] = jmodel.nq == 2
            self._v[j] = jmodel.idx_v
            test = q0.copy()
            if jmodel.nq == 2:
                test[jmodel.idx_q : jmodel.idx_q + 2] = (np.cos(TEST_VALUE), np.sin(TEST_VALUE))
                q[jmodel.idx_q : jmodel.idx_q + 2] = test[jmodel.idx_q : jmodel.idx_q + 2]
            else:
                test[jmodel.idx_q] = q[jmodel.idx_q] = TEST_VALUE
            jmodel.calc(jdata, test)
            expected[j] = jdata.M.homogeneous
        joints = np.arange(1, model.njoints)
        got = self._joint_transforms(joints, q)
        error = np.abs(got - expected[1:]).max(axis=(1, 2))
        unit = np.abs(np.linalg.norm(self._axis[1:], axis=1) - 1.0)
        bad = np.flatnonzero((error > JOINT_TOL) | (unit > JOINT_TOL) | (moves[1:] > JOINT_TOL))
        if bad.size:
            j = int(joints[bad[0]])
            raise UnsupportedJointError(
                f"joint {model.names[j]!r} ({model.joints[j].shortname()}) is not a revolute or "
                "prismatic joint about one fixed axis through its origin: the engine without a "
                "pinocchio Data does not model it"
            )

    def _joint_transforms(self, joints: np.ndarray, q: np.ndarray) -> np.ndarray:
        """The motions Jᵢ(qᵢ) of some joints, (len(joints), 4, 4)."""
        out = np.tile(np.eye(4), (len(joints), 1, 1))
        a = self._axis[joints]
        turns = self._revolute[joints]
        iq = self._q[joints]
        pair = self._pair[joints]
        if turns.any():
            r = np.flatnonzero(turns)
            ar = a[r]
            c = np.where(pair[r], q[iq[r]], np.cos(q[iq[r]]))
            s = np.where(pair[r], q[np.minimum(iq[r] + 1, q.size - 1)], np.sin(q[iq[r]]))
            outer = ar[:, :, None] * ar[:, None, :]
            R = outer + c[:, None, None] * (np.eye(3) - outer) + s[:, None, None] * _skew(ar)
            out[r, :3, :3] = R
        if (~turns).any():
            p = np.flatnonzero(~turns)
            out[p, :3, 3] = a[p] * q[iq[p]][:, None]
        return out

    def _store_inertia(self, j: int, inertia: pin.Inertia) -> None:
        self._mass[j] = float(inertia.mass)
        self._lever[j] = np.asarray(inertia.lever)
        self._rotary[j] = np.asarray(inertia.inertia)

    def _subtree(self, x: np.ndarray) -> np.ndarray:
        """Sums over each joint's subtree of per-joint rows x (nj, ...): reverse prefix sums.

        The subtree of j is joints j to last[j], so its sum is R[j] − R[last[j] + 1] with
        R the sums from each joint to the end (on a chain, R[j] itself: no cancellation).
        """
        R = np.zeros((x.shape[0] + 1, *x.shape[1:]))
        R[:-1] = np.cumsum(x[::-1], axis=0)[::-1]
        return R[:-1] - R[self._last + 1]

    def _path(self, x: np.ndarray) -> np.ndarray:
        """Sums over each joint's path from the root (itself included) of rows x (nj, ...).

        Pointer jumping: after round r each row holds the sum over its 2^r nearest joints
        on the path; x[0] (the root) must be zero.
        """
        up = self._parent.copy()
        out = x
        for _ in range(self._rounds):
            out = out + out[up]
            up = up[up]
        return out

    def _by_joint(self, rows: np.ndarray) -> np.ndarray:
        """Per-coordinate rows (nv, ...) as per-joint rows (nj, ...), the root's zero."""
        out = np.zeros((self.model.njoints, *rows.shape[1:]))
        out[self._joint_of_v] = rows
        return out

    def _support(self, joints: np.ndarray) -> np.ndarray:
        """(len(joints), nv) masks of the coordinates that move each joint (the root: none)."""
        mask = self._low[self._v[joints]]
        mask[joints == 0] = False
        return mask

    def set_inertia(self, joint: int, inertia: pin.Inertia) -> None:
        """Put a new body on ``joint`` (the model's and the engine's arrays)."""
        self.model.inertias[joint] = inertia
        self._store_inertia(joint, inertia)

    # ---------------------------------------------------------------- placements
    def kinematics(self, q: np.ndarray) -> None:
        """The joint placements of ``q`` (world), by pointer jumping (module docstring)."""
        q = np.asarray(q, dtype=float)
        nj = self.model.njoints
        local = self._placement.copy()
        if nj > 1:
            joints = np.arange(1, nj)
            local[1:] = self._placement[1:] @ self._joint_transforms(joints, q)
        local[0] = np.eye(4)
        up = self._parent.copy()
        W = local
        for _ in range(self._rounds):  # W[i]: joint i in the frame of joint up[i]
            W = W[up] @ W
            up = up[up]
        self._W = W

    def joint_rotation(self, joint: int) -> np.ndarray:
        """Rotation of a joint frame in the world."""
        return self._W[joint, :3, :3].copy()

    def _frame_poses(self, frames: np.ndarray) -> np.ndarray:
        return self._W[self._frame_joint[frames]] @ self._frame_placement[frames]

    def frame_placement(self, frame: int) -> pin.SE3:
        """Placement of a frame in the world."""
        T = self._frame_poses(np.array([frame]))[0]
        return pin.SE3(T[:3, :3].copy(), T[:3, 3].copy())

    def frame_placements(self, frames: Sequence[int]) -> list[pin.SE3]:
        """:meth:`frame_placement` of several frames."""
        T = self._frame_poses(np.asarray(frames, dtype=int))
        return [pin.SE3(t[:3, :3].copy(), t[:3, 3].copy()) for t in T]

    # ---------------------------------------------------------------- Jacobians
    def jacobians(self, q: np.ndarray) -> None:
        """Placements and the world motion subspaces S (nv, 6) of ``q``."""
        self.kinematics(q)
        J = self._joint_of_v
        W = self._W[J]
        axis = np.einsum("nij,nj->ni", W[:, :3, :3], self._axis[J])
        point = W[:, :3, 3]
        turns = self._revolute[J]
        S = np.zeros((J.size, 6))
        S[turns, 3:] = axis[turns]
        S[turns, :3] = _cross(point[turns], axis[turns])
        S[~turns, :3] = axis[~turns]
        self._S = S

    def _expressed(
        self, columns: np.ndarray, pose: np.ndarray, reference: pin.ReferenceFrame
    ) -> np.ndarray:
        """World motion columns (..., n, 6) at the origin as a frame's Jacobian (..., 6, n)."""
        lin, ang = columns[..., :3], columns[..., 3:]
        if reference == pin.WORLD:
            return np.swapaxes(columns, -1, -2)
        point = pose[..., None, :3, 3]
        lin = lin + _cross(ang, point)  # the velocity of the frame's origin
        if reference == pin.LOCAL:
            Rt = pose[..., :3, :3].swapaxes(-1, -2)
            lin_t, ang_t = np.swapaxes(lin, -1, -2), np.swapaxes(ang, -1, -2)
            return np.concatenate([Rt @ lin_t, Rt @ ang_t], axis=-2)
        if reference == pin.LOCAL_WORLD_ALIGNED:
            return np.concatenate([np.swapaxes(lin, -1, -2), np.swapaxes(ang, -1, -2)], axis=-2)
        raise InvalidOptionError(
            f"reference must be pin.LOCAL, pin.WORLD or pin.LOCAL_WORLD_ALIGNED, got {reference!r}"
        )

    def joint_jacobian(self, joint: int, reference: pin.ReferenceFrame) -> np.ndarray:
        """Jacobian (6, nv) of a joint frame (its supporting columns; zeros elsewhere)."""
        columns = self._S * self._support(np.array([joint]))[0][:, None]
        return self._expressed(columns, self._W[joint], reference)

    def frame_jacobian(self, frame: int, reference: pin.ReferenceFrame) -> np.ndarray:
        """Jacobian (6, nv) of a frame."""
        return self.frame_jacobians([frame], reference)[0]

    def frame_jacobians(self, frames: Sequence[int], reference: pin.ReferenceFrame) -> np.ndarray:
        """Jacobians (len(frames), 6, nv) of several frames."""
        ids = np.asarray(frames, dtype=int)
        pose = self._frame_poses(ids)
        columns = self._S[None] * self._support(self._frame_joint[ids])[:, :, None]
        return self._expressed(columns, pose, reference)

    # ---------------------------------------------------------------- bodies in the world
    def _gravity(self) -> np.ndarray:
        gravity = self.model.gravity
        if np.any(np.asarray(gravity.angular)):
            raise InvalidOptionError(
                f"model.gravity must have no angular part, got {np.asarray(gravity.vector)}"
            )
        return np.asarray(gravity.linear, dtype=float)

    def _moments(self) -> np.ndarray:
        """First moments m·c of the bodies in the world, (nj, 3)."""
        W = self._W
        com = np.einsum("nij,nj->ni", W[:, :3, :3], self._lever) + W[:, :3, 3]
        return self._mass[:, None] * com

    def _external(self, fext: Sequence[pin.Force] | None) -> np.ndarray | None:
        """External forces in the world at its origin, (nj, 6), or None (none)."""
        if fext is None:
            return None
        local = np.array([np.asarray(f.vector) for f in fext], dtype=float).reshape(-1, 6)
        if not local.any():
            return None
        W = self._W
        R, p = W[:, :3, :3], W[:, :3, 3]
        force = np.einsum("nij,nj->ni", R, local[:, :3])
        torque = np.einsum("nij,nj->ni", R, local[:, 3:]) + _cross(p, force)
        return np.concatenate([force, torque], axis=1)

    # ---------------------------------------------------------------- statics
    def gravity_derivatives(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Generalised gravity and its derivative (module docstring)."""
        return self.static_torque_derivatives(q, None)

    def static_torque_derivatives(
        self, q: np.ndarray, fext: Sequence[pin.Force] | None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Static torque and its derivative, the forces following their joints."""
        self.jacobians(q)
        g = self._gravity()
        J = self._joint_of_v
        S = self._S
        v, w = S[:, :3], S[:, 3:]
        mass = self._subtree(self._mass)[J]  # subtree masses, per coordinate
        moment = self._subtree(self._moments())[J]  # subtree first moments
        G = np.concatenate([-mass[:, None] * g, -_cross(moment, g)], axis=1)
        world = self._external(fext)
        E = None if world is None else -self._subtree(world)[J]
        F = G if E is None else G + E
        tau = np.einsum("ij,ij->i", S, F)
        X = np.concatenate(
            [
                mass[:, None] * _cross(w, g),
                (moment @ g)[:, None] * w - np.einsum("ij,ij->i", w, moment)[:, None] * g,
            ],
            axis=1,
        )
        A = _force_cross(S, G) + X
        B = np.zeros_like(S)
        B[:, 3:] = -_cross(mass[:, None] * v + _cross(w, moment), g)
        if E is not None:
            B += _force_cross(S, E)
        dtau, other = self._buffers
        np.matmul(A, S.T, out=dtau)
        np.matmul(S, B.T, out=other)
        np.copyto(dtau, other, where=self._upper)
        if self._apart is not None:
            dtau[self._apart] = 0.0
        return tau, dtau

    # ---------------------------------------------------------------- dynamics
    def _body_inertias(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The bodies at the placements: masses, first moments, inertias about the origin.

        Returns:
            (nj,) [kg], (nj, 3) [kg·m] and (nj, 3, 3) [kg·m²], in the world.
        """
        W = self._W
        R = W[:, :3, :3]
        h = self._moments()
        com = np.einsum("nij,nj->ni", R, self._lever) + W[:, :3, 3]
        rotary = R @ self._rotary @ R.swapaxes(1, 2)
        sq = np.einsum("ni,ni->n", com, com)
        about_origin = rotary + self._mass[:, None, None] * (
            sq[:, None, None] * np.eye(3) - com[:, :, None] * com[:, None, :]
        )
        return self._mass, h, about_origin

    @staticmethod
    def _inertia_times(
        mass: np.ndarray, h: np.ndarray, rotary: np.ndarray, motion: np.ndarray
    ) -> np.ndarray:
        """Spatial inertias (m, h, I_O) times motions (..., 6): (m·v − h × ω, h × v + I_O·ω)."""
        v, w = motion[..., :3], motion[..., 3:]
        lin = mass[..., None] * v - _cross(h, w)
        ang = _cross(h, v) + np.einsum("...ij,...j->...i", rotary, w)
        return np.concatenate([lin, ang], axis=-1)

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """Joint-space inertia M(q) (nv, nv), full and symmetric (CRBA in the world frame)."""
        self.jacobians(q)
        mass, h, rotary = self._body_inertias()
        J = self._joint_of_v
        Mc = self._subtree(mass)[J]
        hc = self._subtree(h)[J]
        Ic = self._subtree(rotary)[J]
        Fc = self._inertia_times(Mc, hc, Ic, self._S)
        M, P = self._buffers
        np.matmul(Fc, self._S.T, out=P)
        np.copyto(M, P)  # P[i, j] for j an ancestor of i (or i itself)
        np.copyto(M, P.T, where=self._upper)
        if self._apart is not None:
            M[self._apart] = 0.0
        return M

    def rnea(
        self,
        q: np.ndarray,
        v: np.ndarray,
        a: np.ndarray,
        fext: Sequence[pin.Force] | None = None,
    ) -> np.ndarray:
        """Inverse dynamics τ(q, v, a) (RNEA in the world frame, module docstring)."""
        self.jacobians(q)
        S = self._S
        v = np.asarray(v, dtype=float)
        a = np.asarray(a, dtype=float)
        V = self._path(self._by_joint(S * v[:, None]))  # body twists (nj, 6)
        bias = _motion_cross(V[self._parent_of_v], S) * v[:, None]
        gravity = np.concatenate([-self._gravity(), np.zeros(3)])
        A = gravity + self._path(self._by_joint(S * a[:, None] + bias))
        mass, h, rotary = self._body_inertias()
        f = self._inertia_times(mass, h, rotary, A) + _force_cross(
            V, self._inertia_times(mass, h, rotary, V)
        )
        world = self._external(fext)
        if world is not None:
            f -= world
        F = self._subtree(f)[self._joint_of_v]
        return np.einsum("ij,ij->i", S, F)

    def kinetic_energy(self, q: np.ndarray, v: np.ndarray) -> float:
        """½·Σ V_b·(I_b·V_b) [J]."""
        self.jacobians(q)
        V = self._path(self._by_joint(self._S * np.asarray(v, dtype=float)[:, None]))
        mass, h, rotary = self._body_inertias()
        return 0.5 * float(np.einsum("ij,ij->", V, self._inertia_times(mass, h, rotary, V)))

    def potential_energy(self, q: np.ndarray) -> float:
        """−Σ m·gᵀ·c [J] over the moving bodies (the root's, fixed, left out as Pinocchio does)."""
        self.kinematics(q)
        return -float(self._moments()[1:].sum(axis=0) @ self._gravity())
