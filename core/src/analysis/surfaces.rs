//! The surfaces of an assembly's blocks, split into patches for a finite element model: one
//! entry point for every front end that meshes the blocks (the Python module's `tessera.fem`,
//! and through it FreeCAD and Blender).
//!
//! A patch is an edge-connected set of one block's triangles that touch the same blocks (or
//! none) and bend by less than [`FEATURE_ANGLE`] across every edge inside it. A mesher
//! remeshes each patch on its own, so sharp edges and the outline of every interface stay
//! where they are, and each element face of the new mesh belongs to one patch: its contact
//! partners are known exactly, with no search. The patch of largest height (area-weighted
//! centroid `z`) is the block's top face, where the thesis's experiments push a tile.

use std::collections::HashMap;

use glam::DVec3;
use rayon::prelude::*;

use super::blocks::{Blocks, Shapes};
use super::interlock::{fixed_set, Fixed};
use crate::error::Result;
use crate::tiles::{Neighbor, CREASE_DEGREES};

/// Largest angle (radians) between the normals of two edge-adjacent triangles of one patch:
/// [`CREASE_DEGREES`], far below the corner between two faces of a tile. A loft's twisted
/// face bends by more between the sliver triangles beside a topology event (up to 78
/// degrees), so such a face can split into several patches there: each still touches the
/// same blocks, only the mesher's patches are smaller.
pub const FEATURE_ANGLE: f64 = CREASE_DEGREES * std::f64::consts::PI / 180.0;

/// One patch of a block's surface.
#[derive(Clone, Debug, PartialEq)]
pub struct Patch {
    /// The blocks this patch touches (block indices, increasing; empty for a free face).
    pub partners: Vec<usize>,
    /// Whether this is the block's top face (the patch of largest height).
    pub top: bool,
    /// Area.
    pub area: f64,
    /// Area-weighted centroid.
    pub centroid: DVec3,
    /// Area-weighted mean of the triangles' unit normals, normalised (outward).
    pub normal: DVec3,
}

/// One block's closed surface, its triangles labelled by patch.
#[derive(Clone, Debug, PartialEq)]
pub struct Surface {
    /// The block's name ([`Blocks::names`]).
    pub name: String,
    /// Whether the block is held (by the `fixed` choice given to [`Blocks::surfaces`]).
    pub fixed: bool,
    /// Vertex positions (placed: world coordinates).
    pub vertices: Vec<DVec3>,
    /// Vertex index triples, counter-clockwise seen from outside.
    pub triangles: Vec<[u32; 3]>,
    /// Per triangle, its index into `patches`.
    pub patch: Vec<u32>,
    /// The patches, in order of their first triangle.
    pub patches: Vec<Patch>,
}

impl Blocks {
    /// Every block's surface split into patches (see the module documentation), with the
    /// blocks held by `fixed` marked.
    ///
    /// Errors: those of the fixed choice (as for the interlocking analysis): `Ring` and
    /// `Boundary` need a generated assembly's grid, names must exist.
    pub fn surfaces(&self, fixed: &Fixed) -> Result<Vec<Surface>> {
        let held = fixed_set(self, fixed)?;
        let cos = FEATURE_ANGLE.cos();
        let out = (0..self.names.len())
            .into_par_iter()
            .map(|b| {
                let (vertices, triangles, partners) = self.block_mesh(b);
                let (patch, patches) = split(&vertices, &triangles, &partners, cos);
                Surface { name: self.names[b].clone(), fixed: held[b], vertices, triangles, patch, patches }
            })
            .collect();
        Ok(out)
    }

    /// Block `b`'s placed mesh and, per triangle, the blocks it touches (increasing).
    #[allow(clippy::type_complexity)]
    fn block_mesh(&self, b: usize) -> (Vec<DVec3>, Vec<[u32; 3]>, Vec<Vec<usize>>) {
        match &self.shapes {
            Shapes::Tiles { tiles, placed } => {
                let (tile, translation) = placed[b];
                let tile = &tiles[tile];
                let (cells, [nx, ny]) = self.cells.as_ref().expect("a generated assembly has its grid");
                let count = tiles.len();
                let cell = cells[b];
                let partners = tile
                    .neighbors
                    .iter()
                    .map(|n| match *n {
                        Neighbor::Tile { id, offset } => {
                            let gx = cell[0] as i64 + i64::from(offset[0]);
                            let gy = cell[1] as i64 + i64::from(offset[1]);
                            let inside = offset[2] == 0
                                && id < count
                                && (0..*nx as i64).contains(&gx)
                                && (0..*ny as i64).contains(&gy);
                            if inside {
                                vec![(gy as usize * nx + gx as usize) * count + id]
                            } else {
                                Vec::new()
                            }
                        }
                        Neighbor::Bottom | Neighbor::Top => Vec::new(),
                    })
                    .collect();
                let vertices = tile.vertices.iter().map(|&v| v + translation).collect();
                (vertices, tile.triangles.clone(), partners)
            }
            Shapes::Meshes { meshes, partners } => {
                let (vertices, triangles) = &meshes[b];
                let mut per: Vec<Vec<usize>> = vec![Vec::new(); triangles.len()];
                for &(t, other) in &partners[b] {
                    per[t as usize].push(other as usize);
                }
                for p in &mut per {
                    p.sort_unstable();
                    p.dedup();
                }
                (vertices.clone(), triangles.clone(), per)
            }
        }
    }
}

