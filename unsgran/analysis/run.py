"""What the analysis reads from a result.nc: the mesh, thickness and speed over time, peaks.

The only I/O of the analysis besides the path file and the report: everything else works
on the arrays of a :class:`RunData`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from unsgran.errors import CaseError


@dataclass(frozen=True)
class RunData:
    """One run's fields, SI units throughout.

    nodes : (n_node, 3) node x, y, z [m]; faces : (n_face, 3) node indices;
    times : (n_time,) output times [s]; h : (n_time, n_face) bed-normal thickness [m];
    speed : (n_time, n_face) [m/s]; h_max : (n_face,) peak thickness over every step [m];
    density : bulk density [kg/m^3]; outflow : volume that left the domain by the last
    output [m^3]; threshold : the run's hazard threshold [m]; crs_wkt : its CRS or None;
    inflow : volume that entered through inflow boundaries by the last output [m^3];
    gravity : the run's |g| [m/s^2].
    """

    name: str
    nodes: np.ndarray
    faces: np.ndarray
    times: np.ndarray
    h: np.ndarray
    speed: np.ndarray
    h_max: np.ndarray
    density: float
    outflow: float
    threshold: float
    crs_wkt: str | None
    gravity: float
    inflow: float = 0.0

    @property
    def centroids(self) -> np.ndarray:
        """(n_face, 3) face centroids [m]."""
        return self.nodes[self.faces].mean(axis=1)

    @property
    def plan_area(self) -> np.ndarray:
        """(n_face,) plan-view (x, y) areas [m^2]."""
        a, b, c = (self.nodes[self.faces[:, k], :2] for k in range(3))
        u, v = b - a, c - a
        return 0.5 * np.abs(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0])

    @property
    def true_area(self) -> np.ndarray:
        """(n_face,) 3-D areas [m^2]: thickness x true area is the volume."""
        a, b, c = (self.nodes[self.faces[:, k]] for k in range(3))
        return 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)


def run_name(path: Path) -> str:
    """``out/site/result.nc`` -> ``site``; other files by their stem."""
    return path.parent.name if path.name == "result.nc" and path.parent.name else path.stem


def read_run(path: str | Path, name: str | None = None) -> RunData:
    """Read a result.nc into a :class:`RunData`.

    Raises :class:`CaseError` when the file is missing or is not an unsgran result.
    """
    from unsgran.io.export import crs_of, default_threshold, density_of, gravity_of, speed_series
    from unsgran.io.result_file import RESULT_VARIABLES, open_result_file

    path = Path(path)
    with open_result_file(path, need=(*RESULT_VARIABLES, "mesh2d_node_z")) as ds:
        speed = speed_series(ds)  # speed, or |velocity| ([output] variables may leave speed out)
        if speed is None:
            raise CaseError(
                f"result file {path} has neither speed nor velocity_x/_y/_z: its case's [output] variables "
                'left them out; run it again with "speed" or "velocity" in [output] variables'
            )
        nodes = np.column_stack([ds[f"mesh2d_node_{c}"].values for c in "xyz"]).astype(float)
        outflow = float(ds["outflow_volume"].values[-1]) if "outflow_volume" in ds else 0.0
        inflow = float(ds["inflow_volume"].values[-1]) if "inflow_volume" in ds else 0.0
        return RunData(
            name=name or run_name(path),
            nodes=nodes,
            faces=ds["mesh2d_face_nodes"].values.astype(np.int64),
            times=ds["time"].values.astype(float),
            h=ds["h"].values.astype(float),
            speed=np.asarray(speed, dtype=float),
            h_max=ds["h_max"].values.astype(float),
            density=density_of(ds),
            outflow=outflow,
            threshold=default_threshold(ds),
            crs_wkt=crs_of(ds),
            gravity=gravity_of(ds),
            inflow=inflow,
        )
