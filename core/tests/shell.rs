//! Shells: flat assemblies mapped onto a cylinder, a dome, a saddle and a torus.
//!
//! The oracles are computed here, independently of the kernel's map and refinement:
//! analytic shell volumes (an annular sector, a spherical band, Pappus for the torus, and
//! Steiner's formula `T A + T^3/12 * integral of K` integrated by Gauss-Legendre for the
//! saddle); the inverse of each map (written here from its own formulas) pulls every sample of
//! every mapped triangle back to the flat box, where its distance to the flat tile's mesh, sent
//! forward again, bounds its distance to the mapped exact tile; interfaces are compared
//! triangle by triangle between the partners, across closed seams too.

use std::f64::consts::{PI, TAU};

use glam::DVec3;
use tessera_core::analysis::blocks::Blocks;
use tessera_core::analysis::interlock::{self, Fixed, Options, Witness};
use tessera_core::job::Control;
use tessera_core::preset::{self, Params};
use tessera_core::shell::{map_assembly, Shell, ShellAssembly};
use tessera_core::tiles::{congruence_classes, RigidMap, ShapeClasses, CONGRUENCE_TOLERANCE};
use tessera_core::{Assembly, Error, Tile};

mod common;
use common::{assert_solid_and_conforming, closest_on_triangle};

fn flat(name: &str, grid: [usize; 2]) -> Assembly {
    let (mut a, _) = preset::generate(name, &Params::new(), Control::default()).expect(name);
    a.set_grid(grid[0], grid[1]).expect("grid");
    a
}

fn shell(a: &Assembly, spec: &str) -> ShellAssembly {
    let s: Shell = spec.parse().expect(spec);
    map_assembly(a, &s, Control::default()).unwrap_or_else(|e| panic!("{spec}: {e}"))
}

/// The test's own forward map and its inverse, from the formulas of each surface.
struct Oracle {
    spec: Spec,
    extent: DVec3,
}

#[derive(Clone, Copy)]
enum Spec {
    /// radius, sweep (radians), length.
    Cylinder(f64, f64, f64),
    /// radius, rim polar angle, top polar angle, sweep.
    Sphere(f64, f64, f64, f64),
    /// a, b.
    Saddle(f64, f64),
    /// R, r.
    Torus(f64, f64),
}

impl Oracle {
    fn forward(&self, q: DVec3) -> DVec3 {
        let e = self.extent;
        let (xi, eta, zeta) = (q.x - e.x / 2.0, q.y - e.y / 2.0, q.z - e.z / 2.0);
        match self.spec {
            Spec::Cylinder(r, sweep, length) => {
                let th = xi / e.x * sweep;
                DVec3::new((r + zeta) * th.sin(), eta / e.y * length, (r + zeta) * th.cos())
            }
            Spec::Sphere(r, rim, top, sweep) => {
                let phi = xi / e.x * sweep;
                let th = rim - q.y / e.y * (rim - top);
                (r + zeta) * DVec3::new(th.sin() * phi.cos(), th.sin() * phi.sin(), th.cos())
            }
            Spec::Saddle(a, b) => {
                let n = DVec3::new(-xi / a, eta / b, 1.0).normalize();
                DVec3::new(xi, eta, xi * xi / (2.0 * a) - eta * eta / (2.0 * b)) + zeta * n
            }
            Spec::Torus(big, small) => {
                let (u, v) = (q.x / e.x * TAU, q.y / e.y * TAU);
                let rho = big + (small + zeta) * v.cos();
                DVec3::new(rho * u.cos(), rho * u.sin(), (small + zeta) * v.sin())
            }
        }
    }

