//! Symmetric layer stacks give one shape per orbit, by construction (issue 12): wallpaper
//! orbits of one motif matched in order, whose tiles the old engine split into several
//! shapes by rounding (the motifs below are ones it got wrong: p6 3, 6 and 10 shapes where
//! 1 or 2 were due, p31m 3 and 4 for 2, pgg and p4 repeated 2 for 1).
//!
//! The count is the design's: the tiles of one orbit of the group are copies of one another,
//! and tiles of different motif points are not (they are generic). Every tile of a one-point
//! motif has the same volume, which must then be the domain's volume over the tile count, an
//! exact value the volumes are checked against too.

use serde_json::json;
use tessera_core::job::Control;
use tessera_core::{build, Source};

const SQRT3: f64 = 1.732_050_807_568_877_2;

/// One case: the group, its cell `(w, h)`, `repeat`, the interpolation and the motif at each
/// of its (evenly spaced) layers.
struct Case {
    group: &'static str,
    cell: [f64; 2],
    repeat: [usize; 2],
    hermite: bool,
    motifs: Vec<Vec<[f64; 2]>>,
}

fn case(group: &'static str, cell: [f64; 2], motifs: Vec<Vec<[f64; 2]>>) -> Case {
    Case { group, cell, repeat: [1, 1], hermite: false, motifs }
}

fn hexagonal() -> [f64; 2] {
    [1.0, SQRT3]
}

fn check(c: &Case) {
    let last = c.motifs.len() - 1;
    let layers: Vec<_> = c
        .motifs
        .iter()
        .enumerate()
        .map(|(k, m)| json!({"z": k as f64 / last as f64, "group": c.group, "motif": m, "repeat": c.repeat}))
        .collect();
    let size = [c.cell[0] * c.repeat[0] as f64, c.cell[1] * c.repeat[1] as f64, 1.0];
    let sites = json!({
        "domain": {"size": size},
        "layers": layers,
        "matching": "in_order",
        "interpolation": if c.hermite { "hermite" } else { "linear" },
    });
    let design = build(&Source::SitesJson(sites.to_string()), [1, 1], Control::default())
        .unwrap_or_else(|e| panic!("{} {:?}: {e}", c.group, c.motifs[0]));
    let report = design.report(0.0);
    let what = format!("{} repeat {:?} motif {:?}", c.group, c.repeat, c.motifs[0]);
    assert!(report.valid, "{what}: {}", report.summary());
    let orbits = c.motifs[0].len();
    assert_eq!(report.unique_shapes, orbits, "{what}: one shape per orbit");
    // Tiles of one class have one volume; with a one-point motif it is W H T / n.
    let n = report.tile_count as f64;
    for class in 0..orbits {
        let volumes: Vec<f64> = report.tiles.iter().filter(|t| t.shape == class).map(|t| t.volume).collect();
        let (lo, hi) = volumes.iter().fold((f64::MAX, f64::MIN), |(a, b), &v| (a.min(v), b.max(v)));
        assert!(hi - lo <= 1e-12 * hi, "{what}: class {class} volumes {lo}..{hi}");
        if orbits == 1 {
            let exact = size[0] * size[1] * size[2] / n;
            assert!((hi - exact).abs() <= 1e-12 * exact, "{what}: volume {hi}, exactly {exact}");
        }
    }
}

#[test]
fn hexagonal_groups_give_one_shape_per_orbit() {
    let cases = [
        case("p6", hexagonal(), vec![vec![[0.21, 0.33]], vec![[0.27, 0.41]]]),
        case(
            "p6",
            hexagonal(),
            vec![
                vec![
                    [0.472_245_243_576_116_6, 0.657_512_854_123_302_3],
                    [0.209_954_806_371_477_1, 0.844_992_515_910_502_2],
                ],
                vec![
                    [0.519_443_288_683_032_8, 0.644_289_910_965_838_4],
                    [0.222_847_365_925_708_4, 0.877_051_431_408_257_6],
                ],
            ],
        ),
        case(
            "p6",
            hexagonal(),
            vec![
                vec![
                    [0.266_330_560_457_259_6, 1.388_804_006_486_278_3],
                    [0.591_153_435_001_303_9, 0.177_062_631_759_980_3],
                ],
                vec![
                    [0.244_422_116_318_425_7, 1.331_482_659_808_837_2],
                    [0.609_098_971_264_363_7, 0.118_167_224_386_506_5],
                ],
            ],
        ),
        case("p6m", hexagonal(), vec![vec![[0.31, 0.12]], vec![[0.36, 0.15]]]),
        case(
            "p31m",
            hexagonal(),
            vec![
                vec![
                    [0.086_467_589_728_248_3, 1.149_662_241_910_162],
                    [0.107_931_262_094_099_9, 0.283_533_767_776_262_8],
                ],
                vec![
                    [0.127_261_774_585_785_3, 1.134_124_961_907_651_7],
                    [0.135_863_159_164_723_8, 0.279_852_184_708_625_7],
                ],
            ],
        ),
        case(
            "p31m",
            hexagonal(),
            vec![
                vec![
                    [0.659_214_813_619_824_5, 1.054_723_376_787_002_1],
                    [0.729_400_180_322_744_9, 0.664_569_938_503_000_6],
                ],
                vec![
                    [0.702_048_708_844_591_7, 1.109_280_933_195_210_3],
                    [0.782_015_284_408_402, 0.666_069_930_643_358_2],
                ],
            ],
        ),
        case(
            "p3m1",
            hexagonal(),
            vec![vec![[0.57, 0.346], [0.505, 0.84]], vec![[0.553, 0.328], [0.509, 0.855]]],
        ),
        case("p3", hexagonal(), vec![vec![[0.21, 0.33]], vec![[0.25, 0.30]], vec![[0.27, 0.41]]]),
    ];
    for c in &cases {
        check(c);
    }
}

