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
mod equilibrium;
mod error;
mod interlock;
mod job;
mod preset;
mod scene;
mod shell;

use std::path::PathBuf;

use glam::DVec3;
use numpy::{AllowTypeChange, PyArrayLike2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};
use tessera_core::input::{ControlCurve, Interpolation};

use tessera_core::{CurveSet, Error, Source};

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
    let mut pairs = Vec::new();
    for (key, value) in params.iter().flat_map(|d| d.iter()) {
        let key: String = key.extract()?;
        let number: f64 = match value.extract::<f64>() {
            Ok(v) if !value.is_instance_of::<pyo3::types::PyBool>() => v,
            _ => {
                let shown = value.repr().map(|r| r.to_string()).unwrap_or_default();
                return Err(error::parameter(py, preset, &key, format!("value {shown} is not a number")));
            }
        };
        pairs.push((key, number));
    }
    let params = tessera_core::preset::params_from(preset, pairs).map_err(|e| error::to_py(py, e))?;
    build(py, Source::Preset { name: preset.into(), params }, grid, progress, cancel, threads)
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
    let points =
        curves.iter().enumerate().map(|(i, c)| curve_points(py, i, c)).collect::<PyResult<Vec<_>>>()?;
    let set = CurveSet {
        domain: [domain.0, domain.1, domain.2],
        curves: points,
        interpolation,
        tolerance,
        layers: usize::try_from(layers)
            .map_err(|_| error::input(py, format!("layers = {layers}: give at least 1 initial layer")))?,
    };
    build(py, Source::Curves(set), grid, progress, cancel, threads)
}

/// The control points of a curve sampled by a host (oriented by z, cut to `0..thickness`):
/// the kernel's `ControlCurve::from_samples`.
#[pyfunction]
#[pyo3(signature = (points, thickness, *, index = 0))]
fn curve_from_samples<'py>(
    py: Python<'py>,
    points: Bound<'py, PyAny>,
    thickness: f64,
    index: usize,
) -> PyResult<Bound<'py, numpy::PyArray2<f64>>> {
    let samples = curve_points(py, index, &points)?;
    let pts = ControlCurve::from_samples(index, &samples, thickness).map_err(|e| error::to_py(py, e))?;
    let flat: Vec<f64> = pts.iter().flat_map(|p| p.to_array()).collect();
    let array = numpy::ndarray::Array2::from_shape_vec((pts.len(), 3), flat)
        .map_err(|e| error::input(py, format!("curve {index}: {e}")))?;
    Ok(numpy::IntoPyArray::into_pyarray(array, py))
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

/// The 3D Voronoi cells of raw points in the box `domain = (W, H, T)`, periodic in x and y
/// (`periodic = "xy"`, walls at z = 0 and T) or in all three (`"xyz"`), written to `path`:
/// `.json` or `.npz` (NumPy arrays), the layouts of `tessera voronoi` (`export::cells`).
/// Points outside the box are wrapped into it. Returns `{"cells": n, "volume": v}`.
#[pyfunction]
#[pyo3(signature = (path, points, domain, *, periodic = "xy", progress = None, cancel = None, threads = None))]
#[allow(clippy::too_many_arguments)]
fn voronoi_cells<'py>(
    py: Python<'py>,
    path: PathBuf,
    points: Bound<'py, PyAny>,
    domain: (f64, f64, f64),
    periodic: &str,
    progress: Option<Bound<'py, PyAny>>,
    cancel: Option<Bound<'py, CancelToken>>,
    threads: Option<i64>,
) -> PyResult<Bound<'py, PyDict>> {
    use tessera_core::export::cells;
    use tessera_core::gat::voronoi::VoronoiBox;

    let periodic_z = match periodic {
        "xy" => false,
        "xyz" => true,
        other => return Err(error::input(py, format!("periodic {other:?}: give \"xy\" or \"xyz\""))),
    };
    let array: PyArrayLike2<'_, f64, AllowTypeChange> = points
        .extract()
        .map_err(|e| error::input(py, format!("points: not an (n x 3) array of numbers: {}", e.value(py))))?;
    let view = array.as_array();
    if view.ncols() != 3 {
        return Err(error::input(
            py,
            format!("points have shape {:?}; expected (n, 3): x, y, z", view.shape()),
        ));
    }
    let points: Vec<DVec3> = view.rows().into_iter().map(|r| DVec3::new(r[0], r[1], r[2])).collect();
    let vbox = VoronoiBox::new(DVec3::new(domain.0, domain.1, domain.2), periodic_z)
        .map_err(|e| error::to_py(py, e))?;
    cells::CellsFormat::of(&path).map_err(|e| error::to_py(py, e))?;
    let options = Options::new(py, progress, cancel.as_ref(), threads)?;
    let workers = options.threads.and_then(std::num::NonZeroUsize::new);
    // The job itself runs on its own thread; the cells are computed on a pool of `threads`.
    let options = Options { threads: None, ..options };
    let written = job::run(py, &options, move |control| {
        let pool = tessera_core::job::pool(workers)?;
        cells::write_cells(&path, &points, &vbox, &pool, control)
    })?;
    let out = PyDict::new(py);
    out.set_item("cells", written.cells)?;
    out.set_item("volume", written.volume)?;
    Ok(out)
}

