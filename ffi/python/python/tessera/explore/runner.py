"""Running a study: optuna asks, a process pool or a Dask cluster evaluates, optuna is told.

Determinism. Trials are asked in batches of `study.batch` (a number of the study, not of the
workers): trial `n` is asked when every trial of the earlier batches is finished and the
earlier trials of its own batch are asked, with a sampler seeded by (seed, n). Results are
told in trial order. So the same study gives the same trials, parameters and values with 1
worker, N workers or a Dask cluster, and a resumed study continues as if never stopped.

Resumption. Everything lives in OUTDIR/study.db (optuna's SQLite storage, one transaction
per change). A killed run leaves the trials of its last batch RUNNING; `resume=True`
evaluates exactly those again (their parameters are stored) and every trial not yet asked,
never a finished one (complete or failed).
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import sys
import time
import warnings
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .evaluate import evaluate
from .study import FIXED_POINTS, METRICS, Study, StudyError

STUDY_ATTR = "tessera:fingerprint"
RECORD = "tessera"  # the trial's user attribute with its metrics, recipe, error and times


def _optuna():
    try:
        import optuna
    except ImportError:
        raise StudyError(
            "", "tessera.explore needs optuna (and scipy for sobol/halton/lhs): pip install 'tessera[explore]'"
        ) from None
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    warnings.filterwarnings("ignore", category=optuna.exceptions.ExperimentalWarning)
    return optuna


def _distributions(optuna, study: Study) -> dict[str, Any]:
    d = optuna.distributions
    out = {}
    for v in study.variables:
        if v.values is not None:
            out[v.name] = d.CategoricalDistribution(list(v.values))
        elif v.integer:
            out[v.name] = d.IntDistribution(int(v.low), int(v.high), log=v.log, step=int(v.step or 1))
        else:
            out[v.name] = d.FloatDistribution(v.low, v.high, log=v.log, step=v.step)
    return out


def _constraints(trial) -> Sequence[float]:
    return trial.user_attrs.get("constraints", [])


def _sampler(optuna, study: Study, n: int):
    seed = (study.seed * 1_000_003 + n) % 2**32
    s = optuna.samplers
    constraints = _constraints if study.constraints else None
    if study.sampler == "tpe":
        return s.TPESampler(seed=seed, multivariate=True, constraints_func=constraints)
    if study.sampler == "cmaes":
        return s.CmaEsSampler(seed=seed, popsize=study.population)
    if study.sampler == "nsga2":
        return s.NSGAIISampler(seed=seed, population_size=study.population, constraints_func=constraints)
    return s.RandomSampler(seed=seed)


@dataclass
class Trial:
    """One evaluation, as the results table has it."""

    number: int
    status: str  # "complete" | "fail"
    params: dict[str, float]
    values: list[float] | None
    metrics: dict[str, Any]
    feasible: bool
    error: str
    seconds: float
    kernel_seconds: float
    recipe: Any
    pid: int | None = None

    def row(self, study: Study, metrics: list[str]) -> dict[str, Any]:
        r: dict[str, Any] = {"trial": self.number, "status": self.status, "feasible": int(self.feasible)}
        for i, o in enumerate(study.objectives):
            r[o.name] = "" if self.values is None else self.values[i]
        for v in study.variables:
            r[v.name] = self.params.get(v.name, "")
        for m in metrics:
            r[m] = self.metrics.get(m, "")
        r["error"] = self.error
        r["seconds"] = round(self.seconds, 6)
        r["kernel_seconds"] = round(self.kernel_seconds, 6)
        r["recipe"] = json.dumps(self.recipe, sort_keys=True) if self.recipe is not None else ""
        return r


@dataclass
class Result:
    """What a study found: every trial (in trial order), the best ones, where the files are,
    and how fast it went."""

    study: Study
    trials: list[Trial]
    best: list[Trial]
    outdir: Path
    evaluated: int  # evaluations this run made (not those of an earlier, resumed run)
    seconds: float  # wall time of this run
    workers: str
    stopped: bool = False  # `stop` ended it before all trials ran
    files: dict[str, str] = field(default_factory=dict)

    @property
    def evaluations_per_second(self) -> float:
        return self.evaluated / self.seconds if self.seconds > 0 else 0.0

    def summary(self) -> str:
        done = sum(t.status == "complete" for t in self.trials)
        failed = sum(t.status == "fail" for t in self.trials)
        lines = [
            f"study {self.study.name}: {len(self.trials)} trials ({done} complete, {failed} failed), "
            f"{self.evaluated} evaluated in {self.seconds:.2f} s on {self.workers} "
            f"({self.evaluations_per_second:.2f} evaluations/s)"
        ]
        for t in self.best:
            vals = ", ".join(f"{o.name} = {_fmt(v)}" for o, v in zip(self.study.objectives, t.values or []))
            params = ", ".join(f"{k} = {_fmt(v)}" for k, v in t.params.items())
            lines.append(f"best: trial {t.number}: {vals} at {params}")
        if not self.best:
            lines.append("no feasible trial")
        for k, v in self.files.items():
            lines.append(f"{k}: {v}")
        return "\n".join(lines)


def _fmt(v: Any) -> str:
    return f"{v:.6g}" if isinstance(v, float) else str(v)


def _dominates(a: list[float], b: list[float], signs: list[float]) -> bool:
    better = False
    for x, y, s in zip(a, b, signs):
        if s * x < s * y:
            return False
        if s * x > s * y:
            better = True
    return better


def best_trials(study: Study, trials: list[Trial], keep: int = 3) -> list[Trial]:
    """The `keep` best feasible trials for one objective (ties by trial number); the Pareto
    front (in trial order) for several. A design sampled twice counts once (its first trial)."""
    ok, seen = [], set()
    for t in trials:
        key = tuple(sorted(t.params.items()))
        if t.status == "complete" and t.feasible and t.values is not None and key not in seen:
            seen.add(key)
            ok.append(t)
    signs = [1.0 if d == "maximize" else -1.0 for d in study.directions]
    if len(signs) == 1:
        return sorted(ok, key=lambda t: (-signs[0] * t.values[0], t.number))[:keep]
    return [t for t in ok if not any(_dominates(o.values, t.values, signs) for o in ok if o is not t)]


class _Executor:
    def __init__(self, workers: int | None, dask: Any, threads: int | None) -> None:
        self._pool = None
        self._client = None
        self._own_client = False
        cores = os.cpu_count() or 1
        if dask is not None:
            try:
                from distributed import Client
            except ImportError:
                raise StudyError("", "--dask needs dask.distributed: pip install 'tessera[dask]'") from None
            if isinstance(dask, str):
                self._client = Client(dask, timeout="20s")
                self._own_client = True
            else:
                self._client = dask
            n = len(self._client.scheduler_info().get("workers", {}))
            self.label = f"Dask {getattr(self._client.scheduler, 'address', dask)} ({n} workers)"
            self.threads = threads or 1
        else:
            workers = workers or 1
            if workers < 1:
                raise StudyError("", f"workers must be >= 1, got {workers}")
            self.workers = workers
            self.threads = threads or max(1, cores // workers)
            if workers > 1:
                import multiprocessing

                # spawn: a fork of a process running the kernel's thread pool is not safe.
                self._pool = ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn"))
            self.label = f"{workers} local worker{'s' if workers > 1 else ''}"

    def map(self, tasks: list[dict[str, Any]]) -> list[dict[str, Any]]:
        for t in tasks:
            t["threads"] = self.threads
        if self._client is not None:
            futures = self._client.map(evaluate, tasks, pure=False)
            return self._client.gather(futures)
        if self._pool is not None:
            from concurrent.futures.process import BrokenProcessPool

            try:
                return list(self._pool.map(evaluate, tasks))
            except BrokenProcessPool:
                # A worker died (a crash, the out-of-memory killer): run the batch again one
                # task at a time in fresh pools, so that only the trial that kills its worker
                # fails, with that reason.
                out = []
                for t in tasks:
                    self._restart()
                    try:
                        out.append(self._pool.submit(evaluate, t).result())
                    except BrokenProcessPool:
                        out.append(
                            {
                                "ok": False,
                                "metrics": {},
                                "recipe": None,
                                "error": "the worker process died evaluating this design (a crash or out of memory)",
                                "error_type": "WorkerDied",
                                "pid": None,
                                "seconds": 0.0,
                                "kernel_seconds": 0.0,
                            }
                        )
                self._restart()
                return out
        return [evaluate(t) for t in tasks]

    def _restart(self) -> None:
        import multiprocessing

        if self._pool is not None:
            self._pool.shutdown(wait=False, cancel_futures=True)
        self._pool = ProcessPoolExecutor(self.workers, mp_context=multiprocessing.get_context("spawn"))

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(cancel_futures=True)
        if self._own_client and self._client is not None:
            self._client.close()


def _task(study: Study, values: dict[str, float]) -> dict[str, Any]:
    task: dict[str, Any] = {
        "grid": list(study.grid),
        "analyses": sorted(study.analyses),
        "analysis": {
            "fixed": study.fixed_tiles,
            "single": study.single,
            "friction": study.friction,
            "density": study.density,
            "gravity": study.gravity,
            "loads": study.loads,
            "lateral": study.lateral,
            "strength": study.strength,
        },
    }
    if study.preset is not None:
        task["preset"] = study.preset
        task["params"] = study.params(values)
    else:
        task["preset"] = None
        task["sites"] = json.dumps(study.fill(values))
    return task


def _goals(study: Study, values: dict[str, float], result: dict[str, Any]) -> tuple[list[float], list[float]]:
    names: dict[str, float] = {}
    if study.preset is not None and result.get("recipe"):
        names.update(result["recipe"]["params"])  # as the kernel built them
    else:
        names.update(values)
    for k, v in result["metrics"].items():
        if isinstance(v, (int, float)):
            names[k] = float(v)
    objectives = [o.expression(names) for o in study.objectives]
    constraints = [c.violation(c.expression(names)) for c in study.constraints]
    return objectives, constraints


def _read_trials(optuna, study: Study, storage_study) -> list[Trial]:
    out = []
    state = optuna.trial.TrialState
    for t in storage_study.get_trials(deepcopy=False, states=(state.COMPLETE, state.FAIL)):
        u = t.user_attrs.get(RECORD, {})
        constraints = t.user_attrs.get("constraints", [])
        out.append(
            Trial(
                number=t.number,
                status="complete" if t.state == state.COMPLETE else "fail",
                params={k: float(v) for k, v in t.params.items()},
                values=list(t.values) if t.values is not None else None,
                metrics=u.get("metrics", {}),
                feasible=t.state == state.COMPLETE and all(c <= 0 for c in constraints),
                error=u.get("error", ""),
                seconds=u.get("seconds", 0.0),
                kernel_seconds=u.get("kernel_seconds", 0.0),
                recipe=u.get("recipe"),
                pid=u.get("pid"),
            )
        )
    return sorted(out, key=lambda t: t.number)


def _write_atomic(path: Path, data: bytes) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.part")
    try:
        with open(tmp, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_results(study: Study, trials: list[Trial], path: Path) -> None:
    """The results table: one row per finished trial, every metric any trial computed."""
    metrics = [m for m in METRICS if any(m in t.metrics for t in trials)]
    metrics += sorted({k for t in trials for k in t.metrics} - set(metrics))
    buf = io.StringIO()
    rows = [t.row(study, metrics) for t in trials]
    header = list(rows[0]) if rows else ["trial", "status", "feasible"]
    w = csv.DictWriter(buf, fieldnames=header, lineterminator="\n")
    w.writeheader()
    w.writerows(rows)
    _write_atomic(path, buf.getvalue().encode())


def _design_file(study: Study, t: Trial) -> dict[str, Any]:
    if study.preset is not None:
        return t.recipe or {"preset": study.preset, "params": study.params(t.params)}
    return study.fill(t.params)


def write_plot(study: Study, trials: list[Trial], best: list[Trial], path: Path) -> None:
    """Convergence (one objective: every value and the best so far, by trial) or the Pareto
    front of the first two objectives, as PNG (matplotlib, Agg)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = [t for t in trials if t.status == "complete" and t.values is not None]
    fig, ax = plt.subplots(figsize=(6.4, 4.4), dpi=110)

    def finite(vals: list[float]) -> tuple[list[float], bool]:
        f = [v for v in vals if math.isfinite(v)]
        top = max(f) if f else 1.0
        bottom = min(f) if f else 0.0
        span = (top - bottom) or 1.0
        clipped = any(not math.isfinite(v) for v in vals)
        return [min(max(v, bottom - 0.1 * span), top + 0.1 * span) for v in vals], clipped

    o = study.objectives
    if len(o) == 1:
        sign = 1.0 if o[0].direction == "maximize" else -1.0
        xs = [t.number for t in ok]
        ys, clipped = finite([t.values[0] for t in ok])
        feas = [t.feasible for t in ok]
        ax.scatter([x for x, f in zip(xs, feas) if f], [y for y, f in zip(ys, feas) if f], s=14, label="feasible")
        if not all(feas):
            ax.scatter(
                [x for x, f in zip(xs, feas) if not f],
                [y for y, f in zip(ys, feas) if not f],
                s=14,
                marker="x",
                color="grey",
                label="infeasible",
            )
        run, best_x, best_y = None, [], []
        for x, y, f in zip(xs, ys, feas):
            if f and (run is None or sign * y > sign * run):
                run = y
            if run is not None:
                best_x.append(x)
                best_y.append(run)
        ax.step(best_x, best_y, where="post", color="C3", label="best so far")
        ax.set_xlabel("trial")
        ax.set_ylabel(o[0].name + (" (non-finite values clipped)" if clipped else ""))
        ax.legend(loc="best", fontsize=8)
        ax.set_title(f"{study.name}: {study.sampler}, {len(ok)} trials")
    else:
        xs, cx = finite([t.values[0] for t in ok])
        ys, cy = finite([t.values[1] for t in ok])
        ax.scatter(xs, ys, s=14, color="C0", alpha=0.6, label="trials")
        front = sorted((t for t in best), key=lambda t: t.values[0])
        fx, _ = finite([t.values[0] for t in front])
        fy, _ = finite([t.values[1] for t in front])
        ax.step(fx, fy, where="post", color="C3", alpha=0.6)
        ax.plot(fx, fy, "o", color="C3", label="Pareto front")
        ax.set_xlabel(f"{o[0].name} ({o[0].direction})" + (" clipped" if cx else ""))
        ax.set_ylabel(f"{o[1].name} ({o[1].direction})" + (" clipped" if cy else ""))
        ax.legend(loc="best", fontsize=8)
        ax.set_title(f"{study.name}: Pareto front of {len(front)} of {len(ok)} trials")
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    plt.close(fig)
    _write_atomic(path, buf.getvalue())


