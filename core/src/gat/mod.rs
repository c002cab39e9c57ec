//! Generalized Abeille Tiles (thesis ch. 4): the tile of a skeleton is the union of the 3D
//! Voronoi cells of its samples (the "3D Boolean Voronoi algorithm", thesis 4.1).
//!
//! 1. Every skeleton is sampled at spacing `h` ([`Skeleton::sample`]).
//! 2. The periodic Voronoi diagram of all samples ([`voronoi`]), walls at `z = 0` and `T`.
//! 3. Every cell vertex is welded, across all cells and periodic images, to one canonical
//!    position within [`CELL_WELD`] `h`: slabs of the box on all threads, canonical vertices
//!    numbered by their first appearance in cell order (deterministic, for any thread
//!    count). A tile vertex is that position plus a whole number of periods, so both sides
//!    of an interface use the same numbers.
//! 4. Faces between samples of one skeleton (in the same period) are dropped. A face between
//!    two skeletons is triangulated once (cells in parallel), on the side of the lower
//!    sample, and read by both tiles with opposite orientation: the tiles are conforming,
//!    their interfaces mirror exactly, and their volumes add up to `W*H*T` up to rounding
//!    (the cells are exact).

pub mod abeille;
mod cell;
pub mod voronoi;

use rustc_hash::FxHashMap as HashMap;

use glam::DVec3;
use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::geom::Weld;
use crate::input::Domain;
use crate::input::Skeleton;
use crate::job::Control;
use crate::tiles::Assembly;
use crate::tiles::{Neighbor, Tile};
use voronoi::{FaceNeighbor, VoronoiBox};

/// Distance, relative to the spacing `h`, within which cell vertices are welded into one: far
/// above the plane tolerance of the engine (1e-10 of the mean spacing) and the rounding of
/// coordinates, far below the finest feature the sampling resolves (`h`).
pub const CELL_WELD: f64 = 1e-8;
/// Samples of two skeletons closer than this (relative to `h`) coincide.
pub const SKELETONS_COINCIDENT: f64 = 1e-6;
/// Most samples all skeletons may have together (memory budget: ~1 kB per cell).
pub const MAX_SAMPLES: u64 = 4_000_000;

/// Build the tiles of `skeletons` (tile `i` grown from skeleton `i`) sampled at spacing `h`.
///
/// Errors: [`Error::EmptySites`]; [`Error::Input`] for a spacing that is not finite and
/// `> 0`; [`Error::Skeleton`] naming a malformed skeleton or one outside the domain;
/// [`Error::Budget`] when the spacing is too small for [`MAX_SAMPLES`];
/// [`Error::CoincidentSamples`] naming two skeletons that meet; [`Error::Cancelled`].
pub fn build(domain: Domain, skeletons: &[Skeleton], h: f64, control: Control) -> Result<Assembly> {
    build_with(domain, skeletons, h, false, control)
}

