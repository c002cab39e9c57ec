//! Independent correctness oracle for the Delaunay loft (`tessera_core::loft::build`).
//!
//! Written from the definition of the loft only, without the engine's algorithm: tile `i` is
//! the solid whose slice at every height `z` is the periodic 2D Voronoi cell of site `i` (the
//! position of curve `i` at `z`) among all sites at `z` and their lattice images. The engine
//! promises that every tile surface is within `tol` of the exact surface and vice versa, with
//! exact caps. The oracle measures this in horizontal slices:
//!
//! * its own curve evaluation (only checked once against `ControlCurve::eval` as an input
//!   sanity check, never used for the measurement);
//! * the exact periodic Voronoi cell by half-plane clipping with a certified candidate range
//!   (cross-checked against brute force, and the cells at each height must cover `W H`);
//! * the mesh slice at `z` (each triangle cut by the plane, segments chained through the
//!   mesh edges they cross), moved by the lattice vector that brings it onto the exact cell;
//! * the Hausdorff distance between the two boundaries, certified to `1e-7 tol` by branch and
//!   bound along every edge (the farthest point is often inside an edge, not at a vertex);
//! * every side vertex of every tile against the exact cell at its own height (a vertex is a
//!   surface point, so the contract bounds it too), and the caps against the exact cells at
//!   `z = 0` and `z = T` (exact up to rounding);
//! * the tile volume against the integral of the exact cell area, with the bound
//!   `|V_mesh - V_exact| <= tol * int P(z) dz + pi tol^2 T` that the slice contract implies.
//!
//! Heights per case: random ones, midpoints of random intervals of `Assembly::layers` (where a
//! chord is farthest from a curved surface), heights 1e-9 T above random layers, and 1e-9 T
//! inside both caps; none within 1e-12 T of a mesh vertex.
//!
//! Every failure message names the case, tile, height, measured distance and tolerance; each
//! case prints two summary lines (run with `--nocapture`): largest slice distance / tol (with
//! the true 3D distance of that worst point / tol), the share of slices over tol, the largest
//! distance / tol next to layers and at vertices, the cap error, the largest volume error /
//! bound, then where the worst slice and vertex are. `LOFT_ORACLE_DUMP=1` also prints the
//! curves and the worst slice polygons.

use std::collections::HashMap;
use std::f64::consts::{PI, TAU};
use std::time::Instant;

use glam::{DVec2, DVec3};
use tessera_core::input::{ControlCurve, Interpolation};
use tessera_core::loft::{build, LoftOptions};
use tessera_core::{job::Control, Domain, Tile};

// ---------------------------------------------------------------------------------------------
// Deterministic random numbers
// ---------------------------------------------------------------------------------------------

/// xorshift64 generator (deterministic, no external state).
struct Rng(u64);

impl Rng {
    fn new(seed: u64) -> Self {
        // Scramble the seed so that small seeds give unrelated streams; never zero.
        Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }

    fn next_u64(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        self.0 = x;
        x
    }

    /// Uniform in `[0, 1)`.
    fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.uniform()
    }

    /// A uniformly random unit vector.
    fn direction(&mut self) -> DVec2 {
        let a = self.range(0.0, TAU);
        DVec2::new(a.cos(), a.sin())
    }
}

// ---------------------------------------------------------------------------------------------
// Curves: the oracle's own evaluation
// ---------------------------------------------------------------------------------------------

/// A control curve as the oracle generates and evaluates it.
#[derive(Clone, Debug)]
enum Curve {
    /// Straight segments between points with increasing z from 0 to T.
    Polyline(Vec<DVec3>),
    /// Cubic Hermite in z through `points` with explicit tangents `dx/dz, dy/dz`.
    Hermite { points: Vec<DVec3>, tangents: Vec<DVec2> },
    /// `centre + amplitude * cos(2 pi cycles z / T + phase)` per axis.
    Cosine { centre: DVec2, amplitude: DVec2, cycles: f64, phase: f64 },
    /// `centre + radius (cos a, sin a)`, `a = phase + 2 pi turns z / T`.
    Circular { centre: DVec2, radius: f64, turns: f64, phase: f64 },
}

/// Index `k` of the segment `p[k]..p[k+1]` containing `z` (clamped to the first/last one).
fn segment_index(p: &[DVec3], z: f64) -> usize {
    let below = p.partition_point(|q| q.z <= z);
    below.saturating_sub(1).min(p.len() - 2)
}

impl Curve {
    /// Position of the curve at height `z` in a domain of thickness `t`.
    fn at(&self, z: f64, t: f64) -> DVec2 {
        match self {
            Curve::Polyline(p) => {
                let k = segment_index(p, z);
                let (a, b) = (p[k], p[k + 1]);
                let s = (z - a.z) / (b.z - a.z);
                DVec2::new(a.x + (b.x - a.x) * s, a.y + (b.y - a.y) * s)
            }
            Curve::Hermite { points, tangents } => {
                let k = segment_index(points, z);
                let (a, b) = (points[k], points[k + 1]);
                let dz = b.z - a.z;
                let s = (z - a.z) / dz;
                let (s2, s3) = (s * s, s * s * s);
                let h00 = 2.0 * s3 - 3.0 * s2 + 1.0;
                let h10 = s3 - 2.0 * s2 + s;
                let h01 = -2.0 * s3 + 3.0 * s2;
                let h11 = s3 - s2;
                a.truncate() * h00
                    + tangents[k] * (dz * h10)
                    + b.truncate() * h01
                    + tangents[k + 1] * (dz * h11)
            }
            Curve::Cosine { centre, amplitude, cycles, phase } => {
                *centre + *amplitude * (TAU * cycles * z / t + phase).cos()
            }
            Curve::Circular { centre, radius, turns, phase } => {
                let a = phase + TAU * turns * z / t;
                *centre + *radius * DVec2::new(a.cos(), a.sin())
            }
        }
    }

    /// The same curve as engine input.
    fn to_engine(&self) -> ControlCurve {
        match self {
            Curve::Polyline(p) => ControlCurve::through(p.clone(), Interpolation::Linear),
            Curve::Hermite { points, tangents } => ControlCurve::Points {
                points: points.clone(),
                interpolation: Interpolation::Hermite,
                tangents: Some(tangents.clone()),
            },
            Curve::Cosine { centre, amplitude, cycles, phase } => ControlCurve::Cosine {
                centre: *centre,
                amplitude: *amplitude,
                cycles: *cycles,
                phase: *phase,
            },
            Curve::Circular { centre, radius, turns, phase } => {
                ControlCurve::Circular { centre: *centre, radius: *radius, turns: *turns, phase: *phase }
            }
        }
    }
}

/// The kinds of random curve sets.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    /// Straight vertical lines: every tile is a prism of a fixed cell (known answer).
    Vertical,
    Linear,
    Hermite,
    Cosine,
    Circular,
}

/// `n` random curves of `kind` in a `w x h x t` domain; each site drifts about 0.35 of the
/// mean site spacing over the thickness.
fn random_curves(kind: Kind, n: usize, w: f64, h: f64, t: f64, seed: u64) -> Vec<Curve> {
    let mut rng = Rng::new(seed);
    let spacing = (w * h / n as f64).sqrt();
    let drift = 0.35 * spacing;
    (0..n)
        .map(|_| {
            let p0 = DVec2::new(rng.uniform() * w, rng.uniform() * h);
            match kind {
                Kind::Vertical => Curve::Polyline(vec![p0.extend(0.0), p0.extend(t)]),
                Kind::Linear => {
                    let p1 = p0 + rng.direction() * drift;
                    Curve::Polyline(vec![p0.extend(0.0), p1.extend(t)])
                }
                Kind::Hermite => {
                    let d = rng.direction() * drift;
                    let zm = t * rng.range(0.35, 0.65);
                    let pm = p0 + d * (zm / t) + d.perp() * rng.range(-0.3, 0.3);
                    let p1 = p0 + d;
                    let mut tangent = || d / t + rng.direction() * (0.3 * drift / t);
                    let tangents = vec![tangent(), tangent(), tangent()];
                    Curve::Hermite { points: vec![p0.extend(0.0), pm.extend(zm), p1.extend(t)], tangents }
                }
                Kind::Cosine => Curve::Cosine {
                    centre: p0,
                    amplitude: DVec2::new(rng.range(-0.5, 0.5), rng.range(-0.5, 0.5)) * drift,
                    cycles: rng.range(0.5, 1.5),
                    phase: rng.range(0.0, TAU),
                },
                Kind::Circular => Curve::Circular {
                    centre: p0,
                    radius: 0.5 * drift * rng.range(0.5, 1.0),
                    turns: rng.range(-1.0, 1.0),
                    phase: rng.range(0.0, TAU),
                },
            }
        })
        .collect()
}

