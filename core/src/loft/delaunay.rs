//! Periodic 2D Delaunay triangulations and Delaunay diagrams of one layer (thesis 3.2.3).
//!
//! Sites live on the torus `W x H`. A vertex of the periodic triangulation is a [`VRef`]: a
//! site and the lattice cell of the image used, so a triangle is an orbit of triangles under
//! the lattice, stored in a canonical frame. The first triangulation of a layer comes from
//! `spade` on image points; later ones from edge flips ([`PeriodicTriangulation::flip`]), which
//! is how the loft engine follows the structure between layers. The *diagram* merges
//! triangles with one circumcircle into one polygon: its Voronoi vertex has valence >= 4.

use rustc_hash::FxHashMap as HashMap;

use glam::DVec2;
use spade::{DelaunayTriangulation, HasPosition, Point2, Triangulation};

use crate::error::{Error, Result};

/// A vertex of the periodic triangulation: site `site` seen in lattice cell `off`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct VRef {
    /// Site index.
    pub site: u32,
    /// Lattice cell of the image, in periods `(W, H)`.
    pub off: [i32; 2],
}

impl VRef {
    fn shifted(self, d: [i32; 2]) -> VRef {
        VRef { site: self.site, off: add(self.off, d) }
    }
}

/// The quadrilateral `q` moved by the lattice translation that depends only on its shape,
/// not on the frame it is given in: the image of its lowest site that makes the moved
/// corners smallest sits in cell `(0, 0)`.
///
/// Predicates must be evaluated in this frame: the rounded coordinates of `q` and of `q`
/// moved by one period differ, and for (nearly) co-circular sites the exact in-circle sign
/// of the two can differ too, so both diagonals of one quadrilateral could test as
/// non-Delaunay and Lawson flips would cycle between them.
pub fn canonical_frame(q: [VRef; 4]) -> [VRef; 4] {
    let low = q.iter().map(|v| v.site).min().unwrap_or(0);
    let mut lowest = q.iter().filter(|v| v.site == low);
    if let (Some(only), None) = (lowest.next(), lowest.next()) {
        // One image of the lowest site: it alone decides the frame.
        let shift = sub([0, 0], only.off);
        return q.map(|u| u.shifted(shift));
    }
    let mut best: Option<([VRef; 4], [i32; 2])> = None;
    for v in q.iter().filter(|v| v.site == low) {
        let shift = sub([0, 0], v.off);
        let mut key = q.map(|u| u.shifted(shift));
        key.sort();
        if best.as_ref().is_none_or(|(k, _)| key < *k) {
            best = Some((key, shift));
        }
    }
    let shift = best.map_or([0, 0], |(_, s)| s);
    q.map(|u| u.shifted(shift))
}

/// Lattice offsets add componentwise.
pub fn add(a: [i32; 2], b: [i32; 2]) -> [i32; 2] {
    [a[0] + b[0], a[1] + b[1]]
}

/// Lattice offsets subtract componentwise.
pub fn sub(a: [i32; 2], b: [i32; 2]) -> [i32; 2] {
    [a[0] - b[0], a[1] - b[1]]
}

/// A cycle of vertices in canonical form: rotated so that the smallest `(site, relative
/// offsets)` sequence comes first and translated so that its first vertex is in cell `(0, 0)`.
/// Returns the canonical cycle and the translation `t` with `cycle = canonical + t`.
pub fn canonical_cycle(cycle: &[VRef]) -> (Vec<VRef>, [i32; 2]) {
    let n = cycle.len();
    let mut best: Option<(Vec<VRef>, [i32; 2])> = None;
    for r in 0..n {
        let t = cycle[r].off;
        let cand: Vec<VRef> = (0..n).map(|k| cycle[(r + k) % n].shifted(sub([0, 0], t))).collect();
        if best.as_ref().is_none_or(|(b, _)| cand < *b) {
            best = Some((cand, t));
        }
    }
    best.unwrap_or_default()
}

/// A directed edge `a -> b` in the frame where `a` sits in cell `(0, 0)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct EdgeKey {
    /// Origin site.
    pub a: u32,
    /// Destination site.
    pub b: u32,
    /// Cell of `b` relative to `a`.
    pub d: [i32; 2],
}

impl EdgeKey {
    /// The directed edge `u -> v`.
    pub fn of(u: VRef, v: VRef) -> EdgeKey {
        EdgeKey { a: u.site, b: v.site, d: sub(v.off, u.off) }
    }

    /// The same edge traversed the other way.
    pub fn twin(self) -> EdgeKey {
        EdgeKey { a: self.b, b: self.a, d: sub([0, 0], self.d) }
    }
}

/// Site positions of one layer and the periods of the torus.
#[derive(Clone, Copy, Debug)]
pub struct Layer<'a> {
    /// Unwrapped site positions.
    pub sites: &'a [DVec2],
    /// `(W, H)`.
    pub period: DVec2,
}

