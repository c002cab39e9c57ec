"""Tile meshes of the kernel as Part solids: coplanar adjacent triangles merged into planar
polygon faces that share their edges, sewn into one closed, valid `Part.Solid` per tile.

A face of the solid is a maximal set of edge-connected triangles with one neighbour tag
(the tile behind it, or a cap) lying in one plane; its boundary loops become the outer and
inner wires. Every mesh vertex and mesh edge is built once, so neighbouring faces share
their `TopoDS_Edge`s and the shell is closed by construction (no sewing, no
`removeSplitter`). Curved interfaces of lofts are triangulated, so they stay triangles.
"""

from __future__ import annotations

import numpy as np
import Part

#: Two triangles are coplanar when their unit normals differ by less than this in every
#: component (about an angle in radians; the kernel's planar interfaces agree to ~1e-14)...
ANGLE_TOLERANCE = 1e-8
#: ... and their plane offsets by less than this fraction of the tile's bounding diagonal.
OFFSET_TOLERANCE = 1e-9


class SolidError(RuntimeError):
    """A tile mesh could not be turned into a valid Part solid."""


def tile_solid(vertices: np.ndarray, triangles: np.ndarray, tags: np.ndarray | None, index: int):
    """The closed `Part.Solid` of one tile mesh.

    `vertices` (n, 3) float, `triangles` (m, 3) uint (counter-clockwise from outside),
    `tags` (m, k) per-triangle neighbour tags (or None): triangles merge only with equal
    tags. Raises `SolidError` naming tile `index` if OCC does not accept the result.
    """
    vertices = np.asarray(vertices, dtype=float)
    triangles = np.asarray(triangles, dtype=np.int64)
    normals = _normals(vertices, triangles)
    solid = _build(vertices, triangles, normals, _regions(vertices, triangles, normals, tags))
    if solid is None:
        # A merged polygon OCC rejected: fall back to one face per triangle.
        solid = _build(vertices, triangles, normals, [[t] for t in range(len(triangles))])
    if solid is None:
        raise SolidError(f"tile {index}: the triangle mesh does not make a valid Part solid")
    if solid.Volume < 0:
        solid.reverse()
    return solid


def _normals(vertices: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """(m, 3) unit normals of the triangles (zero for degenerate ones)."""
    p = vertices[triangles]  # (m, 3, 3)
    normal = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    length = np.linalg.norm(normal, axis=1)
    length[length == 0] = 1.0
    return normal / length[:, None]


def _regions(vertices: np.ndarray, triangles: np.ndarray, normal: np.ndarray, tags) -> list[list[int]]:
    """Triangles grouped into planar regions: connected through shared edges, equal tags,
    one plane."""
    m = len(triangles)
    p = vertices[triangles]
    offset = np.einsum("ij,ij->i", normal, p[:, 0])
    diagonal = float(np.linalg.norm(vertices.max(axis=0) - vertices.min(axis=0))) or 1.0
    offset_limit = OFFSET_TOLERANCE * diagonal
    tag_rows = [tuple(row) for row in np.asarray(tags).tolist()] if tags is not None else [()] * m

    parent = list(range(m))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    first: dict[tuple[int, int], int] = {}
    for t, (a, b, c) in enumerate(triangles.tolist()):
        for u, v in ((a, b), (b, c), (c, a)):
            key = (u, v) if u < v else (v, u)
            other = first.pop(key, None)
            if other is None:
                first[key] = t
                continue
            if (
                tag_rows[t] == tag_rows[other]
                and float(np.abs(normal[t] - normal[other]).max()) <= ANGLE_TOLERANCE
                and abs(offset[t] - offset[other]) <= offset_limit
            ):
                rt, ro = find(t), find(other)
                if rt != ro:
                    parent[rt] = ro
    groups: dict[int, list[int]] = {}
    for t in range(m):
        groups.setdefault(find(t), []).append(t)
    regions = []
    for group in groups.values():
        # Small normal differences could chain along a gently curved surface: a region is
        # kept only if all its vertices lie on the plane of its first triangle.
        seed = group[0]
        corners = vertices[triangles[group].ravel()]
        if len(group) == 1 or np.abs(corners @ normal[seed] - offset[seed]).max() <= offset_limit:
            regions.append(group)
        else:
            regions.extend([t] for t in group)
    return regions


def _loops(triangles: np.ndarray, region: list[int]) -> list[list[int]] | None:
    """Boundary loops of a region (vertex indices, in the triangles' orientation), or None
    if the region touches itself at a vertex (then its triangles stay separate)."""
    directed = set()
    for t in region:
        a, b, c = triangles[t].tolist()
        directed.update(((a, b), (b, c), (c, a)))
    following: dict[int, int] = {}
    for u, v in directed:
        if (v, u) in directed:
            continue
        if u in following:
            return None
        following[u] = v
    loops = []
    while following:
        start, nxt = following.popitem()
        loop = [start]
        while nxt != start:
            loop.append(nxt)
            nxt = following.pop(nxt, None)
            if nxt is None:
                return None
        loops.append(loop)
    return loops


def _build(vertices: np.ndarray, triangles: np.ndarray, normals: np.ndarray, regions: list[list[int]]):
    """A valid solid from regions (lists of triangle indices), or None."""
    points = [Part.Vertex(*map(float, v)) for v in vertices]
    edges: dict[tuple[int, int], object] = {}

    def edge(u: int, v: int):
        key = (u, v) if u < v else (v, u)
        e = edges.get(key)
        if e is None:
            e = edges[key] = Part.Edge(points[key[0]], points[key[1]])
        return e

    def wire(loop: list[int]):
        return Part.Wire([edge(loop[i], loop[(i + 1) % len(loop)]) for i in range(len(loop))])

    faces = []
    for region in regions:
        loops = _loops(triangles, region) if len(region) > 1 else [triangles[region[0]].tolist()]
        if loops is None:
            loops_each = [[triangles[t].tolist()] for t in region]
        else:
            loops_each = [loops]
        for loops in loops_each:
            face = _face(normals[region[0]].tolist(), [wire(loop) for loop in loops])
            if face is None:
                return None
            faces.append(face)
    try:
        shell = Part.Shell(faces)
        if not shell.isClosed():
            return None
        solid = Part.Solid(shell)
    except Part.OCCError:
        return None
    # Part.Shell runs OCC's checker on the shell and sews it when that fails; if it kept our
    # faces, the shell (faces, edges, orientation) passed, and the solid needs no second check.
    kept = len(shell.Faces) == len(faces) and all(a.isSame(b) for a, b in zip(shell.Faces, faces))
    if not kept and not solid.isValid():
        return None
    return solid


def _face(normal: list[float], wires: list):
    """A planar face bounded by `wires` (outer boundary and holes), oriented along
    `normal`."""
    try:
        if len(wires) == 1:
            face = Part.Face(wires[0])
        else:
            # Outer boundary and holes: the bullseye face maker orients the inner wires.
            face = Part.makeFace(wires, "Part::FaceMakerBullseye")
            if len(face.Faces) != 1 or not face.isValid():
                return None
            face = face.Faces[0]
        u0, u1, v0, v1 = face.ParameterRange
        n = face.normalAt(0.5 * (u0 + u1), 0.5 * (v0 + v1))
        if n.x * normal[0] + n.y * normal[1] + n.z * normal[2] < 0:
            face.reverse()
        return face
    except Part.OCCError:
        return None
