"""Start-up time of ``unsgran run``: imports, kernel compilation (first run) or cache load
(second run), time to the first step.

Each measurement is a fresh Python process running what ``unsgran run CASE`` runs
(``unsgran.cli.main``) on a small dam-break case (a 2k-triangle rectangle, built once
beforehand, so gmsh is not timed). The child reports on the monotonic clock, which the
parent shares, when its imports were done, when the first time step began (the
Simulation is built and its kernels compiled or loaded) and when it ended. The first run
gets an empty kernel cache (``NUMBA_CACHE_DIR`` in a fresh folder); the second and later
runs reuse it. The processes write and read Python's bytecode cache (``__pycache__``)
as a user's do: ``PYTHONDONTWRITEBYTECODE`` is left out of their environment (with it and
no ``__pycache__`` next to the sources, every process compiles unsgran's modules from
source again). Also timed: ``python -c pass``,
``import unsgran`` and the CLI's imports (``import unsgran.cli`` and building its
parser), each the median of ``--repeats`` processes, and the heaviest modules by
cumulative import time (``python -X importtime``).

    python benchmarks/startup.py
    python benchmarks/startup.py --repeats 7 --json startup.json
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CHILD = """
import sys, time
t_start = time.monotonic()
import unsgran.cli as cli
t_import = time.monotonic()
from unsgran.solver import Simulation
step = Simulation.step
marks = []
def timed_step(self, dt_limit):
    if not marks:
        marks.append(time.monotonic())
    out = step(self, dt_limit)
    if len(marks) == 1:
        marks.append(time.monotonic())
    return out
Simulation.step = timed_step
code = cli.main(["run", sys.argv[1], "--out", sys.argv[2], "-q"])
t_end = time.monotonic()
print("MARKS", t_start, t_import, marks[0], marks[1], t_end, code)
"""

CASE = """
[mesh]
file = "{mesh}"

[release]
expression = "where(x < 0.5, 0.1, 0.0)"

[material]
phi_bed = 0.0
phi_int = 0.0
earth_pressure = "hydrostatic"

[numerics]
order = {order}

[time]
end = 0.02
output_interval = 0.01
"""

IMPORT_SNIPPETS = {
    "python -c pass": "pass",
    "import unsgran": "import unsgran",
    "CLI imports (import unsgran.cli; parser())": "import unsgran.cli as c; c.parser()",
    "runner imports (import unsgran.runner)": "import unsgran.runner",
}
HEAVY = (
    "gmsh",
    "vtk",
    "pyvista",
    "rasterio",
    "matplotlib",
    "xugrid",
    "xarray",
    "meshio",
    "numba",
    "scipy",
    "shapely",
    "pyogrio",
    "pyproj",
    "netCDF4",
    "imageio",
    "tqdm",
    "numpy",
)


def wall(cmd: list[str], env: dict[str, str]) -> float:
    t0 = time.monotonic()
    subprocess.run(cmd, check=True, env=env, capture_output=True)
    return time.monotonic() - t0


def heaviest_imports(snippet: str, env: dict[str, str]) -> dict[str, float]:
    """Cumulative import time [s] of the top-level HEAVY packages that ``snippet`` imports."""
    res = subprocess.run(
        [sys.executable, "-X", "importtime", "-c", snippet], env=env, capture_output=True, text=True
    )
    out = {}
    for line in res.stderr.splitlines():
        parts = [p.strip() for p in line.split("|")]
        if len(parts) == 3 and parts[1].isdigit() and parts[2] in HEAVY:
            out[parts[2]] = int(parts[1]) / 1e6
    return dict(sorted(out.items(), key=lambda kv: -kv[1]))


def run_once(case: Path, out: Path, env: dict[str, str]) -> dict[str, float]:
    t0 = time.monotonic()
    res = subprocess.run(
        [sys.executable, "-c", CHILD, str(case), str(out)], env=env, capture_output=True, text=True
    )
    t1 = time.monotonic()
    line = [ln for ln in res.stdout.splitlines() if ln.startswith("MARKS")]
    if res.returncode != 0 or not line:
        raise RuntimeError(f"the run failed:\n{res.stdout[-2000:]}\n{res.stderr[-3000:]}")
    t_start, t_import, s0, s1, t_end, _ = (float(v) for v in line[0].split()[1:])
    return {
        "interpreter_s": t_start - t0,  # python itself, before the first line
        "imports_s": t_import - t_start,  # import unsgran.cli
        "to_first_step_s": s0 - t0,  # process start to the first step (imports, case, mesh, kernels)
        "first_step_s": s1 - s0,
        "setup_s": s0 - t_import,  # case, mesh, Simulation incl. kernel compile / cache load
        "total_s": t1 - t0,
        "run_s": t_end - s1,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=5, help="processes per import measurement / warm run")
    ap.add_argument("--order", type=int, default=1, choices=[1, 2])
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args(argv)

    from unsgran.geometry import rectangle
    from unsgran.io.meshfile import write_mesh

    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    root = Path(__file__).resolve().parents[1]
    env["PYTHONPATH"] = os.pathsep.join([str(root), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    print(f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}", flush=True)
    result: dict = {"load_average_start": os.getloadavg()}
    with tempfile.TemporaryDirectory(prefix="unsgran-startup-") as tmp:
        tmp = Path(tmp)
        mesh = tmp / "rectangle.msh"
        write_mesh(rectangle(1.0, 0.2, 0.01), mesh)
        case = tmp / "dam.toml"
        case.write_text(CASE.format(mesh=mesh, order=args.order))

        imports = {}
        for name, snippet in IMPORT_SNIPPETS.items():
            times = [wall([sys.executable, "-c", snippet], env) for _ in range(args.repeats)]
            imports[name] = statistics.median(times)
            print(f"  {name:45} median {imports[name]:.3f} s (min {min(times):.3f})", flush=True)
        result["imports_s"] = imports
        result["heaviest_imports_cli_s"] = heaviest_imports("import unsgran.cli as c; c.parser()", env)
        print(
            "  heaviest packages under the CLI imports (cumulative s): "
            + ", ".join(f"{k} {v:.3f}" for k, v in result["heaviest_imports_cli_s"].items()),
            flush=True,
        )

        cold = dict(env, NUMBA_CACHE_DIR=str(tmp / "numba"))
        first = run_once(case, tmp / "out0", cold)
        print(
            f"  first run (empty caches):  to first step {first['to_first_step_s']:.2f} s"
            f" (imports {first['imports_s']:.2f}, set-up incl. compile {first['setup_s']:.2f});"
            f" whole run {first['total_s']:.2f} s",
            flush=True,
        )
        warm = [run_once(case, tmp / f"out{i + 1}", cold) for i in range(args.repeats)]
        med = {k: statistics.median(w[k] for w in warm) for k in warm[0]}
        print(
            f"  second+ runs (median of {args.repeats}): to first step {med['to_first_step_s']:.2f} s"
            f" (imports {med['imports_s']:.2f}, set-up incl. cache load {med['setup_s']:.2f});"
            f" whole run {med['total_s']:.2f} s",
            flush=True,
        )
        result |= {"order": args.order, "first_run": first, "second_runs": warm, "second_run_median": med}
    result["load_average_end"] = os.getloadavg()
    print(f"load average {' '.join(f'{x:.2f}' for x in result['load_average_end'])}")
    if args.json:
        args.json.write_text(json.dumps(result, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
