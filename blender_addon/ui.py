"""Menus (Add > Mesh > Tessera) and the sidebar panel (View3D > Sidebar > Tessera)."""

from __future__ import annotations

import textwrap
from typing import Any

import bpy
from bpy.types import Menu, Panel, UILayout, UIList

from . import background, explore, properties, scene, stress
from .operators import EXPORT_FORMATS, _load_factor_text


def _wrapped(layout: UILayout, context: bpy.types.Context, text: str, icon: str = "NONE") -> None:
    """`text` as labels wrapped to the region's width."""
    width = max(20, int((context.region.width if context.region else 300) / 7))
    for i, line in enumerate(textwrap.wrap(text, width) or [""]):
        layout.label(text=line, icon=icon if i == 0 else "BLANK1")


class TESSERA_MT_add(Menu):
    """Tessera presets and curve lofts"""

    bl_idname = "TESSERA_MT_add"
    bl_label = "Tessera"

    def draw(self, context: bpy.types.Context) -> None:
        import tessera

        layout = self.layout
        layout.operator_context = "EXEC_REGION_WIN"
        for spec in tessera.presets():
            label = spec.name.replace("-", " ").title()
            op = layout.operator("object.tessera_add_preset", text=label, icon="MESH_ICOSPHERE")
            op.preset = spec.name
        layout.separator()
        layout.operator("object.tessera_add_from_curves", text="From Selected Curves", icon="CURVE_BEZCURVE")
        layout.operator("object.tessera_tile_surface", text="Tile Active Surface", icon="SURFACE_NSURFACE")


def draw_add_menu(self: Menu, context: bpy.types.Context) -> None:
    self.layout.menu(TESSERA_MT_add.bl_idname, icon="MOD_REMESH")


def draw_export_menu(self: Menu, context: bpy.types.Context) -> None:
    self.layout.operator("export_mesh.tessera", text="Tessera Tiles (.3mf/.stl/.obj/.ply/.usd)")


class _SidebarPanel:
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Tessera"


def _draw_shell(layout: bpy.types.UILayout, props: Any) -> None:
    """The shell the flat assembly is mapped onto, with the keys of its kind."""
    col = layout.column(align=True)
    col.prop(props, "shell_kind")
    kind = props.shell_kind
    if kind == "CYLINDER":
        col.prop(props, "shell_radius")
        col.prop(props, "shell_full")
        if not props.shell_full:
            col.prop(props, "shell_angle")
        col.prop(props, "shell_length")
    elif kind == "SPHERE":
        col.prop(props, "shell_radius")
        col.prop(props, "shell_rim")
        col.prop(props, "shell_top")
    elif kind == "SADDLE":
        col.prop(props, "shell_a")
        col.prop(props, "shell_b")
    elif kind == "TORUS":
        col.prop(props, "shell_major")
        col.prop(props, "shell_minor")
    elif kind == "SURFACE":
        col.prop(props, "shell_surface")
        col.prop(props, "shell_thickness")
        col.prop(props, "shell_closed")
    if kind != "NONE":
        col.prop(props, "shell_tolerance")


class VIEW3D_PT_tessera(_SidebarPanel, Panel):
    """The recipe of the active assembly: source, preset parameters, grid, clearance"""

    bl_label = "Tessera"

    def draw(self, context: bpy.types.Context) -> None:
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        root = scene.assembly_of(context.active_object)
        if root is None:
            col = layout.column()
            col.label(text="No Tessera assembly is active.")
            col.menu(TESSERA_MT_add.bl_idname, text="Add Assembly", icon="ADD")
            col.operator("object.tessera_add_from_curves", icon="CURVE_BEZCURVE")
            col.operator("object.tessera_tile_surface", icon="SURFACE_NSURFACE")
            message = context.window_manager.tessera_error
            if message:
                box = layout.box()
                box.alert = True
                _wrapped(box, context, message, icon="ERROR")
            return

        props = root.tessera
        layout.label(text=root.name, icon="OUTLINER_COLLECTION")
        layout.prop(props, "source")
        if props.source == "PRESET":
            layout.prop(props, "preset_enum")
            group = props.preset_params()
            if group is None:
                layout.label(text=f"preset '{props.preset}' is not in this kernel", icon="ERROR")
            else:
                col = layout.column(align=True)
                for key in properties.param_keys(props.preset):
                    col.prop(group, key)
        else:
            col = layout.column(align=True)
            col.label(text=f"{len(props.curve_objects)} control curves", icon="CURVE_BEZCURVE")
            col.prop(props, "domain_object")
            col.prop(props, "tolerance")
            col.prop(props, "layers")
            col.prop(props, "hermite")
            layout.operator("object.tessera_update_from_curves", icon="FILE_REFRESH")
        col = layout.column(align=True)
        col.prop(props, "grid")
        col.prop(props, "clearance")
        _draw_shell(layout, props)
        layout.prop(props, "placement")
        layout.prop(props, "colour_by")
        if props.error:
            box = layout.box()
            box.alert = True
            _wrapped(box, context, props.error, icon="ERROR")
            box.label(text="The tiles shown are from the last valid build.", icon="INFO")
        layout.operator("object.tessera_rebuild", icon="FILE_REFRESH")


