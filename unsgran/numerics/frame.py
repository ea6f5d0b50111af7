"""Edge-frame rotations and the empty edge: the small helpers every edge pass uses."""

from __future__ import annotations

from unsgran.jit import per_item


@per_item
def to_edge(u1, u2, n1, n2):
    """Cell-frame velocity -> (normal, tangential) components for edge normal (n1, n2)."""
    return u1 * n1 + u2 * n2, -u1 * n2 + u2 * n1


@per_item
def from_edge(vn, vt, n1, n2):
    """(normal, tangential) components -> cell-frame components."""
    return vn * n1 - vt * n2, vn * n2 + vt * n1


@per_item
def zero_edge(eflux, rate, e):
    """Edge e carries nothing: every flux and its rate are 0."""
    for j in range(eflux.shape[1]):
        eflux[e, j] = 0.0
    rate[e] = 0.0
