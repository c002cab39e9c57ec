//! The kernel's one entry point from an input to an assembly: every front end (the CLI, the
//! Python module, the C++ API, and through Python the Blender and FreeCAD add-ons) describes
//! what to build as a [`Source`] and calls [`build`]; what it gets back, a [`Design`], carries
//! the assembly with what the report and the USD exporter record about where it came from.
//!
//! ```
//! use tessera_core::{build, Source};
//! use tessera_core::job::Control;
//!
//! let design = build(&Source::preset("hex-quad-hex"), [2, 2], Control::default())?;
//! assert_eq!(design.assembly.instances().len(), 2 * 2 * 16);
//! let report = design.report(0.0);
//! assert!(report.valid);
//! assert!(report.volume_error < 1e-9);
//! # Ok::<(), tessera_core::Error>(())
//! ```

use std::path::{Path, PathBuf};

use glam::DVec3;

use crate::analysis::report::{self, Report};
use crate::error::{Error, Result};
use crate::export::usd::Origin;
use crate::gat;
use crate::input::sites::{self, SiteInput};
use crate::input::{check_separation, ControlCurve, Domain, Interpolation};
use crate::job::Control;
use crate::loft::{self, LoftOptions};
use crate::preset::{self, Params, Recipe};
use crate::tiles::{self, Assembly};

/// Control curves given by a host (points through `z` in `0..T`), with the loft's options.
#[derive(Clone, Debug, PartialEq)]
pub struct CurveSet {
    /// The periodic domain `[W, H, T]`.
    pub domain: [f64; 3],
    /// One curve per site: control points with `z` increasing from `0` to `T`.
    pub curves: Vec<Vec<DVec3>>,
    /// How the points are joined.
    pub interpolation: Interpolation,
    /// Largest distance between a Voronoi vertex path and its chord (domain units); `None`
    /// for the default (1e-3 of the mean site spacing).
    pub tolerance: Option<f64>,
    /// Initial uniform layers (at least 1).
    pub layers: usize,
}

impl CurveSet {
    /// Curves in `domain` joined by straight segments, with the default options.
    pub fn new(domain: [f64; 3], curves: Vec<Vec<DVec3>>) -> CurveSet {
        CurveSet {
            domain,
            curves,
            interpolation: Interpolation::Linear,
            tolerance: None,
            layers: LoftOptions::default().min_layers,
        }
    }

    /// The checked sites input: domain, curves (each validated, no two meeting) and options.
    /// Errors: [`Error::Domain`], [`Error::Curve`], [`Error::CoincidentSites`],
    /// [`Error::Input`] for a tolerance that is not finite and positive or no layer.
    pub fn check(&self) -> Result<SiteInput> {
        let [w, h, t] = self.domain;
        let domain = Domain::new(w, h, t)?;
        if let Some(tol) = self.tolerance {
            if !(tol.is_finite() && tol > 0.0) {
                return Err(Error::Input(format!("tolerance {tol} must be finite and > 0")));
            }
        }
        if self.layers < 1 {
            return Err(Error::Input(format!("layers = {}: give at least 1 initial layer", self.layers)));
        }
        let curves: Vec<ControlCurve> =
            self.curves.iter().map(|c| ControlCurve::through(c.clone(), self.interpolation)).collect();
        check_separation(&curves, &domain)?;
        let options =
            LoftOptions { tolerance: self.tolerance, min_layers: self.layers, ..LoftOptions::default() };
        Ok(SiteInput { domain, curves, options, skeletons: None })
    }
}

/// What to build.
#[derive(Clone, Debug, PartialEq)]
pub enum Source {
    /// A named preset with some of its parameters (the rest at their defaults).
    Preset {
        /// Preset name ([`preset::presets`]).
        name: String,
        /// Parameters given.
        params: Params,
    },
    /// The text of a sites file (control curves, a layer stack, skeletons or a weave).
    SitesJson(String),
    /// A sites file on disk; errors about its content name the file.
    SitesFile(PathBuf),
    /// Control curves from a host.
    Curves(CurveSet),
}

impl Source {
    /// A preset with its default parameters.
    pub fn preset(name: &str) -> Source {
        Source::Preset { name: name.into(), params: Params::new() }
    }
}

/// An assembly with where it came from.
#[derive(Clone, Debug)]
pub struct Design {
    /// The tiles, repeated over the grid.
    pub assembly: Assembly,
    /// The preset with every parameter resolved, for presets.
    pub recipe: Option<Recipe>,
    /// Whether the tiles fill the domain (false for `metamaterial` and `abeille-flat`).
    pub tiling: bool,
    /// What the USD exporter records as the recipe.
    pub origin: Origin,
}

impl Design {
    /// The validation report of the assembly; `clearance` is the printing gap the exported
    /// tiles are shrunk by (0 for none; the report checks the unshrunk tiles).
    pub fn report(&self, clearance: f64) -> Report {
        let shapes = self.assembly.shape_classes();
        let mut report = report::report(&self.assembly, &shapes, self.recipe.as_ref(), self.tiling);
        report.clearance = clearance;
        report
    }
}

