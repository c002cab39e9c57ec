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
//! The geometry plan ([`Scene`]) is plain Rust and always built; writing the file needs the
//! `usd` cargo feature (the `openusd` crate), without which [`write()`] returns
//! [`Error::FeatureDisabled`].

#[cfg(feature = "usd")]
mod stage;

use std::path::Path;

use glam::{DMat3, DQuat, DVec3};
use serde::{Deserialize, Serialize};

use super::Format;
use crate::assembly::{Assembly, RigidMap};
use crate::error::{Error, Result};
use crate::mesh::Tile;
use crate::preset::Recipe;

/// The length one model unit stands for, written as the stage's `metersPerUnit`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Units {
    /// 1 unit = 1 mm (`metersPerUnit = 0.001`), the unit of 3D printing and CAD.
    #[default]
    Millimetres,
    /// 1 unit = 1 cm (`metersPerUnit = 0.01`), the USD default.
    Centimetres,
    /// 1 unit = 1 m (`metersPerUnit = 1`).
    Metres,
    /// 1 unit = 1 inch (`metersPerUnit = 0.0254`).
    Inches,
    /// 1 unit = 1 foot (`metersPerUnit = 0.3048`).
    Feet,
}

impl Units {
    /// Every unit, in the order of [`Units::NAMES`].
    pub const ALL: [Units; 5] =
        [Units::Millimetres, Units::Centimetres, Units::Metres, Units::Inches, Units::Feet];

    /// The short names accepted by [`Units::from_name`] (`mm`, `cm`, `m`, `in`, `ft`).
    pub const NAMES: [&'static str; 5] = ["mm", "cm", "m", "in", "ft"];

    /// The stage's `metersPerUnit` for this unit.
    pub fn meters_per_unit(self) -> f64 {
        match self {
            Units::Millimetres => 0.001,
            Units::Centimetres => 0.01,
            Units::Metres => 1.0,
            Units::Inches => 0.0254,
            Units::Feet => 0.3048,
        }
    }

    /// The short name (`mm`, `cm`, `m`, `in`, `ft`).
    pub fn name(self) -> &'static str {
        Units::NAMES[self as usize]
    }

    /// The unit of a short name, or [`Error::Input`] listing the known ones.
    pub fn from_name(name: &str) -> Result<Units> {
        Units::NAMES.iter().position(|n| n.eq_ignore_ascii_case(name)).map(|i| Units::ALL[i]).ok_or_else(
            || Error::Input(format!("unknown units '{name}' (expected one of {})", Units::NAMES.join(" "))),
        )
    }
}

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

/// One unique tile shape: the mesh of its congruence class's prototype, centred.
#[derive(Clone, Debug, PartialEq)]
pub struct Prototype {
    /// Prim name, `shape_<k>` for class `k`.
    pub name: String,
    /// Index of the prototype tile in the domain.
    pub tile: usize,
    /// Where the local origin of `mesh` lies in the prototype tile's coordinates (its centroid).
    pub centre: DVec3,
    /// The prototype tile moved by `-centre`.
    pub mesh: Tile,
    /// Display colour (linear RGB in `[0, 1]`), one per shape.
    pub color: [f32; 3],
}

/// One placed tile: its prototype and the transform `position + orientation * (scale * p)`
/// that takes the prototype's local points onto the tile's own world-space points, in the
/// order in which a PointInstancer applies it (scale, then orientation, then translation).
#[derive(Clone, Debug, PartialEq)]
pub struct Placement {
    /// Prim / instance name, as [`Assembly::instance_name`].
    pub name: String,
    /// Index into [`Scene::prototypes`].
    pub prototype: usize,
    /// Translation.
    pub position: DVec3,
    /// Proper rotation (unit quaternion, `w >= 0`).
    pub orientation: DQuat,
    /// `(1, 1, 1)`, or `(1, 1, -1)` for a mirror image.
    pub scale: DVec3,
}

impl Placement {
    /// The placed position of a local prototype point.
    pub fn apply(&self, p: DVec3) -> DVec3 {
        self.position + self.orientation * (self.scale * p)
    }

    /// The linear part of the transform (`orientation * diag(scale)`), determinant +-1.
    pub fn linear(&self) -> DMat3 {
        DMat3::from_quat(self.orientation) * DMat3::from_diagonal(self.scale)
    }

    /// Whether the placement mirrors the prototype (negative scale).
    pub fn is_mirror(&self) -> bool {
        self.scale.z < 0.0
    }
}

