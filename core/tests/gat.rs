//! Generalized Abeille Tiles: every GAT preset and random skeleton sets give closed,
//! manifold, outward tiles that fill the domain (to 1e-9), with mirrored interfaces,
//! independent of the thread count; bad skeletons and weaves are named errors.

mod common;

use glam::DVec3;
use proptest::prelude::*;
use tessera_core::input::weave::{self, Crossing, Join, WeaveMatrix};
use tessera_core::input::Skeleton;
use tessera_core::job::Control;
use tessera_core::preset::{self, Engine, Params};
use tessera_core::{gat, Assembly, Domain, Error, Neighbor};

fn params(pairs: &[(&str, f64)]) -> Params {
    pairs.iter().map(|&(k, v)| (k.to_string(), v)).collect()
}

fn in_pool<T: Send>(threads: usize, job: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("pool").install(job)
}

fn gat_presets() -> Vec<&'static str> {
    preset::presets().into_iter().filter(|s| s.engine == Engine::Gat).map(|s| s.name).collect()
}

#[test]
fn every_gat_preset_is_a_tiling_for_one_and_two_threads() {
    for name in gat_presets() {
        if name == "abeille-flat" {
            continue;
        }
        for pairs in [&[][..], &[("spacing", 0.1)][..], &[("spacing", 0.1), ("refine", 1.0)][..]] {
            let one = in_pool(1, || preset::generate(name, &params(pairs), Control::default()))
                .unwrap_or_else(|e| panic!("{name}: {e}"));
            let two = in_pool(2, || preset::generate(name, &params(pairs), Control::default()))
                .expect("same input");
            assert_eq!(one.0, two.0, "{name}: output depends on the thread count");
            let rel = common::assert_tiling(&one.0);
            assert!(rel <= 1e-9, "{name}: {rel}");
            assert!(one.0.events.is_empty() && one.0.layers.is_empty());
        }
    }
}

#[test]
fn parameters_rounded_to_32_bit_floats_still_tile() {
    // Hosts store parameters in 32 bits (Blender's float properties): a symmetric weave is
    // then symmetric only up to ~1e-8 h, its degenerate Voronoi vertices split into clusters
    // of tiny faces, and dropping those must not leave holes.
    for spec in preset::presets().into_iter().filter(|p| p.engine == Engine::Gat && p.tiling) {
        let rounded: Params =
            spec.params.iter().map(|p| (p.key.to_string(), f64::from(p.default as f32))).collect();
        let (a, _) = preset::generate(spec.name, &rounded, Control::default())
            .unwrap_or_else(|e| panic!("{}: {e}", spec.name));
        let rel = common::assert_tiling(&a);
        assert!(rel <= 1e-9, "{}: {rel}", spec.name);
    }
}

#[test]
fn weave_presets_have_one_tile_per_crossing_with_caps_and_neighbours() {
    for (name, crossings) in [("pa2d", 4), ("tw2d", 16), ("pa3d", 4), ("satin", 25)] {
        let (a, _) = preset::generate(name, &Params::new(), Control::default()).expect("defaults");
        assert_eq!(a.tiles.len(), crossings, "{name}");
        for (i, t) in a.tiles.iter().enumerate() {
            assert!(
                t.neighbors.contains(&Neighbor::Bottom) && t.neighbors.contains(&Neighbor::Top),
                "{name} {i}"
            );
            let others =
                t.neighbors.iter().filter(|n| matches!(n, Neighbor::Tile { id, .. } if *id != i)).count();
            assert!(others > 0, "{name}: tile {i} touches no other tile");
        }
    }
}

#[test]
fn plain_weave_tiles_are_congruent() {
    // The four crossings of a plain weave are the same Abeille block, rotated or mirrored.
    for name in ["pa2d", "pa3d"] {
        let (a, _) = preset::generate(name, &params(&[("spacing", 0.1)]), Control::default()).expect("valid");
        let classes = a.shape_classes();
        assert_eq!(classes.classes.len(), 1, "{name}: {} shape classes", classes.classes.len());
    }
}

