"""Cross-slope internal friction (the paper's eqs. 3-4) for dry and saturated material."""

from __future__ import annotations

import math

import numpy as np
import pytest

from unsgran import layout as L
from unsgran.geometry import structured_rectangle
from unsgran.layout import HU, HV, PH_INT
from unsgran.mesh import build_mesh
from unsgran.physics.model import IversonDenlinger, Model, SavageHutter, Switches
from unsgran.solver import Numerics, Simulation

G = 9.81
PHI_INT = 40.0


@pytest.fixture(scope="module")
def flat_box():
    return build_mesh(structured_rectangle(20, 20, 1.0, 1.0, pattern="alternating"))


def _dry(internal: bool | None) -> Model:
    material = SavageHutter(phi_bed_deg=0.0, phi_int_deg=PHI_INT, earth_pressure="hydrostatic")
    switches = Switches(basal_friction=False, curvature=False, internal_friction=internal)
    return Model(material, switches=switches)


def test_the_default_is_the_materials_own():
    """Off for Savage-Hutter (its theory neglects the cross-slope stress gradients), on
    for Iverson-Denlinger; an explicit switch wins either way."""
    sin_int = math.sin(math.radians(PHI_INT))
    assert _dry(None).phys[PH_INT] == 0.0
    assert _dry(True).phys[PH_INT] == pytest.approx(sin_int, rel=1e-15)
    saturated = IversonDenlinger(phi_bed_deg=28.0, phi_int_deg=42.0, pore_pressure_ratio=0.5)
    assert Model(saturated).phys[PH_INT] == pytest.approx(math.sin(math.radians(42.0)), rel=1e-15)
    assert Model(saturated, switches=Switches(internal_friction=False)).phys[PH_INT] == 0.0


def _world_x_momentum(sim: Simulation) -> np.ndarray:
    mesh = sim.mesh
    return sim.q[:, HU] * mesh.cell_t1[:, 0] + sim.q[:, HV] * mesh.cell_t2[:, 0]


@pytest.mark.parametrize("shear", [0.5, -0.5])
def test_a_sheared_dry_layer_feels_the_term_with_lambda_zero(flat_box, shear):
    """A dry layer on a flat bed, thicker across (h = 0.1 + 0.05 y), sliding along x with
    a cross shear du/dy = shear: the term adds -sgn(du/dy) h k d(g h)/dy sin(phi_int)
    (k = 1) to the x-momentum, and nothing along y. Measured as the difference of one step
    with the switch on and off, in the cells away from the walls (Green-Gauss gradients of
    the edge means: within 2 % of the exact 0.05 g)."""
    mesh = flat_box
    x, y = mesh.cell_centroid[:, 0], mesh.cell_centroid[:, 1]
    h = 0.1 + 0.05 * y
    u_x = 0.3 + shear * (y - 0.5)
    t1, t2 = mesh.cell_t1, mesh.cell_t2
    velocity = np.column_stack([u_x * t1[:, 0], u_x * t2[:, 0]])  # (u_x, 0) in each cell's frame
    steps = {}
    for internal in (False, True):
        sim = Simulation(mesh, _dry(internal), Numerics(), {})
        sim.set_state(h, velocity=velocity)
        dt = sim.step(1e-3)
        steps[internal] = (dt, _world_x_momentum(sim))
    assert steps[True][0] == steps[False][0]
    dt = steps[True][0]
    inner = (x > 0.1) & (x < 0.9) & (y > 0.1) & (y < 0.9)
    added = (steps[True][1] - steps[False][1])[inner] / dt
    expected = -math.copysign(1.0, shear) * h[inner] * 0.05 * G * math.sin(math.radians(PHI_INT))
    np.testing.assert_allclose(added, expected, rtol=0.02)


@pytest.mark.parametrize("shear", [2e-4, -2e-4])
def test_the_term_does_not_reverse_the_shear_it_resists(flat_box, shear):
    """The same layer with a shear 2,500 times smaller: a step of the full term would
    change u by about 50 times the velocity difference across a cell, reversing the shear
    it resists. Over a step the term changes a cell's velocity by at most |du/dy| times the
    centroid spacing 2 r (r the inradius), with the term's sign: the cells away from the
    walls get exactly that cap."""
    mesh = flat_box
    x, y = mesh.cell_centroid[:, 0], mesh.cell_centroid[:, 1]
    h = 0.1 + 0.05 * y
    u_x = 0.3 + shear * (y - 0.5)
    t1, t2 = mesh.cell_t1, mesh.cell_t2
    velocity = np.column_stack([u_x * t1[:, 0], u_x * t2[:, 0]])
    steps = {}
    for internal in (False, True):
        sim = Simulation(mesh, _dry(internal), Numerics(), {})
        sim.set_state(h, velocity=velocity)
        dt = sim.step(1e-3)
        steps[internal] = (dt, _world_x_momentum(sim))
    dt = steps[True][0]
    inner = (x > 0.1) & (x < 0.9) & (y > 0.1) & (y < 0.9)
    added = (steps[True][1] - steps[False][1])[inner]
    full = dt * h[inner] * 0.05 * G * math.sin(math.radians(PHI_INT))
    cap = h[inner] * abs(shear) * 2.0 * sim.cgeo[inner, L.C_INRAD]
    assert np.all(cap < 0.05 * full)  # the cap acts
    np.testing.assert_allclose(added, -math.copysign(1.0, shear) * cap, rtol=0.02)
