"""A Tessera assembly in the scene: the recipe on an empty, its tiles as linked duplicates.

Layout of one assembly (all of it in one collection named after the assembly):

- the *assembly* object, an empty holding `Object.tessera` (the recipe, report, error);
  moving it moves the whole assembly;
- one mesh datablock per unique shape (congruence class of the kernel), and one more for
  the mirror image of a class when some of its members are mirrored;
- one object per placed tile (`tile_<i>` or `tile_<i>_<gx>_<gy>`, the kernel's export
  names), parented to the assembly, sharing its class's mesh, placed by the class member's
  rigid motion plus the grid translation.

Mirrored members get the mirrored mesh and a proper rotation (determinant +1) instead of a
negative-scale object: rigid body physics (Bullet), modifiers and many exporters mishandle
negative scale, and every object matrix then is a rigid motion.

Rebuilding runs in two steps: `build_plan` computes everything in memory (kernel call,
report, shape classes, arrays); only when it succeeded does `apply_plan` touch the scene,
refilling the existing mesh datablocks and reusing the existing tile objects in place. A
failed build changes nothing but the assembly's `error` text.
"""

from __future__ import annotations

import json
import time
from collections.abc import Iterator
from contextlib import contextmanager
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import bpy
import numpy as np
import numpy.typing as npt
from mathutils import Matrix

from . import scene, surface, transfer
from .scene import decimal_value

# The material every tile mesh uses: base colour from the object's colour (Object Info).
MATERIAL_NAME = "Tessera Tile"

Progress = Callable[[float], object]


@dataclass
class Placement:
    """One tile object of the plan."""

    name: str
    tile: int
    cell: tuple[int, int]
    shape: int
    mesh: tuple[int, bool]
    matrix: Matrix


@dataclass
class Plan:
    """A build done in memory, ready to be put into the scene."""

    assembly: Any
    report: dict[str, Any]
    # (unique shape, mirrored) -> (vertices, triangles, feature edges) of the kernel's prototype
    meshes: dict[tuple[int, bool], tuple[npt.NDArray[np.float64], npt.NDArray[np.uint32], npt.NDArray[np.uint32]]]
    placements: list[Placement] = field(default_factory=list)
    shape_of: list[int] = field(default_factory=list)
    seconds: float = 0.0
    timings: dict[str, float] = field(default_factory=dict)
    # The assembly mapped onto the recipe's shell (`tessera.Shell`), None when flat: what the
    # tiles show, what the analyses and the exporters use.
    shell: Any = None
    # The fingerprint of the surface a Surface shell was built on (`surface.digest`).
    surface_digest: str | None = None

    def shown(self) -> Any:
        """What the tiles in the scene are: the shell when there is one, else the assembly."""
        return self.shell if self.shell is not None else self.assembly


# ----------------------------------------------------------------------------- kernel


def kernel_call(props: Any, progress: Progress | None = None) -> Any:
    """The `tessera.Assembly` of a recipe (`Object.tessera`), grid included."""
    import tessera

    grid = (int(props.grid[0]), int(props.grid[1]))
    if props.source == "CURVES":
        if not props.sites_json:
            raise tessera.InputError("this assembly has no sampled curves: use Update from Curves")
        data = json.loads(props.sites_json)
        curves = [np.asarray(c, dtype=np.float64) for c in data["curves"]]
        return tessera.from_curves(
            curves,
            tuple(data["domain"]),
            grid=grid,
            tolerance=decimal_value(props.tolerance) if props.tolerance > 0.0 else None,
            layers=int(props.layers),
            interpolation="hermite" if props.hermite else "linear",
            progress=progress,
        )
    return tessera.generate(props.preset, grid, progress=progress, **props.param_values())


