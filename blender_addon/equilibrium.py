"""Equilibrium of an assembly in the scene: the kernel's verdict
(`tessera.Assembly.equilibrium`: rigid blocks, no tension, Coulomb friction) on the tiles the
assembly shows, under their weight and an optional downward load on the selected tiles; the
contact forces drawn as arrows (one mesh object, `<assembly>.forces`, a child of the
assembly) whose thickness follows the force, and the tiles coloured by how much of their
friction they use (green: none, red: about to slide; the held frame grey). Gravity and the
load point down the scene's -z, also when the assembly object is rotated.

What the scene keeps (`Object.tessera.equilibrium` on the assembly): the verdict, the load
factor and counts for the panel. The analysis runs first, in memory (from the panel in a
background thread: Esc or Cancel stops it, `background`); only a successful one touches the
scene. A rebuild of the assembly clears it.
"""

from __future__ import annotations

import math
import time
from typing import Any

import bpy
from mathutils import Vector

from . import assembly, background, scene

#: The longest arrow, in length units of the kernel (its largest tile's diagonal).
ARROW_LENGTH = 0.35
#: The thickest arrow, as a fraction of its length.
ARROW_THICKNESS = 0.12


def utilisation_colour(u: float) -> tuple[float, float, float, float]:
    """Green (0) through yellow (0.5) to red (1 and above)."""
    u = min(max(u, 0.0), 1.0)
    if u < 0.5:
        return (2.0 * u * 0.9 + 0.1, 0.75, 0.15, 1.0)
    return (1.0, 0.75 * (1.0 - 2.0 * (u - 0.5)) + 0.05, 0.1, 1.0)


def _local(root: bpy.types.Object, world: tuple[float, float, float]) -> tuple[float, float, float]:
    """A world direction in the assembly's own frame (the kernel's coordinates): gravity and
    "downward" follow the scene, whatever way the assembly object is turned."""
    rotation = root.matrix_world.to_3x3().normalized()
    return tuple(rotation.inverted() @ Vector(world))


def loads_of(root: bpy.types.Object, kernel: Any) -> list[tuple[str, tuple[float, float, float]]]:
    """A downward (world -z) load of `equilibrium.load` on every selected tile of `root`."""
    value = scene.decimal_value(root.tessera.equilibrium.load)
    if value == 0.0:
        return []
    down = _local(root, (0.0, 0.0, -value))
    by_key = {(i.tile, *i.cell): i.name for i in kernel.instances()}
    out = []
    for ob in scene.tile_objects(root):
        if ob.select_get():
            name = by_key.get((ob.tessera.tile, *ob.tessera.cell))
            if name is not None:
                out.append((name, down))
    return out


def job(root: bpy.types.Object) -> background.Job:
    """The analysis of the tiles `root` shows with the settings of `root.tessera.equilibrium`
    and the load on the selected tiles, ready to run in a background thread (the plan,
    settings and loads read here, in the main thread); `job.loaded` counts the loaded tiles."""
    plan = assembly.current_plan(root)
    state = root.tessera.equilibrium
    loads = loads_of(root, plan.assembly)
    target = plan.shell.blocks() if plan.shell is not None else plan.assembly
    options = {
        "fixed": state.fixed.lower(),
        "friction": scene.decimal_value(state.friction),
        "density": scene.decimal_value(state.density),
        "gravity": _local(root, (0.0, 0.0, -9.81)),
        "loads": loads,
    }

    def work(cancel: Any, progress: Any) -> Any:
        return target.equilibrium(progress=progress, cancel=cancel, **options)

    made = background.Job("equilibrium", root.name, plan, work)
    made.loaded = len(loads)  # type: ignore[attr-defined]
    return made


def finish(root: bpy.types.Object, job: background.Job) -> BaseException | None:
    """Put a finished background job into the scene (main thread), or its error into the
    panel (the scene as it was); the error, or None."""
    loaded = job.loaded  # type: ignore[attr-defined]
    return background.finish(
        root, job, root.tessera.equilibrium, lambda: apply(root, job.plan.assembly, job.result, loaded, job.seconds())
    )


def analyse(root: bpy.types.Object, progress: scene.ProgressBar | None = None) -> tuple[Any, Any, int]:
    """The kernel assembly of the tiles `root` shows, its equilibrium with the settings of
    `root.tessera.equilibrium` and the number of loaded tiles; raises
    `tessera.TesseraError` without touching the scene."""
    plan = assembly.current_plan(root, progress)
    state = root.tessera.equilibrium
    loads = loads_of(root, plan.assembly)
    # A shell's tiles keep the flat assembly's names: loads and frame carry over.
    target = plan.shell.blocks() if plan.shell is not None else plan.assembly
    result = target.equilibrium(
        fixed=state.fixed.lower(),
        friction=scene.decimal_value(state.friction),
        density=scene.decimal_value(state.density),
        gravity=_local(root, (0.0, 0.0, -9.81)),
        loads=loads,
        progress=progress,
    )
    return plan.assembly, result, len(loads)


