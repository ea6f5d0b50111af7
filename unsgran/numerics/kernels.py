"""Kernel templates: the edge and cell passes of one time step, gathered from their modules.

These are plain Python functions written against a few free names — the plug-in seams:

- ``riemann``: an edge solver of :mod:`unsgran.numerics.riemann`;
- ``basal_stress``: a rheology of :mod:`unsgran.physics.rheology`;
- ``earth_pressure``: an earth-pressure law of :mod:`unsgran.physics.earth_pressure`;
- ``pore_ratio`` and ``pore_relax``: a pore-pressure closure of :mod:`unsgran.physics.pore`.

The two schemes share one binding: they differ in the interior edge pass and in the
weight ``phys[PH_SOURCE]`` of the explicit cell source (0 for wave propagation, which
folds gravity into the edge flux differences).

:mod:`unsgran.numerics.bind` binds the names once per run configuration by writing a
small module that imports the chosen functions under these names and compiles these
templates with Numba there (``cache=True``, so a second run starts from the cache).
Nothing is chosen by branching inside the loops.

Passes of a step (all race-free; the parallel ones split their items into blocks that
are spread over the threads, see :func:`n_blocks`):
0. at order 2, the gradient pass (parallel over cells): the limited linear reconstruction
   of every wet cell, written as midpoint states per edge and side (``recon``);
1. edge passes (interior, wall, open; parallel over edges): per edge the mass and pore
   fluxes left -> right and the momentum fluctuations into each side, from the states
   rotated into the edge frame;
2. the CFL time step from the edge wave speeds;
3. the cell pass (parallel over cells): gather the three edges, apply the explicit
   sources and basal friction (which never reverses the velocity), update primitives.
If the cell pass finds a negative thickness, ``drain_outflows`` scales down the outflows
of the cells that would empty (mass stays conserved) and the cell pass is redone.

Where they live (one responsibility each; every template registers itself in
:data:`TEMPLATES` when its module is imported):

- :mod:`~unsgran.numerics.templates`: the ``template`` marker, the seam placeholders,
  edge-frame rotations and the load-balanced parallel blocks;
- :mod:`~unsgran.numerics.active`: the quiet (empty) cells the passes skip;
- :mod:`~unsgran.numerics.edge_flux`: the flux of one interior edge (first order and
  reconstructed);
- :mod:`~unsgran.numerics.rest`: static friction of resting material (rest and release
  passes; plain Numba functions, called directly);
- :mod:`~unsgran.numerics.balance`: the hydrostatic fraction of each cell (plain Numba);
- :mod:`~unsgran.numerics.edge_passes`: the interior edge passes of the two schemes;
- :mod:`~unsgran.numerics.boundaries`: the wall and open edge passes;
- :mod:`~unsgran.numerics.gradient`: the second-order gradient pass;
- :mod:`~unsgran.numerics.cells`: the cell passes, Heun's average, entrainment and the
  positivity drain.

The module that :mod:`unsgran.numerics.bind` writes imports every name of each of them
(:data:`MODULES`).
"""

from __future__ import annotations

from unsgran.numerics import (
    active,
    balance,
    boundaries,
    cells,
    edge_flux,
    edge_passes,
    gradient,
    rest,
    templates,
)
from unsgran.numerics.templates import TEMPLATES

#: The modules that hold kernel templates and helpers, lowest layer first: importing
#: them registers their templates in :data:`TEMPLATES`; the bound module imports every
#: name of each, and their sources key the cache.
MODULES = (templates, active, edge_flux, balance, boundaries, rest, edge_passes, gradient, cells)

__all__ = ["MODULES", "TEMPLATES"]
