"""Operators: add a preset, curve or surface assembly, update from curves, rebuild, export."""

from __future__ import annotations

import json
import os
from typing import Any

import bpy
from bpy.props import EnumProperty, FloatProperty, IntVectorProperty, StringProperty
from bpy.types import Operator
from bpy_extras.io_utils import ExportHelper

from . import assembly, background, curves, equilibrium, explore, interlock, scene, stress

# The kernel's export formats (`tessera.Assembly.export` picks the format by extension).
EXPORT_FORMATS = [
    ("3MF", "3MF (.3mf)", "3D Manufacturing Format: one object per placed tile, for printing", ".3mf"),
    ("STL", "STL (.stl)", "Binary STL of every placed tile", ".stl"),
    ("OBJ", "OBJ (.obj)", "Wavefront OBJ, one object per placed tile", ".obj"),
    ("PLY", "PLY (.ply)", "Binary PLY of every placed tile", ".ply"),
    ("USDA", "USDA (.usda)", "USD text layer: one prototype per unique shape, instanced", ".usda"),
    ("USDC", "USDC (.usdc)", "USD binary (crate) layer: one prototype per unique shape, instanced", ".usdc"),
]
_USD = {"USDA", "USDC"}
# `tessera.Assembly.export(usd_layout=)`.
USD_LAYOUTS = [
    ("instancer", "Point Instancer", "One UsdGeom.PointInstancer over the prototypes (smallest file)"),
    ("instanceable", "Instanceable References", "One instanceable Xform per tile referencing its prototype "
     "(exact placement in every reader)"),
    ("flat", "Flat", "Every tile its own Mesh, no instancing"),
]
# `tessera.Assembly.export(units=)`: the length one Blender unit stands for (USD's metersPerUnit,
# 3MF's unit; STL, OBJ and PLY are written in millimetres). "AUTO" is what Blender's own
# exporters do: USD in metres, the mesh formats one unit as one millimetre.
EXPORT_UNITS = [
    ("AUTO", "Automatic", "USD: 1 unit = 1 m (Blender's unit, re-imports at the same size); "
     "3MF, STL, OBJ, PLY: 1 unit = 1 mm, as Blender's STL and OBJ exporters write it"),
    ("m", "Metres", "1 unit = 1 m (Blender's default; USD re-imports at the same size, STL/OBJ/PLY "
     "are written x1000 in millimetres)"),
    ("cm", "Centimetres", "1 unit = 1 cm"),
    ("mm", "Millimetres", "1 unit = 1 mm (3D printing, CAD)"),
    ("in", "Inches", "1 unit = 1 in"),
    ("ft", "Feet", "1 unit = 1 ft"),
]
_EXTENSION = {ident: ext for ident, _, _, ext in EXPORT_FORMATS}


def _fail(op: Operator, context: bpy.types.Context, message: str) -> set[str]:
    """Report `message` as an error of `op`, keep it for the panel, create nothing."""
    context.window_manager.tessera_error = message
    op.report({"ERROR"}, message)
    return {"CANCELLED"}


def _curve_error_text(error: BaseException, names: list[str]) -> str:
    """The kernel's message with curve indices translated to the user's object names."""
    import tessera

    text = scene.error_text(error)
    if isinstance(error, tessera.CoincidentSitesError) and max(error.a, error.b) < len(names):
        text += f" (objects '{names[error.a]}' and '{names[error.b]}')"
    elif isinstance(error, tessera.CurveError) and error.index < len(names):
        text += f" (object '{names[error.index]}')"
    return text


