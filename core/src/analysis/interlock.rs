//! Interlocking analysis: does an assembly lock when a frame of its tiles is held, and if
//! not, how can it move?
//!
//! Rigid-block, first-order (infinitesimal) mobility on the contact faces the generators
//! already know (the faces tagged [`Neighbor::Tile`]), after Wang, Song, Isvoranu and Pauly,
//! "Design and structural optimization of topological interlocking assemblies" (SIGGRAPH Asia
//! 2019). Every free tile gets a twist `(v, ω)`: the velocity `v` of its reference point (the
//! centre of its bounding box) and its angular velocity `ω`. At each contact point `p` of an
//! interface between tiles `A` and `B` with unit normal `n` (out of `A`) the relative normal
//! velocity `n · (u_B(p) - u_A(p))` must be `>= 0` (no penetration). Stacked, these rows form
//! the contact matrix `N`. The assembly is interlocked when `N x >= 0` has only `x = 0`,
//! which fails in one of two ways, both detected:
//!
//! - an **opening** motion separates some contact: the linear program
//!   `max Σ (N x)  s.t.  N x >= 0, -1 <= x <= 1` (fixed tiles at rest) has a positive
//!   optimum. It is solved by a primal-dual interior-point method on the normal equations,
//!   whose matrix `NᵀWN` has the sparsity of the tile adjacency, factorised by QDLDL (AMD
//!   ordering) from the `clarabel` solver crate; `nalgebra` does the dense small algebra;
//! - a **sliding** motion keeps every contact closed: `N x = 0` has a non-zero solution, found
//!   as the near-null space of `NᵀN` by inverse subspace iteration with a sparse `LDLᵀ`
//!   factorisation and a Rayleigh–Ritz rank test. Planar interfaces make this kind common.
//!
//! Contacts are planar polygons: the triangles of one interface that lie in one plane are
//! merged and their convex hull's corners are the contact points (non-penetration is affine
//! along a plane, so the corners imply every point between them). Curved loft interfaces are
//! piecewise planar; each planar piece is its own contact polygon.
//!
//! Caps ([`Neighbor::Bottom`], [`Neighbor::Top`]) and faces whose neighbour falls outside the
//! grid are free surfaces: a loft can lock against in-plane pushes and still slide out of its
//! shell, and the analysis says so rather than assuming a support below.
//!
//! Units: rotations are scaled by the length unit `ℓ`, the largest tile's bounding-box
//! diagonal (`θ = ℓ ω`), so a unit of rotation moves a tile's farthest point by about one unit
//! like a unit of translation; every tolerance below is relative to that scaling.

use clarabel::algebra::CscMatrix;
use clarabel::qdldl::{QDLDLFactorisation, QDLDLSettingsBuilder};
use glam::{DVec2, DVec3};
use nalgebra::{DMatrix, Matrix6, SymmetricEigen};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::geom;
use crate::job::Control;
use crate::tiles::{Assembly, Instance};
use crate::tiles::{Neighbor, Tile};

/// Largest distance (relative to `ℓ`) of a triangle's vertices from a contact polygon's plane
/// for the triangle to join it: far above the rounding of unwrapped coordinates, far below
/// the chord tolerance of a curved loft interface.
pub const PLANE_TOLERANCE: f64 = 1e-9;
/// Largest `1 - cos` of the angle between a triangle's normal and a contact polygon's normal
/// for the triangle to join it (about 1.4e-6 rad).
pub const NORMAL_TOLERANCE: f64 = 1e-12;
/// Smallest contact opening rate (twists are bounded by 1 in scaled units in the linear
/// program, so openings are of order 1) that counts as a witness; the interior-point method
/// stops at residuals of 1e-10.
pub const OPENING_TOLERANCE: f64 = 1e-6;
/// Largest singular value of the contact matrix, relative to the square root of its largest
/// column norm squared (the diagonal of `NᵀN`), that counts as a sliding direction.
pub const NULL_TOLERANCE: f64 = 1e-6;
/// Vectors of the inverse subspace iteration: at most this many sliding modes are counted.
pub const SLIDING_SUBSPACE: usize = 12;
/// Iterations of the inverse subspace iteration (each gains the ratio of the shift to the
/// smallest non-zero eigenvalue, typically below 1e-4).
const INVERSE_ITERATIONS: usize = 6;
/// Shift of `NᵀN` (relative to its largest diagonal entry) that makes it positive definite
/// for the factorisation.
const SHIFT: f64 = 1e-10;
/// A tile whose twist (scaled, witness normalised to a largest component of 1) exceeds this
/// is listed as moving.
const MOVING_TOLERANCE: f64 = 1e-6;
/// Largest normalised cross product of three hull candidates that still counts as collinear.
const COLLINEAR: f64 = 1e-12;

/// Which tiles are held in place.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Fixed {
    /// Every tile of the outer ring of grid cells (`gx` or `gy` first or last).
    Ring,
    /// Every tile that has a face on the outline of the assembly (an interface whose
    /// neighbour falls outside the grid): the outer ring of tiles.
    Boundary,
    /// Tiles by instance name ([`Assembly::instance_name`], e.g. `tile_3_0_2`).
    List(Vec<String>),
}

/// What to analyse.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Options {
    /// The frame of fixed tiles.
    pub fixed: Fixed,
    /// Also test every free tile on its own, its neighbours held ([`Analysis::single`]).
    pub single: bool,
}

impl Default for Options {
    fn default() -> Self {
        Options { fixed: Fixed::Ring, single: true }
    }
}

/// An infinitesimal rigid motion: point `p` of the tile moves with
/// `velocity + angular × (p - reference)`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Twist {
    /// Velocity of the reference point.
    pub velocity: DVec3,
    /// Angular velocity (radians per unit time).
    pub angular: DVec3,
}

