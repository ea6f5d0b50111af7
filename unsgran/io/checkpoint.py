"""Checkpoints: everything needed to continue an unfinished run bit for bit.

``unsgran run`` writes ``DIR/checkpoint.npz`` next to ``DIR/result.nc`` every
``[output] checkpoint_interval`` seconds of wall clock and when SIGINT/SIGTERM stops it;
``unsgran run --resume DIR`` continues from it, and the finished run removes it.

A checkpoint holds the run's :class:`unsgran.state.State` whole, and nothing else of the
simulation (the time loop, :func:`unsgran.loop.advance`, keeps no other state), so
restoring it needs no kernel call and the continued run takes exactly the steps the
uninterrupted one would. Each field of the State is one member of the file:

- its arrays (:data:`unsgran.state.ARRAYS`) as ``array.NAME``: ``q``, ``prim`` (saved, not
  recomputed, so the next step sees the same bits), ``h_max``, ``speed_max`` and ``eroded``
  (the entrained depth; zero without entrainment, and optional on load: a checkpoint
  without it resumes with none eroded);
- its counters (:data:`unsgran.state.COUNTERS`) as ``counter.NAME``: ``time`` [s],
  ``steps``, ``outflow_volume`` [m^3], ``inflow_volume`` [m^3], ``drain_events``, ``wall_time`` [s],
  ``retried_steps``, and ``next_output`` (index of the first output time not yet recorded);
  a counter the file lacks is zero;
- its :class:`unsgran.state.Record` as ``record.FIELD`` (every field);

and beside the State, the resolved case (TOML), the case file and its folder, and a digest
of the mesh, so that a checkpoint is never applied to another case or another mesh, and a
digest of the solver's numbering of the cells and nodes (``numbering_digest``).

Every per-cell array (state and record) is stored in the mesh file's cell order, and the
mesh digest is of the mesh as the file numbers it, whatever numbering the solver works in
(``[mesh] reorder``): the file means the same to a reader whatever the run's numbering.
:func:`capture` converts from the solver's numbering and :func:`restore` back; restoring
refuses a checkpoint whose numbering digest differs from the run's, since the same state
in another numbering continues correctly but not bit for bit. A checkpoint without the
digest is one of a run in the file's numbering, and resumes in it (:meth:`Checkpoint.case`
reads a case without ``[mesh] reorder`` as ``reorder = false`` then).

The file is a plain compressed ``.npz`` (no pickles) written atomically, so a crash while
writing leaves the previous checkpoint intact; there is only ever the latest one. Its
``format`` member names the layout (:data:`FORMAT`); a file of another format is refused
with an error naming the file and what to do.
"""

from __future__ import annotations

import dataclasses
import hashlib
import tomllib
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from unsgran.case import Case
from unsgran.errors import CaseError, CheckpointError
from unsgran.io.atomic import atomic_path
from unsgran.io.checkpoint_checks import check_fields
from unsgran.mesh import Mesh
from unsgran.solver import Simulation
from unsgran.state import ARRAYS, COUNTERS, Record, State

CHECKPOINT_NAME = "checkpoint.npz"
FORMAT = "unsgran-checkpoint-1"
#: Arrays and record fields a checkpoint may lack (they then stay zero: nothing entrained).
OPTIONAL = ("eroded",)
OPTIONAL_RECORD = ("eroded", "entrained", "inflow")
#: Sections that may differ between the checkpoint's case and the case given to resume:
#: they change what is written, not what is computed.
RESUME_MAY_CHANGE = ("output",)