/// Tiles from the kernel's sites JSON (curves, a layer stack, skeletons or a weave): the
/// text itself or a file path.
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
    let source = match sites.downcast::<PyString>() {
        Ok(text) => {
            let text = text.to_str()?.to_string();
            if text.trim_start().starts_with('{') {
                Source::SitesJson(text)
            } else {
                Source::SitesFile(PathBuf::from(text))
            }
        }
        Err(_) => Source::SitesFile(sites.extract::<PathBuf>().map_err(|_| {
            error::input(py, "sites must be JSON text (a str starting with '{') or a path".into())
        })?),
    };
    build(py, source, grid, progress, cancel, threads)
}

/// The kernel's `build` of `source` as a job (GIL released, progress, cancellation).
fn build<'py>(
    py: Python<'py>,
    source: Source,
    grid: (i64, i64),
    progress: Option<Bound<'py, PyAny>>,
    cancel: Option<Bound<'py, CancelToken>>,
    threads: Option<i64>,
) -> PyResult<Assembly> {
    let grid = grid_counts(py, grid)?;
    let options = Options::new(py, progress, cancel.as_ref(), threads)?;
    let design = job::run(py, &options, move |control| tessera_core::build(&source, grid, control))?;
    Assembly::from_design(py, design)
}

/// The kernel's colour for index `k` (a shape class, tile or placed tile): `(r, g, b)`
/// linear in `[0, 1]`, the palette of every host.
#[pyfunction]
fn palette(k: usize) -> (f32, f32, f32) {
    let [r, g, b] = tessera_core::tiles::scene::palette(k);
    (r, g, b)
}

/// Whether this build can write USD (`.usda`, `.usdc`): the wheel is built with it.
#[pyfunction]
fn usd_available() -> bool {
    tessera_core::export::usd::available().is_ok()
}

/// One exception per kernel error variant, `(variant, exception)`: for the tests that every
/// variant reaches Python as its own class with its fields (not part of the API).
#[pyfunction]
fn _kernel_error_examples(py: Python<'_>) -> Vec<(&'static str, PyObject)> {
    Error::examples()
        .into_iter()
        .map(|e| {
            let name = e.variant();
            (name, error::to_py(py, e).into_value(py).into_any())
        })
        .collect()
}

/// The module `tessera._tessera`, re-exported by the `tessera` package.
#[pymodule]
#[pyo3(name = "_tessera")]
fn tessera_module(m: &Bound<'_, PyModule>) -> PyResult<()> {
    error::register(m)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("BOTTOM", assembly::BOTTOM)?;
    m.add("TOP", assembly::TOP)?;
    m.add("CREASE_DEGREES", tessera_core::tiles::CREASE_DEGREES)?;
    m.add_function(wrap_pyfunction!(preset::presets, m)?)?;
    m.add_function(wrap_pyfunction!(preset::find, m)?)?;
    m.add_function(wrap_pyfunction!(generate, m)?)?;
    m.add_function(wrap_pyfunction!(from_curves, m)?)?;
    m.add_function(wrap_pyfunction!(from_sites, m)?)?;
    m.add_function(wrap_pyfunction!(usd_available, m)?)?;
    m.add_function(wrap_pyfunction!(curve_from_samples, m)?)?;
    m.add_function(wrap_pyfunction!(palette, m)?)?;
    m.add_function(wrap_pyfunction!(voronoi_cells, m)?)?;
    m.add_function(wrap_pyfunction!(_kernel_error_examples, m)?)?;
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
    m.add_class::<scene::Scene>()?;
    m.add_class::<scene::Prototype>()?;
    m.add_class::<scene::Placement>()?;
    m.add_class::<interlock::Interlock>()?;
    m.add_class::<equilibrium::Equilibrium>()?;
    m.add_class::<equilibrium::Blocks>()?;
    m.add_class::<shell::Shell>()?;
    m.add_class::<interlock::Witness>()?;
    m.add_class::<interlock::Motion>()?;
    m.add_class::<interlock::Opening>()?;
    m.add_class::<interlock::TileFreedom>()?;
    let mut all: Vec<&str> = vec![
        "__version__",
        "BOTTOM",
        "TOP",
        "CREASE_DEGREES",
        "presets",
        "preset",
        "generate",
        "from_curves",
        "from_sites",
        "usd_available",
        "curve_from_samples",
        "palette",
        "voronoi_cells",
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
        "Scene",
        "Prototype",
        "Placement",
        "Interlock",
        "Witness",
        "Motion",
        "Opening",
        "TileFreedom",
        "Equilibrium",
        "Blocks",
        "Shell",
    ];
    all.extend(error::NAMES);
    m.add("__all__", all)?;
    Ok(())
}
