"""Geometry of a triangulated surface in 3-D: cell frames, areas, edge normals, curvature.

Conventions (docs/physics.md, "Geometry: one frame per triangle"): each cell is flat
with unit normal ``n`` pointing away from the ground and an orthonormal tangent frame
``(t1, t2)`` with ``t1 x t2 = n``; ``t1`` is the projection of the global x axis (or y
where x is normal to the cell).
Flow thickness is measured along ``n``; velocity is stored by its ``(t1, t2)``
components. At an edge, ``nu`` is the unit in-plane normal of each side pointing from
the left cell to the right cell, given by its ``(t1, t2)`` components in that cell's
own frame, so the shared edge tangent is ``n x nu`` on both sides.
"""

from __future__ import annotations

import numpy as np

from unsgran.errors import MeshError


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def cell_frames(nodes: np.ndarray, triangles: np.ndarray, source: str = "<memory>"):
    """Area [m^2], centroid, unit normal and tangent frame of each triangle.

    Returns ``area (n,), centroid (n,3), normal (n,3), t1 (n,3), t2 (n,3)``; raises
    :class:`MeshError` on degenerate triangles.
    """
    p0, p1, p2 = (nodes[triangles[:, k]] for k in range(3))
    cross = np.cross(p1 - p0, p2 - p0)
    twice_area = np.linalg.norm(cross, axis=1)
    scale = float(twice_area.max())
    if (bad := np.flatnonzero(twice_area <= 1e-12 * scale)).size:
        raise MeshError(
            f"{source}: {bad.size} degenerate (zero-area) triangles, cells {bad[:10].tolist()}; "
            "remove slivers in the mesher"
        )
    normal = cross / twice_area[:, None]
    ex = np.array([1.0, 0.0, 0.0])
    ey = np.array([0.0, 1.0, 0.0])
    t1 = ex - normal[:, :1] * normal  # projection of x on the cell plane
    weak = np.linalg.norm(t1, axis=1) < 1e-6
    t1[weak] = ey - normal[weak, 1:2] * normal[weak]
    t1 = _unit(t1)
    t2 = np.cross(normal, t1)
    return 0.5 * twice_area, _centroids(p0, p1, p2), normal, t1, t2


