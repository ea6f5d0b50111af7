"""Terrain meshes from files: the DEM, the polygons, a path line and an earlier run.

:func:`terrain_mesh_from_files` is ``unsgran mesh --dem`` and ``[mesh] build = {kind =
"dem", ...}``: it reads the DEM (taking the release polygons' CRS when the DEM has none),
the outline (a polygon file, or ``"valid-data"``: the DEM's data area), the release,
obstacles and open stretches, turns a path line and the footprint of an earlier run into
size zones (:class:`unsgran.geometry.sizing.Zone`), and meshes with
:func:`unsgran.geometry.terrain.dem_mesh`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import shapely

from unsgran.geometry.sizing import DEFAULT_MAX_ELEMENTS, Zone
from unsgran.geometry.terrain import SizeSpec, TerrainMesh, dem_mesh
from unsgran.terrain.outline import VALID_DATA

#: Default margins [m] around a path line and a footprint, in units of their edge length.
PATH_MARGIN_SIZES = 5.0
FOOTPRINT_MARGIN_SIZES = 5.0


@dataclass(frozen=True)
class Refinements:
    """Refinement by distance to a path line and to the footprint of an earlier run.

    path, path_size, path_margin : a line file (GeoJSON, shapefile, GeoPackage); edge
        length [m] within ``path_margin`` [m] of it (default 5 x path_size).
    footprint, footprint_size, footprint_margin, footprint_threshold : a result.nc; edge
        length [m] where its ``h_max`` reached ``footprint_threshold`` [m] (default: the
        run's hazard threshold) and up to ``footprint_margin`` [m] beyond (default
        5 x footprint_size).

    Both grow back to the background size over ``SizeSpec.refine_distance``.
    """

    path: Path | None = None
    path_size: float | None = None
    path_margin: float | None = None
    footprint: Path | None = None
    footprint_size: float | None = None
    footprint_margin: float | None = None
    footprint_threshold: float | None = None

    def check(self, names: dict[str, str]) -> None:
        """Raise ValueError when a file and its size come alone; ``names`` spells the options."""
        for file_key, size_key, extra in (
            ("path", "path_size", ("path_margin",)),
            ("footprint", "footprint_size", ("footprint_margin", "footprint_threshold")),
        ):
            has_file, has_size = getattr(self, file_key) is not None, getattr(self, size_key) is not None
            if has_file != has_size:
                given, missing = (file_key, size_key) if has_file else (size_key, file_key)
                raise ValueError(f"{names[given]} needs {names[missing]}")
            if not has_file and (stray := [names[k] for k in extra if getattr(self, k) is not None]):
                raise ValueError(f"{', '.join(stray)} need {names[file_key]}")

    def zones(self, crs_wkt: str | None, ramp: float | None, log: Callable[[str], None] | None) -> tuple:
        """The size zones, in the DEM's CRS."""
        from unsgran.geometry.footprint import read_footprint
        from unsgran.terrain.polygons import read_features

        zones = []
        if self.path is not None:
            line = shapely.union_all(read_features(self.path, crs_wkt, "path line", lines=True).geometries)
            margin = self.path_margin if self.path_margin is not None else PATH_MARGIN_SIZES * self.path_size
            zones.append(Zone(line, self.path_size, margin, ramp, f"path {self.path}"))
        if self.footprint is not None:
            area, threshold = read_footprint(self.footprint, crs_wkt, self.footprint_threshold)
            margin = (
                self.footprint_margin
                if self.footprint_margin is not None
                else FOOTPRINT_MARGIN_SIZES * self.footprint_size
            )
            if log is not None:
                log(
                    f"footprint of {self.footprint}: {area.area / 1e6:.4g} km^2 where h_max >= "
                    f"{threshold:g} m, refined to {self.footprint_size:g} m up to {margin:g} m beyond"
                )
            zones.append(Zone(area, self.footprint_size, margin, ramp, f"footprint {self.footprint}"))
        return tuple(zones)


