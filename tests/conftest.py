"""Shared mesh builders and helpers of the verification tests (tests/test_verification_*.py).

Meshes that several tests reuse are built once per session. The helpers turn 2-D cell
fields of thin strips into 1-D profiles for comparison with the exact solutions of
:mod:`unsgran.exact`.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from unsgran.geometry import ChuteProfile, map_to_chute, rectangle, strip
from unsgran.mesh import Mesh, RawMesh, build_mesh
from unsgran.physics.model import Model, SavageHutter
from unsgran.solver import Numerics, Simulation

G = 9.81
SCHEMES = ("wave-propagation", "fractional-step")


# -- 1-D profiles -----------------------------------------------------------------------


def binned_profile(
    x: np.ndarray, values: np.ndarray, weights: np.ndarray, n_bins: int, length: float
) -> tuple[np.ndarray, np.ndarray]:
    """Weighted averages of ``values`` over ``n_bins`` equal bins of [0, length] by x.

    Returns the bin centres and the averages (weights: cell areas, so the average is the
    volume per bin area). Empty bins raise: choose bins no finer than the cells.
    """
    b = np.clip((x / (length / n_bins)).astype(np.int64), 0, n_bins - 1)
    w = np.bincount(b, weights, n_bins)
    if (w == 0).any():
        raise ValueError("empty bins: use fewer bins than cells along the strip")
    return (np.arange(n_bins) + 0.5) * length / n_bins, np.bincount(b, values * weights, n_bins) / w


def exact_bin_means(exact, n_bins: int, length: float, samples: int = 64) -> np.ndarray:
    """Mean of the exact profile ``exact(x)`` over each bin (midpoint rule, ``samples`` per
    bin), so cell averages are compared with averages, not with point values."""
    x = (np.arange(n_bins * samples) + 0.5) * length / (n_bins * samples)
    return np.asarray(exact(x)).reshape(n_bins, samples).mean(axis=1)


def relative_l1(numerical: np.ndarray, exact: np.ndarray) -> float:
    """sum |h - h_exact| / sum h_exact over equal bins."""
    return float(np.abs(numerical - exact).sum() / np.abs(exact).sum())


def observed_orders(errors: list[float]) -> np.ndarray:
    """log2 of successive error ratios under halving of the cell size."""
    e = np.asarray(errors)
    return np.log2(e[:-1] / e[1:])


# -- meshes ---------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class SlopeStrip:
    """A strip bent onto a chute profile, with the arclength s [m] of every cell."""

    mesh: Mesh
    s: np.ndarray  # arclength of each cell centroid (mean of its nodes' s) [m]
    length: float  # arclength of the strip [m]


def chute_strip(length: float, n_along: int, profile: ChuteProfile, width: float = 0.05) -> SlopeStrip:
    """A strip of ``n_along`` x 1 quads (2 triangles each) in (s, y), mapped onto ``profile``.

    The cell arclength is the mean of its nodes' s: the mapping keeps arclength along the
    bed, so this is the centroid's position along the chute.
    """
    flat = strip(length, width, n_along, n_across=1)
    s_node = flat.nodes[:, 0].copy()
    mesh = build_mesh(map_to_chute(flat, profile))
    return SlopeStrip(mesh, s_node[mesh.triangles].mean(axis=1), length)


def uniform_slope(theta_deg: float, length: float) -> ChuteProfile:
    """A profile that is one straight slope over [0, length] (its transition lies beyond)."""
    return ChuteProfile(theta_deg, 2.0 * length, 2.0 * length)


def with_bed_offset(raw: RawMesh, offset: np.ndarray) -> RawMesh:
    return dataclasses.replace(raw, node_data={**raw.node_data, "bed_offset": offset})


@pytest.fixture(scope="session")
def gmsh_slope_raw() -> RawMesh:
    """Unstructured gmsh rectangle 2 m x 1 m on a 30-degree slope, ~1,900 triangles (raw)."""
    return rectangle(2.0, 1.0, 0.05, slope_deg=30.0)


@pytest.fixture(scope="session")
def gmsh_slope(gmsh_slope_raw) -> Mesh:
    """:func:`gmsh_slope_raw` in gmsh's numbering."""
    return build_mesh(gmsh_slope_raw)


@pytest.fixture(scope="session")
def gmsh_slope_hilbert(gmsh_slope_raw) -> Mesh:
    """:func:`gmsh_slope_raw` renumbered along a Hilbert curve, as case runs hold their
    meshes (``[mesh] reorder``, the default)."""
    return build_mesh(gmsh_slope_raw, reorder=True)


@pytest.fixture(scope="session")
def gmsh_flat_square_raw() -> RawMesh:
    """Unstructured gmsh unit square, flat, ~1,500 triangles (raw, to add node data)."""
    return rectangle(1.0, 1.0, 0.04)


# -- runs ---------------------------------------------------------------------------


def simulation(
    mesh: Mesh,
    phi_bed_deg: float = 0.0,
    scheme: str = "wave-propagation",
    riemann: str = "hllc",
    boundaries: dict[str, str] | None = None,
    **numerics,
) -> Simulation:
    """A Simulation with a hydrostatic (k = 1) Savage-Hutter material, g = 9.81."""
    material = SavageHutter(phi_bed_deg=phi_bed_deg, phi_int_deg=max(phi_bed_deg, 30.0))
    return Simulation(
        mesh,
        Model(material, gravity=G),
        Numerics(scheme=scheme, riemann=riemann, **numerics),
        boundaries=boundaries or {},
    )


def earth_pressure_laws(blend_rate: float) -> list:
    """The earth-pressure laws an at-rest or release test runs with, as pytest parameters
    (earth_pressure, earth_pressure_rate): hydrostatic, Savage-Hutter with the sharp
    active/passive switch, and Savage-Hutter blended at ``blend_rate`` [1/s]."""
    return [
        pytest.param("hydrostatic", 0.0, id="hydrostatic"),
        pytest.param("savage-hutter", 0.0, id="savage-hutter-sharp"),
        pytest.param("savage-hutter", blend_rate, id="savage-hutter-rate"),
    ]


def sh_simulation(
    mesh: Mesh, earth_pressure: str, rate: float, phi_bed_deg: float, order: int = 1
) -> Simulation:
    """A Simulation (wave propagation, no boundaries given) with a Savage-Hutter material,
    phi_int = 35 deg and the given earth-pressure law and blend rate [1/s], g = 9.81."""
    material = SavageHutter(
        phi_bed_deg=phi_bed_deg, phi_int_deg=35.0, earth_pressure=earth_pressure, earth_pressure_rate=rate
    )
    return Simulation(mesh, Model(material, gravity=G), Numerics(order=order), {})


def centre_of_mass(mesh: Mesh, h: np.ndarray, coordinate: np.ndarray) -> float:
    """Volume-weighted mean of a per-cell coordinate."""
    w = h * mesh.cell_area
    return float(w @ coordinate / w.sum())
