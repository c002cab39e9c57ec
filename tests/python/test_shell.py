"""`Assembly.shell`: an assembly mapped onto a curved shell from Python. The checks are
computed here with numpy: every mapped tile closed and outward, its points inside the
spherical shell it was mapped into, the placement plan reproducing every mapped tile from
its prototype, the exports read back (OBJ by hand, USD with pxr), the analyses and the
named errors."""

from pathlib import Path

import numpy as np
import pytest

import tessera


@pytest.fixture(scope="module")
def dome() -> tessera.Shell:
    a = tessera.generate("pa2d", grid=(9, 2))
    return a.shell("sphere", radius=3.8, angle=80, tolerance=0.02)


def signed_volume(v: np.ndarray, t: np.ndarray) -> float:
    a, b, c = v[t[:, 0]], v[t[:, 1]], v[t[:, 2]]
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def closed(t: np.ndarray) -> bool:
    """Every directed edge once and its reverse once."""
    edges = np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]])
    directed = {tuple(e) for e in edges.tolist()}
    return len(directed) == len(edges) and all((b, a) in directed for a, b in directed)


def test_a_dome_is_closed_tiles_inside_its_spherical_shell(dome: tessera.Shell) -> None:
    assert len(dome) == 72 and dome.kind == "sphere" and dome.closed == (True, False)
    assert dome.spec == "sphere:radius=3.8,angle=80,tolerance=0.02"
    total = 0.0
    for i in range(len(dome)):
        v, t = dome.mesh(i)
        assert not v.flags.writeable
        assert closed(t), dome.names[i]
        vol = signed_volume(v, t)
        assert vol > 0, dome.names[i]
        total += vol
        # Inside the spherical shell of mid-radius 3.8 and thickness 1; below the rim by at
        # most a domain's height (tiles of the first row reach past the grid's outline).
        r = np.linalg.norm(v, axis=1)
        assert r.min() >= 3.3 - 1e-9 and r.max() <= 4.3 + 1e-9, dome.names[i]
        polar = np.degrees(np.arccos(v[:, 2] / r))
        assert polar.max() <= 80 + np.degrees(2.0 / 3.8) + 1e-6
    assert total == pytest.approx(dome.volume, rel=1e-9)
    report = dome.report()
    assert report["valid"] and report["tiles"] == 72 and report["broken"] == []
    assert dome.mesh("tile_0_0_0")[0].shape == dome.mesh(0)[0].shape
    with pytest.raises(tessera.UnknownTileError):
        dome.mesh("tile_99")


def test_the_spec_and_keywords_give_the_same_shell(dome: tessera.Shell) -> None:
    a = tessera.generate("pa2d", grid=(9, 2))
    again = a.shell("sphere:radius=3.8,angle=80,tolerance=0.02")
    assert again.names == dome.names
    for i in (0, 40, 71):
        assert np.array_equal(again.mesh(i)[0], dome.mesh(i)[0])


def test_the_scene_places_every_tile_from_one_prototype_per_ring(dome: tessera.Shell) -> None:
    scene = dome.scene()
    assert len(scene.prototypes) == dome.report()["unique_shapes"]
    # One shape per tile of the domain and ring of cells at most (4 tiles, 2 rows).
    assert len(scene.prototypes) <= 8
    for k, placement in enumerate(scene.placements):
        proto = scene.prototypes[placement.shape]
        local = proto.mirrored_vertices if placement.mirror else proto.vertices
        m = placement.matrix
        placed = local @ m[:3, :3].T + m[:3, 3]
        v, _ = dome.mesh(k)
        assert placed.shape == v.shape
        # Every placed point on a vertex of the mapped tile (nearest, by broadcasting).
        d = np.linalg.norm(placed[:, None, :] - v[None, :, :], axis=2).min(axis=1)
        assert d.max() < 1e-6, (placement.name, d.max())


def mesh_edges(t: np.ndarray) -> dict[tuple[int, int], list[int]]:
    """Each undirected edge (smaller vertex first) with the triangles on it."""
    out: dict[tuple[int, int], list[int]] = {}
    for k, tri in enumerate(t.tolist()):
        for a, b in ((tri[0], tri[1]), (tri[1], tri[2]), (tri[2], tri[0])):
            out.setdefault((min(a, b), max(a, b)), []).append(k)
    return out


