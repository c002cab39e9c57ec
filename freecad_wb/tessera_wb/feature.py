"""Parametric `Part::FeaturePython` objects of Tessera.

Two kinds, one proxy base:

- `TesseraPreset`: any preset of the kernel's registry (`tessera.presets()`; lofts and, as
  they are added, Generalized Abeille Tiles). `Preset` is an enumeration of the registry;
  the preset's parameters are properties of the object (group "Preset"), re-created with
  their defaults when the preset changes.
- `TesseraCurves`: a Delaunay Loft whose control curves are other objects of the document
  (Draft wires, sketches, BSpline edges...), one site per object.

`execute()` calls the kernel and builds a `Part.Compound` of closed `Part.Solid`s, one per
placed tile (`solid.tile_solid`). Any error of the kernel or of Part is re-raised from
`execute()`, so FreeCAD marks the object as failed with the message (the Shape keeps its
last good value) and the message is also kept in the read-only `Status` property.

The classes live in this importable module (documents store `tessera_wb.feature.<Class>`)
and have no state of their own, so save / reopen restores them from the properties.
"""

from __future__ import annotations

import hashlib
import os
import time
from dataclasses import dataclass

import FreeCAD as App
import numpy as np
import Part

import tessera

from . import equilibrium, interlock
from . import solid as solid_mod

#: Property groups.
GROUP_PRESET = "Preset"
GROUP_ASSEMBLY = "Assembly"
GROUP_CURVES = "Curves"
GROUP_RESULT = "Result"

#: Property flags (App::PropertyType): read-only in the editor, output (setting it does not
#: touch the object).
READ_ONLY, HIDDEN, OUTPUT = 1, 4, 8

#: The colourings of `ColourBy` (the Blender add-on's `colour_by`), all from the kernel's
#: palette (`tessera.palette`).
COLOUR_BY = ("Tile", "Shape", "Placed tile")

#: The largest value an App::PropertyIntegerConstraint holds.
INT_LIMIT = 2**31 - 1


def _retype(obj, name: str, kind: str, lo: float, hi: float, step: float) -> None:
    """Give float property `name` (saved by an older workbench) the property kind `kind`,
    keeping its value (the bounds widen to hold it: the recompute names a value the kernel
    refuses), group, documentation, editor mode and expression; a no-op when it already has
    that kind."""
    if name not in obj.PropertiesList or obj.getTypeIdOfProperty(name) == kind:
        return
    value = float(getattr(obj, name))
    group, doc = obj.getGroupOfProperty(name), obj.getDocumentationOfProperty(name)
    mode = obj.getEditorMode(name)
    expressions = [e for p, e in obj.ExpressionEngine if p == name]
    obj.removeProperty(name)  # FreeCAD drops the property's expression with it
    obj.addProperty(kind, name, group, doc)
    setattr(obj, name, (value, min(lo, value), max(hi, value), step))
    if mode:
        obj.setEditorMode(name, mode)
    for expression in expressions:
        obj.setExpression(name, expression)


def _prop(obj, kind: str, name: str, group: str, doc: str, flags: int = 0) -> bool:
    """Add a property unless it exists; True if it was added."""
    if name in obj.PropertiesList:
        return False
    obj.addProperty(kind, name, group, doc, flags)
    return True


