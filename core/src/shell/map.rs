//! The shell maps: a base surface `S(u, v)` with its unit normal, and the map of the flat
//! assembly's box onto the shell around it.

use std::f64::consts::{PI, TAU};
use std::fmt;
use std::path::Path;
use std::str::FromStr;
use std::sync::Arc;

use glam::{DMat3, DVec2, DVec3};

use super::surface::{SurfaceMap, UvSurface};
use crate::error::{Error, Result};
use crate::tiles::RigidMap;

/// Largest stretch (either way) of the tiles along a closed seam: a full turn joins the grid
/// to itself only when `n` domains of width `W` span the circumference `C` with
/// `1 / (1 + s) <= C / (n W) <= 1 + s`.
pub const MAX_SEAM_STRETCH: f64 = 0.10;

/// Which surface to tile, with its dimensions (lengths in the assembly's units, angles in
/// degrees as written, stored in radians).
#[derive(Clone, Debug, PartialEq)]
pub enum ShellKind {
    /// A circular cylinder about the y axis, the crown at the top (`z` up): the grid's x runs
    /// around it, its y along the axis. `angle` is the arc (radians, `None`: the arc whose
    /// length is the grid's width, no stretch), `full` a whole turn joined across its seam,
    /// `length` the length along the axis (`None`: the grid's height).
    Cylinder {
        /// Radius of the mid-surface.
        radius: f64,
        /// Arc in radians.
        angle: Option<f64>,
        /// A whole turn, the seam closed by periodicity.
        full: bool,
        /// Length along the axis.
        length: Option<f64>,
    },
    /// A spherical band about the z axis (a dome): the grid's x runs around the axis (a full
    /// turn unless `sweep` is given), its y up a meridian from the rim at polar angle `angle`
    /// to the oculus at polar angle `top` (`None`: the meridian length equals the grid's
    /// height). The pole itself cannot be reached (the map degenerates there).
    Sphere {
        /// Radius of the mid-surface.
        radius: f64,
        /// Polar angle of the rim (radians from the pole, up to pi).
        angle: f64,
        /// Polar angle of the oculus (radians, > 0).
        top: Option<f64>,
        /// Azimuthal sweep (radians, `None`: a full turn joined across its seam).
        sweep: Option<f64>,
    },
    /// A hyperbolic paraboloid `z = x^2 / (2a) - y^2 / (2b)` over the grid, centred on it:
    /// `a` and `b` are its radii of curvature at the centre (a negative value flips that
    /// curvature: equal signs give a saddle, opposite signs a dome-like elliptic paraboloid).
    Saddle {
        /// Radius of curvature along x at the centre.
        a: f64,
        /// Radius of curvature along y at the centre.
        b: f64,
    },
    /// A torus about the z axis: the grid's x around the axis, its y around the tube, both
    /// whole turns joined across their seams.
    Torus {
        /// Radius of the tube's centre circle.
        major: f64,
        /// Radius of the tube (of the mid-surface).
        minor: f64,
    },
    /// A host surface: a triangle mesh with a UV map. The grid's rectangle is mapped onto
    /// the UV map's bounding rectangle (x along u, y along v), `z` along the mesh's normal
    /// (the side its triangles wind counter-clockwise around).
    Surface {
        /// The mesh and its UV map.
        surface: Arc<UvSurface>,
        /// Thickness of the shell along the normal (`None`: the assembly's own).
        thickness: Option<f64>,
        /// Per grid axis x, y: whether the surface closes on itself across its UV map's
        /// edges (`u` at both ends of the rectangle is one curve in space), the grid joined
        /// across that seam.
        closed: [bool; 2],
    },
}

/// A shell: the surface and the tolerance of the mapped meshes.
#[derive(Clone, Debug, PartialEq)]
pub struct Shell {
    /// The surface.
    pub kind: ShellKind,
    /// Largest distance of a point of a mapped mesh from the mapped exact tile (`None`: 1e-3
    /// of the smallest radius of curvature).
    pub tolerance: Option<f64>,
}

fn shell_error(kind: &str, key: &str, reason: impl Into<String>) -> Error {
    Error::Shell { kind: kind.into(), key: key.into(), reason: reason.into() }
}

impl ShellKind {
    /// The kind's name as written (`cylinder`, `sphere`, `saddle`, `torus`).
    pub fn name(&self) -> &'static str {
        match self {
            ShellKind::Cylinder { .. } => "cylinder",
            ShellKind::Sphere { .. } => "sphere",
            ShellKind::Saddle { .. } => "saddle",
            ShellKind::Torus { .. } => "torus",
            ShellKind::Surface { .. } => "surface",
        }
    }
}

