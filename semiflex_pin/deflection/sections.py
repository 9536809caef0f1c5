"""Beam cross-sections and materials of the flexible links.

Both are checked at construction against their physical (and floating-point) ranges: a
material's moduli within :data:`MODULUS_RANGE`, a section's dimensions within
:data:`DIMENSION_RANGE` and its area, second moments and torsion constant finite normal
floats > 0 (:data:`NORMAL_RANGE`), so that the compliances and the compiled statics built
from them are finite numbers with a physical meaning.
"""

from __future__ import annotations

import abc
import math
import sys
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from ..exceptions import ParameterError
from ..validation import positive, real_number

__all__ = [
    "DIMENSION_RANGE",
    "MODULUS_RANGE",
    "NORMAL_RANGE",
    "SECTION_FORMS",
    "CircularSection",
    "Material",
    "RectangularSection",
    "Section",
    "ShortForm",
    "TubeSection",
]

#: Elastic moduli (E and G) a :class:`Material` takes [Pa]: from soft gels and elastomers
#: (about 1 kPa to 10 MPa) to diamond (about 1.2e12 Pa), with a decade of margin. Outside
#: it the beam formulas give deflections of no physical meaning (E = 1e-300 Pa: 1e307 m).
MODULUS_RANGE = (1e3, 1e13)

#: Dimensions a section takes [m]: from a nanometre (a carbon nanotube) to a kilometre.
#: Outside it the beam formulas lose their meaning long before they lose their digits
#: (a 1e-300 m tube wall would give deflections of 1e292 m).
DIMENSION_RANGE = (1e-9, 1e3)

#: The positive normal floats (float64): a section property outside it has underflowed
#: (a subnormal or zero loses its digits, and 1/I overflows) or overflowed.
NORMAL_RANGE = (sys.float_info.min, sys.float_info.max)


def _dimension(value: object, name: str) -> float:
    """A section dimension within :data:`DIMENSION_RANGE` [m], or a ParameterError naming it."""
    number = positive(value, name, "m")
    lo, hi = DIMENSION_RANGE
    if not lo <= number <= hi:
        raise ParameterError(
            f"{name} must be from {lo:g} to {hi:g} m (a nanometre to a kilometre), got {value!r}"
        )
    return number


def _modulus(value: object, name: str) -> float:
    """An elastic modulus within :data:`MODULUS_RANGE` [Pa], or a ParameterError naming it."""
    number = positive(value, name, "Pa")
    lo, hi = MODULUS_RANGE
    if not lo <= number <= hi:
        raise ParameterError(
            f"{name} must be from {lo:g} to {hi:g} Pa (soft gels to diamond), got {value!r}"
        )
    return number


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
        object.__setattr__(self, "youngs_modulus", _modulus(self.youngs_modulus, "youngs_modulus"))
        density = positive(self.density, "density", "kg/m^3")
        if density < NORMAL_RANGE[0]:
            raise ParameterError(f"density must be a normal float > 0 [kg/m^3], got {density!r}")
        object.__setattr__(self, "density", density)
        nu = self.poissons_ratio
        nu_f = real_number(nu)
        if nu_f is None or not -1.0 < nu_f < 0.5:
            raise ParameterError(f"poissons_ratio must be in (-1, 0.5), got {nu!r}")
        object.__setattr__(self, "poissons_ratio", nu_f)
        if self.shear_modulus is None:
            g = self.youngs_modulus / (2.0 * (1.0 + nu_f))
            lo, hi = MODULUS_RANGE
            if not lo <= g <= hi:  # nu near -1 (auxetic limit) and E near the top of the range
                raise ParameterError(
                    f"shear_modulus E / (2 (1 + nu)) = {g!r} Pa (E = {self.youngs_modulus!r} "
                    f"Pa, nu = {nu_f!r}) must be from {lo:g} to {hi:g} Pa: give it"
                )
        else:
            g = _modulus(self.shear_modulus, "shear_modulus")
        object.__setattr__(self, "shear_modulus", g)

    @classmethod
    def aluminium(cls) -> Material:
        """Aluminium alloy: E = 69 GPa, ρ = 2700 kg/m³, ν = 0.33."""
        return cls(youngs_modulus=69e9, density=2700.0, poissons_ratio=0.33)

    @classmethod
    def steel(cls) -> Material:
        """Structural steel: E = 200 GPa, ρ = 7850 kg/m³, ν = 0.30."""
        return cls(youngs_modulus=200e9, density=7850.0, poissons_ratio=0.30)


@dataclass(frozen=True)
class ShortForm:
    """How a section type is written in the short forms: ``tube:0.05,0.003``.

    Attributes:
        name: The shape's name before the colon (``"tube"``).
        dimensions: The constructor's arguments in the order the numbers come [m].
        letters: Their symbols in the help text (``("D", "T")``); empty: a shape the
            help does not list (the identification's section of properties).
        aliases: Other names of the shape; the first is its long name in messages
            (``"rect"`` is also ``"rectangular"``).
    """

    name: str
    dimensions: tuple[str, ...]
    letters: tuple[str, ...] = ()
    aliases: tuple[str, ...] = ()

    @property
    def long_name(self) -> str:
        """The first alias, or the name: ``"rectangular"`` for ``rect``."""
        return self.aliases[0] if self.aliases else self.name


