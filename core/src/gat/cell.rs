//! A convex cell edited in place by each cut, stored as its dual: every vertex is the
//! triangle of the three face planes that meet there (counter-clockwise seen from outside),
//! with its position and, per triangle edge, the twin edge of the neighbouring vertex (the
//! cell's edges are the triangle edges, its faces the fans of triangles around a plane).
//!
//! A cut by a plane removes the vertices strictly outside it (beyond the tolerance) and
//! replaces them by a fan of new vertices around the new plane, one per edge leaving the
//! removed region: the work is proportional to the vertices removed and added, plus one
//! pass over the vertices to find which side of the plane they lie on. Nothing is
//! allocated once the buffers have grown to the largest cell of a worker.
//!
//! A vertex within the tolerance of a cutting plane is kept and counts as lying on it: the
//! new vertices on its edges are copies of it (bit for bit), and [`DualCell::export`] merges
//! such copies, so a vertex where more than three faces meet (co-spherical samples: the
//! rhombic dodecahedra of an FCC lattice) comes out once, and a face reduced to a point or a
//! segment is dropped.

use glam::DVec3;

/// What lies behind a cell face.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum FaceNeighbor {
    /// Sample `index`, seen through the lattice image `image` (in box periods) of its
    /// position wrapped into the box.
    Sample {
        /// Index of the sample.
        index: u32,
        /// Lattice image of the sample.
        image: [i32; 3],
    },
    /// The wall `z = 0` (bounded boxes only).
    Bottom,
    /// The wall `z = T` (bounded boxes only).
    Top,
}

/// One Voronoi cell: a convex polyhedron with polygon faces, counter-clockwise seen from
/// outside. Vertex positions are absolute, around the sample's position wrapped into the box.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Cell {
    /// The sample, wrapped into the box.
    pub site: DVec3,
    /// Vertex positions.
    pub vertices: Vec<DVec3>,
    /// Face `k` is `face_vertices[face_start[k]..face_start[k + 1]]`.
    pub face_start: Vec<u32>,
    /// Vertex indices of all faces, one after another.
    pub face_vertices: Vec<u32>,
    /// What lies behind each face.
    pub neighbors: Vec<FaceNeighbor>,
}

impl Cell {
    /// Number of faces.
    pub fn face_count(&self) -> usize {
        self.neighbors.len()
    }

    /// The vertex indices of face `k`.
    pub fn face(&self, k: usize) -> &[u32] {
        &self.face_vertices[self.face_start[k] as usize..self.face_start[k + 1] as usize]
    }

    /// Area of face `k` (a fan from its first vertex; faces are planar and convex).
    pub fn face_area(&self, k: usize) -> f64 {
        let f = self.face(k);
        let a = self.vertices[f[0] as usize];
        f[1..]
            .windows(2)
            .map(|w| {
                (self.vertices[w[0] as usize] - a).cross(self.vertices[w[1] as usize] - a).length() / 2.0
            })
            .sum()
    }

    /// Volume (divergence theorem, relative to the site).
    pub fn volume(&self) -> f64 {
        let mut sum = 0.0;
        for k in 0..self.face_count() {
            let f = self.face(k);
            let a = self.vertices[f[0] as usize] - self.site;
            for w in f[1..].windows(2) {
                let b = self.vertices[w[0] as usize] - self.site;
                let c = self.vertices[w[1] as usize] - self.site;
                sum += a.dot(b.cross(c));
            }
        }
        sum / 6.0
    }
}

/// A twin reference: `triangle << 2 | slot` (edge `slot` runs from plane `slot` to plane
/// `slot + 1` of the triangle).
type Twin = u32;

fn twin(t: u32, slot: usize) -> Twin {
    (t << 2) | slot as u32
}

fn split(w: Twin) -> (usize, usize) {
    ((w >> 2) as usize, (w & 3) as usize)
}

/// The box's vertices (plane triples) and their twins.
type BoxTopology = ([[u32; 3]; 8], [[Twin; 3]; 8]);

