"""Tessera: space-filling, topologically interlocking tiles (Delaunay Lofts) from Python.

The `tessera` module binds the Rust kernel `tessera-core`. Long calls (`generate`,
`from_curves`, `from_sites`, and `Assembly.report`, `export`, `shape_classes`, `shrunk`,
`interlock`) release the GIL while the kernel runs and stop on Ctrl-C (the
`KeyboardInterrupt` is re-raised). The first three and `interlock` also take `progress`, called from the calling thread with the GIL held, at most
every ~50 ms, with a non-decreasing fraction in 0..1, and `cancel`: when the `CancelToken`
is cancelled they raise `CancelledError`. An exception raised by `progress` cancels the job
and is re-raised from the call.

Arrays are numpy, C-contiguous, read-only (copy them to modify), and cached per tile.

Coordinates: x, y in the periodic W x H rectangle (tiles are in unwrapped coordinates and
may extend past it), z from 0 to T. Tile `i` of a domain grows from site (curve) `i`.
"""

import os
from collections.abc import Callable, Sequence
from typing import Any, Final, Literal

import numpy as np
import numpy.typing as npt

__version__: Final[str]

#: `Tile.neighbors[:, 0]` of a face on the bottom cap (z = 0).
BOTTOM: Final[int]  # == -1
#: `Tile.neighbors[:, 0]` of a face on the top cap (z = T).
TOP: Final[int]  # == -2
#: The angle (degrees) beyond which two triangles of one face of a polyhedral tile crease
#: (`Prototype.edges`).
CREASE_DEGREES: Final[float]  # == 30.0

Progress = Callable[[float], object]
"""Called with the fraction done, 0..1 (non-decreasing); the return value is ignored."""

# ----------------------------------------------------------------------------- errors

class TesseraError(Exception):
    """Base of every error of the kernel; `str(e)` is the kernel's message."""

class InputError(TesseraError, ValueError):
    """Malformed input: sites file schema (JSON path in the message), grid, clearance, options
    (`Error::Input`); the base of the classes of the other input errors (`DomainError`,
    `EmptySitesError`, `LayerError`, `UnknownGroupError`, `SkeletonError`, `WeaveError`,
    `CoincidentSamplesError`, `CurveError`, `CoincidentSitesError`, `FormatError`, the
    interlocking set-up errors), so `except InputError` catches them all."""

class CurveError(InputError):
    """A malformed control curve (NaN, does not span 0..T, turns back in z)."""

    #: Index of the offending curve.
    index: int

class CoincidentSitesError(InputError):
    """Two curves (sites) meet at some height."""

    #: The two curves.
    a: int
    b: int
    #: Height where they meet.
    z: float
    #: Their distance there.
    distance: float

class FormatError(InputError):
    """An export path whose extension is not .obj, .stl, .ply, .3mf, .usda or .usdc."""

class ParameterError(TesseraError, ValueError):
    """A preset parameter that does not exist, is not finite, out of range, not whole for an
    integer parameter, or breaks a preset rule."""

    #: Preset name.
    preset: str
    #: Parameter key.
    key: str

class UnknownPresetError(TesseraError, ValueError):
    """A preset name that is not in `presets()`; the message lists the known names."""

    #: The name asked for.
    name: str

class BudgetError(TesseraError, ValueError):
    """A request past the memory budget (layers, triangles, placed tiles)."""

    #: What is too large.
    what: str
    requested: int
    limit: int

class GeometryError(TesseraError, RuntimeError):
    """The kernel could not keep one of its invariants (a bug or a degenerate input)."""

class CancelledError(TesseraError):
    """The job was cancelled through its `CancelToken`."""

class WriteError(TesseraError, OSError):
    """An output file could not be written; nothing is left at the path.
    `filename` is the destination, `errno` the OS error number (or None)."""

class InternalError(TesseraError, RuntimeError):
    """A panic inside the kernel, caught at the boundary (a bug: please report it)."""

class InterlockError(InputError):
    """`Assembly.interlock` cannot set up the analysis (base of the five below)."""

class NoTilesError(InterlockError):
    """The assembly has no tiles."""

class NoFixedTileError(InterlockError):
    """The frame holds no tile (`fixed` selects nothing)."""

class NoFreeTileError(InterlockError):
    """The frame holds every tile (e.g. `fixed="ring"` on a grid smaller than 3 x 3)."""

class NoContactError(InterlockError):
    """A tile touches no other tile."""

    #: Instance name of the tile.
    tile: str

class UnknownTileError(InterlockError):
    """A name in `fixed` that is no instance of the assembly."""

    #: The name given.
    name: str
    #: One existing instance name, to show the pattern.
    example: str
    #: How many instances there are.
    count: int

class UsdError(TesseraError, RuntimeError):
    """A USD stage that could not be encoded (a malformed prim path, an index past int32)."""

class FeatureDisabledError(TesseraError, RuntimeError):
    """A capability this build of the module leaves out (USD without the `usd` feature)."""

    #: The cargo feature that provides it.
    feature: str

class DomainError(InputError):
    """A domain with a non-positive or non-finite extent (`Error::Domain`)."""

