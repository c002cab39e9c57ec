"""One evaluation of a study: build the design, run the analyses its goals need, return the
metrics. A plain function of plain data, so a process pool or a Dask worker runs it as is;
it never raises (a failed design is a result with its error)."""

from __future__ import annotations

import math
import os
import time
import traceback
from typing import Any

import tessera


def _centre(assembly: tessera.Assembly, fixed: Any) -> str:
    from tessera import fem

    surfaces, target, _ = fem.select(assembly, "centre", fixed)
    return surfaces[target]["name"]


def evaluate(task: dict[str, Any]) -> dict[str, Any]:
    """Evaluate one trial. `task`: `preset` (name) and `params`, or `sites` (JSON text);
    `grid`; `analyses` (subset of {"interlock", "equilibrium", "thickness"}); `analysis` (fixed, single,
    friction, density, gravity, loads, lateral, strength); `threads`. Returns `ok`, `metrics`,
    `recipe`, `error`, `error_type`, `seconds` (wall), `kernel_seconds` (inside tessera),
    `pid`."""
    start = time.perf_counter()
    out: dict[str, Any] = {"ok": False, "metrics": {}, "recipe": None, "error": "", "error_type": "", "pid": os.getpid()}
    kernel = 0.0
    threads = task.get("threads")
    try:
        t = time.perf_counter()
        if task.get("preset") is not None:
            assembly = tessera.generate(task["preset"], tuple(task["grid"]), threads=threads, **task["params"])
            out["recipe"] = assembly.recipe
        else:
            assembly = tessera.from_sites(task["sites"], grid=tuple(task["grid"]), threads=threads)
            out["recipe"] = None
        report = assembly.report()
        kernel += time.perf_counter() - t
        volumes = [t.volume for t in assembly.tiles]
        mean = sum(volumes) / len(volumes)
        m = out["metrics"]
        m["tiles"] = len(volumes)
        m["placed"] = report["instances"]
        m["unique_shapes"] = report["unique_shapes"]
        m["triangles"] = report["triangles"]
        m["volume_spread"] = (max(volumes) - min(volumes)) / mean if mean > 0 else math.inf
        m["min_tile_volume"] = min(volumes)
        m["max_tile_volume"] = max(volumes)
        if "thickness" in task["analyses"]:
            t = time.perf_counter()
            walls = assembly.wall_thickness(threads=threads)
            kernel += time.perf_counter() - t
            m["wall_thickness"] = min(w["p01"] for w in walls)
            m["min_wall"] = min(w["min"] for w in walls)
        a = task["analysis"]
        fixed = a["fixed"]
        if "interlock" in task["analyses"]:
            t = time.perf_counter()
            r = assembly.interlock(fixed=fixed, single=a["single"], threads=threads)
            kernel += time.perf_counter() - t
            m["interlocked"] = 1.0 if r.interlocked else 0.0
            m["sliding_margin"] = r.sliding_margin
            m["max_opening"] = r.max_opening
            m["sliding_modes"] = r.sliding_modes
            m["free_tiles"] = len(r.free)
        if "equilibrium" in task["analyses"]:
            t = time.perf_counter()
            loads = []
            for tile, force, point in a["loads"]:
                name = _centre(assembly, fixed) if tile in ("centre", "center") else tile
                loads.append((name, tuple(force)) if point is None else (name, tuple(force), tuple(point)))
            kw: dict[str, Any] = {"fixed": fixed, "friction": a["friction"], "density": a["density"]}
            if a["gravity"] is not None:
                kw["gravity"] = tuple(a["gravity"])
            if loads:
                kw["loads"] = loads
            if a["lateral"] is not None:
                kw["lateral"] = a["lateral"]
            if a.get("strength") is not None:
                kw["strength"] = a["strength"]
            e = assembly.equilibrium(threads=threads, **kw)
            kernel += time.perf_counter() - t
            m["stands"] = 1.0 if e.stands else 0.0
            kind = e.load_factor_kind
            m["load_factor"] = (
                math.inf if kind == "unbounded" else 0.0 if kind == "fails_under_weight" else float(e.load_factor or 0.0)
            )
            m["load_factor_kind"] = kind
            if "free_tiles" not in m:
                m["free_tiles"] = len(e.free)
        out["ok"] = True
    except Exception as e:  # a design that fails is a result, not a crash of the study
        out["error"] = str(e) or type(e).__name__
        out["error_type"] = type(e).__name__
        if not isinstance(e, tessera.TesseraError):
            out["error"] += "\n" + traceback.format_exc(limit=4)
    out["seconds"] = time.perf_counter() - start
    out["kernel_seconds"] = kernel
    return out