const NEXT: [usize; 3] = [1, 2, 0];
const PREV: [usize; 3] = [2, 0, 1];

/// Positions stored by coordinate, so the per-vertex passes of a cut (side of a plane,
/// largest radius) run on contiguous numbers.
#[derive(Default)]
struct Points {
    x: Vec<f64>,
    y: Vec<f64>,
    z: Vec<f64>,
}

impl Points {
    fn len(&self) -> usize {
        self.x.len()
    }
    fn get(&self, i: usize) -> DVec3 {
        DVec3::new(self.x[i], self.y[i], self.z[i])
    }
    fn set(&mut self, i: usize, p: DVec3) {
        self.x[i] = p.x;
        self.y[i] = p.y;
        self.z[i] = p.z;
    }
    fn push(&mut self, p: DVec3) {
        self.x.push(p.x);
        self.y.push(p.y);
        self.z.push(p.z);
    }
    fn clear(&mut self) {
        self.truncate(0);
    }
    fn truncate(&mut self, n: usize) {
        self.x.truncate(n);
        self.y.truncate(n);
        self.z.truncate(n);
    }
    /// Grow by `n` vertices at the origin.
    fn grow(&mut self, n: usize) {
        for _ in 0..n {
            self.push(DVec3::ZERO);
        }
    }
    /// Largest squared length and the bounding box (`maxsd`, `minsd`: coordinates are
    /// finite).
    fn bounds(&self) -> (f64, DVec3, DVec3) {
        let mut m = 0.0f64;
        let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
        for ((&x, &y), &z) in self.x.iter().zip(&self.y).zip(&self.z) {
            let l = x * x + y * y + z * z;
            m = if l > m { l } else { m };
            lo.x = if x < lo.x { x } else { lo.x };
            lo.y = if y < lo.y { y } else { lo.y };
            lo.z = if z < lo.z { z } else { lo.z };
            hi.x = if x > hi.x { x } else { hi.x };
            hi.y = if y > hi.y { y } else { hi.y };
            hi.z = if z > hi.z { z } else { hi.z };
        }
        (m, lo, hi)
    }
}

/// What a cut did.
pub(super) enum Clip {
    /// No vertex lies beyond the plane.
    Unchanged,
    /// Vertices were removed and the plane is a face.
    Cut,
    /// Every vertex lies beyond the plane.
    Empty,
    /// The cell's edges do not close around the removed region (cannot happen for a
    /// consistent cell; reported as an error rather than looping).
    Broken,
}

/// The cell and the buffers its cuts reuse.
#[derive(Default)]
pub(super) struct DualCell {
    /// What lies behind each plane (planes are never removed: a plane without triangles is
    /// a face the cell lost).
    tags: Vec<FaceNeighbor>,
    /// Vertex positions, relative to the sample.
    pos: Points,
    /// The three planes of each vertex, counter-clockwise seen from outside.
    tri: Vec<[u32; 3]>,
    /// Per vertex and edge, the twin edge in the neighbouring vertex.
    adj: Vec<[Twin; 3]>,
    /// Largest squared distance of a vertex from the sample.
    r2: f64,
    /// Bounding box of the vertices: a plane that misses it misses the cell (one test
    /// instead of a pass over the vertices).
    lo: DVec3,
    hi: DVec3,
    // Buffers of one cut.
    dist: Vec<f64>,
    removed: Vec<u32>,
    /// Boundary edges `(removed triangle, slot)`, their new vertices' data.
    boundary: Vec<(u32, u8)>,
    new_pos: Vec<DVec3>,
    new_twin: Vec<Twin>,
    new_next: Vec<u32>,
    new_planes: Vec<[u32; 2]>,
    /// Per triangle edge `3 t + slot`, the index of the boundary edge (valid for the
    /// boundary edges of the current cut only).
    edge_id: Vec<u32>,
    // Buffers of the export.
    abs: Vec<DVec3>,
    root: Vec<u32>,
    out_id: Vec<u32>,
    first: Vec<u32>,
}

