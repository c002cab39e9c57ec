//! Block assemblies for the analyses: the blocks (names, volumes, centroids, free faces) and
//! the planar contact polygons between them (their convex hull corners are the contact
//! points), built from a generated [`Assembly`] or from any closed meshes a user brings
//! ([`Blocks::from_meshes`], [`Blocks::from_obj`]).
//!
//! A contact polygon is the convex hull of where two blocks touch in one plane. For rigid
//! blocks that is exact, not an approximation: a compressive force anywhere in the region and
//! one at a point of its hull give the same set of resultant wrenches (a point of the hull is
//! a convex combination of points of the region, and the wrench is linear in the point), and
//! non-penetration is affine along the plane.

use std::collections::HashMap;
use std::path::Path;

use glam::{DVec2, DVec3};
use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::geom;
use crate::shell::ShellAssembly;
use crate::tiles::{Assembly, Neighbor, Tile};

/// Largest distance (relative to `ℓ`) of a triangle's vertices from a contact polygon's plane
/// for the triangle to join it: far above the rounding of unwrapped coordinates, far below
/// the chord tolerance of a curved loft interface.
pub const PLANE_TOLERANCE: f64 = 1e-9;
/// Largest `1 - cos` of the angle between a triangle's normal and a contact polygon's normal
/// for the triangle to join it (about 1.4e-6 rad).
pub const NORMAL_TOLERANCE: f64 = 1e-12;
/// Largest normalised cross product of three hull candidates that still counts as collinear.
pub(crate) const COLLINEAR: f64 = 1e-12;
/// Default contact tolerance of user meshes, relative to the diagonal of the whole
/// assembly's bounds: two faces touch when they are this close and face each other. Meshes
/// written with 6 decimals (Blender's OBJ) are far inside it.
pub const MESH_TOLERANCE: f64 = 1e-5;
/// Distance (relative to the largest tile diagonal) within which a block that does not tile
/// reaches the assembly's outer bounds, and so belongs to its outline (its frame).
const OUTLINE_REACH: f64 = 1e-9;
/// Largest angle (radians) between a face normal and the reverse of another's for the two to
/// face each other in a user mesh.
pub const MESH_ANGLE: f64 = 1e-3;

/// A planar contact polygon of one domain tile, in domain coordinates.
#[derive(Clone, Debug)]
pub(crate) struct Piece {
    pub(crate) id: usize,
    pub(crate) offset: [i32; 3],
    pub(crate) normal: DVec3,
    pub(crate) points: Vec<DVec3>,
}

/// A contact polygon between two blocks (`a < b`), normal out of `a`.
#[derive(Clone, Debug)]
pub(crate) struct Contact {
    pub(crate) a: usize,
    pub(crate) b: usize,
    pub(crate) normal: DVec3,
    /// Corners, counter-clockwise about the normal.
    pub(crate) points: Vec<DVec3>,
}

/// A face of a block that touches no other block (where a pressure can act).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Face {
    pub(crate) normal: DVec3,
    pub(crate) area: f64,
    pub(crate) centroid: DVec3,
}

/// One closed, outward-oriented triangle mesh of a user's assembly.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MeshBlock {
    /// The block's name (an OBJ object or group name).
    pub name: String,
    /// Vertex positions.
    pub vertices: Vec<DVec3>,
    /// Vertex index triples, counter-clockwise seen from outside (blocks wound the other way
    /// round are turned).
    pub triangles: Vec<[u32; 3]>,
}

impl MeshBlock {
    /// The axis-aligned box `[lo, hi]` as a closed, outward block of 12 triangles (a ground
    /// slab, a support, a test block).
    pub fn cuboid(name: impl Into<String>, lo: DVec3, hi: DVec3) -> MeshBlock {
        let vertices = (0..8)
            .map(|k| {
                DVec3::new(
                    if k & 1 == 0 { lo.x } else { hi.x },
                    if k & 2 == 0 { lo.y } else { hi.y },
                    if k & 4 == 0 { lo.z } else { hi.z },
                )
            })
            .collect();
        let quads = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];
        let triangles = quads.iter().flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]]).collect();
        MeshBlock { name: name.into(), vertices, triangles }
    }
}

/// The blocks of an assembly and the contact polygons between them: what the interlocking
/// and equilibrium analyses work on.
#[derive(Clone, Debug)]
pub struct Blocks {
    pub(crate) names: Vec<String>,
    /// Centres of the blocks' bounding boxes (the interlocking twists' reference points).
    pub(crate) references: Vec<DVec3>,
    pub(crate) centroids: Vec<DVec3>,
    pub(crate) volumes: Vec<f64>,
    /// The grid cell of each block (generated assemblies only).
    pub(crate) cells: Option<(Vec<[usize; 2]>, [usize; 2])>,
    pub(crate) contacts: Vec<Contact>,
    /// Blocks with an interface whose neighbour is outside the grid; when none has one (the
    /// blocks do not tile), those reaching the assembly's outer bounds in x or y.
    pub(crate) boundary: Vec<bool>,
    /// Per block, its faces that touch no other block.
    pub(crate) faces: Vec<Vec<Face>>,
    /// Per block, the lowest z of its faces on the outline of the grid (interfaces whose
    /// neighbour is outside it); `None` without one (and for meshes).
    pub(crate) outline_low: Vec<Option<f64>>,
    /// Per grid axis, whether the grid closes on itself (a shell's full turn): no ring there.
    pub(crate) closed: [bool; 2],
    /// The length unit `ℓ`: the largest block's bounding-box diagonal.
    pub(crate) length: f64,
    /// The blocks' meshes, for [`Blocks::surfaces`].
    pub(crate) shapes: Shapes,
}

