//! Periodic 3D Voronoi diagrams of points (thesis 4.1): each cell is a convex polyhedron
//! clipped from a box by the bisector planes of the nearest samples, nearest first, until no
//! farther sample can reach it (the *security radius*: twice the distance of the farthest
//! cell vertex). Neighbours come from a uniform grid of blocks, visited in shells around the
//! sample's block; cells are computed in parallel and returned in sample order, so the
//! result does not depend on the thread count.
//!
//! A cell under construction is its dual ([`super::cell`]): a triangle of face planes per
//! vertex with twin edges, edited in place by each cut (the vertices beyond the plane are
//! replaced by a fan around the new face), so a cut costs the vertices it removes and adds,
//! plus one pass over the vertices to find their side; a plane that misses the cell's
//! bounding box is rejected in one test.
//!
//! The box is periodic in x and y, and either bounded (walls at `z = 0` and `z = T`) or
//! periodic in z. Every face knows what lies behind it: a sample with the lattice image it
//! was seen through, or a wall.
//!
//! Regular lattices (many co-spherical samples) are the common input: a vertex within
//! [`PLANE_TOLERANCE`] of a bisector plane counts as lying on it, so such a plane does not
//! cut, and a cubic lattice gives exact cubes with six faces, not slivers; a vertex where
//! more than three faces meet (FCC) comes out once.
//!
//! Oracles (`core/tests/voronoi3d.rs`): volumes and neighbour lists of random points agree
//! with voro++; cubic, BCC and FCC lattices give cubes, truncated octahedra and rhombic
//! dodecahedra; shaken lattices, points on the box's faces and nearly coincident points give
//! partitions or the named error.

use glam::DVec3;
use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::job::Control;

use super::cell::{self, DualCell};
pub use super::cell::{Cell, FaceNeighbor};

/// Distance, relative to the mean sample spacing `(volume / n)^(1/3)`, within which a cell
/// vertex counts as lying on a bisector plane: far above the rounding of coordinates
/// (~1e-16 of the box), far below any real feature of a diagram.
pub const PLANE_TOLERANCE: f64 = 1e-10;
/// Two samples closer than this (relative to the mean spacing) coincide.
pub const POINTS_COINCIDENT: f64 = 1e-9;
/// Smallest and largest box side: volumes, spacings and squared distances of any diagram
/// within the sample budget stay normal floating-point numbers.
pub const MIN_SIZE: f64 = 1e-50;
/// See [`MIN_SIZE`].
pub const MAX_SIZE: f64 = 1e50;
/// Most samples one diagram may have (memory budget: about 1 kB per cell while it is built).
pub const MAX_POINTS: usize = 20_000_000;
/// Mean samples per block of the neighbour grid.
const POINTS_PER_BLOCK: f64 = 3.0;

/// The box of a periodic diagram: `[0, W) x [0, H)` periodic, `z` in `[0, T]`, bounded by
/// walls or periodic.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VoronoiBox {
    /// `[W, H, T]`.
    pub size: DVec3,
    /// Whether z is periodic too (otherwise walls at `z = 0` and `z = T`).
    pub periodic_z: bool,
}

impl VoronoiBox {
    /// A validated box.
    pub fn new(size: DVec3, periodic_z: bool) -> Result<Self> {
        for (name, v) in [("W", size.x), ("H", size.y), ("T", size.z)] {
            if !v.is_finite() || v <= 0.0 {
                return Err(Error::Domain(format!("{name} = {v} must be finite and > 0")));
            }
            // Volumes, spacings and squared distances must stay normal numbers.
            if !(MIN_SIZE..=MAX_SIZE).contains(&v) {
                return Err(Error::Domain(format!(
                    "{name} = {v:e} is outside the sizes the engine computes with ({MIN_SIZE:e} to {MAX_SIZE:e}): rescale the points"
                )));
            }
        }
        Ok(Self { size, periodic_z })
    }

    fn periodic(&self, axis: usize) -> bool {
        axis < 2 || self.periodic_z
    }
}

