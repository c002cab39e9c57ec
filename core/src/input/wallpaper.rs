//! The 17 plane wallpaper groups as point-set generators (thesis 3.4.2).
//!
//! Every group acts on a rectangular cell `[0, w) x [0, h)` that tiles the plane, so
//! its point sets live on the same torus as the rest of the kernel. The operations are
//! the coordinate triplets of the International Tables for Crystallography, vol. A,
//! in their standard settings: the twelve rectangular groups act on fractional cell
//! coordinates directly (cm and cmm on the centred cell); the five hexagonal groups act
//! in the hexagonal basis `a = (w, 0)`, `b = (-w/2, h/2)` of a `1 : sqrt(3)` rectangle,
//! which holds two lattice points (thesis fig. 3.10), so their orders are doubled.

use std::collections::HashMap;

use glam::{DMat2, DVec2};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// Relative tolerance of `w == h` for the square groups p4, p4m, p4g (relative to `max(w, h)`).
const SQUARE_TOLERANCE: f64 = 1e-9;
/// Relative tolerance of `h == sqrt(3) w` for the hexagonal groups (relative to `sqrt(3) w`).
const HEX_ASPECT_TOLERANCE: f64 = 1e-6;
/// Two orbit points closer than this (relative to `min(w, h)`, periodic) are one point.
const COINCIDENCE: f64 = 1e-9;

/// One of the 17 plane crystallographic (wallpaper) groups.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Group {
    /// Translations only.
    P1,
    /// Half turns.
    P2,
    /// Parallel mirrors.
    Pm,
    /// Parallel glide reflections.
    Pg,
    /// Parallel mirrors and glides, centred cell.
    Cm,
    /// Perpendicular mirrors.
    Pmm,
    /// Mirrors and perpendicular glides.
    Pmg,
    /// Perpendicular glides.
    Pgg,
    /// Perpendicular mirrors and glides, centred cell.
    Cmm,
    /// Quarter turns.
    P4,
    /// Quarter turns and mirrors in four directions.
    P4m,
    /// Quarter turns off the mirrors, with glides.
    P4g,
    /// Third turns.
    P3,
    /// Third turns, all centres on mirrors.
    P3m1,
    /// Third turns, mirrors along the lattice translations.
    P31m,
    /// Sixth turns.
    P6,
    /// Sixth turns and mirrors in six directions.
    P6m,
}

/// An affine map of fractional coordinates,
/// `(u, v) -> (m[0] u + m[1] v + t[0] / 2, m[2] u + m[3] v + t[1] / 2)`.
#[derive(Clone, Copy, Debug)]
struct Op {
    m: [i8; 4],
    t: [i8; 2],
}

const fn op(m: [i8; 4], t: [i8; 2]) -> Op {
    Op { m, t }
}

impl Op {
    fn apply(self, p: DVec2) -> DVec2 {
        let [a, b, c, d] = self.m.map(f64::from);
        let t = DVec2::from(self.t.map(f64::from)) * 0.5;
        DVec2::new(a * p.x + b * p.y, c * p.x + d * p.y) + t
    }
}

// Linear parts, named by their ITA coordinate triplets.
/// `x, y`
const ID: [i8; 4] = [1, 0, 0, 1];
/// `-x, -y`
const INV: [i8; 4] = [-1, 0, 0, -1];
/// `-x, y`
const MX: [i8; 4] = [-1, 0, 0, 1];
/// `x, -y`
const MY: [i8; 4] = [1, 0, 0, -1];
/// `-y, x` (square basis)
const R4: [i8; 4] = [0, -1, 1, 0];
/// `y, -x` (square basis)
const R4I: [i8; 4] = [0, 1, -1, 0];
/// `y, x`
const DIAG: [i8; 4] = [0, 1, 1, 0];
/// `-y, -x`
const ANTI: [i8; 4] = [0, -1, -1, 0];
/// `-y, x - y` (hexagonal basis)
const R3: [i8; 4] = [0, -1, 1, -1];
/// `-x + y, -x` (hexagonal basis)
const R3I: [i8; 4] = [-1, 1, -1, 0];
/// `x - y, x` (hexagonal basis)
const R6: [i8; 4] = [1, -1, 1, 0];
/// `y, -x + y` (hexagonal basis)
const R6I: [i8; 4] = [0, 1, -1, 1];
/// `-x + y, y` (hexagonal basis: mirror across `a + 2b`, vertical in the cell)
const MH2: [i8; 4] = [-1, 1, 0, 1];
/// `x, x - y` (hexagonal basis: mirror across `2a + b`)
const MH3: [i8; 4] = [1, 0, 1, -1];
/// `x - y, -y` (hexagonal basis: mirror across `a`, horizontal in the cell)
const NH2: [i8; 4] = [1, -1, 0, -1];
/// `-x, -x + y` (hexagonal basis: mirror across `b`)
const NH3: [i8; 4] = [-1, 0, -1, 1];

