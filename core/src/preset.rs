//! Named presets reproducing the Delaunay Lofts of the thesis (chapter 3, and the
//! metamaterials of 5.3.3), from the definitions in `docs/presets.md`.
//!
//! A preset is a name and a set of real parameters with defaults and ranges
//! ([`presets`]); [`resolve`] checks a user's parameters and fills in the defaults, giving a
//! [`Recipe`] that reproduces the result exactly; [`generate`] builds it. Every preset has
//! `tolerance` (largest distance, in domain units, between a Voronoi vertex path and its
//! chord) and `layers` (initial uniform layers) besides its own parameters.
//!
//! | preset | thesis | tiles |
//! |---|---|---|
//! | `hex-quad-hex` | 3.5.2 | hexagons at `0` and `T`, rectangles at `T/2` |
//! | `pent-quad-pent` | 3.4.1, 3.5.3 | Cairo pentagons at `0` and `T`, squares at `T/2` |
//! | `scutoid` | 3.5.1, fig. 3.2 | hexagons at `0`; one T1 transition: pentagons and heptagons at `T` |
//! | `p4` | 3.5.3 | p4 orbits at `0`, `T/2`, `T` (top = bottom: repeats in z) |
//! | `p4g` | 3.4.2, fig. 3.11 | p4g orbits: snub square vertices at `0`, square grid at `T/2`, mirrored (or, folded, the same) snub square vertices at `T` |
//! | `hermite` | 3.5.4, fig. 3.14 | Hermite curves through 3 or more control layers |
//! | `graded` | 5.3.3, fig. 5.2 | hex-quad-hex with a row shift graded across the rows |
//! | `grouped` | 3.7.4 | hex-quad-hex with pairs of neighbours in a row merged ([`crate::tiles::ops::merge_tiles`]) |
//! | `metamaterial` | 5.3.3, fig. 5.1 | walls around empty cells ([`crate::tiles::ops::wall_piece`]); not a tiling |
//! | `pa2d` | 4.3.1, fig. 4.5 | Generalized Abeille Tiles of the plain weave, T skeletons ([`crate::gat`]) |
//! | `tw2d` | 4.3.1, fig. 4.5 | GATs of the twill weave (2/2 or 2/1), T skeletons |
//! | `pa3d` | 4.3.1, fig. 4.5 | GATs of the plain weave, V skeletons |
//! | `satin` | 4.2 | GATs of the five-end satin, T, V or triangle skeletons |
//! | `abeille-flat` | 4.2, fig. 4.2 | Abeille's flat vault of truncated tetrahedra ([`crate::gat::abeille`]); not a tiling |
//!
//! GAT presets ([`Engine::Gat`]) have `spacing` (the sampling `h`, in units of the crossing
//! cell) instead of `tolerance` and `layers`.

use std::collections::BTreeMap;

use glam::DVec2;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::input::layer::{self, ControlLayer, LayerStack, Matching};
use crate::input::sites::SiteInput;
use crate::input::wallpaper::Group;
use crate::input::Domain;
use crate::input::{ControlCurve, Interpolation};
use crate::job::Control;
use crate::loft::{self, LoftOptions};
use crate::tiles::ops;
use crate::tiles::Assembly;

/// One parameter of a preset.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ParamSpec {
    /// Name, as used in [`Params`].
    pub key: &'static str,
    /// Value when not given.
    pub default: f64,
    /// Smallest allowed value.
    pub min: f64,
    /// Largest allowed value.
    pub max: f64,
    /// Whether the value must be a whole number.
    pub integer: bool,
    /// The step a host's spin box should take: 2 for a count that must always be even, 1 for
    /// other integers, 0 for reals (any value in range). A rule that depends on another
    /// parameter (metamaterial's `ny`, even only for `base` 0) keeps the step 1.
    pub step: f64,
    /// What the parameter does, one line.
    pub doc: &'static str,
}

/// Which engine builds a preset.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Engine {
    /// Delaunay Lofts (thesis ch. 3, [`loft`]): parameters include `tolerance` and `layers`.
    Loft,
    /// Generalized Abeille Tiles (thesis ch. 4, [`crate::gat`]) and the flat Abeille vault
    /// they are compared with: parameters include `spacing` where skeletons are sampled.
    Gat,
}

/// A preset: its name, what it makes, and its parameters.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PresetSpec {
    /// Name, as given to [`generate`].
    pub name: &'static str,
    /// What it reproduces (thesis section), one paragraph.
    pub description: &'static str,
    /// Whether the result is a tiling (space filling, interfaces mirrored); `false` for the
    /// metamaterial, whose walls leave holes.
    pub tiling: bool,
    /// Parameters, the preset's own first, then `tolerance` and `layers` (lofts) or
    /// `spacing` (GATs).
    pub params: Vec<ParamSpec>,
    /// The engine that builds it.
    pub engine: Engine,
}

/// Parameter values by key.
pub type Params = BTreeMap<String, f64>;

/// Parameters of preset `preset` from a host's `(key, value)` pairs: every value finite,
/// every key given once ([`Error::Parameter`] naming it otherwise). The preset checks the
/// keys and ranges when it is generated.
pub fn params_from(preset: &str, pairs: impl IntoIterator<Item = (String, f64)>) -> Result<Params> {
    let bad = |key: &str, reason: String| Error::Parameter { preset: preset.into(), key: key.into(), reason };
    let mut params = Params::new();
    for (key, value) in pairs {
        if !value.is_finite() {
            return Err(bad(&key, format!("value {value} is not a finite number")));
        }
        if params.contains_key(&key) {
            return Err(bad(&key, "given twice".into()));
        }
        params.insert(key, value);
    }
    Ok(params)
}

/// A preset with every parameter resolved (defaults filled in): reproduces its assembly.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
pub struct Recipe {
    /// Preset name.
    pub preset: String,
    /// Every parameter of the preset.
    pub params: Params,
}

