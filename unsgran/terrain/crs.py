"""Coordinate reference systems: parse what users write, require metres, reproject rasters.

The solver works in metres on a projected plane (x east, y north, z up). A DEM in a
geographic CRS (degrees) is either refused with an error naming the CRS and the option
that fixes it, or — on request — warped to a projected CRS: the UTM zone of the DEM's
centre (``reproject = true``) or any CRS the user names (``reproject = "EPSG:32616"``).
``crs = "local"`` declares a DEM in metres in a local frame (a laboratory flume, a
synthetic slope): it keeps no CRS, and neither do the mesh and the outputs.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

import numpy as np

from unsgran.errors import CaseError
from unsgran.terrain.raster import Raster

if TYPE_CHECKING:  # pyproj is imported on first use: runs without a CRS never need it
    from pyproj import CRS, Transformer


#: ``crs = "local"``: a laboratory or synthetic DEM in metres with no geographic CRS.
LOCAL = "local"


def is_local(text: str | None) -> bool:
    """True for ``crs = "local"`` (any case)."""
    return isinstance(text, str) and text.strip().lower() == LOCAL


def parse_crs(text: str, where: str) -> CRS:
    """A CRS from "EPSG:32632", a WKT string, a PROJ string or an authority code."""
    from pyproj import CRS
    from pyproj.exceptions import CRSError

    try:
        return CRS.from_user_input(text)
    except CRSError as err:
        raise CaseError(
            f"{where}: {text!r} is not a coordinate reference system pyproj knows ({err}); "
            "give it as 'EPSG:<code>' (e.g. 'EPSG:32632') or as WKT"
        ) from None


def describe(crs: CRS | str) -> str:
    """A short human name: 'EPSG:4326 (WGS 84)' or the CRS name."""
    from pyproj import CRS

    crs = CRS.from_user_input(crs)
    code = crs.to_authority(min_confidence=70)
    return f"{code[0]}:{code[1]} ({crs.name})" if code else crs.name


def linear_unit_is_metre(crs: CRS) -> bool:
    """True when both horizontal axes of a projected CRS are in metres."""
    axes = [a for a in crs.axis_info if a.direction.lower() in ("east", "north", "west", "south")]
    return bool(axes) and all(a.unit_name in ("metre", "meter") for a in axes)


def utm_crs_for(lon: float, lat: float) -> CRS:
    """The WGS 84 UTM zone CRS (EPSG:326xx north, 327xx south) containing (lon, lat)."""
    from pyproj import CRS

    zone = int(np.floor((lon + 180.0) / 6.0)) % 60 + 1
    return CRS.from_epsg((32600 if lat >= 0 else 32700) + zone)


def same_crs(a: CRS | str, b: CRS | str) -> bool:
    from pyproj import CRS

    return CRS.from_user_input(a) == CRS.from_user_input(b)


def transformer(src: CRS | str, dst: CRS | str) -> Transformer:
    """x/y (lon/lat) order transformer, whatever the CRS's axis order."""
    from pyproj import CRS, Transformer

    return Transformer.from_crs(CRS.from_user_input(src), CRS.from_user_input(dst), always_xy=True)


