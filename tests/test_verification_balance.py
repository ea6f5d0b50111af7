"""Well-balancing: states at rest stay at rest (DESIGN.md 2.3, 2.4 and 5, "Lake at rest ...
and a dry pile below the friction angle").

- Lake at rest (frictionless, water-like): over a bed bump below the surface (wet) and one
  that pierces it (emerged), and on an inclined plane against a downslope wall. The
  wave-propagation scheme folds the potential drop into the edge flux differences, so
  the lake produces no wave: only round-off of the potential differences drives it.
  Tolerances: |u| < 1e-10 m/s and h unchanged to 1e-12 relative after 2,000 steps
  (measured: ~1e-14 m/s and ~1e-16).
- Dry Coulomb pile whose surface is below the friction limit, on a slope below phi_bed
  and on flat ground: held exactly (velocity exactly 0, h bit-identical) — the static
  friction takes the value that balances the driving force (DESIGN.md 2.3). A control
  pile on a slope steeper than phi_bed must move, so the test can fail.
- The fractional-step reference adds gravity and the bump slope as an explicit cell
  source, which does not cancel the discrete pressure gradient of the flux: a lake over
  an emerged bump does move there (|u| > 1e-8 m/s) — the reason the paper folds the
  sources into the fluctuations.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import G, simulation, with_bed_offset

from unsgran.geometry import rectangle, structured_rectangle
from unsgran.layout import HU, HV, P_U1, P_U2, H
from unsgran.mesh import build_mesh

N_STEPS = 2000


def run_steps(sim, n_steps: int = N_STEPS) -> dict:
    """Take ``n_steps`` steps (dt_limit 1 s, so each is the CFL step, or 1 s where no edge
    carries a wave); track the largest speed and whether h changed at all.

    A step of length 0.0 (older solvers: "nothing can change any more") is counted as
    frozen; the state checks below hold either way.
    """
    h0 = sim.q[:, H].copy()
    speed = 0.0
    frozen = 0
    for _ in range(n_steps):
        if sim.step(1.0) == 0.0:
            frozen += 1
        speed = max(speed, float(np.hypot(sim.prim[:, P_U1], sim.prim[:, P_U2]).max()))
    return {
        "speed": speed,
        "dh": float(np.abs(sim.q[:, H] - h0).max() / h0.max()),
        "identical": bool(np.array_equal(sim.q[:, H], h0)),
        "frozen": frozen,
        "time": sim.time,
    }


# -- lake at rest ---------------------------------------------------------------------


def bump(raw, height: float) -> np.ndarray:
    x, y = raw.nodes[:, 0], raw.nodes[:, 1]
    return height * np.exp(-((x - 0.5) ** 2 + (y - 0.45) ** 2) / 0.15**2)


@pytest.mark.parametrize("bump_height", [pytest.param(0.05, id="wet"), pytest.param(0.15, id="emerged")])
def test_lake_at_rest_over_a_bump(gmsh_flat_square_raw, bump_height):
    """Unit square (gmsh), surface eta = 0.1 m, Gaussian bump 0.05 m (wet) or 0.15 m
    (emerged: ~40 cells dry around its top, the shoreline held by the emerged-bed wall)."""
    raw = gmsh_flat_square_raw
    mesh = build_mesh(with_bed_offset(raw, bump(raw, bump_height)))
    eta = 0.1
    h0 = np.maximum(eta - mesh.cell_bed_offset, 0.0)
    assert (np.count_nonzero(h0 == 0.0) > 10) == (bump_height > eta)
    sim = simulation(mesh)
    sim.set_state(h0)
    r = run_steps(sim)
    assert r["speed"] < 1e-10, r
    assert r["dh"] <= 1e-12, r
    assert sim.steps == N_STEPS


@pytest.mark.parametrize(("slope_deg", "order"), [(20.0, 1), (20.0, 2), (40.0, 2)])
def test_lake_at_rest_on_an_inclined_plane_against_a_wall(slope_deg, order):
    """A 20- or 40-degree plane (gmsh), water ponded against the downslope (east) wall: free
    surface horizontal, h = (eta - z_c) / cos(theta) where wet, so g_n h + g z = g eta in
    every wet cell; the upslope shoreline is dry bed above the surface. At order 2 the
    midpoint thickness of the shoreline cells leaves the range of their neighbours' (the
    bed's potential does): the check that makes the reconstruction fall back to h must
    let the lake through."""
    theta = math.radians(slope_deg)
    mesh = build_mesh(rectangle(1.0, 0.5, 0.04, slope_deg=slope_deg))
    z = mesh.cell_centroid[:, 2]
    eta = z.min() + 0.45 * np.ptp(z)  # ponded over the lower 45 % of the plane
    h0 = np.maximum((eta - z) / math.cos(theta), 0.0)
    assert 0.2 < np.count_nonzero(h0 > 0) / mesh.n_cell < 0.8
    # The discrete balance: head g_n h + g z is the same in every wet cell.
    head = (G * mesh.cell_normal[:, 2] * h0 + G * z)[h0 > 0]
    assert np.ptp(head) <= 1e-13 * G * abs(eta)
    sim = simulation(mesh, order=order)
    sim.set_state(h0)
    r = run_steps(sim)
    assert r["speed"] < 1e-10, r
    assert r["dh"] <= 1e-12, r


def count_rest_passes(sim) -> list[int]:
    """Replace the simulation's rest-and-release step by a counting wrapper."""
    calls: list[int] = []
    release = sim.stepper.release

    def counted(prim):
        calls.append(1)
        release(prim)

    sim.stepper.release = counted
    return calls


