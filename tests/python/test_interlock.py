"""`Assembly.interlock`: the kernel's interlocking analysis from Python (the CLI's
`tessera interlock`), its witness motions, its named errors; and `Assembly.shrunk`."""

import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

import tessera

ROOT = Path(__file__).resolve().parents[2]
#: The keys of `tessera interlock --report` (docs/interlocking.md).
REPORT_KEYS = {
    "interlocked",
    "fixed",
    "free",
    "contacts",
    "contact_points",
    "length_unit",
    "max_opening",
    "sliding_modes",
    "sliding_margin",
    "sliding_modes_capped",
    "witness",
    "single",
}


@pytest.fixture(scope="module")
def hqh3() -> tessera.Assembly:
    a = tessera.generate("hex-quad-hex")
    a.set_grid(3, 3)
    return a


@pytest.fixture(scope="module")
def scutoid3() -> tessera.Assembly:
    return tessera.generate("scutoid", (3, 3))


def inner_cell_names(assembly: tessera.Assembly) -> list[str]:
    nx, ny = assembly.grid
    return [i.name for i in assembly.instances() if 0 < i.cell[0] < nx - 1 and 0 < i.cell[1] < ny - 1]


def test_hex_quad_hex_3x3_interlocks_with_the_ring_held(hqh3: tessera.Assembly) -> None:
    result = hqh3.interlock()
    assert result.interlocked
    assert result.witness is None and result.moving == []
    # The ring frame holds every cell but the middle one.
    assert result.free == inner_cell_names(hqh3)
    assert sorted(result.fixed + result.free) == sorted(hqh3.instance_names())
    assert result.sliding_margin > 0.0 and result.max_opening == 0.0
    assert len(result.single) == len(result.free)
    assert not any(t.free for t in result.single)
    assert "interlocked: true" in result.summary()


def test_the_report_has_the_cli_keys(hqh3: tessera.Assembly) -> None:
    result = hqh3.interlock(single=False)
    d = result.to_dict()
    assert set(d) == REPORT_KEYS
    assert d == json.loads(result.to_json())
    assert d["interlocked"] is result.interlocked and d["free"] == result.free
    assert d["single"] == []


def cli() -> Path | None:
    path = Path(os.environ.get("TESSERA_CLI", ROOT / "target" / "release" / "tessera"))
    return path if path.is_file() else None


@pytest.mark.skipif(cli() is None, reason="no tessera CLI built (cargo build --release -p tessera-core)")
@pytest.mark.parametrize("preset", ["scutoid", "pent-quad-pent"])
def test_the_report_equals_the_cli_report(preset: str, tmp_path: Path) -> None:
    out = tmp_path / "lock.json"
    run = subprocess.run(
        [str(cli()), "interlock", preset, "--grid", "3x3", "--report", str(out)],
        check=False,
        capture_output=True,
    )
    result = tessera.generate(preset, (3, 3)).interlock()
    # Exit status 0: interlocked, 3: not (1 would be an error).
    assert run.returncode == (0 if result.interlocked else 3), run.stderr
    assert result.to_json() == out.read_text()


def test_scutoid_3x3_has_a_witness(scutoid3: tessera.Assembly) -> None:
    result = scutoid3.interlock()
    assert not result.interlocked
    witness = result.witness
    assert witness is not None and witness.kind in ("opening", "sliding")
    assert witness.moving, "a witness moves some tile"
    assert result.moving == [m.tile for m in witness.moving]
    assert set(result.moving) <= set(result.free)
    assert witness.penetration < 1e-6
    if witness.kind == "opening":
        assert witness.opening and all(o.rate > 0.0 for o in witness.opening)
        assert result.max_opening > 0.0
    else:
        assert witness.opening == [] and result.sliding_modes >= 1
    # Scaled so that the largest component (rotations times the length unit) is 1.
    largest = max(
        max(np.abs(m.velocity).max(), result.length_unit * np.abs(m.angular).max()) for m in witness.moving
    )
    assert largest == pytest.approx(1.0, rel=1e-9)
    d = result.to_dict()["witness"]
    assert [m["tile"] for m in d["moving"]] == result.moving
    assert d["moving"][0]["twist"]["velocity"] == list(witness.moving[0].velocity)


def test_motion_matrices_are_the_rigid_motions_of_the_twists(scutoid3: tessera.Assembly) -> None:
    witness = scutoid3.interlock(single=False).witness
    assert witness is not None
    for motion in witness.moving:
        assert np.array_equal(motion.matrix(0.0), np.eye(4))
        t = 0.05
        m = motion.matrix(t)
        r = m[:3, :3]
        assert np.allclose(r @ r.T, np.eye(3), atol=1e-12) and np.linalg.det(r) == pytest.approx(1.0)
        assert np.allclose(m[3], [0, 0, 0, 1])
        ref = np.array(motion.reference)
        moved = r @ ref + m[:3, 3]
        assert np.allclose(moved, ref + t * np.array(motion.velocity), atol=1e-12)
        # First order: a point p moves by t (v + w x (p - ref)).
        p = ref + np.array([0.1, -0.2, 0.05])
        first = p + t * (np.array(motion.velocity) + np.cross(motion.angular, p - ref))
        assert np.allclose(r @ p + m[:3, 3], first, atol=1e-3 * t)