impl Recipe {
    /// The recipe in `json`: a recipe object `{"preset": ..., "params": {...}}`, or a
    /// validation report (`--report`, `Assembly.report()`) whose `recipe` it reads, so a
    /// report regenerates its assembly. Errors: [`Error::Input`] for malformed JSON or a
    /// report without a recipe (an assembly from a sites file: regenerate it from that file).
    pub fn from_json(json: &str) -> Result<Recipe> {
        let value: serde_json::Value =
            serde_json::from_str(json).map_err(|e| Error::Input(format!("recipe: {e}")))?;
        let recipe = match value.get("recipe") {
            Some(serde_json::Value::Null) => {
                return Err(Error::Input(
                    "the report has no recipe: its assembly came from a sites file, which regenerates it"
                        .into(),
                ))
            }
            Some(inner) => inner.clone(),
            None => value,
        };
        serde_json::from_value(recipe).map_err(|e| {
            Error::Input(format!("recipe: {e} (expected {{\"preset\": NAME, \"params\": {{KEY: VALUE}}}})"))
        })
    }
}

const fn real(key: &'static str, default: f64, min: f64, max: f64, doc: &'static str) -> ParamSpec {
    ParamSpec { key, default, min, max, integer: false, step: 0.0, doc }
}

const fn int(key: &'static str, default: f64, min: f64, max: f64, doc: &'static str) -> ParamSpec {
    ParamSpec { key, default, min, max, integer: true, step: 1.0, doc }
}

/// A count that must be even (its default and minimum are).
const fn even(key: &'static str, default: f64, min: f64, max: f64, doc: &'static str) -> ParamSpec {
    ParamSpec { key, default, min, max, integer: true, step: 2.0, doc }
}

/// Largest count of sites per row, rows or cells: keeps presets within seconds and memory.
const MAX_COUNT: f64 = 64.0;
/// Range of lengths (spacings, cell sizes, thicknesses) in domain units.
const MIN_LENGTH: f64 = 1e-3;
const MAX_LENGTH: f64 = 1e3;

const TOLERANCE: ParamSpec = real(
    "tolerance",
    1e-3,
    1e-6,
    1.0,
    "largest distance (domain units) between the tile meshes and the exact loft surface, both ways",
);
const LAYERS: ParamSpec =
    int("layers", 4.0, 1.0, 1000.0, "initial uniform layers (topology events and refinement add more)");
const THICKNESS: ParamSpec = real("thickness", 1.0, MIN_LENGTH, MAX_LENGTH, "thickness T of the shell");
const N: ParamSpec = int("n", 4.0, 2.0, MAX_COUNT, "sites per row");
const ROWS: ParamSpec =
    even("rows", 4.0, 2.0, MAX_COUNT, "rows of sites (even: alternate rows move in opposite directions)");
const SPACING: ParamSpec =
    real("a", 1.0, MIN_LENGTH, MAX_LENGTH, "site spacing a along a row (rows are a sqrt(3)/2 apart)");
const NX: ParamSpec = int("nx", 1.0, 1.0, MAX_COUNT, "unit cells in x");
const NY: ParamSpec = int("ny", 1.0, 1.0, MAX_COUNT, "unit cells in y");
const CELL: ParamSpec =
    real("cell", 1.0, MIN_LENGTH, MAX_LENGTH, "side of the square unit cell (four sites)");

/// The presets, in a stable order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    HexQuadHex,
    PentQuadPent,
    Scutoid,
    P4,
    P4g,
    Hermite,
    Graded,
    Grouped,
    Metamaterial,
    Pa2d,
    Tw2d,
    Pa3d,
    Satin,
    AbeilleFlat,
}

const KINDS: [Kind; 14] = [
    Kind::HexQuadHex,
    Kind::PentQuadPent,
    Kind::Scutoid,
    Kind::P4,
    Kind::P4g,
    Kind::Hermite,
    Kind::Graded,
    Kind::Grouped,
    Kind::Metamaterial,
    Kind::Pa2d,
    Kind::Tw2d,
    Kind::Pa3d,
    Kind::Satin,
    Kind::AbeilleFlat,
];

