//! Host surfaces: a triangle mesh with a UV map (a Blender mesh, an OBJ with `vt`) as the
//! base surface of a shell.
//!
//! The grid's rectangle `[0, X] x [0, Y]` is mapped onto the UV map's bounding rectangle;
//! a point of it is found in its UV triangle and sent to the barycentric combination of that
//! triangle's corners, its normal the same combination of the angle-weighted vertex normals
//! (normalised). Where a tile reaches past the UV map (a periodic tiling is jagged at the
//! grid's outline), the map continues from the nearest boundary point along the surface's
//! Jacobian there (the boundary points' mean Jacobians, interpolated along the edges), so it
//! stays continuous past straight edges and convex corners. The map is a pure function of the flat point: both sides of an interface get
//! the same coordinates.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use glam::{DVec2, DVec3};
use rustc_hash::FxHashMap as HashMap;

use crate::error::{Error, Result};

/// Least share of its bounding rectangle that a surface's UV map must cover: the grid is
/// mapped onto that rectangle, and points outside the UV map are only extrapolated.
pub const MIN_UV_COVERAGE: f64 = 0.9;

/// A triangle mesh with a UV map: positions and their triangles, UV points and their
/// triangles (one UV triangle per triangle, corner for corner: a UV seam splits a position
/// into several UV points).
#[derive(Clone, Debug, PartialEq)]
pub struct UvSurface {
    /// Points of the surface.
    pub positions: Vec<DVec3>,
    /// Triangles as indices into `positions`, counter-clockwise seen from the side the
    /// shell's `z` points to.
    pub triangles: Vec<[u32; 3]>,
    /// UV points.
    pub uvs: Vec<DVec2>,
    /// Per triangle, its corners' indices into `uvs`.
    pub uv_triangles: Vec<[u32; 3]>,
    /// The file it was read from (`None`: a host's mesh, named by `name`).
    pub path: Option<PathBuf>,
    /// What to call it in messages (the file, or the host's object).
    pub name: String,
}

fn surface_error(key: &str, reason: impl Into<String>) -> Error {
    Error::Shell { kind: "surface".into(), key: key.into(), reason: reason.into() }
}

impl UvSurface {
    /// A surface from its arrays, checked: as many UV triangles as triangles, every index in
    /// range, every coordinate finite, at least one triangle.
    pub fn new(
        positions: Vec<DVec3>,
        triangles: Vec<[u32; 3]>,
        uvs: Vec<DVec2>,
        uv_triangles: Vec<[u32; 3]>,
        name: impl Into<String>,
    ) -> Result<UvSurface> {
        let name = name.into();
        if triangles.is_empty() {
            return Err(surface_error("mesh", format!("{name} has no triangles")));
        }
        if uv_triangles.len() != triangles.len() {
            return Err(surface_error(
                "uv",
                format!(
                    "{name} has {} triangles but {} UV triangles: every triangle needs its UV corners",
                    triangles.len(),
                    uv_triangles.len()
                ),
            ));
        }
        if let Some(i) = positions.iter().position(|p| !p.is_finite()) {
            return Err(surface_error(
                "mesh",
                format!("{name}: vertex {i} is not finite ({})", positions[i]),
            ));
        }
        if let Some(i) = uvs.iter().position(|p| !p.is_finite()) {
            return Err(surface_error("uv", format!("{name}: UV point {i} is not finite ({})", uvs[i])));
        }
        for (what, tris, n) in
            [("vertex", &triangles, positions.len()), ("UV point", &uv_triangles, uvs.len())]
        {
            for (k, t) in tris.iter().enumerate() {
                if let Some(&i) = t.iter().find(|&&i| i as usize >= n) {
                    return Err(surface_error(
                        if what == "vertex" { "mesh" } else { "uv" },
                        format!("{name}: triangle {k} names {what} {i} of {n}"),
                    ));
                }
            }
        }
        Ok(UvSurface { positions, triangles, uvs, uv_triangles, path: None, name })
    }

