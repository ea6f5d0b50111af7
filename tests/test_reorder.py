"""Renumbering at load ([mesh] reorder, on by default) is invisible to users.

The solver works in a Hilbert-curve numbering of the cells and nodes; result.nc, its
checkpoints and every message naming a cell use the mesh file's numbering. A run with
reordering and one without give the same result.nc layout (node coordinates and face
connectivity exactly the file's) and the same fields up to round-off: the summation order
changes where the numbering decides it (each edge's left and right cell, the order in
which the positivity safeguard drains cells, the sums of the volume and the outflow), so
the two runs differ by a few units in the last place per step (measured on this case:
at most 4e-15 of each field's largest value after 60 steps). The test allows
:data:`RELATIVE` of each field's largest value: a millionth of float32's resolution above
that, and any misordering (a field in the solver's numbering) differs by O(1).
"""

from __future__ import annotations

import numpy as np
import pytest
from reliability_helpers import CASE, assert_same_result, patch_step, single_thread, write_case

from unsgran import diagnose
from unsgran import layout as L
from unsgran.errors import CheckpointError, NumericalError
from unsgran.io import checkpoint
from unsgran.io.checkpoint import CHECKPOINT_NAME
from unsgran.io.meshfile import read_mesh
from unsgran.runner import prepare, run

#: Largest difference allowed between a field with and without reordering, as a fraction
#: of the field's largest magnitude (see the module docstring for why).
RELATIVE = 1e-10
DOUBLE = CASE.replace("[output]\n", '[output]\nprecision = "double"\n')
FILE_ORDER = DOUBLE.replace('file = "slope.msh"\n', 'file = "slope.msh"\nreorder = false\n')
FIELDS = ("h", "velocity_x", "velocity_y", "velocity_z", "speed", "h_max", "speed_max", "volume")


@pytest.fixture(autouse=True, scope="module")
def _one_thread():
    with single_thread():
        yield


@pytest.fixture(scope="module")
def cases(tmp_path_factory):
    """(reordered, file order): the same case in one folder, with one mesh file."""
    on = write_case(tmp_path_factory.mktemp("reorder"), checkpoint=0.0, text=DOUBLE)
    off = on.with_name("file_order.toml")
    off.write_text(FILE_ORDER.format(end=0.6, interval=0.1, checkpoint=0.0))
    return on, off


def crash_at_step(monkeypatch, n: int) -> None:
    """Stop the run just before step n without any handler (the checkpoint of the last
    output is kept: one is written at every output)."""
    monkeypatch.setattr("unsgran.runner.checkpoint_due", lambda *args: True)

    def before(sim, dt_limit):
        if sim.steps + 1 == n:
            raise SystemExit("power cut")

    patch_step(monkeypatch, before)


@pytest.fixture(scope="module")
def results(cases):
    on, off = cases
    folder = on.parent
    return run(on, out_dir=folder / "on", progress=False), run(off, out_dir=folder / "off", progress=False)


def test_the_case_runs_renumbered_by_default(cases):
    on, off = cases
    assert prepare(on).mesh.renumbered and not prepare(off).mesh.renumbered


def test_result_is_in_the_file_numbering_whether_or_not_renumbered(cases, results):
    raw = read_mesh(cases[0].parent / "slope.msh")
    for ds in results:
        assert np.array_equal(ds["mesh2d_face_nodes"].values, raw.triangles)
        for k, axis in enumerate("xyz"):
            assert np.array_equal(ds[f"mesh2d_node_{axis}"].values, raw.nodes[:, k])
    on, off = results
    for name in ("mesh2d_face_x", "mesh2d_face_y", "mesh2d_face_z", "bed_elevation"):
        assert np.array_equal(on[name].values, off[name].values), name
    assert on.attrs["steps"] == off.attrs["steps"]
    h = on["h"].values
    assert np.abs(h[-1] - h[0]).max() > 0.01 and h[-1].max() > 1e-3  # the release slid
    for name in FIELDS:
        a, b = on[name].values, off[name].values
        scale = np.abs(b).max()
        assert np.abs(a - b).max() <= RELATIVE * scale, (name, np.abs(a - b).max(), scale)
    # the peaks lie where the flow went, cell by cell: a misordered field would not match
    assert np.array_equal(on["h_max"].values > 1e-3, off["h_max"].values > 1e-3)


