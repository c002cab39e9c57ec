"""Benchmark: the Analyse Interlocking operator in Blender against the bare module call.

    TESSERA_VENV=.venv .venv/bin/python tests/blender/bench_interlock.py [--repeat N]

Installs the extension zip (scripts/build_addon.sh, or $TESSERA_ADDON_ZIP) like the tests,
adds hex-quad-hex (default 4 x 4 domain, 16 tiles) on an 8 x 8 grid (1024 placed tiles) and
runs `object.tessera_interlock` with the ring and with the boundary frame; reports the
median operator time (kernel analysis plus marking and colouring the tiles), the kernel's
share as the add-on measured it, and `tessera.Assembly.interlock` called directly.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import blender_env  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--grid", type=int, default=8)
    args = parser.parse_args()
    blender_env.user_resources()
    bpy = blender_env.install(blender_env.addon_zip())
    import tessera

    n = args.grid
    print(f"tessera {tessera.__version__}, Blender {bpy.app.version_string}, hex-quad-hex {n}x{n}, "
          f"median of {args.repeat} (ms)")
    print(f"{'frame':10s}{'operator':>10s}{'analysis':>10s}{'module':>10s}  verdict")
    for frame in ("RING", "BOUNDARY"):
        bpy.ops.wm.read_homefile(use_empty=True)
        bpy.ops.object.tessera_add_preset(preset="hex-quad-hex")
        root = bpy.context.active_object
        root.tessera.grid = (n, n)
        root.tessera.interlock.fixed = frame
        operator, analysis, module = [], [], []
        for _ in range(args.repeat):
            start = time.perf_counter()
            if bpy.ops.object.tessera_interlock() != {"FINISHED"}:
                raise RuntimeError(root.tessera.interlock.error)
            operator.append(time.perf_counter() - start)
            analysis.append(root.tessera.interlock.seconds)
        kernel = tessera.generate("hex-quad-hex", (n, n))
        for _ in range(args.repeat):
            start = time.perf_counter()
            result = kernel.interlock(fixed=frame.lower())
            module.append(time.perf_counter() - start)
        state = root.tessera.interlock
        verdict = "interlocked" if state.interlocked else f"not interlocked, {state.moving_tiles} moving"
        row = "".join(f"{statistics.median(v) * 1000:10.0f}" for v in (operator, analysis, module))
        print(f"{frame.lower():10s}{row}  {verdict}, {state.free_tiles} free of {len(root.children)} "
              f"(module: {'interlocked' if result.interlocked else 'not interlocked'})")


if __name__ == "__main__":
    main()
