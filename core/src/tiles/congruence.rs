//! Congruence classes of tiles: which tiles are copies of one another under a rigid motion
//! (and, on request, a mirror image), so exporters instance one prototype mesh per unique
//! shape and place it with the class's [`RigidMap`]s.
//!
//! Tiles are compared as vertex *sets*, since congruent tiles may be triangulated
//! differently. Cheap invariants (vertex count, volume, area, sorted distances of the
//! vertices from their centroid) reject most pairs. A candidate map comes from a frame of
//! the prototype (centroid, farthest vertex, the vertex farthest from that axis) matched
//! against *every* equally placed vertex pair of the other tile, which keeps it exact for
//! the symmetric tiles (hexagonal prisms, boxes) whose inertia axes are degenerate. The
//! vertex correspondence it induces is re-fitted by least squares (Horn, "Closed-form
//! solution of absolute orientation using unit quaternions", JOSA A 4(4), 1987) and the
//! fitted map is verified vertex by vertex.

use std::collections::HashMap;

use glam::{DMat3, DQuat, DVec3};
use rayon::prelude::*;

use serde::{Deserialize, Serialize};

use crate::tiles::Tile;

/// A rigid motion `q = rotation * p + translation`; `rotation` is orthogonal, with
/// determinant -1 when the map is a mirror image.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RigidMap {
    /// Orthogonal 3x3 matrix.
    pub rotation: DMat3,
    /// Translation applied after the rotation.
    pub translation: DVec3,
}

impl RigidMap {
    /// The identity map.
    pub const IDENTITY: RigidMap = RigidMap { rotation: DMat3::IDENTITY, translation: DVec3::ZERO };

    /// Apply to a point.
    pub fn apply(&self, p: DVec3) -> DVec3 {
        self.rotation * p + self.translation
    }

    /// Whether the map reverses orientation (a mirror image).
    pub fn is_mirror(&self) -> bool {
        self.rotation.determinant() < 0.0
    }
}

/// One congruence class of tiles.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ShapeClass {
    /// Index of the tile whose mesh is the prototype.
    pub prototype: usize,
    /// Every member tile (the prototype included, with the identity) and the map that
    /// takes the prototype's vertices onto it.
    pub members: Vec<(usize, RigidMap)>,
}

/// Tiles grouped by congruence.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ShapeClasses {
    /// For each tile, the index of its class in `classes`.
    pub class_of: Vec<usize>,
    /// The classes, ordered by their prototype's index.
    pub classes: Vec<ShapeClass>,
}

/// Slack for floating-point rounding, relative to the largest coordinate magnitude of the
/// input (tiles live in unwrapped coordinates, possibly far from the origin).
const ROUNDING: f64 = 256.0 * f64::EPSILON;

/// Relative slack on volume and area for rounding, on top of what moving the vertices by
/// the tolerance can change (volume by `tolerance * area`, area by `tolerance * edge length`).
const MEASURE_RELATIVE: f64 = 1e-9;

/// Largest frame condition (farthest radius over the second frame vertex's distance from the
/// first axis) that widens the radius within which a candidate map must hit a vertex;
/// needle-like frames beyond it still match exact copies, noisy ones may be missed.
const FRAME_CONDITION_CAP: f64 = 1e3;

/// Direction `(1, sqrt 2, sqrt 3) / sqrt 6` onto which vertices are projected for
/// nearest-vertex look-ups: its components are rationally independent, so vertices of
/// lattice-aligned tiles (boxes, prisms) do not share projections.
const PROJECTION: DVec3 =
    DVec3::new(0.408_248_290_463_863, 0.577_350_269_189_625_8, std::f64::consts::FRAC_1_SQRT_2);

/// Jacobi sweeps for the 4x4 eigenproblem of the least-squares fit (it converges in 5-6).
const JACOBI_SWEEPS: usize = 32;

/// Group tiles into congruence classes under rigid motions (rotations + translations) and,
/// when `allow_mirror`, reflections. Two tiles are congruent when a RigidMap takes the vertex
/// set of the prototype onto the vertex set of the other within `tolerance` (absolute distance;
/// callers pass ~1e-7 times the domain diagonal) — compare vertex SETS, not triangle lists
/// (congruent tiles may be triangulated differently); also require equal vertex count and
/// volume / area within a relative tolerance. Deterministic: prototypes are the lowest-index
/// tile of each class, classes ordered by prototype, members by index; the prototype's own
/// member entry is RigidMap::IDENTITY.
///
/// Each tile is compared with the prototypes of the classes found so far (those with its
/// vertex count and a close RMS radius) and joins the first one, in prototype order, that
/// it matches; the map is the least-squares fit of the matched vertices, and a proper
/// rotation is preferred over a mirror image when both fit (boxes, prisms). A non-positive
/// or non-finite `tolerance` means congruence up to rounding; tiles with non-finite
/// coordinates form classes of their own.
pub fn shape_classes(tiles: &[Tile], tolerance: f64, allow_mirror: bool) -> ShapeClasses {
    let tolerance = if tolerance.is_finite() && tolerance > 0.0 { tolerance } else { 0.0 };
    let shapes: Vec<Shape<'_>> = tiles.par_iter().map(|tile| Shape::new(tile, tolerance)).collect();
    let magnitude = shapes.iter().map(|shape| shape.magnitude).filter(|m| m.is_finite()).fold(0.0, f64::max);
    let limits = Limits { tolerance, slack: ROUNDING * magnitude, allow_mirror };
    let window = 2.0 * tolerance + limits.slack;

    let mut classes: Vec<ShapeClass> = Vec::new();
    let mut class_of = Vec::with_capacity(tiles.len());
    // Per vertex count: (RMS radius, class) of the prototypes, sorted by radius.
    let mut buckets: HashMap<usize, Vec<(f64, usize)>> = HashMap::new();
    for (i, shape) in shapes.iter().enumerate() {
        let key = shape.rms_radius;
        let comparable = key.is_finite() && shape.magnitude.is_finite();
        let bucket = buckets.entry(shape.vertices.len()).or_default();
        let mut candidates: Vec<usize> = Vec::new();
        if comparable {
            let lo = bucket.partition_point(|&(k, _)| k < key - window);
            let hi = bucket.partition_point(|&(k, _)| k <= key + window);
            candidates = bucket.get(lo..hi).unwrap_or_default().iter().map(|&(_, c)| c).collect();
            candidates.sort_unstable();
        }
        let mut index = None;
        let found = candidates.iter().find_map(|&class| {
            let prototype = &shapes[classes[class].prototype];
            congruence_map(prototype, shape, &mut index, &limits).map(|map| (class, map))
        });
        match found {
            Some((class, map)) => {
                classes[class].members.push((i, map));
                class_of.push(class);
            }
            None => {
                let class = classes.len();
                classes.push(ShapeClass { prototype: i, members: vec![(i, RigidMap::IDENTITY)] });
                class_of.push(class);
                if comparable {
                    let at = bucket.partition_point(|&(k, _)| k <= key);
                    bucket.insert(at, (key, class));
                }
            }
        }
    }
    ShapeClasses { class_of, classes }
}

