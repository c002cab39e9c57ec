//! Random control curves (proptest): every invariant of ARCHITECTURE.md ("Invariants") holds for every seed.
mod common;

use glam::{DVec2, DVec3};
use proptest::prelude::*;
use proptest::strategy::ValueTree;
use tessera_core::input::{ControlCurve, Interpolation};
use tessera_core::Domain;
use tessera_core::{
    job::Control,
    loft::{build, LoftOptions},
};

fn curves_strategy() -> impl Strategy<Value = (Domain, Vec<ControlCurve>)> {
    (2usize..200, 0.5f64..2.0, 0.5f64..2.0, 0.2f64..2.0, any::<u64>(), 0usize..3).prop_map(
        |(n, w, h, t, seed, kind)| {
            let domain = Domain::new(w, h, t).expect("positive sizes");
            let mut rng = seed;
            let mut next = move || {
                rng ^= rng << 13;
                rng ^= rng >> 7;
                rng ^= rng << 17;
                (rng >> 11) as f64 / (1u64 << 53) as f64
            };
            let curves = (0..n)
                .map(|_| {
                    let p0 = DVec2::new(next() * w, next() * h);
                    let p1 = p0 + DVec2::new((next() - 0.5) * w, (next() - 0.5) * h) * 0.6;
                    match kind {
                        0 => ControlCurve::line(p0, p1, t),
                        1 => {
                            let m = (p0 + p1) / 2.0 + DVec2::new(next() - 0.5, next() - 0.5) * 0.2 * w.min(h);
                            ControlCurve::through(
                                vec![
                                    p0.extend(0.0),
                                    DVec3::new(m.x, m.y, t * (0.3 + 0.4 * next())),
                                    p1.extend(t),
                                ],
                                Interpolation::Linear,
                            )
                        }
                        _ => {
                            let m = (p0 + p1) / 2.0 + DVec2::new(next() - 0.5, next() - 0.5) * 0.2 * w.min(h);
                            ControlCurve::through(
                                vec![p0.extend(0.0), DVec3::new(m.x, m.y, t * 0.5), p1.extend(t)],
                                Interpolation::Hermite,
                            )
                        }
                    }
                })
                .collect();
            (domain, curves)
        },
    )
}

proptest! {
    // A fixed seed keeps CI reproducible (random site counts 2..200, three curve kinds).
    #![proptest_config(ProptestConfig {
        cases: 32,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x7e55e4a),
        ..ProptestConfig::default()
    })]
    #[test]
    fn random_curves_tile_the_domain((domain, curves) in curves_strategy()) {
        // These curves drift several site spacings and twist every face hard: at the default
        // tolerance (1e-3 spacing) the exact meshes reach millions of triangles, so the
        // invariants are checked at 1e-2 spacing (the accuracy itself: tests/loft_oracle.rs).
        let spacing = (domain.width() * domain.height() / curves.len() as f64).sqrt();
        let options = LoftOptions { tolerance: Some(1e-2 * spacing), min_layers: 2, ..LoftOptions::default() };
        let asm = build(domain, &curves, &options, Control::default()).expect("random curves build");
        prop_assert_eq!(asm.tiles.len(), curves.len());
        common::assert_tiling(&asm);
    }
}

/// Same input, same output, whatever the thread count: bit-identical tiles and events.
#[test]
fn output_is_identical_for_one_and_two_threads() {
    let mut runner = proptest::test_runner::TestRunner::deterministic();
    for _ in 0..6 {
        let (domain, curves) = curves_strategy().new_tree(&mut runner).expect("strategy").current();
        // As above: 1e-2 spacing keeps these hard-twisted random meshes small.
        let spacing = (domain.width() * domain.height() / curves.len() as f64).sqrt();
        let options =
            LoftOptions { tolerance: Some(1e-2 * spacing), min_layers: 3, ..LoftOptions::default() };
        let run = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("thread pool")
                .install(|| build(domain, &curves, &options, Control::default()).expect("builds"))
        };
        assert_eq!(run(1), run(2), "{} curves", curves.len());
    }
}

/// Bad input gets an error that names the offending item.
#[test]
fn bad_curves_are_named() {
    use tessera_core::Error;
    let domain = Domain::new(1.0, 1.0, 1.0).expect("domain");
    let options = LoftOptions::default();
    let line = |x: f64| ControlCurve::line(DVec2::new(x, 0.5), DVec2::new(x + 0.1, 0.5), 1.0);
    assert!(matches!(build(domain, &[], &options, Control::default()), Err(Error::EmptySites)));
    let nan = vec![line(0.1), line(f64::NAN)];
    assert!(matches!(build(domain, &nan, &options, Control::default()), Err(Error::Curve { index: 1, .. })));
    let short = vec![line(0.1), ControlCurve::line(DVec2::ZERO, DVec2::ONE, 0.5)];
    let e = build(domain, &short, &options, Control::default()).expect_err("short curve");
    assert!(e.to_string().contains("curve 1") && e.to_string().contains("span"), "{e}");
    let same = vec![line(0.1), line(0.6), line(0.1)];
    match build(domain, &same, &options, Control::default()) {
        Err(Error::CoincidentSites { a: 0, b: 2, .. }) => {}
        other => panic!("expected sites 0 and 2 to coincide, got {other:?}"),
    }
    let big = LoftOptions { min_layers: 1_000_000, ..LoftOptions::default() };
    assert!(matches!(
        build(domain, &[line(0.1), line(0.6)], &big, Control::default()),
        Err(Error::Budget { .. })
    ));
    let bad_tol = LoftOptions { tolerance: Some(-1.0), ..LoftOptions::default() };
    assert!(build(domain, &[line(0.1), line(0.6)], &bad_tol, Control::default()).is_err());
}

