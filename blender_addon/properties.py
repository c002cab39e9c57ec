"""Properties Tessera keeps on Blender objects.

Every object gets `Object.tessera` (`TesseraObject`). The *assembly* object (an empty, the
parent of the tiles) holds the recipe: the source (a preset or sampled control curves), the
preset parameters, the grid and the clearance, plus the last report and error. Tile objects
only record which tile and grid cell they show.

Preset parameters differ between presets, so one `PropertyGroup` class is registered per
preset of `tessera.presets()` at register time, each with real `IntProperty` /
`FloatProperty` fields carrying the kernel's default, min, max and description: the N-panel
shows native sliders with the right ranges and tooltips, and Python reaches them as
`ob.tessera.params.<preset_id>.<key>` (preset_id: the name with `-` as `_`). Every preset
keeps its own values, so switching the preset back and forth loses nothing.
"""

from __future__ import annotations

import math
from typing import Any

import bpy
from bpy.props import (
    BoolProperty,
    CollectionProperty,
    EnumProperty,
    FloatProperty,
    FloatVectorProperty,
    IntProperty,
    IntVectorProperty,
    PointerProperty,
    StringProperty,
)
from bpy.types import PropertyGroup

from . import assembly, interlock, scene
from .scene import decimal_value

# Largest magnitude Blender's float properties hold (single precision).
FLOAT_LIMIT = 3.0e38
# Largest magnitude of Blender's int properties.
INT_LIMIT = 2**31 - 1


def preset_id(name: str) -> str:
    """The Python identifier of preset `name` (`hex-quad-hex` -> `hex_quad_hex`)."""
    return name.replace("-", "_").replace(" ", "_")


def _on_recipe_change(self: PropertyGroup, context: bpy.types.Context) -> None:
    """Update callback of every recipe property: regenerate the owning assembly in place."""

    owner = self.id_data
    if isinstance(owner, bpy.types.Object):
        assembly.regenerate_from_property(owner)


def _is_mesh(self: PropertyGroup, ob: bpy.types.Object) -> bool:
    """Poll of the Surface pointer: meshes that are not Tessera's own objects (tiles, or the
    prototypes instanced tiles show)."""
    return (
        ob.type == "MESH"
        and ob.tessera.role == "NONE"
        and not any("tessera_prototype" in c for c in ob.users_collection)
    )


def _on_colour_change(self: PropertyGroup, context: bpy.types.Context) -> None:

    owner = self.id_data
    if isinstance(owner, bpy.types.Object):
        scene.recolour(owner)


# ----------------------------------------------------------------------------- report


class TesseraEvent(PropertyGroup):
    """A topology event of the last build: height, valence, sites."""

    z: FloatProperty(name="z")  # type: ignore[valid-type]
    valence: IntProperty(name="Valence")  # type: ignore[valid-type]
    sites: StringProperty(name="Sites")  # type: ignore[valid-type]


class TesseraReport(PropertyGroup):
    """The kernel's validation report of the last successful build (summary fields)."""

    valid: BoolProperty(name="Valid")  # type: ignore[valid-type]
    tiling: BoolProperty(name="Tiling")  # type: ignore[valid-type]
    tile_count: IntProperty(name="Tiles per domain")  # type: ignore[valid-type]
    instances: IntProperty(name="Placed tiles")  # type: ignore[valid-type]
    triangles: IntProperty(name="Triangles per domain")  # type: ignore[valid-type]
    unique_shapes: IntProperty(name="Unique shapes")  # type: ignore[valid-type]
    layers: IntProperty(name="Layers")  # type: ignore[valid-type]
    volume_sum: FloatProperty(name="Tile volumes", precision=6)  # type: ignore[valid-type]
    domain_volume: FloatProperty(name="W x H x T", precision=6)  # type: ignore[valid-type]
    volume_error: FloatProperty(name="Volume error", precision=12)  # type: ignore[valid-type]
    domain: FloatVectorProperty(name="Domain", size=3)  # type: ignore[valid-type]
    events: CollectionProperty(type=TesseraEvent)  # type: ignore[valid-type]
    seconds: FloatProperty(name="Build time", unit="TIME_ABSOLUTE")  # type: ignore[valid-type]

    def fill(self, report: dict[str, Any], seconds: float) -> None:
        """Copy the summary fields of a kernel report (`Assembly.report()`)."""
        self.valid = bool(report["valid"])
        self.tiling = bool(report["tiling"])
        self.tile_count = int(report["tile_count"])
        self.instances = min(int(report["instances"]), INT_LIMIT)
        self.triangles = min(int(report["triangles"]), INT_LIMIT)
        self.unique_shapes = int(report["unique_shapes"])
        self.layers = int(report["layers"])
        self.volume_sum = float(report["volume_sum"])
        self.domain_volume = float(report["domain_volume"])
        self.volume_error = float(report["volume_error"])
        self.domain = tuple(float(v) for v in report["domain"]["size"])
        self.events.clear()
        for event in report["topology_events"]:
            item = self.events.add()
            item.z = float(event["z"])
            item.valence = int(event["valence"])
            item.sites = " ".join(str(s) for s in event["sites"])
        self.seconds = seconds