// ---------------------------------------------------------------------------------------------
// Planar polygon helpers
// ---------------------------------------------------------------------------------------------

/// Signed area (positive for counter-clockwise).
fn signed_area(p: &[DVec2]) -> f64 {
    if p.len() < 3 {
        return 0.0;
    }
    let o = p[0];
    (1..p.len() - 1).map(|k| (p[k] - o).perp_dot(p[k + 1] - o)).sum::<f64>() * 0.5
}

fn perimeter(p: &[DVec2]) -> f64 {
    (0..p.len()).map(|k| p[k].distance(p[(k + 1) % p.len()])).sum()
}

/// Area centroid of a set of loops (vertex mean if the area vanishes).
fn centroid(loops: &[Vec<DVec2>]) -> DVec2 {
    let o = loops.iter().find_map(|l| l.first().copied()).unwrap_or_default();
    let (mut m, mut a) = (DVec2::ZERO, 0.0);
    for l in loops {
        for k in 0..l.len() {
            let (p, q) = (l[k] - o, l[(k + 1) % l.len()] - o);
            let c = p.perp_dot(q);
            a += c;
            m += (p + q) * c;
        }
    }
    if a.abs() > 1e-300 {
        o + m / (3.0 * a)
    } else {
        let count = loops.iter().map(Vec::len).sum::<usize>().max(1);
        loops.iter().flatten().fold(DVec2::ZERO, |s, &p| s + p) / count as f64
    }
}

/// Area centroid of one polygon.
fn polygon_centroid(p: &[DVec2]) -> DVec2 {
    centroid(std::slice::from_ref(&p.to_vec()))
}

/// Boundary edges of a set of closed loops.
fn edges(loops: &[Vec<DVec2>]) -> Vec<(DVec2, DVec2)> {
    loops.iter().flat_map(|l| (0..l.len()).map(move |k| (l[k], l[(k + 1) % l.len()]))).collect()
}

/// Distance from `p` to the segment `a..b`.
fn point_segment_distance(p: DVec2, a: DVec2, b: DVec2) -> f64 {
    let ab = b - a;
    let l2 = ab.length_squared();
    let s = if l2 > 0.0 { ((p - a).dot(ab) / l2).clamp(0.0, 1.0) } else { 0.0 };
    p.distance(a + ab * s)
}

/// Distance from `p` to the boundary of the closed polygon `c`.
fn boundary_distance(p: DVec2, c: &[DVec2]) -> f64 {
    (0..c.len()).map(|k| point_segment_distance(p, c[k], c[(k + 1) % c.len()])).fold(f64::INFINITY, f64::min)
}

/// Whether `p` is inside the convex counter-clockwise polygon `c`.
fn inside_convex(p: DVec2, c: &[DVec2]) -> bool {
    (0..c.len()).all(|k| (c[(k + 1) % c.len()] - c[k]).perp_dot(p - c[k]) >= 0.0)
}

// ---------------------------------------------------------------------------------------------
// Hausdorff distance between polygon boundaries (certified)
// ---------------------------------------------------------------------------------------------

/// Result of a Hausdorff computation: the true distance lies in `lower..=upper`, with
/// `upper - lower <= eps`; `at` is a boundary point where `lower` is attained.
#[derive(Clone, Copy, Debug)]
struct Hausdorff {
    lower: f64,
    upper: f64,
    at: DVec2,
}

/// Directed Hausdorff distance `max_{a in A} dist(a, B)` from the boundary edges `a` to the
/// boundary edges `b`, by branch and bound on every edge of `A`.
///
/// On a sub-interval `[t0, t1]` of an edge, `f(t) = min_k g_k(t)` with `g_k` the distance to
/// edge `k` of `B`: each `g_k` is convex along a line, so `f <= min_k max(g_k(t0), g_k(t1))`;
/// and `f` is 1-Lipschitz, so `f <= (f(t0) + f(t1) + L) / 2`. Intervals whose bound does not
/// exceed the best value found by more than `eps` are closed; the others are halved.
fn directed_hausdorff(a: &[(DVec2, DVec2)], b: &[(DVec2, DVec2)], eps: f64) -> Hausdorff {
    assert!(eps > 0.0, "directed_hausdorff needs eps > 0 to terminate");
    let dists = |p: DVec2| -> Vec<f64> { b.iter().map(|&(u, v)| point_segment_distance(p, u, v)).collect() };
    let min = |d: &[f64]| d.iter().copied().fold(f64::INFINITY, f64::min);
    let mut best = Hausdorff { lower: 0.0, upper: 0.0, at: a.first().map(|e| e.0).unwrap_or_default() };
    if b.is_empty() {
        best.lower = f64::INFINITY;
        best.upper = f64::INFINITY;
        return best;
    }
    let mut closed_bound: f64 = 0.0;
    // (t0, t1, distances at t0, distances at t1)
    let mut stack: Vec<(f64, f64, Vec<f64>, Vec<f64>)> = Vec::new();
    for &(p0, p1) in a {
        let len = p0.distance(p1);
        let d0 = dists(p0);
        let d1 = dists(p1);
        for (p, d) in [(p0, &d0), (p1, &d1)] {
            let f = min(d);
            if f > best.lower {
                best.lower = f;
                best.at = p;
            }
        }
        stack.push((0.0, 1.0, d0, d1));
        while let Some((t0, t1, d0, d1)) = stack.pop() {
            let (f0, f1) = (min(&d0), min(&d1));
            let convex = d0.iter().zip(&d1).map(|(x, y)| x.max(*y)).fold(f64::INFINITY, f64::min);
            let bound = convex.min(0.5 * (f0 + f1 + (t1 - t0) * len));
            if bound <= best.lower + eps {
                closed_bound = closed_bound.max(bound);
                continue;
            }
            let tm = 0.5 * (t0 + t1);
            let pm = p0.lerp(p1, tm);
            let dm = dists(pm);
            let fm = min(&dm);
            if fm > best.lower {
                best.lower = fm;
                best.at = pm;
            }
            stack.push((t0, tm, d0, dm.clone()));
            stack.push((tm, t1, dm, d1));
        }
    }
    best.upper = best.lower.max(closed_bound);
    best
}

/// Symmetric Hausdorff distance between two sets of closed loops (as boundaries).
fn hausdorff(a: &[Vec<DVec2>], b: &[Vec<DVec2>], eps: f64) -> Hausdorff {
    let (ea, eb) = (edges(a), edges(b));
    let ab = directed_hausdorff(&ea, &eb, eps);
    let ba = directed_hausdorff(&eb, &ea, eps);
    if ab.lower >= ba.lower {
        Hausdorff { upper: ab.upper.max(ba.upper), ..ab }
    } else {
        Hausdorff { upper: ab.upper.max(ba.upper), ..ba }
    }
}

// ---------------------------------------------------------------------------------------------
// Exact periodic Voronoi cells
// ---------------------------------------------------------------------------------------------

/// `d` reduced to `[-p/2, p/2]` modulo `p`.
fn min_image(d: f64, p: f64) -> f64 {
    d - p * (d / p).round()
}

/// Keep the part of the convex polygon `poly` (coordinates relative to the site) closer to
/// the origin than to `q`: `x . q <= |q|^2 / 2` (Sutherland-Hodgman for one half-plane).
fn clip(poly: &[DVec2], q: DVec2, out: &mut Vec<DVec2>) {
    out.clear();
    let c = 0.5 * q.length_squared();
    for k in 0..poly.len() {
        let (a, b) = (poly[k], poly[(k + 1) % poly.len()]);
        let (fa, fb) = (a.dot(q) - c, b.dot(q) - c);
        if fa <= 0.0 {
            out.push(a);
        }
        if (fa < 0.0 && fb > 0.0) || (fa > 0.0 && fb < 0.0) {
            out.push(a + (b - a) * (fa / (fa - fb)));
        }
    }
}

