#!/usr/bin/env python3
"""Run by hand: the minimum thickness of a semicircular arch by `tessera equilibrium` and by
compas_cra's rigid-block equilibrium (`rbe_solve_native`: IPOPT, friction pyramid with 4 edges)
on the same blocks. compas_cra's RBE admits tension (a penalised `fn-` per contact vertex, weight
1e6), so it returns a solution past the no-tension limit; here it "stands" when its largest
tension is below 1e-6 of the blocks' weight (and, as printed too, when IPOPT succeeds at all).
The blocks: compas_cra's `Arch` voussoirs, exported to OBJ for `tessera equilibrium
--mesh`, the two end voussoirs fixed, friction 0.9, density 1.

    python3 -m venv /tmp/cra && /tmp/cra/bin/pip install compas_cra==0.8.0
    /tmp/cra/bin/python scripts/compare_compas_cra.py [--blocks 26] [--cli target/release/tessera]

Prints, per tool, the bisection of t / R (R: the mean radius) between a standing and a failing
thickness, and the time per solve.
"""

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def arch(t: float, blocks: int):
    from compas_cra.geometry import Arch

    # Intrados radius 1 (span 2, height 1), thickness t outward: mean radius 1 + t / 2.
    return Arch(height=1.0, span=2.0, thickness=t, depth=0.5, num_blocks=blocks).assembly()


def obj_of(assembly, path: Path) -> list[str]:
    """The blocks as OBJ objects `b<key>`; returns the names of the supports."""
    lines, supports, offset = [], [], 0
    for key in assembly.graph.nodes():
        block = assembly.graph.node_attribute(key, "block")
        name = f"b{key:03d}"
        if assembly.graph.node_attribute(key, "is_support"):
            supports.append(name)
        vertices = list(block.vertices())
        index = {v: i for i, v in enumerate(vertices)}
        lines.append(f"o {name}")
        for v in vertices:
            x, y, z = block.vertex_coordinates(v)
            lines.append(f"v {x!r} {y!r} {z!r}")
        for f in block.faces():
            lines.append("f " + " ".join(str(offset + index[v] + 1) for v in block.face_vertices(f)))
        offset += len(vertices)
    path.write_text("\n".join(lines) + "\n")
    return supports


def tessera_stands(cli: Path, t: float, blocks: int, work: Path) -> tuple[bool, float]:
    path = work / "arch.obj"
    supports = obj_of(arch(t, blocks), path)
    start = time.perf_counter()
    out = subprocess.run(
        [str(cli), "equilibrium", "--mesh", str(path), "--fixed", ",".join(supports), "--friction", "0.9"],
        capture_output=True,
        text=True,
    )
    seconds = time.perf_counter() - start
    if out.returncode not in (0, 3):
        raise SystemExit(out.stderr)
    return out.returncode == 0, seconds


def cra_stands(t: float, blocks: int, tension_free: bool = True) -> tuple[bool, float]:
    import contextlib
    import io

    from compas_cra.algorithms import assembly_interfaces_numpy
    from compas_cra.equilibrium import rbe_solve_native

    assembly = arch(t, blocks)
    assembly_interfaces_numpy(assembly, nmax=7, amin=1e-4, tmax=1e-6)
    start = time.perf_counter()
    try:
        with contextlib.redirect_stdout(io.StringIO()):
            rbe_solve_native(assembly, mu=0.9, density=1.0)
        ok = True
    except ValueError:
        ok = False
    seconds = time.perf_counter() - start
    if ok and tension_free:
        weight = sum(
            assembly.graph.node_attribute(k, "block").volume()
            for k in assembly.graph.nodes()
            if not assembly.graph.node_attribute(k, "is_support")
        )
        tension = max(
            (f["c_nn"] for e in assembly.graph.edges() for i in assembly.graph.edge_attribute(e, "interfaces") for f in i.forces),
            default=0.0,
        )
        ok = tension <= 1e-6 * weight
    return ok, seconds


def bisect(stands, lo: float, hi: float, steps: int = 14) -> tuple[float, float]:
    times = []
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        ok, seconds = stands(mid)
        times.append(seconds)
        if ok:
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi), sum(times) / len(times)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--blocks", type=int, default=26)
    parser.add_argument("--cli", type=Path, default=ROOT / "target" / "release" / "tessera")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        # t is the thickness over the intrados radius; report t / R_mean = t / (1 + t / 2).
        ours, ours_s = bisect(lambda t: tessera_stands(args.cli, t, args.blocks, work), 0.05, 0.2)
        theirs, theirs_s = bisect(lambda t: cra_stands(t, args.blocks), 0.02, 0.2)
        success, success_s = bisect(lambda t: cra_stands(t, args.blocks, tension_free=False), 0.02, 0.2)
    free = args.blocks - 2
    rows = (
        ("tessera", ours, ours_s),
        ("compas_cra (no tension)", theirs, theirs_s),
        ("compas_cra (IPOPT succeeds)", success, success_s),
    )
    for name, t, s in rows:
        print(f"{name:28s} {free} free voussoirs: minimum t/R_mean {t / (1 + t / 2):.5f}   {s * 1000:.1f} ms per solve")
    return 0


if __name__ == "__main__":
    sys.exit(main())