/// The keys each kind takes, for the error of an unknown key.
fn keys_of(kind: &str) -> &'static str {
    match kind {
        "cylinder" => "radius, angle, turn, length, tolerance",
        "sphere" => "radius, angle, top, sweep, tolerance",
        "saddle" => "a, b, tolerance",
        "surface" => "file, thickness, closed, tolerance",
        _ => "R, r, tolerance",
    }
}

impl FromStr for Shell {
    type Err = Error;

    /// `KIND:key=value,...`, e.g. `cylinder:radius=3,turn=full`, `sphere:radius=5,angle=60`,
    /// `saddle:a=4,b=4`, `torus:R=4,r=1.5`; angles in degrees.
    fn from_str(spec: &str) -> Result<Shell> {
        Shell::parse_with(spec, None)
    }
}

impl Shell {
    /// Read `spec` as [`Shell::from_str`], a `surface` taking `mesh` (a host's mesh) unless
    /// the spec names a `file=`: `surface:file=roof.obj,thickness=0.3,closed=x`.
    pub fn parse_with(spec: &str, mesh: Option<Arc<UvSurface>>) -> Result<Shell> {
        let (kind, rest) = spec.split_once(':').unwrap_or((spec, ""));
        let kind = kind.trim().to_ascii_lowercase();
        if !["cylinder", "sphere", "saddle", "torus", "surface"].contains(&kind.as_str()) {
            return Err(shell_error(
                "spec",
                "kind",
                format!(
                    "unknown kind '{kind}' in '{spec}' (expected cylinder, sphere, saddle, torus or surface)"
                ),
            ));
        }
        if kind != "surface" && mesh.is_some() {
            return Err(shell_error(&kind, "mesh", "a mesh is the base of a surface shell only"));
        }
        let mut values: Vec<(String, String)> = Vec::new();
        for item in rest.split(',').map(str::trim).filter(|s| !s.is_empty()) {
            let Some((key, value)) = item.split_once('=') else {
                return Err(shell_error(&kind, item, "expected key=value"));
            };
            let key = key.trim().to_string();
            if values.iter().any(|(k, _)| *k == key) {
                return Err(shell_error(&kind, &key, "given twice"));
            }
            values.push((key, value.trim().to_string()));
        }
        let known = keys_of(&kind);
        for (key, _) in &values {
            if !known.split(", ").any(|k| k == key) {
                return Err(shell_error(&kind, key, format!("unknown key (the keys of {kind} are {known})")));
            }
        }
        let get = |key: &str| values.iter().find(|(k, _)| k == key).map(|(_, v)| v.as_str());
        let number = |key: &str| -> Result<Option<f64>> {
            get(key)
                .map(|v| {
                    v.parse::<f64>()
                        .ok()
                        .filter(|x| x.is_finite())
                        .ok_or_else(|| shell_error(&kind, key, format!("'{v}' is not a finite number")))
                })
                .transpose()
        };
        let required = |key: &str| -> Result<f64> {
            number(key)?
                .ok_or_else(|| shell_error(&kind, key, format!("missing (the keys of {kind} are {known})")))
        };
        let degrees = |key: &str| -> Result<Option<f64>> { Ok(number(key)?.map(f64::to_radians)) };
        let shape = match kind.as_str() {
            "cylinder" => {
                let full = match get("turn") {
                    None => false,
                    Some("full") => true,
                    Some(v) => {
                        return Err(shell_error(&kind, "turn", format!("'{v}': the only value is 'full'")))
                    }
                };
                if full && get("angle").is_some() {
                    return Err(shell_error(&kind, "angle", "give angle or turn=full, not both"));
                }
                ShellKind::Cylinder {
                    radius: required("radius")?,
                    angle: degrees("angle")?,
                    full,
                    length: number("length")?,
                }
            }
            "sphere" => ShellKind::Sphere {
                radius: required("radius")?,
                angle: required("angle")?.to_radians(),
                top: degrees("top")?,
                sweep: degrees("sweep")?,
            },
            "saddle" => ShellKind::Saddle { a: required("a")?, b: required("b")? },
            "surface" => {
                let surface = match (get("file"), mesh) {
                    (Some(_), Some(_)) => {
                        return Err(shell_error(&kind, "file", "give file= or a mesh, not both"))
                    }
                    (Some(path), None) => Arc::new(UvSurface::from_obj(Path::new(path))?),
                    (None, Some(mesh)) => mesh,
                    (None, None) => {
                        return Err(shell_error(
                            &kind,
                            "file",
                            "missing: a surface needs file=PATH.obj (an OBJ with a UV map, `vt`) or a host's mesh",
                        ))
                    }
                };
                let closed = match get("closed") {
                    None => [false, false],
                    Some("x") => [true, false],
                    Some("y") => [false, true],
                    Some("xy") => [true, true],
                    Some(v) => {
                        return Err(shell_error(&kind, "closed", format!("'{v}': expected x, y or xy")))
                    }
                };
                let thickness = number("thickness")?;
                ShellKind::Surface { surface, thickness, closed }
            }
            _ => ShellKind::Torus { major: required("R")?, minor: required("r")? },
        };
        let tolerance = number("tolerance")?;
        if let Some(t) = tolerance {
            if t <= 0.0 {
                return Err(shell_error(&kind, "tolerance", format!("{t} must be > 0")));
            }
        }
        Ok(Shell { kind: shape, tolerance })
    }
}