    /// The flat point of `p`, its periodic coordinates moved next to `near`.
    fn inverse(&self, p: DVec3, near: DVec3) -> DVec3 {
        let e = self.extent;
        let close = |x: f64, period: f64, target: f64| x + ((target - x) / period).round() * period;
        match self.spec {
            Spec::Cylinder(r, sweep, length) => {
                let th = p.x.atan2(p.z);
                let x = close(th / sweep * e.x + e.x / 2.0, TAU / sweep * e.x, near.x);
                let rho = (p.x * p.x + p.z * p.z).sqrt();
                DVec3::new(x, p.y / length * e.y + e.y / 2.0, rho - r + e.z / 2.0)
            }
            Spec::Sphere(r, rim, top, sweep) => {
                let d = p.length();
                let phi = p.y.atan2(p.x);
                let x = close(phi / sweep * e.x + e.x / 2.0, TAU / sweep * e.x, near.x);
                let th = (p.z / d).acos();
                DVec3::new(x, (rim - th) / (rim - top) * e.y, d - r + e.z / 2.0)
            }
            Spec::Saddle(..) => {
                // Newton on forward(q) = p from the point straight below.
                let mut q = DVec3::new(p.x + e.x / 2.0, p.y + e.y / 2.0, e.z / 2.0);
                for _ in 0..30 {
                    let f = self.forward(q) - p;
                    let h = 1e-6;
                    let col = |d: DVec3| (self.forward(q + d * h) - self.forward(q - d * h)) / (2.0 * h);
                    let j = glam::DMat3::from_cols(col(DVec3::X), col(DVec3::Y), col(DVec3::Z));
                    q -= j.inverse() * f;
                    if f.length() < 1e-14 {
                        break;
                    }
                }
                q
            }
            Spec::Torus(big, small) => {
                let u = p.y.atan2(p.x);
                let rho = (p.x * p.x + p.y * p.y).sqrt();
                let v = p.z.atan2(rho - big);
                let d = ((rho - big).powi(2) + p.z * p.z).sqrt();
                DVec3::new(
                    close(u / TAU * e.x, e.x, near.x),
                    close(v / TAU * e.y, e.y, near.y),
                    d - small + e.z / 2.0,
                )
            }
        }
    }
}

/// The volume of the mapped flat tiles, `integral of det J` over them, computed here: by the
/// divergence theorem with the field `(0, 0, G)`, `G(x, y, z) = integral_0^z det J ds`, over
/// the flat tiles' triangles (midpoint rule), `det J` by central differences of the
/// oracle's forward map (quadratic in the offset, so 3-point Gauss-Legendre in `s` is exact).
fn mapped_volume(flat: &Assembly, oracle: &Oracle) -> f64 {
    let h = 1e-5;
    let det = |q: DVec3| {
        let col = |d: DVec3| (oracle.forward(q + d * h) - oracle.forward(q - d * h)) / (2.0 * h);
        glam::DMat3::from_cols(col(DVec3::X), col(DVec3::Y), col(DVec3::Z)).determinant()
    };
    let gauss =
        [(-0.774_596_669_241_483_4, 5.0 / 9.0), (0.0, 8.0 / 9.0), (0.774_596_669_241_483_4, 5.0 / 9.0)];
    let g = |q: DVec3| -> f64 {
        gauss.iter().map(|&(t, w)| w * det(DVec3::new(q.x, q.y, 0.5 * q.z * (1.0 + t)))).sum::<f64>()
            * 0.5
            * q.z
    };
    let mut total = 0.0;
    for inst in flat.instances() {
        let tile = &flat.tiles[inst.tile];
        for t in &tile.triangles {
            let [a, b, c] = t.map(|k| tile.vertices[k as usize] + inst.translation);
            let n = 0.5 * (b - a).cross(c - a);
            if n.z == 0.0 {
                continue;
            }
            let mid = [(a + b) * 0.5, (b + c) * 0.5, (c + a) * 0.5];
            total += n.z * mid.iter().map(|&m| g(m)).sum::<f64>() / 3.0;
        }
    }
    total
}

