"""USD export checked by Pixar's reference implementation (usd-core): every layout and format
opens, passes UsdValidation without errors, and its flattened instances are the tiles of the
OBJ export of the same assembly, point for point, with the same volumes."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from conftest import CASES, FORMATS, LAYOUTS, Export, export_ids, parse_obj, run_cli
from flatten import signed_volume, world_tiles
from pxr import Sdf, Usd, UsdGeom, UsdValidation

EXPORTS = export_ids()


def ident(key: tuple[str, str, str]) -> str:
    return "-".join(key)


def validate(stage: Usd.Stage) -> list:
    registry = UsdValidation.ValidationRegistry()
    context = UsdValidation.ValidationContext(registry.GetOrLoadAllValidators())
    return list(context.Validate(stage))


def errors_of(issues: list) -> list:
    return [e for e in issues if e.GetType() == UsdValidation.ValidationErrorType.Error]


@pytest.fixture(params=EXPORTS, ids=ident)
def export(request, exports) -> Export:
    return exports[request.param]


def open_stage(export: Export) -> Usd.Stage:
    stage = Usd.Stage.Open(str(export.path))
    assert stage is not None, f"{export.path} does not open"
    return stage


def assembly_volume(export: Export) -> float:
    grid = export.report["grid"]
    return export.report["volume_sum"] * grid[0] * grid[1]


def test_file_opens_and_passes_usd_validation_without_errors(export: Export):
    stage = open_stage(export)
    issues = validate(stage)
    errors = errors_of(issues)
    assert not errors, [f"{e.GetName()}: {e.GetMessage()}" for e in errors]
    warnings = [e for e in issues if e.GetType() == UsdValidation.ValidationErrorType.Warn]
    for w in warnings:
        print(f"warning {export.path.name}: {w.GetName()}: {w.GetMessage()}")


def test_validation_is_not_vacuous_it_reports_a_broken_stage(tmp_path):
    """The validators used above do find errors: a wrong value type and a missing reference."""
    path = tmp_path / "broken.usda"
    path.write_text(
        '#usda 1.0\n(\n    defaultPrim = "World"\n    upAxis = "Z"\n    metersPerUnit = 0.001\n)\n'
        'def Xform "World"\n{\n'
        '    def Mesh "m"\n    {\n        int[] points = [1, 2, 3]\n    }\n'
        '    def Xform "r" (\n        prepend references = @./missing.usda@\n    )\n    {\n    }\n'
        "}\n"
    )
    stage = Usd.Stage.Open(str(path))
    names = {e.GetName() for e in errors_of(validate(stage))}
    assert {"AttributeTypeMismatch", "UnresolvableDependency"} <= names, names


def test_stage_is_z_up_in_millimetres_with_world_as_default_prim(export: Export):
    stage = open_stage(export)
    assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.z
    assert UsdGeom.GetStageMetersPerUnit(stage) == pytest.approx(0.001)
    world = stage.GetDefaultPrim()
    assert world.GetPath() == Sdf.Path("/World")
    assert world.IsA(UsdGeom.Xform)


@pytest.mark.parametrize("units,meters", [("mm", 0.001), ("cm", 0.01), ("m", 1.0), ("in", 0.0254), ("ft", 0.3048)])
def test_units_option_sets_meters_per_unit(tmp_path, units: str, meters: float):
    path = tmp_path / f"u-{units}.usdc"
    run_cli("generate", "pent-quad-pent", "--units", units, "-o", str(path))
    stage = Usd.Stage.Open(str(path))
    assert UsdGeom.GetStageMetersPerUnit(stage) == pytest.approx(meters, rel=1e-12)
    assert stage.GetDefaultPrim().GetAttribute("tessera:units").Get() == units


def test_flattened_instances_are_the_obj_tiles_point_for_point(export: Export):
    stage = open_stage(export)
    tiles = world_tiles(stage)
    objects = parse_obj(export.obj)
    assert len(tiles) == len(objects) == export.report["instances"]
    assert sorted(t.name for t in tiles) == sorted(objects)
    all_points = np.concatenate([np.array(v) for v, _ in objects.values()])
    span = float(np.linalg.norm(all_points.max(0) - all_points.min(0)))
    tol = 1e-6 * span  # points are float32 in the file
    for tile in tiles:
        vertices = np.array(objects[tile.name][0])
        assert tile.points.shape == vertices.shape, tile.name
        d = np.linalg.norm(tile.points[:, None, :] - vertices[None, :, :], axis=2)
        assert d.min(axis=1).max() < tol, f"{tile.name}: a USD point is off the OBJ tile"
        assert d.min(axis=0).max() < tol, f"{tile.name}: an OBJ vertex is missing in USD"
        obj_volume = signed_volume(vertices, np.array(objects[tile.name][1]))
        assert tile.volume == pytest.approx(obj_volume, rel=1e-5), tile.name
        assert tile.volume > 0, f"{tile.name}: inside out"


def test_flattened_volumes_sum_to_the_assembly_volume(export: Export):
    tiles = world_tiles(open_stage(export))
    total = sum(t.volume for t in tiles)
    assert total == pytest.approx(assembly_volume(export), rel=1e-6)
    objects = parse_obj(export.obj)
    obj_total = sum(signed_volume(np.array(v), np.array(f)) for v, f in objects.values())
    assert total == pytest.approx(obj_total, rel=1e-6)


def test_usda_and_usdc_hold_the_same_tiles(exports):
    for case in CASES:
        for layout in LAYOUTS:
            a, b = (world_tiles(Usd.Stage.Open(str(exports[case, layout, f].path))) for f in FORMATS)
            assert [t.name for t in a] == [t.name for t in b]
            for ta, tb in zip(a, b):
                assert np.array_equal(ta.points, tb.points), f"{case} {layout} {ta.name}"
                assert np.array_equal(ta.triangles, tb.triangles)


@pytest.mark.parametrize("case", list(CASES))
@pytest.mark.parametrize("layout", ["instancer", "instanceable"])
def test_one_prototype_mesh_per_unique_shape(exports, case: str, layout: str):
    export = exports[case, layout, "usda"]
    stage = open_stage(export)
    if layout == "instancer":
        instancer = UsdGeom.PointInstancer(stage.GetPrimAtPath("/World/Tiles"))
        assert instancer, "no PointInstancer at /World/Tiles"
        targets = instancer.GetPrototypesRel().GetTargets()
        meshes = [UsdGeom.Mesh(stage.GetPrimAtPath(t)) for t in targets]
        for t in targets:  # prototypes live beneath the instancer, so only instances are drawn
            assert t.HasPrefix(instancer.GetPath())
    else:
        meshes = [
            UsdGeom.Mesh(p)
            for p in Usd.PrimRange(stage.GetPrimAtPath("/World/Prototypes"), Usd.PrimAllPrimsPredicate)
            if p.IsA(UsdGeom.Mesh)
        ]
        assert stage.GetPrimAtPath("/World/Prototypes").IsAbstract()
        assert all(p.IsInstance() for p in stage.GetPrimAtPath("/World/Tiles").GetChildren())
    assert len(meshes) == export.report["unique_shapes"]
    colours = set()
    for mesh in meshes:
        check_mesh(mesh)
        colours.add(tuple(UsdGeom.PrimvarsAPI(mesh).GetPrimvar("displayColor").Get()[0]))
    assert len(colours) == len(meshes), "one display colour per shape"


def check_mesh(mesh: UsdGeom.Mesh):
    """The attributes every exported Mesh has: extent, no subdivision, uniform normals."""
    time = Usd.TimeCode.Default()
    points = np.array(mesh.GetPointsAttr().Get(), dtype=np.float64)
    extent = np.array(mesh.GetExtentAttr().Get(), dtype=np.float64)
    computed = np.array(UsdGeom.Boundable.ComputeExtentFromPlugins(mesh, time), dtype=np.float64)
    assert np.allclose(extent, computed), mesh.GetPath()
    assert np.allclose(extent, [points.min(0), points.max(0)])
    assert mesh.GetSubdivisionSchemeAttr().Get() == UsdGeom.Tokens.none
    normals = UsdGeom.PrimvarsAPI(mesh).GetPrimvar("normals")
    assert normals.GetInterpolation() == UsdGeom.Tokens.uniform
    n = np.array(normals.Get(), dtype=np.float64)
    faces = np.array(mesh.GetFaceVertexIndicesAttr().Get()).reshape(-1, 3)
    assert n.shape == faces.shape
    a, b, c = points[faces[:, 0]], points[faces[:, 1]], points[faces[:, 2]]
    geometric = np.cross(b - a, c - a)
    geometric /= np.linalg.norm(geometric, axis=1, keepdims=True)
    assert np.allclose(n, geometric, atol=1e-5), f"{mesh.GetPath()}: normals are not the face normals"
    colour = UsdGeom.PrimvarsAPI(mesh).GetPrimvar("displayColor")
    assert colour.GetInterpolation() == UsdGeom.Tokens.constant


@pytest.mark.parametrize("fmt", FORMATS)
def test_flat_layout_writes_every_tile_as_its_own_mesh(exports, fmt: str):
    export = exports["scutoid", "flat", fmt]
    stage = open_stage(export)
    meshes = [p for p in stage.Traverse() if p.IsA(UsdGeom.Mesh)]
    assert len(meshes) == export.report["instances"]
    assert not any(p.IsA(UsdGeom.PointInstancer) or p.IsInstance() for p in stage.Traverse())
    for prim in meshes[:8]:
        check_mesh(UsdGeom.Mesh(prim))


def test_mirrored_tiles_are_instanced_with_a_negative_scale(exports):
    """The scutoid has mirror-image tiles: they share their prototype with scale (1, 1, -1)."""
    stage = open_stage(exports["scutoid", "instancer", "usdc"])
    instancer = UsdGeom.PointInstancer(stage.GetPrimAtPath("/World/Tiles"))
    scales = np.array(instancer.GetScalesAttr().Get())
    mirrored = (scales[:, 2] < 0).sum()
    assert mirrored > 0, "the scutoid should have mirrored members"
    assert np.array_equal(np.abs(scales), np.ones_like(scales))
    quath = np.array([[q.GetReal(), *q.GetImaginary()] for q in instancer.GetOrientationsAttr().Get()])
    quatf = np.array([[q.GetReal(), *q.GetImaginary()] for q in instancer.GetOrientationsfAttr().Get()])
    assert np.allclose(quath, quatf, atol=1e-3), "orientations and orientationsf disagree"
    tiles = world_tiles(stage)
    assert sum(t.det < 0 for t in tiles) == mirrored


def test_recipe_attributes_trace_the_file_back_to_its_preset(exports):
    export = exports["scutoid", "instancer", "usda"]
    stage = open_stage(export)
    world = stage.GetDefaultPrim()
    recipe = export.report["recipe"]
    assert world.GetAttribute("tessera:preset").Get() == recipe["preset"]
    assert json.loads(world.GetAttribute("tessera:recipe").Get()) == recipe
    for key, value in recipe["params"].items():
        attr = world.GetAttribute(f"tessera:params:{key}")
        assert attr.IsCustom() and attr.Get() == value, key
    assert tuple(world.GetAttribute("tessera:grid").Get()) == tuple(export.report["grid"])
    assert world.GetAttribute("tessera:layout").Get() == "instancer"
    assert world.GetAttribute("tessera:generator").Get().startswith("tessera ")


def test_recipe_json_regenerates_the_same_assembly(exports, tmp_path):
    """Feeding the recorded recipe back to the CLI reproduces the file's tiles."""
    export = exports["scutoid", "instanceable", "usdc"]
    stage = open_stage(export)
    world = stage.GetDefaultPrim()
    recipe = json.loads(world.GetAttribute("tessera:recipe").Get())
    grid = world.GetAttribute("tessera:grid").Get()
    sets = [f"--set={k}={v}" for k, v in recipe["params"].items()]
    again = tmp_path / "again.usdc"
    run_cli("generate", recipe["preset"], *sets, "--grid", f"{grid[0]}x{grid[1]}",
            "--usd-layout", "instanceable", "-o", str(again))
    a = world_tiles(open_stage(export))
    b = world_tiles(Usd.Stage.Open(str(again)))
    assert [t.name for t in a] == [t.name for t in b]
    assert all(np.array_equal(x.points, y.points) for x, y in zip(a, b))


