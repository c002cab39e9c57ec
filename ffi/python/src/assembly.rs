//! `tessera.Assembly` and what it holds: tiles as numpy arrays, instances, congruence
//! classes, topology events, the validation report and the exporters.

use std::path::PathBuf;
use std::sync::{Arc, Mutex, MutexGuard, OnceLock};

use glam::DVec3;
use numpy::ndarray::{Array1, Array2};
use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::sync::GILOnceCell;
use pyo3::types::{PyDict, PyList};
use tessera_core::analysis::interlock::{self, Fixed};
use tessera_core::analysis::report;
use tessera_core::export::usd::{Layout, Origin, Units};
use tessera_core::export::ExportOptions;
use tessera_core::preset::Recipe;
use tessera_core::tiles::scene::Scene;
use tessera_core::tiles::{check_grid, clearance};
use tessera_core::tiles::{MeshCheck as CoreCheck, Neighbor, Tile as CoreTile};
use tessera_core::{export, Assembly as CoreAssembly, Design, Error, ShapeClasses};

use crate::error;
use crate::interlock::{fixed_from_py, Interlock};
use crate::job::{self, CancelToken, Options};

/// `Tile.neighbors[:, 0]` of a bottom cap face.
pub const BOTTOM: i64 = -1;
/// `Tile.neighbors[:, 0]` of a top cap face.
pub const TOP: i64 = -2;

/// The kernel's assembly behind a Python `Assembly`: shared with its `Tile`s, replaced (copy
/// on write) by `set_grid`.
struct State {
    core: Arc<CoreAssembly>,
}

/// The tiles of one fundamental domain, repeated `grid = (nx, ny)` times.
#[pyclass(name = "Assembly", module = "tessera", frozen)]
pub struct Assembly {
    state: Mutex<State>,
    recipe: Option<Recipe>,
    tiling: bool,
    /// Where the assembly came from, recorded by the USD exporter.
    origin: Origin,
    /// The clearance gap the tiles were shrunk by (`shrunk`), 0 for the kernel's tiles.
    clearance: f64,
    tiles: Vec<Py<Tile>>,
    shapes: OnceLock<ShapeClasses>,
}

impl Assembly {
    /// Wrap what the kernel's `build` made.
    pub fn from_design(py: Python<'_>, design: Design) -> PyResult<Self> {
        let mut assembly = Assembly::new(py, design.assembly, design.recipe, design.tiling)?;
        assembly.origin = design.origin;
        Ok(assembly)
    }

    /// Wrap a kernel assembly; `recipe` and `tiling` as the preset made it.
    pub fn new(py: Python<'_>, core: CoreAssembly, recipe: Option<Recipe>, tiling: bool) -> PyResult<Self> {
        let core = Arc::new(core);
        let tiles = (0..core.tiles.len())
            .map(|index| Py::new(py, Tile::new(core.clone(), index, DVec3::ZERO)))
            .collect::<PyResult<Vec<_>>>()?;
        Ok(Assembly {
            state: Mutex::new(State { core }),
            origin: recipe.clone().map_or(Origin::Unknown, Origin::Preset),
            recipe,
            tiling,
            clearance: 0.0,
            tiles,
            shapes: OnceLock::new(),
        })
    }

    fn lock(&self) -> MutexGuard<'_, State> {
        // A panic while the lock was held cannot leave `State` half-written (one Arc store).
        self.state.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    /// The current kernel assembly.
    fn core(&self) -> Arc<CoreAssembly> {
        self.lock().core.clone()
    }

    fn classes(&self, py: Python<'_>) -> PyResult<&ShapeClasses> {
        if let Some(shapes) = self.shapes.get() {
            return Ok(shapes);
        }
        let core = self.core();
        let shapes = job::run(py, &Options::default(), move |_| Ok(core.shape_classes()))?;
        Ok(self.shapes.get_or_init(|| shapes))
    }
}

#[pymethods]
impl Assembly {
    /// `(W, H, T)`.
    #[getter]
    fn domain(&self) -> (f64, f64, f64) {
        self.core().domain.size.into()
    }

    /// `(nx, ny)`.
    #[getter]
    fn grid(&self) -> (usize, usize) {
        let [nx, ny] = self.core().grid;
        (nx, ny)
    }

