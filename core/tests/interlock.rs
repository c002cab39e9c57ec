//! Interlocking analysis (issue 7): known cases (prisms slide, the flat Abeille vault with a
//! fixed frame locks, a prism between fixed neighbours pulls out along its axis), the named
//! errors, and every preset at small size: each witness is a real admissible motion and the
//! single-block tests agree with the verdict.

use glam::DVec3;
use tessera_core::analysis::interlock::{self, Analysis, Fixed, Options, WitnessKind};
use tessera_core::job::Control;
use tessera_core::preset::{self, Params};
use tessera_core::{Assembly, Domain, Error, Neighbor, Tile};

/// A tile from convex faces (vertex loops, any orientation), each tagged; faces are turned
/// outward (away from `centre`) and fanned from their centroid.
fn tile_from_faces(faces: &[(Vec<DVec3>, Neighbor)], centre: DVec3) -> Tile {
    let mut tile = Tile::default();
    let index = |tile: &mut Tile, p: DVec3| -> u32 {
        if let Some(i) = tile.vertices.iter().position(|v| (*v - p).length() < 1e-12) {
            return i as u32;
        }
        tile.vertices.push(p);
        (tile.vertices.len() - 1) as u32
    };
    for (loop_, neighbor) in faces {
        let mid = loop_.iter().copied().sum::<DVec3>() / loop_.len() as f64;
        let normal: DVec3 =
            (0..loop_.len()).map(|k| (loop_[k] - mid).cross(loop_[(k + 1) % loop_.len()] - mid)).sum();
        let mut ring: Vec<DVec3> = loop_.clone();
        if normal.dot(mid - centre) < 0.0 {
            ring.reverse();
        }
        let c = index(&mut tile, mid);
        for k in 0..ring.len() {
            let a = index(&mut tile, ring[k]);
            let b = index(&mut tile, ring[(k + 1) % ring.len()]);
            tile.triangles.push([c, a, b]);
            tile.neighbors.push(*neighbor);
        }
    }
    tile
}

/// A unit-square prism sheared by `shear` in x per unit of height (`shear = 0`: the unit
/// cube), neighbouring itself in every lattice direction: the cell of a grid of prisms.
fn prism(shear: f64) -> Tile {
    let p = |x: f64, y: f64, z: f64| DVec3::new(x + shear * z, y, z);
    let nb = |dx, dy| Neighbor::Tile { id: 0, offset: [dx, dy, 0] };
    let faces = vec![
        (vec![p(0., 0., 0.), p(0., 1., 0.), p(0., 1., 1.), p(0., 0., 1.)], nb(-1, 0)),
        (vec![p(1., 0., 0.), p(1., 1., 0.), p(1., 1., 1.), p(1., 0., 1.)], nb(1, 0)),
        (vec![p(0., 0., 0.), p(1., 0., 0.), p(1., 0., 1.), p(0., 0., 1.)], nb(0, -1)),
        (vec![p(0., 1., 0.), p(1., 1., 0.), p(1., 1., 1.), p(0., 1., 1.)], nb(0, 1)),
        (vec![p(0., 0., 0.), p(1., 0., 0.), p(1., 1., 0.), p(0., 1., 0.)], Neighbor::Bottom),
        (vec![p(0., 0., 1.), p(1., 0., 1.), p(1., 1., 1.), p(0., 1., 1.)], Neighbor::Top),
    ];
    tile_from_faces(&faces, p(0.5, 0.5, 0.5))
}

fn prism_grid(shear: f64, n: usize) -> Assembly {
    let mut assembly = Assembly {
        domain: Domain::new(1.0, 1.0, 1.0).expect("unit domain"),
        tiles: vec![prism(shear)],
        grid: [1, 1],
        events: Vec::new(),
        layers: vec![0.0, 1.0],
    };
    assembly.set_grid(n, n).expect("small grid");
    assembly
}

