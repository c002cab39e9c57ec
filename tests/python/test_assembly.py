"""Assemblies from curves and sites files, their report, congruence classes, events, and the
exporters."""

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
from conftest import same_arrays
from test_jobs import SITES

import tessera


def test_curves_and_sites_json_make_the_same_loft() -> None:
    spec = json.loads(SITES)
    curves = [np.array(c["points"]) for c in spec["curves"]]
    a = tessera.from_curves(curves, tuple(spec["domain"]["size"]))
    b = tessera.from_sites(SITES)
    assert same_arrays(a, b)
    assert a.recipe is None and a.tiling
    report = a.report()
    assert report["valid"] and report["tile_count"] == 4
    assert [e.valence for e in a.events] == [4] * len(a.events) and a.events
    assert all(0.0 < e.z < 1.0 and len(e.sites) >= 4 for e in a.events)
    assert a.layers[0] == 0.0 and a.layers[-1] == 1.0 and a.layers == sorted(a.layers)


def test_sites_from_a_path(tmp_path: Path) -> None:
    path = tmp_path / "sites.json"
    path.write_text(SITES)
    assert same_arrays(tessera.from_sites(path, grid=(2, 1)), tessera.from_sites(str(path)))
    assert tessera.from_sites(path, grid=(2, 1)).grid == (2, 1)


def test_hermite_curves_fill_the_domain() -> None:
    w = h = 2.0
    curves = [
        [[x, y, 0.0], [x + 0.2, y, 0.5], [x, y, 1.0]]
        for x, y in [(0.25, 0.25), (1.25, 0.25), (0.75, 1.25), (1.75, 1.25)]
    ]
    for interpolation in ("linear", "hermite"):
        a = tessera.from_curves(curves, (w, h, 1.0), interpolation=interpolation, tolerance=1e-4)
        assert math.isclose(sum(t.volume for t in a.tiles), w * h, rel_tol=1e-9)
        assert all(t.check().valid for t in a.tiles)


def test_report_has_the_cli_fields(hqh: tessera.Assembly) -> None:
    a = tessera.generate("hex-quad-hex", (3, 2))
    r = a.report()
    assert set(r) == {
        "valid", "domain", "grid", "tiling", "tile_count", "instances", "triangles", "volume_sum",
        "domain_volume", "volume_error", "unique_shapes", "layers", "topology_events",
        "clearance", "recipe", "tiles",
    }
    assert r["valid"] and r["grid"] == [3, 2] and r["instances"] == 6 * len(a)
    assert r["tile_count"] == len(a.tiles) and r["triangles"] == a.triangle_count
    assert r["domain"]["size"] == list(a.domain)
    assert r["unique_shapes"] == len(a.shape_classes())
    assert r["layers"] == len(a.layers) and len(r["topology_events"]) == len(a.events)
    assert r["recipe"] == a.recipe
    assert [t["volume"] for t in r["tiles"]] == [t.volume for t in a.tiles]


def matches(p: np.ndarray, q: np.ndarray, tol: float) -> bool:
    """Whether the point sets p and q coincide within tol (each point of one near the other)."""
    d = np.linalg.norm(p[:, None, :] - q[None, :, :], axis=-1)
    return bool(d.min(axis=1).max() < tol and d.min(axis=0).max() < tol)


@pytest.mark.parametrize("preset", ["hex-quad-hex", "pent-quad-pent"])
def test_shape_class_maps_carry_the_prototype_onto_each_member(preset: str) -> None:
    a = tessera.generate(preset)
    classes = a.shape_classes()
    shape_of = a.shape_of()
    assert sorted(m.tile for c in classes for m in c.members) == list(range(len(a)))
    assert a.report()["unique_shapes"] == len(classes)
    tol = 1e-6 * math.dist((0, 0, 0), a.domain)
    for k, c in enumerate(classes):
        proto = a.tiles[c.prototype].vertices
        for m in c.members:
            assert shape_of[m.tile] == k
            r, t = m.rotation, m.translation
            assert r.shape == (3, 3) and t.shape == (3,)
            assert np.allclose(r @ r.T, np.eye(3), atol=1e-9)
            assert m.mirror == (np.linalg.det(r) < 0)
            assert matches(proto @ r.T + t, a.tiles[m.tile].vertices, tol)
            h = np.c_[proto, np.ones(len(proto))] @ m.matrix.T
            assert np.allclose(h[:, :3], proto @ r.T + t) and np.allclose(h[:, 3], 1.0)
        assert any(m.tile == c.prototype and np.allclose(m.rotation, np.eye(3)) for m in c.members)


def test_obj_round_trip_has_one_object_per_placed_tile(tmp_path: Path) -> None:
    a = tessera.generate("hex-quad-hex", (2, 2))
    path = tmp_path / "tiles.obj"
    a.export(path)
    text = path.read_text()
    objects = re.findall(r"^o (\S+)$", text, flags=re.M)
    assert objects == a.instance_names() and len(objects) == 4 * len(a)
    vertices = len(re.findall(r"^v ", text, flags=re.M))
    faces = len(re.findall(r"^f ", text, flags=re.M))
    assert vertices == 4 * sum(len(t.vertices) for t in a.tiles)
    assert faces == 4 * a.triangle_count
    assert sorted(p.name for p in tmp_path.iterdir()) == ["tiles.obj"]


@pytest.mark.parametrize("extension", ["stl", "ply", "3mf", "OBJ"])
def test_every_format_is_written(hqh: tessera.Assembly, tmp_path: Path, extension: str) -> None:
    path = tmp_path / f"tiles.{extension}"
    hqh.export(str(path))
    assert path.stat().st_size > 0
    if extension == "stl":
        # Binary STL: 80-byte header, count, 50 bytes per triangle.
        assert path.stat().st_size == 84 + 50 * hqh.triangle_count


def test_clearance_shrinks_the_exported_tiles(hqh: tessera.Assembly, tmp_path: Path) -> None:
    plain, shrunk = tmp_path / "plain.obj", tmp_path / "shrunk.obj"
    hqh.export(plain)
    hqh.export(shrunk, clearance=0.01)

    def extent(path: Path) -> np.ndarray:
        v = np.array([list(map(float, l.split()[1:4])) for l in path.read_text().splitlines() if l.startswith("v ")])
        return np.ptp(v, axis=0)

    # The shared faces move in (the outline shrinks); the caps stay (the slab keeps its height).
    assert (extent(shrunk)[:2] < extent(plain)[:2]).all()
    assert extent(shrunk)[2] == extent(plain)[2]
    assert len(re.findall(r"^o ", shrunk.read_text(), flags=re.M)) == len(hqh)


def test_reprs_are_informative(hqh: tessera.Assembly) -> None:
    assert "hex-quad-hex" in repr(hqh) and "16 tiles" in repr(hqh)
    assert repr(hqh.tiles[0]).startswith("Tile(0,")
    assert "valence" in repr(hqh.events[0])
    assert repr(tessera.presets()[0]).startswith("PresetSpec(")
