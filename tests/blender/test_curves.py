"""Curve objects drawn in Blender as control curves (Add > Mesh > Tessera > From Selected
Curves), the domain given by an empty or the active object's bounds; bad input reports an
error and leaves the scene exactly as it was."""

from __future__ import annotations

import math

import bpy
import pytest
from mathutils import Vector
from scene_checks import check_closed_manifold, geometry, snapshot, tiles

W, H, T = 2.0, math.sqrt(3.0), 1.0
# Where the domain box's lower corner sits in the world (not the origin, on purpose).
CORNER = Vector((5.0, -1.0, 0.5))


def hex_quad_hex_sites() -> list[list[tuple[float, float, float]]]:
    """Two sites per row, two rows (the README's example): straight lines, z from 0 to T."""
    h = H / 2.0
    return [
        [(0.0, 0.0, 0.0), (0.5, 0.0, T)],
        [(1.0, 0.0, 0.0), (1.5, 0.0, T)],
        [(0.5, h, 0.0), (0.0, h, T)],
        [(1.5, h, 0.0), (1.0, h, T)],
    ]


def poly_curve(name: str, points, *, reverse: bool = False) -> bpy.types.Object:
    """A poly curve object through `points` (domain coordinates), placed at CORNER."""
    pts = list(reversed(points)) if reverse else list(points)
    data = bpy.data.curves.new(name, "CURVE")
    data.dimensions = "3D"
    spline = data.splines.new("POLY")
    spline.points.add(len(pts) - 1)
    for point, co in zip(spline.points, pts, strict=True):
        point.co = (*co, 1.0)
    ob = bpy.data.objects.new(name, data)
    ob.location = CORNER
    bpy.context.scene.collection.objects.link(ob)
    return ob


def bezier_curve(name: str, points) -> bpy.types.Object:
    """A smooth Bezier curve (automatic handles) through `points`, placed at CORNER."""
    data = bpy.data.curves.new(name, "CURVE")
    data.dimensions = "3D"
    data.resolution_u = 8
    spline = data.splines.new("BEZIER")
    spline.bezier_points.add(len(points) - 1)
    for point, co in zip(spline.bezier_points, points, strict=True):
        point.co = co
        point.handle_left_type = point.handle_right_type = "AUTO"
    ob = bpy.data.objects.new(name, data)
    ob.location = CORNER
    bpy.context.scene.collection.objects.link(ob)
    return ob


def domain_empty() -> bpy.types.Object:
    """An empty whose display cube is the domain box W x H x T at CORNER."""
    ob = bpy.data.objects.new("Domain", None)
    ob.empty_display_type = "CUBE"
    ob.empty_display_size = 1.0
    ob.location = CORNER + Vector((W / 2, H / 2, T / 2))
    ob.scale = (W / 2, H / 2, T / 2)
    bpy.context.scene.collection.objects.link(ob)
    return ob


def select(objects, active) -> None:
    for ob in bpy.context.view_layer.objects:
        ob.select_set(False)
    for ob in objects:
        ob.select_set(True)
    bpy.context.view_layer.objects.active = active


def check_tiles(root, count: int) -> None:
    objects = tiles(root)
    assert root.tessera.error == ""
    assert len(objects) == count
    total = sum(check_closed_manifold(ob.data) for ob in objects)
    assert total == pytest.approx(W * H * T, rel=1e-6)


def test_poly_curves_and_an_empty_give_tiles(scene) -> None:
    # One curve drawn top to bottom: the add-on orients it by z.
    curves = [poly_curve(f"Site{i}", p, reverse=(i == 2)) for i, p in enumerate(hex_quad_hex_sites())]
    domain = domain_empty()
    select(curves + [domain], domain)
    assert bpy.ops.object.tessera_add_from_curves() == {"FINISHED"}
    root = bpy.context.active_object
    assert root.tessera.source == "CURVES"
    check_tiles(root, 4)
    assert len(root.tessera.report.events) > 0  # the quad layer at mid-height
    assert (root.matrix_world.translation - CORNER).length < 1e-6


