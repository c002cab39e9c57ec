//! Layer stacks: the thesis's design input (3.2.1.2, 3.4.2). A designer places the sites of a
//! few control layers (often wallpaper orbits), the stack matches the points of consecutive
//! layers and interpolates them into control curves.
//!
//! Every layer must hold the same number of points. Wallpaper layers of groups of different
//! orders meet at the least common multiple of their orders (thesis 3.4.2: a p4 layer of three
//! motif points and a p6 layer of one motif point both have 12 points in the cell).

use glam::{DVec2, DVec3};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::input::wallpaper::{self, Group};
use crate::input::Domain;
use crate::input::{ControlCurve, Interpolation};

/// Relative tolerance (of `T`) for the bottom and top layers to count as `z = 0` and `z = T`.
const END_TOLERANCE: f64 = 1e-9;

/// How the points of consecutive layers are paired into curves.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Matching {
    /// Point `k` of every layer belongs to curve `k` (orbits of one motif line up this way).
    #[default]
    InOrder,
    /// The assignment between consecutive layers that minimises the total squared periodic
    /// displacement (Hungarian algorithm, `O(n^3)`): curves take the shortest way on the torus.
    Nearest,
}

/// The sites of one control layer at height `z`, in domain coordinates.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ControlLayer {
    /// Height of the layer, `0 <= z <= T`.
    pub z: f64,
    /// The sites (any real values: the domain is a torus).
    pub points: Vec<DVec2>,
    /// For a wallpaper layer ([`group_layer`]): the orbit its points are.
    #[serde(skip)]
    pub origin: Option<OrbitOrigin>,
}

impl ControlLayer {
    /// A layer of plain points.
    pub fn new(z: f64, points: Vec<DVec2>) -> Self {
        Self { z, points, origin: None }
    }
}

/// The wallpaper orbit a layer's points are: the group, its cell, the motif as given and,
/// per point, the motif point and the linear part of the group element that made it.
#[derive(Clone, Debug, PartialEq)]
pub struct OrbitOrigin {
    /// The group.
    pub group: Group,
    /// The cell `(w, h)` the group acts on.
    pub cell: DVec2,
    /// The motif points, unwrapped as given.
    pub motif: Vec<DVec2>,
    /// Per point of the layer.
    pub of_point: Vec<wallpaper::PointOrigin>,
}

impl OrbitOrigin {
    /// Whether `other` is the orbit of a motif of the same size under the same group, cell
    /// and elements, point by point (so that its motion is the motif's, moved by each
    /// element).
    fn lines_up_with(&self, other: &OrbitOrigin) -> bool {
        self.group == other.group
            && self.cell == other.cell
            && self.motif.len() == other.motif.len()
            && self.of_point.len() == other.of_point.len()
            && self
                .of_point
                .iter()
                .zip(&other.of_point)
                .all(|(a, b)| a.0 == b.0 && (a.1 - b.1).to_cols_array().iter().all(|x| x.abs() <= 1e-12))
    }
}

/// Control layers from `z = 0` to `z = T`, how their points are matched, and how the
/// resulting control curves interpolate them.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LayerStack {
    /// The layers, by strictly increasing `z`; the first at `0`, the last at `T`.
    pub layers: Vec<ControlLayer>,
    /// How points of consecutive layers are paired.
    pub matching: Matching,
    /// How each curve joins its control points.
    pub interpolation: Interpolation,
}

