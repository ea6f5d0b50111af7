"""Second order on steep, curved, rough terrain: no speed spikes, the run comes to rest,
and a deposit that friction stops stays exactly at rest.

The path (unsgran.terrain.synthetic.AvalanchePath): a convex rollover from 15 to 40
degrees, a 40 degree track in an 8 m deep gully, a concave bend to the flat runout over
150 m, 1 m of roughness correlated over 8 m; 5 m triangles (10,280), a 60 x 60 m release
5 m thick (vertical), Coulomb 20 degrees, curvature on, h_dry = 1 cm. Measured
(NUMBA_NUM_THREADS=1): speed_max 59.8 m/s at first order, 63.2 m/s at second order
(111.1 m/s while the positivity drain scaled the mass flux of an edge and not the
momentum that mass carries); 211 steps drained at second order, none at first; at rest
(less than 0.1 % of the volume faster than 1 mm/s) from 36 s at first order, 90 s at
second order, where films of 1-2 h_dry slide on the slopes steeper than 20 degrees.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely

from unsgran.geometry.terrain import SizeSpec, dem_mesh
from unsgran.layout import P_U1, P_U2, H
from unsgran.mesh import build_mesh
from unsgran.physics.model import Model, SavageHutter, Switches
from unsgran.solver import Numerics, Simulation
from unsgran.terrain.release import cover_fraction
from unsgran.terrain.synthetic import AvalanchePath, SlopeToPlain, path_dem, slope_dem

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


def test_second_order_run_on_a_steep_rough_path_comes_to_rest(runs):
    """At some output before 120 s less than 0.1 % of the volume moves faster than 1 mm/s
    (measured: 90 s). What still moves are films of 1-2 h_dry on the slopes steeper than
    20 degrees, which cannot rest there: they keep the moving fraction at 0.06-0.21 %
    after 60 s, so this asserts the first output at rest, not that it stays below."""
    for order, sim in runs.items():
        assert sim.at_rest(), (order, sim.time, sim.moving_volume() / sim.volume())
        assert sim.time < 120.0, (order, sim.time)  # measured 36 s (order 1), 90 s (order 2)


def test_a_deposit_that_friction_stops_stays_bit_identical_at_second_order():
    """A cone on the concave bend of a 30 degree slope, every flank below its angle of
    repose (phi_bed = 25 degrees), curvature on, released with a creep of 1 cm/s downslope:
    friction stops it within the first step, and from then on it is exactly at rest (zero
    velocities, thickness bit-identical). Heun's plain average kept half the start
    momentum every step (1e-36 m/s after 120 steps, never 0), so the deposit was never
    weighed at rest and crept on at millimetres of thickness per step."""
    profile = SlopeToPlain(theta0_deg=30.0, bend_start=100.0, bend_end=300.0)
    dem = slope_dem(profile, (-10.0, -70.0, 410.0, 70.0), 2.0)
    mesh = build_mesh(dem_mesh(dem, shapely.box(0.0, -60.0, 400.0, 60.0), SizeSpec(6.0)).raw)
    c = mesh.cell_centroid
    xi0, radius, height = 230.0, 35.0, 2.0  # the bed there: 19 deg upslope to 8 deg downslope
    h = np.maximum(height * (1.0 - np.hypot(c[:, 0] - xi0, c[:, 1]) / radius), 0.0)
    pile = h > 0
    assert profile.theta_deg(np.array([xi0 - radius]))[0] < 25.0 - math.degrees(math.atan(height / radius))
    sim = Simulation(mesh, coulomb(25.0), Numerics(order=2, h_dry=0.01), boundaries={})
    down = np.column_stack([np.where(pile, 0.01, 0.0), np.zeros(mesh.n_cell)])  # along t1, downslope (+x)
    sim.set_state(h, velocity=down)
    for _ in range(3):
        sim.step(1.0)
    assert (sim.prim[:, P_U1] == 0.0).all() and (sim.prim[:, P_U2] == 0.0).all()
    stopped = sim.q[:, H].copy()
    for _ in range(300):
        sim.step(1.0)
    assert (sim.prim[:, P_U1] == 0.0).all() and (sim.prim[:, P_U2] == 0.0).all()
    assert np.array_equal(sim.q[:, H], stopped)