/// What the stage holds, independent of the file format: prototypes and their placements.
#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    /// One per congruence class, in class order.
    pub prototypes: Vec<Prototype>,
    /// One per placed tile, in [`Assembly::instances`] order.
    pub placements: Vec<Placement>,
}

impl Scene {
    /// Plan the stage of `assembly`: its congruence classes as centred prototypes and every
    /// placed tile as a prototype index with a scale-orient-translate transform.
    pub fn plan(assembly: &Assembly) -> Result<Scene> {
        let shapes = assembly.shape_classes();
        let mut prototypes = Vec::with_capacity(shapes.classes.len());
        // For each domain tile: (class, map from the prototype onto it).
        let mut tile_map: Vec<Option<(usize, RigidMap)>> = vec![None; assembly.tiles.len()];
        for (k, class) in shapes.classes.iter().enumerate() {
            let tile = assembly.tiles.get(class.prototype).ok_or_else(|| {
                Error::Geometry(format!(
                    "shape class {k} names tile {} which does not exist",
                    class.prototype
                ))
            })?;
            let centre = tile.centroid();
            prototypes.push(Prototype {
                name: format!("shape_{k}"),
                tile: class.prototype,
                centre,
                mesh: tile.translated(-centre),
                color: palette(k),
            });
            for &(member, map) in &class.members {
                if let Some(slot) = tile_map.get_mut(member) {
                    *slot = Some((k, map));
                }
            }
        }
        let mut placements = Vec::with_capacity(assembly.tiles.len() * assembly.grid[0] * assembly.grid[1]);
        for instance in assembly.instances() {
            let (k, map) = tile_map[instance.tile].ok_or_else(|| {
                Error::Geometry(format!("tile {} belongs to no shape class", instance.tile))
            })?;
            let (orientation, scale) = decompose(&map.rotation).ok_or_else(|| {
                Error::Geometry(format!(
                    "the map of shape class {k} onto tile {} is not a rigid motion",
                    instance.tile
                ))
            })?;
            let position = map.apply(prototypes[k].centre) + instance.translation;
            placements.push(Placement {
                name: assembly.instance_name(&instance),
                prototype: k,
                position: snap(position, ROUNDING * assembly.domain.size.length()),
                orientation,
                scale,
            });
        }
        Ok(Scene { prototypes, placements })
    }
}

/// Largest deviation from orthogonality (`|M^T M - I|`, entrywise) accepted for a map's
/// rotation: congruence maps come from unit quaternions, so they are orthogonal to rounding.
const ORTHOGONALITY: f64 = 1e-9;

/// Split an orthogonal matrix into a proper rotation and a scale applied first:
/// `m = rotation * diag(1, 1, +-1)`. `None` when `m` is not orthogonal.
fn decompose(m: &DMat3) -> Option<(DQuat, DVec3)> {
    let gram = m.transpose() * *m - DMat3::IDENTITY;
    let off = gram
        .x_axis
        .abs()
        .max_element()
        .max(gram.y_axis.abs().max_element())
        .max(gram.z_axis.abs().max_element());
    if !off.is_finite() || off > ORTHOGONALITY {
        return None;
    }
    let scale = if m.determinant() < 0.0 { DVec3::new(1.0, 1.0, -1.0) } else { DVec3::ONE };
    let rotation = *m * DMat3::from_diagonal(scale);
    let q = DQuat::from_mat3(&rotation).normalize();
    let q = DQuat::from_array(q.to_array().map(|c| if c.abs() < ROUNDING { 0.0 } else { c })).normalize();
    Some((if q.w < 0.0 { -q } else { q }, scale))
}

/// Rounding noise below which a coordinate is written as zero, relative to the magnitude it
/// is compared with (a rotation's unit quaternion; a position's domain diagonal).
const ROUNDING: f64 = 1e-12;

/// `v` with the components of magnitude below `epsilon` set to zero (`-2.8e-16` -> `0`).
fn snap(v: DVec3, epsilon: f64) -> DVec3 {
    DVec3::select(v.abs().cmplt(DVec3::splat(epsilon)), DVec3::ZERO, v)
}