/// Where the blocks' meshes are.
#[derive(Clone, Debug)]
pub(crate) enum Shapes {
    /// A generated assembly: the domain's tiles and, per block, its tile and translation.
    Tiles { tiles: std::sync::Arc<Vec<Tile>>, placed: Vec<(usize, DVec3)> },
    /// A user's meshes (welded, outward) and, per block, `(triangle, other block)` for every
    /// triangle that touches another block.
    #[allow(clippy::type_complexity)]
    Meshes { meshes: Vec<(Vec<DVec3>, Vec<[u32; 3]>)>, partners: Vec<Vec<(u32, u32)>> },
}

impl Blocks {
    /// The block names, in block order (an assembly's instance names, or the meshes' names).
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// How many contact polygons there are.
    pub fn contact_count(&self) -> usize {
        self.contacts.len()
    }

    /// The contact polygons as `(a, b, normal out of a, corners)`, block indices `a < b`.
    pub fn contact_polygons(&self) -> impl Iterator<Item = (usize, usize, DVec3, &[DVec3])> {
        self.contacts.iter().map(|c| (c.a, c.b, c.normal, c.points.as_slice()))
    }

    /// Volume of every block.
    pub fn volumes(&self) -> &[f64] {
        &self.volumes
    }

    /// Centroid of every block.
    pub fn centroids(&self) -> &[DVec3] {
        &self.centroids
    }