/// The flat vault of truncated tetrahedra (Abeille 1699; Dyskin et al. 2001): `n x n` blocks
/// of pitch 1 in one domain, alternately turned by 90°. Each block is the tetrahedron with
/// edges `(±1, 0, 1)` and `(0, ±1, -1)` cut at `z = ±1/2`: top rectangle `±3/4 x ±1/4`,
/// bottom `±1/4 x ±3/4` (swapped on odd cells), unit square at `z = 0`. Neighbouring side
/// faces are coplanar; their common hexagon is the contact (tagged with the neighbour), the
/// two triangles beside it are free surface, and so are the faces on the vault's outline.
fn abeille_vault(n: usize) -> Assembly {
    let (long, short, half) = (0.75, 0.25, 0.5);
    let id = |i: usize, j: usize| j * n + i;
    let mut tiles = Vec::new();
    for j in 0..n {
        for i in 0..n {
            let c = DVec3::new(i as f64, j as f64, 0.0);
            let odd = (i + j) % 2 == 1;
            // Half extents (x, y) of the top and bottom rectangles.
            let (top, bottom) =
                if odd { ((short, long), (long, short)) } else { ((long, short), (short, long)) };
            let at = |x: f64, y: f64, z: f64| c + DVec3::new(x, y, z);
            let mut faces: Vec<(Vec<DVec3>, Neighbor)> = Vec::new();
            // Caps: corners plus the contact corners on their long edges (no T-junctions).
            for (ext, z, tag) in [(top, half, Neighbor::Top), (bottom, -half, Neighbor::Bottom)] {
                let (ex, ey) = ext;
                let mut ring = Vec::new();
                for (x, y) in [(-ex, -ey), (ex, -ey), (ex, ey), (-ex, ey)] {
                    ring.push((x, y));
                }
                let mut full = Vec::new();
                for k in 0..4 {
                    let (a, b) = (ring[k], ring[(k + 1) % 4]);
                    full.push(at(a.0, a.1, z));
                    let length = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
                    if (length - 2.0 * long).abs() < 1e-12 {
                        let t = (long - short) / (2.0 * long);
                        full.push(at(a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1), z));
                        full.push(at(b.0 - t * (b.0 - a.0), b.1 - t * (b.1 - a.1), z));
                    }
                }
                faces.push((full, tag));
            }
            // Side faces, by outward axis direction.
            for (axis, sign, ni, nj) in [
                (0usize, 1.0, i as i64 + 1, j as i64),
                (0, -1.0, i as i64 - 1, j as i64),
                (1, 1.0, i as i64, j as i64 + 1),
                (1, -1.0, i as i64, j as i64 - 1),
            ] {
                // Point on the face at height z, at parameter u (-1..1) along it.
                let ext = |z: f64| {
                    let l = (z + 1.0) / 2.0; // λ: 1/4 at the bottom, 3/4 at the top
                    if odd != (axis == 0) {
                        // (half extent across the face, along it): long along at the bottom
                        (l, 1.0 - l)
                    } else {
                        (1.0 - l, l)
                    }
                };
                let point = |z: f64, u: f64| {
                    let (across, along) = ext(z);
                    if axis == 0 {
                        at(sign * across, u * along, z)
                    } else {
                        at(u * along, sign * across, z)
                    }
                };
                let along = |z: f64| ext(z).1;
                let inside = (0..n as i64).contains(&ni) && (0..n as i64).contains(&nj);
                let contact = if inside {
                    Neighbor::Tile { id: id(ni as usize, nj as usize), offset: [0, 0, 0] }
                } else {
                    Neighbor::Top
                };
                // Contact hexagon: half width 1/4 at z = ±1/2, 1/2 at z = 0.
                let hexagon = vec![
                    point(-half, -short / along(-half)),
                    point(-half, short / along(-half)),
                    point(0.0, 1.0),
                    point(half, short / along(half)),
                    point(half, -short / along(half)),
                    point(0.0, -1.0),
                ];
                faces.push((hexagon, contact));
                let (zl, tag) = if along(half) > along(-half) {
                    (half, Neighbor::Top)
                } else {
                    (-half, Neighbor::Bottom)
                };
                for u in [-1.0, 1.0] {
                    let wing = vec![point(0.0, u), point(zl, u), point(zl, u * short / along(zl))];
                    faces.push((wing, tag));
                }
            }
            tiles.push(tile_from_faces(&faces, c));
        }
    }
    Assembly {
        domain: Domain::new(n as f64, n as f64, 1.0).expect("vault domain"),
        tiles,
        grid: [1, 1],
        events: Vec::new(),
        layers: vec![-0.5, 0.5],
    }
}

fn frame(n: usize) -> Vec<String> {
    let mut names = Vec::new();
    for j in 0..n {
        for i in 0..n {
            if i == 0 || j == 0 || i + 1 == n || j + 1 == n {
                names.push(format!("tile_{}", j * n + i));
            }
        }
    }
    names
}

