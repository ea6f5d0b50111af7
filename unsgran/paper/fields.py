"""Read what the figures need from a result file: snapshots in chute coordinates.

A :class:`ChuteResult` opens ``result.nc`` lazily (a paper-resolution file holds a few
hundred snapshots of 80,000 faces) and hands out single snapshots of h [m] at faces or
averaged to nodes, in the (s, y) plane of the chute, and centreline profiles.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import xarray as xr

from unsgran.geometry import profile_for
from unsgran.paper.metrics import ChuteCoordinates, centreline_profile


@dataclass
class Snapshot:
    """One output: requested and actual time [s], face thickness h [m]."""

    wanted: float
    time: float
    h: np.ndarray

    stopped: bool = False

    @property
    def label(self) -> str:
        """'t = 0.55 s', 't = 0.55 s (wanted 0.53 s)' or 't = 2.00 s (at rest since 1.80 s)'."""
        if self.stopped:
            return f"t = {self.wanted:.2f} s (at rest since {self.time:.2f} s)"
        if abs(self.time - self.wanted) > 1e-6:
            return f"t = {self.time:.2f} s (wanted {self.wanted:.2f} s)"
        return f"t = {self.time:.2f} s"


class ChuteResult:
    """A result file of one of the paper's problems, with its chute coordinates."""

    def __init__(self, path: str | Path, problem: str):
        self.path = Path(path)
        self.ds = xr.open_dataset(self.path, engine="netcdf4", decode_times=False, decode_timedelta=False)
        self.profile = profile_for(problem.split("-")[0])
        self.coords = ChuteCoordinates.of(self.ds, self.profile)
        self.times = self.ds["time"].values
        self.faces = self.ds["mesh2d_face_nodes"].values.astype(np.int64)
        self.node_y = self.ds["mesh2d_node_y"].values
        self._face_area = self.coords.face_area

    def close(self) -> None:
        self.ds.close()

    def __enter__(self) -> ChuteResult:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def snapshot(self, t: float) -> Snapshot:
        """The output nearest to ``t`` [s]; after the last output (the run stopped at rest)
        the last one, whose state stays frozen."""
        stopped = t > self.times[-1] + 1e-9
        k = len(self.times) - 1 if stopped else int(np.argmin(np.abs(self.times - t)))
        return Snapshot(t, float(self.times[k]), self.ds["h"].isel(time=k).values, stopped)

    def node_values(self, face_values: np.ndarray) -> np.ndarray:
        """Area-weighted average of face values at the nodes."""
        n = len(self.node_y)
        weight = np.repeat(self._face_area, 3)
        total = np.bincount(self.faces.ravel(), weight * np.repeat(face_values, 3), n)
        return total / np.maximum(np.bincount(self.faces.ravel(), weight, n), 1e-300)

    def centreline(self, face_values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(s [m], mean of face values on the centreline band per cell-size bin)."""
        centres, faces, which = self.coords.centreline_bins()
        return centres, centreline_profile(face_values, faces, which, len(centres))

    def centreline_history(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(times [s], s [m], h [m] of shape (n_time, n_bin)) along the centreline."""
        centres, faces, which = self.coords.centreline_bins()
        h = self.ds["h"].values[:, faces]
        rows = [centreline_profile(row, np.arange(len(faces)), which, len(centres)) for row in h]
        return self.times, centres, np.array(rows)
