"""Second order (limited linear reconstruction + SSP-RK2): orders, accuracy, balance, positivity."""

from __future__ import annotations

import math

import numpy as np
import pytest

import unsgran.exact as ex
from unsgran.geometry import rectangle, strip, structured_rectangle
from unsgran.layout import P_H, P_U1, P_U2, RE_H, H
from unsgran.mesh import RawMesh, build_mesh
from unsgran.physics.model import Model, SavageHutter
from unsgran.solver import Numerics, Simulation

G = 9.81
WATER = Model(SavageHutter(phi_bed_deg=0.0, phi_int_deg=0.0))


def fitted_order(sizes, errors) -> float:
    """Slope of the least-squares line through (log size, log error)."""
    return float(np.polyfit(np.log(sizes), np.log(errors), 1)[0])


# -- a smooth simple wave: h constant along characteristics x = xi + (3 c(xi) - 2 c_ref) t ---
H_REF, EPS, X0, SIGMA = 0.1, 0.2, 2.0, 0.5
C_REF = math.sqrt(G * H_REF)


def simple_wave_h0(x):
    return H_REF * (1 + EPS * np.exp(-(((x - X0) / SIGMA) ** 2)))


def simple_wave(x, t):
    """Exact right-going simple wave (Riemann invariant u - 2c = -2 c_ref everywhere)."""
    xi = np.array(x, dtype=float)
    for _ in range(60):  # Newton on xi + (3 c(xi) - 2 c_ref) t = x
        h = simple_wave_h0(xi)
        c = np.sqrt(G * h)
        dh = H_REF * EPS * np.exp(-(((xi - X0) / SIGMA) ** 2)) * (-2 * (xi - X0) / SIGMA**2)
        xi -= (xi + (3 * c - 2 * C_REF) * t - x) / (1 + 3 * t * G * dh / (2 * c))
    return simple_wave_h0(xi)


def simple_wave_error(order: int, n: int) -> float:
    mesh = build_mesh(rectangle(5.0, 0.25, 5.0 / n))
    sim = Simulation(mesh, WATER, Numerics(order=order, cfl=0.45), {})
    x = mesh.cell_centroid[:, 0]
    h = simple_wave_h0(x)
    u = 2 * (np.sqrt(G * h) - C_REF)
    sim.set_state(h, velocity=np.column_stack([u, 0 * u]))
    t = 1.2  # before the wave breaks (at 2.08 s)
    sim.run(np.array([t]))
    inner = (x > 0.5) & (x < 4.5)
    w = mesh.cell_area[inner]
    he = simple_wave(x[inner], t)
    return float(np.sum(np.abs(sim.q[inner, H] - he) * w) / np.sum(he * w))


@pytest.mark.slow
def test_measured_orders_on_four_unstructured_meshes():
    """L1 order >= 1.8 at second order and about 1 at first order (fit over 4 meshes)."""
    ns = [40, 80, 160, 320]
    sizes = [5.0 / n for n in ns]
    second = [simple_wave_error(2, n) for n in ns]
    first = [simple_wave_error(1, n) for n in ns]
    p2, p1 = fitted_order(sizes, second), fitted_order(sizes, first)
    print("second order errors", second, "order", p2, "| first order errors", first, "order", p1)
    assert p2 >= 1.8, (second, p2)
    assert 0.8 <= p1 <= 1.25, (first, p1)
    assert all(a < b for a, b in zip(second, first, strict=True))


def strip_profile(mesh, values):
    xs, inverse = np.unique(np.round(mesh.cell_centroid[:, 0], 9), return_inverse=True)
    return xs, np.bincount(inverse, values) / np.bincount(inverse)


