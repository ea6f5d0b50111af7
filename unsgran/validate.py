"""Checks of a case against the files and the mesh it names, before anything is computed.

:mod:`unsgran.case` checks the case file on its own (keys, types, ranges); these checks
need the file system or the mesh, and run in :func:`unsgran.preparation.prepare` (so in
``unsgran check`` as well). Every error names the case file, the key, what was expected
and the fix.
"""

from __future__ import annotations

import numpy as np

from unsgran._extras import require_extra
from unsgran.case import Case
from unsgran.errors import CaseError
from unsgran.mesh import Mesh

#: Thickest release accepted [m]: the largest landslides are a few hundred metres thick.
MAX_RELEASE_THICKNESS = 10_000.0

#: Case keys that name an input file: (section, key, what the file is).
FILE_KEYS = (
    ("terrain", "dem", "DEM raster"),
    ("release", "raster", "release thickness raster"),
    ("release", "polygon", "release polygon file"),
    ("material", "pore_pressure_ratio", "pore-pressure ratio raster"),
    ("entrainment", "erodible_depth", "erodible depth raster"),
)


def check_extras(case: Case) -> None:
    """The optional packages the case needs are installed: the terrain extra for DEMs,
    CRSs, raster and polygon inputs, terrain meshes and hazard rasters, the render extra
    for ``[output] render`` (a :class:`~unsgran.errors.MissingExtra` before any work)."""
    given = {key: case["terrain"].get(key) for key in ("dem", "crs")}
    terrain = [f"[terrain] {k}" for k, value in given.items() if value and value.strip().lower() != "local"]
    terrain += [
        f"[{section}] {key}" for section, key, _ in FILE_KEYS[1:] if isinstance(case[section].get(key), str)
    ]
    if case["mesh"].get("build", {}).get("kind") == "dem":
        terrain.append("[mesh] build kind = 'dem'")
    if case["output"]["rasters"]:
        terrain.append("[output] rasters")
    if terrain:
        require_extra("terrain", f"{case.source}: {', '.join(terrain)}")
    if case["output"]["render"]:
        require_extra("render", f"{case.source}: [output] render")


def check_input_files(case: Case) -> None:
    """Every file the case names exists (the mesh only when it is not to be built), and the
    extras that read them are installed (:func:`check_extras`)."""
    check_extras(case)
    mesh = case["mesh"]
    keys = list(FILE_KEYS)
    if "build" not in mesh:
        keys.insert(0, ("mesh", "file", "mesh file"))
    found = [(section, key, what, case[section].get(key)) for section, key, what in keys]
    found += [
        ("boundaries", f"{group}.hydrograph", "hydrograph", table["hydrograph"])
        for group, table in case["boundaries"].items()
        if isinstance(table, dict) and "hydrograph" in table
    ]
    for section, key, what, value in found:
        if not isinstance(value, str):  # absent, or a number (pore_pressure_ratio)
            continue
        path = case.path(value)
        if not path.is_file():
            hint = (
                " or add [mesh] build = { kind = ... } to build it when it is missing"
                if (section, key) == ("mesh", "file")
                else ""
            )
            state = "is a folder, not a file" if path.is_dir() else "does not exist"
            raise CaseError(
                f"{case.source}: [{section}] {key} = {value!r}: the {what} {path} {state}; paths are "
                f"relative to the case file's folder {case.base_dir} — fix the path{hint}"
            )


def check_boundaries(case: Case, mesh: Mesh) -> None:
    """``[boundaries]`` names only boundary groups the mesh has."""
    unknown = sorted(set(case["boundaries"]) - set(mesh.group_names))
    if unknown:
        raise CaseError(
            f"{case.source}: [boundaries] names {unknown}, but the mesh {mesh.source} has the boundary "
            f"groups {list(mesh.group_names)}; use those names (groups not named are walls), or tag "
            "the boundary curves with physical groups of those names in gmsh"
        )


def check_release(case: Case, mesh: Mesh, h0: np.ndarray) -> None:
    """The release puts some material on the mesh, and no absurdly thick layer.

    ``h0`` : initial bed-normal thickness per cell [m]. A zero volume means the release
    lies outside the mesh (another CRS, a typo in a coordinate) or is negative everywhere:
    the run would end at once "at rest", which is never what was meant. A case with an
    inflow boundary may release nothing (the material comes in through it).
    """
    rel = case["release"]
    key = next(k for k in ("expression", "raster", "polygon") if k in rel)
    what = f"{case.source}: [release] {key} = {rel[key]!r}"
    volume = float(np.dot(h0, mesh.cell_area))
    fed = any(isinstance(b, dict) and b["kind"] == "inflow" for b in case["boundaries"].values())
    if not volume > 0.0 and not (fed and volume == 0.0):
        lo, hi = mesh.nodes.min(axis=0), mesh.nodes.max(axis=0)
        raise CaseError(
            f"{what} puts no material on the mesh (initial volume {volume:g} m^3): the release lies "
            f"outside the mesh (x {lo[0]:.6g}..{hi[0]:.6g}, y {lo[1]:.6g}..{hi[1]:.6g}, z {lo[2]:.6g}.."
            f"{hi[2]:.6g} m) or is <= 0 everywhere — check its coordinates and CRS"
        )
    top = float(np.max(h0))
    if not top <= MAX_RELEASE_THICKNESS:
        cell = int(np.argmax(mesh.cells_in_file_order(h0)))  # the mesh file's id
        centroid = mesh.cells_in_file_order(mesh.cell_centroid)[cell]
        raise CaseError(
            f"{what} is {top:.4g} m thick at cell {cell} {centroid.round(3).tolist()}; "
            f"expected at most {MAX_RELEASE_THICKNESS:g} m — check the units (metres) of the release"
        )


def check_outputs(case: Case, mesh: Mesh) -> None:
    """``[output]`` asks for nothing the end of the run could not make: the raster grid of a
    ``raster_cell_size`` [m] over the mesh fits in memory (render_times are checked
    against [time] end with the case itself)."""
    out = case["output"]
    size = out.get("raster_cell_size")
    if out["rasters"] and size is not None and "dem" not in case["terrain"]:
        from unsgran.io.export_raster import check_grid_size

        extent = mesh.nodes.max(axis=0) - mesh.nodes.min(axis=0)
        try:
            check_grid_size(max(1.0, extent[0] / size), max(1.0, extent[1] / size), size)
        except CaseError as err:
            raise CaseError(f"{case.source}: {err}") from None
