"""Savage-Hutter parabolic cap on a uniform incline (DESIGN.md 5; Savage & Hutter 1989).

1-D, hydrostatic k = 1, Coulomb friction delta, slope theta, x along the slope. While
every point moves downslope the friction is the constant g cos(theta) tan(delta) per unit
mass, so in the frame sliding with acceleration m = g (sin(theta) - cos(theta) tan(delta))
the equations are the frictionless shallow-water equations with gravity g' = g cos(theta).
Their similarity solution is the parabolic cap h = h0(t) (1 - xi^2 / a(t)^2) with velocity
u' = xi a'/a; mass gives h0 a = const (= 3/4 of the volume per unit width) and the momentum
equation u'_t + u' u'_x + g' h_x = 0 gives, term by term in xi,

    a'' / a = 2 g' h0 / a^2   =>   a'' = 2 g cos(theta) (h0 a) / a^2,

the dimensional form of ``g'' = 2 eps k cos(theta) / g^2`` (k = 1). The spread a is
measured as sqrt(5 Var(x)) of the mass distribution (exact for a parabola: Var = a^2/5),
and its centre of mass moves at exactly the acceleration m (the pressure integrates to
zero over the mass and every point feels the same friction).

All points move from the start when the rear's back-pressure cannot hold it:
2 h0/a0 < tan(theta) - tan(delta) (0.23 here); h0/a0 = 0.04 leaves a wide margin.

Set-up: theta = 35 deg, delta = 25 deg, h0 = 0.02 m, a0 = 0.5 m, centre at s = 1 m, strip
of 400 quads (2 triangles each) over 6 m, outputs every 0.05 s from 0.1 s to 1 s.
Tolerances: acceleration within 1 % (issue; measured -0.4 % wave-propagation, +0.3 %
fractional-step at 400 cells), spread a(t) within 2 % of the ODE at every output (while a
grows by 55 %, so a frozen or wrongly spreading cap fails by far; measured < 1 %) and,
from 0.5 s on, the spread increment a(t) - a(0) within 10 % (measured 1-5 %; before
0.5 s the increment is below a cell and dominated by sub-cell effects).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import SCHEMES, G, centre_of_mass, chute_strip, simulation, uniform_slope
from scipy.integrate import solve_ivp

import unsgran.exact as ex
from unsgran.layout import P_U1, H

THETA, DELTA = 35.0, 25.0
H0, A0, S_CENTRE = 0.02, 0.5, 1.0
LENGTH, N_ALONG = 6.0, 400
TIMES = np.linspace(0.1, 1.0, 19)


@pytest.fixture(scope="module")
def incline():
    return chute_strip(LENGTH, N_ALONG, uniform_slope(THETA, LENGTH))


def cap(s: np.ndarray) -> np.ndarray:
    return np.maximum(H0 * (1.0 - ((s - S_CENTRE) / A0) ** 2), 0.0)


def spread(mesh, h, s) -> float:
    """Half-length of the parabolic cap with the same variance, sqrt(5 Var(s))."""
    mean = centre_of_mass(mesh, h, s)
    return math.sqrt(5.0 * centre_of_mass(mesh, h, (s - mean) ** 2))


@pytest.fixture(scope="module", params=SCHEMES)
def cap_run(request, incline):
    mesh, s = incline.mesh, incline.s
    sim = simulation(mesh, phi_bed_deg=DELTA, scheme=request.param)
    sim.set_state(cap(s))
    h_start = sim.q[:, H].copy()
    rows = []

    def record(sim):
        h, u = sim.q[:, H], sim.prim[:, P_U1]
        wet = h > sim.numerics.h_dry
        still = wet & (u <= 0.0)
        rows.append(
            (
                sim.time,
                centre_of_mass(mesh, h, s),
                spread(mesh, h, s),
                float((h * mesh.cell_area)[still].sum() / (h * mesh.cell_area).sum()),
            )
        )

    sim.run(TIMES, on_output=record)
    return request.param, mesh, s, h_start, np.array(rows)


def test_centre_of_mass_accelerates_at_g_sin_minus_cos_tan(cap_run):
    """Quadratic fit of the centre of mass over [0.1 s, 1 s]; all of the mass moves
    downslope there (at most 0.1 % of it in cells that are momentarily still)."""
    scheme, mesh, s, _, rows = cap_run
    times, cm, _, still = rows.T
    assert still.max() < 1e-3, f"{scheme}: fraction of the mass at rest {still.max():.2e}"
    acceleration = 2.0 * np.polyfit(times, cm, 2)[0]
    expected = ex.savage_hutter_cap_acceleration(THETA, DELTA)
    assert acceleration == pytest.approx(expected, rel=0.01), (
        f"{scheme}: {acceleration:.5f} vs {expected:.5f} m/s^2 ({acceleration / expected - 1:+.2%})"
    )


def test_cap_spreads_as_the_similarity_solution(cap_run):
    """a'' = 2 g cos(theta) (h0 a) / a^2 from a(0) = the initial state's spread, a'(0) = 0,
    with h0 a = 3/4 of the volume per unit (bed) width. a(t) within 2 % at every output;
    the increment a - a(0) within 10 % from 0.5 s on (earlier it is below one cell)."""
    scheme, mesh, s, h_start, rows = cap_run
    times, _, a_num, _ = rows.T
    a_start = spread(mesh, h_start, s)
    h0a = 0.75 * float(h_start @ mesh.cell_area) / (mesh.cell_area.sum() / LENGTH)
    g_n = G * math.cos(math.radians(THETA))
    ode = solve_ivp(
        lambda t, y: [y[1], 2.0 * g_n * h0a / y[0] ** 2],
        (0.0, TIMES[-1]),
        [a_start, 0.0],
        t_eval=times,
        rtol=1e-11,
        atol=1e-13,
    )
    a_exact = ode.y[0]
    assert a_exact[-1] / a_start > 1.5  # the test case really spreads
    rel = a_num / a_exact - 1.0
    growth = (a_num - a_start) / (a_exact - a_start) - 1.0
    summary = f"{scheme}: a error {np.round(rel, 4)}, increment error {np.round(growth, 3)}"
    assert np.abs(rel).max() < 0.02, summary
    assert np.abs(growth[times >= 0.5]).max() < 0.10, summary


@pytest.mark.parametrize("scheme", SCHEMES)
def test_every_part_of_the_cap_starts_moving_at_once(incline, scheme):
    """The driving force beats friction everywhere in the cap (tan 35 - 2 h0/a0 = 0.62 >
    tan 25 = 0.47), so every cell of the cap (h > 1 % of h0) moves downslope from the start.
    A static-friction hold that fires where the force exceeds the limit would show up here
    as cells left at rest. The wave-propagation scheme holds edge by edge and then applies
    the cell's full friction to what is left, so a cell can count its friction twice in
    the step it starts to move (docs/physics.md): after the first step part of the cap may
    still be at rest, but after the second every cell must move."""
    mesh, s = incline.mesh, incline.s
    sim = simulation(mesh, phi_bed_deg=DELTA, scheme=scheme)
    sim.set_state(cap(s))
    inside = sim.q[:, H] > 0.01 * H0
    for _ in range(1 if scheme == "fractional-step" else 2):
        sim.step(1.0)
    still = np.flatnonzero(inside & (sim.prim[:, P_U1] <= 0.0))
    assert still.size == 0, (
        f"{scheme}: {still.size} of {np.count_nonzero(inside)} cap cells still at rest after "
        f"{sim.steps} steps ({sim.time:.2g} s), at s = {np.round(s[still[:6]], 3).tolist()} ..."
    )
