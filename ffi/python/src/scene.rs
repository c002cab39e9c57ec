//! `Assembly.scene()`: the kernel's placement plan (`tessera_core::tiles::scene`) for hosts
//! that instance one mesh per unique shape (the Blender add-on, the FreeCAD workbench).

use numpy::PyArray2;
use pyo3::prelude::*;
use tessera_core::tiles::scene::{self, Placement as CorePlacement, Prototype as CorePrototype};
use tessera_core::tiles::Tile;

use crate::assembly::{frozen_array, neighbor_array};

/// One unique shape: its prototype tile's mesh, centred on the tile's centroid.
#[pyclass(name = "Prototype", module = "tessera", frozen)]
pub struct Prototype {
    tile: usize,
    centre: (f64, f64, f64),
    color: (f32, f32, f32),
    vertices: Py<PyArray2<f64>>,
    triangles: Py<PyArray2<u32>>,
    mirrored_vertices: Py<PyArray2<f64>>,
    mirrored_triangles: Py<PyArray2<u32>>,
    edges: Py<PyArray2<u32>>,
    neighbors: Py<PyArray2<i64>>,
}

/// A mesh as read-only numpy arrays: vertices (n, 3) and triangles (m, 3).
type MeshArrays = (Py<PyArray2<f64>>, Py<PyArray2<u32>>);

fn arrays(py: Python<'_>, mesh: &Tile) -> PyResult<MeshArrays> {
    let v = mesh.vertices.iter().flat_map(|p| p.to_array()).collect();
    let t = mesh.triangles.iter().flatten().copied().collect();
    Ok((frozen_array(py, mesh.vertices.len(), 3, v)?, frozen_array(py, mesh.triangles.len(), 3, t)?))
}

impl Prototype {
    fn new(py: Python<'_>, proto: &CorePrototype) -> PyResult<Prototype> {
        let (vertices, triangles) = arrays(py, &proto.mesh)?;
        let (mirrored_vertices, mirrored_triangles) = arrays(py, &proto.mirrored())?;
        let [r, g, b] = proto.color;
        let edges = frozen_array(py, proto.edges.len(), 2, proto.edges.iter().flatten().copied().collect())?;
        Ok(Prototype {
            tile: proto.tile,
            centre: proto.centre.into(),
            color: (r, g, b),
            vertices,
            triangles,
            mirrored_vertices,
            mirrored_triangles,
            edges,
            neighbors: neighbor_array(py, &proto.mesh.neighbors)?,
        })
    }
}

#[pymethods]
impl Prototype {
    /// Index of the prototype tile in the domain.
    #[getter]
    fn tile(&self) -> usize {
        self.tile
    }

    /// The prototype tile's centroid: the local origin of `vertices`.
    #[getter]
    fn centre(&self) -> (f64, f64, f64) {
        self.centre
    }

    /// The shape's colour (`palette(shape)`), linear RGB in [0, 1].
    #[getter]
    fn color(&self) -> (f32, f32, f32) {
        self.color
    }

    /// (n, 3) float64 local vertices (read-only).
    #[getter]
    fn vertices<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        self.vertices.bind(py).clone()
    }

    /// (m, 3) uint32 triangles, counter-clockwise from outside (read-only).
    #[getter]
    fn triangles<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<u32>> {
        self.triangles.bind(py).clone()
    }

    /// The mirror image's vertices: `vertices` with z negated (the kernel's one mirror
    /// convention), placed by a mirrored placement's `matrix`.
    #[getter]
    fn mirrored_vertices<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        self.mirrored_vertices.bind(py).clone()
    }

    /// The mirror image's triangles (winding reversed, still facing outward).
    #[getter]
    fn mirrored_triangles<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<u32>> {
        self.mirrored_triangles.bind(py).clone()
    }

    /// (k, 2) uint32 vertex index pairs (smaller first, sorted) of the feature edges, the
    /// same for the mirror image: where two faces of the tile meet by their neighbour tags,
    /// plus creases beyond `CREASE_DEGREES` for tiles that are not a loft's (whose twisted
    /// faces are smooth). What hosts draw as the outline and shade sharp (read-only).
    #[getter]
    fn edges<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<u32>> {
        self.edges.bind(py).clone()
    }

    /// (m, 4) int64 `[id, dx, dy, dz]` per triangle of `triangles` (and of
    /// `mirrored_triangles`, in the same order), as `Tile.neighbors`: the prototype's own
    /// tags, which for a shrunk prototype (`scene(clearance=...)`, whose triangles can differ
    /// from its tile's) are not the tile's (read-only).
    #[getter]
    fn neighbors<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<i64>> {
        self.neighbors.bind(py).clone()
    }

    fn __repr__(&self) -> String {
        format!("Prototype(tile={}, color={:?})", self.tile, self.color)
    }
}

