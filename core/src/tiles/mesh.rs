//! Tiles as indexed triangle meshes, with the per-face neighbour tags and the checks
//! every generator must pass (closed, 2-manifold, outward, positive volume).

use glam::DVec3;
use serde::{Deserialize, Serialize};

/// What lies on the other side of a tile face.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Neighbor {
    /// Another tile of the domain, seen through the lattice translation `offset` (in domain
    /// periods): the face mirrors one of that tile's faces moved by `offset * size`.
    Tile {
        /// Index of the neighbouring tile.
        id: usize,
        /// Lattice cell of the neighbour relative to this tile, `[dx, dy, dz]`.
        offset: [i32; 3],
    },
    /// The cap at `z = 0`.
    Bottom,
    /// The cap at `z = T`.
    Top,
}

/// One tile: the cell of one site, as a closed, outward-oriented triangle mesh in unwrapped
/// coordinates (one connected solid, not cut at the domain border).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Tile {
    /// Vertex positions.
    pub vertices: Vec<DVec3>,
    /// Counter-clockwise (seen from outside) vertex index triples.
    pub triangles: Vec<[u32; 3]>,
    /// For each triangle, what lies behind it.
    pub neighbors: Vec<Neighbor>,
}

/// The result of checking one mesh. A triangle naming a vertex past the list makes the mesh
/// not closed, with no components and a NaN volume and area.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MeshCheck {
    /// Every edge is used by exactly two triangles, once in each direction.
    pub closed: bool,
    /// Closed, and the triangles around every vertex form one disc.
    pub manifold: bool,
    /// The signed volume is positive (faces point outward).
    pub outward: bool,
    /// Signed volume (divergence theorem).
    pub volume: f64,
    /// Surface area.
    pub area: f64,
    /// Number of connected components (by shared vertices).
    pub components: usize,
}

impl Tile {
    /// Signed volume by the divergence theorem, relative to the first vertex for accuracy.
    pub fn volume(&self) -> f64 {
        signed_volume(&self.vertices, &self.triangles)
    }

    /// Surface area.
    pub fn area(&self) -> f64 {
        self.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| self.vertices[i as usize]);
                0.5 * (b - a).cross(c - a).length()
            })
            .sum()
    }

    /// Centroid of the solid (volume-weighted).
    pub fn centroid(&self) -> DVec3 {
        let origin = self.vertices.first().copied().unwrap_or_default();
        let mut moment = DVec3::ZERO;
        let mut volume = 0.0;
        for t in &self.triangles {
            let [a, b, c] = t.map(|i| self.vertices[i as usize] - origin);
            let v = a.dot(b.cross(c)) / 6.0;
            volume += v;
            moment += v * (a + b + c) / 4.0;
        }
        if volume.abs() > 0.0 {
            origin + moment / volume
        } else {
            origin
        }
    }

    /// Axis-aligned bounds `(min, max)`.
    pub fn bounds(&self) -> (DVec3, DVec3) {
        self.vertices
            .iter()
            .fold((DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)), |(lo, hi), &v| {
                (lo.min(v), hi.max(v))
            })
    }

    /// The tile moved by `delta`.
    pub fn translated(&self, delta: DVec3) -> Tile {
        Tile {
            vertices: self.vertices.iter().map(|&v| v + delta).collect(),
            triangles: self.triangles.clone(),
            neighbors: self.neighbors.clone(),
        }
    }

    /// The tile scaled by `factor` about the origin (a change of length unit).
    pub fn scaled(&self, factor: f64) -> Tile {
        Tile {
            vertices: self.vertices.iter().map(|&v| v * factor).collect(),
            triangles: self.triangles.clone(),
            neighbors: self.neighbors.clone(),
        }
    }

    /// Closedness, manifoldness, orientation and volume of this mesh.
    pub fn check(&self) -> MeshCheck {
        check_mesh(self.vertices.len(), &self.vertices, &self.triangles)
    }
}

/// Signed volume of a triangle soup by the divergence theorem; NaN when a triangle names a
/// vertex past the list.
pub fn signed_volume(vertices: &[DVec3], triangles: &[[u32; 3]]) -> f64 {
    let origin = vertices.first().copied().unwrap_or_default();
    let at = |i: u32| vertices.get(i as usize).map_or(DVec3::NAN, |&v| v - origin);
    triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(at);
            a.dot(b.cross(c))
        })
        .sum::<f64>()
        / 6.0
}

