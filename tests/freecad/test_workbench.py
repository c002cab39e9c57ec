"""Tests of the Tessera workbench in a real FreeCADCmd (Debian's freecad-python3, 0.20).

Run: HOME=$(mktemp -d) freecadcmd tests/freecad/test_workbench.py -M target/freecad/Mod/Tessera
(the workbench folder built by scripts/build_freecad_wb.sh). Prints `ok <name>` or
`FAIL <name>` per test and a closing `freecad: N passed, N failed`; exits 1 on any failure.
"""

import math
import os
import sys
import tempfile
import traceback

import FreeCAD as App
import numpy as np
import Import
import Part

import tessera
import tessera_wb
from tessera_wb import equilibrium, feature, fem, interlock

#: Relative tolerance of the volume checks (Part volumes of planar solids are exact to
#: rounding; the kernel's sums to 1e-9).
VOLUME_RTOL = 1e-6

TMP = tempfile.mkdtemp(prefix="tessera-freecad-")
RESULTS = []


def test(fn):
    RESULTS.append(fn)
    return fn


def new_doc(name: str):
    return App.newDocument(name)


def volume_sum(obj) -> float:
    return sum(s.Volume for s in obj.Shape.Solids)


def domain_volume(obj, assembly=None) -> float:
    assembly = assembly or obj.Proxy.assembly(obj)
    w, h, t = assembly.domain
    return w * h * t * obj.GridX * obj.GridY


def check_solids(obj, expected: int) -> None:
    solids = obj.Shape.Solids
    assert obj.Shape.ShapeType == "Compound", obj.Shape.ShapeType
    assert len(solids) == expected, f"{len(solids)} solids, expected {expected}"
    for i, s in enumerate(solids):
        assert s.isValid(), f"solid {i} is not valid"
        assert len(s.Shells) == 1 and s.Shells[0].isClosed(), f"solid {i} is not one closed shell"
        assert s.Volume > 0, f"solid {i} has volume {s.Volume}"


def close(a: float, b: float, rtol: float = VOLUME_RTOL) -> bool:
    return abs(a - b) <= rtol * abs(b)


def check_placement(obj, assembly) -> None:
    """Solid k is placed tile k of the kernel (`placed_tiles()` order): same volume, same
    centroid. Catches a wrong rotation, mirror or translation of an instanced copy."""
    w, h, t = assembly.domain
    tol = 1e-7 * math.sqrt(w * w + h * h + t * t)
    placed = assembly.placed_tiles()
    assert len(placed) == len(obj.Shape.Solids), (len(placed), len(obj.Shape.Solids))
    for (name, tile), s in zip(placed, obj.Shape.Solids):
        assert close(s.Volume, tile.volume), (name, s.Volume, tile.volume)
        c = s.CenterOfMass
        d = math.dist((c.x, c.y, c.z), tile.centroid)
        assert d <= tol, f"{name}: centroid {c} is {d} from the kernel's {tile.centroid}"


# ----------------------------------------------------------------------------- set-up


@test
def bundled_module_is_used():
    assert os.path.dirname(os.path.dirname(tessera.__file__)) == tessera_wb.LIB, tessera.__file__


@test
def preset_enumeration_lists_the_registry():
    doc = new_doc("enum")
    obj = feature.make_preset(doc)
    assert list(obj.getEnumerationsOfProperty("Preset")) == [p.name for p in tessera.presets()]
    spec = tessera.preset(obj.Preset)
    for p in spec.params:
        prop = feature._param_property(obj, p.key)
        assert prop in obj.PropertiesList, prop
        kind = obj.getTypeIdOfProperty(prop)
        # Reals: precision properties (FreeCAD's default 2 decimals would round them).
        want = "App::PropertyIntegerConstraint" if p.integer else "App::PropertyPrecision"
        assert kind == want, (prop, kind)
        assert math.isclose(float(getattr(obj, prop)), p.default), (prop, getattr(obj, prop), p.default)
    App.closeDocument(doc.Name)


@test
def every_preset_gives_valid_solids_filling_the_domain():
    doc = new_doc("every")
    obj = feature.make_preset(doc)
    for spec in tessera.presets():
        obj.Preset = spec.name
        doc.recompute()
        assert obj.isValid(), f"{spec.name}: {obj.Status}"
        assembly = tessera.generate(spec.name, **obj.Proxy.params(obj))
        check_solids(obj, len(assembly))
        check_placement(obj, assembly)
        total = volume_sum(obj)
        kernel = sum(t.volume for t in assembly.tiles)
        assert close(total, kernel), f"{spec.name}: Part volume {total} != kernel's {kernel}"
        if spec.tiling:
            want = domain_volume(obj, assembly)
            assert close(total, want), f"{spec.name}: volume {total} != W*H*T = {want}"
        else:
            assert total < domain_volume(obj, assembly), spec.name
        print(f"    {spec.name}: {len(assembly)} solids, {sum(len(s.Faces) for s in obj.Shape.Solids)} faces "
              f"from {assembly.triangle_count} triangles, tiling={spec.tiling}")
    App.closeDocument(doc.Name)


@test
def coplanar_triangles_become_one_face():
    doc = new_doc("merge")
    obj = feature.make_preset(doc, "hex-quad-hex")
    doc.recompute()
    assembly = obj.Proxy.assembly(obj)
    _w, _h, t = assembly.domain
    for solid, tile in zip(obj.Shape.Solids, assembly.tiles):
        assert len(solid.Faces) < len(tile.triangles), (len(solid.Faces), len(tile.triangles))
        caps = [f for f in solid.Faces if isinstance(f.Surface, Part.Plane) and f.BoundBox.ZLength < 1e-9]
        bottom = [f for f in caps if abs(f.BoundBox.ZMin) < 1e-9]
        top = [f for f in caps if abs(f.BoundBox.ZMax - t) < 1e-9]
        assert len(bottom) == 1 and len(top) == 1, (len(bottom), len(top))
        # The hexagonal caps: six corners each.
        assert len(bottom[0].Vertexes) >= 6, len(bottom[0].Vertexes)
    App.closeDocument(doc.Name)


def edge_key(a, b, digits: int = 9) -> tuple:
    """An undirected segment as a hashable key (endpoints rounded)."""
    a, b = (tuple(round(float(c), digits) for c in p) for p in (a, b))
    return (a, b) if a <= b else (b, a)


def outline_keys(obj) -> set:
    return {edge_key(a, b) for a, b in feature.outline_segments(obj).tolist()}


