"""A mass that slides down a slope steeper than phi_bed onto a flat comes to rest, where
the energy line says, and stays at rest (DESIGN.md 2.3 and 5, "Sliding block"; staying at
rest is the wave-propagation scheme's property — the fractional-step reference creeps).

Chute: 35-degree slope, Theta falling linearly to 0 between s = 2 m and s = 3 m, flat
beyond (``map_to_chute``), 7 m of arclength in 350 quads (dx = 0.02 m, 2 triangles per
quad). Coulomb phi_bed = 25 deg, k = 1. Released at rest: a parabolic cap h0 = 0.02 m,
half-length 0.4 m, centred at s = 1 m (on the uniform slope).

Reference. Heim's energy line tan(alpha) = tan(phi_bed) (``exact.energy_line_stop``)
from the initial centre of mass neglects the centripetal part of the normal stress. The
solver includes it (DESIGN.md 2.1: a concave bed raises sigma_n), and through the
transition it costs about tan(phi) u^2 dTheta of energy per unit mass, i.e. a runout
shorter by u^2 dTheta / g — independent of the transition's radius, 0.16 m here (8 cells).
So the test compares the centre of mass with a point mass on the same bed with the same
friction law, centripetal term included (integrated below), and checks against the
plain energy line that the mass stops short of it by that amount (the sign check of the
curvature: a wrong sign overshoots the energy line).

Tolerance: 3 cells (0.06 m) from the point-mass stop (measured -2.2 cells for both
schemes). The remaining offset is a finite-thickness effect — spreading and the bore
that forms when the front stops first — not discretisation: it does not shrink with
refinement (-0.044 to -0.048 m at 175, 350 and 700 cells; -0.20 to -0.21 m from the plain
energy line; see the slow test).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import SCHEMES, G, centre_of_mass, chute_strip, simulation
from scipy.integrate import solve_ivp

import unsgran.exact as ex
from unsgran.geometry import ChuteProfile
from unsgran.layout import P_U1, P_U2, H

PROFILE = ChuteProfile(theta0_deg=35.0, transition_start=2.0, transition_end=3.0)
PHI_BED = 25.0
LENGTH, N_ALONG = 7.0, 350
DX = LENGTH / N_ALONG
H0, A0, S_CENTRE = 0.02, 0.4, 1.0
T_END = 30.0


def point_mass_stop(profile: ChuteProfile, s0: float, phi_bed_deg: float) -> float:
    """Horizontal stop position of a point mass released at rest at arclength s0:
    dv/dt = g sin(Theta) - tan(phi) (g cos(Theta) + v^2 kappa), kappa = -dTheta/ds >= 0."""
    mu = math.tan(math.radians(phi_bed_deg))
    a, b = profile.transition_start, profile.transition_end
    kappa = profile.theta0 / (b - a)

    def rhs(_, y):
        s, v = y
        theta = float(profile.theta(s))
        k = kappa if a < s < b else 0.0
        return [v, G * math.sin(theta) - mu * (G * math.cos(theta) + v * v * k)]

    def stopped(t, y):
        return y[1] if t > 1e-3 else 1.0

    stopped.terminal, stopped.direction = True, -1
    sol = solve_ivp(rhs, (0.0, 100.0), [s0, 0.0], events=stopped, rtol=1e-10, atol=1e-12, max_step=0.01)
    assert sol.status == 1, "the point mass did not stop"
    return float(profile.xz(sol.y[0, -1])[0])


@pytest.fixture(scope="module")
def chute():
    return chute_strip(LENGTH, N_ALONG, PROFILE)


@pytest.fixture(scope="module", params=SCHEMES)
def slide(request, chute):
    mesh, s = chute.mesh, chute.s
    sim = simulation(mesh, phi_bed_deg=PHI_BED, scheme=request.param)
    sim.set_state(np.maximum(H0 * (1.0 - ((s - S_CENTRE) / A0) ** 2), 0.0))
    h_start = sim.q[:, H].copy()
    rec = sim.run(np.arange(0.1, T_END + 1e-9, 0.1), stop_at_rest=True)
    return request.param, sim, rec, h_start


def test_the_mass_comes_to_rest(slide):
    """stop_at_rest ends the run well before T_END, with every velocity exactly 0."""
    scheme, sim, rec, _ = slide
    assert rec.times[-1] < 10.0, f"{scheme}: not at rest by {rec.times[-1]} s"
    assert np.all(rec.velocity[-1] == 0.0)
    assert abs(rec.volume[-1] - rec.volume[0]) <= 1e-12 * rec.volume[0]
    assert rec.times[-1] > 1.0  # it did slide for a while first


def test_centre_of_mass_stops_where_friction_says(slide, chute):
    scheme, sim, rec, h_start = slide
    mesh, s = chute.mesh, chute.s
    x = mesh.cell_centroid[:, 0]
    x0 = centre_of_mass(mesh, h_start, x)
    x_stop = centre_of_mass(mesh, rec.h[-1], x)

    s_path = np.linspace(0.0, LENGTH, 70_001)
    x_path, z_path = PROFILE.xz(s_path)
    x_energy = ex.energy_line_stop(x_path, z_path, x0, PHI_BED)
    x_point = point_mass_stop(PROFILE, centre_of_mass(mesh, h_start, s), PHI_BED)
    centripetal = x_energy - x_point
    summary = (
        f"{scheme}: centre of mass from x = {x0:.4f} m to {x_stop:.4f} m; point mass with "
        f"centripetal friction {x_point:.4f} m (offset {x_stop - x_point:+.4f} m = "
        f"{(x_stop - x_point) / DX:+.2f} cells); plain energy line {x_energy:.4f} m "
        f"(offset {x_stop - x_energy:+.4f} m = {(x_stop - x_energy) / DX:+.2f} cells)"
    )
    assert centripetal > 5 * DX  # the set-up really tests the curvature term
    assert abs(x_stop - x_point) <= 3 * DX, summary
    assert x_stop < x_energy - 0.5 * centripetal, summary


def test_the_deposit_stays_at_rest(slide):
    """After the stop, 2,000 more steps.

    wave-propagation: velocities exactly 0 and h bit-identical (DESIGN.md 2.3: the static
    friction at the edges balances the driving force, so a deposit produces no waves).

    fractional-step: the reference has no such balance — its homogeneous HLL flux moves
    mass between cells at rest wherever h differs (the s1 s3 (h_R - h_L) / (s3 - s1)
    diffusion term) and gravity is added afterwards, so a deposit that is momentarily at
    rest creeps on (measured 0.1 m/s and 3.7 cm of thickness change). Asserted as such, the
    counterpart of the lake-at-rest test in test_verification_balance.py.
    """
    scheme, sim, rec, _ = slide
    h_rest = sim.q[:, H].copy()
    speed = 0.0
    for _ in range(2000):
        sim.step(1.0)
        speed = max(speed, float(np.hypot(sim.prim[:, P_U1], sim.prim[:, P_U2]).max()))
    moved = float(np.abs(sim.q[:, H] - h_rest).max())
    summary = f"{scheme}: after the stop, max speed {speed:.3g} m/s, max |dh| {moved:.3g} m"
    if scheme == "fractional-step":
        assert speed > 1e-6 and moved > 1e-6, summary
    else:
        assert speed == 0.0 and moved == 0.0, summary


@pytest.mark.slow
@pytest.mark.parametrize("scheme", SCHEMES)
def test_stop_offset_is_physical_not_numerical(scheme):
    """The offset from the point-mass stop is the same at 175, 350 and 700 cells (within
    1 cm; measured -0.044 ... -0.049 m): a finite-thickness effect of the continuum, not a
    discretisation error that a finer mesh would remove. ~10 s."""
    offsets = []
    for n in (175, 350, 700):
        chute = chute_strip(LENGTH, n, PROFILE)
        mesh, s = chute.mesh, chute.s
        x = mesh.cell_centroid[:, 0]
        sim = simulation(mesh, phi_bed_deg=PHI_BED, scheme=scheme)
        sim.set_state(np.maximum(H0 * (1.0 - ((s - S_CENTRE) / A0) ** 2), 0.0))
        s0 = centre_of_mass(mesh, sim.q[:, H], s)
        rec = sim.run(np.arange(0.1, T_END + 1e-9, 0.1), stop_at_rest=True)
        print(n, "at rest at", rec.times[-1], "s")
        assert rec.times[-1] < T_END
        offsets.append(centre_of_mass(mesh, rec.h[-1], x) - point_mass_stop(PROFILE, s0, PHI_BED))
    print("offsets", offsets)
    assert np.ptp(offsets) < 0.01, offsets
    assert np.abs(offsets).max() < 3 * DX, offsets