const O: [i8; 2] = [0, 0];
/// `(1/2, 0)`
const HX: [i8; 2] = [1, 0];
/// `(0, 1/2)`
const HY: [i8; 2] = [0, 1];
/// `(1/2, 1/2)`
const HXY: [i8; 2] = [1, 1];

/// The cell's own lattice point only.
const PRIMITIVE: &[[i8; 2]] = &[O];
/// The two lattice points `(0, 0)` and `(1/2, 1/2)` of a centred (or hexagonal) cell.
const CENTRED: &[[i8; 2]] = &[O, HXY];

impl Group {
    /// All 17 groups, rectangular ones first, in the order of [`Error::UnknownGroup`]'s list.
    pub const ALL: [Group; 17] = [
        Group::P1,
        Group::P2,
        Group::Pm,
        Group::Pg,
        Group::Cm,
        Group::Pmm,
        Group::Pmg,
        Group::Pgg,
        Group::Cmm,
        Group::P4,
        Group::P4m,
        Group::P4g,
        Group::P3,
        Group::P3m1,
        Group::P31m,
        Group::P6,
        Group::P6m,
    ];

    /// The group of a short international symbol (`"p4g"`, `"P31M"`, ...), case-insensitive.
    pub fn from_name(name: &str) -> Result<Group> {
        let trimmed = name.trim();
        Self::ALL
            .into_iter()
            .find(|g| g.name().eq_ignore_ascii_case(trimmed))
            .ok_or_else(|| Error::UnknownGroup(name.to_string()))
    }