impl fmt::Display for Shell {
    /// The spec that [`Shell::from_str`] reads back.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        // Degrees as written: the radians round-trip within 1e-9 of a degree.
        let deg = |r: f64| {
            let d = r.to_degrees();
            let rounded = (d * 1e9).round() / 1e9;
            if (rounded - d).abs() <= 1e-9 * d.abs().max(1.0) {
                rounded
            } else {
                d
            }
        };
        match &self.kind {
            ShellKind::Cylinder { radius, angle, full, length } => {
                write!(f, "cylinder:radius={radius}")?;
                if *full {
                    write!(f, ",turn=full")?;
                }
                if let Some(a) = angle {
                    write!(f, ",angle={}", deg(*a))?;
                }
                if let Some(l) = length {
                    write!(f, ",length={l}")?;
                }
            }
            ShellKind::Sphere { radius, angle, top, sweep } => {
                write!(f, "sphere:radius={radius},angle={}", deg(*angle))?;
                if let Some(t) = top {
                    write!(f, ",top={}", deg(*t))?;
                }
                if let Some(s) = sweep {
                    write!(f, ",sweep={}", deg(*s))?;
                }
            }
            ShellKind::Saddle { a, b } => write!(f, "saddle:a={a},b={b}")?,
            ShellKind::Torus { major, minor } => write!(f, "torus:R={major},r={minor}")?,
            ShellKind::Surface { surface, thickness, closed } => {
                match &surface.path {
                    Some(p) => write!(f, "surface:file={}", p.display())?,
                    None => write!(f, "surface:mesh={}", surface.name)?,
                }
                if let Some(t) = thickness {
                    write!(f, ",thickness={t}")?;
                }
                match closed {
                    [true, true] => write!(f, ",closed=xy")?,
                    [true, false] => write!(f, ",closed=x")?,
                    [false, true] => write!(f, ",closed=y")?,
                    _ => {}
                }
            }
        }
        if let Some(t) = self.tolerance {
            write!(f, ",tolerance={t}")?;
        }
        Ok(())
    }
}

/// A shell resolved against one flat grid: the map of the box `[0, X] x [0, Y] x [0, T]`
/// (`X = nx W`, `Y = ny H`) onto the shell, `z` along the outward normal, centred on the
/// surface.
#[derive(Clone, Debug, PartialEq)]
pub struct ShellMap {
    /// The surface.
    pub kind: ShellKind,
    /// `[X, Y, T]`.
    pub extent: DVec3,
    /// The domain's `[W, H]`: the periods of the flat tiling.
    pub period: [f64; 2],
    /// Per axis x, y: whether moving the flat assembly by one period moves the shell onto
    /// itself (a rotation about the axis, a translation along it): tiles there repeat.
    pub invariant: [bool; 2],
    /// Per axis x, y: whether the grid closes on itself across a seam.
    pub closed: [bool; 2],
    /// The meshes' tolerance.
    pub tolerance: f64,
    /// Smallest radius of curvature of the mid-surface over the grid.
    pub min_radius: f64,
    // Resolved parameters: the angular or linear scale of x and y and their offsets.
    sx: f64,
    sy: f64,
    oy: f64,
    /// A host surface, indexed; and the scale of the flat `z` to its thickness.
    surface: Option<Arc<SurfaceMap>>,
    sz: f64,
}