def terrain_mesh_from_files(
    dem: str | Path,
    outline: str | Path,
    spec: SizeSpec,
    release: str | Path | None = None,
    obstacles: list[str | Path] | tuple[str | Path, ...] = (),
    open_boundary: str | Path | None = None,
    crs: str | None = None,
    reproject: bool | str = False,
    option: str = "--reproject",
    verbose: bool = False,
    *,
    outline_margin: float | None = None,
    refinements: Refinements | None = None,
    max_elements: int | None = DEFAULT_MAX_ELEMENTS,
    log: Callable[[str], None] | None = None,
    inflow_boundary: str | Path | None = None,
) -> TerrainMesh:
    """:func:`dem_mesh` from files: a DEM raster and vector files of the polygons.

    The DEM gets a projected CRS first (``crs`` declares one for files without, or
    ``"local"``; ``reproject`` warps a geographic one, see
    :func:`unsgran.terrain.crs.resolve_raster_crs`; without either, a DEM without a CRS
    takes the release file's); the polygons are read in any ring orientation and
    reprojected to it. ``outline = "valid-data"`` meshes the DEM's data area, shrunk by
    ``outline_margin`` [m] (:func:`unsgran.terrain.outline.valid_data_outline`).
    ``log`` receives one line per note (the outline, the footprint, the CRS, the
    estimated triangle count).
    """
    from unsgran.terrain.dem import load_dem
    from unsgran.terrain.outline import valid_data_outline
    from unsgran.terrain.polygons import read_features, read_outline, read_polygon

    raster = load_dem(dem, crs, reproject, option, crs_from=release)
    run_crs = raster.crs_wkt
    if run_crs is None and log is not None:
        log(
            f"{raster.source}: local coordinates in metres (crs = 'local'): the mesh and outputs carry no CRS"
        )
    if str(outline) == VALID_DATA:
        outline_polygon, note = valid_data_outline(raster, spec.size, outline_margin or 0.0)
        if log is not None:
            log(note)
    else:
        if outline_margin is not None:
            raise ValueError("an outline margin applies to outline = 'valid-data' only")
        outline_polygon = read_outline(outline, run_crs)
    release_area = read_polygon(release, run_crs, "release polygon") if release is not None else None
    if str(outline) == VALID_DATA and release_area is not None:
        _check_release_in_valid_data(release_area, outline_polygon, release)
    obstacle_polygons = [p for path in obstacles for p in read_features(path, run_crs, "obstacle").polygons()]
    open_geometry = (
        shapely.union_all(read_features(open_boundary, run_crs, "open boundary", lines=True).geometries)
        if open_boundary is not None
        else None
    )
    inflow_geometry = (
        shapely.union_all(read_features(inflow_boundary, run_crs, "inflow boundary", lines=True).geometries)
        if inflow_boundary is not None
        else None
    )
    if refinements is not None:
        zones = refinements.zones(run_crs, spec.refine_distance, log)
        spec = dataclasses.replace(spec, zones=spec.zones + zones)
    return dem_mesh(
        raster,
        outline_polygon,
        spec,
        release_area,
        obstacle_polygons,
        open_geometry,
        verbose,
        max_elements=max_elements,
        log=log,
        inflow_boundary=inflow_geometry,
    )


def _check_release_in_valid_data(release_area, outline_polygon, release) -> None:
    from unsgran.errors import MeshError

    outside = release_area.difference(outline_polygon).area
    if outside > 1e-9 * release_area.area:
        raise MeshError(
            f"{release}: {outside / release_area.area:.1%} of the release polygons lie outside the "
            "valid-data outline; lower the outline margin (outline_margin, --outline-margin) or fill the "
            "DEM's no-data cells near the release"
        )


def write_terrain_mesh(mesh: TerrainMesh, path: str | Path) -> Path:
    """Write the mesh as .msh and its CRS as ``MESH.msh.prj``; neither is left half-written.

    If the sidecar cannot be written, the new .msh is removed again. A mesh without a CRS
    (``crs = "local"``) has no sidecar.
    """
    from unsgran.io.atomic import write_text_atomic
    from unsgran.io.meshfile import write_mesh
    from unsgran.terrain.dem import crs_sidecar

    path = write_mesh(mesh.raw, path)
    try:
        if mesh.crs_wkt is not None:
            write_text_atomic(crs_sidecar(path), mesh.crs_wkt + "\n")
        else:
            crs_sidecar(path).unlink(missing_ok=True)
    except BaseException:
        path.unlink(missing_ok=True)
        raise
    return path


