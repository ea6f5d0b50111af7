"""Figures of the reproduction (matplotlib, no pyplot: safe with any backend).

- :func:`isopach_figure`: isopachs of h in the (s, y) plane at the paper's time slices,
  one column per run (both schemes side by side, or hole vs bump), one interval and one
  colour key per row; slices at which every run is already at rest as in the row before
  are left out.
- :func:`slice_figure`: vertical x–z slices along the centreline, bed profile with the
  thickness on it along the bed normal, ×3 (the paper's Figs. 3-4, 6-7) or more in rows
  where the flow is thin.
- :func:`front_tail_figure`: front and tail s(t) of every run of a problem.
- :func:`shock_figure`: s–t diagram of the centreline thickness with the detected shock.
- :func:`grid_figure`: runout and rest time against the cell size.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.tri import Triangulation

from unsgran.geometry import PAPER_OBELISK
from unsgran.paper.fields import ChuteResult
from unsgran.paper.metrics import EDGE_THICKNESS, RunMetrics

MAX_LEVELS = 30  # isopach lines per panel at most; the spacing grows in mm steps beyond
STYLES = {"wave-propagation": "-", "fractional-step": "--"}
COLOURS = {"wave-propagation": "tab:blue", "fractional-step": "tab:red"}
HEIGHT_FACTOR = 3.0  # thickness exaggeration of the vertical slices (as in the paper)


#: Exaggerations of the thickness in the slices: the smallest that shows a row's flow
#: at least SLICE_VISIBLE of the panel's bed drop thick.
SLICE_FACTORS = (3.0, 5.0, 10.0, 20.0, 30.0, 50.0, 100.0)
SLICE_VISIBLE = 0.12


def _manual_layout(fig: Figure, right: float = 0.2) -> None:
    """Fixed margins [in]: the constrained layout costs seconds per many-panel figure. The
    title sits in the top 0.45 in, the column titles below it."""
    w, h = fig.get_size_inches()
    fig.subplots_adjust(
        left=0.7 / w, right=1 - right / w, bottom=0.55 / h, top=1 - 0.95 / h, wspace=0.12, hspace=0.3
    )


def _suptitle(fig: Figure, text: str) -> None:
    """The figure title in the top margin, clear of the first row's titles."""
    fig.suptitle(text, fontsize=10, y=1 - 0.15 / fig.get_size_inches()[1], va="top")


def isopach_step_mm(h_max: float) -> int:
    """Isopach interval [mm]: 1 mm, or the smallest whole mm that needs at most MAX_LEVELS
    lines (problem II is 20 cm thick at the start)."""
    return max(1, int(np.ceil(1e3 * h_max / MAX_LEVELS)))


def isopach_levels(h_max: float) -> np.ndarray:
    """Isopach levels [m]: 1, 2, 3, ... mm, or 1, k, 2k, ... mm with k = :func:`isopach_step_mm`."""
    step_mm = isopach_step_mm(h_max)
    levels_mm = np.arange(step_mm, 1e3 * h_max + step_mm, step_mm)
    return 1e-3 * np.unique(np.concatenate([[1.0], levels_mm]))


def distinct_slices(columns: Sequence[tuple[str, ChuteResult]], slices: Sequence[float]) -> list[float]:
    """The slices whose snapshots differ from the previous kept slice's in some run: once
    every run has stopped at rest, later slices would repeat the same deposit."""
    kept, previous = [], None
    for t in slices:
        key = tuple(round(run.snapshot(t).time, 9) for _, run in columns)
        if key != previous:
            kept.append(t)
            previous = key
    return kept


def interval_text(steps_mm: Sequence[int]) -> str:
    """'1-mm isopachs' or 'isopachs every 1-7 mm (per row: see its label)'."""
    lo, hi = min(steps_mm), max(steps_mm)
    return f"{lo}-mm isopachs" if lo == hi else f"isopachs every {lo}-{hi} mm (per row: see its label)"


def _s_window(runs: Sequence[ChuteResult], slices: Sequence[float]) -> tuple[float, float]:
    """The s range that holds the mass at all slices of all runs, with a margin [m]."""
    lo, hi = [], []
    for run in runs:
        for t in slices:
            snap = run.snapshot(t)
            wet = snap.h >= EDGE_THICKNESS
            if wet.any():
                lo.append(run.coords.face_s[wet].min())
                hi.append(run.coords.face_s[wet].max())
    if not lo:
        return 0.0, 2.2
    return max(0.0, min(lo) - 0.05), min(2.2, max(hi) + 0.05)