SITES = {
    "domain": {"size": [2.0, 2.0, 1.0]},
    "curves": [
        {"points": [[0.5, 0.5, 0.0], [0.7, 0.5, 1.0]], "interpolation": "linear"},
        {"points": [[1.5, 0.5, 0.0], [1.3, 0.6, 0.5], [1.5, 0.5, 1.0]], "interpolation": "hermite"},
        {"points": [[0.5, 1.5, 0.0], [0.5, 1.5, 1.0]]},
        {"points": [[1.5, 1.5, 0.0], [1.6, 1.2, 1.0]], "interpolation": "linear"},
    ],
    "tolerance": 1e-3,
}


def test_sites_file_is_recorded_by_name_and_contents(tmp_path):
    sites = tmp_path / "four curves.json"
    text = json.dumps(SITES, indent=1)
    sites.write_text(text)
    out = tmp_path / "sites.usda"
    run_cli("generate", "--sites", str(sites), "--grid", "2x1", "-o", str(out))
    stage = Usd.Stage.Open(str(out))
    assert not errors_of(validate(stage))
    world = stage.GetDefaultPrim()
    assert world.GetAttribute("tessera:sitesFile").Get() == str(sites)
    assert world.GetAttribute("tessera:sitesJson").Get() == text
    assert not world.GetAttribute("tessera:preset")
    tiles = world_tiles(stage)
    assert len(tiles) == 8
    assert sum(t.volume for t in tiles) == pytest.approx(2 * 2.0 * 2.0 * 1.0, rel=1e-6)


