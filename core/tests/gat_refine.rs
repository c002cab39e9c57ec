//! Refinement of GAT interfaces onto the exact equidistant locus: between two skew lines the
//! interface must converge to the hyperbolic paraboloid `z = -a/(1+a^2) xy` (thesis eq. 2.2).
//! Prints the errors and convergence orders with and without refinement as `h` shrinks.

mod common;

use glam::DVec3;
use tessera_core::input::Skeleton;
use tessera_core::job::Control;
use tessera_core::{gat, Assembly, Domain, Neighbor};

const A: f64 = 0.6;
const W: f64 = 6.0;
const T: f64 = 4.0;
/// Half-width of the square around the saddle where the error is measured.
const WINDOW: f64 = 0.5;

fn skew_lines() -> (Domain, Vec<Skeleton>) {
    let c = DVec3::new(W / 2.0, W / 2.0, T / 2.0);
    let d1 = DVec3::new(1.0, A, 0.0).normalize();
    let d2 = DVec3::new(1.0, -A, 0.0).normalize();
    let half = 2.0;
    // Unequal, off-centre segments: their samples are not mirror images of each other (with
    // matched samples the faceted bisector happens to be inscribed in the paraboloid).
    let line = |p: DVec3, d: DVec3, from: f64, to: f64| Skeleton {
        segments: vec![[p + d * from, p + d * to]],
        triangles: vec![],
    };
    let domain = Domain::new(W, W, T).expect("domain");
    (domain, vec![line(c + DVec3::Z, d1, -half, half), line(c - DVec3::Z, d2, -half - 0.137, half + 0.071)])
}

/// Largest vertical distance from eq. 2.2 of the interface vertices and of the interface
/// triangle centroids within the window.
fn errors(a: &Assembly) -> (f64, f64) {
    let c = DVec3::new(W / 2.0, W / 2.0, T / 2.0);
    let off = |p: DVec3| {
        let q = p - c;
        (q.z + A / (1.0 + A * A) * q.x * q.y).abs()
    };
    let inside = |p: DVec3| (p.x - c.x).abs() <= WINDOW && (p.y - c.y).abs() <= WINDOW;
    let t = &a.tiles[0];
    let (mut vertex, mut centroid) = (0.0f64, 0.0f64);
    for (f, tri) in t.triangles.iter().enumerate() {
        if t.neighbors[f] != (Neighbor::Tile { id: 1, offset: [0, 0, 0] }) {
            continue;
        }
        let p = tri.map(|v| t.vertices[v as usize]);
        let m = (p[0] + p[1] + p[2]) / 3.0;
        if inside(m) {
            centroid = centroid.max(off(m));
            for q in p {
                vertex = vertex.max(off(q));
            }
        }
    }
    (vertex, centroid)
}

#[test]
fn refined_interfaces_converge_to_the_skew_line_bisector() {
    let (domain, skeletons) = skew_lines();
    let hs = [0.2, 0.1, 0.05];
    let mut rows = Vec::new();
    for &h in &hs {
        let plain = gat::build_with(domain, &skeletons, h, false, Control::default()).expect("tiles");
        let refined = gat::build_with(domain, &skeletons, h, true, Control::default()).expect("tiles");
        common::assert_tiling(&refined);
        rows.push((h, errors(&plain), errors(&refined)));
    }
    println!("h        plain vertex  plain centroid  refined vertex  refined centroid");
    for (h, p, r) in &rows {
        println!("{h:<8} {:<13.3e} {:<15.3e} {:<15.3e} {:.3e}", p.0, p.1, r.0, r.1);
    }
    let order = |e0: f64, e1: f64, h0: f64, h1: f64| (e0 / e1).ln() / (h0 / h1).ln();
    for k in 1..rows.len() {
        let (h0, p0, r0) = rows[k - 1];
        let (h1, p1, r1) = rows[k];
        println!(
            "orders {h0} -> {h1}: plain vertex {:.2}, plain centroid {:.2}, refined centroid {:.2}",
            order(p0.0, p1.0, h0, h1),
            order(p0.1, p1.1, h0, h1),
            order(r0.1, r1.1, h0, h1)
        );
    }
    for (h, p, r) in &rows {
        // Refined vertices lie on the exact bisector, and the largest deviation of the
        // refined interface (at its facets) is below that of the unrefined one (at its vertices).
        assert!(r.0 <= 1e-9, "h = {h}: refined vertex error {}", r.0);
        assert!(r.0.max(r.1) <= p.0.max(p.1), "h = {h}: refinement made the interface worse: {r:?} vs {p:?}");
    }
    for k in 1..rows.len() {
        let (h0, p0, r0) = rows[k - 1];
        let (h1, p1, r1) = rows[k];
        assert!(order(p0.0, p1.0, h0, h1) >= 1.8, "plain vertex error converges at second order: {rows:?}");
        assert!(order(r0.1, r1.1, h0, h1) >= 1.8, "refined facet error converges at second order: {rows:?}");
    }
}