impl Kind {
    fn name(self) -> &'static str {
        match self {
            Kind::HexQuadHex => "hex-quad-hex",
            Kind::PentQuadPent => "pent-quad-pent",
            Kind::Scutoid => "scutoid",
            Kind::P4 => "p4",
            Kind::P4g => "p4g",
            Kind::Hermite => "hermite",
            Kind::Graded => "graded",
            Kind::Grouped => "grouped",
            Kind::Metamaterial => "metamaterial",
            Kind::Pa2d => "pa2d",
            Kind::Tw2d => "tw2d",
            Kind::Pa3d => "pa3d",
            Kind::Satin => "satin",
            Kind::AbeilleFlat => "abeille-flat",
        }
    }

    fn description(self) -> &'static str {
        match self {
            Kind::HexQuadHex => {
                "Hexagonal Delaunay Loft (thesis 3.5.2): a hexagonal lattice whose rows move half a spacing \
                 on straight lines, alternate rows in opposite directions; hexagons at the bottom and top, \
                 rectangles (4-valent Voronoi vertices) at mid-height, planar interfaces within a row."
            }
            Kind::PentQuadPent => {
                "Pentagonal (Cairo) Delaunay Loft (thesis 3.4.1, 3.5.3): snub square tiling vertices at the \
                 bottom, each on a straight line through its nearest point of a square grid at mid-height; \
                 Cairo pentagons at the bottom and (mirrored) top, squares at mid-height, doubly curved \
                 interfaces."
            }
            Kind::Scutoid => {
                "Scutoid (thesis 3.5.1, fig. 3.2): a hexagonal lattice at the bottom; two neighbours i, j of a \
                 row are pulled apart and the two sites l, m sharing their Voronoi edge pushed together until \
                 the Delaunay edge (i, j) flips to (l, m) before the top: i and j end as pentagons, l and m as \
                 heptagons, each with a triangular face at the event. Not repeating within the domain."
            }
            Kind::P4 => {
                "p4 Delaunay Loft (thesis 3.5.3): a square of side size divided into cells x cells p4 cells, \
                 sites with 4-fold rotational symmetry; the orbit of (x, y) at the bottom and top and of (x2, y2) at \
                 mid-height, so the domain also repeats in z."
            }
            Kind::P4g => {
                "p4g Delaunay Loft (thesis 3.4.2, fig. 3.11): the vertices of the snub square tiling 3.3.4.3.4 \
                 (a p4g orbit of a point on a mirror; Cairo pentagon cells) at the bottom, the square grid \
                 (the p4g orbit of (1/4, 1/4)) at mid-height, and the mirrored snub square layer (fold 0, \
                 the Cairo loft again, built from wallpaper orbits) or the bottom layer (fold 1) at the top, \
                 joined by a layer stack with nearest matching."
            }
            Kind::Hermite => {
                "Hermite Delaunay Loft (thesis 3.5.4, fig. 3.14): a hexagonal lattice whose rows snake sideways \
                 through `control` control layers (offsets 0, +amplitude, -amplitude, ..., 0, alternate rows \
                 opposite) on Hermite (Catmull-Rom) curves; rows move rigidly, so curves never meet."
            }
            Kind::Graded => {
                "Functionally graded hexagonal Loft (thesis 5.3.3, fig. 5.2): hex-quad-hex whose row shift \
                 (the lines' angle) varies linearly across the rows of the domain from shift_min to shift_max \
                 (fractions of a; 0 is a prism, 0.5 the canonical loft). Repeating the domain in y restarts \
                 the gradient; use one domain with many rows for one graded block."
            }
            Kind::Grouped => {
                "Grouped hexagonal Lofts (thesis 3.7.4): hex-quad-hex with each pair of neighbours i, i + 1 \
                 (i even) of a row merged into one tile, which still fills space."
            }
            Kind::Metamaterial => {
                "Thickened-wall metamaterial (thesis 5.3.3, fig. 5.1): every tile minus its hole, the tile's \
                 sides offset inward by wall / 2 in each layer, open at the top and bottom. base 0: \
                 hex-quad-hex (nx sites per row, ny rows, spacing size); base 1: pent-quad-pent (nx x ny \
                 cells of side size). Not a tiling: the holes are empty."
            }
            Kind::Pa2d => {
                "PA2D Generalized Abeille Tiles (thesis 4.3.1, fig. 4.5): the plain weave [[1,0],[0,1]], \
                 one tile per crossing, grown by 3D Voronoi from a T skeleton (top bar, bottom bar rotated \
                 by 90 degrees, vertical stem between them); the bars' orientation swaps where the warp is \
                 over the weft."
            }
            Kind::Tw2d => {
                "TW2D Generalized Abeille Tiles (thesis 4.3.1, fig. 4.5): the twill weave (2/2, or 2/1 with \
                 under = 1), one tile per crossing from a T skeleton oriented by the weave matrix."
            }
            Kind::Pa3d => {
                "PA3D Generalized Abeille Tiles (thesis 4.3.1, fig. 4.5): the plain weave with V skeletons \
                 (fig. 4.4b): two mirrored V shapes rotated by 90 degrees, from the tile centre up to the \
                 top bar and down to the bottom bar."
            }
            Kind::Satin => {
                "Satin Generalized Abeille Tiles (thesis 4.2): the five-end satin (move number 2), one tile \
                 per crossing from a T (join 0), V (join 1) or two-triangle (join 2, fig. 4.3a) skeleton."
            }
            Kind::AbeilleFlat => {
                "Abeille's flat vault (thesis 4.2, fig. 4.2; the reference of 4.3.3.2): n x n convex blocks, \
                 each a tetrahedron truncated at z = 0 and z = T, neighbours rotated by 90 degrees so each \
                 block rests on two and carries two. NOT space filling (wedge voids under and over the \
                 contacts): the report says 'not a tiling'. Contact faces are shared hexagons tagged with \
                 the neighbour; the outer ring of blocks is the frame that holds the vault."
            }
        }
    }

    fn params(self) -> Vec<ParamSpec> {
        let own: Vec<ParamSpec> = match self {
            Kind::HexQuadHex => vec![N, ROWS, SPACING, THICKNESS],
            Kind::PentQuadPent => vec![NX, NY, CELL, THICKNESS],
            Kind::Scutoid => vec![
                int("n", 4.0, 3.0, MAX_COUNT, "sites per row"),
                even("rows", 4.0, 4.0, MAX_COUNT, "rows of sites (even)"),
                SPACING,
                real(
                    "pull",
                    0.3,
                    0.2,
                    0.4,
                    "how far (in a) each of i, j and l, m has moved at the top; the flip happens where the \
                     motion reaches (sqrt(3) - 1) a / 4, at z = 0.183 T / pull",
                ),
                THICKNESS,
            ],
            Kind::P4 => vec![
                real("x", 0.2, 0.0, 1.0, "bottom (and top) motif point x, as a fraction of the p4 cell"),
                real("y", 0.1, 0.0, 1.0, "bottom (and top) motif point y, as a fraction of the p4 cell"),
                real("x2", 0.3, 0.0, 1.0, "mid-height motif point x, as a fraction of the p4 cell"),
                real("y2", 0.25, 0.0, 1.0, "mid-height motif point y, as a fraction of the p4 cell"),
                int(
                    "cells",
                    1.0,
                    1.0,
                    16.0,
                    "p4 cells per side of the square domain (2: the thesis's unit square of four cells; \
                     the tiles are the same, repeated)",
                ),
                real("size", 1.0, MIN_LENGTH, MAX_LENGTH, "side of the square domain"),
                THICKNESS,
            ],
            Kind::P4g => vec![
                NX,
                NY,
                CELL,
                int(
                    "fold",
                    0.0,
                    0.0,
                    1.0,
                    "0: the top is the mirrored snub square layer (the curves cross the square layer); \
                     1: the top is the bottom layer again (the curves fold back at the square layer, the \
                     domain repeats in z)",
                ),
                THICKNESS,
            ],
            Kind::Hermite => vec![
                N,
                ROWS,
                SPACING,
                real(
                    "amplitude",
                    0.35,
                    0.0,
                    1.0,
                    "sideways offset of the rows at the control layers, in a (0.25 touches the quad layer)",
                ),
                int("control", 3.0, 3.0, 9.0, "control layers, evenly spaced from 0 to T"),
                THICKNESS,
            ],
            Kind::Graded => vec![
                N,
                even("rows", 6.0, 2.0, MAX_COUNT, "rows of sites (even), the direction of the gradient"),
                SPACING,
                real("shift_min", 0.1, 0.0, 1.0, "shift of row 0 over the thickness, in a (0: prism)"),
                real("shift_max", 0.5, 0.0, 1.0, "shift of the last row, in a (0.5: hex-quad-hex)"),
                THICKNESS,
            ],
            Kind::Grouped => vec![
                even("n", 4.0, 2.0, MAX_COUNT, "sites per row (even: tiles are merged in pairs)"),
                ROWS,
                SPACING,
                THICKNESS,
            ],
            Kind::Metamaterial => vec![
                int("base", 0.0, 0.0, 1.0, "0: hex-quad-hex, 1: pent-quad-pent"),
                real(
                    "wall",
                    0.1,
                    1e-4,
                    MAX_LENGTH,
                    "wall thickness between neighbouring holes (domain units)",
                ),
                int("nx", 2.0, 1.0, MAX_COUNT, "base 0: sites per row (>= 2); base 1: cells in x"),
                int("ny", 2.0, 1.0, MAX_COUNT, "base 0: rows (even); base 1: cells in y"),
                real("size", 1.0, MIN_LENGTH, MAX_LENGTH, "base 0: site spacing a; base 1: cell side"),
                THICKNESS,
            ],
            Kind::Pa2d | Kind::Pa3d => weave_params(false, false),
            Kind::Tw2d => weave_params(true, false),
            Kind::Satin => weave_params(false, true),
            Kind::AbeilleFlat => vec![
                int("n", 7.0, 1.0, MAX_COUNT, "blocks per side of the square vault (7: the thesis's 7 x 7)"),
                real("a", 1.0, MIN_LENGTH, MAX_LENGTH, "side of a block's square middle section"),
                real("thickness", 0.5, MIN_LENGTH, MAX_LENGTH, "thickness T of the vault"),
                real(
                    "top",
                    0.5,
                    0.05,
                    0.95,
                    "width of a block's top (and bottom) face, in a; its length is (2 - top) a",
                ),
            ],
        };
        if self.engine() == Engine::Gat {
            return own;
        }
        // The metamaterial's walls are cut by offsetting cross-sections (`tiles::clearance::
        // shrink_sides`); on meshes as fine as 1e-3 on the twisted hex-quad-hex faces the thin
        // side triangles next to the caps fold, so its loft defaults to 1e-2 (the base loft
        // is then within 1e-2 of the exact one).
        let tolerance =
            if self == Kind::Metamaterial { ParamSpec { default: 1e-2, ..TOLERANCE } } else { TOLERANCE };
        own.into_iter().chain([tolerance, LAYERS]).collect()
    }

    fn engine(self) -> Engine {
        match self {
            Kind::Pa2d | Kind::Tw2d | Kind::Pa3d | Kind::Satin | Kind::AbeilleFlat => Engine::Gat,
            _ => Engine::Loft,
        }
    }

    fn spec(self) -> PresetSpec {
        PresetSpec {
            name: self.name(),
            description: self.description(),
            tiling: !matches!(self, Kind::Metamaterial | Kind::AbeilleFlat),
            params: self.params(),
            engine: self.engine(),
        }
    }

    fn from_name(name: &str) -> Result<Kind> {
        KINDS.into_iter().find(|k| k.name() == name).ok_or_else(|| Error::UnknownPreset {
            name: name.to_string(),
            known: KINDS.map(Kind::name).join(", "),
        })
    }
}

