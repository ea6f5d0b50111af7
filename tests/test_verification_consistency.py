"""Consistency of the wave-propagation source on triangles (docs/numerics.md, "The source
at first order"): what a cell's edges give it from gravity and the bed is the cell's own
weight along the bed, cell by cell, on any triangle mesh.

Three mesh families on a 25-degree plane: gmsh unstructured, structured "crossed" quads
(each split in four), and a gmsh mesh turned by 30 degrees in the plane (so no edge
family lines up with the slope).

- The identity: a uniform layer at rest, one edge pass; the force of each cell's edges
  per unit area equals h (g_t - g_n grad b) to 1e-12 relative, walls included, at both
  orders.
- A uniform layer released on a plane steeper than phi_bed: after 50 steps every cell
  away from the up- and downslope walls moves at g (sin - cos tan phi_bed) t within
  0.1 %, with its thickness uniform within 0.1 %.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from conftest import G, earth_pressure_laws, sh_simulation, simulation

from unsgran.geometry import rectangle, structured_rectangle
from unsgran.layout import C_AREA, C_GT1, C_GT2, F_ML1, F_ML2, F_MR1, F_MR2, HU, HV, P_U1, P_U2, H
from unsgran.mesh import build_mesh
from unsgran.physics.sources import gravity_source

SLOPE = 25.0
KINDS = ["gmsh", "crossed", "turned"]


def plane_mesh(kind: str, slope_deg: float = SLOPE, size: float = 0.04, scale: float = 1.0):
    """scale times 1.2 m x 1 m in plan on the plane z = -x tan(slope)."""
    tan = math.tan(math.radians(slope_deg))
    a, b = 1.2 * scale, 1.0 * scale
    if kind == "crossed":
        n = round(b / size)
        return build_mesh(
            structured_rectangle(round(1.2 * n), n, a, b, pattern="crossed", z=lambda x, y: -tan * x)
        )
    raw = rectangle(a, b, size, slope_deg=0.0)
    xy = raw.nodes[:, :2] - np.array([0.5 * a, 0.5 * b])
    if kind == "turned":
        a = math.radians(30.0)
        xy = xy @ np.array([[math.cos(a), math.sin(a)], [-math.sin(a), math.cos(a)]])
    nodes = np.column_stack([xy, -tan * xy[:, 0]])
    return build_mesh(dataclasses.replace(raw, nodes=nodes))


def edge_force(sim) -> np.ndarray:
    """(n_cell, 2) the momentum the edges give each cell per unit time, in its frame [m^4/s^2]."""
    f = np.zeros((sim.mesh.n_cell, 2))
    for k in range(3):
        e = sim.cell_edges[:, k]
        left = sim.cell_edge_side[:, k] == 0
        f[:, 0] -= np.where(left, sim.eflux[e, F_ML1], sim.eflux[e, F_MR1])
        f[:, 1] -= np.where(left, sim.eflux[e, F_ML2], sim.eflux[e, F_MR2])
    return f


@pytest.mark.parametrize("order", [1, 2])
@pytest.mark.parametrize("kind", KINDS)
def test_each_cell_feels_exactly_its_own_weight(kind, order):
    mesh = plane_mesh(kind)
    sim = simulation(mesh, order=order)
    h = 0.02
    sim.set_state(np.full(mesh.n_cell, h))
    sim.stepper.edges(sim.prim)
    force = edge_force(sim) / sim.cgeo[:, C_AREA, None]
    own = np.array([gravity_source(h, c, sim.cgeo) for c in range(mesh.n_cell)])
    scale = h * np.hypot(sim.cgeo[:, C_GT1], sim.cgeo[:, C_GT2]).max()
    assert np.abs(force - own).max() <= 1e-12 * scale, np.abs(force - own).max() / scale


@pytest.mark.parametrize("order", [1, 2])
@pytest.mark.parametrize("kind", KINDS)
def test_a_released_uniform_layer_accelerates_exactly_and_stays_uniform(kind, order):
    """phi_bed = 20 deg on the 25-degree plane; 1 cm layer. The end walls disturb the
    layer: the rarefaction behind it, leaving the upslope wall, has its head at
    a t^2/2 + c t from that wall (c = sqrt(g cos h)); the material piling up against the
    downslope wall reaches about c t upslope. The cells farther from those fronts than
    0.2 m (the first-order scheme's smearing of the rarefaction head) are checked. The
    turned mesh's walls are oblique to the flow, so each of them disturbs it: there the
    domain is twice as large, and a cell is checked where the material it holds came
    from farther than 1.5 c t + 0.2 m from every wall."""
    theta = math.radians(SLOPE)
    mesh = plane_mesh(kind, scale=2.0 if kind == "turned" else 1.0)
    sim = simulation(mesh, phi_bed_deg=20.0, order=order)
    h = 0.01
    sim.set_state(np.full(mesh.n_cell, h))
    for _ in range(50):
        sim.step(1.0)
    t = sim.time
    accel = G * (math.sin(theta) - math.cos(theta) * math.tan(math.radians(20.0)))
    normal = mesh.cell_normal[0]
    down = np.array([normal[2] * normal[0], normal[2] * normal[1], normal[2] ** 2 - 1.0])
    down /= np.linalg.norm(down)  # the downslope direction in the plane
    s = mesh.cell_centroid @ down
    c_t = math.sqrt(G * math.cos(theta) * h) * t
    travel = 0.5 * accel * t * t
    inner = (s > s.min() + travel + c_t + 0.2) & (s < s.max() - c_t - 0.2)
    if kind == "turned":
        topo = mesh.topology
        wall = mesh.nodes[np.unique(topo.edge_nodes[topo.boundary_edges])]
        start = mesh.cell_centroid - travel * down
        gap = np.sqrt(((start[:, None, :] - wall[None, :, :]) ** 2).sum(axis=2)).min(axis=1)
        inner &= gap > 1.5 * c_t + 0.2
    assert inner.sum() > 0.1 * mesh.n_cell
    speed = np.hypot(sim.q[:, HU], sim.q[:, HV]) / sim.q[:, H]
    np.testing.assert_allclose(speed[inner], accel * t, rtol=1e-3)
    np.testing.assert_allclose(sim.q[inner, H], h, rtol=1e-3)
    # and the motion is downslope
    velocity = sim.global_velocity()[inner]
    np.testing.assert_allclose(velocity @ down, speed[inner], rtol=1e-9)


EARTH_PRESSURES = earth_pressure_laws(1.0)


@pytest.mark.parametrize(("earth_pressure", "rate"), EARTH_PRESSURES)
def test_release_and_rest_do_not_depend_on_the_earth_pressure_law(earth_pressure, rate):
    """One stress state per resting cell: whatever the law (k_act = 0.68, k_pass = 2.6 for
    phi_int 35, phi_bed 20), a uniform layer released above its angle of repose moves at
    g (sin - cos tan phi_bed) t in every inner cell (the released cells' forces are the
    moving scheme's, and a uniform layer has no pressure gradient), and a pile below it
    stays exactly at rest.

    The layer fills a box twice the usual size (26 cells from the inner cells to the
    walls): where the material is compressed against the downslope wall or pulls away
    from the upslope one, k changes with the velocity gradient, and with the sharp switch
    or a small blend rate that change spreads by one cell per step (docs/physics.md,
    "Earth-pressure coefficient k"), so in the usual box (11 cells to the walls) it reaches the inner
    cells after about 11 of the 20 steps."""
    theta = math.radians(SLOPE)
    mesh = plane_mesh("gmsh", scale=2.0)
    sim = sh_simulation(mesh, earth_pressure, rate, 20.0)
    sim.set_state(np.full(mesh.n_cell, 0.01))
    for _ in range(20):
        sim.step(1.0)
    t = sim.time
    accel = G * (math.sin(theta) - math.cos(theta) * math.tan(math.radians(20.0)))
    c = mesh.cell_centroid
    inner = (np.abs(c[:, 0]) < 0.15) & (np.abs(c[:, 1]) < 0.3)
    speed = np.hypot(sim.q[:, HU], sim.q[:, HV]) / sim.q[:, H]
    np.testing.assert_allclose(speed[inner], accel * t, rtol=1e-3)

    mesh = plane_mesh("gmsh")
    c = mesh.cell_centroid
    pile = sh_simulation(mesh, earth_pressure, rate, 32.0)  # tan 32 = 0.62 > tan 25 + 0.1
    r = np.hypot(c[:, 0], c[:, 1])
    h0 = np.clip(0.04 - 0.1 * (r - 0.15), 0.0, 0.04)
    pile.set_state(h0)
    for _ in range(200):
        pile.step(1.0)
    assert np.array_equal(pile.q[:, H], h0)
    assert np.all(pile.prim[:, [P_U1, P_U2]] == 0.0)