    /// The tiles of one domain (the same objects on every access).
    #[getter]
    fn tiles(&self, py: Python<'_>) -> Vec<Py<Tile>> {
        self.tiles.iter().map(|t| t.clone_ref(py)).collect()
    }

    /// Topology events, by increasing height.
    #[getter]
    fn events(&self) -> Vec<TopologyEvent> {
        self.core()
            .events
            .iter()
            .map(|e| TopologyEvent { z: e.z, valence: e.valence, sites: e.sites.clone() })
            .collect()
    }

    /// Heights of the layers the tiles were built from.
    #[getter]
    fn layers(&self) -> Vec<f64> {
        self.core().layers.clone()
    }

    /// Total volume of all placed tiles.
    #[getter]
    fn volume(&self) -> f64 {
        self.core().volume()
    }

    /// Triangles of the tiles of one domain.
    #[getter]
    fn triangle_count(&self) -> u64 {
        self.core().triangle_count()
    }

    /// Whether the tiles fill the domain.
    #[getter]
    fn tiling(&self) -> bool {
        self.tiling
    }

    /// `{"preset", "params"}` of an assembly made by `generate`, else None.
    #[getter]
    fn recipe<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let Some(recipe) = &self.recipe else { return Ok(None) };
        let d = PyDict::new(py);
        d.set_item("preset", &recipe.preset)?;
        let params = PyDict::new(py);
        for (k, v) in &recipe.params {
            params.set_item(k, *v)?;
        }
        d.set_item("params", params)?;
        Ok(Some(d))
    }

    fn __len__(&self) -> usize {
        self.tiles.len()
    }

    fn __repr__(&self) -> String {
        let core = self.core();
        let [w, h, t] = core.domain.size.to_array();
        let source = self.recipe.as_ref().map_or_else(String::new, |r| format!("{:?}, ", r.preset));
        format!(
            "Assembly({source}{} tiles, domain=({w}, {h}, {t}), grid=({}, {}))",
            core.tiles.len(),
            core.grid[0],
            core.grid[1]
        )
    }

    /// Repeat the domain `nx x ny` times; unchanged on error.
    fn set_grid(&self, py: Python<'_>, nx: i64, ny: i64) -> PyResult<()> {
        let [nx, ny] = grid_counts(py, (nx, ny))?;
        let mut state = self.lock();
        let mut next = (*state.core).clone();
        job::guard(py, || next.set_grid(nx, ny))?;
        state.core = Arc::new(next);
        Ok(())
    }

    /// Every placed tile, cell by cell (x fastest), tile by tile within a cell.
    fn instances(&self) -> Vec<Instance> {
        let core = self.core();
        core.instances()
            .iter()
            .map(|i| Instance {
                tile: i.tile,
                cell: (i.cell[0], i.cell[1]),
                translation: i.translation.into(),
                name: core.instance_name(i),
            })
            .collect()
    }

    /// The export name of every instance.
    fn instance_names(&self) -> Vec<String> {
        let core = self.core();
        core.instances().iter().map(|i| core.instance_name(i)).collect()
    }

    /// Every placed tile as `(name, translated tile)`.
    fn placed_tiles(&self, py: Python<'_>) -> PyResult<Vec<(String, Py<Tile>)>> {
        let core = self.core();
        core.instances()
            .iter()
            .map(|i| {
                Ok((core.instance_name(i), Py::new(py, Tile::new(core.clone(), i.tile, i.translation))?))
            })
            .collect()
    }

    /// Congruence classes of the domain's tiles (cached).
    fn shape_classes(&self, py: Python<'_>) -> PyResult<Vec<ShapeClass>> {
        let shapes = self.classes(py)?;
        Ok(shapes
            .classes
            .iter()
            .map(|c| ShapeClass {
                prototype: c.prototype,
                members: c
                    .members
                    .iter()
                    .map(|(tile, map)| ShapeMember {
                        tile: *tile,
                        rotation: map.rotation.transpose().to_cols_array_2d(),
                        translation: map.translation.to_array(),
                        mirror: map.is_mirror(),
                    })
                    .collect(),
            })
            .collect())
    }

    /// The kernel's placement plan: one centred prototype mesh per unique shape (and its
    /// mirror image) and per placed tile the rigid motion onto it, the transform convention
    /// and colours of every host. `clearance > 0`: the tiles are shrunk by that gap, one shrink
    /// per printed shape (`Scene::plan_shrunk`: a class whose members touch different sets of
    /// neighbours gives one prototype per set).
    #[pyo3(signature = (*, clearance = 0.0))]
    fn scene(&self, py: Python<'_>, clearance: f64) -> PyResult<crate::scene::Scene> {
        self.classes(py)?;
        let core = self.core();
        let shapes = self.shapes.get();
        let plan = job::run(py, &Options::default(), move |_| {
            let shapes = shapes.ok_or_else(|| Error::Geometry("shape classes missing".into()))?;
            // One shrink per printed shape, not per tile.
            Scene::plan_shrunk(&core, shapes, clearance)
        })?;
        crate::scene::Scene::new(py, &plan)
    }

    /// For each tile, the index of its class in `shape_classes()`.
    fn shape_of(&self, py: Python<'_>) -> PyResult<Vec<usize>> {
        Ok(self.classes(py)?.class_of.clone())
    }

    /// The validation report (the CLI's `--report` JSON) as a dict.
    fn report<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.classes(py)?;
        let core = self.core();
        let shapes = self.shapes.get();
        let (recipe, tiling, clearance) = (self.recipe.as_ref(), self.tiling, self.clearance);
        let json = job::run(py, &Options::default(), move |_| {
            let shapes = shapes.ok_or_else(|| Error::Geometry("shape classes missing".into()))?;
            let mut report = report::report(&core, shapes, recipe, tiling);
            report.clearance = clearance;
            Ok(report.to_json())
        })?;
        py.import("json")?.call_method1("loads", (json,))
    }

    /// A new assembly (same grid and recipe) whose tiles are shrunk by the printing clearance
    /// `gap` between neighbours (`clearance::shrink_assembly`: one shrink per unique shape, so
    /// congruent tiles stay congruent); not a tiling any more.
    fn shrunk(&self, py: Python<'_>, gap: f64) -> PyResult<Assembly> {
        let core = self.core();
        let next = job::run(py, &Options::default(), move |_| clearance::shrink_assembly(&core, gap))?;
        let mut assembly = Assembly::new(py, next, self.recipe.clone(), self.tiling && gap == 0.0)?;
        assembly.origin = self.origin.clone();
        assembly.clearance = self.clearance + gap;
        Ok(assembly)
    }

    /// Whether the assembly interlocks when the tiles of `fixed` are held (the CLI's
    /// `tessera interlock`), with the GIL released.
    #[pyo3(signature = (*, fixed = None, single = true, progress = None, cancel = None, threads = None))]
    fn interlock<'py>(
        &self,
        py: Python<'py>,
        fixed: Option<Bound<'py, PyAny>>,
        single: bool,
        progress: Option<Bound<'py, PyAny>>,
        cancel: Option<Bound<'py, CancelToken>>,
        threads: Option<i64>,
    ) -> PyResult<Interlock> {
        let fixed = match &fixed {
            None => Fixed::Ring,
            Some(f) => fixed_from_py(py, f)?,
        };
        let options = Options::new(py, progress, cancel.as_ref(), threads)?;
        let core = self.core();
        let analysis_options = interlock::Options { fixed, single };
        let analysis =
            job::run(py, &options, move |control| interlock::analyse(&core, &analysis_options, control))?;
        Ok(Interlock(analysis))
    }

    /// The wall thickness of every tile of the domain (`core::analysis::thickness`): a dict per
    /// tile with `min` (smallest over the triangles' centroids, usually at an acute rim),
    /// `at` (where), `p01` (the thickness below which 1 % of the surface lies: thin walls and
    /// bars), `median`, in domain units, and `escaped` (rays that left through no triangle:
    /// 0 for a closed tile); the GIL released.
    #[pyo3(signature = (*, progress = None, cancel = None, threads = None))]
    fn wall_thickness<'py>(
        &self,
        py: Python<'py>,
        progress: Option<Bound<'py, PyAny>>,
        cancel: Option<Bound<'py, CancelToken>>,
        threads: Option<i64>,
    ) -> PyResult<Vec<Bound<'py, PyDict>>> {
        let options = Options::new(py, progress, cancel.as_ref(), threads)?;
        let core = self.core();
        let result = job::run(py, &options, move |control| {
            tessera_core::analysis::thickness::assembly_wall_thickness(&core, control)
        })?;
        result
            .iter()
            .map(|t| {
                let d = PyDict::new(py);
                d.set_item("min", t.min)?;
                d.set_item("at", t.at.to_array())?;
                d.set_item("p01", t.p01)?;
                d.set_item("median", t.median)?;
                d.set_item("escaped", t.escaped)?;
                Ok(d)
            })
            .collect()
    }

    /// The assembly mapped onto a curved shell, `z` along the outward normal, centred on the
    /// surface: `spec` is `"KIND:key=value,..."` as the CLI's `--shell` (`"cylinder:radius=3,
    /// turn=full"`, `"sphere:radius=5,angle=60"`, `"saddle:a=4,b=4"`, `"torus:R=4,r=1.5"`), or
    /// the kind alone with the keys as keyword arguments (`shell("sphere", radius=5,
    /// angle=60)`; angles in degrees). A host surface is `shell("surface", vertices=V,
    /// triangles=F, uvs=UV, thickness=T, closed="x")`: points (n, 3), triangles (m, 3)
    /// counter-clockwise seen from the side `z` points to, and their UV corners (3 m, 2), or
    /// UV points (k, 2) with `uv_triangles=` (m, 3); `name=` names it in messages; or
    /// `"surface:file=PATH.obj"` (an OBJ with a UV map). Raises ShellError naming the key at
    /// fault and what fits.
    #[pyo3(signature = (spec, *, progress = None, cancel = None, threads = None, **keys))]
    fn shell<'py>(
        &self,
        py: Python<'py>,
        spec: &str,
        progress: Option<Bound<'py, PyAny>>,
        cancel: Option<Bound<'py, CancelToken>>,
        threads: Option<i64>,
        keys: Option<Bound<'py, PyDict>>,
    ) -> PyResult<crate::shell::Shell> {
        let mut text = spec.to_string();
        let mesh = match &keys {
            Some(keys) if keys.contains("vertices")? => Some(surface_from_py(py, keys)?),
            _ => None,
        };
        if let Some(keys) = keys.filter(|k| !k.is_empty()) {
            let mut items = Vec::new();
            for (key, value) in keys.iter() {
                let key: String = key.extract()?;
                let value = value.str()?.to_string();
                items.push(format!("{key}={value}"));
            }
            text.push(if text.contains(':') { ',' } else { ':' });
            text.push_str(&items.join(","));
        }
        let shell = tessera_core::shell::Shell::parse_with(&text, mesh).map_err(|e| error::to_py(py, e))?;
        let options = Options::new(py, progress, cancel.as_ref(), threads)?;
        let core = self.core();
        let mapped =
            job::run(py, &options, move |control| tessera_core::shell::map_assembly(&core, &shell, control))?;
        Ok(crate::shell::Shell::new(mapped, self.origin.clone()))
    }

    /// Every placed tile's surface split into patches for a finite element model, with the
    /// tiles of `fixed` marked (`tessera_core::analysis::surfaces`): per block a dict `name`,
    /// `fixed`, `vertices` (n, 3), `triangles` (m, 3), `patch` (m,) and `patches` (list of
    /// `partners` (block indices), `top`, `area`, `centroid`, `normal`).
    #[pyo3(signature = (*, fixed = None))]
    fn surfaces<'py>(
        &self,
        py: Python<'py>,
        fixed: Option<Bound<'py, PyAny>>,
    ) -> PyResult<Py<pyo3::types::PyList>> {
        let fixed = match &fixed {
            None => Fixed::Ring,
            Some(f) => fixed_from_py(py, f)?,
        };
        let core = self.core();
        let surfaces = py
            .allow_threads(|| {
                tessera_core::analysis::blocks::Blocks::from_assembly(&core).and_then(|b| b.surfaces(&fixed))
            })
            .map_err(|e| error::to_py(py, e))?;
        crate::equilibrium::surfaces_to_py(py, surfaces)
    }

    /// Rigid-block equilibrium with friction (the CLI's `tessera equilibrium`), with the GIL
    /// released: does the assembly stand under its weight (`density` x volume x `gravity`)
    /// and the live load (`loads`: `(tile, (fx, fy, fz))` or `(tile, force, (x, y, z))`;
    /// `pressures`: `{tile: p}` on its free upward faces; `lateral`: a horizontal
    /// acceleration as a fraction of g, `ax` or `(ax, ay)`), with friction coefficient
    /// `friction` and the `fixed` tiles held, and by what factor can the live load grow?
    #[pyo3(signature = (*, fixed = None, friction = 0.6, density = 1.0, gravity = None, loads = None,
                        pressures = None, lateral = None, strength = None, progress = None, cancel = None,
                        threads = None))]
    #[allow(clippy::too_many_arguments)]
    fn equilibrium<'py>(
        &self,
        py: Python<'py>,
        fixed: Option<Bound<'py, PyAny>>,
        friction: f64,
        density: f64,
        gravity: Option<Bound<'py, PyAny>>,
        loads: Option<Bound<'py, PyAny>>,
        pressures: Option<Bound<'py, PyAny>>,
        lateral: Option<Bound<'py, PyAny>>,
        strength: Option<f64>,
        progress: Option<Bound<'py, PyAny>>,
        cancel: Option<Bound<'py, CancelToken>>,
        threads: Option<i64>,
    ) -> PyResult<crate::equilibrium::Equilibrium> {
        let analysis_options = crate::equilibrium::options_from_py(
            py, fixed, friction, density, gravity, loads, pressures, lateral, strength,
        )?;
        let options = Options::new(py, progress, cancel.as_ref(), threads)?;
        let core = self.core();
        let analysis = job::run(py, &options, move |control| {
            tessera_core::analysis::equilibrium::analyse(&core, &analysis_options, control)
        })?;
        Ok(crate::equilibrium::Equilibrium(analysis))
    }

    /// Write every placed tile to `path` (format by extension), atomically; USD paths
    /// (`.usda`, `.usdc`) get one prototype per unique shape, instanced as `usd_layout` says.
    #[pyo3(signature = (path, *, clearance = None, usd_layout = None, units = None))]
    fn export(
        &self,
        py: Python<'_>,
        path: PathBuf,
        clearance: Option<f64>,
        usd_layout: Option<&str>,
        units: Option<&str>,
    ) -> PyResult<()> {
        let options =
            export_options(py, &path, clearance, usd_layout, units, self.origin.clone(), self.clearance)?;
        let core = self.core();
        job::run(py, &Options::default(), move |_| export::export(&path, &core, &options))
    }
}