/// Reusable buffers for [`voronoi_cell`].
#[derive(Default)]
struct CellScratch {
    candidates: Vec<(f64, DVec2)>,
    other: Vec<DVec2>,
}

/// The exact periodic Voronoi cell of `sites[i]` (counter-clockwise, absolute coordinates
/// around `sites[i]` as given) in the `w x h` torus.
///
/// Range argument: every other site `j` is taken at its minimum image relative to the site
/// (`|dx| <= w/2, |dy| <= h/2`) and at the 5 x 5 lattice images around it; every image not
/// enumerated then has `|dx| >= 2.5 w` or `|dy| >= 2.5 h`, so lies at distance at least
/// `cover = 2.5 min(w, h)`. An image at distance `d` can only cut a cell whose farthest vertex
/// is at `R >= d / 2`; the cell starts as the rectangle cut by the site's own images and is
/// clipped by candidates in order of distance while `d < 2R`, with a search radius that
/// doubles until `2R < radius` (all images nearer than `2R` were candidates). Finally
/// `2R <= cover` is checked, so no image outside the enumerated range can matter.
fn voronoi_cell(
    i: usize,
    sites: &[DVec2],
    w: f64,
    h: f64,
    s: &mut CellScratch,
) -> Result<Vec<DVec2>, String> {
    let p = sites[i];
    let spacing = (w * h / sites.len() as f64).sqrt();
    let cover = 2.5 * w.min(h);
    let mut radius = (4.0 * spacing).min(cover);
    loop {
        s.candidates.clear();
        let r2 = radius * radius;
        // Any image other than the minimum one has |dx| >= w/2 or |dy| >= h/2: within a radius
        // below min(w, h)/2 (0.49 for rounding) only the minimum images can be candidates.
        let minimum_only = radius < 0.49 * w.min(h);
        for (j, &q) in sites.iter().enumerate() {
            let d = q - p;
            let d0 = DVec2::new(min_image(d.x, w), min_image(d.y, h));
            if minimum_only {
                let l2 = d0.length_squared();
                if j != i && l2 < r2 {
                    if l2 == 0.0 {
                        return Err(format!("site {i} coincides with an image of site {j}"));
                    }
                    s.candidates.push((l2, d0));
                }
                continue;
            }
            for a in -2..=2 {
                for b in -2..=2 {
                    if j == i && a == 0 && b == 0 {
                        continue;
                    }
                    let e = d0 + DVec2::new(f64::from(a) * w, f64::from(b) * h);
                    let l2 = e.length_squared();
                    if l2 < r2 {
                        if l2 == 0.0 {
                            return Err(format!("site {i} coincides with an image of site {j}"));
                        }
                        s.candidates.push((l2, e));
                    }
                }
            }
        }
        s.candidates.sort_by(|x, y| x.0.total_cmp(&y.0));
        let (hw, hh) = (0.5 * w, 0.5 * h);
        let mut poly =
            vec![DVec2::new(-hw, -hh), DVec2::new(hw, -hh), DVec2::new(hw, hh), DVec2::new(-hw, hh)];
        let mut far2 = poly.iter().map(|v| v.length_squared()).fold(0.0, f64::max);
        for &(l2, e) in &s.candidates {
            if l2 >= 4.0 * far2 {
                break;
            }
            clip(&poly, e, &mut s.other);
            std::mem::swap(&mut poly, &mut s.other);
            if poly.len() < 3 {
                return Err(format!("cell of site {i} vanished"));
            }
            far2 = poly.iter().map(|v| v.length_squared()).fold(0.0, f64::max);
        }
        let reach = 2.0 * far2.sqrt();
        if reach < radius || radius >= cover {
            if reach > cover {
                return Err(format!("cell of site {i} reaches {reach} > enumerated range {cover}"));
            }
            return Ok(poly.into_iter().map(|v| v + p).collect());
        }
        radius = (2.0 * radius).min(cover);
    }
}

/// All site positions at height `z` (oracle evaluation).
fn sites_at(curves: &[Curve], z: f64, t: f64) -> Vec<DVec2> {
    curves.iter().map(|c| c.at(z, t)).collect()
}

// ---------------------------------------------------------------------------------------------
// Mesh slicing
// ---------------------------------------------------------------------------------------------

/// A tile mesh with its triangles bucketed by height, for fast slicing.
struct Slicer<'a> {
    tile: &'a Tile,
    z0: f64,
    scale: f64,
    buckets: Vec<Vec<u32>>,
}

const BUCKETS: usize = 512;

impl<'a> Slicer<'a> {
    fn new(tile: &'a Tile) -> Self {
        let (lo, hi) = tile.bounds();
        let scale = BUCKETS as f64 / (hi.z - lo.z).max(1e-300);
        let mut buckets = vec![Vec::new(); BUCKETS];
        let bucket = |z: f64| (((z - lo.z) * scale) as usize).min(BUCKETS - 1);
        for (f, t) in tile.triangles.iter().enumerate() {
            let zs = t.map(|v| tile.vertices[v as usize].z);
            let (a, b) = (zs[0].min(zs[1]).min(zs[2]), zs[0].max(zs[1]).max(zs[2]));
            for list in &mut buckets[bucket(a)..=bucket(b)] {
                list.push(f as u32);
            }
        }
        Slicer { tile, z0: lo.z, scale, buckets }
    }

    /// The slice of the mesh at height `z` as closed loops (counter-clockwise seen from above
    /// for an outward mesh). A vertex counts as below when `v.z < z`, else above, so each mesh
    /// edge is crossed or not consistently in both of its triangles; the crossing point is
    /// computed from the edge's endpoints in index order, so both triangles agree bit for bit.
    /// In an outward triangle the segment runs from the edge that goes down (above -> below,
    /// in the triangle's vertex order) to the edge that goes up; loops are chained by edge.
    fn slice(&self, z: f64) -> Result<Vec<Vec<DVec2>>, String> {
        let v = &self.tile.vertices;
        let b = (((z - self.z0) * self.scale).max(0.0) as usize).min(BUCKETS - 1);
        let key = |a: u32, b: u32| (a.min(b), a.max(b));
        let point = |(a, b): (u32, u32)| -> DVec2 {
            let (p, q) = (v[a as usize], v[b as usize]);
            let s = (z - p.z) / (q.z - p.z);
            DVec2::new(p.x + (q.x - p.x) * s, p.y + (q.y - p.y) * s)
        };
        // start edge -> end edge
        let mut next: HashMap<(u32, u32), (u32, u32)> = HashMap::new();
        for &f in &self.buckets[b] {
            let t = self.tile.triangles[f as usize];
            let below = t.map(|i| v[i as usize].z < z);
            if below[0] == below[1] && below[1] == below[2] {
                continue;
            }
            let (mut down, mut up) = (None, None);
            for k in 0..3 {
                let (i, j) = (t[k], t[(k + 1) % 3]);
                match (below[k], below[(k + 1) % 3]) {
                    (false, true) => down = Some(key(i, j)),
                    (true, false) => up = Some(key(i, j)),
                    _ => {}
                }
            }
            let (Some(d), Some(u)) = (down, up) else {
                return Err(format!("triangle {f} crosses z = {z} without two crossing edges"));
            };
            if next.insert(d, u).is_some() {
                return Err(format!("mesh edge {d:?} starts two slice segments at z = {z}"));
            }
        }
        let mut loops = Vec::new();
        while let Some(&start) = next.keys().next() {
            let mut l = Vec::new();
            let mut e = start;
            loop {
                l.push(point(e));
                let Some(n) = next.remove(&e) else {
                    return Err(format!("slice at z = {z} is not closed at mesh edge {e:?}"));
                };
                e = n;
                if e == start {
                    break;
                }
            }
            loops.push(l);
        }
        Ok(loops)
    }
}

