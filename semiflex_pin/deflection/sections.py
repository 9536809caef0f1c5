"""Beam cross-sections and materials of the flexible links."""

from __future__ import annotations

import abc
import math
from dataclasses import dataclass

from ..exceptions import ParameterError
from ..validation import positive

__all__ = ["CircularSection", "Material", "RectangularSection", "Section", "TubeSection"]


@dataclass(frozen=True)
class Material:
    """An isotropic linear-elastic material.

    Attributes:
        youngs_modulus: E [Pa].
        density: ρ [kg/m³] (the beam model takes masses from the URDF; ρ is kept for the
            rig's inertias and for checks).
        poissons_ratio: ν [-], in (−1, 0.5).
        shear_modulus: G [Pa]; None gives G = E / (2 (1 + ν)).
    """

    youngs_modulus: float
    density: float
    poissons_ratio: float = 0.33
    shear_modulus: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "youngs_modulus", positive(self.youngs_modulus, "youngs_modulus", "Pa")
        )
        object.__setattr__(self, "density", positive(self.density, "density", "kg/m^3"))
        nu = self.poissons_ratio
        try:
            nu_f = float(nu)
        except (TypeError, ValueError):
            nu_f = math.nan
        if not -1.0 < nu_f < 0.5:
            raise ParameterError(f"poissons_ratio must be in (-1, 0.5), got {nu!r}")
        object.__setattr__(self, "poissons_ratio", nu_f)
        if self.shear_modulus is None:
            g = self.youngs_modulus / (2.0 * (1.0 + nu_f))
        else:
            g = positive(self.shear_modulus, "shear_modulus", "Pa")
        object.__setattr__(self, "shear_modulus", g)

    @classmethod
    def aluminium(cls) -> Material:
        """Aluminium alloy: E = 69 GPa, ρ = 2700 kg/m³, ν = 0.33."""
        return cls(youngs_modulus=69e9, density=2700.0, poissons_ratio=0.33)

    @classmethod
    def steel(cls) -> Material:
        """Structural steel: E = 200 GPa, ρ = 7850 kg/m³, ν = 0.30."""
        return cls(youngs_modulus=200e9, density=7850.0, poissons_ratio=0.30)


class Section(abc.ABC):
    """Cross-section of a straight beam; its axes y (height) and z (width) are the beam frame's.

    Properties: ``area`` A [m²], ``iy`` = ∫z² dA and ``iz`` = ∫y² dA [m⁴] (second moments
    about the y and z axes: ``iz`` governs bending in the x-y plane), ``torsion_constant``
    J [m⁴]; :meth:`shear_factor` gives Timoshenko's κ.
    """

    @property
    @abc.abstractmethod
    def area(self) -> float:
        """A [m²]."""

    @property
    @abc.abstractmethod
    def iy(self) -> float:
        """Second moment about the beam frame's y axis, ∫z² dA [m⁴] (bending in x-z)."""

    @property
    @abc.abstractmethod
    def iz(self) -> float:
        """Second moment about the beam frame's z axis, ∫y² dA [m⁴] (bending in x-y)."""

    @property
    @abc.abstractmethod
    def torsion_constant(self) -> float:
        """Saint-Venant torsion constant J [m⁴] (torsional stiffness G·J/L)."""

    @abc.abstractmethod
    def shear_factor(self, poissons_ratio: float = 0.0) -> float:
        """Timoshenko shear coefficient κ (Cowper 1966), for Poisson's ratio ν."""