/// The export options of Python's `export(path, clearance=, usd_layout=, units=)`, checked
/// against `path` before any work (`Assembly.export`, `Shell.export`).
pub fn export_options(
    py: Python<'_>,
    path: &std::path::Path,
    clearance: Option<f64>,
    usd_layout: Option<&str>,
    units: Option<&str>,
    origin: Origin,
    shrunk_by: f64,
) -> PyResult<ExportOptions> {
    let to_py = |e| error::to_py(py, e);
    let options = ExportOptions {
        clearance: clearance.unwrap_or(0.0),
        usd_layout: usd_layout.map(Layout::from_name).transpose().map_err(to_py)?,
        units: units.map(Units::from_name).transpose().map_err(to_py)?,
        origin,
        shrunk_by,
    };
    options.check(path).map_err(to_py)?;
    Ok(options)
}

/// Grid counts from Python integers: a negative count cannot be one (named as given); the
/// kernel checks the rest (zero counts, the budget).
pub fn grid_counts(py: Python<'_>, (nx, ny): (i64, i64)) -> PyResult<[usize; 2]> {
    let (Ok(gx), Ok(gy)) = (usize::try_from(nx), usize::try_from(ny)) else {
        return Err(error::input(py, format!("grid ({nx}, {ny}): both counts must be at least 1")));
    };
    check_grid([gx, gy]).map_err(|e| error::to_py(py, e))?;
    Ok([gx, gy])
}