def arrows_mesh(name: str, result: Any, length_unit: float) -> bpy.types.Mesh:
    """One square prism per loaded contact: from its centre of pressure along the force it
    carries (onto its second tile), length and thickness growing with the force."""
    contacts = [c for c in result.contacts if c["normal_force"] > 0.0]
    largest = max((math.dist(c["force"], (0.0, 0.0, 0.0)) for c in contacts), default=0.0)
    vertices: list[tuple[float, float, float]] = []
    faces: list[tuple[int, int, int, int]] = []
    for c in contacts:
        f = c["force"]
        size = math.dist(f, (0.0, 0.0, 0.0))
        if largest <= 0.0 or size <= 0.0:
            continue
        d = tuple(x / size for x in f)
        length = ARROW_LENGTH * length_unit * size / largest
        half = 0.5 * ARROW_THICKNESS * ARROW_LENGTH * length_unit * math.sqrt(size / largest)
        # Two unit vectors across the arrow.
        helper = (1.0, 0.0, 0.0) if abs(d[0]) < 0.9 else (0.0, 1.0, 0.0)
        u = _normalised(_cross(d, helper))
        v = _cross(d, u)
        start = c["pressure_centre"]
        base = len(vertices)
        for along in (0.0, length):
            for su, sv in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
                vertices.append(
                    tuple(start[k] + along * d[k] + half * (su * u[k] + sv * v[k]) for k in range(3))
                )
        b = base
        faces += [
            (b + 0, b + 3, b + 2, b + 1),
            (b + 4, b + 5, b + 6, b + 7),
            (b + 0, b + 1, b + 5, b + 4),
            (b + 1, b + 2, b + 6, b + 5),
            (b + 2, b + 3, b + 7, b + 6),
            (b + 3, b + 0, b + 4, b + 7),
        ]
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata(vertices, [], faces)
    mesh.update()
    return mesh


def _cross(a: tuple[float, ...], b: tuple[float, ...]) -> tuple[float, float, float]:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _normalised(a: tuple[float, float, float]) -> tuple[float, float, float]:
    n = math.sqrt(sum(x * x for x in a))
    return (a[0] / n, a[1] / n, a[2] / n)


def forces_object(root: bpy.types.Object) -> bpy.types.Object | None:
    """The arrows object of `root`, if shown."""
    for child in root.children:
        if child.tessera.role == "FORCES":
            return child
    return None


def apply(root: bpy.types.Object, kernel: Any, result: Any, loaded: int, seconds: float) -> None:
    """Put a successful analysis into the scene: the panel's state, the arrows, the colours."""
    clear(root)
    state = root.tessera.equilibrium
    mesh = arrows_mesh(f"{root.name}.forces", result, result.length_unit)
    ob = bpy.data.objects.new(f"{root.name}.forces", mesh)
    collection = root.users_collection[0] if root.users_collection else bpy.context.scene.collection
    collection.objects.link(ob)
    ob.parent = root
    ob.tessera.role = "FORCES"
    ob.color = (0.1, 0.3, 1.0, 1.0)
    ob.hide_select = True
    use = dict(zip(result.free, result.utilisation))
    fixed = set(result.fixed)
    by_key = {(i.tile, *i.cell): i.name for i in kernel.instances()}
    for tile in scene.tile_objects(root):
        name = by_key.get((tile.tessera.tile, *tile.tessera.cell))
        if name in use:
            tile.color = utilisation_colour(use[name])
        elif name in fixed:
            tile.color = scene.FIXED_COLOUR
    state.analysed = True
    state.stands = bool(result.stands)
    state.load_factor_kind = result.load_factor_kind
    state.load_factor = float(result.load_factor) if result.load_factor is not None else 0.0
    state.fixed_tiles = len(result.fixed)
    state.free_tiles = len(result.free)
    state.loaded_tiles = loaded
    state.contacts = len(result.contacts)
    state.max_friction_use = max(use.values(), default=0.0)
    state.mechanism_tiles = len(result.mechanism)
    state.summary = result.summary()
    state.seconds = seconds
    state.error = ""


def run(root: bpy.types.Object) -> BaseException | None:
    """Analyse `root` and show the result; on failure the scene stays as it was, the message
    goes to `equilibrium.error` and the error is returned; None on success."""
    import tessera

    start = time.perf_counter()
    try:
        with scene.ProgressBar() as progress:
            kernel, result, loaded = analyse(root, progress)
    except tessera.TesseraError as e:
        root.tessera.equilibrium.error = scene.error_text(e)
        return e
    apply(root, kernel, result, loaded, time.perf_counter() - start)
    return None


def clear(root: bpy.types.Object) -> None:
    """Forget the analysis: arrows removed, colours restored."""
    ob = forces_object(root)
    if ob is not None:
        mesh = ob.data
        bpy.data.objects.remove(ob)
        if mesh is not None and mesh.users == 0:
            bpy.data.meshes.remove(mesh)
    state = root.tessera.equilibrium
    if state.analysed:
        state.analysed = False
        state.summary = ""
        scene.recolour(root)
