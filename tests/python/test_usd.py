"""`Assembly.export` to USD (.usda, .usdc) checked with Pixar's usd-core: one prototype per
unique shape, one instance per placed tile, the stage's units and recipe, named errors."""

from pathlib import Path

import numpy as np
import pytest
from pxr import Usd, UsdGeom

import tessera


@pytest.fixture(scope="module")
def scutoid() -> tessera.Assembly:
    return tessera.generate("scutoid", (2, 3))


def test_the_wheel_writes_usd() -> None:
    assert tessera.usd_available()


def instancer(stage: Usd.Stage) -> UsdGeom.PointInstancer:
    (prim,) = [p for p in stage.Traverse() if p.IsA(UsdGeom.PointInstancer)]
    return UsdGeom.PointInstancer(prim)


@pytest.mark.parametrize("ext", [".usda", ".usdc"])
def test_point_instancer_has_a_prototype_per_shape_and_an_instance_per_tile(
    scutoid: tessera.Assembly, tmp_path: Path, ext: str
) -> None:
    path = tmp_path / f"tiles{ext}"
    scutoid.export(path)
    stage = Usd.Stage.Open(str(path))
    assert stage is not None
    pi = instancer(stage)
    prototypes = pi.GetPrototypesRel().GetTargets()
    assert len(prototypes) == len(scutoid.shape_classes())
    assert all(stage.GetPrimAtPath(p).IsA(UsdGeom.Mesh) for p in prototypes)
    indices = list(pi.GetProtoIndicesAttr().Get())
    assert len(indices) == len(scutoid.instances())
    assert set(indices) == set(range(len(prototypes)))
    # Instance k shows the prototype of its tile's congruence class.
    shape_of, classes = scutoid.shape_of(), scutoid.shape_classes()
    proto_tile = [stage.GetPrimAtPath(p).GetAttribute("tessera:tile").Get() for p in prototypes]
    for k, instance in enumerate(scutoid.instances()):
        assert proto_tile[indices[k]] == classes[shape_of[instance.tile]].prototype, k
    assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.z
    assert UsdGeom.GetStageMetersPerUnit(stage) == pytest.approx(0.001)
    world = stage.GetDefaultPrim()
    assert world.GetAttribute("tessera:preset").Get() == "scutoid"


def test_instanceable_and_flat_layouts_and_units(scutoid: tessera.Assembly, tmp_path: Path) -> None:
    path = tmp_path / "refs.usda"
    scutoid.export(path, usd_layout="instanceable", units="cm")
    stage = Usd.Stage.Open(str(path))
    assert UsdGeom.GetStageMetersPerUnit(stage) == pytest.approx(0.01)
    instanceable = [p for p in stage.Traverse() if p.IsInstanceable()]
    assert len(instanceable) == len(scutoid.instances())
    assert len({p.GetPrototype().GetPath() for p in instanceable}) == len(scutoid.shape_classes())
    flat = tmp_path / "flat.usdc"
    scutoid.export(flat, usd_layout="flat", units="m")
    stage = Usd.Stage.Open(str(flat))
    meshes = [p for p in stage.Traverse() if p.IsA(UsdGeom.Mesh)]
    assert len(meshes) == len(scutoid.instances())
    assert UsdGeom.GetStageMetersPerUnit(stage) == pytest.approx(1.0)


def test_clearance_is_recorded_and_shrinks_the_prototypes(scutoid: tessera.Assembly, tmp_path: Path) -> None:
    exact, shrunk = tmp_path / "exact.usda", tmp_path / "shrunk.usda"
    scutoid.export(exact)
    scutoid.export(shrunk, clearance=0.02)
    a, b = Usd.Stage.Open(str(exact)), Usd.Stage.Open(str(shrunk))
    assert a.GetDefaultPrim().GetAttribute("tessera:clearance").Get() == 0.0
    assert b.GetDefaultPrim().GetAttribute("tessera:clearance").Get() == pytest.approx(0.02)
    # The shrunk assembly itself records its clearance too.
    again = tmp_path / "again.usda"
    scutoid.shrunk(0.02).export(again)
    assert again.read_text() == shrunk.read_text()

    def extent(stage: Usd.Stage) -> float:
        mesh = UsdGeom.Mesh(stage.GetPrimAtPath(instancer(stage).GetPrototypesRel().GetTargets()[0]))
        lo, hi = mesh.GetExtentAttr().Get()
        return sum(h - lo_ for lo_, h in zip(lo, hi))

    assert extent(b) < extent(a)


def stl_points(path: Path) -> "np.ndarray":
    data = path.read_bytes()
    records = np.frombuffer(data[84:], dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]))
    return records["v"].reshape(-1, 3).astype(np.float64)


def test_units_scale_unitless_formats_to_millimetres_and_name_the_3mf_unit(
    scutoid: tessera.Assembly, tmp_path: Path
) -> None:
    import zipfile

    scutoid.export(tmp_path / "mm.stl")
    scutoid.export(tmp_path / "in.stl", units="in")
    assert np.allclose(stl_points(tmp_path / "in.stl"), 25.4 * stl_points(tmp_path / "mm.stl"), rtol=1e-6)
    scutoid.export(tmp_path / "cm.3mf", units="cm")
    with zipfile.ZipFile(tmp_path / "cm.3mf") as package:
        model = package.read("3D/3dmodel.model").decode()
    assert 'unit="centimeter"' in model


def test_usd_options_are_checked(scutoid: tessera.Assembly, tmp_path: Path) -> None:
    with pytest.raises(tessera.InputError, match="usd_layout"):
        scutoid.export(tmp_path / "x.obj", usd_layout="flat")
    with pytest.raises(tessera.InputError, match="furlongs"):
        scutoid.export(tmp_path / "x.stl", units="furlongs")
    with pytest.raises(tessera.InputError, match="instancer"):
        scutoid.export(tmp_path / "x.usda", usd_layout="sideways")
    with pytest.raises(tessera.InputError, match="mm"):
        scutoid.export(tmp_path / "x.usda", units="furlongs")
    with pytest.raises(tessera.FormatError):
        scutoid.export(tmp_path / "x.usdz")
    missing = tmp_path / "no" / "such" / "dir" / "x.usdc"
    with pytest.raises(tessera.WriteError):
        scutoid.export(missing)
    assert not missing.exists() and not list(tmp_path.glob("x.*"))