/// One tile of a witness motion.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Motion {
    /// Instance name.
    pub tile: String,
    /// The point the velocity refers to: the centre of the tile's bounding box.
    pub reference: DVec3,
    /// Its twist (the witness is scaled so that its largest component, rotations times `ℓ`,
    /// is 1).
    pub twist: Twist,
}

/// A contact that a witness opens.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Opening {
    /// The tile on the side the contact normal leaves.
    pub a: String,
    /// The tile on the other side.
    pub b: String,
    /// Largest separation rate over the contact's points (witness units).
    pub rate: f64,
}

/// How a witness moves.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum WitnessKind {
    /// Some contact opens.
    Opening,
    /// Every contact stays closed; tiles slide along their interfaces.
    Sliding,
}

/// A non-zero admissible motion: proof that the assembly is not interlocked.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Witness {
    /// Opening or sliding.
    pub kind: WitnessKind,
    /// The tiles that move, in instance order.
    pub moving: Vec<Motion>,
    /// The contacts it opens (empty for a sliding witness), in contact order.
    pub opening: Vec<Opening>,
    /// Largest penetration rate of the motion over all contact points (should be ~0; shows
    /// how well the witness satisfies the constraints, witness units).
    pub penetration: f64,
}

/// The single-block test of one free tile: it alone moves, every neighbour held.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TileFreedom {
    /// Instance name.
    pub tile: String,
    /// Reference point of the twists.
    pub reference: DVec3,
    /// An orthonormal basis (in scaled units) of the motions that keep every contact closed.
    pub sliding: Vec<Twist>,
    /// A motion that opens some contact, if any (scaled to a largest component of 1).
    pub opening: Option<Twist>,
}

impl TileFreedom {
    /// Whether the tile can move on its own.
    pub fn is_free(&self) -> bool {
        !self.sliding.is_empty() || self.opening.is_some()
    }
}

/// The verdict and the evidence.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Analysis {
    /// Whether the only admissible motion of the free tiles is zero.
    pub interlocked: bool,
    /// Names of the fixed tiles, in instance order.
    pub fixed: Vec<String>,
    /// Names of the free tiles, in instance order.
    pub free: Vec<String>,
    /// Contact polygons between tiles.
    pub contacts: usize,
    /// Contact points (rows of the contact matrix that involve a free tile).
    pub contact_points: usize,
    /// The length unit `ℓ` rotations are scaled by.
    pub length_unit: f64,
    /// The largest contact opening rate the opening linear program found (0 when no motion
    /// opens a contact).
    pub max_opening: f64,
    /// Independent sliding motions found (at most [`SLIDING_SUBSPACE`]).
    pub sliding_modes: usize,
    /// Smallest singular value of the contact matrix found, relative to its largest column
    /// norm: how far the assembly is from sliding (0 when it slides; small when an interface
    /// is nearly a sliding surface).
    pub sliding_margin: f64,
    /// `sliding_modes` reached [`SLIDING_SUBSPACE`]: there may be more.
    pub sliding_modes_capped: bool,
    /// A motion that proves the assembly is not interlocked: opening if one exists, else
    /// sliding; `None` when interlocked.
    pub witness: Option<Witness>,
    /// The single-block test of every free tile (empty when not asked for).
    pub single: Vec<TileFreedom>,
}

impl Analysis {
    /// The analysis as pretty JSON (the `tessera interlock --report` file).
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("the analysis is plain data and always serialises")
    }

    /// A few lines for a terminal.
    pub fn summary(&self) -> String {
        let mut text = format!(
            "interlocked: {}\nfixed tiles: {}, free tiles: {}, contacts: {} ({} points)\n",
            self.interlocked,
            self.fixed.len(),
            self.free.len(),
            self.contacts,
            self.contact_points
        );
        text.push_str(&format!(
            "largest opening: {:.3e}; sliding modes: {}{} (margin {:.3e})\n",
            self.max_opening,
            self.sliding_modes,
            if self.sliding_modes_capped { " or more" } else { "" },
            self.sliding_margin
        ));
        if let Some(w) = &self.witness {
            let kind = match w.kind {
                WitnessKind::Opening => "opening",
                WitnessKind::Sliding => "sliding",
            };
            text.push_str(&format!(
                "witness ({kind}): {} moving tiles, {} contacts open",
                w.moving.len(),
                w.opening.len()
            ));
            if let Some(m) = w.moving.iter().max_by(|a, b| norm(&a.twist).total_cmp(&norm(&b.twist))) {
                let v = m.twist.velocity;
                let o = m.twist.angular;
                text.push_str(&format!(
                    "; fastest {}: v = ({:.3}, {:.3}, {:.3}), ω = ({:.3}, {:.3}, {:.3})",
                    m.tile, v.x, v.y, v.z, o.x, o.y, o.z
                ));
            }
            text.push('\n');
        }
        if !self.single.is_empty() {
            let free = self.single.iter().filter(|t| t.is_free()).count();
            text.push_str(&format!(
                "single-block test: {free} of {} free tiles can move alone",
                self.single.len()
            ));
        }
        text
    }
}

fn norm(t: &Twist) -> f64 {
    t.velocity.length_squared() + t.angular.length_squared()
}

/// A planar contact polygon of one domain tile, in domain coordinates.
#[derive(Clone, Debug)]
struct Piece {
    id: usize,
    offset: [i32; 3],
    normal: DVec3,
    points: Vec<DVec3>,
}

/// A contact polygon between two placed tiles (`a < b`), normal out of `a`.
#[derive(Clone, Debug)]
struct Contact {
    a: usize,
    b: usize,
    normal: DVec3,
    points: Vec<DVec3>,
}