def test_clearance_is_recorded_and_shrinks_the_instanced_tiles(tmp_path):
    out = tmp_path / "gap.usdc"
    run_cli("generate", "hex-quad-hex", "--clearance", "0.01", "-o", str(out))
    stage = Usd.Stage.Open(str(out))
    assert not errors_of(validate(stage))
    assert stage.GetDefaultPrim().GetAttribute("tessera:clearance").Get() == pytest.approx(0.01)
    obj = tmp_path / "gap.obj"
    run_cli("generate", "hex-quad-hex", "--clearance", "0.01", "-o", str(obj))
    objects = parse_obj(obj)
    tiles = world_tiles(stage)
    assert len(tiles) == len(objects)
    total = sum(t.volume for t in tiles)
    obj_total = sum(signed_volume(np.array(v), np.array(f)) for v, f in objects.values())
    assert total == pytest.approx(obj_total, rel=1e-6)
    assert total < 4.0 * math.sqrt(3) * 2.0  # the domain volume: the gap removed some


def test_usd_layout_with_a_mesh_output_is_an_error(tmp_path):
    out = tmp_path / "x.obj"
    result = run_cli("generate", "pent-quad-pent", "--usd-layout", "flat", "-o", str(out), check=False)
    assert result.returncode == 1, result.stderr
    assert "--usd-layout" in result.stderr and ".usda" in result.stderr
    assert not out.exists()


