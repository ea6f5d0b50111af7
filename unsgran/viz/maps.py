"""Matplotlib maps of a result's peak fields over a hillshade, with a scale bar and north arrow.

The background is the run's DEM (``dem_file`` attribute of result.nc, reprojected like the
run) around the mesh, or, without a DEM, the mesh's own faces shaded by their slope. The
field is drawn on the faces where the flow reached the threshold.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import xarray as xr

from unsgran.io.export import default_threshold, hazard_fields

LIGHT_AZIMUTH_DEG, LIGHT_ALTITUDE_DEG = 315.0, 45.0  # light from the north-west, GIS convention
CMAPS = {
    "peak_thickness": "viridis",
    "peak_speed": "plasma",
    "peak_pressure": "inferno",
    "deposit_thickness": "viridis",
    "arrival_time": "turbo",
}


def context_dem(ds: xr.Dataset, margin: float = 0.15):
    """The run's DEM cropped to the mesh's box grown by ``margin`` (fraction), or None."""
    path = ds.attrs.get("dem_file")
    if not path or not Path(path).is_file():
        return None
    from unsgran.io.export import crs_of
    from unsgran.terrain.dem import load_dem
    from unsgran.terrain.raster import Raster

    crs = crs_of(ds)
    try:
        dem = load_dem(path, None, crs if crs is not None else False)
    except Exception:  # the context is decoration: never fail a map for it
        return None
    x, y = ds["mesh2d_node_x"].values, ds["mesh2d_node_y"].values
    pad = margin * max(np.ptp(x), np.ptp(y))
    c0 = max(0, int((x.min() - pad - dem.x0) / dem.dx))
    c1 = min(dem.shape[1], int(np.ceil((x.max() + pad - dem.x0) / dem.dx)))
    r0 = max(0, int((dem.y0 - y.max() - pad) / dem.dy))
    r1 = min(dem.shape[0], int(np.ceil((dem.y0 - y.min() + pad) / dem.dy)))
    if c1 - c0 < 2 or r1 - r0 < 2:
        return None
    values = np.where(dem.valid(), dem.values, np.nan)[r0:r1, c0:c1]
    return Raster(
        values, dem.x0 + c0 * dem.dx, dem.y0 - r0 * dem.dy, dem.dx, dem.dy, None, dem.crs_wkt, dem.source
    )


def light_vector() -> np.ndarray:
    """Unit vector towards the light (azimuth clockwise from north, altitude above the horizon)."""
    az, alt = np.radians(LIGHT_AZIMUTH_DEG), np.radians(LIGHT_ALTITUDE_DEG)
    return np.array([np.sin(az) * np.cos(alt), np.cos(az) * np.cos(alt), np.sin(alt)])


def hillshade(values: np.ndarray, dx: float, dy: float, exaggeration: float = 1.0) -> np.ndarray:
    """Lambertian hillshade in [0, 1] of a north-up grid (row 0 north; NaN filled by the mean).

    Not rescaled to the image's range (unlike matplotlib's LightSource), so a slope looks
    the same in every picture.
    """
    z = exaggeration * np.where(np.isfinite(values), values, np.nanmean(values))
    dz_south, dz_dx = np.gradient(z, dy, dx)
    normal = np.stack([-dz_dx, dz_south, np.ones_like(z)], axis=-1)
    normal /= np.linalg.norm(normal, axis=-1, keepdims=True)
    return np.clip(normal @ light_vector(), 0.0, 1.0)


def face_hillshade(ds: xr.Dataset) -> np.ndarray:
    """Lambertian shade in [0, 1] of each face, light from the north-west."""
    x, y, z = (ds[f"mesh2d_node_{a}"].values for a in "xyz")
    f = ds["mesh2d_face_nodes"].values
    p = np.stack([x[f], y[f], z[f]], axis=-1)
    n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    n *= np.sign(n[:, 2:3] + 1e-300)
    return np.clip(n @ light_vector(), 0.0, 1.0)


def nice_length(span: float) -> float:
    """A round scale-bar length near a fifth of ``span`` [m]: 1, 2 or 5 x 10^k."""
    target = span / 5.0
    k = np.floor(np.log10(target))
    for m in (5.0, 2.0, 1.0):
        if m * 10**k <= target:
            return float(m * 10**k)
    return float(10**k)


def _format_length(length: float) -> str:
    return (
        f"{length / 1000:g} km"
        if length >= 1000
        else (f"{length:g} m" if length >= 1 else f"{length * 100:g} cm")
    )


def add_scale_bar(ax, span: float) -> None:
    from mpl_toolkits.axes_grid1.anchored_artists import AnchoredSizeBar

    length = nice_length(span)
    bar = AnchoredSizeBar(
        ax.transData,
        length,
        _format_length(length),
        "lower left",
        pad=0.5,
        sep=4,
        frameon=True,
        size_vertical=span / 150.0,
        color="black",
    )
    bar.patch.set_alpha(0.7)
    ax.add_artist(bar)


def add_north_arrow(ax) -> None:
    ax.annotate(
        "N",
        xy=(0.95, 0.95),
        xytext=(0, -34),
        xycoords="axes fraction",
        textcoords="offset points",
        ha="center",
        va="center",
        fontsize=11,
        fontweight="bold",
        arrowprops=dict(facecolor="black", width=3, headwidth=9, headlength=8),
    )


def boundary_segments(faces: np.ndarray) -> np.ndarray:
    """(n, 2) node pairs (lower node first, in that order) of the edges that belong to one
    face only: the mesh's boundary (the edges of :func:`unsgran.mesh.topology.build_topology`)."""
    from unsgran.mesh.topology import build_topology

    topology = build_topology(faces, int(np.max(faces)) + 1, "the result's faces")
    return np.sort(topology.edge_nodes[topology.boundary_edges].astype(np.int64), axis=1)


