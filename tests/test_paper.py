"""`unsgran paper`: the paper's cases, the metrics, and a quick run of everything."""

from __future__ import annotations

import json
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import dblquad, quad

from unsgran.case import Case
from unsgran.cli import main
from unsgran.errors import CaseError
from unsgran.paper import cases, metrics
from unsgran.paper.fields import ChuteResult
from unsgran.paper.figures import (
    distinct_slices,
    interval_text,
    isopach_levels,
    isopach_step_mm,
    shock_colour_limit,
    slice_factor,
)
from unsgran.paper.metrics import edge_positions, front_stop_time, shock_candidates
from unsgran.paper.order import SHOCK_PHASE, run_excess_tv
from unsgran.paper.statements import PAPER_SHOCK

ROOT = Path(__file__).resolve().parents[1]


def saturated_model_available() -> bool:
    try:
        Case.from_dict(cases.case_dict("V", "wave-propagation", "/nonexistent"))
    except CaseError:
        return False
    return True


# --- cases -----------------------------------------------------------------------------


@pytest.mark.parametrize("key", list(cases.PROBLEMS))
def test_example_files_are_the_generated_cases(key):
    path = cases.example_path(ROOT, key)
    assert path.read_text() == cases.example_toml(key), f"regenerate {path} with cases.example_toml"
    data = tomllib.loads(path.read_text())
    assert "size" not in data["mesh"]["build"]  # the builders' default: the paper's resolution
    assert data["time"]["stop_at_rest"] is True
    assert data["boundaries"]["upslope"] == data["boundaries"]["downslope"] == "open"


@pytest.mark.parametrize("key", [k for k in cases.PROBLEMS if k != "V"])
def test_dry_cases_resolve_with_table_1(key):
    case = Case.from_dict(cases.case_dict(key, "fractional-step", "/nonexistent", quick=True))
    mat = case["material"]
    assert (mat["phi_bed"], mat["phi_int"], mat["density"]) == (29.0, 40.0, 1600.0)
    assert mat["earth_pressure"] == "savage-hutter"


def test_wedge_volume_formula():
    def h(s):
        return 0.879897 * np.sin(np.pi * (s - 0.58)) - 0.3 * np.sin(2 * np.pi * (s - 0.58))

    area, _ = quad(h, 0.58, 0.635)
    assert cases.exact_volume_cm3("I") == pytest.approx(1e6 * 0.2 * area, rel=1e-12)
    assert cases.exact_volume_cm3("II") == pytest.approx(5e6 * 0.2 * area, rel=1e-12)
    assert cases.exact_volume_cm3("I") == pytest.approx(269.57, abs=0.01)  # the paper says 290


@pytest.mark.parametrize("key, h0", [("III", 0.0265), ("IV", 0.07)])
def test_cap_volume_formula(key, h0):
    def h(y, s):
        return max(0.0, h0 * (1 - (s - 0.5) ** 2 / 0.01 - y**2 / 0.0049))

    volume, _ = dblquad(h, 0.4, 0.6, -0.07, 0.07, epsabs=1e-12)
    assert cases.exact_volume_cm3(key) == pytest.approx(1e6 * volume, rel=1e-6)


def test_quick_meshes_are_coarser_and_land_in_the_mesh_folder(tmp_path):
    d = cases.case_dict("IV", "wave-propagation", tmp_path / "meshes", quick=True)
    assert Path(d["mesh"]["file"]).parent == tmp_path / "meshes"
    assert d["mesh"]["build"]["size"] > cases.PAPER_SIZE["plane"]
    assert d["boundaries"]["obelisk"] == "wall"


def test_a_case_that_does_not_resolve_is_reported_skipped(tmp_path):
    from unsgran.paper.runner import RunSpec, run_all

    case = cases.case_dict("V", "wave-propagation", tmp_path / "meshes", quick=True)
    case["material"]["model"] = "no-such-model"
    lines = []
    (outcome,) = run_all(
        [RunSpec("main", "V", "wave-propagation", "V/wp", case, "V wp")], tmp_path, echo=lines.append
    )
    assert outcome.status == "skipped" and "no-such-model" in outcome.message
    assert any("SKIPPED" in line for line in lines)
    assert json.loads((tmp_path / "runs.json").read_text())[0]["status"] == "skipped"