/// One tile: a closed, outward-oriented triangle mesh in unwrapped coordinates.
#[pyclass(name = "Tile", module = "tessera", frozen)]
pub struct Tile {
    assembly: Arc<CoreAssembly>,
    index: usize,
    translation: DVec3,
    vertices: GILOnceCell<Py<PyArray2<f64>>>,
    triangles: GILOnceCell<Py<PyArray2<u32>>>,
    neighbors: GILOnceCell<Py<PyArray2<i64>>>,
}

impl Tile {
    fn new(assembly: Arc<CoreAssembly>, index: usize, translation: DVec3) -> Self {
        Tile {
            assembly,
            index,
            translation,
            vertices: GILOnceCell::new(),
            triangles: GILOnceCell::new(),
            neighbors: GILOnceCell::new(),
        }
    }

    fn core(&self) -> &CoreTile {
        &self.assembly.tiles[self.index]
    }
}

/// The read-only (m, 4) int64 `[id, dx, dy, dz]` rows of `neighbors` (`id` BOTTOM / TOP for
/// the caps), as `Tile.neighbors` and `Prototype.neighbors` give them.
pub fn neighbor_array(py: Python<'_>, neighbors: &[Neighbor]) -> PyResult<Py<PyArray2<i64>>> {
    let flat: Vec<i64> = neighbors
        .iter()
        .flat_map(|nb| match *nb {
            Neighbor::Tile { id, offset: [dx, dy, dz] } => {
                [id as i64, i64::from(dx), i64::from(dy), i64::from(dz)]
            }
            Neighbor::Bottom => [BOTTOM, 0, 0, 0],
            Neighbor::Top => [TOP, 0, 0, 0],
        })
        .collect();
    frozen_array(py, neighbors.len(), 4, flat)
}