/// Check that a surface closes across its UV rectangle along grid axis `a`: the two edges
/// of the rectangle are one curve in space.
fn check_surface_seam(s: &SurfaceMap, a: usize) -> Result<()> {
    let mut worst = (0.0_f64, 0.0);
    for k in 0..=16 {
        let along = k as f64 / 16.0;
        let (mut f0, mut f1) = (DVec2::splat(along), DVec2::splat(along));
        f0[a] = 0.0;
        f1[a] = 1.0;
        let gap = (s.eval(s.uv_at(f0)).0 - s.eval(s.uv_at(f1)).0).length();
        if gap > worst.0 {
            worst = (gap, along);
        }
    }
    if worst.0 > 1e-6 * s.diagonal {
        let (edge, other) = if a == 0 { ('u', 'v') } else { ('v', 'u') };
        return Err(shell_error(
            "surface",
            "closed",
            format!(
                "{}: the UV map's edges at both ends of {edge} are {:.4e} apart in space (at {other} = {:.3} of its range): the surface does not close across them along {}",
                s.surface.name,
                worst.0,
                worst.1,
                if a == 0 { 'x' } else { 'y' }
            ),
        ));
    }
    Ok(())
}

/// How many of `period`-wide domains fit `circumference` within [`MAX_SEAM_STRETCH`].
fn fitting(circumference: f64, period: f64) -> (usize, usize) {
    let lo = (circumference / (period * (1.0 + MAX_SEAM_STRETCH))).ceil().max(1.0);
    let hi = (circumference * (1.0 + MAX_SEAM_STRETCH) / period).floor().max(0.0);
    (lo as usize, hi as usize)
}

/// Check that `n` domains of width `period` close a circumference `c` (named `what`).
fn check_seam(kind: &str, what: &str, axis: char, n: usize, period: f64, c: f64) -> Result<()> {
    let stretch = c / (n as f64 * period);
    if (1.0 / (1.0 + MAX_SEAM_STRETCH)..=1.0 + MAX_SEAM_STRETCH).contains(&stretch) {
        return Ok(());
    }
    let (lo, hi) = fitting(c, period);
    let counts = if lo > hi {
        format!("no count fits; a {what} of {:.4} fits n{axis} = {n}", n as f64 * period)
    } else if lo == hi {
        format!("n{axis} = {lo} fits")
    } else {
        format!("n{axis} = {lo}..{hi} fit")
    };
    Err(shell_error(
        kind,
        "grid",
        format!(
            "{n} {} of width {period} span {:.4} around a {what} of {c:.4}: a stretch of {:.1} % \
             (at most {:.0} %); {counts}",
            if n == 1 { "domain" } else { "domains" },
            n as f64 * period,
            (stretch - 1.0) * 100.0,
            MAX_SEAM_STRETCH * 100.0
        ),
    ))
}