def resolve_raster_crs(
    raster: Raster, declared: str | None, reproject: bool | str, option: str, what: str = "DEM"
) -> Raster:
    """Give ``raster`` a projected CRS in metres, or raise a :class:`CaseError` saying how.

    Parameters
    ----------
    raster : as read from its file.
    declared : a CRS for files that have none (``[terrain] crs``); an error if it
        contradicts the file's own. ``"local"``: the raster is in metres in a local
        frame (a laboratory or synthetic DEM) and keeps no CRS.
    reproject : ``False`` (refuse a geographic or non-metre CRS), ``True`` (warp to the UTM
        zone of the raster's centre) or a CRS to warp to.
    option : how the user sets these, for the messages (e.g. "[terrain] reproject").
    """
    from pyproj import CRS

    crs_text = raster.crs_wkt
    if is_local(declared):
        if crs_text is not None:
            raise CaseError(
                f"{raster.source}: the {what} says its CRS is {describe(crs_text)}, but "
                f"{_crs_option(option)} = 'local' was declared; remove the declaration (or the file's CRS)"
            )
        if reproject not in (False, None):
            raise CaseError(f"{raster.source}: a 'local' CRS cannot be reprojected; remove {option}")
        return raster
    if declared is not None:
        wanted = parse_crs(declared, _crs_option(option))
        if crs_text is not None and not same_crs(crs_text, wanted):
            raise CaseError(
                f"{raster.source}: the {what} says its CRS is {describe(crs_text)}, but "
                f"{describe(wanted)} was declared for it; remove the declaration or fix the file"
            )
        crs_text = wanted.to_wkt()
        raster = dataclasses.replace(raster, crs_wkt=crs_text)
    if crs_text is None:
        raise CaseError(
            f"{raster.source}: the {what} has no coordinate reference system. Declare it "
            f"({_crs_option(option)} = 'EPSG:<code>', or 'local' for a laboratory or synthetic DEM in "
            "metres), put a .prj file next to an ESRI ASCII grid, or set it in the file "
            "(gdal_edit.py -a_srs EPSG:<code>)"
        )
    crs = CRS.from_user_input(crs_text)
    if reproject is False or reproject is None:
        if crs.is_geographic:
            raise CaseError(
                f"{raster.source}: the {what} is in the geographic CRS {describe(crs)} (degrees); "
                f"unsgran needs a projected CRS in metres. Set {option} = true to reproject it to "
                f"its UTM zone (or {option} = 'EPSG:<code>'), or warp it yourself "
                "(gdalwarp -t_srs EPSG:<code>)"
            )
        if not linear_unit_is_metre(crs):
            raise CaseError(
                f"{raster.source}: the {what}'s CRS {describe(crs)} is not in metres; set "
                f"{option} = 'EPSG:<code>' to a metric CRS, or warp it yourself (gdalwarp)"
            )
        return raster
    target = _target_crs(raster, crs, reproject, option)
    if target == crs:
        return raster
    return reproject_raster(raster, target)


def _crs_option(option: str) -> str:
    return option.replace("reproject", "crs")


def _target_crs(raster: Raster, crs: CRS, reproject: bool | str, option: str) -> CRS:
    if reproject is True:
        x_min, y_min, x_max, y_max = raster.bounds
        lon, lat = transformer(crs, "EPSG:4326").transform((x_min + x_max) / 2, (y_min + y_max) / 2)
        return utm_crs_for(lon, lat)
    target = parse_crs(str(reproject), option)
    if target.is_geographic or not linear_unit_is_metre(target):
        raise CaseError(
            f"{option} = {reproject!r}: reproject to a projected CRS in metres, not {describe(target)}"
        )
    return target


def reproject_raster(raster: Raster, target: CRS) -> Raster:
    """Warp ``raster`` to ``target`` (bilinear), square cells of the source's mean resolution.

    Cells outside the source footprint become NaN, so sampling them is a no-data error.
    """
    from rasterio.warp import Resampling, calculate_default_transform, reproject

    ny, nx = raster.shape
    x_min, y_min, x_max, y_max = raster.bounds
    transform, width, height = calculate_default_transform(
        raster.crs_wkt, target.to_wkt(), nx, ny, left=x_min, bottom=y_min, right=x_max, top=y_max
    )
    # Square cells: the geometric mean of the default resolution (rounded to 1 mm in metres).
    res = float(np.sqrt(abs(transform.a * transform.e)))
    if not target.is_geographic:
        res = round(res, 3)
    x0 = np.floor(transform.c / res) * res
    y0 = np.ceil(transform.f / res) * res
    width = int(np.ceil((transform.c + width * transform.a - x0) / res))
    height = int(np.ceil((y0 - (transform.f + height * transform.e)) / res))
    from affine import Affine

    dst_transform = Affine(res, 0.0, x0, 0.0, -res, y0)
    source = raster.values.astype(np.float64)
    if raster.nodata is not None and np.isfinite(raster.nodata):
        source = np.where(np.isclose(source, raster.nodata), np.nan, source)
    out = np.full((height, width), np.nan)
    reproject(
        source,
        out,
        src_transform=raster.transform(),
        src_crs=raster.crs_wkt,
        src_nodata=np.nan,
        dst_transform=dst_transform,
        dst_crs=target.to_wkt(),
        dst_nodata=np.nan,
        resampling=Resampling.bilinear,
    )
    return Raster(
        values=out,
        x0=float(x0),
        y0=float(y0),
        dx=res,
        dy=res,
        nodata=None,
        crs_wkt=target.to_wkt(),
        source=f"{raster.source} (reprojected to {describe(target)})",
    )