/// Every preset, in a stable order.
pub fn presets() -> Vec<PresetSpec> {
    KINDS.into_iter().map(Kind::spec).collect()
}

/// Check `given` against preset `name` and fill in the defaults.
///
/// Errors: [`Error::UnknownPreset`] listing the known names; [`Error::Parameter`] for a key
/// the preset does not have, a value that is not finite, out of range, not a whole number for
/// an integer parameter, or breaks a preset rule (an odd number of rows where rows alternate).
pub fn resolve(name: &str, given: &Params) -> Result<Recipe> {
    let kind = Kind::from_name(name)?;
    let specs = kind.params();
    let bad = |key: &str, reason: String| Error::Parameter { preset: name.into(), key: key.into(), reason };
    for (key, &value) in given {
        let Some(spec) = specs.iter().find(|s| s.key == key) else {
            let keys: Vec<&str> = specs.iter().map(|s| s.key).collect();
            return Err(bad(key, format!("unknown parameter (expected one of {})", keys.join(", "))));
        };
        if !value.is_finite() {
            return Err(bad(key, format!("{value} is not a finite number")));
        }
        if spec.integer && value.fract() != 0.0 {
            return Err(bad(key, format!("{value} is not a whole number")));
        }
        if value < spec.min || value > spec.max {
            return Err(bad(key, format!("{value} is out of range [{}, {}]", spec.min, spec.max)));
        }
    }
    let params: Params =
        specs.iter().map(|s| (s.key.to_string(), given.get(s.key).copied().unwrap_or(s.default))).collect();
    let get = |key: &str| params.get(key).copied().unwrap_or(f64::NAN);
    let even = |key: &str| -> Result<()> {
        if get(key) % 2.0 != 0.0 {
            return Err(bad(key, format!("{} is odd; it must be even ({})", get(key), even_reason(kind))));
        }
        Ok(())
    };
    match kind {
        Kind::HexQuadHex | Kind::Scutoid | Kind::Hermite | Kind::Graded => even("rows")?,
        Kind::Grouped => {
            even("rows")?;
            even("n")?;
        }
        Kind::Metamaterial if get("base") == 0.0 => {
            even("ny")?;
            if get("nx") < 2.0 {
                return Err(bad(
                    "nx",
                    format!("{} is too small: base 0 needs at least 2 sites per row", get("nx")),
                ));
            }
        }
        _ => {}
    }
    Ok(Recipe { preset: name.to_string(), params })
}