    /// The blocks of a generated assembly: every placed tile of its grid, the interfaces the
    /// generator tagged ([`Neighbor::Tile`]) as contacts.
    ///
    /// Errors: [`Error::NoTiles`] for an empty assembly.
    pub fn from_assembly(assembly: &Assembly) -> Result<Blocks> {
        let instances = assembly.instances();
        if instances.is_empty() {
            return Err(Error::NoTiles);
        }
        let length = largest_diagonal(assembly.tiles.iter().map(Tile::bounds));
        if length <= 0.0 {
            return Err(Error::NoTiles);
        }
        let per_tile: Vec<Vec<Piece>> = assembly.tiles.par_iter().map(|t| pieces(t, length)).collect();
        let free_faces: Vec<Vec<Face>> = assembly.tiles.par_iter().map(free_faces_of_tile).collect();
        let [nx, ny] = assembly.grid;
        let tiles = assembly.tiles.len();
        let index = |tile: usize, gx: usize, gy: usize| (gy * nx + gx) * tiles + tile;
        let mut boundary = vec![false; instances.len()];
        let mut out = Vec::new();
        for (a, inst) in instances.iter().enumerate() {
            for piece in &per_tile[inst.tile] {
                let gx = inst.cell[0] as i64 + i64::from(piece.offset[0]);
                let gy = inst.cell[1] as i64 + i64::from(piece.offset[1]);
                let inside = piece.offset[2] == 0
                    && piece.id < tiles
                    && (0..nx as i64).contains(&gx)
                    && (0..ny as i64).contains(&gy);
                if !inside {
                    boundary[a] = true;
                    continue;
                }
                let b = index(piece.id, gx as usize, gy as usize);
                if a < b {
                    out.push(Contact {
                        a,
                        b,
                        normal: piece.normal,
                        points: piece.points.iter().map(|&p| p + inst.translation).collect(),
                    });
                }
            }
        }
        // Blocks that do not tile (nothing crosses the outline: abeille-flat's vault) have
        // their outline where they reach the assembly's outer bounds in x or y: the frame.
        if !boundary.contains(&true) {
            let placed: Vec<(DVec3, DVec3)> = instances
                .iter()
                .map(|i| {
                    let (lo, hi) = assembly.tiles[i.tile].bounds();
                    (lo + i.translation, hi + i.translation)
                })
                .collect();
            let (lo, hi) = placed
                .iter()
                .fold((DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)), |(a, b), &(l, h)| {
                    (a.min(l), b.max(h))
                });
            let reach = OUTLINE_REACH * length;
            for (a, (l, h)) in placed.iter().enumerate() {
                boundary[a] =
                    l.x <= lo.x + reach || l.y <= lo.y + reach || h.x >= hi.x - reach || h.y >= hi.y - reach;
            }
        }
        let names = instances.iter().map(|i| assembly.instance_name(i)).collect();
        let references = instances
            .iter()
            .map(|i| {
                let (lo, hi) = assembly.tiles[i.tile].bounds();
                0.5 * (lo + hi) + i.translation
            })
            .collect();
        let centroids: Vec<DVec3> = assembly.tiles.iter().map(Tile::centroid).collect();
        let volumes: Vec<f64> = assembly.tiles.iter().map(Tile::volume).collect();
        // Faces on the outline of the grid (an interface to a tile outside it) are free too.
        let mut faces: Vec<Vec<Face>> = Vec::with_capacity(instances.len());
        let mut outline_low: Vec<Option<f64>> = vec![None; instances.len()];
        for (n, inst) in instances.iter().enumerate() {
            let tile = &assembly.tiles[inst.tile];
            let mut own: Vec<Face> = free_faces[inst.tile]
                .iter()
                .map(|f| Face { centroid: f.centroid + inst.translation, ..*f })
                .collect();
            for (t, neighbor) in tile.triangles.iter().zip(&tile.neighbors) {
                let Neighbor::Tile { id, offset } = *neighbor else { continue };
                let gx = inst.cell[0] as i64 + i64::from(offset[0]);
                let gy = inst.cell[1] as i64 + i64::from(offset[1]);
                let inside = offset[2] == 0
                    && id < tiles
                    && (0..nx as i64).contains(&gx)
                    && (0..ny as i64).contains(&gy);
                if !inside {
                    let corners = t.map(|i| tile.vertices[i as usize] + inst.translation);
                    let low = corners.iter().map(|p| p.z).fold(f64::INFINITY, f64::min);
                    outline_low[n] = Some(outline_low[n].map_or(low, |l: f64| l.min(low)));
                    if let Some(f) = face(corners) {
                        own.push(f);
                    }
                }
            }
            faces.push(own);
        }
        Ok(Blocks {
            names,
            references,
            centroids: instances.iter().map(|i| centroids[i.tile] + i.translation).collect(),
            volumes: instances.iter().map(|i| volumes[i.tile]).collect(),
            cells: Some((instances.iter().map(|i| i.cell).collect(), assembly.grid)),
            contacts: out,
            boundary,
            faces,
            outline_low,
            closed: [false; 2],
            length,
            shapes: Shapes::Tiles {
                tiles: std::sync::Arc::new(assembly.tiles.clone()),
                placed: instances.iter().map(|i| (i.tile, i.translation)).collect(),
            },
        })
    }

    /// The blocks of a shell ([`ShellAssembly`]): every mapped tile, the interfaces of the
    /// flat assembly (across a closed seam too) as contacts, one contact polygon per group of
    /// coplanar interface triangles (a curved interface is many).
    ///
    /// Errors: [`Error::NoTiles`] for an empty shell.
    pub fn from_shell(shell: &ShellAssembly) -> Result<Blocks> {
        let count = shell.tiles.len();
        let length = largest_diagonal(shell.tiles.iter().map(Tile::bounds));
        if count == 0 || length <= 0.0 {
            return Err(Error::NoTiles);
        }
        let per_tile: Vec<Vec<Piece>> = shell.tiles.par_iter().map(|t| pieces(t, length)).collect();
        let mut contacts = Vec::new();
        let mut boundary = vec![false; count];
        for (a, tile_pieces) in per_tile.iter().enumerate() {
            for piece in tile_pieces {
                match shell.partner(a, Neighbor::Tile { id: piece.id, offset: piece.offset }) {
                    None => boundary[a] = true,
                    Some(b) if a < b => {
                        contacts.push(Contact { a, b, normal: piece.normal, points: piece.points.clone() })
                    }
                    Some(_) => {}
                }
            }
        }
        let mut faces = Vec::with_capacity(count);
        let mut outline_low = vec![None; count];
        let mut partners: Vec<Vec<(u32, u32)>> = vec![Vec::new(); count];
        for (a, tile) in shell.tiles.iter().enumerate() {
            let mut own = Vec::new();
            for (t, (tri, &neighbor)) in tile.triangles.iter().zip(&tile.neighbors).enumerate() {
                let corners = tri.map(|i| tile.vertices[i as usize]);
                match shell.partner(a, neighbor) {
                    Some(b) => partners[a].push((t as u32, b as u32)),
                    None => {
                        if matches!(neighbor, Neighbor::Tile { .. }) {
                            let low = corners.iter().map(|p| p.z).fold(f64::INFINITY, f64::min);
                            outline_low[a] = Some(outline_low[a].map_or(low, |l: f64| l.min(low)));
                        }
                        own.extend(face(corners));
                    }
                }
            }
            faces.push(own);
        }
        let references = shell
            .tiles
            .iter()
            .map(|t| {
                let (lo, hi) = t.bounds();
                0.5 * (lo + hi)
            })
            .collect();
        Ok(Blocks {
            names: shell.names.clone(),
            references,
            centroids: shell.tiles.iter().map(Tile::centroid).collect(),
            volumes: shell.tiles.iter().map(Tile::volume).collect(),
            cells: Some((shell.instances.iter().map(|i| i.cell).collect(), shell.grid)),
            contacts,
            boundary,
            faces,
            outline_low,
            closed: shell.map.closed,
            length,
            shapes: Shapes::Meshes {
                meshes: shell.tiles.iter().map(|t| (t.vertices.clone(), t.triangles.clone())).collect(),
                partners,
            },
        })
    }

    /// The blocks of closed meshes a user brings (modelled in Blender, FreeCAD...): contacts
    /// are where faces of two blocks lie in one plane (within `tolerance`, relative to the
    /// diagonal of the assembly's bounds; [`MESH_TOLERANCE`] when `None`), face each other
    /// and overlap.
    ///
    /// Errors ([`Error::Mesh`], naming the block): no blocks, two blocks of one name, a block
    /// that is not a closed, 2-manifold solid of positive volume, an index past its vertices,
    /// a non-finite coordinate, two blocks that overlap (a face of one runs inside the
    /// other).
    pub fn from_meshes(blocks: Vec<MeshBlock>, tolerance: Option<f64>) -> Result<Blocks> {
        let relative = tolerance.unwrap_or(MESH_TOLERANCE);
        if !(relative.is_finite() && relative > 0.0 && relative < 0.1) {
            return Err(Error::Mesh {
                block: String::new(),
                reason: format!("contact tolerance {relative} must be a number above 0 and below 0.1"),
            });
        }
        if blocks.is_empty() {
            return Err(Error::Mesh {
                block: String::new(),
                reason: "no blocks (no object with faces)".into(),
            });
        }
        let mut seen = HashMap::new();
        for (i, b) in blocks.iter().enumerate() {
            if let Some(j) = seen.insert(b.name.as_str(), i) {
                return Err(Error::Mesh {
                    block: b.name.clone(),
                    reason: format!("blocks {j} and {i} have the same name"),
                });
            }
        }
        let solids: Vec<Solid> = blocks.into_iter().map(Solid::new).collect::<Result<_>>()?;
        let (lo, hi) = solids
            .iter()
            .fold((DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)), |(lo, hi), s| {
                (lo.min(s.lo), hi.max(s.hi))
            });
        let tol = relative * (hi - lo).length();
        let length = largest_diagonal(solids.iter().map(|s| (s.lo, s.hi)));
        let count = solids.len();
        let pairs: Vec<(usize, usize)> = (0..count)
            .flat_map(|i| (i + 1..count).map(move |j| (i, j)))
            .filter(|&(i, j)| {
                let (a, b) = (&solids[i], &solids[j]);
                (a.lo - DVec3::splat(tol)).cmple(b.hi).all() && (b.lo - DVec3::splat(tol)).cmple(a.hi).all()
            })
            .collect();
        let found: Vec<Result<Touch>> = pairs.par_iter().map(|&(i, j)| touch(&solids, i, j, tol)).collect();
        let mut contacts = Vec::new();
        let mut touching: Vec<Vec<bool>> = solids.iter().map(|s| vec![false; s.triangles.len()]).collect();
        let mut partners: Vec<Vec<(u32, u32)>> = vec![Vec::new(); count];
        for (result, &(i, j)) in found.into_iter().zip(&pairs) {
            let (c, used) = result?;
            contacts.extend(c);
            for (block, t) in used {
                touching[block][t] = true;
                let other = if block == i { j } else { i };
                partners[block].push((t as u32, other as u32));
            }
        }
        let faces = solids
            .iter()
            .zip(&touching)
            .map(|(s, used)| {
                s.triangles
                    .iter()
                    .zip(used)
                    .filter(|(_, &u)| !u)
                    .filter_map(|(t, _)| face(t.map(|i| s.vertices[i as usize])))
                    .collect()
            })
            .collect();
        Ok(Blocks {
            names: solids.iter().map(|s| s.name.clone()).collect(),
            references: solids.iter().map(|s| 0.5 * (s.lo + s.hi)).collect(),
            centroids: solids.iter().map(|s| s.centroid).collect(),
            volumes: solids.iter().map(|s| s.volume).collect(),
            cells: None,
            contacts,
            boundary: vec![false; count],
            faces,
            outline_low: vec![None; count],
            closed: [false; 2],
            length,
            shapes: Shapes::Meshes {
                meshes: solids.into_iter().map(|s| (s.vertices, s.triangles)).collect(),
                partners,
            },
        })
    }

    /// The blocks of an OBJ file: one block per object (`o`) or group (`g`); faces before
    /// the first name form a block named after the file. Polygons are triangulated (ear
    /// clipping in their plane). See [`Blocks::from_meshes`] for the contacts and errors;
    /// a malformed line is an [`Error::Input`] naming the file and line.
    pub fn from_obj(path: &Path, tolerance: Option<f64>) -> Result<Blocks> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| Error::Input(format!("cannot read {}: {e}", path.display())))?;
        let stem =
            path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "block".into());
        let blocks = parse_obj(&text, &stem).map_err(|e| e.in_file(path))?;
        Blocks::from_meshes(blocks, tolerance)
    }
}

