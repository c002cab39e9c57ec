//! Placing an assembly in a host scene: one prototype mesh per congruence class, centred on
//! its centroid, and per placed tile the transform that takes the prototype onto it. Every
//! host (USD, Blender, FreeCAD, C++) uses this one plan, so a tile lands at the same place
//! with the same colour everywhere.
//!
//! The convention: a placed tile is `position + orientation * (scale * p)` of its
//! prototype's local points `p`, with `scale = (1, 1, -1)` for a mirror image and
//! `(1, 1, 1)` otherwise. A host that must not use a negative scale (rigid-body physics,
//! CAD solids) instances [`Prototype::mirrored`] (the mesh reflected in local `z = 0`) with
//! the proper motion [`Placement::rigid`] instead; both give the same world points.

use glam::{DMat3, DMat4, DQuat, DVec3};

use crate::error::{Error, Result};
use crate::tiles::{clearance, Assembly, RigidMap, ShapeClasses, Tile, CONGRUENCE_TOLERANCE};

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
    /// Display colour (linear RGB in `[0, 1]`), one per shape: [`palette`] of the class.
    pub color: [f32; 3],
    /// The feature edges of `mesh` (and of [`Prototype::mirrored`], which keeps the vertex
    /// indices): [`Tile::feature_edges`] where faces meet by their neighbour tags, plus
    /// creases by [`Assembly::outline_crease`] (none for a loft, whose twisted faces are
    /// smooth). What every host draws as the tile's outline and shades sharp.
    pub edges: Vec<[u32; 2]>,
}

impl Prototype {
    /// The prototype's mesh reflected in its local plane `z = 0` (`z -> -z`, triangles
    /// reversed so they still face outward): the mesh a host places by [`Placement::rigid`]
    /// for a mirror image, since `rigid * mirrored(p) = position + orientation * (scale * p)`.
    pub fn mirrored(&self) -> Tile {
        let mut mesh = self.mesh.clone();
        for v in &mut mesh.vertices {
            v.z = -v.z;
        }
        for t in &mut mesh.triangles {
            t.swap(1, 2);
        }
        mesh
    }
}

/// One placed tile: its prototype and the transform `position + orientation * (scale * p)`
/// that takes the prototype's local points onto the tile's own world-space points, in the
/// order in which a PointInstancer applies it (scale, then orientation, then translation).
#[derive(Clone, Debug, PartialEq)]
pub struct Placement {
    /// Prim / instance name, as [`Assembly::instance_name`].
    pub name: String,
    /// Index of the placed tile in the domain.
    pub tile: usize,
    /// Grid cell `[gx, gy]` of the placed tile.
    pub cell: [usize; 2],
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

    /// The proper rigid motion (rotation, then translation) that takes the prototype's mesh,
    /// or its [`Prototype::mirrored`] mesh for a mirror image, onto the placed tile: the
    /// transform of a host object that must not carry a negative scale. Column-major, column
    /// vectors (`p' = M p`), as [`DMat4`] stores it.
    pub fn rigid(&self) -> DMat4 {
        DMat4::from_rotation_translation(self.orientation, self.position)
    }

    /// [`Placement::rigid`] as 16 numbers, row-major (`m[4 * row + column]`), the layout of
    /// numpy, FreeCAD's `App.Matrix(*m)` and C++ row-major arrays.
    pub fn rigid_row_major(&self) -> [f64; 16] {
        self.rigid().transpose().to_cols_array()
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
        Scene::plan_with(assembly, &assembly.shape_classes())
    }

    /// [`Scene::plan`] with the congruence classes given: those of the unshrunk tiles for a
    /// shrunk assembly (shrinking commutes with rigid motions, so the classes carry over and
    /// need not be searched again). Errors: [`Error::Geometry`] when `shapes` does not fit
    /// the assembly.
    pub fn plan_with(assembly: &Assembly, shapes: &ShapeClasses) -> Result<Scene> {
        let placed: Vec<Placed> = assembly
            .instances()
            .iter()
            .map(|i| Placed {
                name: assembly.instance_name(i),
                mesh: i.tile,
                tile: i.tile,
                cell: i.cell,
                translation: i.translation,
            })
            .collect();
        plan_tiles(&assembly.tiles, &placed, shapes, assembly.domain.size.length(), assembly.outline_crease())
    }
}

