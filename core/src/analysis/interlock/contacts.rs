//! Contact polygons of an assembly: the planar pieces of every tile's interfaces (their
//! convex hull corners are the contact points) matched between placed tiles.

use glam::{DVec2, DVec3};
use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::geom;
use crate::tiles::{Assembly, Instance, Neighbor, Tile};

/// Largest distance (relative to `ℓ`) of a triangle's vertices from a contact polygon's plane
/// for the triangle to join it: far above the rounding of unwrapped coordinates, far below
/// the chord tolerance of a curved loft interface.
pub const PLANE_TOLERANCE: f64 = 1e-9;
/// Largest `1 - cos` of the angle between a triangle's normal and a contact polygon's normal
/// for the triangle to join it (about 1.4e-6 rad).
pub const NORMAL_TOLERANCE: f64 = 1e-12;
/// Largest normalised cross product of three hull candidates that still counts as collinear.
pub(super) const COLLINEAR: f64 = 1e-12;

/// A planar contact polygon of one domain tile, in domain coordinates.
#[derive(Clone, Debug)]
pub(super) struct Piece {
    pub(super) id: usize,
    pub(super) offset: [i32; 3],
    pub(super) normal: DVec3,
    pub(super) points: Vec<DVec3>,
}

/// A contact polygon between two placed tiles (`a < b`), normal out of `a`.
#[derive(Clone, Debug)]
pub(super) struct Contact {
    pub(super) a: usize,
    pub(super) b: usize,
    pub(super) normal: DVec3,
    pub(super) points: Vec<DVec3>,
}

/// The contact polygons of every tile of `assembly` and the length unit: what
/// [`analyse`] works on.
pub(super) struct Contacts {
    pub(super) instances: Vec<Instance>,
    pub(super) names: Vec<String>,
    pub(super) references: Vec<DVec3>,
    pub(super) contacts: Vec<Contact>,
    /// Instances with an interface whose neighbour is outside the grid.
    pub(super) boundary: Vec<bool>,
    pub(super) length: f64,
}

/// The contact polygons of one domain tile: its interface triangles grouped by neighbour and
/// plane, each group reduced to the corners of its convex hull.
pub(super) fn pieces(tile: &Tile, length: f64) -> Vec<Piece> {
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
pub(super) fn hull_in_plane(points: &[DVec3], normal: DVec3, length: f64) -> Vec<DVec3> {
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

/// The contact polygons between the placed tiles of `assembly`.
pub(super) fn contacts(assembly: &Assembly) -> Result<Contacts> {
    let instances = assembly.instances();
    if instances.is_empty() {
        return Err(Error::NoTiles);
    }
    let length = assembly
        .tiles
        .iter()
        .map(|t| {
            let (lo, hi) = t.bounds();
            (hi - lo).length()
        })
        .filter(|d| d.is_finite())
        .fold(0.0, f64::max);
    if length <= 0.0 {
        return Err(Error::NoTiles);
    }
    let per_tile: Vec<Vec<Piece>> = assembly.tiles.par_iter().map(|t| pieces(t, length)).collect();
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
    let names = instances.iter().map(|i| assembly.instance_name(i)).collect();
    let references = instances
        .iter()
        .map(|i| {
            let (lo, hi) = assembly.tiles[i.tile].bounds();
            0.5 * (lo + hi) + i.translation
        })
        .collect();
    Ok(Contacts { instances, names, references, contacts: out, boundary, length })
}
