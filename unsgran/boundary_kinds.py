"""The boundary kinds, declared once: what the case schema, the edge packing and the
stepper read.

Every boundary edge belongs to a group of the mesh and every group has a kind (groups a
case does not name are walls). A kind names its edge pass (a kernel of
:mod:`unsgran.numerics.boundaries`), the arguments that pass takes besides the common
ones, the ``[boundaries]`` keys a group of that kind takes besides ``kind``, and the
counter of :class:`unsgran.state.State` that its edges' volume flux feeds. The solver
numbers the edges interior first, then the boundary edges kind by kind in the order of
:data:`BOUNDARY_KINDS` (:mod:`unsgran.numerics.packing`), so that each pass is one range.

Adding a kind: its edge pass in :mod:`unsgran.numerics.boundaries`, its entry here, and,
if it needs data per step, the stepper's value for each name in ``needs``
(:meth:`unsgran.stepper.Stepper.edges`).
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class BoundaryKind:
    """One kind of boundary edge.

    name : the name a case gives it (``[boundaries] group = "name"``).
    edge_pass : the kernel that computes its edges [start, stop); it is called as
        ``edge_pass(prim, geo, par, buf, start, stop, *needs)`` (the grouped arguments of
        :mod:`unsgran.numerics.args`).
    needs : names of the stepper's per-step values the pass takes after ``stop``, in order.
    keys : ``[boundaries]`` keys a group of this kind takes besides ``kind``, with their
        meaning; all required (a kind with keys is written as an inline table).
    budget : (State counter, sign): the counter that adds sign * dt * (volume flux out of
        the domain through its edges) every step [m^3]; None: no volume crosses.
    doc : what the kind does, for the generated case-file reference.
    """

    name: str
    edge_pass: str
    needs: tuple[str, ...]
    doc: str
    keys: dict[str, str] = field(default_factory=dict)
    budget: tuple[str, float] | None = None


WALL = BoundaryKind(
    "wall",
    "wall_pass",
    (),
    "reflective: nothing crosses (the default of groups not named)",
)
OPEN = BoundaryKind(
    "open",
    "open_pass",
    (),
    "free outflow: material leaves, nothing enters (`outflow_volume`)",
    budget=("outflow_volume", 1.0),
)
INFLOW = BoundaryKind(
    "inflow",
    "inflow_pass",
    ("inflow_state",),
    "material enters with the thickness and speed of a hydrograph (`inflow_volume`); a wall "
    "before its first and after its last time and while its thickness is 0",
    keys={
        "hydrograph": "CSV file with columns time [s], thickness [m], speed [m/s] (normal to "
        "the edge, into the domain) and optionally pore_ratio [1]; relative to the case file's folder"
    },
    budget=("inflow_volume", -1.0),
)

#: Every boundary kind by name, in the order of the solver's edge numbering.
BOUNDARY_KINDS: dict[str, BoundaryKind] = {k.name: k for k in (WALL, OPEN, INFLOW)}
#: The kind of a boundary group that a case does not name.
DEFAULT_KIND = WALL.name


def kind_code(name: str) -> int:
    """The packing's code of kind ``name``: 1 for the first kind of :data:`BOUNDARY_KINDS`
    (0 is an interior edge)."""
    return 1 + list(BOUNDARY_KINDS).index(name)