fn analyse(assembly: &Assembly, fixed: Fixed) -> tessera_core::Result<Analysis> {
    interlock::analyse(assembly, &Options { fixed, single: true }, Control::default())
}

/// The properties every analysis must have, whatever the verdict: a witness is a non-zero
/// motion of free tiles only that penetrates nowhere (and, for an opening witness, opens some
/// contact); a tile that moves alone makes the assembly mobile.
fn check_consistent(analysis: &Analysis, what: &str) {
    assert_eq!(analysis.interlocked, analysis.witness.is_none(), "{what}");
    if let Some(w) = &analysis.witness {
        assert!(!w.moving.is_empty(), "{what}: witness moves nothing");
        assert!(w.penetration < 1e-6, "{what}: witness penetrates by {}", w.penetration);
        for m in &w.moving {
            assert!(analysis.free.contains(&m.tile), "{what}: fixed tile {} moves", m.tile);
        }
        match w.kind {
            WitnessKind::Opening => assert!(!w.opening.is_empty(), "{what}: opening witness opens nothing"),
            WitnessKind::Sliding => assert!(analysis.sliding_modes >= 1, "{what}"),
        }
    } else {
        assert_eq!(analysis.sliding_modes, 0, "{what}");
        assert_eq!(analysis.max_opening, 0.0, "{what}");
    }
    for single in &analysis.single {
        if single.is_free() {
            assert!(!analysis.interlocked, "{what}: {} moves alone but the assembly is locked", single.tile);
        }
    }
}

#[test]
fn a_grid_of_cubes_slides_out_of_plane() {
    let assembly = prism_grid(0.0, 5);
    let analysis = analyse(&assembly, Fixed::Ring).expect("cube grid");
    check_consistent(&analysis, "cubes 5x5");
    assert!(!analysis.interlocked);
    assert_eq!((analysis.fixed.len(), analysis.free.len()), (16, 9));
    let witness = analysis.witness.as_ref().expect("not interlocked");
    assert_eq!(witness.kind, WitnessKind::Sliding);
    assert_eq!(analysis.max_opening, 0.0, "cubes between fixed neighbours cannot open a contact");
    // Every interior cube slides in z on its own: nine independent modes.
    assert_eq!(analysis.sliding_modes, 9);
    for m in &witness.moving {
        let v = m.twist.velocity;
        assert!(v.x.abs() < 1e-6 && v.y.abs() < 1e-6 && m.twist.angular.length() < 1e-6, "{m:?}");
    }
    for single in &analysis.single {
        assert_eq!(single.sliding.len(), 1, "{}: {:?}", single.tile, single.sliding);
        let t = single.sliding[0];
        assert!((t.velocity.normalize().dot(DVec3::Z).abs() - 1.0).abs() < 1e-9, "{t:?}");
        assert!(single.opening.is_none(), "{}", single.tile);
    }
}

#[test]
fn a_sheared_prism_between_fixed_neighbours_pulls_out_along_its_axis() {
    let shear = 0.4;
    let assembly = prism_grid(shear, 3);
    let analysis = analyse(&assembly, Fixed::Ring).expect("prism grid");
    check_consistent(&analysis, "prisms 3x3");
    assert!(!analysis.interlocked);
    assert_eq!(analysis.free, vec!["tile_0_1_1".to_string()]);
    let axis = DVec3::new(shear, 0.0, 1.0).normalize();
    let single = &analysis.single[0];
    assert_eq!(single.sliding.len(), 1, "{:?}", single.sliding);
    let t = single.sliding[0];
    assert!(t.angular.length() < 1e-9, "{t:?}");
    assert!((t.velocity.normalize().dot(axis).abs() - 1.0).abs() < 1e-9, "{t:?} is not along {axis}");
    let witness = analysis.witness.as_ref().expect("not interlocked");
    let v = witness.moving[0].twist.velocity;
    assert!((v.normalize().dot(axis).abs() - 1.0).abs() < 1e-9, "{v}");
}

