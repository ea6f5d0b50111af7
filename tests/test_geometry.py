"""Mesh builders: chute profiles, the paper's gmsh meshes, structured test meshes, the CLI."""

from __future__ import annotations

import argparse

import gmsh
import numpy as np
import pytest
from scipy.integrate import quad

from unsgran.geometry import (
    PAPER_OBELISK,
    PROFILES,
    ChuteProfile,
    flume,
    map_to_chute,
    plane,
    profile_for,
    rectangle,
    strip,
    structured_rectangle,
)
from unsgran.geometry._common import (
    min_angles_deg,
    signed_areas_xy,
    triangle_areas_3d,
    triangle_normals,
)
from unsgran.geometry.cli import register_cli
from unsgran.geometry.structured import PATTERNS
from unsgran.io.meshfile import read_mesh

COARSE = 0.03  # [m] edge length for the gmsh tests: ~1,000-5,000 triangles, fast


# --- helpers ---------------------------------------------------------------------------


def arclength_of(profile: ChuteProfile, x: np.ndarray) -> np.ndarray:
    """Invert X(s) by Newton's method (dX/ds = cos Θ > 0, so X is increasing)."""
    s = x / np.cos(profile.theta0)
    for _ in range(50):
        s = s - (profile.xz(s)[0] - x) / np.cos(profile.theta(s))
    return s


def boundary_edges_of(triangles: np.ndarray) -> set[tuple[int, int]]:
    """Edges used by exactly one triangle, as sorted node pairs."""
    edges = np.sort(np.concatenate([triangles[:, [k, (k + 1) % 3]] for k in range(3)]), axis=1)
    unique, count = np.unique(edges, axis=0, return_counts=True)
    return {tuple(e) for e in unique[count == 1]}


def directed_edges_of(triangles: np.ndarray) -> set[tuple[int, int]]:
    return {tuple(e) for k in range(3) for e in triangles[:, [k, (k + 1) % 3]]}


def assert_boundary_groups_cover_boundary(raw) -> None:
    """Every boundary edge is in exactly one group and runs with the domain on its left."""
    tagged = [tuple(sorted(e)) for e in raw.boundary_edges.tolist()]
    assert len(tagged) == len(set(tagged))
    assert set(tagged) == boundary_edges_of(raw.triangles)
    assert {tuple(e) for e in raw.boundary_edges.tolist()} <= directed_edges_of(raw.triangles)


def group_edges(raw, name: str) -> np.ndarray:
    return raw.boundary_edges[raw.boundary_tags == raw.boundary_names.index(name)]


# --- chute profiles --------------------------------------------------------------------


@pytest.mark.parametrize(
    "profile",
    [*PROFILES.values(), ChuteProfile(0.0, 1.0, 1.5), ChuteProfile(25.0, 0.7, 0.7)],
    ids=["I", "II", "flat", "kink"],
)
def test_profile_integrals_match_quadrature(profile: ChuteProfile) -> None:
    kinks = [profile.transition_start, profile.transition_end]
    s_values = np.concatenate([np.linspace(0.0, 2.2, 23), kinks, [1.01, 1.04, 0.9]])
    x, z = profile.xz(s_values)
    for s, xi, zi in zip(s_values, x, z, strict=True):
        points = [k for k in kinks if 0.0 < k < s] or None
        opts = dict(points=points, epsabs=1e-13, epsrel=1e-13, limit=200)
        x_ref = quad(lambda t: np.cos(profile.theta(t)), 0.0, s, **opts)[0]
        z_ref = -quad(lambda t: np.sin(profile.theta(t)), 0.0, s, **opts)[0]
        assert abs(xi - x_ref) < 1e-10 and abs(zi - z_ref) < 1e-10


def test_profile_theta_is_piecewise_linear() -> None:
    profile = PROFILES["I"]
    theta0 = np.radians(31.4)
    got = profile.theta(np.array([0.0, 1.0, 1.025, 1.05, 2.0]))
    np.testing.assert_allclose(got, [theta0, theta0, theta0 / 2, 0.0, 0.0], atol=1e-15)
    assert PROFILES["II"].theta(0.875) == pytest.approx(np.radians(20.0), abs=1e-15)


