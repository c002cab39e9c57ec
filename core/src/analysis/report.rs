//! The validation report of an assembly: per tile closed, manifold, outward, volume, counts and
//! neighbours; per domain the volume sum against `W*H*T`, unique shapes and topology events
//! (the invariants of ARCHITECTURE.md, as JSON for the CLI and the hosts).

use serde::Serialize;

use crate::preset::Recipe;
use crate::shell::ShellReport;
use crate::tiles::Neighbor;
use crate::tiles::{Assembly, ShapeClasses, TopologyEvent};

/// Largest relative difference between the tile volumes of one domain and `W*H*T` for a
/// tiling to be valid (ARCHITECTURE.md, "Invariants").
pub const VOLUME_TOLERANCE: f64 = 1e-9;

/// The domain an assembly repeats.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DomainReport {
    /// `[W, H, T]`.
    pub size: [f64; 3],
}

/// The checks of one tile of the domain.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TileReport {
    /// Index of the tile (its site).
    pub index: usize,
    /// Signed volume.
    pub volume: f64,
    /// Every edge used once in each direction.
    pub closed: bool,
    /// Closed, and the triangles around every vertex form one disc.
    pub manifold: bool,
    /// Positive signed volume: faces point outward.
    pub outward: bool,
    /// Number of triangles.
    pub faces: usize,
    /// Number of vertices.
    pub vertices: usize,
    /// Ids of the tiles it shares faces with, sorted, each once (lattice copies merged).
    pub neighbors: Vec<usize>,
    /// Index of its congruence class.
    pub shape: usize,
}

/// The validation report of an assembly.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Report {
    /// Every tile closed, manifold and outward, and for a tiling the volumes add up to
    /// `W*H*T` within [`VOLUME_TOLERANCE`].
    pub valid: bool,
    /// The fundamental domain.
    pub domain: DomainReport,
    /// Repetitions `[nx, ny]` of the domain.
    pub grid: [usize; 2],
    /// Whether the tiles fill the domain (false for lattices such as `metamaterial`).
    pub tiling: bool,
    /// Tiles of one domain.
    pub tile_count: usize,
    /// Placed tiles of the whole grid.
    pub instances: usize,
    /// Triangles of the tiles of one domain.
    pub triangles: u64,
    /// Sum of the tile volumes of one domain.
    pub volume_sum: f64,
    /// `W*H*T`.
    pub domain_volume: f64,
    /// `|volume_sum - domain_volume| / domain_volume`.
    pub volume_error: f64,
    /// Number of congruence classes (mirror images count as congruent).
    pub unique_shapes: usize,
    /// Number of layers the tiles were built from, topology events included.
    pub layers: usize,
    /// Heights where the Delaunay structure changes, with the valence there.
    pub topology_events: Vec<TopologyEvent>,
    /// Printing clearance the exported meshes were shrunk by (the checks above are of the
    /// unshrunk tiles).
    pub clearance: f64,
    /// The preset and resolved parameters that made the assembly, if it came from a preset.
    pub recipe: Option<Recipe>,
    /// One entry per tile of the domain.
    pub tiles: Vec<TileReport>,
    /// The shell the assembly was mapped onto, with the checks of the mapped tiles.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shell: Option<ShellReport>,
}

/// Check every tile of `assembly` and summarise the domain; `shapes` are its congruence
/// classes ([`Assembly::shape_classes`]), `tiling` says whether the volumes must add up to
/// `W*H*T`. The clearance is left at 0 for the caller to set.
pub fn report(assembly: &Assembly, shapes: &ShapeClasses, recipe: Option<&Recipe>, tiling: bool) -> Report {
    use rayon::prelude::*;

    let tiles: Vec<TileReport> = assembly
        .tiles
        .par_iter()
        .enumerate()
        .map(|(index, tile)| {
            let check = tile.check();
            let mut neighbors: Vec<usize> = tile
                .neighbors
                .iter()
                .filter_map(|n| match n {
                    Neighbor::Tile { id, .. } => Some(*id),
                    Neighbor::Top | Neighbor::Bottom => None,
                })
                .collect();
            neighbors.sort_unstable();
            neighbors.dedup();
            TileReport {
                index,
                volume: check.volume,
                closed: check.closed,
                manifold: check.manifold,
                outward: check.outward,
                faces: tile.triangles.len(),
                vertices: tile.vertices.len(),
                neighbors,
                shape: shapes.class_of.get(index).copied().unwrap_or(usize::MAX),
            }
        })
        .collect();

    let size = assembly.domain.size;
    let volume_sum: f64 = tiles.iter().map(|t| t.volume).sum();
    let domain_volume = assembly.domain.volume();
    let volume_error = (volume_sum - domain_volume).abs() / domain_volume;
    let meshes_valid =
        !tiles.is_empty() && tiles.iter().all(|t| t.closed && t.manifold && t.outward && t.volume > 0.0);
    let volume_valid = !tiling || volume_error <= VOLUME_TOLERANCE;
    Report {
        valid: meshes_valid && volume_valid && shapes.class_of.len() == tiles.len(),
        domain: DomainReport { size: size.to_array() },
        grid: assembly.grid,
        tiling,
        tile_count: tiles.len(),
        instances: tiles.len() * assembly.grid[0] * assembly.grid[1],
        triangles: assembly.triangle_count(),
        volume_sum,
        domain_volume,
        volume_error,
        unique_shapes: shapes.classes.len(),
        layers: assembly.layers.len(),
        topology_events: assembly.events.clone(),
        clearance: 0.0,
        recipe: recipe.cloned(),
        tiles,
        shell: None,
    }
}

