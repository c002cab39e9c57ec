//! Abeille's flat vault (thesis 4.2, fig. 4.2; 4.3.3.2): the classic reference the
//! Generalized Abeille Tiles are compared with. An `n x n` array of convex blocks, each a
//! tetrahedron with two opposite (perpendicular, horizontal) edges truncated by the planes
//! `z = 0` and `z = T`; neighbouring blocks are rotated by 90°, so each block rests on two
//! neighbours and carries two. Not space filling: the blocks leave wedge-shaped voids under
//! and over the contact faces.
//!
//! Every block's middle section is the square cell of side `a`; its top face is `a (2 - top)`
//! long and `a top` wide, the bottom face the same rotated by 90°. Each inclined side face is
//! split into the contact hexagon it shares with the neighbour on that side (tagged
//! [`Neighbor::Tile`], the exact mirror of the neighbour's) and two free triangles. Free faces
//! are tagged [`Neighbor::Top`] or [`Neighbor::Bottom`] by the side their normal points to.
//! The outer ring of blocks is the frame that holds the vault.

use glam::DVec3;

use crate::error::{Error, Result};
use crate::gat::triangulate;
use crate::input::Domain;
use crate::tiles::Assembly;
use crate::tiles::{Neighbor, Tile};

/// The flat vault of `n x n` blocks on cells of side `a`, thickness `t`, top face width
/// `top * a` (`0 < top < 1`).
pub fn flat_vault(n: usize, a: f64, t: f64, top: f64) -> Result<Assembly> {
    if n < 1 {
        return Err(Error::Input(format!("flat vault: n = {n} must be at least 1")));
    }
    if !(top > 0.0 && top < 1.0) {
        return Err(Error::Input(format!("flat vault: top = {top} must be in (0, 1)")));
    }
    let domain = Domain::new(n as f64 * a, n as f64 * a, t)?;
    let mut tiles = Vec::with_capacity(n * n);
    for j in 0..n {
        for i in 0..n {
            tiles.push(block(n, i, j, a, t, top));
        }
    }
    Ok(Assembly { domain, tiles, grid: [1, 1], events: Vec::new(), layers: Vec::new() })
}

