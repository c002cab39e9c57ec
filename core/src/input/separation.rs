//! Separation of control curves: no two curves may meet at any height, or the cell between
//! them would be empty. Checked once for every curve input (sites files, layer stacks,
//! curves given by a front end) before a loft is computed.

use glam::DVec2;
use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::input::curve::MAX_PERIODS;
use crate::input::{ControlCurve, Domain, Interpolation};

/// Two curves closer than this (relative to the mean site spacing `sqrt(W H / n)`) at some
/// height coincide: the cell between them would be empty.
const CURVES_COINCIDENT: f64 = 1e-9;
/// Chords per knot interval used to follow curves that are not piecewise linear.
const CURVED_CHORDS: usize = 32;
/// Most buckets per axis of the grid that finds close pairs (bounds its memory).
const MAX_BUCKETS: usize = 1024;
/// Most cycles (turns) of a cosine (circular) curve followed at 32 chords each.
const MAX_TURNS: usize = 64;

/// Checks that no two curves meet: every curve is validated ([`ControlCurve::validate`]), then
/// every pair of curves that can come close is followed between the heights of their two
/// paths on the torus. A piecewise linear curve's path is its polyline (exact); any other
/// curve is followed along 32 chords per knot interval (per cycle for cosine and circular
/// curves).
///
/// Cost: a grid of the paths' horizontal extents finds the pairs that can meet, so curves
/// that each stay in a small area (the usual drift of a site, a fraction of the spacing) cost
/// about `n` pairs, not `n^2` steps of every curve at every knot of every other curve (400
/// Hermite curves with eight knots each at different heights took 41.8 s that way, 0.19 s
/// now). Paths that sweep more than 16 cells are paired with every path: a set that moves
/// by several spacings costs `n^2 / 2` pairs.
///
/// Errors: [`Error::Curve`] for an invalid curve or one passing more than 2000 domain sizes
/// from the origin; [`Error::CoincidentSites`] naming two curves that come closer than `1e-9`
/// times the mean site spacing and the height of their closest approach in the first window
/// of their paths where they do (the pair with the lowest such height, then the smallest).
pub fn check_separation(curves: &[ControlCurve], domain: &Domain) -> Result<()> {
    for (i, c) in curves.iter().enumerate() {
        c.validate(i, domain)?;
    }
    let n = curves.len();
    if n < 2 {
        return Ok(());
    }
    let period = domain.size.truncate();
    let eps = CURVES_COINCIDENT * (period.x * period.y / n as f64).sqrt();
    let paths: Vec<Vec<(f64, DVec2)>> = curves.iter().map(|c| path(c, domain.thickness())).collect();
    // Tangents, amplitudes and radii are only checked for being finite: a path that leaves
    // the domain by thousands of periods would overflow the grid and the image search.
    let far = MAX_PERIODS * period;
    if let Some((index, v)) = paths.iter().enumerate().find_map(|(i, p)| {
        p.iter().find(|v| v.1.x.abs() > 2.0 * far.x || v.1.y.abs() > 2.0 * far.y).map(|v| (i, v))
    }) {
        return Err(Error::Curve {
            index,
            reason: format!(
                "passes through {} at z = {}, more than {} domain sizes ({} x {}) from the domain",
                v.1,
                v.0,
                2.0 * MAX_PERIODS,
                period.x,
                period.y
            ),
        });
    }
    let grid = Grid::new(&paths, period, eps);
    // The lowest meeting (then the smallest pair), reduced on the fly: many coincident
    // curves must not list every pair that meets.
    let lowest = (0..n)
        .into_par_iter()
        .flat_map_iter(|a| {
            let paths = &paths;
            grid.partners(a).into_iter().filter_map(move |b| {
                first_meeting(&paths[a], &paths[b], period, eps).map(|(z, d)| (z, a, b, d))
            })
        })
        .min_by(|x, y| x.0.total_cmp(&y.0).then((x.1, x.2).cmp(&(y.1, y.2))));
    match lowest {
        Some((z, a, b, distance)) => Err(Error::CoincidentSites { a, b, z, distance }),
        None => Ok(()),
    }
}

