//! Skeletons: the sites of Generalized Abeille Tiles (thesis ch. 4) — segments, polylines and
//! triangles in 3D, in unwrapped coordinates — and their sampling into labelled points at a
//! spacing `h` for the 3D Voronoi engine ([`crate::gat`]).

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::input::Domain;

/// One site: segments and triangles that together form one connected shape (a T, a V, two
/// triangles...). Its tile is the union of the Voronoi cells of its samples.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Skeleton {
    /// Segments `[a, b]`.
    pub segments: Vec<[DVec3; 2]>,
    /// Triangles `[a, b, c]` (filled).
    pub triangles: Vec<[DVec3; 3]>,
}

impl Skeleton {
    /// A skeleton of consecutive segments through `points`.
    pub fn polyline(points: &[DVec3]) -> Skeleton {
        Skeleton { segments: points.windows(2).map(|w| [w[0], w[1]]).collect(), triangles: Vec::new() }
    }

    /// Every point that defines the skeleton.
    pub fn points(&self) -> impl Iterator<Item = DVec3> + '_ {
        self.segments.iter().flatten().chain(self.triangles.iter().flatten()).copied()
    }

    /// Check skeleton `index`: not empty, finite, within `0 <= z <= T` and within one period
    /// of the fundamental rectangle in x and y (`-W <= x <= 2W`, `-H <= y <= 2H`).
    pub fn validate(&self, index: usize, domain: &Domain) -> Result<()> {
        let bad = |reason: String| Error::Skeleton { index, reason };
        if self.segments.is_empty() && self.triangles.is_empty() {
            return Err(bad("has no segments and no triangles".into()));
        }
        let size = domain.size;
        for p in self.points() {
            if !p.is_finite() {
                return Err(bad(format!("point {p} is not finite")));
            }
            if p.z < 0.0 || p.z > size.z {
                return Err(bad(format!("point {p} is outside the domain: z must be in [0, {}]", size.z)));
            }
            if p.x < -size.x || p.x > 2.0 * size.x || p.y < -size.y || p.y > 2.0 * size.y {
                return Err(bad(format!(
                    "point {p} is outside the domain: more than one period (W = {}, H = {}) away",
                    size.x, size.y
                )));
            }
        }
        for (k, s) in self.segments.iter().enumerate() {
            if s[0] == s[1] {
                return Err(bad(format!("segment {k} has zero length")));
            }
        }
        for (k, t) in self.triangles.iter().enumerate() {
            if (t[1] - t[0]).cross(t[2] - t[0]).length_squared() == 0.0 {
                return Err(bad(format!("triangle {k} has zero area")));
            }
        }
        Ok(())
    }

    /// How many samples [`Skeleton::sample`] makes at spacing `h` (before merging), saturating.
    pub fn sample_count(&self, h: f64) -> u64 {
        let steps = |l: f64| steps(l, h).min(1e12) as u64;
        let seg =
            self.segments.iter().map(|s| steps((s[1] - s[0]).length()) + 1).fold(0u64, u64::saturating_add);
        let tri = self
            .triangles
            .iter()
            .map(|t| {
                let n = steps(edge_max(t));
                (n + 1).saturating_mul(n + 2) / 2
            })
            .fold(0u64, u64::saturating_add);
        seg.saturating_add(tri)
    }

    /// Sample points at spacing at most `h` (to rounding: see [`steps`]): segment ends and
    /// triangle corners exactly, interior points evenly; points of the skeleton closer than
    /// `1e-6 h` are merged.
    pub fn sample(&self, h: f64) -> Vec<DVec3> {
        let mut out = Vec::new();
        for s in &self.segments {
            let n = steps((s[1] - s[0]).length(), h) as usize;
            out.push(s[0]);
            for k in 1..n {
                out.push(s[0].lerp(s[1], k as f64 / n as f64));
            }
            out.push(s[1]);
        }
        for t in &self.triangles {
            let n = steps(edge_max(t), h) as usize;
            for i in 0..=n {
                for j in 0..=n - i {
                    let p = match (i, j) {
                        (0, 0) => t[0],
                        (i, 0) if i == n => t[1],
                        (0, j) if j == n => t[2],
                        _ => {
                            t[0] + (t[1] - t[0]) * (i as f64 / n as f64)
                                + (t[2] - t[0]) * (j as f64 / n as f64)
                        }
                    };
                    out.push(p);
                }
            }
        }
        merge_close(out, 1e-6 * h)
    }

    /// Distance from `p` to the skeleton (segments and filled triangles).
    pub fn distance(&self, p: DVec3) -> f64 {
        (p - self.closest(p)).length()
    }

    /// The point of the skeleton nearest to `p`.
    pub fn closest(&self, p: DVec3) -> DVec3 {
        let seg = self.segments.iter().map(|s| segment_closest(p, s[0], s[1]));
        let tri = self.triangles.iter().map(|t| triangle_closest(p, t));
        seg.chain(tri).fold(p + DVec3::splat(f64::INFINITY), |best, q| {
            if (q - p).length_squared() < (best - p).length_squared() {
                q
            } else {
                best
            }
        })
    }
}