@dataclass
class Checkpoint:
    """The saved state of an unfinished run (see the module docstring); ``state`` holds
    its per-cell arrays in the mesh file's cell order."""

    case_toml: str
    case_source: str
    base_dir: str
    mesh_digest: str
    state: State
    #: SHA-256 of the solver's numbering (:func:`numbering_digest`); "": the file's
    #: numbering, with the case's ``[mesh] reorder`` false unless it says otherwise.
    numbering: str = ""

    @property
    def time(self) -> float:
        return float(self.state.time)

    @property
    def next_output(self) -> int:
        return int(self.state.next_output)

    @property
    def arrays(self) -> dict[str, np.ndarray]:
        """The state's arrays by name (file order)."""
        return {name: getattr(self.state, name) for name in ARRAYS}

    @property
    def counters(self) -> dict[str, float | int]:
        """The state's counters by name."""
        return self.state.counters()

    @property
    def record(self) -> Record:
        """The outputs recorded so far (file order)."""
        return self.state.record

    def case(self, given: Case | str | Path | None = None, where: str = "") -> Case:
        """The case to resume: the checkpoint's own, or ``given`` after checking it is the same."""
        try:
            data = tomllib.loads(self.case_toml)
            if not self.numbering and isinstance(data.get("mesh"), dict):
                data["mesh"].setdefault("reorder", False)  # written in the file's numbering
            saved = Case.from_dict(data, base_dir=self.base_dir, source=self.case_source)
        except (CaseError, tomllib.TOMLDecodeError) as err:
            raise CheckpointError(f"{where}: the case stored in the checkpoint is unusable: {err}") from None
        if given is None:
            return saved
        case = given if isinstance(given, Case) else Case.load(given)
        differ = [
            f"[{name}] {key}"
            for name in saved.sections
            if name not in RESUME_MAY_CHANGE
            for key in sorted(set(saved[name]) | set(case.sections.get(name, {})))
            if saved[name].get(key) != case.sections.get(name, {}).get(key)
        ]
        if differ:
            raise CheckpointError(
                f"{where} was written for a different case than {case.source}: {', '.join(differ[:8])} "
                "differ. Resume with the case the run started with (or leave the case out: the "
                "checkpoint holds it), or start afresh without --resume."
            )
        return case


def mesh_digest(mesh: Mesh) -> str:
    """SHA-256 of the mesh nodes, triangles and bed offset (what the solver computes on),
    numbered as the mesh file numbers them.

    The triangles are hashed as int64 whatever dtype the mesh holds them in (int32), so
    that the digest depends on the mesh, not on its index type."""
    h = hashlib.sha256()
    nodes = mesh.nodes_in_file_order
    for a in (nodes(mesh.nodes), mesh.file_triangles.astype(np.int64), nodes(mesh.node_bed_offset)):
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()


def numbering_digest(mesh: Mesh) -> str:
    """SHA-256 of the solver's numbering: the file's id of every solver cell and node."""
    h = hashlib.sha256()
    for a in (mesh.file_cell, mesh.file_node):
        h.update(np.ascontiguousarray(a, dtype=np.int64).tobytes())
    return h.hexdigest()


def capture(sim: Simulation, case: Case) -> Checkpoint:
    """A checkpoint of ``sim`` now: its state whole (copied), in the mesh file's order."""
    mesh = sim.mesh
    return Checkpoint(
        case_toml=case.to_toml(),
        case_source=str(case.source),
        base_dir=str(Path(case.base_dir).resolve()),
        mesh_digest=mesh_digest(mesh),
        state=sim.state.map_cells(mesh.cells_in_file_order),  # copies
        numbering=numbering_digest(mesh),
    )


#: zlib level of the checkpoint's members: level 1 writes as fast as no compression (less
#: to write) and gets ~90 % of level 6's gain (70k faces x 76 outputs: 262 MB -> 19 MB).
COMPRESSION_LEVEL = 1


def write_npz(stream, arrays: dict[str, np.ndarray], level: int = COMPRESSION_LEVEL) -> None:
    """``numpy.savez_compressed`` at zlib ``level``: a zip of ``NAME.npy`` members (no pickles)."""
    with zipfile.ZipFile(stream, "w", zipfile.ZIP_DEFLATED, compresslevel=level) as archive:
        for name, values in arrays.items():
            with archive.open(f"{name}.npy", "w", force_zip64=True) as member:
                np.lib.format.write_array(member, np.asanyarray(values), allow_pickle=False)


def save(ckpt: Checkpoint, path: str | Path) -> Path:
    """Write ``ckpt`` to ``path`` atomically (``.npz``, deflate-compressed: dry cells and the
    pore variables of a dry run are zeros, which compress to almost nothing)."""
    path = Path(path)
    payload: dict[str, np.ndarray] = {
        "format": np.array(FORMAT),
        "case_toml": np.array(ckpt.case_toml),
        "case_source": np.array(ckpt.case_source),
        "base_dir": np.array(ckpt.base_dir),
        "mesh_digest": np.array(ckpt.mesh_digest),
    }
    if ckpt.numbering:
        payload["numbering_digest"] = np.array(ckpt.numbering)
    state = ckpt.state
    payload.update({f"array.{k}": getattr(state, k) for k in ARRAYS})
    payload.update({f"counter.{k}": np.array(v) for k, v in state.counters().items()})
    for f in dataclasses.fields(Record):
        payload[f"record.{f.name}"] = np.asarray(getattr(state.record, f.name), dtype=np.float64)
    with atomic_path(path) as temporary, open(temporary, "wb") as stream:
        write_npz(stream, payload)
    return path


