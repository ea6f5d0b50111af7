"""The triangle under each grid cell centre (unsgran.mesh.locate), against matplotlib's
trifinder and against the definition where a centre lies on shared edges."""

from __future__ import annotations

import numpy as np
import pytest

from unsgran.geometry import structured_rectangle
from unsgran.mesh.locate import faces_on_grid, linear_at_points


def structured(nx: int, ny: int, size: float = 1.0):
    """Node x, y [m] and triangles of nx x ny squares of side ``size`` from (0, 0), each cut
    along one diagonal (:func:`unsgran.geometry.structured_rectangle`)."""
    raw = structured_rectangle(nx, ny, nx * size, ny * size)
    return raw.nodes[:, 0].copy(), raw.nodes[:, 1].copy(), raw.triangles


def contains(x, y, face, px, py) -> bool:
    """Closed-triangle test in exact rational arithmetic (Python ints from the floats' ratios)."""
    from fractions import Fraction as F

    (ax, bx, cx), (ay, by, cy) = (F(v) for v in x[face]), (F(v) for v in y[face])
    px, py = F(px), F(py)
    w = [(bx - ax) * (py - ay) - (by - ay) * (px - ax), (cx - bx) * (py - by) - (cy - by) * (px - bx)]
    w.append((ax - cx) * (py - cy) - (ay - cy) * (px - cx))
    return all(v >= 0 for v in w) or all(v <= 0 for v in w)


def test_agrees_with_matplotlib_on_an_unstructured_mesh():
    pytest.importorskip("matplotlib")
    from matplotlib.tri import Triangulation

    rng = np.random.default_rng(4)
    pts = rng.random((400, 2)) * [30.0, 20.0]
    tri = Triangulation(pts[:, 0], pts[:, 1])  # Delaunay, irrational-looking coordinates
    faces = tri.triangles.astype(np.int64)
    x0, y0, dx, dy, n_row, n_col = -1.3, 21.7, 0.37, 0.29, 80, 90
    got = faces_on_grid(pts[:, 0], pts[:, 1], faces, x0, y0, dx, dy, n_row, n_col)
    xx, yy = np.meshgrid(x0 + (np.arange(n_col) + 0.5) * dx, y0 - (np.arange(n_row) + 0.5) * dy)
    want = tri.get_trifinder()(xx, yy)
    assert (got >= 0).sum() > 0.5 * got.size and (got == -1).sum() > 0
    assert np.array_equal(got, want)


def test_centres_on_shared_edges_and_nodes_go_to_the_lowest_face():
    x, y, faces = structured(6, 4)  # centres at -0.5, 0, 0.5, ...: on the nodes and edges
    rng = np.random.default_rng(2)
    faces = faces[rng.permutation(len(faces))]
    got = faces_on_grid(x, y, faces, -0.75, 4.75, 0.5, 0.5, 11, 15)
    for i in range(11):
        for j in range(15):
            px, py = -0.75 + (j + 0.5) * 0.5, 4.75 - (i + 0.5) * 0.5
            holders = [f for f in range(len(faces)) if contains(x, y, faces[f], px, py)]
            assert got[i, j] == (min(holders) if holders else -1), (px, py)
    assert (got >= 0).sum() == 13 * 9  # the centres in the closed 6 x 4 rectangle


def test_orientation_and_degenerate_faces():
    x, y, faces = structured(3, 3)
    clockwise = faces[:, ::-1].copy()
    a = faces_on_grid(x, y, faces, 0.0, 3.0, 0.3, 0.3, 10, 10)
    b = faces_on_grid(x, y, clockwise, 0.0, 3.0, 0.3, 0.3, 10, 10)
    assert np.array_equal(a, b) and (a >= 0).all()
    flat = np.vstack([[0, 1, 2], faces])  # nodes 0, 1, 2 lie on one line: covers nothing
    c = faces_on_grid(x, y, flat, 0.0, 3.0, 0.3, 0.3, 10, 10)
    assert np.array_equal(c, a + 1)


def test_linear_at_points_agrees_with_matplotlib():
    pytest.importorskip("matplotlib")
    from matplotlib.tri import LinearTriInterpolator, Triangulation

    rng = np.random.default_rng(7)
    pts = rng.random((600, 2)) * [50.0, 30.0]
    tri = Triangulation(pts[:, 0], pts[:, 1])
    z = np.sin(pts[:, 0] / 7.0) + 0.1 * pts[:, 1]
    q = np.vstack([rng.random((2000, 2)) * [60.0, 40.0] - 5.0, pts[:50]])  # some off the mesh, some on nodes
    got = linear_at_points(pts[:, 0], pts[:, 1], tri.triangles.astype(np.int64), z, q[:, 0], q[:, 1])
    want = np.ma.filled(LinearTriInterpolator(tri, z)(q[:, 0], q[:, 1]).astype(float), np.nan)
    assert np.array_equal(np.isnan(got), np.isnan(want)) and np.isnan(got).sum() > 100
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    np.testing.assert_allclose(got[-50:], z[:50], rtol=0, atol=1e-12)  # at a node: its value


def test_linear_at_points_is_exact_on_a_plane_and_nan_off_the_mesh():
    x, y, faces = structured(8, 5, size=2.5)
    z = 3.0 - 0.4 * x + 0.25 * y
    px = np.array([0.0, 20.0, 7.3, 12.5, -0.1, 20.1, 5.0])
    py = np.array([0.0, 12.5, 4.4, 5.0, 3.0, 3.0, 12.6])
    got = linear_at_points(x, y, faces, z, px, py)
    np.testing.assert_allclose(got[:4], 3.0 - 0.4 * px[:4] + 0.25 * py[:4], rtol=0, atol=1e-13)
    assert np.isnan(got[4:]).all()
    assert np.isnan(linear_at_points(x, y, faces[:0], z, px, py)).all()
