"""Design exploration from Blender: run a study (`tessera.explore.run`, the same entry point as
`python -m tessera.explore`) in a background thread with progress and cancel, list its
trials by their first objective, and apply a trial's recipe to the active assembly.

The study runs in Blender's process (`workers = 1`: one evaluation at a time, the kernel on
every core) or a local process pool. Nothing of the scene is touched while it runs; the list
is filled when it ends. Apply builds the trial's design in memory first and changes the
assembly only when that succeeds (one undo step).
"""

from __future__ import annotations

import json
import math
import threading
import time
from pathlib import Path
from typing import Any

import bpy

from . import assembly, properties, scene


def output_folder(state: Any) -> Path:
    """The study's output folder: `output`, or `<study folder>/<study stem>-results`."""
    if state.output:
        return Path(bpy.path.abspath(state.output))
    study = Path(bpy.path.abspath(state.study))
    return study.with_name(study.stem + "-results")


class Job:
    """One study in a background thread: `start()`, then `poll()` from the main thread until
    it returns True; `cancel()` stops it before its next batch of trials."""

    def __init__(self, root: bpy.types.Object) -> None:
        import tessera.explore as tx  # a named StudyError when optuna is missing

        state = root.tessera.explore
        self.root_name = root.name
        if not state.study:
            raise tx.StudyError("", "choose a study file (TOML: docs/explore.md)")
        self.study = tx.Study.load(bpy.path.abspath(state.study))
        if self.study.sampler in ("sobol", "halton", "lhs"):
            try:
                import scipy.stats  # noqa: F401
            except ImportError:
                raise tx.StudyError(
                    "study.sampler",
                    f"{self.study.sampler} needs scipy, which Blender's Python does not have: use tpe, "
                    "random, grid, cmaes or nsga2 here, or run the study with python -m tessera.explore",
                ) from None
        self.output = output_folder(state)
        self.trials = state.trials or None
        self.workers = state.workers
        self.resume = state.resume
        self.finished = 0
        self.total = self.trials or self.study.trials
        self.stopping = False
        self.result: Any = None
        self.error: BaseException | None = None
        self.started = time.perf_counter()
        self.thread = threading.Thread(target=self._work, daemon=True)

    def _work(self) -> None:
        import tessera.explore as tx

        try:
            self.result = tx.run(
                self.study,
                self.output,
                workers=self.workers,
                trials=self.trials,
                resume=self.resume,
                progress=self._progress,
                plot=False,
                stop=lambda: self.stopping,
            )
        except BaseException as e:  # noqa: BLE001 - handed to the main thread
            self.error = e

    def _progress(self, finished: int, total: int) -> None:
        self.finished, self.total = finished, total

    def start(self) -> Job:
        self.thread.start()
        return self

    def poll(self) -> bool:
        return not self.thread.is_alive()

    def cancel(self) -> None:
        self.stopping = True

    def wait(self) -> None:
        self.thread.join()


#: The running study per assembly (by object name): one at a time each.
jobs: dict[str, Job] = {}


def _fmt(v: float) -> str:
    return "inf" if v == math.inf else f"{v:.6g}"


def show(root: bpy.types.Object, result: Any) -> None:
    """Fill the Explore list of `root` with `result`'s trials, best first by the first
    objective (feasible ones before the others, failed ones last)."""
    state = root.tessera.explore
    study = result.study
    state.rows.clear()
    sign = 1.0 if study.objectives[0].direction == "maximize" else -1.0

    def order(t: Any) -> tuple:
        if t.status != "complete" or t.values is None:
            return (2, 0.0, t.number)
        return (0 if t.feasible else 1, -sign * t.values[0], t.number)

    for t in sorted(result.trials, key=order):
        row = state.rows.add()
        row.trial = t.number
        row.status = t.status
        row.feasible = t.feasible
        if t.values:
            v = t.values[0]
            row.value = max(min(v, properties.FLOAT_LIMIT), -properties.FLOAT_LIMIT)
            row.values = ", ".join(f"{o.name} {_fmt(x)}" for o, x in zip(study.objectives, t.values))
        row.params = ", ".join(f"{k} {_fmt(v)}" for k, v in t.params.items())
        row.recipe = json.dumps(t.recipe) if t.recipe else ""
        row.error = t.error.splitlines()[0] if t.error else ""
    state.index = 0
    state.preset = study.preset or ""
    state.objectives = ", ".join(f"{o.name} ({o.direction})" for o in study.objectives)
    state.finished = len(result.trials)
    state.total = len(result.trials)
    state.summary = (
        f"{len(result.trials)} trials, {result.evaluated} evaluated in {result.seconds:.1f} s"
        + (" (stopped: resume to continue)" if result.stopped else "")
    )


def finish(root: bpy.types.Object, job: Job) -> BaseException | None:
    """Show a finished job's result (or its error) on `root`."""
    state = root.tessera.explore
    state.running = False
    if job.error is not None:
        state.error = scene.error_text(job.error)
        return job.error
    state.error = ""
    show(root, job.result)
    return None


def run(root: bpy.types.Object) -> BaseException | None:
    """Run `root`'s study in this thread (scripts, background mode) and show it."""
    state = root.tessera.explore
    state.error = ""
    try:
        job = Job(root)
    except Exception as e:  # bad study: named, nothing ran
        state.error = scene.error_text(e)
        return e
    job._work()
    return finish(root, job)


def apply(root: bpy.types.Object, index: int) -> None:
    """Set the assembly's preset and parameters to the trial at `index` of its list and
    rebuild; on failure nothing changes (raises the kernel's error)."""
    import tessera

    state = root.tessera.explore
    if not 0 <= index < len(state.rows):
        raise tessera.InputError("no trial selected: run a study first")
    row = state.rows[index]
    if not row.recipe:
        raise tessera.InputError(
            f"trial {row.trial} has no preset recipe ({row.status}"
            + (f": {row.error}" if row.error else "")
            + "); a sites-template study's designs are files in its best/ folder"
        )
    recipe = json.loads(row.recipe)
    assembly.apply_recipe(root, recipe["preset"], recipe["params"])