fn largest_diagonal(bounds: impl Iterator<Item = (DVec3, DVec3)>) -> f64 {
    bounds.map(|(lo, hi)| (hi - lo).length()).filter(|d| d.is_finite()).fold(0.0, f64::max)
}

/// The face of a triangle, `None` when degenerate.
fn face([a, b, c]: [DVec3; 3]) -> Option<Face> {
    let cross = (b - a).cross(c - a);
    let area2 = cross.length();
    (area2 > 0.0).then(|| Face { normal: cross / area2, area: 0.5 * area2, centroid: (a + b + c) / 3.0 })
}

/// The caps of a tile (faces that touch no tile of any cell).
fn free_faces_of_tile(tile: &Tile) -> Vec<Face> {
    tile.triangles
        .iter()
        .zip(&tile.neighbors)
        .filter(|(_, n)| !matches!(n, Neighbor::Tile { .. }))
        .filter_map(|(t, _)| face(t.map(|i| tile.vertices[i as usize])))
        .collect()
}

/// The contact polygons of one domain tile: its interface triangles grouped by neighbour and
/// plane, each group reduced to the corners of its convex hull.
pub(crate) fn pieces(tile: &Tile, length: f64) -> Vec<Piece> {
    let mut out: Vec<(Piece, f64, Vec<u32>)> = Vec::new();
    for (t, neighbor) in tile.triangles.iter().zip(&tile.neighbors) {
        let Neighbor::Tile { id, offset } = *neighbor else { continue };
        let [a, b, c] = t.map(|i| tile.vertices[i as usize]);
        let cross = (b - a).cross(c - a);
        let area2 = cross.length();
        if area2 <= 1e-24 * length * length {
            continue;
        }
        let normal = cross / area2;
        let fits = |p: &(Piece, f64, Vec<u32>)| {
            p.0.id == id
                && p.0.offset == offset
                && p.0.normal.dot(normal) >= 1.0 - NORMAL_TOLERANCE
                && [a, b, c].iter().all(|v| (p.0.normal.dot(*v) - p.1).abs() <= PLANE_TOLERANCE * length)
        };
        let k = match out.iter().position(fits) {
            Some(k) => k,
            None => {
                out.push((Piece { id, offset, normal, points: Vec::new() }, normal.dot(a), Vec::new()));
                out.len() - 1
            }
        };
        out[k].2.extend_from_slice(t);
    }
    out.into_iter()
        .map(|(mut piece, _, mut indices)| {
            indices.sort_unstable();
            indices.dedup();
            let points: Vec<DVec3> = indices.iter().map(|&i| tile.vertices[i as usize]).collect();
            piece.points = hull_in_plane(&points, piece.normal, length);
            piece
        })
        .collect()
}

/// The corners of the convex hull of coplanar `points` (normal `normal`), counter-clockwise
/// about the normal, collinear points dropped (Andrew's monotone chain).
pub(crate) fn hull_in_plane(points: &[DVec3], normal: DVec3, length: f64) -> Vec<DVec3> {
    if points.len() <= 3 {
        return points.to_vec();
    }
    let (e1, e2) = normal.any_orthonormal_pair();
    let flat: Vec<DVec2> = points.iter().map(|p| DVec2::new(p.dot(e1), p.dot(e2))).collect();
    let hull = geom::convex_hull(&flat, COLLINEAR * length * length);
    if hull.len() < 3 {
        // Degenerate (all collinear): keep the extreme points (the first lowest, the last
        // highest in (x, y) order).
        let cmp =
            |a: &usize, b: &usize| flat[*a].x.total_cmp(&flat[*b].x).then(flat[*a].y.total_cmp(&flat[*b].y));
        let (lo, hi) = ((0..flat.len()).min_by(cmp), (0..flat.len()).max_by(cmp));
        return [lo, hi].into_iter().flatten().map(|i| points[i]).collect();
    }
    hull.iter().map(|&i| points[i]).collect()
}