/// Tolerances shared by all comparisons of one call.
struct Limits {
    /// Absolute distance a mapped vertex may miss its partner by.
    tolerance: f64,
    /// Rounding allowance, absolute.
    slack: f64,
    allow_mirror: bool,
}

/// The invariants and the matching frame of one tile.
struct Shape<'a> {
    vertices: &'a [DVec3],
    /// Mean of the vertices (a rigid map of the vertex set maps it exactly).
    centroid: DVec3,
    /// Distance of each vertex from the centroid.
    radii: Vec<f64>,
    sorted_radii: Vec<f64>,
    rms_radius: f64,
    volume: f64,
    area: f64,
    edge_length: f64,
    /// Largest absolute coordinate.
    magnitude: f64,
    frame: Frame,
}

/// The vertices a candidate map is built from.
#[derive(Clone, Copy)]
enum Frame {
    /// All vertices within tolerance of the centroid (or none at all): translation only.
    Point,
    /// All vertices within tolerance of the line through the centroid and vertex `a`.
    Line {
        a: usize,
        /// Orthonormal, first column towards `a`.
        basis: DMat3,
    },
    /// Vertex `a` farthest from the centroid, vertex `b` farthest from that axis.
    Full {
        a: usize,
        b: usize,
        /// Right-handed orthonormal: towards `a`, towards `b` orthogonal to it, their cross.
        basis: DMat3,
        /// `|a - c| / dist(b, axis)`, capped: how much vertex errors tilt the frame.
        condition: f64,
    },
}

impl Frame {
    /// Radius, in tolerances, within which a frame-built map puts every vertex near its
    /// partner: the vertex error plus the frame's tilt (from the errors of `a`, `b` and the
    /// centroid) over the farthest radius.
    fn reach(&self) -> f64 {
        match self {
            Frame::Point => 6.0,
            Frame::Line { .. } => 12.0,
            Frame::Full { condition, .. } => 5.0 + 5.0 * condition,
        }
    }
}

impl<'a> Shape<'a> {
    fn new(tile: &'a Tile, tolerance: f64) -> Self {
        let vertices = tile.vertices.as_slice();
        let n = vertices.len();
        let centroid = if n == 0 { DVec3::ZERO } else { vertices.iter().sum::<DVec3>() / n as f64 };
        let radii: Vec<f64> = vertices.iter().map(|&v| v.distance(centroid)).collect();
        let mut sorted_radii = radii.clone();
        sorted_radii.sort_unstable_by(f64::total_cmp);
        let rms_radius =
            if n == 0 { 0.0 } else { (radii.iter().map(|r| r * r).sum::<f64>() / n as f64).sqrt() };
        let magnitude = vertices.iter().map(|v| v.abs().max_element()).fold(0.0, f64::max);
        let edge_length = tile
            .triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| vertices[i as usize]);
                0.5 * (a.distance(b) + b.distance(c) + c.distance(a))
            })
            .sum();
        let threshold = tolerance + ROUNDING * magnitude;
        let frame = frame(vertices, centroid, &radii, threshold);
        Shape {
            vertices,
            centroid,
            radii,
            sorted_radii,
            rms_radius,
            volume: tile.volume(),
            area: tile.area(),
            edge_length,
            magnitude,
            frame,
        }
    }
}

/// The matching frame of a vertex set; `threshold` is the distance below which the
/// vertices count as on the centroid or on the axis.
fn frame(vertices: &[DVec3], centroid: DVec3, radii: &[f64], threshold: f64) -> Frame {
    let Some((a, radius)) = argmax(radii.iter().copied()) else {
        return Frame::Point;
    };
    if radius <= threshold {
        return Frame::Point;
    }
    let e1 = (vertices[a] - centroid) / radius;
    match argmax(vertices.iter().map(|&v| off_axis(v - centroid, e1).length())) {
        Some((b, lever)) if lever > threshold => {
            let e2 = off_axis(vertices[b] - centroid, e1) / lever;
            Frame::Full {
                a,
                b,
                basis: DMat3::from_cols(e1, e2, e1.cross(e2)),
                condition: (radius / lever).min(FRAME_CONDITION_CAP),
            }
        }
        _ => Frame::Line { a, basis: basis_along(e1) },
    }
}