#[test]
fn satin_tiles_are_the_two_shapes_its_symmetry_predicts() {
    // The five-end satin (W[r][c] = 1 iff c = 2r mod 5) is mapped onto itself by the shift
    // (1 row, 2 columns), which makes the 5 warp-over crossings one orbit and the 20 others
    // four; a quarter turn about z with the faces swapped (z -> T - z; an improper map, and
    // mirror images count as one shape) takes the sinker 1 column past its row's riser to
    // the one 3 past, then 4, then 2: the four join. So 2 shapes, of 5 and 20 tiles, at any
    // spacing (spacings whose bar length divided by them rounds either side of a whole
    // number used to sample congruent bars differently: 6 or 19 shapes).
    for join in [0.0, 1.0, 2.0] {
        for spacing in [0.05, 0.04, 0.1, 0.07] {
            let (a, _) = preset::generate(
                "satin",
                &params(&[("join", join), ("spacing", spacing)]),
                Control::default(),
            )
            .expect("valid");
            let classes = a.shape_classes();
            let mut sizes: Vec<usize> = classes.classes.iter().map(|c| c.members.len()).collect();
            sizes.sort_unstable();
            assert_eq!(sizes, [5, 20], "join {join} spacing {spacing}");
            // The warp-over crossings (one per row, at column 2r) are the class of 5.
            let riser = classes.class_of[0];
            assert_eq!(classes.classes[riser].members.len(), 5, "tile 0 (row 0, column 0) is warp-over");
        }
    }
}

#[test]
fn satin_joins_all_tile() {
    for join in [0.0, 1.0, 2.0] {
        let (a, _) =
            preset::generate("satin", &params(&[("join", join), ("spacing", 0.1)]), Control::default())
                .expect("valid");
        common::assert_tiling(&a);
    }
}

#[test]
fn abeille_flat_is_convex_blocks_in_contact_not_a_tiling() {
    let spec = preset::presets().into_iter().find(|s| s.name == "abeille-flat").expect("listed");
    assert!(!spec.tiling);
    assert!(spec.description.contains("NOT space filling"));
    let (a, _) = preset::generate("abeille-flat", &Params::new(), Control::default()).expect("defaults");
    assert_eq!(a.tiles.len(), 49);
    for (i, t) in a.tiles.iter().enumerate() {
        let c = t.check();
        assert!(c.closed && c.manifold && c.outward, "block {i}");
        // Convex: every vertex on the inner side of every triangle's plane.
        for tri in &t.triangles {
            let [p, q, r] = tri.map(|v| t.vertices[v as usize]);
            let n = (q - p).cross(r - p);
            assert!(t.vertices.iter().all(|v| n.dot(*v - p) <= 1e-12), "block {i} is not convex");
        }
    }
    let sum: f64 = a.tiles.iter().map(|t| t.volume()).sum();
    assert!(sum < 0.99 * a.domain.volume(), "the vault leaves voids: {sum} vs {}", a.domain.volume());
    common::assert_interfaces_mirror(&a);
    // Inner blocks touch four neighbours, corner blocks two.
    let touching = |i: usize| {
        let mut ids: Vec<usize> = a.tiles[i]
            .neighbors
            .iter()
            .filter_map(|n| if let Neighbor::Tile { id, .. } = n { Some(*id) } else { None })
            .collect();
        ids.sort_unstable();
        ids.dedup();
        ids
    };
    assert_eq!(touching(24), vec![17, 23, 25, 31]);
    assert_eq!(touching(0), vec![1, 7]);
}

#[test]
fn user_matrices_and_joins_tile() {
    let matrix = WeaveMatrix::new(&[vec![1, 0, 0], vec![0, 1, 1]]).expect("binary");
    for join in [Join::T, Join::V, Join::Triangles] {
        let crossing = Crossing { cell: 1.0, thickness: 0.8, bar: 0.7, inset: 0.15, angle: 70.0, join };
        let (domain, skeletons) = weave::skeletons(&matrix, [1, 1], &crossing).expect("valid");
        let a = gat::build(domain, &skeletons, 0.1, Control::default()).expect("tiles");
        assert_eq!(a.tiles.len(), 6);
        common::assert_tiling(&a);
    }
}

