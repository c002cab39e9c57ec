//! `tessera.Equilibrium` (the kernel's rigid-block equilibrium,
//! `tessera_core::analysis::equilibrium`), `tessera.Blocks` (a user's meshes as blocks) and
//! the arguments both analyses share.

use glam::DVec3;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use tessera_core::analysis::blocks::Blocks as CoreBlocks;
use tessera_core::analysis::equilibrium::{self, Equilibrium as CoreEquilibrium, Load, LoadFactor, Pressure};
use tessera_core::analysis::interlock::{self, Fixed};
use tessera_core::analysis::surfaces::Surface;

use crate::assembly::frozen_array;
use crate::error;
use crate::interlock::{fixed_from_py, motion, Interlock, Motion};
use crate::job::{self, CancelToken, Options as JobOptions};

fn tuple(v: DVec3) -> (f64, f64, f64) {
    v.into()
}

/// The verdict of an equilibrium analysis and its evidence.
#[pyclass(name = "Equilibrium", module = "tessera", frozen)]
pub struct Equilibrium(pub CoreEquilibrium);

#[pymethods]
impl Equilibrium {
    /// Whether a compressive, friction-admissible force state carries weight + loads.
    #[getter]
    fn stands(&self) -> bool {
        self.0.stands
    }

    /// The largest factor on the live load that still stands, or None (see
    /// `load_factor_kind`).
    #[getter]
    fn load_factor(&self) -> Option<f64> {
        self.0.load_factor
    }

    /// `"finite"`, `"unbounded"` (carried at any size by rigid blocks), `"no_load"` or
    /// `"fails_under_weight"`.
    #[getter]
    fn load_factor_kind(&self) -> &'static str {
        match self.0.load_factor_kind {
            LoadFactor::Finite => "finite",
            LoadFactor::Unbounded => "unbounded",
            LoadFactor::NoLoad => "no_load",
            LoadFactor::FailsUnderWeight => "fails_under_weight",
        }
    }

    /// Which state `contacts` shows: `"self-weight and loads"`, `"limit"` or `"none"`.
    #[getter]
    fn state(&self) -> String {
        self.0.state.clone()
    }

    /// Names of the fixed blocks.
    #[getter]
    fn fixed(&self) -> Vec<String> {
        self.0.fixed.clone()
    }

    /// Names of the free blocks.
    #[getter]
    fn free(&self) -> Vec<String> {
        self.0.free.clone()
    }

    /// Total weight of the free blocks.
    #[getter]
    fn weight(&self) -> f64 {
        self.0.weight
    }

    /// Per free block (in `free` order), the largest friction use of its contacts.
    #[getter]
    fn utilisation(&self) -> Vec<f64> {
        self.0.utilisation.clone()
    }

    /// The length unit `ℓ`: the largest block's bounding-box diagonal.
    #[getter]
    fn length_unit(&self) -> f64 {
        self.0.length_unit
    }

    /// Forces on every contact polygon with a free block: dicts with `a`, `b`, `normal`,
    /// `centre`, `force` (from a onto b), `normal_force`, `shear_force`, `pressure_centre`,
    /// `eccentricity`, `friction_use`, `area`, `strength_use`.
    #[getter]
    fn contacts<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        self.0
            .contacts
            .iter()
            .map(|c| {
                let d = PyDict::new(py);
                d.set_item("a", &c.a)?;
                d.set_item("b", &c.b)?;
                d.set_item("normal", tuple(c.normal))?;
                d.set_item("centre", tuple(c.centre))?;
                d.set_item("force", tuple(c.force))?;
                d.set_item("normal_force", c.normal_force)?;
                d.set_item("shear_force", c.shear_force)?;
                d.set_item("pressure_centre", tuple(c.pressure_centre))?;
                d.set_item("eccentricity", c.eccentricity)?;
                d.set_item("friction_use", c.friction_use)?;
                d.set_item("area", c.area)?;
                d.set_item("strength_use", c.strength_use)?;
                Ok(d)
            })
            .collect()
    }

    /// The failure or collapse mechanism: the blocks that move (twists about their
    /// centroids, largest component 1), empty when there is none.
    #[getter]
    fn mechanism(&self) -> Vec<Motion> {
        self.0.mechanism.iter().cloned().map(motion).collect()
    }

    /// The solves: dicts with `problem`, `status`, `iterations`, `seconds`, `unknowns`.
    #[getter]
    fn solver<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        self.0
            .solver
            .iter()
            .map(|s| {
                let d = PyDict::new(py);
                d.set_item("problem", &s.problem)?;
                d.set_item("status", &s.status)?;
                d.set_item("iterations", s.iterations)?;
                d.set_item("seconds", s.seconds)?;
                d.set_item("unknowns", s.unknowns)?;
                Ok(d)
            })
            .collect()
    }

    /// The analysis as JSON (the CLI's `tessera equilibrium --report`).
    fn to_json(&self) -> String {
        self.0.to_json()
    }

    /// A few lines for a terminal.
    fn summary(&self) -> String {
        self.0.summary()
    }

    fn __repr__(&self) -> String {
        format!(
            "Equilibrium(stands={}, load_factor={:?}, free={}, contacts={})",
            if self.0.stands { "True" } else { "False" },
            self.0.load_factor,
            self.0.free.len(),
            self.0.contacts.len()
        )
    }
}