impl LayerStack {
    /// The control curves through the layers, one per point of the bottom layer. Each step from
    /// a layer to the next goes to the nearest periodic image of the partner point, so the
    /// curves are unwrapped (they may leave the fundamental rectangle).
    ///
    /// Orbits of one motif under one group (every layer a [`group_layer`] of the same group,
    /// cell and motif size) matched in order are the group's images of the motif's own
    /// curves: each point moves by the motif point's displacement (the shortest modulo the
    /// group's lattice) under the point's group element. So the curves have the group's
    /// symmetry exactly, however far the motif moves; a curve may end on the point of another
    /// cell's copy.
    ///
    /// Errors ([`Error::Layer`]): fewer than 2 layers, a non-finite `z` or point, an empty
    /// layer, `z` not strictly increasing, a bottom layer off `z = 0` or a top layer off
    /// `z = T`, or layers with different numbers of points (the message explains the least
    /// common multiple rule). [`Error::CoincidentSites`] if two resulting curves meet.
    pub fn curves(&self, domain: &Domain) -> Result<Vec<ControlCurve>> {
        let zs = validate_layers(&self.layers, domain)?;
        let first = self.layers[0].points.len();
        if let Some((index, layer)) = self.layers.iter().enumerate().find(|(_, l)| l.points.len() != first) {
            return Err(count_mismatch(index, layer.points.len(), first, None, None));
        }
        let period = domain.size.truncate();
        if self.matching == Matching::InOrder {
            if let Some(curves) = self.orbit_curves(&zs, period) {
                crate::input::check_separation(&curves, domain)?;
                return Ok(curves);
            }
        }
        // `order[l][k]`: the point of layer `l` that curve `k` passes through.
        let mut order: Vec<Vec<usize>> = vec![(0..first).collect()];
        for l in 1..self.layers.len() {
            let previous = &order[l - 1];
            let next = match self.matching {
                Matching::InOrder => (0..first).collect(),
                Matching::Nearest => {
                    let (from, to) = (&self.layers[l - 1].points, &self.layers[l].points);
                    let partner = nearest_assignment(from, to, period);
                    previous.iter().map(|&p| partner[p]).collect()
                }
            };
            order.push(next);
        }
        let curves: Vec<ControlCurve> = (0..first)
            .map(|k| {
                let mut p = self.layers[0].points[k];
                let mut points = Vec::with_capacity(self.layers.len());
                points.push(p.extend(zs[0]));
                for l in 1..self.layers.len() {
                    let q = self.layers[l].points[order[l][k]];
                    p += nearest_image(q - p, period);
                    points.push(DVec3::new(p.x, p.y, zs[l]));
                }
                ControlCurve::Points { points, interpolation: self.interpolation, tangents: None }
            })
            .collect();
        crate::input::check_separation(&curves, domain)?;
        Ok(curves)
    }
}

impl LayerStack {
    /// The curves of a stack of orbits of one motif that line up ([`OrbitOrigin`]), if it
    /// is one and the curves end on every layer's points once each (a motif point that moves
    /// onto or off a rotation centre or mirror, where its orbit has fewer points, may not:
    /// then the caller matches the points by nearest image instead).
    fn orbit_curves(&self, zs: &[f64], period: DVec2) -> Option<Vec<ControlCurve>> {
        let first = self.layers[0].origin.as_ref()?;
        let origins: Vec<&OrbitOrigin> =
            self.layers.iter().map(|l| l.origin.as_ref()).collect::<Option<_>>()?;
        if !origins.iter().all(|o| o.lines_up_with(first)) {
            return None;
        }
        let [w, h] = first.cell.to_array();
        // The motif's displacement from layer to layer, shortest modulo the group lattice.
        let steps: Vec<Vec<DVec2>> = origins
            .windows(2)
            .map(|o| {
                o[0].motif
                    .iter()
                    .zip(&o[1].motif)
                    .map(|(&a, &b)| first.group.shortest_displacement(b - a, w, h))
                    .collect()
            })
            .collect();
        let curves = self.layers[0]
            .points
            .iter()
            .zip(&first.of_point)
            .map(|(&p0, &(motif, linear))| {
                let mut p = p0;
                let mut points = vec![p.extend(zs[0])];
                for (l, step) in steps.iter().enumerate() {
                    p += linear * step[motif as usize];
                    points.push(p.extend(zs[l + 1]));
                }
                ControlCurve::Points { points, interpolation: self.interpolation, tangents: None }
            })
            .collect::<Vec<_>>();
        let spacing = (period.x * period.y / curves.len().max(1) as f64).sqrt();
        let through_every_point = self.layers.iter().enumerate().skip(1).all(|(l, layer)| {
            let ends: Vec<DVec2> = curves.iter().map(|c| c.eval(zs[l], zs[zs.len() - 1])).collect();
            one_to_one(&ends, &layer.points, period, ORBIT_MATCH * spacing)
        });
        through_every_point.then_some(curves)
    }
}

/// Relative (of the mean spacing) distance within which an orbit curve's end is its layer's
/// point.
const ORBIT_MATCH: f64 = 1e-9;

