"""The passes of one time step, by name: the Numba kernels the stepper calls.

Each pass is an ordinary ``@njit(cache=True)`` function of the module that holds it; this
module only gathers them. A pass takes the geometry, the parameters and the scratch buffers
grouped (``geo``, ``par``, ``buf``: :mod:`unsgran.numerics.args`). The plug-in seams are
integer kinds in ``par``, chosen once per run by the stepper: ``solver`` (the Riemann
solver, :data:`unsgran.numerics.riemann.SOLVERS`) for the edge passes, ``rheo_kind`` (the
basal rheology, :mod:`unsgran.physics.rheology`) and ``pore_kind`` (the pore-pressure
closure, :mod:`unsgran.physics.pore`) for the cell passes; the earth-pressure law is one function
(:func:`unsgran.physics.earth_pressure.active_passive`). Inside the passes small
dispatchers (:func:`~unsgran.numerics.riemann.riemann`,
:func:`~unsgran.physics.rheology.basal_stress`, :func:`~unsgran.physics.pore.pore_ratio`,
:func:`~unsgran.physics.pore.pore_relax`) branch on the kind; they and every other
per-edge and per-cell function are compiled once each and inlined by LLVM
(:func:`unsgran.jit.per_item`). So one compiled pass serves
every combination of seams, and Numba's on-disk cache (``NUMBA_CACHE_DIR``, by default
``__pycache__`` next to the modules) holds it for the next process.

Every cache entry is keyed to the contents of all kernel sources (:mod:`unsgran.jit`),
so a change to a function a pass inlines recompiles the pass.

The two schemes differ in the interior edge pass and in the weight
``phys[PH_SOURCE]`` of the explicit cell source (0 for wave propagation, which folds
gravity into the edge flux differences).

Passes of a step (all race-free; the parallel ones split their items into blocks that
are spread over the threads, see :func:`unsgran.numerics.blocks.n_blocks`):
0. the prepare pass (parallel over cells): per cell the velocity divergence and the
   pressure coefficient from its current velocities, with wave propagation the
   hydrostatic fraction, at order 2 the limited linear reconstruction of every wet cell,
   written as midpoint states per edge and side (``recon``); the stepper runs it on
   every state once its velocities are complete, so it ends a step;
1. edge passes (interior, wall, open; parallel over edges): per edge the mass and pore
   fluxes left -> right and the momentum fluctuations into each side, from the states
   rotated into the edge frame;
2. the CFL time step from the edge wave speeds;
3. the cell pass (parallel over cells): gather the three edges, apply the explicit
   sources and basal friction (which never reverses the velocity), update primitives.
If the cell pass finds a negative thickness, ``drain_outflows`` scales down the outflows
of the cells that would empty (mass stays conserved) and the cell pass is redone.

Where they live (one responsibility each):

- :mod:`~unsgran.numerics.frame`: edge-frame rotations and the empty edge;
- :mod:`~unsgran.numerics.blocks`: the load-balanced parallel blocks;
- :mod:`~unsgran.numerics.prefetch`: the prefetch of the rows the passes gather;
- :mod:`~unsgran.numerics.active`: the quiet (empty) cells the passes skip;
- :mod:`~unsgran.numerics.prepare`: the prepare pass, of the per-cell functions of
  :mod:`~unsgran.numerics.deformation` (a cell's velocity divergence and earth
  pressure), :mod:`~unsgran.numerics.balance` (its hydrostatic fraction) and
  :mod:`~unsgran.numerics.gradient` (its second-order reconstruction);
- :mod:`~unsgran.numerics.edge_flux`: the flux of one interior edge (first order and
  reconstructed);
- :mod:`~unsgran.numerics.rest`: static friction of resting material (rest and release
  passes), with the forces of a resting cell's edges
  (:mod:`~unsgran.numerics.rest_forces`) and the support of leaning cells by their held
  neighbours (:mod:`~unsgran.numerics.support`);
- :mod:`~unsgran.numerics.edge_passes`: the interior edge passes of the two schemes;
- :mod:`~unsgran.numerics.boundaries`: the wall and open edge passes;
- :mod:`~unsgran.numerics.cells`: the cell passes and Heun's average;
- :mod:`~unsgran.numerics.drain`: the positivity drain;
- :mod:`~unsgran.numerics.entrain`: the entrainment pass.
"""

from __future__ import annotations

from unsgran.numerics.active import active_sets
from unsgran.numerics.boundaries import inflow_pass, open_pass, wall_pass
from unsgran.numerics.cells import average_states, cell_pass, finite_cells, init_primitives, recompute_cells
from unsgran.numerics.drain import drain_outflows
from unsgran.numerics.edge_passes import edge_pass_fs, edge_pass_wp
from unsgran.numerics.entrain import entrain_pass
from unsgran.numerics.prepare import prepare_pass
from unsgran.numerics.rest import release_pass, rest_pass

__all__ = [
    "active_sets",
    "average_states",
    "cell_pass",
    "drain_outflows",
    "edge_pass_fs",
    "edge_pass_wp",
    "entrain_pass",
    "finite_cells",
    "inflow_pass",
    "init_primitives",
    "open_pass",
    "prepare_pass",
    "recompute_cells",
    "release_pass",
    "rest_pass",
    "wall_pass",
]
