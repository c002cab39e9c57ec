#!/usr/bin/env python3
"""The README's table of structural verdicts: every tiling preset on a 3 x 3 grid, the outer
ring of grid cells held, friction 0.6, density 1, gravity (0, 0, -9.81): does it interlock,
does it stand under its weight, and the load factors of a unit downward and a unit upward load
on the centre tile (the free tile whose mean vertex is nearest the mean of the free tiles').

    .venv/bin/python scripts/equilibrium_table.py [PRESET...]

prints the Markdown table; tests/python/test_equilibrium.py checks that README.md holds
exactly these rows.
"""

import sys

import numpy as np

import tessera

PRESETS = [
    "hex-quad-hex",
    "pent-quad-pent",
    "scutoid",
    "p4",
    "p4g",
    "hermite",
    "graded",
    "grouped",
    "pa2d",
    "tw2d",
    "pa3d",
    "satin",
]
HEADER = [
    "| preset (3 x 3, ring held) | interlocked | stands under its weight | load factor, unit load down | unit load up | centre tile |",
    "|---|---|---|---|---|---|",
]


def centre_tile(assembly: tessera.Assembly, free: list[str]) -> str:
    means = {name: tile.vertices.mean(axis=0) for name, tile in assembly.placed_tiles() if name in free}
    middle = np.mean(list(means.values()), axis=0)
    return min(free, key=lambda n: float(np.linalg.norm(means[n] - middle)))


def row(preset: str) -> str:
    assembly = tessera.generate(preset, (3, 3))
    lock = assembly.interlock(fixed="ring", single=False)
    weight = assembly.equilibrium(fixed="ring")
    centre = centre_tile(assembly, weight.free)
    factors = []
    for fz in (-1.0, 1.0):
        loaded = assembly.equilibrium(fixed="ring", loads=[(centre, (0.0, 0.0, fz))])
        factors.append(
            {
                "finite": f"{loaded.load_factor:.4g}" if loaded.load_factor is not None else "",
                "unbounded": "unbounded",
                "fails_under_weight": "— (fails under its weight)",
                "no_load": "—",
            }[loaded.load_factor_kind]
        )
    yes = lambda b: "yes" if b else "no"  # noqa: E731
    return f"| {preset} | {yes(lock.interlocked)} | {yes(weight.stands)} | {factors[0]} | {factors[1]} | {centre} |"


def table(presets: list[str]) -> list[str]:
    return HEADER + [row(p) for p in presets]


if __name__ == "__main__":
    for line in table(sys.argv[1:] or PRESETS):
        print(line, flush=True)
    sys.exit(0)