def test_profile_is_smooth_in_the_zero_slope_limit() -> None:
    # dΘ/ds -> 0: the closed form must tend to the straight line, not divide by zero.
    # To first order in Θ0: X = s, Z = -Θ0 (s on the slope + L(τ - τ²/2) in the transition).
    s = np.linspace(0.0, 2.2, 51)
    tau = np.clip((s - 1.0) / 0.5, 0.0, 1.0)
    for theta0_deg in (0.0, 1e-12, 1e-6):
        theta0 = np.radians(theta0_deg)
        x, z = ChuteProfile(theta0_deg, 1.0, 1.5).xz(s)
        np.testing.assert_allclose(x, s, rtol=0, atol=1e-15)
        z_first_order = -theta0 * (np.minimum(s, 1.0) + 0.5 * (tau - tau**2 / 2))
        np.testing.assert_allclose(z, z_first_order, rtol=0, atol=1e-17)


def test_profile_is_vectorised_and_validated() -> None:
    x, z = PROFILES["II"].xz(np.zeros((3, 4)))
    assert x.shape == z.shape == (3, 4)
    assert profile_for("IV") is PROFILES["II"] and profile_for("V") is PROFILES["I"]
    with pytest.raises(ValueError, match="VI"):
        profile_for("VI")
    with pytest.raises(ValueError):
        ChuteProfile(30.0, 1.0, 0.9)


# --- the paper's meshes ----------------------------------------------------------------


@pytest.fixture(scope="module")
def flume_i():
    return flume("I", size=0.02)


@pytest.fixture(scope="module")
def plane_ii_hole():
    return plane("II", size=COARSE, obelisk="hole")


@pytest.fixture(scope="module")
def plane_ii_bump():
    return plane("II", size=COARSE, obelisk="bump")


@pytest.fixture(scope="module")
def plane_i():
    return plane("I", size=COARSE)


CHUTES = [
    ("flume_i", "I", 0.1),
    ("plane_i", "I", 0.3),
    ("plane_ii_hole", "II", 0.3),
    ("plane_ii_bump", "II", 0.3),
]


@pytest.mark.parametrize("fixture, problem, half_width", CHUTES)
def test_chute_nodes_lie_on_the_bed_curve(request, fixture, problem, half_width) -> None:
    raw, profile = request.getfixturevalue(fixture), PROFILES[problem]
    s = arclength_of(profile, raw.nodes[:, 0])
    assert np.abs(profile.xz(s)[1] - raw.nodes[:, 2]).max() < 1e-12
    assert s.min() == pytest.approx(0.0, abs=1e-12) and s.max() == pytest.approx(2.2, abs=1e-12)
    assert np.abs(raw.nodes[:, 1]).max() == pytest.approx(half_width, abs=1e-12)


@pytest.mark.parametrize("fixture, problem, half_width", CHUTES)
def test_chute_cell_normals_have_the_profile_inclination(request, fixture, problem, half_width) -> None:
    raw, profile = request.getfixturevalue(fixture), PROFILES[problem]
    s = arclength_of(profile, raw.nodes[:, 0])[raw.triangles]
    n = triangle_normals(raw.nodes, raw.triangles)
    inclination = np.arctan2(n[:, 0], n[:, 2])
    on_slope = s.max(axis=1) < profile.transition_start
    on_runout = s.min(axis=1) > profile.transition_end
    assert on_slope.sum() > 100 and on_runout.sum() > 100
    assert np.abs(inclination[on_slope] - profile.theta0).max() < 1e-9
    assert np.abs(inclination[on_runout]).max() < 1e-9
    assert np.abs(n[on_slope | on_runout, 1]).max() < 1e-9  # no cross-slope tilt


