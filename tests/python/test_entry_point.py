"""The kernel's one entry point: every input the CLI reads, Python reads the same way, and gets
the same tiles (the CLI is the reference: another front end over the same `build`)."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

import tessera

ROOT = Path(__file__).resolve().parents[2]

DATA = ROOT / "tests" / "data"
#: The shared sites files of the cross-language tests (C++ builds the same ones).
SKELETONS = json.loads((DATA / "skeletons.json").read_text())
WEAVE = json.loads((DATA / "weave.json").read_text())
CURVES = json.loads((DATA / "curves.json").read_text())
LAYERS = json.loads((DATA / "layers.json").read_text())


@pytest.fixture(scope="module")
def cli() -> Path:
    """The `tessera` CLI of this checkout (built if missing; cargo is on every test machine)."""
    exe = ROOT / "target" / "release" / "tessera"
    cargo = shutil.which("cargo")
    if cargo is not None:
        subprocess.run(
            [cargo, "build", "--release", "--quiet", "-p", "tessera-core", "--bin", "tessera"],
            cwd=ROOT,
            check=True,
        )
    assert exe.is_file(), f"no CLI at {exe}"
    return exe


@pytest.mark.parametrize(
    "sites", [SKELETONS, WEAVE, CURVES, LAYERS], ids=["skeletons", "weave", "curves", "layers"]
)
def test_every_kind_of_sites_file_gives_the_cli_tiles(tmp_path: Path, cli: Path, sites: dict) -> None:
    path = tmp_path / "sites.json"
    path.write_text(json.dumps(sites))
    out = subprocess.run(
        [str(cli), "generate", "--sites", str(path), "-o", str(tmp_path / "cli.obj"), "--report", str(tmp_path / "cli.json")],
        capture_output=True,
        text=True,
        check=True,
    )
    report = json.loads((tmp_path / "cli.json").read_text())
    if "skeletons" in sites or "curves" in sites:
        expected = len(sites.get("skeletons", sites.get("curves", [])))
        assert report["tile_count"] == expected, out.stdout
    elif "weave" in sites:
        assert report["tile_count"] == sum(map(len, sites["weave"]["matrix"])), out.stdout
    assert report["valid"], out.stdout

    for given in (path, str(path), path.read_text()):
        a = tessera.from_sites(given)
        assert len(a) == report["tile_count"]
        volumes = [t.volume for t in a.tiles]
        assert volumes == [t["volume"] for t in report["tiles"]]
        assert sum(volumes) == pytest.approx(float(np.prod(sites["domain"]["size"])), rel=1e-9)
        a.export(tmp_path / "py.obj")
        assert (tmp_path / "py.obj").read_bytes() == (tmp_path / "cli.obj").read_bytes()
    # The same report: the CLI and Python build the same assembly.
    assert tessera.from_sites(path).report() == report


def test_sites_errors_are_their_own_classes(tmp_path: Path) -> None:
    bad_weave = dict(WEAVE, weave=dict(WEAVE["weave"], matrix=[[1, 2], [0, 1]]))
    with pytest.raises(tessera.WeaveError, match=r"\(0, 1\) = 2"):
        tessera.from_sites(json.dumps(bad_weave))
    outside = json.loads(json.dumps(SKELETONS))
    outside["skeletons"][1]["triangles"][0][0][2] = 1.5
    with pytest.raises(tessera.SkeletonError, match="outside") as info:
        tessera.from_sites(json.dumps(outside))
    assert info.value.index == 1
    same = json.loads(json.dumps(SKELETONS))
    same["skeletons"][1] = same["skeletons"][0]
    with pytest.raises(tessera.CoincidentSamplesError) as meet:
        tessera.from_sites(json.dumps(same))
    assert (meet.value.a, meet.value.b) == (0, 1)
    assert len(meet.value.point) == 3 and meet.value.distance >= 0.0
    with pytest.raises(tessera.DomainError, match="domain"):
        tessera.from_curves([[[0, 0, 0], [0, 0, 1]]], (0.0, 1.0, 1.0))
    with pytest.raises(tessera.EmptySitesError):
        tessera.from_curves([], (1.0, 1.0, 1.0))
    layers = {"domain": {"size": [1, 1, 1]}, "layers": [{"z": 0, "points": [[0.5, 0.5]]}, {"z": 1, "points": []}]}
    with pytest.raises(tessera.LayerError) as layer:
        tessera.from_sites(json.dumps(layers))
    assert layer.value.index == 1


def kernel_variants() -> list[str]:
    """The variants of `tessera_core::Error`, read from its source (an oracle apart from the
    binding's own table)."""
    source = (ROOT / "core" / "src" / "error.rs").read_text()
    body = source[source.index("pub enum Error {") : source.index("\n}\n", source.index("pub enum Error {"))]
    return re.findall(r"^    ([A-Z]\w*)\b", body, flags=re.M)


def test_every_kernel_error_variant_has_its_own_class_and_fields() -> None:
    examples = dict(tessera._tessera._kernel_error_examples())
    variants = kernel_variants()
    assert sorted(examples) == sorted(variants)
    classes = {name: type(exc) for name, exc in examples.items()}
    # One class per variant; the catch-all InputError only for Error::Input.
    assert len(set(classes.values())) == len(variants)
    for name, exc in examples.items():
        assert isinstance(exc, tessera.TesseraError), name
        assert type(exc).__name__ == f"{name}Error", name
        assert type(exc).__module__ == "tessera"
        assert str(exc), name
    fields = {
        "Curve": {"index": 3},
        "CoincidentSites": {"a": 1, "b": 2, "z": 0.5},
        "Skeleton": {"index": 4},
        "CoincidentSamples": {"a": 5, "b": 6, "point": (0.1, 0.2, 0.3)},
        "Layer": {"index": 7},
        "UnknownGroup": {"name": "p7"},
        "UnknownPreset": {"name": "nope"},
        "Parameter": {"preset": "hex-quad-hex", "key": "rows"},
        "Budget": {"what": "tiles", "requested": 9, "limit": 8},
        "Write": {"filename": "/nowhere/x.obj", "errno": 13},
        "NoContact": {"tile": "tile_0"},
        "UnknownTile": {"name": "tile_99", "example": "tile_0_0_0", "count": 9},
        "FeatureDisabled": {"feature": "usd"},
        "Shell": {"kind": "torus", "key": "r"},
    }
    for name, expected in fields.items():
        for key, value in expected.items():
            assert getattr(examples[name], key) == value, (name, key)


def test_host_curves_are_checked_by_the_kernel() -> None:
    down = np.array([[1.0, 1.0, 2.5], [0.5, 0.5, 1.0], [0.0, 0.0, -0.5]])
    pts = tessera.curve_from_samples(down, 2.0, index=4)
    assert pts[0, 2] == 0.0 and pts[-1, 2] == 2.0
    assert np.all(np.diff(pts[:, 2]) > 0)
    with pytest.raises(tessera.CurveError, match="turns back") as info:
        tessera.curve_from_samples([[0, 0, 0], [0, 0, 1.5], [0, 0, 1.0], [0, 0, 2]], 2.0, index=4)
    assert info.value.index == 4
    with pytest.raises(tessera.CurveError, match="spans"):
        tessera.curve_from_samples([[0, 0, 0], [0, 0, 1.0]], 2.0)


def test_scene_places_every_tile_with_one_convention() -> None:
    a = tessera.generate("scutoid", (2, 1))
    scene = a.scene()
    assert len(scene.prototypes) == len(a.shape_classes())
    placed = dict(a.placed_tiles())
    mirrors = 0
    for p in scene.placements:
        proto = scene.prototypes[p.shape]
        verts = proto.mirrored_vertices if p.mirror else proto.vertices
        m = p.matrix
        assert np.linalg.det(m[:3, :3]) == pytest.approx(1.0, abs=1e-12)
        world = verts @ m[:3, :3].T + m[:3, 3]
        tile = placed[p.name].vertices
        # Same vertex sets, both ways (the kernel's congruence maps are exact to rounding).
        d = np.linalg.norm(world[:, None, :] - tile[None, :, :], axis=2)
        assert d.min(axis=1).max() < 1e-9 and d.min(axis=0).max() < 1e-9, p.name
        assert len(world) == len(tile), p.name
        mirrors += p.mirror
    assert mirrors > 0, "the scutoid has mirror images"


def test_palette_is_the_documented_one() -> None:
    """`tessera.palette` against the documented formula, computed with colorsys (hues a golden
    angle apart from 0.58 in the band 50..310 degrees, saturation 0.55, value 0.9), as float32."""
    import colorsys
    import math

    golden = (3.0 - math.sqrt(5.0)) / 2.0
    for k in range(40):
        expected = colorsys.hsv_to_rgb(50 / 360 + 260 / 360 * ((0.58 + golden * k) % 1.0), 0.55, 0.9)
        assert tessera.palette(k) == pytest.approx(expected, abs=1e-6), k
    assert len({tessera.palette(k) for k in range(40)}) == 40


def test_shrunk_prototypes_carry_their_own_tags_and_outlines() -> None:
    # Shrinking can drop triangles, so a shrunk prototype's tags are its own, one per
    # triangle, and its outline holds every edge where they change (computed here).
    a = tessera.generate("hermite")  # 3056 triangles, 3040 shrunk by 0.02
    changed = 0
    for proto in a.scene(clearance=0.02).prototypes:
        t, tags = proto.triangles.astype(np.int64), proto.neighbors
        assert tags.shape == (len(t), 4) and proto.mirrored_triangles.shape == t.shape
        changed += len(t) != len(a.tiles[proto.tile].triangles)
        owners: dict[tuple[int, int], list[int]] = {}
        for k, tri in enumerate(t.tolist()):
            for u, v in ((tri[0], tri[1]), (tri[1], tri[2]), (tri[2], tri[0])):
                owners.setdefault((min(u, v), max(u, v)), []).append(k)
        drawn = {tuple(e) for e in proto.edges.tolist()}
        faces = {e for e, ks in owners.items() if len(ks) == 2 and (tags[ks[0]] != tags[ks[1]]).any()}
        assert faces and faces <= drawn <= set(owners), (len(faces - drawn), len(drawn - set(owners)))
    assert changed, "no shrunk prototype lost triangles: the own-tags path is untested"


def test_mirrored_tiles_in_the_obj_export_are_where_the_scene_puts_them(tmp_path: Path) -> None:
    a = tessera.generate("scutoid", (2, 1))
    a.export(tmp_path / "s.obj")
    objects: dict[str, list[list[float]]] = {}
    current = None
    for line in (tmp_path / "s.obj").read_text().splitlines():
        if line.startswith("o "):
            current = objects.setdefault(line[2:].strip(), [])
        elif line.startswith("v ") and current is not None:
            current.append([float(x) for x in line.split()[1:4]])
    scene = a.scene()
    mirrored = [p for p in scene.placements if p.mirror]
    assert mirrored
    for p in mirrored:
        proto = scene.prototypes[p.shape]
        m = p.matrix
        world = proto.mirrored_vertices @ m[:3, :3].T + m[:3, 3]
        obj = np.array(objects[p.name])
        d = np.linalg.norm(world[:, None, :] - obj[None, :, :], axis=2)
        # OBJ writes 17 significant digits; the plan is exact to rounding.
        assert d.min(axis=1).max() < 1e-9 and d.min(axis=0).max() < 1e-9, p.name


def test_scene_and_palette_reject_bad_values() -> None:
    a = tessera.generate("hex-quad-hex")
    with pytest.raises(tessera.InputError, match="clearance"):
        a.scene(clearance=-0.1)
    with pytest.raises(tessera.InputError, match="clearance"):
        a.scene(clearance=float("nan"))
    with pytest.raises(tessera.InputError, match="too large"):
        a.scene(clearance=10.0)
    with pytest.raises(OverflowError):
        tessera.palette(-1)
    # A good clearance shrinks every prototype across its shared faces (x and y); the caps
    # stay, so its height is the tile's.
    shrunk = a.scene(clearance=0.01)
    plain = a.scene()
    for s, p in zip(shrunk.prototypes, plain.prototypes):
        span = lambda v: v.max(axis=0) - v.min(axis=0)  # noqa: E731
        assert np.all(span(s.vertices)[:2] < span(p.vertices)[:2])
        assert abs(span(s.vertices)[2] - span(p.vertices)[2]) < 1e-12


@pytest.mark.parametrize("suffix", [".json", ".npz"])
def test_voronoi_cells_are_the_cli_file_byte_for_byte(tmp_path: Path, cli: Path, suffix: str) -> None:
    # `tessera.voronoi_cells` and `tessera voronoi` write through the kernel's one
    # `export::cells::write_cells`: the same points give the same file.
    points = ROOT / "examples" / "points.txt"
    ours = tmp_path / f"py{suffix}"
    theirs = tmp_path / f"cli{suffix}"
    array = np.array(
        [[float(v) for v in line.replace(",", " ").split()] for line in points.read_text().splitlines()
         if line.strip() and not line.lstrip().startswith("#")]
    )
    written = tessera.voronoi_cells(ours, array, (1.0, 1.0, 1.0), periodic="xyz", threads=2)
    subprocess.run(
        [str(cli), "voronoi", "--points", str(points), "--domain", "1,1,1", "--periodic", "xyz", "-o", str(theirs)],
        capture_output=True,
        text=True,
        check=True,
    )
    assert written["cells"] == len(array)
    assert abs(written["volume"] - 1.0) < 1e-9
    assert ours.read_bytes() == theirs.read_bytes()