class EmptySitesError(InputError):
    """An input without any site: no curve, no skeleton (`Error::EmptySites`)."""

class LayerError(InputError):
    """A malformed layer of a layer stack (`Error::Layer`)."""

    #: Index of the layer in the stack.
    index: int

class UnknownGroupError(InputError):
    """A wallpaper group name that does not exist (`Error::UnknownGroup`)."""

    #: The name given.
    name: str

class SkeletonError(InputError):
    """A malformed skeleton, or one outside the domain (`Error::Skeleton`)."""

    #: Index of the skeleton in the input.
    index: int

class WeaveError(InputError):
    """A weave matrix that is empty, ragged or not binary (`Error::Weave`)."""

class MeshError(InputError):
    """A block of a user's mesh that the analyses cannot take: not a closed, 2-manifold solid,
    two blocks of one name, or two blocks that overlap (`Error::Mesh`)."""

    #: The block's name ("" when the problem is not one block's).
    block: str

class LoadError(InputError):
    """An equilibrium analysis whose material or loads are wrong: negative friction or density,
    a load on a fixed block, nothing that loads the free blocks (`Error::Load`)."""

class ShellError(InputError):
    """A shell map that cannot be built (`Error::Shell`): an unknown kind or key, a value out
    of range, a grid that does not fit a closed seam, a thickness that would fold."""
    kind: str
    key: str

class CoincidentSamplesError(InputError):
    """Samples of two skeletons at one point: the interface between them is undefined
    (`Error::CoincidentSamples`)."""

    #: First skeleton.
    a: int
    #: Second skeleton.
    b: int
    #: Where they meet (x, y, z).
    point: tuple[float, float, float]
    #: Distance of the two samples in the periodic domain.
    distance: float

def usd_available() -> bool:
    """Whether this build writes USD (`Assembly.export("x.usda" | "x.usdc")`); the wheel of
    `build_wheel.sh` does."""

# ----------------------------------------------------------------------------- presets

class ParamSpec:
    """One parameter of a preset."""

    @property
    def key(self) -> str: ...
    @property
    def default(self) -> float: ...
    @property
    def min(self) -> float: ...
    @property
    def max(self) -> float: ...
    @property
    def integer(self) -> bool:
        """Whether the value must be a whole number."""
    @property
    def step(self) -> float:
        """The spin-box step: 2 for a count that must always be even, 1 for other integers,
        0 for reals (any value in range)."""
    @property
    def doc(self) -> str:
        """What the parameter does, one line."""
    def to_dict(self) -> dict[str, Any]: ...

class PresetSpec:
    """A preset of the kernel's registry: name, description and parameters."""

    @property
    def name(self) -> str: ...
    @property
    def description(self) -> str: ...
    @property
    def tiling(self) -> bool:
        """Whether the result fills space (False e.g. for `metamaterial`)."""
    @property
    def engine(self) -> Literal["loft", "gat"]:
        """`"loft"` (Delaunay Lofts) or `"gat"` (Generalized Abeille Tiles, flat vault)."""
    @property
    def params(self) -> list[ParamSpec]:
        """Lofts: the preset's own parameters first, then `tolerance` and `layers`; GATs:
        their own, with the sampling `spacing`."""
    def param(self, key: str) -> ParamSpec:
        """The parameter `key`; `ParameterError` if the preset has none of that name."""
    def defaults(self) -> dict[str, float]:
        """Every parameter's default value."""
    def to_dict(self) -> dict[str, Any]:
        """`{"name", "description", "tiling", "engine", "params": [{"key", "default", "min", "max",
        "integer", "doc"}, ...]}`."""

def presets() -> list[PresetSpec]:
    """Every preset of the kernel, in its stable order (never hard-code the names)."""

def preset(name: str) -> PresetSpec:
    """The preset `name`; `UnknownPresetError` listing the known names otherwise."""

# ----------------------------------------------------------------------------- jobs

class CancelToken:
    """A cancellation flag shared with running jobs; thread-safe. One token may serve many
    jobs; once cancelled it stays cancelled."""

    def __init__(self) -> None: ...
    def cancel(self) -> None:
        """Ask every job using this token to stop (they raise `CancelledError`)."""
    @property
    def cancelled(self) -> bool: ...

def generate(
    preset: str,
    grid: tuple[int, int] = (1, 1),
    *,
    progress: Progress | None = None,
    cancel: CancelToken | None = None,
    threads: int | None = None,
    **params: float,
) -> Assembly:
    """Build preset `preset` with parameters `params` (the rest at their defaults; every
    preset has `tolerance` and `layers`) and repeat it `grid = (nx, ny)` times.

    `threads`: worker threads for this job (default: one per core); the result does not
    depend on it. Raises `UnknownPresetError`, `ParameterError`, `BudgetError`,
    `GeometryError`, `CancelledError`."""