# ----------------------------------------------------------------------------- interlocking


def _on_motion_change(self: PropertyGroup, context: bpy.types.Context) -> None:

    owner = self.id_data
    if isinstance(owner, bpy.types.Object):
        interlock.show_motion(owner)


class TesseraInterlock(PropertyGroup):
    """The last interlocking analysis of an assembly (`Analyse Interlocking`)."""

    fixed: EnumProperty(  # type: ignore[valid-type]
        name="Fixed",
        description="Which tiles are held in place while the others may move",
        items=[
            ("RING", "Ring of Cells", "Every tile of the outer ring of grid cells"),
            ("BOUNDARY", "Boundary Tiles", "Every tile with a face on the outline of the assembly"),
            ("RIM", "Rim", "The tiles the assembly stands on: a dome's or vault's springing"),
        ],
        default="RING",
    )
    analysed: BoolProperty(name="Analysed")  # type: ignore[valid-type]
    interlocked: BoolProperty(name="Interlocked")  # type: ignore[valid-type]
    fixed_tiles: IntProperty(name="Fixed tiles")  # type: ignore[valid-type]
    free_tiles: IntProperty(name="Free tiles")  # type: ignore[valid-type]
    moving_tiles: IntProperty(name="Moving tiles")  # type: ignore[valid-type]
    witness: StringProperty(name="Witness")  # type: ignore[valid-type]
    contacts: IntProperty(name="Contacts")  # type: ignore[valid-type]
    sliding_modes: IntProperty(name="Sliding modes")  # type: ignore[valid-type]
    sliding_margin: FloatProperty(name="Sliding margin", precision=6)  # type: ignore[valid-type]
    max_opening: FloatProperty(name="Largest opening", precision=6)  # type: ignore[valid-type]
    single_free: IntProperty(name="Free alone")  # type: ignore[valid-type]
    length_unit: FloatProperty(name="Length unit")  # type: ignore[valid-type]
    summary: StringProperty(name="Summary")  # type: ignore[valid-type]
    seconds: FloatProperty(name="Analysis time", unit="TIME_ABSOLUTE")  # type: ignore[valid-type]
    error: StringProperty(name="Error")  # type: ignore[valid-type]
    motion: FloatProperty(  # type: ignore[valid-type]
        name="Show Motion",
        description="Move the tiles of the witness along its rigid motion (0: at rest; 1: the "
        "fastest tile moves by half the largest tile's size)",
        default=0.0,
        min=-2.0,
        max=2.0,
        soft_min=0.0,
        soft_max=1.0,
        subtype="FACTOR",
        update=_on_motion_change,
    )


# ----------------------------------------------------------------------------- curves


class TesseraCurveRef(PropertyGroup):
    """A curve object a curve assembly was sampled from (for "Update from Curves")."""

    curve: PointerProperty(type=bpy.types.Object, name="Curve")  # type: ignore[valid-type]


# ----------------------------------------------------------------------------- presets

_param_classes: list[type[PropertyGroup]] = []
_params_class: type[PropertyGroup] | None = None
# Enum items of the preset selector: (identifier, label, description, icon, number); kept
# alive here for as long as the enum is registered (Blender holds no reference).
_preset_items: list[tuple[str, str, str, str, int]] = []
# Parameter keys of every preset, in the kernel's order (preset name -> keys).
_param_keys: dict[str, list[str]] = {}


