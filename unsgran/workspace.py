"""The scratch arrays of the time loop, allocated once per run.

Nothing in a :class:`Workspace` carries over from one step to the next in a way a
checkpoint would need: the edge results are recomputed by every step, the second buffers
are overwritten. (The active set's quiet-step counts, :class:`unsgran.stepper.Stepper`'s,
only let the passes skip cells whose result would not change: resetting them, as a
restore does, computes everything.)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from unsgran import layout as L

#: First length of the draining work list (entries); it grows when a drain fills it
#: (see :meth:`unsgran.stepper.Stepper.drain`).
TOUCHED_START = 4096


def touched_cap(n_cell: int) -> int:
    """Longest the draining work list grows (entries)."""
    return 8 * n_cell + 16


@dataclass
class Workspace:
    """Scratch arrays of one run (see :meth:`allocate` for their shapes and meaning)."""

    q_new: np.ndarray
    prim_new: np.ndarray
    eflux: np.ndarray
    rate: np.ndarray
    q2: np.ndarray
    touched: np.ndarray
    held: np.ndarray
    weighed: np.ndarray
    lean: np.ndarray
    mark: np.ndarray
    balance: np.ndarray
    recon: np.ndarray
    no_peaks: np.ndarray
    no_held: np.ndarray
    no_prim: np.ndarray

    @classmethod
    def allocate(
        cls,
        n_cell: int,
        n_edge: int,
        second_order: bool,
        holds: bool = True,
        touched_start: int = TOUCHED_START,
    ) -> Workspace:
        """The arrays of a run on ``n_cell`` cells and ``n_edge`` edges.

        q_new, prim_new : the other buffer of the state, swapped with it every step.
        eflux (n_edge, N_EFLUX), rate (n_edge,) [1/s] : the edge passes' results; where
            something is weighed at rest, eflux has the rest test's two columns more
            (N_EFLUX_REST, :mod:`unsgran.layout`).
        q2 : Heun's second stage's state (order 2 only; a placeholder row at order 1 saves
            32 B per cell).
        touched : the draining work list (``touched_start`` entries at first).
        held : resting cells their static friction holds (rest pass); weighed, mark : the
            rest pass's scratch (what each cell's own weighing found; the held cells that
            hold their leaning neighbours' loads). All three are placeholders where nothing
            is weighed at rest (``holds`` false).
        lean : (n_cell, 3) the rest pass's scratch: a leaning cell's excess load and how
            much of it pushes through its edges (:mod:`unsgran.numerics.support`); a
            placeholder row where nothing is weighed at rest (``holds`` false: no static
            friction, or the fractional-step scheme).
        balance : (n_cell,) the hydrostatic fraction alpha of each cell (wave propagation).
        recon : (n_edge, 2, N_RECON) the order-2 edge reconstruction (a placeholder at order 1).
        no_peaks, no_held, no_prim : the empty arrays passed where a pass records no peaks,
            holds no cell or writes no primitives.
        """
        n2 = n_cell if second_order else 1
        n_rest = n_cell if holds else 1  # the rest pass's arrays: placeholders without it
        return cls(
            q_new=np.zeros((n_cell, L.N_STATE)),
            prim_new=np.zeros((n_cell, L.N_PRIM)),
            eflux=np.zeros((n_edge, L.N_EFLUX_REST if holds else L.N_EFLUX)),
            rate=np.zeros(n_edge),
            q2=np.zeros((n2, L.N_STATE)),
            touched=np.zeros(min(touched_start, touched_cap(n_cell)), dtype=np.int64),
            held=np.zeros(n_rest, dtype=np.uint8),
            weighed=np.zeros(n_rest, dtype=np.uint8),
            lean=np.zeros((n_rest, 3)),
            mark=np.zeros(n_rest, dtype=np.uint8),
            balance=np.ones(n_cell),
            recon=np.zeros((n_edge if second_order else 1, 2, L.N_RECON)),
            no_peaks=np.zeros(0),
            no_held=np.zeros(0, dtype=np.uint8),
            no_prim=np.zeros((0, L.N_PRIM)),
        )