def test_checkpoint_holds_the_file_order_and_resumes_bit_for_bit(cases, results, tmp_path, monkeypatch):
    case, reference = cases[0], results[0]
    out = tmp_path / "out"
    crash_at_step(monkeypatch, 40)
    with pytest.raises(SystemExit):
        run(case, out_dir=out, progress=False)
    monkeypatch.undo()
    saved = checkpoint.load(out / CHECKPOINT_NAME)
    n = saved.next_output
    assert n >= 2 and saved.numbering
    for k in range(n):  # the record in the file's order: what result.nc holds
        assert np.array_equal(saved.record.h[k], reference["h"].values[k])
    p = prepare(case)
    rec = checkpoint.restore(saved, p.sim).record
    assert np.array_equal(p.mesh.cells_in_file_order(p.sim.q), saved.arrays["q"])
    assert np.array_equal(p.mesh.cells_in_file_order(rec.h[-1]), saved.record.h[-1])
    assert not np.array_equal(p.sim.q, saved.arrays["q"])  # the solver's order is another

    resumed = run(None, out_dir=out, progress=False, resume=True)
    assert_same_result(resumed, reference)


def test_a_checkpoint_in_another_numbering_is_refused(cases, tmp_path, monkeypatch):
    on, off = cases
    out = tmp_path / "out"
    crash_at_step(monkeypatch, 40)
    with pytest.raises(SystemExit):
        run(off, out_dir=out, progress=False)
    monkeypatch.undo()
    with pytest.raises(CheckpointError, match=r"\[mesh\] reorder differ"):
        run(on, out_dir=out, progress=False, resume=True)
    saved = checkpoint.load(out / CHECKPOINT_NAME)
    with pytest.raises(CheckpointError, match="another numbering"):
        checkpoint.restore(saved, prepare(on).sim)

    # Without a numbering digest and without [mesh] reorder in its case, a checkpoint is
    # one of a run in the file's numbering: it resumes in that numbering.
    saved.numbering = ""
    saved.case_toml = saved.case_toml.replace("reorder = false\n", "")
    checkpoint.save(saved, out / CHECKPOINT_NAME)
    resumed = run(None, out_dir=out, progress=False, resume=True)
    reference = run(off, out_dir=tmp_path / "reference", progress=False)
    assert_same_result(resumed, reference)


def test_fault_messages_name_the_file_ids(cases):
    """The stepper's own fault message names cells by the mesh file's ids, whatever the
    solver's numbering: the diagnosis of a bad stage, and a real fault inside a step."""
    p = prepare(cases[0])
    mesh, sim = p.mesh, p.sim
    wet = sim.q[:, L.H] > 0.0
    c = int(np.flatnonzero((mesh.file_cell != np.arange(mesh.n_cell)) & wet)[0])  # a wet cell, renumbered
    q_new = sim.q.copy()
    q_new[c, L.H] = -1.0
    err = diagnose.step_fault(mesh, sim.time, sim.steps + 1, 1e-3, sim.q, q_new)
    assert f"first cell {mesh.file_cell[c]} at" in str(err) and err.cells == (mesh.file_cell[c],)
    topo = mesh.topology
    nbrs = topo.edge_cells[topo.cell_edges[c]].ravel()
    nbrs = sorted(int(mesh.file_cell[x]) for x in nbrs if x >= 0 and x != c)
    assert f"neighbours {nbrs}:" in str(err)
    sim.cgeo[c, L.C_AREA] = np.nan  # a fault inside the step, in cell c
    with pytest.raises(NumericalError, match=rf"first cell {mesh.file_cell[c]} at") as raised:
        sim.step(1.0)
    assert mesh.file_cell[c] in raised.value.cells


def test_the_energy_bound_names_the_file_id(cases, tmp_path, monkeypatch):
    from unsgran.solver import Simulation

    original, named = Simulation.step, {}

    def step(self, dt_limit):
        dt = original(self, dt_limit)
        if dt >= dt_limit and self.time > 0.25:
            c = int(np.argmax(self.prim[:, L.P_H]))
            self.prim[c, L.P_U1] = 1e3
            named["cell"] = int(self.mesh.file_cell[c])
        return dt

    monkeypatch.setattr(Simulation, "step", step)
    with pytest.raises(NumericalError) as err:
        run(cases[0], out_dir=tmp_path / "out", progress=False)
    assert err.value.cells == (named["cell"],) and f"cell {named['cell']} at" in str(err.value)