@pytest.mark.parametrize("scheme", ["wave-propagation", "fractional-step"])
def test_dam_breaks_are_tighter_at_second_order(scheme):
    """Ritter and Stoker at 200 cells: relative L1 of h < 1.5 %, fronts within a cell."""
    mesh = build_mesh(strip(10.0, 0.1, 200, n_across=2))
    x = mesh.cell_centroid[:, 0]
    for h_right in (0.0, 0.001):
        sim = Simulation(mesh, WATER, Numerics(order=2, scheme=scheme), {"east": "open", "west": "open"})
        sim.set_state(np.where(x < 5.0, 0.005, h_right))
        sim.run(np.array([6.0]))
        xs, hs = strip_profile(mesh, sim.q[:, H])
        he, _ = ex.ritter(xs, 6.0, 0.005, 5.0) if h_right == 0 else ex.stoker(xs, 6.0, 0.005, h_right, 5.0)
        l1 = np.abs(hs - he).sum() / he.sum()
        # the front: 5 % of h_L on a dry bed; Stoker's shock: halfway up its jump
        level = 0.05 * 0.005 if h_right == 0 else 0.5 * (h_right + ex.stoker_middle_state(0.005, h_right)[0])
        front = ex.front_position(xs, hs, level)
        exact_front = ex.front_position(xs, he, level)
        assert l1 < 0.015, (h_right, l1)
        assert abs(front - exact_front) < 10.0 / 200, (h_right, front, exact_front)
        assert (sim.q[:, H] >= 0).all()


def test_mangeney_at_second_order():
    """Mangeney et al. 2000 (35 deg slope, 25 deg friction): relative L1 < 2 %, front within 2 cells."""
    theta, delta, h0, dam, t = 35.0, 25.0, 0.05, 3.0, 0.3
    slope = math.tan(math.radians(theta))
    n = 600
    mesh = build_mesh(strip(6.0, 0.06, n, n_across=2, z=lambda x, y: -x * slope))
    sim = Simulation(
        mesh, Model(SavageHutter(phi_bed_deg=delta, phi_int_deg=delta)), Numerics(order=2), {"east": "open"}
    )
    s = mesh.cell_centroid[:, 0] / math.cos(math.radians(theta))
    sim.set_state(np.where(s < dam, h0, 0.0))
    sim.run(np.array([t]))
    xs, inverse = np.unique(np.round(s, 9), return_inverse=True)
    hs = np.bincount(inverse, sim.q[:, H]) / np.bincount(inverse)
    he, _ = ex.mangeney(xs, t, h0, theta, delta, x_dam=dam)
    window = (xs > dam - 1.5) & (xs < dam + 2.0)
    l1 = np.abs(hs - he)[window].sum() / he[window].sum()
    ds = 6.0 / math.cos(math.radians(theta)) / n
    front, exact_front = ex.front_position(xs, hs, 0.05 * h0), ex.front_position(xs, he, 0.05 * h0)
    assert l1 < 0.02, l1
    assert abs(front - exact_front) < 2 * ds, (front, exact_front, ds)


def bump_lake(size: float, emerged: bool):
    raw = rectangle(1.0, 1.0, size)
    r2 = (raw.nodes[:, 0] - 0.5) ** 2 + (raw.nodes[:, 1] - 0.5) ** 2
    top = 0.15 if emerged else 0.06
    raw.node_data["bed_offset"] = top * np.exp(-r2 / 0.02)
    mesh = build_mesh(raw)
    surface = 0.1
    return mesh, np.maximum(surface - mesh.cell_bed_offset, 0.0)


@pytest.mark.parametrize("emerged", [False, True])
def test_lake_at_rest_is_exact_at_second_order(emerged):
    mesh, h = bump_lake(0.04, emerged)
    sim = Simulation(mesh, WATER, Numerics(order=2), {})
    sim.set_state(h)
    v0 = sim.volume()
    for _ in range(2000):
        sim.step(0.01)
    speed = np.hypot(sim.prim[:, P_U1], sim.prim[:, P_U2])
    assert speed.max() < 1e-10
    assert np.allclose(sim.q[:, H], h, rtol=1e-12, atol=1e-15)
    assert abs(sim.volume() - v0) <= 1e-12 * v0