class TesseraFeature:
    """Common part of the proxies: assembly properties, execute, persistence."""

    TYPE = "Tessera::Feature"

    def __init__(self, obj) -> None:
        obj.Proxy = self
        self._setup(obj)

    def _setup(self, obj) -> None:
        if _prop(obj, "App::PropertyIntegerConstraint", "GridX", GROUP_ASSEMBLY, "Repetitions of the domain in x"):
            obj.GridX = (1, 1, 1000, 1)
        if _prop(obj, "App::PropertyIntegerConstraint", "GridY", GROUP_ASSEMBLY, "Repetitions of the domain in y"):
            obj.GridY = (1, 1, 1000, 1)
        if _prop(
            obj,
            "App::PropertyPrecision",
            "Clearance",
            GROUP_ASSEMBLY,
            "Gap between neighbouring tiles (printing clearance; every tile shrunk by the kernel)",
        ):
            obj.Clearance = (0.0, 0.0, 1e6, 0.01)
        _prop(obj, "App::PropertyString", "Shell", GROUP_ASSEMBLY,
              "Map the tiles onto a curved shell, z along the outward normal: KIND:key=value,... as "
              "`tessera generate --shell` (cylinder:radius=3,turn=full; sphere:radius=5,angle=60; "
              "saddle:a=4,b=4; torus:R=4,r=1.5; surface:thickness=0.5 with ShellFace); empty: flat")
        _prop(obj, "App::PropertyLinkSub", "ShellFace", GROUP_ASSEMBLY,
              "A face the tiles follow (a surface shell): the grid spans the face's own u, v parameter range, "
              "z along its normal; Shell may add surface keys (thickness=, tolerance=)")
        if _prop(obj, "App::PropertyPrecision", "ShellDeflection", GROUP_ASSEMBLY,
                 "Largest distance between ShellFace and the triangles the kernel maps onto (0: 1e-3 of the "
                 "face's size); the tiles are within Deflection + the shell's tolerance of the face"):
            obj.ShellDeflection = (0.0, 0.0, 1e6, 1e-4)
        _prop(obj, "App::PropertyString", "Status", GROUP_RESULT, "Result of the last recompute, or its error",
              READ_ONLY | OUTPUT)
        _prop(obj, "App::PropertyInteger", "TileCount", GROUP_RESULT, "Placed tiles (solids)", READ_ONLY | OUTPUT)
        _prop(obj, "App::PropertyInteger", "UniqueShapes", GROUP_RESULT, "Congruence classes of the domain's tiles",
              READ_ONLY | OUTPUT)
        _prop(obj, "App::PropertyFloat", "VolumeError", GROUP_RESULT,
              "|sum of tile volumes - W H T| / W H T of one domain (tilings)", READ_ONLY | OUTPUT)
        _prop(obj, "App::PropertyFloat", "KernelSeconds", GROUP_RESULT, "Time of the kernel call, last recompute",
              READ_ONLY | OUTPUT)
        _prop(obj, "App::PropertyFloat", "ShapeSeconds", GROUP_RESULT, "Time of the Part shape building, last recompute",
              READ_ONLY | OUTPUT)
        _prop(obj, "App::PropertyIntegerList", "ShapeOfSolid", GROUP_RESULT,
              "Unique shape (congruence class) of each solid, in solid order", READ_ONLY | OUTPUT)
        _prop(obj, "App::PropertyIntegerList", "TileOfSolid", GROUP_RESULT,
              "Tile of the domain of each solid, in solid order", READ_ONLY | OUTPUT)
        _prop(obj, "App::PropertyVectorList", "FeatureEdges", GROUP_RESULT,
              "Segments (pairs of points) where two faces of a tile meet, of each unique shape (and mirror "
              "image) in its own frame, one after the other: the outlines the 3D view draws (outline_segments), without the "
              "triangles inside twisted faces", READ_ONLY | HIDDEN | OUTPUT)
        _prop(obj, "App::PropertyIntegerList", "FeatureEdgeSizes", GROUP_RESULT,
              "Points of each unique shape's (and mirror image's) outline in FeatureEdges", READ_ONLY | HIDDEN | OUTPUT)
        _prop(obj, "App::PropertyIntegerList", "OutlineOfSolid", GROUP_RESULT,
              "The outline (index into FeatureEdgeSizes) of each solid, in solid order", READ_ONLY | HIDDEN | OUTPUT)
        _prop(obj, "App::PropertyFloatList", "OutlineMatrices", GROUP_RESULT,
              "Per solid, the rigid motion (3 x 4, row-major) placing its outline in the object's own frame",
              READ_ONLY | HIDDEN | OUTPUT)
        if _prop(obj, "App::PropertyEnumeration", "ColourBy", GROUP_ASSEMBLY,
                 "What the solids' colours show: the tile of the domain, its unique shape, or the placed tile"):
            obj.ColourBy = list(COLOUR_BY)
            obj.ColourBy = "Tile"
        interlock.setup(obj)
        equilibrium.setup(obj)

    # ----------------------------------------------------------------- to override

    def assembly(self, obj) -> tessera.Assembly:
        """The kernel's assembly of one domain (grid 1x1) for the object's properties."""
        raise NotImplementedError

    def _cache(self) -> dict:
        """The solids of the last recompute (in memory only, never saved)."""
        if not hasattr(self, "_solids"):
            self._solids = {}
        return self._solids

    # ----------------------------------------------------------------- FreeCAD hooks

    def execute(self, obj) -> None:
        """Rebuild the Shape; any error propagates (FreeCAD shows it, the Shape stays)."""
        try:
            start = time.perf_counter()
            assembly, shown = placed(obj)
            report = assembly.report()
            if shown is not assembly:
                report["shell"] = shown.report()
            kernel = time.perf_counter() - start
            start = time.perf_counter()
            shape, shapes, tiles, edges = build_shape(shown, float(obj.Clearance), self._cache())
            shaping = time.perf_counter() - start
        except Exception as error:  # noqa: BLE001 - every failure becomes the object's error
            message = f"{type(error).__name__}: {error}"
            obj.Status = message
            # The verdicts were of the last good build; they must not outlive an edit.
            interlock.forget(obj)
            equilibrium.forget(obj)
            raise RuntimeError(f"{obj.Label}: {message}") from error
        shape.Placement = obj.Placement  # keep where the user put the object
        obj.ShapeOfSolid = shapes
        obj.TileOfSolid = tiles
        # The outlines once per unique shape (and mirror image) and a motion per solid: an
        # 8 x 8 grid of a loft has a million outline points, which took longer to store than
        # the solids to build. The matrices are emptied first and written last, so no state
        # in between agrees (`outlines` is None) and the view draws once, the final one.
        obj.OutlineMatrices = []
        obj.FeatureEdges = [App.Vector(*p) for p in edges.points.tolist()]
        obj.FeatureEdgeSizes = edges.sizes
        obj.OutlineOfSolid = edges.of_solid
        obj.OutlineMatrices = edges.matrices.ravel().tolist()
        obj.Shape = shape
        interlock.forget(obj)
        equilibrium.forget(obj)
        obj.TileCount = len(shape.Solids)
        obj.UniqueShapes = int(report["unique_shapes"])
        obj.VolumeError = float(report["volume_error"])
        obj.KernelSeconds = kernel
        obj.ShapeSeconds = shaping
        kind = "tiling" if assembly.tiling else "not a tiling"
        obj.Status = (
            f"ok: {len(assembly)} tiles per domain x {obj.GridX}x{obj.GridY}, {report['unique_shapes']} shapes, "
            f"{kind}, volume error {report['volume_error']:.1e}; kernel {kernel:.2f} s, Part {shaping:.2f} s"
        )
        if "shell" in report:
            shell = report["shell"]
            obj.UniqueShapes = int(shell["unique_shapes"])
            obj.Status += (
                f"; shell {shell['spec']}: {shell['triangles']} triangles, {shell['unique_shapes']} shapes, "
                f"volume {shell['volume']:.6g}"
            )

    def onDocumentRestored(self, obj) -> None:
        """Add properties that newer versions of the workbench define, and give older ones
        the kinds this version uses."""
        obj.Proxy = self
        self._setup(obj)
        _retype(obj, "Clearance", "App::PropertyPrecision", 0.0, 1e6, 0.01)

    # Persistence: the proxy has no state of its own (FreeCAD 0.20 calls __getstate__ /
    # __setstate__, 0.21+ dumps / loads).
    def __getstate__(self):
        return {"type": self.TYPE}

    def __setstate__(self, state) -> None:
        return None

    def dumps(self):
        return self.__getstate__()

    def loads(self, state) -> None:
        return self.__setstate__(state)