class TESSERA_OT_add_preset(Operator):
    """Add a parametric Tessera assembly built by a preset of the kernel"""

    bl_idname = "object.tessera_add_preset"
    bl_label = "Add Tessera Preset"
    bl_options = {"REGISTER", "UNDO"}

    preset: StringProperty(  # type: ignore[valid-type]
        name="Preset", description="Name of the kernel's preset", options={"HIDDEN", "SKIP_SAVE"}
    )

    @classmethod
    def description(cls, context: bpy.types.Context, properties: Any) -> str:
        import tessera

        try:
            return tessera.preset(properties.preset).description
        except tessera.TesseraError:
            return cls.__doc__ or ""

    def execute(self, context: bpy.types.Context) -> set[str]:
        import tessera

        try:
            spec = tessera.preset(self.preset)
        except tessera.TesseraError as e:
            return _fail(self, context, str(e))

        def setup(props: Any) -> None:
            props.source = "PRESET"
            props.preset = spec.name

        try:
            root = assembly.create(context, spec.name, setup)
        except tessera.TesseraError as e:
            return _fail(self, context, scene.error_text(e))
        context.window_manager.tessera_error = ""
        report = root.tessera.report
        self.report({"INFO"}, f"{root.name}: {report.instances} tiles, {report.unique_shapes} unique shapes")
        return {"FINISHED"}


class TESSERA_OT_add_from_curves(Operator):
    """Add a Tessera assembly whose tiles grow from the selected curve objects (control \
curves); the domain is the active empty or mesh (its bounds)"""

    bl_idname = "object.tessera_add_from_curves"
    bl_label = "Tessera from Selected Curves"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context: bpy.types.Context) -> set[str]:
        import tessera

        try:
            objects, domain = curves.selection(context)
            text, _size, origin = curves.sites_json(objects, domain, context.evaluated_depsgraph_get())
        except curves.CurveInputError as e:
            return _fail(self, context, str(e))
        names = [o.name for o in objects]

        def setup(props: Any) -> None:
            props.source = "CURVES"
            props.sites_json = text
            props.domain_object = domain
            for ob in objects:
                props.curve_objects.add().curve = ob

        try:
            root = assembly.create(context, "Tessera curves", setup)
        except tessera.TesseraError as e:
            return _fail(self, context, _curve_error_text(e, names))
        root.location = origin
        context.window_manager.tessera_error = ""
        placed = root.tessera.report.instances
        self.report({"INFO"}, f"{root.name}: {placed} tiles from {len(objects)} curves")
        return {"FINISHED"}


# Enum items of the kernel's presets; Blender needs the strings kept alive by Python.
_preset_items: list[tuple[str, str, str]] = []


def _presets(self: Any, context: bpy.types.Context | None) -> list[tuple[str, str, str]]:
    import tessera

    if not _preset_items:
        for spec in tessera.presets():
            _preset_items.append((spec.name, spec.name.replace("-", " ").title(), spec.description))
    return _preset_items


class TESSERA_OT_tile_surface(Operator):
    """Tile the active mesh's surface: a preset's flat grid laid onto its active UV map, z \
along the normal; editing or moving the mesh regenerates the tiles"""

    bl_idname = "object.tessera_tile_surface"
    bl_label = "Tile Surface"
    bl_options = {"REGISTER", "UNDO"}

    preset: EnumProperty(name="Preset", items=_presets)  # type: ignore[valid-type]
    grid: IntVectorProperty(  # type: ignore[valid-type]
        name="Grid", description="Domains along the UV map's u and v", size=2, default=(8, 4), min=1, soft_max=64
    )
    thickness: FloatProperty(  # type: ignore[valid-type]
        name="Thickness", description="Thickness along the normal (0: the tiles' own thickness)",
        default=0.0, min=0.0, subtype="DISTANCE",
    )
    closed: EnumProperty(  # type: ignore[valid-type]
        name="Joined", description="UV edges that are one seam on the surface",
        items=[("NONE", "Open", ""), ("X", "U", ""), ("Y", "V", ""), ("XY", "U and V", "")], default="NONE",
    )

    @classmethod
    def poll(cls, context: bpy.types.Context) -> bool:
        ob = context.active_object
        return ob is not None and ob.type == "MESH" and ob.tessera.role == "NONE"

    def execute(self, context: bpy.types.Context) -> set[str]:
        import tessera

        base = context.active_object
        if base is None or base.type != "MESH" or base.tessera.role != "NONE":
            return _fail(self, context, "Tile Surface needs an active mesh object (not a Tessera tile)")

        def setup(props: Any) -> None:
            props.source = "PRESET"
            props.preset = self.preset
            props.grid = tuple(self.grid)
            props.shell_surface = base
            props.shell_thickness = self.thickness
            props.shell_closed = self.closed
            props.shell_kind = "SURFACE"

        try:
            root = assembly.create(context, f"{base.name} tiles", setup, at_origin=True)
        except tessera.TesseraError as e:
            return _fail(self, context, scene.error_text(e))
        context.window_manager.tessera_error = ""
        report = root.tessera.report
        self.report({"INFO"}, f"{root.name}: {report.instances} tiles on '{base.name}'")
        return {"FINISHED"}


