"""Resting cells held by their neighbours (unsgran.numerics.support): a cell whose own
static friction cannot hold its force leans on the held cells it pushes against, and a
cell moving against held material only stops.

Each test runs with the hydrostatic law and the Savage-Hutter law (sharp and blended), at
orders 1 and 2, and each has a control that fails without the mechanism.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import earth_pressure_laws, sh_simulation

from unsgran.geometry import rectangle, structured_rectangle
from unsgran.layout import HU, HV, P_U1, P_U2, H
from unsgran.mesh import build_mesh

EARTH_PRESSURES = earth_pressure_laws(100.0)  # the blend rate of the paper cases
PHI_BED = 30.0


def moving(sim) -> np.ndarray:
    return (sim.prim[:, P_U1] != 0.0) | (sim.prim[:, P_U2] != 0.0)


@pytest.mark.parametrize("order", [1, 2])
@pytest.mark.parametrize(("earth_pressure", "rate"), EARTH_PRESSURES)
def test_a_cell_set_moving_inside_a_held_pile_stops_at_once(earth_pressure, rate, order):
    """A frustum pile on a 15-degree slope below phi_bed = 30 (held exactly), one cell of
    its flat top set sliding downslope at 2 cm/s: every neighbour is held against its
    push, so its velocity can carry no material, and it stops within the first step
    (Coulomb friction alone would take 7 ms and 0.07 mm). The pile stays bit-identical from the
    first step on. The control: a margin cell set sliding out of the pile, towards the
    bare bed, is not hemmed in and carries mass."""
    theta = math.radians(15.0)
    mesh = build_mesh(rectangle(1.2, 1.0, 0.04, slope_deg=15.0))
    c = mesh.cell_centroid
    r = np.hypot(c[:, 0] / math.cos(theta) - 0.6, c[:, 1] - 0.5)
    h0 = np.clip(0.04 - 0.1 * (r - 0.15), 0.0, 0.04)
    sim = sh_simulation(mesh, earth_pressure, rate, PHI_BED, order)
    down = np.array([math.cos(theta), 0.0, -math.sin(theta)])
    sim.set_state(h0, sliding(mesh, int(np.argmin(r)), down))
    assert moving(sim).sum() == 1
    sim.step(1.0)
    assert not moving(sim).any()
    for _ in range(50):
        sim.step(1.0)
    assert np.array_equal(sim.q[:, H], h0)
    assert not moving(sim).any()

    # the control: a margin cell set sliding out of the pile is not hemmed in, and moves mass
    margin = int(np.argmax(np.where(h0 > 0.0, r, -1.0)))  # the outermost wet cell
    outward = np.array([c[margin, 0] / math.cos(theta) - 0.6, c[margin, 1] - 0.5, 0.0])
    outward[2] = -outward[0] * math.sin(theta)
    outward[0] *= math.cos(theta)
    control = sh_simulation(mesh, earth_pressure, rate, PHI_BED, order)
    control.set_state(h0, sliding(mesh, margin, outward))
    control.step(1.0)
    assert not np.array_equal(control.q[:, H], h0)


def sliding(mesh, cell: int, direction: np.ndarray) -> np.ndarray:
    """Cell-frame velocities [m/s]: 0 but for ``cell``, at 2 cm/s along the 3-D ``direction``."""
    u = np.zeros((mesh.n_cell, 2))
    v = 0.02 * direction / np.linalg.norm(direction)
    u[cell] = v @ mesh.cell_t1[cell], v @ mesh.cell_t2[cell]
    return u


def kinked_plane(steep_deg: float, gentle_deg: float, kink_x: float):
    """1.2 m x 0.4 m (crossed quads, 3 cm): the bed falls at ``steep_deg`` for x < kink_x
    and at ``gentle_deg`` beyond."""
    steep, gentle = math.tan(math.radians(steep_deg)), math.tan(math.radians(gentle_deg))

    def z(x, y):
        return np.where(x < kink_x, -steep * x, -steep * kink_x - gentle * (x - kink_x))

    return build_mesh(structured_rectangle(40, 14, 1.2, 0.42, pattern="crossed", z=z))


SHARP_SECOND_STAGE = pytest.mark.xfail(
    strict=True,
    reason="sharp switch, order 2: in the second Heun stage the material above, already moving, "
    "compresses against the border cells, takes k_pass at once (k = 2.95) and pushes them off",
)


@pytest.mark.parametrize(
    ("earth_pressure", "rate", "order"),
    [
        *[pytest.param(*p.values, 1, id=f"{p.id}-1") for p in EARTH_PRESSURES],
        *[
            pytest.param(*p.values, 2, id=f"{p.id}-2", marks=SHARP_SECOND_STAGE if "sharp" in p.id else ())
            for p in EARTH_PRESSURES
        ],
    ],
)
def test_a_cell_its_friction_cannot_hold_leans_on_the_held_cells_below_it(earth_pressure, rate, order):
    """A uniform 1 cm layer on a bed that steepens from 20 to 35 degrees upslope of
    x = 0.6 m (phi_bed = 30): alone, every cell of the steep part is driven beyond its
    friction (tan 35 - tan 30 = 0.12 of its weight), every cell of the gentle part holds
    with 0.21 of its weight to spare. The steep cells that border the gentle part lean on
    it and stay at rest; the steep part further up, with nothing held to lean on, slides
    at once. Without the support the cells at the kink slide too (the control: the same
    layer with the kink at 33 degrees below, where the gentle part has nothing to spare)."""
    mesh = kinked_plane(35.0, 20.0, 0.6)
    x = mesh.cell_centroid[:, 0]
    topo = mesh.topology
    interior = topo.edge_cells[:, 1] >= 0
    pairs = topo.edge_cells[interior]
    gentle = x > 0.6
    border = np.zeros(mesh.n_cell, dtype=bool)
    for a, b in pairs:
        if gentle[a] != gentle[b]:
            border[a if not gentle[a] else b] = True
    assert border.sum() >= 14
    sim = sh_simulation(mesh, earth_pressure, rate, PHI_BED, order)
    sim.set_state(np.full(mesh.n_cell, 0.01))
    sim.step(1.0)
    speed = np.hypot(sim.q[:, HU], sim.q[:, HV]) / sim.q[:, H]
    away = (x < 0.5) & (x > 0.1)  # the steep part more than three cells from the kink
    assert np.all(speed[border] == 0.0), speed[border]
    assert np.all(speed[away] > 0.0)
    assert np.all(speed[gentle & (x > 0.7)] == 0.0)

    control = sh_simulation(kinked_plane(35.0, 33.0, 0.6), earth_pressure, rate, PHI_BED, order)
    control.set_state(np.full(mesh.n_cell, 0.01))
    control.step(1.0)
    assert np.all(np.hypot(control.q[border, HU], control.q[border, HV]) > 0.0)