def from_curves(
    curves: Sequence[npt.ArrayLike],
    domain: tuple[float, float, float],
    *,
    grid: tuple[int, int] = (1, 1),
    tolerance: float | None = None,
    layers: int = 4,
    interpolation: Literal["linear", "hermite"] = "linear",
    progress: Progress | None = None,
    cancel: CancelToken | None = None,
    threads: int | None = None,
) -> Assembly:
    """A Delaunay Loft of control curves: `curves[i]` is a (k x 3) array-like of points
    (x, y, z), z strictly increasing from 0 to T, k >= 2, joined by `interpolation`
    ("hermite": Catmull-Rom in z); `domain = (W, H, T)`, periodic in x and y. Curves may
    leave the W x H rectangle (it is a torus).

    `tolerance`: largest distance (domain units) between a Voronoi vertex path and its chord
    (default 1e-3 times the mean site spacing); `layers`: initial uniform layers.
    Raises `CurveError` (naming the curve), `CoincidentSitesError` (naming both curves and
    the height), `InputError`, `BudgetError`, `GeometryError`, `CancelledError`."""

def from_sites(
    sites: str | os.PathLike[str],
    *,
    grid: tuple[int, int] = (1, 1),
    progress: Progress | None = None,
    cancel: CancelToken | None = None,
    threads: int | None = None,
) -> Assembly:
    """Tiles from the kernel's sites JSON (schema: docs/cli.md, "Sites files"): a Delaunay Loft of
    its `curves` or `layers`, or the Generalized Abeille Tiles of its `skeletons` or `weave`,
    exactly as `tessera generate --sites`. A str whose first non-blank character is `{` is
    the JSON text itself, any other str or a PathLike is a file path. Schema errors are
    `InputError` with the JSON path of the value (and the file name); content errors are
    their own classes (`CurveError`, `LayerError`, `SkeletonError`, `WeaveError`,
    `CoincidentSamplesError`...)."""

def curve_from_samples(
    points: npt.ArrayLike, thickness: float, *, index: int = 0
) -> npt.NDArray[np.float64]:
    """The control points of a curve a host sampled (an evaluated spline in domain
    coordinates, (k x 3)): ordered by increasing z (a curve drawn downwards is reversed),
    repeated samples dropped, cut to `0..thickness` by linear interpolation (ends within
    1e-6 of the thickness snap onto the caps). `CurveError` (with `index`) when it turns
    back in z, does not reach both caps, or has fewer than two points."""

def palette(k: int) -> tuple[float, float, float]:
    """The kernel's colour for index `k` (a unique shape, a tile or a placed tile): linear
    RGB in [0, 1]. Every host (the Blender add-on, the FreeCAD workbench, the USD exporter's
    displayColor) colours with it, so one tile has one colour everywhere."""

def voronoi_cells(
    path: str | os.PathLike[str],
    points: npt.ArrayLike,
    domain: tuple[float, float, float],
    *,
    periodic: str = "xy",
    progress: Progress | None = None,
    cancel: CancelToken | None = None,
    threads: int | None = None,
) -> dict[str, float]:
    """The 3D Voronoi cells of raw points (n x 3) in the box `domain = (W, H, T)`, periodic in
    x and y (`periodic="xy"`: walls at z = 0 and T) or in all three (`"xyz"`), written to
    `path` in the layout of `tessera voronoi` (docs/cli.md): `.json`, or `.npz` for
    `numpy.load` (`volume`, `vertices`, `vertex_offsets`, `face_offsets`,
    `face_vertex_offsets`, `face_vertices`, `face_neighbor` (-1 bottom wall, -2 top),
    `face_image`, `domain`, `periodic`). Points outside the box are wrapped into it; the file
    is complete or not there, and the same for any `threads`. Returns `{"cells": n,
    "volume": sum of the cell volumes}`. `InputError` for a bad shape, extension or
    `periodic` and for coincident points, `DomainError` for a bad box."""

# ----------------------------------------------------------------------------- results

class MeshCheck:
    """The invariants of one tile mesh."""

    @property
    def closed(self) -> bool:
        """Every edge used by exactly two triangles, once in each direction."""
    @property
    def manifold(self) -> bool:
        """Closed, and the triangles around every vertex form one disc."""
    @property
    def outward(self) -> bool:
        """Positive signed volume: faces point outward."""
    @property
    def volume(self) -> float: ...
    @property
    def area(self) -> float: ...
    @property
    def components(self) -> int: ...
    @property
    def valid(self) -> bool:
        """closed and manifold and outward and one component."""
    def to_dict(self) -> dict[str, Any]: ...

class Tile:
    """One tile: a closed, outward-oriented triangle mesh in unwrapped coordinates."""

    @property
    def index(self) -> int:
        """Index of the tile in its domain (= its site)."""
    @property
    def vertices(self) -> npt.NDArray[np.float64]:
        """(n, 3) float64 vertex positions."""
    @property
    def triangles(self) -> npt.NDArray[np.uint32]:
        """(m, 3) uint32 vertex indices, counter-clockwise seen from outside."""
    @property
    def neighbors(self) -> npt.NDArray[np.int64]:
        """(m, 4) int64, per triangle `[id, dx, dy, dz]`: the tile `id` behind the face,
        seen through the lattice translation (dx, dy, dz) in domain periods (the face
        mirrors a face of tile `id` moved by (dx W, dy H, dz T)); `id == BOTTOM (-1)` for the
        bottom cap, `TOP (-2)` for the top cap, with offsets 0."""
    @property
    def volume(self) -> float: ...
    @property
    def area(self) -> float: ...
    @property
    def centroid(self) -> tuple[float, float, float]: ...
    @property
    def bounds(self) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        """Axis-aligned (min, max)."""
    def check(self) -> MeshCheck: ...

