//! Separation of control curves: no two curves may meet at any height, or the cell between
//! them would be empty. Checked once for every curve input (sites files, layer stacks,
//! curves given by a front end) before a loft is computed.

use glam::DVec2;

use crate::error::{Error, Result};
use crate::input::{ControlCurve, Domain};

/// Two curves closer than this (relative to the mean site spacing `sqrt(W H / n)`) at some
/// height coincide: the cell between them would be empty.
const CURVES_COINCIDENT: f64 = 1e-9;
/// Chords per knot interval used to follow curves that are not piecewise linear.
const CURVED_CHORDS: usize = 32;
/// Most buckets per axis of the grid that finds close pairs (bounds its memory).
const MAX_BUCKETS: usize = 1024;

/// Checks that no two curves meet: every curve is validated ([`ControlCurve::validate`]), then
/// every pair of curves is followed between consecutive knots (piecewise linear curves exactly,
/// others along 32 chords per knot interval) on the torus.
///
/// Errors: [`Error::Curve`] for an invalid curve; [`Error::CoincidentSites`] naming the two
/// curves and the height where they come closer than `1e-9` times the mean site spacing.
pub fn check_separation(curves: &[ControlCurve], domain: &Domain) -> Result<()> {
    for (i, c) in curves.iter().enumerate() {
        c.validate(i, domain)?;
    }
    let n = curves.len();
    if n < 2 {
        return Ok(());
    }
    let t = domain.thickness();
    let period = domain.size.truncate();
    let eps = CURVES_COINCIDENT * (period.x * period.y / n as f64).sqrt();
    let mut knots: Vec<f64> = vec![0.0, t];
    knots.extend(curves.iter().flat_map(ControlCurve::knots).filter(|&z| z > 0.0 && z < t));
    knots.sort_by(f64::total_cmp);
    knots.dedup();
    let zs: Vec<f64> = if curves.iter().all(ControlCurve::is_piecewise_linear) {
        knots
    } else {
        let mut zs: Vec<f64> = knots
            .windows(2)
            .flat_map(|w| {
                (0..CURVED_CHORDS).map(move |k| w[0] + (w[1] - w[0]) * k as f64 / CURVED_CHORDS as f64)
            })
            .collect();
        zs.push(t);
        zs
    };
    let at = |z: f64| -> Vec<DVec2> { curves.iter().map(|c| c.eval(z, t)).collect() };
    let mut p0 = at(zs[0]);
    for w in zs.windows(2) {
        let p1 = at(w[1]);
        if let Some((a, b, s, distance)) = closest_pair(&p0, &p1, period, eps) {
            return Err(Error::CoincidentSites { a, b, z: w[0] + s * (w[1] - w[0]), distance });
        }
        p0 = p1;
    }
    Ok(())
}

/// The first pair `(a, b, s, distance)`, `a < b`, of sites moving linearly from `p0` to `p1`
/// that comes within `eps` of each other on the torus, at the fraction `s` of the way.
fn closest_pair(p0: &[DVec2], p1: &[DVec2], period: DVec2, eps: f64) -> Option<(usize, usize, f64, f64)> {
    let motion = p0.iter().zip(p1).map(|(a, b)| (*b - *a).length()).fold(0.0, f64::max);
    // Pairs that can meet are within `2 * motion + eps` at the start: adjacent buckets.
    let reach = 2.0 * motion + eps;
    let buckets = [period.x, period.y].map(|l| ((l / reach).floor() as usize).clamp(1, MAX_BUCKETS));
    let key = |p: DVec2| -> [usize; 2] {
        let f = p / period;
        std::array::from_fn(|k| {
            let x = f[k] - f[k].floor();
            ((x * buckets[k] as f64) as usize).min(buckets[k] - 1)
        })
    };
    let mut grid: std::collections::HashMap<[usize; 2], Vec<usize>> = std::collections::HashMap::new();
    for (i, &p) in p0.iter().enumerate() {
        grid.entry(key(p)).or_default().push(i);
    }
    let around = |k: usize, n: usize| -> Vec<usize> {
        let mut v = vec![(k + n - 1) % n, k, (k + 1) % n];
        v.sort_unstable();
        v.dedup();
        v
    };
    let mut best: Option<(usize, usize, f64, f64)> = None;
    for (a, &pa) in p0.iter().enumerate() {
        let [kx, ky] = key(pa);
        for bx in around(kx, buckets[0]) {
            for by in around(ky, buckets[1]) {
                for &b in grid.get(&[bx, by]).into_iter().flatten() {
                    if b <= a {
                        continue;
                    }
                    let (s, d) = closest_approach(p0[b] - pa, (p1[b] - p1[a]) - (p0[b] - pa), period);
                    if d <= eps && best.is_none_or(|(ba, bb, _, _)| (a, b) < (ba, bb)) {
                        best = Some((a, b, s, d));
                    }
                }
            }
        }
    }
    best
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
}
