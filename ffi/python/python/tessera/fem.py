"""Elastic analysis of block assemblies with contact: gmsh meshes every block, CalculiX
solves, the results come back per tile (docs/fem.md).

The kernel says what touches what: `Assembly.surfaces()` / `Blocks.surfaces()` split every
block's surface into patches, each patch knowing the blocks it touches and whether it is the
block's top face. Each patch is remeshed on its own (gmsh, second-order tetrahedra), so every
element face of the new mesh belongs to one patch, and the contact pairs of CalculiX
(surface to surface, penalty, Coulomb friction or tied) are those patches, with no search.

Units are the user's, consistent: with the presets' millimetres, the material presets are in
N, mm, MPa and t/mm^3 (gravity 9810 mm/s^2).

    python -m tessera.fem hex-quad-hex --grid 3x3 --displace centre:0,0,-0.01 --report r.json
"""

from __future__ import annotations

import json
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

import tessera

__all__ = [
    "MATERIALS",
    "Material",
    "Load",
    "FemError",
    "SolverMissingError",
    "MeshingError",
    "SolverError",
    "Result",
    "analyse",
    "select",
    "default_size",
    "PENALTY",
    "ccx_version",
]


class FemError(tessera.TesseraError):
    """A finite element analysis could not be done (the subclass says which step)."""


class SolverMissingError(FemError):
    """CalculiX (`ccx`) or gmsh is not installed."""


class MeshingError(FemError):
    """gmsh could not mesh a block (the message names it and quotes gmsh)."""


class SolverError(FemError):
    """CalculiX stopped without a solution (the message quotes its own error lines)."""


@dataclass(frozen=True)
class Material:
    """A linear elastic, isotropic material: Young's modulus `E`, Poisson's ratio `nu`,
    density `rho` (for self-weight), in consistent units."""

    name: str
    E: float
    nu: float
    rho: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.E) and self.E > 0):
            raise tessera.InputError(f"material {self.name}: Young's modulus {self.E} must be above 0")
        if not (math.isfinite(self.nu) and -1.0 < self.nu < 0.5):
            raise tessera.InputError(f"material {self.name}: Poisson's ratio {self.nu} must be in (-1, 0.5)")
        if not (math.isfinite(self.rho) and self.rho >= 0):
            raise tessera.InputError(f"material {self.name}: density {self.rho} must be 0 or above")


#: Material presets in N, mm, MPa, t/mm^3 (typical values: printed PLA, normal-strength
#: concrete, 96 % alumina ceramic).
MATERIALS: dict[str, Material] = {
    "pla": Material("pla", 3500.0, 0.36, 1.24e-9),
    "concrete": Material("concrete", 30000.0, 0.2, 2.4e-9),
    "alumina": Material("alumina", 370000.0, 0.22, 3.95e-9),
}


#: The contact penalty, in units of E / L (L: the median block diagonal).
PENALTY = 1000.0


@dataclass(frozen=True)
class Load:
    """What acts on one tile's top face: a prescribed `displacement` (every node of the
    face moves by it) or a total `force` spread uniformly over the face."""

    tile: str
    displacement: tuple[float, float, float] | None = None
    force: tuple[float, float, float] | None = None

    def __post_init__(self) -> None:
        if (self.displacement is None) == (self.force is None):
            raise tessera.LoadError(f"load on {self.tile}: give a displacement or a force, not both or neither")
        v = self.displacement if self.displacement is not None else self.force
        if len(v) != 3 or not all(math.isfinite(float(c)) for c in v):
            raise tessera.LoadError(f"load on {self.tile}: {v} is not three finite numbers")


@dataclass
class TileResult:
    """The figures of one free tile (stresses over its nodes; the mean weighted by volume)."""

    name: str
    max_von_mises: float
    mean_von_mises: float
    max_displacement: float
    #: Over the tile's slave contact nodes: `slave_nodes`, `closed` (pressure > 0), `sliding`
    #: (shear at the friction limit), `max_pressure`.
    contact: dict[str, Any] = field(default_factory=dict)
    #: Per neighbour in contact: `with` (its name) and `force` (the contact's resultant on
    #: this tile, CalculiX's CF; None where CalculiX printed none).
    contacts: list[dict[str, Any]] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "max_von_mises": self.max_von_mises,
            "mean_von_mises": self.mean_von_mises,
            "max_displacement": self.max_displacement,
            "contact": self.contact,
            "contacts": self.contacts,
        }


@dataclass
class Result:
    """The solution: per-tile figures (free tiles; fixed tiles are rigid), the reaction on
    the loaded tile's top face (the force the load exerts on it), and the mesh with its
    nodal fields for `write_vtu`."""

    converged: bool
    #: The loaded tile's name.
    loaded: str
    reaction: tuple[float, float, float]
    max_von_mises: float
    tiles: list[TileResult]
    nodes: int
    elements: int
    solver: dict[str, Any]
    #: What was not modelled as asked, and CalculiX's warnings (counted, the first quoted).
    warnings: list[str]
    mesh_seconds: float
    size: float
    points: np.ndarray
    cells: np.ndarray
    cell_block: np.ndarray
    block_names: list[str]
    block_ids: list[int]
    displacement: np.ndarray
    stress: np.ndarray
    von_mises: np.ndarray

    def to_dict(self) -> dict[str, Any]:
        return {
            "converged": self.converged,
            "loaded": self.loaded,
            "reaction": list(self.reaction),
            "max_von_mises": self.max_von_mises,
            "tiles": [t.to_dict() for t in self.tiles],
            "nodes": self.nodes,
            "elements": self.elements,
            "size": self.size,
            "mesh_seconds": self.mesh_seconds,
            "solver": self.solver,
            "warnings": self.warnings,
        }

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2)

    def block_field(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """The nodes of block `name` (positions, (n, 3)) and their von Mises stress."""
        if name not in self.block_names:
            raise tessera.UnknownTileError(f"block {name!r} was not meshed (meshed: {', '.join(self.block_names)})")
        block = self.block_ids[self.block_names.index(name)]
        nodes = np.unique(self.cells[self.cell_block == block])
        return self.points[nodes], self.von_mises[nodes]

    def write_vtu(self, path: str | os.PathLike[str]) -> None:
        """The mesh (quadratic tetrahedra) with `displacement`, `stress` (xx yy zz xy yz zx),
        `von_mises` per node and `block` per cell, written atomically (meshio)."""
        try:
            import meshio
        except ImportError as e:  # pragma: no cover - depends on the environment
            raise SolverMissingError("writing .vtu needs meshio: pip install meshio") from e
        mesh = meshio.Mesh(
            self.points,
            [("tetra10", self.cells)],
            point_data={"displacement": self.displacement, "stress": self.stress, "von_mises": self.von_mises},
            cell_data={"block": [self.cell_block.astype(np.int32)]},
        )
        _write_atomic(Path(path), lambda tmp: meshio.write(tmp, mesh, file_format="vtu"))


def _write_atomic(path: Path, write: Callable[[str], None]) -> None:
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix="." + path.name + ".", suffix=".part", dir=path.parent or ".")
    os.close(fd)
    try:
        write(tmp)
        with open(tmp, "rb+") as f:
            os.fsync(f.fileno())
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp's 0600 is not what a plain write gives
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


