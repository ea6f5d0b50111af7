"""Property-based tests of the whole scheme on random meshes and random states (hypothesis).

Meshes: jittered structured strips (every cut pattern, random node displacements up to 0.15
of a cell) on a random slope with a random cross-slope curvature. States: a random
hump with dry cells around it and a random drift-plus-swirl velocity tangent to the bed.
Checked:

- volume is conserved to round-off in a closed domain, and the budget closes with the
  outflow through an open boundary (known defect: not where the positivity safeguard
  drains a cell at the outflow — see test_budget_closes_when_an_outflow_cell_is_drained);
  the thickness never goes negative;
- turning the mesh about the vertical axis by a random angle turns the solution;
- mirroring the case (y -> -y, which also reverses every triangle's orientation and so
  renumbers every edge) mirrors the solution — to round-off, since only the order of
  the floating-point sums changes.

The common configuration (Coulomb friction 20 deg, hydrostatic earth pressure) with both
schemes and both Riemann solvers.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from reliability_helpers import single_thread

from unsgran.geometry import strip
from unsgran.geometry.structured import PATTERNS
from unsgran.layout import P_U1, P_U2, H
from unsgran.mesh import Mesh, RawMesh, build_mesh
from unsgran.physics.model import Model, SavageHutter
from unsgran.solver import Numerics, Simulation

SCHEMES = [("wave-propagation", "hllc"), ("wave-propagation", "hll"), ("fractional-step", "hllc")]
PROPERTY = settings(
    deadline=None, derandomize=True, max_examples=20, suppress_health_check=[HealthCheck.too_slow]
)


@pytest.fixture(autouse=True, scope="module")
def _one_thread():
    with single_thread():
        yield


@st.composite
def raw_meshes(draw) -> RawMesh:
    slope = math.tan(math.radians(draw(st.floats(0.0, 35.0))))
    bend = draw(st.floats(-0.5, 0.5))
    pattern = draw(st.sampled_from(PATTERNS))
    # Three nodes moving up to j each way can fold a triangle from j = 1/6 on (strip()'s
    # docstring says 0.5); 0.15 never folds.
    jitter = draw(st.floats(0.0, 0.15))
    return strip(
        1.0,
        0.4,
        draw(st.integers(4, 16)),
        n_across=draw(st.integers(2, 6)),
        pattern=pattern,
        jitter=jitter,
        seed=draw(st.integers(0, 2**16)),
        z=lambda x, y: -slope * x + bend * y * y,
    )


@st.composite
def flows(draw) -> dict:
    """Parameters of the initial hump and velocity (in the unrotated coordinates)."""
    return {
        "centre": (draw(st.floats(0.3, 0.7)), draw(st.floats(-0.1, 0.1))),
        "height": draw(st.floats(0.005, 0.1)),
        "width": draw(st.floats(0.1, 0.3)),
        "drift": (draw(st.floats(-1.0, 1.0)), draw(st.floats(-1.0, 1.0))),
        "swirl": draw(st.floats(-3.0, 3.0)),
    }


def simulation(mesh: Mesh, scheme: str, riemann: str, boundaries: dict | None = None) -> Simulation:
    return Simulation(mesh, Model(SavageHutter(20.0, 30.0)), Numerics(scheme, riemann), boundaries or {})


def initial_state(mesh: Mesh, flow: dict, to_original: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(h, cell-frame velocity) of ``flow``; ``to_original`` maps this mesh's coordinates
    back to the unrotated / unmirrored ones (the velocity is mapped forward again)."""
    c = mesh.cell_centroid @ to_original.T
    r2 = (c[:, 0] - flow["centre"][0]) ** 2 + (c[:, 1] - flow["centre"][1]) ** 2
    h = flow["height"] * np.exp(-r2 / flow["width"] ** 2)
    h[h < 0.05 * flow["height"]] = 0.0
    dx, dy = c[:, 0] - flow["centre"][0], c[:, 1] - flow["centre"][1]
    v = np.column_stack(
        [flow["drift"][0] - flow["swirl"] * dy, flow["drift"][1] + flow["swirl"] * dx, np.zeros(len(c))]
    )
    v = v @ to_original  # forward: original -> this mesh (to_original is orthogonal)
    v -= np.einsum("ij,ij->i", v, mesh.cell_normal)[:, None] * mesh.cell_normal  # tangent to the bed
    frame = np.column_stack([np.einsum("ij,ij->i", v, mesh.cell_t1), np.einsum("ij,ij->i", v, mesh.cell_t2)])
    return h, frame


def transformed(raw: RawMesh, matrix: np.ndarray) -> RawMesh:
    return dataclasses.replace(raw, nodes=raw.nodes @ matrix.T, source=f"{raw.source} transformed")