impl Layer<'_> {
    /// Position of a vertex.
    pub fn pos(&self, v: VRef) -> DVec2 {
        self.sites[v.site as usize] + self.period * DVec2::new(f64::from(v.off[0]), f64::from(v.off[1]))
    }

    /// Circumcentre of a triangle (computed relative to its first vertex).
    pub fn circumcentre(&self, t: &[VRef; 3]) -> DVec2 {
        let a = self.pos(t[0]);
        circumcentre(a, self.pos(t[1]), self.pos(t[2]))
    }

    /// Signed length of the Voronoi edge dual to `a -> b`, where `c` is left of `a -> b` and
    /// `d` right of it: positive when the edge is locally Delaunay, zero when the four sites
    /// are co-circular, negative when `d` lies inside the circle of `a, b, c`.
    pub fn voronoi_edge_length(&self, a: VRef, b: VRef, c: VRef, d: VRef) -> f64 {
        voronoi_edge_length([self.pos(a), self.pos(b), self.pos(c), self.pos(d)])
    }

    /// [`incircle`] of the quadrilateral `q = [a, b, c, d]` (edge `a -> b`, `c` left, `d`
    /// right), evaluated in its [`canonical_frame`] so that every image of one
    /// quadrilateral gets the same sign.
    pub fn incircle(&self, q: [VRef; 4]) -> f64 {
        incircle(canonical_frame(q).map(|v| self.pos(v)))
    }
}

/// Exact sign test: positive when `d` lies strictly inside the circle through the
/// counter-clockwise `a, b, c` (Shewchuk's adaptive predicate), i.e. the edge `a -> b` with
/// `c` on its left and `d` on its right is not Delaunay.
pub fn incircle(p: [DVec2; 4]) -> f64 {
    let c = |v: DVec2| robust::Coord { x: v.x, y: v.y };
    robust::incircle(c(p[0]), c(p[1]), c(p[2]), c(p[3]))
}

/// Exact orientation: positive when `a, b, c` turn counter-clockwise, zero when collinear
/// (Shewchuk's adaptive predicate).
pub fn orient(a: DVec2, b: DVec2, c: DVec2) -> f64 {
    let k = |v: DVec2| robust::Coord { x: v.x, y: v.y };
    robust::orient2d(k(a), k(b), k(c))
}

/// Whether either triangle of the quadrilateral `[a, b, c, d]` (`a, b, c` and `b, a, d`)
/// is not strictly counter-clockwise (exact orientation test).
pub fn folded(p: [DVec2; 4]) -> bool {
    orient(p[0], p[1], p[2]) <= 0.0 || orient(p[1], p[0], p[3]) <= 0.0
}

/// [`Layer::voronoi_edge_length`] on positions `[a, b, c, d]`.
pub fn voronoi_edge_length(p: [DVec2; 4]) -> f64 {
    let (pb, pc, pd) = (p[1] - p[0], p[2] - p[0], p[3] - p[0]);
    let left = circumcentre(DVec2::ZERO, pb, pc);
    let right = circumcentre(DVec2::ZERO, pd, pb);
    let normal = pb.perp();
    (left - right).dot(normal) / normal.length()
}

/// Circumcentre of `a, b, c`, computed relative to `a`.
pub fn circumcentre(a: DVec2, b: DVec2, c: DVec2) -> DVec2 {
    let (b, c) = (b - a, c - a);
    let d = 2.0 * b.perp_dot(c);
    let (bb, cc) = (b.length_squared(), c.length_squared());
    a + DVec2::new(c.y * bb - b.y * cc, b.x * cc - c.x * bb) / d
}

/// A periodic triangulation: `2N` triangles (Euler on the torus), each in canonical form,
/// with a map from every directed edge to the triangle and corner that holds it.
#[derive(Clone, Debug, PartialEq)]
pub struct PeriodicTriangulation {
    /// Counter-clockwise triangles in canonical form (first vertex in cell `(0, 0)`).
    pub triangles: Vec<[VRef; 3]>,
    /// Directed edge `t[k] -> t[k+1]` (in `t[k]`'s frame) to `(triangle, k)`.
    edges: HashMap<EdgeKey, (u32, u8)>,
    /// Per triangle and corner `k`: what lies across the edge `t[k] -> t[k+1]` (derived from
    /// `edges`, kept so that [`Self::quad`] reads one entry instead of hashing: the face
    /// fixes walk a tile's corners through every slab, one triangulation after another).
    across: Vec<[Across; 3]>,
}

/// The triangle across one edge: its `(index, corner of the edge's head)` and its third
/// vertex in the frame of the triangle the edge belongs to, as stored.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Across {
    triangle: u32,
    corner: u8,
    opposite: VRef,
}

/// The image point handed to spade.
#[derive(Clone, Copy, Debug)]
struct Image {
    at: Point2<f64>,
    vref: VRef,
}

impl HasPosition for Image {
    type Scalar = f64;
    fn position(&self) -> Point2<f64> {
        self.at
    }
}

/// Sites closer than this fraction of the mean spacing count as coinciding.
pub const COINCIDENT_SITES: f64 = 1e-9;

/// Periodic copies per site, plus a fixed allowance, beyond which a layer's triangulation is
/// refused as too sparse for its domain. A compact domain needs 9-50 per site; a strip whose
/// sites are farther apart than it is wide needs more (1000 sites in 10 000 x 1: 129 per site,
/// 0.26 s; one site in 3000 x 1: 10 800); one site in a 2 x 712 053 strip, found by the
/// fuzzer, needed hundreds of thousands of thin triangles and ran for minutes before failing.
const MAX_COPIES_PER_SITE: usize = 256;
const MAX_COPIES_BASE: usize = 1 << 16;

