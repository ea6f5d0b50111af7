"""Iverson-Denlinger (saturated) model: each source term against its exact solution."""

from __future__ import annotations

import math

import numpy as np
import pytest

import unsgran.exact as ex
from unsgran.geometry import strip, structured_rectangle
from unsgran.layout import HP, P_KG, P_LAM, P_U1, P_U2, H
from unsgran.mesh import build_mesh
from unsgran.physics.model import IversonDenlinger, Model, Switches
from unsgran.solver import Numerics, Simulation

G = 9.81
ONLY_TRANSPORT = Switches(
    basal_friction=False,
    basal_drag=False,
    viscous_diffusion=False,
    internal_friction=False,
    pore_pressure_diffusion=False,
    curvature=False,
)


def saturated(**kw) -> IversonDenlinger:
    base = dict(
        phi_bed_deg=28.0,
        phi_int_deg=42.0,
        density=2000.0,
        fluid_fraction=0.4,
        fluid_viscosity=0.1,
        solid_density=2700.0,
        fluid_density=1200.0,
        diffusivity=0.0,
        pore_pressure_ratio=0.5,
        pore_pressure_transport="pressure",
    )
    base.update(kw)
    return IversonDenlinger(**base)


@pytest.fixture(scope="module")
def flat_box():
    return build_mesh(structured_rectangle(12, 12, 1.2, 1.2, pattern="alternating"))


def test_diffusion_relaxes_lambda_at_the_exact_rate(flat_box):
    """A uniform layer at rest: lambda -> rho_f/rho at rate pi^2 D / (4 h^2) (both transports)."""
    h0, D = 0.05, 1e-3
    rate = math.pi**2 * D / (4 * h0**2)
    times = np.array([0.5, 1.0, 2.0, 4.0]) / rate
    for transport in ("pressure", "ratio"):
        mat = saturated(diffusivity=D, pore_pressure_ratio=0.9, pore_pressure_transport=transport)
        sim = Simulation(flat_box, Model(mat), Numerics(), {})
        sim.set_state(np.full(flat_box.n_cell, h0))
        rec = sim.run(times)
        eq = mat.fluid_density / mat.density
        for t, lam in zip(rec.times, rec.lam, strict=True):
            exact = eq + (0.9 - eq) * math.exp(-rate * t)
            assert np.allclose(lam, exact, rtol=1e-3, atol=0), (transport, t, lam.mean(), exact)
        assert np.all(sim.q[:, H] == h0)  # the layer itself stays exactly at rest


def test_basal_drag_decays_a_uniform_sheet_at_the_exact_rate():
    """Frictionless horizontal plane, uniform sheet: u(t) = u0 exp(-3 v_f mu t / (rho h^2))."""
    mesh = build_mesh(structured_rectangle(20, 4, 2.0, 0.4, pattern="alternating"))
    mat = saturated(fluid_viscosity=0.5)
    sw = Switches(
        basal_friction=False,
        basal_drag=True,
        viscous_diffusion=False,
        internal_friction=False,
        pore_pressure_diffusion=False,
    )
    h0, u0 = 0.02, 0.3
    sim = Simulation(mesh, Model(mat, switches=sw), Numerics(), {"west": "open", "east": "open"})
    sim.set_state(np.full(mesh.n_cell, h0), velocity=np.tile([u0, 0.0], (mesh.n_cell, 1)))
    t_end = 0.5
    sim.run(np.array([t_end]))
    rate = 3 * mat.fluid_fraction * mat.fluid_viscosity / (mat.density * h0**2)
    exact = u0 * math.exp(-rate * t_end)
    inner = np.abs(mesh.cell_centroid[:, 0] - 1.0) < 0.3  # away from the inflow-free west end
    u = sim.prim[inner, 1]
    assert np.allclose(u, exact, rtol=1e-6), (u.min(), u.max(), exact)


