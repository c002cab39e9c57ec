//! `tessera.Interlock` and what it holds: the kernel's interlocking analysis
//! (`tessera_core::analysis::interlock::Analysis`) as Python objects, and the frame argument.

use glam::{DMat3, DVec3};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2};
use pyo3::prelude::*;
use pyo3::types::PyString;
use tessera_core::analysis::interlock::{
    Analysis, Fixed, Motion as CoreMotion, TileFreedom as CoreFreedom, Twist,
};
use tessera_core::analysis::interlock::{Witness as CoreWitness, WitnessKind};

use crate::error;

/// The frame argument of `Assembly.interlock`: `"ring"`, `"boundary"`, `"rim"` or tile names.
pub fn fixed_from_py(py: Python<'_>, fixed: &Bound<'_, PyAny>) -> PyResult<Fixed> {
    if let Ok(text) = fixed.downcast::<PyString>() {
        return match text.to_str()? {
            "ring" => Ok(Fixed::Ring),
            "boundary" => Ok(Fixed::Boundary),
            "rim" => Ok(Fixed::Rim),
            other => Err(error::input(
                py,
                format!(
                    "fixed = {other:?}: expected \"ring\", \"boundary\", \"rim\" or a list of tile names"
                ),
            )),
        };
    }
    let names: Vec<String> = fixed.extract().map_err(|_| {
        error::input(py, "fixed must be \"ring\", \"boundary\", \"rim\" or a list of tile names (str)".into())
    })?;
    Ok(Fixed::List(names))
}

fn tuple(v: DVec3) -> (f64, f64, f64) {
    v.into()
}

/// The rigid motion reached after following `twist` (about `reference`) for time `t`, as a
/// row-major 4x4 matrix on column vectors: the rotation by `t ω` (Rodrigues) about the
/// reference point, then the translation `t v` of that point.
fn motion_matrix(reference: DVec3, twist: &Twist, t: f64) -> [[f64; 4]; 4] {
    let axis_angle = twist.angular * t;
    let angle = axis_angle.length();
    let rotation =
        if angle > 0.0 { DMat3::from_axis_angle(axis_angle / angle, angle) } else { DMat3::IDENTITY };
    let translation = reference + twist.velocity * t - rotation * reference;
    let mut m = [[0.0; 4]; 4];
    for (i, row) in m.iter_mut().take(3).enumerate() {
        for (j, cell) in row.iter_mut().take(3).enumerate() {
            *cell = rotation.col(j)[i];
        }
        row[3] = translation[i];
    }
    m[3][3] = 1.0;
    m
}

fn matrix_array<'py>(py: Python<'py>, m: [[f64; 4]; 4]) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_fn((4, 4), |(i, j)| m[i][j]).into_pyarray(py)
}

/// One tile of a witness motion.
#[pyclass(name = "Motion", module = "tessera", frozen)]
pub struct Motion(CoreMotion);

/// A motion of the kernel as a Python `Motion`.
pub fn motion(m: CoreMotion) -> Motion {
    Motion(m)
}

#[pymethods]
impl Motion {
    /// Instance name of the tile.
    #[getter]
    fn tile(&self) -> String {
        self.0.tile.clone()
    }

    /// The point the velocity refers to (centre of the tile's bounding box).
    #[getter]
    fn reference(&self) -> (f64, f64, f64) {
        tuple(self.0.reference)
    }

    /// Velocity of the reference point.
    #[getter]
    fn velocity(&self) -> (f64, f64, f64) {
        tuple(self.0.twist.velocity)
    }

    /// Angular velocity (radians per unit time).
    #[getter]
    fn angular(&self) -> (f64, f64, f64) {
        tuple(self.0.twist.angular)
    }

    /// The rigid motion after time `t` as a (4, 4) row-major matrix.
    fn matrix<'py>(&self, py: Python<'py>, t: f64) -> Bound<'py, PyArray2<f64>> {
        matrix_array(py, motion_matrix(self.0.reference, &self.0.twist, t))
    }

    fn __repr__(&self) -> String {
        let v = self.0.twist.velocity;
        let w = self.0.twist.angular;
        format!(
            "Motion({:?}, velocity=({:.4}, {:.4}, {:.4}), angular=({:.4}, {:.4}, {:.4}))",
            self.0.tile, v.x, v.y, v.z, w.x, w.y, w.z
        )
    }
}

/// A contact that a witness opens.
#[pyclass(name = "Opening", module = "tessera", frozen, get_all)]
pub struct Opening {
    /// The tile on the side the contact normal leaves.
    a: String,
    /// The tile on the other side.
    b: String,
    /// Largest separation rate over the contact's points.
    rate: f64,
}

#[pymethods]
impl Opening {
    fn __repr__(&self) -> String {
        format!("Opening({:?}, {:?}, rate={:.4e})", self.a, self.b, self.rate)
    }
}

/// A non-zero admissible motion: proof that the assembly is not interlocked.
#[pyclass(name = "Witness", module = "tessera", frozen)]
pub struct Witness(CoreWitness);

