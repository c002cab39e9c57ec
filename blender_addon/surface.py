"""A mesh object as the base surface of a shell ("Tile Surface").

The kernel takes a triangle mesh with a UV map (`tessera.Assembly.shell("surface", vertices=,
triangles=, uvs=)`): the flat grid is laid onto the UV map's bounds, each point of a tile
is found in its UV triangle and z runs along the surface's normal. This module only reads
the surface: the evaluated mesh (modifiers applied), triangulated by Blender's own loop
triangles, one UV pair per triangle corner from the active UV map (so seams and islands
come through as Blender stores them), in the assembly's coordinates (the surface object's
world matrix, then the inverse of the assembly's), so the tiles sit on the surface wherever
the two objects are.

Parametric: a depsgraph handler regenerates every assembly whose surface changed (its
geometry, its UV map or its transform) or whose own transform changed, so the tiles stay on
the surface; not while the surface is in Edit Mode (leaving Edit Mode writes the mesh and
regenerates once).
"""

from __future__ import annotations

import hashlib
import traceback
from typing import Any

import bpy
import numpy as np
from bpy.app.handlers import persistent


class SurfaceInputError(ValueError):
    """A Surface shell without a usable surface object; the message names what is missing."""


def surface_object(props: Any) -> bpy.types.Object:
    """The mesh object of a Surface shell, or a `SurfaceInputError` naming what is wrong."""
    ob = props.shell_surface
    if ob is None:
        raise SurfaceInputError("Shell is Surface but no Surface object is set: pick a mesh with a UV map")
    if ob.type != "MESH":
        raise SurfaceInputError(f"Surface '{ob.name}' is a {ob.type.lower()}, not a mesh")
    return ob


def surface_arrays(props: Any, depsgraph: bpy.types.Depsgraph | None = None) -> dict[str, Any]:
    """The keys of `tessera.Assembly.shell` for the Surface shell of `props` (an assembly's
    recipe): `vertices` (n, 3) in the assembly's coordinates, `triangles` (m, 3), `uvs`
    (3m, 2) per triangle corner and `name` (the object's)."""
    ob = surface_object(props)
    if depsgraph is None:
        depsgraph = _depsgraph or bpy.context.evaluated_depsgraph_get()
    evaluated = ob.evaluated_get(depsgraph)
    mesh = evaluated.to_mesh()
    try:
        uv = mesh.uv_layers.active
        if uv is None:
            raise SurfaceInputError(
                f"Surface '{ob.name}' has no UV map: unwrap it (UV > Unwrap) or add one in Object Data > UV Maps"
            )
        mesh.calc_loop_triangles()
        n = len(mesh.vertices)
        m = len(mesh.loop_triangles)
        if m == 0:
            raise SurfaceInputError(f"Surface '{ob.name}' has no faces")
        co = np.empty(3 * n, dtype=np.float64)
        mesh.vertices.foreach_get("co", co)
        triangles = np.empty(3 * m, dtype=np.int64)
        mesh.loop_triangles.foreach_get("vertices", triangles)
        loops = np.empty(3 * m, dtype=np.int64)
        mesh.loop_triangles.foreach_get("loops", loops)
        per_loop = np.empty(2 * len(mesh.loops), dtype=np.float64)
        uv.uv.foreach_get("vector", per_loop)
    finally:
        evaluated.to_mesh_clear()
    root = props.id_data
    to_root = np.array(root.matrix_world.inverted() @ ob.matrix_world, dtype=np.float64)
    vertices = co.reshape(-1, 3) @ to_root[:3, :3].T + to_root[:3, 3]
    return {
        "vertices": vertices,
        "triangles": triangles.reshape(-1, 3),
        "uvs": per_loop.reshape(-1, 2)[loops],
        "name": ob.name,
    }


def digest(arrays: dict[str, Any]) -> str:
    """The fingerprint of surface arrays read by `surface_arrays`."""
    h = hashlib.blake2b(digest_size=16)
    for key in ("vertices", "triangles", "uvs"):
        h.update(np.ascontiguousarray(arrays[key]).tobytes())
    return f"{arrays['name']}:{h.hexdigest()}"


def fingerprint(props: Any) -> str:
    """A digest of the surface the recipe reads (geometry, UVs, placement), for the plan
    cache: it changes whenever the tiles would."""
    try:
        return digest(surface_arrays(props))
    except SurfaceInputError as e:
        return f"error: {e}"


# The depsgraph the handler was given, while it runs: surfaces are read from it instead of
# asking the context for one (which may evaluate the scene again from inside its handler).
_depsgraph: bpy.types.Depsgraph | None = None


def _candidates(updated: set[str]) -> list[bpy.types.Object]:
    """Assemblies with a Surface shell on one of the `updated` objects, or updated themselves."""
    found = []
    for ob in bpy.data.objects:
        props = ob.tessera
        if props.role != "ASSEMBLY" or props.shell_kind != "SURFACE":
            continue
        base = props.shell_surface
        if ob.name in updated or (base is not None and base.name in updated and base.mode != "EDIT"):
            found.append(ob)
    return found


@persistent
def on_depsgraph_update(scene: bpy.types.Scene, depsgraph: bpy.types.Depsgraph) -> None:
    """Regenerate the Surface shells whose surface (or assembly) changed. A candidate is
    rebuilt only when its recipe key (which holds the surface's fingerprint) differs from
    its last build's, so the handler's own rebuilds (which tag the assembly) end there."""
    global _depsgraph
    from . import assembly

    if assembly.is_rebuilding():
        return
    updated: set[str] = set()
    meshes: set[str] = set()
    for update in depsgraph.updates:
        target = update.id
        if isinstance(target, bpy.types.Object):
            if update.is_updated_geometry or update.is_updated_transform:
                updated.add(target.original.name)
        elif isinstance(target, bpy.types.Mesh) and update.is_updated_geometry:
            meshes.add(target.original.name)
    if meshes:
        for ob in bpy.data.objects:
            if ob.type == "MESH" and ob.data is not None and ob.data.name in meshes:
                updated.add(ob.name)
    if not updated:
        return
    _depsgraph = depsgraph
    try:
        for root in _candidates(updated):
            try:
                if not assembly.is_current(root):
                    assembly.regenerate_from_property(root)
            except Exception as e:  # noqa: BLE001 - a handler must never break Blender's update
                traceback.print_exc()
                root.tessera.error = f"{type(e).__name__}: {e}"
    finally:
        _depsgraph = None


def register() -> None:
    if on_depsgraph_update not in bpy.app.handlers.depsgraph_update_post:
        bpy.app.handlers.depsgraph_update_post.append(on_depsgraph_update)


def unregister() -> None:
    if on_depsgraph_update in bpy.app.handlers.depsgraph_update_post:
        bpy.app.handlers.depsgraph_update_post.remove(on_depsgraph_update)
