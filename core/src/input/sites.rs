//! Sites files: the JSON a user writes to describe the control curves of a Delaunay Loft,
//! either curve by curve or as a [`LayerStack`] of control layers (thesis 3.2.1.2, 3.4.2).
//!
//! # Schema
//!
//! ```text
//! {
//!   "domain": {"size": [W, H, T]},          required: periodic W x H, thickness T
//!
//!   exactly one of "curves", "layers", "skeletons" and "weave":
//!   "curves": [                             one control curve per site, unwrapped coordinates
//!     {"points": [[x, y, z], ...],          z strictly increasing from 0 to T
//!      "interpolation": "linear",           optional: "linear" (default) or "hermite"
//!      "tangents": [[dx, dy], ...]},        optional, hermite only: dx/dz, dy/dz per point
//!     {"cosine": {"centre": [x, y], "amplitude": [ax, ay], "cycles": c, "phase": p}},
//!     {"circular": {"centre": [x, y], "radius": r, "turns": n, "phase": p}}
//!   ],
//!   "layers": [                             control layers, z strictly increasing from 0 to T
//!     {"z": z, "group": "p6", "motif": [[x, y], ...], "repeat": [nx, ny]},
//!     {"z": z, "points": [[x, y], ...]}
//!   ],
//!   "matching": "in_order",                 layers only, optional: "in_order" (default) or "nearest"
//!   "interpolation": "linear",              layers only, optional: "linear" (default) or "hermite"
//!
//!   "skeletons": [                          Generalized Abeille Tiles (3D Voronoi, thesis ch. 4):
//!     {"segments": [[[x,y,z],[x,y,z]], ...], one tile per skeleton, unwrapped coordinates,
//!      "polylines": [[[x,y,z], ...], ...],   0 <= z <= T; any of the three lists
//!      "triangles": [[[x,y,z],[x,y,z],[x,y,z]], ...]}
//!   ],
//!   "weave": {"matrix": [[1,0],[0,1]],      GATs of a weave: one tile per crossing, cells of
//!             "join": "V",                  side W / columns = H / rows; join "T" (default),
//!             "bar": 0.8, "inset": 0.1,     "V" or "triangles"; bar (in a), inset (in T),
//!             "angle": 90},                 V angle (degrees), all optional (crate::input::weave)
//!   "spacing": h,                           skeletons and weave: sampling spacing (required)
//!   "refine": false,                        skeletons and weave: vertices onto the exact locus
//!
//!   "tolerance": t,                         optional: largest Voronoi vertex path deviation
//!                                           from its chord, domain units (default 1e-3 x spacing)
//!   "min_layers": n                         optional: initial uniform layers (default 4)
//! }
//! ```
//!
//! - Curves: `cosine` is `centre + amplitude * cos(2 pi cycles z / T + phase)` per axis;
//!   `circular` is the helix `centre + radius (cos a, sin a)`, `a = phase + 2 pi turns z / T`;
//!   `phase` (radians) may be left out (`0`). Curves may leave the fundamental rectangle: the
//!   domain is a torus in x and y.
//! - Layers: a group layer is the orbit of `motif` under the wallpaper `group` (any of the 17,
//!   case-insensitive: p1 p2 pm pg cm pmm pmg pgg cmm p4 p4m p4g p3 p3m1 p31m p6 p6m) acting on
//!   the cell `W / nx x H / ny`, repeated `repeat = [nx, ny]` times (default `[1, 1]`); motif
//!   points are in domain units. Square groups need a square cell, hexagonal groups a cell of
//!   aspect `1 : sqrt(3)`. Every layer needs the same number of points: groups of different
//!   orders meet at the least common multiple (three p4 motif points and one p6 motif point
//!   both give 12). `"in_order"` joins point `k` of every layer into curve `k`; `"nearest"`
//!   joins each point to its partner in the next layer under the assignment with the least
//!   total squared displacement on the torus. Orbits of one group, cell and motif size in
//!   every layer, in order, move with their group elements (the motif's step taken shortest
//!   modulo the group's lattice; [`LayerStack::curves`]), so the curves keep the symmetry.
//! - Unknown fields are errors. Numbers must be finite (JSON has no NaN; `1e999` is out of
//!   range).
//!
//! Example, the hexagon-quad-hexagon loft of two sites per row (thesis 3.5.2):
//!
//! ```json
//! {"domain": {"size": [2.0, 1.7320508075688772, 1.0]},
//!  "curves": [{"points": [[0.0, 0.0, 0.0], [0.5, 0.0, 1.0]]},
//!             {"points": [[1.0, 0.0, 0.0], [1.5, 0.0, 1.0]]},
//!             {"points": [[0.5, 0.8660254037844386, 0.0], [0.0, 0.8660254037844386, 1.0]]},
//!             {"points": [[1.5, 0.8660254037844386, 0.0], [1.0, 0.8660254037844386, 1.0]]}]}
//! ```
//!
//! # Errors
//!
//! Schema violations (malformed JSON, unknown or missing fields, wrong types, numbers out of
//! range) are [`Error::Input`] with the JSON path of the offending value
//! (`curves[2].points[1][0]: number out of range at line 4 column 31`). Then the content is
//! checked: [`Error::Domain`], [`Error::Curve`] naming the curve (not spanning `0..T`, turning
//! back in z), [`Error::Layer`] naming the layer, [`Error::UnknownGroup`] inside a layer
//! error, [`Error::CoincidentSites`] naming both curves that meet, [`Error::Input`] for the
//! rest (both or neither of `curves` and `layers`, empty lists, bad `tolerance`).