def test_the_outlines_of_mapped_tiles_are_their_edges_and_creases(dome: tessera.Shell) -> None:
    # The mapped pa2d tiles are polyhedral: every mesh edge where the triangles meet at more
    # than the crease angle (normals computed here) is drawn, and only mesh edges are, far
    # fewer than all of them (the curved faces' refinement is not drawn).
    cos = np.cos(np.radians(tessera.CREASE_DEGREES))
    for k, proto in enumerate(dome.scene().prototypes):
        v, t = proto.vertices, proto.triangles.astype(np.int64)
        n = np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]])
        n /= np.linalg.norm(n, axis=1)[:, None]
        edges = mesh_edges(t)
        drawn = {tuple(e) for e in proto.edges.tolist()}
        assert drawn and drawn <= set(edges), k
        assert len(drawn) < len(edges) / 2, (k, len(drawn), len(edges))
        creases = {e for e, tris in edges.items() if len(tris) == 2 and n[tris[0]] @ n[tris[1]] < cos}
        assert creases <= drawn, (k, len(creases - drawn))
        assert proto.edges.dtype == np.uint32 and proto.edges.shape[1] == 2


def test_the_dome_held_at_its_rim_interlocks(dome: tessera.Shell) -> None:
    result = dome.interlock(single=False)
    assert result.interlocked
    assert len(result.fixed) == 9 and all(n.endswith("_0") for n in result.fixed)
    blocks = dome.blocks()
    assert blocks.names == dome.names
    loose = blocks.interlock(fixed=[result.fixed[0]], single=False)
    assert not loose.interlocked and loose.witness is not None


def test_exports_read_back(dome: tessera.Shell, tmp_path: Path) -> None:
    obj = tmp_path / "dome.obj"
    dome.export(obj)
    objects = [line.split()[1] for line in obj.read_text().splitlines() if line.startswith("o ")]
    assert objects == dome.names
    if tessera.usd_available():
        from pxr import Usd, UsdGeom

        usda = tmp_path / "dome.usda"
        dome.export(usda, units="m")
        stage = Usd.Stage.Open(str(usda))
        world = stage.GetPrimAtPath("/World")
        assert world.GetAttribute("tessera:shell").Get() == dome.spec
        assert UsdGeom.GetStageMetersPerUnit(stage) == 1.0
        instancer = UsdGeom.PointInstancer(stage.GetPrimAtPath("/World/Tiles"))
        assert len(instancer.GetProtoIndicesAttr().Get()) == 72
        assert len(instancer.GetPrototypesRel().GetTargets()) == dome.report()["unique_shapes"]


def test_bad_specs_are_named_shell_errors() -> None:
    a = tessera.generate("pa2d", grid=(4, 2))
    with pytest.raises(tessera.ShellError, match="nx = 9..10 fit") as info:
        a.shell("cylinder", radius=3, turn="full")
    assert info.value.kind == "cylinder" and info.value.key == "grid"
    with pytest.raises(tessera.ShellError, match="unknown kind") as info:
        a.shell("cone")
    assert info.value.key == "kind"
    with pytest.raises(tessera.ShellError, match="pole"):
        a.shell("sphere:radius=3,angle=60")
    token = tessera.CancelToken()
    token.cancel()
    with pytest.raises(tessera.CancelledError):
        a.shell("cylinder", radius=2, cancel=token)


def test_a_tile_of_a_vault_pushed_in_fem_is_in_equilibrium() -> None:
    """`tessera.fem` on a shell's blocks (CalculiX for real): the crown tile of a cylinder
    vault pushed down with the others held reaches the prescribed displacement, and the
    contact forces on it balance the load (static equilibrium of the free body)."""
    from tessera import fem

    shell = tessera.generate("pa2d", grid=(3, 1)).shell("cylinder", radius=4, tolerance=0.05)
    result = fem.analyse(
        shell.blocks(), load=fem.Load("tile_1_1_0", displacement=(0.0, 0.0, -0.01)), fixed="others", size=0.4
    )
    assert result.converged and result.loaded == "tile_1_1_0"
    (loaded,) = [t for t in result.tiles if t.name == "tile_1_1_0"]
    assert 0.01 * (1 - 1e-6) <= loaded.max_displacement < 0.05
    assert result.reaction[2] < 0 and loaded.max_von_mises > 0
    forces = [c["force"] for c in loaded.contacts]
    assert forces and all(f is not None for f in forces)
    total = np.sum(np.asarray(forces, dtype=float), axis=0) + np.asarray(result.reaction)
    assert np.linalg.norm(total) <= 0.05 * np.linalg.norm(result.reaction), (total, result.reaction)


def faceted_vault(n: int = 24, m: int = 6, radius: float = 4.0, sweep: float = np.radians(120), length: float = 6.0):
    """A faceted vault as a host holds it: points, triangles, UV corners per triangle."""
    i, j = np.meshgrid(np.arange(n + 1), np.arange(m + 1))
    th = (i / n - 0.5) * sweep
    points = np.stack([radius * np.sin(th), length * j / m, radius * np.cos(th)], axis=-1).reshape(-1, 3)
    uv = np.stack([i / n, j / m], axis=-1).reshape(-1, 2)
    a = (j[:-1, :-1] * (n + 1) + i[:-1, :-1]).ravel()
    quads = np.stack([a, a + 1, a + n + 2, a + n + 1], axis=-1)
    triangles = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])
    return points, triangles, uv[triangles].reshape(-1, 2), uv


