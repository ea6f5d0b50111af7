"""Initial conditions: thickness from a formula or a raster, as cell averages [m]."""

from __future__ import annotations

import ast
import math

import numpy as np

from unsgran.errors import CaseError
from unsgran.mesh import Mesh

#: the numpy functions a release formula may call, by name
FUNCTIONS = {
    name: getattr(np, name)
    for name in (
        "sin cos tan arcsin arccos arctan arctan2 sinh cosh tanh exp log log10 sqrt abs where "
        "minimum maximum clip hypot floor ceil radians degrees sign heaviside"
    ).split()
}
CONSTANTS = {"pi": np.pi, "e": np.e}
_ALLOWED_NODES = (
    ast.Expression,
    ast.BinOp,
    ast.UnaryOp,
    ast.BoolOp,
    ast.Compare,
    ast.Call,
    ast.Name,
    ast.Load,
    ast.Constant,
    ast.IfExp,
    ast.operator,
    ast.unaryop,
    ast.cmpop,
    ast.boolop,
)


def _sub_barycentric(level: int = 4) -> np.ndarray:
    """Barycentric centroids of the level**2 sub-triangles of a uniform subdivision."""
    pts = []
    for i in range(level):
        for j in range(level - i):
            a = np.array([i, j, level - i - j], float)
            pts.append((3 * a + [1, 1, -2]) / (3 * level))  # upward sub-triangle
            if j < level - i - 1:
                pts.append((3 * a + [2, 2, -4]) / (3 * level))  # downward neighbour
    return np.array(pts)


SUB_POINTS = _sub_barycentric()
#: Longest release formula accepted [characters] (longer ones are rasters in disguise).
MAX_FORMULA_LENGTH = 10_000


def compile_expression(expr: str, names: set[str], where: str):
    """Check a formula uses only arithmetic, comparisons, ``FUNCTIONS`` and ``names``."""
    if len(expr) > MAX_FORMULA_LENGTH:
        raise CaseError(
            f"{where}: the formula has {len(expr)} characters, at most {MAX_FORMULA_LENGTH}; "
            "use a release raster for complicated shapes"
        )
    try:
        tree = ast.parse(expr, mode="eval")
    except SyntaxError as err:
        raise CaseError(f"{where}: cannot parse {expr!r}: {err.msg}") from None
    except (RecursionError, MemoryError):
        raise CaseError(f"{where}: the formula is nested too deeply to parse; simplify it") from None
    known = set(FUNCTIONS) | set(CONSTANTS) | names
    for node in ast.walk(tree):
        if not isinstance(node, _ALLOWED_NODES):
            raise CaseError(f"{where}: {type(node).__name__} is not allowed in a formula ({expr!r})")
        if isinstance(node, ast.Name) and node.id not in known:
            raise CaseError(
                f"{where}: unknown name {node.id!r} in {expr!r}; available: {sorted(names)}, "
                f"constants pi, e and functions {sorted(FUNCTIONS)}"
            )
        if isinstance(node, ast.Call) and not (isinstance(node.func, ast.Name) and node.func.id in FUNCTIONS):
            raise CaseError(f"{where}: only the functions {sorted(FUNCTIONS)} may be called")
        if isinstance(node, ast.Constant):
            if isinstance(node.value, bool) or not isinstance(node.value, int | float):
                raise CaseError(
                    f"{where}: {node.value!r} in {expr!r} is not a number; formulas compute numbers"
                )
            # Integer literals become floats: Python would otherwise evaluate 10**10**10 exactly.
            node.value = float(node.value) if abs(node.value) < 1e308 else math.inf
    try:
        return compile(tree, where, "eval")
    except (RecursionError, MemoryError):
        raise CaseError(f"{where}: the formula is nested too deeply to compile; simplify it") from None


def thickness_from_expression(mesh: Mesh, expr: str, where: str = "[release] expression") -> np.ndarray:
    """Cell averages of a thickness formula [m] over each triangle (16-point rule).

    The formula sees the coordinates x, y, z [m] and every node field of the mesh (for
    chute meshes ``s``, the arclength the paper's initial conditions use), interpolated
    linearly (except fields named like a function or a constant, which do not shadow
    them). Negative values count as 0.
    """
    fields = {"x": mesh.nodes[:, 0], "y": mesh.nodes[:, 1], "z": mesh.nodes[:, 2]}
    # A node field named like a function or constant (``where``, ``e``) does not shadow it:
    # the formula's functions mean the same on every mesh.
    fields.update(
        {
            k: v
            for k, v in mesh.node_data.items()
            if k not in fields and k not in FUNCTIONS and k not in CONSTANTS
        }
    )
    code = compile_expression(expr, set(fields), where)
    tri = mesh.triangles
    env = {name: SUB_POINTS @ values[tri].T for name, values in fields.items()}  # (n_sub, n_cell)
    with np.errstate(all="ignore"):
        try:
            value = eval(code, {"__builtins__": {}}, {**FUNCTIONS, **CONSTANTS, **env})  # noqa: S307
            value = np.broadcast_to(np.asarray(value, dtype=float), (len(SUB_POINTS), len(tri)))
        except Exception as err:  # the formula is the user's: any failure is an input error
            hint = (
                "; use where(condition, a, b) instead of if/else, and/or" if "truth value" in str(err) else ""
            )
            raise CaseError(f"{where}: cannot evaluate {expr!r}: {type(err).__name__}: {err}{hint}") from None
    if not np.isfinite(value).all():
        raise CaseError(f"{where}: {expr!r} gives NaN or infinite values on the mesh")
    return np.maximum(value, 0.0).mean(axis=0)


def to_bed_normal(mesh: Mesh, thickness: np.ndarray, measured: str) -> np.ndarray:
    """Convert a thickness measured vertically to the bed-normal thickness (h_n = h_v cos)."""
    if measured == "normal":
        return thickness
    return thickness * mesh.cell_normal[:, 2]