/// A checked user block.
struct Solid {
    name: String,
    vertices: Vec<DVec3>,
    triangles: Vec<[u32; 3]>,
    normals: Vec<DVec3>,
    lo: DVec3,
    hi: DVec3,
    volume: f64,
    centroid: DVec3,
}

impl Solid {
    /// Weld equal positions, check closed / manifold / volume, turn inward blocks outward.
    fn new(block: MeshBlock) -> Result<Solid> {
        let bad = |reason: String| Error::Mesh { block: block.name.clone(), reason };
        if let Some(v) = block.vertices.iter().find(|v| !v.is_finite()) {
            return Err(bad(format!("vertex ({}, {}, {}) is not finite", v.x, v.y, v.z)));
        }
        if block.triangles.len() < 4 {
            return Err(bad(format!("{} triangles cannot close a solid", block.triangles.len())));
        }
        let mut weld: HashMap<[u64; 3], u32> = HashMap::new();
        let mut vertices = Vec::new();
        let mut map = Vec::with_capacity(block.vertices.len());
        for v in &block.vertices {
            let key = [v.x, v.y, v.z].map(|c| (c + 0.0).to_bits());
            let id = *weld.entry(key).or_insert_with(|| {
                vertices.push(*v);
                (vertices.len() - 1) as u32
            });
            map.push(id);
        }
        let mut triangles = Vec::with_capacity(block.triangles.len());
        for t in &block.triangles {
            if let Some(&i) = t.iter().find(|&&i| i as usize >= map.len()) {
                return Err(bad(format!("index {i} past its {} vertices", map.len())));
            }
            let t = t.map(|i| map[i as usize]);
            if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
                continue; // a sliver that welding collapsed: no area, no edge of the surface
            }
            triangles.push(t);
        }
        let probe = Tile { vertices: vertices.clone(), triangles: triangles.clone(), neighbors: Vec::new() };
        let check = probe.check();
        if !check.closed {
            return Err(bad("is not closed (an edge is not shared by exactly two faces, once each way): a solid is needed".into()));
        }
        if !check.manifold {
            return Err(bad("is not 2-manifold (faces around a vertex do not form one fan)".into()));
        }
        if check.components != 1 {
            return Err(bad(format!("has {} separate pieces: give each its own object", check.components)));
        }
        let mut volume = check.volume;
        if volume < 0.0 {
            for t in &mut triangles {
                t.swap(1, 2);
            }
            volume = -volume;
        }
        let (lo, hi) = probe.bounds();
        if volume <= 1e-12 * (hi - lo).length().powi(3) {
            return Err(bad(format!("encloses no volume ({volume:e})")));
        }
        let probe = Tile { vertices, triangles, neighbors: Vec::new() };
        let centroid = probe.centroid();
        let normals = probe
            .triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| probe.vertices[i as usize]);
                (b - a).cross(c - a).normalize_or_zero()
            })
            .collect();
        Ok(Solid {
            name: block.name,
            vertices: probe.vertices,
            triangles: probe.triangles,
            normals,
            lo,
            hi,
            volume,
            centroid,
        })
    }

    fn corners(&self, t: usize) -> [DVec3; 3] {
        self.triangles[t].map(|i| self.vertices[i as usize])
    }

    /// Points `depth` inside the surface: behind every face centre, edge midpoint and corner
    /// along the inward (area-weighted) normal there.
    fn probes(&self, depth: f64) -> Vec<DVec3> {
        let mut vertex_normal = vec![DVec3::ZERO; self.vertices.len()];
        let mut edges: HashMap<(u32, u32), DVec3> = HashMap::new();
        let mut out = Vec::with_capacity(3 * self.triangles.len());
        for (t, tri) in self.triangles.iter().enumerate() {
            let [p, q, r] = self.corners(t);
            let weighted = (q - p).cross(r - p);
            out.push((p + q + r) / 3.0 - depth * self.normals[t]);
            for k in 0..3 {
                let (u, v) = (tri[k], tri[(k + 1) % 3]);
                vertex_normal[u as usize] += weighted;
                *edges.entry((u.min(v), u.max(v))).or_default() += weighted;
            }
        }
        let mut edge_list: Vec<_> = edges.into_iter().collect();
        edge_list.sort_by_key(|(k, _)| *k);
        for ((u, v), n) in edge_list {
            let mid = 0.5 * (self.vertices[u as usize] + self.vertices[v as usize]);
            out.push(mid - depth * n.normalize_or_zero());
        }
        for (v, n) in self.vertices.iter().zip(&vertex_normal) {
            out.push(*v - depth * n.normalize_or_zero());
        }
        out
    }

    /// Winding number of the surface about `p` (1 inside, 0 outside).
    fn winding(&self, p: DVec3) -> f64 {
        let mut total = 0.0;
        for t in 0..self.triangles.len() {
            let [a, b, c] = self.corners(t).map(|v| v - p);
            let (la, lb, lc) = (a.length(), b.length(), c.length());
            let numerator = a.dot(b.cross(c));
            let denominator = la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb;
            total += 2.0 * numerator.atan2(denominator);
        }
        total / (4.0 * std::f64::consts::PI)
    }
}

/// The contacts between solids `i < j` and the triangles of either that take part, or an
/// overlap error.
type Touch = (Vec<Contact>, Vec<(usize, usize)>);

