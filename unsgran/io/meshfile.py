"""Read triangle meshes with meshio; write them as gmsh .msh 4.1 (binary).

meshio quirks handled here (meshio 5.3.5):

- ``meshio.read`` calls ``sys.exit(1)`` when the file cannot be parsed (it prints the
  reader's ``ReadError`` instead of raising it). We catch that and raise a MeshError.
- Its gmsh 4.1 writer groups the nodes by the entity in ``point_data["gmsh:dim_tags"]``
  and needs every curve entity to own a node, or the curve's physical tag is lost; its
  reader returns nodes in file order but ``$NodeData`` in node-tag order. See
  ``_node_entities`` for how we keep the node order (and so node data) intact.
- Its ascii gmsh writers print ``$NodeData`` values as ``np.float64(0.1)`` under
  numpy 2, which nothing can read back, so we write binary.
"""

from __future__ import annotations

import contextlib
import io
import os
import uuid
import warnings
from pathlib import Path

import meshio
import numpy as np

from unsgran.errors import MeshError
from unsgran.mesh.raw import RawMesh

DOMAIN_NAME = "domain"  # physical surface holding all triangles in written files
_IGNORED_CELL_TYPES = ("vertex",)  # gmsh writes the nodes of physical points as these
_UNTAGGED_GMSH41_HINT = (
    ". meshio cannot read gmsh 4.1 files in which some elements are in no physical group:"
    " save with Mesh.SaveAll = 0, or put every curve and surface in a physical group"
)


def read_mesh(path: str | os.PathLike) -> RawMesh:
    """Read a triangle surface mesh from any format meshio reads (.msh, .vtu, .obj, ...).

    Parameters
    ----------
    path : the mesh file.

    Returns
    -------
    RawMesh with the file's nodes [m] (z = 0 for 2-D files), all its linear triangles,
    the ``line`` cells that carry a gmsh physical tag as boundary segments (names from
    the gmsh physical names; unnamed groups are called by their tag number, untagged
    lines are not boundary segments) and the per-node scalar fields as ``node_data``.
    Nodes are taken as they are: duplicated or unused ones are left for validation.
    Formats without physical groups give empty boundary arrays and no names.

    Raises
    ------
    MeshError : the file is missing or unreadable, has no triangles, or has cells that
        are not linear triangles (quads, second-order or volume cells).
    """
    path = Path(path)
    mesh = _read_with_meshio(path)
    nodes = _nodes_3d(mesh.points)
    triangles = _triangles(mesh, path)
    edges, tags, names = _boundary_groups(mesh)
    return RawMesh(
        nodes=nodes,
        triangles=triangles,
        boundary_edges=edges,
        boundary_tags=tags,
        boundary_names=names,
        node_data=_node_data(mesh, len(nodes)),
        source=str(path),
    )


def write_mesh(raw: RawMesh, path: str | os.PathLike) -> Path:
    """Write ``raw`` as a gmsh .msh 4.1 binary file, atomically.

    Boundary group k becomes the physical curve ``raw.boundary_names[k]`` with physical
    tag k + 1, the triangles the physical surface ``"domain"``, and each ``node_data``
    entry a ``$NodeData`` field. ``read_mesh`` gives back the same nodes (in the same
    order), triangles, groups and node data. The file is written next to ``path``
    under a temporary name and then moved over ``path``, so a reader never sees half a
    file.

    Returns
    -------
    The path written.
    """
    path = Path(path)
    if path.suffix.lower() != ".msh":
        raise MeshError(f"write_mesh writes gmsh files; give a name ending in .msh, not {path}")
    if not path.parent.is_dir():
        raise MeshError(f"cannot write mesh file {path}: directory {path.parent} does not exist")
    mesh = _to_meshio(raw)
    temporary = path.with_name(f".{path.name}.{uuid.uuid4().hex}.tmp")
    try:
        meshio.write(temporary, mesh, file_format="gmsh", binary=True)
        os.replace(temporary, path)
    except (OSError, ValueError, meshio.WriteError) as exc:
        raise MeshError(f"cannot write mesh file {path}: {exc}") from exc
    finally:
        temporary.unlink(missing_ok=True)
    return path


# --- reading ---------------------------------------------------------------------------


