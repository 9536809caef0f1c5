"""What the meshcat scenes are made of: the lazy meshcat import, input checks, geometry.

The exaggeration factor, the reach, the exaggerated centreline of a bent link and its
segment boxes, the legend panel and the camera framing; :mod:`.viewer` draws with them.
"""

from __future__ import annotations

import functools
import io
import math
import os
import types
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ..core import Payload, joint_twists, placements
from ..exceptions import MissingDependencyError, OutputError, ParameterError, ShapeError
from ..validation import as_array, check_payload

if TYPE_CHECKING:  # pragma: no cover
    from ..core import ArmModel

#: Automatic exaggeration: the largest tip displacement is shown as this fraction of the reach.
TIP_FRACTION = 0.05
#: Density of the payload sphere [kg/m³] (steel): its radius grows as mass^(1/3).
PAYLOAD_DENSITY = 7850.0
#: Vertical field of view of meshcat's default camera [deg].
CAMERA_FOV = 75.0
#: Width over height of the view the camera is framed for (wider windows show more).
ASPECT = 4.0 / 3.0

INSTALL_HINT = "pip install meshcat (it comes with pip install semiflex_pin)"


@functools.cache
def meshcat_modules() -> Any:
    """The meshcat modules and Pinocchio's visualiser, imported on first use.

    Raises:
        MissingDependencyError: meshcat is not installed.
    """
    try:
        with warnings.catch_warnings():  # meshcat 0.3 imports a deprecated pyzmq module
            warnings.simplefilter("ignore", DeprecationWarning)
            import meshcat
            import meshcat.animation
            import meshcat.geometry
            import umsgpack
            from pinocchio.visualize import MeshcatVisualizer
    except ImportError as err:
        raise MissingDependencyError(
            f"the meshcat viewer needs the meshcat package ({err}): {INSTALL_HINT}"
        ) from err

    mg = meshcat.geometry
    Geometry: Any = mg.Geometry

    class PlaneGeometry(Geometry):
        """A rectangle in the local xy plane, facing +z [m]."""

        def __init__(self, width: float, height: float) -> None:
            super().__init__()
            self.width, self.height = width, height

        def lower(self, object_data: Any) -> dict:
            return {
                "uuid": self.uuid,
                "type": "PlaneGeometry",
                "width": self.width,
                "height": self.height,
                "widthSegments": 1,
                "heightSegments": 1,
            }

    return types.SimpleNamespace(
        meshcat=meshcat,
        mg=mg,
        Animation=meshcat.animation.Animation,
        MeshcatVisualizer=MeshcatVisualizer,
        PlaneGeometry=PlaneGeometry,
        umsgpack=umsgpack,
    )


# ---------------------------------------------------------------------- input checks
def check_exaggeration(value: object) -> float | None:
    """``exaggerate`` as a float >= 0, None for automatic, or a clear error.

    Raises:
        ParameterError: Negative, non-finite or not a number.
    """
    if value is None:
        return None
    try:
        f = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        f = math.nan
    if isinstance(value, bool) or not math.isfinite(f) or f < 0.0:
        raise ParameterError(
            f"exaggerate must be a finite factor >= 0 (None: automatic), got {value!r}"
        )
    return f


def check_html_path(path: str | os.PathLike) -> Path:
    """A path where an HTML page can be written (its folder exists and is writable).

    Raises:
        OutputError: The folder is missing or read-only, or the path is a folder.
    """
    path = Path(path)
    folder = path.parent
    if path.is_dir():
        reason = "it is a folder"
    elif not folder.is_dir():
        reason = f"no folder {str(folder)!r}"
    elif not os.access(folder, os.W_OK | os.X_OK):
        reason = f"folder {str(folder)!r} is not writable"
    else:
        return path
    raise OutputError(f"cannot write the HTML page {str(path)!r}: {reason}")


def auto_exaggeration(
    tip_displacement: float, reach: float, fraction: float = TIP_FRACTION
) -> float:
    """The display factor that shows a tip displacement as about ``fraction`` of the reach.

    The factor is rounded down to 1, 2 or 5 times a power of ten, and is never below 1
    (a deflection already larger than ``fraction`` of the reach is shown to scale).

    Args:
        tip_displacement: Largest real tip displacement [m].
        reach: Reach of the arm [m].
        fraction: Wanted displayed displacement over reach.

    Returns:
        The factor (1 when there is no displacement).
    """
    if not tip_displacement > 0.0 or not reach > 0.0:
        return 1.0
    raw = fraction * reach / tip_displacement
    if raw <= 1.0:
        return 1.0
    power = 10.0 ** math.floor(math.log10(raw))
    mantissa = max(m for m in (1.0, 2.0, 5.0, 10.0) if m * power <= raw * (1 + 1e-12))
    return mantissa * power


