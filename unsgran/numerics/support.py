"""Support of a resting cell by its held neighbours: the load a cell its own static
friction cannot hold passes on to the held neighbours it pushes against.

The rest pass (:func:`unsgran.numerics.rest.rest_pass`) weighs each resting cell alone
against its static friction capacity tau_s A. Where the force F of a cell exceeds it, the
excess

    R = F (1 - tau_s A / |F|)

is what its neighbours must take for the cell to stay. Granular material transmits
compression: R passes through the cell's edges in proportion to how much it pushes into
each,

    w_k = L_k max(0, R . n_k) / sum_j L_j max(0, R . n_j)      (n_k its outward normals),

and the cell is *supported* if every edge with w_k > 0 leads to a held wet neighbour
that still holds with its own force plus the loads of every cell it supports
(:func:`load_into`, rotated into the neighbour's frame). Walls take what pushes into
them before the excess is formed; an open edge, a dry neighbour or a neighbour that is
not held cannot take any. A body on a slope steeper than its friction angle has no held
cell to lean on and is released whole; a cell that leans on a deposit that can take
its load is held with it. The support reaches one ring of cells: a cell leans only on
cells its own friction holds.
"""

from __future__ import annotations

import math

from unsgran.jit import per_item
from unsgran.layout import E_LEN, E_NL1, E_NL2, E_NR1, E_NR2
from unsgran.numerics.frame import from_edge, to_edge


@per_item
def excess(f1, f2, capacity):
    """The part of the force (f1, f2) [m^3/s^2] beyond the static friction capacity
    ``capacity`` [m^3/s^2], along the force; (0, 0) if it holds."""
    size = math.hypot(f1, f2)
    if size <= capacity:
        return 0.0, 0.0
    keep = 1.0 - capacity / size
    return f1 * keep, f2 * keep


@per_item
def push(r1, r2, egeo, e, side):
    """L max(0, R . n) [m^4/s^2]: how much the load (r1, r2) of the cell on ``side`` of
    edge e (its frame) pushes through that edge (n its outward normal, L the edge's
    length)."""
    if side == 0:
        rn, _ = to_edge(r1, r2, egeo[e, E_NL1], egeo[e, E_NL2])
    else:
        rn, _ = to_edge(r1, r2, egeo[e, E_NR1], egeo[e, E_NR2])
        rn = -rn  # the edge's normal points into the cell on side 1
    return egeo[e, E_LEN] * max(rn, 0.0)


@per_item
def load_into(r1, r2, weight, egeo, e, side):
    """``weight`` times the load (r1, r2) of the cell on ``side`` of edge e, in the frame
    of the cell on the other side."""
    if side == 0:
        rn, rt = to_edge(r1, r2, egeo[e, E_NL1], egeo[e, E_NL2])
        return from_edge(weight * rn, weight * rt, egeo[e, E_NR1], egeo[e, E_NR2])
    rn, rt = to_edge(r1, r2, egeo[e, E_NR1], egeo[e, E_NR2])
    return from_edge(weight * rn, weight * rt, egeo[e, E_NL1], egeo[e, E_NL2])
