# Tessera workbench, GUI part: the workbench with its toolbar and menu. Everything else is
# imported from tessera_wb when the workbench is first activated.
import FreeCADGui as Gui


class TesseraWorkbench(Gui.Workbench):
    """Space-filling, interlocking tiles (Delaunay Lofts, Abeille tiles) as Part solids."""

    MenuText = "Tessera"
    ToolTip = "Space-filling, topologically interlocking tiles as parametric Part solids"

    def __init__(self):
        import tessera_wb

        self.__class__.Icon = tessera_wb.icon("tessera")

    def Initialize(self):
        from tessera_wb import commands

        names = commands.register()
        self.appendToolbar("Tessera", names)
        self.appendMenu("Tessera", names)

    def GetClassName(self):
        return "Gui::PythonWorkbench"


Gui.addWorkbench(TesseraWorkbench())
