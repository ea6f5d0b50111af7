"""Mass conservation (DESIGN.md 5, "Mass"): volume to round-off in a closed domain, and
the budget initial = inside + outflow when a boundary is open.

The flow: a paraboloid pile (0.1 m high, radius 0.3 m) released on a 30-degree slope with
Coulomb friction 20 degrees on an unstructured gmsh mesh — 2-D, moving, with wet/dry
fronts, reaching the downslope wall within the run. Tolerance 1e-12 relative: the
update is conservative (each edge's mass flux leaves one cell and enters the other), so
only summation round-off over ~2,000 cells and ~300 steps remains (measured ~1e-15).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import SCHEMES, G, simulation

from unsgran.layout import P_U1, P_U2, H

TIMES = np.array([0.25, 0.5, 1.0, 1.5])


def pile(mesh) -> np.ndarray:
    c = mesh.cell_centroid
    r2 = (c[:, 0] - 0.8) ** 2 + (c[:, 1] - 0.5) ** 2
    return np.maximum(0.1 * (1.0 - r2 / 0.3**2), 0.0)


@pytest.mark.parametrize("scheme", SCHEMES)
def test_closed_domain_conserves_volume(gmsh_slope, scheme):
    sim = simulation(gmsh_slope, phi_bed_deg=20.0, scheme=scheme)
    sim.set_state(pile(gmsh_slope))
    v0 = sim.volume()
    rec = sim.run(TIMES)
    drift = np.abs(np.array(rec.volume) - v0).max() / v0
    assert drift <= 1e-12, f"relative volume drift {drift:.2e}"
    assert rec.outflow[-1] == 0.0
    # It did move, all the way to the downslope (east) wall and spreading across.
    east = gmsh_slope.cell_centroid[:, 0] > 1.9
    assert rec.h[-1][east].max() > 1e-3
    assert np.abs(rec.velocity[2]).max() > 0.5
    assert (rec.h[-1] >= 0.0).all()


@pytest.mark.parametrize("scheme", SCHEMES)
def test_open_boundary_budget_closes(gmsh_slope, scheme):
    """East (downslope) edge open: volume inside + volume counted out = initial volume."""
    sim = simulation(gmsh_slope, phi_bed_deg=20.0, scheme=scheme, boundaries={"east": "open"})
    sim.set_state(pile(gmsh_slope))
    v0 = sim.volume()
    rec = sim.run(TIMES)
    budget = np.array(rec.volume) + np.array(rec.outflow)
    error = np.abs(budget - v0).max() / v0
    assert error <= 1e-12, f"relative budget error {error:.2e}"
    assert rec.outflow[-1] > 0.5 * v0  # most of it left: the open edge was really used
    assert np.all(np.diff(rec.outflow) >= 0.0)
    assert float(sim.q[:, H] @ sim.mesh.cell_area) == pytest.approx(rec.volume[-1], rel=1e-15)


@pytest.mark.parametrize("scheme", SCHEMES)
def test_no_cell_outruns_the_dry_front(gmsh_slope, scheme):
    """Speeds stay physical in the thin cells at the wet/dry margin (DESIGN.md 2.4,
    "velocities desingularised in thin cells"). In the sliding frame of a Coulomb mass on
    a uniform slope nothing moves faster than the dry-bed front of the deepest point,
    2 c0 + m t with c0 = sqrt(g cos(theta) h_max) and m = g (sin(theta) - cos(theta)
    tan(delta)) (Mangeney's front speed; a 2-D radial spread is slower still). Checked
    after every step up to 1 s in every cell that carries momentum (h > h_dry), with 50 %
    allowance for numerical overshoot."""
    theta, delta = math.radians(30.0), math.radians(20.0)
    c0 = math.sqrt(G * math.cos(theta) * 0.1)
    m = G * (math.sin(theta) - math.cos(theta) * math.tan(delta))
    sim = simulation(gmsh_slope, phi_bed_deg=20.0, scheme=scheme)
    sim.set_state(pile(gmsh_slope))
    worst = (0.0, 0.0, 0.0, 0.0)  # ratio, time, speed, h
    while sim.time < 1.0:
        sim.step(1.0 - sim.time)
        speed = np.hypot(sim.prim[:, P_U1], sim.prim[:, P_U2])
        i = int(np.argmax(speed))
        ratio = speed[i] / (2.0 * c0 + m * sim.time)
        if ratio > worst[0]:
            worst = (ratio, sim.time, float(speed[i]), float(sim.q[i, H]))
    assert worst[0] <= 1.5, (
        f"speed {worst[2]:.3g} m/s = {worst[0]:.2f} x the front speed at t = {worst[1]:.3f} s "
        f"in a cell {worst[3]:.2g} m thick"
    )
