"""Measurements on a result: front and tail along the chute, rest, deposit, shocks.

Definitions (docs/paper-reproduction.md repeats them):

- The **edge** of the mass is the paper's 1-mm isopach: a face is *in the mass* when its
  bed-normal thickness is at least ``EDGE_THICKNESS`` = 1 mm.
- **Front** s_f(t) / **tail** s_t(t): the largest / smallest arclength s [m] (the paper's
  x) of the centroid of a face in the mass, over the whole width. Resolution: one cell.
- **Runout**: the front at the last output (at rest if the run came to rest).
- **Time to rest**: the output time at which the solver's ``at_rest`` holds (the volume
  moving faster than ``rest_speed`` = 1 mm/s is at most ``rest_fraction`` = 0.1 % of the
  volume in the domain, thin films included; the runs stop there). NaN if the run never
  came to rest. **Moving volume**: that volume at the last output, as a fraction of the
  released volume, and the largest speed in it.
- **Front stop time**: the first output time after which the front stays within one cell
  of its final position — when the deposit's outline stops growing, even if it creeps.
- **Bulk speed**: the volume-weighted mean speed of all faces [m/s] (the paper's "bulk
  velocity"); **runout-zone volume**: the volume [cm³] beyond the end of the transition.
- **Creep speed**: the largest speed [m/s] of a face in the mass at the last output.
- **Shock** (problem II): on the centreline profile, binned in s at the cell size, a
  shock is a rise of h in the downslope direction over at most two bins of at least
  ``SHOCK_JUMP`` of the thicker side with wet material upslope (h ≥ 1 mm) that is
  faster than the material downslope by at least ``SHOCK_SPEED_JUMP`` (compression). The
  shock *forms* at the first output of the longest run of consecutive outputs with such
  a jump (the most downslope one), moving by at most ``SHOCK_TRACK`` between outputs,
  along which the jump moves upslope, and *disappears* at the last output of it.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np
import xarray as xr

from unsgran.geometry import profile_for
from unsgran.geometry.chute import ChuteProfile

EDGE_THICKNESS = 1e-3  # [m], the paper's 1-mm isopach
SHOCK_JUMP = 0.3  # rise of h across the shock, as a fraction of the thicker side [-]
SHOCK_SPEED_JUMP = 0.1  # speed drop across the shock [m/s]
SHOCK_MIN_THICKNESS = 5e-3  # [m] downslope side of a shock, to skip the thin margins
SHOCK_TRACK = 0.05  # [m] largest move of a tracked jump between outputs (the shock: ~5 mm)


@dataclass
class ChuteCoordinates:
    """Chute coordinates of a result's mesh.

    node_s, face_s : arclength s [m] of nodes and (parameter-space) face centroids.
    face_y : cross-slope coordinate [m] of the face centroids.
    face_theta : local inclination Θ(s) [rad] at the face centroids.
    face_area : face areas [m²] (in the (s, y) plane, which the chute map keeps).
    cell_size : edge length of an equilateral triangle of the mean face area [m].
    """

    profile: ChuteProfile
    node_s: np.ndarray
    face_s: np.ndarray
    face_y: np.ndarray
    face_theta: np.ndarray
    face_area: np.ndarray
    cell_size: float

    @classmethod
    def of(cls, ds: xr.Dataset, profile: ChuteProfile) -> ChuteCoordinates:
        """Invert X(s) at the nodes (X rises with s) and average over each triangle."""
        grid = np.linspace(-0.2, 2.4, 260_001)
        x_of_s, _ = profile.xz(grid)
        node_s = np.interp(ds["mesh2d_node_x"].values, x_of_s, grid)
        faces = ds["mesh2d_face_nodes"].values.astype(np.int64)
        face_s = node_s[faces].mean(axis=1)
        area = plane_areas(node_s, ds["mesh2d_node_y"].values, faces)
        cell_size = float(np.sqrt(4.0 / np.sqrt(3.0) * area.mean()))
        y, theta = ds["mesh2d_face_y"].values, profile.theta(face_s)
        return cls(profile, node_s, face_s, y, theta, area, cell_size)

    def along_slope_velocity(self, ds: xr.Dataset, index: int) -> np.ndarray:
        """Velocity component along +s [m/s] at output ``index`` (tangent (cosΘ, 0, -sinΘ))."""
        vx = ds["velocity_x"].isel(time=index).values
        vz = ds["velocity_z"].isel(time=index).values
        return vx * np.cos(self.face_theta) - vz * np.sin(self.face_theta)

    def centreline_bins(self, band: float | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Bins of width cell_size along s for the faces with |y| <= band.

        Returns (bin centres [m], face indices in the band, their bin number).
        """
        band = max(self.cell_size, 0.1 * self.face_y.max()) if band is None else band
        faces = np.flatnonzero(np.abs(self.face_y) <= band)
        edges = np.arange(0.0, 2.2 + self.cell_size, self.cell_size)
        which = np.clip(np.digitize(self.face_s[faces], edges) - 1, 0, len(edges) - 2)
        return 0.5 * (edges[1:] + edges[:-1]), faces, which


