//! Curved shells: a flat assembly (its grid of domains, `W x H x T` each) mapped onto a
//! shell around a base surface, `z` along the outward normal, centred on the surface.
//!
//! The map is smooth, so a flat face maps to a curved one: [`map_assembly`] refines the flat
//! tiles ([`refine`]) until every point of a mapped triangle is within the tolerance of the
//! mapped flat triangle, the same refinement on both sides of every interface (tiles stay
//! conforming and closed: every mapped point is computed once and shared), and maps the
//! vertices. A full turn of a cylinder or torus joins the grid to itself across the seam by
//! periodicity. Rows that the shell repeats (around a cylinder, a dome, a torus) are refined
//! identically, so their tiles are congruent by construction and exporters instance them.

mod map;
mod refine;
mod surface;

use std::sync::OnceLock;

use rustc_hash::FxHashMap as HashMap;

use glam::DVec3;
use serde::Serialize;

use crate::error::{Error, Result};
use crate::geom::Weld;
use crate::job::Control;
use crate::tiles::scene::{plan_tiles, Placed, Scene};
use crate::tiles::{
    Assembly, Instance, Neighbor, RigidMap, ShapeClass, ShapeClasses, Tile, CONGRUENCE_TOLERANCE,
    MAX_TRIANGLES,
};
pub use map::{Shell, ShellKind, ShellMap, MAX_SEAM_STRETCH};
pub use surface::{UvSurface, MIN_UV_COVERAGE};

use refine::{Inst, Refiner};

/// Distance, relative to the domain's diagonal, within which flat vertices of the placed
/// tiles are one point (conforming tiles share theirs up to rounding).
const WELD: f64 = 1e-9;

/// A flat assembly mapped onto a shell: one mesh per placed tile.
#[derive(Clone, Debug)]
pub struct ShellAssembly {
    /// The shell as asked for.
    pub shell: Shell,
    /// The shell resolved against the grid.
    pub map: ShellMap,
    /// Repetitions `[nx, ny]` of the flat domain.
    pub grid: [usize; 2],
    /// Tiles per flat domain.
    pub tiles_per_domain: usize,
    /// The placed tiles, in [`Assembly::instances`] order.
    pub instances: Vec<Instance>,
    /// Their names ([`Assembly::instance_name`]).
    pub names: Vec<String>,
    /// Their mapped meshes; each triangle keeps the neighbour tag of the flat face it
    /// refines (a neighbour across a closed seam is at the cell `mod nx` or `mod ny`).
    pub tiles: Vec<Tile>,
    /// The crease angle of the mapped tiles' outlines: the flat assembly's
    /// ([`Assembly::outline_crease`]).
    pub outline_crease: Option<f64>,
    /// The congruence classes of `tiles`, found on first use (the report and the scene share
    /// them).
    shapes: OnceLock<ShapeClasses>,
}

impl ShellAssembly {
    /// Total volume of the mapped tiles.
    pub fn volume(&self) -> f64 {
        self.tiles.iter().map(Tile::volume).sum()
    }

    /// Triangles of all mapped tiles.
    pub fn triangle_count(&self) -> u64 {
        self.tiles.iter().map(|t| t.triangles.len() as u64).sum()
    }

    /// The named meshes, for the exporters.
    pub fn placed_tiles(&self) -> Vec<(String, Tile)> {
        self.names.iter().cloned().zip(self.tiles.iter().cloned()).collect()
    }

    /// The placed tile across `neighbor` from tile `index` (its index in [`Self::tiles`]),
    /// `None` past the outline of the grid (a closed seam has none).
    pub fn partner(&self, index: usize, neighbor: Neighbor) -> Option<usize> {
        let Neighbor::Tile { id, offset } = neighbor else { return None };
        if offset[2] != 0 || id >= self.tiles_per_domain {
            return None;
        }
        let cell = self.instances[index].cell;
        let mut at = [0usize; 2];
        for a in 0..2 {
            let n = self.grid[a] as i64;
            let mut g = cell[a] as i64 + i64::from(offset[a]);
            if self.map.closed[a] {
                g = g.rem_euclid(n);
            }
            if !(0..n).contains(&g) {
                return None;
            }
            at[a] = g as usize;
        }
        Some((at[1] * self.grid[0] + at[0]) * self.tiles_per_domain + id)
    }