def build_plan(props: Any, progress: Progress | None = None) -> Plan:
    """Everything the scene needs, computed in memory; raises `tessera.TesseraError` (or an
    `InputError` of the add-on's own checks) without touching the scene.

    Meshes and placements are the kernel's placement plan (`Assembly.scene()`): one centred
    mesh per unique shape and one for its mirror image (the kernel's convention: reflected in
    the local plane z = 0), each tile placed by a proper rigid motion."""
    start = time.perf_counter()
    import tessera

    assembly = kernel_call(props, progress)
    gap = decimal_value(props.clearance) if props.clearance > 0.0 else 0.0
    spec = props.shell_spec()
    shell = None
    surface_digest = None
    if spec is not None:
        if gap > 0.0:
            raise tessera.InputError(
                "a shell's tiles are not shrunk for printing yet: set Clearance to 0 (see docs/shells.md)"
            )
        keys: dict[str, Any] = {}
        if props.shell_kind == "SURFACE":
            try:
                keys = surface.surface_arrays(props)
            except surface.SurfaceInputError as e:
                raise tessera.InputError(str(e)) from None
            surface_digest = surface.digest(keys)
        shell = assembly.shell(spec, progress=progress, **keys)
    kernel_done = time.perf_counter()
    report = assembly.report()
    if shell is not None:
        report["shell"] = shell.report()
        plan_scene = shell.scene()
    else:
        plan_scene = assembly.scene(clearance=gap)
    if gap > 0.0:
        report["clearance"] = gap
    prototypes = plan_scene.prototypes
    meshes: dict[tuple[int, bool], tuple[npt.NDArray[np.float64], npt.NDArray[np.uint32], npt.NDArray[np.uint32]]] = {}
    placements = []
    for p in plan_scene.placements:
        key = (p.shape, bool(p.mirror))
        if key not in meshes:
            proto = prototypes[p.shape]
            vertices, triangles = (
                (proto.mirrored_vertices, proto.mirrored_triangles) if p.mirror else (proto.vertices, proto.triangles)
            )
            meshes[key] = (vertices, triangles, proto.edges)
        placements.append(Placement(p.name, p.tile, tuple(p.cell), p.shape, key, Matrix(p.matrix.tolist())))
    end = time.perf_counter()
    return Plan(
        assembly=assembly,
        report=report,
        meshes=meshes,
        placements=placements,
        shape_of=[p.shape for p in plan_scene.placements] if shell is not None else list(assembly.shape_of()),
        seconds=end - start,
        timings={"kernel": kernel_done - start, "analysis": end - kernel_done},
        shell=shell,
        surface_digest=surface_digest,
    )


# ----------------------------------------------------------------------------- scene


def tile_material() -> bpy.types.Material:
    """The shared tile material: Principled BSDF coloured by each tile object's colour."""
    mat = bpy.data.materials.get(MATERIAL_NAME)
    if mat is not None and mat.get("tessera"):
        return mat
    mat = bpy.data.materials.new(MATERIAL_NAME)
    mat["tessera"] = True
    if mat.node_tree is None:  # Blender < 5.0 makes node trees only on request
        mat.use_nodes = True
    tree = mat.node_tree
    bsdf = next(n for n in tree.nodes if n.type == "BSDF_PRINCIPLED")
    bsdf.inputs["Roughness"].default_value = 0.45
    # The object's colour; for a collection instance, the instancing tile's colour.
    colour = tree.nodes.new("ShaderNodeAttribute")
    colour.attribute_type = "INSTANCER"
    colour.attribute_name = "color"
    colour.location = (bsdf.location.x - 250, bsdf.location.y)
    tree.links.new(colour.outputs["Color"], bsdf.inputs["Base Color"])
    mat.diffuse_color = (0.8, 0.8, 0.8, 1.0)
    return mat


def _mesh_name(root: bpy.types.Object, shape: int, mirror: bool) -> str:
    return f"{root.name}.shape_{shape}" + (".mirror" if mirror else "")


# Seconds spent by the last build in each step: kernel (the kernel's call), analysis (report
# and shape classes), transfer (arrays into meshes), objects (finding the existing tiles,
# placing the tile objects, report, colours).
last_timings: dict[str, float] = {}


