"""The passes skip quiet cells (empty among empty neighbours, unsgran.numerics.active), and
whole blocks of them: the results must be bit-identical to computing every cell, and the
skipping must happen."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import SCHEMES

from unsgran.geometry import rectangle
from unsgran.mesh import build_mesh
from unsgran.physics.model import Model, SavageHutter
from unsgran.solver import Numerics, Simulation


@pytest.fixture(scope="module")
def slope():
    """Unstructured rectangle 3 m x 0.6 m on a 32-degree slope, ~4,700 triangles: 19 blocks
    of cells along a space-filling curve, most of them far from the material."""
    return build_mesh(rectangle(3.0, 0.6, 0.03, slope_deg=32.0), reorder=True)


def _pile(mesh, scheme: str, order: int) -> Simulation:
    """A dry cap on the slope (friction 26 deg, below the slope: it flows, thins, spreads)."""
    material = SavageHutter(phi_bed_deg=26.0, phi_int_deg=32.0)
    sim = Simulation(mesh, Model(material), Numerics(scheme=scheme, order=order), {"east": "open"})
    c = mesh.cell_centroid
    r2 = ((c[:, 0] - 0.3) / 0.15) ** 2 + ((c[:, 1] - 0.3) / 0.1) ** 2
    sim.set_state(np.clip(0.04 * (1.0 - r2), 0.0, None))
    return sim


@pytest.mark.parametrize("order", [1, 2])
@pytest.mark.parametrize("scheme", SCHEMES)
def test_skipping_quiet_cells_is_bit_identical_to_computing_all(slope, scheme, order):
    skipping, full = _pile(slope, scheme, order), _pile(slope, scheme, order)
    fewest = slope.n_cell
    idle_cells = idle_edges = 0  # the most blocks skipped whole in a step
    for _ in range(120):
        skipping.step(1.0)
        full.state_changed()  # every cell computed in every step
        full.step(1.0)
        fewest = min(fewest, skipping.n_active)
        skip = skipping.stepper.skip_sets
        idle_cells = max(idle_cells, int((skip.cells[:-1] == 0).sum()))
        idle_edges = max(idle_edges, int((skip.edges[:-1] == 0).sum()))
    assert full.n_active == slope.n_cell
    assert fewest < 0.3 * slope.n_cell, fewest  # the dry part was skipped
    assert idle_cells >= 8 and idle_edges >= 8, (idle_cells, idle_edges)  # much of it in blocks
    for name in ("q", "prim", "h_max", "speed_max", "eflux", "rate"):
        assert np.array_equal(getattr(skipping, name), getattr(full, name)), name
    assert skipping.time == full.time and skipping.outflow_volume == full.outflow_volume