    /// The placement plan of the stage and the hosts: the congruence classes of the mapped
    /// tiles as prototypes (a prototype's `tile` is the index of a mapped tile here; a
    /// placement's `tile` is its tile in the domain, as for a flat assembly), every
    /// mapped tile placed by the rigid motion from its class's prototype. Rows the shell
    /// repeats share one prototype.
    pub fn scene(&self) -> Result<Scene> {
        let placed: Vec<Placed> = self
            .names
            .iter()
            .zip(&self.instances)
            .enumerate()
            .map(|(k, (name, i))| Placed {
                name: name.clone(),
                mesh: k,
                tile: i.tile,
                cell: i.cell,
                translation: DVec3::ZERO,
            })
            .collect();
        let size = self
            .tiles
            .iter()
            .map(Tile::bounds)
            .fold(0.0_f64, |m, (lo, hi)| m.max(hi.abs().max(lo.abs()).length()));
        plan_tiles(&self.tiles, &placed, self.shape_classes(), size, self.outline_crease)
    }

    /// The distance within which [`ShellAssembly::shape_classes`] matches vertices:
    /// [`CONGRUENCE_TOLERANCE`] times the diagonal of the mapped tiles' bounds.
    pub fn congruence_tolerance(&self) -> f64 {
        let (lo, hi) = self
            .tiles
            .iter()
            .map(Tile::bounds)
            .fold((DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)), |(a, b), (l, h)| {
                (a.min(l), b.max(h))
            });
        CONGRUENCE_TOLERANCE * (hi - lo).length()
    }

    /// Congruence classes of the mapped tiles (mirror images included), within
    /// [`CONGRUENCE_TOLERANCE`] of the shell's size; found once.
    ///
    /// Rows the shell repeats are congruent by construction: the tiles of a cell `k` periods
    /// along an axis the shell repeats by ([`ShellMap::invariant`]) refine by the same
    /// patterns as the cell at 0 and map through [`ShellMap::period_motion`] of them. So only
    /// the tiles of the cells at 0 along those axes are compared
    /// ([`crate::tiles::congruence_classes`]); every other tile joins its representative's
    /// class, its map the representative's followed by the period motion. Prototypes,
    /// class order and member order are those the comparison of every tile would give.
    pub fn shape_classes(&self) -> &ShapeClasses {
        self.shapes.get_or_init(|| {
            let tolerance = self.congruence_tolerance();
            let reps: Vec<usize> = (0..self.tiles.len()).filter(|&k| self.representative(k) == k).collect();
            if reps.len() == self.tiles.len() {
                return crate::tiles::congruence_classes(&self.tiles, tolerance, true);
            }
            let rep_tiles: Vec<Tile> = reps.iter().map(|&k| self.tiles[k].clone()).collect();
            let found = crate::tiles::congruence_classes(&rep_tiles, tolerance, true);
            // Per representative (by its index among `reps`): its map from its prototype.
            let mut rep_map = vec![RigidMap::IDENTITY; reps.len()];
            for class in &found.classes {
                for &(m, map) in &class.members {
                    rep_map[m] = map;
                }
            }
            let mut position = vec![usize::MAX; self.tiles.len()];
            for (j, &k) in reps.iter().enumerate() {
                position[k] = j;
            }
            let mut classes: Vec<ShapeClass> = found
                .classes
                .iter()
                .map(|c| ShapeClass { prototype: reps[c.prototype], members: Vec::new() })
                .collect();
            let mut class_of = Vec::with_capacity(self.tiles.len());
            for (k, inst) in self.instances.iter().enumerate() {
                let at = representative_cell(self.map.invariant, inst.cell);
                let j = position[placed_index(self.grid, self.tiles_per_domain, at, inst.tile)];
                let mut map = rep_map[j];
                for (a, (&cell, &from)) in inst.cell.iter().zip(&at).enumerate() {
                    let shift = cell as i64 - from as i64;
                    if shift == 0 {
                        continue;
                    }
                    if let Some(motion) = self.map.period_motion(a, shift) {
                        map = RigidMap {
                            rotation: motion.rotation * map.rotation,
                            translation: motion.rotation * map.translation + motion.translation,
                        };
                    }
                }
                let class = found.class_of[j];
                classes[class].members.push((k, map));
                class_of.push(class);
            }
            ShapeClasses { class_of, classes }
        })
    }

    /// The index of tile `k`'s representative: the tile of the same domain tile in the cell
    /// at 0 along the axes the shell repeats by. [`map_assembly`] gives both the same
    /// triangles; the vertices differ by the period motion between their cells. Panics
    /// when `k` is past the tiles, as indexing [`Self::tiles`] does.
    pub fn representative(&self, k: usize) -> usize {
        let inst = &self.instances[k];
        let at = representative_cell(self.map.invariant, inst.cell);
        placed_index(self.grid, self.tiles_per_domain, at, inst.tile)
    }

    /// This shell with other meshes for its tiles and their congruence classes (the tiles
    /// shrunk and their printed shapes, [`crate::tiles::clearance::shrink_classes`]).
    pub(crate) fn with_tiles(&self, tiles: Vec<Tile>, shapes: ShapeClasses) -> ShellAssembly {
        ShellAssembly { tiles, shapes: OnceLock::from(shapes), ..self.clone() }
    }
}

