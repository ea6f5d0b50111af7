"""Cap on a plane: first-order centre of mass against a plain Cartesian HLL scheme, and its
convergence (the issue: "no worse than a plain first-order HLL scheme on a Cartesian grid
in slope coordinates at the same cell size ... on a DEM-given mesh as well as on a mesh
built in the plane; the error falls in proportion to the cell size over three meshes").

Set-up: plane at theta = 35 deg, Coulomb phi_bed = 20 deg, k = 1, a parabolic ridge
h = H (1 - (s/R)^2)_+ uniform across the slope (R = 0.5 m, H = 0.025 m, at rest), run to
t = 1.5 s (the centre of mass travels 3.0 m, three cap lengths 2R). A ridge, not a round
cap: a round cap spreads sideways, its velocity turns off the fall line and the downslope
component of its friction is smaller than tan(phi) g cos(theta) h, so a t^2/2 would not be
exact. For the ridge, while every part moves downslope (2 H/R = 0.1 < tan 35 - tan 20 =
0.34, and checked: the volume moving upslope is below 0.1 %, measured 0), the pressure
integrates to zero and every part feels the same friction, so exactly

    x_c(t) = x_c(0) + a t^2 / 2,   a = g (sin(theta) - cos(theta) tan(phi_bed)) = 2.70 m/s^2.

Error: (x_c - x_c_exact) / (x_c_exact - x_c(0)), the relative error of the distance
travelled, x_c(0) from the discrete initial state. Cell size dx = 2R / n, n = 20, 40, 80.

- Reference: a plain first-order HLL scheme (Einfeldt speeds, dry-bed speeds u -/+ 2c) on
  a Cartesian grid of squares dx in slope coordinates, gravity along the slope as an
  explicit source and Coulomb friction as a fractional step (|momentum| reduced by
  dt tan(phi) g cos(theta) h, never reversed), CFL 0.9 on dx. Below, in numpy.
- unsgran (defaults: wave propagation, HLLC, order 1) on a 5.9 m x 0.3 m strip (walls; the
  material stays > 0.6 m from its ends): "plane", a gmsh rectangle meshed in slope
  coordinates (edge dx) and laid onto the incline; "dem", a gmsh mesh in plan view from
  ``dem_mesh`` (plan edge dx, so dx/cos(theta) = 1.22 dx along the slope on the bed) with
  node z sampled from a synthetic raster of the plane (``unsgran.terrain.synthetic``).

Measured (branch wt-core, a598566; n = 80: 26,448 triangles plane, 21,606 dem):

    n    plane     dem       Cartesian HLL
    20   -0.56 %   -0.57 %   -1.81 %
    40   -0.31 %   -0.29 %   -0.86 %
    80   -0.15 %   -0.15 %   -0.43 %
    fitted order  0.93 (plane), 0.98 (dem), 1.04 (Cartesian)

(Triangles of edge dx are smaller than squares of side dx: at the same number of cells,
n = 30 / 61 / 122, the Cartesian HLL gives -1.17 / -0.56 / -0.28 %, still worse.)

Assertions: at every n, |error| <= 1.05 |Cartesian error| on both meshes; the slope of
log|error| against log(dx) over the three meshes in [0.7, 1.3]. The slow test runs all
three resolutions (n = 80: about 6 s per mesh with NUMBA_NUM_THREADS=1, a minute or more
with threads on busy cores); the fast one the coarsest only.
"""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np
import pytest
import shapely
from conftest import G, centre_of_mass, simulation

from unsgran.geometry import rectangle
from unsgran.geometry.terrain import SizeSpec, dem_mesh
from unsgran.layout import H
from unsgran.mesh import Mesh, build_mesh
from unsgran.terrain.synthetic import SlopeToPlain, slope_dem

