"""Cache-friendly numbering: nodes and triangles sorted along a Hilbert curve.

Mesh generators number triangles in no useful order (gmsh: neighbours thousands of
indices apart), so every neighbour access of the edge pass misses the cache. Sorting
cells and nodes along a space-filling curve puts neighbours next to each other in memory;
the throughput benchmark measured about half the time per step for the same mesh.

Case runs load every mesh this way (``[mesh] reorder``, on by default, applied by
:func:`unsgran.mesh.build_mesh`); the :class:`unsgran.mesh.Mesh` keeps the file's ids
(``file_cell``, ``file_node``) and every output converts back to them.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from unsgran.mesh.raw import RawMesh


def hilbert_key(x: np.ndarray, y: np.ndarray, bits: int = 16) -> np.ndarray:
    """Index along the Hilbert curve of points in the unit square [0, 1]^2."""
    n = 1 << bits
    xi = np.clip((x * (n - 1)).astype(np.int64), 0, n - 1)
    yi = np.clip((y * (n - 1)).astype(np.int64), 0, n - 1)
    d = np.zeros_like(xi)
    s = n >> 1
    while s > 0:
        rx = (xi & s) > 0
        ry = (yi & s) > 0
        d += s * s * ((3 * rx.astype(np.int64)) ^ ry.astype(np.int64))
        mirror = ~ry & rx
        xi = np.where(mirror, s - 1 - xi, xi)
        yi = np.where(mirror, s - 1 - yi, yi)
        xi, yi = np.where(~ry, yi, xi), np.where(~ry, xi, yi)
        s >>= 1
    return d


def hilbert_orders(nodes: np.ndarray, triangles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(node_order, cell_order): the old index of each new node and of each new cell when
    both are sorted along a Hilbert curve of the horizontal coordinates (cells by their
    node-mean centre; ties keep their old order)."""
    lo = nodes[:, :2].min(axis=0)
    span = float((nodes[:, :2].max(axis=0) - lo).max()) or 1.0
    xy = (nodes[:, :2] - lo) / span
    node_order = np.argsort(hilbert_key(xy[:, 0], xy[:, 1]), kind="stable")
    centre = xy[triangles].mean(axis=1)
    cell_order = np.argsort(hilbert_key(centre[:, 0], centre[:, 1]), kind="stable")
    return node_order, cell_order


def renumbered(raw: RawMesh, nodes: np.ndarray, triangles: np.ndarray, node_order, cell_order) -> RawMesh:
    """The same mesh (with ``nodes``/``triangles`` replacing the raw arrays) with new node i
    the old node ``node_order[i]`` and new cell k the old cell ``cell_order[k]``."""
    new_index = np.empty(len(node_order), dtype=np.int64)
    new_index[node_order] = np.arange(len(node_order))
    return dataclasses.replace(
        raw,
        nodes=np.ascontiguousarray(nodes[node_order]),
        triangles=np.ascontiguousarray(new_index[triangles][cell_order]),
        boundary_edges=new_index[np.asarray(raw.boundary_edges, dtype=np.int64)]
        if len(raw.boundary_edges)
        else raw.boundary_edges,
        node_data={k: np.asarray(v)[node_order] for k, v in raw.node_data.items()},
    )


def hilbert_renumbered(raw: RawMesh, nodes: np.ndarray, triangles: np.ndarray) -> RawMesh:
    """The same mesh (with ``nodes``/``triangles`` replacing the raw arrays) renumbered
    along a Hilbert curve of the horizontal coordinates (:func:`hilbert_orders`)."""
    return renumbered(raw, nodes, triangles, *hilbert_orders(nodes, triangles))
