"""Tile Surface in Blender: a preset's grid laid onto a mesh object's UV map in the real
host. Every check has an oracle outside the add-on's own reading of the mesh: the mesh is
written by Blender's OBJ exporter and read by the kernel's OBJ reader (`surface:file=`),
whose tiles must be the tile objects (names, vertices, volumes); a spherical band's volume
is the analytic shell's within its faceting; editing or moving the surface object
regenerates the tiles (the kernel's tiles of the edited mesh, the old ones moved)."""

from __future__ import annotations

import math
from pathlib import Path

import bmesh
import bpy
import numpy as np
import pytest
from scene_checks import check_closed_manifold, shown_mesh, tiles, world_vertices

import tessera

RADIUS = 4.0


class BuildCounter:
    """Counts the add-on's kernel builds (wraps its `assembly.build_plan`)."""

    def __init__(self, monkeypatch) -> None:
        import importlib

        module = importlib.import_module("bl_ext.user_default.tessera.assembly")
        original = module.build_plan
        self.count = 0

        def counted(*args, **kwargs):
            self.count += 1
            return original(*args, **kwargs)

        monkeypatch.setattr(module, "build_plan", counted)

    def take(self) -> int:
        n, self.count = self.count, 0
        return n
THICKNESS = 0.25


def triangulated(ob: bpy.types.Object) -> None:
    """Triangulate `ob`'s mesh in place, so Blender's loop triangles and its OBJ export are
    the same triangles."""
    bm = bmesh.new()
    bm.from_mesh(ob.data)
    bmesh.ops.triangulate(bm, faces=bm.faces[:])
    bm.to_mesh(ob.data)
    bm.free()
    ob.data.update()


def sphere_band(z_low: float, z_high: float) -> bpy.types.Object:
    """A UV sphere (Blender's primitive, its own UV map) cut to the band z_low <= z <= z_high."""
    bpy.ops.mesh.primitive_uv_sphere_add(segments=32, ring_count=16, radius=RADIUS, location=(0, 0, 0))
    ob = bpy.context.active_object
    bm = bmesh.new()
    bm.from_mesh(ob.data)
    bmesh.ops.delete(bm, geom=[v for v in bm.verts if not z_low - 1e-6 <= v.co.z <= z_high + 1e-6], context="VERTS")
    bm.to_mesh(ob.data)
    bm.free()
    ob.data.update()
    triangulated(ob)
    return ob


def wavy_sheet() -> bpy.types.Object:
    """A user's mesh: Blender's grid primitive (its own UV map), rippled in z."""
    bpy.ops.mesh.primitive_grid_add(x_subdivisions=13, y_subdivisions=9, size=6.0, location=(0, 0, 0))
    ob = bpy.context.active_object
    for v in ob.data.vertices:
        x, y = v.co.x, v.co.y
        v.co.z = 0.6 * math.sin(0.8 * x) * math.cos(0.5 * y)
    ob.data.update()
    triangulated(ob)
    return ob


def make_active(ob: bpy.types.Object) -> None:
    """Select `ob` alone and make it the active object."""
    for other in bpy.context.view_layer.objects:
        other.select_set(False)
    ob.select_set(True)
    bpy.context.view_layer.objects.active = ob


def kernel_from_obj(ob: bpy.types.Object, path: Path, preset: str, grid: tuple[int, int], keys: str):
    """The kernel's shell of `ob` through Blender's OBJ exporter and the kernel's OBJ reader."""
    make_active(ob)
    bpy.ops.wm.obj_export(
        filepath=str(path),
        export_selected_objects=True,
        forward_axis="Y",
        up_axis="Z",
        export_uv=True,
        export_normals=False,
        export_materials=False,
        apply_modifiers=True,
    )
    spec = f"surface:file={path}" + (f",{keys}" if keys else "")
    return tessera.generate(preset, grid).shell(spec)


def tile_volume(ob: bpy.types.Object) -> float:
    """The signed volume of a tile object's mesh in the assembly's frame (bmesh)."""
    return check_closed_manifold(shown_mesh(ob))


