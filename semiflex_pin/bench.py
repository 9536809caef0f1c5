"""The benchmark behind ``semiflex bench``: each speed figure, its ratio and its target."""

from __future__ import annotations

import functools
import gc
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import time
import timeit
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, replace
from functools import partial
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from .exceptions import ParameterError

if TYPE_CHECKING:
    from .arm import FlexibleArm
    from .deflection import BeamModel, NonlinearBeamModel, Section

__all__ = [
    "TABLE_COLUMNS",
    "Figure",
    "bare_fk",
    "closed_form_exact",
    "closed_form_linearized",
    "figure_cells",
    "format_table",
    "in_bare_fk",
    "main",
    "modes_floor",
    "newton_floor",
    "pinocchio_statics",
    "run_bench",
    "to_json",
]

#: Configurations of the batch figures (``--size``).
DEFAULT_SIZE = 1_000_000
#: Configurations of the peak-memory figure at the default size.
MEMORY_SIZE = 10_000_000
#: Timed repeats per figure; the median is reported (``--repeats``).
DEFAULT_REPEATS = 7
#: Environment variables that set the thread count of BLAS / OpenMP, 1 for the benchmark.
THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


@dataclass(frozen=True)
class Figure:
    """One benchmark figure.

    Attributes:
        name: What is measured.
        value: The measurement, in ``unit`` (None: not available).
        unit: Unit of ``value`` (``"us"``, ``"Mconf/s"``, ``"MB"``).
        judged: What the target applies to: ``"value"``, or the name of a ratio.
        ratio: The judged ratio (when ``judged`` is not ``"value"``).
        target: The target, e.g. ``"<= 2"``.
        ok: The target is met (None: not measured).
        note: How it was measured.
        bare_fk: A timing figure's cost in units of the run's yardstick, bare Pinocchio
            FK of the plain reference URDF measured in the same run (:func:`in_bare_fk`:
            a figure that moves with the machine's speed does not move here). None for
            figures that are not times (memory, accuracy, fitted exponents).
    """

    name: str
    value: float | None
    unit: str
    judged: str
    ratio: float | None
    target: str
    ok: bool | None
    note: str = ""
    bare_fk: float | None = None


#: Seconds per unit of a timing figure's value, or per configuration of a throughput
#: (``"x"``: the simulated second over real time, whose cost is 1/value s).
_SECONDS: dict[str, Callable[[float], float]] = {
    "us": lambda v: v * 1e-6,
    "ms": lambda v: v * 1e-3,
    "s": lambda v: v,
    "Mconf/s": lambda v: 1.0 / (v * 1e6),
    "kconf/s": lambda v: 1.0 / (v * 1e3),
    "conf/s": lambda v: 1.0 / v,
    "x": lambda v: 1.0 / v,
}


def in_bare_fk(figure: Figure, t_bare: float) -> Figure:
    """``figure`` with :attr:`Figure.bare_fk`: its time over ``t_bare`` [s].

    The time is the value for ``us``, ``ms`` and ``s``, the time per configuration for a
    throughput, the cost of one simulated second for a speed-up over real time (``x``).
    Figures in other units are returned unchanged.
    """
    seconds = _SECONDS.get(figure.unit)
    if seconds is None or figure.value is None or not figure.value > 0:
        return figure
    return replace(figure, bare_fk=seconds(figure.value) / t_bare)


