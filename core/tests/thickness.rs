//! Wall thickness against analytic cases (boxes in any orientation, the regular octahedron and
//! tetrahedron) and a brute-force trace (every triangle tried, a plane-then-inside test instead
//! of Moller-Trumbore, no grid) of every sample on lofts and GATs.

use glam::{DMat3, DVec3};
use tessera_core::analysis::blocks::MeshBlock;
use tessera_core::analysis::thickness::{assembly_wall_thickness, wall_thickness};
use tessera_core::job::Control;
use tessera_core::preset::{self, Params};
use tessera_core::{Neighbor, Tile};

fn tile(vertices: Vec<DVec3>, triangles: Vec<[u32; 3]>) -> Tile {
    let neighbors = vec![Neighbor::Top; triangles.len()];
    Tile { vertices, triangles, neighbors }
}

fn cuboid(size: DVec3, rotation: DMat3, shift: DVec3) -> Tile {
    let block = MeshBlock::cuboid("box", DVec3::ZERO, size);
    tile(block.vertices.iter().map(|&p| rotation * p + shift).collect(), block.triangles)
}

#[test]
fn a_box_is_as_thick_as_its_smallest_side_in_any_orientation() {
    for (k, size) in
        [DVec3::new(1.0, 2.0, 3.0), DVec3::new(0.05, 1.0, 1.0), DVec3::new(4.0, 4.0, 0.3)].iter().enumerate()
    {
        for r in 0..4 {
            let rotation =
                DMat3::from_euler(glam::EulerRot::XYZ, 0.3 * r as f64, 0.7 * k as f64, 1.1 * r as f64);
            let t = wall_thickness(&cuboid(*size, rotation, DVec3::new(0.5, -2.0, 7.0))).expect("a box");
            assert!((t.min - size.min_element()).abs() < 1e-12 * size.max_element(), "{size} {r}: {}", t.min);
        }
    }
    // By area: 12 of 22 of the surface is 1 thick (the 2 x 3 faces), 6 is 2, 4 is 3.
    let t = wall_thickness(&cuboid(DVec3::new(1.0, 2.0, 3.0), DMat3::IDENTITY, DVec3::ZERO)).expect("a box");
    assert_eq!((t.p01, t.median), (1.0, 1.0));
    let t = wall_thickness(&cuboid(DVec3::new(3.0, 2.0, 1.0), DMat3::IDENTITY, DVec3::ZERO)).expect("a box");
    assert_eq!((t.min, t.p01, t.median), (1.0, 1.0, 1.0));
    let t =
        wall_thickness(&cuboid(DVec3::new(1.0, 1.0, 5.0), DMat3::IDENTITY, DVec3::ZERO)).expect("a column");
    // 20 of 22 is 1 thick, the two 1 x 1 ends 5.
    assert_eq!((t.min, t.median), (1.0, 1.0));
}

#[test]
fn regular_solids_have_their_analytic_thickness() {
    // Octahedron |x|+|y|+|z| <= 1: parallel opposite faces 2/sqrt(3) apart.
    let v = vec![DVec3::X, DVec3::NEG_X, DVec3::Y, DVec3::NEG_Y, DVec3::Z, DVec3::NEG_Z];
    let mut tris = Vec::new();
    for (x, y, z) in
        [(0u32, 2u32, 4u32), (2, 1, 4), (1, 3, 4), (3, 0, 4), (2, 0, 5), (1, 2, 5), (3, 1, 5), (0, 3, 5)]
    {
        tris.push([x, y, z]);
    }
    let octahedron = tile(v, tris);
    assert!(octahedron.check().outward && octahedron.check().closed);
    let t = wall_thickness(&octahedron).expect("octahedron");
    assert!((t.min - 2.0 / 3f64.sqrt()).abs() < 1e-12, "{}", t.min);
    assert!((t.p01 - t.min).abs() < 1e-12 && (t.median - t.min).abs() < 1e-12);
    // Regular tetrahedron on alternate cube corners: the inward ray from a face centroid
    // meets the opposite vertex, the height 4/sqrt(3).
    let v = vec![
        DVec3::new(1.0, 1.0, 1.0),
        DVec3::new(1.0, -1.0, -1.0),
        DVec3::new(-1.0, 1.0, -1.0),
        DVec3::new(-1.0, -1.0, 1.0),
    ];
    let mut tetra = tile(v, vec![[0, 1, 2], [0, 3, 1], [0, 2, 3], [1, 3, 2]]);
    if !tetra.check().outward {
        tetra.triangles.iter_mut().for_each(|t| t.swap(1, 2));
    }
    let t = wall_thickness(&tetra).expect("tetrahedron");
    assert!((t.min - 4.0 / 3f64.sqrt()).abs() < 1e-12, "{}", t.min);
}

/// Where the ray `p + t d` (t > t_min) first meets any triangle of `tile`, by a method of its
/// own: the ray meets the triangle's plane, then the point is inside when it is on the inner
/// side of all three edges (signed areas against the normal), every triangle tried.
fn brute_force_exit(tile: &Tile, skip: usize, p: DVec3, d: DVec3, t_min: f64) -> Option<f64> {
    let mut best = f64::INFINITY;
    for (k, tri) in tile.triangles.iter().enumerate() {
        if k == skip {
            continue;
        }
        let [a, b, c] = tri.map(|i| tile.vertices[i as usize]);
        let n = (b - a).cross(c - a);
        let along = n.dot(d);
        if along.abs() < 1e-300 {
            continue;
        }
        let t = n.dot(a - p) / along;
        if t <= t_min || t >= best {
            continue;
        }
        let x = p + t * d;
        let slack = -1e-12 * n.length_squared();
        let inside = (b - a).cross(x - a).dot(n) >= slack
            && (c - b).cross(x - b).dot(n) >= slack
            && (a - c).cross(x - c).dot(n) >= slack;
        if inside {
            best = t;
        }
    }
    best.is_finite().then_some(best)
}

