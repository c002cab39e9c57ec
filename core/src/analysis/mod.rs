//! Analyses of an assembly: the validation [`report`] (mesh invariants, volumes, congruence
//! classes, topology events) and the [`interlock`]ing analysis (can any block move?).

pub mod blocks;
pub mod equilibrium;
pub mod interlock;
mod pattern;
pub mod report;
pub mod surfaces;