def _param_property(spec: Any) -> Any:
    """A Blender property for one `tessera.ParamSpec`, with its range and doc."""
    doc = f"{spec.doc} (default {spec.default:g})"
    if spec.integer:
        lo = int(max(spec.min, -INT_LIMIT)) if math.isfinite(spec.min) else -INT_LIMIT
        hi = int(min(spec.max, INT_LIMIT)) if math.isfinite(spec.max) else INT_LIMIT
        return IntProperty(
            name=spec.key,
            description=doc,
            default=int(spec.default),
            min=lo,
            max=hi,
            soft_max=min(hi, max(int(spec.default) * 4, lo + 1, 16)),
            update=_on_recipe_change,
        )
    lo = max(spec.min, -FLOAT_LIMIT) if math.isfinite(spec.min) else -FLOAT_LIMIT
    hi = min(spec.max, FLOAT_LIMIT) if math.isfinite(spec.max) else FLOAT_LIMIT
    log_scale = spec.key == "tolerance"
    return FloatProperty(
        name=spec.key,
        description=doc,
        default=float(spec.default),
        min=lo,
        max=hi,
        soft_min=lo,
        soft_max=hi if hi < 1e6 else max(10.0 * abs(spec.default), 1.0),
        precision=6 if log_scale else 3,
        step=0.01 if log_scale else 10,
        update=_on_recipe_change,
    )


def _register_preset_groups() -> None:
    """One PropertyGroup per preset of the kernel, and the container holding them all."""
    global _params_class
    import tessera

    _preset_items.clear()
    container: dict[str, Any] = {}
    for number, spec in enumerate(tessera.presets()):
        ident = preset_id(spec.name)
        annotations = {p.key: _param_property(p) for p in spec.params}
        _param_keys[spec.name] = [p.key for p in spec.params]
        cls = type(
            f"TESSERA_PG_{ident}",
            (PropertyGroup,),
            {"__annotations__": annotations, "__doc__": spec.description, "preset": spec.name},
        )
        bpy.utils.register_class(cls)
        _param_classes.append(cls)
        container[ident] = PointerProperty(type=cls, name=spec.name)
        label = spec.name.replace("-", " ").title()
        _preset_items.append((spec.name, label, spec.description, "NONE", number))
    _params_class = type(
        "TESSERA_PG_params",
        (PropertyGroup,),
        {"__annotations__": container, "__doc__": "Parameters of every preset"},
    )
    bpy.utils.register_class(_params_class)


def _unregister_preset_groups() -> None:
    global _params_class
    if _params_class is not None:
        bpy.utils.unregister_class(_params_class)
        _params_class = None
    for cls in reversed(_param_classes):
        bpy.utils.unregister_class(cls)
    _param_classes.clear()
    _preset_items.clear()
    _param_keys.clear()


def param_keys(preset: str) -> list[str]:
    """The parameter keys of `preset`, in the kernel's order (empty if it is unknown)."""
    return _param_keys.get(preset, [])


def preset_names() -> list[str]:
    """The registered presets, in the kernel's order."""
    return [item[0] for item in _preset_items]


def _get_preset_enum(self: TesseraObject) -> int:
    for item in _preset_items:
        if item[0] == self.preset:
            return item[4]
    return 0


def _set_preset_enum(self: TesseraObject, value: int) -> None:
    for item in _preset_items:
        if item[4] == value:
            self.preset = item[0]
            return


def _preset_enum_items(self: Any, context: Any) -> list[tuple[str, str, str, str, int]]:
    return _preset_items


# ----------------------------------------------------------------------------- equilibrium


class TesseraEquilibrium(PropertyGroup):
    """The settings and the last result of `Analyse Equilibrium` on an assembly."""

    fixed: EnumProperty(  # type: ignore[valid-type]
        name="Fixed",
        description="Which tiles are held in place (the supports)",
        items=[
            ("RING", "Ring of Cells", "Every tile of the outer ring of grid cells"),
            ("BOUNDARY", "Boundary Tiles", "Every tile with a face on the outline of the assembly"),
            ("RIM", "Rim", "The tiles the assembly stands on: a dome's or vault's springing"),
        ],
        default="RING",
    )
    friction: FloatProperty(  # type: ignore[valid-type]
        name="Friction",
        description="Coulomb friction coefficient of every contact",
        default=0.6,
        min=0.0,
        soft_max=1.5,
        precision=3,
        step=5,
    )
    density: FloatProperty(  # type: ignore[valid-type]
        name="Density",
        description="Density of the tiles (weight = density x volume x 9.81, scene units)",
        default=1.0,
        min=0.0,
        precision=3,
    )
    load: FloatProperty(  # type: ignore[valid-type]
        name="Load on Selected",
        description="A downward force on each selected tile, at its centroid (0: weight only)",
        default=0.0,
        min=0.0,
        precision=3,
    )
    analysed: BoolProperty(name="Analysed")  # type: ignore[valid-type]
    stands: BoolProperty(name="Stands")  # type: ignore[valid-type]
    load_factor: FloatProperty(name="Load factor", precision=4)  # type: ignore[valid-type]
    load_factor_kind: StringProperty(name="Load factor kind")  # type: ignore[valid-type]
    fixed_tiles: IntProperty(name="Fixed tiles")  # type: ignore[valid-type]
    free_tiles: IntProperty(name="Free tiles")  # type: ignore[valid-type]
    loaded_tiles: IntProperty(name="Loaded tiles")  # type: ignore[valid-type]
    contacts: IntProperty(name="Contacts")  # type: ignore[valid-type]
    max_friction_use: FloatProperty(name="Largest friction use", precision=3)  # type: ignore[valid-type]
    mechanism_tiles: IntProperty(name="Mechanism tiles")  # type: ignore[valid-type]
    summary: StringProperty(name="Summary")  # type: ignore[valid-type]
    seconds: FloatProperty(name="Analysis time", unit="TIME_ABSOLUTE")  # type: ignore[valid-type]
    error: StringProperty(name="Error")  # type: ignore[valid-type]


