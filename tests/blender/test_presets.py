"""Add > Mesh > Tessera > <preset>: one tile object per tile, closed manifold meshes (by
Blender's bmesh), volumes adding up to the domain, linked duplicates placed exactly."""

from __future__ import annotations

import bpy
import numpy as np
import pytest
import tessera
from scene_checks import (
    add_preset,
    check_closed_manifold,
    domain_tiles,
    shown_mesh,
    snapshot,
    tiles,
    world_vertices,
)

# The volume sum of a domain's tiles against W * H * T (Blender stores float32 vertices).
VOLUME_RTOL = 1e-6


def test_every_preset_has_its_parameters_on_the_object(scene) -> None:
    assert bpy.types.VIEW3D_MT_mesh_add.is_extended()
    assert bpy.types.TESSERA_MT_add.bl_label == "Tessera"
    root = add_preset("hex-quad-hex")
    for spec in tessera.presets():
        group = getattr(root.tessera.params, spec.name.replace("-", "_"))
        for param in spec.params:
            prop = group.bl_rna.properties[param.key]
            assert prop.type == ("INT" if param.integer else "FLOAT"), (spec.name, param.key)
            assert getattr(group, param.key) == pytest.approx(param.default, rel=1e-6)
            assert prop.hard_min <= param.default <= prop.hard_max
            if param.min > -1e30:
                assert prop.hard_min == pytest.approx(param.min, rel=1e-6)
        root.tessera.preset_enum = spec.name
        assert root.tessera.preset == spec.name


def test_preset_tiles_closed_manifold(scene, preset: str) -> None:
    root = add_preset(preset)
    expected = len(tessera.generate(preset))
    objects = tiles(root)
    assert len(objects) == expected
    assert root.tessera.report.tile_count == expected
    assert root.tessera.error == ""
    for ob in objects:
        assert ob.type == "MESH" and ob.parent == root
        assert check_closed_manifold(ob.data) > 0.0, f"{ob.name} is not outward"


def test_instances_volume_and_switching_back(scene) -> None:
    root = add_preset("pent-quad-pent")
    root.tessera.grid = (2, 2)
    duplicates = snapshot()
    root.tessera.placement = "INSTANCES"
    assert root.tessera.error == ""
    w, h, t = root.tessera.report.domain
    total = sum(check_closed_manifold(shown_mesh(ob)) for ob in domain_tiles(root))
    assert total == pytest.approx(w * h * t, rel=VOLUME_RTOL)
    assert len(tiles(root)) == 16
    root.tessera.placement = "DUPLICATES"
    assert {ob.type for ob in tiles(root)} == {"MESH"}
    assert snapshot() == duplicates  # no prototype collection, object or mesh left behind


def test_preset_volume_fills_domain(scene, preset: str) -> None:
    root = add_preset(preset)
    w, h, t = root.tessera.report.domain
    total = sum(check_closed_manifold(ob.data) for ob in domain_tiles(root))
    if tessera.preset(preset).tiling:
        assert total == pytest.approx(w * h * t, rel=VOLUME_RTOL)
    else:  # a lattice (walls around holes): closed, inside the domain's volume
        assert 0.0 < total < w * h * t


@pytest.mark.parametrize("placement", ["DUPLICATES", "INSTANCES"])
@pytest.mark.parametrize("name", ["hex-quad-hex", "pent-quad-pent", "scutoid"])
def test_grid_shares_one_mesh_per_shape_placed_like_the_kernel(scene, name: str, placement: str) -> None:
    root = add_preset(name)
    root.tessera.placement = placement
    root.tessera.grid = (2, 3)
    assert root.tessera.error == ""
    kernel = tessera.generate(name, (2, 3))
    placed = dict(kernel.placed_tiles())
    objects = tiles(root)
    assert len(objects) == len(placed)
    # One mesh per unique shape (and its mirror image), shared by its members.
    classes = kernel.shape_classes()
    assert {ob.type for ob in objects} == {"MESH" if placement == "DUPLICATES" else "EMPTY"}
    meshes = {shown_mesh(ob).name for ob in objects}
    kinds = {(c.prototype, m.mirror) for c in classes for m in c.members}
    assert len(meshes) == len(kinds)
    assert root.tessera.report.unique_shapes == len(classes)
    for ob in objects:
        m = np.array(ob.matrix_basis)[:3, :3]
        assert np.allclose(m @ m.T, np.eye(3), atol=1e-6), f"{ob.name}: not a rigid motion"
        assert np.linalg.det(m) == pytest.approx(1.0, abs=1e-6)
        tp = ob.tessera
        want = placed[f"tile_{tp.tile}_{tp.cell[0]}_{tp.cell[1]}"]
        got = world_vertices(ob)
        assert got.shape == want.vertices.shape
        # The same points (float32 in Blender), in whatever order the prototype has them.
        d = np.linalg.norm(got[:, None, :] - want.vertices[None, :, :], axis=2)
        assert d.min(axis=1).max() < 1e-5, f"{ob.name} is not where the kernel puts it"
        assert d.min(axis=0).max() < 1e-5, f"{ob.name} misses vertices of the kernel's tile"


