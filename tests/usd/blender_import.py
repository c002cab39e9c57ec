"""Run inside a Python with bpy: import each USD file given on the command line with
Blender's own importer and print one JSON line per file with what Blender made of it (tile
meshes after instancing, their volumes and vertex centroids in Blender's metres).

Usage: python blender_import.py OUT.json FILE.usd[a|c]...
"""

from __future__ import annotations

import json
import sys

import bpy  # first: it makes Blender's bundled modules (bmesh) importable
import bmesh  # noqa: E402


def evaluate(path: str) -> dict:
    bpy.ops.wm.read_factory_settings(use_empty=True)
    result = bpy.ops.wm.usd_import(filepath=path)
    depsgraph = bpy.context.evaluated_depsgraph_get()
    meshes = 0
    volume = 0.0
    centroids = []
    for instance in depsgraph.object_instances:
        obj = instance.object
        if obj.type != "MESH":
            continue
        bm = bmesh.new()
        bm.from_mesh(obj.data)
        matrix = instance.matrix_world
        bm.transform(matrix)
        det = matrix.to_3x3().determinant()
        # A mirroring matrix reverses the winding; Blender draws such instances flipped back.
        tile_volume = bm.calc_volume(signed=True) * (1.0 if det > 0 else -1.0)
        n = len(bm.verts)
        centroid = [sum(v.co[k] for v in bm.verts) / n for k in range(3)] if n else [0.0, 0.0, 0.0]
        bm.free()
        meshes += 1
        volume += tile_volume
        centroids.append(centroid)
    return {
        "path": path,
        "result": sorted(result),
        "meshes": meshes,
        "volume": volume,
        "centroids": centroids,
    }


def main() -> None:
    out, paths = sys.argv[1], sys.argv[2:]
    with open(out, "w") as f:
        for path in paths:
            f.write(json.dumps(evaluate(path)) + "\n")


if __name__ == "__main__":
    main()