def _decorate_plan(ax, run: ChuteResult, obelisk: bool) -> None:
    p = run.profile
    for s in (p.transition_start, p.transition_end):
        ax.axvline(s, color="0.6", lw=0.6, ls=":")
    if obelisk:
        for rect, ls in ((PAPER_OBELISK.ground, "-"), (PAPER_OBELISK.top, ":")):
            s0, s1, y0, y1 = rect
            ax.plot([s0, s1, s1, s0, s0], [y0, y0, y1, y1, y0], color="k", lw=0.8, ls=ls)


def isopach_figure(
    columns: Sequence[tuple[str, ChuteResult]],
    slices: Sequence[float],
    path: Path,
    title: str,
    obelisk: bool = False,
) -> Path:
    """Isopach maps: rows = time slices (repeated deposits left out), columns = runs.

    Each row has one interval (:func:`isopach_step_mm` of its thickest panel), stated in
    its label, and a colour key in mm on the right; the title states the interval(s).
    """
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import BoundaryNorm

    runs = [r for _, r in columns]
    shown = distinct_slices(columns, slices)
    s0, s1 = _s_window(runs, shown)
    half = float(np.abs(runs[0].coords.face_y).max() + 0.5 * runs[0].coords.cell_size)
    aspect = (s1 - s0) / (2 * half)
    panel_h = max(0.55, min(2.4, 6.0 / aspect))
    panel_w = min(6.0, panel_h * aspect)
    fig = Figure(figsize=(panel_w * len(columns) + 1.9, (panel_h + 0.3) * len(shown) + 0.95))
    axes = fig.subplots(len(shown), len(columns), squeeze=False, sharex=True, sharey=True)
    _manual_layout(fig, right=1.0)
    triangulations = [Triangulation(run.coords.node_s, run.node_y, run.faces) for run in runs]
    steps = []
    for i, t in enumerate(shown):
        snaps = [run.snapshot(t) for run in runs]
        node_h = [run.node_values(snap.h) for run, snap in zip(runs, snaps, strict=True)]
        row_max = max(float(h.max()) for h in node_h)
        levels = isopach_levels(max(row_max, EDGE_THICKNESS))
        step = isopach_step_mm(max(row_max, EDGE_THICKNESS))
        steps.append(step)
        norm = BoundaryNorm(1e3 * levels, 256, extend="max")
        for j, (label, run) in enumerate(columns):
            ax = axes[i, j]
            if node_h[j].max() >= EDGE_THICKNESS:
                ax.tricontour(
                    triangulations[j],
                    1e3 * node_h[j],
                    levels=1e3 * levels,
                    cmap="viridis",
                    norm=norm,
                    linewidths=0.5,
                )
                ax.tricontour(
                    triangulations[j], node_h[j], levels=[EDGE_THICKNESS], colors="k", linewidths=0.9
                )
            _decorate_plan(ax, run, obelisk)
            ax.set_xlim(s0, s1)
            ax.set_ylim(-half, half)
            ax.set_aspect("equal")
            ax.text(
                0.01, 0.93, f"{snaps[j].label}, every {step} mm", transform=ax.transAxes, fontsize=7, va="top"
            )
            if i == 0:
                ax.set_title(label, fontsize=9)
            if j == 0:
                ax.set_ylabel("y [m]", fontsize=7)
            ax.tick_params(labelsize=7)
        key = fig.colorbar(ScalarMappable(norm, "viridis"), ax=list(axes[i, :]), fraction=0.04, pad=0.01)
        key.set_label("h [mm]", fontsize=7)
        key.ax.tick_params(labelsize=6)
    for j in range(len(columns)):
        axes[-1, j].set_xlabel("s (paper's x) [m]", fontsize=8)
    dropped = len(slices) - len(shown)
    tail = f"; {dropped} later slices at rest as the last row left out" if dropped else ""
    _suptitle(fig, f"{title}: {interval_text(steps)} of h (black: the 1-mm edge){tail}")
    fig.savefig(path, dpi=110)
    return path


def _surface(run: ChuteResult, t: float, s0: float, s1: float, factor: float = HEIGHT_FACTOR):
    """(label, bed x, bed z, top x, top z, largest h [m]) of the centreline at time t,
    thickness x ``factor`` along the bed normal."""
    snap = run.snapshot(t)
    s, h = run.centreline(snap.h)
    keep = (s >= s0) & (s <= s1)
    s, h = s[keep], h[keep]
    x, z = run.profile.xz(s)
    theta = run.profile.theta(s)
    top_x, top_z = x + factor * h * np.sin(theta), z + factor * h * np.cos(theta)
    return snap.label, x, z, top_x, top_z, float(h.max(initial=0.0))