/// Wrap `points` into the box and check them: finite, inside `0 <= z <= T` for a bounded
/// box, within the budget. Returns the wrapped points and, per point, the lattice image
/// (in periods) that was removed: `point = wrapped + image * size`.
pub fn wrap_points(points: &[DVec3], domain: &VoronoiBox) -> Result<(Vec<DVec3>, Vec<[i32; 3]>)> {
    if points.is_empty() {
        return Err(Error::EmptySites);
    }
    if points.len() > MAX_POINTS {
        return Err(Error::Budget {
            what: "Voronoi samples".into(),
            requested: points.len() as u64,
            limit: MAX_POINTS as u64,
        });
    }
    let size = domain.size;
    let mut wrapped = Vec::with_capacity(points.len());
    let mut images = Vec::with_capacity(points.len());
    for (i, &p) in points.iter().enumerate() {
        if !p.is_finite() {
            return Err(Error::Input(format!("point {i} = {p} is not finite")));
        }
        if !domain.periodic_z && (p.z < 0.0 || p.z > size.z) {
            return Err(Error::Input(format!("point {i} = {p} is outside 0 <= z <= {}", size.z)));
        }
        let mut q = p;
        let mut image = [0i32; 3];
        for axis in 0..3 {
            if !domain.periodic(axis) {
                continue;
            }
            let period = size[axis];
            let k = (p[axis] / period).floor();
            if k.abs() > 1e6 {
                return Err(Error::Input(format!("point {i} = {p} is a million periods away from the box")));
            }
            let mut w = p[axis] - k * period;
            let mut k = k as i32;
            if w >= period {
                w -= period;
                k += 1;
            }
            if w < 0.0 {
                w = 0.0;
            }
            q[axis] = w;
            image[axis] = k;
        }
        wrapped.push(q);
        images.push(image);
    }
    Ok((wrapped, images))
}

/// The uniform grid of blocks that finds the samples near a point.
struct Grid {
    blocks: [usize; 3],
    block_size: DVec3,
    /// Block `b` holds the samples `order[start[b]..start[b + 1]]`, at the positions
    /// `sorted[start[b]..start[b + 1]]` (a copy in block order: a block's samples are read
    /// from one run of memory).
    start: Vec<u32>,
    order: Vec<u32>,
    sorted: Vec<DVec3>,
}

impl Grid {
    fn new(points: &[DVec3], size: DVec3) -> Grid {
        let per_length = (points.len() as f64 / POINTS_PER_BLOCK / (size.x * size.y * size.z)).cbrt();
        let count = |l: f64| ((l * per_length).floor() as usize).clamp(1, 2048);
        let blocks = [count(size.x), count(size.y), count(size.z)];
        let block_size =
            DVec3::new(size.x / blocks[0] as f64, size.y / blocks[1] as f64, size.z / blocks[2] as f64);
        let total = blocks[0] * blocks[1] * blocks[2];
        let mut start = vec![0u32; total + 1];
        let ids: Vec<usize> = points
            .iter()
            .map(|p| {
                let c = Self::coord_of(*p, block_size, blocks);
                (c[2] * blocks[1] + c[1]) * blocks[0] + c[0]
            })
            .collect();
        for &b in &ids {
            start[b + 1] += 1;
        }
        for b in 0..total {
            start[b + 1] += start[b];
        }
        let mut fill = start.clone();
        let mut order = vec![0u32; points.len()];
        for (i, &b) in ids.iter().enumerate() {
            order[fill[b] as usize] = i as u32;
            fill[b] += 1;
        }
        let sorted = order.iter().map(|&i| points[i as usize]).collect();
        Grid { blocks, block_size, start, order, sorted }
    }

    fn coord_of(p: DVec3, block_size: DVec3, blocks: [usize; 3]) -> [usize; 3] {
        let c = |a: usize| ((p[a] / block_size[a]).floor().max(0.0) as usize).min(blocks[a] - 1);
        [c(0), c(1), c(2)]
    }

    /// The samples of block `c` and their positions.
    fn block(&self, c: [usize; 3]) -> (&[u32], &[DVec3]) {
        let b = (c[2] * self.blocks[1] + c[1]) * self.blocks[0] + c[0];
        let range = self.start[b] as usize..self.start[b + 1] as usize;
        (&self.order[range.clone()], &self.sorted[range])
    }
}

/// Buffers reused from cell to cell by one worker.
#[derive(Default)]
struct Scratch {
    cell: DualCell,
    /// Candidates of one ring: squared distance, offset from the sample, index, image.
    ring: Vec<(f64, DVec3, u32, [i32; 3])>,
    /// The ring's positions, nearest candidate first (see [`sort_ring`]).
    keys: Vec<u64>,
    /// Candidates of the ring within the security radius, counting those dropped because
    /// their plane misses the cell's box: the sort is chosen by this count, so dropping
    /// them leaves the order of the others as it was.
    gathered: usize,
}