class Instance:
    """One placed tile of an assembly's grid."""

    @property
    def tile(self) -> int:
        """Index into `Assembly.tiles`."""
    @property
    def cell(self) -> tuple[int, int]:
        """Grid cell (gx, gy)."""
    @property
    def translation(self) -> tuple[float, float, float]:
        """(gx W, gy H, 0)."""
    @property
    def name(self) -> str:
        """The export name: `tile_<i>` for one domain, `tile_<i>_<gx>_<gy>` in a grid."""

class ShapeMember:
    """A member of a congruence class: `p_member = rotation @ p_prototype + translation`."""

    @property
    def tile(self) -> int: ...
    @property
    def rotation(self) -> npt.NDArray[np.float64]:
        """(3, 3) orthogonal matrix, row-major (`rotation[i, j]`: row i, column j)."""
    @property
    def translation(self) -> npt.NDArray[np.float64]:
        """(3,) translation applied after the rotation."""
    @property
    def mirror(self) -> bool:
        """Whether the map reverses orientation (determinant -1)."""
    @property
    def matrix(self) -> npt.NDArray[np.float64]:
        """(4, 4) homogeneous matrix, row-major, acting on column vectors (what
        `mathutils.Matrix(member.matrix.tolist())` expects)."""

class ShapeClass:
    """Tiles congruent to one prototype (mirror images included)."""

    @property
    def prototype(self) -> int:
        """Index of the tile whose mesh is the prototype."""
    @property
    def members(self) -> list[ShapeMember]:
        """Every member, the prototype included (with the identity map)."""

class Prototype:
    """One unique shape of `Assembly.scene()`: its prototype tile's mesh, centred on the
    tile's centroid, and the mesh's mirror image (z negated, the kernel's one mirror
    convention)."""

    @property
    def tile(self) -> int:
        """Index of the prototype tile in the domain."""
    @property
    def centre(self) -> tuple[float, float, float]:
        """The prototype tile's centroid: the local origin of `vertices`."""
    @property
    def color(self) -> tuple[float, float, float]:
        """The shape's colour, `palette(shape)`."""
    @property
    def vertices(self) -> npt.NDArray[np.float64]:
        """(n, 3) local vertices, read-only."""
    @property
    def triangles(self) -> npt.NDArray[np.uint32]:
        """(m, 3) triangles, counter-clockwise from outside, read-only."""
    @property
    def mirrored_vertices(self) -> npt.NDArray[np.float64]:
        """The mirror image: `vertices` with z negated."""
    @property
    def mirrored_triangles(self) -> npt.NDArray[np.uint32]:
        """The mirror image's triangles (reversed, still facing outward)."""
    @property
    def edges(self) -> npt.NDArray[np.uint32]:
        """(k, 2) vertex index pairs of the feature edges (the same for the mirror image):
        where faces meet by neighbour tag, plus creases beyond `CREASE_DEGREES` unless the
        tiles are a loft's. The outline to draw and the edges to shade sharp."""
    @property
    def neighbors(self) -> npt.NDArray[np.int64]:
        """(m, 4) `[id, dx, dy, dz]` per triangle (mirror image: same order), as
        `Tile.neighbors`; a shrunk prototype's own, not its tile's."""

class Placement:
    """One placed tile of `Assembly.scene()`."""

    @property
    def name(self) -> str:
        """Instance name, as the exporters write it."""
    @property
    def tile(self) -> int:
        """Index of the placed tile in the domain."""
    @property
    def cell(self) -> tuple[int, int]:
        """Grid cell (gx, gy)."""
    @property
    def shape(self) -> int:
        """Index of its prototype in `Scene.prototypes`."""
    @property
    def mirror(self) -> bool:
        """Whether to place the prototype's `mirrored_vertices`."""
    @property
    def matrix(self) -> npt.NDArray[np.float64]:
        """(4, 4) proper rigid motion (determinant +1): `p_world = matrix @ [p, 1]` for the
        prototype's `vertices` (or `mirrored_vertices` when `mirror`)."""
    @property
    def position(self) -> tuple[float, float, float]:
        """Translation (the tile's centroid)."""
    @property
    def orientation(self) -> tuple[float, float, float, float]:
        """Rotation as a unit quaternion (w, x, y, z), w >= 0."""
    @property
    def scale(self) -> tuple[float, float, float]:
        """(1, 1, 1), or (1, 1, -1) for a mirror image (for formats that scale the unmirrored
        prototype, as USD's PointInstancer does)."""

class Scene:
    """The kernel's placement plan of an assembly: what every host puts in its scene."""

    @property
    def prototypes(self) -> list[Prototype]:
        """One per unique shape, in `shape_classes()` order."""
    @property
    def placements(self) -> list[Placement]:
        """One per placed tile, in `instances()` order."""

class TopologyEvent:
    """A height where the Delaunay structure changes (thesis 3.2.3.2)."""

    @property
    def z(self) -> float: ...
    @property
    def valence(self) -> int:
        """Valence of the Voronoi vertex there (number of co-circular sites)."""
    @property
    def sites(self) -> list[int]: ...