/// Whether every point of `ends` lies within `tol` of a point of `points` (modulo `period`),
/// each point hit exactly once.
fn one_to_one(ends: &[DVec2], points: &[DVec2], period: DVec2, tol: f64) -> bool {
    if ends.len() != points.len() {
        return false;
    }
    let index = crate::geom::PeriodicIndex::new(points, period);
    let mut hit = vec![false; points.len()];
    ends.iter().all(|&e| {
        let found = index.find(points, e, tol).map(|(i, _)| i as usize);
        found.is_some_and(|i| !std::mem::replace(&mut hit[i], true))
    })
}

/// A control layer at height `z`: the orbit of `motif` under `group`, whose cell is the
/// domain divided by `repeat = [nx, ny]` (thesis 3.4.2; [`wallpaper::orbit`]). Motif points
/// are in domain units and wrapped into the cell.
///
/// Errors: those of [`wallpaper::orbit`] ([`Error::Input`]: a cell the group cannot act on,
/// an empty or non-finite motif, a zero in `repeat`).
pub fn group_layer(
    z: f64,
    group: Group,
    motif: &[DVec2],
    domain: &Domain,
    repeat: [usize; 2],
) -> Result<ControlLayer> {
    let [nx, ny] = repeat;
    if nx == 0 || ny == 0 {
        return Err(Error::Input(format!(
            "wallpaper group {}: repeat [{nx}, {ny}] must be at least 1 in both directions",
            group.name()
        )));
    }
    let (w, h) = (domain.width() / nx as f64, domain.height() / ny as f64);
    let (points, of_point) = wallpaper::orbit_with_origins(group, motif, w, h, repeat)?;
    let origin = OrbitOrigin { group, cell: DVec2::new(w, h), motif: motif.to_vec(), of_point };
    Ok(ControlLayer { z, points, origin: Some(origin) })
}

/// Checks everything but the point counts; returns the heights with the ends snapped to
/// exactly `0` and `T`.
fn validate_layers(layers: &[ControlLayer], domain: &Domain) -> Result<Vec<f64>> {
    let t = domain.thickness();
    if layers.len() < 2 {
        return Err(Error::Layer {
            index: layers.len(),
            reason: format!(
                "missing: a layer stack needs at least 2 layers (z = 0 and z = T = {t}), got {}",
                layers.len()
            ),
        });
    }
    let mut zs = Vec::with_capacity(layers.len());
    for (index, layer) in layers.iter().enumerate() {
        let bad = |reason: String| Err(Error::Layer { index, reason });
        if !layer.z.is_finite() {
            return bad(format!("z = {} is not finite", layer.z));
        }
        if layer.points.is_empty() {
            return bad("has no points".into());
        }
        if let Some((k, p)) = layer.points.iter().enumerate().find(|(_, p)| !p.is_finite()) {
            return bad(format!("point {k} = ({}, {}) is not finite", p.x, p.y));
        }
        if index > 0 && layer.z <= layers[index - 1].z {
            return bad(format!(
                "z = {} is not above layer {} (z = {}): layers must be strictly increasing in z",
                layer.z,
                index - 1,
                layers[index - 1].z
            ));
        }
        zs.push(layer.z);
    }
    let last = layers.len() - 1;
    if zs[0].abs() > END_TOLERANCE * t {
        return Err(Error::Layer {
            index: 0,
            reason: format!("the bottom layer must be at z = 0, got z = {}", zs[0]),
        });
    }
    if (zs[last] - t).abs() > END_TOLERANCE * t {
        return Err(Error::Layer {
            index: last,
            reason: format!("the top layer must be at z = T = {t}, got z = {}", zs[last]),
        });
    }
    zs[0] = 0.0;
    zs[last] = t;
    if zs[1] <= 0.0 || zs[last - 1] >= t {
        let index = if zs[1] <= 0.0 { 1 } else { last - 1 };
        return Err(Error::Layer {
            index,
            reason: format!("z = {} coincides with the bottom or top layer", zs[index]),
        });
    }
    Ok(zs)
}

/// Where a layer came from, for a more specific point-count message: a wallpaper group and
/// the number of motif points that made its orbit.
pub(crate) type Origin<'a> = Option<(&'a str, usize)>;

