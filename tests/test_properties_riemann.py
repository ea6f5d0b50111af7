"""Property-based tests of the edge Riemann solvers (hypothesis), for random valid states.

A state is (h, u_n, u_t, p, kg): thickness [m], normal and tangential velocity [m/s],
specific pore variable and pressure coefficient [m/s^2]; dry sides (h = 0) carry no
velocity, as in the scheme (cells below h_dry have none). Checked for HLLC and HLL:

- consistency: equal states give no waves (mass and normal momentum exactly, the
  HLL-averaged tangential and pore fluxes to round-off) and s_max = |u| + c;
- conservation (the f-wave property, paper eq. 18): A- + A+ = f_R - f_L (the solvers are
  homogeneous: the scheme balances the source against the edge states it gives them,
  tests/test_properties_scheme.py checks that edge with the source);
- rotation invariance of the edge problem: turning the edge by 180 degrees (left and right
  swapped, normal velocities negated) mirrors the fluctuations, and reversing the edge
  tangent negates only the tangential components, so a solution cannot depend on how an
  edge happens to be oriented (HLLC's contact is upwinded by s2, whose sign is that of
  the mass flux);
- positivity: each fluctuation over half a cell at the CFL step leaves h >= 0, and the
  transported pore variable h p >= 0;
- wave ordering s1 <= s2 <= s3.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from unsgran.numerics.riemann import hll, hllc, physical_flux, wave_speeds

SOLVERS = {"hllc": hllc, "hll": hll}
PROPERTY = settings(deadline=None, max_examples=200, derandomize=True)  # reproducible in CI

thickness = st.one_of(st.just(0.0), st.floats(1e-6, 5.0))
velocity = st.floats(-10.0, 10.0)


@st.composite
def states(draw):
    """(h, un, ut, p, kg) of one side."""
    h = draw(thickness)
    un, ut = (draw(velocity), draw(velocity)) if h > 0 else (0.0, 0.0)
    return h, un, ut, draw(st.floats(0.0, 1.0)), draw(st.floats(0.5, 10.0))


def solve(name, left, right) -> np.ndarray:
    return np.array(SOLVERS[name](*left, *right))


def flux(state) -> np.ndarray:
    return np.array(physical_flux(*state))


def scale_of(*arrays) -> float:
    return max(float(np.abs(a).max()) for a in arrays) + 1e-300


def wave_scale(out, left, right) -> float:
    """Round-off scale of a fluctuation: wave speed times state, plus the fluxes."""
    states = np.abs(np.array([left[:4], right[:4]])) * np.array([1.0, left[0] + right[0], 1.0, 1.0])
    return abs(out[8]) * float(states.max()) + scale_of(flux(left), flux(right))


@pytest.mark.parametrize("name", SOLVERS)
@PROPERTY
@given(state=states())
def test_equal_states_make_no_waves(name, state):
    out = solve(name, state, state)
    am, ap = out[:4], out[4:8]
    assert am[0] == am[1] == ap[0] == ap[1] == 0.0
    assert np.abs(np.r_[am, ap]).max() <= 1e-14 * scale_of(flux(state))
    if state[0] > 0:
        assert out[8] == pytest.approx(abs(state[1]) + math.sqrt(state[4] * state[0]), rel=1e-14)


@pytest.mark.parametrize("name", SOLVERS)
@PROPERTY
@given(left=states(), right=states())
def test_fluctuations_sum_to_the_flux_difference(name, left, right):
    out = solve(name, left, right)
    expected = flux(right) - flux(left)
    total = out[:4] + out[4:8]
    assert np.abs(total - expected).max() <= 1e-13 * (wave_scale(out, left, right) + scale_of(expected))


@pytest.mark.parametrize("name", SOLVERS)
@PROPERTY
@given(left=states(), right=states())
# resting equal layers with different pore variables: HLLC's contact at s2 = 0
@example(left=(1.0, 0.0, 0.0, 0.0, 1.0), right=(1.0, 0.0, 0.0, 1.0, 1.0))
def test_turning_the_edge_mirrors_the_fluctuations(name, left, right):
    out = solve(name, left, right)
    turned = (
        (right[0], -right[1], right[2], right[3], right[4]),
        (left[0], -left[1], left[2], left[3], left[4]),
    )
    back = solve(name, *turned)
    expected = np.array([out[4], -out[5], out[6], out[7], out[0], -out[1], out[2], out[3], out[8]])
    assert np.abs(back - expected).max() <= 1e-13 * max(wave_scale(out, left, right), np.abs(out[:8]).max())


@pytest.mark.parametrize("name", SOLVERS)
@PROPERTY
@given(left=states(), right=states())
def test_reversing_the_edge_tangent_negates_only_the_tangential_part(name, left, right):
    out = solve(name, left, right)
    flipped = solve(name, *[(s[0], s[1], -s[2], s[3], s[4]) for s in (left, right)])
    sign = np.array([1, 1, -1, 1, 1, 1, -1, 1, 1])
    assert np.array_equal(flipped, sign * out)


@pytest.mark.parametrize("name", SOLVERS)
@PROPERTY
@given(left=states(), right=states())
def test_half_cell_updates_stay_non_negative(name, left, right):
    """h_L - (2 dt/dx) A-_h >= 0 and h_R - (2 dt/dx) A+_h >= 0 with dt = dx / (2 s_max)."""
    out = solve(name, left, right)
    if out[8] == 0.0:
        assert np.all(out[:8] == 0.0)
        return
    lam = 1.0 / out[8]
    tol = 1e-14 * max(left[0], right[0])
    assert left[0] - lam * out[0] >= -tol
    assert right[0] - lam * out[4] >= -tol


@PROPERTY
@given(left=states(), right=states())
def test_wave_speeds_are_ordered(left, right):
    s1, s2, s3 = wave_speeds(left[0], left[1], left[4], right[0], right[1], right[4])
    tol = 1e-14 * max(abs(s1), abs(s3))  # next to a dry side s2 = s1 up to round-off
    assert s1 - tol <= s2 <= s3 + tol and s1 <= s3
    if left[0] == right[0] == 0.0:
        assert s1 == s2 == s3 == 0.0


@pytest.mark.parametrize("name", SOLVERS)
@PROPERTY
@given(left=states(), right=states())
def test_half_cell_updates_keep_the_pore_variable_non_negative(name, left, right):
    """(h p)_L - (2 dt/dx) A-_p >= 0 and the same on the right, dt = dx / (2 s_max)."""
    out = solve(name, left, right)
    if out[8] == 0.0:
        return
    lam = 1.0 / out[8]
    tol = 1e-13 * max(left[0] * left[3], right[0] * right[3], 1e-300)
    assert left[0] * left[3] - lam * out[3] >= -tol
    assert right[0] * right[3] - lam * out[7] >= -tol
