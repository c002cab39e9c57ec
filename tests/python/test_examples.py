"""examples/ through the Python module: every sites file, the recipe and the blocks, and the
script that uses them all (README: Quick start)."""

import json
import subprocess
import sys
from pathlib import Path

import tessera

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def test_every_sites_file_builds_a_valid_assembly() -> None:
    for name in ("curves", "layers", "skeletons", "weave"):
        report = tessera.from_sites(str(EXAMPLES / f"{name}.json")).report()
        assert report["valid"], name
    assert tessera.from_sites(str(EXAMPLES / "layers.json")).report()["unique_shapes"] == 1


def test_the_recipe_regenerates_its_preset() -> None:
    recipe = json.loads((EXAMPLES / "recipe.json").read_text())
    a = tessera.generate(recipe["preset"], **recipe["params"])
    assert a.recipe["preset"] == recipe["preset"]
    assert a.report()["valid"]


def test_the_blocks_stand() -> None:
    blocks = tessera.Blocks.from_obj(str(EXAMPLES / "blocks.obj"))
    assert blocks.equilibrium(fixed=["Ground"]).stands


def test_the_script_runs(tmp_path: Path) -> None:
    done = subprocess.run(
        [sys.executable, str(EXAMPLES / "script.py"), str(tmp_path)], capture_output=True, text=True, timeout=600
    )
    assert done.returncode == 0, done.stderr
    assert "blocks.obj stands: True" in done.stdout, done.stdout
    assert (tmp_path / "tiles.3mf").stat().st_size > 0
    assert (tmp_path / "weave.obj").read_text().startswith("#")
