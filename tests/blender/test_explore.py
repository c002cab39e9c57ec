"""The Explore panel in Blender: the extension brings optuna with it, a study runs from the
panel's operator on the active assembly and lists its trials best first, Apply rebuilds the
assembly as the chosen trial's design (the kernel's tiles for that recipe), a background run
stops when cancelled and resumes, and a bad study or a design that fails leaves the scene as
it was with the message."""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import blender_env
import bpy
import pytest
from scene_checks import add_preset, tiles

import tessera

TOY = """
[study]
name = "toy"
sampler = "tpe"
trials = 8
seed = 3
batch = 4

[design]
preset = "graded"

[design.set]
rows = 4
n = 2

[design.vary]
shift_max = [0.1, 0.6]

[[objectives]]
name = "closeness"
expr = "-(shift_max - 0.37)**2"
"""


def study_file(tmp_path: Path, text: str = TOY) -> Path:
    path = tmp_path / "toy.toml"
    path.write_text(text)
    return path


def test_the_extension_brings_optuna_with_it() -> None:
    site = Path(os.environ["BLENDER_USER_RESOURCES"]) / "extensions" / ".local" / "lib"
    found = {p.name.split("-")[0].lower() for p in site.glob("python3.*/site-packages/*.dist-info")}
    # Installed by Blender from the wheels bundled in the zip, not from this venv.
    assert {"optuna", "sqlalchemy", "alembic", "cmaes", "tqdm", "tessera"} <= found, sorted(found)
    assert "numpy" not in found, "numpy is Blender's own"


def test_a_study_lists_its_trials_best_first_and_apply_builds_the_chosen_design(scene, tmp_path: Path) -> None:
    root = add_preset("graded")
    state = root.tessera.explore
    state.study = str(study_file(tmp_path))
    state.output = str(tmp_path / "out")
    assert bpy.ops.object.tessera_explore() == {"FINISHED"}, state.error
    assert len(state.rows) == 8 and state.preset == "graded"
    values = [r.value for r in state.rows]
    assert values == sorted(values, reverse=True)
    # The same study from Python gives the same trials (one entry point).
    import tessera.explore as tx

    direct = tx.run(tx.Study.load(state.study), tmp_path / "direct", plot=False)
    assert state.rows[0].trial == direct.best[0].number
    assert abs(state.rows[0].value - direct.best[0].values[0]) < 1e-6  # Blender floats
    assert (tmp_path / "out" / "results.csv").exists()

    # Apply the third best: the assembly becomes that design, as the kernel builds it.
    state.index = 2
    row = state.rows[2]
    recipe = json.loads(row.recipe)
    assert bpy.ops.object.tessera_explore_apply() == {"FINISHED"}, state.error
    props = root.tessera
    assert props.preset == "graded"
    params = props.param_values()
    assert abs(params["shift_max"] - recipe["params"]["shift_max"]) < 1e-6
    assert params["rows"] == 4 and params["n"] == 2
    kernel = tessera.generate("graded", tuple(props.grid), **params)
    assert len(tiles(root)) == len(kernel.instances()) == 8
    assert not props.error


def test_a_background_study_stops_when_cancelled_and_resumes(scene, tmp_path: Path) -> None:
    root = add_preset("graded")
    state = root.tessera.explore
    state.study = str(study_file(tmp_path))
    state.output = str(tmp_path / "out")
    module = sys.modules[f"{blender_env.MODULE}.explore"]
    job = module.Job(root)
    job.cancel()  # before its first batch: nothing runs
    job.start().wait()
    assert job.error is None and job.result.stopped and len(job.result.trials) == 0
    # A stopped study is kept: running it again without Resume is refused, with Resume it
    # continues.
    job = module.Job(root)
    job.start().wait()
    assert module.finish(root, job) is not None and "Resume" in state.error or "resume" in state.error
    state.resume = True
    job = module.Job(root)
    job.start().wait()
    assert module.finish(root, job) is None
    assert len(state.rows) == 8
    # Resume with more trials: the 8 are kept, 4 more run.
    state.trials = 12
    job = module.Job(root).start()
    job.wait()
    assert module.finish(root, job) is None
    assert len(state.rows) == 12 and job.result.evaluated == 4
    # A file saved while a study ran keeps `running`; what decides is the job table, so Run
    # Study stays available.
    state.running = True
    assert root.name not in module.jobs
    assert bpy.ops.object.tessera_explore.poll()


def test_a_bad_study_or_a_failing_design_leaves_the_scene_as_it_was(scene, tmp_path: Path) -> None:
    root = add_preset("graded")
    before = {ob.name for ob in tiles(root)}
    state = root.tessera.explore
    state.study = str(study_file(tmp_path, TOY.replace("shift_max = [0.1, 0.6]", "shift_max = [0.1, 1.6]")))
    state.output = str(tmp_path / "bad")
    with pytest.raises(RuntimeError, match="outside"):  # the operator's report
        bpy.ops.object.tessera_explore()
    assert "design.vary.shift_max.high" in state.error and "outside" in state.error
    assert not (tmp_path / "bad" / "study.db").exists()

    # A trial whose design the kernel refuses (odd rows): Apply changes nothing.
    state.study = str(study_file(tmp_path))
    state.output = str(tmp_path / "good")
    assert bpy.ops.object.tessera_explore() == {"FINISHED"}
    params_before = root.tessera.param_values()
    row = state.rows[0]
    row.recipe = json.dumps({"preset": "graded", "params": {**json.loads(row.recipe)["params"], "rows": 3}})
    state.index = 0
    with pytest.raises(RuntimeError):
        bpy.ops.object.tessera_explore_apply()
    assert state.error
    assert root.tessera.param_values() == params_before
    assert {ob.name for ob in tiles(root)} == before
