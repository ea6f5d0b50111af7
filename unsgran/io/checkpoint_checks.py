"""Validation of a checkpoint before a run resumes from it: nothing in it is trusted.

Two stages, both raising :class:`CheckpointError` naming the field:

- :func:`check_fields`, on the raw ``.npz`` members when the file is read: every field
  has the dtype, shape and range it is written with (state arrays float64 and finite,
  thicknesses and peaks >= 0, counters scalar integers or finite floats >= 0, the record's
  series one entry per recorded output, its times increasing), and the stored paths are
  plain absolute folder names (cells are named by the mesh file's ids: the checkpoint
  holds them in the file's order);
- :func:`check_against_run`, once the case is prepared: the mesh and its numbering are
  the run's (:func:`unsgran.io.checkpoint.check_mesh`), the arrays match the mesh, the
  time lies in [0, end] between the last recorded output and the next, ``next_output`` is
  an output of this case, and the recorded times are this case's output times.

The stored case itself is checked as any case file is (:meth:`Checkpoint.case`), and a
resumed run builds no mesh (:func:`unsgran.preparation.prepare`), so a tampered case cannot
make it write anywhere.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from unsgran.errors import CheckpointError
from unsgran.state import ARRAYS, COUNTERS, PER_CELL_RECORD

#: State arrays (the fields of unsgran.state.State): name -> number of dimensions; every
#: one float64, one row per cell.
STATE_ARRAYS = ARRAYS
#: Counters that must be integers (the State's int fields); the others are floats. All are
#: >= 0 but the boundary volumes (SIGNED_COUNTERS).
INT_COUNTERS = tuple(name for name, kind in COUNTERS.items() if kind is int)
SIGNED_COUNTERS = ("outflow_volume", "inflow_volume")
REQUIRED_COUNTERS = ("time", "steps", "next_output")
__all__ = ["PER_CELL_RECORD", "check_against_run", "check_fields"]
_DIGEST = re.compile(r"[0-9a-f]{64}")


def _fail(path, field: str, problem: str) -> CheckpointError:
    return CheckpointError(
        f"checkpoint {path}: field {field} {problem}; the file is damaged or was edited — start afresh "
        "without --resume"
    )


def check_fields(data: Mapping[str, np.ndarray], path) -> None:
    """Check the raw members of a checkpoint ``.npz`` (see the module docstring)."""
    for name in ("case_toml", "case_source", "base_dir", "mesh_digest"):
        if name not in data:
            raise _fail(path, name, "is missing")
        v = data[name]
        if v.dtype.kind != "U" or v.ndim != 0:
            raise _fail(path, name, f"is {v.dtype} of shape {v.shape}, expected a text string")
    if not _DIGEST.fullmatch(str(data["mesh_digest"])):
        raise _fail(path, "mesh_digest", "is not a SHA-256 hex digest")
    if "numbering_digest" in data:  # optional: without it, the file's numbering
        v = data["numbering_digest"]
        if v.dtype.kind != "U" or v.ndim != 0 or not _DIGEST.fullmatch(str(v)):
            raise _fail(path, "numbering_digest", "is not a SHA-256 hex digest")
    base = str(data["base_dir"])
    if "\x00" in base or not Path(base).is_absolute():
        raise _fail(path, "base_dir", f"= {base!r} is not an absolute folder name")

    for name in REQUIRED_COUNTERS:
        if f"counter.{name}" not in data:
            raise _fail(path, f"counter.{name}", "is missing")
    counters = {}
    for key in data:
        if not key.startswith("counter."):
            continue
        v = data[key]
        name = key.removeprefix("counter.")
        want = "iu" if name in INT_COUNTERS else "iuf"
        if v.ndim != 0 or v.dtype.kind not in want:
            kind = "an integer" if name in INT_COUNTERS else "a number"
            raise _fail(path, key, f"is {v.dtype} of shape {v.shape}, expected {kind}")
        x = float(v)
        if not np.isfinite(x):
            raise _fail(path, key, f"= {x}, expected a finite number")
        if name not in SIGNED_COUNTERS and x < 0:
            raise _fail(path, key, f"= {v.item()!r}, expected a value >= 0")
        counters[name] = x

    n_cell = None
    for name, ndim in STATE_ARRAYS.items():
        key = f"array.{name}"
        if key not in data:
            if name == "eroded":  # optional (checkpoints older than entrainment)
                continue
            raise _fail(path, key, "is missing")
        a = data[key]
        if a.dtype != np.float64 or a.ndim != ndim:
            raise _fail(path, key, f"is {a.dtype} with {a.ndim} dimensions, expected float64 with {ndim}")
        n_cell = len(a) if n_cell is None else n_cell
        if len(a) != n_cell:
            raise _fail(path, key, f"has {len(a)} rows, array.q has {n_cell} (one per cell)")
        if not np.isfinite(a).all():
            bad = np.flatnonzero(~np.isfinite(a.reshape(len(a), -1)).all(axis=1))
            raise _fail(path, key, f"holds NaN or infinite values in cells {bad[:10].tolist()}")
        column = a[:, 0] if ndim == 2 and name == "q" else (a if ndim == 1 else None)
        if column is not None and (column < 0).any():
            bad = np.flatnonzero(column < 0)
            what = "thickness" if name == "q" else "value"
            raise _fail(path, key, f"holds a negative {what} in cells {bad[:10].tolist()}")

    if "record.times" not in data:
        raise _fail(path, "record.times", "is missing")
    times = data["record.times"]
    n_out = len(times) if times.ndim == 1 else -1
    for key in data:
        if not key.startswith("record."):
            continue
        a = data[key]
        name = key.removeprefix("record.")
        if a.dtype != np.float64:
            raise _fail(path, key, f"is {a.dtype}, expected float64")
        per_cell = name in PER_CELL_RECORD and a.size > 0
        if a.ndim != (2 if per_cell and name != "velocity" else 3 if per_cell else 1) and a.size > 0:
            raise _fail(path, key, f"has shape {a.shape}, which is no series of outputs")
        if a.size > 0 and len(a) != n_out:
            raise _fail(path, key, f"has {len(a)} outputs, record.times {n_out}")
        if per_cell and n_cell is not None and a.shape[1] != n_cell:
            raise _fail(path, key, f"has {a.shape[1]} cells per output, the state {n_cell}")
        if not np.isfinite(a).all():
            raise _fail(path, key, "holds NaN or infinite values")
    if n_out > 0 and ((times < 0).any() or (np.diff(times) <= 0).any()):
        raise _fail(path, "record.times", "is not an increasing series of times >= 0")
    if n_out != int(counters["next_output"]):
        raise _fail(
            path,
            "counter.next_output",
            f"= {int(counters['next_output'])}, but the record holds {n_out} outputs",
        )
    if n_out > 0 and counters["time"] < times[-1]:
        raise _fail(
            path, "counter.time", f"= {counters['time']:g} s is before the last output {times[-1]:g} s"
        )


def check_against_run(ckpt, sim, output_times: np.ndarray, where: str) -> None:
    """Check a loaded checkpoint against the prepared simulation and its output times [s]."""
    from unsgran.io.checkpoint import check_mesh

    check_mesh(ckpt, sim, where)
    for name, saved in ckpt.arrays.items():
        target = getattr(sim.state, name)
        if saved.shape != target.shape:
            raise _fail(
                where, f"array.{name}", f"has shape {saved.shape}, this case's mesh needs {target.shape}"
            )
    end = float(output_times[-1])
    t = ckpt.time
    if not 0.0 <= t <= end * (1 + 1e-12):
        raise _fail(where, "counter.time", f"= {t:g} s, outside this case's [0, end = {end:g} s]")
    k = ckpt.next_output
    if not 0 <= k < len(output_times):
        raise _fail(
            where, "counter.next_output", f"= {k}, expected an output index in [0, {len(output_times) - 1}]"
        )
    if not t <= output_times[k] * (1 + 1e-12) or (k > 0 and t < output_times[k - 1]):
        between = f"output {k - 1} and output {k} (t = {output_times[k]:g} s)"
        raise _fail(where, "counter.time", f"= {t:g} s is not between {between} of this case")
    recorded = np.asarray(ckpt.record.times, dtype=float)
    if not np.allclose(recorded, output_times[:k], rtol=1e-12, atol=0.0):
        raise _fail(where, "record.times", "are not this case's output times")
