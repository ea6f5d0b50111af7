"""Mesh builders: the paper's chutes and obelisk (gmsh), and structured test meshes (numpy)."""

from unsgran.geometry._common import DEFAULT_FLUME_SIZE, DEFAULT_PLANE_SIZE
from unsgran.geometry.chute import PROFILES, ChuteProfile, map_to_chute, profile_for
from unsgran.geometry.obelisk import PAPER_OBELISK, Frustum
from unsgran.geometry.structured import strip, structured_rectangle

# The gmsh builders are imported on first use, so that commands that do not mesh
# (``unsgran run`` on an existing mesh file) do not pay for importing gmsh.
_GMSH_BUILDERS = ("flume", "plane", "rectangle")


def __getattr__(name: str):
    if name in _GMSH_BUILDERS:
        from unsgran.geometry import paper

        return getattr(paper, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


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