def _active_assembly(context: bpy.types.Context) -> bpy.types.Object | None:
    return scene.assembly_of(context.active_object)


class TESSERA_OT_update_from_curves(Operator):
    """Sample the assembly's curve objects again and rebuild its tiles (on error the tiles \
stay as they were)"""

    bl_idname = "object.tessera_update_from_curves"
    bl_label = "Update from Curves"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context: bpy.types.Context) -> bool:
        root = _active_assembly(context)
        return root is not None and root.tessera.source == "CURVES"

    def execute(self, context: bpy.types.Context) -> set[str]:
        root = _active_assembly(context)
        assert root is not None
        props = root.tessera
        objects = [ref.curve for ref in props.curve_objects if ref.curve is not None]
        domain = props.domain_object
        try:
            if len(objects) != len(props.curve_objects):
                raise curves.CurveInputError("a curve object of this assembly was deleted")
            if domain is None:
                raise curves.CurveInputError("the domain object of this assembly was deleted")
            text, _size, origin = curves.sites_json(objects, domain, context.evaluated_depsgraph_get())
        except curves.CurveInputError as e:
            props.error = str(e)
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        old = props.sites_json
        props.sites_json = text
        error = assembly.rebuild(root)
        if error is not None:
            props.sites_json = old
            props.error = _curve_error_text(error, [o.name for o in objects])
            self.report({"ERROR"}, props.error)
            return {"CANCELLED"}
        root.location = origin
        return {"FINISHED"}


class TESSERA_OT_rebuild(Operator):
    """Build the active Tessera assembly again from its recipe"""

    bl_idname = "object.tessera_rebuild"
    bl_label = "Rebuild"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context: bpy.types.Context) -> bool:
        return _active_assembly(context) is not None

    def execute(self, context: bpy.types.Context) -> set[str]:
        root = _active_assembly(context)
        assert root is not None
        if assembly.rebuild(root) is not None:
            self.report({"ERROR"}, root.tessera.error)
            return {"CANCELLED"}
        return {"FINISHED"}


def _sync_extension(op: Any, context: bpy.types.Context | None = None) -> None:
    """Give the file path the extension of the chosen format (update of `file_format`)."""
    if op.filepath:
        op.filepath = os.path.splitext(op.filepath)[0] + _EXTENSION[op.file_format]


