//! `tessera`: the Python extension module of Tessera (pyo3, abi3 for CPython >= 3.11).
//!
//! It only converts: Python arguments into the kernel's inputs (presets and parameters,
//! control curves, sites JSON), the kernel's results into Python objects and numpy arrays,
//! and `tessera_core::Error` into the `tessera.TesseraError` hierarchy ([`error`]). Every
//! kernel job runs with the GIL released, with progress, cancellation and Ctrl-C ([`job`]).
//! The public API is documented in `python/tessera/__init__.pyi`.
#![deny(clippy::all)]
#![warn(missing_docs)]

mod assembly;
mod error;
mod interlock;
mod job;
mod preset;

use std::path::PathBuf;

use glam::DVec3;
use numpy::{AllowTypeChange, PyArrayLike2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};
use tessera_core::curve::{ControlCurve, Interpolation};
use tessera_core::loft::{self, LoftOptions};
use tessera_core::preset::Params;
use tessera_core::{sites, Domain, Error};

use crate::assembly::{grid_counts, Assembly};
use crate::job::{CancelToken, Options};

/// Build preset `preset` with `params` (defaults for the rest), repeated `grid` times.
#[pyfunction]
#[pyo3(signature = (preset, grid = (1, 1), *, progress = None, cancel = None, threads = None, **params))]
fn generate<'py>(
    py: Python<'py>,
    preset: &str,
    grid: (i64, i64),
    progress: Option<Bound<'py, PyAny>>,
    cancel: Option<Bound<'py, CancelToken>>,
    threads: Option<i64>,
    params: Option<Bound<'py, PyDict>>,
) -> PyResult<Assembly> {
    let spec = preset::spec(preset).map_err(|e| error::to_py(py, e))?;
    let mut given = Params::new();
    for (key, value) in params.iter().flat_map(|d| d.iter()) {
        let key: String = key.extract()?;
        let number: f64 = match value.extract::<f64>() {
            Ok(v) if !value.is_instance_of::<pyo3::types::PyBool>() => v,
            _ => {
                let shown = value.repr().map(|r| r.to_string()).unwrap_or_default();
                return Err(error::parameter(py, preset, &key, format!("value {shown} is not a number")));
            }
        };
        given.insert(key, number);
    }
    let (nx, ny) = grid_counts(py, grid)?;
    let options = Options::new(py, progress, cancel.as_ref(), threads)?;
    let name = spec.name;
    let (core, recipe) = job::run(py, &options, move |control| {
        let (mut assembly, recipe) = tessera_core::preset::generate(name, &given, control)?;
        assembly.set_grid(nx, ny)?;
        Ok((assembly, recipe))
    })?;
    Assembly::new(py, core, Some(recipe), spec.tiling)
}

/// A Delaunay Loft of control curves, each a (k x 3) array-like of points through z in 0..T.
#[pyfunction]
#[pyo3(signature = (
    curves, domain, *, grid = (1, 1), tolerance = None, layers = 4, interpolation = "linear",
    progress = None, cancel = None, threads = None
))]
#[allow(clippy::too_many_arguments)]
fn from_curves<'py>(
    py: Python<'py>,
    curves: Vec<Bound<'py, PyAny>>,
    domain: (f64, f64, f64),
    grid: (i64, i64),
    tolerance: Option<f64>,
    layers: i64,
    interpolation: &str,
    progress: Option<Bound<'py, PyAny>>,
    cancel: Option<Bound<'py, CancelToken>>,
    threads: Option<i64>,
) -> PyResult<Assembly> {
    let to_py = |e| error::to_py(py, e);
    let domain = Domain::new(domain.0, domain.1, domain.2).map_err(to_py)?;
    let interpolation = match interpolation {
        "linear" => Interpolation::Linear,
        "hermite" => Interpolation::Hermite,
        other => {
            return Err(error::input(
                py,
                format!("interpolation {other:?}: expected \"linear\" or \"hermite\""),
            ))
        }
    };
    let mut control_curves = Vec::with_capacity(curves.len());
    for (index, curve) in curves.iter().enumerate() {
        let points = curve_points(py, index, curve)?;
        control_curves.push(ControlCurve::through(points, interpolation));
    }
    if let Some(t) = tolerance {
        if !(t.is_finite() && t > 0.0) {
            return Err(error::input(py, format!("tolerance {t} must be finite and > 0")));
        }
    }
    if layers < 1 {
        return Err(error::input(py, format!("layers = {layers}: give at least 1 initial layer")));
    }
    let (nx, ny) = grid_counts(py, grid)?;
    let options = Options::new(py, progress, cancel.as_ref(), threads)?;
    let loft_options = LoftOptions { tolerance, min_layers: layers as usize, ..LoftOptions::default() };
    let core = job::run(py, &options, move |control| {
        sites::check_separation(&control_curves, &domain)?;
        let mut assembly = loft::build(domain, &control_curves, &loft_options, control)?;
        assembly.set_grid(nx, ny)?;
        Ok(assembly)
    })?;
    Assembly::new(py, core, None, true)
}

