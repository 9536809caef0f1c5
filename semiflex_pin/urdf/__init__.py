"""URDF editing: virtual deflection joints inserted per link, and URDFs from DH tables.

:mod:`.load` reads and checks a URDF, :mod:`.extend` inserts the deflection blocks,
:mod:`.write` prepares a written URDF for other tools (stand-in inertials, mesh paths),
:mod:`.dh` writes a URDF from a Denavit–Hartenberg table, :mod:`.from_model` one from a
Pinocchio model and :mod:`.serial` a generated chain of many links.
"""

from .dh import urdf_from_dh
from .extend import BLOCKS, ROW_ORDER, ExtendedURDF, FlexibleLinkInfo, extend_urdf
from .from_model import urdf_from_model
from .load import ACTUATED_TYPES, load_urdf, parse_urdf
from .serial import serial_chain_urdf
from .write import MESH_MODES, SIMULATOR_MASS, default_package_dirs

__all__ = [
    "ACTUATED_TYPES",
    "BLOCKS",
    "MESH_MODES",
    "ROW_ORDER",
    "SIMULATOR_MASS",
    "ExtendedURDF",
    "FlexibleLinkInfo",
    "default_package_dirs",
    "extend_urdf",
    "load_urdf",
    "parse_urdf",
    "serial_chain_urdf",
    "urdf_from_dh",
    "urdf_from_model",
]