def _open(optuna, study: Study, db: Path):
    """The storage and optuna study in `db`, checked against `study`'s fingerprint."""
    storage = optuna.storages.RDBStorage(f"sqlite:///{db}")
    names = optuna.get_all_study_names(storage)
    if names and study.name not in names:
        raise StudyError("study.name", f"{db} holds the study {names[0]!r}, not {study.name!r}")
    directions = [("maximize" if d == "maximize" else "minimize") for d in study.directions]
    s = optuna.create_study(storage=storage, study_name=study.name, directions=directions, load_if_exists=True)
    stored = s.user_attrs.get(STUDY_ATTR)
    fingerprint = study.fingerprint()
    if stored is None:
        s.set_user_attr(STUDY_ATTR, fingerprint)
    elif stored != fingerprint:
        raise StudyError(
            "",
            f"{db} holds a different version of {study.name!r} (its design, goals, sampler or variable order "
            "changed): resume with the same study file, or choose another output folder",
        )
    return storage, s


def run(
    study: Study | str | os.PathLike[str],
    outdir: str | os.PathLike[str],
    *,
    workers: int | None = None,
    dask: Any = None,
    trials: int | None = None,
    resume: bool = False,
    threads: int | None = None,
    progress: bool | Callable[[int, int], None] = False,
    plot: bool = True,
    stop: Callable[[], bool] | None = None,
) -> Result:
    """Run `study` (a `Study` or a study file) into `outdir`: `study.db` (optuna's storage),
    `results.csv`, `best/` (the best designs as recipes or sites files), `summary.json` and
    `convergence.png` or `pareto.png`.

    `workers`: local processes (default 1, in this process); `dask`: a scheduler address or
    a `distributed.Client` (then `workers` is ignored); `trials` overrides the study's
    count; `resume` continues the study stored in `outdir` (a finished trial is never run
    again); `threads`: kernel threads per evaluation (default: the cores shared among the
    workers; results do not depend on it). `progress`: True for a tqdm bar on stderr, or a
    callable `(finished, total)`. `stop`: polled before each batch; when it returns True the
    study stops there (finished trials kept, the files written, `Result.stopped` set; resume
    later). `plot=False` skips the PNG (and matplotlib). Raises `StudyError` before any
    evaluation when the study cannot run."""
    optuna = _optuna()
    if not isinstance(study, Study):
        study = Study.load(study)
    total = trials if trials is not None else study.trials
    if total < 1:
        raise StudyError("study.trials", f"expected a whole number >= 1, got {total}")
    if study.sampler == "grid":
        total = min(total, study.grid_size)
        points = study.grid_points()
    if study.sampler == "lhs" and total > study.trials:
        raise StudyError("study.trials", f"a Latin hypercube is drawn for its {study.trials} trials: cannot extend it")
    if dask is not None and workers not in (None, 1):
        raise StudyError("", "give either workers or dask, not both")
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    db = outdir / "study.db"
    if db.exists() and not resume:
        raise StudyError("", f"{db} holds a study already: resume it (--resume) or choose another output folder")
    dists = _distributions(optuna, study)
    executor = _Executor(workers, dask, threads)  # bad workers or an unreachable cluster: before any file
    try:
        storage, s = _open(optuna, study, db)
    except BaseException:
        executor.close()
        raise
    state = optuna.trial.TrialState
    start = time.perf_counter()
    evaluated = 0
    bar = None
    finished = lambda: sum(t.state in (state.COMPLETE, state.FAIL) for t in s.get_trials(deepcopy=False))  # noqa: E731
    if progress is True:
        from tqdm import tqdm

        bar = tqdm(total=total, initial=finished(), file=sys.stderr, unit="trial", desc=study.name)
    try:
        b = study.batch
        stopped = False
        for first in range(0, total, b):
            if stop is not None and stop():
                stopped = True
                break
            numbers = range(first, min(first + b, total))
            by_number = {t.number: t for t in s.get_trials(deepcopy=False)}
            if all(n in by_number and by_number[n].state in (state.COMPLETE, state.FAIL) for n in numbers):
                continue
            pending = []
            for n in numbers:
                t = by_number.get(n)
                if t is not None and t.state in (state.COMPLETE, state.FAIL):
                    continue
                if t is not None and t.state == state.RUNNING:  # left by a killed run
                    params = dict(t.params)
                    if set(params) != set(dists):
                        # Killed inside ask(), before every parameter was stored: draw the
                        # missing ones as ask() would have (same sampler seed, same history).
                        s.sampler = _sampler(optuna, study, n)
                        trial = optuna.trial.Trial(s, t._trial_id)
                        for name, dist in dists.items():
                            if name not in params:
                                trial._suggest(name, dist)
                        params = dict(trial.params)
                    pending.append((n, t._trial_id, params))
                    continue
                if t is None and study.sampler in FIXED_POINTS:
                    point = points[n] if study.sampler == "grid" else study.qmc_point(n)
                    s.enqueue_trial(point)
                s.sampler = _sampler(optuna, study, n)
                trial = s.ask(dists)
                if trial.number != n:
                    raise RuntimeError(f"optuna numbered trial {trial.number}, expected {n}: {db} is inconsistent")
                pending.append((n, trial._trial_id, dict(trial.params)))
            tasks, results = [], {}
            for i, (_, _, p) in enumerate(pending):
                try:
                    tasks.append((i, _task(study, p)))
                except (ValueError, ArithmeticError, TypeError) as e:  # a template expression
                    results[i] = {
                        "ok": False, "metrics": {}, "recipe": None, "error": f"template: {e}",
                        "error_type": type(e).__name__, "pid": None, "seconds": 0.0, "kernel_seconds": 0.0,
                    }
            for (i, _), r in zip(tasks, executor.map([t for _, t in tasks])):
                results[i] = r
            results = [results[i] for i in range(len(pending))]
            for (n, trial_id, params), r in zip(pending, results):
                evaluated += 1
                attrs = {
                    "metrics": r["metrics"],
                    "recipe": r["recipe"],
                    "error": r["error"],
                    "seconds": r["seconds"],
                    "kernel_seconds": r["kernel_seconds"],
                    "pid": r["pid"],
                }
                values = None
                constraints = None
                if r["ok"]:
                    try:
                        values, constraints = _goals(study, params, r)
                        if any(math.isnan(v) for v in values):
                            raise ValueError("an objective is NaN")
                    except Exception as e:  # noqa: BLE001 - a goal without a value fails its trial
                        attrs["error"] = f"objective: {e}"
                        values = None
                        constraints = None
                # One write for the record (each is a SQLite transaction); the constraints
                # apart, where optuna's samplers read them.
                storage.set_trial_user_attr(trial_id, RECORD, attrs)
                if constraints is not None:
                    storage.set_trial_user_attr(trial_id, "constraints", constraints)
                s.sampler = _sampler(optuna, study, n)
                if values is None:
                    s.tell(n, state=state.FAIL)
                else:
                    s.tell(n, values)
                if bar is not None:
                    bar.update(1)
                elif callable(progress):
                    progress(finished(), total)
    finally:
        if bar is not None:
            bar.close()
        executor.close()
    seconds = time.perf_counter() - start
    all_trials = _read_trials(optuna, study, s)
    best = best_trials(study, all_trials)
    result = Result(study, all_trials, best, outdir, evaluated, seconds, executor.label, stopped=stopped)
    write_results(study, all_trials, outdir / "results.csv")
    result.files["results"] = str(outdir / "results.csv")
    best_dir = outdir / "best"
    best_dir.mkdir(exist_ok=True)
    for old in best_dir.glob("trial-*.json"):
        old.unlink()
    for t in best:
        p = best_dir / f"trial-{t.number:04d}.json"
        _write_atomic(p, (json.dumps(_design_file(study, t), indent=2, sort_keys=True) + "\n").encode())
    result.files["best"] = str(best_dir)
    if plot:
        name = "convergence.png" if len(study.objectives) == 1 else "pareto.png"
        write_plot(study, all_trials, best, outdir / name)
        result.files["plot"] = str(outdir / name)
    kernel = [t.kernel_seconds for t in all_trials if t.kernel_seconds]
    wall = [t.seconds for t in all_trials if t.seconds]
    summary = {
        "study": study.name,
        "source": study.source,
        "sampler": study.sampler,
        "seed": study.seed,
        "batch": study.batch,
        "design": {"preset": study.preset, "sites": str(study.template_path) if study.template_path else None,
                   "grid": list(study.grid)},
        "trials": len(all_trials),
        "complete": sum(t.status == "complete" for t in all_trials),
        "failed": sum(t.status == "fail" for t in all_trials),
        "evaluated_this_run": evaluated,
        "stopped": stopped,
        "seconds_this_run": seconds,
        "executor": executor.label,
        "evaluations_per_second": result.evaluations_per_second,
        "mean_evaluation_seconds": sum(wall) / len(wall) if wall else None,
        "mean_kernel_seconds": sum(kernel) / len(kernel) if kernel else None,
        "objectives": [{"name": o.name, "direction": o.direction} for o in study.objectives],
        "best": [
            {"trial": t.number, "values": t.values, "params": t.params, "file": f"best/trial-{t.number:04d}.json"}
            for t in best
        ],
    }
    _write_atomic(outdir / "summary.json", (json.dumps(summary, indent=2, default=str) + "\n").encode())
    result.files["summary"] = str(outdir / "summary.json")
    return result
