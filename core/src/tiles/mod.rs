//! Tiles and assemblies: what every engine produces and every exporter and analysis reads.
//!
//! A [`Tile`] is one closed triangle mesh whose every triangle knows the tile (and lattice
//! image) behind it ([`Neighbor`]); an [`Assembly`] is the tiles of one periodic domain
//! repeated `nx x ny` times. [`ShapeClasses`] group congruent tiles (mirror images
//! included) so hosts instance one prototype per unique shape; [`scene`] turns them into
//! placements under one transform convention, with one colour palette, for every host.
//! [`clearance`] shrinks tiles for printing; [`ops`] merges tiles and hollows them.

mod assembly;
pub mod clearance;
mod congruence;
mod mesh;
pub mod ops;
pub mod scene;

pub use assembly::{
    check_grid, Assembly, Instance, TopologyEvent, CONGRUENCE_TOLERANCE, MAX_INSTANCES, MAX_TRIANGLES,
};
pub use congruence::shape_classes as congruence_classes;
pub use congruence::{RigidMap, ShapeClass, ShapeClasses};
pub use mesh::{signed_volume, MeshCheck, Neighbor, Tile, CREASE_DEGREES};
