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

mod opening;
mod sliding;
mod system;

use glam::DVec3;
use nalgebra::{Matrix6, SymmetricEigen};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::blocks::Blocks;
pub use super::blocks::{NORMAL_TOLERANCE, PLANE_TOLERANCE};
use crate::error::{Error, Result};
use crate::job::Control;
use crate::tiles::Assembly;
use opening::opening_lp;
use sliding::sliding_modes;
pub use sliding::{NULL_TOLERANCE, SLIDING_SUBSPACE};
use system::{coefficients, row_times, Row, System};

/// Smallest contact opening rate (twists are bounded by 1 in scaled units in the linear
/// program, so openings are of order 1) that counts as a witness; the interior-point method
/// stops at residuals of 1e-10.
pub const OPENING_TOLERANCE: f64 = 1e-6;
/// A tile whose twist (scaled, witness normalised to a largest component of 1) exceeds this
/// is listed as moving.
const MOVING_TOLERANCE: f64 = 1e-6;

/// Which tiles are held in place.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Fixed {
    /// Every tile of the outer ring of grid cells (`gx` or `gy` first or last).
    Ring,
    /// Every tile that has a face on the outline of the assembly (an interface whose
    /// neighbour falls outside the grid): the outer ring of tiles. For blocks that do not
    /// tile (no interface crosses the outline, e.g. abeille-flat's vault): the blocks that
    /// reach the assembly's outer bounds in x or y, its frame.
    Boundary,
    /// Tiles by instance name ([`Assembly::instance_name`], e.g. `tile_3_0_2`).
    List(Vec<String>),
    /// The tiles the assembly stands on: those whose faces on the outline reach its lowest
    /// level (within [`RIM_REACH`] of the largest block's diagonal). A dome's or a vault's
    /// springing; the whole outline of a flat slab.
    Rim,
}

/// How close to the lowest point of the outline a [`Fixed::Rim`] tile's outline reaches,
/// relative to the largest block's diagonal.
pub const RIM_REACH: f64 = 1e-3;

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
    control.checkpoint(0.0)?;
    analyse_blocks(&Blocks::from_assembly(assembly)?, options, control)
}

/// [`analyse`] on any blocks: a generated assembly's or a user's meshes
/// ([`Blocks::from_obj`]). `Fixed::Ring` and `Fixed::Boundary` need a grid: for meshes, name
/// the fixed blocks.
pub fn analyse_blocks(all: &Blocks, options: &Options, control: Control) -> Result<Analysis> {
    let step = |fraction: f64| control.checkpoint(fraction);
    step(0.0)?;
    let count = all.names.len();
    let fixed = fixed_set(all, &options.fixed)?;

    let free_tiles: Vec<usize> = (0..count).filter(|&i| !fixed[i]).collect();
    if free_tiles.is_empty() {
        return Err(Error::NoFreeTile(format!(
            "all {count} tiles are fixed ({}){}",
            describe(&options.fixed),
            hint_all_fixed(&options.fixed, all)
        )));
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

    let system = System::build(all, &column);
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
        Some(witness(all, &system, &free_tiles, &lp_x, WitnessKind::Opening))
    } else {
        null.map(|x| witness(all, &system, &free_tiles, &x, WitnessKind::Sliding))
    };
    let single = if options.single { single_block_tests(all, &free_tiles)? } else { Vec::new() };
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

/// What to do when a frame holds every tile: a grid frame of a small grid holds all of it.
pub(crate) fn hint_all_fixed(fixed: &Fixed, blocks: &Blocks) -> &'static str {
    match (fixed, blocks.cells.as_ref().map(|(_, grid)| *grid)) {
        (Fixed::List(_), _) => ": leave at least one tile out of the list",
        (Fixed::Ring | Fixed::Boundary, Some(grid)) if grid[0] < 3 || grid[1] < 3 => {
            ": a grid of fewer than 3 x 3 domains is all ring; repeat the domain 3 x 3 or more \
             (--grid 3x3, GridX / GridY, the Grid property) or name the fixed tiles"
        }
        (Fixed::Rim, _) => ": every block reaches the lowest level; name the fixed blocks instead",
        _ => ": name the fixed tiles instead",
    }
}

pub(crate) fn describe(fixed: &Fixed) -> String {
    match fixed {
        Fixed::Ring => "the outer ring of grid cells".into(),
        Fixed::Boundary => "the tiles on the outline".into(),
        Fixed::List(names) => format!("the list of {} names", names.len()),
        Fixed::Rim => "the rim (the tiles whose outline reaches the lowest level)".into(),
    }
}

/// The names of the blocks that `fixed` holds, in block order (what a front end shows
/// before an analysis). Errors as [`analyse_blocks`]' frame: a grid frame of meshes, an
/// unknown name.
pub fn fixed_tiles(all: &Blocks, fixed: &Fixed) -> Result<Vec<String>> {
    let set = fixed_set(all, fixed)?;
    Ok(all.names.iter().zip(set).filter(|(_, f)| *f).map(|(n, _)| n.clone()).collect())
}

/// Which blocks are fixed (shared with the equilibrium analysis).
pub(crate) fn fixed_set(all: &Blocks, fixed: &Fixed) -> Result<Vec<bool>> {
    let no_grid = || {
        Error::NoFixedTile(format!(
            "{} needs a generated assembly's grid; these {} blocks come from meshes: name the fixed ones",
            describe(fixed),
            all.names.len()
        ))
    };
    Ok(match fixed {
        Fixed::Ring => {
            let (cells, [nx, ny]) = all.cells.as_ref().ok_or_else(no_grid)?;
            let [cx, cy] = all.closed;
            cells
                .iter()
                .map(|c| (!cx && (c[0] == 0 || c[0] + 1 == *nx)) || (!cy && (c[1] == 0 || c[1] + 1 == *ny)))
                .collect()
        }
        Fixed::Rim => {
            all.cells.as_ref().ok_or_else(no_grid)?;
            let lowest = all.outline_low.iter().flatten().fold(f64::INFINITY, |m, &z| m.min(z));
            let reach = RIM_REACH * all.length;
            all.outline_low.iter().map(|low| low.is_some_and(|z| z <= lowest + reach)).collect()
        }
        Fixed::Boundary => {
            all.cells.as_ref().ok_or_else(no_grid)?;
            all.boundary.clone()
        }
        Fixed::List(names) => {
            let mut out = vec![false; all.names.len()];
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

/// The witness of twist `x` (scaled units, free tiles in `free` order).
fn witness(all: &Blocks, system: &System, free: &[usize], x: &[f64], kind: WitnessKind) -> Witness {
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
pub(crate) fn twist(x: &[f64], length: f64) -> Twist {
    Twist { velocity: DVec3::new(x[0], x[1], x[2]), angular: DVec3::new(x[3], x[4], x[5]) / length }
}

/// Every free tile alone, all its neighbours held: sliding basis and an opening motion.
fn single_block_tests(all: &Blocks, free: &[usize]) -> Result<Vec<TileFreedom>> {
    let mut of_tile: Vec<Vec<usize>> = vec![Vec::new(); all.names.len()];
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
    use crate::analysis::blocks::hull_in_plane;
    use clarabel::algebra::CscMatrix;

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
