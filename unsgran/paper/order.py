"""The report's first- vs second-order section (problems I and II, both schemes).

Second order (``[numerics] order = 2``: limited linear reconstruction and Heun) must keep
the dry fronts sharp and add no oscillations at the upslope shock of problem II. Besides
the run table, fronts and slices, the section measures the largest *excess* total variation
TV - 2 (max h - min h) of the centreline thickness over the outputs 0 < t <= 1.5 s: a
profile that rises once and falls once has none, and every extra wiggle (spurious
oscillations, but also a real second hump) adds twice its height.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from unsgran.paper import cases, figures
from unsgran.paper.fields import ChuteResult
from unsgran.paper.results import RUN_COLUMNS, Results, figure_link, fmt, run_row, table

ORDER_LABELS = {1: "1st", 2: "2nd"}
# Slices of the comparison figure [s]: through the shock's life for II.
ORDER_SLICES = {"I": (0.4, 0.53, 0.8, 1.0), "II": (0.4, 0.6, 0.8, 1.0)}
TV_UNTIL = 1.5  # [s]
# II's shock phase [s]: from here on the wedge has become a deposit with the shock at its
# back (it forms at 0.475 s at the paper's resolution), and extra wiggles are oscillations
# at or behind the shock, not the released wedge's shape (whose excess peaks at ~0.28 s).
SHOCK_PHASE = 0.6


def order_folder(key: str, scheme: str, order: int) -> str:
    """Where the run of problem ``key`` at ``order`` lives under OUT."""
    return f"{key}/{scheme}" if order == 1 else f"order2/{key}/{scheme}"


def excess_tv_history(run: ChuteResult) -> tuple[np.ndarray, np.ndarray]:
    """Times [s] of the outputs 0 < t <= TV_UNTIL and the excess total variation [mm] of
    the centreline thickness at each."""
    times, _, h = run.centreline_history()
    keep = (times > 0.0) & (times <= TV_UNTIL + 1e-9)
    rows = h[keep]
    tv = np.abs(np.diff(rows, axis=1)).sum(axis=1)
    return times[keep], 1e3 * (tv - 2.0 * (rows.max(axis=1) - rows.min(axis=1)))


def largest_excess(times: np.ndarray, excess: np.ndarray, since: float = 0.0) -> float:
    """Largest excess [mm] of the outputs after ``since`` [s] (NaN if there are none)."""
    after = excess[times > since]
    return float(after.max()) if after.size else float("nan")


def run_excess_tv(run: ChuteResult, since: float = 0.0) -> float:
    """Largest excess total variation [mm] of the centreline thickness, since < t <= TV_UNTIL."""
    return largest_excess(*excess_tv_history(run), since)


def order_section(res: Results, schemes: Sequence[str]) -> str:
    """Tables, figures and measured differences of first vs second order."""
    lines = [
        "## First vs second order (problems I and II)",
        "",
        "Second order: limited linear reconstruction (Barth–Jespersen) and Heun time stepping, "
        "same meshes and cases. Excess TV: the largest total variation of the centreline "
        f"thickness beyond that of one rise and one fall, over the outputs 0 < t ≤ {TV_UNTIL:g} s "
        f"(oscillations raise it); for II also over t > {SHOCK_PHASE:g} s, the shock's phase.",
        "",
    ]
    for key in cases.ORDER_PROBLEMS:
        runs = [
            (s, order, order_folder(key, s, order))
            for s in schemes
            for order in (1, 2)
            if res.get(order_folder(key, s, order)) is not None
        ]
        if not any(order == 2 for _, order, _ in runs):
            continue
        labels = [f"{cases.SCHEME_LABELS[s]} {ORDER_LABELS[o]}" for s, o, _ in runs]
        rows = [run_row(lab, res.get(f), res.outcome(f)) for lab, (_, _, f) in zip(labels, runs, strict=True)]
        lines += [f"### Problem {key}", "", table(RUN_COLUMNS, rows), ""]
        extra = []
        for lab, (_, _, f) in zip(labels, runs, strict=True):
            m = res.get(f)
            with res.result(f, key) as run:
                times, excess = excess_tv_history(run)
            text = f"{lab}: excess TV {largest_excess(times, excess):.2f} mm"
            if key == "II":
                text += f" ({largest_excess(times, excess, SHOCK_PHASE):.2f} mm after {SHOCK_PHASE:g} s)"
            if key == "II" and m.shock is not None:
                text += (
                    f", shock forms {fmt(m.shock.formation_time, '.3f')} s, "
                    f"disappears {fmt(m.shock.disappearance_time, '.3f')} s"
                )
            extra.append(f"- {text}")
        lines += extra + [""]
        lines.append(_figures(res, key, runs, labels))
        lines.append("")
    return "\n".join(lines)


def _figures(res: Results, key: str, runs, labels: Sequence[str]) -> str:
    fig_dir = res.out / "figures"
    ms = [res.get(f) for _, _, f in runs]
    parts = []
    path = figures.front_tail_figure(
        ms, fig_dir / f"{key}_order_front_tail.png", f"Problem {key}, 1st vs 2nd order", labels
    )
    parts.append(figure_link(path, res.out, f"Problem {key}: front and tail, first vs second order"))
    results = [res.result(f, key) for _, _, f in runs]
    try:
        columns = list(zip(labels, results, strict=True))
        path = figures.slice_figure(
            columns, ORDER_SLICES[key], fig_dir / f"{key}_order_slices.png", f"Problem {key}", per_panel=2
        )
        parts.append(figure_link(path, res.out, f"Problem {key}: vertical slices, first vs second order"))
        if key == "II":
            cols = [(lab, r, m) for lab, r, m in zip(labels, results, ms, strict=True)]
            path = figures.shock_figure(cols, fig_dir / "II_order_shock.png", "Problem II, 1st vs 2nd order")
            parts.append(figure_link(path, res.out, "Problem II: centreline h(s, t), first vs second order"))
    finally:
        for r in results:
            r.close()
    return "\n".join(parts)