def draw_background(ax, ds: xr.Dataset, dem=None, boundary: np.ndarray | None = None) -> None:
    """Hillshade of the DEM context (or, without one, of the mesh faces) and the domain's
    boundary (``boundary``: its :func:`boundary_segments`, computed here if not given)."""
    from matplotlib.collections import LineCollection

    x, y = ds["mesh2d_node_x"].values, ds["mesh2d_node_y"].values
    faces = ds["mesh2d_face_nodes"].values
    if dem is not None:
        x_min, y_min, x_max, y_max = dem.bounds
        ax.imshow(
            0.25 + 0.75 * hillshade(dem.values, dem.dx, dem.dy),
            cmap="gray",
            vmin=0,
            vmax=1,
            extent=(x_min, x_max, y_min, y_max),
            origin="upper",
            interpolation="bilinear",
        )
    else:
        shade = 0.25 + 0.75 * face_hillshade(ds)
        ax.tripcolor(x, y, faces, facecolors=shade, cmap="gray", vmin=0, vmax=1, lw=0)
    edges = boundary_segments(faces) if boundary is None else boundary
    ax.add_collection(LineCollection(np.stack([x[edges], y[edges]], axis=-1), colors="k", linewidths=0.8))


def peak_maps(
    ds: xr.Dataset, out_dir: str | Path, threshold: float | None = None, dpi: int = 150
) -> list[Path]:
    """One PNG per hazard field (peak thickness, speed, pressure, deposit, arrival) in ``out_dir``."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    from unsgran.viz.files import save_figure

    folder = Path(out_dir)
    folder.mkdir(parents=True, exist_ok=True)
    thr = default_threshold(ds) if threshold is None else threshold
    dem = context_dem(ds)
    x, y = ds["mesh2d_node_x"].values, ds["mesh2d_node_y"].values
    faces = ds["mesh2d_face_nodes"].values
    reached = ds["h_max"].values >= thr
    span = max(np.ptp(x), np.ptp(y))
    boundary = boundary_segments(faces)
    paths = []
    for field in hazard_fields(ds, thr):
        fig, ax = plt.subplots(figsize=(8, 8 * max(0.4, min(1.6, np.ptp(y) / max(np.ptp(x), 1e-300))) + 0.8))
        draw_background(ax, ds, dem, boundary)
        shown = reached & np.isfinite(field.values)
        if field.name == "deposit_thickness":
            shown &= field.values >= thr
        if shown.any():
            art = ax.tripcolor(
                x, y, faces[shown], facecolors=field.values[shown], cmap=CMAPS[field.name], lw=0, alpha=0.9
            )
            fig.colorbar(
                art, ax=ax, shrink=0.8, label=f"{field.long_name} [{field.units.replace(' s-1', '/s')}]"
            )
        pad = 0.05 * span
        ax.set_xlim(x.min() - pad, x.max() + pad)
        ax.set_ylim(y.min() - pad, y.max() + pad)
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.ticklabel_format(useOffset=False, style="plain")
        ax.set_title(f"{field.name.replace('_', ' ')} (threshold {thr:.3g} m)")
        add_scale_bar(ax, span)
        add_north_arrow(ax)
        paths.append(save_figure(fig, folder / f"{field.name}.png", dpi=dpi))
        plt.close(fig)
    return paths
