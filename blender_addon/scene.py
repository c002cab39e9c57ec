"""Shared helpers of the add-on that touch no other add-on module (a leaf of the import
graph: `assembly`, `interlock`, `properties`, `operators`, `curves` and `ui` import it, it
imports none of them).

- tile objects of an assembly, and the assembly of a tile;
- the tiles' object colours: the kernel's one palette (`tessera.palette`, the colours of the
  FreeCAD workbench and of the USD exporter too), indexed by tile, unique shape or placed
  tile, with the interlocking marks (moving tiles red, the held frame grey) on top;
- the interlocking marks themselves, dropped when the tiles are rebuilt;
- the window manager's progress bar for kernel jobs, error texts, and float properties as
  the decimal the user sees.
"""

from __future__ import annotations

import functools
import math

import bpy
import numpy as np

#: Object colour of the tiles a witness moves (the Tessera material shows object colours).
MOVING_COLOUR = (1.0, 0.08, 0.02, 1.0)
#: Object colour of the frame of fixed tiles while an analysis is shown.
FIXED_COLOUR = (0.35, 0.35, 0.38, 1.0)


def decimal_value(value: float) -> float:
    """A float property's value as the decimal the user typed and sees: Blender stores
    float properties in 32 bits, so 0.05 reads back as 0.05000000074505806; the shortest
    decimal that rounds to the same 32-bit float gives the kernel 0.05, the value the CLI and
    the Python module get for the same input (symmetric weaves are exactly symmetric again)."""
    if isinstance(value, int) or not math.isfinite(value):
        return float(value)
    return float(np.format_float_positional(np.float32(value), unique=True, trim="-"))


def tile_objects(root: bpy.types.Object) -> list[bpy.types.Object]:
    """The tile objects of an assembly."""
    return [c for c in root.children if c.tessera.role == "TILE"]


def assembly_of(ob: bpy.types.Object | None) -> bpy.types.Object | None:
    """The assembly object of `ob` (itself, or the parent of a tile), or None."""
    if ob is None:
        return None
    if ob.tessera.role == "ASSEMBLY":
        return ob
    if ob.tessera.role == "TILE" and ob.parent is not None and ob.parent.tessera.role == "ASSEMBLY":
        return ob.parent
    return None


@functools.lru_cache(maxsize=4096)
def tile_colour(index: int) -> tuple[float, float, float, float]:
    """The kernel's colour `index` (`tessera.palette`) as an RGBA object colour, in float32
    values as Blender stores them, so a colour read back compares equal."""
    import tessera

    r, g, b = (float(np.float32(c)) for c in tessera.palette(index))
    return (r, g, b, 1.0)


def colour_index(colour_by: str, tile: int, shape: int, placed: int) -> int:
    """The palette index of a tile for the colouring `colour_by` (TILE, SHAPE, PLACED)."""
    return {"SHAPE": shape, "PLACED": placed}.get(colour_by, tile)


def recolour(root: bpy.types.Object) -> None:
    """Object colours of the tiles by tile index, shape class or placed tile, and the marks
    of a shown interlocking analysis on top."""
    colour_by = root.tessera.colour_by
    objects = tile_objects(root)
    # Placed tiles are numbered in the kernel's instance order: cell by cell, x fastest.
    objects.sort(key=lambda o: (o.tessera.cell[1], o.tessera.cell[0], o.tessera.tile))
    for number, ob in enumerate(objects):
        tp = ob.tessera
        ob.color = tile_colour(colour_index(colour_by, tp.tile, tp.shape, number))
    mark_colours(root)


def mark_colours(root: bpy.types.Object) -> None:
    """The analysis colours (moving red, held grey), if an analysis is shown."""
    if not root.tessera.interlock.analysed:
        return
    for ob in tile_objects(root):
        tp = ob.tessera
        if tp.moving or tp.held:
            ob.color = MOVING_COLOUR if tp.moving else FIXED_COLOUR


def unmark(root: bpy.types.Object) -> None:
    """Drop the marks and the verdict of a shown interlocking analysis (not the colours)."""
    for ob in tile_objects(root):
        tp = ob.tessera
        if tp.moving:
            tp.moving = False
        if tp.held:
            tp.held = False
    state = root.tessera.interlock
    state.analysed = False
    state.moving_tiles = 0
    state.summary = ""
    state.witness = ""


def forget_analysis(root: bpy.types.Object) -> None:
    """After a rebuild (the tiles were replaced, moved back and recoloured): drop the state
    of a shown interlocking or equilibrium analysis, which was about the old tiles (the
    equilibrium's force arrows go too)."""
    for child in list(root.children):
        if child.tessera.role == "FORCES":
            mesh = child.data
            bpy.data.objects.remove(child)
            if mesh is not None and mesh.users == 0:
                bpy.data.meshes.remove(mesh)
    if root.tessera.equilibrium.analysed:
        root.tessera.equilibrium.analysed = False
        root.tessera.equilibrium.summary = ""
    if root.tessera.stress.analysed:
        from . import stress

        stress.forget(root)
    state = root.tessera.interlock
    if not state.analysed:
        return
    unmark(root)
    if state.motion != 0.0:
        state["motion"] = 0.0  # no update: the tiles are at rest already


class ProgressBar:
    """The window manager's progress indicator, driven by the kernel's progress callback."""

    def __init__(self, wm: bpy.types.WindowManager | None = None) -> None:
        self.wm = wm if wm is not None else window_manager()

    def __enter__(self) -> ProgressBar:
        if self.wm is not None:
            self.wm.progress_begin(0, 1000)
        return self

    def __call__(self, fraction: float) -> None:
        if self.wm is not None:
            self.wm.progress_update(int(1000 * min(max(fraction, 0.0), 1.0)))

    def __exit__(self, *exc: object) -> None:
        if self.wm is not None:
            self.wm.progress_end()


def window_manager() -> bpy.types.WindowManager | None:
    """The window manager, if there is one."""
    wms = bpy.data.window_managers
    return wms[0] if len(wms) else None


def error_text(error: BaseException) -> str:
    """What the panel shows for a failed build."""
    import tessera

    if isinstance(error, tessera.TesseraError) or getattr(error, "plain", False):
        return str(error)
    return f"{type(error).__name__}: {error}"
