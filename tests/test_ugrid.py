"""The result file: UGRID layout, round trips through xarray, xugrid and VTK, atomic writes."""

from __future__ import annotations

import os
from pathlib import Path

import netCDF4
import numpy as np
import pytest
import xarray as xr

from unsgran.io.atomic import atomic_path, temporary_path_for, write_text_atomic
from unsgran.io.ugrid import build_dataset, read_result, write_result

N_TIME = 3
WKT = (
    'PROJCS["ETRS89 / UTM zone 32N",GEOGCS["ETRS89",DATUM["European_Terrestrial_Reference_'
    'System_1989",SPHEROID["GRS 1980",6378137,298.257222101]],PRIMEM["Greenwich",0],'
    'UNIT["degree",0.0174532925199433]],PROJECTION["Transverse_Mercator"],'
    'PARAMETER["central_meridian",9],PARAMETER["scale_factor",0.9996],'
    'PARAMETER["false_easting",500000],UNIT["metre",1],AUTHORITY["EPSG","25832"]]'
)


def tiny_mesh() -> tuple[np.ndarray, np.ndarray]:
    """A 2 m x 2 m tilted square cut into 8 triangles (9 nodes)."""
    gx, gy = np.meshgrid(np.arange(3.0), np.arange(3.0), indexing="xy")
    nodes = np.column_stack([gx.ravel(), gy.ravel(), -0.5 * gx.ravel()])
    triangles = []
    for j in range(2):
        for i in range(2):
            a, b, c, d = 3 * j + i, 3 * j + i + 1, 3 * (j + 1) + i + 1, 3 * (j + 1) + i
            triangles += [[a, b, c], [a, c, d]]
    return nodes, np.array(triangles, dtype=np.int64)


def tiny_inputs(**overrides) -> dict:
    nodes, triangles = tiny_mesh()
    n_face = len(triangles)
    rng = np.random.default_rng(42)
    h = rng.uniform(0.0, 0.3, (N_TIME, n_face))
    velocity = rng.normal(0.0, 1.0, (N_TIME, n_face, 3))
    inputs = dict(
        nodes=nodes,
        triangles=triangles,
        face_centroids=nodes[triangles].mean(axis=1),
        bed_elevation=nodes[:, 2] + 0.01,
        times=np.array([0.0, 0.5, 1.25]),
        h=h,
        velocity=velocity,
        h_max=h.max(axis=0),
        speed_max=np.linalg.norm(velocity, axis=2).max(axis=0),
        volume=np.array([1.0, 1.0, 0.9]),
        attrs={"case": 'name = "tiny"\n[material]\nphi_bed_deg = 30.0\n', "steps": 17},
    )
    inputs.update(overrides)
    return inputs


@pytest.fixture
def result_file(tmp_path: Path) -> tuple[Path, dict]:
    inputs = tiny_inputs(
        extra_face_vars={
            "pore_pressure_ratio": (np.full((N_TIME, 8), 0.4), "1", "basal pore pressure ratio")
        },
        extra_time_vars={"outflow_volume": (np.array([0.0, 0.0, 0.1]), "m3", "volume out")},
        attrs={"case": "a = 1\n", "steps": 17, "solver_wall_time_s": 0.25, "converged": True},
    )
    path = tmp_path / "result.nc"
    write_result(build_dataset(**inputs), path)
    return path, inputs


def spatial_variables(ds: xr.Dataset) -> list[str]:
    """Data variables defined on the mesh (not topology, not time series)."""
    mesh_dims = {"mesh2d_nFaces", "mesh2d_nNodes"}
    return [
        str(name)
        for name, var in ds.data_vars.items()
        if mesh_dims & set(var.dims) and name != "mesh2d_face_nodes"
    ]


