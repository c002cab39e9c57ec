# Tessera workbench, application part (FreeCAD and FreeCADCmd). FreeCAD puts this folder on
# sys.path; tessera_wb adds the bundled `tessera` module (lib/) next to it. The proxies of
# the document objects live in tessera_wb.feature, imported when an object needs them.
import tessera_wb

tessera_wb.use_bundled_module()