impl DualCell {
    /// The box `[lo, hi]`, its faces `-x, +x, -y, +y, -z, +z` tagged `tags`.
    pub(super) fn boxed(&mut self, lo: DVec3, hi: DVec3, tags: [FaceNeighbor; 6]) {
        static BOX: std::sync::OnceLock<BoxTopology> = std::sync::OnceLock::new();
        let (tri, adj) = BOX.get_or_init(|| {
            // Vertex k has x = hi when bit 0 is set (plane +x = 1, else -x = 0), y on bit 1
            // (planes 2, 3), z on bit 2 (planes 4, 5). An odd number of minus normals
            // reverses the orientation.
            let mut tri = [[0u32; 3]; 8];
            for (k, t) in tri.iter_mut().enumerate() {
                let (x, y, z) = ((k & 1) as u32, 2 + ((k >> 1) & 1) as u32, 4 + ((k >> 2) & 1) as u32);
                let minus = (x == 0) as u32 + (y == 2) as u32 + (z == 4) as u32;
                *t = if minus % 2 == 0 { [x, y, z] } else { [x, z, y] };
            }
            let mut adj = [[0; 3]; 8];
            for t in 0..8 {
                for s in 0..3 {
                    let (a, b) = (tri[t][s], tri[t][NEXT[s]]);
                    let found = (0..8)
                        .flat_map(|u| (0..3).map(move |m| (u, m)))
                        .find(|&(u, m)| tri[u][m] == b && tri[u][NEXT[m]] == a)
                        .expect("the box is closed");
                    adj[t][s] = twin(found.0 as u32, found.1);
                }
            }
            (tri, adj)
        });
        self.tags.clear();
        self.tags.extend_from_slice(&tags);
        self.pos.clear();
        for k in 0..8 {
            self.pos.push(DVec3::new(
                if k & 1 == 0 { lo.x } else { hi.x },
                if k & 2 == 0 { lo.y } else { hi.y },
                if k & 4 == 0 { lo.z } else { hi.z },
            ));
        }
        self.tri.clear();
        self.tri.extend_from_slice(tri);
        self.adj.clear();
        self.adj.extend_from_slice(adj);
        (self.r2, self.lo, self.hi) = self.pos.bounds();
    }

    /// Largest squared distance of a vertex from the sample.
    pub(super) fn max_radius2(&self) -> f64 {
        self.r2
    }

    /// Whether the plane `n . x = d` leaves the cell's bounding box wholly on its inner
    /// side: the plane cannot cut the cell, now or after further cuts. They shrink the box
    /// (a new vertex lies on an edge of the old cell, up to a rounding of its coordinates far
    /// below the `eps |n|` a cut needs to be beyond the plane), and the test is monotone in
    /// the box, in floating point too.
    #[inline(always)]
    pub(super) fn misses(&self, n: DVec3, d: f64) -> bool {
        self.box_excess(n, d) <= 0.0
    }

    /// How far the bounding box's corner farthest along `n` lies beyond `n . x = d` (times
    /// `|n|`): an upper bound of every vertex's.
    #[inline(always)]
    fn box_excess(&self, n: DVec3, d: f64) -> f64 {
        let corner = DVec3::new(
            if n.x > 0.0 { self.hi.x } else { self.lo.x },
            if n.y > 0.0 { self.hi.y } else { self.lo.y },
            if n.z > 0.0 { self.hi.z } else { self.lo.z },
        );
        n.dot(corner) - d
    }