def test_round_trip_with_default_xarray_decoding(result_file):
    path, inputs = result_file
    with xr.open_dataset(path) as ds:
        # default decoding: datetime64 = the reference (the Unix epoch by default) + seconds
        assert np.issubdtype(ds["time"].dtype, np.datetime64)
        seconds = (ds["time"].values - np.datetime64("1970-01-01T00:00:00")) / np.timedelta64(1, "s")
        np.testing.assert_array_equal(seconds, inputs["times"])
        # (time, face) fields are float32: the inputs rounded once
        assert ds["h"].dtype == np.float32 and ds["speed"].dtype == np.float32
        np.testing.assert_array_equal(ds["h"].values, inputs["h"].astype(np.float32))
        for k, axis in enumerate("xyz"):
            np.testing.assert_array_equal(
                ds[f"velocity_{axis}"].values, inputs["velocity"][:, :, k].astype(np.float32)
            )
        np.testing.assert_allclose(ds["speed"].values, np.linalg.norm(inputs["velocity"], axis=2), rtol=1e-7)
        np.testing.assert_array_equal(ds["h_max"].values, inputs["h_max"])
        np.testing.assert_array_equal(ds["speed_max"].values, inputs["speed_max"])
        np.testing.assert_array_equal(ds["volume"].values, inputs["volume"])
        np.testing.assert_array_equal(ds["bed_elevation"].values, inputs["bed_elevation"])
        np.testing.assert_array_equal(ds["mesh2d_node_x"].values, inputs["nodes"][:, 0])
        np.testing.assert_array_equal(ds["mesh2d_node_y"].values, inputs["nodes"][:, 1])
        np.testing.assert_array_equal(ds["mesh2d_node_z"].values, inputs["nodes"][:, 2])
        np.testing.assert_array_equal(ds["mesh2d_face_z"].values, inputs["face_centroids"][:, 2])
        np.testing.assert_array_equal(ds["pore_pressure_ratio"].values, np.float32(0.4))
        np.testing.assert_array_equal(ds["outflow_volume"].values, [0.0, 0.0, 0.1])

        faces = ds["mesh2d_face_nodes"]
        assert faces.dtype == np.int32
        assert faces.attrs["start_index"] == 0
        assert faces.attrs["cf_role"] == "face_node_connectivity"
        np.testing.assert_array_equal(faces.values, inputs["triangles"])

        topology = ds["mesh2d"]
        assert topology.dtype == np.int32
        assert topology.attrs["cf_role"] == "mesh_topology"
        assert topology.attrs["topology_dimension"] == 2
        assert topology.attrs["node_coordinates"] == "mesh2d_node_x mesh2d_node_y"
        assert topology.attrs["face_coordinates"] == "mesh2d_face_x mesh2d_face_y"
        assert topology.attrs["face_node_connectivity"] == "mesh2d_face_nodes"

        assert ds.attrs["Conventions"] == "CF-1.11 UGRID-1.0"
        assert ds.attrs["source"].startswith("unsgran ")
        assert ds.attrs["title"] and ds.attrs["history"]
        assert ds.attrs["case"] == "a = 1\n"
        assert ds.attrs["steps"] == 17
        assert ds.attrs["solver_wall_time_s"] == 0.25
        assert ds.attrs["converged"] == 1  # no boolean attributes in NetCDF


def test_time_is_seconds_since_the_reference_in_mdal_spelling(result_file):
    path, inputs = result_file
    with netCDF4.Dataset(path) as nc:
        time = nc.variables["time"]
        assert time.units == "seconds since 1970-01-01 00:00:00"  # space, no "T"/"Z": MDAL
        assert time.calendar == "standard" and time.standard_name == "time" and time.axis == "T"
        assert time.dtype == np.float64
    ds = read_result(path)  # unsgran's own readers: float seconds from the release
    assert ds["time"].dtype == np.float64
    np.testing.assert_array_equal(ds["time"].values, inputs["times"])
    with xr.open_dataset(path, decode_timedelta=True, decode_times=False) as raw:
        assert raw["time"].dtype == np.float64


@pytest.mark.parametrize(
    ("reference", "units", "first"),
    [
        ("2024-03-01T14:30:00Z", "seconds since 2024-03-01 14:30:00", "2024-03-01T14:30:00"),
        ("2024-03-01T16:30:00+02:00", "seconds since 2024-03-01 14:30:00", "2024-03-01T14:30:00"),
        ("2024-03-01 14:30:00.25", "seconds since 2024-03-01 14:30:00.25", "2024-03-01T14:30:00.25"),
    ],
)
def test_time_reference_is_written_in_utc(tmp_path, reference, units, first):
    path = tmp_path / "result.nc"
    write_result(build_dataset(**tiny_inputs(time_reference=reference)), path)
    assert read_result(path)["time"].attrs["units"] == units
    with xr.open_dataset(path) as ds:
        assert ds["time"].values[0] == np.datetime64(first)
        assert ds["time"].values[2] - ds["time"].values[0] == np.timedelta64(1250, "ms")