    /// The short international symbol in lower case (`"p31m"`).
    pub fn name(self) -> &'static str {
        match self {
            Group::P1 => "p1",
            Group::P2 => "p2",
            Group::Pm => "pm",
            Group::Pg => "pg",
            Group::Cm => "cm",
            Group::Pmm => "pmm",
            Group::Pmg => "pmg",
            Group::Pgg => "pgg",
            Group::Cmm => "cmm",
            Group::P4 => "p4",
            Group::P4m => "p4m",
            Group::P4g => "p4g",
            Group::P3 => "p3",
            Group::P3m1 => "p3m1",
            Group::P31m => "p31m",
            Group::P6 => "p6",
            Group::P6m => "p6m",
        }
    }

    /// Whether the group has a hexagonal lattice (p3, p3m1, p31m, p6, p6m): its cell
    /// must have the aspect `w : h = 1 : sqrt(3)`.
    pub fn is_hexagonal(self) -> bool {
        matches!(self, Group::P3 | Group::P3m1 | Group::P31m | Group::P6 | Group::P6m)
    }

    /// Whether the group has a square lattice (p4, p4m, p4g): its cell must have `w == h`.
    fn is_square(self) -> bool {
        matches!(self, Group::P4 | Group::P4m | Group::P4g)
    }

    /// Number of images of one generic point in the cell: the point-group order times
    /// the lattice points of the cell (two for cm, cmm and the hexagonal groups).
    pub fn order(self) -> usize {
        self.ops().len() * self.centring().len()
    }

    /// One line for users: what the symmetries are and where they sit in the cell.
    pub fn describe(self) -> &'static str {
        match self {
            Group::P1 => "p1: translations only",
            Group::P2 => "p2: half turns at the cell corners, edge midpoints and centre",
            Group::Pm => "pm: vertical mirrors at x = 0 and x = w/2",
            Group::Pg => "pg: vertical glide reflections at x = 0 and x = w/2, glide h/2",
            Group::Cm => "cm: vertical mirrors with glides halfway between them, centred cell",
            Group::Pmm => "pmm: vertical and horizontal mirrors, half turns where they cross",
            Group::Pmg => "pmg: vertical mirrors at x = w/4 and 3w/4, horizontal glides, half turns off the mirrors",
            Group::Pgg => "pgg: vertical and horizontal glide reflections, half turns off the glide axes",
            Group::Cmm => "cmm: vertical and horizontal mirrors and glides, centred cell",
            Group::P4 => "p4: quarter turns at the corners and centre of a square cell, half turns at edge midpoints",
            Group::P4m => "p4m: quarter turns on mirrors in four directions (square cell)",
            Group::P4g => "p4g: quarter turns off the diagonal mirrors, with glides (square cell; snub square tiling 3.3.4.3.4)",
            Group::P3 => "p3: third turns (hexagonal lattice, cell 1 : sqrt(3))",
            Group::P3m1 => "p3m1: third turns, all centres on mirrors perpendicular to the lattice translations (vertical mirrors in the cell)",
            Group::P31m => "p31m: third turns, mirrors along the lattice translations (horizontal mirrors in the cell), some centres off the mirrors",
            Group::P6 => "p6: sixth, third and half turns (hexagonal lattice, cell 1 : sqrt(3))",
            Group::P6m => "p6m: sixth turns and mirrors in six directions (symmetry of the regular hexagonal tiling)",
        }
    }

    /// Coset representatives modulo the lattice: ITA coordinate triplets, in cell
    /// fractions for rectangular groups and in the hexagonal basis for hexagonal ones.
    fn ops(self) -> &'static [Op] {
        const P1: &[Op] = &[op(ID, O)];
        const P2: &[Op] = &[op(ID, O), op(INV, O)];
        const PM: &[Op] = &[op(ID, O), op(MX, O)];
        const PG: &[Op] = &[op(ID, O), op(MX, HY)];
        const PMM: &[Op] = &[op(ID, O), op(INV, O), op(MX, O), op(MY, O)];
        const PMG: &[Op] = &[op(ID, O), op(INV, O), op(MX, HX), op(MY, HX)];
        const PGG: &[Op] = &[op(ID, O), op(INV, O), op(MX, HXY), op(MY, HXY)];
        const P4: &[Op] = &[op(ID, O), op(INV, O), op(R4, O), op(R4I, O)];
        const P4M: &[Op] =
            &[op(ID, O), op(INV, O), op(R4, O), op(R4I, O), op(MX, O), op(MY, O), op(DIAG, O), op(ANTI, O)];
        const P4G: &[Op] = &[
            op(ID, O),
            op(INV, O),
            op(R4, O),
            op(R4I, O),
            op(MX, HXY),
            op(MY, HXY),
            op(DIAG, HXY),
            op(ANTI, HXY),
        ];
        const P3: &[Op] = &[op(ID, O), op(R3, O), op(R3I, O)];
        const P3M1: &[Op] = &[op(ID, O), op(R3, O), op(R3I, O), op(ANTI, O), op(MH2, O), op(MH3, O)];
        const P31M: &[Op] = &[op(ID, O), op(R3, O), op(R3I, O), op(DIAG, O), op(NH2, O), op(NH3, O)];
        const P6: &[Op] = &[op(ID, O), op(R3, O), op(R3I, O), op(INV, O), op(R6I, O), op(R6, O)];
        const P6M: &[Op] = &[
            op(ID, O),
            op(R3, O),
            op(R3I, O),
            op(INV, O),
            op(R6I, O),
            op(R6, O),
            op(ANTI, O),
            op(MH2, O),
            op(MH3, O),
            op(DIAG, O),
            op(NH2, O),
            op(NH3, O),
        ];
        match self {
            Group::P1 => P1,
            Group::P2 => P2,
            Group::Pm | Group::Cm => PM,
            Group::Pg => PG,
            Group::Pmm | Group::Cmm => PMM,
            Group::Pmg => PMG,
            Group::Pgg => PGG,
            Group::P4 => P4,
            Group::P4m => P4M,
            Group::P4g => P4G,
            Group::P3 => P3,
            Group::P3m1 => P3M1,
            Group::P31m => P31M,
            Group::P6 => P6,
            Group::P6m => P6M,
        }
    }

    /// Lattice points of the cell in cell fractions (in halves).
    fn centring(self) -> &'static [[i8; 2]] {
        if self.is_hexagonal() || matches!(self, Group::Cm | Group::Cmm) {
            CENTRED
        } else {
            PRIMITIVE
        }
    }

    /// The `order()` images of `p` (cell fractions), unwrapped, centring by centring and
    /// operation by operation.
    fn images(self, p: DVec2) -> impl Iterator<Item = DVec2> {
        let hexagonal = self.is_hexagonal();
        // Cell fractions (s, t) are (s + t, 2t) in the hexagonal basis a = (w, 0), b = (-w/2, h/2).
        let q = if hexagonal { DVec2::new(p.x + p.y, 2.0 * p.y) } else { p };
        self.centring().iter().flat_map(move |&c| {
            let c = DVec2::from(c.map(f64::from)) * 0.5;
            self.ops().iter().map(move |o| {
                let r = o.apply(q);
                let r = if hexagonal { DVec2::new(r.x - 0.5 * r.y, 0.5 * r.y) } else { r };
                r + c
            })
        })
    }

    /// The linear part, in domain coordinates of the cell `w x h`, of each image
    /// [`Group::images`] makes (in the same order).
    fn linear_parts(self, w: f64, h: f64) -> Vec<DMat2> {
        let hexagonal = self.is_hexagonal();
        let scale = DMat2::from_diagonal(DVec2::new(w, h));
        let unscale = DMat2::from_diagonal(DVec2::new(1.0 / w, 1.0 / h));
        // Fractions (s, t) -> hexagonal basis (s + t, 2t) and back.
        let (to, from) = if hexagonal {
            (
                DMat2::from_cols(DVec2::new(1.0, 0.0), DVec2::new(1.0, 2.0)),
                DMat2::from_cols(DVec2::new(1.0, 0.0), DVec2::new(-0.5, 0.5)),
            )
        } else {
            (DMat2::IDENTITY, DMat2::IDENTITY)
        };
        self.centring()
            .iter()
            .flat_map(|_| {
                self.ops().iter().map(|o| {
                    let [a, b, c, d] = o.m.map(f64::from);
                    let m = DMat2::from_cols(DVec2::new(a, c), DVec2::new(b, d));
                    scale * from * m * to * unscale
                })
            })
            .collect()
    }

    /// The shortest of the displacements `d + lattice translation` (the cell `w x h` and its
    /// centring), the first of equals in a fixed order.
    pub fn shortest_displacement(self, d: DVec2, w: f64, h: f64) -> DVec2 {
        let cell = DVec2::new(w, h);
        let base = d - (d / cell).round() * cell;
        let mut best = base;
        for c in self.centring() {
            let c = DVec2::from(c.map(f64::from)) * 0.5 * cell;
            for i in -1..=1 {
                for j in -1..=1 {
                    let x = base - c + cell * DVec2::new(f64::from(i), f64::from(j));
                    if x.length_squared() < best.length_squared() {
                        best = x;
                    }
                }
            }
        }
        best
    }

    /// Checks that `w x h` is a cell this group can act on.
    fn check_cell(self, w: f64, h: f64) -> Result<()> {
        if !(w.is_finite() && h.is_finite() && w > 0.0 && h > 0.0) {
            return Err(Error::Input(format!(
                "wallpaper group {}: cell w = {w}, h = {h} must be finite and > 0",
                self.name()
            )));
        }
        if self.is_square() && (w - h).abs() > SQUARE_TOLERANCE * w.max(h) {
            return Err(Error::Input(format!(
                "wallpaper group {} needs a square cell, got w = {w}, h = {h}",
                self.name()
            )));
        }
        let hex_h = 3.0_f64.sqrt() * w;
        if self.is_hexagonal() && (h - hex_h).abs() > HEX_ASPECT_TOLERANCE * hex_h {
            return Err(Error::Input(format!(
                "wallpaper group {} needs a cell of aspect 1 : sqrt(3): for w = {w}, h must be {hex_h}, got h = {h}",
                self.name()
            )));
        }
        Ok(())
    }
}