def cell_centroids(nodes: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """(n, 3) centroid of each triangle [m], bit for bit that of :func:`cell_frames`."""
    return _centroids(*(nodes[triangles[:, k]] for k in range(3)))


def _centroids(p0: np.ndarray, p1: np.ndarray, p2: np.ndarray) -> np.ndarray:
    return (p0 + p1 + p2) / 3.0


def frame_components(vectors: np.ndarray, t1: np.ndarray, t2: np.ndarray) -> np.ndarray:
    """(n, 2) components of 3-D vectors in the cells' tangent frames."""
    return np.stack([np.einsum("ij,ij->i", vectors, t1), np.einsum("ij,ij->i", vectors, t2)], axis=1)


def edge_geometry(nodes, edge_nodes, edge_cells, centroid, normal, t1, t2):
    """Length [m], midpoint, side normals and normal centroid distances of every edge.

    Returns ``length (n_e,), midpoint (n_e,3), nu_left (n_e,2), nu_right (n_e,2),
    dist_left (n_e,), dist_right (n_e,)`` where ``nu_*`` are frame components of the
    in-plane normal pointing left -> right and ``dist_*`` the distance [m] from each
    centroid to the edge measured along that normal (mirrored across boundary edges).
    """
    a = nodes[edge_nodes[:, 0]]
    b = nodes[edge_nodes[:, 1]]
    chord = b - a
    length = np.linalg.norm(chord, axis=1)
    midpoint = 0.5 * (a + b)
    left = edge_cells[:, 0]
    right = edge_cells[:, 1]
    interior = right >= 0
    nu_l3 = _unit(np.cross(chord, normal[left]))
    nu_left = frame_components(nu_l3, t1[left], t2[left])
    dist_left = np.einsum("ij,ij->i", midpoint - centroid[left], nu_l3)

    nu_right = np.zeros_like(nu_left)
    dist_right = dist_left.copy()
    r = right[interior]
    nu_r3 = _unit(np.cross(chord[interior], normal[r]))
    nu_right[interior] = frame_components(nu_r3, t1[r], t2[r])
    dist_right[interior] = np.einsum("ij,ij->i", centroid[r] - midpoint[interior], nu_r3)
    return length, midpoint, nu_left, nu_right, dist_left, dist_right


def cell_perimeters(edge_length: np.ndarray, cell_edges: np.ndarray) -> np.ndarray:
    """(n_cell,) perimeter [m] of each cell: the lengths [m] of its edges ``cell_edges`` summed."""
    perimeter = np.zeros(len(cell_edges))
    for k in range(3):
        perimeter += edge_length[cell_edges[:, k]]
    return perimeter


def inradii(area: np.ndarray, perimeter: np.ndarray) -> np.ndarray:
    """Inradius [m] of triangles of ``area`` [m^2] and ``perimeter`` [m]: 2 A / P."""
    return 2.0 * area / perimeter


def node_normals(n_node: int, triangles: np.ndarray, normal: np.ndarray, area: np.ndarray):
    """Area-weighted average of the normals of the cells around each node."""
    acc = np.zeros((n_node, 3))
    for k in range(3):
        np.add.at(acc, triangles[:, k], normal * area[:, None])
    return _unit(acc)


def p1_gradients(nodes, triangles, centroid, t1, t2, area, values):
    """Gradient in each cell's frame of the piecewise-linear interpolant of node ``values``.

    ``values`` is (n_node,) or (n_node, k); returns (n_cell, 2) or (n_cell, k, 2).
    """
    local = [frame_components(nodes[triangles[:, k]] - centroid, t1, t2) for k in range(3)]
    vals = values[triangles]  # (n_cell, 3[, k])
    grad = 0.0
    for i in range(3):
        d = local[(i + 1) % 3] - local[(i + 2) % 3]
        gphi = np.stack([d[:, 1], -d[:, 0]], axis=1) / (2.0 * area[:, None])  # grad of hat fn i
        if vals.ndim == 2:
            grad = grad + vals[:, i, None] * gphi
        else:
            grad = grad + vals[:, i, :, None] * gphi[:, None, :]
    return grad


def curvature_tensor(nodes, triangles, centroid, normal, t1, t2, area):
    """Curvature tensor K = -sym(grad n) of each cell, as (K11, K12, K22) in its frame [1/m].

    ``u.K.u`` is the centripetal acceleration per unit speed squared that the bed imposes on
    a layer moving with velocity ``u``: positive on a concave bed (a slope running into a
    flat), where it raises the basal normal stress (docs/physics.md, "Curvature sign").
    """
    nn = node_normals(len(nodes), triangles, normal, area)
    # Components of the node normals in each cell's tangent frame, interpolated linearly.
    comps = np.stack(
        [np.einsum("cij,cj->ci", nn[triangles], t1), np.einsum("cij,cj->ci", nn[triangles], t2)],
        axis=2,
    )  # (n_cell, 3 nodes, 2)
    local = [frame_components(nodes[triangles[:, k]] - centroid, t1, t2) for k in range(3)]
    grad = np.zeros((len(triangles), 2, 2))  # grad[c, i, j] = d(n.t_i)/dx_j
    for i in range(3):
        d = local[(i + 1) % 3] - local[(i + 2) % 3]
        gphi = np.stack([d[:, 1], -d[:, 0]], axis=1) / (2.0 * area[:, None])
        grad += comps[:, i, :, None] * gphi[:, None, :]
    k11 = -grad[:, 0, 0]
    k22 = -grad[:, 1, 1]
    k12 = -0.5 * (grad[:, 0, 1] + grad[:, 1, 0])
    return np.stack([k11, k12, k22], axis=1)


def min_angles_deg(nodes: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Smallest interior angle of each triangle [deg]."""
    p = nodes[triangles]
    angles = []
    for k in range(3):
        u = p[:, (k + 1) % 3] - p[:, k]
        v = p[:, (k + 2) % 3] - p[:, k]
        c = np.einsum("ij,ij->i", u, v) / (np.linalg.norm(u, axis=1) * np.linalg.norm(v, axis=1))
        angles.append(np.degrees(np.arccos(np.clip(c, -1.0, 1.0))))
    return np.min(angles, axis=0)