@pytest.mark.parametrize("order", [1, 2])
def test_a_lake_at_rest_costs_no_rest_passes_and_a_held_pile_does(order):
    """A frictionless lake has no static friction to weigh, so the cell-level rest and
    release passes are skipped (the balance of its edges alone keeps it at rest); a dry
    pile on a slope is held by friction, so they run, once per edge pass."""
    theta = math.radians(20.0)
    mesh = build_mesh(rectangle(1.0, 0.5, 0.04, slope_deg=20.0))
    z = mesh.cell_centroid[:, 2]
    sim = simulation(mesh, order=order)
    sim.set_state(np.maximum((z.min() + 0.15 - z) / math.cos(theta), 0.0))
    calls = count_rest_passes(sim)
    r = run_steps(sim, 50)
    assert calls == [], len(calls)
    assert r["speed"] < 1e-10 and r["dh"] <= 1e-12, r

    pile = simulation(pile_mesh("gmsh", 15.0), phi_bed_deg=PHI_BED, order=order)
    pile.set_state(frustum_pile(pile.mesh, 0.04, 0.15, 0.1))
    calls = count_rest_passes(pile)
    run_steps(pile, 20)
    assert len(calls) == 20 * order, len(calls)  # once per edge pass: one per Heun stage


def test_dry_pile_below_the_friction_angle_stays_at_rest_at_second_order():
    """The 15-degree frustum of the order-1 test above, at order 2: velocities exactly 0
    and h bit-identical. Its thin margin cells reconstruct inadmissibly at their fronts;
    weighed with their reconstructed interface pressure against none at the fronts, one
    (0.13 mm next to 2.3 mm) was released and the margin spread at ~1 m/s."""
    sim = simulation(pile_mesh("gmsh", 15.0), phi_bed_deg=PHI_BED, order=2)
    sim.set_state(frustum_pile(sim.mesh, 0.04, 0.15, 0.1))
    r = run_steps(sim, 20)
    assert r["speed"] == 0.0 and r["identical"], r


def test_fractional_step_does_not_keep_the_lake_at_rest(gmsh_flat_square_raw):
    """The reference scheme's explicit source h g_n grad(b) is not the discrete counterpart
    of its flux's pressure difference, so the lake over an emerged bump starts to move
    (measured 0.13 m/s after one step; a wet bump gives 3 mm/s). This documents why the
    paper (and the wave-propagation scheme) fold the sources into the flux differences."""
    raw = gmsh_flat_square_raw
    mesh = build_mesh(with_bed_offset(raw, bump(raw, 0.15)))
    sim = simulation(mesh, scheme="fractional-step")
    sim.set_state(np.maximum(0.1 - mesh.cell_bed_offset, 0.0))
    r = run_steps(sim, 50)
    assert r["speed"] > 1e-8, r


# -- dry Coulomb pile -------------------------------------------------------------------

PHI_BED = 30.0


def pile_mesh(kind: str, slope_deg: float):
    """1.2 m x 1 m, gmsh (unstructured) or structured ('crossed' quads), on the plane
    z = -x tan(slope)."""
    if kind == "gmsh":
        return build_mesh(rectangle(1.2, 1.0, 0.04, slope_deg=slope_deg))
    tan = math.tan(math.radians(slope_deg))
    return build_mesh(structured_rectangle(24, 20, 1.2, 1.0, pattern="crossed", z=lambda x, y: -tan * x))