/// Orbit of `motif` (domain coordinates, any real values: they are wrapped) under `group`
/// acting on the rectangle cell `[0, w) x [0, h)`, repeated `repeat = [nx, ny]` times to
/// fill the domain `[0, nx w) x [0, ny h)` (thesis 3.4.2).
///
/// The points come wrapped into the domain. The first `n` of them are the orbit in the
/// cell, motif point by motif point and operation by operation (the identity first), with
/// points that coincide (periodic distance below `1e-9 min(w, h)`, e.g. a motif point on
/// a mirror or rotation centre) kept once; then come its translates into the other cells,
/// row by row (`x` fastest). A generic motif point gives [`Group::order`] points per cell.
///
/// Errors ([`Error::Input`]): a non-finite or non-positive cell, a non-square cell for
/// p4, p4m, p4g, a cell of aspect other than `1 : sqrt(3)` for the hexagonal groups, an
/// empty motif, a non-finite motif point, or a zero in `repeat`.
pub fn orbit(group: Group, motif: &[DVec2], w: f64, h: f64, repeat: [usize; 2]) -> Result<Vec<DVec2>> {
    Ok(orbit_with_origins(group, motif, w, h, repeat)?.0)
}

/// Where each point of an [`orbit`] came from: the index of its motif point and the linear
/// part (domain coordinates) of the group element that made it.
pub type PointOrigin = (u32, DMat2);

/// [`orbit`], and for every point its [`PointOrigin`] (translates into the other cells share
/// their point's origin).
pub fn orbit_with_origins(
    group: Group,
    motif: &[DVec2],
    w: f64,
    h: f64,
    repeat: [usize; 2],
) -> Result<(Vec<DVec2>, Vec<PointOrigin>)> {
    group.check_cell(w, h)?;
    let name = group.name();
    if motif.is_empty() {
        return Err(Error::Input(format!("wallpaper group {name}: the motif is empty")));
    }
    if let Some((i, p)) = motif.iter().enumerate().find(|(_, p)| !p.is_finite()) {
        return Err(Error::Input(format!(
            "wallpaper group {name}: motif point {i} = ({}, {}) is not finite",
            p.x, p.y
        )));
    }
    let [nx, ny] = repeat;
    let cell = DVec2::new(w, h);
    let domain = cell * DVec2::new(nx as f64, ny as f64);
    if nx == 0 || ny == 0 || !domain.is_finite() {
        return Err(Error::Input(format!(
            "wallpaper group {name}: repeat [{nx}, {ny}] must be at least 1 in both directions and give a finite domain"
        )));
    }

    let mut points = CellPoints::new(cell, COINCIDENCE * w.min(h));
    let linear = group.linear_parts(w, h);
    let mut origins = Vec::new();
    for (i, &p) in motif.iter().enumerate() {
        for (q, &l) in group.images(wrap(p, cell) / cell).zip(&linear) {
            if points.insert(wrap(q * cell, cell)) {
                origins.push((i as u32, l));
            }
        }
    }
    let base = points.points;

    let mut out = Vec::new();
    base.len()
        .checked_mul(nx)
        .and_then(|n| n.checked_mul(ny))
        .and_then(|n| out.try_reserve_exact(n).ok())
        .ok_or_else(|| {
            Error::Input(format!(
                "wallpaper group {name}: {} points per cell repeated [{nx}, {ny}] times do not fit in memory",
                base.len()
            ))
        })?;
    let mut of_point = Vec::with_capacity(out.capacity());
    for iy in 0..ny {
        for ix in 0..nx {
            let offset = cell * DVec2::new(ix as f64, iy as f64);
            out.extend(base.iter().map(|&p| wrap(p + offset, domain)));
            of_point.extend_from_slice(&origins);
        }
    }
    Ok((out, of_point))
}