/// The error for layer `index` having `count` points where layer 0 has `first` (thesis 3.4.2:
/// groups of different orders meet at the least common multiple of their point counts).
pub(crate) fn count_mismatch(
    index: usize,
    count: usize,
    first: usize,
    origin: Origin,
    first_origin: Origin,
) -> Error {
    // An empty layer has no least common multiple with anything (and would divide by zero).
    if count == 0 || first == 0 {
        let empty = if first == 0 { 0 } else { index };
        return Error::Layer { index: empty, reason: "has no points".into() };
    }
    let lcm = count / gcd(count, first) * first;
    let advice = |layer: usize, n: usize, origin: Origin| -> Option<String> {
        let factor = lcm / n;
        (factor > 1).then(|| match origin {
            Some((group, motif)) => format!("give {group} {} motif points (layer {layer})", factor * motif),
            None => format!("give layer {layer} {factor} times as many points ({lcm})"),
        })
    };
    let hints: Vec<String> =
        [advice(0, first, first_origin), advice(index, count, origin)].into_iter().flatten().collect();
    Error::Layer {
        index,
        reason: format!(
            "layer {index} has {count} points but layer 0 has {first}: every layer needs the same number of \
             sites, and groups of different orders meet at the least common multiple ({lcm}): {}",
            hints.join(" and ")
        ),
    }
}

fn gcd(mut a: usize, mut b: usize) -> usize {
    while b != 0 {
        (a, b) = (b, a % b);
    }
    a.max(1)
}

pub(crate) use crate::geom::nearest_image;

/// For each point of `from`, the index of its partner in `to` (same lengths) under the
/// assignment minimising the total squared periodic displacement.
fn nearest_assignment(from: &[DVec2], to: &[DVec2], period: DVec2) -> Vec<usize> {
    let cost: Vec<Vec<f64>> = from
        .iter()
        .map(|&p| to.iter().map(|&q| nearest_image(q - p, period).length_squared()).collect())
        .collect();
    hungarian(&cost)
}

