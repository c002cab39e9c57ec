//! Sites files (JSON): curve files and layer-stack files build valid tilings; every malformed
//! input is a named error, never a panic.
mod common;

use tessera_core::input::sites::{self, SiteInput};
use tessera_core::Error;
use tessera_core::{job::Control, loft::build};

const SQRT3: f64 = 1.732_050_807_568_877_2;

/// The module docs' example: hex-quad-hex with two sites per row, two rows.
const CURVES: &str = r#"{"domain": {"size": [2.0, 1.7320508075688772, 1.0]},
 "curves": [{"points": [[0.0, 0.0, 0.0], [0.5, 0.0, 1.0]]},
            {"points": [[1.0, 0.0, 0.0], [1.5, 0.0, 1.0]]},
            {"points": [[0.5, 0.8660254037844386, 0.0], [0.0, 0.8660254037844386, 1.0]]},
            {"points": [[1.5, 0.8660254037844386, 0.0], [1.0, 0.8660254037844386, 1.0]]}]}"#;

fn tiling(input: &SiteInput) -> tessera_core::Assembly {
    let assembly = build(input.domain, &input.curves, &input.options, Control::default()).expect("builds");
    assert_eq!(assembly.tiles.len(), input.curves.len());
    common::assert_tiling(&assembly);
    assembly
}

/// A hexagonal lattice of `n x 2 m` sites as the p1 orbit of a two-point motif in cells of
/// `a x a sqrt(3)`, moving as hex-quad-hex through a quad layer at mid-height.
fn hex_layers(n: usize, m: usize, matching: &str) -> String {
    let (a, h) = (1.0, SQRT3 / 2.0);
    format!(
        r#"{{"domain": {{"size": [{w}, {hh}, 1.0]}},
            "layers": [{{"z": 0, "group": "P1", "motif": [[0, 0], [{a2}, {h}]], "repeat": [{n}, {m}]}},
                       {{"z": 0.5, "group": "p1", "motif": [[{a4}, 0], [{a4}, {h}]], "repeat": [{n}, {m}]}},
                       {{"z": 1, "group": "p1", "motif": [[{a2}, 0], [0, {h}]], "repeat": [{n}, {m}]}}],
            "matching": "{matching}", "min_layers": 2, "tolerance": 1e-4}}"#,
        w = n as f64 * a,
        hh = 2.0 * m as f64 * h,
        a2 = a / 2.0,
        a4 = a / 4.0,
    )
}

fn input_error(json: &str) -> String {
    match sites::parse(json) {
        Err(Error::Input(m)) => m,
        other => panic!("expected an input error, got {other:?}"),
    }
}

#[test]
fn a_curves_file_builds_a_tiling() {
    let input = sites::parse(CURVES).expect("valid file");
    assert_eq!(input.curves.len(), 4);
    assert_eq!(input.options.tolerance, None);
    let assembly = tiling(&input);
    assert!(assembly.events.iter().all(|e| (e.z - 0.5).abs() < 1e-9 && e.valence == 4));

    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("hex.json");
    std::fs::write(&path, CURVES).expect("write");
    assert_eq!(sites::load(&path).expect("load"), input);
    match sites::load(&dir.path().join("missing.json")) {
        Err(Error::Input(m)) => assert!(m.contains("cannot read") && m.contains("missing.json"), "{m}"),
        other => panic!("expected an input error, got {other:?}"),
    }
}

#[test]
fn a_hermite_curves_file_with_tangents_builds_a_tiling() {
    let json = r#"{"domain": {"size": [2, 1, 1]}, "min_layers": 3,
        "curves": [{"points": [[0.5, 0.5, 0], [0.6, 0.5, 0.5], [0.5, 0.5, 1]], "interpolation": "hermite",
                    "tangents": [[0.2, 0], [0, 0.1], [-0.2, 0]]},
                   {"points": [[1.5, 0.5, 0], [1.5, 0.4, 1]]},
                   {"cosine": {"centre": [1.0, 0.0], "amplitude": [0.1, 0.05], "cycles": 1}},
                   {"circular": {"centre": [0.0, 0.0], "radius": 0.1, "turns": 0.5, "phase": 0.3}}]}"#;
    let input = sites::parse(json).expect("valid file");
    assert_eq!(input.options.min_layers, 3);
    tiling(&input);
}

