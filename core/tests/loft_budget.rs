//! The loft's budget: layers, and side-face triangles before decimation (24 per site and
//! layer). A request that fits exactly is built; one layer less is refused; a request far
//! past it is refused before the refinement, on an estimate the message names.
use glam::DVec2;
use tessera_core::input::{sites, ControlCurve, SiteInput};
use tessera_core::preset::{self, Params};
use tessera_core::{job::Control, loft, Domain, Error};

fn preset_input(name: &str, pairs: &[(&str, f64)]) -> SiteInput {
    let given: Params = pairs.iter().map(|(k, v)| ((*k).to_string(), *v)).collect();
    let recipe = preset::resolve(name, &given).expect("recipe");
    preset::site_input(&recipe).expect("site input")
}

/// Sites drifting about 0.35 of the spacing on straight lines (deterministic).
fn random_input(n: usize) -> SiteInput {
    let domain = Domain::new(1.0, 1.0, 1.0).expect("domain");
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut next = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let drift = 0.35 / (n as f64).sqrt();
    let curves = (0..n)
        .map(|_| {
            let p = DVec2::new(next(), next());
            let a = std::f64::consts::TAU * next();
            ControlCurve::line(p, p + drift * DVec2::new(a.cos(), a.sin()), 1.0)
        })
        .collect();
    SiteInput { domain, curves, options: loft::LoftOptions::default(), skeletons: None }
}

fn build(input: &SiteInput, options: &loft::LoftOptions) -> tessera_core::Result<tessera_core::Assembly> {
    loft::build(input.domain, &input.curves, options, Control::default())
}

#[test]
fn a_loft_that_fits_its_budget_exactly_is_built_and_one_layer_less_is_refused() {
    let layers_json =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../examples/layers.json"))
            .expect("examples/layers.json");
    let cases = [
        ("hex-quad-hex", preset_input("hex-quad-hex", &[])),
        ("hex-quad-hex at 1e-4", preset_input("hex-quad-hex", &[("tolerance", 1e-4)])),
        ("pent-quad-pent", preset_input("pent-quad-pent", &[])),
        ("hermite", preset_input("hermite", &[])),
        ("scutoid", preset_input("scutoid", &[])),
        ("examples/layers.json", sites::parse(&layers_json).expect("layers example")),
        ("60 random sites", random_input(60)),
    ];
    for (name, input) in &cases {
        let free = build(input, &input.options).unwrap_or_else(|e| panic!("{name}: {e}"));
        let slabs = free.layers.len() as u64 - 1;
        let per_slab = 24 * input.curves.len() as u64;
        let exact = loft::LoftOptions { max_triangles: slabs * per_slab, ..input.options.clone() };
        let fits =
            build(input, &exact).unwrap_or_else(|e| panic!("{name}: a loft of {slabs} layers fits: {e}"));
        assert_eq!(fits.layers, free.layers, "{name}");
        let short = loft::LoftOptions { max_triangles: (slabs - 1) * per_slab, ..input.options.clone() };
        match build(input, &short) {
            Err(Error::Budget { what, requested, limit }) => {
                assert!(what.contains("triangles before decimation"), "{name}: {what}");
                assert!(requested > limit && limit == (slabs - 1) * per_slab, "{name}: {requested} {limit}");
            }
            other => panic!("{name}: expected the budget error, got {:?}", other.map(|a| a.layers.len())),
        }
        let layers = loft::LoftOptions { max_layers: slabs as usize, ..input.options.clone() };
        assert!(build(input, &layers).is_ok(), "{name}: max_layers {slabs}");
        let fewer = loft::LoftOptions { max_layers: slabs as usize - 1, ..input.options.clone() };
        match build(input, &fewer) {
            Err(Error::Budget { what, .. }) => assert!(what.starts_with("layers"), "{name}: {what}"),
            other => panic!("{name}: expected the layer budget, got {:?}", other.map(|a| a.layers.len())),
        }
    }
}

#[test]
fn a_request_far_past_the_budget_is_refused_on_its_estimate() {
    // 4096 sites at tolerance 1e-6 (the refinement would reach its depth limit: 16 384
    // layers, 1.6e9 triangles before decimation).
    let input = preset_input("hex-quad-hex", &[("n", 64.0), ("rows", 64.0), ("tolerance", 1e-6)]);
    match build(&input, &input.options) {
        Err(Error::Budget { what, requested, limit }) => {
            assert!(what.contains("estimated") && what.contains("98304 per layer"), "{what}");
            assert_eq!(limit, 50_000_000);
            assert!(requested > 10 * limit, "{requested}");
        }
        other => panic!("expected the budget error, got {:?}", other.map(|a| a.layers.len())),
    }
    // The same sites at the default tolerance fit: the estimate does not refuse them.
    let fine = preset_input("hex-quad-hex", &[("n", 16.0), ("rows", 16.0)]);
    assert!(build(&fine, &fine.options).is_ok());
}