/// One placed tile: which prototype, mirrored or not, and the rigid motion onto the tile.
#[pyclass(name = "Placement", module = "tessera", frozen)]
pub struct Placement(CorePlacement);

#[pymethods]
impl Placement {
    /// Instance name (`tile_<i>` or `tile_<i>_<gx>_<gy>`), as the exporters name it.
    #[getter]
    fn name(&self) -> &str {
        &self.0.name
    }

    /// Index of the placed tile in the domain.
    #[getter]
    fn tile(&self) -> usize {
        self.0.tile
    }

    /// Grid cell `(gx, gy)`.
    #[getter]
    fn cell(&self) -> (usize, usize) {
        (self.0.cell[0], self.0.cell[1])
    }

    /// Index of its prototype in `Scene.prototypes` (its unique shape).
    #[getter]
    fn shape(&self) -> usize {
        self.0.prototype
    }

    /// Whether the tile is the prototype's mirror image: place `mirrored_vertices`.
    #[getter]
    fn mirror(&self) -> bool {
        self.0.is_mirror()
    }

    /// (4, 4) float64 proper rigid motion (rotation, then translation; determinant +1) that
    /// takes the prototype's `vertices` (or `mirrored_vertices` when `mirror`) onto the
    /// placed tile: `p_world = matrix @ [p, 1]`.
    #[getter]
    fn matrix<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        Ok(frozen_array(py, 4, 4, self.0.rigid_row_major().to_vec())?.bind(py).clone())
    }

    /// Translation of the placement (the tile's centroid).
    #[getter]
    fn position(&self) -> (f64, f64, f64) {
        self.0.position.into()
    }

    /// Rotation as a unit quaternion `(w, x, y, z)`, `w >= 0`.
    #[getter]
    fn orientation(&self) -> (f64, f64, f64, f64) {
        let q = self.0.orientation;
        (q.w, q.x, q.y, q.z)
    }

    /// `(1, 1, 1)`, or `(1, 1, -1)` for a mirror image: the scale a scene format applies
    /// before the rotation when it instances the unmirrored prototype (USD does).
    #[getter]
    fn scale(&self) -> (f64, f64, f64) {
        self.0.scale.into()
    }

    fn __repr__(&self) -> String {
        format!(
            "Placement(name={:?}, shape={}, mirror={})",
            self.0.name,
            self.0.prototype,
            self.0.is_mirror()
        )
    }
}

/// Prototypes and placements of an assembly: what a host puts in its scene.
#[pyclass(name = "Scene", module = "tessera", frozen)]
pub struct Scene {
    prototypes: Vec<Py<Prototype>>,
    placements: Vec<Py<Placement>>,
}

impl Scene {
    /// The Python view of a kernel plan.
    pub fn new(py: Python<'_>, plan: &scene::Scene) -> PyResult<Scene> {
        let prototypes =
            plan.prototypes.iter().map(|p| Py::new(py, Prototype::new(py, p)?)).collect::<PyResult<_>>()?;
        let placements =
            plan.placements.iter().map(|p| Py::new(py, Placement(p.clone()))).collect::<PyResult<_>>()?;
        Ok(Scene { prototypes, placements })
    }
}

#[pymethods]
impl Scene {
    /// One per unique shape, in `shape_classes()` order.
    #[getter]
    fn prototypes(&self, py: Python<'_>) -> Vec<Py<Prototype>> {
        self.prototypes.iter().map(|p| p.clone_ref(py)).collect()
    }

    /// One per placed tile, in `instances()` order.
    #[getter]
    fn placements(&self, py: Python<'_>) -> Vec<Py<Placement>> {
        self.placements.iter().map(|p| p.clone_ref(py)).collect()
    }

    fn __repr__(&self) -> String {
        format!("Scene(prototypes={}, placements={})", self.prototypes.len(), self.placements.len())
    }
}
