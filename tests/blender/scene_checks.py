"""What the Blender tests look at: scene contents, tile objects, Blender's own mesh checks."""

from __future__ import annotations

import bmesh
import bpy
import numpy as np


def snapshot() -> dict[str, list[str]]:
    """Names of every object, mesh, curve, collection and material in the file."""
    return {
        "objects": sorted(o.name for o in bpy.data.objects),
        "meshes": sorted(m.name for m in bpy.data.meshes),
        "curves": sorted(c.name for c in bpy.data.curves),
        "collections": sorted(c.name for c in bpy.data.collections),
        "materials": sorted(m.name for m in bpy.data.materials),
    }


def tiles(root) -> list:
    """The tile objects of an assembly (children with the tile role)."""
    return [c for c in root.children if c.tessera.role == "TILE"]


def domain_tiles(root) -> list:
    """The tiles of grid cell (0, 0): one fundamental domain."""
    return [t for t in tiles(root) if tuple(t.tessera.cell) == (0, 0)]


def bmesh_of(mesh) -> bmesh.types.BMesh:
    bm = bmesh.new()
    bm.from_mesh(mesh)
    return bm


def check_closed_manifold(mesh) -> float:
    """Assert Blender's bmesh sees `mesh` as closed and manifold; its signed volume."""
    bm = bmesh_of(mesh)
    try:
        assert len(bm.edges) > 0, mesh.name
        non_manifold = [e.index for e in bm.edges if not e.is_manifold]
        boundary = [e.index for e in bm.edges if e.is_boundary]
        assert not non_manifold, f"{mesh.name}: {len(non_manifold)} non-manifold edges"
        assert not boundary, f"{mesh.name}: {len(boundary)} boundary edges"
        return bm.calc_volume(signed=True)
    finally:
        bm.free()


def shown_mesh(ob):
    """The mesh a tile object shows: its own, or the one of the collection it instances
    (whose single object sits at the origin)."""
    if ob.type == "MESH":
        return ob.data
    assert ob.instance_type == "COLLECTION" and ob.instance_collection is not None, ob.name
    (proto,) = ob.instance_collection.objects
    assert proto.matrix_world == proto.matrix_world.Identity(4)
    return proto.data


def world_vertices(ob) -> np.ndarray:
    """The vertices of `ob` relative to its assembly (parent) as float64 (n, 3)."""
    mesh = shown_mesh(ob)
    co = np.empty(3 * len(mesh.vertices), dtype=np.float64)
    mesh.vertices.foreach_get("co", co)
    m = np.array(ob.matrix_basis, dtype=np.float64)
    return co.reshape(-1, 3) @ m[:3, :3].T + m[:3, 3]


def mesh_arrays(mesh) -> tuple[np.ndarray, np.ndarray]:
    co = np.empty(3 * len(mesh.vertices), dtype=np.float32)
    mesh.vertices.foreach_get("co", co)
    corners = np.empty(len(mesh.loops), dtype=np.int32)
    mesh.loops.foreach_get("vertex_index", corners)
    return co, corners


def geometry(root) -> dict[tuple, tuple[bytes, bytes, bytes]]:
    """Every tile's mesh arrays and placement, keyed by (tile, cell): what the user sees."""
    out = {}
    for t in tiles(root):
        co, corners = mesh_arrays(shown_mesh(t))
        m = np.array(t.matrix_basis, dtype=np.float64)
        out[(t.tessera.tile, *t.tessera.cell)] = (co.tobytes(), corners.tobytes(), m.tobytes())
    return out


def add_preset(name: str, **params):
    """Add > Mesh > Tessera > <preset>, then set parameters in the sidebar; the assembly."""
    assert bpy.ops.object.tessera_add_preset(preset=name) == {"FINISHED"}
    root = bpy.context.active_object
    assert root.tessera.role == "ASSEMBLY"
    group = root.tessera.preset_params()
    for key, value in params.items():
        setattr(group, key, value)
    return root