impl Report {
    /// One line for a terminal: validity, counts, volume error and events.
    pub fn summary(&self) -> String {
        let verdict = if self.valid { "valid" } else { "INVALID" };
        let broken = self.tiles.iter().filter(|t| !(t.closed && t.manifold && t.outward)).count();
        let mut line = format!(
            "{verdict}: {} tiles x {} cells = {} instances, {} unique shapes, {} layers, {} topology events, \
             volume error {:.1e}{}",
            self.tile_count,
            self.grid[0] * self.grid[1],
            self.instances,
            self.unique_shapes,
            self.layers,
            self.topology_events.len(),
            self.volume_error,
            if self.tiling { "" } else { " (lattice, not a tiling)" },
        );
        if broken > 0 {
            line.push_str(&format!(", {broken} tiles not closed/manifold/outward"));
        }
        if let Some(shell) = &self.shell {
            line.push('\n');
            line.push_str(&shell.summary());
        }
        line
    }

    /// The report as pretty-printed JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a report has string keys and finite or null numbers")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::export::fixtures::box_tile;
    use crate::input::Domain;
    use glam::DVec3;

    fn two_boxes() -> Assembly {
        Assembly {
            domain: Domain::new(2.0, 1.0, 1.0).expect("domain"),
            tiles: vec![
                box_tile(DVec3::ZERO, DVec3::new(1.0, 1.0, 1.0)),
                box_tile(DVec3::new(1.0, 0.0, 0.0), DVec3::new(2.0, 1.0, 1.0)),
            ],
            grid: [1, 1],
            events: vec![TopologyEvent { z: 0.5, valence: 4, sites: vec![0, 1] }],
            layers: vec![0.0, 0.5, 1.0],
        }
    }

    #[test]
    fn boxes_filling_the_domain_are_valid_with_one_shape() {
        let assembly = two_boxes();
        let report = report(&assembly, &assembly.shape_classes(), None, true);
        assert!(report.valid, "{report:?}");
        assert_eq!(report.unique_shapes, 1);
        assert_eq!(report.layers, 3);
        assert_eq!(report.domain.size, [2.0, 1.0, 1.0]);
        assert!(report.volume_error < 1e-15);
        assert!(report.tiles.iter().all(|t| t.faces == 12 && t.vertices == 8 && t.shape == 0));
        let json: serde_json::Value = serde_json::from_str(&report.to_json()).expect("valid JSON");
        assert_eq!(json["topology_events"][0]["valence"], 4);
        assert!(json["recipe"].is_null());
        assert!(report.summary().starts_with("valid: 2 tiles"), "{}", report.summary());
    }

    #[test]
    fn missing_volume_is_invalid_only_for_a_tiling() {
        let mut assembly = two_boxes();
        assembly.tiles.pop();
        let shapes = assembly.shape_classes();
        assert!(!report(&assembly, &shapes, None, true).valid);
        assert!(report(&assembly, &shapes, None, false).valid);
    }

    #[test]
    fn an_inside_out_tile_is_invalid() {
        let mut assembly = two_boxes();
        assembly.tiles[1].triangles.iter_mut().for_each(|t| t.swap(1, 2));
        let report = report(&assembly, &assembly.shape_classes(), None, false);
        assert!(!report.valid);
        assert!(!report.tiles[1].outward);
        assert!(report.summary().contains("1 tiles not closed"), "{}", report.summary());
    }
}
