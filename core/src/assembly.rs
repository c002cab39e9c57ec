//! Assemblies: the tiles of one fundamental domain repeated `nx x ny` times, with the
//! congruence classes that let exporters instance one prototype per unique shape.

use glam::{DMat3, DVec3};
use serde::{Deserialize, Serialize};

use crate::domain::Domain;
use crate::mesh::Tile;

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

/// A rigid motion `q = rotation * p + translation`; `rotation` is orthogonal, with
/// determinant -1 when the map is a mirror image.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RigidMap {
    /// Orthogonal 3x3 matrix.
    pub rotation: DMat3,
    /// Translation applied after the rotation.
    pub translation: DVec3,
}

impl RigidMap {
    /// The identity map.
    pub const IDENTITY: RigidMap = RigidMap { rotation: DMat3::IDENTITY, translation: DVec3::ZERO };

    /// Apply to a point.
    pub fn apply(&self, p: DVec3) -> DVec3 {
        self.rotation * p + self.translation
    }

    /// Whether the map reverses orientation (a mirror image).
    pub fn is_mirror(&self) -> bool {
        self.rotation.determinant() < 0.0
    }
}

/// One congruence class of tiles.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ShapeClass {
    /// Index of the tile whose mesh is the prototype.
    pub prototype: usize,
    /// Every member tile (the prototype included, with the identity) and the map that
    /// takes the prototype's vertices onto it.
    pub members: Vec<(usize, RigidMap)>,
}

/// Tiles grouped by congruence.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ShapeClasses {
    /// For each tile, the index of its class in `classes`.
    pub class_of: Vec<usize>,
    /// The classes, ordered by their prototype's index.
    pub classes: Vec<ShapeClass>,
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
}