impl PeriodicTriangulation {
    /// The periodic Delaunay triangulation of one layer, from spade on image points in a band
    /// around the fundamental rectangle that widens until every triangle touching the
    /// rectangle has its circumcircle inside the band (so its emptiness is certified).
    /// Co-circular groups are triangulated in whatever way spade chose; see [`Diagram`].
    pub fn delaunay(layer: &Layer, z: f64, tolerance: f64) -> Result<Self> {
        let n = layer.sites.len();
        if n == 0 {
            return Err(Error::EmptySites);
        }
        let (w, h) = (layer.period.x, layer.period.y);
        let spacing = (w * h / n as f64).sqrt();
        // The wrapped position of each site and the cell it was wrapped from.
        let wrapped: Vec<(DVec2, [i32; 2])> = layer
            .sites
            .iter()
            .map(|p| {
                let c = (*p / layer.period).floor();
                (*p - c * layer.period, [-(c.x as i32), -(c.y as i32)])
            })
            .collect();
        let mut pad = (2.5 * spacing).min(w.max(h));
        for _attempt in 0..6 {
            // Copies within `pad` of the domain (about n (w + 2 pad) (h + 2 pad) / (w h)): a
            // domain far longer than its sites' spacing is wide would need millions (a thin
            // strip's triangles have circles as large as the strip is long).
            let copies = n as f64 * (w + 2.0 * pad) * (h + 2.0 * pad) / (w * h);
            if copies > (MAX_COPIES_PER_SITE * n + MAX_COPIES_BASE) as f64 {
                return Err(Error::Input(format!(
                    "sites too sparse for the domain {w} x {h}: the periodic Delaunay triangulation at z = {z} would need over {copies:.0} periodic copies of its {n} sites; use more sites or a less elongated domain"
                )));
            }
            let kx = (pad / w).ceil() as i32;
            let ky = (pad / h).ceil() as i32;
            let mut images = Vec::with_capacity(n * ((2 * kx + 1) * (2 * ky + 1)) as usize);
            for (site, (q, back)) in wrapped.iter().enumerate() {
                for b in -ky..=ky {
                    for a in -kx..=kx {
                        let p = *q + layer.period * DVec2::new(f64::from(a), f64::from(b));
                        if p.x >= -pad && p.x <= w + pad && p.y >= -pad && p.y <= h + pad {
                            images.push(Image {
                                at: Point2::new(p.x, p.y),
                                vref: VRef { site: site as u32, off: add(*back, [a, b]) },
                            });
                        }
                    }
                }
            }
            let count = images.len();
            let dt = DelaunayTriangulation::<Image>::bulk_load(images)
                .map_err(|e| Error::Geometry(format!("spade rejected layer z = {z}: {e:?}")))?;
            if dt.num_vertices() < count {
                return Err(coincident_pair(layer, z)
                    .unwrap_or_else(|| Error::Geometry(format!("duplicate image points at z = {z}"))));
            }
            // Merge co-circular faces first: spade may split one co-circular polygon
            // differently in different image copies, the diagram is unique.
            let mut group = vec![usize::MAX; dt.num_inner_faces() + 1];
            let mut polygons: HashMap<Vec<VRef>, ()> = HashMap::default();
            let mut canonical_polygons: Vec<Vec<VRef>> = Vec::new();
            let mut certified = true;
            for face in dt.inner_faces() {
                let vs = face.vertices().map(|v| *v.data());
                let in_base = vs.iter().any(|v| v.vref.off == wrapped[v.vref.site as usize].1);
                if !in_base || group[face.fix().index()] != usize::MAX {
                    continue;
                }
                let pts = vs.map(|v| DVec2::new(v.at.x, v.at.y));
                let cc = circumcentre(pts[0], pts[1], pts[2]);
                let r = (pts[0] - cc).length();
                if cc.x - r < -pad || cc.x + r > w + pad || cc.y - r < -pad || cc.y + r > h + pad {
                    certified = false;
                    break;
                }
                let seed = face.fix().index();
                group[seed] = seed;
                let mut stack = vec![face];
                let mut members: Vec<[VRef; 3]> = Vec::new();
                while let Some(f) = stack.pop() {
                    members.push(f.vertices().map(|v| v.data().vref));
                    for e in f.adjacent_edges() {
                        let Some(g) = e.rev().face().as_inner() else {
                            continue;
                        };
                        if group[g.fix().index()] != usize::MAX {
                            continue;
                        }
                        let (a, b) = (e.from().data().vref, e.to().data().vref);
                        let c = f.vertices().map(|v| v.data().vref).into_iter().find(|v| *v != a && *v != b);
                        let d = g.vertices().map(|v| v.data().vref).into_iter().find(|v| *v != a && *v != b);
                        let (Some(c), Some(d)) = (c, d) else { continue };
                        if layer.voronoi_edge_length(a, b, c, d).abs() <= tolerance {
                            group[g.fix().index()] = seed;
                            stack.push(g);
                        }
                    }
                }
                let cycle = polygon_boundary(&members)?;
                let (canon, _) = canonical_cycle(&cycle);
                if polygons.insert(canon.clone(), ()).is_none() {
                    canonical_polygons.push(canon);
                }
            }
            let mut triangles = Vec::with_capacity(2 * n);
            for poly in &canonical_polygons {
                for k in 1..poly.len() - 1 {
                    let (canon, _) = canonical_cycle(&[poly[0], poly[k], poly[k + 1]]);
                    triangles.push([canon[0], canon[1], canon[2]]);
                }
            }
            if certified {
                if triangles.len() != 2 * n {
                    return Err(Error::Geometry(format!(
                        "periodic triangulation at z = {z} has {} triangles, expected {}",
                        triangles.len(),
                        2 * n
                    )));
                }
                triangles.sort();
                let tri = Self::from_triangles(triangles)?;
                tri.check_site_distances(layer, z, spacing)?;
                return Ok(tri);
            }
            pad *= 2.0;
        }
        Err(Error::Geometry(format!(
            "could not certify the periodic Delaunay triangulation at z = {z} (sites too sparse for the domain?)"
        )))
    }

