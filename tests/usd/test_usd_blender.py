"""The exported files imported by Blender's own USD importer (bpy 5.0.1,
`bpy.ops.wm.usd_import`), in a subprocess with its own BLENDER_USER_RESOURCES: the expected
number of tile meshes, the expected total volume, and every tile where the OBJ has it."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import Export, export_ids, parse_obj

EXPORTS = export_ids()
SCRIPT = Path(__file__).with_name("blender_import.py")


@pytest.fixture(scope="session")
def imported(exports, tmp_path_factory) -> dict[tuple[str, str, str], dict]:
    """Import every export in one Blender session (bpy starts once)."""
    tmp = tmp_path_factory.mktemp("blender")
    out = tmp / "imported.jsonl"
    env = dict(os.environ, BLENDER_USER_RESOURCES=str(tmp / "resources"))
    paths = [str(exports[key].path) for key in EXPORTS]
    result = subprocess.run(
        [sys.executable, str(SCRIPT), str(out), *paths], capture_output=True, text=True, env=env, timeout=900
    )
    assert result.returncode == 0, result.stderr[-4000:]
    rows = [json.loads(line) for line in out.read_text().splitlines()]
    by_path = {row["path"]: row for row in rows}
    return {key: by_path[str(exports[key].path)] for key in EXPORTS}


@pytest.mark.parametrize("key", EXPORTS, ids=lambda k: "-".join(k))
def test_blender_imports_the_expected_tiles_and_volume(exports, imported, key):
    export: Export = exports[key]
    row = imported[key]
    assert row["result"] == ["FINISHED"]
    objects = parse_obj(export.obj)
    assert row["meshes"] == len(objects) == export.report["instances"]
    # Blender applies metersPerUnit (mm -> m): volumes scale by its cube.
    mpu = 0.001
    grid = export.report["grid"]
    expected = export.report["volume_sum"] * grid[0] * grid[1]
    # Blender 5.0 reads a PointInstancer's half-precision `orientations`, not `orientationsf`:
    # a 60 degree turn comes out as |q|^2 = 1.0003 (an instance matrix of determinant 1.0003),
    # so instanced rotated tiles are off by up to 2^-10 in volume. Matrices (instanceable)
    # and world-space points (flat) are exact.
    rel = 1e-3 if export.layout == "instancer" else 1e-6
    assert row["volume"] / mpu**3 == pytest.approx(expected, rel=rel)
    # Every tile where it belongs: the vertex centroids match the OBJ objects' one to one.
    got = np.array(sorted(map(tuple, np.round(np.array(row["centroids"]) / mpu, 4))))
    want = np.array(sorted(tuple(np.round(np.mean(v, axis=0), 4)) for v, _ in objects.values()))
    assert np.allclose(got, want, atol=2e-4)