def frustum_pile(mesh, height: float, top_radius: float, side_slope: float) -> np.ndarray:
    """A flat-topped cone (frustum): h = height on r < top_radius, then falling with the
    given surface slope relative to the bed [m/m] to 0. Centred at (0.6, 0.5) in plan."""
    c = mesh.cell_centroid
    r = np.hypot(c[:, 0] - 0.6, c[:, 1] - 0.5)
    return np.clip(height - side_slope * (r - top_radius), 0.0, height)


@pytest.mark.parametrize("kind", ["gmsh", "structured"])
@pytest.mark.parametrize(
    "slope_deg, side_slope",
    [pytest.param(0.0, 0.3, id="flat"), pytest.param(15.0, 0.1, id="slope15")],
)
def test_dry_pile_below_the_friction_angle_stays_exactly_at_rest(kind, slope_deg, side_slope):
    """Coulomb phi_bed = 30 deg. Flat ground: frustum with side slope 0.3 < tan 30 = 0.58.
    15-degree slope: side slope 0.1, so the steepest driving gradient, tan 15 + 0.1 = 0.37,
    stays below tan 30 (the upslope flank pushes against gravity: 0.1 < 0.58 - 0.27).
    Velocities exactly 0 and h bit-identical over 2,000 steps (or frozen)."""
    mesh = pile_mesh(kind, slope_deg)
    h0 = frustum_pile(mesh, 0.04, 0.15, side_slope)
    sim = simulation(mesh, phi_bed_deg=PHI_BED)
    sim.set_state(h0)
    r = run_steps(sim)
    assert r["speed"] == 0.0, r
    assert r["identical"], r
    assert np.all(sim.prim[:, [P_U1, P_U2]] == 0.0)


@pytest.mark.parametrize("kind", ["gmsh", "structured"])
def test_control_pile_on_a_slope_steeper_than_phi_bed_moves(kind):
    """The same pile on a 35-degree slope (> phi_bed = 30) must slide: without this the
    rest tests above could pass with a scheme that never moves anything."""
    mesh = pile_mesh(kind, 35.0)
    sim = simulation(mesh, phi_bed_deg=PHI_BED)
    sim.set_state(frustum_pile(mesh, 0.04, 0.15, 0.1))
    r = run_steps(sim, 100)
    assert r["speed"] > 0.05, r
    assert not r["identical"]


@pytest.mark.parametrize("order", [1, 2])
@pytest.mark.parametrize("kind", ["gmsh", "structured"])
def test_a_layer_on_a_slope_just_steeper_than_phi_bed_starts_to_slide(kind, order):
    """A uniform 1 cm layer released at rest on a 33-degree slope (tan 33 = 0.65 > tan 30 =
    0.58) must slide everywhere and, away from the walls, accelerate at g (sin - tan(phi)
    cos). Each edge's strip alone sees only the part of the downslope force along its
    centroid line (cos 45 of it on a diagonal), which tan(phi) can hold: the rest test must
    weigh each cell's force as a vector, or the layer never starts.

    Order 2 feels each cell's own gravity (half-cell sources): every inner cell must be at
    the exact speed (1 %; measured 1.000). Before the cell-level test (``rest_pass``) the
    median speed was 0 at both orders on the gmsh mesh. Order 1 folds the centroid-to-
    centroid potential drop, whose share per triangle differs from the triangle's own
    gravity (only the sum over the cells is exact), so the speeds scatter from cell to
    cell and friction clips the cells pushed least: the mean runs ahead (measured +3 %
    gmsh, +8 % structured at 0.3 s).
    """
    theta = math.radians(33.0)
    mesh = pile_mesh(kind, 33.0)
    sim = simulation(mesh, phi_bed_deg=PHI_BED, order=order)
    sim.set_state(np.full(mesh.n_cell, 0.01))
    t = 0.3
    sim.run(np.array([t]))
    c = mesh.cell_centroid[:, :2] / np.array([math.cos(theta), 1.0])  # plan -> along the slope
    inner = (c[:, 0] > 0.25) & (c[:, 0] < 0.95) & (c[:, 1] > 0.2) & (c[:, 1] < 0.8)
    exact = G * (math.sin(theta) - math.tan(math.radians(PHI_BED)) * math.cos(theta)) * t  # 0.178 m/s
    speed = np.hypot(sim.q[:, HU], sim.q[:, HV]) / sim.q[:, H]
    assert speed[inner].min() > 0.0, "part of the layer never started"
    if order == 2:
        np.testing.assert_allclose(speed[inner], exact, rtol=0.01)
    else:
        w = sim.q[inner, H] * mesh.cell_area[inner]
        np.testing.assert_allclose(speed[inner] @ w / w.sum(), exact, rtol=0.15)
