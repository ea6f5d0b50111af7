"""The result dataset of a run (result.nc): the recorded fields and series of a
prepared run, with its attributes."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from unsgran.layout import C_GN
from unsgran.mesh import Mesh
from unsgran.physics.model import IversonDenlinger
from unsgran.preparation import Prepared
from unsgran.solver import Record
from unsgran.terrain.dem import case_crs_wkt, terrain_attrs

if TYPE_CHECKING:
    import xarray as xr


def result_dataset(p: Prepared, rec: Record) -> xr.Dataset:
    """The result file's dataset for a finished (or interrupted) run, in the mesh file's
    numbering of nodes and cells whatever the solver's (``rec`` is in the solver's)."""
    mesh, sim = p.mesh, p.sim
    volume = np.array(rec.volume)
    outflow = np.array(rec.outflow)
    entrained = np.array(rec.entrained) if sim.entraining else np.zeros_like(volume)
    fed = sim.stepper.inflow is not None
    inflow = np.array(rec.inflow) if fed else np.zeros_like(volume)
    budget = volume[-1] + outflow[-1] - p.initial_volume - entrained[-1] - inflow[-1]
    supplied = p.initial_volume + entrained[-1] + max(inflow[-1], 0.0)  # the volume that ever flowed
    attrs = {
        "case": p.case.to_toml(),
        "case_file": str(p.case.source),
        "mesh_file": mesh.source,
        "scheme": sim.numerics.scheme,
        "riemann_solver": sim.numerics.riemann,
        "steps": sim.steps,
        "solver_wall_time_s": sim.wall_time,
        "compile_wall_time_s": p.compile_time,
        "end_time_s": sim.time,
        "initial_volume_m3": p.initial_volume,
        "relative_volume_error": budget / supplied if supplied > 0 else 0.0,
        "drain_events": sim.drain_events,
        "at_rest": int(sim.at_rest()),
        "moving_volume_m3": sim.moving_volume(),
        "moving_speed_max_m_s": sim.moving_speed_max(),
        "rest_speed_m_s": sim.numerics.rest_speed,
        "rest_fraction": sim.numerics.rest_fraction,
        **terrain_attrs(p.case),
    }
    if sim.entraining:
        attrs["entrained_volume_m3"] = float(entrained[-1])
    if fed:
        attrs["inflow_volume_m3"] = float(inflow[-1])
    from unsgran.io.ugrid import build_dataset

    bed = mesh.nodes[:, 2] + mesh.node_bed_offset * _node_normal_z(mesh)
    cells, nodes = mesh.cells_in_file_order, mesh.nodes_in_file_order
    ds = build_dataset(
        nodes=nodes(mesh.nodes),
        triangles=mesh.file_triangles,
        face_centroids=cells(mesh.cell_centroid),
        bed_elevation=nodes(bed),
        times=np.array(rec.times),
        h=_per_output(mesh, rec.h),
        velocity=_per_output(mesh, rec.velocity),
        h_max=cells(sim.h_max),
        speed_max=cells(sim.speed_max),
        volume=volume,
        attrs=attrs,
        extra_time_vars={
            "outflow_volume": (outflow, "m3", "cumulative volume left through open boundaries"),
            **_entrainment_series(p, rec),
            **_inflow_series(p, rec),
        },
        extra_face_vars={**_pore_fields(p, rec), **_entrainment_fields(p, rec)},
        crs_wkt=case_crs_wkt(p.case, mesh.source),
        time_reference=p.case["time"]["reference"],
        precision=p.case["output"]["precision"],
    )
    return _chosen_variables(ds, p.case["output"].get("variables"))


def _per_output(mesh: Mesh, fields: list[np.ndarray]) -> np.ndarray:
    """(n_output, n_cell, ...) the recorded per-cell ``fields`` in the mesh file's cell order
    (each output taken into its row of the result: a tenth of the time of stacking them
    and reordering the stack, 2 s for 76 outputs of 150k cells' velocities)."""
    if not fields:
        return np.array(fields)
    first = np.asarray(fields[0])
    out = np.empty((len(fields), *first.shape), dtype=first.dtype)
    solver_cell = mesh.cells_in_file_order(np.arange(mesh.n_cell))  # of each file cell
    for k, field in enumerate(fields):
        np.take(np.asarray(field), solver_cell, axis=0, out=out[k])
    return out


def _chosen_variables(ds: xr.Dataset, chosen: list[str] | None) -> xr.Dataset:
    """``ds`` without the (time, face) fields that ``[output] variables`` leaves out."""
    if chosen is None:
        return ds
    from unsgran.case import OUTPUT_VARIABLES

    names = {"velocity": ["velocity_x", "velocity_y", "velocity_z"]}
    dropped = [v for name in OUTPUT_VARIABLES if name not in chosen for v in names.get(name, [name])]
    return ds.drop_vars(dropped, errors="ignore")


def _entrainment_series(p: Prepared, rec: Record) -> dict:
    """entrained_volume time series (runs with entrainment only)."""
    if not p.sim.entraining:
        return {}
    return {"entrained_volume": (np.array(rec.entrained), "m3", "cumulative volume entrained from the bed")}


def _inflow_series(p: Prepared, rec: Record) -> dict:
    """inflow_volume time series (runs with an inflow boundary only)."""
    if p.sim.stepper.inflow is None:
        return {}
    return {
        "inflow_volume": (np.array(rec.inflow), "m3", "cumulative volume entered through inflow boundaries")
    }


def _entrainment_fields(p: Prepared, rec: Record) -> dict:
    """erosion_depth face variable (runs with entrainment only)."""
    if not p.sim.entraining:
        return {}
    eroded = _per_output(p.mesh, rec.eroded)
    return {"erosion_depth": (eroded, "m", "depth of bed material entrained so far")}


def _pore_fields(p: Prepared, rec: Record) -> dict:
    """pore_pressure_ratio and pore_pressure face variables (saturated models only)."""
    model = p.sim.model
    if not isinstance(model.material, IversonDenlinger):
        return {}
    gn = p.sim.cgeo[:, C_GN]
    pairs = [model.pore_pressure(h, hp, gn) for h, hp in zip(rec.h, rec.hp, strict=True)]
    return {
        "pore_pressure_ratio": (
            _per_output(p.mesh, [a for a, _ in pairs]),
            "1",
            "basal pore pressure / basal normal stress",
        ),
        "pore_pressure": (_per_output(p.mesh, [b for _, b in pairs]), "Pa", "basal pore-fluid pressure p_b"),
    }


def _node_normal_z(mesh: Mesh) -> np.ndarray:
    from unsgran.mesh.geometry import node_normals

    return node_normals(mesh.n_node, mesh.triangles, mesh.cell_normal, mesh.cell_area)[:, 2]