def brep_edges(solid, frame=None) -> dict:
    """Each straight edge of `solid` by its key, with the normals of the (two) faces on it
    (from Part's own topology, not from the kernel's tags); points taken into the frame
    whose placement is `frame` (default: the document's)."""
    back = frame.inverse() if frame is not None else App.Placement()
    out = {}
    for face in solid.Faces:
        u0, u1, v0, v1 = face.ParameterRange
        normal = face.normalAt(0.5 * (u0 + u1), 0.5 * (v0 + v1))
        for e in face.Edges:
            a, b = (back.multVec(x.Point) for x in (e.Vertexes[0], e.Vertexes[-1]))
            out.setdefault(edge_key(a, b), []).append((face.hashCode(), normal))
    return out


@test
def outlines_are_the_tiles_feature_edges_not_their_triangles():
    doc = new_doc("outline")
    loft = feature.make_preset(doc, "hex-quad-hex")
    gat = feature.make_preset(doc, "pa2d")
    doc.recompute()
    for obj in (loft, gat):
        keys = outline_keys(obj)
        edges = {}
        for solid in obj.Shape.Solids:
            edges.update(brep_edges(solid))
        # Every outline segment is an edge of the solids: nothing is drawn off them.
        assert keys <= set(edges), f"{obj.Preset}: {len(keys - set(edges))} outline segments are no solid edge"
        # Every edge where the solid's faces meet at more than the crease angle is drawn.
        cos = math.cos(math.radians(tessera.CREASE_DEGREES))
        sharp = {k for k, faces in edges.items() if len(faces) == 2 and faces[0][1].dot(faces[1][1]) < cos}
        assert obj is loft or sharp <= keys, f"{obj.Preset}: {len(sharp - keys)} sharp edges not drawn"
        print(f"     {obj.Preset}: {len(keys)} outline segments, {len(edges)} solid edges, {len(sharp)} sharp")
    # The loft's twisted faces are triangles in the solid; their edges are not drawn.
    assert len(outline_keys(loft)) < 0.4 * len(obj_edges(loft)), (len(outline_keys(loft)), len(obj_edges(loft)))
    # Placed copies move their outlines with them, and the object's Placement does not (the
    # 3D view applies it): a grid doubles the segments.
    count, stored = len(feature.outline_segments(loft)), len(loft.FeatureEdges)
    loft.Placement = App.Placement(App.Vector(5, 0, 0), App.Rotation())
    loft.GridX = 2
    doc.recompute()
    assert len(feature.outline_segments(loft)) == 2 * count, (len(feature.outline_segments(loft)), count)
    # Stored once per unique shape, placed per solid: the document does not grow with the grid.
    assert len(loft.FeatureEdges) == stored and len(loft.OutlineOfSolid) == len(loft.Shape.Solids)
    local = set()
    for solid in loft.Shape.Solids:
        local.update(brep_edges(solid, loft.Placement))
    assert outline_keys(loft) <= local, len(outline_keys(loft) - local)
    # Shrunk for printing, a tile can lose triangles: its faces and outline follow the shrunk
    # prototype's own tags, so the outline stays on the solids' edges.
    loft.Clearance = 0.05  # 2108 triangles, 2078 shrunk
    doc.recompute()
    assert loft.isValid(), loft.Status
    shrunk = set()
    for solid in loft.Shape.Solids:
        shrunk.update(brep_edges(solid, loft.Placement))
    assert outline_keys(loft) and outline_keys(loft) <= shrunk, len(outline_keys(loft) - shrunk)
    # A document saved before outlines were stored per shape: placed pairs in FeatureEdges
    # alone are drawn as they are; a set that disagrees (mid-recompute) draws nothing.
    placed = feature.outline_segments(loft)
    gat.FeatureEdges = [App.Vector(*p) for p in placed.reshape(-1, 3).tolist()]
    gat.FeatureEdgeSizes, gat.OutlineOfSolid, gat.OutlineMatrices = [], [], []
    assert np.array_equal(feature.outline_segments(gat), placed)
    gat.OutlineOfSolid = [0]
    assert feature.outlines(gat) is None and len(feature.outline_segments(gat)) == 0
    App.closeDocument(doc.Name)


def obj_edges(obj) -> set:
    return {edge_key(e.Vertexes[0].Point, e.Vertexes[-1].Point) for e in obj.Shape.Edges}