fn random_skeletons(seed: u64, count: usize) -> (Domain, Vec<Skeleton>) {
    let mut state = seed | 1;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let domain = Domain::new(2.0, 1.5, 1.0).expect("domain");
    let skeletons = (0..count)
        .map(|k| {
            // Each skeleton near its own spot so that they do not meet.
            let centre = DVec3::new((k % 3) as f64 * 0.66 + 0.3, (k / 3) as f64 * 0.7 + 0.3, 0.5);
            let mut p =
                || centre + DVec3::new(next() - 0.5, next() - 0.5, next() - 0.5) * DVec3::new(0.4, 0.4, 0.8);
            if k % 2 == 0 {
                Skeleton::polyline(&[p(), p(), p()])
            } else {
                Skeleton { segments: vec![[p(), p()]], triangles: vec![[p(), p(), p()]] }
            }
        })
        .collect();
    (domain, skeletons)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(12))]
    #[test]
    fn random_skeleton_sets_tile(seed in any::<u64>(), count in 1usize..=4, h in 0.06f64..0.2) {
        let (domain, skeletons) = random_skeletons(seed, count);
        let one = in_pool(1, || gat::build(domain, &skeletons, h, Control::default())).expect("tiles");
        let two = in_pool(2, || gat::build(domain, &skeletons, h, Control::default())).expect("tiles");
        prop_assert_eq!(&one, &two);
        common::assert_tiling(&one);
    }
}

#[test]
fn bad_skeletons_are_named_errors() {
    let domain = Domain::new(1.0, 1.0, 1.0).expect("domain");
    let seg = |a: [f64; 3], b: [f64; 3]| Skeleton { segments: vec![[a.into(), b.into()]], triangles: vec![] };
    let ok = seg([0.2, 0.2, 0.2], [0.2, 0.2, 0.8]);
    let build = |s: &[Skeleton], h: f64| gat::build(domain, s, h, Control::default());
    assert!(matches!(build(&[], 0.1), Err(Error::EmptySites)));
    for h in [0.0, -1.0, f64::NAN] {
        assert!(matches!(build(std::slice::from_ref(&ok), h), Err(Error::Input(m)) if m.contains("spacing")));
    }
    let nan = seg([f64::NAN, 0.2, 0.2], [0.2, 0.2, 0.8]);
    assert!(
        matches!(build(&[ok.clone(), nan], 0.1), Err(Error::Skeleton { index: 1, reason }) if reason.contains("finite"))
    );
    let high = seg([0.5, 0.5, 0.2], [0.5, 0.5, 1.5]);
    assert!(
        matches!(build(&[high], 0.1), Err(Error::Skeleton { index: 0, reason }) if reason.contains("outside"))
    );
    let far = seg([5.0, 0.5, 0.2], [0.5, 0.5, 0.5]);
    assert!(
        matches!(build(&[far], 0.1), Err(Error::Skeleton { index: 0, reason }) if reason.contains("outside"))
    );
    assert!(matches!(build(&[Skeleton::default()], 0.1), Err(Error::Skeleton { index: 0, .. })));
    match build(std::slice::from_ref(&ok), 1e-7) {
        Err(Error::Budget { what, limit, .. }) => {
            assert!(what.contains("spacing"), "{what}");
            assert_eq!(limit, gat::MAX_SAMPLES);
        }
        other => panic!("expected a budget error, got {:?}", other.map(|a| a.tiles.len())),
    }
    // Two skeletons crossing at a sample point; and one meeting the other across the border.
    let cross = seg([0.0, 0.2, 0.2], [0.4, 0.2, 0.2]);
    assert!(matches!(build(&[ok.clone(), cross], 0.1), Err(Error::CoincidentSamples { a: 0, b: 1, .. })));
    let wrapped = seg([1.2, 0.2, 0.2], [1.2, 0.2, 0.8]);
    assert!(matches!(build(&[ok, wrapped], 0.1), Err(Error::CoincidentSamples { a: 0, b: 1, .. })));
}