def tile_surface(ob: bpy.types.Object, **options) -> bpy.types.Object:
    make_active(ob)
    assert bpy.ops.object.tessera_tile_surface(**options) == {"FINISHED"}
    root = bpy.context.active_object
    assert root.tessera.role == "ASSEMBLY" and root.tessera.shell_kind == "SURFACE"
    assert not root.tessera.error, root.tessera.error
    return root


def mesh_volume(v: np.ndarray, t: np.ndarray) -> float:
    a, b, c = v[t[:, 0]], v[t[:, 1]], v[t[:, 2]]
    return float((a * np.cross(b, c)).sum() / 6.0)


def assert_tiles_are(root: bpy.types.Object, shell, rtol: float = 1e-4) -> None:
    """The tile objects are the kernel shell's tiles: the same names, and per tile the same
    volume and bounds. (The OBJ holds 6 decimals: a refinement decision at the threshold
    can differ by a vertex, so meshes are compared by what they enclose.)"""
    prefix = root.name + "."
    by_name = {t.name[len(prefix) :]: t for t in tiles(root)}
    assert set(by_name) == set(shell.names)
    size = max(np.ptp(shell.mesh(n)[0], axis=0).max() for n in shell.names[:4])
    for name in shell.names:
        v, t = shell.mesh(name)
        w = world_vertices(by_name[name])
        expected = mesh_volume(v, t)
        got = tile_volume(by_name[name])
        assert abs(got - expected) <= rtol * abs(expected), (name, got, expected)
        assert np.allclose(w.min(axis=0), v.min(axis=0), atol=rtol * size), name
        assert np.allclose(w.max(axis=0), v.max(axis=0), atol=rtol * size), name


def test_tile_surface_on_a_uv_sphere_band_is_the_kernels_and_the_spheres(scene, tmp_path) -> None:
    # The band between polar angles 20 and 70 degrees (rings of the UV sphere: 11.25 degrees).
    z_high, z_low = RADIUS * math.cos(math.radians(20)), RADIUS * math.cos(math.radians(70))
    band = sphere_band(z_low, z_high)
    root = tile_surface(band, preset="pa2d", grid=(8, 2), thickness=THICKNESS, closed="X")
    objects = tiles(root)
    shell = kernel_from_obj(band, tmp_path / "band.obj", "pa2d", (8, 2), f"thickness={THICKNESS},closed=x")
    assert len(objects) == len(shell) == 8 * 2 * len(tessera.generate("pa2d", (1, 1)))
    assert_tiles_are(root, shell)
    volumes = np.array([tile_volume(t) for t in objects])
    assert (volumes > 0).all(), "a tile is inside out"
    kernel = shell.report()["volume"]
    assert abs(volumes.sum() - kernel) < 1e-4 * kernel, (volumes.sum(), kernel)
    # The faceted band's shell against the sphere's: its kept rings span polar angles
    # 22.5..67.5 degrees (the vertices inside 20..70), the thickness centred on the surface.
    theta1, theta2 = math.radians(22.5), math.radians(67.5)
    outer, inner = RADIUS + THICKNESS / 2, RADIUS - THICKNESS / 2
    exact = 2 * math.pi / 3 * (outer**3 - inner**3) * (math.cos(theta1) - math.cos(theta2))
    # Chords of 32 segments and of 11.25-degree rings lose about 1.2 % of the volume.
    assert abs(volumes.sum() - exact) < 0.015 * exact, (volumes.sum(), exact)
    # Rows of the band repeat: the kernel finds fewer unique shapes than tiles.
    assert root.tessera.report.unique_shapes < len(objects)


