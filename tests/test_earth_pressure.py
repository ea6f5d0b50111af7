"""The earth-pressure law reads the velocity divergence in 1/s, on any mesh size."""

from __future__ import annotations

import numpy as np
import pytest

from unsgran.geometry import structured_rectangle
from unsgran.layout import P_DIV
from unsgran.mesh import build_mesh
from unsgran.physics.model import Model, SavageHutter, Switches
from unsgran.solver import Numerics, Simulation

RATE = 0.2  # [1/s]: u = RATE (x - 0.5, y - 0.5), so div u = 2 RATE


@pytest.mark.parametrize("n", [10, 40])
def test_a_uniformly_spreading_layer_has_the_divergence_of_its_velocity(n):
    """A layer on a flat bed spreading as u = r (x - x0, y - y0): after a step every cell
    away from the walls has div u = 2 r [1/s] within 1e-9 (the edge means of a linear
    field), whatever its size (16x smaller cells at n = 40). Sharp Savage-Hutter law:
    the cells are active."""
    mesh = build_mesh(structured_rectangle(n, n, 1.0, 1.0, pattern="alternating"))
    material = SavageHutter(phi_bed_deg=20.0, phi_int_deg=30.0, earth_pressure="savage-hutter")
    sim = Simulation(mesh, Model(material, switches=Switches(basal_friction=False)), Numerics(), {})
    x, y = mesh.cell_centroid[:, 0], mesh.cell_centroid[:, 1]
    ux, uy = RATE * (x - 0.5), RATE * (y - 0.5)
    t1, t2 = mesh.cell_t1, mesh.cell_t2
    velocity = np.column_stack([ux * t1[:, 0] + uy * t1[:, 1], ux * t2[:, 0] + uy * t2[:, 1]])
    sim.set_state(np.full(mesh.n_cell, 0.05), velocity=velocity)
    sim.step(1e-4)
    inner = (x > 0.15) & (x < 0.85) & (y > 0.15) & (y < 0.85)
    np.testing.assert_allclose(sim.prim[inner, P_DIV], 2 * RATE, rtol=1e-9)
