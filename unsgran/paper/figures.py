"""Figures of the reproduction (matplotlib, no pyplot: safe with any backend).

- :func:`isopach_figure`: 1-mm isopachs of h in the (s, y) plane at the paper's time
  slices, one column per run (both schemes side by side, or hole vs bump).
- :func:`slice_figure`: vertical x–z slices along the centreline, bed profile with the
  thickness ×3 on it along the bed normal (the paper's Figs. 3-4, 6-7).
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


def _manual_layout(fig: Figure) -> None:
    """Fixed margins: the constrained layout costs seconds per many-panel figure."""
    w, h = fig.get_size_inches()
    fig.subplots_adjust(
        left=0.7 / w, right=1 - 0.2 / w, bottom=0.55 / h, top=1 - 0.8 / h, wspace=0.12, hspace=0.3
    )


def isopach_levels(h_max: float) -> np.ndarray:
    """Isopach levels [m]: 1, 2, 3, ... mm, or 1, k, 2k, ... mm when more than MAX_LEVELS
    lines would be needed (problem II is 20 cm thick at the start)."""
    step_mm = max(1, int(np.ceil(1e3 * h_max / MAX_LEVELS)))
    levels_mm = np.arange(step_mm, 1e3 * h_max + step_mm, step_mm)
    return 1e-3 * np.unique(np.concatenate([[1.0], levels_mm]))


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
    """Isopach maps: rows = time slices, columns = runs (label, result)."""
    runs = [r for _, r in columns]
    s0, s1 = _s_window(runs, slices)
    half = float(np.abs(runs[0].coords.face_y).max() + 0.5 * runs[0].coords.cell_size)
    aspect = (s1 - s0) / (2 * half)
    panel_h = max(0.55, min(2.4, 6.0 / aspect))
    panel_w = min(6.0, panel_h * aspect)
    fig = Figure(figsize=(panel_w * len(columns) + 1.0, (panel_h + 0.3) * len(slices) + 0.8))
    axes = fig.subplots(len(slices), len(columns), squeeze=False, sharex=True, sharey=True)
    _manual_layout(fig)
    for j, (label, run) in enumerate(columns):
        tri = Triangulation(run.coords.node_s, run.node_y, run.faces)
        for i, t in enumerate(slices):
            ax = axes[i, j]
            snap = run.snapshot(t)
            node_h = run.node_values(snap.h)
            if node_h.max() >= EDGE_THICKNESS:
                levels = isopach_levels(float(node_h.max()))
                ax.tricontour(tri, node_h, levels=levels, cmap="viridis", linewidths=0.5)
                ax.tricontour(tri, node_h, levels=[EDGE_THICKNESS], colors="k", linewidths=0.9)
            _decorate_plan(ax, run, obelisk)
            ax.set_xlim(s0, s1)
            ax.set_ylim(-half, half)
            ax.set_aspect("equal")
            ax.text(0.01, 0.93, snap.label, transform=ax.transAxes, fontsize=7, va="top")
            if i == 0:
                ax.set_title(label, fontsize=9)
            if j == 0:
                ax.set_ylabel("y [m]", fontsize=7)
            ax.tick_params(labelsize=7)
        axes[-1, j].set_xlabel("s (paper's x) [m]", fontsize=8)
    fig.suptitle(f"{title}: 1-mm isopachs of h (black: the 1-mm edge)", fontsize=10)
    fig.savefig(path, dpi=110)
    return path


def _surface(run: ChuteResult, t: float, s0: float, s1: float):
    """(label, bed x, bed z, top x, top z) of the centreline at time t, thickness ×HEIGHT_FACTOR."""
    snap = run.snapshot(t)
    s, h = run.centreline(snap.h)
    keep = (s >= s0) & (s <= s1)
    s, h = s[keep], h[keep]
    x, z = run.profile.xz(s)
    theta = run.profile.theta(s)
    return snap.label, x, z, x + HEIGHT_FACTOR * h * np.sin(theta), z + HEIGHT_FACTOR * h * np.cos(theta)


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
    """Vertical x–z slices along the centreline: the bed and the bed + 3 h n, to scale."""
    groups = slice_groups(slices, per_panel)
    runs = [r for _, r in columns]
    s0, s1 = _s_window(runs, slices)
    bx, bz = runs[0].profile.xz(np.linspace(s0, s1, 800))
    curves = [[[_surface(run, t, s0, s1) for t in group] for group in groups] for run in runs]
    z_top = [
        max(float(c[4].max(initial=bz.max())) for run_curves in curves for c in run_curves[i])
        for i in range(len(groups))
    ]
    heights = [max(top - bz.min(), 0.05) + 0.02 for top in z_top]
    width = float(bx.max() - bx.min())
    panel_w = 6.0
    rows_h = [panel_w * hgt / width + 0.35 for hgt in heights]
    fig = Figure(figsize=(panel_w * len(columns) + 1.0, sum(rows_h) + 0.8))
    axes = fig.subplots(len(groups), len(columns), squeeze=False, sharex=True, height_ratios=rows_h)
    _manual_layout(fig)
    for j, (label, _) in enumerate(columns):
        for i, group_curves in enumerate(curves[j]):
            ax = axes[i, j]
            ax.plot(bx, bz, color="k", lw=0.8)
            for k, (text, x, z, top_x, top_z) in enumerate(group_curves):
                colour = f"C{k % 10}"
                ax.fill(np.r_[x, top_x[::-1]], np.r_[z, top_z[::-1]], color=colour, alpha=0.35, lw=0)
                ax.plot(top_x, top_z, color=colour, lw=0.7, label=text)
            ax.set_ylim(bz.min() - 0.01, bz.min() + heights[i])
            ax.set_aspect("equal")
            ax.legend(fontsize=6, loc="upper right", frameon=False)
            ax.tick_params(labelsize=7)
            if i == 0:
                ax.set_title(label, fontsize=9)
            if j == 0:
                ax.set_ylabel("z [m]", fontsize=7)
        axes[-1, j].set_xlabel("x [m] (horizontal)", fontsize=8)
    fig.suptitle(
        f"{title}: centreline x–z slices, thickness ×{HEIGHT_FACTOR:g} along the bed normal", fontsize=10
    )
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


def shock_figure(columns: Sequence[tuple[str, ChuteResult, RunMetrics]], path: Path, title: str) -> Path:
    """s–t diagrams of the centreline thickness with the detected shock positions."""
    fig = Figure(figsize=(5.0 * len(columns), 4.6), layout="constrained")
    axes = fig.subplots(1, len(columns), squeeze=False, sharey=True)[0]
    for ax, (label, run, m) in zip(axes, columns, strict=True):
        times, s, h = run.centreline_history()
        keep = times <= min(times[-1], 2.5)
        mesh = ax.pcolormesh(s, times[keep], 1e3 * h[keep], shading="nearest", cmap="magma_r")
        if m.shock is not None and m.shock.times:
            ax.plot(m.shock.positions, m.shock.times, "c.", ms=3, label="detected jump")
            for t in (m.shock.formation_time, m.shock.disappearance_time):
                if np.isfinite(t):
                    ax.axhline(t, color="c", lw=0.8)
        ax.set_xlim(0.4, 1.4)
        ax.set_xlabel("s [m]")
        ax.set_title(label, fontsize=9)
        fig.colorbar(mesh, ax=ax, label="centreline h [mm]")
    axes[0].set_ylabel("t [s]")
    fig.suptitle(f"{title}: centreline thickness; cyan: shock, lines: formation/disappearance", fontsize=9)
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
