"""ParaView time series of a result: ``result.pvd`` + one ``result_NNNN.vtu`` per output time.

Each .vtu is the 3-D bed surface (points at x, y, z) with cell arrays ``h`` [m],
``velocity`` [m/s] (a 3-vector, tangent to the bed), ``speed`` [m/s], ``h_max`` and
``speed_max``, and the point array ``bed_elevation`` [m]. Open ``result.pvd`` in ParaView:
the time slider steps through the outputs at their times [s]. Files are written
atomically; the .pvd last, so it only ever lists complete .vtu files.
"""

from __future__ import annotations

from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np
import xarray as xr

from unsgran.io.atomic import write_text_atomic
from unsgran.io.vtu import VtuFrames

NAME = "result"


def write_vtu_series(ds: xr.Dataset, folder: str | Path, name: str = NAME) -> Path:
    """Write the series into ``folder`` (created); return the .pvd path."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    points = np.column_stack(
        [ds["mesh2d_node_x"].values, ds["mesh2d_node_y"].values, ds["mesh2d_node_z"].values]
    ).astype(np.float64)
    has_velocity = all(f"velocity_{a}" in ds for a in "xyz")  # [output] variables may leave
    has_speed = "speed" in ds  # velocity or speed out
    frames = VtuFrames(
        points,
        ds["mesh2d_face_nodes"].values.astype(np.int64),
        static_point={"bed_elevation": ds["bed_elevation"].values.astype(np.float64)},
        static_cell={k: ds[k].values.astype(np.float64) for k in ("h_max", "speed_max")},
        cell_order=["h", "h_max", "speed_max", "velocity", "speed"],
    )
    entries = []
    for k, t in enumerate(ds["time"].values):
        cell_data = {"h": ds["h"].values[k].astype(np.float64)}
        if has_velocity:
            velocity = np.column_stack([ds[f"velocity_{a}"].values[k] for a in "xyz"])
            cell_data["velocity"] = velocity.astype(np.float64)
        if has_speed:
            cell_data["speed"] = ds["speed"].values[k].astype(np.float64)
        file = f"{name}_{k:04d}.vtu"
        frames.write(folder / file, cell_data)
        entries.append(f'    <DataSet timestep="{float(t)!r}" group="" part="0" file={quoteattr(file)}/>')
    pvd = (
        '<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">\n'
        "  <Collection>\n" + "\n".join(entries) + "\n  </Collection>\n</VTKFile>\n"
    )
    return write_text_atomic(folder / f"{name}.pvd", pvd)