# ----------------------------------------------------------------------------- interlocking

class Motion:
    """One tile of a witness motion: point `p` moves with `velocity + angular x (p - reference)`.
    The witness is scaled so that its largest component (rotations times
    `Interlock.length_unit`) is 1."""

    @property
    def tile(self) -> str:
        """Instance name (`Instance.name`)."""
    @property
    def reference(self) -> tuple[float, float, float]:
        """The point the velocity refers to: the centre of the tile's bounding box."""
    @property
    def velocity(self) -> tuple[float, float, float]: ...
    @property
    def angular(self) -> tuple[float, float, float]:
        """Angular velocity, radians per unit time."""
    def matrix(self, t: float) -> npt.NDArray[np.float64]:
        """(4, 4) row-major rigid motion after following the twist for time `t`: rotation
        by `t * angular` about `reference`, then translation by `t * velocity` (what
        `mathutils.Matrix(m.tolist())` expects; premultiply the tile's placement by it)."""

class Opening:
    """A contact between tiles `a` and `b` that a witness opens."""

    @property
    def a(self) -> str:
        """The tile on the side the contact normal leaves."""
    @property
    def b(self) -> str: ...
    @property
    def rate(self) -> float:
        """Largest separation rate over the contact's points."""

class Witness:
    """A non-zero admissible motion: proof that the assembly is not interlocked."""

    @property
    def kind(self) -> Literal["opening", "sliding"]:
        """`opening`: some contact separates; `sliding`: every contact stays closed."""
    @property
    def moving(self) -> list[Motion]:
        """The tiles that move, in instance order."""
    @property
    def opening(self) -> list[Opening]:
        """The contacts it opens (empty for a sliding witness)."""
    @property
    def penetration(self) -> float:
        """Largest penetration rate over all contact points (~0: how well it is satisfied)."""

class TileFreedom:
    """The single-block test of one free tile: it alone moves, every neighbour held."""

    @property
    def tile(self) -> str: ...
    @property
    def reference(self) -> tuple[float, float, float]: ...
    @property
    def sliding(self) -> list[tuple[tuple[float, float, float], tuple[float, float, float]]]:
        """An orthonormal basis (scaled units) of the `(velocity, angular)` motions that keep
        every contact closed."""
    @property
    def opening(self) -> tuple[tuple[float, float, float], tuple[float, float, float]] | None:
        """A `(velocity, angular)` motion that opens some contact, or None."""
    @property
    def free(self) -> bool:
        """Whether the tile can move on its own."""

class Equilibrium:
    """The verdict of `Assembly.equilibrium` / `Blocks.equilibrium` and its evidence
    (rigid blocks, no tension, Coulomb friction as second-order cones)."""

    @property
    def stands(self) -> bool:
        """A compressive, friction-admissible force state carries weight + live load."""
    @property
    def load_factor(self) -> float | None:
        """The largest factor on the live load that still stands, or None (see
        `load_factor_kind`)."""
    @property
    def load_factor_kind(self) -> Literal["finite", "unbounded", "no_load", "fails_under_weight"]:
        """What `load_factor` is: `"unbounded"` when rigid blocks carry the load at any size."""
    @property
    def state(self) -> str:
        """Which state `contacts` shows: "self-weight and loads", "limit" or "none"."""
    @property
    def fixed(self) -> list[str]:
        """Names of the fixed blocks."""
    @property
    def free(self) -> list[str]:
        """Names of the free blocks."""
    @property
    def weight(self) -> float:
        """Total weight of the free blocks."""
    @property
    def utilisation(self) -> list[float]:
        """Per free block (in `free` order), the largest friction use of its contacts."""
    @property
    def length_unit(self) -> float:
        """The length unit: the largest block's bounding-box diagonal."""
    @property
    def contacts(self) -> list[dict[str, Any]]:
        """Per contact polygon with a free block: `a`, `b`, `normal` (out of a), `centre`,
        `force` (a onto b), `normal_force`, `shear_force`, `pressure_centre`,
        `eccentricity`, `friction_use` (shear / (mu normal)), `area`, `strength_use` (largest corner force over its share of strength x area; 0 without a strength)."""
    @property
    def mechanism(self) -> list[Motion]:
        """The failure mechanism (when it does not stand) or the collapse mechanism at a
        finite load factor: twists about the blocks' centroids, largest component 1."""
    @property
    def solver(self) -> list[dict[str, Any]]:
        """The solves: `problem`, `status`, `iterations`, `seconds`, `unknowns`."""
    def to_json(self) -> str:
        """The analysis as JSON (`tessera equilibrium --report`)."""
    def summary(self) -> str:
        """A few lines for a terminal."""

