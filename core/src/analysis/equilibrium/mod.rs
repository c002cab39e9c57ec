//! Rigid-block equilibrium with friction: does an assembly stand under its weight and a
//! load, how large a load can it carry, and where do the forces go?
//!
//! The formulation is the classic one for masonry and block assemblies (Livesley 1978;
//! Whiting, Ochsendorf and Durand 2009; the same as compas_cra's rigid-block model): the
//! unknowns are forces at the corners of every contact polygon ([`Blocks`]: the corners
//! stand for every point of the polygon exactly, see there), each with a normal part
//! `f_n >= 0` (the blocks push, they do not pull) and a tangential part inside the friction
//! cone `|f_t| <= μ f_n`, a second-order cone (not a pyramid). Every free block must be in
//! equilibrium of forces and moments (about its centroid) under its weight `ρ V g` at its
//! centroid plus the live load: point forces, pressures on its free upward faces, and a
//! horizontal acceleration as a fraction of `g` (`ρ V a |g|` at its centroid).
//!
//! Two second-order cone programs, solved by clarabel's interior-point method:
//!
//! - **stands**: is there an admissible force state under weight + live load? Among the
//!   states on the contact polygons the solver used (all of them, or the subset that column
//!   generation settled on: see `solve_fast`) the one of least `Σ |f|²` is reported (a
//!   definite choice: the statically indeterminate forces are not unique). When there is none, the solver's certificate of
//!   infeasibility is a virtual motion of the blocks on which the loads do positive work
//!   while every contact opens or slides along its cone's dual: the failure mechanism.
//! - **load factor**: the largest `λ >= 0` such that weight + `λ` x live load stands, with the
//!   limit state's forces; the optimum's multipliers of the equilibrium rows are the collapse
//!   mechanism. Rigid blocks of unlimited strength carry some loads at any size (a locked
//!   keystone pushed into its neighbours): then `λ` reaches [`LOAD_FACTOR_CAP`] and the
//!   report says `unbounded`.
//!
//! Scaling: forces are divided by a reference force (weight of the free blocks plus the
//! magnitude of the live load) and moments also by the length unit `ℓ` (the largest block's
//! bounding-box diagonal), so every coefficient is of order one.

use std::time::Instant;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SecondOrderConeT, SolverStatus,
    SupportedConeT, ZeroConeT,
};
use glam::DVec3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

mod socp;

use super::blocks::Blocks;
use super::interlock::{self, Fixed, Motion};
use crate::error::{Error, Result};
use crate::job::Control;
use crate::tiles::Assembly;

/// The largest load factor, relative to the ratio of the reference force to the live load:
/// reaching it means the live load is carried at any size (rigid blocks of unlimited
/// strength).
pub const LOAD_FACTOR_CAP: f64 = 1e4;
/// The capacity fallback's `s` at or above `1 - CAPACITY_TOLERANCE` stands (the solver's
/// tolerances are 1e-8).
const CAPACITY_TOLERANCE: f64 = 1e-6;
/// The weight of the least-squares term that picks the least `Σ|f|²` state (forces in units
/// of the reference force).
const MIN_NORM: f64 = 0.1;
/// Contacts per touching pair of blocks in the first round of column generation.
const FIRST_CONTACTS: usize = 6;
/// A dual slack outside its friction cone by more than this (relative to the largest slack)
/// brings its contact into the next round.
const PRICING_TOLERANCE: f64 = 1e-7;
/// Rounds of column generation before every contact joins.
const ROUNDS: usize = 12;
/// A block whose mechanism twist (normalised to a largest component of 1) exceeds this moves.
const MOVING: f64 = 1e-4;
/// A face whose outward normal is within 60 degrees of up (against gravity) is an upper face
/// (where a pressure acts).
const UPWARD: f64 = 0.5;

/// A point force on a free block.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Load {
    /// Block name (an instance name like `tile_0_1_1`, or a mesh block's name).
    pub tile: String,
    /// The force.
    pub force: DVec3,
    /// Where it acts (the block's centroid when `None`).
    pub point: Option<DVec3>,
}

/// A uniform pressure on the free upward faces of a block (outward normal within 60 degrees
/// of up, touching no other block), pushing into it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Pressure {
    /// Block name.
    pub tile: String,
    /// Force per unit area (negative pulls).
    pub pressure: f64,
}

/// What to analyse.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Options {
    /// The fixed blocks (as for the interlocking analysis).
    pub fixed: Fixed,
    /// Friction coefficient `μ >= 0` of every contact.
    pub friction: f64,
    /// Density `ρ >= 0` (weight = `ρ V |g|`).
    pub density: f64,
    /// Gravity (acceleration vector).
    pub gravity: DVec3,
    /// Point forces (live load).
    pub loads: Vec<Load>,
    /// Pressures (live load).
    pub pressures: Vec<Pressure>,
    /// A horizontal acceleration of every free block, as fractions of `|g|` along x and y
    /// (projected normal to gravity): live load, so the load factor is the largest one.
    pub lateral: [f64; 2],
    /// Compressive strength of the material (force per area, in the units of the loads and
    /// lengths), or `None` for blocks of unlimited strength. With a strength, the normal
    /// force at each of the `n` corners of a contact polygon of area `A` is at most
    /// `strength x A / n`, its share of the polygon (the limited-compressive-strength model
    /// of rigid-block limit analysis, e.g. Portioli et al. 2014): a centred resultant carries
    /// `strength x A`, an eccentric one less, so every load factor is finite: how much the
    /// assembly carries before a contact crushes or a mechanism forms.
    #[serde(default)]
    pub strength: Option<f64>,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            fixed: Fixed::Ring,
            friction: 0.6,
            density: 1.0,
            gravity: DVec3::new(0.0, 0.0, -9.81),
            loads: Vec::new(),
            pressures: Vec::new(),
            lateral: [0.0, 0.0],
            strength: None,
        }
    }
}

/// The forces on one contact polygon (from the first block onto the second).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ContactForce {
    /// The block the contact normal leaves.
    pub a: String,
    /// The block on the other side (pushed by `a`).
    pub b: String,
    /// Unit normal out of `a`.
    pub normal: DVec3,
    /// The polygon's area centroid.
    pub centre: DVec3,
    /// The resultant force `a` exerts on `b` (normal and tangential parts).
    pub force: DVec3,
    /// Sum of the normal forces (compression, `>= 0`).
    pub normal_force: f64,
    /// Magnitude of the resultant tangential force.
    pub shear_force: f64,
    /// Where the resultant normal force acts (the centre of pressure; the centroid when the
    /// contact carries nothing).
    pub pressure_centre: DVec3,
    /// Distance from the centroid to the centre of pressure.
    pub eccentricity: f64,
    /// `shear / (μ normal)`: 1 where the contact is about to slide (0 when unloaded).
    pub friction_use: f64,
    /// The polygon's area.
    pub area: f64,
    /// The largest corner force over its share of `strength x area`: 1 where the contact
    /// crushes (0 without a strength).
    pub strength_use: f64,
}