#: Every section type with a short form, in the order of its declaration: the one registry
#: that ``semiflex_pin.spec`` parses and formats sections from (:class:`Section`).
SECTION_FORMS: dict[type[Section], ShortForm] = {}


class Section(abc.ABC):
    """Cross-section of a straight beam; its axes y (height) and z (width) are the beam frame's.

    Properties: ``area`` A [m²], ``iy`` = ∫z² dA and ``iz`` = ∫y² dA [m⁴] (second moments
    about the y and z axes: ``iz`` governs bending in the x-y plane), ``torsion_constant``
    J [m⁴]; :meth:`shear_factor` gives Timoshenko's κ.

    A subclass declared with ``short_form=ShortForm(...)`` is registered in
    :data:`SECTION_FORMS` (module docstring).
    """

    def __init_subclass__(cls, short_form: ShortForm | None = None, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if short_form is not None:
            SECTION_FORMS[cls] = short_form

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

    def check_properties(self) -> None:
        """Refuse dimensions whose properties leave the positive normal floats.

        The area, both second moments and the torsion constant must each be a finite
        normal float > 0 (:data:`NORMAL_RANGE`): a property that underflows (to a
        subnormal or zero, e.g. ``CircularSection(1e-80)``, whose I is 5e-322 m⁴, or a
        tube wall too thin to change the diameter in floating point) or overflows makes
        the compliances infinite or meaningless. Each section calls it at construction.

        Raises:
            ParameterError: A property out of that range, named with its value.
        """
        lo, hi = NORMAL_RANGE
        getters: tuple[tuple[str, str, Callable[[], float]], ...] = (
            ("area A", "m^2", lambda: self.area),
            ("second moment iy", "m^4", lambda: self.iy),
            ("second moment iz", "m^4", lambda: self.iz),
            ("torsion constant J", "m^4", lambda: self.torsion_constant),
        )
        for what, unit, get in getters:
            try:
                value = float(get())
            except OverflowError:
                value = math.inf
            if not lo <= value <= hi:
                trouble = "overflows" if value > hi else "underflows"
                raise ParameterError(
                    f"{self!r} has {what} = {value!r} {unit}, which {trouble}: a section's "
                    f"area, second moments and torsion constant must be normal floats from "
                    f"{lo:.4g} to {hi:.4g}"
                )


@dataclass(frozen=True)
class TubeSection(
    Section, short_form=ShortForm("tube", ("outer_diameter", "wall_thickness"), ("D", "T"))
):
    """Round tube.

    Attributes:
        outer_diameter: D [m].
        wall_thickness: t [m], 0 < t < D/2.
    """

    outer_diameter: float
    wall_thickness: float

    def __post_init__(self) -> None:
        d = _dimension(self.outer_diameter, "outer_diameter")
        t = _dimension(self.wall_thickness, "wall_thickness")
        if not t < d / 2:
            raise ParameterError(
                f"wall_thickness must be < outer_diameter/2 = {d / 2!r} m, got {t!r}"
            )
        object.__setattr__(self, "outer_diameter", d)
        object.__setattr__(self, "wall_thickness", t)
        self.check_properties()

    @property
    def inner_diameter(self) -> float:
        """Inner diameter d = D − 2t [m]."""
        return self.outer_diameter - 2.0 * self.wall_thickness

    @property
    def area(self) -> float:
        """A = π (D² − d²)/4 = π·t·(D − t) [m²] (the second form: no cancellation)."""
        t = self.wall_thickness
        return math.pi * t * (self.outer_diameter - t)

    @property
    def iy(self) -> float:
        """I = π (D⁴ − d⁴)/64 = A·(D² + d²)/16 [m⁴] (no cancellation for a thin wall)."""
        return self.area * (self.outer_diameter**2 + self.inner_diameter**2) / 16.0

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


@dataclass(frozen=True)
class RectangularSection(
    Section, short_form=ShortForm("rect", ("width", "height"), ("W", "H"), ("rectangular",))
):
    """Solid rectangle, ``height`` along the beam frame's y and ``width`` along z.

    The height lies in the bending plane x-y of the planar model.

    Attributes:
        width: Extent along z [m].
        height: Extent along y [m].
    """

    width: float
    height: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "width", _dimension(self.width, "width"))
        object.__setattr__(self, "height", _dimension(self.height, "height"))
        self.check_properties()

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
class CircularSection(
    Section, short_form=ShortForm("circle", ("diameter",), ("D",), ("circular",))
):
    """Solid circle.

    Attributes:
        diameter: d [m].
    """

    diameter: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "diameter", _dimension(self.diameter, "diameter"))
        self.check_properties()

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