def test_deposit_at_rest_is_exact_at_second_order():
    """A cone whose flanks are below the friction angle, on a 10 deg slope, phi_bed = 30 deg."""
    raw = structured_rectangle(
        30, 30, 1.0, 1.0, pattern="alternating", z=lambda x, y: -x * math.tan(math.radians(10))
    )
    mesh = build_mesh(raw)
    c = mesh.cell_centroid
    r = np.hypot(c[:, 0] - 0.5, c[:, 1] - 0.5)
    h = np.maximum(0.05 - 0.2 * r, 0.0)  # flank slope 0.2 < tan 30 - tan 10
    sim = Simulation(mesh, Model(SavageHutter(phi_bed_deg=30.0, phi_int_deg=30.0)), Numerics(order=2), {})
    sim.set_state(h)
    for _ in range(2000):
        sim.step(0.01)
    assert (sim.prim[:, P_U1] == 0).all() and (sim.prim[:, P_U2] == 0).all()
    assert np.array_equal(sim.q[:, H], h)


def test_thacker_moving_shoreline_stays_positive():
    """Thacker (1981) planar surface oscillating in a paraboloid: h >= 0 always, volume to
    1e-12, and the water's mean velocity follows the exact u = -eta0 omega sin(omega t)."""
    a, h0, eta0 = 1.0, 0.1, 0.5  # SWASHES' parameters: surface shift eta0 a / ... [m]
    raw = rectangle(4.0, 4.0, 0.05, x0=-2.0, y0=-2.0)
    x, y = raw.nodes[:, 0], raw.nodes[:, 1]
    raw = RawMesh(
        raw.nodes,
        raw.triangles,
        raw.boundary_edges,
        raw.boundary_tags,
        raw.boundary_names,
        {"bed_offset": -h0 * (1 - (x**2 + y**2) / a**2)},
        raw.source,
    )
    mesh = build_mesh(raw)
    omega = math.sqrt(2 * G * h0) / a
    cx, cy = mesh.cell_centroid[:, 0], mesh.cell_centroid[:, 1]
    bed = mesh.cell_bed_offset
    surface = eta0 * h0 / a**2 * (2 * cx - eta0)
    sim = Simulation(mesh, WATER, Numerics(order=2), {})
    h_init = np.maximum(surface - bed, 0.0)
    v_exact0 = eta0 * omega
    sim.set_state(h_init, velocity=np.column_stack([0 * cx, np.where(h_init > 0, v_exact0, 0.0)]))
    v0 = sim.volume()
    period = 2 * math.pi / omega
    for t in np.linspace(period / 8, period, 8):
        sim.run(np.array([t]))
        h = sim.q[:, H]
        assert (h >= 0).all()
        assert abs(sim.volume() - v0) <= 1e-12 * v0
        wet = h > 1e-3
        w = h[wet] * mesh.cell_area[wet]
        u_mean = np.sum(sim.prim[wet, P_U1] * w) / w.sum()
        v_mean = np.sum(sim.prim[wet, P_U2] * w) / w.sum()
        u_ex, v_ex = -eta0 * omega * math.sin(omega * t), eta0 * omega * math.cos(omega * t)
        assert math.hypot(u_mean - u_ex, v_mean - v_ex) < 0.1 * eta0 * omega, (t, u_mean, u_ex, v_mean, v_ex)
    del cy


def neighbourhood_range(sim, values):
    """Per cell, the least and largest of ``values`` over the cell and its neighbours."""
    ec = sim.edge_cells
    lo, hi = values.copy(), values.copy()
    for k in range(3):
        e, side = sim.cell_edges[:, k], sim.cell_edge_side[:, k]
        o = ec[e, 1 - side]
        v = np.where(o >= 0, values[np.maximum(o, 0)], values)
        lo, hi = np.minimum(lo, v), np.maximum(hi, v)
    return lo, hi