impl ShellMap {
    /// Resolve `shell` for a grid of `grid` domains of size `[W, H, T]`: defaults, ranges,
    /// seams and folding checked.
    ///
    /// Errors ([`Error::Shell`]): a non-positive length, an angle out of range, a sphere band
    /// that reaches the pole, a full turn the grid does not fit (naming the counts that do),
    /// a thickness `T` with `T / 2` at or past the smallest radius of curvature (the offset
    /// surfaces would fold; naming the largest `T` that fits).
    pub fn new(shell: &Shell, domain: DVec3, grid: [usize; 2]) -> Result<ShellMap> {
        let kind = shell.kind.name();
        let [w, h, t] = domain.to_array();
        let extent = DVec3::new(grid[0] as f64 * w, grid[1] as f64 * h, t);
        let (x, y) = (extent.x, extent.y);
        let positive = |key: &str, v: f64| -> Result<()> {
            if v > 0.0 && v.is_finite() {
                Ok(())
            } else {
                Err(shell_error(kind, key, format!("{v} must be > 0")))
            }
        };
        let arc = |key: &str, v: f64, most: f64| -> Result<()> {
            if v > 0.0 && v < most + 1e-12 {
                Ok(())
            } else {
                Err(shell_error(
                    kind,
                    key,
                    format!(
                        "{:.6} degrees must be above 0 and at most {:.0}",
                        v.to_degrees(),
                        most.to_degrees()
                    ),
                ))
            }
        };
        let mut surface = None;
        let mut thick = t;
        let (sx, sy, oy, invariant, closed, min_radius) = match &shell.kind {
            &ShellKind::Cylinder { radius, angle, full, length } => {
                positive("radius", radius)?;
                let sweep = if full { TAU } else { angle.unwrap_or(x / radius) };
                if !full && sweep >= TAU - 1e-12 {
                    return Err(shell_error(
                        kind,
                        "angle",
                        format!(
                            "{:.4} degrees is a whole turn or more: use turn=full (the grid's width {x} \
                             is an arc of {:.1} degrees at radius {radius})",
                            sweep.to_degrees(),
                            (x / radius).to_degrees()
                        ),
                    ));
                }
                arc("angle", sweep, TAU)?;
                if full {
                    check_seam(kind, "circumference", 'x', grid[0], w, TAU * radius)?;
                }
                let length = length.unwrap_or(y);
                positive("length", length)?;
                (sweep / x, length / y, 0.0, [true, true], [full, false], radius)
            }
            &ShellKind::Sphere { radius, angle, top, sweep } => {
                positive("radius", radius)?;
                arc("angle", angle, PI)?;
                let top = top.unwrap_or(angle - y / radius);
                if top <= 1e-6 {
                    // Rows of height H that stay below the pole: ny H < angle R.
                    let rows = ((angle * radius / h).ceil() as i64 - 1).max(0);
                    let fewer = match rows {
                        0 => String::new(),
                        1 => "one row, ".to_string(),
                        _ => format!("at most {rows} rows, "),
                    };
                    return Err(shell_error(
                        kind,
                        "top",
                        format!(
                            "the band reaches the pole (polar angle {:.4} degrees), where the map \
                             degenerates: the grid's height {y} is a meridian arc of {:.2} degrees at \
                             radius {radius}, the rim is at {:.2}; use {fewer}a radius above {:.4}, or \
                             top=DEG above 0 (the oculus)",
                            top.to_degrees(),
                            (y / radius).to_degrees(),
                            angle.to_degrees(),
                            y / angle
                        ),
                    ));
                }
                if top >= angle {
                    return Err(shell_error(
                        kind,
                        "top",
                        format!(
                            "{:.4} degrees must be below the rim's angle {:.4}",
                            top.to_degrees(),
                            angle.to_degrees()
                        ),
                    ));
                }
                let full = sweep.is_none();
                let sweep = sweep.unwrap_or(TAU);
                if !full {
                    arc("sweep", sweep, TAU - 1e-9)?;
                } else {
                    let mid = 0.5 * (angle + top);
                    check_seam(kind, "mid-band circle", 'x', grid[0], w, TAU * radius * mid.sin())?;
                }
                (sweep / x, -(angle - top) / y, angle, [true, false], [full, false], radius)
            }
            &ShellKind::Saddle { a, b } => {
                for (key, v) in [("a", a), ("b", b)] {
                    if v == 0.0 || !v.is_finite() {
                        return Err(shell_error(kind, key, format!("{v} must be a non-zero radius")));
                    }
                }
                (1.0, 1.0, 0.0, [false, false], [false, false], a.abs().min(b.abs()))
            }
            &ShellKind::Torus { major, minor } => {
                positive("R", major)?;
                positive("r", minor)?;
                if minor >= major {
                    return Err(shell_error(kind, "r", format!("{minor} must be below R = {major}")));
                }
                check_seam(kind, "centre circle", 'x', grid[0], w, TAU * major)?;
                check_seam(kind, "tube circle", 'y', grid[1], h, TAU * minor)?;
                (TAU / x, TAU / y, 0.0, [true, false], [true, true], minor.min(major - minor))
            }
            ShellKind::Surface { surface: mesh, thickness, closed } => {
                if let Some(v) = *thickness {
                    positive("thickness", v)?;
                    thick = v;
                }
                let indexed = SurfaceMap::new(mesh.clone())?;
                for a in (0..2).filter(|&a| closed[a]) {
                    check_surface_seam(&indexed, a)?;
                }
                let r = indexed.min_radius;
                surface = Some(Arc::new(indexed));
                (1.0, 1.0, 0.0, [false, false], *closed, r)
            }
        };
        if 0.5 * thick >= min_radius {
            let whose = if thick == t { "the assembly's thickness" } else { "the thickness" };
            return Err(shell_error(
                kind,
                "thickness",
                format!(
                    "{whose} {thick} reaches twice the smallest radius of curvature {min_radius}: \
                     the offset surfaces would fold; a thickness below {} fits",
                    2.0 * min_radius
                ),
            ));
        }
        let size = surface.as_ref().map_or(f64::INFINITY, |s| s.diagonal);
        let tolerance = shell.tolerance.unwrap_or(1e-3 * min_radius.min(size));
        Ok(ShellMap {
            kind: shell.kind.clone(),
            extent,
            period: [w, h],
            invariant,
            closed,
            tolerance,
            min_radius,
            sx,
            sy,
            oy,
            surface,
            sz: thick / t,
        })
    }