/// Build `source` and repeat its domain `grid = [nx, ny]` times.
///
/// The grid is checked for zero counts before any work and against the memory budget once
/// the tiles exist ([`Assembly::set_grid`]). Errors: the input's (named: preset, parameter,
/// curve, skeleton, file...), [`Error::Budget`], [`Error::Cancelled`].
pub fn build(source: &Source, grid: [usize; 2], control: Control) -> Result<Design> {
    tiles::check_grid(grid)?;
    let mut design = match source {
        Source::Preset { name, params } => {
            let (assembly, recipe) = preset::generate(name, params, control)?;
            let tiling = preset::presets().iter().find(|p| p.name == recipe.preset).is_none_or(|p| p.tiling);
            Design { assembly, origin: Origin::Preset(recipe.clone()), recipe: Some(recipe), tiling }
        }
        Source::SitesJson(json) => {
            let input = sites::parse(json)?;
            let assembly = assemble(&input, control)?;
            let origin = Origin::Sites { file: String::new(), json: json.clone() };
            Design { assembly, recipe: None, tiling: true, origin }
        }
        Source::SitesFile(path) => {
            let json = read_sites(path)?;
            let input = sites::parse(&json).map_err(|e| e.in_file(path))?;
            let assembly = assemble(&input, control)?;
            let origin = Origin::Sites { file: path.display().to_string(), json };
            Design { assembly, recipe: None, tiling: true, origin }
        }
        Source::Curves(set) => {
            let input = set.check()?;
            let assembly = assemble(&input, control)?;
            Design { assembly, recipe: None, tiling: true, origin: Origin::Unknown }
        }
    };
    design.assembly.set_grid(grid[0], grid[1])?;
    Ok(design)
}

/// The assembly of a checked sites input: a Delaunay Loft of its curves ([`crate::loft`]) or
/// the Generalized Abeille Tiles of its skeletons ([`crate::gat`]).
pub fn assemble(input: &SiteInput, control: Control) -> Result<Assembly> {
    match &input.skeletons {
        Some(s) => gat::build_with(input.domain, &s.skeletons, s.spacing, s.refine, control),
        None => loft::build(input.domain, &input.curves, &input.options, control),
    }
}

/// The text of a sites file; [`Error::Input`] naming it when it cannot be read.
fn read_sites(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|e| Error::Input(format!("cannot read {}: {e}", path.display())))
}

#[cfg(test)]
mod tests {
    use super::*;

    const SKELETONS: &str = r#"{"domain": {"size": [2.0, 1.0, 1.0]},
        "skeletons": [{"segments": [[[0.5, 0.5, 0.1], [0.5, 0.5, 0.9]]]},
                      {"segments": [[[1.5, 0.5, 0.1], [1.5, 0.5, 0.9]]]}],
        "spacing": 0.1}"#;

    #[test]
    fn skeleton_sites_build_generalized_abeille_tiles() {
        let design = build(&Source::SitesJson(SKELETONS.into()), [1, 1], Control::default()).expect("builds");
        assert_eq!(design.assembly.tiles.len(), 2);
        assert!((design.assembly.volume() - 2.0).abs() < 1e-9);
        assert!(matches!(design.origin, Origin::Sites { .. }));
    }

    #[test]
    fn a_zero_grid_fails_before_any_work() {
        let cancel = std::sync::atomic::AtomicBool::new(true);
        let control = Control { cancel: Some(&cancel), progress: None };
        // Cancelled from the start: only a check made before the work can answer.
        match build(&Source::preset("hex-quad-hex"), [0, 2], control) {
            Err(Error::Input(m)) => assert!(m.contains("0x2"), "{m}"),
            other => panic!("expected an input error, got {:?}", other.map(|d| d.assembly.tiles.len())),
        }
    }

    #[test]
    fn file_errors_name_the_file() {
        let dir = tempfile::tempdir().expect("temp dir");
        let path = dir.path().join("broken.json");
        std::fs::write(&path, r#"{"domain": {"size": [1, 1, 1]}, "curves": 3}"#).expect("written");
        match build(&Source::SitesFile(path.clone()), [1, 1], Control::default()) {
            Err(Error::Input(m)) => assert!(m.contains("broken.json"), "{m}"),
            other => panic!("expected an input error, got {:?}", other.map(|d| d.assembly.tiles.len())),
        }
    }

    #[test]
    fn host_curves_are_checked_by_the_kernel() {
        let line = |x: f64| vec![DVec3::new(x, 0.5, 0.0), DVec3::new(x, 0.5, 1.0)];
        let mut set = CurveSet::new([1.0, 1.0, 1.0], vec![line(0.25), line(0.75)]);
        let design = build(&Source::Curves(set.clone()), [1, 1], Control::default()).expect("two prisms");
        assert!((design.assembly.volume() - 1.0).abs() < 1e-12);
        set.tolerance = Some(-1.0);
        assert!(matches!(
            build(&Source::Curves(set.clone()), [1, 1], Control::default()),
            Err(Error::Input(_))
        ));
        set.tolerance = None;
        set.curves[1] = line(0.25);
        assert!(matches!(
            build(&Source::Curves(set), [1, 1], Control::default()),
            Err(Error::CoincidentSites { a: 0, b: 1, .. })
        ));
    }
}