#[test]
fn a_layers_file_builds_the_same_tiling_as_its_curves() {
    let input = sites::parse(&hex_layers(3, 1, "in_order")).expect("valid layers");
    assert_eq!(input.curves.len(), 6);
    assert_eq!(input.options.tolerance, Some(1e-4));
    assert_eq!(input.options.min_layers, 2);
    let assembly = tiling(&input);
    for tile in &assembly.tiles {
        let c = tile.check();
        assert!((c.volume - assembly.domain.volume() / 6.0).abs() < 1e-9, "{}", c.volume);
    }
    // Nearest matching finds the same partners (each the closest by far).
    let nearest = sites::parse(&hex_layers(3, 1, "nearest")).expect("valid layers");
    assert_eq!(nearest.curves, input.curves);
}

#[test]
fn a_points_layer_with_nearest_matching_unwraps_across_the_border() {
    // Four sites drifting by (+0.1, +0.05); the top layer lists them wrapped and shuffled.
    let json = r#"{"domain": {"size": [2, 2, 1]}, "matching": "nearest", "interpolation": "hermite",
        "layers": [{"z": 0, "points": [[0.5, 0.5], [1.5, 0.5], [0.5, 1.5], [1.95, 1.98]]},
                   {"z": 1, "points": [[0.05, 0.03], [0.6, 1.55], [1.6, 0.55], [0.6, 0.55]]}]}"#;
    let input = sites::parse(json).expect("valid layers");
    for c in &input.curves {
        let moved = c.eval(1.0, 1.0) - c.eval(0.0, 1.0);
        assert!((moved - glam::DVec2::new(0.1, 0.05)).length() < 1e-12, "{moved}");
    }
    tiling(&input);
}

