"""Meshcat views of a flexible arm: its rigid ghost, its exaggerated deflected shape, its vibration.

:mod:`.viewer` (:class:`ArmViewer`, :func:`show`, :func:`show_modes`,
:func:`show_simulation`) draws on the scene of :mod:`.drawing` (:class:`~.drawing.ArmScene`),
whose parts come from :mod:`.scene`; :mod:`.animation` gives the frames of the vibration
animations.
"""

from .viewer import ArmViewer, show, show_modes, show_simulation

__all__ = ["ArmViewer", "show", "show_modes", "show_simulation"]