def test_double_precision_keeps_float64_fields(tmp_path):
    path = tmp_path / "result.nc"
    inputs = tiny_inputs(precision="double")
    write_result(build_dataset(**inputs), path)
    ds = read_result(path)
    assert ds["h"].dtype == np.float64
    np.testing.assert_array_equal(ds["h"].values, inputs["h"])
    with pytest.raises(ValueError, match="precision"):
        build_dataset(**tiny_inputs(precision="half"))


def test_budget_and_geometry_variables_stay_float64(result_file):
    path, _ = result_file
    with netCDF4.Dataset(path) as nc:
        for name in (
            "time",
            "volume",
            "outflow_volume",
            "h_max",
            "speed_max",
            "mesh2d_node_x",
            "bed_elevation",
        ):
            assert nc.variables[name].dtype == np.float64, name
        for name in ("h", "velocity_x", "velocity_y", "velocity_z", "speed", "pore_pressure_ratio"):
            assert nc.variables[name].dtype == np.float32, name


def test_file_layout_has_no_mesh_index_variables_and_compresses_faces(result_file):
    path, _ = result_file
    with netCDF4.Dataset(path) as nc:
        assert nc.data_model == "NETCDF4"
        assert "mesh2d_nFaces" not in nc.variables and "mesh2d_nNodes" not in nc.variables
        assert set(nc.dimensions) == {
            "time",
            "mesh2d_nFaces",
            "mesh2d_nNodes",
            "mesh2d_nMax_face_nodes",
        }
        for name in ("h", "velocity_x", "speed", "pore_pressure_ratio"):
            filters = nc.variables[name].filters()
            assert filters["zlib"] and filters["complevel"] == 1, name
            assert nc.variables[name].chunking() == [1, 8]
        assert "_FillValue" not in nc.variables["mesh2d_node_x"].ncattrs()
        assert "coordinates" not in nc.variables["mesh2d_face_nodes"].ncattrs()


def test_every_variable_carries_mesh_location_units_and_long_name(result_file):
    path, _ = result_file
    ds = read_result(path)
    names = spatial_variables(ds)
    assert {"h", "velocity_x", "velocity_y", "velocity_z", "speed", "h_max", "speed_max"} <= set(names)
    assert {"bed_elevation", "pore_pressure_ratio"} <= set(names)
    for name in names:
        attrs = ds[name].attrs
        assert attrs["mesh"] == "mesh2d", name
        expected = "face" if "mesh2d_nFaces" in ds[name].dims else "node"
        assert attrs["location"] == expected, name
        assert attrs["units"] and attrs["long_name"], name
    for name in ("volume", "outflow_volume", "time"):
        assert ds[name].attrs["units"] and ds[name].attrs["long_name"], name
    for name in ("mesh2d_node_x", "mesh2d_face_x"):
        assert ds[name].attrs["standard_name"] == "projection_x_coordinate"
        assert ds[name].attrs["units"] == "m"
    assert "projected_coordinate_system" not in ds.variables
    assert all("grid_mapping" not in ds[name].attrs for name in names)


def test_read_result_closes_the_file(result_file):
    path, inputs = result_file
    ds = read_result(path)
    os.remove(path)  # the data must already be in memory
    np.testing.assert_array_equal(ds["h"].values, inputs["h"].astype(np.float32))


def test_crs_grid_mapping_when_given(tmp_path):
    path = tmp_path / "result.nc"
    write_result(build_dataset(**tiny_inputs(crs_wkt=WKT)), path)
    ds = read_result(path)
    crs = ds["projected_coordinate_system"]
    assert crs.dtype == np.int32
    assert crs.attrs["crs_wkt"] == WKT and crs.attrs["spatial_ref"] == WKT and crs.attrs["wkt"] == WKT
    # MDAL (QGIS) reads wkt, then EPSG_code, then epsg; CF readers the grid-mapping parameters
    assert crs.attrs["epsg"] == 25832 and crs.attrs["EPSG_code"] == "EPSG:25832"
    for name in spatial_variables(ds):
        assert ds[name].attrs["grid_mapping"] == "projected_coordinate_system", name
    # MDAL finds the CRS variable through the first node coordinate
    for name in ("mesh2d_node_x", "mesh2d_node_y", "mesh2d_face_x", "mesh2d_face_y"):
        assert ds[name].attrs["grid_mapping"] == "projected_coordinate_system", name