def test_an_interrupted_paper_run_keeps_the_list_of_finished_runs(tmp_path):
    from unsgran.paper.runner import RunSpec, load_outcomes, run_all

    specs = []
    for scheme in ("wave-propagation", "fractional-step"):
        case = cases.case_dict("I", scheme, tmp_path / "meshes", size=0.05)
        case["time"] = {"end": 0.05, "output_interval": 0.05}
        specs.append(RunSpec("main", "I", scheme, f"I/{scheme}", case, f"I {scheme}"))

    def echo(line: str) -> None:
        if line.startswith("[ 2/2]") and "..." not in line:
            raise KeyboardInterrupt  # Ctrl-C just after the second run finished

    with pytest.raises(KeyboardInterrupt):
        run_all(specs, tmp_path, echo=echo)
    (done,) = load_outcomes(tmp_path)
    assert done.label == "I wave-propagation" and done.status == "ok"
    assert (tmp_path / done.metrics).exists()


def test_the_longest_runs_go_first_and_equal_ones_keep_the_report_order(tmp_path):
    from unsgran.paper.runner import estimated_cost, longest_first, plan

    specs = plan(tmp_path, list(cases.PROBLEMS), cases.SCHEMES, quick=False)
    ordered = longest_first(specs)
    assert sorted(s.label for s in ordered) == sorted(s.label for s in specs)
    costs = [estimated_cost(s) for s in ordered]
    assert costs == sorted(costs, reverse=True)
    # the second-order runs (5x a step), in the report's order, then the rest; the
    # coarsest grid of the study last
    assert [s.label for s in ordered[:4]] == [s.label for s in specs if s.group == "order2"]
    assert [s.group for s in ordered[-2:]] == ["grid", "grid"]
    assert ordered[-1].label == "I fractional-step dx=7.2 mm"
    by_label = {s.label: estimated_cost(s) for s in specs}
    # same mesh and order: the end time decides (V ends at 12 s, III at 8 s)
    assert by_label["V wave-propagation"] == pytest.approx(1.5 * by_label["III wave-propagation"])
    # the structured 400 x 100 flume: about as many triangles (80,000) as problem I's mesh
    assert by_label["I wave-propagation structured 400x100"] == pytest.approx(
        by_label["I wave-propagation"], rel=0.05
    )


def test_the_pool_gets_the_runs_longest_first_and_runs_json_keeps_the_report_order(tmp_path, monkeypatch):
    from concurrent.futures import Future

    from unsgran.paper import runner

    submitted: list[str] = []

    class InlinePool:  # runs each submitted call at once, in this process
        def __init__(self, *args, **kwargs):
            pass

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            return False

        def submit(self, fn, spec, *args):
            submitted.append(spec.label)
            future = Future()
            future.set_result(fn(spec, *args))
            return future

    def no_run(spec, out, reuse):
        return runner.RunOutcome(spec.group, spec.problem, spec.scheme, spec.folder, spec.label, "skipped")

    monkeypatch.setattr(runner, "ProcessPoolExecutor", InlinePool)
    monkeypatch.setattr(runner, "prepare_mesh", lambda spec: None)
    monkeypatch.setattr(runner, "_execute_in_worker", no_run)
    specs = runner.plan(tmp_path, list(cases.PROBLEMS), cases.SCHEMES, quick=True)
    outcomes = runner.run_all(specs, tmp_path, jobs=2, echo=lambda line: None)
    assert submitted == [s.label for s in runner.longest_first(specs)] != [s.label for s in specs]
    assert [o.label for o in outcomes] == [s.label for s in specs]
    assert [o.label for o in runner.load_outcomes(tmp_path)] == [s.label for s in specs]


# --- metrics ---------------------------------------------------------------------------


def test_edge_positions_use_the_one_millimetre_isopach():
    s = np.linspace(0.0, 1.0, 11)
    h = np.array([[0, 0, 2e-3, 5e-3, 1e-3, 9e-4, 0, 0, 0, 0, 0], np.zeros(11)])
    front, tail = edge_positions(h, s)
    assert front[0] == pytest.approx(0.4) and tail[0] == pytest.approx(0.2)
    assert math.isnan(front[1]) and math.isnan(tail[1])


