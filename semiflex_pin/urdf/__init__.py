"""URDF editing: virtual deflection joints inserted per link, and URDFs from DH tables."""

from .extend import (
    ACTUATED_TYPES,
    BLOCKS,
    ROW_ORDER,
    ExtendedURDF,
    FlexibleLinkInfo,
    extend_urdf,
    load_urdf,
    parse_urdf,
    urdf_from_dh,
)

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