def tile_mesh(ob: bpy.types.Object) -> bpy.types.Mesh | None:
    """The mesh a tile object shows: its own data, or its instanced prototype's."""
    if ob.type == "MESH":
        return ob.data
    coll = ob.instance_collection
    if coll is not None and len(coll.objects) and coll.objects[0].type == "MESH":
        return coll.objects[0].data
    return None


def apply_plan(root: bpy.types.Object, plan: Plan) -> None:
    """Put `plan` into the scene under the assembly `root`, reusing its meshes and tiles."""
    with _working():
        _apply_plan(root, plan)
    _attempted[root.session_uid] = _plans[root.session_uid][0]


def _apply_plan(root: bpy.types.Object, plan: Plan) -> None:
    start = time.perf_counter()
    props = root.tessera
    instancing = props.placement == "INSTANCES"
    collection = root.users_collection[0] if root.users_collection else bpy.context.scene.collection
    # One pass over the existing tiles (every RNA read costs): what they show, their keys.
    # An object's type cannot change: switching placement replaces the tile objects.
    want_type = "EMPTY" if instancing else "MESH"
    by_key: dict[tuple[int, int, int], bpy.types.Object] = {}
    dropped: list[bpy.types.Object] = []
    old_meshes: list[bpy.types.Mesh] = []
    old_prototypes: list[bpy.types.Collection] = []
    for ob in root.children:
        tp = ob.tessera
        if tp.role != "TILE":
            continue
        kind = ob.type
        if kind == "EMPTY":
            coll = ob.instance_collection
            if coll is not None and coll not in old_prototypes:
                old_prototypes.append(coll)
                me = tile_mesh(ob)
                if me is not None and me not in old_meshes:
                    old_meshes.append(me)
        elif kind == "MESH":
            me = ob.data
            if me not in old_meshes:
                old_meshes.append(me)
        if kind == want_type:
            cell = tp.cell
            by_key[(tp.tile, cell[0], cell[1])] = ob
        else:
            dropped.append(ob)
    for me in old_meshes:
        me.name = f"{me.name}~"  # free the final names for the renaming below
    for coll in old_prototypes:
        coll.name = f"{coll.name}~"

    material = tile_material()
    scanned = time.perf_counter()
    target: dict[tuple[int, bool], bpy.types.ID] = {}
    spare = list(old_meshes)
    spare_prototypes = list(old_prototypes)
    for key in sorted(plan.meshes):
        vertices, triangles, edges = plan.meshes[key]
        name = _mesh_name(root, key[0], key[1])
        me = spare.pop(0) if spare else bpy.data.meshes.new(name)
        me.name = name
        transfer.fill_mesh(me, vertices, triangles, edges)
        if me.materials.get(material.name) is None:
            me.materials.clear()
            me.materials.append(material)
        target[key] = _prototype(root, name, me, spare_prototypes) if instancing else me
    transferred = time.perf_counter()

    colour_by = props.colour_by
    prefix = f"{root.name}."
    for number, p in enumerate(plan.placements):
        ob = by_key.pop((p.tile, p.cell[0], p.cell[1]), None)
        shown = target[p.mesh]
        tp = None
        if ob is None:
            ob = bpy.data.objects.new(f"{root.name}.{p.name}", None if instancing else shown)
            if instancing:
                ob.instance_type = "COLLECTION"
                ob.instance_collection = shown
                ob.empty_display_size = 0.1
            collection.objects.link(ob)
            ob.parent = root
            tp = ob.tessera
            tp.role = "TILE"
            tp.tile = p.tile
            tp.cell = p.cell
        else:
            if instancing:
                if ob.instance_collection != shown:
                    ob.instance_collection = shown
            elif ob.data != shown:
                ob.data = shown
            if not ob.name.startswith(prefix + p.name):
                ob.name = prefix + p.name
        # Writes only where something changed: every write tags the object for the depsgraph.
        if ob.matrix_basis != p.matrix:
            ob.matrix_basis = p.matrix
        tp = tp or ob.tessera
        if tp.shape != p.shape or tp.mirrored != p.mesh[1]:
            tp.shape = p.shape
            tp.mirrored = p.mesh[1]
        colour = scene.tile_colour(scene.colour_index(colour_by, p.tile, p.shape, number))
        if tuple(ob.color) != colour:
            ob.color = colour
    for ob in [*by_key.values(), *dropped]:
        bpy.data.objects.remove(ob)
    for coll in spare_prototypes:
        for proto in list(coll.objects):
            bpy.data.objects.remove(proto)
        bpy.data.collections.remove(coll)
    for me in spare:
        if me.users == 0:
            bpy.data.meshes.remove(me)

    props.report.fill(plan.report, plan.seconds)
    props.error = ""
    scene.forget_analysis(root)
    _remember(root, plan)
    last_timings.clear()
    last_timings.update(plan.timings)
    last_timings["transfer"] = transferred - scanned
    last_timings["objects"] = (scanned - start) + (time.perf_counter() - transferred)