#[test]
fn gat_presets_reject_loft_parameters_and_bad_values() {
    for key in ["tolerance", "layers"] {
        assert!(matches!(preset::resolve("pa3d", &params(&[(key, 1.0)])), Err(Error::Parameter { .. })));
    }
    assert!(matches!(preset::resolve("pa2d", &params(&[("spacing", 0.0)])), Err(Error::Parameter { .. })));
    let recipe = preset::resolve("pa2d", &Params::new()).expect("defaults");
    assert!(matches!(preset::site_input(&recipe), Err(Error::Input(m)) if m.contains("skeletons")));
}

#[test]
fn cancelled_gat_build_stops() {
    let flag = std::sync::atomic::AtomicBool::new(true);
    let control = Control { cancel: Some(&flag), progress: None };
    let r: Result<(Assembly, _), _> = preset::generate("pa3d", &Params::new(), control);
    assert!(matches!(r, Err(Error::Cancelled)));
}

const SKELETONS: &str = r#"{"domain": {"size": [2.0, 2.0, 1.0]},
 "skeletons": [{"segments": [[[0.5, 0.5, 0.1], [0.5, 0.5, 0.9]]],
                "polylines": [[[0.1, 0.5, 0.9], [0.5, 0.5, 0.9], [0.9, 0.5, 0.9]]]},
               {"triangles": [[[1.5, 1.2, 0.2], [1.2, 1.8, 0.5], [1.8, 1.8, 0.8]]]}],
 "spacing": 0.05}"#;

#[test]
fn sites_files_with_skeletons_and_weaves_build_tilings() {
    let input = tessera_core::input::sites::parse(SKELETONS).expect("valid file");
    let a = tessera_core::assemble(&input, Control::default()).expect("tiles");
    assert_eq!(a.tiles.len(), 2);
    common::assert_tiling(&a);
    let weave = r#"{"domain": {"size": [3.0, 2.0, 1.0]},
        "weave": {"matrix": [[1, 0, 0], [0, 1, 1]], "join": "V", "angle": 60}, "spacing": 0.1,
        "refine": true}"#;
    let input = tessera_core::input::sites::parse(weave).expect("valid file");
    let a = tessera_core::assemble(&input, Control::default()).expect("tiles");
    assert_eq!(a.tiles.len(), 6);
    common::assert_tiling(&a);
}

#[test]
fn bad_skeleton_files_are_named_errors() {
    let err = |json: &str| tessera_core::input::sites::parse(json).expect_err("invalid");
    let no_spacing =
        SKELETONS.replace(", \n \"spacing\": 0.05", "").replace("\"spacing\": 0.05", "\"min_layers\": 2");
    assert!(matches!(err(&no_spacing), Error::Input(m) if m.contains("min_layers")));
    let missing = SKELETONS.replace(",\n \"spacing\": 0.05", "");
    assert!(
        matches!(err(&missing), Error::Input(m) if m.contains("\"spacing\" is missing")),
        "{:?}",
        err(&missing)
    );
    assert!(matches!(err(&SKELETONS.replace("0.05}", "-1}")), Error::Input(m) if m.contains("spacing")));
    assert!(matches!(err(&SKELETONS.replace("0.9]]],", "1.9]]],")), Error::Skeleton { index: 0, .. }));
    let bad = |matrix: &str| {
        err(&format!(
            r#"{{"domain": {{"size": [2, 2, 1]}}, "weave": {{"matrix": {matrix}}}, "spacing": 0.1}}"#
        ))
    };
    assert!(matches!(bad("[]"), Error::Weave(m) if m.contains("empty")));
    assert!(matches!(bad("[[1, 0], [0, 3]]"), Error::Weave(m) if m.contains("(1, 1) = 3")));
    assert!(matches!(bad("[[1, 0], [0]]"), Error::Weave(m) if m.contains("row 1")));
    assert!(matches!(bad("[[1, 0, 1], [0, 1, 0]]"), Error::Input(m) if m.contains("square")));
}
