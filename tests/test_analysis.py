"""`unsgran analyse`: runout, travel angles, areas, volumes and profiles of synthetic results
whose answers are computed by hand.

The terrain: a 30° slope falling towards +x down to x = 250 m, flat beyond, meshed with
5 m squares split in two (x 0..400 m, y -50..50 m). The "run": a block 50 m x 40 m, 2 m
thick, slides from x 20..70 m (t = 0) to 270..320 m (t = 10 s) in steps of 25 m, at 5 m/s.
"""

from __future__ import annotations

import csv
import dataclasses
import math

import numpy as np
import pytest
import shapely
from terrain_support import UTM32, write_polygons

from unsgran.analysis.metrics import analyse, com_path, travel_angle_deg
from unsgran.analysis.path import path_from_track, stations
from unsgran.analysis.run import read_run
from unsgran.cli import main
from unsgran.errors import CaseError
from unsgran.io.ugrid import build_dataset, write_result

D, THETA, BEND = 5.0, math.radians(30.0), 250.0
TAN = math.tan(THETA)


def terrain_mesh():
    xs, ys = np.arange(0.0, 400.0 + D / 2, D), np.arange(-50.0, 50.0 + D / 2, D)
    xx, yy = np.meshgrid(xs, ys, indexing="ij")
    nodes = np.column_stack([xx.ravel(), yy.ravel(), -TAN * np.minimum(xx.ravel(), BEND)])
    ny = len(ys)
    tris = []
    for i in range(len(xs) - 1):
        for j in range(ny - 1):
            a, b, c, d = i * ny + j, (i + 1) * ny + j, (i + 1) * ny + j + 1, i * ny + j + 1
            tris += [(a, b, c), (a, c, d)]
    return nodes, np.array(tris)


def block_run(path, final_start: float = 270.0, density: float = 2000.0, physics: str = ""):
    """Write the sliding block's result.nc; the last block starts at ``final_start`` [m];
    ``physics``: lines of the case's [physics] table."""
    nodes, tris = terrain_mesh()
    c = nodes[tris].mean(axis=1)
    starts = np.linspace(20.0, final_start, 11)
    h = np.array(
        [np.where((c[:, 0] > x0) & (c[:, 0] < x0 + 50) & (np.abs(c[:, 1]) < 20), 2.0, 0.0) for x0 in starts]
    )
    speed = np.where(h > 0, 5.0, 0.0)
    speed[0] = speed[-1] = 0.0
    velocity = np.zeros((*h.shape, 3))
    velocity[..., 0] = speed
    ds = build_dataset(
        nodes=nodes,
        triangles=tris,
        face_centroids=c,
        bed_elevation=nodes[:, 2],
        times=np.arange(11.0),
        h=h,
        velocity=velocity,
        h_max=h.max(axis=0),
        speed_max=speed.max(axis=0),
        volume=np.zeros(11),
        crs_wkt=UTM32,
        attrs={"case": f"[material]\ndensity = {density}\n[physics]\n{physics}"},
    )
    path.parent.mkdir(parents=True, exist_ok=True)
    return write_result(ds, path)


def expected(final_start: float = 270.0) -> dict[str, float]:
    """The hand-computed answers for the block run along the x axis."""
    front, top_x = final_start + 50.0, 20.0 + D / 3  # the top: the highest release centroid
    z = lambda x: -TAN * min(x, BEND)  # noqa: E731
    com0, com1 = 45.0, final_start + 25.0
    return {
        "runout_x": front,
        "runout_length": front - top_x,
        "alpha": math.degrees(math.atan((z(top_x) - z(front)) / (front - top_x))),
        "com_angle": math.degrees(math.atan((z(com0) - z(com1)) / (com1 - com0))),
        "com_travel": com1 - com0,
        "area": (front - 20.0) * 40.0,
        "release": 2.0 * 50 * 40 / math.cos(THETA),
        "deposit": 2.0 * 50 * 40 / (math.cos(THETA) if final_start + 50 <= BEND else 1.0),
    }


def test_runout_angles_area_and_volumes_along_a_straight_path(tmp_path):
    run = read_run(block_run(tmp_path / "result.nc"))
    line = shapely.LineString([(0, 0), (400, 0)])
    a = analyse(run, line, threshold=0.1)
    e = expected()
    assert a.runout_s_m == pytest.approx(e["runout_x"], abs=1e-9)
    assert a.runout_xyz == pytest.approx((320.0, 0.0, -TAN * BEND), abs=1e-9)
    assert a.runout_length_m == pytest.approx(e["runout_length"], abs=1e-9)
    assert a.alpha_deg == pytest.approx(e["alpha"], abs=1e-9)
    assert a.alpha_deg < 30.0  # the runout on the flat lowers α below the slope angle
    assert a.com_angle_deg == pytest.approx(e["com_angle"], abs=1e-9)
    assert a.com_end_s_m - a.com_start_s_m == pytest.approx(e["com_travel"], abs=1e-9)
    assert a.affected_area_m2 == pytest.approx(e["area"], rel=1e-12)
    assert a.release_volume_m3 == pytest.approx(e["release"], rel=1e-12)
    assert a.deposit_volume_m3 == pytest.approx(e["deposit"], rel=1e-12)
    assert a.max_speed_ms == 5.0 and a.max_pressure_kpa == pytest.approx(1e-3 * 2000.0 * 25.0, rel=1e-12)
    p = a.profile
    on = (p.s > 25) & (p.s < 315)
    assert np.all(p.thickness[on] == 2.0) and np.all(p.thickness[p.s > 330] == 0.0)
    np.testing.assert_allclose(p.z, -TAN * np.minimum(p.s, BEND), atol=1e-9)


