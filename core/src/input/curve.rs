//! Control curves `z -> (x, y)`: each crosses every layer of the domain exactly once
//! (thesis 3.2.1.1 and 3.2.1.2: line segments, Hermite splines, cosine and circular curves).

use glam::{DVec2, DVec3};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::input::Domain;

/// Relative tolerance (of `T`) for a curve's end heights to count as `0` and `T`.
const SPAN_TOLERANCE: f64 = 1e-9;
/// Ends of a sampled host curve within this distance (relative to `T`) of `z = 0` or
/// `z = T` count as reaching it ([`ControlCurve::from_samples`]).
pub const END_SNAP: f64 = 1e-6;
/// Farthest a control point may lie from the domain, in domain sizes along x and y.
pub const MAX_PERIODS: f64 = 1000.0;
/// Consecutive samples of a host curve closer than this (relative to `T`) are one point.
const DUPLICATE_SAMPLE: f64 = 1e-12;

/// How a curve interpolates its control points.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Interpolation {
    /// Straight segments between control points.
    #[default]
    Linear,
    /// Cubic Hermite segments; tangents given, or by finite differences (Catmull-Rom in z).
    Hermite,
}

/// A control curve in unwrapped coordinates (it may leave the fundamental rectangle: the
/// domain is a torus).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum ControlCurve {
    /// Control points with strictly increasing `z` from `0` to `T`, joined by `interpolation`.
    /// `tangents`, if present, are `dx/dz, dy/dz` at each point (Hermite only).
    Points {
        /// Control points `[x, y, z]`.
        points: Vec<DVec3>,
        /// How the points are joined.
        interpolation: Interpolation,
        /// Optional Hermite tangents, one per point.
        tangents: Option<Vec<DVec2>>,
    },
    /// `centre + amplitude * cos(2 pi (cycles * z / T) + phase)`, each axis separately.
    Cosine {
        /// Centre line.
        centre: DVec2,
        /// Amplitude per axis.
        amplitude: DVec2,
        /// Number of periods over the thickness.
        cycles: f64,
        /// Phase in radians.
        phase: f64,
    },
    /// A helix `centre + radius * (cos a, sin a)`, `a = phase + 2 pi turns z / T`.
    Circular {
        /// Axis position.
        centre: DVec2,
        /// Radius.
        radius: f64,
        /// Number of turns over the thickness (negative: clockwise).
        turns: f64,
        /// Start angle in radians.
        phase: f64,
    },
}

impl ControlCurve {
    /// A straight line from `(bottom, 0)` to `(top, T)`.
    pub fn line(bottom: DVec2, top: DVec2, thickness: f64) -> Self {
        ControlCurve::Points {
            points: vec![bottom.extend(0.0), top.extend(thickness)],
            interpolation: Interpolation::Linear,
            tangents: None,
        }
    }