/// How a solve went.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Solve {
    /// What was solved: `stands` or `load factor`.
    pub problem: String,
    /// clarabel's status (`Solved`, `PrimalInfeasible`...).
    pub status: String,
    /// Interior-point iterations.
    pub iterations: u32,
    /// Wall time of the solve.
    pub seconds: f64,
    /// Unknowns (3 per contact point, plus the load factor).
    pub unknowns: usize,
}

/// What the load factor is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LoadFactor {
    /// The live load can grow by `load_factor` before the assembly fails.
    Finite,
    /// The live load is carried at any size (rigid blocks of unlimited strength).
    Unbounded,
    /// There is no live load.
    NoLoad,
    /// Not even `λ = 0` stands (the weight alone is not carried).
    FailsUnderWeight,
}

/// The verdict and the evidence.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Equilibrium {
    /// A compressive, friction-admissible force state carries weight + live load.
    pub stands: bool,
    /// The largest factor on the live load that still stands (with weight); `None` unless
    /// [`LoadFactor::Finite`].
    pub load_factor: Option<f64>,
    /// What `load_factor` is.
    pub load_factor_kind: LoadFactor,
    /// Which state `contacts` shows: `self-weight and loads` (when it stands), `limit` (at
    /// the load factor, when it does not stand at factor 1) or `none`.
    pub state: String,
    /// Forces on every contact polygon with a free block, in contact order.
    pub contacts: Vec<ContactForce>,
    /// The failure mechanism (when it does not stand) or the collapse mechanism at a finite
    /// load factor: the blocks that move, twists about their centroids, scaled to a largest
    /// component of 1 (rotations times `ℓ`). Empty otherwise.
    pub mechanism: Vec<Motion>,
    /// Names of the fixed blocks.
    pub fixed: Vec<String>,
    /// Names of the free blocks.
    pub free: Vec<String>,
    /// Per free block (in `free` order), the largest friction use of its contacts in the
    /// state shown: 1 where a contact is about to slide (what the hosts colour by).
    pub utilisation: Vec<f64>,
    /// Total weight of the free blocks.
    pub weight: f64,
    /// Contact points (corners of contact polygons with a free block).
    pub contact_points: usize,
    /// The length unit `ℓ`.
    pub length_unit: f64,
    /// The solves, in order.
    pub solver: Vec<Solve>,
}

impl Equilibrium {
    /// The analysis as pretty JSON (the `tessera equilibrium --report` file).
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("the analysis is plain data and always serialises")
    }

    /// A few lines for a terminal.
    pub fn summary(&self) -> String {
        let factor = match (self.load_factor_kind, self.load_factor) {
            (LoadFactor::Finite, Some(f)) => format!("{f:.6}"),
            (LoadFactor::Unbounded, _) => format!("unbounded (>= {LOAD_FACTOR_CAP:e} x reference)"),
            (LoadFactor::NoLoad, _) => "no live load".into(),
            _ => "none (the weight alone is not carried)".into(),
        };
        let mut text = format!(
            "stands: {}\nload factor: {factor}\nfixed blocks: {}, free blocks: {}, contacts: {} ({} points), weight {:.6e}\n",
            self.stands,
            self.fixed.len(),
            self.free.len(),
            self.contacts.len(),
            self.contact_points,
            self.weight
        );
        if let Some(c) = self
            .contacts
            .iter()
            .max_by(|a, b| a.normal_force.total_cmp(&b.normal_force))
            .filter(|c| c.normal_force > 0.0)
        {
            text.push_str(&format!(
                "largest contact force ({} state): {} -> {}: normal {:.6e}, shear {:.6e}\n",
                self.state, c.a, c.b, c.normal_force, c.shear_force
            ));
        }
        if !self.mechanism.is_empty() {
            text.push_str(&format!("mechanism: {} moving blocks\n", self.mechanism.len()));
        }
        let seconds: f64 = self.solver.iter().map(|s| s.seconds).sum();
        let iterations: u32 = self.solver.iter().map(|s| s.iterations).sum();
        text.push_str(&format!(
            "solver: {} solves, {iterations} iterations, {seconds:.3} s",
            self.solver.len()
        ));
        text
    }
}

/// [`analyse_blocks`] on the placed tiles of a generated assembly.
///
/// ```
/// use tessera_core::analysis::equilibrium::{self, Options};
/// use tessera_core::job::Control;
/// use tessera_core::{build, Source};
///
/// let hqh = build(&Source::preset("hex-quad-hex"), [3, 3], Control::default())?.assembly;
/// let result = equilibrium::analyse(&hqh, &Options::default(), Control::default())?;
/// // Hexagonal lofts interlock: held by the ring, the centre cell carries its weight.
/// assert!(result.stands);
/// # Ok::<(), tessera_core::Error>(())
/// ```
pub fn analyse(assembly: &Assembly, options: &Options, control: Control) -> Result<Equilibrium> {
    control.checkpoint(0.0)?;
    analyse_blocks(&Blocks::from_assembly(assembly)?, options, control)
}

/// The equilibrium of `blocks` with the fixed blocks, material and loads of `options`.
///
/// Errors: [`Error::Load`] for a negative or non-finite friction, density or load, a load or
/// pressure on a fixed block, a pressure on a block without an upward free face, or nothing
/// that loads the free blocks; [`Error::UnknownTile`] for a name that is no block;
/// [`Error::NoFixedTile`] / [`Error::NoFreeTile`] when the frame holds nothing or everything;
/// [`Error::NoContact`] for a free block that touches nothing; [`Error::Cancelled`];
/// [`Error::Geometry`] when the solver stops without an answer.
pub fn analyse_blocks(blocks: &Blocks, options: &Options, control: Control) -> Result<Equilibrium> {
    analyse_with(blocks, options, control, Backend::Fast)
}

/// [`analyse_blocks`] with clarabel's general interior-point solver only: the reference the
/// normal-equations method is benchmarked and tested against (`benches/equilibrium.rs`).
#[doc(hidden)]
pub fn analyse_blocks_with_clarabel(
    blocks: &Blocks,
    options: &Options,
    control: Control,
) -> Result<Equilibrium> {
    analyse_with(blocks, options, control, Backend::Clarabel)
}

/// Which solver runs the cone programs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Backend {
    /// The normal-equations interior-point method ([`socp`]), clarabel when it does not
    /// converge or without friction.
    Fast,
    /// clarabel only (the reference the tests compare with).
    Clarabel,
}

