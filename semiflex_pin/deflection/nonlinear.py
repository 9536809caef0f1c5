"""Geometrically nonlinear beam statics: each flexible link as a chain of co-rotating segments.

:class:`SegmentedBeams` is the model behind ``BeamModel(..., nonlinear=True, segments=k)``.
Every flexible link becomes k straight beam segments of length h = L/k along its axis, each
a *linear* beam (the compliance of :func:`~semiflex_pin.deflection.beam_compliance` for a
segment of length h) in its own frame, which moves with everything before it: the link's
virtual deflection joints repeated k times on a private copy of the Pinocchio model. The
static equilibrium K·z = −g(θ, z) of that model (springs K on the virtual joints z, g the
generalised gravity of all bodies and the payload in the deformed configuration, gravity
keeping its direction) is found by Newton's method with the analytic tangent K + ∂g/∂z from
``pinocchio.computeGeneralizedGravityDerivatives``, with load stepping where a full step
fails. Its result is given back as the deflection rows of the original arm: for each link
the exact transform from O_i^I to the deformed link end, so exact forward kinematics of
the original arm with those rows puts the tip where the segmented model has it.
"""

from __future__ import annotations

import contextlib
import math
import multiprocessing
import os
import weakref
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin
from scipy.linalg.lapack import dgesv as _dgesv
from scipy.linalg.lapack import dposv as _dposv

from ..exceptions import ConvergenceError, InvalidOptionError, ParameterError, ShapeError
from ..urdf import BLOCKS, ROW_ORDER
from ..validation import check_workers
from .compliance import beam_compliance

if TYPE_CHECKING:
    from .beam import BeamModel

__all__ = [
    "Equilibrium",
    "SegmentedBeams",
    "check_segments",
    "check_workers",
    "moment_weights",
    "run_parallel",
    "shutdown_workers",
    "worker_pool",
    "worker_environment",
]

#: Where each segment's block of virtual joints sits, as a fraction of the segment from its
#: start. At 2/3 a segment bent to constant curvature κ puts its end at the exact arc's
#: chord to O(h⁴) (x: h − (1 − ρ)κ²h³/2 = sin(κh)/κ + O(h⁵) for ρ = 2/3), so the tip
#: converges as 1/k³; a block at the segment's end (ρ = 1) converges as 1/k² with about
#: 30 times the error at k = 32 (measured on the tip-loaded elastica).
BLOCK_AT = 2.0 / 3.0

#: Newton stops when its step is at most this fraction of the largest coordinate: with
#: quadratic convergence the coordinates are then exact to rounding.
STEP_TOLERANCE = 1e-10

#: Newton iterations per load step before the step is declared failed.
MAX_ITERATIONS = 30

#: Smallest load increment (fraction of the full load) before giving up.
MIN_LOAD_STEP = 1.0 / 1024.0

#: Index of each deflection parameter in the 6-vector (δx, δy, δz, rx, ry, rz).
_SIX = {name: r for r, name in enumerate(ROW_ORDER["spatial"])}

_JOINT_MODELS = {
    ("prismatic", (1.0, 0.0, 0.0)): pin.JointModelPX,
    ("prismatic", (0.0, 1.0, 0.0)): pin.JointModelPY,
    ("prismatic", (0.0, 0.0, 1.0)): pin.JointModelPZ,
    ("revolute", (1.0, 0.0, 0.0)): pin.JointModelRX,
    ("revolute", (0.0, 1.0, 0.0)): pin.JointModelRY,
    ("revolute", (0.0, 0.0, 1.0)): pin.JointModelRZ,
}


def moment_weights(segments: int) -> np.ndarray:
    """Weights of the k + 1 segment ends (x = s·h) that lump a uniform distributed moment.

    A lateral offset e of a link's mass makes its uniform weight w also a distributed moment
    μ = e × w. A moment on the body between two blocks acts as a moment at the segment end
    x_s = s·h, whose linear tip response is that of the continuous beam (rotation μ·x_s/EI,
    deflection μ·(L·x_s − x_s²/2)/EI): a quadrature of μ·φ(x) with φ of degree ≤ 2. The
    trapezoid rule (the two lumps of each segment at the offset e) misses the deflection by
    −1/(4k²); these weights, the trapezoid with Gregory's end corrections to second
    differences (Simpson's rule at k = 2, its 3/8 rule at k = 3), integrate quadratics
    exactly, so that the segmented model's small-load limit is the linear model's.
    k = 1 has two nodes only: the trapezoid (1/2, 1/2), which leaves −1/4 of the offset's
    deflection.

    Args:
        segments: k >= 1.

    Returns:
        Shape (k + 1,), in units of h, summing to k (the total moment is kept).
    """
    k = check_segments(segments)
    w = np.ones(k + 1)
    w[[0, -1]] = 0.5
    if k == 1:
        return w
    # T − (h/12)(∇f_k − Δf_0) − (h/24)(∇²f_k + Δ²f_0)
    w[[0, 1]] += np.array([-1.0, 1.0]) / 12.0
    w[[-1, -2]] += np.array([-1.0, 1.0]) / 12.0
    w[[0, 1, 2]] -= np.array([1.0, -2.0, 1.0]) / 24.0
    w[[-1, -2, -3]] -= np.array([1.0, -2.0, 1.0]) / 24.0
    return w


#: Shares of the configurations per worker process in :func:`run_parallel` (load balance:
#: configurations that need load steps take longer).
CHUNKS_PER_WORKER = 4

#: Environment of the worker processes: one BLAS thread each (OpenBLAS runs large Newton
#: solves on several threads, which is slower than one when the workers fill the cores).
WORKER_ENVIRONMENT = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}


@contextlib.contextmanager
def worker_environment() -> Iterator[None]:
    """:data:`WORKER_ENVIRONMENT` in ``os.environ`` while worker processes start."""
    saved = {name: os.environ.get(name) for name in WORKER_ENVIRONMENT}
    os.environ.update(WORKER_ENVIRONMENT)
    try:
        yield
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


def _context() -> multiprocessing.context.BaseContext:
    """The start method of the workers: ``forkserver`` where the platform has it, else spawn.

    The forkserver forks cheap children from a clean process (not this one and its
    threads); it preloads ``__main__`` (its default) and this module.
    """
    if "forkserver" in multiprocessing.get_all_start_methods():
        context = multiprocessing.get_context("forkserver")
        context.set_forkserver_preload(["__main__", __name__])
        return context
    return multiprocessing.get_context("spawn")


_WORKER: SegmentedBeams | None = None


def _start_worker(solver: SegmentedBeams) -> None:
    global _WORKER
    _WORKER = solver


def _work(kind: str, thetas: np.ndarray, payloads: np.ndarray, gravity: np.ndarray) -> np.ndarray:
    if _WORKER is None:  # pragma: no cover - only a worker started by run_parallel calls this
        raise RuntimeError("no solver in this process: _work runs in run_parallel's workers")
    return _WORKER.solve_many(kind, thetas, payloads, gravity)