# ----------------------------------------------------------------------------- explore


class TesseraExploreRow(PropertyGroup):
    """One finished trial of a study, as the Explore list shows it."""

    trial: IntProperty(name="Trial")  # type: ignore[valid-type]
    status: StringProperty(name="Status")  # type: ignore[valid-type]
    feasible: BoolProperty(name="Feasible")  # type: ignore[valid-type]
    # The first objective, for the list's order; all of them as text.
    value: FloatProperty(name="Objective", precision=5)  # type: ignore[valid-type]
    values: StringProperty(name="Objectives")  # type: ignore[valid-type]
    params: StringProperty(name="Parameters")  # type: ignore[valid-type]
    # The kernel's recipe of the trial (JSON: {"preset", "params"}), what Apply sets.
    recipe: StringProperty(name="Recipe")  # type: ignore[valid-type]
    error: StringProperty(name="Error")  # type: ignore[valid-type]


class TesseraExplore(PropertyGroup):
    """The study of the Explore panel on an assembly and its results."""

    study: StringProperty(  # type: ignore[valid-type]
        name="Study",
        description="The study file (TOML, docs/explore.md): the family, the goals, the search",
        subtype="FILE_PATH",
    )
    output: StringProperty(  # type: ignore[valid-type]
        name="Output",
        description="Folder of the study's storage and results (study.db, results.csv, best/); "
        "empty: a folder beside the study file named after it",
        subtype="DIR_PATH",
    )
    trials: IntProperty(  # type: ignore[valid-type]
        name="Trials", description="Trials to reach (0: the study's own count)", default=0, min=0, soft_max=500
    )
    workers: IntProperty(  # type: ignore[valid-type]
        name="Workers",
        description="Evaluations at once (1: in Blender's process, using every core)",
        default=1,
        min=1,
        soft_max=16,
    )
    resume: BoolProperty(  # type: ignore[valid-type]
        name="Resume", description="Continue the study stored in the output folder (finished trials are kept)"
    )
    running: BoolProperty(name="Running")  # type: ignore[valid-type]
    finished: IntProperty(name="Finished trials")  # type: ignore[valid-type]
    total: IntProperty(name="Trials in all")  # type: ignore[valid-type]
    preset: StringProperty(name="Study preset")  # type: ignore[valid-type]
    objectives: StringProperty(name="Objectives")  # type: ignore[valid-type]
    summary: StringProperty(name="Summary")  # type: ignore[valid-type]
    error: StringProperty(name="Error")  # type: ignore[valid-type]
    rows: CollectionProperty(type=TesseraExploreRow)  # type: ignore[valid-type]
    index: IntProperty(name="Selected trial", default=0)  # type: ignore[valid-type]


# ----------------------------------------------------------------------------- stress