    /// Build the edge map of canonical triangles.
    pub fn from_triangles(triangles: Vec<[VRef; 3]>) -> Result<Self> {
        let mut edges = HashMap::with_capacity_and_hasher(3 * triangles.len(), Default::default());
        for (i, t) in triangles.iter().enumerate() {
            for k in 0..3 {
                let key = EdgeKey::of(t[k], t[(k + 1) % 3]);
                if edges.insert(key, (i as u32, k as u8)).is_some() {
                    return Err(Error::Geometry(format!("edge {key:?} used twice in one direction")));
                }
            }
        }
        if edges.keys().any(|k| !edges.contains_key(&k.twin())) {
            return Err(Error::Geometry("periodic triangulation has a border edge".into()));
        }
        let mut tri = Self { triangles, edges, across: Vec::new() };
        tri.across = (0..tri.triangles.len() as u32)
            .map(|t| {
                let [x, y, z] = [0u8, 1, 2].map(|k| tri.look_across(t, k));
                Some([x?, y?, z?])
            })
            .collect::<Option<Vec<_>>>()
            .ok_or_else(|| Error::Geometry("periodic triangulation has a border edge".into()))?;
        Ok(tri)
    }

    /// What lies across the edge `t[k] -> t[k+1]`, from the edge map.
    fn look_across(&self, t: u32, k: u8) -> Option<Across> {
        let tri = self.triangles[t as usize];
        let (a, b) = (tri[k as usize], tri[(k as usize + 1) % 3]);
        let (t2, k2) = self.edge(EdgeKey::of(b, a))?;
        // In the neighbour, the edge is b -> a at corner k2; translate it so b matches.
        let other = self.triangles[t2 as usize];
        let shift = sub(b.off, other[k2 as usize].off);
        Some(Across { triangle: t2, corner: k2, opposite: other[(k2 as usize + 2) % 3].shifted(shift) })
    }

    /// `(triangle, corner)` holding the directed edge `key`.
    pub fn edge(&self, key: EdgeKey) -> Option<(u32, u8)> {
        self.edges.get(&key).copied()
    }

    /// The triangle `t` translated so that its corner `k` sits in cell `(0, 0)`.
    pub fn at_corner(&self, t: u32, k: u8) -> [VRef; 3] {
        let tri = self.triangles[t as usize];
        let shift = sub([0, 0], tri[k as usize].off);
        tri.map(|v| v.shifted(shift))
    }

    /// For the directed edge `t[k] -> t[k+1]`: the quadrilateral `(a, b, c, d)` with `c` the
    /// third vertex of `t` and `d` the opposite vertex across the edge, all in `a`'s frame,
    /// and the neighbouring triangle's `(index, corner of b)`.
    pub fn quad(&self, t: u32, k: u8) -> Option<([VRef; 4], (u32, u8))> {
        let stored = self.triangles[t as usize];
        let across = self.across.get(t as usize)?[k as usize];
        let shift = sub([0, 0], stored[k as usize].off);
        let k = k as usize;
        let (a, b, c) = (
            stored[k].shifted(shift),
            stored[(k + 1) % 3].shifted(shift),
            stored[(k + 2) % 3].shifted(shift),
        );
        Some(([a, b, c, across.opposite.shifted(shift)], (across.triangle, across.corner)))
    }

    /// Flip the edge `t[k] -> t[k+1]` if its quadrilateral is strictly convex in `layer`;
    /// returns whether it flipped.
    pub fn flip(&mut self, layer: &Layer, t: u32, k: u8) -> bool {
        let Some(([a, b, c, d], (t2, _))) = self.quad(t, k) else {
            return false;
        };
        if t2 == t {
            return false;
        }
        let (pa, pb, pc, pd) = (layer.pos(a), layer.pos(b), layer.pos(c), layer.pos(d));
        // New triangles (c, a, d) and (d, b, c) must both be counter-clockwise (exactly: a
        // rounded sign could let a flip fold the triangulation).
        if orient(pc, pa, pd) <= 0.0 || orient(pd, pb, pc) <= 0.0 {
            return false;
        }
        // The new diagonal already an edge: the triangulation is folded in `layer` (a
        // triangle clockwise), and flipping would give two triangles one directed edge.
        if self.edges.contains_key(&EdgeKey::of(c, d)) || self.edges.contains_key(&EdgeKey::of(d, c)) {
            return false;
        }
        for &i in &[t, t2] {
            let tri = self.triangles[i as usize];
            for j in 0..3 {
                self.edges.remove(&EdgeKey::of(tri[j], tri[(j + 1) % 3]));
            }
        }
        for (slot, tri) in [(t, [c, a, d]), (t2, [d, b, c])] {
            let (canon, _) = canonical_cycle(&tri);
            let canon = [canon[0], canon[1], canon[2]];
            self.triangles[slot as usize] = canon;
            for j in 0..3 {
                self.edges.insert(EdgeKey::of(canon[j], canon[(j + 1) % 3]), (slot, j as u8));
            }
        }
        // The two new triangles and the four across their outer edges see new neighbours.
        for slot in [t, t2] {
            for j in 0..3u8 {
                for (u, m) in
                    [(slot, j), self.look_across(slot, j).map_or((slot, j), |x| (x.triangle, x.corner))]
                {
                    if let Some(x) = self.look_across(u, m) {
                        self.across[u as usize][m as usize] = x;
                    }
                }
            }
        }
        true
    }

