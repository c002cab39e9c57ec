//! Tiles as indexed triangle meshes, with the per-face neighbour tags and the checks
//! every generator must pass (closed, 2-manifold, outward, positive volume).

use glam::DVec3;
use serde::{Deserialize, Serialize};

/// The angle (degrees) between two triangles of one face of a polyhedral tile beyond which
/// their edge is a crease, drawn and shaded sharp ([`Tile::feature_edges`]); Blender's default
/// auto-smooth angle.
pub const CREASE_DEGREES: f64 = 30.0;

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

    /// The tile's feature edges: where two of its faces meet, the lines a host draws as the
    /// tile's outline and shades sharp. Sorted vertex pairs `[a, b]` (`a < b`), in increasing
    /// order. A mesh edge is a feature edge when
    /// - its two triangles lie on different faces: their neighbour tags differ (another tile,
    ///   another lattice image of it, or a cap), when the tile has a tag per triangle;
    /// - with `crease_degrees`, its two triangles meet at more than that angle (between their
    ///   normals): a polyhedral tile's face towards one neighbour can fold.
    ///   Degenerate triangles have no normal and never crease;
    /// - it does not have exactly two triangles (an open border, a non-manifold edge).
    ///
    /// A loft's twisted faces are smooth surfaces whose triangles meet at up to 78 degrees at
    /// slivers beside a topology event, so lofts take tags only ([`crate::tiles::scene::Prototype::edges`]).
    pub fn feature_edges(&self, crease_degrees: Option<f64>) -> Vec<[u32; 2]> {
        let tagged = self.neighbors.len() == self.triangles.len();
        let mut corners: Vec<(u32, u32, usize)> = Vec::with_capacity(3 * self.triangles.len());
        for (k, t) in self.triangles.iter().enumerate() {
            for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                corners.push((a.min(b), a.max(b), k));
            }
        }
        corners.sort_unstable();
        let normal = |k: usize| -> Option<DVec3> {
            let [a, b, c] = self.triangles[k].map(|i| self.vertices.get(i as usize).copied());
            let n = (b? - a?).cross(c? - a?);
            (n.length() > 0.0).then(|| n.normalize())
        };
        let cos = crease_degrees.map(|d| d.to_radians().cos());
        let mut edges = Vec::new();
        let mut i = 0;
        while i < corners.len() {
            let (lo, hi, first) = corners[i];
            let mut j = i + 1;
            while j < corners.len() && (corners[j].0, corners[j].1) == (lo, hi) {
                j += 1;
            }
            let sharp = if lo == hi {
                false // a triangle with a repeated corner has no such edge
            } else if j - i != 2 {
                true
            } else {
                let second = corners[i + 1].2;
                (tagged && self.neighbors[first] != self.neighbors[second])
                    || cos.is_some_and(|cos| match (normal(first), normal(second)) {
                        (Some(n), Some(m)) => n.dot(m) < cos,
                        _ => false,
                    })
            };
            if sharp {
                edges.push([lo, hi]);
            }
            i = j;
        }
        edges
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The unit cube, two triangles per face, each face tagged with its own neighbour.
    fn cube() -> Tile {
        let vertices = (0..8)
            .map(|i| DVec3::new(f64::from(i & 1), f64::from((i >> 1) & 1), f64::from(i >> 2)))
            .collect();
        let quads = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];
        let triangles = quads.iter().flat_map(|&[a, b, c, d]| [[a, b, c], [a, c, d]]).collect();
        let neighbors = (0..12).map(|k| Neighbor::Tile { id: k / 2, offset: [0, 0, 0] }).collect();
        Tile { vertices, triangles, neighbors }
    }

    #[test]
    fn a_cube_has_its_twelve_edges_and_no_diagonals() {
        let cube = cube();
        assert!(cube.check().manifold && cube.check().outward);
        let edges = cube.feature_edges(None);
        assert_eq!(edges.len(), 12);
        for &[a, b] in &edges {
            assert!(a < b);
            let d = cube.vertices[b as usize] - cube.vertices[a as usize];
            // An axis-parallel unit edge: a face diagonal has two unit components.
            assert_eq!(d.abs().element_sum(), 1.0, "edge {a}-{b} is {d}");
        }
        assert!(edges.windows(2).all(|w| w[0] < w[1]), "sorted and unique: {edges:?}");
        // One tag everywhere: no faces to tell apart, but every edge is a 90 degree crease.
        let untagged = Tile { neighbors: vec![Neighbor::Bottom; 12], ..cube.clone() };
        assert!(untagged.feature_edges(None).is_empty());
        assert_eq!(untagged.feature_edges(Some(CREASE_DEGREES)), edges);
        assert!(untagged.feature_edges(Some(91.0)).is_empty());
        // No tags at all: creases only.
        let bare = Tile { neighbors: Vec::new(), ..cube.clone() };
        assert_eq!(bare.feature_edges(Some(CREASE_DEGREES)), edges);
        // An open mesh: its border edges are features, the shared diagonal is not.
        let open =
            Tile { triangles: cube.triangles[..2].to_vec(), neighbors: cube.neighbors[..2].to_vec(), ..cube };
        assert_eq!(open.feature_edges(None), vec![[0, 1], [0, 2], [1, 3], [2, 3]]);
    }

    #[test]
    fn a_fold_inside_one_face_is_a_crease_beyond_the_angle_only() {
        // Two triangles of one face folded by 40 degrees along the x axis, and a third lying
        // flat beside the second.
        let (s, c) = 40.0_f64.to_radians().sin_cos();
        let vertices = vec![
            DVec3::ZERO,
            DVec3::X,
            DVec3::new(0.5, -c, s),
            DVec3::new(0.5, 1.0, 0.0),
            DVec3::new(1.5, 1.0, 0.0),
        ];
        let triangles = vec![[0, 2, 1], [0, 1, 3], [1, 4, 3]];
        let tile = Tile { vertices, triangles, neighbors: vec![Neighbor::Top; 3] };
        let border = vec![[0, 2], [0, 3], [1, 2], [1, 4], [3, 4]];
        assert_eq!(tile.feature_edges(Some(60.0)), border);
        let mut folded = border.clone();
        folded.insert(0, [0, 1]);
        assert_eq!(tile.feature_edges(Some(CREASE_DEGREES)), folded);
        // A degenerate triangle has no normal: it never creases.
        let mut flat = tile.clone();
        flat.vertices[2] = DVec3::new(0.5, 0.0, 0.0);
        assert_eq!(flat.feature_edges(Some(CREASE_DEGREES)), border);
    }
}
