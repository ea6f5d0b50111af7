"""The edges of a block computed side by side: gathered into lanes, computed in SIMD, stored.

An interior edge between two edge states (:func:`unsgran.numerics.edge_flux.balanced_states`
at first order, :func:`unsgran.numerics.edge_flux.reconstructed_states` at second order)
is a Riemann problem of a few hundred instructions with five square roots and several
divisions; computed one edge after the other, those take most of an edge pass. The
edge passes therefore compute them in three loops per block of edges
(:data:`unsgran.numerics.blocks.BLOCK`):

1. :func:`load_lane` (per edge, as the pass meets it): the edge's states, its cells'
   centroid states and its geometry are gathered into one lane (column ``j``) of the
   thread's input buffer ``x[t]``, laid out by row (:data:`N_IN` inputs);
2. :func:`compute_lanes`: one loop over the lanes, with no gathers and no branches that
   LLVM cannot turn into selects, which it compiles to SIMD instructions (8 lanes of
   float64 with AVX-512, 4 with AVX2); it writes each lane's results (the edge's
   ``eflux`` row and its rate) into the thread's result buffer ``y[t]``
   (a separate array, so that LLVM knows the loop's writes do not touch its reads);
3. :func:`store_lanes`: the results go to the edges' rows of ``eflux`` and ``rate``,
   with the viscous exchange where the material has a viscosity.

The prepare pass computes the order-2 reconstruction in lanes of cells the same way
(:mod:`unsgran.numerics.gradient`), in the same buffers (:func:`allocate`).

A SIMD lane computes exactly what the scalar code computes (IEEE square roots,
divisions and selects, in the same order; no fast-math): the passes' results do not
depend on which edges share a vector. The Riemann solver's kind is chosen once per
block, outside the loop, so that the loop holds one solver only.

``x``: (threads, rows, ROW) and ``y``: (threads, rows, ROW) float64, C-contiguous
(a view of fewer columns would have a stride LLVM does not know, and no SIMD loop),
``edges``: (threads, BLOCK) int32, the edge (or cell) of each lane; ``t`` is the thread's index
(:func:`thread`). A parallel pass gives each block of edges to one thread, which fills
its lanes, computes and stores them before its next block.
"""

from __future__ import annotations

import numba
import numpy as np
from numba.np.ufunc.parallel import _iget_thread_id

from unsgran.jit import per_item
from unsgran.layout import (
    C_INRAD,
    E_DIST,
    E_LEN,
    E_NL1,
    E_NL2,
    E_NR1,
    E_NR2,
    F_DIV,
    F_DL,
    F_DR,
    F_MASS,
    F_ML1,
    F_ML2,
    F_MR1,
    F_MR2,
    F_PORE,
    F_SIG,
    F_UT,
    N_EFLUX_REST,
    P_H,
    P_KG,
    P_P,
    P_U1,
    P_U2,
    PH_VISC,
)
from unsgran.numerics.blocks import BLOCK  # also starts the threading layer (thread ids)
from unsgran.numerics.edge_flux import driving_stress, edge_means, side_fluxes, viscous_exchange
from unsgran.numerics.frame import to_edge
from unsgran.numerics.gradient import N_CELL_IN, N_CELL_OUT
from unsgran.numerics.riemann import HLL, HLLC, physical_flux, riemann

# Rows of a lane's inputs: the two edge states (h_e [m], u_n, u_t [m/s], p, s [m^3/s^2]
# per side, as the edge-state functions return them), the pressure coefficients kg
# [m/s^2], the centroid thicknesses, velocities in the edge frame and pore variables, the
# normals in each side's frame, the edge length [m], the smaller inradius [m] and each
# side's driving stress g_n h (1 - lambda) [m^2/s^2].
(
    X_HLE, X_UNLE, X_UTLE, X_PLE, X_SL,
    X_HRE, X_UNRE, X_UTRE, X_PRE, X_SR,
    X_KGL, X_KGR, X_HL, X_HR,
    X_UNL, X_UTL, X_UNR, X_UTR, X_PL, X_PR,
    X_NL1, X_NL2, X_NR1, X_NR2,
    X_LEN, X_INRAD, X_SIGL, X_SIGR,
) = range(28)  # fmt: skip
N_IN = 28
#: Length of a buffer's rows [float64]: a block's lanes and one cache line (rows BLOCK
#: apart, 2 kB, would put the lanes of one edge in a few cache sets, which they would
#: thrash: each lane's loads and stores touch one line of every row)
ROW = BLOCK + 8
#: Rows of a lane's results: the edge's ``eflux`` row (the same columns, the rest test's
#: too), then its rate [1/s]
Y_RATE = N_EFLUX_REST
N_OUT = Y_RATE + 1