@pytest.mark.parametrize("fixture, problem, half_width", CHUTES)
def test_chute_triangles_are_ccw_and_well_shaped(request, fixture, problem, half_width) -> None:
    raw = request.getfixturevalue(fixture)
    assert triangle_normals(raw.nodes, raw.triangles)[:, 2].min() > 0.0
    assert min_angles_deg(raw.nodes, raw.triangles).min() > 30.0
    assert raw.nodes.dtype == np.float64 and raw.triangles.dtype == np.int64
    assert len(np.unique(raw.triangles)) == len(raw.nodes)  # no unused nodes


def test_chute_area_is_the_parameter_area(flume_i, plane_i, plane_ii_bump) -> None:
    # Arclength meshing preserves area; only the chords across the curved transition
    # are a little short.
    for raw, width in ((flume_i, 0.2), (plane_i, 0.6), (plane_ii_bump, 0.6)):
        area = triangle_areas_3d(raw.nodes, raw.triangles).sum()
        assert area == pytest.approx(2.2 * width, rel=1e-3)
        assert area <= 2.2 * width


def test_chute_boundary_groups(flume_i, plane_ii_hole, plane_ii_bump) -> None:
    assert flume_i.boundary_names == ("upslope", "downslope", "side")
    assert plane_ii_bump.boundary_names == ("upslope", "downslope", "side")
    assert plane_ii_hole.boundary_names == ("upslope", "downslope", "side", "obelisk")
    for raw in (flume_i, plane_ii_hole, plane_ii_bump):
        assert_boundary_groups_cover_boundary(raw)
    x_end = PROFILES["I"].xz(2.2)[0]
    np.testing.assert_allclose(flume_i.nodes[group_edges(flume_i, "upslope"), 0], 0.0, atol=1e-15)
    np.testing.assert_allclose(flume_i.nodes[group_edges(flume_i, "downslope"), 0], x_end)
    np.testing.assert_allclose(np.abs(flume_i.nodes[group_edges(flume_i, "side"), 1]), 0.1)


def test_obelisk_hole_has_the_ground_face_perimeter(plane_ii_hole) -> None:
    raw = plane_ii_hole
    edges = group_edges(raw, "obelisk")
    lengths = np.linalg.norm(raw.nodes[edges[:, 1]] - raw.nodes[edges[:, 0]], axis=1)
    assert PAPER_OBELISK.ground_perimeter == pytest.approx(0.28, abs=1e-15)
    assert lengths.sum() == pytest.approx(0.28, abs=1e-9)
    area = triangle_areas_3d(raw.nodes, raw.triangles).sum()
    assert area == pytest.approx(2.2 * 0.6 - 0.07**2, rel=1e-3)


def test_obelisk_bump_offset(plane_ii_bump) -> None:
    raw = plane_ii_bump
    offset = raw.node_data["bed_offset"]
    assert offset.shape == (len(raw.nodes),) and offset.dtype == np.float64
    assert offset.max() == 0.6 and offset.min() == 0.0
    s = arclength_of(PROFILES["II"], raw.nodes[:, 0])
    y = raw.nodes[:, 1]
    g = PAPER_OBELISK.ground
    outside = (s < g[0]) | (s > g[1]) | (y < g[2]) | (y > g[3])
    assert np.all(offset[outside] == 0.0)
    # Face edges are mesh edges, so every triangle lies on one planar face and the
    # linear interpolation of the node values is the frustum itself.
    centroid = PAPER_OBELISK.height_above(s[raw.triangles].mean(1), y[raw.triangles].mean(1))
    np.testing.assert_allclose(offset[raw.triangles].mean(1), centroid, atol=1e-12)
    # Refined over the footprint.
    inside = ~outside[raw.triangles].any(axis=1)
    mean_edge = np.sqrt(triangle_areas_3d(raw.nodes, raw.triangles[inside]).mean() * 4 / 3**0.5)
    assert mean_edge < 0.5 * COARSE


def test_gmsh_meshes_are_deterministic() -> None:
    first, second = plane("II", size=0.05, obelisk="bump"), plane("II", size=0.05, obelisk="bump")
    for name in ("nodes", "triangles", "boundary_edges", "boundary_tags"):
        np.testing.assert_array_equal(getattr(first, name), getattr(second, name))
    np.testing.assert_array_equal(first.node_data["bed_offset"], second.node_data["bed_offset"])