/// The contact polygons of every tile of `assembly` and the length unit: what
/// [`analyse`] works on.
struct Contacts {
    instances: Vec<Instance>,
    names: Vec<String>,
    references: Vec<DVec3>,
    contacts: Vec<Contact>,
    /// Instances with an interface whose neighbour is outside the grid.
    boundary: Vec<bool>,
    length: f64,
}

/// Analyse whether `assembly` (with its grid) interlocks when the tiles of `options.fixed`
/// are held.
///
/// Errors: [`Error::NoTiles`] for an empty assembly; [`Error::UnknownTile`] for a fixed-list
/// name that is no instance; [`Error::NoFixedTile`] / [`Error::NoFreeTile`] when the frame
/// holds nothing or everything; [`Error::NoContact`] for a tile that touches no other tile;
/// [`Error::Cancelled`]; [`Error::Geometry`] when the solver fails.
///
/// ```
/// use tessera_core::analysis::interlock::{self, Fixed, Options};
/// use tessera_core::job::Control;
/// use tessera_core::{build, Source};
///
/// // Hexagonal lofts lock when the outer ring of a 3 x 3 grid is held (thesis 3.7.2) ...
/// let hqh = build(&Source::preset("hex-quad-hex"), [3, 3], Control::default())?.assembly;
/// let options = Options { fixed: Fixed::Ring, single: false };
/// let lock = interlock::analyse(&hqh, &options, Control::default())?;
/// assert!(lock.interlocked && lock.witness.is_none());
/// assert_eq!(lock.fixed.len() + lock.free.len(), hqh.instances().len());
/// // ... the scutoid's free tiles can move: the analysis shows how.
/// let scutoid = build(&Source::preset("scutoid"), [3, 3], Control::default())?.assembly;
/// let free = interlock::analyse(&scutoid, &options, Control::default())?;
/// assert!(!free.interlocked && free.witness.is_some_and(|w| !w.moving.is_empty()));
/// # Ok::<(), tessera_core::Error>(())
/// ```
pub fn analyse(assembly: &Assembly, options: &Options, control: Control) -> Result<Analysis> {
    let step = |fraction: f64| control.checkpoint(fraction);
    step(0.0)?;
    let all = contacts(assembly)?;
    let count = all.instances.len();
    let fixed = fixed_set(assembly, &all, &options.fixed)?;

    let free_tiles: Vec<usize> = (0..count).filter(|&i| !fixed[i]).collect();
    if free_tiles.is_empty() {
        return Err(Error::NoFreeTile(format!("all {count} tiles are fixed ({})", describe(&options.fixed))));
    }
    if free_tiles.len() == count {
        return Err(Error::NoFixedTile(format!(
            "{} selects none of the {count} tiles",
            describe(&options.fixed)
        )));
    }
    let mut touched = vec![false; count];
    for c in &all.contacts {
        touched[c.a] = true;
        touched[c.b] = true;
    }
    if let Some(i) = touched.iter().position(|t| !t) {
        return Err(Error::NoContact { tile: all.names[i].clone() });
    }
    let mut column = vec![usize::MAX; count];
    for (k, &i) in free_tiles.iter().enumerate() {
        column[i] = k;
    }
    step(0.1)?;

    let system = System::build(&all, &column);
    let unknowns = 6 * free_tiles.len();
    let (modes, null, margin) = sliding_modes(&system.rows, unknowns)?;
    step(0.5)?;
    // A rigid motion that no contact row sees (e.g. a cluster of tiles touching no fixed
    // tile) makes the LP's normal equations singular; such an assembly already has a
    // sliding witness, so the LP failing there does not hide a verdict.
    let (lp_x, max_opening) = match opening_lp(&system.rows, unknowns) {
        Ok(lp) => lp,
        Err(Error::Geometry(_)) if modes > 0 => (vec![0.0; unknowns], 0.0),
        Err(e) => return Err(e),
    };
    step(0.8)?;

    let witness = if max_opening > OPENING_TOLERANCE {
        Some(witness(&all, &system, &free_tiles, &lp_x, WitnessKind::Opening))
    } else {
        null.map(|x| witness(&all, &system, &free_tiles, &x, WitnessKind::Sliding))
    };
    let single = if options.single { single_block_tests(&all, &free_tiles)? } else { Vec::new() };
    step(1.0)?;

    Ok(Analysis {
        interlocked: witness.is_none(),
        fixed: (0..count).filter(|&i| fixed[i]).map(|i| all.names[i].clone()).collect(),
        free: free_tiles.iter().map(|&i| all.names[i].clone()).collect(),
        contacts: all.contacts.len(),
        contact_points: system.rows.len(),
        length_unit: all.length,
        max_opening: if max_opening > OPENING_TOLERANCE { max_opening } else { 0.0 },
        sliding_modes: modes,
        sliding_margin: margin,
        sliding_modes_capped: modes == SLIDING_SUBSPACE && unknowns > SLIDING_SUBSPACE,
        witness,
        single,
    })
}

fn describe(fixed: &Fixed) -> String {
    match fixed {
        Fixed::Ring => "the outer ring of grid cells".into(),
        Fixed::Boundary => "the tiles on the outline".into(),
        Fixed::List(names) => format!("the list of {} names", names.len()),
    }
}

