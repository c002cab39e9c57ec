"""Tests of the workbench's GUI part in the real FreeCAD GUI (on Xvfb, so the 3D view renders).

Run: HOME=$(mktemp -d) xvfb-run -a freecad -u USER_CFG tests/freecad/test_gui.py
-M target/freecad/Mod/Tessera, where USER_CFG autoloads TesseraWorkbench and hides the Start
page (scripts/sections/50-freecad.sh writes one). Documents are left open (closing a 3D view under offscreen Qt crashes
FreeCAD 0.20's Coin clean-up). The GUI prints into its report view, so
results go to $TESSERA_TEST_OUT (one `ok`/`FAIL` line per test and a closing
`freecad-gui: N passed, N failed`).
"""

import os
import shutil
import sys
import tempfile
import traceback

OUT = open(os.environ.get("TESSERA_TEST_OUT", os.path.join(tempfile.gettempdir(), "tessera-gui.out")), "w",
           buffering=1)
sys.stdout = sys.stderr = OUT

import FreeCAD as App  # noqa: E402
import FreeCADGui as Gui  # noqa: E402
import Part  # noqa: E402
from PySide import QtGui  # noqa: E402

import tessera  # noqa: E402
from tessera_wb import commands, feature, view  # noqa: E402

TMP = tempfile.mkdtemp(prefix="tessera-freecad-gui-")
TESTS = []


def test(fn):
    TESTS.append(fn)
    return fn


@test
def workbench_has_a_toolbar_and_menu_with_the_commands():
    Gui.activateWorkbench("TesseraWorkbench")
    assert type(Gui.activeWorkbench()).__name__ == "TesseraWorkbench", Gui.activeWorkbench()
    assert os.path.isfile(Gui.activeWorkbench().Icon), Gui.activeWorkbench().Icon
    names = set(Gui.listCommands())
    for name in commands.COMMANDS:
        assert name in names, name
        pixmap = commands.COMMANDS[name].GetResources()["Pixmap"]
        assert os.path.isfile(pixmap), pixmap
    bars = [b for b in Gui.getMainWindow().findChildren(QtGui.QToolBar) if b.windowTitle() == "Tessera"]
    assert bars, "no Tessera toolbar"
    assert len([a for a in bars[0].actions() if not a.isSeparator()]) == len(commands.COMMANDS)


@test
def add_preset_command_makes_a_coloured_parametric_object():
    doc = App.newDocument("gui")
    Gui.runCommand("Tessera_AddPreset")
    objs = [o for o in doc.Objects if type(getattr(o, "Proxy", None)).__name__ == "TesseraPreset"]
    assert len(objs) == 1, doc.Objects
    obj = objs[0]
    assert obj.isValid(), obj.Status
    vp = obj.ViewObject
    assert isinstance(vp.Proxy, view.ViewProviderTessera)
    assert os.path.isfile(vp.Proxy.getIcon())
    faces = sum(len(s.Faces) for s in obj.Shape.Solids)
    assert len(vp.DiffuseColor) == faces, (len(vp.DiffuseColor), faces)
    assert len(set(vp.DiffuseColor)) > 1, "one colour per tile expected"


@test
def add_curves_command_uses_the_selection():
    doc = App.newDocument("guicurves")
    curves = []
    for i, (x, dx) in enumerate(((0.0, 0.5), (1.0, 0.5))):
        o = doc.addObject("Part::Feature", f"Curve{i}")
        o.Shape = Part.makePolygon([App.Vector(x, 0, 0), App.Vector(x + dx, 0, 1)])
        curves.append(o)
    doc.recompute()
    Gui.Selection.clearSelection()
    for o in curves:
        Gui.Selection.addSelection(o)
    Gui.runCommand("Tessera_AddCurves")
    lofts = [o for o in doc.Objects if type(getattr(o, "Proxy", None)).__name__ == "TesseraCurves"]
    assert len(lofts) == 1, doc.Objects
    loft = lofts[0]
    assert [c.Name for c in loft.Curves] == [c.Name for c in curves]
    assert all(not c.ViewObject.Visibility for c in curves), "the curves are hidden under the loft"
    assert set(loft.ViewObject.Proxy.claimChildren()) == set(curves)
    # The domain is guessed from the curves' bounds (here 1 x 1 x 1; both sites on one row).
    assert loft.isValid(), loft.Status
    assert len(loft.Shape.Solids) == 2


