"""Run a case end to end: case -> mesh -> simulation -> result.nc (I/O lives here)."""

from __future__ import annotations

import time
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np
import xarray as xr

from unsgran import geometry
from unsgran.case import Case
from unsgran.errors import CaseError
from unsgran.initial import thickness_from_expression, to_bed_normal
from unsgran.io.meshfile import read_mesh, write_mesh
from unsgran.io.ugrid import build_dataset, write_result
from unsgran.mesh import Mesh, RawMesh, build_mesh
from unsgran.numerics.layout import C_GN
from unsgran.physics.model import IversonDenlinger, Model, SavageHutter, Switches
from unsgran.solver import Numerics, Record, Simulation
from unsgran.terrain import read_raster

MESH_BUILDERS = {"flume": geometry.flume, "plane": geometry.plane, "rectangle": geometry.rectangle}


@dataclass
class Prepared:
    """A case turned into a ready simulation with its initial state."""

    case: Case
    mesh: Mesh
    sim: Simulation
    output_times: np.ndarray
    initial_volume: float


def load_raw_mesh(case: Case) -> RawMesh:
    """Read ``[mesh] file``, building it first from ``[mesh] build`` if it is missing."""
    spec = case["mesh"]
    path = case.path(spec["file"])
    if not path.exists() and "build" in spec:
        build = dict(spec["build"])
        kind = build.pop("kind", None)
        if kind not in MESH_BUILDERS:
            raise CaseError(
                f"{case.source}: [mesh] build.kind = {kind!r}; choose from {sorted(MESH_BUILDERS)}"
            )
        try:
            raw = MESH_BUILDERS[kind](**build)
        except TypeError as err:
            raise CaseError(f"{case.source}: [mesh] build: {err}") from None
        path.parent.mkdir(parents=True, exist_ok=True)
        write_mesh(raw, path)
    return read_mesh(path)


def apply_dem(case: Case, raw: RawMesh) -> RawMesh:
    """Replace node z by the DEM sampled (bilinearly) at the nodes, if a DEM is given."""
    dem = case["terrain"].get("dem")
    if dem is None:
        return raw
    raster = read_raster(case.path(dem))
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
    else:
        raster = read_raster(case.path(rel["raster"]))
        c = mesh.cell_centroid
        h = np.maximum(raster.sample(c[:, 0], c[:, 1], "cell centroid"), 0.0)
    return to_bed_normal(mesh, h, rel["thickness"])


def model_of(case: Case) -> Model:
    """The physics of a case: material (with its preset resolved), switches and gravity."""
    mat = case["material"]
    common = dict(
        phi_bed_deg=mat["phi_bed"], phi_int_deg=mat["phi_int"], earth_pressure=mat["earth_pressure"],
        density=mat["density"],
    )  # fmt: skip
    if mat["model"] == "iverson-denlinger":
        ratio = mat["pore_pressure_ratio"]
        material = IversonDenlinger(
            **common, fluid_fraction=mat["fluid_fraction"], fluid_viscosity=mat["fluid_viscosity"],
            solid_density=mat["solid_density"], fluid_density=mat["fluid_density"],
            diffusivity=mat["diffusivity"], pore_pressure_ratio=0.0 if isinstance(ratio, str) else ratio,
            pore_pressure_transport=mat["pore_pressure_transport"],
            max_pore_pressure_ratio=mat["max_pore_pressure_ratio"],
        )  # fmt: skip
    else:
        material = SavageHutter(**common)
    phys = case["physics"]
    switches = Switches(**{f.name: phys[f.name] for f in fields(Switches)})
    return Model(material, gravity=phys["gravity"], switches=switches)


def numerics_of(case: Case) -> Numerics:
    n = case["numerics"]
    return Numerics(
        scheme=n["scheme"], riemann=n["riemann"], order=n["order"], cfl=n["cfl"],
        h_dry=n["h_dry"], rest_speed=n["rest_speed"],
    )  # fmt: skip


def output_times(case: Case) -> np.ndarray:
    t = case["time"]
    n = int(np.floor(t["end"] / t["output_interval"] + 1e-9))
    times = np.arange(n + 1) * t["output_interval"]
    if t["end"] - times[-1] > 1e-9 * t["end"]:
        times = np.append(times, t["end"])
    return times


