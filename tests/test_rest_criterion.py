"""The at-rest criterion (docs/physics.md, "When is a run at rest?"): the volume moving
faster than rest_speed, over the cells at least rest_thickness thick, against
rest_fraction of the volume; moving_volume and moving_speed_max report what moves."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import simulation

from unsgran.geometry import rectangle
from unsgran.layout import H
from unsgran.mesh import build_mesh


@pytest.fixture(scope="module")
def mesh():
    return build_mesh(rectangle(1.0, 0.5, 0.1))


def layer_with_a_moving_film(mesh, fraction: float, **numerics):
    """A uniform 1 cm layer at rest with one cell moving at 0.2 m/s whose volume is
    ``fraction`` of the whole."""
    sim = simulation(mesh, phi_bed_deg=30.0, **numerics)
    area = mesh.cell_area
    h = np.full(mesh.n_cell, 0.01)
    c = int(np.argmax(area))
    rest = float(h @ area) - h[c] * area[c]
    h[c] = fraction * rest / (1.0 - fraction) / area[c]
    velocity = np.zeros((mesh.n_cell, 2))
    velocity[c] = (0.2, 0.0)
    sim.set_state(h, velocity)
    return sim


@pytest.mark.parametrize(("fraction", "expected"), [(5e-4, True), (2e-3, False)])
def test_at_rest_when_the_moving_volume_is_within_the_stated_fraction(mesh, fraction, expected):
    sim = layer_with_a_moving_film(mesh, fraction, rest_speed=1e-3, rest_fraction=1e-3)
    assert sim.moving_volume() == pytest.approx(fraction * sim.volume(), rel=1e-12)
    assert sim.moving_speed_max() == pytest.approx(0.2, rel=1e-12)
    assert sim.at_rest() is expected


def test_the_default_asks_that_nothing_moves(mesh):
    sim = layer_with_a_moving_film(mesh, 1e-4)
    assert not sim.at_rest()
    sim.set_state(sim.q[:, H].copy())  # every velocity 0
    assert sim.at_rest() and sim.moving_volume() == 0.0 and sim.moving_speed_max() == 0.0


def test_a_cell_left_out_of_the_test_still_counts_as_moving_volume(mesh):
    sim = layer_with_a_moving_film(mesh, 0.01, rest_thickness=1.0)  # every cell is thinner
    assert sim.at_rest()
    assert sim.moving_volume() == pytest.approx(0.01 * sim.volume(), rel=1e-12)