@test
def property_change_recomputes():
    doc = new_doc("change")
    obj = feature.make_preset(doc, "hex-quad-hex")
    doc.recompute()
    n0 = len(obj.Shape.Solids)
    obj.n = 6
    assert "Touched" in obj.State
    doc.recompute()
    check_solids(obj, n0 // 4 * 6)
    obj.GridX, obj.GridY = 2, 2
    doc.recompute()
    check_solids(obj, n0 // 4 * 6 * 4)
    assert close(volume_sum(obj), domain_volume(obj))
    assembly = tessera.generate("hex-quad-hex", (2, 2), **obj.Proxy.params(obj))
    check_placement(obj, assembly)
    # The object's Placement survives recomputes and moves every solid.
    moved = App.Placement(App.Vector(10, 0, 0), App.Rotation(App.Vector(0, 0, 1), 30))
    obj.Placement = moved
    obj.n = 4
    doc.recompute()
    p = obj.Placement
    assert (p.Base - moved.Base).Length < 1e-12 and abs(p.Rotation.Angle - moved.Rotation.Angle) < 1e-12, p
    tile = tessera.generate("hex-quad-hex", **obj.Proxy.params(obj)).tiles[0]
    want = moved.multVec(App.Vector(*tile.centroid))
    assert (obj.Shape.Solids[0].CenterOfMass - want).Length < 1e-7, (obj.Shape.Solids[0].CenterOfMass, want)
    App.closeDocument(doc.Name)


@test
def preset_change_recreates_its_parameters():
    doc = new_doc("switch")
    names = [p.name for p in tessera.presets()]
    obj = feature.make_preset(doc, names[0])
    first = set(obj.ParamKeys)
    other = next(n for n in names if {p.key for p in tessera.preset(n).params} != first)
    obj.Preset = other
    want = [p.key for p in tessera.preset(other).params]
    assert list(obj.ParamKeys) == want, (list(obj.ParamKeys), want)
    for key in first - set(want):
        assert feature._param_property(obj, key) not in obj.PropertiesList, key
    doc.recompute()
    assert obj.isValid(), obj.Status
    App.closeDocument(doc.Name)


# ----------------------------------------------------------------------------- curves


def hex_quad_hex_curves(doc, bend: float = 0.0):
    """Four control curves of the 2x2 hexagon-quad-hexagon loft, each a different kind of
    FreeCAD object: a Part wire, a Draft wire, a sketch line, a BSpline edge."""
    import Draft
    import Sketcher  # noqa: F401 - registers Sketcher::SketchObject

    a, h = 1.0, math.sqrt(3.0) / 2.0
    ends = []
    for row in range(2):
        for i in range(2):
            x, y = i * a + (a / 2 if row else 0.0), row * h
            dx = -a / 2 if row else a / 2
            ends.append((App.Vector(x, y, 0), App.Vector(x + dx, y, 1)))
    objs = []
    part = doc.addObject("Part::Feature", "PartWire")
    mid = (ends[0][0] + ends[0][1]) * 0.5
    part.Shape = Part.makePolygon([ends[0][0], mid, ends[0][1]])
    objs.append(part)
    objs.append(Draft.make_wire([ends[1][0], ends[1][1]]))
    sketch = doc.addObject("Sketcher::SketchObject", "Sketch")
    # The sketch plane is the vertical plane y = const holding the line.
    sketch.Placement = App.Placement(App.Vector(0, ends[2][0].y, 0), App.Rotation(App.Vector(1, 0, 0), 90))
    sketch.addGeometry(Part.LineSegment(App.Vector(ends[2][0].x, 0, 0), App.Vector(ends[2][1].x, 1, 0)))
    objs.append(sketch)
    p, q = ends[3]
    bspline = Part.BSplineCurve()
    bspline.interpolate([p, (p + q) * 0.5 + App.Vector(0, bend, 0), q])
    edge = doc.addObject("Part::Feature", "BSpline")
    edge.Shape = bspline.toShape()
    objs.append(edge)
    doc.recompute()
    return objs, (2 * a, 2 * h, 1.0)


@test
def curves_object_from_wires_sketches_and_bsplines():
    doc = new_doc("curves")
    curves, size = hex_quad_hex_curves(doc, bend=0.05)
    obj = feature.make_curves(curves, size, doc)
    doc.recompute()
    assert obj.isValid(), obj.Status
    check_solids(obj, 4)
    assert close(volume_sum(obj), size[0] * size[1] * size[2])
    # Moving a linked curve recomputes the loft.
    before = [s.Volume for s in obj.Shape.Solids]
    curves[0].Placement = App.Placement(App.Vector(0.1, 0.05, 0), App.Rotation())
    doc.recompute()
    assert obj.isValid(), obj.Status
    after = [s.Volume for s in obj.Shape.Solids]
    assert max(abs(x - y) for x, y in zip(before, after)) > 1e-6, "moving a curve changed nothing"
    assert close(sum(after), size[0] * size[1] * size[2])
    obj.GridX = 2
    doc.recompute()
    check_solids(obj, 8)
    App.closeDocument(doc.Name)


@test
def bad_curve_puts_the_object_in_error():
    doc = new_doc("badcurve")
    curves, size = hex_quad_hex_curves(doc)
    obj = feature.make_curves(curves, size, doc)
    doc.recompute()
    good = volume_sum(obj)
    obj.Thickness = 2.0  # the curves end at z = 1
    doc.recompute()
    assert not obj.isValid()
    # Named by the curve object's label (the kernel's index becomes the document's name).
    assert f"control curve {curves[0].Label!r}" in obj.Status and "span" in obj.Status, obj.Status
    assert close(volume_sum(obj), good), "the last good shape is kept"
    App.closeDocument(doc.Name)


# ----------------------------------------------------------------------------- errors and files


@test
def kernel_error_is_a_recompute_error_and_the_document_survives():
    doc = new_doc("error")
    obj = feature.make_preset(doc, "hex-quad-hex")
    doc.recompute()
    solids = len(obj.Shape.Solids)
    obj.rows = 3  # the kernel wants an even number of rows
    doc.recompute()  # returns: the error is the object's, not an exception
    assert not obj.isValid()
    assert "Invalid" in obj.State or "Error" in obj.State, obj.State
    assert "rows" in obj.Status and "even" in obj.Status, obj.Status
    assert len(obj.Shape.Solids) == solids, "the last good shape is kept"
    path = os.path.join(TMP, "error.FCStd")
    doc.saveAs(path)
    App.closeDocument(doc.Name)
    doc = App.openDocument(path)
    obj = doc.getObject("Tessera")
    assert obj.rows == 3 and len(obj.Shape.Solids) == solids
    obj.rows = 4
    doc.recompute()
    assert obj.isValid(), obj.Status
    assert obj.Status.startswith("ok"), obj.Status
    # A grid past the kernel's budget of placed tiles is refused before any solid is built.
    obj.GridX, obj.GridY = 1000, 1000
    doc.recompute()
    assert not obj.isValid() and "budget" in obj.Status, obj.Status
    assert len(obj.Shape.Solids) == solids
    App.closeDocument(doc.Name)


@test
def save_reopen_recompute():
    doc = new_doc("persist")
    obj = feature.make_preset(doc, "pent-quad-pent")
    obj.GridX = 2
    doc.recompute()
    volume, count, label = volume_sum(obj), len(obj.Shape.Solids), obj.Preset
    curves, size = hex_quad_hex_curves(doc)
    loft = feature.make_curves(curves, size, doc)
    doc.recompute()
    curve_names = [c.Name for c in curves]
    path = os.path.join(TMP, "persist.FCStd")
    doc.saveAs(path)
    App.closeDocument(doc.Name)

    doc = App.openDocument(path)
    obj, loft = doc.getObject("Tessera"), doc.getObject("TesseraCurves")
    assert type(obj.Proxy).__name__ == "TesseraPreset", type(obj.Proxy)
    assert type(loft.Proxy).__name__ == "TesseraCurves", type(loft.Proxy)
    assert obj.Preset == label and obj.GridX == 2
    assert list(obj.getEnumerationsOfProperty("Preset")) == [p.name for p in tessera.presets()]
    assert len(obj.Shape.Solids) == count and close(volume_sum(obj), volume)
    assert [c.Name for c in loft.Curves] == curve_names
    obj.touch()
    loft.touch()
    doc.recompute()
    assert obj.isValid() and loft.isValid(), (obj.Status, loft.Status)
    check_solids(obj, count)
    assert close(volume_sum(obj), volume)
    obj.cell = 2.0
    doc.recompute()
    assert close(volume_sum(obj), 4 * volume), (volume_sum(obj), volume)
    App.closeDocument(doc.Name)


#: Run by `reopened_in_a_fresh_freecadcmd_recomputes_identically` in a second freecadcmd:
#: open the document, record every solid's vertices as loaded and after a forced recompute.
REOPEN_SCRIPT = """
import json, sys
import FreeCAD as App
path, out = {path!r}, {out!r}
def shapes(doc):
    return {{o.Name: [[list(v.Point) for v in s.Vertexes] for s in o.Shape.Solids]
            for o in doc.Objects if o.Name in ("Tessera", "TesseraCurves")}}
try:
    doc = App.openDocument(path)
    loaded = shapes(doc)
    for o in doc.Objects:
        if o.Name in ("Tessera", "TesseraCurves"):
            o.touch()
    doc.recompute()
    valid = {{o.Name: o.isValid() for o in doc.Objects}}
    json.dump({{"loaded": loaded, "recomputed": shapes(doc), "valid": valid,
               "clearance": doc.getObject("Tessera").Clearance}}, open(out, "w"))
except Exception as e:
    json.dump({{"error": repr(e)}}, open(out, "w"))
"""


def solid_points(obj) -> list:
    return [[list(v.Point) for v in s.Vertexes] for s in obj.Shape.Solids]


@test
def reopened_in_a_fresh_freecadcmd_recomputes_identically():
    # A document saved here and opened by another freecadcmd process (its own HOME, the
    # workbench found through -M as a user's would be): the objects load with their solids
    # (as stored, to the BRep's 15 digits), recompute valid, and give this process's
    # vertices bit for bit.
    import json
    import shutil
    import subprocess

    doc = new_doc("fresh")
    obj = feature.make_preset(doc, "pent-quad-pent")
    obj.GridX = 2
    obj.Clearance = 0.02
    curves, size = hex_quad_hex_curves(doc)
    loft = feature.make_curves(curves, size, doc)
    doc.recompute()
    assert obj.isValid() and loft.isValid(), (obj.Status, loft.Status)
    expected = {"Tessera": solid_points(obj), "TesseraCurves": solid_points(loft)}
    path = os.path.join(TMP, "fresh.FCStd")
    out = os.path.join(TMP, "fresh.json")
    doc.saveAs(path)
    App.closeDocument(doc.Name)
    script = os.path.join(TMP, "reopen.py")
    with open(script, "w") as f:
        f.write(REOPEN_SCRIPT.format(path=path, out=out))
    home = tempfile.mkdtemp(prefix="tessera-fresh-home-")
    mod = os.path.dirname(tessera_wb.LIB)
    exe = shutil.which("freecadcmd")
    assert exe, "freecadcmd is not on PATH"
    env = dict(os.environ, HOME=home)
    done = subprocess.run([exe, script, "-M", mod], env=env, capture_output=True, text=True, timeout=600)
    assert os.path.exists(out), (done.returncode, done.stdout[-2000:], done.stderr[-2000:])
    with open(out) as f:
        got = json.load(f)
    assert "error" not in got, got
    assert all(got["valid"].values()), got["valid"]
    assert abs(got["clearance"] - 0.02) < 1e-15, got["clearance"]
    for name, points in expected.items():
        assert len(got["loaded"][name]) == len(points) > 0, name
        # The stored BRep holds 15 significant digits: as loaded, within rounding of them.
        loaded = np.array([p for solid in got["loaded"][name] for p in solid])
        saved = np.array([p for solid in points for p in solid])
        assert loaded.shape == saved.shape and np.abs(loaded - saved).max() < 1e-12, name
        if name == "Tessera":
            assert got["recomputed"][name] == points, f"{name} recomputed in a fresh process differs"
        else:
            # The curves are read back from the stored wires (15 digits), so the loft of them
            # is the same up to that rounding: the same solids and vertex counts, the points
            # within it.
            again = got["recomputed"][name]
            assert [len(s) for s in again] == [len(s) for s in points], name
            moved = max(
                max(abs(a - b) for p, q in zip(s, t) for a, b in zip(p, q)) for s, t in zip(again, points)
            )
            assert moved < 1e-9, (name, moved)


@test
def step_export_and_reimport_keep_the_volume():
    doc = new_doc("step")
    # pent-quad-pent: its tiles are rotated (z flipped) copies of one prototype, and the
    # second grid cell translated copies, so the STEP file holds located shared geometry.
    obj = feature.make_preset(doc, "pent-quad-pent")
    obj.GridX = 2
    doc.recompute()
    volume, count = volume_sum(obj), len(obj.Shape.Solids)
    path = os.path.join(TMP, "tiles.step")
    Import.export([obj], path)
    assert os.path.getsize(path) > 0
    back = new_doc("stepback")
    Import.insert(path, back.Name)
    solids = [s for o in back.Objects if hasattr(o, "Shape") for s in o.Shape.Solids]
    # Import.insert may add the compound and its children: count each solid once.
    unique = {(round(s.Volume, 9), tuple(round(c, 6) for c in s.CenterOfMass)) for s in solids}
    assert len(unique) == count, (len(unique), count)
    shape = Part.read(path)
    assert len(shape.Solids) == count, len(shape.Solids)
    assert all(s.isValid() for s in shape.Solids)
    assert close(sum(s.Volume for s in shape.Solids), volume), (sum(s.Volume for s in shape.Solids), volume)
    App.closeDocument(back.Name)
    App.closeDocument(doc.Name)


@test
def booleans_work_on_neighbouring_tiles():
    doc = new_doc("boolean")
    obj = feature.make_preset(doc, "pent-quad-pent")
    doc.recompute()
    a, b = obj.Shape.Solids[0], obj.Shape.Solids[1]
    assert a.distToShape(b)[0] < 1e-9, "tiles 0 and 1 touch"
    fused = a.fuse(b).removeSplitter()
    assert fused.isValid() and len(fused.Solids) == 1, (fused.isValid(), len(fused.Solids))
    assert close(fused.Volume, a.Volume + b.Volume), (fused.Volume, a.Volume + b.Volume)
    common = a.common(b)
    assert common.Volume <= 1e-9 * a.Volume, f"tiles overlap by {common.Volume}"
    box = Part.makeBox(0.5, 0.5, 0.5)
    cut = a.cut(box)
    assert cut.isValid() and cut.Volume < a.Volume
    App.closeDocument(doc.Name)


@test
def clearance_shrinks_every_tile():
    doc = new_doc("clearance")
    obj = feature.make_preset(doc, "hex-quad-hex")
    doc.recompute()
    full = [s.Volume for s in obj.Shape.Solids]
    obj.Clearance = 0.01
    doc.recompute()
    assert obj.isValid(), obj.Status
    check_solids(obj, len(full))
    assert all(s < f for s, f in zip((s.Volume for s in obj.Shape.Solids), full))
    # Tiles 0 and 1 share an interface; the kernel offsets planar faces exactly and the
    # triangulated curved ones to within a few per cent of the gap.
    a, b = obj.Shape.Solids[0], obj.Shape.Solids[1]
    gap = a.distToShape(b)[0]
    assert 0.01 * 0.95 <= gap <= 0.01 * 1.5, gap
    App.closeDocument(doc.Name)


@test
def usd_export_has_a_prototype_per_shape_and_an_instance_per_solid():
    doc = new_doc("usd")
    obj = feature.make_preset(doc, "scutoid")
    obj.GridX, obj.GridY = 2, 2
    doc.recompute()
    path = os.path.join(TMP, "tiles.usda")
    feature.export(obj, path, usd_layout="instanceable")
    text = open(path, encoding="utf-8").read()
    assembly = tessera.generate("scutoid", (2, 2))
    # FreeCAD's Python has no pxr: the text layer is read for its prims.
    assert text.count("instanceable = true") == len(obj.Shape.Solids) == len(assembly.instances())
    assert text.count('def Mesh "mesh"') == len(assembly.shape_classes())
    assert "metersPerUnit = 0.001" in text and 'upAxis = "Z"' in text
    binary = os.path.join(TMP, "tiles.usdc")
    feature.export(obj, binary)
    assert open(binary, "rb").read(8) == b"PXR-USDC"
    App.closeDocument(doc.Name)


@test
def mirrored_tiles_land_on_the_kernel_tiles():
    """One placement convention: every solid of the scutoid, mirror images included, sits on
    the kernel's placed tile (its vertices among the tile's, same volume, not inverted), and
    `ShapeOfSolid` / `TileOfSolid` follow the kernel's placement plan."""
    doc = new_doc("mirror")
    obj = feature.make_preset(doc, "scutoid")
    obj.GridX, obj.GridY = 2, 1
    doc.recompute()
    assembly = tessera.generate("scutoid", (2, 1))
    plan = assembly.scene()
    placed = dict(assembly.placed_tiles())
    w, h, t = assembly.domain
    tol = 1e-9 * math.sqrt(w * w + h * h + t * t)
    assert list(obj.ShapeOfSolid) == [p.shape for p in plan.placements]
    assert list(obj.TileOfSolid) == [p.tile for p in plan.placements]
    mirrored = 0
    for p, solid in zip(plan.placements, obj.Shape.Solids):
        tile = placed[p.name]
        vertices = tile.vertices
        for v in solid.Vertexes:
            d = min(math.dist((v.X, v.Y, v.Z), tuple(q)) for q in vertices)
            assert d <= tol, f"{p.name}: solid vertex {v.Point} is {d} from the kernel's tile"
        assert close(solid.Volume, tile.volume), (p.name, solid.Volume, tile.volume)
        mirrored += p.mirror
    assert mirrored > 0, "the scutoid has mirror images"
    App.closeDocument(doc.Name)


# ----------------------------------------------------------------------------- equilibrium


@test
def equilibrium_writes_the_verdict_and_draws_the_forces():
    doc = new_doc("stand")
    obj = feature.make_preset(doc, "hex-quad-hex")
    obj.GridX, obj.GridY = 3, 3
    doc.recompute()
    assert obj.EquilibriumState == equilibrium.NOT_ANALYSED
    result = equilibrium.analyse(obj)
    expected = tessera.generate("hex-quad-hex", (3, 3)).equilibrium(fixed="ring", friction=0.6, density=1.0)
    assert obj.Stands is True and expected.stands
    assert obj.LoadFactorKind == "no_load" and obj.EquilibriumFreeTiles == len(expected.free)
    assert obj.EquilibriumState.startswith("stands"), obj.EquilibriumState
    assert obj.EquilibriumSummary.splitlines()[0] == expected.summary().splitlines()[0]
    for name, *_ in equilibrium.RESULTS:
        assert obj.getEditorMode(name) == ["ReadOnly"], (name, obj.getEditorMode(name))
    assert "Touched" not in obj.State, obj.State
    # One cylinder per loaded contact, starting at its centre of pressure, along its force.
    forces = equilibrium.forces_object(obj)
    loaded = [c for c in result.contacts if c["normal_force"] > 0.0]
    assert forces is not None and len(forces.Shape.Solids) == obj.LoadedContacts == len(loaded) > 0
    biggest = max(range(len(loaded)), key=lambda k: loaded[k]["normal_force"])
    cylinder = forces.Shape.Solids[biggest]
    axis = cylinder.CenterOfMass - App.Vector(*loaded[biggest]["pressure_centre"])
    force = App.Vector(*loaded[biggest]["force"])
    assert axis.getAngle(force) < 1e-6, axis.getAngle(force)
    # A load on the centre tiles, by property.
    obj.LoadTiles = [n for n in expected.free][:2]
    obj.LoadForce = 5.0
    obj.Friction = 0.3
    loaded_result = equilibrium.analyse(obj)
    want = tessera.generate("hex-quad-hex", (3, 3)).equilibrium(
        fixed="ring", friction=0.3, loads=[(n, (0, 0, -5.0)) for n in obj.LoadTiles]
    )
    assert loaded_result.to_json().split('"solver"')[0] == want.to_json().split('"solver"')[0]
    assert obj.LoadFactorKind == want.load_factor_kind
    # A recompute replaces the solids: the verdict and the drawn forces are forgotten.
    obj.GridX = 4
    doc.recompute()
    assert obj.EquilibriumState == equilibrium.NOT_ANALYSED and obj.LoadedContacts == 0
    assert len(equilibrium.forces_object(obj).Shape.Solids) == 0
    App.closeDocument(doc.Name)


@test
def equilibrium_gravity_points_down_the_document_when_the_object_is_turned():
    doc = new_doc("wall")
    obj = feature.make_preset(doc, "hex-quad-hex")
    obj.GridX, obj.GridY = 3, 3
    obj.Placement = App.Placement(App.Vector(0, 0, 0), App.Rotation(App.Vector(1, 0, 0), 90))
    doc.recompute()
    equilibrium.analyse(obj)
    local = App.Rotation(App.Vector(1, 0, 0), 90).inverted().multVec(App.Vector(0, 0, -9.81))
    assert abs(local.z) < 1e-9 and abs(abs(local.y) - 9.81) < 1e-9, local
    expected = tessera.generate("hex-quad-hex", (3, 3)).equilibrium(fixed="ring", gravity=tuple(local))
    assert obj.Stands == expected.stands
    assert obj.EquilibriumSummary.splitlines()[2] == expected.summary().splitlines()[2]
    flat = tessera.generate("hex-quad-hex", (3, 3)).equilibrium(fixed="ring")
    assert obj.EquilibriumSummary != flat.summary()
    App.closeDocument(doc.Name)


@test
def equilibrium_errors_are_named_and_change_nothing():
    doc = new_doc("nostand")
    obj = feature.make_preset(doc, "hex-quad-hex")
    obj.GridX, obj.GridY = 3, 3
    doc.recompute()
    obj.Friction = -1.0
    try:
        equilibrium.analyse(obj)
        raise AssertionError("negative friction was accepted")
    except tessera.LoadError as error:
        assert "friction" in str(error), error
    assert obj.EquilibriumState == equilibrium.NOT_ANALYSED
    assert equilibrium.forces_object(obj) is None
    obj.Friction = 0.6
    obj.LoadTiles = ["tile_0_0_0"]
    obj.LoadForce = 1.0
    try:
        equilibrium.analyse(obj)
        raise AssertionError("a load on a fixed tile was accepted")
    except tessera.LoadError as error:
        assert "fixed" in str(error), error
    App.closeDocument(doc.Name)


# ----------------------------------------------------------------------------- interlocking


@test
def shell_property_maps_the_solids_onto_a_dome():
    doc = new_doc("shell")
    obj = feature.make_preset(doc, "pa2d")
    obj.GridX, obj.GridY = 9, 2
    spec = "sphere:radius=3.8,angle=80,tolerance=0.05"
    obj.Shell = spec
    doc.recompute()
    assert obj.isValid(), obj.Status
    assert "shell sphere" in obj.Status, obj.Status
    expected = tessera.generate("pa2d", (9, 2)).shell(spec)
    check_solids(obj, len(expected))
    # The solids are the kernel's mapped tiles: volumes and points inside the spherical shell.
    for i, s in enumerate(obj.Shape.Solids):
        v, t = expected.mesh(i)
        a, b, c = v[t[:, 0]], v[t[:, 1]], v[t[:, 2]]
        mesh_volume = float((a * np.cross(b, c)).sum() / 6.0)
        assert close(s.Volume, mesh_volume), (i, s.Volume, mesh_volume)
        for vertex in s.Vertexes:
            r = vertex.Point.Length
            assert 3.3 - 1e-6 <= r <= 4.3 + 1e-6, (i, r)
    assert close(volume_sum(obj), expected.volume)
    assert obj.UniqueShapes == expected.report()["unique_shapes"]
    # Held at its rim, the dome interlocks; the verdict is the kernel's.
    result = interlock.analyse(obj, "rim")
    assert result.interlocked and obj.Interlocked is True and obj.FixedTiles == 9
    # A spec that cannot be built is the object's error and keeps the last good shape.
    solids = len(obj.Shape.Solids)
    obj.Shell = "cylinder:radius=5,turn=full"
    doc.recompute()
    assert not obj.isValid() and "nx = " in obj.Status, obj.Status
    assert len(obj.Shape.Solids) == solids
    # Saved and reopened, the document recomputes the same shell.
    obj.Shell = spec
    doc.recompute()
    path = os.path.join(TMP, "shell.FCStd")
    doc.saveAs(path)
    volume = volume_sum(obj)
    App.closeDocument(doc.Name)
    doc = App.openDocument(path)
    obj = doc.getObject("Tessera")
    assert obj.Shell == spec
    obj.touch()
    doc.recompute()
    assert obj.isValid(), obj.Status
    assert close(volume_sum(obj), volume)
    App.closeDocument(doc.Name)


@test
def shell_face_tiles_a_cylindrical_face_and_follows_it():
    doc = new_doc("face")
    cyl = doc.addObject("Part::Cylinder", "Cylinder")
    cyl.Radius, cyl.Height = 3.0, 4.0
    doc.recompute()
    obj = feature.make_on_face(cyl, "Face1", doc, "pa2d", grid=(8, 2))
    # Coarse enough for a test: chords within 0.01 of the face, tiles within 0.03 of them.
    obj.Shell = "surface:thickness=0.3,tolerance=0.03"
    obj.ShellDeflection = 0.01
    doc.recompute()
    assert obj.isValid(), obj.Status
    # A whole turn of the face's u: the kernel joins the grid across the seam.
    assert "closed=x" in obj.Status, obj.Status
    check_solids(obj, 8 * 2 * len(tessera.generate("pa2d", (1, 1))))

    def check(radius: float) -> None:
        # Oracles outside the kernel: OCC's volumes against the cylindrical shell's
        # 2 pi R t h (OCC's chords at deflection 0.01 stay well inside it; the inner and
        # outer surfaces' chords both lie towards the axis, so their errors cancel to first
        # order), and every vertex within the shell's radii (also where
        # the tiles' jagged outline reaches past the face's ends: the map continues along
        # the face there, so the volume counts what the outline adds and takes away alike).
        t, h = 0.3, 4.0
        exact = 2 * math.pi * radius * t * h
        assert abs(volume_sum(obj) - exact) < 2e-3 * exact, (volume_sum(obj), exact)
        for s in obj.Shape.Solids:
            for vertex in s.Vertexes:
                r = math.hypot(vertex.Point.x, vertex.Point.y)
                assert radius - t / 2 - 1e-3 <= r <= radius + t / 2 + 1e-3, r

    check(3.0)
    # Editing the cylinder recomputes the tiles on the new face.
    cyl.Radius = 4.0
    doc.recompute()
    assert obj.isValid(), obj.Status
    check(4.0)
    # A face and an analytic kind at once, or a link to an edge: the object's error, named.
    spec = obj.Shell
    obj.Shell = "cylinder:radius=3"
    doc.recompute()
    assert not obj.isValid() and "ShellFace is set" in obj.Status, obj.Status
    obj.Shell = "surface:file=roof.obj"
    doc.recompute()
    assert not obj.isValid() and "drop file=" in obj.Status, obj.Status
    obj.Shell = spec
    obj.ShellFace = (cyl, ["Edge1"])
    doc.recompute()
    assert not obj.isValid() and "link one face" in obj.Status, obj.Status
    App.closeDocument(doc.Name)


@test
def face_meshes_of_periodic_faces_close_their_seams():
    # The kernel's shell of a torus face (periodic in u and v: seams both ways), of a
    # cylinder face whose u range starts at 1 rad, and of a reversed face: their volumes
    # against the analytic shells (Pappus: 2 pi R 2 pi r t; 2 pi R t h), seams closed.
    t = 0.2
    flat = tessera.generate("pa2d", (4, 2))
    cases = [
        (Part.makeTorus(4.0, 1.0).Faces[0], "xy", 2 * math.pi * 4.0 * 2 * math.pi * 1.0 * t),
        (Part.Cylinder().toShape(1.0, 1.0 + 2 * math.pi, 0.0, 4.0), "x", None),
    ]
    cyl = Part.makeCylinder(3.0, 4.0).Faces[0]
    cases.append((cyl.reversed(), "x", 2 * math.pi * 3.0 * t * 4.0))
    for face, closed, exact in cases:
        keys = feature.face_mesh(face, 0.03, "face")
        assert keys.pop("closed") == closed, closed
        shell = flat.shell(f"surface:thickness={t},tolerance=0.02,closed={closed}", **keys)
        report = shell.report()
        assert report["valid"], report
        if exact is not None:
            # Coarse for speed: the chords' errors cancel to first order only.
            assert abs(report["volume"] - exact) < 1e-2 * exact, (report["volume"], exact)
    # A sphere has poles: named, with what to do.
    try:
        feature.face_mesh(Part.makeSphere(4.0).Faces[0], 0.01, "ball")
    except tessera.InputError as error:
        assert "pole" in str(error) and "cut the pole away" in str(error), error
    else:
        raise AssertionError("a sphere's poles were accepted")


@test
def interlocking_of_an_interlocked_preset():
    doc = new_doc("lock")
    obj = feature.make_preset(doc, "hex-quad-hex")
    obj.GridX, obj.GridY = 3, 3
    doc.recompute()
    assert obj.InterlockState == interlock.NOT_ANALYSED
    result = interlock.analyse(obj)
    expected = tessera.generate("hex-quad-hex", (3, 3)).interlock()
    assert result.to_json() == expected.to_json()
    assert obj.Interlocked is True and expected.interlocked
    assert obj.InterlockState == "interlocked"
    assert obj.FreeTiles == len(expected.free) and obj.FixedTiles == len(expected.fixed)
    assert list(obj.MovingTiles) == [] and list(obj.MovingSolids) == []
    assert obj.InterlockSummary == expected.summary()
    for name in interlock.NAMES:
        if name != "InterlockFixed":
            assert obj.getEditorMode(name) == ["ReadOnly"], (name, obj.getEditorMode(name))
    # Writing the verdict does not touch the object (no recompute pending).
    assert "Touched" not in obj.State, obj.State
    App.closeDocument(doc.Name)


@test
def interlocking_witness_names_the_moving_solids():
    doc = new_doc("unlock")
    obj = feature.make_preset(doc, "scutoid")
    obj.GridX, obj.GridY = 3, 3
    doc.recompute()
    interlock.analyse(obj)
    assembly = tessera.generate("scutoid", (3, 3))
    expected = assembly.interlock()
    assert obj.Interlocked is False and not expected.interlocked
    assert obj.InterlockState == f"not interlocked ({expected.witness.kind} witness)"
    assert list(obj.MovingTiles) == expected.moving and expected.moving
    # MovingSolids index Shape.Solids: each is the kernel's placed tile of that name.
    placed = dict(assembly.placed_tiles())
    for name, i in zip(obj.MovingTiles, obj.MovingSolids):
        c = obj.Shape.Solids[i].CenterOfMass
        assert math.dist((c.x, c.y, c.z), placed[name].centroid) < 1e-7, name
    # The boundary frame, by property and by argument.
    obj.InterlockFixed = "boundary"
    by_property = interlock.analyse(obj)
    assert by_property.to_json() == assembly.interlock(fixed="boundary").to_json()
    assert obj.FreeTiles == len(by_property.free)
    # A recompute replaces the solids: the verdict is forgotten.
    obj.GridX = 4
    doc.recompute()
    assert obj.InterlockState == interlock.NOT_ANALYSED and list(obj.MovingSolids) == []
    App.closeDocument(doc.Name)


@test
def interlocking_error_keeps_the_properties():
    doc = new_doc("lockerror")
    obj = feature.make_preset(doc, "hex-quad-hex")
    obj.GridX, obj.GridY = 3, 3
    doc.recompute()
    interlock.analyse(obj)
    before = {name: getattr(obj, name) for name in interlock.NAMES}
    try:
        interlock.analyse(obj, fixed=["tile_0_0_0", "no_such_tile"])
    except tessera.UnknownTileError as error:
        assert error.name == "no_such_tile"
    else:
        raise AssertionError("an unknown tile name must raise UnknownTileError")
    assert {name: getattr(obj, name) for name in interlock.NAMES} == before
    obj.GridX, obj.GridY = 1, 1
    doc.recompute()
    before = {name: getattr(obj, name) for name in interlock.NAMES}
    try:
        interlock.analyse(obj)
    except tessera.NoFreeTileError:
        pass
    else:
        raise AssertionError("a 1 x 1 grid with the ring held has no free tile")
    assert {name: getattr(obj, name) for name in interlock.NAMES} == before
    App.closeDocument(doc.Name)


@test
def real_values_are_precision_properties_upgraded_with_their_expressions():
    """Real parameters (tolerance 0.001, spacing 0.05 with a step 0.001, a, the clearance)
    are precision properties, which FreeCAD's default 2 decimals do not round; a document
    saved with the older float kind is upgraded on opening with its value and expression
    kept; a failed recompute forgets the verdict of the last good build."""
    doc = new_doc("precision")
    obj = feature.make_preset(doc, "hermite")
    assert obj.getTypeIdOfProperty("tolerance") == "App::PropertyPrecision"
    assert obj.getTypeIdOfProperty("Clearance") == "App::PropertyPrecision"
    assert obj.getTypeIdOfProperty("a") == "App::PropertyPrecision"
    gat = feature.make_preset(doc, "pa3d")
    assert gat.getTypeIdOfProperty("spacing") == "App::PropertyPrecision"
    # An old document: tolerance as a plain float constraint, holding a value of 4 decimals.
    obj.removeProperty("tolerance")
    obj.addProperty("App::PropertyFloatConstraint", "tolerance", feature.GROUP_PRESET, "old kind")
    obj.tolerance = (0.0025, 1e-6, 1.0, 0.01)
    # ... and an amplitude driven by an expression.
    obj.removeProperty("amplitude")
    obj.addProperty("App::PropertyFloatConstraint", "amplitude", feature.GROUP_PRESET, "old kind")
    obj.amplitude = (0.35, 0.0, 1.0, 0.01)
    obj.setExpression("amplitude", "0.125 * 2")
    doc.recompute()
    path = os.path.join(TMP, "precision.FCStd")
    doc.saveAs(path)
    App.closeDocument(doc.Name)
    doc = App.openDocument(path)
    obj = doc.getObject("Tessera")
    assert obj.getTypeIdOfProperty("tolerance") == "App::PropertyPrecision"
    assert obj.tolerance == 0.0025, obj.tolerance
    assert obj.getTypeIdOfProperty("amplitude") == "App::PropertyPrecision"
    assert [e for p, e in obj.ExpressionEngine if p == "amplitude"] == ["0.125 * 2"], obj.ExpressionEngine
    doc.recompute()
    assert obj.amplitude == 0.25, obj.amplitude
    # A verdict, then an edit that fails: the verdict is gone with the build it was about.
    obj.GridX, obj.GridY = 3, 3
    doc.recompute()
    interlock.analyse(obj)
    assert obj.InterlockState != interlock.NOT_ANALYSED
    obj.rows = 3  # odd: refused by the kernel
    doc.recompute()
    assert not obj.isValid()
    assert obj.InterlockState == interlock.NOT_ANALYSED, obj.InterlockState
    App.closeDocument(doc.Name)


@test
def interlocking_properties_survive_save_and_reopen():
    doc = new_doc("locksave")
    obj = feature.make_preset(doc, "scutoid")
    obj.GridX, obj.GridY = 3, 3
    doc.recompute()
    interlock.analyse(obj)
    moving = list(obj.MovingSolids)
    path = os.path.join(TMP, "lock.FCStd")
    doc.saveAs(path)
    App.closeDocument(doc.Name)
    doc = App.openDocument(path)
    obj = doc.getObject("Tessera")
    assert list(obj.MovingSolids) == moving and obj.Interlocked is False
    App.closeDocument(doc.Name)


# ----------------------------------------------------------------------------- FEM


def _gmsh_for_freecad() -> str:
    """The gmsh executable FreeCAD's mesher runs: $TESSERA_GMSH (the test command makes one
    from the venv's gmsh module), else gmsh on the PATH."""
    import shutil

    path = os.environ.get("TESSERA_GMSH") or shutil.which("gmsh")
    assert path, "no gmsh executable: set TESSERA_GMSH (scripts/sections/50-freecad.sh does)"
    params = App.ParamGet("User parameter:BaseApp/Preferences/Mod/Fem/Gmsh")
    params.SetBool("UseStandardGmshLocation", False)
    params.SetString("gmshBinaryPath", path)
    return path


@test
def fem_analysis_is_native_and_solves():
    """Create FEM analysis: a FEM workbench analysis that FreeCAD's own gmsh and CalculiX
    tools mesh and solve; the pushed face moves as prescribed, the frame does not."""
    from femmesh.gmshtools import GmshTools
    from femtools import ccxtools

    _gmsh_for_freecad()
    doc = new_doc("fem")
    obj = feature.make_preset(doc, "pent-quad-pent")
    obj.GridX = 3
    obj.GridY = 3
    doc.recompute()
    before = len(doc.Objects)
    try:
        fem.make_analysis(obj, material="cheese")
    except fem.FemSetupError as e:
        assert "cheese" in str(e)
    else:
        raise AssertionError("an unknown material was accepted")
    assert len(doc.Objects) == before  # nothing left behind
    analysis = fem.make_analysis(obj, displacement=0.001)
    # The same tile tessera.fem would push.
    assert analysis.TesseraLoadedTile == "tile_0_1_1"
    kinds = [o.TypeId for o in analysis.Group]
    for kind in ("Fem::FemSolverObjectPython", "App::MaterialObjectPython", "Fem::FemMeshObjectPython",
                 "Fem::ConstraintFixed", "Fem::ConstraintDisplacement", "Fem::ConstraintContact"):
        assert kind in kinds, f"{kind} missing from {sorted(set(kinds))}"
    contacts = [o for o in analysis.Group if o.TypeId == "Fem::ConstraintContact"]
    # One slave and one master face each (FreeCAD merges two faces of one object into one entry).
    assert all(sum(len(subs) for _, subs in c.References) == 2 for c in contacts) and len(contacts) > 4
    mesh = next(o for o in analysis.Group if o.TypeId == "Fem::FemMeshObjectPython")
    # gmsh's warnings come back as text (ill-shaped tets on the loft's triangulated faces).
    warnings = GmshTools(mesh).create_mesh()
    assert mesh.FemMesh.VolumeCount > 100, warnings
    solver = next(o for o in analysis.Group if o.TypeId == "Fem::FemSolverObjectPython")
    tools = ccxtools.FemToolsCcx(analysis, solver)
    tools.purge_results()
    tools.run()
    results = [o for o in analysis.Group if o.isDerivedFrom("Fem::FemResultObjectPython")]
    assert len(results) == 1, [o.Name for o in analysis.Group]
    result = results[0]
    assert max(result.vonMises) > 0.0
    nodes = mesh.FemMesh.Nodes
    moved = dict(zip(result.NodeNumbers, result.DisplacementVectors))
    geometry = mesh.Part
    displacement = next(o for o in analysis.Group if o.TypeId == "Fem::ConstraintDisplacement")
    (ref_obj, top_names), = displacement.References
    fixed = next(o for o in analysis.Group if o.TypeId == "Fem::ConstraintFixed")
    (fix_obj, fixed_names), = fixed.References
    top = [geometry.Shape.getElement(n) for n in top_names]
    frame = [geometry.Shape.getElement(n) for n in fixed_names[:50]]

    def on(faces, p):
        v = Part.Vertex(p)
        return any(f.distToShape(v)[0] < 1e-6 for f in faces)

    pushed = [moved[n] for n, p in nodes.items() if on(top, p)]
    held = [moved[n] for n, p in list(nodes.items())[::7] if on(frame, p)]
    assert len(pushed) > 3 and len(held) > 3
    assert all(abs(d.z - 0.001) < 1e-9 and abs(d.x) < 1e-9 and abs(d.y) < 1e-9 for d in pushed)
    assert all(d.Length < 1e-12 for d in held)
    App.closeDocument(doc.Name)


# ----------------------------------------------------------------------------- runner


def main() -> int:
    import time

    passed = failed = 0
    # TESSERA_TEST_ONLY=name1,name2 runs those tests alone (iterating on one by hand).
    only = [n for n in os.environ.get("TESSERA_TEST_ONLY", "").split(",") if n]
    for fn in RESULTS:
        if only and fn.__name__ not in only:
            continue
        start = time.perf_counter()
        try:
            fn()
        except Exception:  # noqa: BLE001 - a failing test is reported, the run goes on
            failed += 1
            print(f"\nFAIL {fn.__name__}\n{traceback.format_exc()}")
            for name in list(App.listDocuments()):
                App.closeDocument(name)
        else:
            passed += 1
            print(f"\nok   {fn.__name__} ({time.perf_counter() - start:.1f} s)")
    print(f"\nfreecad: {passed} passed, {failed} failed")
    return 1 if failed else 0


status = main()
sys.stdout.flush()
os._exit(status)
