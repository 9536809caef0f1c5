"""Tests of semiflex_pin.memory: the memory budget, the estimates and the refusals (issue 19).

The estimates are checked against memory measured in the tests: tracemalloc for numpy
arrays, the peak resident size (``resource.getrusage``) of a fresh process for Pinocchio's
Data, which tracemalloc does not see. Sizes, not times: nothing here is timing-sensitive.
"""

from __future__ import annotations

import math
import re
import subprocess
import sys
import textwrap
import tracemalloc
import warnings
from pathlib import Path

import numpy as np
import pytest

import semiflex_pin as sf
from semiflex_pin import memory
from semiflex_pin.kinematics.batch import CHUNK_ROW_BYTES
from semiflex_pin.validation import DEFAULT_CHUNK
from semiflex_pin.workspace import MAP_ROW_FLOATS

ROOT = Path(__file__).resolve().parents[1]
RAISE = (
    "or raise the budget (sf.set_memory_budget, 'with sf.memory_budget(...)', "
    "SEMIFLEX_MEMORY_BUDGET, or semiflex --memory-budget)"
)


@pytest.fixture(autouse=True)
def _no_budget_set(monkeypatch):
    monkeypatch.delenv("SEMIFLEX_MEMORY_BUDGET", raising=False)
    sf.set_memory_budget(None)
    yield
    sf.set_memory_budget(None)


@pytest.fixture(scope="module")
def arm():
    return sf.load_reference_arm()


def refused(call, budget):
    with sf.memory_budget(budget), pytest.raises(sf.MemoryBudgetError) as info:
        call()
    return info.value


# ---------------------------------------------------------------------- the budget
@pytest.mark.parametrize(
    ("value", "expected"),
    [
        (2**30, 2**30),
        (2.5e9, 2.5e9),
        ("8GiB", 8 * 2**30),
        ("8g", 8 * 2**30),
        ("512 MB", 512e6),
        ("2.5e9", 2.5e9),
        ("unlimited", math.inf),
        (math.inf, math.inf),
    ],
)
def test_budget_values(value, expected):
    assert memory.parse_budget(value) == expected


@pytest.mark.parametrize("value", [0, -1, True, math.nan, "8 parsecs", "", [1]])
def test_bad_budget_values_are_refused(value):
    with pytest.raises(sf.InvalidOptionError) as info:
        memory.parse_budget(value)
    assert str(info.value) == (
        "memory budget must be a number of bytes > 0, a size such as '8GiB', '512MB' or "
        f"'2e9', or 'unlimited', got {value!r}"
    )


def test_the_default_is_half_the_machines_memory_and_the_budget_can_be_raised(monkeypatch):
    total = memory.machine_memory()
    assert total is not None and total > 2**28  # Linux: /proc's pages, or the cgroup limit
    assert sf.get_memory_budget() == memory.DEFAULT_FRACTION * total == 0.5 * total
    monkeypatch.setenv("SEMIFLEX_MEMORY_BUDGET", "64GiB")
    assert sf.get_memory_budget() == 64 * 2**30
    sf.set_memory_budget("128GiB")  # the process's setting over the environment
    assert sf.get_memory_budget() == 128 * 2**30
    with sf.memory_budget("1GiB") as inner:  # the block's over both
        assert inner == sf.get_memory_budget() == 2**30
        with sf.memory_budget("unlimited"):
            assert sf.get_memory_budget() == math.inf
        assert sf.get_memory_budget() == 2**30
    assert sf.get_memory_budget() == 128 * 2**30
    monkeypatch.setenv("SEMIFLEX_MEMORY_BUDGET", "lots")
    sf.set_memory_budget(None)
    with pytest.raises(sf.InvalidOptionError, match=r"^SEMIFLEX_MEMORY_BUDGET must be .* 'lots'$"):
        sf.get_memory_budget()