class Blocks:
    """A user's closed meshes as blocks for the analyses (an OBJ file, one object per block)."""

    @staticmethod
    def from_obj(path: str | os.PathLike[str], *, tolerance: float | None = None) -> Blocks:
        """The blocks of an OBJ file: one per object (`o`) or group (`g`); contacts where faces
        of two blocks lie in one plane (within `tolerance` of the assembly's size, default
        1e-5), face each other and overlap. `MeshError` for an open, inverted or overlapping
        block; `InputError` for a malformed file."""
    def surfaces(self, *, fixed: Sequence[str]) -> list[dict[str, Any]]:
        """Every block's surface split into patches, the named blocks marked fixed (see
        `Assembly.surfaces`)."""
    @property
    def names(self) -> list[str]:
        """Block names, in order."""
    @property
    def volumes(self) -> list[float]:
        """Volume of every block."""
    @property
    def contact_count(self) -> int:
        """How many contact polygons there are."""
    def interlock(
        self,
        *,
        fixed: Sequence[str],
        single: bool = True,
        progress: Progress | None = None,
        cancel: CancelToken | None = None,
        threads: int | None = None,
    ) -> Interlock:
        """Whether the blocks interlock with the named blocks held (see
        `Assembly.interlock`)."""
    def equilibrium(
        self,
        *,
        fixed: Sequence[str],
        friction: float = 0.6,
        density: float = 1.0,
        gravity: tuple[float, float, float] | None = None,
        loads: Sequence[tuple[str, tuple[float, float, float]] | tuple[str, tuple[float, float, float], tuple[float, float, float]]] | None = None,
        pressures: dict[str, float] | Sequence[tuple[str, float]] | None = None,
        lateral: float | tuple[float, float] | None = None,
        strength: float | None = None,
        progress: Progress | None = None,
        cancel: CancelToken | None = None,
        threads: int | None = None,
    ) -> Equilibrium:
        """Rigid-block equilibrium with the named blocks held (see
        `Assembly.equilibrium`)."""

class Shell:
    """An assembly mapped onto a curved shell (`Assembly.shell`): one closed mesh per placed
    tile, `z` along the base surface's outward normal, conforming across every interface and
    closed seam, every point within `tolerance` of the mapped exact tile."""

    @property
    def spec(self) -> str:
        """The spec, as `Assembly.shell` reads it back (`"sphere:radius=5,angle=60"`)."""
    @property
    def kind(self) -> Literal["cylinder", "sphere", "saddle", "torus"]:
        """The surface kind."""
    @property
    def tolerance(self) -> float:
        """Largest distance of a mesh point from the mapped exact tile."""
    @property
    def closed(self) -> tuple[bool, bool]:
        """Per grid axis (x, y): whether the grid closes on itself across a seam."""
    @property
    def grid(self) -> tuple[int, int]:
        """`(nx, ny)` of the flat assembly."""
    @property
    def names(self) -> list[str]:
        """Names of the mapped tiles (`tile_<i>_<gx>_<gy>`)."""
    @property
    def cells(self) -> list[tuple[int, tuple[int, int]]]:
        """Per mapped tile: its tile index in the domain and its grid cell."""
    @property
    def volume(self) -> float:
        """Total volume of the mapped tiles."""
    @property
    def triangle_count(self) -> int:
        """Triangles of all mapped tiles."""
    def __len__(self) -> int: ...
    def mesh(self, index: int | str) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.uint32]]:
        """Mapped tile `index` (or its name) as read-only `(vertices (n, 3), triangles (m, 3))`,
        counter-clockwise seen from outside. `UnknownTileError` for a name that is none."""
    def report(self) -> dict[str, Any]:
        """The checks of the mapped tiles (the `shell` entry of the CLI's report): `spec`,
        `valid`, `tolerance`, `closed`, `tiles`, `triangles`, `volume`, `unique_shapes`,
        `broken`."""
    def scene(self) -> Scene:
        """The placement plan: one centred prototype per unique mapped shape (rows the shell
        repeats share one) and per mapped tile the rigid motion onto it."""
    def blocks(self) -> Blocks:
        """The mapped tiles as blocks for the analyses; their frames are `"ring"` (none along a
        closed seam), `"boundary"`, `"rim"` (the tiles the shell stands on) or names."""
    def interlock(
        self,
        *,
        fixed: Literal["ring", "boundary", "rim"] | Sequence[str] | None = None,
        single: bool = True,
        progress: Progress | None = None,
        cancel: CancelToken | None = None,
        threads: int | None = None,
    ) -> Interlock:
        """Whether the mapped tiles interlock with `fixed` held (default `"rim"`: a dome's or
        a vault's springing)."""
    def export(
        self,
        path: str | os.PathLike[str],
        *,
        clearance: float | None = None,
        usd_layout: Literal["instancer", "instanceable", "flat"] | None = None,
        units: Literal["mm", "cm", "m", "in", "ft"] | None = None,
    ) -> None:
        """Write every mapped tile to `path` (format by extension), atomically; USD gets one
        prototype per unique mapped shape and records the spec as `tessera:shell`."""