class TesseraPreset(TesseraFeature):
    """A preset of the kernel's registry, with its parameters as properties."""

    TYPE = "Tessera::Preset"

    def __init__(self, obj, preset: str | None = None) -> None:
        self._creating = True
        super().__init__(obj)
        names = [p.name for p in tessera.presets()]
        obj.Preset = names
        obj.Preset = preset if preset is not None else names[0]
        self._creating = False
        self._rebuild_params(obj)

    def _setup(self, obj) -> None:
        super()._setup(obj)
        _prop(obj, "App::PropertyEnumeration", "Preset", GROUP_PRESET, "Preset of the kernel (tessera.presets())")
        _prop(obj, "App::PropertyStringList", "ParamKeys", GROUP_PRESET,
              "Kernel parameter key of each preset property", 4)  # hidden
        _prop(obj, "App::PropertyString", "Description", GROUP_PRESET, "What the preset reproduces",
              READ_ONLY | OUTPUT)

    def onChanged(self, obj, prop: str) -> None:
        if prop != "Preset" or getattr(self, "_creating", False) or "Restore" in obj.State:
            return
        if "ParamKeys" in obj.PropertiesList:
            self._rebuild_params(obj)

    def onDocumentRestored(self, obj) -> None:
        super().onDocumentRestored(obj)
        # The registry may have grown since the document was saved: offer every preset.
        current = obj.Preset
        names = [p.name for p in tessera.presets()]
        if list(obj.getEnumerationsOfProperty("Preset")) != names:
            self._creating = True
            obj.Preset = names
            if current in names:
                obj.Preset = current
            self._creating = False
        self._upgrade_params(obj)

    def _rebuild_params(self, obj) -> None:
        """Replace the parameter properties by the selected preset's, at their defaults."""
        for name in list(obj.ParamKeys):
            prop = _param_property(obj, name)
            if prop in obj.PropertiesList:
                obj.removeProperty(prop)
        spec = tessera.preset(obj.Preset)
        obj.Description = spec.description
        keys = []
        for p in spec.params:
            prop = _param_property(obj, p.key)
            if p.integer:
                obj.addProperty("App::PropertyIntegerConstraint", prop, GROUP_PRESET, p.doc)
                lo, hi = max(int(p.min), -INT_LIMIT), min(int(p.max), INT_LIMIT)
                setattr(obj, prop, (int(p.default), lo, hi, max(1, int(p.step))))
            else:
                step = _step(p.min, p.max, p.default)
                obj.addProperty(REAL_KIND, prop, GROUP_PRESET, p.doc)
                setattr(obj, prop, (float(p.default), float(p.min), float(p.max), step))
            keys.append(p.key)
        obj.ParamKeys = keys

    def _upgrade_params(self, obj) -> None:
        """Give the real parameters of a document saved by an older workbench the precision
        kind of this one ([`REAL_KIND`]), keeping their values and expressions."""
        if obj.Preset not in [p.name for p in tessera.presets()]:
            return
        for p in tessera.preset(obj.Preset).params:
            prop = _param_property(obj, p.key)
            if p.integer or prop not in obj.PropertiesList:
                continue
            _retype(obj, prop, REAL_KIND, float(p.min), float(p.max), _step(p.min, p.max, p.default))

    def params(self, obj) -> dict[str, float]:
        """The kernel parameters of the object."""
        return {key: float(getattr(obj, _param_property(obj, key))) for key in obj.ParamKeys}

    def assembly(self, obj) -> tessera.Assembly:
        return tessera.generate(obj.Preset, (1, 1), **self.params(obj))