/// [`build`], then, with `refine`, every interface vertex moved onto the equidistant locus of
/// the continuous skeletons it separates (Newton on `d_A = d_B (= d_C ...)`, wall vertices kept
/// on their wall; [`refine_vertex`]). Vertices are shared, so the tiles stay conforming and
/// their volumes still add up to `W*H*T`; the interfaces converge to the exact Voronoi of the
/// skeletons (e.g. the hyperbolic paraboloid between two skew lines, thesis eq. 2.2).
pub fn build_with(
    domain: Domain,
    skeletons: &[Skeleton],
    h: f64,
    refine: bool,
    control: Control,
) -> Result<Assembly> {
    if skeletons.is_empty() {
        return Err(Error::EmptySites);
    }
    if !(h.is_finite() && h > 0.0) {
        return Err(Error::Input(format!("spacing h = {h} must be finite and > 0")));
    }
    for (i, s) in skeletons.iter().enumerate() {
        s.validate(i, &domain)?;
    }
    let requested = skeletons.iter().fold(0u64, |n, s| n.saturating_add(s.sample_count(h)));
    if requested > MAX_SAMPLES {
        return Err(Error::Budget {
            what: format!("samples of {} skeletons at spacing h = {h}", skeletons.len()),
            requested,
            limit: MAX_SAMPLES,
        });
    }
    let per_site: Vec<Vec<DVec3>> = skeletons.par_iter().map(|s| s.sample(h)).collect();
    let mut points = Vec::new();
    let mut site = Vec::new();
    for (i, samples) in per_site.iter().enumerate() {
        points.extend_from_slice(samples);
        site.extend(std::iter::repeat_n(i as u32, samples.len()));
    }
    let vbox = VoronoiBox::new(domain.size, false)?;
    let (wrapped, images) = voronoi::wrap_points(&points, &vbox)?;
    check_coincident(&points, &wrapped, &site, &vbox, SKELETONS_COINCIDENT * h)?;

    // Cells, keeping only what the tiles need: faces to other skeletons or other periods,
    // and walls.
    let cells = voronoi::map_cells(&wrapped, &vbox, control, |i, cell| {
        let mut kept = KeptCell::default();
        for k in 0..cell.face_count() {
            let neighbor = cell.neighbors[k];
            if let FaceNeighbor::Sample { index, image } = neighbor {
                let j = index as usize;
                let offset = tile_offset(image, images[i], images[j]);
                let own = site[i] == site[j] && offset == [0, 0, 0];
                let canonical = (i, [0; 3]) < (j, image);
                if own || !canonical {
                    continue;
                }
            }
            kept.faces.push((neighbor, kept.verts.len() as u32));
            for &v in cell.face(k) {
                kept.verts.push(cell.vertices[v as usize]);
            }
        }
        kept.faces.push((FaceNeighbor::Bottom, kept.verts.len() as u32));
        kept
    })?;

    // Weld every kept vertex to a canonical position (in cell order).
    let (mut keys, mut canon) =
        Weld::key_groups(vbox.size, [true, true, vbox.periodic_z], CELL_WELD * h, &cells, |c| &c.verts);

    // A face smaller than COLLAPSE·h is a degenerate Voronoi vertex split by rounding (inputs
    // symmetric only up to rounding): collapse it to one vertex, in every cell that has it,
    // so no tile keeps a hole where the face was dropped.
    let mut collapse = Collapse::new(canon.len());
    let at = |canon: &[DVec3], (g, k): (u32, [i32; 3])| canon[g as usize] + period(k, domain.size);
    for (i, cell) in cells.iter().enumerate() {
        for w in cell.faces.windows(2) {
            let polygon = &keys[i][w[0].1 as usize..w[1].1 as usize];
            let Some(&first) = polygon.first() else { continue };
            let p0 = at(&canon, first);
            if polygon.iter().all(|&v| (at(&canon, v) - p0).length() <= COLLAPSE * h) {
                for &v in &polygon[1..] {
                    collapse.union(first, v);
                }
            }
        }
    }
    if collapse.merged {
        for list in &mut keys {
            for key in list.iter_mut() {
                let (root, offset) = collapse.find(key.0);
                *key = (root, add(key.1, offset));
            }
        }
    }

    // Triangulate each kept face once and hand it to its tiles.
    let size = domain.size;
    let position = |gid: u32, k: [i32; 3]| canon[gid as usize] + period(k, size);
    let collinear = CELL_WELD * h;
    // Per cell, its kept faces as triangles (in parallel: each face is triangulated on its
    // own), then handed to the tiles in cell order.
    let triangulated: Vec<Vec<(FaceNeighbor, Vec<[VertexKey; 3]>)>> = cells
        .par_iter()
        .enumerate()
        .map(|(i, cell)| {
            let mut out = Vec::new();
            let mut polygon: Vec<VertexKey> = Vec::new();
            for w in cell.faces.windows(2) {
                let (neighbor, from) = w[0];
                let to = w[1].1;
                polygon.clear();
                polygon
                    .extend(keys[i][from as usize..to as usize].iter().map(|&(g, k)| (g, add(k, images[i]))));
                let triangles = triangulate(&polygon, |v| position(v.0, v.1), collinear);
                if !triangles.is_empty() {
                    out.push((neighbor, triangles));
                }
            }
            out
        })
        .collect();
    // Per tile, the faces it gets, in cell order: (cell, face of the cell, whether the tile
    // is on the far side). A face between two tiles is triangulated once and read by both.
    let mut refs: Vec<Vec<(u32, u32, bool)>> = vec![Vec::new(); skeletons.len()];
    for (i, list) in triangulated.iter().enumerate() {
        for (f, (neighbor, _)) in list.iter().enumerate() {
            refs[site[i] as usize].push((i as u32, f as u32, false));
            if let FaceNeighbor::Sample { index, .. } = neighbor {
                refs[site[*index as usize] as usize].push((i as u32, f as u32, true));
            }
        }
    }
    // A face as its tile sees it: the neighbour, the triangles, and for the far side the
    // periods its vertices move by (its triangles are then reversed).
    let face = |(i, f, far): (u32, u32, bool)| -> (Neighbor, &[[VertexKey; 3]], Option<[i32; 3]>) {
        let (i, f) = (i as usize, f as usize);
        let (neighbor, triangles) = &triangulated[i][f];
        match *neighbor {
            FaceNeighbor::Bottom => (Neighbor::Bottom, triangles, None),
            FaceNeighbor::Top => (Neighbor::Top, triangles, None),
            FaceNeighbor::Sample { index, image } => {
                let j = index as usize;
                let offset = tile_offset(image, images[i], images[j]);
                if far {
                    (
                        Neighbor::Tile { id: site[i] as usize, offset: offset.map(|o| -o) },
                        triangles,
                        Some(offset),
                    )
                } else {
                    (Neighbor::Tile { id: site[j] as usize, offset }, triangles, None)
                }
            }
        }
    };
    let oriented = |t: &[VertexKey; 3], far: Option<[i32; 3]>| match far {
        None => *t,
        Some(o) => [t[0], t[2], t[1]].map(|(g, k)| (g, sub(k, o))),
    };

    if refine {
        // Per canonical vertex: the (tile, periods) it appears in, and its wall height.
        let mut around: Vec<Around> = vec![(Vec::new(), None); canon.len()];
        for (a, list) in refs.iter().enumerate() {
            for &r in list {
                let (neighbor, triangles, far) = face(r);
                let wall = match neighbor {
                    Neighbor::Bottom => Some(0.0),
                    Neighbor::Top => Some(size.z),
                    Neighbor::Tile { .. } => None,
                };
                for t in triangles {
                    for (g, k) in oriented(t, far) {
                        let entry = &mut around[g as usize];
                        if !entry.0.contains(&(a, k)) {
                            entry.0.push((a, k));
                        }
                        if wall.is_some() {
                            entry.1 = wall;
                        }
                    }
                }
            }
        }
        refine_vertices(&mut canon, &around, skeletons, size, h);
    }
    let position = |gid: u32, k: [i32; 3]| canon[gid as usize] + period(k, size);
    // Tile vertices numbered by first appearance. `slot` (one per rayon job, reset after each
    // tile) maps a canonical vertex to the tile vertex of its first key; the same vertex with
    // other periods (a tile that meets itself across the box) goes through a map.
    let tiles: Vec<Tile> = refs
        .par_iter()
        .map_init(
            || vec![u32::MAX; canon.len()],
            |slot, list| {
                let mut others: HashMap<VertexKey, u32> = HashMap::default();
                let mut keys: Vec<VertexKey> = Vec::new();
                let mut tile = Tile::default();
                for &r in list {
                    let (neighbor, triangles, far) = face(r);
                    for t in triangles {
                        let tri = oriented(t, far).map(|key| {
                            let s = slot[key.0 as usize];
                            if s != u32::MAX && keys[s as usize] == key {
                                return s;
                            }
                            let mut add = || {
                                tile.vertices.push(position(key.0, key.1));
                                keys.push(key);
                                (keys.len() - 1) as u32
                            };
                            if s == u32::MAX {
                                let v = add();
                                slot[key.0 as usize] = v;
                                v
                            } else {
                                *others.entry(key).or_insert_with(add)
                            }
                        });
                        tile.triangles.push(tri);
                        tile.neighbors.push(neighbor);
                    }
                }
                for &(g, _) in &keys {
                    slot[g as usize] = u32::MAX;
                }
                tile
            },
        )
        .collect();
    for (i, t) in tiles.iter().enumerate() {
        if t.triangles.is_empty() {
            return Err(Error::Geometry(format!("skeleton {i} got an empty tile")));
        }
    }
    Ok(Assembly { domain, tiles, grid: [1, 1], events: Vec::new(), layers: Vec::new() })
}