def sweep_grid(thetas: ArrayLike, arm: ArmModel, name: str) -> NDArray[np.float64]:
    """Joint angles of a sweep, shape (N, n) or (rows, N, n) [rad] with N >= 1, or a clear error.

    Args:
        thetas: The sweep.
        arm: The arm (n joints).
        name: Name of the argument, for the messages.

    Raises:
        ShapeError: Not numeric, not of either shape, or no configuration.
        NonFiniteError: A NaN or inf.
    """
    n = len(arm.joint_names)
    what = f" [rad], one column per joint of {arm.joint_names}"
    try:
        shape = np.shape(thetas)
    except ValueError:  # ragged
        shape = ()
    if len(shape) == 3:
        grid = as_array(thetas, shape[:2] + (n,), name, what)
    else:
        grid = as_array(thetas, (shape[0] if shape else 1, n), name, what)
    if grid.shape[-2] == 0:
        raise ShapeError(f"{name} must hold at least one configuration, got shape {shape}")
    return grid


def arm_reach(arm: ArmModel) -> float:
    """Length of the polyline base frame → joint origins → tip frame of the unbent arm [m].

    The farthest the tip can get from the base: a1 + a2 = 0.9 m for the reference arm.
    """
    model, layout = arm.model, arm.layout
    data = placements(model, layout.neutral, arm.thread_data())
    tip = layout.tip_frame_id
    points = [data.oMf[layout.base_frame_id].translation]
    points += [data.oMi[j].translation for j in layout.chain(tip)]  # root → tip
    points.append(data.oMf[tip].translation)
    return float(np.linalg.norm(np.diff(np.array(points), axis=0), axis=1).sum())


def payload_parts(payload: object) -> tuple[float | Payload, float]:
    """A view's payload as the deflection models take it, and its mass [kg] (the sphere).

    Args:
        payload: A mass [kg] >= 0 or a :class:`~semiflex_pin.Payload`.

    Returns:
        The mass, or the Payload when it has a centre of mass or an inertia; its mass.

    Raises:
        ShapeError, NonFiniteError, ParameterError: Neither a mass >= 0 nor a Payload.
    """
    if isinstance(payload, Payload):
        return (payload.mass if payload.is_point else payload), payload.mass
    mass = check_payload(payload)
    return mass, mass


def payload_radius(mass: float) -> float:
    """Radius [m] of the steel payload sphere of a mass [kg] (:data:`PAYLOAD_DENSITY`)."""
    return (3.0 * mass / (4.0 * math.pi * PAYLOAD_DENSITY)) ** (1.0 / 3.0)


def nice(f: float) -> str:
    """A factor as the legend writes it: an integer, else 3 significant digits."""
    return f"{f:.0f}" if f >= 1 and f == round(f) and f < 1e6 else f"{f:.3g}"


# ---------------------------------------------------------------------- scene geometry
@dataclass
class Pose:
    """Everything drawn for one configuration: transforms by scene path, tip points."""

    transforms: dict[str, NDArray[np.float64]]
    tip_exact: NDArray[np.float64]
    tip_linearized: NDArray[np.float64]
    points: list[NDArray[np.float64]] = field(default_factory=list)
    bent: dict[str, NDArray[np.float64]] = field(default_factory=dict)


def exaggerate_centreline(
    frames: NDArray[np.float64], ideal: NDArray[np.float64], factor: float
) -> NDArray[np.float64]:
    """A link's segment frames with their departure from the straight link scaled.

    Each frame F_j (j = 0 … k) is written in the link's undeformed distal frame O_i^I,
    G_j = ideal⁻¹·F_j; the straight link would put it at s_j = (1 − j/k)·c (c the start,
    G_0's origin) with O_i^I's orientation. The shown frame keeps s_j + f·(t_j − s_j) and
    the rotation exp(f·log R_j): for the last frame, the link end, that is the deflection
    row scaled by f (planar rows exactly), as the deflected arm is drawn.

    Args:
        frames: (k + 1, 4, 4) segment frames, from ``BeamModel.shape`` (any one frame).
        ideal: (4, 4) the undeformed distal frame O_i^I in that same frame.
        factor: The display factor f.

    Returns:
        (k + 1, 4, 4) frames in O_i^I coordinates, exaggerated.
    """
    inv = np.linalg.inv(ideal)
    local = inv @ frames
    k = len(frames) - 1
    start = local[0, :3, 3]
    out = np.empty_like(local)
    for j, G in enumerate(local):
        straight = (1.0 - j / k) * start
        out[j] = np.eye(4)
        out[j, :3, 3] = straight + factor * (G[:3, 3] - straight)
        out[j, :3, :3] = pin.exp3(factor * pin.log3(G[:3, :3]))
    return out


