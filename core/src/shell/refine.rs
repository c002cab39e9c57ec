//! Conforming adaptive refinement of the flat tiles before they are mapped.
//!
//! Every flat vertex is welded, across tiles and (along the axes where the shell repeats)
//! modulo the domain's period, to one canonical point; a vertex of a placed tile is a
//! canonical point and the periods it is moved by. Whether an edge is split, and where, is
//! decided once per edge *class* (its canonical endpoints and their relative offset), from
//! canonical coordinates only: so every tile that holds the edge (both sides of an
//! interface, every tile of a row that the shell repeats) splits it the same way. A triangle
//! is refined by bisecting its longest marked edge to the opposite corner until no edge is
//! marked, choices again made on canonical data, so the two sides of an interface get the
//! same triangles and the tiles of a repeating row get congruent meshes, by construction.
//!
//! Bisecting the longest *marked* edge need not end: where the map has creases (a faceted
//! host surface), a sub-edge can be marked while the edge holding it is not, and a triangle
//! with a long unmarked edge then bisects its short edges for ever, each child a thinner
//! needle on the same long edge (a zero-area sliver of the flat mesh does so from the
//! start). A triangle that thin (area under [`NEEDLE`] times its longest edge squared) is
//! finished instead: its edges are cut at the points their classes split into (the same
//! recursion every other tile holding them runs, so conforming), and the polygon is fanned
//! from its centroid.

use rustc_hash::FxHashMap as HashMap;

use glam::DVec3;

use super::map::ShellMap;

/// A point of a placed tile: a canonical point and the periods `[kx, ky]` it is moved by.
pub(crate) type Inst = (u32, [i32; 2]);

/// Edges shorter than this (relative to the box's diagonal) are never split.
const MIN_EDGE: f64 = 1e-9;

/// The part of the tolerance that an edge's midpoint may deviate: a linear interpolant's
/// error inside a triangle is at most 4/3 of its edges' largest midpoint error for a
/// quadratic map, so edges are held to half the tolerance.
const EDGE_SHARE: f64 = 0.5;

/// Flat triangles with less area than this times their longest edge squared are finished
/// by a fan instead of bisected (healthy bisection keeps its triangles' angles bounded
/// below, so it never gets this thin).
const NEEDLE: f64 = 1e-4;

type EdgeKey = (u32, u32, [i32; 2]);

pub(crate) struct Refiner<'a> {
    map: &'a ShellMap,
    /// Per axis, the period of the canonical points ([`ShellMap::identification`]).
    period: DVec3,
    /// Canonical flat coordinates of every point.
    pub(crate) coords: Vec<DVec3>,
    /// Per edge class: its midpoint (created on first use).
    mids: HashMap<EdgeKey, u32>,
    /// Per edge class: whether it is split.
    split: HashMap<EdgeKey, bool>,
    edge_tolerance: f64,
    min_edge: f64,
}

