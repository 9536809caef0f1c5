"""URDF editing: virtual deflection joints inserted per link, and URDFs from DH tables.

:mod:`.load` reads and checks a URDF, :mod:`.extend` inserts the deflection blocks,
:mod:`.dh` writes a URDF from a Denavit–Hartenberg table.
"""

from .dh import urdf_from_dh
from .extend import BLOCKS, ROW_ORDER, ExtendedURDF, FlexibleLinkInfo, extend_urdf
from .load import ACTUATED_TYPES, load_urdf, parse_urdf

__all__ = [
    "ACTUATED_TYPES",
    "BLOCKS",
    "ROW_ORDER",
    "ExtendedURDF",
    "FlexibleLinkInfo",
    "extend_urdf",
    "load_urdf",
    "parse_urdf",
    "urdf_from_dh",
]
