"""Checks of the exact solutions themselves, before anything is compared against them."""

from __future__ import annotations

import numpy as np
import pytest

from unsgran.exact import (
    FRONT_THRESHOLD_FRACTION,
    energy_line_runout,
    energy_line_stop,
    front_position,
    mangeney,
    ritter,
    savage_hutter_cap_acceleration,
    stoker,
    stoker_middle_state,
)

G = 9.81


def trapezoid_volume(x: np.ndarray, h: np.ndarray) -> float:
    return float(np.sum(0.5 * (h[1:] + h[:-1]) * np.diff(x)))


def discontinuity_bound(x: np.ndarray, jumps: list[float]) -> float:
    """Worst trapezoid-rule error from jumps in h: each costs at most |jump| dx / 2.

    The smooth parts (quadratic fans, kinks at their edges) cost O(dx^2), far smaller.
    """
    dx = float(np.max(np.diff(x)))
    return sum(abs(j) for j in jumps) * dx / 2.0 + 1e-12


# ---------------------------------------------------------------- Ritter


def test_ritter_front_matches_the_catalogue_case():
    # docs/verification.md: h_L = 0.005 m, dam at 5 m on a 10 m strip, t = 6 s -> front at 7.658 m.
    h_left, x_dam, t = 0.005, 5.0, 6.0
    front = x_dam + 2.0 * np.sqrt(G * h_left) * t
    assert front == pytest.approx(7.658, abs=1e-3)
    h, u = ritter(np.array([front - 1e-3, front + 1e-3]), t, h_left, x_dam)
    assert h[0] > 0.0 and u[0] > 0.0
    assert h[1] == 0.0 and u[1] == 0.0


def test_ritter_profile_edges():
    h_left, x_dam, t = 0.005, 5.0, 6.0
    c = np.sqrt(G * h_left)
    h, u = ritter(np.array([x_dam - c * t - 1e-9, x_dam, x_dam + 2 * c * t]), t, h_left, x_dam)
    assert h[0] == pytest.approx(h_left, rel=1e-7)
    assert u[0] == pytest.approx(0.0, abs=1e-7)
    # At the dam the Ritter solution is critical: h = 4/9 h_L, u = 2/3 c.
    assert h[1] == pytest.approx(4.0 / 9.0 * h_left, rel=1e-14)
    assert u[1] == pytest.approx(2.0 / 3.0 * c, rel=1e-14)
    assert h[2] == 0.0


def test_ritter_initial_state_is_the_step():
    h, u = ritter(np.array([4.0, 6.0]), 0.0, 0.005, 5.0)
    np.testing.assert_array_equal(h, [0.005, 0.0])
    np.testing.assert_array_equal(u, [0.0, 0.0])


def test_ritter_conserves_mass():
    h_left, x_dam, t = 0.005, 5.0, 6.0
    x = np.linspace(0.0, 10.0, 100_001)
    h, _ = ritter(x, t, h_left, x_dam)
    initial = h_left * x_dam  # rarefaction has not reached x = 0 (c t = 1.33 m)
    error = abs(trapezoid_volume(x, h) - initial)
    assert error <= discontinuity_bound(x, []) + 1e-9 * initial


def test_ritter_5_percent_front_from_front_position():
    # The 5 % front of Ritter in closed form: (2c - xi/t)^2 / (9 g) = 0.05 h_L.
    h_left, x_dam, t = 0.005, 5.0, 6.0
    threshold = FRONT_THRESHOLD_FRACTION * h_left
    exact = x_dam + t * (2.0 * np.sqrt(G * h_left) - 3.0 * np.sqrt(G * threshold))
    x = np.linspace(0.0, 10.0, 20_001)
    h, _ = ritter(x, t, h_left, x_dam)
    dx = x[1] - x[0]
    # Linear interpolation of a convex quadratic: error below h''dx^2/8 / |h'|.
    assert front_position(x, h, threshold) == pytest.approx(exact, abs=dx**2)


# ---------------------------------------------------------------- Stoker


