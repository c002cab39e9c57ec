"""Shells in Blender: the Shell setting of an assembly maps its tiles onto a curved shell in
the real host; the tile objects are the kernel's mapped tiles (compared vertex by vertex
with `tessera.Shell`), rows the shell repeats share one mesh, the interlocking analysis runs
on the mapped tiles with the rim held, a setting that cannot be built leaves the scene as
it was with the kernel's message, and Flat brings the flat tiles back."""

from __future__ import annotations

import math

import bpy
import numpy as np
from scene_checks import add_preset, tiles, world_vertices

import tessera


def dome(root: bpy.types.Object) -> None:
    props = root.tessera
    props.grid = (9, 2)
    props.shell_tolerance = 0.02
    props.shell_radius = 3.8
    props.shell_rim = math.radians(80)
    props.shell_kind = "SPHERE"


def test_a_dome_shows_the_kernels_mapped_tiles_and_interlocks_at_its_rim(scene) -> None:
    root = add_preset("pa2d")
    dome(root)
    assert not root.tessera.error, root.tessera.error
    shell = tessera.generate("pa2d", (9, 2)).shell("sphere:radius=3.8,angle=80,tolerance=0.02")
    objects = tiles(root)
    assert len(objects) == len(shell) == 72
    prefix = root.name + "."
    by_name = {ob.name[len(prefix) :]: ob for ob in objects}
    assert set(by_name) == set(shell.names)
    # Each tile object's world vertices are the kernel's mapped vertices (nearest match).
    for name in (shell.names[0], shell.names[40], shell.names[-1]):
        v, _ = shell.mesh(name)
        w = world_vertices(by_name[name])
        assert w.shape == v.shape, name
        d = np.linalg.norm(w[:, None, :] - v[None, :, :], axis=2).min(axis=1)
        # Blender stores float32 coordinates.
        assert d.max() < 1e-5, (name, d.max())
    # Rows the dome repeats share one mesh datablock: no more meshes than unique shapes x 2.
    meshes = {ob.data.name for ob in objects}
    assert len(meshes) <= 2 * shell.report()["unique_shapes"]

    root.tessera.interlock.fixed = "RIM"
    assert bpy.ops.object.tessera_interlock() == {"FINISHED"}
    state = root.tessera.interlock
    expected = shell.interlock(single=True)
    assert state.analysed and state.interlocked == expected.interlocked is True
    assert state.fixed_tiles == len(expected.fixed) == 9


def test_a_shell_that_cannot_be_built_keeps_the_scene_and_flat_restores_the_tiles(scene) -> None:
    root = add_preset("pa2d")
    root.tessera.grid = (4, 2)
    flat = {ob.name: world_vertices(ob).copy() for ob in tiles(root)}
    before = {ob.name: tuple(tuple(r) for r in ob.matrix_world) for ob in tiles(root)}
    # A full turn of radius 3 needs 9 or 10 domains of width 2, not 4.
    root.tessera.shell_radius = 3.0
    root.tessera.shell_full = True
    root.tessera.shell_kind = "CYLINDER"
    assert "nx = 9..10 fit" in root.tessera.error, root.tessera.error
    assert {ob.name: tuple(tuple(r) for r in ob.matrix_world) for ob in tiles(root)} == before
    # A radius that fits: the tiles wrap around the axis (all at distance ~3 from it).
    root.tessera.shell_radius = 8 / (2 * math.pi)
    assert not root.tessera.error, root.tessera.error
    for ob in tiles(root):
        w = world_vertices(ob)
        rho = np.hypot(w[:, 0], w[:, 2])
        assert rho.min() > 8 / (2 * math.pi) - 0.5 - 1e-4 and rho.max() < 8 / (2 * math.pi) + 0.5 + 1e-4
    # Clearance is refused on a shell (shrinking curved tiles does not work yet).
    root.tessera.clearance = 0.01
    assert "clearance" in root.tessera.error.lower(), root.tessera.error
    root.tessera.clearance = 0.0
    root.tessera.shell_kind = "NONE"
    assert not root.tessera.error
    for ob in tiles(root):
        assert np.allclose(world_vertices(ob), flat[ob.name], atol=1e-5), ob.name
