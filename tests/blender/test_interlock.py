"""Analyse Interlocking from the sidebar: the kernel's verdict on the assembly shown, the
tiles its witness moves marked and coloured, the witness shown by Show Motion, and a failed
analysis that leaves the scene as it was."""

from __future__ import annotations

import bpy
import numpy as np
import pytest
from mathutils import Matrix
from scene_checks import add_preset, tiles

import tessera

def scene_state(root) -> list[tuple]:
    """Everything the analysis may touch on the tiles: names, colours, placements, marks."""
    return [
        (
            ob.name,
            tuple(ob.color),
            tuple(tuple(r) for r in ob.matrix_basis),
            ob.tessera.moving,
            ob.tessera.held,
        )
        for ob in tiles(root)
    ]


def kernel_names(root) -> dict[str, bpy.types.Object]:
    """The tile objects by the kernel's instance names (`tile_<i>_<gx>_<gy>`)."""
    prefix = root.name + "."
    return {ob.name[len(prefix) :]: ob for ob in tiles(root)}


def test_not_interlocked_preset_marks_the_moving_tiles(scene) -> None:
    root = add_preset("scutoid")
    root.tessera.grid = (3, 3)
    colours = {ob.name: tuple(ob.color) for ob in tiles(root)}
    assert bpy.ops.object.tessera_interlock() == {"FINISHED"}
    state = root.tessera.interlock
    expected = tessera.generate("scutoid", (3, 3)).interlock()
    assert state.analysed and state.interlocked == expected.interlocked is False
    assert state.free_tiles == len(expected.free) and state.fixed_tiles == len(expected.fixed)
    assert state.witness == expected.witness.kind
    by_name = kernel_names(root)
    moving = {name for name, ob in by_name.items() if ob.tessera.moving}
    assert moving == set(expected.moving) and state.moving_tiles == len(moving) > 0
    assert {name for name, ob in by_name.items() if ob.tessera.held} == set(expected.fixed)
    for name, ob in by_name.items():
        if name in moving:
            assert tuple(ob.color) != colours[ob.name]
    assert state.summary == expected.summary()

    # Show Motion moves the marked tiles rigidly along the witness, and only them.
    rest = {ob.name: ob.matrix_basis.copy() for ob in tiles(root)}
    state.motion = 0.5
    t = 0.5 * 0.5 * expected.length_unit
    motions = {m.tile: m for m in expected.witness.moving}
    for name, ob in by_name.items():
        if name in moving:
            want = Matrix(motions[name].matrix(t).tolist()) @ rest[ob.name]
            assert np.allclose(np.array(ob.matrix_basis), np.array(want), atol=1e-5), name
        else:
            assert ob.matrix_basis == rest[ob.name], name
    assert any(ob.matrix_basis != rest[ob.name] for ob in tiles(root))

    # Clear: back to rest, colours and marks restored.
    assert bpy.ops.object.tessera_interlock_clear() == {"FINISHED"}
    assert not state.analysed and state.motion == 0.0
    for ob in tiles(root):
        assert np.allclose(np.array(ob.matrix_basis), np.array(rest[ob.name]), atol=1e-6)
        assert tuple(ob.color) == colours[ob.name]
        assert not ob.tessera.moving and not ob.tessera.held


def test_interlocked_preset_marks_nothing(scene) -> None:
    root = add_preset("hex-quad-hex")
    root.tessera.grid = (3, 3)
    assert bpy.ops.object.tessera_interlock() == {"FINISHED"}
    state = root.tessera.interlock
    expected = tessera.generate("hex-quad-hex", (3, 3)).interlock()
    assert expected.interlocked and state.interlocked and state.analysed
    assert state.moving_tiles == 0 and state.witness == ""
    assert not any(ob.tessera.moving for ob in tiles(root))
    assert sum(ob.tessera.held for ob in tiles(root)) == len(expected.fixed)


