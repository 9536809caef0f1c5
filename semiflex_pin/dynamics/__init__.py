"""Vibration of the bent arm: natural frequencies, mode shapes and time simulation.

A layer above :mod:`semiflex_pin.deflection` (beside :mod:`semiflex_pin.ik`): the segmented
links of :class:`~semiflex_pin.deflection.nonlinear.SegmentedBeams` as a dynamic model.

* :mod:`.model`: :class:`SegmentedDynamics`, the mass, springs, equilibria and energy;
* :mod:`.consistent`: the links' consistent mass, which the modes use;
* :mod:`.modal`: :func:`modes`, natural frequencies and mode shapes;
* :mod:`.integrator`: the Gauss–Legendre collocation of the simulation;
* :mod:`.simulation`: :func:`simulate`, joints held or following θ(t);
* :mod:`.export`: :func:`dynamics_model`, the same model as a plain Pinocchio model with
  its springs and damping as a generalised force, for simulators and optimal control;
* :mod:`.residual`: :func:`residual_vibration`, the residual vibration after a
  point-to-point move and its reduction by input shaping.
"""

from .export import DynamicsModel, dynamics_model
from .modal import Modes, modes
from .model import SegmentedDynamics, dynamics_of
from .residual import Residual, ResidualStudy, quintic, residual_vibration
from .simulation import Simulation, simulate

__all__ = [
    "DynamicsModel",
    "Modes",
    "Residual",
    "ResidualStudy",
    "SegmentedDynamics",
    "Simulation",
    "dynamics_model",
    "dynamics_of",
    "modes",
    "quintic",
    "residual_vibration",
    "simulate",
]
