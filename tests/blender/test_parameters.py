"""Changing a recipe property in the sidebar regenerates the assembly in place (same
objects, new geometry); undo restores the previous geometry; a rejected value keeps it."""

from __future__ import annotations

import bpy
import tessera
from scene_checks import add_preset, check_closed_manifold, geometry, snapshot, tiles


def test_parameter_change_regenerates_in_place(scene) -> None:
    root = add_preset("hex-quad-hex")
    name = root.name
    kept = {ob.name: ob for ob in tiles(root)}
    old = geometry(root)
    root.tessera.preset_params().n = 6
    assert root.tessera.error == ""
    assert bpy.data.objects[name] == root
    now = tiles(root)
    assert len(now) == len(tessera.generate("hex-quad-hex", n=6))
    # The first 16 tile objects are the same objects, refilled.
    for ob in now:
        if ob.tessera.tile < 16:
            assert kept[ob.name] == ob
    assert geometry(root) != old
    for ob in now:
        assert check_closed_manifold(ob.data) > 0.0


def test_tolerance_change_regenerates(scene) -> None:
    root = add_preset("hermite")
    old = geometry(root)
    triangles = root.tessera.report.triangles
    root.tessera.preset_params().tolerance = 1e-4
    assert root.tessera.error == ""
    assert root.tessera.report.triangles > triangles
    assert geometry(root) != old


def test_preset_switch_keeps_the_object(scene) -> None:
    root = add_preset("hex-quad-hex")
    root.tessera.preset_enum = "pent-quad-pent"
    assert root.tessera.error == ""
    assert root.tessera.preset == "pent-quad-pent"
    assert len(tiles(root)) == len(tessera.generate("pent-quad-pent"))
    assert root.tessera.report.tile_count == len(tiles(root))


def test_undo_restores_previous_geometry(scene) -> None:
    root = add_preset("hex-quad-hex")
    name = root.name
    bpy.ops.ed.undo_push(message="Add hex-quad-hex")
    old = geometry(root)
    old_snapshot = snapshot()
    root.tessera.grid = (2, 2)
    root.tessera.preset_params().thickness = 2.0
    bpy.ops.ed.undo_push(message="Tessera parameters")
    assert len(tiles(root)) == 4 * 16
    assert geometry(root) != old

    assert bpy.ops.ed.undo() == {"FINISHED"}
    root = bpy.data.objects[name]  # undo reloads the file's data: look objects up again
    assert tuple(root.tessera.grid) == (1, 1)
    assert root.tessera.preset_params().thickness == 1.0
    assert snapshot() == old_snapshot
    assert geometry(root) == old

    assert bpy.ops.ed.redo() == {"FINISHED"}
    root = bpy.data.objects[name]
    assert len(tiles(root)) == 4 * 16


def test_rejected_value_keeps_the_old_tiles(scene) -> None:
    root = add_preset("hex-quad-hex")
    old = geometry(root)
    before = snapshot()
    root.tessera.preset_params().rows = 5  # in range, but the preset needs an even number
    assert "rows" in root.tessera.error
    assert geometry(root) == old
    assert snapshot() == before
    root.tessera.preset_params().rows = 6
    assert root.tessera.error == ""
    assert len(tiles(root)) == 24


def test_oversized_grid_is_an_error_not_a_crash(scene) -> None:
    root = add_preset("hex-quad-hex")
    before = snapshot()
    old = geometry(root)
    root.tessera.grid = (1000, 1000)  # 16 million placed tiles: past the kernel's budget
    assert root.tessera.error != ""
    assert geometry(root) == old
    assert snapshot() == before


def test_adding_is_one_undo_step(scene) -> None:
    """The Add operator as the menu runs it: with an undo push (the `undo=True` argument of
    bpy.ops; a plain script call pushes none), so Ctrl+Z removes everything it created."""
    bpy.ops.ed.undo_push(message="empty scene")
    before = snapshot()
    assert bpy.ops.object.tessera_add_preset("EXEC_DEFAULT", True, preset="pent-quad-pent") == {"FINISHED"}
    assert len(tiles(bpy.context.active_object)) == 4
    assert bpy.ops.ed.undo() == {"FINISHED"}
    assert snapshot() == before
    assert bpy.ops.ed.redo() == {"FINISHED"}
    assert len(bpy.data.objects) == 5

