"""The paper's statements about its results (section 4.3), checked against our numbers.

Each check gives the paper's claim, what we measured and a verdict: ``agrees``,
``does not agree`` or ``partly``. The claims are quoted or closely paraphrased from
section 4.3; the quantities are those of :mod:`unsgran.paper.metrics`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from unsgran.paper.metrics import RunMetrics

WP, FS = "wave-propagation", "fractional-step"
FASTER = 1.1  # "significantly higher" bulk velocity: a WP/FS ratio of at least this
PAPER_SHOCK = {WP: (0.4, 1.05), FS: (0.55, 1.3)}  # formation, disappearance [s] (problem II)


def at(m: RunMetrics, series: list[float], t: float) -> float:
    """Value of a per-output series at the output nearest t [s] (the last one after a stop)."""
    times = np.asarray(m.times_s)
    if t > times[-1]:  # the run stopped at rest: the last state holds
        return float(series[-1])
    return float(series[int(np.argmin(np.abs(times - t)))])


def moving_at(m: RunMetrics, t: float) -> bool:
    """Anything still moving at time t [s]?"""
    return not (m.at_rest and m.time_to_rest_s <= t + 1e-9)


def verdict(ok: bool | None) -> str:
    return {True: "**agrees**", False: "**does not agree**", None: "**partly**"}[ok]


def _rest(m: RunMetrics) -> str:
    if m.at_rest:
        return f"at rest at {m.time_to_rest_s:.2f} s"
    return f"not at rest by {m.end_time_s:.2f} s (creep {m.creep_speed_m_s:.3f} m/s)"


def _faster(ms: Mapping[str, RunMetrics], times: tuple[float, ...]) -> tuple[str, bool | None]:
    """Is the WP bulk clearly faster than the FS bulk (by ≥ 10 %) at the given times?

    Agrees if it is at every time, does not agree if it is at none (the schemes' bulk
    speeds then lie within 10 % of each other or FS is faster), partly otherwise.
    """
    wp, fs = ms[WP], ms[FS]
    parts, faster = [], []
    for t in times:
        bw, bf = at(wp, wp.bulk_speed_m_s, t), at(fs, fs.bulk_speed_m_s, t)
        fw, ff = at(wp, wp.front_s, t), at(fs, fs.front_s, t)
        ratio = bw / bf if bf > 0 else float("inf")
        parts.append(
            f"t = {t:g} s: bulk speed WP {bw:.3f} / FS {bf:.3f} m/s (ratio {ratio:.2f}), "
            f"front WP {fw:.3f} / FS {ff:.3f} m"
        )
        faster.append(ratio >= FASTER)
    ok = True if all(faster) else (False if not any(faster) else None)
    return "; ".join(parts), ok


def _runouts(ms: Mapping[str, RunMetrics]) -> str:
    wp, fs = ms[WP], ms[FS]
    cells = abs(wp.runout_m - fs.runout_m) / wp.cell_size_m
    ok = cells <= 3
    return (
        f"- Paper (conclusions): almost no difference between the schemes' total propagation distances. "
        f"Here: runout WP {wp.runout_m:.3f} m, FS {fs.runout_m:.3f} m, {cells:.1f} cells apart — "
        f"{verdict(ok)}."
    )


def problem_I(ms: Mapping[str, RunMetrics]) -> list[str]:
    lines = []
    if WP in ms:
        wp = ms[WP]
        rest_ok = wp.at_rest and 1.5 <= wp.time_to_rest_s <= 2.0
        still = moving_at(wp, 1.5)
        front_ok = 1.5 <= wp.front_stop_time_s <= 2.0
        ok = True if rest_ok else (None if front_ok else False)
        b15, b20 = at(wp, wp.bulk_speed_m_s, 1.5), at(wp, wp.bulk_speed_m_s, 2.0)
        lines.append(
            "- Paper: WP — after 1.5 s still a slight downflowing motion; the material comes to rest "
            f"between 1.5 and 2.0 s. Here: WP {_rest(wp)}; moving at 1.5 s: {still}; bulk speed at 1.5 s "
            f"{b15:.3f} m/s, at 2.0 s {b20:.3f} m/s; the front stops at {wp.front_stop_time_s:.2f} s — "
            f"{verdict(ok)}."
        )
    if FS in ms:
        fs = ms[FS]
        lines.append(
            "- Paper: FS — still some downflowing motion after 2.0 s. Here: FS "
            f"{_rest(fs)}; bulk speed at 2.0 s {at(fs, fs.bulk_speed_m_s, 2.0):.3f} m/s — "
            f"{verdict(moving_at(fs, 2.0))}."
        )
    if WP in ms and FS in ms:
        text, ok = _faster(ms, (0.53, 0.8, 1.0))
        lines.append(
            f"- Paper: the WP bulk velocity is higher than the FS one. Here: {text} — {verdict(ok)}."
        )
        lines.append(_runouts(ms))
    return lines


def problem_II(ms: Mapping[str, RunMetrics]) -> list[str]:
    lines = []
    for scheme, (t_form, t_gone) in PAPER_SHOCK.items():
        m = ms.get(scheme)
        if m is None or m.shock is None:
            continue
        f, g = m.shock.formation_time, m.shock.disappearance_time
        if not math.isfinite(f):
            lines.append(
                f"- Paper: {scheme} shock forms ~{t_form} s, disappears ~{t_gone} s. Here: no shock "
                f"detected — {verdict(False)}."
            )
            continue
        ok = abs(f - t_form) <= 0.1 and abs(g - t_gone) <= 0.1
        near = abs(f - t_form) <= 0.2 and abs(g - t_gone) <= 0.25
        lines.append(
            f"- Paper: {scheme} shock forms after ~{t_form} s and disappears after ~{t_gone} s. Here: "
            f"forms at {f:.3f} s, disappears at {g:.3f} s (lifetime {g - f:.2f} s vs the paper's "
            f"{t_gone - t_form:.2f} s) — "
            f"{verdict(True if ok else (None if near else False))}."
        )
    if WP in ms and FS in ms and ms[WP].shock and ms[FS].shock:
        wf, ff = ms[WP].shock.formation_time, ms[FS].shock.formation_time
        if math.isfinite(wf) and math.isfinite(ff):
            lines.append(
                f"- Paper: the shock forms earlier with WP than with FS. Here: WP {wf:.3f} s, "
                f"FS {ff:.3f} s — {verdict(wf < ff)}."
            )
    if WP in ms and FS in ms:
        text, ok = _faster(ms, (0.4, 0.6, 0.8))
        lines.append(f"- Paper: the WP bulk velocity is significantly higher. Here: {text} — {verdict(ok)}.")
        lines.append(_runouts(ms))
    return lines


def problem_IV(ms: Mapping[str, RunMetrics]) -> list[str]:
    if WP not in ms or FS not in ms:
        return []
    wp, fs = ms[WP], ms[FS]
    vw, vf = at(wp, wp.runout_zone_cm3, 0.8), at(fs, fs.runout_zone_cm3, 0.8)
    return [
        "- Paper: at t = 0.8 s a lot more material has reached the runout zone with WP than with FS. Here: "
        f"volume beyond the transition at 0.8 s: WP {vw:.1f} cm³, FS {vf:.1f} cm³ — "
        f"{verdict(vw > 1.2 * vf if vf > 0 else vw > 0)}.",
        _runouts(ms),
    ]


def problem_plane(ms: Mapping[str, RunMetrics], claim: str) -> list[str]:
    if WP not in ms or FS not in ms:
        return []
    text, ok = _faster(ms, (0.4, 0.8))
    return [f"- Paper: {claim} Here: {text} — {verdict(ok)}.", _runouts(ms)]


def statements_for(key: str, ms: Mapping[str, RunMetrics]) -> str:
    """The 'paper vs here' list of one problem as Markdown."""
    if key == "I":
        lines = problem_I(ms)
    elif key == "II":
        lines = problem_II(ms)
    elif key in ("IV", "IV-bump"):
        lines = problem_IV(ms)
    elif key == "III":
        lines = problem_plane(ms, "III behaves like I (bulk faster with WP).")
    else:
        lines = problem_plane(
            ms, "V: no serious difference except that the WP velocities are significantly higher."
        )
    if not lines:
        return ""
    return "### Paper vs here\n\n" + "\n".join(lines) + "\n"