# ``[mesh] build = { kind = "dem", ... }`` keys -> SizeSpec fields (sizes), Refinements
# fields, or other arguments of terrain_mesh_from_files.
CASE_SIZE_KEYS = {
    "size": "size",
    "refine_release": "refine_release",
    "refine_distance": "refine_distance",
    "steep_angle": "steep_angle_deg",
    "steep_size": "steep_size",
    "max_turn": "max_turn_deg",
}
CASE_REFINEMENT_KEYS = {
    "refine_path": "path_size",
    "path_margin": "path_margin",
    "refine_footprint": "footprint_size",
    "footprint_margin": "footprint_margin",
    "footprint_threshold": "footprint_threshold",
}
CASE_FILE_KEYS = ("outline", "release", "obstacles", "open", "inflow", "path", "footprint")
CASE_OTHER_KEYS = ("outline_margin", "max_elements")
#: How the case spells the Refinements fields, for messages.
CASE_NAMES = {
    "path": "path",
    "path_size": "refine_path",
    "path_margin": "path_margin",
    "footprint": "footprint",
    "footprint_size": "refine_footprint",
    "footprint_margin": "footprint_margin",
    "footprint_threshold": "footprint_threshold",
}


def build_case_terrain_mesh(case, build: dict, path: Path) -> Path:
    """Build ``[mesh] file`` from ``[mesh] build = {kind = "dem", outline = ..., size = ...}``.

    The DEM and its CRS options come from ``[terrain]``; ``release`` defaults to
    ``[release] polygon`` (refined with ``refine_release``); ``obstacles`` is a file or a
    list of files; ``outline = "valid-data"`` meshes the DEM's data area. Writes the .msh
    and its .prj sidecar.
    """
    from unsgran.errors import CaseError

    where = f"{case.source}: [mesh] build (kind = 'dem')"
    terrain = case["terrain"]
    if "dem" not in terrain:
        raise CaseError(f"{where} needs [terrain] dem, the DEM to mesh")
    known = sorted([*CASE_SIZE_KEYS, *CASE_REFINEMENT_KEYS, *CASE_FILE_KEYS, *CASE_OTHER_KEYS])
    unknown = sorted(set(build) - set(known))
    if unknown:
        raise CaseError(f"{where}: unknown key(s) {unknown}; known: {known}")
    for key in ("outline", "size"):
        if key not in build:
            raise CaseError(f"{where} needs {key!r}")
    for key in (*CASE_SIZE_KEYS, *CASE_REFINEMENT_KEYS, "outline_margin"):
        value = build.get(key, 0.0)
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise CaseError(f"{where}: {key} = {value!r}; expected a number [m]")
    try:
        spec = SizeSpec(**{field: float(build[key]) for key, field in CASE_SIZE_KEYS.items() if key in build})
        numbers = {f: float(build[k]) for k, f in CASE_REFINEMENT_KEYS.items() if k in build}
        refinements = Refinements(
            path=case.path(build["path"]) if "path" in build else None,
            footprint=case.path(build["footprint"]) if "footprint" in build else None,
            **numbers,
        )
        refinements.check(CASE_NAMES)
        margin = float(build["outline_margin"]) if "outline_margin" in build else None
        max_elements = _max_elements(build.get("max_elements", DEFAULT_MAX_ELEMENTS))
    except (TypeError, ValueError) as err:
        raise CaseError(f"{where}: {err}") from None
    outline = build["outline"]
    if margin is not None and outline != VALID_DATA:
        raise CaseError(f"{where}: outline_margin applies to outline = '{VALID_DATA}' only; remove it")
    release = build.get("release", case["release"].get("polygon"))
    obstacles = build.get("obstacles", [])
    obstacles = [obstacles] if isinstance(obstacles, str) else list(obstacles)
    mesh = terrain_mesh_from_files(
        case.path(terrain["dem"]),
        outline if outline == VALID_DATA else case.path(outline),
        spec,
        release=case.path(release) if release else None,
        obstacles=[case.path(o) for o in obstacles],
        open_boundary=case.path(build["open"]) if "open" in build else None,
        inflow_boundary=case.path(build["inflow"]) if "inflow" in build else None,
        crs=terrain.get("crs"),
        reproject=terrain.get("reproject", False),
        option="[terrain] reproject",
        outline_margin=margin,
        refinements=refinements,
        max_elements=max_elements,
        log=_log_line,
    )
    path.parent.mkdir(parents=True, exist_ok=True)
    return write_terrain_mesh(mesh, path)


def _max_elements(value) -> int:
    if isinstance(value, bool) or not isinstance(value, int | float) or value != int(value) or value < 1:
        raise ValueError(f"max_elements = {value!r}; expected a whole number >= 1 (the triangle limit)")
    return int(value)


def _log_line(text: str) -> None:
    """A case's mesh build says what it does on stderr (stdout may carry a result)."""
    import sys

    print(f"unsgran mesh: {text}", file=sys.stderr, flush=True)
