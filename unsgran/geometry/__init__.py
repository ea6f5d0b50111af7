"""Mesh builders: the paper's chutes and obelisk (gmsh), and structured test meshes (numpy)."""

from unsgran.geometry.chute import PROFILES, ChuteProfile, map_to_chute, profile_for
from unsgran.geometry.obelisk import PAPER_OBELISK, Frustum
from unsgran.geometry.paper import DEFAULT_FLUME_SIZE, DEFAULT_PLANE_SIZE, flume, plane, rectangle
from unsgran.geometry.structured import strip, structured_rectangle

__all__ = [
    "DEFAULT_FLUME_SIZE",
    "DEFAULT_PLANE_SIZE",
    "PAPER_OBELISK",
    "PROFILES",
    "ChuteProfile",
    "Frustum",
    "flume",
    "map_to_chute",
    "plane",
    "profile_for",
    "rectangle",
    "strip",
    "structured_rectangle",
]
