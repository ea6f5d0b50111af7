"""Basal rheologies behind the basal_stress seam: Voellmy and mu(I) (docs/rheology.md).

Steady uniform flow. A strip of uniform thickness h0 on a uniform slope, released at
rest, wall upstream and open downstream. Away from the ends the layer stays uniform
(quad by quad, see :func:`steady_layer`) and integrates du/dt = g sin(theta) -
tau(h0, u) / h0, so it must settle on the law's steady speed; the waves from the
upstream wall (the rear rarefaction, about c0 ahead of the moving material) and from the
open end have not reached the quads that are checked, which are those whose thickness is
still h0 to 1e-9.

- Voellmy: u = sqrt(xi h (sin(theta) - mu cos(theta))).
- mu(I) (Jop et al. 2006 depth-averaged, I = 5 u d / (2 h sqrt(g cos(theta) h))):
  tan(theta) = mu(I), i.e. I = I_0 (tan(theta) - mu_s) / (mu_2 - tan(theta)) and
  u = 2 I h sqrt(g cos(theta) h) / (5 d).

Stopping: on a slope below the static friction a moving layer in a closed strip stops
within the run and then stays exactly at rest (velocity 0, thickness unchanged).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import SCHEMES, G, chute_strip, uniform_slope

from unsgran.case import Case
from unsgran.errors import CaseError
from unsgran.layout import HU, HV, P_U1, P_U2, H
from unsgran.physics import rheology
from unsgran.physics.model import Model, SavageHutter
from unsgran.physics.rheology import MuI, Voellmy
from unsgran.solver import Numerics, Simulation

VOELLMY = Voellmy(mu=0.2, xi=100.0)
# Glass beads of Jop, Forterre & Pouliquen (2005): tan 20.9 deg, tan 32.76 deg, I_0 = 0.279.
MU_I = MuI(
    mu_s=math.tan(math.radians(20.9)), mu_2=math.tan(math.radians(32.76)), i_0=0.279, grain_diameter=0.5e-3
)


def simulation(mesh, rheology, boundaries, scheme: str = "wave-propagation", order: int = 1) -> Simulation:
    material = SavageHutter(phi_bed_deg=30.0, phi_int_deg=30.0, rheology=rheology)
    return Simulation(mesh, Model(material, gravity=G), Numerics(scheme=scheme, order=order), boundaries)


def quad_means(sim: Simulation, order: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(thickness, speed) of each quad of the strip: volume-weighted means of its two
    triangles (|momentum| summed over |thickness|)."""
    area = sim.mesh.cell_area[order].reshape(-1, 2)
    h = sim.q[order, H].reshape(-1, 2)
    m = np.hypot(sim.q[order, HU], sim.q[order, HV]).reshape(-1, 2)
    return (h * area).sum(1) / area.sum(1), (m * area).sum(1) / (h * area).sum(1)


def steady_layer(rheology, theta_deg, h0, length, n_along, t_end, scheme, order=1):
    """Run a uniform layer released at rest; returns (speeds of the quads still at h0 at
    t_end, their speeds 0.5 s earlier, the fraction of quads still at h0), after checking
    that the two triangles of each of those quads have the same thickness within 0.5 %
    (every scheme keeps a uniform layer uniform cell by cell: the edges give each
    triangle its own weight along the bed).
    """
    strip = chute_strip(length, n_along, uniform_slope(theta_deg, length))
    sim = simulation(strip.mesh, rheology, {"east": "open"}, scheme, order)
    sim.set_state(np.full(strip.mesh.n_cell, h0))
    order = np.argsort(strip.s)  # consecutive pairs are the quads
    sim.run(np.array([t_end - 0.5]))
    _, before = quad_means(sim, order)
    sim.run(np.array([t_end]))
    h, speed = quad_means(sim, order)
    untouched = np.abs(h - h0) <= 1e-9 * h0
    cells = sim.q[order, H].reshape(-1, 2)[untouched]
    spread = float(np.abs(cells / h0 - 1.0).max())
    assert spread < 5e-3, f"thickness spread between the triangles of a quad {spread:.2e}"
    return speed[untouched], before[untouched], untouched.mean()


@pytest.mark.parametrize("scheme", SCHEMES)
def test_voellmy_reaches_the_steady_uniform_speed(scheme):
    theta, h0 = 30.0, 0.1
    t = math.radians(theta)
    exact = math.sqrt(VOELLMY.xi * h0 * (math.sin(t) - VOELLMY.mu * math.cos(t)))  # 1.81 m/s
    # relaxation time u / (g (sin - mu cos)) = 0.56 s; 3 s is 5 of them
    speed, before, share = steady_layer(VOELLMY, theta, h0, 14.0, 140, 3.0, scheme)
    assert share > 0.1, "too few cells left untouched by the waves from the ends"
    error = np.abs(speed / exact - 1.0).max()
    assert error < 5e-3, f"Voellmy steady speed off by {error:.2e} (exact {exact:.4f} m/s)"
    assert np.abs(speed - before).max() < 2e-3 * exact, "not yet steady"


MU_I_SCHEMES = [("fractional-step", 1), ("wave-propagation", 1), ("wave-propagation", 2)]


