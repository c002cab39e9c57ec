mod common;
use glam::DVec2;
use tessera_core::curve::ControlCurve;
use tessera_core::loft::{build, Control, LoftOptions};
use tessera_core::Domain;

#[test]
fn hex_quad_hex_smoke() {
    let (a, n, rows, t) = (1.0f64, 2usize, 2usize, 1.0f64);
    let h = a * 3f64.sqrt() / 2.0;
    let domain = Domain::new(n as f64 * a, rows as f64 * h, t).unwrap();
    let mut curves = Vec::new();
    for r in 0..rows {
        for i in 0..n {
            let x0 = i as f64 * a + if r % 2 == 1 { a / 2.0 } else { 0.0 };
            let dx = if r % 2 == 0 { a / 2.0 } else { -a / 2.0 };
            curves.push(ControlCurve::line(
                DVec2::new(x0, r as f64 * h),
                DVec2::new(x0 + dx, r as f64 * h),
                t,
            ));
        }
    }
    let asm = build(domain, &curves, &LoftOptions::default(), Control::default()).unwrap();
    eprintln!("layers {:?}", asm.layers);
    eprintln!("events {:?}", asm.events);
    for (i, tl) in asm.tiles.iter().enumerate() {
        eprintln!("tile {i}: {} v {} t {:?}", tl.vertices.len(), tl.triangles.len(), tl.check());
    }
    common::assert_tiling(&asm);
}
