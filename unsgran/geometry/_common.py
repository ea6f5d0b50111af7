"""Small array helpers shared by the mesh builders (orientation, boundary edges, quality)."""

from __future__ import annotations

import numpy as np

# The paper's grid has 400 × 100 cells; split in two, that is 80,000 triangles. Edge
# lengths of equilateral triangles with the same mean area, calibrated against gmsh's
# Frontal-Delaunay output (see tests/test_geometry.py::test_default_sizes_give_paper_resolution).
DEFAULT_FLUME_SIZE = 0.0036  # [m]
DEFAULT_PLANE_SIZE = 0.0062  # [m]


def signed_areas_xy(nodes: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Signed triangle areas in the (x, y) projection [m²]; positive means CCW from above."""
    a, b, c = (nodes[triangles[:, k], :2] for k in range(3))
    ab, ac = b - a, c - a
    return 0.5 * (ab[:, 0] * ac[:, 1] - ab[:, 1] * ac[:, 0])


def orient_ccw(nodes: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Return ``triangles`` with every clockwise (seen from above) triangle reversed."""
    triangles = triangles.copy()
    clockwise = signed_areas_xy(nodes, triangles) < 0.0
    triangles[clockwise] = triangles[clockwise][:, ::-1]
    return triangles


def orient_boundary_edges(triangles: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """Orient boundary edges like the triangle they bound, so the domain lies on their left.

    Edges that belong to no triangle keep the orientation they came with.
    """
    if len(edges) == 0:
        return edges.copy()
    n = int(max(triangles.max(), edges.max())) + 1
    # Directed edges of CCW triangles run with the domain on their left; encode each
    # directed edge (a, b) as the integer a * n + b so membership is one searchsorted.
    directed = np.sort(np.concatenate([triangles[:, k] * n + triangles[:, (k + 1) % 3] for k in range(3)]))
    keys = edges[:, 0] * n + edges[:, 1]
    pos = np.minimum(np.searchsorted(directed, keys), len(directed) - 1)
    along_a_triangle = directed[pos] == keys
    return np.where(along_a_triangle[:, None], edges, edges[:, ::-1])


def triangle_areas_3d(nodes: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """True (3-D) triangle areas [m²]."""
    return 0.5 * np.linalg.norm(triangle_normals(nodes, triangles, unit=False), axis=1)


def triangle_normals(nodes: np.ndarray, triangles: np.ndarray, unit: bool = True) -> np.ndarray:
    """Triangle normals (b - a) × (c - a); unit length if ``unit``, else twice the area."""
    a, b, c = (nodes[triangles[:, k]] for k in range(3))
    normals = np.cross(b - a, c - a)
    if unit:
        normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    return normals


def min_angles_deg(nodes: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Smallest interior angle of each triangle [degrees], measured in 3-D."""
    corners = [nodes[triangles[:, k]] for k in range(3)]
    angles = []
    for k in range(3):
        u = corners[(k + 1) % 3] - corners[k]
        v = corners[(k + 2) % 3] - corners[k]
        cos = np.einsum("ij,ij->i", u, v) / (np.linalg.norm(u, axis=1) * np.linalg.norm(v, axis=1))
        angles.append(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))
    return np.min(angles, axis=0)
