"""Stress of an assembly in the scene: `tessera.fem` (gmsh meshes, CalculiX solves) on the
tiles the assembly shows, one tile's top face pushed out of plane with the chosen frame held;
the free tiles coloured by von Mises stress (a colour attribute `von_mises` on each, blue
low, red high) with the legend in the panel, the frame grey.

The analysis runs in the background (a thread; gmsh and CalculiX in processes of their own)
while Blender stays responsive: progress in the panel and the status bar, Esc or the panel's
Cancel stops it. Only a finished analysis touches the scene, in the main thread; a failed
or cancelled one leaves it as it was.

Coloured tiles get their own copy of their mesh (tiles of one shape share one); Clear, a
rebuild or a new analysis gives them back the shared mesh.
"""

from __future__ import annotations

import time
from typing import Any

import bpy
import numpy as np

from . import assembly, background, scene

ATTRIBUTE = "von_mises"
#: The colour map: blue, cyan, green, yellow, red (the FEA convention), evenly spaced.
RAMP = np.array(
    [[0.05, 0.15, 0.85], [0.05, 0.75, 0.85], [0.15, 0.75, 0.15], [0.95, 0.85, 0.1], [0.9, 0.1, 0.05]]
)


def colour(t: np.ndarray) -> np.ndarray:
    """RGBA of values `t` in [0, 1] on the ramp (linear between its stops)."""
    t = np.clip(np.asarray(t, dtype=np.float64), 0.0, 1.0) * (len(RAMP) - 1)
    k = np.minimum(t.astype(int), len(RAMP) - 2)
    f = (t - k)[:, None]
    rgb = RAMP[k] * (1.0 - f) + RAMP[k + 1] * f
    return np.hstack([rgb, np.ones((len(rgb), 1))])


def settings(root: bpy.types.Object) -> dict[str, Any]:
    """The analysis settings of the panel, as `tessera.fem.analyse` arguments."""
    state = root.tessera.stress
    material = state.material.lower()
    if material == "custom":
        material = (scene.decimal_value(state.young), scene.decimal_value(state.poisson))
    return {
        "fixed": state.fixed.lower(),
        "friction": 0.0 if state.tied else scene.decimal_value(state.friction),
        "tied": bool(state.tied),
        "material": material,
    }


def loaded_tile(root: bpy.types.Object, kernel: Any) -> str:
    """The selected tile of `root` (the active one first), else "centre"."""
    by_key = {(i.tile, *i.cell): i.name for i in kernel.instances()}
    picked = [ob for ob in scene.tile_objects(root) if ob.select_get()]
    active = bpy.context.view_layer.objects.active
    if active in picked:
        picked.remove(active)
        picked.insert(0, active)
    for ob in picked:
        name = by_key.get((ob.tessera.tile, *ob.tessera.cell))
        if name is not None:
            return name
    return "centre"


class Job(background.Job):
    """Analyse Stress as a background job (`background.Job`: `start()`, `poll()`, `cancel()`,
    `result` or `error`); `stage` holds tessera.fem's last progress message."""

    def __init__(self, root: bpy.types.Object) -> None:
        import tessera
        from tessera import fem

        plan = assembly.current_plan(root)
        if plan.shell is not None:
            raise tessera.InputError(
                "Analyse Stress meshes flat assemblies only: set Shell to Flat (a shell is analysed "
                "from Python: tessera.fem.analyse(shell.blocks(), ...))"
            )
        self.kernel = plan.assembly
        state = root.tessera.stress
        self.tile = loaded_tile(root, self.kernel)
        delta = scene.decimal_value(state.displacement)
        self.load = fem.Load(self.tile, displacement=(0.0, 0.0, delta))
        self.options = settings(root)
        self.size_factor = scene.decimal_value(state.size_factor)
        self.stage = "starting"
        super().__init__("stress", root.name, plan, self._analyse)

    def _analyse(self, cancel: Any, progress: Any) -> Any:
        from tessera import fem

        surfaces = self.kernel.surfaces(fixed=[])
        size = fem.default_size(surfaces) * self.size_factor
        return fem.analyse(self.kernel, load=self.load, size=size, cancel=cancel, progress=progress, **self.options)

    def _progress(self, message: str) -> None:  # type: ignore[override]
        # tessera.fem reports its stages by name.
        self.stage = message


#: The running job per assembly (by object name): one at a time each.
jobs: dict[str, Job] = {}


def run(root: bpy.types.Object) -> BaseException | None:
    """Analyse `root` in this thread and show the result (scripts, background mode); on
    failure the scene stays as it was and the message goes to `stress.error`."""
    job = Job(root)
    job.thread.run()
    return finish(root, job)


