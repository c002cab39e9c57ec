"""Render every preset of the kernel in Blender to docs/gallery/<preset>.png.

    TESSERA_VENV=.venv .venv/bin/python docs/gallery/render.py [--samples 24] [--size 480x320]

Headless (bpy as a module), Cycles on the CPU. The extension zip is installed like the tests
do (scripts/build_addon.sh, or $TESSERA_ADDON_ZIP); every preset is added through the
add-on's operator with its default parameters, repeated so that at least a dozen tiles
show, and the tiles are pulled apart in x and y (an exploded view) so the interfaces
between them, where the topology changes, are visible. Colours: one per placed tile (the
add-on's Object Color material, Colour: Placed Tile).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1] / "tests" / "blender"))

import blender_env  # noqa: E402

# How far each tile moves away from the assembly's centre, relative to its own offset.
EXPLODE = 0.4
MIN_TILES = 12


def setup_render(bpy, samples: int, size: tuple[int, int]) -> None:
    scene = bpy.context.scene
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = samples
    scene.cycles.use_denoising = True  # OpenImageDenoise; Cycles skips it where it is missing
    scene.cycles.max_bounces = 4
    scene.render.resolution_x, scene.render.resolution_y = size
    scene.render.resolution_percentage = 100
    scene.render.image_settings.file_format = "PNG"
    scene.render.image_settings.color_mode = "RGB"
    scene.render.image_settings.compression = 90
    scene.view_settings.view_transform = "Standard"
    world = bpy.data.worlds.new("Gallery") if scene.world is None else scene.world
    scene.world = world
    world.color = (0.8, 0.83, 0.88)
    if world.node_tree is not None:
        bg = world.node_tree.nodes.get("Background")
        if bg is not None:
            bg.inputs["Color"].default_value = (0.7, 0.76, 0.85, 1.0)
            bg.inputs["Strength"].default_value = 0.8


def explode(bpy, root) -> None:
    """Pull the tiles apart in x and y around the assembly's centre."""
    from mathutils import Vector

    bpy.context.view_layer.update()  # world matrices of the tiles the grid just added
    tiles = [c for c in root.children if c.tessera.role == "TILE"]
    centres = {}
    for ob in tiles:
        corners = [ob.matrix_world @ Vector(c) for c in ob.bound_box]
        centres[ob.name] = sum(corners, Vector()) / 8.0
    middle = sum(centres.values(), Vector()) / len(centres)
    for ob in tiles:
        offset = centres[ob.name] - middle
        offset.z = 0.0
        ob.location += offset * EXPLODE


def frame(bpy, root) -> None:
    """Camera, sun and a floor around the (exploded) assembly."""
    from mathutils import Vector

    bpy.context.view_layer.update()
    points = [
        ob.matrix_world @ Vector(c) for ob in root.children if ob.tessera.role == "TILE" for c in ob.bound_box
    ]
    lo = Vector(min(p[i] for p in points) for i in range(3))
    hi = Vector(max(p[i] for p in points) for i in range(3))
    centre = (lo + hi) / 2.0
    radius = (hi - lo).length / 2.0
    scene = bpy.context.scene

    cam_data = bpy.data.cameras.new("Camera")
    cam_data.lens = 50.0
    cam = bpy.data.objects.new("Camera", cam_data)
    scene.collection.objects.link(cam)
    direction = Vector((0.7, -1.3, 1.1)).normalized()
    aspect = scene.render.resolution_x / scene.render.resolution_y
    half_angle = min(cam_data.angle_x, cam_data.angle_y if aspect > 1 else cam_data.angle_x) / 2.0
    distance = radius / math.sin(half_angle) * 0.8
    cam.location = centre + direction * distance
    cam.rotation_euler = (-direction).to_track_quat("-Z", "Y").to_euler()
    cam_data.clip_end = distance * 4
    scene.camera = cam

    sun_data = bpy.data.lights.new("Sun", "SUN")
    sun_data.energy = 2.5
    sun_data.angle = math.radians(4.0)
    sun = bpy.data.objects.new("Sun", sun_data)
    sun.rotation_euler = (math.radians(40), math.radians(15), math.radians(30))
    scene.collection.objects.link(sun)

    floor_mesh = bpy.data.meshes.new("Floor")
    s = radius * 8
    floor_mesh.from_pydata([(-s, -s, 0), (s, -s, 0), (s, s, 0), (-s, s, 0)], [], [(0, 1, 2, 3)])
    floor = bpy.data.objects.new("Floor", floor_mesh)
    floor.location = (centre.x, centre.y, lo.z - 1e-3)
    mat = bpy.data.materials.new("Floor")
    mat.diffuse_color = (0.9, 0.9, 0.9, 1.0)
    if mat.node_tree is None:
        mat.use_nodes = True
    bsdf = next(n for n in mat.node_tree.nodes if n.type == "BSDF_PRINCIPLED")
    bsdf.inputs["Base Color"].default_value = (0.6, 0.6, 0.62, 1.0)
    bsdf.inputs["Roughness"].default_value = 0.8
    floor_mesh.materials.append(mat)
    scene.collection.objects.link(floor)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=24)
    parser.add_argument("--size", default="480x320")
    parser.add_argument("--only", nargs="*", help="preset names (default: every preset)")
    args = parser.parse_args()
    size = tuple(int(v) for v in args.size.split("x"))

    blender_env.user_resources()
    bpy = blender_env.install(blender_env.addon_zip())
    import tessera

    for spec in tessera.presets():
        if args.only and spec.name not in args.only:
            continue
        start = time.perf_counter()
        bpy.ops.wm.read_homefile(use_empty=True)
        setup_render(bpy, args.samples, size)
        assert bpy.ops.object.tessera_add_preset(preset=spec.name) == {"FINISHED"}
        root = bpy.context.active_object
        count = root.tessera.report.tile_count
        n = min(3, max(1, math.ceil(math.sqrt(MIN_TILES / count))))
        root.tessera.grid = (n, n)
        root.tessera.colour_by = "PLACED"
        if root.tessera.error:
            raise RuntimeError(f"{spec.name}: {root.tessera.error}")
        explode(bpy, root)
        frame(bpy, root)
        path = HERE / f"{spec.name}.png"
        bpy.context.scene.render.filepath = str(path)
        bpy.ops.render.render(write_still=True)
        seconds = time.perf_counter() - start
        print(f"{spec.name}: {root.tessera.report.instances} tiles -> {path} ({seconds:.1f} s)")


if __name__ == "__main__":
    main()
