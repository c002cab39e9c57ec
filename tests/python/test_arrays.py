"""Tiles as numpy arrays: dtypes, shapes, layout, the neighbour encoding, and the invariants
(closed tiles whose volumes add up to W*H*T)."""

import math

import numpy as np
import pytest

import tessera


def test_arrays_have_documented_dtypes_shapes_and_layout(hqh: tessera.Assembly) -> None:
    for tile in hqh.tiles:
        v, t, n = tile.vertices, tile.triangles, tile.neighbors
        assert v.dtype == np.float64 and v.ndim == 2 and v.shape[1] == 3 and v.shape[0] > 0
        assert t.dtype == np.uint32 and t.ndim == 2 and t.shape[1] == 3
        assert n.dtype == np.int64 and n.shape == (t.shape[0], 4)
        for a in (v, t, n):
            assert a.flags["C_CONTIGUOUS"]
            assert not a.flags["WRITEABLE"]
        assert int(t.max()) < v.shape[0]
        assert np.isfinite(v).all()


def test_arrays_are_read_only_and_cached(hqh: tessera.Assembly) -> None:
    tile = hqh.tiles[0]
    assert tile.vertices is tile.vertices
    assert hqh.tiles[0] is tile
    with pytest.raises(ValueError):
        tile.vertices[0, 0] = 1.0
    copy = tile.vertices.copy()
    copy[0, 0] += 1.0
    assert tile.vertices[0, 0] != copy[0, 0]


def test_volumes_add_up_to_the_domain(hqh: tessera.Assembly) -> None:
    w, h, t = hqh.domain
    total = sum(tile.volume for tile in hqh.tiles)
    assert math.isclose(total, w * h * t, rel_tol=1e-9)
    assert all(tile.volume > 0 for tile in hqh.tiles)
    assert math.isclose(hqh.volume, total * hqh.grid[0] * hqh.grid[1], rel_tol=1e-12)


def test_volume_from_the_arrays_matches_the_kernel(hqh: tessera.Assembly) -> None:
    for tile in hqh.tiles:
        p = tile.vertices[tile.triangles.astype(np.int64)]
        volume = np.einsum("ij,ij->i", p[:, 0], np.cross(p[:, 1], p[:, 2])).sum() / 6.0
        assert math.isclose(volume, tile.volume, rel_tol=1e-9)


def test_every_tile_checks_closed_manifold_outward(hqh: tessera.Assembly) -> None:
    for tile in hqh.tiles:
        check = tile.check()
        assert check.closed and check.manifold and check.outward and check.valid
        assert check.components == 1
        assert math.isclose(check.volume, tile.volume, rel_tol=1e-12)
        assert check.to_dict()["closed"] is True


def test_neighbor_encoding(hqh: tessera.Assembly) -> None:
    """Caps are BOTTOM/TOP with zero offsets and lie at z = 0 / z = T; other faces name a tile
    of the domain, and each interface face has its mirror in that tile."""
    _, _, thickness = hqh.domain
    assert (tessera.BOTTOM, tessera.TOP) == (-1, -2)
    w, h, t = hqh.domain
    period = np.array([w, h, t])
    for tile in hqh.tiles:
        n, tri, v = tile.neighbors, tile.triangles.astype(np.int64), tile.vertices
        caps = n[:, 0] < 0
        assert set(np.unique(n[caps, 0])) <= {tessera.BOTTOM, tessera.TOP}
        assert (n[caps, 1:] == 0).all()
        z = v[tri][:, :, 2]
        assert np.allclose(z[n[:, 0] == tessera.BOTTOM], 0.0)
        assert np.allclose(z[n[:, 0] == tessera.TOP], thickness)
        assert ((n[~caps, 0] >= 0) & (n[~caps, 0] < len(hqh))).all()
        # Mirror faces: the face's vertex set, moved into the neighbour's frame, is a face there.
        for k in np.flatnonzero(~caps)[:20]:
            other = hqh.tiles[int(n[k, 0])]
            moved = v[tri[k]] - n[k, 1:] * period
            ov, ot = other.vertices, other.triangles.astype(np.int64)
            d = np.abs(ov[ot][:, :, None, :] - moved[None, None, :, :]).max(axis=-1)
            assert (d.min(axis=1) < 1e-9).all(axis=1).any(), f"tile {tile.index} face {k}"


def test_placed_tiles_are_translated_copies(hqh: tessera.Assembly) -> None:
    a = tessera.generate("hex-quad-hex", (2, 3))
    w, h, _ = a.domain
    placed = a.placed_tiles()
    assert len(placed) == 2 * 3 * len(a)
    assert [name for name, _ in placed] == a.instance_names()
    for inst, (name, tile) in zip(a.instances(), placed):
        assert inst.name == name
        assert inst.translation == (inst.cell[0] * w, inst.cell[1] * h, 0.0)
        base = a.tiles[inst.tile]
        assert np.allclose(tile.vertices, base.vertices + np.array(inst.translation), atol=1e-12)
        assert np.array_equal(tile.triangles, base.triangles)
    assert placed[-1][0] == f"tile_{len(a) - 1}_1_2"
    assert tessera.generate("hex-quad-hex").instance_names()[0] == "tile_0"


def test_set_grid_changes_placements_not_tiles() -> None:
    a = tessera.generate("pent-quad-pent")
    tiles = a.tiles
    a.set_grid(3, 2)
    assert a.grid == (3, 2)
    assert len(a.instances()) == 6 * len(a)
    assert a.tiles[0] is tiles[0]
    w, h, t = a.domain
    assert math.isclose(a.volume, 6 * w * h * t, rel_tol=1e-9)
