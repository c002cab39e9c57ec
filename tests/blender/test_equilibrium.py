"""Analyse Equilibrium from the sidebar: the kernel's verdict and load factor on the assembly
shown (weight, friction, a downward load on the selected tiles), the contact forces drawn as
arrows from each centre of pressure, tiles coloured by friction use, and a failed analysis or
a rebuild that leaves nothing behind."""

from __future__ import annotations

import bpy
import numpy as np
import pytest
from scene_checks import add_preset, snapshot, tiles

import tessera


def forces(root):
    arrows = [c for c in root.children if c.tessera.role == "FORCES"]
    assert len(arrows) <= 1
    return arrows[0] if arrows else None


def test_equilibrium_shows_the_verdict_arrows_and_colours(scene) -> None:
    root = add_preset("hex-quad-hex")
    root.tessera.grid = (3, 3)
    colours = {ob.name: tuple(ob.color) for ob in tiles(root)}
    assert bpy.ops.object.tessera_equilibrium() == {"FINISHED"}
    state = root.tessera.equilibrium
    expected = tessera.generate("hex-quad-hex", (3, 3)).equilibrium(fixed="ring", friction=0.6)
    assert state.analysed and state.stands == expected.stands is True
    assert state.free_tiles == len(expected.free) and state.fixed_tiles == len(expected.fixed)
    assert state.load_factor_kind == "no_load" and state.loaded_tiles == 0
    assert state.summary.splitlines()[0] == expected.summary().splitlines()[0]
    # One arrow (8 corners) per loaded contact, each starting at its centre of pressure.
    loaded = [c for c in expected.contacts if c["normal_force"] > 0.0]
    ob = forces(root)
    assert ob is not None and ob.parent == root
    corners = np.array([v.co[:] for v in ob.data.vertices]).reshape(-1, 8, 3)
    assert len(corners) == len(loaded) > 0
    starts = corners[:, :4].mean(axis=1)
    assert np.allclose(starts, np.array([c["pressure_centre"] for c in loaded]), atol=1e-4)
    # The arrow points along the force it carries; the largest is the thickest.
    ends = corners[:, 4:].mean(axis=1)
    k = int(np.argmax([c["normal_force"] for c in loaded]))
    direction = (ends[k] - starts[k]) / np.linalg.norm(ends[k] - starts[k])
    f = np.array(loaded[k]["force"])
    assert np.allclose(direction, f / np.linalg.norm(f), atol=1e-4)
    # Free tiles get the utilisation ramp, the frame grey.
    changed = [ob for ob in tiles(root) if tuple(ob.color) != colours[ob.name]]
    assert len(changed) == len(tiles(root))
    assert 0.0 < state.max_friction_use <= 1.0 + 1e-6

    # Clear: arrows gone (object and mesh), colours back.
    assert bpy.ops.object.tessera_equilibrium_clear() == {"FINISHED"}
    assert forces(root) is None and not state.analysed
    assert not any(m.name.endswith(".forces") for m in bpy.data.meshes)
    assert {ob.name: tuple(ob.color) for ob in tiles(root)} == colours


def test_a_load_on_the_selected_tile_gets_a_load_factor(scene) -> None:
    root = add_preset("hex-quad-hex")
    root.tessera.grid = (3, 3)
    kernel = tessera.generate("hex-quad-hex", (3, 3))
    centre = [ob for ob in tiles(root) if tuple(ob.tessera.cell) == (1, 1)][0]
    for ob in bpy.context.view_layer.objects:
        ob.select_set(False)
    centre.select_set(True)
    bpy.context.view_layer.objects.active = root
    state = root.tessera.equilibrium
    state.load = 5.0
    state.friction = 0.3
    assert bpy.ops.object.tessera_equilibrium() == {"FINISHED"}
    name = next(i.name for i in kernel.instances() if (i.tile, *i.cell) == (centre.tessera.tile, 1, 1))
    expected = kernel.equilibrium(fixed="ring", friction=0.3, loads=[(name, (0.0, 0.0, -5.0))])
    assert state.loaded_tiles == 1
    assert state.stands == expected.stands
    assert state.load_factor_kind == expected.load_factor_kind
    if expected.load_factor is not None:
        assert state.load_factor == pytest.approx(expected.load_factor, rel=1e-5)