impl<'a> Refiner<'a> {
    pub(crate) fn new(map: &'a ShellMap, coords: Vec<DVec3>) -> Refiner<'a> {
        let [px, py] = map.identification();
        let period = DVec3::new(px, py, 0.0);
        Refiner {
            map,
            period,
            coords,
            mids: HashMap::default(),
            split: HashMap::default(),
            edge_tolerance: EDGE_SHARE * map.tolerance,
            min_edge: MIN_EDGE * map.extent.length(),
        }
    }

    /// Flat position of a point instance.
    pub(crate) fn position(&self, (id, k): Inst) -> DVec3 {
        self.coords[id as usize] + DVec3::new(k[0] as f64 * self.period.x, k[1] as f64 * self.period.y, 0.0)
    }

    /// The class of edge `a b`, its endpoints in canonical order, and the first's offset.
    fn key(a: Inst, b: Inst) -> (EdgeKey, [i32; 2]) {
        let (lo, hi) = if (a.0, a.1) <= (b.0, b.1) { (a, b) } else { (b, a) };
        ((lo.0, hi.0, [hi.1[0] - lo.1[0], hi.1[1] - lo.1[1]]), lo.1)
    }

    /// Canonical endpoints of an edge class (the first at its canonical position).
    fn ends(&self, key: EdgeKey) -> (DVec3, DVec3) {
        (self.position((key.0, [0, 0])), self.position((key.1, key.2)))
    }

    fn needs_split(&mut self, key: EdgeKey) -> bool {
        if let Some(&s) = self.split.get(&key) {
            return s;
        }
        let (a, b) = self.ends(key);
        let s = (b - a).length() > self.min_edge && {
            let chord = 0.5 * (self.map.point(a) + self.map.point(b));
            (self.map.point(0.5 * (a + b)) - chord).length() > self.edge_tolerance
        };
        self.split.insert(key, s);
        s
    }

    /// Mapped length of an edge class, from canonical coordinates.
    fn mapped_length(&self, key: EdgeKey) -> f64 {
        let (a, b) = self.ends(key);
        (self.map.point(b) - self.map.point(a)).length()
    }

    fn midpoint(&mut self, a: Inst, b: Inst) -> Inst {
        let (key, offset) = Self::key(a, b);
        let id = match self.mids.get(&key) {
            Some(&id) => id,
            None => {
                let (p, q) = self.ends(key);
                let id = self.coords.len() as u32;
                self.coords.push(0.5 * (p + q));
                self.mids.insert(key, id);
                id
            }
        };
        (id, offset)
    }

    /// The points edge `a b` is cut at, from `a` towards `b` (ends excluded): its class's
    /// midpoint and, recursively, its halves' points, while the classes are split.
    fn edge_points(&mut self, a: Inst, b: Inst, out: &mut Vec<Inst>, budget: usize) -> bool {
        // Depth bounded: every level halves the edge, and edges under `min_edge` are whole.
        if out.len() > budget {
            return false;
        }
        let (key, _) = Self::key(a, b);
        if !self.needs_split(key) {
            return true;
        }
        let m = self.midpoint(a, b);
        if !self.edge_points(a, m, out, budget) {
            return false;
        }
        out.push(m);
        self.edge_points(m, b, out, budget)
    }

    /// Finish a needle `t`: its boundary with every point its edges are cut at, fanned from
    /// a new point at its centroid (or kept as it is when no edge is cut).
    fn fan(&mut self, t: [Inst; 3], out: &mut Vec<[Inst; 3]>, budget: usize) -> bool {
        let mut ring: Vec<Inst> = Vec::new();
        for e in 0..3 {
            ring.push(t[e]);
            if !self.edge_points(t[e], t[(e + 1) % 3], &mut ring, budget) {
                return false;
            }
        }
        if ring.len() == 3 {
            out.push(t);
            return true;
        }
        // The centroid belongs to this triangle class only: no other tile holds it, so it
        // needs no canonical weld; it sits at the flat centroid.
        let centroid = (self.position(t[0]) + self.position(t[1]) + self.position(t[2])) / 3.0;
        let offset = t[0].1;
        let shift = DVec3::new(offset[0] as f64 * self.period.x, offset[1] as f64 * self.period.y, 0.0);
        let id = self.coords.len() as u32;
        self.coords.push(centroid - shift);
        let c = (id, offset);
        for i in 0..ring.len() {
            out.push([ring[i], ring[(i + 1) % ring.len()], c]);
        }
        out.len() <= budget
    }

    /// Whether flat triangle `t` is a needle ([`NEEDLE`]).
    fn is_needle(&self, t: [Inst; 3]) -> bool {
        let p = t.map(|i| self.position(i));
        let longest = (p[1] - p[0])
            .length_squared()
            .max((p[2] - p[1]).length_squared())
            .max((p[0] - p[2]).length_squared());
        let area = 0.5 * (p[1] - p[0]).cross(p[2] - p[0]).length();
        area <= NEEDLE * longest
    }

    /// Refine triangle `t` (counter-clockwise from outside) into `out`, in the same
    /// orientation. Stops early (returning `false`) once `out` holds more than `budget`.
    pub(crate) fn refine(&mut self, t: [Inst; 3], out: &mut Vec<[Inst; 3]>, budget: usize) -> bool {
        let mut stack = vec![t];
        while let Some(t) = stack.pop() {
            if out.len() > budget {
                return false;
            }
            if self.is_needle(t) {
                if !self.fan(t, out, budget) {
                    return false;
                }
                continue;
            }
            let mut best: Option<(usize, f64, EdgeKey)> = None;
            for e in 0..3 {
                let (key, _) = Self::key(t[e], t[(e + 1) % 3]);
                if !self.needs_split(key) {
                    continue;
                }
                let length = self.mapped_length(key);
                let better = match best {
                    None => true,
                    Some((_, l, k)) => length > l || (length == l && key < k),
                };
                if better {
                    best = Some((e, length, key));
                }
            }
            match best {
                None => out.push(t),
                Some((e, _, _)) => {
                    let (a, b, o) = (t[e], t[(e + 1) % 3], t[(e + 2) % 3]);
                    let m = self.midpoint(a, b);
                    // Children pushed in reverse so they come out in a fixed order.
                    stack.push([m, b, o]);
                    stack.push([a, m, o]);
                }
            }
        }
        true
    }
}