/// The polyline a curve is followed along: its knots (and `0`, `T`), with 32 chords per
/// interval between them unless the curve is piecewise linear.
fn path(curve: &ControlCurve, t: f64) -> Vec<(f64, DVec2)> {
    let mut knots: Vec<f64> = vec![0.0, t];
    knots.extend(curve.knots().into_iter().filter(|&z| z > 0.0 && z < t));
    knots.sort_by(f64::total_cmp);
    knots.dedup();
    let chords = match curve {
        ControlCurve::Points { interpolation: Interpolation::Linear, .. } => 1,
        ControlCurve::Points { .. } => CURVED_CHORDS,
        ControlCurve::Cosine { cycles: turns, .. } | ControlCurve::Circular { turns, .. } => {
            CURVED_CHORDS * (turns.abs().ceil() as usize).clamp(1, MAX_TURNS)
        }
    };
    let mut zs: Vec<f64> = knots
        .windows(2)
        .flat_map(|w| (0..chords).map(move |k| w[0] + (w[1] - w[0]) * k as f64 / chords as f64))
        .collect();
    zs.push(t);
    zs.into_iter().map(|z| (z, curve.eval(z, t))).collect()
}

/// The lowest height `(z, distance)` at which two paths come within `eps` of each other on
/// the torus: between consecutive heights of either path both move linearly, so the two are
/// walked together, one window of the merged heights at a time.
fn first_meeting(a: &[(f64, DVec2)], b: &[(f64, DVec2)], period: DVec2, eps: f64) -> Option<(f64, f64)> {
    // Position of path `p` at height `z`, inside its segment `k` (`p[k].0 <= z <= p[k+1].0`).
    let at = |p: &[(f64, DVec2)], k: usize, z: f64| {
        let ((z0, p0), (z1, p1)) = (p[k], p[k + 1]);
        if z1 > z0 {
            p0.lerp(p1, ((z - z0) / (z1 - z0)).clamp(0.0, 1.0))
        } else {
            p1
        }
    };
    let (mut i, mut j) = (0, 0);
    let mut z = a[0].0.min(b[0].0);
    let mut d0 = b[0].1 - a[0].1;
    while i + 1 < a.len() && j + 1 < b.len() {
        let next = a[i + 1].0.min(b[j + 1].0);
        let d1 = at(b, j, next) - at(a, i, next);
        let (s, d) = closest_approach(d0, d1 - d0, period);
        if d <= eps {
            return Some((z + s * (next - z), d));
        }
        if a[i + 1].0 <= next {
            i += 1;
        }
        if b[j + 1].0 <= next {
            j += 1;
        }
        (z, d0) = (next, d1);
    }
    None
}

/// Paths whose horizontal extent covers more cells than this are paired with every path
/// instead of being entered in the grid (a curve sweeping the domain would otherwise sit in
/// every cell, and every pair would be listed once per shared cell).
const WIDE_CELLS: usize = 16;

/// Buckets on the torus of the paths' horizontal extents (widened by `eps`): two paths that
/// come within `eps` share a bucket, or one of them is wide.
struct Grid {
    cells: Vec<Vec<usize>>,
    /// Per path, the cells it covers (empty for a wide path).
    covers: Vec<Vec<usize>>,
    wide: Vec<usize>,
}

