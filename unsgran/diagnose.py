"""What a numerical fault message says: the cells, their states and their neighbours'.

Every message names cells by the mesh file's ids (``Mesh.file_cell``), also when the
solver works in a renumbered order (``[mesh] reorder``), and so do the ``cells`` of the
:class:`NumericalError` raised with it. The time stepper (a step that fails), the guard of
:mod:`unsgran.supervise` (a state or a time step that goes wrong between steps) and the
energy bound all describe cells through :func:`describe_cell` and :func:`file_ids`.
"""

from __future__ import annotations

import numpy as np

from unsgran import layout as L
from unsgran.errors import NumericalError
from unsgran.mesh import Mesh

#: What every fault message suggests last.
ADVICE = "Try a smaller [numerics] cfl, a larger h_dry, or check the mesh around that cell."


def file_ids(mesh: Mesh, cells):
    """The mesh file's ids of solver cells: an int for one cell, else a sorted array."""
    if np.ndim(cells) == 0:
        return int(mesh.file_cell[int(cells)])
    return np.sort(mesh.file_cell[np.asarray(cells, dtype=np.int64)])


def neighbours(mesh: Mesh, c: int) -> list[int]:
    """The solver cells that share an edge with solver cell ``c``, in the order of their
    file ids."""
    topo = mesh.topology
    nbrs = {int(x) for x in topo.edge_cells[topo.cell_edges[c]].ravel() if x >= 0 and x != c}
    return sorted(nbrs, key=lambda n: mesh.file_cell[n])


def first_bad(mesh: Mesh, bad: np.ndarray) -> int:
    """Of the solver cells ``bad``, the one with the lowest file id."""
    return int(bad[np.argmin(mesh.file_cell[bad])])


def describe_cell(mesh: Mesh, q: np.ndarray, c: int) -> str:
    """Solver cell ``c``, its state in ``q`` and its neighbours', named by the file's ids."""
    nbrs = neighbours(mesh, c)
    xyz = mesh.centroid_of(c).round(5).tolist()
    return (
        f"cell {file_ids(mesh, c)} at {xyz} has state (h, hu, hv, hp) = {q[c].tolist()}, "
        f"neighbours {[file_ids(mesh, n) for n in nbrs]}: {[q[n].tolist() for n in nbrs]}"
    )


def step_fault(
    mesh: Mesh, time: float, step: int, dt: float, q: np.ndarray, q_new: np.ndarray
) -> NumericalError:
    """The fault of a stage from ``q`` to ``q_new`` (some cells negative or non-finite
    after the positivity safeguard): step ``step`` at ``time`` [s] with ``dt`` [s]."""
    bad = np.flatnonzero(~np.isfinite(q_new).all(axis=1) | (q_new[:, L.H] < 0))
    c = first_bad(mesh, bad)
    nbrs = neighbours(mesh, c)
    message = (
        f"numerical fault at t = {time:.6g} s, step {step}, dt = {dt:.3g} s: "
        f"{bad.size} cells with negative or non-finite state, first cell {file_ids(mesh, c)} at "
        f"{mesh.centroid_of(c).round(5).tolist()}: before {q[c].tolist()}, after {q_new[c].tolist()}; "
        f"neighbours {[file_ids(mesh, n) for n in nbrs]}: {[q[n].tolist() for n in nbrs]}. {ADVICE}"
    )
    return NumericalError(message, dt=dt, cells=tuple(file_ids(mesh, bad)[:10].tolist()))


def state_fault(mesh: Mesh, q: np.ndarray, time: float, steps: int, what: str, dt: float) -> str:
    """Message naming the cells whose state ``q`` after step ``steps`` is non-finite or
    negative (``what`` says how it was found)."""
    bad = np.flatnonzero(~np.isfinite(q).all(axis=1) | ~(q[:, L.H] >= 0))
    if bad.size == 0:  # finite values whose sum overflows: name the largest
        bad = np.array([int(np.argmax(np.abs(q).max(axis=1)))])
        what = "values so large that their sum overflows"
    return (
        f"numerical fault at t = {time:.6g} s, step {steps}, dt = {dt:.3g} s: {what} in "
        f"{bad.size} cells ({file_ids(mesh, bad)[:10].tolist()}); "
        f"{describe_cell(mesh, q, first_bad(mesh, bad))}. {ADVICE}"
    )


def collapse(
    mesh: Mesh, q: np.ndarray, rate: np.ndarray, edge_cells: np.ndarray, time: float, steps: int, dt: float
) -> str:
    """Message for a CFL step ``dt`` [s] collapsing towards zero: the edge with the fastest
    wave (``rate`` [1/s] per solver edge, whose cells are ``edge_cells``)."""
    e = int(np.argmax(rate))
    cells = [int(c) for c in edge_cells[e] if c >= 0]
    where = "; ".join(describe_cell(mesh, q, c) for c in cells)
    return (
        f"numerical fault at t = {time:.6g} s, step {steps}: the CFL time step collapsed to "
        f"dt = {dt:.3g} s — the solution is blowing up. Fastest wave at the edge between cells "
        f"{[file_ids(mesh, c) for c in cells]}: {where}. Try a smaller [numerics] cfl or check the "
        "mesh there (slivers, spikes in the DEM)."
    )
