//! The named presets (thesis chapter 3, 5.3.3): every tiling preset keeps the invariants of
//! ARCHITECTURE.md ("Invariants"), and each reproduces the polygon and valence structure of its thesis figure.
mod common;

use std::collections::{HashMap, HashSet};

use glam::DVec2;
use tessera_core::preset::{self, Params};
use tessera_core::tiles::clearance;
use tessera_core::{job::Control, loft};
use tessera_core::{Assembly, Error, Neighbor, Tile};

fn params(pairs: &[(&str, f64)]) -> Params {
    pairs.iter().map(|&(k, v)| (k.to_string(), v)).collect()
}

/// Longest a preset may take before the test calls it a hang (defaults take milliseconds; this
/// is a guard against a stuck engine, not a speed requirement).
const HANG: std::time::Duration = std::time::Duration::from_secs(120);

/// `preset::generate` on a worker thread, failing the test (instead of hanging it) when the
/// engine does not come back.
fn run(name: &str, given: &Params) -> tessera_core::Result<(Assembly, preset::Recipe)> {
    let (send, receive) = std::sync::mpsc::channel();
    let (owned, moved) = (name.to_string(), given.clone());
    std::thread::spawn(move || {
        let _ = send.send(preset::generate(&owned, &moved, Control::default()));
    });
    receive
        .recv_timeout(HANG)
        .unwrap_or_else(|_| panic!("{name} {given:?}: no result after {HANG:?} (engine hang)"))
}

fn generate(name: &str, pairs: &[(&str, f64)]) -> Assembly {
    run(name, &params(pairs)).unwrap_or_else(|e| panic!("{name} {pairs:?}: {e}")).0
}

/// Number of sides of the tile's cap polygon: boundary edges of its `cap` triangles.
fn cap_sides(tile: &Tile, cap: Neighbor) -> usize {
    let directed: HashSet<(u32, u32)> = tile
        .triangles
        .iter()
        .zip(&tile.neighbors)
        .filter(|(_, nb)| **nb == cap)
        .flat_map(|(t, _)| (0..3).map(move |k| (t[k], t[(k + 1) % 3])))
        .collect();
    directed.iter().filter(|(a, b)| !directed.contains(&(*b, *a))).count()
}

fn sides(a: &Assembly, cap: Neighbor) -> Vec<usize> {
    a.tiles.iter().map(|t| cap_sides(t, cap)).collect()
}

