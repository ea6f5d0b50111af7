"""Second order on steep, curved, rough terrain: no speed spikes.

The path (unsgran.terrain.synthetic.AvalanchePath): a convex rollover from 15 to 40
degrees, a 40 degree track in an 8 m deep gully, a concave bend to the flat runout over
150 m, 1 m of roughness correlated over 8 m; 5 m triangles (10,280), a 60 x 60 m release
5 m thick (vertical), Coulomb 20 degrees, curvature on, h_dry = 1 cm. Measured
(NUMBA_NUM_THREADS=1): speed_max 59.8 m/s at first order; at second order 111.1 m/s
while the positivity drain scaled the mass flux of an edge and not the momentum that
mass carries.
"""

from __future__ import annotations

import numpy as np
import pytest
import shapely

from unsgran.geometry.terrain import SizeSpec, dem_mesh
from unsgran.mesh import build_mesh
from unsgran.physics.model import Model, SavageHutter, Switches
from unsgran.solver import Numerics, Simulation
from unsgran.terrain.release import cover_fraction
from unsgran.terrain.synthetic import AvalanchePath, path_dem

PATH = AvalanchePath(roughness=1.0)
RELEASE = shapely.box(30.0, -30.0, 90.0, 30.0)
REST = dict(rest_speed=1e-3, rest_fraction=1e-3)


def coulomb(phi: float) -> Model:
    return Model(
        SavageHutter(phi_bed_deg=phi, phi_int_deg=30.0, earth_pressure="hydrostatic"),
        gravity=9.81,
        switches=Switches(curvature=True),
    )


@pytest.fixture(scope="module")
def path_mesh():
    dem = path_dem(PATH, (-20.0, -90.0, 820.0, 90.0), 2.0)
    return build_mesh(dem_mesh(dem, shapely.box(0.0, -70.0, 800.0, 70.0), SizeSpec(5.0), release=RELEASE).raw)


def path_run(mesh, order: int, t_end: float) -> Simulation:
    """Release and run to t_end, stopping at the first output (every 2 s) at rest."""
    sim = Simulation(mesh, coulomb(20.0), Numerics(order=order, h_dry=0.01, **REST), boundaries={})
    sim.set_state(5.0 * cover_fraction(mesh.nodes, mesh.triangles, RELEASE) * mesh.cell_normal[:, 2])
    sim.run(np.arange(2.0, t_end + 1e-9, 2.0), stop_at_rest=True)
    return sim


@pytest.fixture(scope="module")
def runs(path_mesh):
    return {order: path_run(path_mesh, order, 120.0) for order in (1, 2)}


def test_second_order_speed_on_a_steep_rough_path_is_that_of_first_order(runs):
    """No isolated spikes: the largest speed anywhere at any time (speed_max in result.nc)
    within 10 % of first order's. With a drain that scaled the mass flux alone, thin
    cells on the runout behind a drained one reached 111 m/s (first order 59.8 m/s): the
    drain held the neighbour's mass back but let its momentum through, in every first
    Heun stage."""
    first = float(runs[1].speed_max.max())
    second = float(runs[2].speed_max.max())
    assert 40.0 < first < 70.0, first  # measured 59.8 m/s
    assert second <= 1.1 * first, (second, first)
