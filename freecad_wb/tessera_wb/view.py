"""The view provider of Tessera objects (GUI only): icon, per-tile colours (the solids an
interlocking witness moves in red), the tiles' outlines, and the curves of a `TesseraCurves`
object shown under it in the tree.

Outlines: the twisted side faces of a loft are triangles in the solid (a BRep face each), so
FreeCAD's "Flat Lines" mode draws every triangle edge, a dense hatching. Tessera objects open
in "Shaded" mode instead, with their feature edges (`feature.outlines`: where two faces of a
tile meet) drawn over the faces; "Flat Lines" still shows every edge of the solids."""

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


#: The display mode the outlines are drawn in (the others draw the solids' own edges or none).
OUTLINE_MODE = "Shaded"
#: Colour of the outlines (dark grey: never one of the palette's or the analysis's colours).
OUTLINE_COLOUR = (0.1, 0.1, 0.1)


#: The properties the outlines are drawn from (`feature.outlines`).
OUTLINE_PROPERTIES = ("FeatureEdges", "FeatureEdgeSizes", "OutlineOfSolid", "OutlineMatrices")


class Outline:
    """The Coin nodes of the outlines under the view provider's root (after its transform,
    so in the object's own frame): an unpickable, unlit line set of the outline segments,
    shown in `OUTLINE_MODE` only and while the object is visible. The faces of every mode
    are pushed back by a polygon offset so that lines on them are not hidden by depth
    rounding. The nodes are named, so a second attach replaces them."""

    NAMES = ("TesseraOutline", "TesseraOutlineOffset")

    def __init__(self, vobj) -> None:
        from pivy import coin

        root = vobj.RootNode
        for name in self.NAMES:
            for i in reversed(range(root.getNumChildren())):
                if root.getChild(i).getName().getString() == name:
                    root.removeChild(i)
        self.switch = coin.SoSwitch()
        self.switch.setName(self.NAMES[0])
        separator = coin.SoSeparator()
        pick = coin.SoPickStyle()
        pick.style = coin.SoPickStyle.UNPICKABLE
        light = coin.SoLightModel()
        light.model = coin.SoLightModel.BASE_COLOR
        colour = coin.SoBaseColor()
        colour.rgb.setValue(*OUTLINE_COLOUR)
        style = coin.SoDrawStyle()
        style.lineWidth = 1.0
        self.coords = coin.SoCoordinate3()
        self.lines = coin.SoLineSet()
        for node in (pick, light, colour, style, self.coords, self.lines):
            separator.addChild(node)
        self.switch.addChild(separator)
        self.drawn = None
        # The faces are drawn under the mode switch: an offset before it reaches every mode.
        offset = coin.SoPolygonOffset()
        offset.setName(self.NAMES[1])
        modes = getattr(vobj, "SwitchNode", None)
        index = root.findChild(modes) if modes is not None else -1
        if index < 0:
            index = next((i for i in range(root.getNumChildren()) if isinstance(root.getChild(i), coin.SoSwitch)), -1)
        if index >= 0:
            root.insertChild(offset, index)
        root.addChild(self.switch)

    def update(self, outlines, shown: bool) -> None:
        """Draw `outlines` (`feature.Outlines`; None: keep the last ones) if `shown`."""
        key = outlines.key() if outlines is not None else None
        if key is not None and key != self.drawn:
            segments = outlines.segments()
            count = 2 * len(segments)
            self.coords.point.setNum(count)
            if count:
                self.coords.point.setValues(0, count, segments.reshape(-1, 3).tolist())
            self.lines.numVertices.setNum(count // 2)
            if count:
                self.lines.numVertices.setValues(0, count // 2, [2] * (count // 2))
            self.drawn = key
        self.switch.whichChild = 0 if shown and self.coords.point.getNum() else -1


class ViewProviderTessera:
    """Icon, one colour per solid, outlines, linked curves as children."""

    def __init__(self, vobj) -> None:
        vobj.Proxy = self
        if not hasattr(self, "outline"):
            # FreeCAD attaches a proxy set on a new view object, not one set again on a
            # live one: attach here, or the old outline would stay in the scene, stale.
            self.attach(vobj)

    def attach(self, vobj) -> None:
        self.Object = vobj.Object
        self.outline = Outline(vobj)
        self._outline(vobj, reload=True)

    def getDefaultDisplayMode(self) -> str:
        return OUTLINE_MODE

    def onChanged(self, vobj, prop: str) -> None:
        if prop in ("DisplayMode", "Visibility"):
            self._outline(vobj, reload=False)

    def _outline(self, vobj, reload: bool) -> None:
        outline = getattr(self, "outline", None)
        if outline is not None:
            obj = vobj.Object
            from .feature import outlines  # feature attaches this module's view

            outline.update(outlines(obj) if reload else None, bool(vobj.Visibility) and vobj.DisplayMode == OUTLINE_MODE)

    def getIcon(self) -> str:
        kind = "curves" if "Curves" in self.Object.PropertiesList else "preset"
        return icon(f"tessera_{kind}")

    def updateData(self, obj, prop: str) -> None:
        # A recompute (and a restore) writes the outline properties in turn: each write
        # redraws once they agree and differ from what is drawn.
        if prop in OUTLINE_PROPERTIES and getattr(obj, "ViewObject", None) is not None:
            self._outline(obj.ViewObject, reload=True)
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
