"""Fixtures of the USD tests: the release CLI (built by scripts/sections/40-usd.sh) and the
files it exports, every layout in both formats next to the OBJ of the same assembly."""

from __future__ import annotations

import json
import os
import subprocess
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

#: Assemblies exported by the tests: one shape class (hex-quad-hex) and six shape classes
#: with mirrored members (scutoid), each over a 2x2 grid.
CASES = {
    "hex-quad-hex": ["hex-quad-hex", "--grid", "2x2"],
    "scutoid": ["scutoid", "--grid", "2x2"],
}
LAYOUTS = ("instancer", "instanceable", "flat")
FORMATS = ("usda", "usdc")


def cli_path() -> Path:
    path = Path(os.environ.get("TESSERA_BIN", ROOT / "target" / "release" / "tessera"))
    if not path.is_file():
        raise RuntimeError(
            f"{path} is missing: build it with "
            "`cargo build --release -p tessera-core --features usd --ignore-rust-version`"
        )
    return path


def run_cli(*args: str, check: bool = True, **kwargs) -> subprocess.CompletedProcess[str]:
    result = subprocess.run(
        [str(cli_path()), *args], capture_output=True, text=True, timeout=600, **kwargs
    )
    if check and result.returncode != 0:
        raise AssertionError(f"tessera {' '.join(args)} failed ({result.returncode}): {result.stderr}")
    return result


@dataclass(frozen=True)
class Export:
    """One exported USD file and the OBJ + report of the same assembly."""

    case: str
    layout: str
    fmt: str
    path: Path
    obj: Path
    report: dict


@pytest.fixture(scope="session")
def exports(tmp_path_factory: pytest.TempPathFactory) -> dict[tuple[str, str, str], Export]:
    out = tmp_path_factory.mktemp("usd")
    files = {}
    for case, args in CASES.items():
        obj = out / f"{case}.obj"
        report_path = out / f"{case}.json"
        run_cli("generate", *args, "-o", str(obj), "--report", str(report_path))
        report = json.loads(report_path.read_text())
        for layout in LAYOUTS:
            for fmt in FORMATS:
                path = out / f"{case}-{layout}.{fmt}"
                run_cli("generate", *args, "--usd-layout", layout, "-o", str(path))
                files[case, layout, fmt] = Export(case, layout, fmt, path, obj, report)
    return files


def export_ids() -> list[tuple[str, str, str]]:
    return [(c, layout, fmt) for c in CASES for layout in LAYOUTS for fmt in FORMATS]


def parse_obj(path: Path) -> dict[str, tuple[list[tuple[float, float, float]], list[tuple[int, int, int]]]]:
    """OBJ objects by name: vertices and 0-based local triangles."""
    objects: dict = {}
    name = None
    base = 0
    seen = 0
    for line in path.read_text().splitlines():
        words = line.split()
        if not words or words[0] == "#":
            continue
        if words[0] == "o":
            name = line[2:]
            base = seen
            objects[name] = ([], [])
        elif words[0] == "v":
            objects[name][0].append(tuple(float(w) for w in words[1:4]))
            seen += 1
        elif words[0] == "f":
            objects[name][1].append(tuple(int(w) - 1 - base for w in words[1:4]))
    return objects