def _read_with_meshio(path: Path) -> meshio.Mesh:
    """meshio.read, with every failure (including its sys.exit) turned into a MeshError."""
    if not path.is_file():
        raise MeshError(f"mesh file not found: {path}")
    # meshio prints each failed reader's error (a .msh is first tried as ANSYS) and its
    # warnings; keep that out of the user's terminal, but pass the warnings on.
    chatter = io.StringIO()
    try:
        with contextlib.redirect_stdout(chatter), contextlib.redirect_stderr(chatter):
            mesh = meshio.read(path)
        said = " ".join(chatter.getvalue().split())
        if "Warning" in said:
            warnings.warn(f"meshio, reading {path}: {said}", stacklevel=3)
        return mesh
    except SystemExit as exc:  # meshio's way of saying "no reader could parse it"
        said = " ".join(chatter.getvalue().split()) or "meshio could not parse it"
        raise MeshError(f"cannot read mesh file {path}: {said}") from exc
    except Exception as exc:
        hint = _UNTAGGED_GMSH41_HINT if "gmsh:physical" in str(exc) else ""
        raise MeshError(f"cannot read mesh file {path}: {type(exc).__name__}: {exc}{hint}") from exc


def _nodes_3d(points: np.ndarray) -> np.ndarray:
    points = np.asarray(points, dtype=np.float64)
    if points.shape[1] == 2:
        points = np.column_stack([points, np.zeros(len(points))])
    return np.ascontiguousarray(points)


def _triangles(mesh: meshio.Mesh, path: Path) -> np.ndarray:
    """All linear triangles; any other surface or volume cell is an error."""
    unusable: dict[str, int] = {}
    for block in mesh.cells:
        if block.type not in ("triangle", "line", *_IGNORED_CELL_TYPES):
            unusable[block.type] = unusable.get(block.type, 0) + len(block.data)
    if unusable:
        found = ", ".join(f"{n} '{kind}'" for kind, n in unusable.items())
        raise MeshError(
            f"{path} has {found} cells; unsgran needs a surface of linear triangles only. "
            "Triangulate the mesh (gmsh: no recombination, Mesh.ElementOrder = 1)."
        )
    blocks = [b.data for b in mesh.cells if b.type == "triangle"]
    if not blocks:
        raise MeshError(f"{path} has no triangle cells; unsgran needs a triangle mesh")
    return np.concatenate(blocks).astype(np.int64)


def _boundary_groups(mesh: meshio.Mesh) -> tuple[np.ndarray, np.ndarray, tuple[str, ...]]:
    """Line cells with a gmsh physical tag, their group index, and the group names.

    Groups are ordered by physical tag. Physical tag 0 means "no group" in gmsh 2.2.
    """
    name_of_tag = _physical_curve_names(mesh.field_data)
    physical = mesh.cell_data.get("gmsh:physical")
    edges, edge_tags = [], []
    if physical is not None and len(physical) == len(mesh.cells):
        for block, block_tags in zip(mesh.cells, physical, strict=True):
            if block.type == "line":
                tagged = np.asarray(block_tags) > 0
                edges.append(np.asarray(block.data)[tagged])
                edge_tags.append(np.asarray(block_tags)[tagged])
    edges_arr = np.concatenate(edges).astype(np.int64) if edges else np.empty((0, 2), np.int64)
    tags_arr = np.concatenate(edge_tags).astype(np.int64) if edge_tags else np.empty(0, np.int64)
    group_tags = np.array(sorted(set(name_of_tag) | set(tags_arr.tolist())), dtype=np.int64)
    names = tuple(name_of_tag.get(int(t), str(t)) for t in group_tags)
    return edges_arr, np.searchsorted(group_tags, tags_arr).astype(np.int64), names


def _physical_curve_names(field_data: dict) -> dict[int, str]:
    """gmsh physical curve names by tag, from meshio's field_data (name -> [tag, dim])."""
    names = {}
    for name, value in field_data.items():
        value = np.asarray(value).ravel()
        if value.size == 2 and int(value[1]) == 1:
            names[int(value[0])] = str(name)
    return names