def test_boundary_frame(scene) -> None:
    root = add_preset("pent-quad-pent")
    root.tessera.grid = (3, 3)
    root.tessera.interlock.fixed = "BOUNDARY"
    assert bpy.ops.object.tessera_interlock() == {"FINISHED"}
    expected = tessera.generate("pent-quad-pent", (3, 3)).interlock(fixed="boundary")
    state = root.tessera.interlock
    assert state.free_tiles == len(expected.free) and state.interlocked == expected.interlocked


def test_rerun_and_rebuild_restore_the_scene(scene) -> None:
    root = add_preset("scutoid")
    root.tessera.grid = (3, 3)
    before = scene_state(root)
    assert bpy.ops.object.tessera_interlock() == {"FINISHED"}
    root.tessera.interlock.motion = 1.0
    first = scene_state(root)
    # Re-running starts from rest: the same marks and colours as the first run at rest.
    assert bpy.ops.object.tessera_interlock() == {"FINISHED"}
    assert root.tessera.interlock.motion == 0.0
    again = scene_state(root)
    assert [(n, c, m, h) for n, c, _, m, h in again] == [(n, c, m, h) for n, c, _, m, h in first]
    assert [p for _, _, p, _, _ in again] == [p for _, _, p, _, _ in before]
    # A rebuild replaces the tiles: the analysis is forgotten, nothing stays marked.
    root.tessera.interlock.motion = 1.0
    root.tessera.grid = (4, 3)
    assert not root.tessera.interlock.analysed
    assert not any(ob.tessera.moving or ob.tessera.held for ob in tiles(root))


def test_no_free_tile_leaves_the_scene_unchanged(scene) -> None:
    root = add_preset("hex-quad-hex")  # 1 x 1 grid: the ring of cells is every tile
    before = scene_state(root)
    with pytest.raises(RuntimeError):
        bpy.ops.object.tessera_interlock()
    state = root.tessera.interlock
    assert "no free tile" in state.error
    assert not state.analysed
    assert scene_state(root) == before


def test_collection_instances_are_marked_and_moved_too(scene) -> None:
    root = add_preset("scutoid")
    root.tessera.placement = "INSTANCES"
    root.tessera.grid = (3, 3)
    assert all(ob.type == "EMPTY" for ob in tiles(root))
    assert bpy.ops.object.tessera_interlock() == {"FINISHED"}
    expected = tessera.generate("scutoid", (3, 3)).interlock()
    by_name = kernel_names(root)
    assert {n for n, ob in by_name.items() if ob.tessera.moving} == set(expected.moving)
    name = expected.moving[0]
    rest = by_name[name].matrix_basis.copy()
    root.tessera.interlock.motion = 1.0
    assert by_name[name].matrix_basis != rest
    root.tessera.interlock.motion = 0.0
    assert np.allclose(np.array(by_name[name].matrix_basis), np.array(rest), atol=1e-6)


def addon_module(name: str):
    import sys

    import blender_env

    return sys.modules[f"{blender_env.MODULE}.{name}"]


def test_a_background_analysis_gives_the_foreground_verdict(scene) -> None:
    # The panel's path: the job is prepared in the main thread, the kernel runs in a thread,
    # only finish() touches the scene; the verdict is the one execute() gives.
    interlock, background = addon_module("interlock"), addon_module("background")
    root = add_preset("scutoid")
    root.tessera.grid = (3, 3)
    state = root.tessera.interlock
    job = interlock.job(root).start()
    background.jobs[("interlock", root.name)] = job
    assert background.running("interlock", root)
    # While it runs, a second analysis of the same kind is refused; the cancel operator is there.
    assert not bpy.ops.object.tessera_interlock.poll()
    assert bpy.ops.object.tessera_analysis_cancel.poll()
    job.wait()
    del background.jobs[("interlock", root.name)]
    assert not state.analysed, "the thread never touches the scene"
    assert interlock.finish(root, job) is None
    verdict = (state.interlocked, state.free_tiles, state.moving_tiles, state.witness, state.summary)
    marks = scene_state(root)
    assert bpy.ops.object.tessera_interlock_clear() == {"FINISHED"}
    assert bpy.ops.object.tessera_interlock() == {"FINISHED"}
    assert (state.interlocked, state.free_tiles, state.moving_tiles, state.witness, state.summary) == verdict
    assert scene_state(root) == marks
    assert state.moving_tiles > 0 and not state.interlocked


