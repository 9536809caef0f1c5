"""The paper's sweep: its configurations, and the table of a sweep run on an arm."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ..exceptions import InvalidOptionError, ParameterError
from ..kinematics.batch import model_batch
from ..validation import Workers, check_payloads, check_workers

if TYPE_CHECKING:
    from ..core import ArmModel, DeflectionProvider

__all__ = [
    "DEFAULT_THETA1_OFFSET_DEG",
    "PAPER_MAX_DPX",
    "PAPER_MAX_DPY",
    "PAPER_PAYLOADS_KG",
    "PAPER_THETA1_DEG",
    "PAPER_THETA2_DEG",
    "SWEEP_COLUMNS",
    "Sweep",
    "SweepResult",
    "paper_sweep",
    "paper_sweep_grid",
    "run_sweep",
]

#: The paper's maximum |px(eq 57) − px(eq 53)| over its sweep, figure 14 [m].
PAPER_MAX_DPX = 6.3e-8
#: The paper's maximum |py(eq 58) − py(eq 54)| over its sweep, figure 15 [m].
PAPER_MAX_DPY = 2.9e-8
#: First-link angles as printed in the paper's figures: 4, 9, …, 29 [deg].
PAPER_THETA1_DEG = tuple(float(v) for v in range(4, 30, 5))
#: Second-link angles, relative to link 1: −35, −30, …, 60 [deg].
PAPER_THETA2_DEG = tuple(float(v) for v in range(-35, 61, 5))
#: Payloads hanging at the tip of link 2 [kg].
PAPER_PAYLOADS_KG = (0.0, 1.0, 2.0, 3.0)
#: The paper's first-link angles are "the angle of joint with addition 40": we read it as
#: joint angle θ1 = printed angle + 40° (44° … 69°). ``theta1_offset_deg=-40`` is the other
#: reading (θ1 = printed − 40°), 0 takes the printed angles literally.
DEFAULT_THETA1_OFFSET_DEG = 40.0

#: Columns of ``sweep.csv``, in order; SI units (angles in deg as named, rest m, rad, kg).
SWEEP_COLUMNS: tuple[str, ...] = (
    "theta1_deg",
    "theta2_deg",
    "load_kg",
    "dx1",
    "dy1",
    "dphi1",
    "dx2",
    "dy2",
    "dphi2",
    "px_exact",
    "py_exact",
    "px_lin",
    "py_lin",
    "dpx",
    "dpy",
)


# ---------------------------------------------------------------------- the sweep
@dataclass(frozen=True)
class Sweep:
    """Configurations of a sweep, one entry per configuration.

    Attributes:
        theta1_deg: Joint angle θ1 used by the kinematics [deg].
        theta2_deg: Joint angle θ2, relative to link 1 [deg].
        load_kg: Payload hanging at the tip [kg].
        theta1_offset_deg: θ1 minus the angle printed in the paper's figures [deg].
    """

    theta1_deg: np.ndarray
    theta2_deg: np.ndarray
    load_kg: np.ndarray
    theta1_offset_deg: float = DEFAULT_THETA1_OFFSET_DEG

    def __len__(self) -> int:
        return len(self.load_kg)

    @property
    def theta(self) -> np.ndarray:
        """Joint angles, shape (N, 2) [rad]."""
        return np.radians(np.stack([self.theta1_deg, self.theta2_deg], axis=-1))

    @property
    def figure_theta1_deg(self) -> np.ndarray:
        """θ1 as the paper's figures print it, θ1 − offset [deg]."""
        return self.theta1_deg - self.theta1_offset_deg


def paper_sweep(theta1_offset_deg: float = DEFAULT_THETA1_OFFSET_DEG) -> Sweep:
    """The paper's sweep: printed θ1 = 4, 9, …, 29°; θ2 = −35, −30, …, 60°; 0 … 3 kg.

    The paper says its first-link angles are "the angle of joint with addition 40". We
    read it as: the joint angle is the printed angle plus 40°, θ1 = 44°, 49°, …, 69°, so
    link 1 points 44–69° above the horizontal (``theta1_offset_deg=40``). The other reading,
    printed = joint + 40° (θ1 = −36° … −11°), is ``theta1_offset_deg=-40``.

    Args:
        theta1_offset_deg: Joint angle θ1 minus the printed angle [deg].

    Returns:
        480 configurations, ordered as the rig ran them: payload, then θ1, then θ2.

    Raises:
        ParameterError: A non-finite offset.
    """
    if not math.isfinite(theta1_offset_deg):
        raise ParameterError(f"theta1_offset_deg must be finite, got {theta1_offset_deg!r}")
    load, t1, t2 = np.meshgrid(PAPER_PAYLOADS_KG, PAPER_THETA1_DEG, PAPER_THETA2_DEG, indexing="ij")
    return Sweep(
        theta1_deg=t1.ravel() + float(theta1_offset_deg),
        theta2_deg=t2.ravel().copy(),
        load_kg=load.ravel().copy(),
        theta1_offset_deg=float(theta1_offset_deg),
    )


def paper_sweep_grid(theta1_offset_deg: float = DEFAULT_THETA1_OFFSET_DEG) -> NDArray[np.float64]:
    """The joint angles of the paper's sweep as a grid, shape (6, 20, 2) [rad].

    Rows: θ1 (outer loop), columns: θ2 = −35…60° (inner loop), 5° steps, in the order the
    rig ran them; θ1 as :func:`paper_sweep` reads the paper. The sweep that
    ``FlexibleArm.show`` gives the viewer (:meth:`semiflex_pin.viz.ArmViewer.animate_sweep`).

    Args:
        theta1_offset_deg: Joint angle θ1 minus the printed angle [deg].

    Raises:
        ParameterError: A non-finite offset.
    """
    s = paper_sweep(theta1_offset_deg)
    first = s.load_kg == s.load_kg[0]
    return s.theta[first].reshape(len(PAPER_THETA1_DEG), len(PAPER_THETA2_DEG), 2)