def test_the_energy_height_takes_the_runs_gravity(tmp_path):
    """The run's [physics] gravity, else the case default (9.81 m/s^2), is the g of the
    profile's energy height v^2 / 2g."""
    line = shapely.LineString([(0, 0), (400, 0)])
    for physics, g in (("", 9.81), ("gravity = 3.71\n", 3.71)):
        run = read_run(block_run(tmp_path / f"g{g}" / "result.nc", physics=physics))
        assert run.gravity == g and analyse(run, line, threshold=0.1).gravity_m_s2 == g


def test_the_centre_of_mass_path_gives_the_same_answers(tmp_path):
    run = read_run(block_run(tmp_path / "result.nc"))
    line = com_path(run)
    coords = np.asarray(line.coords)
    assert np.allclose(coords[:, 1], 0.0, atol=1e-9)  # the track of a symmetric block: the x axis
    assert coords[0, 0] < 20.0 and coords[-1, 0] > 320.0  # extended past the release and the front
    a, e = analyse(run, None, threshold=0.1), expected()
    assert a.path_source == "centre-of-mass track"
    assert a.runout_length_m == pytest.approx(e["runout_length"], abs=1e-9)
    assert a.alpha_deg == pytest.approx(e["alpha"], abs=1e-9)
    assert a.com_angle_deg == pytest.approx(e["com_angle"], abs=1e-9)


def test_a_run_fed_through_an_inflow_starts_at_its_first_output_with_material(tmp_path):
    """Nothing at t = 0 but an inflow volume: the release top and the first centre of mass
    are those of the first output that holds material (the block at x 45..95 m)."""
    run = read_run(block_run(tmp_path / "result.nc"))
    h = run.h.copy()
    h[0] = 0.0
    volume = float(h[1] @ run.true_area)
    fed = dataclasses.replace(run, h=h, inflow=volume)
    a = analyse(fed, shapely.LineString([(0, 0), (400, 0)]), threshold=0.1)
    top_x, front = 45.0 + D / 3, 320.0
    assert a.runout_length_m == pytest.approx(front - top_x, abs=1e-9)
    assert a.com_end_s_m - a.com_start_s_m == pytest.approx(270.0 - 45.0, abs=1e-9)
    assert a.release_volume_m3 == 0.0 and a.row()["inflow_volume_m3"] == volume
    with pytest.raises(CaseError, match="holds no material at t = 0 s"):
        analyse(dataclasses.replace(fed, inflow=0.0), None, threshold=0.1)  # not fed: a lost release


def test_path_from_track_drops_jitter_and_refuses_a_mass_at_rest():
    track = np.array([[0.0, 0.0], [0.01, 0.0], [10.0, 0.0], [20.0, 10.0], [np.nan, np.nan]])
    line = path_from_track(track, extend=5.0, tolerance=1.0)
    assert np.allclose(
        np.asarray(line.coords), [[-5, 0], [0, 0], [10, 0], [20, 10], [20 + 5 / 2**0.5, 10 + 5 / 2**0.5]]
    )
    assert stations(line, np.array([[10.0, -3.0]]))[0] == pytest.approx(15.0)
    with pytest.raises(CaseError, match="did not move"):
        path_from_track(np.zeros((4, 2)), extend=5.0, tolerance=1.0)
    assert travel_angle_deg(1.0, 1.0) == pytest.approx(45.0) and math.isnan(travel_angle_deg(1.0, 0.0))


def test_analyse_command_writes_the_table_and_compares_runs(tmp_path, capsys):
    first = block_run(tmp_path / "long" / "result.nc")
    second = block_run(tmp_path / "short" / "result.nc", final_start=195.0)
    write_polygons(tmp_path / "thalweg.geojson", [shapely.LineString([(0, 0), (400, 0)])])
    out = tmp_path / "report"
    args = ["analyse", str(first), "--path", str(tmp_path / "thalweg.geojson"), "--threshold", "0.1"]
    assert main([*args, "--compare", str(second), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "| | long | short |" in printed and "travel angle α [°]" in printed
    rows = list(csv.DictReader((out / "analysis.csv").open()))
    assert [r["run"] for r in rows] == ["long", "short"]
    for row, start in zip(rows, (270.0, 195.0), strict=True):
        e = expected(start)
        assert float(row["runout_length_m"]) == pytest.approx(e["runout_length"], rel=1e-5)
        assert float(row["alpha_deg"]) == pytest.approx(e["alpha"], rel=1e-5)
        assert float(row["deposit_volume_m3"]) == pytest.approx(e["deposit"], rel=1e-5)
    profile = np.genfromtxt(out / "profile_long.csv", delimiter=",", names=True)
    assert (
        profile["peak_thickness_m"][(profile["station_m"] > 100) & (profile["station_m"] < 200)].min() == 2.0
    )
    for name in ("analysis.md", "path.geojson", "profile.png", "map_long.png", "map_short.png"):
        assert (out / name).stat().st_size > 200, name
    write_polygons(tmp_path / "short.geojson", [shapely.LineString([(30, 0), (300, 0)])])
    assert main(["analyse", str(first), "--path", str(tmp_path / "short.geojson"), "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert "the runout point lies at the end of the path (station 270.0 m)" in err
    assert "the release top lies before the start of the path" in err
    assert main([*args[:2], "--threshold", "3", "--out", str(out)]) == 2
    assert "no face reached h_max >= 3 m" in capsys.readouterr().err
    write_polygons(tmp_path / "area.geojson", [shapely.box(0, -1, 400, 1)])
    assert main(["analyse", str(first), "--path", str(tmp_path / "area.geojson")]) == 2
    assert "the path is a polygon" in capsys.readouterr().err
