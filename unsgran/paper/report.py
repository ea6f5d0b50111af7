"""The Markdown report ``OUT/report.md`` with its figures in ``OUT/figures/``.

One section per problem: setup and volume check, a table per run, the figures, and the
paper's statements about that problem set against our numbers (:mod:`.statements`).
Then first vs second order (problems I and II), the grid study and the mesh-orientation
check of problem I.
"""

from __future__ import annotations

import os
import platform
from collections.abc import Sequence
from pathlib import Path

from unsgran.paper import cases, figures
from unsgran.paper.metrics import EDGE_THICKNESS
from unsgran.paper.order import order_section
from unsgran.paper.results import RUN_COLUMNS, UNSGRAN_VERSION, Results, figure_link, fmt, run_row, table
from unsgran.paper.runner import RunOutcome
from unsgran.paper.statements import statements_for


def problem_section(res: Results, key: str, schemes: Sequence[str]) -> str:
    """Setup, volumes, run table, figures and paper statements of one problem."""
    p = cases.PROBLEMS[key]
    lines = [f"## Problem {key}: {p.title}", ""]
    folders = [f"{key}/{s}" for s in schemes]
    done = [(s, f) for s, f in zip(schemes, folders, strict=True) if res.get(f) is not None]
    for f in folders:
        o = res.outcome(f)
        if o is not None and o.status in ("skipped", "failed"):
            lines += [f"**{o.label}: {o.status.upper()}** — {o.message}", ""]
    formula = cases.exact_volume_cm3(p)
    v0 = ", ".join(f"{cases.SCHEME_LABELS[s]} {res.get(f).initial_volume_cm3:.1f}" for s, f in done)
    lines += [
        f"Volume: stated {p.stated_volume_cm3:g} cm³; the initial-thickness formula integrates to "
        f"{formula:.1f} cm³ ({100 * (formula / p.stated_volume_cm3 - 1):+.1f} %); on the mesh "
        f"(cell averages, volume(t=0)): {v0 or '—'} cm³.",
        "",
    ]
    if not done:
        return "\n".join(lines)
    rows = [run_row(cases.SCHEME_LABELS[s], res.get(f), res.outcome(f)) for s, f in done]
    lines += [table(RUN_COLUMNS, rows), ""]
    lines += [_figures(res, key, done), statements_for(key, {s: res.get(f) for s, f in done}), ""]
    return "\n".join(lines)


def _figures(res: Results, key: str, done: Sequence[tuple[str, str]]) -> str:
    p = cases.PROBLEMS[key]
    fig_dir = res.out / "figures"
    fig_dir.mkdir(exist_ok=True)
    runs = [(s, res.result(f, key)) for s, f in done]
    columns = [(s, r) for s, r in runs]
    name = key.replace("-", "_")
    try:
        parts = []
        path = figures.isopach_figure(
            columns,
            p.slices,
            fig_dir / f"{name}_isopachs.png",
            f"Problem {key}",
            obelisk=p.obelisk is not None,
        )
        parts.append(
            figure_link(path, res.out, f"Problem {key}: isopachs (interval per row), schemes side by side")
        )
        per_panel = 5 if len(p.slices) > 10 else 2
        path = figures.slice_figure(
            columns, p.slices, fig_dir / f"{name}_slices.png", f"Problem {key}", per_panel
        )
        parts.append(figure_link(path, res.out, f"Problem {key}: vertical slices, h ×3"))
        ms = [res.get(f) for _, f in done]
        path = figures.front_tail_figure(
            ms, fig_dir / f"{name}_front_tail.png", f"Problem {key}", [s for s, _ in done]
        )
        parts.append(figure_link(path, res.out, f"Problem {key}: front and tail positions"))
        if key == "II":
            cols = [(s, r, res.get(f)) for (s, r), (_, f) in zip(runs, done, strict=True)]
            path = figures.shock_figure(cols, fig_dir / "II_shock.png", "Problem II")
            parts.append(figure_link(path, res.out, "Problem II: centreline h(s, t) and the detected shock"))
    finally:
        for _, r in runs:
            r.close()
    return "\n".join(parts)


def obelisk_section(res: Results, schemes: Sequence[str]) -> str:
    """Problem IV with the obelisk as a hole (wall) and as a bed bump."""
    rows = []
    for key in ("IV", "IV-bump"):
        for s in schemes:
            m = res.get(f"{key}/{s}")
            if m is not None:
                rows.append(run_row(f"{key} {cases.SCHEME_LABELS[s]}", m, res.outcome(f"{key}/{s}")))
    if not rows:
        return ""
    lines = ["## Problem IV: obelisk as a hole vs as a bump", "", table(RUN_COLUMNS, rows), ""]
    scheme = schemes[0]
    pair = [(k, f"{k}/{scheme}") for k in ("IV", "IV-bump") if res.get(f"{k}/{scheme}") is not None]
    if len(pair) == 2:
        runs = [(f"{k} {cases.SCHEME_LABELS[scheme]}", res.result(f, k)) for k, f in pair]
        try:
            path = figures.isopach_figure(
                runs,
                cases.PROBLEMS["IV"].slices,
                res.out / "figures" / "IV_hole_vs_bump.png",
                "Problem IV, hole vs bump",
                obelisk=True,
            )
        finally:
            for _, r in runs:
                r.close()
        lines.append(
            figure_link(path, res.out, f"Problem IV ({scheme}): obelisk as a hole (left), as a bump")
        )
        a, b = res.get(pair[0][1]), res.get(pair[1][1])
        lines.append(
            f"Runout hole {a.runout_m:.3f} m vs bump {b.runout_m:.3f} m "
            f"(difference {abs(a.runout_m - b.runout_m) / a.cell_size_m:.1f} cells); maximum deposit "
            f"{a.max_deposit_mm:.1f} vs {b.max_deposit_mm:.1f} mm; steps {a.steps:,} vs {b.steps:,}."
        )
    return "\n".join(lines) + "\n"