fn touch(solids: &[Solid], i: usize, j: usize, tol: f64) -> Result<Touch> {
    let (a, b) = (&solids[i], &solids[j]);
    // Overlap: a point just inside one block (behind a face centre, an edge midpoint or a
    // corner, along the surface's inward normal there) lies inside the other.
    for (x, y) in [(a, b), (b, a)] {
        // Deep enough to clear the contact tolerance, shallow enough not to pass through a
        // thin block.
        let depth = 2.0 * tol;
        let (lo, hi) = (y.lo - DVec3::splat(tol), y.hi + DVec3::splat(tol));
        for inner in x.probes(depth) {
            if lo.cmple(inner).all() && inner.cmple(hi).all() && y.winding(inner) > 0.5 {
                return Err(Error::Mesh {
                    block: x.name.clone(),
                    reason: format!(
                        "overlaps block {}: the point ({:.6}, {:.6}, {:.6}) just inside it is inside {}",
                        y.name, inner.x, inner.y, inner.z, y.name
                    ),
                });
            }
        }
    }
    let cos = MESH_ANGLE.cos();
    // Planes of a's faces (clusters of triangles), each with its triangles.
    let planes = cluster(a, tol);
    let mut contacts = Vec::new();
    let mut used = Vec::new();
    for (normal, offset, members) in planes {
        let (e1, e2) = normal.any_orthonormal_pair();
        let flat = |v: DVec3| DVec2::new(v.dot(e1), v.dot(e2));
        let mut points: Vec<DVec2> = Vec::new();
        let mut hit_a = Vec::new();
        let mut hit_b = Vec::new();
        for tb in 0..b.triangles.len() {
            if b.normals[tb].dot(normal) > -cos {
                continue;
            }
            let cb = b.corners(tb);
            if cb.iter().any(|v| (v.dot(normal) - offset).abs() > tol) {
                continue;
            }
            let pb = counter_clockwise(cb.iter().map(|&v| flat(v)).collect());
            let mut touched = false;
            for &ta in &members {
                let pa = counter_clockwise(a.corners(ta).iter().map(|&v| flat(v)).collect());
                let clip = clip_convex(&pa, &pb);
                if polygon_area(&clip) > tol * tol {
                    touched = true;
                    hit_a.push(ta);
                    points.extend(clip);
                }
            }
            if touched {
                hit_b.push(tb);
            }
        }
        // Snap to a grid of the tolerance for the hull: clipped corners that should coincide
        // differ by rounding, and a monotone chain fed jittered points along an edge can
        // drop a true corner. The corners kept are the unsnapped points.
        let mut snapped: Vec<(DVec2, DVec2)> =
            points.iter().map(|p| ((*p / tol).round() * tol, *p)).collect();
        snapped.sort_by(|a, b| a.0.x.total_cmp(&b.0.x).then(a.0.y.total_cmp(&b.0.y)));
        snapped.dedup_by(|a, b| a.0 == b.0);
        if snapped.len() >= 3 {
            let grid: Vec<DVec2> = snapped.iter().map(|s| s.0).collect();
            let hull = geom::convex_hull(&grid, 0.0);
            if hull.len() >= 3 {
                let hull = hull
                    .iter()
                    .map(|&k| e1 * snapped[k].1.x + e2 * snapped[k].1.y + normal * offset)
                    .collect();
                contacts.push(Contact { a: i, b: j, normal, points: hull });
                used.extend(hit_a.into_iter().map(|t| (i, t)));
                used.extend(hit_b.into_iter().map(|t| (j, t)));
            }
        }
    }
    Ok((contacts, used))
}

/// The triangles of a solid grouped by plane: `(unit normal, offset, triangles)`.
fn cluster(solid: &Solid, tol: f64) -> Vec<(DVec3, f64, Vec<usize>)> {
    let cos = MESH_ANGLE.cos();
    let mut out: Vec<(DVec3, f64, Vec<usize>)> = Vec::new();
    for t in 0..solid.triangles.len() {
        let n = solid.normals[t];
        if n == DVec3::ZERO {
            continue;
        }
        let corners = solid.corners(t);
        let fits = |(m, d, _): &(DVec3, f64, Vec<usize>)| {
            m.dot(n) >= cos && corners.iter().all(|v| (v.dot(*m) - d).abs() <= tol)
        };
        match out.iter().position(fits) {
            Some(k) => out[k].2.push(t),
            None => out.push((n, n.dot(corners[0]), vec![t])),
        }
    }
    out
}

/// Sutherland–Hodgman: the part of convex polygon `subject` inside convex polygon `clip`
/// (both counter-clockwise).
fn clip_convex(subject: &[DVec2], clip: &[DVec2]) -> Vec<DVec2> {
    let mut out = subject.to_vec();
    for k in 0..clip.len() {
        if out.is_empty() {
            break;
        }
        let (p, q) = (clip[k], clip[(k + 1) % clip.len()]);
        let edge = q - p;
        let side = |v: DVec2| edge.perp_dot(v - p);
        let input = std::mem::take(&mut out);
        for m in 0..input.len() {
            let (cur, next) = (input[m], input[(m + 1) % input.len()]);
            let (sc, sn) = (side(cur), side(next));
            if sc >= 0.0 {
                out.push(cur);
            }
            if (sc >= 0.0) != (sn >= 0.0) {
                let t = sc / (sc - sn);
                out.push(cur + (next - cur) * t);
            }
        }
    }
    out
}

fn counter_clockwise(mut points: Vec<DVec2>) -> Vec<DVec2> {
    if polygon_area(&points) < 0.0 {
        points.reverse();
    }
    points
}

fn polygon_area(points: &[DVec2]) -> f64 {
    let n = points.len();
    if n < 3 {
        return 0.0;
    }
    0.5 * (0..n).map(|k| points[k].perp_dot(points[(k + 1) % n])).sum::<f64>()
}