/// Corners of the tile's horizontal cross-section at height `z` (convex, counter-clockwise):
/// the convex hull of its vertices at `z` and of its edges' crossings of `z`, without points
/// that are collinear up to rounding.
fn section(tile: &Tile, z: f64) -> Vec<DVec2> {
    let mut points: Vec<DVec2> =
        tile.vertices.iter().filter(|v| (v.z - z).abs() < 1e-12).map(|v| v.truncate()).collect();
    for t in &tile.triangles {
        for k in 0..3 {
            let (a, b) = (tile.vertices[t[k] as usize], tile.vertices[t[(k + 1) % 3] as usize]);
            let (lo, hi) = if a.z < b.z { (a, b) } else { (b, a) };
            if lo.z < z - 1e-12 && z + 1e-12 < hi.z {
                points.push(lo.truncate().lerp(hi.truncate(), (z - lo.z) / (hi.z - lo.z)));
            }
        }
    }
    points.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    let mut hull: Vec<DVec2> = Vec::new();
    for pass in 0..2 {
        let start = hull.len();
        let ordered: Vec<DVec2> =
            if pass == 0 { points.clone() } else { points.iter().rev().copied().collect() };
        for p in ordered {
            while hull.len() >= start + 2
                && (hull[hull.len() - 1] - hull[hull.len() - 2]).perp_dot(p - hull[hull.len() - 2]) <= 0.0
            {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
    }
    // Drop straight continuations (points along one edge, collinear up to rounding).
    let mut k = 0;
    while hull.len() > 3 && k < hull.len() {
        let m = hull.len();
        let (e1, e2) = (hull[k] - hull[(k + m - 1) % m], hull[(k + 1) % m] - hull[k]);
        if e1.dot(e2) > 0.0 && e1.perp_dot(e2) <= 1e-9 * e1.length() * e2.length() {
            hull.remove(k);
            k = k.saturating_sub(1);
        } else {
            k += 1;
        }
    }
    hull
}

fn area(polygon: &[DVec2]) -> f64 {
    (0..polygon.len()).map(|k| polygon[k].perp_dot(polygon[(k + 1) % polygon.len()])).sum::<f64>() / 2.0
}

/// Euler characteristic `V - E + F` of a closed mesh (2 for a sphere, 0 for a torus).
fn euler(tile: &Tile) -> i64 {
    let used: HashSet<u32> = tile.triangles.iter().flatten().copied().collect();
    let f = tile.triangles.len() as i64;
    used.len() as i64 - 3 * f / 2 + f
}

/// The events within `1e-9 T` of `z`.
fn events_at(a: &Assembly, z: f64) -> Vec<&tessera_core::TopologyEvent> {
    let t = a.domain.thickness();
    a.events.iter().filter(|e| (e.z - z).abs() <= 1e-9 * t).collect()
}

#[test]
fn every_tiling_preset_at_defaults_is_a_tiling() {
    for spec in preset::presets().into_iter().filter(|s| s.tiling) {
        let (assembly, recipe) =
            run(spec.name, &Params::new()).unwrap_or_else(|e| panic!("{}: {e}", spec.name));
        assert_eq!(recipe.preset, spec.name);
        assert!(!assembly.tiles.is_empty(), "{}", spec.name);
        let rel = common::assert_tiling(&assembly);
        assert!(rel <= common::VOLUME_REL, "{}: {rel}", spec.name);
    }
}

#[test]
fn hex_quad_hex_has_hexagon_caps_and_a_quad_layer_at_mid_height() {
    for pairs in [&[][..], &[("n", 3.0), ("rows", 6.0), ("a", 2.0), ("thickness", 0.5)][..]] {
        let a = generate("hex-quad-hex", pairs);
        let n = a.tiles.len();
        assert_eq!(sides(&a, Neighbor::Bottom), vec![6; n], "{pairs:?}");
        assert_eq!(sides(&a, Neighbor::Top), vec![6; n], "{pairs:?}");
        let t = a.domain.thickness();
        let mid = events_at(&a, 0.5 * t);
        assert!(!mid.is_empty(), "{pairs:?}: no event at T/2: {:?}", a.events);
        assert_eq!(mid.len(), a.events.len(), "{pairs:?}: events off T/2: {:?}", a.events);
        assert!(mid.iter().all(|e| e.valence == 4 && e.sites.len() == 4), "{mid:?}");
        let covered: HashSet<usize> = mid.iter().flat_map(|e| e.sites.iter().copied()).collect();
        assert_eq!(covered.len(), n, "every site is at a 4-valent vertex");
        // A rectangular grid has as many Voronoi vertices as sites.
        assert_eq!(mid.len(), n);
        // Cross-sections: rectangles a x a sqrt(3)/2 at T/2, hexagons at T/4 and 3T/4.
        let cell = a.domain.width() * a.domain.height() / n as f64;
        for (i, tile) in a.tiles.iter().enumerate() {
            let quad = section(tile, 0.5 * t);
            assert_eq!(quad.len(), 4, "tile {i} at T/2: {quad:?}");
            assert!((area(&quad) - cell).abs() < 1e-9 * cell, "tile {i}: {}", area(&quad));
            for z in [0.25 * t, 0.75 * t] {
                assert_eq!(section(tile, z).len(), 6, "tile {i} at {z}");
            }
        }
    }
}

#[test]
fn pent_quad_pent_has_pentagon_caps_and_a_square_layer() {
    for pairs in [&[][..], &[("nx", 2.0), ("ny", 1.0), ("cell", 3.0)][..]] {
        let a = generate("pent-quad-pent", pairs);
        let n = a.tiles.len();
        assert_eq!(n, if pairs.is_empty() { 4 } else { 8 });
        assert_eq!(sides(&a, Neighbor::Bottom), vec![5; n], "{pairs:?}");
        assert_eq!(sides(&a, Neighbor::Top), vec![5; n], "{pairs:?}");
        let mid = events_at(&a, 0.5 * a.domain.thickness());
        assert!(mid.iter().all(|e| e.valence == 4), "{mid:?}");
        let covered: HashSet<usize> = mid.iter().flat_map(|e| e.sites.iter().copied()).collect();
        assert_eq!(covered.len(), n, "{:?}", a.events);
        common::assert_tiling(&a);
    }
}

/// docs/presets.md: the Cairo lofts change topology at `T/2` only. The Voronoi vertices at the
/// 4-fold rotation centres stay 4-valent at every height: they are no event.
#[test]
fn cairo_lofts_change_topology_at_mid_height_only() {
    for (name, pairs) in
        [("pent-quad-pent", &[][..]), ("pent-quad-pent", &[("nx", 2.0)][..]), ("p4g", &[][..])]
    {
        let a = generate(name, pairs);
        let t = a.domain.thickness();
        let off: Vec<f64> = a.events.iter().map(|e| e.z).filter(|z| (z - 0.5 * t).abs() > 1e-9 * t).collect();
        assert!(off.is_empty(), "{name} {pairs:?}: events at {off:?}");
    }
}

#[test]
fn scutoid_flips_one_edge_before_the_top() {
    for (n, rows, pull) in [(4.0, 4.0, 0.3), (5.0, 6.0, 0.2), (3.0, 4.0, 0.4), (6.0, 4.0, 0.25)] {
        let a = generate("scutoid", &[("n", n), ("rows", rows), ("pull", pull)]);
        common::assert_tiling(&a);
        let count = a.tiles.len();
        assert_eq!(sides(&a, Neighbor::Bottom), vec![6; count]);
        let top = sides(&a, Neighbor::Top);
        let mut histogram: HashMap<usize, usize> = HashMap::new();
        for &s in &top {
            *histogram.entry(s).or_default() += 1;
        }
        assert_eq!(histogram.get(&5), Some(&2), "n {n} rows {rows} pull {pull}: {top:?}");
        assert_eq!(histogram.get(&7), Some(&2), "{top:?}");
        assert_eq!(histogram.get(&6), Some(&(count - 4)), "{top:?}");
        // One T1 event, where the motion reaches (sqrt(3) - 1) a / 4.
        assert_eq!(a.events.len(), 1, "{:?}", a.events);
        let e = &a.events[0];
        assert_eq!(e.valence, 4);
        let expected = (3f64.sqrt() - 1.0) / 4.0 / pull;
        assert!((e.z - expected).abs() < 1e-9, "event at {} instead of {expected}", e.z);
        let pentagons: Vec<usize> = (0..count).filter(|&i| top[i] == 5).collect();
        let heptagons: Vec<usize> = (0..count).filter(|&i| top[i] == 7).collect();
        let (n, i, j) = (n as usize, pentagons[0], pentagons[1]);
        assert!(j == i + 1 && i / n == j / n, "i, j are neighbours in a row: {pentagons:?}");
        let mut sites = [pentagons, heptagons].concat();
        sites.sort_unstable();
        assert_eq!(e.sites, sites, "the event joins the flipped pair and the new pair");
    }
}

#[test]
fn p4_repeats_in_z_and_keeps_its_symmetry() {
    for pairs in [&[][..], &[("x", 0.15), ("y", 0.3), ("x2", 0.35), ("y2", 0.1), ("cells", 2.0)][..]] {
        let a = generate("p4", pairs);
        common::assert_tiling(&a);
        let t = a.domain.thickness();
        let share = a.domain.volume() / a.tiles.len() as f64;
        for (k, tile) in a.tiles.iter().enumerate() {
            // The top cross-section is the bottom one: the domain repeats in z.
            let (bottom, top) = (section(tile, 0.0), section(tile, t));
            assert_eq!(bottom.len(), top.len(), "tile {k}");
            assert!(bottom.iter().zip(&top).all(|(p, q)| (*p - *q).length() < 1e-9), "tile {k}");
            // All tiles are images of one another under the group and the lattice.
            assert!((tile.volume() - share).abs() < 1e-9 * share, "{pairs:?} tile {k}: {}", tile.volume());
        }
    }
}

#[test]
fn p4g_is_cairo_at_the_ends_and_square_at_mid_height() {
    for pairs in [&[][..], &[("fold", 1.0)][..], &[("nx", 2.0), ("ny", 2.0), ("cell", 2.0)][..]] {
        let a = generate("p4g", pairs);
        common::assert_tiling(&a);
        let n = a.tiles.len();
        assert_eq!(sides(&a, Neighbor::Bottom), vec![5; n], "{pairs:?}");
        assert_eq!(sides(&a, Neighbor::Top), vec![5; n], "{pairs:?}");
        // At mid-height the sites are the square grid: every cross-section is a square a quarter
        // of the cell.
        let t = a.domain.thickness();
        let cell = a.domain.volume() / t / n as f64;
        for (i, tile) in a.tiles.iter().enumerate() {
            let square = section(tile, 0.5 * t);
            assert_eq!(square.len(), 4, "{pairs:?} tile {i}: {square:?}");
            assert!((area(&square) - cell).abs() < 1e-9 * cell, "{pairs:?} tile {i}: {}", area(&square));
        }
    }
}

#[test]
fn hermite_stays_a_tiling_across_its_parameters() {
    for pairs in [
        &[][..],
        &[("amplitude", 0.25)][..],
        &[("amplitude", 0.6), ("control", 5.0)][..],
        &[("amplitude", 0.1), ("control", 4.0), ("n", 3.0), ("rows", 2.0)][..],
        &[("amplitude", 0.0)][..],
    ] {
        let a = generate("hermite", pairs);
        common::assert_tiling(&a);
        let n = a.tiles.len();
        assert_eq!(sides(&a, Neighbor::Bottom), vec![6; n], "{pairs:?}");
        assert_eq!(sides(&a, Neighbor::Top), vec![6; n], "{pairs:?}");
    }
    // Above a quarter spacing the rows pass the quad layer on the way out and back.
    let a = generate("hermite", &[]);
    let heights: HashSet<u64> = a.events.iter().map(|e| e.z.to_bits()).collect();
    assert_eq!(heights.len(), 2, "{:?}", a.events);
    assert!(a.events.iter().all(|e| e.valence == 4));
}

#[test]
fn graded_shift_runs_linearly_across_the_rows() {
    let pairs = [("rows", 8.0), ("shift_min", 0.0), ("shift_max", 0.5), ("n", 3.0)];
    let a = generate("graded", &pairs);
    common::assert_tiling(&a);
    let recipe = preset::resolve("graded", &params(&pairs)).expect("valid");
    let input = preset::site_input(&recipe).expect("valid");
    let t = input.domain.thickness();
    for (s, c) in input.curves.iter().enumerate() {
        let row = s / 3;
        let moved = (c.eval(t, t) - c.eval(0.0, t)).x.abs();
        assert!((moved - 0.5 * row as f64 / 7.0).abs() < 1e-12, "row {row}: {moved}");
    }
    // Row 0 does not move at all: its tiles' interfaces with each other are vertical planes.
    let n = a.tiles.len();
    assert_eq!(sides(&a, Neighbor::Bottom), vec![6; n]);
}

#[test]
fn grouped_merges_row_neighbours_into_one_solid() {
    for pairs in [&[][..], &[("n", 2.0), ("rows", 2.0)][..], &[("n", 6.0), ("rows", 4.0), ("a", 0.5)][..]] {
        let grouped = generate("grouped", pairs);
        let base = generate("hex-quad-hex", pairs);
        assert_eq!(grouped.tiles.len() * 2, base.tiles.len(), "{pairs:?}");
        common::assert_tiling(&grouped);
        for (g, tile) in grouped.tiles.iter().enumerate() {
            let (a, b) = (&base.tiles[2 * g], &base.tiles[2 * g + 1]);
            let expected = a.volume() + b.volume();
            assert!((tile.volume() - expected).abs() < 1e-12 * expected, "group {g}");
            // The shared interface is gone: fewer faces than the two tiles together.
            assert!(tile.triangles.len() < a.triangles.len() + b.triangles.len());
            assert!(tile
                .neighbors
                .iter()
                .all(|nb| !matches!(nb, Neighbor::Tile { id, offset: [0, 0, 0] } if *id == g)));
            assert_eq!(euler(tile), 2, "group {g} is a ball");
        }
    }
}

#[test]
fn merge_tiles_rejects_bad_groups() {
    let a = generate("hex-quad-hex", &[]);
    let all: Vec<Vec<usize>> = (0..a.tiles.len()).map(|i| vec![i]).collect();
    let same = tessera_core::tiles::ops::merge_tiles(&a, &all).expect("singletons");
    assert_eq!(same.tiles.len(), a.tiles.len());
    common::assert_tiling(&same);
    let mut missing = all.clone();
    missing.pop();
    let mut twice = all.clone();
    twice.push(vec![0]);
    // Tiles 0 and 2 of a row of four never touch.
    let apart: Vec<Vec<usize>> = [vec![0, 2]]
        .into_iter()
        .chain((0..a.tiles.len()).filter(|&i| i != 0 && i != 2).map(|i| vec![i]))
        .collect();
    for (groups, text) in [
        (missing, "in no group"),
        (twice, "group"),
        (vec![vec![]], "empty"),
        (vec![vec![99]], "does not exist"),
    ] {
        match tessera_core::tiles::ops::merge_tiles(&a, &groups) {
            Err(Error::Input(m)) => assert!(m.contains(text), "{m}"),
            other => panic!("expected an input error, got {:?}", other.map(|a| a.tiles.len())),
        }
    }
    match tessera_core::tiles::ops::merge_tiles(&a, &apart) {
        Err(Error::Input(m)) => assert!(m.contains("does not touch"), "{m}"),
        other => panic!("expected an input error, got {:?}", other.map(|a| a.tiles.len())),
    }
}

#[test]
fn metamaterial_walls_are_tubes_around_the_holes() {
    for pairs in [&[][..], &[("base", 1.0), ("nx", 2.0), ("ny", 1.0), ("wall", 0.05)][..]] {
        let (walls, recipe) = run("metamaterial", &params(pairs)).expect("walls");
        let input = preset::site_input(&recipe).expect("valid");
        let tiles =
            loft::build(input.domain, &input.curves, &input.options, Control::default()).expect("base");
        let wall = recipe.params["wall"];
        let holes: f64 =
            tiles.tiles.iter().map(|t| clearance::shrink_sides(t, wall).expect("hole").volume()).sum();
        let sum: f64 = walls.tiles.iter().map(Tile::volume).sum();
        let expected = walls.domain.volume() - holes;
        assert!((sum - expected).abs() <= 1e-9 * walls.domain.volume(), "{sum} vs {expected}");
        assert!(holes > 0.0 && sum > 0.0);
        for (i, piece) in walls.tiles.iter().enumerate() {
            let c = piece.check();
            assert!(c.closed && c.manifold && c.outward, "wall {i}: {c:?}");
            assert_eq!(c.components, 1, "wall {i}");
            assert_eq!(euler(piece), 0, "wall {i} is a tube (genus 1)");
            // Every hole vertex is inside the tile's polygon by about wall / 2 or more: at every
            // height the piece spans [z = 0, z = T].
            let (lo, hi) = piece.bounds();
            assert!(lo.z == 0.0 && hi.z == walls.domain.thickness());
        }
        common::assert_interfaces_mirror(&Assembly {
            tiles: walls
                .tiles
                .iter()
                .enumerate()
                .map(|(i, t)| {
                    // Keep the outer faces: the inner ones face the tile itself.
                    let keep: Vec<usize> = (0..t.triangles.len())
                        .filter(|&f| !matches!(t.neighbors[f], Neighbor::Tile { id, offset: [0, 0, 0] } if id == i))
                        .collect();
                    Tile {
                        vertices: t.vertices.clone(),
                        triangles: keep.iter().map(|&f| t.triangles[f]).collect(),
                        neighbors: keep.iter().map(|&f| t.neighbors[f]).collect(),
                    }
                })
                .collect(),
            ..walls.clone()
        });
    }
    // Congruent tiles give congruent wall pieces (one prototype per shape for instancing).
    let walls = generate("metamaterial", &[("nx", 4.0), ("ny", 4.0)]);
    let base = generate("hex-quad-hex", &[]);
    assert_eq!(walls.shape_classes().classes.len(), base.shape_classes().classes.len());
    let spec = preset::presets().into_iter().find(|s| s.name == "metamaterial").expect("listed");
    assert!(!spec.tiling);
}

#[test]
fn metamaterial_wall_too_thick_is_a_parameter_error() {
    match run("metamaterial", &params(&[("wall", 2.0)])) {
        Err(Error::Parameter { preset, key, reason }) => {
            assert_eq!((preset.as_str(), key.as_str()), ("metamaterial", "wall"));
            assert!(reason.contains("too large"), "{reason}");
        }
        other => panic!("expected a parameter error, got {:?}", other.map(|r| r.1)),
    }
}

/// A preset, its parameters, the parameter the error must name and a phrase of its reason.
type BadCase = (&'static str, &'static [(&'static str, f64)], &'static str, &'static str);

#[test]
fn bad_parameters_are_named() {
    let cases: [BadCase; 9] = [
        ("hex-quad-hex", &[("m", 3.0)], "m", "unknown parameter"),
        ("hex-quad-hex", &[("n", 2.5)], "n", "whole number"),
        ("hex-quad-hex", &[("n", 1000.0)], "n", "out of range"),
        ("hex-quad-hex", &[("rows", 5.0)], "rows", "even"),
        ("hex-quad-hex", &[("a", f64::NAN)], "a", "not a finite number"),
        ("hex-quad-hex", &[("tolerance", 0.0)], "tolerance", "out of range"),
        ("grouped", &[("n", 3.0)], "n", "even"),
        ("metamaterial", &[("base", 2.0)], "base", "out of range"),
        ("metamaterial", &[("nx", 1.0)], "nx", "at least 2"),
    ];
    for (name, pairs, key, text) in cases {
        match run(name, &params(pairs)) {
            Err(Error::Parameter { preset, key: k, reason }) => {
                assert_eq!(preset, name);
                assert_eq!(k, key);
                assert!(reason.contains(text), "{name} {pairs:?}: {reason}");
            }
            other => panic!("{name} {pairs:?}: expected a parameter error, got {:?}", other.map(|r| r.1)),
        }
    }
}

#[test]
fn unknown_preset_lists_the_known_ones() {
    match preset::resolve("hex-hex", &Params::new()) {
        Err(Error::UnknownPreset { name, known }) => {
            assert_eq!(name, "hex-hex");
            for spec in preset::presets() {
                assert!(known.contains(spec.name), "{known}");
            }
        }
        other => panic!("expected an unknown preset, got {other:?}"),
    }
    assert!(matches!(run("", &Params::new()), Err(Error::UnknownPreset { .. })));
}

#[test]
fn recipes_resolve_every_parameter_and_reproduce_the_assembly() {
    for spec in preset::presets() {
        let recipe = preset::resolve(spec.name, &Params::new()).expect("defaults");
        let keys: Vec<&str> = recipe.params.keys().map(String::as_str).collect();
        let mut expected: Vec<&str> = spec.params.iter().map(|p| p.key).collect();
        expected.sort_unstable();
        assert_eq!(keys, expected);
        let json = serde_json::to_string(&recipe).expect("serialise");
        let back: preset::Recipe = serde_json::from_str(&json).expect("deserialise");
        assert_eq!(back, recipe);
        assert_eq!(preset::resolve(spec.name, &recipe.params).expect("resolved again"), recipe);
    }
    let a = run("pent-quad-pent", &params(&[("nx", 2.0)])).expect("valid");
    let b = run("pent-quad-pent", &a.1.params).expect("valid");
    assert_eq!(a.0, b.0, "same recipe, same assembly");
}

/// A parallel step over tiles that fails names the same tile whatever the threads and the
/// timing: the first failing tile in order, not the first to fail in time.
#[test]
fn a_failing_tile_is_named_the_same_on_every_run() {
    let messages: HashSet<String> = (0..12)
        .map(|k| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(1 + k % 2).build().expect("pool");
            let err = pool
                .install(|| {
                    preset::generate("metamaterial", &params(&[("tolerance", 1e-4)]), Control::default())
                })
                .err();
            format!("{err:?}")
        })
        .collect();
    assert_eq!(messages.len(), 1, "{messages:?}");
    let only = messages.iter().next().expect("one");
    assert!(only.contains("tile 0:"), "{only}");
    // Shrinking for printing names one tile too.
    let a = generate("hex-quad-hex", &[]);
    let gaps: HashSet<String> =
        (0..6).map(|_| format!("{:?}", clearance::shrink_assembly(&a, 0.9).err())).collect();
    assert_eq!(gaps.len(), 1, "{gaps:?}");
    assert!(gaps.iter().all(|g| g.starts_with("Some")), "{gaps:?}: the gap fits");
}