# ---------------------------------------------------------------------- refusals
def test_a_long_simulation_is_refused_before_it_allocates(arm, monkeypatch):
    theta = np.radians([20.0, 30.0])
    tracemalloc.start()
    with pytest.raises(sf.MemoryBudgetError):  # the default budget
        sf.simulate(arm, theta, 1e5)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 50e6  # refused, not attempted (the run took 25.6 GiB)
    err = refused(lambda: sf.simulate(arm, theta, 1e5), "8GiB")
    samples, coordinates, step = re.match(
        r"^simulate: keeping all (\d+) samples of (\d+) coordinates \(a duration of 100000 s "
        r"in steps of (\S+) s\)",
        str(err),
    ).groups()
    samples, coordinates = int(samples), int(coordinates)
    assert coordinates == 2 * 8 * 3  # two links of 8 segments, 3 virtual joints each
    assert abs((samples - 1) * float(step) / 1e5 - 1.0) < 2e-3  # the step as printed
    assert err.estimate == 8 * samples * (2 * coordinates + 2 * 2 + 4)  # z, ż, θ, θ̇, tip, t
    assert err.budget == 8 * 2**30
    assert str(err) == (
        f"simulate: keeping all {samples} samples of 48 coordinates (a duration of 100000 s "
        f"in steps of {step} s) needs about {err.estimate / 2**30:.3g} GiB, more than the "
        "memory budget of 8 GiB (memory_budget('8GiB')): a shorter duration, or a larger "
        f"dt (fewer, longer steps); {RAISE}"
    )
    assert isinstance(err, MemoryError)  # what a caller catching MemoryError expects
    monkeypatch.setenv("SEMIFLEX_MEMORY_BUDGET", "100kB")
    with pytest.raises(sf.MemoryBudgetError, match=r"\(SEMIFLEX_MEMORY_BUDGET=100kB\)"):
        sf.simulate(arm, theta, 0.5, segments=1)  # 217 kB of samples


@pytest.mark.parametrize(
    ("segments", "nv", "budget", "grows", "estimate"),
    [
        (16, 98, "16MiB", "its pinocchio Data grows as nv³", 33.0 * 98**3),  # pin 4.1: four
        (64, 386, "16MiB", "its engine grows as nv²", 128.0 * 386**2),  # nv×nv×nv tensors
        (200, 1202, "64MiB", "its engine grows as nv²", 128.0 * 1202**2),
        (20000, 120002, "1GiB", "its engine grows as nv²", 128.0 * 120002**2),
    ],
)
def test_many_segments_are_refused_before_the_model_is_built(
    arm, segments, nv, budget, grows, estimate
):
    beam = arm.deflection_model
    err = refused(
        lambda: sf.BeamModel(arm, beam.sections, beam.materials, nonlinear=True, segments=segments),
        budget,
    )
    assert err.estimate == estimate == memory.engine_bytes(nv)
    size, limit = memory.format_bytes(estimate), memory.format_bytes(memory.parse_budget(budget))
    assert str(err) == (
        f"the segmented model of {segments} segments per flexible link (nv = {nv}; {grows}) "
        f"needs about {size}, more than the memory budget of {limit} "
        f"(memory_budget({budget!r})): fewer segments (each adds 6 to nv); {RAISE}"
    )


def test_a_model_gets_a_pinocchio_data_up_to_the_limit(monkeypatch):
    assert memory.PINOCCHIO_DATA_LIMIT == 64 * 2**20
    assert memory.uses_data(126) and not memory.uses_data(127)  # 33·126³ = 63.1 MiB
    assert memory.engine_bytes(126) == memory.data_bytes(126)
    assert memory.engine_bytes(127) == memory.WORLD_BYTES_PER_NV2 * 127**2
    monkeypatch.setattr(memory, "PINOCCHIO_DATA_LIMIT", 0.0)  # read at each call
    assert not memory.uses_data(2) and memory.engine_bytes(2) == 128.0 * 4


def test_the_budget_covers_the_worker_processes(arm):
    beam = arm.deflection_model
    soft = sf.NonlinearBeamModel(arm, beam.sections, beam.materials, segments=8)
    thetas = np.radians([[10.0, 20.0], [30.0, 40.0], [50.0, 60.0], [70.0, 80.0]])
    per_worker = memory.WORKER_PROCESS_BYTES + 33.0 * 50**3  # nv = 2 + 2·8·3
    err = refused(lambda: soft.batch(thetas, 1.0, workers=3), "300MiB")
    assert err.estimate == 3 * per_worker
    assert str(err) == (
        "workers=3: 3 worker processes, each with its own copy of the segmented model (nv = "
        f"50) and its pinocchio Data needs about {3 * per_worker / 2**20:.3g} MiB, more than "
        f"the memory budget of 300 MiB (memory_budget('300MiB')): fewer workers, or fewer "
        f"segments; {RAISE}"
    )
    with sf.memory_budget("300MiB"):  # one process: no worker, nothing more to check
        assert soft.batch(thetas, 1.0, workers=1).shape == (4, 2, 3)


def test_the_workers_estimate_is_the_engines(arm):
    beam = arm.deflection_model
    soft = sf.NonlinearBeamModel(arm, beam.sections, beam.materials, segments=32)
    thetas = np.radians([[10.0, 20.0], [30.0, 40.0]])
    per_worker = memory.WORKER_PROCESS_BYTES + 128.0 * 194**2  # nv = 2 + 2·32·3: no Data
    err = refused(lambda: soft.batch(thetas, 1.0, workers=2), "300MiB")
    assert err.estimate == 2 * per_worker
    assert str(err) == (
        "workers=2: 2 worker processes, each with its own copy of the segmented model (nv = "
        f"194) and its engine needs about {2 * per_worker / 2**20:.3g} MiB, more than the "
        f"memory budget of 300 MiB (memory_budget('300MiB')): fewer workers, or fewer "
        f"segments; {RAISE}"
    )