#[test]
fn the_vault_fixture_is_closed_and_its_contacts_mirror() {
    let vault = abeille_vault(4);
    for (i, tile) in vault.tiles.iter().enumerate() {
        let check = tile.check();
        assert!(check.closed && check.manifold && check.outward, "block {i}: {check:?}");
        // Truncated tetrahedron: volume of the frustum-like block between z = ±1/2.
        assert!(check.volume > 0.5 && check.volume < 1.0, "block {i}: {}", check.volume);
    }
    let area = |tile: &Tile, other: usize| -> f64 {
        tile.triangles
            .iter()
            .zip(&tile.neighbors)
            .filter(|(_, nb)| matches!(nb, Neighbor::Tile { id, .. } if *id == other))
            .map(|(t, _)| {
                let [a, b, c] = t.map(|k| tile.vertices[k as usize]);
                0.5 * (b - a).cross(c - a).length()
            })
            .sum()
    };
    for (i, tile) in vault.tiles.iter().enumerate() {
        for nb in &tile.neighbors {
            if let Neighbor::Tile { id, .. } = *nb {
                assert!((area(tile, id) - area(&vault.tiles[id], i)).abs() < 1e-12);
            }
        }
    }
}

#[test]
fn the_flat_abeille_vault_with_a_fixed_frame_is_interlocked() {
    // The classic keystone case: one block in a fixed frame of eight.
    let vault = abeille_vault(3);
    let analysis = analyse(&vault, Fixed::List(frame(3))).expect("vault");
    check_consistent(&analysis, "vault 3x3");
    assert!(analysis.interlocked, "{}", analysis.summary());
    assert_eq!(analysis.free, vec!["tile_4".to_string()]);
    assert!(analysis.sliding_margin > 1e-3, "{}", analysis.sliding_margin);
    assert!(analysis.single.iter().all(|t| !t.is_free()));
}

#[test]
fn a_larger_vault_has_a_translational_mechanism_though_every_block_is_locked_alone() {
    // 5x5 with its frame fixed: 9 free blocks (27 translations) meet in 24 planar contacts,
    // each of which constrains translations by one equation, so at least 3 independent
    // translations keep every contact plane sliding on itself: a finite mechanism, while
    // each block alone (neighbours held) is locked. This is the collective mobility that
    // single-block tests miss (Wang et al. 2019), and matches the thesis's finding that the
    // flat vault lacks structural stability (4.3).
    let vault = abeille_vault(5);
    let analysis = analyse(&vault, Fixed::List(frame(5))).expect("vault");
    check_consistent(&analysis, "vault 5x5");
    assert!(!analysis.interlocked);
    assert!(analysis.single.iter().all(|t| !t.is_free()), "every block alone is locked");
    assert!(analysis.sliding_modes >= 3, "{}", analysis.summary());
    let witness = analysis.witness.as_ref().expect("mobile");
    assert_eq!(witness.kind, WitnessKind::Sliding);
}

#[test]
fn the_vault_without_its_frame_comes_apart() {
    let vault = abeille_vault(4);
    let analysis = analyse(&vault, Fixed::List(vec!["tile_0".into()])).expect("vault");
    check_consistent(&analysis, "vault held at one corner");
    assert!(!analysis.interlocked);
    assert_eq!(analysis.witness.as_ref().map(|w| w.kind), Some(WitnessKind::Opening));
}

#[test]
fn the_analysis_is_deterministic() {
    let vault = abeille_vault(4);
    let a = analyse(&vault, Fixed::List(vec!["tile_0".into()])).expect("vault");
    let b = analyse(&vault, Fixed::List(vec!["tile_0".into()])).expect("vault");
    assert_eq!(a.to_json(), b.to_json());
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().expect("pool");
    let c = pool.install(|| analyse(&vault, Fixed::List(vec!["tile_0".into()])).expect("vault"));
    assert_eq!(a.to_json(), c.to_json());
}

#[test]
fn bad_input_gets_named_errors() {
    let one = prism_grid(0.0, 1);
    // A 1x1 grid: the ring is every cell, nothing is free.
    assert!(matches!(analyse(&one, Fixed::Ring), Err(Error::NoFreeTile(_))));
    // ... and the message says what to do.
    let message = analyse(&one, Fixed::Ring).expect_err("all ring").to_string();
    assert!(message.contains("repeat the domain 3 x 3"), "{message}");
    let grid = prism_grid(0.0, 3);
    assert!(matches!(analyse(&grid, Fixed::List(Vec::new())), Err(Error::NoFixedTile(_))));
    // The whole outline of a 3x3 grid is the ring: the centre stays free.
    assert!(analyse(&grid, Fixed::Boundary).is_ok());
    match analyse(&grid, Fixed::List(vec!["tile_0_9_9".into()])) {
        Err(Error::UnknownTile { name, example, count }) => {
            assert_eq!((name.as_str(), example.as_str(), count), ("tile_0_9_9", "tile_0_0_0", 9));
        }
        other => panic!("expected UnknownTile, got {other:?}"),
    }
    // A tile with caps only touches nothing.
    let mut loose = prism_grid(0.0, 3);
    loose.tiles[0].neighbors.iter_mut().for_each(|nb| *nb = Neighbor::Top);
    match analyse(&loose, Fixed::Ring) {
        Err(Error::NoContact { tile }) => assert_eq!(tile, "tile_0_0_0"),
        other => panic!("expected NoContact, got {other:?}"),
    }
    let empty = Assembly { tiles: Vec::new(), ..prism_grid(0.0, 1) };
    assert!(matches!(analyse(&empty, Fixed::Ring), Err(Error::NoTiles)));
    let message = analyse(&grid, Fixed::List(vec!["nope".into()])).expect_err("unknown").to_string();
    assert!(message.contains("'nope'"), "{message}");
}