use std::path::Path;

use glam::{DVec2, DVec3};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::input::check_separation;
use crate::input::layer::{self, ControlLayer, LayerStack, Matching};
use crate::input::wallpaper::Group;
use crate::input::weave::{Crossing, Join, WeaveMatrix};
use crate::input::Domain;
use crate::input::LoftOptions;
use crate::input::Skeleton;
use crate::input::{ControlCurve, Interpolation};

/// A sites file as written (see the module docs for the schema).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SitesFile {
    /// The fundamental domain.
    pub domain: DomainSpec,
    /// The control curves (or give `layers`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub curves: Option<Vec<CurveSpec>>,
    /// The control layers (or give `curves`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub layers: Option<Vec<LayerSpec>>,
    /// How the points of consecutive layers are matched (layers only; default in order).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub matching: Option<Matching>,
    /// How curves through the layers interpolate (layers only; default linear).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub interpolation: Option<Interpolation>,
    /// Voronoi vertex path tolerance in domain units ([`LoftOptions::tolerance`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tolerance: Option<f64>,
    /// Initial uniform layers ([`LoftOptions::min_layers`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min_layers: Option<usize>,
    /// Skeletons of Generalized Abeille Tiles (or give `curves`, `layers` or `weave`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub skeletons: Option<Vec<SkeletonSpec>>,
    /// A weave whose crossings become Generalized Abeille Tiles.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub weave: Option<WeaveSpec>,
    /// Sampling spacing `h` of skeletons and weaves.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spacing: Option<f64>,
    /// Skeletons and weaves: move interface vertices onto the exact equidistant locus
    /// ([`crate::gat::build_with`]; default `false`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub refine: Option<bool>,
}

/// One entry of `skeletons`: segments, polylines and triangles of one site.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SkeletonSpec {
    /// Segments `[a, b]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub segments: Option<Vec<[[f64; 3]; 2]>>,
    /// Polylines, each at least two points.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub polylines: Option<Vec<Vec<[f64; 3]>>>,
    /// Filled triangles `[a, b, c]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub triangles: Option<Vec<[[f64; 3]; 3]>>,
}

/// `weave`: a binary matrix and the shape of its crossing skeletons ([`crate::input::weave`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WeaveSpec {
    /// Rows of 0s and 1s, `1` where the warp is over the weft.
    pub matrix: Vec<Vec<i64>>,
    /// `"T"` (default), `"V"` or `"triangles"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub join: Option<String>,
    /// Bar length in units of the crossing cell (default 0.8).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bar: Option<f64>,
    /// Distance of the bars from the faces in units of `T` (default 0.1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inset: Option<f64>,
    /// V opening angle in degrees (default 90).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub angle: Option<f64>,
}

