"""Order 1 against order 2 on the synthetic avalanche path of tests/test_second_order_terrain.py.

The path (``AvalanchePath(roughness=1.0)``, 5 m triangles), the 60 x 60 m release 5 m
thick, Coulomb 20 degrees, curvature on, h_dry = 1 cm, run to ``--end`` seconds with an
output every 2 s. Prints per order: the largest speed anywhere at any time
(``speed_max``), the steps and the steps with a drain, the first output at rest (at most
0.1 % of the volume faster than 1 mm/s), the last output above it, the largest moving
fraction after 60 s and the solver's time.

    NUMBA_NUM_THREADS=1 python benchmarks/terrain_second_order.py --end 120
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

import shapely  # noqa: E402
from test_second_order_terrain import PATH, RELEASE, REST, coulomb  # noqa: E402

from unsgran.geometry.terrain import SizeSpec, dem_mesh  # noqa: E402
from unsgran.mesh import build_mesh  # noqa: E402
from unsgran.solver import Numerics, Simulation  # noqa: E402
from unsgran.terrain.release import cover_fraction  # noqa: E402
from unsgran.terrain.synthetic import path_dem  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--end", type=float, default=120.0)
    args = parser.parse_args()
    dem = path_dem(PATH, (-20.0, -90.0, 820.0, 90.0), 2.0)
    mesh = build_mesh(dem_mesh(dem, shapely.box(0.0, -70.0, 800.0, 70.0), SizeSpec(5.0), release=RELEASE).raw)
    for order in (1, 2):
        sim = Simulation(mesh, coulomb(20.0), Numerics(order=order, h_dry=0.01, **REST), boundaries={})
        sim.set_state(5.0 * cover_fraction(mesh.nodes, mesh.triangles, RELEASE) * mesh.cell_normal[:, 2])
        v0 = sim.volume()
        first_rest = last_above = None
        fractions = []
        start = time.perf_counter()
        for t in np.arange(2.0, args.end + 1e-9, 2.0):
            sim.run(np.array([t]))
            f = sim.moving_volume() / v0
            fractions.append((float(t), f))
            if f <= REST["rest_fraction"]:
                first_rest = first_rest if first_rest is not None else float(t)
            else:
                last_above = float(t)
        late = [f for t, f in fractions if t > 60.0]
        row = {
            "order": order,
            "triangles": mesh.n_cell,
            "speed_max": round(float(sim.speed_max.max()), 2),
            "steps": sim.steps,
            "drain_steps": sim.drain_events,
            "first_rest_s": first_rest,
            "last_above_s": last_above,
            "moving_fraction_max_after_60s": max(late, default=0.0),
            "solver_s": round(time.perf_counter() - start, 1),
        }
        print(json.dumps(row))


if __name__ == "__main__":
    main()