#[test]
fn square_and_rectangular_groups_give_one_shape_per_orbit() {
    let cases = [
        case("p4g", [1.0, 1.0], vec![vec![[0.13, 0.21]], vec![[0.18, 0.26]]]),
        case(
            "p4g",
            [1.0, 1.0],
            vec![vec![[0.474, 0.024], [0.387, 0.421]], vec![[0.436, -0.023], [0.435, 0.422]]],
        ),
        case("p4m", [1.0, 1.0], vec![vec![[0.13, 0.31]], vec![[0.1, 0.35]]]),
        case("pgg", [1.0, 1.3], vec![vec![[0.2, 0.4]], vec![[0.26, 0.37]]]),
        case("cmm", [1.0, 1.4], vec![vec![[0.1, 0.2], [0.3, 0.45]], vec![[0.13, 0.24], [0.27, 0.5]]]),
    ];
    for c in &cases {
        check(c);
    }
}

#[test]
fn repeated_cells_and_hermite_curves_keep_the_symmetry() {
    // Motifs that cross their cell's edge on the way: curves follow the motif (not a jump to
    // the nearest image of the wrapped partner), so every cell's copy is a translate.
    let cases = [
        Case {
            group: "pgg",
            cell: [1.0, 1.273_127_611_177_039_3],
            repeat: [2, 1],
            hermite: true,
            motifs: vec![
                vec![[0.542_389_793_424_217, 0.940_789_888_909_622]],
                vec![[0.495_179_080_713_800_9, 0.902_956_114_112_473_5]],
            ],
        },
        Case {
            group: "p6",
            cell: hexagonal(),
            repeat: [2, 1],
            hermite: true,
            motifs: vec![
                vec![[0.863_119_382_662_813, 1.079_246_714_055_629_7]],
                vec![[0.893_156_448_406_454_5, 1.066_890_248_513_812]],
                vec![[0.844_164_661_049_972_2, 1.068_064_622_889_551_8]],
            ],
        },
        Case {
            group: "p4",
            cell: [1.0, 1.0],
            repeat: [1, 2],
            hermite: true,
            motifs: vec![
                vec![[0.578_518_829_056_874_6, 0.009_078_386_819_528_439]],
                vec![[0.533_191_540_926_768_7, -0.022_829_664_385_366_78]],
                vec![[0.578_709_530_885_885_3, -0.053_177_497_334_065_96]],
            ],
        },
    ];
    for c in &cases {
        check(c);
    }
}

#[test]
fn p4_preset_motions_of_half_a_cell_keep_one_shape() {
    // x2 = 0.7, y2 = 0.6 moves the motif by exactly half a cell each way from (0.2, 0.1): a tie
    // between two routes, which used to be broken differently for each image (4 shapes);
    // x2 = 0.6, y2 = 0.45 used to give an invalid assembly.
    use tessera_core::preset::Params;
    for (x2, y2) in [(0.7, 0.6), (0.6, 0.45)] {
        let mut params = Params::new();
        params.insert("x2".into(), x2);
        params.insert("y2".into(), y2);
        let design = build(&Source::Preset { name: "p4".into(), params }, [1, 1], Control::default())
            .unwrap_or_else(|e| panic!("p4 x2 = {x2}, y2 = {y2}: {e}"));
        let report = design.report(0.0);
        assert!(report.valid, "x2 = {x2}, y2 = {y2}: {}", report.summary());
        assert_eq!(report.unique_shapes, 1, "x2 = {x2}, y2 = {y2}");
    }
}