@pytest.mark.parametrize(
    ("call", "floats"),
    [
        ("tip_position_batch", 4),
        ("deflection_batch", 7),
        ("joint_deflection_batch", 3),
        ("forward_kinematics_batch", 16),
    ],
)
def test_a_huge_batch_is_refused_with_its_estimate(arm, call, floats):
    thetas = np.broadcast_to(np.zeros(2), (10**8, 2))  # a view: nothing allocated
    args = () if call == "forward_kinematics_batch" else (2.0,)
    peak, err = traced_peak(lambda: refused(lambda: getattr(arm, call)(thetas, *args), "1GiB"))
    assert peak < 10e6  # refused before the inputs are converted
    assert err.estimate == 8 * 10**8 * floats + CHUNK_ROW_BYTES * DEFAULT_CHUNK
    assert str(err) == (
        f"{call} of 100000000 configurations needs about {err.estimate / 2**30:.3g} GiB, "
        "more than the memory budget of 1 GiB (memory_budget('1GiB')): split the "
        f"configurations over several calls; {RAISE}"
    )


def test_a_huge_error_map_is_refused(arm):
    err = refused(lambda: sf.error_map(arm, resolution=20000), "1GiB")
    assert err.estimate == 8 * 20000**2 * MAP_ROW_FLOATS + CHUNK_ROW_BYTES * DEFAULT_CHUNK
    assert str(err).startswith(
        "error_map(resolution=20000) of 400000000 configurations needs about 65.6 GiB, more "
        "than the memory budget of 1 GiB (memory_budget('1GiB')): a lower resolution; "
    )


def test_the_cli_prints_the_refusal_without_a_traceback(tmp_path):
    result = subprocess.run(
        [sys.executable, "-m", "semiflex_pin.cli", "map", "--resolution", "20000", "--out",
         str(tmp_path / "sim")],
        capture_output=True,
        text=True,
        cwd=ROOT,
        env={"SEMIFLEX_MEMORY_BUDGET": "2GiB", "PATH": "/usr/bin:/bin"},
    )  # fmt: skip
    assert result.returncode == 2
    assert result.stderr.startswith(
        "semiflex: error: error_map(resolution=20000) of 400000000 configurations needs about "
        "65.6 GiB, more than the memory budget of 2 GiB (SEMIFLEX_MEMORY_BUDGET=2GiB): a "
        "lower resolution; or raise the budget"
    )
    assert "(SEMIFLEX_MEMORY_BUDGET=2GiB)" in result.stderr
    assert "Traceback" not in result.stderr and result.stderr.count("\n") == 1
    assert not (tmp_path / "sim").exists()


# ---------------------------------------------------------------------- estimates, measured
def traced_peak(call):
    """Peak of the memory numpy and Python allocate during ``call()`` [bytes]."""
    tracemalloc.start()
    try:
        result = call()
        return tracemalloc.get_traced_memory()[1], result
    finally:
        tracemalloc.stop()


@pytest.mark.parametrize(
    ("segments", "nv", "calls"),
    [
        (16, 98, ""),  # a pinocchio Data: 31 MB estimated, 33 MB measured here (build)
        # the engine without a Data, the model with its statics and modes: 46 MB estimated,
        # 48 MB measured here
        (100, 602, "arm.set_deflection_model(soft); soft(THETA, 3.0); modes(arm, THETA, 3.0)"),
    ],
)
def test_the_segmented_models_estimate_is_within_a_factor_2_of_the_measured_peak(
    segments, nv, calls
):
    # Pinocchio allocates in C++: the rise of the peak resident size of a fresh process
    # (Linux's VmHWM, the high-water mark getrusage's ru_maxrss reports)
    script = textwrap.dedent(
        f"""
        import warnings
        warnings.simplefilter("ignore")
        import numpy as np
        import semiflex_pin as sf
        from semiflex_pin.dynamics import modes
        arm = sf.load_reference_arm()
        beam = arm.deflection_model
        THETA = np.radians([20.0, 30.0])
        def peak():  # VmHWM: this process's own (ru_maxrss keeps the parent's from fork)
            with open("/proc/self/status") as status:
                line = next(x for x in status if x.startswith("VmHWM:"))
            return int(line.split()[1]) * 1024
        before = peak()
        soft = sf.BeamModel(
            arm, beam.sections, beam.materials, nonlinear=True, segments={segments}
        )
        {calls}
        print(soft.segmented.model.nv, peak() - before)
        """
    )
    out = subprocess.run(
        [sys.executable, "-c", script],
        capture_output=True,
        text=True,
        cwd=ROOT,
        check=True,
        env={"OPENBLAS_NUM_THREADS": "1", "PATH": "/usr/bin:/bin"},
    ).stdout.split()
    measured = int(out[1])
    assert int(out[0]) == nv
    estimate = memory.engine_bytes(nv)
    assert estimate / 2 <= measured <= 2 * estimate