class VIEW3D_PT_tessera_report(_SidebarPanel, Panel):
    """The kernel's validation report of the last build"""

    bl_label = "Report"
    bl_parent_id = "VIEW3D_PT_tessera"

    @classmethod
    def poll(cls, context: bpy.types.Context) -> bool:
        return scene.assembly_of(context.active_object) is not None

    def draw(self, context: bpy.types.Context) -> None:
        root = scene.assembly_of(context.active_object)
        assert root is not None
        report = root.tessera.report
        layout = self.layout
        if report.tile_count == 0:
            layout.label(text="Not built yet.")
            return
        if report.valid:
            text = "Valid: closed, manifold, outward" + (", space filling" if report.tiling else "")
            layout.label(text=text, icon="CHECKMARK")
        else:
            layout.label(text="Invalid tiles: see the per-tile checks (Copy Report)", icon="ERROR")
        grid = layout.grid_flow(columns=2, even_columns=True)
        rows = [
            ("Tiles per domain", f"{report.tile_count}"),
            ("Placed tiles", f"{report.instances}"),
            ("Unique shapes", f"{report.unique_shapes}"),
            ("Triangles / domain", f"{report.triangles}"),
            ("Layers", f"{report.layers}"),
            ("Build time", f"{report.seconds * 1000:.0f} ms"),
        ]
        for label, value in rows:
            grid.label(text=label)
            grid.label(text=value)
        box = layout.box()
        volume_ok = report.volume_error <= 1e-9 or not report.tiling
        box.label(text="Volume check", icon="CHECKMARK" if volume_ok else "ERROR")
        w, h, t = report.domain
        col = box.column(align=True)
        col.label(text=f"Sum of tiles  {report.volume_sum:.9g}")
        col.label(text=f"W x H x T  {w:.4g} x {h:.4g} x {t:.4g} = {report.domain_volume:.9g}")
        col.label(text=f"Relative error  {report.volume_error:.2e}")
        box = layout.box()
        box.label(text=f"Topology events ({len(report.events)})", icon="MOD_TRIANGULATE")
        col = box.column(align=True)
        for event in report.events[:24]:
            col.label(text=f"z = {event.z:.4f}   valence {event.valence}   sites {event.sites}")
        if len(report.events) > 24:
            col.label(text=f"... {len(report.events) - 24} more (Copy Report)")
        layout.operator("object.tessera_copy_report", icon="COPYDOWN")


def _analysis_row(layout: UILayout, root: bpy.types.Object, kind: str, icon: str) -> None:
    """The Analyse and Clear buttons of a background analysis, or its Cancel while it runs."""
    row = layout.row(align=True)
    if background.running(kind, root):
        row.label(text="Analysing...", icon="SORTTIME")
        row.operator("object.tessera_analysis_cancel", text="Cancel", icon="CANCEL").kind = kind
    else:
        row.operator(f"object.tessera_{kind}", icon=icon)
        row.operator(f"object.tessera_{kind}_clear", text="", icon="X")


class VIEW3D_PT_tessera_interlock(_SidebarPanel, Panel):
    """The kernel's interlocking analysis of the active assembly"""

    bl_label = "Interlocking"
    bl_parent_id = "VIEW3D_PT_tessera"

    @classmethod
    def poll(cls, context: bpy.types.Context) -> bool:
        return scene.assembly_of(context.active_object) is not None

    def draw(self, context: bpy.types.Context) -> None:
        root = scene.assembly_of(context.active_object)
        assert root is not None
        state = root.tessera.interlock
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        layout.prop(state, "fixed")
        _analysis_row(layout, root, "interlock", "LOCKED")
        if state.error:
            box = layout.box()
            box.alert = True
            _wrapped(box, context, state.error, icon="ERROR")
        if not state.analysed:
            return
        box = layout.box()
        if state.interlocked:
            box.label(text="Interlocked", icon="LOCKED")
        else:
            box.label(text=f"Not interlocked: {state.witness} motion", icon="UNLOCKED")
        grid = box.grid_flow(columns=2, even_columns=True)
        rows = [
            ("Fixed tiles", f"{state.fixed_tiles}"),
            ("Free tiles", f"{state.free_tiles}"),
            ("Moving tiles", f"{state.moving_tiles}"),
            ("Free alone", f"{state.single_free}"),
            ("Contacts", f"{state.contacts}"),
            ("Sliding modes", f"{state.sliding_modes}"),
            ("Sliding margin", f"{state.sliding_margin:.2e}"),
            ("Largest opening", f"{state.max_opening:.2e}"),
            ("Analysis time", f"{state.seconds * 1000:.0f} ms"),
        ]
        for label, value in rows:
            grid.label(text=label)
            grid.label(text=value)
        if state.moving_tiles:
            layout.prop(state, "motion", slider=True)