/// Minimum-cost perfect assignment of a square cost matrix: row `i` gets column `result[i]`.
/// The shortest augmenting path method with potentials (Kuhn-Munkres, Jonker-Volgenant form),
/// `O(n^3)`, deterministic.
fn hungarian(cost: &[Vec<f64>]) -> Vec<usize> {
    let n = cost.len();
    // 1-based: row 0 and column 0 are the virtual start of each augmenting path.
    let mut u = vec![0.0; n + 1];
    let mut v = vec![0.0; n + 1];
    let mut row_of = vec![0usize; n + 1];
    let mut way = vec![0usize; n + 1];
    for i in 1..=n {
        row_of[0] = i;
        let mut j0 = 0;
        let mut min_to = vec![f64::INFINITY; n + 1];
        let mut used = vec![false; n + 1];
        loop {
            used[j0] = true;
            let i0 = row_of[j0];
            let mut delta = f64::INFINITY;
            let mut j1 = 0;
            for j in 1..=n {
                if used[j] {
                    continue;
                }
                let reduced = cost[i0 - 1][j - 1] - u[i0] - v[j];
                if reduced < min_to[j] {
                    min_to[j] = reduced;
                    way[j] = j0;
                }
                if min_to[j] < delta {
                    delta = min_to[j];
                    j1 = j;
                }
            }
            if j1 == 0 {
                // Only possible with non-finite costs; the remaining columns are all used.
                break;
            }
            for j in 0..=n {
                if used[j] {
                    u[row_of[j]] += delta;
                    v[j] -= delta;
                } else {
                    min_to[j] -= delta;
                }
            }
            j0 = j1;
            if row_of[j0] == 0 {
                break;
            }
        }
        while j0 != 0 {
            let j1 = way[j0];
            row_of[j0] = row_of[j1];
            j0 = j1;
        }
    }
    let mut result = vec![0usize; n];
    for j in 1..=n {
        if row_of[j] > 0 {
            result[row_of[j] - 1] = j - 1;
        }
    }
    result
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn domain() -> Domain {
        Domain::new(2.0, 1.0, 1.0).expect("valid domain")
    }

    fn layer(z: f64, points: &[[f64; 2]]) -> ControlLayer {
        ControlLayer::new(z, points.iter().map(|&p| DVec2::from(p)).collect())
    }

    fn stack(layers: Vec<ControlLayer>, matching: Matching) -> LayerStack {
        LayerStack { layers, matching, interpolation: Interpolation::Linear }
    }

    fn layer_error(result: Result<Vec<ControlCurve>>) -> (usize, String) {
        match result {
            Err(Error::Layer { index, reason }) => (index, reason),
            other => panic!("expected a layer error, got {other:?}"),
        }
    }

    #[test]
    fn in_order_curves_unwrap_to_the_nearest_image() {
        let s = stack(
            vec![layer(0.0, &[[1.9, 0.5], [0.5, 0.05]]), layer(1.0, &[[0.1, 0.5], [0.5, 0.95]])],
            Matching::InOrder,
        );
        let curves = s.curves(&domain()).expect("valid stack");
        assert_eq!(curves.len(), 2);
        let t = 1.0;
        assert!((curves[0].eval(1.0, t) - DVec2::new(2.1, 0.5)).length() < 1e-12);
        assert!((curves[1].eval(1.0, t) - DVec2::new(0.5, -0.05)).length() < 1e-12);
        assert!((curves[0].eval(0.5, t) - DVec2::new(2.0, 0.5)).length() < 1e-12);
    }

    #[test]
    fn nearest_matching_recovers_a_permuted_and_shifted_set() {
        let d = domain();
        let bottom: Vec<DVec2> = (0..40)
            .map(|k| {
                let f = k as f64;
                DVec2::new((f * 0.618_034).fract() * 2.0, (f * 0.414_214 + 0.1).fract())
            })
            .collect();
        let shift = DVec2::new(0.013, -0.007);
        // Permute (a fixed shuffle) and wrap the shifted points into the domain.
        let mut top: Vec<(usize, DVec2)> = bottom
            .iter()
            .enumerate()
            .map(|(k, &p)| {
                let q = p + shift;
                (k, q - (q / DVec2::new(2.0, 1.0)).floor() * DVec2::new(2.0, 1.0))
            })
            .collect();
        top.sort_by_key(|a| (a.0 * 17) % 41);
        let s = LayerStack {
            layers: vec![
                ControlLayer::new(0.0, bottom.clone()),
                ControlLayer::new(1.0, top.iter().map(|t| t.1).collect()),
            ],
            matching: Matching::Nearest,
            interpolation: Interpolation::Linear,
        };
        let curves = s.curves(&d).expect("valid stack");
        for (k, c) in curves.iter().enumerate() {
            let moved = c.eval(1.0, 1.0) - c.eval(0.0, 1.0);
            assert!((moved - shift).length() < 1e-12, "curve {k} moved by {moved}");
            assert!((c.eval(0.0, 1.0) - bottom[k]).length() < 1e-15);
        }
        // In order, the permutation would send curves across the domain.
        let in_order = LayerStack { matching: Matching::InOrder, ..s };
        let curves = in_order.curves(&d).expect("valid stack");
        assert!(curves.iter().any(|c| (c.eval(1.0, 1.0) - c.eval(0.0, 1.0) - shift).length() > 0.1));
    }

    #[test]
    fn orbits_in_order_move_with_their_motif() {
        // A p4 motif point crossing its cell's edge (y from 0.02 to -0.03) in a domain of two
        // cells: every curve moves by its quarter turn of the motif's displacement, and the
        // curve set is the orbit of the motif's curve (so each cell's copy is a translate).
        let d = Domain::new(1.0, 2.0, 1.0).expect("valid domain");
        let (m0, m1) = (DVec2::new(0.3, 0.02), DVec2::new(0.35, -0.03));
        let s = stack(
            vec![
                group_layer(0.0, Group::P4, &[m0], &d, [1, 2]).expect("p4"),
                group_layer(1.0, Group::P4, &[m1], &d, [1, 2]).expect("p4"),
            ],
            Matching::InOrder,
        );
        let curves = s.curves(&d).expect("valid stack");
        assert_eq!(curves.len(), 8);
        let delta = m1 - m0;
        for (k, c) in curves.iter().enumerate() {
            let moved = c.eval(1.0, 1.0) - c.eval(0.0, 1.0);
            assert!((moved.length() - delta.length()).abs() < 1e-12, "curve {k} moved by {moved}");
        }
        // The top ends are the top layer's points, each once, modulo the domain.
        let top = group_layer(1.0, Group::P4, &[m1], &d, [1, 2]).expect("p4").points;
        for p in &top {
            let hits = curves
                .iter()
                .filter(|c| nearest_image(c.eval(1.0, 1.0) - *p, d.size.truncate()).length() < 1e-12)
                .count();
            assert_eq!(hits, 1, "top point {p}");
        }
        // A stack mixing a group layer with plain points takes the nearest image, as before.
        let plain = layer(1.0, &top.iter().map(|p| p.to_array()).collect::<Vec<_>>());
        let mixed = stack(
            vec![group_layer(0.0, Group::P4, &[m0], &d, [1, 2]).expect("p4"), plain],
            Matching::InOrder,
        );
        let curves = mixed.curves(&d).expect("valid stack");
        assert!(
            curves.iter().any(|c| (c.eval(1.0, 1.0) - c.eval(0.0, 1.0)).length() > 0.5),
            "the wrapped point jumps"
        );
    }

    #[test]
    fn orbits_whose_motif_moves_onto_a_mirror_fall_back_to_the_nearest_image() {
        // A p3m1 motif sliding along the mirror x = 1/2: the group elements would end two
        // curves on one point; the stack is still valid, matched by nearest image.
        let d = Domain::new(1.0, 3f64.sqrt(), 1.0).expect("valid domain");
        let (m0, m1) = (DVec2::new(0.5, 0.25), DVec2::new(0.5, 1.0));
        let s = stack(
            vec![
                group_layer(0.0, Group::P3m1, &[m0], &d, [1, 1]).expect("p3m1"),
                group_layer(1.0, Group::P3m1, &[m1], &d, [1, 1]).expect("p3m1"),
            ],
            Matching::InOrder,
        );
        assert!(s.orbit_curves(&[0.0, 1.0], d.size.truncate()).is_none(), "the group elements collide");
        let curves = s.curves(&d).expect("valid stack");
        let top = &s.layers[1].points;
        let ends: Vec<DVec2> = curves.iter().map(|c| c.eval(1.0, 1.0)).collect();
        assert!(one_to_one(&ends, top, d.size.truncate(), 1e-9), "every top point once");
    }

    #[test]
    fn nearest_matching_follows_the_partner_through_every_layer() {
        let d = domain();
        let s = stack(
            vec![
                layer(0.0, &[[0.2, 0.2], [1.2, 0.7]]),
                layer(0.5, &[[1.25, 0.7], [0.25, 0.2]]),
                layer(1.0, &[[0.3, 0.2], [1.3, 0.7]]),
            ],
            Matching::Nearest,
        );
        let curves = s.curves(&d).expect("valid stack");
        assert!((curves[0].eval(0.5, 1.0) - DVec2::new(0.25, 0.2)).length() < 1e-12);
        assert!((curves[1].eval(1.0, 1.0) - DVec2::new(1.3, 0.7)).length() < 1e-12);
    }

    #[test]
    fn count_mismatch_explains_the_lcm_rule() {
        let d = Domain::new(1.0, 1.0, 1.0).expect("valid domain");
        let p4 = group_layer(0.0, Group::P4, &[DVec2::new(0.1, 0.2)], &d, [1, 1]).expect("p4 layer");
        let bottom = p4.points.len();
        let six = [[0.1, 0.1], [0.2, 0.1], [0.3, 0.1], [0.4, 0.1], [0.5, 0.1], [0.6, 0.1]];
        let s = stack(vec![p4, layer(1.0, &six)], Matching::InOrder);
        let (index, reason) = layer_error(s.curves(&d));
        assert_eq!(index, 1);
        assert_eq!(bottom, 4);
        assert!(reason.contains("layer 1 has 6 points but layer 0 has 4"), "{reason}");
        assert!(reason.contains("least common multiple (12)"), "{reason}");
        assert!(reason.contains("give layer 0 3 times") && reason.contains("layer 1 2 times"), "{reason}");
        // With the groups known (as the sites file knows them), the advice names motif points.
        let Error::Layer { reason, .. } = count_mismatch(1, 12, 4, Some(("p6", 1)), Some(("p4", 1))) else {
            panic!("a layer error");
        };
        assert!(
            reason.ends_with(
                "layer 1 has 12 points but layer 0 has 4: every layer needs the same number of sites, and \
                 groups of different orders meet at the least common multiple (12): give p4 3 motif points (layer 0)"
            ),
            "{reason}"
        );
    }

    #[test]
    fn z_order_and_ends_are_checked() {
        let d = domain();
        let p = [[0.5, 0.5]];
        let cases: Vec<(Vec<ControlLayer>, usize, &str)> = vec![
            (vec![layer(0.0, &p)], 1, "at least 2 layers"),
            (vec![], 0, "at least 2 layers"),
            (vec![layer(0.0, &p), layer(0.6, &p), layer(0.4, &p), layer(1.0, &p)], 2, "strictly increasing"),
            (vec![layer(0.0, &p), layer(0.5, &p), layer(0.5, &p), layer(1.0, &p)], 2, "strictly increasing"),
            (vec![layer(0.1, &p), layer(1.0, &p)], 0, "bottom layer must be at z = 0"),
            (vec![layer(0.0, &p), layer(0.9, &p)], 1, "top layer must be at z = T = 1"),
            (vec![layer(0.0, &p), layer(f64::NAN, &p), layer(1.0, &p)], 1, "not finite"),
            (vec![layer(0.0, &p), layer(1.0, &[[f64::INFINITY, 0.0]])], 1, "point 0"),
            (vec![layer(0.0, &p), layer(1.0, &[])], 1, "no points"),
        ];
        for (layers, index, text) in cases {
            let (i, reason) = layer_error(stack(layers, Matching::InOrder).curves(&d));
            assert_eq!(i, index, "{reason}");
            assert!(reason.contains(text), "{reason} should mention '{text}'");
        }
        // Ends within the tolerance are snapped.
        let s = stack(vec![layer(1e-12, &p), layer(1.0 - 1e-12, &p)], Matching::InOrder);
        let curves = s.curves(&d).expect("snapped ends");
        assert_eq!(curves[0].knots(), vec![0.0, 1.0]);
    }

    #[test]
    fn coincident_curves_are_named() {
        let d = domain();
        let s = stack(
            vec![layer(0.0, &[[0.2, 0.5], [0.8, 0.5]]), layer(1.0, &[[0.8, 0.5], [0.2, 0.5]])],
            Matching::InOrder,
        );
        match s.curves(&d) {
            Err(Error::CoincidentSites { a: 0, b: 1, z, .. }) => assert!((z - 0.5).abs() < 1e-9),
            other => panic!("expected crossing curves to be coincident sites, got {other:?}"),
        }
    }

    #[test]
    fn group_layers_fill_the_domain() {
        let d = Domain::new(2.0, 2.0 * 3f64.sqrt(), 1.0).expect("valid domain");
        let l = group_layer(0.3, Group::P6, &[DVec2::new(0.1, 0.2)], &d, [2, 2]).expect("p6 layer");
        assert_eq!(l.points.len(), 4 * 12);
        assert_eq!(l.z, 0.3);
        assert!(group_layer(0.0, Group::P6, &[DVec2::ZERO], &d, [2, 1]).is_err(), "wrong aspect");
        assert!(group_layer(0.0, Group::P1, &[DVec2::ZERO], &d, [0, 1]).is_err());
    }

    #[test]
    fn matching_serialises_in_snake_case() {
        assert_eq!(serde_json::to_string(&Matching::InOrder).expect("json"), "\"in_order\"");
        assert_eq!(serde_json::to_string(&Matching::Nearest).expect("json"), "\"nearest\"");
    }

    /// Brute force over all permutations of up to 6 elements.
    fn brute_force(cost: &[Vec<f64>]) -> f64 {
        fn go(cost: &[Vec<f64>], row: usize, used: &mut Vec<bool>) -> f64 {
            if row == cost.len() {
                return 0.0;
            }
            let mut best = f64::INFINITY;
            for j in 0..cost.len() {
                if !used[j] {
                    used[j] = true;
                    best = best.min(cost[row][j] + go(cost, row + 1, used));
                    used[j] = false;
                }
            }
            best
        }
        go(cost, 0, &mut vec![false; cost.len()])
    }

    proptest! {
        #[test]
        fn hungarian_is_optimal(n in 1usize..7, values in prop::collection::vec(0.0..10.0f64, 36)) {
            let cost: Vec<Vec<f64>> = (0..n).map(|i| (0..n).map(|j| values[i * 6 + j]).collect()).collect();
            let assignment = hungarian(&cost);
            let mut seen = assignment.clone();
            seen.sort_unstable();
            prop_assert_eq!(seen, (0..n).collect::<Vec<_>>());
            let total: f64 = assignment.iter().enumerate().map(|(i, &j)| cost[i][j]).sum();
            prop_assert!((total - brute_force(&cost)).abs() < 1e-9);
        }
    }
}