/// Checked skeletons and their sampling spacing: what [`crate::gat::build`] takes.
#[derive(Clone, Debug, PartialEq)]
pub struct SkeletonInput {
    /// One skeleton per tile.
    pub skeletons: Vec<Skeleton>,
    /// Sampling spacing `h`.
    pub spacing: f64,
    /// Refine the interfaces onto the exact equidistant locus.
    pub refine: bool,
}

/// `{"size": [W, H, T]}`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DomainSpec {
    /// `[W, H, T]`.
    pub size: [f64; 3],
}

/// One entry of `curves`: exactly one of `points`, `cosine` and `circular`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CurveSpec {
    /// Control points `[x, y, z]`, `z` strictly increasing from `0` to `T`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub points: Option<Vec<[f64; 3]>>,
    /// How the points are joined (default linear).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub interpolation: Option<Interpolation>,
    /// Hermite tangents `dx/dz, dy/dz`, one per point.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tangents: Option<Vec<[f64; 2]>>,
    /// A cosine curve.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cosine: Option<CosineSpec>,
    /// A circular helix.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub circular: Option<CircularSpec>,
}

/// `centre + amplitude * cos(2 pi cycles z / T + phase)`, per axis ([`ControlCurve::Cosine`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CosineSpec {
    /// Centre line `[x, y]`.
    pub centre: [f64; 2],
    /// Amplitude per axis.
    pub amplitude: [f64; 2],
    /// Periods over the thickness.
    pub cycles: f64,
    /// Phase in radians (default 0).
    #[serde(default)]
    pub phase: f64,
}

/// `centre + radius (cos a, sin a)`, `a = phase + 2 pi turns z / T` ([`ControlCurve::Circular`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CircularSpec {
    /// Axis `[x, y]`.
    pub centre: [f64; 2],
    /// Radius (>= 0).
    pub radius: f64,
    /// Turns over the thickness (negative: clockwise).
    pub turns: f64,
    /// Start angle in radians (default 0).
    #[serde(default)]
    pub phase: f64,
}

/// One entry of `layers`: `z` and either `group` + `motif` (+ `repeat`) or `points`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LayerSpec {
    /// Height of the layer.
    pub z: f64,
    /// Wallpaper group name (`"p4g"`, case-insensitive).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub group: Option<String>,
    /// Motif points of the group, domain units.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub motif: Option<Vec<[f64; 2]>>,
    /// Cells of the group in x and y (default `[1, 1]`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub repeat: Option<[usize; 2]>,
    /// Explicit sites `[x, y]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub points: Option<Vec<[f64; 2]>>,
}

/// A checked sites file: what [`crate::loft::build`] takes.
#[derive(Clone, Debug, PartialEq)]
pub struct SiteInput {
    /// The fundamental domain.
    pub domain: Domain,
    /// The control curves, validated and pairwise apart.
    pub curves: Vec<ControlCurve>,
    /// Loft options with the file's `tolerance` and `min_layers`.
    pub options: LoftOptions,
    /// Skeletons of Generalized Abeille Tiles instead of curves (`curves` is then empty).
    pub skeletons: Option<SkeletonInput>,
}

/// Parse and check a sites file (schema in the module docs).
pub fn parse(json: &str) -> Result<SiteInput> {
    let file: SitesFile = serde_json::from_str(json).map_err(|e| schema_error(json, &e))?;
    file.input()
}

/// Read, parse and check a sites file.
pub fn load(path: &Path) -> Result<SiteInput> {
    let json = std::fs::read_to_string(path)
        .map_err(|e| Error::Input(format!("cannot read {}: {e}", path.display())))?;
    parse(&json)
}