/// Boundary loops of the cap of `tile` at height `zc`: the triangles with all three vertices
/// within `eps` of `zc`, and their directed edges that are not matched by a reverse edge.
fn cap_loops(tile: &Tile, zc: f64, eps: f64) -> Result<Vec<Vec<DVec2>>, String> {
    let v = &tile.vertices;
    let mut directed: HashMap<(u32, u32), usize> = HashMap::new();
    for t in &tile.triangles {
        if t.iter().all(|&i| (v[i as usize].z - zc).abs() <= eps) {
            for k in 0..3 {
                *directed.entry((t[k], t[(k + 1) % 3])).or_default() += 1;
            }
        }
    }
    let mut next: HashMap<u32, u32> = HashMap::new();
    for (&(a, b), _) in directed.iter().filter(|(&(a, b), _)| !directed.contains_key(&(b, a))) {
        if next.insert(a, b).is_some() {
            return Err(format!("cap at z = {zc}: vertex {a} starts two boundary edges"));
        }
    }
    let mut loops = Vec::new();
    while let Some(&start) = next.keys().next() {
        let mut l = Vec::new();
        let mut a = start;
        loop {
            l.push(v[a as usize].truncate());
            let Some(b) = next.remove(&a) else {
                return Err(format!("cap at z = {zc}: boundary open at vertex {a}"));
            };
            a = b;
            if a == start {
                break;
            }
        }
        loops.push(l);
    }
    if loops.is_empty() {
        return Err(format!("no cap triangles at z = {zc}"));
    }
    Ok(loops)
}

/// Signed volume of a closed triangle mesh (divergence theorem about the first vertex).
fn mesh_volume(tile: &Tile) -> f64 {
    let o = tile.vertices.first().copied().unwrap_or_default();
    tile.triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| tile.vertices[i as usize] - o);
            a.dot(b.cross(c))
        })
        .sum::<f64>()
        / 6.0
}

/// The loops moved by the lattice vector that brings them onto the exact cell (the one that
/// minimises the distance between their centroid and the cell's centroid).
fn align(loops: &[Vec<DVec2>], cell: &[DVec2], w: f64, h: f64) -> Vec<Vec<DVec2>> {
    let d = centroid(loops) - polygon_centroid(cell);
    let shift = DVec2::new(w * (d.x / w).round(), h * (d.y / h).round());
    loops.iter().map(|l| l.iter().map(|&p| p - shift).collect()).collect()
}

// ---------------------------------------------------------------------------------------------
// Exact tile volumes
// ---------------------------------------------------------------------------------------------

/// Exact per-tile integrals over `0..T`: the volume `int A(z) dz` and `int P(z) dz`.
struct ExactIntegrals {
    volume: Vec<f64>,
    perimeter: Vec<f64>,
}

/// `(area, perimeter)` of the exact cell of site `i` at height `z`.
fn cell_measures(i: usize, curves: &[Curve], z: f64, w: f64, h: f64, t: f64, s: &mut CellScratch) -> DVec2 {
    let sites = sites_at(curves, z, t);
    let cell =
        voronoi_cell(i, &sites, w, h, s).unwrap_or_else(|e| panic!("oracle: exact cell at z = {z}: {e}"));
    DVec2::new(signed_area(&cell), perimeter(&cell))
}

/// Adaptive Simpson on `f = (area, perimeter)`, the error test on the area component
/// (Richardson-corrected; the perimeter integral only feeds the bound).
#[allow(clippy::too_many_arguments)]
fn simpson(
    f: &mut dyn FnMut(f64) -> DVec2,
    a: f64,
    b: f64,
    fa: DVec2,
    fm: DVec2,
    fb: DVec2,
    whole: DVec2,
    eps: f64,
    depth: u32,
) -> DVec2 {
    let m = 0.5 * (a + b);
    let (lm, rm) = (0.5 * (a + m), 0.5 * (m + b));
    let (flm, frm) = (f(lm), f(rm));
    let left = (fa + 4.0 * flm + fm) * ((m - a) / 6.0);
    let right = (fm + 4.0 * frm + fb) * ((b - m) / 6.0);
    let delta = left + right - whole;
    if depth == 0 || delta.x.abs() <= 15.0 * eps {
        return left + right + delta / 15.0;
    }
    simpson(f, a, m, fa, flm, fm, left, 0.5 * eps, depth - 1)
        + simpson(f, m, b, fm, frm, fb, right, 0.5 * eps, depth - 1)
}

fn exact_integrals(curves: &[Curve], w: f64, h: f64, t: f64) -> ExactIntegrals {
    let n = curves.len();
    // 1e-11 of the mean tile volume overall: far below every bound tested.
    let eps = 1e-11 * w * h * t / n as f64;
    let panels = 16;
    let mut scratch = CellScratch::default();
    let (mut volume, mut perim) = (Vec::with_capacity(n), Vec::with_capacity(n));
    for i in 0..n {
        let mut f = |z: f64| cell_measures(i, curves, z, w, h, t, &mut scratch);
        let mut total = DVec2::ZERO;
        for k in 0..panels {
            let (a, b) = (t * k as f64 / panels as f64, t * (k + 1) as f64 / panels as f64);
            let (fa, fm, fb) = (f(a), f(0.5 * (a + b)), f(b));
            let whole = (fa + 4.0 * fm + fb) * ((b - a) / 6.0);
            total += simpson(&mut f, a, b, fa, fm, fb, whole, eps / panels as f64, 40);
        }
        volume.push(total.x);
        perim.push(total.y);
    }
    let sum: f64 = volume.iter().sum();
    assert!(
        (sum - w * h * t).abs() <= 1e-9 * w * h * t,
        "oracle self-check: exact tile volumes sum to {sum}, domain volume {}",
        w * h * t
    );
    ExactIntegrals { volume, perimeter: perim }
}

// ---------------------------------------------------------------------------------------------
// Diagnostics in 3D
// ---------------------------------------------------------------------------------------------

/// Lattice vector that moves `p` (a point of tile `i`'s slice) next to the exact cell `cell`.
fn lattice_shift(p: DVec2, cell: &[DVec2], w: f64, h: f64) -> DVec2 {
    let d = p - polygon_centroid(cell);
    DVec2::new(w * (d.x / w).round(), h * (d.y / h).round())
}

/// True 3D distance from the mesh point `(q, z)` (already moved by the tile's lattice shift)
/// to the exact surface of tile `i`: the side surface is the union of the cell boundaries
/// `dC(z')`, so the distance is `min_z' sqrt(d(q, dC(z'))^2 + (z - z')^2)`, together with the
/// caps. Only `|z' - z| <= horizontal` can beat the horizontal distance; that window is
/// sampled and the best sample refined by golden section (a diagnostic, not certified).
#[allow(clippy::too_many_arguments)]
fn distance_3d(i: usize, curves: &[Curve], q: DVec2, z: f64, horizontal: f64, w: f64, h: f64, t: f64) -> f64 {
    let mut s = CellScratch::default();
    let mut at = |zp: f64| -> f64 {
        let sites = sites_at(curves, zp, t);
        let cell = voronoi_cell(i, &sites, w, h, &mut s).unwrap_or_else(|e| panic!("oracle: {e}"));
        let side = boundary_distance(q, &cell).hypot(z - zp);
        // The caps: the point's distance to the flat faces z = 0 and z = T over the cell.
        let cap =
            if (zp == 0.0 || zp == t) && inside_convex(q, &cell) { (z - zp).abs() } else { f64::INFINITY };
        side.min(cap)
    };
    let (lo, hi) = ((z - horizontal).max(0.0), (z + horizontal).min(t));
    let samples = 200;
    let mut best = (at(z), z);
    for k in 0..=samples {
        let zp = lo + (hi - lo) * k as f64 / samples as f64;
        let d = at(zp);
        if d < best.0 {
            best = (d, zp);
        }
    }
    let step = (hi - lo) / samples as f64;
    let (mut a, mut b) = ((best.1 - step).max(lo), (best.1 + step).min(hi));
    let g = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..60 {
        let (x1, x2) = (b - g * (b - a), a + g * (b - a));
        let (f1, f2) = (at(x1), at(x2));
        best.0 = best.0.min(f1).min(f2);
        if f1 < f2 {
            b = x2;
        } else {
            a = x1;
        }
    }
    best.0
}

