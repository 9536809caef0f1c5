"""Workspace error maps: linearisation error and tip deflection over a grid of joint angles."""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from .core import Payload, Wrench, as_payload, bind_wrenches, program
from .exceptions import InvalidOptionError, OutputError, ParameterError
from .files import atomic_output_dir
from .kinematics.batch import (
    check_batch_memory,
    check_payload_batch,
    model_deflections,
    model_joint_deflections,
)
from .validation import (
    DEFAULT_CHUNK,
    Workers,
    check_chunk_size,
    check_workers,
    chunk_bounds,
)

if TYPE_CHECKING:
    from matplotlib.colors import Normalize
    from matplotlib.figure import Figure

    from .core import ArmModel

__all__ = [
    "CHANNELS",
    "MAP_FILES",
    "ErrorMap",
    "error_map",
    "joint_ranges",
    "write_error_map",
]

#: Channels of the last axis of :meth:`ErrorMap.as_array` (and of ``error_map.npy``).
CHANNELS = (
    "theta1",  # [rad]
    "theta2",  # [rad]
    "x_rigid",  # [m], tip of the rigid arm in O0
    "y_rigid",  # [m]
    "z_rigid",  # [m]
    "linearization_error",  # [m], |p_lin − p_exact|
    "tip_deflection",  # [m], |p_exact − p_rigid|
)

#: Units of :data:`CHANNELS`.
UNITS = ("rad", "rad", "m", "m", "m", "m", "m")

#: The files :func:`write_error_map` writes (``semiflex map`` checks ``--out`` for them first).
MAP_FILES = ("error_map.npy", "error_map.json", "linearization_error.png", "tip_deflection.png")

#: Floats per grid point that :func:`error_map` allocates (checked against the memory
#: budget before it does): the grid and its angles (6), the masses (2), three tip positions
#: (9), two maps (2) and the difference of two positions (3).
MAP_ROW_FLOATS = 22

#: Largest grid drawn in a figure, per axis (the arrays keep the full resolution).
PLOT_POINTS = 400


@dataclass(frozen=True)
class ErrorMap:
    """Tip errors of an arm over a grid of its two joint angles.

    Entry ``[i, j]`` of every grid array belongs to θ = (theta1[i], theta2[j]).

    Attributes:
        theta1: Grid of the first joint angle, shape (N,) [rad].
        theta2: Grid of the second joint angle, shape (N,) [rad].
        rigid: Tip position of the rigid arm in O0, shape (N, N, 3) [m].
        linearization_error: |p_lin − p_exact|, first-order (eq 19) minus exact tip
            position, both with the deflection of the arm's model, shape (N, N) [m].
        tip_deflection: |p_exact − p_rigid|, how far the load moves the tip, (N, N) [m].
        payload: Mass hanging at the tip [kg] (of the payload body, if one was given).
        seconds: Time the evaluation took [s].
    """

    theta1: NDArray[np.float64]
    theta2: NDArray[np.float64]
    rigid: NDArray[np.float64]
    linearization_error: NDArray[np.float64]
    tip_deflection: NDArray[np.float64]
    payload: float
    seconds: float = field(default=0.0, compare=False)

    @property
    def resolution(self) -> int:
        """Grid points per joint, N."""
        return int(self.theta1.size)

    def as_array(self) -> NDArray[np.float64]:
        """All of it as one (N, N, 7) array, channels :data:`CHANNELS`."""
        t1, t2 = np.meshgrid(self.theta1, self.theta2, indexing="ij")
        return np.concatenate(
            [
                t1[..., None],
                t2[..., None],
                self.rigid,
                self.linearization_error[..., None],
                self.tip_deflection[..., None],
            ],
            axis=-1,
        )

    def worst(self, channel: str) -> tuple[float, float, float]:
        """Largest value of ``linearization_error`` or ``tip_deflection`` and its (θ1, θ2).

        Returns:
            (value [m], θ1 [rad], θ2 [rad]).
        """
        values = getattr(self, channel)
        i, j = np.unravel_index(int(np.argmax(values)), values.shape)
        return float(values[i, j]), float(self.theta1[i]), float(self.theta2[j])


def joint_ranges(arm: ArmModel) -> tuple[tuple[float, float], tuple[float, float]]:
    """The swept range of each of the two joints: its limits [rad], clipped to [−π, π].

    Continuous joints (no limits) sweep [−π, π], which covers every pose.

    Raises:
        InvalidOptionError: The arm does not have exactly two actuated joints.
    """
    n = len(arm.joint_names)
    if n != 2:
        raise InvalidOptionError(
            f"an error map sweeps two joints; this arm has {n}: {arm.joint_names}"
        )
    return joint_range(arm, 0), joint_range(arm, 1)


