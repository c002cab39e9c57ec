"""Interlocking analysis of an assembly in the scene: the kernel's verdict
(`tessera.Assembly.interlock`) on the tiles the assembly shows, the tiles its witness moves
marked and coloured, and the witness motion shown by a slider.

What the scene keeps (`Object.tessera.interlock` on the assembly, `TesseraObject.moving` and
the twist on each tile): the verdict and counts for the panel; for each moving tile the twist
of the witness (reference point, velocity, angular velocity) and its rest placement, so that
`Show Motion` (`interlock.motion`) can move it rigidly without the kernel: at slider value
`s` the tile is at `exp(s * scale * twist) @ rest`, where `scale` is half the kernel's length
unit (the witness is normalised so that its fastest point moves one length unit per unit
time: at `s = 1` the fastest tile has moved by about half the size of the largest tile).

The analysis runs first, in memory (from the panel in a background thread: Esc or Cancel
stops it, `background`); only a successful one touches the scene. A rebuild of the assembly
clears it (the tiles it was about are gone).
"""

from __future__ import annotations

import time
from typing import Any

import bpy
from mathutils import Euler, Matrix, Vector

from . import assembly, background, scene

#: Slider value 1 follows the witness for this many length units of time.
MOTION_SCALE = 0.5


def _is_tile(ob: bpy.types.Object) -> bool:
    return ob.tessera.role == "TILE"


def _by_instance_name(root: bpy.types.Object, kernel: Any) -> dict[str, bpy.types.Object]:
    """The tile objects of `root` by the kernel's instance name (`Instance.name`)."""
    by_key = {(ob.tessera.tile, *ob.tessera.cell): ob for ob in scene.tile_objects(root)}
    out = {}
    for instance in kernel.instances():
        ob = by_key.get((instance.tile, *instance.cell))
        if ob is not None:
            out[instance.name] = ob
    return out


def _euler_order(ob: bpy.types.Object) -> str:
    """The Euler order of `ob` (tiles are made in XYZ mode; a user may have changed it)."""
    return ob.rotation_mode if len(ob.rotation_mode) == 3 else "XYZ"


def motion_matrix(reference: Vector, velocity: Vector, angular: Vector, t: float) -> Matrix:
    """The rigid motion after following the twist for time `t` (as `tessera.Motion.matrix`):
    rotation by `t * angular` about `reference`, then translation by `t * velocity`."""
    w = Vector(angular) * t
    angle = w.length
    rotation = Matrix.Rotation(angle, 4, w / angle) if angle > 0.0 else Matrix.Identity(4)
    ref = Vector(reference)
    return Matrix.Translation(ref + Vector(velocity) * t) @ rotation @ Matrix.Translation(-ref)


def job(root: bpy.types.Object) -> background.Job:
    """The analysis of the tiles `root` shows with its frame setting, ready to run in a
    background thread (the plan and settings read here, in the main thread)."""
    plan = assembly.current_plan(root)
    fixed = root.tessera.interlock.fixed.lower()
    shown = plan.shown()

    def work(cancel: Any, progress: Any) -> Any:
        return shown.interlock(fixed=fixed, single=True, progress=progress, cancel=cancel)

    return background.Job("interlock", root.name, plan, work)


def analyse(root: bpy.types.Object, progress: scene.ProgressBar | None = None) -> tuple[Any, Any]:
    """The kernel assembly of the tiles `root` shows and its analysis with the assembly's
    frame setting; raises `tessera.TesseraError` without touching the scene."""
    plan = assembly.current_plan(root, progress)
    fixed = root.tessera.interlock.fixed.lower()
    # Tile objects are found by the flat assembly's instances; a shell's tiles keep their names.
    return plan.assembly, plan.shown().interlock(fixed=fixed, single=True, progress=progress)


def finish(root: bpy.types.Object, job: background.Job) -> BaseException | None:
    """Put a finished background job into the scene (main thread), or its error into the
    panel (the scene as it was); the error, or None."""
    return background.finish(
        root, job, root.tessera.interlock, lambda: apply(root, job.plan.assembly, job.result, job.seconds())
    )


def apply(root: bpy.types.Object, kernel: Any, result: Any, seconds: float) -> None:
    """Put a successful analysis into the scene: the verdict for the panel, the moving tiles
    marked and coloured, their twists kept for `Show Motion`."""
    clear(root)
    state = root.tessera.interlock
    objects = _by_instance_name(root, kernel)
    moving = {}
    witness = result.witness
    if witness is not None:
        moving = {m.tile: m for m in witness.moving}
    fixed = set(result.fixed)
    for name, ob in objects.items():
        tp = ob.tessera
        motion = moving.get(name)
        if motion is not None:
            tp.moving = True
            tp.reference = motion.reference
            tp.velocity = motion.velocity
            tp.angular = motion.angular
            tp.rest_location = ob.location
            tp.rest_rotation = ob.rotation_euler
            tp.rest_scale = ob.scale
            ob.color = scene.MOVING_COLOUR
        elif name in fixed:
            tp.held = True
            ob.color = scene.FIXED_COLOUR
    state.analysed = True
    state.interlocked = bool(result.interlocked)
    state.fixed_tiles = len(result.fixed)
    state.free_tiles = len(result.free)
    state.moving_tiles = len(moving)
    state.witness = witness.kind if witness is not None else ""
    state.contacts = int(result.contacts)
    state.sliding_modes = int(result.sliding_modes)
    state.sliding_margin = float(result.sliding_margin)
    state.max_opening = float(result.max_opening)
    state.single_free = sum(1 for t in result.single if t.free)
    state.length_unit = float(result.length_unit)
    state.summary = result.summary()
    state.seconds = seconds
    state.error = ""


def run(root: bpy.types.Object) -> BaseException | None:
    """Analyse `root` and show the result; on failure the scene stays as it was, the message
    goes to `interlock.error` and the error is returned; None on success."""
    import tessera

    start = time.perf_counter()
    try:
        with scene.ProgressBar() as progress:
            kernel, result = analyse(root, progress)
    except tessera.TesseraError as e:
        root.tessera.interlock.error = scene.error_text(e)
        return e
    apply(root, kernel, result, time.perf_counter() - start)
    return None


def clear(root: bpy.types.Object) -> None:
    """Forget the analysis: moving tiles back to rest, colours and marks restored."""
    state = root.tessera.interlock
    if state.motion != 0.0:
        state.motion = 0.0  # its update moves the tiles back to rest
    scene.unmark(root)
    scene.recolour(root)


def show_motion(root: bpy.types.Object) -> None:
    """Move every marked tile to its place at the slider value (update of `motion`)."""
    state = root.tessera.interlock
    t = float(state.motion) * MOTION_SCALE * float(state.length_unit)
    for ob in scene.tile_objects(root):
        tp = ob.tessera
        if not tp.moving:
            continue
        if t == 0.0:
            ob.location = tp.rest_location
            ob.rotation_euler = tp.rest_rotation
            ob.scale = tp.rest_scale
            continue
        rest = Matrix.LocRotScale(
            Vector(tp.rest_location), Euler(tp.rest_rotation, _euler_order(ob)), Vector(tp.rest_scale)
        )
        ob.matrix_basis = motion_matrix(tp.reference, tp.velocity, tp.angular, t) @ rest