def test_a_cancelled_background_analysis_leaves_the_scene(scene) -> None:
    from scene_checks import snapshot

    interlock = addon_module("interlock")
    root = add_preset("hex-quad-hex")
    root.tessera.grid = (6, 6)
    state = root.tessera.interlock
    before, marks = snapshot(), scene_state(root)
    job = interlock.job(root)
    job.cancel()  # before the kernel's first check: deterministic
    job.start().wait()
    assert isinstance(job.error, tessera.CancelledError)
    assert interlock.finish(root, job) is job.error
    assert "cancelled" in state.error and not state.analysed
    assert snapshot() == before and scene_state(root) == marks


def test_an_analysis_of_tiles_rebuilt_meanwhile_is_discarded(scene) -> None:
    interlock = addon_module("interlock")
    root = add_preset("scutoid")
    root.tessera.grid = (3, 3)
    job = interlock.job(root)
    root.tessera.grid = (2, 2)  # the rebuild the user starts while the analysis runs
    assert len(tiles(root)) == 2 * 2 * len(tessera.generate("scutoid").tiles)
    marks = scene_state(root)
    job.start().wait()
    assert job.error is None
    error = interlock.finish(root, job)
    assert error is not None and "rebuilt while it was analysed" in root.tessera.interlock.error
    assert not root.tessera.interlock.analysed and scene_state(root) == marks


def test_loading_a_file_cancels_and_forgets_running_jobs(scene) -> None:
    # A job left in the table after File > New or Open (its modal operator is gone) would make
    # an object of the new file with the same name look busy for ever.
    interlock, background = addon_module("interlock"), addon_module("background")
    root = add_preset("scutoid")
    job = interlock.job(root)
    background.jobs[("interlock", root.name)] = job
    name = root.name
    bpy.ops.wm.read_homefile(use_empty=True)
    assert background.jobs == {} and job.token.cancelled
    again = add_preset("scutoid")
    assert again.name == name and not background.running("interlock", again)
    assert bpy.ops.object.tessera_interlock.poll()


def test_invoked_without_an_event_loop_it_runs_at_once_and_cancel_finds_any_job(scene) -> None:
    # INVOKE_DEFAULT from a script in the bpy module: Blender in background mode calls
    # execute, so the analysis runs at once and leaves no job in the table. (The operator's
    # own fallback for a context without a window is not reached here.)
    background, equilibrium = addon_module("background"), addon_module("equilibrium")
    root = add_preset("scutoid")
    root.tessera.grid = (3, 3)
    assert bpy.ops.object.tessera_interlock("INVOKE_DEFAULT") == {"FINISHED"}
    assert root.tessera.interlock.analysed and background.jobs == {}
    assert bpy.ops.object.tessera_equilibrium("INVOKE_DEFAULT") == {"FINISHED"}
    assert root.tessera.equilibrium.analysed and background.jobs == {}
    # Cancel from F3 search (kind left at its default) stops whichever analysis runs.
    job = equilibrium.job(root)
    background.jobs[("equilibrium", root.name)] = job
    assert bpy.ops.object.tessera_analysis_cancel() == {"FINISHED"}
    assert job.token.cancelled
    del background.jobs[("equilibrium", root.name)]
    # With nothing running there is nothing to cancel: the operator is not offered.
    assert not bpy.ops.object.tessera_analysis_cancel.poll()
