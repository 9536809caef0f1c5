"""Vibration of the bent arm: natural frequencies, mode shapes and time simulation.

A layer above :mod:`semiflex_pin.deflection` (beside :mod:`semiflex_pin.ik`): the segmented
links of :class:`~semiflex_pin.deflection.nonlinear.SegmentedBeams` as a dynamic model.

* :mod:`.model`: :class:`SegmentedDynamics`, the mass, springs, equilibria and energy;
* :mod:`.modal`: :func:`modes`, natural frequencies and mode shapes;
* :mod:`.integrator`: the Gauss–Legendre collocation of the simulation;
* :mod:`.simulation`: :func:`simulate`, joints held or following θ(t);
* :mod:`.residual`: :func:`residual_vibration`, the residual vibration after a
  point-to-point move and its reduction by input shaping.
"""

from .modal import Modes, modes
from .model import SegmentedDynamics, dynamics_of
from .residual import Residual, ResidualStudy, quintic, residual_vibration
from .simulation import Simulation, simulate

__all__ = [
    "Modes",
    "Residual",
    "ResidualStudy",
    "SegmentedDynamics",
    "Simulation",
    "dynamics_of",
    "modes",
    "quintic",
    "residual_vibration",
    "simulate",
]