/// Parameters of the weave presets (thesis 4.2; [`crate::input::weave`] documents the skeleton).
fn weave_params(twill: bool, join: bool) -> Vec<ParamSpec> {
    let mut out = vec![
        int("nx", 1.0, 1.0, MAX_COUNT, "repetitions of the weave matrix in x inside the domain"),
        int("ny", 1.0, 1.0, MAX_COUNT, "repetitions of the weave matrix in y inside the domain"),
        real("a", 1.0, MIN_LENGTH, MAX_LENGTH, "side of a crossing's square cell"),
        THICKNESS,
        real("bar", 0.8, 0.05, 0.95, "length of the top and bottom bars (Abeille lines), in a"),
        real("inset", 0.1, 0.0, 0.45, "distance of the bars from the top and bottom faces, in T"),
        real(
            "angle",
            90.0,
            10.0,
            170.0,
            "opening angle of the V arms in degrees (V skeletons; arms end on the bars)",
        ),
        real(
            "spacing",
            0.05,
            1e-3,
            0.5,
            "sampling spacing h of the skeletons, in a (smaller: finer interfaces, more cells)",
        ),
        int(
            "refine",
            0.0,
            0.0,
            1.0,
            "1: move interface vertices onto the exact equidistant locus of the skeletons (Newton)",
        ),
    ];
    if twill {
        out.insert(
            0,
            int("under", 2.0, 1.0, 2.0, "twill 2/under: the warp floats over 2 wefts and under 1 or 2"),
        );
    }
    if join {
        out.insert(0, int("join", 0.0, 0.0, 2.0, "skeleton: 0 T, 1 V, 2 two triangles"));
    }
    out
}

/// The weave skeletons of a GAT recipe: domain, one skeleton per crossing, spacing `h`, and
/// whether to refine the interfaces ([`crate::gat::build_with`]).
pub fn gat_input(recipe: &Recipe) -> Result<(Domain, Vec<crate::input::Skeleton>, f64, bool)> {
    use crate::input::weave::{self, Crossing, Join, WeaveMatrix};
    let recipe = resolve(&recipe.preset, &recipe.params)?;
    let kind = Kind::from_name(&recipe.preset)?;
    let p = Values(&recipe);
    let (matrix, join) = match kind {
        Kind::Pa2d => (WeaveMatrix::plain(), Join::T),
        Kind::Tw2d => (WeaveMatrix::twill(p.count("under")), Join::T),
        Kind::Pa3d => (WeaveMatrix::plain(), Join::V),
        Kind::Satin => {
            let join = [Join::T, Join::V, Join::Triangles][p.count("join").min(2)];
            (WeaveMatrix::satin5(), join)
        }
        _ => {
            return Err(Error::Input(format!("preset '{}' is not built from weave skeletons", recipe.preset)))
        }
    };
    let crossing = Crossing {
        cell: p.get("a"),
        thickness: p.get("thickness"),
        bar: p.get("bar"),
        inset: p.get("inset"),
        angle: p.get("angle"),
        join,
    };
    let (domain, skeletons) = weave::skeletons(&matrix, [p.count("nx"), p.count("ny")], &crossing)?;
    Ok((domain, skeletons, p.get("spacing") * p.get("a"), p.get("refine") == 1.0))
}

fn even_reason(kind: Kind) -> &'static str {
    match kind {
        Kind::Grouped => "rows alternate direction, and tiles are merged in pairs along a row",
        _ => "alternate rows move in opposite directions, so the domain repeats",
    }
}

/// Build preset `name` with parameters `given` (defaults for the rest). Returns the assembly
/// and the recipe that reproduces it.
///
/// Errors: those of [`resolve`], of the loft engine ([`loft::build`]), and of the grouping
/// and wall construction.
///
/// ```
/// use tessera_core::job::Control;
/// use tessera_core::preset::{self, Params};
///
/// let mut params = Params::new();
/// params.insert("n".into(), 6.0);
/// let (assembly, recipe) = preset::generate("hex-quad-hex", &params, Control::default())?;
/// assert_eq!(assembly.tiles.len(), 6 * 4); // n sites per row, 4 rows by default
/// assert_eq!(recipe.params["n"], 6.0);
/// assert_eq!(recipe.params["rows"], 4.0); // defaults are filled in
/// // A tiling: the tiles fill the domain.
/// let volume: f64 = assembly.tiles.iter().map(|t| t.volume()).sum();
/// assert!((volume - assembly.domain.volume()).abs() < 1e-9 * assembly.domain.volume());
/// # Ok::<(), tessera_core::Error>(())
/// ```
pub fn generate(name: &str, given: &Params, control: Control) -> Result<(Assembly, Recipe)> {
    let recipe = resolve(name, given)?;
    let kind = Kind::from_name(&recipe.preset)?;
    if kind == Kind::AbeilleFlat {
        let p = Values(&recipe);
        let vault =
            crate::gat::abeille::flat_vault(p.count("n"), p.get("a"), p.get("thickness"), p.get("top"))?;
        return Ok((vault, recipe));
    }
    if kind.engine() == Engine::Gat {
        let (domain, skeletons, h, refine) = gat_input(&recipe)?;
        return Ok((crate::gat::build_with(domain, &skeletons, h, refine, control)?, recipe));
    }
    let input = site_input(&recipe)?;
    let assembly = loft::build(input.domain, &input.curves, &input.options, control)?;
    let p = Values(&recipe);
    let assembly = match kind {
        Kind::Grouped => {
            let (n, rows) = (p.count("n"), p.count("rows"));
            let groups: Vec<Vec<usize>> = (0..rows)
                .flat_map(|r| (0..n).step_by(2).map(move |i| vec![r * n + i, r * n + i + 1]))
                .collect();
            ops::merge_tiles(&assembly, &groups)?
        }
        Kind::Metamaterial => ops::walls(&assembly, p.get("wall")).map_err(|e| match e {
            Error::Input(reason) => {
                Error::Parameter { preset: recipe.preset.clone(), key: "wall".into(), reason }
            }
            other => other,
        })?,
        _ => assembly,
    };
    Ok((assembly, recipe))
}