def studies_section(res: Results, quick: bool, schemes: Sequence[str]) -> str:
    """Grid study and orientation check of problem I."""
    grid = [o for o in res.outcomes if o.group == "grid"]
    main = [f"I/{s}" for s in schemes]
    ms = [res.get(o.folder) for o in grid if res.get(o.folder)] + [res.get(f) for f in main if res.get(f)]
    lines = ["## Problem I: grid study and mesh orientation", ""]
    if quick:
        lines += [
            "Quick mode: the grid study uses the coarse quick meshes (the full run uses the paper's).",
            "",
        ]
    if ms:
        ms = sorted(ms, key=lambda m: (m.scheme, -m.cell_size_m))
        header = (
            "scheme",
            "cell [mm]",
            "faces",
            "runout s [m]",
            "front stops [s]",
            "time to rest [s]",
            "creep [m/s]",
        )
        rows = [
            [
                m.scheme,
                fmt(1e3 * m.cell_size_m, ".2f"),
                f"{m.n_faces:,}",
                fmt(m.runout_m),
                fmt(m.front_stop_time_s, ".2f"),
                fmt(m.time_to_rest_s, ".2f"),
                fmt(m.creep_speed_m_s),
            ]
            for m in ms
        ]
        lines += [table(header, rows), ""]
        path = figures.grid_figure(ms, res.out / "figures" / "I_grid.png", "Problem I: grid study")
        lines.append(figure_link(path, res.out, "Problem I: runout and rest time against the cell size"))
    for o in (o for o in res.outcomes if o.group == "orientation"):
        m, ref = res.get(o.folder), res.get(f"I/{o.scheme}")
        if m is None or ref is None:
            lines.append(f"Orientation check {o.label}: {o.status} {o.message}")
            continue
        cells = abs(m.runout_m - ref.runout_m) / ref.cell_size_m
        lines += [
            f"Orientation check ({o.scheme}): structured-diagonal flume ({m.n_faces:,} faces, cell "
            f"{1e3 * m.cell_size_m:.2f} mm) runout {m.runout_m:.4f} m, tail {m.tail_final_m:.4f} m; "
            f"unstructured ({ref.n_faces:,} faces) runout {ref.runout_m:.4f} m, "
            f"tail {ref.tail_final_m:.4f} m: "
            f"runout difference {abs(m.runout_m - ref.runout_m) * 1e3:.1f} mm = {cells:.1f} cells "
            f"({'within' if cells <= 2 else 'NOT within'} two cells).",
            "",
        ]
    return "\n".join(lines)


def summary_section(res: Results, wall: float | None, quick: bool) -> str:
    lines = [
        "# Vollmöller (2004) test problems reproduced with unsgran",
        "",
        f"unsgran {UNSGRAN_VERSION}, {'QUICK (coarse meshes)' if quick else 'full (paper resolution)'} mode, "
        f"{platform.machine()} with {os.cpu_count()} cores"
        + (f"; the runs took {wall:.0f} s of wall time." if wall is not None else "."),
        "",
        f"Edge of the mass: the {EDGE_THICKNESS * 1e3:g}-mm isopach. Front/tail: largest/smallest "
        "arclength s (the paper's x) of a face with h ≥ 1 mm. Time to rest: the volume moving faster "
        f"than {cases.REST_SPEED * 1e3:g} mm/s is at most {cases.REST_FRACTION * 100:g} % of the "
        "volume, thin films included (films on the slopes, steeper than the friction angle, slide "
        "on until they reach the deposit). Moving: that volume at the last output, as a fraction "
        "of the released one, and its largest speed. "
        "Front stops: from then on the front stays within one cell of its final position. "
        "Creep: largest speed in the mass at the last output. "
        "Volume error: (final + outflow − initial) / initial.",
        "",
    ]
    bad = [o for o in res.outcomes if o.status in ("skipped", "failed")]
    for o in bad:
        lines.append(f"- **{o.label}: {o.status.upper()}** — {o.message}")
    return "\n".join(lines) + ("\n" if bad else "")


def write_report(
    out: Path,
    outcomes: Sequence[RunOutcome],
    quick: bool,
    schemes: Sequence[str] = cases.SCHEMES,
    wall: float | None = None,
) -> Path:
    """Make the figures and write OUT/report.md; returns its path."""
    res = Results(out, outcomes)
    (out / "figures").mkdir(exist_ok=True)
    problems = [k for k in cases.PROBLEMS if any(o.problem == k and o.group == "main" for o in outcomes)]
    parts = [summary_section(res, wall, quick)]
    parts += [problem_section(res, key, schemes) for key in problems]
    if "IV" in problems or "IV-bump" in problems:
        parts.append(obelisk_section(res, schemes))
    if any(o.group == "order2" for o in outcomes):
        parts.append(order_section(res, schemes))
    if any(o.group in ("grid", "orientation") for o in outcomes):
        parts.append(studies_section(res, quick, schemes))
    path = out / "report.md"
    path.write_text("\n".join(parts))
    return path