def test_uniform_motion_keeps_the_pore_pressure():
    """pressure transport, D = 0: a uniform layer in uniform motion keeps p_b exactly."""
    mesh = build_mesh(structured_rectangle(20, 4, 2.0, 0.4, pattern="alternating"))
    sim = Simulation(
        mesh, Model(saturated(), switches=ONLY_TRANSPORT), Numerics(), {"west": "open", "east": "open"}
    )
    h0 = 0.03
    sim.set_state(np.full(mesh.n_cell, h0), velocity=np.tile([0.5, 0.0], (mesh.n_cell, 1)))
    pb0 = sim.q[:, HP] / sim.q[:, H]
    sim.run(np.array([0.4]))
    inner = np.abs(mesh.cell_centroid[:, 0] - 1.0) < 0.5
    pb = sim.q[inner, HP] / sim.q[inner, H]
    assert np.allclose(pb, pb0[inner], rtol=1e-12)


def test_thinning_front_keeps_lambda_below_one_and_pressure_coefficient_positive():
    """pressure transport, D = 0, lambda0 = 0.9: a dam break thins the front to nothing."""
    mesh = build_mesh(strip(4.0, 0.1, 200, n_across=2))
    sim = Simulation(
        mesh, Model(saturated(pore_pressure_ratio=0.9), switches=ONLY_TRANSPORT), Numerics(), {"east": "open"}
    )
    x = mesh.cell_centroid[:, 0]
    sim.set_state(np.where(x < 1.0, 0.05, 0.0))
    seen_max = 0.0
    for t in np.linspace(0.05, 0.6, 12):
        sim.run(np.array([t]))
        wet = sim.q[:, H] > 0
        assert np.isfinite(sim.q).all() and (sim.q[:, H] >= 0).all()
        lam = sim.prim[wet, P_LAM]
        seen_max = max(seen_max, lam.max())
        assert lam.max() <= 0.99 and lam.min() >= 0.0
        assert (sim.prim[wet, P_KG] > 0).all()
    assert seen_max > 0.9  # the front did liquefy (lambda grew), and the clip held it


def test_frozen_lambda_matches_mangeney_with_reduced_friction():
    """ratio transport, D = 0, lambda = 0.5, k = 1: Mangeney with tan d_eff = (1 - lambda) tan d."""
    theta, delta, lam, h0 = 35.0, 30.0, 0.5, 0.05
    slope = math.tan(math.radians(theta))
    mesh = build_mesh(strip(6.0, 0.06, 600, n_across=2, z=lambda x, y: -x * slope))
    mat = saturated(
        phi_bed_deg=delta, phi_int_deg=delta, pore_pressure_transport="ratio", pore_pressure_ratio=lam
    )
    sw = Switches(
        basal_drag=False, viscous_diffusion=False, internal_friction=False, pore_pressure_diffusion=False
    )
    sim = Simulation(mesh, Model(mat, switches=sw), Numerics(), {"east": "open"})
    # along-slope coordinate of the cell centroids (the strip is a plane tilted about y)
    s = mesh.cell_centroid[:, 0] / math.cos(math.radians(theta))
    dam = 3.0
    sim.set_state(np.where(s < dam, h0, 0.0))
    t = 0.25
    sim.run(np.array([t]))
    delta_eff = math.degrees(math.atan((1 - lam) * math.tan(math.radians(delta))))
    xs, inverse = np.unique(np.round(s, 9), return_inverse=True)
    hs = np.bincount(inverse, sim.q[:, H]) / np.bincount(inverse)
    he, _ = ex.mangeney(xs, t, h0, theta, delta_eff, x_dam=dam)
    window = (xs > dam - 1.5) & (xs < dam + 2.0)
    l1 = np.abs(hs - he)[window].sum() / he[window].sum()
    front_num = ex.front_position(xs, hs, 0.05 * h0)
    front_ex = ex.front_position(xs, he, 0.05 * h0)
    dx = xs[1] - xs[0]
    assert l1 < 0.05, l1
    assert abs(front_num - front_ex) < 4 * dx, (front_num, front_ex, dx)


@pytest.mark.parametrize("order", [1, 2])
def test_pulse_of_pore_pressure_is_advected_conservatively(order):
    """A lambda pulse in a closed box with flow: integral of h p_b constant to round-off (D = 0)."""
    mesh = build_mesh(structured_rectangle(30, 6, 3.0, 0.6, pattern="crossed"))
    sim = Simulation(mesh, Model(saturated(), switches=ONLY_TRANSPORT), Numerics(order=order), {})
    x = mesh.cell_centroid[:, 0]
    h = 0.02 + 0.01 * np.exp(-((x - 1.0) ** 2) / 0.05)
    lam = 0.3 + 0.6 * np.exp(-((x - 1.2) ** 2) / 0.02)
    sim.set_state(h, velocity=np.tile([0.4, 0.1], (mesh.n_cell, 1)), pore_pressure_ratio=lam)
    total0, volume0 = sim.pore_total(), sim.volume()
    sim.run(np.array([1.0]))
    assert abs(sim.pore_total() - total0) <= 1e-12 * total0
    assert abs(sim.volume() - volume0) <= 1e-12 * volume0


