//! Assemblies: the tiles of one fundamental domain repeated `nx x ny` times, with the
//! congruence classes that let exporters instance one prototype per unique shape.

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::input::Domain;
use crate::tiles::congruence::{self, ShapeClasses};
use crate::tiles::{Tile, CREASE_DEGREES};

/// Most placed tiles an assembly may have (`nx * ny * tiles`): the memory budget of a grid.
pub const MAX_INSTANCES: u64 = 1_000_000;

/// Most triangles all placed tiles of an assembly may have together (memory budget).
pub const MAX_TRIANGLES: u64 = 50_000_000;

/// Distance, relative to the domain diagonal, within which congruent tiles' vertices must
/// coincide: far above the rounding of unwrapped coordinates, far below any feature size.
pub const CONGRUENCE_TOLERANCE: f64 = 1e-7;

/// A height where the Delaunay structure changes: four or more sites are co-circular, and
/// one Voronoi vertex of valence `valence` appears in the layer (thesis 3.2.3.2).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TopologyEvent {
    /// Height of the event layer.
    pub z: f64,
    /// Valence of the Voronoi vertex there (the number of co-circular sites).
    pub valence: usize,
    /// The co-circular sites.
    pub sites: Vec<usize>,
}

/// Reject a grid with a zero count ([`Error::Input`]); the budget is checked by
/// [`Assembly::set_grid`] once the tiles exist. Front ends call it before a long build.
pub fn check_grid([nx, ny]: [usize; 2]) -> Result<()> {
    if nx == 0 || ny == 0 {
        return Err(Error::Input(format!("grid {nx}x{ny}: both counts must be at least 1")));
    }
    Ok(())
}

/// The tiles of one domain and how often the domain repeats.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Assembly {
    /// The fundamental domain.
    pub domain: Domain,
    /// The tiles of one domain, tile `i` grown from site `i`.
    pub tiles: Vec<Tile>,
    /// Repetitions `[nx, ny]` of the domain (at least `[1, 1]`).
    pub grid: [usize; 2],
    /// Topology events of the domain, by increasing height.
    pub events: Vec<TopologyEvent>,
    /// Heights of the layers the tiles were built from, events included.
    pub layers: Vec<f64>,
}

/// One placed tile of an assembly.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Instance {
    /// Index of the tile in the domain.
    pub tile: usize,
    /// Grid cell `[gx, gy]`.
    pub cell: [usize; 2],
    /// Translation of that grid cell.
    pub translation: DVec3,
}

impl Assembly {
    /// The crease angle of the tiles' outlines ([`Tile::feature_edges`]): none for a loft
    /// (it has layers), whose twisted faces are smooth surfaces, [`CREASE_DEGREES`] for
    /// polyhedral tiles, whose faces towards one neighbour can fold.
    pub fn outline_crease(&self) -> Option<f64> {
        self.layers.is_empty().then_some(CREASE_DEGREES)
    }

    /// Every placed tile, cell by cell (x fastest), tile by tile within a cell.
    pub fn instances(&self) -> Vec<Instance> {
        let mut out = Vec::with_capacity(self.grid[0] * self.grid[1] * self.tiles.len());
        for gy in 0..self.grid[1] {
            for gx in 0..self.grid[0] {
                let translation =
                    DVec3::new(gx as f64 * self.domain.width(), gy as f64 * self.domain.height(), 0.0);
                for tile in 0..self.tiles.len() {
                    out.push(Instance { tile, cell: [gx, gy], translation });
                }
            }
        }
        out
    }

    /// Whether the assembly repeats the domain at all (names then carry the cell).
    pub fn is_grid(&self) -> bool {
        self.grid != [1, 1]
    }

    /// The export name of an instance: `tile_<i>` for one domain, `tile_<i>_<gx>_<gy>` in a grid.
    pub fn instance_name(&self, instance: &Instance) -> String {
        if self.is_grid() {
            format!("tile_{}_{}_{}", instance.tile, instance.cell[0], instance.cell[1])
        } else {
            format!("tile_{}", instance.tile)
        }
    }

    /// The placed tile meshes with their names, in [`Assembly::instances`] order.
    pub fn placed_tiles(&self) -> Vec<(String, Tile)> {
        self.instances()
            .iter()
            .map(|inst| (self.instance_name(inst), self.tiles[inst.tile].translated(inst.translation)))
            .collect()
    }