def _param_property(obj, key: str) -> str:
    """The property holding kernel parameter `key`: the key itself, unless it is taken by a
    property of FreeCAD or of the workbench."""
    reserved = {"Label", "Label2", "Shape", "Placement", "Preset", "Shell", "ShellFace", "ShellDeflection", "ParamKeys", "Description", "GridX", "GridY",
                "Clearance", "Status", "TileCount", "UniqueShapes", "VolumeError", "KernelSeconds",
                "ShapeSeconds", "ShapeOfSolid", "TileOfSolid", "ColourBy", "Visibility", "ExpressionEngine", "Proxy",
                *interlock.NAMES, *equilibrium.NAMES}
    return f"Param_{key}" if key in reserved else key


#: The FreeCAD property of every real parameter: a precision property (16 decimals in the
#: editor). A float constraint shows FreeCAD's default 2 decimals and stores what it shows
#: (tolerance 0.001 showed as 0.00 and Enter stored the rounded value; `a = 0.125`,
#: `shift_max = 0.375` or `wall = 0.005` would be rounded too).
REAL_KIND = "App::PropertyPrecision"


def _step(lo: float, hi: float, default: float) -> float:
    """A spin-box step: a round fraction of the range (or of the default)."""
    span = hi - lo if np.isfinite(hi - lo) and hi > lo else abs(default) or 1.0
    return float(10.0 ** np.floor(np.log10(span / 100.0))) if span > 0 else 0.01