def run_parallel(
    solver: SegmentedBeams,
    kind: str,
    thetas: np.ndarray,
    payloads: np.ndarray,
    gravity: np.ndarray,
    workers: int,
) -> np.ndarray:
    """:meth:`SegmentedBeams.solve_many` with the configurations split over processes.

    A ``concurrent.futures.ProcessPoolExecutor`` of ``workers`` processes (fewer when there
    are fewer configurations), started from Python's ``forkserver`` (``spawn`` where there
    is none) with :data:`WORKER_ENVIRONMENT`, so each uses one BLAS thread. Each worker
    receives a pickled copy of the solver (its model and arrays, not the arm) once, then
    :data:`CHUNKS_PER_WORKER` consecutive shares of the configurations per worker, solved
    in order; the results are put back in order. The pool stays up for the next call on
    the same solver with the same ``workers`` (:func:`shutdown_workers` stops it; the
    solver's model is the one captured at its construction, as for every call). Every
    equilibrium is solved from z = 0 exactly as in this process, so the output equals
    ``workers=1`` bit for bit (as long as BLAS rounds alike with one thread and with
    several, i.e. for models below the size where OpenBLAS uses threads, about nv = 130).
    An error in a worker (e.g. a :class:`ConvergenceError`) is raised here, the one of the
    first failing configuration in order. Starting the pool costs about 0.1 s once the
    forkserver runs (the first call of a session starts it: about 1 s), once per solver
    and size; a forkserver started earlier by other code keeps its own environment.

    Args:
        solver: The segmented model.
        kind: ``"rows"`` or ``"jacobian"`` (see :meth:`SegmentedBeams.solve_many`).
        thetas: Checked joint angles, shape (N, n) [rad].
        payloads: Checked payloads, shape (N,) [kg].
        gravity: Gravity in the world frame, (3,) [m/s²].
        workers: Number of processes, >= 1.

    Returns:
        As :meth:`SegmentedBeams.solve_many`.
    """
    workers = min(int(workers), len(thetas))
    shares = np.array_split(np.arange(len(thetas)), min(len(thetas), CHUNKS_PER_WORKER * workers))
    pool = _pool(solver, workers)
    try:
        with worker_environment():  # a new pool's processes start at the first submits
            futures = [
                pool.submit(_work, kind, thetas[share], payloads[share], gravity)
                for share in shares
            ]
        return np.concatenate([future.result() for future in futures])
    except BrokenProcessPool:
        shutdown_workers()  # the next call starts a new pool
        raise


#: The pool of the last :func:`run_parallel` call, the solver it serves (weakly) and its size.
_POOL: tuple[ProcessPoolExecutor, weakref.ref[SegmentedBeams], int] | None = None


def _pool(solver: SegmentedBeams, workers: int) -> ProcessPoolExecutor:
    """The worker pool for ``solver``: the last one when it serves the same solver and size.

    Keeping it saves starting processes and pickling the solver at every call (about 0.1 s
    of a 1 s batch here); a call for another solver or size shuts it down first.
    """
    global _POOL
    if _POOL is not None:
        pool, served, size = _POOL
        if served() is solver and size == workers:
            return pool
        shutdown_workers()
    pool = ProcessPoolExecutor(
        workers, mp_context=_context(), initializer=_start_worker, initargs=(solver,)
    )
    _POOL = (pool, weakref.ref(solver), workers)
    return pool


def worker_pool() -> ProcessPoolExecutor | None:
    """The pool :func:`run_parallel` keeps for its next call, or None when none runs."""
    return None if _POOL is None else _POOL[0]


def shutdown_workers() -> None:
    """Stop the worker processes that :func:`run_parallel` keeps between calls (if any).

    They also stop when the interpreter exits; call this to free them earlier.
    """
    global _POOL
    if _POOL is not None:
        _POOL[0].shutdown(wait=True)
        _POOL = None


def check_segments(segments: object) -> int:
    """The number of segments per link as an int >= 1, or a ParameterError naming it."""
    if isinstance(segments, (bool, np.bool_)) or not isinstance(segments, (int, np.integer)):
        raise ParameterError(f"segments must be an integer >= 1, got {segments!r}")
    if segments < 1:
        raise ParameterError(f"segments must be an integer >= 1, got {segments!r}")
    return int(segments)


@dataclass(frozen=True)
class Equilibrium:
    """A static equilibrium of the segmented model.

    Attributes:
        theta: Joint angles, shape (n,) [rad].
        payload: Mass hanging at the tip frame [kg].
        z: Virtual-joint coordinates, shape (m, k, b) [m, rad]: link, segment (base to tip),
            joint of the block in chain order (``urdf.BLOCKS``).
        q: Configuration of :attr:`SegmentedBeams.model` at the equilibrium.
        iterations: Newton iterations in all load steps.
        load_steps: Load increments taken (1: the full load at once).
    """

    theta: np.ndarray
    payload: float
    z: np.ndarray
    q: np.ndarray
    iterations: int
    load_steps: int