    /// A surface whose UV map is given per triangle corner, as hosts store it (Blender's UV
    /// layer per face corner): `corner_uvs[3 k + c]` is corner `c` of triangle `k`. Corners
    /// at the same point with the same UV are one UV point.
    pub fn from_corner_uvs(
        positions: Vec<DVec3>,
        triangles: Vec<[u32; 3]>,
        corner_uvs: &[DVec2],
        name: impl Into<String>,
    ) -> Result<UvSurface> {
        let name = name.into();
        if corner_uvs.len() != 3 * triangles.len() {
            return Err(surface_error(
                "uv",
                format!(
                    "{name} has {} triangles but {} UV corners (expected {})",
                    triangles.len(),
                    corner_uvs.len(),
                    3 * triangles.len()
                ),
            ));
        }
        let mut ids: HashMap<(u32, u64, u64), u32> = HashMap::default();
        let mut uvs = Vec::new();
        let uv_triangles = triangles
            .iter()
            .enumerate()
            .map(|(k, t)| {
                [0, 1, 2].map(|c| {
                    let uv = corner_uvs[3 * k + c];
                    *ids.entry((t[c], uv.x.to_bits(), uv.y.to_bits())).or_insert_with(|| {
                        uvs.push(uv);
                        (uvs.len() - 1) as u32
                    })
                })
            })
            .collect();
        UvSurface::new(positions, triangles, uvs, uv_triangles, name)
    }

    /// The surface of an OBJ file: its `v`, `vt` and `f` lines (every face with its UV
    /// corners, `f v/vt ...`); polygons are triangulated in the UV plane, groups and objects
    /// are one surface. Errors name the file and line.
    pub fn from_obj(path: &Path) -> Result<UvSurface> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| surface_error("file", format!("cannot read {}: {e}", path.display())))?;
        let mut s = UvSurface::parse_obj(&text, &path.display().to_string())?;
        s.path = Some(path.to_path_buf());
        Ok(s)
    }

    /// The surface of an OBJ text (see [`UvSurface::from_obj`]), `name` in messages.
    pub fn parse_obj(text: &str, name: &str) -> Result<UvSurface> {
        let mut positions: Vec<DVec3> = Vec::new();
        let mut uvs: Vec<DVec2> = Vec::new();
        let mut triangles = Vec::new();
        let mut uv_triangles = Vec::new();
        for (number, raw) in text.lines().enumerate() {
            let line = raw.split('#').next().unwrap_or("").trim();
            let bad = |what: String| surface_error("file", format!("{name}: line {}: {what}", number + 1));
            let mut words = line.split_whitespace();
            let numbers = |words: std::str::SplitWhitespace, n: usize| -> Result<Vec<f64>> {
                let c: Vec<f64> = words
                    .take(n)
                    .map(|w| w.parse::<f64>().map_err(|_| bad(format!("'{w}' is not a number"))))
                    .collect::<Result<_>>()?;
                if c.len() < n {
                    return Err(bad(format!("expected {n} numbers")));
                }
                Ok(c)
            };
            match words.next() {
                Some("v") => {
                    let c = numbers(words, 3)?;
                    positions.push(DVec3::new(c[0], c[1], c[2]));
                }
                Some("vt") => {
                    let c = numbers(words, 2)?;
                    uvs.push(DVec2::new(c[0], c[1]));
                }
                Some("f") => {
                    let mut corners: Vec<(u32, u32)> = Vec::new();
                    for w in words {
                        let mut parts = w.split('/');
                        let resolve = |part: Option<&str>, n: usize, what: &str| -> Result<u32> {
                            let part = part.filter(|p| !p.is_empty()).ok_or_else(|| {
                                bad(format!(
                                    "face corner '{w}' has no {what} index: the surface needs a UV map \
                                     (faces as v/vt)"
                                ))
                            })?;
                            let index: i64 =
                                part.parse().map_err(|_| bad(format!("'{w}' is not a {what} index")))?;
                            let resolved = if index > 0 { index - 1 } else { n as i64 + index };
                            if index == 0 || resolved < 0 || resolved >= n as i64 {
                                return Err(bad(format!("{what} index {index} with {n} so far")));
                            }
                            Ok(resolved as u32)
                        };
                        let v = resolve(parts.next(), positions.len(), "vertex")?;
                        let t = resolve(parts.next(), uvs.len(), "UV (vt)")?;
                        corners.push((v, t));
                    }
                    if corners.len() < 3 {
                        return Err(bad("a face needs three corners".into()));
                    }
                    let points: Vec<DVec2> = corners.iter().map(|c| uvs[c.1 as usize]).collect();
                    for [a, b, c] in triangulate_uv(&points) {
                        triangles.push([corners[a].0, corners[b].0, corners[c].0]);
                        uv_triangles.push([corners[a].1, corners[b].1, corners[c].1]);
                    }
                }
                _ => {}
            }
        }
        if triangles.is_empty() {
            return Err(surface_error("file", format!("{name} has no faces")));
        }
        UvSurface::new(positions, triangles, uvs, uv_triangles, name)
    }
}