@pytest.mark.parametrize("h_right", [0.5, 0.1, 1e-2, 1e-4])
def test_stoker_shock_satisfies_rankine_hugoniot(h_right):
    h_left = 1.0
    h_m, u_m, s = stoker_middle_state(h_left, h_right)
    # mass: s [h] = [h u]; momentum: s [h u] = [h u^2 + g h^2 / 2], right state at rest.
    mass = s * (h_m - h_right) - h_m * u_m
    momentum = s * h_m * u_m - (h_m * u_m**2 + 0.5 * G * (h_m**2 - h_right**2))
    assert abs(mass) <= 1e-10 * h_m * u_m
    assert abs(momentum) <= 1e-10 * G * h_left**2
    # and the left rarefaction connects the reservoir to the middle state (root accuracy)
    assert u_m == pytest.approx(2.0 * (np.sqrt(G * h_left) - np.sqrt(G * h_m)), rel=1e-10)
    # the profile uses this middle state on either side of the shock
    t = 1.0
    h, u = stoker(np.array([s * t - 1e-9, s * t + 1e-9]), t, h_left, h_right, 0.0)
    np.testing.assert_allclose(h, [h_m, h_right], rtol=1e-14)
    np.testing.assert_allclose(u, [u_m, 0.0], rtol=1e-14)


@pytest.mark.parametrize("h_right", [0.5, 0.1, 1e-2, 1e-4])
def test_stoker_conserves_mass_and_is_continuous_at_fan_tail(h_right):
    h_left, x_dam, t = 1.0, 0.0, 1.0
    h_m, u_m, s = stoker_middle_state(h_left, h_right)
    x = np.linspace(-5.0, 10.0, 150_001)  # waves stay inside: c_l t = 3.1, s t < 6.3
    h, _ = stoker(x, t, h_left, h_right, x_dam)
    initial = h_left * 5.0 + h_right * 10.0
    error = abs(trapezoid_volume(x, h) - initial)
    assert error <= discontinuity_bound(x, [h_m - h_right])
    fan_tail = (u_m - np.sqrt(G * h_m)) * t
    h_tail, u_tail = stoker(np.array([fan_tail - 1e-9, fan_tail + 1e-9]), t, h_left, h_right, 0.0)
    np.testing.assert_allclose(h_tail, h_m, rtol=1e-7)
    np.testing.assert_allclose(u_tail, u_m, rtol=1e-7)


def test_stoker_tends_to_ritter_as_right_state_dries():
    h_left, t = 1.0, 1.0
    x = np.linspace(-5.0, 10.0, 30_001)
    dx = x[1] - x[0]
    h_ritter, _ = ritter(x, t, h_left, 0.0)
    l1_errors, shock_speeds = [], []
    for h_right in [1e-2, 1e-4, 1e-6, 1e-8]:
        h, _ = stoker(x, t, h_left, h_right, 0.0)
        l1_errors.append(np.sum(np.abs(h - h_ritter)) * dx)
        shock_speeds.append(stoker_middle_state(h_left, h_right)[2])
    assert np.all(np.diff(l1_errors) < 0.0)
    assert l1_errors[-1] < 1e-4 * h_left * 2.0 * np.sqrt(G * h_left) * t
    # the shock speeds up toward Ritter's dry-front speed 2 c_l, from below
    assert np.all(np.diff(shock_speeds) > 0.0)
    assert shock_speeds[-1] < 2.0 * np.sqrt(G * h_left)
    assert shock_speeds[-1] > 0.98 * 2.0 * np.sqrt(G * h_left)
    # h_right = 0 is Ritter exactly
    np.testing.assert_array_equal(stoker(x, t, h_left, 0.0, 0.0)[0], h_ritter)


def test_stoker_rejects_deep_right_side():
    with pytest.raises(ValueError, match="h_right < h_left"):
        stoker(np.zeros(3), 1.0, 0.5, 1.0, 0.0)


# ---------------------------------------------------------------- Mangeney


