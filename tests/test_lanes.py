"""The interior edges the edge passes compute in SIMD lanes (unsgran.numerics.lanes): every
edge between two wet cells must get, bit for bit, the flux that the scalar Riemann solver
and the scheme's formulas give it, one edge at a time, whichever edges share its vector."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from conftest import G, with_bed_offset
from numba import njit, prange

from unsgran import layout as L
from unsgran.geometry import rectangle
from unsgran.mesh import build_mesh
from unsgran.numerics.gradient import reconstruct_lanes
from unsgran.numerics.lanes import allocate as allocate_lanes
from unsgran.numerics.lanes import compute_lanes
from unsgran.numerics.riemann import HLLC, hll, hllc
from unsgran.physics.model import IversonDenlinger, Model, SavageHutter
from unsgran.solver import Numerics, Simulation


@pytest.fixture(scope="module")
def bumpy():
    """Unstructured rectangle 1.2 m x 0.8 m on a 25-degree slope with a bed bump, ~2,000
    triangles (8 blocks of edges): the potentials differ across every edge."""
    raw = rectangle(1.2, 0.8, 0.03, slope_deg=25.0)
    x, y = raw.nodes[:, 0], raw.nodes[:, 1]
    bump = 0.02 * np.exp(-((x - 0.6) ** 2 + (y - 0.4) ** 2) / 0.05)
    return build_mesh(with_bed_offset(raw, bump), reorder=True)


def _rotate(u1, u2, n1, n2):
    return u1 * n1 + u2 * n2, -u1 * n2 + u2 * n1


def _unrotate(vn, vt, n1, n2):
    return vn * n1 - vt * n2, vn * n2 + vt * n1


def _expected(e, st, prim, order, solver, nu):
    """Edge e's eflux row and rate, one edge at a time in Python floats (IEEE double, the
    operations of the scheme in the kernels' order): the balanced or reconstructed edge
    states, the scalar solver, the fluctuations F - f(q_c) + s_c rotated into each side."""
    cgeo, egeo = st.geo.cgeo, st.geo.egeo
    left, right = (int(c) for c in st.geo.edge_cells[e])
    nl1, nl2, nr1, nr2 = (float(v) for v in egeo[e, L.E_NL1 : L.E_NR2 + 1])
    length = float(egeo[e, L.E_LEN])

    def potential(c):
        return float(cgeo[c, L.C_PHI]) + float(cgeo[c, L.C_GN]) * float(cgeo[c, L.C_B])

    def edge_potential(c):
        return float(egeo[e, L.E_PHI]) + float(cgeo[c, L.C_GN]) * float(egeo[e, L.E_B])

    h = {c: float(prim[c, L.P_H]) for c in (left, right)}
    kg = {c: float(prim[c, L.P_KG]) for c in (left, right)}
    un = {}
    ut = {}
    for c, n1, n2 in ((left, nl1, nl2), (right, nr1, nr2)):
        un[c], ut[c] = _rotate(float(prim[c, L.P_U1]), float(prim[c, L.P_U2]), n1, n2)
    p = {c: float(prim[c, L.P_P]) for c in (left, right)}
    states = {}
    if order == 2:
        for side, c in enumerate((left, right)):
            he, une, ute, pe = (float(v) for v in st.buf.recon[e, side])
            source = 0.5 * (h[c] + he) * 1.0 * (edge_potential(c) - potential(c))
            states[c] = (he, une, ute, pe, source)
    else:
        star = max(potential(left), potential(right))
        for c in (left, right):
            alpha = float(st.buf.balance[c]) if kg[c] > 0.0 else 0.0
            he = h[c]
            if alpha > 0.0:
                he = max(h[c] - alpha * (star - potential(c)) / kg[c], 0.0)
            source = 0.5 * kg[c] * (h[c] * h[c] - he * he) + (1.0 - alpha) * h[c] * (
                edge_potential(c) - potential(c)
            )
            states[c] = (he, un[c], ut[c], p[c], source)
    hle, unle, utle, ple, sl = states[left]
    hre, unre, utre, pre, sr = states[right]
    am_h, am_n, am_t, am_p, ap_h, ap_n, ap_t, ap_p, smax = solver(
        hle, unle, utle, ple, kg[left], hre, unre, utre, pre, kg[right]
    )

    def flux(hh, vn, vt, pp, k):
        q = hh * vn
        return q, q * vn + 0.5 * k * hh * hh, q * vt, q * pp

    fe0, fe1, fe2, fe3 = flux(hle, unle, utle, ple, kg[left])
    fl = flux(h[left], un[left], ut[left], p[left], kg[left])
    fr = flux(h[right], un[right], ut[right], p[right], kg[right])
    flux_n, flux_t = fe1 + am_n, fe2 + am_t
    ml1, ml2 = _unrotate(flux_n - fl[1] + sl, flux_t - fl[2], nl1, nl2)
    mr1, mr2 = _unrotate(fr[1] - flux_n - sr, fr[2] - flux_t, nr1, nr2)
    row = np.zeros(st.buf.eflux.shape[1])  # with the rest test's columns where it runs
    row[L.F_MASS] = length * (fe0 + am_h)
    row[L.F_PORE] = length * (fe3 + am_p)
    row[L.F_ML1], row[L.F_ML2] = length * ml1, length * ml2
    row[L.F_MR1], row[L.F_MR2] = length * mr1, length * mr2
    row[L.F_DIV] = 0.5 * length * (un[left] + un[right])
    row[L.F_UT] = 0.5 * length * (ut[left] + ut[right])

    def stress(c):
        return float(cgeo[c, L.C_GN]) * h[c] * (1.0 - float(prim[c, L.P_LAM]))

    row[L.F_SIG] = 0.5 * length * (stress(left) + stress(right))
    if row.size == L.N_EFLUX_REST:
        row[L.F_DL], row[L.F_DR] = length * am_n, length * ap_n
    rate_scale = 1.0 / min(float(cgeo[left, L.C_INRAD]), float(cgeo[right, L.C_INRAD]))
    rate = smax * rate_scale
    if nu > 0.0:
        k = nu * length / float(egeo[e, L.E_DIST])
        dun, dut = un[right] - un[left], ut[right] - ut[left]
        a1, a2 = _unrotate(dun, dut, nl1, nl2)
        b1, b2 = _unrotate(dun, dut, nr1, nr2)
        row[L.F_ML1] -= k * h[left] * a1
        row[L.F_ML2] -= k * h[left] * a2
        row[L.F_MR1] += k * h[right] * b1
        row[L.F_MR2] += k * h[right] * b2
        rate += 2.0 * nu * rate_scale * rate_scale
    return row, rate


MATERIALS = {
    "savage-hutter": SavageHutter(phi_bed_deg=20.0, phi_int_deg=35.0, earth_pressure="savage-hutter"),
    "iverson-denlinger": IversonDenlinger(phi_bed_deg=20.0, phi_int_deg=35.0, fluid_viscosity=50.0),
}


@pytest.mark.parametrize("material", sorted(MATERIALS))
@pytest.mark.parametrize("riemann", ["hllc", "hll"])
@pytest.mark.parametrize("order", [1, 2])
def test_lanes_give_each_wet_edge_the_scalar_flux(bumpy, material, riemann, order):
    model = Model(MATERIALS[material], gravity=G)
    sim = Simulation(bumpy, model, Numerics(riemann=riemann, order=order), {})
    c = bumpy.cell_centroid
    r2 = ((c[:, 0] - 0.45) / 0.3) ** 2 + ((c[:, 1] - 0.4) / 0.25) ** 2
    sim.set_state(np.clip(0.05 * (1.0 - r2), 0.0, None))  # a cap, dry around it
    for _ in range(15):  # moving, with fronts, varied velocities and alpha
        sim.step(1.0)
    st, prim = sim.stepper, sim.state.prim
    st.prepare(prim, sim.time, st.no_skip)
    st.edge_kernel(prim, st.geo, st.par, st.buf, st.no_skip)
    nu = float(model.phys[L.PH_VISC])
    assert (nu > 0.0) == (material == "iverson-denlinger")
    solver = hllc if riemann == "hllc" else hll
    h = prim[:, L.P_H]
    left, right = st.geo.edge_cells[: st.geo.n_interior].T
    wet = np.flatnonzero((h[left] > st.par.h_dry) & (h[right] > st.par.h_dry))
    if order == 2:  # the edges that fall back to first order keep the balanced states
        wet = wet[(st.buf.recon[wet, 0, L.RE_H] >= 0.0) & (st.buf.recon[wet, 1, L.RE_H] >= 0.0)]
    assert wet.size > 500, wet.size  # several blocks' worth of lanes
    moving = np.hypot(prim[:, L.P_U1], prim[:, L.P_U2])
    assert math.isfinite(moving.max()) and moving.max() > 0.1
    assert st.buf.eflux.shape[1] == L.N_EFLUX_REST  # static friction: the rest test's columns
    for e in wet:
        row, rate = _expected(e, st, prim, order, solver, nu)
        assert np.array_equal(st.buf.eflux[e], row), (e, st.buf.eflux[e] - row)
        assert st.buf.rate[e] == rate, e


# Compiled as the passes are (a parallel loop, NumPy's error model): outside a parallel
# loop Numba 0.68 leaves math.sqrt a call of libm's sqrt, which LLVM does not vectorise.
@njit(cache=False, parallel=True, error_model="numpy")
def _edge_loop(solver, lanes, n):
    for _ in prange(1):
        compute_lanes(solver, lanes, n)


@njit(cache=False, parallel=True, error_model="numpy")
def _cell_loop(lanes, n, how, cell_edges, cell_edge_side, recon, balance):
    for _ in prange(1):
        reconstruct_lanes(lanes, n, how, cell_edges, cell_edge_side, 1.0, recon, balance)


def _vector_ops(dispatcher) -> set[str]:
    """The vector square roots and divisions in the optimised LLVM IR of ``dispatcher``'s
    one compiled signature (with the per-item functions it inlines)."""
    ir = dispatcher.inspect_llvm(dispatcher.signatures[0])
    return set(re.findall(r"llvm\.sqrt\.v\d+f64", ir)) | set(re.findall(r"fdiv(?: \w+)* <\d+ x double>", ir))


def test_the_lane_loops_compile_to_simd():
    """Each lane loop is vectorised (an x86-64 or ARM target has at least 2 float64 lanes):
    a branch LLVM cannot turn into a select, or a buffer whose stride it does not know,
    would leave the scalar loop, the results unchanged and the edge pass slower."""
    x, y, items = allocate_lanes(1)
    lanes = (x, y, items, 0)
    _edge_loop(HLLC, lanes, 0)
    edge_ops = _vector_ops(_edge_loop)
    assert any(op.startswith("llvm.sqrt") for op in edge_ops), edge_ops  # the wave speeds
    assert any(op.startswith("fdiv") for op in edge_ops), edge_ops
    geometry = np.zeros((1, 3), dtype=np.int32)
    how = (1e-6, 1.0, False)
    _cell_loop(lanes, 0, how, geometry, geometry.astype(np.uint8), np.zeros((1, 2, 4)), np.zeros(1))
    assert any(op.startswith("fdiv") for op in _vector_ops(_cell_loop))  # the limiters