#[test]
fn schema_violations_name_the_field() {
    let unknown =
        r#"{"domain": {"size": [1, 1, 1]}, "curves": [{"points": [[0, 0, 0], [0, 0, 1]], "colour": 3}]}"#;
    let m = input_error(unknown);
    assert!(m.starts_with("curves[0].colour: unknown field `colour`"), "{m}");
    let m = input_error(r#"{"domain": {"size": [1, 1, 1]}, "curves": [], "extra": 1}"#);
    assert!(m.starts_with("extra: unknown field `extra`"), "{m}");
    let m = input_error(r#"{"curves": [{"points": [[0, 0, 0], [0, 0, 1]]}]}"#);
    assert!(m.contains("missing field `domain`"), "{m}");
    let m =
        input_error(r#"{"domain": {"size": [1, 1, 1]}, "curves": [{"points": [[0, 0, 0], [0, "a", 1]]}]}"#);
    assert!(m.starts_with("curves[0].points[1][1]: invalid type"), "{m}");
    let m = input_error(
        r#"{"domain": {"size": [1, 1, 1]}, "curves": [{"points": [[0, 0, 0], [0, 0, 1]], "interpolation": "cubic"}]}"#,
    );
    assert!(m.starts_with("curves[0].interpolation: unknown variant `cubic`"), "{m}");
    let m = input_error(
        r#"{"domain": {"size": [1, 1, 1]}, "layers": [{"z": 0, "points": []}], "matching": "closest"}"#,
    );
    assert!(m.starts_with("matching: unknown variant `closest`"), "{m}");
    let m = input_error("{\"domain\": ");
    assert!(m.contains("EOF"), "{m}");
}

#[test]
fn non_finite_numbers_are_named() {
    // JSON has no NaN; 1e999 overflows f64 and is rejected where it stands.
    let json = r#"{"domain": {"size": [1, 1, 1]},
        "curves": [{"points": [[0.1, 0.1, 0], [0.2, 0.1, 1]]}, {"points": [[0.5, 0.5, 0], [1e999, 0.5, 1]]}]}"#;
    let m = input_error(json);
    assert!(m.starts_with("curves[1].points[1][0]: number out of range at line 2"), "{m}");
    let m = input_error(r#"{"domain": {"size": [1, -1e999, 1]}, "curves": []}"#);
    assert!(m.starts_with("domain.size[1]: number out of range"), "{m}");
    let m = input_error(
        r#"{"domain": {"size": [1, 1, 1]}, "curves": [{"points": [[0, 0, 0], [0, 0, 1]]}], "tolerance": 1e400}"#,
    );
    assert!(m.starts_with("tolerance: number out of range"), "{m}");
    match sites::parse(r#"{"domain": {"size": [1, 0, 1]}, "curves": []}"#) {
        Err(Error::Domain(m)) => assert!(m.contains("H = 0"), "{m}"),
        other => panic!("expected a domain error, got {other:?}"),
    }
}

#[test]
fn bad_curves_are_named() {
    let file = |curves: &str| format!(r#"{{"domain": {{"size": [1, 1, 2]}}, "curves": [{curves}]}}"#);
    let ok = r#"{"points": [[0.2, 0.2, 0], [0.2, 0.3, 2]]}"#;
    let cases = [
        (r#"{"points": [[0.7, 0.7, 0], [0.7, 0.7, 1.5]]}"#, "does not span the thickness"),
        (
            r#"{"points": [[0.7, 0.7, 0], [0.7, 0.7, 1.5], [0.7, 0.7, 1.0], [0.7, 0.7, 2]]}"#,
            "turns back in z",
        ),
        (r#"{"points": [[0.7, 0.7, 0]]}"#, "at least 2 points"),
        (r#"{"points": [[0.7, 0.7, 0], [0.7, 0.7, 2]], "tangents": [[0, 0], [0, 0]]}"#, "hermite"),
        (r#"{"circular": {"centre": [0.7, 0.7], "radius": -0.1, "turns": 1}}"#, "negative"),
    ];
    for (curve, text) in cases {
        match sites::parse(&file(&format!("{ok}, {curve}"))) {
            Err(Error::Curve { index, reason }) => {
                assert_eq!(index, 1, "{reason}");
                assert!(reason.contains(text), "{reason} should mention '{text}'");
            }
            other => panic!("{curve}: expected a curve error, got {other:?}"),
        }
    }
    let m = input_error(&file(
        r#"{"points": [[0, 0, 0], [0, 0, 2]], "cosine": {"centre": [0, 0], "amplitude": [0, 0], "cycles": 1}}"#,
    ));
    assert!(m.contains("curves[0]") && m.contains("exactly one"), "{m}");
    let m = input_error(&file(r#"{}"#));
    assert!(m.contains("curves[0]") && m.contains("exactly one"), "{m}");
}

#[test]
fn coincident_curves_name_both() {
    let json = r#"{"domain": {"size": [1, 1, 1]},
        "curves": [{"points": [[0.2, 0.2, 0], [0.2, 0.2, 1]]},
                   {"points": [[0.7, 0.2, 0], [0.7, 0.2, 1]]},
                   {"points": [[1.2, 1.2, 0], [1.2, 1.2, 1]]}]}"#;
    match sites::parse(json) {
        Err(e @ Error::CoincidentSites { a: 0, b: 2, .. }) => {
            assert!(e.to_string().contains("sites 0 and 2 coincide"), "{e}");
        }
        other => panic!("expected coincident sites 0 and 2, got {other:?}"),
    }
    // Crossing half-way: they meet at z = 0.5 only.
    let json = r#"{"domain": {"size": [1, 1, 1]},
        "curves": [{"points": [[0.2, 0.5, 0], [0.8, 0.5, 1]]}, {"points": [[0.8, 0.5, 0], [0.2, 0.5, 1]]}]}"#;
    match sites::parse(json) {
        Err(Error::CoincidentSites { a: 0, b: 1, z, .. }) => assert!((z - 0.5).abs() < 1e-12, "{z}"),
        other => panic!("expected crossing curves to coincide, got {other:?}"),
    }
}

#[test]
fn empty_and_ambiguous_site_lists_are_errors() {
    let m = input_error(r#"{"domain": {"size": [1, 1, 1]}, "curves": []}"#);
    assert!(m.contains("\"curves\" is empty"), "{m}");
    let m = input_error(r#"{"domain": {"size": [1, 1, 1]}, "layers": []}"#);
    assert!(m.contains("\"layers\" is empty"), "{m}");
    let m = input_error(r#"{"domain": {"size": [1, 1, 1]}}"#);
    assert!(m.contains("give \"curves\" or \"layers\""), "{m}");
    let m = input_error(r#"{"domain": {"size": [1, 1, 1]}, "curves": [], "layers": []}"#);
    assert!(m.contains("not both"), "{m}");
    let m = input_error(&CURVES.replacen("\"curves\"", "\"matching\": \"nearest\", \"curves\"", 1));
    assert!(m.contains("\"matching\" belongs to \"layers\""), "{m}");
    let m = input_error(&CURVES.replacen("\"curves\"", "\"tolerance\": -1, \"curves\"", 1));
    assert!(m.contains("\"tolerance\" = -1"), "{m}");
    let m = input_error(&CURVES.replacen("\"curves\"", "\"min_layers\": 0, \"curves\"", 1));
    assert!(m.contains("\"min_layers\" = 0"), "{m}");
}

#[test]
fn bad_layers_are_named() {
    let file = |layers: &str| format!(r#"{{"domain": {{"size": [1, 1, 1]}}, "layers": [{layers}]}}"#);
    let p4 = |z: f64| format!(r#"{{"z": {z}, "group": "p4", "motif": [[0.1, 0.2]]}}"#);
    let twelve: Vec<String> = (0..12).map(|k| format!("[{}, 0.5]", 0.05 + 0.08 * k as f64)).collect();
    let cases: Vec<(String, usize, &str)> = vec![
        (
            file(&format!(r#"{}, {{"z": 1, "points": [{}]}}"#, p4(0.0), twelve.join(", "))),
            1,
            "layer 1 has 12 points but layer 0 has 4: every layer needs the same number of sites, and groups \
             of different orders meet at the least common multiple (12): give p4 3 motif points (layer 0)",
        ),
        (
            file(&format!(r#"{}, {{"z": 1, "group": "cmm", "motif": [[0.1, 0.2]]}}"#, p4(0.0))),
            1,
            "least common multiple (8): give p4 2 motif points (layer 0)",
        ),
        (file(&format!("{}, {}", p4(0.0), p4(0.0))), 1, "strictly increasing"),
        (file(&format!("{}, {}", p4(0.0), p4(0.7))), 1, "top layer must be at z = T = 1"),
        (file(&p4(0.0)), 1, "at least 2 layers"),
        (file(&format!(r#"{}, {{"z": 1, "group": "p5", "motif": [[0.1, 0.2]]}}"#, p4(0.0))), 1, "unknown wallpaper group 'p5'"),
        (file(&format!(r#"{}, {{"z": 1, "group": "p6", "motif": [[0.1, 0.2]]}}"#, p4(0.0))), 1, "aspect 1 : sqrt(3)"),
        (file(&format!(r#"{}, {{"z": 1, "group": "p4"}}"#, p4(0.0))), 1, "needs a \"motif\""),
        (file(&format!(r#"{}, {{"z": 1, "points": [[0, 0]], "motif": [[0, 0]]}}"#, p4(0.0))), 1, "not both"),
        (file(&format!(r#"{}, {{"z": 1, "points": [[0, 0]], "repeat": [1, 1]}}"#, p4(0.0))), 1, "\"repeat\""),
        (file(&format!(r#"{}, {{"z": 1}}"#, p4(0.0))), 1, "give \"points\""),
    ];
    for (json, index, text) in cases {
        match sites::parse(&json) {
            Err(Error::Layer { index: i, reason }) => {
                assert_eq!(i, index, "{reason}");
                assert!(reason.contains(text), "{reason}\nshould contain\n{text}");
            }
            other => panic!("{json}: expected a layer error, got {other:?}"),
        }
    }
}

#[test]
fn parsing_never_panics_on_mangled_files() {
    // Every prefix of a valid file, and the file with each character replaced by a quote or
    // a brace, gives a result or an error.
    for text in [CURVES.to_string(), hex_layers(2, 1, "nearest")] {
        for cut in (0..text.len()).filter(|&k| text.is_char_boundary(k)) {
            let _ = sites::parse(&text[..cut]);
        }
        for (k, _) in text.char_indices().step_by(7) {
            for c in ['"', '}', '[', '-', '9'] {
                let mut mangled = text.clone();
                mangled.replace_range(k..k + 1, &c.to_string());
                let _ = sites::parse(&mangled);
            }
        }
    }
}

#[test]
fn an_empty_layer_is_named_not_a_panic() {
    // Regression: the point-count check divided by the empty layer's count.
    for (layers, index) in [
        (r#"[{"z": 0, "points": [[0.5, 0.5]]}, {"z": 1, "points": []}]"#, 1),
        (r#"[{"z": 0, "points": []}, {"z": 1, "points": [[0.5, 0.5]]}]"#, 0),
    ] {
        let json = format!(r#"{{"domain": {{"size": [1, 1, 1]}}, "layers": {layers}}}"#);
        match sites::parse(&json) {
            Err(Error::Layer { index: i, reason }) => {
                assert_eq!(i, index, "{reason}");
                assert!(reason.contains("no points"), "{reason}");
            }
            other => panic!("expected a layer error, got {other:?}"),
        }
    }
}

/// Found by fuzz/fuzz_targets/sites_json.rs: a control point 1.5e11 domain heights away made
/// the separation check's image search overflow (a panic in debug builds, nonsense in
/// release). Points farther than MAX_PERIODS domain sizes are a named error.
#[test]
fn a_point_thousands_of_periods_away_is_a_named_error() {
    let json = r#"{"domain": {"size": [2.0, 1.7320508075688772, 1.0]},
 "curves": [{"points": [[0.0, 0.0, 0.0], [0.5, 0.0, 1.0]]},
            {"points": [[1.0, 0.0, 0.0], [1.5, 0.0, 1.0]]},
            {"points": [[0.5, 0.8660254037844385, 0.0], [0.0, 0.8660214037848772, 1.0]]},
            {"points": [[1.5, 0.8660254037844386, 0.0], [1.0, 254037844386, 1.0]],
             "interpolation": "hermite"}]}"#;
    match sites::parse(json) {
        Err(Error::Curve { index: 3, reason }) => assert!(reason.contains("1000 domain widths"), "{reason}"),
        other => panic!("expected curve 3's error, got {other:?}"),
    }
}

/// Found by the `sites_json` fuzz target: one site in a 2 x 712 053 strip. Its triangles have
/// circles as long as the strip, so the triangulation widened its band of periodic copies
/// to hundreds of thousands and ran for minutes (in the fuzzer) before failing; now a named
/// input error before the copies are made.
#[test]
fn a_strip_far_longer_than_its_sites_are_apart_is_a_named_error() {
    let json = r#"{"domain": {"size": [2.0, 712053.08075688772, 1.0]},
 "curves": [{"points": [[0.0, 0.0127018922193, 0.0], [1.0, 0.8660254037844386, 1.0]],
             "interpolation": "hermite"}]}"#;
    match tessera_core::build(&tessera_core::Source::SitesJson(json.into()), [1, 1], Default::default()) {
        Err(Error::Input(reason)) => {
            assert!(reason.contains("too sparse") && reason.contains("712053"), "{reason}")
        }
        other => panic!("expected the sparse-sites error, got {:?}", other.map(|_| ())),
    }
}