/// `p` wrapped into `[0, period.x) x [0, period.y)`.
fn wrap(p: DVec2, period: DVec2) -> DVec2 {
    let wrap1 = |x: f64, l: f64| {
        let r = x.rem_euclid(l);
        // rem_euclid rounds tiny negative values up to `l` itself.
        if r < l {
            r
        } else {
            0.0
        }
    };
    DVec2::new(wrap1(p.x, period.x), wrap1(p.y, period.y))
}

/// Distinct points of the cell torus, bucketed on a grid so that a new point is compared
/// with its neighbours only.
struct CellPoints {
    cell: DVec2,
    tolerance: f64,
    buckets: [i64; 2],
    grid: HashMap<[i64; 2], Vec<usize>>,
    points: Vec<DVec2>,
}

impl CellPoints {
    fn new(cell: DVec2, tolerance: f64) -> Self {
        // Buckets at least twice the tolerance wide: coincident points share a bucket or
        // lie in adjacent ones, whatever the rounding of the bucket index.
        let buckets = [cell.x, cell.y].map(|l| ((l / (2.0 * tolerance)).floor() as i64).max(1));
        Self { cell, tolerance, buckets, grid: HashMap::new(), points: Vec::new() }
    }

    /// Adds `p` (wrapped into the cell) unless a point within the tolerance is there already;
    /// returns whether it was added.
    fn insert(&mut self, p: DVec2) -> bool {
        let key: [i64; 2] = std::array::from_fn(|k| {
            ((p[k] / self.cell[k] * self.buckets[k] as f64) as i64).clamp(0, self.buckets[k] - 1)
        });
        let seen = (-1..=1).flat_map(|di| (-1..=1).map(move |dj| [di, dj])).any(|d| {
            let near = [0, 1].map(|k| (key[k] + d[k]).rem_euclid(self.buckets[k]));
            self.grid.get(&near).is_some_and(|ids| {
                ids.iter().any(|&i| periodic_distance(self.points[i], p, self.cell) < self.tolerance)
            })
        });
        if !seen {
            self.grid.entry(key).or_default().push(self.points.len());
            self.points.push(p);
        }
        !seen
    }
}

