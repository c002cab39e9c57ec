//! Random curve sets through the loft engine: either a named error, or tiles that keep every
//! invariant (closed, manifold, outward, volumes add up to W*H*T).
#![no_main]

use glam::DVec2;
use libfuzzer_sys::fuzz_target;
use tessera_core::input::ControlCurve;
use tessera_core::{job::Control, loft::{build, LoftOptions}};
use tessera_core::Domain;

fuzz_target!(|data: &[u8]| {
    if data.len() < 8 {
        return;
    }
    let unit = |b: u8| f64::from(b) / 256.0;
    let n = 2 + (data[0] as usize % 40);
    let t = 0.25 + unit(data[1]);
    let domain = Domain::new(1.0, 0.5 + unit(data[2]), t).expect("positive sizes");
    let h = domain.height();
    let bytes = &data[3..];
    let curves: Vec<ControlCurve> = (0..n)
        .map(|i| {
            let b = |k: usize| bytes.get((4 * i + k) % bytes.len()).copied().unwrap_or(0) ^ (i as u8).wrapping_mul(37);
            let p0 = DVec2::new(unit(b(0)), unit(b(1)) * h);
            let p1 = p0 + DVec2::new(unit(b(2)) - 0.5, unit(b(3)) - 0.5) * 0.5;
            ControlCurve::line(p0, p1, t)
        })
        .collect();
    // Curves drifting up to half the domain twist every face hard: at the default tolerance
    // (1e-3 of the spacing) one input meshes millions of triangles (47 s, 2 GB instrumented).
    // The events and the tiles' topology are what is fuzzed here, so the tolerance is 1e-2
    // to 1e-1 of the spacing, as in core/tests/loft_random.rs (accuracy: loft_oracle.rs).
    let spacing = (domain.width() * domain.height() / n as f64).sqrt();
    let tolerance = spacing * 10f64.powf(-1.0 - unit(data[data.len() - 1]));
    let options = LoftOptions { tolerance: Some(tolerance), min_layers: 2, ..LoftOptions::default() };
    let Ok(asm) = build(domain, &curves, &options, Control::default()) else { return };
    let mut sum = 0.0;
    for (i, tile) in asm.tiles.iter().enumerate() {
        let c = tile.check();
        assert!(c.closed && c.manifold && c.outward, "tile {i}: {c:?}");
        sum += c.volume;
    }
    let rel = (sum - domain.volume()).abs() / domain.volume();
    assert!(rel <= 1e-9, "volume sum {sum} vs {} ({rel:e})", domain.volume());
});