/// The blocks of an OBJ text: `(name, vertices, triangles)` per object or group.
pub(crate) fn parse_obj(text: &str, default_name: &str) -> Result<Vec<MeshBlock>> {
    let mut positions: Vec<DVec3> = Vec::new();
    // Per block: name and polygons as global position indices.
    let mut blocks: Vec<(String, Vec<Vec<usize>>)> = Vec::new();
    let mut current: Option<String> = None;
    // Objects (`o`) name blocks; groups (`g`) only in files without objects (exporters write
    // material groups inside objects).
    let by_object = text.lines().any(|l| l.trim_start().starts_with("o ") || l.trim() == "o");
    for (number, raw) in text.lines().enumerate() {
        let line = raw.split('#').next().unwrap_or("").trim();
        let bad = |what: String| Error::Input(format!("line {}: {what}", number + 1));
        let mut words = line.split_whitespace();
        match words.next() {
            Some("v") => {
                let c: Vec<f64> = words
                    .take(3)
                    .map(|w| w.parse::<f64>().map_err(|_| bad(format!("'{w}' is not a number"))))
                    .collect::<Result<_>>()?;
                if c.len() < 3 {
                    return Err(bad("a vertex needs x y z".into()));
                }
                positions.push(DVec3::new(c[0], c[1], c[2]));
            }
            Some(word @ ("o" | "g")) if (word == "o") == by_object => {
                let name = words.collect::<Vec<_>>().join(" ");
                current =
                    Some(if name.is_empty() { format!("{default_name}_{}", blocks.len()) } else { name });
            }
            Some("f") => {
                let mut polygon = Vec::new();
                for w in words {
                    let first = w.split('/').next().unwrap_or("");
                    let index: i64 =
                        first.parse().map_err(|_| bad(format!("'{w}' is not a vertex index")))?;
                    let resolved = if index > 0 {
                        index - 1
                    } else if index < 0 {
                        positions.len() as i64 + index
                    } else {
                        -1
                    };
                    if resolved < 0 || resolved >= positions.len() as i64 {
                        return Err(bad(format!(
                            "vertex index {index} with {} vertices so far",
                            positions.len()
                        )));
                    }
                    polygon.push(resolved as usize);
                }
                if polygon.len() < 3 {
                    return Err(bad("a face needs three vertices".into()));
                }
                let name = current.clone().unwrap_or_else(|| default_name.to_string());
                match blocks.last_mut() {
                    Some((n, polygons)) if *n == name => polygons.push(polygon),
                    _ => match blocks.iter_mut().find(|(n, _)| *n == name) {
                        Some((_, polygons)) => polygons.push(polygon),
                        None => blocks.push((name, vec![polygon])),
                    },
                }
            }
            _ => {}
        }
    }
    let mut out = Vec::with_capacity(blocks.len());
    for (name, polygons) in blocks {
        let mut local: HashMap<usize, u32> = HashMap::new();
        let mut vertices = Vec::new();
        let mut triangles = Vec::new();
        for polygon in polygons {
            let ids: Vec<u32> = polygon
                .iter()
                .map(|&g| {
                    *local.entry(g).or_insert_with(|| {
                        vertices.push(positions[g]);
                        (vertices.len() - 1) as u32
                    })
                })
                .collect();
            let points: Vec<DVec3> = ids.iter().map(|&i| vertices[i as usize]).collect();
            for [p, q, r] in triangulate(&points) {
                triangles.push([ids[p], ids[q], ids[r]]);
            }
        }
        out.push(MeshBlock { name, vertices, triangles });
    }
    Ok(out)
}