def _prototype(
    root: bpy.types.Object, name: str, mesh: bpy.types.Mesh, spare: list[bpy.types.Collection]
) -> bpy.types.Collection:
    """The instance collection showing `mesh`: one object at the origin, in a collection
    that is not linked to the scene (instancers keep it alive and show it)."""
    coll = spare.pop(0) if spare else bpy.data.collections.new(name)
    coll.name = name
    proto = coll.objects[0] if len(coll.objects) else None
    if proto is None or proto.type != "MESH":
        proto = bpy.data.objects.new(name, mesh)
        coll.objects.link(proto)
        proto.tessera.role = "NONE"
    if proto.data != mesh:
        proto.data = mesh
    proto.name = name
    coll["tessera_prototype"] = root.name
    return coll


# The last plan of each assembly (by the object's session id), for export without a rebuild.
_plans: dict[int, tuple[str, Plan]] = {}


def recipe_key(props: Any, surface_digest: str | None = None) -> str:
    """A string that changes whenever the recipe of `props` does (`surface_digest`: the
    surface's fingerprint when the caller has just read it)."""
    return json.dumps(
        [
            props.source,
            props.preset,
            props.param_values() if props.source == "PRESET" else props.sites_json,
            list(props.grid),
            props.clearance,
            props.tolerance,
            props.layers,
            props.hermite,
            props.shell_spec(),
            (surface_digest or surface.fingerprint(props)) if props.shell_kind == "SURFACE" else None,
        ],
        sort_keys=True,
    )


# The recipe key of each assembly's last build attempt, successful or not.
_attempted: dict[int, str] = {}


def _remember(root: bpy.types.Object, plan: Plan) -> None:
    # The key of what the plan was built from (the surface as it was read for the build).
    _plans[root.session_uid] = (recipe_key(root.tessera, plan.surface_digest), plan)


def shows(root: bpy.types.Object, plan: Plan) -> bool:
    """Whether the tiles `root` shows are still those of `plan` (no rebuild since)."""
    cached = _plans.get(root.session_uid)
    return cached is not None and cached[1] is plan


def is_current(root: bpy.types.Object) -> bool:
    """Whether the last build (or failed attempt) of `root` was of its present recipe."""
    return _attempted.get(root.session_uid) == recipe_key(root.tessera)


def current_plan(root: bpy.types.Object, progress: Progress | None = None) -> Plan:
    """The plan of the tiles the assembly shows: the cached last build when it matches the
    recipe, or when the recipe's last build failed (the scene still shows the old tiles);
    otherwise a new build."""
    cached = _plans.get(root.session_uid)
    if cached is not None and (cached[0] == recipe_key(root.tessera) or root.tessera.error):
        return cached[1]
    plan = build_plan(root.tessera, progress)
    _remember(root, plan)
    return plan


# ----------------------------------------------------------------------------- rebuilding


def rebuild(root: bpy.types.Object) -> BaseException | None:
    """Regenerate the assembly `root` from its recipe. On failure the scene stays as it was,
    the message goes to `root.tessera.error` and the error is returned; None on success."""
    import tessera

    try:
        with _working(), scene.ProgressBar() as progress:
            _attempted[root.session_uid] = recipe_key(root.tessera)
            plan = build_plan(root.tessera, progress)
    except tessera.TesseraError as e:
        root.tessera.error = scene.error_text(e)
        return e
    except Exception as e:  # a bug of the add-on: report it, never break the scene
        traceback.print_exc()
        root.tessera.error = scene.error_text(e)
        return e
    apply_plan(root, plan)
    return None