/// Largest horizontal distance of a side vertex of `tile` (not on a cap) from the exact cell
/// boundary at its own height, with the vertex and its height: every vertex is a surface
/// point, so the contract bounds this too. Vertices are grouped by height (layers).
fn vertex_residual(i: usize, tile: &Tile, curves: &[Curve], w: f64, h: f64, t: f64) -> (f64, DVec3) {
    let mut by_z: HashMap<u64, Vec<DVec2>> = HashMap::new();
    for v in &tile.vertices {
        if v.z > 0.0 && v.z < t {
            by_z.entry(v.z.to_bits()).or_default().push(v.truncate());
        }
    }
    let mut s = CellScratch::default();
    let mut worst = (0.0, DVec3::ZERO);
    for (bits, pts) in by_z {
        let z = f64::from_bits(bits);
        let sites = sites_at(curves, z, t);
        let cell = voronoi_cell(i, &sites, w, h, &mut s).unwrap_or_else(|e| panic!("oracle: {e}"));
        let mean = pts.iter().fold(DVec2::ZERO, |a, &p| a + p) / pts.len() as f64;
        let shift = lattice_shift(mean, &cell, w, h);
        for p in pts {
            // Modulo the lattice: the nearest of the images around the centroid's shift (a
            // vertex of a large cell can be half a period from the cell's centroid, where
            // rounding picks the wrong image).
            let d = (-1..=1)
                .flat_map(|i| (-1..=1).map(move |j| DVec2::new(f64::from(i) * w, f64::from(j) * h)))
                .map(|e| boundary_distance(p - shift - e, &cell))
                .fold(f64::INFINITY, f64::min);
            if d > worst.0 {
                worst = (d, p.extend(z));
            }
        }
    }
    worst
}

// ---------------------------------------------------------------------------------------------
// One case: build with the engine, measure against the oracle
// ---------------------------------------------------------------------------------------------

/// A curve set in a domain.
struct Spec {
    name: String,
    w: f64,
    h: f64,
    t: f64,
    curves: Vec<Curve>,
}

/// What one case measured.
#[derive(Debug, Default)]
struct Measured {
    /// Largest certified slice Hausdorff distance over all tiles and heights, over `tol`.
    slice_ratio: f64,
    /// Same, restricted to heights within 1e-9 T of a mesh layer (mesh vertices).
    layer_ratio: f64,
    /// Largest cap boundary distance (absolute).
    cap: f64,
    /// Largest horizontal distance of a mesh vertex from the exact cell at its height, over `tol`.
    vertex_ratio: f64,
    /// True 3D distance of the worst slice point from the exact surface, over `tol`.
    worst_3d_ratio: f64,
    /// Largest `|V_mesh - V_exact| / bound`.
    volume_ratio: f64,
    /// Largest relative volume error `|V_mesh - V_exact| / V_exact`.
    volume_rel: f64,
    /// Slices (tile x height) over the limit, and slices measured.
    over: (usize, usize),
    /// Failure messages.
    failures: Vec<String>,
}

/// Allowance for rounding on top of the tolerance.
fn allowed(tol: f64) -> f64 {
    tol * (1.0 + 1e-6) + 1e-12
}

