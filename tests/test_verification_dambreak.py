"""Dam breaks on a flat frictionless bed against the exact solutions (DESIGN.md 5).

Ritter (dry bed): h_L = 5 mm, dam at 5 m on a 10 m strip, t = 6 s (front at 7.658 m, the
5 % front at 6.766 m). Stoker (wet bed): h_L = 5 mm, h_R = 1 mm. The strip is 0.1 m wide,
two quads across, each quad cut in two triangles (alternating diagonals; also a strip
with interior nodes jittered by 30 % of a cell), so the 1-D problem is solved on
genuinely 2-D triangles. Cell values are averaged over columns of one quad length and
compared with the exact column means.

Tolerances (from the issue): at 200 cells along, relative L1 error of h < 3 % (measured
0.6-1.1 %); the front within 2 cells of the exact one at 100, 200 and 400 cells (measured
at most 1.3 cells, on the jittered strip); and the L1 error falling at each refinement
(measured orders 0.77-1.04: first order, as expected).
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import (
    SCHEMES,
    binned_profile,
    exact_bin_means,
    observed_orders,
    relative_l1,
    simulation,
)

import unsgran.exact as ex
from unsgran.geometry import strip
from unsgran.mesh import build_mesh

LENGTH, WIDTH, X_DAM, T_END = 10.0, 0.1, 5.0, 6.0
H_LEFT, H_RIGHT = 0.005, 0.001
RESOLUTIONS = (100, 200, 400)
MESHES = {"alternating": 0.0, "jittered": 0.3}


def dam_break(n_along: int, jitter: float, h_right: float, scheme: str, riemann: str):
    """Run the dam break to T_END; return column centres, column-mean h, exact column means."""
    mesh = build_mesh(strip(LENGTH, WIDTH, n_along, n_across=2, jitter=jitter, seed=7))
    x = mesh.cell_centroid[:, 0]
    sim = simulation(mesh, scheme=scheme, riemann=riemann)
    sim.set_state(np.where(x < X_DAM, H_LEFT, h_right))
    v0 = sim.volume()
    rec = sim.run(np.array([T_END]))
    assert rec.times[-1] == T_END
    assert abs(rec.volume[-1] - v0) <= 1e-12 * v0
    centres, h = binned_profile(x, rec.h[-1], mesh.cell_area, n_along, LENGTH)
    exact = exact_bin_means(lambda xs: ex.stoker(xs, T_END, H_LEFT, h_right, X_DAM)[0], n_along, LENGTH)
    return centres, h, exact


def exact_front(h_right: float, threshold: float) -> float:
    x = np.linspace(0.0, LENGTH, 200_001)
    return ex.front_position(x, ex.stoker(x, T_END, H_LEFT, h_right, X_DAM)[0], threshold)


def check_convergence(h_right, jitter, scheme, riemann, threshold):
    """L1 errors and front offsets (in cells) at each resolution; asserts the tolerances."""
    errors, fronts = [], []
    x_front = exact_front(h_right, threshold)
    for n in RESOLUTIONS:
        centres, h, exact = dam_break(n, jitter, h_right, scheme, riemann)
        errors.append(relative_l1(h, exact))
        fronts.append((ex.front_position(centres, h, threshold) - x_front) / (LENGTH / n))
    orders = observed_orders(errors)
    summary = f"L1 {np.round(errors, 5)}, front offset [cells] {np.round(fronts, 2)}, order {orders}"
    assert errors[1] < 0.03, summary
    assert np.all(np.abs(fronts) <= 2.0), summary
    assert np.all(np.diff(errors) < 0.0), summary
    assert np.all(orders > 0.5), summary  # first order; 0.5 leaves room for the jittered mesh
    return errors, fronts, orders


@pytest.mark.parametrize("mesh_kind", MESHES)
@pytest.mark.parametrize("riemann", ["hllc", "hll"])
@pytest.mark.parametrize("scheme", SCHEMES)
def test_ritter(scheme, riemann, mesh_kind):
    """Dry-bed dam break; front = where h crosses 5 % of h_L (DESIGN.md 5)."""
    check_convergence(0.0, MESHES[mesh_kind], scheme, riemann, ex.FRONT_THRESHOLD_FRACTION * H_LEFT)


@pytest.mark.parametrize("mesh_kind", MESHES)
@pytest.mark.parametrize("scheme", SCHEMES)
def test_stoker(scheme, mesh_kind):
    """Wet-bed dam break. The 5 %-of-h_L level lies below h_R, so the front here is the
    shock, taken where h crosses halfway between the middle state h_m and h_R."""
    h_middle, _, _ = ex.stoker_middle_state(H_LEFT, H_RIGHT)
    check_convergence(H_RIGHT, MESHES[mesh_kind], scheme, "hllc", 0.5 * (h_middle + H_RIGHT))


def test_stoker_shock_speed_is_right():
    """The shock of the fine run sits at x_dam + s t (Rankine-Hugoniot speed s) within one
    cell: a scheme with the wrong wave speeds would still converge in L1 slowly, but its
    shock would be off by many cells."""
    h_middle, _, speed = ex.stoker_middle_state(H_LEFT, H_RIGHT)
    centres, h, _ = dam_break(400, 0.0, H_RIGHT, "wave-propagation", "hllc")
    x_shock = ex.front_position(centres, h, 0.5 * (h_middle + H_RIGHT))
    assert abs(x_shock - (X_DAM + speed * T_END)) <= LENGTH / 400