impl SitesFile {
    /// Check the file's content and build its control curves.
    pub fn input(&self) -> Result<SiteInput> {
        let [w, h, t] = self.domain.size;
        let domain = Domain::new(w, h, t)?;
        if self.skeletons.is_some() || self.weave.is_some() {
            return self.skeleton_input(domain);
        }
        if self.spacing.is_some() || self.refine.is_some() {
            let key = if self.spacing.is_some() { "spacing" } else { "refine" };
            return Err(Error::Input(format!("\"{key}\" belongs to \"skeletons\" and \"weave\"")));
        }
        let curves = match (&self.curves, &self.layers) {
            (Some(_), Some(_)) => {
                return Err(Error::Input("give either \"curves\" or \"layers\", not both".into()));
            }
            (None, None) => {
                return Err(Error::Input(
                    "give \"curves\" or \"layers\" (Delaunay Lofts), or \"skeletons\" or \"weave\" \
                     (Generalized Abeille Tiles)"
                        .into(),
                ))
            }
            (Some(curves), None) => {
                for key in
                    [("matching", self.matching.is_some()), ("interpolation", self.interpolation.is_some())]
                {
                    if key.1 {
                        return Err(Error::Input(format!(
                            "\"{}\" belongs to \"layers\"; with \"curves\", give each curve its own interpolation",
                            key.0
                        )));
                    }
                }
                let curves =
                    curves.iter().enumerate().map(|(k, c)| c.curve(k)).collect::<Result<Vec<_>>>()?;
                if curves.is_empty() {
                    return Err(Error::Input("\"curves\" is empty: give at least one control curve".into()));
                }
                check_separation(&curves, &domain)?;
                curves
            }
            (None, Some(layers)) => self.layer_curves(layers, &domain)?,
        };
        let mut options = LoftOptions::default();
        if let Some(tolerance) = self.tolerance {
            if !(tolerance.is_finite() && tolerance > 0.0) {
                return Err(Error::Input(format!("\"tolerance\" = {tolerance} must be finite and > 0")));
            }
            options.tolerance = Some(tolerance);
        }
        if let Some(min_layers) = self.min_layers {
            if min_layers == 0 || min_layers > options.max_layers {
                return Err(Error::Input(format!(
                    "\"min_layers\" = {min_layers} must be between 1 and {}",
                    options.max_layers
                )));
            }
            options.min_layers = min_layers;
        }
        Ok(SiteInput { domain, curves, options, skeletons: None })
    }

    /// The skeletons (or weave) of the file, checked.
    fn skeleton_input(&self, domain: Domain) -> Result<SiteInput> {
        let given = [
            ("curves", self.curves.is_some()),
            ("layers", self.layers.is_some()),
            ("matching", self.matching.is_some()),
            ("interpolation", self.interpolation.is_some()),
            ("tolerance", self.tolerance.is_some()),
            ("min_layers", self.min_layers.is_some()),
        ];
        if let Some((key, _)) = given.iter().find(|g| g.1) {
            return Err(Error::Input(format!(
                "\"{key}\" belongs to Delaunay Lofts; it cannot be combined with \"skeletons\" or \"weave\""
            )));
        }
        let spacing = self.spacing.ok_or_else(|| {
            Error::Input("\"spacing\" is missing: give the sampling spacing h of the skeletons".into())
        })?;
        if !(spacing.is_finite() && spacing > 0.0) {
            return Err(Error::Input(format!("\"spacing\" = {spacing} must be finite and > 0")));
        }
        let skeletons = match (&self.skeletons, &self.weave) {
            (Some(_), Some(_)) => {
                return Err(Error::Input("give either \"skeletons\" or \"weave\", not both".into()))
            }
            (Some(specs), None) => {
                if specs.is_empty() {
                    return Err(Error::Input("\"skeletons\" is empty: give at least one skeleton".into()));
                }
                specs.iter().map(SkeletonSpec::skeleton).collect()
            }
            (None, Some(w)) => w.skeletons(&domain)?,
            (None, None) => return Err(Error::Input("give \"skeletons\" or \"weave\"".into())),
        };
        for (i, s) in skeletons.iter().enumerate() {
            s.validate(i, &domain)?;
        }
        Ok(SiteInput {
            domain,
            curves: Vec::new(),
            options: LoftOptions::default(),
            skeletons: Some(SkeletonInput { skeletons, spacing, refine: self.refine.unwrap_or(false) }),
        })
    }

