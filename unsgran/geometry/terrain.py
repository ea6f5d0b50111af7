"""Meshes of real terrain: a domain outline on a DEM, meshed by gmsh in plan view.

The outline (minus the obstacles, which become holes) is meshed flat with gmsh's
Frontal-Delaunay algorithm; the target edge length comes from a size grid evaluated in
a gmsh size callback, so it can be finer in and around the release area and, optionally,
on steep or strongly curved terrain. Node z is then sampled from the DEM (bilinear). Sizes
are plan-view lengths [m]: on a slope of angle θ the true edge is longer by 1/cos θ.

Boundary groups (gmsh physical curves):

- ``outline``: the outline's segments, when no open stretch is given;
- ``open`` / ``inflow`` / ``wall``: with ``open_boundary`` or ``inflow_boundary``, the
  outline segments within half a cell of that geometry (lines or polygons; the outline
  is split where it enters and leaves it, for an inflow line exactly at the line's ends,
  so that the stretch is as wide as the line; inflow where both are near) and the rest;
- ``obstacle``: the rings of the holes (obstacles, and holes of the outline itself).

The groups' kinds are set in the case's ``[boundaries]`` (groups not named are walls).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import gmsh
import numpy as np
import shapely
from shapely.geometry import LineString, Polygon
from shapely.geometry.base import BaseGeometry
from shapely.geometry.polygon import orient

from unsgran.errors import MeshError
from unsgran.geometry import _gmsh
from unsgran.geometry._common import min_angles_deg
from unsgran.geometry.sizing import DEFAULT_MAX_ELEMENTS, Zone, estimate_triangles, grid_mask, zone_sizes
from unsgran.mesh.raw import RawMesh
from unsgran.terrain.dem import check_coverage
from unsgran.terrain.raster import Raster

OUTLINE, OPEN, INFLOW, WALL, OBSTACLE = "outline", "open", "inflow", "wall", "obstacle"
MAX_SIZE_GRID_CELLS = 4_000_000  # the size grid is coarsened beyond this


@dataclass(frozen=True)
class SizeSpec:
    """Target triangle edge lengths in plan view [m].

    size : everywhere else.
    refine_release : inside the release polygon (default: ``size``).
    refine_distance : distance [m] over which the size grows back from ``refine_release``
        to ``size`` outside the release polygon (default 4 x size).
    steep_angle_deg, steep_size : edge length ``steep_size`` where the DEM is steeper than
        ``steep_angle_deg`` (both or neither).
    max_turn_deg : on curved terrain, at most this change of bed normal from one edge end
        to the other (edge <= radians(max_turn) / curvature), not below the smallest other
        size / 2.
    gradation : the size grows by at most this fraction of the distance [m/m].
    zones : further refinement by distance to a geometry (a path line, the footprint of
        an earlier run), see :class:`unsgran.geometry.sizing.Zone`.
    """

    size: float
    refine_release: float | None = None
    refine_distance: float | None = None
    steep_angle_deg: float | None = None
    steep_size: float | None = None
    max_turn_deg: float | None = None
    gradation: float = 0.3
    zones: tuple[Zone, ...] = ()

    def __post_init__(self) -> None:
        for name in ("size", "refine_release", "refine_distance", "steep_size", "max_turn_deg", "gradation"):
            value = getattr(self, name)
            if value is not None and not (value > 0 and math.isfinite(value)):
                raise ValueError(f"{name} must be a finite number > 0, got {value}")
        if (self.steep_angle_deg is None) != (self.steep_size is None):
            raise ValueError("give both the steep angle and the steep size, or neither")
        if self.steep_angle_deg is not None and not 0 < self.steep_angle_deg < 90:
            raise ValueError(f"steep angle must be in (0, 90) degrees, got {self.steep_angle_deg}")

    @property
    def smallest(self) -> float:
        sizes = (self.size, self.refine_release, self.steep_size, *(z.size for z in self.zones))
        return min(s for s in sizes if s is not None)


@dataclass
class TerrainMesh:
    """A meshed terrain domain: the mesh (z from the DEM), its CRS and its quality."""

    raw: RawMesh
    crs_wkt: str | None
    min_angle_deg: float
    n_below_20_deg: int
    plan_edge_range: tuple[float, float]

    def summary(self) -> str:
        lo, hi = self.plan_edge_range
        return (
            f"{len(self.raw.triangles)} triangles, min angle {self.min_angle_deg:.1f}° "
            f"({self.n_below_20_deg} below 20°), plan edge length {lo:.3g}..{hi:.3g} m"
        )


def dem_mesh(
    dem: Raster,
    outline: Polygon,
    spec: SizeSpec,
    release: BaseGeometry | None = None,
    obstacles: list[Polygon] | tuple[Polygon, ...] = (),
    open_boundary: BaseGeometry | None = None,
    verbose: bool = False,
    max_elements: int | None = DEFAULT_MAX_ELEMENTS,
    log=None,
    inflow_boundary: BaseGeometry | None = None,
) -> TerrainMesh:
    """Mesh ``outline`` minus ``obstacles`` on ``dem`` (all in the DEM's projected CRS, metres).

    Before gmsh runs, the triangle count is estimated from the size field and passed to
    ``log`` (a callable taking one line of text, or None); above ``max_elements`` (None:
    no limit) nothing is meshed.

    Raises
    ------
    MeshError : the outline is invalid, the release polygon is (partly) outside it, an
        obstacle lies outside it or cuts the domain apart, or the estimated triangle count
        exceeds ``max_elements``.
    CaseError : the domain reaches beyond the DEM or over no-data cells (names where).
    """
    domain = _domain(outline, obstacles)
    if release is not None:
        _check_release_inside(release, outline)
    check_coverage(dem, domain, "outline")
    rings = _labelled_rings(domain, spec.size, obstacles, open_boundary, inflow_boundary)
    sizes = SizeGrid.build(dem, domain, spec, release)
    estimate = sizes.estimate(domain)
    if log is not None:
        log(f"estimated {estimate:,} triangles (sizes {float(sizes.values.min()):.3g}..{spec.size:.3g} m)")
    if max_elements is not None and estimate > max_elements:
        raise MeshError(
            f"the mesh of {dem.source} would have about {estimate:,} triangles, more than the limit of "
            f"{max_elements:,}; use larger sizes (--size, the refinements), a smaller outline, or raise the "
            "limit (--max-elements N, or max_elements in [mesh] build)"
        )
    source = f"DEM {dem.source}, size={spec.size} m"
    with _gmsh.gmsh_session(verbose):
        _add_domain(rings)
        gmsh.option.setNumber("Mesh.MeshSizeMax", spec.size)
        gmsh.option.setNumber("Mesh.MeshSizeMin", 0.5 * min(spec.smallest, float(sizes.values.min())))
        gmsh.model.mesh.setSizeCallback(lambda dim, tag, x, y, z, lc: sizes.at(x, y))
        try:
            gmsh.model.mesh.generate(2)
        except Exception as err:  # gmsh raises plain Exceptions
            raise MeshError(f"gmsh could not mesh the domain of {dem.source}: {err}") from None
        finally:
            gmsh.model.mesh.removeSizeCallback()
        raw = _gmsh.extract_raw_mesh(source)
    raw.nodes[:, 2] = dem.sample(raw.nodes[:, 0], raw.nodes[:, 1], "mesh node")
    return _with_quality(raw, dem.crs_wkt)


def _domain(outline: Polygon, obstacles) -> Polygon:
    if not outline.is_valid:
        raise MeshError(f"the outline is not a valid polygon: {shapely.is_valid_reason(outline)}")
    domain = outline
    for k, obstacle in enumerate(obstacles):
        if not obstacle.intersects(outline):
            x_min, y_min, x_max, y_max = obstacle.bounds
            raise MeshError(
                f"obstacle {k} (x {x_min:.1f}..{x_max:.1f}, y {y_min:.1f}..{y_max:.1f}) lies outside the "
                "outline; remove it or check its CRS"
            )
    if obstacles:
        domain = outline.difference(shapely.union_all(list(obstacles)))
    if not isinstance(domain, Polygon) or domain.is_empty:
        n = len(getattr(domain, "geoms", []))
        raise MeshError(f"the obstacles cut the domain into {n} separate parts; mesh one part at a time")
    return orient(domain, 1.0)


def _check_release_inside(release: BaseGeometry, outline: Polygon) -> None:
    inside = release.intersection(outline).area
    x_min, y_min, x_max, y_max = release.bounds
    where = f"(x {x_min:.1f}..{x_max:.1f}, y {y_min:.1f}..{y_max:.1f})"
    if inside <= 0.0:
        raise MeshError(
            f"the release polygon {where} lies outside the outline; check both files and their CRS"
        )
    outside = release.area - inside
    if outside > 1e-9 * release.area:
        raise MeshError(
            f"{outside / release.area:.1%} of the release polygon {where} lies outside the outline; "
            "enlarge the outline or clip the release polygon to it"
        )


# -- boundary rings and their groups ----------------------------------------------------


def _labelled_rings(
    domain: Polygon,
    size: float,
    obstacles,
    open_boundary: BaseGeometry | None,
    inflow_boundary: BaseGeometry | None = None,
) -> list[tuple[np.ndarray, list[str]]]:
    """Each ring (closed coordinate array, simplified) with one group label per segment."""
    simple = domain.simplify(0.05 * size, preserve_topology=True)
    if not isinstance(simple, Polygon) or not simple.is_valid:
        simple = domain
    simple = orient(simple, 1.0)
    obstacle_edges = shapely.union_all([o.boundary for o in obstacles]) if obstacles else None
    # on an obstacle's ring: to the round-off of the difference's intersection points
    tol = max(1e-6 * size, 1e-9 * max(1.0, max(abs(v) for v in domain.bounds)))
    # an inflow line's stretch ends where the line ends (flat caps): its width is the line's
    marked = [] if open_boundary is None else [open_boundary.buffer(0.5 * size)]
    if inflow_boundary is not None:
        marked.append(inflow_boundary.buffer(0.5 * size, cap_style="flat"))
    zone = shapely.union_all(marked) if marked else None
    near_open, near_inflow = _near(open_boundary, size), _near(inflow_boundary, size)
    rings = []
    for k, ring in enumerate([simple.exterior, *simple.interiors]):
        xy = np.asarray(ring.coords)[:, :2]
        if zone is not None and k == 0:
            xy = _split_at(xy, zone.boundary)
        labels = []
        for a, b in zip(xy[:-1], xy[1:], strict=True):
            mid = shapely.Point((a + b) / 2)
            if k > 0 or (obstacle_edges is not None and obstacle_edges.distance(mid) <= tol):
                labels.append(OBSTACLE)
            elif zone is None:
                labels.append(OUTLINE)
            else:
                labels.append(INFLOW if near_inflow(a, b, mid) else OPEN if near_open(a, b, mid) else WALL)
        rings.append((xy, labels))
    return rings


def _near(marks: BaseGeometry | None, size: float):
    """A test (a, b, midpoint) -> True for an outline segment a-b that ``marks`` (lines or
    polygons) selects: inside one of its polygons or running along one of its lines."""
    parts = [] if marks is None else list(getattr(marks, "geoms", [marks]))
    lines = [g for g in parts if "Line" in g.geom_type]
    areas = [g for g in parts if "Polygon" in g.geom_type]

    def near(a: np.ndarray, b: np.ndarray, mid) -> bool:
        return any(area.covers(mid) for area in areas) or any(
            _runs_along(a, b, ln, 0.5 * size) for ln in lines
        )

    return near


def _runs_along(a: np.ndarray, b: np.ndarray, line: BaseGeometry, tol: float) -> bool:
    """True if segment a-b lies within ``tol`` of ``line`` and runs roughly along it (< 45°)."""
    mid = shapely.Point((a + b) / 2)
    if line.distance(mid) > tol:
        return False
    s = line.project(mid)
    step = min(max(np.linalg.norm(b - a), 1e-9), line.length) * 0.5
    p, q = line.interpolate(max(s - step, 0.0)), line.interpolate(min(s + step, line.length))
    tangent = np.array([q.x - p.x, q.y - p.y])
    seg = b - a
    norms = np.linalg.norm(tangent) * np.linalg.norm(seg)
    return norms > 0 and abs(float(tangent @ seg)) / norms > math.cos(math.radians(45.0))


def _split_at(xy: np.ndarray, cut: BaseGeometry) -> np.ndarray:
    """Insert the points where the ring crosses ``cut`` as vertices."""
    out = [xy[0]]
    for a, b in zip(xy[:-1], xy[1:], strict=True):
        hits = shapely.get_coordinates(LineString([a, b]).intersection(cut))
        if len(hits):
            t = (hits - a) @ (b - a) / max(float((b - a) @ (b - a)), 1e-300)
            seg = np.linalg.norm(b - a)
            for ti in np.unique(np.round(t[(t > 0) & (t < 1)], 12)):
                if min(ti, 1 - ti) * seg > 1e-6 * seg:
                    out.append(a + ti * (b - a))
        out.append(b)
    return np.array(out)


def _add_domain(rings: list[tuple[np.ndarray, list[str]]]) -> dict[str, list[int]]:
    """Add the rings to gmsh's geo kernel as one plane surface; physical groups by label."""
    geo = gmsh.model.geo
    groups: dict[str, list[int]] = {}
    loops = []
    for xy, labels in rings:
        points = [geo.addPoint(float(x), float(y), 0.0) for x, y in xy[:-1]]
        n = len(points)
        lines = []
        for k in range(n):
            line = geo.addLine(points[k], points[(k + 1) % n])
            lines.append(line)
            groups.setdefault(labels[k], []).append(line)
        loops.append(geo.addCurveLoop(lines))
    surface = geo.addPlaneSurface(loops)
    geo.synchronize()
    for name in (OUTLINE, WALL, OPEN, INFLOW, OBSTACLE):
        if name in groups:
            gmsh.model.addPhysicalGroup(1, groups[name], name=name)
    gmsh.model.addPhysicalGroup(2, [surface], name="domain")
    return groups


# -- target sizes ---------------------------------------------------------------------


@dataclass(frozen=True)
class SizeGrid:
    """Target edge length [m] on a regular plan-view grid; bilinear lookup for gmsh."""

    values: np.ndarray  # [row, col], row 0 at y0 (south), ascending y
    x0: float
    y0: float
    step: float

    def at(self, x: float, y: float) -> float:
        ny, nx = self.values.shape
        fx = min(max((x - self.x0) / self.step, 0.0), nx - 1.000001)
        fy = min(max((y - self.y0) / self.step, 0.0), ny - 1.000001)
        c, r = int(fx), int(fy)
        tx, ty = fx - c, fy - r
        v = self.values
        return float(
            (v[r, c] * (1 - tx) + v[r, c + 1] * tx) * (1 - ty)
            + (v[r + 1, c] * (1 - tx) + v[r + 1, c + 1] * tx) * ty
        )

    @classmethod
    def build(cls, dem: Raster, domain: Polygon, spec: SizeSpec, release: BaseGeometry | None) -> SizeGrid:
        step = max(0.5 * spec.smallest, min(dem.dx, dem.dy) if spec.max_turn_deg or spec.steep_size else 0.0)
        margin = 2.0 * spec.size
        x_min, y_min, x_max, y_max = domain.bounds
        x_min, y_min, x_max, y_max = x_min - margin, y_min - margin, x_max + margin, y_max + margin
        cells = (x_max - x_min) * (y_max - y_min) / step**2
        if cells > MAX_SIZE_GRID_CELLS:
            step *= math.sqrt(cells / MAX_SIZE_GRID_CELLS)
        nx = int(math.ceil((x_max - x_min) / step)) + 1
        ny = int(math.ceil((y_max - y_min) / step)) + 1
        gx = x_min + step * np.arange(nx)
        gy = y_min + step * np.arange(ny)
        size = np.full((ny, nx), spec.size)
        if release is not None and spec.refine_release is not None:
            size = np.minimum(size, _release_sizes(release, gx, gy, step, spec))
        if spec.steep_size is not None or spec.max_turn_deg is not None:
            size = np.minimum(size, _terrain_sizes(dem, gx, gy, spec))
        for zone in spec.zones:
            size = np.minimum(size, zone_sizes(zone, spec.size, float(x_min), float(y_min), step, size.shape))
        return cls(_limit_gradation(size, step, spec.gradation), float(x_min), float(y_min), float(step))

    def estimate(self, domain: BaseGeometry) -> int:
        """Triangles gmsh will make of ``domain`` with these sizes (about 10 %)."""
        inside = grid_mask(domain, self.x0, self.y0, self.step, self.values.shape, touched=False)
        return estimate_triangles(self.values, inside, self.step)


def _release_sizes(release: BaseGeometry, gx, gy, step: float, spec: SizeSpec) -> np.ndarray:
    from scipy.ndimage import distance_transform_edt

    xx, yy = np.meshgrid(gx, gy)
    inside = shapely.contains_xy(release, xx, yy) | (
        shapely.distance(release, shapely.points(xx, yy)) <= 0.5 * step
    )
    distance = distance_transform_edt(~inside) * step
    ramp = spec.refine_distance if spec.refine_distance is not None else 4.0 * spec.size
    fine = spec.refine_release
    return fine + (spec.size - fine) * np.clip(distance / ramp, 0.0, 1.0)


def _terrain_sizes(dem: Raster, gx, gy, spec: SizeSpec) -> np.ndarray:
    """Sizes from the DEM's slope (steep_size) and curvature (max_turn_deg) at the grid points."""
    from scipy.ndimage import gaussian_filter, map_coordinates

    z = np.where(dem.valid(), dem.values, np.nan)
    fill = np.nanmean(z) if np.isfinite(z).any() else 0.0
    # Smooth at the scale of the mesh: the mesh cannot see finer relief anyway.
    sigma = max(0.5 * spec.size / dem.dx, 0.5)
    zs = gaussian_filter(np.where(np.isfinite(z), z, fill), sigma)
    dz_dy, dz_dx = np.gradient(zs, -dem.dy, dem.dx)  # rows run south
    cols = (gx - dem.x0) / dem.dx - 0.5
    rows = (dem.y0 - gy) / dem.dy - 0.5
    rr, cc = np.meshgrid(rows, cols, indexing="ij")
    out = np.full(rr.shape, np.inf)
    slope2 = dz_dx**2 + dz_dy**2
    if spec.steep_size is not None:
        slope_deg = np.degrees(np.arctan(np.sqrt(slope2)))
        steep = map_coordinates(slope_deg, [rr, cc], order=1, mode="nearest") >= spec.steep_angle_deg
        out[steep] = spec.steep_size
    if spec.max_turn_deg is not None:
        zxy, zxx = np.gradient(dz_dx, -dem.dy, dem.dx)
        zyy, _ = np.gradient(dz_dy, -dem.dy, dem.dx)
        # Largest principal curvature magnitude of the graph z(x, y) (small-slope form / (1 + p^2)).
        half_trace, det = 0.5 * (zxx + zyy), zxx * zyy - zxy**2
        root = np.sqrt(np.maximum(half_trace**2 - det, 0.0))
        kappa = (np.abs(half_trace) + root) / (1.0 + slope2)
        kappa = map_coordinates(kappa, [rr, cc], order=1, mode="nearest")
        floor = 0.5 * min(s for s in (spec.size, spec.refine_release, spec.steep_size) if s is not None)
        with np.errstate(divide="ignore"):
            out = np.minimum(out, np.maximum(math.radians(spec.max_turn_deg) / kappa, floor))
    return out


def _limit_gradation(size: np.ndarray, step: float, gradation: float) -> np.ndarray:
    """Smallest s with s <= size and |grad s| <= gradation (8-neighbour relaxation)."""
    s = size.copy()
    shifts = [(dr, dc) for dr in (-1, 0, 1) for dc in (-1, 0, 1) if dr or dc]
    for _ in range(2000):
        padded = np.pad(s, 1, constant_values=np.inf)
        best = s.copy()
        for dr, dc in shifts:
            neighbour = padded[1 + dr : 1 + dr + s.shape[0], 1 + dc : 1 + dc + s.shape[1]]
            np.minimum(best, neighbour + gradation * step * math.hypot(dr, dc), out=best)
        if np.array_equal(best, s):
            break
        s = best
    return s


def _with_quality(raw: RawMesh, crs_wkt: str | None) -> TerrainMesh:
    angles = min_angles_deg(raw.nodes, raw.triangles)
    xy = raw.nodes[:, :2]
    edges = np.concatenate([raw.triangles[:, [0, 1]], raw.triangles[:, [1, 2]], raw.triangles[:, [2, 0]]])
    lengths = np.linalg.norm(xy[edges[:, 0]] - xy[edges[:, 1]], axis=1)
    return TerrainMesh(
        raw=raw,
        crs_wkt=crs_wkt,
        min_angle_deg=float(angles.min()),
        n_below_20_deg=int((angles < 20.0).sum()),
        plan_edge_range=(float(lengths.min()), float(lengths.max())),
    )


# The file-level builders live in terrain_files (they import this module).
_FILE_LEVEL = (
    "terrain_mesh_from_files",
    "write_terrain_mesh",
    "build_case_terrain_mesh",
    "CASE_SIZE_KEYS",
    "CASE_FILE_KEYS",
)


def __getattr__(name: str):
    if name in _FILE_LEVEL:
        from unsgran.geometry import terrain_files

        return getattr(terrain_files, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