def finish(root: bpy.types.Object, job: Job) -> BaseException | None:
    """Put a finished job into the scene (main thread), or its error into the panel."""
    import tessera

    state = root.tessera.stress
    state.running = False
    state.stage = ""
    if job.error is not None:
        if not isinstance(job.error, (tessera.TesseraError, ValueError, OSError)):
            import traceback

            traceback.print_exception(job.error)
        state.error = scene.error_text(job.error)
        return job.error
    apply(root, job.kernel, job.result, time.perf_counter() - job.started)
    return None


def apply(root: bpy.types.Object, kernel: Any, result: Any, seconds: float) -> None:
    """Colour the analysed tiles and fill the panel."""
    clear(root)
    state = root.tessera.stress
    by_name = {i.name: (i.tile, *i.cell) for i in kernel.instances()}
    objects = {(ob.tessera.tile, *ob.tessera.cell): ob for ob in scene.tile_objects(root)}
    free = {t.name for t in result.tiles}
    top = max(result.max_von_mises, 1e-300)
    blocks = {name: result.block_field(name) for name in result.block_names}
    to_kernel = root.matrix_world.inverted()
    for name, key in by_name.items():
        ob = objects.get(key)
        if ob is None or ob.type != "MESH":
            continue
        if name not in free:
            if name in blocks:
                ob.color = scene.FIXED_COLOUR
            continue
        points, values = blocks[name]
        if ob.data.users > 1:
            shared = ob.data
            ob.data = shared.copy()
            ob.data.name = f"{shared.name}.{ATTRIBUTE}"
            ob.tessera.shared_mesh = shared.name
        mesh = ob.data
        local = np.empty(len(mesh.vertices) * 3)
        mesh.vertices.foreach_get("co", local)
        matrix = np.array(to_kernel @ ob.matrix_world)
        world = local.reshape(-1, 3) @ matrix[:3, :3].T + matrix[:3, 3]
        nearest = np.empty(len(world), dtype=np.int64)
        for start in range(0, len(world), 256):
            chunk = world[start : start + 256]
            d = ((chunk[:, None, :] - points[None, :, :]) ** 2).sum(axis=2)
            nearest[start : start + 256] = d.argmin(axis=1)
        vm = values[nearest]
        attribute = mesh.color_attributes.new(ATTRIBUTE, "FLOAT_COLOR", "POINT")
        attribute.data.foreach_set("color", colour(vm / top).ravel())
        mesh.color_attributes.active_color = attribute
        ob.tessera.von_mises = float(vm.max(initial=0.0))
        ob.color = (1.0, 1.0, 1.0, 1.0)
    state.analysed = True
    state.loaded = result.tiles[0].name if len(result.tiles) == 1 else ", ".join(sorted(free))
    state.max_von_mises = float(result.max_von_mises)
    state.reaction = tuple(float(r) for r in result.reaction)
    state.nodes = result.nodes
    state.elements = result.elements
    state.seconds = seconds
    state.error = ""
    for i, c in enumerate(colour(np.linspace(0.0, 1.0, 5))):
        setattr(state, f"legend_{i}", tuple(c))
    _show_attribute_colours()


def _show_attribute_colours() -> None:
    """Switch the 3D views' solid shading to the colour attribute (with a UI only)."""
    wm = scene.window_manager()
    if wm is None:
        return
    for window in wm.windows:
        for area in window.screen.areas:
            if area.type == "VIEW_3D":
                for space in area.spaces:
                    if space.type == "VIEW_3D":
                        space.shading.color_type = "VERTEX"


def forget(root: bpy.types.Object) -> None:
    """After a rebuild (the tiles have their shared meshes again): drop the copies and the
    panel's result."""
    for ob in scene.tile_objects(root):
        ob.tessera.shared_mesh = ""
        ob.tessera.von_mises = 0.0
    for mesh in list(bpy.data.meshes):
        if mesh.name.endswith(f".{ATTRIBUTE}") and mesh.users == 0:
            bpy.data.meshes.remove(mesh)
    root.tessera.stress.analysed = False


def clear(root: bpy.types.Object) -> None:
    """Forget the analysis: the tiles get their shared meshes and colours back."""
    for ob in scene.tile_objects(root):
        tp = ob.tessera
        if tp.shared_mesh:
            own = ob.data
            shared = bpy.data.meshes.get(tp.shared_mesh)
            if shared is not None:
                ob.data = shared
            tp.shared_mesh = ""
            if own is not None and own.users == 0:
                bpy.data.meshes.remove(own)
        elif ob.type == "MESH" and ob.data is not None and ATTRIBUTE in ob.data.color_attributes:
            ob.data.color_attributes.remove(ob.data.color_attributes[ATTRIBUTE])
        tp.von_mises = 0.0
    state = root.tessera.stress
    if state.analysed:
        state.analysed = False
        scene.recolour(root)