def test_boundary_and_named_frames(hqh3: tessera.Assembly) -> None:
    boundary = hqh3.interlock(fixed="boundary", single=False)
    ring = hqh3.interlock(fixed="ring", single=False)
    # The outer ring of tiles is a subset of the outer ring of cells.
    assert set(boundary.fixed) < set(ring.fixed)
    named = hqh3.interlock(fixed=ring.fixed, single=False)
    assert named.to_json() == ring.to_json()
    assert hqh3.interlock(fixed=tuple(ring.fixed), single=False).free == ring.free


def test_no_free_tile_on_a_1x1_ring() -> None:
    one = tessera.generate("hex-quad-hex")
    with pytest.raises(tessera.NoFreeTileError) as info:
        one.interlock()
    assert isinstance(info.value, tessera.InterlockError)
    assert isinstance(info.value, tessera.InputError) and isinstance(info.value, ValueError)
    assert "no free tile" in str(info.value)
    with pytest.raises(tessera.NoFreeTileError):
        one.interlock(fixed=one.instance_names())


def test_unknown_tile_names_the_pattern(hqh3: tessera.Assembly) -> None:
    with pytest.raises(tessera.UnknownTileError) as info:
        hqh3.interlock(fixed=["tile_0_0_0", "no_such_tile"])
    assert info.value.name == "no_such_tile"
    assert info.value.count == len(hqh3.instance_names())
    assert info.value.example in hqh3.instance_names()


def test_no_fixed_tile(hqh3: tessera.Assembly) -> None:
    with pytest.raises(tessera.NoFixedTileError):
        hqh3.interlock(fixed=[])


def test_bad_frame_arguments(hqh3: tessera.Assembly) -> None:
    with pytest.raises(tessera.InputError, match="ring"):
        hqh3.interlock(fixed="sideways")
    with pytest.raises(tessera.InputError):
        hqh3.interlock(fixed=[1, 2])  # type: ignore[list-item]
    with pytest.raises(tessera.InputError):
        hqh3.interlock(progress=42)  # type: ignore[arg-type]


def test_error_classes_are_interlock_errors() -> None:
    for cls in (
        tessera.NoTilesError,
        tessera.NoFixedTileError,
        tessera.NoFreeTileError,
        tessera.NoContactError,
        tessera.UnknownTileError,
    ):
        assert issubclass(cls, tessera.InterlockError) and issubclass(cls, tessera.TesseraError), cls
        assert cls.__module__ == "tessera"


def test_progress_and_cancel(hqh3: tessera.Assembly) -> None:
    seen: list[float] = []
    hqh3.interlock(progress=seen.append)
    assert seen and seen[-1] == 1.0 and seen == sorted(seen)
    token = tessera.CancelToken()
    token.cancel()
    with pytest.raises(tessera.CancelledError):
        hqh3.interlock(cancel=token)


def test_the_verdict_does_not_depend_on_threads(scutoid3: tessera.Assembly) -> None:
    assert scutoid3.interlock(threads=1).to_json() == scutoid3.interlock(threads=2).to_json()


# ----------------------------------------------------------------------------- shrunk


def test_shrunk_tiles_are_the_exported_clearance(tmp_path: Path) -> None:
    a = tessera.generate("hex-quad-hex", (2, 1))
    gap = 0.01
    s = a.shrunk(gap)
    assert len(s) == len(a) and s.grid == a.grid and s.recipe == a.recipe
    assert not s.tiling and a.tiling
    assert s.report()["clearance"] == gap and a.report()["clearance"] == 0.0
    for before, after in zip(a.tiles, s.tiles, strict=True):
        assert after.volume < before.volume
        assert after.check().valid
        # One shrink per printed shape: a tile triangulated like its shape's representative
        # keeps its own triangles; one with other diagonals gets the representative's. Either
        # way the same vertex and triangle counts (no edge collapses at 1 %) and neighbours.
        assert len(after.vertices) == len(before.vertices) and len(after.triangles) == len(before.triangles)
        assert {tuple(n) for n in after.neighbors} == {tuple(n) for n in before.neighbors}
    assert np.array_equal(a.tiles[0].triangles, s.tiles[0].triangles)
    assert np.array_equal(a.tiles[0].neighbors, s.tiles[0].neighbors)
    # The same geometry as the exporter's clearance (the kernel's one offset).
    a.export(tmp_path / "a.obj", clearance=gap)
    s.export(tmp_path / "s.obj")
    assert (tmp_path / "a.obj").read_bytes() == (tmp_path / "s.obj").read_bytes()
    # The original is untouched.
    assert a.volume == pytest.approx(np.prod(a.domain) * 2, rel=1e-9)


def test_shrunk_rejects_bad_gaps(hqh: tessera.Assembly) -> None:
    for gap in (-0.1, float("nan"), float("inf")):
        with pytest.raises(tessera.InputError):
            hqh.shrunk(gap)
    with pytest.raises(tessera.InputError, match="clearance of tile"):
        hqh.shrunk(10.0)
    zero = hqh.shrunk(0.0)
    assert zero.tiling and all(np.array_equal(x.vertices, y.vertices) for x, y in zip(hqh.tiles, zero.tiles))
