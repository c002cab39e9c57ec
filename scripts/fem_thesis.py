#!/usr/bin/env python3
"""The thesis's finite element experiments (3.7, 4.3.3, table 4.1) with gmsh and CalculiX:
run by hand (a few minutes), results in docs/fem.md.

    .venv/bin/python scripts/fem_thesis.py [--size-factor F] [--json OUT.json]

Per preset: the tile nearest the middle of the assembly is free, every other tile is held
rigid (its frame), the contacts are frictionless (as the thesis's), PLA, and the free tile's
top face is pushed up (out of plane) by delta = 1e-3 times the thickness. Each case runs
twice: interlocked (frictionless contact with the frame) and bonded (the same tile tied to
the same frame: the monolithic limit of the same geometry). Printed per case: the stiffness
R/delta, the free tile's largest and mean von Mises stress, and how the contact forces split
between the x and y directions (the thesis: the hexagonal loft carries the load in one
direction, the pentagonal in both).
"""

from __future__ import annotations

import argparse
import json
import resource
import time

import numpy as np

import tessera
from tessera import fem

CASES = [
    # (preset, grid, params)
    ("hex-quad-hex", (1, 1), {}),
    ("pent-quad-pent", (3, 3), {}),
    ("pa2d", (3, 3), {}),
    ("tw2d", (1, 1), {}),
    ("pa3d", (3, 3), {}),
    ("abeille-flat", (1, 1), {"n": 3}),
]


def loaded(result: fem.Result) -> fem.TileResult:
    return next(t for t in result.tiles if t.name == result.loaded)


def split(result: fem.Result) -> tuple[float, float]:
    """Shares of the loaded tile's horizontal contact force magnitudes along x and y."""
    tile = loaded(result)
    fx = sum(abs(c["force"][0]) for c in tile.contacts)
    fy = sum(abs(c["force"][1]) for c in tile.contacts)
    total = fx + fy
    return (fx / total, fy / total) if total > 0 else (0.0, 0.0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--size-factor", type=float, default=1.0, help="element size x this (default 1)")
    parser.add_argument("--json", help="write every figure here")
    parser.add_argument("--only", help="comma-separated preset names")
    parser.add_argument(
        "--frame",
        choices=["others", "ring"],
        default="others",
        help="others: one free tile in a rigid frame (default); ring: the thesis's set-up, the outer "
        "ring of a 3 x 3 grid held (abeille-flat: its 7 x 7 vault, the border held), every tile inside free",
    )
    args = parser.parse_args()
    rows = []
    wanted = set(args.only.split(",")) if args.only else None
    for name, grid, params in CASES:
        if wanted and name not in wanted:
            continue
        fixed = args.frame
        if args.frame == "ring":
            if name == "abeille-flat":
                params, fixed = {"n": 7}, "boundary"
            else:
                grid = (3, 3)
        assembly = tessera.generate(name, grid, **params)
        thickness = assembly.domain[2]
        delta = 1e-3 * thickness
        surfaces = assembly.surfaces(fixed=[])
        size = fem.default_size(surfaces) * args.size_factor
        row = {"preset": name, "grid": list(grid), "params": params, "delta": delta, "size": size,
               "frame": fixed}
        for mode in ("interlocked", "bonded"):
            t0 = time.perf_counter()
            result = fem.analyse(
                assembly,
                fixed=fixed,
                load=fem.Load("centre", displacement=(0.0, 0.0, delta)),
                friction=0.0,
                tied=mode == "bonded",
                material="pla",
                size=size,
            )
            wall = time.perf_counter() - t0
            tile = loaded(result)
            entry = {
                "tile": tile.name,
                "stiffness": result.reaction[2] / delta,
                "max_von_mises": tile.max_von_mises,
                "mean_von_mises": tile.mean_von_mises,
                "max_displacement": tile.max_displacement,
                "nodes": result.nodes,
                "elements": result.elements,
                "mesh_seconds": result.mesh_seconds,
                "solve_seconds": result.solver["seconds"],
                "wall_seconds": wall,
                "elements_per_second": result.elements / wall,
            }
            if mode == "interlocked":
                entry["x_share"], entry["y_share"] = split(result)
                entry["free_tiles"] = len(result.tiles)
                entry["neighbours_loaded"] = sum(
                    1 for c in tile.contacts if np.linalg.norm(c["force"]) > 0.05 * abs(result.reaction[2])
                )
            row[mode] = entry
            print(f"{name:15s} {mode:11s} {tile.name:12s} k={entry['stiffness']:.4g} "
                  f"vm max {tile.max_von_mises:.4g} mean {tile.mean_von_mises:.4g} "
                  f"{result.elements} el {wall:.1f} s", flush=True)
        rows.append(row)
    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0
    print(f"\npeak memory of a child process (gmsh or CalculiX): {peak:.0f} MB")
    print("\n| preset | free tile | k interlocked / bonded | max vM interlocked / bonded | mean vM "
          "interlocked / bonded | x / y share | neighbours loaded | elements | wall s |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        i, b = r["interlocked"], r["bonded"]
        print(f"| {r['preset']} | {i['tile']} | {i['stiffness']:.3g} / {b['stiffness']:.3g} "
              f"({i['stiffness'] / b['stiffness']:.2f}) | {i['max_von_mises']:.3g} / {b['max_von_mises']:.3g} "
              f"| {i['mean_von_mises']:.3g} / {b['mean_von_mises']:.3g} "
              f"({i['mean_von_mises'] / b['mean_von_mises']:.2f}) | {i['x_share']:.2f} / {i['y_share']:.2f} "
              f"| {i['neighbours_loaded']} | {i['elements']} | {i['wall_seconds']:.0f} + {b['wall_seconds']:.0f} |")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"rows": rows, "peak_child_mb": peak}, f, indent=2)


if __name__ == "__main__":
    main()