/// The checks of a shell's mapped tiles, for the validation report.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ShellReport {
    /// The spec ([`Shell`]'s text form, readable back).
    pub spec: String,
    /// Every mapped tile closed, 2-manifold, outward, one piece.
    pub valid: bool,
    /// The meshes' tolerance.
    pub tolerance: f64,
    /// Per grid axis x, y: whether the grid closes on itself across a seam.
    pub closed: [bool; 2],
    /// Mapped tiles.
    pub tiles: usize,
    /// Their triangles together.
    pub triangles: u64,
    /// Their volumes together.
    pub volume: f64,
    /// Congruence classes of the mapped tiles (what USD and the hosts instance).
    pub unique_shapes: usize,
    /// Names of the tiles that fail a check (empty when valid).
    pub broken: Vec<String>,
}

impl ShellReport {
    /// The report as pretty-printed JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a shell report has string keys and finite or null numbers")
    }

    /// One line for a terminal.
    pub fn summary(&self) -> String {
        let seams = match self.closed {
            [true, true] => ", closed in x and y",
            [true, false] => ", closed in x",
            [false, true] => ", closed in y",
            _ => "",
        };
        format!(
            "shell {}: {}{}: {} tiles, {} triangles, {} unique shapes, volume {:.6}, tolerance {:.3e}{seams}",
            self.spec,
            if self.valid { "valid" } else { "INVALID" },
            if self.broken.is_empty() {
                String::new()
            } else {
                format!(" ({} broken tiles)", self.broken.len())
            },
            self.tiles,
            self.triangles,
            self.unique_shapes,
            self.volume,
            self.tolerance,
        )
    }
}

