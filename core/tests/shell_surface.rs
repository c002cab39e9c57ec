//! Shells on a host surface: a triangle mesh with a UV map.
//!
//! The oracles are computed here, independently of the kernel's surface map:
//! - an affine surface (a parallelogram in space, triangulated irregularly) makes the map
//!   affine, so every mapped vertex, pulled back by the test's own inverse of that affine
//!   map, lies on its flat tile, no face is refined, and the volume is the flat volume times
//!   the map's determinant; the same surface with its UV map mirrored gives the same points;
//! - a faceted cylinder: the test's own forward map (a brute-force search of the UV
//!   triangles, its own angle-weighted normals) and its Newton inverse pull every sample of
//!   every mapped triangle back to the flat box, where its distance to the flat tile's mesh,
//!   sent forward again, bounds its distance to the mapped exact tile;
//! - a full turn closed across its seam is conforming across it, and its volume is the
//!   faceted cylinder's shell volume.

use std::f64::consts::{PI, TAU};
use std::sync::Arc;

use glam::{DMat3, DVec2, DVec3};
use tessera_core::analysis::blocks::Blocks;
use tessera_core::analysis::interlock::{self, Fixed, Options};
use tessera_core::job::Control;
use tessera_core::preset::{self, Params};
use tessera_core::shell::{map_assembly, Shell, ShellAssembly, UvSurface};
use tessera_core::{Assembly, Error};

mod common;
use common::{assert_solid_and_conforming, closest_on_triangle};

fn flat(name: &str, grid: [usize; 2]) -> Assembly {
    let (mut a, _) = preset::generate(name, &Params::new(), Control::default()).expect(name);
    a.set_grid(grid[0], grid[1]).expect("grid");
    a
}

fn on_surface(a: &Assembly, spec: &str, surface: &UvSurface) -> Result<ShellAssembly, Error> {
    let shell = Shell::parse_with(spec, Some(Arc::new(surface.clone())))?;
    map_assembly(a, &shell, Control::default())
}

