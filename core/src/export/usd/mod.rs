//! USD export (`.usda` text, `.usdc` binary crate) of an [`Assembly`]: one `UsdGeom.Mesh`
//! per congruence class of tiles, placed by a `UsdGeom.PointInstancer` (default), by
//! instanceable prims that reference the prototypes, or written flat, one Mesh per tile.
//!
//! The stage is Z-up with `metersPerUnit` from [`Units`] and `/World` (an Xform) as its
//! default prim; `/World` carries the recipe as `tessera:*` custom attributes so that a file
//! can be traced back to how it was made. Prototype meshes are centred on their centroid, so
//! every instance transform rotates small local offsets and keeps the points exact to f32.
//!
//! Layout of the stage (`<Layout>` in brackets):
//!
//! ```text
//! /World                          Xform, tessera:* recipe attributes
//!   /Tiles                        [PointInstancer] prototypes, protoIndices, positions,
//!     /Prototypes/shape_<k>       Mesh per congruence class       orientations, scales
//!   /Prototypes                   [Instanceable] class prim (abstract, never drawn)
//!     /shape_<k>/mesh             Mesh per congruence class
//!   /Tiles/tile_<i>_<gx>_<gy>     [Instanceable] Xform, instanceable, references shape_<k>
//!   /Tiles/tile_<i>_<gx>_<gy>     [Flat] Mesh with the tile's own world-space points
//! ```
//!
//! The geometry plan ([`crate::tiles::scene::Scene`], shared with every host) is plain Rust and always built; writing the file needs the
//! `usd` cargo feature (the `openusd` crate), without which [`write()`] returns
//! [`Error::FeatureDisabled`].

#[cfg(feature = "usd")]
mod stage;

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::Format;
use crate::error::{Error, Result};
use crate::preset::Recipe;
use crate::shell::ShellAssembly;
use crate::tiles::scene::Scene;
use crate::tiles::Assembly;
use crate::tiles::Tile;

pub use super::Units;

/// How the assembly's tiles are placed in the stage.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Layout {
    /// One `UsdGeom.PointInstancer` over the prototypes: the smallest file, read natively by
    /// Hydra (usdview, Omniverse), Houdini, Maya and Blender.
    #[default]
    PointInstancer,
    /// One instanceable Xform per tile referencing its prototype (native scene-graph
    /// instancing), for tools that do not read PointInstancers.
    Instanceable,
    /// Every tile as its own Mesh with world-space points, no instancing at all.
    Flat,
}

impl Layout {
    /// Every layout, in the order of [`Layout::NAMES`].
    pub const ALL: [Layout; 3] = [Layout::PointInstancer, Layout::Instanceable, Layout::Flat];

    /// The names accepted by [`Layout::from_name`].
    pub const NAMES: [&'static str; 3] = ["instancer", "instanceable", "flat"];

    /// The name (`instancer`, `instanceable`, `flat`).
    pub fn name(self) -> &'static str {
        Layout::NAMES[self as usize]
    }

    /// The layout of a name, or [`Error::Input`] listing the known ones.
    pub fn from_name(name: &str) -> Result<Layout> {
        Layout::NAMES.iter().position(|n| n.eq_ignore_ascii_case(name)).map(|i| Layout::ALL[i]).ok_or_else(
            || {
                Error::Input(format!(
                    "unknown USD layout '{name}' (expected one of {})",
                    Layout::NAMES.join(" ")
                ))
            },
        )
    }
}

/// Where the assembly came from, recorded in the file as `tessera:*` attributes.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub enum Origin {
    /// Not recorded.
    #[default]
    Unknown,
    /// A preset with every parameter resolved (what `preset::generate` returns).
    Preset(Recipe),
    /// A sites file (control curves or a layer stack).
    Sites {
        /// The file name as given.
        file: String,
        /// The file's JSON text, which reproduces the assembly on its own.
        json: String,
    },
}

/// Options of the USD export.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct UsdOptions {
    /// Model units (`metersPerUnit`); millimetres by default.
    pub units: Units,
    /// Instancing mode; a PointInstancer by default.
    pub layout: Layout,
    /// The recipe recorded in the file.
    pub origin: Origin,
    /// The printing clearance the tiles were shrunk by (0 for none), recorded in the file.
    pub clearance: f64,
}

/// Whether this build can write USD (the `usd` cargo feature): `Ok`, or the
/// [`Error::FeatureDisabled`] that [`write()`] would return, for callers that check before a
/// long job (the CLI) or hide a menu entry (the host add-ons).
pub fn available() -> Result<()> {
    if cfg!(feature = "usd") {
        Ok(())
    } else {
        Err(feature_disabled())
    }
}

fn feature_disabled() -> Error {
    Error::FeatureDisabled {
        what: "USD export".into(),
        feature: "usd",
        hint: "cargo build --release -p tessera-core --features usd --ignore-rust-version".into(),
    }
}

