"""The view provider of Tessera objects (GUI only): icon, per-tile colours (the solids an
interlocking witness moves in red), and the curves of a `TesseraCurves` object shown under it in the tree."""

from __future__ import annotations

import tessera

from . import icon


def solid_colours(obj) -> list[tuple[float, float, float, float]]:
    """One colour per solid of `obj`, from the kernel's palette (`tessera.palette`, the one of
    every host) indexed as `obj.ColourBy` says: the tile of the domain, its unique shape, or
    the placed tile. FreeCAD's fourth component is the transparency (0: opaque)."""
    solids = len(obj.Shape.Solids)
    by = getattr(obj, "ColourBy", "Tile")
    index = {"Shape": "ShapeOfSolid", "Tile": "TileOfSolid"}.get(by)
    keys = list(getattr(obj, index, []) or []) if index else []
    if len(keys) != solids:  # "Placed tile", or a document saved before these properties
        keys = list(range(solids))
    colours = [(*tessera.palette(k), 0.0) for k in keys]
    return colours


def paint(obj) -> None:
    """Set one colour per face of `obj`: its solid's palette colour, red for the solids an
    interlocking witness moves (`MovingSolids`)."""
    solids = obj.Shape.Solids
    colours = solid_colours(obj)
    for i in getattr(obj, "MovingSolids", []) or []:
        if 0 <= i < len(colours):
            colours[i] = MOVING_COLOUR
    per_face = []
    for s, c in zip(solids, colours):
        per_face.extend([c] * len(s.Faces))
    obj.ViewObject.DiffuseColor = per_face


def _paint_later(obj) -> None:
    """Paint `obj` again once FreeCAD has rebuilt the 3D view of its new Shape.

    PartGui rebuilds the Coin nodes of a Shape after the proxy's `updateData`, and colours
    set before that (for a face count the view does not have yet: a fresh object, a grid or
    parameter change) keep the property right but draw grey. Painting again from the event
    loop draws them; the colours are worked out then, from the object as it is by then."""
    try:
        from PySide import QtCore
    except ImportError:  # no GUI
        return

    def again() -> None:
        try:
            if obj.ViewObject is not None and obj.Shape.Solids:
                paint(obj)
        except (ReferenceError, RuntimeError):  # the object was deleted meanwhile
            pass

    QtCore.QTimer.singleShot(0, again)


#: Colour of the solids an interlocking witness moves (`MovingSolids`).
MOVING_COLOUR = (1.0, 0.08, 0.02, 0.0)


class ViewProviderTessera:
    """Icon, one colour per solid, linked curves as children."""

    def __init__(self, vobj) -> None:
        vobj.Proxy = self

    def attach(self, vobj) -> None:
        self.Object = vobj.Object

    def getIcon(self) -> str:
        kind = "curves" if "Curves" in self.Object.PropertiesList else "preset"
        return icon(f"tessera_{kind}")

    def updateData(self, obj, prop: str) -> None:
        if prop in ("Shape", "MovingSolids", "ColourBy") and obj.Shape.Solids and hasattr(obj, "ViewObject"):
            paint(obj)
            if prop == "Shape":
                _paint_later(obj)

    def claimChildren(self) -> list:
        return list(getattr(self.Object, "Curves", []) or [])

    def onDelete(self, vobj, subelements) -> bool:
        for child in self.claimChildren():
            if child.ViewObject:
                child.ViewObject.show()
        return True

    def __getstate__(self):
        return None

    def __setstate__(self, state) -> None:
        return None

    def dumps(self):
        return None

    def loads(self, state) -> None:
        return None
