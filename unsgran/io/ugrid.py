"""The result file: CF-1.11 / UGRID-1.0 NetCDF of a run, readable by xarray, xugrid, ParaView, QGIS.

The names written here are the public contract that post-processing tools read; change
them only together with those tools.

Layout
------
- ``mesh2d``: int32 scalar mesh-topology variable (``cf_role = "mesh_topology"``,
  ``topology_dimension = 2``), pointing at ``mesh2d_node_x mesh2d_node_y`` (node
  coordinates), ``mesh2d_face_nodes`` (int32 (nFaces, 3), ``start_index = 0``) and
  ``mesh2d_face_x mesh2d_face_y`` (face centroids). No edges are written. Elevations are
  separate node/face variables ``mesh2d_node_z`` and ``mesh2d_face_z``: UGRID-1.0 node
  coordinates of a 2-D topology are x and y only.
- ``time`` [s], float64, the only coordinate variable (no index variables for the mesh
  dimensions).
- Face variables on (time, mesh2d_nFaces): ``h``, ``velocity_x/_y/_z``, ``speed`` plus any
  ``extra_face_vars``; on mesh2d_nFaces: ``h_max``, ``speed_max``, ``mesh2d_face_z``. Node
  variables: ``bed_elevation``, ``mesh2d_node_z``. Time series: ``volume`` plus any
  ``extra_time_vars`` (these are not on the mesh, so they carry no ``mesh``/``location``:
  readers such as VTK's would otherwise try to read them as face arrays).
- Optional grid mapping ``projected_coordinate_system`` with ``crs_wkt`` (CF),
  ``spatial_ref`` (GDAL) and ``wkt`` (MDAL/QGIS reads this name) attributes.

Time units: seconds since a reference
-------------------------------------
``time`` holds the output times in seconds from the release (0 at the first output), with
``units = "seconds since YYYY-MM-DD hh:mm:ss"`` (UTC; the reference is ``[time]
reference``, default :data:`DEFAULT_REFERENCE`), ``calendar = "standard"``,
``standard_name = "time"``, ``axis = "T"``. The reference is written with a space between
date and time and without a zone suffix: MDAL (QGIS mesh layers) splits the units at
spaces and reads ``YYYY-MM-DD`` and ``hh:mm:ss`` as separate words (an ISO ``T`` would
lose the time of day), and takes plain ``"s"`` for hours. xarray decodes such a variable
to datetime64 (the reference plus the seconds) unless ``decode_times=False``;
:func:`read_result` passes ``decode_times=False`` so that unsgran's own readers see
float64 seconds. ParaView's ``vtkNetCDFUGRIDReader`` reads the raw numbers.

Precision
---------
The fields on (time, face) (``h``, ``velocity_x/_y/_z``, ``speed`` and the extra face
variables) are float32 by default (``precision="single"``): 7 significant digits, far
below the discretisation error, and half the size. Everything a budget or a position
needs stays float64: node and face coordinates, elevations, ``time``, ``h_max``,
``speed_max`` and every time series (``volume``, ``outflow_volume``, ...).

CRS
---
The grid mapping ``projected_coordinate_system`` carries the WKT three times (``crs_wkt``
for CF and xarray/xugrid, as given; ``spatial_ref`` for GDAL and ``wkt`` for MDAL as ASCII
WKT1 when the given text is not ASCII, see :func:`ascii_wkt`), the CF grid-mapping
parameters (``grid_mapping_name``, ... from pyproj) and, when the CRS has an EPSG code,
``epsg`` (int) and ``EPSG_code`` (``"EPSG:32632"``), which MDAL also reads. The node
coordinates carry ``grid_mapping`` too: MDAL looks the CRS variable up from the first
``node_coordinates`` variable.

Viewer notes
------------
- ParaView (``vtkNetCDFUGRIDReader``) places points at (x, y, 0): it reads only the two
  node coordinates. Use "Warp By Scalar" on ``mesh2d_node_z`` to see the 3-D surface.
- QGIS (MDAL) takes the vertex z from the node variable with ``standard_name =
  "altitude"`` (``mesh2d_node_z``), and pairs ``velocity_x``/``velocity_y`` into one vector
  dataset because their ``long_name`` ends in ``", x-component"`` / ``", y-component"``.
"""