/// Build `spec` at `tol` and measure it against the exact loft; `heights` random heights
/// (plus as many midpoints of the engine's layer intervals, heights just off the layers and
/// just inside the caps). `strict` is an absolute bound that replaces `tol` for known-exact
/// cases (prisms).
fn run_case(
    spec: &Spec,
    exact: &ExactIntegrals,
    tol: f64,
    heights: usize,
    seed: u64,
    strict: Option<f64>,
) -> Measured {
    let (w, h, t) = (spec.w, spec.h, spec.t);
    let n = spec.curves.len();
    let case = format!("{} n={n} tol={tol:e}", spec.name);
    let mut m = Measured::default();
    let limit = strict.unwrap_or(allowed(tol));

    // Input sanity check: the oracle's curves are the engine's curves.
    let engine_curves: Vec<ControlCurve> = spec.curves.iter().map(Curve::to_engine).collect();
    for (i, (c, e)) in spec.curves.iter().zip(&engine_curves).enumerate() {
        for z in [0.0, 0.123 * t, 0.5 * t, 0.777 * t, t] {
            let d = c.at(z, t).distance(e.eval(z, t));
            assert!(
                d <= 1e-12,
                "{case}: curve {i} at z = {z}: oracle and ControlCurve::eval differ by {d:e}"
            );
        }
    }

    let domain = Domain::new(w, h, t).expect("valid domain");
    let options = LoftOptions { tolerance: Some(tol), ..LoftOptions::default() };
    let clock = Instant::now();
    let asm = match build(domain, &engine_curves, &options, Control::default()) {
        Ok(a) => a,
        Err(e) => {
            m.failures.push(format!("{case}: engine build failed: {e}"));
            eprintln!("[loft_oracle] {case}: BUILD FAILED: {e}");
            return m;
        }
    };
    let build_time = clock.elapsed().as_secs_f64();
    let clock = Instant::now();
    if asm.tiles.len() != n {
        m.failures.push(format!("{case}: {} tiles for {n} curves", asm.tiles.len()));
        return m;
    }
    let triangles: usize = asm.tiles.iter().map(|t| t.triangles.len()).sum();
    let slicers: Vec<Slicer> = asm.tiles.iter().map(Slicer::new).collect();

    // Heights: random, midpoints of random layer intervals, just above random layers (where
    // mesh vertices sit: the error there is the error of the vertices), and next to the caps.
    let mut rng = Rng::new(seed ^ 0x5EED);
    let mut zs: Vec<(f64, bool)> = (0..heights).map(|_| (rng.range(0.0, t), false)).collect();
    let layers = &asm.layers;
    if layers.len() >= 2 {
        for _ in 0..heights {
            let k = (rng.uniform() * (layers.len() - 1) as f64) as usize;
            zs.push((0.5 * (layers[k] + layers[k + 1]), false));
        }
        for _ in 0..heights / 5 {
            let k = (rng.uniform() * (layers.len() - 1) as f64) as usize;
            zs.push((layers[k] + 1e-9 * t, true));
        }
    }
    zs.push((1e-9 * t, true));
    zs.push((t - 1e-9 * t, true));
    // Keep heights away from mesh vertices (1e-12 T): the slice is then a clean polygon.
    let mut vertex_z: Vec<f64> = asm.tiles.iter().flat_map(|t| t.vertices.iter().map(|v| v.z)).collect();
    vertex_z.sort_by(f64::total_cmp);
    vertex_z.dedup();
    for (z, _) in &mut zs {
        for _ in 0..100 {
            let k = vertex_z.partition_point(|&v| v < *z);
            let near = [k.wrapping_sub(1), k]
                .iter()
                .filter_map(|&j| vertex_z.get(j))
                .any(|&v| (v - *z).abs() < 1e-12 * t);
            if !near {
                break;
            }
            *z += 3e-12 * t;
        }
    }

    let mut scratch = CellScratch::default();
    // Certified to a small fraction of the limit (1e-7 tol, 1e-3 of a strict bound).
    let eps = strict.map_or(1e-7 * tol, |s| 1e-3 * s);
    let mut worst: Option<(f64, usize, f64, DVec2)> = None;
    let mut worst_polygons: (Vec<Vec<DVec2>>, Vec<DVec2>) = Default::default();
    let mut worst_layer: (usize, f64, Vec<Vec<DVec2>>, Vec<DVec2>) = Default::default();
    let mut reported = 0usize;
    for &(z, near_layer) in &zs {
        let sites = sites_at(&spec.curves, z, t);
        let cells: Vec<Vec<DVec2>> = (0..n)
            .map(|i| {
                voronoi_cell(i, &sites, w, h, &mut scratch)
                    .unwrap_or_else(|e| panic!("oracle: {case} z = {z}: {e}"))
            })
            .collect();
        let total: f64 = cells.iter().map(|c| signed_area(c)).sum();
        assert!(
            (total - w * h).abs() <= 1e-12 * w * h,
            "oracle self-check: {case} z = {z}: cells cover {total}, not {}",
            w * h
        );
        for (i, cell) in cells.iter().enumerate() {
            let loops = match slicers[i].slice(z) {
                Ok(l) if !l.is_empty() => l,
                Ok(_) => {
                    m.failures.push(format!("{case}: tile {i} has an empty slice at z = {z}"));
                    continue;
                }
                Err(e) => {
                    m.failures.push(format!("{case}: tile {i}: {e}"));
                    continue;
                }
            };
            let loops = align(&loops, cell, w, h);
            let hd = hausdorff(&loops, std::slice::from_ref(cell), eps);
            m.slice_ratio = m.slice_ratio.max(hd.upper / tol);
            if near_layer && hd.upper / tol > m.layer_ratio {
                m.layer_ratio = hd.upper / tol;
                worst_layer = (i, z, loops.clone(), cell.clone());
            }
            if worst.is_none_or(|w| hd.upper > w.0) {
                worst = Some((hd.upper, i, z, hd.at));
                worst_polygons = (loops.clone(), cell.clone());
            }
            m.over.1 += 1;
            if hd.upper > limit {
                m.over.0 += 1;
                reported += 1;
                if reported <= 10 {
                    m.failures.push(format!(
                        "{case}: tile {i} at z = {z:.12}: slice Hausdorff distance {:.3e} (certified {:.3e}..{:.3e}) > tol {tol:e} (ratio {:.2}; worst point {:?}; {} loop(s), {} mesh slice vertices vs {} cell vertices)",
                        hd.upper, hd.lower, hd.upper, hd.upper / tol, hd.at, loops.len(), loops.iter().map(Vec::len).sum::<usize>(), cell.len()
                    ));
                }
            }
        }
    }
    if reported > 10 {
        m.failures.push(format!("{case}: ... {} more slices over tol", reported - 10));
    }

    // Vertices: each side vertex against the exact cell at its own height.
    let mut vertex_reported = 0usize;
    let mut worst_vertex = (0.0, 0usize, DVec3::ZERO);
    for (i, tile) in asm.tiles.iter().enumerate() {
        let (d, v) = vertex_residual(i, tile, &spec.curves, w, h, t);
        m.vertex_ratio = m.vertex_ratio.max(d / tol);
        if d > worst_vertex.0 {
            worst_vertex = (d, i, v);
        }
        if d > limit {
            vertex_reported += 1;
            if vertex_reported <= 5 {
                m.failures.push(format!(
                    "{case}: tile {i}: mesh vertex {v:?} is {d:.3e} from the exact cell boundary at z = {:.12} > tol {tol:e} (ratio {:.2})",
                    v.z,
                    d / tol
                ));
            }
        }
    }
    if vertex_reported > 5 {
        m.failures.push(format!("{case}: ... {} more tiles with vertices over tol", vertex_reported - 5));
    }

    // The worst slice point's true 3D distance to the exact surface (diagnostic: how much of
    // the horizontal distance is due to a slanted surface).
    if let Some((d, i, z, p)) = worst {
        if d > 0.0 {
            m.worst_3d_ratio = distance_3d(i, &spec.curves, p, z, d, w, h, t) / tol;
        }
    }

    // Caps: the boundary of the z = 0 and z = T faces against the exact cells there. The
    // contract makes them exact: allowed is rounding, 1e-9 of the mean site spacing (the
    // engine's default co-circularity tolerance), never the side tolerance.
    let cap_limit = strict.unwrap_or(1e-9 * (w * h / n as f64).sqrt() + 1e-12);
    for zc in [0.0, t] {
        let sites = sites_at(&spec.curves, zc, t);
        for (i, tile) in asm.tiles.iter().enumerate() {
            let cell =
                voronoi_cell(i, &sites, w, h, &mut scratch).unwrap_or_else(|e| panic!("oracle: {case}: {e}"));
            match cap_loops(tile, zc, 1e-12 * t) {
                Ok(l) => {
                    let l = align(&l, &cell, w, h);
                    let hd = hausdorff(&l, std::slice::from_ref(&cell), 1e-3 * cap_limit);
                    m.cap = m.cap.max(hd.upper);
                    if hd.upper > cap_limit {
                        m.failures.push(format!(
                            "{case}: tile {i} cap z = {zc}: boundary distance {:.3e} from the exact cell > {cap_limit:.1e} (caps must be exact; tol {tol:e})",
                            hd.upper
                        ));
                    }
                }
                Err(e) => m.failures.push(format!("{case}: tile {i}: {e}")),
            }
        }
    }

    // Volumes. If at every height the slice boundary is within tol of the boundary of the
    // exact (convex) cell C, a simple slice loop encloses C shrunk by tol and lies inside C
    // grown by tol, whose areas are >= A - P tol and = A + P tol + pi tol^2 (Steiner), so
    // |A_mesh - A| <= P tol + pi tol^2 and, integrating over z,
    // |V_mesh - V_exact| <= tol int P dz + pi tol^2 T (plus 1e-12 V for rounding).
    let mut vol_reported = 0usize;
    for (i, tile) in asm.tiles.iter().enumerate() {
        let v = mesh_volume(tile);
        let err = (v - exact.volume[i]).abs();
        let tol_v = strict.unwrap_or(tol);
        let bound = tol_v * exact.perimeter[i] + PI * tol_v * tol_v * t + 1e-12 * exact.volume[i];
        m.volume_ratio = m.volume_ratio.max(err / bound);
        m.volume_rel = m.volume_rel.max(err / exact.volume[i]);
        if err > bound {
            vol_reported += 1;
            if vol_reported <= 5 {
                m.failures.push(format!(
                    "{case}: tile {i}: volume {v:.12e} vs exact {:.12e}: error {err:.3e} > bound {bound:.3e} = tol {tol_v:e} * int P dz {:.6} + pi tol^2 T (ratio {:.2})",
                    exact.volume[i],
                    exact.perimeter[i],
                    err / bound
                ));
            }
        }
    }
    if vol_reported > 5 {
        m.failures.push(format!("{case}: ... {} more tiles over the volume bound", vol_reported - 5));
    }

    let (wd, wi, wz, wp) = worst.unwrap_or((0.0, 0, 0.0, DVec2::ZERO));
    // LOFT_ORACLE_DUMP=1: print the worst slice and exact cell (for plotting / diagnosis).
    if std::env::var_os("LOFT_ORACLE_DUMP").is_some() {
        eprintln!("[loft_oracle] {case}: curves {:?}", spec.curves);
        eprintln!("[loft_oracle] {case}: worst slice tile {wi} z {wz}: mesh loops {:?}", worst_polygons.0);
        eprintln!("[loft_oracle] {case}: exact cell {:?}", worst_polygons.1);
        eprintln!(
            "[loft_oracle] {case}: worst slice next to a layer: tile {} z {}: mesh loops {:?}",
            worst_layer.0, worst_layer.1, worst_layer.2
        );
        eprintln!("[loft_oracle] {case}: exact cell {:?}", worst_layer.3);
    }
    let over = 100.0 * m.over.0 as f64 / m.over.1.max(1) as f64;
    eprintln!(
        "[loft_oracle] {case:<26} slice max/tol {:>8.3} (3D {:>7.3}) over tol {over:>5.1}% | next to layers {:>8.3} | vertices {:>8.3} | cap {:.1e} | dV/bound {:>7.3} (rel {:.1e}) | {} layers, {} tris, {} heights, build {build_time:.2}s, check {:.2}s",
        m.slice_ratio,
        m.worst_3d_ratio,
        m.layer_ratio,
        m.vertex_ratio,
        m.cap,
        m.volume_ratio,
        m.volume_rel,
        layers.len(),
        triangles,
        zs.len(),
        clock.elapsed().as_secs_f64()
    );
    eprintln!(
        "[loft_oracle] {case:<26}   worst slice: tile {wi} z {wz:.9} at ({:.6}, {:.6}) d {wd:.3e}; worst vertex: tile {} at {:?} d {:.3e}",
        wp.x,
        wp.y,
        worst_vertex.1,
        worst_vertex.2,
        worst_vertex.0
    );
    m
}

/// Run the random sets of `kind` for every `(n, tols)`; panic at the end with every failure.
fn run_random(kind: Kind, plan: &[(usize, &[f64])], heights: usize) {
    let mut failures = Vec::new();
    for (k, &(n, tols)) in plan.iter().enumerate() {
        let seed = 1000 * (kind as u64 + 1) + k as u64;
        let spec = Spec {
            name: format!("{kind:?}#{seed}"),
            w: 1.0,
            h: 1.0,
            t: 1.0,
            curves: random_curves(kind, n, 1.0, 1.0, 1.0, seed),
        };
        let clock = Instant::now();
        let exact = exact_integrals(&spec.curves, spec.w, spec.h, spec.t);
        eprintln!(
            "[loft_oracle] {} n={n}: exact volumes in {:.2}s",
            spec.name,
            clock.elapsed().as_secs_f64()
        );
        for &tol in tols {
            failures.extend(run_case(&spec, &exact, tol, heights, seed, None).failures);
        }
    }
    assert!(failures.is_empty(), "{} failure(s):\n{}", failures.len(), failures.join("\n"));
}