/// A read-only (n, k) numpy array owning `flat`.
pub fn frozen_array<T: numpy::Element>(
    py: Python<'_>,
    rows: usize,
    cols: usize,
    flat: Vec<T>,
) -> PyResult<Py<PyArray2<T>>> {
    let array = Array2::from_shape_vec((rows, cols), flat)
        .map_err(|e| error::input(py, format!("array shape: {e}")))?
        .into_pyarray(py);
    let kwargs = PyDict::new(py);
    kwargs.set_item("write", false)?;
    array.call_method("setflags", (), Some(&kwargs))?;
    Ok(array.unbind())
}

#[pymethods]
impl Tile {
    /// Index of the tile in its domain.
    #[getter]
    fn index(&self) -> usize {
        self.index
    }

    /// (n, 3) float64 vertex positions.
    #[getter]
    fn vertices<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let array = self.vertices.get_or_try_init(py, || {
            let v = &self.core().vertices;
            let flat: Vec<f64> = v.iter().flat_map(|&p| (p + self.translation).to_array()).collect();
            frozen_array(py, v.len(), 3, flat)
        })?;
        Ok(array.bind(py).clone())
    }

    /// (m, 3) uint32 vertex indices, counter-clockwise seen from outside.
    #[getter]
    fn triangles<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<u32>>> {
        let array = self.triangles.get_or_try_init(py, || {
            let t = &self.core().triangles;
            frozen_array(py, t.len(), 3, t.iter().flatten().copied().collect())
        })?;
        Ok(array.bind(py).clone())
    }

    /// (m, 4) int64 `[id, dx, dy, dz]` per triangle; id BOTTOM (-1) / TOP (-2) for the caps.
    #[getter]
    fn neighbors<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<i64>>> {
        let array = self.neighbors.get_or_try_init(py, || neighbor_array(py, &self.core().neighbors))?;
        Ok(array.bind(py).clone())
    }

    /// Signed volume.
    #[getter]
    fn volume(&self) -> f64 {
        self.core().volume()
    }

    /// Surface area.
    #[getter]
    fn area(&self) -> f64 {
        self.core().area()
    }

    /// Centroid of the solid.
    #[getter]
    fn centroid(&self) -> (f64, f64, f64) {
        (self.core().centroid() + self.translation).into()
    }

    /// Axis-aligned `(min, max)`.
    #[getter]
    fn bounds(&self) -> ((f64, f64, f64), (f64, f64, f64)) {
        let (lo, hi) = self.core().bounds();
        ((lo + self.translation).into(), (hi + self.translation).into())
    }

    /// Closedness, manifoldness, orientation and volume of the mesh.
    fn check(&self, py: Python<'_>) -> PyResult<MeshCheck> {
        let tile = self.core();
        job::guard(py, || Ok(MeshCheck(py.allow_threads(|| tile.check()))))
    }

    fn __repr__(&self) -> String {
        let t = self.core();
        format!("Tile({}, {} vertices, {} triangles)", self.index, t.vertices.len(), t.triangles.len())
    }
}

