"""Which triangle lies under a point: under each cell centre of a regular grid (the hazard
rasters, :func:`faces_on_grid`) and under scattered points (a node field interpolated
there, :func:`linear_at_points`).

On a grid, each triangle paints the cells whose centres it covers, scanning only its
bounding box: O(triangles + cells), where a point-location structure first has to be
built (matplotlib's trifinder takes 1.8 s to build and 0.5 s to query for a 150k-triangle
mesh on an 815k-cell grid). For scattered points the triangles are binned by their
bounding boxes. A point on an edge or node shared by several triangles goes to the
lowest-numbered of them. Each edge's side test is computed from its lower-numbered node,
so the two triangles of an interior edge evaluate it with exactly opposite signs: no
point inside the mesh falls between them.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def _side(x, y, a, b, px, py):
    """Twice the signed area of (a, b, p), evaluated from the lower node of a and b
    (the sign flipped where b is the lower one), so that both triangles of edge (a, b)
    get exactly opposite values."""
    if a > b:
        return -((x[a] - x[b]) * (py - y[b]) - (y[a] - y[b]) * (px - x[b]))
    return (x[b] - x[a]) * (py - y[a]) - (y[b] - y[a]) * (px - x[a])


@njit(cache=True)
def faces_on_grid(x, y, faces, x0, y0, dx, dy, n_row, n_col):
    """(n_row, n_col) int64: the triangle (row of ``faces``, node indices into the node
    coordinates ``x``, ``y`` [m]) under the centre of each grid cell, -1 where none is. The
    grid's top-left corner is (x0, y0) [m], its cells dx wide and dy high [m], row 0 at the
    top: cell (i, j) has its centre at (x0 + (j + 0.5) dx, y0 - (i + 0.5) dy)."""
    out = np.full((n_row, n_col), -1, dtype=np.int64)
    for f in range(faces.shape[0]):
        a, b, c = faces[f, 0], faces[f, 1], faces[f, 2]
        sign = orientation(x, y, a, b, c)
        if sign == 0.0:
            continue
        # the cells whose centres may lie in the bounding box, one more each way against
        # the rounding of these divisions (the side tests decide)
        j0 = max(int(math.floor((min(x[a], x[b], x[c]) - x0) / dx - 0.5)), 0)
        j1 = min(int(math.ceil((max(x[a], x[b], x[c]) - x0) / dx - 0.5)), n_col - 1)
        i0 = max(int(math.floor((y0 - max(y[a], y[b], y[c])) / dy - 0.5)), 0)
        i1 = min(int(math.ceil((y0 - min(y[a], y[b], y[c])) / dy - 0.5)), n_row - 1)
        for i in range(i0, i1 + 1):
            py = y0 - (i + 0.5) * dy
            for j in range(j0, j1 + 1):
                if out[i, j] >= 0:
                    continue  # a lower-numbered triangle has it
                if _inside(x, y, a, b, c, sign, x0 + (j + 0.5) * dx, py)[3]:
                    out[i, j] = f
    return out


@njit(cache=True)
def orientation(x, y, a, b, c):
    """1.0 for a counter-clockwise triangle (a, b, c), -1.0 for a clockwise one, 0.0 for
    a degenerate one (its nodes on a line)."""
    area = (x[b] - x[a]) * (y[c] - y[a]) - (y[b] - y[a]) * (x[c] - x[a])
    return 1.0 if area > 0.0 else (-1.0 if area < 0.0 else 0.0)


@njit(cache=True)
def _inside(x, y, a, b, c, sign, px, py):
    """The three side values of p in triangle (a, b, c) of :func:`orientation` ``sign``
    (:func:`_side`, times the sign: all >= 0 where p lies in the closed triangle, each
    twice the area of the sub-triangle opposite its node); and whether p lies in it."""
    wa = sign * _side(x, y, b, c, px, py)
    wb = sign * _side(x, y, c, a, px, py)
    wc = sign * _side(x, y, a, b, px, py)
    return wa, wb, wc, sign != 0.0 and wa >= 0.0 and wb >= 0.0 and wc >= 0.0


@njit(cache=True)
def linear_at_points(x, y, faces, values, px, py):
    """(n,) the node field ``values`` interpolated linearly on the triangle under each plan
    point (px, py) [m] (NaN off the mesh; a point on an edge or node of several triangles:
    the lowest-numbered of them). The triangles are binned by their bounding boxes into a
    grid of about one triangle per bin, so each point tests the few triangles of its bin."""
    n_face = faces.shape[0]
    out = np.full(px.shape[0], np.nan)
    if n_face == 0:
        return out
    x_min, x_max, y_min, y_max = x.min(), x.max(), y.min(), y.max()
    n_bin = max(int(math.sqrt(n_face)), 1)
    wx = max((x_max - x_min) / n_bin, 1e-300)
    wy = max((y_max - y_min) / n_bin, 1e-300)
    lo = np.empty((n_face, 2), dtype=np.int64)
    hi = np.empty((n_face, 2), dtype=np.int64)
    count = np.zeros(n_bin * n_bin + 1, dtype=np.int64)
    for f in range(n_face):
        a, b, c = faces[f, 0], faces[f, 1], faces[f, 2]
        lo[f, 0] = min(int((min(x[a], x[b], x[c]) - x_min) / wx), n_bin - 1)
        hi[f, 0] = min(int((max(x[a], x[b], x[c]) - x_min) / wx), n_bin - 1)
        lo[f, 1] = min(int((min(y[a], y[b], y[c]) - y_min) / wy), n_bin - 1)
        hi[f, 1] = min(int((max(y[a], y[b], y[c]) - y_min) / wy), n_bin - 1)
        for i in range(lo[f, 1], hi[f, 1] + 1):
            for j in range(lo[f, 0], hi[f, 0] + 1):
                count[i * n_bin + j + 1] += 1
    start = np.cumsum(count)  # bin k's triangles: members[start[k]:start[k + 1]], ascending
    fill = start[:-1].copy()
    members = np.empty(start[-1], dtype=np.int64)
    for f in range(n_face):
        for i in range(lo[f, 1], hi[f, 1] + 1):
            for j in range(lo[f, 0], hi[f, 0] + 1):
                members[fill[i * n_bin + j]] = f
                fill[i * n_bin + j] += 1
    for k in range(px.shape[0]):
        p, q = px[k], py[k]
        if not (x_min <= p <= x_max and y_min <= q <= y_max):
            continue
        j = min(int((p - x_min) / wx), n_bin - 1)
        i = min(int((q - y_min) / wy), n_bin - 1)
        for m in range(start[i * n_bin + j], start[i * n_bin + j + 1]):
            f = members[m]
            a, b, c = faces[f, 0], faces[f, 1], faces[f, 2]
            wa, wb, wc, inside = _inside(x, y, a, b, c, orientation(x, y, a, b, c), p, q)
            if inside:
                out[k] = (wa * values[a] + wb * values[b] + wc * values[c]) / (wa + wb + wc)
                break
    return out