class TesseraCurves(TesseraFeature):
    """A Delaunay Loft of control curves taken from other objects of the document."""

    TYPE = "Tessera::Curves"

    def __init__(self, obj, curves=(), size=(1.0, 1.0, 1.0)) -> None:
        super().__init__(obj)
        obj.Curves = list(curves)
        obj.Width, obj.Depth, obj.Thickness = size

    def _setup(self, obj) -> None:
        super()._setup(obj)
        _prop(obj, "App::PropertyLinkList", "Curves", GROUP_CURVES,
              "Control curves, one site each: wires, sketches, edges, running from z = 0 to z = Thickness")
        for name, doc in (("Width", "W: period in x"), ("Depth", "H: period in y"), ("Thickness", "T: extent in z")):
            if _prop(obj, "App::PropertyLength", name, GROUP_CURVES, doc):
                setattr(obj, name, 1.0)
        if _prop(obj, "App::PropertyEnumeration", "Interpolation", GROUP_CURVES,
                 "How the curve points are joined in z"):
            obj.Interpolation = ["linear", "hermite"]
        if _prop(obj, "App::PropertyPrecision", "Tolerance", GROUP_CURVES,
                 "Largest distance between a Voronoi vertex path and its chord (0: 1e-3 x site spacing)"):
            obj.Tolerance = (0.0, 0.0, 1e6, 1e-4)
        if _prop(obj, "App::PropertyIntegerConstraint", "Layers", GROUP_CURVES, "Initial uniform layers"):
            obj.Layers = (4, 1, 10000, 1)
        if _prop(obj, "App::PropertyPrecision", "Deflection", GROUP_CURVES,
                 "Sampling of curved edges: largest distance between the curve and its polyline"):
            obj.Deflection = (1e-3, 1e-7, 1e3, 1e-4)

    def onDocumentRestored(self, obj) -> None:
        super().onDocumentRestored(obj)
        _retype(obj, "Tolerance", "App::PropertyPrecision", 0.0, 1e6, 1e-4)
        _retype(obj, "Deflection", "App::PropertyPrecision", 1e-7, 1e3, 1e-4)

    def assembly(self, obj) -> tessera.Assembly:
        if not obj.Curves:
            raise ValueError("no control curves: link wires, sketches or edges in the Curves property")
        thickness = float(obj.Thickness)
        points = []
        for index, curve in enumerate(obj.Curves):
            try:
                points.append(tessera.curve_from_samples(curve_points(curve, float(obj.Deflection)), thickness,
                                                         index=index))
            except tessera.CurveError as error:
                # The kernel names the curve by index; the document knows it by label.
                reason = str(error).split(": ", 1)[-1]
                named = tessera.CurveError(f"control curve {curve.Label!r} {reason}")
                named.index = error.index
                raise named from error
        tolerance = float(obj.Tolerance) or None
        return tessera.from_curves(
            points,
            (float(obj.Width), float(obj.Depth), float(obj.Thickness)),
            tolerance=tolerance,
            layers=int(obj.Layers),
            interpolation=obj.Interpolation,
        )


def curve_points(source, deflection: float) -> np.ndarray:
    """The (k, 3) points of a curve object along its wire (global coordinates): the vertices
    of straight edges, curved edges sampled within `deflection`."""
    shape = getattr(source, "Shape", None)
    if shape is None or shape.isNull() or not shape.Edges:
        raise ValueError(f"control curve {source.Label!r} has no edges")
    wires = shape.Wires if shape.Wires else [Part.Wire(Part.__sortEdges__(shape.Edges))]
    if len(wires) != 1:
        raise ValueError(f"control curve {source.Label!r} has {len(wires)} wires; one connected curve expected")
    wire = wires[0]
    points = []
    for edge in wire.OrderedEdges:
        if isinstance(edge.Curve, Part.Line):
            pts = [v.Point for v in edge.Vertexes]
            if edge.Orientation == "Reversed":
                pts.reverse()
        else:
            pts = edge.discretize(Deflection=deflection)
        points.extend(pts)
    # The kernel orders the points by z, drops repeats and cuts them to 0..T.
    return np.array([(p.x, p.y, p.z) for p in points], dtype=float)


# ----------------------------------------------------------------------------- shapes

def placed(obj) -> tuple[tessera.Assembly, tessera.Assembly | tessera.Shell]:
    """The kernel's assembly of `obj` with its grid, and what its solids show: the assembly
    mapped onto `obj.Shell` when that is set (`tessera.Shell`), else the assembly itself."""
    assembly = obj.Proxy.assembly(obj)
    # The kernel's budget of placed tiles applies to the grid of solids too.
    assembly.set_grid(int(obj.GridX), int(obj.GridY))
    spec = str(getattr(obj, "Shell", "") or "").strip()
    link = getattr(obj, "ShellFace", None)
    if not spec and not link:
        return assembly, assembly
    if float(obj.Clearance) > 0.0:
        raise tessera.InputError(
            "a shell's solids are not shrunk for printing yet: set Clearance to 0 (see docs/shells.md)"
        )
    if not link:
        return assembly, assembly.shell(spec)
    kind = spec.split(":", 1)[0].strip().lower()
    if spec and kind != "surface":
        raise tessera.InputError(
            f"Shell is {spec!r} but ShellFace is set: a face is the base of a surface shell "
            "(Shell empty or surface:thickness=...); clear one of them"
        )
    if "file=" in spec:
        raise tessera.InputError(
            f"Shell {spec!r} names a surface file but ShellFace is set: the face is the surface; drop file= "
            "or clear ShellFace"
        )
    face = linked_face(obj)
    deflection = float(getattr(obj, "ShellDeflection", 0.0) or 0.0)
    keys = face_mesh(face, deflection, f"{link[0].Label}.{link[1][0] if link[1] else 'Face'}")
    closed = keys.pop("closed")
    if closed and "closed=" not in spec:
        spec = (spec or "surface") + ("," if ":" in spec else ":") + f"closed={closed}"
    return assembly, assembly.shell(spec or "surface", **keys)