def test_bezier_curves_with_a_mesh_as_domain(scene) -> None:
    sites = hex_quad_hex_sites()
    curves = []
    for i, (a, b) in enumerate(sites):
        mid = ((a[0] + b[0]) / 2 + 0.15 * (-1) ** (i // 2), a[1], T / 2)
        curves.append(bezier_curve(f"Bezier{i}", [a, mid, b]))
    centre = CORNER + Vector((W / 2, H / 2, T / 2))
    bpy.ops.mesh.primitive_cube_add(size=1.0, location=centre, scale=(W, H, T))
    box = bpy.context.active_object
    select(curves + [box], box)
    assert bpy.ops.object.tessera_add_from_curves() == {"FINISHED"}
    root = bpy.context.active_object
    check_tiles(root, 4)
    layers = root.tessera.report.layers
    assert layers > 3  # curved paths need refinement layers
    root.tessera.hermite = True  # smooth interpolation of the sampled points
    check_tiles(root, 4)
    root.tessera.tolerance = 1e-4
    check_tiles(root, 4)
    assert root.tessera.report.layers > layers


def test_update_from_curves_follows_an_edited_curve(scene) -> None:
    curves = [poly_curve(f"Site{i}", p) for i, p in enumerate(hex_quad_hex_sites())]
    domain = domain_empty()
    select(curves + [domain], domain)
    bpy.ops.object.tessera_add_from_curves()
    root = bpy.context.active_object
    old = geometry(root)
    curves[0].data.splines[0].points[1].co = (0.3, 0.1, T, 1.0)
    assert bpy.ops.object.tessera_update_from_curves() == {"FINISHED"}
    check_tiles(root, 4)
    assert geometry(root) != old


def test_coincident_curves_report_an_error_and_create_nothing(scene) -> None:
    sites = hex_quad_hex_sites()
    curves = [poly_curve(f"Site{i}", p) for i, p in enumerate(sites)]
    curves.append(poly_curve("Twin", sites[1]))
    domain = domain_empty()
    select(curves + [domain], domain)
    before = snapshot()
    with pytest.raises(RuntimeError) as error:
        bpy.ops.object.tessera_add_from_curves()
    message = bpy.context.window_manager.tessera_error
    assert message and message in str(error.value)
    assert "'Site1'" in message and "'Twin'" in message
    assert snapshot() == before


def test_empty_selection_reports_an_error_and_creates_nothing(scene) -> None:
    poly_curve("Site0", hex_quad_hex_sites()[0])
    select([], None)
    before = snapshot()
    with pytest.raises(RuntimeError, match="select the curve objects"):
        bpy.ops.object.tessera_add_from_curves()
    assert snapshot() == before


def test_curve_short_of_the_domain_is_named(scene) -> None:
    sites = hex_quad_hex_sites()
    curves = [poly_curve(f"Site{i}", p) for i, p in enumerate(sites[:3])]
    curves.append(poly_curve("Short", [(1.5, H / 2, 0.0), (1.0, H / 2, 0.6)]))
    domain = domain_empty()
    select(curves + [domain], domain)
    before = snapshot()
    with pytest.raises(RuntimeError, match="'Short'"):
        bpy.ops.object.tessera_add_from_curves()
    assert snapshot() == before


def test_update_to_coincident_curves_keeps_the_tiles(scene) -> None:
    curves = [poly_curve(f"Site{i}", p) for i, p in enumerate(hex_quad_hex_sites())]
    domain = domain_empty()
    select(curves + [domain], domain)
    bpy.ops.object.tessera_add_from_curves()
    root = bpy.context.active_object
    old = geometry(root)
    old_sites = root.tessera.sites_json
    before = snapshot()
    for src, dst in zip(curves[0].data.splines[0].points, curves[1].data.splines[0].points, strict=True):
        dst.co = src.co
    with pytest.raises(RuntimeError):
        bpy.ops.object.tessera_update_from_curves()
    assert "'Site0'" in root.tessera.error and "'Site1'" in root.tessera.error
    assert root.tessera.sites_json == old_sites
    assert geometry(root) == old
    assert snapshot() == before
