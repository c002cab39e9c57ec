//! Wall thickness of a tile: how thin its material gets, for printing and casting.
//!
//! At the centroid of every triangle a ray goes into the solid along the inward normal; the
//! distance to where it leaves the solid (the first other triangle it meets) is the wall
//! thickness there, the shape-diameter measure without a cone. A tile's [`WallThickness`]
//! has the smallest value over its triangles and where it is, and the thickness below which
//! 1 % and 50 % of the surface lie (area-weighted). The smallest value sits at an acute edge
//! more often than not (a rim where a slanted side meets a cap is a wedge: thinner the nearer
//! the edge, so the value follows the size of the triangles there); `p01` is the measure of
//! thin walls and bars that does not depend on the meshing.
//!
//! The rays are traced through a uniform grid of the tile's bounding box (3D DDA), so a tile
//! of `T` triangles costs about `T` times the triangles of a few cells, not `T^2`. Exact for
//! boxes and regular solids (tests), and every sample equals a brute-force trace against
//! every triangle with another intersection method (tests, on lofts and GATs).

use glam::DVec3;
use rayon::prelude::*;
use serde::Serialize;

use crate::error::{Error, Result};
use crate::job::Control;
use crate::tiles::{Assembly, Tile};

/// The wall thickness of one tile.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct WallThickness {
    /// The smallest thickness over the triangles' centroids (domain units).
    pub min: f64,
    /// The centroid where it is smallest.
    pub at: DVec3,
    /// The thickness below which 1 % of the surface (by area) lies: thin walls and bars,
    /// not single acute edges.
    pub p01: f64,
    /// The area-weighted median thickness.
    pub median: f64,
    /// Triangles of positive area whose inward ray left through no triangle (0 for a closed
    /// tile; more means an open mesh, and the statistics cover only the others).
    pub escaped: usize,
}

/// Triangles per grid cell the tracer aims at.
const PER_CELL: f64 = 4.0;

struct Grid {
    lo: DVec3,
    size: DVec3,
    n: [usize; 3],
    cells: Vec<Vec<u32>>,
}

impl Grid {
    fn new(tile: &Tile, lo: DVec3, hi: DVec3) -> Grid {
        // A flat extent along an axis gets one cell there; the cell size comes from logs so
        // that the volume neither overflows nor underflows at extreme coordinates.
        let largest = (hi - lo).max_element();
        let extent = (hi - lo).max(DVec3::splat(largest * 1e-9));
        let cells_wanted = (tile.triangles.len() as f64 / PER_CELL).max(1.0);
        let log_unit = (extent.x.ln() + extent.y.ln() + extent.z.ln() - cells_wanted.ln()) / 3.0;
        let unit = log_unit.exp().max(largest / 256.0);
        let n = [0, 1, 2].map(|a| ((extent[a] / unit).ceil() as usize).clamp(1, 256));
        let size = DVec3::new(extent.x / n[0] as f64, extent.y / n[1] as f64, extent.z / n[2] as f64);
        let mut grid = Grid { lo, size, n, cells: vec![Vec::new(); n[0] * n[1] * n[2]] };
        for (t, tri) in tile.triangles.iter().enumerate() {
            let [a, b, c] = tri.map(|i| tile.vertices[i as usize]);
            let (l, h) = (grid.cell_of(a.min(b).min(c)), grid.cell_of(a.max(b).max(c)));
            for z in l[2]..=h[2] {
                for y in l[1]..=h[1] {
                    for x in l[0]..=h[0] {
                        let k = grid.index([x, y, z]);
                        grid.cells[k].push(t as u32);
                    }
                }
            }
        }
        grid
    }

    fn cell_of(&self, p: DVec3) -> [usize; 3] {
        [0, 1, 2].map(|a| (((p[a] - self.lo[a]) / self.size[a]).floor().max(0.0) as usize).min(self.n[a] - 1))
    }

    fn index(&self, [x, y, z]: [usize; 3]) -> usize {
        (z * self.n[1] + y) * self.n[0] + x
    }
}

/// Distance along `d` from `o` to triangle `[a, b, c]` (Möller-Trumbore), if it is hit at
/// a distance above `t_min`.
fn hit(o: DVec3, d: DVec3, [a, b, c]: [DVec3; 3], t_min: f64) -> Option<f64> {
    let (e1, e2) = (b - a, c - a);
    let p = d.cross(e2);
    let det = e1.dot(p);
    if det.abs() < 1e-300 {
        return None;
    }
    let inv = 1.0 / det;
    let s = o - a;
    let u = s.dot(p) * inv;
    // A ray through an edge or a vertex belongs to both triangles: keep a little slack.
    const SLACK: f64 = 1e-12;
    if !(-SLACK..=1.0 + SLACK).contains(&u) {
        return None;
    }
    let q = s.cross(e1);
    let v = d.dot(q) * inv;
    if v < -SLACK || u + v > 1.0 + SLACK {
        return None;
    }
    let t = e2.dot(q) * inv;
    (t > t_min).then_some(t)
}

