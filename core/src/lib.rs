//! `tessera-core`: the geometry kernel of Tessera.
//!
//! The pipeline, one module per stage (`ARCHITECTURE.md` at the repository root draws it):
//!
//! 1. [`input`]: what tiles grow from: a periodic [`Domain`] with control curves, layer
//!    stacks of wallpaper orbits, skeletons or weaves, and the sites JSON that carries them;
//!    named [`preset`]s build these from a few parameters (the figures of the thesis).
//! 2. Engines: [`loft`] (Delaunay Lofts, thesis ch. 3: a periodic Delaunay triangulation
//!    followed through the thickness, exact topology events) and [`gat`] (Generalized
//!    Abeille Tiles, ch. 4: a periodic 3D Voronoi diagram of skeleton samples, cells united
//!    per skeleton; the flat Abeille vault).
//! 3. [`tiles`]: the [`Tile`] meshes and the [`Assembly`] every engine produces, their
//!    congruence classes, the host placement plan ([`tiles::scene`]), clearance and
//!    tile operations.
//! 4. [`analysis`] (validation report, interlocking) and [`export`] (OBJ, STL, PLY, 3MF, USD).
//!
//! [`build`] is the one entry point from a [`Source`] (preset, sites file, host curves) to a
//! [`Design`]; [`job`] is the job control (threads, progress, cancellation) of every front
//! end. Errors are one [`Error`] enum whose variants name the offending item.
#![deny(clippy::all)]
#![warn(missing_docs)]

pub mod analysis;
mod design;
mod error;
pub mod export;
pub mod gat;
mod geom;
pub mod input;
pub mod job;
pub mod loft;
pub mod preset;
pub mod shell;
pub mod tiles;

pub use design::{assemble, build, CurveSet, Design, Source};
pub use error::{Error, Result};
pub use input::Domain;
pub use tiles::{
    Assembly, Instance, MeshCheck, Neighbor, RigidMap, ShapeClass, ShapeClasses, Tile, TopologyEvent,
};
