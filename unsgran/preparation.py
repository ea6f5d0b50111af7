"""A case made ready to run: its mesh (read, or built and written), terrain, model,
numerics, boundaries, initial state and output times."""

from __future__ import annotations

import time
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from unsgran import geometry
from unsgran.case import MATERIAL_FIELDS, Case
from unsgran.errors import CaseError, CheckpointError
from unsgran.geometry.limits import check_build
from unsgran.hydrograph import read_hydrograph
from unsgran.initial import thickness_from_expression, to_bed_normal
from unsgran.io.meshfile import read_mesh, write_mesh
from unsgran.mesh import Mesh, RawMesh, build_mesh
from unsgran.paths import check_mesh_target
from unsgran.physics.entrainment import law_from_keys
from unsgran.physics.model import MODELS, Model, Switches
from unsgran.physics.rheology import DEFAULT_RHEOLOGY, rheology_from_keys
from unsgran.solver import Numerics, Simulation
from unsgran.terrain import read_raster
from unsgran.terrain.dem import case_crs_wkt, case_dem
from unsgran.validate import check_boundaries, check_input_files, check_outputs, check_release

# xarray, gmsh, shapely and the exporters are imported where they are used, so that a run
# reaches its first time step without paying for them (benchmarks/startup.py).

MESH_BUILDERS = ("flume", "plane", "rectangle")  # gmsh builders of unsgran.geometry (imported on use)


@dataclass
class Prepared:
    """A case turned into a ready simulation with its initial state."""

    case: Case
    mesh: Mesh
    sim: Simulation
    output_times: np.ndarray
    initial_volume: float
    #: Wall time [s] of setting up the solver: Numba compilation of the kernels (or loading
    #: them from the cache) and one warm-up call of each (:class:`Simulation` does it).
    compile_time: float = 0.0


def load_raw_mesh(case: Case, allow_outside: bool = True, out_dir: str | Path | None = None) -> RawMesh:
    """Read ``[mesh] file``, building it first from ``[mesh] build`` if it is missing.

    The build parameters are checked (and the mesh's cost estimated) before gmsh sees
    them; without ``allow_outside`` the file may be written only inside the case's folder,
    ``out_dir`` or the current folder (:mod:`unsgran.paths`).
    """
    spec = case["mesh"]
    path = case.path(spec["file"])
    if not path.exists() and "build" in spec:
        build = dict(spec["build"])
        kind = build.pop("kind", None)
        where = f"{case.source}: [mesh] build"
        if kind not in (*MESH_BUILDERS, "dem"):
            raise CaseError(
                f"{case.source}: [mesh] build.kind = {kind!r}; choose from {sorted([*MESH_BUILDERS, 'dem'])}"
            )
        check_build(kind, build, where)
        check_mesh_target(case, out_dir, allow_outside)
        if kind == "dem":  # real terrain from [terrain] dem and polygons (also writes MESH.msh.prj)
            from unsgran.geometry.terrain import build_case_terrain_mesh

            build_case_terrain_mesh(case, build, path)
            return read_mesh(path)
        build.pop("max_elements", None)  # the limit, checked above: no argument of the builder
        try:
            raw = getattr(geometry, kind)(**build)
        except (TypeError, ValueError) as err:
            raise CaseError(f"{where}: {err}") from None
        path.parent.mkdir(parents=True, exist_ok=True)
        write_mesh(raw, path)
    return read_mesh(path)


def apply_dem(case: Case, raw: RawMesh) -> RawMesh:
    """Replace node z by the DEM sampled (bilinearly) at the nodes, if a DEM is given."""
    case_crs_wkt(case, raw.source)  # check the CRS options before anything runs
    raster = case_dem(case)  # in a projected CRS (reprojected on request)
    if raster is None:
        return raw
    z = raster.sample(raw.nodes[:, 0], raw.nodes[:, 1], "mesh node")
    nodes = np.column_stack([raw.nodes[:, 0], raw.nodes[:, 1], z])
    return RawMesh(
        nodes,
        raw.triangles,
        raw.boundary_edges,
        raw.boundary_tags,
        raw.boundary_names,
        raw.node_data,
        raw.source,
    )


def initial_thickness(case: Case, mesh: Mesh) -> np.ndarray:
    """Bed-normal initial thickness per cell [m] from ``[release]``."""
    rel = case["release"]
    if "expression" in rel:
        h = thickness_from_expression(mesh, rel["expression"], f"{case.source}: [release] expression")
    elif "polygon" in rel:
        from unsgran.terrain.release import case_polygon_release

        h = case_polygon_release(case, mesh)
    else:
        raster = read_raster(case.path(rel["raster"]))
        c = mesh.cell_centroid
        h = np.maximum(raster.sample(c[:, 0], c[:, 1], "cell centroid"), 0.0)
    return to_bed_normal(mesh, h, rel["thickness"])