def prepare(case: Case | str | Path) -> Prepared:
    """Load everything a case names and set up its simulation (kernels compiled)."""
    if not isinstance(case, Case):
        case = Case.load(case)
    mesh = build_mesh(apply_dem(case, load_raw_mesh(case)))
    sim = Simulation(mesh, model_of(case), numerics_of(case), case["boundaries"])
    h0 = initial_thickness(case, mesh)
    ratio = case["material"].get("pore_pressure_ratio")
    if isinstance(ratio, str):  # a raster of the initial pore-pressure ratio
        c = mesh.cell_centroid
        ratio = np.clip(read_raster(case.path(ratio)).sample(c[:, 0], c[:, 1], "cell centroid"), 0.0, None)
    sim.set_state(h0, pore_pressure_ratio=ratio)
    return Prepared(case, mesh, sim, output_times(case), sim.volume())


def result_dataset(p: Prepared, rec: Record) -> xr.Dataset:
    """The result file's dataset for a finished (or interrupted) run."""
    mesh, sim = p.mesh, p.sim
    volume = np.array(rec.volume)
    outflow = np.array(rec.outflow)
    budget = volume[-1] + outflow[-1] - p.initial_volume
    attrs = {
        "case": p.case.to_toml(),
        "case_file": str(p.case.source),
        "mesh_file": mesh.source,
        "scheme": sim.numerics.scheme,
        "riemann_solver": sim.numerics.riemann,
        "steps": sim.steps,
        "solver_wall_time_s": sim.wall_time,
        "end_time_s": sim.time,
        "initial_volume_m3": p.initial_volume,
        "relative_volume_error": budget / p.initial_volume if p.initial_volume > 0 else 0.0,
        "drain_events": sim.drain_events,
        "at_rest": int(sim.at_rest()),
    }
    bed = mesh.nodes[:, 2] + mesh.node_bed_offset * _node_normal_z(mesh)
    return build_dataset(
        nodes=mesh.nodes,
        triangles=mesh.triangles,
        face_centroids=mesh.cell_centroid,
        bed_elevation=bed,
        times=np.array(rec.times),
        h=np.array(rec.h),
        velocity=np.array(rec.velocity),
        h_max=sim.h_max,
        speed_max=sim.speed_max,
        volume=volume,
        attrs=attrs,
        extra_time_vars={"outflow_volume": (outflow, "m3", "cumulative volume left through open boundaries")},
        extra_face_vars=_pore_fields(p, rec),
    )


def _pore_fields(p: Prepared, rec: Record) -> dict:
    """pore_pressure_ratio and pore_pressure face variables (saturated models only)."""
    model = p.sim.model
    if not isinstance(model.material, IversonDenlinger):
        return {}
    gn = p.sim.cgeo[:, C_GN]
    pairs = [model.pore_pressure(h, hp, gn) for h, hp in zip(rec.h, rec.hp, strict=True)]
    return {
        "pore_pressure_ratio": (
            np.array([a for a, _ in pairs]),
            "1",
            "basal pore pressure / basal normal stress",
        ),
        "pore_pressure": (np.array([b for _, b in pairs]), "Pa", "basal pore-fluid pressure p_b"),
    }


def _node_normal_z(mesh: Mesh) -> np.ndarray:
    from unsgran.mesh.geometry import node_normals

    return node_normals(mesh.n_node, mesh.triangles, mesh.cell_normal, mesh.cell_area)[:, 2]


def run(
    case: Case | str | Path,
    out_dir: str | Path | None = None,
    progress: bool | None = None,
    write: bool = True,
) -> xr.Dataset:
    """Run a case and return its result dataset (the content of ``result.nc``).

    Parameters
    ----------
    case : a :class:`Case` or the path of a case TOML file.
    out_dir : folder for ``result.nc`` (created); default ``out/<case name>``.
    progress : show a progress bar (default: when stderr is a terminal).
    write : write ``result.nc`` (atomically: it appears complete or not at all).
    """
    p = prepare(case)
    t0 = time.perf_counter()
    rec = p.sim.run(p.output_times, stop_at_rest=p.case["time"]["stop_at_rest"], progress=progress)
    ds = result_dataset(p, rec)
    ds.attrs["total_wall_time_s"] = time.perf_counter() - t0
    if write:
        folder = Path(out_dir) if out_dir is not None else Path("out") / p.case.name
        folder.mkdir(parents=True, exist_ok=True)
        write_result(ds, folder / "result.nc")
    return ds