    fn layer_curves(&self, specs: &[LayerSpec], domain: &Domain) -> Result<Vec<ControlCurve>> {
        if specs.is_empty() {
            return Err(Error::Input(
                "\"layers\" is empty: give at least the layers at z = 0 and z = T".into(),
            ));
        }
        let mut layers = Vec::with_capacity(specs.len());
        let mut origins: Vec<Option<(Group, usize)>> = Vec::with_capacity(specs.len());
        for (index, spec) in specs.iter().enumerate() {
            let (layer, origin) = spec.layer(index, domain)?;
            layers.push(layer);
            origins.push(origin);
        }
        // The stack checks counts too; here the groups are known, so the advice is specific.
        let first = layers[0].points.len();
        if let Some(index) = layers.iter().position(|l| l.points.len() != first) {
            let describe = |o: Option<(Group, usize)>| o.map(|(g, m)| (g.name(), m));
            return Err(layer::count_mismatch(
                index,
                layers[index].points.len(),
                first,
                describe(origins[index]),
                describe(origins[0]),
            ));
        }
        let stack = LayerStack {
            layers,
            matching: self.matching.unwrap_or_default(),
            interpolation: self.interpolation.unwrap_or_default(),
        };
        stack.curves(domain)
    }
}

impl SkeletonSpec {
    fn skeleton(&self) -> Skeleton {
        let mut s = Skeleton::default();
        for seg in self.segments.iter().flatten() {
            s.segments.push([seg[0].into(), seg[1].into()]);
        }
        for line in self.polylines.iter().flatten() {
            let points: Vec<DVec3> = line.iter().map(|&p| p.into()).collect();
            s.segments.extend(Skeleton::polyline(&points).segments);
        }
        for t in self.triangles.iter().flatten() {
            s.triangles.push([t[0].into(), t[1].into(), t[2].into()]);
        }
        s
    }
}

impl WeaveSpec {
    fn skeletons(&self, domain: &Domain) -> Result<Vec<Skeleton>> {
        let matrix = WeaveMatrix::new(&self.matrix)?;
        let a = domain.width() / matrix.cols() as f64;
        let ay = domain.height() / matrix.rows() as f64;
        if (a - ay).abs() > 1e-9 * a {
            return Err(Error::Input(format!(
                "weave: the crossing cells must be square: W / columns = {a} but H / rows = {ay}"
            )));
        }
        let join = match self.join.as_deref().unwrap_or("T") {
            "T" | "t" => Join::T,
            "V" | "v" => Join::V,
            "triangles" => Join::Triangles,
            other => {
                return Err(Error::Input(format!(
                    "weave.join: '{other}' is not \"T\", \"V\" or \"triangles\""
                )))
            }
        };
        let crossing = Crossing {
            cell: a,
            thickness: domain.thickness(),
            bar: self.bar.unwrap_or(0.8),
            inset: self.inset.unwrap_or(0.1),
            angle: self.angle.unwrap_or(90.0),
            join,
        };
        Ok(crate::input::weave::skeletons(&matrix, [1, 1], &crossing)?.1)
    }
}

impl CurveSpec {
    /// The curve of entry `index`, checked on its own.
    fn curve(&self, index: usize) -> Result<ControlCurve> {
        let name = |field: &str| format!("curves[{index}].{field}");
        let kinds = [self.points.is_some(), self.cosine.is_some(), self.circular.is_some()];
        if kinds.iter().filter(|&&k| k).count() != 1 {
            return Err(Error::Input(format!(
                "curves[{index}]: give exactly one of \"points\", \"cosine\" and \"circular\""
            )));
        }
        if self.points.is_none() {
            if let Some(field) =
                [("interpolation", self.interpolation.is_some()), ("tangents", self.tangents.is_some())]
                    .iter()
                    .find(|f| f.1)
            {
                return Err(Error::Input(format!("{}: only \"points\" curves have it", name(field.0))));
            }
        }
        if let Some(points) = &self.points {
            return Ok(ControlCurve::Points {
                points: points.iter().map(|&p| DVec3::from(p)).collect(),
                interpolation: self.interpolation.unwrap_or_default(),
                tangents: self.tangents.as_ref().map(|t| t.iter().map(|&v| DVec2::from(v)).collect()),
            });
        }
        if let Some(c) = &self.cosine {
            return Ok(ControlCurve::Cosine {
                centre: c.centre.into(),
                amplitude: c.amplitude.into(),
                cycles: c.cycles,
                phase: c.phase,
            });
        }
        match &self.circular {
            Some(c) => Ok(ControlCurve::Circular {
                centre: c.centre.into(),
                radius: c.radius,
                turns: c.turns,
                phase: c.phase,
            }),
            None => Err(Error::Input(format!("curves[{index}]: no curve"))),
        }
    }
}