/// Distance of two points of the torus `[0, period.x) x [0, period.y)`.
fn periodic_distance(a: DVec2, b: DVec2, period: DVec2) -> f64 {
    let d = (a - b).abs();
    d.min(period - d).length()
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const SQRT3: f64 = 1.732_050_807_568_877_2;

    /// A cell each group accepts, with `w = 1`.
    fn cell(g: Group) -> DVec2 {
        if g.is_hexagonal() {
            DVec2::new(1.0, SQRT3)
        } else if g.is_square() {
            DVec2::new(1.0, 1.0)
        } else {
            DVec2::new(1.0, 1.6)
        }
    }

    /// Points in general position (on no mirror, glide axis or rotation centre).
    const GENERIC: [[f64; 2]; 3] = [[0.1234, 0.0371], [0.6172, 0.4433], [0.291, 0.853]];

    fn generic(g: Group) -> Vec<DVec2> {
        GENERIC.iter().map(|&f| DVec2::from(f) * cell(g)).collect()
    }

    fn contains(set: &[DVec2], p: DVec2, period: DVec2) -> bool {
        set.iter().any(|&q| periodic_distance(p, q, period) < 1e-9)
    }

    /// Every group operation maps the orbit of `motif` onto itself, in the `repeat` domain.
    fn assert_invariant(g: Group, motif: &[DVec2], repeat: [usize; 2]) {
        let c = cell(g);
        let domain = c * DVec2::new(repeat[0] as f64, repeat[1] as f64);
        let points = orbit(g, motif, c.x, c.y, repeat).expect("valid input");
        for &p in &points {
            for image in g.images(p / c) {
                let q = wrap(image * c, domain);
                assert!(contains(&points, q, domain), "{}: {p} maps to {q}, not in the orbit", g.name());
            }
        }
    }

    #[test]
    fn names_round_trip_case_insensitively() {
        for g in Group::ALL {
            assert_eq!(Group::from_name(g.name()).expect("own name"), g);
            assert_eq!(Group::from_name(&g.name().to_uppercase()).expect("upper case"), g);
            assert!(g.describe().starts_with(g.name()));
            let json = serde_json::to_string(&g).expect("serialize");
            assert_eq!(json, format!("\"{}\"", g.name()));
        }
        let distinct: std::collections::HashSet<_> = Group::ALL.iter().collect();
        assert_eq!(distinct.len(), 17);
    }

    #[test]
    fn unknown_name_is_unknown_group() {
        for name in ["p5", "", "p3m", "pmmm"] {
            assert!(matches!(Group::from_name(name), Err(Error::UnknownGroup(n)) if n == name));
        }
    }

    #[test]
    fn orders_match_the_tables() {
        let expected = [1, 2, 2, 2, 4, 4, 4, 4, 8, 4, 8, 8, 6, 12, 12, 12, 24];
        for (g, n) in Group::ALL.into_iter().zip(expected) {
            assert_eq!(g.order(), n, "{}", g.name());
            let hexagonal = ["p3", "p3m1", "p31m", "p6", "p6m"].contains(&g.name());
            assert_eq!(g.is_hexagonal(), hexagonal, "{}", g.name());
        }
    }

    #[test]
    fn generic_points_give_order_points_per_cell() {
        for g in Group::ALL {
            let c = cell(g);
            for p in generic(g) {
                assert_eq!(orbit(g, &[p], c.x, c.y, [1, 1]).expect("valid").len(), g.order(), "{}", g.name());
                let repeated = orbit(g, &[p], c.x, c.y, [2, 3]).expect("valid");
                assert_eq!(repeated.len(), 6 * g.order(), "{}", g.name());
            }
            let all = orbit(g, &generic(g), c.x, c.y, [1, 1]).expect("valid");
            assert_eq!(all.len(), 3 * g.order(), "{}", g.name());
        }
    }

    #[test]
    fn origins_give_each_points_element() {
        // Moving the motif by a small `delta` moves point k of the orbit by `linear_k delta`
        // (modulo the cell: a point may wrap), and each linear part is orthogonal.
        for g in Group::ALL {
            let c = cell(g);
            let motif = generic(g);
            let delta = DVec2::new(0.013, -0.007);
            let moved: Vec<DVec2> = motif.iter().map(|&p| p + delta).collect();
            let (a, origins) = orbit_with_origins(g, &motif, c.x, c.y, [2, 1]).expect("valid");
            let (b, again) = orbit_with_origins(g, &moved, c.x, c.y, [2, 1]).expect("valid");
            assert_eq!(origins.len(), a.len(), "{}", g.name());
            for (k, (&(m, l), &(m2, l2))) in origins.iter().zip(&again).enumerate() {
                assert_eq!(m, m2);
                assert!(l.abs_diff_eq(l2, 1e-15));
                assert!((l.transpose() * l).abs_diff_eq(DMat2::IDENTITY, 1e-12), "{}: {l:?}", g.name());
                let d = b[k] - a[k] - l * delta;
                assert!((d - (d / c).round() * c).length() < 1e-12, "{} point {k}: off by {d}", g.name());
            }
            let motif_of: Vec<u32> = origins.iter().map(|o| o.0).collect();
            assert!(motif_of.iter().all(|&m| (m as usize) < motif.len()));
        }
    }

    #[test]
    fn shortest_displacements_are_shortest_modulo_the_lattice() {
        let c = cell(Group::P6);
        // (0.9, 0) is (-0.1, 0) modulo w; (0.45, 0.8) is (-0.05, -0.066) modulo the centring.
        let d = Group::P6.shortest_displacement(DVec2::new(0.9, 0.0), c.x, c.y);
        assert!((d - DVec2::new(-0.1, 0.0)).length() < 1e-12, "{d}");
        let d = Group::P6.shortest_displacement(DVec2::new(0.45, 0.8), c.x, c.y);
        assert!((d - DVec2::new(-0.05, 0.8 - 0.5 * c.y)).length() < 1e-12, "{d}");
        // Without centring only the cell's own translations count.
        let d = Group::P2.shortest_displacement(DVec2::new(0.45, 0.8), 1.0, 1.6);
        assert!(
            (d - DVec2::new(0.45, -0.8)).length() < 1e-12 || (d - DVec2::new(0.45, 0.8)).length() < 1e-12,
            "{d}"
        );
        let d = Group::P2.shortest_displacement(DVec2::new(0.2, -1.5), 1.0, 1.6);
        assert!((d - DVec2::new(0.2, 0.1)).length() < 1e-12, "{d}");
    }

    #[test]
    fn orbits_are_invariant_under_the_group() {
        for g in Group::ALL {
            assert_invariant(g, &generic(g), [1, 1]);
            assert_invariant(g, &generic(g), [2, 3]);
        }
    }

    #[test]
    fn operations_are_isometries() {
        for g in Group::ALL {
            let c = cell(g);
            let points = generic(g);
            let images = |p: DVec2| g.images(p / c).map(move |q| q * c);
            for (i, j) in [(0, 1), (0, 2), (1, 2)] {
                let d = points[i].distance(points[j]);
                for (k, (a, b)) in images(points[i]).zip(images(points[j])).enumerate() {
                    assert!((a.distance(b) - d).abs() < 1e-12, "{} op {k}", g.name());
                }
            }
        }
    }

    #[test]
    fn orbits_are_invariant_under_the_lattice() {
        for g in Group::ALL {
            let c = cell(g);
            let repeat = [2, 2];
            let domain = 2.0 * c;
            let points = orbit(g, &generic(g), c.x, c.y, repeat).expect("valid");
            let mut shifts = vec![DVec2::new(c.x, 0.0), DVec2::new(0.0, c.y)];
            if g.is_hexagonal() || matches!(g, Group::Cm | Group::Cmm) {
                shifts.push(0.5 * c);
            }
            for &p in &points {
                for &s in &shifts {
                    assert!(contains(&points, wrap(p + s, domain), domain), "{}: {p} + {s}", g.name());
                }
            }
        }
    }

    #[test]
    fn output_is_wrapped_and_deterministic() {
        for g in Group::ALL {
            let c = cell(g);
            let motif = generic(g);
            let shifted: Vec<DVec2> = motif.iter().map(|&p| p + c * DVec2::new(3.0, -2.0)).collect();
            let a = orbit(g, &motif, c.x, c.y, [3, 2]).expect("valid");
            assert_eq!(a, orbit(g, &motif, c.x, c.y, [3, 2]).expect("valid"));
            let b = orbit(g, &shifted, c.x, c.y, [3, 2]).expect("valid");
            assert!(a.iter().zip(&b).all(|(p, q)| periodic_distance(*p, *q, 3.0 * c) < 1e-9));
            let one = orbit(g, &motif, c.x, c.y, [1, 1]).expect("valid");
            assert_eq!(one[..], a[..one.len()]);
            assert!((one[0] - motif[0]).length() < 1e-12, "identity first");
            let domain = c * DVec2::new(3.0, 2.0);
            assert!(a.iter().all(|p| p.x >= 0.0 && p.x < domain.x && p.y >= 0.0 && p.y < domain.y));
        }
    }

    #[test]
    fn points_of_one_orbit_are_kept_once() {
        for g in Group::ALL {
            let c = cell(g);
            let single = orbit(g, &generic(g)[..1], c.x, c.y, [1, 1]).expect("valid");
            assert_eq!(orbit(g, &single, c.x, c.y, [1, 1]).expect("valid"), single, "{}", g.name());
        }
        // Just inside the cell on one side and just outside it on the other: one point.
        let near = [DVec2::new(1e-13, 0.3), DVec2::new(-1e-13, 0.3), DVec2::new(1.0 - 1e-13, 0.3)];
        assert_eq!(orbit(Group::P1, &near, 1.0, 1.0, [1, 1]).expect("valid").len(), 1);
    }

    #[test]
    fn special_positions_give_fewer_points() {
        let count = |g: Group, f: [f64; 2]| {
            let c = cell(g);
            orbit(g, &[DVec2::from(f) * c], c.x, c.y, [1, 1]).expect("valid").len()
        };
        assert_eq!(count(Group::P4, [0.5, 0.5]), 1, "p4 4-fold centre");
        assert_eq!(count(Group::P4, [0.5, 0.0]), 2, "p4 2-fold centre");
        assert_eq!(count(Group::P2, [0.5, 0.0]), 1);
        assert_eq!(count(Group::Pm, [0.5, 0.3]), 1, "pm mirror x = w/2");
        assert_eq!(count(Group::Pg, [0.5, 0.3]), 2, "pg has no mirrors");
        assert_eq!(count(Group::Pmg, [0.25, 0.3]), 2, "pmg mirror x = w/4");
        assert_eq!(count(Group::Pmg, [0.3, 0.0]), 4, "pmg glide axis y = 0");
        assert_eq!(count(Group::Cmm, [0.0, 0.0]), 2);
        assert_eq!(count(Group::P4m, [0.3, 0.3]), 4, "p4m diagonal mirror");
        assert_eq!(count(Group::P4g, [0.3, 0.2]), 4, "p4g mirror x + y = 1/2");
        assert_eq!(count(Group::P4g, [0.3, 0.3]), 8, "p4g diagonal x = y is a glide axis");
        assert_eq!(count(Group::P6, [0.0, 0.0]), 2, "p6 6-fold centres");
        assert_eq!(count(Group::P6m, [0.0, 0.0]), 2);
        assert_eq!(count(Group::P3, [0.0, 0.0]), 2);
        // p3m1 mirrors are perpendicular to the lattice translation a = (w, 0); p31m mirrors contain it.
        assert_eq!(count(Group::P3m1, [0.0, 0.137]), 6, "p3m1 vertical mirror");
        assert_eq!(count(Group::P3m1, [0.137, 0.0]), 12, "p3m1 has no horizontal mirror");
        assert_eq!(count(Group::P31m, [0.137, 0.0]), 6, "p31m horizontal mirror");
        assert_eq!(count(Group::P31m, [0.0, 0.137]), 12, "p31m has no vertical mirror");
        assert_eq!(count(Group::P6m, [0.137, 0.0]), 12, "p6m has both");
        assert_eq!(count(Group::P6m, [0.0, 0.137]), 12);
    }

    #[test]
    fn p4g_orbit_on_a_mirror_is_the_snub_square_tiling() {
        // A vertex of 3.3.4.3.4 on the mirror x + y = w/2: x = (sqrt(3) - 1) w / 4; edge w / sqrt(2 + sqrt(3)).
        let x = (SQRT3 - 1.0) / 4.0;
        let edge = 1.0 / (2.0 + SQRT3).sqrt();
        let points = orbit(Group::P4g, &[DVec2::new(x, 0.5 - x)], 1.0, 1.0, [2, 2]).expect("valid");
        assert_eq!(points.len(), 16);
        for &p in &points {
            let mut d: Vec<f64> =
                points.iter().map(|&q| periodic_distance(p, q, DVec2::splat(2.0))).collect();
            d.sort_by(f64::total_cmp);
            assert!(d[1..6].iter().all(|&di| (di - edge).abs() < 1e-12), "{p}: {d:?}");
            assert!(d[6] > 1.2 * edge, "five neighbours only");
        }
    }

    #[test]
    fn bad_cells_are_input_errors() {
        let p = [DVec2::new(0.1, 0.2)];
        let err = orbit(Group::P6m, &p, 1.0, 1.5, [1, 1]).expect_err("wrong aspect");
        assert!(matches!(&err, Error::Input(m) if m.contains("p6m") && m.contains("1.732")), "{err}");
        assert!(orbit(Group::P3, &p, 1.0, SQRT3 * (1.0 + 1e-7), [1, 1]).is_ok());
        let err = orbit(Group::P4g, &p, 1.0, 1.1, [1, 1]).expect_err("not square");
        assert!(matches!(&err, Error::Input(m) if m.contains("p4g") && m.contains("1.1")), "{err}");
        for (w, h) in [(f64::NAN, 1.0), (1.0, f64::INFINITY), (0.0, 1.0), (1.0, -2.0)] {
            assert!(matches!(orbit(Group::P1, &p, w, h, [1, 1]), Err(Error::Input(_))), "{w} x {h}");
        }
    }

    #[test]
    fn bad_motifs_and_repeats_are_input_errors() {
        let nan = [DVec2::new(0.1, 0.2), DVec2::new(f64::NAN, 0.2)];
        let err = orbit(Group::P2, &nan, 1.0, 1.0, [1, 1]).expect_err("NaN");
        assert!(matches!(&err, Error::Input(m) if m.contains("motif point 1")), "{err}");
        assert!(matches!(orbit(Group::P2, &[], 1.0, 1.0, [1, 1]), Err(Error::Input(_))));
        let p = [DVec2::new(0.1, 0.2)];
        for repeat in [[0, 1], [1, 0]] {
            assert!(matches!(orbit(Group::P2, &p, 1.0, 1.0, repeat), Err(Error::Input(_))));
        }
    }

    proptest! {
        #[test]
        fn random_motifs_have_invariant_orbits(
            group in 0..17usize,
            f in prop::collection::vec((0.0..1.0f64, 0.0..1.0f64), 1..4),
            scale in 0.1..10.0f64,
        ) {
            let g = Group::ALL[group];
            let c = cell(g) * scale;
            let motif: Vec<DVec2> = f.iter().map(|&(s, t)| DVec2::new(s, t) * c).collect();
            let points = orbit(g, &motif, c.x, c.y, [1, 2]).expect("valid");
            prop_assert_eq!(points.len(), 2 * motif.len() * g.order());
            let domain = c * DVec2::new(1.0, 2.0);
            for &p in &points {
                for image in g.images(p / c) {
                    prop_assert!(points.iter().any(|&q| periodic_distance(wrap(image * c, domain), q, domain) < 1e-9 * scale));
                }
            }
        }
    }
}