def test_front_stop_time():
    t = np.arange(6) * 0.5
    front = np.array([0.1, 0.5, 0.9, 1.0, 1.005, 1.006])
    assert front_stop_time(t, front, cell=0.01) == pytest.approx(1.5)


def test_shock_candidates_find_a_compressive_jump_only():
    h = np.array([0.0, 0.002, 0.004, 0.004, 0.02, 0.02, 0.02, 0.01, 0.0])
    u = np.array([0.0, 0.8, 0.8, 0.8, 0.05, 0.0, 0.0, 0.0, 0.0])
    found = shock_candidates(h, u)
    assert found.size and set(found) <= {2, 3}
    assert shock_candidates(h, np.zeros_like(u)).size == 0  # no speed drop: not a shock


def test_isopach_levels_are_millimetres():
    assert np.allclose(isopach_levels(0.0055), 1e-3 * np.arange(1, 7))
    many = isopach_levels(0.2)
    assert many[0] == pytest.approx(1e-3) and len(many) <= 32


def test_isopach_interval_and_the_title_that_states_it():
    assert isopach_step_mm(0.025) == 1 and isopach_step_mm(0.2) == 7 and isopach_step_mm(0.038) == 2
    assert interval_text([1, 1, 1]) == "1-mm isopachs"
    assert interval_text([7, 2, 1, 2]) == "isopachs every 1-7 mm (per row: see its label)"


class _Frozen:
    """A run whose outputs stop at ``last`` [s] (at rest): later snapshots repeat it."""

    def __init__(self, last: float):
        self.last = last

    def snapshot(self, t: float):
        from unsgran.paper.fields import Snapshot

        return Snapshot(t, min(t, self.last), np.zeros(1), t > self.last)


def test_slices_repeating_a_resting_deposit_are_left_out():
    slices = [0.0, 0.5, 1.0, 1.1, 1.2, 1.3, 1.4, 1.5]
    columns = [("a", _Frozen(1.07)), ("b", _Frozen(1.35))]
    assert distinct_slices(columns, slices) == [0.0, 0.5, 1.0, 1.1, 1.2, 1.3, 1.4]  # 1.5 = 1.4
    assert distinct_slices([("a", _Frozen(0.4))], slices) == [0.0, 0.5]
    assert distinct_slices([("a", _Frozen(9.0))], slices) == slices


def test_slice_exaggeration_shows_thin_rows():
    assert slice_factor(0.04, 0.3) == 3.0  # the paper's x3 where the mass is thick
    assert slice_factor(0.005, 0.3) == 10.0  # 5 mm on a 30 cm drop: x10 draws it 5 cm thick
    assert slice_factor(1e-5, 0.3) == 100.0  # at most x100
    for h in (0.001, 0.004, 0.02):
        k = slice_factor(h, 0.3)
        assert k * h >= 0.12 * 0.3 or k == 100.0


def test_shock_colour_scale_ignores_the_initial_wedge():
    from unsgran.paper.metrics import Shock

    times = np.linspace(0.0, 1.0, 11)
    h = np.full((11, 5), 0.005)
    h[:2, 1] = 0.2  # the initial wedge, 200 mm
    h[5:, 3] = 0.035  # the shock, 35 mm
    window = np.ones(5, bool)
    shock = Shock(formation_time=0.42, disappearance_time=0.9, times=[0.5], positions=[1.0])
    m = type("M", (), {"shock": shock})()
    assert shock_colour_limit(times, h, m, window) == pytest.approx(0.035)
    m.shock = None  # no shock: from a fifth of the time on
    assert shock_colour_limit(times, h, m, window) == pytest.approx(0.035)


# --- the quick run of everything -------------------------------------------------------


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    rc = main(["paper", "--quick", "--out", str(out), "-q"])
    runs = json.loads((out / "runs.json").read_text())
    return out, rc, runs


def _metrics(out: Path, run: dict) -> dict:
    return json.loads((out / run["metrics"]).read_text())


