"""Equilibrium of a Tessera object (`tessera.Assembly.equilibrium`: rigid blocks, no tension,
Coulomb friction): the verdict and load factor in read-only properties (group "Equilibrium")
and the report view, and the contact forces drawn in the 3D view as a `<Name>_Forces` Part
object beside it: one cylinder per loaded contact from its centre of pressure along the force
it carries, thickness growing with the force.

Importable without the GUI: `analyse(obj)` is the scripting function the command calls.
"""

from __future__ import annotations

import math

import FreeCAD as App
import Part

import tessera

#: Property group of the analysis.
GROUP = "Equilibrium"
#: The frames the kernel knows.
FRAMES = ["ring", "boundary", "rim"]
#: `EquilibriumState` of an object never analysed (or recomputed since).
NOT_ANALYSED = "not analysed"
#: The longest force cylinder, as a fraction of the largest tile's diagonal.
ARROW_LENGTH = 0.35
#: The thickest cylinder's radius, as a fraction of its length.
ARROW_RADIUS = 0.06

#: Property flags (App::PropertyType): read-only in the editor, output.
_READ_ONLY, _OUTPUT = 1, 8

#: The settings: name, type, doc, default.
SETTINGS = (
    ("EquilibriumFixed", "App::PropertyEnumeration",
     "Tiles held (the supports): ring (outer ring of grid cells) or boundary (tiles on the outline)", None),
    ("Friction", "App::PropertyFloat", "Coulomb friction coefficient of every contact", 0.6),
    ("Density", "App::PropertyFloat", "Density of the tiles (weight = density x volume x 9.81)", 1.0),
    ("LoadTiles", "App::PropertyStringList", "Instance names (tile_<i>_<gx>_<gy>) that carry the load", None),
    ("LoadForce", "App::PropertyFloat", "Downward force on each of LoadTiles, at its centroid", 0.0),
)
#: The result properties: name, type, doc.
RESULTS = (
    ("EquilibriumState", "App::PropertyString", "Verdict of the last analysis (or 'not analysed')"),
    ("Stands", "App::PropertyBool", "Whether a compressive, friction-admissible force state carries the loads"),
    ("LoadFactor", "App::PropertyFloat", "Largest factor on the load that still stands (see LoadFactorKind)"),
    ("LoadFactorKind", "App::PropertyString", "finite, unbounded (rigid blocks), no_load or fails_under_weight"),
    ("EquilibriumFreeTiles", "App::PropertyInteger", "Tiles free to move"),
    ("LoadedContacts", "App::PropertyInteger", "Contacts that carry a force (one cylinder each)"),
    ("EquilibriumSummary", "App::PropertyString", "The kernel's summary (what `tessera equilibrium` prints)"),
)
#: Every property name of this module (reserved against preset parameter keys).
NAMES = tuple(name for name, *_ in SETTINGS) + tuple(name for name, _, _ in RESULTS)


def setup(obj) -> None:
    """Add the analysis properties that `obj` lacks (new objects and older documents)."""
    for name, kind, doc, default in SETTINGS:
        if name not in obj.PropertiesList:
            obj.addProperty(kind, name, GROUP, doc, _OUTPUT)
            if name == "EquilibriumFixed":
                obj.EquilibriumFixed = FRAMES
            elif default is not None:
                setattr(obj, name, default)
    for name, kind, doc in RESULTS:
        if name not in obj.PropertiesList:
            obj.addProperty(kind, name, GROUP, doc, _READ_ONLY | _OUTPUT)
    if not obj.EquilibriumState:
        obj.EquilibriumState = NOT_ANALYSED


def forces_object(obj):
    """The forces object of `obj`, or None."""
    return obj.Document.getObject(f"{obj.Name}_Forces")


def forget(obj) -> None:
    """The shape was rebuilt: the last analysis is about tiles that are gone (the forces
    object is emptied; it stays in the tree, so nothing the user linked to it breaks)."""
    if "EquilibriumState" not in obj.PropertiesList or obj.EquilibriumState == NOT_ANALYSED:
        return
    obj.EquilibriumState = NOT_ANALYSED
    obj.Stands = False
    obj.LoadFactor = 0.0
    obj.LoadFactorKind = ""
    obj.LoadedContacts = 0
    obj.EquilibriumSummary = ""
    forces = forces_object(obj)
    if forces is not None:
        forces.Shape = Part.Compound([])


