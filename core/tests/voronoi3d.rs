//! The periodic 3D Voronoi engine on raw points: volumes fill the box, the neighbour relation
//! is symmetric, lattices give identical cells, bad input is a named error.

use glam::DVec3;
use proptest::prelude::*;
use tessera_core::gat::voronoi::{self, Cell, FaceNeighbor, VoronoiBox};
use tessera_core::job::Control;
use tessera_core::Error;

fn lcg_points(n: usize, size: DVec3, seed: u64) -> Vec<DVec3> {
    let mut state = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    let mut next = move || {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..n).map(|_| DVec3::new(next() * size.x, next() * size.y, next() * size.z)).collect()
}

fn diagram(points: &[DVec3], domain: &VoronoiBox) -> Vec<Cell> {
    let (wrapped, _) = voronoi::wrap_points(points, domain).expect("valid points");
    voronoi::cells(&wrapped, domain, Control::default()).expect("diagram")
}

/// Volumes add up to the box, every face is a polygon, and i sees j through `image` exactly
/// when j sees i through `-image`, with the same face area.
fn assert_partition(cells: &[Cell], domain: &VoronoiBox) {
    let total: f64 = cells.iter().map(Cell::volume).sum();
    let volume = domain.size.x * domain.size.y * domain.size.z;
    assert!((total - volume).abs() <= 1e-9 * volume, "volume {total} vs {volume}");
    let mut faces = std::collections::BTreeMap::new();
    for (i, c) in cells.iter().enumerate() {
        assert!(c.volume() > 0.0, "cell {i}");
        for k in 0..c.face_count() {
            assert!(c.face(k).len() >= 3);
            let f = c.face(k);
            let a = c.vertices[f[0] as usize];
            let area: f64 = f[1..]
                .windows(2)
                .map(|w| (c.vertices[w[0] as usize] - a).cross(c.vertices[w[1] as usize] - a).length() / 2.0)
                .sum();
            if let FaceNeighbor::Sample { index, image } = c.neighbors[k] {
                assert!(
                    faces.insert((i as u32, index, image), area).is_none(),
                    "cell {i}: two faces to {index}"
                );
            }
        }
    }
    // Both sides of a face are computed apart, so their areas differ by rounding: relative to
    // the area for ordinary faces, and for slivers (area ~1e-12) by a floor relative to the
    // typical face area (cells.len() cells of the box), far below any face a bug could lose.
    let typical = (volume / cells.len() as f64).powf(2.0 / 3.0);
    for (&(i, j, image), &area) in &faces {
        let back = faces.get(&(j, i, image.map(|v| -v)));
        let back = back.unwrap_or_else(|| panic!("cell {i} sees {j} {image:?}, not the other way"));
        assert!((back - area).abs() <= 1e-9 * area + 1e-15 * typical, "face {i}-{j}: areas {area} vs {back}");
    }
}

#[test]
fn cubic_lattice_gives_cubes() {
    for (periodic_z, n) in [(true, 5usize), (false, 4), (true, 3)] {
        let domain = VoronoiBox::new(DVec3::splat(n as f64), periodic_z).expect("box");
        let points: Vec<DVec3> = (0..n * n * n)
            .map(|k| DVec3::new((k % n) as f64 + 0.5, ((k / n) % n) as f64 + 0.5, (k / n / n) as f64 + 0.5))
            .collect();
        let cells = diagram(&points, &domain);
        assert_partition(&cells, &domain);
        for (i, c) in cells.iter().enumerate() {
            assert_eq!(c.face_count(), 6, "cell {i}");
            assert_eq!(c.vertices.len(), 8, "cell {i}");
            assert!((c.volume() - 1.0).abs() < 1e-12, "cell {i}");
            for k in 0..6 {
                assert_eq!(c.face(k).len(), 4, "cell {i} face {k}");
            }
        }
    }
}