/// Ear clipping of a polygon in the UV plane (indices into `points`, in its winding).
fn triangulate_uv(points: &[DVec2]) -> Vec<[usize; 3]> {
    let n = points.len();
    if n == 3 {
        return vec![[0, 1, 2]];
    }
    let area: f64 = (0..n).map(|k| points[k].perp_dot(points[(k + 1) % n])).sum();
    let sign = if area < 0.0 { -1.0 } else { 1.0 };
    let mut left: Vec<usize> = (0..n).collect();
    let mut out = Vec::with_capacity(n - 2);
    while left.len() > 3 {
        let m = left.len();
        let ear = (0..m).find(|&k| {
            let (a, b, c) = (points[left[(k + m - 1) % m]], points[left[k]], points[left[(k + 1) % m]]);
            if sign * (b - a).perp_dot(c - a) <= 0.0 {
                return false;
            }
            left.iter().all(|&j| {
                let p = points[j];
                [a, b, c].contains(&p)
                    || !(sign * (b - a).perp_dot(p - a) >= 0.0
                        && sign * (c - b).perp_dot(p - b) >= 0.0
                        && sign * (a - c).perp_dot(p - c) >= 0.0)
            })
        });
        // A polygon without an ear (degenerate in UV) falls back to a fan.
        let k = ear.unwrap_or(1);
        out.push([left[(k + m - 1) % m], left[k], left[(k + 1) % m]]);
        left.remove(k);
    }
    out.push([left[0], left[1], left[2]]);
    out
}

/// A surface ready to evaluate: normals, the UV map's bounds, a grid over them for point
/// location and the boundary edges for the extension past the UV map.
pub(crate) struct SurfaceMap {
    pub(crate) surface: Arc<UvSurface>,
    normals: Vec<DVec3>,
    /// The UV map's bounding rectangle.
    pub(crate) lo: DVec2,
    pub(crate) hi: DVec2,
    /// Whether the UV map runs clockwise seen from the surface's front: u is mirrored so the
    /// shell's z stays along the front normal.
    pub(crate) mirrored: bool,
    /// Point location: a grid of `cells` over the bounds, triangles per cell (CSR).
    cells: [usize; 2],
    starts: Vec<u32>,
    items: Vec<u32>,
    /// Boundary edges of the UV map: (triangle, corner `e`: the edge runs from corner `e` to
    /// `e + 1`), and per UV point the boundary edges at it.
    boundary: Vec<(u32, u8)>,
    /// Per UV point on the boundary: the mean of its triangles' Jacobians `(dS/du, dS/dv)`,
    /// interpolated along the boundary edges for the extension.
    jacobians: HashMap<u32, [DVec3; 2]>,
    /// Smallest radius of curvature, from the vertex normals along every edge.
    pub(crate) min_radius: f64,
    /// Diagonal of the surface's bounding box.
    pub(crate) diagonal: f64,
}

impl std::fmt::Debug for SurfaceMap {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "SurfaceMap({}, {} triangles)", self.surface.name, self.surface.triangles.len())
    }
}

impl PartialEq for SurfaceMap {
    fn eq(&self, other: &SurfaceMap) -> bool {
        self.surface == other.surface
    }
}

/// Barycentric coordinates of `p` in the UV triangle `[a, b, c]`.
fn barycentric(p: DVec2, [a, b, c]: [DVec2; 3]) -> [f64; 3] {
    let d = (b - a).perp_dot(c - a);
    let s = (p - a).perp_dot(c - a) / d;
    let t = (b - a).perp_dot(p - a) / d;
    [1.0 - s - t, s, t]
}

