"""Tile arrays (numpy) into Blender mesh datablocks, in bulk.

Vertices, corners and faces go in through `foreach_set` on whole arrays; no Python loop runs
per vertex or per face. The mesh datablock is refilled in place (`clear_geometry`), so every
object using it, its materials and its name stay.
"""

from __future__ import annotations

from typing import Any

import bpy
import numpy as np
import numpy.typing as npt


def fill_mesh(
    mesh: bpy.types.Mesh,
    vertices: npt.NDArray[np.float64],
    triangles: npt.NDArray[np.uint32],
    edges: npt.NDArray[np.uint32],
) -> None:
    """Replace the geometry of `mesh` by the triangle mesh (`vertices` (n, 3), `triangles`
    (m, 3), counter-clockwise seen from outside; a mirror image comes mirrored from the
    kernel), shaded smooth with its feature edges `edges` ((k, 2) vertex pairs, the kernel's
    `Prototype.edges`) sharp: the tile's own edges stay crisp and its curved (twisted)
    faces look curved, sliver triangles and all."""
    co = np.array(vertices, dtype=np.float32, order="C")
    corners = np.array(triangles, dtype=np.int32, order="C")
    n_tri = len(corners)

    mesh.clear_geometry()
    mesh.vertices.add(len(co))
    _set_attribute(mesh, "position", "FLOAT_VECTOR", "vector", co.ravel(), mesh.vertices, "co")
    mesh.loops.add(3 * n_tri)
    _set_attribute(mesh, ".corner_vert", "INT", "value", corners.ravel(), mesh.loops, "vertex_index")
    mesh.polygons.add(n_tri)
    mesh.polygons.foreach_set("loop_start", np.arange(0, 3 * n_tri, 3, dtype=np.int32))
    mesh.update(calc_edges=True)
    mesh.shade_smooth()
    sharp = sharp_edges(mesh, edges)
    # shade_smooth drops Blender's own "sharp_edge"; one of another kind (a user's) goes too.
    attribute = mesh.attributes.get("sharp_edge")
    if attribute is not None and (attribute.data_type != "BOOLEAN" or attribute.domain != "EDGE"):
        mesh.attributes.remove(attribute)
        attribute = None
    if attribute is None:
        attribute = mesh.attributes.new("sharp_edge", "BOOLEAN", "EDGE")
    attribute.data.foreach_set("value", sharp)


def sharp_edges(mesh: bpy.types.Mesh, edges: npt.NDArray[np.uint32]) -> npt.NDArray[np.bool_]:
    """Per edge of `mesh`, whether it is one of the vertex pairs `edges` (either order)."""
    ends = np.empty(2 * len(mesh.edges), dtype=np.int64)
    mesh.edges.foreach_get("vertices", ends)
    ends = np.sort(ends.reshape(-1, 2), axis=1)
    n = max(len(mesh.vertices), 1)
    wanted = np.sort(np.asarray(edges, dtype=np.int64).reshape(-1, 2), axis=1)
    return np.isin(ends[:, 0] * n + ends[:, 1], wanted[:, 0] * n + wanted[:, 1])


def _set_attribute(
    mesh: bpy.types.Mesh, name: str, data_type: str, field: str, values: Any, fallback: Any, fallback_field: str
) -> None:
    """Write `values` into the mesh's attribute `name` (the array Blender keeps them in: a
    corner's vertex is `.corner_vert`). Through `MeshLoop.vertex_index` the same write goes
    element by element: 15 ms for 150 k corners against 0.2 ms. A Blender without that
    attribute gets the element path."""
    attribute = mesh.attributes.get(name)
    if attribute is not None and attribute.data_type == data_type and len(attribute.data) * _width(data_type) == len(values):
        attribute.data.foreach_set(field, values)
    else:
        fallback.foreach_set(fallback_field, values)


def _width(data_type: str) -> int:
    return 3 if data_type == "FLOAT_VECTOR" else 1


def mesh_arrays(mesh: bpy.types.Mesh) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.int32]]:
    """The vertex positions (n, 3) and corner vertex indices (flat) of `mesh`."""
    co = np.empty(3 * len(mesh.vertices), dtype=np.float32)
    mesh.vertices.foreach_get("co", co)
    corners = np.empty(len(mesh.loops), dtype=np.int32)
    mesh.loops.foreach_get("vertex_index", corners)
    return co.reshape(-1, 3), corners
