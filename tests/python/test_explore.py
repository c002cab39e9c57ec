"""`tessera.explore`: studies find known optima, give the same trials on any executor,
resume after a kill without re-running a finished trial, and reject bad study files before
evaluating anything."""

import csv
import json
import math
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

import tessera
import tessera.explore as tx
import tessera.fem

STUDIES = Path(__file__).resolve().parents[2] / "examples" / "studies"


def toy(**study) -> dict:
    """The graded toy of examples/studies/graded-toy.toml as a dict, with overrides."""
    return {
        "study": {"name": "toy", "sampler": "tpe", "trials": 12, "seed": 3, "batch": 4, **study},
        "design": {"preset": "graded", "set": {"rows": 4, "n": 2}, "vary": {"shift_max": [0.1, 0.6]}},
        "objectives": [{"name": "closeness", "expr": "-(shift_max - 0.37)**2"}],
    }


def trials_of(result: tx.Result) -> list:
    return [(t.number, t.status, t.params, t.values) for t in result.trials]


def test_a_study_finds_the_known_optimum_of_the_graded_toy(tmp_path: Path) -> None:
    result = tx.run(STUDIES / "graded-toy.toml", tmp_path)
    assert len(result.trials) == 24 and all(t.status == "complete" for t in result.trials)
    best = result.best[0]
    # The optimum of -(s - 0.37)^2 is s = 0.37; TPE with 24 trials lands within 0.02.
    assert abs(best.params["shift_max"] - 0.37) < 0.02, best.params
    # The objective was computed from the kernel's recipe, not from the sampled value alone.
    assert best.recipe["preset"] == "graded" and best.recipe["params"]["shift_max"] == best.params["shift_max"]
    # The best design file regenerates the design.
    recipe = json.loads((tmp_path / "best" / f"trial-{best.number:04d}.json").read_text())
    again = tessera.generate(recipe["preset"], **recipe["params"])
    assert again.report()["unique_shapes"] == best.metrics["unique_shapes"]
    assert again.triangle_count == best.metrics["triangles"]
    # The table has every trial once, with its parameters and objective.
    rows = list(csv.DictReader((tmp_path / "results.csv").open()))
    assert [int(r["trial"]) for r in rows] == list(range(24))
    for r, t in zip(rows, result.trials):
        assert float(r["shift_max"]) == t.params["shift_max"]
        assert math.isclose(float(r["closeness"]), -((t.params["shift_max"] - 0.37) ** 2), rel_tol=1e-12)
    assert (tmp_path / "convergence.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["evaluated_this_run"] == 24 and summary["best"][0]["trial"] == best.number


@pytest.mark.parametrize("path", sorted(STUDIES.glob("*.toml")), ids=lambda p: p.stem)
def test_every_example_study_runs(tmp_path: Path, path: Path) -> None:
    study = tx.Study.load(path)
    assert study.name == path.stem
    result = tx.run(study, tmp_path, trials=2, plot=False)
    assert [t.status for t in result.trials] == ["complete", "complete"], [t.error for t in result.trials]
    for t in result.trials:
        for o in study.objectives:
            assert o.name in t.metrics or o.expression.names, o.name


def test_wall_thickness_is_a_metric_and_a_kernel_analysis(tmp_path: Path) -> None:
    walls = tessera.generate("pent-quad-pent").wall_thickness()
    assert len(walls) == len(tessera.generate("pent-quad-pent"))
    for w in walls:
        assert 0.0 < w["min"] <= w["p01"] <= w["median"] and len(w["at"]) == 3
    study = toy(trials=2, batch=2)
    study["constraints"] = [{"metric": "wall_thickness", "min": 0.01}]
    result = tx.run(tx.Study(study), tmp_path, plot=False)
    assert all(t.status == "complete" for t in result.trials)
    for t in result.trials:
        assembly = tessera.generate("graded", rows=4, n=2, shift_max=t.params["shift_max"])
        expected = min(w["p01"] for w in assembly.wall_thickness())
        assert t.metrics["wall_thickness"] == pytest.approx(expected, rel=1e-12)
        assert t.metrics["min_wall"] <= t.metrics["wall_thickness"]


def test_quasi_random_and_grid_studies_cover_their_space(tmp_path: Path) -> None:
    sobol = tx.run(tx.Study(toy(sampler="sobol", trials=16)), tmp_path / "sobol")
    xs = sorted(t.params["shift_max"] for t in sobol.trials)
    # 16 scrambled Sobol points of [0.1, 0.6]: one in each sixteenth.
    assert [int((x - 0.1) / 0.5 * 16) for x in xs] == list(range(16))
    grid = tx.run(
        tx.Study(toy(sampler="grid", trials=100) | {"design": toy()["design"] | {"vary": {"shift_max": {"low": 0.1, "high": 0.6, "step": 0.05}}}}),
        tmp_path / "grid",
    )
    got = sorted(round(t.params["shift_max"], 9) for t in grid.trials)
    assert got == [round(0.1 + 0.05 * i, 9) for i in range(11)]
    assert abs(grid.best[0].params["shift_max"] - 0.35) < 1e-9


def test_the_same_seed_gives_the_same_trials_on_one_two_workers_and_dask(tmp_path: Path) -> None:
    distributed = pytest.importorskip("distributed")
    study = tx.Study(toy(trials=12))
    one = tx.run(study, tmp_path / "one", workers=1)
    two = tx.run(study, tmp_path / "two", workers=2)
    assert trials_of(one) == trials_of(two)
    assert len({t.pid for t in two.trials}) == 2, "two worker processes evaluated"
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    ) as cluster, distributed.Client(cluster) as client:
        dask = tx.run(study, tmp_path / "dask", dask=client)
        # The CLI's --dask ADDRESS connects to the same cluster.
        (tmp_path / "toy.toml").write_text((STUDIES / "graded-toy.toml").read_text().replace("trials = 24", "trials = 12"))
        cli = subprocess.run(
            [sys.executable, "-m", "tessera.explore", str(tmp_path / "toy.toml"), "-o", str(tmp_path / "cli"),
             "--dask", cluster.scheduler_address, "--no-progress"],
            capture_output=True, text=True, timeout=300,
        )
        assert cli.returncode == 0, cli.stderr
        assert "Dask" in cli.stdout
    assert trials_of(one) == trials_of(dask)
    rows = list(csv.DictReader((tmp_path / "cli" / "results.csv").open()))
    assert [(int(r["trial"]), float(r["shift_max"])) for r in rows] == [(t.number, t.params["shift_max"]) for t in one.trials]
    assert "Dask" in dask.workers
    assert (tmp_path / "one" / "results.csv").read_text().splitlines()[0] == (
        tmp_path / "dask" / "results.csv"
    ).read_text().splitlines()[0]


