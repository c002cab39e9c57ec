"""One placement convention in every host: a mirrored tile of the scutoid lands where the
kernel puts it (world-space vertices of the object against `Assembly.placed_tiles()`), with
the kernel's colour of its unique shape (`tessera.palette`, USD's displayColor too), placed
by a proper rotation (no negative scale)."""

from __future__ import annotations

import bpy
import numpy as np
import pytest
import tessera
from scene_checks import add_preset, tiles, world_vertices


@pytest.mark.parametrize("placement", ["DUPLICATES", "INSTANCES"])
def test_a_mirrored_tile_lands_on_the_kernel_tile_with_its_colour(scene, placement) -> None:
    root = add_preset("scutoid")
    root.tessera.placement = placement
    root.tessera.colour_by = "SHAPE"
    root.tessera.grid = (2, 1)
    kernel = tessera.generate("scutoid", (2, 1))
    plan = kernel.scene()
    placed = dict(kernel.placed_tiles())
    by_name = {ob.name.split(".", 1)[1]: ob for ob in tiles(root)}
    assert sorted(by_name) == sorted(placed)
    mirrored = [p for p in plan.placements if p.mirror]
    assert mirrored, "the scutoid has mirror images"
    for p in plan.placements:
        ob = by_name[p.name]
        world = world_vertices(ob)
        kernel_vertices = placed[p.name].vertices
        # Same vertex sets, to the float32 precision of Blender's meshes.
        d = np.linalg.norm(world[:, None, :] - kernel_vertices[None, :, :], axis=2)
        assert d.min(axis=1).max() < 1e-5 and d.min(axis=0).max() < 1e-5, p.name
        m = np.array(ob.matrix_basis)[:3, :3]
        assert np.linalg.det(m) == pytest.approx(1.0, abs=1e-6), p.name
        assert ob.tessera.mirrored == p.mirror, p.name
        colour = tuple(float(np.float32(c)) for c in tessera.palette(p.shape))
        assert tuple(ob.color)[:3] == colour, p.name
        assert plan.prototypes[p.shape].color == tessera.palette(p.shape)