/// Largest distance, over samples of the mapped triangles of `tiles`, to the mapped flat
/// tile: each sample pulled back, its closest point on the flat mesh sent forward.
fn worst_deviation(flat: &Assembly, s: &ShellAssembly, oracle: &Oracle, tiles: &[usize]) -> f64 {
    let mut worst: f64 = 0.0;
    for &i in tiles {
        let inst = s.instances[i];
        let tile = &flat.tiles[inst.tile];
        let tris: Vec<[DVec3; 3]> =
            tile.triangles.iter().map(|t| t.map(|k| tile.vertices[k as usize] + inst.translation)).collect();
        let centre = tile.centroid() + inst.translation;
        let mapped = &s.tiles[i];
        for t in &mapped.triangles {
            let [a, b, c] = t.map(|k| mapped.vertices[k as usize]);
            for w in [[1.0, 1.0, 1.0], [1.0, 1.0, 0.0], [0.0, 1.0, 1.0], [1.0, 0.0, 1.0], [4.0, 1.0, 1.0]] {
                let sum: f64 = w.iter().sum();
                let p = (a * w[0] + b * w[1] + c * w[2]) / sum;
                let q = oracle.inverse(p, centre);
                let mut best = f64::INFINITY;
                let mut at = q;
                for f in &tris {
                    let x = closest_on_triangle(q, f[0], f[1], f[2]);
                    let d = (x - q).length_squared();
                    if d < best {
                        best = d;
                        at = x;
                    }
                }
                worst = worst.max((oracle.forward(at) - p).length());
            }
        }
    }
    worst
}

/// Area of the shell's outer boundary, bounded above: both caps and the outline walls.
fn check_volume(s: &ShellAssembly, exact: f64, area: f64) {
    let v = s.volume();
    let bound = s.map.tolerance * area;
    assert!(
        (v - exact).abs() <= bound,
        "{}: volume {v} vs exact {exact}: off by {:.3e} > {bound:.3e}",
        s.shell,
        (v - exact).abs()
    );
}

#[test]
fn cylinders_part_and_full_are_solid_conforming_and_true_to_the_map() {
    for (name, grid, around) in
        [("pa2d", [4, 3], [4, 2]), ("hex-quad-hex", [2, 2], [3, 1]), ("pent-quad-pent", [2, 2], [8, 1])]
    {
        let a = flat(name, grid);
        let [w, h, t] = a.domain.size.to_array();
        let (x, y) = (grid[0] as f64 * w, grid[1] as f64 * h);
        // A part: a 100 degree arc; a full turn at the radius that fits the width.
        let r = x / (100f64.to_radians());
        let part = shell(&a, &format!("cylinder:radius={r},angle=100"));
        assert_eq!(assert_solid_and_conforming(&part), 0);
        let sweep = 100f64.to_radians();
        check_volume(&part, sweep * r * t * y, 2.0 * sweep * r * y + 2.0 * t * (x + y));
        let oracle = Oracle { spec: Spec::Cylinder(r, sweep, y), extent: part.map.extent };
        // The two oracles agree where the outline's jags do not matter (det J of a cylinder
        // does not depend on x or y).
        let integral = mapped_volume(&a, &oracle);
        assert!(
            (integral - sweep * r * t * y).abs() < 1e-6 * integral,
            "{integral} vs {}",
            sweep * r * t * y
        );
        let worst = worst_deviation(&a, &part, &oracle, &[0, part.tiles.len() - 1]);
        assert!(worst <= part.map.tolerance, "{name} part: {worst:.3e} > {:.3e}", part.map.tolerance);

        // A full turn, 2 % stretched around, twice as long as the grid is high.
        let a = flat(name, around);
        let (x, y) = (around[0] as f64 * w, around[1] as f64 * h);
        let r = x / TAU * 1.02;
        let full = shell(&a, &format!("cylinder:radius={r},turn=full,length={}", 2.0 * y));
        assert!(assert_solid_and_conforming(&full) > 0, "{name}: nothing crosses the seam");
        check_volume(&full, TAU * r * t * 2.0 * y, 2.0 * TAU * r * 2.0 * y + 2.0 * TAU * r * t);
        let oracle = Oracle { spec: Spec::Cylinder(r, TAU, 2.0 * y), extent: full.map.extent };
        let worst = worst_deviation(&a, &full, &oracle, &[0, full.tiles.len() / 2]);
        assert!(worst <= full.map.tolerance, "{name} full: {worst:.3e} > {:.3e}", full.map.tolerance);
    }
}

