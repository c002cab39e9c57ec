"""Tile arrays (numpy) into Blender mesh datablocks, in bulk.

Vertices, corners and faces go in through `foreach_set` on whole arrays; no Python loop runs
per vertex or per face. The mesh datablock is refilled in place (`clear_geometry`), so every
object using it, its materials and its name stay.
"""

from __future__ import annotations

import math
from typing import Any

import bpy
import numpy as np
import numpy.typing as npt

# Edges between faces meeting at more than this angle are sharp; the faces are shaded
# smooth otherwise, so the curved (hyperbolic paraboloid) interfaces look curved and the
# tile's creases stay crisp.
SHARP_ANGLE = math.radians(30.0)


def fill_mesh(
    mesh: bpy.types.Mesh,
    vertices: npt.NDArray[np.float64],
    triangles: npt.NDArray[np.uint32],
) -> None:
    """Replace the geometry of `mesh` by the triangle mesh (`vertices` (n, 3), `triangles`
    (m, 3), counter-clockwise seen from outside; a mirror image comes mirrored from the
    kernel)."""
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
    mesh.set_sharp_from_angle(angle=SHARP_ANGLE)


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
