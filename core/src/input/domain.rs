//! The fundamental domain: a `W x H` torus in x and y times a shell `0 <= z <= T`.

use glam::{DVec2, DVec3};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// The fundamental domain `W x H x T`, periodic in x and y (thesis 3.2.1).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Domain {
    /// `[W, H, T]`.
    pub size: DVec3,
}

impl Domain {
    /// A validated domain.
    pub fn new(w: f64, h: f64, t: f64) -> Result<Self> {
        for (name, v) in [("W", w), ("H", h), ("T", t)] {
            if !v.is_finite() || v <= 0.0 {
                return Err(Error::Domain(format!("{name} = {v} must be finite and > 0")));
            }
        }
        Ok(Self { size: DVec3::new(w, h, t) })
    }

    /// Width `W` (period in x).
    pub fn width(&self) -> f64 {
        self.size.x
    }

    /// Height `H` (period in y).
    pub fn height(&self) -> f64 {
        self.size.y
    }

    /// Thickness `T` (extent in z).
    pub fn thickness(&self) -> f64 {
        self.size.z
    }

    /// The volume `W * H * T` that the tiles of one domain fill.
    pub fn volume(&self) -> f64 {
        self.size.x * self.size.y * self.size.z
    }

    /// The lattice translation of the cell `(a, b)`.
    pub fn lattice(&self, a: i32, b: i32) -> DVec2 {
        DVec2::new(f64::from(a) * self.size.x, f64::from(b) * self.size.y)
    }
}