@pytest.mark.parametrize("sampler", ["random", "sobol", "halton", "lhs", "tpe", "cmaes", "nsga2"])
def test_every_sampler_stays_in_range_and_repeats_itself(tmp_path: Path, sampler: str) -> None:
    study = tx.Study(toy(sampler=sampler, trials=8))
    first = tx.run(study, tmp_path / "a")
    again = tx.run(study, tmp_path / "b")
    assert trials_of(first) == trials_of(again)
    xs = [t.params["shift_max"] for t in first.trials]
    assert len(xs) == 8 and all(0.1 <= x <= 0.6 for x in xs) and len(set(xs)) == 8


def _complete(db: Path) -> int:
    try:
        c = sqlite3.connect(f"file:{db}?mode=ro", uri=True, timeout=1)
        try:
            return c.execute("select count(*) from trials where state = 'COMPLETE'").fetchone()[0]
        finally:
            c.close()
    except sqlite3.Error:
        return 0


def test_a_killed_study_resumes_without_rerunning_finished_trials(tmp_path: Path) -> None:
    study = STUDIES / "hermite-margin.toml"
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "tessera.explore", str(study), "-o", str(out), "--trials", "16", "--no-progress"]
    p = subprocess.Popen(cmd, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 120
    while _complete(out / "study.db") < 5 and p.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    os.killpg(p.pid, signal.SIGKILL)
    p.wait()
    assert p.returncode == -signal.SIGKILL, "the study was killed mid-way, not finished"
    c = sqlite3.connect(out / "study.db")
    before = dict(c.execute("select number, datetime_complete from trials where state = 'COMPLETE'").fetchall())
    c.close()
    assert 5 <= len(before) < 16
    assert not (out / "results.csv").exists(), "nothing half-written: the table comes at the end"

    r = subprocess.run(cmd + ["--resume"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["trials"] == 16
    assert summary["evaluated_this_run"] == 16 - len(before)
    c = sqlite3.connect(out / "study.db")
    after = dict(c.execute("select number, datetime_complete from trials where state = 'COMPLETE'").fetchall())
    c.close()
    assert all(after[n] == t for n, t in before.items()), "a finished trial was run again"

    # And the resumed study is the one an uninterrupted run gives.
    whole = tx.run(tx.Study.load(study), tmp_path / "whole", trials=16)
    resumed = list(csv.DictReader((out / "results.csv").open()))
    fresh = list(csv.DictReader((tmp_path / "whole" / "results.csv").open()))
    keys = ["trial", "status", "amplitude", "control", "sliding_margin", "interlocked"]
    assert [[row[k] for k in keys] for row in resumed] == [[row[k] for k in keys] for row in fresh]
    assert whole.best[0].params == tx.run(tx.Study.load(study), out, trials=16, resume=True).best[0].params


def test_a_finished_study_is_not_overwritten_and_a_changed_one_is_not_resumed(tmp_path: Path) -> None:
    tx.run(tx.Study(toy(trials=4)), tmp_path)
    with pytest.raises(tx.StudyError, match="holds a study already"):
        tx.run(tx.Study(toy(trials=4)), tmp_path)
    again = tx.run(tx.Study(toy(trials=4)), tmp_path, resume=True)
    assert again.evaluated == 0
    more = tx.run(tx.Study(toy(trials=4)), tmp_path, resume=True, trials=8)
    assert more.evaluated == 4 and len(more.trials) == 8
    changed = toy(trials=4)
    changed["objectives"][0]["expr"] = "-(shift_max - 0.2)**2"
    with pytest.raises(tx.StudyError, match="different version"):
        tx.run(tx.Study(changed), tmp_path, resume=True)


@pytest.mark.parametrize(
    "edit, key, words",
    [
        (lambda d: d["design"]["vary"].update(shift=[0, 1]), "design.vary.shift", "no parameter 'shift'"),
        (lambda d: d["design"]["vary"].update(shift_max=[0.1, 1.5]), "design.vary.shift_max.high", "outside"),
        (lambda d: d["design"]["set"].update(rows=100), "design.set.rows", "outside"),
        (lambda d: d["objectives"].append({"metric": "strength"}), "objectives[1].metric", "unknown metric"),
        (lambda d: d["objectives"].__setitem__(0, {"expr": "shift_max + wall"}), "objectives[0].expr", "unknown name 'wall'"),
        (lambda d: d["objectives"].__setitem__(0, {"expr": "__import__('os')"}), "objectives[0].expr", "only the functions"),
        (lambda d: d["study"].update(sampler="bayes"), "study.sampler", "unknown sampler"),
        (lambda d: d["study"].update(trails=3), "study.trails", "unknown key"),
        (lambda d: d["design"].update(preset="hexagons"), "design.preset", "hexagons"),
        (lambda d: d.update(constraints=[{"metric": "interlocked"}]), "constraints[0]", "needs `min` or `max`"),
        (lambda d: d["objectives"].__setitem__(0, {"metric": "load_factor"}), "analysis.loads", "needs a live load"),
        (lambda d: d["study"].update(sampler="grid"), "design.vary.shift_max", "needs `step` or `values`"),
    ],
)
def test_a_bad_study_is_a_named_error_before_any_evaluation(tmp_path: Path, edit, key, words) -> None:
    data = toy()
    edit(data)
    with pytest.raises(tx.StudyError) as e:
        tx.run(tx.Study(data), tmp_path)
    assert e.value.key == key and words in str(e.value), str(e.value)
    assert isinstance(e.value, tessera.InputError)
    assert not (tmp_path / "study.db").exists()


def test_the_cli_names_a_bad_study_file_and_exits_1(tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text((STUDIES / "graded-toy.toml").read_text().replace("shift_max = [0.1, 0.6]", "shift_max = [0.1, 1.6]"))
    r = subprocess.run(
        [sys.executable, "-m", "tessera.explore", str(bad), "-o", str(tmp_path / "out")], capture_output=True, text=True
    )
    assert r.returncode == 1
    assert "design.vary.shift_max.high: 1.6 is outside shift_max's range [0, 1]" in r.stderr
    assert not (tmp_path / "out" / "study.db").exists()


def test_a_failing_design_is_recorded_and_the_study_goes_on(tmp_path: Path) -> None:
    # A sites template: the second site's x is the variable; at x = 0.25 it sits on the first.
    template = {
        "domain": {"size": [1, 1, 1]},
        "tolerance": 1e-3,
        "curves": [
            {"points": [[0.25, 0.25, 0], [0.25, 0.25, 1]]},
            {"points": [["${x}", 0.25, 0], ["${x}", 0.75, 1]]},
            {"points": [[0.75, 0.75, 0], [0.7, 0.8, 1]]},
        ],
    }
    (tmp_path / "sites.json").write_text(json.dumps(template))
    study = tx.Study(
        {
            "study": {"name": "sites", "sampler": "grid", "trials": 10, "batch": 2},
            "design": {"sites": "sites.json", "vary": {"x": {"values": [0.25, 0.5, 0.6]}}},
            "objectives": [{"metric": "volume_spread", "direction": "minimize"}],
        },
        base=tmp_path,
    )
    result = tx.run(study, tmp_path / "out")
    by_x = {t.params["x"]: t for t in result.trials}
    assert sorted(by_x) == [0.25, 0.5, 0.6]
    assert by_x[0.25].status == "fail" and "coincide" in by_x[0.25].error.lower(), by_x[0.25].error
    assert by_x[0.5].status == by_x[0.6].status == "complete"
    # The best design file is the filled sites file, and it builds the same tiles.
    best = result.best[0]
    sites = json.loads((tmp_path / "out" / "best" / f"trial-{best.number:04d}.json").read_text())
    assert sites["curves"][1]["points"][0][0] == best.params["x"]
    volumes = sorted(t.volume for t in tessera.from_sites(json.dumps(sites)).tiles)
    assert math.isclose((volumes[-1] - volumes[0]) / (sum(volumes) / 3), best.metrics["volume_spread"], rel_tol=1e-12)


def test_a_template_variable_may_not_take_a_metrics_name(tmp_path: Path) -> None:
    (tmp_path / "s.json").write_text(json.dumps({"domain": {"size": [1, 1, 1]}, "curves": [{"points": [["${tiles}", 0.5, 0], [0.5, 0.5, 1]]}]}))
    with pytest.raises(tx.StudyError) as e:
        tx.Study({"design": {"sites": "s.json", "vary": {"tiles": [0, 1]}}, "objectives": [{"metric": "tiles"}]}, base=tmp_path)
    assert e.value.key == "design.vary.tiles" and "metric" in str(e.value)


def test_an_unused_template_variable_is_named(tmp_path: Path) -> None:
    (tmp_path / "s.json").write_text(json.dumps({"domain": {"size": [1, 1, 1]}, "curves": [{"points": [[0.5, 0.5, 0], [0.5, 0.5, 1]]}]}))
    with pytest.raises(tx.StudyError) as e:
        tx.Study({"design": {"sites": "s.json", "vary": {"y": [0, 1]}}, "objectives": [{"metric": "tiles"}]}, base=tmp_path)
    assert e.value.key == "design.vary.y" and "not used" in str(e.value)


def test_interlocked_weaves_carry_a_central_load_at_any_size(tmp_path: Path) -> None:
    # Two analyses that must agree: rigid blocks that cannot move (interlocking, a linear
    # program on the contacts) carry any load without tension (equilibrium, a cone program):
    # an interlocked design's load factor is unbounded.
    study = tx.Study(
        {
            "study": {"name": "pa3d", "sampler": "random", "trials": 3, "seed": 5, "batch": 3},
            "design": {"preset": "pa3d", "grid": [3, 3], "vary": {"bar": [0.4, 0.9], "angle": [40, 150]}},
            "analysis": {"fixed": "ring", "loads": [{"tile": "centre", "force": [0, 0, -1]}]},
            "objectives": [{"metric": "load_factor"}],
            "constraints": [{"metric": "interlocked", "min": 1}],
        }
    )
    result = tx.run(study, tmp_path)
    for t in result.trials:
        assert t.status == "complete", t.error
        assert t.metrics["interlocked"] == 1.0
        assert t.metrics["load_factor"] == math.inf and t.metrics["load_factor_kind"] == "unbounded"
        assert t.metrics["stands"] == 1.0
    # With a compressive strength the same designs fail by crushing at a finite factor, which
    # the study ranks; the factor is the kernel's for the same load on the same tile.
    data = {**study.data, "analysis": {**study.data["analysis"], "strength": 50.0}}
    strong = tx.run(tx.Study(data), tmp_path / "strength")
    for t in strong.trials:
        assert t.status == "complete", t.error
        assert t.metrics["load_factor_kind"] == "finite" and 0 < t.metrics["load_factor"] < math.inf
    best = strong.best[0]
    assert best.values[0] == max(t.metrics["load_factor"] for t in strong.trials)
    a = tessera.generate("pa3d", (3, 3), **best.recipe["params"])
    centre = tessera.fem.select(a, "centre")[0][tessera.fem.select(a, "centre")[1]]["name"]
    direct = a.equilibrium(loads=[(centre, (0, 0, -1))], strength=50.0)
    assert direct.load_factor == best.values[0]
    assert max(c["strength_use"] for c in direct.contacts) <= 1 + 1e-9


def test_a_pareto_study_keeps_exactly_the_non_dominated_trials(tmp_path: Path) -> None:
    study = tx.Study(
        {
            "study": {"name": "front", "sampler": "nsga2", "trials": 16, "seed": 2, "batch": 8, "population": 8},
            "design": {"preset": "graded", "set": {"rows": 4, "n": 2}, "vary": {"shift_min": [0.0, 0.5], "shift_max": [0.0, 0.5]}},
            "objectives": [
                {"name": "spread", "expr": "abs(shift_max - shift_min)", "direction": "maximize"},
                {"metric": "triangles", "direction": "minimize"},
            ],
        }
    )
    result = tx.run(study, tmp_path)
    rows = [r for r in csv.DictReader((tmp_path / "results.csv").open()) if r["status"] == "complete"]
    pts = {int(r["trial"]): (float(r["spread"]), float(r["triangles"])) for r in rows}

    def dominated(p, q):  # q dominates p
        return q[0] >= p[0] and q[1] <= p[1] and q != p

    front = {n for n, p in pts.items() if not any(dominated(p, q) for q in pts.values())}
    assert {t.number for t in result.best} == front
    assert (tmp_path / "pareto.png").exists()


def test_a_trial_killed_inside_ask_is_drawn_again_as_ask_would(tmp_path: Path) -> None:
    optuna = pytest.importorskip("optuna")
    study = tx.Study(toy(trials=8))
    tx.run(study, tmp_path / "killed", trials=4, plot=False)
    # What a SIGKILL while the sampler runs leaves: a RUNNING trial without parameters.
    storage = optuna.storages.RDBStorage(f"sqlite:///{tmp_path / 'killed' / 'study.db'}")
    storage.create_new_trial(storage.get_study_id_from_name("toy"))
    resumed = tx.run(study, tmp_path / "killed", resume=True, plot=False)
    whole = tx.run(study, tmp_path / "whole", plot=False)
    assert trials_of(resumed) == trials_of(whole)


def test_goals_without_a_value_fail_their_trial_and_the_study_goes_on(tmp_path: Path) -> None:
    data = toy(trials=6)
    # Negative under the root for shift_max < 0.35, an overflow for none.
    data["objectives"] = [{"name": "root", "expr": "(shift_max - 0.35) ** 0.5 + 9 ** 9 ** 0"}]
    result = tx.run(tx.Study(data), tmp_path / "root", plot=False)
    failed = [t for t in result.trials if t.status == "fail"]
    done = [t for t in result.trials if t.status == "complete"]
    assert len(result.trials) == 6 and failed and done
    assert all(t.params["shift_max"] < 0.35 and "objective" in t.error for t in failed)
    assert all(t.params["shift_max"] >= 0.35 for t in done)
    # A power far too large overflows at once (floats), it does not build a huge integer.
    data["objectives"] = [{"name": "huge", "expr": "9 ** 9 ** 9 * shift_max"}]
    start = time.perf_counter()
    huge = tx.run(tx.Study(data), tmp_path / "huge", plot=False)
    assert time.perf_counter() - start < 30
    assert all(t.status == "fail" and "objective" in t.error for t in huge.trials)


@pytest.mark.parametrize(
    "vary, key, words",
    [
        ({"shift_max": {"low": 0.1, "high": 0.6, "step": 0.1, "log": True}}, "design.vary.shift_max.step", "log"),
        ({"n": {"low": 2, "high": 8, "step": 0.5}}, "design.vary.n.step", "whole"),
    ],
)
def test_bad_ranges_are_named_and_leave_no_storage(tmp_path: Path, vary, key, words) -> None:
    data = toy()
    data["design"] = {**data["design"], "vary": vary}
    data["design"]["set"] = {"rows": 4}
    with pytest.raises(tx.StudyError) as e:
        tx.run(tx.Study(data), tmp_path)
    assert e.value.key == key and words in str(e.value)
    assert not (tmp_path / "study.db").exists()


def test_bad_arguments_and_workers_are_named_before_any_file(tmp_path: Path) -> None:
    data = toy()
    data["objectives"] = [{"expr": "min(shift_max)"}]
    with pytest.raises(tx.StudyError, match=r"min\(\) takes 2 or more arguments"):
        tx.Study(data)
    with pytest.raises(tx.StudyError, match="workers must be >= 1"):
        tx.run(tx.Study(toy()), tmp_path, workers=-1)
    assert not (tmp_path / "study.db").exists()
    # A reordered search space draws different points: it is a different study.
    two = toy(sampler="sobol", trials=4)
    two["design"]["vary"] = {"shift_min": [0.0, 0.5], "shift_max": [0.1, 0.6]}
    tx.run(tx.Study(two), tmp_path / "order", plot=False)
    swapped = toy(sampler="sobol", trials=4)
    swapped["design"]["vary"] = {"shift_max": [0.1, 0.6], "shift_min": [0.0, 0.5]}
    with pytest.raises(tx.StudyError, match="different version"):
        tx.run(tx.Study(swapped), tmp_path / "order", resume=True)


def test_a_dead_worker_is_replaced_and_the_study_completes(tmp_path: Path) -> None:
    psutil = pytest.importorskip("psutil")
    import threading

    study = tx.Study.load(STUDIES / "hermite-margin.toml")
    me = psutil.Process()
    killed: list[int] = []

    def kill_a_worker() -> None:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            workers = [c for c in me.children(recursive=True) if "python" in c.name().lower()]
            done = _complete(tmp_path / "study.db")
            if len(workers) >= 2 and done >= 2:
                workers[-1].kill()
                killed.append(workers[-1].pid)
                return
            time.sleep(0.05)

    killer = threading.Thread(target=kill_a_worker, daemon=True)
    killer.start()
    result = tx.run(study, tmp_path, workers=2, trials=12, plot=False)
    killer.join()
    assert killed, "a worker was killed mid-study"
    assert len(result.trials) == 12
    assert all(t.status == "complete" for t in result.trials), [t.error for t in result.trials]
    fresh = tx.run(study, tmp_path / "fresh", trials=12, plot=False)
    assert trials_of(result) == trials_of(fresh)