    /// The control points of a curve sampled by a host (Blender, FreeCAD: an evaluated spline
    /// in domain coordinates), ready for [`ControlCurve::through`]: ordered by increasing z
    /// (a curve drawn from the top down is reversed), repeated samples dropped, and cut to
    /// `0..T` by linear interpolation, ends within [`END_SNAP`] `T` snapped onto the caps.
    ///
    /// Errors: [`Error::Curve`] (with `index`) for fewer than two distinct points, a point
    /// that is not finite, a curve that turns back in z, or one that does not reach both
    /// `z = 0` and `z = T`.
    pub fn from_samples(index: usize, samples: &[DVec3], thickness: f64) -> Result<Vec<DVec3>> {
        let bad = |reason: String| Error::Curve { index, reason };
        if !(thickness.is_finite() && thickness > 0.0) {
            return Err(bad(format!("the domain's thickness {thickness} must be finite and > 0")));
        }
        if let Some((k, p)) = samples.iter().enumerate().find(|(_, p)| !p.is_finite()) {
            return Err(bad(format!("point {k} = {p} is not finite")));
        }
        let mut pts: Vec<DVec3> = Vec::with_capacity(samples.len());
        for &p in samples {
            if pts.last().is_none_or(|q: &DVec3| q.distance(p) > DUPLICATE_SAMPLE * thickness) {
                pts.push(p);
            }
        }
        if pts.len() < 2 {
            return Err(bad(format!("has {} distinct points, needs at least 2", pts.len())));
        }
        if pts[pts.len() - 1].z < pts[0].z {
            pts.reverse();
        }
        if let Some(k) = (1..pts.len()).find(|&k| pts[k].z <= pts[k - 1].z) {
            return Err(bad(format!(
                "turns back in z near z = {} (a control curve must cross every height of the domain exactly once)",
                pts[k - 1].z
            )));
        }
        let snap = END_SNAP * thickness;
        let (z0, z1) = (pts[0].z, pts[pts.len() - 1].z);
        if z0 > snap || z1 < thickness - snap {
            return Err(bad(format!(
                "spans z {z0}..{z1} of the domain, needs 0..{thickness} (the full thickness of the domain)"
            )));
        }
        let at = |z: f64| -> DVec3 {
            let k = pts.partition_point(|p| p.z < z).clamp(1, pts.len() - 1);
            let (a, b) = (pts[k - 1], pts[k]);
            let s = ((z - a.z) / (b.z - a.z)).clamp(0.0, 1.0);
            let p = a.lerp(b, s);
            DVec3::new(p.x, p.y, z)
        };
        let mut out = Vec::with_capacity(pts.len());
        out.push(at(0.0));
        out.extend(pts.iter().copied().filter(|p| p.z > snap && p.z < thickness - snap));
        out.push(at(thickness));
        Ok(out)
    }

    /// A curve through `points` with the given interpolation.
    pub fn through(points: Vec<DVec3>, interpolation: Interpolation) -> Self {
        ControlCurve::Points { points, interpolation, tangents: None }
    }

    /// Check the curve against the domain; `index` names it in the error (a point farther
    /// than [`MAX_PERIODS`] domain sizes in x or y is one).
    pub fn validate(&self, index: usize, domain: &Domain) -> Result<()> {
        let t = domain.thickness();
        let bad = |reason: String| Err(Error::Curve { index, reason });
        match self {
            ControlCurve::Points { points, interpolation, tangents } => {
                if points.len() < 2 {
                    return bad(format!("needs at least 2 points, has {}", points.len()));
                }
                if let Some((k, p)) = points.iter().enumerate().find(|(_, p)| !p.is_finite()) {
                    return bad(format!("point {k} = {p} is not finite"));
                }
                // A site may wind around the periodic domain, but not by thousands of periods
                // (found by fuzzing: a coordinate of 2.5e11 overflowed the image search).
                let (w, h) = (domain.width(), domain.height());
                if let Some((k, p)) = points
                    .iter()
                    .enumerate()
                    .find(|(_, p)| p.x.abs() > MAX_PERIODS * w || p.y.abs() > MAX_PERIODS * h)
                {
                    return bad(format!(
                        "point {k} = {p} is more than {MAX_PERIODS} domain widths ({w} x {h}) from the domain"
                    ));
                }
                let (z0, z1) = (points[0].z, points[points.len() - 1].z);
                if z0.abs() > SPAN_TOLERANCE * t || (z1 - t).abs() > SPAN_TOLERANCE * t {
                    return bad(format!(
                        "does not span the thickness: z runs from {z0} to {z1}, expected 0 to {t}"
                    ));
                }
                if let Some(k) = (1..points.len()).find(|&k| points[k].z <= points[k - 1].z) {
                    return bad(format!(
                        "turns back in z at point {k} (z = {} after z = {}): a control curve must cross each layer once",
                        points[k].z,
                        points[k - 1].z
                    ));
                }
                if let Some(tg) = tangents {
                    if *interpolation != Interpolation::Hermite {
                        return bad("tangents are only used by hermite interpolation".into());
                    }
                    if tg.len() != points.len() {
                        return bad(format!("{} tangents for {} points", tg.len(), points.len()));
                    }
                    if let Some(k) = tg.iter().position(|v| !v.is_finite()) {
                        return bad(format!("tangent {k} is not finite"));
                    }
                }
                Ok(())
            }
            ControlCurve::Cosine { centre, amplitude, cycles, phase } => {
                if !(centre.is_finite() && amplitude.is_finite() && cycles.is_finite() && phase.is_finite()) {
                    return bad("cosine curve parameters must be finite".into());
                }
                Ok(())
            }
            ControlCurve::Circular { centre, radius, turns, phase } => {
                if !(centre.is_finite() && radius.is_finite() && turns.is_finite() && phase.is_finite()) {
                    return bad("circular curve parameters must be finite".into());
                }
                if *radius < 0.0 {
                    return bad(format!("radius {radius} is negative"));
                }
                Ok(())
            }
        }
    }