/// Index and value of the first maximum, ignoring NaN.
fn argmax(values: impl Iterator<Item = f64>) -> Option<(usize, f64)> {
    values.enumerate().fold(None, |best, (i, v)| match best {
        _ if v.is_nan() => best,
        Some((_, w)) if v <= w => best,
        _ => Some((i, v)),
    })
}

/// The part of `v` orthogonal to the unit vector `axis`.
fn off_axis(v: DVec3, axis: DVec3) -> DVec3 {
    v - axis * axis.dot(v)
}

/// A right-handed orthonormal basis whose first column is the unit vector `axis`.
fn basis_along(axis: DVec3) -> DMat3 {
    let e2 = axis.any_orthonormal_vector();
    DMat3::from_cols(axis, e2, axis.cross(e2))
}

/// The map taking `p`'s vertex set onto `q`'s, if the tiles are congruent. `index` caches
/// `q`'s look-up structure across prototypes.
fn congruence_map(
    p: &Shape<'_>,
    q: &Shape<'_>,
    index: &mut Option<ProjectionIndex>,
    limits: &Limits,
) -> Option<RigidMap> {
    let mut found = None;
    congruence_maps(p, q, index, limits, |map| {
        found = Some(map);
        true
    });
    found
}

/// Every map [`congruence_map`] tries that takes `p`'s vertex set onto `q`'s, passed to
/// `visit` until it returns `true` (stop).
fn congruence_maps(
    p: &Shape<'_>,
    q: &Shape<'_>,
    index: &mut Option<ProjectionIndex>,
    limits: &Limits,
    mut visit: impl FnMut(RigidMap) -> bool,
) {
    let n = p.vertices.len();
    let eps = 2.0 * limits.tolerance + limits.slack;
    if n != q.vertices.len() || !measures_agree(p, q, limits) {
        return;
    }
    if p.sorted_radii.iter().zip(&q.sorted_radii).any(|(a, b)| (a - b).abs() > eps) {
        return;
    }
    let index = index.get_or_insert_with(|| ProjectionIndex::new(q.vertices));
    let mut search = Search {
        p,
        q,
        index,
        reach: p.frame.reach() * limits.tolerance + limits.slack,
        within: limits.tolerance + limits.slack,
        used: vec![0; n],
        stamp: 0,
        partner: vec![0; n],
    };
    // Vertices of `q` as far from its centroid as `p`'s vertex `a` is from `p`'s.
    let towards =
        |a: usize| (0..n).filter(move |&j| (q.radii[j] - p.radii[a]).abs() <= eps && q.radii[j] > 0.0);
    match p.frame {
        Frame::Point => {
            if let Some(map) = search.attempt(DMat3::IDENTITY) {
                visit(map);
            }
        }
        Frame::Line { a, basis } => {
            for ja in towards(a) {
                let f1 = (q.vertices[ja] - q.centroid) / q.radii[ja];
                if search.attempt(basis_along(f1) * basis.transpose()).is_some_and(&mut visit) {
                    return;
                }
            }
        }
        Frame::Full { a, b, basis, .. } => {
            let ab = p.vertices[a].distance(p.vertices[b]);
            let (first, second): (Vec<usize>, Vec<usize>) = (towards(a).collect(), towards(b).collect());
            // Right-handed frames of `q` placed like `p`'s, built lazily: the first
            // candidates usually match.
            let frames = || {
                first.iter().flat_map(|&ja| {
                    let f1 = (q.vertices[ja] - q.centroid) / q.radii[ja];
                    second.iter().filter_map(move |&jb| {
                        let u = off_axis(q.vertices[jb] - q.centroid, f1);
                        let lever = u.length();
                        let placed = jb != ja
                            && (q.vertices[ja].distance(q.vertices[jb]) - ab).abs() <= eps
                            && lever > 0.0;
                        placed.then(|| DMat3::from_cols(f1, u / lever, f1.cross(u / lever)))
                    })
                })
            };
            let handedness: &[bool] = if limits.allow_mirror { &[false, true] } else { &[false] };
            for &mirror in handedness {
                for f in frames() {
                    let f = if mirror { DMat3::from_cols(f.x_axis, f.y_axis, -f.z_axis) } else { f };
                    if search.attempt(f * basis.transpose()).is_some_and(&mut visit) {
                        return;
                    }
                }
            }
        }
    }
}

/// Volume and area agree within what moving the vertices by the tolerance allows.
fn measures_agree(p: &Shape<'_>, q: &Shape<'_>, limits: &Limits) -> bool {
    let allowed = |a: f64, b: f64, spread: f64| {
        (a - b).abs() <= MEASURE_RELATIVE * a.abs().max(b.abs()) + 2.0 * limits.tolerance * spread
    };
    allowed(p.volume, q.volume, p.area.max(q.area))
        && allowed(p.area, q.area, p.edge_length.max(q.edge_length))
}

/// The state of matching one prototype against one tile.
struct Search<'s, 'a> {
    p: &'s Shape<'a>,
    q: &'s Shape<'a>,
    index: &'s ProjectionIndex,
    /// Radius within which a frame-built map must hit a partner vertex.
    reach: f64,
    /// Radius within which the final map must hit every partner vertex.
    within: f64,
    /// `used[j] == stamp`: vertex `j` of `q` already has a partner in this attempt.
    used: Vec<u32>,
    stamp: u32,
    /// Partner in `q` of each vertex of `p`.
    partner: Vec<usize>,
}