// ---------------------------------------------------------------------------------------------
// Oracle self-tests (no engine)
// ---------------------------------------------------------------------------------------------

/// The helpers against answers known in closed form.
#[test]
fn oracle_self_test() {
    let square = |c: DVec2, r: f64| {
        vec![c + DVec2::new(-r, -r), c + DVec2::new(r, -r), c + DVec2::new(r, r), c + DVec2::new(-r, r)]
    };
    // Concentric squares: the outer corners are farthest, at sqrt(2) times the difference of
    // the half-sides from the inner corners.
    let hd = hausdorff(&[square(DVec2::ZERO, 1.0)], &[square(DVec2::ZERO, 1.25)], 1e-12);
    assert!((hd.lower - 0.25 * 2f64.sqrt()).abs() < 1e-12 && hd.upper - hd.lower <= 1e-12, "{hd:?}");
    // Translated square: every point moves by the shift, and no point is farther than it.
    let hd = hausdorff(&[square(DVec2::ZERO, 1.0)], &[square(DVec2::new(0.1, 0.0), 1.0)], 1e-12);
    assert!((hd.lower - 0.1).abs() < 1e-12 && hd.upper <= 0.1 + 1e-12, "{hd:?}");
    // A segment against a "V": the farthest point of the segment from the V is at an interior
    // point of the segment, not at any vertex of either polyline (the vertex values are 0.5).
    let seg = vec![DVec2::new(-1.0, 0.0), DVec2::new(1.0, 0.0)];
    let vee = [(DVec2::new(-1.0, 0.5), DVec2::new(0.0, 3.0)), (DVec2::new(0.0, 3.0), DVec2::new(1.0, 0.5))];
    let d = directed_hausdorff(&edges(&[seg]), &vee, 1e-12);
    // Along the segment the nearest points of the V are its lower ends (-1, 0.5) and (1, 0.5)
    // (the feet on the arms' lines fall outside the arms), so the maximum is at (0, 0).
    let exact = 1.25f64.sqrt();
    assert!((d.lower - exact).abs() < 1e-11 && d.at.length() < 1e-9, "{d:?} vs {exact}");
    assert!(exact > 0.5 + 1e-3);

    // Voronoi: 2 x 2 grid sites in a 2 x 2 torus have unit square cells.
    let sites = [DVec2::new(0.5, 0.5), DVec2::new(1.5, 0.5), DVec2::new(0.5, 1.5), DVec2::new(1.5, 1.5)];
    let mut s = CellScratch::default();
    for i in 0..4 {
        let c = voronoi_cell(i, &sites, 2.0, 2.0, &mut s).expect("cell");
        let hd = hausdorff(&[c], &[square(sites[i], 0.5)], 1e-14);
        assert!(hd.upper < 1e-12, "grid cell {i}: {hd:?}");
    }
    // Random configurations against brute force: clipping by every enumerated image, in
    // index order, without the distance pruning.
    let mut rng = Rng::new(99);
    for trial in 0..20 {
        let (w, h) = (rng.range(0.5, 2.0), rng.range(0.5, 2.0));
        let n = 1 + trial * 3;
        let sites: Vec<DVec2> =
            (0..n).map(|_| DVec2::new(rng.range(-1.0, 3.0), rng.range(-1.0, 3.0))).collect();
        let mut total = 0.0;
        for i in 0..n {
            let c = voronoi_cell(i, &sites, w, h, &mut s).expect("cell");
            total += signed_area(&c);
            let mut poly = vec![
                DVec2::new(-3.0 * w, -3.0 * h),
                DVec2::new(3.0 * w, -3.0 * h),
                DVec2::new(3.0 * w, 3.0 * h),
                DVec2::new(-3.0 * w, 3.0 * h),
            ];
            let mut out = Vec::new();
            // Sites lie in [-1, 3]^2: every image within 3 periods of the site is enumerated.
            let (ra, rb) = ((4.0 / w).ceil() as i32 + 3, (4.0 / h).ceil() as i32 + 3);
            for (j, &q) in sites.iter().enumerate() {
                for a in -ra..=ra {
                    for b in -rb..=rb {
                        let e = q - sites[i] + DVec2::new(f64::from(a) * w, f64::from(b) * h);
                        if j != i || a != 0 || b != 0 {
                            clip(&poly, e, &mut out);
                            std::mem::swap(&mut poly, &mut out);
                        }
                    }
                }
            }
            let brute: Vec<DVec2> = poly.iter().map(|&v| v + sites[i]).collect();
            let hd = hausdorff(&[c], &[brute], 1e-14);
            assert!(
                hd.upper < 1e-12,
                "trial {trial} cell {i}: pruned and brute-force cells differ by {hd:?}"
            );
        }
        assert!((total - w * h).abs() < 1e-12, "trial {trial}: cells cover {total}, not {}", w * h);
    }
    // Hexagonal lattice (the z = 0 and z = 0.5 layers of the hex-quad-hex case).
    let r3 = 0.8660254037844386;
    let curves = hex_quad_hex_curves();
    let hex: Vec<DVec2> =
        (0..6).map(|k| DVec2::from_angle(PI / 6.0 + k as f64 * PI / 3.0) / 3f64.sqrt()).collect();
    let rect = |c: DVec2| {
        vec![
            c + DVec2::new(-0.5, -r3 / 2.0),
            c + DVec2::new(0.5, -r3 / 2.0),
            c + DVec2::new(0.5, r3 / 2.0),
            c + DVec2::new(-0.5, r3 / 2.0),
        ]
    };
    for (z, shape) in [(0.0, 0), (0.5, 1), (1.0, 0)] {
        let sites = sites_at(&curves, z, 1.0);
        for i in 0..4 {
            let c = voronoi_cell(i, &sites, 2.0, 2.0 * r3, &mut s).expect("cell");
            let want = if shape == 0 { hex.iter().map(|&v| v + sites[i]).collect() } else { rect(sites[i]) };
            let hd = hausdorff(std::slice::from_ref(&c), &[want], 1e-14);
            assert!(hd.upper < 1e-12, "hex-quad-hex z = {z} cell {i}: {hd:?}: {c:?}");
        }
    }
    // Exact volumes of the hex-quad-hex loft: the sites form a lattice of covolume sqrt(3)/2 at
    // every height, so every tile has volume sqrt(3)/2 (tests the adaptive integration).
    let ex = exact_integrals(&curves, 2.0, 2.0 * r3, 1.0);
    for v in &ex.volume {
        assert!((v - r3).abs() < 1e-12, "hex-quad-hex exact volume {v} vs {r3}");
    }

    // Slicing: an outward unit cube slices into the CCW unit square.
    let cube = unit_cube();
    let loops = Slicer::new(&cube).slice(0.3).expect("cube slice");
    assert_eq!(loops.len(), 1);
    assert!((signed_area(&loops[0]) - 1.0).abs() < 1e-15, "{loops:?}");
    let hd = hausdorff(&loops, &[square(DVec2::splat(0.5), 0.5)], 1e-14);
    assert!(hd.lower < 1e-15 && hd.upper < 1e-13, "{hd:?}");
    assert!((mesh_volume(&cube) - 1.0).abs() < 1e-15);
    let cap = cap_loops(&cube, 0.0, 1e-12).expect("cube cap");
    assert!(hausdorff(&cap, &[square(DVec2::splat(0.5), 0.5)], 1e-14).upper < 1e-13);
}

/// An outward unit cube `[0, 1]^3`.
fn unit_cube() -> Tile {
    let vertices: Vec<DVec3> =
        (0..8).map(|k| DVec3::new((k & 1) as f64, ((k >> 1) & 1) as f64, ((k >> 2) & 1) as f64)).collect();
    // Each face as a quad, counter-clockwise seen from outside.
    let quads = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];
    let triangles = quads.iter().flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]]).collect();
    Tile { vertices, triangles, neighbors: Vec::new() }
}

