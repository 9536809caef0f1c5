"""Deflection models ε = E(F, q) (paper eq 25).

The interface, beam sections and materials, the linear beam model and its geometrically
nonlinear (segmented) variant.
"""

from .beam import (
    BeamModel,
    CallableDeflection,
    CircularSection,
    DeflectionModel,
    Material,
    RectangularSection,
    Section,
    TubeSection,
    beam_compliance,
    beam_frame,
    check_payload,
    check_payloads,
    positive,
)

__all__ = [
    "BeamModel",
    "CallableDeflection",
    "CircularSection",
    "DeflectionModel",
    "Material",
    "RectangularSection",
    "Section",
    "TubeSection",
    "beam_compliance",
    "beam_frame",
    "check_payload",
    "check_payloads",
    "positive",
]