def slice_factor(h_max: float, drop: float) -> float:
    """Exaggeration of a row: the smallest of :data:`SLICE_FACTORS` that draws ``h_max`` [m]
    at least SLICE_VISIBLE x the bed's vertical drop ``drop`` [m] thick."""
    for factor in SLICE_FACTORS:
        if factor * h_max >= SLICE_VISIBLE * drop:
            return factor
    return SLICE_FACTORS[-1]


def slice_groups(slices: Sequence[float], per_panel: int) -> list[list[float]]:
    """Slices per panel; with several per panel the first (t = 0) gets its own, since the
    initial mass is much thicker than the flow (the paper's Figs. 6-7 change scale too)."""
    if per_panel == 1 or len(slices) <= per_panel:
        return [[t] for t in slices] if per_panel == 1 else [list(slices)]
    rest = list(slices[1:])
    return [[slices[0]]] + [rest[k : k + per_panel] for k in range(0, len(rest), per_panel)]


def slice_figure(
    columns: Sequence[tuple[str, ChuteResult]],
    slices: Sequence[float],
    path: Path,
    title: str,
    per_panel: int = 1,
) -> Path:
    """Vertical x–z slices along the centreline: the bed and the bed + k h n, to scale.

    k is 3 (the paper's) or, in a row whose flow would be thinner than SLICE_VISIBLE of
    the bed's drop, the next factor of :data:`SLICE_FACTORS` that shows it; the legend
    and the title say which. Slices repeating a resting deposit are left out, as in
    :func:`isopach_figure`.
    """
    shown = distinct_slices(columns, slices)
    groups = slice_groups(shown, per_panel)
    runs = [r for _, r in columns]
    s0, s1 = _s_window(runs, shown)
    bx, bz = runs[0].profile.xz(np.linspace(s0, s1, 800))
    drop = float(bz.max() - bz.min())
    thickest = [max(_surface(run, t, s0, s1)[5] for run in runs for t in group) for group in groups]
    factors = [slice_factor(h, drop) for h in thickest]
    per_row = [f", h ×{f:g}" if len(set(factors)) > 1 else "" for f in factors]
    curves = [
        [[_surface(run, t, s0, s1, factors[i]) for t in group] for i, group in enumerate(groups)]
        for run in runs
    ]
    z_top = [
        max(float(c[4].max(initial=bz.max())) for run_curves in curves for c in run_curves[i])
        for i in range(len(groups))
    ]
    heights = [max(top - bz.min(), 0.05) + 0.02 for top in z_top]
    width = float(bx.max() - bx.min())
    panel_w = 6.0
    rows_h = [panel_w * hgt / width + 0.35 for hgt in heights]
    fig = Figure(figsize=(panel_w * len(columns) + 1.0, sum(rows_h) + 0.95))
    axes = fig.subplots(len(groups), len(columns), squeeze=False, sharex=True, height_ratios=rows_h)
    _manual_layout(fig)
    for j, (label, _) in enumerate(columns):
        for i, group_curves in enumerate(curves[j]):
            ax = axes[i, j]
            ax.plot(bx, bz, color="k", lw=0.8)
            for k, (text, x, z, top_x, top_z, _) in enumerate(group_curves):
                colour = f"C{k % 10}"
                ax.fill(np.r_[x, top_x[::-1]], np.r_[z, top_z[::-1]], color=colour, alpha=0.35, lw=0)
                ax.plot(top_x, top_z, color=colour, lw=0.7, label=text + per_row[i])
            ax.set_ylim(bz.min() - 0.01, bz.min() + heights[i])
            ax.set_aspect("equal")
            ax.legend(fontsize=6, loc="upper right", frameon=False)
            ax.tick_params(labelsize=7)
            if i == 0:
                ax.set_title(label, fontsize=9)
            if j == 0:
                ax.set_ylabel("z [m]", fontsize=7)
        axes[-1, j].set_xlabel("x [m] (horizontal)", fontsize=8)
    if len(set(factors)) == 1:
        how = f"thickness ×{factors[0]:g} along the bed normal"
    else:
        listed = ", ".join(f"×{f:g}" for f in sorted(set(factors)))
        how = f"thickness along the bed normal exaggerated {listed} (per row, in the legend)"
    dropped = len(slices) - len(shown)
    tail = f"; {dropped} later slices at rest as the last one left out" if dropped else ""
    _suptitle(fig, f"{title}: centreline x–z slices, {how}{tail}")
    fig.savefig(path, dpi=110)
    return path