impl Grid {
    fn new(paths: &[Vec<(f64, DVec2)>], period: DVec2, eps: f64) -> Grid {
        let n = paths.len();
        let buckets = ((n as f64).sqrt().ceil() as usize).clamp(1, MAX_BUCKETS);
        let mut grid =
            Grid { cells: vec![Vec::new(); buckets * buckets], covers: Vec::new(), wide: Vec::new() };
        for (i, p) in paths.iter().enumerate() {
            let (lo, hi) = p
                .iter()
                .fold((DVec2::INFINITY, DVec2::NEG_INFINITY), |(lo, hi), v| (lo.min(v.1), hi.max(v.1)));
            // The cells the extent covers on each axis, wrapped (all of them when it spans a
            // period); a path covering more than `WIDE_CELLS` of a larger grid is wide.
            let span = |k: usize| -> (f64, f64) {
                let cell = |x: f64| (x / period[k] * buckets as f64).floor();
                (cell(lo[k] - eps), cell(hi[k] + eps))
            };
            let (sx, sy) = (span(0), span(1));
            let width = |(c0, c1): (f64, f64)| (c1 - c0 + 1.0).min(buckets as f64);
            let cover =
                (width(sx) * width(sy) <= WIDE_CELLS as f64 || buckets * buckets <= WIDE_CELLS).then(|| {
                    let axis = |(c0, c1): (f64, f64)| -> Vec<usize> {
                        if c1 - c0 + 1.0 >= buckets as f64 {
                            (0..buckets).collect()
                        } else {
                            (c0 as i64..=c1 as i64).map(|c| c.rem_euclid(buckets as i64) as usize).collect()
                        }
                    };
                    let (xs, ys) = (axis(sx), axis(sy));
                    ys.iter().flat_map(|&y| xs.iter().map(move |&x| y * buckets + x)).collect::<Vec<usize>>()
                });
            match cover {
                Some(cells) => {
                    for &c in &cells {
                        grid.cells[c].push(i);
                    }
                    grid.covers.push(cells);
                }
                None => {
                    grid.wide.push(i);
                    grid.covers.push(Vec::new());
                }
            }
        }
        grid
    }

    /// The paths `b > a` that can come within `eps` of path `a`, in order, once each.
    fn partners(&self, a: usize) -> Vec<usize> {
        let mut out: Vec<usize> = if self.covers[a].is_empty() {
            // A wide path: every later path.
            (a + 1..self.covers.len()).collect()
        } else {
            let mut v: Vec<usize> =
                self.covers[a].iter().flat_map(|&c| self.cells[c].iter().copied()).collect();
            v.extend(self.wide.iter().copied());
            v.retain(|&b| b > a);
            v
        };
        out.sort_unstable();
        out.dedup();
        out
    }
}

