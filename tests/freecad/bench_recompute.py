"""Benchmark: where the recompute of a 4x4 hex-quad-hex assembly goes (kernel vs Part).

Run: HOME=$(mktemp -d) freecadcmd tests/freecad/bench_recompute.py -M target/freecad/Mod/Tessera
Prints the median of REPEAT runs of each stage, and two ways of building Part solids that the
workbench does not use, for comparison: every tile built (no instancing), and the triangle
shell of a tile made into a solid with removeSplitter (what Mesh -> Part does).
"""

import statistics
import time

import FreeCAD as App
import Part

import tessera
from tessera_wb import feature, solid

REPEAT = 5
PRESET, GRID = "hex-quad-hex", (4, 4)


def median_time(fn, repeat=REPEAT):
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def row(label, seconds):
    print(f"  {label:<58} {seconds * 1000:9.1f} ms")


doc = App.newDocument("bench")
obj = feature.make_preset(doc, PRESET)
obj.GridX, obj.GridY = GRID
doc.recompute()
assembly = tessera.generate(PRESET, GRID)
tiles = assembly.tiles
print(f"{PRESET} {GRID[0]}x{GRID[1]}: {len(tiles)} tiles per domain, {len(obj.Shape.Solids)} solids, "
      f"{assembly.triangle_count} triangles per domain, {sum(len(s.Faces) for s in obj.Shape.Solids[:len(tiles)])} "
      f"faces per domain, median of {REPEAT}")


def recompute():
    obj.Proxy._cache().clear()  # the cold path: nothing reused from the last recompute
    obj.touch()
    doc.recompute()


total = median_time(recompute)
kernel = median_time(lambda: tessera.generate(PRESET))


def classes():
    a = tessera.generate(PRESET)
    a.report()


report = median_time(classes) - kernel
part = median_time(lambda: feature.build_shape(assembly, 0.0))
row("doc.recompute() (everything)", total)
row("kernel: tessera.generate", kernel)
row("kernel: report + shape classes", report)
row("Part: build_shape (1 prototype solid + 255 placed copies)", part)
row("rest (property writes, Shape assignment)", total - kernel - report - part)


def grid_change():
    obj.GridX = 3 if obj.GridX == 4 else 4
    doc.recompute()


row("doc.recompute() after a grid change (domain solids reused)", median_time(grid_change))


def large_grid():
    obj.GridX = obj.GridY = 8 if obj.GridX != 8 else 7
    doc.recompute()


large = median_time(large_grid, 3)
row(f"doc.recompute() to an 8x8 / 7x7 grid ({len(feature.outline_segments(obj))} outline segments)", large)
outline = median_time(lambda: feature.outline_segments(obj), 3)
row(f"outline segments placed for the 3D view, from {len(obj.FeatureEdges)} stored points", outline)
obj.GridX, obj.GridY = GRID
doc.recompute()

one = median_time(lambda: solid.tile_solid(tiles[0].vertices, tiles[0].triangles, tiles[0].neighbors, 0))
row("Part: one tile solid (merged faces, checked by Part.Shell)", one)


def every_tile():
    for i, t in enumerate(tiles):
        solid.tile_solid(t.vertices, t.triangles, t.neighbors, i)


row("alternative: every tile of the domain built (no instancing)", median_time(every_tile, 1))


def mesh_to_part():
    t = tiles[0]
    topo = ([App.Vector(*p) for p in t.vertices.tolist()], [tuple(f) for f in t.triangles.tolist()])
    shape = Part.Shape()
    shape.makeShapeFromMesh(topo, 1e-7)
    s = Part.Solid(Part.Shell(shape.Faces))
    s = s.removeSplitter()
    assert s.isValid()
    return s


ref = mesh_to_part()
row(f"alternative: one tile via makeShapeFromMesh + removeSplitter ({len(ref.Faces)} faces)",
    median_time(mesh_to_part, 3))
App.closeDocument(doc.Name)

import os  # noqa: E402

os._exit(0)
