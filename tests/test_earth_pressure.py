"""The earth-pressure law reads the velocity divergence in 1/s, on any mesh size."""

from __future__ import annotations

import numpy as np
import pytest

from unsgran.geometry import structured_rectangle
from unsgran.layout import C_GN, P_DIV, P_H, P_KG, P_U1, P_U2
from unsgran.mesh import build_mesh
from unsgran.physics.earth_pressure import depends_on_divergence, savage_hutter_coefficients
from unsgran.physics.model import Model, SavageHutter, Switches
from unsgran.solver import Numerics, Simulation

RATE = 0.2  # [1/s]: u = RATE (x - 0.5, y - 0.5), so div u = 2 RATE


def _spreading_layer(n: int, earth_pressure: str) -> tuple[Simulation, np.ndarray]:
    """A 0.05 m layer on a flat n x n unit square without basal friction, spreading as
    u = RATE (x - 0.5, y - 0.5); returns the simulation and the velocities [m/s] in each
    cell's frame."""
    mesh = build_mesh(structured_rectangle(n, n, 1.0, 1.0, pattern="alternating"))
    material = SavageHutter(phi_bed_deg=20.0, phi_int_deg=30.0, earth_pressure=earth_pressure)
    sim = Simulation(mesh, Model(material, switches=Switches(basal_friction=False)), Numerics(), {})
    x, y = mesh.cell_centroid[:, 0], mesh.cell_centroid[:, 1]
    ux, uy = RATE * (x - 0.5), RATE * (y - 0.5)
    t1, t2 = mesh.cell_t1, mesh.cell_t2
    velocity = np.column_stack([ux * t1[:, 0] + uy * t1[:, 1], ux * t2[:, 0] + uy * t2[:, 1]])
    sim.set_state(np.full(mesh.n_cell, 0.05), velocity=velocity)
    return sim, velocity


@pytest.mark.parametrize("n", [10, 40])
def test_a_uniformly_spreading_layer_has_the_divergence_of_its_velocity(n):
    """A layer on a flat bed spreading as u = r (x - x0, y - y0): the state's primitives,
    which its first step's edges take their earth pressure from, give every cell away from
    the walls div u = 2 r [1/s] within 1e-9 (the edge means of a linear field), whatever
    its size (16x smaller cells at n = 40), and the active coefficient (sharp
    Savage-Hutter law); after a step they give the divergence of the new velocities."""
    sim, velocity = _spreading_layer(n, "savage-hutter")
    x, y = sim.mesh.cell_centroid[:, 0], sim.mesh.cell_centroid[:, 1]
    inner = (x > 0.15) & (x < 0.85) & (y > 0.15) & (y < 0.85)
    np.testing.assert_allclose(sim.prim[inner, P_DIV], 2 * RATE, rtol=1e-9)
    k_act, _ = savage_hutter_coefficients(30.0, 20.0)
    np.testing.assert_allclose(sim.prim[inner, P_KG], k_act * sim.cgeo[inner, C_GN], rtol=1e-12)
    sim.step(1e-4)
    after = sim.prim.copy()
    assert np.abs(after[:, P_U1] - velocity[:, 0]).max() > 0.0  # the velocities did change
    sim.set_state(after[:, P_H], velocity=after[:, [P_U1, P_U2]])  # the same state, set afresh
    np.testing.assert_array_equal(after[:, P_DIV], sim.prim[:, P_DIV])
    np.testing.assert_array_equal(after[:, P_KG], sim.prim[:, P_KG])


@pytest.mark.parametrize("rate", [0.0, 5.0])
def test_a_cell_at_rest_beside_moving_material_has_the_coefficient_of_no_deformation(rate):
    """One half of a uniform layer on a flat bed slides away from the other at 0.1 m/s, the
    other rests, held by its friction: after a step every cell at rest, those bordering the
    moving half too, has div u = 0 and the coefficient of no deformation (k_act with the
    sharp switch, 1 with a blend rate), while moving cells at the border have the
    divergence their velocity jump makes."""
    mesh = build_mesh(structured_rectangle(20, 10, 1.0, 0.5, pattern="alternating"))
    material = SavageHutter(
        phi_bed_deg=20.0, phi_int_deg=30.0, earth_pressure="savage-hutter", earth_pressure_rate=rate
    )
    model = Model(material)
    sim = Simulation(mesh, model, Numerics(), {})
    x = mesh.cell_centroid[:, 0]
    moving = x < 0.5
    velocity = np.zeros((mesh.n_cell, 2))  # 0.1 m/s along -x, in each cell's frame
    velocity[moving, 0] = -0.1 * mesh.cell_t1[moving, 0]
    velocity[moving, 1] = -0.1 * mesh.cell_t2[moving, 0]
    sim.set_state(np.full(mesh.n_cell, 0.02), velocity=velocity)
    sim.step(1e-4)
    speed = np.hypot(sim.prim[:, P_U1], sim.prim[:, P_U2])
    at_rest = speed == 0.0
    pairs = sim.stepper.edge_cells[: sim.stepper.n_interior]
    bordering = np.zeros(mesh.n_cell, dtype=bool)
    for a, b in ((0, 1), (1, 0)):
        bordering[pairs[:, a][at_rest[pairs[:, a]] & ~at_rest[pairs[:, b]]]] = True
    assert bordering.sum() >= 10 and (speed[moving] > 0.09).all() and at_rest[~moving].all()
    assert (sim.prim[at_rest, P_DIV] == 0.0).all()
    k_act, _ = savage_hutter_coefficients(30.0, 20.0)
    k = k_act if rate == 0.0 else 1.0
    np.testing.assert_allclose(sim.prim[at_rest, P_KG], k * model.gravity, rtol=1e-12)
    assert (np.abs(sim.prim[moving & (x > 0.4), P_DIV]) > 0.0).any()


def test_only_a_law_whose_k_depends_on_the_divergence_computes_it():
    """k_act = k_pass = 1 (hydrostatic), or k_act = k_pass with the sharp switch: k is the
    same for every divergence, which is then not computed (P_DIV = 0, kg = k g_n); the
    Savage-Hutter law, sharp or blended, and equal coefficients other than 1 with a
    blend, depend on it."""
    for params, depends in (
        ([1.0, 1.0, 0.0], False),
        ([1.0, 1.0, 10.0], False),
        ([2.0, 2.0, 0.0], False),
        ([2.0, 2.0, 10.0], True),
        ([0.3, 3.5, 0.0], True),
        ([0.3, 3.5, 100.0], True),
    ):
        assert depends_on_divergence(np.array(params)) == depends, params
    sim, _ = _spreading_layer(10, "hydrostatic")
    assert (sim.prim[:, P_DIV] == 0.0).all()
    np.testing.assert_array_equal(sim.prim[:, P_KG], sim.cgeo[:, C_GN])