def test_a_simulations_samples_are_within_a_factor_2_of_the_measured_peak(arm):
    from semiflex_pin.dynamics.simulation import simulation_bytes

    theta = np.radians([20.0, 30.0])
    sf.simulate(arm, theta, 0.01, segments=1)  # the model built and cached outside the trace
    peak, sim = traced_peak(lambda: sf.simulate(arm, theta, 0.5, segments=1))
    estimate = simulation_bytes(sim.time.size - 1, sim.z.shape[1], 2)
    assert estimate == sim.time.nbytes + sum(
        a.nbytes for a in (sim.z, sim.z_dot, sim.theta, sim.theta_dot, sim.tip)
    )
    assert estimate / 2 <= peak <= 2 * estimate  # measured here: 1 %


@pytest.mark.parametrize(
    ("call", "floats"),
    [
        ("tip_position_batch", 4),
        ("deflection_batch", 7),
        ("joint_deflection_batch", 3),
        ("forward_kinematics_batch", 16),
    ],
)
def test_a_batchs_estimate_is_within_a_factor_2_of_the_measured_peak(arm, call, floats):
    count = 400_000
    thetas = np.random.default_rng(3).uniform(-1.0, 1.0, (count, 2))
    args = () if call == "forward_kinematics_batch" else (2.0,)
    function = getattr(arm, call)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", sf.BeamRangeWarning)
        function(thetas[:10], *args)  # programs compiled outside the trace
        peak, _ = traced_peak(lambda: function(thetas, *args))
    estimate = 8 * count * floats + CHUNK_ROW_BYTES * DEFAULT_CHUNK
    assert estimate / 2 <= peak <= 2 * estimate


def test_an_error_maps_estimate_is_within_a_factor_2_of_the_measured_peak(arm):
    sf.error_map(arm, resolution=3)
    peak, _ = traced_peak(lambda: sf.error_map(arm, resolution=400))
    estimate = 8 * 400**2 * MAP_ROW_FLOATS + CHUNK_ROW_BYTES * DEFAULT_CHUNK
    assert estimate / 2 <= peak <= 2 * estimate


def test_the_cli_takes_a_budget_option(tmp_path, capsys):
    from semiflex_pin.cli import main

    out = str(tmp_path / "map")
    assert main(["map", "--resolution", "20000", "--memory-budget", "1GiB", "--out", out]) == 2
    assert capsys.readouterr().err == (
        "semiflex: error: error_map(resolution=20000) of 400000000 configurations needs about "
        "65.6 GiB, more than the memory budget of 1 GiB (--memory-budget 1GiB): a lower "
        f"resolution; {RAISE}\n"
    )
    assert main(["map", "--resolution", "3", "--memory-budget", "lots", "--out", out]) == 2
    assert capsys.readouterr().err == (
        "semiflex: error: --memory-budget must be a number of bytes > 0, a size such as "
        "'8GiB', '512MB' or '2e9', or 'unlimited', got 'lots'\n"
    )
    assert main(["map", "--resolution", "3", "--memory-budget", "unlimited", "--out", out]) == 0
    assert sf.get_memory_budget() == 0.5 * memory.machine_memory()  # the block is over


def test_a_simulations_deflection_rows_are_checked_before_they_are_computed(arm):
    sim = sf.simulate(arm, np.radians([20.0, 30.0]), 0.05, segments=1)
    samples = sim.z.shape[0]
    err = refused(lambda: sim.deflection, "1kB")
    assert err.estimate == 8 * samples * 2 * 3  # (N, m, rows) of the planar arm
    assert str(err) == (
        f"Simulation.deflection: the deflection rows of {samples} samples needs about "
        f"{err.estimate / 2**10:.3g} KiB, more than the memory budget of 1000 B "
        "(memory_budget('1kB')): the rows of a slice of the samples "
        f"(dynamics.segmented.rows(z) per sample); {RAISE}"
    )
    rows = sim.deflection  # within the default budget
    assert rows.shape == (samples, 2, 3)
    assert np.array_equal(rows[-1], sim.dynamics.segmented.rows(sim.z[-1]))
