"""Coulomb vs Voellmy runout on the synthetic slope (docs/rheology.md).

Runs examples/terrain_synthetic.toml (Coulomb, phi_bed = 22 deg) and
examples/terrain_synthetic_voellmy.toml (Voellmy, mu = 0.2, xi = 1000 m/s^2) — same mesh,
release and numerics — for up to ``--end`` seconds (both stop once at rest) and without
the raster/ParaView/render outputs, into
out/compare_rheologies/<case>/result.nc, and prints for each the runout: the largest
distance downhill (x, east, from the west edge of the domain) of a cell whose peak
thickness h_max exceeded a threshold, the area it covered, and where the deposit lies.

    python examples/compare_rheologies.py [--threshold 0.1] [--end 300]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import xarray as xr

from unsgran.case import Case
from unsgran.runner import run

HERE = Path(__file__).parent
CASES = ("terrain_synthetic", "terrain_synthetic_voellmy")
X_WEST = 600_000.0  # west edge of the domain (terrain/synthetic/make_inputs.py)


def runout(ds: xr.Dataset, threshold: float) -> dict[str, float]:
    """Runout x [m] and affected area [m^2] of h_max > threshold; deposit front x [m]."""
    x = ds["mesh2d_face_x"].values - X_WEST
    nodes = np.column_stack([ds["mesh2d_node_x"].values, ds["mesh2d_node_y"].values])
    tri = nodes[ds["mesh2d_face_nodes"].values]
    a, b = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    area = 0.5 * np.abs(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])  # plan-view area
    reached = ds["h_max"].values > threshold
    deposit = ds["h"].isel(time=-1).values > threshold
    return {
        "runout_x_m": float(x[reached].max()),
        "affected_area_m2": float(area[reached].sum()),
        "deposit_front_x_m": float(x[deposit].max()) if deposit.any() else float("nan"),
        "end_time_s": float(ds.attrs["end_time_s"]),
        "at_rest": int(ds.attrs["at_rest"]),
        "outflow_m3": float(ds["outflow_volume"].values[-1]),
        "moving_m3": float(ds.attrs["moving_volume_m3"]),
        "speed_max": float(ds["speed_max"].max()),
        "volume_m3": float(ds.attrs["initial_volume_m3"]),
    }


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threshold", type=float, default=0.1, help="thickness [m] counted as reached")
    parser.add_argument("--end", type=float, default=300.0, help="longest simulated time [s]")
    args = parser.parse_args(argv)
    rows = []
    for name in CASES:
        case = Case.load(HERE / f"{name}.toml")
        for key in ("rasters", "vtu", "render"):
            case["output"][key] = False
        case["time"]["end"] = args.end
        ds = run(case, out_dir=Path("out") / "compare_rheologies" / name, progress=False)
        rows.append((name, runout(ds, args.threshold)))
    print(f"threshold h_max > {args.threshold} m")
    print(
        "| case | runout x [m] | affected area [m^2] | deposit front x [m] | end [s] | at rest "
        "| moving [m^3] | outflow [m^3] | peak speed [m/s] |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for name, r in rows:
        print(
            f"| {name} | {r['runout_x_m']:.0f} | {r['affected_area_m2']:.0f} | {r['deposit_front_x_m']:.0f} "
            f"| {r['end_time_s']:.0f} | {r['at_rest']} | {r['moving_m3']:.1f} "
            f"| {r['outflow_m3']:.1f} of {r['volume_m3']:.0f} | {r['speed_max']:.1f} |"
        )


if __name__ == "__main__":
    main()