/// One tile to place: its name, the mesh it is a copy of (an index into the tiles) moved by
/// `translation`, its tile in the domain and its grid cell.
pub(crate) struct Placed {
    pub(crate) name: String,
    pub(crate) mesh: usize,
    pub(crate) tile: usize,
    pub(crate) cell: [usize; 2],
    pub(crate) translation: DVec3,
}

/// The scene of `tiles` grouped by `shapes`, placed as `placed`; positions snapped to zero
/// within rounding of `size`; the prototypes' outlines with creases beyond `crease` degrees
/// ([`Assembly::outline_crease`]).
pub(crate) fn plan_tiles(
    tiles: &[Tile],
    placed: &[Placed],
    shapes: &ShapeClasses,
    size: f64,
    crease: Option<f64>,
) -> Result<Scene> {
    let mut prototypes = Vec::with_capacity(shapes.classes.len());
    // For each tile: (class, map from the prototype onto it).
    let mut tile_map: Vec<Option<(usize, RigidMap)>> = vec![None; tiles.len()];
    for (k, class) in shapes.classes.iter().enumerate() {
        let tile = tiles.get(class.prototype).ok_or_else(|| {
            Error::Geometry(format!("shape class {k} names tile {} which does not exist", class.prototype))
        })?;
        let centre = tile.centroid();
        prototypes.push(Prototype {
            name: format!("shape_{k}"),
            tile: class.prototype,
            centre,
            mesh: tile.translated(-centre),
            color: palette(k),
            edges: tile.feature_edges(crease),
        });
        for &(member, map) in &class.members {
            if let Some(slot) = tile_map.get_mut(member) {
                *slot = Some((k, map));
            }
        }
    }
    let mut placements = Vec::with_capacity(placed.len());
    for p in placed {
        let (k, map) = tile_map
            .get(p.mesh)
            .copied()
            .flatten()
            .ok_or_else(|| Error::Geometry(format!("tile {} belongs to no shape class", p.mesh)))?;
        let (orientation, scale) = decompose(&map.rotation).ok_or_else(|| {
            Error::Geometry(format!("the map of shape class {k} onto tile {} is not a rigid motion", p.mesh))
        })?;
        let position = map.apply(prototypes[k].centre) + p.translation;
        placements.push(Placement {
            name: p.name.clone(),
            tile: p.tile,
            cell: p.cell,
            prototype: k,
            position: snap(position, ROUNDING * size),
            orientation,
            scale,
        });
    }
    Ok(Scene { prototypes, placements })
}