def rotation(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


MIRROR_Y = np.diag([1.0, -1.0, 1.0])


def run_fixed_steps(sims: list[Simulation], n: int) -> None:
    """The same n steps on every simulation: dt = 0.3 of the first one's initial CFL step
    (taken on a copy), which must stay below the CFL limit of every run."""
    a = sims[0]
    probe = simulation(a.mesh, a.numerics.scheme, a.numerics.riemann)
    probe.set_state(a.q[:, H], np.column_stack([a.prim[:, P_U1], a.prim[:, P_U2]]))
    dt = 0.3 * probe.step(1.0)
    for _ in range(n):
        for sim in sims:
            assume(sim.step(dt) == dt)


@pytest.mark.parametrize(("scheme", "riemann"), SCHEMES)
@PROPERTY
@given(raw=raw_meshes(), flow=flows(), open_east=st.booleans())
def test_volume_is_conserved_and_thickness_stays_non_negative(scheme, riemann, raw, flow, open_east):
    mesh = build_mesh(raw)
    sim = simulation(mesh, scheme, riemann, {"east": "open"} if open_east else None)
    h, v = initial_state(mesh, flow, np.eye(3))
    sim.set_state(h, v)
    v0 = sim.volume()
    for _ in range(60):
        sim.step(1.0)
        assert sim.q[:, H].min() >= 0.0 and np.isfinite(sim.q).all()
    if open_east and sim.drain_events:
        return  # the budget with a drained outflow cell: test_budget_closes_when_an_outflow_cell_is_drained
    assert abs(sim.volume() + sim.outflow_volume - v0) <= 1e-12 * v0
    if not open_east:
        assert sim.outflow_volume == 0.0


def test_budget_closes_when_an_outflow_cell_is_drained():
    """Found by the property test above: a thin layer leaving through an open boundary,
    whose last cell the positivity safeguard drained (the drained outflow was counted at
    its undrained value: volume + outflow drifted by 2e-7). Kept as a regression case; the
    drained-outflow path itself is exercised by
    tests/test_verification_riemann.py::test_thin_random_layers_on_a_steep_slope_stay_non_negative."""
    mesh = build_mesh(strip(1.0, 0.4, 4, n_across=3, pattern="diagonal", z=lambda x, y: -0.5 * y * y))
    sim = simulation(mesh, "wave-propagation", "hll", {"east": "open"})
    flow = {"centre": (0.5, 0.0), "height": 0.0078125, "width": 0.25, "drift": (1.0, 0.0), "swirl": 0.0}
    sim.set_state(*initial_state(mesh, flow, np.eye(3)))
    v0 = sim.volume()
    for _ in range(30):
        sim.step(1.0)
    assert abs(sim.volume() + sim.outflow_volume - v0) <= 1e-12 * v0


@pytest.mark.parametrize(("scheme", "riemann"), SCHEMES)
@PROPERTY
@given(raw=raw_meshes(), flow=flows(), angle=st.floats(0.0, 2.0 * math.pi))
def test_turning_the_mesh_turns_the_solution(scheme, riemann, raw, flow, angle):
    turn = rotation(angle)
    meshes = [build_mesh(raw), build_mesh(transformed(raw, turn))]
    sims = [simulation(m, scheme, riemann) for m in meshes]
    for sim, back in zip(sims, (np.eye(3), turn.T), strict=True):
        sim.set_state(*initial_state(sim.mesh, flow, back))
    run_fixed_steps(sims, 20)
    a, b = sims
    assert np.abs(b.q[:, H] - a.q[:, H]).max() <= 1e-11 * a.q[:, H].max()
    va, vb = a.global_velocity(), b.global_velocity() @ turn
    assert np.abs(vb - va).max() <= 1e-11 * max(np.abs(va).max(), 1e-3)


@pytest.mark.parametrize(("scheme", "riemann"), SCHEMES)
@PROPERTY
@given(raw=raw_meshes(), flow=flows())
def test_the_mirrored_case_gives_the_mirrored_result(scheme, riemann, raw, flow):
    meshes = [build_mesh(raw), build_mesh(transformed(raw, MIRROR_Y))]
    assert np.array_equal(np.sort(meshes[1].triangles, axis=1), np.sort(meshes[0].triangles, axis=1))
    sims = [simulation(m, scheme, riemann) for m in meshes]
    for sim, back in zip(sims, (np.eye(3), MIRROR_Y), strict=True):
        sim.set_state(*initial_state(sim.mesh, flow, back))
    run_fixed_steps(sims, 20)
    a, b = sims
    assert np.abs(b.q[:, H] - a.q[:, H]).max() <= 1e-11 * a.q[:, H].max()
    va, vb = a.global_velocity(), b.global_velocity() @ MIRROR_Y
    assert np.abs(vb - va).max() <= 1e-11 * max(np.abs(va).max(), 1e-3)
    speed = [np.hypot(s.prim[:, P_U1], s.prim[:, P_U2]) for s in sims]
    assert np.abs(speed[1] - speed[0]).max() <= 1e-11 * max(speed[0].max(), 1e-3)
