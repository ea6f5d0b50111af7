"""The passes skip quiet cells (empty among empty neighbours, unsgran.numerics.active), and
whole blocks of them: the results must be bit-identical to computing every cell, and the
skipping must happen."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import SCHEMES, earth_pressure_laws

from unsgran.geometry import rectangle
from unsgran.mesh import build_mesh
from unsgran.numerics.active import RESTING
from unsgran.physics.entrainment import ConstantRate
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


@pytest.fixture(scope="module")
def gentle():
    """Unstructured rectangle 3 m x 0.6 m on a 20-degree slope, ~4,700 triangles: a pile with
    26 degrees of bed friction spreads and comes to rest on it."""
    return build_mesh(rectangle(3.0, 0.6, 0.03, slope_deg=20.0), reorder=True)


def _deposit(mesh, order: int, law: str, rate: float, erodible: float = 0.0) -> Simulation:
    """A pile that spreads and comes to rest; with an ``erodible`` depth [m], on a bed that
    erodes at 1 cm/s under moving material."""
    material = SavageHutter(phi_bed_deg=26.0, phi_int_deg=32.0, earth_pressure=law, earth_pressure_rate=rate)
    model = Model(material, entrainment=ConstantRate(rate=0.01) if erodible else None)
    sim = Simulation(mesh, model, Numerics(order=order), {"east": "open"})
    c = mesh.cell_centroid
    r2 = ((c[:, 0] - 0.8) / 0.3) ** 2 + ((c[:, 1] - 0.3) / 0.2) ** 2
    sim.set_state(np.clip(0.05 * (1.0 - r2), 0.0, None))
    if erodible:
        sim.set_erodible(erodible)
    return sim


RESTING_CASES = [
    pytest.param(order, *law.values, 0.0, id=f"{order}-{law.id}")
    for order in (1, 2)
    for law in earth_pressure_laws(100.0)
] + [pytest.param(1, "hydrostatic", 0.0, 0.005, id="1-erodible")]


@pytest.mark.parametrize(("order", "law", "rate", "erodible"), RESTING_CASES)
def test_skipping_resting_cells_is_bit_identical_to_computing_all(gentle, order, law, rate, erodible):
    """A pile that spreads and comes to rest (at both orders under every earth-pressure law
    at the paper cases' blend rate, and on an erodible bed): the cells at rest far from any
    change are skipped (their fixed flags, the rest pass's weighing and the resting-edge
    counts of the skipped edges carry over), and every value is that of a run computing
    every cell."""
    skipping, full = (_deposit(gentle, order, law, rate, erodible) for _ in range(2))
    assert skipping.stepper.resting
    resting_skipped = 0  # the most wet cells skipped as resting in a step
    for _ in range(150):
        skipping.step(1.0)
        full.state_changed()
        full.step(1.0)
        skip = skipping.stepper.skip_sets
        if skipping.stepper.skip is skip:
            resting = (skip.quiet >= RESTING) & (skipping.q[:, 0] > 0.0)
            resting_skipped = max(resting_skipped, int(resting.sum()))
        for name in ("q", "prim", "eflux", "rate"):
            assert np.array_equal(getattr(skipping, name), getattr(full, name)), name
    wet = int((skipping.q[:, 0] > 0.0).sum())
    assert resting_skipped > 0.05 * wet, (resting_skipped, wet)
    for name in ("h_max", "speed_max"):
        assert np.array_equal(getattr(skipping, name), getattr(full, name)), name
    assert skipping.time == full.time and skipping.outflow_volume == full.outflow_volume
