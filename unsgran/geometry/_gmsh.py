"""A tidy gmsh session and the extraction of a meshed gmsh model into a RawMesh."""

from __future__ import annotations

import itertools
from collections.abc import Iterator
from contextlib import contextmanager

import gmsh
import numpy as np

from unsgran.geometry._common import orient_boundary_edges, orient_ccw
from unsgran.mesh.raw import RawMesh

# Options that make a call reproducible and the triangles well shaped. Config files are
# not read either, so a user's gmshrc cannot change the mesh.
_DETERMINISTIC_OPTIONS = {
    "General.NumThreads": 1,
    "Mesh.MaxNumThreads2D": 1,
    "Mesh.RandomSeed": 1,
    "Mesh.Algorithm": 6,  # Frontal-Delaunay: near-equilateral triangles
    "Mesh.ElementOrder": 1,
    "Mesh.RecombineAll": 0,
    # The size comes from the background field alone, not from points or curvature.
    "Mesh.MeshSizeFromPoints": 0,
    "Mesh.MeshSizeFromCurvature": 0,
    "Mesh.MeshSizeExtendFromBoundary": 0,
}

_model_names = itertools.count()


@contextmanager
def gmsh_session(verbose: bool = False) -> Iterator[None]:
    """Run the body in a fresh gmsh model with deterministic options.

    If gmsh was not initialised, it is initialised here and finalised on exit, also on
    error. If someone else already runs gmsh, their session is left as found: our model
    is removed and the options we changed are restored.
    """
    owner = not gmsh.isInitialized()
    if owner:
        gmsh.initialize(readConfigFiles=False, interruptible=False)
    options = {**_DETERMINISTIC_OPTIONS, "General.Terminal": int(verbose)}
    saved = {} if owner else {name: gmsh.option.getNumber(name) for name in options}
    previous_model = None if owner else gmsh.model.getCurrent()
    try:
        for name, value in options.items():
            gmsh.option.setNumber(name, value)
        gmsh.model.add(f"unsgran-{next(_model_names)}")
        yield
    finally:
        if owner:
            gmsh.finalize()
        else:
            gmsh.model.remove()
            for name, value in saved.items():
                gmsh.option.setNumber(name, value)
            if previous_model:
                gmsh.model.setCurrent(previous_model)


def set_uniform_size(size: float) -> None:
    """Ask for triangles of edge length ``size`` [m] everywhere."""
    field = gmsh.model.mesh.field.add("MathEval")
    gmsh.model.mesh.field.setString(field, "F", repr(float(size)))
    gmsh.model.mesh.field.setAsBackgroundMesh(field)
    gmsh.option.setNumber("Mesh.MeshSizeMax", size)


def set_box_refinement(size: float, fine: float, box: tuple[float, ...], ramp: float) -> None:
    """Edge length ``fine`` inside ``box`` = (x_min, x_max, y_min, y_max), ``size`` far off.

    The size grows linearly from ``fine`` to ``size`` over the distance ``ramp`` [m]
    outside the box, so the triangles grade smoothly.
    """
    field = gmsh.model.mesh.field.add("Box")
    for key, value in zip(("XMin", "XMax", "YMin", "YMax"), box, strict=True):
        gmsh.model.mesh.field.setNumber(field, key, value)
    gmsh.model.mesh.field.setNumber(field, "ZMin", -1.0)
    gmsh.model.mesh.field.setNumber(field, "ZMax", 1.0)
    gmsh.model.mesh.field.setNumber(field, "VIn", fine)
    gmsh.model.mesh.field.setNumber(field, "VOut", size)
    gmsh.model.mesh.field.setNumber(field, "Thickness", ramp)
    gmsh.model.mesh.field.setAsBackgroundMesh(field)
    gmsh.option.setNumber("Mesh.MeshSizeMax", size)


def extract_raw_mesh(source: str) -> RawMesh:
    """Read the current, meshed gmsh model into a RawMesh.

    Triangles are those of all physical surfaces; boundary groups are the physical curves
    in the order of their physical tags. Only nodes used by triangles are kept, and
    triangles are oriented CCW seen from above, boundary edges with the domain on their
    left.
    """
    node_tags, coords, _ = gmsh.model.mesh.getNodes()
    index_of_tag = np.full(int(node_tags.max()) + 1, -1, dtype=np.int64)
    index_of_tag[node_tags.astype(np.int64)] = np.arange(len(node_tags))
    nodes = coords.reshape(-1, 3)

    triangles = np.concatenate([_elements(2, entity, 3) for entity in _physical_entities(2)]).astype(np.int64)
    names, edges, tags = [], [], []
    for _, group in sorted(gmsh.model.getPhysicalGroups(1)):
        group_edges = [_elements(1, c, 2) for c in gmsh.model.getEntitiesForPhysicalGroup(1, group)]
        edges.append(np.concatenate(group_edges).astype(np.int64))
        tags.append(np.full(len(edges[-1]), len(names), np.int64))
        names.append(gmsh.model.getPhysicalName(1, group) or str(group))
    edges_arr = np.concatenate(edges) if edges else np.empty((0, 2), np.int64)
    tags_arr = np.concatenate(tags) if tags else np.empty(0, np.int64)

    nodes, triangles, edges_arr = _keep_used_nodes(nodes, index_of_tag[triangles], index_of_tag[edges_arr])
    triangles = orient_ccw(nodes, triangles)
    return RawMesh(
        nodes=nodes,
        triangles=triangles,
        boundary_edges=orient_boundary_edges(triangles, edges_arr),
        boundary_tags=tags_arr,
        boundary_names=tuple(names),
        source=source,
    )


def _physical_entities(dim: int) -> list[int]:
    entities = set()
    for _, group in gmsh.model.getPhysicalGroups(dim):
        entities.update(int(e) for e in gmsh.model.getEntitiesForPhysicalGroup(dim, group))
    return sorted(entities)


def _elements(dim: int, entity: int, n_per_element: int) -> np.ndarray:
    """Node tags of the linear elements (lines or triangles) of one entity."""
    element_type = gmsh.model.mesh.getElementType("Line" if dim == 1 else "Triangle", 1)
    _, element_nodes = gmsh.model.mesh.getElementsByType(element_type, entity)
    return np.asarray(element_nodes, dtype=np.int64).reshape(-1, n_per_element)


def _keep_used_nodes(
    nodes: np.ndarray, triangles: np.ndarray, edges: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Drop nodes no triangle uses (gmsh keeps nodes of unmeshed entities) and renumber."""
    used = np.unique(triangles)
    if len(used) == len(nodes):
        return np.ascontiguousarray(nodes, dtype=np.float64), triangles, edges
    new_index = np.full(len(nodes), -1, dtype=np.int64)
    new_index[used] = np.arange(len(used))
    return nodes[used].astype(np.float64), new_index[triangles], new_index[edges]