def test_gmsh_is_finalised_also_on_error(monkeypatch) -> None:
    rectangle(1.0, 1.0, 0.2)
    assert not gmsh.isInitialized()

    def broken_generate(dim: int) -> None:
        raise RuntimeError("meshing failed")

    monkeypatch.setattr(gmsh.model.mesh, "generate", broken_generate)
    with pytest.raises(RuntimeError, match="meshing failed"):
        flume(size=0.1)
    assert not gmsh.isInitialized()


def test_a_running_gmsh_session_is_left_alone() -> None:
    gmsh.initialize(readConfigFiles=False, interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add("theirs")
        gmsh.option.setNumber("Mesh.Algorithm", 5)
        rectangle(1.0, 1.0, 0.2)
        assert gmsh.isInitialized()
        assert gmsh.model.getCurrent() == "theirs"
        assert gmsh.option.getNumber("Mesh.Algorithm") == 5
    finally:
        gmsh.finalize()


def test_bad_arguments_are_rejected() -> None:
    with pytest.raises(ValueError, match="obelisk"):
        plane(obelisk="tower")
    with pytest.raises(ValueError, match="size"):
        flume(size=0.0)


def test_rectangle_on_a_tilted_plane() -> None:
    raw = rectangle(2.0, 1.0, 0.1, x0=1.0, y0=-0.5, slope_deg=30.0)
    assert raw.boundary_names == ("west", "east", "south", "north")
    assert_boundary_groups_cover_boundary(raw)
    np.testing.assert_allclose(raw.nodes[:, 2], -raw.nodes[:, 0] * np.tan(np.radians(30.0)))
    assert raw.nodes[:, 0].min() == 1.0 and raw.nodes[:, 0].max() == 3.0
    assert triangle_normals(raw.nodes, raw.triangles)[:, 2].min() > 0.0
    area = triangle_areas_3d(raw.nodes, raw.triangles).sum()
    assert area == pytest.approx(2.0 / np.cos(np.radians(30.0)), rel=1e-12)
    np.testing.assert_allclose(raw.nodes[group_edges(raw, "west"), 0], 1.0)
    np.testing.assert_allclose(raw.nodes[group_edges(raw, "north"), 1], 0.5)


@pytest.mark.parametrize(
    "build",
    [lambda: flume("I"), lambda: plane("I")],
    ids=["flume", "plane"],
)
def test_default_sizes_give_paper_resolution(build) -> None:
    # The paper's 400 × 100 cells, halved into triangles: 80,000 ± 15 %.
    assert len(build().triangles) == pytest.approx(80_000, rel=0.15)


# --- structured meshes -----------------------------------------------------------------


@pytest.mark.parametrize("pattern", PATTERNS)
def test_structured_rectangle(pattern: str) -> None:
    nx, ny, lx, ly = 6, 4, 3.0, 1.0
    raw = structured_rectangle(nx, ny, lx, ly, x0=-1.0, y0=2.0, pattern=pattern)
    crossed = pattern == "crossed"
    assert len(raw.nodes) == (nx + 1) * (ny + 1) + (nx * ny if crossed else 0)
    assert len(raw.triangles) == (4 if crossed else 2) * nx * ny
    areas = signed_areas_xy(raw.nodes, raw.triangles)
    assert areas.min() > 0.0 and areas.sum() == pytest.approx(lx * ly, rel=1e-14)
    assert raw.boundary_names == ("west", "east", "south", "north")
    assert np.bincount(raw.boundary_tags).tolist() == [ny, ny, nx, nx]
    assert_boundary_groups_cover_boundary(raw)
    np.testing.assert_allclose(raw.nodes[group_edges(raw, "east"), 0], 2.0)
    np.testing.assert_allclose(raw.nodes[group_edges(raw, "south"), 1], 2.0)


def test_structured_patterns_differ() -> None:
    diagonal = structured_rectangle(2, 2, 1.0, 1.0, pattern="diagonal").triangles
    alternating = structured_rectangle(2, 2, 1.0, 1.0, pattern="alternating").triangles
    assert not np.array_equal(np.sort(diagonal, axis=1), np.sort(alternating, axis=1))
    with pytest.raises(ValueError, match="pattern"):
        structured_rectangle(2, 2, 1.0, 1.0, pattern="random")


def test_structured_elevation_and_chute_mapping() -> None:
    raw = structured_rectangle(4, 2, 1.0, 1.0, z=lambda x, y: x + 2 * y)
    np.testing.assert_allclose(raw.nodes[:, 2], raw.nodes[:, 0] + 2 * raw.nodes[:, 1])
    chute = map_to_chute(structured_rectangle(220, 4, 2.2, 0.2, y0=-0.1), PROFILES["I"])
    assert triangle_normals(chute.nodes, chute.triangles)[:, 2].min() > 0.0
    assert triangle_areas_3d(chute.nodes, chute.triangles).sum() == pytest.approx(0.44, rel=1e-4)


def test_jittered_strip_stays_valid_and_reproducible() -> None:
    raw = strip(5.0, 0.1, 100, n_across=2, jitter=0.25, seed=3)
    plain = strip(5.0, 0.1, 100, n_across=2)
    assert raw.nodes[:, 0].min() == 0.0 and raw.nodes[:, 0].max() == 5.0
    assert np.abs(raw.nodes[:, 1]).max() == pytest.approx(0.05)
    assert signed_areas_xy(raw.nodes, raw.triangles).min() > 0.0
    assert min_angles_deg(raw.nodes, raw.triangles).min() > 15.0
    assert signed_areas_xy(raw.nodes, raw.triangles).sum() == pytest.approx(0.5, rel=1e-12)
    moved = np.any(raw.nodes != plain.nodes, axis=1)
    on_boundary = np.zeros(len(raw.nodes), bool)
    on_boundary[raw.boundary_edges.ravel()] = True
    assert moved.sum() > 90 and not np.any(moved & on_boundary)
    np.testing.assert_array_equal(raw.nodes, strip(5.0, 0.1, 100, jitter=0.25, seed=3).nodes)
    assert not np.array_equal(raw.nodes, strip(5.0, 0.1, 100, jitter=0.25, seed=4).nodes)
    with pytest.raises(ValueError, match="jitter"):
        strip(1.0, 0.1, 10, jitter=0.5)


# --- CLI -------------------------------------------------------------------------------


def run_cli(*argv: str) -> int:
    parser = argparse.ArgumentParser(prog="unsgran")
    register_cli(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(list(argv))
    return args.func(args)


def test_cli_writes_the_mesh_and_reports_it(tmp_path, capsys) -> None:
    out = tmp_path / "rect.msh"
    assert run_cli("mesh", "rectangle", "--lx", "1", "--ly", "0.5", "--size", "0.1", "-o", str(out)) == 0
    printed = capsys.readouterr().out
    raw = read_mesh(out)
    assert f"{len(raw.nodes)} nodes, {len(raw.triangles)} triangles" in printed
    assert "min angle" in printed
    out = tmp_path / "plane.msh"
    assert (
        run_cli(
            "mesh",
            "plane",
            "--problem",
            "II",
            "--obelisk",
            "bump",
            "--size",
            "0.08",
            "-o",
            str(out),
        )
        == 0
    )
    assert "bed_offset" in read_mesh(out).node_data


def test_cli_rejects_options_that_do_not_apply(tmp_path, capsys) -> None:
    out = str(tmp_path / "x.msh")
    assert run_cli("mesh", "flume", "--obelisk", "hole", "-o", out) == 1
    assert run_cli("mesh", "rectangle", "--lx", "1", "-o", out) == 1
    err = capsys.readouterr().err
    assert "--obelisk" in err and "--ly, --size" in err
    with pytest.raises(SystemExit):
        run_cli("mesh", "dem", "-o", out)
