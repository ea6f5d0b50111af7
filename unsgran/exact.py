"""Exact solutions the verification tests compare against (docs/verification.md).

All functions are plain numpy, vectorised over positions, SI units: lengths [m], times
[s], velocities [m/s], angles in degrees, gravity ``g`` [m/s^2] (default 9.81).
Profiles are 1-D: ``x`` is the coordinate along the flow direction (along the slope,
downward, for inclined problems), ``h`` the thickness measured normal to the bed and ``u``
the depth-averaged velocity along x.

Dam breaks (Ritter, Stoker, Mangeney) assume a reservoir that is infinitely long behind
the dam. A finite reservoir of length L gives the same solution only until the
rarefaction's rear edge reaches its back wall, i.e. for ``t < L / c`` with ``c`` the wave
speed of the reservoir; the verification setups use reservoirs long enough for that.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import brentq

G = 9.81  # gravitational acceleration [m/s^2]

#: The front is where h crosses 5 % of the reference thickness, in the numerical and the
#: exact solution alike (a first-order scheme smears the thin tip of a dry front; see
#: docs/verification.md, "Front position").
FRONT_THRESHOLD_FRACTION = 0.05


def _check_time(t: float) -> float:
    if not np.isfinite(t) or t < 0.0:
        raise ValueError(f"time must be finite and >= 0, got t = {t}")
    return float(t)


def _check_positive(name: str, value: float) -> float:
    if not np.isfinite(value) or value <= 0.0:
        raise ValueError(f"{name} must be finite and > 0, got {value}")
    return float(value)


def _rarefaction_fan(xi: np.ndarray, t: float, wave_speed: float, g: float) -> tuple[np.ndarray, np.ndarray]:
    """Centred simple wave from a still reservoir of wave speed ``c``: h and u at xi = x/t."""
    similarity = xi / t
    h = (2.0 * wave_speed - similarity) ** 2 / (9.0 * g)
    u = (2.0 / 3.0) * (similarity + wave_speed)
    return h, u


def ritter(
    x: ArrayLike, t: float, h_left: float, x_dam: float, g: float = G
) -> tuple[np.ndarray, np.ndarray]:
    """Ritter's dry-bed dam break on a flat, frictionless bed.

    Parameters
    ----------
    x : positions [m].
    t : time since the dam vanished [s], >= 0.
    h_left : initial thickness behind the dam (x < x_dam) [m]; dry ahead of it.
    x_dam : dam position [m].
    g : gravity [m/s^2].

    Returns
    -------
    h [m], u [m/s] at x. With c = sqrt(g h_left) and xi = x - x_dam: still reservoir for
    xi <= -c t, rarefaction ``h = (2c - xi/t)^2 / (9g)``, ``u = 2/3 (xi/t + c)`` up to the
    dry front at xi = 2 c t, dry beyond.
    """
    h_left = _check_positive("h_left", h_left)
    t = _check_time(t)
    xi = np.asarray(x, dtype=np.float64) - x_dam
    if t == 0.0:
        return np.where(xi < 0.0, h_left, 0.0), np.zeros_like(xi)
    c = np.sqrt(g * h_left)
    fan_h, fan_u = _rarefaction_fan(xi, t, c, g)
    in_fan = (xi > -c * t) & (xi < 2.0 * c * t)
    h = np.where(xi <= -c * t, h_left, np.where(in_fan, fan_h, 0.0))
    u = np.where(in_fan, fan_u, 0.0)
    return h, u


def stoker_middle_state(h_left: float, h_right: float, g: float = G) -> tuple[float, float, float]:
    """Middle state of the wet-bed dam break: (h_m [m], u_m [m/s], shock speed [m/s]).

    The left rarefaction gives ``u_m = 2 (c_l - c_m)``; the right shock into still water
    gives, from Rankine-Hugoniot, ``u_m = (h_m - h_r) sqrt(g (h_m + h_r) / (2 h_m h_r))``
    and ``s = h_m u_m / (h_m - h_r)``. h_m is the root of the difference in (h_r, h_l).
    u_m is returned from the shock relation, so the shock satisfies Rankine-Hugoniot to
    round-off whatever the root tolerance.
    """
    h_left = _check_positive("h_left", h_left)
    h_right = _check_positive("h_right", h_right)
    if h_right >= h_left:
        raise ValueError(f"need 0 < h_right < h_left, got h_left={h_left}, h_right={h_right}")
    c_left = np.sqrt(g * h_left)

    def shock_velocity(h_m: float) -> float:
        return (h_m - h_right) * np.sqrt(g * (h_m + h_right) / (2.0 * h_m * h_right))

    def mismatch(h_m: float) -> float:
        return 2.0 * (c_left - np.sqrt(g * h_m)) - shock_velocity(h_m)

    # mismatch(h_right) = 2(c_l - c_r) > 0 and mismatch(h_left) < 0: the root is bracketed.
    h_middle = brentq(
        mismatch, h_right, h_left, xtol=1e-15 * h_left, rtol=4 * np.finfo(float).eps, maxiter=200
    )
    u_middle = shock_velocity(h_middle)
    shock_speed = h_middle * u_middle / (h_middle - h_right)
    return float(h_middle), float(u_middle), float(shock_speed)


def stoker(
    x: ArrayLike, t: float, h_left: float, h_right: float, x_dam: float, g: float = G
) -> tuple[np.ndarray, np.ndarray]:
    """Stoker's wet-bed dam break on a flat, frictionless bed.

    Parameters
    ----------
    x : positions [m].
    t : time since the dam vanished [s], >= 0.
    h_left : initial thickness behind the dam (x < x_dam) [m].
    h_right : initial thickness ahead of it [m], 0 <= h_right <= h_left. 0 gives
        :func:`ritter`, h_right == h_left still water.
    x_dam : dam position [m].
    g : gravity [m/s^2].

    Returns
    -------
    h [m], u [m/s] at x: still reservoir, rarefaction fan up to xi = (u_m - c_m) t, middle
    state (h_m, u_m) up to the shock at xi = s t, still water h_right beyond
    (see :func:`stoker_middle_state`).
    """
    if h_right == 0.0:
        return ritter(x, t, h_left, x_dam, g)
    if h_right == h_left:
        xi = np.asarray(x, dtype=np.float64)
        return np.full_like(xi, _check_positive("h_left", h_left)), np.zeros_like(xi)
    h_middle, u_middle, shock_speed = stoker_middle_state(h_left, h_right, g)
    t = _check_time(t)
    xi = np.asarray(x, dtype=np.float64) - x_dam
    if t == 0.0:
        return np.where(xi < 0.0, h_left, h_right), np.zeros_like(xi)
    c_left = np.sqrt(g * h_left)
    fan_tail = (u_middle - np.sqrt(g * h_middle)) * t
    fan_h, fan_u = _rarefaction_fan(xi, t, c_left, g)
    in_fan = (xi > -c_left * t) & (xi <= fan_tail)
    in_middle = (xi > fan_tail) & (xi < shock_speed * t)
    h = np.select([xi <= -c_left * t, in_fan, in_middle], [h_left, fan_h, h_middle], h_right)
    u = np.select([in_fan, in_middle], [fan_u, u_middle], 0.0)
    return h, u


def savage_hutter_cap_acceleration(theta_deg: float, delta_deg: float, g: float = G) -> float:
    """Acceleration down the slope of a mass sliding with Coulomb friction [m/s^2].

    ``g (sin(theta) - cos(theta) tan(delta))``, theta the slope and delta the basal friction
    angle [deg]; the centre of mass of a Savage-Hutter cap moves with it while all of the
    mass moves. Negative when delta > theta (the mass decelerates).
    """
    theta = np.radians(theta_deg)
    return float(g * (np.sin(theta) - np.cos(theta) * np.tan(np.radians(delta_deg))))


def mangeney(
    x: ArrayLike,
    t: float,
    h0: float,
    theta_deg: float,
    delta_deg: float,
    x_dam: float = 0.0,
    g: float = G,
) -> tuple[np.ndarray, np.ndarray]:
    """Mangeney et al. (2000) dam break on an incline with Coulomb friction (k = 1).

    Parameters
    ----------
    x : positions along the slope, increasing downward [m].
    t : time since release [s], >= 0.
    h0 : initial uniform thickness of the reservoir x < x_dam [m]; dry ahead.
    theta_deg : slope angle [deg].
    delta_deg : basal friction angle [deg], must be < theta_deg (the mass must move).
    x_dam : dam position [m].
    g : gravity [m/s^2].

    Returns
    -------
    h [m], u [m/s] at x. With c0 = sqrt(g h0 cos(theta)), m = g sin(theta) - g cos(theta)
    tan(delta) and xi = x - x_dam: rear x_A = m t^2/2 - c0 t, front x_B = m t^2/2 + 2 c0 t;
    between them ``h = (2 c0 - xi/t + m t/2)^2 / (9 g cos(theta))``,
    ``u = 2/3 (xi/t + c0 + m t)``; ``h = h0``, ``u = m t`` behind x_A; dry beyond x_B.

    Notes
    -----
    ``h = h0`` behind x_A holds only for an infinitely long reservoir (the whole reservoir
    slides at u = m t). Compare with a finite reservoir only while the rarefaction has not
    reached its back end.
    """
    if not theta_deg > delta_deg:
        raise ValueError(
            f"Mangeney's solution needs a moving mass: slope theta ({theta_deg} deg) must "
            f"exceed the friction angle delta ({delta_deg} deg)"
        )
    h0 = _check_positive("h0", h0)
    t = _check_time(t)
    xi = np.asarray(x, dtype=np.float64) - x_dam
    if t == 0.0:
        return np.where(xi < 0.0, h0, 0.0), np.zeros_like(xi)
    theta = np.radians(theta_deg)
    g_normal = g * np.cos(theta)
    c0 = np.sqrt(g_normal * h0)
    m = savage_hutter_cap_acceleration(theta_deg, delta_deg, g)
    # In the frame sliding with acceleration m the problem is Ritter's with gravity g cos(theta).
    drift = 0.5 * m * t**2
    rear, front = drift - c0 * t, drift + 2.0 * c0 * t
    fan_h, fan_u = _rarefaction_fan(xi - drift, t, c0, g_normal)
    in_fan = (xi > rear) & (xi < front)
    h = np.where(xi <= rear, h0, np.where(in_fan, fan_h, 0.0))
    u = np.where(xi <= rear, m * t, np.where(in_fan, fan_u + m * t, 0.0))
    return h, u


def front_position(x: ArrayLike, h: ArrayLike, threshold: float) -> float:
    """Downstream-most position where h falls through ``threshold`` [m].

    Parameters
    ----------
    x : sample positions [m]; any order, but no two equal after sorting.
    h : thickness at the samples [m].
    threshold : thickness that defines the front [m], > 0 (docs/verification.md: 5 % of the
        reference thickness, :data:`FRONT_THRESHOLD_FRACTION`).

    Returns
    -------
    x at which the straight line between the last sample with ``h >= threshold`` and its
    downstream neighbour (``h < threshold``) takes the value ``threshold``.

    Raises
    ------
    ValueError : no sample reaches the threshold, or the last sample still does (the front
        has left the sampled range), or x has duplicates.
    """
    threshold = _check_positive("threshold", threshold)
    positions = np.asarray(x, dtype=np.float64).ravel()
    thickness = np.asarray(h, dtype=np.float64).ravel()
    if positions.shape != thickness.shape:
        raise ValueError(f"x and h differ in size: {positions.size} != {thickness.size}")
    order = np.argsort(positions, kind="stable")
    positions, thickness = positions[order], thickness[order]
    if np.any(np.diff(positions) <= 0.0):
        raise ValueError("x has repeated positions; average h over equal x first")
    above = np.flatnonzero(thickness >= threshold)
    if above.size == 0:
        raise ValueError(f"h never reaches the threshold {threshold} m")
    last = above[-1]
    if last == positions.size - 1:
        raise ValueError(
            f"h >= {threshold} m at the last sample x = {positions[-1]} m: "
            "the front is beyond the sampled range"
        )
    x_up, x_down = positions[last], positions[last + 1]
    h_up, h_down = thickness[last], thickness[last + 1]
    return float(x_up + (h_up - threshold) / (h_up - h_down) * (x_down - x_up))


def energy_line_runout(drop_height: float, phi_bed_deg: float) -> float:
    """Horizontal travel L [m] of a mass whose centre of mass drops by ``drop_height`` [m].

    Heim's energy line: a point mass sliding with Coulomb friction tan(phi_bed) from rest
    to rest on a gently curved path loses height H = tan(phi_bed) L (friction work
    ``mu g cos(alpha) ds = mu g dx`` per unit mass), so L = H / tan(phi_bed).
    """
    _check_positive("phi_bed_deg", phi_bed_deg)
    return float(drop_height / np.tan(np.radians(phi_bed_deg)))


def energy_line_stop(x_path: ArrayLike, z_path: ArrayLike, x0: float, phi_bed_deg: float) -> float:
    """Where a block released at rest at ``x0`` on the bed profile comes to rest [m].

    Parameters
    ----------
    x_path : horizontal positions along the path, strictly increasing [m].
    z_path : bed elevation at x_path [m]; the bed is linear between samples.
    x0 : horizontal release position [m], inside the path.
    phi_bed_deg : basal friction angle [deg].

    Returns
    -------
    Horizontal position of the first point downstream of x0 where the energy line
    ``z(x0) - tan(phi_bed) (x - x0)`` meets the bed again, so that
    ``x_stop - x0 = (z(x0) - z(x_stop)) / tan(phi_bed)``. Exact for the piecewise-linear
    bed (the crossing is interpolated within its segment). Returns x0 if the bed just
    downstream of x0 is no steeper than phi_bed (the block never starts).

    Neglects the centripetal part of the normal force, as the energy line does: valid for
    gentle curvature.

    Raises
    ------
    ValueError : x_path not increasing, x0 outside it, or the line stays above the bed to
        the end of the path.
    """
    xs = np.asarray(x_path, dtype=np.float64)
    zs = np.asarray(z_path, dtype=np.float64)
    if xs.ndim != 1 or xs.shape != zs.shape or xs.size < 2:
        raise ValueError("x_path and z_path must be 1-D arrays of equal length >= 2")
    if np.any(np.diff(xs) <= 0.0):
        raise ValueError("x_path must be strictly increasing")
    if not xs[0] <= x0 < xs[-1]:
        raise ValueError(f"x0 = {x0} m is outside the path [{xs[0]}, {xs[-1]}) m")
    tan_phi = np.tan(np.radians(_check_positive("phi_bed_deg", phi_bed_deg)))
    z0 = float(np.interp(x0, xs, zs))
    # Height of the energy line above the bed at x0 and at every sample downstream of it.
    downstream = xs > x0
    x_nodes = np.concatenate(([x0], xs[downstream]))
    clearance = z0 - tan_phi * (x_nodes - x0) - np.concatenate(([z0], zs[downstream]))
    if clearance[1] <= 0.0:
        return float(x0)
    touching = np.flatnonzero(clearance[1:] <= 0.0)
    if touching.size == 0:
        raise ValueError(
            f"the energy line from x0 = {x0} m stays above the bed to x = {xs[-1]} m: "
            "the block does not stop on this path"
        )
    i = touching[0] + 1  # first node at or below the line; node i-1 is above it
    x_a, x_b = x_nodes[i - 1], x_nodes[i]
    c_a, c_b = clearance[i - 1], clearance[i]
    return float(x_a + c_a / (c_a - c_b) * (x_b - x_a))