def test_tile_surface_on_a_user_mesh_follows_its_edits_and_moves(scene, tmp_path, monkeypatch) -> None:
    sheet = wavy_sheet()
    builds = BuildCounter(monkeypatch)
    root = tile_surface(sheet, preset="hex-quad-hex", grid=(3, 2), thickness=0.3)
    bpy.context.view_layer.update()
    # One build per change: the handler does not rebuild what the operator just built.
    assert builds.take() == 1
    shell = kernel_from_obj(sheet, tmp_path / "sheet.obj", "hex-quad-hex", (3, 2), "thickness=0.3")
    assert_tiles_are(root, shell)
    top = max(world_vertices(t)[:, 2].max() for t in tiles(root))

    # Editing the mesh (as a script or a modifier-free edit does) regenerates the tiles:
    # they are the kernel's tiles of the edited mesh.
    for v in sheet.data.vertices:
        v.co.z *= 2.0
    sheet.data.update()
    bpy.context.view_layer.update()
    assert not root.tessera.error, root.tessera.error
    assert builds.take() == 1
    edited = kernel_from_obj(sheet, tmp_path / "edited.obj", "hex-quad-hex", (3, 2), "thickness=0.3")
    assert_tiles_are(root, edited)
    # The ripple's amplitude doubled from 0.6 to 1.2.
    assert max(world_vertices(t)[:, 2].max() for t in tiles(root)) > top + 0.4

    # Moving the surface object moves the tiles with it (a regeneration in its new place):
    # each tile's bounds shift with it, its volume stays.
    def bounds(t):
        w = world_vertices(t)
        return np.concatenate([w.min(axis=0), w.max(axis=0)]), tile_volume(t)

    after_edit = {t.name: bounds(t) for t in tiles(root)}
    sheet.location = (0.0, 0.0, 1.5)
    bpy.context.view_layer.update()
    assert builds.take() == 1
    bpy.context.view_layer.update()
    assert builds.take() == 0, "nothing changed, nothing rebuilt"
    shift = np.array([0.0, 0.0, 1.5, 0.0, 0.0, 1.5])
    for t in tiles(root):
        box, volume = bounds(t)
        assert np.allclose(box, after_edit[t.name][0] + shift, atol=1e-4), t.name
        assert volume == pytest.approx(after_edit[t.name][1], rel=1e-6), t.name

    # A parameter change regenerates too; a rebuild that cannot run keeps the tiles.
    root.tessera.shell_thickness = 0.15
    assert not root.tessera.error, root.tessera.error
    volume = sum(tile_volume(t) for t in tiles(root))
    assert volume == pytest.approx(0.5 * edited.report()["volume"], rel=0.05)
    kept = {t.name: world_vertices(t).copy() for t in tiles(root)}
    root.tessera.shell_surface = None
    assert "no Surface object" in root.tessera.error, root.tessera.error
    assert all(np.array_equal(world_vertices(t), kept[t.name]) for t in tiles(root))


def test_tile_surface_names_a_missing_uv_map_and_creates_nothing(scene) -> None:
    sheet = wavy_sheet()
    sheet.data.uv_layers.remove(sheet.data.uv_layers[0])
    before = sorted(o.name for o in bpy.data.objects)
    make_active(sheet)
    with pytest.raises(RuntimeError, match="has no UV map"):
        bpy.ops.object.tessera_tile_surface(preset="pa2d", grid=(2, 2))
    assert sorted(o.name for o in bpy.data.objects) == before
    assert "UV map" in bpy.context.window_manager.tessera_error


