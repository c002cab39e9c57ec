//! Rigid-block equilibrium against known answers: a block on a ramp (slides iff tan θ > μ,
//! tips iff tan θ > b / h), a semicircular arch of 24 voussoirs against an independent
//! thrust-line computation (a 2D graphic-statics search, no cone program), the flat Abeille
//! vault, and the named errors of bad input.

use glam::{DVec2, DVec3};
use tessera_core::analysis::blocks::{Blocks, MeshBlock};
use tessera_core::analysis::equilibrium::{self, Equilibrium, Load, LoadFactor, Options, Pressure};
use tessera_core::analysis::interlock::Fixed;
use tessera_core::job::Control;
use tessera_core::{build, Error, Source};

/// A prism: the polygon `section` (counter-clockwise in the (x, z) plane) extruded over
/// y in [0, depth].
fn prism(name: &str, section: &[DVec2], depth: f64) -> MeshBlock {
    let n = section.len() as u32;
    let mut vertices: Vec<DVec3> = section.iter().map(|p| DVec3::new(p.x, 0.0, p.y)).collect();
    vertices.extend(section.iter().map(|p| DVec3::new(p.x, depth, p.y)));
    let mut triangles = Vec::new();
    for k in 1..n - 1 {
        triangles.push([0, k, k + 1]);
        triangles.push([n, n + k + 1, n + k]);
    }
    for i in 0..n {
        let j = (i + 1) % n;
        triangles.push([j, i, n + i]);
        triangles.push([j, n + i, n + j]);
    }
    MeshBlock { name: name.into(), vertices, triangles }
}

/// A fixed wedge whose upper face falls at angle `theta` towards +x, and a `b` x `h` block
/// (b along the slope, h along its normal) resting on it.
fn ramp(theta_degrees: f64, b: f64, h: f64) -> Blocks {
    let theta = theta_degrees.to_radians();
    let (length, height) = (6.0, 6.0 * theta.tan());
    let wedge = prism("ramp", &[DVec2::ZERO, DVec2::new(length, 0.0), DVec2::new(0.0, height)], 1.0);
    let down = DVec2::new(theta.cos(), -theta.sin());
    let normal = DVec2::new(theta.sin(), theta.cos());
    let b0 = DVec2::new(0.0, height) + 2.0 * down;
    let block = prism("block", &[b0, b0 + b * down, b0 + b * down + h * normal, b0 + h * normal], 1.0);
    Blocks::from_meshes(vec![wedge, block], None).expect("ramp blocks")
}

fn on_ramp(blocks: &Blocks, friction: f64) -> Equilibrium {
    let options = Options { fixed: Fixed::List(vec!["ramp".into()]), friction, ..Options::default() };
    equilibrium::analyse_blocks(blocks, &options, Control::default()).expect("equilibrium")
}