class TESSERA_OT_export(Operator, ExportHelper):
    """Export every placed tile of the active Tessera assembly with the kernel's exporter \
(one object per tile; written atomically)"""

    bl_idname = "export_mesh.tessera"
    bl_label = "Export Tessera Tiles"
    bl_options = {"REGISTER"}

    filename_ext = ".3mf"
    filter_glob: StringProperty(  # type: ignore[valid-type]
        default="*.3mf;*.stl;*.obj;*.ply;*.usda;*.usdc", options={"HIDDEN"}
    )
    file_format: EnumProperty(  # type: ignore[valid-type]
        name="Format",
        items=[(ident, label, doc) for ident, label, doc, _ in EXPORT_FORMATS],
        default="3MF",
        update=_sync_extension,
    )
    clearance: FloatProperty(  # type: ignore[valid-type]
        name="Clearance",
        description="Shrink every tile so neighbours end this far apart (-1: the assembly's own setting)",
        default=-1.0,
        min=-1.0,
        soft_max=0.1,
        precision=4,
    )
    usd_layout: EnumProperty(  # type: ignore[valid-type]
        name="USD Layout", description="How the tiles are placed in the USD stage", items=USD_LAYOUTS
    )
    units: EnumProperty(  # type: ignore[valid-type]
        name="Units",
        description="The length one Blender unit stands for: USD's metersPerUnit, 3MF's unit; "
        "STL, OBJ and PLY are written in millimetres",
        items=EXPORT_UNITS,
    )

    def draw(self, context: bpy.types.Context) -> None:
        layout = self.layout
        layout.use_property_split = True
        layout.prop(self, "file_format")
        layout.prop(self, "clearance")
        layout.prop(self, "units")
        if self.file_format in _USD:
            layout.prop(self, "usd_layout")

    def export_units(self) -> str:
        """The kernel's units for the chosen format ("AUTO": metres for USD, else millimetres)."""
        if self.units == "AUTO":
            return "m" if self.file_format in _USD else "mm"
        return str(self.units)

    def check(self, context: bpy.types.Context) -> bool:
        self.filename_ext = _EXTENSION[self.file_format]
        return super().check(context)

    @classmethod
    def poll(cls, context: bpy.types.Context) -> bool:
        return _active_assembly(context) is not None

    def invoke(self, context: bpy.types.Context, event: Any) -> set[str]:
        self.filename_ext = _EXTENSION[self.file_format]
        root = _active_assembly(context)
        if root is not None and not self.filepath:
            self.filepath = bpy.path.clean_name(root.name) + self.filename_ext
        return super().invoke(context, event)

    def execute(self, context: bpy.types.Context) -> set[str]:
        import tessera

        root = _active_assembly(context)
        assert root is not None
        path = bpy.path.abspath(self.filepath)
        if os.path.splitext(path)[1].lower() != _EXTENSION[self.file_format]:
            path += _EXTENSION[self.file_format]
        gap = root.tessera.clearance if self.clearance < 0.0 else self.clearance
        wm = context.window_manager
        try:
            with scene.ProgressBar(wm) as progress:
                plan = assembly.current_plan(root, progress)
                progress(0.5)
                usd = {"usd_layout": self.usd_layout} if self.file_format in _USD else {}
                plan.shown().export(path, clearance=gap if gap > 0.0 else None, units=self.export_units(), **usd)
        except tessera.TesseraError as e:
            self.report({"ERROR"}, scene.error_text(e))
            return {"CANCELLED"}
        if root.tessera.error:
            self.report({"WARNING"}, f"exported the tiles of the last valid build: {root.tessera.error}")
        self.report({"INFO"}, f"wrote {len(plan.placements)} tiles to {path}")
        return {"FINISHED"}


class TESSERA_OT_copy_report(Operator):
    """Copy the kernel's full validation report (JSON) of the active assembly to the clipboard"""

    bl_idname = "object.tessera_copy_report"
    bl_label = "Copy Report"

    @classmethod
    def poll(cls, context: bpy.types.Context) -> bool:
        return _active_assembly(context) is not None

    def execute(self, context: bpy.types.Context) -> set[str]:
        import tessera

        root = _active_assembly(context)
        assert root is not None
        try:
            plan = assembly.current_plan(root)
        except tessera.TesseraError as e:
            self.report({"ERROR"}, scene.error_text(e))
            return {"CANCELLED"}
        context.window_manager.clipboard = json.dumps(plan.report, indent=2)
        self.report({"INFO"}, "report copied")
        return {"FINISHED"}