impl SurfaceMap {
    /// Check the surface and index it.
    ///
    /// Errors ([`Error::Shell`] of kind `surface`): a UV map that is folded (triangles of
    /// both orientations), overlaps itself, has an edge of more than two triangles, or covers
    /// less than [`MIN_UV_COVERAGE`] of its bounding rectangle; a triangle with no area in
    /// space over a UV triangle with area (the parameterisation degenerates: a pole); a
    /// vertex whose normal is undefined.
    pub(crate) fn new(surface: Arc<UvSurface>) -> Result<SurfaceMap> {
        let s = &*surface;
        let name = &s.name;
        let uv_of = |k: usize| s.uv_triangles[k].map(|i| s.uvs[i as usize]);
        let xyz_of = |k: usize| s.triangles[k].map(|i| s.positions[i as usize]);
        let (mut lo, mut hi) = (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY));
        for t in &s.uv_triangles {
            for &i in t {
                lo = lo.min(s.uvs[i as usize]);
                hi = hi.max(s.uvs[i as usize]);
            }
        }
        let span = hi - lo;
        if !(span.x > 0.0 && span.y > 0.0) {
            return Err(surface_error(
                "uv",
                format!("{name}: the UV map spans {} x {}: it needs an area", span.x, span.y),
            ));
        }
        let (mut blo, mut bhi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
        for t in &s.triangles {
            for &i in t {
                blo = blo.min(s.positions[i as usize]);
                bhi = bhi.max(s.positions[i as usize]);
            }
        }
        let diagonal = (bhi - blo).length();
        // Orientation and degeneracy.
        let uv_eps = 1e-12 * span.x * span.y;
        let (mut positive, mut negative) = (Vec::new(), Vec::new());
        let mut covered = 0.0;
        let mut median_ratio = Vec::new();
        for k in 0..s.triangles.len() {
            let [a, b, c] = uv_of(k);
            let area = 0.5 * (b - a).perp_dot(c - a);
            let [p, q, r] = xyz_of(k);
            let area3 = 0.5 * (q - p).cross(r - p).length();
            if area.abs() <= uv_eps {
                if area3 > 0.0 {
                    return Err(surface_error(
                        "uv",
                        format!(
                            "{name}: triangle {k} has no area in the UV map but {area3:.3e} in space: the UV \
                             map collapses it (unwrap the surface again)"
                        ),
                    ));
                }
                continue;
            }
            covered += area.abs();
            if area > 0.0 {
                positive.push(k)
            } else {
                negative.push(k)
            }
            median_ratio.push((k, area3 / area.abs()));
        }
        if !positive.is_empty() && !negative.is_empty() {
            let (few, many) =
                if positive.len() < negative.len() { (&positive, &negative) } else { (&negative, &positive) };
            return Err(surface_error(
                "uv",
                format!(
                    "{name}: the UV map is folded: {} of {} triangles run the other way round (triangle {} \
                     first); unwrap the surface without flipped faces",
                    few.len(),
                    few.len() + many.len(),
                    few[0]
                ),
            ));
        }
        let mirrored = positive.is_empty();
        let coverage = covered / (span.x * span.y);
        if coverage < MIN_UV_COVERAGE {
            return Err(surface_error(
                "uv",
                format!(
                    "{name}: the UV map covers {:.1} % of its bounding rectangle (at least {:.0} %): the grid \
                     is mapped onto that rectangle, so unwrap the surface to one rectangular island \
                     (Blender: UV > Follow Active Quads, or Reset on a grid)",
                    coverage * 100.0,
                    MIN_UV_COVERAGE * 100.0
                ),
            ));
        }
        let mut ratios: Vec<f64> = median_ratio.iter().map(|r| r.1).collect();
        ratios.sort_by(f64::total_cmp);
        let median = ratios[ratios.len() / 2];
        if let Some(&(k, r)) = median_ratio.iter().find(|r| r.1 <= 1e-9 * median) {
            return Err(surface_error(
                "uv",
                format!(
                    "{name}: triangle {k} has {} the area in space per UV area of the median triangle: the \
                     parameterisation degenerates there (a pole, or a collapsed face); remove it or \
                     unwrap the surface without it",
                    if r == 0.0 { "none of".to_string() } else { format!("{r:.1e} of") }
                ),
            ));
        }
        let live: Vec<usize> = if mirrored { negative } else { positive };
        // Edges of the UV map: boundary (one triangle), interior (two), non-manifold (more).
        let mut edges: HashMap<(u32, u32), Vec<(u32, u8)>> = HashMap::default();
        for &k in &live {
            let t = s.uv_triangles[k];
            for e in 0..3 {
                let (i, j) = (t[e], t[(e + 1) % 3]);
                edges.entry((i.min(j), i.max(j))).or_default().push((k as u32, e as u8));
            }
        }
        let mut boundary: Vec<(u32, u8)> = Vec::new();
        let mut keys: Vec<_> = edges.keys().copied().collect();
        keys.sort_unstable();
        for key in keys {
            let users = &edges[&key];
            match users.len() {
                1 => boundary.push(users[0]),
                2 => {}
                n => {
                    return Err(surface_error(
                        "uv",
                        format!(
                            "{name}: the UV edge between UV points {} and {} belongs to {n} triangles: the \
                             UV map overlaps itself",
                            key.0, key.1
                        ),
                    ))
                }
            }
        }
        let mut jacobians: HashMap<u32, [DVec3; 2]> = HashMap::default();
        for &(k, e) in &boundary {
            let t = s.uv_triangles[k as usize];
            for i in [t[e as usize], t[(e as usize + 1) % 3]] {
                jacobians.insert(i, [DVec3::ZERO; 2]);
            }
        }
        let mut counts: HashMap<u32, f64> = HashMap::default();
        for &k in &live {
            let [a, b, c] = uv_of(k);
            let [p, q, r] = xyz_of(k);
            let (e1, e2) = (b - a, c - a);
            let det = e1.perp_dot(e2);
            // [S_u S_v] [e1 e2] = [q - p, r - p].
            let su = ((q - p) * e2.y - (r - p) * e1.y) / det;
            let sv = ((r - p) * e1.x - (q - p) * e2.x) / det;
            for &i in &s.uv_triangles[k] {
                if let Some(j) = jacobians.get_mut(&i) {
                    j[0] += su;
                    j[1] += sv;
                    *counts.entry(i).or_default() += 1.0;
                }
            }
        }
        for (i, j) in jacobians.iter_mut() {
            let n = counts.get(i).copied().unwrap_or(1.0);
            *j = [j[0] / n, j[1] / n];
        }
        // Point location grid: about two triangles per cell.
        let aspect = span.x / span.y;
        let n = live.len().max(1) as f64 / 2.0;
        let cx = ((n * aspect).sqrt().ceil() as usize).clamp(1, 4096);
        let cy = ((n / aspect).sqrt().ceil() as usize).clamp(1, 4096);
        let cell_of = |p: DVec2| -> [usize; 2] {
            let f = (p - lo) / span;
            [
                ((f.x * cx as f64).floor().max(0.0) as usize).min(cx - 1),
                ((f.y * cy as f64).floor().max(0.0) as usize).min(cy - 1),
            ]
        };
        let mut lists: Vec<Vec<u32>> = vec![Vec::new(); cx * cy];
        for &k in &live {
            let [a, b, c] = uv_of(k);
            let (l, h) = (cell_of(a.min(b).min(c)), cell_of(a.max(b).max(c)));
            for y in l[1]..=h[1] {
                for x in l[0]..=h[0] {
                    lists[y * cx + x].push(k as u32);
                }
            }
        }
        let mut starts = Vec::with_capacity(cx * cy + 1);
        let mut items = Vec::new();
        starts.push(0u32);
        for l in &lists {
            items.extend_from_slice(l);
            starts.push(items.len() as u32);
        }
        // Angle-weighted vertex normals, accumulated over points at the same place (a file
        // that repeats a point along a seam or a hard edge gets one normal there): within
        // WELD_POINTS of the diagonal, as a seam written from its two sides is rarely
        // bit-equal (sin 2 pi is -2.4e-16, not 0; float32 sources round at 1e-7).
        let welded = weld_points(&s.positions, WELD_POINTS * diagonal);
        let mut normals = vec![DVec3::ZERO; s.positions.len()];
        for t in &s.triangles {
            let p = t.map(|i| s.positions[i as usize]);
            let n = (p[1] - p[0]).cross(p[2] - p[0]);
            if n.length() == 0.0 {
                continue;
            }
            let n = n.normalize();
            for c in 0..3 {
                let (u, w) = (p[(c + 1) % 3] - p[c], p[(c + 2) % 3] - p[c]);
                let a = u.cross(w).length().atan2(u.dot(w));
                normals[welded[t[c] as usize]] += a * n;
            }
        }
        let mut used = vec![false; s.positions.len()];
        for t in &s.triangles {
            for &i in t {
                used[i as usize] = true;
            }
        }
        for i in 0..normals.len() {
            normals[i] = normals[welded[i]];
        }
        for (i, n) in normals.iter_mut().enumerate() {
            if !used[i] {
                continue;
            }
            if n.length() <= 1e-12 {
                return Err(surface_error(
                    "mesh",
                    format!(
                        "{name}: the normal at vertex {i} is undefined (its faces cancel out): the surface \
                         folds back on itself there"
                    ),
                ));
            }
            *n = n.normalize();
        }
        // Smallest radius of curvature: the normal's turn along every edge.
        let mut kappa = 0.0_f64;
        for t in &s.triangles {
            for e in 0..3 {
                let (i, j) = (t[e] as usize, t[(e + 1) % 3] as usize);
                let d = s.positions[j] - s.positions[i];
                let l2 = d.length_squared();
                if l2 > 0.0 {
                    kappa = kappa.max((normals[j] - normals[i]).dot(d).abs() / l2);
                }
            }
        }
        let min_radius = if kappa > 0.0 { 1.0 / kappa } else { f64::INFINITY };
        let map = SurfaceMap {
            surface: surface.clone(),
            normals,
            lo,
            hi,
            mirrored,
            cells: [cx, cy],
            starts,
            items,
            boundary,
            jacobians,
            min_radius,
            diagonal,
        };
        // Overlaps: no triangle's centroid lies strictly inside another triangle.
        for &k in &live {
            let [a, b, c] = uv_of(k);
            let centroid = (a + b + c) / 3.0;
            if let Some(other) = map
                .candidates(centroid)
                .iter()
                .map(|&j| j as usize)
                .find(|&j| j != k && barycentric(centroid, uv_of(j)).iter().all(|&w| w > 1e-6))
            {
                return Err(surface_error(
                    "uv",
                    format!(
                        "{name}: UV triangles {k} and {other} overlap at ({:.6}, {:.6}): the UV map must not \
                         overlap itself",
                        centroid.x, centroid.y
                    ),
                ));
            }
        }
        Ok(map)
    }