/// The invariants of one tile mesh.
#[pyclass(name = "MeshCheck", module = "tessera", frozen)]
pub struct MeshCheck(CoreCheck);

#[pymethods]
impl MeshCheck {
    /// Every edge used by exactly two triangles, once in each direction.
    #[getter]
    fn closed(&self) -> bool {
        self.0.closed
    }

    /// Closed, and the triangles around every vertex form one disc.
    #[getter]
    fn manifold(&self) -> bool {
        self.0.manifold
    }

    /// Positive signed volume.
    #[getter]
    fn outward(&self) -> bool {
        self.0.outward
    }

    /// Signed volume.
    #[getter]
    fn volume(&self) -> f64 {
        self.0.volume
    }

    /// Surface area.
    #[getter]
    fn area(&self) -> f64 {
        self.0.area
    }

    /// Connected components.
    #[getter]
    fn components(&self) -> usize {
        self.0.components
    }

    /// Closed, manifold, outward, one component.
    #[getter]
    fn valid(&self) -> bool {
        self.0.closed && self.0.manifold && self.0.outward && self.0.components == 1
    }

    /// The fields as a dict.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("closed", self.0.closed)?;
        d.set_item("manifold", self.0.manifold)?;
        d.set_item("outward", self.0.outward)?;
        d.set_item("volume", self.0.volume)?;
        d.set_item("area", self.0.area)?;
        d.set_item("components", self.0.components)?;
        Ok(d)
    }

    fn __repr__(&self) -> String {
        let c = &self.0;
        format!(
            "MeshCheck(closed={}, manifold={}, outward={}, volume={}, components={})",
            py_bool(c.closed),
            py_bool(c.manifold),
            py_bool(c.outward),
            c.volume,
            c.components
        )
    }
}