from __future__ import annotations

import datetime
import os
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import xarray as xr

from unsgran.case import default_of
from unsgran.io.atomic import atomic_path

MESH = "mesh2d"
FACE_DIM = "mesh2d_nFaces"
NODE_DIM = "mesh2d_nNodes"
FACE_NODE_DIM = "mesh2d_nMax_face_nodes"
TIME_DIM = "time"
CRS_VAR = "projected_coordinate_system"
CONVENTIONS = "CF-1.11 UGRID-1.0"
#: Reference of the time axis when the case gives none ([time] reference): the Unix epoch.
DEFAULT_REFERENCE: str = default_of("time", "reference")
#: (time, face) fields stored as float32 with precision="single" (plus extra face variables).
SINGLE_FIELDS = ("h", "velocity_x", "velocity_y", "velocity_z", "speed")
PRECISIONS = {"single": np.float32, "double": np.float64}

#: zlib level for face variables: level 1 gets most of the gain at a fraction of the cost.
COMPRESSION_LEVEL = 1
#: Largest chunk along the face dimension (8 MiB of float64): one time slice per chunk row.
MAX_FACE_CHUNK = 1 << 20

#: The mesh, its coordinates and the bed: the variables every result shares with any other
#: result on the same mesh.
TOPOLOGY = (
    MESH,
    "mesh2d_face_nodes",
    "mesh2d_node_x",
    "mesh2d_node_y",
    "mesh2d_node_z",
    "mesh2d_face_x",
    "mesh2d_face_y",
    "mesh2d_face_z",
    "bed_elevation",
)

# Names the caller may not reuse for extra variables.
_RESERVED_NAMES = frozenset(
    {
        *TOPOLOGY,
        CRS_VAR,
        TIME_DIM,
        "h",
        "velocity_x",
        "velocity_y",
        "velocity_z",
        "speed",
        "h_max",
        "speed_max",
        "volume",
    }
)

# A face or time-series variable beyond the base set (pore pressure, erosion, budgets):
# (values, units, long_name).
ExtraVar = tuple[np.ndarray, str, str]


def unsgran_version() -> str:
    """Version string of unsgran for the ``source`` attribute ("0+unknown" if not found)."""
    import unsgran

    version = getattr(unsgran, "__version__", None)
    if isinstance(version, str):
        return version
    from importlib import metadata

    try:
        return metadata.version("unsgran")
    except metadata.PackageNotFoundError:
        return "0+unknown"


