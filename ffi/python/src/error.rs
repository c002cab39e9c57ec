//! The `tessera.TesseraError` hierarchy and the conversion of every `tessera_core::Error`
//! (and of a caught panic) into it. Messages are the kernel's own; the named fields of a
//! variant become attributes of the exception (`CurveError.index`, `ParameterError.key`...).

use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::sync::GILOnceCell;
use pyo3::types::PyType;
use pyo3::IntoPyObjectExt;
use tessera_core::Error;

/// The exception classes, defined in Python so that they can subclass both `TesseraError`
/// and the builtin that fits (`ValueError`, `OSError`, `RuntimeError`).
const CLASSES: &std::ffi::CStr = cr#"
class TesseraError(Exception):
    """Base of every error of the Tessera kernel; str(e) is the kernel's message."""

class InputError(TesseraError, ValueError):
    """Malformed input: domain, sites file, curves, grid, clearance or options."""

class CurveError(InputError):
    """A malformed control curve; `index` names it."""

class CoincidentSitesError(InputError):
    """Two curves meet: `a`, `b` at height `z` (their distance there is `distance`)."""

class FormatError(InputError):
    """An export path whose extension is not .obj, .stl, .ply, .3mf, .usda or .usdc."""

class ParameterError(TesseraError, ValueError):
    """A preset parameter that does not exist or has a bad value; `preset`, `key`."""

class UnknownPresetError(TesseraError, ValueError):
    """A preset name that is not in presets(); `name`."""

class BudgetError(TesseraError, ValueError):
    """A request past the memory budget: `what`, `requested`, `limit`."""

class GeometryError(TesseraError, RuntimeError):
    """The kernel could not keep one of its invariants (a bug or a degenerate input)."""

class CancelledError(TesseraError):
    """The job was cancelled through its CancelToken."""

class WriteError(TesseraError, OSError):
    """An output file that could not be written; nothing is left at `filename`."""
    __str__ = BaseException.__str__

class InternalError(TesseraError, RuntimeError):
    """A panic inside the kernel, caught at the boundary (a bug: please report it)."""

class InterlockError(InputError):
    """An interlocking analysis that cannot be set up (frame or contacts)."""

class NoTilesError(InterlockError):
    """An interlocking analysis of an assembly without tiles."""

class NoFixedTileError(InterlockError):
    """The frame holds no tile."""

class NoFreeTileError(InterlockError):
    """The frame holds every tile (e.g. a 1 x 1 grid with fixed="ring")."""

class NoContactError(InterlockError):
    """A tile touches no other tile; `tile` names it."""

class UnknownTileError(InterlockError):
    """A fixed-tile name that is no instance: `name`, with `example` and `count` of the names."""

class UsdError(TesseraError, RuntimeError):
    """A USD stage that could not be encoded."""

class FeatureDisabledError(TesseraError, RuntimeError):
    """A capability this build of the module leaves out: `feature` names the cargo feature."""

class DomainError(InputError):
    """A domain with a non-positive or non-finite extent."""

class EmptySitesError(InputError):
    """An input without any site (no curve, no skeleton)."""

class LayerError(InputError):
    """A malformed layer of a layer stack; `index` names it."""

class UnknownGroupError(InputError):
    """A wallpaper group name that does not exist; `name`."""

class SkeletonError(InputError):
    """A malformed skeleton or one outside the domain; `index` names it."""

class WeaveError(InputError):
    """A weave matrix that is empty, ragged or not binary."""

class CoincidentSamplesError(InputError):
    """Samples of skeletons `a` and `b` at one `point` (their distance is `distance`)."""

class MeshError(InputError):
    """A block of a user's mesh that the analyses cannot take (open, overlapping...); `block`."""

class ShellError(InputError):
    """A shell map that cannot be built; `kind` and `key` name what is wrong."""

class LoadError(InputError):
    """An equilibrium analysis whose material or loads are wrong (negative friction, a load on a fixed block...)."""
"#;