def test_a_host_surface_is_tiled_as_its_obj_file(tmp_path: Path) -> None:
    a = tessera.generate("pa2d", grid=(4, 2))
    points, triangles, corners, uv = faceted_vault()
    s = a.shell("surface", vertices=points, triangles=triangles, uvs=corners, thickness=0.5, name="vault")
    assert s.kind == "surface" and s.spec == "surface:mesh=vault,thickness=0.5" and len(s) == 32
    for i in range(len(s)):
        v, t = s.mesh(i)
        assert closed(t) and signed_volume(v, t) > 0, s.names[i]
    # The same surface as an OBJ file with its UV map: the same tiles, point for point.
    obj = tmp_path / "vault.obj"
    lines = [f"v {x!r} {y!r} {z!r}" for x, y, z in points.tolist()]
    lines += [f"vt {u!r} {v!r}" for u, v in uv.tolist()]
    lines += [f"f {p + 1}/{p + 1} {q + 1}/{q + 1} {r + 1}/{r + 1}" for p, q, r in triangles.tolist()]
    obj.write_text("\n".join(lines) + "\n")
    f = a.shell(f"surface:file={obj},thickness=0.5")
    assert f.spec == f"surface:file={obj},thickness=0.5"
    for i in range(len(s)):
        (v, t), (w, u) = s.mesh(i), f.mesh(i)
        assert np.array_equal(t, u) and np.allclose(v, w, atol=1e-12)
    # UV points with their own triangles: the same again.
    g = a.shell("surface", vertices=points, triangles=triangles, uvs=uv, uv_triangles=triangles, thickness=0.5)
    assert np.allclose(g.mesh(5)[0], s.mesh(5)[0], atol=1e-12)


def test_a_flat_host_surface_scales_the_tiles() -> None:
    """A rectangle 4 x 2 with the unit square as its UV map: the map is a scale, so the
    volume is the flat volume times the scales (x, y onto the rectangle, z onto the
    thickness)."""
    a = tessera.generate("hex-quad-hex", grid=(3, 2))
    size = np.array(a.domain)
    extent = size * [3, 2, 1]
    flat = a.volume  # every placed tile
    points = np.array([[0, 0, 0], [4, 0, 0], [4, 2, 0], [0, 2, 0]], dtype=float)
    triangles = np.array([[0, 1, 2], [0, 2, 3]])
    uvs = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=float)[triangles].reshape(-1, 2)
    s = a.shell("surface", vertices=points, triangles=triangles, uvs=uvs, thickness=0.3)
    volume = sum(signed_volume(*s.mesh(i)) for i in range(len(s)))
    expected = flat * (4 / extent[0]) * (2 / extent[1]) * (0.3 / extent[2])
    assert volume == pytest.approx(expected, rel=1e-9)
    z = np.concatenate([s.mesh(i)[0][:, 2] for i in range(len(s))])
    assert z.min() == pytest.approx(-0.15) and z.max() == pytest.approx(0.15)


def test_bad_host_surfaces_are_named_shell_errors() -> None:
    a = tessera.generate("pa2d", grid=(2, 2))
    points, triangles, corners, _ = faceted_vault()
    with pytest.raises(tessera.ShellError, match="missing") as info:
        a.shell("surface", vertices=points, triangles=triangles)
    assert info.value.kind == "surface" and info.value.key == "uvs"
    with pytest.raises(tessera.ShellError, match="expected \\(n, 2\\)"):
        a.shell("surface", vertices=points, triangles=triangles, uvs=np.zeros((len(corners), 3)))
    with pytest.raises(tessera.ShellError, match="UV corners"):
        a.shell("surface", vertices=points, triangles=triangles, uvs=corners[:-3])
    folded = corners.copy()
    folded[[0, 1]] = folded[[1, 0]]  # the first triangle's UV corners swapped: it runs clockwise
    with pytest.raises(tessera.ShellError, match="folded|overlap") as info:
        a.shell("surface", vertices=points, triangles=triangles, uvs=folded)
    assert info.value.key == "uv"
    collapsed = corners.copy()
    collapsed[1] = collapsed[0]  # the first triangle has no area in the UV map
    with pytest.raises(tessera.ShellError, match="no area in the UV map") as info:
        a.shell("surface", vertices=points, triangles=triangles, uvs=collapsed)
    with pytest.raises(tessera.ShellError, match="a thickness below"):
        a.shell("surface", vertices=points, triangles=triangles, uvs=corners, thickness=9)