    /// Position of the curve in layer `z` (`thickness` is the domain's `T`).
    pub fn eval(&self, z: f64, thickness: f64) -> DVec2 {
        match self {
            ControlCurve::Points { points, interpolation, tangents } => {
                let k = segment_of(points, z);
                let (p0, p1) = (points[k], points[k + 1]);
                let dz = p1.z - p0.z;
                let s = ((z - p0.z) / dz).clamp(0.0, 1.0);
                match interpolation {
                    Interpolation::Linear => p0.truncate().lerp(p1.truncate(), s),
                    Interpolation::Hermite => {
                        let m0 = tangent(points, tangents.as_deref(), k) * dz;
                        let m1 = tangent(points, tangents.as_deref(), k + 1) * dz;
                        let (s2, s3) = (s * s, s * s * s);
                        p0.truncate() * (2.0 * s3 - 3.0 * s2 + 1.0)
                            + m0 * (s3 - 2.0 * s2 + s)
                            + p1.truncate() * (-2.0 * s3 + 3.0 * s2)
                            + m1 * (s3 - s2)
                    }
                }
            }
            ControlCurve::Cosine { centre, amplitude, cycles, phase } => {
                let a = std::f64::consts::TAU * cycles * z / thickness + phase;
                *centre + *amplitude * a.cos()
            }
            ControlCurve::Circular { centre, radius, turns, phase } => {
                let a = phase + std::f64::consts::TAU * turns * z / thickness;
                *centre + *radius * DVec2::new(a.cos(), a.sin())
            }
        }
    }

    /// Heights the layer sampling must contain: the control points' `z` (kinks of polylines).
    pub fn knots(&self) -> Vec<f64> {
        match self {
            ControlCurve::Points { points, .. } => points.iter().map(|p| p.z).collect(),
            _ => Vec::new(),
        }
    }

    /// Whether the curve is a straight segment between each pair of its knots.
    pub fn is_piecewise_linear(&self) -> bool {
        matches!(self, ControlCurve::Points { interpolation: Interpolation::Linear, .. })
    }
}

/// Index `k` of the segment `points[k]..points[k+1]` that contains height `z`.
fn segment_of(points: &[DVec3], z: f64) -> usize {
    let last = points.len() - 2;
    match points.binary_search_by(|p| p.z.total_cmp(&z)) {
        Ok(k) => k.min(last),
        Err(k) => k.saturating_sub(1).min(last),
    }
}