@pytest.mark.parametrize("scheme, order", MU_I_SCHEMES)
def test_mu_i_reaches_the_steady_uniform_speed(scheme, order):
    theta, h0 = 26.0, 0.01
    exact = MU_I.steady_speed(h0, math.radians(theta), G)  # 0.45 m/s; relaxation time ~0.8 s
    speed, before, share = steady_layer(MU_I, theta, h0, 8.0, 160, 5.0, scheme, order)
    assert share > 0.1, "too few cells left untouched by the waves from the ends"
    error = np.abs(speed / exact - 1.0).max()
    assert error < 5e-3, f"mu(I) steady speed off by {error:.2e} (exact {exact:.4f} m/s)"
    assert np.abs(speed - before).max() < 2e-3 * exact, "not yet steady"


@pytest.mark.parametrize("rheology", [MU_I, VOELLMY], ids=["mu-i", "voellmy"])
def test_below_the_static_friction_a_moving_layer_stops_and_stays_at_rest(rheology):
    mu = rheology.static_friction()
    theta = math.degrees(math.atan(0.85 * mu))  # tan(theta) below mu_s / mu
    strip = chute_strip(2.0, 40, uniform_slope(theta, 2.0))
    sim = simulation(strip.mesh, rheology, {})
    n = strip.mesh.n_cell
    h0 = np.where((strip.s > 0.5) & (strip.s < 1.5), 0.01, 0.0)
    sim.set_state(h0, velocity=np.column_stack([np.where(h0 > 0, 0.3, 0.0), np.zeros(n)]))
    # The layer spreads until its thickness gradients are within the friction margin
    # (Voellmy: tan(theta) = 0.17 against mu = 0.2, k = 1.67): stopped by 6-8 s (measured).
    sim.run(np.array([10.0]))
    assert np.hypot(sim.prim[:, P_U1], sim.prim[:, P_U2]).max() == 0.0, "did not stop"
    h_stopped, steps = sim.q[:, H].copy(), sim.steps
    sim.run(np.array([14.0]))
    assert np.hypot(sim.prim[:, P_U1], sim.prim[:, P_U2]).max() == 0.0
    np.testing.assert_array_equal(sim.q[:, H], h_stopped)
    assert sim.steps > steps  # it did step (a deposit at rest takes whole output intervals)
    assert abs(sim.volume() - h0 @ strip.mesh.cell_area) <= 1e-12 * (h0 @ strip.mesh.cell_area)


def test_the_static_capacity_is_the_yield_stress():
    """At speed 0 each law's tau is mu_s sigma / mu sigma (the static hold uses it)."""
    from unsgran.physics.rheology import mu_i, voellmy

    sigma = 0.3
    assert voellmy(0.1, 0.0, sigma, VOELLMY.params(G)) == VOELLMY.mu * sigma
    assert mu_i(0.1, 0.0, sigma, MU_I.params(G)) == MU_I.mu_s * sigma
    fast = mu_i(0.1, 1e9, sigma, MU_I.params(G))
    assert MU_I.mu_s * sigma < fast <= MU_I.mu_2 * sigma
    assert mu_i(0.1, 1.0, 0.0, MU_I.params(G)) == 0.0  # take-off: no friction


BASE = {
    "mesh": {"file": "m.msh"},
    "release": {"expression": "0.01"},
    "time": {"end": 1.0, "output_interval": 1.0},
}


def case(**material) -> Case:
    return Case.from_dict({**BASE, "material": material}, source="c.toml")


def test_unknown_rheology_lists_the_choices():
    with pytest.raises(CaseError, match=r"c.toml.*rheology = 'bingham'.*coulomb.*voellmy.*mu-i"):
        case(phi_bed=20.0, rheology="bingham")


def test_missing_rheology_parameters_are_named():
    with pytest.raises(CaseError, match=r"c.toml.*'voellmy'.*\['voellmy_xi'\]"):
        case(rheology="voellmy", voellmy_mu=0.2)
    with pytest.raises(CaseError, match=r"c.toml.*'mu-i'.*\['i_0', 'grain_diameter'\]"):
        case(rheology="mu-i", mu_s=0.4, mu_2=0.6)
    with pytest.raises(CaseError, match=r"c.toml.*\['voellmy_mu'\] do not apply to rheology = 'coulomb'"):
        case(phi_bed=20.0, voellmy_mu=0.2)
    with pytest.raises(CaseError, match=r"c.toml.*mu_2 = 0.3.*> mu_s"):
        case(rheology="mu-i", mu_s=0.4, mu_2=0.3, i_0=0.3, grain_diameter=1e-3)


def test_rheology_keys_resolve_to_the_model():
    from unsgran.runner import model_of

    c = case(rheology="voellmy", voellmy_mu=0.2, voellmy_xi=1500.0)
    assert c["material"]["phi_bed"] == pytest.approx(math.degrees(math.atan(0.2)))
    model = model_of(c)
    assert model.rheology_kind == rheology.VOELLMY
    np.testing.assert_array_equal(model.rheology_params, [0.2, 9.81 / 1500.0])
    default = model_of(case(phi_bed=20.0))
    assert default.rheology_kind == rheology.COULOMB
    np.testing.assert_array_equal(default.rheology_params, [math.tan(math.radians(20.0))])