fn analyse_with(
    blocks: &Blocks,
    options: &Options,
    control: Control,
    backend: Backend,
) -> Result<Equilibrium> {
    control.checkpoint(0.0)?;
    check_options(options)?;
    let count = blocks.names.len();
    let fixed = interlock::fixed_set(blocks, &options.fixed)?;
    let free: Vec<usize> = (0..count).filter(|&i| !fixed[i]).collect();
    if free.is_empty() {
        return Err(Error::NoFreeTile(format!(
            "all {count} blocks are fixed ({}){}",
            interlock::describe(&options.fixed),
            interlock::hint_all_fixed(&options.fixed, blocks)
        )));
    }
    if free.len() == count {
        return Err(Error::NoFixedTile(format!(
            "{} selects none of the {count} blocks",
            interlock::describe(&options.fixed)
        )));
    }
    let mut column = vec![usize::MAX; count];
    for (k, &i) in free.iter().enumerate() {
        column[i] = k;
    }
    let mut touched = vec![false; count];
    for c in &blocks.contacts {
        touched[c.a] = true;
        touched[c.b] = true;
    }
    if let Some(&i) = free.iter().find(|&&i| !touched[i]) {
        return Err(Error::NoContact { tile: blocks.names[i].clone() });
    }
    let index_of = |name: &str| {
        blocks.names.iter().position(|n| n == name).ok_or_else(|| Error::UnknownTile {
            name: name.to_string(),
            example: blocks.names.first().cloned().unwrap_or_default(),
            count,
        })
    };

    // Loads as wrenches (force, moment about the centroid) per free block.
    let g = options.gravity;
    let up = -g.normalize_or_zero();
    let mut dead = vec![[DVec3::ZERO; 2]; free.len()];
    let mut live = vec![[DVec3::ZERO; 2]; free.len()];
    let mut live_size = 0.0;
    let lateral = {
        let a = DVec3::new(options.lateral[0], options.lateral[1], 0.0) * g.length();
        a - a.dot(up) * up
    };
    for (k, &i) in free.iter().enumerate() {
        let mass = options.density * blocks.volumes[i];
        dead[k][0] = mass * g;
        live[k][0] += mass * lateral;
        live_size += (mass * lateral).length();
    }
    let free_block = |name: &str, what: &str| -> Result<usize> {
        let i = index_of(name)?;
        if fixed[i] {
            return Err(Error::Load(format!(
                "the {what} on {name} acts on a fixed block, which carries it straight to the ground: load a free block"
            )));
        }
        Ok(column[i])
    };
    for load in &options.loads {
        let k = free_block(&load.tile, "load")?;
        let i = free[k];
        let point = load.point.unwrap_or(blocks.centroids[i]);
        live[k][0] += load.force;
        live[k][1] += (point - blocks.centroids[i]).cross(load.force);
        live_size += load.force.length();
    }
    for pressure in &options.pressures {
        let k = free_block(&pressure.tile, "pressure")?;
        let i = free[k];
        let upper: Vec<_> = blocks.faces[i].iter().filter(|f| f.normal.dot(up) >= UPWARD).collect();
        if upper.is_empty() {
            return Err(Error::Load(format!(
                "{} has no free upper face (outward normal within 60 degrees of up, touching no block) for a pressure",
                pressure.tile
            )));
        }
        for f in upper {
            let force = -pressure.pressure * f.area * f.normal;
            live[k][0] += force;
            live[k][1] += (f.centroid - blocks.centroids[i]).cross(force);
            live_size += force.length();
        }
    }
    let weight: f64 = dead.iter().map(|w| w[0].length()).sum();
    if weight + live_size <= 0.0 {
        return Err(Error::Load(
            "nothing loads the free blocks: density or gravity is zero and there is no load".into(),
        ));
    }
    let reference = weight + live_size;
    if !reference.is_finite() {
        return Err(Error::Load(format!(
            "the weight ({weight:e}) or the loads ({live_size:e}) overflow: scale the density or the loads down"
        )));
    }
    control.checkpoint(0.1)?;

    let problem =
        Problem::new(blocks, &column, &free, options.friction, options.strength, reference, &dead, &live);
    let mut solver_log = Vec::new();
    let has_live = live_size > 0.0;

    let fast =
        if backend == Backend::Clarabel { None } else { problem.solve_fast(has_live, &mut solver_log) };
    let (stand, limit) = match fast {
        Some(found) => found,
        None => {
            // 1. Stands under weight + live load?
            let stand = problem.solve_stands(&mut solver_log)?;
            control.checkpoint(0.5)?;
            // 2. The load factor.
            let limit = if has_live { Some(problem.solve_factor(&mut solver_log)?) } else { None };
            (stand, limit)
        }
    };
    control.checkpoint(0.9)?;

    let (stands, mut state, mut forces, mut mechanism) = match stand {
        Outcome::Solved(f) => (true, "self-weight and loads", Some(f), None),
        Outcome::Infeasible(m) => (false, "none", None, Some(m)),
    };
    let (load_factor, kind) = match limit {
        None => (None, LoadFactor::NoLoad),
        Some(Limit::Fails) => (None, LoadFactor::FailsUnderWeight),
        Some(Limit::Unbounded) => (None, LoadFactor::Unbounded),
        Some(Limit::Finite { factor, forces: limit_forces, mechanism: collapse }) => {
            if !stands {
                state = "limit";
                forces = Some(limit_forces);
            }
            if stands || mechanism.is_none() {
                mechanism = Some(collapse);
            }
            (Some(factor), LoadFactor::Finite)
        }
    };
    let contacts =
        forces.map(|f| problem.contact_forces(&f, options.friction, reference)).unwrap_or_default();
    let mechanism = mechanism.map(|m| problem.motions(&m)).unwrap_or_default();
    let free_names: Vec<String> = free.iter().map(|&i| blocks.names[i].clone()).collect();
    // The contacts are none or one per span of the problem, in order.
    let mut utilisation = vec![0.0_f64; free.len()];
    for (c, span) in contacts.iter().zip(&problem.spans) {
        for block in [span.pair.0, span.pair.1] {
            if let Some(u) = utilisation.get_mut(column[block]) {
                *u = u.max(c.friction_use);
            }
        }
    }
    control.checkpoint(1.0)?;
    Ok(Equilibrium {
        stands,
        load_factor,
        load_factor_kind: kind,
        state: state.into(),
        contacts,
        mechanism,
        fixed: (0..count).filter(|&i| fixed[i]).map(|i| blocks.names[i].clone()).collect(),
        free: free_names,
        utilisation,
        weight,
        contact_points: problem.point_count(),
        length_unit: blocks.length,
        solver: solver_log,
    })
}

fn check_options(options: &Options) -> Result<()> {
    let bad = |what: &str, value: f64, want: &str| Error::Load(format!("{what} {value} must be {want}"));
    if !(options.friction.is_finite() && options.friction >= 0.0) {
        return Err(bad("friction", options.friction, "a number >= 0"));
    }
    if !(options.density.is_finite() && options.density >= 0.0) {
        return Err(bad("density", options.density, "a number >= 0"));
    }
    if !options.gravity.is_finite() {
        return Err(Error::Load(format!("gravity {:?} must be finite", options.gravity.to_array())));
    }
    if options.gravity == DVec3::ZERO && options.lateral != [0.0, 0.0] {
        return Err(Error::Load(
            "a lateral acceleration is a fraction of g: gravity must not be zero".into(),
        ));
    }
    if let Some(a) = options.lateral.iter().find(|a| !a.is_finite()) {
        return Err(bad("lateral acceleration", *a, "finite"));
    }
    if let Some(s) = options.strength.filter(|s| !(s.is_finite() && *s > 0.0)) {
        return Err(bad("compressive strength", s, "a number > 0 (or none for unlimited strength)"));
    }
    for load in &options.loads {
        if !load.force.is_finite() || !load.point.unwrap_or_default().is_finite() {
            return Err(Error::Load(format!("the load on {} must be finite", load.tile)));
        }
    }
    for p in &options.pressures {
        if !p.pressure.is_finite() {
            return Err(Error::Load(format!("the pressure on {} must be finite", p.tile)));
        }
    }
    Ok(())
}

