//! Delaunay Lofts (thesis chapter 3) with exact topology events and conforming tiles.
//!
//! 1. The curves are sampled at initial layers; each slab between two of them starts from a
//!    fresh periodic Delaunay triangulation (spade), slabs in parallel.
//! 2. Inside a slab the triangulation is followed in z: an edge that stops being Delaunay
//!    is flipped at the height where its four sites are co-circular (bisection on the signed
//!    Voronoi edge length), and that height becomes a layer: a *topology event*.
//!    Every resulting slab has one constant triangulation.
//! 3. Slabs are halved where a Voronoi vertex path leaves its chord, or a side face's fan
//!    leaves the true bisector surface, by more than the tolerance; a slab whose
//!    triangulation stops being Delaunay inside it is swept again, finer.
//! 4. Each layer's mesh vertices are its Delaunay *diagram* faces, so triangles that are
//!    co-circular there (below and above an event) share one vertex. Each Voronoi edge of a
//!    slab sweeps one side face, used by both neighbouring tiles with opposite orientation:
//!    the tiles are conforming and fill the domain exactly.
//! 5. Path vertices are dropped where a path is straight (`decimate`) and put back where a
//!    zipped face needs them (`face_fixes`), so that every point of every tile lies within
//!    the tolerance of the exact loft and back (the contract: docs/loft.md; the independent
//!    check: tests/loft_oracle.rs).

mod delaunay;
mod symmetry;

use rustc_hash::FxHashMap as HashMap;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

use glam::{DVec2, DVec3};
use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::input::ControlCurve;
use crate::input::Domain;
use crate::job::Control;
use crate::tiles::{Assembly, TopologyEvent};
use crate::tiles::{Neighbor, Tile};
use delaunay::{add, sub, Diagram, EdgeKey, Layer, PeriodicTriangulation, VRef};

pub use crate::input::LoftOptions;

/// Relative (of the slab height) offset used to decide the structure "just after" a height.
const JUST_AFTER: f64 = 1e-6;
/// Relative (of `T`) precision of the topology event heights.
const EVENT_PRECISION: f64 = 1e-14;
/// Largest site motion (relative to the mean spacing) between two structure checks.
const SUBSTEP_MOTION: f64 = 0.05;
/// Most consecutive path vertices one chord may replace (bounds the decimation's work).
const MAX_CHORD_SKIP: usize = 48;
/// Finer sub-steps a failed sub-step is split into, and how often that may nest.
const RESTEP: u32 = 8;
const MAX_RESTEP_DEPTH: u32 = 3;
/// Deepest halving of one slab by the refinement.
const MAX_DEPTH: u32 = 12;
/// The engine's own checks sample the surface (a few heights per slab, points per
/// triangle) and aim at this fraction of the tolerance, so that what falls between the
/// samples still stays within the tolerance (the oracle in `tests/loft_oracle.rs` measures
/// the whole surface).
const TARGET: f64 = 0.9;

/// A request whose estimated slabs pass this many times the budget is refused before the
/// refinement (see [`estimated_slabs`]).
const ESTIMATE_MARGIN: f64 = 4.0;

/// The slabs the refinement has made (all threads together) and how many fit the budget.
struct Budget {
    made: AtomicUsize,
    limit: usize,
}

/// One slab: a constant triangulation between two heights.
#[derive(Clone, Debug)]
struct Slab {
    z0: f64,
    z1: f64,
    tri: Arc<PeriodicTriangulation>,
}

struct Sites<'a> {
    curves: &'a [ControlCurve],
    domain: Domain,
}

impl Sites<'_> {
    fn at(&self, z: f64) -> Vec<DVec2> {
        self.curves.iter().map(|c| c.eval(z, self.domain.thickness())).collect()
    }

    fn pos(&self, v: VRef, z: f64) -> DVec2 {
        self.curves[v.site as usize].eval(z, self.domain.thickness())
            + self.domain.lattice(v.off[0], v.off[1])
    }

    /// Whether the edge of `q` is not Delaunay at `z`, or one of its two triangles is not
    /// counter-clockwise there (the in-circle sign alone turns over with the triangle).
    fn wrong(&self, q: [VRef; 4], z: f64) -> bool {
        let p = delaunay::canonical_frame(q).map(|v| self.pos(v, z));
        delaunay::incircle(p) > 0.0 || delaunay::folded(p)
    }

    fn period(&self) -> DVec2 {
        self.domain.size.truncate()
    }
}

