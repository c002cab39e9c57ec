"""World-space tiles of a USD stage, computed by Pixar's USD (pxr) the way any consumer sees
them: PointInstancers expanded by `ComputeInstanceTransformsAtTime`, instanceable prims
traversed through their instance proxies, every Mesh placed by its local-to-world transform."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pxr import Usd, UsdGeom


@dataclass
class WorldTile:
    """One tile as it ends up in the world."""

    name: str
    points: np.ndarray  # (n, 3) world-space points in model units
    triangles: np.ndarray  # (m, 3) vertex indices
    det: float  # determinant of the linear part of the tile's transform (-1: mirrored)

    @property
    def volume(self) -> float:
        """Enclosed volume; a mirroring transform reverses the winding, so it is undone."""
        return signed_volume(self.points, self.triangles) * np.sign(self.det)


def signed_volume(points: np.ndarray, triangles: np.ndarray) -> float:
    p = points - points[0]
    a, b, c = p[triangles[:, 0]], p[triangles[:, 1]], p[triangles[:, 2]]
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def mesh_arrays(mesh: UsdGeom.Mesh) -> tuple[np.ndarray, np.ndarray]:
    time = Usd.TimeCode.Default()
    points = np.array(mesh.GetPointsAttr().Get(time), dtype=np.float64)
    counts = np.array(mesh.GetFaceVertexCountsAttr().Get(time))
    indices = np.array(mesh.GetFaceVertexIndicesAttr().Get(time))
    assert (counts == 3).all(), f"{mesh.GetPath()}: faces that are not triangles"
    return points, indices.reshape(-1, 3)


def transform(points: np.ndarray, matrix) -> np.ndarray:
    """Apply a Gf.Matrix4d (row-vector convention) to (n, 3) points."""
    m = np.array(matrix, dtype=np.float64).reshape(4, 4)
    return points @ m[:3, :3] + m[3, :3]


def linear_det(matrix) -> float:
    return float(np.linalg.det(np.array(matrix, dtype=np.float64).reshape(4, 4)[:3, :3]))


def world_tiles(stage: Usd.Stage) -> list[WorldTile]:
    time = Usd.TimeCode.Default()
    cache = UsdGeom.XformCache(time)
    tiles: list[WorldTile] = []
    it = iter(Usd.PrimRange(stage.GetPseudoRoot(), Usd.TraverseInstanceProxies()))
    for prim in it:
        if prim.IsA(UsdGeom.PointInstancer):
            it.PruneChildren()  # prototypes are drawn only through the instancer
            tiles.extend(instancer_tiles(UsdGeom.PointInstancer(prim), cache))
        elif prim.IsA(UsdGeom.Mesh):
            points, triangles = mesh_arrays(UsdGeom.Mesh(prim))
            world = cache.GetLocalToWorldTransform(prim)
            name = prim.GetName()
            if prim.IsInstanceProxy():
                # The instance is the nearest instanceable ancestor; it names the tile.
                ancestor = prim
                while not ancestor.IsInstance():
                    ancestor = ancestor.GetParent()
                name = ancestor.GetName()
            tiles.append(WorldTile(name, transform(points, world), triangles, linear_det(world)))
    return tiles


def instancer_tiles(instancer: UsdGeom.PointInstancer, cache: UsdGeom.XformCache) -> list[WorldTile]:
    time = Usd.TimeCode.Default()
    stage = instancer.GetPrim().GetStage()
    targets = instancer.GetPrototypesRel().GetTargets()
    protos = [mesh_arrays(UsdGeom.Mesh(stage.GetPrimAtPath(t))) for t in targets]
    # Per the schema, an instance places the prototype root with the root's own local
    # transform, then the instance transform, then the instancer's local-to-world.
    xforms = instancer.ComputeInstanceTransformsAtTime(time, time)
    parent = cache.GetLocalToWorldTransform(instancer.GetPrim())
    local = [UsdGeom.Xformable(stage.GetPrimAtPath(t)).GetLocalTransformation(time) for t in targets]
    indices = instancer.GetProtoIndicesAttr().Get(time)
    names_attr = instancer.GetPrim().GetAttribute("tessera:instanceNames")
    names = list(names_attr.Get(time)) if names_attr else [f"instance_{i}" for i in range(len(indices))]
    tiles = []
    for name, k, xform in zip(names, indices, xforms):
        world = local[k] * xform * parent
        points, triangles = protos[k]
        tiles.append(WorldTile(name, transform(points, world), triangles, linear_det(world)))
    return tiles
