"""Tessera from Python: build, check, analyse and export, on the files of this folder.

    python examples/script.py [OUTDIR]        # default: a temporary directory

Needs the `tessera` module (README: "Python"). Writes tiles.3mf and weave.obj into OUTDIR
and prints one line per step.
"""

import json
import sys
import tempfile
from pathlib import Path

import tessera

here = Path(__file__).resolve().parent
out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tempfile.mkdtemp(prefix="tessera-example-"))
out.mkdir(parents=True, exist_ok=True)

# A preset, repeated 3 x 3, with its report and an interlocking check.
a = tessera.generate("hex-quad-hex", (3, 3))
report = a.report()
print(f"hex-quad-hex: {report['tile_count']} tiles, valid {report['valid']}, {report['unique_shapes']} shape(s)")
print(f"interlocked with the outer ring fixed: {a.interlock(fixed='ring', single=False).interlocked}")
a.export(str(out / "tiles.3mf"), clearance=0.01)

# The recipe file regenerates its preset.
recipe = json.loads((here / "recipe.json").read_text())
b = tessera.generate(recipe["preset"], **recipe["params"])
print(f"{recipe['preset']} from recipe.json: {b.report()['tile_count']} tiles")

# Every sites file of this folder (curves, a layer stack, skeletons, a weave).
for name in ("curves", "layers", "skeletons", "weave"):
    s = tessera.from_sites(str(here / f"{name}.json"))
    r = s.report()
    print(f"{name}.json: {r['tile_count']} tiles, valid {r['valid']}, {r['unique_shapes']} shape(s)")
tessera.from_sites(str(here / "weave.json")).export(str(out / "weave.obj"))

# Your own blocks: does the lintel on its two piers stand under its weight?
blocks = tessera.Blocks.from_obj(str(here / "blocks.obj"))
print(f"blocks.obj stands: {blocks.equilibrium(fixed=['Ground']).stands}")
print(f"wrote {out / 'tiles.3mf'} and {out / 'weave.obj'}")
