//! Inputs: what a tile assembly is grown from, checked before any engine runs.
//!
//! - Delaunay Lofts (thesis ch. 3): a periodic [`Domain`] `W x H x T` and one
//!   [`ControlCurve`] per site (`z -> (x, y)`, crossing the thickness once), given directly
//!   or as a [`LayerStack`] of point sets (e.g. [`wallpaper`] orbits) joined by matching.
//!   [`check_separation`] rejects curves that meet.
//! - Generalized Abeille Tiles (thesis ch. 4): [`Skeleton`]s (segments, polylines, triangles)
//!   given directly or as the crossings of a [`weave`] matrix.
//! - [`sites`]: the JSON file that carries either, as the CLI, Python and C++ read it.

mod curve;
mod domain;
pub mod layer;
mod loft_options;
mod separation;
pub mod sites;
mod skeleton;
pub mod wallpaper;
pub mod weave;

pub use curve::{ControlCurve, Interpolation, END_SNAP};
pub use domain::Domain;
pub use layer::{ControlLayer, LayerStack, Matching};
pub use loft_options::LoftOptions;
pub use separation::check_separation;
pub use sites::SiteInput;
pub use skeleton::Skeleton;
pub use wallpaper::Group;
pub use weave::{Crossing, Join, WeaveMatrix};