/// Relative slack of [`steps`]: a length within this of a whole number of spacings counts
/// as that number.
const STEP_SLACK: f64 = 1e-9;

/// Intervals of at most `h` (at least 1) that a length `l` is divided into. A length that is
/// a whole number of spacings up to rounding gets that number, whatever the rounding: bars of
/// one design at different places (`1.9 - 1.1` is `0.7999999999999998`, `0.9 - 0.1` is
/// `0.8`) are sampled alike, so congruent skeletons give congruent samples and tiles.
fn steps(l: f64, h: f64) -> f64 {
    (l / h * (1.0 - STEP_SLACK)).ceil().max(1.0)
}

fn edge_max(t: &[DVec3; 3]) -> f64 {
    (t[1] - t[0]).length().max((t[2] - t[1]).length()).max((t[0] - t[2]).length())
}

/// The point of the segment `ab` nearest to `p`.
pub fn segment_closest(p: DVec3, a: DVec3, b: DVec3) -> DVec3 {
    let d = b - a;
    let t = ((p - a).dot(d) / d.length_squared()).clamp(0.0, 1.0);
    a + d * t
}

fn triangle_closest(p: DVec3, t: &[DVec3; 3]) -> DVec3 {
    let n = (t[1] - t[0]).cross(t[2] - t[0]);
    let q = p - n * ((p - t[0]).dot(n) / n.length_squared());
    let inside = (0..3).all(|k| (t[(k + 1) % 3] - t[k]).cross(q - t[k]).dot(n) >= 0.0);
    if inside {
        return q;
    }
    let mut best = segment_closest(p, t[0], t[1]);
    for k in 1..3 {
        let c = segment_closest(p, t[k], t[(k + 1) % 3]);
        if (c - p).length_squared() < (best - p).length_squared() {
            best = c;
        }
    }
    best
}

/// `points` without the later ones closer than `tol` to an earlier one (order kept).
fn merge_close(points: Vec<DVec3>, tol: f64) -> Vec<DVec3> {
    use std::collections::HashMap;
    let cell = tol * 4.0;
    let key =
        |p: DVec3| ((p.x / cell).floor() as i64, (p.y / cell).floor() as i64, (p.z / cell).floor() as i64);
    let mut seen: HashMap<(i64, i64, i64), Vec<DVec3>> = HashMap::new();
    let mut out = Vec::with_capacity(points.len());
    for p in points {
        let (x, y, z) = key(p);
        let close = (-1..=1).any(|dx| {
            (-1..=1).any(|dy| {
                (-1..=1).any(|dz| {
                    seen.get(&(x + dx, y + dy, z + dz))
                        .is_some_and(|v| v.iter().any(|q| (*q - p).length() <= tol))
                })
            })
        });
        if !close {
            seen.entry((x, y, z)).or_default().push(p);
            out.push(p);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lengths_of_whole_spacings_get_that_many_steps_whatever_the_rounding() {
        // 0.8 / 0.05 is 16.000000000000004 and (1.9 - 1.1) / 0.05 is 15.999999999999996:
        // both bars are 16 spacings long.
        assert_eq!(steps(0.8, 0.05), 16.0);
        assert_eq!(steps(1.9 - 1.1, 0.05), 16.0);
        assert_eq!(steps(0.8 + 1e-6, 0.05), 17.0, "a real excess still adds a step");
        assert_eq!(steps(1e-9, 0.05), 1.0);
        // Two copies of one bar, at different places, give translated samples.
        let bar = |x: f64| Skeleton {
            segments: vec![[DVec3::new(x - 0.4, 0.5, 0.1), DVec3::new(x + 0.4, 0.5, 0.1)]],
            ..Default::default()
        };
        let (a, b) = (bar(0.5).sample(0.05), bar(1.5).sample(0.05));
        assert_eq!(a.len(), 17);
        assert_eq!(a.len(), b.len());
        for (p, q) in a.iter().zip(&b) {
            assert!((*q - *p - DVec3::X).length() < 1e-12);
        }
        assert_eq!(bar(0.5).sample_count(0.05), 17);
    }
}