#: Metres per unit of the 3MF model's `unit` attribute (3MF Core 1.x, section 3.3).
THREE_MF_METRES = {"micron": 1e-6, "millimeter": 1e-3, "centimeter": 1e-2, "meter": 1.0, "inch": 0.0254, "foot": 0.3048}


def world_points_in_metres(path) -> np.ndarray:
    """Every vertex of a written file in metres, read as a slicer or DCC tool would: USD by pxr
    (world transforms, metersPerUnit), 3MF by its model's unit, STL / OBJ / PLY as
    millimetres (they carry no unit)."""
    import xml.etree.ElementTree as ET
    import zipfile

    suffix = path.suffix
    if suffix in (".usda", ".usdc"):
        stage = Usd.Stage.Open(str(path))
        points = np.concatenate([t.points for t in world_tiles(stage)])
        return points * UsdGeom.GetStageMetersPerUnit(stage)
    if suffix == ".3mf":
        with zipfile.ZipFile(path) as package:
            root = ET.fromstring(package.read("3D/3dmodel.model"))
        ns = {"m": "http://schemas.microsoft.com/3dmanufacturing/core/2015/02"}
        scale = THREE_MF_METRES[root.get("unit", "millimeter")]
        vertices = root.findall(".//m:vertex", ns)
        return np.array([[float(v.get(a)) for a in "xyz"] for v in vertices]) * scale
    if suffix == ".stl":
        data = path.read_bytes()
        count = int.from_bytes(data[80:84], "little")
        records = np.frombuffer(data[84:], dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]))
        assert len(records) == count
        return records["v"].reshape(-1, 3).astype(np.float64) * 1e-3
    if suffix == ".obj":
        points = [[float(x) for x in line.split()[1:4]] for line in path.read_text().splitlines() if line.startswith("v ")]
        return np.array(points) * 1e-3
    if suffix == ".ply":
        data = path.read_bytes()
        end = data.index(b"end_header\n") + len(b"end_header\n")
        header = data[:end].decode()
        (count,) = [int(line.split()[2]) for line in header.splitlines() if line.startswith("element vertex")]
        return np.frombuffer(data[end : end + 24 * count], dtype="<f8").reshape(-1, 3) * 1e-3
    raise AssertionError(suffix)


