"""Mangeney et al. (2000): dam break on an incline with Coulomb friction (DESIGN.md 5).

theta = 35 deg, delta = phi_bed = 25 deg, hydrostatic k = 1, reservoir h0 = 0.1 m from
the back wall (s = 0) to the dam at s = 2.5 m, on a 6 m strip (2 triangles per quad,
240 quads) bent onto the uniform slope. Compared at t = 0.5 s and 1 s.

The exact solution assumes an infinite reservoir. The real one starts at a back wall,
from which the material slides away: that disturbance runs down from s = 0 at
u + c0 = m t + c0, so the exact solution holds for s > m t^2/2 + c0 t (plus a cell);
the reservoir is long enough (2.5 m > 2 c0 t_end = 1.8 m) that this region still
contains the whole rarefaction behind the dam. The L1 error is taken over that region.

Tolerances (from the issue): relative L1 of h < 5 % (measured 1-1.5 %), front (5 % of
h0) within 4 cells (measured < 1.3 cells); the mean velocity of the wet fan is checked
too (within 5 %), since a wrong friction or gravity would move the mass bodily.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import (
    SCHEMES,
    G,
    binned_profile,
    chute_strip,
    exact_bin_means,
    relative_l1,
    simulation,
    uniform_slope,
)

import unsgran.exact as ex

THETA, DELTA = 35.0, 25.0
H0, S_DAM, LENGTH, N_ALONG = 0.1, 2.5, 6.0, 240
TIMES = np.array([0.5, 1.0])


@pytest.fixture(scope="module")
def incline():
    return chute_strip(LENGTH, N_ALONG, uniform_slope(THETA, LENGTH))


@pytest.mark.parametrize("scheme", SCHEMES)
def test_mangeney_dam_break(incline, scheme):
    mesh, s = incline.mesh, incline.s
    sim = simulation(mesh, phi_bed_deg=DELTA, scheme=scheme)
    sim.set_state(np.where(s < S_DAM, H0, 0.0))
    rec = sim.run(TIMES)
    c0 = math.sqrt(G * math.cos(math.radians(THETA)) * H0)
    m = ex.savage_hutter_cap_acceleration(THETA, DELTA)
    dx = LENGTH / N_ALONG
    threshold = ex.FRONT_THRESHOLD_FRACTION * H0
    x_fine = np.linspace(0.0, LENGTH, 120_001)
    report = []
    for t, h, vel in zip(rec.times, rec.h, rec.velocity, strict=True):
        centres, h_col = binned_profile(s, h, mesh.cell_area, N_ALONG, LENGTH)
        exact = exact_bin_means(lambda x, t=t: ex.mangeney(x, t, H0, THETA, DELTA, S_DAM)[0], N_ALONG, LENGTH)
        valid = centres > 0.5 * m * t**2 + c0 * t + dx
        assert centres[valid][0] < S_DAM + 0.5 * m * t**2 - c0 * t  # the rear of the fan
        l1 = relative_l1(h_col[valid], exact[valid])

        h_exact = ex.mangeney(x_fine, t, H0, THETA, DELTA, S_DAM)[0]
        front = ex.front_position(centres, h_col, threshold)
        front_exact = ex.front_position(x_fine, h_exact, threshold)

        # Mean downslope velocity of the material in the valid region, momentum / mass.
        u = np.linalg.norm(vel, axis=1) * np.sign(vel[:, 0])
        in_valid = s > 0.5 * m * t**2 + c0 * t + dx
        w = h * mesh.cell_area * in_valid
        u_mean = float(w @ u / w.sum())
        hx, ux = ex.mangeney(x_fine, t, H0, THETA, DELTA, S_DAM)
        keep = x_fine > 0.5 * m * t**2 + c0 * t + dx
        u_exact = float((hx * ux)[keep].sum() / hx[keep].sum())
        report.append((t, l1, (front - front_exact) / dx, u_mean / u_exact - 1.0))

    summary = "t, L1, front offset [cells], mean-velocity error: " + repr(np.round(report, 4))
    for _, l1, front_cells, u_error in report:
        assert l1 < 0.05, summary
        assert abs(front_cells) <= 4.0, summary
        assert abs(u_error) < 0.05, summary