/// Move every canonical vertex onto the equidistant locus of the tiles around it (`around`:
/// per canonical vertex, the tiles with periods it appears in and its wall height).
fn refine_vertices(canon: &mut [DVec3], around: &[Around], skeletons: &[Skeleton], size: DVec3, h: f64) {
    let moved: Vec<DVec3> = canon
        .par_iter()
        .zip(around.par_iter())
        .map(|(&c, (sites, wall))| {
            let dist = |x: DVec3, s: &(usize, [i32; 3])| skeletons[s.0].closest(x + period(s.1, size));
            refine_vertex(c, sites.len(), |x, k| dist(x, &sites[k]), *wall, h)
        })
        .collect();
    canon.copy_from_slice(&moved);
}

/// Newton (least-norm Gauss-Newton steps) on `d_0(x) = d_k(x)` for the `n` sites around a
/// vertex (`closest(x, k)` gives the nearest point of site `k`), plus `z = wall` for a wall
/// vertex. Steps are limited to `h / 2` and the total motion to `h`; a vertex that does not
/// converge within that stays where the Voronoi of the samples put it.
pub fn refine_vertex(
    start: DVec3,
    n: usize,
    closest: impl Fn(DVec3, usize) -> DVec3,
    wall: Option<f64>,
    h: f64,
) -> DVec3 {
    if n < 2 {
        return start;
    }
    let mut x = start;
    for _ in 0..20 {
        // Rows: gradient and value of each equation.
        let mut rows: Vec<(DVec3, f64)> = Vec::with_capacity(n);
        let eval = |x: DVec3, k: usize| {
            let q = closest(x, k);
            let d = (x - q).length();
            (if d > 0.0 { (x - q) / d } else { DVec3::ZERO }, d)
        };
        let (g0, d0) = eval(x, 0);
        for k in 1..n {
            let (g, d) = eval(x, k);
            rows.push((g0 - g, d0 - d));
        }
        if let Some(z) = wall {
            rows.push((DVec3::Z, x.z - z));
        }
        let residual = rows.iter().map(|r| r.1.abs()).fold(0.0, f64::max);
        if residual <= 1e-13 * h {
            break;
        }
        // Least-norm step: solve (J J^T) y = F on the rows' span, step = -J^T y; more than 3
        // rows: normal equations (J^T J) s = -J^T F.
        let step = if rows.len() <= 3 {
            let m = rows.len();
            let mut a = [[0.0f64; 3]; 3];
            let mut f = [0.0f64; 3];
            for i in 0..m {
                f[i] = rows[i].1;
                for j in 0..m {
                    a[i][j] = rows[i].0.dot(rows[j].0);
                }
            }
            let Some(y) = solve(a, f, m) else { break };
            -(0..m).fold(DVec3::ZERO, |acc, i| acc + rows[i].0 * y[i])
        } else {
            let mut a = [[0.0f64; 3]; 3];
            let mut f = [0.0f64; 3];
            for (g, v) in &rows {
                for i in 0..3 {
                    f[i] -= g[i] * v;
                    for j in 0..3 {
                        a[i][j] += g[i] * g[j];
                    }
                }
            }
            let Some(y) = solve(a, f, 3) else { break };
            DVec3::from(y)
        };
        let step = if step.length() > 0.5 * h { step * (0.5 * h / step.length()) } else { step };
        x += step;
        if (x - start).length() > h {
            return start;
        }
    }
    x
}