/// The points of curve `index`: a (k x 3) array of floats.
fn curve_points(py: Python<'_>, index: usize, curve: &Bound<'_, PyAny>) -> PyResult<Vec<DVec3>> {
    let bad = |reason: String| error::to_py(py, Error::Curve { index, reason });
    let array: PyArrayLike2<'_, f64, AllowTypeChange> =
        curve.extract().map_err(|e| bad(format!("not a (k x 3) array of numbers: {}", e.value(py))))?;
    let view = array.as_array();
    if view.ncols() != 3 {
        return Err(bad(format!("has shape {:?}; expected (k, 3) points x, y, z", view.shape())));
    }
    Ok(view.rows().into_iter().map(|r| DVec3::new(r[0], r[1], r[2])).collect())
}

/// A Delaunay Loft from the kernel's sites JSON: the text itself or a file path.
#[pyfunction]
#[pyo3(signature = (sites, *, grid = (1, 1), progress = None, cancel = None, threads = None))]
fn from_sites<'py>(
    py: Python<'py>,
    sites: Bound<'py, PyAny>,
    grid: (i64, i64),
    progress: Option<Bound<'py, PyAny>>,
    cancel: Option<Bound<'py, CancelToken>>,
    threads: Option<i64>,
) -> PyResult<Assembly> {
    enum Source {
        Text(String),
        File(PathBuf),
    }
    let source = match sites.downcast::<PyString>() {
        Ok(text) => {
            let text = text.to_str()?.to_string();
            if text.trim_start().starts_with('{') {
                Source::Text(text)
            } else {
                Source::File(PathBuf::from(text))
            }
        }
        Err(_) => Source::File(sites.extract::<PathBuf>().map_err(|_| {
            error::input(py, "sites must be JSON text (a str starting with '{') or a path".into())
        })?),
    };
    let (nx, ny) = grid_counts(py, grid)?;
    let options = Options::new(py, progress, cancel.as_ref(), threads)?;
    let core = job::run(py, &options, move |control| {
        let input = match &source {
            Source::Text(text) => sites::parse(text)?,
            Source::File(path) => sites::load(path).map_err(|e| naming_file(path, e))?,
        };
        let mut assembly = loft::build(input.domain, &input.curves, &input.options, control)?;
        assembly.set_grid(nx, ny)?;
        Ok(assembly)
    })?;
    Assembly::new(py, core, None, true)
}

/// A schema error of a sites file, with the file's name in front (as the CLI reports it).
fn naming_file(path: &std::path::Path, error: Error) -> Error {
    let name = path.display().to_string();
    match error {
        Error::Input(reason) if !reason.contains(&name) => Error::Input(format!("{name}: {reason}")),
        other => other,
    }
}

/// Whether this build can write USD (`.usda`, `.usdc`): the wheel is built with it.
#[pyfunction]
fn usd_available() -> bool {
    tessera_core::export::usd::available().is_ok()
}

/// The module `tessera._tessera`, re-exported by the `tessera` package.
#[pymodule]
#[pyo3(name = "_tessera")]
fn tessera_module(m: &Bound<'_, PyModule>) -> PyResult<()> {
    error::register(m)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("BOTTOM", assembly::BOTTOM)?;
    m.add("TOP", assembly::TOP)?;
    m.add_function(wrap_pyfunction!(preset::presets, m)?)?;
    m.add_function(wrap_pyfunction!(preset::find, m)?)?;
    m.add_function(wrap_pyfunction!(generate, m)?)?;
    m.add_function(wrap_pyfunction!(from_curves, m)?)?;
    m.add_function(wrap_pyfunction!(from_sites, m)?)?;
    m.add_function(wrap_pyfunction!(usd_available, m)?)?;
    m.add_class::<CancelToken>()?;
    m.add_class::<preset::PresetSpec>()?;
    m.add_class::<preset::ParamSpec>()?;
    m.add_class::<Assembly>()?;
    m.add_class::<assembly::Tile>()?;
    m.add_class::<assembly::MeshCheck>()?;
    m.add_class::<assembly::Instance>()?;
    m.add_class::<assembly::ShapeClass>()?;
    m.add_class::<assembly::ShapeMember>()?;
    m.add_class::<assembly::TopologyEvent>()?;
    m.add_class::<interlock::Interlock>()?;
    m.add_class::<interlock::Witness>()?;
    m.add_class::<interlock::Motion>()?;
    m.add_class::<interlock::Opening>()?;
    m.add_class::<interlock::TileFreedom>()?;
    let mut all: Vec<&str> = vec![
        "__version__",
        "BOTTOM",
        "TOP",
        "presets",
        "preset",
        "generate",
        "from_curves",
        "from_sites",
        "usd_available",
        "CancelToken",
        "PresetSpec",
        "ParamSpec",
        "Assembly",
        "Tile",
        "MeshCheck",
        "Instance",
        "ShapeClass",
        "ShapeMember",
        "TopologyEvent",
        "Interlock",
        "Witness",
        "Motion",
        "Opening",
        "TileFreedom",
    ];
    all.extend(error::NAMES);
    m.add("__all__", all)?;
    Ok(())
}