def test_thin_layer_meeting_a_deposit_on_a_steep_slope_keeps_h_within_range():
    """A 5 mm layer sliding at 2 m/s onto a resting 38 mm deposit on a 40 deg slope (the back
    of problem II's deposit). The head h + Phi/kg falls 11 mm per cell here, so at the
    junction it has extrema that the limiter flattens; reconstructed as such, h at the
    midpoints would leave the range of the cell and its neighbours by half the drop (5 mm),
    and the fast layer drains into a ridge. The reconstruction falls back to h there: every
    midpoint thickness lies within its neighbourhood's range."""
    theta = math.radians(40.0)
    mesh = build_mesh(strip(1.0, 0.02, 100, n_across=1, z=lambda x, y: -x * math.tan(theta)))
    sim = Simulation(mesh, Model(SavageHutter(phi_bed_deg=29.0, phi_int_deg=40.0)), Numerics(order=2), {})
    thin = mesh.cell_centroid[:, 0] < 0.5
    u = np.where(thin, 2.0, 0.0)
    sim.set_state(np.where(thin, 0.005, 0.038), velocity=np.column_stack([u, 0 * u]))
    sim.stepper.edges(sim.prim)
    h = sim.prim[:, P_H]
    lo, hi = neighbourhood_range(sim, h)
    for k in range(3):
        e, side = sim.cell_edges[:, k], sim.cell_edge_side[:, k]
        inner = sim.edge_cells[e, 1 - side] >= 0
        h_e = sim.recon[e[inner], side[inner], RE_H]
        c = np.flatnonzero(inner)
        assert (h_e >= lo[c] - 1e-12).all() and (h_e <= hi[c] + 1e-12).all(), k
        # far from the junction the uniform layer is reconstructed exactly
        deep = inner & (mesh.cell_centroid[:, 0] > 0.6)
        assert np.allclose(sim.recon[e[deep], side[deep], RE_H], 0.038, rtol=1e-12)


def test_thin_front_cell_below_a_thick_one_on_a_steep_slope_holds_what_it_carries():
    """A 5 cm front cell on a 22 deg slope, a 1.25 m cell upslope and dry cells downslope
    (cell 5546 of examples/terrain_workflow_coarse.toml after the first Heun stage, its
    four triangles as in that mesh). Its head h + Phi/kg falls faster than the bed towards
    the dry cells, although their beds lie below its free surface, so the head put -0.27
    and -0.66 m at those midpoints (first order there) and 1.08 m, 21 times what the cell
    holds, at the edge to the thick cell: the stage sent out half the cell, its momentum
    stayed, and the cell left the step at 50.9 m/s (first order: 31.6 m/s at most in that
    run). Reconstructed as h there, every midpoint thickness is >= 0 and, as the three
    midpoints of a linear profile average to the cell's value, none exceeds 3 h_c."""
    nodes = np.array(
        [
            [52.80, 101.60, 492.49],
            [0.00, 102.28, 510.55],
            [25.23, 56.43, 487.00],
            [87.10, 48.66, 467.94],
            [55.54, 0.00, 462.19],
            [101.63, 101.84, 477.23],
        ]
    )
    tris = np.array([[0, 2, 3], [0, 1, 2], [3, 2, 4], [0, 3, 5]])
    none = np.zeros((0, 2), dtype=np.int64)
    mesh = build_mesh(RawMesh(nodes, tris, none, np.zeros(0, dtype=np.int64), ()))
    model = Model(SavageHutter(phi_bed_deg=15.0, phi_int_deg=30.0, earth_pressure="hydrostatic"))
    sim = Simulation(mesh, model, Numerics(order=2, h_dry=0.01), {})
    h_c = 0.0517
    sim.set_state(np.array([h_c, 1.2546, 0.0, 0.0]))
    sim.stepper.edges(sim.prim)
    e, side = sim.cell_edges[0], sim.cell_edge_side[0]
    h_e = sim.recon[e, side, RE_H]
    assert (h_e >= 0.0).all() and (h_e <= 3.0 * h_c).all(), h_e  # measured 0.142, 0.013, 0
    # a lake's shoreline keeps its negative midpoint thickness where the bed is above the
    # lake (emerged): the edge stays first order, the lake exact
    # (test_lake_at_rest_is_exact_at_second_order, emerged)