/// The curves the `loft_invariants` fuzz target makes of its input bytes (fuzz/fuzz_targets).
fn fuzz_curves(data: &[u8]) -> (Domain, Vec<ControlCurve>, LoftOptions) {
    let unit = |b: u8| f64::from(b) / 256.0;
    let n = 2 + (data[0] as usize % 40);
    let t = 0.25 + unit(data[1]);
    let domain = Domain::new(1.0, 0.5 + unit(data[2]), t).expect("positive sizes");
    let h = domain.height();
    let bytes = &data[3..];
    let curves = (0..n)
        .map(|i| {
            let b = |k: usize| bytes[(4 * i + k) % bytes.len()] ^ (i as u8).wrapping_mul(37);
            let p0 = DVec2::new(unit(b(0)), unit(b(1)) * h);
            let p1 = p0 + DVec2::new(unit(b(2)) - 0.5, unit(b(3)) - 0.5) * 0.5;
            ControlCurve::line(p0, p1, t)
        })
        .collect();
    let spacing = (domain.width() * domain.height() / n as f64).sqrt();
    let tolerance = spacing * 10f64.powf(-1.0 - unit(data[data.len() - 1]));
    (domain, curves, LoftOptions { tolerance: Some(tolerance), min_layers: 2, ..LoftOptions::default() })
}

/// Fuzzing found two curve sets (37 and 36 straight curves) in which two curves cross at one
/// height, through a periodic image: `loft::build` stepped towards the crossing in ever
/// smaller steps (5 s and 3 GB, then a geometry error; 10 s, then the layer budget). The loft
/// checks the separation itself now, as the entry points did: a named error at once.
#[test]
fn curves_that_cross_at_one_height_are_named_by_the_loft_itself() {
    use tessera_core::Error;
    for (bytes, pair) in [
        ([0x73, 0x00, 0x00, 0x0a, 0xcc, 0x00, 0x00, 0x00], (15, 27)),
        ([0x9a, 0x00, 0x00, 0x00, 0x00, 0x00, 0xe9, 0x00], (7, 34)),
    ] {
        let (domain, curves, options) = fuzz_curves(&bytes);
        match build(domain, &curves, &options, Control::default()) {
            Err(Error::CoincidentSites { a, b, z, distance }) => {
                assert_eq!((a, b), pair);
                assert!(z > 0.0 && z < domain.thickness() && distance < 1e-12, "{z} {distance}");
            }
            other => panic!("{bytes:?}: expected sites {pair:?} to coincide, got {other:?}"),
        }
    }
    // Two curves crossing mid-height, one of them through the periodic image in x.
    let domain = Domain::new(1.0, 1.0, 1.0).expect("domain");
    let crossing = vec![
        ControlCurve::line(DVec2::new(0.9, 0.5), DVec2::new(1.1, 0.5), 1.0),
        ControlCurve::line(DVec2::new(0.1, 0.5), DVec2::new(-0.1, 0.5), 1.0),
        ControlCurve::line(DVec2::new(0.5, 0.2), DVec2::new(0.5, 0.3), 1.0),
    ];
    match build(domain, &crossing, &LoftOptions::default(), Control::default()) {
        Err(Error::CoincidentSites { a: 0, b: 1, z, .. }) => assert!((z - 0.5).abs() < 1e-9, "{z}"),
        other => panic!("expected sites 0 and 1 to coincide at z = 0.5, got {other:?}"),
    }
}

/// The `loft_invariants` input whose sweep folded (four sites passing within thousandths of
/// the spacing; loft::tests checks the sweep's triangulations): closed tiles whose volumes
/// add up.
#[test]
fn sites_passing_very_close_give_closed_tiles() {
    let (domain, curves, options) =
        fuzz_curves(&[0x9a, 0x25, 0x00, 0x00, 0x9a, 0x2d, 0x00, 0x02, 0xeb, 0xff]);
    let asm = build(domain, &curves, &options, Control::default()).expect("builds");
    let mut sum = 0.0;
    for (i, tile) in asm.tiles.iter().enumerate() {
        let c = tile.check();
        assert!(c.closed && c.manifold && c.outward, "tile {i}: {c:?}");
        sum += c.volume;
    }
    assert!((sum - domain.volume()).abs() <= 1e-9 * domain.volume(), "volumes {sum}");
}

/// A cancelled job stops with `Error::Cancelled`, and progress is reported up to 1.
#[test]
fn cancellation_and_progress() {
    use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
    let domain = Domain::new(1.0, 1.0, 1.0).expect("domain");
    let curves: Vec<ControlCurve> = (0..20)
        .map(|i| {
            let p = DVec2::new((i as f64 * 0.618).fract(), (i as f64 * 0.414 + 0.1).fract());
            ControlCurve::line(p, p + DVec2::new(0.2, 0.1), 1.0)
        })
        .collect();
    let cancel = AtomicBool::new(true);
    let r =
        build(domain, &curves, &LoftOptions::default(), Control { cancel: Some(&cancel), progress: None });
    assert!(matches!(r, Err(tessera_core::Error::Cancelled)));
    let last = AtomicU64::new(0);
    let progress = |f: f64| last.store(f.to_bits(), Ordering::Relaxed);
    build(domain, &curves, &LoftOptions::default(), Control { cancel: None, progress: Some(&progress) })
        .expect("builds");
    assert_eq!(f64::from_bits(last.load(Ordering::Relaxed)), 1.0);
}
