//! `tessera-core`: the geometry kernel of Tessera.
//!
//! The pipeline, one module per noun: control [`curve`]s (or a [`layer`] stack of
//! [`wallpaper`] point sets) → periodic Delaunay diagrams per layer ([`voronoi2d`]) →
//! Delaunay Lofts with exact topology events ([`loft`]) → [`mesh`] tiles → an
//! [`assembly`] with its [`congruence`] classes → [`report`] and [`export`]; the
//! [`interlock`] analysis asks whether the assembly locks.
//! Named [`preset`]s reproduce the figures of the thesis (chapter 3).
//!
//! Generalized Abeille Tiles (chapter 4): [`skeleton`]s (or the crossings of a [`weave`])
//! → periodic 3D Voronoi of their samples ([`voronoi3d`]) → union per skeleton ([`gat`]);
//! the flat Abeille vault they are compared with is in [`abeille`].
#![deny(clippy::all)]
#![warn(missing_docs)]

pub mod abeille;
pub mod assembly;
pub mod clearance;
pub mod congruence;
pub mod curve;
pub mod domain;
pub mod error;
pub mod export;
pub mod gat;
pub mod interlock;
pub mod layer;
pub mod loft;
pub mod mesh;
pub mod preset;
pub mod report;
pub mod sites;
pub mod skeleton;
pub mod voronoi2d;
pub mod voronoi3d;
pub mod wallpaper;
pub mod weave;

pub use assembly::{Assembly, Instance, RigidMap, ShapeClass, ShapeClasses, TopologyEvent};
pub use domain::Domain;
pub use error::{Error, Result};
pub use mesh::{MeshCheck, Neighbor, Tile};