/// Three numbers from any sequence (tuple, list, numpy array, mathutils.Vector...).
fn vector(py: Python<'_>, value: &Bound<'_, PyAny>, what: &str) -> PyResult<DVec3> {
    let bad = || error::input(py, format!("{what} must be three numbers (x, y, z)"));
    let v: Vec<f64> = value.extract().map_err(|_| bad())?;
    match v.as_slice() {
        [x, y, z] => Ok(DVec3::new(*x, *y, *z)),
        _ => Err(bad()),
    }
}

/// The arguments of `equilibrium(...)`, read from Python values.
#[allow(clippy::too_many_arguments)]
pub fn options_from_py(
    py: Python<'_>,
    fixed: Option<Bound<'_, PyAny>>,
    friction: f64,
    density: f64,
    gravity: Option<Bound<'_, PyAny>>,
    loads: Option<Bound<'_, PyAny>>,
    pressures: Option<Bound<'_, PyAny>>,
    lateral: Option<Bound<'_, PyAny>>,
    strength: Option<f64>,
) -> PyResult<equilibrium::Options> {
    let fixed = match &fixed {
        None => Fixed::Ring,
        Some(f) => fixed_from_py(py, f)?,
    };
    let gravity = match &gravity {
        None => equilibrium::Options::default().gravity,
        Some(g) => vector(py, g, "gravity")?,
    };
    let mut load_list = Vec::new();
    if let Some(loads) = &loads {
        for item in loads
            .try_iter()
            .map_err(|_| error::input(py, "loads must be a list of (tile, force[, point])".into()))?
        {
            let item = item?;
            let parts: Vec<Bound<'_, PyAny>> = item.extract().map_err(|_| {
                error::input(py, "each load is (tile, (fx, fy, fz)) or (tile, force, (x, y, z))".into())
            })?;
            if !(2..=3).contains(&parts.len()) {
                return Err(error::input(
                    py,
                    format!("a load has {} parts: expected (tile, force[, point])", parts.len()),
                ));
            }
            let tile: String = parts[0]
                .extract()
                .map_err(|_| error::input(py, "a load's tile must be a name (str)".into()))?;
            let force = vector(py, &parts[1], &format!("the force of the load on {tile}"))?;
            let point = match parts.get(2) {
                Some(p) if !p.is_none() => Some(vector(py, p, &format!("the point of the load on {tile}"))?),
                _ => None,
            };
            load_list.push(Load { tile, force, point });
        }
    }
    let mut pressure_list = Vec::new();
    if let Some(pressures) = &pressures {
        let pairs: Vec<(String, f64)> = if let Ok(map) = pressures.downcast::<PyDict>() {
            map.iter().map(|(k, v)| Ok((k.extract()?, v.extract()?))).collect::<PyResult<_>>()
        } else {
            pressures.extract()
        }
        .map_err(|_| {
            error::input(py, "pressures must be {tile: pressure} or a list of (tile, pressure)".into())
        })?;
        pressure_list = pairs.into_iter().map(|(tile, pressure)| Pressure { tile, pressure }).collect();
    }
    let lateral = match &lateral {
        None => [0.0, 0.0],
        Some(a) => {
            if let Ok(x) = a.extract::<f64>() {
                [x, 0.0]
            } else {
                let (x, y): (f64, f64) = a.extract().map_err(|_| {
                    error::input(py, "lateral must be a number or (ax, ay), fractions of g".into())
                })?;
                [x, y]
            }
        }
    };
    Ok(equilibrium::Options {
        fixed,
        friction,
        density,
        gravity,
        loads: load_list,
        pressures: pressure_list,
        lateral,
        strength,
    })
}

/// Block surfaces split into patches (`tessera_core::analysis::surfaces`) as a list of dicts
/// with numpy arrays: what `tessera.fem` meshes.
pub fn surfaces_to_py(py: Python<'_>, surfaces: Vec<Surface>) -> PyResult<Py<PyList>> {
    let out = PyList::empty(py);
    for s in surfaces {
        let d = PyDict::new(py);
        d.set_item("name", &s.name)?;
        d.set_item("fixed", s.fixed)?;
        let n = s.vertices.len();
        let flat: Vec<f64> = s.vertices.iter().flat_map(|v| v.to_array()).collect();
        d.set_item("vertices", frozen_array(py, n, 3, flat)?)?;
        let m = s.triangles.len();
        d.set_item("triangles", frozen_array(py, m, 3, s.triangles.into_iter().flatten().collect())?)?;
        d.set_item("patch", frozen_array(py, m, 1, s.patch)?.bind(py).call_method0("ravel")?)?;
        let patches = PyList::empty(py);
        for p in &s.patches {
            let e = PyDict::new(py);
            e.set_item("partners", p.partners.clone())?;
            e.set_item("top", p.top)?;
            e.set_item("area", p.area)?;
            e.set_item("centroid", tuple(p.centroid))?;
            e.set_item("normal", tuple(p.normal))?;
            patches.append(e)?;
        }
        d.set_item("patches", patches)?;
        out.append(d)?;
    }
    Ok(out.unbind())
}