/// Whether `format` is one of the USD formats.
pub fn is_usd(format: Format) -> bool {
    matches!(format, Format::Usda | Format::Usdc)
}

/// Export `assembly` to `path` (`.usda` or `.usdc`, by extension), atomically: the file is
/// built in memory, written to a temporary beside `path` and renamed over it, so a failed or
/// interrupted export never leaves a partial file under `path`.
pub fn write(path: &Path, assembly: &Assembly, options: &UsdOptions) -> Result<()> {
    let format = usd_format(path)?;
    let bytes = to_bytes(format, assembly, options)?;
    super::write_atomic(path, |out| out.write_all(&bytes))
}

/// The file contents of `assembly` in `format` (`Format::Usda` or `Format::Usdc`), for
/// callers that store or send the bytes themselves.
pub fn to_bytes(format: Format, assembly: &Assembly, options: &UsdOptions) -> Result<Vec<u8>> {
    check_options(options)?;
    if !is_usd(format) {
        return Err(Error::Input(format!("{format:?} is not a USD format")));
    }
    let scene = Scene::plan(assembly)?;
    encode(format, &Content::Assembly { assembly, scene: &scene }, options)
}

/// The file contents of a shell in `format`: its congruence classes as prototypes (rows
/// the shell repeats share one), every mapped tile placed, the shell's spec recorded.
pub fn shell_to_bytes(format: Format, shell: &ShellAssembly, options: &UsdOptions) -> Result<Vec<u8>> {
    check_options(options)?;
    if !is_usd(format) {
        return Err(Error::Input(format!("{format:?} is not a USD format")));
    }
    let scene = shell.scene()?;
    encode(format, &Content::Shell { shell, scene: &scene }, options)
}

/// Named meshes (as [`super::write_meshes`] takes them) as a flat USD stage, one Mesh each.
pub(super) fn write_meshes(
    path: &Path,
    format: Format,
    meshes: &[(String, Tile)],
    units: Units,
) -> Result<()> {
    let options = UsdOptions { layout: Layout::Flat, units, ..UsdOptions::default() };
    let bytes = encode(format, &Content::Meshes(meshes), &options)?;
    super::write_atomic(path, |out| out.write_all(&bytes))
}

/// The USD format of `path`'s extension.
fn usd_format(path: &Path) -> Result<Format> {
    let format = Format::from_path(path)?;
    if is_usd(format) {
        Ok(format)
    } else {
        Err(Error::Input(format!("{} is not a .usda or .usdc path", path.display())))
    }
}

fn check_options(options: &UsdOptions) -> Result<()> {
    if !(options.clearance.is_finite() && options.clearance >= 0.0) {
        return Err(Error::Input(format!("USD clearance {} must be a finite gap >= 0", options.clearance)));
    }
    Ok(())
}

/// What a stage is made from.
#[cfg_attr(not(feature = "usd"), allow(dead_code))]
enum Content<'a> {
    /// An assembly with its instancing plan.
    Assembly { assembly: &'a Assembly, scene: &'a Scene },
    /// A shell with its instancing plan.
    Shell { shell: &'a ShellAssembly, scene: &'a Scene },
    /// Named meshes without congruence information (always flat).
    Meshes(&'a [(String, Tile)]),
}

#[cfg(feature = "usd")]
fn encode(format: Format, content: &Content, options: &UsdOptions) -> Result<Vec<u8>> {
    stage::encode(format, content, options)
}

#[cfg(not(feature = "usd"))]
fn encode(_format: Format, _content: &Content, _options: &UsdOptions) -> Result<Vec<u8>> {
    Err(feature_disabled())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::export::fixtures::preset_assembly;

    #[test]
    fn names_round_trip_and_unknown_names_are_input_errors() {
        for units in Units::ALL {
            assert_eq!(Units::from_name(units.name()).ok(), Some(units));
        }
        for layout in Layout::ALL {
            assert_eq!(Layout::from_name(layout.name()).ok(), Some(layout));
        }
        assert_eq!(Units::default().meters_per_unit(), 0.001);
        assert!(matches!(Units::from_name("furlong"), Err(Error::Input(m)) if m.contains("mm cm m in ft")));
        assert!(matches!(Layout::from_name("scatter"), Err(Error::Input(m)) if m.contains("instancer")));
    }

    #[test]
    fn bad_clearance_and_non_usd_paths_are_input_errors_and_write_nothing() {
        let dir = tempfile::tempdir().expect("temp dir");
        let assembly = preset_assembly("hex-quad-hex", 1);
        let bad = UsdOptions { clearance: f64::NAN, ..UsdOptions::default() };
        assert!(matches!(write(&dir.path().join("a.usda"), &assembly, &bad), Err(Error::Input(_))));
        let path = dir.path().join("a.obj");
        assert!(matches!(write(&path, &assembly, &UsdOptions::default()), Err(Error::Input(_))));
        assert!(std::fs::read_dir(dir.path()).expect("readable").next().is_none());
    }
}