    fn candidates(&self, p: DVec2) -> &[u32] {
        let [cx, cy] = self.cells;
        let f = (p - self.lo) / (self.hi - self.lo);
        let x = ((f.x * cx as f64).floor().max(0.0) as usize).min(cx - 1);
        let y = ((f.y * cy as f64).floor().max(0.0) as usize).min(cy - 1);
        let c = y * cx + x;
        &self.items[self.starts[c] as usize..self.starts[c + 1] as usize]
    }

    fn uv(&self, k: usize) -> [DVec2; 3] {
        let s = &*self.surface;
        s.uv_triangles[k].map(|i| s.uvs[i as usize])
    }

    /// The barycentric combination of triangle `k`'s points and normals.
    fn combine(&self, k: usize, w: [f64; 3]) -> (DVec3, DVec3) {
        let t = self.surface.triangles[k];
        let mut p = DVec3::ZERO;
        let mut n = DVec3::ZERO;
        for c in 0..3 {
            p += w[c] * self.surface.positions[t[c] as usize];
            n += w[c] * self.normals[t[c] as usize];
        }
        (p, n)
    }

    /// The UV point of the grid's rectangle at fractions `f` (0..1 along x and y).
    pub(crate) fn uv_at(&self, f: DVec2) -> DVec2 {
        let span = self.hi - self.lo;
        let u = if self.mirrored { self.hi.x - f.x * span.x } else { self.lo.x + f.x * span.x };
        DVec2::new(u, self.lo.y + f.y * span.y)
    }