fn hex_quad_hex_curves() -> Vec<Curve> {
    let r3 = 0.8660254037844386;
    let line = |a: DVec2, b: DVec2| Curve::Polyline(vec![a.extend(0.0), b.extend(1.0)]);
    vec![
        line(DVec2::new(0.0, 0.0), DVec2::new(0.5, 0.0)),
        line(DVec2::new(1.0, 0.0), DVec2::new(1.5, 0.0)),
        line(DVec2::new(0.5, r3), DVec2::new(0.0, r3)),
        line(DVec2::new(1.5, r3), DVec2::new(1.0, r3)),
    ]
}

// ---------------------------------------------------------------------------------------------
// Engine cases
// ---------------------------------------------------------------------------------------------

/// Known answer for the whole pipeline: vertical curves give prisms of fixed cells, which the
/// engine should reproduce to rounding (checks the oracle's slicing, alignment and volumes).
#[test]
fn prisms_are_exact() {
    let mut failures = Vec::new();
    for (n, seed) in [(5, 11), (40, 12), (150, 13)] {
        let spec = Spec {
            name: format!("Vertical#{seed}"),
            w: 1.0,
            h: 1.0,
            t: 1.0,
            curves: random_curves(Kind::Vertical, n, 1.0, 1.0, 1.0, seed),
        };
        let exact = exact_integrals(&spec.curves, 1.0, 1.0, 1.0);
        // Absolute 1e-12: a prism of the exact cell has no approximation error at all.
        failures.extend(run_case(&spec, &exact, 1e-4, 30, seed, Some(1e-12)).failures);
    }
    assert!(failures.is_empty(), "{} failure(s):\n{}", failures.len(), failures.join("\n"));
}

/// The hexagon-quad-hexagon loft of thesis fig. 3.x: 4 sites in a 2 x sqrt(3) x 1 domain.
#[test]
fn hex_quad_hex() {
    let r3 = 0.8660254037844386;
    let spec = Spec { name: "HexQuadHex".into(), w: 2.0, h: 2.0 * r3, t: 1.0, curves: hex_quad_hex_curves() };
    let exact = exact_integrals(&spec.curves, spec.w, spec.h, spec.t);
    let mut failures = Vec::new();
    for tol in [1e-3, 1e-4, 1e-5] {
        failures.extend(run_case(&spec, &exact, tol, 100, 7, None).failures);
    }
    assert!(failures.is_empty(), "{} failure(s):\n{}", failures.len(), failures.join("\n"));
}

/// 36 straight curves from the `loft_invariants` fuzz target (input `9a 25 00 00 9a 2d 00 02
/// eb ff`): four sites pass within a few thousandths of the spacing of each other near
/// z = 0.3, and a long skinny triangle beside them turned clockwise between two checks of
/// the sweep (its in-circle sign turns over with it, so its wrong edge tested Delaunay again).
/// The sweep then crept to its event budget (a geometry error), and after a change of the
/// edge bookkeeping it built a loft from a triangulation with one edge in two triangles,
/// which this oracle accepted (the folded triangle's faces are far below the tolerance;
/// `loft::tests` checks the triangulations themselves). Decoded as the fuzz target does.
#[test]
fn sites_passing_very_close() {
    let data = [0x9au8, 0x25, 0x00, 0x00, 0x9a, 0x2d, 0x00, 0x02, 0xeb, 0xff];
    let unit = |b: u8| f64::from(b) / 256.0;
    let n = 2 + usize::from(data[0]) % 40;
    let (w, h, t) = (1.0, 0.5 + unit(data[2]), 0.25 + unit(data[1]));
    let bytes = &data[3..];
    let curves: Vec<Curve> = (0..n)
        .map(|i| {
            let b = |k: usize| bytes[(4 * i + k) % bytes.len()] ^ (i as u8).wrapping_mul(37);
            let p0 = DVec2::new(unit(b(0)), unit(b(1)) * h);
            let p1 = p0 + DVec2::new(unit(b(2)) - 0.5, unit(b(3)) - 0.5) * 0.5;
            Curve::Polyline(vec![p0.extend(0.0), p1.extend(t)])
        })
        .collect();
    assert_eq!(curves.len(), 36);
    let spec = Spec { name: "FuzzCloseSites".into(), w, h, t, curves };
    let exact = exact_integrals(&spec.curves, w, h, t);
    let mut failures = Vec::new();
    for tol in [1e-2, 1e-3] {
        failures.extend(run_case(&spec, &exact, tol, 40, 3, None).failures);
    }
    assert!(failures.is_empty(), "{} failure(s):\n{}", failures.len(), failures.join("\n"));
}

/// `LOFT_ORACLE_FULL=1` runs the whole matrix (more sites, finer tolerances: minutes); the
/// default is the subset the test command runs.
fn full() -> bool {
    std::env::var_os("LOFT_ORACLE_FULL").is_some()
}

#[test]
fn random_linear() {
    if full() {
        run_random(
            Kind::Linear,
            &[(5, &[1e-3, 1e-4, 1e-5]), (40, &[1e-3, 1e-4, 1e-5]), (150, &[1e-3, 1e-4])],
            50,
        );
    } else {
        run_random(Kind::Linear, &[(5, &[1e-3, 1e-4, 1e-5]), (40, &[1e-3, 1e-4]), (150, &[1e-3])], 40);
    }
}

/// The curved kinds: the whole matrix, or n = 5 at two tolerances and n = 40, 150 at 1e-3.
fn curved_plan() -> Vec<(usize, &'static [f64])> {
    if full() {
        vec![(5, &[1e-3, 1e-4]), (40, &[1e-3, 1e-4]), (150, &[1e-3, 1e-4])]
    } else {
        vec![(5, &[1e-3, 1e-4]), (40, &[1e-3]), (150, &[1e-3])]
    }
}

#[test]
fn random_hermite() {
    run_random(Kind::Hermite, &curved_plan(), 40);
}

#[test]
fn random_cosine() {
    run_random(Kind::Cosine, &curved_plan(), 40);
}

#[test]
fn random_circular() {
    run_random(Kind::Circular, &curved_plan(), 40);
}

/// More sites, at the coarser tolerance (and 1000 sites in the full matrix).
#[test]
fn random_many_sites() {
    if full() {
        run_random(Kind::Linear, &[(400, &[1e-3]), (1000, &[1e-3])], 30);
    } else {
        run_random(Kind::Linear, &[(400, &[1e-3])], 20);
    }
}

/// Wallpaper layer stacks, whose tiles the engine makes congruent per orbit (it keeps a path
/// vertex wherever any image of the path keeps it): still within the tolerance everywhere.
#[test]
fn symmetric_layer_stacks() {
    use tessera_core::input::layer::group_layer;
    use tessera_core::input::{Group, LayerStack, Matching};
    let r3 = 3f64.sqrt();
    let mut failures = Vec::new();
    for (group, w, h, bottom, top) in [
        (Group::P6, 1.0, r3, [0.21, 0.33], [0.27, 0.41]),
        (Group::P4g, 1.0, 1.0, [0.13, 0.21], [0.18, 0.26]),
        (Group::P31m, 1.0, r3, [0.086, 1.15], [0.127, 1.134]),
    ] {
        let domain = Domain::new(w, h, 1.0).expect("domain");
        let layer =
            |z: f64, m: [f64; 2]| group_layer(z, group, &[DVec2::from(m)], &domain, [1, 1]).expect("layer");
        let stack = LayerStack {
            layers: vec![layer(0.0, bottom), layer(1.0, top)],
            matching: Matching::InOrder,
            interpolation: Interpolation::Linear,
        };
        let curves: Vec<Curve> = stack
            .curves(&domain)
            .expect("curves")
            .iter()
            .map(|c| Curve::Polyline(vec![c.eval(0.0, 1.0).extend(0.0), c.eval(1.0, 1.0).extend(1.0)]))
            .collect();
        let spec = Spec { name: format!("Stack-{}", group.name()), w, h, t: 1.0, curves };
        let exact = exact_integrals(&spec.curves, w, h, 1.0);
        for tol in [1e-3, 1e-4] {
            failures.extend(run_case(&spec, &exact, tol, 40, 5, None).failures);
        }
    }
    assert!(failures.is_empty(), "{} failure(s):\n{}", failures.len(), failures.join("\n"));
}