def front_tail_figure(runs: Sequence[RunMetrics], path: Path, title: str, labels: Sequence[str]) -> Path:
    """Front (upper curve) and tail s(t) of each run (1-mm edge)."""
    fig = Figure(figsize=(7.0, 4.2), layout="constrained")
    ax = fig.subplots()
    for k, (m, label) in enumerate(zip(runs, labels, strict=True)):
        style = STYLES.get(m.scheme, "-")
        colour = COLOURS.get(m.scheme, f"C{k}") if len(runs) <= 2 else f"C{k}"
        t = np.asarray(m.times_s)
        ax.plot(t, m.front_s, style, color=colour, label=f"{label}: front")
        ax.plot(t, m.tail_s, style, color=colour, lw=0.8, alpha=0.7, label=f"{label}: tail")
        if m.at_rest:
            ax.plot([t[-1]], [m.front_s[-1]], "o", color=colour, ms=4)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("s (paper's x) [m]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    ax.set_title(f"{title}: front and tail (1-mm edge); dot = at rest", fontsize=9)
    fig.savefig(path, dpi=110)
    return path


def shock_colour_limit(times: np.ndarray, h: np.ndarray, m: RunMetrics, window: np.ndarray) -> float:
    """Top of the shock diagram's colour scale [m]: the thickest centreline h in the s
    window after the release has collapsed (from 0.1 s before the shock forms, else after
    the first fifth of the time shown), so that the 20-40 mm shock is not pale beside the
    200 mm initial wedge. Thicker cells show in the darkest colour."""
    formation = m.shock.formation_time if m.shock is not None else float("nan")
    start = formation - 0.1 if np.isfinite(formation) else times[0] + 0.2 * (times[-1] - times[0])
    late = h[times >= start][:, window]
    return float(late.max()) if late.size and late.max() > 0 else float(h.max(initial=1e-3))


def shock_figure(columns: Sequence[tuple[str, ChuteResult, RunMetrics]], path: Path, title: str) -> Path:
    """s–t diagrams of the centreline thickness with the detected shock positions; the
    colour scale is that of the flow after the release (:func:`shock_colour_limit`)."""
    fig = Figure(figsize=(5.0 * len(columns), 4.6), layout="constrained")
    axes = fig.subplots(1, len(columns), squeeze=False, sharey=True)[0]
    s_lo, s_hi = 0.4, 1.4
    for ax, (label, run, m) in zip(axes, columns, strict=True):
        times, s, h = run.centreline_history()
        keep = times <= min(times[-1], 2.5)
        top = shock_colour_limit(times[keep], h[keep], m, (s >= s_lo) & (s <= s_hi))
        mesh = ax.pcolormesh(
            s, times[keep], 1e3 * h[keep], shading="nearest", cmap="magma_r", vmin=0.0, vmax=1e3 * top
        )
        if m.shock is not None and m.shock.times:
            ax.plot(m.shock.positions, m.shock.times, "c.", ms=3, label="detected jump")
            for t in (m.shock.formation_time, m.shock.disappearance_time):
                if np.isfinite(t):
                    ax.axhline(t, color="c", lw=0.8)
        ax.set_xlim(s_lo, s_hi)
        ax.set_xlabel("s [m]")
        ax.set_title(label, fontsize=9)
        fig.colorbar(mesh, ax=ax, label="centreline h [mm] (darkest: this or thicker)", extend="max")
    axes[0].set_ylabel("t [s]")
    fig.suptitle(
        f"{title}: centreline thickness (scale of the flow after the release); cyan: shock, "
        "lines: formation/disappearance",
        fontsize=9,
    )
    fig.savefig(path, dpi=110)
    return path


def grid_figure(rows: Sequence[RunMetrics], path: Path, title: str) -> Path:
    """Runout and rest/front-stop time against the cell size, per scheme."""
    fig = Figure(figsize=(9.0, 3.6), layout="constrained")
    ax_run, ax_time = fig.subplots(1, 2)
    for scheme in sorted({m.scheme for m in rows}):
        ms = sorted((m for m in rows if m.scheme == scheme), key=lambda m: m.cell_size_m)
        dx = [1e3 * m.cell_size_m for m in ms]
        style = dict(color=COLOURS.get(scheme), ls=STYLES.get(scheme, "-"), marker="o")
        ax_run.plot(dx, [m.runout_m for m in ms], label=scheme, **style)
        ax_time.plot(dx, [m.front_stop_time_s for m in ms], label=f"{scheme}: front stops", **style)
        ax_time.plot(
            dx, [m.time_to_rest_s for m in ms], label=f"{scheme}: all at rest", **{**style, "marker": "s"}
        )
    ax_run.set_xlabel("cell size [mm]")
    ax_run.set_ylabel("runout s [m]")
    ax_time.set_xlabel("cell size [mm]")
    ax_time.set_ylabel("t [s]")
    for ax in (ax_run, ax_time):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(title, fontsize=9)
    fig.savefig(path, dpi=110)
    return path