/// The loft input of a recipe: domain, control curves and options (before the grouping of
/// `grouped` and the walls of `metamaterial`). The recipe is checked again ([`resolve`]), so
/// one read from a file is as safe as one just resolved.
pub fn site_input(recipe: &Recipe) -> Result<SiteInput> {
    let recipe = resolve(&recipe.preset, &recipe.params)?;
    let kind = Kind::from_name(&recipe.preset)?;
    let p = Values(&recipe);
    let t = p.get("thickness");
    let (domain, curves) = match kind {
        Kind::HexQuadHex | Kind::Grouped => hex_rows(p.count("n"), p.count("rows"), p.get("a"), t, |_| 0.5)?,
        Kind::PentQuadPent => pent_quad_pent(p.count("nx"), p.count("ny"), p.get("cell"), t)?,
        Kind::Scutoid => scutoid(p.count("n"), p.count("rows"), p.get("a"), p.get("pull"), t)?,
        Kind::P4 => p4(&p, t)?,
        Kind::P4g => p4g(p.count("nx"), p.count("ny"), p.get("cell"), p.get("fold") == 1.0, t)?,
        Kind::Hermite => {
            hermite(p.count("n"), p.count("rows"), p.get("a"), p.get("amplitude"), p.count("control"), t)?
        }
        Kind::Graded => {
            let (rows, lo, hi) = (p.count("rows"), p.get("shift_min"), p.get("shift_max"));
            let last = (rows - 1).max(1) as f64;
            hex_rows(p.count("n"), rows, p.get("a"), t, |r| lo + (hi - lo) * r as f64 / last)?
        }
        Kind::Metamaterial => {
            let (nx, ny, size) = (p.count("nx"), p.count("ny"), p.get("size"));
            if p.get("base") == 0.0 {
                hex_rows(nx, ny, size, t, |_| 0.5)?
            } else {
                pent_quad_pent(nx, ny, size, t)?
            }
        }
        Kind::Pa2d | Kind::Tw2d | Kind::Pa3d | Kind::Satin | Kind::AbeilleFlat => {
            return Err(Error::Input(format!(
                "preset '{}' is a Generalized Abeille preset: it has skeletons, not control curves \
                 (see preset::gat_input)",
                recipe.preset
            )))
        }
    };
    let options = LoftOptions {
        tolerance: Some(p.get("tolerance")),
        min_layers: p.count("layers"),
        ..LoftOptions::default()
    };
    Ok(SiteInput { domain, curves, options, skeletons: None })
}

/// Typed access to a resolved recipe (every key is present).
struct Values<'a>(&'a Recipe);

impl Values<'_> {
    fn get(&self, key: &str) -> f64 {
        self.0.params.get(key).copied().unwrap_or(f64::NAN)
    }

    fn count(&self, key: &str) -> usize {
        self.get(key) as usize
    }
}

/// Row spacing of a hexagonal lattice of spacing `a`.
fn row_spacing(a: f64) -> f64 {
    a * 3f64.sqrt() / 2.0
}

/// `n` sites per row, `rows` rows of a hexagonal lattice of spacing `a` (docs/presets.md,
/// hex-quad-hex): site `i` of row `r` is site `r n + i`, on the straight line
/// `x(z) = i a + s_r a z / T` (even `r`) or `x(z) = i a + a/2 - s_r a z / T` (odd `r`),
/// `y = r a sqrt(3)/2`, where `s_r = shift(r)` (`0.5`: hex-quad-hex).
fn hex_rows(
    n: usize,
    rows: usize,
    a: f64,
    t: f64,
    shift: impl Fn(usize) -> f64,
) -> Result<(Domain, Vec<ControlCurve>)> {
    let h = row_spacing(a);
    let domain = Domain::new(n as f64 * a, rows as f64 * h, t)?;
    let mut curves = Vec::with_capacity(n * rows);
    for r in 0..rows {
        let s = shift(r) * a;
        let y = r as f64 * h;
        for i in 0..n {
            let x = i as f64 * a;
            let (bottom, top) = if r % 2 == 0 { (x, x + s) } else { (x + 0.5 * a, x + 0.5 * a - s) };
            curves.push(ControlCurve::line(DVec2::new(bottom, y), DVec2::new(top, y), t));
        }
    }
    Ok((domain, curves))
}

/// The four snub square tiling vertices of the unit cell (docs/presets.md, pent-quad-pent): the
/// corners of a square of circumradius `(sqrt(3) - 1) / 2` about the origin at 60, 150, 240
/// and 330 degrees, wrapped into the cell.
fn snub_square_vertices() -> [DVec2; 4] {
    let rho = (3f64.sqrt() - 1.0) / 2.0;
    [60.0f64, 150.0, 240.0, 330.0].map(|deg| {
        let p = rho * DVec2::new(deg.to_radians().cos(), deg.to_radians().sin());
        p - p.floor()
    })
}

