//! The one error type of `tessera-core`: every variant names the offending item.

use std::path::PathBuf;

/// Result alias used throughout the kernel.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Everything that can go wrong between an input and a written file.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A domain with a non-positive or non-finite extent.
    #[error("invalid domain: {0}")]
    Domain(String),
    /// A control curve that is malformed (NaN, does not span `0..T`, turns back in z, ...).
    #[error("curve {index}: {reason}")]
    Curve {
        /// Index of the curve in the input.
        index: usize,
        /// What is wrong with it.
        reason: String,
    },
    /// No sites at all.
    #[error("the site list is empty")]
    EmptySites,
    /// Two sites at the same point of one layer (their cells would be empty).
    #[error("sites {a} and {b} coincide at z = {z} (distance {distance:.3e})")]
    CoincidentSites {
        /// First site.
        a: usize,
        /// Second site.
        b: usize,
        /// Height of the layer.
        z: f64,
        /// Their distance in the periodic domain.
        distance: f64,
    },
    /// A layer of a layer stack that is malformed.
    #[error("layer {index}: {reason}")]
    Layer {
        /// Index of the layer in the stack.
        index: usize,
        /// What is wrong with it.
        reason: String,
    },
    /// An unknown wallpaper group name.
    #[error("unknown wallpaper group '{0}' (expected one of p1 p2 pm pg cm pmm pmg pgg cmm p4 p4m p4g p3 p3m1 p31m p6 p6m)")]
    UnknownGroup(String),
    /// An unknown preset name.
    #[error("unknown preset '{name}' (known: {known})")]
    UnknownPreset {
        /// The name asked for.
        name: String,
        /// The names that exist.
        known: String,
    },
    /// A parameter that the preset does not have, or a value out of range.
    #[error("preset '{preset}': parameter '{key}': {reason}")]
    Parameter {
        /// Preset name.
        preset: String,
        /// Parameter name.
        key: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A request larger than the memory budget.
    #[error("{what} = {requested} exceeds the budget of {limit}")]
    Budget {
        /// What is too large (layers, tiles, triangles...).
        what: String,
        /// The requested amount.
        requested: u64,
        /// The limit.
        limit: u64,
    },
    /// A malformed input file (JSON schema violations and the like).
    #[error("input: {0}")]
    Input(String),
    /// The geometry engine could not keep one of its invariants (a bug or a degenerate input).
    #[error("geometry: {0}")]
    Geometry(String),
    /// The job was cancelled through its cancellation flag.
    #[error("cancelled")]
    Cancelled,
    /// An output file that could not be written; nothing is left at `path`.
    #[error("cannot write {path}: {source}")]
    Write {
        /// The destination path.
        path: PathBuf,
        /// The underlying I/O error.
        #[source]
        source: std::io::Error,
    },
    /// An interlocking analysis of an assembly without tiles.
    #[error("interlocking: the assembly has no tiles")]
    NoTiles,
    /// An interlocking analysis whose frame holds no tile.
    #[error("interlocking: no fixed tile: {0}")]
    NoFixedTile(String),
    /// An interlocking analysis whose frame holds every tile.
    #[error("interlocking: no free tile: {0}")]
    NoFreeTile(String),
    /// A tile that touches no other tile (no interface face with a neighbour in the grid).
    #[error("interlocking: tile {tile} has no contact with any other tile")]
    NoContact {
        /// Instance name of the tile.
        tile: String,
    },
    /// A fixed-tile name that is no instance of the assembly.
    #[error("interlocking: no tile named '{name}' (the {count} tiles are named like '{example}')")]
    UnknownTile {
        /// The name given.
        name: String,
        /// One existing name, to show the pattern.
        example: String,
        /// How many tiles there are.
        count: usize,
    },
    /// An output format that the exporters do not know.
    #[error("unknown output format for {0} (expected .obj, .stl, .ply, .3mf, .usda or .usdc)")]
    Format(PathBuf),
    /// A USD stage that could not be encoded (a malformed prim path, an index past int32...).
    #[error("USD: {0}")]
    Usd(String),
    /// A capability that this build of the crate leaves out (a cargo feature that is off).
    #[error("{what} is not in this build: it needs the cargo feature '{feature}' ({hint})")]
    FeatureDisabled {
        /// What was asked for.
        what: String,
        /// The cargo feature that provides it.
        feature: &'static str,
        /// How to build with it.
        hint: String,
    },
}