fn py_bool(b: bool) -> &'static str {
    if b {
        "True"
    } else {
        "False"
    }
}

/// One placed tile of the grid.
#[pyclass(name = "Instance", module = "tessera", frozen, get_all)]
pub struct Instance {
    /// Index into `Assembly.tiles`.
    tile: usize,
    /// Grid cell `(gx, gy)`.
    cell: (usize, usize),
    /// `(gx W, gy H, 0)`.
    translation: (f64, f64, f64),
    /// The export name.
    name: String,
}

#[pymethods]
impl Instance {
    fn __repr__(&self) -> String {
        format!("Instance({:?}, tile={}, cell={:?})", self.name, self.tile, self.cell)
    }
}

/// A member of a congruence class: `p = rotation @ p_prototype + translation`.
#[pyclass(name = "ShapeMember", module = "tessera", frozen)]
pub struct ShapeMember {
    tile: usize,
    /// Row-major rows.
    rotation: [[f64; 3]; 3],
    translation: [f64; 3],
    mirror: bool,
}

#[pymethods]
impl ShapeMember {
    /// The member tile.
    #[getter]
    fn tile(&self) -> usize {
        self.tile
    }

    /// (3, 3) orthogonal matrix, row-major.
    #[getter]
    fn rotation<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        Array2::from_shape_fn((3, 3), |(i, j)| self.rotation[i][j]).into_pyarray(py)
    }

    /// (3,) translation applied after the rotation.
    #[getter]
    fn translation<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        Array1::from_vec(self.translation.to_vec()).into_pyarray(py)
    }

    /// Whether the map reverses orientation.
    #[getter]
    fn mirror(&self) -> bool {
        self.mirror
    }

    /// (4, 4) homogeneous matrix, row-major, acting on column vectors.
    #[getter]
    fn matrix<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        Array2::from_shape_fn((4, 4), |(i, j)| match (i, j) {
            (3, 3) => 1.0,
            (3, _) => 0.0,
            (_, 3) => self.translation[i],
            _ => self.rotation[i][j],
        })
        .into_pyarray(py)
    }

    fn __repr__(&self) -> String {
        format!("ShapeMember(tile={}, mirror={})", self.tile, py_bool(self.mirror))
    }
}

/// Tiles congruent to one prototype (mirror images included).
#[pyclass(name = "ShapeClass", module = "tessera", frozen)]
pub struct ShapeClass {
    prototype: usize,
    members: Vec<ShapeMember>,
}

#[pymethods]
impl ShapeClass {
    /// Index of the prototype tile.
    #[getter]
    fn prototype(&self) -> usize {
        self.prototype
    }

