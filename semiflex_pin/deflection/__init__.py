"""Deflection models ε = E(F, q) (paper eq 25).

The interface and the protocol of the beam models (:mod:`.base`); beam sections and
materials (:mod:`.sections`), cantilever compliances (:mod:`.compliance`) and the spread of
a link's own weight (:mod:`.weight`); the arm's beams that both beam models share
(:mod:`.beams`); the linear beam model (:mod:`.beam`: linear beams whose rows go through
exact kinematics), its compiled statics (:mod:`.statics`), the cheap bound on its range
(:mod:`.linear_range`) and the measured range with its warning (:mod:`.validity`); the
geometrically nonlinear beam model (:mod:`.nonlinear_model`), its segmented solver
(:mod:`.nonlinear`) and its worker processes (:mod:`.workers`); any model's deflections
relative to a reference shape (:mod:`.relative`).
"""

from .base import BeamLinks, CallableDeflection, DeflectionModel
from .beam import BeamModel
from .beams import ArmBeams
from .compliance import beam_compliance, beam_frame, beam_moment_compliance
from .nonlinear_model import NonlinearBeamModel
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
    "ArmBeams",
    "BeamLinks",
    "BeamModel",
    "CallableDeflection",
    "CircularSection",
    "DeflectionModel",
    "LinkWeight",
    "Material",
    "NonlinearBeamModel",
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
