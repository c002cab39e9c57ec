"""Curve objects drawn in Blender as control curves of a Delaunay Loft.

The domain is an axis-aligned box in world space: the bounds of an empty (its display cube,
scaled) or of any other object (its evaluated bounding box). Its lower corner is the origin
of the kernel's coordinates; W x H is the periodic rectangle, T the thickness. Each curve
is the polyline of its evaluated points (Blender's own tessellation of the spline, modifiers
included) in world space, relative to that corner, oriented so z increases, and cut to
0 <= z <= T. Everything else (coincident sites, degenerate input) is checked by the kernel.
"""

from __future__ import annotations

import json
from typing import Any

import bpy
import numpy as np
import numpy.typing as npt
from mathutils import Vector

# Relative to T: ends of a curve this close to z = 0 or z = T are snapped onto them.
END_SNAP = 1e-6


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
    if pts[-1, 2] < pts[0, 2]:
        pts = pts[::-1]
    dz = np.diff(pts[:, 2])
    if np.any(dz <= 0.0):
        k = int(np.argmax(dz <= 0.0))
        raise CurveInputError(
            f"curve '{ob.name}' turns back in z near z = {pts[k, 2]:.4g} (a control curve must cross "
            "every height of the domain exactly once)"
        )
    return _clip(ob.name, pts, thickness)


def _clip(name: str, pts: npt.NDArray[np.float64], thickness: float) -> npt.NDArray[np.float64]:
    """`pts` (z increasing) cut to 0..T by linear interpolation; ends within END_SNAP snap."""
    snap = END_SNAP * thickness
    z0, z1 = pts[0, 2], pts[-1, 2]
    if z0 > snap or z1 < thickness - snap:
        raise CurveInputError(
            f"curve '{name}' spans z {z0:.4g}..{z1:.4g} of the domain, needs 0..{thickness:.4g} "
            "(the full thickness of the domain box)"
        )
    z = pts[:, 2]
    inside = (z > snap) & (z < thickness - snap)
    bottom = np.array([np.interp(0.0, z, pts[:, 0]), np.interp(0.0, z, pts[:, 1]), 0.0])
    top = np.array([np.interp(thickness, z, pts[:, 0]), np.interp(thickness, z, pts[:, 1]), thickness])
    return np.vstack([bottom, pts[inside], top])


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