    /// Every undirected edge once, as `(triangle, corner)` of its smaller directed key.
    pub fn undirected_edges(&self) -> Vec<(u32, u8)> {
        let mut out = Vec::with_capacity(self.triangles.len() * 3 / 2);
        for (i, t) in self.triangles.iter().enumerate() {
            for k in 0..3 {
                let key = EdgeKey::of(t[k], t[(k + 1) % 3]);
                if key < key.twin() {
                    out.push((i as u32, k as u8));
                }
            }
        }
        out
    }

    /// Signed Voronoi edge length of the edge `t[k] -> t[k+1]` in `layer`.
    pub fn edge_length(&self, layer: &Layer, t: u32, k: u8) -> f64 {
        match self.quad(t, k) {
            Some(([a, b, c, d], _)) => layer.voronoi_edge_length(a, b, c, d),
            None => f64::INFINITY,
        }
    }

    /// The bookkeeping's consistency (tests): every directed edge in exactly one triangle,
    /// its twin in another, the edge map pointing at it, and `across` what the map says.
    #[cfg(test)]
    pub fn consistency(&self) -> std::result::Result<(), String> {
        let mut seen = HashMap::default();
        for (t, tri) in self.triangles.iter().enumerate() {
            for k in 0..3 {
                let key = EdgeKey::of(tri[k], tri[(k + 1) % 3]);
                if let Some(other) = seen.insert(key, (t as u32, k as u8)) {
                    return Err(format!("edge {key:?} in triangles {other:?} and ({t}, {k})"));
                }
            }
        }
        for (key, at) in &seen {
            if !seen.contains_key(&key.twin()) {
                return Err(format!("edge {key:?} has no twin"));
            }
            if self.edges.get(key) != Some(at) {
                return Err(format!(
                    "edge map holds {:?} for {key:?}, triangles say {at:?}",
                    self.edges.get(key)
                ));
            }
        }
        if self.edges.len() != seen.len() {
            return Err(format!("edge map has {} keys for {} edges", self.edges.len(), seen.len()));
        }
        for t in 0..self.triangles.len() as u32 {
            for k in 0..3u8 {
                if self.look_across(t, k) != Some(self.across[t as usize][k as usize]) {
                    return Err(format!("across ({t}, {k}) is stale"));
                }
            }
        }
        Ok(())
    }

    /// Whether every triangle is counter-clockwise in `layer` (exact orientation test).
    pub fn is_counter_clockwise(&self, layer: &Layer) -> bool {
        self.triangles.iter().all(|t| {
            let [a, b, d] = t.map(|v| layer.pos(v));
            orient(a, b, d) > 0.0
        })
    }

    /// Whether the edge `t[k] -> t[k+1]` fails the exact in-circle test in `layer`.
    pub fn violates(&self, layer: &Layer, t: u32, k: u8) -> bool {
        match self.quad(t, k) {
            Some(([a, b, c, d], _)) => layer.incircle([a, b, c, d]) > 0.0,
            None => false,
        }
    }

    /// Lawson flips (exact in-circle test) until the triangulation is Delaunay in `layer`;
    /// returns the number of flips.
    pub fn make_delaunay(&mut self, layer: &Layer) -> usize {
        self.resolve_cocircular(layer, None)
    }

    /// Lawson flips that make the triangulation Delaunay in `after`, restricted (when
    /// `at` is given) to edges whose four sites are co-circular within `tolerance` in the
    /// layer `at`: this re-triangulates the co-circular polygons of `at` the way they are
    /// "just after" it, and leaves every other change to its own topology event.
    pub fn resolve_cocircular(&mut self, after: &Layer, at: Option<(&Layer, f64)>) -> usize {
        let layer = after;
        let mut flips = 0;
        let limit = 64 * self.triangles.len().max(8) * self.triangles.len().max(8);
        loop {
            let mut changed = false;
            for (t, k) in self.undirected_edges() {
                if self.violates(layer, t, k)
                    && at.is_none_or(|(l, tol)| self.edge_length(l, t, k).abs() <= tol)
                    && self.flip(layer, t, k)
                {
                    flips += 1;
                    changed = true;
                }
            }
            if !changed || flips > limit {
                return flips;
            }
        }
    }