def allocate(threads: int | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The lane buffers ``(x, y, items)`` of a run, for ``threads`` threads (default: as
    many as Numba may start, ``numba.config.NUMBA_NUM_THREADS``), shared by the interior
    edge passes (edge lanes, this module) and the prepare pass (cell lanes of the
    reconstruction, :mod:`unsgran.numerics.gradient`), which never run at the same time:
    as many input and result rows as the larger of the two needs, 123 kB per thread,
    whatever the mesh."""
    n = numba.config.NUMBA_NUM_THREADS if threads is None else threads
    x = np.zeros((n, max(N_IN, N_CELL_IN), ROW))
    y = np.zeros((n, max(N_OUT, N_CELL_OUT), ROW))
    return x, y, np.zeros((n, BLOCK), dtype=np.int32)


@per_item
def thread():
    """The index of the calling thread, 0 <= t < the number of threads (0 outside a
    parallel loop): which lane buffer it fills."""
    return _iget_thread_id()


@per_item
def load_lane(lanes, j, e, prim, cgeo, egeo, edge_cells, states):
    """Gather interior edge e into lane j of ``lanes`` = (x, y, edges, t), the buffers of
    thread t: its two edge states (``states``, as
    :func:`unsgran.numerics.edge_flux.balanced_states` returns them) and what the fluxes
    read of its cells and its geometry."""
    x, _, edges, t = lanes
    left = edge_cells[e, 0]
    right = edge_cells[e, 1]
    xt = x[t]
    for k in range(10):
        xt[X_HLE + k, j] = states[k]
    nl1 = egeo[e, E_NL1]
    nl2 = egeo[e, E_NL2]
    nr1 = egeo[e, E_NR1]
    nr2 = egeo[e, E_NR2]
    unl, utl = to_edge(prim[left, P_U1], prim[left, P_U2], nl1, nl2)
    unr, utr = to_edge(prim[right, P_U1], prim[right, P_U2], nr1, nr2)
    xt[X_KGL, j] = prim[left, P_KG]
    xt[X_KGR, j] = prim[right, P_KG]
    xt[X_HL, j] = prim[left, P_H]
    xt[X_HR, j] = prim[right, P_H]
    xt[X_UNL, j] = unl
    xt[X_UTL, j] = utl
    xt[X_UNR, j] = unr
    xt[X_UTR, j] = utr
    xt[X_PL, j] = prim[left, P_P]
    xt[X_PR, j] = prim[right, P_P]
    xt[X_NL1, j] = nl1
    xt[X_NL2, j] = nl2
    xt[X_NR1, j] = nr1
    xt[X_NR2, j] = nr2
    xt[X_LEN, j] = egeo[e, E_LEN]
    xt[X_INRAD, j] = min(cgeo[left, C_INRAD], cgeo[right, C_INRAD])
    xt[X_SIGL, j] = driving_stress(prim, cgeo, left)
    xt[X_SIGR, j] = driving_stress(prim, cgeo, right)
    edges[t, j] = e


@per_item
def lane_fluxes(kind, xt, yt, j):
    """The edge of lane j between its two edge states: per side the fluctuation
    F - f(q_c) + s_c along the cell's outward normal, with F the Riemann flux (solver
    ``kind``) between the two edge states at the same point (no potential between them)
    and f(q_c) the flux of the cell's own centroid state; written into the lane's result
    rows ``yt`` as the edge's ``eflux`` row and rate."""
    hle = xt[X_HLE, j]
    unle = xt[X_UNLE, j]
    utle = xt[X_UTLE, j]
    ple = xt[X_PLE, j]
    kgl = xt[X_KGL, j]
    kgr = xt[X_KGR, j]
    am_h, am_n, am_t, am_p, ap_h, ap_n, ap_t, ap_p, smax = riemann(
        kind, hle, unle, utle, ple, kgl, xt[X_HRE, j], xt[X_UNRE, j], xt[X_UTRE, j], xt[X_PRE, j], kgr
    )
    fe0, fe1, fe2, fe3 = physical_flux(hle, unle, utle, ple, kgl)
    flux_n = fe1 + am_n
    flux_t = fe2 + am_t
    unl = xt[X_UNL, j]
    utl = xt[X_UTL, j]
    unr = xt[X_UNR, j]
    utr = xt[X_UTR, j]
    fl0, fl1, fl2, fl3 = physical_flux(xt[X_HL, j], unl, utl, xt[X_PL, j], kgl)
    fr0, fr1, fr2, fr3 = physical_flux(xt[X_HR, j], unr, utr, xt[X_PR, j], kgr)
    length = xt[X_LEN, j]
    normals = (xt[X_NL1, j], xt[X_NL2, j], xt[X_NR1, j], xt[X_NR2, j])
    fluctuations = (flux_n - fl1 + xt[X_SL, j], flux_t - fl2, fr1 - flux_n - xt[X_SR, j], fr2 - flux_t)
    mass, pore, ml1, ml2, mr1, mr2 = side_fluxes(length, fe0 + am_h, fe3 + am_p, fluctuations, normals)
    div, ut, sig = edge_means(length, (unl, utl, unr, utr), xt[X_SIGL, j], xt[X_SIGR, j])
    yt[F_MASS, j] = mass
    yt[F_PORE, j] = pore
    yt[F_ML1, j] = ml1
    yt[F_ML2, j] = ml2
    yt[F_MR1, j] = mr1
    yt[F_MR2, j] = mr2
    yt[F_DIV, j] = div
    yt[F_UT, j] = ut
    yt[F_SIG, j] = sig
    yt[F_DL, j] = length * am_n
    yt[F_DR, j] = length * ap_n
    yt[Y_RATE, j] = smax * (1.0 / xt[X_INRAD, j])