/// Blocks of a user's closed meshes (an OBJ file, one object per block) for the analyses.
#[pyclass(name = "Blocks", module = "tessera", frozen)]
pub struct Blocks(pub std::sync::Arc<CoreBlocks>);

#[pymethods]
impl Blocks {
    /// The blocks of an OBJ file: one per object (`o`) or group (`g`). Contacts are where
    /// faces of two blocks lie in one plane (within `tolerance` of the assembly's size,
    /// default 1e-5), face each other and overlap. Raises MeshError for an open, inverted or
    /// overlapping block, InputError for a malformed file.
    #[staticmethod]
    #[pyo3(signature = (path, *, tolerance = None))]
    fn from_obj(py: Python<'_>, path: std::path::PathBuf, tolerance: Option<f64>) -> PyResult<Blocks> {
        let blocks =
            py.allow_threads(|| CoreBlocks::from_obj(&path, tolerance)).map_err(|e| error::to_py(py, e))?;
        Ok(Blocks(std::sync::Arc::new(blocks)))
    }

    /// Every block's surface split into patches for a finite element model (see
    /// `Assembly.surfaces`), with the `fixed` blocks (a list of names) marked.
    #[pyo3(signature = (*, fixed))]
    fn surfaces<'py>(&self, py: Python<'py>, fixed: Bound<'py, PyAny>) -> PyResult<Py<PyList>> {
        let fixed = fixed_from_py(py, &fixed)?;
        let blocks = self.0.clone();
        let surfaces = py.allow_threads(|| blocks.surfaces(&fixed)).map_err(|e| error::to_py(py, e))?;
        surfaces_to_py(py, surfaces)
    }

    /// Block names, in order.
    #[getter]
    fn names(&self) -> Vec<String> {
        self.0.names().to_vec()
    }

    /// Volume of every block.
    #[getter]
    fn volumes(&self) -> Vec<f64> {
        self.0.volumes().to_vec()
    }

    /// How many contact polygons there are.
    #[getter]
    fn contact_count(&self) -> usize {
        self.0.contact_count()
    }

    /// Whether the blocks interlock with the `fixed` blocks held (a list of names).
    #[pyo3(signature = (*, fixed, single = true, progress = None, cancel = None, threads = None))]
    fn interlock<'py>(
        &self,
        py: Python<'py>,
        fixed: Bound<'py, PyAny>,
        single: bool,
        progress: Option<Bound<'py, PyAny>>,
        cancel: Option<Bound<'py, CancelToken>>,
        threads: Option<i64>,
    ) -> PyResult<Interlock> {
        let options = interlock::Options { fixed: fixed_from_py(py, &fixed)?, single };
        let job_options = JobOptions::new(py, progress, cancel.as_ref(), threads)?;
        let blocks = self.0.clone();
        let analysis =
            job::run(py, &job_options, move |control| interlock::analyse_blocks(&blocks, &options, control))?;
        Ok(Interlock(analysis))
    }

    /// Rigid-block equilibrium with friction (see `Assembly.equilibrium`); `fixed` names
    /// the fixed blocks.
    #[pyo3(signature = (*, fixed, friction = 0.6, density = 1.0, gravity = None, loads = None,
                        pressures = None, lateral = None, strength = None, progress = None, cancel = None,
                        threads = None))]
    #[allow(clippy::too_many_arguments)]
    fn equilibrium<'py>(
        &self,
        py: Python<'py>,
        fixed: Bound<'py, PyAny>,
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
    ) -> PyResult<Equilibrium> {
        let options = options_from_py(
            py,
            Some(fixed),
            friction,
            density,
            gravity,
            loads,
            pressures,
            lateral,
            strength,
        )?;
        let job_options = JobOptions::new(py, progress, cancel.as_ref(), threads)?;
        let blocks = self.0.clone();
        let analysis = job::run(py, &job_options, move |control| {
            equilibrium::analyse_blocks(&blocks, &options, control)
        })?;
        Ok(Equilibrium(analysis))
    }

    fn __repr__(&self) -> String {
        format!("Blocks({} blocks, {} contacts)", self.0.names().len(), self.0.contact_count())
    }
}