#[test]
fn cancellation_stops_the_analysis() {
    let cancel = std::sync::atomic::AtomicBool::new(true);
    let control = Control { cancel: Some(&cancel), progress: None };
    let result = interlock::analyse(&prism_grid(0.0, 3), &Options::default(), control);
    assert!(matches!(result, Err(Error::Cancelled)));
}

/// Small parameters for a preset, so that every preset (the GAT presets too, once merged)
/// runs here in seconds: the smallest counts its parameters allow.
fn small(spec: &preset::PresetSpec) -> Params {
    spec.params
        .iter()
        .filter(|p| p.integer && matches!(p.key, "n" | "rows" | "nx" | "ny" | "cells"))
        .map(|p| (p.key.to_string(), p.min.max(2.0_f64.min(p.default))))
        .collect()
}

#[test]
fn every_tiling_preset_gives_a_consistent_verdict_at_3x3() {
    for spec in preset::presets().iter().filter(|p| p.tiling) {
        let params = small(spec);
        let (mut assembly, _) = match preset::generate(spec.name, &params, Control::default()) {
            Ok(built) => built,
            // A preset whose small parameters break one of its rules is tried at its defaults.
            Err(Error::Parameter { .. }) => preset::generate(spec.name, &Params::new(), Control::default())
                .unwrap_or_else(|e| panic!("{}: {e}", spec.name)),
            Err(e) => panic!("{} {params:?}: {e}", spec.name),
        };
        assembly.set_grid(3, 3).expect("3x3");
        let analysis = analyse(&assembly, Fixed::Ring).unwrap_or_else(|e| panic!("{}: {e}", spec.name));
        check_consistent(&analysis, spec.name);
        eprintln!("{}: {}", spec.name, analysis.summary().replace('\n', "; "));
    }
}

#[test]
fn loft_presets_hex_and_pent_are_analysed_with_both_frames() {
    for name in ["hex-quad-hex", "pent-quad-pent"] {
        let (mut assembly, _) = preset::generate(name, &Params::new(), Control::default()).expect(name);
        assembly.set_grid(3, 3).expect("3x3");
        for fixed in [Fixed::Ring, Fixed::Boundary] {
            let analysis = analyse(&assembly, fixed.clone()).unwrap_or_else(|e| panic!("{name}: {e}"));
            check_consistent(&analysis, name);
            assert!(analysis.contacts > 0 && !analysis.free.is_empty());
        }
    }
}

/// The hex-quad-hex lattice with every row's control line tilted the same way (no row
/// alternation): each tile is a sheared hexagonal prism, every interface is planar and
/// contains the common line direction.
fn sheared_hexagonal_prisms(n: usize, rows: usize, shift: f64) -> Assembly {
    use glam::DVec2;
    use tessera_core::input::ControlCurve;
    use tessera_core::loft::{self, LoftOptions};
    let h = 3f64.sqrt() / 2.0;
    let domain = Domain::new(n as f64, rows as f64 * h, 1.0).expect("domain");
    let mut curves = Vec::new();
    for r in 0..rows {
        for i in 0..n {
            let x0 = i as f64 + if r % 2 == 0 { 0.0 } else { 0.5 };
            let y = r as f64 * h;
            curves.push(ControlCurve::line(DVec2::new(x0, y), DVec2::new(x0 + shift, y), 1.0));
        }
    }
    loft::build(domain, &curves, &LoftOptions::default(), Control::default()).expect("loft")
}

