"""pytest setup for the Blender tests: build the extension zip, install it into a scratch
BLENDER_USER_RESOURCES with Blender's own operator, enable it; every test starts from an
empty scene and drives the add-on only through its operators and properties."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

import blender_env  # noqa: E402

blender_env.user_resources()
bpy = blender_env.install(blender_env.addon_zip())

import tessera  # noqa: E402  (the wheel bundled in the extension, installed by Blender)


def pytest_generate_tests(metafunc: pytest.Metafunc) -> None:
    if "preset" in metafunc.fixturenames:
        metafunc.parametrize("preset", [p.name for p in tessera.presets()])


@pytest.fixture
def scene():
    """An empty scene (File > New > General, emptied), the extension still enabled."""
    bpy.ops.wm.read_homefile(use_empty=True)
    assert blender_env.MODULE in bpy.context.preferences.addons
    return bpy.context.scene