    /// Keep the half-space `n . x <= d`; a vertex within `eps` (a distance) of the plane
    /// counts as lying on it. The new face gets `tag`.
    pub(super) fn cut(&mut self, n: DVec3, d: f64, eps: f64, tag: FaceNeighbor) -> Clip {
        let tol = eps * n.length();
        if self.box_excess(n, d) <= tol {
            return Clip::Unchanged;
        }
        // One pass: signed distances (times |n|) and how many vertices lie beyond.
        let count = self.pos.len();
        if self.dist.len() < count {
            self.dist.resize(count, 0.0);
        }
        let (xs, ys, zs) = (&self.pos.x[..count], &self.pos.y[..count], &self.pos.z[..count]);
        let dist = &mut self.dist[..count];
        let mut outside = 0usize;
        for i in 0..count {
            let s = n.x * xs[i] + n.y * ys[i] + n.z * zs[i] - d;
            dist[i] = s;
            outside += (s > tol) as usize;
        }
        if outside == 0 {
            return Clip::Unchanged;
        }
        if outside == count {
            return Clip::Empty;
        }
        let plane = self.tags.len() as u32;
        self.tags.push(tag);

        // The removed vertices and the edges leaving them.
        self.removed.clear();
        self.boundary.clear();
        if self.edge_id.len() < 3 * count {
            self.edge_id.resize(3 * count, 0);
        }
        for t in 0..count {
            if self.dist[t] > tol {
                self.removed.push(t as u32);
                for s in 0..3 {
                    let (u, _) = split(self.adj[t][s]);
                    if self.dist[u] <= tol {
                        self.edge_id[3 * t + s] = self.boundary.len() as u32;
                        self.boundary.push((t as u32, s as u8));
                    }
                }
            }
        }

        // Per boundary edge: its new vertex (on the edge, or the kept vertex itself when
        // that lies on the plane), the kept twin, and the next boundary edge around the new
        // face (rotating about the edge's end plane through removed vertices).
        self.new_pos.clear();
        self.new_twin.clear();
        self.new_next.clear();
        self.new_planes.clear();
        for &(t, s) in &self.boundary {
            let (t, s) = (t as usize, s as usize);
            let w = self.adj[t][s];
            let (u, _) = split(w);
            let (du, dt) = (self.dist[u], self.dist[t]);
            let p = if du >= -tol {
                self.pos.get(u)
            } else {
                let (pu, pt) = (self.pos.get(u), self.pos.get(t));
                pu + (pt - pu) * (du / (du - dt))
            };
            self.new_pos.push(p);
            self.new_twin.push(w);
            self.new_planes.push([self.tri[t][s], self.tri[t][NEXT[s]]]);
            let (mut v, mut j) = (t, NEXT[s]);
            let mut steps = 0;
            loop {
                let (x, m) = split(self.adj[v][j]);
                if self.dist[x] <= tol {
                    break;
                }
                v = x;
                j = NEXT[m];
                steps += 1;
                if steps > count {
                    return Clip::Broken;
                }
            }
            self.new_next.push(self.edge_id[3 * v + j]);
        }

        // The new vertices take the removed ones' slots, then the end of the arrays.
        let (removed, added) = (self.removed.len(), self.boundary.len());
        let slot = |i: usize, removed_list: &[u32]| -> u32 {
            if i < removed {
                removed_list[i]
            } else {
                (count + i - removed) as u32
            }
        };
        for _ in removed..added {
            self.pos.grow(1);
            self.tri.push([0; 3]);
            self.adj.push([0; 3]);
        }
        for i in 0..added {
            let [a, b] = self.new_planes[i];
            let me = slot(i, &self.removed) as usize;
            let next = slot(self.new_next[i] as usize, &self.removed);
            let w = self.new_twin[i];
            self.pos.set(me, self.new_pos[i]);
            self.tri[me] = [a, b, plane];
            self.adj[me][0] = w;
            self.adj[me][1] = twin(next, 2);
            let (u, m) = split(w);
            self.adj[u][m] = twin(me as u32, 0);
            self.adj[next as usize][2] = twin(me as u32, 1);
        }
        // Fewer new vertices than removed: move the last vertices into the holes.
        if removed > added {
            let total = count - (removed - added);
            let holes = &self.removed[added..];
            let mut mover = count;
            for &h in holes {
                let h = h as usize;
                if h >= total {
                    continue;
                }
                // The last vertex that is not itself a hole.
                loop {
                    mover -= 1;
                    if holes.binary_search(&(mover as u32)).is_err() {
                        break;
                    }
                }
                let moved = self.pos.get(mover);
                self.pos.set(h, moved);
                self.tri[h] = self.tri[mover];
                self.adj[h] = self.adj[mover];
                for s in 0..3 {
                    let (u, m) = split(self.adj[h][s]);
                    self.adj[u][m] = twin(h as u32, s);
                }
            }
            self.pos.truncate(total);
            self.tri.truncate(total);
            self.adj.truncate(total);
        }
        (self.r2, self.lo, self.hi) = self.pos.bounds();
        Clip::Cut
    }