/// The distance the inward ray from the centroid of triangle `from` travels inside `tile`.
fn trace(tile: &Tile, grid: &Grid, from: usize, origin: DVec3, dir: DVec3, t_min: f64) -> Option<f64> {
    // 3D DDA (Amanatides & Woo) from the origin's cell.
    let mut cell = grid.cell_of(origin);
    let mut step = [0i64; 3];
    let mut t_max = [f64::INFINITY; 3];
    let mut t_delta = [f64::INFINITY; 3];
    for a in 0..3 {
        if dir[a] > 0.0 {
            step[a] = 1;
            let edge = grid.lo[a] + (cell[a] + 1) as f64 * grid.size[a];
            t_max[a] = (edge - origin[a]) / dir[a];
            t_delta[a] = grid.size[a] / dir[a];
        } else if dir[a] < 0.0 {
            step[a] = -1;
            let edge = grid.lo[a] + cell[a] as f64 * grid.size[a];
            t_max[a] = (edge - origin[a]) / dir[a];
            t_delta[a] = -grid.size[a] / dir[a];
        }
    }
    let mut best = f64::INFINITY;
    loop {
        for &t in &grid.cells[grid.index(cell)] {
            if t as usize == from {
                continue;
            }
            let tri = tile.triangles[t as usize].map(|i| tile.vertices[i as usize]);
            if let Some(d) = hit(origin, dir, tri, t_min) {
                best = best.min(d);
            }
        }
        // The next cell boundary along the ray.
        let a = (0..3).min_by(|&i, &j| t_max[i].total_cmp(&t_max[j])).expect("three axes");
        if best <= t_max[a] || !t_max[a].is_finite() {
            break;
        }
        let next = cell[a] as i64 + step[a];
        if next < 0 || next >= grid.n[a] as i64 {
            break;
        }
        cell[a] = next as usize;
        t_max[a] += t_delta[a];
    }
    best.is_finite().then_some(best)
}

/// The thickness at the centroid of every triangle of positive area: `(triangle, thickness,
/// area, centroid)` in triangle order, `thickness` `None` where the inward ray left through
/// no triangle (an open mesh).
#[allow(clippy::type_complexity)]
pub fn samples(tile: &Tile) -> Result<Vec<(usize, Option<f64>, f64, DVec3)>> {
    let (lo, hi) = tile.bounds();
    let diagonal = (hi - lo).length();
    if !(lo.is_finite() && hi.is_finite() && diagonal.is_finite()) {
        return Err(Error::Input(
            "wall thickness: the tile has vertices that are not finite (or too far)".into(),
        ));
    }
    if tile.triangles.is_empty() || diagonal <= 0.0 {
        return Err(Error::Input("wall thickness: the tile has no triangles of positive area".into()));
    }
    let grid = Grid::new(tile, lo, hi);
    let t_min = 1e-9 * diagonal;
    Ok(tile
        .triangles
        .iter()
        .enumerate()
        .filter_map(|(t, tri)| {
            let [a, b, c] = tri.map(|i| tile.vertices[i as usize]);
            let cross = (b - a).cross(c - a);
            let area2 = cross.length();
            if area2.is_nan() || area2 <= 1e-24 * diagonal * diagonal {
                return None;
            }
            let centroid = (a + b + c) / 3.0;
            let inward = -cross / area2;
            Some((t, trace(tile, &grid, t, centroid, inward, t_min), 0.5 * area2, centroid))
        })
        .collect())
}

/// The wall thickness of `tile` (a closed, outward mesh). Errors: [`Error::Input`] for a tile
/// without a triangle of positive area or with coordinates that are not finite, or one that
/// no inward ray leaves (not closed); rays that escape an open mesh are counted
/// ([`WallThickness::escaped`]).
pub fn wall_thickness(tile: &Tile) -> Result<WallThickness> {
    let all = samples(tile)?;
    let escaped = all.iter().filter(|s| s.1.is_none()).count();
    let mut samples: Vec<(f64, f64, DVec3)> =
        all.into_iter().filter_map(|(_, d, a, c)| d.map(|d| (d, a, c))).collect();
    // By thickness, then position: the same order (and `at`) whatever the triangle order.
    samples.sort_by(|x, y| {
        x.0.total_cmp(&y.0)
            .then(x.2.to_array().partial_cmp(&y.2.to_array()).unwrap_or(std::cmp::Ordering::Equal))
    });
    let &(min, _, at) = samples.first().ok_or_else(|| {
        Error::Input("wall thickness: no inward ray leaves the tile (is it closed?)".into())
    })?;
    let area: f64 = samples.iter().map(|s| s.1).sum();
    let quantile = |q: f64| {
        let mut acc = 0.0;
        for s in &samples {
            acc += s.1;
            if acc >= q * area {
                return s.0;
            }
        }
        samples.last().map_or(min, |s| s.0)
    };
    Ok(WallThickness { min, at, p01: quantile(0.01), median: quantile(0.5), escaped })
}

/// The wall thickness of every tile of the domain of `assembly`, in tile order (placed
/// copies are congruent), in parallel; the result does not depend on the thread count.
pub fn assembly_wall_thickness(assembly: &Assembly, control: Control) -> Result<Vec<WallThickness>> {
    control.checkpoint(0.0)?;
    let done = std::sync::atomic::AtomicUsize::new(0);
    let n = assembly.tiles.len().max(1) as f64;
    // Collected per tile, then in tile order: the first error is the first tile's, whatever
    // the scheduling.
    let results: Vec<Result<WallThickness>> = assembly
        .tiles
        .par_iter()
        .enumerate()
        .map(|(i, t)| {
            control.checkpoint(done.load(std::sync::atomic::Ordering::Relaxed) as f64 / n)?;
            let r = wall_thickness(t).map_err(|e| match e {
                Error::Input(reason) => Error::Input(format!("tile {i}: {reason}")),
                other => other,
            });
            done.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            r
        })
        .collect();
    let result = results.into_iter().collect::<Result<Vec<_>>>()?;
    control.checkpoint(1.0)?;
    Ok(result)
}