@dataclass(frozen=True)
class RectangularSection(Section):
    """Solid rectangle, ``height`` along the beam frame's y and ``width`` along z.

    The height lies in the bending plane x-y of the planar model.

    Attributes:
        width: Extent along z [m].
        height: Extent along y [m].
    """

    width: float
    height: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "width", positive(self.width, "width", "m"))
        object.__setattr__(self, "height", positive(self.height, "height", "m"))

    @property
    def area(self) -> float:
        """A = w·h [m²]."""
        return self.width * self.height

    @property
    def iy(self) -> float:
        """Iy = h·w³/12 [m⁴]."""
        return self.height * self.width**3 / 12.0

    @property
    def iz(self) -> float:
        """Iz = w·h³/12 [m⁴]."""
        return self.width * self.height**3 / 12.0

    @property
    def torsion_constant(self) -> float:
        """J = a·b³·[1/3 − 0.21 (b/a)(1 − b⁴/(12 a⁴))], a ≥ b the sides [m⁴].

        Roark's Formulas for Stress and Strain (Young & Budynas, 7th ed., table 10.7,
        case 4, written with full side lengths); within about 0.2 % of the exact series.
        """
        a, b = max(self.width, self.height), min(self.width, self.height)
        return a * b**3 * (1.0 / 3.0 - 0.21 * (b / a) * (1.0 - b**4 / (12.0 * a**4)))

    def shear_factor(self, poissons_ratio: float = 0.0) -> float:
        """κ = 10 (1 + ν) / (12 + 11 ν) (Cowper 1966); ν = 0 gives the classic 5/6."""
        nu = poissons_ratio
        return 10.0 * (1.0 + nu) / (12.0 + 11.0 * nu)


@dataclass(frozen=True)
class CircularSection(Section):
    """Solid circle.

    Attributes:
        diameter: d [m].
    """

    diameter: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "diameter", positive(self.diameter, "diameter", "m"))

    @property
    def area(self) -> float:
        """A = π d²/4 [m²]."""
        return math.pi * self.diameter**2 / 4.0

    @property
    def iy(self) -> float:
        """I = π d⁴/64 [m⁴]."""
        return math.pi * self.diameter**4 / 64.0

    @property
    def iz(self) -> float:
        """I = π d⁴/64 [m⁴]."""
        return self.iy

    @property
    def torsion_constant(self) -> float:
        """J = π d⁴/32, the polar moment (exact for a circle) [m⁴]."""
        return math.pi * self.diameter**4 / 32.0

    def shear_factor(self, poissons_ratio: float = 0.0) -> float:
        """κ = 6 (1 + ν) / (7 + 6 ν) (Cowper 1966); ν = 0 gives 6/7, ν = 0.3 gives 0.886."""
        nu = poissons_ratio
        return 6.0 * (1.0 + nu) / (7.0 + 6.0 * nu)


@dataclass(frozen=True)
class TubeSection(Section):
    """Round tube.

    Attributes:
        outer_diameter: D [m].
        wall_thickness: t [m], 0 < t < D/2.
    """

    outer_diameter: float
    wall_thickness: float

    def __post_init__(self) -> None:
        d = positive(self.outer_diameter, "outer_diameter", "m")
        t = positive(self.wall_thickness, "wall_thickness", "m")
        if not t < d / 2:
            raise ParameterError(
                f"wall_thickness must be < outer_diameter/2 = {d / 2!r} m, got {t!r}"
            )
        object.__setattr__(self, "outer_diameter", d)
        object.__setattr__(self, "wall_thickness", t)

    @property
    def inner_diameter(self) -> float:
        """Inner diameter d = D − 2t [m]."""
        return self.outer_diameter - 2.0 * self.wall_thickness

    @property
    def area(self) -> float:
        """A = π (D² − d²)/4 [m²]."""
        return math.pi * (self.outer_diameter**2 - self.inner_diameter**2) / 4.0

    @property
    def iy(self) -> float:
        """I = π (D⁴ − d⁴)/64 [m⁴]."""
        return math.pi * (self.outer_diameter**4 - self.inner_diameter**4) / 64.0

    @property
    def iz(self) -> float:
        """I = π (D⁴ − d⁴)/64 [m⁴]."""
        return self.iy

    @property
    def torsion_constant(self) -> float:
        """J = π (D⁴ − d⁴)/32 (exact for a round tube) [m⁴]."""
        return 2.0 * self.iy

    def shear_factor(self, poissons_ratio: float = 0.0) -> float:
        """Hollow circle, m = d/D (Cowper 1966, table 1).

        κ = 6 (1 + ν)(1 + m²)² / ((7 + 6ν)(1 + m²)² + (20 + 12ν) m²): 6/7 for a solid
        bar, about 0.5 for a thin wall at ν = 0.
        """
        nu = poissons_ratio
        m2 = (self.inner_diameter / self.outer_diameter) ** 2
        return 6.0 * (1 + nu) * (1 + m2) ** 2 / ((7 + 6 * nu) * (1 + m2) ** 2 + (20 + 12 * nu) * m2)