_rebuilding = False
# Builds and scene updates of the add-on under way: reading a surface asks Blender for the
# evaluated depsgraph, which may run the depsgraph handlers from inside the build.
_busy = 0


@contextmanager
def _working() -> Iterator[None]:
    global _busy
    _busy += 1
    try:
        yield
    finally:
        _busy -= 1


def is_rebuilding() -> bool:
    """Whether a build of the add-on is under way (its property writes and depsgraph
    updates fire no rebuilds)."""
    return _rebuilding or _busy > 0


def regenerate_from_property(ob: bpy.types.Object) -> None:
    """Update callback of the recipe properties: rebuild the assembly now (no operator
    calls; the scene is changed only after a successful build)."""
    global _rebuilding
    if _rebuilding or ob.tessera.role != "ASSEMBLY":
        return
    _rebuilding = True
    try:
        rebuild(ob)
    finally:
        _rebuilding = False


def apply_recipe(root: bpy.types.Object, preset: str, params: dict[str, float]) -> None:
    """Set the assembly's source to `preset` with `params` (a kernel recipe, e.g. a study
    trial's) and rebuild once. The build runs in memory first: on failure every property is
    put back and the scene is as it was (the kernel's error is raised)."""
    from . import properties

    global _rebuilding
    props = root.tessera
    group = getattr(props.params, properties.preset_id(preset), None)
    if group is None:
        import tessera

        raise tessera.UnknownPresetError(f"unknown preset {preset!r} (this add-on has {properties.preset_names()})")
    keys = properties.param_keys(preset)
    before = (props.source, props.preset, {k: getattr(group, k) for k in keys})
    _rebuilding = True
    try:
        props.source = "PRESET"
        props.preset = preset
        for k, v in params.items():
            if k in keys:
                current = getattr(group, k)
                setattr(group, k, int(round(v)) if isinstance(current, int) else float(v))
        with scene.ProgressBar() as progress:
            plan = build_plan(props, progress)
    except BaseException:
        props.source, props.preset = before[0], before[1]
        for k, v in before[2].items():
            setattr(group, k, v)
        raise
    finally:
        _rebuilding = False
    props.error = ""
    apply_plan(root, plan)


def create(
    context: bpy.types.Context,
    name: str,
    setup: Callable[[Any], None],
    at_origin: bool = False,
) -> bpy.types.Object:
    """A new assembly at the 3D cursor (at the world origin with `at_origin`, where a
    Surface shell's coordinates are read from): `setup(props)` fills the recipe on a scratch
    property group first, the build runs in memory, and only a successful build creates the
    collection, the assembly object and its tiles. Raises the build's error otherwise."""
    global _rebuilding
    # The recipe is filled on a detached object (not linked to any scene) so that the update
    # callbacks cannot fire a build for every property set.
    _rebuilding = True
    root = bpy.data.objects.new(name, None)
    try:
        setup(root.tessera)
        with scene.ProgressBar() as progress:
            plan = build_plan(root.tessera, progress)
    except BaseException:
        bpy.data.objects.remove(root)
        raise
    finally:
        _rebuilding = False

    collection = bpy.data.collections.new(name)
    context.scene.collection.children.link(collection)
    collection.objects.link(root)
    root.name = collection.name
    if not at_origin:
        root.location = context.scene.cursor.location
    w, h, _ = plan.assembly.domain
    root.empty_display_type = "PLAIN_AXES"
    root.empty_display_size = 0.25 * min(w, h)
    root.tessera.role = "ASSEMBLY"
    apply_plan(root, plan)
    for ob in context.view_layer.objects:
        ob.select_set(False)
    root.select_set(True)
    context.view_layer.objects.active = root
    return root