impl LayerSpec {
    /// The control layer of entry `index` and, for a group layer, its group and motif size.
    fn layer(&self, index: usize, domain: &Domain) -> Result<(ControlLayer, Option<(Group, usize)>)> {
        let bad = |reason: String| Error::Layer { index, reason };
        match (&self.points, &self.group, &self.motif) {
            (Some(points), None, None) => {
                if self.repeat.is_some() {
                    return Err(bad("\"repeat\" belongs to group layers (\"group\" and \"motif\")".into()));
                }
                Ok((ControlLayer::new(self.z, points.iter().map(|&p| DVec2::from(p)).collect()), None))
            }
            (None, Some(name), Some(motif)) => {
                let group = Group::from_name(name).map_err(|e| bad(e.to_string()))?;
                let motif: Vec<DVec2> = motif.iter().map(|&p| DVec2::from(p)).collect();
                let layer = layer::group_layer(self.z, group, &motif, domain, self.repeat.unwrap_or([1, 1]))
                    .map_err(|e| match e {
                        Error::Input(m) => bad(m),
                        other => other,
                    })?;
                Ok((layer, Some((group, motif.len()))))
            }
            (None, Some(_), None) => Err(bad("a group layer needs a \"motif\"".into())),
            (None, None, Some(_)) => Err(bad("a \"motif\" needs a \"group\"".into())),
            (None, None, None) => Err(bad("give \"points\", or \"group\" and \"motif\"".into())),
            (Some(_), _, _) => Err(bad("give \"points\" or \"group\" and \"motif\", not both".into())),
        }
    }
}

/// An [`Error::Input`] for a serde error, prefixed with the JSON path of the value it is about.
fn schema_error(json: &str, e: &serde_json::Error) -> Error {
    let path = json_path(json, e.line(), e.column());
    if path.is_empty() {
        Error::Input(e.to_string())
    } else {
        Error::Input(format!("{path}: {e}"))
    }
}

/// The path (`curves[2].points[1][0]`) of the value being read at `line`, `column` (1-based,
/// as serde_json reports them) of `json`.
fn json_path(json: &str, line: usize, column: usize) -> String {
    enum Frame {
        Object(Option<String>),
        Array(usize),
    }
    let mut stack: Vec<Frame> = Vec::new();
    let mut expect_key = false;
    let (mut l, mut c) = (1usize, 0usize);
    let mut chars = json.chars();
    let mut advance = |ch: char| {
        if ch == '\n' {
            l += 1;
            c = 0;
        } else {
            c += 1;
        }
        l > line || (l == line && c > column)
    };
    'scan: while let Some(ch) = chars.next() {
        if advance(ch) {
            break;
        }
        match ch {
            '{' => {
                stack.push(Frame::Object(None));
                expect_key = true;
            }
            '[' => {
                stack.push(Frame::Array(0));
                expect_key = false;
            }
            '}' | ']' => {
                stack.pop();
                expect_key = false;
            }
            ',' => match stack.last_mut() {
                Some(Frame::Array(i)) => *i += 1,
                Some(Frame::Object(key)) => {
                    *key = None;
                    expect_key = true;
                }
                None => {}
            },
            '"' => {
                let mut text = String::new();
                let mut escaped = false;
                let mut done = false;
                for ch in chars.by_ref() {
                    let stop = advance(ch);
                    if escaped {
                        escaped = false;
                        text.push(ch);
                    } else if ch == '\\' {
                        escaped = true;
                    } else if ch == '"' {
                        done = true;
                    } else {
                        text.push(ch);
                    }
                    if done || stop {
                        if expect_key {
                            if let Some(Frame::Object(key)) = stack.last_mut() {
                                *key = Some(text.clone());
                            }
                            expect_key = false;
                        }
                        if stop {
                            break 'scan;
                        }
                        break;
                    }
                }
            }
            _ => {}
        }
    }
    let mut path = String::new();
    for frame in &stack {
        match frame {
            Frame::Object(Some(key)) => {
                if !path.is_empty() {
                    path.push('.');
                }
                path.push_str(key);
            }
            Frame::Object(None) => {}
            Frame::Array(i) => path.push_str(&format!("[{i}]")),
        }
    }
    path
}