def test_crs_carries_cf_grid_mapping_parameters(tmp_path):
    from pyproj import CRS

    wkt = CRS.from_epsg(32616).to_wkt()
    path = tmp_path / "result.nc"
    write_result(build_dataset(**tiny_inputs(crs_wkt=wkt)), path)
    attrs = read_result(path)["projected_coordinate_system"].attrs
    assert attrs["grid_mapping_name"] == "transverse_mercator"
    assert attrs["longitude_of_central_meridian"] == -87.0 and attrs["false_easting"] == 500000.0
    assert attrs["epsg"] == 32616 and attrs["EPSG_code"] == "EPSG:32616"
    assert CRS.from_cf(attrs) == CRS.from_epsg(32616)
    # pyproj's WKT2 spells angles with a degree sign; netCDF stores non-ASCII text as
    # NC_STRING, which MDAL cannot read: wkt and spatial_ref are ASCII WKT1 of the same CRS
    assert not wkt.isascii() and attrs["crs_wkt"] == wkt
    for name in ("wkt", "spatial_ref"):
        assert attrs[name].isascii() and CRS.from_wkt(attrs[name]) == CRS.from_epsg(32616), name


def test_xugrid_reads_the_mesh(result_file):
    xugrid = pytest.importorskip("xugrid")
    path, inputs = result_file
    uds = xugrid.open_dataset(path)
    try:
        grid = uds.ugrid.grid
        assert grid.n_face == len(inputs["triangles"])
        assert grid.n_node == len(inputs["nodes"])
        np.testing.assert_array_equal(grid.face_node_connectivity, inputs["triangles"])
        h = uds["h"]
        assert isinstance(h, xugrid.UgridDataArray)
        assert h.ugrid.grid.face_dimension in h.dims
        assert np.issubdtype(uds["time"].dtype, np.datetime64)
        np.testing.assert_array_equal(h.values, inputs["h"].astype(np.float32))
        assert isinstance(uds["bed_elevation"], xugrid.UgridDataArray)
    finally:
        uds.close()


def test_vtk_netcdf_ugrid_reader_sees_cells_and_h(result_file):
    vtk = pytest.importorskip("vtk")
    from vtk.util.numpy_support import vtk_to_numpy

    path, inputs = result_file
    reader = vtk.vtkNetCDFUGRIDReader()
    reader.SetFileName(str(path))
    reader.UpdateInformation()
    cell_arrays = {reader.GetCellArrayName(i) for i in range(reader.GetNumberOfCellArrays())}
    assert {"h", "speed", "velocity_x", "h_max", "pore_pressure_ratio"} <= cell_arrays
    point_arrays = {reader.GetPointArrayName(i) for i in range(reader.GetNumberOfPointArrays())}
    assert "bed_elevation" in point_arrays
    time_steps = reader.GetOutputInformation(0).Get(vtk.vtkStreamingDemandDrivenPipeline.TIME_STEPS())
    np.testing.assert_array_equal(time_steps, inputs["times"])

    reader.UpdateTimeStep(inputs["times"][-1])
    grid = reader.GetOutput()
    assert grid.GetNumberOfCells() == len(inputs["triangles"])
    assert grid.GetNumberOfPoints() == len(inputs["nodes"])
    np.testing.assert_array_equal(
        vtk_to_numpy(grid.GetCellData().GetArray("h")), inputs["h"][-1].astype(np.float32)
    )


# ---------------------------------------------------------------- input validation