class VIEW3D_PT_tessera_equilibrium(_SidebarPanel, Panel):
    """The kernel's equilibrium analysis of the active assembly"""

    bl_label = "Equilibrium"
    bl_parent_id = "VIEW3D_PT_tessera"
    bl_options = {"DEFAULT_CLOSED"}

    @classmethod
    def poll(cls, context: bpy.types.Context) -> bool:
        return scene.assembly_of(context.active_object) is not None

    def draw(self, context: bpy.types.Context) -> None:
        root = scene.assembly_of(context.active_object)
        assert root is not None
        state = root.tessera.equilibrium
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        for name in ("fixed", "friction", "density", "load"):
            layout.prop(state, name)
        _analysis_row(layout, root, "equilibrium", "FORCE_FORCE")
        if state.error:
            box = layout.box()
            box.alert = True
            _wrapped(box, context, state.error, icon="ERROR")
        if not state.analysed:
            return
        box = layout.box()
        if state.stands:
            box.label(text="Stands", icon="CHECKMARK")
        else:
            box.label(text="Does not stand", icon="ERROR")
        grid = box.grid_flow(columns=2, even_columns=True)
        rows = [
            ("Load factor", _load_factor_text(state)),
            ("Loaded tiles", f"{state.loaded_tiles}"),
            ("Fixed tiles", f"{state.fixed_tiles}"),
            ("Free tiles", f"{state.free_tiles}"),
            ("Contacts", f"{state.contacts}"),
            ("Largest friction use", f"{state.max_friction_use:.2f}"),
            ("Mechanism tiles", f"{state.mechanism_tiles}"),
            ("Analysis time", f"{state.seconds * 1000:.0f} ms"),
        ]
        for label, value in rows:
            grid.label(text=label)
            grid.label(text=value)


class VIEW3D_PT_tessera_stress(_SidebarPanel, Panel):
    """Elastic stresses of the active assembly (tessera.fem: gmsh and CalculiX)"""

    bl_label = "Stress"
    bl_parent_id = "VIEW3D_PT_tessera"
    bl_options = {"DEFAULT_CLOSED"}

    @classmethod
    def poll(cls, context: bpy.types.Context) -> bool:
        return scene.assembly_of(context.active_object) is not None

    def draw(self, context: bpy.types.Context) -> None:
        root = scene.assembly_of(context.active_object)
        assert root is not None
        state = root.tessera.stress
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        for name in ("fixed", "displacement", "tied", "friction", "material"):
            if name == "friction" and state.tied:
                continue
            layout.prop(state, name)
        if state.material == "CUSTOM":
            layout.prop(state, "young")
            layout.prop(state, "poisson")
        layout.prop(state, "size_factor")
        row = layout.row(align=True)
        if root.name in stress.jobs:
            row.label(text=state.stage or "running", icon="SORTTIME")
            row.operator("object.tessera_stress_cancel", text="Cancel", icon="CANCEL")
        else:
            row.operator("object.tessera_stress", icon="MOD_PHYSICS")
            row.operator("object.tessera_stress_clear", text="", icon="X")
        if state.error:
            box = layout.box()
            box.alert = True
            _wrapped(box, context, state.error, icon="ERROR")
        if not state.analysed:
            return
        box = layout.box()
        grid = box.grid_flow(columns=2, even_columns=True)
        rx, ry, rz = state.reaction
        rows = [
            ("Loaded tile", state.loaded),
            ("Largest von Mises", f"{state.max_von_mises:.4g}"),
            ("Reaction", f"{rx:.3g}, {ry:.3g}, {rz:.3g}"),
            ("Elements", f"{state.elements}"),
            ("Analysis time", f"{state.seconds:.1f} s"),
        ]
        for label, value in rows:
            grid.label(text=label)
            grid.label(text=value)
        legend = box.column(align=True)
        legend.label(text="von Mises (colour attribute von_mises)")
        for i in range(5):
            row = legend.row(align=True)
            row.prop(state, f"legend_{i}", text="")
            row.label(text=f"{state.max_von_mises * i / 4:.4g}")