/// A distinct, stable colour for shape `k`: hues a golden angle apart, moderate saturation.
fn palette(k: usize) -> [f32; 3] {
    const GOLDEN: f64 = 0.381_966_011_250_105_1;
    let hue = (0.58 + GOLDEN * k as f64).fract() * 6.0;
    let (s, v) = (0.55, 0.9);
    let c = v * s;
    let x = c * (1.0 - ((hue % 2.0) - 1.0).abs());
    let (r, g, b) = match hue as usize {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    let m = v - c;
    [(r + m) as f32, (g + m) as f32, (b + m) as f32]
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

/// Named meshes (as [`super::write_meshes`] takes them) as a flat USD stage, one Mesh each.
pub(super) fn write_meshes(path: &Path, format: Format, meshes: &[(String, Tile)]) -> Result<()> {
    let options = UsdOptions { layout: Layout::Flat, ..UsdOptions::default() };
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
    use crate::loft::Control;
    use crate::preset::{self, Params};

    fn preset_assembly(name: &str, grid: usize) -> Assembly {
        let (mut assembly, _) =
            preset::generate(name, &Params::new(), Control::default()).expect("preset builds");
        assembly.set_grid(grid, grid).expect("small grid");
        assembly
    }

    /// Largest distance from a placed point to the nearest vertex of `tile`.
    fn set_distance(points: &[DVec3], tile: &Tile) -> f64 {
        points
            .iter()
            .map(|p| tile.vertices.iter().map(|v| v.distance(*p)).fold(f64::INFINITY, f64::min))
            .fold(0.0, f64::max)
    }

    #[test]
    fn placements_take_prototype_points_onto_every_tile() {
        for name in preset::presets().iter().map(|p| p.name).take(6) {
            let assembly = preset_assembly(name, 2);
            let scene = Scene::plan(&assembly).expect("plan");
            let placed = assembly.placed_tiles();
            assert_eq!(scene.placements.len(), placed.len(), "{name}");
            let tolerance = 1e-6 * assembly.domain.size.length();
            for (placement, (tile_name, tile)) in scene.placements.iter().zip(&placed) {
                assert_eq!(&placement.name, tile_name);
                let proto = &scene.prototypes[placement.prototype];
                let points: Vec<DVec3> = proto.mesh.vertices.iter().map(|&p| placement.apply(p)).collect();
                let distance = set_distance(&points, tile);
                assert!(distance < tolerance, "{name} {tile_name}: {distance}");
                assert_eq!(points.len(), tile.vertices.len());
                let det = placement.linear().determinant();
                assert!((det.abs() - 1.0).abs() < 1e-9, "{name} {tile_name}: det {det}");
                // The prototype's triangles keep their winding under a proper map, flip under a mirror.
                let volume = crate::mesh::signed_volume(&points, &proto.mesh.triangles) * det.signum();
                assert!((volume - tile.volume()).abs() < 1e-6 * tile.volume(), "{name} {tile_name}");
            }
        }
    }

    #[test]
    fn prototypes_are_centred_with_one_colour_each() {
        let scene = Scene::plan(&preset_assembly("hex-quad-hex", 1)).expect("plan");
        assert!(!scene.prototypes.is_empty());
        for proto in &scene.prototypes {
            assert!(proto.mesh.centroid().length() < 1e-9, "{}", proto.name);
            assert!(proto.color.iter().all(|c| (0.0..=1.0).contains(c)));
        }
        let mut colors: Vec<[u32; 3]> = scene.prototypes.iter().map(|p| p.color.map(f32::to_bits)).collect();
        colors.sort();
        colors.dedup();
        assert_eq!(colors.len(), scene.prototypes.len());
    }

    #[test]
    fn decompose_splits_mirrors_into_rotation_and_negative_z_scale() {
        let rotation = DMat3::from_quat(DQuat::from_axis_angle(DVec3::new(1.0, 2.0, 3.0).normalize(), 0.7));
        let mirror = rotation * DMat3::from_diagonal(DVec3::new(-1.0, 1.0, 1.0));
        for m in [rotation, mirror, -DMat3::IDENTITY] {
            let (q, s) = decompose(&m).expect("orthogonal");
            let back = DMat3::from_quat(q) * DMat3::from_diagonal(s);
            assert!((back - m).to_cols_array().iter().all(|d| d.abs() < 1e-12), "{m:?}");
            assert!(q.w >= 0.0);
            assert_eq!(s.z < 0.0, m.determinant() < 0.0);
        }
        assert!(decompose(&DMat3::from_diagonal(DVec3::new(2.0, 1.0, 1.0))).is_none());
        assert!(decompose(&DMat3::from_diagonal(DVec3::splat(f64::NAN))).is_none());
    }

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