@pytest.mark.slow
def test_quick_run_writes_results_report_and_figures(quick_run):
    out, rc, runs = quick_run
    assert rc == 0, [r for r in runs if r["status"] == "failed"]
    report = (out / "report.md").read_text()
    for key in cases.PROBLEMS:
        assert f"## Problem {key}:" in report
    for run in runs:
        if run["status"] == "ok":
            assert (out / run["folder"] / "result.nc").is_file()
    for name in ("I_isopachs", "I_slices", "I_front_tail", "II_shock", "IV_hole_vs_bump", "I_grid"):
        assert (out / "figures" / f"{name}.png").stat().st_size > 10_000
    for link in (line for line in report.splitlines() if line.startswith("![")):
        assert (out / link.split("](")[1].rstrip(")")).is_file()
    assert "Orientation check" in report
    assert "| compile [s] | solve [s] | run [s] |" in report  # Numba set-up apart from the time loop
    for run in runs:
        if run["status"] == "ok":
            m = _metrics(out, run)
            assert 0 < m["compile_wall_time_s"] < m["run_wall_time_s"], run["folder"]


@pytest.mark.slow
def test_quick_run_numbers_are_finite_and_volume_is_conserved(quick_run):
    out, _, runs = quick_run
    done = [r for r in runs if r["status"] == "ok"]
    assert len(done) >= 2 * (len(cases.PROBLEMS) - 1)
    for run in done:
        m = _metrics(out, run)
        for key in (
            "runout_m",
            "max_deposit_mm",
            "front_stop_time_s",
            "initial_volume_cm3",
            "solver_wall_time_s",
        ):
            assert math.isfinite(m[key]), (run["label"], key)
        assert m["steps"] > 0
        assert abs(m["relative_volume_error"]) <= 1e-10, run["label"]
        assert 0.58 < m["runout_m"] <= 2.2


@pytest.mark.slow
def test_quick_run_problem_II_has_a_shock(quick_run):
    out, _, runs = quick_run
    for run in (r for r in runs if r["problem"] == "II" and r["group"] == "main"):
        shock = _metrics(out, run)["shock"]
        assert 0.2 < shock["formation_time"] < shock["disappearance_time"] < 2.0


@pytest.mark.slow
def test_quick_run_second_order_adds_no_oscillation_in_II_shock_phase(quick_run):
    """After 0.6 s (the deposit with the upslope shock at its back) the centreline profile
    of II at second order has at most 2.5 mm of excess total variation (measured: WP 0.98,
    FS 0.25 mm; WP 1.6 mm at the paper's resolution). Reconstructing the head everywhere
    made the thin tail drain into a ridge behind the shock: WP 11.3 mm at 0.85 s on the
    quick mesh, 22 mm at the paper's resolution."""
    out, _, runs = quick_run
    done = [r for r in runs if r["group"] == "order2" and r["problem"] == "II" and r["status"] == "ok"]
    assert {r["scheme"] for r in done} == {"wave-propagation", "fractional-step"}
    for run in done:
        with ChuteResult(out / run["folder"] / "result.nc", "II") as result:
            assert run_excess_tv(result, since=SHOCK_PHASE) <= 2.5, run["label"]


@pytest.mark.slow
def test_quick_run_problem_V_runs_or_is_reported_skipped(quick_run):
    out, _, runs = quick_run
    v = [r for r in runs if r["problem"] == "V"]
    assert len(v) == 2
    if saturated_model_available():
        assert all(r["status"] == "ok" for r in v), v
    else:
        assert all(r["status"] == "skipped" and "iverson-denlinger" in r["message"] for r in v)
        assert "V wave-propagation: SKIPPED" in (out / "report.md").read_text()


# Wave propagation on the quick meshes (unsgran paper --quick, first order): runout s [m]
# and time to rest [s] (None: not at rest by the end), to one cell and 0.25 s.
QUICK_WP = {
    "I": (1.104, 2.10),
    "II": (1.151, 1.125),
    "III": (1.074, 2.55),
    "IV": (1.076, 4.25),
    "IV-bump": (1.088, 3.90),
    "V": (1.178, None),
}


def _main_metrics(out, runs, scheme):
    return {
        r["problem"]: _metrics(out, r)
        for r in runs
        if r["group"] == "main" and r["scheme"] == scheme and r["status"] == "ok"
    }