# ------------------------------------------------------------------------------------ solver


def ccx_path() -> str:
    """The CalculiX executable: `$TESSERA_CCX`, else `ccx` on the PATH."""
    given = os.environ.get("TESSERA_CCX")
    if given:
        if not (os.path.isfile(given) and os.access(given, os.X_OK)):
            raise SolverMissingError(f"TESSERA_CCX={given} is not an executable file (CalculiX's ccx)")
        return given
    exe = shutil.which("ccx")
    if not exe:
        raise SolverMissingError(
            "CalculiX is not installed: the `ccx` executable was not found on the PATH "
            "(Debian/Ubuntu: apt-get install calculix-ccx; or set TESSERA_CCX)"
        )
    return exe


def ccx_version() -> str:
    """CalculiX's version (`ccx -v`), e.g. "2.20"."""
    out = subprocess.run([ccx_path(), "-v"], capture_output=True, text=True, timeout=60).stdout
    m = re.search(r"Version\s+([0-9][0-9.]*)", out)
    return m.group(1) if m else out.strip()


def _gmsh():
    try:
        import gmsh
    except ImportError as e:
        raise SolverMissingError("meshing needs gmsh: pip install gmsh") from e
    return gmsh


# ----------------------------------------------------------------------------- the meshes

# Node order of a quadratic tetrahedron. gmsh: corners 0-3, then edges (0,1) (1,2) (2,0)
# (3,0) (3,2) (3,1); CalculiX C3D10 and VTK: (0,1) (1,2) (2,0) (0,3) (1,3) (2,3).
_GMSH_TO_CCX = np.array([0, 1, 2, 3, 4, 5, 6, 7, 9, 8])
_CCX_EDGES = [(0, 1), (1, 2), (2, 0), (0, 3), (1, 3), (2, 3)]
# C3D10 faces by their corners (CalculiX's S1..S4; matched by sorted corners, so their
# orientation does not matter).
_CCX_FACES = np.array([[0, 1, 2], [0, 3, 1], [1, 3, 2], [2, 3, 0]])


@dataclass
class _BlockMesh:
    name: str
    fixed: bool
    points: np.ndarray  # (n, 3)
    tets: np.ndarray  # (e, 10) local, CalculiX order
    faces: dict[int, np.ndarray]  # patch -> (f, 2) [local element, face 0..3]
    face_nodes: dict[int, np.ndarray]  # patch -> (f, 6) local nodes of the tri6 faces
    patches: list[dict[str, Any]]


def _weld(blocks: list[dict[str, Any]]) -> tuple[np.ndarray, list[np.ndarray]]:
    """One vertex list for all blocks: positions within 1e-9 of the largest block's
    diagonal are one vertex (a neighbour's copy of a shared corner differs in its last bits
    after placement). Returns the positions and, per block, its vertices' global ids."""
    diag = max(float(np.linalg.norm(np.ptp(np.asarray(b["vertices"]), axis=0))) for b in blocks)
    tol = 1e-9 * diag
    cells: dict[tuple[int, int, int], list[int]] = {}
    points: list[np.ndarray] = []
    ids: list[np.ndarray] = []
    near = [(dx, dy, dz) for dx in (-1, 0, 1) for dy in (-1, 0, 1) for dz in (-1, 0, 1)]
    for b in blocks:
        v = np.asarray(b["vertices"], dtype=np.float64)
        out = np.empty(len(v), dtype=np.int64)
        keys = np.floor(v / tol).astype(np.int64).tolist()
        for k, (p, (kx, ky, kz)) in enumerate(zip(v, keys)):
            found = -1
            for dx, dy, dz in near:
                for g in cells.get((kx + dx, ky + dy, kz + dz), ()):
                    if np.all(np.abs(points[g] - p) <= tol):
                        found = g
                        break
                if found >= 0:
                    break
            if found < 0:
                found = len(points)
                points.append(p)
                cells.setdefault((kx, ky, kz), []).append(found)
            out[k] = found
        ids.append(out)
    return np.array(points).reshape(-1, 3), ids


