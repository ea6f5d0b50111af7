"""Unstructured meshes of the paper's geometries (Vollmöller 2004, sections 4.1-4.2).

Each chute is meshed flat in parameter space (s, y), s the arclength down the chute,
and then bent onto the bed curve: node (s, y) goes to (X(s), y, Z(s)) (docs/physics.md,
"Geometry: one frame per triangle").
Meshing along the arclength keeps the paper's cell size along the bed, also on the
slope, and the transition's curvature shows up as the change of normal between cells.
"""

from __future__ import annotations

import gmsh
import numpy as np

from unsgran.geometry import _gmsh
from unsgran.geometry._common import DEFAULT_FLUME_SIZE, DEFAULT_PLANE_SIZE
from unsgran.geometry.chute import ChuteProfile, map_to_chute, profile_for
from unsgran.geometry.obelisk import PAPER_OBELISK, Frustum
from unsgran.geometry.structured import RECTANGLE_GROUPS
from unsgran.mesh.raw import RawMesh

CHUTE_LENGTH = 2.2  # arclength of flume and plane [m]
FLUME_HALF_WIDTH = 0.1  # [m]
PLANE_HALF_WIDTH = 0.3  # [m]

# DEFAULT_FLUME_SIZE, DEFAULT_PLANE_SIZE: the paper's resolution (in _common, which does not import gmsh)

# Around the obelisk bump the edge length is this fraction of ``size`` so the steep
# side faces (11-12 mm wide) get several cells, growing back over RAMP_CELLS cells.
BUMP_REFINEMENT = 1.0 / 3.0
RAMP_CELLS = 10

CHUTE_GROUPS = ("upslope", "downslope", "side")  # s = 0, s = 2.2, the two y walls
OBELISK_GROUP = "obelisk"
OBELISK_OPTIONS = (None, "hole", "bump")


def flume(problem: str = "I", size: float | None = None, verbose: bool = False) -> RawMesh:
    """The rectangular flume of problems I and II: s ∈ [0, 2.2] × y ∈ [-0.1, 0.1].

    Parameters
    ----------
    problem : ``"I"`` (Θ0 = 31.4°, transition 1.0-1.05) or ``"II"`` (40°, 0.8-0.95).
    size : target triangle edge length [m]; default ``DEFAULT_FLUME_SIZE`` (the paper's
        400 × 100 grid, about 80,000 triangles).
    verbose : let gmsh print its log.

    Returns
    -------
    RawMesh with groups ``upslope`` (s = 0), ``downslope`` (s = 2.2), ``side`` (y walls).
    """
    size = DEFAULT_FLUME_SIZE if size is None else size
    source = f"flume problem {problem}, size={size} m"
    return _chute(profile_for(problem), FLUME_HALF_WIDTH, size, None, verbose, source)


def plane(
    problem: str = "I",
    size: float | None = None,
    obelisk: str | None = None,
    verbose: bool = False,
) -> RawMesh:
    """The inclined plane of problems III-V: s ∈ [0, 2.2] × y ∈ [-0.3, 0.3].

    Parameters
    ----------
    problem : ``"I"``/``"III"``/``"V"`` (Θ0 = 31.4°) or ``"II"``/``"IV"`` (40°).
    size : target triangle edge length [m]; default ``DEFAULT_PLANE_SIZE`` (the paper's
        400 × 100 grid, about 80,000 triangles).
    obelisk : the obstacle of problem IV: ``None`` (no obstacle), ``"hole"`` (its ground
        face is cut out, bounded by the group ``obelisk``) or ``"bump"`` (the mesh covers
        it, refined there, and ``node_data["bed_offset"]`` [m] is the frustum's height
        above the bed; the face edges are mesh edges, so the offset is exact).
    verbose : let gmsh print its log.
    """
    if obelisk not in OBELISK_OPTIONS:
        raise ValueError(f"obelisk must be one of {OBELISK_OPTIONS}, got {obelisk!r}")
    size = DEFAULT_PLANE_SIZE if size is None else size
    source = f"plane problem {problem}, size={size} m, obelisk={obelisk}"
    return _chute(profile_for(problem), PLANE_HALF_WIDTH, size, obelisk, verbose, source)