/// Union-find root with path halving.
fn root(parent: &mut [u32], mut i: u32) -> u32 {
    while parent[i as usize] != i {
        let p = parent[parent[i as usize] as usize];
        parent[i as usize] = p;
        i = p;
    }
    i
}

/// Split a closed surface into patches: triangles join across an edge when they touch the
/// same blocks and their normals differ by less than `acos(cos)`.
fn split(
    vertices: &[DVec3],
    triangles: &[[u32; 3]],
    partners: &[Vec<usize>],
    cos: f64,
) -> (Vec<u32>, Vec<Patch>) {
    let corners = |t: &[u32; 3]| t.map(|i| vertices[i as usize]);
    let crosses: Vec<DVec3> = triangles
        .iter()
        .map(|t| {
            let [a, b, c] = corners(t);
            (b - a).cross(c - a)
        })
        .collect();
    let unit: Vec<DVec3> = crosses.iter().map(|c| c.normalize_or_zero()).collect();
    let mut parent: Vec<u32> = (0..triangles.len() as u32).collect();
    let mut edges: HashMap<(u32, u32), u32> = HashMap::with_capacity(triangles.len() * 2);
    for (t, tri) in triangles.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (tri[k], tri[(k + 1) % 3]);
            // The twin of the directed edge (a, b) is (b, a) in the neighbouring triangle.
            if let Some(u) = edges.remove(&(b, a)) {
                let (u, t) = (u as usize, t);
                if partners[u] == partners[t] && unit[u].dot(unit[t]) >= cos {
                    let (ru, rt) = (root(&mut parent, u as u32), root(&mut parent, t as u32));
                    if ru != rt {
                        let (lo, hi) = (ru.min(rt), ru.max(rt));
                        parent[hi as usize] = lo;
                    }
                }
            } else {
                edges.insert((a, b), t as u32);
            }
        }
    }
    let mut index: HashMap<u32, u32> = HashMap::new();
    let mut patch = Vec::with_capacity(triangles.len());
    let mut sums: Vec<(f64, DVec3, DVec3)> = Vec::new();
    let mut patches: Vec<Patch> = Vec::new();
    for (t, tri) in triangles.iter().enumerate() {
        let r = root(&mut parent, t as u32);
        let k = *index.entry(r).or_insert_with(|| {
            patches.push(Patch {
                partners: partners[t].clone(),
                top: false,
                area: 0.0,
                centroid: DVec3::ZERO,
                normal: DVec3::ZERO,
            });
            sums.push((0.0, DVec3::ZERO, DVec3::ZERO));
            (patches.len() - 1) as u32
        });
        patch.push(k);
        let [a, b, c] = corners(tri);
        let area = 0.5 * crosses[t].length();
        let s = &mut sums[k as usize];
        s.0 += area;
        s.1 += area * (a + b + c) / 3.0;
        s.2 += 0.5 * crosses[t];
    }
    for (p, (area, moment, normal)) in patches.iter_mut().zip(sums) {
        p.area = area;
        p.centroid = if area > 0.0 { moment / area } else { DVec3::ZERO };
        p.normal = normal.normalize_or_zero();
    }
    // The top face: largest centroid height, then largest area, then first.
    let top = (0..patches.len()).reduce(|best, k| {
        let (a, b) = (&patches[best], &patches[k]);
        let higher = b.centroid.z > a.centroid.z || (b.centroid.z == a.centroid.z && b.area > a.area);
        if higher {
            k
        } else {
            best
        }
    });
    if let Some(k) = top {
        patches[k].top = true;
    }
    (patch, patches)
}