def force_shape(result: tessera.Equilibrium, length_unit: float) -> tuple[Part.Shape, int]:
    """One cylinder per loaded contact, and how many."""
    loaded = [c for c in result.contacts if c["normal_force"] > 0.0]
    largest = max((math.dist(c["force"], (0, 0, 0)) for c in loaded), default=0.0)
    solids = []
    for c in loaded:
        size = math.dist(c["force"], (0, 0, 0))
        if largest <= 0.0 or size <= 1e-9 * largest:
            continue
        length = ARROW_LENGTH * length_unit * size / largest
        radius = ARROW_RADIUS * ARROW_LENGTH * length_unit * math.sqrt(size / largest)
        direction = App.Vector(*c["force"]).normalize()
        solids.append(Part.makeCylinder(radius, length, App.Vector(*c["pressure_centre"]), direction))
    return Part.Compound(solids), len(solids)


def analyse(obj, loads: list | None = None) -> tessera.Equilibrium:
    """Analyse the Tessera object `obj` (its recipe and grid) with its Equilibrium settings (or
    `loads` as `(tile, (fx, fy, fz))` pairs in the object's own frame instead of LoadTiles /
    LoadForce), gravity down the document's -z, write the
    verdict into its properties and the report view, draw the forces, and return the kernel's
    result. Raises the kernel's error (`tessera.LoadError`...) and leaves everything as it
    was."""
    proxy = getattr(obj, "Proxy", None)
    if not hasattr(proxy, "assembly"):
        raise TypeError(f"{obj.Label} is not a Tessera object")
    setup(obj)
    # Gravity and "downward" point down the document's -z, in the object's own frame (its
    # Placement may turn it, e.g. a panel stood up as a wall).
    # (A copy through its quaternion: `inverted()` on the property's own rotation marks the
    # object touched.)
    inverse = App.Rotation(*obj.Placement.Rotation.Q).inverted()
    local = lambda v: tuple(inverse.multVec(App.Vector(*v)))  # noqa: E731
    if loads is None:
        loads = [(name, local((0.0, 0.0, -float(obj.LoadForce)))) for name in obj.LoadTiles] if obj.LoadForce else []
    try:
        from .feature import placed  # feature imports this module

        assembly, shown = placed(obj)
        # A shell's mapped tiles are blocks with the assembly's instance names.
        target = shown.blocks() if shown is not assembly else assembly
        result = target.equilibrium(
            fixed=obj.EquilibriumFixed,
            friction=float(obj.Friction),
            density=float(obj.Density),
            gravity=local((0.0, 0.0, -9.81)),
            loads=loads,
        )
    except tessera.TesseraError as error:
        App.Console.PrintError(f"Tessera equilibrium of {obj.Label}: {error}\n")
        raise
    shape, count = force_shape(result, result.length_unit)
    shape.Placement = obj.Placement
    forces = forces_object(obj)
    if forces is None:
        forces = obj.Document.addObject("Part::Feature", f"{obj.Name}_Forces")
        forces.Label = f"{obj.Label} forces"
        if App.GuiUp:
            forces.ViewObject.ShapeColor = (0.1, 0.3, 1.0)
    forces.Shape = shape
    obj.Stands = bool(result.stands)
    obj.LoadFactorKind = result.load_factor_kind
    obj.LoadFactor = float(result.load_factor) if result.load_factor is not None else 0.0
    obj.EquilibriumFreeTiles = len(result.free)
    obj.LoadedContacts = count
    obj.EquilibriumSummary = result.summary()
    factor = f"{result.load_factor:.4g}" if result.load_factor is not None else result.load_factor_kind
    obj.EquilibriumState = ("stands" if result.stands else "does not stand") + f" (load factor {factor})"
    App.Console.PrintMessage(f"Tessera equilibrium of {obj.Label}:\n{result.summary()}\n")
    return result