def _as_float_array(name: str, values: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
    array = np.asarray(values, dtype=np.float64)
    if array.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {array.shape}")
    return array


def _as_connectivity(triangles: np.ndarray, n_node: int) -> np.ndarray:
    array = np.asarray(triangles)
    if array.ndim != 2 or array.shape[1] != 3 or array.shape[0] == 0:
        raise ValueError(f"triangles must have shape (n_face >= 1, 3), got {array.shape}")
    if not np.issubdtype(array.dtype, np.integer):
        raise ValueError(f"triangles must hold integer node indices, got dtype {array.dtype}")
    if array.min() < 0 or array.max() >= n_node:
        raise ValueError(
            f"triangles reference nodes {array.min()}..{array.max()}, "
            f"but there are only {n_node} nodes (0-based)"
        )
    return array.astype(np.int32)


def _checked_global_attrs(attrs: Mapping[str, object]) -> dict[str, str | int | float]:
    checked: dict[str, str | int | float] = {}
    for key, value in attrs.items():
        if key == "Conventions":
            raise ValueError("the Conventions attribute is fixed by unsgran; do not pass it")
        # NetCDF has no boolean attribute type; store 0/1 rather than fail.
        if isinstance(value, bool | np.bool_):
            checked[key] = int(value)
        elif isinstance(value, str):
            checked[key] = value
        elif isinstance(value, int | np.integer):
            checked[key] = int(value)
        elif isinstance(value, float | np.floating):
            checked[key] = float(value)
        else:
            raise TypeError(f"global attribute {key!r} must be str, int or float, got {type(value).__name__}")
    return checked


def _mesh_attrs(location: str, units: str, long_name: str, **more: str) -> dict[str, str]:
    return {"mesh": MESH, "location": location, "units": units, "long_name": long_name, **more}


def _topology_variable() -> xr.DataArray:
    return xr.DataArray(
        np.int32(0),
        attrs={
            "cf_role": "mesh_topology",
            "long_name": "topology of the 2-D triangulated bed surface",
            "topology_dimension": np.int32(2),
            "node_coordinates": "mesh2d_node_x mesh2d_node_y",
            "face_node_connectivity": "mesh2d_face_nodes",
            "face_coordinates": "mesh2d_face_x mesh2d_face_y",
            "face_dimension": FACE_DIM,
            "node_dimension": NODE_DIM,
            "max_face_nodes_dimension": FACE_NODE_DIM,
        },
    )


def _coordinate(dim: str, values: np.ndarray, axis: str, what: str) -> xr.DataArray:
    return xr.DataArray(
        values,
        dims=(dim,),
        attrs={
            "standard_name": f"projection_{axis}_coordinate",
            "long_name": f"{axis} of {what}",
            "units": "m",
        },
    )


def _extra_variables(
    extra: Mapping[str, ExtraVar] | None,
    dims: tuple[str, ...],
    shape: tuple[int, ...],
    on_faces: bool,
) -> dict[str, xr.DataArray]:
    variables: dict[str, xr.DataArray] = {}
    for name, (values, units, long_name) in (extra or {}).items():
        if name in _RESERVED_NAMES:
            raise ValueError(f"extra variable name {name!r} is already used by the result file")
        array = _as_float_array(name, values, shape)
        attrs = (
            _mesh_attrs("face", units, long_name) if on_faces else {"units": units, "long_name": long_name}
        )
        variables[name] = xr.DataArray(array, dims=dims, attrs=attrs)
    return variables


def parse_reference(text: str) -> datetime.datetime:
    """An ISO 8601 date-time as an aware UTC datetime (no zone given: UTC).

    Raises ValueError for text that is not ISO 8601."""
    value = datetime.datetime.fromisoformat(text.strip())
    if value.tzinfo is None:
        value = value.replace(tzinfo=datetime.UTC)
    return value.astimezone(datetime.UTC)


def time_units(reference: str = DEFAULT_REFERENCE) -> str:
    """CF units of ``time``: ``"seconds since YYYY-MM-DD hh:mm:ss"`` in UTC (MDAL's spelling)."""
    moment = parse_reference(reference)
    stamp = moment.strftime("%Y-%m-%d %H:%M:%S")
    if moment.microsecond:
        stamp += f"{moment.microsecond / 1e6:.6f}".lstrip("0").rstrip("0")
    return f"seconds since {stamp}"


def ascii_wkt(crs_wkt: str) -> str:
    """``crs_wkt`` if it is ASCII, else the same CRS as ASCII WKT1 (GDAL flavour).

    A non-ASCII text attribute (WKT2 spells angles with "°") is stored as NC_STRING, which
    MDAL's ``nc_get_att_text`` cannot read: QGIS then shows the mesh without a CRS."""
    if crs_wkt.isascii():
        return crs_wkt
    try:
        from pyproj import CRS

        text = CRS.from_wkt(crs_wkt).to_wkt("WKT1_GDAL")
    except Exception:  # noqa: BLE001 - not expressible in WKT1: keep the original
        return crs_wkt
    return text if text is not None and text.isascii() else crs_wkt


def crs_attributes(crs_wkt: str) -> dict[str, object]:
    """Attributes of the grid-mapping variable for ``crs_wkt`` (see the module docstring)."""
    attrs: dict[str, object] = {"long_name": "projected coordinate system of x and y"}
    cf: dict[str, object] = {}
    epsg = None
    try:
        from pyproj import CRS

        crs = CRS.from_wkt(crs_wkt)
        epsg = crs.to_epsg()
        cf = {k: v for k, v in crs.to_cf().items() if k not in ("crs_wkt", "spatial_ref")}
    except Exception:  # noqa: BLE001 - a WKT pyproj cannot read or map to CF: what it could
        pass
    attrs.update(cf)
    text = ascii_wkt(crs_wkt)
    attrs.update(crs_wkt=crs_wkt, spatial_ref=text, wkt=text)  # CF, GDAL, MDAL (QGIS)
    if epsg is not None:
        attrs.update(epsg=np.int32(epsg), EPSG_code=f"EPSG:{epsg}")
    return attrs


def build_dataset(
    *,
    nodes: np.ndarray,
    triangles: np.ndarray,
    face_centroids: np.ndarray,
    bed_elevation: np.ndarray,
    times: np.ndarray,
    h: np.ndarray,
    velocity: np.ndarray,
    h_max: np.ndarray,
    speed_max: np.ndarray,
    volume: np.ndarray,
    attrs: Mapping[str, object] | None = None,
    extra_face_vars: Mapping[str, ExtraVar] | None = None,
    extra_time_vars: Mapping[str, ExtraVar] | None = None,
    crs_wkt: str | None = None,
    title: str = "unsgran shallow granular flow result",
    time_reference: str = DEFAULT_REFERENCE,
    precision: str = "single",
) -> xr.Dataset:
    """Assemble the CF/UGRID result dataset of a run (in memory; see :func:`write_result`).

    Parameters
    ----------
    nodes : (n_node, 3) node coordinates x, y, z [m].
    triangles : (n_face, 3) integer node indices, 0-based.
    face_centroids : (n_face, 3) face centroids x, y, z [m].
    bed_elevation : (n_node,) bed elevation at the nodes [m].
    times : (n_time,) output times [s].
    h : (n_time, n_face) flow thickness measured along the bed normal [m].
    velocity : (n_time, n_face, 3) depth-averaged velocity, global x, y, z components [m/s].
    h_max : (n_face,) peak flow thickness over the run [m].
    speed_max : (n_face,) peak speed over the run [m/s].
    volume : (n_time,) total flow volume in the domain [m^3].
    attrs : extra global attributes (str, int or float values; bools are stored as 0/1),
        e.g. ``case`` (the resolved case TOML), ``steps``, ``solver_wall_time_s``. They may
        override ``title`` and ``history``.
    extra_face_vars : name -> (values (n_time, n_face), units, long_name), e.g.
        ``pore_pressure_ratio``.
    extra_time_vars : name -> (values (n_time,), units, long_name), e.g. ``outflow_volume``.
    crs_wkt : well-known text of the projected CRS of x, y; omitted from the file if None.
    title : the ``title`` global attribute.
    time_reference : ISO 8601 date-time of t = 0 (UTC if no zone is given), for the units
        of ``time`` (see the module docstring).
    precision : ``"single"`` (float32) or ``"double"`` (float64) for the (time, face)
        fields; everything else is float64.

    Returns
    -------
    xarray.Dataset following the layout in the module docstring.

    Raises
    ------
    ValueError : an array has the wrong shape, triangles index missing nodes, or an extra
        variable reuses a built-in name.
    TypeError : a global attribute value is not str, int or float.
    """
    node_xyz = np.asarray(nodes, dtype=np.float64)
    if node_xyz.ndim != 2 or node_xyz.shape[1] != 3:
        raise ValueError(f"nodes must have shape (n_node, 3), got {node_xyz.shape}")
    n_node = node_xyz.shape[0]
    face_nodes = _as_connectivity(triangles, n_node)
    n_face = face_nodes.shape[0]
    time_s = np.asarray(times, dtype=np.float64)
    if time_s.ndim != 1:
        raise ValueError(f"times must be one-dimensional, got shape {time_s.shape}")
    n_time = time_s.size
    centroids = _as_float_array("face_centroids", face_centroids, (n_face, 3))
    bed = _as_float_array("bed_elevation", bed_elevation, (n_node,))
    thickness = _as_float_array("h", h, (n_time, n_face))
    flow_velocity = _as_float_array("velocity", velocity, (n_time, n_face, 3))
    peak_h = _as_float_array("h_max", h_max, (n_face,))
    peak_speed = _as_float_array("speed_max", speed_max, (n_face,))
    total_volume = _as_float_array("volume", volume, (n_time,))
    global_attrs = _checked_global_attrs(attrs or {})
    if precision not in PRECISIONS:
        raise ValueError(f"precision must be one of {sorted(PRECISIONS)}, got {precision!r}")
    field_dtype = PRECISIONS[precision]
    units = time_units(time_reference)

    face_time = (TIME_DIM, FACE_DIM)
    connectivity = xr.DataArray(
        face_nodes,
        dims=(FACE_DIM, FACE_NODE_DIM),
        attrs={
            "cf_role": "face_node_connectivity",
            "long_name": "vertex nodes of each triangle, counter-clockwise",
            "start_index": np.int32(0),
        },
    )
    variables: dict[str, xr.DataArray] = {
        MESH: _topology_variable(),
        "mesh2d_face_nodes": connectivity,
        "mesh2d_node_z": xr.DataArray(
            node_xyz[:, 2],
            dims=(NODE_DIM,),
            attrs=_mesh_attrs("node", "m", "elevation of mesh nodes", standard_name="altitude"),
        ),
        "mesh2d_face_z": xr.DataArray(
            centroids[:, 2],
            dims=(FACE_DIM,),
            attrs=_mesh_attrs("face", "m", "elevation of face centroids"),
        ),
        "bed_elevation": xr.DataArray(
            bed,
            dims=(NODE_DIM,),
            attrs=_mesh_attrs("node", "m", "bed elevation", standard_name="surface_altitude"),
        ),
        "h": xr.DataArray(
            thickness,
            dims=face_time,
            attrs=_mesh_attrs("face", "m", "flow thickness normal to the bed"),
        ),
    }
    for component, axis in enumerate("xyz"):
        variables[f"velocity_{axis}"] = xr.DataArray(
            flow_velocity[:, :, component],
            dims=face_time,
            # ", x-component" lets QGIS (MDAL) pair x and y into one vector dataset.
            attrs=_mesh_attrs("face", "m s-1", f"depth-averaged flow velocity, {axis}-component"),
        )
    variables["speed"] = xr.DataArray(
        np.linalg.norm(flow_velocity, axis=2),
        dims=face_time,
        attrs=_mesh_attrs("face", "m s-1", "depth-averaged flow speed"),
    )
    variables["h_max"] = xr.DataArray(
        peak_h, dims=(FACE_DIM,), attrs=_mesh_attrs("face", "m", "peak flow thickness")
    )
    variables["speed_max"] = xr.DataArray(
        peak_speed, dims=(FACE_DIM,), attrs=_mesh_attrs("face", "m s-1", "peak flow speed")
    )
    variables["volume"] = xr.DataArray(
        total_volume,
        dims=(TIME_DIM,),
        attrs={"units": "m3", "long_name": "total flow volume in the domain"},
    )
    extra_faces = _extra_variables(extra_face_vars, face_time, (n_time, n_face), True)
    variables.update(extra_faces)
    variables.update(_extra_variables(extra_time_vars, (TIME_DIM,), (n_time,), False))
    for name in (*SINGLE_FIELDS, *extra_faces):
        variables[name] = variables[name].astype(field_dtype)

    time_attrs = {
        "units": units,
        "calendar": "standard",
        "standard_name": "time",
        "long_name": "time",
        "axis": "T",
    }
    coordinates = {
        TIME_DIM: xr.DataArray(time_s, dims=(TIME_DIM,), attrs=time_attrs),
        "mesh2d_node_x": _coordinate(NODE_DIM, node_xyz[:, 0], "x", "mesh nodes"),
        "mesh2d_node_y": _coordinate(NODE_DIM, node_xyz[:, 1], "y", "mesh nodes"),
        "mesh2d_face_x": _coordinate(FACE_DIM, centroids[:, 0], "x", "face centroids"),
        "mesh2d_face_y": _coordinate(FACE_DIM, centroids[:, 1], "y", "face centroids"),
    }
    if crs_wkt is not None:
        variables[CRS_VAR] = xr.DataArray(np.int32(0), attrs=crs_attributes(crs_wkt))
        for variable in (*variables.values(), *coordinates.values()):
            if "mesh" in variable.attrs or variable.dims in ((NODE_DIM,), (FACE_DIM,)):
                variable.attrs["grid_mapping"] = CRS_VAR
    version = unsgran_version()
    now = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%dT%H:%M:%SZ")
    dataset_attrs: dict[str, str | int | float] = {
        "Conventions": CONVENTIONS,
        "title": title,
        "source": f"unsgran {version}",
        "history": f"{now} written by unsgran {version}",
        **global_attrs,
    }
    return xr.Dataset(variables, coords=coordinates, attrs=dataset_attrs)


def _encoding(ds: xr.Dataset) -> dict[str, dict[str, object]]:
    """NetCDF encoding: compressed, time-sliced face variables; no fill values on the mesh."""
    encoding: dict[str, dict[str, object]] = {}
    n_face = ds.sizes.get(FACE_DIM, 0)
    for name, variable in ds.variables.items():
        settings: dict[str, object] = {}
        if "mesh" not in variable.attrs or name in ("mesh2d_node_z", "mesh2d_face_z"):
            # Geometry, time and topology are never missing; no _FillValue attribute.
            settings["_FillValue"] = None
        if FACE_DIM in variable.dims and variable.size > 0:
            settings.update(zlib=True, complevel=COMPRESSION_LEVEL, shuffle=True)
            if variable.dims == (TIME_DIM, FACE_DIM):
                # One chunk row per output time: reading one snapshot touches one chunk row.
                settings["chunksizes"] = (1, min(n_face, MAX_FACE_CHUNK))
        encoding[str(name)] = settings
    return encoding


def write_result(ds: xr.Dataset, path: str | os.PathLike[str]) -> Path:
    """Write ``ds`` (from :func:`build_dataset`) to ``path`` atomically; return the path.

    NetCDF4 format through the netCDF4 engine, zlib level 1 on face variables. A failed
    write leaves no file behind and an existing file at ``path`` untouched.
    """
    final = Path(path)
    ds = ds.copy(deep=False)  # shallow: only the encodings below change
    if "mesh2d_face_nodes" in ds:
        # xarray would tag it with the face coordinates; it is topology, not data on faces.
        ds["mesh2d_face_nodes"].encoding["coordinates"] = None
    with atomic_path(final) as temporary:
        ds.to_netcdf(temporary, engine="netcdf4", format="NETCDF4", encoding=_encoding(ds))
    return final


def read_result(path: str | os.PathLike[str]) -> xr.Dataset:
    """Read a result file fully into memory and close it (the file can then be replaced).

    ``time`` stays float64 seconds from the release (``decode_times=False``; its units
    attribute names the reference), and ``decode_timedelta=False`` is explicit so that no
    variable is ever turned into timedelta64, whatever the installed xarray's default is.
    """
    with xr.open_dataset(path, engine="netcdf4", decode_times=False, decode_timedelta=False) as ds:
        return ds.load()