/// Names of the classes in [`CLASSES`], in the order of [`Kind`].
pub const NAMES: [&str; 30] = [
    "TesseraError",
    "InputError",
    "CurveError",
    "CoincidentSitesError",
    "FormatError",
    "ParameterError",
    "UnknownPresetError",
    "BudgetError",
    "GeometryError",
    "CancelledError",
    "WriteError",
    "InternalError",
    "InterlockError",
    "NoTilesError",
    "NoFixedTileError",
    "NoFreeTileError",
    "NoContactError",
    "UnknownTileError",
    "UsdError",
    "FeatureDisabledError",
    "DomainError",
    "EmptySitesError",
    "LayerError",
    "UnknownGroupError",
    "SkeletonError",
    "WeaveError",
    "CoincidentSamplesError",
    "MeshError",
    "LoadError",
    "ShellError",
];

/// One exception class of [`NAMES`].
#[derive(Clone, Copy)]
enum Kind {
    Input = 1,
    Curve,
    CoincidentSites,
    Format,
    Parameter,
    UnknownPreset,
    Budget,
    Geometry,
    Cancelled,
    Write,
    Internal,
    // `InterlockError` (index 12) is only raised through its subclasses.
    NoTiles = 13,
    NoFixedTile,
    NoFreeTile,
    NoContact,
    UnknownTile,
    Usd,
    FeatureDisabled,
    Domain,
    EmptySites,
    Layer,
    UnknownGroup,
    Skeleton,
    Weave,
    CoincidentSamples,
    Mesh,
    Load,
    Shell,
}

static TYPES: GILOnceCell<Vec<Py<PyType>>> = GILOnceCell::new();

/// Define the classes and add them to `module` (as `tessera.<Name>`).
pub fn register(module: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = module.py();
    let types = TYPES.get_or_try_init(py, || -> PyResult<Vec<Py<PyType>>> {
        let source = PyModule::from_code(py, CLASSES, c"tessera/_errors.py", c"tessera._errors")?;
        NAMES
            .iter()
            .map(|name| {
                let class = source.getattr(*name)?.downcast_into::<PyType>()?;
                class.setattr("__module__", "tessera")?;
                Ok(class.unbind())
            })
            .collect()
    })?;
    for (name, class) in NAMES.iter().zip(types) {
        module.add(*name, class.bind(py))?;
    }
    Ok(())
}

