"""The ParaView series of a result: unsgran's VTU writer against meshio's, on one result.nc.

Writes the ``paraview/`` series of RESULT (``unsgran.io.export_vtu.write_vtu_series``:
mesh and static fields encoded once, each frame's arrays at zlib level 1) and the same
frames with ``meshio.write`` one file at a time (every array compressed in every file at
zlib's default level), alternately, ``--rounds`` times, into a temporary folder; prints
each one's wall time (median), the per-round ratio and the folders' sizes. The dataset is
loaded into memory first, so neither pays for reading result.nc.

    .venv/bin/python benchmarks/vtu_series.py out/terrain_jacksboro/result.nc --rounds 3
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import meshio
import numpy as np

from unsgran.io.export_vtu import write_vtu_series
from unsgran.io.ugrid import read_result


def meshio_series(ds, folder: Path) -> None:
    """The same frames through meshio.write, one file each (the reference)."""
    folder.mkdir(parents=True, exist_ok=True)
    points = np.column_stack([ds[f"mesh2d_node_{a}"].values for a in "xyz"]).astype(np.float64)
    cells = [("triangle", ds["mesh2d_face_nodes"].values.astype(np.int64))]
    point_data = {"bed_elevation": ds["bed_elevation"].values.astype(np.float64)}
    static = {k: [ds[k].values.astype(np.float64)] for k in ("h_max", "speed_max")}
    for k in range(ds.sizes["time"]):
        velocity = np.column_stack([ds[f"velocity_{a}"].values[k] for a in "xyz"]).astype(np.float64)
        cell_data = {
            "h": [ds["h"].values[k].astype(np.float64)],
            **static,
            "velocity": [velocity],
            "speed": [ds["speed"].values[k].astype(np.float64)],
        }
        meshio.write(folder / f"result_{k:04d}.vtu", meshio.Mesh(points, cells, point_data, cell_data))


def size_mb(folder: Path) -> float:
    return sum(f.stat().st_size for f in folder.iterdir()) / 1e6


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("result", type=Path)
    p.add_argument("--rounds", type=int, default=3)
    args = p.parse_args(argv)
    ds = read_result(args.result).load()
    print(f"{args.result}: {ds.sizes['time']} frames of {ds.sizes['mesh2d_nFaces']} cells")
    times: dict[str, list[float]] = {"unsgran": [], "meshio": []}
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.rounds):
            order = ("unsgran", "meshio") if r % 2 == 0 else ("meshio", "unsgran")
            for name in order:
                folder = Path(tmp) / f"{name}{r}"
                t0 = time.perf_counter()
                write_vtu_series(ds, folder) if name == "unsgran" else meshio_series(ds, folder)
                times[name].append(time.perf_counter() - t0)
                print(
                    f"  round {r + 1}: {name:8} {times[name][-1]:7.2f} s, {size_mb(folder):7.1f} MB",
                    flush=True,
                )
    ratios = [a / b for a, b in zip(times["meshio"], times["unsgran"], strict=True)]
    ours, theirs = statistics.median(times["unsgran"]), statistics.median(times["meshio"])
    print(
        f"median: unsgran {ours:.2f} s, meshio {theirs:.2f} s; meshio / unsgran per round:"
        f" median {statistics.median(ratios):.1f} (min {min(ratios):.1f}, max {max(ratios):.1f})"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