/// Hermite tangent `dx/dz, dy/dz` at point `k`: given, or by finite differences.
fn tangent(points: &[DVec3], tangents: Option<&[DVec2]>, k: usize) -> DVec2 {
    if let Some(t) = tangents {
        return t[k];
    }
    let (a, b) = (points[k.saturating_sub(1)], points[(k + 1).min(points.len() - 1)]);
    (b.truncate() - a.truncate()) / (b.z - a.z)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn host_samples_are_oriented_and_cut_to_the_thickness() {
        let down = [DVec3::new(1.0, 1.0, 2.5), DVec3::new(0.5, 0.5, 1.0), DVec3::new(0.0, 0.0, -0.5)];
        let pts = ControlCurve::from_samples(3, &down, 2.0).expect("valid");
        assert_eq!(pts.first().map(|p| p.z), Some(0.0));
        assert_eq!(pts.last().map(|p| p.z), Some(2.0));
        assert_eq!(pts.len(), 3);
        // Linear between (0, 0, -0.5) and (0.5, 0.5, 1): z = 0 at a third of the way.
        assert!((pts[0].x - 0.5 / 3.0).abs() < 1e-15, "{:?}", pts[0]);
        let back =
            [DVec3::ZERO, DVec3::new(0.0, 0.0, 1.0), DVec3::new(0.0, 0.0, 0.5), DVec3::new(0.0, 0.0, 2.0)];
        assert!(
            matches!(ControlCurve::from_samples(1, &back, 2.0), Err(Error::Curve { index: 1, reason }) if reason.contains("turns back"))
        );
        let short = [DVec3::ZERO, DVec3::new(0.0, 0.0, 1.0)];
        assert!(
            matches!(ControlCurve::from_samples(0, &short, 2.0), Err(Error::Curve { reason, .. }) if reason.contains("spans"))
        );
        let nan = [DVec3::ZERO, DVec3::splat(f64::NAN)];
        assert!(
            matches!(ControlCurve::from_samples(0, &nan, 2.0), Err(Error::Curve { reason, .. }) if reason.contains("finite"))
        );
    }

    fn domain() -> Domain {
        Domain::new(1.0, 1.0, 2.0).expect("valid domain")
    }

    #[test]
    fn line_interpolates_linearly() {
        let c = ControlCurve::line(DVec2::new(0.0, 0.0), DVec2::new(1.0, 2.0), 2.0);
        c.validate(0, &domain()).expect("valid");
        assert!((c.eval(1.0, 2.0) - DVec2::new(0.5, 1.0)).length() < 1e-15);
    }

    #[test]
    fn hermite_passes_through_its_points_with_given_tangents() {
        let pts = vec![DVec3::new(0.0, 0.0, 0.0), DVec3::new(0.3, 0.1, 1.0), DVec3::new(0.0, 0.2, 2.0)];
        let c = ControlCurve::Points {
            points: pts.clone(),
            interpolation: Interpolation::Hermite,
            tangents: Some(vec![DVec2::ZERO, DVec2::new(0.1, 0.0), DVec2::ZERO]),
        };
        c.validate(0, &domain()).expect("valid");
        for p in &pts {
            assert!((c.eval(p.z, 2.0) - p.truncate()).length() < 1e-12);
        }
        // Derivative at the middle point matches the given tangent.
        let h = 1e-6;
        let d = (c.eval(1.0 + h, 2.0) - c.eval(1.0 - h, 2.0)) / (2.0 * h);
        assert!((d - DVec2::new(0.1, 0.0)).length() < 1e-6);
    }

    #[test]
    fn rejects_bad_curves_with_named_reasons() {
        let d = domain();
        let nan = ControlCurve::line(DVec2::new(f64::NAN, 0.0), DVec2::ZERO, 2.0);
        assert!(
            matches!(nan.validate(3, &d), Err(Error::Curve { index: 3, ref reason }) if reason.contains("not finite"))
        );
        let short = ControlCurve::line(DVec2::ZERO, DVec2::ZERO, 1.0);
        assert!(
            matches!(short.validate(0, &d), Err(Error::Curve { ref reason, .. }) if reason.contains("span"))
        );
        let back = ControlCurve::through(
            vec![
                DVec3::new(0.0, 0.0, 0.0),
                DVec3::new(0.0, 0.0, 1.5),
                DVec3::new(0.0, 0.0, 1.0),
                DVec3::new(0.0, 0.0, 2.0),
            ],
            Interpolation::Linear,
        );
        assert!(
            matches!(back.validate(0, &d), Err(Error::Curve { ref reason, .. }) if reason.contains("turns back"))
        );
        let neg = ControlCurve::Circular { centre: DVec2::ZERO, radius: -1.0, turns: 1.0, phase: 0.0 };
        assert!(neg.validate(0, &d).is_err());
    }

    #[test]
    fn parametric_curves_evaluate() {
        let c = ControlCurve::Circular { centre: DVec2::new(0.5, 0.5), radius: 0.1, turns: 0.25, phase: 0.0 };
        assert!((c.eval(2.0, 2.0) - DVec2::new(0.5, 0.6)).length() < 1e-12);
        let c = ControlCurve::Cosine {
            centre: DVec2::ZERO,
            amplitude: DVec2::new(0.1, 0.0),
            cycles: 1.0,
            phase: 0.0,
        };
        assert!((c.eval(1.0, 2.0) - DVec2::new(-0.1, 0.0)).length() < 1e-12);
    }
}