/// Ear clipping of a planar polygon (indices into `points`, in its winding).
fn triangulate(points: &[DVec3]) -> Vec<[usize; 3]> {
    let n = points.len();
    if n == 3 {
        return vec![[0, 1, 2]];
    }
    // Newell normal: the polygon's plane and winding.
    let mut normal = DVec3::ZERO;
    for k in 0..n {
        let (p, q) = (points[k], points[(k + 1) % n]);
        normal += DVec3::new((p.y - q.y) * (p.z + q.z), (p.z - q.z) * (p.x + q.x), (p.x - q.x) * (p.y + q.y));
    }
    let normal = normal.normalize_or_zero();
    if normal == DVec3::ZERO {
        return (1..n - 1).map(|k| [0, k, k + 1]).collect();
    }
    let (e1, e2) = normal.any_orthonormal_pair();
    let flat: Vec<DVec2> = points.iter().map(|p| DVec2::new(p.dot(e1), p.dot(e2))).collect();
    let mut ring: Vec<usize> = (0..n).collect();
    let mut out = Vec::with_capacity(n - 2);
    let mut guard = 0;
    while ring.len() > 3 && guard < 2 * n * n {
        guard += 1;
        let m = ring.len();
        let mut clipped = false;
        for k in 0..m {
            let (a, b, c) = (ring[(k + m - 1) % m], ring[k], ring[(k + 1) % m]);
            let (pa, pb, pc) = (flat[a], flat[b], flat[c]);
            if (pb - pa).perp_dot(pc - pb) <= 0.0 {
                continue; // reflex or flat corner
            }
            // Only reflex corners can lie in an ear (on its border counts: a reflex corner on
            // the diagonal would make the rest of the ring degenerate); flat corners (a vertex
            // in the middle of an edge) cannot.
            let inside = (0..m).any(|q| {
                let v = ring[q];
                v != a && v != b && v != c && {
                    let (before, after) = (flat[ring[(q + m - 1) % m]], flat[ring[(q + 1) % m]]);
                    let reflex = (flat[v] - before).perp_dot(after - flat[v]) < 0.0;
                    let p = flat[v];
                    reflex
                        && (pb - pa).perp_dot(p - pa) >= 0.0
                        && (pc - pb).perp_dot(p - pb) >= 0.0
                        && (pa - pc).perp_dot(p - pc) >= 0.0
                }
            });
            if inside {
                continue;
            }
            out.push([a, b, c]);
            ring.remove(k);
            clipped = true;
            break;
        }
        if !clipped {
            break;
        }
    }
    // Whatever is left (3 corners, or a degenerate rest): a fan.
    for k in 1..ring.len().saturating_sub(1) {
        out.push([ring[0], ring[k], ring[k + 1]]);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cuboid(name: &str, lo: DVec3, hi: DVec3) -> MeshBlock {
        MeshBlock::cuboid(name, lo, hi)
    }

    #[test]
    fn stacked_boxes_touch_in_their_overlap() {
        let a = cuboid("a", DVec3::ZERO, DVec3::new(2.0, 2.0, 1.0));
        let b = cuboid("b", DVec3::new(1.0, 1.0, 1.0), DVec3::new(3.0, 4.0, 2.0));
        let blocks = Blocks::from_meshes(vec![a, b], None).expect("blocks");
        assert_eq!(blocks.contacts.len(), 1);
        let c = &blocks.contacts[0];
        assert!((c.normal - DVec3::Z).length() < 1e-12, "{:?}", c.normal);
        let area = polygon_area(&c.points.iter().map(|p| DVec2::new(p.x, p.y)).collect::<Vec<_>>());
        assert!((area - 1.0).abs() < 1e-9, "overlap area {area}");
        assert!((blocks.volumes[1] - 6.0).abs() < 1e-12);
        // The free faces of a: all but the part of its top under b.
        let free: f64 = blocks.faces[0].iter().map(|f| f.area).sum();
        assert!((12.0..16.0).contains(&free), "{free}");
    }

    #[test]
    fn overlapping_and_open_blocks_are_named() {
        let a = cuboid("a", DVec3::ZERO, DVec3::ONE);
        let b = cuboid("b", DVec3::splat(0.5), DVec3::splat(1.5));
        let e = Blocks::from_meshes(vec![a.clone(), b], None).expect_err("an error");
        assert!(matches!(&e, Error::Mesh { reason, .. } if reason.contains("overlaps")), "{e}");
        let mut open = a.clone();
        open.triangles.pop();
        let e = Blocks::from_meshes(vec![open], None).expect_err("an error");
        assert!(
            matches!(&e, Error::Mesh { block, reason } if block == "a" && reason.contains("not closed")),
            "{e}"
        );
        let e = Blocks::from_meshes(vec![a.clone(), a], None).expect_err("an error");
        assert!(e.to_string().contains("same name"), "{e}");
    }

    #[test]
    fn obj_polygons_are_triangulated_into_blocks() {
        let text = "o first\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n\
                    f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n\
                    o second\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\nv 0 0 2\nv 1 0 2\nv 1 1 2\nv 0 1 2\n\
                    f -8 -5 -6 -7\nf -4 -3 -2 -1\nf -8 -7 -3 -4\nf -7 -6 -2 -3\nf -6 -5 -1 -2\nf -5 -8 -4 -1\n";
        let blocks = parse_obj(text, "x").expect("obj");
        assert_eq!(blocks.len(), 2);
        assert_eq!(blocks[0].triangles.len(), 12);
        let b = Blocks::from_meshes(blocks, None).expect("blocks");
        assert_eq!(b.names, ["first", "second"]);
        assert_eq!(b.contacts.len(), 1);
        assert!((b.volumes[0] - 1.0).abs() < 1e-12 && (b.volumes[1] - 1.0).abs() < 1e-12);
        let e = parse_obj("v 0 0 0\nf 1 2 3\n", "x").expect_err("an error");
        assert!(e.to_string().contains("line 2"), "{e}");
    }

    #[test]
    fn groups_inside_objects_do_not_split_blocks() {
        // Exporters write material groups inside objects: the object is the block.
        let text = "o one\ng red\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n\
                    f 1 4 3 2\nf 5 6 7 8\ng blue\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n";
        let blocks = parse_obj(text, "x").expect("obj");
        assert_eq!(blocks.len(), 1);
        assert_eq!(blocks[0].name, "one");
        assert_eq!(blocks[0].triangles.len(), 12);
        // Without objects, groups are the blocks.
        let grouped = parse_obj(&text.replace("o one\n", "").replace("g blue\n", ""), "x").expect("obj");
        assert_eq!(grouped.len(), 1);
        assert_eq!(grouped[0].name, "red");
    }

    #[test]
    fn thin_blocks_side_by_side_do_not_overlap() {
        // Plates 1e-3 thick in a 10-unit assembly: probes stay inside their own plate.
        let a = cuboid("a", DVec3::ZERO, DVec3::new(10.0, 10.0, 0.001));
        let b = cuboid("b", DVec3::new(0.0, 0.0, 0.001), DVec3::new(10.0, 10.0, 0.002));
        let blocks = Blocks::from_meshes(vec![a, b], None).expect("touching plates");
        assert_eq!(blocks.contacts.len(), 1);
    }

    #[test]
    fn ear_clipping_handles_collinear_vertices() {
        // A square with a vertex in the middle of one side.
        let sq =
            [(0.0, 0.0), (1.0, 0.0), (2.0, 0.0), (2.0, 2.0), (0.0, 2.0)].map(|(x, y)| DVec3::new(x, y, 0.0));
        let t = triangulate(&sq);
        let area: f64 = t.iter().map(|&[a, b, c]| 0.5 * (sq[b] - sq[a]).cross(sq[c] - sq[a]).z).sum();
        assert!((area - 4.0).abs() < 1e-12, "{area}");
        assert!(t.iter().all(|&[a, b, c]| (sq[b] - sq[a]).cross(sq[c] - sq[a]).z >= 0.0), "{t:?}");
    }

    #[test]
    fn ear_clipping_handles_a_concave_polygon() {
        // An L shape: area 3.
        let l = [(0.0, 0.0), (2.0, 0.0), (2.0, 1.0), (1.0, 1.0), (1.0, 2.0), (0.0, 2.0)]
            .map(|(x, y)| DVec3::new(x, y, 0.0));
        let t = triangulate(&l);
        assert_eq!(t.len(), 4);
        let area: f64 = t.iter().map(|&[a, b, c]| 0.5 * (l[b] - l[a]).cross(l[c] - l[a]).z).sum();
        assert!((area - 3.0).abs() < 1e-12, "{area}");
        assert!(t.iter().all(|&[a, b, c]| (l[b] - l[a]).cross(l[c] - l[a]).z > 0.0));
    }
}