#[test]
fn dome_saddle_and_torus_match_their_analytic_volumes() {
    for (name, grid) in [("pa2d", [9, 2]), ("hex-quad-hex", [6, 2])] {
        let a = flat(name, grid);
        let [w, h, t] = a.domain.size.to_array();
        let (x, y) = (grid[0] as f64 * w, grid[1] as f64 * h);

        // Dome: rim at 80 degrees from the pole, the mid-band circle fitting the width.
        let rim = 80f64.to_radians();
        let mut r = x / TAU;
        for _ in 0..50 {
            r = x / (TAU * (rim - 0.5 * y / r).sin());
        }
        let dome = shell(&a, &format!("sphere:radius={r},angle=80,tolerance={}", 2e-3 * r));
        assert_solid_and_conforming(&dome);
        let top = rim - y / r;
        // The band's volume is analytic; the tiles' outline is jagged at the rim and the
        // oculus, where det J varies with y, so the tiles' own integral is the reference.
        let band = TAU / 3.0 * ((r + t / 2.0).powi(3) - (r - t / 2.0).powi(3)) * (top.cos() - rim.cos());
        let oracle = Oracle { spec: Spec::Sphere(r, rim, top, TAU), extent: dome.map.extent };
        let exact = mapped_volume(&a, &oracle);
        assert!((exact - band).abs() < 0.2 * band, "{name}: tiles' integral {exact} vs band {band}");
        let area = TAU * r * r * (top.cos() - rim.cos());
        check_volume(&dome, exact, 2.5 * area + TAU * r * t * 2.0);
        let last = dome.tiles.len() - 1;
        let worst = worst_deviation(&a, &dome, &oracle, &[0, last]);
        assert!(worst <= dome.map.tolerance, "{name} dome: {worst:.3e} > {:.3e}", dome.map.tolerance);

        // Saddle: Steiner's formula, T A + T^3/12 * integral of K dA, by Gauss-Legendre.
        let (sa, sb) = (1.5 * x, 1.5 * y.max(x));
        let saddle = shell(&a, &format!("saddle:a={sa},b={sb}"));
        assert_solid_and_conforming(&saddle);
        let (nodes, weights) = gauss_legendre_16();
        let (mut area, mut curvature) = (0.0, 0.0);
        for (i, &u) in nodes.iter().enumerate() {
            for (j, &v) in nodes.iter().enumerate() {
                let (uu, vv) = (u * x / 2.0, v * y / 2.0);
                let g = 1.0 + (uu / sa).powi(2) + (vv / sb).powi(2);
                let da = g.sqrt() * weights[i] * weights[j] * x * y / 4.0;
                area += da;
                curvature += -1.0 / (sa * sb) / (g * g) * da;
            }
        }
        let oracle = Oracle { spec: Spec::Saddle(sa, sb), extent: saddle.map.extent };
        let steiner = t * area + t.powi(3) / 12.0 * curvature;
        let exact = mapped_volume(&a, &oracle);
        assert!(
            (exact - steiner).abs() < 0.05 * steiner,
            "{name}: tiles' integral {exact} vs Steiner {steiner}"
        );
        check_volume(&saddle, exact, 2.2 * area + 2.0 * t * (x + y));
        let worst = worst_deviation(&a, &saddle, &oracle, &[0, saddle.tiles.len() - 1]);
        assert!(worst <= saddle.map.tolerance, "{name} saddle: {worst:.3e} > {:.3e}", saddle.map.tolerance);

        // Torus: Pappus (the tube's annulus 2 pi r T around the centre circle 2 pi R).
        let (big, small) = (x / TAU, y / TAU);
        if small > t / 2.0 && small < big {
            let torus = shell(&a, &format!("torus:R={big},r={small}"));
            assert!(assert_solid_and_conforming(&torus) > 0);
            let pappus = TAU * big * TAU * small * t;
            check_volume(&torus, pappus, 2.0 * TAU * big * TAU * small * 1.2);
            let oracle = Oracle { spec: Spec::Torus(big, small), extent: torus.map.extent };
            let integral = mapped_volume(&a, &oracle);
            assert!((integral - pappus).abs() < 1e-6 * pappus, "{name}: {integral} vs Pappus {pappus}");
            let worst = worst_deviation(&a, &torus, &oracle, &[0, torus.tiles.len() - 1]);
            assert!(worst <= torus.map.tolerance, "{name} torus: {worst:.3e} > {:.3e}", torus.map.tolerance);
        }
    }
}