THETA_DEG, PHI_DEG = 35.0, 20.0
THETA, PHI = math.radians(THETA_DEG), math.radians(PHI_DEG)
R, H_CAP = 0.5, 0.025  # half-length along the slope and height of the ridge [m]
T_END = 1.5
S_MIN, S_MAX, WIDTH = -0.6, 5.3, 0.3  # the strip in slope coordinates [m]
RESOLUTIONS = (20, 40, 80)  # cells along the cap's length 2R
ACCELERATION = G * (math.sin(THETA) - math.cos(THETA) * math.tan(PHI))
H_DRY = 1e-6
MARGIN = 1.05  # |unsgran error| <= MARGIN |Cartesian HLL error|
ORDER_RANGE = (0.7, 1.3)
UPSLOPE_LIMIT = 1e-3  # largest fraction of the volume allowed to move upslope


def cap(s: np.ndarray) -> np.ndarray:
    return np.maximum(H_CAP * (1.0 - (s / R) ** 2), 0.0)


def relative_error(xc0: float, xc: float) -> float:
    exact = xc0 + 0.5 * ACCELERATION * T_END**2
    return (xc - exact) / (exact - xc0)


def fitted_order(errors) -> float:
    dx = 2.0 * R / np.asarray(RESOLUTIONS[: len(errors)], float)
    return float(np.polyfit(np.log(dx), np.log(np.abs(errors)), 1)[0])


# -- the reference: first-order HLL on a Cartesian grid in slope coordinates ---------------


def hll_flux(hl, ul, vl, hr, ur, vr, gn):
    """HLL flux (3, ...) across faces with normal velocities u, tangential v (Einfeldt
    speeds; where one side is dry, u -/+ 2c of the wet side), and the largest |speed|."""
    cl, cr = np.sqrt(gn * hl), np.sqrt(gn * hr)
    rl, rr = np.sqrt(hl), np.sqrt(hr)
    u_roe = (rl * ul + rr * ur) / np.where(rl + rr > 0.0, rl + rr, 1.0)
    c_roe = np.sqrt(0.5 * gn * (hl + hr))
    dry_l, dry_r = hl <= H_DRY, hr <= H_DRY
    sl = np.minimum(ul - cl, u_roe - c_roe)
    sr = np.maximum(ur + cr, u_roe + c_roe)
    sl = np.where(dry_l, ur - 2.0 * cr, np.where(dry_r, ul - cl, sl))
    sr = np.where(dry_l, ur + cr, np.where(dry_r, ul + 2.0 * cl, sr))
    ql = np.stack([hl, hl * ul, hl * vl])
    qr = np.stack([hr, hr * ur, hr * vr])
    fl = np.stack([hl * ul, hl * ul**2 + 0.5 * gn * hl**2, hl * ul * vl])
    fr = np.stack([hr * ur, hr * ur**2 + 0.5 * gn * hr**2, hr * ur * vr])
    lo, hi = np.minimum(sl, 0.0), np.maximum(sr, 0.0)
    flux = (hi * fl - lo * fr + lo * hi * (qr - ql)) / np.where(hi > lo, hi - lo, 1.0)
    both_dry = dry_l & dry_r
    flux[:, both_dry] = 0.0
    return flux, float(np.where(both_dry, 0.0, np.maximum(-sl, sr)).max())