def _node_data(mesh: meshio.Mesh, n_node: int) -> dict[str, np.ndarray]:
    """Point data with one number per node (gmsh's own bookkeeping fields excluded)."""
    node_data = {}
    for name, values in mesh.point_data.items():
        values = np.asarray(values)
        one_per_node = values.shape in ((n_node,), (n_node, 1))
        if one_per_node and np.issubdtype(values.dtype, np.number) and not name.startswith("gmsh:"):
            node_data[name] = values.reshape(n_node).astype(np.float64)
    return node_data


# --- writing ---------------------------------------------------------------------------


def _to_meshio(raw: RawMesh) -> meshio.Mesh:
    """The meshio form of ``raw`` for the gmsh 4.1 writer.

    Boundary group k is gmsh curve entity k + 1 with physical tag k + 1; the triangles are
    surface entity 1 with physical tag 1. Empty groups keep their name (field_data) but
    get no entity.
    """
    _check_writable(raw)
    cells, physical = [], []
    for k in range(len(raw.boundary_names)):
        group_edges = raw.boundary_edges[raw.boundary_tags == k]
        if len(group_edges):
            cells.append(meshio.CellBlock("line", group_edges.astype(np.int64)))
            physical.append(np.full(len(group_edges), k + 1, dtype=np.int64))
    cells.append(meshio.CellBlock("triangle", raw.triangles.astype(np.int64)))
    physical.append(np.ones(len(raw.triangles), dtype=np.int64))
    curve_entities = [int(p[0]) for p in physical[:-1]]

    field_data = {name: np.array([k + 1, 1]) for k, name in enumerate(raw.boundary_names)}
    field_data[DOMAIN_NAME] = np.array([1, 2])
    point_data = {name: np.asarray(v, dtype=np.float64) for name, v in raw.node_data.items()}
    point_data["gmsh:dim_tags"] = _node_entities(len(raw.nodes), curve_entities)
    return meshio.Mesh(
        np.asarray(raw.nodes, dtype=np.float64),
        cells,
        point_data=point_data,
        # The geometrical (entity) tag equals the physical tag, block by block.
        cell_data={"gmsh:physical": physical, "gmsh:geometrical": physical},
        field_data=field_data,
    )


def _node_entities(n_node: int, curve_entities: list[int]) -> np.ndarray:
    """(dim, tag) of the gmsh entity each node is filed under in the .msh file.

    meshio writes the nodes entity by entity, in sorted (dim, tag) order, and only
    writes entities that own at least one node. Filing node k under curve entity k for
    the first few nodes and all others under the surface keeps the nodes in our order in
    the file. The filing is bookkeeping only: elements name their nodes by tag, and
    gmsh and meshio read such files as they are.
    """
    if n_node <= len(curve_entities):
        raise MeshError(f"cannot write {len(curve_entities)} boundary groups on {n_node} nodes")
    dim_tags = np.tile(np.array([2, 1], dtype=np.int64), (n_node, 1))
    dim_tags[: len(curve_entities), 0] = 1
    dim_tags[: len(curve_entities), 1] = sorted(curve_entities)
    return dim_tags


def _check_writable(raw: RawMesh) -> None:
    """The array shapes the writer relies on; everything else is the validator's job."""
    n_node = len(raw.nodes)
    problems = []
    if raw.nodes.ndim != 2 or raw.nodes.shape[1] != 3:
        problems.append(f"nodes have shape {raw.nodes.shape}, need (n, 3)")
    if raw.triangles.ndim != 2 or raw.triangles.shape[1] != 3:
        problems.append(f"triangles have shape {raw.triangles.shape}, need (m, 3)")
    if len(raw.boundary_edges) != len(raw.boundary_tags):
        problems.append("boundary_edges and boundary_tags differ in length")
    tags = np.asarray(raw.boundary_tags)
    if len(tags) and (tags.min() < 0 or tags.max() >= len(raw.boundary_names)):
        problems.append("boundary_tags do not all index boundary_names")
    if DOMAIN_NAME in raw.boundary_names:
        problems.append(f"'{DOMAIN_NAME}' is reserved for the surface; rename that boundary group")
    for name, values in raw.node_data.items():
        if np.shape(values) != (n_node,):
            problems.append(f"node_data[{name!r}] has shape {np.shape(values)}, need ({n_node},)")
    if problems:
        raise MeshError(f"cannot write {raw.source}: " + "; ".join(problems))
