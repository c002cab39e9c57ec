"""Benchmark: time from a property change to the regenerated assembly in Blender.

    TESSERA_VENV=.venv .venv/bin/python tests/blender/bench_regenerate.py [--repeat N]

Installs the extension zip (scripts/build_addon.sh, or $TESSERA_ADDON_ZIP) like the tests,
adds hex-quad-hex, then changes `thickness` back and forth and reports the median of each
step (and the best total): kernel (tessera.generate), analysis (report, shape classes), transfer (numpy arrays
into the mesh datablocks through foreach_set), objects (tile objects, report, colours), and
depsgraph (Blender evaluating the changed scene: view_layer.update()). Cases: the 8 x 8
grid of the default 4 x 4 domain (1024 placed tiles) as linked duplicates and as collection
instances, one 8 x 8 domain (n = 8, rows = 8, 64 tiles), and a 6 x 2 grid on a dome (the
Shell setting: a sphere band of radius 5.5, rim at 80 degrees, shell tolerance 0.02; kernel =
the flat tiles and their map onto the shell).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import blender_env  # noqa: E402

STEPS = ["kernel", "analysis", "transfer", "objects", "depsgraph"]


def measure(bpy, root, repeat: int) -> dict[str, float]:
    import importlib

    assembly = importlib.import_module(f"{blender_env.MODULE}.assembly")
    group = root.tessera.preset_params()
    samples: dict[str, list[float]] = {k: [] for k in [*STEPS, "total"]}
    for i in range(repeat):
        start = time.perf_counter()
        group.thickness = 1.0 + 0.25 * ((i % 2) + 1)  # the update callback rebuilds
        built = time.perf_counter()
        bpy.context.view_layer.update()
        end = time.perf_counter()
        if root.tessera.error:
            raise RuntimeError(root.tessera.error)
        t = dict(assembly.last_timings)
        t["depsgraph"] = end - built
        t["total"] = end - start
        for key in samples:
            samples[key].append(t[key])
    result = {k: statistics.median(v) * 1000.0 for k, v in samples.items()}
    result["best"] = min(samples["total"]) * 1000.0
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=9)
    args = parser.parse_args()
    blender_env.user_resources()
    bpy = blender_env.install(blender_env.addon_zip())
    import tessera

    import math

    dome = {"shell_tolerance": 0.02, "shell_radius": 5.5, "shell_rim": math.radians(80), "shell_kind": "SPHERE"}
    cases = [
        ("grid 8x8 of 4x4, duplicates", {}, (8, 8), "DUPLICATES", {}),
        ("grid 8x8 of 4x4, instances", {}, (8, 8), "INSTANCES", {}),
        ("domain 8x8, duplicates", {"n": 8, "rows": 8}, (1, 1), "DUPLICATES", {}),
        ("dome 6x2 of 4x4, duplicates", {}, (6, 2), "DUPLICATES", dome),
    ]
    print(f"tessera {tessera.__version__}, Blender {bpy.app.version_string}, median of {args.repeat} (ms)")
    print(f"{'case':32s}" + "".join(f"{k:>10s}" for k in [*STEPS, "total", "best"]))
    for label, params, grid, placement, shell in cases:
        bpy.ops.wm.read_homefile(use_empty=True)
        bpy.ops.object.tessera_add_preset(preset="hex-quad-hex")
        root = bpy.context.active_object
        for key, value in params.items():
            setattr(root.tessera.preset_params(), key, value)
        root.tessera.placement = placement
        root.tessera.grid = grid
        for key, value in shell.items():
            setattr(root.tessera, key, value)
        if root.tessera.error:
            raise RuntimeError(root.tessera.error)
        bpy.context.view_layer.update()
        result = measure(bpy, root, args.repeat)
        objects = len(root.children)
        row = "".join(f"{result[k]:10.1f}" for k in [*STEPS, "total", "best"])
        print(f"{label:32s}{row}   ({objects} objects)")


if __name__ == "__main__":
    main()