    /// The point of the shell at flat point `p` of the box.
    pub fn point(&self, p: DVec3) -> DVec3 {
        let (xi, eta) = (p.x - 0.5 * self.extent.x, p.y - 0.5 * self.extent.y);
        let zeta = p.z - 0.5 * self.extent.z;
        match self.kind {
            ShellKind::Cylinder { radius, .. } => {
                let (s, c) = (xi * self.sx).sin_cos();
                DVec3::new((radius + zeta) * s, eta * self.sy, (radius + zeta) * c)
            }
            ShellKind::Sphere { radius, .. } => {
                let (sp, cp) = (xi * self.sx).sin_cos();
                let (st, ct) = (self.oy + p.y * self.sy).sin_cos();
                (radius + zeta) * DVec3::new(st * cp, st * sp, ct)
            }
            ShellKind::Saddle { a, b } => {
                let (u, v) = (xi, eta);
                let f = u * u / (2.0 * a) - v * v / (2.0 * b);
                let n = DVec3::new(-u / a, v / b, 1.0).normalize();
                DVec3::new(u, v, f) + zeta * n
            }
            ShellKind::Surface { .. } => {
                let s = self.surface.as_ref().expect("a surface shell's map holds its surface");
                let mut f = DVec2::new(p.x / self.extent.x, p.y / self.extent.y);
                for a in 0..2 {
                    if self.closed[a] {
                        f[a] = f[a].rem_euclid(1.0);
                    }
                }
                let (point, normal) = s.eval(s.uv_at(f));
                point + zeta * self.sz * normal
            }
            ShellKind::Torus { major, minor } => {
                let (su, cu) = (p.x * self.sx).sin_cos();
                let (sv, cv) = (p.y * self.sy).sin_cos();
                let rho = major + (minor + zeta) * cv;
                DVec3::new(rho * cu, rho * su, (minor + zeta) * sv)
            }
        }
    }

    /// The rigid motion that moving the flat assembly by `k` periods along axis `a` (0: x,
    /// 1: y) makes of the shell: `point(p + k period[a] e_a) = motion.apply(point(p))`. A
    /// rotation about the axis of a cylinder, dome or torus, a translation along a cylinder;
    /// `None` where the shell does not repeat along `a` (`!invariant[a]`).
    pub fn period_motion(&self, a: usize, k: i64) -> Option<RigidMap> {
        if a > 1 || !self.invariant[a] {
            return None;
        }
        if k == 0 {
            return Some(RigidMap::IDENTITY);
        }
        let step = k as f64 * self.period[a];
        let rotation = |m: DMat3| Some(RigidMap { rotation: m, translation: DVec3::ZERO });
        match (&self.kind, a) {
            (ShellKind::Cylinder { .. }, 0) => rotation(DMat3::from_rotation_y(step * self.sx)),
            (ShellKind::Cylinder { .. }, _) => Some(RigidMap {
                rotation: DMat3::IDENTITY,
                translation: DVec3::new(0.0, step * self.sy, 0.0),
            }),
            (ShellKind::Sphere { .. } | ShellKind::Torus { .. }, 0) => {
                rotation(DMat3::from_rotation_z(step * self.sx))
            }
            _ => None,
        }
    }

    /// The shell's thickness along the normal (the assembly's own, or a surface's
    /// `thickness=`).
    pub fn thickness(&self) -> f64 {
        self.extent.z * self.sz
    }

    /// Per axis x, y: the period by which flat points are identified: the domain's period
    /// where the shell repeats, the grid's extent along a closed seam that does not repeat
    /// (the tube of a torus), 0 (none) elsewhere.
    pub fn identification(&self) -> [f64; 2] {
        let extent = [self.extent.x, self.extent.y];
        [0, 1].map(|a| {
            if self.invariant[a] {
                self.period[a]
            } else if self.closed[a] {
                extent[a]
            } else {
                0.0
            }
        })
    }
}