/// Build the tiles of one domain from control curves.
///
/// Errors: [`Error::EmptySites`]; [`Error::Curve`] for an invalid curve and
/// [`Error::CoincidentSites`] for two that meet at some height ([`check_separation`]);
/// [`Error::Input`] for a bad tolerance; [`Error::Budget`]; [`Error::Cancelled`];
/// [`Error::Geometry`] when the engine fails.
///
/// [`check_separation`]: crate::input::check_separation
pub fn build(
    domain: Domain,
    curves: &[ControlCurve],
    options: &LoftOptions,
    control: Control,
) -> Result<Assembly> {
    if curves.is_empty() {
        return Err(Error::EmptySites);
    }
    // Curves that meet leave an empty cell between them, and the sweep would step towards
    // the meeting height in ever smaller steps (37 straight curves, two of them crossing:
    // 5 s and 3 GB before a geometry error). The check also validates every curve.
    crate::input::check_separation(curves, &domain)?;
    if !(options.cocircular.is_finite() && options.cocircular >= 0.0) {
        return Err(Error::Input(format!("cocircular tolerance {} must be >= 0", options.cocircular)));
    }
    let n = curves.len();
    let spacing = (domain.width() * domain.height() / n as f64).sqrt();
    let tolerance = options.tolerance.unwrap_or(1e-3 * spacing);
    if !(tolerance.is_finite() && tolerance > 0.0) {
        return Err(Error::Input(format!("tolerance {tolerance} must be finite and > 0")));
    }
    if options.min_layers == 0 || options.min_layers > options.max_layers {
        return Err(Error::Budget {
            what: "layers".into(),
            requested: options.min_layers as u64,
            limit: options.max_layers as u64,
        });
    }
    let sites = Sites { curves, domain };
    let eps = options.cocircular * spacing;
    let t = domain.thickness();

    // Initial layers: uniform, plus every curve knot.
    let mut zs: Vec<f64> =
        (0..=options.min_layers).map(|k| t * k as f64 / options.min_layers as f64).collect();
    zs.extend(curves.iter().flat_map(ControlCurve::knots).filter(|z| *z > 0.0 && *z < t));
    zs.sort_by(f64::total_cmp);
    zs.dedup_by(|a, b| (*a - *b).abs() <= 1e-12 * t);
    if let Some(last) = zs.last_mut() {
        *last = t;
    }
    control.checkpoint(0.0)?;

    // Sweep every initial slab for topology events (progress 0 to 0.3, by slabs swept).
    let swept_count = AtomicUsize::new(0);
    let windows = zs.len().saturating_sub(1).max(1) as f64;
    let swept: Vec<Result<Vec<Slab>>> = zs
        .par_windows(2)
        .map(|w| {
            control.checkpoint(0.3 * swept_count.load(Ordering::Relaxed) as f64 / windows)?;
            let slabs = sweep(&sites, w[0], w[1], eps);
            swept_count.fetch_add(1, Ordering::Relaxed);
            slabs
        })
        .collect();
    let mut slabs = Vec::new();
    for s in swept {
        slabs.extend(s?);
    }
    control.checkpoint(0.3)?;

    // Refine slabs whose Voronoi vertex paths leave their chords. Budget: the layers, and
    // the side-face triangles before decimation, 24 per site and slab (a layer's 3n
    // Voronoi edges, each a face of two tiles drawn as a fan of four triangles): a bound on
    // the tiles' side triangles, so a loft within it is within the output budget too.
    let per_slab = 2 * 3 * 4 * n as u64;
    let budget = Budget {
        made: AtomicUsize::new(0),
        limit: options
            .max_layers
            .min(usize::try_from(options.max_triangles / per_slab).unwrap_or(usize::MAX)),
    };
    let over_budget = |requested: u64, how: &str| {
        if requested > options.max_layers as u64 {
            Error::Budget { what: format!("layers ({how})"), requested, limit: options.max_layers as u64 }
        } else {
            Error::Budget {
                what: format!("triangles before decimation ({how}; {per_slab} per layer)"),
                requested: requested * per_slab,
                limit: options.max_triangles,
            }
        }
    };
    // A request far past the budget is refused before the refinement, on an estimate (two
    // levels of the refinement's path and fan checks on every slab): past four times the
    // budget, a margin over the estimate's error (0.65-1.6x of the count made on the presets,
    // examples and random sets). The refinement below stops at the budget itself.
    // A sample of 64 slabs first (the whole estimate costs about a tenth of a 1000-site
    // loft); only a sample that comes near the margin is checked on every slab.
    let limit = budget.limit as f64;
    let sampled = estimated_slabs(&sites, &slabs, TARGET * tolerance, eps, slabs.len().div_ceil(64));
    if sampled > 0.5 * ESTIMATE_MARGIN * limit {
        let estimate = estimated_slabs(&sites, &slabs, TARGET * tolerance, eps, 1);
        if estimate > ESTIMATE_MARGIN * limit {
            return Err(over_budget(estimate.ceil() as u64, "estimated"));
        }
    }
    // The slabs made are counted across threads, so a request past the budget stops as soon
    // as it is known to be one, not after the whole refinement: the count in the error is
    // then a lower bound.
    // Progress 0.3 to 0.5, by slabs refined.
    let refined_count = AtomicUsize::new(0);
    let to_refine = slabs.len().max(1) as f64;
    let refined: Vec<Result<Vec<Slab>>> = slabs
        .into_par_iter()
        .map(|s| {
            control.checkpoint(0.3 + 0.2 * refined_count.load(Ordering::Relaxed) as f64 / to_refine)?;
            let mut out = Vec::new();
            refine(&sites, s, TARGET * tolerance, eps, 0, &budget, &mut out)?;
            refined_count.fetch_add(1, Ordering::Relaxed);
            Ok(out)
        })
        .collect();
    if budget.made.load(Ordering::Relaxed) > budget.limit {
        return Err(over_budget(budget.limit as u64 + 1, "at least"));
    }
    let mut slabs: Vec<Slab> = Vec::new();
    for r in refined {
        slabs.extend(r?);
    }
    control.checkpoint(0.5)?;

    let layers = LayerDiagrams::new(&sites, &slabs, eps)?;
    control.checkpoint(0.7)?;
    let events = layers.events(&sites, &slabs, eps)?;

    let mut keep = decimate(&slabs, &layers, TARGET * tolerance);
    // Every decision about a path vertex is made the same for its whole orbit under the
    // symmetries of the curves, so tiles of one orbit come out congruent (symmetry.rs).
    let symmetry = symmetry::Symmetry::detect(&sites);
    let orbits: Vec<Vec<u32>> = if symmetry.order() > 1 {
        slabs.par_iter().map(|s| symmetry.orbits(&s.tri)).collect()
    } else {
        Vec::new()
    };
    symmetry::symmetrize(&mut keep, &orbits);
    let corners = corners_by_site(&slabs, n);
    // Put back the path vertices that a side face needs to stay within the tolerance of the
    // true surface (decimation judges each path alone); only vertices are added, so this
    // ends, and the set added does not depend on the order of the tiles.
    // The first pass checks every tile; later passes only the tiles around a vertex put back.
    // Progress 0.7 to 0.8 over the first pass (the later ones are small).
    let mut dirty: Vec<u32> = (0..n as u32).collect();
    let mut first_pass = true;
    // Per tile, the steps of its faces checked so far: a step's verdict is a function of its
    // corners (and the face's run), so later passes check only the steps that a vertex put
    // back has made (without it every pass re-measured every face: 38 of the 54 ms of a 4 x 4
    // hex-quad-hex).
    let checked_steps: Vec<std::sync::Mutex<StepVerdicts>> =
        (0..n).map(|_| std::sync::Mutex::new(StepVerdicts::default())).collect();
    loop {
        control.checkpoint(if first_pass { 0.7 } else { 0.8 })?;
        let checked = AtomicUsize::new(0);
        let fixes: Vec<Result<Vec<(u32, u32)>>> = dirty
            .par_iter()
            .map(|&a| {
                if first_pass {
                    control
                        .checkpoint(0.7 + 0.1 * checked.fetch_add(1, Ordering::Relaxed) as f64 / n as f64)?;
                }
                let mut verdicts = checked_steps[a as usize].lock().unwrap_or_else(|e| e.into_inner());
                face_fixes(&sites, &slabs, &layers, &keep, &corners, a, TARGET * tolerance, &mut verdicts)
            })
            .collect();
        first_pass = false;
        let mut changed = false;
        let mut next = Vec::new();
        for f in fixes {
            for (s, t) in f? {
                if !std::mem::replace(&mut keep[s as usize][t as usize], true) {
                    changed = true;
                    next.extend(slabs[s as usize].tri.triangles[t as usize].iter().map(|v| v.site));
                }
            }
        }
        for (s, t) in symmetry::symmetrize(&mut keep, &orbits) {
            changed = true;
            next.extend(slabs[s as usize].tri.triangles[t as usize].iter().map(|v| v.site));
        }
        next.sort_unstable();
        next.dedup();
        dirty = next;
        if !changed {
            break;
        }
    }
    // Progress 0.8 to 1, by tiles made.
    control.checkpoint(0.8)?;
    let made = AtomicUsize::new(0);
    let tiles: Vec<Result<Tile>> = (0..n)
        .into_par_iter()
        .map(|a| {
            control.checkpoint(0.8 + 0.2 * made.load(Ordering::Relaxed) as f64 / n.max(1) as f64)?;
            let tile = tile(&sites, &slabs, &layers, &keep, &corners, a as u32);
            made.fetch_add(1, Ordering::Relaxed);
            tile
        })
        .collect();
    let tiles = tiles.into_iter().collect::<Result<Vec<_>>>()?;
    control.checkpoint(1.0)?;
    Ok(Assembly { domain, tiles, grid: [1, 1], events, layers: layers.z.clone() })
}

/// Follow the triangulation from `z0` to `z1`, splitting at every topology event.
fn sweep(sites: &Sites, z0: f64, z1: f64, eps: f64) -> Result<Vec<Slab>> {
    // An edge that flips and flips back between two checks leaves the end of the sweep
    // non-Delaunay: then the slab is swept again with finer sub-steps.
    let mut last = None;
    for fineness in [1, 8, 64, 512] {
        let slabs = sweep_with(sites, z0, z1, eps, fineness)?;
        let end = sites.at(z1);
        let layer = Layer { sites: &end, period: sites.period() };
        let tri = &slabs.last().expect("a sweep yields at least one slab").tri;
        // A folded end (a triangle clockwise) is no triangulation at all: never kept.
        if !tri.is_counter_clockwise(&layer) {
            continue;
        }
        let delaunay = tri
            .undirected_edges()
            .into_iter()
            .all(|(t, k)| !tri.violates(&layer, t, k) || tri.edge_length(&layer, t, k) >= -eps);
        if delaunay {
            return Ok(slabs);
        }
        last = Some(slabs);
    }
    last.ok_or_else(|| Error::Geometry(format!("cannot follow the Delaunay structure from z = {z0} to {z1}")))
}