    /// Write the cell into `cell`: vertices (absolute: `site` added), faces counter-
    /// clockwise seen from outside in the order their planes entered, copies of a vertex
    /// merged and faces with fewer than three distinct vertices dropped.
    pub(super) fn export(&mut self, site: DVec3, cell: &mut Cell) {
        let count = self.pos.len();
        cell.site = site;
        cell.vertices.clear();
        cell.face_start.clear();
        cell.face_vertices.clear();
        cell.neighbors.clear();
        // Output vertex of each triangle: copies (joined by an edge of zero length, compared
        // as written: relative positions a rounding apart can meet once the site is added)
        // share one.
        self.abs.clear();
        self.abs.extend((0..count).map(|t| self.pos.get(t) + site));
        self.root.clear();
        self.root.extend(0..count as u32);
        for t in 0..count {
            for s in 0..3 {
                let (u, _) = split(self.adj[t][s]);
                if u > t && self.abs[u] == self.abs[t] {
                    let (a, b) = (find(&mut self.root, t), find(&mut self.root, u));
                    if a != b {
                        self.root[a.max(b)] = a.min(b) as u32;
                    }
                }
            }
        }
        self.out_id.clear();
        self.out_id.resize(count, u32::MAX);
        for t in 0..count {
            let r = find(&mut self.root, t);
            if self.out_id[r] == u32::MAX {
                self.out_id[r] = cell.vertices.len() as u32;
                cell.vertices.push(self.abs[r]);
            }
            self.out_id[t] = self.out_id[r];
        }
        // One triangle (and slot) per plane still present.
        self.first.clear();
        self.first.resize(self.tags.len(), u32::MAX);
        for (t, planes) in self.tri.iter().enumerate() {
            for (s, &p) in planes.iter().enumerate() {
                if self.first[p as usize] == u32::MAX {
                    self.first[p as usize] = twin(t as u32, s);
                }
            }
        }
        cell.face_start.push(0);
        for (p, &start) in self.first.iter().enumerate() {
            if start == u32::MAX {
                continue;
            }
            let begin = cell.face_vertices.len();
            let (t0, s0) = split(start);
            let (mut t, mut s) = (t0, s0);
            let mut steps = 0;
            loop {
                let v = self.out_id[t];
                if cell.face_vertices.len() == begin || cell.face_vertices.last() != Some(&v) {
                    cell.face_vertices.push(v);
                }
                // Clockwise around the plane would cross edge `s`; counter-clockwise seen
                // from outside crosses the edge ending at the plane.
                let (u, m) = split(self.adj[t][PREV[s]]);
                t = u;
                s = m;
                steps += 1;
                if (t, s) == (t0, s0) || steps > count {
                    break;
                }
            }
            if cell.face_vertices.len() - begin > 1
                && cell.face_vertices.last() == Some(&cell.face_vertices[begin])
            {
                cell.face_vertices.pop();
            }
            if cell.face_vertices.len() - begin < 3 {
                cell.face_vertices.truncate(begin);
                continue;
            }
            cell.face_start.push(cell.face_vertices.len() as u32);
            cell.neighbors.push(self.tags[p]);
        }
    }
}

fn find(root: &mut [u32], mut x: usize) -> usize {
    while root[x] as usize != x {
        let up = root[root[x] as usize];
        root[x] = up;
        x = up as usize;
    }
    x
}
