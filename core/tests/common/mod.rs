//! Invariant checks shared by the integration tests: every generator must pass them.
#![allow(dead_code)]

use glam::DVec3;
use tessera_core::shell::ShellAssembly;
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

/// Closest point of triangle `abc` to `p` (Ericson, Real-Time Collision Detection 5.1.5).
pub fn closest_on_triangle(p: DVec3, a: DVec3, b: DVec3, c: DVec3) -> DVec3 {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return a + ab * (d1 / (d1 - d3));
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return a + ac * (d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && d4 - d3 >= 0.0 && d5 - d6 >= 0.0 {
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let denom = 1.0 / (va + vb + vc);
    a + ab * (vb * denom) + ac * (vc * denom)
}

/// Every tile closed, 2-manifold, outward; every interface triangle matched by a reversed
/// triangle of the partner at the same points; returns the number of seam-crossing matches.
pub fn assert_solid_and_conforming(s: &ShellAssembly) -> usize {
    let key = |p: DVec3| [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()];
    let mut seam = 0;
    for (i, tile) in s.tiles.iter().enumerate() {
        let c = tile.check();
        assert!(c.closed && c.manifold && c.outward, "{}: {c:?}", s.names[i]);
        assert_eq!(c.components, 1, "{}", s.names[i]);
    }
    // Per tile, its triangles as point triples in every rotation.
    let sets: Vec<std::collections::HashSet<[[u64; 3]; 3]>> = s
        .tiles
        .iter()
        .map(|t| {
            t.triangles
                .iter()
                .flat_map(|u| {
                    let w = u.map(|k| key(t.vertices[k as usize]));
                    [[w[0], w[1], w[2]], [w[1], w[2], w[0]], [w[2], w[0], w[1]]]
                })
                .collect()
        })
        .collect();
    for (i, tile) in s.tiles.iter().enumerate() {
        for (t, &n) in tile.triangles.iter().zip(&tile.neighbors) {
            let Some(j) = s.partner(i, n) else { continue };
            let Neighbor::Tile { offset, .. } = n else { unreachable!() };
            let cell = s.instances[i].cell;
            let crosses = (0..2).any(|a| {
                let g = cell[a] as i64 + i64::from(offset[a]);
                g < 0 || g >= s.grid[a] as i64
            });
            seam += usize::from(crosses);
            let [a, b, c] = t.map(|k| key(tile.vertices[k as usize]));
            assert!(
                sets[j].contains(&[a, c, b]),
                "{} has no reversed copy of a face in {}",
                s.names[i],
                s.names[j]
            );
        }
    }
    seam
}