impl Search<'_, '_> {
    /// Match every vertex of `p`, rotated by `rotation` about the centroids, to the nearest
    /// free vertex of `q`; re-fit the map to that correspondence and verify it.
    fn attempt(&mut self, rotation: DMat3) -> Option<RigidMap> {
        let (p, q) = (self.p, self.q);
        self.stamp += 1;
        for (i, &v) in p.vertices.iter().enumerate() {
            let x = rotation * (v - p.centroid) + q.centroid;
            let j = self.index.nearest(q.vertices, x, self.reach, &self.used, self.stamp)?;
            self.used[j] = self.stamp;
            self.partner[i] = j;
        }
        let mirror = rotation.determinant() < 0.0;
        let fitted = fit_rotation(p, q, &self.partner, mirror);
        [fitted, rotation]
            .into_iter()
            .map(|r| RigidMap { rotation: r, translation: q.centroid - r * p.centroid })
            .find(|map| {
                p.vertices
                    .iter()
                    .zip(&self.partner)
                    .all(|(&v, &j)| map.apply(v).distance(q.vertices[j]) <= self.within)
            })
    }
}

/// Vertices sorted by their projection on [`PROJECTION`], for nearest-vertex queries.
struct ProjectionIndex {
    keys: Vec<f64>,
    order: Vec<usize>,
}

impl ProjectionIndex {
    fn new(vertices: &[DVec3]) -> Self {
        let mut pairs: Vec<(f64, usize)> =
            vertices.iter().enumerate().map(|(j, v)| (v.dot(PROJECTION), j)).collect();
        pairs.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let (keys, order) = pairs.into_iter().unzip();
        ProjectionIndex { keys, order }
    }

    /// The vertex nearest to `x` within `radius` whose `used` mark is not `stamp`.
    fn nearest(&self, vertices: &[DVec3], x: DVec3, radius: f64, used: &[u32], stamp: u32) -> Option<usize> {
        let key = x.dot(PROJECTION);
        let start = self.keys.partition_point(|&k| k < key - radius);
        let mut best: Option<(usize, f64)> = None;
        for (&k, &j) in self.keys[start..].iter().zip(&self.order[start..]) {
            if k > key + radius {
                break;
            }
            if used[j] == stamp {
                continue;
            }
            let d = vertices[j].distance(x);
            if d <= radius && best.is_none_or(|(_, e)| d < e) {
                best = Some((j, d));
            }
        }
        best.map(|(j, _)| j)
    }
}

/// The rigid motions (mirror images included) that take `tile`'s vertex set onto itself
/// within `tolerance`, the identity first, each once: what a class member's map may be
/// composed with when another map between the same two tiles is wanted.
pub(crate) fn symmetries(tile: &Tile, tolerance: f64) -> Vec<RigidMap> {
    let shape = Shape::new(tile, tolerance);
    let limits = Limits { tolerance, slack: ROUNDING * shape.magnitude, allow_mirror: true };
    let mut index = None;
    let mut found = vec![RigidMap::IDENTITY];
    congruence_maps(&shape, &shape, &mut index, &limits, |map| {
        let same = |m: &RigidMap| (m.rotation - map.rotation).to_cols_array().iter().all(|d| d.abs() < 1e-6);
        if !found.iter().any(same) {
            found.push(map);
        }
        false
    });
    found
}

/// For each vertex of `from`, the vertex of `onto` nearest to its image under `map`, each
/// used once; `None` when some image has no unused vertex within `radius`. The vertex
/// correspondence of a class member ([`ShapeClass::members`]): with `radius` a few times the
/// congruence tolerance it is the one the class's map was verified on.
pub(crate) fn vertex_partners(from: &Tile, onto: &Tile, map: &RigidMap, radius: f64) -> Option<Vec<u32>> {
    if from.vertices.len() != onto.vertices.len() {
        return None;
    }
    let index = ProjectionIndex::new(&onto.vertices);
    let mut used = vec![0_u32; onto.vertices.len()];
    from.vertices
        .iter()
        .map(|&v| {
            let j = index.nearest(&onto.vertices, map.apply(v), radius, &used, 1)?;
            used[j] = 1;
            u32::try_from(j).ok()
        })
        .collect()
}

/// The orthogonal matrix (determinant -1 when `mirror`) that best maps `p`'s vertices about
/// its centroid onto their partners in `q` about its centroid, in the least-squares sense:
/// Horn's unit-quaternion solution (1987), the mirror case fitted to `-p`.
fn fit_rotation(p: &Shape<'_>, q: &Shape<'_>, partner: &[usize], mirror: bool) -> DMat3 {
    let sign = if mirror { -1.0 } else { 1.0 };
    // s[r][c] = sum of a_r * b_c over the pairs (a in p, b in q).
    let mut s = [[0.0; 3]; 3];
    for (&v, &j) in p.vertices.iter().zip(partner) {
        let a = ((v - p.centroid) * sign).to_array();
        let b = (q.vertices[j] - q.centroid).to_array();
        for (row, ar) in s.iter_mut().zip(a) {
            for (entry, bc) in row.iter_mut().zip(b) {
                *entry += ar * bc;
            }
        }
    }
    let [[sxx, sxy, sxz], [syx, syy, syz], [szx, szy, szz]] = s;
    let n = [
        [sxx + syy + szz, syz - szy, szx - sxz, sxy - syx],
        [syz - szy, sxx - syy - szz, sxy + syx, szx + sxz],
        [szx - sxz, sxy + syx, syy - sxx - szz, syz + szy],
        [sxy - syx, szx + sxz, syz + szy, szz - sxx - syy],
    ];
    let [w, x, y, z] = dominant_eigenvector(n);
    DMat3::from_quat(DQuat::from_xyzw(x, y, z, w).normalize()) * sign
}

