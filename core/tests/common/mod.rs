//! Invariant checks shared by the integration tests: every generator must pass them.
#![allow(dead_code)]

use tessera_core::{Assembly, Neighbor, Tile};

/// Relative volume error allowed for lofts (ARCHITECTURE.md, "Invariants").
pub const VOLUME_REL: f64 = 1e-9;

/// Every tile closed, 2-manifold, outward, one piece, positive volume; volumes sum to W*H*T;
/// every interface triangle mirrored in its neighbour. Returns the relative volume error.
pub fn assert_tiling(a: &Assembly) -> f64 {
    for (i, t) in a.tiles.iter().enumerate() {
        let c = t.check();
        assert!(c.closed, "tile {i} is not closed");
        assert!(c.manifold, "tile {i} is not 2-manifold");
        assert!(c.outward && c.volume > 0.0, "tile {i} has volume {}", c.volume);
        assert_eq!(c.components, 1, "tile {i} is not one connected solid");
        assert_eq!(t.neighbors.len(), t.triangles.len());
    }
    let sum: f64 = a.tiles.iter().map(Tile::volume).sum();
    let rel = (sum - a.domain.volume()).abs() / a.domain.volume();
    assert!(rel <= VOLUME_REL, "volume sum {sum} vs {} (relative error {rel:e})", a.domain.volume());
    assert_interfaces_mirror(a);
    rel
}

/// Each triangle of tile i facing tile j through `offset` appears reversed in tile j, moved by
/// `-offset` periods (to 1e-12 of the domain size: translation by W rounds).
pub fn assert_interfaces_mirror(a: &Assembly) {
    let size = a.domain.size;
    let tol = 1e-12 * size.length();
    // Each tile's triangles sorted by centroid x, for a range search.
    let sorted: Vec<Vec<(f64, usize)>> = a
        .tiles
        .iter()
        .map(|t| {
            let mut v: Vec<(f64, usize)> = t
                .triangles
                .iter()
                .enumerate()
                .map(|(f, tri)| (tri.iter().map(|&i| t.vertices[i as usize].x).sum::<f64>() / 3.0, f))
                .collect();
            v.sort_by(|x, y| x.0.total_cmp(&y.0));
            v
        })
        .collect();
    for (i, t) in a.tiles.iter().enumerate() {
        for (f, tri) in t.triangles.iter().enumerate() {
            let Neighbor::Tile { id: j, offset } = t.neighbors[f] else { continue };
            let shift = glam::DVec3::new(
                offset[0] as f64 * size.x,
                offset[1] as f64 * size.y,
                offset[2] as f64 * size.z,
            );
            let p = tri.map(|v| t.vertices[v as usize] - shift);
            let cx = (p[0].x + p[1].x + p[2].x) / 3.0;
            let other = &a.tiles[j];
            let back = Neighbor::Tile { id: i, offset: [-offset[0], -offset[1], -offset[2]] };
            let list = &sorted[j];
            let from = list.partition_point(|e| e.0 < cx - 2.0 * tol);
            let found = list[from..].iter().take_while(|e| e.0 <= cx + 2.0 * tol).any(|&(_, g)| {
                other.neighbors[g] == back && {
                    let q = other.triangles[g].map(|v| other.vertices[v as usize]);
                    (0..3).any(|r| (0..3).all(|k| (q[(r + k) % 3] - p[(3 - k) % 3]).length() <= tol))
                }
            });
            assert!(found, "triangle {f} of tile {i} (facing tile {j} {offset:?}) has no mirror");
        }
    }
}