def test_mangeney_is_ritter_in_the_sliding_frame():
    # Exact identity for any theta > delta: shift by m t^2/2, gravity g cos(theta), u + m t.
    h0, theta, delta, t = 0.1, 35.0, 25.0, 0.8
    m = savage_hutter_cap_acceleration(theta, delta)
    xi = np.linspace(-2.0, 3.0, 5001)
    g_normal = G * np.cos(np.radians(theta))
    h_m, u_m = mangeney(xi + 0.5 * m * t**2, t, h0, theta, delta)
    h_r, u_r = ritter(xi, t, h0, 0.0, g=g_normal)
    np.testing.assert_allclose(h_m, h_r, rtol=1e-12, atol=1e-15)
    wet = h_r > 0.0
    np.testing.assert_allclose(u_m[wet], u_r[wet] + m * t, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("theta_deg", [1e-3, 1e-5, 1e-7])
def test_mangeney_tends_to_ritter_on_a_flat_frictionless_bed(theta_deg):
    # With delta = 0 and a tiny slope the solution is Ritter's shifted by the drift
    # m t^2/2 (cos(theta) = 1 - O(theta^2)): |dh| <= drift * max|dh/dx| = drift * 2c/(3 g t),
    # |du| <= m t where both are wet, and the front moves by the drift; all linear in theta.
    h0, x_dam, t = 0.005, 5.0, 6.0
    c = np.sqrt(G * h0)
    m = savage_hutter_cap_acceleration(theta_deg, 0.0)
    drift = 0.5 * m * t**2
    x = np.linspace(0.0, 10.0, 10_001)
    h_flat, u_flat = ritter(x, t, h0, x_dam)
    h, u = mangeney(x, t, h0, theta_deg=theta_deg, delta_deg=0.0, x_dam=x_dam)
    assert np.max(np.abs(h - h_flat)) <= 1.01 * drift * 2.0 * c / (3.0 * G * t) + 1e-15
    both_wet = (h > 0.0) & (h_flat > 0.0)  # u jumps to 0 at a dry front: compare where wet
    assert np.max(np.abs(u - u_flat)[both_wet]) <= 1.01 * m * t + 1e-15
    threshold = FRONT_THRESHOLD_FRACTION * h0
    assert front_position(x, h, threshold) == pytest.approx(
        front_position(x, h_flat, threshold) + drift, abs=1e-9 + 1e-3 * drift
    )


def test_mangeney_rear_and_front_continuity():
    h0, theta, delta, t = 0.1, 35.0, 25.0, 0.8
    c0 = np.sqrt(G * h0 * np.cos(np.radians(theta)))
    m = savage_hutter_cap_acceleration(theta, delta)
    x_a = 0.5 * m * t**2 - c0 * t
    x_b = 0.5 * m * t**2 + 2.0 * c0 * t
    eps = 1e-9
    h, u = mangeney(np.array([x_a - eps, x_a + eps, x_b - eps, x_b + eps]), t, h0, theta, delta)
    assert h[0] == pytest.approx(h0, rel=1e-12) and h[1] == pytest.approx(h0, rel=1e-7)
    assert u[0] == pytest.approx(m * t, rel=1e-12) and u[1] == pytest.approx(m * t, rel=1e-7)
    assert h[2] == pytest.approx(0.0, abs=1e-15) and h[3] == 0.0
    assert u[2] == pytest.approx(m * t + 2.0 * c0, rel=1e-7)  # front moves at dx_B/dt


def test_mangeney_conserves_mass_with_inflow_from_the_sliding_reservoir():
    # The reservoir behind x_A slides at u = m t, so a window [a, b] gains h0 m t^2 / 2
    # through x = a; the volume in it is h0 (x_dam - a + m t^2 / 2).
    h0, theta, delta, t = 0.1, 35.0, 25.0, 0.8
    m = savage_hutter_cap_acceleration(theta, delta)
    x = np.linspace(-5.0, 5.0, 100_001)
    h, _ = mangeney(x, t, h0, theta, delta)
    expected = h0 * (5.0 + 0.5 * m * t**2)
    assert abs(trapezoid_volume(x, h) - expected) <= discontinuity_bound(x, []) + 1e-9 * expected


def test_mangeney_requires_slope_steeper_than_friction():
    with pytest.raises(ValueError, match="must exceed the friction angle"):
        mangeney(np.zeros(2), 1.0, 0.1, theta_deg=20.0, delta_deg=20.0)


def test_cap_acceleration():
    assert savage_hutter_cap_acceleration(30.0, 0.0) == pytest.approx(G / 2.0, rel=1e-14)
    assert savage_hutter_cap_acceleration(30.0, 30.0) == pytest.approx(0.0, abs=1e-14)


# ---------------------------------------------------------------- front_position


def test_front_position_exact_on_linear_profile():
    x = np.linspace(0.0, 10.0, 11)
    h = np.clip(0.8 - 0.1 * x, 0.0, None)  # h = 0.8 - 0.1 x, dry from 8 m
    assert front_position(x, h, 0.25) == pytest.approx(5.5, abs=1e-12)
    assert front_position(x, h, 0.3) == pytest.approx(5.0, abs=1e-12)  # on a sample
    # order of the samples does not matter
    order = np.random.default_rng(0).permutation(x.size)
    assert front_position(x[order], h[order], 0.25) == pytest.approx(5.5, abs=1e-12)


def test_front_position_takes_the_downstream_crossing():
    x = np.arange(6.0)
    h = np.array([1.0, 0.0, 0.0, 1.0, 0.5, 0.0])
    assert front_position(x, h, 0.25) == pytest.approx(4.5, abs=1e-12)


@pytest.mark.parametrize(
    ("h", "message"),
    [(np.zeros(4), "never reaches"), (np.ones(4), "beyond the sampled range")],
)
def test_front_position_refuses_missing_front(h, message):
    with pytest.raises(ValueError, match=message):
        front_position(np.arange(4.0), h, 0.5)


# ---------------------------------------------------------------- energy line


def slope_then_flat(theta_deg: float, top: float, n: int = 2001):
    length = top / np.tan(np.radians(theta_deg))
    x = np.linspace(0.0, 4.0 * length, n)
    z = np.clip(top - np.tan(np.radians(theta_deg)) * x, 0.0, None)
    return x, z


def test_energy_line_stop_on_slope_and_runout():
    x, z = slope_then_flat(theta_deg=35.0, top=10.0)
    stop = energy_line_stop(x, z, x0=0.0, phi_bed_deg=30.0)
    assert stop == pytest.approx(10.0 / np.tan(np.radians(30.0)), rel=1e-12)
    assert stop == pytest.approx(energy_line_runout(10.0, 30.0), rel=1e-12)
    # released part-way down, from between two samples
    x0 = 1.2345
    z0 = 10.0 - np.tan(np.radians(35.0)) * x0
    assert energy_line_stop(x, z, x0, 30.0) == pytest.approx(x0 + energy_line_runout(z0, 30.0), rel=1e-12)


def test_energy_line_stop_on_a_curved_bed():
    # z = 10 exp(-x/5): the line from x0 meets the bed where 10 e^{-x/5} = z0 - tan(phi)(x - x0).
    x = np.linspace(0.0, 40.0, 400_001)
    z = 10.0 * np.exp(-x / 5.0)
    x0, phi = 1.0, 20.0
    stop = energy_line_stop(x, z, x0, phi)
    z0 = 10.0 * np.exp(-x0 / 5.0)
    bed_at_stop = 10.0 * np.exp(-stop / 5.0)
    # height drop = tan(phi) * horizontal travel, up to the chord error of the sampled bed
    assert z0 - bed_at_stop == pytest.approx(np.tan(np.radians(phi)) * (stop - x0), abs=1e-8)


def test_energy_line_block_on_a_gentle_slope_does_not_move():
    x, z = slope_then_flat(theta_deg=20.0, top=5.0)
    assert energy_line_stop(x, z, x0=0.5, phi_bed_deg=30.0) == 0.5


def test_energy_line_refuses_a_path_too_short():
    x = np.linspace(0.0, 10.0, 11)
    z = -x  # 45 deg all the way
    with pytest.raises(ValueError, match="does not stop"):
        energy_line_stop(x, z, 0.0, 30.0)
