//! Random control curves (proptest): every invariant of DESIGN.md holds for every seed.
mod common;

use glam::{DVec2, DVec3};
use proptest::prelude::*;
use tessera_core::curve::{ControlCurve, Interpolation};
use tessera_core::loft::{build, Control, LoftOptions};
use tessera_core::Domain;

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
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]
    #[test]
    fn random_curves_tile_the_domain((domain, curves) in curves_strategy()) {
        let options = LoftOptions { tolerance: None, min_layers: 2, ..LoftOptions::default() };
        let asm = build(domain, &curves, &options, Control::default()).expect("random curves build");
        prop_assert_eq!(asm.tiles.len(), curves.len());
        common::assert_tiling(&asm);
    }
}