def linked_face(obj):
    """The face `obj.ShellFace` links to (an object and one face of its shape), or an error
    naming what is wrong."""
    source, subs = obj.ShellFace
    shape = getattr(source, "Shape", None)
    if shape is None or shape.isNull():
        raise tessera.InputError(f"ShellFace: {source.Label!r} has no shape")
    if not subs:
        if len(shape.Faces) != 1:
            raise tessera.InputError(
                f"ShellFace: {source.Label!r} has {len(shape.Faces)} faces; link one of them (Face1...)"
            )
        return shape.Faces[0]
    if len(subs) != 1 or not subs[0].startswith("Face"):
        raise tessera.InputError(f"ShellFace: link one face of {source.Label!r}, not {list(subs)}")
    try:
        return shape.getElement(subs[0])
    except Exception as error:  # noqa: BLE001 - a stale face name after a topology change
        raise tessera.InputError(f"ShellFace: {source.Label!r} has no {subs[0]} ({error})") from None


def face_mesh(face, deflection: float, name: str) -> dict:
    """The keys of `tessera.Assembly.shell("surface", ...)` for a FreeCAD face: its
    triangulation within `deflection` (0: 1e-3 of its bounding box), in global coordinates
    and oriented as the face (outward), with per-corner (u, v) from the face's own surface
    (a triangle across the seam of a periodic surface takes the far side's u), and
    `closed` ("x", "y", "xy" or "") where the face spans a whole period."""
    size = face.BoundBox.DiagonalLength
    if not size > 0.0:
        raise tessera.InputError(f"ShellFace {name} is empty")
    deflection = deflection if deflection > 0.0 else 1e-3 * size
    # OCC keeps a face's finest triangulation and reuses it for coarser requests: a copy
    # without one makes the result depend on the deflection only, not on what ran before.
    points, triangles = face.copy().cleaned().tessellate(deflection)
    if not triangles:
        raise tessera.InputError(f"ShellFace {name} has no triangles at deflection {deflection:g}")
    poles = [e for e in face.Edges if e.Degenerated]
    if poles:
        raise tessera.InputError(
            f"ShellFace {name} has a pole (a degenerated edge: a sphere's or a cone's apex), where its u, v "
            "parameters collapse; cut the pole away (a band, or a dome with an oculus) and tile that face"
        )
    surface = face.Surface
    u0, u1, v0, v1 = face.ParameterRange
    periods = [
        surface.UPeriod() if surface.isUPeriodic() else 0.0,
        surface.VPeriod() if surface.isVPeriodic() else 0.0,
    ]
    lows = (u0, v0)
    vertices = np.array([(p.x, p.y, p.z) for p in points], dtype=float)
    tris = np.array(triangles, dtype=np.int64)
    at = np.array([surface.parameter(p) for p in points], dtype=float)
    corners = at[tris]  # (m, 3, 2)
    for axis, period in enumerate(periods):
        if period <= 0.0:
            continue
        # A seam point comes back from parameter() at either end of the period. Each
        # triangle is unwrapped around its first corner (its corners within half a period
        # of it), then moved by whole periods so that its lowest corner sits in
        # [low, low + period): neighbours across the seam then agree.
        c = corners[:, :, axis]
        first = c[:, :1]
        c[:] = first + np.mod(c - first + 0.5 * period, period) - 0.5 * period
        slack = 1e-9 * period
        c -= np.floor((c.min(axis=1, keepdims=True) - lows[axis] + slack) / period) * period
    closed = "".join(
        a for a, period, (lo, hi) in zip("xy", periods, ((u0, u1), (v0, v1)))
        if period > 0.0 and abs((hi - lo) - period) <= 1e-9 * period
    )
    return {
        "vertices": vertices,
        "triangles": tris,
        "uvs": corners.reshape(-1, 2),
        "name": name,
        "closed": closed,
    }