class SegmentedBeams:
    """The flexible links of a :class:`~semiflex_pin.deflection.BeamModel` as k segments each.

    **Model.** :attr:`model` is built with Pinocchio's API from ``arm.model``: every joint
    and frame is copied, and the deflection block of each flexible link (length L, axis u
    from the link's frame to O_i^I) is replaced by k blocks of the same virtual joints, one
    per segment of length h = L/k, at :data:`BLOCK_AT` = 2/3 of the segment: segment s runs
    from its start, rigidly 2h/3 along u to its block, then rigidly h/3 to its end, where
    segment s + 1 starts. Segment frames have the orientation of O_i^I (undeformed) and the
    block joints are the link's (δx, δy, dφ) or (δx, δy, δz, dφ, dβ, dψ) of ``urdf.BLOCKS``;
    whatever the original block carried (the next joint, fixed bodies, frames such as the
    tip and ``<link>_actual``) hangs from the last segment's end. A block has the
    stiffness K = C_b⁻¹, C_b = S⁻¹·C(h)·S⁻ᵀ the segment's tip compliance C(h) in O_i^I
    (rotated from the beam frame as in the linear model; planar arms keep the in-plane
    rows) moved from the segment's end to the block (S: the rigid lever of length h/3),
    so that the linear response of every segment is exactly the beam's. nv of the model is
    n + m·k·b (b = 3 planar, 6 spatial): Pinocchio's ``createData`` grows as nv³, so keep k
    moderate on spatial arms (ur5 at k = 8: nv = 102).

    **Mass.** With ``include_self_weight`` the link's URDF mass m leaves the rigid body of
    its joint and is spread as the linear model spreads it (the beam model's
    :attr:`~semiflex_pin.deflection.BeamModel.link_weights`, a
    :class:`~semiflex_pin.deflection.LinkWeight`), so that the total mass and the centre of
    mass stay the URDF's: with a the axial position of the centre of mass and e its offset
    from the axis, a fraction f = 2·min(a, L − a)/L is uniform along the axis and the rest,
    (1 − f)·m, is a point mass at the end nearer to the centre of mass (x = L if a > L/2,
    else x = 0); all of it sits at the lateral offset e. (A centre of mass beyond an end
    puts all of m there, rigidly.) The uniform part of each segment is lumped as two equal
    point masses at h/6 from either end: the one near the segment's start rides on the body
    before the segment's block, the other (beyond the block) on the body after it. A
    segment's end then carries half its weight and the fixed-end moment w·h²/12, which makes
    the segment's linear response to its own weight exactly the uniform-load formula. The
    lateral offset e (a distributed moment e × w) acts through the lumps' offsets: the
    lumps on the body between blocks s and s + 1 sit at e·w_s/n_s (:func:`moment_weights`,
    n_s their share of a segment's lumps), which makes its linear response exact for
    k >= 2; k = 1 leaves −1/4 of the deflection the offset causes. So for any k (k >= 2 with
    a lateral offset) the small-load limit of the model is the linear beam model's.
    :meth:`mass_points` lists the lumps. The lumps are point masses: by default the model
    has no rotary inertia (statics need none); ``section_inertia`` gives each link's
    sections a rotary inertia I_s, of which every lump of share w of the link's mass
    carries w·I_s (it changes no gravity term, so the equilibria stay the same). Mass and
    centre of mass are the URDF's; the inertia about the centre of mass is I_s plus the
    lumps' own, :meth:`lumped_inertia` (dynamics: :mod:`semiflex_pin.dynamics`). Without
    ``include_self_weight`` the link's body stays rigid on its joint: its weight loads the
    links before it, not the link itself. The payload is a point mass at the tip frame,
    added to that frame's body at each call (:meth:`set_payload`).

    **Statics.** Gravity is ``arm.model.gravity``, read at each call (dead loads). The
    equilibrium is the stationary point of the total potential U(z) + V(θ, z), with
    U = ½·Σ eᵀ·K·e the springs' energy on the segments' strains e (:meth:`strain`: z
    itself for planar blocks; spatial blocks use the rotation vector of their Euler angles
    to second order) and V the potential of gravity: ∇U(z) + g(θ, z) = 0, g the
    generalised gravity on the virtual joints (K·z = −g for planar arms). It is solved by
    Newton with the tangent ∇²U + ∂g/∂z (Pinocchio's analytic derivatives) from z = 0,
    the full load first, halving the load increment
    when a step fails (no convergence in :data:`MAX_ITERATIONS`, divergence, or an
    equilibrium whose tangent is not positive definite, i.e. unstable) and doubling it
    after a success; below :data:`MIN_LOAD_STEP` it gives up.

    Attributes:
        beam: The beam model (sections, materials, options).
        segments: k, segments per flexible link.
        model: The segmented Pinocchio model (private to this object), with the frames of
            ``arm.model`` (deformed with the links; ``<link>_ideal`` stays undeformed).
        data: Its data, created once.
        stiffness: (m, b, b) stiffness of one segment's block per link, on its
            :meth:`strain`, chain order [N/m, N, N·m/rad].
        segment_joints: (m, k, b) joint ids of the segment blocks in :attr:`model`.
        segment_frames: (m, k + 1) frame ids in :attr:`model` of each link's centreline
            points: ``<link>_start`` (the link's start, oriented as its undeformed O_i^I)
            and ``<link>_seg<s>_end`` (the end of segment s, s = 1..k, same orientation
            when undeformed); the last one is the deformed link end O_i^a.
        carriers: (m,) joint of :attr:`model` that carries each link (the parent of its
            first block): body 0 of :meth:`mass_points`.
        z_q: (m·k·b,) indices of the virtual coordinates in ``q``, in the order of
            ``Equilibrium.z.ravel()``.
        z_v: The same in the velocity vector.
        payload_joint: Joint of :attr:`model` whose body carries the payload (the tip
            frame's); its inertia holds the payload of the last call.
        section_inertia: (m, 3, 3) rotary inertia I_s of each link's sections in O_i^I
            axes [kg·m²] (zeros by default).
    """

    def __init__(
        self,
        beam: BeamModel,
        segments: int = 8,
        section_inertia: np.ndarray | None = None,
    ) -> None:
        """Build the segmented model of a beam model's arm.

        Args:
            beam: A :class:`~semiflex_pin.deflection.BeamModel` (its arm, sections,
                materials, ``timoshenko`` and ``include_self_weight``).
            segments: Segments per flexible link, an integer >= 1.
            section_inertia: None (point masses only), or (m, 3, 3) the rotary inertia
                of each flexible link's sections about the centre of mass, in O_i^I axes
                [kg·m²], spread over the link's lumps by their share of its mass.

        Raises:
            ParameterError: ``segments`` not an integer >= 1.
            InvalidOptionError: A planar arm whose link bends out of its plane (the beam
                frame couples the in-plane rows with out-of-plane loads).
            ShapeError: ``section_inertia`` not of shape (m, 3, 3).
        """
        self.beam = beam
        self.segments = k = check_segments(segments)
        arm = beam.arm
        src = arm.model
        dofs = arm.dofs
        block = BLOCKS[dofs]
        chain = tuple(suffix for suffix, _, _ in block)
        nb = len(block)
        rows = ROW_ORDER[dofs]
        self._dofs = dofs
        self._rows_in_chain = np.array([chain.index(r) for r in rows])
        six = np.array([_SIX[r] for r in rows])
        others = np.array([r for r in range(6) if r not in six], dtype=int)
        infos = arm.extended.flexible
        m = len(infos)
        lengths = arm.link_lengths
        if section_inertia is None:
            self.section_inertia = np.zeros((m, 3, 3))
        else:
            self.section_inertia = np.array(section_inertia, dtype=float)
            if self.section_inertia.shape != (m, 3, 3):
                raise ShapeError(
                    f"section_inertia must have shape ({m}, 3, 3) [kg·m²] (one per flexible "
                    f"link), got {self.section_inertia.shape}"
                )

        # ---- per link: geometry of the axis, segment stiffness
        first = {src.getJointId(info.joints[0]): i for i, info in enumerate(infos)}
        in_block = {src.getJointId(j) for info in infos for j in info.joints}
        self.stiffness = np.zeros((m, nb, nb))
        self._h = lengths / k
        self._u = np.zeros((m, 3))  # axis in O_i^I
        self._start: list[pin.SE3] = []  # segment 1's start frame in its parent joint frame
        self._parent = np.zeros(m, dtype=int)  # source joint carrying the link
        self._rho = rho = BLOCK_AT
        self._tail: list[pin.SE3] = []  # segment end in its block's frame
        for i, info in enumerate(infos):
            j0 = src.getJointId(info.joints[0])
            parent = src.parents[j0]
            link_frame = src.frames[arm.frame_id(info.link)]
            ideal = src.jointPlacements[j0]  # O_i^I in the parent joint frame
            start = pin.SE3(ideal.rotation, link_frame.placement.translation)
            self._u[i] = ideal.rotation.T @ (ideal.translation - start.translation) / lengths[i]
            self._start.append(start)
            self._parent[i] = parent
            Rb = beam.beam_rotations[i]
            C, _ = beam_compliance(
                self._h[i],
                beam.sections[info.link],
                beam.materials[info.link],
                beam.timoshenko,
            )
            B = np.zeros((6, 6))
            B[:3, :3] = B[3:, 3:] = Rb
            Crot = B @ C @ B.T
            # compliance at the block, (1 − ρ)·h before the segment end: C_b = S⁻¹·C·S⁻ᵀ
            tail = (1.0 - rho) * self._h[i] * self._u[i]
            self._tail.append(pin.SE3(np.eye(3), tail))
            S_inv = np.eye(6)
            S_inv[:3, 3:] = pin.skew(tail)
            Crot = S_inv @ Crot @ S_inv.T
            if others.size and np.abs(Crot[np.ix_(six, others)]).max() > 1e-12 * np.abs(Crot).max():
                raise InvalidOptionError(
                    f"nonlinear=True needs link {info.link!r} of this planar arm to bend in "
                    f"the plane of its rows {rows}, but its beam frame (columns x, y, z in "
                    f"O_i^I: {np.round(Rb, 6).tolist()}) couples them with out-of-plane "
                    "loads; use dofs='spatial'"
                )
            K_rows = np.linalg.inv(Crot[np.ix_(six, six)])
            K_rows = 0.5 * (K_rows + K_rows.T)
            # rows → chain order
            perm = self._rows_in_chain
            K_chain = np.zeros((nb, nb))
            K_chain[np.ix_(perm, perm)] = K_rows
            self.stiffness[i] = K_chain

        # ---- the segmented model
        new = pin.Model()
        new.gravity = src.gravity
        new_of = {0: 0}
        end_of: dict[int, pin.SE3] = {}  # link end in the frame of the joint replacing a block
        identity = pin.SE3.Identity()
        self.segment_joints = np.zeros((m, k, nb), dtype=int)
        for j in range(1, src.njoints):
            if j in first:
                i = first[j]
                info = infos[i]
                prev = new_of[src.parents[j]]
                for s in range(k):
                    for b, (suffix, jtype, axis) in enumerate(block):
                        if b > 0:
                            placement = pin.SE3.Identity()
                        elif s == 0:
                            start = self._start[i]
                            placement = pin.SE3(
                                start.rotation,
                                start.translation + rho * self._h[i] * start.rotation @ self._u[i],
                            )
                        else:
                            placement = pin.SE3(np.eye(3), self._h[i] * self._u[i])
                        prev = new.addJoint(
                            prev,
                            _JOINT_MODELS[(jtype, axis)](),
                            placement,
                            f"{info.link}_seg{s + 1}_{suffix}",
                        )
                        self.segment_joints[i, s, b] = prev
                new_of[src.getJointId(info.joints[-1])] = prev
                end_of[src.getJointId(info.joints[-1])] = self._tail[i]
                continue
            if j in in_block:
                continue
            parent = src.parents[j]
            new_of[j] = new.addJoint(
                new_of[parent],
                src.joints[j],
                end_of.get(parent, identity) * src.jointPlacements[j],
                src.names[j],
            )

        # ---- frames: every frame on a copied joint, a block's frames at the link's end
        frame_of = {0: 0}
        for f, frame in enumerate(src.frames):
            if f == 0 or frame.parentJoint not in new_of:
                continue
            frame_of[f] = new.addFrame(
                pin.Frame(
                    frame.name,
                    new_of[frame.parentJoint],
                    frame_of.get(frame.parentFrame, 0),
                    end_of.get(frame.parentJoint, identity) * frame.placement,
                    frame.type,
                )
            )
        self.carriers = np.array([new_of[int(p)] for p in self._parent], dtype=int)
        self.segment_frames = np.zeros((m, k + 1), dtype=int)
        for i, info in enumerate(infos):
            self.segment_frames[i, 0] = new.addFrame(
                pin.Frame(
                    f"{info.link}_start",
                    int(self.carriers[i]),
                    self._start[i],
                    pin.FrameType.OP_FRAME,
                )
            )
            for s in range(k):
                self.segment_frames[i, s + 1] = new.addFrame(
                    pin.Frame(
                        f"{info.link}_seg{s + 1}_end",
                        int(self.segment_joints[i, s, -1]),
                        self._tail[i],
                        pin.FrameType.OP_FRAME,
                    )
                )

        # ---- bodies: the source bodies, the flexible links' mass spread over the segments
        params = {jn: np.zeros(10) for jn in range(new.njoints)}
        for j, jn in new_of.items():
            if j > 0:
                Y = end_of.get(j, identity).act(src.inertias[j])
                params[jn] = params[jn] + Y.toDynamicParameters()
        urdf_links = {link.name: link for link in arm.extended.urdf.robot.links}
        for i, info in enumerate(infos):
            inertial = urdf_links[info.link].inertial
            mass = beam.link_weights[i].mass
            if not mass > 0:  # no mass, or include_self_weight=False
                continue
            link_frame = src.frames[arm.frame_id(info.link)]
            origin = np.asarray(inertial.origin if inertial.origin is not None else np.eye(4))
            inertia = inertial.inertia if inertial.inertia is not None else np.zeros((3, 3))
            R = origin[:3, :3]
            Y = pin.Inertia(mass, origin[:3, 3], R @ np.asarray(inertia) @ R.T)
            base = int(self.carriers[i])
            params[base] = params[base] - link_frame.placement.act(Y).toDynamicParameters()
            I_s = self.section_inertia[i]
            R0 = self._start[i].rotation  # O_i^I in the carrier's frame
            for jn, point, lump_mass in self.mass_points(i):
                I_b = R0 @ I_s @ R0.T if jn == base else I_s  # segment bodies: O_i^I axes
                lump = pin.Inertia(lump_mass, point, lump_mass / mass * I_b)
                params[jn] = params[jn] + lump.toDynamicParameters()
        scale = max(float(np.abs(p[0])) for p in params.values()) or 1.0
        for jn in range(1, new.njoints):
            p = params[jn]
            if abs(p[0]) <= 1e-12 * scale:
                new.inertias[jn] = pin.Inertia.Zero()
            else:
                new.inertias[jn] = pin.Inertia.FromDynamicParameters(p)
        self.model = new
        self.data = new.createData()

        # ---- index maps
        tip = new.frames[new.getFrameId(arm.tip_frame)]
        self.payload_joint = tip.parentJoint
        self._payload_point = tip.placement.translation.copy()
        self._payload_body = new.inertias[self.payload_joint].copy()
        base_frame = src.frames[arm.frame_id(arm.base_frame)]
        self._base_inv = base_frame.placement.inverse()  # world → O0 (O0 is fixed to it)
        self._theta_joints = [new.getJointId(name) for name in arm.joint_names]
        self._theta_q = np.array([new.joints[j].idx_q for j in self._theta_joints])
        self._theta_v = np.array([new.joints[j].idx_v for j in self._theta_joints])
        self._continuous = np.array([new.joints[j].nq == 2 for j in self._theta_joints])
        ids = self.segment_joints.ravel()
        self.z_q = np.array([new.joints[int(j)].idx_q for j in ids], dtype=int)
        self.z_v = np.array([new.joints[int(j)].idx_v for j in ids], dtype=int)
        self._q0 = pin.neutral(new)
        self._zz = np.ix_(self.z_v, self.z_v)
        self._ztheta = np.ix_(self.z_v, self._theta_v)
        self._K = np.zeros((ids.size, ids.size))
        for i in range(m):
            for s in range(k):
                a = (i * k + s) * nb
                self._K[a : a + nb, a : a + nb] = self.stiffness[i]
        # per segment (link-major): its stiffness, and where its block sits in the tangent
        self._K_seg = np.repeat(self.stiffness, k, axis=0)  # (m·k, b, b)
        first_row = np.arange(m * k)[:, None, None] * nb
        self._blocks = (
            (first_row + np.arange(nb)[None, :, None]).repeat(nb, axis=2),
            (first_row + np.arange(nb)[None, None, :]).repeat(nb, axis=1),
        )
        rot = [b for b, (_, jtype, _) in enumerate(block) if jtype == "revolute"]
        self._rot_z = np.zeros(ids.size, dtype=bool)
        self._rot_z.reshape(m, k, nb)[:, :, rot] = True
        self._zshape = (m, k, nb)
        # block-to-link-end offsets d_s = (k − s + 1 − ρ)·h·u of segment s = 1..k, (m, k, 3)
        steps = (k - rho - np.arange(k))[None, :, None]
        self._d = steps * (self._h[:, None] * self._u)[:, None, :]  # (m, k, 3)

    def mass_points(self, i: int) -> list[tuple[int, np.ndarray, float]]:
        """Where flexible link i's mass goes: (joint, point, mass) per point mass.

        ``joint`` is the joint of :attr:`model` whose body carries the lump: the link's
        carrier (:attr:`carriers`, point in its frame) or the last joint of segment s's
        block (``segment_joints[i, s - 1, -1]``, frame at the block, 2h/3 into the
        segment, axes of O_i^I). The distribution is the beam model's
        :class:`~semiflex_pin.deflection.LinkWeight`; see the class docstring for the
        lumping and :func:`moment_weights` for the offsets of the lumps. Empty when the
        link has no mass on its beam (``include_self_weight=False`` or no inertial).

        Args:
            i: Index of the flexible link, 0 to m − 1.

        Returns:
            (joint id, point [m] (3,), mass [kg]) per lump; the masses sum to the link's.
        """
        mass = self.beam.link_weights[i].mass
        if not mass > 0:
            return []
        joints = [int(self.carriers[i])] + [int(j) for j in self.segment_joints[i, :, -1]]
        return [(joints[body], point, mass * share) for body, point, share in self._lumps(i)]

    def lumped_inertia(self, i: int) -> np.ndarray:
        """Inertia of link i's point masses about the link's centre of mass [kg·m²].

        In O_i^I axes, undeformed; the lumps of :meth:`mass_points` without the rotary
        inertia of the sections. For a link of mass m with the centre of mass at axial
        position a and lateral offset e (:class:`~semiflex_pin.deflection.LinkWeight`, a
        fraction f of m uniform) it is the continuous distribution's
        :meth:`~semiflex_pin.deflection.LinkWeight.inertia` plus the lumping's own
        excess f·m·(h²/36·(1 − u·uᵀ) + (g_k/k)·(|e|²·1 − e·eᵀ)): two lumps of m/(2k) at
        h/6 from a segment's ends spread it by (h/3)² instead of h²/12, and the moment
        weights w_s (:func:`moment_weights`) move the lumps of node s by (w_s/n_s − 1)·e
        off the centre of mass's line, g_k = Σ_s n_s·(w_s/n_s − 1)² (n_s = 1/2 at the
        ends, 1 inside: g_1 = 0, g_2 = 2/9, g_3 = 3/32, g_4 = 1/8, g_k = 35/288 for k >= 5).

        Args:
            i: Index of the flexible link, 0 to m − 1.
        """
        weight = self.beam.link_weights[i]
        if not weight.mass > 0:
            return np.zeros((3, 3))
        start, step = self._start[i], self._h[i] * self._u[i]
        total = pin.Inertia.Zero()
        for body, point, share in self._lumps(i):
            # from the link's start in O_i^I axes: body 0 is the carrier's frame, body s
            # sits at (s − 1 + ρ)·h·u with the axes of O_i^I
            if body == 0:
                x = start.rotation.T @ (point - start.translation)
            else:
                x = point + (body - 1 + self._rho) * step
            total = total + pin.Inertia(weight.mass * share, x, np.zeros((3, 3)))
        return np.array(total.inertia)

    def _lumps(self, i: int) -> list[tuple[int, np.ndarray, float]]:
        """Where link i's mass goes: (body, point in that body's joint frame, share of m).

        Body 0 is the joint that carries the link, body s (1..k) the one after segment s's
        block (its frame at the block, 2h/3 into the segment). See :meth:`mass_points`.
        """
        weight = self.beam.link_weights[i]
        k, h, u, L = self.segments, self._h[i], self._u[i], self._h[i] * self.segments
        start = self._start[i]
        a, e, f = weight.axial, weight.offset, weight.uniform

        def at(body: int, x: float, offset: np.ndarray) -> np.ndarray:
            """Point at axial position x [m] from the link's start, in the body's frame."""
            if body == 0:
                return start.translation + start.rotation @ (x * u + offset)
            return (x - (body - 1 + self._rho) * h) * u + offset

        if f == 0.0:  # the centre of mass beyond an end: all of m rigidly there
            body = k if a >= L else 0
            return [(body, at(body, a, e), 1.0)]
        # the lumps on body s carry the moment of node s: their offset is e·w_s/(h·n_s),
        # n_s = 1 interior (two lumps of half a segment), 1/2 at the ends (one lump)
        w = moment_weights(k)
        lump = np.full(k + 1, 1.0)
        lump[[0, -1]] = 0.5
        node_offset = (w / lump)[:, None] * e
        points = []
        for s in range(1, k + 1):
            points.append((s - 1, at(s - 1, (s - 1) * h + h / 6, node_offset[s - 1]), f / (2 * k)))
            points.append((s, at(s, s * h - h / 6, node_offset[s]), f / (2 * k)))
        if weight.point is not None:  # (1 − f)·m at the nearer end
            body = k if weight.point >= L else 0
            points.append((body, at(body, weight.point, e), 1.0 - f))
        return points

    # ------------------------------------------------------------------ equilibrium
    def _configure(self, theta: np.ndarray, payload: float) -> np.ndarray:
        """``q`` with θ and z = 0; the payload on its body."""
        self.set_payload(payload)
        return self.configuration(theta)

    def configuration(self, theta: np.ndarray, z: np.ndarray | None = None) -> np.ndarray:
        """``q`` of :attr:`model` from checked joint angles θ (n,) [rad] and coordinates z.

        Args:
            theta: Joint angles, shape (n,) [rad].
            z: Virtual coordinates in the order of :attr:`z_q` (any shape of that size)
                [m, rad]; None: zero (undeformed).
        """
        q = self._q0.copy()
        self.set_theta(q, theta)
        if z is not None:
            q[self.z_q] = np.ravel(z)
        return q

    def set_theta(self, q: np.ndarray, theta: np.ndarray) -> None:
        """Write joint angles θ (n,) [rad] into ``q`` in place (continuous joints: cos, sin)."""
        c = self._continuous
        if c.any():
            q[self._theta_q[~c]] = theta[~c]
            q[self._theta_q[c]] = np.cos(theta[c])
            q[self._theta_q[c] + 1] = np.sin(theta[c])
        else:
            q[self._theta_q] = theta

    def set_payload(self, payload: float) -> None:
        """Put a point mass at the tip frame, replacing the last one (0: none).

        Args:
            payload: Checked mass [kg], >= 0.
        """
        if payload > 0:
            point = pin.Inertia(payload, self._payload_point, np.zeros((3, 3)))
            self.model.inertias[self.payload_joint] = self._payload_body + point
        else:
            self.model.inertias[self.payload_joint] = self._payload_body

    # ------------------------------------------------------------------ springs
    def strain(self, z: np.ndarray) -> np.ndarray:
        """The strain measure of each segment's block, shape (m, k, b), chain order.

        Planar: the block's coordinates (δx, δy, dφ) themselves. Spatial: (δx, δy, δz) and
        the rotation vector of Rz(dφ)·Ry(dβ)·Rx(dψ) to second order (Baker–Campbell–
        Hausdorff), (dφ − dβ·dψ/2, dβ + dφ·dψ/2, dψ − dφ·dβ/2) about (z, y, x): the
        Euler angles alone would twist a rod bent in an oblique plane by dφ·dβ/2 per
        segment (a first-order error in k of the tip's rotation).

        Args:
            z: Segment coordinates, shape (m, k, b) or flat [m, rad].
        """
        E = np.array(z, dtype=float).reshape(self._zshape)
        if self._dofs == "spatial":
            phi, beta, psi = E[..., 3].copy(), E[..., 4].copy(), E[..., 5].copy()
            E[..., 3] -= 0.5 * beta * psi
            E[..., 4] += 0.5 * phi * psi
            E[..., 5] -= 0.5 * phi * beta
        return E

    def spring_energy(self, z: np.ndarray) -> float:
        """Elastic energy ½·Σ eᵀ·K·e of the segments [J] (e: :meth:`strain`, K: stiffness)."""
        E = self.strain(z).reshape(-1, self._zshape[2])
        return 0.5 * float(np.einsum("ni,nij,nj->", E, self._K_seg, E))

    def spring_force(self, z: np.ndarray) -> np.ndarray:
        """Gradient ∂U/∂z (nz,) of :meth:`spring_energy` at flat ``z`` alone [N, N·m].

        What :meth:`springs` gives first, without the Hessian (cheaper on spatial arms).
        """
        if self._dofs == "planar":
            return self._K @ z
        J, F = self._strain_terms(z)
        return np.einsum("nji,nj->ni", J, F).ravel()

    def _strain_terms(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Spatial blocks: the strain Jacobian (m·k, 6, 6) and the forces K·e (m·k, 6)."""
        Z = z.reshape(-1, 6)
        E = self.strain(z).reshape(-1, 6)
        phi, beta, psi = Z[:, 3], Z[:, 4], Z[:, 5]
        J = np.zeros((Z.shape[0], 6, 6))  # d strain / d z per segment
        J[:, range(6), range(6)] = 1.0
        J[:, 3, 4], J[:, 3, 5] = -0.5 * psi, -0.5 * beta
        J[:, 4, 3], J[:, 4, 5] = 0.5 * psi, 0.5 * phi
        J[:, 5, 3], J[:, 5, 4] = -0.5 * beta, -0.5 * phi
        return J, np.einsum("nij,nj->ni", self._K_seg, E)

    def springs(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Gradient (nz,) and Hessian (nz, nz) of :meth:`spring_energy` at flat ``z``.

        U = ½·Σ eᵀ·K·e on the segments' strains e (:meth:`strain`): K·z and K for planar
        blocks; spatial blocks add the second-order terms of the rotation vector.

        Args:
            z: Virtual coordinates, flat (nz,) in the order of :attr:`z_q` [m, rad].

        Returns:
            (∂U/∂z [N, N·m], ∂²U/∂z² [N/m, N, N·m/rad]); the planar Hessian is the model's
            own array (do not modify it).
        """
        if self._dofs == "planar":
            return self._K @ z, self._K
        J, F = self._strain_terms(z)
        H = J.transpose(0, 2, 1) @ self._K_seg @ J
        H[:, 4, 5] -= 0.5 * F[:, 3]
        H[:, 5, 4] -= 0.5 * F[:, 3]
        H[:, 3, 5] += 0.5 * F[:, 4]
        H[:, 5, 3] += 0.5 * F[:, 4]
        H[:, 3, 4] -= 0.5 * F[:, 5]
        H[:, 4, 3] -= 0.5 * F[:, 5]
        tangent = np.zeros((z.size, z.size))
        tangent[self._blocks] = H
        return np.einsum("nji,nj->ni", J, F).ravel(), tangent

    def _newton(self, q: np.ndarray, z: np.ndarray) -> tuple[np.ndarray | None, int, str]:
        """Newton from ``z`` at the current gravity: (z, iterations, "") or (None, its, why).

        Each step solves the tangent system by Cholesky (LAPACK ``dposv``), by LU where the
        tangent is not positive definite; a converged z whose tangent is not positive
        definite is an unstable equilibrium and counts as a failure.
        """
        model, data, zq, zv = self.model, self.data, self.z_q, self.z_v
        if not z.size:  # no flexible link
            return z, 0, ""
        for it in range(1, MAX_ITERATIONS + 1):
            q[zq] = z
            dg = pin.computeGeneralizedGravityDerivatives(model, data, q)
            force, stiffness = self.springs(z)
            residual = force + data.g[zv]
            tangent = stiffness + dg.take(zv, 0).take(zv, 1)
            _, step, info = _dposv(tangent, residual)
            stable = info == 0
            if not stable:
                _, _, step, info = _dgesv(tangent, residual)
                if info != 0:
                    return None, it, "the tangent stiffness is singular"
            z = z - step
            size = float(np.abs(step).max(initial=0.0))
            if not math.isfinite(size) or np.abs(z[self._rot_z]).max(initial=0.0) > math.pi:
                return None, it, "Newton's method diverged"
            if size <= STEP_TOLERANCE * float(np.abs(z).max(initial=0.0)):
                if not stable:
                    return None, it, "the equilibrium found is unstable (buckling)"
                q[zq] = z
                return z, it, ""
        return None, MAX_ITERATIONS, f"no convergence in {MAX_ITERATIONS} Newton iterations"

    def equilibrium(self, theta: np.ndarray, payload: float = 0.0) -> Equilibrium:
        """The static equilibrium at θ under the payload (see the class docstring).

        Args:
            theta: Joint angles, shape (n,) [rad].
            payload: Mass hanging at the tip frame [kg], >= 0.

        Returns:
            The :class:`Equilibrium` (``z``, the configuration ``q``, iteration counts).

        Raises:
            ShapeError, NonFiniteError, ParameterError: Bad ``theta`` or ``payload``.
            ConvergenceError: No stable equilibrium found (buckling, snap-through, or a
                load too large for the solver), naming the load and the configuration.
        """
        theta, payload = self.beam.check_inputs(theta, payload)
        return self._solve(theta, payload, self.beam.arm.model.gravity.linear.copy())

    def _solve(self, theta: np.ndarray, payload: float, gravity: np.ndarray) -> Equilibrium:
        """:meth:`equilibrium` at checked inputs under ``gravity`` (3,) [m/s²] in the world."""
        q = self._configure(theta, payload)
        z = np.zeros(self.z_q.size)
        reached, increment, iterations, steps = 0.0, 1.0, 0, 0
        while reached < 1.0:
            target = min(1.0, reached + increment)
            self.model.gravity = pin.Motion(np.concatenate([target * gravity, np.zeros(3)]))
            new, its, why = self._newton(q, z)
            iterations += its
            if new is not None:
                z, reached, steps = new, target, steps + 1
                increment = min(2.0 * increment, 1.0)  # grow again after a success
                continue
            increment /= 2.0
            if increment < MIN_LOAD_STEP:
                self.model.gravity = pin.Motion(np.concatenate([gravity, np.zeros(3)]))
                raise ConvergenceError(
                    f"no stable static equilibrium found for payload={payload!r} kg at "
                    f"theta={theta.tolist()} rad (segments={self.segments}): {why} at "
                    f"{target:.6g} of the full load (gravity and payload); the last "
                    f"equilibrium found was at {reached:.6g}"
                )
        q[self.z_q] = z
        return Equilibrium(
            theta=theta,
            payload=payload,
            z=z.reshape(self._zshape),
            q=q,
            iterations=iterations,
            load_steps=steps,
        )

    # ------------------------------------------------------------------ deflection rows
    def rows(self, z: np.ndarray) -> np.ndarray:
        """Deflection rows of the original arm from the segment coordinates.

        Per link, the transform from O_i^I to the end of the last segment,
        T = Trans(−L·u)·Π_s (Trans(ρh·u)·B_s·Trans((1 − ρ)h·u)) with B_s segment s's block
        and ρ = :data:`BLOCK_AT`, written as the link's block parameters: (δx, δy, dφ)
        planar, (δx, δy, δz, dψ, dβ, dφ) spatial (Trans(δ)·Rz(dφ)·Ry(dβ)·Rx(dψ)). It is
        composed as Π_s C_s with C_s = Trans(−d_s)·B_s·Trans(d_s), d_s = (k − s + 1 − ρ)·h·u
        (the block's distance to the link's end), and rotations kept as R − I, so that small
        deflections keep their relative precision (no difference of lengths).

        Args:
            z: Segment coordinates, shape (m, k, b) [m, rad] (``Equilibrium.z``).

        Returns:
            Shape (m, 3) planar or (m, 6) spatial [m, rad].
        """
        z = np.asarray(z, dtype=float).reshape(self._zshape)
        if self._dofs == "planar":  # rotations about z commute: angles add up
            phi = z[:, :, 2]
            d = self._d
            s, cm1 = np.sin(phi), -2.0 * np.sin(0.5 * phi) ** 2
            cx = z[:, :, 0] + cm1 * d[:, :, 0] - s * d[:, :, 1]
            cy = z[:, :, 1] + s * d[:, :, 0] + cm1 * d[:, :, 1]
            before = np.cumsum(phi, axis=1) - phi
            sb, cb = np.sin(before), np.cos(before)
            return np.stack(
                [(cb * cx - sb * cy).sum(axis=1), (sb * cx + cb * cy).sum(axis=1), phi.sum(axis=1)],
                axis=1,
            )
        return _spatial_rows(z, self._d)

    def deflection(self, theta: np.ndarray, payload: float = 0.0) -> np.ndarray:
        """Deflection rows of the original arm at the equilibrium (see :meth:`rows`)."""
        return self.rows(self.equilibrium(theta, payload).z)

    def batch(
        self, thetas: np.ndarray, payloads: np.ndarray, workers: int | None = None
    ) -> np.ndarray:
        """:meth:`deflection` of N configurations (checked inputs), shape (N, m, rows).

        Args:
            thetas: Joint angles, shape (N, n) [rad].
            payloads: Payload per configuration, shape (N,) [kg].
            workers: Processes to spread the configurations over (:func:`run_parallel`);
                None or 1: this process.

        Raises:
            ParameterError: A bad ``workers``.
            ConvergenceError: No equilibrium for a configuration (the first one in order).
        """
        return self._batch("rows", thetas, payloads, workers)

    def _batch(
        self, kind: str, thetas: np.ndarray, payloads: np.ndarray, workers: int | None
    ) -> np.ndarray:
        workers = check_workers(workers)
        gravity = self.beam.arm.model.gravity.linear.copy()
        if workers is None or workers == 1 or len(thetas) < 2:
            return self.solve_many(kind, thetas, payloads, gravity)
        return run_parallel(self, kind, thetas, payloads, gravity, workers)

    def solve_many(
        self, kind: str, thetas: np.ndarray, payloads: np.ndarray, gravity: np.ndarray
    ) -> np.ndarray:
        """Rows or Jacobians of N configurations in this process, under a given gravity.

        What a worker process of :func:`run_parallel` runs on its share; it needs neither
        :attr:`beam` nor the arm (a copy unpickled in a worker has neither).

        Args:
            kind: ``"rows"`` (:meth:`deflection`) or ``"jacobian"`` (:meth:`jacobian`).
            thetas: Checked joint angles, shape (N, n) [rad].
            payloads: Checked payloads, shape (N,) [kg].
            gravity: Gravity in the world frame, (3,) [m/s²].

        Returns:
            Shape (N, m, rows) or (N, m, rows, n).
        """
        m, rows, n = self._zshape[0], self._rows_in_chain.size, self._theta_v.size
        shape = (len(thetas), m, rows) + ((n,) if kind == "jacobian" else ())
        out = np.zeros(shape)
        for a, (theta, payload) in enumerate(zip(thetas, payloads)):
            eq = self._solve(theta, float(payload), gravity)
            out[a] = self.rows(eq.z) if kind == "rows" else self._jacobian_at(eq)
        return out

    def __getstate__(self) -> dict[str, object]:
        """State to pickle: the solver without :attr:`beam` and :attr:`data` (rebuilt)."""
        state = self.__dict__.copy()
        state["beam"] = None
        del state["data"]
        return state

    def __setstate__(self, state: dict[str, object]) -> None:
        """Restore a pickled solver; its Data is created anew."""
        self.__dict__.update(state)
        self.data = self.model.createData()

    # ------------------------------------------------------------------ shape
    def shape(self, theta: np.ndarray, payload: float = 0.0) -> dict[str, np.ndarray]:
        """Each flexible link's deformed centreline at the equilibrium, as segment frames.

        Args:
            theta: Joint angles, shape (n,) [rad].
            payload: Mass hanging at the tip frame [kg].

        Returns:
            Link name → (k + 1, 4, 4) poses in O0: the link's start (its frame's origin,
            oriented as its undeformed O_i^I) and the end of each segment; the last one is
            the deformed link end O_i^a. Positions are ``[..., :3, 3]`` [m].
        """
        eq = self.equilibrium(theta, payload)
        pin.framesForwardKinematics(self.model, self.data, eq.q)
        oMf = self.data.oMf
        return {
            link: np.array([(self._base_inv * oMf[int(f)]).homogeneous for f in frames])
            for link, frames in zip(self.beam.arm.flexible_links, self.segment_frames)
        }

    # ------------------------------------------------------------------ derivative
    def jacobian(self, theta: np.ndarray, payload: float = 0.0) -> np.ndarray:
        """dε/dθ at the equilibrium, by the implicit-function theorem.

        dz/dθ = −(K + ∂g/∂z)⁻¹·∂g/∂θ with K the springs' Hessian (the Newton tangent), both
        gravity derivatives from Pinocchio at the equilibrium;
        dε/dz from the last segment's local Jacobian: dp = R·v, and dφ = ω_z (planar) or
        the roll-pitch-yaw rates of ω (spatial).

        Args:
            theta: Joint angles, shape (n,) [rad].
            payload: Mass hanging at the tip frame [kg].

        Returns:
            Shape (m, rows, n) [m/rad, rad/rad].
        """
        return self._jacobian_at(self.equilibrium(theta, payload))

    def _jacobian_at(self, eq: Equilibrium) -> np.ndarray:
        """:meth:`jacobian` at an equilibrium just solved (the model's gravity is its own)."""
        model, data = self.model, self.data
        m, k, nb = self._zshape
        n = len(self._theta_v)
        if not m:
            return np.zeros((0, len(self._rows_in_chain), n))
        dg = pin.computeGeneralizedGravityDerivatives(model, data, eq.q)
        dz = -np.linalg.solve(self.springs(eq.z.ravel())[1] + dg[self._zz], dg[self._ztheta])
        pin.computeJointJacobians(model, data, eq.q)
        eps = self.rows(eq.z)
        out = np.zeros((m, eps.shape[1], n))
        for i in range(m):
            end = int(self.segment_joints[i, -1, -1])
            cols = self.z_v[i * k * nb : (i + 1) * k * nb]
            J = pin.getJointJacobian(model, data, end, pin.LOCAL)[:, cols]
            J = self._tail[i].toActionMatrixInverse() @ J  # the link end's local Jacobian
            R = self._relative_rotation(eps[i])
            dv = R @ J[:3]
            if self._dofs == "planar":
                de = np.vstack([dv[:2], J[5:6]])
            else:
                rpy = eps[i, [3, 4, 5]]
                de = np.vstack([dv, pin.rpy.computeRpyJacobianInverse(rpy, pin.LOCAL) @ J[3:]])
            out[i] = de @ dz[i * k * nb : (i + 1) * k * nb]
        return out

    def batch_jacobian(
        self, thetas: np.ndarray, payloads: np.ndarray, workers: int | None = None
    ) -> np.ndarray:
        """:meth:`jacobian` of N configurations (checked inputs), shape (N, m, rows, n).

        ``workers`` as in :meth:`batch`.
        """
        return self._batch("jacobian", thetas, payloads, workers)

    def _relative_rotation(self, row: np.ndarray) -> np.ndarray:
        if self._dofs == "planar":
            return pin.rpy.rpyToMatrix(0.0, 0.0, float(row[2]))
        return pin.rpy.rpyToMatrix(float(row[3]), float(row[4]), float(row[5]))

    def __repr__(self) -> str:
        return f"SegmentedBeams(segments={self.segments}, nv={self.model.nv})"


def _spatial_rows(z: np.ndarray, d: np.ndarray) -> np.ndarray:
    """(δx, δy, δz, dψ, dβ, dφ) of Π_s C_s per link (see :meth:`SegmentedBeams.rows`).

    ``z`` (m, k, 6), ``d`` (m, k, 3). The C_s are kept as (R − I, t) and multiplied in
    pairs, (E_a, t_a)·(E_b, t_b) = (E_a + E_b + E_a·E_b, t_a + t_b + E_a·t_b), all links
    and pairs at once, until one product per link is left.
    """
    E = _rotation_minus_identity(z[..., 3], z[..., 4], z[..., 5])  # (m, k, 3, 3)
    t = z[..., :3] + np.einsum("mkij,mkj->mki", E, d)
    while E.shape[1] > 1:
        if E.shape[1] % 2:  # pad with the identity
            E = np.concatenate([E, np.zeros_like(E[:, :1])], axis=1)
            t = np.concatenate([t, np.zeros_like(t[:, :1])], axis=1)
        Ea, Eb, ta, tb = E[:, 0::2], E[:, 1::2], t[:, 0::2], t[:, 1::2]
        t = ta + tb + np.einsum("mkij,mkj->mki", Ea, tb)
        E = Ea + Eb + Ea @ Eb
    E, t = E[:, 0], t[:, 0]
    phi = np.arctan2(E[:, 1, 0], 1.0 + E[:, 0, 0])
    beta = np.arctan2(-E[:, 2, 0], np.hypot(1.0 + E[:, 0, 0], E[:, 1, 0]))
    psi = np.arctan2(E[:, 2, 1], 1.0 + E[:, 2, 2])
    return np.column_stack([t, psi, beta, phi])


def _rotation_minus_identity(phi: np.ndarray, beta: np.ndarray, psi: np.ndarray) -> np.ndarray:
    """Rz(φ)·Ry(β)·Rx(ψ) − I for arrays of angles, accurate to rounding relative to them."""
    z = _axis_rotation_minus_identity(phi, 2)
    y = _axis_rotation_minus_identity(beta, 1)
    x = _axis_rotation_minus_identity(psi, 0)
    zy = z + y + z @ y
    return zy + x + zy @ x


def _axis_rotation_minus_identity(angle: np.ndarray, axis: int) -> np.ndarray:
    s, cm1 = np.sin(angle), -2.0 * np.sin(0.5 * angle) ** 2
    a, b = (axis + 1) % 3, (axis + 2) % 3
    E = np.zeros((*np.shape(angle), 3, 3))
    E[..., a, a] = E[..., b, b] = cm1
    E[..., b, a] = s
    E[..., a, b] = -s
    return E
