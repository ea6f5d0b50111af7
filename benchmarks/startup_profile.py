"""Where a warm start goes: the time from process start to the first step of
``unsgran run``, item by item, with the kernels in Numba's cache.

Each repeat is a fresh Python process that imports, one after the other, numpy, numba,
meshio and unsgran's modules (``unsgran.cli``, ``solver``, ``runner``), then runs
``unsgran.cli.main(["run", CASE, ...])`` on startup.py's dam-break case up to its first
time step. Timed (monotonic clock, which parent and child share): the interpreter's own
start-up (process start to the child's first line); each import group; Numba's set-up
on the first call of a compiled function (the outermost ``BaseContext.refresh``: it
imports Numba's implementation modules, and through numba.np.arraymath's BLAS check
``scipy.linalg``, timed on its own); the load of every kernel from the cache (its
dispatcher's ``compile``, without that set-up); the kernels' first calls without their
loads (argument typing, the run, the start of Numba's threads); and the rest of
``cli.main`` up to the first step (argument parser with its modules, case, mesh read and
built, stepper, state). Printed: the median and minimum of each item over the repeats.
A first process fills the caches (Numba's, in a fresh folder, and Python's bytecode:
``PYTHONDONTWRITEBYTECODE`` is left out, as in startup.py) and is not counted.

    python benchmarks/startup_profile.py [--repeats 7] [--threads 1] [--json out.json]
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

sys.path.insert(0, str(Path(__file__).resolve().parent))
from startup import CASE  # noqa: E402  (the same case as startup.py)

CHILD = r"""
import json, sys, time
T0 = float(sys.argv[3])  # the parent's clock when it started this process
T1 = time.monotonic()
t = {}
def lap(name, t0):
    t[name] = t.get(name, 0.0) + time.monotonic() - t0
t0 = time.monotonic(); import numpy; lap("import numpy", t0)
t0 = time.monotonic(); import numba, numba.np.linalg; lap("import numba", t0)
t0 = time.monotonic(); import meshio; lap("import meshio", t0)
t0 = time.monotonic(); import unsgran.cli, unsgran.solver, unsgran.runner; lap("import unsgran", t0)

from numba.core import base, dispatcher
from unsgran.solver import Simulation

blas_check = numba.np.linalg.ensure_blas
def ensure_blas():
    t0 = time.monotonic()
    try:
        return blas_check()
    finally:
        lap("scipy.linalg", t0)
numba.np.linalg.ensure_blas = ensure_blas

refresh, depth = base.BaseContext.refresh, [0]
def timed_refresh(self):  # it recurses: only the outermost call is timed
    t0 = time.monotonic()
    depth[0] += 1
    try:
        return refresh(self)
    finally:
        depth[0] -= 1
        if not depth[0]:
            lap("refresh", t0)
base.BaseContext.refresh = timed_refresh

def timed(method, key):
    def wrapper(self, *args, **kwargs):
        t0, r0 = time.monotonic(), t.get("refresh", 0.0)
        out = method(self, *args, **kwargs)
        t[f"{key} {self.py_func.__name__}"] = time.monotonic() - t0 - (t.get("refresh", 0.0) - r0)
        return out
    return wrapper
dispatcher.Dispatcher.compile = timed(dispatcher.Dispatcher.compile, "load")
dispatcher.Dispatcher._compile_for_args = timed(dispatcher.Dispatcher._compile_for_args, "call")

class FirstStep(Exception):
    pass
def first_step(self, dt_limit):
    raise FirstStep
Simulation.step = first_step
t0 = time.monotonic()
try:
    unsgran.cli.main(["run", sys.argv[1], "--out", sys.argv[2], "-q"])
except FirstStep:
    pass
lap("cli.main", t0)
t["total"] = time.monotonic() - T0
t["interpreter"] = T1 - T0
print("TIMES " + json.dumps(t))
"""


def items(t: dict[str, float]) -> dict[str, float]:
    """The profile's items [s] from one process's raw times ``t`` (CHILD's TIMES)."""
    kernels = sorted(k.split(" ", 1)[1] for k in t if k.startswith("load "))
    loads = sum(t[f"load {k}"] for k in kernels)
    calls = sum(t[f"call {k}"] for k in kernels)
    imports = ("import numpy", "import numba", "import meshio", "import unsgran")
    out = {"process start to the first step": t["total"]}
    out["interpreter start-up (python, site)"] = t["interpreter"]
    out |= {k: t[k] for k in imports}
    out["numba set-up at the first call (BaseContext.refresh)"] = t["refresh"]
    out["  of which import scipy.linalg (numba.np.arraymath's BLAS check)"] = t.get("scipy.linalg", 0.0)
    out[f"kernel loads from the cache ({len(kernels)})"] = loads
    out |= {f"  {k}": t[f"load {k}"] for k in kernels}
    out["first calls of the kernels, loads excluded (argument typing, run, threads)"] = calls - loads
    out["rest of the set-up (parser, case, mesh, stepper, state)"] = t["cli.main"] - t["refresh"] - calls
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--threads", type=int, default=None, help="NUMBA_NUM_THREADS (default: Numba's)")
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args(argv)

    from unsgran.geometry import rectangle
    from unsgran.io.meshfile import write_mesh

    root = Path(__file__).resolve().parents[1]
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    env["PYTHONPATH"] = os.pathsep.join([str(root), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    if args.threads:
        env["NUMBA_NUM_THREADS"] = str(args.threads)
    print(f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}", flush=True)
    runs = []
    with tempfile.TemporaryDirectory(prefix="unsgran-startup-profile-") as tmp:
        tmp = Path(tmp)
        mesh = tmp / "rectangle.msh"
        write_mesh(rectangle(1.0, 0.2, 0.01), mesh)
        case = tmp / "dam.toml"
        case.write_text(CASE.format(mesh=mesh, order=1))
        env["NUMBA_CACHE_DIR"] = str(tmp / "numba")
        for k in range(args.repeats + 1):  # the first fills the caches
            cmd = [sys.executable, "-c", CHILD, str(case), str(tmp / f"out{k}"), repr(time.monotonic())]
            res = subprocess.run(cmd, env=env, capture_output=True, text=True)
            line = [ln for ln in res.stdout.splitlines() if ln.startswith("TIMES ")]
            if res.returncode != 0 or not line:
                raise RuntimeError(f"the run failed:\n{res.stdout[-2000:]}\n{res.stderr[-3000:]}")
            if k:
                runs.append(json.loads(line[0][len("TIMES ") :]))
    table = {name: [items(r)[name] for r in runs] for name in items(runs[0])}
    width = max(len(n) for n in table)
    print(f"median and min [ms] over {args.repeats} warm processes")
    for name, values in table.items():
        print(f"  {name:{width}}  {1e3 * statistics.median(values):7.1f}  {1e3 * min(values):7.1f}")
    if args.json:
        result = {"load_average_end": os.getloadavg(), "items_s": table}
        args.json.write_text(json.dumps(result, indent=1) + "\n")
    print(f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
