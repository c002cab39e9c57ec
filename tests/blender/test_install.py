"""The extension as installed from its zip: enabled from the user repository, bundled wheel
importable, register/unregister symmetric, recipes survive saving and reopening a file."""

from __future__ import annotations

import os
import tomllib
import zipfile
from pathlib import Path

import addon_utils
import blender_env
import bpy
import pytest
import tessera
from scene_checks import add_preset, geometry, tiles


def test_installed_from_the_zip_with_its_wheel(scene) -> None:
    assert blender_env.MODULE in bpy.context.preferences.addons
    repo = next(r for r in bpy.context.preferences.extensions.repos if r.module == "user_default")
    package = Path(repo.directory) / "tessera"
    assert (package / "blender_manifest.toml").is_file()
    # The wheel bundled in the zip, as Blender installed it: not the source tree, not a
    # `tessera` installed into the Python that runs bpy.
    module = Path(tessera.__file__).resolve()
    assert module.is_relative_to(Path(os.environ["BLENDER_USER_RESOURCES"]).resolve()), module
    assert tessera.presets()


def test_zip_bundles_the_wheel_its_manifest_lists() -> None:
    with zipfile.ZipFile(os.environ["TESSERA_ADDON_ZIP"]) as z:
        manifest = tomllib.loads(z.read("blender_manifest.toml").decode())
        names = set(z.namelist())
    assert manifest["id"] == "tessera" and manifest["type"] == "add-on"
    assert manifest["blender_version_min"] == "4.2.0"
    assert manifest["wheels"], "no wheel listed"
    for wheel in manifest["wheels"]:
        assert wheel.removeprefix("./") in names
    # The kernel's wheel, and optuna's for the Explore panel.
    listed = [Path(w).name for w in manifest["wheels"]]
    assert sum(w.startswith(f"tessera-{tessera.__version__}-") for w in listed) == 1, listed
    assert any(w.startswith("optuna-") for w in listed), listed
    assert {"__init__.py", "properties.py", "assembly.py", "transfer.py"} <= names


def test_menu_and_sidebar_panel_are_where_users_look(scene) -> None:
    panel = bpy.types.VIEW3D_PT_tessera
    assert (panel.bl_space_type, panel.bl_region_type, panel.bl_category) == ("VIEW_3D", "UI", "Tessera")
    for sub in ("VIEW3D_PT_tessera_report", "VIEW3D_PT_tessera_export"):
        assert getattr(bpy.types, sub).bl_parent_id == "VIEW3D_PT_tessera"
    assert bpy.types.VIEW3D_MT_mesh_add.is_extended()
    assert bpy.types.TOPBAR_MT_file_export.is_extended()


def test_disable_and_enable_again(scene) -> None:
    bpy.ops.preferences.addon_disable(module=blender_env.MODULE)
    try:
        assert not hasattr(bpy.types.Object, "tessera")
        assert not hasattr(bpy.types, "TESSERA_MT_add")
        assert "OBJECT_OT_tessera_add_preset" not in dir(bpy.types)
    finally:
        bpy.ops.preferences.addon_enable(module=blender_env.MODULE)
    assert addon_utils.check(blender_env.MODULE)[1]
    root = add_preset("hex-quad-hex")
    assert len(tiles(root)) == 16


def test_recipe_survives_save_and_reopen(scene, tmp_path: Path) -> None:
    root = add_preset("scutoid", pull=0.35)
    root.tessera.grid = (2, 1)
    name = root.name
    shown = geometry(root)
    path = tmp_path / "tiles.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    bpy.ops.wm.read_homefile(use_empty=True)
    assert name not in bpy.data.objects
    bpy.ops.wm.open_mainfile(filepath=str(path))
    root = bpy.data.objects[name]
    assert root.tessera.preset == "scutoid"
    assert root.tessera.preset_params().pull == pytest.approx(0.35, rel=1e-6)
    assert tuple(root.tessera.grid) == (2, 1)
    assert geometry(root) == shown
    root.tessera.preset_params().pull = 0.3  # still parametric after reopening
    assert root.tessera.error == ""
    assert geometry(root) != shown