impl ShellAssembly {
    /// Check every mapped tile and count the unique shapes.
    pub fn report(&self) -> ShellReport {
        use rayon::prelude::*;
        // Topology (closed, manifold, one piece) is checked once per representative and for
        // any tile whose triangles are not its representative's ([`map_assembly`] gives them
        // the same); every tile's own volume says whether it points outward.
        let solid = |k: usize| {
            let c = self.tiles[k].check();
            c.closed && c.manifold && c.components == 1
        };
        let reps: Vec<bool> = (0..self.tiles.len())
            .into_par_iter()
            .map(|k| if self.representative(k) == k { solid(k) } else { false })
            .collect();
        let volumes: Vec<f64> = self.tiles.par_iter().map(Tile::volume).collect();
        let broken: Vec<String> = (0..self.tiles.len())
            .into_par_iter()
            .filter(|&k| {
                let r = self.representative(k);
                let topology = if r == k {
                    reps[k]
                } else if self.tiles[k].triangles == self.tiles[r].triangles {
                    reps[r]
                } else {
                    solid(k)
                };
                !(topology && volumes[k] > 0.0)
            })
            .map(|k| self.names[k].clone())
            .collect();
        ShellReport {
            spec: self.shell.to_string(),
            valid: broken.is_empty() && !self.tiles.is_empty(),
            tolerance: self.map.tolerance,
            closed: self.map.closed,
            tiles: self.tiles.len(),
            triangles: self.triangle_count(),
            volume: volumes.iter().sum(),
            unique_shapes: self.shape_classes().classes.len(),
            broken,
        }
    }
}

/// The cell of `cell`'s representative: moved to 0 along the axes the shell repeats by.
fn representative_cell(invariant: [bool; 2], cell: [usize; 2]) -> [usize; 2] {
    [0, 1].map(|a| if invariant[a] { 0 } else { cell[a] })
}

/// The index of a placed tile in [`Assembly::instances`] order.
fn placed_index(grid: [usize; 2], tiles_per_domain: usize, cell: [usize; 2], tile: usize) -> usize {
    (cell[1] * grid[0] + cell[0]) * tiles_per_domain + tile
}

/// A triangle up to the periods the shell repeats by: its corners' canonical points in
/// sorted order and the offsets of the second and third from the first.
type TriKey = ([u32; 3], [[i32; 2]; 2]);

/// The class of triangle `t`, the offset of its first sorted corner, and whether sorting
/// reversed its orientation.
fn tri_key(t: [Inst; 3]) -> (TriKey, [i32; 2], bool) {
    let mut order = [0usize, 1, 2];
    order.sort_by(|&i, &j| (t[i].0, t[i].1).cmp(&(t[j].0, t[j].1)));
    // An odd permutation of the corners reverses the orientation.
    let flipped = matches!(order, [0, 2, 1] | [2, 1, 0] | [1, 0, 2]);
    let [a, b, c] = order.map(|i| t[i]);
    let rel = |p: Inst| [p.1[0] - a.1[0], p.1[1] - a.1[1]];
    (([a.0, b.0, c.0], [rel(b), rel(c)]), a.1, flipped)
}

fn budget_error(shell: &Shell, grid: [usize; 2], requested: u64) -> Error {
    Error::Budget {
        what: format!("triangles of the {} shell over grid {}x{}", shell.kind.name(), grid[0], grid[1]),
        requested,
        limit: MAX_TRIANGLES,
    }
}