def load(path: str | Path) -> Checkpoint:
    """Read a checkpoint; :class:`CheckpointError` if it is missing, corrupt or foreign, or
    a field fails :func:`unsgran.io.checkpoint_checks.check_fields`."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(
            f"no checkpoint {path}: the run in {path.parent} finished (see its result.nc) or never "
            "wrote one; start it afresh without --resume"
        )
    try:
        with np.load(path, allow_pickle=False) as data:
            _check_format(data, path)
            check_fields(data, path)  # dtype, shape, finiteness, ranges of every field
            return Checkpoint(
                case_toml=str(data["case_toml"]),
                case_source=str(data["case_source"]),
                base_dir=str(data["base_dir"]),
                mesh_digest=str(data["mesh_digest"]),
                state=_state(data),
                numbering=str(data["numbering_digest"]) if "numbering_digest" in data else "",
            )
    except CheckpointError:
        raise
    except (OSError, ValueError, KeyError, zipfile.BadZipFile, EOFError) as err:
        raise CheckpointError(
            f"cannot read checkpoint {path} ({type(err).__name__}: {err}); it is damaged — start afresh"
        ) from None


def _check_format(data, path: Path) -> None:
    """Refuse a file that is no checkpoint, or one of another layout than :data:`FORMAT`."""
    if "format" not in data:
        raise CheckpointError(
            f"{path} is not an unsgran checkpoint of format {FORMAT} (it has no format member); "
            "start the run afresh without --resume"
        )
    found = str(data["format"])
    if found != FORMAT:
        raise CheckpointError(
            f"{path} is an unsgran checkpoint of format {found!r}, this unsgran reads {FORMAT!r}: resume "
            "it with the unsgran version that wrote it, or start the run afresh without --resume"
        )


def _state(data) -> State:
    """The State of a checked checkpoint's members (cells in the file's order)."""
    n_cell = len(data["array.q"])
    arrays = {
        name: data[f"array.{name}"] if f"array.{name}" in data else np.zeros(n_cell)  # OPTIONAL ones
        for name in ARRAYS
    }
    counters = {
        name: kind(data[f"counter.{name}"]) for name, kind in COUNTERS.items() if f"counter.{name}" in data
    }
    record = Record(
        **{
            f.name: _as_list(data[f"record.{f.name}"])
            for f in dataclasses.fields(Record)
            if f"record.{f.name}" in data or f.name not in OPTIONAL_RECORD
        }
    )
    return State(**arrays, **counters, record=record)


def check_mesh(ckpt: Checkpoint, sim: Simulation, where: str) -> None:
    """Refuse a checkpoint written for another mesh than the simulation's, or in another
    numbering of its cells and nodes."""
    if ckpt.mesh_digest != mesh_digest(sim.mesh):
        raise CheckpointError(
            f"{where} was written for another mesh than {sim.mesh.source} (file or [terrain] changed "
            "since); resume with the original mesh, or start afresh without --resume"
        )
    mesh = sim.mesh
    same = ckpt.numbering == numbering_digest(mesh) if ckpt.numbering else not mesh.renumbered
    if not same:
        raise CheckpointError(
            f"{where} was written with another numbering of the cells of {mesh.source} than this run's "
            "([mesh] reorder, or another unsgran version's renumbering), so the run would not go on bit "
            "for bit; resume with the case and unsgran version the run started with, or start afresh "
            "without --resume"
        )


def restore(ckpt: Checkpoint, sim: Simulation, where: str = "") -> State:
    """Give ``sim`` (prepared from the same case) the saved state, whole, in the solver's
    numbering, after checking the mesh and the arrays' shapes; returns that state."""
    check_mesh(ckpt, sim, where)
    state = ckpt.state.map_cells(sim.mesh.cells_in_solver_order)
    for name in ARRAYS:
        target, saved = getattr(sim.state, name), getattr(state, name)
        if saved.shape != target.shape:
            raise CheckpointError(f"{where}: {name} has shape {saved.shape}, the simulation {target.shape}")
        if not target.flags.writeable:  # state this run does not carry (eroded, no entrainment)
            if not np.array_equal(saved, target):
                raise CheckpointError(f"{where}: {name} is not what this simulation can hold")
            setattr(state, name, target)
    sim.restore(state)
    return state


def _as_list(values: np.ndarray) -> list:
    """A record field back as the list the solver builds: floats, or one array per output."""
    return [float(v) for v in values] if values.ndim == 1 else list(values)
