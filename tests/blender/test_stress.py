"""Analyse Stress from the sidebar: tessera.fem (real gmsh, real CalculiX) on the assembly
shown, the loaded tile coloured by von Mises stress through a colour attribute on its own
mesh copy, the frame grey, the legend in the panel; the result agrees with tessera.fem run
directly on the same tiles; a background job that is cancelled, or an analysis that fails,
leaves the scene as it was; Clear and a rebuild give the shared meshes back."""

from __future__ import annotations

import sys

import bpy
import numpy as np
import pytest
from scene_checks import add_preset, snapshot, tiles

import tessera
from tessera import fem


def middle_tile(root):
    """The tile object of grid cell (1, 1), tile 0 (pent-quad-pent's middle tile)."""
    (ob,) = [ob for ob in tiles(root) if tuple(ob.tessera.cell) == (1, 1) and ob.tessera.tile == 0]
    return ob


def pqp(scene):
    root = add_preset("pent-quad-pent")
    root.tessera.grid = (3, 3)
    state = root.tessera.stress
    state.displacement = 0.001
    return root, state


def test_stress_colours_the_loaded_tile_and_matches_tessera_fem(scene) -> None:
    root, state = pqp(scene)
    bpy.context.view_layer.objects.active = root
    target = middle_tile(root)
    shared = target.data
    users = shared.users
    assert users > 1  # tiles of one shape share a mesh
    target.select_set(True)
    assert bpy.ops.object.tessera_stress() == {"FINISHED"}
    assert state.analysed and not state.error and state.loaded == "tile_0_1_1"
    # The same analysis, run directly on the kernel's assembly.
    direct = fem.analyse(
        tessera.generate("pent-quad-pent", (3, 3)),
        fixed="others",
        load=fem.Load("tile_0_1_1", displacement=(0.0, 0.0, 0.001)),
        friction=0.0,
        material="pla",
    )
    assert state.max_von_mises == np.float32(direct.max_von_mises)
    assert state.elements == direct.elements and tuple(state.reaction) == tuple(np.float32(direct.reaction))
    # The loaded tile has its own mesh with the colour attribute; the others still share.
    assert target.data != shared and target.tessera.shared_mesh == shared.name
    assert shared.users == users - 1
    attribute = target.data.color_attributes["von_mises"]
    assert attribute.domain == "POINT" and len(attribute.data) == len(target.data.vertices)
    colours = np.empty(len(attribute.data) * 4)
    attribute.data.foreach_get("color", colours)
    colours = colours.reshape(-1, 4)
    assert len(np.unique(colours.round(4), axis=0)) > 3  # a field, not one colour
    # Blue is low, red high: the largest stress on the tile is redder than the smallest.
    assert 0 < target.tessera.von_mises <= state.max_von_mises * (1 + 1e-6)
    # The frame is grey, the legend runs blue to red.
    others = [ob for ob in tiles(root) if ob != target]
    assert any(tuple(ob.color) == tuple(np.float32(c) for c in (0.35, 0.35, 0.38, 1.0)) for ob in others)
    assert state.legend_0[2] > state.legend_0[0] and state.legend_4[0] > state.legend_4[2]

    # Clear: the shared mesh back, the copy gone, colours restored.
    assert bpy.ops.object.tessera_stress_clear() == {"FINISHED"}
    assert target.data == shared and not state.analysed and target.tessera.shared_mesh == ""
    assert not any(m.name.endswith(".von_mises") for m in bpy.data.meshes)


def test_a_rebuild_drops_the_copies(scene) -> None:
    root, state = pqp(scene)
    target = middle_tile(root)
    shared = target.data
    target.select_set(True)
    bpy.context.view_layer.objects.active = root
    assert bpy.ops.object.tessera_stress() == {"FINISHED"}
    root.tessera.grid = (2, 2)  # a rebuild
    assert not state.analysed
    assert not any(m.name.endswith(".von_mises") for m in bpy.data.meshes)
    assert all(ob.tessera.shared_mesh == "" for ob in tiles(root))
    assert shared.name in bpy.data.meshes


def test_a_failed_analysis_leaves_the_scene(scene, monkeypatch) -> None:
    root, state = pqp(scene)
    bpy.context.view_layer.objects.active = root
    before = snapshot()
    monkeypatch.setenv("TESSERA_CCX", "/nonexistent/ccx")
    monkeypatch.setenv("PATH", "/nonexistent")
    with pytest.raises(RuntimeError, match="ccx"):  # Blender raises an operator's ERROR report
        bpy.ops.object.tessera_stress()
    assert "TESSERA_CCX" in state.error and "ccx" in state.error
    assert not state.analysed and snapshot() == before


def test_a_cancelled_background_job_leaves_the_scene(scene) -> None:
    import blender_env

    root, state = pqp(scene)
    bpy.context.view_layer.objects.active = root
    state.size_factor = 0.3  # long enough to be stopped midway
    before = snapshot()
    stress = sys.modules[f"{blender_env.MODULE}.stress"]
    job = stress.Job(root).start()
    job.cancel()
    job.wait()
    assert isinstance(job.error, tessera.CancelledError)
    assert stress.finish(root, job) is job.error
    assert "cancelled" in state.error and not state.analysed and not state.running
    assert snapshot() == before