def build_shape(assembly: tessera.Assembly | tessera.Shell, clearance: float, cache: dict | None = None):
    """The compound of one `Part.Solid` per placed tile, in `instances()` order, from the
    kernel's placement plan (`Assembly.scene()`): one solid per unique shape (and one for
    its mirror image, the prototype reflected in its local plane z = 0), each placed tile a
    located copy by its proper rigid motion. Returns the compound; per solid, the index of
    its unique shape and of its tile in the domain (for the colours); and the
    outlines of all solids (`Outlines`: the kernel's `Prototype.edges` of each unique shape,
    and how each solid places them).

    `cache` (a dict kept by the caller) holds the last prototype solids under a digest of
    the kernel's prototype meshes: a recompute whose shapes did not change (the grid, say)
    only places them again."""
    # A shell's tiles are curved: their triangles merge into faces where coplanar only.
    flat = isinstance(assembly, tessera.Assembly)
    scene = assembly.scene(clearance=clearance) if flat else assembly.scene()
    prototypes = scene.prototypes
    key = _digest(prototypes, flat, clearance)
    if cache is not None and cache.get("key") == key:
        solids = cache["solids"]
    else:
        solids = {}
        if cache is not None:
            cache.clear()
            cache.update(key=key, solids=solids)
    placed = []
    outlines: dict[tuple[int, bool], int] = {}
    of_solid = []
    matrices = []
    for p in scene.placements:
        solid = solids.get((p.shape, p.mirror))
        if solid is None:
            proto = prototypes[p.shape]
            # Faces merge by neighbour tag: the prototype's own (a shrunk tile can lose
            # triangles, so its tile's tags would not match them).
            tag = proto.neighbors if flat else None
            if p.mirror:
                vertices, triangles = proto.mirrored_vertices, proto.mirrored_triangles
            else:
                vertices, triangles = proto.vertices, proto.triangles
            solid = solid_mod.tile_solid(vertices, triangles, tag, proto.tile)
            outline = np.asarray(vertices, dtype=float)[np.asarray(proto.edges, dtype=np.int64)]
            solids[(p.shape, p.mirror)] = solid = (solid, outline.reshape(-1, 3))
        matrix = np.asarray(p.matrix, dtype=float)
        placed.append(solid[0].transformed(App.Matrix(*matrix.ravel().tolist())))
        of_solid.append(outlines.setdefault((p.shape, p.mirror), len(outlines)))
        matrices.append(matrix[:3])
    keys = sorted(outlines, key=outlines.get)
    local = [solids[key][1] for key in keys]
    edges = Outlines(
        points=np.concatenate(local) if local else np.zeros((0, 3)),
        sizes=[len(points) for points in local],
        of_solid=of_solid,
        matrices=np.array(matrices, dtype=float).reshape(-1, 3, 4),
    )
    return Part.Compound(placed), [p.shape for p in scene.placements], [p.tile for p in scene.placements], edges


@dataclass
class Outlines:
    """The outlines of a build: each unique shape's segments in its own frame (`points`,
    pairs, one shape after the other, `sizes` points each) and per solid the index of its
    outline and the rigid motion (3 x 4) that places it."""

    points: np.ndarray
    sizes: list[int]
    of_solid: list[int]
    matrices: np.ndarray

    def key(self) -> bytes:
        """A digest of the outlines (what the 3D view last drew)."""
        h = hashlib.blake2b(digest_size=20)
        for part in (self.points, np.asarray(self.sizes, dtype=np.int64), np.asarray(self.of_solid, dtype=np.int64),
                     self.matrices):
            h.update(np.ascontiguousarray(part, dtype=float).tobytes())
            h.update(b"|")
        return h.digest()

    def segments(self) -> np.ndarray:
        """(k, 2, 3) every solid's outline segments, placed, in solid order."""
        starts = np.concatenate([[0], np.cumsum(self.sizes, dtype=np.int64)])
        out = [
            self.points[starts[k]:starts[k + 1]] @ m[:, :3].T + m[:, 3]
            for k, m in zip(self.of_solid, self.matrices)
        ]
        return np.concatenate(out).reshape(-1, 2, 3) if out else np.zeros((0, 2, 3))