    fn check_site_distances(&self, layer: &Layer, z: f64, spacing: f64) -> Result<()> {
        for t in &self.triangles {
            for k in 0..3 {
                let (u, v) = (t[k], t[(k + 1) % 3]);
                let distance = (layer.pos(u) - layer.pos(v)).length();
                if distance < COINCIDENT_SITES * spacing {
                    let (a, b) = (u.site.min(v.site) as usize, u.site.max(v.site) as usize);
                    return Err(Error::CoincidentSites { a, b, z, distance });
                }
            }
        }
        Ok(())
    }
}

/// Find two sites at the same wrapped position (the reason spade dropped a point).
fn coincident_pair(layer: &Layer, z: f64) -> Option<Error> {
    let n = layer.sites.len();
    let spacing = (layer.period.x * layer.period.y / n as f64).sqrt();
    let mut wrapped: Vec<(DVec2, usize)> = layer
        .sites
        .iter()
        .enumerate()
        .map(|(i, p)| (*p - (*p / layer.period).floor() * layer.period, i))
        .collect();
    wrapped.sort_by(|a, b| a.0.x.total_cmp(&b.0.x));
    for i in 0..n {
        for j in i + 1..n {
            if wrapped[j].0.x - wrapped[i].0.x > COINCIDENT_SITES * spacing {
                break;
            }
            let distance = (wrapped[j].0 - wrapped[i].0).length();
            if distance <= COINCIDENT_SITES * spacing {
                let (a, b) = (wrapped[i].1.min(wrapped[j].1), wrapped[i].1.max(wrapped[j].1));
                return Some(Error::CoincidentSites { a, b, z, distance });
            }
        }
    }
    None
}

/// One polygon of a Delaunay diagram: co-circular sites in counter-clockwise order, in
/// canonical form, and its Voronoi vertex (the common circumcentre).
#[derive(Clone, Debug, PartialEq)]
pub struct DiagramFace {
    /// Canonical cycle of the polygon's vertices.
    pub cycle: Vec<VRef>,
    /// The Voronoi vertex in the canonical frame.
    pub centre: DVec2,
}

/// The Delaunay diagram of a layer: the triangulation's triangles merged wherever their
/// circumcircles coincide within `tolerance` (a length: the Voronoi edge between them is
/// shorter than that).
#[derive(Clone, Debug)]
pub struct Diagram {
    /// The faces; index = mesh vertex of this layer.
    pub faces: Vec<DiagramFace>,
    /// For each triangle of the triangulation it was built from: `(face, shift)` such that
    /// the face's canonical cycle moved by `shift` contains the triangle's canonical vertices.
    pub of_triangle: Vec<(u32, [i32; 2])>,
}

impl Diagram {
    /// Merge the triangles of `tri` that share a circumcircle in `layer`.
    pub fn new(tri: &PeriodicTriangulation, layer: &Layer, tolerance: f64) -> Result<Self> {
        let nt = tri.triangles.len();
        let mut group_of: Vec<Option<(u32, [i32; 2])>> = vec![None; nt];
        let mut faces: Vec<DiagramFace> = Vec::new();
        let mut members: Vec<(u32, [i32; 2])> = Vec::new();
        let mut of_triangle = vec![(0u32, [0i32; 2]); nt];
        for seed in 0..nt {
            if group_of[seed].is_some() {
                continue;
            }
            // Flood the co-circular region; each member carries the shift of its canonical
            // frame into the seed's frame.
            members.clear();
            members.push((seed as u32, [0, 0]));
            group_of[seed] = Some((seed as u32, [0, 0]));
            let mut head = 0;
            while head < members.len() {
                let (t, s) = members[head];
                head += 1;
                let tr = tri.triangles[t as usize];
                for k in 0..3u8 {
                    let Some(([a, b, c, d], (t2, k2))) = tri.quad(t, k) else {
                        continue;
                    };
                    if layer.voronoi_edge_length(a, b, c, d).abs() > tolerance {
                        continue;
                    }
                    // Shift of t2's canonical frame into t's canonical frame.
                    let other = tri.triangles[t2 as usize];
                    let to_a = tr[k as usize].off;
                    let s2 = add(s, add(to_a, sub(b.off, other[k2 as usize].off)));
                    match group_of[t2 as usize] {
                        None => {
                            group_of[t2 as usize] = Some((seed as u32, s2));
                            members.push((t2, s2));
                        }
                        Some((g, prev)) if g == seed as u32 && prev == s2 => {}
                        Some(_) => {} // tolerance contradiction: leave the triangles apart
                    }
                }
            }
            // A group the tolerance glued into something other than a disc is no
            // co-circular polygon: its triangles stay faces of their own.
            let groups: Vec<Vec<(u32, [i32; 2])>> = match boundary_cycle(tri, &members) {
                Ok(_) => vec![members.clone()],
                Err(_) => members.iter().map(|&(t, _)| vec![(t, [0, 0])]).collect(),
            };
            for group in groups {
                let face = faces.len() as u32;
                let cycle = boundary_cycle(tri, &group)?;
                let (canon, w) = canonical_cycle(&cycle);
                let centre = if canon.len() == 3 {
                    layer.circumcentre(&[canon[0], canon[1], canon[2]])
                } else {
                    let m = canon.len();
                    layer.circumcentre(&[canon[0], canon[m / 3], canon[(2 * m) / 3]])
                };
                for &(t, s) in &group {
                    of_triangle[t as usize] = (face, sub(w, s));
                }
                faces.push(DiagramFace { cycle: canon, centre });
            }
        }
        Ok(Self { faces, of_triangle })
    }
}