/// Sparse triplets `(row, column, value)`, right-hand side and cones of the friction rows.
type ConeRows = (Vec<(usize, usize, f64)>, Vec<f64>, Vec<SupportedConeT<f64>>);

/// One contact polygon of the problem (touching a free block): the pair of blocks, its
/// index in [`Blocks::contacts`] and the range of its points (consecutive). Its frame is
/// `Problem::frames` at the span's index.
struct Span {
    pair: (usize, usize),
    contact: usize,
    range: std::ops::Range<usize>,
    /// Its points' columns but for the position: the free blocks and signs (the frame is
    /// the span's index).
    template: socp::PointColumns,
}

enum Outcome {
    /// The forces (scaled), three per point.
    Solved(Vec<f64>),
    /// The mechanism (6 per free block, scaled units).
    Infeasible(Vec<f64>),
}

enum Limit {
    Fails,
    Unbounded,
    Finite { factor: f64, forces: Vec<f64>, mechanism: Vec<f64> },
}

/// The equilibrium rows and cones shared by both programs.
struct Problem<'a> {
    blocks: &'a Blocks,
    free: &'a [usize],
    /// The equilibrium rows' columns per point, compactly: the points, the frames per contact
    /// (the normal over μ: friction-scaled coordinates), the centroids of the free blocks
    /// over `ℓ`. [`Problem::triplets`] gives them to clarabel in force coordinates. Built
    /// when first needed ([`Problem::columns`]): a program that the first round of column
    /// generation decides needs only the points of that round.
    columns: std::sync::OnceLock<Vec<socp::PointColumns>>,
    frames: Vec<[f64; 9]>,
    centroids: Vec<[f64; 3]>,
    dead: Vec<f64>,
    live: Vec<f64>,
    friction: f64,
    /// Per contact polygon in the problem, in the order of [`Blocks::contacts`].
    spans: Vec<Span>,
    /// Per point, the largest normal force (scaled by the reference force) a compressive
    /// strength allows it; empty without a strength.
    crushing: Vec<f64>,
}

