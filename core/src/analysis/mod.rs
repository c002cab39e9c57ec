//! Analyses of an assembly: the validation [`report`] (mesh invariants, volumes, congruence
//! classes, topology events), the [`interlock`]ing analysis (can any block move?), the
//! [`equilibrium`] with friction, and the [`thickness`] of the tiles' walls.

mod block_ldl;
pub mod blocks;
pub mod equilibrium;
pub mod interlock;
mod pattern;
pub mod report;
pub mod surfaces;
pub mod thickness;
