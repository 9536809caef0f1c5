"""Shared arms and references of the dynamics tests (test_model, test_modal, test_simulation).

The references are computed here, independently of the implementation: the frequency
equation of the cantilever with a tip mass (scipy's brentq) and the one-link test arms.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
from helpers import one_link_urdf
from scipy.optimize import brentq

import semiflex_pin as sf
from semiflex_pin.dynamics import (
    SegmentedDynamics,
)

G = 9.81
L = 1.0
STRIP = sf.RectangularSection(width=0.02, height=1e-3)
MATERIAL = sf.Material(youngs_modulus=70e9, density=2700.0, poissons_ratio=0.3)
EI = MATERIAL.youngs_modulus * STRIP.iz
BEAM_MASS = MATERIAL.density * STRIP.area * L
MUS = [0.0, 0.5, 1.0, 5.0]
THETA_REF = np.radians([20.0, 30.0])


# ---------------------------------------------------------------------- references
def frequency_parameters(mu: float, count: int = 3) -> list[float]:
    """The first roots λ of 1 + cos λ cosh λ + μλ(cos λ sinh λ − sin λ cosh λ) = 0.

    The cantilever with a tip point mass μ·(beam mass): f = λ²/(2π)·√(EI/(m L³)).
    """

    def equation(lam: float) -> float:
        c, ch, s, sh = math.cos(lam), math.cosh(lam), math.sin(lam), math.sinh(lam)
        return (1 + c * ch + mu * lam * (c * sh - s * ch)) / ch  # scaled: cosh grows fast

    grid = np.linspace(0.1, 4 * count + 4, 4000)
    values = [equation(x) for x in grid]
    roots = [
        brentq(equation, a, b, xtol=1e-14)
        for a, b, fa, fb in zip(grid[:-1], grid[1:], values[:-1], values[1:])
        if fa * fb < 0
    ]
    return roots[:count]


def cantilever_frequencies(mu: float, ei: float = EI, count: int = 3) -> np.ndarray:
    lams = np.array(frequency_parameters(mu, count))
    return lams**2 / (2 * math.pi) * math.sqrt(ei / (BEAM_MASS * L**3))


# ---------------------------------------------------------------------- test arms
def link_urdf(
    mass: float,
    inertia: tuple[float, float, float],
    com: tuple[float, float, float] = (L / 2, 0.0, 0.0),
    inertial: bool = True,
) -> str:
    """The one-link bar of length L (the rig's upright base), see helpers.one_link_urdf."""
    return one_link_urdf(L, mass, com, inertia, inertial=inertial)


def box_inertia(mass: float, section: sf.RectangularSection) -> tuple[float, float, float]:
    """URDF inertia of a bar along x: height along y, width along z."""
    h, w = section.height, section.width
    return (mass / 12 * (h * h + w * w), mass / 12 * (L * L + w * w), mass / 12 * (L * L + h * h))


def cantilever(
    section=STRIP,
    dofs: str = "planar",
    gravity: bool = False,
    inertia=None,
    material: sf.Material = MATERIAL,
    **beam_options,
):
    """The one-link bar as a cantilever with its beam model; gravity off unless asked."""
    mass = material.density * section.area * L
    if inertia is None:
        if isinstance(section, sf.RectangularSection):
            inertia = box_inertia(mass, section)
        else:  # a round bar
            r2 = (section.diameter / 2) ** 2
            inertia = (mass * r2 / 2, mass * (3 * r2 + L * L) / 12, mass * (3 * r2 + L * L) / 12)
    arm = sf.FlexibleArm.from_urdf(link_urdf(mass, inertia), dofs=dofs)
    if not gravity:
        arm.model.gravity = pin.Motion.Zero()
    beam = sf.BeamModel(arm, section, material, **beam_options)
    arm.set_deflection_model(beam)
    return arm, beam


def bending(result, count: int) -> np.ndarray:
    """Frequencies of the first ``count`` modes that bend in the plane (δy, dφ) of O0."""
    names = result.coordinates
    lateral = np.array([n.endswith(("_dy", "_dphi")) for n in names])
    keep = [
        c
        for c in range(len(result.frequencies))
        if np.abs(result.vectors[lateral, c]).max() > 0.5 * np.abs(result.vectors[:, c]).max()
    ]
    return result.frequencies[keep][:count]


def strain_shares(dyn: SegmentedDynamics, result) -> dict[str, np.ndarray]:
    """Per mode, the share of its strain energy in each kind of virtual joint."""
    K = dyn.springs(result.equilibrium.z.ravel())[1]
    kinds = sorted({n.rsplit("_", 1)[1] for n in dyn.coordinates})
    out = {}
    for kind in kinds:
        mask = np.array([n.endswith("_" + kind) for n in dyn.coordinates])
        part = np.where(mask[:, None], result.vectors, 0.0)
        out[kind] = np.einsum("ic,ij,jc->c", part, K, result.vectors) / np.einsum(
            "ic,ij,jc->c", result.vectors, K, result.vectors
        )
    return out