@test
def tile_face_command_uses_the_selected_face():
    doc = App.newDocument("guiface")
    box = doc.addObject("Part::Box", "Box")
    box.Length, box.Width, box.Height = 4.0, 4.0, 1.0
    doc.recompute()
    top = next(f"Face{i + 1}" for i, f in enumerate(box.Shape.Faces) if abs(f.CenterOfMass.z - 1.0) < 1e-9)
    Gui.Selection.clearSelection()
    Gui.Selection.addSelection(box, top)
    Gui.runCommand("Tessera_TileFace")
    made = [o for o in doc.Objects if getattr(o, "ShellFace", None)]
    assert len(made) == 1, doc.Objects
    obj = made[0]
    assert obj.ShellFace[0] == box and list(obj.ShellFace[1]) == [top], obj.ShellFace
    assert obj.isValid(), obj.Status
    flat = tessera.generate(obj.Preset, (1, 1))
    assert len(obj.Shape.Solids) == obj.GridX * obj.GridY * len(flat)
    # A plane is an affine map of the grid: the tiles' volume is the face's area times the
    # assembly's thickness (the jagged outline adds what it takes away).
    volume = sum(s.Volume for s in obj.Shape.Solids)
    expected = 16.0 * flat.domain[2]
    assert abs(volume - expected) < 1e-6 * expected, (volume, expected)
    # On the face, centred on it: z within half the thickness of the top (the outline's jag
    # reaches past the face's sides, by less than a domain).
    box_all = obj.Shape.BoundBox
    half = flat.domain[2] / 2
    assert abs(box_all.ZMin - (1.0 - half)) < 1e-9 and abs(box_all.ZMax - (1.0 + half)) < 1e-9, box_all
    assert -1.0 < box_all.XMin < 0.5 and 3.5 < box_all.XMax < 5.0, box_all
    assert -1.0 < box_all.YMin < 0.5 and 3.5 < box_all.YMax < 5.0, box_all


@test
def document_with_view_providers_saves_and_reopens():
    doc = App.newDocument("guisave")
    obj = feature.make_preset(doc, tessera.presets()[0].name)
    doc.recompute()
    path = os.path.join(TMP, "gui.FCStd")
    doc.saveAs(path)
    # Open a copy: documents stay open in this test (closing a 3D view under offscreen Qt
    # crashes Coin's GL context clean-up in FreeCAD 0.20, outside the workbench).
    copy = os.path.join(TMP, "gui-copy.FCStd")
    shutil.copyfile(path, copy)
    doc = App.openDocument(copy)
    obj = doc.getObject(obj.Name)
    assert isinstance(obj.ViewObject.Proxy, view.ViewProviderTessera), obj.ViewObject.Proxy
    # The outlines come back with the document, before any recompute.
    outline = obj.ViewObject.Proxy.outline
    assert obj.ViewObject.DisplayMode == "Shaded", obj.ViewObject.DisplayMode
    assert outline.coords.point.getNum() == 2 * len(feature.outline_segments(obj)) > 0, outline.coords.point.getNum()
    assert outline.switch.whichChild.getValue() == 0
    obj.n = 2
    doc.recompute()
    assert obj.isValid(), obj.Status
    assert len(obj.ViewObject.DiffuseColor) == sum(len(s.Faces) for s in obj.Shape.Solids)
    Gui.Selection.clearSelection()
    Gui.Selection.addSelection(obj)
    assert commands.COMMANDS["Tessera_Export"].IsActive()


@test
def equilibrium_command_writes_the_verdict_and_draws_the_forces():
    doc = App.newDocument("guistand")
    obj = feature.make_preset(doc, "hex-quad-hex")
    obj.GridX, obj.GridY = 3, 3
    doc.recompute()
    QtGui.QApplication.processEvents()
    Gui.getMainWindow().setActiveWindow(Gui.getDocument(doc.Name).activeView())
    QtGui.QApplication.processEvents()
    Gui.Selection.clearSelection()
    Gui.Selection.addSelection(obj)
    assert commands.COMMANDS["Tessera_Equilibrium"].IsActive()
    Gui.runCommand("Tessera_Equilibrium")
    assert obj.Stands is True and obj.EquilibriumState.startswith("stands"), obj.EquilibriumState
    forces = doc.getObject(f"{obj.Name}_Forces")
    assert forces is not None and len(forces.Shape.Solids) == obj.LoadedContacts > 0
    assert forces.ViewObject.Visibility
    assert tuple(round(c, 2) for c in forces.ViewObject.ShapeColor[:3]) == (0.1, 0.3, 1.0)


