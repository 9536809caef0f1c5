"""Vibration of the bent arm: natural frequencies, mode shapes and time simulation.

A layer above :mod:`semiflex_pin.deflection` (beside :mod:`semiflex_pin.ik`): the segmented
links of :class:`~semiflex_pin.deflection.nonlinear.SegmentedBeams` as a dynamic model
(:mod:`.vibration`).
"""

from .vibration import (
    Modes,
    SegmentedDynamics,
    Simulation,
    dynamics_of,
    modes,
    simulate,
)

__all__ = ["Modes", "SegmentedDynamics", "Simulation", "dynamics_of", "modes", "simulate"]