/// Smallest distance on the torus of `d0 + s f`, `0 <= s <= 1`, and its `s`.
fn closest_approach(d0: DVec2, f: DVec2, period: DVec2) -> (f64, f64) {
    let e0 = crate::input::layer::nearest_image(d0, period);
    let range = |l: f64| (f.length() / l).ceil() as i32 + 1;
    let (rx, ry) = (range(period.x), range(period.y));
    let ff = f.length_squared();
    let mut best = (0.0, f64::INFINITY);
    for ix in -rx..=rx {
        for iy in -ry..=ry {
            let e = e0 + period * DVec2::new(f64::from(ix), f64::from(iy));
            let s = if ff > 0.0 { (-e.dot(f) / ff).clamp(0.0, 1.0) } else { 0.0 };
            let d = (e + s * f).length();
            if d < best.1 {
                best = (s, d);
            }
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::input::Interpolation;
    use glam::DVec3;

    #[test]
    fn closest_approach_sees_other_images() {
        let period = DVec2::new(1.0, 1.0);
        let (s, d) = closest_approach(DVec2::new(0.4, 0.0), DVec2::new(-1.2, 0.0), period);
        assert!(d < 1e-12 && (s - 1.0 / 3.0).abs() < 1e-12, "{s} {d}");
        // Moving away from one image towards the next: closest to the other image, at the end.
        let (s, d) = closest_approach(DVec2::new(0.45, 0.0), DVec2::new(0.5, 0.1), period);
        assert!((d - 0.0125f64.sqrt()).abs() < 1e-12 && s == 1.0, "{s} {d}");
        let (_, d) = closest_approach(DVec2::new(0.4, 0.0), DVec2::new(0.05, 0.0), period);
        assert!((d - 0.4).abs() < 1e-12, "{d}");
    }

    #[test]
    fn crossing_hermite_curves_are_found() {
        let d = Domain::new(1.0, 1.0, 1.0).expect("valid domain");
        let c = |x0: f64, x1: f64| {
            ControlCurve::through(
                vec![
                    DVec3::new(x0, 0.5, 0.0),
                    DVec3::new(0.5 * (x0 + x1), 0.5, 0.5),
                    DVec3::new(x1, 0.5, 1.0),
                ],
                Interpolation::Hermite,
            )
        };
        let err = check_separation(&[c(0.2, 0.8), c(0.8, 0.2)], &d).expect_err("they cross");
        assert!(matches!(err, Error::CoincidentSites { a: 0, b: 1, .. }), "{err:?}");
        check_separation(&[c(0.2, 0.3), c(0.8, 0.7)], &d).expect("apart");
    }

    /// Deterministic numbers in [0, 1).
    fn uniform(state: &mut u64) -> f64 {
        *state ^= *state << 13;
        *state ^= *state >> 7;
        *state ^= *state << 17;
        (*state >> 11) as f64 / (1u64 << 53) as f64
    }

    #[test]
    fn the_grid_finds_every_pair_that_comes_close() {
        // Oracle: every pair followed along the same paths, no grid. Curves of every kind,
        // drifting a little or wandering across the domain and its wrap; the closest approach
        // of each pair is measured, and the grid must offer every pair closer than a margin
        // far above `eps` (so a pair it drops would have to be far from meeting).
        let d = Domain::new(1.3, 0.7, 1.0).expect("domain");
        let period = d.size.truncate();
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        for round in 0..44 {
            // Rounds 40..44: 150 curves, a grid of 13 x 13 with wide paths among small ones.
            let n = if round < 40 { 2 + round % 23 } else { 150 };
            let small = 0.3 / (n as f64).sqrt();
            let curves: Vec<ControlCurve> = (0..n)
                .map(|i| {
                    let wide = if round < 40 { round % 4 == 0 } else { i % 10 == 3 };
                    let wander = if wide { 1.5 } else { small * (1.0 + (round % 3) as f64) };
                    let p = DVec2::new(uniform(&mut state) * 1.3, uniform(&mut state) * 0.7);
                    let step = |s: &mut u64| DVec2::new(uniform(s) - 0.5, uniform(s) - 0.5) * wander;
                    match i % 4 {
                        0 => ControlCurve::line(p, p + step(&mut state), 1.0),
                        1 | 2 => {
                            let knots = 2 + (uniform(&mut state) * 4.0) as usize;
                            let mut zs: Vec<f64> = (0..knots).map(|_| uniform(&mut state)).collect();
                            zs.extend([0.0, 1.0]);
                            zs.sort_by(f64::total_cmp);
                            zs.dedup();
                            let mut at = p;
                            let points = zs
                                .iter()
                                .map(|&z| {
                                    at += step(&mut state) / knots as f64;
                                    at.extend(z)
                                })
                                .collect();
                            let kind =
                                if i % 4 == 1 { Interpolation::Linear } else { Interpolation::Hermite };
                            ControlCurve::through(points, kind)
                        }
                        _ => {
                            ControlCurve::Circular { centre: p, radius: 0.3 * wander, turns: 1.5, phase: 0.4 }
                        }
                    }
                })
                .collect();
            let paths: Vec<Vec<(f64, DVec2)>> = curves.iter().map(|c| path(c, 1.0)).collect();
            let margin = 0.05;
            let grid = Grid::new(&paths, period, margin);
            for a in 0..n {
                let offered = grid.partners(a);
                for b in a + 1..n {
                    if first_meeting(&paths[a], &paths[b], period, margin).is_some() {
                        assert!(offered.binary_search(&b).is_ok(), "round {round}: pair ({a}, {b}) dropped");
                    }
                }
            }
            // And the check agrees with the oracle on whether (and where) curves meet.
            let eps = CURVES_COINCIDENT * (period.x * period.y / n as f64).sqrt();
            let oracle = (0..n)
                .flat_map(|a| (a + 1..n).map(move |b| (a, b)))
                .filter_map(|(a, b)| first_meeting(&paths[a], &paths[b], period, eps).map(|(z, _)| (z, a, b)))
                .min_by(|x, y| x.0.total_cmp(&y.0).then((x.1, x.2).cmp(&(y.1, y.2))));
            match (check_separation(&curves, &d), oracle) {
                (Ok(()), None) => {}
                (Err(Error::CoincidentSites { a, b, z, .. }), Some((zo, ao, bo))) => {
                    assert_eq!((a, b, z), (ao, bo, zo), "round {round}")
                }
                (got, want) => panic!("round {round}: check {got:?}, oracle {want:?}"),
            }
        }
    }

    #[test]
    fn curves_sweeping_the_whole_domain_are_paired_without_a_pair_per_cell() {
        // 1500 sites translated by one period in x and y: each path covers every cell; they
        // are wide (paired with every path once), not listed in every cell they share.
        let d = Domain::new(1.0, 1.0, 1.0).expect("domain");
        let curves: Vec<ControlCurve> = (0..1500)
            .map(|i| {
                let p = DVec2::new((i % 39) as f64 / 39.0, (i / 39) as f64 / 39.0);
                ControlCurve::line(p, p + DVec2::ONE, 1.0)
            })
            .collect();
        check_separation(&curves, &d).expect("parallel motions never meet");
        let paths: Vec<Vec<(f64, DVec2)>> = curves.iter().map(|c| path(c, 1.0)).collect();
        let grid = Grid::new(&paths, d.size.truncate(), 1e-9);
        assert_eq!(grid.wide.len(), 1500);
        assert!(grid.cells.iter().all(Vec::is_empty));
        // A nearly still site that curve 1 (from (1/39, 0), moving by (1, 1)) runs into at
        // mid-height is found; no other path passes through it.
        let mut met = curves.clone();
        let hit = DVec2::new(0.5 + 1.0 / 39.0, 0.5);
        met[0] = ControlCurve::line(hit - DVec2::new(0.01, 0.0), hit + DVec2::new(0.01, 0.0), 1.0);
        match check_separation(&met, &d) {
            Err(Error::CoincidentSites { a: 0, b: 1, z, .. }) => assert!((z - 0.5).abs() < 1e-9, "{z}"),
            other => panic!("expected curves 0 and 1 to meet, got {other:?}"),
        }
    }

    #[test]
    fn a_path_thousands_of_periods_out_is_named() {
        let d = Domain::new(1.0, 1.0, 1.0).expect("domain");
        let wild = ControlCurve::Cosine {
            centre: DVec2::splat(0.5),
            amplitude: DVec2::new(1e16, 0.0),
            cycles: 1.0,
            phase: 0.0,
        };
        let calm = ControlCurve::line(DVec2::splat(0.2), DVec2::splat(0.3), 1.0);
        match check_separation(&[calm, wild], &d) {
            Err(Error::Curve { index: 1, reason }) => assert!(reason.contains("domain sizes"), "{reason}"),
            other => panic!("expected curve 1 to be named, got {other:?}"),
        }
    }

    #[test]
    fn a_pair_meeting_across_the_domain_edge_is_found() {
        // Two lines swapping places across the x wrap: they meet at x = 0 (= 1) at mid-height.
        let d = Domain::new(1.0, 1.0, 1.0).expect("domain");
        let a = ControlCurve::line(DVec2::new(0.9, 0.5), DVec2::new(1.1, 0.5), 1.0);
        let b = ControlCurve::line(DVec2::new(0.1, 0.5), DVec2::new(-0.1, 0.5), 1.0);
        let others: Vec<ControlCurve> = (0..30)
            .map(|k| {
                ControlCurve::line(DVec2::new(0.5, k as f64 / 30.0), DVec2::new(0.5, k as f64 / 30.0), 1.0)
            })
            .collect();
        let mut curves = others;
        curves.push(a);
        curves.push(b);
        match check_separation(&curves, &d) {
            Err(Error::CoincidentSites { a: 30, b: 31, z, .. }) => assert!((z - 0.5).abs() < 1e-9, "{z}"),
            other => panic!("expected curves 30 and 31 to meet, got {other:?}"),
        }
    }
}
