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
    assert_partition_within(cells, domain, 0.0);
}

/// [`assert_partition`], where the two sides of a face may differ by `sliver` in area (and a
/// face of at most that area may have no other side): samples placed within the plane
/// tolerance of co-spherical positions, where each cell decides alone which vertices lie on
/// a plane.
fn assert_partition_within(cells: &[Cell], domain: &VoronoiBox, sliver: f64) {
    let total: f64 = cells.iter().map(Cell::volume).sum();
    let volume = domain.size.x * domain.size.y * domain.size.z;
    assert!((total - volume).abs() <= 1e-9 * volume, "volume {total} vs {volume}");
    let mut faces = std::collections::BTreeMap::new();
    for (i, c) in cells.iter().enumerate() {
        assert!(c.volume() > 0.0, "cell {i}");
        for k in 0..c.face_count() {
            assert!(c.face(k).len() >= 3);
            let f = c.face(k);
            for (m, &v) in f.iter().enumerate() {
                let w = f[(m + 1) % f.len()];
                assert_ne!(
                    c.vertices[v as usize], c.vertices[w as usize],
                    "cell {i} face {k}: an edge of length 0"
                );
            }
            let area = c.face_area(k);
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
        let Some(&back) = faces.get(&(j, i, image.map(|v| -v))) else {
            assert!(area <= sliver, "cell {i} sees {j} {image:?} (area {area:e}), not the other way");
            continue;
        };
        assert!(
            (back - area).abs() <= 1e-9 * area + 1e-15 * typical + sliver,
            "face {i}-{j}: areas {area} vs {back}"
        );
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
    // Sides whose volume or spacing would underflow or overflow are named, with the range.
    let tiny = VoronoiBox::new(DVec3::new(1e-200, 1.0, 1.0), true);
    assert!(matches!(tiny, Err(Error::Domain(m)) if m.contains("W = 1e-200") && m.contains("rescale")));
    assert!(
        matches!(VoronoiBox::new(DVec3::new(1.0, 1.0, 1e300), false), Err(Error::Domain(m)) if m.contains("T = 1e300"))
    );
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

/// The cells of voro++ (Debian's `voro++` CLI, installed by scripts/test.sh; an independent
/// implementation) on the same points: per cell, the volume (voro++ prints 6 digits) and the
/// multiset of neighbours (a sample seen through two images counts twice; the z walls are
/// voro++'s -5 and -6).
fn voro_plus_plus(points: &[DVec3], size: DVec3, periodic_z: bool) -> Vec<(f64, Vec<i64>)> {
    let dir = tempfile::tempdir().expect("temp dir");
    let input = dir.path().join("points.txt");
    let text: String = points
        .iter()
        .enumerate()
        .map(|(i, p)| format!("{i} {:.17e} {:.17e} {:.17e}\n", p.x, p.y, p.z))
        .collect();
    std::fs::write(&input, text).expect("write points");
    let mut command = std::process::Command::new("voro++");
    command.args(if periodic_z { vec!["-p"] } else { vec!["-px", "-py"] });
    command.args(["-c", "%i %v %n", "0"]).arg(size.x.to_string()).arg("0").arg(size.y.to_string());
    command.arg("0").arg(size.z.to_string()).arg(&input);
    let status = command.status().unwrap_or_else(|e| {
        panic!("cannot run voro++ ({e}): the test command installs it (apt-get install voro++)")
    });
    assert!(status.success(), "voro++ failed: {status}");
    let out = std::fs::read_to_string(dir.path().join("points.txt.vol")).expect("voro++ output");
    let mut cells = vec![(f64::NAN, Vec::new()); points.len()];
    for line in out.lines() {
        let mut fields = line.split_whitespace();
        let id: usize = fields.next().and_then(|f| f.parse().ok()).expect("id");
        let volume: f64 = fields.next().and_then(|f| f.parse().ok()).expect("volume");
        let mut neighbors: Vec<i64> = fields.map(|f| f.parse().expect("neighbour")).collect();
        neighbors.sort_unstable();
        cells[id] = (volume, neighbors);
    }
    cells
}

#[test]
fn random_cells_agree_with_voro_plus_plus() {
    let size = DVec3::new(7.0, 5.0, 6.0);
    for (periodic_z, seed) in [(true, 3), (false, 4)] {
        let domain = VoronoiBox::new(size, periodic_z).expect("box");
        let points = lcg_points(1500, size, seed);
        let ours = diagram(&points, &domain);
        let theirs = voro_plus_plus(&points, size, periodic_z);
        for (i, (c, (volume, neighbors))) in ours.iter().zip(&theirs).enumerate() {
            assert!(
                (c.volume() - volume).abs() <= 1e-5 * volume,
                "cell {i}: volume {} vs voro++ {volume}",
                c.volume()
            );
            let mut mine: Vec<i64> = c
                .neighbors
                .iter()
                .map(|n| match n {
                    FaceNeighbor::Sample { index, .. } => *index as i64,
                    FaceNeighbor::Bottom => -5,
                    FaceNeighbor::Top => -6,
                })
                .collect();
            mine.sort_unstable();
            assert_eq!(&mine, neighbors, "cell {i}: neighbours (periodic z {periodic_z})");
        }
    }
}

/// Points on the box's faces and edges, lattices, and pairs closer than the coincidence
/// distance or just above it: exact cells or the named error, never a panic.
#[test]
fn degenerate_points_give_exact_cells_or_named_errors() {
    // A cubic lattice with samples on the faces x = 0, y = 0, z = 0 (and, bounded, z = T).
    for periodic_z in [true, false] {
        let domain = VoronoiBox::new(DVec3::splat(4.0), periodic_z).expect("box");
        let top = if periodic_z { 4 } else { 5 };
        let mut points = Vec::new();
        for x in 0..4 {
            for y in 0..4 {
                for z in 0..top {
                    points.push(DVec3::new(x as f64, y as f64, z as f64));
                }
            }
        }
        let cells = diagram(&points, &domain);
        assert_partition(&cells, &domain);
        for (i, c) in cells.iter().enumerate() {
            let wall = !periodic_z && (points[i].z == 0.0 || points[i].z == 4.0);
            let expected = if wall { 0.5 } else { 1.0 };
            assert!((c.volume() - expected).abs() < 1e-12, "cell {i}: volume {}", c.volume());
            assert_eq!(c.face_count(), 6, "cell {i}");
        }
    }
    // x = W wraps to x = 0: the same cells as a lattice given inside the box.
    let domain = VoronoiBox::new(DVec3::splat(2.0), true).expect("box");
    let on_far_faces: Vec<DVec3> =
        [[2.0, 0.5, 0.5], [1.0, 2.0, 0.5], [1.0, 1.0, 2.0], [0.25, 1.5, 1.5]].map(DVec3::from).to_vec();
    assert_partition(&diagram(&on_far_faces, &domain), &domain);
    // Nearly coincident: below POINTS_COINCIDENT the named error, above it two exact halves.
    let spacing = voronoi::mean_spacing(2, &domain);
    for (gap, coincide) in [(0.5 * voronoi::POINTS_COINCIDENT, true), (1e-6, false)] {
        let points = [DVec3::splat(1.0), DVec3::new(1.0 + gap * spacing, 1.0, 1.0)];
        let (wrapped, _) = voronoi::wrap_points(&points, &domain).expect("finite");
        match voronoi::cells(&wrapped, &domain, Control::default()) {
            Err(Error::Input(m)) => assert!(coincide && m.contains("coincide"), "{m}"),
            Ok(cells) => {
                assert!(!coincide, "samples {gap:e} apart should coincide");
                assert_partition(&cells, &domain);
                assert!((cells[0].volume() - 4.0).abs() < 1e-9, "volume {}", cells[0].volume());
            }
            Err(e) => panic!("unexpected error {e}"),
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]
    /// A BCC lattice thinned at random and shaken by amounts around the plane tolerance
    /// (co-spherical samples, vertices of four and more faces, planes through vertices):
    /// the cells partition the box.
    #[test]
    fn shaken_lattices_partition(keep in 0.3f64..1.0, shake_exp in -14.0f64..-6.0, seed in any::<u64>(),
                                 periodic_z in any::<bool>()) {
        let domain = VoronoiBox::new(DVec3::splat(3.0), periodic_z).expect("box");
        let noise = lcg_points(400, DVec3::ONE, seed);
        let shake = 10f64.powf(shake_exp);
        let mut points = Vec::new();
        let mut k = 0;
        for x in 0..3 {
            for y in 0..3 {
                for z in 0..3 {
                    for offset in [0.0, 0.5] {
                        let r = noise[k % noise.len()];
                        k += 1;
                        if r.x > keep && points.len() > 1 {
                            continue;
                        }
                        let p = DVec3::new(x as f64, y as f64, z as f64) + DVec3::splat(offset + 0.25)
                            + (r - DVec3::splat(0.5)) * shake;
                        points.push(p);
                    }
                }
            }
        }
        // Each cell decides alone, within PLANE_TOLERANCE (a distance), which vertices lie
        // on a plane: faces may differ by that much across a face's extent.
        let tolerance = voronoi::PLANE_TOLERANCE * voronoi::mean_spacing(points.len(), &domain);
        assert_partition_within(&diagram(&points, &domain), &domain, 100.0 * tolerance * 3.0);
    }
}

/// Found by fuzz/fuzz_targets/voronoi_cells.rs: four samples on the periodic faces, nearly
/// coplanar with the top wall. Grazing planes move tolerance decisions along edges by the
/// tolerance over the angle's sine, so the two sides of a face differ by ~1e-8 of its area:
/// the partition holds, and faces match to a millionth of the typical face area.
#[test]
fn samples_nearly_coplanar_with_a_wall_partition_the_box() {
    let domain = VoronoiBox::new(DVec3::splat(0.5), false).expect("box");
    let points = [
        DVec3::new(0.5, 0.49986266880292973, 0.5),
        DVec3::new(0.5, 0.46484321355001146, 0.5),
        DVec3::new(0.49986266880292973, 0.5, 0.5),
        DVec3::new(0.46484321355001146, 0.5, 0.49986266880292973),
    ];
    let cells = diagram(&points, &domain);
    assert_partition_within(&cells, &domain, 1e-6 * (0.125f64 / 4.0).powf(2.0 / 3.0));
}

/// Found by fuzz/fuzz_targets/voronoi_cells.rs: two samples 1.7e-5 apart on the bottom wall
/// and a third far away. Seen from the third, the two bisectors meet at an angle of ~7e-6, so
/// the strip of the near sample's face (8e-6 wide) lies within PLANE_TOLERANCE of the other
/// plane and the third cell does not see it: its face toward the far sample is larger by
/// that strip (4e-6 of 0.27). The partition holds; the faces differ by at most the bound
/// `L sqrt(2 tolerance L)` below which such strips hide (docs/gat.md, "Precision").
#[test]
fn close_samples_hide_a_strip_below_the_tolerance_bound() {
    let size = DVec3::new(0.5, 0.5 + 255.0 / 128.0, 0.5 + 6.0 / 128.0);
    let domain = VoronoiBox::new(size, false).expect("box");
    let points = [
        DVec3::new(0.0, 0.0, 2.0 / 65535.0 * size.z),
        DVec3::new(0.0, (255.0 * 256.0 + 6.0) / 65535.0 * size.y, 0.0),
        DVec3::ZERO,
    ];
    let cells = diagram(&points, &domain);
    let tolerance = voronoi::PLANE_TOLERANCE * voronoi::mean_spacing(points.len(), &domain);
    let extent = size.max_element();
    assert_partition_within(&cells, &domain, extent * (2.0 * tolerance * extent).sqrt());
}

/// Found by review: a 2 x 2 x 2 cubic lattice shaken by 1e-8 (100x the tolerance). Two
/// vertices a rounding apart relative to the sample became the same point once the sample
/// was added, and were written as two vertices joined by an edge of length 0; copies are now
/// merged as written.
#[test]
fn shaken_cubes_have_no_edge_of_length_zero() {
    let domain = VoronoiBox::new(DVec3::splat(2.0), true).expect("box");
    let points = [
        DVec3::new(2.842591386123772e-10, 4.27810618649118e-9, -2.4755579712641863e-9),
        DVec3::new(-2.234721240659091e-9, -2.6558172015377234e-9, 1.0000000007711498),
        DVec3::new(-3.480759077453919e-9, 0.9999999973052763, 3.769190736975503e-9),
        DVec3::new(1.7081962686256902e-9, 1.00000000171554, 1.0000000019127937),
        DVec3::new(1.000000004747352, 2.493481017252156e-9, 2.6675472450650474e-9),
        DVec3::new(0.9999999995159349, 6.974934978320924e-10, 1.0000000030405831),
        DVec3::new(1.000000003937493, 0.9999999987597473, 4.0820609901542695e-9),
        DVec3::new(1.0000000021896116, 0.9999999984723665, 1.0000000014988668),
    ];
    let tolerance = voronoi::PLANE_TOLERANCE * voronoi::mean_spacing(points.len(), &domain);
    assert_partition_within(&diagram(&points, &domain), &domain, 2.0 * (2.0 * tolerance * 2.0f64).sqrt());
}
