"""The numbers of a hazard analysis along a path, as plain functions on arrays.

Definitions (all lengths in plan view unless said otherwise, stations s along the path):

- *affected area*: the faces whose peak thickness ``h_max`` reached the threshold;
  its plan area [m^2].
- *runout point*: the point of the path at the largest station of any node of an
  affected face (the farthest point of the affected area, projected onto the path).
- *release top*: the highest centroid of a face holding material at t = 0 (in a run
  fed through an inflow boundary that releases nothing: at the first output that holds
  material, near the inlet).
- *travel angle* α: tan α = (z_top − z_runout) / (s_runout − s_top), z_runout the bed
  elevation at the runout point.
- *centre-of-mass angle*: tan = (z_com,0 − z_com,end) / (s_com,end − s_com,0), the centre
  of mass of h × true area at the first (that output, for a fed run) and last output.
- *peak speed* of a face: the largest speed over the output times at which it was at
  least ``threshold`` thick (the hazard rasters' definition); *peak pressure* ρ v² [kPa].
- *release / deposit volume*: sum of h × true area at the first / last output [m^3];
  *inflow volume*: what entered through inflow boundaries (``inflow_volume``) [m^3].
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from shapely.geometry import LineString

from unsgran.analysis.path import centre_of_mass_track, offsets, path_from_track, points_at, stations
from unsgran.analysis.run import RunData
from unsgran.errors import CaseError


def travel_angle_deg(drop: float, distance: float) -> float:
    """Angle [deg] of a line falling ``drop`` [m] over the horizontal ``distance`` [m]."""
    if not distance > 0:
        return math.nan
    return math.degrees(math.atan2(drop, distance))


def peak_speed(h: np.ndarray, speed: np.ndarray, threshold: float) -> np.ndarray:
    """Per face, the largest speed [m/s] over the outputs where h >= threshold [m] (else 0)."""
    return np.where(h >= threshold, speed, 0.0).max(axis=0)


def bed_elevation_at(nodes: np.ndarray, faces: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """Bed elevation [m] at plan points (n, 2), linear on the triangle under each (NaN outside)."""
    from unsgran.mesh.locate import linear_at_points

    x, y, z = (np.ascontiguousarray(nodes[:, k], dtype=np.float64) for k in range(3))
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    px, py = (np.ascontiguousarray(xy[:, k]) for k in range(2))
    return linear_at_points(x, y, np.ascontiguousarray(faces, dtype=np.int64), z, px, py)


@dataclass
class Profile:
    """Along-path profile on stations ``s`` [m]: terrain z [m] and, per bin of width ds
    around each station, the largest peak thickness [m], speed [m/s] and pressure [kPa] of
    the faces whose centroids project into it (NaN: none)."""

    s: np.ndarray
    xy: np.ndarray
    z: np.ndarray
    thickness: np.ndarray
    speed: np.ndarray
    pressure: np.ndarray


@dataclass
class Analysis:
    """The results of :func:`analyse` for one run (units in the field names)."""

    name: str
    threshold_m: float
    path: LineString
    path_source: str
    runout_s_m: float
    runout_xyz: tuple[float, float, float]
    top_s_m: float
    top_xyz: tuple[float, float, float]
    runout_length_m: float
    alpha_deg: float
    com_start_xyz: tuple[float, float, float]
    com_end_xyz: tuple[float, float, float]
    com_start_s_m: float
    com_end_s_m: float
    com_angle_deg: float
    affected_area_m2: float
    release_volume_m3: float
    deposit_volume_m3: float
    outflow_volume_m3: float
    max_thickness_m: float
    max_speed_ms: float
    max_pressure_kpa: float
    gravity_m_s2: float  # the run's |g|, for the energy height v^2 / 2g of the profile
    profile: Profile = field(repr=False)
    notes: tuple[str, ...] = ()
    inflow_volume_m3: float = 0.0

    def row(self) -> dict[str, float | str]:
        """The table row: scalars only."""
        return {
            "run": self.name,
            "threshold_m": self.threshold_m,
            "path": self.path_source,
            "runout_station_m": self.runout_s_m,
            "runout_x_m": self.runout_xyz[0],
            "runout_y_m": self.runout_xyz[1],
            "runout_z_m": self.runout_xyz[2],
            "release_top_z_m": self.top_xyz[2],
            "runout_length_m": self.runout_length_m,
            "drop_height_m": self.top_xyz[2] - self.runout_xyz[2],
            "alpha_deg": self.alpha_deg,
            "com_travel_m": self.com_end_s_m - self.com_start_s_m,
            "com_drop_m": self.com_start_xyz[2] - self.com_end_xyz[2],
            "com_angle_deg": self.com_angle_deg,
            "affected_area_m2": self.affected_area_m2,
            "release_volume_m3": self.release_volume_m3,
            "deposit_volume_m3": self.deposit_volume_m3,
            "outflow_volume_m3": self.outflow_volume_m3,
            "inflow_volume_m3": self.inflow_volume_m3,
            "max_thickness_m": self.max_thickness_m,
            "max_speed_ms": self.max_speed_ms,
            "max_pressure_kpa": self.max_pressure_kpa,
        }


def com_path(run: RunData) -> LineString:
    """The path along the run's centre-of-mass track, extended at both ends by the size of
    the area the flow and the release cover (so both project inside it)."""
    track = centre_of_mass_track(run.h, run.true_area, run.centroids)
    covered = (run.h_max >= run.threshold) | (run.h[0] > 0)
    xy = run.nodes[run.faces[covered]].reshape(-1, 3)[:, :2]
    extent = float(np.hypot(*(xy.max(axis=0) - xy.min(axis=0)))) if len(xy) else 1.0
    edge = float(np.median(np.sqrt(run.plan_area)))
    return path_from_track(track[:, :2], extend=extent, tolerance=0.25 * edge)


def analyse(
    run: RunData, path: LineString | None = None, threshold: float | None = None, path_source: str = ""
) -> Analysis:
    """Runout, travel angles, areas, volumes and the profile of ``run`` along ``path``.

    path : plan-view line [m] in the run's CRS, drawn downhill; None: :func:`com_path`.
    threshold : thickness [m] that counts as reached (default: the run's hazard threshold).

    Raises :class:`CaseError` when no face reached the threshold or the run held no material.
    """
    thr = run.threshold if threshold is None else float(threshold)
    if not thr > 0:
        raise CaseError(f"the threshold must be > 0 m, got {thr}")
    if path is None:
        path, path_source = com_path(run), "centre-of-mass track"
    area3, plan = run.true_area, run.plan_area
    centroids = run.centroids
    affected = run.h_max >= thr
    if not affected.any():
        raise CaseError(
            f"{run.name}: no face reached h_max >= {thr:g} m (largest {run.h_max.max():.3g} m); "
            "lower --threshold"
        )
    held = np.flatnonzero((run.h > 0).any(axis=1))
    first = int(held[0]) if len(held) and run.inflow > 0 else 0  # a fed run: its first output with material
    released = run.h[first] > 0
    if not released.any():
        raise CaseError(f"{run.name}: the run holds no material at t = {run.times[0]:g} s")
    # runout: the farthest node of an affected face along the path
    affected_nodes = np.unique(run.faces[affected])
    node_s = stations(path, run.nodes[affected_nodes])
    s_run = float(node_s.max())
    run_xy = points_at(path, [s_run])
    z_run = float(bed_elevation_at(run.nodes, run.faces, run_xy)[0])
    if not math.isfinite(z_run):  # the path point lies off the mesh: the farthest node's z
        z_run = float(run.nodes[affected_nodes[int(np.argmax(node_s))], 2])
    top = int(np.flatnonzero(released)[np.argmax(centroids[released, 2])])
    top_xyz = tuple(float(v) for v in centroids[top])
    s_top = float(stations(path, centroids[[top]])[0])
    # centre of mass, first and last output
    track = centre_of_mass_track(run.h[[first, -1]], area3, centroids)
    s_com = stations(path, track[:, :2])
    volumes = run.h[[0, -1]] @ area3
    notes = path_notes(run.name, path, s_run, s_top)
    v_peak = peak_speed(run.h, run.speed, thr)
    pressure = 1e-3 * run.density * v_peak**2
    return Analysis(
        name=run.name,
        threshold_m=thr,
        path=path,
        path_source=path_source or "line",
        runout_s_m=s_run,
        runout_xyz=(float(run_xy[0, 0]), float(run_xy[0, 1]), z_run),
        top_s_m=s_top,
        top_xyz=top_xyz,
        runout_length_m=s_run - s_top,
        alpha_deg=travel_angle_deg(top_xyz[2] - z_run, s_run - s_top),
        com_start_xyz=tuple(float(v) for v in track[0]),
        com_end_xyz=tuple(float(v) for v in track[1]),
        com_start_s_m=float(s_com[0]),
        com_end_s_m=float(s_com[1]),
        com_angle_deg=travel_angle_deg(float(track[0, 2] - track[1, 2]), float(s_com[1] - s_com[0])),
        affected_area_m2=float(plan[affected].sum()),
        release_volume_m3=float(volumes[0]),
        deposit_volume_m3=float(volumes[1]),
        outflow_volume_m3=run.outflow,
        max_thickness_m=float(run.h_max.max()),
        max_speed_ms=float(v_peak.max()),
        max_pressure_kpa=float(pressure.max()),
        inflow_volume_m3=run.inflow,
        gravity_m_s2=run.gravity,
        profile=profile_along(run, path, v_peak, pressure, affected),
        notes=notes,
    )


def path_notes(name: str, path: LineString, s_run: float, s_top: float) -> tuple[str, ...]:
    """Warnings when the path is too short for the run: the runout point or the release
    top fall on an end of it (points beyond the ends project onto them)."""
    tol = 1e-9 * max(path.length, 1.0)
    notes = []
    if s_run >= path.length - tol:
        notes.append(
            f"{name}: the runout point lies at the end of the path (station {s_run:.1f} m); the flow may "
            "reach beyond it: extend the path past the deposit"
        )
    if s_top <= tol:
        notes.append(
            f"{name}: the release top lies before the start of the path; the runout length and α are "
            "too short: start the path above the release"
        )
    return tuple(notes)


def profile_along(
    run: RunData,
    path: LineString,
    v_peak: np.ndarray,
    pressure: np.ndarray,
    affected: np.ndarray,
    corridor: float = math.inf,
) -> Profile:
    """The :class:`Profile` of ``run`` on stations about one edge of the ``affected`` faces
    apart (their median sqrt(plan area)).

    Faces whose centroids lie farther than ``corridor`` [m] from the path are left out.
    """
    centroids = run.centroids
    ds = max(float(np.median(np.sqrt(run.plan_area[affected]))), 1e-9)
    n = max(int(math.ceil(path.length / ds)), 1)
    s = np.linspace(0.0, path.length, n + 1)
    xy = points_at(path, s)
    z = bed_elevation_at(run.nodes, run.faces, xy)
    keep = offsets(path, centroids) <= corridor
    face_s = stations(path, centroids[keep])
    bins = np.clip(np.rint(face_s / (path.length / n)).astype(int), 0, n)
    out = []
    for values in (run.h_max[keep], v_peak[keep], pressure[keep]):
        peak = np.full(n + 1, -np.inf)
        np.maximum.at(peak, bins, values)
        out.append(np.where(np.isfinite(peak), peak, np.nan))
    return Profile(s, xy, z, *out)
