//! The options of a Delaunay Loft that a sites file (or a host) gives: the tolerance and the
//! initial layers, with the engine's budgets. Defined with the inputs (a sites file carries
//! them); the engine ([`crate::loft`]) re-exports it.

/// Options of the loft engine.
#[derive(Clone, Debug, PartialEq)]
pub struct LoftOptions {
    /// The tolerance contract (domain units): every point of every tile mesh lies within it
    /// of the exact loft surface and every point of the exact surface within it of the mesh,
    /// measured in horizontal slices; caps and topology events are exact (docs/loft.md).
    /// `None` picks `1e-3` times the mean site spacing.
    pub tolerance: Option<f64>,
    /// Initial uniform layers (besides the curves' knots), at least 1.
    pub min_layers: usize,
    /// Co-circularity tolerance relative to the mean site spacing: triangles whose common
    /// Voronoi edge is shorter than this share one Voronoi vertex.
    pub cocircular: f64,
    /// Most layers the refinement may create.
    pub max_layers: usize,
    /// Most triangles all tiles may have together (memory budget).
    pub max_triangles: u64,
}

impl Default for LoftOptions {
    fn default() -> Self {
        Self {
            tolerance: None,
            min_layers: 4,
            cocircular: 1e-9,
            max_layers: 20_000,
            max_triangles: 50_000_000,
        }
    }
}