class _BackgroundAnalysis:
    """Invoked from the panel, a kernel analysis runs in a background thread (`background`)
    with a timer polling it: the kernel's progress on the window manager's progress
    indicator, Esc or Cancel stops it. Executed (scripts, background mode), or invoked
    without a window, it runs in the foreground."""

    kind = ""  # "interlock" or "equilibrium": the module and the state's name

    _timer = None
    _root_name = ""

    @classmethod
    def poll(cls, context: bpy.types.Context) -> bool:
        root = _active_assembly(context)
        return root is not None and not background.running(cls.kind, root)

    def _module(self) -> Any:
        return {"interlock": interlock, "equilibrium": equilibrium}[self.kind]

    def execute(self, context: bpy.types.Context) -> set[str]:
        root = _active_assembly(context)
        assert root is not None
        state = getattr(root.tessera, self.kind)
        try:
            failed = self._module().run(root)
        except Exception as e:  # bad settings or a bug: report, never break the scene
            state.error = scene.error_text(e)
            failed = e
        if failed is not None:
            self.report({"ERROR"}, state.error)
            return {"CANCELLED"}
        return self._done(root)

    def invoke(self, context: bpy.types.Context, event: bpy.types.Event) -> set[str]:
        if context.window is None:  # no window to poll from (a script's INVOKE_DEFAULT under -b)
            return self.execute(context)
        root = _active_assembly(context)
        assert root is not None
        state = getattr(root.tessera, self.kind)
        state.error = ""
        try:
            job = self._module().job(root).start()
        except Exception as e:  # the build of the plan, bad settings
            state.error = scene.error_text(e)
            self.report({"ERROR"}, state.error)
            return {"CANCELLED"}
        background.jobs[(self.kind, root.name)] = job
        self._root_name = root.name
        wm = context.window_manager
        self._timer = wm.event_timer_add(0.1, window=context.window)
        wm.modal_handler_add(self)
        wm.progress_begin(0.0, 1.0)
        return {"RUNNING_MODAL"}

    def modal(self, context: bpy.types.Context, event: bpy.types.Event) -> set[str]:
        key = (self.kind, self._root_name)
        root = bpy.data.objects.get(self._root_name)
        job = background.jobs.get(key)
        if root is None or job is None:
            if job is not None:
                job.cancel()
                del background.jobs[key]
            self._stop(context)
            return {"CANCELLED"}
        if event.type == "ESC":
            job.cancel()
        if event.type == "TIMER":
            context.window_manager.progress_update(job.fraction)
            for area in context.screen.areas if context.screen else ():
                area.tag_redraw()
            if job.poll():
                self._stop(context)
                del background.jobs[key]
                if self._module().finish(root, job) is not None:
                    self.report({"WARNING"}, getattr(root.tessera, self.kind).error)
                    return {"CANCELLED"}
                return self._done(root)
        return {"PASS_THROUGH"}

    def cancel(self, context: bpy.types.Context) -> None:
        """Blender ends the modal operator (a file loads, the window closes): stop the job."""
        job = background.jobs.pop((self.kind, self._root_name), None)
        if job is not None:
            job.cancel()
        self._stop(context)

    def _stop(self, context: bpy.types.Context) -> None:
        wm = context.window_manager
        if self._timer is not None:
            wm.event_timer_remove(self._timer)
            self._timer = None
        wm.progress_end()

    def _done(self, root: bpy.types.Object) -> set[str]:
        raise NotImplementedError


class TESSERA_OT_interlock(_BackgroundAnalysis, Operator):
    """Analyse whether the active assembly interlocks with its frame of tiles held (the \
kernel's rigid-block analysis, in the background: Esc cancels); colours the tiles its witness \
motion moves"""

    bl_idname = "object.tessera_interlock"
    bl_label = "Analyse Interlocking"
    bl_options = {"REGISTER", "UNDO"}
    kind = "interlock"

    def _done(self, root: bpy.types.Object) -> set[str]:
        state = root.tessera.interlock
        if state.interlocked:
            self.report({"INFO"}, f"{root.name}: interlocked ({state.free_tiles} free tiles)")
        else:
            self.report(
                {"WARNING"},
                f"{root.name}: not interlocked: {state.moving_tiles} of {state.free_tiles} free tiles "
                f"move ({state.witness})",
            )
        return {"FINISHED"}


class TESSERA_OT_analysis_cancel(Operator):
    """Stop the running interlocking or equilibrium analysis of the active assembly (the \
scene stays as it was)"""

    bl_idname = "object.tessera_analysis_cancel"
    bl_label = "Cancel Analysis"

    kind: EnumProperty(  # type: ignore[valid-type]
        name="Analysis",
        items=[("interlock", "Interlocking", ""), ("equilibrium", "Equilibrium", "")],
    )

    @classmethod
    def poll(cls, context: bpy.types.Context) -> bool:
        root = _active_assembly(context)
        return root is not None and any(name == root.name for _, name in background.jobs)

    def execute(self, context: bpy.types.Context) -> set[str]:
        root = _active_assembly(context)
        assert root is not None
        # The named analysis, else whichever of the assembly's runs (from F3 search).
        job = background.jobs.get((self.kind, root.name))
        if job is None:
            job = next((j for (_, name), j in background.jobs.items() if name == root.name), None)
        if job is None:
            return {"CANCELLED"}
        job.cancel()
        return {"FINISHED"}