@test
def interlock_command_colours_the_moving_solids():
    doc = App.newDocument("guilock")
    obj = feature.make_preset(doc, "scutoid")
    obj.GridX, obj.GridY = 3, 3
    doc.recompute()
    # Commands read the selection of the active document. The previous test's reopened
    # document activates its window when Qt gets to it (the recompute's progress bar runs
    # the event loop), so bring this one to the front as a user clicking its tab would.
    QtGui.QApplication.processEvents()
    Gui.getMainWindow().setActiveWindow(Gui.getDocument(doc.Name).activeView())
    QtGui.QApplication.processEvents()
    assert Gui.activeDocument().Document.Name == doc.Name, Gui.activeDocument().Document.Name
    Gui.Selection.clearSelection()
    Gui.Selection.addSelection(obj)
    assert commands.COMMANDS["Tessera_Interlock"].IsActive()
    Gui.runCommand("Tessera_Interlock")
    expected = tessera.generate("scutoid", (3, 3)).interlock()
    assert list(obj.MovingTiles) == expected.moving and obj.Interlocked is False
    moving = set(obj.MovingSolids)
    assert moving
    colours = list(obj.ViewObject.DiffuseColor)
    assert len(colours) == sum(len(s.Faces) for s in obj.Shape.Solids)
    start = 0
    red = tuple(round(c, 3) for c in view.MOVING_COLOUR[:3])
    for i, s in enumerate(obj.Shape.Solids):
        faces = colours[start : start + len(s.Faces)]
        start += len(s.Faces)
        is_red = {tuple(round(c, 3) for c in f[:3]) for f in faces} == {red}
        assert is_red == (i in moving), (i, faces[0])
    # A recompute forgets the verdict and the colours.
    obj.GridX = 4
    doc.recompute()
    assert list(obj.MovingSolids) == []
    assert all(tuple(round(c, 3) for c in f[:3]) != red for f in obj.ViewObject.DiffuseColor)


@test
def colours_come_from_the_kernel_palette_by_tile_or_shape():
    """The solids' colours are the kernel's palette (`tessera.palette`, the colours Blender and
    the USD exporter give the same tiles): by tile of the domain by default, by unique shape
    with ColourBy = Shape, mirror images included. FreeCAD stores 8-bit colours."""
    doc = App.newDocument("palette")
    obj = feature.make_preset(doc, "scutoid")
    obj.GridX, obj.GridY = 2, 1
    doc.recompute()
    plan = tessera.generate("scutoid", (2, 1)).scene()

    def solid_colour(k):
        first = sum(len(s.Faces) for s in obj.Shape.Solids[:k])
        faces = obj.ViewObject.DiffuseColor[first:first + len(obj.Shape.Solids[k].Faces)]
        assert len(set(faces)) == 1, f"solid {k}: {len(set(faces))} colours"
        return faces[0][:3]

    def near(a, b):
        return all(abs(x - y) <= 1.0 / 255.0 + 1e-9 for x, y in zip(a, b))

    for k, p in enumerate(plan.placements):
        assert near(solid_colour(k), tessera.palette(p.tile)), (k, solid_colour(k), tessera.palette(p.tile))
    obj.ColourBy = "Shape"
    doc.recompute()
    mirrored = 0
    for k, p in enumerate(plan.placements):
        assert near(solid_colour(k), plan.prototypes[p.shape].color), (k, p.name)
        mirrored += p.mirror
    assert mirrored > 0


