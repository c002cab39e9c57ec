"""Design exploration and inverse design: search a family of tiles for the goals of the
kernel's own analyses (docs/explore.md).

A study varies a preset's parameters (or the named variables of a sites template), runs
what its goals need (the interlocking analysis, rigid-block equilibrium), and searches with
optuna: a grid, quasi-random points (Sobol, Halton, Latin hypercube), TPE, CMA-ES or
NSGA-II. It runs in this process, a local process pool or on a Dask cluster, gives the same
trials for the same seed on any of them, and resumes from its SQLite storage.

    python -m tessera.explore examples/studies/hermite-margin.toml -o out/ --workers 2

    import tessera.explore as tx
    result = tx.run("study.toml", "out/", workers=2)
    print(result.summary())
"""

from .evaluate import evaluate
from .runner import Result, Trial, best_trials, run
from .study import METRICS, SAMPLERS, Constraint, Expression, Objective, Study, StudyError, Variable

__all__ = [
    "METRICS",
    "SAMPLERS",
    "Constraint",
    "Expression",
    "Objective",
    "Result",
    "Study",
    "StudyError",
    "Trial",
    "Variable",
    "best_trials",
    "evaluate",
    "run",
    "main",
]


def main(argv=None) -> int:
    """`python -m tessera.explore STUDY.toml [--workers N | --dask ADDRESS] [--trials N]
    [--resume] -o OUTDIR`: exit 0 when the study ran (even if some trials failed), 1 on a
    bad study file or an error, 130 when interrupted."""
    import argparse
    import sys

    import tessera

    parser = argparse.ArgumentParser(
        prog="python -m tessera.explore",
        description="Search a family of tiles for the kernel's analyses' goals (docs/explore.md).",
    )
    parser.add_argument("study", help="the study file (TOML)")
    parser.add_argument("-o", "--output", help="output folder (study.db, results.csv, best/, plot)")
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, default=None, help="local worker processes (default 1)")
    where.add_argument("--dask", metavar="ADDRESS", help="a Dask scheduler, e.g. tcp://host:8786")
    parser.add_argument("--trials", type=int, help="trials to reach (default: the study's `trials`)")
    parser.add_argument("--resume", action="store_true", help="continue the study stored in the output folder")
    parser.add_argument("--threads", type=int, help="kernel threads per evaluation (default: cores / workers)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    parser.add_argument("--check", action="store_true", help="only read and check the study file")
    args = parser.parse_args(argv)
    try:
        study = Study.load(args.study)
        if args.check:
            print(f"{args.study}: {study.name}, {len(study.variables)} variables, {len(study.objectives)} objectives: ok")
            return 0
        if not args.output:
            parser.error("the following arguments are required: -o/--output")
        result = run(
            study,
            args.output,
            workers=args.workers,
            dask=args.dask,
            trials=args.trials,
            resume=args.resume,
            threads=args.threads,
            progress=not args.no_progress,
        )
    except (tessera.TesseraError, OSError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("interrupted: finished trials are kept; continue with --resume", file=sys.stderr)
        return 130
    print(result.summary())
    return 0