@pytest.mark.slow
def test_quick_run_wave_propagation_numbers_are_pinned(quick_run):
    """Runout within one cell and time to rest within 0.25 s of the measured quick-mode
    numbers (docs/paper-reproduction.md): a change of the kernels that moves them shows."""
    out, _, runs = quick_run
    wp = _main_metrics(out, runs, "wave-propagation")
    assert set(wp) == set(QUICK_WP)
    for key, (runout, rest) in QUICK_WP.items():
        m = wp[key]
        assert abs(m["runout_m"] - runout) <= m["cell_size_m"], (key, m["runout_m"])
        if rest is None:
            assert not m["at_rest"], key
        else:
            assert m["at_rest"] and abs(m["time_to_rest_s"] - rest) <= 0.25, (key, m["time_to_rest_s"])


_FS_CREEPS = (
    "the fractional-step reference does not come to rest on the slopes (its homogeneous flux moves "
    "mass between resting cells of different thickness), so its front creeps on past wave "
    "propagation's: quick mode I 1.207 vs 1.104 m at 8 s, III 1.221 vs 1.074 m, IV 1.255 vs 1.076 m "
    "(docs/paper-reproduction.md). Remove once the reference comes to rest."
)


@pytest.mark.slow
@pytest.mark.parametrize(
    "problem",
    [pytest.param(key, marks=pytest.mark.xfail(strict=True, reason=_FS_CREEPS)) for key in ("I", "III", "IV")]
    + ["II"],
)
def test_quick_run_wave_propagation_and_fractional_step_run_out_within_three_cells(quick_run, problem):
    """The paper: "almost no distinct between the total propagation distances"."""
    out, _, runs = quick_run
    wp = _main_metrics(out, runs, "wave-propagation")[problem]
    fs = _main_metrics(out, runs, "fractional-step")[problem]
    assert abs(wp["runout_m"] - fs["runout_m"]) <= 3 * wp["cell_size_m"], (wp["runout_m"], fs["runout_m"])


@pytest.mark.slow
def test_quick_run_problem_II_shock_forms_and_vanishes_at_the_papers_times(quick_run):
    """Wave propagation: the upslope shock forms and vanishes within 0.15 s of the paper's
    0.4 s and 1.05 s."""
    out, _, runs = quick_run
    shock = _main_metrics(out, runs, "wave-propagation")["II"]["shock"]
    formed, gone = PAPER_SHOCK["wave-propagation"]
    assert abs(shock["formation_time"] - formed) <= 0.15, shock["formation_time"]
    assert abs(shock["disappearance_time"] - gone) <= 0.15, shock["disappearance_time"]


def _moving(out, runs, scheme):
    return [
        r["label"]
        for r in runs
        if r["status"] == "ok" and r["scheme"] == scheme and not _metrics(out, r)["at_rest"]
    ]


_CREEPS = {
    "V": "problem V (saturated) under wave propagation creeps: on the quick mesh 44 % of its volume "
    "still moves at up to 3 cm/s at 12 s (docs/paper-reproduction.md, known limitation). Remove "
    "once it comes to rest.",
}


@pytest.mark.slow
@pytest.mark.parametrize(
    "problem",
    [pytest.param(key, marks=pytest.mark.xfail(strict=True, reason=_CREEPS[key])) for key in _CREEPS]
    + [key for key in cases.PROBLEMS if key not in _CREEPS],
)
def test_quick_run_every_wave_propagation_run_comes_to_rest(quick_run, problem):
    """At rest: at most 0.1 % of the volume moves faster than 1 mm/s, thin films included
    (every run of the problem: first and second order, the grid study, the structured
    flume), but for II at second order (its own test below)."""
    out, _, runs = quick_run
    mine = [r for r in runs if r["problem"] == problem and (r["group"], problem) != ("order2", "II")]
    assert not _moving(out, mine, "wave-propagation")


@pytest.mark.slow
def test_quick_run_second_order_II_comes_to_rest(quick_run):
    out, _, runs = quick_run
    mine = [r for r in runs if r["problem"] == "II" and r["group"] == "order2"]
    assert mine and not _moving(out, mine, "wave-propagation")