/// The mean sample spacing `(volume / n)^(1/3)` the tolerances are relative to.
pub fn mean_spacing(count: usize, domain: &VoronoiBox) -> f64 {
    (domain.size.x * domain.size.y * domain.size.z / count.max(1) as f64).cbrt()
}

/// A diagram ready to compute cells: the samples (wrapped into the box) and their grid.
pub struct Diagram<'a> {
    points: &'a [DVec3],
    domain: VoronoiBox,
    grid: Grid,
    spacing: f64,
}

impl<'a> Diagram<'a> {
    /// Index `points` (already wrapped into the box, [`wrap_points`]) for cell queries.
    pub fn new(points: &'a [DVec3], domain: &VoronoiBox) -> Diagram<'a> {
        Diagram {
            points,
            domain: *domain,
            grid: Grid::new(points, domain.size),
            spacing: mean_spacing(points.len(), domain),
        }
    }

    /// Compute the cells of the samples in `range` and map each through `f`, in parallel,
    /// results in sample order. Errors: [`Error::Input`] naming two samples that coincide,
    /// [`Error::Cancelled`].
    pub fn map_range<T: Send>(
        &self,
        range: std::ops::Range<usize>,
        control: Control,
        f: impl Fn(usize, &Cell) -> T + Sync,
    ) -> Result<Vec<T>> {
        let eps = PLANE_TOLERANCE * self.spacing;
        let (first, end) = (range.start, range.end.min(self.points.len()));
        if first >= end {
            return Ok(Vec::new());
        }
        // Cells are built in block order, so consecutive cells read the same blocks (cache),
        // and put back in sample order.
        let order: Vec<u32> = if end - first == self.points.len() {
            self.grid.order.clone()
        } else {
            // (block, sample) keys: the grid's order restricted to the range, without a pass
            // over every sample per range.
            let g = &self.grid;
            let mut keys: Vec<u64> = (first..end)
                .map(|i| {
                    let c = Grid::coord_of(self.points[i], g.block_size, g.blocks);
                    let block = (c[2] * g.blocks[1] + c[1]) * g.blocks[0] + c[0];
                    ((block as u64) << 32) | i as u64
                })
                .collect();
            keys.sort_unstable();
            keys.into_iter().map(|k| k as u32).collect()
        };
        // Chunks of up to 2048 cells, at least eight per worker (load balance of small ranges).
        let chunk = (order.len() / (8 * rayon::current_num_threads())).clamp(64, 2048);
        let chunks = order.len().div_ceil(chunk);
        let done = std::sync::atomic::AtomicUsize::new(0);
        let results: Vec<Result<Vec<T>>> = order
            .par_chunks(chunk)
            .map_init(
                || (Scratch::default(), Cell::default()),
                |(scratch, cell), samples| {
                    if control.cancelled() {
                        return Err(Error::Cancelled);
                    }
                    let mut out = Vec::with_capacity(samples.len());
                    for &i in samples {
                        let i = i as usize;
                        build_cell(i, self.points, &self.domain, &self.grid, eps, self.spacing, scratch)?;
                        scratch.cell.export(self.points[i], cell);
                        out.push(f(i, cell));
                    }
                    if control.progress.is_some() {
                        let d = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
                        control.report(d as f64 / chunks as f64);
                    }
                    Ok(out)
                },
            )
            .collect();
        let mut slots: Vec<Option<T>> = std::iter::repeat_with(|| None).take(end - first).collect();
        for (samples, r) in order.chunks(chunk).zip(results) {
            for (&i, value) in samples.iter().zip(r?) {
                slots[i as usize - first] = Some(value);
            }
        }
        Ok(slots.into_iter().map(|v| v.expect("every sample of the range has its cell")).collect())
    }
}

/// Compute every cell and map it through `f`, in parallel, results in sample order
/// ([`Diagram::map_range`] over all samples; `points` wrapped by [`wrap_points`]).
pub fn map_cells<T: Send>(
    points: &[DVec3],
    domain: &VoronoiBox,
    control: Control,
    f: impl Fn(usize, &Cell) -> T + Sync,
) -> Result<Vec<T>> {
    Diagram::new(points, domain).map_range(0..points.len(), control, f)
}

/// Every cell, in sample order (see [`map_cells`]).
pub fn cells(points: &[DVec3], domain: &VoronoiBox, control: Control) -> Result<Vec<Cell>> {
    map_cells(points, domain, control, |_, c| c.clone())
}

fn build_cell(
    i: usize,
    points: &[DVec3],
    domain: &VoronoiBox,
    grid: &Grid,
    eps: f64,
    spacing: f64,
    s: &mut Scratch,
) -> Result<()> {
    let p = points[i];
    let size = domain.size;
    let me = i as u32;
    let half = size * 0.5;
    let self_image = |axis: usize, sign: i32| {
        let mut image = [0; 3];
        image[axis] = sign;
        FaceNeighbor::Sample { index: me, image }
    };
    let (lo_z, hi_z, tag_lo_z, tag_hi_z) = if domain.periodic_z {
        (-half.z, half.z, self_image(2, -1), self_image(2, 1))
    } else {
        (-p.z, size.z - p.z, FaceNeighbor::Bottom, FaceNeighbor::Top)
    };
    s.cell.boxed(
        DVec3::new(-half.x, -half.y, lo_z),
        DVec3::new(half.x, half.y, hi_z),
        [self_image(0, -1), self_image(0, 1), self_image(1, -1), self_image(1, 1), tag_lo_z, tag_hi_z],
    );
    let mut r2 = s.cell.max_radius2();
    let home = Grid::coord_of(p, grid.block_size, grid.blocks);
    let coincident2 = (POINTS_COINCIDENT * spacing).powi(2);
    let max_ring = grid.blocks.iter().copied().max().unwrap_or(1) as i64 * 2 + 2;
    for k in 0..=max_ring {
        // Every sample outside the block cube of rings < k is at least `reach` away.
        if k > 0 {
            let mut reach = f64::INFINITY;
            for axis in 0..3 {
                let lo = (home[axis] as i64 - (k - 1)) as f64 * grid.block_size[axis];
                let hi = (home[axis] as i64 + k) as f64 * grid.block_size[axis];
                let bounded = !domain.periodic(axis);
                if !(bounded && lo <= 0.0) {
                    reach = reach.min(p[axis] - lo);
                }
                if !(bounded && hi >= size[axis]) {
                    reach = reach.min(hi - p[axis]);
                }
            }
            if reach * reach > 4.0 * r2 * (1.0 + 1e-12) {
                break;
            }
        }
        gather_ring(s, grid, domain, home, k, p, i, 4.0 * r2 * (1.0 + 1e-12), coincident2);
        sort_ring(s);
        for &key in &s.keys {
            let (d2, q, j, image) = s.ring[key as usize];
            if d2 > 4.0 * r2 * (1.0 + 1e-12) {
                break;
            }
            if d2 <= coincident2 {
                return Err(Error::Input(format!(
                    "samples {i} and {j} coincide (distance {:.3e})",
                    d2.sqrt()
                )));
            }
            match s.cell.cut(q, 0.5 * d2, eps, FaceNeighbor::Sample { index: j, image }) {
                cell::Clip::Unchanged => {}
                cell::Clip::Cut => r2 = s.cell.max_radius2(),
                cell::Clip::Empty => {
                    return Err(Error::Geometry(format!("the cell of sample {i} vanished at sample {j}")));
                }
                cell::Clip::Broken => {
                    return Err(Error::Geometry(format!(
                        "the cell of sample {i} lost its edge structure at sample {j}"
                    )));
                }
            }
        }
    }
    Ok(())
}

/// Low bits of a ring sort key that hold the candidate's position in the ring.
const RING_INDEX_BITS: u32 = 12;
const RING_INDEX_MASK: u64 = (1 << RING_INDEX_BITS) - 1;
// Keys that agree except in the index bits differ by less than the 1e-12 slack of the
// security-radius test, so a candidate skipped after the break could not have cut.
const _: () = assert!(RING_INDEX_BITS <= 12, "the index bits must stay below the 1e-12 slack");

/// Order the ring's candidates nearest first: `s.keys` gets their positions in `s.ring`. A key is the distance's bits
/// (distances are >= 0, so their bits sort like the numbers) with the lowest
/// [`RING_INDEX_BITS`] replaced by the candidate's position: one integer sort, and
/// candidates whose squared distances agree to ~1e-12 keep their gathering order (the order
/// only decides which of two equally near planes cuts first). A ring that gathered more
/// candidates than the index bits hold (tiny boxes seen through many images; counted before
/// the dropped ones are left out, [`Scratch::gathered`]) is sorted by the exact key.
fn sort_ring(s: &mut Scratch) {
    s.keys.clear();
    if s.gathered <= RING_INDEX_MASK as usize + 1 {
        s.keys.extend(s.ring.iter().enumerate().map(|(k, e)| (e.0.to_bits() & !RING_INDEX_MASK) | k as u64));
        s.keys.sort_unstable();
        for key in &mut s.keys {
            *key &= RING_INDEX_MASK;
        }
    } else {
        s.ring.sort_unstable_by_key(|e| (e.0.to_bits(), e.2, e.3));
        // Positions past the mask cannot be keyed: hand them out in order, one key each.
        s.keys.extend(0..s.ring.len() as u64);
    }
}

/// The samples of the blocks at Chebyshev distance `k` from `home`, with their images and
/// squared distances from `p`: those within `limit2` whose plane can still cut the cell, and
/// those within `coincident2`.
#[allow(clippy::too_many_arguments)]
fn gather_ring(
    s: &mut Scratch,
    grid: &Grid,
    domain: &VoronoiBox,
    home: [usize; 3],
    k: i64,
    p: DVec3,
    me: usize,
    limit2: f64,
    coincident2: f64,
) {
    s.ring.clear();
    s.gathered = 0;
    let size = domain.size;
    let b = grid.blocks.map(|n| n as i64);
    let h = home.map(|c| c as i64);
    for dz in -k..=k {
        let z = h[2] + dz;
        let (bz, iz) = (z.rem_euclid(b[2]), z.div_euclid(b[2]));
        if !domain.periodic_z && iz != 0 {
            continue;
        }
        for dy in -k..=k {
            let y = h[1] + dy;
            let (by, iy) = (y.rem_euclid(b[1]), y.div_euclid(b[1]));
            let edge = dz.abs() == k || dy.abs() == k;
            let mut dx = -k;
            while dx <= k {
                let x = h[0] + dx;
                let (bx, ix) = (x.rem_euclid(b[0]), x.div_euclid(b[0]));
                let image = [ix as i32, iy as i32, iz as i32];
                // The block's nearest point to p: skip blocks beyond the security radius.
                let lo = DVec3::new(x as f64, y as f64, z as f64) * grid.block_size;
                let gap = (lo - p).max(p - (lo + grid.block_size)).max(DVec3::ZERO);
                if gap.length_squared() <= limit2 {
                    let shift = DVec3::new(ix as f64 * size.x, iy as f64 * size.y, iz as f64 * size.z) - p;
                    let (ids, positions) = grid.block([bx as usize, by as usize, bz as usize]);
                    for (&j, &q) in ids.iter().zip(positions) {
                        if j as usize == me && image == [0, 0, 0] {
                            continue;
                        }
                        let q = q + shift;
                        let d2 = q.length_squared();
                        // A plane that misses the cell's box now would miss it when its turn
                        // came: it never enters the sort (a coincident sample does, to be
                        // named).
                        if d2 <= limit2 {
                            s.gathered += 1;
                            if d2 <= coincident2 || !s.cell.misses(q, 0.5 * d2) {
                                s.ring.push((d2, q, j, image));
                            }
                        }
                    }
                }
                dx += if edge || dx == k || k == 0 { 1 } else { 2 * k };
            }
        }
    }
}

/// Parse a points file: one `x y z` per line (spaces, tabs or commas between the numbers);
/// blank lines and lines starting with `#` are skipped. Errors name the line.
pub fn parse_points(text: &str) -> Result<Vec<DVec3>> {
    let mut out = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> =
            line.split(|c: char| c.is_whitespace() || c == ',').filter(|f| !f.is_empty()).collect();
        if fields.len() != 3 {
            return Err(Error::Input(format!(
                "line {}: expected 3 numbers x y z, found {}",
                n + 1,
                fields.len()
            )));
        }
        let mut p = [0.0; 3];
        for (k, f) in fields.iter().enumerate() {
            p[k] = f
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| Error::Input(format!("line {}: '{f}' is not a finite number", n + 1)))?;
        }
        out.push(DVec3::from(p));
    }
    Ok(out)
}
