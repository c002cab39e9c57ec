"""Curve objects drawn in Blender as control curves of a Delaunay Loft.

The domain is an axis-aligned box in world space: the bounds of an empty (its display cube,
scaled) or of any other object (its evaluated bounding box). Its lower corner is the origin
of the kernel's coordinates; W x H is the periodic rectangle, T the thickness. Each curve
is the polyline of its evaluated points (Blender's own tessellation of the spline, modifiers
included) in world space, relative to that corner; the kernel orients it so z increases,
cuts it to 0 <= z <= T (`tessera.curve_from_samples`) and checks everything else (turning
back in z, coincident sites, degenerate input).
"""

from __future__ import annotations

import json
from typing import Any

import bpy
import numpy as np
import numpy.typing as npt
from mathutils import Vector

class CurveInputError(ValueError):
    """A selection or curve that cannot be a set of control curves; names the object."""


def domain_of(ob: bpy.types.Object) -> tuple[Vector, tuple[float, float, float]]:
    """The world-space box of `ob`: (lower corner, (W, H, T))."""
    if ob.type == "EMPTY":
        size = ob.empty_display_size
        local = [Vector((x, y, z)) * size for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]
    else:
        local = [Vector(c) for c in ob.bound_box]
    world = [ob.matrix_world @ c for c in local]
    lo = Vector(min(c[i] for c in world) for i in range(3))
    hi = Vector(max(c[i] for c in world) for i in range(3))
    size = tuple(float(hi[i] - lo[i]) for i in range(3))
    if min(size) <= 0.0:
        raise CurveInputError(f"domain object '{ob.name}' has an empty box {size}: it needs W, H, T > 0")
    return lo, size  # type: ignore[return-value]


def sample(
    ob: bpy.types.Object,
    depsgraph: bpy.types.Depsgraph,
    origin: Vector,
    thickness: float,
) -> npt.NDArray[np.float64]:
    """The evaluated points of curve object `ob` in domain coordinates, z from 0 to T."""
    evaluated = ob.evaluated_get(depsgraph)
    mesh = evaluated.to_mesh()
    try:
        n = len(mesh.vertices)
        co = np.empty(3 * n, dtype=np.float64)
        mesh.vertices.foreach_get("co", co)
        n_edges = len(mesh.edges)
    finally:
        evaluated.to_mesh_clear()
    if n < 2:
        raise CurveInputError(f"curve '{ob.name}' has {n} evaluated points, needs at least 2")
    if n_edges != n - 1:
        raise CurveInputError(
            f"curve '{ob.name}' must be one open spline (it has {n} points and {n_edges} segments: "
            "cyclic, several splines, or bevelled)"
        )
    m = np.array(ob.matrix_world, dtype=np.float64)
    pts = co.reshape(-1, 3) @ m[:3, :3].T + m[:3, 3] - np.array(origin, dtype=np.float64)
    # The kernel orients the points by z, drops repeats, cuts them to 0..T and names what is
    # wrong; the message names the object instead of the curve's index.
    import tessera

    try:
        return tessera.curve_from_samples(pts, thickness)
    except tessera.CurveError as e:
        reason = str(e).split(": ", 1)[-1]
        raise CurveInputError(f"curve '{ob.name}' {reason}") from e


def selection(context: bpy.types.Context) -> tuple[list[bpy.types.Object], bpy.types.Object]:
    """The selected curve objects and the domain object (the active object when it is not a
    curve, otherwise the one selected empty)."""
    selected = list(context.selected_objects)
    # Tile i grows from curve i: sorted by name, so the numbering does not depend on the
    # order of selection.
    curves = sorted((o for o in selected if o.type == "CURVE"), key=lambda o: o.name)
    active = context.view_layer.objects.active
    if not curves:
        raise CurveInputError("select the curve objects to use as control curves (none is selected)")
    if active is not None and active.type != "CURVE" and active.tessera.role == "NONE":
        return curves, active
    empties = [o for o in selected if o.type == "EMPTY" and o.tessera.role == "NONE"]
    if len(empties) == 1:
        return curves, empties[0]
    raise CurveInputError(
        "no domain: make an empty or a mesh (its bounds are the domain W x H x T) the active object, "
        "or select exactly one empty"
    )


def sites_json(
    curves: list[bpy.types.Object], domain: bpy.types.Object, depsgraph: bpy.types.Depsgraph
) -> tuple[str, tuple[float, float, float], Vector]:
    """The sampled curves as stored on the assembly (`TesseraObject.sites_json`)."""
    origin, size = domain_of(domain)
    sampled = [sample(c, depsgraph, origin, size[2]).tolist() for c in curves]
    data: dict[str, Any] = {"domain": list(size), "curves": sampled, "names": [c.name for c in curves]}
    return json.dumps(data), size, origin