def joint_range(arm: ArmModel, k: int) -> tuple[float, float]:
    """The range of actuated joint k: its limits [rad], clipped to [−π, π] (continuous: ±π)."""
    model = arm.model
    joint = model.joints[model.getJointId(arm.joint_names[k])]
    lo, hi = -math.pi, math.pi
    if not arm.layout.continuous_joints[k]:
        lo = max(lo, float(model.lowerPositionLimit[joint.idx_q]))
        hi = min(hi, float(model.upperPositionLimit[joint.idx_q]))
    if not hi > lo:
        lo, hi = -math.pi, math.pi
    return lo, hi


def _resolution(resolution: object) -> int:
    if isinstance(resolution, bool) or not isinstance(resolution, int | np.integer):
        raise ParameterError(f"resolution must be an integer >= 2, got {resolution!r}")
    if resolution < 2:
        raise ParameterError(f"resolution must be an integer >= 2, got {resolution!r}")
    return int(resolution)


def error_map(
    arm: ArmModel,
    resolution: int = 500,
    payload: float | Payload = 1.0,
    chunk_size: int = DEFAULT_CHUNK,
    workers: Workers = None,
    loads: Sequence[Wrench] = (),
) -> ErrorMap:
    """Linearisation error and tip deflection over an N × N grid of the two joint angles.

    Each chunk of grid points goes through the arm's deflection model once (its links'
    deflection, and its joints' when it has compliant ones: the joints then sit at
    θ + Δθ), then through the compiled chain three times (exact, first-order, rigid at θ),
    positions only.

    Args:
        arm: A two-joint arm with a deflection model (e.g. the reference arm).
        resolution: Grid points per joint N, >= 2; θ over :func:`joint_ranges`.
        payload: Mass hanging at the tip [kg], >= 0, or a :class:`~semiflex_pin.Payload`.
        chunk_size: Configurations evaluated at once.
        workers: Passed to the deflection model's batch of each chunk (processes of the
            nonlinear beam model), as in :func:`semiflex_pin.kinematics.deflection_batch`.
        loads: External wrenches (:class:`~semiflex_pin.Wrench`), the same at every grid
            point.

    Returns:
        The map.

    Raises:
        ParameterError: A resolution below 2, a negative payload, or ``workers`` not None
            or an integer >= 1.
        ShapeError: A payload that is not a single number.
        NonFiniteError: A NaN or inf payload.
        InvalidOptionError: Not two joints, no deflection model attached, or a chunk size
            below 1.
        UnknownNameError: A wrench at a frame the arm does not have.
    """
    n = _resolution(resolution)
    chunk = check_chunk_size(chunk_size)
    workers = check_workers(workers)
    # the grid, its angles and masses, three tip positions and two maps, their differences
    check_batch_memory(
        n * n, chunk, MAP_ROW_FLOATS, f"error_map(resolution={n})", "a lower resolution"
    )
    (lo1, hi1), (lo2, hi2) = joint_ranges(arm)
    theta1 = np.linspace(lo1, hi1, n)
    theta2 = np.linspace(lo2, hi2, n)
    start_time = time.perf_counter()
    t1, t2 = np.meshgrid(theta1, theta2, indexing="ij")
    thetas = np.stack([t1.ravel(), t2.ravel()], axis=1)
    body = payload if isinstance(payload, Payload) and not payload.is_point else None
    load = as_payload(payload).mass
    thetas, masses = check_payload_batch(arm, thetas, np.full(n * n, load))
    wrenches = tuple(w.wrench for w in bind_wrenches(arm, loads))
    exact, linear = program(arm, None, False), program(arm, None, True)
    count = n * n
    p_exact, p_lin, p_rigid = (np.empty((count, 3)) for _ in range(3))
    work_e, work_l = exact.work(min(chunk, count)), linear.work(min(chunk, count))
    zero = np.zeros((1, *arm.deflection_shape))
    for begin, end in chunk_bounds(count, chunk):
        tc = thetas[begin:end]
        pc = body if body is not None else masses[begin:end]
        eps = model_deflections(arm, tc, pc, begin, workers, wrenches)
        dth = model_joint_deflections(arm, tc, pc, workers, wrenches)
        moved = tc if dth is None else tc + dth
        exact.positions(moved, eps, p_exact[begin:end], work_e)
        linear.positions(moved, eps, p_lin[begin:end], work_l)
        exact.positions(tc, np.broadcast_to(zero, eps.shape), p_rigid[begin:end], work_e)
    lin_error = np.linalg.norm(p_lin - p_exact, axis=1).reshape(n, n)
    deflection = np.linalg.norm(p_exact - p_rigid, axis=1).reshape(n, n)
    return ErrorMap(
        theta1=theta1,
        theta2=theta2,
        rigid=p_rigid.reshape(n, n, 3),
        linearization_error=lin_error,
        tip_deflection=deflection,
        payload=load,
        seconds=time.perf_counter() - start_time,
    )