/// The counter-clockwise boundary cycle of a group of triangles (each with the shift of its
/// canonical frame into the group frame).
fn boundary_cycle(tri: &PeriodicTriangulation, members: &[(u32, [i32; 2])]) -> Result<Vec<VRef>> {
    let shifted: Vec<[VRef; 3]> =
        members.iter().map(|&(t, s)| tri.triangles[t as usize].map(|v| v.shifted(s))).collect();
    polygon_boundary(&shifted)
}

/// The counter-clockwise boundary cycle of a union of triangles that forms a disc.
fn polygon_boundary(members: &[[VRef; 3]]) -> Result<Vec<VRef>> {
    if members.len() == 1 {
        return Ok(members[0].to_vec());
    }
    let mut directed: HashMap<(VRef, VRef), ()> = HashMap::default();
    for tr in members {
        for k in 0..3 {
            directed.insert((tr[k], tr[(k + 1) % 3]), ());
        }
    }
    let mut next: HashMap<VRef, VRef> = HashMap::default();
    for &(u, v) in directed.keys() {
        if !directed.contains_key(&(v, u)) && next.insert(u, v).is_some() {
            return Err(Error::Geometry("co-circular group is not a simple polygon".into()));
        }
    }
    let start = *next.keys().min().ok_or_else(|| Error::Geometry("empty co-circular group".into()))?;
    let mut cycle = vec![start];
    let mut cur = next[&start];
    while cur != start {
        cycle.push(cur);
        cur = *next.get(&cur).ok_or_else(|| Error::Geometry("open co-circular polygon".into()))?;
        if cycle.len() > next.len() {
            return Err(Error::Geometry("co-circular polygon boundary does not close".into()));
        }
    }
    if cycle.len() != next.len() {
        return Err(Error::Geometry("co-circular group has a hole".into()));
    }
    Ok(cycle)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn layer(sites: &[DVec2], w: f64, h: f64) -> (Vec<DVec2>, DVec2) {
        (sites.to_vec(), DVec2::new(w, h))
    }

    #[test]
    fn square_lattice_gives_four_valent_diagram() {
        let mut pts = Vec::new();
        for j in 0..3 {
            for i in 0..4 {
                pts.push(DVec2::new(0.1 + i as f64 * 0.25, 0.3 + j as f64 / 3.0 * 0.75));
            }
        }
        let (sites, period) = layer(&pts, 1.0, 0.75);
        let l = Layer { sites: &sites, period };
        let t = PeriodicTriangulation::delaunay(&l, 0.0, 1e-9).expect("triangulates");
        assert_eq!(t.triangles.len(), 24);
        let d = Diagram::new(&t, &l, 1e-9).expect("diagram");
        assert_eq!(d.faces.len(), 12);
        assert!(d.faces.iter().all(|f| f.cycle.len() == 4));
    }

    #[test]
    fn hexagonal_lattice_with_rounded_coordinates_is_three_valent() {
        let a = 1.0;
        let h = a * 3f64.sqrt() / 2.0;
        let mut pts = Vec::new();
        for r in 0..4 {
            for i in 0..3 {
                pts.push(DVec2::new(i as f64 * a + if r % 2 == 1 { 0.5 } else { 0.0 }, r as f64 * h));
            }
        }
        let (sites, period) = layer(&pts, 3.0 * a, 4.0 * h);
        let l = Layer { sites: &sites, period };
        let t = PeriodicTriangulation::delaunay(&l, 0.0, 1e-9).expect("triangulates");
        let d = Diagram::new(&t, &l, 1e-9).expect("diagram");
        assert_eq!(d.faces.len(), 24);
    }

    #[test]
    fn two_sites_triangulate_on_the_torus() {
        let pts = [DVec2::new(0.2, 0.3), DVec2::new(0.7, 0.6)];
        let (sites, period) = layer(&pts, 1.0, 1.0);
        let l = Layer { sites: &sites, period };
        let t = PeriodicTriangulation::delaunay(&l, 0.0, 1e-9).expect("triangulates");
        assert_eq!(t.triangles.len(), 4);
    }

    #[test]
    fn coincident_sites_are_named() {
        let pts = [DVec2::new(0.2, 0.3), DVec2::new(0.7, 0.6), DVec2::new(1.2, 0.3)];
        let (sites, period) = layer(&pts, 1.0, 1.0);
        let l = Layer { sites: &sites, period };
        match PeriodicTriangulation::delaunay(&l, 0.5, 1e-9) {
            Err(Error::CoincidentSites { a: 0, b: 2, z, .. }) => assert_eq!(z, 0.5),
            other => panic!("expected coincident sites 0 and 2, got {other:?}"),
        }
    }

    /// The sites of `pent-quad-pent` (`nx = ny = 2`) at `z = 0` and just above: the
    /// 4-fold Cairo centres are co-circular and stay so.
    fn cairo_layers() -> (Vec<DVec2>, Vec<DVec2>, DVec2) {
        let params = [("nx", 2.0), ("ny", 2.0)].map(|(k, v)| (k.to_string(), v)).into_iter().collect();
        let recipe = crate::preset::resolve("pent-quad-pent", &params).expect("preset");
        let input = crate::preset::site_input(&recipe).expect("sites");
        let t = input.domain.thickness();
        let at = |z: f64| -> Vec<DVec2> { input.curves.iter().map(|c| c.eval(z, t)).collect() };
        (at(0.0), at(1e-6 * 0.25 * t), input.domain.size.truncate())
    }

    #[test]
    fn incircle_sign_does_not_depend_on_the_frame() {
        let (_, after, period) = cairo_layers();
        let l = Layer { sites: &after, period };
        let t = PeriodicTriangulation::delaunay(&l, 0.0, 1e-9).expect("triangulates");
        for (tr, k) in t.undirected_edges() {
            let (quad, _) = t.quad(tr, k).expect("closed triangulation");
            let base = l.incircle(quad);
            for dx in -3..=3 {
                for dy in -3..=3 {
                    let moved = quad.map(|u| u.shifted([dx, dy]));
                    assert_eq!(l.incircle(moved).to_bits(), base.to_bits(), "{quad:?} shifted ({dx}, {dy})");
                }
            }
        }
    }

    #[test]
    fn lawson_flips_terminate_on_persistently_co_circular_sites() {
        // With a frame-dependent in-circle sign, both diagonals of a Cairo centre test as
        // non-Delaunay and the flips cycle up to their limit.
        let (start, after, period) = cairo_layers();
        let (l0, l1) = (Layer { sites: &start, period }, Layer { sites: &after, period });
        let mut t = PeriodicTriangulation::delaunay(&l0, 0.0, 1e-9).expect("triangulates");
        let flips = t.resolve_cocircular(&l1, Some((&l0, 1e-9)));
        assert!(flips <= t.undirected_edges().len(), "{flips} flips");
        assert_eq!(t.make_delaunay(&l1), 0, "a second pass must find nothing to flip");
        assert!(t.is_counter_clockwise(&l1));
    }

    /// `n` sites scattered over the unit square by two irrational strides.
    fn scattered(n: usize) -> Vec<DVec2> {
        (0..n)
            .map(|i| {
                let f = i as f64;
                DVec2::new((f * 0.618_034).fract(), (f * 0.414_214 + 0.05).fract())
            })
            .collect()
    }

    #[test]
    fn a_flip_onto_a_line_that_rounding_calls_convex_is_refused() {
        // Move the far vertex d of a quadrilateral onto the line through c and a, beyond a, to
        // a point where the rounded cross product says the new triangle (c, a, d) turns
        // counter-clockwise but the exact predicate says it does not: the flip must refuse,
        // as the old rounded test did not.
        let pts = scattered(30);
        let (sites, period) = layer(&pts, 1.0, 1.0);
        let t = PeriodicTriangulation::delaunay(&Layer { sites: &sites, period }, 0.0, 1e-9)
            .expect("triangulates");
        let mut found = 0;
        for (tr, k) in t.undirected_edges() {
            let ([a, b, c, d], (t2, _)) = t.quad(tr, k).expect("closed");
            if t2 == tr || d.site == a.site || d.site == c.site || d.site == b.site {
                continue;
            }
            let base = Layer { sites: &sites, period };
            let (pa, pc) = (base.pos(a), base.pos(c));
            let line = pc + (pa - pc) * 1.5;
            // Walk a few ulps around the line until rounding and the exact sign disagree.
            let ulp = |x: f64| f64::from_bits(x.to_bits() + 1) - x;
            let mut candidate = None;
            'search: for i in -40..=40 {
                for j in -40..=40 {
                    let target = line + DVec2::new(f64::from(i) * ulp(line.x), f64::from(j) * ulp(line.y));
                    let mut moved = sites.clone();
                    moved[d.site as usize] =
                        target - period * DVec2::new(f64::from(d.off[0]), f64::from(d.off[1]));
                    let l = Layer { sites: &moved, period };
                    let pd = l.pos(d);
                    let naive = (pa - pc).perp_dot(pd - pc) > 0.0 && (l.pos(b) - pd).perp_dot(pc - pd) > 0.0;
                    if naive && orient(pc, pa, pd) <= 0.0 {
                        candidate = Some(moved);
                        break 'search;
                    }
                }
            }
            let Some(moved) = candidate else { continue };
            let mut flipped = t.clone();
            assert!(
                !flipped.flip(&Layer { sites: &moved, period }, tr, k),
                "edge {tr}:{k} flipped onto a line"
            );
            assert_eq!(flipped.triangles, t.triangles);
            found += 1;
        }
        assert!(found > 0, "no quadrilateral where rounding and the exact sign disagree");
    }

    #[test]
    fn flips_restore_delaunay_after_motion() {
        let pts = scattered(30);
        let (sites, period) = layer(&pts, 1.0, 1.0);
        let l = Layer { sites: &sites, period };
        let mut t = PeriodicTriangulation::delaunay(&l, 0.0, 1e-9).expect("triangulates");
        let moved: Vec<DVec2> =
            pts.iter().enumerate().map(|(i, p)| *p + DVec2::new(0.03 * (i % 3) as f64, 0.0)).collect();
        let l2 = Layer { sites: &moved, period };
        t.make_delaunay(&l2);
        let mut fresh = PeriodicTriangulation::delaunay(&l2, 0.0, 1e-9).expect("triangulates");
        fresh.triangles.sort();
        let mut flipped = t.triangles.clone();
        flipped.sort();
        assert_eq!(flipped, fresh.triangles);
    }
}