fn gauss_legendre_16() -> (Vec<f64>, Vec<f64>) {
    // Nodes by Newton on P16 from the Chebyshev guesses.
    let n = 16;
    let mut nodes = Vec::new();
    let mut weights = Vec::new();
    for i in 0..n {
        let mut x = (PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp = 0.0;
        for _ in 0..100 {
            let (mut p0, mut p1) = (1.0, x);
            for k in 2..=n {
                let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                p0 = p1;
                p1 = p2;
            }
            dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
            let dx = p1 / dp;
            x -= dx;
            if dx.abs() < 1e-16 {
                break;
            }
        }
        nodes.push(x);
        weights.push(2.0 / ((1.0 - x * x) * dp * dp));
    }
    (nodes, weights)
}

#[test]
fn rows_that_the_shell_repeats_are_congruent_and_runs_are_identical() {
    let a = flat("hex-quad-hex", [6, 2]);
    let per_domain = a.tiles.len();
    let x = 6.0 * a.domain.width();
    let r = x / TAU;
    let cylinder = shell(&a, &format!("cylinder:radius={r},turn=full"));
    // Invariant around and along the axis: no more shapes than the flat domain has tiles.
    let classes = cylinder.shape_classes().classes.len();
    assert!(classes <= per_domain, "cylinder: {classes} shapes for {per_domain} tiles per domain");
    let dome = shell(&a, "sphere:radius=5.6,angle=70,top=20");
    let classes = dome.shape_classes();
    // One shape per tile of a domain per ring of domains at most; every tile of a ring of
    // cells is a rotated copy of the one in the first cell.
    assert!(classes.classes.len() <= per_domain * 2, "dome: {} shapes", classes.classes.len());
    for (i, inst) in dome.instances.iter().enumerate() {
        let first = dome
            .instances
            .iter()
            .position(|o| o.tile == inst.tile && o.cell[1] == inst.cell[1])
            .expect("first");
        assert_eq!(
            classes.class_of[i], classes.class_of[first],
            "{} vs {}",
            dome.names[i], dome.names[first]
        );
        assert_eq!(dome.tiles[i].triangles.len(), dome.tiles[first].triangles.len());
    }
    let again = shell(&a, "sphere:radius=5.6,angle=70,top=20");
    assert!(dome.tiles == again.tiles, "two runs differ");
}

#[test]
fn shell_errors_name_what_fits() {
    let a = flat("pa2d", [4, 2]);
    let fail = |spec: &str| -> String {
        let err = spec.parse::<Shell>().and_then(|s| map_assembly(&a, &s, Control::default()).map(|_| ()));
        match err {
            Err(e @ Error::Shell { .. }) => e.to_string(),
            other => panic!("{spec}: expected a shell error, got {other:?}"),
        }
    };
    // The grid's width is 8: a full turn of radius 3 (18.85) needs 9 or 10 domains.
    let m = fail("cylinder:radius=3,turn=full");
    assert!(m.contains("nx = 9..10 fit"), "{m}");
    let m = fail("torus:R=1.3,r=1.2");
    assert!(m.contains("tube circle") || m.contains("below R"), "{m}");
    let m = fail("sphere:radius=3,angle=60");
    assert!(m.contains("pole") && m.contains("radius above"), "{m}");
    // Thickness 1: a radius of curvature of 0.4 would fold the offset surfaces.
    let m = fail("saddle:a=0.4,b=5");
    assert!(m.contains("fold") && m.contains("below 0.8"), "{m}");
    let m = fail("cylinder:radius=0.4");
    assert!(m.contains("turn=full"), "{m}");
    for (spec, needle) in [
        ("cone:radius=1", "unknown kind"),
        ("cylinder:radius=1,height=2", "unknown key"),
        ("cylinder:angle=90", "radius: missing"),
        ("cylinder:radius=abc", "not a finite number"),
        ("cylinder:radius=-2", "must be > 0"),
        ("sphere:radius=5,angle=190", "at most 180"),
        ("cylinder:radius=5,turn=half", "only value is 'full'"),
        ("saddle:a=0,b=1", "non-zero"),
    ] {
        let m = fail(spec);
        assert!(m.contains(needle), "{spec}: {m}");
    }
    // The spec reads back as written.
    let s: Shell = "sphere:radius=6,angle=70,top=20,tolerance=0.01".parse().expect("spec");
    assert_eq!(s.to_string(), "sphere:radius=6,angle=70,top=20,tolerance=0.01");
    assert_eq!(s.to_string().parse::<Shell>().expect("round trip"), s);
}

#[test]
fn refinement_past_the_triangle_budget_is_refused() {
    let a = flat("pa2d", [4, 2]);
    let s: Shell = "cylinder:radius=2,tolerance=1e-12".parse().expect("spec");
    match map_assembly(&a, &s, Control::default()) {
        Err(Error::Budget { what, .. }) => assert!(what.contains("cylinder"), "{what}"),
        other => panic!("expected a budget error, got {:?}", other.map(|s| s.triangle_count())),
    }
}

/// Largest penetration rate of a witness over the contact polygons' corners, computed here
/// from the twists: `(v_b(p) - v_a(p)) . n >= 0` keeps a contact closed or opening.
fn penetration(blocks: &Blocks, witness: &Witness) -> f64 {
    let names = blocks.names();
    let velocity = |block: usize, p: DVec3| {
        witness
            .moving
            .iter()
            .find(|m| m.tile == names[block])
            .map_or(DVec3::ZERO, |m| m.twist.velocity + m.twist.angular.cross(p - m.reference))
    };
    let mut worst: f64 = 0.0;
    for (a, b, n, points) in blocks.contact_polygons() {
        for &p in points {
            worst = worst.max(-(velocity(b, p) - velocity(a, p)).dot(n));
        }
    }
    worst
}

#[test]
fn a_dome_held_at_its_rim_interlocks_and_one_held_tile_does_not() {
    let a = flat("pa2d", [7, 2]);
    let dome = shell(&a, "sphere:radius=3.3,angle=80,tolerance=0.01");
    let blocks = Blocks::from_shell(&dome).expect("blocks");
    assert_eq!(blocks.names().len(), dome.tiles.len());
    let rim =
        interlock::analyse_blocks(&blocks, &Options { fixed: Fixed::Rim, single: false }, Control::default())
            .expect("rim");
    // The rim: tiles of the first row only, all around (the seam is closed).
    assert!(!rim.fixed.is_empty() && rim.fixed.iter().all(|n| n.ends_with("_0")), "{:?}", rim.fixed);
    let cells: std::collections::BTreeSet<&str> =
        rim.fixed.iter().map(|n| n.split('_').nth(2).expect("gx")).collect();
    assert_eq!(cells.len(), 7, "{:?}", rim.fixed);
    assert!(rim.interlocked, "{}", rim.summary());
    // Ring frames: a closed seam has no first or last column.
    let ring = interlock::fixed_tiles(&blocks, &Fixed::Ring).expect("ring");
    assert!(ring.iter().all(|n| n.ends_with("_0") || n.ends_with("_1")), "{ring:?}");

    // One tile held: the rest moves, and the witness keeps every contact closed or opening.
    let one = Fixed::List(vec![rim.fixed[0].clone()]);
    let loose =
        interlock::analyse_blocks(&blocks, &Options { fixed: one, single: false }, Control::default())
            .expect("one");
    assert!(!loose.interlocked);
    let witness = loose.witness.as_ref().expect("witness");
    assert!(!witness.moving.is_empty());
    let p = penetration(&blocks, witness);
    assert!(p < 1e-6, "the witness penetrates at a rate {p}");
}

#[test]
fn the_rim_frame_of_meshes_is_a_named_error() {
    let cube = |name: &str, x: f64| {
        let v = |i: usize| DVec3::new(x + (i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64);
        let quads = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];
        let triangles = quads.iter().flat_map(|&[a, b, c, d]| [[a, b, c], [a, c, d]]).collect();
        tessera_core::analysis::blocks::MeshBlock {
            name: name.into(),
            vertices: (0..8).map(v).collect(),
            triangles,
        }
    };
    let blocks = Blocks::from_meshes(vec![cube("a", 0.0), cube("b", 1.0)], None).expect("two cubes");
    match interlock::fixed_tiles(&blocks, &Fixed::Rim) {
        Err(Error::NoFixedTile(m)) => assert!(m.contains("rim") && m.contains("name the fixed ones"), "{m}"),
        other => panic!("expected a named error, got {other:?}"),
    }
}

/// Whether every vertex of `from` under `map` lies within `tol` of a vertex of `to`.
fn maps_onto(from: &Tile, map: &RigidMap, to: &Tile, tol: f64) -> bool {
    let mut xs: Vec<(f64, DVec3)> = to.vertices.iter().map(|&v| (v.x, v)).collect();
    xs.sort_by(|a, b| a.0.total_cmp(&b.0));
    from.vertices.iter().all(|&v| {
        let p = map.apply(v);
        let lo = xs.partition_point(|q| q.0 < p.x - tol);
        xs[lo..].iter().take_while(|q| q.0 <= p.x + tol).any(|q| q.1.distance(p) <= tol)
    })
}

#[test]
fn period_motions_move_the_shell_onto_itself() {
    let a = flat("pa2d", [6, 3]);
    let x = 6.0 * a.domain.width();
    let cases = [
        (format!("cylinder:radius={},turn=full", x / TAU), [true, true]),
        ("cylinder:radius=3,angle=120".to_string(), [true, true]),
        (format!("sphere:radius={},angle=70,top=20", x / (TAU * 45f64.to_radians().sin())), [true, false]),
        ("sphere:radius=5.6,angle=70,top=20,sweep=140".to_string(), [true, false]),
        (format!("torus:R={},r={}", x / TAU, 3.0 * a.domain.height() / TAU), [true, false]),
        ("saddle:a=9,b=11".to_string(), [false, false]),
    ];
    for (spec, invariant) in cases {
        let s = shell(&a, &spec);
        let m = &s.map;
        assert_eq!(m.invariant, invariant, "{spec}");
        assert!(m.period_motion(2, 1).is_none(), "{spec}: z is no grid axis");
        for k in 0..s.tiles.len() {
            let r = s.representative(k);
            assert!(r <= k && s.representative(r) == r, "{spec}: {} -> {}", s.names[k], s.names[r]);
            assert_eq!(s.instances[r].tile, s.instances[k].tile);
        }
        for axis in 0..2 {
            for k in [-2i64, 1, 3] {
                let Some(motion) = m.period_motion(axis, k) else {
                    assert!(!invariant[axis], "{spec}: no motion along {axis}");
                    continue;
                };
                assert!(invariant[axis]);
                assert!((motion.rotation.determinant() - 1.0).abs() < 1e-12, "{spec}: not a rotation");
                let mut shift = DVec3::ZERO;
                shift[axis] = k as f64 * m.period[axis];
                for i in 0..20 {
                    let f = i as f64 / 20.0;
                    let p = DVec3::new(f * m.extent.x * 0.4, (1.0 - f) * m.extent.y * 0.3, f * m.extent.z);
                    let want = m.point(p + shift);
                    let got = motion.apply(m.point(p));
                    assert!(
                        want.distance(got) < 1e-12 * m.extent.length(),
                        "{spec} axis {axis} k {k}: {want} vs {got}"
                    );
                }
            }
        }
    }
}

#[test]
fn shape_classes_by_construction_are_those_of_comparing_every_tile() {
    for name in ["hex-quad-hex", "pa2d"] {
        let a = flat(name, [4, 2]);
        let x = 4.0 * a.domain.width();
        let specs = [
            format!("cylinder:radius={},turn=full", x / TAU),
            "cylinder:radius=4,angle=150".to_string(),
            format!("sphere:radius={},angle=75,top=25", x / (TAU * 50f64.to_radians().sin())),
            "sphere:radius=5.6,angle=75,top=25,sweep=160".to_string(),
            format!("torus:R={},r={}", x / TAU, 2.0 * a.domain.height() / TAU),
            "saddle:a=9,b=-11".to_string(),
        ];
        for spec in specs {
            let s = shell(&a, &spec);
            let built = s.shape_classes();
            let (lo, hi) =
                s.tiles.iter().map(Tile::bounds).fold(
                    (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
                    |(a, b), (l, h)| (a.min(l), b.max(h)),
                );
            let tol = CONGRUENCE_TOLERANCE * (hi - lo).length();
            let searched = congruence_classes(&s.tiles, tol, true);
            assert_eq!(built.class_of, searched.class_of, "{name} on {spec}: classes differ");
            let prototypes = |c: &ShapeClasses| c.classes.iter().map(|k| k.prototype).collect::<Vec<_>>();
            assert_eq!(prototypes(built), prototypes(&searched), "{name} on {spec}");
            for class in &built.classes {
                let proto = &s.tiles[class.prototype];
                for (k, map) in &class.members {
                    assert!(
                        maps_onto(proto, map, &s.tiles[*k], tol)
                            && maps_onto(&s.tiles[*k], &inverse(map), proto, tol),
                        "{name} on {spec}: the map of {} misses it",
                        s.names[*k]
                    );
                    assert_eq!(proto.vertices.len(), s.tiles[*k].vertices.len());
                }
            }
        }
    }
}

fn inverse(m: &RigidMap) -> RigidMap {
    let r = m.rotation.transpose();
    RigidMap { rotation: r, translation: -(r * m.translation) }
}

#[test]
fn the_report_finds_a_broken_tile_in_a_repeated_row() {
    let a = flat("pa2d", [4, 2]);
    let good = shell(&a, "cylinder:radius=4,angle=150");
    assert!(good.report().valid);
    // Tile 1 of cell (2, 1): not a representative (cell (0, 0) is: both axes repeat).
    let k = (4 + 2) * a.tiles.len() + 1;
    assert_ne!(good.representative(k), k);
    let name = good.names[k].clone();
    let broken = |s: &ShellAssembly| s.report().broken;
    // A hole, a flipped triangle, a tile turned inside out: each is its tile's alone.
    let mut holed = good.clone();
    holed.tiles[k].triangles.pop();
    holed.tiles[k].neighbors.pop();
    assert_eq!(broken(&holed), vec![name.clone()]);
    let mut flipped = good.clone();
    flipped.tiles[k].triangles[3].swap(1, 2);
    assert_eq!(broken(&flipped), vec![name.clone()]);
    let mut inside_out = good.clone();
    inside_out.tiles[k].triangles.iter_mut().for_each(|t| t.swap(1, 2));
    assert_eq!(broken(&inside_out), vec![name.clone()]);
    // A triangle naming a vertex past the list is a broken tile, not a panic.
    let mut past = good.clone();
    past.tiles[k].triangles[0][2] = past.tiles[k].vertices.len() as u32;
    assert_eq!(broken(&past), vec![name]);
    // A broken representative is found, and the tiles of its rows are still checked (their
    // triangles now differ from it, so each is checked on its own).
    let r = good.representative(k);
    let mut rep = good.clone();
    rep.tiles[r].triangles.pop();
    rep.tiles[r].neighbors.pop();
    assert_eq!(broken(&rep), vec![good.names[r].clone()]);
    assert!(!rep.report().valid);
}

#[test]
fn rows_the_shell_repeats_shrink_to_one_printed_shape() {
    // The clearance of a shell's export shrinks one mapped tile per shape class and places
    // it: the shrunk tiles have exactly the shell's shape classes, and each is the gap
    // inside its unshrunk tile (its volume smaller, its vertices within the gap of it).
    let a = flat("hex-quad-hex", [6, 2]);
    let r = 6.0 * a.domain.width() / TAU;
    let cylinder = shell(&a, &format!("cylinder:radius={r},turn=full"));
    let shapes = cylinder.shape_classes();
    let gap = 0.02;
    let (shrunk, printed) = tessera_core::tiles::clearance::shrink_classes(
        &cylinder.tiles,
        shapes,
        gap,
        cylinder.congruence_tolerance(),
        |k| cylinder.names[k].clone(),
    )
    .expect("shrinks");
    assert_eq!(printed.class_of, shapes.class_of, "the cylinder's tiles all touch their neighbours alike");
    let again = congruence_classes(&shrunk, cylinder.congruence_tolerance(), true);
    assert_eq!(again.classes.len(), shapes.classes.len());
    assert_eq!(again.class_of, shapes.class_of);
    for (k, (s, t)) in shrunk.iter().zip(&cylinder.tiles).enumerate() {
        let check = s.check();
        assert!(check.closed && check.manifold && check.outward, "{}: {check:?}", cylinder.names[k]);
        assert!(s.volume() < t.volume(), "{}", cylinder.names[k]);
        let (lo, hi) = t.bounds();
        assert!(s.vertices.iter().all(|v| v.cmpge(lo - gap).all() && v.cmple(hi + gap).all()));
    }
}
