//! `tessera.Shell`: an assembly mapped onto a curved shell (`Assembly.shell`), its mapped
//! tiles as numpy arrays, its report, its placement plan, the analyses and the exporters.

use std::path::PathBuf;
use std::sync::Arc;

use pyo3::prelude::*;
use tessera_core::analysis::blocks::Blocks as CoreBlocks;
use tessera_core::analysis::interlock::{self, Fixed};
use tessera_core::export;
use tessera_core::export::usd::Origin;
use tessera_core::shell::ShellAssembly;

use crate::assembly::{export_options, frozen_array};
use crate::equilibrium::Blocks;
use crate::error;
use crate::interlock::{fixed_from_py, Interlock};
use crate::job::{self, CancelToken, Options};

/// An assembly mapped onto a shell: one closed mesh per placed tile, `z` along the outward
/// normal of the base surface. Made by `Assembly.shell(spec)`.
#[pyclass(name = "Shell", module = "tessera", frozen)]
pub struct Shell {
    pub(crate) core: Arc<ShellAssembly>,
    origin: Origin,
}

impl Shell {
    pub fn new(core: ShellAssembly, origin: Origin) -> Shell {
        Shell { core: Arc::new(core), origin }
    }
}

#[pymethods]
impl Shell {
    /// The spec, as `Assembly.shell` reads it (`"sphere:radius=5,angle=60"`).
    #[getter]
    fn spec(&self) -> String {
        self.core.shell.to_string()
    }

    /// The surface kind: `"cylinder"`, `"sphere"`, `"saddle"` or `"torus"`.
    #[getter]
    fn kind(&self) -> &'static str {
        self.core.shell.kind.name()
    }

    /// Largest distance of a mesh point from the mapped exact tile.
    #[getter]
    fn tolerance(&self) -> f64 {
        self.core.map.tolerance
    }

    /// Per grid axis `(x, y)`: whether the grid closes on itself across a seam.
    #[getter]
    fn closed(&self) -> (bool, bool) {
        (self.core.map.closed[0], self.core.map.closed[1])
    }

    /// `(nx, ny)` of the flat assembly.
    #[getter]
    fn grid(&self) -> (usize, usize) {
        (self.core.grid[0], self.core.grid[1])
    }

    /// Names of the mapped tiles (`tile_<i>_<gx>_<gy>`, as the flat assembly's instances).
    #[getter]
    fn names(&self) -> Vec<String> {
        self.core.names.clone()
    }

    /// Per mapped tile, `(tile index in the domain, (gx, gy))`.
    #[getter]
    fn cells(&self) -> Vec<(usize, (usize, usize))> {
        self.core.instances.iter().map(|i| (i.tile, (i.cell[0], i.cell[1]))).collect()
    }

    /// Total volume of the mapped tiles.
    #[getter]
    fn volume(&self) -> f64 {
        self.core.volume()
    }

    /// Triangles of all mapped tiles.
    #[getter]
    fn triangle_count(&self) -> u64 {
        self.core.triangle_count()
    }

    fn __len__(&self) -> usize {
        self.core.tiles.len()
    }

    /// Mapped tile `index` (or named) as read-only `(vertices (n, 3) float64, triangles
    /// (m, 3) uint32)`, counter-clockwise seen from outside.
    fn mesh<'py>(&self, py: Python<'py>, index: Bound<'py, PyAny>) -> PyResult<(PyObject, PyObject)> {
        let i = match index.extract::<usize>() {
            Ok(i) if i < self.core.tiles.len() => i,
            Ok(i) => {
                return Err(error::input(
                    py,
                    format!("tile {i} is past the {} mapped tiles", self.core.tiles.len()),
                ))
            }
            Err(_) => {
                let name: String = index.extract()?;
                self.core.names.iter().position(|n| *n == name).ok_or_else(|| {
                    error::to_py(
                        py,
                        tessera_core::Error::UnknownTile {
                            name,
                            example: self.core.names.first().cloned().unwrap_or_default(),
                            count: self.core.names.len(),
                        },
                    )
                })?
            }
        };
        let tile = &self.core.tiles[i];
        let vertices = frozen_array(
            py,
            tile.vertices.len(),
            3,
            tile.vertices.iter().flat_map(|v| v.to_array()).collect(),
        )?;
        let triangles =
            frozen_array(py, tile.triangles.len(), 3, tile.triangles.iter().flatten().copied().collect())?;
        Ok((vertices.into_any(), triangles.into_any()))
    }

    /// The checks of the mapped tiles (the `shell` entry of the CLI's report) as a dict.
    fn report<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let core = self.core.clone();
        let json = job::run(py, &Options::default(), move |_| Ok(core.report().to_json()))?;
        py.import("json")?.call_method1("loads", (json,))
    }

    /// The placement plan: one centred prototype per unique mapped shape (rows the shell
    /// repeats share one) and per mapped tile the rigid motion onto it.
    fn scene(&self, py: Python<'_>) -> PyResult<crate::scene::Scene> {
        let core = self.core.clone();
        let plan = job::run(py, &Options::default(), move |_| core.scene())?;
        crate::scene::Scene::new(py, &plan)
    }

    /// The mapped tiles as blocks for the analyses (`interlock`, `equilibrium`, `surfaces`);
    /// frames `"ring"` (none along a closed seam), `"boundary"`, `"rim"` (where the shell
    /// stands) or names.
    fn blocks(&self, py: Python<'_>) -> PyResult<Blocks> {
        let core = self.core.clone();
        let blocks = job::run(py, &Options::default(), move |_| CoreBlocks::from_shell(&core))?;
        Ok(Blocks(Arc::new(blocks)))
    }

    /// Whether the mapped tiles interlock with `fixed` held (default `"rim"`).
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
            None => Fixed::Rim,
            Some(f) => fixed_from_py(py, f)?,
        };
        let options = Options::new(py, progress, cancel.as_ref(), threads)?;
        let core = self.core.clone();
        let analysis_options = interlock::Options { fixed, single };
        let analysis = job::run(py, &options, move |control| {
            let blocks = CoreBlocks::from_shell(&core)?;
            interlock::analyse_blocks(&blocks, &analysis_options, control)
        })?;
        Ok(Interlock(analysis))
    }

    /// Write every mapped tile to `path` (format by extension), atomically; USD paths get
    /// one prototype per unique mapped shape, instanced as `usd_layout` says.
    #[pyo3(signature = (path, *, clearance = None, usd_layout = None, units = None))]
    fn export(
        &self,
        py: Python<'_>,
        path: PathBuf,
        clearance: Option<f64>,
        usd_layout: Option<&str>,
        units: Option<&str>,
    ) -> PyResult<()> {
        let options = export_options(py, &path, clearance, usd_layout, units, self.origin.clone(), 0.0)?;
        let core = self.core.clone();
        job::run(py, &Options::default(), move |_| export::export_shell(&path, &core, &options))
    }

    fn __repr__(&self) -> String {
        format!(
            "Shell({:?}, {} tiles, {} triangles)",
            self.core.shell.to_string(),
            self.core.tiles.len(),
            self.core.triangle_count()
        )
    }
}