#[pymethods]
impl Witness {
    /// `"opening"` (some contact separates) or `"sliding"` (every contact stays closed).
    #[getter]
    fn kind(&self) -> &'static str {
        match self.0.kind {
            WitnessKind::Opening => "opening",
            WitnessKind::Sliding => "sliding",
        }
    }

    /// The tiles that move, in instance order.
    #[getter]
    fn moving(&self) -> Vec<Motion> {
        self.0.moving.iter().cloned().map(Motion).collect()
    }

    /// The contacts it opens (empty for a sliding witness).
    #[getter]
    fn opening(&self) -> Vec<Opening> {
        self.0.opening.iter().map(|o| Opening { a: o.a.clone(), b: o.b.clone(), rate: o.rate }).collect()
    }

    /// Largest penetration rate of the motion over all contact points (~0).
    #[getter]
    fn penetration(&self) -> f64 {
        self.0.penetration
    }

    fn __repr__(&self) -> String {
        format!(
            "Witness({}, {} moving tiles, {} contacts open)",
            self.kind(),
            self.0.moving.len(),
            self.0.opening.len()
        )
    }
}

/// The single-block test of one free tile: it alone moves, every neighbour held.
#[pyclass(name = "TileFreedom", module = "tessera", frozen)]
pub struct TileFreedom(CoreFreedom);

type TwistTuple = ((f64, f64, f64), (f64, f64, f64));

#[pymethods]
impl TileFreedom {
    /// Instance name.
    #[getter]
    fn tile(&self) -> String {
        self.0.tile.clone()
    }

    /// Reference point of the twists.
    #[getter]
    fn reference(&self) -> (f64, f64, f64) {
        tuple(self.0.reference)
    }

    /// An orthonormal basis of the motions that keep every contact closed, as
    /// `(velocity, angular)` pairs.
    #[getter]
    fn sliding(&self) -> Vec<TwistTuple> {
        self.0.sliding.iter().map(|t| (tuple(t.velocity), tuple(t.angular))).collect()
    }

    /// A motion that opens some contact as `(velocity, angular)`, or None.
    #[getter]
    fn opening(&self) -> Option<TwistTuple> {
        self.0.opening.map(|t| (tuple(t.velocity), tuple(t.angular)))
    }

    /// Whether the tile can move on its own.
    #[getter]
    fn free(&self) -> bool {
        self.0.is_free()
    }

    fn __repr__(&self) -> String {
        format!("TileFreedom({:?}, free={})", self.0.tile, if self.0.is_free() { "True" } else { "False" })
    }
}

/// The verdict of `Assembly.interlock` and its evidence.
#[pyclass(name = "Interlock", module = "tessera", frozen)]
pub struct Interlock(pub Analysis);

#[pymethods]
impl Interlock {
    /// Whether the only admissible motion of the free tiles is zero.
    #[getter]
    fn interlocked(&self) -> bool {
        self.0.interlocked
    }

    /// Names of the fixed tiles, in instance order.
    #[getter]
    fn fixed(&self) -> Vec<String> {
        self.0.fixed.clone()
    }

    /// Names of the free tiles, in instance order.
    #[getter]
    fn free(&self) -> Vec<String> {
        self.0.free.clone()
    }

    /// Names of the tiles the witness moves (empty when interlocked).
    #[getter]
    fn moving(&self) -> Vec<String> {
        self.0.witness.iter().flat_map(|w| w.moving.iter().map(|m| m.tile.clone())).collect()
    }

    /// Contact polygons between tiles.
    #[getter]
    fn contacts(&self) -> usize {
        self.0.contacts
    }

    /// Contact points (rows of the contact matrix that involve a free tile).
    #[getter]
    fn contact_points(&self) -> usize {
        self.0.contact_points
    }

    /// The length unit rotations are scaled by (largest tile's bounding-box diagonal).
    #[getter]
    fn length_unit(&self) -> f64 {
        self.0.length_unit
    }

    /// Largest contact opening rate found (0 when no motion opens a contact).
    #[getter]
    fn max_opening(&self) -> f64 {
        self.0.max_opening
    }

    /// Independent sliding motions found.
    #[getter]
    fn sliding_modes(&self) -> usize {
        self.0.sliding_modes
    }

    /// Smallest relative singular value of the contact matrix (0 when it slides).
    #[getter]
    fn sliding_margin(&self) -> f64 {
        self.0.sliding_margin
    }

    /// `sliding_modes` reached the solver's subspace: there may be more.
    #[getter]
    fn sliding_modes_capped(&self) -> bool {
        self.0.sliding_modes_capped
    }

    /// A motion that proves the assembly is not interlocked, or None.
    #[getter]
    fn witness(&self) -> Option<Witness> {
        self.0.witness.clone().map(Witness)
    }

    /// The single-block test of every free tile (empty when `single=False`).
    #[getter]
    fn single(&self) -> Vec<TileFreedom> {
        self.0.single.iter().cloned().map(TileFreedom).collect()
    }

    /// A few lines of text: the CLI's `tessera interlock` output.
    fn summary(&self) -> String {
        self.0.summary()
    }

    /// The analysis as pretty JSON: the CLI's `tessera interlock --report` file.
    fn to_json(&self) -> String {
        self.0.to_json()
    }

    /// The analysis as a dict, the keys of `to_json()`.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        py.import("json")?.call_method1("loads", (self.0.to_json(),))
    }

    fn __repr__(&self) -> String {
        format!(
            "Interlock(interlocked={}, fixed={}, free={}, moving={})",
            if self.0.interlocked { "True" } else { "False" },
            self.0.fixed.len(),
            self.0.free.len(),
            self.0.witness.as_ref().map_or(0, |w| w.moving.len())
        )
    }
}