def test_build_dataset_refuses_bad_input():
    with pytest.raises(ValueError, match=r"h must have shape \(3, 8\)"):
        build_dataset(**tiny_inputs(h=np.zeros((3, 7))))
    with pytest.raises(ValueError, match="only 9 nodes"):
        build_dataset(**tiny_inputs(triangles=tiny_mesh()[1] + 1))
    with pytest.raises(ValueError, match="already used"):
        build_dataset(**tiny_inputs(extra_face_vars={"h": (np.zeros((3, 8)), "m", "again")}))
    with pytest.raises(TypeError, match="'nested'"):
        build_dataset(**tiny_inputs(attrs={"nested": {"a": 1}}))
    with pytest.raises(ValueError, match="Conventions"):
        build_dataset(**tiny_inputs(attrs={"Conventions": "CF-1.0"}))


# ---------------------------------------------------------------- atomic writes


def leftovers(directory: Path) -> list[str]:
    return sorted(p.name for p in directory.iterdir())


def test_atomic_path_uses_a_hidden_sibling_and_replaces(tmp_path):
    final = tmp_path / "result.nc"
    with atomic_path(final) as temporary:
        assert temporary == temporary_path_for(final)
        assert temporary.parent == tmp_path
        assert temporary.name == f".result.nc.tmp-{os.getpid()}"
        temporary.write_bytes(b"new")
        assert not final.exists()  # nothing visible until the block succeeds
    assert final.read_bytes() == b"new"
    assert leftovers(tmp_path) == ["result.nc"]


def test_write_text_atomic(tmp_path):
    path = write_text_atomic(tmp_path / "case.toml", "a = 1\n")
    assert path.read_text() == "a = 1\n"
    write_text_atomic(path, "a = 2\n")
    assert path.read_text() == "a = 2\n"
    assert leftovers(tmp_path) == ["case.toml"]


@pytest.mark.parametrize("error", [RuntimeError, KeyboardInterrupt])
def test_failed_write_leaves_no_file(tmp_path, error):
    with pytest.raises(error):
        with atomic_path(tmp_path / "result.nc") as temporary:
            temporary.write_bytes(b"half a file")
            raise error
    assert leftovers(tmp_path) == []


def test_block_that_writes_nothing_fails_without_touching_the_target(tmp_path):
    final = tmp_path / "result.nc"
    final.write_bytes(b"good")
    with pytest.raises(FileNotFoundError, match="nothing was written"):
        with atomic_path(final):
            pass
    assert final.read_bytes() == b"good"


def interrupted_to_netcdf(original):
    """A to_netcdf that writes the whole temporary file, then fails (e.g. disk full on close)."""

    def to_netcdf(self, path, *args, **kwargs):
        original(self, path, *args, **kwargs)
        assert Path(path).exists()
        raise OSError("simulated failure after writing")

    return to_netcdf


def test_failed_result_write_leaves_no_file_and_no_temporary(tmp_path, monkeypatch):
    ds = build_dataset(**tiny_inputs())
    monkeypatch.setattr(xr.Dataset, "to_netcdf", interrupted_to_netcdf(xr.Dataset.to_netcdf))
    with pytest.raises(OSError, match="simulated"):
        write_result(ds, tmp_path / "result.nc")
    assert leftovers(tmp_path) == []


def test_failed_result_write_keeps_the_previous_good_file(tmp_path, monkeypatch):
    path = tmp_path / "result.nc"
    good = build_dataset(**tiny_inputs())
    write_result(good, path)
    bad = build_dataset(**tiny_inputs(h=np.full((N_TIME, 8), 9.0)))
    monkeypatch.setattr(xr.Dataset, "to_netcdf", interrupted_to_netcdf(xr.Dataset.to_netcdf))
    with pytest.raises(OSError, match="simulated"):
        write_result(bad, path)
    assert leftovers(tmp_path) == ["result.nc"]
    np.testing.assert_array_equal(read_result(path)["h"].values, good["h"].values)


def test_unwritable_attribute_fails_cleanly(tmp_path):
    # A real error raised by xarray/netCDF4 during the write, not a simulated one.
    path = tmp_path / "result.nc"
    ds = build_dataset(**tiny_inputs())
    write_result(ds, path)
    before = path.read_bytes()
    ds.attrs["not_storable"] = {"a": 1}
    with pytest.raises(TypeError):
        write_result(ds, path)
    assert path.read_bytes() == before
    assert leftovers(tmp_path) == ["result.nc"]