class TesseraStress(PropertyGroup):
    """The settings and the last result of `Analyse Stress` on an assembly."""

    fixed: EnumProperty(  # type: ignore[valid-type]
        name="Fixed",
        description="Which tiles are held rigid (the frame)",
        items=[
            ("OTHERS", "All Others", "Every tile but the loaded one: one tile in a rigid frame"),
            ("RING", "Ring of Cells", "Every tile of the outer ring of grid cells"),
            ("BOUNDARY", "Boundary Tiles", "Every tile with a face on the outline of the assembly"),
        ],
        default="OTHERS",
    )
    displacement: FloatProperty(  # type: ignore[valid-type]
        name="Push",
        description="Out-of-plane displacement of the loaded tile's top face (the selected tile, "
        "else the one nearest the middle), scene units",
        default=0.001,
        precision=5,
        step=0.01,
    )
    friction: FloatProperty(  # type: ignore[valid-type]
        name="Friction",
        description="Coulomb friction coefficient of every contact (0: frictionless)",
        default=0.0,
        min=0.0,
        soft_max=1.5,
        precision=3,
        step=5,
    )
    tied: BoolProperty(  # type: ignore[valid-type]
        name="Bonded",
        description="Tie every contact (a monolithic block of the same shape) instead of contact",
        default=False,
    )
    material: EnumProperty(  # type: ignore[valid-type]
        name="Material",
        description="Linear elastic material (presets in N, mm, MPa)",
        items=[
            ("PLA", "PLA", "E 3500 MPa, nu 0.36"),
            ("CONCRETE", "Concrete", "E 30000 MPa, nu 0.2"),
            ("ALUMINA", "Alumina", "E 370000 MPa, nu 0.22"),
            ("CUSTOM", "Custom", "Young's modulus and Poisson's ratio below"),
        ],
        default="PLA",
    )
    young: FloatProperty(name="Young's Modulus", default=3500.0, min=1e-9, precision=1)  # type: ignore[valid-type]
    poisson: FloatProperty(name="Poisson's Ratio", default=0.3, min=-0.99, max=0.49, precision=3)  # type: ignore[valid-type]
    size_factor: FloatProperty(  # type: ignore[valid-type]
        name="Mesh Size",
        description="Element size relative to the default (a third of a tile's smallest side)",
        default=1.0,
        min=0.1,
        max=4.0,
        precision=2,
    )
    running: BoolProperty(name="Running")  # type: ignore[valid-type]
    stage: StringProperty(name="Stage")  # type: ignore[valid-type]
    analysed: BoolProperty(name="Analysed")  # type: ignore[valid-type]
    loaded: StringProperty(name="Loaded tile")  # type: ignore[valid-type]
    max_von_mises: FloatProperty(name="Largest von Mises stress", precision=4)  # type: ignore[valid-type]
    reaction: FloatVectorProperty(name="Reaction", size=3, precision=5)  # type: ignore[valid-type]
    nodes: IntProperty(name="Nodes")  # type: ignore[valid-type]
    elements: IntProperty(name="Elements")  # type: ignore[valid-type]
    seconds: FloatProperty(name="Analysis time", unit="TIME_ABSOLUTE")  # type: ignore[valid-type]
    error: StringProperty(name="Error")  # type: ignore[valid-type]
    legend_0: FloatVectorProperty(name="0 %", subtype="COLOR", size=4, min=0, max=1)  # type: ignore[valid-type]
    legend_1: FloatVectorProperty(name="25 %", subtype="COLOR", size=4, min=0, max=1)  # type: ignore[valid-type]
    legend_2: FloatVectorProperty(name="50 %", subtype="COLOR", size=4, min=0, max=1)  # type: ignore[valid-type]
    legend_3: FloatVectorProperty(name="75 %", subtype="COLOR", size=4, min=0, max=1)  # type: ignore[valid-type]
    legend_4: FloatVectorProperty(name="100 %", subtype="COLOR", size=4, min=0, max=1)  # type: ignore[valid-type]


# ----------------------------------------------------------------------------- object