class Interlock:
    """The verdict of `Assembly.interlock` and its evidence (rigid blocks, first order)."""

    @property
    def interlocked(self) -> bool:
        """Whether the only admissible motion of the free tiles is zero."""
    @property
    def fixed(self) -> list[str]:
        """Names of the fixed tiles, in instance order."""
    @property
    def free(self) -> list[str]:
        """Names of the free tiles, in instance order."""
    @property
    def moving(self) -> list[str]:
        """Names of the tiles the witness moves (empty when interlocked)."""
    @property
    def contacts(self) -> int:
        """Planar contact polygons between tiles."""
    @property
    def contact_points(self) -> int: ...
    @property
    def length_unit(self) -> float:
        """The length rotations are scaled by (largest tile's bounding-box diagonal)."""
    @property
    def max_opening(self) -> float:
        """Largest contact opening rate found (0 when no motion opens a contact)."""
    @property
    def sliding_modes(self) -> int:
        """Independent sliding motions found."""
    @property
    def sliding_margin(self) -> float:
        """Smallest relative singular value of the contact matrix: 0 when it slides."""
    @property
    def sliding_modes_capped(self) -> bool:
        """`sliding_modes` hit the solver's cap: there may be more."""
    @property
    def witness(self) -> Witness | None:
        """A motion proving the assembly is not interlocked (opening if one exists, else
        sliding); None when interlocked."""
    @property
    def single(self) -> list[TileFreedom]:
        """The single-block test of every free tile (empty with `single=False`)."""
    def summary(self) -> str:
        """The text `tessera interlock` prints."""
    def to_json(self) -> str:
        """The JSON `tessera interlock --report` writes."""
    def to_dict(self) -> dict[str, Any]:
        """`json.loads(to_json())`: the same keys as the CLI's report."""