def test_tile_surface_on_a_turned_scaled_surface_and_a_moved_assembly(scene, tmp_path, monkeypatch) -> None:
    # The band turned, scaled by 1.5 and moved; then the assembly itself turned and moved.
    # Oracles: the kernel's tiles of Blender's OBJ export (written in world coordinates), and
    # the sphere: no tile vertex lies deeper than the thickness (and the facets' sag) below
    # the radius-6 sphere about the band's new centre.
    z_high, z_low = RADIUS * math.cos(math.radians(20)), RADIUS * math.cos(math.radians(70))
    band = sphere_band(z_low, z_high)
    band.rotation_euler = (0.3, -0.5, 0.8)
    band.scale = (1.5, 1.5, 1.5)
    band.location = (2.0, -1.0, 0.5)
    bpy.context.view_layer.update()
    builds = BuildCounter(monkeypatch)
    root = tile_surface(band, preset="pa2d", grid=(8, 2), thickness=THICKNESS, closed="X")
    root.rotation_euler = (0.0, 0.4, 0.7)
    root.location = (-3.0, 1.0, 2.0)
    bpy.context.view_layer.update()
    assert not root.tessera.error, root.tessera.error
    assert builds.take() == 2, "one build by the operator, one for the assembly's move"
    to_world = np.array(root.matrix_world, dtype=np.float64)

    def in_world(t) -> np.ndarray:
        return world_vertices(t) @ to_world[:3, :3].T + to_world[:3, 3]

    shell = kernel_from_obj(band, tmp_path / "turned.obj", "pa2d", (8, 2), f"thickness={THICKNESS},closed=x")
    prefix = root.name + "."
    by_name = {t.name[len(prefix) :]: t for t in tiles(root)}
    assert set(by_name) == set(shell.names)
    for name in shell.names:
        v, t = shell.mesh(name)
        w = in_world(by_name[name])
        assert abs(tile_volume(by_name[name]) - mesh_volume(v, t)) <= 1e-4 * mesh_volume(v, t), name
        assert np.allclose(w.min(axis=0), v.min(axis=0), atol=1e-3), name
        assert np.allclose(w.max(axis=0), v.max(axis=0), atol=1e-3), name
    radius = 1.5 * RADIUS
    # The facets' deepest point: the centre of a quad 11.25 degrees each way (32 segments,
    # 16 rings) is at R cos^2(5.625 degrees) from the centre.
    sag = radius * (1.0 - math.cos(math.pi / 32) ** 2)
    distances = np.concatenate([np.linalg.norm(in_world(t) - np.array(band.location), axis=1) for t in tiles(root)])
    assert distances.min() >= radius - THICKNESS / 2 - sag - 1e-3, distances.min()
    # (No outer bound: pa2d's jagged outline reaches past the band's rim, where the map goes
    # on along the surface's tangent, away from the sphere.)
    assert np.median(distances) == pytest.approx(radius, abs=THICKNESS / 2)
    # The assembly's motion is rigid: the tiles enclose what they enclosed before it moved.
    assert sum(tile_volume(t) for t in tiles(root)) == pytest.approx(shell.report()["volume"], rel=1e-4)


def test_tile_surface_waits_for_edit_mode_and_rebuilds_once_on_leaving(scene, tmp_path, monkeypatch) -> None:
    sheet = wavy_sheet()
    builds = BuildCounter(monkeypatch)
    root = tile_surface(sheet, preset="pa2d", grid=(3, 2), thickness=0.3)
    bpy.context.view_layer.update()
    assert builds.take() == 1
    before = {t.name: world_vertices(t).copy() for t in tiles(root)}
    make_active(sheet)
    assert bpy.ops.object.mode_set(mode="EDIT") == {"FINISHED"}
    bm = bmesh.from_edit_mesh(sheet.data)
    for v in bm.verts:
        v.co.z += 0.5 * v.co.x / 3.0  # tilt the sheet
    bmesh.update_edit_mesh(sheet.data)
    bpy.context.view_layer.update()
    bpy.context.view_layer.update()
    # Nothing rebuilds while the surface is edited: the tiles are as they were.
    assert builds.take() == 0
    assert all(np.array_equal(world_vertices(t), before[t.name]) for t in tiles(root))
    assert bpy.ops.object.mode_set(mode="OBJECT") == {"FINISHED"}
    bpy.context.view_layer.update()
    assert builds.take() == 1, "leaving Edit Mode rebuilds once"
    assert not root.tessera.error, root.tessera.error
    tilted = kernel_from_obj(sheet, tmp_path / "tilted.obj", "pa2d", (3, 2), "thickness=0.3")
    assert_tiles_are(root, tilted)
    def changed(t) -> bool:
        w = world_vertices(t)
        return w.shape != before[t.name].shape or not np.allclose(w, before[t.name])

    moved = [t for t in tiles(root) if changed(t)]
    assert moved, "the tilted sheet's tiles are the old ones"