@functools.cache
def cartesian_hll(n: int, ny: int = 4) -> dict:
    """The ridge on nx x ny squares of dx = 2R/n in (s, y), periodic across the slope (so
    the uniform ridge stays uniform), closed ends far from the material."""
    dx = 2.0 * R / n
    gn, gs, mu = G * math.cos(THETA), G * math.sin(THETA), math.tan(PHI)
    nx = int(round((S_MAX - S_MIN) / dx))
    s = S_MIN + (np.arange(nx) + 0.5) * dx
    h = np.repeat(cap(s)[:, None], ny, axis=1)
    hu, hv = np.zeros_like(h), np.zeros_like(h)
    s2 = np.repeat(s[:, None], ny, axis=1)
    xc0 = float((h * s2).sum() / h.sum())
    t, upslope = 0.0, 0.0
    while t < T_END:
        wet = h > H_DRY
        u = np.where(wet, hu / np.where(wet, h, 1.0), 0.0)
        v = np.where(wet, hv / np.where(wet, h, 1.0), 0.0)
        fx, speed_x = hll_flux(h[:-1], u[:-1], v[:-1], h[1:], u[1:], v[1:], gn)
        hn, vn, un = (np.roll(a, -1, axis=1) for a in (h, v, u))
        fy, speed_y = hll_flux(h, v, u, hn, vn, un, gn)  # face between column j and j+1
        fy = fy[[0, 2, 1]]  # (mass, normal = y momentum, tangential = x momentum) -> (h, hu, hv)
        dt = min(0.9 * dx / max(speed_x, speed_y), T_END - t)
        div = np.zeros((3, nx, ny))
        div[:, :-1] -= fx
        div[:, 1:] += fx
        div -= fy
        div += np.roll(fy, 1, axis=2)
        h = h + dt / dx * div[0]
        hu = hu + dt / dx * div[1] + dt * gs * h
        hv = hv + dt / dx * div[2]
        m = np.hypot(hu, hv)
        keep = np.where(m > 0.0, np.maximum(0.0, 1.0 - dt * mu * gn * h / np.where(m > 0.0, m, 1.0)), 0.0)
        keep[h <= H_DRY] = 0.0
        hu, hv = hu * keep, hv * keep
        t = T_END if T_END - t <= dt else t + dt
        upslope = max(upslope, float(h[hu < 0.0].sum() / h.sum()))
    wet = h > H_DRY
    return {
        "error": relative_error(xc0, float((h * s2).sum() / h.sum())),
        "upslope": upslope,
        "extent": (float(s2[wet].min()), float(s2[wet].max())),
    }


# -- unsgran ------------------------------------------------------------------------------


def slope_coordinate(points: np.ndarray) -> np.ndarray:
    """Distance along the plane z = -x tan(theta) from x = 0, down the fall line."""
    return points[:, 0] * math.cos(THETA) - points[:, 2] * math.sin(THETA)


def plane_mesh(n: int) -> Mesh:
    """A gmsh rectangle meshed in (s, y) with edge 2R/n, laid onto the incline."""
    raw = rectangle(S_MAX - S_MIN, WIDTH, 2.0 * R / n, x0=S_MIN)
    s = raw.nodes[:, 0]
    nodes = np.column_stack([s * math.cos(THETA), raw.nodes[:, 1], -s * math.sin(THETA)])
    return build_mesh(dataclasses.replace(raw, nodes=nodes))


def dem_given_mesh(n: int) -> Mesh:
    """A gmsh mesh of the strip's plan view (plan edge 2R/n), node z from a raster of the
    plane (the synthetic slope, its bend far beyond the strip)."""
    c = math.cos(THETA)
    outline = shapely.box(S_MIN * c, 0.0, S_MAX * c, WIDTH)
    bounds = outline.buffer(0.1, join_style="mitre").bounds
    dem = slope_dem(SlopeToPlain(THETA_DEG, bend_start=100.0, bend_end=101.0), bounds, 0.02)
    raw = dem_mesh(dem, outline, SizeSpec(2.0 * R / n)).raw
    np.testing.assert_allclose(raw.nodes[:, 2], -raw.nodes[:, 0] * math.tan(THETA), atol=1e-9)
    return build_mesh(raw)


MESHES = {"plane": plane_mesh, "dem": dem_given_mesh}