impl Scene {
    /// The scene of `assembly` shrunk by the printing clearance `gap`, planned on its printed
    /// shapes: [`clearance::shrink_classes`] of the congruence classes `shapes` (the unshrunk
    /// tiles', [`Assembly::shape_classes`]) shrinks one representative per printed shape and
    /// places it on its members, so each prototype is one shrink and every placement gives
    /// its tile's shrunk mesh ([`clearance::shrink_assembly`]'s, to rounding). A class whose
    /// members touch different sets of neighbours (the corner and inner blocks of a vault)
    /// gives one prototype per set. `gap == 0` is [`Scene::plan_with`]. Errors:
    /// [`Error::Input`] for a bad gap or one too large for a tile (naming the tile);
    /// [`Error::Geometry`] when `shapes` does not fit the assembly.
    pub fn plan_shrunk(assembly: &Assembly, shapes: &ShapeClasses, gap: f64) -> Result<Scene> {
        clearance::check_gap(gap)?;
        if gap == 0.0 {
            return Scene::plan_with(assembly, shapes);
        }
        let tolerance = CONGRUENCE_TOLERANCE * assembly.domain.size.length();
        let (tiles, printed) =
            clearance::shrink_classes(&assembly.tiles, shapes, gap, tolerance, |i| format!("tile {i}"))?;
        let shrunk = Assembly { tiles, ..assembly.clone() };
        Scene::plan_with(&shrunk, &printed)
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

/// The hue distance (fraction of a turn, 50 degrees) [`palette`] keeps from red.
pub const PALETTE_RED_GAP: f64 = 50.0 / 360.0;

/// The one palette of every host: a distinct, stable colour for index `k` (a shape class,
/// a tile or a placed tile, as the host colours them), linear RGB in `[0, 1]` as `f32`
/// (what Blender stores and USD writes): hues a golden angle apart, squeezed into the band
/// [`PALETTE_RED_GAP`] away from red on both sides (red is the hosts' colour of a moving tile,
/// grey of a fixed one, so no tile colour is taken for either), saturation 0.55, value 0.9.
pub fn palette(k: usize) -> [f32; 3] {
    const GOLDEN: f64 = 0.381_966_011_250_105_1;
    let t = (0.58 + GOLDEN * k as f64).fract();
    let hue = (PALETTE_RED_GAP + (1.0 - 2.0 * PALETTE_RED_GAP) * t) * 6.0;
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::export::fixtures::preset_assembly;
    use crate::tiles::CREASE_DEGREES;

    /// No palette colour is near the hosts' analysis colours: red (a moving tile) by hue,
    /// grey (a fixed tile) by saturation; neighbouring indices stay distinct.
    #[test]
    fn palette_keeps_away_from_red_and_grey() {
        for k in 0..10_000 {
            let [r, g, b] = palette(k).map(f64::from);
            let (max, min) = (r.max(g).max(b), r.min(g).min(b));
            assert!((max - min) / max > 0.5, "{k}: too grey");
            // Hue in degrees from the RGB (the standard hexcone formula).
            let h = if max == r {
                60.0 * ((g - b) / (max - min)).rem_euclid(6.0)
            } else if max == g {
                60.0 * ((b - r) / (max - min) + 2.0)
            } else {
                60.0 * ((r - g) / (max - min) + 4.0)
            };
            let from_red = h.min(360.0 - h);
            assert!(from_red >= 50.0 - 1e-3, "{k}: hue {h} is {from_red} degrees from red");
            assert_ne!(palette(k), palette(k + 1));
        }
    }

    /// A prototype's outline: where faces meet by tag, plus creases for polyhedral tiles only
    /// (a loft's slivers would crease); its mirror image, whose feature edges are found on its
    /// own mesh, has the same ones (a reflection keeps angles and the vertex indices).
    #[test]
    fn prototype_outlines_follow_the_faces_and_hold_for_mirror_images() {
        let mut creased = 0;
        for name in
            ["hex-quad-hex", "pent-quad-pent", "scutoid", "hermite", "p4g", "graded", "pa2d", "abeille-flat"]
        {
            let assembly = preset_assembly(name, 1);
            let loft = !assembly.layers.is_empty();
            for (k, proto) in Scene::plan(&assembly).expect("plan").prototypes.iter().enumerate() {
                let by_tags = proto.mesh.feature_edges(None);
                let with_creases = proto.mesh.feature_edges(Some(CREASE_DEGREES));
                assert!(!proto.edges.is_empty(), "{name} shape {k}: no outline");
                assert_eq!(
                    proto.edges,
                    if loft { by_tags.clone() } else { with_creases.clone() },
                    "{name} shape {k}"
                );
                assert!(by_tags.iter().all(|e| with_creases.contains(e)));
                if loft {
                    creased += with_creases.len() - by_tags.len();
                }
                let crease = assembly.outline_crease();
                assert_eq!(proto.mirrored().feature_edges(crease), proto.edges, "{name} shape {k} mirrored");
            }
        }
        // Why lofts take no creases: their smooth faces bend by more than the angle between
        // triangles (hermite's, 752 times in one tile).
        assert!(creased > 0, "no loft face bends beyond the angle: the rule is untested");
    }

    /// A shrunk scene's prototypes (whose triangles can differ from their tiles') carry the
    /// outlines of their own meshes and tags; a loft mapped onto a shell keeps tags only.
    #[test]
    fn shrunk_and_mapped_prototypes_outline_their_own_meshes() {
        let mut changed = 0;
        for name in ["hex-quad-hex", "hermite", "pa2d"] {
            let assembly = preset_assembly(name, 1);
            let crease = assembly.outline_crease();
            let gap = 0.005 * assembly.domain.size.length();
            let scene = Scene::plan_shrunk(&assembly, &assembly.shape_classes(), gap).expect("shrinks");
            for (k, proto) in scene.prototypes.iter().enumerate() {
                changed +=
                    usize::from(proto.mesh.triangles.len() != assembly.tiles[proto.tile].triangles.len());
                assert_eq!(proto.mesh.neighbors.len(), proto.mesh.triangles.len(), "{name} shape {k}");
                assert!(!proto.edges.is_empty());
                assert_eq!(proto.edges, proto.mesh.feature_edges(crease), "{name} shrunk shape {k}");
            }
        }
        assert!(changed > 0, "no shrunk prototype lost triangles: its own tags are untested");
        let loft = preset_assembly("hex-quad-hex", 1);
        let shell: crate::shell::Shell = "cylinder:radius=3".parse().expect("spec");
        let mapped = crate::shell::map_assembly(&loft, &shell, crate::job::Control::default()).expect("maps");
        assert_eq!(mapped.outline_crease, None);
        let mut creased = 0;
        for (k, proto) in mapped.scene().expect("plan").prototypes.iter().enumerate() {
            assert_eq!(proto.edges, proto.mesh.feature_edges(None), "mapped shape {k}");
            creased += proto.mesh.feature_edges(Some(CREASE_DEGREES)).len() - proto.edges.len();
        }
        assert!(creased > 0, "the mapped loft's faces never bend beyond the angle: tags-only is untested");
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
        for name in crate::preset::presets().iter().map(|p| p.name).take(6) {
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
                let volume = crate::tiles::signed_volume(&points, &proto.mesh.triangles) * det.signum();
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
    fn shrunk_prototypes_give_the_shrunk_tiles() {
        let assembly = preset_assembly("scutoid", 1);
        let gap = 0.02;
        let scene = Scene::plan_shrunk(&assembly, &assembly.shape_classes(), gap).expect("shrinks");
        let shrunk = clearance::shrink_assembly(&assembly, gap).expect("shrinks");
        for placement in &scene.placements {
            let proto = &scene.prototypes[placement.prototype];
            let mesh = if placement.is_mirror() { proto.mirrored() } else { proto.mesh.clone() };
            let points: Vec<DVec3> =
                mesh.vertices.iter().map(|&p| placement.rigid().transform_point3(p)).collect();
            // `shrink_assembly` shrinks each class's prototype about its centroid and places
            // it, as the scene does: the same points to rounding, mirror images included.
            let d = set_distance(&points, &shrunk.tiles[placement.tile]);
            assert!(d < 1e-12, "{}: {d} (mirror {})", placement.name, placement.is_mirror());
        }
        assert!(matches!(
            Scene::plan_shrunk(&assembly, &assembly.shape_classes(), -1.0),
            Err(Error::Input(_))
        ));
    }

    #[test]
    fn mirrored_prototypes_placed_rigidly_give_the_tile() {
        // scutoid and pent-quad-pent have mirror-image members.
        let mut mirrors = 0;
        for name in ["pent-quad-pent", "scutoid", "p4g"] {
            let assembly = preset_assembly(name, 1);
            let scene = Scene::plan(&assembly).expect("plan");
            for placement in &scene.placements {
                let proto = &scene.prototypes[placement.prototype];
                let mesh = if placement.is_mirror() { proto.mirrored() } else { proto.mesh.clone() };
                mirrors += usize::from(placement.is_mirror());
                let m = placement.rigid();
                assert!((m.determinant() - 1.0).abs() < 1e-12);
                let points: Vec<DVec3> = mesh.vertices.iter().map(|&p| m.transform_point3(p)).collect();
                let tile = &assembly.tiles[placement.tile];
                assert!(set_distance(&points, tile) < 1e-9, "{name} {}", placement.name);
                let volume = crate::tiles::signed_volume(&points, &mesh.triangles);
                assert!((volume - tile.volume()).abs() < 1e-9, "{name} {}: {volume}", placement.name);
                let r = placement.rigid_row_major();
                let q = DVec3::new(0.3, -0.2, 0.1);
                let by_rows = DVec3::new(
                    r[0] * q.x + r[1] * q.y + r[2] * q.z + r[3],
                    r[4] * q.x + r[5] * q.y + r[6] * q.z + r[7],
                    r[8] * q.x + r[9] * q.y + r[10] * q.z + r[11],
                );
                assert!((by_rows - m.transform_point3(q)).length() < 1e-12);
            }
        }
        assert!(mirrors > 0, "no preset of the test has a mirror image");
    }
}
