"""Mesh build parameters checked before gmsh sees them, and what a mesh would cost.

gmsh given a NaN length meshes for ever, given an infinite size aborts the interpreter,
and given a tiny size fills the memory; so every numeric argument of ``[mesh] build`` (and
of ``unsgran mesh``) is checked to be finite and in range, and the number of triangles the
mesh would have is estimated from its area and edge length and compared against a limit
the user can raise (``max_elements`` in ``[mesh] build``, ``unsgran mesh --max-elements``).
DEM meshes (``kind = "dem"``) estimate their own count from their size grid
(:mod:`unsgran.geometry.sizing`); here their numbers are checked only.
"""

from __future__ import annotations

import math

from unsgran.errors import CaseError

#: Default largest mesh built [triangles] (the paper's meshes have 80,000): the same as
#: :data:`unsgran.geometry.sizing.DEFAULT_MAX_ELEMENTS` (not imported: that needs shapely).
DEFAULT_MAX_ELEMENTS = 500_000
#: Triangles per unit of area / size^2: equilateral triangles of edge s have area sqrt(3)/4 s^2.
TRIANGLES_PER_SIZE2 = 4.0 / math.sqrt(3.0)
#: Memory per triangle [bytes] to mesh and run (gmsh, topology, state, outputs), roughly.
BYTES_PER_CELL = 2_000
#: Coordinates (lengths, corners) beyond this magnitude [m] are no terrain on Earth.
MAX_COORDINATE = 1e9

# Numeric arguments of the builders: name -> (low, high, inclusive low?) [m or degrees].
_LENGTH = (0.0, MAX_COORDINATE, False)
_CORNER = (-MAX_COORDINATE, MAX_COORDINATE, True)
RANGES = {
    "size": _LENGTH,
    "lx": _LENGTH,
    "ly": _LENGTH,
    "x0": _CORNER,
    "y0": _CORNER,
    "slope_deg": (0.0, 90.0, True),
    # kind = "dem" (SizeSpec)
    "refine_release": _LENGTH,
    "refine_distance": _LENGTH,
    "steep_size": _LENGTH,
    "steep_angle": (0.0, 90.0, False),
    "max_turn": (0.0, 180.0, False),
    "max_elements": (1.0, 1e15, True),
}
#: Areas [m^2] of the fixed domains of the paper's builders (unsgran.geometry.paper).
CHUTE_AREAS = {"flume": 2.2 * 0.2, "plane": 2.2 * 0.6}


def cost(cells: float) -> str:
    """'about N triangles (~M GB of memory)' for an estimated number of triangles."""
    gb = cells * BYTES_PER_CELL / 1e9
    return f"about {cells:.3g} triangles (~{gb:.3g} GB of memory to mesh and run it)"


def check_number(name: str, value, where: str) -> None:
    """A builder argument is a finite number in its range (:data:`RANGES`)."""
    if name not in RANGES or isinstance(value, bool) or not isinstance(value, int | float):
        return
    lo, hi, closed = RANGES[name]
    ok = math.isfinite(value) and (value >= lo if closed else value > lo) and value < hi
    if not ok:
        low = f"[{lo:g}" if closed else f"({lo:g}"
        raise CaseError(f"{where}: {name} = {value!r}; expected a finite number in {low}, {hi:g})")


def estimate_cells(kind: str, build: dict) -> float | None:
    """Estimated number of triangles of a build, or None when it cannot be told cheaply."""
    if kind == "rectangle" and all(isinstance(build.get(k), int | float) for k in ("lx", "ly", "size")):
        return TRIANGLES_PER_SIZE2 * build["lx"] * build["ly"] / build["size"] / build["size"]
    if kind in CHUTE_AREAS:
        from unsgran.geometry._common import DEFAULT_FLUME_SIZE, DEFAULT_PLANE_SIZE

        default = DEFAULT_FLUME_SIZE if kind == "flume" else DEFAULT_PLANE_SIZE
        size = build.get("size", default)
        if not isinstance(size, int | float):
            return None
        factor = 1.3 if build.get("obelisk") == "bump" else 1.0  # the refinement around the bump
        return factor * TRIANGLES_PER_SIZE2 * CHUTE_AREAS[kind] / size / size  # no underflow to 0
    return None


def check_build(kind, build: dict, where: str, option: str = "max_elements in [mesh] build") -> None:
    """:class:`CaseError` for a build argument out of range, or a mesh estimated above
    ``build["max_elements"]`` (default :data:`DEFAULT_MAX_ELEMENTS`) triangles.

    ``where`` starts the message (e.g. ``"case.toml: [mesh] build"``); ``option`` is how
    the user raises the limit.
    """
    for name, value in build.items():
        check_number(name, value, where)
    limit = build.get("max_elements", DEFAULT_MAX_ELEMENTS)
    try:
        cells = estimate_cells(kind, build) if isinstance(kind, str) else None
    except (ZeroDivisionError, OverflowError):
        cells = math.inf
    if cells is not None and not cells <= limit:
        raise CaseError(
            f"{where}: this mesh would have {cost(cells)}, more than max_elements = {limit:,.0f}; use a "
            f"larger size, or raise {option} if you mean it"
        )
