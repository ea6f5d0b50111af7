"""The passes skip quiet cells (empty among empty neighbours, unsgran.numerics.active), and
whole blocks of them: the results must be bit-identical to computing every cell, and the
skipping must happen."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import SCHEMES, earth_pressure_laws

from unsgran.geometry import rectangle
from unsgran.layout import F_DL, F_DR, P_H, P_U1, P_U2
from unsgran.mesh import build_mesh
from unsgran.numerics.active import RESTING
from unsgran.numerics.riemann import H_EPS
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


@pytest.mark.parametrize("order", [1, 2])
def test_the_rest_test_reads_only_what_the_step_wrote(gentle, order):
    """The rest test divides a resting edge's pressure jump as the step's own edge pass
    wrote it (``eflux``'s F_DL, F_DR): with those columns overwritten by NaN before every
    step, a pile that spreads and comes to rest evolves bit for bit as without. An edge
    the pass computes outside the lanes, such as a wet cell's wall against a thin
    neighbour whose bed lies above its surface, must write them too (0: no Riemann
    problem between two edge states), and the pile has such edges between resting cells."""
    poisoned, plain = (_deposit(gentle, order, "hydrostatic", 0.0) for _ in range(2))
    st = plain.stepper
    left, right = st.geo.edge_cells[: st.geo.n_interior].T
    thin_margins = 0  # most resting edges between a wet cell and a thin neighbour, in a step
    for _ in range(150):
        poisoned.stepper.buf.eflux[:, F_DL : F_DR + 1] = np.nan
        poisoned.step(1.0)
        plain.step(1.0)
        assert np.array_equal(poisoned.q, plain.q) and np.array_equal(poisoned.prim, plain.prim)
        h, still = plain.prim[:, P_H], (plain.prim[:, P_U1] == 0.0) & (plain.prim[:, P_U2] == 0.0)
        thin = (h > H_EPS) & (h <= st.par.h_dry)
        wet = h > st.par.h_dry
        resting = still[left] & still[right] & ((thin[left] & wet[right]) | (wet[left] & thin[right]))
        thin_margins = max(thin_margins, int(resting.sum()))
    assert thin_margins > 0
