"""Interlocking analysis of a Tessera object (`tessera.Assembly.interlock`, the kernel's
rigid-block analysis): the verdict in read-only properties (group "Interlocking") and in the
report view; the view provider colours the solids the witness moves (`MovingSolids`).

Importable without the GUI: `analyse(obj)` is the scripting function the command calls.
"""

from __future__ import annotations

import FreeCAD as App

import tessera

#: Property group of the analysis.
GROUP = "Interlocking"
#: The frames the kernel knows, as `InterlockFixed` offers them.
FRAMES = ["ring", "boundary", "rim"]
#: `InterlockState` of an object never analysed (or recomputed since).
NOT_ANALYSED = "not analysed"

#: Property flags (App::PropertyType): read-only in the editor, output.
_READ_ONLY, _OUTPUT = 1, 8

#: The result properties: name, type, doc.
RESULTS = (
    ("InterlockState", "App::PropertyString", "Verdict of the last analysis (or 'not analysed')"),
    ("Interlocked", "App::PropertyBool", "Whether the free tiles cannot move with the frame held"),
    ("FixedTiles", "App::PropertyInteger", "Tiles held by the frame"),
    ("FreeTiles", "App::PropertyInteger", "Tiles free to move"),
    ("MovingTiles", "App::PropertyStringList", "Instance names of the tiles the witness motion moves"),
    ("MovingSolids", "App::PropertyIntegerList", "Indices in Shape.Solids of the tiles the witness moves"),
    ("InterlockSummary", "App::PropertyString", "The kernel's summary (what `tessera interlock` prints)"),
)

#: Every property name of this module (reserved against preset parameter keys).
NAMES = ("InterlockFixed", *(name for name, _, _ in RESULTS))


def setup(obj) -> None:
    """Add the analysis properties that `obj` lacks (new objects and older documents)."""
    if "InterlockFixed" not in obj.PropertiesList:
        obj.addProperty("App::PropertyEnumeration", "InterlockFixed", GROUP,
                        "Frame held by the analysis: ring (outer ring of grid cells), boundary "
                        "(tiles on the outline) or rim (the tiles a shell stands on)", _OUTPUT)
        obj.InterlockFixed = FRAMES
    for name, kind, doc in RESULTS:
        if name not in obj.PropertiesList:
            obj.addProperty(kind, name, GROUP, doc, _READ_ONLY | _OUTPUT)
    if not obj.InterlockState:
        obj.InterlockState = NOT_ANALYSED


def forget(obj) -> None:
    """The shape was rebuilt: the last analysis is about tiles that are gone."""
    if "InterlockState" not in obj.PropertiesList or obj.InterlockState == NOT_ANALYSED:
        return
    obj.InterlockState = NOT_ANALYSED
    obj.Interlocked = False
    obj.MovingTiles = []
    obj.MovingSolids = []
    obj.InterlockSummary = ""


def analyse(obj, fixed: str | list[str] | None = None) -> tessera.Interlock:
    """Analyse the Tessera object `obj` (its recipe and grid) with the frame `fixed` (default:
    its `InterlockFixed`; or a list of instance names), write the verdict into its properties
    and the report view, and return the kernel's result. Raises the kernel's error
    (`tessera.InterlockError`...) and leaves the properties as they were."""
    proxy = getattr(obj, "Proxy", None)
    if not hasattr(proxy, "assembly"):
        raise TypeError(f"{obj.Label} is not a Tessera object")
    setup(obj)
    frame = obj.InterlockFixed if fixed is None else fixed
    try:
        from .feature import placed  # feature imports this module

        # A shell's mapped tiles keep the assembly's instance names.
        assembly, shown = placed(obj)
        result = shown.interlock(fixed=frame)
    except tessera.TesseraError as error:
        App.Console.PrintError(f"Tessera interlocking of {obj.Label}: {error}\n")
        raise
    index = {name: i for i, name in enumerate(assembly.instance_names())}
    witness = result.witness
    obj.Interlocked = bool(result.interlocked)
    obj.FixedTiles = len(result.fixed)
    obj.FreeTiles = len(result.free)
    obj.MovingTiles = list(result.moving)
    obj.MovingSolids = [index[name] for name in result.moving]
    obj.InterlockSummary = result.summary()
    obj.InterlockState = (
        "interlocked" if result.interlocked else f"not interlocked ({witness.kind} witness)"
    )
    frame_text = frame if isinstance(frame, str) else f"{len(frame)} named tiles"
    App.Console.PrintMessage(f"Tessera interlocking of {obj.Label} ({frame_text} fixed):\n{result.summary()}\n")
    return result