def outlines(obj) -> Outlines | None:
    """The outlines of `obj` from its FeatureEdges properties (in its own frame: the
    object's Placement is not applied, the 3D view applies it); None while they disagree
    (a recompute writes them in turn). A document saved before outlines were stored per
    shape has placed segments in FeatureEdges alone: one outline, placed once."""
    points = np.array([(v.x, v.y, v.z) for v in getattr(obj, "FeatureEdges", []) or []], dtype=float).reshape(-1, 3)
    sizes = list(getattr(obj, "FeatureEdgeSizes", []) or [])
    of_solid = list(getattr(obj, "OutlineOfSolid", []) or [])
    matrices = np.asarray(getattr(obj, "OutlineMatrices", []) or [], dtype=float)
    if not sizes and not of_solid:
        points = points[: len(points) - len(points) % 2]
        return Outlines(points, [len(points)], [0], np.eye(4)[None, :3])
    if (
        sum(sizes) != len(points)
        or any(n % 2 for n in sizes)
        or len(matrices) != 12 * len(of_solid)
        or any(not 0 <= k < len(sizes) for k in of_solid)
    ):
        return None
    return Outlines(points, sizes, of_solid, matrices.reshape(-1, 3, 4))


def outline_segments(obj) -> np.ndarray:
    """(k, 2, 3) the placed outline segments of `obj` (`outlines`), none while they disagree."""
    found = outlines(obj)
    return found.segments() if found is not None else np.zeros((0, 2, 3))


def _digest(prototypes, tagged: bool, clearance: float) -> bytes:
    """A digest of what the cached solids and outlines are built from: the prototype meshes,
    their neighbour tags if `tagged` (which merge triangles into faces), their feature edges
    and the clearance."""
    h = hashlib.blake2b(digest_size=20)
    h.update(np.array([clearance, float(tagged)], dtype=float).tobytes())
    for proto in prototypes:
        h.update(np.array([proto.tile], dtype=np.int64).tobytes())
        h.update(proto.vertices.tobytes())
        h.update(proto.triangles.tobytes())
        h.update(proto.edges.tobytes())
        if tagged:
            h.update(proto.neighbors.tobytes())
    return h.digest()


# ----------------------------------------------------------------------------- export

#: The extensions of the kernel's USD exporter.
USD_EXTENSIONS = (".usda", ".usdc")


def export(obj, path: str, usd_layout: str | None = None, units: str | None = None) -> None:
    """Write the placed tiles of the Tessera object `obj` (its recipe, grid and clearance)
    to `path` with the kernel's exporter, format by extension (.obj, .stl, .ply, .3mf, .usda,
    .usdc), atomically, with `units` (default "mm", FreeCAD's length unit) as
    `tessera.Assembly.export` takes them (USD's metersPerUnit, 3MF's unit, STL / OBJ / PLY
    scaled to millimetres) and for USD `usd_layout` (instancer, instanceable, flat). With a
    `Shell`, the mapped tiles (one prototype per unique mapped shape in USD)."""
    _, shown = placed(obj)
    options = {"units": units or "mm"}
    if os.path.splitext(path)[1].lower() in USD_EXTENSIONS:
        options["usd_layout"] = usd_layout or "instancer"
    shown.export(path, clearance=float(obj.Clearance) or None, **options)


# ----------------------------------------------------------------------------- creation

def make_preset(doc=None, preset: str | None = None, name: str = "Tessera"):
    """Add a `TesseraPreset` object (the registry's first preset by default) and return it."""
    doc = doc or App.ActiveDocument or App.newDocument()
    obj = doc.addObject("Part::FeaturePython", name)
    TesseraPreset(obj, preset)
    _attach_view(obj)
    return obj


def make_on_face(source, face: str, doc=None, preset: str | None = None, grid=(8, 4), name: str = "TesseraFace"):
    """Add a `TesseraPreset` object whose tiles follow face `face` ("Face1"...) of the
    object `source` (a surface shell, `ShellFace`), with `grid` domains over the face's
    (u, v) range, and return it."""
    doc = doc or source.Document
    obj = make_preset(doc, preset, name)
    obj.GridX, obj.GridY = int(grid[0]), int(grid[1])
    obj.ShellFace = (source, [face])
    return obj


def make_curves(curves, size, doc=None, name: str = "TesseraCurves"):
    """Add a `TesseraCurves` object over the curve objects `curves` in the domain `size`
    = (W, H, T) and return it."""
    doc = doc or App.ActiveDocument or App.newDocument()
    obj = doc.addObject("Part::FeaturePython", name)
    TesseraCurves(obj, curves, size)
    _attach_view(obj)
    return obj


def _attach_view(obj) -> None:
    if App.GuiUp:
        from . import view

        view.ViewProviderTessera(obj.ViewObject)