/// Gaussian elimination with partial pivoting on the leading `m x m` block; `None` when
/// singular.
fn solve(mut a: [[f64; 3]; 3], mut f: [f64; 3], m: usize) -> Option<[f64; 3]> {
    let scale = (0..m).map(|i| a[i][i].abs()).fold(0.0, f64::max).max(1e-300);
    for c in 0..m {
        let p = (c..m).max_by(|&i, &j| a[i][c].abs().total_cmp(&a[j][c].abs()))?;
        if a[p][c].abs() <= 1e-12 * scale {
            return None;
        }
        a.swap(c, p);
        f.swap(c, p);
        let pivot = a[c];
        for r in c + 1..m {
            let t = a[r][c] / pivot[c];
            for (x, p) in a[r][c..m].iter_mut().zip(&pivot[c..m]) {
                *x -= t * p;
            }
            f[r] -= t * f[c];
        }
    }
    let mut y = [0.0; 3];
    for c in (0..m).rev() {
        let s: f64 = (c + 1..m).map(|k| a[c][k] * y[k]).sum();
        y[c] = (f[c] - s) / a[c][c];
    }
    Some(y)
}

/// A tile vertex: a canonical (welded) vertex and the periods it is moved by.
type VertexKey = (u32, [i32; 3]);
/// The tiles (with periods) around a canonical vertex, and the height of its wall if any.
type Around = (Vec<(usize, [i32; 3])>, Option<f64>);

