"""VTK XML unstructured grids (``.vtu``) of triangles, written frame after frame.

The format is VTK's XML ``UnstructuredGrid`` with every array inline, base64-encoded and
zlib-compressed in blocks of 32 KiB (``compressor="vtkZLibDataCompressor"``, UInt32
block headers): what meshio writes and ParaView and VTK read. A time series repeats the
mesh and the fields that do not change in every file, so :class:`VtuFrames` encodes
those once and pastes them into each frame; only the arrays of the frame itself are
compressed per file, at zlib's fastest level (the static ones, compressed once, at its
default level).
"""

from __future__ import annotations

import base64
import sys
import zlib
from collections.abc import Mapping
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from unsgran.io.atomic import atomic_path

BLOCK = 32768  # bytes per compressed block (VTK's and meshio's default)
FRAME_LEVEL = 1  # zlib level of the arrays written per frame: 3x faster than 6, ~10 % larger
STATIC_LEVEL = zlib.Z_DEFAULT_COMPRESSION  # the arrays encoded once
VTK_TRIANGLE = 5
TYPES = {
    np.dtype(np.float64): "Float64",
    np.dtype(np.float32): "Float32",
    np.dtype(np.int64): "Int64",
    np.dtype(np.int32): "Int32",
    np.dtype(np.uint8): "UInt8",
}


def encode(data: np.ndarray, level: int) -> str:
    """The base64 text of ``data`` (in native little-endian order) as VTK reads a
    zlib-compressed binary DataArray: the UInt32 header (number of blocks, block size,
    size of the last block, each block's compressed size), then the compressed blocks."""
    raw = np.ascontiguousarray(data).tobytes()
    blocks = [zlib.compress(raw[i : i + BLOCK], level) for i in range(0, len(raw), BLOCK)]
    last = len(raw) - (len(blocks) - 1) * BLOCK if blocks else 0
    header = np.array([len(blocks), BLOCK, last, *(len(b) for b in blocks)], dtype="<u4")
    return base64.b64encode(header.tobytes()).decode() + base64.b64encode(b"".join(blocks)).decode()


def data_array(name: str, data: np.ndarray, level: int) -> str:
    """One ``<DataArray>`` element of ``data`` ((n,) or (n, k) for k components)."""
    data = np.asarray(data)
    kind = TYPES.get(data.dtype)
    if kind is None:
        raise TypeError(f"no VTK type for {name}'s dtype {data.dtype}")
    components = f' NumberOfComponents="{data.shape[1]}"' if data.ndim == 2 else ""
    return (
        f'<DataArray type="{kind}" Name={quoteattr(name)}{components} format="binary">'
        f"{encode(data, level)}</DataArray>"
    )


class VtuFrames:
    """Frames of one triangle mesh: nodes (n_node, 3) [m], triangles (n_cell, 3) node
    indices, and the point and cell fields that are the same in every frame, encoded
    once; :meth:`write` adds a frame's own cell fields. ``cell_order`` lists every cell
    field's name in the order each file holds them (static and per-frame ones mixed)."""

    def __init__(
        self,
        nodes: np.ndarray,
        triangles: np.ndarray,
        static_point: Mapping[str, np.ndarray],
        static_cell: Mapping[str, np.ndarray],
        cell_order: list[str],
    ):
        if sys.byteorder != "little":  # the header says LittleEndian; numpy writes native
            raise RuntimeError("the VTU writer assumes a little-endian machine")
        nodes = np.asarray(nodes, dtype=np.float64)
        triangles = np.asarray(triangles, dtype=np.int64)
        self.n_node, self.n_cell = len(nodes), len(triangles)
        self.cell_order = list(cell_order)
        offsets = 3 * np.arange(1, self.n_cell + 1, dtype=np.int64)
        types = np.full(self.n_cell, VTK_TRIANGLE, dtype=np.uint8)
        self.head = (
            '<?xml version="1.0"?>\n'
            '<VTKFile type="UnstructuredGrid" version="0.1" byte_order="LittleEndian"'
            ' compressor="vtkZLibDataCompressor">\n<UnstructuredGrid>\n'
            f'<Piece NumberOfPoints="{self.n_node}" NumberOfCells="{self.n_cell}">\n'
            f"<Points>\n{data_array('Points', nodes, STATIC_LEVEL)}\n</Points>\n"
            "<Cells>\n"
            f"{data_array('connectivity', triangles.ravel(), STATIC_LEVEL)}\n"
            f"{data_array('offsets', offsets, STATIC_LEVEL)}\n"
            f"{data_array('types', types, STATIC_LEVEL)}\n"
            "</Cells>\n<PointData>\n"
            + "".join(f"{data_array(k, v, STATIC_LEVEL)}\n" for k, v in static_point.items())
            + "</PointData>\n"
        )
        self.static = {k: data_array(k, self._cells(k, v), STATIC_LEVEL) for k, v in static_cell.items()}
        if missing := [k for k in self.static if k not in self.cell_order]:
            raise ValueError(f"static cell fields {missing} are not in cell_order")

    def _cells(self, name: str, data: np.ndarray) -> np.ndarray:
        data = np.asarray(data)
        if data.shape[0] != self.n_cell:
            raise ValueError(f"cell field {name} has {data.shape[0]} rows for {self.n_cell} cells")
        return data

    def write(self, path: str | Path, frame_cell: Mapping[str, np.ndarray]) -> Path:
        """Write one frame (its own cell fields ``frame_cell``) to ``path``, atomically."""
        unknown = [k for k in frame_cell if k not in self.cell_order or k in self.static]
        if unknown:
            raise ValueError(f"frame cell fields {unknown} are not per-frame fields of cell_order")
        parts = [self.head, "<CellData>\n"]
        for name in self.cell_order:
            if name in self.static:
                parts.append(self.static[name])
            elif name in frame_cell:
                parts.append(data_array(name, self._cells(name, frame_cell[name]), FRAME_LEVEL))
            else:
                continue
            parts.append("\n")
        parts.append("</CellData>\n</Piece>\n</UnstructuredGrid>\n</VTKFile>\n")
        path = Path(path)
        with atomic_path(path) as temporary, open(temporary, "w", encoding="ascii") as fh:
            fh.writelines(parts)
        return path