def _mesh_blocks(gmsh, blocks: list[dict[str, Any]], size: float) -> list[_BlockMesh]:
    """Mesh the blocks together, conforming: a patch of two blocks made of the same
    triangles (every interface of a generated assembly, a face two user blocks share whole)
    is one surface of the gmsh model, meshed once and bounding both volumes. Each block gets
    its own copy of the interface's nodes, so the two sides are separate bodies whose contact
    faces coincide node for node: no initial gap or overclosure, wherever the interface is
    curved. Patches touching only part of another block's face are meshed on their own."""
    points, ids = _weld(blocks)
    gmsh.clear()
    gmsh.model.add("tessera")
    # One discrete surface per distinct patch (its triangles, as sorted global triples).
    surface_of: dict[tuple, int] = {}
    patch_tags: list[list[int]] = []
    first = True
    for b, gid in zip(blocks, ids):
        tri = gid[np.asarray(b["triangles"], dtype=np.int64)]
        patch = np.asarray(b["patch"], dtype=np.int64)
        tags = []
        for k in range(len(b["patches"])):
            t = tri[patch == k]
            key = tuple(sorted(map(tuple, np.sort(t, axis=1).tolist())))
            tag = surface_of.get(key)
            if tag is None:
                tag = gmsh.model.addDiscreteEntity(2)
                surface_of[key] = tag
                if first:
                    gmsh.model.mesh.addNodes(2, tag, list(range(1, len(points) + 1)), points.ravel().tolist())
                    first = False
                gmsh.model.mesh.addElementsByType(tag, 2, [], (t + 1).ravel().tolist())
            tags.append(tag)
        patch_tags.append(tags)
    try:
        gmsh.model.mesh.createTopology()
        gmsh.model.mesh.createGeometry()
        known = set(surface_of.values())
        unknown = [t for _, t in gmsh.model.getEntities(2) if t not in known]
        if unknown:
            raise MeshingError(f"gmsh split a patch of the surfaces (new surfaces {unknown})")
        volumes = []
        for tags in patch_tags:
            loop = gmsh.model.geo.addSurfaceLoop(sorted(set(tags)))
            volumes.append(gmsh.model.geo.addVolume([loop]))
        gmsh.model.geo.synchronize()
        # The corners gmsh's topology made carry a size of their own: give them ours.
        gmsh.model.mesh.setSize(gmsh.model.getEntities(0), size)
        gmsh.option.setNumber("Mesh.MeshSizeMax", size)
        gmsh.option.setNumber("Mesh.MeshSizeMin", 0.0)
        gmsh.model.mesh.generate(3)
        # Mid-edge nodes at the edges' midpoints: the blocks' surfaces are the kernel's
        # triangles (flat pieces), so curving the edges onto them gains no accuracy and can
        # invert a thin element.
        gmsh.option.setNumber("Mesh.SecondOrderLinear", 1)
        gmsh.model.mesh.setOrder(2)
    except MeshingError:
        raise
    except Exception as e:  # gmsh raises plain Exception with its last error
        raise MeshingError(f"gmsh could not mesh the blocks: {e}") from e
    tags_, coords, _ = gmsh.model.mesh.getNodes()
    tags_ = tags_.astype(np.int64)
    where = np.full(int(tags_.max()) + 1, -1, dtype=np.int64)
    where[tags_] = np.arange(len(tags_))
    xyz = coords.reshape(-1, 3)
    tri6_of: dict[int, np.ndarray] = {}
    for tag in set(surface_of.values()):
        types, _, nodes = gmsh.model.mesh.getElements(2, tag)
        tri6 = [nodes[i] for i, t in enumerate(types) if t == 9]
        tri6_of[tag] = where[tri6[0].astype(np.int64).reshape(-1, 6)] if tri6 else np.zeros((0, 6), np.int64)
    out = []
    for b, vol, tags in zip(blocks, volumes, patch_tags):
        name = b["name"]
        types, _, nodes = gmsh.model.mesh.getElements(3, vol)
        tet = [nodes[i] for i, t in enumerate(types) if t == 11]
        if not tet or len(tet[0]) == 0:
            raise MeshingError(f"block {name}: gmsh made no tetrahedra (is it too thin for size {size:g}?)")
        g = where[tet[0].astype(np.int64).reshape(-1, 10)][:, _GMSH_TO_CCX]
        used, local = np.unique(g, return_inverse=True)
        tets = local.reshape(g.shape)
        pts = xyz[used]
        lookup = np.full(len(xyz), -1, dtype=np.int64)
        lookup[used] = np.arange(len(used))
        # Positive orientation: the fourth corner on the positive side of the first three.
        a, bb, c, d = (pts[tets[:, i]] for i in range(4))
        negative = np.einsum("ij,ij->i", bb - a, np.cross(c - a, d - a)) < 0
        if negative.any():  # swap corners 1 and 2 (and the edges that follow them)
            tets[negative] = tets[negative][:, [0, 2, 1, 3, 6, 5, 4, 7, 9, 8]]
        # The node order is checked, not assumed: every mid-edge node is its edge's midpoint.
        for m, (i, j) in enumerate(_CCX_EDGES):
            mid = pts[tets[:, 4 + m]]
            half = 0.5 * (pts[tets[:, i]] + pts[tets[:, j]])
            edge = np.linalg.norm(pts[tets[:, i]] - pts[tets[:, j]], axis=1)
            if np.any(np.linalg.norm(mid - half, axis=1) > 1e-9 * edge):
                raise FemError(f"block {name}: unexpected node order of gmsh's quadratic tetrahedra")
        n = len(pts)
        if n > 2_000_000:  # the face keys below are n^3 in an int64
            raise MeshingError(f"block {name}: {n} nodes, more than 2 000 000 per block: use a larger size")
        keys = np.sort(tets[:, _CCX_FACES], axis=2)
        keys = ((keys[:, :, 0] * n + keys[:, :, 1]) * n + keys[:, :, 2]).ravel()
        order = np.argsort(keys)
        sorted_keys = keys[order]
        faces: dict[int, np.ndarray] = {}
        face_nodes: dict[int, np.ndarray] = {}
        for k, tag in enumerate(tags):
            if len(tri6_of[tag]) == 0:
                continue
            tri6 = lookup[tri6_of[tag]]
            if np.any(tri6 < 0):
                raise MeshingError(f"block {name}: a face of its surface is not on its tetrahedra")
            sk = np.sort(tri6[:, :3], axis=1)
            want = (sk[:, 0] * n + sk[:, 1]) * n + sk[:, 2]
            pos = np.minimum(np.searchsorted(sorted_keys, want), len(sorted_keys) - 1)
            if np.any(sorted_keys[pos] != want):
                raise MeshingError(f"block {name}: a surface triangle of gmsh's mesh is no face of a tetrahedron")
            hit = order[pos]
            faces[k] = np.stack([hit // 4, hit % 4], axis=1)
            face_nodes[k] = tri6
        out.append(_BlockMesh(name, bool(b["fixed"]), pts, tets, faces, face_nodes, b["patches"]))
    return out


def _run(
    args: list[str],
    *,
    cwd: Path | None = None,
    env: dict[str, str] | None = None,
    timeout: float | None = None,
    cancel: Any = None,
    what: str = "",
) -> subprocess.CompletedProcess:
    """Run a process to its end, its output captured to files (no pipe to fill), polled
    every 50 ms: `cancel.cancelled` kills it (`tessera.CancelledError`), so does passing
    `timeout` seconds (`subprocess.TimeoutExpired`)."""
    with tempfile.TemporaryFile("w+") as out, tempfile.TemporaryFile("w+") as err:
        proc = subprocess.Popen(args, cwd=cwd, env=env, stdout=out, stderr=err, text=True)
        start = time.monotonic()
        try:
            while True:
                try:
                    proc.wait(timeout=0.05)
                    break
                except subprocess.TimeoutExpired:
                    pass
                if cancel is not None and cancel.cancelled:
                    raise tessera.CancelledError(f"cancelled while {what}")
                if timeout is not None and time.monotonic() - start > timeout:
                    raise subprocess.TimeoutExpired(args, timeout)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
        out.seek(0)
        err.seek(0)
        return subprocess.CompletedProcess(args, proc.returncode, out.read(), err.read())


def _mesh_in_subprocess(
    surfaces: list[dict[str, Any]], used: list[int], size: float, cancel: Any = None
) -> dict[int, _BlockMesh]:
    """Mesh the blocks `used` in a fresh Python process (`python -m tessera._mesher`).

    gmsh keeps state between sessions of one process (a second identical mesh can differ
    from the first), and a crash inside its C library would take the host (Blender) down:
    a process of its own gives the same mesh for the same input, every time, and an error
    instead of a crash."""
    _gmsh()  # a clear error when gmsh is missing, before starting anything
    with tempfile.TemporaryDirectory(prefix="tessera-mesh-") as tmp:
        src, dst = Path(tmp) / "surfaces.npz", Path(tmp) / "meshes.npz"
        arrays: dict[str, np.ndarray] = {"size": np.array(size), "blocks": np.array(used)}
        meta = []
        for i in used:
            s = surfaces[i]
            arrays[f"v{i}"] = np.asarray(s["vertices"], dtype=np.float64)
            arrays[f"t{i}"] = np.asarray(s["triangles"], dtype=np.int64)
            arrays[f"p{i}"] = np.asarray(s["patch"], dtype=np.int64)
            meta.append({"name": s["name"], "fixed": bool(s["fixed"]), "patches": s["patches"]})
        arrays["meta"] = np.array(json.dumps(meta))
        np.savez(src, **arrays)
        python = os.environ.get("TESSERA_PYTHON") or sys.executable
        # The child imports what this process imports (the same tessera, the same gmsh),
        # wherever a host put them.
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join(p for p in sys.path if p)
        run = _run(
            [python, "-m", "tessera._mesher", str(src), str(dst)], env=env, cancel=cancel, what="meshing"
        )
        if run.returncode != 0 or not dst.exists():
            lines = [ln for ln in run.stderr.strip().splitlines() if ln.strip()]
            last = lines[-1] if lines else f"exit status {run.returncode}"
            if last.startswith("MeshingError: "):
                raise MeshingError(last[len("MeshingError: ") :])
            if last.startswith("SolverMissingError: "):
                raise SolverMissingError(last[len("SolverMissingError: ") :])
            raise MeshingError(f"the meshing process failed: {last}")
        out: dict[int, _BlockMesh] = {}
        with np.load(dst) as data:
            for i, m in zip(used, meta):
                count = len(m["patches"])
                faces = {k: data[f"f{i}_{k}"] for k in range(count) if f"f{i}_{k}" in data}
                nodes = {k: data[f"n{i}_{k}"] for k in range(count) if f"n{i}_{k}" in data}
                out[i] = _BlockMesh(m["name"], m["fixed"], data[f"x{i}"], data[f"e{i}"], faces, nodes, m["patches"])
        return out


def _mesher_main(src: str, dst: str) -> None:
    """The meshing process: read the surfaces, mesh each block, write the meshes."""
    gmsh = _gmsh()
    with np.load(src) as data:
        size = float(data["size"])
        used = [int(i) for i in data["blocks"]]
        meta = json.loads(str(data["meta"]))
        surfaces = {
            i: {"name": m["name"], "fixed": m["fixed"], "patches": m["patches"], "vertices": data[f"v{i}"],
                "triangles": data[f"t{i}"], "patch": data[f"p{i}"]}
            for i, m in zip(used, meta)
        }
    arrays: dict[str, np.ndarray] = {}
    gmsh.initialize(interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.option.setNumber("General.NumThreads", 1)
        for i, m in zip(used, _mesh_blocks(gmsh, [surfaces[i] for i in used], size)):
            arrays[f"x{i}"] = m.points
            arrays[f"e{i}"] = m.tets
            for k, f in m.faces.items():
                arrays[f"f{i}_{k}"] = f
                arrays[f"n{i}_{k}"] = m.face_nodes[k]
    finally:
        gmsh.finalize()
    tmp = dst + ".part"
    with open(tmp, "wb") as f:
        np.savez(f, **arrays)
    os.replace(tmp, dst)


# ------------------------------------------------------------------------------- results


def _read_frd(path: Path, nodes: int) -> dict[str, np.ndarray]:
    """Nodal result blocks of a CalculiX .frd file (ASCII): the last DISP (3 columns),
    STRESS (6), CONTACT (6: COPEN, CSLIP1, CSLIP2, CPRESS, CSHEAR1, CSHEAR2) of the step, by node number (1-based rows)."""
    wanted = {"DISP": 3, "STRESS": 6, "CONTACT": 6}
    out: dict[str, np.ndarray] = {}
    current = None
    width = 12
    with open(path, encoding="ascii", errors="replace") as f:
        for line in f:
            if line.startswith(" -4"):
                name = line[3:].split()[0]
                current = name if name in wanted else None
                if current:
                    out[current] = np.zeros((nodes + 1, wanted[current]))
                continue
            if current is None:
                continue
            if line.startswith(" -1"):
                node = int(line[3:13])
                cols = wanted[current]
                vals = [float(line[13 + width * i : 13 + width * (i + 1)]) for i in range(cols)]
                if node <= nodes:
                    out[current][node] = vals
            elif line.startswith(" -3"):
                current = None
    return out


def _von_mises(s: np.ndarray) -> np.ndarray:
    xx, yy, zz, xy, yz, zx = (s[:, i] for i in range(6))
    return np.sqrt(0.5 * ((xx - yy) ** 2 + (yy - zz) ** 2 + (zz - xx) ** 2) + 3.0 * (xy**2 + yz**2 + zx**2))


def _read_totals(path: Path, nset: str) -> tuple[float, float, float] | None:
    """The last `total force` line of `*NODE PRINT, TOTALS=ONLY` for `nset` in a .dat file."""
    if not path.exists():
        return None
    lines = path.read_text(errors="replace").splitlines()
    last = None
    for i, line in enumerate(lines):
        if "total force" in line and f"SET {nset.upper()} " in line.upper():
            for nxt in lines[i + 1 : i + 4]:
                parts = nxt.split()
                if len(parts) >= 3:
                    try:
                        last = tuple(float(p) for p in parts[:3])
                        break
                    except ValueError:
                        continue
    return last


def _read_contact_forces(path: Path) -> dict[tuple[str, str], np.ndarray]:
    """Per (slave, master) surface pair, the last `total surface force` of `*CONTACT PRINT`
    CF in a .dat file: the force the master exerts on the slave."""
    out: dict[tuple[str, str], np.ndarray] = {}
    if not path.exists():
        return out
    lines = path.read_text(errors="replace").splitlines()
    pattern = re.compile(r"statistics for slave set (\S+), master set (\S+) and time")
    for i, line in enumerate(lines):
        m = pattern.search(line)
        if not m:
            continue
        for j in range(i + 1, min(i + 8, len(lines))):
            if "total surface force" in lines[j]:
                for nxt in lines[j + 1 : j + 4]:
                    parts = nxt.split()
                    if len(parts) >= 3:
                        out[(m.group(1).upper(), m.group(2).upper())] = np.array([float(v) for v in parts[:3]])
                        break
                break
    return out


# ------------------------------------------------------------------------------- analysis


def _resolve_material(material: Material | str | tuple[float, float] | None) -> Material:
    if material is None:
        return MATERIALS["pla"]
    if isinstance(material, Material):
        return material
    if isinstance(material, str):
        key = material.strip().lower()
        if key in MATERIALS:
            return MATERIALS[key]
        parts = key.split(",")
        if len(parts) in (2, 3):
            try:
                vals = [float(p) for p in parts]
            except ValueError:
                vals = None
            if vals:
                return Material("custom", *vals)
        raise tessera.InputError(
            f"unknown material {material!r}: one of {', '.join(MATERIALS)}, or E,nu[,rho] (e.g. 3500,0.36)"
        )
    vals = tuple(float(v) for v in material)
    return Material("custom", *vals)


def default_size(surfaces: list[dict[str, Any]]) -> float:
    """A third of the median over the free blocks of their bounding box's smallest side."""
    sides = []
    for s in surfaces:
        if s["fixed"]:
            continue
        v = np.asarray(s["vertices"])
        sides.append(float(np.min(v.max(axis=0) - v.min(axis=0))))
    if not sides:
        sides = [float(np.min(np.ptp(np.asarray(s["vertices"]), axis=0))) for s in surfaces]
    return float(np.median(sides)) / 3.0


def _pick_tile(name: str, surfaces: list[dict[str, Any]]) -> int:
    names = [s["name"] for s in surfaces]
    if name in ("centre", "center"):
        free = [i for i, s in enumerate(surfaces) if not s["fixed"]]
        if not free:
            raise tessera.NoFreeTileError("every block is fixed: nothing to load")
        allv = np.vstack([np.asarray(s["vertices"]) for s in surfaces])
        mid = 0.5 * (allv.min(axis=0) + allv.max(axis=0))

        def dist(i: int) -> float:
            v = np.asarray(surfaces[i]["vertices"])
            c = 0.5 * (v.min(axis=0) + v.max(axis=0))
            return float(np.hypot(c[0] - mid[0], c[1] - mid[1]))

        return min(free, key=lambda i: (dist(i), i))
    if name not in names:
        example = names[0] if names else ""
        raise tessera.UnknownTileError(f"no block named {name!r} (e.g. {example!r}, or 'centre'; {len(names)} blocks)")
    return names.index(name)


def select(
    source: tessera.Assembly | tessera.Blocks, tile: str, fixed: str | Sequence[str] = "ring"
) -> tuple[list[dict[str, Any]], int, list[int]]:
    """What an analysis of `source` with `tile` loaded and `fixed` held is made of: the
    blocks' surfaces (`Assembly.surfaces`, with `fixed` marked), the loaded block's index
    and the blocks that matter (the free ones and the fixed ones touching a free one), in
    increasing order. `fixed="others"` holds every block but the loaded one. Every front end
    (this module, FreeCAD's native analysis) decides through here.

    Errors: `LoadError` when the loaded tile is fixed, `UnknownTileError`, and the kernel's
    errors of the fixed choice."""
    if fixed == "others":
        surfaces = source.surfaces(fixed=[])
        target = _pick_tile(tile, surfaces)
        for i, s in enumerate(surfaces):
            s["fixed"] = i != target
    else:
        if isinstance(fixed, str):
            wanted = fixed if isinstance(source, tessera.Assembly) else [fixed]
            surfaces = source.surfaces(fixed=wanted)
        else:
            surfaces = source.surfaces(fixed=list(fixed))
        target = _pick_tile(tile, surfaces)
    if surfaces[target]["fixed"]:
        raise tessera.LoadError(f"the loaded tile {surfaces[target]['name']} is fixed: load a free tile")
    free = {i for i, s in enumerate(surfaces) if not s["fixed"]}
    touching: set[int] = set()
    for i in free:
        for p in surfaces[i]["patches"]:
            touching.update(p["partners"])
    return surfaces, target, sorted(free | touching)


def analyse(
    source: tessera.Assembly | tessera.Blocks,
    *,
    load: Load,
    fixed: str | Sequence[str] = "ring",
    friction: float = 0.6,
    tied: bool = False,
    material: Material | str | tuple[float, float] | None = None,
    size: float | None = None,
    self_weight: bool = False,
    gravity: tuple[float, float, float] = (0.0, 0.0, -9810.0),
    penalty: float = PENALTY,
    threads: int | None = None,
    workdir: str | os.PathLike[str] | None = None,
    progress: Callable[[str], None] | None = None,
    timeout: float | None = None,
    cancel: tessera.CancelToken | None = None,
) -> Result:
    """Mesh the blocks of `source` (an `Assembly` with its grid, or `Blocks`), hold the
    `fixed` ones rigid ("ring", "boundary", a list of names, or "others": every block but
    the loaded one), apply `load` to one tile's top face (`Load.tile` is an instance
    name or "centre": the free tile nearest the middle), optionally self-weight, and solve
    with CalculiX.

    Contacts are CalculiX surface-to-surface pairs on the kernel's interfaces: penalty
    stiffness `penalty * E / L` (L: the median block size), Coulomb friction `friction` (0:
    frictionless), or `tied` (bonded). `size`: element size (default a third of the median
    free block's smallest side). `workdir`: keep the CalculiX files there (default: a
    temporary folder, removed). `threads`: CalculiX's threads (default: all cores).
    `timeout`: seconds CalculiX may take (`SolverError` past them; default no limit).
    `cancel`: a `tessera.CancelToken`; cancelling it stops gmsh or CalculiX within 50 ms
    (`tessera.CancelledError`; nothing is left behind). `progress(message)` hears each stage.

    Errors: `SolverMissingError` (no ccx or gmsh), `MeshingError`, `SolverError` (with
    CalculiX's own message; its files are kept and named), and the kernel's `InputError`s
    for bad arguments (`LoadError`, `UnknownTileError`, `NoContactError`...)."""
    say = progress or (lambda _msg: None)
    mat = _resolve_material(material)
    if not (math.isfinite(friction) and friction >= 0):
        raise tessera.InputError(f"friction {friction} must be 0 or above")
    if not (math.isfinite(penalty) and penalty > 0):
        raise tessera.InputError(f"penalty {penalty} must be above 0")
    surfaces, target, used = select(source, load.tile, fixed)
    if size is None:
        size = default_size(surfaces)
    if not (math.isfinite(size) and size > 0):
        raise tessera.InputError(f"element size {size} must be above 0")
    exe = ccx_path()
    version = ccx_version()
    free = {i for i, s in enumerate(surfaces) if not s["fixed"]}
    say(f"meshing {len(used)} blocks (size {size:g})")
    t0 = time.perf_counter()
    meshes = _mesh_in_subprocess(surfaces, used, size, cancel)
    mesh_seconds = time.perf_counter() - t0

    # Global numbering.
    node_offset: dict[int, int] = {}
    elem_offset: dict[int, int] = {}
    n_nodes = n_elems = 0
    for i in used:
        node_offset[i] = n_nodes
        elem_offset[i] = n_elems
        n_nodes += len(meshes[i].points)
        n_elems += len(meshes[i].tets)
    points = np.vstack([meshes[i].points for i in used])
    cells = np.vstack([meshes[i].tets + node_offset[i] for i in used])
    cell_block = np.concatenate([np.full(len(meshes[i].tets), i) for i in used])

    lengths = [float(np.linalg.norm(np.ptp(np.asarray(surfaces[i]["vertices"]), axis=0))) for i in used]
    scale = float(np.median(lengths))
    stiffness = penalty * mat.E / scale

    # Numbers are written in at most 20 characters: CalculiX reads no more of a field.
    lines: list[str] = ["*HEADING", f"Tessera FEM: {len(used)} blocks, load on {surfaces[target]['name']}", "*NODE"]
    lines += [f"{k + 1},{p[0]:.14g},{p[1]:.14g},{p[2]:.14g}" for k, p in enumerate(points)]
    for i in used:
        lines.append(f"*ELEMENT, TYPE=C3D10, ELSET=B{i}")
        base = elem_offset[i] + 1
        tets = meshes[i].tets + node_offset[i] + 1
        lines += [f"{base + e}," + ",".join(map(str, row)) for e, row in enumerate(tets)]
    lines.append("*ELSET, ELSET=EALL")
    lines += [f"B{i}" for i in used]

    def nset(name: str, ids: np.ndarray) -> None:
        lines.append(f"*NSET, NSET={name}")
        ids = np.unique(ids) + 1
        for k in range(0, len(ids), 16):
            lines.append(",".join(map(str, ids[k : k + 16])))

    fixed_nodes = [np.arange(len(meshes[i].points)) + node_offset[i] for i in used if meshes[i].fixed]
    if fixed_nodes:
        nset("NFIX", np.concatenate(fixed_nodes))
    top = [k for k, p in enumerate(surfaces[target]["patches"]) if p["top"]]
    tm = meshes[target]
    top_nodes = np.concatenate([tm.face_nodes[k].ravel() for k in top if k in tm.face_nodes])
    if tied and load.displacement is not None:
        # CalculiX drops a tie on a node whose displacement is prescribed: the rim of the top
        # face, where it meets a bonded neighbour, stays with the tie (bonded, not pushed).
        bonded = [tm.face_nodes[k].ravel() for k, p in enumerate(tm.patches) if p["partners"] and k in tm.face_nodes]
        if bonded:
            top_nodes = np.setdiff1d(top_nodes, np.concatenate(bonded))
    nset("NLOAD", top_nodes + node_offset[target])

    # Contact surfaces: for each touching pair, the patches of each side facing the other.
    def surface(name: str, i: int, j: int) -> bool:
        rows = [
            meshes[i].faces[k] for k, p in enumerate(meshes[i].patches) if j in p["partners"] and k in meshes[i].faces
        ]
        if not rows:
            return False
        f = np.vstack(rows)
        lines.append(f"*SURFACE, NAME={name}, TYPE=ELEMENT")
        lines.extend(f"{elem_offset[i] + e + 1},S{s + 1}" for e, s in f)
        return True

    pairs = []
    for i in used:
        for p in surfaces[i]["patches"]:
            for j in p["partners"]:
                if j in meshes and i < j and (i in free or j in free):
                    pairs.append((i, j))
    pairs = sorted(set(pairs))
    contact_lines: list[str] = []
    slaves: list[tuple[int, int]] = []
    warnings: list[str] = []
    for i, j in pairs:
        # The slave side: a free block against a fixed one, else the lower index.
        slave, master = (i, j) if (i in free) else (j, i)
        sname, mname = f"S{slave}_{master}", f"M{master}_{slave}"
        n_lines = len(lines)
        if not (surface(sname, slave, master) and surface(mname, master, slave)):
            del lines[n_lines:]
            warnings.append(
                f"{surfaces[slave]['name']} / {surfaces[master]['name']}: the mesh has no faces on one side "
                "of their contact; not modelled"
            )
        else:
            slaves.append((slave, master))
            if tied:
                contact_lines += [f"*TIE, NAME=T{slave}_{master}, POSITION TOLERANCE={1e-3 * scale:.6g}", f"{sname},{mname}"]
            else:
                # No ADJUST: a shared interface starts closed node for node, and a gap between
                # a user's blocks is theirs to keep.
                contact_lines += [
                    "*CONTACT PAIR, INTERACTION=SI, TYPE=SURFACE TO SURFACE",
                    f"{sname},{mname}",
                ]
    if not slaves and len(used) > 1:
        raise tessera.NoContactError("no contact between the meshed blocks: nothing holds the loaded tile")

    lines += [f"*MATERIAL, NAME={mat.name.upper()}", "*ELASTIC", f"{mat.E:.14g},{mat.nu:.14g}"]
    if self_weight:
        if mat.rho <= 0:
            raise tessera.InputError(f"self-weight needs a density: material {mat.name} has none")
        lines += ["*DENSITY", f"{mat.rho:.14g}"]
    lines += [f"*SOLID SECTION, ELSET=EALL, MATERIAL={mat.name.upper()}"]
    if not tied:
        lines += [
            "*SURFACE INTERACTION, NAME=SI",
            "*SURFACE BEHAVIOR, PRESSURE-OVERCLOSURE=LINEAR",
            # sigma_inf (only node-to-surface contact uses it; CalculiX wants a value): 1e-7 E.
            f"{stiffness:.14g},{1e-7 * mat.E:.14g}",
        ]
        if friction > 0:
            # Stick slope: a tenth of the normal penalty (as FreeCAD's writer takes it).
            lines += ["*FRICTION", f"{friction:.14g},{0.1 * stiffness:.14g}"]
    lines += contact_lines
    # One increment for the whole (small, linear) load: contact iterations are the cost, and
    # four quarter steps took four times the iterations. CalculiX cuts back by itself when an
    # increment does not converge.
    lines += ["*STEP, INC=200", "*STATIC", "1.0,1.0,1e-4,1.0", "*BOUNDARY"]
    if fixed_nodes:
        lines.append("NFIX,1,3,0")
    if load.displacement is not None:
        for d, v in enumerate(load.displacement):
            lines.append(f"NLOAD,{d + 1},{d + 1},{float(v):.14g}")
    else:
        # Consistent nodal forces of a uniform traction on six-node triangles: the mid-edge
        # nodes carry a third of the area each, the corners none.
        area_nodes: dict[int, float] = {}
        total = 0.0
        for k in top:
            if k not in tm.face_nodes:
                continue
            for row in tm.face_nodes[k]:
                a, b, c = tm.points[row[:3]]
                area = 0.5 * float(np.linalg.norm(np.cross(b - a, c - a)))
                total += area
                for nd in row[3:]:
                    area_nodes[int(nd)] = area_nodes.get(int(nd), 0.0) + area / 3.0
        if total <= 0:
            raise tessera.LoadError(f"the top face of {surfaces[target]['name']} has no area")
        lines.append("*CLOAD")
        for nd, w in sorted(area_nodes.items()):
            for d, v in enumerate(load.force):
                if float(v) != 0.0:
                    lines.append(f"{nd + node_offset[target] + 1},{d + 1},{float(v) * w / total:.14g}")
    if self_weight:
        g = np.asarray(gravity, dtype=np.float64)
        gn = float(np.linalg.norm(g))
        if gn > 0:
            lines += ["*DLOAD", f"EALL,GRAV,{gn:.14g},{g[0] / gn:.14g},{g[1] / gn:.14g},{g[2] / gn:.14g}"]
    lines += ["*NODE FILE", "U", "*EL FILE", "S", "*NODE PRINT, NSET=NLOAD, TOTALS=ONLY", "RF"]
    if slaves and not tied:
        lines += ["*CONTACT FILE", "CSTR"]
        # The force each contact carries, integrated by CalculiX itself.
        for s_, m_ in slaves:
            lines += [f"*CONTACT PRINT, SLAVE=S{s_}_{m_}, MASTER=M{m_}_{s_}", "CF"]
    lines += ["*END STEP", ""]

    keep = workdir is not None
    work = Path(workdir) if keep else Path(tempfile.mkdtemp(prefix="tessera-fem-"))
    work.mkdir(parents=True, exist_ok=True)
    try:
        (work / "job.inp").write_text("\n".join(lines))
        env = dict(os.environ)
        env["OMP_NUM_THREADS"] = str(threads or os.cpu_count() or 1)
        env["CCX_NPROC_EQUATION_SOLVER"] = env["OMP_NUM_THREADS"]
        say(f"solving: {n_nodes} nodes, {n_elems} elements, {len(slaves)} contact pairs")
        t1 = time.perf_counter()
        try:
            run = _run([exe, "-i", "job"], cwd=work, env=env, timeout=timeout, cancel=cancel, what="solving")
        except subprocess.TimeoutExpired:
            keep = True
            raise SolverError(f"CalculiX did not finish within {timeout:g} s (its files are in {work})") from None
        seconds = time.perf_counter() - t1
        log = run.stdout + run.stderr
        errors = [ln.strip() for ln in log.splitlines() if "*ERROR" in ln]
        frd = work / "job.frd"
        finished = "Job finished" in log or "job finished" in log.lower()
        if errors or run.returncode != 0 or not frd.exists() or not finished:
            quote = "; ".join(errors[-3:]) or "; ".join(log.strip().splitlines()[-2:]) or "no output"
            keep = True  # the files explain the failure: leave them for the user
            raise SolverError(f"CalculiX did not solve the model: {quote} (its files are in {work})")
        ccx_warnings = [ln.strip() for ln in log.splitlines() if "*WARNING" in ln]
        if ccx_warnings:
            warnings.append(f"CalculiX: {len(ccx_warnings)} warnings, the first: {ccx_warnings[0]}")
        fields = _read_frd(frd, n_nodes)
        reaction = _read_totals(work / "job.dat", "NLOAD") or (math.nan, math.nan, math.nan)
        forces = _read_contact_forces(work / "job.dat")
        pair_force = {}
        for s_, m_ in slaves:
            key = (f"S{s_}_{m_}", f"M{m_}_{s_}")
            if key in forces:
                pair_force[(s_, m_)] = forces[key]
    finally:
        if not keep:
            shutil.rmtree(work, ignore_errors=True)

    disp = fields.get("DISP", np.zeros((n_nodes + 1, 3)))[1:]
    stress = fields.get("STRESS", np.zeros((n_nodes + 1, 6)))[1:]
    cstr = fields.get("CONTACT", np.zeros((n_nodes + 1, 6)))[1:, 3:]
    vm = _von_mises(stress)
    pair_nodes: dict[tuple[int, int], np.ndarray] = {}
    for s_, m_ in slaves:
        nodes_all = [
            meshes[s_].face_nodes[k].ravel() + node_offset[s_]
            for k, p in enumerate(meshes[s_].patches)
            if m_ in p["partners"] and k in meshes[s_].face_nodes
        ]
        pair_nodes[(s_, m_)] = np.unique(np.concatenate(nodes_all)) if nodes_all else np.zeros(0, np.int64)
    tiles: list[TileResult] = []
    for i in used:
        if meshes[i].fixed:
            continue
        lo, hi = node_offset[i], node_offset[i] + len(meshes[i].points)
        tets = meshes[i].tets
        pts = meshes[i].points
        a, b, c, d = (pts[tets[:, k]] for k in range(4))
        vol = np.abs(np.einsum("ij,ij->i", b - a, np.cross(c - a, d - a))) / 6.0
        element_vm = vm[lo:hi][tets].mean(axis=1)
        contact: dict[str, Any] = {}
        partners: list[dict[str, Any]] = []
        slave_nodes = []
        for s, m in slaves:
            if i not in (s, m):
                continue
            if tied:
                partners.append({"with": surfaces[m if s == i else s]["name"]})
                continue
            force = np.asarray(pair_force.get((s, m), (math.nan,) * 3)) * (1.0 if s == i else -1.0)
            entry = {
                "with": surfaces[m if s == i else s]["name"],
                "force": [float(f) if math.isfinite(f) else None for f in force],
            }
            if s == i:
                slave_nodes.append(pair_nodes[(s, m)])
            partners.append(entry)
        if slave_nodes and not tied:
            nodes_i = np.unique(np.concatenate(slave_nodes))
            pressure = cstr[nodes_i, 0]
            shear = np.hypot(cstr[nodes_i, 1], cstr[nodes_i, 2])
            closed = pressure > 0
            sliding = closed & (shear >= 0.99 * friction * pressure) if friction > 0 else closed
            contact = {
                "slave_nodes": int(len(nodes_i)),
                "closed": int(closed.sum()),
                "sliding": int(sliding.sum()),
                "max_pressure": float(pressure.max(initial=0.0)),
            }
        tiles.append(
            TileResult(
                name=surfaces[i]["name"],
                max_von_mises=float(vm[lo:hi].max(initial=0.0)),
                mean_von_mises=float((element_vm * vol).sum() / vol.sum()),
                max_displacement=float(np.linalg.norm(disp[lo:hi], axis=1).max(initial=0.0)),
                contact=contact,
                contacts=partners,
            )
        )
    free_vm = [t.max_von_mises for t in tiles]
    return Result(
        converged=True,
        loaded=surfaces[target]["name"],
        reaction=tuple(float(r) for r in (reaction if load.displacement is not None else load.force)),
        max_von_mises=max(free_vm, default=0.0),
        tiles=tiles,
        nodes=n_nodes,
        elements=n_elems,
        solver={"name": "CalculiX", "version": version, "seconds": seconds, "contact_pairs": len(slaves)},
        warnings=warnings,
        mesh_seconds=mesh_seconds,
        size=size,
        points=points,
        cells=cells,
        cell_block=cell_block,
        block_names=[surfaces[i]["name"] for i in used],
        block_ids=list(used),
        displacement=disp,
        stress=stress,
        von_mises=vm,
    )


# ------------------------------------------------------------------------------------ CLI


def _vector(text: str, what: str) -> tuple[str, tuple[float, float, float]]:
    tile, sep, rest = text.rpartition(":")
    parts = rest.split(",")
    if not sep or not tile or len(parts) != 3:
        raise ValueError(f"{what} {text!r}: expected TILE:x,y,z (e.g. centre:0,0,-0.01)")
    try:
        vec = tuple(float(p) for p in parts)
    except ValueError:
        raise ValueError(f"{what} {text!r}: {rest!r} is not three numbers") from None
    return tile, vec  # type: ignore[return-value]


def main(argv: Sequence[str] | None = None) -> int:
    import argparse

    parser = argparse.ArgumentParser(
        prog="python -m tessera.fem",
        description="Elastic analysis with contact of a Tessera assembly or a user's blocks "
        "(gmsh meshes, CalculiX solves).",
    )
    src = parser.add_mutually_exclusive_group(required=True)
    src.add_argument("preset", nargs="?", help="a preset name (tessera presets)")
    src.add_argument("--sites", help="a sites JSON file (as tessera generate --sites)")
    src.add_argument("--mesh", help="an OBJ file, one object per block")
    parser.add_argument("--set", action="append", default=[], metavar="K=V", help="a preset parameter")
    parser.add_argument("--grid", default="1x1", metavar="NXxNY", help="repeat the domain (default 1x1)")
    parser.add_argument(
        "--fixed",
        default=None,
        help="ring | boundary | others (all but the loaded tile) | NAME,NAME,... (default ring)",
    )
    load = parser.add_mutually_exclusive_group(required=True)
    load.add_argument("--displace", metavar="TILE:dx,dy,dz", help="prescribe this displacement on TILE's top face")
    load.add_argument("--force", metavar="TILE:fx,fy,fz", help="spread this force over TILE's top face")
    parser.add_argument("--friction", type=float, default=0.6, help="Coulomb friction coefficient (0: frictionless)")
    parser.add_argument("--tied", action="store_true", help="bond every contact instead")
    parser.add_argument("--material", default="pla", help=f"{' | '.join(MATERIALS)} | E,nu[,rho] (default pla)")
    parser.add_argument("--size", type=float, default=None, help="element size (default: a third of a block)")
    parser.add_argument("--self-weight", action="store_true", help="add the blocks' weight (needs a density)")
    parser.add_argument("--report", help="write the report as JSON here")
    parser.add_argument("--vtu", help="write the mesh and its fields here (.vtu, ParaView)")
    parser.add_argument("--keep", metavar="DIR", help="keep CalculiX's files in DIR")
    parser.add_argument("--threads", type=int, default=None, help="CalculiX threads (default: all cores)")
    parser.add_argument("--timeout", type=float, default=None, help="give up after this many seconds of CalculiX")
    parser.add_argument("-q", "--quiet", action="store_true", help="no progress on stderr")
    args = parser.parse_args(argv)

    try:
        spec = args.displace or args.force
        tile, vec = _vector(spec, "--displace" if args.displace else "--force")
        m = re.fullmatch(r"(\d+)[xX](\d+)", args.grid)
        if not m:
            raise ValueError(f"--grid {args.grid!r}: expected NXxNY, e.g. 3x3")
        grid = (int(m.group(1)), int(m.group(2)))
        params = {}
        for kv in args.set:
            k, sep, v = kv.partition("=")
            if not sep:
                raise ValueError(f"--set {kv!r}: expected KEY=VALUE")
            try:
                params[k.strip()] = float(v)
            except ValueError:
                raise ValueError(f"--set {kv!r}: {v!r} is not a number") from None
        if args.report and not args.report.endswith(".json"):
            raise ValueError(f"--report {args.report!r}: the report is JSON (.json)")
        if args.vtu and not args.vtu.endswith(".vtu"):
            raise ValueError(f"--vtu {args.vtu!r}: expected a .vtu path")
    except ValueError as e:
        parser.error(str(e))

    def say(msg: str) -> None:
        if not args.quiet:
            print(f"tessera.fem: {msg}", file=sys.stderr, flush=True)

    try:
        if args.mesh:
            if args.fixed in (None, "ring", "boundary"):
                raise tessera.InputError("--mesh needs --fixed NAME,NAME,... or others (the held blocks)")
            source: Any = tessera.Blocks.from_obj(args.mesh)
        elif args.sites:
            source = tessera.from_sites(args.sites, grid=grid)
        else:
            source = tessera.generate(args.preset, grid, **params)
        fixed: Any = args.fixed or "ring"
        if fixed not in ("ring", "boundary", "others"):
            fixed = [n.strip() for n in fixed.split(",") if n.strip()]
        load_ = Load(tile, displacement=vec) if args.displace else Load(tile, force=vec)
        result = analyse(
            source,
            load=load_,
            fixed=fixed,
            friction=args.friction,
            tied=args.tied,
            material=args.material,
            size=args.size,
            self_weight=args.self_weight,
            threads=args.threads,
            timeout=args.timeout,
            workdir=args.keep,
            progress=say,
        )
        if args.report:
            text = result.to_json()
            _write_atomic(Path(args.report), lambda tmp: Path(tmp).write_text(text))
        if args.vtu:
            result.write_vtu(args.vtu)
    except tessera.TesseraError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    rx, ry, rz = result.reaction
    print(
        f"{result.nodes} nodes, {result.elements} elements; reaction ({rx:.6g}, {ry:.6g}, {rz:.6g}); "
        f"max von Mises {result.max_von_mises:.6g}; mesh {result.mesh_seconds:.1f} s, "
        f"CalculiX {result.solver['seconds']:.1f} s"
    )
    for t in result.tiles:
        print(f"  {t.name}: von Mises max {t.max_von_mises:.6g} mean {t.mean_von_mises:.6g}, "
              f"displacement max {t.max_displacement:.6g}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