def rectangle(
    lx: float,
    ly: float,
    size: float,
    x0: float = 0.0,
    y0: float = 0.0,
    slope_deg: float = 0.0,
    verbose: bool = False,
) -> RawMesh:
    """An unstructured rectangle [x0, x0+lx] × [y0, y0+ly] on the plane z = -x·tan(slope).

    Parameters
    ----------
    lx, ly : side lengths in plan view [m].
    size : target triangle edge length in plan view [m].
    x0, y0 : lower-left corner [m].
    slope_deg : inclination of the plane [degrees], descending towards +x.
    verbose : let gmsh print its log.

    Returns
    -------
    RawMesh with groups ``west, east, south, north``.
    """
    _check_size(size)
    with _gmsh.gmsh_session(verbose):
        loop, sides = _add_rectangle(x0, x0 + lx, y0, y0 + ly)
        surface = gmsh.model.geo.addPlaneSurface([loop])
        gmsh.model.geo.synchronize()
        for name in RECTANGLE_GROUPS:
            gmsh.model.addPhysicalGroup(1, [sides[name]], name=name)
        gmsh.model.addPhysicalGroup(2, [surface], name="domain")
        _gmsh.set_uniform_size(size)
        gmsh.model.mesh.generate(2)
        raw = _gmsh.extract_raw_mesh(f"rectangle({lx}x{ly} m, size={size}, slope={slope_deg}°)")
    raw.nodes[:, 2] = -raw.nodes[:, 0] * np.tan(np.radians(slope_deg))
    return raw


def _chute(
    profile: ChuteProfile,
    half_width: float,
    size: float,
    obelisk: str | None,
    verbose: bool,
    source: str,
) -> RawMesh:
    """Mesh s ∈ [0, CHUTE_LENGTH] × y ∈ [-half_width, half_width] and bend it onto the chute."""
    _check_size(size)
    with _gmsh.gmsh_session(verbose):
        surface = _add_chute_surface(half_width, PAPER_OBELISK if obelisk == "hole" else None)
        if obelisk == "bump":
            _embed_frustum_edges(PAPER_OBELISK, surface)
            fine, ramp = size * BUMP_REFINEMENT, size * RAMP_CELLS
            _gmsh.set_box_refinement(size, fine, PAPER_OBELISK.ground, ramp)
        else:
            _gmsh.set_uniform_size(size)
        gmsh.model.mesh.generate(2)
        flat = _gmsh.extract_raw_mesh(source)
    if obelisk == "bump":
        s, y = flat.nodes[:, 0], flat.nodes[:, 1]
        flat.node_data["bed_offset"] = PAPER_OBELISK.height_above(s, y)
    return map_to_chute(flat, profile)


def _add_chute_surface(half_width: float, hole: Frustum | None) -> int:
    """Add the (s, y) rectangle and its physical groups; cut out ``hole``'s ground face."""
    loop, sides = _add_rectangle(0.0, CHUTE_LENGTH, -half_width, half_width)
    curves = ([sides["west"]], [sides["east"]], [sides["south"], sides["north"]])
    groups = dict(zip(CHUTE_GROUPS, curves, strict=True))
    holes = []
    if hole is not None:
        hole_loop, hole_sides = _add_rectangle(*hole.ground)
        holes.append(hole_loop)
        groups[OBELISK_GROUP] = list(hole_sides.values())
    surface = gmsh.model.geo.addPlaneSurface([loop, *holes])
    gmsh.model.geo.synchronize()
    for name, curves in groups.items():
        gmsh.model.addPhysicalGroup(1, curves, name=name)
    gmsh.model.addPhysicalGroup(2, [surface], name="domain")
    return surface


def _add_rectangle(x_min: float, x_max: float, y_min: float, y_max: float) -> tuple[int, dict[str, int]]:
    """Add a rectangle to gmsh's geo kernel; return its curve loop and its sides by compass name."""
    corners = [(x_min, y_min), (x_max, y_min), (x_max, y_max), (x_min, y_max)]
    points = [gmsh.model.geo.addPoint(x, y, 0.0) for x, y in corners]
    lines = [gmsh.model.geo.addLine(points[k], points[(k + 1) % 4]) for k in range(4)]
    loop = gmsh.model.geo.addCurveLoop(lines)
    return loop, dict(zip(("south", "east", "north", "west"), lines, strict=True))


def _embed_frustum_edges(frustum: Frustum, surface: int) -> None:
    """Make the frustum's face edges mesh edges, so every triangle lies on one face.

    The offset is linear on each face, so the mesh's piecewise-linear interpolation of
    the node values then reproduces the frustum exactly.
    """
    ground = [gmsh.model.geo.addPoint(s, y, 0.0) for s, y in frustum.ground_corners()]
    top = [gmsh.model.geo.addPoint(s, y, 0.0) for s, y in frustum.top_corners()]
    lines = []
    for ring in (ground, top):
        lines += [gmsh.model.geo.addLine(ring[k], ring[(k + 1) % 4]) for k in range(4)]
    lines += [gmsh.model.geo.addLine(g, t) for g, t in zip(ground, top, strict=True)]
    gmsh.model.geo.synchronize()
    gmsh.model.mesh.embed(1, lines, 2, surface)


def _check_size(size: float) -> None:
    # Before gmsh sees it: a NaN size meshes for ever, an infinite one aborts gmsh.
    if not (size > 0.0 and np.isfinite(size)):
        raise ValueError(f"size (target edge length) must be a finite number > 0 m, got {size}")