/// The contact polygons of one domain tile: its interface triangles grouped by neighbour and
/// plane, each group reduced to the corners of its convex hull.
fn pieces(tile: &Tile, length: f64) -> Vec<Piece> {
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
fn hull_in_plane(points: &[DVec3], normal: DVec3, length: f64) -> Vec<DVec3> {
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
fn contacts(assembly: &Assembly) -> Result<Contacts> {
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

/// Which instances are fixed.
fn fixed_set(assembly: &Assembly, all: &Contacts, fixed: &Fixed) -> Result<Vec<bool>> {
    let [nx, ny] = assembly.grid;
    Ok(match fixed {
        Fixed::Ring => all
            .instances
            .iter()
            .map(|i| i.cell[0] == 0 || i.cell[1] == 0 || i.cell[0] + 1 == nx || i.cell[1] + 1 == ny)
            .collect(),
        Fixed::Boundary => all.boundary.clone(),
        Fixed::List(names) => {
            let mut out = vec![false; all.instances.len()];
            for name in names {
                let Some(i) = all.names.iter().position(|n| n == name) else {
                    return Err(Error::UnknownTile {
                        name: name.clone(),
                        example: all.names.first().cloned().unwrap_or_default(),
                        count: all.names.len(),
                    });
                };
                out[i] = true;
            }
            out
        }
    })
}

/// One row of the contact matrix: one or two tiles' six coefficients (stored inline: the
/// solvers sweep hundreds of thousands of rows per iteration).
#[derive(Clone, Debug)]
struct Row {
    contact: usize,
    items: [(usize, [f64; 6]); 2],
    count: usize,
}

impl Row {
    fn new(contact: usize, entries: &[(usize, [f64; 6])]) -> Row {
        let mut items = [(0, [0.0; 6]); 2];
        items[..entries.len()].copy_from_slice(entries);
        Row { contact, items, count: entries.len() }
    }

    /// The free tiles (column blocks) of the row and their coefficients.
    fn entries(&self) -> &[(usize, [f64; 6])] {
        &self.items[..self.count]
    }
}

/// The rows of the contact matrix that involve a free tile.
struct System {
    rows: Vec<Row>,
}

impl System {
    /// Rows for every contact point; `column[i]` is the free index of instance `i` (or
    /// `usize::MAX` when fixed). Coefficients act on `(v, θ = ℓ ω)`.
    fn build(all: &Contacts, column: &[usize]) -> System {
        let mut rows = Vec::new();
        for (k, c) in all.contacts.iter().enumerate() {
            if column[c.a] == usize::MAX && column[c.b] == usize::MAX {
                continue;
            }
            for &p in &c.points {
                let mut entries: Vec<(usize, [f64; 6])> = Vec::with_capacity(2);
                for (tile, sign) in [(c.a, -1.0), (c.b, 1.0)] {
                    if column[tile] != usize::MAX {
                        entries.push((
                            column[tile],
                            coefficients(p, c.normal, all.references[tile], all.length, sign),
                        ));
                    }
                }
                rows.push(Row::new(k, &entries));
            }
        }
        System { rows }
    }
}

/// `sign * n · (v + ω × (p - c))` as coefficients of `(v, θ)` with `θ = ℓ ω`.
fn coefficients(p: DVec3, n: DVec3, c: DVec3, length: f64, sign: f64) -> [f64; 6] {
    let arm = ((p - c) / length).cross(n);
    [sign * n.x, sign * n.y, sign * n.z, sign * arm.x, sign * arm.y, sign * arm.z]
}

fn row_times(row: &Row, x: &[f64]) -> f64 {
    row.entries().iter().map(|(col, coef)| (0..6).map(|d| coef[d] * x[6 * col + d]).sum::<f64>()).sum()
}

/// The pattern of `NᵀWN + D` (upper triangle, 6x6 blocks per pair of touching free tiles) and
/// where each row's products land in it.
struct Normal {
    n: usize,
    colptr: Vec<usize>,
    rowval: Vec<usize>,
    /// For each column block `J`, the blocks `I <= J` it couples to, ascending (`J` last).
    blocks: Vec<Vec<usize>>,
    /// For each row with two tiles, the slot of the smaller tile in the larger one's list.
    slot: Vec<usize>,
}

impl Normal {
    fn new(rows: &[Row], tiles: usize) -> Normal {
        let mut blocks: Vec<Vec<usize>> = (0..tiles).map(|j| vec![j]).collect();
        for row in rows {
            if let [(i, _), (j, _)] = *row.entries() {
                let (i, j) = (i.min(j), i.max(j));
                blocks[j].push(i);
            }
        }
        for list in &mut blocks {
            list.sort_unstable();
            list.dedup();
        }
        let n = 6 * tiles;
        let mut colptr = Vec::with_capacity(n + 1);
        let mut rowval = Vec::new();
        colptr.push(0);
        for (j, list) in blocks.iter().enumerate() {
            for dj in 0..6 {
                for &i in &list[..list.len() - 1] {
                    rowval.extend(6 * i..6 * i + 6);
                }
                rowval.extend(6 * j..=6 * j + dj);
                colptr.push(rowval.len());
            }
        }
        let slot = rows
            .iter()
            .map(|row| match *row.entries() {
                [(i, _), (j, _)] => {
                    let (i, j) = (i.min(j), i.max(j));
                    blocks[j].binary_search(&i).expect("every coupled pair was listed")
                }
                _ => usize::MAX,
            })
            .collect();
        Normal { n, colptr, rowval, blocks, slot }
    }

    fn index(&self, i: usize, di: usize, j: usize, dj: usize, slot: usize) -> usize {
        debug_assert!(i < j || di <= dj);
        self.colptr[6 * j + dj] + 6 * slot + di
    }

    /// The values of `Σ_r w_r r rᵀ + diag(d)`.
    fn values(&self, rows: &[Row], w: &[f64], d: &[f64]) -> Vec<f64> {
        let mut nz = vec![0.0; self.rowval.len()];
        for (r, row) in rows.iter().enumerate() {
            let wr = w[r];
            for (i, ci) in row.entries() {
                let diag = self.blocks[*i].len() - 1;
                for dj in 0..6 {
                    for di in 0..=dj {
                        nz[self.index(*i, di, *i, dj, diag)] += wr * ci[di] * ci[dj];
                    }
                }
            }
            if let [(a, ca), (b, cb)] = row.entries() {
                let ((i, ci), (j, cj)) = if a < b { ((*a, ca), (*b, cb)) } else { ((*b, cb), (*a, ca)) };
                for dj in 0..6 {
                    for di in 0..6 {
                        nz[self.index(i, di, j, dj, self.slot[r])] += wr * ci[di] * cj[dj];
                    }
                }
            }
        }
        for (k, dk) in d.iter().enumerate() {
            let (j, dj) = (k / 6, k % 6);
            nz[self.index(j, dj, j, dj, self.blocks[j].len() - 1)] += dk;
        }
        nz
    }

    fn matrix(&self, nz: Vec<f64>) -> CscMatrix<f64> {
        CscMatrix::new(self.n, self.n, self.colptr.clone(), self.rowval.clone(), nz)
    }
}

/// Solves with `Σ_r w_r r rᵀ + diag(d)`: sparse `LDLᵀ` (AMD ordering, symbolic analysis once)
/// for the assembly, dense Cholesky for one tile.
enum NormalSolver<'a> {
    Sparse { pattern: Normal, ldl: Option<Box<QDLDLFactorisation<f64>>>, rows: &'a [Row] },
    Dense { matrix: Option<nalgebra::Cholesky<f64, nalgebra::Dyn>>, rows: &'a [Row], n: usize },
}

impl<'a> NormalSolver<'a> {
    fn new(rows: &'a [Row], n: usize) -> NormalSolver<'a> {
        if n <= 6 {
            NormalSolver::Dense { matrix: None, rows, n }
        } else {
            NormalSolver::Sparse { pattern: Normal::new(rows, n / 6), ldl: None, rows }
        }
    }

    fn factor(&mut self, w: &[f64], d: &[f64]) -> Result<()> {
        match self {
            NormalSolver::Sparse { pattern, ldl, rows } => {
                let nz = pattern.values(rows, w, d);
                match ldl {
                    Some(f) => {
                        let all: Vec<usize> = (0..nz.len()).collect();
                        f.update_values(&all, &nz);
                        f.refactor()
                            .map_err(|e| Error::Geometry(format!("interlocking: refactorising: {e}")))?;
                    }
                    None => {
                        let settings = QDLDLSettingsBuilder::default()
                            .regularize_enable(false)
                            .build()
                            .map_err(|e| Error::Geometry(format!("interlocking: LDL settings: {e}")))?;
                        let n = pattern.n;
                        let factor =
                            QDLDLFactorisation::new(&pattern.matrix(nz), Some(settings)).map_err(|e| {
                                Error::Geometry(format!("interlocking: factorising {n} unknowns: {e}"))
                            })?;
                        *ldl = Some(Box::new(factor));
                    }
                }
                Ok(())
            }
            NormalSolver::Dense { matrix, rows, n } => {
                let mut m = DMatrix::<f64>::from_diagonal(&nalgebra::DVector::from_column_slice(d));
                for (row, wr) in rows.iter().zip(w) {
                    for (col, c) in row.entries() {
                        for a in 0..6 {
                            for b in 0..6 {
                                m[(6 * col + a, 6 * col + b)] += wr * c[a] * c[b];
                            }
                        }
                    }
                }
                debug_assert_eq!(m.nrows(), *n);
                // Near the optimum the weights span many decades; a shift of the order of
                // the rounding keeps the factorisation positive.
                let top = (0..*n).map(|k| m[(k, k)]).fold(0.0, f64::max);
                for shift in [0.0, 1e-14, 1e-12, 1e-10] {
                    let mut shifted = m.clone();
                    for k in 0..*n {
                        shifted[(k, k)] += shift * top;
                    }
                    if let Some(c) = shifted.cholesky() {
                        *matrix = Some(c);
                        return Ok(());
                    }
                }
                Err(Error::Geometry("interlocking: the single-block normal matrix is not positive".into()))
            }
        }
    }

    fn solve(&mut self, b: &mut [f64]) {
        match self {
            NormalSolver::Sparse { ldl, .. } => ldl.as_mut().expect("factorised before solving").solve(b),
            NormalSolver::Dense { matrix, .. } => {
                let x = matrix
                    .as_ref()
                    .expect("factorised before solving")
                    .solve(&nalgebra::DVector::from_column_slice(b));
                b.copy_from_slice(x.as_slice());
            }
        }
    }
}

/// Rows per work item of the parallel products: fixed, so that sums are taken in the same
/// order whatever the thread count (determinism).
const CHUNK: usize = 4096;

/// `N x` for the rows.
fn times(rows: &[Row], x: &[f64]) -> Vec<f64> {
    rows.par_iter().map(|r| row_times(r, x)).collect()
}

/// `Nᵀ y` for the rows: partial sums per fixed chunk of rows, added in chunk order.
fn transpose_times(rows: &[Row], y: &[f64], n: usize) -> Vec<f64> {
    let partial = |(rows, y): (&[Row], &[f64])| {
        let mut out = vec![0.0; n];
        for (row, &yr) in rows.iter().zip(y) {
            for (col, coef) in row.entries() {
                for d in 0..6 {
                    out[6 * col + d] += coef[d] * yr;
                }
            }
        }
        out
    };
    let parts: Vec<Vec<f64>> = rows.par_chunks(CHUNK).zip(y.par_chunks(CHUNK)).map(partial).collect();
    let mut out = vec![0.0; n];
    for part in parts {
        for (o, p) in out.iter_mut().zip(part) {
            *o += p;
        }
    }
    out
}

/// Longest step `α <= 1` keeping `v + α dv >= 0`.
fn step_to_boundary(v: &[f64], dv: &[f64]) -> f64 {
    v.iter().zip(dv).filter(|(_, d)| **d < 0.0).fold(1.0, |a, (x, d)| a.min(-x / d))
}

/// Iterations of the interior-point method before it gives up.
const IPM_ITERATIONS: usize = 80;
/// Relative residual and gap at which the interior-point method stops.
const IPM_TOLERANCE: f64 = 1e-10;

/// The opening linear program `max Σ (N x)  s.t.  N x >= 0, -1 <= x <= 1`, by a primal-dual
/// interior-point method (Mehrotra predictor-corrector) on the normal equations: each step
/// solves with `NᵀWN + D`, which has the sparsity of the tile adjacency (6x6 blocks), so the
/// cost grows with the number of tiles, not of contact points. Returns the twist and the
/// largest opening `max (N x)`.
fn opening_lp(rows: &[Row], n: usize) -> Result<(Vec<f64>, f64)> {
    let m = rows.len();
    if m == 0 {
        return Ok((vec![0.0; n], 0.0));
    }
    // min qᵀx  s.t.  G x + s = h, s >= 0, with G = [-N; I; -I], h = [0; 1; 1].
    let q: Vec<f64> = transpose_times(rows, &vec![-1.0; m], n);
    let total = m + 2 * n;
    let g = |x: &[f64]| -> Vec<f64> {
        let nx = times(rows, x);
        nx.iter().map(|v| -v).chain(x.iter().copied()).chain(x.iter().map(|v| -v)).collect()
    };
    let gt = |y: &[f64]| -> Vec<f64> {
        let neg: Vec<f64> = y[..m].iter().map(|v| -v).collect();
        let mut out = transpose_times(rows, &neg, n);
        for k in 0..n {
            out[k] += y[m + k] - y[m + n + k];
        }
        out
    };
    let h: Vec<f64> = std::iter::repeat_n(0.0, m).chain(std::iter::repeat_n(1.0, 2 * n)).collect();
    let mut x = vec![0.0; n];
    let mut s: Vec<f64> = h.iter().map(|v| v.max(1.0)).collect();
    let mut z = vec![1.0; total];
    let mut solver = NormalSolver::new(rows, n);
    let q_norm = q.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
    let mut converged = false;
    for _ in 0..IPM_ITERATIONS {
        let gx = g(&x);
        let r_p: Vec<f64> = (0..total).map(|i| gx[i] + s[i] - h[i]).collect();
        let gtz = gt(&z);
        let r_d: Vec<f64> = (0..n).map(|k| q[k] + gtz[k]).collect();
        let mu = s.iter().zip(&z).map(|(a, b)| a * b).sum::<f64>() / total as f64;
        let primal: f64 = q.iter().zip(&x).map(|(a, b)| a * b).sum();
        let dual: f64 = -h.iter().zip(&z).map(|(a, b)| a * b).sum::<f64>();
        let rp = r_p.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
        let rd = r_d.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
        if rp <= IPM_TOLERANCE
            && rd <= IPM_TOLERANCE * (1.0 + q_norm)
            && (primal - dual).abs() <= IPM_TOLERANCE * (1.0 + primal.abs()) * n as f64
        {
            converged = true;
            break;
        }
        let w: Vec<f64> = (0..total).map(|i| z[i] / s[i]).collect();
        let d: Vec<f64> = (0..n).map(|k| w[m + k] + w[m + n + k]).collect();
        solver.factor(&w[..m], &d)?;
        // One Newton direction for the complementarity target `r_c`.
        let mut direction = |r_c: &[f64]| -> (Vec<f64>, Vec<f64>, Vec<f64>) {
            let y: Vec<f64> = (0..total).map(|i| (r_c[i] - z[i] * r_p[i]) / s[i]).collect();
            let gty = gt(&y);
            let mut dx: Vec<f64> = (0..n).map(|k| -r_d[k] + gty[k]).collect();
            solver.solve(&mut dx);
            let gdx = g(&dx);
            let ds: Vec<f64> = (0..total).map(|i| -r_p[i] - gdx[i]).collect();
            let dz: Vec<f64> = (0..total).map(|i| (-r_c[i] - z[i] * ds[i]) / s[i]).collect();
            (dx, ds, dz)
        };
        let r_c: Vec<f64> = (0..total).map(|i| s[i] * z[i]).collect();
        let (_, ds, dz) = direction(&r_c);
        let alpha = step_to_boundary(&s, &ds).min(step_to_boundary(&z, &dz));
        let mu_aff =
            (0..total).map(|i| (s[i] + alpha * ds[i]) * (z[i] + alpha * dz[i])).sum::<f64>() / total as f64;
        let sigma = (mu_aff / mu).powi(3).min(1.0);
        let r_c: Vec<f64> = (0..total).map(|i| s[i] * z[i] + ds[i] * dz[i] - sigma * mu).collect();
        let (dx, ds, dz) = direction(&r_c);
        let alpha = (0.99 * step_to_boundary(&s, &ds).min(step_to_boundary(&z, &dz))).min(1.0);
        for k in 0..n {
            x[k] += alpha * dx[k];
        }
        for i in 0..total {
            s[i] += alpha * ds[i];
            z[i] += alpha * dz[i];
        }
    }
    if !converged {
        return Err(Error::Geometry(format!(
            "interlocking: the opening LP ({m} contact points, {n} unknowns) did not converge in {IPM_ITERATIONS} iterations"
        )));
    }
    let largest = rows.iter().map(|r| row_times(r, &x)).fold(0.0, f64::max);
    Ok((x, largest))
}

/// The near-null space of `N` through `K = NᵀN`: the number of sliding modes found, the one
/// with the smallest residual, and the smallest singular value of `N` found (relative to the
/// square root of the largest diagonal entry of `K`).
fn sliding_modes(rows: &[Row], unknowns: usize) -> Result<(usize, Option<Vec<f64>>, f64)> {
    let mut diagonal = vec![0.0; unknowns];
    for row in rows {
        for (col, coef) in row.entries() {
            for d in 0..6 {
                diagonal[6 * col + d] += coef[d] * coef[d];
            }
        }
    }
    let scale = diagonal.iter().copied().fold(0.0, f64::max);
    if scale == 0.0 {
        let mut x = vec![0.0; unknowns];
        x[0] = 1.0;
        return Ok((SLIDING_SUBSPACE.min(unknowns), Some(x), 0.0));
    }
    let mut solver = NormalSolver::new(rows, unknowns);
    solver.factor(&vec![1.0; rows.len()], &vec![SHIFT * scale; unknowns])?;

    let width = SLIDING_SUBSPACE.min(unknowns);
    let mut state = 0x9E37_79B9_7F4A_7C15_u64;
    let mut basis = DMatrix::<f64>::from_fn(unknowns, width, |_, _| {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    });
    for _ in 0..INVERSE_ITERATIONS {
        for c in 0..width {
            let mut col: Vec<f64> = basis.column(c).iter().copied().collect();
            solver.solve(&mut col);
            basis.set_column(c, &nalgebra::DVector::from_vec(col));
        }
        basis = basis.qr().q();
    }
    // Rayleigh–Ritz on the unshifted K = NᵀN.
    let mut kv = DMatrix::<f64>::zeros(unknowns, width);
    for c in 0..width {
        let v: Vec<f64> = basis.column(c).iter().copied().collect();
        let k = transpose_times(rows, &times(rows, &v), unknowns);
        kv.set_column(c, &nalgebra::DVector::from_vec(k));
    }
    let h = basis.transpose() * &kv;
    let h = (&h + h.transpose()) * 0.5;
    let eigen = SymmetricEigen::new(h);
    let threshold = NULL_TOLERANCE * NULL_TOLERANCE * scale;
    let mut order: Vec<usize> = (0..width).collect();
    order.sort_by(|&a, &b| eigen.eigenvalues[a].total_cmp(&eigen.eigenvalues[b]));
    let smallest = (eigen.eigenvalues[order[0]].max(0.0) / scale).sqrt();
    let modes = order.iter().filter(|&&i| eigen.eigenvalues[i] <= threshold).count();
    if modes == 0 {
        return Ok((0, None, smallest));
    }
    let y = eigen.eigenvectors.column(order[0]);
    let x: Vec<f64> = (&basis * y).iter().copied().collect();
    Ok((modes, Some(x), smallest))
}

/// The witness of twist `x` (scaled units, free tiles in `free` order).
fn witness(all: &Contacts, system: &System, free: &[usize], x: &[f64], kind: WitnessKind) -> Witness {
    let largest = x.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    // Sign: the component of largest magnitude (first on ties) is positive.
    // An opening witness keeps its sign (its reverse penetrates); a sliding one may flip.
    let lead = match kind {
        WitnessKind::Opening => 1.0,
        WitnessKind::Sliding => x.iter().position(|v| v.abs() == largest).map_or(1.0, |i| x[i].signum()),
    };
    let scale = if largest > 0.0 { lead / largest } else { 0.0 };
    let x: Vec<f64> = x.iter().map(|v| v * scale).collect();
    let moving = free
        .iter()
        .enumerate()
        .filter(|(k, _)| x[6 * k..6 * k + 6].iter().any(|v| v.abs() > MOVING_TOLERANCE))
        .map(|(k, &i)| Motion {
            tile: all.names[i].clone(),
            reference: all.references[i],
            twist: twist(&x[6 * k..6 * k + 6], all.length),
        })
        .collect();
    let mut rate = vec![0.0_f64; all.contacts.len()];
    let mut penetration = 0.0_f64;
    for row in &system.rows {
        let g = row_times(row, &x);
        rate[row.contact] = rate[row.contact].max(g);
        penetration = penetration.max(-g);
    }
    let opening = match kind {
        WitnessKind::Sliding => Vec::new(),
        WitnessKind::Opening => rate
            .iter()
            .enumerate()
            .filter(|(_, &r)| r > OPENING_TOLERANCE)
            .map(|(k, &r)| Opening {
                a: all.names[all.contacts[k].a].clone(),
                b: all.names[all.contacts[k].b].clone(),
                rate: r,
            })
            .collect(),
    };
    Witness { kind, moving, opening, penetration }
}

/// A twist from six scaled components `(v, θ)`.
fn twist(x: &[f64], length: f64) -> Twist {
    Twist { velocity: DVec3::new(x[0], x[1], x[2]), angular: DVec3::new(x[3], x[4], x[5]) / length }
}

/// Every free tile alone, all its neighbours held: sliding basis and an opening motion.
fn single_block_tests(all: &Contacts, free: &[usize]) -> Result<Vec<TileFreedom>> {
    let mut of_tile: Vec<Vec<usize>> = vec![Vec::new(); all.instances.len()];
    for (k, c) in all.contacts.iter().enumerate() {
        of_tile[c.a].push(k);
        of_tile[c.b].push(k);
    }
    free.par_iter()
        .map(|&i| {
            let mut rows = Vec::new();
            for &k in &of_tile[i] {
                let c = &all.contacts[k];
                let sign = if c.a == i { -1.0 } else { 1.0 };
                for &p in &c.points {
                    let coef = coefficients(p, c.normal, all.references[i], all.length, sign);
                    rows.push(Row::new(k, &[(0, coef)]));
                }
            }
            let mut ntn = Matrix6::<f64>::zeros();
            for row in &rows {
                let r = nalgebra::Vector6::from_column_slice(&row.entries()[0].1);
                ntn += r * r.transpose();
            }
            let scale = (0..6).map(|d| ntn[(d, d)]).fold(0.0, f64::max);
            let eigen = SymmetricEigen::new(ntn);
            let mut order: Vec<usize> = (0..6).collect();
            order.sort_by(|&a, &b| eigen.eigenvalues[a].total_cmp(&eigen.eigenvalues[b]));
            let sliding = order
                .iter()
                .filter(|&&d| eigen.eigenvalues[d] <= NULL_TOLERANCE * NULL_TOLERANCE * scale)
                .map(|&d| {
                    let mut v: Vec<f64> = eigen.eigenvectors.column(d).iter().copied().collect();
                    let lead = v.iter().fold(0.0_f64, |m, x| if x.abs() > m.abs() { *x } else { m });
                    if lead < 0.0 {
                        v.iter_mut().for_each(|x| *x = -*x);
                    }
                    twist(&v, all.length)
                })
                .collect();
            let (x, largest) = opening_lp(&rows, 6)?;
            let opening = (largest > OPENING_TOLERANCE).then(|| {
                let top = x.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
                let v: Vec<f64> = x.iter().map(|v| v / top).collect();
                twist(&v, all.length)
            });
            Ok(TileFreedom { tile: all.names[i].clone(), reference: all.references[i], sliding, opening })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The same LP through clarabel's own interior-point solver (full KKT system).
    fn reference_lp(rows: &[Row], n: usize) -> f64 {
        use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT};
        let m = rows.len();
        let (mut ri, mut ci, mut vi) = (Vec::new(), Vec::new(), Vec::new());
        let mut q = vec![0.0; n];
        for (r, row) in rows.iter().enumerate() {
            for (col, coef) in row.entries() {
                for (d, &v) in coef.iter().enumerate() {
                    ri.push(r);
                    ci.push(6 * col + d);
                    vi.push(-v);
                    q[6 * col + d] -= v;
                }
            }
        }
        for j in 0..n {
            ri.extend([m + j, m + n + j]);
            ci.extend([j, j]);
            vi.extend([1.0, -1.0]);
        }
        let a = CscMatrix::new_from_triplets(m + 2 * n, n, ri, ci, vi);
        let b: Vec<f64> = std::iter::repeat_n(0.0, m).chain(std::iter::repeat_n(1.0, 2 * n)).collect();
        let p = CscMatrix::<f64>::zeros((n, n));
        let settings = DefaultSettingsBuilder::default().verbose(false).build().expect("settings");
        let mut solver =
            DefaultSolver::new(&p, &q, &a, &b, &[NonnegativeConeT(m + 2 * n)], settings).expect("problem");
        solver.solve();
        -solver.solution.obj_val
    }

    #[test]
    fn the_interior_point_method_agrees_with_clarabel() {
        let mut state = 0x2545_F491_4F6C_DD1D_u64;
        let mut random = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        for (tiles, m) in [(1, 3), (1, 7), (1, 20), (2, 5), (2, 14), (3, 40), (4, 90)] {
            let n = 6 * tiles;
            let rows: Vec<Row> = (0..m)
                .map(|k| {
                    let a = k % tiles;
                    let coef = |r: &mut dyn FnMut() -> f64| [r(), r(), r(), r(), r(), r()];
                    let ca = coef(&mut random);
                    if tiles > 1 && k % 3 != 0 {
                        let cb = coef(&mut random);
                        Row::new(k, &[(a, ca), ((a + 1) % tiles, cb)])
                    } else {
                        Row::new(k, &[(a, ca)])
                    }
                })
                .collect();
            let (x, _) = opening_lp(&rows, n).expect("ipm");
            let ours: f64 = rows.iter().map(|r| row_times(r, &x)).sum();
            let theirs = reference_lp(&rows, n);
            assert!(
                (ours - theirs).abs() <= 1e-6 * (1.0 + theirs.abs()),
                "{tiles} tiles, {m} rows: {ours} vs {theirs}"
            );
            assert!(x.iter().all(|v| v.abs() <= 1.0 + 1e-9));
            assert!(rows.iter().all(|r| row_times(r, &x) >= -1e-8));
        }
    }

    #[test]
    fn hull_drops_interior_and_collinear_points() {
        let n = DVec3::Z;
        let points = [
            DVec3::new(0.0, 0.0, 1.0),
            DVec3::new(1.0, 0.0, 1.0),
            DVec3::new(0.5, 0.0, 1.0),
            DVec3::new(1.0, 1.0, 1.0),
            DVec3::new(0.0, 1.0, 1.0),
            DVec3::new(0.4, 0.6, 1.0),
        ];
        let hull = hull_in_plane(&points, n, 1.0);
        assert_eq!(hull.len(), 4, "{hull:?}");
        assert!(!hull.contains(&points[2]) && !hull.contains(&points[5]));
    }

    #[test]
    fn coefficients_give_the_normal_velocity_of_a_rotating_point() {
        // Point (1, 0, 0) of a tile spinning about z at 2 rad/s moves with (0, 2, 0).
        let c = coefficients(DVec3::X, DVec3::Y, DVec3::ZERO, 4.0, 1.0);
        let x = [0.0, 0.0, 0.0, 0.0, 0.0, 2.0 * 4.0];
        let g: f64 = c.iter().zip(x).map(|(a, b)| a * b).sum();
        assert!((g - 2.0).abs() < 1e-12, "{g}");
    }
}
