"""Throughput of `tessera.explore` (run by hand, not by the tests): evaluations per second of
one study with 1 and 2 local workers and a 2-worker Dask LocalCluster, and the overhead per
evaluation against the kernel's own time.

    .venv/bin/python scripts/bench_explore.py [STUDY.toml ...] [--trials N]

Per executor it prints the wall time of the run, evaluations per second, the mean kernel
time of an evaluation (generate + analyses, measured inside the worker), the mean wall time
of an evaluation inside the worker, and the overhead: the worker-seconds the study spent
per evaluation (wall x workers / evaluations) minus the kernel's mean. Every run checks
that the executors gave the same trials (the determinism the tests assert).
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument(
        "studies",
        nargs="*",
        default=[str(ROOT / "examples/studies/graded-toy.toml"), str(ROOT / "examples/studies/hermite-margin.toml")],
    )
    parser.add_argument("--trials", type=int, default=24)
    args = parser.parse_args()

    import distributed

    import tessera.explore as tx

    tmp = Path(tempfile.mkdtemp(prefix="bench-explore-"))
    cluster = distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    )
    client = distributed.Client(cluster)
    try:
        print(f"{'study':<16} {'executor':<22} {'wall s':>7} {'eval/s':>7} {'kernel s':>9} {'worker s':>9} {'overhead s':>10}")
        for path in args.studies:
            study = tx.Study.load(path)
            seen = None
            for label, kw, workers in [
                ("1 local worker", {"workers": 1}, 1),
                ("2 local workers", {"workers": 2}, 2),
                ("Dask LocalCluster x2", {"dask": client}, 2),
            ]:
                out = tmp / f"{study.name}-{workers}-{'dask' if 'dask' in kw else 'local'}"
                shutil.rmtree(out, ignore_errors=True)
                start = time.perf_counter()
                r = tx.run(study, out, trials=args.trials, plot=False, **kw)
                wall = time.perf_counter() - start
                trials = [(t.number, t.params, t.values) for t in r.trials]
                if seen is not None and trials != seen:
                    print(f"{study.name}: {label} gave different trials", file=sys.stderr)
                    return 1
                seen = trials
                n = len(r.trials)
                kernel = sum(t.kernel_seconds for t in r.trials) / n
                inside = sum(t.seconds for t in r.trials) / n
                overhead = wall * workers / n - kernel
                print(
                    f"{study.name:<16} {label:<22} {wall:7.2f} {n / wall:7.2f} {kernel:9.4f} {inside:9.4f} {overhead:10.4f}"
                )
    finally:
        client.close()
        cluster.close()
        shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