/// Map every placed tile of `assembly` onto `shell` (see the module documentation).
///
/// Errors: [`Error::Shell`] from [`ShellMap::new`]; [`Error::Budget`] when the refined
/// meshes would pass [`MAX_TRIANGLES`]; [`Error::Cancelled`].
pub fn map_assembly(assembly: &Assembly, shell: &Shell, control: Control) -> Result<ShellAssembly> {
    if assembly.tiles.is_empty() {
        return Err(Error::NoTiles);
    }
    let domain = assembly.domain.size;
    let map = ShellMap::new(shell, domain, assembly.grid)?;
    let instances = assembly.instances();
    // Estimate the refined size first: a triangle whose edges keep the chord error `tol`
    // under curvature `k` has edges about sqrt(8 tol / k) long.
    let cells = (assembly.grid[0] * assembly.grid[1]) as f64;
    let area: f64 = assembly.tiles.iter().map(Tile::area).sum::<f64>() * cells;
    let curvature = 1.0 / (map.min_radius - 0.5 * map.thickness());
    let edge = (8.0 * map.tolerance / curvature).sqrt();
    let estimate = area / (0.433 * edge * edge) + assembly.triangle_count() as f64 * cells;
    if estimate > MAX_TRIANGLES as f64 {
        return Err(Error::Budget {
            what: format!(
                "estimated triangles of the {} shell over grid {}x{} at tolerance {:e}",
                shell.kind.name(),
                assembly.grid[0],
                assembly.grid[1],
                map.tolerance
            ),
            requested: estimate.min(u64::MAX as f64) as u64,
            limit: MAX_TRIANGLES,
        });
    }
    let ident = map.identification();
    let weld_box = DVec3::new(
        if ident[0] > 0.0 { ident[0] } else { map.extent.x },
        if ident[1] > 0.0 { ident[1] } else { map.extent.y },
        domain.z,
    );
    let mut weld = Weld::new(weld_box, [ident[0] > 0.0, ident[1] > 0.0, false], WELD * domain.length());
    // A placed tile's cell moved to 0 along the axes the shell repeats by: the weld there is
    // periodic by one domain, so a tile of another cell has its representative's points, each
    // moved by the whole periods between the cells, and its representative's triangles (a
    // shift of every corner keeps their sorted order), each anchored that many periods on.
    // Only representatives are welded and keyed.
    let representative = |cell: [usize; 2]| representative_cell(map.invariant, cell);
    let index_of =
        |cell: [usize; 2], tile: usize| placed_index(assembly.grid, assembly.tiles.len(), cell, tile);
    let placed: Vec<Vec<Inst>> = instances
        .iter()
        .map(|inst| {
            if representative(inst.cell) != inst.cell {
                return Vec::new();
            }
            assembly.tiles[inst.tile]
                .vertices
                .iter()
                .map(|&v| {
                    let (g, k) = weld.key(v + inst.translation);
                    (g, [k[0], k[1]])
                })
                .collect()
        })
        .collect();
    let mut refiner = Refiner::new(&map, std::mem::take(&mut weld.positions));
    // Phase 1 (in order, one refinement per triangle class): the sub-triangles of every
    // distinct placed triangle up to the periods the shell repeats by, in the canonical
    // orientation of its sorted corners, corners relative to the first.
    let mut patterns: Vec<Vec<[Inst; 3]>> = Vec::new();
    let mut class_of: HashMap<TriKey, u32> = HashMap::default();
    // Per placed tile and triangle: (pattern, offset of its first sorted corner, flipped).
    let mut placed_tris: Vec<Vec<(u32, [i32; 2], bool)>> = Vec::with_capacity(instances.len());
    // Per placed tile: its mapped triangles (a representative's, for the others).
    let mut placed_count: Vec<u64> = Vec::with_capacity(instances.len());
    // Triangles of the mapped tiles so far: every class refines within what is left, so a
    // refinement past the budget stops early (memory and time bounded by the budget).
    let mut so_far: u64 = 0;
    let mut pieces: Vec<[Inst; 3]> = Vec::new();
    for (n, inst) in instances.iter().enumerate() {
        control.checkpoint(0.5 * n as f64 / instances.len() as f64)?;
        let at = representative(inst.cell);
        if at != inst.cell {
            so_far += placed_count[index_of(at, inst.tile)];
            if so_far > MAX_TRIANGLES {
                return Err(budget_error(shell, assembly.grid, so_far));
            }
            placed_tris.push(Vec::new());
            placed_count.push(0);
            continue;
        }
        let flat = &assembly.tiles[inst.tile];
        let mut own = Vec::with_capacity(flat.triangles.len());
        for t in &flat.triangles {
            let corners = t.map(|i| placed[n][i as usize]);
            let (key, anchor, flipped) = tri_key(corners);
            let class = match class_of.get(&key) {
                Some(&c) => c,
                None => {
                    pieces.clear();
                    let canonical = [(key.0[0], [0, 0]), (key.0[1], key.1[0]), (key.0[2], key.1[1])];
                    let budget = (MAX_TRIANGLES - so_far) as usize;
                    if !refiner.refine(canonical, &mut pieces, budget) {
                        return Err(budget_error(shell, assembly.grid, so_far + pieces.len() as u64));
                    }
                    let c = patterns.len() as u32;
                    patterns.push(pieces.clone());
                    class_of.insert(key, c);
                    c
                }
            };
            so_far += patterns[class as usize].len() as u64;
            if so_far > MAX_TRIANGLES {
                return Err(budget_error(shell, assembly.grid, so_far));
            }
            own.push((class, anchor, flipped));
        }
        placed_count.push(own.iter().map(|&(class, _, _)| patterns[class as usize].len() as u64).sum());
        placed_tris.push(own);
    }
    // Phase 2 (per tile, in parallel): instantiate the patterns. A mapped point is a pure
    // function of its placed identity (a closed seam wraps its periods), so every tile holding
    // it computes the same coordinates and the tiles stay conforming.
    let turn = [0, 1].map(|a| if map.invariant[a] { assembly.grid[a] as i32 } else { 1 });
    let wrap = |(id, k): Inst| -> Inst {
        let mut k = k;
        for a in 0..2 {
            if map.closed[a] {
                k[a] = k[a].rem_euclid(turn[a]);
            }
        }
        (id, k)
    };
    let refiner = &refiner;
    let map_ref = &map;
    let tiles: Vec<Tile> = {
        use rayon::prelude::*;
        // A representative's triangles and, per vertex, the placed identity it maps (before
        // wrapping): a tile of another cell shifts every identity by the same periods, which
        // keeps which of them wrap together, so it has the same triangles.
        let shapes: Vec<Option<(Tile, Vec<Inst>)>> = placed_tris
            .par_iter()
            .zip(&instances)
            .map(|(own, inst)| {
                if representative(inst.cell) != inst.cell {
                    return None;
                }
                let flat = &assembly.tiles[inst.tile];
                let mut out = Tile::default();
                let mut keys = Vec::new();
                let mut local: HashMap<Inst, u32> = HashMap::default();
                for (&(class, anchor, flipped), &neighbor) in own.iter().zip(&flat.neighbors) {
                    for piece in &patterns[class as usize] {
                        let mut tri = piece.map(|(id, k)| {
                            let key = (id, [k[0] + anchor[0], k[1] + anchor[1]]);
                            *local.entry(wrap(key)).or_insert_with(|| {
                                keys.push(key);
                                (keys.len() - 1) as u32
                            })
                        });
                        if flipped {
                            tri.swap(1, 2);
                        }
                        out.triangles.push(tri);
                        out.neighbors.push(neighbor);
                    }
                }
                Some((out, keys))
            })
            .collect();
        instances
            .par_iter()
            .map(|inst| {
                let at = representative(inst.cell);
                let shift = [0, 1].map(|a| (inst.cell[a] - at[a]) as i32);
                let Some((shape, keys)) = &shapes[index_of(at, inst.tile)] else {
                    unreachable!("a representative has its own cell")
                };
                let vertices = keys
                    .iter()
                    .map(|&(id, k)| {
                        map_ref.point(refiner.position(wrap((id, [k[0] + shift[0], k[1] + shift[1]]))))
                    })
                    .collect();
                Tile { vertices, triangles: shape.triangles.clone(), neighbors: shape.neighbors.clone() }
            })
            .collect()
    };
    control.report(1.0);
    let names = instances.iter().map(|i| assembly.instance_name(i)).collect();
    Ok(ShellAssembly {
        shell: shell.clone(),
        map,
        grid: assembly.grid,
        tiles_per_domain: assembly.tiles.len(),
        instances,
        names,
        tiles,
        outline_crease: assembly.outline_crease(),
        shapes: OnceLock::new(),
    })
}