/// Unit eigenvector of the largest eigenvalue of a symmetric 4x4 matrix (cyclic Jacobi).
fn dominant_eigenvector(mut a: [[f64; 4]; 4]) -> [f64; 4] {
    const PAIRS: [(usize, usize); 6] = [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)];
    let mut v: [[f64; 4]; 4] = std::array::from_fn(|i| std::array::from_fn(|j| f64::from(i == j)));
    for _ in 0..JACOBI_SWEEPS {
        let off: f64 = PAIRS.iter().map(|&(i, j)| a[i][j] * a[i][j]).sum();
        let diagonal: f64 = (0..4).map(|i| a[i][i] * a[i][i]).sum();
        if off <= 1e-32 * (diagonal + off) {
            break;
        }
        for (i, j) in PAIRS {
            let aij = a[i][j];
            if aij == 0.0 {
                continue;
            }
            let theta = (a[j][j] - a[i][i]) / (2.0 * aij);
            let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
            let c = 1.0 / (t * t + 1.0).sqrt();
            let s = t * c;
            // a <- J^T a J and v <- v J, with J the rotation in the (i, j) plane.
            for row in a.iter_mut().chain(v.iter_mut()) {
                let (x, y) = (row[i], row[j]);
                row[i] = c * x - s * y;
                row[j] = s * x + c * y;
            }
            let (ri, rj) = (a[i], a[j]);
            a[i] = std::array::from_fn(|k| c * ri[k] - s * rj[k]);
            a[j] = std::array::from_fn(|k| s * ri[k] + c * rj[k]);
        }
    }
    let top = argmax((0..4).map(|i| a[i][i])).map_or(0, |(i, _)| i);
    std::array::from_fn(|k| v[k][top])
}

#[cfg(test)]
mod tests {
    use std::f64::consts::{PI, TAU};

    use glam::{DMat3, DQuat, DVec2, DVec3};
    use proptest::prelude::*;

    use super::*;
    use crate::tiles::Neighbor;

    /// Absolute tolerance of the tests: ~1e-7 of a domain diagonal of ~10.
    const TOL: f64 = 1e-6;

    /// SplitMix64: deterministic pseudo-random numbers for test geometry.
    struct Rng(u64);

    impl Rng {
        fn unit(&mut self) -> f64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^= z >> 31;
            (z >> 11) as f64 / (1u64 << 53) as f64
        }

        fn range(&mut self, lo: f64, hi: f64) -> f64 {
            lo + (hi - lo) * self.unit()
        }

        /// A uniformly random rotation (Shoemake).
        fn rotation(&mut self) -> DMat3 {
            let (u1, u2, u3) = (self.unit(), self.unit(), self.unit());
            let (s, t) = ((1.0 - u1).sqrt(), u1.sqrt());
            let q = DQuat::from_xyzw(
                s * (TAU * u2).sin(),
                s * (TAU * u2).cos(),
                t * (TAU * u3).sin(),
                t * (TAU * u3).cos(),
            );
            DMat3::from_quat(q.normalize())
        }