@pytest.mark.slow
def test_quick_run_what_still_moves_under_wave_propagation_cannot_rest_on_its_bed(quick_run):
    """At the end of every wave-propagation run (the obelisk-as-bump run aside: its bump
    tilts the bed), what still moves faster than 1 mm/s lies on a bed steeper than its
    basal friction, tan(theta) > (1 - lambda) tan(phi_bed), where no static stress state
    holds it by itself (V's drained saturated layer with lambda = 0.6 on slopes down to
    15 deg), or is a film fed from such a bed: thinner than 1 mm and joined, through
    moving cells, to moving material on a steeper bed (IV: 14 faces on the 22-27 deg
    transition, 0.011 % of the volume, up to 0.12 mm thick)."""
    import xarray as xr

    from unsgran.geometry import profile_for

    out, _, runs = quick_run
    for run in (r for r in runs if r["group"] == "main" and r["scheme"] == "wave-propagation"):
        if run["status"] != "ok" or run["problem"] == "IV-bump":
            continue
        p = cases.PROBLEMS[run["problem"]]
        with xr.open_dataset(out / run["folder"] / "result.nc") as ds:
            coords = metrics.ChuteCoordinates.of(ds, profile_for(p.profile))
            h = ds["h"].values[-1].astype(float)
            moving = ds["speed"].values[-1] > 1e-3
            lam = ds["pore_pressure_ratio"].values[-1] if "pore_pressure_ratio" in ds else 0.0
            volume = float(ds.attrs["initial_volume_m3"])
            faces = ds["mesh2d_face_nodes"].values.astype(int)
        mu = (1.0 - lam) * math.tan(math.radians(p.material["phi_bed"]))
        steep = np.tan(coords.face_theta) > mu
        could_rest = moving & ~steep
        fed = _reached(faces, moving & steep, moving)
        label = (run["label"], int(could_rest.sum()))
        assert np.all(fed[could_rest]) and np.all(h[could_rest] < 1e-3), label
        assert (h * coords.face_area)[could_rest].sum() <= 1e-3 * volume, label


def _reached(faces: np.ndarray, start: np.ndarray, through: np.ndarray) -> np.ndarray:
    """The faces joined to the ``start`` faces by a path of edge-sharing faces that all
    lie in ``through`` (the start faces included)."""
    edges = np.sort(faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    owner = np.repeat(np.arange(len(faces)), 3)
    order = np.lexsort((edges[:, 1], edges[:, 0]))
    same = np.all(edges[order[1:]] == edges[order[:-1]], axis=1)
    pairs = np.column_stack([owner[order[:-1]][same], owner[order[1:]][same]])
    reached = start.copy()
    while True:
        grow = np.zeros_like(reached)
        for a, b in ((pairs[:, 0], pairs[:, 1]), (pairs[:, 1], pairs[:, 0])):
            grow[b[reached[a] & through[b]]] = True
        grow &= ~reached
        if not grow.any():
            return reached
        reached |= grow


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    reason="the fractional-step reference is not well balanced: its homogeneous flux moves mass "
    "between resting cells of different thickness, so deposits on the slopes creep (cm/s); see "
    "docs/paper-reproduction.md. Remove this mark if the reference scheme ever comes to rest.",
)
def test_quick_run_every_fractional_step_run_comes_to_rest(quick_run):
    out, _, runs = quick_run
    assert not _moving(out, runs, "fractional-step")


def test_shock_life_tracks_one_jump_and_ignores_a_jump_elsewhere():
    """At second order the released wedge's jump (s = 0.5 m) lasts until the transition's
    shock forms at s = 0.9 m; the two are separate tracks, and the shock's is the one
    moving upslope."""
    dt = 0.025
    times = list(np.arange(0.4, 0.9001, dt))
    wedge = [0.5 + 0.005 * i for i in range(6)]  # 0.400-0.525 s, moving down with the wedge
    shock = [0.895 - 0.005 * i for i in range(len(times) - 6)]  # 0.550-0.900 s, moving up
    formed, gone = metrics.shock_life(times, wedge + shock, dt)
    assert formed == pytest.approx(0.55) and gone == pytest.approx(0.9)
    # a gap in time also ends a track; a track moving downslope is no shock
    assert np.isnan(metrics.shock_life(times[:6], wedge, dt)[0])
    gap = times[:3] + [t + 0.2 for t in times[3:6]]
    formed, gone = metrics.shock_life(gap, [0.9, 0.89, 0.88, 0.87, 0.86, 0.85], dt)
    assert gone - formed == pytest.approx(2 * dt)
