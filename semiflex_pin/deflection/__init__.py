"""Deflection models ε = E(F, q) (paper eq 25).

The interface (:mod:`.base`); beam sections and materials (:mod:`.sections`), cantilever
compliances (:mod:`.compliance`) and the spread of a link's own weight (:mod:`.weight`);
the linear beam model (:mod:`.beam`: linear beams whose rows go through exact kinematics),
its compiled statics (:mod:`.statics`), the cheap bound on its range
(:mod:`.linear_range`) and the measured range with its warning (:mod:`.validity`); the
geometrically nonlinear, segmented variant (:mod:`.nonlinear`) and its worker processes
(:mod:`.workers`); any model's deflections relative to a reference shape
(:mod:`.relative`).
"""

from .base import CallableDeflection, DeflectionModel
from .beam import BeamModel
from .compliance import beam_compliance, beam_frame, beam_moment_compliance
from .relative import RelativeDeflection
from .sections import (
    CircularSection,
    Material,
    RectangularSection,
    Section,
    ShortForm,
    TubeSection,
)
from .weight import LinkWeight, link_weight

__all__ = [
    "BeamModel",
    "CallableDeflection",
    "CircularSection",
    "DeflectionModel",
    "LinkWeight",
    "Material",
    "RectangularSection",
    "RelativeDeflection",
    "Section",
    "ShortForm",
    "TubeSection",
    "beam_compliance",
    "beam_frame",
    "beam_moment_compliance",
    "link_weight",
]