/// The 2x2 grid of the unit cell, the mid-height quad layer of the Cairo lofts.
const GRID: [DVec2; 4] =
    [DVec2::new(0.25, 0.25), DVec2::new(0.75, 0.25), DVec2::new(0.75, 0.75), DVec2::new(0.25, 0.75)];

/// Cairo pent-quad-pent (docs/presets.md): per unit cell of side `cell`, each snub square vertex
/// matched to its nearest grid point `g` (offset `d`) moves on `p(z) = g + d (1 - 2 z / T)`.
/// Cells `nx x ny`, row by row, four sites each.
fn pent_quad_pent(nx: usize, ny: usize, cell: f64, t: f64) -> Result<(Domain, Vec<ControlCurve>)> {
    let domain = Domain::new(nx as f64 * cell, ny as f64 * cell, t)?;
    let unit = DVec2::ONE;
    let lines: Vec<(DVec2, DVec2)> = snub_square_vertices()
        .into_iter()
        .map(|s| {
            let (g, d) = GRID
                .iter()
                .map(|&g| (g, layer::nearest_image(s - g, unit)))
                .min_by(|a, b| a.1.length().total_cmp(&b.1.length()))
                .expect("the grid has four points");
            (g + d, g - d)
        })
        .collect();
    let mut curves = Vec::with_capacity(4 * nx * ny);
    for iy in 0..ny {
        for ix in 0..nx {
            let origin = DVec2::new(ix as f64, iy as f64);
            for &(bottom, top) in &lines {
                curves.push(ControlCurve::line((origin + bottom) * cell, (origin + top) * cell, t));
            }
        }
    }
    Ok((domain, curves))
}

/// The sites `(i, j, l, m)` of the scutoid's T1 transition in a hex lattice of `n x rows`:
/// `i, j` neighbours in an even row, `l, m` the sites of the rows above and below between them.
fn scutoid_sites(n: usize, rows: usize) -> [usize; 4] {
    let r0 = rows / 2 - (rows / 2) % 2;
    let k = (n - 1) / 2;
    [r0 * n + k, r0 * n + k + 1, (r0 + 1) * n + k, (r0 - 1) * n + k]
}

/// A static hexagonal lattice (docs/presets.md, scutoid) except for one T1 transition: `i` and `j`
/// move `pull a` apart along their row and `l`, `m` `pull a` towards each other, linearly in z.
fn scutoid(n: usize, rows: usize, a: f64, pull: f64, t: f64) -> Result<(Domain, Vec<ControlCurve>)> {
    let (domain, mut curves) = hex_rows(n, rows, a, t, |_| 0.0)?;
    let [i, j, l, m] = scutoid_sites(n, rows);
    let moves = [(i, DVec2::new(-pull * a, 0.0)), (j, DVec2::new(pull * a, 0.0))]
        .into_iter()
        .chain([(l, DVec2::new(0.0, -pull * a)), (m, DVec2::new(0.0, pull * a))]);
    for (site, delta) in moves {
        let p = curves[site].eval(0.0, t);
        curves[site] = ControlCurve::line(p, p + delta, t);
    }
    Ok((domain, curves))
}

/// p4 orbits of `(x, y)` at `0` and `T` and `(x2, y2)` at `T / 2` (fractions of the p4 cell),
/// matched in order (one operation per curve, so every layer keeps the symmetry).
fn p4(p: &Values, t: f64) -> Result<(Domain, Vec<ControlCurve>)> {
    let (cells, size) = (p.count("cells"), p.get("size"));
    let domain = Domain::new(size, size, t)?;
    let cell = size / cells as f64;
    let orbit = |z: f64, x: f64, y: f64| {
        layer::group_layer(z, Group::P4, &[DVec2::new(x, y) * cell], &domain, [cells, cells])
    };
    let stack = LayerStack {
        layers: vec![
            orbit(0.0, p.get("x"), p.get("y"))?,
            orbit(0.5 * t, p.get("x2"), p.get("y2"))?,
            orbit(t, p.get("x"), p.get("y"))?,
        ],
        matching: Matching::InOrder,
        interpolation: Interpolation::Linear,
    };
    let curves = stack.curves(&domain)?;
    Ok((domain, curves))
}

/// The snub square vertices as the p4g orbit of `(x0, 1/2 - x0)`, `x0 = (sqrt(3) - 1) / 4` (on
/// the mirror `x + y = 1/2`) at `0`, the square grid (the orbit of `(1/4, 1/4)`) at `T / 2`,
/// and at `T` the mirrored snub square vertices (the orbit of `(1/2 - x0, x0)`) or, folded,
/// the bottom ones again; nearest matching.
fn p4g(nx: usize, ny: usize, cell: f64, fold: bool, t: f64) -> Result<(Domain, Vec<ControlCurve>)> {
    let domain = Domain::new(nx as f64 * cell, ny as f64 * cell, t)?;
    let x0 = (3f64.sqrt() - 1.0) / 4.0;
    let snub = [DVec2::new(x0, 0.5 - x0) * cell];
    let mirrored = [DVec2::new(0.5 - x0, x0) * cell];
    let grid = [DVec2::splat(0.25) * cell];
    let layer = |z: f64, motif: &[DVec2]| layer::group_layer(z, Group::P4g, motif, &domain, [nx, ny]);
    let top = if fold { &snub } else { &mirrored };
    let stack = LayerStack {
        layers: vec![layer(0.0, &snub)?, layer(0.5 * t, &grid)?, layer(t, top)?],
        matching: Matching::Nearest,
        interpolation: Interpolation::Linear,
    };
    let curves = stack.curves(&domain)?;
    Ok((domain, curves))
}

