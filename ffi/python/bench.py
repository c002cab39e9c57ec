"""Overhead of the `tessera` module over the Rust kernel.

    python ffi/python/bench.py [--runs N] [--preset NAME] [key=value ...]

Default: hex-quad-hex 8x8 (n=8, rows=8: 64 sites), 100 runs in 5 alternating rounds. Times,
in one run of this script, the kernel alone (`cargo run --release --example kernel`, same preset and
parameters) and, from Python, `tessera.generate()` plus reading every tile's vertices,
triangles and neighbours as numpy arrays. Prints medians and the overhead.
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

import tessera

ROOT = Path(__file__).resolve().parents[2]


def kernel(preset: str, runs: int, settings: list[str]) -> dict:
    env = dict(os.environ, PYO3_PYTHON=sys.executable)
    cmd = ["cargo", "run", "--quiet", "--release", "-p", "tessera-python", "--example", "kernel", "--"]
    out = subprocess.run(cmd + [preset, str(runs), *settings], cwd=ROOT, env=env, check=True,
                         capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def python(preset: str, runs: int, params: dict[str, float]) -> tuple[list[float], list[float]]:
    generate, arrays = [], []
    for _ in range(runs):
        t0 = time.perf_counter()
        a = tessera.generate(preset, **params)
        t1 = time.perf_counter()
        for tile in a.tiles:
            tile.vertices, tile.triangles, tile.neighbors
        t2 = time.perf_counter()
        generate.append(t1 - t0)
        arrays.append(t2 - t1)
    return generate, arrays


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=int, default=100)
    parser.add_argument("--rounds", type=int, default=5, help="alternating batches of kernel and Python runs")
    parser.add_argument("--preset", default="hex-quad-hex")
    parser.add_argument("settings", nargs="*", help="key=value (default for hex-quad-hex: n=8 rows=8)")
    args = parser.parse_args()
    settings = args.settings or (["n=8", "rows=8"] if args.preset == "hex-quad-hex" else [])
    params = {k: float(v) for k, v in (s.split("=", 1) for s in settings)}

    python(args.preset, 2, params)  # warm up (thread pool, page cache)
    # Alternate batches of the two, so that load from other processes hits both alike.
    rounds = max(1, args.rounds)
    per = max(1, args.runs // rounds)
    ks, generate, arrays = [], [], []
    for _ in range(rounds):
        ks.append(kernel(args.preset, per, settings))
        g, a = python(args.preset, per, params)
        generate += g
        arrays += a
    k = {"tiles": ks[0]["tiles"], "triangles": ks[0]["triangles"],
         "median_s": statistics.median(x["median_s"] for x in ks), "min_s": min(x["min_s"] for x in ks)}
    total = [g + a for g, a in zip(generate, arrays)]
    med = statistics.median
    print(f"{args.preset} {settings}: {k['tiles']} tiles, {k['triangles']} triangles, {args.runs} runs")
    print(f"  kernel (Rust, preset::generate)      median {k['median_s'] * 1e3:8.2f} ms  min {k['min_s'] * 1e3:8.2f} ms")
    print(f"  tessera.generate()                    median {med(generate) * 1e3:8.2f} ms  min {min(generate) * 1e3:8.2f} ms")
    print(f"  + numpy arrays of every tile          median {med(arrays) * 1e3:8.2f} ms")
    print(f"  generate + arrays                     median {med(total) * 1e3:8.2f} ms  min {min(total) * 1e3:8.2f} ms")
    for what, py, rust in (("median", med(total), k["median_s"]), ("min", min(total), k["min_s"])):
        over = py - rust
        print(f"  overhead over the kernel ({what:6})     {over * 1e3:8.2f} ms ({over / rust * 100:+.1f} % of the kernel)")


if __name__ == "__main__":
    main()