/// [`sweep`] with `fineness` times more structure checks than the site motion asks for.
fn sweep_with(sites: &Sites, z0: f64, z1: f64, eps: f64, fineness: usize) -> Result<Vec<Slab>> {
    let period = sites.period();
    let start = sites.at(z0);
    let mut tri = PeriodicTriangulation::delaunay(&Layer { sites: &start, period }, z0, eps)?;
    let delta = JUST_AFTER * (z1 - z0);
    let after = sites.at(z0 + delta);
    tri.resolve_cocircular(&Layer { sites: &after, period }, Some((&Layer { sites: &start, period }, eps)));
    let precision = EVENT_PRECISION * sites.domain.thickness();
    let mut out = Vec::new();
    let mut zc = z0;
    // Every edge is Delaunay just after `zc`: roots are searched above `lo_start`.
    let mut lo_start = z0;
    // Check the structure at sub-steps small against the site spacing, so an edge that
    // flips and flips back inside one initial slab is still seen.
    let n = sites.curves.len() as f64;
    let spacing = (period.x * period.y / n).sqrt();
    let motion = (1..=8)
        .map(|k| {
            let (a, b) = (
                sites.at(z0 + (z1 - z0) * f64::from(k - 1) / 8.0),
                sites.at(z0 + (z1 - z0) * f64::from(k) / 8.0),
            );
            a.iter().zip(&b).map(|(p, q)| (*p - *q).length()).fold(0.0, f64::max)
        })
        .sum::<f64>();
    let substeps = ((motion / (SUBSTEP_MOTION * spacing)).ceil() as usize).clamp(1, 4096) * fineness;
    let delta_step = JUST_AFTER * (z1 - z0) / substeps as f64;
    // Targets still to reach, the nearest last; a sub-step whose events leave the
    // triangulation non-Delaunay just after (an edge that flipped and flipped back between
    // two checks) is re-run from its start in finer sub-steps.
    let mut targets: Vec<(f64, u32)> =
        (1..=substeps).rev().map(|k| (z0 + (z1 - z0) * k as f64 / substeps as f64, 0)).collect();
    if let Some(first) = targets.first_mut() {
        first.0 = z1;
    }
    let mut checkpoint = (tri.clone(), zc, lo_start, out.len());
    let budget = (64 * sites.curves.len() + 4096) * substeps.min(64);
    for _ in 0..budget {
        let Some(&(target, depth)) = targets.last() else {
            out.push(Slab { z0: zc, z1, tri: Arc::new(tri) });
            return Ok(out);
        };
        let top = sites.at(target);
        let top_layer = Layer { sites: &top, period };
        let mut first: Option<f64> = None;
        let mut immediate = false;
        // A triangle turned clockwise at the target hides the edge that went wrong before
        // it: its in-circle sign turns over with it, so the edge can test Delaunay again at
        // the target (sites passing very close: fuzzing). Then every edge also asks whether
        // its triangles stay counter-clockwise, and the event is where either first fails.
        let folds = !tri.is_counter_clockwise(&top_layer);
        for (t, k) in tri.undirected_edges() {
            let Some((q, _)) = tri.quad(t, k) else { continue };
            let violates = top_layer.incircle(q) > 0.0;
            if !(violates || folds && sites.wrong(q, target)) {
                continue;
            }
            // Sites that stay co-circular (within the tolerance) are no event: the diagram
            // merges them at every layer, whatever diagonal the triangulation holds.
            if violates
                && tri.edge_length(&top_layer, t, k) >= -eps
                && delaunay::voronoi_edge_length(q.map(|v| sites.pos(v, lo_start))).abs() <= eps
                && !(folds && delaunay::folded(delaunay::canonical_frame(q).map(|v| sites.pos(v, target))))
            {
                continue;
            }
            // Bisection for the event height: right at lo, wrong at hi.
            let (mut lo, mut hi) = (lo_start.min(target), target);
            if sites.wrong(q, lo) {
                // Just resolved at lo (rounding says "inside" at the event itself).
                lo = (lo + delta_step).min(target);
                if sites.wrong(q, lo) {
                    immediate = true;
                    break;
                }
            }
            while hi - lo > precision {
                let mid = 0.5 * (lo + hi);
                if !sites.wrong(q, mid) {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            let root = 0.5 * (lo + hi);
            first = Some(first.map_or(root, |f: f64| f.min(root)));
        }
        if immediate {
            // An edge is already wrong where the sub-step began: redo it finer.
            if depth >= MAX_RESTEP_DEPTH {
                // Two events closer than the bisection can part: resolve them together here.
                if lo_start > zc {
                    // A step that flipped nothing extends the slab before it: an edge no flip
                    // repairs (sites passing very close) steps here many times, and a slab
                    // per step held 2.7 GB for 36 sites (fuzzing).
                    match out.last_mut() {
                        Some(last) if last.z1 == zc && *last.tri == tri => last.z1 = lo_start,
                        _ => out.push(Slab { z0: zc, z1: lo_start, tri: Arc::new(tri.clone()) }),
                    }
                    zc = lo_start;
                }
                let just_after = sites.at(lo_start + delta_step);
                let after = Layer { sites: &just_after, period };
                tri.make_delaunay(&after);
                if !tri.is_counter_clockwise(&after) {
                    // Flips cannot unfold a triangulation: stepping on would only creep to
                    // the event budget (O(n) per step).
                    return Err(Error::Geometry(format!(
                        "the Delaunay triangulation folds at z = {lo_start} (sites passing too close to be followed)"
                    )));
                }
                lo_start += delta_step;
                checkpoint = (tri.clone(), zc, lo_start, out.len());
                continue;
            }
            let start = checkpoint.1.max(checkpoint.2);
            (tri, zc, lo_start) = (checkpoint.0.clone(), checkpoint.1, checkpoint.2);
            out.truncate(checkpoint.3);
            targets.pop();
            for k in (1..=RESTEP).rev() {
                targets.push((start + (target - start) * f64::from(k) / f64::from(RESTEP), depth + 1));
            }
            continue;
        }
        let Some(ze) = first.filter(|ze| z1 - ze > precision) else {
            targets.pop();
            checkpoint = (tri.clone(), zc, lo_start, out.len());
            continue;
        };
        out.push(Slab { z0: zc, z1: ze, tri: Arc::new(tri.clone()) });
        let just_after = sites.at(ze + delta_step);
        let at = sites.at(ze);
        tri.resolve_cocircular(
            &Layer { sites: &just_after, period },
            Some((&Layer { sites: &at, period }, eps)),
        );
        zc = ze;
        lo_start = ze;
    }
    Err(Error::Geometry(format!("too many topology events between z = {z0} and z = {z1}")))
}

/// Halve `slab` until every Voronoi vertex path is within `tolerance` of its chord, every
/// side face's fan is within `tolerance` of the true bisector surface (checked at a quarter
/// and three quarters of the slab, where the fan's twist error peaks), and no Voronoi edge is
/// degenerate at both ends while alive in between.
///
/// A slab whose triangulation is not Delaunay inside it (an edge that flipped and flipped
/// back between two checks of the sweep: its Voronoi edge would turn inside out, a fin on
/// the tile) is swept again, finer.
fn refine(
    sites: &Sites,
    slab: Slab,
    tolerance: f64,
    eps: f64,
    depth: u32,
    budget: &Budget,
    out: &mut Vec<Slab>,
) -> Result<()> {
    if budget.made.load(Ordering::Relaxed) > budget.limit {
        // Past the budget (the caller names it): stop here.
        return Ok(());
    }
    if depth < MAX_DEPTH && missed_event(sites, &slab, eps) {
        let parts = sweep_with(sites, slab.z0, slab.z1, eps, 64)?;
        if parts.len() > 1 || parts[0].tri.triangles != slab.tri.triangles {
            for part in parts {
                refine(sites, part, tolerance, eps, depth + 1, budget, out)?;
            }
            return Ok(());
        }
    }
    let zm = 0.5 * (slab.z0 + slab.z1);
    let needs_split = depth < MAX_DEPTH && {
        let period = sites.period();
        let h = slab.z1 - slab.z0;
        let (p0, pm, p1) = (sites.at(slab.z0), sites.at(zm), sites.at(slab.z1));
        let (l0, lm, l1) =
            (Layer { sites: &p0, period }, Layer { sites: &pm, period }, Layer { sites: &p1, period });
        let deviates = slab.tri.triangles.iter().any(|t| {
            let chord = 0.5 * (l0.circumcentre(t) + l1.circumcentre(t));
            (lm.circumcentre(t) - chord).length() > tolerance
        });
        deviates
            || slab.tri.undirected_edges().into_iter().any(|(t, k)| {
                slab.tri.edge_length(&l0, t, k).abs() <= eps
                    && slab.tri.edge_length(&l1, t, k).abs() <= eps
                    && slab.tri.edge_length(&lm, t, k).abs() > eps
            })
            || [0.25, 0.75].into_iter().any(|tau| {
                let pz = sites.at(slab.z0 + tau * h);
                let over = fan_errors(&slab.tri, [l0, l1, Layer { sites: &pz, period }], tau, eps)
                    .any(|e| e > tolerance);
                over
            })
    };
    if needs_split {
        let lower = Slab { z0: slab.z0, z1: zm, tri: slab.tri.clone() };
        let upper = Slab { z0: zm, z1: slab.z1, tri: slab.tri };
        refine(sites, lower, tolerance, eps, depth + 1, budget, out)?;
        refine(sites, upper, tolerance, eps, depth + 1, budget, out)?;
    } else {
        budget.made.fetch_add(1, Ordering::Relaxed);
        out.push(slab);
    }
    Ok(())
}

/// Per Voronoi edge of `tri`, the [`Fan::error`] of its side face over a slab whose bottom,
/// top and fraction `tau` are the layers `[l0, l1, lz]`.
fn fan_errors<'a>(
    tri: &'a PeriodicTriangulation,
    [l0, l1, lz]: [Layer<'a>; 3],
    tau: f64,
    eps: f64,
) -> impl Iterator<Item = f64> + 'a {
    tri.undirected_edges().into_iter().filter_map(move |(t, k)| {
        let (q, _) = tri.quad(t, k)?;
        let ends = |l: &Layer| {
            let [a, b, c, d] = q.map(|v| l.pos(v));
            (delaunay::circumcentre(a, b, c), delaunay::circumcentre(a, d, b))
        };
        let collapsed = |l: &Layer| delaunay::voronoi_edge_length(q.map(|v| l.pos(v))).abs() <= eps;
        let fan = Fan { bottom: ends(&l0), top: ends(&l1), truth: ends(&lz) };
        Some(fan.error(tau, collapsed(&l0), collapsed(&l1)))
    })
}

/// How many slabs the refinement will cut `slabs` into, estimated from two of its checks on
/// each slab and on its two halves: the vertex paths' distance from their chords at the
/// middle, and the fans' distance from the true faces at a quarter and three quarters.
/// Each error is fitted as `a h + b h^2` in the slab height `h` from the two levels (a path's
/// deviation is quadratic, a fan's twist error linear), and a slab needs the `k` pieces
/// that bring that model within `tolerance` (no more than the halves' error would need if
/// it only fell linearly from there, for an error that falls faster), at most what the
/// refinement's depth allows. The model's pieces are uniform where the refinement's
/// bisection adapts, and the missed-event and collapse checks are not modelled: the caller
/// refuses only far past the budget. Every `every`-th slab is measured, the rest extrapolated.
fn estimated_slabs(sites: &Sites, slabs: &[Slab], tolerance: f64, eps: f64, every: usize) -> f64 {
    let period = sites.period();
    // Largest path and fan errors over the slab z0..z1 of the triangulation `tri`.
    let errors = |tri: &PeriodicTriangulation, z0: f64, z1: f64| -> [f64; 2] {
        let at = |f: f64| sites.at(z0 + f * (z1 - z0));
        let (p0, pm, p1) = (at(0.0), at(0.5), at(1.0));
        let (l0, lm, l1) =
            (Layer { sites: &p0, period }, Layer { sites: &pm, period }, Layer { sites: &p1, period });
        let path = tri
            .triangles
            .iter()
            .map(|t| (lm.circumcentre(t) - 0.5 * (l0.circumcentre(t) + l1.circumcentre(t))).length())
            .fold(0.0, f64::max);
        let fan = [0.25, 0.75]
            .into_iter()
            .map(|tau| {
                let pz = at(tau);
                let worst =
                    fan_errors(tri, [l0, l1, Layer { sites: &pz, period }], tau, eps).fold(0.0, f64::max);
                worst
            })
            .fold(0.0, f64::max);
        [path, fan]
    };
    // Pieces for an error e0 at the slab's height and e1 at half of it.
    let pieces = |e0: f64, e1: f64| -> f64 {
        let quadratic = (2.0 * (e0 - 2.0 * e1)).max(0.0);
        let linear = (4.0 * e1 - e0).clamp(0.0, e0);
        // Smallest k with linear / k + quadratic / k^2 <= tolerance.
        (linear + (linear * linear + 4.0 * tolerance * quadratic).sqrt()) / (2.0 * tolerance)
    };
    let measured: Vec<f64> = slabs
        .par_iter()
        .step_by(every.max(1))
        .map(|s| {
            let zm = 0.5 * (s.z0 + s.z1);
            let whole = errors(&s.tri, s.z0, s.z1);
            let (lower, upper) = (errors(&s.tri, s.z0, zm), errors(&s.tri, zm, s.z1));
            (0..2)
                .map(|i| {
                    let half = lower[i].max(upper[i]);
                    pieces(whole[i], half).min(2.0 * (half / tolerance).max(1.0))
                })
                .fold(1.0, f64::max)
                .min(f64::from(1u32 << MAX_DEPTH))
        })
        .collect();
    measured.iter().sum::<f64>() * slabs.len() as f64 / measured.len().max(1) as f64
}

/// Whether an edge of the slab's triangulation stops being Delaunay (by more than the
/// co-circularity tolerance `eps`) at a quarter, half or three quarters of the slab.
fn missed_event(sites: &Sites, slab: &Slab, eps: f64) -> bool {
    let period = sites.period();
    [0.25, 0.5, 0.75].into_iter().any(|tau| {
        let p = sites.at(slab.z0 + tau * (slab.z1 - slab.z0));
        let layer = Layer { sites: &p, period };
        slab.tri
            .undirected_edges()
            .into_iter()
            .any(|(t, k)| slab.tri.violates(&layer, t, k) && slab.tri.edge_length(&layer, t, k) < -eps)
    })
}

/// One side face over one slab as the mesh draws it: the Voronoi edge's ends `(P, R)` at the
/// bottom and the top, joined by a fan around the average of the four (see
/// [`quad_triangles`]), against the true edge `truth` at a height inside the slab.
struct Fan {
    bottom: (DVec2, DVec2),
    top: (DVec2, DVec2),
    truth: (DVec2, DVec2),
}

impl Fan {
    /// Largest horizontal distance, at the fraction `tau` of the slab, between the fan's slice
    /// and the true Voronoi edge: the slice is a polyline whose vertices lie on the fan's
    /// edges, and the distance to a segment is convex, so its vertices bound it. The ends
    /// are compared with the true ends (so the true edge is also within the bound of the
    /// slice).
    fn error(&self, tau: f64, bottom_collapsed: bool, top_collapsed: bool) -> f64 {
        let ((p0, r0), (p1, r1), (p, r)) = (self.bottom, self.top, self.truth);
        let seg = |x: DVec2| segment_distance(x, p, r);
        let (lp, lr) = (p0.lerp(p1, tau), r0.lerp(r1, tau));
        let ends = (lp - p).length().max((lr - r).length());
        if bottom_collapsed || top_collapsed {
            // One triangle: its slice is the segment between the two ends.
            return ends;
        }
        let m = 0.25 * (p0 + r0 + p1 + r1);
        let (a, b, s) = if tau <= 0.5 { (p0, r0, 2.0 * tau) } else { (p1, r1, 2.0 * (1.0 - tau)) };
        ends.max(seg(a.lerp(m, s))).max(seg(b.lerp(m, s)))
    }
}

/// Distance from `x` to the segment `a..b`.
fn segment_distance(x: DVec2, a: DVec2, b: DVec2) -> f64 {
    let d = b - a;
    let w = ((x - a).dot(d) / d.length_squared().max(f64::MIN_POSITIVE)).clamp(0.0, 1.0);
    (x - (a + d * w)).length()
}

/// A layer's diagram faces, the map of the slab below onto them (inner layers), and the map
/// of the slab above (or, for the top layer, below).
type LayerMaps = (Vec<delaunay::DiagramFace>, Option<Vec<(u32, [i32; 2])>>, Vec<(u32, [i32; 2])>);

/// A mesh vertex as a tile sees it: layer, diagram face, lattice shift into the tile's frame.
type Corner = (u32, u32, [i32; 2]);

/// The Delaunay diagram of every layer, and for every slab which diagram face each of its
/// triangles maps to at its bottom and its top.
struct LayerDiagrams {
    z: Vec<f64>,
    faces: Vec<Vec<delaunay::DiagramFace>>,
    /// Per slab: per triangle, `(face, shift)` at the bottom layer.
    bottom: Vec<Vec<(u32, [i32; 2])>>,
    /// Per slab: per triangle, `(face, shift)` at the top layer.
    top: Vec<Vec<(u32, [i32; 2])>>,
    /// `(W, H)`.
    period: DVec2,
}

impl LayerDiagrams {
    fn new(sites: &Sites, slabs: &[Slab], eps: f64) -> Result<Self> {
        let mut z: Vec<f64> = slabs.iter().map(|s| s.z0).collect();
        z.push(slabs.last().map_or(0.0, |s| s.z1));
        let period = sites.period();
        // Layer k: the diagram of the slab above (the last layer: below), and the map of the
        // other slab's triangles onto it by canonical polygon.
        let per_layer: Vec<Result<LayerMaps>> = (0..z.len())
            .into_par_iter()
            .map(|k| {
                let pts = sites.at(z[k]);
                let layer = Layer { sites: &pts, period };
                let primary = if k < slabs.len() { &slabs[k].tri } else { &slabs[k - 1].tri };
                if !(k > 0 && k < slabs.len()) || slabs[k - 1].tri.triangles == slabs[k].tri.triangles {
                    let d = Diagram::new(primary, &layer, eps)?;
                    let other = (k > 0 && k < slabs.len()).then(|| d.of_triangle.clone());
                    return Ok((d.faces, other, d.of_triangle));
                }
                // Below and above must agree on the co-circular polygons; a polygon right at
                // the tolerance may not, so tighter and looser tolerances are tried in turn.
                let mut attempt = None;
                for factor in [1.0, 1e-3, 1e3, 1e-6] {
                    let d = Diagram::new(primary, &layer, eps * factor)?;
                    let below = Diagram::new(&slabs[k - 1].tri, &layer, eps * factor)?;
                    let index: HashMap<&[VRef], u32> =
                        d.faces.iter().enumerate().map(|(i, f)| (f.cycle.as_slice(), i as u32)).collect();
                    let map: Option<Vec<(u32, [i32; 2])>> = below
                        .of_triangle
                        .iter()
                        .map(|&(face, shift)| {
                            index.get(below.faces[face as usize].cycle.as_slice()).map(|&i| (i, shift))
                        })
                        .collect();
                    if let Some(map) = map {
                        attempt = Some((d, map));
                        break;
                    }
                }
                let (d, map) = attempt.ok_or_else(|| {
                    Error::Geometry(format!(
                        "Delaunay diagrams below and above z = {} disagree at every co-circularity tolerance",
                        z[k]
                    ))
                })?;
                let other = Some(map);
                Ok((d.faces, other, d.of_triangle))
            })
            .collect();
        let mut faces = Vec::with_capacity(z.len());
        let mut bottom = vec![Vec::new(); slabs.len()];
        let mut top = vec![Vec::new(); slabs.len()];
        for (k, r) in per_layer.into_iter().enumerate() {
            let (f, other, own) = r?;
            faces.push(f);
            if k < slabs.len() {
                bottom[k] = own;
                if let Some(map) = other {
                    top[k - 1] = map;
                }
            } else {
                top[k - 1] = own;
            }
        }
        Ok(Self { z, faces, bottom, top, period })
    }

    fn position(&self, c: Corner, period: DVec2) -> DVec3 {
        let (layer, face, shift) = c;
        let centre = self.faces[layer as usize][face as usize].centre
            + period * DVec2::new(f64::from(shift[0]), f64::from(shift[1]));
        centre.extend(self.z[layer as usize])
    }

    /// Layers whose triangulations below and above differ, with their co-circular polygons.
    /// A polygon of layer `k` is an event when it is a face of neither the diagram just
    /// below nor the one just above (both taken inside their slabs): sites that stay
    /// co-circular through a layer (rotation centres of p4, Cairo) are no event.
    fn events(&self, sites: &Sites, slabs: &[Slab], eps: f64) -> Result<Vec<TopologyEvent>> {
        let period = sites.period();
        let interior = |s: &Slab| -> Result<std::collections::HashSet<Vec<VRef>>> {
            let pts = sites.at(0.5 * (s.z0 + s.z1));
            let d = Diagram::new(&s.tri, &Layer { sites: &pts, period }, eps)?;
            Ok(d.faces.into_iter().map(|f| f.cycle).collect())
        };
        let mut out = Vec::new();
        for k in 1..slabs.len() {
            let (below, above) = (&slabs[k - 1].tri, &slabs[k].tri);
            if below.triangles == above.triangles || !self.faces[k].iter().any(|f| f.cycle.len() >= 4) {
                continue;
            }
            let (under, over) = (interior(&slabs[k - 1])?, interior(&slabs[k])?);
            for f in &self.faces[k] {
                if f.cycle.len() >= 4 && !under.contains(&f.cycle) && !over.contains(&f.cycle) {
                    let mut s: Vec<usize> = f.cycle.iter().map(|v| v.site as usize).collect();
                    s.sort_unstable();
                    out.push(TopologyEvent { z: self.z[k], valence: f.cycle.len(), sites: s });
                }
            }
        }
        Ok(out)
    }
}

/// Which path vertices the mesh keeps: `keep[s][t]` says whether triangle `t` of slab `s`
/// keeps its Voronoi vertex at the top of the slab. A vertex inside a path may go when the
/// triangle is not co-circular with another there, its three neighbours are the same below
/// and above (no face starts or ends there), and the path stays within `tolerance` of the
/// chord that replaces it. The decision is per path, so every tile sees the same vertices.
fn decimate(slabs: &[Slab], layers: &LayerDiagrams, tolerance: f64) -> Vec<Vec<bool>> {
    let mut keep: Vec<Vec<bool>> = slabs.iter().map(|s| vec![true; s.tri.triangles.len()]).collect();
    // The same triangle in the next slab, if it continues there.
    let next_of = |s: usize, t: u32| -> Option<u32> {
        let next = slabs.get(s + 1)?;
        let tri = slabs[s].tri.triangles[t as usize];
        let (t2, _) = next.tri.edge(EdgeKey::of(tri[0], tri[1]))?;
        (next.tri.triangles[t2 as usize] == tri).then_some(t2)
    };
    let removable = |s: usize, t: u32, t2: u32| -> bool {
        let layer = s + 1;
        let (fa, _) = layers.top[s][t as usize];
        let (fb, _) = layers.bottom[s + 1][t2 as usize];
        layers.faces[layer][fa as usize].cycle.len() == 3
            && fa == fb
            && (0..3u8)
                .all(|k| slabs[s].tri.quad(t, k).map(|q| q.0) == slabs[s + 1].tri.quad(t2, k).map(|q| q.0))
    };
    // Paths start where a triangle does not continue from the slab below.
    let starts: Vec<(usize, u32)> = (0..slabs.len())
        .flat_map(|s| (0..slabs[s].tri.triangles.len() as u32).map(move |t| (s, t)))
        .filter(|&(s, t)| {
            s == 0 || {
                let tri = slabs[s].tri.triangles[t as usize];
                let below = &slabs[s - 1].tri;
                below
                    .edge(EdgeKey::of(tri[0], tri[1]))
                    .is_none_or(|(t0, _)| below.triangles[t0 as usize] != tri)
            }
        })
        .collect();
    let dropped: Vec<Vec<(usize, u32)>> = starts
        .par_iter()
        .map(|&(s0, t0)| {
            // Walk the path of this triangle: positions at its layers in its own frame.
            let mut path: Vec<(usize, u32)> = vec![(s0, t0)];
            while let Some(&(s, t)) = path.last() {
                match next_of(s, t) {
                    Some(t2) => path.push((s + 1, t2)),
                    None => break,
                }
            }
            let pos = |i: usize| -> DVec3 {
                // Vertex at the top of path element i, in the triangle's canonical frame.
                let (s, t) = path[i];
                let (face, u) = layers.top[s][t as usize];
                layers.position((s as u32 + 1, face, u), layers.period)
            };
            let mut anchor = {
                let (face, u) = layers.bottom[s0][t0 as usize];
                layers.position((s0 as u32, face, u), layers.period)
            };
            let mut pending: Vec<DVec3> = Vec::new();
            let mut out = Vec::new();
            for i in 0..path.len().saturating_sub(1) {
                let (s, t) = path[i];
                let (_, t2) = path[i + 1];
                let here = pos(i);
                let fits = removable(s, t, t2) && {
                    let d = pos(i + 1) - anchor;
                    // Horizontal distance at the vertex's own height (a path that moves fast
                    // sideways is far from its chord even when the chord passes near in 3D).
                    pending.iter().chain(std::iter::once(&here)).all(|p| {
                        let w = ((p.z - anchor.z) / d.z.max(f64::MIN_POSITIVE)).clamp(0.0, 1.0);
                        (p.truncate() - (anchor + d * w).truncate()).length() <= tolerance
                    })
                };
                if fits && pending.len() < MAX_CHORD_SKIP {
                    out.push((s, t));
                    pending.push(here);
                } else {
                    anchor = here;
                    pending.clear();
                }
            }
            out
        })
        .collect();
    for (s, t) in dropped.into_iter().flatten() {
        keep[s][t as usize] = false;
    }
    keep
}

/// For each site, the `(slab, triangle, corner)` triples where it is a triangle corner.
fn corners_by_site(slabs: &[Slab], n: usize) -> Vec<Vec<(u32, u32, u8)>> {
    let mut out = vec![Vec::new(); n];
    for (s, slab) in slabs.iter().enumerate() {
        for (t, tri) in slab.tri.triangles.iter().enumerate() {
            for k in 0..3 {
                out[tri[k].site as usize].push((s as u32, t as u32, k as u8));
            }
        }
    }
    out
}

/// The quad swept by one Voronoi edge in one slab, as seen by the tile on its left:
/// `[A1, A2, B2, B1]` (bottom from `f1` to `f2`, counter-clockwise around the tile, then top),
/// and `centre`, the corner standing for its midpoint. Returns its triangles, outward for that
/// tile: a fan around the midpoint (the bilinear patch's centre), so no diagonal is chosen and
/// congruent tiles stay congruent; one triangle where an end has collapsed to a point.
fn quad_triangles(q: [Corner; 4], centre: Corner) -> Vec<[Corner; 3]> {
    let [a1, a2, b2, b1] = q;
    match (a1 == a2, b1 == b2) {
        (true, true) => Vec::new(),
        (true, false) => vec![[a1, b2, b1]],
        (false, true) => vec![[a1, a2, b2]],
        (false, false) => vec![[a1, a2, centre], [a2, b2, centre], [b2, b1, centre], [b1, a1, centre]],
    }
}

/// The side faces of tile `a`: each half-edge `a -> b` followed through consecutive slabs
/// while its two triangles stay the same (a run), in a deterministic order.
fn runs(slabs: &[Slab], corners: &[Vec<(u32, u32, u8)>], a: u32) -> Result<Vec<Run>> {
    let mut open: HashMap<EdgeKey, Run> = HashMap::default();
    let mut runs: Vec<Run> = Vec::new();
    for &(s, t, k) in &corners[a as usize] {
        let tri = &slabs[s as usize].tri;
        let Some(([va, b, _c, _d], (t1, k1))) = tri.quad(t, k) else {
            return Err(Error::Geometry(format!("tile {a}: open triangulation in slab {s}")));
        };
        let s2 = sub([0, 0], tri.triangles[t as usize][k as usize].off);
        let s1 = sub(b.off, tri.triangles[t1 as usize][k1 as usize].off);
        let f2 = tri.triangles[t as usize].map(|v| VRef { site: v.site, off: add(v.off, s2) });
        let f1 = tri.triangles[t1 as usize].map(|v| VRef { site: v.site, off: add(v.off, s1) });
        let key = EdgeKey::of(va, b);
        let primary = key < key.twin();
        let element = Element { slab: s, t, k, t1, k1, s1, s2 };
        match open.get_mut(&key) {
            Some(run) if run.f1 == f1 && run.f2 == f2 && run.last_slab + 1 == s => {
                run.elements.push(element);
                run.last_slab = s;
            }
            _ => {
                if let Some(done) = open.remove(&key) {
                    runs.push(done);
                }
                open.insert(key, Run { b, f1, f2, primary, last_slab: s, elements: vec![element] });
            }
        }
    }
    let mut rest: Vec<(EdgeKey, Run)> = open.into_iter().collect();
    rest.sort_by_key(|(k, r)| (r.elements[0].slab, *k));
    runs.extend(rest.into_iter().map(|(_, r)| r));
    Ok(runs)
}

/// A vertex of a run's chain and the path element `(slab, triangle)` whose top it is (`None`
/// for the run's bottom vertex).
type ChainVertex = (Corner, Option<(u32, u32)>);

impl Run {
    /// The run's two chains, bottom to top, with every path vertex: `f1` (left, as seen from
    /// outside) and `f2` (right).
    fn chains(&self, layers: &LayerDiagrams) -> [Vec<ChainVertex>; 2] {
        let first = &self.elements[0];
        let at = |map: &Vec<(u32, [i32; 2])>, layer: u32, tri: u32, shift: [i32; 2]| -> Corner {
            let (face, u) = map[tri as usize];
            (layer, face, add(u, shift))
        };
        let bottom = &layers.bottom[first.slab as usize];
        let mut left = vec![(at(bottom, first.slab, first.t1, first.s1), None)];
        let mut right = vec![(at(bottom, first.slab, first.t, first.s2), None)];
        for e in &self.elements {
            let top = &layers.top[e.slab as usize];
            left.push((at(top, e.slab + 1, e.t1, e.s1), Some((e.slab, e.t1))));
            right.push((at(top, e.slab + 1, e.t, e.s2), Some((e.slab, e.t))));
        }
        [left, right]
    }

    /// The chains with only the vertices `keep` retains (and both ends).
    fn kept_chains(&self, layers: &LayerDiagrams, keep: &[Vec<bool>]) -> [Vec<ChainVertex>; 2] {
        self.chains(layers).map(|chain| {
            let last = chain.len() - 1;
            chain
                .into_iter()
                .enumerate()
                .filter(|&(i, (_, e))| i == last || e.is_none_or(|(s, t)| keep[s as usize][t as usize]))
                .map(|(_, v)| v)
                .collect()
        })
    }

    /// The corner standing for the midpoint of the quad that starts at `layer`, named by the
    /// edge's smaller directed key in the slab where that element starts (both tiles agree).
    fn centre(&self, layer: u32, layer_count: u32) -> Corner {
        let first = &self.elements[0];
        let e = self.elements.get(layer.saturating_sub(first.slab) as usize).unwrap_or(first);
        if self.primary {
            (layer_count + e.slab, 3 * e.t + u32::from(e.k), [0, 0])
        } else {
            (layer_count + e.slab, 3 * e.t1 + u32::from(e.k1), self.b.off)
        }
    }

    /// The true Voronoi edge of this face at height `z`, in the tile's frame: the
    /// circumcentres of `f1` and `f2` there.
    fn truth(&self, sites: &Sites, z: f64) -> (DVec2, DVec2) {
        // The two triangles share the edge's sites (and small domains repeat sites as images):
        // each site's curve is evaluated once, its images placed by the lattice.
        let mut curve: [(u32, DVec2); 6] = [(u32::MAX, DVec2::ZERO); 6];
        let mut known = 0;
        let mut pos = |v: VRef| {
            let at = match curve[..known].iter().find(|c| c.0 == v.site) {
                Some(c) => c.1,
                None => {
                    let p = sites.curves[v.site as usize].eval(z, sites.domain.thickness());
                    curve[known] = (v.site, p);
                    known += 1;
                    p
                }
            };
            at + sites.domain.lattice(v.off[0], v.off[1])
        };
        let [a, b, c] = self.f1.map(&mut pos);
        let [d, e, f] = self.f2.map(&mut pos);
        (delaunay::circumcentre(a, b, c), delaunay::circumcentre(d, e, f))
    }
}

/// One step of zipping a face between its two chains.
enum Zip {
    /// Both chains advance: the quad `[A1, A2, B2, B1]` (see [`quad_triangles`]).
    Quad([Corner; 4]),
    /// One chain advances: a triangle, counter-clockwise for the tile on the left.
    Triangle([Corner; 3]),
}

/// Zip a face between its left and right chains, bottom to top: where both chains have their
/// next vertex in the same layer the step is a quad, otherwise a triangle to the lower one.
fn zip(left: &[ChainVertex], right: &[ChainVertex], mut step: impl FnMut(Zip)) {
    let (mut i, mut j) = (0, 0);
    while i + 1 < left.len() || j + 1 < right.len() {
        let nl = left.get(i + 1).map_or(u32::MAX, |c| c.0 .0);
        let nr = right.get(j + 1).map_or(u32::MAX, |c| c.0 .0);
        if nl == nr {
            step(Zip::Quad([left[i].0, right[j].0, right[j + 1].0, left[i + 1].0]));
            i += 1;
            j += 1;
        } else if nr < nl {
            step(Zip::Triangle([left[i].0, right[j].0, right[j + 1].0]));
            j += 1;
        } else {
            step(Zip::Triangle([left[i].0, right[j].0, left[i + 1].0]));
            i += 1;
        }
    }
}

/// Barycentric sample points of a triangle for the surface check: the edge midpoints and
/// quarter points, the centroid, and three interior points.
const SAMPLES: [[f64; 3]; 13] = [
    [0.5, 0.5, 0.0],
    [0.0, 0.5, 0.5],
    [0.5, 0.0, 0.5],
    [0.25, 0.75, 0.0],
    [0.75, 0.25, 0.0],
    [0.0, 0.25, 0.75],
    [0.0, 0.75, 0.25],
    [0.25, 0.0, 0.75],
    [0.75, 0.0, 0.25],
    [1.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0],
    [0.5, 0.25, 0.25],
    [0.25, 0.5, 0.25],
    [0.25, 0.25, 0.5],
];

/// Largest horizontal distance from the sample points of a side triangle to the true
/// Voronoi edge of its face at the sample's height.
fn triangle_error(sites: &Sites, run: &Run, p: [DVec3; 3]) -> f64 {
    SAMPLES
        .iter()
        .map(|w| {
            let x = p[0] * w[0] + p[1] * w[1] + p[2] * w[2];
            let (a, b) = run.truth(sites, x.z);
            segment_distance(x.truncate(), a, b)
        })
        .fold(0.0, f64::max)
}

/// Largest horizontal distance, at height `z`, from the slice of the triangle `p` (the
/// points where its edges cross `z`) to the segment `a..b`. The distance to a segment is
/// convex, so the ends of the slice bound it.
fn slice_error(p: [DVec3; 3], z: f64, a: DVec2, b: DVec2) -> f64 {
    let mut err: f64 = 0.0;
    for i in 0..3 {
        let (u, v) = (p[i], p[(i + 1) % 3]);
        if (u.z - z) * (v.z - z) <= 0.0 && u.z != v.z {
            let x = u.lerp(v, (z - u.z) / (v.z - u.z));
            err = err.max(segment_distance(x.truncate(), a, b));
        }
    }
    err
}

/// The path vertices that tile `a`'s side faces need back so that every face stays within
/// `tolerance` of the true bisector surface. Decimation judges each path alone; here every
/// zipped triangle (and quad fan) is measured against the true Voronoi edge of its face:
/// at every layer it spans (where the exact path vertices are known: the slice of the
/// triangle there against the exact edge) and, inside a slab, at sample points against the
/// edge evaluated at their height. A chain edge is measured against its path at every layer
/// it spans. Where a step is off, on each chain the dropped vertex nearest the middle of its
/// height range is put back (bisection: the caller repeats until every face passes). Each
/// face is checked once, from the tile whose key is the smaller. `verdicts` keeps, per step
/// (its run among the tile's and its corners), whether it was off: a step met again in a
/// later pass is not measured again.
#[allow(clippy::too_many_arguments)]
fn face_fixes(
    sites: &Sites,
    slabs: &[Slab],
    layers: &LayerDiagrams,
    keep: &[Vec<bool>],
    corners: &[Vec<(u32, u32, u8)>],
    a: u32,
    tolerance: f64,
    verdicts: &mut StepVerdicts,
) -> Result<Vec<(u32, u32)>> {
    let period = sites.period();
    let pos = |c: Corner| layers.position(c, period);
    let mut fixes = Vec::new();
    for (run_index, run) in runs(slabs, corners, a)?.iter().enumerate().filter(|(_, r)| r.primary) {
        let full = run.chains(layers);
        // The exact path vertices at every layer of the run: full[path][layer - base].
        let base = full[0][0].0 .0;
        let exact: [Vec<DVec2>; 2] = full.each_ref().map(|c| c.iter().map(|v| pos(v.0).truncate()).collect());
        let at = |path: usize, layer: u32| exact[path][(layer - base) as usize];
        let z_of = |layer: u32| layers.z[layer as usize];
        let [left, right] = run.kept_chains(layers, keep);
        let mut bad: Vec<(u32, u32)> = Vec::new();
        for (path, chain) in [&left, &right].into_iter().enumerate() {
            for w in chain.windows(2) {
                let (l0, l1) = (w[0].0 .0, w[1].0 .0);
                let (p0, p1) = (pos(w[0].0), pos(w[1].0));
                let off = (l0 + 1..l1).any(|l| {
                    let chord = p0.lerp(p1, (z_of(l) - p0.z) / (p1.z - p0.z)).truncate();
                    (chord - at(path, l)).length() > tolerance
                });
                if off {
                    bad.push((l0, l1));
                }
            }
        }
        let check = |t: [DVec3; 3], lo: u32, hi: u32| -> f64 {
            let spanned =
                (lo + 1..hi).map(|l| slice_error(t, z_of(l), at(0, l), at(1, l))).fold(0.0, f64::max);
            spanned.max(triangle_error(sites, run, t))
        };
        zip(&left, &right, |step| {
            let (key, l) = match &step {
                Zip::Quad(q) => ((run_index as u32, true, *q), q.map(|c| c.0)),
                Zip::Triangle(t) => {
                    ((run_index as u32, false, [t[0], t[1], t[2], t[2]]), [t[0].0, t[1].0, t[2].0, t[2].0])
                }
            };
            let (lo, hi) = (l.iter().copied().min().unwrap_or(0), l.iter().copied().max().unwrap_or(0));
            let off = *verdicts.entry(key).or_insert_with(|| {
                let tris: Vec<[DVec3; 3]> = match step {
                    Zip::Quad(q) => {
                        let p = q.map(pos);
                        let m = 0.25 * (p[0] + p[1] + p[2] + p[3]);
                        vec![[p[0], p[1], m], [p[1], p[2], m], [p[2], p[3], m], [p[3], p[0], m]]
                    }
                    Zip::Triangle(t) => vec![t.map(pos)],
                };
                tris.iter().map(|t| check(*t, lo, hi)).fold(0.0, f64::max) > tolerance
            });
            if off {
                bad.push((lo, hi));
            }
        });
        // Bisect: on each chain, the dropped vertex nearest the middle height of the step
        // (the error of a twisted fan shrinks with its height, so halving converges without
        // putting back a whole run).
        for (lo, hi) in bad {
            let middle = 0.5 * (z_of(lo) + z_of(hi));
            for chain in &full {
                let pick = chain
                    .iter()
                    .filter_map(|&((layer, _, _), e)| {
                        let (s, t) = e?;
                        (layer >= lo && layer <= hi && !keep[s as usize][t as usize]).then_some((
                            (z_of(layer) - middle).abs(),
                            layer,
                            (s, t),
                        ))
                    })
                    .min_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
                fixes.extend(pick.map(|p| p.2));
            }
        }
    }
    Ok(fixes)
}

/// Per step of a tile's faces already measured (its run's index among the tile's runs,
/// whether it is a quad, its corners; a triangle repeats its last), whether it was off.
type StepVerdicts = HashMap<(u32, bool, [Corner; 4]), bool>;

/// Assemble the tile of site `a` in its own frame (site `a` in cell `(0, 0)`).
fn tile(
    sites: &Sites,
    slabs: &[Slab],
    layers: &LayerDiagrams,
    keep: &[Vec<bool>],
    corners: &[Vec<(u32, u32, u8)>],
    a: u32,
) -> Result<Tile> {
    let period = sites.period();
    let layer_count = layers.z.len() as u32;
    let mut mesh = TileMesh::default();
    let last = slabs.len() as u32;
    // Bottom cap.
    let ring = cap_ring(&slabs[0].tri, &layers.bottom[0], corners, a, 0, 0)?;
    let mut pos = |c: Corner| layers.position(c, period);
    for k in 1..ring.len().saturating_sub(1) {
        mesh.emit([ring[0], ring[k + 1], ring[k]], Neighbor::Bottom, &mut pos);
    }
    // Side faces: each run's face is zipped between the two Voronoi vertex paths, using only
    // the path vertices that `keep` retains.
    for run in runs(slabs, corners, a)? {
        let nb = Neighbor::Tile { id: run.b.site as usize, offset: [run.b.off[0], run.b.off[1], 0] };
        let [left, right] = run.kept_chains(layers, keep);
        zip(&left, &right, |step| match step {
            Zip::Quad(quad) => {
                let centre = run.centre(quad[0].0.max(quad[1].0), layer_count);
                let p = quad.map(&mut pos);
                let middle = 0.25 * (p[0] + p[1] + p[2] + p[3]);
                let mut with_centre = |c: Corner| if c == centre { middle } else { pos(c) };
                for tr in quad_triangles(quad, centre) {
                    mesh.emit(tr, nb, &mut with_centre);
                }
            }
            Zip::Triangle(tr) => mesh.emit(tr, nb, &mut pos),
        });
    }
    // Top cap.
    let ring =
        cap_ring(&slabs[last as usize - 1].tri, &layers.top[last as usize - 1], corners, a, last - 1, last)?;
    for k in 1..ring.len().saturating_sub(1) {
        mesh.emit([ring[0], ring[k], ring[k + 1]], Neighbor::Top, &mut pos);
    }
    Ok(mesh.tile)
}

/// One slab's piece of a run: the half-edge at `(t, k)`, its twin at `(t1, k1)`, and the
/// shifts of both triangles into the tile's frame.
struct Element {
    slab: u32,
    t: u32,
    k: u8,
    t1: u32,
    k1: u8,
    s1: [i32; 2],
    s2: [i32; 2],
}

/// A Voronoi edge of one tile followed through the slabs where its triangles stay the same.
struct Run {
    b: VRef,
    f1: [VRef; 3],
    f2: [VRef; 3],
    primary: bool,
    last_slab: u32,
    elements: Vec<Element>,
}

/// A tile under construction: corners become vertices on first use.
#[derive(Default)]
struct TileMesh {
    index: HashMap<Corner, u32>,
    tile: Tile,
}

impl TileMesh {
    fn emit(&mut self, tri: [Corner; 3], nb: Neighbor, pos: &mut dyn FnMut(Corner) -> DVec3) {
        let ids = tri.map(|c| {
            *self.index.entry(c).or_insert_with(|| {
                self.tile.vertices.push(pos(c));
                (self.tile.vertices.len() - 1) as u32
            })
        });
        if ids[0] != ids[1] && ids[1] != ids[2] && ids[0] != ids[2] {
            self.tile.triangles.push(ids);
            self.tile.neighbors.push(nb);
        }
    }
}

/// The Voronoi polygon of site `a` at the bottom or top layer of a slab: the diagram faces of
/// the triangles around `a`, counter-clockwise, consecutive repeats removed.
fn cap_ring(
    tri: &PeriodicTriangulation,
    map: &[(u32, [i32; 2])],
    corners: &[Vec<(u32, u32, u8)>],
    a: u32,
    slab: u32,
    layer: u32,
) -> Result<Vec<Corner>> {
    let &(_, t0, k0) = corners[a as usize]
        .iter()
        .find(|c| c.0 == slab)
        .ok_or_else(|| Error::Geometry(format!("site {a} has no triangle in slab {slab}")))?;
    let mut ring: Vec<Corner> = Vec::new();
    let (mut t, mut k) = (t0, k0);
    for _ in 0..=tri.triangles.len() * 3 {
        let own = tri.triangles[t as usize];
        let shift = sub([0, 0], own[k as usize].off);
        let (face, u) = map[t as usize];
        let c = (layer, face, add(u, shift));
        if ring.last() != Some(&c) {
            ring.push(c);
        }
        // Next triangle counter-clockwise around a: the one holding a -> c, where c is the
        // vertex before a in this triangle.
        let here = tri.at_corner(t, k);
        let prev = here[(k as usize + 2) % 3];
        let (t2, k2) = tri
            .edge(EdgeKey::of(here[k as usize], prev))
            .ok_or_else(|| Error::Geometry(format!("site {a}: open fan")))?;
        (t, k) = (t2, k2);
        if (t, k) == (t0, k0) {
            while ring.len() > 1 && ring.first() == ring.last() {
                ring.pop();
            }
            return Ok(ring);
        }
    }
    Err(Error::Geometry(format!("site {a}: the fan around it does not close")))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The 36 straight curves of the `loft_invariants` fuzz input `9a 25 00 00 9a 2d 00 02 eb
    /// ff`, decoded as that target does (as `fuzz_curves` in tests/loft_random.rs, which runs
    /// the whole loft on it; this copy is here for the sweep's internals): four sites pass within a few thousandths of the
    /// spacing of each other near z = 0.3, beside a long skinny triangle.
    fn close_passing_sites() -> (Domain, Vec<ControlCurve>) {
        let data = [0x9au8, 0x25, 0x00, 0x00, 0x9a, 0x2d, 0x00, 0x02, 0xeb, 0xff];
        let unit = |b: u8| f64::from(b) / 256.0;
        let n = 2 + usize::from(data[0]) % 40;
        let t = 0.25 + unit(data[1]);
        let domain = Domain::new(1.0, 0.5 + unit(data[2]), t).expect("positive sizes");
        let h = domain.height();
        let bytes = &data[3..];
        let curves = (0..n)
            .map(|i| {
                let b = |k: usize| bytes[(4 * i + k) % bytes.len()] ^ (i as u8).wrapping_mul(37);
                let p0 = DVec2::new(unit(b(0)), unit(b(1)) * h);
                let p1 = p0 + DVec2::new(unit(b(2)) - 0.5, unit(b(3)) - 0.5) * 0.5;
                ControlCurve::line(p0, p1, t)
            })
            .collect();
        (domain, curves)
    }

    /// Every slab the sweep makes holds a valid triangulation: each edge in one triangle
    /// (and its twin in another), the bookkeeping consistent, every triangle counter-clockwise
    /// at the slab's ends (just inside them) and middle. A skinny triangle that turned over
    /// between two checks hid its wrong edge (the in-circle sign turns with it): the sweep
    /// then flipped in a folded triangulation and gave one edge two triangles.
    #[test]
    fn sweep_keeps_a_valid_triangulation_when_sites_pass_very_close() {
        let (domain, curves) = close_passing_sites();
        let sites = Sites { curves: &curves, domain };
        let spacing = (domain.width() * domain.height() / curves.len() as f64).sqrt();
        let eps = LoftOptions::default().cocircular * spacing;
        let t = domain.thickness();
        let mut slabs = 0;
        for (z0, z1) in [(0.0, 0.5 * t), (0.5 * t, t)] {
            for slab in sweep(&sites, z0, z1, eps).expect("the sweep follows the sites") {
                slabs += 1;
                if let Err(e) = slab.tri.consistency() {
                    panic!("slab {} .. {}: {e}", slab.z0, slab.z1);
                }
                let span = slab.z1 - slab.z0;
                for z in [slab.z0 + 1e-3 * span, 0.5 * (slab.z0 + slab.z1), slab.z1 - 1e-3 * span] {
                    let at = sites.at(z);
                    let layer = Layer { sites: &at, period: sites.period() };
                    assert!(
                        slab.tri.is_counter_clockwise(&layer),
                        "slab {} .. {}: folded at z = {z}",
                        slab.z0,
                        slab.z1
                    );
                }
            }
        }
        assert!(slabs > 100, "{slabs} slabs: the sites' many events near z = 0.3 are missing");
    }
}