def test_internal_friction_sets_no_resting_cell_going(gmsh_flat_square_raw):
    """A saturated layer at hydrostatic pore pressure (lambda = rho_f/rho = 0.6: basal
    friction (1 - lambda) tan 28 deg = 0.21) on a flat bed, its surface sloping across at
    0.15 (held: at rest k may go down to k_act), its upper third sliding along x at 3 cm/s
    at the start: the sliding part stops within the first steps and no resting cell
    starts (but for a cell or two pushed by the edge fluxes). The cross-slope internal
    friction takes the sign of the shear from the velocity gradient; in a resting cell
    that comes from its moving neighbours alone, and the full term (a lateral stress
    gradient at k up to k_pass = 4.6) set resting cells going (8,332 starts in these 40
    steps; problem V crept on at 2-3 cm/s for 8 s). It acts on moving cells only."""
    mesh = build_mesh(gmsh_flat_square_raw)
    sim = Simulation(mesh, Model(saturated(pore_pressure_ratio=0.6)), Numerics(rest_speed=0.0), {})
    c = mesh.cell_centroid
    h = 0.01 + 0.15 * (1.0 - c[:, 1])
    sliding = c[:, 1] > 2.0 / 3.0
    t1 = mesh.cell_t1[:, 0]  # flat bed: the frame is the x-y axes up to orientation
    velocity = np.zeros((mesh.n_cell, 2))
    velocity[sliding] = 0.03 * np.column_stack([t1, mesh.cell_t2[:, 0]])[sliding]
    sim.set_state(h, velocity=velocity)
    started = 0
    moving = sliding
    for _ in range(40):
        before = moving
        sim.step(1.0)
        moving = np.hypot(sim.prim[:, P_U1], sim.prim[:, P_U2]) > 0.0
        started += int((moving & ~before).sum())
    assert not moving.any(), np.hypot(sim.prim[:, P_U1], sim.prim[:, P_U2]).max()
    # the edge fluxes next to the sliding part may push a few cells (measured: 3 of 1,476)
    assert started <= 0.003 * mesh.n_cell, started


def pulse_advection_error(order: int) -> float:
    """Relative L1 error of lambda after a pulse rides 0.4 m on a uniform 3 cm layer at
    0.5 m/s (3 m strip, 300 cells; measured where the rarefaction from the open west end
    has not arrived, x > 1.1 m)."""
    mesh = build_mesh(strip(3.0, 0.1, 300, n_across=2))
    sim = Simulation(
        mesh,
        Model(saturated(), switches=ONLY_TRANSPORT),
        Numerics(order=order),
        {"west": "open", "east": "open"},
    )
    x = mesh.cell_centroid[:, 0]

    def pulse(x):
        return 0.3 + 0.5 * np.exp(-(((x - 1.2) / 0.08) ** 2))

    sim.set_state(
        np.full(mesh.n_cell, 0.03),
        velocity=np.tile([0.5, 0.0], (mesh.n_cell, 1)),
        pore_pressure_ratio=pulse(x),
    )
    sim.run(np.array([0.8]))
    far = x > 1.1
    assert np.allclose(sim.q[far, H], 0.03, rtol=1e-12)  # still the uniform layer there
    exact = pulse(x[far] - 0.4)
    return float(np.abs(sim.prim[far, P_LAM] - exact).sum() / np.abs(exact - 0.3).sum())


def test_second_order_reconstructs_the_pore_pressure():
    """The pore variable is reconstructed at order 2 like the flow variables: a lambda pulse
    advected over 40 cells keeps its shape several times better than at order 1."""
    first, second = pulse_advection_error(1), pulse_advection_error(2)
    print("lambda pulse L1: order 1", first, "order 2", second)
    assert second < 0.4 * first, (first, second)