#[test]
fn a_loft_of_parallel_control_lines_slides_along_them() {
    let shift = 0.5;
    let mut assembly = sheared_hexagonal_prisms(2, 2, shift);
    assembly.set_grid(3, 3).expect("3x3");
    let analysis = analyse(&assembly, Fixed::Ring).expect("prisms");
    check_consistent(&analysis, "sheared hexagonal prisms");
    assert!(!analysis.interlocked);
    let axis = DVec3::new(shift, 0.0, 1.0).normalize();
    let witness = analysis.witness.as_ref().expect("mobile");
    assert_eq!(witness.kind, WitnessKind::Sliding);
    for single in &analysis.single {
        assert_eq!(single.sliding.len(), 1, "{}: {:?}", single.tile, single.sliding);
        let t = single.sliding[0];
        assert!(t.angular.length() < 1e-6, "{t:?}");
        assert!((t.velocity.normalize().dot(axis).abs() - 1.0).abs() < 1e-6, "{t:?} is not along {axis}");
    }
}

/// The `abeille-flat` preset (the generator's vault, not the fixture above).
fn abeille_preset(n: usize) -> Assembly {
    let params: Params = [("n".to_string(), n as f64)].into_iter().collect();
    preset::generate("abeille-flat", &params, Control::default()).expect("abeille-flat").0
}

#[test]
fn the_abeille_flat_preset_with_its_frame_fixed_locks_as_the_keystone() {
    let vault = abeille_preset(3);
    let analysis = analyse(&vault, Fixed::List(frame(3))).expect("vault");
    check_consistent(&analysis, "abeille-flat n=3");
    assert!(analysis.interlocked, "{}", analysis.summary());
    assert_eq!(analysis.free, vec!["tile_4".to_string()]);
}

#[test]
fn a_free_cluster_touching_no_fixed_tile_is_a_sliding_verdict_not_an_error() {
    // A 3x3 grid of separate vaults with the ring of cells fixed: the middle vault touches
    // nothing fixed and can move as a whole; its LP normal equations are singular.
    let mut vaults = abeille_preset(3);
    vaults.set_grid(3, 3).expect("grid");
    let analysis = analyse(&vaults, Fixed::Ring).expect("a verdict");
    check_consistent(&analysis, "separate vaults");
    assert!(!analysis.interlocked);
    assert!(analysis.sliding_modes >= 6, "the middle vault moves rigidly: {}", analysis.sliding_modes);
}

/// Found by the `interlock_blocks` fuzz target (crash-f778ab08): two free bars stacked in a
/// frame of fixed boxes made the sparse normal matrix singular near the optimum ("refactorising:
/// Matrix factorization produced a zero pivot"). The top bar lifts off: not interlocked, with
/// an admissible witness.
#[test]
fn stacked_bars_in_a_box_frame_get_a_verdict_not_a_factorisation_failure() {
    use tessera_core::analysis::blocks::{Blocks, MeshBlock};
    let boxes = [
        ("b0", [0.0, 1.0, 2.0], [1.0, 3.0, 3.0], true),
        ("b1", [0.0, 0.0, 1.0], [1.0, 2.0, 2.0], true),
        ("b2", [1.0, 1.0, 1.0], [3.0, 2.0, 2.0], false),
        ("b3", [2.0, 1.0, 0.0], [3.0, 2.0, 1.0], true),
        ("b4", [1.0, 0.0, 1.0], [2.0, 1.0, 3.0], true),
        ("b6", [0.0, 1.0, 0.0], [2.0, 2.0, 1.0], true),
        ("b7", [1.0, 1.0, 2.0], [3.0, 2.0, 3.0], false),
    ];
    let cuboid = |n: &str, lo: [f64; 3], hi: [f64; 3]| MeshBlock::cuboid(n, DVec3::from(lo), DVec3::from(hi));
    let blocks = Blocks::from_meshes(boxes.iter().map(|(n, lo, hi, _)| cuboid(n, *lo, *hi)).collect(), None)
        .expect("boxes on a lattice are valid blocks");
    let fixed: Vec<String> = boxes.iter().filter(|b| b.3).map(|b| b.0.to_string()).collect();
    for single in [true, false] {
        let options = Options { fixed: Fixed::List(fixed.clone()), single };
        let analysis = interlock::analyse_blocks(&blocks, &options, Control::default()).expect("a verdict");
        assert!(!analysis.interlocked, "the top bar lifts off");
        let witness = analysis.witness.as_ref().expect("a witness");
        assert!(witness.penetration <= 1e-6, "{}", witness.penetration);
        assert!(witness.moving.iter().any(|m| m.tile == "b7"), "{:?}", witness.moving);
    }
}
