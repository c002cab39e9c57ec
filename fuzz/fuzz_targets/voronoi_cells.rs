//! Random point sets through the periodic 3D Voronoi engine: either a named error, or cells
//! that partition the box (volumes add up, every cell positive, every face a polygon, and i
//! sees j through `image` exactly when j sees i through `-image`, with the same area, up to
//! strips the plane tolerance hides where planes meet at small angles). Half the inputs sit on a lattice (co-spherical samples,
//! points on the box's faces, coincident pairs), the degenerate cases the engine must get
//! exactly right.
#![no_main]

use std::collections::BTreeMap;

use glam::DVec3;
use libfuzzer_sys::fuzz_target;
use tessera_core::gat::voronoi::{self, FaceNeighbor, VoronoiBox};
use tessera_core::job::Control;

fuzz_target!(|data: &[u8]| {
    if data.len() < 8 {
        return;
    }
    let n = 1 + data[0] as usize % 48;
    let periodic_z = data[1] & 1 == 1;
    let lattice = data[1] & 2 == 2;
    let size = DVec3::new(
        0.5 + f64::from(data[2]) / 128.0,
        0.5 + f64::from(data[3]) / 128.0,
        0.5 + f64::from(data[4]) / 128.0,
    );
    let Ok(domain) = VoronoiBox::new(size, periodic_z) else { return };
    let bytes = &data[5..];
    let b = |k: usize| bytes[k % bytes.len()];
    let points: Vec<DVec3> = (0..n)
        .map(|i| {
            let c = |a: usize| {
                let (hi, lo) = (b(6 * i + 2 * a), b(6 * i + 2 * a + 1));
                if lattice {
                    // 0..=8 eighths of the box: faces and the far face (x = W wraps to 0).
                    f64::from(hi % 9) / 8.0
                } else {
                    (f64::from(hi) * 256.0 + f64::from(lo)) / 65535.0
                }
            };
            DVec3::new(c(0) * size.x, c(1) * size.y, c(2) * size.z)
        })
        .collect();
    let Ok((wrapped, _)) = voronoi::wrap_points(&points, &domain) else { return };
    let Ok(cells) = voronoi::cells(&wrapped, &domain, Control::default()) else { return };

    let volume = size.x * size.y * size.z;
    let total: f64 = cells.iter().map(|c| c.volume()).sum();
    assert!((total - volume).abs() <= 1e-9 * volume, "volume {total} vs {volume}");
    // A vertex within PLANE_TOLERANCE of a plane counts as on it, and each cell decides
    // alone. Where two planes meet at a small angle a (the bisectors of two close samples
    // seen from a third), a face narrower than the tolerance over a is invisible to one
    // side: for samples d apart that happens below d ~ sqrt(2 tolerance L). The two sides of
    // a face may then differ by a strip of that width along the face (found by this target:
    // samples 1.7e-5 apart next to a wall, faces differing by 4e-6 in 0.27; four samples
    // nearly coplanar with a wall, by 6e-9). Larger differences must not happen.
    let extent = size.max_element();
    let tolerance = voronoi::PLANE_TOLERANCE * voronoi::mean_spacing(n, &domain);
    let sliver = extent * (2.0 * tolerance * extent).sqrt();
    let mut faces = BTreeMap::new();
    for (i, c) in cells.iter().enumerate() {
        assert!(c.volume() > 0.0, "cell {i}: volume {}", c.volume());
        for k in 0..c.face_count() {
            let f = c.face(k);
            assert!(f.len() >= 3, "cell {i} face {k}: {} vertices", f.len());
            let area = c.face_area(k);
            if let FaceNeighbor::Sample { index, image } = c.neighbors[k] {
                assert!(faces.insert((i as u32, index, image), area).is_none(), "cell {i}: two faces to {index} {image:?}");
            }
        }
    }
    for (&(i, j, image), &area) in &faces {
        match faces.get(&(j, i, image.map(|v| -v))) {
            None => assert!(area <= sliver, "cell {i} sees {j} {image:?} (area {area:e}), not the other way"),
            Some(&back) => {
                assert!((back - area).abs() <= 1e-9 * area + sliver, "face {i}-{j}: areas {area} vs {back}")
            }
        }
    }
});