def plane_areas(s: np.ndarray, y: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Triangle areas in the (s, y) plane [m²]."""
    ds1, dy1 = s[faces[:, 1]] - s[faces[:, 0]], y[faces[:, 1]] - y[faces[:, 0]]
    ds2, dy2 = s[faces[:, 2]] - s[faces[:, 0]], y[faces[:, 2]] - y[faces[:, 0]]
    return 0.5 * np.abs(ds1 * dy2 - dy1 * ds2)


def centreline_profile(values: np.ndarray, faces: np.ndarray, which: np.ndarray, n_bins: int) -> np.ndarray:
    """Mean of ``values[faces]`` per bin (NaN-free: empty bins take the neighbours' mean)."""
    total = np.bincount(which, values[faces], n_bins)
    count = np.bincount(which, None, n_bins)
    out = np.full(n_bins, np.nan)
    full = count > 0
    out[full] = total[full] / count[full]
    if not full.all():
        idx = np.arange(n_bins)
        out[~full] = np.interp(idx[~full], idx[full], out[full])
    return out


@dataclass
class Shock:
    """Detected shock of problem II: times [s] and positions s [m] (NaN if none)."""

    formation_time: float = float("nan")
    disappearance_time: float = float("nan")
    times: list[float] = field(default_factory=list)
    positions: list[float] = field(default_factory=list)


@dataclass
class RunMetrics:
    """Numbers of one run (see the module docstring for the definitions)."""

    problem: str
    scheme: str
    n_faces: int
    cell_size_m: float
    times_s: list[float]
    front_s: list[float]
    tail_s: list[float]
    bulk_speed_m_s: list[float]
    runout_zone_cm3: list[float]
    runout_m: float
    tail_final_m: float
    time_to_rest_s: float
    at_rest: bool
    end_time_s: float
    front_stop_time_s: float
    creep_speed_m_s: float
    moving_fraction: float
    moving_speed_max_m_s: float
    max_speed_m_s: float
    max_deposit_mm: float
    initial_volume_cm3: float
    final_volume_cm3: float
    outflow_cm3: float
    relative_volume_error: float
    solver_wall_time_s: float
    steps: int
    shock: Shock | None = None
    #: solver set-up [s]: Numba compilation (or cache load) and warm-up (NaN: not recorded)
    compile_wall_time_s: float = float("nan")

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> RunMetrics:
        data = dict(data)
        for key in ("moving_fraction", "moving_speed_max_m_s"):  # metrics.json of older runs
            data.setdefault(key, float("nan"))
        if data.get("shock") is not None:
            data["shock"] = Shock(**data["shock"])
        return cls(**data)


def edge_positions(h: np.ndarray, face_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Front and tail s [m] per output of h (n_time, n_face); NaN when nothing is ≥ 1 mm."""
    wet = h >= EDGE_THICKNESS
    big, small = np.where(wet, face_s, -np.inf).max(axis=1), np.where(wet, face_s, np.inf).min(axis=1)
    none = ~wet.any(axis=1)
    return np.where(none, np.nan, big), np.where(none, np.nan, small)


def bulk_speed(h: np.ndarray, speed: np.ndarray, area: np.ndarray) -> np.ndarray:
    """Volume-weighted mean speed of the mass per output [m/s] (the paper's "bulk velocity")."""
    volume = h @ area
    return np.where(volume > 0, (h * speed) @ area / np.where(volume > 0, volume, 1.0), 0.0)


def front_stop_time(times: np.ndarray, front: np.ndarray, cell: float) -> float:
    """First time after which the front stays within one cell of its last value [s]."""
    if len(front) == 0 or not np.isfinite(front[-1]):
        return float("nan")
    off = np.flatnonzero(~(np.abs(front - front[-1]) <= cell))
    return float(times[0] if off.size == 0 else times[min(off[-1] + 1, len(times) - 1)])


def compute_metrics(ds: xr.Dataset, problem: str, scheme: str, shock: bool = False) -> RunMetrics:
    """All metrics of one result dataset (``result.nc``) of the paper problem ``problem``."""
    coords = ChuteCoordinates.of(ds, profile_for(problem.split("-")[0]))
    times = ds["time"].values
    h = ds["h"].values
    speed = ds["speed"].values
    front, tail = edge_positions(h, coords.face_s)
    last_wet = h[-1] >= EDGE_THICKNESS
    a = ds.attrs
    at_rest = bool(a["at_rest"])
    return RunMetrics(
        problem=problem,
        scheme=scheme,
        n_faces=int(ds.sizes["mesh2d_nFaces"]),
        cell_size_m=coords.cell_size,
        times_s=times.tolist(),
        front_s=front.tolist(),
        tail_s=tail.tolist(),
        bulk_speed_m_s=bulk_speed(h, speed, coords.face_area).tolist(),
        runout_zone_cm3=(
            1e6 * h @ (coords.face_area * (coords.face_s >= coords.profile.transition_end))
        ).tolist(),
        runout_m=float(front[-1]),
        tail_final_m=float(tail[-1]),
        time_to_rest_s=float(a["end_time_s"]) if at_rest else float("nan"),
        at_rest=at_rest,
        end_time_s=float(a["end_time_s"]),
        front_stop_time_s=front_stop_time(times, front, coords.cell_size),
        creep_speed_m_s=float(speed[-1][last_wet].max(initial=0.0)),
        moving_fraction=float(a["moving_volume_m3"]) / float(a["initial_volume_m3"]),
        moving_speed_max_m_s=float(a["moving_speed_max_m_s"]),
        max_speed_m_s=float(np.nanmax(speed)),
        max_deposit_mm=1e3 * float(h[-1].max()),
        initial_volume_cm3=1e6 * float(a["initial_volume_m3"]),
        final_volume_cm3=1e6 * float(ds["volume"].values[-1]),
        outflow_cm3=1e6 * float(ds["outflow_volume"].values[-1]),
        relative_volume_error=float(a["relative_volume_error"]),
        solver_wall_time_s=float(a["solver_wall_time_s"]),
        compile_wall_time_s=float(a.get("compile_wall_time_s", float("nan"))),
        steps=int(a["steps"]),
        shock=detect_shock(ds, coords) if shock else None,
    )


def shock_candidates(h: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Bin indices i where h rises over ≤ 2 bins (i -> i+1 or i+2) into a slower, thicker
    layer: the compressive jumps of the module docstring."""
    found = []
    for step in (1, 2):
        up, down = slice(0, len(h) - step), slice(step, len(h))
        rise = h[down] - h[up]
        is_shock = (
            (h[down] >= SHOCK_MIN_THICKNESS)
            & (h[up] >= EDGE_THICKNESS)
            & (rise >= SHOCK_JUMP * h[down])
            & (u[up] - u[down] >= SHOCK_SPEED_JUMP)
        )
        found.append(np.flatnonzero(is_shock))
    return np.unique(np.concatenate(found))


def detect_shock(ds: xr.Dataset, coords: ChuteCoordinates) -> Shock:
    """Formation and disappearance of the upslope-travelling shock (module docstring)."""
    centres, faces, which = coords.centreline_bins()
    times = ds["time"].values
    found_t, found_s = [], []
    for k, t in enumerate(times):
        h = centreline_profile(ds["h"].isel(time=k).values, faces, which, len(centres))
        u = centreline_profile(coords.along_slope_velocity(ds, k), faces, which, len(centres))
        cand = shock_candidates(h, u)
        if cand.size:
            found_t.append(float(t))
            found_s.append(float(centres[cand.max()]))  # the most downslope jump
    shock = Shock(times=found_t, positions=found_s)
    dt = float(np.median(np.diff(times))) if len(times) > 1 else 1.0
    shock.formation_time, shock.disappearance_time = shock_life(found_t, found_s, dt)
    return shock


def shock_life(times: list[float], positions: list[float], dt: float) -> tuple[float, float]:
    """(formation, disappearance) [s] of the travelling shock, NaN if none: the first and
    last output of the longest track along which the jump moves upslope.

    A track is a run of consecutive outputs (``dt`` [s] apart) whose jump moves by at most
    ``SHOCK_TRACK`` between outputs: a jump elsewhere (the released wedge's, which at
    second order lasts until the transition's shock forms) is another track. Short-lived
    jumps at the release, one or two outputs long, are not the travelling shock.
    """
    t, s = np.asarray(times), np.asarray(positions)
    if t.size == 0:
        return float("nan"), float("nan")
    breaks = np.flatnonzero((np.diff(t) > 1.5 * dt) | (np.abs(np.diff(s)) > SHOCK_TRACK))
    starts = np.concatenate([[0], breaks + 1])
    stops = np.concatenate([breaks, [t.size - 1]])
    upslope = [(t[b] - t[a], a, b) for a, b in zip(starts, stops, strict=True) if b > a and s[b] < s[a]]
    if not upslope:
        return float("nan"), float("nan")
    _, start, stop = max(upslope)
    return float(t[start]), float(t[stop])
