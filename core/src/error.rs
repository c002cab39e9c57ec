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
    /// A skeleton (the site of a Generalized Abeille Tile) that is malformed or outside the
    /// domain.
    #[error("skeleton {index}: {reason}")]
    Skeleton {
        /// Index of the skeleton in the input.
        index: usize,
        /// What is wrong with it.
        reason: String,
    },
    /// A weave matrix that is empty, ragged or not binary.
    #[error("weave matrix: {0}")]
    Weave(String),
    /// Samples of two different skeletons at one point: the interface between them is undefined.
    #[error("skeletons {a} and {b} meet at ({:.6}, {:.6}, {:.6}): samples {distance:.3e} apart", point[0], point[1], point[2])]
    CoincidentSamples {
        /// First skeleton.
        a: usize,
        /// Second skeleton.
        b: usize,
        /// Where they meet (unwrapped coordinates of skeleton `a`).
        point: [f64; 3],
        /// Distance of the two samples in the periodic domain.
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
    /// A block of a user's mesh that the analyses cannot take (not a closed solid, overlapping
    /// another...).
    #[error("mesh: {}{reason}", block_named(.block))]
    Mesh {
        /// The block's name (empty when the problem is not one block's).
        block: String,
        /// What is wrong.
        reason: String,
    },
    /// An equilibrium analysis whose loads or material cannot be taken (negative friction or
    /// density, a load on a fixed tile, no gravity...).
    #[error("equilibrium: {0}")]
    Load(String),
    /// A shell map (`--shell KIND:key=value,...`) that cannot be built: an unknown kind or
    /// key, a value out of range, a grid that does not fit a closed seam, a thickness that
    /// would fold the offset surfaces.
    #[error("shell {kind}: {key}: {reason}")]
    Shell {
        /// The shell kind (`cylinder`, `sphere`, `saddle`, `torus`) or `spec`.
        kind: String,
        /// The key at fault (`radius`, `angle`, `grid`, `thickness`...).
        key: String,
        /// What is wrong, with the value that would fit.
        reason: String,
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

/// `block 'NAME' ` in front of a mesh error's reason (nothing when no block is named).
fn block_named(block: &str) -> String {
    if block.is_empty() {
        String::new()
    } else {
        format!("block '{block}' ")
    }
}

impl Error {
    /// This error with the file `path` named in front, for an input error about the file's
    /// content that does not name it yet (a schema violation, a malformed point list).
    pub fn in_file(self, path: &std::path::Path) -> Error {
        let name = path.display().to_string();
        match self {
            Error::Input(reason) if !reason.contains(&name) => Error::Input(format!("{name}: {reason}")),
            other => other,
        }
    }
}

impl Error {
    /// The variant's name (`"Curve"`, `"CoincidentSites"`...): what front ends map to their
    /// own error classes. The match has no catch-all, so a new variant needs a name here.
    pub fn variant(&self) -> &'static str {
        match self {
            Error::Domain(_) => "Domain",
            Error::Curve { .. } => "Curve",
            Error::EmptySites => "EmptySites",
            Error::CoincidentSites { .. } => "CoincidentSites",
            Error::Skeleton { .. } => "Skeleton",
            Error::Weave(_) => "Weave",
            Error::CoincidentSamples { .. } => "CoincidentSamples",
            Error::Layer { .. } => "Layer",
            Error::UnknownGroup(_) => "UnknownGroup",
            Error::UnknownPreset { .. } => "UnknownPreset",
            Error::Parameter { .. } => "Parameter",
            Error::Budget { .. } => "Budget",
            Error::Input(_) => "Input",
            Error::Geometry(_) => "Geometry",
            Error::Cancelled => "Cancelled",
            Error::Write { .. } => "Write",
            Error::NoTiles => "NoTiles",
            Error::NoFixedTile(_) => "NoFixedTile",
            Error::NoFreeTile(_) => "NoFreeTile",
            Error::NoContact { .. } => "NoContact",
            Error::UnknownTile { .. } => "UnknownTile",
            Error::Mesh { .. } => "Mesh",
            Error::Load(_) => "Load",
            Error::Shell { .. } => "Shell",
            Error::Format(_) => "Format",
            Error::Usd(_) => "Usd",
            Error::FeatureDisabled { .. } => "FeatureDisabled",
        }
    }

    /// One example of every variant, with distinct field values, for the front ends' tests
    /// that each reaches the host as its own error with its fields (some variants, such as
    /// [`Error::UnknownGroup`] inside a layer or [`Error::Write`], are hard to provoke on
    /// purpose).
    #[doc(hidden)]
    pub fn examples() -> Vec<Error> {
        let io = || std::io::Error::from_raw_os_error(13);
        vec![
            Error::Domain("width 0 must be > 0".into()),
            Error::Curve { index: 3, reason: "turns back".into() },
            Error::EmptySites,
            Error::CoincidentSites { a: 1, b: 2, z: 0.5, distance: 1e-12 },
            Error::Skeleton { index: 4, reason: "outside the domain".into() },
            Error::Weave("entry (0, 1) = 2 is not 0 or 1".into()),
            Error::CoincidentSamples { a: 5, b: 6, point: [0.1, 0.2, 0.3], distance: 1e-9 },
            Error::Layer { index: 7, reason: "empty".into() },
            Error::UnknownGroup("p7".into()),
            Error::UnknownPreset { name: "nope".into(), known: "hex-quad-hex".into() },
            Error::Parameter { preset: "hex-quad-hex".into(), key: "rows".into(), reason: "odd".into() },
            Error::Budget { what: "tiles".into(), requested: 9, limit: 8 },
            Error::Input("bad".into()),
            Error::Geometry("lost an invariant".into()),
            Error::Cancelled,
            Error::Write { path: PathBuf::from("/nowhere/x.obj"), source: io() },
            Error::NoTiles,
            Error::NoFixedTile("ring of a 1x1 grid".into()),
            Error::NoFreeTile("all fixed".into()),
            Error::NoContact { tile: "tile_0".into() },
            Error::UnknownTile { name: "tile_99".into(), example: "tile_0_0_0".into(), count: 9 },
            Error::Mesh { block: "Cube.001".into(), reason: "is not closed".into() },
            Error::Load("friction -1 must be >= 0".into()),
            Error::Shell { kind: "torus".into(), key: "r".into(), reason: "must be > 0".into() },
            Error::Format(PathBuf::from("x.dwg")),
            Error::Usd("bad prim path".into()),
            Error::FeatureDisabled {
                what: "USD export".into(),
                feature: "usd",
                hint: "build with it".into(),
            },
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn examples_cover_every_variant_once() {
        let names: Vec<&str> = Error::examples().iter().map(Error::variant).collect();
        let mut unique = names.clone();
        unique.sort_unstable();
        unique.dedup();
        assert_eq!(unique.len(), names.len(), "{names:?}");
        // Every variant named in this file's enum has an example.
        let source = include_str!("error.rs");
        let body = &source[source.find("pub enum Error {").expect("enum")..];
        let body = &body[..body.find("\n}\n").expect("end of enum")];
        let declared: Vec<&str> = body
            .lines()
            .filter_map(|l| l.strip_prefix("    "))
            .filter(|l| l.starts_with(|c: char| c.is_ascii_uppercase()))
            .filter_map(|l| l.split(|c: char| !c.is_ascii_alphanumeric()).next())
            .collect();
        assert_eq!(declared.len(), names.len(), "{declared:?}");
        for name in declared {
            assert!(names.contains(&name), "no example of Error::{name}");
        }
    }
}