class TesseraObject(PropertyGroup):
    """`Object.tessera`: the recipe of an assembly, or the identity of one of its tiles."""

    role: EnumProperty(  # type: ignore[valid-type]
        name="Role",
        items=[
            ("NONE", "None", "Not a Tessera object"),
            ("ASSEMBLY", "Assembly", "The parametric assembly: parent of the tiles, holds the recipe"),
            ("TILE", "Tile", "One placed tile of an assembly"),
            ("FORCES", "Forces", "The contact forces of an equilibrium analysis, as arrows"),
        ],
        default="NONE",
    )
    source: EnumProperty(  # type: ignore[valid-type]
        name="Source",
        items=[
            ("PRESET", "Preset", "A preset of the kernel"),
            ("CURVES", "Curves", "Control curves sampled from curve objects"),
        ],
        default="PRESET",
        update=_on_recipe_change,
    )
    # The preset's name is the stored truth (a registry that grows or reorders must not
    # change what a saved file shows); `preset_enum` is its selector in the UI.
    preset: StringProperty(name="Preset name", default="hex-quad-hex")  # type: ignore[valid-type]
    preset_enum: EnumProperty(  # type: ignore[valid-type]
        name="Preset",
        description="Which generator of the kernel builds the tiles",
        items=_preset_enum_items,
        get=_get_preset_enum,
        set=_set_preset_enum,
        update=_on_recipe_change,
    )

    grid: IntVectorProperty(  # type: ignore[valid-type]
        name="Grid",
        description="Repeat the fundamental domain nx x ny times",
        size=2,
        default=(1, 1),
        min=1,
        soft_max=16,
        max=1000,
        update=_on_recipe_change,
    )
    clearance: FloatProperty(  # type: ignore[valid-type]
        name="Clearance",
        description="Shrink every tile so neighbours end this far apart (printing clearance, "
        "scene units); 0 keeps the exact, conforming tiles",
        default=0.0,
        min=0.0,
        soft_max=0.1,
        precision=4,
        step=0.1,
        subtype="DISTANCE",
        update=_on_recipe_change,
    )
    placement: EnumProperty(  # type: ignore[valid-type]
        name="Placement",
        description="How the placed tiles share the mesh of their unique shape",
        items=[
            (
                "DUPLICATES",
                "Linked Duplicates",
                "One mesh object per placed tile, sharing its shape's mesh (editable, rigid body ready)",
            ),
            (
                "INSTANCES",
                "Collection Instances",
                "One empty per placed tile instancing its shape's collection (lighter for large grids)",
            ),
        ],
        default="DUPLICATES",
        update=_on_recipe_change,
    )
    colour_by: EnumProperty(  # type: ignore[valid-type]
        name="Colour",
        description="What the per-tile colour (Object Color, used by the Tessera material) shows",
        items=[
            ("TILE", "Tile", "One colour per tile of the domain"),
            ("SHAPE", "Shape", "One colour per congruence class (unique shape)"),
            ("PLACED", "Placed Tile", "One colour per placed tile of the grid"),
        ],
        default="TILE",
        update=_on_colour_change,
    )

    # Curves source: the sampled control curves (JSON: {"domain": [W, H, T], "curves":
    # [[[x, y, z], ...], ...]}), the objects they came from, and the loft options.
    sites_json: StringProperty(name="Sampled curves", options={"HIDDEN"})  # type: ignore[valid-type]
    curve_objects: CollectionProperty(type=TesseraCurveRef)  # type: ignore[valid-type]
    domain_object: PointerProperty(type=bpy.types.Object, name="Domain")  # type: ignore[valid-type]
    tolerance: FloatProperty(  # type: ignore[valid-type]
        name="tolerance",
        description="Largest distance between a Voronoi vertex path and its chord, scene units "
        "(0: 1e-3 times the mean site spacing)",
        default=0.0,
        min=0.0,
        soft_max=0.1,
        precision=6,
        step=0.01,
        update=_on_recipe_change,
    )
    layers: IntProperty(  # type: ignore[valid-type]
        name="layers",
        description="Initial uniform layers",
        default=4,
        min=2,
        max=4096,
        soft_max=64,
        update=_on_recipe_change,
    )
    hermite: BoolProperty(  # type: ignore[valid-type]
        name="Smooth curves",
        description="Join the sampled points by Hermite (Catmull-Rom) curves instead of straight lines",
        default=False,
        update=_on_recipe_change,
    )

    # A curved shell the flat assembly is mapped onto (kernel: tessera.Assembly.shell).
    shell_kind: EnumProperty(  # type: ignore[valid-type]
        name="Shell",
        description="Map the flat assembly onto a curved shell, z along the outward normal",
        items=[
            ("NONE", "Flat", "The flat assembly"),
            ("CYLINDER", "Cylinder", "Around a cylinder about the y axis: an arch or barrel vault, or a full turn"),
            ("SPHERE", "Dome", "A spherical band about the z axis from the rim up to an oculus"),
            ("SADDLE", "Saddle", "A hyperbolic paraboloid over the grid"),
            ("TORUS", "Torus", "A torus about the z axis, closed in both directions"),
            ("SURFACE", "Surface", "The surface of a mesh object through its active UV map: the grid spans the "
             "UV map's bounds (Tile Surface)"),
        ],
        default="NONE",
        update=_on_recipe_change,
    )
    shell_radius: FloatProperty(  # type: ignore[valid-type]
        name="Radius", description="Radius of the mid-surface", default=5.0, min=1e-6,
        subtype="DISTANCE", update=_on_recipe_change,
    )
    shell_full: BoolProperty(  # type: ignore[valid-type]
        name="Full Turn", description="A whole turn, joined across its seam (the grid must fit it)",
        default=False, update=_on_recipe_change,
    )
    shell_angle: FloatProperty(  # type: ignore[valid-type]
        name="Arc", description="The cylinder's arc (0: the arc whose length is the grid's width)",
        default=0.0, min=0.0, max=6.283185307179586, subtype="ANGLE", update=_on_recipe_change,
    )
    shell_length: FloatProperty(  # type: ignore[valid-type]
        name="Length", description="Length along the cylinder's axis (0: the grid's height)",
        default=0.0, min=0.0, subtype="DISTANCE", update=_on_recipe_change,
    )
    shell_rim: FloatProperty(  # type: ignore[valid-type]
        name="Rim", description="Polar angle of the dome's rim, from the pole",
        default=1.0471975511965976, min=1e-3, max=3.141592653589793, subtype="ANGLE", update=_on_recipe_change,
    )
    shell_top: FloatProperty(  # type: ignore[valid-type]
        name="Oculus", description="Polar angle of the dome's oculus (0: the meridian is as long as the grid is high)",
        default=0.0, min=0.0, max=3.141592653589793, subtype="ANGLE", update=_on_recipe_change,
    )
    shell_a: FloatProperty(  # type: ignore[valid-type]
        name="a", description="The saddle's radius of curvature along x at its centre",
        default=10.0, subtype="DISTANCE", update=_on_recipe_change,
    )
    shell_b: FloatProperty(  # type: ignore[valid-type]
        name="b", description="The saddle's radius of curvature along y at its centre",
        default=10.0, subtype="DISTANCE", update=_on_recipe_change,
    )
    shell_major: FloatProperty(  # type: ignore[valid-type]
        name="R", description="Radius of the torus's centre circle", default=5.0, min=1e-6,
        subtype="DISTANCE", update=_on_recipe_change,
    )
    shell_minor: FloatProperty(  # type: ignore[valid-type]
        name="r", description="Radius of the torus's tube", default=1.5, min=1e-6,
        subtype="DISTANCE", update=_on_recipe_change,
    )
    shell_surface: PointerProperty(  # type: ignore[valid-type]
        type=bpy.types.Object, name="Surface", description="The mesh whose surface the tiles follow (its active "
        "UV map places the grid; editing or moving it regenerates the tiles)",
        poll=_is_mesh, update=_on_recipe_change,
    )
    shell_thickness: FloatProperty(  # type: ignore[valid-type]
        name="Thickness", description="Thickness of the shell along the surface's normal (0: the tiles' own "
        "thickness)", default=0.0, min=0.0, subtype="DISTANCE", update=_on_recipe_change,
    )
    shell_closed: EnumProperty(  # type: ignore[valid-type]
        name="Joined", description="Edges of the UV map that are one seam on the surface: the tiles join across it "
        "(a tube or a torus; the grid then wraps)",
        items=[
            ("NONE", "Open", "The surface has a free edge all around"),
            ("X", "U", "The UV map's left and right edges are one seam (a tube around u)"),
            ("Y", "V", "The UV map's bottom and top edges are one seam"),
            ("XY", "U and V", "Both pairs of edges are seams (a torus)"),
        ],
        default="NONE", update=_on_recipe_change,
    )
    shell_tolerance: FloatProperty(  # type: ignore[valid-type]
        name="Shell Tolerance",
        description="Largest distance of a mesh point from the mapped exact tile (0: 1e-3 of the "
        "smallest radius of curvature)",
        default=0.0, min=0.0, soft_max=0.1, precision=5, step=0.01, update=_on_recipe_change,
    )

    # The last build: its report, or why it failed (the tiles then stay as they were).
    error: StringProperty(name="Error")  # type: ignore[valid-type]
    report: PointerProperty(type=TesseraReport)  # type: ignore[valid-type]
    interlock: PointerProperty(type=TesseraInterlock)  # type: ignore[valid-type]
    equilibrium: PointerProperty(type=TesseraEquilibrium)  # type: ignore[valid-type]
    stress: PointerProperty(type=TesseraStress)  # type: ignore[valid-type]
    explore: PointerProperty(type=TesseraExplore)  # type: ignore[valid-type]

    # Tile objects: which tile of the domain, which grid cell, which shape class.
    tile: IntProperty(name="Tile", default=-1)  # type: ignore[valid-type]
    cell: IntVectorProperty(name="Cell", size=2)  # type: ignore[valid-type]
    shape: IntProperty(name="Shape", default=-1)  # type: ignore[valid-type]
    mirrored: BoolProperty(name="Mirrored")  # type: ignore[valid-type]
    # Tile objects, while an interlocking analysis is shown: moved by its witness (with the
    # twist and the rest placement) or held by its frame.
    moving: BoolProperty(name="Moving")  # type: ignore[valid-type]
    held: BoolProperty(name="Fixed")  # type: ignore[valid-type]
    # Tile objects, while a stress analysis is shown: the shared mesh a coloured tile's own
    # copy replaced, and its largest von Mises stress.
    shared_mesh: StringProperty(name="Shared mesh")  # type: ignore[valid-type]
    von_mises: FloatProperty(name="Largest von Mises stress", precision=4)  # type: ignore[valid-type]
    reference: FloatVectorProperty(name="Reference", size=3)  # type: ignore[valid-type]
    velocity: FloatVectorProperty(name="Velocity", size=3)  # type: ignore[valid-type]
    angular: FloatVectorProperty(name="Angular velocity", size=3)  # type: ignore[valid-type]
    # The rest placement as the object's own channels, restored exactly at motion 0.
    rest_location: FloatVectorProperty(name="Rest location", size=3)  # type: ignore[valid-type]
    rest_rotation: FloatVectorProperty(name="Rest rotation", size=3)  # type: ignore[valid-type]
    rest_scale: FloatVectorProperty(name="Rest scale", size=3, default=(1, 1, 1))  # type: ignore[valid-type]

    def preset_params(self) -> PropertyGroup | None:
        """The parameter group of the selected preset (None if it is not registered)."""
        return getattr(self.params, preset_id(self.preset), None)

    def shell_spec(self) -> str | None:
        """The kernel's shell spec of the recipe (`Assembly.shell`), None when flat."""
        kind = self.shell_kind
        if kind == "NONE":
            return None
        deg = math.degrees
        keys: list[str] = []
        if kind == "CYLINDER":
            keys.append(f"radius={decimal_value(self.shell_radius)!r}")
            if self.shell_full:
                keys.append("turn=full")
            elif self.shell_angle > 0.0:
                keys.append(f"angle={deg(self.shell_angle)!r}")
            if self.shell_length > 0.0:
                keys.append(f"length={decimal_value(self.shell_length)!r}")
        elif kind == "SPHERE":
            keys.append(f"radius={decimal_value(self.shell_radius)!r}")
            keys.append(f"angle={deg(self.shell_rim)!r}")
            if self.shell_top > 0.0:
                keys.append(f"top={deg(self.shell_top)!r}")
        elif kind == "SADDLE":
            keys += [f"a={decimal_value(self.shell_a)!r}", f"b={decimal_value(self.shell_b)!r}"]
        elif kind == "TORUS":
            keys += [f"R={decimal_value(self.shell_major)!r}", f"r={decimal_value(self.shell_minor)!r}"]
        else:  # SURFACE: the mesh itself is passed with the spec (surface.surface_arrays)
            if self.shell_thickness > 0.0:
                keys.append(f"thickness={decimal_value(self.shell_thickness)!r}")
            if self.shell_closed != "NONE":
                keys.append(f"closed={self.shell_closed.lower()}")
        if self.shell_tolerance > 0.0:
            keys.append(f"tolerance={decimal_value(self.shell_tolerance)!r}")
        return f"{kind.lower()}:{','.join(keys)}"

    def param_values(self) -> dict[str, float]:
        """The selected preset's parameters as the kernel takes them."""
        group = self.preset_params()
        if group is None:
            return {}
        return {key: decimal_value(getattr(group, key)) for key in param_keys(self.preset)}


_classes = (
    TesseraEvent,
    TesseraReport,
    TesseraInterlock,
    TesseraEquilibrium,
    TesseraExploreRow,
    TesseraExplore,
    TesseraStress,
    TesseraCurveRef,
)


def register() -> None:
    for cls in _classes:
        bpy.utils.register_class(cls)
    _register_preset_groups()
    TesseraObject.__annotations__["params"] = PointerProperty(type=_params_class, name="Parameters")
    bpy.utils.register_class(TesseraObject)
    bpy.types.Object.tessera = PointerProperty(type=TesseraObject, name="Tessera")
    bpy.types.WindowManager.tessera_error = StringProperty(
        name="Tessera error", description="Why the last Tessera operator created nothing"
    )


def unregister() -> None:
    del bpy.types.WindowManager.tessera_error
    del bpy.types.Object.tessera
    bpy.utils.unregister_class(TesseraObject)
    TesseraObject.__annotations__.pop("params", None)
    _unregister_preset_groups()
    for cls in reversed(_classes):
        bpy.utils.unregister_class(cls)