#[cfg(test)]
mod tests {
    use super::*;

    fn input_error(json: &str) -> String {
        match parse(json) {
            Err(Error::Input(m)) => m,
            other => panic!("expected an input error, got {other:?}"),
        }
    }

    #[test]
    fn json_paths_name_the_value() {
        let json = "{\"curves\": [{\"points\": [[0, 0, 0]]}, {\"points\": [[1, 2, 3], [4, 5, 6]]}]}";
        let col = json.find('5').expect("a 5") + 1;
        assert_eq!(json_path(json, 1, col), "curves[1].points[1][1]");
        let json = "{\"a\": {\"b\\\"c\": [1,\n 2]}}";
        assert_eq!(json_path(json, 2, 2), "a.b\"c[1]");
        assert_eq!(json_path("{}", 1, 1), "");
    }

    #[test]
    fn schema_errors_name_the_path() {
        let m = input_error(r#"{"domain": {"size": [1, 1, 1]}, "curves": [{"pointz": []}]}"#);
        assert!(m.starts_with("curves[0].pointz: unknown field `pointz`"), "{m}");
        let m = input_error(r#"{"domain": {"size": [1, 1]}, "curves": []}"#);
        assert!(m.starts_with("domain.size: invalid length 2"), "{m}");
        let m = input_error(r#"{"curves": [{"points": [[0, 0, 0], [0, 0, 1]]}]}"#);
        assert!(m.starts_with("missing field `domain`"), "{m}");
        let m =
            input_error(r#"{"domain": {"size": [1, 1, 1]}, "layers": [{"z": 0, "points": [[0, 1e999]]}]}"#);
        assert!(m.starts_with("layers[0].points[0][1]: number out of range"), "{m}");
    }

    #[test]
    fn curve_entries_need_exactly_one_kind() {
        let m = input_error(
            r#"{"domain": {"size": [1, 1, 1]}, "curves": [{"points": [[0, 0, 0], [0, 0, 1]], "circular": {"centre": [0, 0], "radius": 0.1, "turns": 1}}]}"#,
        );
        assert!(m.contains("curves[0]") && m.contains("exactly one"), "{m}");
        let m = input_error(
            r#"{"domain": {"size": [1, 1, 1]}, "curves": [{"cosine": {"centre": [0, 0], "amplitude": [0, 0], "cycles": 1}, "interpolation": "hermite"}]}"#,
        );
        assert!(m.contains("curves[0].interpolation"), "{m}");
    }

    #[test]
    fn parametric_curves_parse() {
        let input = parse(
            r#"{"domain": {"size": [2, 1, 1]},
                "curves": [{"cosine": {"centre": [0.5, 0.5], "amplitude": [0.1, 0.0], "cycles": 1}},
                           {"circular": {"centre": [1.5, 0.5], "radius": 0.1, "turns": 0.5, "phase": 1.0}}],
                "tolerance": 0.01, "min_layers": 3}"#,
        )
        .expect("valid file");
        assert_eq!(input.curves.len(), 2);
        assert!(matches!(input.curves[0], ControlCurve::Cosine { phase, .. } if phase == 0.0));
        assert!(matches!(input.curves[1], ControlCurve::Circular { turns, .. } if turns == 0.5));
        assert_eq!(input.options.tolerance, Some(0.01));
        assert_eq!(input.options.min_layers, 3);
    }
}
