"""The report of an analysis: the table (CSV, Markdown), the profiles (CSV), the path
(GeoJSON) and the figures (matplotlib, Agg): the thalweg profile and a plan-view map.

Every file is written atomically (a temporary file renamed into place).
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import numpy as np

from unsgran.analysis.metrics import Analysis
from unsgran.analysis.run import RunData
from unsgran.io.atomic import write_text_atomic

#: Table rows of the Markdown report: (key of Analysis.row(), label, format).
MARKDOWN_ROWS = (
    ("threshold_m", "threshold [m]", "{:.3g}"),
    ("path", "path", "{}"),
    ("runout_length_m", "runout length from the release top [m]", "{:.1f}"),
    ("runout_station_m", "runout point: station along the path [m]", "{:.1f}"),
    ("runout_x_m", "runout point x [m]", "{:.1f}"),
    ("runout_y_m", "runout point y [m]", "{:.1f}"),
    ("runout_z_m", "runout point z [m]", "{:.1f}"),
    ("release_top_z_m", "release top z [m]", "{:.1f}"),
    ("drop_height_m", "drop height [m]", "{:.1f}"),
    ("alpha_deg", "travel angle α [°]", "{:.2f}"),
    ("com_travel_m", "centre of mass: travel along the path [m]", "{:.1f}"),
    ("com_drop_m", "centre of mass: drop [m]", "{:.1f}"),
    ("com_angle_deg", "centre-of-mass angle [°]", "{:.2f}"),
    ("affected_area_m2", "affected area (h_max ≥ threshold) [m²]", "{:.4g}"),
    ("release_volume_m3", "release volume [m³]", "{:.5g}"),
    ("deposit_volume_m3", "deposit volume (last output) [m³]", "{:.5g}"),
    ("outflow_volume_m3", "volume that left the domain [m³]", "{:.4g}"),
    ("inflow_volume_m3", "volume that entered through inflow boundaries [m³]", "{:.5g}"),
    ("max_thickness_m", "largest peak thickness [m]", "{:.3g}"),
    ("max_speed_ms", "largest peak speed [m/s]", "{:.3g}"),
    ("max_pressure_kpa", "largest peak pressure [kPa]", "{:.4g}"),
)


def table_csv(analyses: list[Analysis]) -> str:
    """One row per run, the columns of :meth:`Analysis.row`."""
    rows = [a.row() for a in analyses]
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=list(rows[0]), lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in row.items()})
    return buffer.getvalue()


def table_markdown(analyses: list[Analysis]) -> str:
    """One column per run, one row per quantity (labels with units)."""
    rows = [a.row() for a in analyses]
    lines = ["| | " + " | ".join(str(r["run"]) for r in rows) + " |", "|---" * (len(rows) + 1) + "|"]
    for key, label, fmt in MARKDOWN_ROWS:
        cells = [fmt.format(r[key]) if not _nan(r[key]) else "—" for r in rows]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _nan(v) -> bool:
    return isinstance(v, float) and not math.isfinite(v)


def profile_csv(analysis: Analysis) -> str:
    """The along-path profile: station, x, y, terrain z and the peak fields."""
    p = analysis.profile
    lines = ["station_m,x_m,y_m,z_m,peak_thickness_m,peak_speed_ms,peak_pressure_kpa"]
    for k in range(len(p.s)):
        values = (p.s[k], *p.xy[k], p.z[k], p.thickness[k], p.speed[k], p.pressure[k])
        lines.append(",".join("" if not math.isfinite(v) else f"{v:.6g}" for v in values))
    return "\n".join(lines) + "\n"


def write_path(analysis: Analysis, path: Path, crs_wkt: str | None) -> Path:
    """The path used and its runout point, as GeoJSON (layer of lines and points)."""
    import pyogrio
    import shapely

    from unsgran.io.export_files import atomic_with_suffix

    runout = shapely.Point(analysis.runout_xyz[:2])
    top = shapely.Point(analysis.top_xyz[:2])
    with atomic_with_suffix(path) as temporary:
        pyogrio.raw.write(
            temporary,
            geometry=np.array(shapely.to_wkb([analysis.path, runout, top]), dtype=object),
            field_data=[np.array(["path", "runout point", "release top"], dtype=object)],
            fields=["what"],
            crs=crs_wkt,
            driver="GeoJSON",
            geometry_type="Unknown",
        )
    return path


def profile_figure(analyses: list[Analysis], path: Path) -> Path:
    """The thalweg profile: terrain, travel-angle lines, energy height z + v^2/2g and the
    runout points on top; peak thickness, speed and pressure along the path below."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(4, 1, figsize=(8.5, 10.0), sharex=True, height_ratios=(2.2, 1, 1, 1))
    first = analyses[0].profile
    axes[0].plot(first.s, first.z, color="0.3", lw=1.5, label="terrain along the path")
    for k, a in enumerate(analyses):
        colour = f"C{k}"
        p = a.profile
        tag = f"{a.name}: " if len(analyses) > 1 else ""
        energy = p.z + np.nan_to_num(p.speed, nan=0.0) ** 2 / (2 * a.gravity_m_s2)
        energy = np.where(np.isfinite(p.thickness) & (p.thickness >= a.threshold_m), energy, np.nan)
        axes[0].plot(p.s, energy, color=colour, lw=1.0, ls=":", label=f"{tag}z + v²/2g (peak speed)")
        axes[0].plot(
            [a.top_s_m, a.runout_s_m],
            [a.top_xyz[2], a.runout_xyz[2]],
            color=colour,
            lw=1.2,
            ls="--",
            label=f"{tag}energy line, α = {a.alpha_deg:.1f}°",
        )
        axes[0].plot([a.runout_s_m], [a.runout_xyz[2]], "v", color=colour, ms=8)
        axes[0].plot([a.top_s_m], [a.top_xyz[2]], "^", color=colour, ms=7)
        for ax, values in zip(axes[1:], (p.thickness, p.speed, p.pressure), strict=True):
            ax.plot(p.s, values, color=colour, lw=1.2, label=a.name)
            ax.axvline(a.runout_s_m, color=colour, lw=0.8, ls="--")
    axes[0].set_ylabel("elevation [m]")
    axes[0].legend(fontsize=8, loc="upper right")
    axes[0].set_title(f"Thalweg profile ({analyses[0].path_source}); ▲ release top, ▼ runout point")
    axes[1].axhline(analyses[0].threshold_m, color="0.5", lw=0.8, ls=":")
    for ax, label in zip(
        axes[1:], ("peak thickness [m]", "peak speed [m/s]", "peak pressure [kPa]"), strict=True
    ):
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    if len(analyses) > 1:
        axes[1].legend(fontsize=8)
    axes[-1].set_xlabel("station along the path [m] (plan view)")
    lo = min(a.top_s_m for a in analyses)
    hi = max(a.runout_s_m for a in analyses)
    pad = 0.25 * (hi - lo) + 1e-9
    axes[-1].set_xlim(max(lo - pad, float(first.s[0])), min(hi + pad, float(first.s[-1])))
    fig.tight_layout()
    return _save(fig, path)