impl<'a> Problem<'a> {
    #[allow(clippy::too_many_arguments)]
    fn new(
        blocks: &'a Blocks,
        column: &[usize],
        free: &'a [usize],
        friction: f64,
        strength: Option<f64>,
        reference: f64,
        dead: &[[DVec3; 2]],
        live: &[[DVec3; 2]],
    ) -> Problem<'a> {
        let length = blocks.length;
        let touches_free = |c: &&super::blocks::Contact| {
            (column[c.a] != usize::MAX || column[c.b] != usize::MAX) && !c.points.is_empty()
        };
        let contacts = blocks.contacts.iter().filter(touches_free).count();
        let mut next = 0;
        let mut frames = Vec::with_capacity(contacts);
        let mut spans = Vec::with_capacity(contacts);
        let mut crushing = Vec::new();
        let centroids: Vec<[f64; 3]> =
            free.iter().map(|&i| (blocks.centroids[i] / length).to_array()).collect();
        for (k, c) in blocks.contacts.iter().enumerate() {
            // (A polygon without corners carries nothing and is not reported.)
            if (column[c.a] == usize::MAX && column[c.b] == usize::MAX) || c.points.is_empty() {
                continue;
            }
            let (t1, t2) = c.normal.any_orthonormal_pair();
            // Friction-scaled coordinates: u0 = μ f_n.
            let n_scaled = if friction > 0.0 { c.normal / friction } else { c.normal };
            frames.push([n_scaled.x, n_scaled.y, n_scaled.z, t1.x, t1.y, t1.z, t2.x, t2.y, t2.z]);
            let mut template = socp::PointColumns {
                blocks: [0; 2],
                signs: [0.0; 2],
                count: 0,
                frame: spans.len() as u32,
                position: [0.0; 3],
            };
            for (block, sign) in [(c.a, -1.0), (c.b, 1.0)] {
                let col = column[block];
                if col == usize::MAX {
                    continue;
                }
                let slot = template.count as usize;
                template.blocks[slot] = col as u32;
                template.signs[slot] = sign as f32;
                template.count += 1;
            }
            spans.push(Span { pair: (c.a, c.b), contact: k, range: next..next + c.points.len(), template });
            next += c.points.len();
            if let Some(strength) = strength {
                let share = strength * polygon_area(&c.points, c.normal) / c.points.len() as f64;
                crushing.extend(std::iter::repeat_n(share / reference, c.points.len()));
            }
        }
        let flatten = |w: &[[DVec3; 2]]| -> Vec<f64> {
            w.iter()
                .flat_map(|[f, m]| {
                    let f = *f / reference;
                    let m = *m / (reference * length);
                    [f.x, f.y, f.z, m.x, m.y, m.z]
                })
                .collect()
        };
        Problem {
            blocks,
            free,
            columns: std::sync::OnceLock::new(),
            frames,
            centroids,
            dead: flatten(dead),
            live: flatten(live),
            friction,
            spans,
            crushing,
        }
    }

    /// The program of [`socp`] on `points` (all of them with [`Problem::frames`], or a subset
    /// of spans' with their frames).
    #[allow(clippy::too_many_arguments)]
    fn program<'p>(
        &'p self,
        points: &'p [socp::PointColumns],
        frames: &'p [[f64; 9]],
        sigma: &[f64],
        rhs: &[f64],
        cap: f64,
        p: [f64; 3],
    ) -> socp::Problem<'p> {
        socp::Problem {
            points,
            frames,
            centroids: &self.centroids,
            free: self.free.len(),
            sigma: sigma.to_vec(),
            rhs: rhs.to_vec(),
            cap,
            p,
        }
    }

    /// The number of points (the spans' ranges are consecutive from 0).
    fn point_count(&self) -> usize {
        self.spans.last().map_or(0, |s| s.range.end)
    }

    /// The columns of span `k`'s points, in order.
    fn span_columns(&self, k: usize) -> impl Iterator<Item = socp::PointColumns> + '_ {
        let span = &self.spans[k];
        let length = self.blocks.length;
        self.blocks.contacts[span.contact]
            .points
            .iter()
            .map(move |&p| socp::PointColumns { position: (p / length).to_array(), ..span.template.clone() })
    }

    /// Every point's columns (built on the first call).
    fn columns(&self) -> &[socp::PointColumns] {
        self.columns.get_or_init(|| (0..self.spans.len()).flat_map(|k| self.span_columns(k)).collect())
    }

    /// The contacts of the first round of column generation: every contact of a pair of
    /// blocks that touch in at most [`FIRST_CONTACTS`] polygons; of a pair with more (a
    /// curved interface in many planar pieces), [`FIRST_CONTACTS`] of them spread over the
    /// interface (farthest-point sampling of their centres, from the one farthest from the
    /// interface's mean).
    fn first_round(&self) -> Vec<bool> {
        // The spans grouped by pair (sorted by pair, then index: a total order, so the groups
        // are the same whatever the threads), each group's choice made in parallel.
        let mut order: Vec<usize> = (0..self.spans.len()).collect();
        order.par_sort_unstable_by_key(|&k| (self.spans[k].pair, k));
        let groups: Vec<&[usize]> =
            order.chunk_by(|&a, &b| self.spans[a].pair == self.spans[b].pair).collect();
        let chosen: Vec<Vec<usize>> = groups.par_iter().map(|contacts| self.spread(contacts)).collect();
        let mut active = vec![false; self.spans.len()];
        for k in chosen.into_iter().flatten() {
            active[k] = true;
        }
        active
    }

    /// Of one pair's contacts (ascending), all of them if there are at most
    /// [`FIRST_CONTACTS`], else [`FIRST_CONTACTS`] spread over the interface.
    fn spread(&self, contacts: &[usize]) -> Vec<usize> {
        if contacts.len() <= FIRST_CONTACTS {
            return contacts.to_vec();
        }
        let centres: Vec<DVec3> = contacts
            .iter()
            .map(|&k| {
                let corners = &self.blocks.contacts[self.spans[k].contact].points;
                let n = corners.len().max(1) as f64;
                corners.iter().copied().sum::<DVec3>() / n
            })
            .collect();
        let mean = centres.iter().sum::<DVec3>() / centres.len() as f64;
        // The index of the largest value (the first of equals).
        let largest = |values: &[f64]| {
            (0..values.len()).fold(0, |best, i| if values[i] > values[best] { i } else { best })
        };
        let from_mean: Vec<f64> = centres.iter().map(|c| c.distance_squared(mean)).collect();
        let first = largest(&from_mean);
        let mut gap: Vec<f64> = centres.iter().map(|c| c.distance_squared(centres[first])).collect();
        let mut chosen = vec![contacts[first]];
        for _ in 1..FIRST_CONTACTS {
            let next = largest(&gap);
            chosen.push(contacts[next]);
            for (g, c) in gap.iter_mut().zip(&centres) {
                *g = g.min(c.distance_squared(centres[next]));
            }
        }
        chosen
    }

    /// The contacts outside `active` whose cones the equilibrium multipliers `y` violate
    /// (the dual slack `-Aᵀ y` of one of their points lies outside the self-dual friction
    /// cone by more than [`PRICING_TOLERANCE`] of the largest slack): with forces there the
    /// restricted program's optimum could improve. None: it is the optimum of the whole
    /// program.
    fn violated(&self, problem: &socp::Problem, y: &[f64], active: &[bool]) -> Vec<usize> {
        let slack = socp::transpose_times(problem, y);
        let largest = slack[..slack.len() - 1].iter().fold(0.0_f64, |a, v| a.max(v.abs()));
        let tolerance = PRICING_TOLERANCE * largest.max(f64::MIN_POSITIVE);
        (0..self.spans.len())
            .filter(|&k| !active[k])
            .filter(|&k| {
                self.spans[k].range.clone().any(|j| {
                    let z = [-slack[3 * j], -slack[3 * j + 1], -slack[3 * j + 2]];
                    z[1].hypot(z[2]) - z[0] > tolerance
                })
            })
            .collect()
    }

    /// Triplets `(row, column, value)` of the equilibrium rows (6 per free block) in force
    /// coordinates `(f_n, f_t1, f_t2)` per point, for clarabel.
    fn triplets(&self) -> Vec<(usize, usize, f64)> {
        let normal_scale = if self.friction > 0.0 { self.friction } else { 1.0 };
        let mut out = Vec::with_capacity(36 * self.point_count());
        for (j, p) in self.columns().iter().enumerate() {
            for k in 0..p.count as usize {
                let c = socp::coefficients(&self.frames, &self.centroids, p, k);
                let row0 = 6 * p.blocks[k] as usize;
                for d in 0..3 {
                    let scale = if d == 0 { normal_scale } else { 1.0 };
                    for r in 0..6 {
                        let v = c[3 * r + d] * scale;
                        if v != 0.0 {
                            out.push((row0 + r, 3 * j + d, v));
                        }
                    }
                }
            }
        }
        out
    }

    /// The cone rows after `first` rows, for the point variables: `(triplets, b, cones)`.
    fn cone_rows(&self, first: usize) -> ConeRows {
        let m = self.point_count();
        let mut t = Vec::with_capacity(3 * m);
        let mut cones = Vec::new();
        let mut b = vec![0.0; 3 * m];
        if self.friction > 0.0 {
            for j in 0..m {
                let row = first + 3 * j;
                t.push((row, 3 * j, -self.friction));
                t.push((row + 1, 3 * j + 1, -1.0));
                t.push((row + 2, 3 * j + 2, -1.0));
                cones.push(SecondOrderConeT(3));
            }
        } else {
            // No friction: f_n >= 0, tangential parts zero.
            for j in 0..m {
                t.push((first + 2 * j, 3 * j + 1, 1.0));
                t.push((first + 2 * j + 1, 3 * j + 2, 1.0));
            }
            cones.push(ZeroConeT(2 * m));
            for j in 0..m {
                t.push((first + 2 * m + j, 3 * j, -1.0));
            }
            cones.push(NonnegativeConeT(m));
        }
        // Crushing: f_n + s = the point's share of strength x area, s >= 0.
        if !self.crushing.is_empty() {
            for j in 0..m {
                t.push((first + 3 * m + j, 3 * j, 1.0));
            }
            b.extend_from_slice(&self.crushing);
            cones.push(NonnegativeConeT(m));
        }
        (t, b, cones)
    }

    fn solve_stands(&self, log: &mut Vec<Solve>) -> Result<Outcome> {
        let n = 3 * self.point_count();
        let rows = self.dead.len();
        let (cone_t, cone_b, cones) = self.cone_rows(rows);
        let mut all_cones = vec![ZeroConeT(rows)];
        all_cones.extend(cones);
        let mut triplets = self.triplets();
        triplets.extend(cone_t);
        let b: Vec<f64> = self.dead.iter().zip(&self.live).map(|(d, l)| -(d + l)).chain(cone_b).collect();
        let p = CscMatrix::new_from_triplets(n, n, (0..n).collect(), (0..n).collect(), vec![1.0; n]);
        let q = vec![0.0; n];
        let solution = solve("stands", &p, &q, &triplets, &b, n, &all_cones, log)?;
        match solution.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => Ok(Outcome::Solved(solution.x)),
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                Ok(Outcome::Infeasible(self.oriented(solution.z[..rows].to_vec(), true)))
            }
            _ => self.solve_capacity(log),
        }
    }

    /// The fallback of [`Problem::solve_stands`] when the interior-point method stalls (at
    /// the brink of failure the admissible set shrinks to a point): the largest `s` in
    /// `[0, 1]` such that `s` x (weight + live load) stands, a problem that always has a
    /// solution (`s = 0`). It stands when `s` reaches 1.
    fn solve_capacity(&self, log: &mut Vec<Solve>) -> Result<Outcome> {
        let forces = 3 * self.point_count();
        let n = forces + 1;
        let rows = self.dead.len();
        let mut triplets = self.triplets();
        for r in 0..rows {
            let total = self.dead[r] + self.live[r];
            if total != 0.0 {
                triplets.push((r, forces, total));
            }
        }
        triplets.push((rows, forces, -1.0));
        triplets.push((rows + 1, forces, 1.0));
        let (cone_t, cone_b, cones) = self.cone_rows(rows + 2);
        triplets.extend(cone_t);
        let b: Vec<f64> = std::iter::repeat_n(0.0, rows).chain([0.0, 1.0]).chain(cone_b).collect();
        let mut all_cones = vec![ZeroConeT(rows), NonnegativeConeT(2)];
        all_cones.extend(cones);
        let p = CscMatrix::<f64>::zeros((n, n));
        let mut q = vec![0.0; n];
        q[forces] = -1.0;
        let solution = solve("stands (capacity)", &p, &q, &triplets, &b, n, &all_cones, log)?;
        match solution.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => {
                if solution.x[forces] >= 1.0 - CAPACITY_TOLERANCE {
                    Ok(Outcome::Solved(solution.x[..forces].to_vec()))
                } else {
                    Ok(Outcome::Infeasible(self.oriented(solution.z[..rows].to_vec(), true)))
                }
            }
            other => Err(solver_failed("stands", other)),
        }
    }

    fn solve_factor(&self, log: &mut Vec<Solve>) -> Result<Limit> {
        let forces = 3 * self.point_count();
        let n = forces + 1;
        let rows = self.dead.len();
        let mut triplets = self.triplets();
        for (r, &l) in self.live.iter().enumerate() {
            if l != 0.0 {
                triplets.push((r, forces, l));
            }
        }
        // 0 <= λ <= cap; the scaled live load's entries are at most 1.
        let largest = self.live.iter().map(|v| v.abs()).fold(0.0, f64::max);
        let cap = LOAD_FACTOR_CAP / largest.clamp(1e-12, 1.0);
        triplets.push((rows, forces, -1.0));
        triplets.push((rows + 1, forces, 1.0));
        let (cone_t, cone_b, cones) = self.cone_rows(rows + 2);
        triplets.extend(cone_t);
        let b: Vec<f64> = self.dead.iter().map(|d| -d).chain([0.0, cap]).chain(cone_b).collect();
        let mut all_cones = vec![ZeroConeT(rows), NonnegativeConeT(2)];
        all_cones.extend(cones);
        let p = CscMatrix::<f64>::zeros((n, n));
        let mut q = vec![0.0; n];
        q[forces] = -1.0;
        let solution = solve("load factor", &p, &q, &triplets, &b, n, &all_cones, log)?;
        match solution.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => {
                let factor = solution.x[forces];
                if factor >= 0.999 * cap {
                    Ok(Limit::Unbounded)
                } else {
                    let mechanism = self.oriented(solution.z[..rows].to_vec(), false);
                    Ok(Limit::Finite {
                        factor: factor.max(0.0),
                        forces: solution.x[..forces].to_vec(),
                        mechanism,
                    })
                }
            }
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => Ok(Limit::Fails),
            SolverStatus::DualInfeasible | SolverStatus::AlmostDualInfeasible => Ok(Limit::Unbounded),
            other => Err(solver_failed("load factor", other)),
        }
    }

    /// Both programs by the normal-equations method ([`socp`]); `None` when it does not
    /// converge (the caller then uses clarabel) or without friction (its cones are not
    /// second-order cones).
    fn solve_fast(&self, has_live: bool, log: &mut Vec<Solve>) -> Option<(Outcome, Option<Limit>)> {
        // The normal-equations method knows friction cones, not the crushing rows that couple
        // a polygon's points: with a strength, clarabel solves.
        if self.friction <= 0.0 || self.point_count() == 0 || !self.crushing.is_empty() {
            return None;
        }
        let mu = self.friction;
        let free = self.free.len();
        let forces = |u: &[f64]| -> Vec<f64> {
            let mut f = u.to_vec();
            f.iter_mut().step_by(3).for_each(|n| *n /= mu);
            f
        };
        // Column generation: each program is solved on the points of the active contacts
        // (at first a spread subset of every curved interface's many pieces), which gives a
        // state of the whole assembly with no force elsewhere. When σ reaches `enough` (it
        // stands; the load is carried without limit) that state decides; otherwise the
        // contacts whose cones the multipliers violate join and it is solved again, until
        // none does: then the restricted optimum is the whole program's optimum (KKT holds
        // with zero forces at the inactive points), its σ and mechanism exact. The active set
        // only grows, across the programs too.
        let active = std::cell::RefCell::new(self.first_round());
        let run = |name: &str,
                   sigma: Vec<f64>,
                   rhs: Vec<f64>,
                   cap: f64,
                   enough: f64,
                   p: [f64; 3],
                   log: &mut Vec<Solve>| {
            for round in 1.. {
                let start = Instant::now();
                let mut active = active.borrow_mut();
                let all = active.iter().all(|&a| a);
                let mut map = Vec::new();
                // A subset's points with their own frames, consecutive (each sweep then reads
                // memory in order, not the frames of every polygon).
                let (mut columns, mut frames) = (Vec::new(), Vec::new());
                if !all {
                    for (k, span) in self.spans.iter().enumerate() {
                        if active[k] {
                            map.extend(span.range.clone());
                            let local = frames.len() as u32;
                            columns.extend(
                                self.span_columns(k).map(|c| socp::PointColumns { frame: local, ..c }),
                            );
                            frames.push(self.frames[k]);
                        }
                    }
                }
                let (points, frames): (&[socp::PointColumns], &[[f64; 9]]) =
                    if all { (self.columns(), &self.frames) } else { (&columns, &frames) };
                let problem = self.program(points, frames, &sigma, &rhs, cap, p);
                let solution = socp::solve(&problem);
                let label = if round == 1 { name.to_string() } else { format!("{name} (round {round})") };
                log.push(Solve {
                    problem: label,
                    status: match &solution {
                        Some(s) if s.stalled => "Solved (stalled, reduced accuracy)".into(),
                        Some(_) => "Solved".into(),
                        None => "NotConverged".into(),
                    },
                    iterations: solution.as_ref().map_or(socp::ITERATIONS, |s| s.iterations),
                    seconds: start.elapsed().as_secs_f64(),
                    unknowns: 3 * points.len() + 2,
                });
                let mut solution = solution?;
                if !all {
                    let mut u = vec![0.0; 3 * self.point_count()];
                    for (i, &j) in map.iter().enumerate() {
                        u[3 * j..3 * j + 3].copy_from_slice(&solution.u[3 * i..3 * i + 3]);
                    }
                    solution.u = u;
                }
                if all || solution.sigma >= enough {
                    return Some(solution);
                }
                let join = self.violated(
                    &self.program(self.columns(), &self.frames, &sigma, &rhs, cap, p),
                    &solution.y,
                    &active,
                );
                if join.is_empty() {
                    return Some(solution);
                }
                if round >= ROUNDS {
                    active.iter_mut().for_each(|a| *a = true);
                } else {
                    for k in join {
                        active[k] = true;
                    }
                }
            }
            None
        };
        // Least Σ|f|² among the states that carry the whole load, by a quadratic term of
        // weight ε: σ stays at its bound 1 while ε Σ|f|² < 1 at the least-norm state (forces
        // up to about 3 times the reference force for ε = 0.1). A failure is confirmed
        // without the term; if that stands after all (large wedging forces), the least-norm
        // state is sought again with a 1000 times smaller term.
        let regular = |e: f64| [e / (mu * mu), e, e];
        let total: Vec<f64> = self.dead.iter().zip(&self.live).map(|(d, l)| d + l).collect();
        let zero = vec![0.0; 6 * free];
        let threshold = 1.0 - CAPACITY_TOLERANCE;
        // A stalled solve whose σ lies within its gap of a threshold decides nothing: clarabel
        // then answers.
        let decisive = |s: &socp::Solution, at: f64| !s.stalled || (s.sigma - at).abs() > 10.0 * s.gap;
        let mut capacity =
            run("stands", total.clone(), zero.clone(), 1.0, threshold, regular(MIN_NORM), log)?;
        if capacity.sigma < threshold {
            let plain =
                run("stands (unregularised)", total.clone(), zero.clone(), 1.0, threshold, [0.0; 3], log)?;
            capacity = if plain.sigma >= threshold {
                let lighter = run(
                    "stands (least norm)",
                    total,
                    zero.clone(),
                    1.0,
                    threshold,
                    regular(MIN_NORM * 1e-3),
                    log,
                )?;
                if lighter.sigma >= threshold {
                    lighter
                } else {
                    plain
                }
            } else {
                plain
            };
        }
        if !decisive(&capacity, threshold) {
            return None;
        }
        let stands = capacity.sigma >= threshold;
        let outcome = if stands {
            Outcome::Solved(forces(&capacity.u))
        } else {
            Outcome::Infeasible(self.oriented(capacity.y, true))
        };
        if !has_live {
            return Some((outcome, None));
        }
        if !stands {
            // The factors that stand need not include 0 or 1 (a load can hold a block in
            // place): unless the weight alone stands, clarabel's general solver, which detects
            // infeasibility, decides.
            let dead =
                run("stands under the weight", self.dead.clone(), zero, 1.0, threshold, [0.0; 3], log)?;
            if !decisive(&dead, threshold) || dead.sigma < threshold {
                return None;
            }
        }
        let largest = self.live.iter().map(|v| v.abs()).fold(0.0, f64::max);
        let cap = LOAD_FACTOR_CAP / largest.clamp(1e-12, 1.0);
        let rhs: Vec<f64> = self.dead.iter().map(|d| -d).collect();
        let limit = run("load factor", self.live.clone(), rhs, cap, 0.999 * cap, [0.0; 3], log)?;
        if !decisive(&limit, 0.999 * cap) {
            return None;
        }
        let limit = if limit.sigma >= 0.999 * cap {
            Limit::Unbounded
        } else {
            Limit::Finite {
                factor: limit.sigma.max(0.0),
                forces: forces(&limit.u),
                mechanism: self.oriented(limit.y, false),
            }
        };
        Some((outcome, Some(limit)))
    }

    /// A mechanism from equilibrium-row multipliers, signed so that the loads (weight and
    /// live when `with_dead`, else the live load) do positive work on it.
    fn oriented(&self, mut z: Vec<f64>, with_dead: bool) -> Vec<f64> {
        let work: f64 = z
            .iter()
            .enumerate()
            .map(|(r, v)| v * (self.live[r] + if with_dead { self.dead[r] } else { 0.0 }))
            .sum();
        if work < 0.0 {
            z.iter_mut().for_each(|v| *v = -*v);
        }
        z
    }

    fn motions(&self, z: &[f64]) -> Vec<Motion> {
        let largest = z.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        if largest <= 0.0 {
            return Vec::new();
        }
        self.free
            .iter()
            .enumerate()
            .filter(|(k, _)| z[6 * k..6 * k + 6].iter().any(|v| v.abs() > MOVING * largest))
            .map(|(k, &i)| {
                let x: Vec<f64> = z[6 * k..6 * k + 6].iter().map(|v| v / largest).collect();
                Motion {
                    tile: self.blocks.names[i].clone(),
                    reference: self.blocks.centroids[i],
                    twist: interlock::twist(&x, self.blocks.length),
                }
            })
            .collect()
    }

    /// The forces of every contact polygon in the problem (in the order of
    /// [`Blocks::contacts`]), each summed over its own points in order: the same bits
    /// whatever the thread count.
    fn contact_forces(&self, x: &[f64], friction: f64, reference: f64) -> Vec<ContactForce> {
        self.spans
            .par_iter()
            .zip(self.frames.par_iter())
            .map(|(span, frame)| {
                let c = &self.blocks.contacts[span.contact];
                let t1 = DVec3::new(frame[3], frame[4], frame[5]);
                let t2 = DVec3::new(frame[6], frame[7], frame[8]);
                let (mut normal, mut shear, mut moment, mut crushed) =
                    (0.0, DVec3::ZERO, DVec3::ZERO, 0.0_f64);
                for (j, &position) in span.range.clone().zip(&c.points) {
                    let fn_ = x[3 * j].max(0.0) * reference;
                    if let Some(&share) = self.crushing.get(j) {
                        crushed = crushed.max(fn_ / (share * reference));
                    }
                    normal += fn_;
                    shear += (x[3 * j + 1] * t1 + x[3 * j + 2] * t2) * reference;
                    moment += fn_ * position;
                }
                let centre = polygon_centroid(&c.points, c.normal);
                let area = polygon_area(&c.points, c.normal);
                let pressure_centre = if normal > 0.0 { moment / normal } else { centre };
                let s = shear.length();
                ContactForce {
                    a: self.blocks.names[c.a].clone(),
                    b: self.blocks.names[c.b].clone(),
                    normal: c.normal,
                    centre,
                    force: normal * c.normal + shear,
                    normal_force: normal,
                    shear_force: s,
                    pressure_centre,
                    eccentricity: (pressure_centre - centre).length(),
                    friction_use: if normal > 0.0 && friction > 0.0 { s / (friction * normal) } else { 0.0 },
                    area,
                    strength_use: crushed,
                }
            })
            .collect()
    }
}