/// The block of cell `(i, j)`: tile `j * n + i`.
fn block(n: usize, i: usize, j: usize, a: f64, t: f64, top: f64) -> Tile {
    let ht = 0.5 * t;
    let narrow = 0.5 * a * top;
    let wide = 0.5 * a * (2.0 - top);
    let h = 0.5 * a;
    // Local points of the block whose top edge runs along x.
    let mut pts: Vec<DVec3> = Vec::new();
    let id = |p: DVec3, pts: &mut Vec<DVec3>| -> u32 {
        match pts.iter().position(|q| *q == p) {
            Some(k) => k as u32,
            None => {
                pts.push(p);
                (pts.len() - 1) as u32
            }
        }
    };
    let mut faces: Vec<(Vec<u32>, Option<[i32; 2]>)> = Vec::new();
    // Bottom and top faces.
    let bottom = [
        (-narrow, -wide),
        (narrow, -wide),
        (narrow, -narrow),
        (narrow, narrow),
        (narrow, wide),
        (-narrow, wide),
        (-narrow, narrow),
        (-narrow, -narrow),
    ];
    let face: Vec<u32> = bottom.iter().map(|&(x, y)| id(DVec3::new(x, y, -ht), &mut pts)).collect();
    faces.push((face, None));
    let top_face = [
        (-wide, -narrow),
        (-narrow, -narrow),
        (narrow, -narrow),
        (wide, -narrow),
        (wide, narrow),
        (narrow, narrow),
        (-narrow, narrow),
        (-wide, narrow),
    ];
    let face: Vec<u32> = top_face.iter().map(|&(x, y)| id(DVec3::new(x, y, ht), &mut pts)).collect();
    faces.push((face, None));
    // Side faces: contact hexagon and two free triangles, for +x and -x ...
    for s in [1.0, -1.0] {
        let p = |x: f64, y: f64, z: f64| DVec3::new(s * x, y, z);
        let hex = [
            p(narrow, -narrow, -ht),
            p(narrow, narrow, -ht),
            p(h, h, 0.0),
            p(wide, narrow, ht),
            p(wide, -narrow, ht),
            p(h, -h, 0.0),
        ];
        faces.push((hex.iter().map(|&q| id(q, &mut pts)).collect(), Some([s as i32, 0])));
        for y in [1.0, -1.0] {
            let tri = [p(narrow, y * wide, -ht), p(narrow, y * narrow, -ht), p(h, y * h, 0.0)];
            faces.push((tri.iter().map(|&q| id(q, &mut pts)).collect(), None));
        }
    }
    // ... and +y and -y.
    for s in [1.0, -1.0] {
        let p = |x: f64, y: f64, z: f64| DVec3::new(x, s * y, z);
        let hex = [
            p(-narrow, wide, -ht),
            p(narrow, wide, -ht),
            p(h, h, 0.0),
            p(narrow, narrow, ht),
            p(-narrow, narrow, ht),
            p(-h, h, 0.0),
        ];
        faces.push((hex.iter().map(|&q| id(q, &mut pts)).collect(), Some([0, s as i32])));
        for x in [1.0, -1.0] {
            let tri = [p(x * h, h, 0.0), p(x * wide, narrow, ht), p(x * narrow, narrow, ht)];
            faces.push((tri.iter().map(|&q| id(q, &mut pts)).collect(), None));
        }
    }
    // Place: rotate by 90° about z where the checkerboard says so, move to the cell.
    let rotated = (i + j) % 2 == 1;
    let centre = DVec3::new((i as f64 + 0.5) * a, (j as f64 + 0.5) * a, ht);
    let world: Vec<DVec3> =
        pts.iter().map(|&q| if rotated { DVec3::new(-q.y, q.x, q.z) } else { q } + centre).collect();
    let rotate_dir = |d: [i32; 2]| if rotated { [-d[1], d[0]] } else { d };

    let mut tile = Tile { vertices: world.clone(), ..Tile::default() };
    for (mut polygon, dir) in faces {
        // Outward: the polygon's normal points away from the block centre.
        let c = polygon.iter().map(|&v| world[v as usize]).sum::<DVec3>() / polygon.len() as f64;
        let normal = (0..polygon.len()).fold(DVec3::ZERO, |acc, k| {
            let (u, v) = (world[polygon[k] as usize], world[polygon[(k + 1) % polygon.len()] as usize]);
            acc + (u - c).cross(v - c)
        });
        let outward = if normal.dot(c - centre) < 0.0 {
            polygon.reverse();
            -normal
        } else {
            normal
        };
        let free = if outward.z > 0.0 { Neighbor::Top } else { Neighbor::Bottom };
        let neighbor = dir
            .map(rotate_dir)
            .and_then(|d| {
                let (x, y) = (i as i64 + i64::from(d[0]), j as i64 + i64::from(d[1]));
                (x >= 0 && y >= 0 && x < n as i64 && y < n as i64)
                    .then(|| Neighbor::Tile { id: y as usize * n + x as usize, offset: [0, 0, 0] })
            })
            .unwrap_or(free);
        let triangles = if matches!(neighbor, Neighbor::Tile { .. }) {
            // A fan from the lowest corner: the neighbour's (reversed) hexagon gets the same
            // triangles, so the contact faces mirror exactly.
            let key = |v: &u32| world[*v as usize].to_array();
            let start = (0..polygon.len())
                .min_by(|&x, &y| {
                    let (p, q) = (key(&polygon[x]), key(&polygon[y]));
                    p[0].total_cmp(&q[0]).then(p[1].total_cmp(&q[1])).then(p[2].total_cmp(&q[2]))
                })
                .unwrap_or(0);
            polygon.rotate_left(start);
            (1..polygon.len() - 1).map(|k| [polygon[0], polygon[k], polygon[k + 1]]).collect()
        } else {
            triangulate(&polygon, |v| world[v as usize], 1e-12 * a)
        };
        for tri in triangles {
            tile.triangles.push(tri);
            tile.neighbors.push(neighbor);
        }
    }
    tile
}
