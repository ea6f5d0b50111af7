"""Mesh topology, geometry and validation (no file I/O here)."""

from unsgran.mesh.mesh import UNTAGGED_GROUP, Mesh, build_mesh
from unsgran.mesh.raw import RawMesh

__all__ = ["Mesh", "RawMesh", "UNTAGGED_GROUP", "build_mesh"]