class TESSERA_OT_interlock_clear(Operator):
    """Clear the interlocking analysis of the active assembly: tiles back to rest, colours \
restored"""

    bl_idname = "object.tessera_interlock_clear"
    bl_label = "Clear Interlocking"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context: bpy.types.Context) -> bool:
        root = _active_assembly(context)
        return root is not None and root.tessera.interlock.analysed

    def execute(self, context: bpy.types.Context) -> set[str]:
        root = _active_assembly(context)
        assert root is not None
        interlock.clear(root)
        root.tessera.interlock.error = ""
        return {"FINISHED"}


class TESSERA_OT_equilibrium(_BackgroundAnalysis, Operator):
    """Analyse whether the active assembly stands under its weight (and the load on the \
selected tiles) with its frame held, friction and no tension (the kernel's rigid-block \
equilibrium, in the background: Esc cancels); draws the contact forces and colours the tiles \
by friction use"""

    bl_idname = "object.tessera_equilibrium"
    bl_label = "Analyse Equilibrium"
    bl_options = {"REGISTER", "UNDO"}
    kind = "equilibrium"

    def _done(self, root: bpy.types.Object) -> set[str]:
        state = root.tessera.equilibrium
        factor = _load_factor_text(state)
        if state.stands:
            self.report({"INFO"}, f"{root.name}: stands ({state.free_tiles} free tiles; load factor {factor})")
        else:
            self.report({"WARNING"}, f"{root.name}: does not stand (load factor {factor})")
        return {"FINISHED"}


def _load_factor_text(state: bpy.types.PropertyGroup) -> str:
    kind = state.load_factor_kind
    if kind == "finite":
        return f"{state.load_factor:.4g}"
    return {"unbounded": "unbounded", "no_load": "no load", "fails_under_weight": "fails under its weight"}.get(
        kind, kind
    )


class TESSERA_OT_equilibrium_clear(Operator):
    """Clear the equilibrium analysis of the active assembly: arrows removed, colours restored"""

    bl_idname = "object.tessera_equilibrium_clear"
    bl_label = "Clear Equilibrium"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context: bpy.types.Context) -> bool:
        root = _active_assembly(context)
        return root is not None and root.tessera.equilibrium.analysed

    def execute(self, context: bpy.types.Context) -> set[str]:
        root = _active_assembly(context)
        assert root is not None
        equilibrium.clear(root)
        root.tessera.equilibrium.error = ""
        return {"FINISHED"}