def unsgran_run(kind: str, n: int) -> dict:
    mesh = MESHES[kind](n)
    s = slope_coordinate(mesh.cell_centroid)
    sim = simulation(mesh, phi_bed_deg=PHI_DEG)
    sim.set_state(cap(s))
    xc0 = centre_of_mass(mesh, sim.q[:, H], s)
    volume0 = sim.volume()
    downslope = np.array([math.cos(THETA), 0.0, -math.sin(THETA)])
    upslope = []

    def record(sim):
        w = sim.q[:, H] * mesh.cell_area
        upslope.append(float(w[sim.global_velocity() @ downslope < 0.0].sum() / w.sum()))

    sim.run(np.linspace(0.1, T_END, 15), on_output=record)
    h = sim.q[:, H]
    wet = h > H_DRY
    return {
        "error": relative_error(xc0, centre_of_mass(mesh, h, s)),
        "upslope": max(upslope),
        "extent": (float(s[wet].min()), float(s[wet].max())),
        "volume": sim.volume() / volume0 - 1.0,
        "cells": mesh.n_cell,
        "steps": sim.steps,
        "wall": sim.wall_time,
    }


def check_run(kind: str, n: int, run: dict) -> None:
    """All of the material moves downslope and stays clear of the strip's ends."""
    assert run["upslope"] < UPSLOPE_LIMIT, (kind, n, run)
    lo, hi = run["extent"]
    assert S_MIN + 0.5 < lo and hi < S_MAX - 0.5, (kind, n, run)
    if "volume" in run:
        assert abs(run["volume"]) < 1e-12, (kind, n, run)


def check_no_worse(kind: str, n: int, run: dict, reference: dict) -> None:
    # The requirement: do not loosen MARGIN to make a failure pass; report it.
    assert abs(run["error"]) <= MARGIN * abs(reference["error"]), (
        f"{kind}, n = {n}: unsgran {run['error']:+.3%} worse than the Cartesian HLL {reference['error']:+.3%}"
    )


# -- tests --------------------------------------------------------------------------------


def test_exact_reference_is_far_from_the_start_and_the_cartesian_hll_converges():
    """The reference itself: the centre of mass travels three cap lengths, every part of
    the ridge moves downslope, and the Cartesian HLL error is first order (measured
    -1.81 / -0.86 / -0.43 %, fitted order 1.04)."""
    assert 0.5 * ACCELERATION * T_END**2 > 3.0 * R * 2.0 - 0.1
    assert 2.0 * H_CAP / R < 0.5 * (math.tan(THETA) - math.tan(PHI))  # wide margin to the hold
    runs = [cartesian_hll(n) for n in RESOLUTIONS]
    for n, run in zip(RESOLUTIONS, runs, strict=True):
        check_run("cartesian", n, run)
    errors = [run["error"] for run in runs]
    assert all(e < 0 for e in errors), errors  # the scheme's diffusion holds the mass back
    assert ORDER_RANGE[0] <= fitted_order(errors) <= ORDER_RANGE[1], errors


@pytest.mark.parametrize("kind", list(MESHES))
def test_coarsest_mesh_no_worse_than_cartesian_hll(kind):
    """n = 20 only (measured -0.56 % plane, -0.57 % dem, -1.81 % Cartesian)."""
    n = RESOLUTIONS[0]
    run, reference = unsgran_run(kind, n), cartesian_hll(n)
    check_run(kind, n, run)
    check_no_worse(kind, n, run, reference)


@pytest.mark.slow
@pytest.mark.parametrize("kind", list(MESHES))
def test_no_worse_than_cartesian_hll_and_first_order(kind):
    """n = 20, 40, 80: no worse than the Cartesian HLL at each, fitted order in [0.7, 1.3]
    (measured 0.93 plane, 0.98 dem)."""
    errors = []
    for n in RESOLUTIONS:
        run, reference = unsgran_run(kind, n), cartesian_hll(n)
        print(
            f"{kind} n={n}: unsgran {run['error']:+.4%}, Cartesian HLL {reference['error']:+.4%}, "
            f"{run['cells']} cells, {run['steps']} steps, {run['wall']:.1f} s"
        )
        check_run(kind, n, run)
        check_no_worse(kind, n, run, reference)
        errors.append(run["error"])
    order = fitted_order(errors)
    assert ORDER_RANGE[0] <= order <= ORDER_RANGE[1], f"{kind}: order {order:.3f}, errors {errors}"