def rendered_hues(doc, name: str) -> tuple[float, int]:
    """Render the document's 3D view (isometric, fitted) to a PNG as the user sees it and
    return the fraction of the model's pixels that are coloured (HSV saturation above 0.25;
    grey tiles and black edges are below) and the number of distinct hues (30-degree bins
    holding at least 1 % of the model's pixels)."""
    from PySide import QtCore

    Gui.getDocument(doc.Name).activeView().viewIsometric()
    Gui.SendMsgToActiveView("ViewFit")
    QtGui.QApplication.processEvents()
    QtCore.QThread.msleep(50)
    QtGui.QApplication.processEvents()
    path = os.path.join(TMP, f"{name}.png")
    Gui.getDocument(doc.Name).activeView().saveImage(path, 320, 240, "White")
    image = QtGui.QImage(path)
    assert not image.isNull(), path
    model = coloured = 0
    bins = {}
    for y in range(0, image.height(), 2):
        for x in range(0, image.width(), 2):
            c = QtGui.QColor(image.pixel(x, y))
            if c.red() > 245 and c.green() > 245 and c.blue() > 245:
                continue  # background
            model += 1
            if c.hsvSaturationF() > 0.25 and c.valueF() > 0.15:
                coloured += 1
                bins[c.hsvHue() // 30] = bins.get(c.hsvHue() // 30, 0) + 1
    assert model > 100, f"{name}: the view shows no model ({model} pixels)"
    hues = sum(1 for n in bins.values() if n >= 0.01 * model)
    return coloured / model, hues


@test
def tiles_are_drawn_in_their_colours_fresh_and_after_the_face_count_changes():
    """The pixels of the rendered 3D view carry the per-tile colours, for a new object and
    after an edit that changes the number of faces (FreeCAD rebuilds its view of the Shape
    after the proxy set the colours: set too early they stay in DiffuseColor but draw grey)."""
    doc = App.newDocument("pixels")
    obj = feature.make_preset(doc, "hex-quad-hex")
    doc.recompute()
    Gui.getDocument(doc.Name).activeView()  # the document's view exists
    share, hues = rendered_hues(doc, "fresh")
    assert share > 0.3 and hues >= 3, f"fresh object: {share:.0%} coloured, {hues} hues"
    obj.GridX = 2
    doc.recompute()
    share, hues = rendered_hues(doc, "grid")
    assert share > 0.3 and hues >= 3, f"after GridX = 2: {share:.0%} coloured, {hues} hues"


def dark_pixels(doc, name: str) -> tuple[int, int]:
    """Render the document's 3D view (isometric, fitted, 640 x 480) and count the model's
    pixels and its dark ones (value below 0.3: edges and outlines; the palette is lighter)."""
    from PySide import QtCore

    Gui.getDocument(doc.Name).activeView().viewIsometric()
    Gui.SendMsgToActiveView("ViewFit")
    for _ in range(3):
        QtGui.QApplication.processEvents()
        QtCore.QThread.msleep(50)
    path = os.path.join(TMP, f"{name}.png")
    Gui.getDocument(doc.Name).activeView().saveImage(path, 640, 480, "White")
    image = QtGui.QImage(path)
    assert not image.isNull(), path
    model = dark = 0
    for y in range(0, image.height(), 2):
        for x in range(0, image.width(), 2):
            c = QtGui.QColor(image.pixel(x, y))
            if c.red() > 245 and c.green() > 245 and c.blue() > 245:
                continue
            model += 1
            dark += c.valueF() < 0.3
    assert model > 1000, f"{name}: the view shows no model ({model} pixels)"
    return model, dark


@test
def twisted_faces_show_their_outlines_not_their_triangles():
    """A loft opens in Shaded mode with its feature edges drawn over the faces: the tile
    outlines, not the dense hatching of every triangle edge of the twisted faces that
    Flat Lines draws (which the user can still choose)."""
    doc = App.newDocument("outlines")
    obj = feature.make_preset(doc, "hex-quad-hex")
    doc.recompute()
    vobj = obj.ViewObject
    assert vobj.DisplayMode == "Shaded", vobj.DisplayMode
    switch = vobj.Proxy.outline.switch
    model, outlined = dark_pixels(doc, "outlined")
    vobj.DisplayMode = "Flat Lines"
    assert switch.whichChild.getValue() == -1  # the solids' own edges instead
    _, hatched = dark_pixels(doc, "hatched")
    vobj.DisplayMode = "Shaded"
    assert switch.whichChild.getValue() == 0
    switch.whichChild = -1
    _, bare = dark_pixels(doc, "bare")
    switch.whichChild = 0
    print(f"     dark pixels of {model}: outlined {outlined}, no outline {bare}, Flat Lines {hatched}")
    assert outlined > bare + 0.01 * model, "the outlines are not drawn"
    assert hatched > 2 * outlined, "the outlines are as dense as every triangle edge"
    # Hidden objects hide their outline too (FreeCAD hides the mode switch, not the root).
    vobj.Visibility = False
    assert switch.whichChild.getValue() == -1
    vobj.Visibility = True
    assert switch.whichChild.getValue() == 0
    # After an edit the outline follows the new shape.
    before = len(feature.outline_segments(obj))
    obj.GridX = 2
    doc.recompute()
    assert vobj.Proxy.outline.coords.point.getNum() == 2 * len(feature.outline_segments(obj)) == 4 * before
    # A second attach (the proxy set again) replaces the nodes instead of adding stale ones.
    view.ViewProviderTessera(vobj)
    root = vobj.RootNode
    names = [root.getChild(i).getName().getString() for i in range(root.getNumChildren())]
    assert names.count("TesseraOutline") == 1 and names.count("TesseraOutlineOffset") == 1, names
    assert vobj.Proxy.outline.coords.point.getNum() == 2 * len(feature.outline_segments(obj))


def main() -> int:
    passed = failed = 0
    for fn in TESTS:
        try:
            fn()
        except Exception:  # noqa: BLE001 - reported, the run goes on
            failed += 1
            print(f"FAIL {fn.__name__}\n{traceback.format_exc()}")
        else:
            passed += 1
            print(f"ok   {fn.__name__}")
    print(f"freecad-gui: {passed} passed, {failed} failed")
    return 1 if failed else 0


status = main()
OUT.flush()
os._exit(status)