/// Every sample of the grid tracer equals the brute-force exit, and every triangle of
/// positive area gets one (closed tiles: no ray escapes), on lofts and GATs.
#[test]
fn every_sample_equals_a_brute_force_trace() {
    for name in ["hex-quad-hex", "pent-quad-pent", "scutoid", "pa3d", "satin"] {
        let (assembly, _) = preset::generate(name, &Params::new(), Control::default()).expect("builds");
        for tile in assembly.tiles.iter().take(3) {
            let (lo, hi) = tile.bounds();
            let t_min = 1e-9 * (hi - lo).length();
            let samples = tessera_core::analysis::thickness::samples(tile).expect("samples");
            assert!(
                samples.len() * 10 >= tile.triangles.len() * 9,
                "{name}: {} of {}",
                samples.len(),
                tile.triangles.len()
            );
            for (k, d, _, centroid) in samples {
                let [a, b, c] = tile.triangles[k].map(|i| tile.vertices[i as usize]);
                let inward = -(b - a).cross(c - a).normalize();
                let oracle = brute_force_exit(tile, k, centroid, inward, t_min);
                let d = d.unwrap_or_else(|| panic!("{name}: the ray of triangle {k} escaped a closed tile"));
                let oracle = oracle.unwrap_or_else(|| panic!("{name}: the oracle finds no exit for {k}"));
                assert!((d - oracle).abs() <= 1e-9 * (1.0 + oracle), "{name} triangle {k}: {d} vs {oracle}");
            }
            assert_eq!(wall_thickness(tile).expect("thickness").escaped, 0, "{name}");
        }
    }
}

/// An open mesh (a box without its top) counts the rays that escape.
#[test]
fn an_open_box_counts_its_escaping_rays() {
    let mut open = cuboid(DVec3::new(1.0, 1.0, 1.0), DMat3::IDENTITY, DVec3::ZERO);
    // Drop the two top triangles (every vertex at z = 1).
    let top = |t: &[u32; 3]| t.iter().all(|&i| open.vertices[i as usize].z == 1.0);
    let kept: Vec<[u32; 3]> = open.triangles.iter().filter(|t| !top(t)).copied().collect();
    assert_eq!(kept.len(), 10);
    open.neighbors.truncate(kept.len());
    open.triangles = kept;
    let t = wall_thickness(&open).expect("partial statistics");
    assert_eq!(t.escaped, 2, "the bottom's rays leave through the missing top");
    assert_eq!(t.min, 1.0);
    let far = tile(vec![DVec3::splat(f64::INFINITY), DVec3::ZERO, DVec3::X], vec![[0, 1, 2]]);
    let message = wall_thickness(&far).expect_err("not finite").to_string();
    assert!(message.contains("not finite"), "{message}");
}

#[test]
fn loft_tiles_are_thinnest_somewhere_inside_their_extent_whatever_the_threads() {
    let (assembly, _) = preset::generate("hex-quad-hex", &Params::new(), Control::default()).expect("builds");
    let one = tessera_core::job::with_threads(std::num::NonZeroUsize::new(1), || {
        assembly_wall_thickness(&assembly, Control::default())
    })
    .expect("thickness");
    let two = tessera_core::job::with_threads(std::num::NonZeroUsize::new(2), || {
        assembly_wall_thickness(&assembly, Control::default())
    })
    .expect("thickness");
    assert_eq!(one, two);
    for (tile, t) in assembly.tiles.iter().zip(&one) {
        let (lo, hi) = tile.bounds();
        assert!(t.min > 0.0 && t.min <= (hi - lo).min_element() + 1e-12, "{}", t.min);
        assert!((lo - DVec3::splat(1e-9)).cmple(t.at).all() && t.at.cmple(hi + DVec3::splat(1e-9)).all());
        assert!(t.min <= t.p01 && t.p01 <= t.median, "{t:?}");
    }
    // The 16 tiles are congruent (one unique shape): one thickness, to rounding.
    for t in &one {
        assert!((t.p01 - one[0].p01).abs() < 1e-9 && (t.median - one[0].median).abs() < 1e-9, "{t:?}");
    }
}

/// The smallest value follows the meshing at acute rims; the 1 % quantile does not: a finer
/// loft tolerance (more, smaller triangles) keeps p01 within a few per cent.
#[test]
fn the_one_percent_thickness_does_not_follow_the_meshing() {
    let at = |tolerance: f64| {
        let params: Params = [("tolerance".to_string(), tolerance)].into_iter().collect();
        let (assembly, _) = preset::generate("hex-quad-hex", &params, Control::default()).expect("builds");
        wall_thickness(&assembly.tiles[0]).expect("thickness")
    };
    let (coarse, fine) = (at(1e-3), at(2e-4));
    assert!((fine.p01 - coarse.p01).abs() < 0.1 * coarse.p01, "{coarse:?} vs {fine:?}");
    assert!((fine.median - coarse.median).abs() < 0.02 * coarse.median, "{coarse:?} vs {fine:?}");
}