        fn vector(&mut self, size: f64) -> DVec3 {
            DVec3::new(self.range(-size, size), self.range(-size, size), self.range(-size, size))
        }
    }

    fn tile(vertices: Vec<DVec3>, triangles: Vec<[u32; 3]>) -> Tile {
        let neighbors = vec![Neighbor::Top; triangles.len()];
        let tile = Tile { vertices, triangles, neighbors };
        let check = tile.check();
        assert!(check.closed && check.manifold && check.outward, "test tile is invalid: {check:?}");
        tile
    }

    /// An irregular star-shaped polyhedron on a latitude-longitude grid with random radii
    /// and jittered angles: no symmetry at all, hence chiral.
    fn irregular(seed: u64) -> Tile {
        let (rings, around) = (6, 9);
        let mut rng = Rng(seed);
        let mut vertices = vec![DVec3::Z * rng.range(0.8, 1.2)];
        for k in 1..rings {
            for j in 0..around {
                let theta = PI * (k as f64 + rng.range(-0.2, 0.2)) / rings as f64;
                let phi = TAU * (j as f64 + rng.range(-0.25, 0.25)) / around as f64;
                let r = rng.range(0.7, 1.3);
                vertices.push(r * DVec3::new(theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos()));
            }
        }
        vertices.push(-DVec3::Z * rng.range(0.8, 1.2));
        let south = (vertices.len() - 1) as u32;
        let at = |k: usize, j: usize| (1 + (k - 1) * around + j % around) as u32;
        let mut triangles = Vec::new();
        for j in 0..around {
            triangles.push([0, at(1, j), at(1, j + 1)]);
            for k in 1..rings - 1 {
                triangles.push([at(k, j), at(k + 1, j), at(k + 1, j + 1)]);
                triangles.push([at(k, j), at(k + 1, j + 1), at(k, j + 1)]);
            }
            triangles.push([at(rings - 1, j), south, at(rings - 1, j + 1)]);
        }
        tile(vertices, triangles)
    }

    /// A prism over a convex counter-clockwise polygon, from `z = 0` to `height`, with the
    /// top twisted by `twist` radians; caps are fans from vertex `fan`, side quads are split
    /// along the diagonal chosen by `diagonal`.
    fn prism(polygon: &[DVec2], height: f64, twist: f64, fan: usize, diagonal: bool) -> Tile {
        let m = polygon.len();
        let rotate = DMat3::from_rotation_z(twist);
        let mut vertices: Vec<DVec3> = polygon.iter().map(|p| p.extend(0.0)).collect();
        vertices.extend(polygon.iter().map(|p| rotate * p.extend(height)));
        let bottom = |i: usize| (i % m) as u32;
        let top = |i: usize| (m + i % m) as u32;
        let mut triangles = Vec::new();
        for k in 1..m - 1 {
            let (a, b, c) = (fan, fan + k, fan + k + 1);
            triangles.push([bottom(a), bottom(c), bottom(b)]);
            triangles.push([top(a), top(b), top(c)]);
        }
        for i in 0..m {
            let (a, b, c, d) = (bottom(i), bottom(i + 1), top(i + 1), top(i));
            if diagonal {
                triangles.extend([[a, b, c], [a, c, d]]);
            } else {
                triangles.extend([[a, b, d], [b, c, d]]);
            }
        }
        tile(vertices, triangles)
    }

    fn regular_polygon(sides: usize, radius: f64) -> Vec<DVec2> {
        (0..sides).map(|i| radius * DVec2::from_angle(TAU * i as f64 / sides as f64)).collect()
    }

    fn hex_prism() -> Tile {
        prism(&regular_polygon(6, 1.0), 0.8, 0.0, 0, true)
    }

    fn block(x: f64, y: f64, z: f64) -> Tile {
        let rectangle = [DVec2::ZERO, DVec2::new(x, 0.0), DVec2::new(x, y), DVec2::new(0.0, y)];
        prism(&rectangle, z, 0.0, 0, true)
    }

    /// The tile moved by `q = rotation * p + translation`, re-oriented outward if mirrored.
    fn moved(tile: &Tile, rotation: DMat3, translation: DVec3) -> Tile {
        let mirror = rotation.determinant() < 0.0;
        Tile {
            vertices: tile.vertices.iter().map(|&v| rotation * v + translation).collect(),
            triangles: tile
                .triangles
                .iter()
                .map(|&[a, b, c]| if mirror { [a, c, b] } else { [a, b, c] })
                .collect(),
            neighbors: tile.neighbors.clone(),
        }
    }

    fn mirror_x() -> DMat3 {
        DMat3::from_diagonal(DVec3::new(-1.0, 1.0, 1.0))
    }

    fn oblique() -> DMat3 {
        DMat3::from_axis_angle(DVec3::new(0.3, -0.5, 0.8).normalize(), 1.234)
    }

    /// The map takes the prototype's vertex set one-to-one onto the member's within `tol`,
    /// and its rotation is orthogonal.
    fn assert_maps_onto(prototype: &Tile, member: &Tile, map: &RigidMap, tol: f64) {
        let r = map.rotation;
        assert!((r.transpose() * r - DMat3::IDENTITY).to_cols_array().iter().all(|e| e.abs() < 1e-12));
        assert!((r.determinant().abs() - 1.0).abs() < 1e-12);
        assert_eq!(prototype.vertices.len(), member.vertices.len());
        let mut hit = vec![false; member.vertices.len()];
        for &v in &prototype.vertices {
            let x = map.apply(v);
            let j = member.vertices.iter().position(|w| w.distance(x) <= tol);
            let j = j.unwrap_or_else(|| panic!("{x} is not within {tol} of a member vertex"));
            assert!(!hit[j], "two prototype vertices map onto member vertex {j}");
            hit[j] = true;
        }
    }

    /// Every tile is in exactly one class, `class_of` agrees with the members, prototypes
    /// are the lowest member and carry the identity, order is by prototype and by index,
    /// and every map reproduces its member's vertex set.
    fn assert_consistent(tiles: &[Tile], classes: &ShapeClasses, tol: f64) {
        assert_eq!(classes.class_of.len(), tiles.len());
        let mut seen = vec![0; tiles.len()];
        for (k, class) in classes.classes.iter().enumerate() {
            assert_eq!(class.members.first(), Some(&(class.prototype, RigidMap::IDENTITY)));
            assert!(class.members.windows(2).all(|w| w[0].0 < w[1].0));
            for (i, map) in &class.members {
                assert_eq!(classes.class_of[*i], k);
                seen[*i] += 1;
                assert_maps_onto(&tiles[class.prototype], &tiles[*i], map, tol);
            }
        }
        assert!(seen.iter().all(|&s| s == 1));
        assert!(classes.classes.windows(2).all(|w| w[0].prototype < w[1].prototype));
    }

    #[test]
    fn empty_input_gives_no_classes() {
        let classes = shape_classes(&[], TOL, true);
        assert!(classes.class_of.is_empty() && classes.classes.is_empty());
    }

    #[test]
    fn translated_copy_joins_the_prototype() {
        let a = irregular(1);
        let b = a.translated(DVec3::new(3.5, -2.25, 0.75));
        let tiles = [a, b];
        let classes = shape_classes(&tiles, TOL, false);
        assert_eq!(classes.class_of, vec![0, 0]);
        let (member, map) = classes.classes[0].members[1];
        assert_eq!(member, 1);
        assert!(!map.is_mirror());
        assert_consistent(&tiles, &classes, TOL);
    }

    #[test]
    fn rotated_copy_joins_with_the_true_rotation() {
        let a = irregular(2);
        let b = moved(&a, oblique(), DVec3::new(-4.0, 1.5, 2.0));
        let tiles = [a, b];
        let classes = shape_classes(&tiles, TOL, false);
        assert_eq!(classes.class_of, vec![0, 0]);
        let map = classes.classes[0].members[1].1;
        // The shape has no symmetry, so the map is unique.
        assert!((map.rotation - oblique()).to_cols_array().iter().all(|e| e.abs() < 1e-9));
        assert_consistent(&tiles, &classes, TOL);
    }

    #[test]
    fn mirror_image_joins_only_when_allowed() {
        let a = irregular(3);
        let b = moved(&a, oblique() * mirror_x(), DVec3::new(1.0, 2.0, 3.0));
        let tiles = [a, b];
        let with = shape_classes(&tiles, TOL, true);
        assert_eq!(with.class_of, vec![0, 0]);
        assert!(with.classes[0].members[1].1.is_mirror());
        assert_consistent(&tiles, &with, TOL);
        let without = shape_classes(&tiles, TOL, false);
        assert_eq!(without.class_of, vec![0, 1]);
        assert_consistent(&tiles, &without, TOL);
    }

    #[test]
    fn mirrored_twisted_prism_is_chiral_despite_its_symmetry() {
        let a = prism(&regular_polygon(6, 1.0), 1.0, 0.35, 0, true);
        let b = moved(&a, mirror_x() * DMat3::from_rotation_z(0.4), DVec3::new(2.0, 0.0, 1.0));
        let c = moved(&a, oblique(), DVec3::new(0.0, 5.0, 0.0));
        let tiles = [a, b, c];
        let without = shape_classes(&tiles, TOL, false);
        assert_eq!(without.class_of, vec![0, 1, 0]);
        assert_consistent(&tiles, &without, TOL);
        let with = shape_classes(&tiles, TOL, true);
        assert_eq!(with.class_of, vec![0, 0, 0]);
        assert!(with.classes[0].members[1].1.is_mirror());
        assert_consistent(&tiles, &with, TOL);
    }

    #[test]
    fn same_vertex_set_bounding_another_solid_is_another_class() {
        // The twisted prism's side quads are not planar: the other diagonals bound a solid
        // of another volume on the very same vertices.
        let hexagon = regular_polygon(6, 1.0);
        let a = prism(&hexagon, 1.0, 0.35, 0, true);
        let b = prism(&hexagon, 1.0, 0.35, 0, false).translated(DVec3::X * 4.0);
        assert!((a.volume() - b.volume()).abs() > 1e-3);
        let tiles = [a, b];
        assert_eq!(shape_classes(&tiles, TOL, true).class_of, vec![0, 1]);
    }

    #[test]
    fn mirror_of_an_achiral_box_is_a_proper_rotation() {
        let a = block(1.0, 2.0, 3.0);
        let b = moved(&a, oblique() * mirror_x(), DVec3::new(5.0, 5.0, 5.0));
        let tiles = [a, b];
        for allow_mirror in [false, true] {
            let classes = shape_classes(&tiles, TOL, allow_mirror);
            assert_eq!(classes.class_of, vec![0, 0]);
            assert!(!classes.classes[0].members[1].1.is_mirror());
            assert_consistent(&tiles, &classes, TOL);
        }
    }

    #[test]
    fn perturbed_vertex_makes_its_own_class() {
        let a = irregular(4);
        for vertex in [0, 17, 46] {
            let mut b = moved(&a, oblique(), DVec3::new(2.0, -1.0, 0.5));
            b.vertices[vertex] += DVec3::new(0.6, -0.48, 0.64) * (100.0 * TOL);
            let tiles = [a.clone(), b];
            for allow_mirror in [false, true] {
                assert_eq!(shape_classes(&tiles, TOL, allow_mirror).class_of, vec![0, 1]);
            }
        }
        // Two vertices moved tangentially in opposite directions keep the centroid and
        // every radius, so only the vertex check can tell.
        let b = moved(&a, oblique(), DVec3::new(2.0, -1.0, 0.5));
        let centroid = b.vertices.iter().sum::<DVec3>() / b.vertices.len() as f64;
        let (i, j) = (10, 30);
        let d = (b.vertices[i] - centroid).cross(b.vertices[j] - centroid).normalize();
        for distance in [3.0 * TOL, 100.0 * TOL] {
            let mut c = b.clone();
            c.vertices[i] += d * distance;
            c.vertices[j] -= d * distance;
            let tiles = [a.clone(), c];
            assert_eq!(shape_classes(&tiles, TOL, true).class_of, vec![0, 1]);
        }

        let mut c = hex_prism().translated(DVec3::X * 3.0);
        c.vertices[7].z += 100.0 * TOL;
        let tiles = [hex_prism(), c];
        assert_eq!(shape_classes(&tiles, TOL, true).class_of, vec![0, 1]);
    }

    #[test]
    fn noise_within_tolerance_still_matches() {
        // Every vertex off by 0.6 tolerance: a map built from three noisy frame vertices
        // misses by more than the tolerance; the least-squares fit must not.
        for seed in 0..40 {
            let a = irregular(seed + 5);
            let mut b = moved(&a, oblique(), DVec3::new(0.5, 0.25, -3.0));
            let mut rng = Rng(seed + 99);
            for v in &mut b.vertices {
                *v += rng.vector(1.0).normalize_or_zero() * (0.6 * TOL);
            }
            let tiles = [a, b];
            let classes = shape_classes(&tiles, TOL, false);
            assert_eq!(classes.class_of, vec![0, 0], "seed {seed}");
            assert_consistent(&tiles, &classes, TOL);
        }
    }

    #[test]
    fn symmetric_prisms_and_boxes_classify_together() {
        let hex = hex_prism();
        let cube = block(1.0, 1.0, 1.0);
        let tiles = vec![
            hex.clone(),
            moved(&hex, DMat3::from_rotation_z(PI / 3.0), DVec3::new(3.0, 1.0, 0.0)),
            moved(&hex, oblique(), DVec3::new(-2.0, 4.0, 1.0)),
            // The same prism triangulated differently.
            prism(&regular_polygon(6, 1.0), 0.8, 0.0, 2, false).translated(DVec3::Y * 7.0),
            cube.clone(),
            moved(&cube, DMat3::from_rotation_x(PI / 2.0), DVec3::new(9.0, 0.0, 0.0)),
            moved(&cube, oblique(), DVec3::new(0.0, 0.0, -6.0)),
            block(1.0, 1.0, 1.2),
            prism(&regular_polygon(6, 1.0), 0.9, 0.0, 0, true),
        ];
        for allow_mirror in [false, true] {
            let classes = shape_classes(&tiles, TOL, allow_mirror);
            assert_eq!(classes.class_of, vec![0, 0, 0, 0, 1, 1, 1, 2, 3]);
            assert_consistent(&tiles, &classes, TOL);
            assert!(classes.classes.iter().flat_map(|c| &c.members).all(|(_, m)| !m.is_mirror()));
        }
    }

    #[test]
    fn classification_is_deterministic_and_permutation_invariant() {
        let mut rng = Rng(7);
        let shapes = [irregular(8), hex_prism(), block(1.0, 2.0, 0.5)];
        let tiles: Vec<Tile> =
            (0..60).map(|i| moved(&shapes[(i * 7) % 3], rng.rotation(), rng.vector(10.0))).collect();
        let first = shape_classes(&tiles, TOL, true);
        assert_eq!(first, shape_classes(&tiles, TOL, true));
        assert_consistent(&tiles, &first, TOL);

        // Reversing the input relabels the classes but keeps the partition.
        let reversed: Vec<Tile> = tiles.iter().rev().cloned().collect();
        let second = shape_classes(&reversed, TOL, true);
        assert_consistent(&reversed, &second, TOL);
        let n = tiles.len();
        for i in 0..n {
            for j in 0..n {
                let together = first.class_of[i] == first.class_of[j];
                assert_eq!(together, second.class_of[n - 1 - i] == second.class_of[n - 1 - j]);
            }
        }
    }

    #[test]
    fn satin_tiles_without_mirror_images_are_still_two_shapes() {
        // The map of the five-end satin that joins its four orbits of warp-under crossings
        // (a quarter turn about z with z -> T - z, tests/gat.rs) is improper, yet the tiles
        // are properly congruent too: each is its own mirror image up to a motion (achiral),
        // so one mould serves all twenty.
        let params = [("spacing".to_string(), 0.05)].into_iter().collect();
        let (a, _) =
            crate::preset::generate("satin", &params, crate::job::Control::default()).expect("satin");
        let tol = crate::tiles::CONGRUENCE_TOLERANCE * a.domain.size.length();
        let mut sizes: Vec<usize> =
            shape_classes(&a.tiles, tol, false).classes.iter().map(|c| c.members.len()).collect();
        sizes.sort_unstable();
        assert_eq!(sizes, [5, 20]);
    }

    #[test]
    fn thousands_of_copies_give_three_classes() {
        let mut rng = Rng(11);
        let shapes = [irregular(12), hex_prism(), block(0.5, 1.0, 1.5)];
        let tiles: Vec<Tile> = (0..2000)
            .map(|i| {
                let mut rotation = rng.rotation();
                if i % 5 == 0 {
                    rotation *= mirror_x();
                }
                moved(&shapes[i % 3], rotation, rng.vector(20.0))
            })
            .collect();
        let classes = shape_classes(&tiles, 4.0 * TOL, true);
        assert_eq!(classes.classes.len(), 3);
        assert_eq!(classes.classes.iter().map(|c| c.prototype).collect::<Vec<_>>(), vec![0, 1, 2]);
        assert_consistent(&tiles, &classes, 4.0 * TOL);
    }

    #[test]
    fn degenerate_tiles_do_not_panic() {
        let point = Tile { vertices: vec![DVec3::ONE; 3], triangles: vec![], neighbors: vec![] };
        let line = Tile {
            vertices: vec![DVec3::ZERO, DVec3::X, DVec3::X * 3.0],
            triangles: vec![],
            neighbors: vec![],
        };
        let line_moved = Tile {
            vertices: line.vertices.iter().map(|&v| oblique() * v + DVec3::Y).collect(),
            ..line.clone()
        };
        let broken = Tile { vertices: vec![DVec3::NAN, DVec3::ONE], triangles: vec![], neighbors: vec![] };
        let tiles = [point.clone(), point.translated(DVec3::Z), line, line_moved, broken.clone(), broken];
        let classes = shape_classes(&tiles, TOL, true);
        assert_eq!(classes.class_of, vec![0, 0, 1, 1, 2, 3]);
        assert_eq!(classes, shape_classes(&tiles, f64::NAN, true));
    }

    #[test]
    fn fitted_rotation_recovers_a_known_map() {
        let tile = irregular(13);
        for rotation in [oblique(), oblique() * mirror_x(), DMat3::IDENTITY, DMat3::from_rotation_y(PI)] {
            let copy = moved(&tile, rotation, DVec3::new(1.0, -2.0, 3.0));
            let (p, q) = (Shape::new(&tile, TOL), Shape::new(&copy, TOL));
            let partner: Vec<usize> = (0..tile.vertices.len()).collect();
            let fitted = fit_rotation(&p, &q, &partner, rotation.determinant() < 0.0);
            assert!((fitted - rotation).to_cols_array().iter().all(|e| e.abs() < 1e-12));
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        #[test]
        fn any_rigid_copy_joins_with_its_map(
            axis in (-1.0..1.0f64, -1.0..1.0f64, -1.0..1.0f64),
            angle in -PI..PI,
            shift in (-50.0..50.0f64, -50.0..50.0f64, -50.0..50.0f64),
            mirror: bool,
            seed in 0..1000u64,
        ) {
            let axis = DVec3::new(axis.0, axis.1, axis.2).normalize_or(DVec3::Z);
            let mut rotation = DMat3::from_axis_angle(axis, angle);
            if mirror {
                rotation *= mirror_x();
            }
            let a = irregular(seed);
            let b = moved(&a, rotation, DVec3::new(shift.0, shift.1, shift.2));
            let tiles = [a, b];
            let classes = shape_classes(&tiles, TOL, true);
            prop_assert_eq!(&classes.class_of, &vec![0, 0]);
            let map = classes.classes[0].members[1].1;
            prop_assert_eq!(map.is_mirror(), mirror);
            prop_assert!((map.rotation - rotation).to_cols_array().iter().all(|e| e.abs() < 1e-9));
            assert_consistent(&tiles, &classes, TOL);
        }
    }
}
