"""The view provider of Tessera objects (GUI only): icon, per-tile colours (the solids an
interlocking witness moves in red), and the curves of a `TesseraCurves` object shown under it in the tree."""

from __future__ import annotations

import colorsys

from . import icon


def tile_colours(count: int) -> list[tuple[float, float, float, float]]:
    """Distinct, saturated colours, one per tile (golden-ratio hue walk)."""
    return [(*colorsys.hsv_to_rgb((0.13 + 0.618034 * i) % 1.0, 0.55, 0.95), 0.0) for i in range(count)]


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
        if prop in ("Shape", "MovingSolids") and obj.Shape.Solids and hasattr(obj, "ViewObject"):
            solids = obj.Shape.Solids
            colours = tile_colours(len(solids))
            for i in getattr(obj, "MovingSolids", []) or []:
                if 0 <= i < len(colours):
                    colours[i] = MOVING_COLOUR
            per_face = []
            for s, c in zip(solids, colours):
                per_face.extend([c] * len(s.Faces))
            obj.ViewObject.DiffuseColor = per_face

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
