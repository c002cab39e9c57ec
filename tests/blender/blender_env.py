"""Blender (bpy as a module) with the Tessera extension installed from its zip, as a user
installs it: shared by the tests, the benchmark and the gallery renderer.

`BLENDER_USER_RESOURCES` must point to a scratch directory before bpy is imported, so that
Blender's user preferences and extensions never touch the real home directory.
"""

from __future__ import annotations

import os
import subprocess
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
# The extension's add-on module once enabled from the "User Default" repository.
MODULE = "bl_ext.user_default.tessera"


def user_resources() -> str:
    """A scratch BLENDER_USER_RESOURCES (created once per process unless already set)."""
    path = os.environ.get("BLENDER_USER_RESOURCES")
    if not path:
        path = tempfile.mkdtemp(prefix="tessera-blender-")
        os.environ["BLENDER_USER_RESOURCES"] = path
    return path


def addon_zip() -> Path:
    """The extension zip: $TESSERA_ADDON_ZIP, or a fresh `scripts/build_addon.sh` build."""
    given = os.environ.get("TESSERA_ADDON_ZIP")
    if given:
        return Path(given)
    run = subprocess.run(
        [str(ROOT / "scripts" / "build_addon.sh")], cwd=ROOT, check=True, capture_output=True, text=True
    )
    zip_path = Path(run.stdout.strip().splitlines()[-1])
    os.environ["TESSERA_ADDON_ZIP"] = str(zip_path)
    return zip_path


def install(zip_path: Path):
    """Install and enable the extension zip in this process's Blender; returns bpy."""
    user_resources()
    import bpy

    result = bpy.ops.extensions.package_install_files(
        filepath=str(zip_path), repo="user_default", enable_on_install=True
    )
    if result != {"FINISHED"}:
        raise RuntimeError(f"package_install_files returned {result}")
    if MODULE not in bpy.context.preferences.addons:
        raise RuntimeError(f"{MODULE} is not enabled after installing {zip_path}")
    return bpy
