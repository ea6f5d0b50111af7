"""Accuracy per cost on terrain: order 1 against order 2 on the synthetic avalanche path.

The set-up of tests/test_second_order_terrain.py (``AvalanchePath(roughness=1.0)``, the
60 x 60 m release 5 m thick, Coulomb 20 degrees, curvature on, h_dry = 1 cm), run to
``--end`` seconds on meshes of ``--sizes`` metres at orders 1 and 2, and once at order 2
on a fine mesh of ``--ref`` metres, the reference (order 1 runs on that mesh too, to show
how far the orders differ there). Per run: the CPU time of the time loop
(``time.process_time()`` around ``Simulation.run``; set NUMBA_NUM_THREADS=1), and its
errors against the reference, each coarse field sampled at the reference centroids as
the finite-volume solution it is, piecewise constant: the value of the coarse cell that
contains the centroid (matplotlib's triangle finder):

- ``e_hmax``: L1 difference of the peak thickness h_max, relative to the reference's L1 norm
  (both weighted by the reference cells' areas);
- ``e_dep``: the same for the thickness at ``--end`` (the deposit);
- ``e_runout``: the difference in runout, the largest x (the downhill coordinate) of a
  centroid whose h_max reached ``--runout-h`` metres (in this set-up the flow reaches the
  wall at the domain's end, x = 800 m, so the runout is bounded by it);
- ``e_tail``: the difference in the x of the deposit's upslope end, the x below which 5 %
  of the volume at ``--end`` lies;
- ``e_com``: the difference in the x of the centre of mass at ``--end``.

Kernels are compiled (or loaded from the Numba cache) by a short warm-up run per order on
the coarsest mesh first, outside the timing. The numbers go to ``--json``; ``--plot``
draws the errors against CPU time, log-log, one line per order.

    NUMBA_NUM_THREADS=1 python benchmarks/accuracy_per_cost.py --end 60 \\
        --json /tmp/apc.json --plot docs/img/accuracy_per_cost.png
    python benchmarks/accuracy_per_cost.py --json /tmp/apc.json --plot-only --plot out.png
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
from matplotlib.tri import Triangulation  # noqa: E402
from test_second_order_terrain import PATH, RELEASE, REST, coulomb  # noqa: E402

from unsgran.geometry.terrain import SizeSpec, dem_mesh  # noqa: E402
from unsgran.layout import H  # noqa: E402
from unsgran.mesh import build_mesh  # noqa: E402
from unsgran.solver import Numerics, Simulation  # noqa: E402
from unsgran.terrain.release import cover_fraction  # noqa: E402
from unsgran.terrain.synthetic import path_dem  # noqa: E402

ERRORS = ("e_hmax", "e_dep", "e_tail", "e_com", "e_runout")
PLOTTED = ("e_hmax", "e_dep", "e_tail", "e_com")
LABELS = {
    "e_hmax": "L1 error of h_max (relative)",
    "e_dep": "L1 error of the deposit (relative)",
    "e_runout": "runout error [m]",
    "e_tail": "error of the deposit's upslope end x [m]",
    "e_com": "error of the centre of mass x [m]",
}


def path_mesh(dem, size: float):
    outline = shapely.box(0.0, -70.0, 800.0, 70.0)
    return build_mesh(dem_mesh(dem, outline, SizeSpec(size), release=RELEASE).raw)


def simulate(mesh, order: int, t_end: float) -> tuple[Simulation, float]:
    sim = Simulation(mesh, coulomb(20.0), Numerics(order=order, h_dry=0.01, **REST), boundaries={})
    sim.set_state(5.0 * cover_fraction(mesh.nodes, mesh.triangles, RELEASE) * mesh.cell_normal[:, 2])
    start = time.process_time()
    sim.run(np.array([t_end]), progress=False)
    return sim, time.process_time() - start


def fields(mesh, sim: Simulation, runout_h: float) -> dict:
    h, area, x = sim.q[:, H].copy(), mesh.cell_area, mesh.cell_centroid[:, 0]
    reached = sim.h_max >= runout_h
    by_x = np.argsort(x)
    cumulative = np.cumsum((h * area)[by_x])
    return {
        "mesh": mesh,
        "xy": mesh.cell_centroid[:, :2].copy(),
        "area": area,
        "h_max": sim.h_max.copy(),
        "h": h,
        "runout": float(x[reached].max()) if reached.any() else float("nan"),
        "com": float((h * area * x).sum() / (h * area).sum()),
        "tail": float(x[by_x][np.searchsorted(cumulative, 0.05 * cumulative[-1])]),
    }


def errors(run: dict, ref: dict) -> dict:
    out = {}
    nodes, triangles = run["mesh"].nodes, run["mesh"].triangles
    cell = Triangulation(nodes[:, 0], nodes[:, 1], triangles).get_trifinder()(
        ref["xy"][:, 0], ref["xy"][:, 1]
    )
    assert (cell >= 0).all(), "a reference centroid outside the coarse mesh"
    for key, name in (("h_max", "e_hmax"), ("h", "e_dep")):
        at_ref = run[key][cell]
        out[name] = float((np.abs(at_ref - ref[key]) * ref["area"]).sum() / (ref[key] * ref["area"]).sum())
    out["e_runout"] = abs(run["runout"] - ref["runout"])
    out["e_com"] = abs(run["com"] - ref["com"])
    out["e_tail"] = abs(run["tail"] - ref["tail"])
    return out


def measure(args) -> dict:
    dem = path_dem(PATH, (-20.0, -90.0, 820.0, 90.0), 2.0)
    sizes = [float(s) for s in args.sizes.split(",")]
    coarsest = path_mesh(dem, max(sizes))
    for order in (1, 2):  # compile (or load) the kernels outside the timing
        simulate(coarsest, order, 0.5)
    rows, kept = [], {}
    runs = [(args.ref, 2), (args.ref, 1)] + [(s, o) for s in sizes for o in (1, 2)]
    for size, order in runs:
        mesh = coarsest if size == max(sizes) else path_mesh(dem, size)
        sim, cpu = simulate(mesh, order, args.end)
        row = {
            "size_m": size,
            "order": order,
            "triangles": mesh.n_cell,
            "steps": int(sim.steps),
            "cpu_s": round(cpu, 2),
            "speed_max": round(float(sim.speed_max.max()), 2),
        }
        kept[(size, order)] = fields(mesh, sim, args.runout_h)
        row["runout_m"] = round(kept[(size, order)]["runout"], 1)
        row["com_m"] = round(kept[(size, order)]["com"], 1)
        row["tail_m"] = round(kept[(size, order)]["tail"], 1)
        row["moving_pct"] = round(100.0 * sim.moving_volume() / sim.volume(), 3)
        rows.append(row)
        print(json.dumps(row), flush=True)
    ref, ref1 = kept[(args.ref, 2)], kept[(args.ref, 1)]
    for row in rows[1:]:  # order 1 on the reference mesh too: how far the orders differ there
        run = kept[(row["size_m"], row["order"])]
        row.update({k: round(v, 4) for k, v in errors(run, ref).items()})
        if row is not rows[1]:  # against order 1 on the reference mesh: how much the choice matters
            row.update({f"{k}_r1": round(v, 4) for k, v in errors(run, ref1).items()})
    return {"end_s": args.end, "ref_m": args.ref, "runout_h_m": args.runout_h, "rows": rows}


def table(result: dict) -> str:
    lines = [
        "| mesh [m] | order | triangles | steps | CPU [s] | speed_max [m/s] | e_hmax | e_dep "
        "| e_tail [m] | e_com [m] | e_runout [m] | moving at end | e_hmax, e_dep against order 1 |",
        "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in result["rows"]:
        errs = " | ".join(f"{r[k]:.3g}" if k in r else "ref" for k in ERRORS)
        head = f"| {r['size_m']:g} | {r['order']} | {r['triangles']:,} | {r['steps']:,} | {r['cpu_s']:.2f}"
        r1 = f"{r['e_hmax_r1']:.3g}, {r['e_dep_r1']:.3g}" if "e_hmax_r1" in r else "–"
        lines.append(f"{head} | {r['speed_max']:.1f} | {errs} | {r['moving_pct']:.3g} % | {r1} |")
    return "\n".join(lines)


def plot(result: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [r for r in result["rows"] if "e_hmax" in r]
    fig, axes = plt.subplots(1, 4, figsize=(15, 3.8), constrained_layout=True)
    for ax, key in zip(axes, PLOTTED, strict=True):
        for order, style in ((1, "o-"), (2, "s-")):
            mine = sorted(
                (r for r in rows if r["order"] == order and r["size_m"] != result["ref_m"]),
                key=lambda r: r["cpu_s"],
            )
            cpu = [r["cpu_s"] for r in mine]
            err = [max(r[key], 1e-3) for r in mine]
            ax.loglog(cpu, err, style, label=f"order {order}")
            for r, c, e in zip(mine, cpu, err, strict=True):
                ax.annotate(
                    f"{r['size_m']:g} m", (c, e), textcoords="offset points", xytext=(4, 4), fontsize=7
                )
        for r in rows:  # order 1 on the reference mesh: how far the two orders differ there
            if r["size_m"] == result["ref_m"]:
                ax.loglog(r["cpu_s"], max(r[key], 1e-3), "o", mfc="none", color="C0")
                ax.annotate(
                    f"{r['size_m']:g} m, ref. mesh",
                    (r["cpu_s"], max(r[key], 1e-3)),
                    textcoords="offset points",
                    xytext=(-60, -10),
                    fontsize=7,
                )
        ax.set_xlabel("CPU time of the time loop [s] (1 thread)")
        ax.set_title(LABELS[key], fontsize=9)
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend()
    fig.suptitle(
        f"Synthetic avalanche path to {result['end_s']:g} s: error against order 2 at {result['ref_m']:g} m",
        fontsize=10,
    )
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--end", type=float, default=60.0)
    parser.add_argument("--sizes", default="10,7,5,3.5", help="coarse mesh sizes [m], comma-separated")
    parser.add_argument("--ref", type=float, default=2.5, help="reference mesh size [m] (order 2)")
    parser.add_argument("--runout-h", type=float, default=0.1, help="h_max that counts as reached [m]")
    parser.add_argument("--json", type=Path, help="write (or, with --plot-only, read) the numbers here")
    parser.add_argument("--plot", type=Path, help="save the plot here")
    parser.add_argument("--plot-only", action="store_true", help="read --json instead of running")
    args = parser.parse_args()
    if args.plot_only:
        result = json.loads(args.json.read_text())
    else:
        result = measure(args)
        if args.json:
            args.json.write_text(json.dumps(result, indent=1))
    print(table(result))
    if args.plot:
        plot(result, args.plot)


if __name__ == "__main__":
    main()