def map_figure(analysis: Analysis, run: RunData, path: Path) -> Path:
    """Plan view: peak thickness, the affected area's edge, the path and its runout point."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.tri import Triangulation

    tri = Triangulation(run.nodes[:, 0], run.nodes[:, 1], run.faces)
    fig, ax = plt.subplots(figsize=(8.0, 6.5))
    ax.tricontour(tri, run.nodes[:, 2], levels=20, colors="0.6", linewidths=0.5)
    shown = np.ma.masked_less(run.h_max, analysis.threshold_m)
    image = ax.tripcolor(tri, facecolors=shown, cmap="viridis")
    fig.colorbar(image, ax=ax, label=f"peak thickness [m] (≥ {analysis.threshold_m:g} m)")
    line = np.asarray(analysis.path.coords)
    ax.plot(line[:, 0], line[:, 1], "r-", lw=1.2, label=f"path ({analysis.path_source})")
    ax.plot(*analysis.runout_xyz[:2], "rv", ms=9, label="runout point")
    ax.plot(*analysis.top_xyz[:2], "r^", ms=8, label="release top")
    # The flow and its surroundings: the affected and released faces, padded by half their size
    shown_faces = (run.h_max >= analysis.threshold_m) | (run.h[0] > 0)
    xy = run.nodes[run.faces[shown_faces]].reshape(-1, 3)[:, :2]
    lo, hi = xy.min(axis=0), xy.max(axis=0)
    pad = 0.5 * max(hi - lo) + 1e-9
    ax.set_xlim(max(lo[0] - pad, run.nodes[:, 0].min()), min(hi[0] + pad, run.nodes[:, 0].max()))
    ax.set_ylim(max(lo[1] - pad, run.nodes[:, 1].min()), min(hi[1] + pad, run.nodes[:, 1].max()))
    ax.set_aspect("equal")
    ax.ticklabel_format(useOffset=False, style="plain")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    # below the map: loc="best" tests every one of the faces' polygons for overlap (4 minutes
    # for 150k faces), and the map has no corner that is always empty
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=3, frameon=False)
    ax.set_title(f"{analysis.name}: peak thickness and the analysis path")
    fig.tight_layout()
    return _save(fig, path)


def _save(fig, path: Path) -> Path:
    import matplotlib.pyplot as plt

    from unsgran.io.export_files import atomic_with_suffix

    with atomic_with_suffix(path) as temporary:
        fig.savefig(temporary, dpi=120, format="png")
    plt.close(fig)
    return path


def write_report(analyses: list[Analysis], runs: list[RunData], folder: str | Path) -> list[Path]:
    """Write ``analysis.csv``, ``analysis.md``, ``profile_<run>.csv``, ``path.geojson``,
    ``profile.png`` and ``map_<run>.png`` into ``folder``; return the paths."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    written = [
        write_text_atomic(folder / "analysis.csv", table_csv(analyses)),
        write_text_atomic(folder / "analysis.md", table_markdown(analyses)),
    ]
    names = _file_names([a.name for a in analyses])
    for a, name in zip(analyses, names, strict=True):
        written.append(write_text_atomic(folder / f"profile_{name}.csv", profile_csv(a)))
    written.append(write_path(analyses[0], folder / "path.geojson", runs[0].crs_wkt))
    written.append(profile_figure(analyses, folder / "profile.png"))
    for a, run, name in zip(analyses, runs, names, strict=True):
        written.append(map_figure(a, run, folder / f"map_{name}.png"))
    return written


def _file_names(names: list[str]) -> list[str]:
    """Safe, distinct file-name parts for the runs."""
    out = []
    for k, name in enumerate(names):
        safe = "".join(c if c.isalnum() or c in "-_." else "_" for c in name) or "run"
        out.append(safe if safe not in out else f"{safe}_{k}")
    return out
