"""Tessera for FreeCAD: parametric Part solids of space-filling, interlocking tiles.

`feature` holds the `Part::FeaturePython` proxies (importable without the GUI), `solid`
turns tile meshes into Part solids, `view` and `commands` are GUI only.
"""

import os

#: Folder of the workbench (Mod/Tessera).
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
#: Folder of the icons.
ICONS = os.path.join(ROOT, "Resources", "icons")


def icon(name: str) -> str:
    """Path of icon `name` (an SVG in Resources/icons)."""
    return os.path.join(ICONS, name + ".svg")

#: Folder of the bundled `tessera` package (scripts/build_freecad_wb.sh unpacks the wheel).
LIB = os.path.join(ROOT, "lib")


def use_bundled_module() -> None:
    """Put the bundled `tessera` module first on sys.path (when it is bundled)."""
    import sys

    if os.path.isdir(LIB) and LIB not in sys.path:
        sys.path.insert(0, LIB)
