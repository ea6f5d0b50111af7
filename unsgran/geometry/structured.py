"""Structured triangle meshes built with numpy alone (no gmsh), fast enough for unit tests."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from unsgran.geometry._common import orient_boundary_edges
from unsgran.mesh.raw import RawMesh

#: Boundary group names of the structured meshes (and of ``paper.rectangle``), in tag order.
RECTANGLE_GROUPS = ("west", "east", "south", "north")

PATTERNS = ("diagonal", "alternating", "crossed")

ElevationFn = Callable[[np.ndarray, np.ndarray], np.ndarray]


def structured_rectangle(
    nx: int,
    ny: int,
    lx: float,
    ly: float,
    x0: float = 0.0,
    y0: float = 0.0,
    pattern: str = "diagonal",
    z: ElevationFn | None = None,
) -> RawMesh:
    """Triangulate ``[x0, x0+lx] × [y0, y0+ly]`` from an ``nx × ny`` grid of quads.

    Parameters
    ----------
    nx, ny : number of quads along x and y.
    lx, ly : side lengths [m].
    x0, y0 : lower-left corner [m].
    pattern : how each quad is cut: ``"diagonal"`` (every quad along the same diagonal,
        2 triangles), ``"alternating"`` (the diagonal flips in a checkerboard,
        2 triangles), ``"crossed"`` (4 triangles around an extra centre node).
    z : optional elevation z(x, y) [m] of the nodes (vectorised); default z = 0.

    Returns
    -------
    RawMesh with (nx+1)(ny+1) nodes (plus nx·ny centre nodes for ``"crossed"``),
    triangles CCW from above, and boundary groups ``west, east, south, north`` whose
    edges run with the domain on their left.
    """
    if nx < 1 or ny < 1:
        raise ValueError(f"need at least one quad each way, got nx={nx}, ny={ny}")
    if pattern not in PATTERNS:
        raise ValueError(f"pattern must be one of {PATTERNS}, got {pattern!r}")
    xy = _grid_nodes(nx, ny, lx, ly, x0, y0)
    a, b, c, d = _quad_corners(nx, ny)
    if pattern == "crossed":
        centres = 0.25 * (xy[a] + xy[b] + xy[c] + xy[d])
        e = len(xy) + np.arange(nx * ny)
        xy = np.vstack([xy, centres])
        triangles = np.concatenate([np.column_stack(t) for t in ((a, b, e), (b, c, e), (c, d, e), (d, a, e))])
    else:
        flipped = _checkerboard(nx, ny) if pattern == "alternating" else np.zeros(nx * ny, bool)
        triangles = np.concatenate(
            [
                np.column_stack((a, b, c))[~flipped],
                np.column_stack((a, c, d))[~flipped],
                np.column_stack((a, b, d))[flipped],
                np.column_stack((b, c, d))[flipped],
            ]
        )
    edges, tags = _boundary_edges(nx, ny)
    nodes = _lift(xy, z)
    return RawMesh(
        nodes=nodes,
        triangles=triangles.astype(np.int64),
        boundary_edges=orient_boundary_edges(triangles, edges),
        boundary_tags=tags,
        boundary_names=RECTANGLE_GROUPS,
        source=f"structured_rectangle({nx}x{ny}, {lx}x{ly} m, {pattern})",
    )


def strip(
    length: float,
    width: float,
    n_along: int,
    n_across: int = 2,
    pattern: str = "alternating",
    jitter: float = 0.0,
    seed: int = 0,
    z: ElevationFn | None = None,
) -> RawMesh:
    """A long thin rectangle ``x ∈ [0, length] × y ∈ [-width/2, width/2]`` for 1-D tests.

    Parameters
    ----------
    length, width : extent along x and y [m].
    n_along, n_across : number of quads along x and y.
    pattern : see :func:`structured_rectangle`.
    jitter : random displacement of interior nodes, as a fraction of the cell size in each
        direction (uniform in ``[-jitter, jitter]``); must be below 0.5 so no triangle
        folds over. Boundary nodes stay put, so the outline stays a rectangle.
    seed : seed of the jitter's random generator (same seed, same mesh).
    z : optional elevation z(x, y) [m], applied after the jitter.
    """
    if not 0.0 <= jitter < 0.5:
        raise ValueError(f"jitter must be in [0, 0.5), got {jitter}")
    raw = structured_rectangle(n_along, n_across, length, width, 0.0, -0.5 * width, pattern)
    xy = raw.nodes[:, :2].copy()
    if jitter > 0.0:
        interior = _interior_nodes(raw)
        cell = np.array([length / n_along, width / n_across])
        rng = np.random.default_rng(seed)
        xy[interior] += rng.uniform(-jitter, jitter, (interior.size, 2)) * cell
    raw.nodes = _lift(xy, z)
    raw.source = f"strip({length}x{width} m, {n_along}x{n_across}, {pattern}, jitter={jitter})"
    return raw


def _grid_nodes(nx: int, ny: int, lx: float, ly: float, x0: float, y0: float) -> np.ndarray:
    """Grid nodes, x running fastest: node (i, j) has index j·(nx+1) + i."""
    x = x0 + lx * np.arange(nx + 1) / nx
    y = y0 + ly * np.arange(ny + 1) / ny
    gx, gy = np.meshgrid(x, y)
    return np.column_stack([gx.ravel(), gy.ravel()])


def _quad_corners(nx: int, ny: int) -> tuple[np.ndarray, ...]:
    """Corner indices (lower-left, lower-right, upper-right, upper-left) of every quad."""
    i, j = np.meshgrid(np.arange(nx), np.arange(ny))
    a = (j * (nx + 1) + i).ravel()
    return a, a + 1, a + nx + 2, a + nx + 1


def _checkerboard(nx: int, ny: int) -> np.ndarray:
    i, j = np.meshgrid(np.arange(nx), np.arange(ny))
    return ((i + j) % 2 == 1).ravel()


def _boundary_edges(nx: int, ny: int) -> tuple[np.ndarray, np.ndarray]:
    """Boundary edges (unoriented) and their tags in ``RECTANGLE_GROUPS`` order."""

    def node(i: np.ndarray | int, j: np.ndarray | int) -> np.ndarray:
        return j * (nx + 1) + i

    ii, jj = np.arange(nx), np.arange(ny)
    sides = [
        np.column_stack([node(0, jj), node(0, jj + 1)]),  # west
        np.column_stack([node(nx, jj), node(nx, jj + 1)]),  # east
        np.column_stack([node(ii, 0), node(ii + 1, 0)]),  # south
        np.column_stack([node(ii, ny), node(ii + 1, ny)]),  # north
    ]
    tags = np.concatenate([np.full(len(e), k, np.int64) for k, e in enumerate(sides)])
    return np.concatenate(sides).astype(np.int64), tags


def _interior_nodes(raw: RawMesh) -> np.ndarray:
    """Indices of nodes on no boundary edge."""
    on_boundary = np.zeros(len(raw.nodes), bool)
    on_boundary[raw.boundary_edges.ravel()] = True
    return np.flatnonzero(~on_boundary)


def _lift(xy: np.ndarray, z: ElevationFn | None) -> np.ndarray:
    """Add the z column: z(x, y) if given, else 0."""
    elevation = np.zeros(len(xy)) if z is None else np.asarray(z(xy[:, 0], xy[:, 1]), float)
    return np.column_stack([xy, np.broadcast_to(elevation, (len(xy),))]).astype(np.float64)
