"""The import layers of unsgran (docs/architecture.md, Layers): a unit (a subpackage, or a
module directly in unsgran/) imports only units of lower layers, units of one layer do
not import each other, and every unit has a layer. Imports inside functions and under
``TYPE_CHECKING`` count as much as module-level ones: a lazy import that goes up is a
cycle too, only a later one. Read from the source with ``ast``; nothing is imported."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "unsgran"

#: Lowest first. The root ``unsgran/__init__.py`` (``unsgran.run``, ``__version__``) is the
#: facade above them all; any unit may read ``unsgran.__version__``, because the root
#: imports nothing of unsgran when it is imported (checked below).
LAYERS: list[tuple[str, ...]] = [
    ("errors",),
    ("layout", "_extras", "argtypes", "progress", "exact", "boundary_kinds", "hydrograph", "jit"),
    ("mesh", "physics", "terrain"),
    ("numerics", "initial", "state", "workspace", "diagnose", "inflow"),
    ("stepper", "recorder", "case"),
    ("loop",),
    ("solver",),
    ("io", "supervise"),
    ("geometry", "viz", "analysis", "validate", "paths"),
    ("products", "preparation"),
    ("results",),
    ("runner",),
    ("ensemble", "paper"),
    ("cli",),
]


def units(package: Path) -> set[str]:
    """The subpackages and top-level modules of ``package`` (a folder)."""
    found = {p.name for p in package.iterdir() if p.is_dir() and (p / "__init__.py").is_file()}
    found |= {p.stem for p in package.glob("*.py") if p.stem != "__init__"}
    return found


def _module_name(path: Path, package: Path) -> tuple[str, bool]:
    """("unsgran.io.export", False) for unsgran/io/export.py; True for an __init__.py."""
    parts = (package.name, *path.relative_to(package).with_suffix("").parts)
    if parts[-1] == "__init__":
        return ".".join(parts[:-1]), True
    return ".".join(parts), False


def imports(path: Path, package: Path) -> list[tuple[str, int, bool]]:
    """Every import of ``path`` as (absolute dotted target, line, at module level), with
    relative imports resolved and ``from X import name`` also yielding ``X.name``."""
    module, is_init = _module_name(path, package)
    here = module.split(".") if is_init else module.split(".")[:-1]
    found: list[tuple[str, int, bool]] = []

    def visit(node: ast.AST, top: bool) -> None:
        for child in ast.iter_child_nodes(node):
            inner = top and not isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda)
            if isinstance(child, ast.Import):
                found.extend((alias.name, child.lineno, top) for alias in child.names)
            elif isinstance(child, ast.ImportFrom):
                base = here[: len(here) - child.level + 1] if child.level else []
                target = ".".join([*base, *([child.module] if child.module else [])])
                found.append((target, child.lineno, top))
                found.extend((f"{target}.{alias.name}", child.lineno, top) for alias in child.names)
            visit(child, inner)

    visit(ast.parse(path.read_text(encoding="utf-8"), str(path)), True)
    return found


def violations(package: Path, layers: list[tuple[str, ...]]) -> list[str]:
    """What breaks the layering of ``package``: one line per unit without a layer, per
    unit in two layers, per import that goes up or sideways, and per import the root
    ``__init__.py`` makes at module level."""
    name = package.name
    rank: dict[str, int] = {}
    problems = []
    for i, layer in enumerate(layers):
        for unit in layer:
            if unit in rank:
                problems.append(f"{unit} is in two layers")
            rank[unit] = i
    on_disk = units(package)
    problems += [
        f"{unit} has no layer: add it to LAYERS and docs/architecture.md"
        for unit in sorted(on_disk - set(rank))
    ]
    problems += [f"{unit} is in LAYERS but not in {package}" for unit in sorted(set(rank) - on_disk)]
    for path in sorted(package.rglob("*.py")):
        rel = path.relative_to(package)
        source = rel.parts[0] if len(rel.parts) > 1 else rel.stem
        seen = set()
        for target, line, top in imports(path, package):
            parts = target.split(".")
            if parts[0] != name:
                continue
            where = f"{name}/{rel.as_posix()}:{line}"
            if source == "__init__":
                if top and len(parts) > 1 and parts[1] in on_disk:
                    problems.append(
                        f"{where}: the root imports {target} at import time; import it inside the function"
                    )
                continue
            if len(parts) == 1 or parts[1] not in rank or parts[1] == source or source not in rank:
                continue  # the root (its __version__), a name, the unit itself, or reported above
            if rank[parts[1]] >= rank[source] and (line, parts[1]) not in seen:
                seen.add((line, parts[1]))
                how = "beside it" if rank[parts[1]] == rank[source] else "above it"
                problems.append(
                    f"{where}: {source} (layer {rank[source]}) imports {'.'.join(parts[:2])}, {how} "
                    f"(layer {rank[parts[1]]}); move the thing imported down, or the importer up"
                )
    return sorted(set(problems))


def test_unsgran_is_layered():
    problems = violations(PACKAGE, LAYERS)
    assert not problems, "import layering broken (docs/architecture.md, Layers):\n" + "\n".join(problems)


def _tree(tmp_path: Path, files: dict[str, str]) -> Path:
    root = tmp_path / "pkg"
    for rel, text in {"__init__.py": "", **files}.items():
        path = root / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return root


TOY_LAYERS = [("low",), ("mid_a", "mid_b"), ("high",)]


@pytest.mark.parametrize(
    "where, text, expected",
    [
        (
            "low/a.py",
            "def f():\n    from pkg.high import g\n",
            "pkg/low/a.py:2: low (layer 0) imports pkg.high, above it",
        ),
        ("low/a.py", "from ..mid_a import x\n", "pkg/low/a.py:1: low (layer 0) imports pkg.mid_a, above it"),
        (
            "mid_a/__init__.py",
            "from pkg import mid_b\n",
            "pkg/mid_a/__init__.py:1: mid_a (layer 1) imports pkg.mid_b, beside it",
        ),
        (
            "low/b.py",
            "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    import pkg.high\n",
            "pkg/low/b.py:3: low",
        ),
        ("__init__.py", "from pkg.high import run\n", "pkg/__init__.py:1: the root imports pkg.high"),
        ("extra.py", "", "extra has no layer"),
    ],
)
def test_the_check_sees_a_bad_import(tmp_path, where, text, expected):
    files = {"low/__init__.py": "", "mid_a/__init__.py": "", "mid_b.py": "", "high.py": "import pkg.low\n"}
    root = _tree(tmp_path, {**files, where: text})
    assert violations(root, TOY_LAYERS) != []
    assert any(p.startswith(expected) for p in violations(root, TOY_LAYERS)), violations(root, TOY_LAYERS)


def test_the_check_passes_downward_imports(tmp_path):
    root = _tree(
        tmp_path,
        {
            "__init__.py": "import importlib\ndef run():\n    from pkg.high import run\n",
            "low/__init__.py": "from pkg import __version__\nfrom . import x\n",
            "low/x.py": "",
            "mid_a/__init__.py": "from pkg.low import x\n",
            "mid_b.py": "import numpy\n",
            "high.py": "from .mid_a import y\nfrom pkg import mid_b\n",
        },
    )
    assert violations(root, TOY_LAYERS) == []
