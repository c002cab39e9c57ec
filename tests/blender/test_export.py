"""Export from the sidebar: the kernel's exporters write every placed tile, atomically."""

from __future__ import annotations

import struct
from pathlib import Path

import bpy
import numpy as np
import pytest
from scene_checks import add_preset

FORMATS = {"3MF": ".3mf", "STL": ".stl", "OBJ": ".obj", "PLY": ".ply"}


@pytest.mark.parametrize("fmt", sorted(FORMATS))
def test_export_writes_every_placed_tile(scene, tmp_path: Path, fmt: str) -> None:
    root = add_preset("pent-quad-pent")
    root.tessera.grid = (2, 2)
    path = tmp_path / f"cairo{FORMATS[fmt]}"
    assert bpy.ops.export_mesh.tessera(filepath=str(path), file_format=fmt) == {"FINISHED"}
    data = path.read_bytes()
    placed = root.tessera.report.instances
    assert placed == 16
    if fmt == "STL":
        (count,) = struct.unpack_from("<I", data, 80)
        assert count == 4 * root.tessera.report.triangles  # 2 x 2 domains
        assert len(data) == 84 + 50 * count
    elif fmt == "OBJ":
        names = [line.split()[1] for line in data.decode().splitlines() if line.startswith("o ")]
        assert len(names) == placed and "tile_0_1_1" in names
    elif fmt == "PLY":
        assert data.startswith(b"ply\n")
    else:
        assert data.startswith(b"PK")


def stl_points(path: Path) -> np.ndarray:
    data = path.read_bytes()
    (count,) = struct.unpack_from("<I", data, 80)
    rows = np.frombuffer(
        data, dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]), count=count, offset=84
    )
    return rows["v"].reshape(-1, 3).astype(np.float64)


def test_export_units_scale_stl_to_millimetres_and_name_the_3mf_unit(scene, tmp_path: Path) -> None:
    """Automatic writes one Blender unit as one millimetre (as Blender's STL exporter); Centimetres
    writes ten; a 3MF package names its unit instead of scaling."""
    import zipfile

    add_preset("hex-quad-hex")
    auto, cm = tmp_path / "auto.stl", tmp_path / "cm.stl"
    assert bpy.ops.export_mesh.tessera(filepath=str(auto), file_format="STL") == {"FINISHED"}
    assert bpy.ops.export_mesh.tessera(filepath=str(cm), file_format="STL", units="cm") == {"FINISHED"}
    assert np.allclose(stl_points(cm), 10.0 * stl_points(auto), rtol=1e-6)
    package = tmp_path / "in.3mf"
    assert bpy.ops.export_mesh.tessera(filepath=str(package), file_format="3MF", units="in") == {"FINISHED"}
    with zipfile.ZipFile(package) as z:
        assert 'unit="inch"' in z.read("3D/3dmodel.model").decode()


def stl_volume(path: Path) -> float:
    """The enclosed volume of a binary STL (sum of the triangles' signed tetrahedra)."""
    data = path.read_bytes()
    (count,) = struct.unpack_from("<I", data, 80)
    rows = np.frombuffer(
        data, dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]), count=count, offset=84
    )
    v = rows["v"].astype(np.float64)
    return float(np.einsum("ij,ij->i", v[:, 0], np.cross(v[:, 1], v[:, 2])).sum() / 6.0)


def test_export_with_clearance_writes_smaller_tiles(scene, tmp_path: Path) -> None:
    root = add_preset("hex-quad-hex")
    exact, shrunk = tmp_path / "exact.stl", tmp_path / "shrunk.stl"
    bpy.ops.export_mesh.tessera(filepath=str(exact), file_format="STL")
    bpy.ops.export_mesh.tessera(filepath=str(shrunk), file_format="STL", clearance=0.01)
    w, h, t = root.tessera.report.domain
    assert stl_volume(exact) == pytest.approx(w * h * t, rel=1e-5)
    assert 0.5 * w * h * t < stl_volume(shrunk) < stl_volume(exact)


def test_export_to_a_missing_folder_is_an_error_and_writes_nothing(scene, tmp_path: Path) -> None:
    add_preset("hex-quad-hex")
    path = tmp_path / "missing" / "tiles.3mf"
    with pytest.raises(RuntimeError):
        bpy.ops.export_mesh.tessera(filepath=str(path), file_format="3MF")
    assert not path.exists() and not path.parent.exists()


def test_export_after_a_rejected_change_writes_the_tiles_shown(scene, tmp_path: Path) -> None:
    root = add_preset("hex-quad-hex")
    root.tessera.preset_params().rows = 5  # rejected: the scene keeps the 16 tiles
    assert root.tessera.error
    path = tmp_path / "shown.obj"
    assert bpy.ops.export_mesh.tessera(filepath=str(path), file_format="OBJ") == {"FINISHED"}
    names = [line.split()[1] for line in path.read_text().splitlines() if line.startswith("o ")]
    assert len(names) == 16


@pytest.mark.parametrize(("fmt", "layout"), [("USDC", "instancer"), ("USDA", "instanceable")])
def test_usd_export_reimports_with_every_tile(scene, tmp_path: Path, fmt: str, layout: str) -> None:
    root = add_preset("scutoid")
    root.tessera.grid = (2, 2)
    placed = root.tessera.report.instances
    assert placed == 4 * root.tessera.report.tile_count
    w, h, t = root.tessera.report.domain
    path = tmp_path / f"tiles.{fmt.lower()}"
    result = bpy.ops.export_mesh.tessera(filepath=str(path), file_format=fmt, usd_layout=layout, units="m")
    assert result == {"FINISHED"} and path.is_file()
    # Blender's own USD importer, into an empty scene: one mesh instance per placed tile.
    bpy.ops.wm.read_homefile(use_empty=True)
    assert bpy.ops.wm.usd_import(filepath=str(path)) == {"FINISHED"}
    import bmesh

    depsgraph = bpy.context.evaluated_depsgraph_get()
    meshes, volume = 0, 0.0
    # Instances are only valid while iterated: measure each one there.
    for instance in depsgraph.object_instances:
        if instance.object.type != "MESH":
            continue
        meshes += 1
        bm = bmesh.new()
        bm.from_mesh(instance.object.data)
        matrix = instance.matrix_world.copy()
        bm.transform(matrix)
        sign = 1.0 if matrix.to_3x3().determinant() > 0 else -1.0
        volume += sign * bm.calc_volume(signed=True)
        bm.free()
    assert meshes == placed
    # Metres per unit = 1: the tiles come back at their size (the domain's volume).
    # Half-precision PointInstancer orientations in Blender 5.0 (docs/usd.md): 1e-3.
    assert volume == pytest.approx(4 * w * h * t, rel=1e-3)


def test_usd_options_do_not_apply_to_mesh_formats(scene, tmp_path: Path) -> None:
    root = add_preset("hex-quad-hex")
    path = tmp_path / "tiles.obj"
    assert bpy.ops.export_mesh.tessera(filepath=str(path), file_format="OBJ", usd_layout="flat") == {"FINISHED"}
    names = [line.split()[1] for line in path.read_text().splitlines() if line.startswith("o ")]
    assert len(names) == root.tessera.report.instances
