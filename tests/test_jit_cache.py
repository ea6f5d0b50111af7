"""The on-disk kernel cache: a pass compiled afresh next to cached callees runs, and no
entry outlives a change to the sources it was compiled from.

A run compiles a pass for the first time while the callees it inlines come from the
cache whenever its own file changed since the cache was written, or it is a pass no run
with this cache needed before (a boundary kind, entrainment). The thread-count intrinsic
in :func:`unsgran.numerics.blocks.block` is then linked before any parallel loop has
started Numba's threading layer, which LLVM answers by aborting the process unless
:mod:`unsgran.numerics.blocks` has started the layer at import.
"""

from __future__ import annotations

import ast
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

from unsgran import jit

# A parallel loop of its own (never cached) over cached ``block``/``n_blocks``: the second
# process loads them from the cache and compiles the loop afresh.
SCRIPT = textwrap.dedent(
    """
    import numpy as np
    from numba import njit, prange
    from unsgran.numerics.blocks import block, n_blocks

    @njit(parallel=True)
    def total(x):
        s = 0.0
        for b in prange(n_blocks(len(x))):
            start, stop = block(b, len(x))
            for i in range(start, stop):
                s += x[i]
        return s

    print(total(np.ones(10_000)))
    """
)


def test_fresh_pass_over_cached_callees(tmp_path):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    for run in ("fills the cache", "loads from it"):
        done = subprocess.run(
            [sys.executable, "-c", SCRIPT], env=env, capture_output=True, text=True, timeout=300
        )
        assert done.returncode == 0, f"the run that {run}: {done.stderr[-2000:]}"
        assert done.stdout.split() == ["10000.0"]


def test_kernel_sources_cover_what_kernels_import():
    """Every unsgran module a module with compiled code imports is one of the sources the
    cache is keyed to (:data:`unsgran.jit.KERNEL_SOURCES`)."""
    package = Path(jit.__file__).resolve().parent
    files = set(jit.kernel_files())
    compiled = [
        p for p in sorted(files) if any(w in p.read_text() for w in ("njit", "per_item", "@intrinsic"))
    ]
    assert len(compiled) >= 20
    for path in compiled:
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("unsgran"):
                names = [node.module + "." + a.name for a in node.names]
            elif isinstance(node, ast.Import):
                names = [a.name for a in node.names if a.name.startswith("unsgran")]
            else:
                continue
            for name in names:  # a module, or a name in one: the longest prefix that is a file
                parts = name.split(".")[1:]
                for n in range(len(parts), -1, -1):
                    base = package.joinpath(*parts[:n])
                    candidate = base / "__init__.py" if base.is_dir() else base.with_suffix(".py")
                    if candidate.is_file():
                        break
                assert candidate in files, f"{path.name} imports {name} ({candidate}), not in KERNEL_SOURCES"


# A cached kernel that reads a constant of unsgran.layout, in a copy of the package.
PROBE = textwrap.dedent(
    """
    from numba import njit
    from unsgran.layout import PROBE_VALUE

    @njit(cache=True)
    def probe():
        return PROBE_VALUE
    """
)


def test_cache_follows_the_constants_it_compiled_in(tmp_path):
    """An entry whose own file did not change is recompiled when another kernel source
    did: here the constant it reads (Numba's own key would load the old value)."""
    package = Path(jit.__file__).resolve().parent
    copy = tmp_path / "src" / "unsgran"
    shutil.copytree(package, copy, ignore=shutil.ignore_patterns("__pycache__"))
    (copy / "numerics" / "probe.py").write_text(PROBE)
    layout = copy / "layout.py"
    original = layout.read_text()
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    code = "from unsgran.numerics.probe import probe; print(probe())"
    for value in (1, 2):
        layout.write_text(original + f"\nPROBE_VALUE = {value}\n")
        done = subprocess.run(
            [sys.executable, "-c", code],
            env=env,
            cwd=copy.parent,
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert done.returncode == 0, done.stderr[-2000:]
        assert done.stdout.split() == [str(value)]


def test_every_cached_kernel_is_keyed_to_the_kernel_sources():
    import importlib

    from numba.core.registry import CPUDispatcher

    package = Path(jit.__file__).resolve().parent
    seen = 0
    for path in jit.kernel_files():
        name = "unsgran." + ".".join(path.relative_to(package).with_suffix("").parts)
        module = importlib.import_module(name.removesuffix(".__init__"))
        for obj in vars(module).values():
            if (
                isinstance(obj, CPUDispatcher)
                and obj.__module__ == module.__name__
                and obj._cache is not None
            ):
                locator = getattr(obj._cache, "_impl", None)
                if locator is None:  # NullCache: not cached
                    continue
                assert type(locator._locator) in jit.KERNEL_LOCATORS, f"{name}.{obj.__name__}"
                seen += 1
    assert seen >= 50