    /// Total volume of the assembly's tiles.
    pub fn volume(&self) -> f64 {
        let per_domain: f64 = self.tiles.iter().map(Tile::volume).sum();
        per_domain * (self.grid[0] * self.grid[1]) as f64
    }

    /// Triangles of the tiles of one domain together.
    pub fn triangle_count(&self) -> u64 {
        self.tiles.iter().map(|t| t.triangles.len() as u64).sum()
    }

    /// Repeat the domain `nx x ny` times, within the memory budget ([`MAX_INSTANCES`] placed
    /// tiles, [`MAX_TRIANGLES`] triangles); the grid is unchanged on error.
    pub fn set_grid(&mut self, nx: usize, ny: usize) -> Result<()> {
        check_grid([nx, ny])?;
        let cells = (nx as u64).saturating_mul(ny as u64);
        let instances = cells.saturating_mul(self.tiles.len() as u64);
        if instances > MAX_INSTANCES {
            return Err(Error::Budget {
                what: format!("placed tiles of grid {nx}x{ny} ({} tiles per domain)", self.tiles.len()),
                requested: instances,
                limit: MAX_INSTANCES,
            });
        }
        let triangles = cells.saturating_mul(self.triangle_count());
        if triangles > MAX_TRIANGLES {
            return Err(Error::Budget {
                what: format!("triangles of grid {nx}x{ny} ({} per domain)", self.triangle_count()),
                requested: triangles,
                limit: MAX_TRIANGLES,
            });
        }
        self.grid = [nx, ny];
        Ok(())
    }

    /// Congruence classes of the tiles (mirror images included), with vertices matched within
    /// [`CONGRUENCE_TOLERANCE`] times the domain diagonal.
    pub fn shape_classes(&self) -> ShapeClasses {
        congruence::shape_classes(&self.tiles, CONGRUENCE_TOLERANCE * self.domain.size.length(), true)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::export::fixtures::unit_cube;

    fn cubes(n: usize) -> Assembly {
        Assembly {
            domain: Domain::new(1.0, 1.0, 1.0).expect("unit domain"),
            tiles: vec![unit_cube(); n],
            grid: [1, 1],
            events: Vec::new(),
            layers: vec![0.0, 1.0],
        }
    }

    #[test]
    fn grid_places_every_tile_in_every_cell() {
        let mut assembly = cubes(2);
        assembly.set_grid(3, 2).expect("small grid");
        let placed = assembly.placed_tiles();
        assert_eq!(placed.len(), 12);
        assert_eq!(placed[0].0, "tile_0_0_0");
        assert_eq!(placed[11].0, "tile_1_2_1");
        assert!((assembly.volume() - 12.0).abs() < 1e-12);
    }

    #[test]
    fn empty_and_oversized_grids_are_errors_that_keep_the_grid() {
        let mut assembly = cubes(4);
        assert!(matches!(assembly.set_grid(0, 3), Err(Error::Input(m)) if m.contains("0x3")));
        match assembly.set_grid(5000, 5000) {
            Err(Error::Budget { what, requested, limit }) => {
                assert!(what.contains("5000x5000"), "{what}");
                assert_eq!((requested, limit), (100_000_000, MAX_INSTANCES));
            }
            other => panic!("expected a budget error, got {other:?}"),
        }
        assert!(matches!(assembly.set_grid(usize::MAX, usize::MAX), Err(Error::Budget { .. })));
        assert_eq!(assembly.grid, [1, 1]);
    }

    #[test]
    fn triangle_budget_applies_when_instances_fit() {
        let mut assembly = cubes(1);
        let cube = unit_cube();
        assembly.tiles[0].triangles = cube.triangles.repeat(10);
        let per_tile = assembly.triangle_count();
        let cells = MAX_TRIANGLES / per_tile + 1;
        let side = (cells as f64).sqrt().ceil() as usize;
        assert!((side * side) as u64 <= MAX_INSTANCES);
        match assembly.set_grid(side, side) {
            Err(Error::Budget { what, .. }) => assert!(what.starts_with("triangles"), "{what}"),
            other => panic!("expected a triangle budget error, got {other:?}"),
        }
    }
}
