"""Meshcat views of a flexible arm: its rigid ghost and its exaggerated deflected shape."""

from .viewer import ArmViewer, show

__all__ = ["ArmViewer", "show"]