/// The largest angle (degrees) in `lo..hi` at which `stands(angle)` holds, by bisection.
fn critical_angle(mut lo: f64, mut hi: f64, stands: impl Fn(f64) -> bool) -> f64 {
    assert!(stands(lo) && !stands(hi), "bracket {lo}..{hi}");
    for _ in 0..30 {
        let mid = 0.5 * (lo + hi);
        if stands(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

#[test]
fn a_cube_on_a_ramp_stands_while_tan_theta_is_at_most_mu() {
    let mu = 0.6;
    let at_25 = on_ramp(&ramp(25.0, 1.0, 1.0), mu);
    assert!(at_25.stands, "{}", at_25.summary());
    assert_eq!(at_25.contacts.len(), 1);
    let c = &at_25.contacts[0];
    // The ramp carries the cube's weight: normal W cos θ, shear W sin θ.
    let w = 9.81;
    let theta = 25_f64.to_radians();
    assert!((c.normal_force - w * theta.cos()).abs() < 1e-6 * w, "{c:?}");
    assert!((c.shear_force - w * theta.sin()).abs() < 1e-6 * w, "{c:?}");
    assert!((at_25.weight - w).abs() < 1e-9);
    let at_35 = on_ramp(&ramp(35.0, 1.0, 1.0), mu);
    assert!(!at_35.stands, "{}", at_35.summary());
    // The mechanism slides the cube down the slope.
    let m = &at_35.mechanism;
    assert_eq!(m.len(), 1, "{m:?}");
    let v = m[0].twist.velocity;
    assert!(v.x > 0.0 && v.z < 0.0, "slides down: {v:?}");
    // Bisection: the critical angle is atan(μ).
    let critical = critical_angle(25.0, 35.0, |a| on_ramp(&ramp(a, 1.0, 1.0), mu).stands);
    assert!((critical - mu.atan().to_degrees()).abs() < 0.05, "critical {critical}");
}

#[test]
fn a_tall_block_tips_once_tan_theta_exceeds_b_over_h() {
    // h = 3 b, friction well above the tipping angle's tangent.
    let mu = 1.0;
    let tips = |a: f64| on_ramp(&ramp(a, 1.0, 3.0), mu);
    assert!(tips(15.0).stands);
    let tipped = tips(22.0);
    assert!(!tipped.stands);
    // The mechanism rotates about the slope's y axis (tipping, not sliding).
    let twist = tipped.mechanism[0].twist;
    assert!(twist.angular.y.abs() > 1e-3 && twist.angular.x.abs() < 1e-6, "{twist:?}");
    let critical = critical_angle(15.0, 22.0, |a| tips(a).stands);
    let expected = (1.0_f64 / 3.0).atan().to_degrees();
    assert!((critical - expected).abs() < 0.05, "critical {critical}, expected {expected}");
    // Just before tipping the resultant sits at the downhill edge: eccentricity b / 2.
    let edge = tips(expected - 0.01);
    assert!((edge.contacts[0].eccentricity - 0.5).abs() < 0.01, "{:?}", edge.contacts[0]);
}

/// A semicircular arch of `count` voussoirs (mean radius 1, thickness `t`, each arc in
/// `segments` straight pieces) on two fixed abutments; the sections, for the oracle.
fn arch(count: usize, t: f64, segments: usize) -> (Vec<MeshBlock>, Vec<Vec<DVec2>>) {
    let (inner, outer) = (1.0 - t / 2.0, 1.0 + t / 2.0);
    let mut blocks = Vec::new();
    let mut sections = Vec::new();
    for i in 0..count {
        let (a, b) = (
            std::f64::consts::PI * i as f64 / count as f64,
            std::f64::consts::PI * (i + 1) as f64 / count as f64,
        );
        let at = |r: f64, phi: f64| DVec2::new(r * phi.cos(), r * phi.sin());
        let mut section: Vec<DVec2> =
            (0..=segments).map(|s| at(outer, a + (b - a) * s as f64 / segments as f64)).collect();
        section.extend((0..=segments).rev().map(|s| at(inner, a + (b - a) * s as f64 / segments as f64)));
        blocks.push(prism(&format!("v{i:02}"), &section, 1.0));
        sections.push(section);
    }
    let box_ = |x0: f64, x1: f64| {
        vec![DVec2::new(x0, -t), DVec2::new(x1, -t), DVec2::new(x1, 0.0), DVec2::new(x0, 0.0)]
    };
    blocks.push(prism("right", &box_(inner, outer), 1.0));
    blocks.push(prism("left", &box_(-outer, -inner), 1.0));
    (blocks, sections)
}

fn arch_stands(count: usize, t: f64) -> bool {
    let (blocks, _) = arch(count, t, 4);
    let blocks = Blocks::from_meshes(blocks, None).expect("arch");
    let options = Options {
        fixed: Fixed::List(vec!["left".into(), "right".into()]),
        friction: 0.9,
        ..Options::default()
    };
    equilibrium::analyse_blocks(&blocks, &options, Control::default()).expect("equilibrium").stands
}

/// The oracle: a symmetric arch under self-weight stands (friction aside) iff a line of
/// thrust fits inside every joint. Horizontal thrust `H` at the crown at height `z0`; for
/// the part of the right half above joint `j` (weight `W`, centroid `x̄`), the moment about
/// a joint point `q` is `H q_z - m - W (x̄ - q_x)` with `m = H z0`, and the thrust crosses
/// the joint iff it changes sign between intrados and extrados, i.e. `m` lies between the
/// two values that zero it. Friction: the resultant `(H, -W)` within `atan μ` of the joint's
/// normal. A scan over `H` (then a local refinement) finds whether some `(H, m)` fits.
fn thrust_line_fits(count: usize, t: f64, mu: f64) -> bool {
    let (_, sections) = arch(count, t, 4);
    let half = count / 2;
    let (inner, outer) = (1.0 - t / 2.0, 1.0 + t / 2.0);
    // Area and centroid of each voussoir section (shoelace).
    let props: Vec<(f64, DVec2)> = sections
        .iter()
        .map(|s| {
            let n = s.len();
            let (mut a, mut c) = (0.0, DVec2::ZERO);
            for k in 0..n {
                let (p, q) = (s[k], s[(k + 1) % n]);
                let cross = p.perp_dot(q);
                a += 0.5 * cross;
                c += cross * (p + q) / 6.0;
            }
            (a, c / a)
        })
        .collect();
    // Joints j = 0..half of the right half (joint j below voussoir j; joint `half` is the
    // crown): for each, the weight above it and its centroid x.
    let joints: Vec<(f64, f64, DVec2, DVec2, DVec2)> = (0..half)
        .map(|j| {
            let w: f64 = (j..half).map(|i| props[i].0).sum();
            let x: f64 = (j..half).map(|i| props[i].0 * props[i].1.x).sum::<f64>() / w;
            let phi = std::f64::consts::PI * j as f64 / count as f64;
            let dir = DVec2::new(phi.cos(), phi.sin());
            (w, x, inner * dir, outer * dir, DVec2::new(-phi.sin(), phi.cos()))
        })
        .collect();
    let gap = |h: f64| -> f64 {
        let (mut lo, mut hi) = (h * inner, h * outer);
        for &(w, x, qi, qe, normal) in &joints {
            let g = |q: DVec2| h * q.y - w * (x - q.x);
            let (a, b) = (g(qi), g(qe));
            lo = lo.max(a.min(b));
            hi = hi.min(a.max(b));
            let force = DVec2::new(h, -w);
            let n = force.dot(normal).abs();
            let s = (force - force.dot(normal) * normal).length();
            if s > mu * n {
                return -1.0;
            }
        }
        hi - lo
    };
    let total: f64 = props[..half].iter().map(|p| p.0).sum();
    let (mut best, mut best_h) = (f64::NEG_INFINITY, 0.0);
    let steps = 4000;
    for k in 0..=steps {
        let h = total * 1e-3 * (1e4_f64).powf(k as f64 / steps as f64);
        let g = gap(h);
        if g > best {
            best = g;
            best_h = h;
        }
    }
    // Golden-section refinement around the best sample.
    let ratio = (1e4_f64).powf(1.0 / steps as f64);
    let (mut a, mut b) = (best_h / ratio, best_h * ratio);
    for _ in 0..100 {
        let c = b - (b - a) / 1.618_033_988_75;
        let d = a + (b - a) / 1.618_033_988_75;
        if gap(c) > gap(d) {
            b = d;
        } else {
            a = c;
        }
        best = best.max(gap(c)).max(gap(d));
    }
    best >= 0.0
}

fn minimum_thickness(stands: impl Fn(f64) -> bool) -> f64 {
    let (mut lo, mut hi) = (0.05, 0.2);
    assert!(!stands(lo) && stands(hi));
    for _ in 0..20 {
        let mid = 0.5 * (lo + hi);
        if stands(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    0.5 * (lo + hi)
}

#[test]
fn a_semicircular_arch_of_24_voussoirs_has_the_thrust_line_minimum_thickness() {
    assert!(arch_stands(24, 0.12), "t/R = 0.12 must stand");
    assert!(!arch_stands(24, 0.095), "t/R = 0.095 must fail");
    // The cone program and the thrust-line oracle agree on the minimum thickness.
    let ours = minimum_thickness(|t| arch_stands(24, t));
    let oracle = minimum_thickness(|t| thrust_line_fits(24, t, 0.9));
    println!("24 voussoirs: minimum t/R {ours:.5} (cone program), {oracle:.5} (thrust line)");
    assert!((ours - oracle).abs() < 1e-3, "cone program {ours}, thrust line {oracle}");
    // Heyman / Milankovitch: about 0.107 for the continuous arch; discrete joints need a
    // little less.
    assert!((0.098..0.108).contains(&ours), "{ours}");
}

#[test]
fn the_arch_collapses_by_a_mechanism_under_a_point_load() {
    let (blocks, _) = arch(24, 0.15, 4);
    let blocks = Blocks::from_meshes(blocks, None).expect("arch");
    let options = Options {
        fixed: Fixed::List(vec!["left".into(), "right".into()]),
        friction: 0.9,
        loads: vec![Load { tile: "v08".into(), force: DVec3::new(0.0, 0.0, -1.0), point: None }],
        ..Options::default()
    };
    let result = equilibrium::analyse_blocks(&blocks, &options, Control::default()).expect("equilibrium");
    assert_eq!(result.load_factor_kind, LoadFactor::Finite, "{}", result.summary());
    let factor = result.load_factor.expect("finite");
    assert!(factor > 0.0 && factor < 1e3, "{factor}");
    assert_eq!(result.stands, factor >= 1.0, "{}", result.summary());
    assert_eq!(result.state, if result.stands { "self-weight and loads" } else { "limit" });
    // A hinge mechanism: several voussoirs move, rotating.
    assert!(result.mechanism.len() >= 3, "{:?}", result.mechanism);
    assert!(result.mechanism.iter().any(|m| m.twist.angular.length() > 1e-3));
    // At 1.01 x the factor it does not stand; at 0.99 x it does.
    for (scale, stands) in [(0.99, true), (1.01, false)] {
        let mut o = options.clone();
        o.loads[0].force *= factor * scale;
        let r = equilibrium::analyse_blocks(&blocks, &o, Control::default()).expect("equilibrium");
        assert_eq!(r.stands, stands, "at {scale} x the load factor: {}", r.summary());
    }
}

/// The flat Abeille vault of 3 x 3 blocks, the outer ring held.
fn abeille() -> (Blocks, Vec<String>) {
    let params = tessera_core::preset::params_from("abeille-flat", [("n".to_string(), 3.0)]).expect("params");
    let source = Source::Preset { name: "abeille-flat".into(), params };
    let assembly = build(&source, [1, 1], Control::default()).expect("abeille").assembly;
    let blocks = Blocks::from_assembly(&assembly).expect("blocks");
    let centre = blocks
        .names()
        .iter()
        .zip(blocks.centroids())
        .min_by(|a, b| {
            (a.1.truncate() - DVec2::splat(1.5))
                .length()
                .total_cmp(&(b.1.truncate() - DVec2::splat(1.5)).length())
        })
        .map(|(n, _)| n.clone())
        .expect("a centre block");
    let ring: Vec<String> = blocks.names().iter().filter(|n| **n != centre).cloned().collect();
    (blocks, ring)
}

#[test]
fn the_flat_abeille_vault_stands_and_carries_a_keystone_load() {
    let (blocks, ring) = abeille();
    assert_eq!(ring.len(), 8);
    let keystone = blocks.names().iter().find(|n| !ring.contains(n)).expect("keystone").clone();
    let options = Options { fixed: Fixed::List(ring.clone()), ..Options::default() };
    let weight_only =
        equilibrium::analyse_blocks(&blocks, &options, Control::default()).expect("equilibrium");
    assert!(weight_only.stands, "{}", weight_only.summary());
    assert_eq!(weight_only.load_factor_kind, LoadFactor::NoLoad);
    let loaded = Options {
        loads: vec![Load { tile: keystone.clone(), force: DVec3::new(0.0, 0.0, -1.0), point: None }],
        ..options.clone()
    };
    let result = equilibrium::analyse_blocks(&blocks, &loaded, Control::default()).expect("equilibrium");
    println!("abeille 3x3 keystone: {}", result.summary());
    assert!(result.stands);
    // The keystone interlocks with its held neighbours: a rigid block of unlimited strength
    // carries a downward load of any size.
    assert!(matches!(result.load_factor_kind, LoadFactor::Finite | LoadFactor::Unbounded));
    if let Some(f) = result.load_factor {
        assert!(f > 0.0);
    }
    // A pressure on its top face acts like a load on it.
    let pressed = Options { pressures: vec![Pressure { tile: keystone, pressure: 1.0 }], ..options };
    let r = equilibrium::analyse_blocks(&blocks, &pressed, Control::default()).expect("equilibrium");
    assert!(r.stands);
}

#[test]
fn reported_forces_balance_every_free_block() {
    // Independent of the solver's rows: the reported resultant forces plus each free
    // block's weight and load sum to zero, every normal force pushes, and shear stays in the
    // friction cone.
    let assembly =
        build(&Source::preset("hex-quad-hex"), [4, 3], Control::default()).expect("build").assembly;
    let load = Load { tile: "tile_1_1_1".into(), force: DVec3::new(0.5, 0.0, -2.0), point: None };
    let options = Options { loads: vec![load.clone()], ..Options::default() };
    let r = equilibrium::analyse(&assembly, &options, Control::default()).expect("equilibrium");
    assert!(r.stands, "{}", r.summary());
    let blocks = Blocks::from_assembly(&assembly).expect("blocks");
    for name in &r.free {
        let i = blocks.names().iter().position(|n| n == name).expect("ok");
        let mut total = DVec3::new(0.0, 0.0, -9.81 * blocks.volumes()[i]);
        if *name == load.tile {
            total += load.force;
        }
        for c in &r.contacts {
            assert!(
                c.normal_force >= 0.0 && c.shear_force <= 0.6 * c.normal_force * (1.0 + 1e-6) + 1e-9,
                "{c:?}"
            );
            if &c.b == name {
                total += c.force;
            } else if &c.a == name {
                total -= c.force;
            }
        }
        assert!(total.length() < 1e-6 * r.weight, "{name}: residual {total:?}");
    }
    // Utilisation: per free block, the largest friction use of its contacts.
    for (name, u) in r.free.iter().zip(&r.utilisation) {
        let largest = r
            .contacts
            .iter()
            .filter(|c| &c.a == name || &c.b == name)
            .map(|c| c.friction_use)
            .fold(0.0, f64::max);
        assert_eq!(*u, largest, "{name}");
    }
}

#[test]
fn thesis_presets_stand_held_by_the_ring() {
    for name in ["hex-quad-hex", "pa2d"] {
        let assembly = build(&Source::preset(name), [3, 3], Control::default()).expect("build").assembly;
        let r =
            equilibrium::analyse(&assembly, &Options::default(), Control::default()).expect("equilibrium");
        assert!(r.stands, "{name}: {}", r.summary());
        assert!(r.free.len() == assembly.tiles.len());
    }
}

#[test]
fn bad_input_is_named() {
    let blocks = ramp(20.0, 1.0, 1.0);
    let run = |options: Options| equilibrium::analyse_blocks(&blocks, &options, Control::default());
    let base = Options { fixed: Fixed::List(vec!["ramp".into()]), ..Options::default() };
    let e = run(Options { friction: -0.1, ..base.clone() }).expect_err("an error");
    assert!(matches!(&e, Error::Load(m) if m.contains("friction")), "{e}");
    let e = run(Options { density: -1.0, ..base.clone() }).expect_err("an error");
    assert!(matches!(&e, Error::Load(m) if m.contains("density")), "{e}");
    let e = run(Options { density: f64::NAN, ..base.clone() }).expect_err("an error");
    assert!(matches!(e, Error::Load(_)), "{e}");
    let on = |tile: &str| Options {
        loads: vec![Load { tile: tile.into(), force: DVec3::X, point: None }],
        ..base.clone()
    };
    let e = run(on("nope")).expect_err("an error");
    assert!(matches!(&e, Error::UnknownTile { name, .. } if name == "nope"), "{e}");
    let e = run(on("ramp")).expect_err("an error");
    assert!(matches!(&e, Error::Load(m) if m.contains("fixed")), "{e}");
    let e = run(Options { density: 0.0, ..base.clone() }).expect_err("an error");
    assert!(matches!(&e, Error::Load(m) if m.contains("nothing loads")), "{e}");
    let e = run(Options { fixed: Fixed::Ring, ..base.clone() }).expect_err("an error");
    assert!(matches!(e, Error::NoFixedTile(_)), "{e}");
    let e = run(Options { fixed: Fixed::List(vec!["ramp".into(), "block".into()]), ..base.clone() })
        .expect_err("an error");
    assert!(matches!(e, Error::NoFreeTile(_)), "{e}");
    // A block touching nothing.
    let theta: f64 = 20_f64.to_radians();
    let floating = prism(
        "floating",
        &[DVec2::new(20.0, 20.0), DVec2::new(21.0, 20.0), DVec2::new(21.0, 21.0), DVec2::new(20.0, 21.0)],
        1.0,
    );
    let wedge = prism("ramp", &[DVec2::ZERO, DVec2::new(6.0, 0.0), DVec2::new(0.0, 6.0 * theta.tan())], 1.0);
    let apart = Blocks::from_meshes(vec![wedge, floating], None).expect("blocks");
    let e = equilibrium::analyse_blocks(&apart, &base, Control::default()).expect_err("an error");
    assert!(matches!(&e, Error::NoContact { tile } if tile == "floating"), "{e}");
}

#[test]
fn the_result_does_not_depend_on_the_thread_count() {
    let assembly =
        build(&Source::preset("hex-quad-hex"), [4, 4], Control::default()).expect("build").assembly;
    let options = Options {
        loads: vec![Load { tile: "tile_0_1_1".into(), force: DVec3::new(0.0, 0.0, -5.0), point: None }],
        lateral: [0.1, 0.0],
        ..Options::default()
    };
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("ok");
        let mut r = pool
            .install(|| equilibrium::analyse(&assembly, &options, Control::default()).expect("equilibrium"));
        r.solver.iter_mut().for_each(|s| s.seconds = 0.0);
        r.to_json()
    };
    assert_eq!(run(1), run(2));
}

#[test]
fn a_load_along_the_interlocking_witness_is_carried_only_so_far() {
    // Two analyses, two algorithms: the interlocking witness of the scutoid (an LP and a
    // null space, no forces) is a motion the contacts allow; without friction (the
    // interlocking analysis has none) a load that does work on it cannot be carried at any
    // size (the load factor is finite: Farkas' alternative), while interlocked hex-quad-hex
    // carries any load unbounded (every wrench is a compressive contact force state).
    use tessera_core::analysis::interlock::{self, Options as LockOptions};
    let scutoid = build(&Source::preset("scutoid"), [3, 3], Control::default()).expect("build").assembly;
    let lock =
        interlock::analyse(&scutoid, &LockOptions { fixed: Fixed::Ring, single: false }, Control::default())
            .expect("interlock");
    let witness = lock.witness.expect("the scutoid is not interlocked");
    let fastest = witness
        .moving
        .iter()
        .max_by(|a, b| a.twist.velocity.length().total_cmp(&b.twist.velocity.length()))
        .expect("a moving tile");
    let blocks = Blocks::from_assembly(&scutoid).expect("blocks");
    let i = blocks.names().iter().position(|n| *n == fastest.tile).expect("tile");
    // A force at the twist's reference point does work F · v on the motion.
    let force = fastest.twist.velocity.normalize() * 10.0;
    let options = Options {
        loads: vec![Load { tile: fastest.tile.clone(), force, point: Some(fastest.reference) }],
        friction: 0.0,
        ..Options::default()
    };
    let _ = i;
    let r = equilibrium::analyse(&scutoid, &options, Control::default()).expect("equilibrium");
    // Finite, or not even the weight is carried without friction (the witness slides).
    assert!(
        matches!(r.load_factor_kind, LoadFactor::Finite | LoadFactor::FailsUnderWeight),
        "{}",
        r.summary()
    );
    assert!(!r.mechanism.is_empty());
    let hqh = build(&Source::preset("hex-quad-hex"), [3, 3], Control::default()).expect("build").assembly;
    let options = Options {
        loads: vec![Load { tile: "tile_9_1_1".into(), force: DVec3::new(3.0, -2.0, 1.0), point: None }],
        friction: 0.0,
        ..Options::default()
    };
    let r = equilibrium::analyse(&hqh, &options, Control::default()).expect("equilibrium");
    assert_eq!(r.load_factor_kind, LoadFactor::Unbounded, "{}", r.summary());
}

/// A `b` x `b` x `b` cube resting on a wide fixed slab, pushed down by `load` at `(e, 0)`
/// from the centre of its top face, with compressive strength `strength`.
fn crushed_cube(b: f64, load: f64, e: f64, strength: f64) -> Equilibrium {
    let slab = prism(
        "slab",
        &[DVec2::new(-2.0, -1.0), DVec2::new(3.0, -1.0), DVec2::new(3.0, 0.0), DVec2::new(-2.0, 0.0)],
        4.0,
    );
    let mut cube = prism("cube", &[DVec2::ZERO, DVec2::new(b, 0.0), DVec2::new(b, b), DVec2::new(0.0, b)], b);
    cube.vertices.iter_mut().for_each(|v| v.y += 1.0);
    let blocks = Blocks::from_meshes(vec![slab, cube], None).expect("blocks");
    let top = DVec3::new(0.5 * b + e, 1.0 + 0.5 * b, b);
    let options = Options {
        fixed: Fixed::List(vec!["slab".into()]),
        friction: 0.8,
        loads: vec![Load { tile: "cube".into(), force: DVec3::new(0.0, 0.0, -load), point: Some(top) }],
        strength: Some(strength),
        ..Options::default()
    };
    equilibrium::analyse_blocks(&blocks, &options, Control::default()).expect("equilibrium")
}

/// Limited compressive strength against the closed form: the four corners of the b x b
/// contact each carry at most strength b^2 / 4; with the weight W at the centre and the load
/// P at eccentricity e, the two corners on the loaded side reach their share first, at
/// λ = (strength b^2 - W) / (P (1 + 2 e / b)). Without a strength the same load is carried at
/// any size.
#[test]
fn a_crushing_contact_limits_the_load_factor_as_the_closed_form_says() {
    let (b, p, strength) = (1.0, 10.0, 100.0);
    let weight = 9.81 * b * b * b;
    for e in [0.0, 0.1, 0.25, 0.4] {
        let r = crushed_cube(b, p, e, strength);
        let expected = (strength * b * b - weight) / (p * (1.0 + 2.0 * e / b));
        assert_eq!(r.load_factor_kind, LoadFactor::Finite, "e = {e}");
        let got = r.load_factor.expect("finite");
        assert!(
            (got - expected).abs() < 1e-5 * expected,
            "e = {e}: load factor {got}, closed form {expected}"
        );
        assert!(r.stands, "at factor 1 the cube is far from crushing");
        let c = &r.contacts[0];
        assert!((c.area - b * b).abs() < 1e-12, "contact area {}", c.area);
    }
    // At the limit the loaded side's corners are at their share: stress use 1.
    let limit = crushed_cube(b, 10.0 * p, 0.25, strength);
    assert!(!limit.stands && limit.state == "limit");
    assert!((limit.contacts[0].strength_use - 1.0).abs() < 1e-5, "{}", limit.contacts[0].strength_use);
    // The weight alone crushes a weaker cube.
    let weak = crushed_cube(b, p, 0.0, 0.5 * weight);
    assert!(!weak.stands);
    assert_eq!(weak.load_factor_kind, LoadFactor::FailsUnderWeight);
    // Unlimited strength: no limit.
    let slab = prism(
        "slab",
        &[DVec2::new(-2.0, -1.0), DVec2::new(3.0, -1.0), DVec2::new(3.0, 0.0), DVec2::new(-2.0, 0.0)],
        4.0,
    );
    let mut cube = prism("cube", &[DVec2::ZERO, DVec2::new(b, 0.0), DVec2::new(b, b), DVec2::new(0.0, b)], b);
    cube.vertices.iter_mut().for_each(|v| v.y += 1.0);
    let blocks = Blocks::from_meshes(vec![slab, cube], None).expect("blocks");
    let options = Options {
        fixed: Fixed::List(vec!["slab".into()]),
        loads: vec![Load { tile: "cube".into(), force: DVec3::new(0.0, 0.0, -p), point: None }],
        ..Options::default()
    };
    let free = equilibrium::analyse_blocks(&blocks, &options, Control::default()).expect("equilibrium");
    assert_eq!(free.load_factor_kind, LoadFactor::Unbounded);
    // A bad strength is named.
    let bad = Options { strength: Some(-1.0), ..options };
    match equilibrium::analyse_blocks(&blocks, &bad, Control::default()) {
        Err(Error::Load(m)) => assert!(m.contains("compressive strength -1"), "{m}"),
        other => panic!("expected a load error, got {other:?}"),
    }
}

/// The interlocked hexagonal loft carries a centre-tile push at any size with rigid blocks;
/// with a compressive strength the factor is finite and grows in proportion to it (the limit
/// state is crushing, and the weight is small against it).
#[test]
fn strength_makes_an_interlocked_assembly_fail_by_crushing() {
    let hqh = build(&Source::preset("hex-quad-hex"), [3, 3], Control::default()).expect("hqh").assembly;
    let blocks = Blocks::from_assembly(&hqh).expect("blocks");
    let centre = "tile_5_1_1".to_string();
    let with = |strength: Option<f64>| {
        let options = Options {
            loads: vec![Load { tile: centre.clone(), force: DVec3::new(0.0, 0.0, 1.0), point: None }],
            density: 0.0,
            strength,
            ..Options::default()
        };
        equilibrium::analyse_blocks(&blocks, &options, Control::default()).expect("equilibrium")
    };
    assert_eq!(with(None).load_factor_kind, LoadFactor::Unbounded);
    let one = with(Some(1.0)).load_factor.expect("finite with a strength");
    let ten = with(Some(10.0)).load_factor.expect("finite with a strength");
    assert!(one > 0.0 && (ten / one - 10.0).abs() < 1e-4 * 10.0, "{one} {ten}");
}