@pytest.mark.parametrize("units,metres", [("mm", 1e-3), ("cm", 1e-2), ("in", 0.0254), ("ft", 0.3048), ("m", 1.0)])
def test_every_format_gives_the_part_the_same_size_in_the_world(tmp_path, units: str, metres: float):
    """--units says what one model unit is; read back by pxr, by the 3MF unit and as the
    millimetres of unitless formats, every file spans the model's bounds times that length."""
    model = tmp_path / "model.obj"  # the model in its own units: mm, the default, is a factor 1
    run_cli("generate", "pent-quad-pent", "--grid", "2x1", "-o", str(model))
    lo = world_points_in_metres(model).min(axis=0) * 1e3
    hi = world_points_in_metres(model).max(axis=0) * 1e3
    for suffix in [".usda", ".usdc", ".3mf", ".stl", ".obj", ".ply"]:
        path = tmp_path / f"tiles-{units}{suffix}"
        run_cli("generate", "pent-quad-pent", "--grid", "2x1", "--units", units, "-o", str(path))
        points = world_points_in_metres(path)
        scale = 1e-6 if suffix in (".stl", ".usda", ".usdc") else 1e-9  # STL and USD points are f32
        assert np.allclose(points.min(axis=0), lo * metres, rtol=scale, atol=scale * metres), suffix
        assert np.allclose(points.max(axis=0), hi * metres, rtol=scale, atol=scale * metres), suffix


@pytest.mark.parametrize("fmt", FORMATS)
def test_point_instancer_extent_bounds_what_usd_computes(exports, fmt: str):
    for case in CASES:
        stage = open_stage(exports[case, "instancer", fmt])
        instancer = UsdGeom.PointInstancer(stage.GetPrimAtPath("/World/Tiles"))
        time = Usd.TimeCode.Default()
        authored = np.array(instancer.GetExtentAttr().Get(), dtype=np.float64)
        computed = np.array(instancer.ComputeExtentAtTime(time, time), dtype=np.float64)
        assert np.allclose(authored, computed, atol=1e-5), case
        points = np.concatenate([t.points for t in world_tiles(stage)])
        assert (points >= authored[0] - 1e-5).all() and (points <= authored[1] + 1e-5).all()


def test_cli_rejects_unknown_layout_and_units(tmp_path):
    for option, value in [("--usd-layout", "scatter"), ("--units", "furlong")]:
        out = tmp_path / "x.usda"
        result = run_cli("generate", "hex-quad-hex", option, value, "-o", str(out), check=False)
        assert result.returncode == 2, result.stderr
        assert value in result.stderr
        assert not out.exists()


@pytest.mark.parametrize("fmt", FORMATS)
def test_export_is_byte_identical_whatever_the_thread_count(tmp_path, fmt: str):
    files = []
    for threads in ["1", "2", "1"]:
        path = tmp_path / f"t{len(files)}.{fmt}"
        run_cli("generate", "scutoid", "--grid", "2x2", "--threads", threads, "-o", str(path))
        files.append(path.read_bytes())
    assert files[0] == files[1] == files[2]


def documented_palette(k: int) -> tuple[float, float, float]:
    """The kernel's palette as documented (ARCHITECTURE.md, "One placement convention"),
    computed here with the standard library: hues a golden angle apart from 0.58, squeezed
    into 50..310 degrees, saturation 0.55, value 0.9. An oracle apart from the kernel's own arithmetic."""
    import colorsys

    golden = (3.0 - math.sqrt(5.0)) / 2.0
    return colorsys.hsv_to_rgb(50 / 360 + 260 / 360 * ((0.58 + golden * k) % 1.0), 0.55, 0.9)


def test_mirrored_tiles_land_on_the_kernel_tiles_with_their_shape_colour(exports):
    """The scutoid's mirror images, expanded by pxr, are the kernel's tiles (its OBJ export)
    point for point, and every prototype carries the palette colour of its shape (the colour
    the Blender add-on and the FreeCAD workbench give the same tiles, tested there)."""
    export = exports["scutoid", "instancer", "usda"]
    stage = open_stage(export)
    objects = parse_obj(export.obj)
    mirrored = [t for t in world_tiles(stage) if t.det < 0]
    assert mirrored, "the scutoid has mirror images"
    for tile in mirrored:
        vertices = np.array(objects[tile.name][0])
        d = np.linalg.norm(tile.points[:, None, :] - vertices[None, :, :], axis=2)
        assert d.min(axis=1).max() < 1e-5 and d.min(axis=0).max() < 1e-5, tile.name
        assert tile.volume > 0, tile.name
    protos = stage.GetPrimAtPath("/World/Tiles/Prototypes").GetChildren()
    assert protos
    for prim in protos:
        k = int(prim.GetName().split("_")[1])
        colour = UsdGeom.PrimvarsAPI(prim).GetPrimvar("displayColor").Get()[0]
        assert tuple(colour) == pytest.approx(documented_palette(k), abs=1e-6), prim.GetName()