def test_a_failed_analysis_and_a_rebuild_leave_nothing_behind(scene) -> None:
    root = add_preset("hex-quad-hex")  # 1 x 1 grid: the ring of cells is every tile
    before = snapshot()
    colours = [tuple(ob.color) for ob in tiles(root)]
    with pytest.raises(RuntimeError):
        bpy.ops.object.tessera_equilibrium()
    state = root.tessera.equilibrium
    assert "no free tile" in state.error and not state.analysed
    assert snapshot() == before and [tuple(ob.color) for ob in tiles(root)] == colours
    # After a successful analysis, a rebuild (new grid) drops the arrows and the verdict.
    root.tessera.grid = (3, 3)
    assert bpy.ops.object.tessera_equilibrium() == {"FINISHED"}
    assert forces(root) is not None
    root.tessera.grid = (4, 3)
    assert forces(root) is None and not root.tessera.equilibrium.analysed
    assert not any(m.name.endswith(".forces") for m in bpy.data.meshes)


def test_gravity_points_down_the_scene_when_the_assembly_is_turned(scene) -> None:
    import math

    from mathutils import Euler, Vector

    root = add_preset("hex-quad-hex")
    root.tessera.grid = (3, 3)
    root.rotation_euler = Euler((math.radians(90.0), 0.0, 0.0))  # the slab stood up as a wall
    bpy.context.view_layer.update()
    assert bpy.ops.object.tessera_equilibrium() == {"FINISHED"}
    local = tuple(root.matrix_world.to_3x3().normalized().inverted() @ Vector((0.0, 0.0, -9.81)))
    assert abs(local[2]) < 1e-6 and abs(abs(local[1]) - 9.81) < 1e-6
    expected = tessera.generate("hex-quad-hex", (3, 3)).equilibrium(fixed="ring", gravity=local)
    state = root.tessera.equilibrium
    assert state.stands == expected.stands
    assert state.summary.splitlines()[0] == expected.summary().splitlines()[0]
    # In-plane gravity loads the tiles differently from the flat slab.
    flat = tessera.generate("hex-quad-hex", (3, 3)).equilibrium(fixed="ring")
    assert state.summary != flat.summary()


def test_a_background_analysis_gives_the_foreground_verdict_and_cancels(scene) -> None:
    import sys

    import blender_env

    equilibrium = sys.modules[f"{blender_env.MODULE}.equilibrium"]
    root = add_preset("hex-quad-hex")
    root.tessera.grid = (3, 3)
    state = root.tessera.equilibrium
    before = snapshot()
    colours = {ob.name: tuple(ob.color) for ob in tiles(root)}
    # Cancelled: nothing in the scene.
    job = equilibrium.job(root)
    job.cancel()
    job.start().wait()
    assert isinstance(job.error, tessera.CancelledError)
    assert equilibrium.finish(root, job) is job.error
    assert "cancelled" in state.error and not state.analysed and forces(root) is None
    assert snapshot() == before and {ob.name: tuple(ob.color) for ob in tiles(root)} == colours
    # Finished: the verdict, arrows and colours of the foreground operator.
    job = equilibrium.job(root).start()
    job.wait()
    assert not state.analysed, "the thread never touches the scene"
    assert equilibrium.finish(root, job) is None and not state.error
    # The summary's last line is the solve time.
    shown = (state.stands, state.load_factor_kind, state.free_tiles, state.contacts, state.summary.splitlines()[0])
    arrows = len(forces(root).data.vertices)
    assert bpy.ops.object.tessera_equilibrium_clear() == {"FINISHED"}
    assert bpy.ops.object.tessera_equilibrium() == {"FINISHED"}
    assert (state.stands, state.load_factor_kind, state.free_tiles, state.contacts, state.summary.splitlines()[0]) == shown
    assert len(forces(root).data.vertices) == arrows > 0