class TESSERA_OT_stress(Operator):
    """Push the selected tile (else the middle one) of the active assembly out of plane with its frame held and colour the free tiles by von Mises stress (gmsh meshes, CalculiX solves, in the background: Esc cancels)"""

    bl_idname = "object.tessera_stress"
    bl_label = "Analyse Stress"
    bl_options = {"REGISTER"}

    _timer = None
    _root_name = ""

    @classmethod
    def poll(cls, context: bpy.types.Context) -> bool:
        root = _active_assembly(context)
        # Running is the job table's word, not the saved flag (a file saved mid-analysis).
        return root is not None and root.name not in stress.jobs

    def execute(self, context: bpy.types.Context) -> set[str]:
        """In the foreground (scripts, background mode)."""
        root = _active_assembly(context)
        assert root is not None
        root.tessera.stress.error = ""
        try:
            failed = stress.run(root)
        except Exception as e:  # bad settings: report, never break the scene
            root.tessera.stress.error = scene.error_text(e)
            failed = e
        if failed is not None:
            self.report({"ERROR"}, root.tessera.stress.error)
            return {"CANCELLED"}
        return self._done(root)

    def invoke(self, context: bpy.types.Context, event: bpy.types.Event) -> set[str]:
        """In the background, with a timer polling the job."""
        root = _active_assembly(context)
        assert root is not None
        state = root.tessera.stress
        state.error = ""
        try:
            job = stress.Job(root).start()
        except Exception as e:
            state.error = scene.error_text(e)
            self.report({"ERROR"}, state.error)
            return {"CANCELLED"}
        stress.jobs[root.name] = job
        state.running = True
        state.stage = "starting"
        self._root_name = root.name
        wm = context.window_manager
        self._timer = wm.event_timer_add(0.2, window=context.window)
        wm.modal_handler_add(self)
        wm.progress_begin(0.0, 1.0)
        return {"RUNNING_MODAL"}

    def modal(self, context: bpy.types.Context, event: bpy.types.Event) -> set[str]:
        root = bpy.data.objects.get(self._root_name)
        job = stress.jobs.get(self._root_name)
        if root is None or job is None:
            self._stop(context)
            return {"CANCELLED"}
        if event.type == "ESC" or root.tessera.stress.stage == "cancel":
            job.cancel()
        if event.type == "TIMER":
            root.tessera.stress.stage = job.stage if root.tessera.stress.stage != "cancel" else "cancel"
            stage = job.stage
            context.window_manager.progress_update(0.2 if stage.startswith("meshing") else 0.6)
            for area in context.screen.areas if context.screen else ():
                area.tag_redraw()
            if job.poll():
                self._stop(context)
                del stress.jobs[self._root_name]
                if stress.finish(root, job) is not None:
                    self.report({"WARNING"}, root.tessera.stress.error)
                    return {"CANCELLED"}
                return self._done(root)
        return {"PASS_THROUGH"}

    def _stop(self, context: bpy.types.Context) -> None:
        wm = context.window_manager
        if self._timer is not None:
            wm.event_timer_remove(self._timer)
            self._timer = None
        wm.progress_end()

    def _done(self, root: bpy.types.Object) -> set[str]:
        state = root.tessera.stress
        self.report(
            {"INFO"},
            f"{root.name}: largest von Mises stress {state.max_von_mises:.4g} ({state.elements} elements, "
            f"{state.seconds:.1f} s)",
        )
        return {"FINISHED"}


class TESSERA_OT_stress_cancel(Operator):
    """Stop the running stress analysis of the active assembly"""

    bl_idname = "object.tessera_stress_cancel"
    bl_label = "Cancel Stress Analysis"

    @classmethod
    def poll(cls, context: bpy.types.Context) -> bool:
        root = _active_assembly(context)
        return root is not None and root.name in stress.jobs

    def execute(self, context: bpy.types.Context) -> set[str]:
        root = _active_assembly(context)
        assert root is not None
        stress.jobs[root.name].cancel()
        root.tessera.stress.stage = "cancel"
        return {"FINISHED"}


class TESSERA_OT_stress_clear(Operator):
    """Clear the stress analysis of the active assembly: colours removed, shared meshes back"""

    bl_idname = "object.tessera_stress_clear"
    bl_label = "Clear Stress"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context: bpy.types.Context) -> bool:
        root = _active_assembly(context)
        return root is not None and root.tessera.stress.analysed

    def execute(self, context: bpy.types.Context) -> set[str]:
        root = _active_assembly(context)
        assert root is not None
        stress.clear(root)
        root.tessera.stress.error = ""
        return {"FINISHED"}


