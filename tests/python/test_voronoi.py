"""`tessera.voronoi_cells`: the raw 3D Voronoi engine from Python, checked against oracles
written here (a lattice whose cells are known, and a count of grid points by nearest site
with numpy), not against the engine itself."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import tessera


def cells_of(npz: dict) -> list[dict]:
    """Per cell: its volume and faces (neighbour, image, polygon) from the NPZ arrays."""
    out = []
    vo, fo, fvo = npz["vertex_offsets"], npz["face_offsets"], npz["face_vertex_offsets"]
    for i in range(len(npz["volume"])):
        verts = npz["vertices"][vo[i] : vo[i + 1]]
        faces = []
        for f in range(fo[i], fo[i + 1]):
            ring = npz["face_vertices"][fvo[f] : fvo[f + 1]] - vo[i]
            faces.append((int(npz["face_neighbor"][f]), tuple(npz["face_image"][f]), verts[ring]))
        out.append({"volume": float(npz["volume"][i]), "faces": faces})
    return out


def polygon_area(p: np.ndarray) -> float:
    return 0.5 * float(np.linalg.norm(sum(np.cross(p[k], p[(k + 1) % len(p)]) for k in range(len(p)))))


def test_a_cubic_lattice_gives_cubes(tmp_path: Path) -> None:
    g = (np.arange(4) + 0.5) / 4
    points = np.array([[x, y, z] for x in g for y in g for z in g])
    written = tessera.voronoi_cells(tmp_path / "c.npz", points, (1.0, 1.0, 1.0), periodic="xyz")
    assert written["cells"] == 64 and abs(written["volume"] - 1.0) < 1e-12
    with np.load(tmp_path / "c.npz") as npz:
        cells = cells_of(dict(npz))
        assert list(npz["periodic"]) == [True, True, True]
    for cell in cells:
        assert abs(cell["volume"] - 1 / 64) < 1e-15
        assert len(cell["faces"]) == 6
        for _, _, polygon in cell["faces"]:
            assert len(polygon) == 4 and abs(polygon_area(polygon) - 1 / 16) < 1e-14


@pytest.mark.parametrize("periodic", ["xy", "xyz"])
def test_volumes_agree_with_counting_grid_points_by_nearest_site(tmp_path: Path, periodic: str) -> None:
    rng = np.random.default_rng(7)
    size = np.array([1.0, 1.2, 0.8])
    points = rng.random((20, 3)) * size
    written = tessera.voronoi_cells(tmp_path / "r.npz", points, tuple(size), periodic=periodic, threads=2)
    assert abs(written["volume"] - size.prod()) < 1e-12
    with np.load(tmp_path / "r.npz") as npz:
        volume = npz["volume"]
        neighbor, image = npz["face_neighbor"], npz["face_image"]
        fo = npz["face_offsets"]
    # Oracle: the nearest site of each point of a 72^3 grid (cell centres), distances by the
    # minimum image along the periodic axes.
    n = 72
    axes = [(np.arange(n) + 0.5) / n * s for s in size]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    wrap = np.array([True, True, periodic == "xyz"])
    nearest = np.empty(len(grid), dtype=int)
    for start in range(0, len(grid), 65536):
        d = grid[start : start + 65536, None, :] - points[None, :, :]
        d = np.where(wrap, d - size * np.round(d / size), d)
        nearest[start : start + 65536] = np.argmin((d * d).sum(axis=-1), axis=1)
    counted = np.bincount(nearest, minlength=len(points)) / len(grid) * size.prod()
    err = np.abs(counted - volume) / volume
    assert err.max() < 5e-3, err.max()  # measured 4.7e-4 (xy), 1.1e-3 (xyz)
    # Walls only where z is not periodic.
    walls = int((neighbor < 0).sum())
    assert (walls > 0) == (periodic == "xy")
    # Symmetric neighbours: a face i -> j through image o has a face j -> i through -o.
    owner = np.repeat(np.arange(len(points)), np.diff(fo))
    pairs = {(int(i), int(j), tuple(o)) for i, j, o in zip(owner, neighbor, image) if j >= 0}
    assert all((j, i, tuple(-np.array(o))) in pairs for i, j, o in pairs)


def test_json_and_npz_hold_the_same_cells(tmp_path: Path) -> None:
    rng = np.random.default_rng(3)
    points = rng.random((30, 3))
    tessera.voronoi_cells(tmp_path / "c.json", points, (1.0, 1.0, 1.0))
    tessera.voronoi_cells(tmp_path / "c.npz", points, (1.0, 1.0, 1.0), threads=1)
    doc = json.loads((tmp_path / "c.json").read_text())
    with np.load(tmp_path / "c.npz") as npz:
        assert np.array_equal(npz["volume"], [c["volume"] for c in doc["cells"]])
        assert doc["periodic"] == "xy" and list(npz["periodic"]) == [True, True, False]


def test_bad_input_is_named_and_writes_nothing(tmp_path: Path) -> None:
    good = np.random.default_rng(1).random((5, 3))
    cases = [
        (tmp_path / "a.txt", good, (1.0, 1.0, 1.0), "xy", "ending in .json"),
        (tmp_path / "a.npz", good[:, :2], (1.0, 1.0, 1.0), "xy", "shape"),
        (tmp_path / "a.npz", "points", (1.0, 1.0, 1.0), "xy", "points"),
        (tmp_path / "a.npz", good, (1.0, 1.0, 1.0), "z", "periodic"),
        (tmp_path / "a.npz", np.vstack([good, good[:1]]), (1.0, 1.0, 1.0), "xy", "coincide"),
    ]
    for path, points, domain, periodic, words in cases:
        with pytest.raises(tessera.InputError, match=words):
            tessera.voronoi_cells(path, points, domain, periodic=periodic)
    with pytest.raises(tessera.DomainError):
        tessera.voronoi_cells(tmp_path / "a.npz", good, (1.0, -1.0, 1.0))
    with pytest.raises(tessera.WriteError):
        tessera.voronoi_cells(tmp_path / "missing" / "a.npz", good, (1.0, 1.0, 1.0))
    assert list(tmp_path.iterdir()) == []


def test_a_cancelled_write_leaves_no_file(tmp_path: Path) -> None:
    token = tessera.CancelToken()
    token.cancel()
    points = np.random.default_rng(2).random((2000, 3))
    with pytest.raises(tessera.CancelledError):
        tessera.voronoi_cells(tmp_path / "c.npz", points, (1.0, 1.0, 1.0), cancel=token)
    assert list(tmp_path.iterdir()) == []