# ---------------------------------------------------------------------- figures
def _figure(emap: ErrorMap, channel: str, label: str, title: str, log: bool) -> Figure:
    from matplotlib.colors import LogNorm, Normalize
    from matplotlib.figure import Figure

    values = getattr(emap, channel)
    step = max(1, math.ceil(emap.resolution / PLOT_POINTS))
    idx = np.unique(np.r_[np.arange(0, emap.resolution, step), emap.resolution - 1])
    sub = emap.rigid[np.ix_(idx, idx)]
    X, Y, C = sub[..., 0], sub[..., 1], values[np.ix_(idx, idx)]
    t2 = emap.theta2[idx]
    positive = C[C > 0]
    norm: Normalize
    if log and positive.size:
        vmax = float(positive.max())
        norm = LogNorm(vmin=max(float(positive.min()), vmax * 1e-6), vmax=vmax)
        C = np.clip(C, norm.vmin, None)
    else:
        norm = Normalize(vmin=0.0, vmax=float(C.max()) if C.size else 1.0)
    fig = Figure(figsize=(11.0, 5.0))
    axes = fig.subplots(1, 2, sharex=True, sharey=True)
    meshes = []
    for ax, keep, name in (
        (axes[0], t2 >= 0, "θ2 ≥ 0 (elbow one way)"),
        (axes[1], t2 <= 0, "θ2 ≤ 0 (elbow the other way)"),
    ):
        meshes.append(
            ax.pcolormesh(
                X[:, keep], Y[:, keep], C[:, keep], norm=norm, shading="gouraud", cmap="viridis"
            )
        )
        ax.set_title(name)
        ax.set_xlabel("x in O0 [m]")
        ax.set_aspect("equal")
        ax.grid(True, alpha=0.3)
    axes[0].set_ylabel("y in O0 [m] (up)")
    fig.colorbar(meshes[-1], ax=list(axes), label=label, shrink=0.9)
    fig.suptitle(title)
    return fig


def write_error_map(emap: ErrorMap, out_dir: str | os.PathLike) -> list[Path]:
    """Write the map: two heat maps (PNG) at the rigid tip positions, and the raw arrays.

    Files: ``linearization_error.png``, ``tip_deflection.png``, ``error_map.npy``
    ((N, N, 7) float64, channels :data:`CHANNELS`, entry [i, j] at (θ1_i, θ2_j)) and
    ``error_map.json`` (channels, units, payload, resolution, worst points). The set
    replaces ``out_dir`` whole or not at all (:func:`semiflex_pin.files.atomic_output_dir`):
    ``out_dir`` may hold only an earlier map.

    Args:
        emap: The map.
        out_dir: Output folder (created if missing).

    Returns:
        The paths written.

    Raises:
        OutputError: The folder or a file cannot be written, holds other files, or a figure
            cannot be drawn.
    """
    lin_worst, lin_t1, lin_t2 = emap.worst("linearization_error")
    def_worst, def_t1, def_t2 = emap.worst("tip_deflection")
    meta = {
        "file": "error_map.npy",
        "shape": [emap.resolution, emap.resolution, len(CHANNELS)],
        "layout": "entry [i, j, c]: configuration (theta1[i], theta2[j]), channel c",
        "channels": list(CHANNELS),
        "units": list(UNITS),
        "payload_kg": emap.payload,
        "resolution": emap.resolution,
        "theta1_range_rad": [float(emap.theta1[0]), float(emap.theta1[-1])],
        "theta2_range_rad": [float(emap.theta2[0]), float(emap.theta2[-1])],
        "max_linearization_error_m": {"value": lin_worst, "theta_rad": [lin_t1, lin_t2]},
        "max_tip_deflection_m": {"value": def_worst, "theta_rad": [def_t1, def_t2]},
        "seconds": emap.seconds,
    }
    with atomic_output_dir(out_dir, MAP_FILES) as staging:
        np.save(staging.path("error_map.npy"), emap.as_array())
        staging.path("error_map.json").write_text(
            json.dumps(meta, indent=2, ensure_ascii=False) + "\n"
        )
        for channel, label, title, log in (
            (
                "linearization_error",
                "|p_lin − p_exact| [m]",
                f"Tip error of the first-order model (eq 19) vs exact, payload {emap.payload:g} kg",
                True,
            ),
            (
                "tip_deflection",
                "|p_exact − p_rigid| [m]",
                f"Tip deflection under self-weight and a {emap.payload:g} kg payload",
                False,
            ),
        ):
            try:
                fig = _figure(emap, channel, label, title, log)
                fig.savefig(staging.path(f"{channel}.png"), dpi=110)
            except (OSError, MemoryError):
                raise
            except Exception as err:  # matplotlib failures become one clear error
                raise OutputError(f"cannot draw the {channel} map: {err!r}") from err
    return staging.written