    /// Every member, the prototype first.
    #[getter]
    fn members<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let members = self.members.iter().map(|m| ShapeMember {
            tile: m.tile,
            rotation: m.rotation,
            translation: m.translation,
            mirror: m.mirror,
        });
        PyList::new(py, members)
    }

    fn __repr__(&self) -> String {
        format!("ShapeClass(prototype={}, {} members)", self.prototype, self.members.len())
    }
}

/// A height where the Delaunay structure changes.
#[pyclass(name = "TopologyEvent", module = "tessera", frozen, get_all)]
pub struct TopologyEvent {
    /// Height of the event layer.
    z: f64,
    /// Valence of the Voronoi vertex there.
    valence: usize,
    /// The co-circular sites.
    sites: Vec<usize>,
}

#[pymethods]
impl TopologyEvent {
    fn __repr__(&self) -> String {
        format!("TopologyEvent(z={}, valence={}, sites={:?})", self.z, self.valence, self.sites)
    }
}

/// The host surface of `Assembly.shell("surface", vertices=, triangles=, uvs=[, uv_triangles=]
/// [, name=])`; those keys are taken out of `keys`.
fn surface_from_py(
    py: Python<'_>,
    keys: &Bound<'_, PyDict>,
) -> PyResult<std::sync::Arc<tessera_core::shell::UvSurface>> {
    use glam::DVec2;
    use numpy::{AllowTypeChange, PyArrayLike2};
    use tessera_core::shell::UvSurface;
    let bad = |key: &str, reason: String| {
        error::to_py(py, tessera_core::Error::Shell { kind: "surface".into(), key: key.into(), reason })
    };
    let take = |key: &str| -> PyResult<Option<Bound<'_, PyAny>>> {
        let value = keys.get_item(key)?;
        if value.is_some() {
            keys.del_item(key)?;
        }
        Ok(value)
    };
    let floats = |key: &str, value: &Bound<'_, PyAny>, cols: usize| -> PyResult<Vec<f64>> {
        let array: PyArrayLike2<'_, f64, AllowTypeChange> = value
            .extract()
            .map_err(|e| bad(key, format!("not an (n, {cols}) array of numbers: {}", e.value(py))))?;
        let view = array.as_array();
        if view.ncols() != cols {
            return Err(bad(key, format!("has shape {:?}; expected (n, {cols})", view.shape())));
        }
        Ok(view.iter().copied().collect())
    };
    let indices = |key: &str, value: &Bound<'_, PyAny>| -> PyResult<Vec<[u32; 3]>> {
        let array: PyArrayLike2<'_, i64, AllowTypeChange> = value
            .extract()
            .map_err(|e| bad(key, format!("not an (m, 3) array of indices: {}", e.value(py))))?;
        let view = array.as_array();
        if view.ncols() != 3 {
            return Err(bad(key, format!("has shape {:?}; expected (m, 3)", view.shape())));
        }
        view.rows()
            .into_iter()
            .map(|r| {
                let mut t = [0u32; 3];
                for c in 0..3 {
                    t[c] = u32::try_from(r[c])
                        .map_err(|_| bad(key, format!("index {} is out of range", r[c])))?;
                }
                Ok(t)
            })
            .collect()
    };
    let required = |key: &str| -> PyResult<Bound<'_, PyAny>> {
        take(key)?.ok_or_else(|| bad(key, "missing: a host surface needs vertices, triangles and uvs".into()))
    };
    let vertices = required("vertices")?;
    let triangles = required("triangles")?;
    let uvs = required("uvs")?;
    let uv_triangles = take("uv_triangles")?;
    let name: String = match take("name")? {
        Some(n) => n.extract()?,
        None => "mesh".into(),
    };
    let positions: Vec<DVec3> =
        floats("vertices", &vertices, 3)?.chunks(3).map(|c| DVec3::new(c[0], c[1], c[2])).collect();
    let triangles = indices("triangles", &triangles)?;
    let uv_points: Vec<DVec2> = floats("uvs", &uvs, 2)?.chunks(2).map(|c| DVec2::new(c[0], c[1])).collect();
    let surface = match uv_triangles {
        Some(t) => UvSurface::new(positions, triangles, uv_points, indices("uv_triangles", &t)?, name),
        None => UvSurface::from_corner_uvs(positions, triangles, &uv_points, name),
    }
    .map_err(|e| error::to_py(py, e))?;
    Ok(std::sync::Arc::new(surface))
}