/// A surface over the UV rectangle `lo..hi`: an `n x m` grid of quads, each split on a
/// diagonal chosen by a hash, interior UV points moved by up to `jitter` of a cell; the
/// points are `f` of their UV points. `wrap_u`: the last column is the first one (shared
/// points, separate UV points: a closed seam).
fn grid_surface(
    n: usize,
    m: usize,
    lo: DVec2,
    hi: DVec2,
    jitter: f64,
    wrap_u: bool,
    f: impl Fn(DVec2) -> DVec3,
) -> UvSurface {
    let cell = (hi - lo) / DVec2::new(n as f64, m as f64);
    let hash = |i: usize, j: usize, k: u64| {
        let mut h = (i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
            ^ (j as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F)
            ^ k;
        h ^= h >> 29;
        h = h.wrapping_mul(0xBF58_476D_1CE4_E5B9);
        h ^= h >> 32;
        (h % 10_000) as f64 / 10_000.0
    };
    let mut uvs = Vec::new();
    for j in 0..=m {
        for i in 0..=n {
            let mut p = lo + cell * DVec2::new(i as f64, j as f64);
            if i > 0 && i < n && j > 0 && j < m {
                p += cell * jitter * DVec2::new(hash(i, j, 1) - 0.5, hash(i, j, 2) - 0.5);
            }
            uvs.push(p);
        }
    }
    let uv_id = |i: usize, j: usize| (j * (n + 1) + i) as u32;
    let columns = if wrap_u { n } else { n + 1 };
    let pos_id = |i: usize, j: usize| (j * columns + if wrap_u { i % n } else { i }) as u32;
    let mut positions = vec![DVec3::ZERO; columns * (m + 1)];
    for j in 0..=m {
        for i in 0..=n {
            positions[pos_id(i, j) as usize] = f(uvs[uv_id(i, j) as usize]);
        }
    }
    let (mut triangles, mut uv_triangles) = (Vec::new(), Vec::new());
    for j in 0..m {
        for i in 0..n {
            let corners = [(i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)];
            let tris = if hash(i, j, 3) < 0.5 { [[0, 1, 2], [0, 2, 3]] } else { [[0, 1, 3], [1, 2, 3]] };
            for t in tris {
                triangles.push(t.map(|c: usize| pos_id(corners[c].0, corners[c].1)));
                uv_triangles.push(t.map(|c: usize| uv_id(corners[c].0, corners[c].1)));
            }
        }
    }
    UvSurface::new(positions, triangles, uvs, uv_triangles, "test grid").expect("a valid surface")
}

/// The affine surface of the tests: `O + u A + v B` over `u in 0.2..1.7`, `v in -0.5..0.4`.
struct Affine {
    o: DVec3,
    a: DVec3,
    b: DVec3,
    lo: DVec2,
    hi: DVec2,
}

impl Affine {
    fn new() -> Affine {
        Affine {
            o: DVec3::new(0.3, -1.2, 2.0),
            a: DVec3::new(2.0, 0.5, 0.3),
            b: DVec3::new(-0.4, 1.7, 0.9),
            lo: DVec2::new(0.2, -0.5),
            hi: DVec2::new(1.7, 0.4),
        }
    }

    fn point(&self, uv: DVec2) -> DVec3 {
        self.o + uv.x * self.a + uv.y * self.b
    }

    fn surface(&self) -> UvSurface {
        grid_surface(7, 5, self.lo, self.hi, 0.6, false, |uv| self.point(uv))
    }

    /// The flat point of shell point `q`: the inverse of the affine map composed with the
    /// grid's rectangle onto the UV bounds and the thickness scale `sz`.
    fn pull_back(&self, q: DVec3, extent: DVec3, sz: f64) -> DVec3 {
        let n = self.a.cross(self.b).normalize();
        let uvw = DMat3::from_cols(self.a, self.b, n).inverse() * (q - self.o);
        let span = self.hi - self.lo;
        DVec3::new(
            (uvw.x - self.lo.x) / span.x * extent.x,
            (uvw.y - self.lo.y) / span.y * extent.y,
            uvw.z / sz + 0.5 * extent.z,
        )
    }

    fn determinant(&self, extent: DVec3, sz: f64) -> f64 {
        let span = self.hi - self.lo;
        self.a.cross(self.b).length() * span.x * span.y / (extent.x * extent.y) * sz
    }
}

/// Largest distance of a mapped vertex, pulled back, from its flat tile.
fn worst_pull_back(flat: &Assembly, s: &ShellAssembly, pull: impl Fn(DVec3) -> DVec3) -> f64 {
    let mut worst: f64 = 0.0;
    for (i, inst) in s.instances.iter().enumerate() {
        let tile = &flat.tiles[inst.tile];
        let tris: Vec<[DVec3; 3]> =
            tile.triangles.iter().map(|t| t.map(|k| tile.vertices[k as usize] + inst.translation)).collect();
        for &q in &s.tiles[i].vertices {
            let p = pull(q);
            let d = tris
                .iter()
                .map(|f| (closest_on_triangle(p, f[0], f[1], f[2]) - p).length())
                .fold(f64::INFINITY, f64::min);
            worst = worst.max(d);
        }
    }
    worst
}

#[test]
fn an_affine_surface_maps_every_tile_affinely_without_refinement() {
    let affine = Affine::new();
    let surface = affine.surface();
    for (name, grid) in [("hex-quad-hex", [3, 2]), ("pa2d", [3, 3]), ("pent-quad-pent", [2, 2])] {
        let a = flat(name, grid);
        let t = a.domain.size.z;
        let extent = DVec3::new(grid[0] as f64 * a.domain.size.x, grid[1] as f64 * a.domain.size.y, t);
        let flat_volume: f64 = a.tiles.iter().map(|t| t.volume()).sum::<f64>() * (grid[0] * grid[1]) as f64;
        for (spec, sz) in [("surface", 1.0), ("surface:thickness=0.37", 0.37 / t)] {
            let s = on_surface(&a, spec, &surface).unwrap_or_else(|e| panic!("{name} {spec}: {e}"));
            assert_solid_and_conforming(&s);
            for (i, inst) in s.instances.iter().enumerate() {
                assert_eq!(
                    s.tiles[i].triangles.len(),
                    a.tiles[inst.tile].triangles.len(),
                    "{name} {spec}: an affine map refines no face ({})",
                    s.names[i]
                );
            }
            let worst = worst_pull_back(&a, &s, |q| affine.pull_back(q, extent, sz));
            assert!(worst < 1e-9, "{name} {spec}: a vertex pulls back {worst:.2e} off its flat tile");
            let expected = flat_volume * affine.determinant(extent, sz);
            assert!(
                (s.volume() - expected).abs() < 1e-9 * expected,
                "{name} {spec}: volume {} vs {expected}",
                s.volume()
            );
        }
        // The same surface with its UV map mirrored in u (every UV triangle clockwise): the
        // kernel mirrors u back, so the shell is the same, point for point.
        let mut mirrored = surface.clone();
        for uv in &mut mirrored.uvs {
            uv.x = affine.lo.x + affine.hi.x - uv.x;
        }
        let s = on_surface(&a, "surface", &surface).expect("surface");
        let m = on_surface(&a, "surface", &mirrored).expect("mirrored surface");
        assert_solid_and_conforming(&m);
        for (p, q) in s.tiles.iter().zip(&m.tiles) {
            assert_eq!(p.triangles, q.triangles, "{name}: same refinement");
            for (x, y) in p.vertices.iter().zip(&q.vertices) {
                assert!((*x - *y).length() < 1e-12, "{name}: mirrored UV map moved {x} to {y}");
            }
        }
    }
}

/// The test's own map of a faceted surface: brute-force point location in the UV map,
/// angle-weighted vertex normals; `None` outside the UV map.
struct Faceted<'a> {
    s: &'a UvSurface,
    normals: Vec<DVec3>,
    lo: DVec2,
    span: DVec2,
    extent: DVec3,
}