def section_size(section: object, fallback: float) -> tuple[float, float]:
    """Extent of a beam section along the beam's y and z [m] (a bar's height and width)."""
    for y, z in (("height", "width"), ("outer_diameter", "outer_diameter")):
        if hasattr(section, y) and hasattr(section, z):
            return float(getattr(section, y)), float(getattr(section, z))
    if hasattr(section, "diameter"):
        return float(section.diameter), float(section.diameter)
    return fallback, fallback


def segment_boxes(
    frames: NDArray[np.float64], beam_rotation: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Transforms of k unit boxes, one along each chord of the centreline frames.

    Box j runs from frame j to frame j + 1: centred on the chord's midpoint, its x axis
    along the chord and scaled to its length (a box of unit length in x), its y axis the
    beam's y (the section's height) of the two frames' mean orientation, made
    perpendicular to the chord.

    Args:
        frames: (k + 1, 4, 4) frames of the centreline, oriented as O_i^I.
        beam_rotation: (3, 3) the beam frame in O_i^I (columns x, y, z), as
            ``BeamModel.beam_rotations[i]``.

    Returns:
        (k, 4, 4) transforms.
    """
    out = np.tile(np.eye(4), (len(frames) - 1, 1, 1))
    for j in range(len(frames) - 1):
        a, b = frames[j, :3, 3], frames[j + 1, :3, 3]
        chord = b - a
        length = float(np.linalg.norm(chord))
        x = chord / length if length > 0 else frames[j, :3, :3] @ beam_rotation[:, 0]
        y = (frames[j, :3, :3] + frames[j + 1, :3, :3]) @ beam_rotation[:, 1]
        y = y - (y @ x) * x
        y /= np.linalg.norm(y)
        out[j, :3, :3] = np.column_stack([x * length, y, np.cross(x, y)])
        out[j, :3, 3] = (a + b) / 2
    return out


def js_array(values: ArrayLike) -> str:
    """Numbers as a JavaScript array literal (9 significant digits)."""
    return "[" + ",".join(f"{float(v):.9g}" for v in np.ravel(values)) + "]"


def three_point(p: NDArray[np.float64]) -> list[float]:
    """A point of the model's world (z up) in three.js coordinates (y up), as meshcat draws it.

    meshcat rotates its scene by −90° about x and its camera node by +90°, so the camera's
    local coordinates and the orbit controls' target are both in this frame.
    """
    return [float(p[0]), float(p[2]), float(-p[1])]


# ---------------------------------------------------------------------- camera and legend
def view_direction(arm: ArmModel, theta: NDArray[np.float64]) -> NDArray[np.float64]:
    """Unit vector from the scene centre towards the camera, for an arm at θ.

    A planar arm is seen along its joint axes, from the side where θ turns
    counter-clockwise, raised and turned a little to show depth; a horizontal plane from
    above, tilted; a spatial arm from (1, −1.2, 0.7).
    """
    model = arm.model
    q = arm.configuration(theta, None)
    joints = [model.getJointId(name) for name in arm.joint_names]
    J, _ = joint_twists(model, q, joints, [], arm.thread_data())
    axes = []
    for a in range(len(joints)):
        w = J[3:, a]
        if np.linalg.norm(w) > 1e-9:
            axes.append(w / np.linalg.norm(w))
    up = np.array([0.0, 0.0, 1.0])
    if axes and all(np.linalg.norm(np.cross(axes[0], a)) < 1e-6 for a in axes):
        n = axes[0]
        if abs(n @ up) > 0.95:  # a horizontal plane: look down from above, tilted
            v = np.sign(n @ up) * up + 0.25 * np.array([1.0, -1.0, 0.0])
        else:
            side = np.cross(up, n)
            v = n + 0.3 * up + 0.3 * side / np.linalg.norm(side)
    else:
        v = np.array([1.0, -1.2, 0.7])
    return v / np.linalg.norm(v)


def frame_camera(
    points: NDArray[np.float64], v: NDArray[np.float64], top: float, pad: float
) -> tuple[list[float], list[float], list[float]]:
    """Camera placements that frame the points, the top fraction ``top`` left to the legend.

    Args:
        points: (N, 3) points to keep in view, in the model's world frame [m].
        v: Unit vector from the scene towards the camera (:func:`view_direction`).
        top: Fraction of the view height the legend covers.
        pad: Margin around the points [m].

    Returns:
        The static page's camera position and orbit target, and the live viewer's camera
        position (it orbits the world origin), all in three.js coordinates.
    """
    right = np.cross(-v, [0.0, 0.0, 1.0])
    if np.linalg.norm(right) < 1e-9:
        right = np.array([1.0, 0.0, 0.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, -v)
    tan_h = math.tan(math.radians(CAMERA_FOV / 2))
    frame = np.column_stack([right, up, v])
    local = points @ frame
    lo, hi = local.min(axis=0) - pad, local.max(axis=0) + pad
    centre = frame @ ((lo + hi) / 2)
    ex, ey, ez = (hi - lo) / 2
    d = ez + max(ex / (tan_h * ASPECT), ey / (tan_h * (1.0 - top)))
    # the static page looks at the centre of the scene, shifted so the legend is free
    target = centre + up * top * d * tan_h
    reach = float(np.linalg.norm(points, axis=1).max()) + pad
    live = v * reach * (0.3 + 1.0 / (tan_h * (1.0 - top)))
    return three_point(target + v * d), three_point(target), three_point(live)


def legend_panel(
    mc: Any, lines: Sequence[str], colours: Sequence[tuple[str, int]] = ()
) -> tuple[Any, NDArray[np.float64], float]:
    """A text panel for the top of the view, rendered with matplotlib.

    Args:
        mc: :func:`meshcat_modules`.
        lines: Text lines, the first in bold.
        colours: (text, colour) rows with a line sample of the colour.

    Returns:
        The meshcat mesh, its transform in the camera frame, and the fraction of the view
        height it covers.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.patches import FancyBboxPatch

    mg = mc.mg
    rows = len(lines) + len(colours)
    row_in, margin, dpi = 0.22, 0.1, 200  # [in]
    h_in = row_in * rows + 2 * margin
    fig = Figure(figsize=(8.0, h_in), dpi=dpi)
    canvas = FigureCanvasAgg(fig)
    fig.patch.set_alpha(0.0)
    ax = fig.add_axes((0, 0, 1, 1))
    ax.set_axis_off()
    ax.set_ylim(h_in, 0)
    texts = []
    y = margin + row_in / 2
    for i, text in enumerate(lines):
        style = {"fontsize": 11, "weight": "bold"} if i == 0 else {"fontsize": 9}
        texts.append((0.12, ax.text(0.12, y, text, va="center", color="#111111", **style)))
        y += row_in
    for text, colour in colours:
        ax.plot([0.12, 0.5], [y, y], color=f"#{colour:06x}", linewidth=2.5)
        texts.append((0.6, ax.text(0.6, y, text, va="center", fontsize=9, color="#111111")))
        y += row_in
    renderer = canvas.get_renderer()
    w_in = max(x + t.get_window_extent(renderer).width / dpi for x, t in texts) + 0.15
    fig.set_size_inches(w_in, h_in)
    ax.set_xlim(0, w_in)
    box = FancyBboxPatch(
        (0.02, 0.02),
        w_in - 0.04,
        h_in - 0.04,
        boxstyle="round,pad=0,rounding_size=0.05",
        facecolor="white",
        edgecolor="#999999",
        alpha=0.8,
        linewidth=0.8,
    )
    ax.add_patch(box)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", transparent=True)
    texture = mg.ImageTexture(mg.PngImage(buf.getvalue()))
    view = 2 * math.tan(math.radians(CAMERA_FOV / 2))  # view height at distance 1
    height = view * 0.042 * (rows + 0.8)
    width = min(height * w_in / h_in, 0.96 * view * ASPECT)
    height = width * h_in / w_in
    material = mg.MeshBasicMaterial(
        map=texture, transparent=True, depthTest=False, depthWrite=False
    )
    T = np.eye(4)  # camera frame: x right, y up, looking along −z
    T[:3, 3] = [0.0, view / 2 - height / 2 - 0.01 * view, -1.0]
    return mg.Mesh(mc.PlaneGeometry(width, height), material), T, height / view + 0.02