/// Area of a planar polygon (corners counter-clockwise about `normal`).
fn polygon_area(points: &[DVec3], normal: DVec3) -> f64 {
    let n = points.len();
    (0..n).map(|k| 0.5 * points[k].cross(points[(k + 1) % n]).dot(normal)).sum::<f64>().abs()
}

/// Area centroid of a convex polygon (corners in order).
fn polygon_centroid(points: &[DVec3], normal: DVec3) -> DVec3 {
    let n = points.len();
    let mean = points.iter().copied().sum::<DVec3>() / n.max(1) as f64;
    if n < 3 {
        return mean;
    }
    let (mut area, mut moment) = (0.0, DVec3::ZERO);
    for k in 0..n {
        let (p, q) = (points[k] - mean, points[(k + 1) % n] - mean);
        let a = 0.5 * p.cross(q).dot(normal);
        area += a;
        moment += a * (p + q) / 3.0;
    }
    if area.abs() > 0.0 {
        mean + moment / area
    } else {
        mean
    }
}

fn solver_failed(problem: &str, status: SolverStatus) -> Error {
    Error::Geometry(format!("equilibrium: the {problem} solve stopped without an answer ({status:?})"))
}

#[allow(clippy::too_many_arguments)]
fn solve(
    problem: &str,
    p: &CscMatrix<f64>,
    q: &[f64],
    triplets: &[(usize, usize, f64)],
    b: &[f64],
    n: usize,
    cones: &[SupportedConeT<f64>],
    log: &mut Vec<Solve>,
) -> Result<clarabel::solver::DefaultSolution<f64>> {
    let (mut ri, mut ci, mut vi) = (Vec::new(), Vec::new(), Vec::new());
    for &(r, c, v) in triplets {
        ri.push(r);
        ci.push(c);
        vi.push(v);
    }
    let a = CscMatrix::new_from_triplets(b.len(), n, ri, ci, vi);
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .max_iter(200)
        .build()
        .map_err(|e| Error::Geometry(format!("equilibrium: solver settings: {e:?}")))?;
    let start = Instant::now();
    let mut solver = DefaultSolver::new(p, q, &a, b, cones, settings)
        .map_err(|e| Error::Geometry(format!("equilibrium: the {problem} problem is malformed: {e:?}")))?;
    solver.solve();
    let solution = solver.solution;
    log.push(Solve {
        problem: problem.into(),
        status: format!("{:?}", solution.status),
        iterations: solution.iterations,
        seconds: start.elapsed().as_secs_f64(),
        unknowns: n,
    });
    Ok(solution)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{build, Source};

    fn norm2(e: &Equilibrium) -> f64 {
        e.contacts.iter().map(|c| c.force.length_squared()).sum()
    }

    /// The normal-equations method against clarabel's general solver on the same problems:
    /// the same verdicts, load factors and (up to the regularisation) least-norm forces.
    #[test]
    fn the_normal_equations_method_agrees_with_clarabel() {
        let hqh = build(&Source::preset("hex-quad-hex"), [3, 3], Control::default()).expect("build").assembly;
        // The scutoid at a coarser mesh tolerance than its default: with the default mesh (its
        // doubly twisted faces in ~5000 triangles) the fast path stalls on the lateral-load
        // case and hands it to clarabel (the answer is right, but this test is about the fast
        // path agreeing with clarabel where it decides).
        let coarse =
            Source::Preset { name: "scutoid".into(), params: [("tolerance".to_string(), 5e-3)].into() };
        let scutoid = build(&coarse, [3, 3], Control::default()).expect("build").assembly;
        let pa2d = build(&Source::preset("pa2d"), [3, 3], Control::default()).expect("build").assembly;
        let hqh2 =
            build(&Source::preset("hex-quad-hex"), [2, 2], Control::default()).expect("build").assembly;
        // hqh2 held by its first column of cells only: a cantilever of curved interfaces that
        // fails at these frictions, decided by the fast path after rounds of column generation.
        let column =
            Fixed::List((0..16).flat_map(|i| (0..2).map(move |y| format!("tile_{i}_0_{y}"))).collect());
        let load = |tile: &str, f: DVec3| Load { tile: tile.into(), force: f, point: None };
        let cases = [
            (&hqh, Options::default()),
            (
                &hqh,
                Options {
                    friction: 0.2,
                    loads: vec![load("tile_9_1_1", DVec3::new(4.0, 1.0, -3.0))],
                    ..Options::default()
                },
            ),
            (&hqh, Options { lateral: [0.3, 0.1], ..Options::default() }),
            (&scutoid, Options { friction: 0.3, lateral: [0.2, 0.0], ..Options::default() }),
            (&scutoid, Options { friction: 0.05, ..Options::default() }),
            (
                &pa2d,
                Options { loads: vec![load("tile_0_1_1", DVec3::new(0.0, 2.0, -1.0))], ..Options::default() },
            ),
            (&hqh2, Options { fixed: column.clone(), friction: 0.3, ..Options::default() }),
            (&hqh2, Options { fixed: column, friction: 0.4, ..Options::default() }),
        ];
        let mut rounds = 0;
        for (k, (assembly, options)) in cases.iter().enumerate() {
            let blocks = Blocks::from_assembly(assembly).expect("blocks");
            let fast = analyse_with(&blocks, options, Control::default(), Backend::Fast).expect("fast");
            let reference =
                analyse_with(&blocks, options, Control::default(), Backend::Clarabel).expect("clarabel");
            assert!(
                fast.solver.iter().all(|s| s.status.starts_with("Solved")),
                "case {k}: the fast path fell back: {:?}",
                fast.solver
            );
            rounds += fast.solver.iter().filter(|s| s.problem.contains("(round")).count();
            assert_eq!(fast.stands, reference.stands, "case {k}");
            assert_eq!(fast.load_factor_kind, reference.load_factor_kind, "case {k}");
            if let (Some(a), Some(b)) = (fast.load_factor, reference.load_factor) {
                assert!((a - b).abs() <= 1e-6 * b.abs().max(1.0), "case {k}: {a} vs {b}");
            }
            // The least Σ|f|² over the contacts the fast path used: the same as over all of
            // them when it used all, never less when it used a subset (column generation).
            if fast.stands {
                let (a, b) = (norm2(&fast), norm2(&reference));
                let whole = fast.solver.iter().all(|s| s.unknowns == 3 * fast.contact_points + 2);
                if whole {
                    assert!((a - b).abs() <= 1e-3 * b, "case {k}: Σ|f|² {a} vs {b}");
                } else {
                    assert!(a >= (1.0 - 1e-3) * b, "case {k}: Σ|f|² {a} below the least {b}");
                }
            }
        }
        assert!(rounds > 0, "no case needed a second round of column generation");
    }
}