@per_item
def compute_lanes(solver, lanes, n):
    """Compute lanes [0, n) of ``lanes`` = (x, y, edges, t) (:func:`lane_fluxes`) with the
    Riemann solver of kind ``solver``, chosen here so that each loop holds one solver,
    which LLVM compiles to SIMD instructions."""
    x, y, _, t = lanes
    xt = x[t]
    yt = y[t]
    if solver == HLL:
        for j in range(n):
            lane_fluxes(HLL, xt, yt, j)
    else:
        for j in range(n):
            lane_fluxes(HLLC, xt, yt, j)


@per_item
def store_lanes(lanes, n, egeo, h_dry, phys, buf):
    """Store the results of lanes [0, n) of ``lanes`` = (x, y, edges, t), the buffers of
    thread t, in their edges' rows of ``buf.eflux`` (as many columns as it has: the rest
    test's where it runs) and ``buf.rate``, and add the viscous
    exchange between two sides thicker than ``h_dry`` where the material has a viscosity
    (``phys[PH_VISC]``, :func:`unsgran.numerics.edge_flux.viscous_exchange`)."""
    x, y, edges, t = lanes
    xt = x[t]
    yt = y[t]
    eflux, rate = buf.eflux, buf.rate
    nu = phys[PH_VISC]
    for j in range(n):
        e = edges[t, j]
        for k in range(eflux.shape[1]):
            eflux[e, k] = yt[k, j]
        rate[e] = yt[Y_RATE, j]
        if nu > 0.0 and xt[X_HL, j] > h_dry and xt[X_HR, j] > h_dry:
            velocities = (xt[X_UNL, j], xt[X_UTL, j], xt[X_UNR, j], xt[X_UTR, j])
            normals = (xt[X_NL1, j], xt[X_NL2, j], xt[X_NR1, j], xt[X_NR2, j])
            sides = (xt[X_HL, j], xt[X_HR, j])
            k = nu * xt[X_LEN, j] / egeo[e, E_DIST]
            viscous_exchange(eflux, rate, e, k, nu, sides, velocities, normals, 1.0 / xt[X_INRAD, j])


@per_item
def flush_lanes(solver, lanes, n, egeo, h_dry, phys, buf):
    """Compute and store lanes [0, n) of ``lanes`` = (x, y, edges, t)
    (:func:`compute_lanes`, :func:`store_lanes`)."""
    if n > 0:
        compute_lanes(solver, lanes, n)
        store_lanes(lanes, n, egeo, h_dry, phys, buf)
