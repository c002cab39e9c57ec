"""GUI commands of the workbench: add a preset object, add a loft of the selected curves, tile
the selected face,
analyse the selected object's interlocking and equilibrium, build its FEM analysis, export the selected Tessera object's tiles through the kernel (OBJ, STL, PLY, 3MF)."""

from __future__ import annotations

import FreeCAD as App
import FreeCADGui as Gui

from . import icon


class AddPreset:
    """Add a Tessera preset object (choose the preset in its properties)."""

    def GetResources(self):
        return {
            "Pixmap": icon("tessera_preset"),
            "MenuText": "Preset tiles",
            "ToolTip": "Add a parametric assembly of a Tessera preset (Delaunay Lofts, Abeille tiles); "
            "choose the preset and its parameters in the property editor",
        }

    def IsActive(self) -> bool:
        return True

    def Activated(self) -> None:
        from . import feature

        doc = App.ActiveDocument or App.newDocument()
        doc.openTransaction("Tessera preset")
        obj = feature.make_preset(doc)
        doc.commitTransaction()
        doc.recompute()
        Gui.Selection.clearSelection()
        Gui.Selection.addSelection(obj)
        Gui.SendMsgToActiveView("ViewFit")


class AddCurves:
    """Add a Delaunay Loft whose sites are the selected curves."""

    def GetResources(self):
        return {
            "Pixmap": icon("tessera_curves"),
            "MenuText": "Loft of selected curves",
            "ToolTip": "Add a Delaunay Loft whose control curves are the selected wires, sketches or edges "
            "(each from z = 0 to the top, inside a periodic W x H domain)",
        }

    def IsActive(self) -> bool:
        return bool(Gui.Selection.getSelection())

    def Activated(self) -> None:
        from . import feature

        curves = [o for o in Gui.Selection.getSelection() if getattr(o, "Shape", None) and o.Shape.Edges]
        if not curves:
            App.Console.PrintError("Tessera: select wires, sketches or edges first\n")
            return
        box = curves[0].Shape.BoundBox
        for c in curves[1:]:
            box.add(c.Shape.BoundBox)
        size = (max(box.XLength, 1.0), max(box.YLength, 1.0), max(box.ZMax, 1e-3))
        doc = curves[0].Document
        doc.openTransaction("Tessera curves")
        obj = feature.make_curves(curves, size, doc)
        doc.commitTransaction()
        for c in curves:
            c.ViewObject.hide()
        doc.recompute()


def _selected_face():
    """(object, "FaceN") of the one face selected in the 3D view, or None."""
    picks = [(sel.Object, name) for sel in Gui.Selection.getSelectionEx() for name in sel.SubElementNames
             if name.startswith("Face")]
    return picks[0] if len(picks) == 1 else None


class TileFace:
    """Tile the selected face: a preset's grid over the face's (u, v) range, z along its normal."""

    def GetResources(self):
        return {
            "Pixmap": icon("tessera_preset"),
            "MenuText": "Tile selected face",
            "ToolTip": "Add a parametric assembly whose tiles follow the selected face (a curved shell over its "
            "own u, v parameters; editing the face's object recomputes the tiles)",
        }

    def IsActive(self) -> bool:
        return _selected_face() is not None

    def Activated(self) -> None:
        from . import feature

        pick = _selected_face()
        if pick is None:
            App.Console.PrintError("Tessera: select one face first\n")
            return
        source, face = pick
        doc = source.Document
        doc.openTransaction("Tessera face")
        obj = feature.make_on_face(source, face, doc)
        doc.commitTransaction()
        doc.recompute()
        Gui.Selection.clearSelection()
        Gui.Selection.addSelection(obj)


class Export:
    """Export the selected Tessera object's tiles with the kernel's exporters."""

    def GetResources(self):
        return {
            "Pixmap": icon("tessera_export"),
            "MenuText": "Export tiles (OBJ, STL, PLY, 3MF, USD)",
            "ToolTip": "Write one mesh object per placed tile of the selected Tessera object; USD "
            "(.usda, .usdc): one prototype per unique shape, instanced, in millimetres "
            "(STEP: use File > Export on the object itself)",
        }

    def IsActive(self) -> bool:
        sel = Gui.Selection.getSelection()
        return len(sel) == 1 and hasattr(getattr(sel[0], "Proxy", None), "assembly")

    def Activated(self) -> None:
        from PySide import QtGui

        from . import feature

        obj = Gui.Selection.getSelection()[0]
        path, _ = QtGui.QFileDialog.getSaveFileName(
            Gui.getMainWindow(),
            "Export tiles",
            obj.Label + ".3mf",
            "Meshes (*.3mf *.obj *.stl *.ply);;USD (*.usda *.usdc)",
        )
        if not path:
            return
        try:
            feature.export(obj, path)
        except Exception as error:  # noqa: BLE001 - shown to the user
            App.Console.PrintError(f"Tessera export: {error}\n")
            QtGui.QMessageBox.critical(Gui.getMainWindow(), "Tessera export", str(error))
            return
        App.Console.PrintMessage(f"Tessera: wrote {path}\n")


