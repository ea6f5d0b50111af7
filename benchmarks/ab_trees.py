"""A/B throughput of two source trees (e.g. main and a branch), timed alternately block by
block in one run.

One worker process per tree (``PYTHONPATH`` = the tree, its own ``NUMBA_CACHE_DIR``) loads
that tree's ``benchmarks/throughput.py``, builds every configuration (case, order, scheme,
threads) on the same cached mesh and warms it up. Then, round after round, this process
asks the workers in turn to time one block of the same configuration, swapping which tree
goes first every round, so that both see the same stretch of machine load. With a fixed
number of steps per block the two trees step the same states (if they compute the same
numbers). Printed and written (``--json``): per configuration the median rate of each
tree [triangle-updates/s], the ratio of the medians (B / A) and the median of the
per-round ratios.

    python benchmarks/ab_trees.py /tmp/main-clone . --order 1,2 --threads 1 --rounds 9
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

WORKER = r"""
import importlib.util, json, sys
reply = sys.stdout
sys.stdout = sys.stderr  # what the benchmark prints goes to stderr; the replies to stdout
spec = importlib.util.spec_from_file_location("throughput", sys.argv[1])
tp = importlib.util.module_from_spec(spec)
sys.modules["throughput"] = tp  # its dataclasses look their module up
spec.loader.exec_module(tp)
configs = json.loads(sys.argv[2])
benches = []
for c in configs:
    mesh = tp.mesh_for(c["size"], tp.CASE_SLOPE[c["case"]], tp.Path(c["mesh_cache"]), c["renumber"])
    benches.append(tp.Bench(c["case"], mesh, c["scheme"], c["order"], c["threads"], c["renumber"],
                            c["steps"], c["warmup"], 0.5))
    print(json.dumps({"built": len(benches), "setup_s": benches[-1].setup, "unsgran": tp.L.__file__}),
          file=reply, flush=True)
for line in sys.stdin:
    i = int(line)
    b = benches[i]
    b.time_block(0.0)
    print(json.dumps({"rate": b.rates[-1], "others": b.others[-1]}), file=reply, flush=True)
"""
WIDTHS = (3, 3, 7, 7, 6, 9, 11)  # columns after case and scheme


def start(tree: Path, cache: Path, configs: list[dict]) -> subprocess.Popen:
    """The worker of ``tree``, in that folder (``python -c`` puts the current folder first on
    the module path)."""
    env = dict(os.environ, PYTHONPATH=str(tree), NUMBA_CACHE_DIR=str(cache))
    script = tree / "benchmarks" / "throughput.py"
    return subprocess.Popen(
        [sys.executable, "-c", WORKER, str(script), json.dumps(configs)],
        env=env,
        cwd=tree,
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )


def ask(worker: subprocess.Popen, i: int) -> dict:
    assert worker.stdin is not None and worker.stdout is not None
    worker.stdin.write(f"{i}\n")
    worker.stdin.flush()
    return json.loads(worker.stdout.readline())


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("tree_a", type=Path)
    ap.add_argument("tree_b", type=Path)
    ap.add_argument("--cases", default="sh")
    ap.add_argument("--order", default="1,2")
    ap.add_argument("--scheme", default="wave-propagation")
    ap.add_argument("--threads", default="1")
    ap.add_argument("--size", type=int, default=50_000)
    ap.add_argument("--renumber", default="hilbert")
    ap.add_argument("--steps", type=int, default=20, help="steps per block (the same for both trees)")
    ap.add_argument("--warmup", type=int, default=10)
    ap.add_argument("--rounds", type=int, default=9)
    ap.add_argument("--cache-a", type=Path, default=None, help="NUMBA_CACHE_DIR of tree A")
    ap.add_argument("--cache-b", type=Path, default=None, help="NUMBA_CACHE_DIR of tree B")
    ap.add_argument("--mesh-cache", type=Path, default=Path(tempfile.gettempdir()) / "unsgran-bench-meshes")
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args(argv)

    configs = [
        {
            "case": case,
            "scheme": scheme,
            "order": int(order),
            "threads": int(thr),
            "size": args.size,
            "renumber": args.renumber,
            "steps": args.steps,
            "warmup": args.warmup,
            "mesh_cache": str(args.mesh_cache),
        }
        for case in args.cases.split(",")
        for scheme in args.scheme.split(",")
        for order in args.order.split(",")
        for thr in args.threads.split(",")
    ]
    trees = {"A": args.tree_a.resolve(), "B": args.tree_b.resolve()}
    caches = {"A": args.cache_a, "B": args.cache_b}
    workers = {}
    for name, tree in trees.items():
        cache = caches[name] or tree / ".cache" / "numba"
        workers[name] = start(tree, cache, configs)
        for _ in configs:  # build one tree at a time: compilation is not timed
            line = workers[name].stdout.readline()
            if not line:
                raise RuntimeError(f"the worker of {tree} failed (its error is above)")
            print(f"  {name} {line.strip()}", flush=True)
    rates: dict[str, list[list[float]]] = {n: [[] for _ in configs] for n in trees}
    others: dict[str, list[list[float | None]]] = {n: [[] for _ in configs] for n in trees}
    for r in range(args.rounds):
        order = ("A", "B") if r % 2 == 0 else ("B", "A")
        for i in range(len(configs)):
            for name in order:
                out = ask(workers[name], i)
                rates[name][i].append(out["rate"])
                others[name][i].append(out["others"])
        print(f"  round {r + 1}/{args.rounds} done; load {os.getloadavg()[0]:.2f}", flush=True)
    for w in workers.values():
        assert w.stdin is not None
        w.stdin.close()
        w.wait()
    rows = []
    print(f"\nA = {trees['A']}\nB = {trees['B']}\nmedians over {args.rounds} blocks of {args.steps} steps")
    head = ("case", "scheme", "ord", "thr", "A M/s", "B M/s", "B/A", "per-round", "others")
    print(f"{head[0]:5} {head[1]:17} " + " ".join(f"{h:>{w}}" for h, w in zip(head[2:], WIDTHS, strict=True)))
    for i, c in enumerate(configs):
        a, b = rates["A"][i], rates["B"][i]
        per_round = statistics.median(y / x for x, y in zip(a, b, strict=True))
        load = [o for n in trees for o in others[n][i] if o is not None]
        row = c | {
            "median_a": statistics.median(a),
            "median_b": statistics.median(b),
            "ratio_of_medians": statistics.median(b) / statistics.median(a),
            "median_per_round_ratio": per_round,
            "rates_a": a,
            "rates_b": b,
            "others_min": min(load, default=None),
            "others_max": max(load, default=None),
        }
        rows.append(row)
        span = f"{row['others_min']:.2f}-{row['others_max']:.2f}" if load else "?"
        cells = (
            c["order"],
            c["threads"],
            f"{row['median_a'] / 1e6:.2f}",
            f"{row['median_b'] / 1e6:.2f}",
            f"{row['ratio_of_medians']:.3f}",
            f"{per_round:.3f}",
            span,
        )
        line = " ".join(f"{v:>{w}}" for v, w in zip(cells, WIDTHS, strict=True))
        print(f"{c['case']:5} {c['scheme']:17} {line}")
    if args.json:
        payload = {"trees": {k: str(v) for k, v in trees.items()}, "rows": rows}
        args.json.write_text(json.dumps(payload, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