class TESSERA_OT_explore(Operator):
    """Run the study file on the active assembly's Explore panel (tessera.explore: optuna searches the family for the study's goals), in the background: Esc or Cancel stops it after the running batch, Resume continues it"""

    bl_idname = "object.tessera_explore"
    bl_label = "Run Study"
    bl_options = {"REGISTER"}

    _timer = None
    _root_name = ""

    @classmethod
    def poll(cls, context: bpy.types.Context) -> bool:
        # Running is the job table's word, not the saved flag (a file saved mid-study).
        root = _active_assembly(context)
        return root is not None and root.name not in explore.jobs

    def execute(self, context: bpy.types.Context) -> set[str]:
        """In the foreground (scripts, background mode)."""
        root = _active_assembly(context)
        assert root is not None
        if explore.run(root) is not None:
            self.report({"ERROR"}, root.tessera.explore.error)
            return {"CANCELLED"}
        self.report({"INFO"}, f"{root.name}: {root.tessera.explore.summary}")
        return {"FINISHED"}

    def invoke(self, context: bpy.types.Context, event: bpy.types.Event) -> set[str]:
        root = _active_assembly(context)
        assert root is not None
        state = root.tessera.explore
        state.error = ""
        try:
            job = explore.Job(root).start()
        except Exception as e:  # a bad study file: named, nothing ran
            state.error = scene.error_text(e)
            self.report({"ERROR"}, state.error)
            return {"CANCELLED"}
        explore.jobs[root.name] = job
        state.running = True
        state.finished, state.total = 0, job.total
        self._root_name = root.name
        wm = context.window_manager
        self._timer = wm.event_timer_add(0.25, window=context.window)
        wm.modal_handler_add(self)
        wm.progress_begin(0.0, 1.0)
        return {"RUNNING_MODAL"}

    def modal(self, context: bpy.types.Context, event: bpy.types.Event) -> set[str]:
        root = bpy.data.objects.get(self._root_name)
        job = explore.jobs.get(self._root_name)
        if root is None or job is None:
            # The assembly was deleted or renamed: stop its study (finished trials stay in
            # its output folder for Resume).
            if job is not None:
                job.cancel()
                del explore.jobs[self._root_name]
            self._stop(context)
            return {"CANCELLED"}
        if event.type == "ESC":
            job.cancel()
        if event.type == "TIMER":
            state = root.tessera.explore
            state.finished, state.total = job.finished, job.total
            context.window_manager.progress_update(job.finished / max(job.total, 1))
            for area in context.screen.areas if context.screen else ():
                area.tag_redraw()
            if job.poll():
                self._stop(context)
                del explore.jobs[self._root_name]
                if explore.finish(root, job) is not None:
                    self.report({"WARNING"}, state.error)
                    return {"CANCELLED"}
                self.report({"INFO"}, f"{root.name}: {state.summary}")
                return {"FINISHED"}
        return {"PASS_THROUGH"}

    def _stop(self, context: bpy.types.Context) -> None:
        wm = context.window_manager
        if self._timer is not None:
            wm.event_timer_remove(self._timer)
            self._timer = None
        wm.progress_end()


class TESSERA_OT_explore_cancel(Operator):
    """Stop the running study of the active assembly after its running batch (finished trials are kept: Resume continues)"""

    bl_idname = "object.tessera_explore_cancel"
    bl_label = "Stop Study"

    @classmethod
    def poll(cls, context: bpy.types.Context) -> bool:
        root = _active_assembly(context)
        return root is not None and root.name in explore.jobs

    def execute(self, context: bpy.types.Context) -> set[str]:
        root = _active_assembly(context)
        assert root is not None
        explore.jobs[root.name].cancel()
        return {"FINISHED"}


class TESSERA_OT_explore_apply(Operator):
    """Set the active assembly's preset and parameters to the selected trial's design and rebuild (on error nothing changes)"""

    bl_idname = "object.tessera_explore_apply"
    bl_label = "Apply Trial"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context: bpy.types.Context) -> bool:
        root = _active_assembly(context)
        return root is not None and len(root.tessera.explore.rows) > 0 and root.name not in explore.jobs

    def execute(self, context: bpy.types.Context) -> set[str]:
        import tessera

        root = _active_assembly(context)
        assert root is not None
        state = root.tessera.explore
        try:
            explore.apply(root, state.index)
        except tessera.TesseraError as e:
            state.error = scene.error_text(e)
            self.report({"ERROR"}, state.error)
            return {"CANCELLED"}
        state.error = ""
        row = state.rows[state.index]
        self.report({"INFO"}, f"{root.name}: trial {row.trial} applied ({row.params})")
        return {"FINISHED"}


classes = (
    TESSERA_OT_add_preset,
    TESSERA_OT_add_from_curves,
    TESSERA_OT_tile_surface,
    TESSERA_OT_update_from_curves,
    TESSERA_OT_rebuild,
    TESSERA_OT_export,
    TESSERA_OT_copy_report,
    TESSERA_OT_interlock,
    TESSERA_OT_interlock_clear,
    TESSERA_OT_equilibrium,
    TESSERA_OT_equilibrium_clear,
    TESSERA_OT_stress,
    TESSERA_OT_stress_cancel,
    TESSERA_OT_analysis_cancel,
    TESSERA_OT_stress_clear,
    TESSERA_OT_explore,
    TESSERA_OT_explore_cancel,
    TESSERA_OT_explore_apply,
)