#[test]
fn bcc_lattice_gives_identical_truncated_octahedra() {
    let n = 3;
    let domain = VoronoiBox::new(DVec3::splat(n as f64), true).expect("box");
    let mut points = Vec::new();
    for k in 0..n * n * n {
        let base = DVec3::new((k % n) as f64, ((k / n) % n) as f64, (k / n / n) as f64);
        points.push(base);
        points.push(base + DVec3::splat(0.5));
    }
    let cells = diagram(&points, &domain);
    assert_partition(&cells, &domain);
    for (i, c) in cells.iter().enumerate() {
        assert_eq!(c.face_count(), 14, "cell {i}");
        assert_eq!(c.vertices.len(), 24, "cell {i}");
        assert!((c.volume() - 0.5).abs() < 1e-12, "cell {i}");
    }
}

#[test]
fn fcc_lattice_gives_rhombic_dodecahedra() {
    let n = 3;
    let domain = VoronoiBox::new(DVec3::splat(n as f64), true).expect("box");
    let mut points = Vec::new();
    for k in 0..n * n * n {
        let base = DVec3::new((k % n) as f64, ((k / n) % n) as f64, (k / n / n) as f64);
        for d in
            [DVec3::ZERO, DVec3::new(0.5, 0.5, 0.0), DVec3::new(0.5, 0.0, 0.5), DVec3::new(0.0, 0.5, 0.5)]
        {
            points.push(base + d);
        }
    }
    let cells = diagram(&points, &domain);
    assert_partition(&cells, &domain);
    for (i, c) in cells.iter().enumerate() {
        assert_eq!(c.face_count(), 12, "cell {i}");
        assert_eq!(c.vertices.len(), 14, "cell {i}");
    }
}

#[test]
fn random_points_partition_the_box_for_any_thread_count() {
    let size = DVec3::new(2.0, 1.5, 1.0);
    for periodic_z in [false, true] {
        let domain = VoronoiBox::new(size, periodic_z).expect("box");
        let points = lcg_points(3000, size, 7);
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .expect("pool")
            .install(|| diagram(&points, &domain));
        let two = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .expect("pool")
            .install(|| diagram(&points, &domain));
        assert_eq!(one, two);
        assert_partition(&one, &domain);
    }
}

#[test]
fn few_points_see_their_own_images() {
    let domain = VoronoiBox::new(DVec3::new(1.0, 1.0, 1.0), true).expect("box");
    let cells = diagram(&[DVec3::splat(0.3)], &domain);
    assert_eq!(cells[0].face_count(), 6);
    assert!((cells[0].volume() - 1.0).abs() < 1e-12);
    let cells = diagram(&[DVec3::splat(0.3), DVec3::new(0.9, 0.1, 0.5)], &domain);
    assert_partition(&cells, &domain);
}

#[test]
fn bad_points_are_named_errors() {
    let domain = VoronoiBox::new(DVec3::splat(1.0), false).expect("box");
    let nan = voronoi::wrap_points(&[DVec3::new(f64::NAN, 0.0, 0.0)], &domain);
    assert!(matches!(nan, Err(Error::Input(m)) if m.contains("point 0")));
    let out = voronoi::wrap_points(&[DVec3::new(0.5, 0.5, 1.5)], &domain);
    assert!(matches!(out, Err(Error::Input(m)) if m.contains("outside")));
    assert!(matches!(voronoi::wrap_points(&[], &domain), Err(Error::EmptySites)));
    let twice = [DVec3::splat(0.5), DVec3::new(0.2, 0.2, 0.2), DVec3::splat(0.5)];
    let (wrapped, _) = voronoi::wrap_points(&twice, &domain).expect("finite");
    let err = voronoi::cells(&wrapped, &domain, Control::default());
    assert!(matches!(err, Err(Error::Input(m)) if m.contains("samples 0 and 2") && m.contains("coincide")),);
    assert!(VoronoiBox::new(DVec3::new(1.0, 0.0, 1.0), true).is_err());
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]
    #[test]
    fn random_clouds_partition(n in 1usize..400, seed in any::<u64>(), periodic_z in any::<bool>()) {
        let size = DVec3::new(1.0, 2.0, 0.7);
        let domain = VoronoiBox::new(size, periodic_z).expect("box");
        let points = lcg_points(n, size, seed);
        assert_partition(&diagram(&points, &domain), &domain);
    }
}