class Assembly:
    """The tiles of one fundamental domain, repeated `grid = (nx, ny)` times."""

    @property
    def domain(self) -> tuple[float, float, float]:
        """(W, H, T)."""
    @property
    def grid(self) -> tuple[int, int]: ...
    @property
    def tiles(self) -> list[Tile]:
        """The tiles of one domain (the same objects on every access)."""
    @property
    def events(self) -> list[TopologyEvent]:
        """Topology events, by increasing height."""
    @property
    def layers(self) -> list[float]:
        """Heights of the layers the tiles were built from, events included."""
    @property
    def volume(self) -> float:
        """Total volume of all placed tiles (nx * ny * the domain's)."""
    @property
    def triangle_count(self) -> int:
        """Triangles of the tiles of one domain."""
    @property
    def tiling(self) -> bool:
        """Whether the tiles fill the domain (the preset's flag; True for curves/sites)."""
    @property
    def recipe(self) -> dict[str, Any] | None:
        """`{"preset": name, "params": {key: value}}` with every parameter resolved, for an
        assembly made by `generate`; None otherwise."""
    def __len__(self) -> int:
        """Number of tiles of one domain."""
    def set_grid(self, nx: int, ny: int) -> None:
        """Repeat the domain nx x ny times; `BudgetError`/`InputError` leave it unchanged."""
    def instances(self) -> list[Instance]:
        """Every placed tile, cell by cell (x fastest), tile by tile within a cell."""
    def instance_names(self) -> list[str]:
        """`Instance.name` of every instance, in `instances()` order."""
    def placed_tiles(self) -> list[tuple[str, Tile]]:
        """Every placed tile as (name, translated tile), in `instances()` order."""
    def shape_classes(self) -> list[ShapeClass]:
        """Congruence classes of the domain's tiles (computed once, then cached)."""
    def scene(self, *, clearance: float = 0.0) -> Scene:
        """The kernel's placement plan (`tessera_core::tiles::scene`): one centred prototype
        per unique shape and per placed tile the rigid motion onto it, so that every host
        places and colours a tile the same way. `clearance > 0` shrinks the prototypes."""
    def shape_of(self) -> list[int]:
        """For each tile, the index of its class in `shape_classes()`."""
    def report(self) -> dict[str, Any]:
        """The validation report, the same fields as the CLI's `--report` JSON: `valid`,
        `domain`, `grid`, `tiling`, `tile_count`, `instances`, `triangles`, `volume_sum`,
        `domain_volume`, `volume_error`, `unique_shapes`, `layers`, `topology_events`,
        `clearance`, `recipe`, `tiles`."""
    def shrunk(self, gap: float) -> Assembly:
        """A new assembly (same grid, recipe) whose tiles are shrunk by the kernel's printing
        clearance: every face moves inward by gap / 2, so neighbours end `gap` apart
        (`InputError` for a negative gap or one that inverts a tile). Its `tiling` is False
        for gap > 0 and its `report()["clearance"]` is the gap."""
    def wall_thickness(
        self,
        *,
        progress: Callable[[float], None] | None = None,
        cancel: CancelToken | None = None,
        threads: int | None = None,
    ) -> list[dict[str, Any]]:
        """The wall thickness of every tile of the domain, in tile order: `min` (smallest at
        a triangle centroid along the inward normal; usually an acute rim, so it follows the
        meshing), `at` (that centroid), `p01` (the thickness below which 1 % of the surface
        lies: thin walls and bars) and `median`, domain units, and `escaped` (inward rays that
        left through no triangle: 0 for a closed tile) (docs/explore.md, "Wall thickness")."""
    def interlock(
        self,
        *,
        fixed: Literal["ring", "boundary"] | Sequence[str] = "ring",
        single: bool = True,
        progress: Progress | None = None,
        cancel: CancelToken | None = None,
        threads: int | None = None,
    ) -> Interlock:
        """Whether the placed tiles (with the grid) interlock when a frame is held
        (`tessera interlock`): `fixed="ring"` holds the outer ring of grid cells,
        `"boundary"` the tiles on the outline, or a list of instance names. `single`: also
        test every free tile on its own. Runs with the GIL released, progress and cancel as
        `generate`. Errors: `NoTilesError`, `NoFixedTileError`, `NoFreeTileError`,
        `NoContactError`, `UnknownTileError` (all `InterlockError`, an `InputError`)."""
    def shell(
        self,
        spec: str,
        *,
        progress: Progress | None = None,
        cancel: CancelToken | None = None,
        threads: int | None = None,
        **keys: float | str,
    ) -> Shell:
        """The assembly mapped onto a curved shell, `z` along the outward normal, centred on
        the surface. `spec` is `"KIND:key=value,..."` as the CLI's `--shell`
        (`"cylinder:radius=3,turn=full"`, `"cylinder:radius=3,angle=120,length=8"`,
        `"sphere:radius=5,angle=60[,top=10][,sweep=180]"`, `"saddle:a=4,b=4"`,
        `"torus:R=4,r=1.5"`; angles in degrees; `tolerance=` on any), or the kind alone with the
        keys as keyword arguments (`shell("sphere", radius=5, angle=60)`). A full turn joins
        the grid to itself when it fits the circumference within 10 %. `ShellError` (with
        `kind`, `key`) names what is wrong and what would fit: the counts that close a seam, the
        rows below the pole, the thickness that does not fold."""
    def surfaces(
        self, *, fixed: Literal["ring", "boundary"] | Sequence[str] = "ring"
    ) -> list[dict[str, Any]]:
        """Every placed tile's surface split into patches for a finite element model
        (`tessera_core::analysis::surfaces`; what `tessera.fem` meshes). Per block, in
        `instances()` order, a dict: `name`, `fixed` (held by `fixed`), `vertices` (n, 3)
        float64, `triangles` (m, 3) uint32, `patch` (m,) uint32 (each triangle's patch) and
        `patches`: per patch `partners` (indices of the blocks it touches, increasing; empty
        for a free face), `top` (the block's top face: the patch of largest centroid height),
        `area`, `centroid`, `normal`. A patch is edge-connected, touches one set of blocks
        and bends by less than 30 degrees across its edges."""
    def equilibrium(
        self,
        *,
        fixed: Literal["ring", "boundary"] | Sequence[str] = "ring",
        friction: float = 0.6,
        density: float = 1.0,
        gravity: tuple[float, float, float] | None = None,
        loads: Sequence[tuple[str, tuple[float, float, float]] | tuple[str, tuple[float, float, float], tuple[float, float, float]]] | None = None,
        pressures: dict[str, float] | Sequence[tuple[str, float]] | None = None,
        lateral: float | tuple[float, float] | None = None,
        strength: float | None = None,
        progress: Progress | None = None,
        cancel: CancelToken | None = None,
        threads: int | None = None,
    ) -> Equilibrium:
        """Rigid-block equilibrium with friction (`tessera equilibrium`): does the assembly
        stand under its weight (`density` x volume x `gravity`, default (0, 0, -9.81)) and
        the live load, with the `fixed` tiles held and friction coefficient `friction`, and
        by what factor can the live load grow? Live load: `loads` as `(tile, force)` or
        `(tile, force, point)` (the centroid by default), `pressures` on free upward faces,
        `lateral` a horizontal acceleration as a fraction of g. `strength`: the compressive
        strength (force per area; default unlimited): each corner of a contact polygon of
        area A carries at most strength x A / corners, so the load factor is finite (crushing).
        GIL released, progress and cancel as `generate`. Errors: `LoadError`,
        `UnknownTileError`, `NoFixedTileError`, `NoFreeTileError`, `NoContactError`."""
    def export(
        self,
        path: str | os.PathLike[str],
        *,
        clearance: float | None = None,
        usd_layout: Literal["instancer", "instanceable", "flat"] | None = None,
        units: Literal["mm", "cm", "m", "in", "ft"] | None = None,
    ) -> None:
        """Write every placed tile (one object each, named as `instance_names()`) to `path`,
        format by extension (.obj, .stl, .ply, .3mf, .usda, .usdc), atomically: on any error
        nothing is left at `path` (an existing file stays untouched). `clearance`: shrink
        every tile by this gap between neighbours (printing clearance, domain units, >= 0).
        `units`: the length of one model unit (default `"mm"`): USD's `metersPerUnit`, the 3MF
        model's `unit`; STL, OBJ and PLY have no unit and are written in millimetres (scaled
        by 10 for `"cm"`, 25.4 for `"in"`, ...), so every format has the same size in the world.

        USD (docs/usd.md): a Z-up stage with `/World` as default prim, one Mesh per
        unique shape placed by a PointInstancer (`usd_layout="instancer"`, default), by
        instanceable references (`"instanceable"`), or one Mesh per tile (`"flat"`);
        the recipe is recorded on `/World`. `usd_layout` on a non-USD path is an
        `InputError`, so are unknown units; a build without USD
        raises `FeatureDisabledError`."""