@dataclass
class SweepResult:
    """The table of a sweep: the columns of :data:`SWEEP_COLUMNS`, one row per configuration.

    Attributes:
        columns: Each column of :data:`SWEEP_COLUMNS` by name, shape (N,), SI units.
        sweep: The configurations.
        meta: Where the numbers come from (deflection source, bar height, θ1 offset, …).
    """

    columns: dict[str, np.ndarray]
    sweep: Sweep
    meta: dict[str, object] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.sweep)

    @property
    def max_abs_dpx(self) -> float:
        """Largest |px_lin − px_exact| over the sweep [m]."""
        return float(np.max(np.abs(self.columns["dpx"])))

    @property
    def max_abs_dpy(self) -> float:
        """Largest |py_lin − py_exact| over the sweep [m]."""
        return float(np.max(np.abs(self.columns["dpy"])))

    def table(self) -> np.ndarray:
        """The table as an (N, 15) array, columns in :data:`SWEEP_COLUMNS` order."""
        return np.stack([self.columns[c] for c in SWEEP_COLUMNS], axis=-1)

    def to_csv_text(self) -> str:
        """The table as CSV text (header line, then full-precision numbers)."""
        lines = [",".join(SWEEP_COLUMNS)]
        lines += [",".join(repr(float(v)) for v in row) for row in self.table()]
        return "\n".join(lines) + "\n"

    def summary(self) -> dict[str, object]:
        """The maxima beside the paper's, and where they occur (``summary.json``)."""
        out: dict[str, object] = {}
        for key, paper in (("dpx", PAPER_MAX_DPX), ("dpy", PAPER_MAX_DPY)):
            i = int(np.argmax(np.abs(self.columns[key])))
            value = float(abs(self.columns[key][i]))
            out[f"max_abs_{key}_m"] = value
            out[f"paper_max_abs_{key}_m"] = paper
            out[f"ratio_{key}"] = value / paper
            out[f"argmax_{key}"] = {
                "theta1_deg": float(self.columns["theta1_deg"][i]),
                "theta2_deg": float(self.columns["theta2_deg"][i]),
                "load_kg": float(self.columns["load_kg"][i]),
            }
        out["configurations"] = len(self)
        out.update(self.meta)
        return out


def run_sweep(
    arm: ArmModel,
    sweep: Sweep | None = None,
    model: DeflectionProvider | None = None,
    progress: bool = False,
    workers: Workers = None,
) -> SweepResult:
    """Deflection and tip position, exact (eq 53, 54) and linearised (eq 57, 58), per configuration.

    The deflection comes from ``model`` (default: the arm's attached
    ``arm.deflection_model``), evaluated in one batch; the tip positions from
    :meth:`ArmModel.forward_kinematics` with that deflection, exact and
    ``linearized=True``. ``dpx = px_lin − px_exact`` and ``dpy = py_lin − py_exact``.

    Args:
        arm: A planar two-joint flexible arm with two flexible links.
        sweep: The configurations (default: :func:`paper_sweep`).
        model: A deflection model, ``model.batch(thetas, payloads) -> (N, 2, 3)``.
        progress: Show a tqdm progress bar when the sweep takes more than a second.
        workers: Passed to ``model.batch(..., workers=)``: processes of the nonlinear beam
            model (see :func:`semiflex_pin.kinematics.batch.model_batch`); None: not passed.

    Returns:
        The table.

    Raises:
        ParameterError: No deflection model given and none attached, a negative payload,
            or ``workers`` not None or an integer >= 1.
        InvalidOptionError: An arm that is not planar with two joints and two flexible links.
    """
    sweep = paper_sweep() if sweep is None else sweep
    if model is None:
        model = getattr(arm, "deflection_model", None)
        if model is None:
            raise ParameterError(
                "the arm has no deflection model attached: pass model=... or attach one"
            )
    if arm.dofs != "planar" or arm.deflection_shape != (2, 3) or len(arm.joint_names) != 2:
        raise InvalidOptionError(
            f"run_sweep needs a planar arm with two joints and two flexible links, got {arm!r}"
        )
    workers = check_workers(workers)
    check_payloads(sweep.load_kg, len(sweep))
    thetas = sweep.theta
    defl = np.asarray(model_batch(model, thetas, sweep.load_kg, workers), dtype=float)
    n = len(sweep)
    exact = np.empty((n, 2))
    lin = np.empty((n, 2))
    from tqdm import tqdm

    rows = tqdm(range(n), desc="sweep", unit="config", delay=1.0, disable=not progress, leave=False)
    for i in rows:
        exact[i] = arm.forward_kinematics(thetas[i], defl[i])[:2, 3]
        lin[i] = arm.forward_kinematics(thetas[i], defl[i], linearized=True)[:2, 3]
    cols = {
        "theta1_deg": sweep.theta1_deg.astype(float),
        "theta2_deg": sweep.theta2_deg.astype(float),
        "load_kg": sweep.load_kg.astype(float),
    }
    for i, link in enumerate(("1", "2")):
        for q, name in enumerate(("dx", "dy", "dphi")):
            cols[f"{name}{link}"] = defl[:, i, q]
    cols.update(
        px_exact=exact[:, 0],
        py_exact=exact[:, 1],
        px_lin=lin[:, 0],
        py_lin=lin[:, 1],
        dpx=lin[:, 0] - exact[:, 0],
        dpy=lin[:, 1] - exact[:, 1],
    )
    return SweepResult(
        columns=cols, sweep=sweep, meta={"theta1_offset_deg": sweep.theta1_offset_deg}
    )