/// The faces a tile keeps from one cell: `(neighbour, first vertex)` per face (plus an end
/// marker), vertices one face after another.
#[derive(Default)]
struct KeptCell {
    faces: Vec<(FaceNeighbor, u32)>,
    verts: Vec<DVec3>,
}

/// The lattice offset of tile `site[j]` seen from tile `site[i]` through a face whose sample
/// image is `image`, for samples wrapped by `image_i` and `image_j`.
fn tile_offset(image: [i32; 3], image_i: [i32; 3], image_j: [i32; 3]) -> [i32; 3] {
    sub(add(image, image_i), image_j)
}

fn add(a: [i32; 3], b: [i32; 3]) -> [i32; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

fn sub(a: [i32; 3], b: [i32; 3]) -> [i32; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn period(k: [i32; 3], size: DVec3) -> DVec3 {
    DVec3::new(k[0] as f64 * size.x, k[1] as f64 * size.y, k[2] as f64 * size.z)
}

/// A convex polygon (possibly with collinear vertices and repeated keys) as triangles with
/// no zero-area member: ears are cut at strict corners, preferring corners next to a
/// collinear vertex, so collinear runs are consumed without degenerate triangles. The
/// choices depend only on the polygon, so both sides of an interface agree.
pub(crate) fn triangulate<K: Copy + PartialEq>(
    polygon: &[K],
    position: impl Fn(K) -> DVec3,
    tolerance: f64,
) -> Vec<[K; 3]> {
    let mut ring: Vec<K> = Vec::with_capacity(polygon.len());
    for &v in polygon {
        if ring.last() != Some(&v) {
            ring.push(v);
        }
    }
    while ring.len() > 1 && ring.first() == ring.last() {
        ring.pop();
    }
    let mut out = Vec::new();
    if ring.len() < 3 {
        return out;
    }
    let pts: Vec<DVec3> = ring.iter().map(|&k| position(k)).collect();
    let normal = newell(&pts);
    if normal.length() <= tolerance * tolerance {
        return out;
    }
    let normal = normal.normalize();
    let mut ids: Vec<usize> = (0..ring.len()).collect();
    let corner = |ids: &[usize], k: usize| -> bool {
        let n = ids.len();
        let (a, b, c) = (pts[ids[(k + n - 1) % n]], pts[ids[k]], pts[ids[(k + 1) % n]]);
        let cross = (b - a).cross(c - b).dot(normal);
        let scale = (c - a).length();
        scale > 0.0 && cross > tolerance * scale
    };
    while ids.len() > 3 {
        let n = ids.len();
        let flags: Vec<bool> = (0..n).map(|k| corner(&ids, k)).collect();
        let pick = (0..n)
            .find(|&k| flags[k] && (!flags[(k + n - 1) % n] || !flags[(k + 1) % n]))
            .or_else(|| (0..n).find(|&k| flags[k]));
        let Some(k) = pick else { return out };
        out.push([ring[ids[(k + n - 1) % n]], ring[ids[k]], ring[ids[(k + 1) % n]]]);
        ids.remove(k);
    }
    if corner(&ids, 1) {
        out.push([ring[ids[0]], ring[ids[1]], ring[ids[2]]]);
    }
    out
}

/// Newell's normal of a polygon (twice its vector area).
fn newell(pts: &[DVec3]) -> DVec3 {
    let o = pts[0];
    let mut n = DVec3::ZERO;
    for k in 1..pts.len().saturating_sub(1) {
        n += (pts[k] - o).cross(pts[k + 1] - o);
    }
    n
}

/// Faces of a smaller diameter than this (relative to `h`) collapse to one vertex.
pub const COLLAPSE: f64 = 1e-6;

/// Union-find over welded vertices, with the lattice offset of each vertex from its root:
/// vertex `g` sits at `root + offset * size`.
struct Collapse {
    parent: Vec<u32>,
    offset: Vec<[i32; 3]>,
    merged: bool,
}

impl Collapse {
    fn new(n: usize) -> Collapse {
        Collapse { parent: (0..n as u32).collect(), offset: vec![[0; 3]; n], merged: false }
    }

    /// The root of `g` and the offset of `g` from it.
    fn find(&mut self, g: u32) -> (u32, [i32; 3]) {
        let p = self.parent[g as usize];
        if p == g {
            return (g, [0; 3]);
        }
        let (root, up) = self.find(p);
        let offset = add(self.offset[g as usize], up);
        self.parent[g as usize] = root;
        self.offset[g as usize] = offset;
        (root, offset)
    }

    /// Merge the vertices `(ga, ka)` and `(gb, kb)`, which are the same point.
    fn union(&mut self, (ga, ka): (u32, [i32; 3]), (gb, kb): (u32, [i32; 3])) {
        let (ra, oa) = self.find(ga);
        let (rb, ob) = self.find(gb);
        if ra == rb {
            return;
        }
        // rb = ra + (oa + ka - kb - ob) periods; the smaller index stays the root.
        let rel = sub(sub(add(oa, ka), kb), ob);
        if ra < rb {
            self.parent[rb as usize] = ra;
            self.offset[rb as usize] = rel;
        } else {
            self.parent[ra as usize] = rb;
            self.offset[ra as usize] = rel.map(|o| -o);
        }
        self.merged = true;
    }
}

/// Fail when samples of two different skeletons lie within `tolerance` in the periodic box.
fn check_coincident(
    points: &[DVec3],
    wrapped: &[DVec3],
    site: &[u32],
    vbox: &VoronoiBox,
    tolerance: f64,
) -> Result<()> {
    let mut weld = Weld::new(vbox.size, [true, true, vbox.periodic_z], tolerance);
    let mut owner: Vec<usize> = Vec::new();
    for (i, &p) in wrapped.iter().enumerate() {
        let (g, _) = weld.key(p);
        if g as usize == owner.len() {
            owner.push(i);
            continue;
        }
        let j = owner[g as usize];
        if site[i] != site[j] {
            let (a, b) = (site[j] as usize, site[i] as usize);
            let mut d = p - wrapped[j];
            for axis in 0..2 {
                d[axis] -= (d[axis] / vbox.size[axis]).round() * vbox.size[axis];
            }
            return Err(Error::CoincidentSamples { a, b, point: points[j].to_array(), distance: d.length() });
        }
    }
    Ok(())
}