# ---------------------------------------------------------------------- the baseline
def closed_form_exact(
    thetas: NDArray[np.float64], deflections: NDArray[np.float64], a: tuple[float, float]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Hand-written numpy evaluation of eq (53), (54): the exact tip position (px, py) [m].

    Args:
        thetas: (N, 2) [rad].
        deflections: (N, 2, 3) rows (δx, δy, dφ) [m, m, rad].
        a: Link lengths (a1, a2) [m].
    """
    t1 = thetas[:, 0]
    c1, s1 = np.cos(t1), np.sin(t1)
    mid = t1 + thetas[:, 1] + deflections[:, 0, 2]
    cm, sm = np.cos(mid), np.sin(mid)
    u, w = a[0] + deflections[:, 0, 0], a[1] + deflections[:, 1, 0]
    dy1, dy2 = deflections[:, 0, 1], deflections[:, 1, 1]
    return c1 * u - s1 * dy1 + cm * w - sm * dy2, s1 * u + c1 * dy1 + sm * w + cm * dy2


def closed_form_linearized(
    thetas: NDArray[np.float64], deflections: NDArray[np.float64], a: tuple[float, float]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Hand-written numpy evaluation of eq (57), (58): the first-order tip position [m]."""
    t1 = thetas[:, 0]
    t12 = t1 + thetas[:, 1]
    c1, s1, c12, s12 = np.cos(t1), np.sin(t1), np.cos(t12), np.sin(t12)
    dphi1 = deflections[:, 0, 2]
    u, w = a[0] + deflections[:, 0, 0], a[1] + deflections[:, 1, 0]
    dy1, dy2 = deflections[:, 0, 1], deflections[:, 1, 1]
    cc, ss = c12 - dphi1 * s12, s12 + dphi1 * c12
    return c1 * u - s1 * dy1 + cc * w - ss * dy2, s1 * u + c1 * dy1 + ss * w + cc * dy2


# ---------------------------------------------------------------------- timing
def _per_call(func: Callable[[], object], repeats: int, budget: float = 0.02) -> float:
    """Median time of one call [s] over ``repeats`` timed loops, after a warm-up loop."""
    number = 1
    while True:  # warm-up, and a loop long enough to time (about ``budget`` seconds)
        elapsed = timeit.timeit(func, number=number)
        if elapsed > budget or number >= 1 << 20:
            break
        number *= 4
    times = timeit.repeat(func, number=number, repeat=repeats)
    return statistics.median(times) / number


def _per_run(func: Callable[[], object], repeats: int) -> float:
    """Median wall time of one call [s] over ``repeats`` calls, after one warm-up call."""
    func()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        func()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def _check(ratio: float | None, op: str, limit: float) -> bool | None:
    if ratio is None or not math.isfinite(ratio):
        return None
    return ratio <= limit if op == "<=" else ratio >= limit


def _figure(
    name: str,
    value: float | None,
    unit: str,
    judged: str,
    ratio: float | None,
    op: str,
    limit: float,
    note: str = "",
) -> Figure:
    target = f"{op} {limit:g}"
    checked = value if judged == "value" else ratio
    return Figure(name, value, unit, judged, ratio, target, _check(checked, op, limit), note)


# ---------------------------------------------------------------------- peak memory
_MEMORY_SCRIPT = r"""
import json, resource, sys
import numpy as np
import semiflex_pin as sf
def rss():
    # peak resident set of this process image: VmHWM restarts at exec, while ru_maxrss
    # keeps the parent's peak (the benchmark process holds its own batches)
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
size, kind = int(sys.argv[1]), sys.argv[2]
arm = sf.load_reference_arm()
rng = np.random.default_rng(0)
start = rss()
thetas = rng.uniform(-np.pi, np.pi, (size, 2))
if kind == "tip":
    second = rng.uniform(0.0, 3.0, size)
    inputs = rss()
    out = arm.tip_position_batch(thetas, second)
else:
    second = rng.uniform(-1e-4, 1e-4, (size, 2, 3))
    inputs = rss()
    out = arm.forward_kinematics_batch(thetas, second)
print(json.dumps({"start": start, "inputs": inputs, "peak": rss(), "output": out.nbytes}))
"""


def _in_fresh_process(script: str, *args: object, timeout: float = 600) -> dict | None:
    """The JSON that ``script`` prints last, run in a fresh Python (one BLAS thread).

    None when the process fails, times out or prints no JSON.
    """
    env = dict(os.environ, **dict.fromkeys(THREAD_VARIABLES, "1"))
    try:
        done = subprocess.run(
            [sys.executable, "-c", script, *map(str, args)],
            capture_output=True,
            text=True,
            env=env,
            timeout=timeout,
            check=True,
        )
        result: dict = json.loads(done.stdout.strip().splitlines()[-1])
        return result
    except (subprocess.SubprocessError, OSError, ValueError, IndexError):
        return None


def _peak_memory(size: int, kind: str) -> dict | None:
    """Peak RSS of a fresh Python running one batch of ``size`` configurations."""
    return _in_fresh_process(_MEMORY_SCRIPT, size, kind)


# ---------------------------------------------------------------------- the benchmark
def bare_fk(arm: FlexibleArm, theta: NDArray[np.float64]) -> Callable[[], NDArray[np.float64]]:
    """The bench's yardstick: bare Pinocchio FK of the plain reference URDF at ``theta``.

    ``forwardKinematics`` + ``updateFramePlacement`` of the tip frame + ``.homogeneous`` on
    the URDF's own model, no input check: the least a rigid FK call costs.
    """
    import pinocchio as pin

    from .core import find_frame
    from .paper.rig import REFERENCE_URDF, data_path

    model = pin.buildModelFromUrdf(str(data_path(REFERENCE_URDF)))
    data = model.createData()
    fid = find_frame(model, arm.tip_frame)

    def bare() -> NDArray[np.float64]:
        pin.forwardKinematics(model, data, theta)
        return pin.updateFramePlacement(model, data, fid).homogeneous

    return bare


def run_bench(
    size: int = DEFAULT_SIZE,
    repeats: int = DEFAULT_REPEATS,
    memory_size: int | None = None,
    progress: Callable[[str], None] | None = None,
) -> dict:
    """Measure every figure of ``semiflex bench`` on the reference arm, in this process.

    Everything runs in this process, one thread (numpy's elementwise loops and Pinocchio are
    single-threaded; ``semiflex bench`` starts it with :data:`THREAD_VARIABLES` at 1 so that
    BLAS does not spread a matrix product over cores); the peak-memory figures run in a
    fresh subprocess.

    Args:
        size: Configurations of the batch figures, >= 1.
        repeats: Timed repeats per figure (median reported), >= 1.
        memory_size: Configurations of the peak-memory batch; None: 10 million scaled by
            ``size / 1e6`` (at least 1000).
        progress: Called with the name of each figure before it is measured.

    Returns:
        ``{"machine": {...}, "figures": [Figure as dict, ...]}``.

    Raises:
        ParameterError: ``size`` or ``repeats`` below 1.
    """
    for name, value in (("size", size), ("repeats", repeats)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise ParameterError(f"{name} must be an integer >= 1, got {value!r}")
    if memory_size is None:
        memory_size = max(1000, int(MEMORY_SIZE * size / DEFAULT_SIZE))
    say = progress or (lambda _name: None)
    figures = _measure(size, repeats, memory_size, say)
    threads = {k: os.environ.get(k) for k in THREAD_VARIABLES}
    machine = {
        "python": platform.python_version(),
        "numpy": np.__version__,
        "pinocchio": __import__("pinocchio").__version__,
        "cpu": platform.processor() or platform.machine(),
        "cores_available": os.cpu_count(),
        "single_threaded": all(v == "1" for v in threads.values()),
        "thread_variables": threads,
        "OPENBLAS_CORETYPE": os.environ.get("OPENBLAS_CORETYPE"),
        "size": size,
        "repeats": repeats,
        "memory_size": memory_size,
    }
    return {"machine": machine, "figures": [asdict(f) for f in figures]}


def _measure(size: int, repeats: int, memory_size: int, say: Callable[[str], None]) -> list:
    """Every figure of :func:`run_bench`, in order, each timing one also in bare-FK units.

    The yardstick (:func:`bare_fk`) is timed before the first figure and after the last;
    the faster of the two is the unit of :attr:`Figure.bare_fk`.
    """
    from .arm import load_reference_arm

    arm = load_reference_arm()
    rng = np.random.default_rng(2012)
    theta = np.radians([20.0, 30.0])
    bare = bare_fk(arm, theta)
    t_bare = _per_call(bare, repeats)
    thetas = rng.uniform(-np.pi, np.pi, (size, 2))
    steps: list[tuple[str, Callable[[], list[Figure]]]] = [
        ("single FK", lambda: _single_fk_figures(arm, theta, t_bare, repeats)),
        ("batch FK", lambda: _batch_fk_figures(arm, thetas, rng, repeats)),
        ("deflection model + FK", lambda: _tip_figures(arm, theta, thetas, rng, repeats)),
        ("compensated IK", lambda: [_ik_figure(arm, rng, repeats)]),
        ("ur5", lambda: _ur5_figures(repeats)),
        ("long chains and scaling", lambda: _chain_figures(repeats) + _scaling_figures()),
        (
            "nonlinear beams",
            lambda: _nonlinear_figures(size, repeats) + _nonlinear_floor_figures(repeats),
        ),
        ("special engines", lambda: _engine_figures(repeats)),
        ("vibration", lambda: _dynamics_figures(repeats)),
        ("finite-element anchors", lambda: _fe_anchor_figures(repeats)),
        ("identification", lambda: _identification_figures(repeats)),
        ("peak memory", lambda: _memory_figures(memory_size)),
    ]
    figures: list[Figure] = []
    for name, step in steps:
        say(name)
        figures += step()
    t_bare = min(t_bare, _per_call(bare, repeats))
    return [in_bare_fk(figure, t_bare) for figure in figures]


def _single_fk_figures(
    arm: FlexibleArm, theta: NDArray[np.float64], t_bare: float, repeats: int
) -> list[Figure]:
    """Single exact and linearised FK on the reference arm against bare Pinocchio."""
    import pinocchio as pin

    eps = np.array([[2.0e-6, -3.0e-4, -8.0e-4], [1.0e-6, -1.5e-4, -5.0e-4]])
    q = arm.configuration(theta, eps)
    tip = arm.frame_id(arm.tip_frame)

    def floor() -> NDArray[np.float64]:
        pin.forwardKinematics(arm.model, arm.data, q)
        return pin.updateFramePlacement(arm.model, arm.data, tip).homogeneous

    t_floor = _per_call(floor, repeats)
    t_exact = _per_call(lambda: arm.forward_kinematics(theta, eps), repeats)
    t_lin = _per_call(lambda: arm.forward_kinematics(theta, eps, linearized=True), repeats)
    return [
        _figure(
            "single exact FK call",
            t_exact * 1e6,
            "us",
            "exact / bare Pinocchio",
            t_exact / t_bare,
            "<=",
            2,
            f"bare Pinocchio on the plain URDF (FK + tip frame + .homogeneous): "
            f"{t_bare * 1e6:.3f} us; the same on the extended model (8 joints with the "
            f"virtual ones, no base change, no input check): {t_floor * 1e6:.3f} us = "
            f"{t_floor / t_bare:.2f} x bare",
        ),
        _figure(
            "single linearised FK call",
            t_lin * 1e6,
            "us",
            "linearised / exact",
            t_lin / t_exact,
            "<=",
            3,
        ),
    ]


def _batch_fk_figures(
    arm: FlexibleArm, thetas: NDArray[np.float64], rng: np.random.Generator, repeats: int
) -> list[Figure]:
    """Batch FK of N random configurations against the hand-written closed forms."""
    size = len(thetas)
    deflections = rng.uniform(-1.0, 1.0, (size, 2, 3)) * np.array([1e-5, 1e-3, 3e-3])
    a = (float(arm.link_lengths[0]), float(arm.link_lengths[1]))
    t_be = _per_run(lambda: arm.forward_kinematics_batch(thetas, deflections), repeats)
    t_bl = _per_run(
        lambda: arm.forward_kinematics_batch(thetas, deflections, linearized=True), repeats
    )
    t_ce = _per_run(lambda: closed_form_exact(thetas, deflections, a), repeats)
    t_cl = _per_run(lambda: closed_form_linearized(thetas, deflections, a), repeats)
    throughput = size / (t_be + t_bl) / 1e6
    closed = size / (t_ce + t_cl) / 1e6
    return [
        _figure(
            "batch exact + linearised FK, (N, 4, 4) poses",
            throughput,
            "Mconf/s",
            "value",
            None,
            ">=",
            2,
            f"N = {size}: exact {t_be / size * 1e9:.0f} ns + linearised {t_bl / size * 1e9:.0f} "
            "ns per configuration",
        ),
        _figure(
            "batch vs hand-written closed forms",
            throughput,
            "Mconf/s",
            "batch / closed forms",
            throughput / closed,
            ">=",
            0.5,
            f"numpy eq (53), (54) + (57), (58), positions only: {closed:.2f} Mconf/s "
            f"({t_ce / size * 1e9:.0f} + {t_cl / size * 1e9:.0f} ns per configuration)",
        ),
    ]


def _tip_figures(
    arm: FlexibleArm,
    theta: NDArray[np.float64],
    thetas: NDArray[np.float64],
    rng: np.random.Generator,
    repeats: int,
) -> list[Figure]:
    """The deflection model with exact FK: one call and a batch."""
    size, payload = len(thetas), 1.0
    t_tip = _per_call(lambda: arm.tip_position(theta, payload), repeats)
    t_defl = _per_call(lambda: arm.deflection(theta, payload), repeats)
    payloads = rng.uniform(0.0, 3.0, size)
    t_tb = _per_run(lambda: arm.tip_position_batch(thetas, payloads), repeats)
    t_db = _per_run(lambda: arm.deflection_batch(thetas, payloads), repeats)
    return [
        _figure(
            "single deflection model + exact FK (tip_position)",
            t_tip * 1e6,
            "us",
            "value",
            None,
            "<=",
            20,
            f"of which the deflection model {t_defl * 1e6:.1f} us ({arm.deflection_model!r})",
        ),
        _figure(
            "batch deflection model + exact FK (tip_position_batch)",
            size / t_tb / 1e6,
            "Mconf/s",
            "value",
            None,
            ">=",
            1,
            f"N = {size}; the deflection model alone: {size / t_db / 1e6:.2f} Mconf/s",
        ),
    ]


def _memory_figures(memory_size: int) -> list[Figure]:
    """Peak memory of the two batches in a fresh process (see :data:`_MEMORY_SCRIPT`)."""
    figures = []
    for kind, name in (
        ("tip", f"peak memory, tip_position_batch of {memory_size:,} configurations"),
        ("fk", f"peak memory, forward_kinematics_batch of {memory_size:,} configurations"),
    ):
        mem = _peak_memory(memory_size, kind)
        if mem is None:
            figures.append(Figure(name, None, "MB", "value", None, "<= 2000", None, "failed"))
            continue
        mb = {key: value / 1e6 for key, value in mem.items()}  # [MB], 10⁶ bytes
        work = mb["peak"] - mb["inputs"] - mb["output"]
        note = (
            f"fresh process: {mb['start']:.0f} MB after imports, inputs "
            f"{mb['inputs'] - mb['start']:.0f} MB, output {mb['output']:.0f} MB, "
            f"working memory beyond them about {max(work, 0.0):.0f} MB"
        )
        if kind == "tip":
            figures.append(_figure(name, mb["peak"], "MB", "value", None, "<=", 2000, note))
        else:
            figures.append(
                Figure(name, mb["peak"], "MB", "value", None, "(information)", None, note)
            )
    return figures


def _ik_figure(arm: FlexibleArm, rng: np.random.Generator, repeats: int) -> Figure:
    name = "compensated IK, planar arm, 1e-10 m"
    if not hasattr(arm, "solve_ik"):
        return Figure(name, None, "us", "value", None, "<= 200", None, "not available")
    thetas = rng.uniform([-1.2, 0.3], [1.2, 2.4], size=(20, 2))
    targets = [arm.forward_kinematics(th)[:2, 3] for th in thetas]
    failures = 0

    def solve_all() -> None:
        nonlocal failures
        failures = 0
        for target in targets:
            res = arm.solve_ik(target, payload=1.0, tol=1e-10, raise_on_failure=False)
            failures += not res.converged

    # timed like the single calls (loops of >= 20 ms): one pass over the targets is about
    # 1 ms, too short to time alone on a shared machine
    per = _per_call(solve_all, repeats) / len(targets)
    note = f"{len(targets)} targets from random θ, payload 1 kg, timed in loops of >= 20 ms"
    if failures:
        note += f"; {failures} did not converge"
    return _figure(name, per * 1e6, "us", "value", None, "<=", 200, note)


#: Flexible links of the bench's ur5 (example-robot-data) and their aluminium tubes
#: (outer diameter, wall [m]); segments of its nonlinear IK figure.
UR5_LINKS = {"upper_arm_link": (0.06, 0.003), "forearm_link": (0.05, 0.003)}
UR5_SEGMENTS = 4


def ur5_urdf() -> str:
    """Path of example-robot-data's ur5 URDF."""
    import example_robot_data

    path: str = example_robot_data.load("ur5").urdf
    return path


def _ur5_tubes() -> tuple[FlexibleArm, dict[str, Section]]:
    """example-robot-data's ur5, upper arm and forearm flexible, with their tubes (UR5_LINKS)."""
    from .arm import FlexibleArm
    from .deflection import TubeSection

    arm = FlexibleArm.from_urdf(
        ur5_urdf(), flexible_links=list(UR5_LINKS), dofs="spatial", tip_frame="tool0"
    )
    return arm, {name: TubeSection(d, t) for name, (d, t) in UR5_LINKS.items()}


def bench_ur5(nonlinear: bool = False, segments: int = UR5_SEGMENTS) -> FlexibleArm:
    """The bench's ur5: example-robot-data's, upper arm and forearm aluminium tubes.

    Args:
        nonlinear: Attach the nonlinear beam model.
        segments: Its segments per flexible link.
    """
    from .deflection import BeamModel, Material

    arm, sections = _ur5_tubes()
    arm.set_deflection_model(
        BeamModel(arm, sections, Material.aluminium(), nonlinear=nonlinear, segments=segments)
    )
    return arm


def _ur5_figures(repeats: int) -> list[Figure]:
    """ur5: linearised FK against exact, and compensated IK against bare Pinocchio FK."""
    arm = bench_ur5()
    rng = np.random.default_rng(5)
    theta = rng.uniform(-1.0, 1.0, 6)
    payload = 1.0
    eps = arm.deflection(theta, payload)
    t_before = _bare_ur5_fk(theta, arm.tip_frame, repeats)
    t_exact, t_lin, floor_note = _spatial_linear_fk(arm, theta, eps, repeats)
    targets = [arm.tip_position(t, payload) for t in rng.uniform(-1.0, 1.0, (10, 6))]
    ik_times = _ur5_ik_times(arm, targets, payload, repeats)
    # the yardstick, as the run's: the faster of its timings before and after the figures
    t_bare = min(t_before, _bare_ur5_fk(theta, arm.tip_frame, repeats))
    bare_note = (
        f"bare Pinocchio FK of the plain ur5 (FK + tool0 + .homogeneous): {t_bare * 1e6:.2f} us, "
        "the faster of its timings before and after these figures"
    )
    fk = _figure(
        "ur5: single linearised FK call",
        t_lin * 1e6,
        "us",
        "linearised / exact",
        t_lin / t_exact,
        "<=",
        2,
        f"exact {t_exact * 1e6:.2f} us = {t_exact / t_bare:.2f} x bare; {floor_note}; {bare_note}",
    )
    return [fk, *_ur5_ik_figures(ik_times, t_bare, bare_note)]


def _spatial_linear_fk(
    arm: FlexibleArm, theta: NDArray[np.float64], eps: NDArray[np.float64], repeats: int
) -> tuple[float, float, str]:
    """The single exact and linearised FK [s], and a note on the linearised one's floor.

    Timed in alternation (:func:`_alternated`: thread time, the median of many rounds), as
    the other figures judged on a ratio of two calls.

    The floor is the generated code alone (:meth:`~semiflex_pin.core.chain.ChainProgram.
    generated`, the ``single`` function the call runs) on θ and ε already read as floats:
    its float operations, the angle guard and the packing of the (4, 4) pose, without the
    call's input reading and checks (docs/performance.md, "Where the time goes").
    """
    from .core.chain import program

    def exact() -> object:
        return arm.forward_kinematics(theta, eps)

    def linearized() -> object:
        return arm.forward_kinematics(theta, eps, linearized=True)

    single = program(arm, None, True).generated("single").function
    values = theta.tolist() + eps.ravel().tolist()
    rounds = max(repeats, 5)
    t_lin, t_exact = _alternated(linearized, exact, rounds)
    t_code = _alternated(lambda: single(values), exact, rounds)[0]
    note = (
        f"the generated code alone (floats in hand) {t_code * 1e6:.2f} us = "
        f"{t_code / t_exact:.2f} x exact; thread time, alternated"
    )
    return t_exact, t_lin, note


def _bare_ur5_fk(theta: NDArray[np.float64], tip_frame: str, repeats: int) -> float:
    """The time of one bare Pinocchio FK of the plain ur5 to ``tip_frame`` [s]."""
    import pinocchio as pin

    from .core import find_frame

    model = pin.buildModelFromUrdf(ur5_urdf())
    data, fid = model.createData(), find_frame(model, tip_frame)

    def bare() -> NDArray[np.float64]:
        pin.forwardKinematics(model, data, theta)
        return pin.updateFramePlacement(model, data, fid).homogeneous

    return _per_call(bare, repeats)


@dataclass(frozen=True)
class _IKTimes:
    """ur5's compensated IK per target [s], linear and nonlinear, and where it goes."""

    targets: int
    payload: float
    linear: float
    nonlinear: float
    linear_steps: str
    nonlinear_steps: str


def _ur5_ik_times(
    arm: FlexibleArm, targets: list[NDArray[np.float64]], payload: float, repeats: int
) -> _IKTimes:
    """ur5: compensated IK of the linear beams and of the nonlinear ones, per target."""

    def solve(on: FlexibleArm) -> Callable[[], None]:
        def run() -> None:
            for target in targets:
                on.solve_ik(target, payload=payload, tol=1e-10, raise_on_failure=False)

        return run

    def steps(on: FlexibleArm) -> str:
        # where a solve's time goes: the rigid start's iterations, and the compensation's
        # (one deflection-model evaluation each, and one at the rigid start)
        res = [on.solve_ik(t, payload=payload, tol=1e-10, raise_on_failure=False) for t in targets]
        rigid = statistics.mean(r.start_iterations for r in res)
        comp = statistics.mean(r.iterations for r in res)
        return (
            f"per solve {rigid:.1f} rigid iterations, {comp:.1f} compensated ones and "
            f"{comp + 1:.1f} deflection-model evaluations"
        )

    t_ik = _per_call(solve(arm), repeats) / len(targets)
    nonlinear = bench_ur5(nonlinear=True)
    t_nl = _per_call(solve(nonlinear), min(repeats, 3)) / len(targets)
    return _IKTimes(len(targets), payload, t_ik, t_nl, steps(arm), steps(nonlinear))


def _ur5_ik_figures(times: _IKTimes, t_bare: float, bare_note: str) -> list[Figure]:
    """The two IK figures of :func:`_ur5_ik_times`, against the run's bare ur5 FK."""
    return [
        _figure(
            "ur5: compensated IK, 1e-10 m",
            times.linear * 1e6,
            "us",
            "IK / bare Pinocchio FK",
            times.linear / t_bare,
            "<=",
            100,
            f"{times.targets} position targets from random θ, payload {times.payload:g} kg, "
            f"{times.linear_steps}; {bare_note}",
        ),
        _figure(
            f"ur5: compensated IK, nonlinear k = {UR5_SEGMENTS}",
            times.nonlinear * 1e3,
            "ms",
            "value",
            None,
            "<=",
            1,
            f"the same targets, BeamModel(nonlinear=True, segments={UR5_SEGMENTS}), "
            f"{times.nonlinear_steps} (equilibria: each after the first from the last, "
            f"predicted to first order in θ, the intermediate ones to a loose Newton step; "
            f"Newton's steps on the segmented model's tip and exact total Jacobian, the "
            f"rows at the last only): {times.nonlinear / t_bare:.0f} x bare",
        ),
    ]


#: Links of the generated chains of the scaling figures, and of the bench's long chain.
SCALING_LINKS, CHAIN_LINKS = (5, 10, 20, 40), 20
#: The chains' beams: a steel tube (outer diameter, wall [m]), stiff enough for the links'
#: own weight to stay in the linear model's range at any θ.
CHAIN_TUBE = (0.08, 0.004)
#: Segments of the rig's build figure and of ur5's modes figure.
RIG_SEGMENTS, UR5_MODES_SEGMENTS = 64, 32
#: Accepted fitted exponents of the scaling figures: build time and memory against nv
#: (O(nv²), with room for the noise of a shared machine), batch time against the links.
NV_EXPONENT, LINKS_EXPONENT = 2.2, 1.1


def bench_chain(links: int) -> FlexibleArm:
    """A generated spatial chain of ``links`` links, all flexible, with its linear beams.

    :func:`~semiflex_pin.urdf.serial_chain_urdf` (0.1 m links of 0.2 kg), steel tubes
    :data:`CHAIN_TUBE`; nv = 7·links.
    """
    from .arm import FlexibleArm
    from .deflection import BeamModel, Material, TubeSection
    from .urdf import serial_chain_urdf

    arm = FlexibleArm.from_urdf(serial_chain_urdf(links), dofs="spatial", tip_frame="tip")
    arm.set_deflection_model(BeamModel(arm, TubeSection(*CHAIN_TUBE), Material.steel()))
    return arm


def _chain_figures(repeats: int) -> list[Figure]:
    """The long chain: linearised FK against exact; batch time against the links."""
    arm = bench_chain(CHAIN_LINKS)
    rng = np.random.default_rng(20)
    theta = rng.uniform(-1.0, 1.0, CHAIN_LINKS)
    eps = arm.deflection(theta, 0.1)
    t_exact, t_lin, floor_note = _spatial_linear_fk(arm, theta, eps, repeats)
    count = 2000
    per: list[float] = []
    for links in SCALING_LINKS:
        chain = arm if links == CHAIN_LINKS else bench_chain(links)
        thetas = rng.uniform(-1.0, 1.0, (count, links))
        payloads = np.full(count, 0.1)
        run = functools.partial(chain.tip_position_batch, thetas, payloads)
        per.append(_per_run(run, repeats) / count)
    slope = _fitted_exponent(SCALING_LINKS, per)
    shown = ", ".join(f"{n}: {t * 1e6:.2f}" for n, t in zip(SCALING_LINKS, per))
    return [
        _figure(
            f"{CHAIN_LINKS}-link chain: single linearised FK call",
            t_lin * 1e6,
            "us",
            "linearised / exact",
            t_lin / t_exact,
            "<=",
            2,
            f"exact {t_exact * 1e6:.2f} us; {floor_note}; all {CHAIN_LINKS} links "
            f"flexible, spatial (nv = {arm.model.nv})",
        ),
        _figure(
            "tip_position_batch per configuration against the links, fitted exponent",
            slope,
            "",
            "value",
            None,
            "<=",
            LINKS_EXPONENT,
            f"{count} configurations of generated chains, us per configuration by links: {shown}",
        ),
    ]


def _fitted_exponent(sizes: Sequence[float], values: Sequence[float]) -> float:
    """The exponent b of values ≈ a·sizesᵇ, least squares in log-log."""
    slope, _ = np.polyfit(np.log(np.asarray(sizes, float)), np.log(np.asarray(values)), 1)
    return float(slope)


_BUILD_SCRIPT = r"""
import json, sys, time
import numpy as np
import semiflex_pin as sf
from semiflex_pin import bench
def hwm():
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) * 1024
case, n = sys.argv[1], int(sys.argv[2])
bench.bench_chain(2)  # warm-up: the lazy imports (yourdfpy, the compiled statics) and caches
start = hwm()
t0 = time.perf_counter()
if case == "chain":
    arm = bench.bench_chain(n)
    nv = arm.model.nv
elif case == "rig":
    from semiflex_pin.paper.experiment import arm_for_rig
    from semiflex_pin.paper.rig import ReferenceRig
    rig = ReferenceRig.from_json()
    arm = arm_for_rig(rig)
    beam = rig.beam_model(arm, nonlinear=True, segments=n)
    nv = beam.segmented.model.nv
else:  # ur5: the nonlinear statics and the modes at (20, 30, ...) deg
    arm = bench.bench_ur5(nonlinear=True, segments=n)
    theta = np.radians([20.0, -60.0, 80.0, -40.0, 30.0, 10.0])
    arm.deflection(theta, 1.0)
    arm.modes(theta, 1.0, count=3, segments=n)
    nv = arm.deflection_model.segmented.model.nv
seconds = time.perf_counter() - t0
print(json.dumps({"seconds": seconds, "bytes": hwm() - start, "nv": nv}))
"""


def _build_cost(case: str, size: int) -> dict | None:
    """Time [s] and peak memory above the imports [bytes] of one build, in a fresh process."""
    return _in_fresh_process(_BUILD_SCRIPT, case, size, timeout=900)


def _scaling_figures() -> list[Figure]:
    """Build time and memory against nv (fitted exponents), and the three memory targets."""
    chains = [_build_cost("chain", links) for links in SCALING_LINKS]
    rig = _build_cost("rig", RIG_SEGMENTS)
    ur5 = _build_cost("ur5", UR5_MODES_SEGMENTS)
    figures = _chain_scaling_figures(chains)
    for cost, name, seconds_limit, mb_limit, what in (
        (rig, f"rig, nonlinear k = {RIG_SEGMENTS}: build", 0.5, 200, "BeamModel(nonlinear=True)"),
        (ur5, f"ur5, nonlinear k = {UR5_MODES_SEGMENTS}: statics + modes", None, 300, "memory"),
    ):
        figures += _segmented_cost_figures(cost, name, seconds_limit, mb_limit, what)
    return [*figures, _world_engine_figure(rig)]


def _world_engine_figure(rig: dict | None) -> Figure:
    """The world recursion (:mod:`semiflex_pin.core.engine.world`) against a Pinocchio Data.

    The segmented rig at k = 64 builds without a ``pinocchio.Data``; the one it would need
    is estimated by :func:`~semiflex_pin.memory.data_bytes` (33 B·nv³, the four nv³
    tensors of pin 4.1's Data; allocating it would take the figure's whole budget).
    """
    from .memory import data_bytes

    name = f"special engine: world recursion, rig k = {RIG_SEGMENTS}, build memory"
    if rig is None:
        return Figure(name, None, "MB", "value", None, f">= {ENGINE_GAIN:g}", None, "failed")
    used = max(rig["bytes"], 1)
    return _figure(
        name,
        used / 1e6,
        "MB",
        "Pinocchio Data / world",
        data_bytes(rig["nv"]) / used,
        ">=",
        ENGINE_GAIN,
        f"nv = {rig['nv']}: one pinocchio.Data of that model {data_bytes(rig['nv']) / 1e6:.0f} "
        "MB (estimated, 33 B·nv³), the build with the world recursion (measured, peak above "
        "the imports)",
    )


def _chain_scaling_figures(chains: list[dict | None]) -> list[Figure]:
    """The generated chains' build time and memory against nv, and the largest one's."""
    if not all(c is not None for c in chains):
        return [Figure("build time against nv", None, "", "value", None, "", None, "failed")]
    nv = [c["nv"] for c in chains if c is not None]
    seconds = [c["seconds"] for c in chains if c is not None]
    mb = [max(c["bytes"], 1) / 1e6 for c in chains if c is not None]
    pairs = ", ".join(f"{n}: {t:.3f} s, {m:.0f} MB" for n, t, m in zip(nv, seconds, mb))
    note = f"from_urdf + linear BeamModel of generated chains, by nv: {pairs}"
    return [
        _figure(
            "build time against nv, fitted exponent",
            _fitted_exponent(nv, seconds),
            "",
            "value",
            None,
            "<=",
            NV_EXPONENT,
            note,
        ),
        _figure(
            "build memory against nv, fitted exponent",
            _fitted_exponent(nv, mb),
            "",
            "value",
            None,
            "<=",
            NV_EXPONENT,
            "peak memory above the imports, fresh processes",
        ),
        _figure(
            f"{SCALING_LINKS[-1]}-link chain: from_urdf + linear BeamModel",
            seconds[-1],
            "s",
            "value",
            None,
            "<=",
            0.5,
            f"nv = {nv[-1]}; peak memory above the imports {mb[-1]:.0f} MB (target 200 MB)",
        ),
        _figure(
            f"{SCALING_LINKS[-1]}-link chain: build memory",
            mb[-1],
            "MB",
            "value",
            None,
            "<=",
            200,
            "peak memory above the imports, fresh process",
        ),
    ]


def _segmented_cost_figures(
    cost: dict | None,
    name: str,
    seconds_limit: float | None,
    mb_limit: float,
    what: str,
) -> list[Figure]:
    """One segmented model's build time (where it has a target) and memory."""
    if cost is None:
        return [Figure(name, None, "MB", "value", None, f"<= {mb_limit}", None, "failed")]
    figures = []
    mb_used = cost["bytes"] / 1e6
    if seconds_limit is not None:
        figures.append(
            _figure(
                name,
                cost["seconds"],
                "s",
                "value",
                None,
                "<=",
                seconds_limit,
                f"{what}, nv = {cost['nv']}; peak memory above the imports {mb_used:.0f} MB",
            )
        )
    figures.append(
        _figure(
            f"{name} memory",
            mb_used,
            "MB",
            "value",
            None,
            "<=",
            mb_limit,
            f"nv = {cost['nv']}; {cost['seconds']:.2f} s; peak memory above the imports",
        )
    )
    return figures


#: Configurations of the nonlinear figures at the default ``--size`` (10⁶): the paper's
#: sweep (480) for the time per configuration, 10⁴ for the speed-up of ``workers=2``.
NONLINEAR_SWEEP, NONLINEAR_WORKERS = 480, 10_000
#: Load parameter α = P·L²/(E·I) and segments of the cantilever figure.
CANTILEVER_ALPHA, CANTILEVER_SEGMENTS = 5.0, 32


def _scaled(count: int, size: int, least: int) -> int:
    """``count`` at the default size, scaled down with ``size`` (at least ``least``)."""
    return max(least, min(count, count * size // DEFAULT_SIZE))


def alpha_cantilever(
    alpha: float = CANTILEVER_ALPHA, segments: int = CANTILEVER_SEGMENTS
) -> tuple[FlexibleArm, float]:
    """A massless one-link cantilever (:func:`~semiflex_pin.urdf.urdf_from_dh`) with a tip load.

    The link (1 m, steel strip 20 mm × 2 mm) points along x at θ = 0 with gravity along −y
    of its base, so the payload bends it in the plane of the planar rows; the payload is
    the mass whose weight P gives P·L²/(E·I) = ``alpha``.

    Args:
        alpha: The load parameter α [-].
        segments: Segments of the nonlinear beam model attached.

    Returns:
        The arm, with ``NonlinearBeamModel(..., segments=segments,
        include_self_weight=False)`` attached, and the payload [kg].
    """
    import pinocchio as pin

    from .arm import FlexibleArm
    from .deflection import Material, NonlinearBeamModel, RectangularSection
    from .urdf import urdf_from_dh

    length, g = 1.0, 9.81
    arm = FlexibleArm.from_urdf(urdf_from_dh([[0.0, 0.0, length, 0.0]]), dofs="planar")
    arm.model.gravity = pin.Motion(np.array([0.0, -g, 0.0, 0.0, 0.0, 0.0]))
    section, material = RectangularSection(width=0.02, height=0.002), Material.steel()
    beam = NonlinearBeamModel(arm, section, material, include_self_weight=False, segments=segments)
    arm.set_deflection_model(beam)
    ei = material.youngs_modulus * section.iz
    return arm, alpha * ei / (length**2 * g)


def _nonlinear_figures(size: int, repeats: int) -> list[Figure]:
    """The three figures of the nonlinear beam model (issue 11): see :func:`run_bench`."""
    from .arm import load_reference_arm
    from .deflection import NonlinearBeamModel
    from .paper.rig import ReferenceRig

    arm = load_reference_arm()
    rig = ReferenceRig.from_json()
    beam = NonlinearBeamModel(arm, rig.section(), rig.material(), segments=8)
    return [
        _nonlinear_sweep_figure(beam, size, repeats),
        _cantilever_figure(repeats),
        _nonlinear_workers_figure(beam, size, repeats),
    ]


def _nonlinear_sweep_figure(beam: NonlinearBeamModel, size: int, repeats: int) -> Figure:
    """The nonlinear beam's time per configuration on the paper's sweep."""
    from .paper.sweep import paper_sweep

    sweep = paper_sweep()
    count = _scaled(NONLINEAR_SWEEP, size, 8)
    pick = np.linspace(0, len(sweep) - 1, count).round().astype(int)
    thetas, payloads = sweep.theta[pick], sweep.load_kg[pick]
    t_sweep = _per_run(lambda: beam.batch(thetas, payloads), repeats) / count
    return _figure(
        "nonlinear beam, reference arm, k = 8, per configuration",
        t_sweep * 1e3,
        "ms",
        "value",
        None,
        "<=",
        0.3,
        f"{count} configurations of the paper's sweep (payload 0-3 kg), one process, "
        "model built once",
    )


def _cantilever_figure(repeats: int) -> Figure:
    """One solve of the nonlinear tip-loaded cantilever from the straight beam."""
    import warnings

    from .exceptions import BeamRangeWarning, LinearizationWarning

    cantilever, payload = alpha_cantilever()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", (BeamRangeWarning, LinearizationWarning))
        model = cantilever.deflection_model
        assert model is not None  # alpha_cantilever attaches its beam model
        t_cant = _per_call(lambda: model(np.zeros(1), payload), repeats)
    return _figure(
        f"nonlinear cantilever, alpha = {CANTILEVER_ALPHA:g}, k = {CANTILEVER_SEGMENTS}",
        t_cant * 1e3,
        "ms",
        "value",
        None,
        "<=",
        5,
        f"one tip-loaded link from urdf_from_dh, payload {payload:.4g} kg, one solve "
        "from the straight beam",
    )


def _nonlinear_workers_figure(beam: NonlinearBeamModel, size: int, repeats: int) -> Figure:
    """The nonlinear batch's speed-up on two workers against one."""
    many = _scaled(NONLINEAR_WORKERS, size, 16)
    rng = np.random.default_rng(11)
    thetas = rng.uniform(-np.pi, np.pi, (many, 2))
    payloads = rng.uniform(0.0, 3.0, many)
    runs = min(repeats, 3)  # 1.5 s per run at 10⁴ configurations
    beam.batch(thetas[:4], payloads[:4], workers=2)  # warm the forkserver
    t_one = _per_run(lambda: beam.batch(thetas, payloads, workers=1), runs)
    t_two = _per_run(lambda: beam.batch(thetas, payloads, workers=2), runs)
    return _figure(
        f"nonlinear beam batch, workers=2 vs 1, {many:,} configurations",
        many / t_two,
        "conf/s",
        "workers=1 / workers=2 time",
        t_one / t_two,
        ">=",
        1.7,
        f"reference arm, k = 8: {t_one:.3g} s in one process, {t_two:.3g} s in two "
        f"(pool start included; {os.cpu_count()} cores), median of {runs}",
    )


def _minimal_newton(
    model: Any,
    data: Any,
    springs: Callable[[NDArray[np.float64]], tuple[NDArray[np.float64], NDArray[np.float64]]],
    q: NDArray[np.float64],
    z_q: NDArray[np.intp],
    z_v: NDArray[np.intp],
    who: str,
    at_zero: tuple[NDArray[np.float64], NDArray[np.float64]],
) -> NDArray[np.float64]:
    """The floors' Newton loop on z from zero: the calls of ``newton``, the same z bits.

    Per iteration z written into ``q`` (modified), Pinocchio's
    ``computeGeneralizedGravityDerivatives``, the springs' gradient and Hessian (at z = 0
    ``at_zero``, made once beforehand, as the public solve keeps them:
    :meth:`~semiflex_pin.deflection.newton.StaticProblem.springs_at_zero`), LAPACK's
    ``dposv`` on z's rows, and :func:`~semiflex_pin.deflection.newton.newton`'s stopping
    test. ``who`` names the floor in the error of a loop that does not converge (the
    public call did).
    """
    import pinocchio as pin
    from scipy.linalg.lapack import dposv

    from .deflection.newton import MAX_ITERATIONS, STEP_TOLERANCE
    from .exceptions import InvalidOptionError

    z = np.zeros(z_v.size)
    for it in range(MAX_ITERATIONS):
        q[z_q] = z
        dg = pin.computeGeneralizedGravityDerivatives(model, data, q)
        force, stiffness = springs(z) if it else at_zero
        _, step, _ = dposv(stiffness + dg.take(z_v, 0).take(z_v, 1), force + data.g[z_v])
        z = z - step
        if np.abs(step).max() <= STEP_TOLERANCE * np.abs(z).max():
            return z
    raise InvalidOptionError(f"{who}: no convergence")


def newton_floor(
    beam: object, theta: NDArray[np.float64], payload: float
) -> Callable[[], NDArray[np.float64]]:
    """The floor of the public nonlinear call: a minimal Newton loop on the same calls.

    What ``beam(theta, payload)`` cannot do without: per iteration the virtual coordinates
    z written into q, Pinocchio's ``computeGeneralizedGravityDerivatives``, the springs'
    gradient and Hessian (:meth:`~semiflex_pin.deflection.SegmentedBeams.springs`), the
    residual and tangent on z's rows and LAPACK's ``dposv``, and the same stopping test as
    :func:`~semiflex_pin.deflection.newton.newton`, so that z is the same bits. Payload and
    gravity are set on the model once, here, as are the springs at z = 0, and the inputs
    are not checked; no deflection rows are made from z.

    Args:
        beam: A :class:`~semiflex_pin.deflection.NonlinearBeamModel` whose arm has no
            compliant joint and whose solver has a Pinocchio Data (a small model).
        theta: Joint angles (n,) [rad].
        payload: Payload mass [kg]; the public call must take the full load in one step.

    Returns:
        A function of no argument giving z flat (m·k·b,) [m, rad].

    Raises:
        InvalidOptionError: Not a nonlinear model of that kind, or the load needs steps.
    """
    from .deflection import NonlinearBeamModel
    from .exceptions import InvalidOptionError

    solver = beam.segmented if isinstance(beam, NonlinearBeamModel) else None
    if solver is None or solver.data is None or solver.compliant.size:
        raise InvalidOptionError(
            "newton_floor needs a nonlinear BeamModel without compliant joints whose solver "
            f"has a Pinocchio Data, got {beam!r}"
        )
    eq = solver.equilibrium(theta, payload)  # leaves the payload body and gravity set
    if eq.load_steps != 1:
        raise InvalidOptionError(
            f"newton_floor needs a load taken in one step, got {eq.load_steps} load steps"
        )
    model, data, springs = solver.model, solver.data, solver.springs
    q0, z_q, z_v = solver.configuration(eq.theta), solver.z_q, solver.z_v

    at_zero = springs(np.zeros(z_v.size))

    def run() -> NDArray[np.float64]:
        return _minimal_newton(model, data, springs, q0.copy(), z_q, z_v, "newton_floor", at_zero)

    return run


def _nonlinear_floor_figures(repeats: int) -> list[Figure]:
    """The public nonlinear call against its floor (:func:`newton_floor`), per arm.

    The two are timed in alternation (thread time, many rounds; the median of the ratios
    of each round) since the machine may be loaded.
    """
    from .arm import load_reference_arm
    from .paper.rig import ReferenceRig

    reference = ReferenceRig.from_json().beam_model(
        load_reference_arm(), nonlinear=True, segments=8
    )
    ur5 = bench_ur5(nonlinear=True).deflection_model
    cases = (
        ("reference arm, k = 8", reference, np.radians([20.0, 30.0])),
        (f"ur5, k = {UR5_SEGMENTS}", ur5, np.random.default_rng(5).uniform(-1.0, 1.0, 6)),
    )
    figures = []
    payload = 1.0
    for label, beam, theta in cases:
        floor = newton_floor(beam, theta, payload)

        def public(beam: Any = beam, theta: NDArray[np.float64] = theta) -> object:
            return beam(theta, payload)

        t_public, t_floor = _alternated(public, floor, max(repeats, 5))
        figures.append(
            _figure(
                f"nonlinear call beam(theta, payload), {label}",
                t_public * 1e3,
                "ms",
                "public / minimal Newton loop",
                t_public / t_floor,
                "<=",
                1.2,
                f"public {t_public * 1e3:.3f} ms, minimal Newton loop (same Pinocchio and "
                f"LAPACK calls, the same z bits, no input checks, no rows) "
                f"{t_floor * 1e3:.3f} ms; thread time, alternated",
            )
        )
    return figures


def _alternated(
    first: Callable[[], object], second: Callable[[], object], rounds: int, budget: float = 0.01
) -> tuple[float, float]:
    """Thread time of one call of each [s], timed in alternating loops of about ``budget``.

    Returns the medians over ``rounds`` rounds (one loop of each per round). The garbage
    collector is off while the loops run, as :mod:`timeit` has it for every other figure
    (a collection could land in whichever loop allocates more).
    """
    collecting = gc.isenabled()
    gc.disable()
    try:
        return _alternated_loops(first, second, rounds, budget)
    finally:
        if collecting:
            gc.enable()


def _alternated_loops(
    first: Callable[[], object], second: Callable[[], object], rounds: int, budget: float
) -> tuple[float, float]:
    """:func:`_alternated`'s loops (the collector as the caller has it)."""
    number = 1
    while True:  # warm-up, and loops long enough to time
        start = time.thread_time()
        for _ in range(number):
            first()
            second()
        if time.thread_time() - start > budget or number >= 1 << 16:
            break
        number *= 2
    times: tuple[list[float], list[float]] = ([], [])
    for _ in range(rounds):
        for func, out in ((first, times[0]), (second, times[1])):
            start = time.thread_time()
            for _ in range(number):
                func()
            out.append((time.thread_time() - start) / number)
    return statistics.median(times[0]), statistics.median(times[1])


# ---------------------------------------------------------------------- the special engines
#: Configurations of the Pinocchio loops that the special engines' batches are measured
#: against (a loop's time per configuration does not depend on N).
ENGINE_LOOP = 2000
#: A special engine is kept while the plain implementation costs at least this many times
#: as much (issue 21: one engine per computation, or a figure that justifies the second).
ENGINE_GAIN = 2.0


def pinocchio_statics(
    beam: BeamModel,
) -> Callable[[NDArray[np.float64], float], NDArray[np.float64]]:
    """The linear beam model's rows by Pinocchio's static RNEA: the plain implementation.

    ε_i = (C_i · (−f_j) + S_i · g_i)[rows] per flexible link i, with f_j Pinocchio's
    ``data.f`` of the link's first virtual joint j after ``rnea(q, 0, 0, fext)`` at zero
    deflection (the payload's weight as ``fext`` at the tip frame), C_i the tip
    compliance, S_i the self-weight and fixed-body map and g_i the gravity in O_i^I. It is
    what :class:`~semiflex_pin.deflection.BeamModel`'s compiled statics replaces
    (:func:`_engine_figures`); the tests check that both give the same rows.

    Args:
        beam: A linear beam model whose links carry no side branch that moves with θ and
            whose joints are rigid (the plain statics covers the tip loads, the links' own
            weight and the bodies fixed to them).

    Returns:
        ``rows(theta, payload)`` → (m, k) [m, rad].

    Raises:
        InvalidOptionError: A beam model out of that scope.
    """
    import pinocchio as pin

    from .deflection import BeamModel
    from .exceptions import InvalidOptionError

    if (
        not isinstance(beam, BeamModel)
        or beam.joint_stiffness is not None
        or any(attached.branches for attached in beam.attachments)
    ):
        raise InvalidOptionError(
            f"pinocchio_statics covers linear beam models with rigid joints and no moving "
            f"side branch on a flexible link, got {beam!r}"
        )
    arm = beam.arm
    model = arm.model
    data = model.createData()
    tip = model.frames[arm.frame_id(arm.tip_frame)]
    joint = int(tip.parentJoint)
    rows = np.array([0, 1, 5]) if arm.dofs == "planar" else np.arange(6)
    maps = [
        (model.getJointId(info.joints[0]), np.hstack([C, S])[rows])
        for info, C, S in zip(
            arm.extended.flexible,
            beam.compliance,
            beam.self_weight_compliance + beam.body_compliance,
        )
    ]
    zero = np.zeros(model.nv)
    fext = pin.StdVec_Force()
    for _ in range(model.njoints):
        fext.append(pin.Force.Zero())
    forces, placements_ = data.f, data.oMi

    def rows_of(theta: NDArray[np.float64], payload: float) -> NDArray[np.float64]:
        q = arm.configuration(theta)
        pin.forwardKinematics(model, data, q)
        g = model.gravity.linear
        weight = tip.placement.rotation.T @ (placements_[joint].rotation.T @ (payload * g))
        fext[joint] = tip.placement.act(pin.Force(weight, np.zeros(3)))
        pin.rnea(model, data, q, zero, zero, fext)
        return np.array(
            [
                M @ np.concatenate((-forces[j].vector, placements_[j].rotation.T @ g))
                for j, M in maps
            ]
        )

    return rows_of


def _engine_figures(repeats: int) -> list[Figure]:
    """Each special engine kept beside Pinocchio, against the plain implementation.

    The compiled statics (:mod:`semiflex_pin.deflection.statics`) against Pinocchio's
    static RNEA (:func:`pinocchio_statics`), one call and per configuration of a batch;
    the generated chain code's batch FK (:mod:`semiflex_pin.core.chain`) against a loop of
    Pinocchio's FK on the same model. The world recursion of large segmented models is
    judged in :func:`_world_engine_figure`.
    """
    from .arm import load_reference_arm
    from .deflection import BeamModel

    rng = np.random.default_rng(21)
    figures = []
    reference = load_reference_arm()
    for label, arm in (("reference arm", reference), ("ur5", bench_ur5())):
        beam = arm.deflection_model
        assert isinstance(beam, BeamModel)  # both arms come with their linear beam model
        theta = rng.uniform(-1.0, 1.0, len(arm.joint_names))
        plain = pinocchio_statics(beam)
        t_plain = _per_call(partial(plain, theta, 1.0), repeats)
        t_compiled = _per_call(partial(beam, theta, 1.0), repeats)
        figures.append(
            _figure(
                f"special engine: compiled statics, one call, {label}",
                t_compiled * 1e6,
                "us",
                "Pinocchio RNEA / compiled",
                t_plain / t_compiled,
                ">=",
                ENGINE_GAIN,
                f"the deflection rows by Pinocchio's static RNEA (bench.pinocchio_statics, "
                f"the same rows) {t_plain * 1e6:.1f} us",
            )
        )
    arm, beam = reference, reference.deflection_model
    assert isinstance(beam, BeamModel)
    thetas = rng.uniform(-np.pi, np.pi, (ENGINE_LOOP, 2))
    payloads = rng.uniform(0.0, 3.0, ENGINE_LOOP)
    plain = pinocchio_statics(beam)

    def plain_loop() -> object:
        return [plain(t, p) for t, p in zip(thetas, payloads)]

    t_loop = _per_run(plain_loop, repeats) / ENGINE_LOOP
    t_batch = _per_run(lambda: beam.batch(thetas, payloads), repeats) / ENGINE_LOOP
    figures.append(
        _figure(
            "special engine: compiled statics, batch, reference arm",
            1e-6 / t_batch,
            "Mconf/s",
            "Pinocchio RNEA loop / compiled",
            t_loop / t_batch,
            ">=",
            ENGINE_GAIN,
            f"N = {ENGINE_LOOP}: compiled {t_batch * 1e9:.0f} ns, a loop of the static RNEA "
            f"{t_loop * 1e9:.0f} ns per configuration",
        )
    )
    figures.append(_chain_engine_figure(arm, thetas, rng, repeats))
    return figures


def _chain_engine_figure(
    arm: FlexibleArm, thetas: NDArray[np.float64], rng: np.random.Generator, repeats: int
) -> Figure:
    """The generated chain code's batch FK against a loop of Pinocchio's FK."""
    import pinocchio as pin

    count = len(thetas)
    deflections = rng.uniform(-1.0, 1.0, (count, 2, 3)) * np.array([1e-5, 1e-3, 3e-3])
    model = arm.model
    data = model.createData()
    fid = arm.frame_id(arm.tip_frame)
    qs = [arm.configuration(t, d) for t, d in zip(thetas, deflections)]

    def pinocchio_loop() -> object:  # q made beforehand: the loop's least cost
        out = np.empty((count, 4, 4))
        for a, q in enumerate(qs):
            pin.forwardKinematics(model, data, q)
            out[a] = pin.updateFramePlacement(model, data, fid).homogeneous
        return out

    t_loop = _per_run(pinocchio_loop, repeats) / count
    t_batch = _per_run(lambda: arm.forward_kinematics_batch(thetas, deflections), repeats) / count
    return _figure(
        "special engine: generated chain code, batch exact FK, reference arm",
        1e-6 / t_batch,
        "Mconf/s",
        "Pinocchio FK loop / generated",
        t_loop / t_batch,
        ">=",
        ENGINE_GAIN,
        f"N = {count}: generated {t_batch * 1e9:.0f} ns, a loop of Pinocchio's FK on the "
        f"same model (q made beforehand) {t_loop * 1e9:.0f} ns per configuration",
    )


#: Segments per link of the modes figure and of the simulation figure (issue 12).
MODES_SEGMENTS, SIMULATION_SEGMENTS = 8, 4
#: Simulated time of the simulation figure [s].
SIMULATED_TIME = 1.0


def modes_floor(
    arm_or_beam: object,
    theta: NDArray[np.float64],
    payload: float,
    count: int = 3,
    segments: int | None = None,
) -> Callable[[], NDArray[np.float64]]:
    """The floor of ``arm.modes``: the Pinocchio and LAPACK calls its frequencies need.

    What :func:`~semiflex_pin.dynamics.modal.natural_modes` cannot do without, on the
    dynamics' own model (:func:`~semiflex_pin.dynamics.dynamics_of`): the static
    equilibrium by a minimal Newton loop (as :func:`newton_floor`: z written into q,
    ``computeGeneralizedGravityDerivatives``, the springs' gradient and Hessian, LAPACK's
    ``dposv``, the same stopping test), then at the equilibrium ``computeJointJacobians``
    and ``getFrameJacobian`` (``LOCAL``) and ``updateFramePlacement`` of each node (the
    shapes' axes, unused here), ``crba`` on the coordinates' rows
    plus the consistent mass's two products (Jᵀ·(G·J),
    :meth:`~semiflex_pin.dynamics.consistent.ConsistentMass.correction`),
    ``computeGeneralizedGravityDerivatives`` and the springs' Hessian for the tangent,
    and ``dsygvx``: the same frequencies, bit for bit. Payload and gravity are set on the
    model once, here; the inputs are not checked; no shapes are made.

    Args:
        arm_or_beam: A FlexibleArm with a BeamModel attached, or the BeamModel; its
            arm has flexible links and no compliant joint, its dynamics a Pinocchio
            Data (a small model).
        theta: Joint angles (n,) [rad].
        payload: Payload mass [kg]; the public call must take the full load in one step.
        count: Number of modes.
        segments: Segments per flexible link (None: the beam model's).

    Returns:
        A function of no argument giving the ``count`` lowest frequencies [Hz].

    Raises:
        InvalidOptionError: Not a model of that kind, or the load needs steps.
    """
    import pinocchio as pin
    from scipy.linalg.lapack import dsygvx

    from .dynamics import dynamics_of
    from .exceptions import InvalidOptionError

    dyn = dynamics_of(arm_or_beam, segments)
    mass = dyn.consistent_mass
    if dyn.data is None or dyn.compliant.size or not mass.ids:
        raise InvalidOptionError(
            "modes_floor needs flexible links, no compliant joint and dynamics with a "
            f"Pinocchio Data, got {arm_or_beam!r}"
        )
    with dyn.lock:  # leaves the payload body and gravity set
        eq = dyn.equilibrium(theta, payload)
    if eq.load_steps != 1:
        raise InvalidOptionError(
            f"modes_floor needs a load taken in one step, got {eq.load_steps} load steps"
        )
    solver = dyn.segmented
    model, data, springs = dyn.model, dyn.data, solver.springs
    q0, z_q, z_v = solver.configuration(eq.theta), solver.z_q, solver.z_v
    rows = dyn.coordinate_rows(())
    nv, d = model.nv, rows.size
    upper = np.minimum.outer(rows, rows) * nv + np.maximum.outer(rows, rows)
    square = rows[:, None] * nv + rows[None, :]
    ids, moving, G = mass.ids, mass.rows, mass.matrix
    local, links = pin.LOCAL, G.shape[0]
    at_zero = springs(np.zeros(z_v.size))

    def run() -> NDArray[np.float64]:
        q = q0.copy()
        z = _minimal_newton(model, data, springs, q, z_q, z_v, "modes_floor", at_zero)
        q[z_q] = z
        pin.computeJointJacobians(model, data, q)
        J = np.array([pin.getFrameJacobian(model, data, f, local) for f in ids]).take(rows, axis=2)
        J = J[:, moving].reshape(links, -1, d)
        for f in ids:  # the nodes' placements (the shapes' axes and centreline)
            pin.updateFramePlacement(model, data, f)
        M = pin.crba(model, data, q).take(upper)
        C = J.reshape(-1, d).T @ (G @ J).reshape(-1, d)
        M += 0.5 * (C + C.T)
        K = pin.computeGeneralizedGravityDerivatives(model, data, q).take(square)
        K += springs(z)[1]
        mu = dsygvx(M, 0.5 * (K + K.T), range="I", il=d - count + 1, iu=d)[0]
        return np.sqrt(1.0 / mu[count - 1 :: -1]) / (2 * math.pi)

    return run


def _modes_floor_figure(repeats: int) -> Figure:
    """``arm.modes`` on the reference arm against its floor (:func:`modes_floor`).

    Timed in alternation (thread time, the median of many rounds), as the nonlinear
    call's floor; the figure is judged on the glue share, 1 − floor / public.
    """
    from .arm import load_reference_arm

    arm = load_reference_arm()
    theta, payload = np.radians([20.0, 30.0]), 3.0
    floor = modes_floor(arm, theta, payload, 3, MODES_SEGMENTS)

    def public() -> object:
        return arm.modes(theta, payload=payload, count=3, segments=MODES_SEGMENTS)

    def with_shapes() -> object:  # the shapes are made on first use: read them too
        return arm.modes(theta, payload=payload, count=3, segments=MODES_SEGMENTS).vectors

    t_public, t_floor = _alternated(public, floor, max(repeats, 5))
    t_shapes = _alternated(with_shapes, floor, max(repeats, 5))[0]
    return _figure(
        f"modes glue, reference arm, k = {MODES_SEGMENTS}",
        t_public * 1e3,
        "ms",
        "glue share, 1 - floor / public",
        1.0 - t_floor / t_public,
        "<=",
        0.25,
        f"arm.modes {t_public * 1e3:.3f} ms, its floor {t_floor * 1e3:.3f} ms (the same "
        "Pinocchio and LAPACK calls: a minimal Newton loop, computeJointJacobians, "
        "getFrameJacobian and updateFramePlacement per node, crba, the consistent mass's "
        "two products, the "
        "tangent's gravity derivatives, dsygvx; the same frequency bits, no shapes, no "
        "input checks); thread time, alternated; the mode shapes, made on first use: "
        f"{(t_shapes - t_public) * 1e3:.3f} ms more (arm.modes(...).vectors "
        f"{t_shapes * 1e3:.3f} ms)",
    )


def ring_frequency(time: NDArray[np.float64], signal: NDArray[np.float64]) -> float:
    """Mean frequency [Hz] of a signal from its upward zero crossings (linear interpolation)."""
    i = np.nonzero((signal[:-1] < 0) & (signal[1:] >= 0))[0]
    up = time[i] - signal[i] * (time[i + 1] - time[i]) / (signal[i + 1] - signal[i])
    return float((len(up) - 1) / (up[-1] - up[0]))


def _dynamics_figures(repeats: int) -> list[Figure]:
    """The two figures of the vibration (issue 12): modes at k = 8, simulation at k = 4."""
    from .arm import load_reference_arm
    from .dynamics import dynamics_of
    from .dynamics.modal import natural_modes
    from .dynamics.simulation import run_simulation

    arm = load_reference_arm()
    theta, payload = np.radians([20.0, 30.0]), 3.0
    t_modes = _per_call(
        lambda: arm.modes(theta, payload=payload, count=3, segments=MODES_SEGMENTS), repeats
    )
    figures = [
        _figure(
            f"modes, reference arm, k = {MODES_SEGMENTS}",
            t_modes * 1e3,
            "ms",
            "value",
            None,
            "<=",
            1,
            f"arm.modes(theta=(20, 30) deg, payload={payload:g} kg, count=3, "
            f"segments={MODES_SEGMENTS}): the static equilibrium, CRBA, the tangent "
            "stiffness, the eigenproblem and the shapes; model built once",
        )
    ]
    figures.append(_modes_floor_figure(repeats))
    dyn = dynamics_of(arm, SIMULATION_SEGMENTS)
    first = natural_modes(dyn, theta, payload, count=1)
    f1 = float(first.frequencies[0])

    last: dict[int, Any] = {}  # the last run per stage count (the timed runs' result)

    def run(stages: int) -> Any:
        last[stages] = run_simulation(dyn, theta, SIMULATED_TIME, payload, stages=stages)
        return last[stages]

    t_two = _per_run(lambda: run(2), repeats)
    t_one = _per_run(lambda: run(1), min(repeats, 3))
    sim = last[2]
    direction = first.shapes[arm.flexible_links[-1]][0, -1]
    rest = first.centreline[arm.flexible_links[-1]][-1]
    f_sim = ring_frequency(sim.time, (sim.tip - rest) @ direction)
    figures.append(
        _figure(
            f"simulation, reference arm, k = {SIMULATION_SEGMENTS}, speed-up over real time",
            SIMULATED_TIME / t_two,
            "x",
            "value",
            None,
            ">=",
            50,
            f"arm.simulate(theta=(20, 30) deg, {SIMULATED_TIME:g} s, payload={payload:g} kg, "
            f"segments={SIMULATION_SEGMENTS}, stages=2): released from the undeformed arm, "
            f"two-stage Gauss-Legendre at the default step (0.1 % on the first mode): "
            f"{len(sim.time) - 1} steps of {sim.dt * 1e3:.2f} ms, {sim.iterations} RNEA "
            f"calls, {t_two * 1e3:.1f} ms; the tip rings at {f_sim:.3f} Hz, modes "
            f"{f1:.3f} Hz ({(f_sim / f1 - 1) * 100:+.2f} %); the midpoint rule "
            f"(stages=1, the default) at its 0.1 % step: {SIMULATED_TIME / t_one:.0f} x",
        )
    )
    return figures


# ---------------------------------------------------------------------- finite-element anchors
#: Segments of the modes judged at finite-element accuracy (the beam model's default), and
#: the pair the converged reference is extrapolated from.
ANCHOR_SEGMENTS, ANCHOR_REFERENCE = 8, (12, 24)
#: Elements per link of the finite-element codes: OpenSees at the issue's 4 and at 8 (its
#: accuracy at our k = 8); EXUDYN's 2-D geometrically exact beams at 64 (their linear
#: interpolation needs that many for 0.05 % on the third mode).
OPENSEES_ELEMENTS, EXUDYN_ELEMENTS = (4, 8), 64
#: The ur5 pose of the figure (θ, rad) and its payload [kg].
UR5_THETA, UR5_PAYLOAD = (0.3, -1.0, 1.2, -0.5, 0.8, 0.2), 1.0


def _rig_bars() -> tuple[Any, list[float], list[float]]:
    """The rig, its bars' lengths [m] and absolute angles [rad] at θ = (20°, 30°)."""
    from .paper.rig import ReferenceRig

    rig = ReferenceRig.from_json()
    angles = np.cumsum(np.radians([20.0, 30.0]))
    return rig, list(rig.lengths), [float(a) for a in angles]


def _opensees_rig_modes(elements: int, payload: float) -> NDArray[np.float64]:
    """The rig's first three frequencies [Hz] in OpenSees: model, gravity, eigen.

    elasticBeamColumn elements with their consistent mass (``-cMass``) on a Corotational
    transformation; the sections' rotary inertia ρ·I·h, which the element leaves out,
    lumped at the nodes; the weight as element loads and the payload at the tip, a static
    Newton step, then ``eigen``; the base clamped, the joints locked.
    """
    import openseespy.opensees as ops  # optional: pip install openseespy

    rig, lengths, angles = _rig_bars()
    E, rho, A = rig.youngs_modulus, rig.density, rig.area
    Iz = rig.width * rig.height**3 / 12
    ops.logFile(os.devnull, "-noEcho")  # its warnings (the dense eigensolver's) off
    ops.wipe()
    ops.model("basic", "-ndm", 2, "-ndf", 3)
    ops.node(1, 0.0, 0.0)
    ops.fix(1, 1, 1, 1)
    ops.geomTransf("Corotational", 1)
    x, tag, rotary = np.zeros(2), 1, {1: 0.0}
    for L, a in zip(lengths, angles):
        h = L / elements
        for _ in range(elements):
            x = x + h * np.array([math.cos(a), math.sin(a)])
            tag += 1
            ops.node(tag, float(x[0]), float(x[1]))
            ops.element(
                "elasticBeamColumn", tag - 1, tag - 1, tag, A, E, Iz, 1, "-mass", rho * A, "-cMass"
            )
            rotary[tag - 1] += rho * Iz * h / 2
            rotary[tag] = rho * Iz * h / 2
    for node in range(2, tag):
        ops.mass(node, 0.0, 0.0, rotary[node])
    ops.mass(tag, payload, payload, rotary[tag])
    ops.timeSeries("Constant", 1)
    ops.pattern("Plain", 1, 1)
    ops.load(tag, 0.0, -payload * 9.81, 0.0)
    weight = -rho * A * 9.81
    for e in range(1, tag):
        a = angles[(e - 1) // elements]
        ops.eleLoad("-ele", e, "-type", "-beamUniform", weight * math.cos(a), weight * math.sin(a))
    ops.system("BandGeneral")
    ops.numberer("RCM")
    ops.constraints("Plain")
    ops.test("NormDispIncr", 1e-12, 20)
    ops.algorithm("Newton")
    ops.integrator("LoadControl", 1.0)
    ops.analysis("Static")
    ops.analyze(1)
    ops.loadConst("-time", 0.0)
    return np.sqrt(np.array(ops.eigen("-fullGenLapack", 3))) / (2 * math.pi)


def _exudyn_rig_modes(elements: int, payload: float) -> NDArray[np.float64]:
    """The rig's first three frequencies [Hz] in EXUDYN: model, static solve, eigenvalues.

    ObjectBeamGeometricallyExact2D elements (shear-deformable, Cowper's κ: Timoshenko's
    beam), the weight as mass-proportional loads, the payload a rigid body on the tip
    node, the base clamped; ``SolveStatic``, then ``ComputeODE2Eigenvalues`` about it.
    """
    import exudyn as exu  # optional: pip install exudyn

    mbs = exu.SystemContainer().AddSystem()
    _exudyn_rig(mbs, elements, payload)
    mbs.Assemble()
    settings = exu.SimulationSettings()
    settings.linearSolver.solverType = exu.LinearSolverType.EigenDense
    settings.staticSolver.newton.relativeTolerance = 1e-5  # its residual's floor: 1e-8
    settings.staticSolver.verboseMode = 0
    settings.solutionSettings.writeSolutionToFile = False  # no solution/ folder here
    mbs.SolveStatic(settings)
    state = mbs.systemData.GetODE2Coordinates()
    mbs.systemData.SetODE2Coordinates(state, exu.ConfigurationType.Initial)
    found, _ = mbs.ComputeODE2Eigenvalues(
        settings,
        constrainedCoordinates=[0, 1, 2],
        convert2Frequencies=True,
        ignoreAlgebraicEquations=True,
    )
    return np.array(found[:3], dtype=float)


def _exudyn_rig(mbs: Any, elements: int, payload: float) -> None:
    """The rig in the EXUDYN system ``mbs``: the beams, the payload, the weight, the clamp."""
    from exudyn.itemInterface import (
        CoordinateConstraint,
        LoadMassProportional,
        MarkerBodyMass,
        MarkerNodeCoordinate,
        NodePointGround,
        NodeRigidBody2D,
        ObjectBeamGeometricallyExact2D,
        ObjectRigidBody2D,
    )

    rig, lengths, angles = _rig_bars()
    E, rho, A, nu = rig.youngs_modulus, rig.density, rig.area, rig.poissons_ratio
    Iz = rig.width * rig.height**3 / 12
    shear = rig.section().shear_factor(nu) * E / (2 * (1 + nu)) * A
    x = np.zeros(2)
    nodes = [mbs.AddNode(NodeRigidBody2D(referenceCoordinates=[0.0, 0.0, 0.0]))]
    bodies = []
    for L, a in zip(lengths, angles):
        h = L / elements
        for _ in range(elements):
            x = x + h * np.array([math.cos(a), math.sin(a)])
            nodes.append(mbs.AddNode(NodeRigidBody2D(referenceCoordinates=[*x, 0.0])))
            beam = ObjectBeamGeometricallyExact2D(
                nodeNumbers=nodes[-2:],
                length=h,
                massPerLength=rho * A,
                crossSectionInertia=rho * Iz,
                bendingStiffness=E * Iz,
                axialStiffness=E * A,
                shearStiffness=shear,
                includeReferenceRotations=False,
            )
            bodies.append(mbs.AddObject(beam))
    tip = ObjectRigidBody2D(mass=payload, inertia=0.0, nodeNumber=nodes[-1])
    bodies.append(mbs.AddObject(tip))
    for body in bodies:
        marker = mbs.AddMarker(MarkerBodyMass(bodyNumber=body))
        mbs.AddLoad(LoadMassProportional(markerNumber=marker, loadVector=[0.0, -9.81, 0.0]))
    ground = mbs.AddNode(NodePointGround(referenceCoordinates=[0.0, 0.0, 0.0]))
    fixed = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=ground, coordinate=0))
    for c in range(3):
        marker = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=nodes[0], coordinate=c))
        mbs.AddObject(CoordinateConstraint(markerNumbers=[fixed, marker]))


def _converged(
    coarse: NDArray[np.float64], fine: NDArray[np.float64], order: float
) -> NDArray[np.float64]:
    """Richardson's extrapolation from k and 2k at the given order of convergence."""
    return fine + (fine - coarse) / (2.0**order - 1.0)


def _percent(errors: NDArray[np.float64]) -> str:
    """Relative errors as signed percentages, e.g. ``+0.0000/+0.0002/+0.0029 %``."""
    return "/".join(f"{e * 100:+.4f}" for e in errors) + " %"


def _installed(module: str) -> bool:
    """Whether an optional package imports here (openseespy also needs libblas)."""
    import importlib

    try:
        importlib.import_module(module)
    except Exception:  # ImportError, or openseespy's RuntimeError without libblas
        return False
    return True


def _fe_anchor_figures(repeats: int) -> list[Figure]:
    """The modes at finite-element accuracy (issue 20, item 2), beside OpenSees and EXUDYN.

    The rig at θ = (20°, 30°) with 3 kg, its first three frequencies: the errors at the
    beam model's default k = 8 against the converged reference (Richardson's extrapolation
    of this model from k = 12 and 24, at the orders measured against the independent frame
    of tests/test_fe_modes.py: 4 for Euler–Bernoulli, 2 for Timoshenko's beam), and the
    cost of a call beside the finite-element codes' at equal or lower accuracy (each: the
    model, the static equilibrium under gravity and the eigenproblem; OpenSees at 4 and 8
    elements per link, EXUDYN at 64); ur5's two tubes likewise. OpenSees and EXUDYN are
    optional (``pip install openseespy exudyn``): without them their figures say so and
    are not judged.
    """
    from .arm import load_reference_arm
    from .dynamics import dynamics_of
    from .dynamics.modal import natural_modes

    theta, payload = np.radians([20.0, 30.0]), 3.0
    rig, _, _ = _rig_bars()
    figures: list[Figure] = []
    reference: dict[bool, NDArray[np.float64]] = {}
    cost: dict[bool, float] = {}
    accuracy: dict[bool, float] = {}
    for shear in (False, True):
        arm = load_reference_arm()
        arm.set_deflection_model(rig.beam_model(arm, timoshenko=shear))
        coarse, fine = (
            natural_modes(dynamics_of(arm, k), theta, payload, 3).frequencies
            for k in ANCHOR_REFERENCE
        )
        reference[shear] = _converged(coarse, fine, 2.0 if shear else 4.0)
        errors = {
            k: arm.modes(theta, payload, 3, segments=k).frequencies / reference[shear] - 1
            for k in (4, ANCHOR_SEGMENTS)
        }
        cost[shear] = _per_call(
            partial(arm.modes, theta, payload, 3, segments=ANCHOR_SEGMENTS), repeats
        )
        accuracy[shear] = float(np.abs(errors[ANCHOR_SEGMENTS]).max())
        theory = "Timoshenko" if shear else "Euler-Bernoulli"
        figures.append(
            _figure(
                f"modes, reference arm, {theory}, k = {ANCHOR_SEGMENTS}, largest error of f1..f3",
                accuracy[shear] * 100,
                "%",
                "value",
                None,
                "<=",
                0.05,
                f"theta=(20, 30) deg, {payload:g} kg, the links' consistent mass, against "
                f"{np.round(reference[shear], 3).tolist()} Hz (this model at k = "
                f"{ANCHOR_REFERENCE[0]} and {ANCHOR_REFERENCE[1]}, extrapolated): k = "
                f"{ANCHOR_SEGMENTS} {_percent(errors[ANCHOR_SEGMENTS])}, k = 4 "
                f"{_percent(errors[4])}; {cost[shear] * 1e3:.2f} ms a call",
            )
        )
    figures += _opensees_figures(reference[False], theta, payload, repeats)
    figures.append(_exudyn_figure(reference[True], cost[True], accuracy[True], payload, repeats))
    figures.append(_ur5_modes_figure(repeats))
    return figures


def _exudyn_figure(
    reference: NDArray[np.float64], cost: float, accuracy: float, payload: float, repeats: int
) -> Figure:
    """This model (timoshenko=True) beside EXUDYN's 2-D beams at 64 elements per link.

    Args:
        reference: The converged frequencies of the rig with shear [Hz].
        cost: This model's time a call at k = 8 [s].
        accuracy: Its largest relative error of f1..f3.
        payload: The payload [kg].
        repeats: Timed runs of EXUDYN (at most 3: it takes about 0.1 s).
    """
    name = (
        f"modes, reference arm, Timoshenko, k = {ANCHOR_SEGMENTS} vs EXUDYN at "
        f"{EXUDYN_ELEMENTS} elements per link"
    )
    if not _installed("exudyn"):
        return Figure(
            name, None, "ms", "semiflex / EXUDYN", None, "<= 1", None, "exudyn not installed"
        )
    found = _exudyn_rig_modes(EXUDYN_ELEMENTS, payload)
    spent = _per_run(lambda: _exudyn_rig_modes(EXUDYN_ELEMENTS, payload), min(repeats, 3))
    return _figure(
        name,
        cost * 1e3,
        "ms",
        "semiflex / EXUDYN",
        cost / spent,
        "<=",
        1,
        f"timoshenko=True beside EXUDYN's shear-deformable 2-D beams "
        f"(ObjectBeamGeometricallyExact2D; model, SolveStatic and ComputeODE2Eigenvalues): "
        f"this model {accuracy * 100:.4f} %, EXUDYN {_percent(found / reference - 1)} in "
        f"{spent * 1e3:.1f} ms",
    )


def _interleaved(funcs: dict[Any, Callable[[], object]], repeats: int) -> dict[Any, float]:
    """Median time of one call [s] of each function, timed in turns (the same load on all).

    Each is warmed up and given a loop of about 5 ms; then ``repeats`` rounds time one loop
    of each in turn.
    """
    numbers = {}
    for key, func in funcs.items():
        number = 1
        while timeit.timeit(func, number=number) < 0.005 and number < 1 << 16:
            number *= 2
        numbers[key] = number
    times: dict[Any, list[float]] = {key: [] for key in funcs}
    for _ in range(max(repeats, 3)):
        for key, func in funcs.items():
            times[key].append(timeit.timeit(func, number=numbers[key]) / numbers[key])
    return {key: statistics.median(value) for key, value in times.items()}


def _opensees_figures(
    reference: NDArray[np.float64], theta: NDArray[np.float64], payload: float, repeats: int
) -> list[Figure]:
    """This model beside OpenSees at equal accuracy: k = 4 vs 4 elements, k = 8 vs 8."""
    from .arm import load_reference_arm

    arm = load_reference_arm()
    names = [
        f"modes, reference arm, k = {n} vs OpenSees at {n} elements per link (equal accuracy)"
        for n in OPENSEES_ELEMENTS
    ]
    if not _installed("openseespy.opensees"):
        return [
            Figure(
                name,
                None,
                "ms",
                "semiflex / OpenSees",
                None,
                "<= 1",
                None,
                "openseespy not installed",
            )
            for name in names
        ]
    funcs: dict[Any, Callable[[], object]] = {}
    errors = {}
    for n in OPENSEES_ELEMENTS:
        funcs["semiflex", n] = partial(arm.modes, theta, payload, 3, segments=n)
        funcs["opensees", n] = partial(_opensees_rig_modes, n, payload)
        ours = arm.modes(theta, payload, 3, segments=n).frequencies
        errors["semiflex", n] = ours / reference - 1
        errors["opensees", n] = _opensees_rig_modes(n, payload) / reference - 1
    spent = _interleaved(funcs, repeats)
    return [
        _figure(
            name,
            spent["semiflex", n] * 1e3,
            "ms",
            "semiflex / OpenSees",
            spent["semiflex", n] / spent["opensees", n],
            "<=",
            1,
            f"Euler-Bernoulli, theta=(20, 30) deg, {payload:g} kg, both about their static "
            f"equilibrium under gravity, timed in turns; errors of f1..f3: this model at "
            f"k = {n} {_percent(errors['semiflex', n])}, OpenSees (elasticBeamColumn, -cMass, "
            f"Corotational; model, static step and eigen) {_percent(errors['opensees', n])} "
            f"in {spent['opensees', n] * 1e3:.2f} ms",
        )
        for name, n in zip(names, OPENSEES_ELEMENTS)
    ]


def _ur5_modes_figure(repeats: int) -> Figure:
    """ur5's first three frequencies at k = 8 against its converged reference."""
    from .deflection import BeamModel, Material
    from .dynamics import dynamics_of
    from .dynamics.modal import natural_modes

    arm, sections = _ur5_tubes()
    arm.set_deflection_model(BeamModel(arm, sections, Material.aluminium()))
    theta = np.array(UR5_THETA)
    coarse, fine = (
        natural_modes(dynamics_of(arm, k), theta, UR5_PAYLOAD, 3).frequencies for k in (6, 12)
    )
    reference = _converged(coarse, fine, 4.0)
    errors = {
        k: arm.modes(theta, UR5_PAYLOAD, 3, segments=k).frequencies / reference - 1
        for k in (2, ANCHOR_SEGMENTS)
    }
    spent = _per_call(lambda: arm.modes(theta, UR5_PAYLOAD, 3, segments=ANCHOR_SEGMENTS), repeats)
    return _figure(
        f"modes, ur5, k = {ANCHOR_SEGMENTS}, largest error of f1..f3",
        float(np.abs(errors[ANCHOR_SEGMENTS]).max()) * 100,
        "%",
        "value",
        None,
        "<=",
        0.05,
        f"upper arm and forearm aluminium tubes 60x3 and 50x3 mm (tests/helpers.ur5_arm), "
        f"theta={list(UR5_THETA)} rad, {UR5_PAYLOAD:g} kg, against "
        f"{np.round(reference, 3).tolist()} Hz (k = 6 and 12 extrapolated): k = "
        f"{ANCHOR_SEGMENTS} {_percent(errors[ANCHOR_SEGMENTS])}, k = 2 "
        f"{_percent(errors[2])}; {spent * 1e3:.2f} ms a call",
    )


#: Measurements of the identification figures, and segments of the nonlinear one.
IDENTIFY_ROWS, IDENTIFY_SEGMENTS = 100, 4


def _identification_figures(repeats: int) -> list[Figure]:
    """The two figures of the calibration (issue 18): 12 ur5 stiffnesses, 100 measurements.

    The measurements are the tracker's (a reflector off tool0, σ = 20 µm, absolute: the
    registration and tool offset fitted too) at random postures under random payloads
    and tool wrenches, made by the attached model at true values 10-30 % off nominal.
    """
    from .core import Wrench

    arm, sections = _ur5_tubes()
    rng = np.random.default_rng(18)
    count = IDENTIFY_ROWS
    thetas = rng.uniform(-np.pi, np.pi, (count, 6))
    payloads = rng.choice([0.0, 2.0, 5.0], count)
    loads = [Wrench("tool0", rng.normal(0, 100, (count, 3)), rng.normal(0, 10, (count, 3)))]
    calibration = _Calibration(arm, sections, rng, thetas, payloads, loads)
    return [calibration.figure(nonlinear, repeats) for nonlinear in (False, True)]


@dataclass(frozen=True)
class _Calibration:
    """The calibration problem of :func:`_identification_figures`, one model at a time.

    Attributes:
        arm: The ur5, spatial, its upper arm and forearm flexible.
        sections: Their sections.
        rng: The random generator of the true values and the noise (shared by the models).
        thetas: (count, 6) postures [rad].
        payloads: (count,) payloads [kg].
        loads: The tool wrenches, one per posture.
    """

    arm: FlexibleArm
    sections: dict[str, Section]
    rng: np.random.Generator
    thetas: np.ndarray
    payloads: np.ndarray
    loads: list[Any]

    def figure(self, nonlinear: bool, repeats: int) -> Figure:
        """Measure with the linear or nonlinear model at true values, identify, time it."""
        from .deflection import BeamModel, Material
        from .identification import Measurements, identify, parameter_names
        from .identification.parameters import ParameterSet
        from .identification.sensitivity import Evaluator

        arm, rng, thetas, payloads, loads = (
            self.arm,
            self.rng,
            self.thetas,
            self.payloads,
            self.loads,
        )
        count = len(thetas)
        tool, sigma = np.array([0.05, 0.02, 0.1]), 2e-5
        kw: dict[str, Any] = {"segments": IDENTIFY_SEGMENTS} if nonlinear else {}
        model = BeamModel(
            arm, self.sections, Material.aluminium(), joint_stiffness=2e4, nonlinear=nonlinear, **kw
        )
        arm.set_deflection_model(model)
        names = [n for n in parameter_names(model) if not n.endswith(".EA")]
        params = ParameterSet(model, names)
        truth = params.nominal * rng.uniform(0.7, 1.3, params.count)
        evaluator = Evaluator(params, thetas, payloads.tolist(), loads, nonlinear)
        poses, _ = evaluator(1.0 / truth)
        tips = poses[:, :3, 3] + poses[:, :3, :3] @ tool
        tips += sigma * rng.standard_normal(tips.shape)
        meas = Measurements(thetas, tips, payloads, loads, sigma)
        last: list[Any] = []

        def run() -> None:
            last[:] = [identify(arm, meas, names)]

        t = _per_run(run, min(repeats, 3) if nonlinear else repeats)
        result = last[0]
        worst = max(
            abs(result.parameters[n] / v - 1.0) / (result.std[n] / v) for n, v in zip(names, truth)
        )
        label = f"nonlinear k={IDENTIFY_SEGMENTS}" if nonlinear else "linear"
        return _figure(
            f"identify {len(names)} parameters from {count} measurements, {label}",
            t,
            "s",
            "value",
            None,
            "<=",
            10 if nonlinear else 1,
            f"ur5, 6 joint springs and EIy, EIz, GJ of 2 links, absolute (registration "
            f"and tool offset fitted), sigma = 20 um: {result.iterations} Gauss-Newton "
            f"iterations, chi2/nu = {result.chi2 / result.dof:.3f}, worst error "
            f"{worst:.2f} std",
        )


# ---------------------------------------------------------------------- output
def to_json(result: dict) -> str:
    """The result as JSON text."""
    return json.dumps(result, indent=2, ensure_ascii=False)


def figure_cells(figure: dict[str, Any], verdicts: dict[bool | None, str]) -> list[str]:
    """A figure of the result as its table row.

    Args:
        figure: One entry of the result's ``figures``.
        verdicts: The verdict's text for ``ok`` True (met), False (missed) and None (no
            target to meet, or not measured).

    Returns:
        The six cells: name, measured ("not available" when there is none), judged by,
        target, verdict, and the cost in bare-FK units (:attr:`Figure.bare_fk`, "-" for a
        figure that is not a time).
    """
    f = figure
    value = "not available" if f["value"] is None else f"{f['value']:.3g} {f['unit']}"
    if f["judged"] == "value":
        judged = "the value"
    elif f["ratio"] is None:  # not measured (an optional code not installed)
        judged = f"{f['judged']}: not available"
    else:
        judged = f"{f['judged']} = {f['ratio']:.3g}"
    units = f.get("bare_fk")  # results written before the yardstick have none
    in_bare = "-" if units is None else f"{units:.3g}"
    return [f["name"], value, judged, f["target"], verdicts[f["ok"]], in_bare]


#: The header of the table's columns (:func:`figure_cells`).
TABLE_COLUMNS = ("figure", "measured", "judged by", "target", "verdict", "x bare FK")


def format_table(result: dict) -> str:
    """The result as a plain-text table: the cells of :func:`figure_cells`, then the notes.

    The last column is each timing figure's cost in units of bare Pinocchio FK measured in
    the same run (:attr:`Figure.bare_fk`): it moves little with the machine's speed.
    """
    m = result["machine"]
    lines = [
        f"semiflex bench: reference arm (planar), Python {m['python']}, numpy {m['numpy']}, "
        f"Pinocchio {m['pinocchio']}",
        f"{'one thread' if m['single_threaded'] else 'BLAS threads not limited to 1'}, "
        f"median of {m['repeats']} repeats after a warm-up, N = {m['size']:,}"
        + (f", OPENBLAS_CORETYPE={m['OPENBLAS_CORETYPE']}" if m["OPENBLAS_CORETYPE"] else ""),
        "",
    ]
    rows = [list(TABLE_COLUMNS)]
    verdicts: dict[bool | None, str] = {True: "meets", False: "MISSES", None: "-"}
    rows += [figure_cells(f, verdicts) for f in result["figures"]]
    widths = [max(len(r[i]) for r in rows) for i in range(len(TABLE_COLUMNS))]
    for k, row in enumerate(rows):
        lines.append("  ".join(cell.ljust(w) for cell, w in zip(row, widths)).rstrip())
        if k == 0:
            lines.append("  ".join("-" * w for w in widths))
    lines.append("")
    for f in result["figures"]:
        if f["note"]:
            lines.append(f"- {f['name']}: {f['note']}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Run ``python -m semiflex_pin.bench [--json] [--size N] [--repeats R]``."""
    import argparse

    parser = argparse.ArgumentParser(prog="semiflex bench", description=__doc__)
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--size", type=int, default=DEFAULT_SIZE)
    parser.add_argument("--repeats", type=int, default=DEFAULT_REPEATS)
    args = parser.parse_args(argv)
    from .exceptions import SemiflexError

    try:
        progress = (
            None if args.json else (lambda name: print(f"measuring {name} ...", file=sys.stderr))
        )
        result = run_bench(args.size, args.repeats, progress=progress)
    except SemiflexError as err:
        print(f"semiflex: error: {err}", file=sys.stderr)
        return 2
    print(to_json(result) if args.json else format_table(result))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
