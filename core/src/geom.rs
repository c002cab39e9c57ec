//! Small geometry shared by the stages, one copy each: the convex hull of planar points, the
//! eigen-decomposition of a symmetric 3x3 matrix, and the shortest periodic image on a torus.

use glam::{DMat3, DVec2, DVec3};
use rustc_hash::FxHashMap as HashMap;

/// The convex hull of `points` by Andrew's monotone chain, as indices into `points`,
/// counter-clockwise. A point stays on the hull only if the turn it makes,
/// `(a - o) x (b - o)` for consecutive hull points `o, a, b`, is above `min_turn` (0: drop
/// collinear points; a positive area also drops nearly collinear ones). Ties in x are broken
/// by y; among equal points the first one given is kept. Fewer than 3 points: all of them,
/// sorted.
pub fn convex_hull(points: &[DVec2], min_turn: f64) -> Vec<usize> {
    let mut order: Vec<usize> = (0..points.len()).collect();
    order.sort_by(|&a, &b| points[a].x.total_cmp(&points[b].x).then(points[a].y.total_cmp(&points[b].y)));
    if order.len() < 3 {
        return order;
    }
    let turn = |o: usize, a: usize, b: usize| (points[a] - points[o]).perp_dot(points[b] - points[o]);
    let mut hull: Vec<usize> = Vec::with_capacity(2 * order.len());
    for pass in 0..2 {
        let start = hull.len();
        let ordered: Box<dyn Iterator<Item = &usize>> =
            if pass == 0 { Box::new(order.iter()) } else { Box::new(order.iter().rev()) };
        for &p in ordered {
            while hull.len() >= start + 2 && turn(hull[hull.len() - 2], hull[hull.len() - 1], p) <= min_turn {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
    }
    hull
}

/// Eigenvalues and unit eigenvectors of a symmetric 3x3 matrix, by cyclic Jacobi rotations
/// (Numerical Recipes 11.1): unconditionally stable, and exact enough for a pseudo-inverse.
///
/// Kept rather than nalgebra's `SymmetricEigen` (used for the larger matrices of the
/// interlocking analysis): the clearance offset's pseudo-inverse cuts eigenvalues at a
/// threshold, and swapping the algorithm moved a few `tw2d` clearance vertices by up to half
/// the gap (same quality: the largest and median face-offset errors are unchanged).
pub fn symmetric_eigen(m: DMat3) -> ([f64; 3], [DVec3; 3]) {
    let mut a = m.to_cols_array_2d();
    let mut v = DMat3::IDENTITY.to_cols_array_2d();
    for _ in 0..32 {
        let off = a[0][1].powi(2) + a[0][2].powi(2) + a[1][2].powi(2);
        let diagonal = a[0][0].powi(2) + a[1][1].powi(2) + a[2][2].powi(2);
        if off <= f64::EPSILON.powi(2) * diagonal {
            break;
        }
        for (p, q) in [(0, 1), (0, 2), (1, 2)] {
            if a[p][q] == 0.0 {
                continue;
            }
            let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
            let t = theta.signum() / (theta.abs() + theta.hypot(1.0));
            let c = (t * t + 1.0).sqrt().recip();
            let s = t * c;
            rotate_columns(&mut a, p, q, c, s);
            let (row_p, row_q) = (a[p], a[q]);
            a[p] = std::array::from_fn(|k| c * row_p[k] - s * row_q[k]);
            a[q] = std::array::from_fn(|k| s * row_p[k] + c * row_q[k]);
            rotate_columns(&mut v, p, q, c, s);
        }
    }
    let values = [a[0][0], a[1][1], a[2][2]];
    let vectors = [0, 1, 2].map(|k| DVec3::new(v[0][k], v[1][k], v[2][k]));
    (values, vectors)
}

/// `m * J` for the Jacobi rotation `J` in the `(p, q)` plane (`J[p][q] = s`, `J[q][p] = -s`).
fn rotate_columns(m: &mut [[f64; 3]; 3], p: usize, q: usize, c: f64, s: f64) {
    for row in m.iter_mut() {
        let (kp, kq) = (row[p], row[q]);
        row[p] = c * kp - s * kq;
        row[q] = s * kp + c * kq;
    }
}

/// The periodic image of the displacement `d` that is shortest on the torus of `period`.
pub fn nearest_image(d: DVec2, period: DVec2) -> DVec2 {
    d - period * (d / period).round()
}

/// Points of a torus (`[0, W) x [0, H)`, given unwrapped) bucketed on a grid of about one
/// point per bucket, to find the point within a small distance of a position.
pub struct PeriodicIndex {
    period: DVec2,
    counts: [i64; 2],
    grid: std::collections::HashMap<[i64; 2], Vec<u32>>,
}

impl PeriodicIndex {
    /// Index `points` on the torus of `period`.
    pub fn new(points: &[DVec2], period: DVec2) -> Self {
        let side = (period.x * period.y / points.len().max(1) as f64).sqrt();
        let counts = [period.x, period.y].map(|l| ((l / side).floor() as i64).clamp(1, 1 << 20));
        let mut index = Self { period, counts, grid: std::collections::HashMap::new() };
        for (i, &p) in points.iter().enumerate() {
            index.grid.entry(index.key(p)).or_default().push(i as u32);
        }
        index
    }

    fn key(&self, p: DVec2) -> [i64; 2] {
        let f = (p / self.period).fract_gl();
        [0, 1].map(|k| ((f[k] * self.counts[k] as f64) as i64).clamp(0, self.counts[k] - 1))
    }

    /// The point of `points` (those indexed) within `tol` of `p` on the torus, if one is
    /// (`tol` well below the bucket size), and the periods `d` with `p = point + d * period`.
    pub fn find(&self, points: &[DVec2], p: DVec2, tol: f64) -> Option<(u32, [i32; 2])> {
        let key = self.key(p);
        for di in -1..=1 {
            for dj in -1..=1 {
                let k = [(key[0] + di).rem_euclid(self.counts[0]), (key[1] + dj).rem_euclid(self.counts[1])];
                for &i in self.grid.get(&k).into_iter().flatten() {
                    let d = (p - points[i as usize]) / self.period;
                    let cells = d.round();
                    if ((d - cells) * self.period).length() <= tol {
                        return Some((i, [cells.x as i32, cells.y as i32]));
                    }
                }
            }
        }
        None
    }
}

/// A welded point: its canonical vertex and the periods from that vertex to the point.
pub(crate) type WeldKey = (u32, [i32; 3]);

/// Least bucket side of a [`Weld`], in tolerances.
const BUCKET: f64 = 16.0;
/// Distance from a bucket side, in tolerances, within which a [`Weld`] also searches the
/// bucket beyond (1 would do; the rest is room for rounding). With buckets of 16
/// tolerances, a point searches 1 + 3/16 buckets per axis on average (1.7 in all); the axes
/// must be at least 3 tolerances long.
const NEAR_SIDE: f64 = 1.5;

/// Most slabs [`Weld::key_groups`] cuts the box into.
pub(crate) const WELD_SLABS: usize = 64;

/// Canonical positions of welded vertices: a hash grid over the periodic box with buckets of
/// at least [`BUCKET`] tolerances, so a point's tolerance ball meets at most two per axis,
/// and mostly one (see [`NEAR_SIDE`]).
pub(crate) struct Weld {
    size: DVec3,
    periodic: [bool; 3],
    buckets: [i64; 3],
    bucket_size: DVec3,
    tolerance: f64,
    /// Per bucket, its first and last canonical vertex; `next` chains a bucket's vertices
    /// in creation order (no allocation per bucket).
    map: HashMap<[i64; 3], [u32; 2]>,
    next: Vec<u32>,
    pub(crate) positions: Vec<DVec3>,
}

impl Weld {
    /// A weld of points in the box `[0, size)` with `tolerance`, periodic along the axes of
    /// `periodic` (other axes are not wrapped: points past the box land in its end buckets).
    pub(crate) fn new(size: DVec3, periodic: [bool; 3], tolerance: f64) -> Weld {
        let count = |l: f64| ((l / (BUCKET * tolerance)).floor().clamp(1.0, 1e15)) as i64;
        let buckets = [count(size.x), count(size.y), count(size.z)];
        let bucket_size =
            DVec3::new(size.x / buckets[0] as f64, size.y / buckets[1] as f64, size.z / buckets[2] as f64);
        Weld {
            size,
            periodic,
            buckets,
            bucket_size,
            tolerance,
            map: HashMap::default(),
            next: Vec::new(),
            positions: Vec::new(),
        }
    }

    /// The canonical vertex within the tolerance of `p` (created if none), and the periods
    /// `k` with `p ~ canonical + k * size`.
    pub(crate) fn key(&mut self, p: DVec3) -> WeldKey {
        let (found, wrapped, home, shift) = self.find(p);
        let (g, k) = found.unwrap_or_else(|| {
            let g = self.positions.len() as u32;
            self.positions.push(wrapped);
            self.next.push(u32::MAX);
            let b = self.wrap(home);
            match self.map.entry(b) {
                std::collections::hash_map::Entry::Occupied(mut e) => {
                    let [_, last] = *e.get();
                    self.next[last as usize] = g;
                    e.get_mut()[1] = g;
                }
                std::collections::hash_map::Entry::Vacant(e) => {
                    e.insert([g, g]);
                }
            }
            (g, [0; 3])
        });
        (g, [k[0] + shift[0], k[1] + shift[1], k[2] + shift[2]])
    }

    /// The canonical vertex within the tolerance of `p`, if any, with the periods from it to
    /// `p` wrapped; and `p` wrapped into the box, its bucket and the periods it was wrapped by.
    fn find(&self, p: DVec3) -> (Option<WeldKey>, DVec3, [i64; 3], [i32; 3]) {
        let mut wrapped = p;
        let mut shift = [0i32; 3];
        for a in 0..3 {
            if self.periodic[a] {
                let k = (p[a] / self.size[a]).floor();
                wrapped[a] = p[a] - k * self.size[a];
                shift[a] = k as i32;
            }
        }
        let cell = |a: usize, x: f64| ((x / self.bucket_size[a]).floor() as i64).clamp(-1, self.buckets[a]);
        let home = [cell(0, wrapped.x), cell(1, wrapped.y), cell(2, wrapped.z)];
        // Per axis, the home bucket and the neighbour on the side within the tolerance.
        let mut options = [[home[0]; 2], [home[1]; 2], [home[2]; 2]];
        for a in 0..3 {
            let lo = home[a] as f64 * self.bucket_size[a];
            let x = wrapped[a];
            options[a][1] = if x - lo < self.tolerance * NEAR_SIDE {
                home[a] - 1
            } else if lo + self.bucket_size[a] - x < self.tolerance * NEAR_SIDE {
                home[a] + 1
            } else {
                home[a]
            };
        }
        let mut best: Option<(u32, [i32; 3])> = None;
        'search: for &bx in dedup2(&options[0]) {
            for &by in dedup2(&options[1]) {
                for &bz in dedup2(&options[2]) {
                    let b = self.wrap([bx, by, bz]);
                    let Some(&[first, _]) = self.map.get(&b) else { continue };
                    let mut g = first;
                    while g != u32::MAX {
                        let c = self.positions[g as usize];
                        let mut d = wrapped - c;
                        let mut k = [0i32; 3];
                        for a in 0..3 {
                            if self.periodic[a] {
                                let m = (d[a] / self.size[a]).round();
                                d[a] -= m * self.size[a];
                                k[a] = m as i32;
                            }
                        }
                        if d.length() <= self.tolerance {
                            best = Some((g, k));
                            break 'search;
                        }
                        g = self.next[g as usize];
                    }
                }
            }
        }
        (best, wrapped, home, shift)
    }

    /// [`Weld::key`] of every point of `groups` (group after group, each in order), on all
    /// threads: per group the keys of its points, and the canonical positions.
    ///
    /// The box is cut into up to [`WELD_SLABS`] slabs across x (a fixed number, so the
    /// result is the same for any thread count). Each slab welds the points at least twice
    /// the tolerance inside it on its own, in order; then the points near a slab's side
    /// take a canonical vertex of their slab within the tolerance, or else are welded
    /// among themselves, in order. Canonical vertices are numbered by the first point that
    /// takes them, and a canonical vertex first taken by a point near a side moves to that
    /// point (its keys by the periods between). Where the points form clusters whose points
    /// lie within the tolerance of each other, more than twice the tolerance apart (copies
    /// of one vertex: what this is for), this gives the keys and positions of keying the
    /// points one by one.
    pub(crate) fn key_groups<T: Sync>(
        size: DVec3,
        periodic: [bool; 3],
        tolerance: f64,
        groups: &[T],
        points: impl Fn(&T) -> &[DVec3] + Sync,
    ) -> (Vec<Vec<WeldKey>>, Vec<DVec3>) {
        use rayon::prelude::*;
        // (A NaN ratio casts to 0 slabs: clamped to 1.)
        let slabs = ((size.x / (8.0 * tolerance)).floor() as usize).clamp(1, WELD_SLABS);
        let width = size.x / slabs as f64;
        // Each point's slab, and whether it lies within twice the tolerance of a side.
        let place = |p: DVec3| -> (u32, bool) {
            let x = if periodic[0] { p.x - (p.x / size.x).floor() * size.x } else { p.x };
            let s = ((x / width).floor() as i64).clamp(0, slabs as i64 - 1) as usize;
            let lo = s as f64 * width;
            (s as u32, x - lo < 2.0 * tolerance || lo + width - x < 2.0 * tolerance)
        };
        let placed: Vec<Vec<(u32, bool)>> =
            groups.par_iter().map(|g| points(g).iter().map(|&p| place(p)).collect()).collect();
        // Points as (group, index), per slab and near the sides, in order.
        let mut members: Vec<Vec<[u32; 2]>> = vec![Vec::new(); slabs];
        let mut sides: Vec<[u32; 2]> = Vec::new();
        for (g, list) in placed.iter().enumerate() {
            for (j, &(s, side)) in list.iter().enumerate() {
                let at = [g as u32, j as u32];
                if side {
                    sides.push(at);
                } else {
                    members[s as usize].push(at);
                }
            }
        }
        let at = |[g, j]: [u32; 2]| points(&groups[g as usize])[j as usize];
        let mut welds: Vec<(Weld, Vec<WeldKey>)> = members
            .par_iter()
            .map(|list| {
                let mut weld = Weld::new(size, periodic, tolerance);
                let keys = list.iter().map(|&m| weld.key(at(m))).collect();
                (weld, keys)
            })
            .collect();
        // Source `slabs` is the weld of the points near the sides. A point near a side that
        // takes a slab's canonical vertex keeps its wrapped position and its periods from it.
        let mut rest = Weld::new(size, periodic, tolerance);
        // (source, canonical vertex there, periods, and for a slab's vertex the periods to
        // the wrapped point and that point)
        type SideKey = (u32, u32, [i32; 3], Option<([i32; 3], DVec3)>);
        let side_keys: Vec<SideKey> = sides
            .iter()
            .map(|&m| {
                let s = placed[m[0] as usize][m[1] as usize].0;
                let (found, wrapped, _, shift) = welds[s as usize].0.find(at(m));
                match found {
                    Some((g, k)) => {
                        (s, g, [k[0] + shift[0], k[1] + shift[1], k[2] + shift[2]], Some((k, wrapped)))
                    }
                    None => {
                        let (g, k) = rest.key(at(m));
                        (slabs as u32, g, k, None)
                    }
                }
            })
            .collect();
        // Number the canonical vertices by the first point that takes them. Where that is a
        // point near a side, the canonical vertex moves to its wrapped position (as one-by-one
        // welding would have it), and every key of the vertex by its periods.
        let order = |[g, j]: [u32; 2]| ((g as u64) << 32) | j as u64;
        let mut first: Vec<Vec<(u64, u32)>> =
            welds.iter().map(|(w, _)| vec![(u64::MAX, u32::MAX); w.positions.len()]).collect();
        first.push(vec![(u64::MAX, u32::MAX); rest.positions.len()]);
        for (s, (list, (_, keys))) in members.iter().zip(&welds).enumerate() {
            for (&m, &(g, _)) in list.iter().zip(keys) {
                let f = &mut first[s][g as usize];
                *f = (*f).min((order(m), u32::MAX));
            }
        }
        for (t, (&m, &(s, g, _, _))) in sides.iter().zip(&side_keys).enumerate() {
            let f = &mut first[s as usize][g as usize];
            *f = (*f).min((order(m), t as u32));
        }
        let mut canonical: Vec<(u64, u32, u32)> = first
            .iter()
            .enumerate()
            .flat_map(|(s, list)| list.iter().enumerate().map(move |(g, &(f, _))| (f, s as u32, g as u32)))
            .collect();
        canonical.par_sort_unstable();
        let mut global: Vec<Vec<(u32, [i32; 3])>> =
            first.iter().map(|list| vec![(0, [0; 3]); list.len()]).collect();
        let mut positions = Vec::with_capacity(canonical.len());
        welds.push((rest, Vec::new()));
        for (id, &(_, s, g)) in canonical.iter().enumerate() {
            let (s, g) = (s as usize, g as usize);
            let (position, moved) = match side_keys.get(first[s][g].1 as usize) {
                Some(&(_, _, _, Some((k, wrapped)))) => (wrapped, k),
                _ => (welds[s].0.positions[g], [0; 3]),
            };
            global[s][g] = (id as u32, moved);
            positions.push(position);
        }
        let rekey = |(id, moved): (u32, [i32; 3]), k: [i32; 3]| {
            (id, [k[0] - moved[0], k[1] - moved[1], k[2] - moved[2]])
        };
        let mut keys: Vec<Vec<WeldKey>> = groups.iter().map(|g| vec![(0, [0; 3]); points(g).len()]).collect();
        for (s, (list, (_, local))) in members.iter().zip(&welds).enumerate() {
            for (&[g, j], &(id, k)) in list.iter().zip(local) {
                keys[g as usize][j as usize] = rekey(global[s][id as usize], k);
            }
        }
        for (&[g, j], &(s, id, k, _)) in sides.iter().zip(&side_keys) {
            keys[g as usize][j as usize] = rekey(global[s as usize][id as usize], k);
        }
        (keys, positions)
    }

    fn wrap(&self, b: [i64; 3]) -> [i64; 3] {
        let mut out = b;
        for a in 0..3 {
            if self.periodic[a] {
                out[a] = b[a].rem_euclid(self.buckets[a]);
            }
        }
        out
    }
}

fn dedup2(v: &[i64; 2]) -> &[i64] {
    if v[0] == v[1] {
        &v[..1]
    } else {
        &v[..]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Points in groups: clusters of copies (jitter 1e-3 tolerances, some moved by whole
    /// periods) around centres drawn at random, on the slab sides of `key_groups`, on bucket
    /// sides, on the box faces and past them; the groups in a shuffled order.
    fn clustered(size: DVec3, tolerance: f64, seed: u64) -> Vec<Vec<DVec3>> {
        let mut state = seed;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let slab = size.x / WELD_SLABS as f64;
        let bucket = size.y / (size.y / (BUCKET * tolerance)).floor();
        let mut centres = Vec::new();
        for c in 0..400 {
            let mut p = DVec3::new(next() * size.x, next() * size.y, next() * size.z);
            match c % 5 {
                1 => p.x = (next() * WELD_SLABS as f64).floor() * slab + (next() - 0.5) * 4.0 * tolerance,
                2 => p.y = (next() * 100.0).floor() * bucket + (next() - 0.5) * 2.0 * tolerance,
                3 => p.x = 0.0,
                _ => {}
            }
            centres.push(p);
        }
        let mut points: Vec<DVec3> = Vec::new();
        for _ in 0..4 {
            for &c in &centres {
                let jitter = DVec3::new(next() - 0.5, next() - 0.5, next() - 0.5) * 1e-3 * tolerance;
                let periods = DVec3::new((next() * 3.0).floor() - 1.0, (next() * 3.0).floor() - 1.0, 0.0);
                points.push(c + jitter + periods * size);
            }
        }
        // Shuffle, then cut into groups of 0 to 9 points.
        for i in (1..points.len()).rev() {
            let j = (next() * (i + 1) as f64) as usize;
            points.swap(i, j.min(i));
        }
        let mut groups = Vec::new();
        let mut rest = &points[..];
        while !rest.is_empty() {
            let n = ((next() * 10.0) as usize).min(rest.len());
            groups.push(rest[..n].to_vec());
            rest = &rest[n..];
        }
        groups
    }

    #[test]
    fn welding_in_slabs_gives_the_clusters_and_numbers_of_welding_one_by_one() {
        let (size, tolerance) = (DVec3::new(3.0, 2.0, 1.0), 1e-6);
        for seed in [1u64, 7, 99] {
            let groups = clustered(size, tolerance, seed);
            // The oracle: every point keyed in order by one weld.
            let mut weld = Weld::new(size, [true, true, false], tolerance);
            let expected: Vec<Vec<WeldKey>> =
                groups.iter().map(|g| g.iter().map(|&p| weld.key(p)).collect()).collect();
            assert_eq!(weld.positions.len(), 400, "the oracle finds every cluster");
            let mut runs = Vec::new();
            for threads in [1, 3] {
                let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("pool");
                runs.push(pool.install(|| {
                    Weld::key_groups(size, [true, true, false], tolerance, &groups, |g| g.as_slice())
                }));
            }
            assert_eq!(runs[0], runs[1], "the same for 1 and 3 threads");
            let (keys, positions) = &runs[0];
            assert_eq!(keys, &expected, "seed {seed}: canonical vertices, numbers and periods");
            assert_eq!(positions, &weld.positions, "seed {seed}: the first copy of each cluster");
        }
    }

    #[test]
    fn a_cluster_first_seen_near_a_slab_side_keeps_its_periods_across_a_seam() {
        // Two copies 2e-10 apart, across the y seam: the first within two tolerances of a slab
        // side, the second just inside the slab (found by the independent review).
        let (size, tolerance) = (DVec3::new(3.0, 2.0, 1.0), 1e-6);
        let lo = 5.0 * size.x / WELD_SLABS as f64;
        let groups = vec![
            vec![DVec3::new(lo + 2.0 * tolerance - 1e-10, -1e-10, 0.5)],
            vec![DVec3::new(lo + 2.0 * tolerance + 1e-10, 1e-10, 0.5)],
        ];
        let mut weld = Weld::new(size, [true, true, false], tolerance);
        let expected: Vec<Vec<WeldKey>> =
            groups.iter().map(|g| g.iter().map(|&p| weld.key(p)).collect()).collect();
        assert_eq!(expected, vec![vec![(0, [0, -1, 0])], vec![(0, [0, -1, 0])]]);
        let (keys, positions) =
            Weld::key_groups(size, [true, true, false], tolerance, &groups, |g| g.as_slice());
        assert_eq!(keys, expected);
        assert_eq!(positions, weld.positions);
    }

    #[test]
    fn welding_in_slabs_takes_empty_groups_and_tiny_boxes() {
        let groups: Vec<Vec<DVec3>> = vec![vec![], vec![DVec3::splat(0.5)], vec![]];
        let (keys, positions) =
            Weld::key_groups(DVec3::ONE, [true; 3], 1e-6, &groups, |g: &Vec<DVec3>| g.as_slice());
        assert_eq!(keys, vec![vec![], vec![(0, [0; 3])], vec![]]);
        assert_eq!(positions, vec![DVec3::splat(0.5)]);
        // A box narrower than eight tolerances is one slab.
        let groups = vec![vec![
            DVec3::new(1e-6, 0.2, 0.2),
            DVec3::new(1e-6 + 1e-9, 0.2, 0.2),
            DVec3::new(3e-6, 0.2, 0.2),
        ]];
        let (keys, _) =
            Weld::key_groups(DVec3::new(4e-6, 1.0, 1.0), [true; 3], 1e-7, &groups, |g| g.as_slice());
        assert_eq!(keys, vec![vec![(0, [0; 3]), (0, [0; 3]), (1, [0; 3])]]);
    }

    #[test]
    fn periodic_index_finds_points_across_the_seams() {
        let period = DVec2::new(2.0, 1.0);
        let points = [DVec2::new(0.0, 0.0), DVec2::new(1.999, 0.5), DVec2::new(1.0, 0.999)];
        let index = PeriodicIndex::new(&points, period);
        assert_eq!(index.find(&points, DVec2::new(2.0, 1.0), 1e-9), Some((0, [1, 1])));
        assert_eq!(index.find(&points, DVec2::new(-0.001, -0.5), 1e-9), Some((1, [-1, -1])));
        assert_eq!(index.find(&points, DVec2::new(1.0, -0.001), 1e-9), Some((2, [0, -1])));
        assert_eq!(index.find(&points, DVec2::new(0.5, 0.5), 1e-3), None);
    }

    #[test]
    fn hull_of_a_square_with_interior_and_edge_points() {
        let pts = [
            DVec2::new(0.0, 0.0),
            DVec2::new(1.0, 0.0),
            DVec2::new(0.5, 0.5),
            DVec2::new(1.0, 1.0),
            DVec2::new(0.5, 0.0), // on an edge
            DVec2::new(0.0, 1.0),
            DVec2::new(0.0, 0.0), // repeated
        ];
        let hull = convex_hull(&pts, 0.0);
        assert_eq!(hull, vec![0, 1, 3, 5]);
        let area: f64 = (0..hull.len()).map(|k| pts[hull[k]].perp_dot(pts[hull[(k + 1) % hull.len()]])).sum();
        assert!((area / 2.0 - 1.0).abs() < 1e-15, "counter-clockwise, area {area}");
        // A corner that turns by less than min_turn is dropped.
        let bent = [DVec2::ZERO, DVec2::new(1.0, -1e-9), DVec2::new(2.0, 0.0), DVec2::new(1.0, 1.0)];
        assert_eq!(convex_hull(&bent, 0.0).len(), 4);
        assert_eq!(convex_hull(&bent, 1e-6).len(), 3);
    }

    #[test]
    fn eigen_decomposes_symmetric_matrices() {
        let cases = [
            DMat3::from_cols_array(&[2.0, 1.0, 0.5, 1.0, 3.0, -0.25, 0.5, -0.25, 1.0]),
            DMat3::from_cols_array(&[1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
            DMat3::from_cols_array(&[1.0, 1.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 1e-12]),
        ];
        for m in cases {
            let (values, vectors) = symmetric_eigen(m);
            let mut rebuilt = DMat3::ZERO;
            for (value, v) in values.iter().zip(vectors) {
                assert!((v.length() - 1.0).abs() < 1e-12);
                assert!((m * v - v * *value).length() < 1e-12, "{m} {v} {value}");
                rebuilt += DMat3::from_cols(v * v.x, v * v.y, v * v.z) * *value;
            }
            assert!(rebuilt.abs_diff_eq(m, 1e-12), "{rebuilt} vs {m}");
        }
    }

    #[test]
    fn nearest_image_is_within_half_a_period() {
        let period = DVec2::new(2.0, 3.0);
        for d in [DVec2::new(1.9, -2.9), DVec2::new(-5.1, 4.4), DVec2::new(0.2, 0.1)] {
            let e = nearest_image(d, period);
            assert!(e.x.abs() <= 1.0 && e.y.abs() <= 1.5, "{d} -> {e}");
            let k = (d - e) / period;
            assert!((k - k.round()).abs().max_element() < 1e-12, "{d} -> {e}: not a lattice shift");
        }
    }
}