    /// The surface's point and unit normal at UV point `p`.
    pub(crate) fn eval(&self, p: DVec2) -> (DVec3, DVec3) {
        let mut best: Option<(f64, usize, [f64; 3])> = None;
        for &k in self.candidates(p) {
            let w = barycentric(p, self.uv(k as usize));
            let m = w[0].min(w[1]).min(w[2]);
            if best.is_none_or(|(b, _, _)| m > b) {
                best = Some((m, k as usize, w));
            }
        }
        let (point, normal) = match best {
            Some((m, k, w)) if m >= -1e-9 => self.combine(k, w),
            _ => self.extend(p),
        };
        (point, normal.normalize())
    }

    /// The extension past the UV map at `p`: from the nearest boundary point `q`, its point
    /// plus the Jacobian there (the boundary points' mean Jacobians, interpolated along the
    /// edge) applied to `p - q`; the normal of `q`. Continuous wherever the nearest boundary
    /// point moves continuously (everywhere but off a reflex corner of the UV map).
    fn extend(&self, p: DVec2) -> (DVec3, DVec3) {
        let s = &*self.surface;
        let mut nearest: Option<(f64, usize, f64)> = None;
        for (b, &(k, e)) in self.boundary.iter().enumerate() {
            let t = s.uv_triangles[k as usize];
            let (a, c) = (s.uvs[t[e as usize] as usize], s.uvs[t[(e as usize + 1) % 3] as usize]);
            let d = c - a;
            let f = ((p - a).dot(d) / d.length_squared()).clamp(0.0, 1.0);
            let dist = (a + f * d - p).length_squared();
            if nearest.is_none_or(|(n, _, _)| dist < n) {
                nearest = Some((dist, b, f));
            }
        }
        let Some((_, b, f)) = nearest else {
            // No boundary (a UV map closed on itself): the nearest triangle's extension.
            let k = self.candidates(p)[0] as usize;
            let w = barycentric(p, self.uv(k));
            return self.combine(k, w);
        };
        let (k, e) = self.boundary[b];
        let (k, e) = (k as usize, e as usize);
        let t = s.uv_triangles[k];
        let (i, j) = (t[e], t[(e + 1) % 3]);
        let mut w = [0.0; 3];
        w[e] = 1.0 - f;
        w[(e + 1) % 3] = f;
        let (point, normal) = self.combine(k, w);
        let q = (1.0 - f) * s.uvs[i as usize] + f * s.uvs[j as usize];
        let (ji, jj) = (self.jacobians[&i], self.jacobians[&j]);
        let d = p - q;
        let su = (1.0 - f) * ji[0] + f * jj[0];
        let sv = (1.0 - f) * ji[1] + f * jj[1];
        (point + d.x * su + d.y * sv, normal)
    }
}

