"""The plain-array mesh container that builders produce and readers return."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class RawMesh:
    """A triangulated surface as it comes from a file or a builder, not yet validated.

    Attributes
    ----------
    nodes : (n_node, 3) float64, node coordinates x, y, z [m].
    triangles : (n_cell, 3) int64, node indices, counter-clockwise seen from above
        (from the side the surface normal points to).
    boundary_edges : (n_bedge, 2) int64, node pairs of the tagged boundary segments.
    boundary_tags : (n_bedge,) int64, index into ``boundary_names`` for each segment.
    boundary_names : names of the boundary groups (gmsh physical curve names).
    node_data : extra per-node fields, e.g. ``bed_offset`` [m] (bed raised along the
        surface normal, used for obstacles given as bumps).
    source : where the mesh came from (a file path, or a builder's description), used
        in error messages.
    """

    nodes: np.ndarray
    triangles: np.ndarray
    boundary_edges: np.ndarray
    boundary_tags: np.ndarray
    boundary_names: tuple[str, ...]
    node_data: dict[str, np.ndarray] = field(default_factory=dict)
    source: str = "<memory>"
