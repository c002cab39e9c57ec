"""Tessera for Blender: space-filling, topologically interlocking tiles as parametric objects.

Add > Mesh > Tessera adds an assembly built by one of the kernel's presets (or from selected
curve objects as control curves); its recipe lives on the assembly object and is edited in
View3D > Sidebar > Tessera, where the kernel's validation report and any error show. Every
geometric decision is the kernel's (`tessera`, the bundled wheel); this add-on maps Blender
properties to one kernel call and the result to linked-duplicate objects.

Modules: `properties` (what is stored on objects), `assembly` (build in memory, then into
the scene), `transfer` (numpy arrays into meshes), `curves` (curve objects as control
curves), `interlock`, `equilibrium`, `stress` and `explore` (the analyses and studies; `background`
runs them in a thread),
`surface` (a mesh as a shell's base surface, regenerated when it changes), `operators`, `ui`
(menus and panels).
"""

from __future__ import annotations

from . import background, operators, properties, surface, ui


def register() -> None:
    import bpy

    properties.register()
    for cls in operators.classes:
        bpy.utils.register_class(cls)
    ui.register()
    surface.register()
    background.register()


def unregister() -> None:
    import bpy

    background.unregister()
    surface.unregister()
    ui.unregister()
    for cls in reversed(operators.classes):
        bpy.utils.unregister_class(cls)
    properties.unregister()