fn class(py: Python<'_>, kind: Kind) -> PyResult<Bound<'_, PyType>> {
    let types = TYPES.get(py).ok_or_else(|| PyRuntimeError::new_err("tessera: error classes missing"))?;
    Ok(types[kind as usize].bind(py).clone())
}

/// An exception of class `kind` with `message` and the attributes `fields`.
fn raise(py: Python<'_>, kind: Kind, message: String, fields: &[(&str, PyObject)]) -> PyErr {
    let build = || -> PyResult<PyErr> {
        let exc = class(py, kind)?.call1((message.clone(),))?;
        for (key, value) in fields {
            exc.setattr(*key, value)?;
        }
        Ok(PyErr::from_value(exc))
    };
    build().unwrap_or_else(|e| e)
}

/// The Python exception of a kernel error.
pub fn to_py(py: Python<'_>, error: Error) -> PyErr {
    let message = error.to_string();
    match &error {
        Error::Curve { index, .. } => raise(py, Kind::Curve, message, &[("index", obj(py, index))]),
        Error::CoincidentSites { a, b, z, distance } => raise(
            py,
            Kind::CoincidentSites,
            message,
            &[("a", obj(py, a)), ("b", obj(py, b)), ("z", obj(py, z)), ("distance", obj(py, distance))],
        ),
        Error::Domain(_) => raise(py, Kind::Domain, message, &[]),
        Error::EmptySites => raise(py, Kind::EmptySites, message, &[]),
        Error::Layer { index, .. } => raise(py, Kind::Layer, message, &[("index", obj(py, index))]),
        Error::UnknownGroup(name) => raise(py, Kind::UnknownGroup, message, &[("name", obj(py, name))]),
        Error::Skeleton { index, .. } => raise(py, Kind::Skeleton, message, &[("index", obj(py, index))]),
        Error::Weave(_) => raise(py, Kind::Weave, message, &[]),
        Error::CoincidentSamples { a, b, point, distance } => raise(
            py,
            Kind::CoincidentSamples,
            message,
            &[
                ("a", obj(py, a)),
                ("b", obj(py, b)),
                ("point", obj(py, &(point[0], point[1], point[2]))),
                ("distance", obj(py, distance)),
            ],
        ),
        Error::Input(_) => raise(py, Kind::Input, message, &[]),
        Error::Format(_) => raise(py, Kind::Format, message, &[]),
        Error::UnknownPreset { name, .. } => {
            raise(py, Kind::UnknownPreset, message, &[("name", obj(py, name))])
        }
        Error::Parameter { preset, key, .. } => {
            raise(py, Kind::Parameter, message, &[("preset", obj(py, preset)), ("key", obj(py, key))])
        }
        Error::Budget { what, requested, limit } => raise(
            py,
            Kind::Budget,
            message,
            &[("what", obj(py, what)), ("requested", obj(py, requested)), ("limit", obj(py, limit))],
        ),
        Error::Geometry(_) => raise(py, Kind::Geometry, message, &[]),
        Error::Cancelled => raise(py, Kind::Cancelled, message, &[]),
        Error::Write { path, source } => {
            let errno = source.raw_os_error().map_or_else(|| py.None(), |n| obj(py, &n));
            raise(
                py,
                Kind::Write,
                message,
                &[
                    ("filename", obj(py, &path.display().to_string())),
                    ("errno", errno),
                    ("strerror", obj(py, &source.to_string())),
                ],
            )
        }
        Error::NoTiles => raise(py, Kind::NoTiles, message, &[]),
        Error::NoFixedTile(_) => raise(py, Kind::NoFixedTile, message, &[]),
        Error::NoFreeTile(_) => raise(py, Kind::NoFreeTile, message, &[]),
        Error::NoContact { tile } => raise(py, Kind::NoContact, message, &[("tile", obj(py, tile))]),
        Error::UnknownTile { name, example, count } => raise(
            py,
            Kind::UnknownTile,
            message,
            &[("name", obj(py, name)), ("example", obj(py, example)), ("count", obj(py, count))],
        ),
        Error::Usd(_) => raise(py, Kind::Usd, message, &[]),
        Error::Mesh { block, .. } => raise(py, Kind::Mesh, message, &[("block", obj(py, block))]),
        Error::Load(_) => raise(py, Kind::Load, message, &[]),
        Error::Shell { kind, key, .. } => {
            raise(py, Kind::Shell, message, &[("kind", obj(py, kind)), ("key", obj(py, key))])
        }
        Error::FeatureDisabled { feature, .. } => {
            raise(py, Kind::FeatureDisabled, message, &[("feature", obj(py, &feature.to_string()))])
        } // No catch-all arm: a new kernel variant does not compile until it has its class.
    }
}

/// `tessera.InternalError` for a panic caught at the boundary, with the panic's message.
pub fn panic_to_py(py: Python<'_>, payload: &(dyn std::any::Any + Send)) -> PyErr {
    let what = payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".into());
    raise(py, Kind::Internal, format!("internal error in the Tessera kernel: {what}"), &[])
}

/// An `InputError` raised by the binding itself (argument conversion), same style as the kernel's.
pub fn input(py: Python<'_>, message: String) -> PyErr {
    to_py(py, Error::Input(message))
}

/// A `ParameterError` raised by the binding itself (a value that is not a number).
pub fn parameter(py: Python<'_>, preset: &str, key: &str, reason: String) -> PyErr {
    to_py(py, Error::Parameter { preset: preset.into(), key: key.into(), reason })
}

/// A value as an exception attribute (`None` if it cannot be converted).
fn obj<'py, T: IntoPyObjectExt<'py> + Clone>(py: Python<'py>, value: &T) -> PyObject {
    value.clone().into_py_any(py).unwrap_or_else(|_| py.None())
}
