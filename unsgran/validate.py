"""Checks of a case against the files and the mesh it names, before anything is computed.

:mod:`unsgran.case` checks the case file on its own (keys, types, ranges); these checks
need the file system or the mesh, and run in :func:`unsgran.runner.prepare` (so in
``unsgran check`` as well). Every error names the case file, the key, what was expected
and the fix.
"""

from __future__ import annotations

from unsgran.case import Case
from unsgran.errors import CaseError
from unsgran.mesh import Mesh

#: Case keys that name an input file: (section, key, what the file is).
FILE_KEYS = (
    ("terrain", "dem", "DEM raster"),
    ("release", "raster", "release thickness raster"),
    ("release", "polygon", "release polygon file"),
    ("material", "pore_pressure_ratio", "pore-pressure ratio raster"),
)


def check_input_files(case: Case) -> None:
    """Every file the case names exists (the mesh only when it is not to be built)."""
    mesh = case["mesh"]
    keys = list(FILE_KEYS)
    if "build" not in mesh:
        keys.insert(0, ("mesh", "file", "mesh file"))
    for section, key, what in keys:
        value = case[section].get(key)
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