fn check_mesh(vertex_count: usize, vertices: &[DVec3], triangles: &[[u32; 3]]) -> MeshCheck {
    let degenerate = triangles.iter().any(|t| t[0] == t[1] || t[1] == t[2] || t[0] == t[2]);
    let in_range = triangles.iter().flatten().all(|&i| (i as usize) < vertex_count);
    // Every corner of every triangle, grouped by its vertex `v` (counting sort): the corner's
    // next and previous vertex `(a, b)`, so the edge `v -> a` leaves `v` and `b -> v` enters.
    // Each vertex's list, sorted by `a`, answers every question below without hashing.
    let mut corners: Vec<(u32, u32)> = Vec::new();
    let mut start = vec![0usize; vertex_count + 1];
    if in_range {
        for &i in triangles.iter().flatten() {
            start[i as usize + 1] += 1;
        }
        for v in 0..vertex_count {
            start[v + 1] += start[v];
        }
        let mut fill = start.clone();
        corners = vec![(0, 0); 3 * triangles.len()];
        for t in triangles {
            for k in 0..3 {
                let v = t[k] as usize;
                corners[fill[v]] = (t[(k + 1) % 3], t[(k + 2) % 3]);
                fill[v] += 1;
            }
        }
    }
    // Closed: every directed edge once, and its reverse once. At `v` that is: the edges
    // leaving (the `a`s) are distinct, and they are the edges entering (the `b`s), which are
    // then distinct too (the reverse of `v -> a` is `a -> v`, a corner at `v` with `b = a`).
    let mut closed = in_range && !degenerate && !triangles.is_empty();
    let mut entering: Vec<u32> = Vec::new();
    if closed {
        closed = (0..vertex_count).all(|v| {
            let around = &mut corners[start[v]..start[v + 1]];
            around.sort_unstable();
            if around.windows(2).any(|w| w[0].0 == w[1].0) {
                return false;
            }
            entering.clear();
            entering.extend(around.iter().map(|c| c.1));
            entering.sort_unstable();
            entering.iter().zip(around.iter()).all(|(&b, c)| b == c.0)
        });
    }
    // Manifold: around every vertex the triangles form one cycle, `a -> b` corner by corner.
    let manifold = closed
        && (0..vertex_count).all(|v| {
            let around = &corners[start[v]..start[v + 1]];
            let Some(&(first, _)) = around.first() else { return true };
            let mut cur = first;
            for steps in 1..=around.len() {
                match around.binary_search_by_key(&cur, |c| c.0) {
                    Ok(j) => cur = around[j].1,
                    Err(_) => return false,
                }
                if cur == first {
                    return steps == around.len();
                }
            }
            false
        });

    let components = if in_range { components(vertex_count, triangles) } else { 0 };
    let (volume, area) = if in_range {
        let area = triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| vertices[i as usize]);
                0.5 * (b - a).cross(c - a).length()
            })
            .sum();
        (signed_volume(vertices, triangles), area)
    } else {
        (f64::NAN, f64::NAN)
    };
    MeshCheck { closed, manifold, outward: volume > 0.0, volume, area, components }
}

fn components(vertex_count: usize, triangles: &[[u32; 3]]) -> usize {
    let mut parent: Vec<usize> = (0..vertex_count).collect();
    fn find(p: &mut [usize], mut x: usize) -> usize {
        while p[x] != x {
            p[x] = p[p[x]];
            x = p[x];
        }
        x
    }
    let mut used = vec![false; vertex_count];
    for t in triangles {
        let [a, b, c] = t.map(|i| i as usize);
        used[a] = true;
        used[b] = true;
        used[c] = true;
        let ra = find(&mut parent, a);
        let rb = find(&mut parent, b);
        parent[rb] = ra;
        let ra = find(&mut parent, a);
        let rc = find(&mut parent, c);
        parent[rc] = ra;
    }
    (0..vertex_count).filter(|&v| used[v] && find(&mut parent, v) == v).count()
}
