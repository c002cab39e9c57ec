//! Wall thickness against analytic cases (boxes in any orientation, the regular octahedron and
//! tetrahedron) and an independent plane-based computation on convex tiles (pent-quad-pent
//! prisms): the exit distance of a ray from inside a convex solid is the nearest of its face
//! planes ahead of it, no ray-triangle test or grid involved.

use glam::{DMat3, DVec3};
use tessera_core::analysis::thickness::{assembly_wall_thickness, wall_thickness};
use tessera_core::job::Control;
use tessera_core::preset::{self, Params};
use tessera_core::{Neighbor, Tile};

fn tile(vertices: Vec<DVec3>, triangles: Vec<[u32; 3]>) -> Tile {
    let neighbors = vec![Neighbor::Top; triangles.len()];
    Tile { vertices, triangles, neighbors }
}

fn cuboid(size: DVec3, rotation: DMat3, shift: DVec3) -> Tile {
    let vertices = (0..8)
        .map(|i| {
            let p = DVec3::new(
                if i & 1 == 0 { 0.0 } else { size.x },
                if i & 2 == 0 { 0.0 } else { size.y },
                if i & 4 == 0 { 0.0 } else { size.z },
            );
            rotation * p + shift
        })
        .collect();
    let quads = [[0, 4, 6, 2], [1, 3, 7, 5], [0, 1, 5, 4], [2, 6, 7, 3], [0, 2, 3, 1], [4, 5, 7, 6]];
    tile(vertices, quads.iter().flat_map(|&[a, b, c, d]| [[a, b, c], [a, c, d]]).collect())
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

/// The exit distance from `p` along `d` inside a convex solid: the nearest face plane ahead.
fn plane_exit(tile: &Tile, p: DVec3, d: DVec3) -> f64 {
    tile.triangles
        .iter()
        .filter_map(|t| {
            let [a, b, c] = t.map(|i| tile.vertices[i as usize]);
            let n = (b - a).cross(c - a);
            if n.length() < 1e-14 {
                return None;
            }
            let n = n.normalize();
            let along = n.dot(d);
            let gap = n.dot(a - p);
            (along > 1e-12 && gap > 1e-12).then(|| gap / along)
        })
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn convex_prisms_agree_with_the_plane_oracle() {
    for (name, params) in [
        ("pent-quad-pent", Params::new()),
        ("pent-quad-pent", [("nx".to_string(), 2.0)].into_iter().collect()),
    ] {
        let (assembly, _) = preset::generate(name, &params, Control::default()).expect("builds");
        let ours = assembly_wall_thickness(&assembly, Control::default()).expect("thickness");
        for (tile, t) in assembly.tiles.iter().zip(&ours) {
            let oracle = tile
                .triangles
                .iter()
                .filter_map(|tri| {
                    let [a, b, c] = tri.map(|i| tile.vertices[i as usize]);
                    let n = (b - a).cross(c - a);
                    (n.length() > 1e-14).then(|| plane_exit(tile, (a + b + c) / 3.0, -n.normalize()))
                })
                .fold(f64::INFINITY, f64::min);
            assert!((t.min - oracle).abs() < 1e-9, "{name}: {} vs oracle {oracle}", t.min);
        }
    }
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