/// A hexagonal lattice (as [`hex_rows`] at rest) whose rows move sideways through `control`
/// evenly spaced control layers with offsets `0, +A, -A, +A, ..., 0` (`A = amplitude a`; odd
/// rows the opposite way), joined by Hermite curves with finite-difference tangents.
fn hermite(
    n: usize,
    rows: usize,
    a: f64,
    amplitude: f64,
    control: usize,
    t: f64,
) -> Result<(Domain, Vec<ControlCurve>)> {
    let (domain, rest) = hex_rows(n, rows, a, t, |_| 0.0)?;
    let base: Vec<DVec2> = rest.iter().map(|c| c.eval(0.0, t)).collect();
    let last = control - 1;
    let layers: Vec<ControlLayer> = (0..control)
        .map(|k| {
            let offset = if k == 0 || k == last {
                0.0
            } else if k % 2 == 1 {
                amplitude * a
            } else {
                -amplitude * a
            };
            let points = base
                .iter()
                .enumerate()
                .map(|(s, &p)| p + DVec2::new(if (s / n) % 2 == 0 { offset } else { -offset }, 0.0))
                .collect();
            ControlLayer::new(t * k as f64 / last as f64, points)
        })
        .collect();
    let stack = LayerStack { layers, matching: Matching::InOrder, interpolation: Interpolation::Hermite };
    let curves = stack.curves(&domain)?;
    Ok((domain, curves))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_have_unique_names_and_valid_defaults() {
        let specs = presets();
        assert_eq!(specs.len(), KINDS.len());
        let mut names: Vec<&str> = specs.iter().map(|s| s.name).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), specs.len());
        for spec in &specs {
            let loft = spec.engine == Engine::Loft;
            assert_eq!(spec.params.iter().any(|p| p.key == "tolerance"), loft, "{}", spec.name);
            assert_eq!(spec.params.iter().any(|p| p.key == "layers"), loft, "{}", spec.name);
            for p in &spec.params {
                assert!(p.min <= p.default && p.default <= p.max, "{} {}", spec.name, p.key);
                assert!(!p.integer || p.default.fract() == 0.0, "{} {}", spec.name, p.key);
                assert!(!p.doc.is_empty());
            }
            let recipe = resolve(spec.name, &Params::new()).expect("defaults resolve");
            assert_eq!(recipe.params.len(), spec.params.len());
        }
    }

    /// The step hosts give their spin boxes agrees with the rules `resolve` applies: from the
    /// default, one step up is accepted and one unit up is refused exactly for even counts.
    #[test]
    fn steps_agree_with_the_validation_rules() {
        // Rules that depend on another parameter keep the step 1 (see `ParamSpec::step`).
        let conditional = [("metamaterial", "ny")];
        for spec in presets() {
            for p in &spec.params {
                match (p.integer, p.step) {
                    (false, step) => assert_eq!(step, 0.0, "{} {}", spec.name, p.key),
                    (true, step) => {
                        assert!(step == 1.0 || step == 2.0, "{} {}", spec.name, p.key);
                        if step == 2.0 {
                            assert!(p.default % 2.0 == 0.0 && p.min % 2.0 == 0.0, "{} {}", spec.name, p.key);
                        }
                        if conditional.contains(&(spec.name, p.key)) {
                            assert_eq!(step, 1.0, "{} {}", spec.name, p.key);
                            continue;
                        }
                        let at = |value: f64| {
                            let given: Params = [(p.key.to_string(), value)].into_iter().collect();
                            resolve(spec.name, &given).is_ok()
                        };
                        if p.default + step <= p.max {
                            assert!(at(p.default + step), "{} {}: one step up is refused", spec.name, p.key);
                        }
                        if step == 2.0 {
                            assert!(
                                !at(p.default + 1.0),
                                "{} {}: an odd value is accepted",
                                spec.name,
                                p.key
                            );
                        } else if p.default + 1.0 <= p.max {
                            assert!(at(p.default + 1.0), "{} {}: needs step 2", spec.name, p.key);
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn pent_quad_pent_offsets_match_the_definition() {
        let (_, curves) = pent_quad_pent(1, 1, 1.0, 1.0).expect("valid");
        for c in &curves {
            let d = c.eval(0.0, 1.0) - c.eval(0.5, 1.0);
            assert!((d.abs() - DVec2::splat(0.0670)).abs().max_element() < 1e-4, "{d}");
            assert!((c.eval(1.0, 1.0) - c.eval(0.5, 1.0) + d).length() < 1e-12);
        }
    }

    #[test]
    fn p4g_curves_are_the_cairo_lines() {
        let (_, cairo) = pent_quad_pent(2, 1, 1.5, 1.0).expect("valid");
        for fold in [false, true] {
            let (_, curves) = p4g(2, 1, 1.5, fold, 1.0).expect("valid");
            assert_eq!(curves.len(), 8);
            for c in &curves {
                let (b, m, t) = (c.eval(0.0, 1.0), c.eval(0.5, 1.0), c.eval(1.0, 1.0));
                let twin =
                    cairo.iter().find(|k| (k.eval(0.0, 1.0) - b).length() < 1e-12).expect("a Cairo line");
                assert!((twin.eval(0.5, 1.0) - m).length() < 1e-12, "through its grid point");
                let top = if fold { b } else { twin.eval(1.0, 1.0) };
                assert!((top - t).length() < 1e-12, "fold {fold}: top {t} vs {top}");
            }
        }
    }

    #[test]
    fn scutoid_sites_are_neighbours() {
        for (n, rows) in [(3, 4), (4, 4), (5, 6), (8, 8)] {
            let [i, j, l, m] = scutoid_sites(n, rows);
            assert_eq!(i / n, j / n);
            assert_eq!(j, i + 1);
            assert_eq!(l / n, i / n + 1);
            assert_eq!(m / n + 1, i / n);
            assert_eq!((i / n) % 2, 0);
        }
    }
}
