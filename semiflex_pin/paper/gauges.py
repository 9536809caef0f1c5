"""Synthetic gauges: what the paper's strain and deflection gauges read on a beam-model arm.

The Euler–Bernoulli cantilever under a tip wrench and its own weight
(:func:`cantilever_readings`), where the gauges sit (:class:`GaugeLayout`), and the raw
readings of a whole sweep with optional Gaussian gauge noise (:func:`simulate_readings`),
in the columns of :data:`~.readings.READING_COLUMNS`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..exceptions import ParameterError
from .readings import NUMERIC_COLUMNS

if TYPE_CHECKING:
    from ..deflection import BeamModel

__all__ = ["GaugeLayout", "cantilever_readings", "simulate_readings"]


def cantilever_readings(
    tip_load: np.ndarray,
    distributed: np.ndarray,
    length: float,
    axial_stiffness: float,
    bending_stiffness: float,
    half_height: float,
    x_strain: Sequence[float],
    x_deflection: Sequence[float],
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """What the gauges of an Euler–Bernoulli cantilever read under a tip wrench and its weight.

    The link is clamped at x = 0 and loaded at its free end x = L by (Fx, Fy, Mz) and along
    its length by a uniform load (qx, qy), all in the link frame. Then the axial force is
    N(x) = Fx + qx·(L − x), the bending moment M(x) = Mz + Fy·(L − x) + qy·(L − x)²/2, the
    surface strains ε = N/EA ∓ M·c/EI (upper surface y = +c, lower y = −c), and the
    deflection curve (Timoshenko & Gere, cantilever tables)
    v(x) = Fy·x²(3L − x)/6EI + Mz·x²/2EI + qy·x²(6L² − 4Lx + x²)/24EI.

    Args:
        tip_load: (Fx [N], Fy [N], Mz [N·m]) at the free end, shape (..., 3).
        distributed: (qx, qy) [N/m], shape (..., 2).
        length: L [m].
        axial_stiffness: EA [N].
        bending_stiffness: EI [N·m²].
        half_height: c, distance from the neutral axis to the surface gauges [m].
        x_strain: Stations of the strain gauges [m].
        x_deflection: Stations where the deflection is read [m].

    Returns:
        Upper-surface strains, shape (..., len(x_strain)); lower-surface strains, same
        shape [-]; deflections v(x), shape (..., len(x_deflection)) [m].
    """
    tip_load = np.asarray(tip_load, dtype=float)
    distributed = np.asarray(distributed, dtype=float)
    fx, fy, mz = (tip_load[..., i, None] for i in range(3))
    qx, qy = (distributed[..., i, None] for i in range(2))
    L = length
    xs = np.asarray(x_strain, dtype=float)
    axial = (fx + qx * (L - xs)) / axial_stiffness
    moment = mz + fy * (L - xs) + qy * (L - xs) ** 2 / 2.0
    bending = moment * half_height / bending_stiffness
    x = np.asarray(x_deflection, dtype=float)
    v = (
        fy * x**2 * (3 * L - x) / 6.0
        + mz * x**2 / 2.0
        + qy * x**2 * (6 * L**2 - 4 * L * x + x**2) / 24.0
    ) / bending_stiffness
    return axial - bending, axial + bending, v


@dataclass(frozen=True)
class GaugeLayout:
    """Where the gauges sit on each link, as fractions of its length from the joint.

    Strain gauges 1 and 2 (one on the upper, one on the lower surface at each station) are
    symmetric about mid-span, so that their mean axial strain is the mean over the link of an
    axial force that varies linearly (the link's own weight) and eq (60) is exact; gauge 3,
    the first deflection station of eq (59), is near the tip.

    Attributes:
        gauge1: Station of strain gauges 1, x/L.
        gauge2: Station of strain gauges 2, x/L.
        gauge3: Station of deflection gauge 3, x/L (the second one is the tip, x/L = 1).
    """

    gauge1: float = 0.25
    gauge2: float = 0.75
    gauge3: float = 0.8

    def __post_init__(self) -> None:
        for what in ("gauge1", "gauge2", "gauge3"):
            v = getattr(self, what)
            if not 0.0 < v < 1.0:
                raise ParameterError(
                    f"{what} must be a fraction of the length in (0, 1), got {v!r}"
                )


def _half_height(section: object) -> float:
    for attr, scale in (("height", 0.5), ("diameter", 0.5), ("outer_diameter", 0.5)):
        if hasattr(section, attr):
            return float(getattr(section, attr)) * scale
    raise ParameterError(f"cannot place surface strain gauges on section {section!r}")


def _check_gauge_model(
    beam: BeamModel,
    strain_noise: float,
    displacement_noise: float,
    rng: np.random.Generator | None,
) -> None:
    """Refuse what :func:`simulate_readings` cannot simulate (its Raises)."""
    arm = beam.arm
    assert arm is not None  # a BeamModel knows its arm
    if arm.dofs != "planar" or beam.timoshenko:
        raise ParameterError(
            "simulate_readings needs a planar Euler-Bernoulli beam model "
            f"(dofs={arm.dofs!r}, timoshenko={beam.timoshenko})"
        )
    if beam.nonlinear:  # its readings would be the linear model's
        raise ParameterError("simulate_readings needs a linear beam model, got nonlinear=True")
    if not np.allclose(beam.beam_rotations, np.eye(3), atol=1e-12):
        raise ParameterError("simulate_readings needs links along their frames' x axis")
    for what, level in (("strain_noise", strain_noise), ("displacement_noise", displacement_noise)):
        if not level >= 0:
            raise ParameterError(f"{what} must be >= 0, got {level!r}")
    if (strain_noise > 0 or displacement_noise > 0) and rng is None:
        raise ParameterError("noise needs a random generator: pass rng=np.random.default_rng(seed)")


def _link_readings(
    beam: BeamModel, layout: GaugeLayout, i: int, wrench: np.ndarray, g_local: np.ndarray
) -> dict[str, float]:
    """Link i's stations and noiseless readings (the columns of a row but the load).

    Args:
        beam: The beam model.
        layout: Gauge stations.
        i: The link.
        wrench: The wrench (F, M) across its O_i^I (6,) [N, N·m].
        g_local: Gravity in its ideal frame (3,) [m/s²].
    """
    link = beam.arm.flexible_links[i]
    L = float(beam.arm.link_lengths[i])
    section, material = beam.sections[link], beam.materials[link]
    E = material.youngs_modulus
    g = beam.arm.model.gravity.linear
    weight = beam.link_masses[i] / L * g_local if beam.include_self_weight else 0.0 * g
    xs = (layout.gauge1 * L, layout.gauge2 * L)
    x3 = layout.gauge3 * L
    upper, lower, v = cantilever_readings(
        wrench[[0, 1, 5]],
        weight[:2],
        L,
        E * section.area,
        E * section.iz,
        _half_height(section),
        xs,
        (x3, L),
    )
    return {
        "length_m": L,
        "x_gauge1_m": xs[0],
        "x_gauge2_m": xs[1],
        "x_gauge3_m": x3,
        "strain_upper_1": upper[0],
        "strain_lower_1": lower[0],
        "strain_upper_2": upper[1],
        "strain_lower_2": lower[1],
        "defl_gauge3_m": v[0],
        "defl_tip_m": v[1],
    }


def _add_noise(
    out: dict[str, np.ndarray],
    count: int,
    strain_noise: float,
    displacement_noise: float,
    rng: np.random.Generator | None,
) -> None:
    """Add N(0, σ²) to each strain and each deflection reading of ``out`` (in place)."""
    if strain_noise > 0:
        assert rng is not None
        for c in ("strain_upper_1", "strain_lower_1", "strain_upper_2", "strain_lower_2"):
            out[c] = out[c] + rng.normal(0.0, strain_noise, count)
    if displacement_noise > 0:
        assert rng is not None
        for c in ("defl_gauge3_m", "defl_tip_m"):
            out[c] = out[c] + rng.normal(0.0, displacement_noise, count)


def simulate_readings(
    beam: BeamModel,
    theta_deg: np.ndarray,
    payloads: np.ndarray,
    layout: GaugeLayout = GaugeLayout(),
    strain_noise: float = 0.0,
    displacement_noise: float = 0.0,
    rng: np.random.Generator | None = None,
) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    """The raw gauge readings a beam-model arm would give, optionally with Gaussian noise.

    Per configuration and link, the loads of the :class:`~semiflex_pin.deflection.BeamModel`
    (the tip wrench of :meth:`~semiflex_pin.deflection.BeamModel.wrenches` and the link's own
    weight as a uniform load) go through :func:`cantilever_readings`: surface strains at
    stations 1 and 2 from the axial force and the bending moment there, deflections at
    station 3 and at the tip from the Euler–Bernoulli deflection curve. Noise is added per
    reading: N(0, strain_noise²) to each strain, N(0, displacement_noise²) to each deflection.

    Args:
        beam: A planar Euler–Bernoulli beam model (no Timoshenko term) whose links lie along
            their frames' x axis, as on the reference arm.
        theta_deg: Joint angles, shape (N, n) [deg].
        payloads: Payload per configuration, shape (N,) [kg].
        layout: Gauge stations.
        strain_noise: Standard deviation of each strain reading [-].
        displacement_noise: Standard deviation of each deflection reading [m].
        rng: Random generator for the noise (needed when a noise level is > 0).

    Returns:
        ``(theta_deg, link, columns)`` for :func:`write_readings`: one row per configuration
        and link (configuration-major), the link names, and the numeric columns of
        :data:`READING_COLUMNS`.

    Raises:
        ParameterError: A Timoshenko, spatial or nonlinear beam model, a link not along its
            frame's x,
            a negative noise level, or noise without a random generator.
    """
    from ..core import placements

    _check_gauge_model(beam, strain_noise, displacement_noise, rng)
    arm = beam.arm
    theta_deg = np.asarray(theta_deg, dtype=float)
    payloads = np.asarray(payloads, dtype=float)
    g = arm.model.gravity.linear
    ideal = [arm.frame_id(info.ideal_frame) for info in arm.extended.flexible]
    rows_theta, rows_link = [], []
    cols: dict[str, list[float]] = {c: [] for c in NUMERIC_COLUMNS}
    for theta_d, payload in zip(theta_deg, payloads):
        theta = np.radians(theta_d)
        wrench = beam.wrenches(theta, float(payload))
        data = placements(arm.model, arm.configuration(theta), arm.thread_data())
        for i, link in enumerate(arm.flexible_links):
            g_local = data.oMf[ideal[i]].rotation.T @ g
            rows_theta.append(theta_d)
            rows_link.append(link)
            values = {"load_kg": payload, **_link_readings(beam, layout, i, wrench[i], g_local)}
            for c, value in values.items():
                cols[c].append(float(value))
    out = {c: np.array(v) for c, v in cols.items()}
    count = len(rows_link)
    _add_noise(out, count, strain_noise, displacement_noise, rng)
    return np.array(rows_theta).reshape(count, -1), np.array(rows_link), out
