"""Deflection models ε = E(F, q) (paper eq 25).

The interface (:mod:`.base`), beam sections and materials (:mod:`.sections`), the linear
beam model (:mod:`.beam`) and its geometrically nonlinear, segmented variant
(:mod:`.nonlinear`).
"""

from .base import CallableDeflection, DeflectionModel
from .beam import (
    BeamModel,
    LinkWeight,
    beam_compliance,
    beam_frame,
    beam_moment_compliance,
    link_weight,
)
from .sections import CircularSection, Material, RectangularSection, Section, TubeSection

__all__ = [
    "BeamModel",
    "CallableDeflection",
    "CircularSection",
    "DeflectionModel",
    "LinkWeight",
    "Material",
    "RectangularSection",
    "Section",
    "TubeSection",
    "beam_compliance",
    "beam_frame",
    "beam_moment_compliance",
    "link_weight",
]