impl<'a> Faceted<'a> {
    fn new(s: &'a UvSurface, extent: DVec3) -> Faceted<'a> {
        let mut normals = vec![DVec3::ZERO; s.positions.len()];
        for t in &s.triangles {
            let p = t.map(|i| s.positions[i as usize]);
            let n = (p[1] - p[0]).cross(p[2] - p[0]).normalize();
            for c in 0..3 {
                let (e, f) = (p[(c + 1) % 3] - p[c], p[(c + 2) % 3] - p[c]);
                normals[t[c] as usize] += e.angle_between(f) * n;
            }
        }
        let normals = normals.into_iter().map(|n| n.normalize_or_zero()).collect();
        let lo = s.uvs.iter().fold(DVec2::splat(f64::INFINITY), |a, &b| a.min(b));
        let hi = s.uvs.iter().fold(DVec2::splat(f64::NEG_INFINITY), |a, &b| a.max(b));
        Faceted { s, normals, lo, span: hi - lo, extent }
    }

    fn forward(&self, p: DVec3) -> Option<DVec3> {
        let uv = self.lo + self.span * DVec2::new(p.x / self.extent.x, p.y / self.extent.y);
        for (k, t) in self.s.uv_triangles.iter().enumerate() {
            let [a, b, c] = t.map(|i| self.s.uvs[i as usize]);
            let d = (b - a).perp_dot(c - a);
            let (u, v) = ((uv - a).perp_dot(c - a) / d, (b - a).perp_dot(uv - a) / d);
            if u >= -1e-12 && v >= -1e-12 && u + v <= 1.0 + 1e-12 {
                let w = [1.0 - u - v, u, v];
                let tri = self.s.triangles[k];
                let (mut x, mut n) = (DVec3::ZERO, DVec3::ZERO);
                for c in 0..3 {
                    x += w[c] * self.s.positions[tri[c] as usize];
                    n += w[c] * self.normals[tri[c] as usize];
                }
                return Some(x + (p.z - 0.5 * self.extent.z) * n.normalize());
            }
        }
        None
    }

    /// Newton from `start` with a central-difference Jacobian.
    fn inverse(&self, q: DVec3, start: DVec3) -> Option<DVec3> {
        let mut p = start;
        for _ in 0..8 {
            let f = self.forward(p)? - q;
            if f.length() < 1e-13 {
                break;
            }
            let h = 1e-6;
            let mut cols = [DVec3::ZERO; 3];
            for (a, col) in cols.iter_mut().enumerate() {
                let mut e = DVec3::ZERO;
                e[a] = h;
                *col = (self.forward(p + e)? - self.forward(p - e)?) / (2.0 * h);
            }
            p -= DMat3::from_cols(cols[0], cols[1], cols[2]).inverse() * f;
        }
        ((self.forward(p)? - q).length() < 1e-9).then_some(p)
    }
}

/// A faceted circular cylinder about the y axis, crown up: `n` facets over `sweep` radians,
/// `m` rows over `length`; UV the unit square.
fn faceted_cylinder(radius: f64, sweep: f64, length: f64, n: usize, m: usize, closed: bool) -> UvSurface {
    grid_surface(n, m, DVec2::ZERO, DVec2::ONE, 0.0, closed, |uv| {
        let th = (uv.x - 0.5) * sweep;
        DVec3::new(radius * th.sin(), uv.y * length, radius * th.cos())
    })
}

#[test]
fn a_faceted_vault_is_solid_conforming_and_within_the_tolerance_of_the_mapped_tiles() {
    let (radius, sweep, length) = (4.0, 120f64.to_radians(), 6.0);
    let surface = faceted_cylinder(radius, sweep, length, 24, 8, false);
    for (name, grid) in [("pa2d", [6, 4]), ("hex-quad-hex", [4, 3]), ("pent-quad-pent", [3, 3])] {
        let a = flat(name, grid);
        let extent =
            DVec3::new(grid[0] as f64 * a.domain.size.x, grid[1] as f64 * a.domain.size.y, a.domain.size.z);
        let s = on_surface(&a, "surface", &surface).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_solid_and_conforming(&s);
        let oracle = Faceted::new(&surface, extent);
        let mut worst: f64 = 0.0;
        let mut checked = 0usize;
        let triangles = s.triangle_count() as usize;
        let stride = (triangles / 1500).max(1);
        for (i, inst) in s.instances.iter().enumerate() {
            let tile = &a.tiles[inst.tile];
            let tris: Vec<[DVec3; 3]> = tile
                .triangles
                .iter()
                .map(|t| t.map(|k| tile.vertices[k as usize] + inst.translation))
                .collect();
            let mapped = &s.tiles[i];
            // A spread of a few thousand triangles (the oracle's search is brute force).
            for t in mapped.triangles.iter().skip(i % stride).step_by(stride) {
                let [p0, p1, p2] = t.map(|k| mapped.vertices[k as usize]);
                for w in [[1.0, 1.0, 1.0], [1.0, 1.0, 0.0], [0.0, 1.0, 1.0], [1.0, 0.0, 1.0], [4.0, 1.0, 1.0]]
                {
                    let q = (p0 * w[0] + p1 * w[1] + p2 * w[2]) / (w[0] + w[1] + w[2]);
                    // Start from the smooth cylinder's inverse.
                    let th = q.x.atan2(q.z);
                    let start = DVec3::new(
                        (th / sweep + 0.5) * extent.x,
                        q.y / length * extent.y,
                        (q.x.hypot(q.z) - radius) + 0.5 * extent.z,
                    );
                    // Samples past the UV map (the outline's jag) are extrapolated by the
                    // kernel; this oracle checks the ones inside.
                    let Some(p) = oracle.inverse(q, start) else { continue };
                    let (mut best, mut at) = (f64::INFINITY, p);
                    for f in &tris {
                        let x = closest_on_triangle(p, f[0], f[1], f[2]);
                        if (x - p).length_squared() < best {
                            best = (x - p).length_squared();
                            at = x;
                        }
                    }
                    let Some(back) = oracle.forward(at) else { continue };
                    worst = worst.max((back - q).length());
                    checked += 1;
                }
            }
        }
        let total = triangles.div_ceil(stride) * 5;
        assert!(checked * 10 > total * 8, "{name}: only {checked} of {total} samples inside the UV map");
        assert!(
            worst <= s.map.tolerance,
            "{name}: a mapped point is {worst:.3e} from the mapped flat tile (tolerance {:.3e})",
            s.map.tolerance
        );
        eprintln!(
            "{name}: {triangles} triangles, worst deviation {:.1} % of the tolerance over {checked} samples",
            100.0 * worst / s.map.tolerance
        );
    }
}

#[test]
fn a_surface_closed_across_its_seam_joins_the_grid_to_itself() {
    let (radius, length, n) = (3.0, 4.0, 64);
    let surface = faceted_cylinder(radius, TAU, length, n, 4, true);
    let a = flat("pa2d", [8, 3]);
    let s = on_surface(&a, "surface:closed=x", &surface).expect("closed surface");
    assert!(s.map.closed[0] && !s.map.closed[1]);
    let seam = assert_solid_and_conforming(&s);
    assert!(seam > 0, "faces are matched across the seam");
    // The shell of the faceted cylinder: the facets' area times the thickness, to the
    // second order in the thickness over the radius (the offset of a flat facet along
    // blended normals).
    let t = a.domain.size.z;
    let chord = 2.0 * radius * (PI / n as f64).sin();
    let expected = n as f64 * chord * length * t;
    let v = s.volume();
    assert!(
        (v - expected).abs() < 2e-3 * expected,
        "closed faceted cylinder: volume {v} vs the facets' shell {expected}"
    );
    // Open, the same surface leaves a gap at the seam: nothing is matched across it.
    let open = on_surface(&a, "surface", &surface).expect("open surface");
    assert_eq!(assert_solid_and_conforming(&open), 0);
    // The tube written with its seam points twice, from both sides (sin(-pi) and sin(pi):
    // 2.4e-16 apart, not bit-equal): one normal on the seam all the same. (With a normal per
    // side, the map jumped by half a facet's turn there and the refinement ran to the
    // triangle budget.)
    let twice = faceted_cylinder(radius, TAU, length, n, 4, false);
    let joined = on_surface(&a, "surface:closed=x", &twice).expect("seam written twice");
    assert!(assert_solid_and_conforming(&joined) > 0);
    assert!(
        (joined.volume() - v).abs() < 1e-9 * v && joined.triangle_count() == s.triangle_count(),
        "seam written twice: volume {} and {} triangles vs {v} and {}",
        joined.volume(),
        joined.triangle_count(),
        s.triangle_count()
    );
    // Same input, same output.
    let again = on_surface(&a, "surface:closed=x", &surface).expect("again");
    for (p, q) in s.tiles.iter().zip(&again.tiles) {
        assert_eq!(p.vertices, q.vertices);
        assert_eq!(p.triangles, q.triangles);
    }
}

/// A faceted spherical band (a UV sphere's rings between polar angles 22.5 and 67.5
/// degrees, 32 segments, as Blender's primitive makes it): creases in both directions. The
/// refinement used to run away on it (a zero-area sliver of pa2d's flat mesh, and needles
/// grown on long unmarked edges, bisected for ever until the 5e7-triangle budget).
#[test]
fn a_faceted_sphere_band_refines_to_a_bounded_mesh_and_the_spheres_volume() {
    let (radius, t1, t2) = (4.0, 22.5f64.to_radians(), 67.5f64.to_radians());
    let surface = grid_surface(32, 4, DVec2::ZERO, DVec2::ONE, 0.0, true, |uv| {
        let (phi, th) = (TAU * uv.x, t2 + uv.y * (t1 - t2));
        radius * DVec3::new(th.sin() * phi.cos(), th.sin() * phi.sin(), th.cos())
    });
    let a = flat("pa2d", [8, 2]);
    let thickness = 0.25;
    let s = on_surface(&a, &format!("surface:closed=x,thickness={thickness}"), &surface).expect("band");
    let triangles = s.triangle_count();
    assert!(triangles < 2_000_000, "{triangles} triangles for 64 tiles");
    assert!(assert_solid_and_conforming(&s) > 0, "faces are matched across the seam");
    let (outer, inner) = (radius + 0.5 * thickness, radius - 0.5 * thickness);
    let exact = TAU / 3.0 * (outer.powi(3) - inner.powi(3)) * (t1.cos() - t2.cos());
    let v = s.volume();
    // The facets (chords of 11.25-degree arcs both ways) lose under 1.5 % of the area.
    assert!((v - exact).abs() < 0.015 * exact, "band volume {v} vs the sphere's {exact}");
    eprintln!("sphere band: {triangles} triangles, volume {v:.6} (sphere {exact:.6})");
}

/// A rippled sheet (creases in every direction, both curvature signs) under hex-quad-hex:
/// every tile closed, manifold and conforming. (A first version of the needle finish left
/// pairs of opposite faces on such a sheet.)
#[test]
fn a_rippled_sheet_gives_solid_conforming_tiles() {
    let surface = grid_surface(13, 9, DVec2::ZERO, DVec2::ONE, 0.0, false, |uv| {
        let (x, y) = (6.0 * uv.x - 3.0, 6.0 * uv.y - 3.0);
        DVec3::new(x, y, 0.6 * (0.8 * x).sin() * (0.5 * y).cos())
    });
    let a = flat("hex-quad-hex", [3, 2]);
    let s = on_surface(&a, "surface:thickness=0.3", &surface).expect("sheet");
    assert!(s.report().valid, "{}", s.report().summary());
    assert_solid_and_conforming(&s);
}

#[test]
fn a_vault_on_a_faceted_surface_interlocks_as_on_the_analytic_cylinder() {
    let a = flat("pa2d", [6, 3]);
    let (w, h) = (6.0 * a.domain.size.x, 3.0 * a.domain.size.y);
    let radius = 4.0;
    let sweep = w / radius;
    let surface = faceted_cylinder(radius, sweep, h, 48, 6, false);
    let faceted = on_surface(&a, "surface:tolerance=0.02", &surface).expect("surface");
    let analytic: Shell = format!("cylinder:radius={radius},tolerance=0.02").parse().expect("cylinder");
    let analytic = map_assembly(&a, &analytic, Control::default()).expect("cylinder");
    let verdict = |s: &ShellAssembly| {
        let blocks = Blocks::from_shell(s).expect("blocks");
        let options = Options { fixed: Fixed::Rim, single: false };
        let r = interlock::analyse_blocks(&blocks, &options, Control::default()).expect("analyse");
        (r.interlocked, r.fixed.len())
    };
    assert_eq!(verdict(&faceted), verdict(&analytic), "same frame, same verdict");
}

fn expect_shell_error(result: Result<impl std::fmt::Debug, Error>, key: &str, words: &[&str]) {
    match result {
        Err(Error::Shell { kind, key: k, reason }) => {
            assert_eq!(kind, "surface");
            assert_eq!(k, key, "{reason}");
            for w in words {
                assert!(reason.contains(w), "'{reason}' lacks '{w}'");
            }
        }
        other => panic!("expected a surface error on {key}, got {other:?}"),
    }
}

#[test]
fn bad_surfaces_are_named_errors() {
    let a = flat("pa2d", [2, 2]);
    let square = |uvs: Vec<DVec2>, uv_triangles: Vec<[u32; 3]>| {
        let positions = vec![
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(4.0, 0.0, 0.0),
            DVec3::new(4.0, 4.0, 0.0),
            DVec3::new(0.0, 4.0, 0.0),
        ];
        UvSurface::new(positions, vec![[0, 1, 2], [0, 2, 3]], uvs, uv_triangles, "square")
    };
    let unit = vec![DVec2::new(0.0, 0.0), DVec2::new(1.0, 0.0), DVec2::new(1.0, 1.0), DVec2::new(0.0, 1.0)];
    // Faces without UV corners.
    expect_shell_error(
        UvSurface::parse_obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "plain.obj"),
        "file",
        &["plain.obj", "line 4", "UV (vt)"],
    );
    expect_shell_error(
        UvSurface::parse_obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/7\n", "bad.obj"),
        "file",
        &["line 7", "UV (vt) index 7 with 3"],
    );
    // Index out of range, mismatched counts.
    expect_shell_error(square(unit.clone(), vec![[0, 1, 2]]), "uv", &["2 triangles but 1 UV"]);
    expect_shell_error(square(unit.clone(), vec![[0, 1, 2], [0, 2, 9]]), "uv", &["UV point 9 of 4"]);
    // Folded: the second UV triangle runs the other way round.
    let folded = square(
        vec![DVec2::new(0.0, 0.0), DVec2::new(1.0, 0.0), DVec2::new(1.0, 1.0), DVec2::new(1.0, -1.0)],
        vec![[0, 1, 2], [0, 2, 3]],
    )
    .expect("a surface");
    expect_shell_error(on_surface(&a, "surface", &folded), "uv", &["folded", "1 of 2"]);
    // Overlapping: both triangles over the same half of the square.
    let twice = square(
        vec![
            DVec2::new(0.0, 0.0),
            DVec2::new(1.0, 0.0),
            DVec2::new(1.0, 1.0),
            DVec2::new(0.0, 0.0),
            DVec2::new(1.0, 0.0),
            DVec2::new(1.0, 1.0),
            DVec2::new(0.0, 1.0),
        ],
        vec![[0, 1, 2], [3, 4, 5]],
    )
    .expect("a surface");
    expect_shell_error(on_surface(&a, "surface", &twice), "uv", &["overlap"]);
    // Half the rectangle covered.
    let half = UvSurface::new(
        vec![DVec3::ZERO, DVec3::X, DVec3::Y],
        vec![[0, 1, 2]],
        unit.clone(),
        vec![[0, 1, 3]],
        "half",
    )
    .expect("a surface");
    expect_shell_error(on_surface(&a, "surface", &half), "uv", &["covers 50.0 %", "at least 90 %"]);
    // A collapsed face: two corners at one point (a pole).
    let pole = UvSurface::new(
        vec![DVec3::ZERO, DVec3::X, DVec3::new(0.5, 1.0, 0.0)],
        vec![[0, 1, 2], [0, 2, 2]],
        unit.clone(),
        vec![[0, 1, 2], [0, 2, 3]],
        "pole",
    )
    .expect("a surface");
    expect_shell_error(on_surface(&a, "surface", &pole), "uv", &["triangle 1", "degenerates"]);
    // Too thick for the curvature: the offsets would fold.
    let tight = faceted_cylinder(0.3, PI, 2.0, 16, 2, false);
    expect_shell_error(on_surface(&a, "surface", &tight), "thickness", &["fold", "a thickness below"]);
    expect_shell_error(
        on_surface(&a, "surface:thickness=0.61", &tight),
        "thickness",
        &["the thickness 0.61"],
    );
    assert!(on_surface(&a, "surface:thickness=0.2,tolerance=0.01", &tight).is_ok());
    // A seam that is not closed.
    let open = faceted_cylinder(3.0, PI, 2.0, 16, 2, false);
    expect_shell_error(on_surface(&a, "surface:closed=x", &open), "closed", &["does not close", "along x"]);
    expect_shell_error(on_surface(&a, "surface:closed=z", &open), "closed", &["expected x, y or xy"]);
    // No mesh at all, and two.
    expect_shell_error("surface:thickness=1".parse::<Shell>(), "file", &["missing", "UV map"]);
    let path = std::env::temp_dir().join(format!("tessera-surface-{}.obj", std::process::id()));
    std::fs::write(&path, "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n").expect("ok");
    let spec = format!("surface:file={}", path.display());
    let read = spec.parse::<Shell>().expect("a surface file");
    assert_eq!(read.to_string(), spec, "the spec reads back");
    expect_shell_error(Shell::parse_with(&spec, Some(Arc::new(open.clone()))), "file", &["not both"]);
    std::fs::remove_file(&path).ok();
    expect_shell_error(format!("surface:file={}", path.display()).parse::<Shell>(), "file", &["cannot read"]);
}

#[test]
fn obj_polygons_are_triangulated_in_the_uv_plane() {
    // An L-shaped hexagon (not convex) with its UV map: six corners, four triangles, the
    // UV map's area that of the L.
    let text = "v 0 0 0\nv 2 0 0\nv 2 1 0\nv 1 1 0\nv 1 2 0\nv 0 2 0\n\
                vt 0 0\nvt 1 0\nvt 1 0.5\nvt 0.5 0.5\nvt 0.5 1\nvt 0 1\n\
                f 1/1 2/2 3/3 4/4 5/5 6/6\n";
    let s = UvSurface::parse_obj(text, "l.obj").expect("L");
    assert_eq!(s.triangles.len(), 4);
    let area: f64 = s
        .uv_triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| s.uvs[i as usize]);
            0.5 * (b - a).perp_dot(c - a)
        })
        .sum();
    assert!((area - 0.75).abs() < 1e-12, "UV area {area}");
    for t in &s.uv_triangles {
        let [a, b, c] = t.map(|i| s.uvs[i as usize]);
        assert!((b - a).perp_dot(c - a) > 0.0, "every triangle keeps the polygon's winding");
    }
}