class TESSERA_UL_explore(UIList):
    """The trials of a study, best first by its first objective."""

    bl_idname = "TESSERA_UL_explore"

    def draw_item(self, context, layout, data, item, icon, active_data, active_property, index=0, flt_flag=0):
        row = layout.row(align=True)
        if item.status != "complete":
            row.label(text=f"#{item.trial} failed: {item.error}", icon="ERROR")
            return
        row.label(text=f"#{item.trial}", icon="CHECKMARK" if item.feasible else "CANCEL")
        row.label(text=item.values)
        row.label(text=item.params)


class VIEW3D_PT_tessera_explore(_SidebarPanel, Panel):
    """Search a tile family for a study's goals (tessera.explore) and apply a found design"""

    bl_label = "Explore"
    bl_parent_id = "VIEW3D_PT_tessera"
    bl_options = {"DEFAULT_CLOSED"}

    @classmethod
    def poll(cls, context: bpy.types.Context) -> bool:
        return scene.assembly_of(context.active_object) is not None

    def draw(self, context: bpy.types.Context) -> None:
        root = scene.assembly_of(context.active_object)
        assert root is not None
        state = root.tessera.explore
        layout = self.layout
        col = layout.column()
        col.use_property_split = True
        col.use_property_decorate = False
        for name in ("study", "output", "trials", "workers", "resume"):
            col.prop(state, name)
        row = layout.row(align=True)
        if root.name in explore.jobs:
            row.label(text=f"{state.finished} / {state.total} trials", icon="SORTTIME")
            row.operator("object.tessera_explore_cancel", text="Stop", icon="CANCEL")
        else:
            row.operator("object.tessera_explore", icon="VIEWZOOM")
        if state.error:
            box = layout.box()
            box.alert = True
            _wrapped(box, context, state.error, icon="ERROR")
        if not state.rows:
            return
        layout.label(text=state.summary)
        layout.label(text=f"By {state.objectives}")
        layout.template_list("TESSERA_UL_explore", "", state, "rows", state, "index", rows=6)
        layout.operator("object.tessera_explore_apply", icon="CHECKMARK")


class VIEW3D_PT_tessera_export(_SidebarPanel, Panel):
    """Export the placed tiles with the kernel's exporters"""

    bl_label = "Export"
    bl_parent_id = "VIEW3D_PT_tessera"
    bl_options = {"DEFAULT_CLOSED"}

    @classmethod
    def poll(cls, context: bpy.types.Context) -> bool:
        return scene.assembly_of(context.active_object) is not None

    def draw(self, context: bpy.types.Context) -> None:
        row = self.layout.row(align=True)
        for ident, label, _doc, _ext in EXPORT_FORMATS:
            op = row.operator("export_mesh.tessera", text=label.split(" ")[0])
            op.file_format = ident


class OBJECT_PT_tessera_tile(Panel):
    """Which tile of which assembly the active object is (Object properties)"""

    bl_label = "Tessera Tile"
    bl_space_type = "PROPERTIES"
    bl_region_type = "WINDOW"
    bl_context = "object"
    bl_options = {"DEFAULT_CLOSED"}

    @classmethod
    def poll(cls, context: bpy.types.Context) -> bool:
        ob = context.active_object
        return ob is not None and ob.tessera.role == "TILE"

    def draw(self, context: bpy.types.Context) -> None:
        tp = context.active_object.tessera
        col = self.layout.column()
        col.label(text=f"Tile {tp.tile} in cell ({tp.cell[0]}, {tp.cell[1]})")
        col.label(text=f"Shape class {tp.shape}" + (" (mirror image)" if tp.mirrored else ""))
        if tp.moving:
            v = tp.velocity
            col.label(text=f"Moved by the witness: v = ({v[0]:.3f}, {v[1]:.3f}, {v[2]:.3f})", icon="UNLOCKED")
        elif tp.held:
            col.label(text="Held by the interlocking frame", icon="LOCKED")
        col.label(text="Edit the recipe on the assembly (Sidebar > Tessera).", icon="INFO")


classes = (
    TESSERA_MT_add,
    VIEW3D_PT_tessera,
    VIEW3D_PT_tessera_report,
    VIEW3D_PT_tessera_interlock,
    VIEW3D_PT_tessera_equilibrium,
    VIEW3D_PT_tessera_stress,
    TESSERA_UL_explore,
    VIEW3D_PT_tessera_explore,
    VIEW3D_PT_tessera_export,
    OBJECT_PT_tessera_tile,
)


def register() -> None:
    for cls in classes:
        bpy.utils.register_class(cls)
    bpy.types.VIEW3D_MT_mesh_add.append(draw_add_menu)
    bpy.types.TOPBAR_MT_file_export.append(draw_export_menu)


def unregister() -> None:
    bpy.types.TOPBAR_MT_file_export.remove(draw_export_menu)
    bpy.types.VIEW3D_MT_mesh_add.remove(draw_add_menu)
    for cls in reversed(classes):
        bpy.utils.unregister_class(cls)


__all__ = ["properties", "register", "unregister"]