class Interlock:
    """Analyse whether the selected Tessera object interlocks with its frame held."""

    def GetResources(self):
        return {
            "Pixmap": icon("tessera_interlock"),
            "MenuText": "Analyse interlocking",
            "ToolTip": "Rigid-block interlocking analysis of the selected Tessera object with its frame "
            "(InterlockFixed: ring or boundary) held; the verdict goes to its Interlocking properties and "
            "the report view, the tiles that can move are shown in red",
        }

    def IsActive(self) -> bool:
        sel = Gui.Selection.getSelection()
        return len(sel) == 1 and hasattr(getattr(sel[0], "Proxy", None), "assembly")

    def Activated(self) -> None:
        from PySide import QtGui

        from . import interlock

        obj = Gui.Selection.getSelection()[0]
        doc = obj.Document
        doc.openTransaction("Tessera interlocking")
        try:
            result = interlock.analyse(obj)
        except Exception as error:  # noqa: BLE001 - shown to the user
            doc.abortTransaction()
            QtGui.QMessageBox.critical(Gui.getMainWindow(), "Tessera interlocking", str(error))
            return
        doc.commitTransaction()
        if not result.interlocked:
            App.Console.PrintWarning(
                f"Tessera: {obj.Label} is not interlocked: {len(result.moving)} tiles can move (shown in red)\n"
            )


class Equilibrium:
    """Analyse whether the selected Tessera object stands under its weight and load."""

    def GetResources(self):
        return {
            "Pixmap": icon("tessera_equilibrium"),
            "MenuText": "Analyse equilibrium",
            "ToolTip": "Rigid-block equilibrium with friction of the selected Tessera object (its Equilibrium "
            "properties: frame, friction, density, load on LoadTiles): the verdict and load factor go to its "
            "Equilibrium properties and the report view, the contact forces are drawn as cylinders",
        }

    def IsActive(self) -> bool:
        sel = Gui.Selection.getSelection()
        return len(sel) == 1 and hasattr(getattr(sel[0], "Proxy", None), "assembly")

    def Activated(self) -> None:
        from PySide import QtGui

        from . import equilibrium

        obj = Gui.Selection.getSelection()[0]
        doc = obj.Document
        doc.openTransaction("Tessera equilibrium")
        try:
            result = equilibrium.analyse(obj)
        except Exception as error:  # noqa: BLE001 - shown to the user
            doc.abortTransaction()
            QtGui.QMessageBox.critical(Gui.getMainWindow(), "Tessera equilibrium", str(error))
            return
        doc.commitTransaction()
        if not result.stands:
            App.Console.PrintWarning(f"Tessera: {obj.Label} does not stand: {obj.EquilibriumState}\n")


class CreateFem:
    """Build a native FEM analysis of the selected Tessera object."""

    def GetResources(self):
        return {
            "Pixmap": icon("tessera_fem"),
            "MenuText": "Create FEM analysis",
            "ToolTip": "A FEM workbench analysis of the selected Tessera object: its middle tile pushed up out of "
            "its frame (the other tiles touching it, held), CalculiX solver, PLA, gmsh mesh, fixed, displacement "
            "and contact constraints from the kernel's interfaces; mesh and run it in the FEM workbench",
        }

    def IsActive(self) -> bool:
        sel = Gui.Selection.getSelection()
        return len(sel) == 1 and hasattr(getattr(sel[0], "Proxy", None), "assembly")

    def Activated(self) -> None:
        from PySide import QtGui

        from . import fem

        obj = Gui.Selection.getSelection()[0]
        doc = obj.Document
        doc.openTransaction("Tessera FEM analysis")
        try:
            analysis = fem.make_analysis(obj)
        except Exception as error:  # noqa: BLE001 - shown to the user
            doc.abortTransaction()
            QtGui.QMessageBox.critical(Gui.getMainWindow(), "Tessera FEM analysis", str(error))
            return
        doc.commitTransaction()
        App.Console.PrintMessage(
            f"Tessera: {analysis.Label} built ({analysis.TesseraLoadedTile} pushed); mesh it and run CalculiX "
            "in the FEM workbench\n"
        )


COMMANDS = {
    "Tessera_AddPreset": AddPreset(),
    "Tessera_AddCurves": AddCurves(),
    "Tessera_TileFace": TileFace(),
    "Tessera_Interlock": Interlock(),
    "Tessera_Equilibrium": Equilibrium(),
    "Tessera_CreateFem": CreateFem(),
    "Tessera_Export": Export(),
}


def register() -> list[str]:
    """Register the commands with FreeCAD; return their names in toolbar order."""
    for name, command in COMMANDS.items():
        Gui.addCommand(name, command)
    return list(COMMANDS)