def test_clearance_shrinks_tiles_in_place(scene) -> None:
    root = add_preset("hex-quad-hex")
    before = {ob.name: check_closed_manifold(ob.data) for ob in domain_tiles(root)}
    root.tessera.clearance = 0.01
    assert root.tessera.error == ""
    after = {ob.name: check_closed_manifold(ob.data) for ob in domain_tiles(root)}
    assert after.keys() == before.keys()
    for name, volume in after.items():
        assert 0.0 < volume < before[name]


def _edge_dihedrals(mesh) -> tuple[np.ndarray, np.ndarray]:
    """Per edge of `mesh`: its two sorted vertex indices, and the cosine between the normals
    of its two faces (Blender's own polygon normals and loop-edge topology; 1 for an edge
    without two faces)."""
    ends = np.empty(2 * len(mesh.edges), dtype=np.int64)
    mesh.edges.foreach_get("vertices", ends)
    normals = np.empty(3 * len(mesh.polygons), dtype=np.float64)
    mesh.polygons.foreach_get("normal", normals)
    normals = normals.reshape(-1, 3)
    loop_edge = np.empty(len(mesh.loops), dtype=np.int64)
    mesh.loops.foreach_get("edge_index", loop_edge)
    faces = [[] for _ in mesh.edges]
    for corner, edge in enumerate(loop_edge.tolist()):
        faces[edge].append(corner // 3)
    cos = np.array([normals[f[0]] @ normals[f[1]] if len(f) == 2 else 1.0 for f in faces])
    return np.sort(ends.reshape(-1, 2), axis=1), cos


def test_tiles_shade_smooth_with_the_kernels_feature_edges_sharp(scene) -> None:
    # Every tile mesh is smooth-shaded with exactly the kernel's feature edges sharp: a
    # polyhedral tile (pa2d) keeps every crease Blender itself measures beyond the angle, and
    # a loft with curved faces (hermite) is not cut into facets along its triangles, as
    # Blender's sharp-by-angle rule would do.
    cos = np.cos(np.radians(tessera.CREASE_DEGREES))
    by_angle = {}
    for preset in ("pa2d", "hermite"):
        root = add_preset(preset)
        assert root.tessera.error == ""
        scene_plan = tessera.generate(preset).scene()
        counts = []
        for ob in tiles(root):
            mesh = ob.data
            smooth = np.empty(len(mesh.polygons), dtype=bool)
            mesh.polygons.foreach_get("use_smooth", smooth)
            assert smooth.all(), ob.name
            sharp = np.empty(len(mesh.edges), dtype=bool)
            mesh.edges.foreach_get("use_edge_sharp", sharp)
            ends, edge_cos = _edge_dihedrals(mesh)
            drawn = {tuple(e) for e in ends[sharp].tolist()}
            shape = ob.tessera.shape
            proto = scene_plan.prototypes[shape]
            assert drawn == {tuple(e) for e in proto.edges.tolist()}, (ob.name, len(drawn), len(proto.edges))
            creased = {tuple(e) for e in ends[edge_cos < cos].tolist()}
            if preset == "pa2d":
                assert creased <= drawn, (ob.name, len(creased - drawn))
            counts.append((len(drawn), len(creased | drawn)))
        by_angle[preset] = np.sum(counts, axis=0)
        print(preset, "sharp edges (kernel, by angle):", by_angle[preset])
    # hermite: 12 480 sharp edges, and sharp-by-angle would cut 12 032 more through its faces.
    kernel, angle = by_angle["hermite"]
    assert angle - kernel > kernel / 2, by_angle
