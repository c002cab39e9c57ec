//! The kernel's preset registry as Python objects (`tessera.presets()`), generic over
//! whatever presets `tessera_core::preset::presets()` holds.

use pyo3::prelude::*;
use pyo3::types::PyDict;
use tessera_core::preset::{self, ParamSpec as CoreParam, PresetSpec as CoreSpec};
use tessera_core::Error;

use crate::error;

/// One parameter of a preset.
#[pyclass(name = "ParamSpec", module = "tessera", frozen)]
pub struct ParamSpec(CoreParam);

#[pymethods]
impl ParamSpec {
    /// Name, as given to `generate(**params)`.
    #[getter]
    fn key(&self) -> &'static str {
        self.0.key
    }

    /// Value when not given.
    #[getter]
    fn default(&self) -> f64 {
        self.0.default
    }

    /// Smallest allowed value.
    #[getter]
    fn min(&self) -> f64 {
        self.0.min
    }

    /// Largest allowed value.
    #[getter]
    fn max(&self) -> f64 {
        self.0.max
    }

    /// Whether the value must be a whole number.
    #[getter]
    fn integer(&self) -> bool {
        self.0.integer
    }

    /// The spin-box step: 2 for a count that must always be even, 1 for other integers, 0 for
    /// reals.
    #[getter]
    fn step(&self) -> f64 {
        self.0.step
    }

    /// What the parameter does, one line.
    #[getter]
    fn doc(&self) -> &'static str {
        self.0.doc
    }

    /// The fields as a dict.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("key", self.0.key)?;
        d.set_item("default", self.0.default)?;
        d.set_item("min", self.0.min)?;
        d.set_item("max", self.0.max)?;
        d.set_item("integer", self.0.integer)?;
        d.set_item("step", self.0.step)?;
        d.set_item("doc", self.0.doc)?;
        Ok(d)
    }

    fn __repr__(&self) -> String {
        let kind = match (self.0.integer, self.0.step) {
            (true, 2.0) => "even integer",
            (true, _) => "integer",
            (false, _) => "real",
        };
        format!(
            "ParamSpec({:?}, default={}, {kind} in [{}, {}])",
            self.0.key, self.0.default, self.0.min, self.0.max
        )
    }
}

/// A preset: name, description, tiling flag and parameters.
#[pyclass(name = "PresetSpec", module = "tessera", frozen)]
pub struct PresetSpec(CoreSpec);

#[pymethods]
impl PresetSpec {
    /// Name, as given to `generate`.
    #[getter]
    fn name(&self) -> &'static str {
        self.0.name
    }

    /// What it reproduces (thesis section), one paragraph.
    #[getter]
    fn description(&self) -> &'static str {
        self.0.description
    }

    /// Whether the result fills space.
    #[getter]
    fn tiling(&self) -> bool {
        self.0.tiling
    }

    /// The engine that builds it: `"loft"` (Delaunay Lofts; parameters end with `tolerance`
    /// and `layers`) or `"gat"` (Generalized Abeille Tiles and the flat vault).
    #[getter]
    fn engine(&self) -> &'static str {
        engine_name(self.0.engine)
    }

    /// The parameters: for lofts the preset's own first, then `tolerance` and `layers`.
    #[getter]
    fn params(&self) -> Vec<ParamSpec> {
        self.0.params.iter().copied().map(ParamSpec).collect()
    }

    /// The parameter `key`.
    fn param(&self, py: Python<'_>, key: &str) -> PyResult<ParamSpec> {
        self.0.params.iter().find(|p| p.key == key).copied().map(ParamSpec).ok_or_else(|| {
            let keys: Vec<&str> = self.0.params.iter().map(|p| p.key).collect();
            error::parameter(py, self.0.name, key, format!("no such parameter (known: {})", keys.join(", ")))
        })
    }

    /// Every parameter's default value.
    fn defaults<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for p in &self.0.params {
            d.set_item(p.key, p.default)?;
        }
        Ok(d)
    }

    /// The fields as a dict, parameters as dicts.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("name", self.0.name)?;
        d.set_item("description", self.0.description)?;
        d.set_item("tiling", self.0.tiling)?;
        d.set_item("engine", engine_name(self.0.engine))?;
        let params = self.params().iter().map(|p| p.to_dict(py)).collect::<PyResult<Vec<_>>>()?;
        d.set_item("params", params)?;
        Ok(d)
    }

    fn __repr__(&self) -> String {
        let keys: Vec<&str> = self.0.params.iter().map(|p| p.key).collect();
        format!("PresetSpec({:?}, params=[{}])", self.0.name, keys.join(", "))
    }
}

/// Every preset of the kernel, in its stable order.
#[pyfunction]
pub fn presets() -> Vec<PresetSpec> {
    preset::presets().into_iter().map(PresetSpec).collect()
}

/// The preset `name`.
#[pyfunction]
#[pyo3(name = "preset")]
pub fn find(py: Python<'_>, name: &str) -> PyResult<PresetSpec> {
    spec(name).map(PresetSpec).map_err(|e| error::to_py(py, e))
}

/// The kernel's spec of preset `name`, or its `UnknownPreset` error.
pub fn spec(name: &str) -> Result<CoreSpec, Error> {
    let all = preset::presets();
    let known = all.iter().map(|p| p.name).collect::<Vec<_>>().join(", ");
    all.into_iter()
        .find(|p| p.name == name)
        .ok_or_else(|| Error::UnknownPreset { name: name.to_string(), known })
}

fn engine_name(engine: tessera_core::preset::Engine) -> &'static str {
    match engine {
        tessera_core::preset::Engine::Loft => "loft",
        tessera_core::preset::Engine::Gat => "gat",
    }
}