def model_of(case: Case) -> Model:
    """The physics of a case: material (with its preset resolved), switches and gravity."""
    mat = case["material"]
    cls = MODELS[mat["model"]]
    own = {f.name for f in fields(cls)}
    values = {name: mat[key] for key, name in MATERIAL_FIELDS.items() if name in own}
    if isinstance(values.get("pore_pressure_ratio"), str):  # a raster: set per cell (set_state)
        values["pore_pressure_ratio"] = 0.0
    rheology = rheology_from_keys(mat.get("rheology", DEFAULT_RHEOLOGY), mat, mat["phi_bed"])
    material = cls(**values, rheology=rheology)
    phys = case["physics"]
    switches = Switches(**{f.name: phys.get(f.name, f.default) for f in fields(Switches)})
    ent = case["entrainment"]
    law = law_from_keys(ent["law"], ent, str(case.source)) if "law" in ent else None
    return Model(material, gravity=phys["gravity"], switches=switches, entrainment=law)


def boundaries_of(case: Case) -> dict[str, object]:
    """``[boundaries]`` for the Simulation: kinds by group, each hydrograph read (its path
    relative to the case file's folder)."""
    out: dict[str, object] = {}
    for group, value in case["boundaries"].items():
        if isinstance(value, dict) and "hydrograph" in value:
            where = f"{case.source}: [boundaries] {group}"
            value = {**value, "hydrograph": read_hydrograph(case.path(value["hydrograph"]), where)}
        out[group] = value
    return out


def numerics_of(case: Case) -> Numerics:
    """``[numerics]``: its keys are the fields of :class:`Numerics`."""
    return Numerics(**case["numerics"])


def output_times(case: Case) -> np.ndarray:
    """Output times [s]: ``[time] output_times`` (with 0 and end), else every output_interval."""
    t = case["time"]
    if "output_times" in t:
        return np.unique(np.array([0.0, *t["output_times"], t["end"]], dtype=float))
    n = int(np.floor(t["end"] / t["output_interval"] + 1e-9))
    times = np.arange(n + 1) * t["output_interval"]
    if t["end"] - times[-1] > 1e-9 * t["end"]:
        times = np.append(times, t["end"])
    return times


def prepare(
    case: Case | str | Path,
    allow_outside: bool = True,
    out_dir: str | Path | None = None,
    build_missing: bool = True,
) -> Prepared:
    """Load everything a case names and set up its simulation (kernels compiled).

    Every input check (files, mesh, boundary groups, release, rasters) runs before the
    kernels are compiled, so that ``unsgran check`` reports a bad input at once.
    ``allow_outside`` (False from ``unsgran check``) lets a ``[mesh] build`` write outside
    the case's folder, ``out_dir`` and the current folder (see :mod:`unsgran.paths`);
    without ``build_missing`` (a resumed run, whose case comes from a checkpoint) a
    missing mesh file is an error, not built.
    """
    if not isinstance(case, Case):
        case = Case.load(case)
    check_input_files(case)
    if not build_missing and not case.path(case["mesh"]["file"]).is_file():
        raise CheckpointError(
            f"{case.source}: [mesh] file {case.path(case['mesh']['file'])} of the run to resume is gone; "
            "restore it (a resumed run builds no mesh), or start afresh without --resume"
        )
    raw = load_raw_mesh(case, allow_outside=allow_outside, out_dir=out_dir)
    # Renumbered for memory locality ([mesh] reorder): the solver works in that numbering,
    # every output converts back to the file's (result_dataset, io.checkpoint, diagnose).
    mesh = build_mesh(apply_dem(case, raw), reorder=case["mesh"]["reorder"])
    check_boundaries(case, mesh)
    check_outputs(case, mesh)
    h0 = initial_thickness(case, mesh)
    check_release(case, mesh, h0)
    ratio = case["material"].get("pore_pressure_ratio")
    if isinstance(ratio, str):  # a raster of the initial pore-pressure ratio
        c = mesh.cell_centroid
        ratio = np.clip(read_raster(case.path(ratio)).sample(c[:, 0], c[:, 1], "cell centroid"), 0.0, None)
    depth = erodible_depth(case, mesh) if "law" in case["entrainment"] else None
    boundaries = boundaries_of(case)
    started = time.perf_counter()  # every input is checked: now compile the kernels
    sim = Simulation(mesh, model_of(case), numerics_of(case), boundaries)
    compile_time = time.perf_counter() - started
    sim.set_state(h0, pore_pressure_ratio=ratio)
    if sim.entraining:
        sim.set_erodible(depth)
    return Prepared(case, mesh, sim, output_times(case), sim.volume(), compile_time)


def erodible_depth(case: Case, mesh: Mesh) -> np.ndarray | float:
    """``[entrainment] erodible_depth`` [m]: a number, or a raster sampled at cell centroids
    (negative or no-data values are not erodible)."""
    depth = case["entrainment"]["erodible_depth"]
    if not isinstance(depth, str):
        return depth
    c = mesh.cell_centroid
    values = read_raster(case.path(depth)).sample(c[:, 0], c[:, 1], "cell centroid")
    return np.clip(np.nan_to_num(values, nan=0.0), 0.0, None)