/// Points closer than this (relative to the surface's diagonal) are one point for the
/// normals.
const WELD_POINTS: f64 = 1e-7;

/// Per point, the representative of the first earlier point found within `eps` of it (in a
/// fixed scan of the neighbouring `eps` cells), or itself: deterministic. Groups do not
/// merge: a point within `eps` of two groups joins one (harmless at this scale).
fn weld_points(points: &[DVec3], eps: f64) -> Vec<usize> {
    if eps.is_nan() || eps <= 0.0 {
        return (0..points.len()).collect();
    }
    let cell = |p: DVec3| (p / eps).floor().to_array().map(|c| c as i64);
    let mut cells: HashMap<[i64; 3], Vec<usize>> = HashMap::default();
    let mut out = Vec::with_capacity(points.len());
    for (i, &p) in points.iter().enumerate() {
        let c = cell(p);
        let mut found = None;
        'search: for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    if let Some(list) = cells.get(&[c[0] + dx, c[1] + dy, c[2] + dz]) {
                        for &j in list {
                            if (points[j] - p).length() <= eps {
                                found = Some(out[j]);
                                break 'search;
                            }
                        }
                    }
                }
            }
        }
        out.push(found.unwrap_or(i));
        cells.entry(c).or_default().push(i);
    }
    out
}
